//! Closed-form inverse kinematics (CONVENTIONS §3): from the platform rotation `R` to every joint axis,
//! joint centre and joint angle of the three limbs.
//!
//! All vectors are in axes parallel to the base frame B with origin at O. Limb indices in this
//! API are 0-based (`0..3`); error messages and reports number limbs 1–3 as the paper does.
//!
//! ## Joint-angle zero references
//!
//! Every angle is a right-handed rotation about the joint's own (canonical) axis, in `(−π, π]`:
//! - `theta1`: about `w1`, from the reference direction `t = (−sin λ, cos λ, 0)` to `w2` (CONVENTIONS §3).
//! - `theta2`: about `w2`, from `w1` to the link direction `d2 = (J3 − U1)/l2`.
//! - `theta3`: about `w2`, from `d2` to `d3 = (U2 − J3)/l3`.
//! - `theta4`: about `w2`, from `d3` to `w5`.
//! - `theta5`: about `w5`, from `w2` to the platform-fixed direction `R·(−sin λ, cos λ, 0)`.
//!
//! So `theta2 + theta3 + theta4` is the angle from `w1` to `w5` about `w2`, which lies in
//! `(0, π)` because `w2` is `w1 × w5` normalised.

use crate::model::mechanism::{limb_angle, Elbow, Mechanism};
use crate::model::pose::{wrap_angle, Pose};
use nalgebra::{Matrix3, Vector3};

/// Below this `|w1 × w5|` a limb is reported as singular: `w2` is then undefined (CONVENTIONS §2).
pub const LIMB_SINGULAR_TOLERANCE: f64 = 1e-9;

/// Why a pose has no inverse-kinematic solution.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IkError {
    /// The platform U joint is out of reach of the base U joint:
    /// `D = |U2 − U1|` outside `[|l2 − l3|, l2 + l3]`.
    #[error("limb {limb_number} cannot reach: |U2 - U1| = {distance:.6} is outside [{min:.6}, {max:.6}]")]
    Unreachable {
        /// Limb number 1–3.
        limb_number: usize,
        /// `D = |U2 − U1|`.
        distance: f64,
        /// `|l2 − l3|`.
        min: f64,
        /// `l2 + l3`.
        max: f64,
    },
    /// `w1 ∥ w5`: the limb plane, and with it `w2`, is undefined (limb singularity, CONVENTIONS §2).
    #[error("limb {limb_number} is singular: |w1 x w5| = {measure:.3e} (w1 parallel to w5)")]
    LimbSingular {
        /// Limb number 1–3.
        limb_number: usize,
        /// `|w1 × w5|`.
        measure: f64,
    },
    /// The rotation or pose contains NaN or infinity.
    #[error("the orientation is not finite")]
    NotFinite,
}

/// One limb at one pose: axes and centres (CONVENTIONS §1, §3); joint angles come from
/// [`limb_joint_angles`]. Axes at O's axes,
/// points relative to O, angles in radians.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LimbConfiguration {
    /// Unit axis of the actuated joint 1 (fixed in B).
    pub w1: Vector3<f64>,
    /// Unit axis of joints 2, 3, 4: `(w1 × w5)/|w1 × w5|` (canonical sign, CONVENTIONS §1).
    pub w2: Vector3<f64>,
    /// Unit axis of joint 5 (moves with the platform).
    pub w5: Vector3<f64>,
    /// Centre of the base U joint: `−rhoB·w1`.
    pub u1: Vector3<f64>,
    /// Centre of the middle revolute joint J3.
    pub j3: Vector3<f64>,
    /// Centre of the platform U joint: `rhoP·w5`.
    pub u2: Vector3<f64>,
    /// `|w1 × w5|`, the limb's distance to its inverse-kinematic singularity (CONVENTIONS §2).
    pub limb_measure: f64,
}

impl LimbConfiguration {
    /// Actuation couple direction `m = w2 × w5` (unit, CONVENTIONS §2).
    pub fn m(&self) -> Vector3<f64> {
        self.w2.cross(&self.w5)
    }

    /// Link direction `d2 = (J3 − U1)/l2` (unit).
    pub fn d2(&self) -> Vector3<f64> {
        (self.j3 - self.u1).normalize()
    }

    /// Link direction `d3 = (U2 − J3)/l3` (unit).
    pub fn d3(&self) -> Vector3<f64> {
        (self.u2 - self.j3).normalize()
    }

    /// `|d2 × d3| = |sin theta3|`: distance of the passive planar chain (joints 2–4) from its
    /// elbow singularity, where the limb is stretched (`D = l2 + l3`) or folded
    /// (`D = |l2 − l3|`). There the three parallel joints lose a freedom, the limb's wrench
    /// system grows to three, and the first-order error model no longer holds (the exact
    /// re-closure may have no solution). Independent of the elbow sign.
    pub fn elbow_measure(&self) -> f64 {
        self.d2().cross(&self.d3()).norm()
    }
}

/// The whole mechanism at one orientation: what inverse kinematics returns.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Configuration {
    /// Platform rotation `R` (platform → base).
    pub rotation: Matrix3<f64>,
    /// The three limbs, 0-based.
    pub limbs: [LimbConfiguration; 3],
}

/// Signed angle of the rotation about unit `axis` that carries `from` onto `to`, both
/// orthogonal to `axis`: `atan2(axis·(from × to), from·to)`.
fn angle_about(axis: &Vector3<f64>, from: &Vector3<f64>, to: &Vector3<f64>) -> f64 {
    axis.dot(&from.cross(to)).atan2(from.dot(to))
}

/// The elbow-independent part of one limb's inverse kinematics: its three axis directions and
/// the two U-joint centres (CONVENTIONS §1, §3). Relative to O, base axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimbAxes {
    /// Joint-1 axis.
    pub w1: Vector3<f64>,
    /// Joints 2–4 axis, `(w1 × w5)/|w1 × w5|`.
    pub w2: Vector3<f64>,
    /// Joint-5 axis.
    pub w5: Vector3<f64>,
    /// Base U-joint centre `−rhoB·w1`.
    pub u1: Vector3<f64>,
    /// Platform U-joint centre `rhoP·w5`.
    pub u2: Vector3<f64>,
    /// `|w1 × w5|`.
    pub limb_measure: f64,
}

/// Axes and U-joint centres of limb `limb` at platform rotation `r`; fails only at a limb
/// singularity (`w1 ∥ w5`) or for a non-finite rotation.
pub fn limb_axes(mech: &Mechanism, r: &Matrix3<f64>, limb: usize) -> Result<LimbAxes, IkError> {
    let w1 = mech.w1(limb);
    let (w5, u2) = platform_joint(mech, r, limb);
    let cross = w1.cross(&w5);
    let limb_measure = cross.norm();
    if !limb_measure.is_finite() {
        return Err(IkError::NotFinite);
    }
    if limb_measure < LIMB_SINGULAR_TOLERANCE {
        return Err(IkError::LimbSingular {
            limb_number: limb + 1,
            measure: limb_measure,
        });
    }
    Ok(LimbAxes {
        w1,
        w2: cross / limb_measure,
        w5,
        u1: mech.u1(limb),
        u2,
        limb_measure,
    })
}

/// Joint-5 axis `w5 = R·w5_P` and platform U-joint centre `U2 = rhoP·w5` of limb `limb` at
/// platform rotation `r` (CONVENTIONS §1), relative to O in base axes. Defined at every rotation.
fn platform_joint(mech: &Mechanism, r: &Matrix3<f64>, limb: usize) -> (Vector3<f64>, Vector3<f64>) {
    let w5 = r * mech.w5_platform(limb);
    (w5, mech.rho_p() * w5)
}

/// The middle joint J3 of a limb with the given axes for both elbows, `[e = +1, e = −1]`
/// (CONVENTIONS §3): `J3 = U1 + a·d/D + e·b·(w2 × d/D)`, `a = (l2² − l3² + D²)/(2D)`,
/// `b = sqrt(l2² − a²)`. Out of reach when `D` is outside `[|l2 − l3|, l2 + l3]`, whatever the
/// elbow.
pub fn middle_joints(
    mech: &Mechanism,
    axes: &LimbAxes,
    limb: usize,
) -> Result<[Vector3<f64>; 2], IkError> {
    let d = axes.u2 - axes.u1;
    let dist = d.norm();
    let (l2, l3) = (mech.l2(), mech.l3());
    let (min, max) = ((l2 - l3).abs(), l2 + l3);
    if dist > max || dist < min || dist == 0.0 {
        return Err(IkError::Unreachable {
            limb_number: limb + 1,
            distance: dist,
            min,
            max,
        });
    }
    let dhat = d / dist;
    let a = (l2 * l2 - l3 * l3 + dist * dist) / (2.0 * dist);
    // a² ≤ l2² holds inside the reach interval; clamp the rounding at its ends.
    let b = (l2 * l2 - a * a).max(0.0).sqrt();
    let base = axes.u1 + a * dhat;
    let side = b * axes.w2.cross(&dhat);
    Ok([base + side, base - side])
}

/// The middle joint J3 for one elbow (see [`middle_joints`]).
pub fn middle_joint(
    mech: &Mechanism,
    axes: &LimbAxes,
    limb: usize,
    elbow: Elbow,
) -> Result<Vector3<f64>, IkError> {
    let [plus, minus] = middle_joints(mech, axes, limb)?;
    Ok(match elbow {
        Elbow::Plus => plus,
        Elbow::Minus => minus,
    })
}

impl LimbConfiguration {
    /// A limb from its axes and middle joint.
    pub fn from_axes(axes: &LimbAxes, j3: Vector3<f64>) -> Self {
        Self {
            w1: axes.w1,
            w2: axes.w2,
            w5: axes.w5,
            u1: axes.u1,
            j3,
            u2: axes.u2,
            limb_measure: axes.limb_measure,
        }
    }
}

/// Closed-form inverse kinematics of one limb for platform rotation `r` (CONVENTIONS §3).
pub fn limb_inverse_kinematics(
    mech: &Mechanism,
    r: &Matrix3<f64>,
    limb: usize,
) -> Result<LimbConfiguration, IkError> {
    let axes = limb_axes(mech, r, limb)?;
    let j3 = middle_joint(mech, &axes, limb, mech.elbows()[limb])?;
    Ok(LimbConfiguration::from_axes(&axes, j3))
}

/// The zero reference of the actuated angle of limb `limb`: `t = (−sin λ, cos λ, 0)` (CONVENTIONS §3),
/// base axes. It is orthogonal to `w1`. The same direction fixed in the platform is the zero
/// reference of theta5.
pub fn actuator_reference(limb: usize) -> Vector3<f64> {
    let (sl, cl) = limb_angle(limb).sin_cos();
    Vector3::new(-sl, cl, 0.0)
}

/// The actuated angle theta1 of limb `limb` (CONVENTIONS §3): the right-handed rotation about `w1` that
/// carries [`actuator_reference`] onto the joint-2 axis `w2` (canonical sign), rad in `(−π, π]`.
/// The one home of the theta1 convention; [`joint2_axis_at`] is its inverse.
pub fn actuated_angle(w1: &Vector3<f64>, w2: &Vector3<f64>, limb: usize) -> f64 {
    wrap_angle(angle_about(w1, &actuator_reference(limb), w2))
}

/// The joint-2 axis that the actuated angle `theta1` (rad) sets, base axes:
/// `w2 = Rot(w1, theta1)·t = cos theta1·t + sin theta1·(w1 × t)` (Rodrigues, `t ⊥ w1`).
/// Inverse of [`actuated_angle`]; forward kinematics starts from it.
pub fn joint2_axis_at(mech: &Mechanism, limb: usize, theta1: f64) -> Vector3<f64> {
    let w1 = mech.w1(limb);
    let t = actuator_reference(limb);
    let (s, c) = theta1.sin_cos();
    c * t + s * w1.cross(&t)
}

/// The three actuated angles theta1 of a configuration, rad in `(−π, π]` (what forward
/// kinematics inverts).
pub fn actuator_angles(cfg: &Configuration) -> [f64; 3] {
    [0, 1, 2].map(|i| actuated_angle(&cfg.limbs[i].w1, &cfg.limbs[i].w2, i))
}

/// Joint angles `theta1..theta5` of one limb (zero references in the module docs), rad in
/// `(−π, π]`. `r` is the platform rotation the limb was solved for.
pub fn limb_joint_angles(r: &Matrix3<f64>, limb: usize, l: &LimbConfiguration) -> [f64; 5] {
    let d2 = l.d2();
    let d3 = l.d3();
    let t_platform = r * actuator_reference(limb);
    [
        actuated_angle(&l.w1, &l.w2, limb),
        angle_about(&l.w2, &l.w1, &d2),
        angle_about(&l.w2, &d2, &d3),
        angle_about(&l.w2, &d3, &l.w5),
        angle_about(&l.w5, &l.w2, &t_platform),
    ]
    .map(wrap_angle)
}

/// Joint angles of all three limbs, `[limb][joint]`, rad.
pub fn joint_angles(cfg: &Configuration) -> [[f64; 5]; 3] {
    [0, 1, 2].map(|i| limb_joint_angles(&cfg.rotation, i, &cfg.limbs[i]))
}

/// Closed-form inverse kinematics of all three limbs for platform rotation `r` (CONVENTIONS §3).
/// The first limb (in order 1, 2, 3) that is singular or out of reach is the error.
pub fn inverse_kinematics(mech: &Mechanism, r: &Matrix3<f64>) -> Result<Configuration, IkError> {
    if r.iter().any(|x| !x.is_finite()) {
        return Err(IkError::NotFinite);
    }
    Ok(Configuration {
        rotation: *r,
        limbs: [
            limb_inverse_kinematics(mech, r, 0)?,
            limb_inverse_kinematics(mech, r, 1)?,
            limb_inverse_kinematics(mech, r, 2)?,
        ],
    })
}

/// Inverse kinematics at the Z-X-Z pose `pose` (paper eq. 1).
pub fn inverse_kinematics_at(mech: &Mechanism, pose: &Pose) -> Result<Configuration, IkError> {
    if !pose.is_finite() {
        return Err(IkError::NotFinite);
    }
    inverse_kinematics(mech, &pose.rotation())
}

/// One limb at a pose as far as the closed form goes, for drawing: the U-joint centres and the
/// outer axes always, the parallel-joint axis unless the limb is singular, the middle joint unless
/// the limb also cannot reach. Points relative to O, base axes, design length unit.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LimbGeometry {
    /// Limb number 1–3.
    pub limb: usize,
    /// Joint-1 axis (fixed in B).
    pub w1: Vector3<f64>,
    /// Base U-joint centre `U1 = −rhoB·w1`.
    pub u1: Vector3<f64>,
    /// Joint-5 axis `R·w5_P`.
    pub w5: Vector3<f64>,
    /// Platform U-joint centre `U2 = rhoP·w5`.
    pub u2: Vector3<f64>,
    /// Joints 2–4 axis `(w1 × w5)/|w1 × w5|`, which is also the direction of the limb's
    /// constraint force `F_i = [w2; 0]`, a line through O (CONVENTIONS §2; the columns of `Q`).
    /// `None` at a limb singularity (`w1 ∥ w5`).
    pub w2: Option<Vector3<f64>>,
    /// Middle joint J3 for the design's elbow (CONVENTIONS §3); `None` when `w2` is undefined or the
    /// limb cannot reach.
    pub j3: Option<Vector3<f64>>,
    /// `|w1 × w5|`.
    pub limb_measure: f64,
    /// Why `w2` or `j3` is missing: the [`IkError`] message, which names the limb.
    pub problem: Option<String>,
}

/// The whole mechanism at one pose, for drawing, also where the pose is unreachable or singular
/// (each limb says how far it got). Relative to O in base axes, design length unit.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PoseGeometry {
    /// The pose (rad).
    pub pose: Pose,
    /// The platform frame's axes `x_P, y_P, z_P` in base axes: the columns of `R`.
    pub platform_axes: [Vector3<f64>; 3],
    /// Centre of the base, B's origin: `(0, 0, −h)`.
    pub base_centre: Vector3<f64>,
    /// Centre of the platform, P's origin: `R·(0, 0, rp·tan zeta)`.
    pub platform_centre: Vector3<f64>,
    /// The three limbs, numbered 1–3.
    pub limbs: [LimbGeometry; 3],
}

/// The drawing geometry of every limb at `pose` from the closed-form inverse kinematics
/// ([`limb_axes`], [`middle_joint`]), whatever the pose's status; fails only for a non-finite pose.
pub fn pose_geometry(mech: &Mechanism, pose: &Pose) -> Result<PoseGeometry, IkError> {
    if !pose.is_finite() {
        return Err(IkError::NotFinite);
    }
    let r = pose.rotation();
    let limb = |i: usize| -> Result<LimbGeometry, IkError> {
        let (w5, u2) = platform_joint(mech, &r, i);
        let mut g = LimbGeometry {
            limb: i + 1,
            w1: mech.w1(i),
            u1: mech.u1(i),
            w5,
            u2,
            w2: None,
            j3: None,
            limb_measure: 0.0,
            problem: None,
        };
        match limb_axes(mech, &r, i) {
            Ok(axes) => {
                g.w2 = Some(axes.w2);
                g.limb_measure = axes.limb_measure;
                match middle_joint(mech, &axes, i, mech.elbows()[i]) {
                    Ok(j3) => g.j3 = Some(j3),
                    Err(e) => g.problem = Some(e.to_string()),
                }
            }
            Err(e @ IkError::LimbSingular { measure, .. }) => {
                g.limb_measure = measure;
                g.problem = Some(e.to_string());
            }
            Err(e) => return Err(e),
        }
        Ok(g)
    };
    Ok(PoseGeometry {
        pose: *pose,
        platform_axes: [0, 1, 2].map(|c| r.column(c).into_owned()),
        base_centre: -mech.center_in_base(),
        platform_centre: -(r * mech.center_in_platform()),
        limbs: [limb(0)?, limb(1)?, limb(2)?],
    })
}

/// The elbows `e_i` that reproduce a configuration's J3 positions, read back from geometry:
/// `sign((J3 − U1)·(w2 × d))` per limb.
pub fn elbows_of(cfg: &Configuration) -> [Elbow; 3] {
    cfg.limbs.map(|l| {
        let d = l.u2 - l.u1;
        if (l.j3 - l.u1).dot(&l.w2.cross(&d)) >= 0.0 {
            Elbow::Plus
        } else {
            Elbow::Minus
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{arb_case, reference_mechanism};
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    #[test]
    fn home_pose_puts_joints_where_spec_says() {
        let m = reference_mechanism([Elbow::Plus; 3]);
        let cfg = inverse_kinematics_at(&m, &Pose::new(0.3, 0.5, 0.9)).unwrap();
        for (i, l) in cfg.limbs.iter().enumerate() {
            assert_relative_eq!((l.j3 - l.u1).norm(), 1.2, epsilon = 1e-12);
            assert_relative_eq!((l.u2 - l.j3).norm(), 1.3, epsilon = 1e-12);
            assert_relative_eq!(l.w1, m.w1(i));
        }
    }

    #[test]
    fn unreachable_names_the_limb() {
        let m = Mechanism::try_new(1.0, 0.8, 0.96, 0.1, 0.3, 0.3, [Elbow::Plus; 3]).unwrap();
        match inverse_kinematics_at(&m, &Pose::new(0.3, 0.5, 0.9)) {
            Err(IkError::Unreachable {
                limb_number,
                distance,
                max,
                ..
            }) => {
                assert_eq!(limb_number, 1);
                assert!(distance > max);
            }
            other => panic!("expected unreachable, got {other:?}"),
        }
        let err = inverse_kinematics_at(&m, &Pose::new(f64::NAN, 0.5, 0.9)).unwrap_err();
        assert_eq!(err, IkError::NotFinite);
    }

    #[test]
    fn limb_singularity_is_reported_not_nan() {
        // Choose R so that w5 of limb 1 equals w1 of limb 1: rotate w5_platform onto w1.
        let m = reference_mechanism([Elbow::Plus; 3]);
        let a = m.w5_platform(0);
        let b = m.w1(0);
        let axis = a.cross(&b).normalize();
        let ang = a.dot(&b).acos();
        let r = *nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), ang)
            .matrix();
        match inverse_kinematics(&m, &r) {
            Err(IkError::LimbSingular {
                limb_number: 1,
                measure,
            }) => assert!(measure < 1e-9),
            other => panic!("expected limb singularity, got {other:?}"),
        }
    }

    #[test]
    fn geometry_of_an_unreachable_pose_names_the_limb_and_keeps_the_rest() {
        // Short limbs (reach 0.6) cannot reach anywhere: every limb's J3 is missing, its
        // problem names it, and |U2 − U1| exceeds l2 + l3 as the message says.
        let m = Mechanism::try_new(1.0, 0.8, 0.96, 0.1, 0.3, 0.3, [Elbow::Plus; 3]).unwrap();
        let g = pose_geometry(&m, &Pose::new(0.3, 0.5, 0.9)).unwrap();
        for (i, l) in g.limbs.iter().enumerate() {
            assert_eq!(l.limb, i + 1);
            assert!(l.j3.is_none() && l.w2.is_some());
            let p = l.problem.as_deref().unwrap();
            assert!(
                p.starts_with(&format!("limb {} cannot reach", i + 1)),
                "{p}"
            );
            assert!((l.u2 - l.u1).norm() > 0.6);
        }
        assert!(pose_geometry(&m, &Pose::new(0.0, f64::NAN, 0.0)).is_err());
    }

    #[test]
    fn geometry_of_a_limb_singular_pose_keeps_the_joints() {
        // The rotation that carries w5 of limb 1 onto its w1 (as in the IK test above), as a pose.
        let m = reference_mechanism([Elbow::Plus; 3]);
        let (a, b) = (m.w5_platform(0), m.w1(0));
        let axis = nalgebra::Unit::new_normalize(a.cross(&b));
        let r = *nalgebra::Rotation3::from_axis_angle(&axis, a.dot(&b).acos()).matrix();
        let pose = Pose::from_rotation(&r);
        let g = pose_geometry(&m, &pose).unwrap();
        let l = &g.limbs[0];
        assert!(l.w2.is_none() && l.j3.is_none() && l.limb_measure < 1e-9);
        assert!(l
            .problem
            .as_deref()
            .unwrap()
            .starts_with("limb 1 is singular"));
        assert!((l.w5 - l.w1).norm() < 1e-9);
    }

    proptest! {
        #![proptest_config(crate::test_support::proptest_config(256))]
        /// Where the pose is regular, the drawing geometry is the configuration of
        /// `inverse_kinematics_at`, and the platform frame puts O at `(0, 0, −rp tan zeta)` in P.
        #[test]
        fn geometry_equals_the_configuration((m, pose) in arb_case()) {
            let g = pose_geometry(&m, &pose).unwrap();
            let r = pose.rotation();
            for c in 0..3 {
                prop_assert_eq!(g.platform_axes[c], r.column(c).into_owned());
            }
            // Each U2 lies in the platform plane at distance rp from the platform centre.
            for l in &g.limbs {
                let v = l.u2 - g.platform_centre;
                prop_assert!(v.dot(&g.platform_axes[2]).abs() < 1e-12);
                prop_assert!((v.norm() - m.rp()).abs() < 1e-12);
            }
            prop_assert!((g.base_centre + m.center_in_base()).norm() == 0.0);
            let cfg = match inverse_kinematics_at(&m, &pose) {
                Ok(c) => c,
                Err(e) => {
                    // The first limb that fails is the one the error names, with that message.
                    let first = g.limbs.iter().find(|l| l.problem.is_some()).unwrap();
                    prop_assert_eq!(first.problem.clone(), Some(e.to_string()));
                    return Ok(());
                }
            };
            for (l, c) in g.limbs.iter().zip(cfg.limbs) {
                prop_assert!(l.problem.is_none());
                prop_assert_eq!((l.w1, l.u1, l.w5, l.u2), (c.w1, c.u1, c.w5, c.u2));
                prop_assert_eq!((l.w2, l.j3, l.limb_measure), (Some(c.w2), Some(c.j3), c.limb_measure));
            }
        }

        #[test]
        fn ik_closes_every_loop((m, pose) in arb_case()) {
            let cfg = match inverse_kinematics_at(&m, &pose) { Ok(c) => c, Err(_) => return Ok(()) };
            let theta = joint_angles(&cfg);
            for (l, th) in cfg.limbs.iter().zip(theta) {
                prop_assert!(((l.j3 - l.u1).norm() - m.l2()).abs() < 1e-10);
                prop_assert!(((l.u2 - l.j3).norm() - m.l3()).abs() < 1e-10);
                prop_assert!(l.w2.dot(&l.w1).abs() < 1e-12);
                prop_assert!(l.w2.dot(&l.w5).abs() < 1e-12);
                prop_assert!((l.w2.norm() - 1.0).abs() < 1e-12);
                // J3 lies in the limb plane through O (normal w2).
                prop_assert!(l.w2.dot(&l.j3).abs() < 1e-10);
                // Joint 1 and joint 5 axes pass through O: U1, U2 on them.
                prop_assert!(l.u1.cross(&l.w1).norm() < 1e-12);
                prop_assert!(l.u2.cross(&l.w5).norm() < 1e-12);
                // The relative angles add up to the angle from w1 to w5 about w2.
                let total = wrap_angle(th[1] + th[2] + th[3]);
                prop_assert!((total - l.w1.dot(&l.w5).acos()).abs() < 1e-9);
            }
            // Elbows read back from the geometry.
            prop_assert_eq!(elbows_of(&cfg), m.elbows());
        }

        #[test]
        fn theta1_rebuilds_w2((m, pose) in arb_case()) {
            let cfg = match inverse_kinematics_at(&m, &pose) { Ok(c) => c, Err(_) => return Ok(()) };
            let theta = joint_angles(&cfg);
            for (i, l) in cfg.limbs.iter().enumerate() {
                let (sl, cl) = limb_angle(i).sin_cos();
                let t = Vector3::new(-sl, cl, 0.0);
                let rot = nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(l.w1), theta[i][0]);
                prop_assert!((rot * t - l.w2).norm() < 1e-12);
                // The forward map of the same convention, and the shorthand.
                prop_assert!((joint2_axis_at(&m, i, theta[i][0]) - l.w2).norm() < 1e-12);
                prop_assert_eq!(actuator_angles(&cfg)[i], theta[i][0]);
            }
        }
    }
}
