//! Platform orientation: the paper's Z-X-Z angles and the tilt-and-torsion form (CONVENTIONS §1).
//!
//! `R = Rz(xi_z) · Rx(xi_x) · Rz(phi)` (paper eq. 1) maps platform-frame vectors to base-frame
//! vectors. `xi_x` is the inclination (tilt), `xi_z` its direction, `phi` the redundant third
//! angle. The same rotation in tilt-and-torsion form is
//! `R = Rz(xi_z) · Rx(xi_x) · Rz(−xi_z) · Rz(sigma)` with torsion `sigma = xi_z + phi`; it is
//! Bonev's tilt-and-torsion with the azimuth offset by 90° (tilt about `Rz(xi_z)·x` rather than
//! about `Rz(azimuth)·y`). All angles in radians.

use crate::model::mechanism::shown;
use nalgebra::{Matrix3, Vector3};
use std::f64::consts::{PI, TAU};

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

    /// Whether the pose is one a user may give: each angle finite and within [`POSE_LIMITS`];
    /// else the first angle that is not (in the order `xi_z`, `xi_x`, `phi`), by name.
    ///
    /// ```
    /// use uru3::model::pose::Pose;
    /// assert!(Pose::new(0.3, 0.5, 0.9).admissible().is_ok());
    /// // Degrees typed for radians: refused, the field named.
    /// let e = Pose::new(17.0, 30.0, 50.0).admissible().unwrap_err();
    /// assert_eq!(e.name, "xi_z");
    /// assert!(e.to_string().starts_with("xi_z: 17 is out of range: it must lie in [-6.283"));
    /// ```
    pub fn admissible(&self) -> Result<(), PoseRangeError> {
        POSE_LIMITS.check("xi_z", self.xi_z)?;
        POSE_LIMITS.check("xi_x", self.xi_x)?;
        POSE_LIMITS.check("phi", self.phi)?;
        Ok(())
    }
}

/// The admissible range of the inclination `xi_x` of a pose (rad): the Z-X-Z angles give every
/// orientation with `xi_x ∈ [0, π]`, and a tilt beyond it is the same orientation as one inside
/// with other `xi_z` and `phi`.
pub const XI_X_RANGE: (f64, f64) = (0.0, PI);

/// The largest `|xi_z|` and `|phi|` of a pose (rad): one turn either way, which covers every
/// orientation and every angle a tool hands out (`(−π, π]`, `[0, 2π)`), and refuses degrees
/// typed for radians beyond 360°/2π ≈ 6.28.
pub const TURN_BOUND: f64 = TAU;

/// The pose angles a user may give (rad), each `(low, high)`, both ends included: the one range
/// of every command that reads a pose (`eval --pose`/`--poses`, `tolerance --pose`, `export
/// --pose`, `fk --start`, `prototype --poses`, `serve`'s API, the Python package).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PoseLimits {
    /// The inclination, [`XI_X_RANGE`].
    pub xi_x: (f64, f64),
    /// The direction of tilt, `±`[`TURN_BOUND`].
    pub xi_z: (f64, f64),
    /// The redundant angle, `±`[`TURN_BOUND`].
    pub phi: (f64, f64),
}

/// The one admissible range of pose angles (rad): `xi_x ∈ [0, π]`, `xi_z, phi ∈ [−2π, 2π]`.
pub const POSE_LIMITS: PoseLimits = PoseLimits {
    xi_x: XI_X_RANGE,
    xi_z: (-TURN_BOUND, TURN_BOUND),
    phi: (-TURN_BOUND, TURN_BOUND),
};

/// A pose angle that is not finite or lies outside [`POSE_LIMITS`].
#[derive(Debug, Clone, PartialEq)]
pub struct PoseRangeError {
    /// `xi_z`, `xi_x` or `phi`.
    pub name: &'static str,
    /// The value given (rad).
    pub value: f64,
    /// Its admissible range (rad).
    pub range: (f64, f64),
}

impl std::fmt::Display for PoseRangeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (name, value) = (self.name, shown(self.value));
        if self.value.is_finite() {
            write!(
                f,
                "{name}: {value} is out of range: it must lie in [{}, {}] rad",
                shown(self.range.0),
                shown(self.range.1)
            )
        } else {
            write!(f, "{name}: {value} is not a finite number")
        }
    }
}

impl std::error::Error for PoseRangeError {}

impl PoseLimits {
    /// The range of the angle `name` (`xi_x`, `xi_z`; anything else is `phi`'s).
    pub fn of(&self, name: &str) -> (f64, f64) {
        match name {
            "xi_x" => self.xi_x,
            "xi_z" => self.xi_z,
            _ => self.phi,
        }
    }

    /// `value` of the angle `name` if it is finite and in its range, else why not.
    pub fn check(&self, name: &'static str, value: f64) -> Result<f64, PoseRangeError> {
        let range = self.of(name);
        if value.is_finite() && range.0 <= value && value <= range.1 {
            Ok(value)
        } else {
            Err(PoseRangeError { name, value, range })
        }
    }

    /// `phi` itself when within range, else the same angle by whole turns in `(−π, π]` (rad).
    pub fn bring_phi(&self, phi: f64) -> f64 {
        if (self.phi.0..=self.phi.1).contains(&phi) {
            phi
        } else {
            wrap_angle(phi)
        }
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
