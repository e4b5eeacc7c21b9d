//! The exact pose of a built mechanism at encoder readings, and its derivatives.
//!
//! The built mechanism is the nominal chains with the 69 error elements of
//! [`crate::accuracy::tolerance`] inserted, each fixed to the link that carries it. The chains'
//! product of exponentials may be written about any nominal configuration: an element's twist
//! at a configuration is its link-fixed twist carried there by the nominal motion of its link,
//! so every configuration describes the same physical mechanism. [`built_pose`] takes the
//! nominal configuration at a rotation `near` the built one (a measured orientation, or the
//! nominal forward kinematics of the readings), adds to joint 1 of each limb the difference
//! between the encoder reading plus nothing and that configuration's actuated angle (the
//! encoder zero `limbI.joint1.zero` is an error element about the same axis: the true angle is
//! `reading + zero`), and re-closes the loops exactly. Its twists are about O, base axes.

use crate::accuracy::exact::{closure_linearisation, ExactDisplacement, SlotDisplacements};
use crate::accuracy::tolerance::{reclose, ClosureError, ParameterKind};
use crate::calibration::geometry::{GeometryErrors, PARAMETER_COUNT};
use crate::kinematics::ik::{actuator_angles, inverse_kinematics, Configuration, IkError};
use crate::model::mechanism::Mechanism;
use crate::model::screw::{Transform, Twist};
use nalgebra::{Matrix3, SMatrix, Vector3};
use std::f64::consts::PI;

/// Why a built pose cannot be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BuiltError {
    /// No nominal configuration near the built pose (unreachable or limb-singular there).
    #[error("no nominal configuration near the built pose: {0}")]
    Nominal(#[from] IkError),
    /// The loops of the built mechanism do not close near that configuration.
    #[error(transparent)]
    Closure(#[from] ClosureError),
    /// The re-closed loops are singular there (no derivative: `Jx` singular).
    #[error(
        "the built mechanism is at a singular configuration (the closure's derivative is singular)"
    )]
    Singular,
    /// Newton on the readings did not reach the wanted orientation.
    #[error("the readings for the wanted orientation were not found: {angle:.3e} rad off after {iterations} iterations")]
    NotReached {
        /// Angle still between the built and the wanted orientation, rad.
        angle: f64,
        /// Iterations done.
        iterations: usize,
    },
    /// The built rotation is further than 0.1 rad from every nominal configuration tried.
    #[error("the built pose is {angle:.3} rad from the nominal configuration after {tries} re-centrings")]
    Far {
        /// Rotation angle between the built pose and the last nominal configuration, rad.
        angle: f64,
        /// Re-centrings tried.
        tries: usize,
    },
}

/// Where a built mechanism is at given encoder readings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BuiltPose {
    /// The platform's orientation `R` (P in B).
    pub rotation: Matrix3<f64>,
    /// The platform point that sits at O in the nominal design, in B (length unit).
    pub center: Vector3<f64>,
    /// `center − O` (B axes, length unit): the uncompensatable error at this pose.
    pub center_displacement: Vector3<f64>,
}

/// [`BuiltPose`] with its derivatives: columns `[δω; δc]` (rad, length; base axes) per unit of
/// each geometric error and of each encoder reading, with `R ← exp([δω]) R` and `δc` the
/// derivative of [`BuiltPose::center`]. A platform point at `x` (in B) moves by
/// `δc + δω × (x − center)`.
#[derive(Debug, Clone)]
pub struct BuiltDerivatives {
    /// The pose.
    pub pose: BuiltPose,
    /// 6×69: per unit of geometric error `j` (rad or length unit).
    pub errors: SMatrix<f64, 6, PARAMETER_COUNT>,
    /// 6×3: per unit of encoder reading `i` (rad).
    pub readings: SMatrix<f64, 6, 3>,
}

/// One element of a built limb's chain at a nominal configuration, in the chain's order.
struct Element {
    limb: usize,
    slot: usize,
    twist: Twist,
    value: f64,
    /// What it is the derivative column of.
    column: Column,
}

#[derive(Clone, Copy)]
enum Column {
    Reading(usize),
    Error(usize),
}

/// The elements of the built chains about `cfg`: per limb, joint 1 turned from `cfg`'s angle
/// to the reading (slot 1, first), then the 23 error elements in [`ParameterKind::ALL`] order
/// (the order the tolerance model applies them in).
fn elements(
    mech: &Mechanism,
    cfg: &Configuration,
    errors: &GeometryErrors,
    readings: [f64; 3],
) -> Vec<Element> {
    let nominal = actuator_angles(cfg);
    let mut out = Vec::with_capacity(PARAMETER_COUNT + 3);
    for limb in 0..3 {
        let l = &cfg.limbs[limb];
        // theta1 and theta1 + 2π are the same angle; the nearest turn is the one meant.
        let turn = (readings[limb] - nominal[limb] + PI).rem_euclid(2.0 * PI) - PI;
        out.push(Element {
            limb,
            slot: 1,
            twist: Twist::revolute(l.w1, l.u1),
            value: turn,
            column: Column::Reading(limb),
        });
        for (k, kind) in ParameterKind::ALL.iter().enumerate() {
            let j = ParameterKind::ALL.len() * limb + k;
            out.push(Element {
                limb,
                slot: kind.slot(),
                twist: kind.twist(mech, cfg, limb),
                value: errors.values[j],
                column: Column::Error(j),
            });
        }
    }
    // Stable: within a slot, joint 1 first, then the table's order.
    out.sort_by_key(|e| (e.limb, e.slot));
    out
}

fn slots(elements: &[Element], scale_errors: f64) -> SlotDisplacements {
    let mut s = SlotDisplacements::default();
    for e in elements {
        let scale = match e.column {
            Column::Reading(_) => 1.0,
            Column::Error(_) => scale_errors,
        };
        s.push(e.limb, e.slot, &e.twist, scale * e.value);
    }
    s
}

/// Largest rotation (rad) between the built pose and the nominal configuration its chains are
/// written about: beyond it the configuration is re-centred on the built pose, so Newton starts
/// close and the element twists describe the links where they are.
const RECENTRE_ANGLE: f64 = 1e-2;

/// Solve the built chains about the nominal configuration at `near`, re-centring while the
/// built pose is far from it. Returns the configuration used, its elements and the solution.
fn solve(
    mech: &Mechanism,
    errors: &GeometryErrors,
    readings: [f64; 3],
    near: &Matrix3<f64>,
) -> Result<(Configuration, Vec<Element>, ExactDisplacement), BuiltError> {
    let mut near = *near;
    let tries = 4;
    let mut angle = f64::INFINITY;
    for _ in 0..tries {
        let cfg = inverse_kinematics(mech, &near)?;
        let els = elements(mech, &cfg, errors, readings);
        // The joint-1 turns are exact motions, not errors: the continuation grows only the
        // errors, and a large turn is handled by re-centring.
        let solution = match reclose(mech, &cfg, |s| slots(&els, s)) {
            Ok(d) => d,
            Err(e) => {
                // A joint-1 turn too large for Newton from this configuration: re-centre on
                // the nominal mechanism at the readings first.
                if els
                    .iter()
                    .any(|el| matches!(el.column, Column::Reading(_)) && el.value.abs() > 1e-3)
                {
                    let nominal = reclose(mech, &cfg, |_| slots_readings_only(&els))?;
                    near = nominal.transform.rotation * cfg.rotation;
                    continue;
                }
                return Err(e.into());
            }
        };
        angle = solution.rotation_vector.norm();
        if angle <= RECENTRE_ANGLE {
            return Ok((cfg, els, solution));
        }
        near = solution.transform.rotation * cfg.rotation;
    }
    Err(BuiltError::Far { angle, tries })
}

fn slots_readings_only(elements: &[Element]) -> SlotDisplacements {
    let mut s = SlotDisplacements::default();
    for e in elements {
        if let Column::Reading(_) = e.column {
            s.push(e.limb, e.slot, &e.twist, e.value);
        }
    }
    s
}

fn pose_of(mech: &Mechanism, cfg: &Configuration, d: &ExactDisplacement) -> BuiltPose {
    BuiltPose {
        rotation: d.transform.rotation * cfg.rotation,
        center: mech.center_in_base() + d.center_displacement,
        center_displacement: d.center_displacement,
    }
}

/// The exact pose of the built mechanism `errors` at encoder readings `readings` (rad), on
/// the assembly branch of the nominal configuration at `near` (a rotation within a few
/// hundredths of a radian of the built one; a measured orientation serves).
///
/// ```
/// use uru3::calibration::{built::built_pose, geometry::GeometryErrors};
/// use uru3::prelude::*;
/// use uru3::kinematics::ik::actuator_angles;
/// let m = Mechanism::spec_reference([Elbow::Plus; 3]);
/// let r = Pose::new(0.3, 0.5, 0.9).rotation();
/// let readings = actuator_angles(&inverse_kinematics(&m, &r).unwrap());
/// // The nominal mechanism goes where its inverse kinematics says, O stays at O.
/// let p = built_pose(&m, &GeometryErrors::default(), readings, &r).unwrap();
/// assert!((p.rotation - r).norm() < 1e-12 && p.center_displacement.norm() < 1e-13);
/// ```
pub fn built_pose(
    mech: &Mechanism,
    errors: &GeometryErrors,
    readings: [f64; 3],
    near: &Matrix3<f64>,
) -> Result<BuiltPose, BuiltError> {
    let (cfg, _, d) = solve(mech, errors, readings, near)?;
    Ok(pose_of(mech, &cfg, &d))
}

/// [`built_pose`] with its derivatives in every geometric error and every reading: the exact
/// derivative of the re-closed loops (the implicit function theorem on the closure equations,
/// each element moving along its twist carried to where the chain has it).
pub fn built_derivatives(
    mech: &Mechanism,
    errors: &GeometryErrors,
    readings: [f64; 3],
    near: &Matrix3<f64>,
) -> Result<BuiltDerivatives, BuiltError> {
    let (cfg, els, d) = solve(mech, errors, readings, near)?;
    let lin = closure_linearisation(&cfg, &slots(&els, 1.0), &d).ok_or(BuiltError::Singular)?;
    let mut out = BuiltDerivatives {
        pose: pose_of(mech, &cfg, &d),
        errors: SMatrix::zeros(),
        readings: SMatrix::zeros(),
    };
    let mut at: Option<(usize, usize, Transform)> = None;
    for e in &els {
        // The chain in front of this element: the slot's prefix, then the slot's elements
        // before it.
        let prefix = match at {
            Some((limb, slot, p)) if limb == e.limb && slot == e.slot => p,
            _ => *lin.prefix(e.limb, e.slot),
        };
        let spatial = prefix.adjoint(&e.twist);
        let mut column = lin
            .platform_twist(e.limb, &spatial)
            .ok_or(BuiltError::Singular)?;
        // The twist's linear part moves the body point at O; the platform point that was at
        // O is `center_displacement` away from it.
        let omega = column.fixed_rows::<3>(0).into_owned();
        let shift = omega.cross(&d.center_displacement);
        for r in 0..3 {
            column[3 + r] += shift[r];
        }
        match e.column {
            Column::Reading(i) => out.readings.set_column(i, &column),
            Column::Error(j) => out.errors.set_column(j, &column),
        }
        at = Some((
            e.limb,
            e.slot,
            prefix.compose(&Transform::exp(&e.twist, e.value)),
        ));
    }
    Ok(out)
}

/// The encoder readings (rad) that put the built mechanism `errors` at the orientation
/// `wanted` (P in B): the built mechanism's inverse kinematics, by Newton on the readings from
/// the nominal inverse kinematics of `wanted` (the orientation error `log(R W⁻¹)` against its
/// exact derivative in the readings). Stops when the error is below 1e-14 rad.
pub fn compensated_readings(
    mech: &Mechanism,
    errors: &GeometryErrors,
    wanted: &Matrix3<f64>,
) -> Result<[f64; 3], BuiltError> {
    let mut readings = actuator_angles(&inverse_kinematics(mech, wanted)?);
    let mut near = *wanted;
    let mut angle = f64::INFINITY;
    let iterations = 20;
    for _ in 0..iterations {
        let d = built_derivatives(mech, errors, readings, &near)?;
        let phi = Transform {
            rotation: d.pose.rotation * wanted.transpose(),
            translation: Vector3::zeros(),
        }
        .log()
        .angular;
        angle = phi.norm();
        if angle <= 1e-14 {
            return Ok(readings);
        }
        let a: Matrix3<f64> = d.readings.fixed_view::<3, 3>(0, 0).into_owned();
        let step = a.lu().solve(&phi).ok_or(BuiltError::Singular)?;
        for (r, s) in readings.iter_mut().zip(step.iter()) {
            *r -= s;
        }
        near = d.pose.rotation;
    }
    Err(BuiltError::NotReached { angle, iterations })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accuracy::tolerance::ToleranceModel;
    use crate::kinematics::ik::inverse_kinematics_at;
    use crate::model::mechanism::Elbow;
    use crate::model::pose::Pose;
    use crate::model::tolerances::Tolerance;
    use crate::test_support::reference_mechanism;
    use approx::assert_relative_eq;
    use rand::{Rng, SeedableRng};

    fn random_errors(seed: u64, size: f64) -> GeometryErrors {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut e = GeometryErrors::default();
        for v in e.values.iter_mut() {
            *v = size * rng.gen_range(-1.0..1.0);
        }
        e
    }

    /// The rotation angle between two close rotations (from the skew part: exact to roundoff
    /// for small angles, where `acos` of the trace is not).
    fn rotation_angle(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
        let d = a * b.transpose();
        (d - d.transpose()).norm() / 8f64.sqrt()
    }

    /// At the readings of a nominal configuration, the built pose equals the tolerance model's
    /// exact re-closure at that configuration (same elements, same order): two routes to one
    /// physical mechanism.
    #[test]
    fn built_pose_is_the_tolerance_models_reclosure() {
        let m = reference_mechanism([Elbow::Plus; 3]);
        for (k, pose) in [Pose::new(0.3, 0.5, 0.9), Pose::new(4.5, 0.05, 1.2)]
            .iter()
            .enumerate()
        {
            let e = random_errors(k as u64, 1e-4);
            let cfg = inverse_kinematics_at(&m, pose).unwrap();
            let tm = ToleranceModel::new(&m, pose, &Tolerance::with_angle(1e-4)).unwrap();
            let d = tm.exact(&e.values).unwrap();
            let p = built_pose(&m, &e, actuator_angles(&cfg), &cfg.rotation).unwrap();
            assert_relative_eq!(
                p.center_displacement,
                d.center_displacement,
                epsilon = 1e-15
            );
            assert_relative_eq!(
                p.rotation,
                d.transform.rotation * cfg.rotation,
                epsilon = 1e-14
            );
        }
    }

    /// The same physical mechanism whatever nominal configuration its chains are written
    /// about: the pose at a reading does not depend on `near` (anything within the re-centring
    /// range), to roundoff.
    #[test]
    fn built_pose_does_not_depend_on_the_configuration_it_is_written_about() {
        let m = reference_mechanism([Elbow::Plus; 3]);
        let e = random_errors(7, 3e-4);
        let r = Pose::new(0.3, 0.5, 0.9).rotation();
        let readings = actuator_angles(&inverse_kinematics(&m, &r).unwrap());
        let a = built_pose(&m, &e, readings, &r).unwrap();
        for near in [Pose::new(0.31, 0.49, 0.9), Pose::new(0.25, 0.56, 0.8)] {
            let b = built_pose(&m, &e, readings, &near.rotation()).unwrap();
            assert!(rotation_angle(&a.rotation, &b.rotation) < 1e-12);
            assert_relative_eq!(a.center, b.center, epsilon = 1e-12);
        }
    }

    /// The compensated readings put the built mechanism at the wanted orientation (checked by
    /// its forward re-closure), and differ from the nominal ones by about the errors.
    #[test]
    fn compensated_readings_reach_the_wanted_orientation() {
        let m = reference_mechanism([Elbow::Plus; 3]);
        for seed in 0..4 {
            let e = random_errors(seed, 2e-4);
            let wanted = Pose::new(0.3 + seed as f64, 0.5, 0.9).rotation();
            let r = compensated_readings(&m, &e, &wanted).unwrap();
            let p = built_pose(&m, &e, r, &wanted).unwrap();
            assert!(rotation_angle(&p.rotation, &wanted) < 1e-13);
            let nominal = actuator_angles(&inverse_kinematics(&m, &wanted).unwrap());
            let moved: f64 = r.iter().zip(&nominal).map(|(a, b)| (a - b).abs()).sum();
            assert!(moved > 1e-6 && moved < 1e-2, "{moved}");
        }
    }

    /// The derivatives against central differences of the exact pose, for every error and
    /// every reading, at random built mechanisms.
    #[test]
    fn derivatives_match_finite_differences() {
        let m = reference_mechanism([Elbow::Minus; 3]);
        let r = Pose::new(2.0, 1.1, -0.4).rotation();
        let readings = actuator_angles(&inverse_kinematics(&m, &r).unwrap());
        for seed in 0..3 {
            let e = random_errors(seed, 5e-4);
            let d = built_derivatives(&m, &e, readings, &r).unwrap();
            let h = 1e-6;
            let diff = |plus: &BuiltPose, minus: &BuiltPose| {
                let dr = plus.rotation * minus.rotation.transpose();
                let w = Transform {
                    rotation: dr,
                    translation: Vector3::zeros(),
                }
                .log()
                .angular;
                (w / (2.0 * h), (plus.center - minus.center) / (2.0 * h))
            };
            let scale = d.errors.norm() / 10.0;
            for j in 0..PARAMETER_COUNT {
                let (mut a, mut b) = (e, e);
                a.values[j] += h;
                b.values[j] -= h;
                let (w, v) = diff(
                    &built_pose(&m, &a, readings, &r).unwrap(),
                    &built_pose(&m, &b, readings, &r).unwrap(),
                );
                let col = d.errors.column(j);
                assert!((col.fixed_rows::<3>(0) - w).norm() < 1e-8 * scale, "{j} ω");
                assert!((col.fixed_rows::<3>(3) - v).norm() < 1e-8 * scale, "{j} p");
            }
            for i in 0..3 {
                let (mut a, mut b) = (readings, readings);
                a[i] += h;
                b[i] -= h;
                let (w, v) = diff(
                    &built_pose(&m, &e, a, &r).unwrap(),
                    &built_pose(&m, &e, b, &r).unwrap(),
                );
                let col = d.readings.column(i);
                assert!(
                    (col.fixed_rows::<3>(0) - w).norm() < 1e-8 * scale,
                    "reading {i}"
                );
                assert!(
                    (col.fixed_rows::<3>(3) - v).norm() < 1e-8 * scale,
                    "reading {i}"
                );
            }
        }
    }
}
