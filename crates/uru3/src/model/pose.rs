//! Platform orientation: the paper's Z-X-Z angles and the tilt-and-torsion form (CONVENTIONS §1).
//!
//! `R = Rz(xi_z) · Rx(xi_x) · Rz(phi)` (paper eq. 1) maps platform-frame vectors to base-frame
//! vectors. `xi_x` is the inclination (tilt), `xi_z` its direction, `phi` the redundant third
//! angle. The same rotation in tilt-and-torsion form is
//! `R = Rz(xi_z) · Rx(xi_x) · Rz(−xi_z) · Rz(sigma)` with torsion `sigma = xi_z + phi`; it is
//! Bonev's tilt-and-torsion with the azimuth offset by 90° (tilt about `Rz(xi_z)·x` rather than
//! about `Rz(azimuth)·y`). All angles in radians.

use nalgebra::{Matrix3, Vector3};
use std::f64::consts::PI;

/// The paper's Z-X-Z orientation angles (eq. 1), radians.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Pose {
    /// Direction of tilt, rotation about base z first.
    pub xi_z: f64,
    /// Inclination (tilt) of the platform.
    pub xi_x: f64,
    /// Redundant third angle, rotation about the platform's own z.
    pub phi: f64,
}

/// Tilt-and-torsion form of an orientation, radians (CONVENTIONS §1).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TiltTorsion {
    /// Azimuth of the tilt axis: the platform tilts about `Rz(azimuth)·x` (equals `xi_z`).
    pub azimuth: f64,
    /// Tilt angle (equals `xi_x`).
    pub tilt: f64,
    /// Torsion `sigma = xi_z + phi`.
    pub torsion: f64,
}

/// Elementary rotation about z by `a` radians.
pub fn rot_z(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Elementary rotation about x by `a` radians.
pub fn rot_x(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

/// Below this `sin(xi_x)` the Z-X-Z decomposition is treated as the vertical (gimbal lock).
const VERTICAL_SIN: f64 = 1e-12;

impl Pose {
    /// The pose `(xi_z, xi_x, phi)`.
    pub fn new(xi_z: f64, xi_x: f64, phi: f64) -> Self {
        Self { xi_z, xi_x, phi }
    }

    /// `R = Rz(xi_z) Rx(xi_x) Rz(phi)` (paper eq. 1), platform → base.
    ///
    /// ```
    /// use uru3::model::pose::Pose;
    /// let r = Pose::new(0.3, 0.5, 0.9).rotation();
    /// // Third row is (sin xi_x sin phi, sin xi_x cos phi, cos xi_x), as printed under eq. 1.
    /// approx::assert_relative_eq!(r[(2, 2)], 0.5f64.cos(), epsilon = 1e-15);
    /// approx::assert_relative_eq!(r[(2, 0)], 0.5f64.sin() * 0.9f64.sin(), epsilon = 1e-15);
    /// ```
    pub fn rotation(&self) -> Matrix3<f64> {
        rot_z(self.xi_z) * rot_x(self.xi_x) * rot_z(self.phi)
    }

    /// The Z-X-Z angles of a rotation matrix, with `xi_x ∈ [0, π]`, `xi_z, phi ∈ (−π, π]`.
    /// At the vertical (`sin xi_x ≈ 0`) only `xi_z ± phi` is defined; `xi_z = 0` is returned.
    pub fn from_rotation(r: &Matrix3<f64>) -> Self {
        let c = r[(2, 2)].clamp(-1.0, 1.0);
        let s = (r[(0, 2)].powi(2) + r[(1, 2)].powi(2)).sqrt();
        let xi_x = s.atan2(c);
        if s > VERTICAL_SIN {
            Self {
                xi_z: r[(0, 2)].atan2(-r[(1, 2)]),
                xi_x,
                phi: r[(2, 0)].atan2(r[(2, 1)]),
            }
        } else if c > 0.0 {
            // R = Rz(xi_z + phi).
            Self {
                xi_z: 0.0,
                xi_x,
                phi: r[(1, 0)].atan2(r[(0, 0)]),
            }
        } else {
            // R = Rz(xi_z) Rx(π) Rz(phi) = Rz(xi_z − phi) Rx(π).
            Self {
                xi_z: 0.0,
                xi_x,
                phi: -(r[(1, 0)]).atan2(r[(0, 0)]),
            }
        }
    }

    /// Torsion `sigma = xi_z + phi` (CONVENTIONS §1).
    pub fn torsion(&self) -> f64 {
        self.xi_z + self.phi
    }

    /// The same orientation in tilt-and-torsion form.
    pub fn to_tilt_torsion(&self) -> TiltTorsion {
        TiltTorsion {
            azimuth: self.xi_z,
            tilt: self.xi_x,
            torsion: self.xi_z + self.phi,
        }
    }

    /// Whether every angle is finite.
    pub fn is_finite(&self) -> bool {
        self.xi_z.is_finite() && self.xi_x.is_finite() && self.phi.is_finite()
    }
}

impl TiltTorsion {
    /// Back to Z-X-Z angles: `xi_z = azimuth`, `xi_x = tilt`, `phi = torsion − azimuth`.
    pub fn to_pose(&self) -> Pose {
        Pose {
            xi_z: self.azimuth,
            xi_x: self.tilt,
            phi: self.torsion - self.azimuth,
        }
    }

    /// `R = Rz(azimuth) Rx(tilt) Rz(−azimuth) Rz(torsion)`.
    pub fn rotation(&self) -> Matrix3<f64> {
        rot_z(self.azimuth) * rot_x(self.tilt) * rot_z(self.torsion - self.azimuth)
    }

    /// Tilt-and-torsion angles of a rotation, with `tilt ∈ [0, π)`. Unlike Z-X-Z this is
    /// regular at the vertical: there the azimuth is arbitrary (0 is returned) and the torsion
    /// is the rotation angle about z.
    pub fn from_rotation(r: &Matrix3<f64>) -> Self {
        Pose::from_rotation(r).to_tilt_torsion()
    }

    /// The platform normal `R·z` in the base frame: `(sin a sin t, −cos a sin t, cos t)`.
    pub fn normal(&self) -> Vector3<f64> {
        let (sa, ca) = self.azimuth.sin_cos();
        let (st, ct) = self.tilt.sin_cos();
        Vector3::new(sa * st, -ca * st, ct)
    }
}

/// Wrap an angle into `(−π, π]`.
pub fn wrap_angle(a: f64) -> f64 {
    let mut x = (a + PI).rem_euclid(2.0 * PI) - PI;
    if x <= -PI {
        x += 2.0 * PI;
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    #[test]
    fn rotation_matches_paper_matrix() {
        let (z, x, p) = (0.7, 1.1, -0.4);
        let r = Pose::new(z, x, p).rotation();
        let (cz, sz, cx, sx, cp, sp) = (z.cos(), z.sin(), x.cos(), x.sin(), p.cos(), p.sin());
        let paper = Matrix3::new(
            cz * cp - sz * cx * sp,
            -cz * sp - sz * cx * cp,
            sz * sx,
            sz * cp + cz * cx * sp,
            -sz * sp + cz * cx * cp,
            -cz * sx,
            sx * sp,
            sx * cp,
            cx,
        );
        assert_relative_eq!(r, paper, epsilon = 1e-15);
    }

    #[test]
    fn vertical_keeps_the_torsion() {
        let r = Pose::new(0.4, 0.0, 0.5).rotation();
        let back = Pose::from_rotation(&r);
        assert_relative_eq!(back.torsion(), 0.9, epsilon = 1e-15);
        assert_relative_eq!(back.rotation(), r, epsilon = 1e-15);
    }

    proptest! {
        #![proptest_config(crate::test_support::proptest_config(256))]
        #[test]
        fn zxz_round_trip(z in -3.1f64..3.1, x in 1e-3f64..(PI - 1e-3), p in -3.1f64..3.1) {
            let pose = Pose::new(z, x, p);
            let back = Pose::from_rotation(&pose.rotation());
            prop_assert!((back.xi_x - x).abs() < 1e-9);
            prop_assert!(wrap_angle(back.xi_z - z).abs() < 1e-9);
            prop_assert!(wrap_angle(back.phi - p).abs() < 1e-9);
        }

        #[test]
        fn tilt_torsion_is_the_same_rotation(z in -7.0f64..7.0, x in 0.0f64..3.0, p in -7.0f64..7.0) {
            let pose = Pose::new(z, x, p);
            let tt = pose.to_tilt_torsion();
            prop_assert!((tt.rotation() - pose.rotation()).norm() < 1e-12);
            prop_assert!((tt.to_pose().rotation() - pose.rotation()).norm() < 1e-12);
            prop_assert!((tt.normal() - pose.rotation().column(2)).norm() < 1e-12);
            let back = TiltTorsion::from_rotation(&pose.rotation());
            prop_assert!((back.rotation() - pose.rotation()).norm() < 1e-9);
        }
    }
}
