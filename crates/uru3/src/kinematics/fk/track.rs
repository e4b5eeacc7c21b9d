//! Tracking one assembly mode along a path of actuated angles: the predictor-corrector
//! [`Tracker`], its options, its points and the errors that name where a mode ends.

use super::equations::{correct, limb_axis_sign, sign_of};
use super::*;
use crate::kinematics::ik::{middle_joints, IkError};
use crate::kinematics::singularity::{actuation_matrix_of, constraint_matrix_of};
use crate::model::mechanism::{Elbow, Mechanism};
use crate::model::modes::Signs;
use crate::model::pose::{wrap_angle, Pose};
use nalgebra::{Matrix3, Rotation3, Vector3};

/// Settings of the [`Tracker`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackOptions {
    /// Residual `max |n_i·R v_i|` that ends the corrector.
    pub tolerance: f64,
    /// Most corrector iterations per step.
    pub corrector_iterations: usize,
    /// Smallest step, as a fraction `2^-max_halvings` of the segment between two path samples.
    pub max_halvings: u32,
    /// Smallest admissible `|det M|` along the path (actuation singularity below).
    pub min_det_m: f64,
    /// Smallest admissible `|det Q|` along the path (constraint singularity below).
    pub min_det_q: f64,
    /// Largest rotation (rad) by which the start may be corrected onto the first sample.
    pub max_start_correction: f64,
}

impl Default for TrackOptions {
    /// Tolerance 1e-13, 8 corrector iterations, 30 halvings, determinant floors 1e-6, start
    /// correction up to 1e-3 rad.
    fn default() -> Self {
        Self {
            tolerance: RESIDUAL_TOLERANCE,
            corrector_iterations: 8,
            max_halvings: 30,
            min_det_m: 1e-6,
            min_det_q: 1e-6,
            max_start_correction: 1e-3,
        }
    }
}

/// Why the tracker cannot continue. `step` is the 0-based index of the path sample being
/// approached; `fraction` where along the segment from the previous sample (0..1] the rejected
/// point lies (after step halving, just past the last point reached).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrackError {
    /// An actuated angle of the sample is NaN or infinite.
    #[error("step {step}: the actuated angles are not finite")]
    NotFinite {
        /// Sample index.
        step: usize,
    },
    /// The start orientation is not an assembly at the first sample.
    #[error(
        "step 0: the start orientation is not an assembly of the first actuated angles: Newton's \
         method moved it by {correction:.3e} rad (at most {allowed:.1e}) to residual {residual:.3e}"
    )]
    Start {
        /// How far the corrector moved the start, rad.
        correction: f64,
        /// The largest admissible correction, rad.
        allowed: f64,
        /// The residual reached.
        residual: f64,
    },
    /// `det M` came within the floor or changed sign: an actuation singularity, where this
    /// assembly mode meets another and cannot be followed.
    #[error(
        "step {step} (at {fraction:.6} of the segment from the previous sample): actuation singularity, \
         det M = {det_m:.3e} (the mode keeps sign {sign})"
    )]
    ActuationSingular {
        /// Sample index.
        step: usize,
        /// Fraction of the segment reached.
        fraction: f64,
        /// `det M` at the rejected point.
        det_m: f64,
        /// Sign the mode keeps.
        sign: i8,
    },
    /// `det Q` came within the floor or changed sign: a constraint singularity.
    #[error(
        "step {step} (at {fraction:.6} of the segment from the previous sample): constraint \
         singularity, det Q = {det_q:.3e} (the mode keeps sign {sign})"
    )]
    ConstraintSingular {
        /// Sample index.
        step: usize,
        /// Fraction of the segment reached.
        fraction: f64,
        /// `det Q` at the rejected point.
        det_q: f64,
        /// Sign the mode keeps.
        sign: i8,
    },
    /// A limb lost its reach.
    #[error(
        "step {step} (at {fraction:.6} of the segment from the previous sample): limb {limb_number} \
         cannot reach, |U2 - U1| = {distance:.6} is outside [{min:.6}, {max:.6}]"
    )]
    Unreachable {
        /// Sample index.
        step: usize,
        /// Fraction of the segment reached.
        fraction: f64,
        /// Limb number 1–3.
        limb_number: usize,
        /// `|U2 − U1|`.
        distance: f64,
        /// `|l2 − l3|`.
        min: f64,
        /// `l2 + l3`.
        max: f64,
    },
    /// A limb became singular (`w1 ∥ w5`) or its joint-2 axis flipped through one.
    #[error(
        "step {step} (at {fraction:.6} of the segment from the previous sample): limb {limb_number} \
         is singular, |w1 x w5| = {measure:.3e}"
    )]
    LimbSingular {
        /// Sample index.
        step: usize,
        /// Fraction of the segment reached.
        fraction: f64,
        /// Limb number 1–3.
        limb_number: usize,
        /// `|w1 × w5|`.
        measure: f64,
    },
    /// The corrector did not converge even on the smallest step.
    #[error(
        "step {step} (at {fraction:.6} of the segment from the previous sample): the corrector did not \
         converge on the smallest step (residual {residual:.3e})"
    )]
    NoConvergence {
        /// Sample index.
        step: usize,
        /// Fraction of the segment reached.
        fraction: f64,
        /// Residual reached.
        residual: f64,
    },
}

/// One tracked sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackPoint {
    /// Actuated angles of the sample, rad.
    pub theta: [f64; 3],
    /// Platform rotation.
    pub rotation: Matrix3<f64>,
    /// Z-X-Z angles of the rotation.
    pub pose: Pose,
    /// Canonical `det Q` (CONVENTIONS §2).
    pub det_q: f64,
    /// Canonical `det M` (CONVENTIONS §2).
    pub det_m: f64,
}

/// Below this `|det M|` a corrector failure on the smallest step is reported as an actuation
/// singularity rather than as a convergence failure.
const FOLD_DET_M: f64 = 1e-3;

/// Why a step was rejected (before the step index is attached).
enum Rejection {
    Actuation(f64),
    Constraint(f64),
    NoConvergence(f64),
    Unreachable {
        limb_number: usize,
        distance: f64,
        min: f64,
        max: f64,
    },
    LimbSingular {
        limb_number: usize,
        measure: f64,
    },
}

/// Follows one assembly mode (axis signs, hence canonical elbows, and the signs of the
/// canonical `det Q`, `det M`) of the design along a path of actuated angles. Consecutive
/// samples are joined by the shorter arc of each actuated angle. An axis sign can only change
/// through a limb singularity (`w1 ∥ w5`), which ends the path.
#[derive(Debug, Clone)]
pub struct Tracker<'a> {
    mech: &'a Mechanism,
    options: TrackOptions,
    theta: [f64; 3],
    rotation: Matrix3<f64>,
    axis_signs: [i8; 3],
    signs: Signs,
    step: usize,
}

impl<'a> Tracker<'a> {
    /// Start at the actuated angles `theta0` from the orientation `start`, which Newton's
    /// method corrects onto an assembly of `theta0` (by at most `max_start_correction`). Its
    /// axis signs and the signs of `det Q` and `det M` there are the mode that is kept.
    pub fn new(
        mech: &'a Mechanism,
        theta0: [f64; 3],
        start: &Matrix3<f64>,
        options: TrackOptions,
    ) -> Result<(Self, TrackPoint), TrackError> {
        if theta0.iter().any(|t| !t.is_finite()) || start.iter().any(|x| !x.is_finite()) {
            return Err(TrackError::NotFinite { step: 0 });
        }
        let n = limb_normals(mech, theta0);
        let c = correct(mech, &n, start, options.tolerance, 20);
        if !c.converged || c.moved > options.max_start_correction {
            return Err(TrackError::Start {
                correction: c.moved,
                allowed: options.max_start_correction,
                residual: c.residual,
            });
        }
        let mut axis_signs = [1i8; 3];
        for (i, th) in theta0.iter().enumerate() {
            if let Ok((_, s)) = limb_axis_sign(mech, &c.rotation, *th, i) {
                axis_signs[i] = s;
            }
        }
        let mut t = Self {
            mech,
            options,
            theta: theta0,
            rotation: c.rotation,
            axis_signs,
            signs: Signs { det_q: 1, det_m: 1 },
            step: 0,
        };
        let (det_q, det_m) = t
            .check(&c.rotation, &n, theta0, false)
            .map_err(|e| t.error(e, 0.0))?;
        t.signs = signs_of(det_q, det_m);
        t.check(&c.rotation, &n, theta0, true)
            .map_err(|e| t.error(e, 0.0))?;
        let p0 = t.point();
        Ok((t, p0))
    }

    /// The signs of the canonical `det Q` and `det M` that this tracker keeps.
    pub fn signs(&self) -> Signs {
        self.signs
    }

    /// The axis signs that this tracker keeps ([`FkSolution::axis_signs`]).
    pub fn axis_signs(&self) -> [i8; 3] {
        self.axis_signs
    }

    /// The canonical elbows of the mode followed ([`FkSolution::elbows`]).
    pub fn elbows(&self) -> [Elbow; 3] {
        canonical_elbows(self.mech.elbows(), self.axis_signs)
    }

    /// `s1·s2·s3`: the factor from determinants built on the actuator axes `n_i` to the
    /// canonical ones (module docs).
    fn axis_parity(&self) -> f64 {
        self.axis_signs.iter().map(|&s| f64::from(s)).product()
    }

    /// The current rotation.
    pub fn rotation(&self) -> Matrix3<f64> {
        self.rotation
    }

    fn point(&self) -> TrackPoint {
        let n = limb_normals(self.mech, self.theta);
        let w5 = [0, 1, 2].map(|i| self.rotation * self.mech.w5_platform(i));
        TrackPoint {
            theta: self.theta,
            rotation: self.rotation,
            pose: Pose::from_rotation(&self.rotation),
            det_q: self.axis_parity() * constraint_matrix_of(&n).determinant(),
            det_m: self.axis_parity() * actuation_matrix_of(&n, &w5).determinant(),
        }
    }

    fn error(&self, r: Rejection, fraction: f64) -> TrackError {
        let step = self.step;
        match r {
            Rejection::Actuation(det_m) => TrackError::ActuationSingular {
                step,
                fraction,
                det_m,
                sign: self.signs.det_m,
            },
            Rejection::Constraint(det_q) => TrackError::ConstraintSingular {
                step,
                fraction,
                det_q,
                sign: self.signs.det_q,
            },
            Rejection::NoConvergence(residual) => TrackError::NoConvergence {
                step,
                fraction,
                residual,
            },
            Rejection::Unreachable {
                limb_number,
                distance,
                min,
                max,
            } => TrackError::Unreachable {
                step,
                fraction,
                limb_number,
                distance,
                min,
                max,
            },
            Rejection::LimbSingular {
                limb_number,
                measure,
            } => TrackError::LimbSingular {
                step,
                fraction,
                limb_number,
                measure,
            },
        }
    }

    /// A corrector that fails on the smallest step next to a nearly singular `M` has met a
    /// fold of the mode (two assemblies merge and leave the reals): an actuation singularity.
    fn diagnose(&self, reason: Rejection) -> Rejection {
        match reason {
            Rejection::NoConvergence(_) => {
                let det_m = self.point().det_m;
                if det_m.abs() < FOLD_DET_M {
                    Rejection::Actuation(det_m)
                } else {
                    reason
                }
            }
            other => other,
        }
    }

    /// Check an assembly candidate: limbs regular with the mode's axis signs at `theta`, in
    /// reach, and (when `mode`) the canonical determinants above their floors with the mode's
    /// signs. Returns the canonical `(det Q, det M)`.
    fn check(
        &self,
        r: &Matrix3<f64>,
        n: &[Vector3<f64>; 3],
        theta: [f64; 3],
        mode: bool,
    ) -> Result<(f64, f64), Rejection> {
        let mech = self.mech;
        for (i, th) in theta.iter().enumerate() {
            let (axes, sign) = limb_axis_sign(mech, r, *th, i).map_err(|e| match e {
                IkError::LimbSingular {
                    limb_number,
                    measure,
                } => Rejection::LimbSingular {
                    limb_number,
                    measure,
                },
                _ => Rejection::NoConvergence(f64::INFINITY),
            })?;
            if sign != self.axis_signs[i] {
                // The axis flipped: the path went through w1 ∥ w5.
                return Err(Rejection::LimbSingular {
                    limb_number: i + 1,
                    measure: axes.limb_measure,
                });
            }
            if let Err(IkError::Unreachable {
                limb_number,
                distance,
                min,
                max,
            }) = middle_joints(mech, &axes, i)
            {
                return Err(Rejection::Unreachable {
                    limb_number,
                    distance,
                    min,
                    max,
                });
            }
        }
        let w5 = [0, 1, 2].map(|i| r * mech.w5_platform(i));
        let det_m = self.axis_parity() * actuation_matrix_of(n, &w5).determinant();
        let det_q = self.axis_parity() * constraint_matrix_of(n).determinant();
        if mode {
            if det_m.abs() < self.options.min_det_m || sign_of(det_m) != self.signs.det_m {
                return Err(Rejection::Actuation(det_m));
            }
            if det_q.abs() < self.options.min_det_q || sign_of(det_q) != self.signs.det_q {
                return Err(Rejection::Constraint(det_q));
            }
        }
        Ok((det_q, det_m))
    }

    /// One predictor-corrector step from `theta_a` (the current rotation) to `theta_b`.
    fn try_step(
        &self,
        theta_a: [f64; 3],
        theta_b: [f64; 3],
    ) -> Result<Matrix3<f64>, (Rejection, bool)> {
        let mech = self.mech;
        let r = self.rotation;
        let n_a = limb_normals(mech, theta_a);
        let w5 = [0, 1, 2].map(|i| r * mech.w5_platform(i));
        let m = actuation_matrix_of(&n_a, &w5);
        // Tangent: M ω = diag(w1i·m_i) Δθ.
        let rhs = Vector3::from_fn(|i, _| {
            let mi = m.row(i).transpose();
            mech.w1(i).dot(&mi) * (theta_b[i] - theta_a[i])
        });
        let omega = m
            .lu()
            .solve(&rhs)
            .ok_or((Rejection::Actuation(m.determinant()), true))?;
        let predicted = Rotation3::new(omega).into_inner() * r;
        let n_b = limb_normals(mech, theta_b);
        let c = correct(
            mech,
            &n_b,
            &predicted,
            self.options.tolerance,
            self.options.corrector_iterations,
        );
        if !c.converged {
            return Err((Rejection::NoConvergence(c.residual), true));
        }
        // A corrector that moves as far as the predictor did may have jumped to another branch.
        if c.moved > 0.25 * omega.norm() + 1e-10 {
            return Err((Rejection::NoConvergence(c.residual), true));
        }
        // Reach and limb singularities are properties of the path, not of the step: no halving.
        match self.check(&c.rotation, &n_b, theta_b, true) {
            Ok(_) => Ok(c.rotation),
            Err(e @ (Rejection::Unreachable { .. } | Rejection::LimbSingular { .. })) => {
                Err((e, false))
            }
            Err(e) => Err((e, true)),
        }
    }

    /// Follow the mode to the next sample `theta` (rad).
    pub fn advance(&mut self, theta: [f64; 3]) -> Result<TrackPoint, TrackError> {
        self.step += 1;
        if theta.iter().any(|t| !t.is_finite()) {
            return Err(TrackError::NotFinite { step: self.step });
        }
        let from = self.theta;
        let delta = [0, 1, 2].map(|i| wrap_angle(theta[i] - from[i]));
        let at = |s: f64| [0, 1, 2].map(|i| from[i] + s * delta[i]);
        let min_step = 0.5f64.powi(self.options.max_halvings as i32);
        let (mut s, mut h) = (0.0f64, 1.0f64);
        while s < 1.0 {
            let ds = h.min(1.0 - s);
            let next = if s + ds >= 1.0 { 1.0 } else { s + ds };
            match self.try_step(at(s), at(next)) {
                Ok(r) => {
                    // One Newton step of the polar decomposition keeps R orthogonal.
                    self.rotation = 1.5 * r - 0.5 * r * r.transpose() * r;
                    self.theta = at(next);
                    s = next;
                    h = (2.0 * h).min(1.0);
                }
                Err((reason, retry)) => {
                    h *= 0.5;
                    if !retry || h < min_step {
                        return Err(self.error(self.diagnose(reason), next));
                    }
                }
            }
        }
        self.theta = theta;
        Ok(self.point())
    }
}

/// Track one assembly mode along the path `theta` (at least one sample) from the orientation
/// `start` near an assembly of `theta[0]`: one [`TrackPoint`] per sample.
pub fn track_path(
    mech: &Mechanism,
    theta: &[[f64; 3]],
    start: &Matrix3<f64>,
    options: TrackOptions,
) -> Result<Vec<TrackPoint>, TrackError> {
    let Some((first, rest)) = theta.split_first() else {
        return Ok(Vec::new());
    };
    let (mut tracker, p0) = Tracker::new(mech, *first, start, options)?;
    let mut out = Vec::with_capacity(theta.len());
    out.push(p0);
    for th in rest {
        out.push(tracker.advance(*th)?);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::super::equations::rotation_of;
    use super::super::reference_design;
    use super::*;
    use crate::kinematics::ik::{actuated_angle, inverse_kinematics, limb_axes};
    use crate::kinematics::ik::{actuator_angles, inverse_kinematics_at};
    use crate::kinematics::singularity::singularity_measures;
    use crate::model::mechanism::Elbow;
    use nalgebra::Vector4;
    use std::f64::consts::TAU;

    /// The actuated angles of any rotation where the limbs are regular, reach or not: the
    /// canonical axes of IK (CONVENTIONS §3) without the middle joints.
    fn theta_of(m: &Mechanism, r: &Matrix3<f64>) -> Option<[f64; 3]> {
        let mut t = [0.0; 3];
        for (i, ti) in t.iter_mut().enumerate() {
            let axes = limb_axes(m, r, i).ok()?;
            *ti = actuated_angle(&axes.w1, &axes.w2, i);
        }
        Some(t)
    }

    /// The tracker starts on an assembly whose limb closes with the other elbow (axis sign
    /// −1) and follows it: at every sample the tracked orientation is one of FK's solutions,
    /// with the same axis signs and canonical determinants.
    #[test]
    fn tracker_follows_an_assembly_with_a_flipped_axis() {
        let angle = (1.0f64 / 2.0f64.sqrt()).atan();
        let m = Mechanism::try_new(1.0, 0.8, angle, angle, 3.0, 3.0, [Elbow::Plus; 3]).unwrap();
        let r = rotation_of(&Vector4::new(1.0, 1.0 / 5.0, -1.0 / 3.0, 1.0 / 7.0));
        let theta0 = actuator_angles(&inverse_kinematics(&m, &r).unwrap());
        let fk = forward_kinematics(&m, theta0).unwrap();
        let start = fk
            .solutions
            .iter()
            .find(|s| s.axis_signs.contains(&-1))
            .expect("a flipped assembly");
        let path: Vec<[f64; 3]> = (0..=20)
            .map(|k| {
                let t = 0.002 * k as f64;
                [theta0[0] + t, theta0[1] - t, theta0[2] + 0.5 * t]
            })
            .collect();
        let (mut tracker, p0) =
            Tracker::new(&m, path[0], &start.rotation, TrackOptions::default()).unwrap();
        assert_eq!(tracker.axis_signs(), start.axis_signs);
        assert_eq!(tracker.elbows(), start.elbows);
        assert!((p0.det_q - start.det_q).abs() < 1e-9 && (p0.det_m - start.det_m).abs() < 1e-9);
        for th in &path[1..] {
            let p = tracker.advance(*th).unwrap();
            let fk = forward_kinematics(&m, *th).unwrap();
            let s = fk
                .solutions
                .iter()
                .find(|s| (s.rotation - p.rotation).norm() < 1e-9)
                .expect("the tracked orientation is an FK solution");
            assert_eq!(s.axis_signs, start.axis_signs);
            assert!((s.det_q - p.det_q).abs() < 1e-9 && (s.det_m - p.det_m).abs() < 1e-9);
        }
    }

    /// A smooth pose path, its actuated angles by IK, and the tracker from a slightly
    /// disturbed start: the tracked orientations are the path's to 1e-9.
    #[test]
    fn tracker_reproduces_a_smooth_pose_path() {
        let m = reference_design();
        let poses: Vec<Pose> = (0..=200)
            .map(|k| {
                let t = k as f64 / 200.0;
                Pose::new(0.3 + 2.0 * t, 0.5 + 0.3 * (TAU * t).sin(), 0.9 - 0.5 * t)
            })
            .collect();
        let cfgs: Vec<_> = poses
            .iter()
            .map(|p| inverse_kinematics_at(&m, p).unwrap())
            .collect();
        for c in &cfgs {
            let s = singularity_measures(c);
            assert!(s.det_m.abs() > 0.05 && s.det_q.abs() > 0.05);
        }
        let theta: Vec<[f64; 3]> = cfgs.iter().map(actuator_angles).collect();
        let start = Rotation3::new(Vector3::new(3e-7, -2e-7, 4e-7)).into_inner() * cfgs[0].rotation;
        let tracked = track_path(&m, &theta, &start, TrackOptions::default()).unwrap();
        assert_eq!(tracked.len(), poses.len());
        let worst = tracked
            .iter()
            .zip(&cfgs)
            .map(|(t, c)| (t.rotation - c.rotation).norm())
            .fold(0.0, f64::max);
        assert!(worst < 1e-9, "worst tracking error {worst:e}");
        // Coarse samples (every 20th) need the step control and still land on the path.
        let coarse: Vec<[f64; 3]> = theta.iter().step_by(20).copied().collect();
        let tracked = track_path(&m, &coarse, &cfgs[0].rotation, TrackOptions::default()).unwrap();
        for (t, c) in tracked.iter().zip(cfgs.iter().step_by(20)) {
            assert!((t.rotation - c.rotation).norm() < 1e-9);
        }
    }

    /// A pose path that leaves the reach (a design with short legs): the tracker stops at the
    /// first sample out of reach and names the limb that IK names.
    #[test]
    fn tracker_names_the_step_where_reach_is_lost() {
        let m = Mechanism::try_new(
            1.0,
            0.8,
            55f64.to_radians(),
            0.1,
            1.0,
            1.0,
            [Elbow::Plus; 3],
        )
        .unwrap();
        let poses: Vec<Pose> = (0..=100)
            .map(|k| Pose::new(1.0, 0.05 + 0.95 * k as f64 / 100.0, 0.6))
            .collect();
        let first_out = poses
            .iter()
            .position(|p| inverse_kinematics_at(&m, p).is_err())
            .expect("the path leaves the reach");
        let limb = match inverse_kinematics_at(&m, &poses[first_out]) {
            Err(IkError::Unreachable { limb_number, .. }) => limb_number,
            other => panic!("expected unreachable, got {other:?}"),
        };
        assert!(first_out > 2);
        for p in &poses[..first_out] {
            let s = singularity_measures(&inverse_kinematics_at(&m, p).unwrap());
            assert!(s.det_m.abs() > 1e-3 && s.det_q.abs() > 1e-3, "{p:?}");
        }
        let theta: Vec<[f64; 3]> = poses
            .iter()
            .map(|p| theta_of(&m, &p.rotation()).unwrap())
            .collect();
        match track_path(&m, &theta, &poses[0].rotation(), TrackOptions::default()) {
            Err(TrackError::Unreachable {
                step, limb_number, ..
            }) => {
                assert_eq!(step, first_out);
                assert_eq!(limb_number, limb);
            }
            other => panic!("expected unreachable at {first_out}, got {other:?}"),
        }
    }

    /// A point R* of `det M = 0` (bisection along a tilt ray), and a path of actuated angles
    /// through its actuated angles θ* along the normal of the fold. On one side FK has two
    /// solutions near R* (of opposite det M), on the other none: the count changes by two.
    /// Tracking either of the two towards the fold stops there with an actuation singularity.
    #[test]
    fn tracker_stops_at_a_fold_of_the_mode() {
        let m = reference_design();
        let measures = |p: &Pose| {
            inverse_kinematics_at(&m, p)
                .ok()
                .map(|c| singularity_measures(&c))
        };
        let ray = |z: f64, sigma: f64, tilt: f64| {
            crate::model::pose::TiltTorsion {
                azimuth: z,
                tilt,
                torsion: sigma,
            }
            .to_pose()
        };
        // A ray whose det M changes sign between two regular samples.
        let (z, sigma, mut lo, mut hi) = (0..24)
            .flat_map(|a| (0..12).map(move |s| (TAU * a as f64 / 24.0, TAU * s as f64 / 12.0)))
            .find_map(|(z, sigma)| {
                (1..=100).find_map(|k| {
                    let (t0, t1) = (1.3 * (k - 1) as f64 / 100.0, 1.3 * k as f64 / 100.0);
                    let (a, b) = (measures(&ray(z, sigma, t0))?, measures(&ray(z, sigma, t1))?);
                    let regular = |s: &crate::kinematics::singularity::SingularityMeasures| {
                        s.det_q.abs() > 0.05 && s.min_limb_measure() > 0.05
                    };
                    (a.det_m.signum() != b.det_m.signum() && regular(&a) && regular(&b))
                        .then_some((z, sigma, t0, t1))
                })
            })
            .expect("some ray crosses det M = 0");
        let det_m_at = |t: f64| measures(&ray(z, sigma, t)).unwrap().det_m;
        let s_lo = det_m_at(lo).signum();
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if det_m_at(mid).signum() == s_lo {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let cfg = inverse_kinematics_at(&m, &ray(z, sigma, lo)).unwrap();
        let r_star = cfg.rotation;
        assert!(singularity_measures(&cfg).det_m.abs() < 1e-12);
        let theta_star = actuator_angles(&cfg);
        let mm = crate::kinematics::singularity::actuation_matrix(&cfg);
        let svd = mm.svd(true, false);
        let k = svd.singular_values.imin();
        let u = svd.u.unwrap().column(k).into_owned();
        // Normal of the fold in actuator space: ν = diag(w1i·m_i) u with Mᵀu = 0.
        let nu = Vector3::from_fn(|i, _| mm.row(i).transpose().dot(&m.w1(i)) * u[i]).normalize();
        // At θ* itself the two are one double root: reported once, with multiplicity 2, and
        // the count is not certified.
        let at_fold = forward_kinematics(&m, theta_star).unwrap();
        let double = at_fold
            .solutions
            .iter()
            .find(|s| (s.rotation - r_star).norm() < 1e-6)
            .expect("the double root at the fold");
        assert_eq!(double.multiplicity, 2);
        assert!(double.det_m.abs() < 1e-6);
        let reason = at_fold.certificate.incomplete_reason().unwrap();
        assert!(reason.contains("coincide"), "{reason}");
        let eps = 1e-3;
        let near = |theta: [f64; 3]| -> Vec<FkSolution> {
            forward_kinematics(&m, theta)
                .unwrap()
                .solutions
                .into_iter()
                .filter(|s| (s.rotation - r_star).norm() < 0.2)
                .collect()
        };
        let shifted = |d: f64| [0, 1, 2].map(|i| theta_star[i] + d * nu[i]);
        let (inside, outside) = (near(shifted(-eps)), near(shifted(eps)));
        let (inside, dir) = if inside.len() == 2 {
            assert!(outside.is_empty(), "{} beyond the fold", outside.len());
            (inside, 1.0)
        } else {
            assert!(inside.is_empty() && outside.len() == 2);
            (outside, -1.0)
        };
        assert_ne!(inside[0].signs.det_m, inside[1].signs.det_m);
        let path: Vec<[f64; 3]> = (0..=20)
            .map(|k| shifted(dir * (-eps + 2.0 * eps * k as f64 / 20.0)))
            .collect();
        for start in &inside {
            match track_path(&m, &path, &start.rotation, TrackOptions::default()) {
                Err(TrackError::ActuationSingular { step, det_m, .. }) => {
                    assert!(step == 10 || step == 11, "stopped at step {step}");
                    assert!(det_m.abs() < 1e-3);
                }
                other => panic!("expected an actuation singularity, got {other:?}"),
            }
        }
    }

    /// A start that is not an assembly is refused with the correction it would need.
    #[test]
    fn tracker_refuses_a_start_off_the_assembly() {
        let m = reference_design();
        let cfg = inverse_kinematics_at(&m, &Pose::new(0.3, 0.5, 0.9)).unwrap();
        let theta = actuator_angles(&cfg);
        let off = Rotation3::new(Vector3::new(0.05, 0.0, 0.0)).into_inner() * cfg.rotation;
        match Tracker::new(&m, theta, &off, TrackOptions::default()) {
            Err(TrackError::Start { correction, .. }) => assert!(correction > 1e-3),
            other => panic!("expected Start, got {:?}", other.map(|t| t.1)),
        }
    }
}
