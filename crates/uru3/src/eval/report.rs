//! One pose's complete evaluation as a serialisable record: what `uru3 eval --json` prints and
//! what every other front end (batch CSV, server) reads from. Numbers that cannot be computed are
//! `None` (JSON `null`) with a [`Status`] and a reason, never NaN or infinity.

use crate::accuracy::error_model::{error_index, k_values, paper_sensitivities};
use crate::kinematics::ik::{inverse_kinematics_at, joint_angles, Configuration, IkError};
use crate::kinematics::singularity::singularity_measures;
use crate::model::mechanism::Mechanism;
use crate::model::outcome::Status;
use crate::model::pose::Pose;

/// One limb at the pose; vectors relative to O in base axes, angles in rad.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct LimbReport {
    /// Limb number 1–3.
    pub limb: usize,
    /// `theta1..theta5` (zero references in [`crate::kinematics::ik`]).
    pub theta: [f64; 5],
    /// Joint-1 axis.
    pub w1: [f64; 3],
    /// Joints 2–4 axis (canonical sign).
    pub w2: [f64; 3],
    /// Joint-5 axis.
    pub w5: [f64; 3],
    /// Base U-joint centre.
    pub u1: [f64; 3],
    /// Middle joint centre.
    pub j3: [f64; 3],
    /// Platform U-joint centre.
    pub u2: [f64; 3],
    /// `|w1 × w5|`.
    pub limb_measure: f64,
    /// `|d2 × d3|`, distance from the elbow singularity (limb stretched or folded).
    pub elbow_measure: f64,
    /// `k_1..k_4` of this limb (length unit): `w2·(p_V × u_V)`, CONVENTIONS §4.
    pub k: [f64; 4],
}

/// The sensitivity matrix of one paper source, eq. 9.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SensitivityReport {
    /// Source m = 1..4.
    pub source: usize,
    /// `S_m`, 6 rows `[Δω (rad); Δp (length)]` × 3 columns (limbs 1–3), per radian of error.
    pub s: [[f64; 3]; 6],
}

/// The full evaluation of one pose: the public record (its summary numbers are the columns of
/// [`crate::eval::schema::NUMBERS`], read with their `of_evaluation`), with the limbs and
/// sensitivities that only `eval --pose` shows.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PoseEvaluation {
    /// The pose evaluated (rad).
    pub pose: Pose,
    /// ok / unreachable / singular.
    pub status: Status,
    /// Why the status is not ok, on one line.
    pub reason: Option<String>,
    /// `ΔEmax / (rp Δθ̄)`, all twelve tolerances at once.
    pub error_index: Option<f64>,
    /// Each paper source's own normalised index, m = 1..4.
    pub per_source: Option<[f64; 4]>,
    /// `ΔEmax` in the design's length unit for its tolerance Δθ̄.
    pub error_max: Option<f64>,
    /// `det Q`.
    pub det_q: Option<f64>,
    /// `det M`.
    pub det_m: Option<f64>,
    /// `det Jx = det M det Q`.
    pub det_jx: Option<f64>,
    /// Smallest `|w1 × w5|` over the limbs.
    pub min_limb_measure: Option<f64>,
    /// Per-limb geometry and joint angles.
    pub limbs: Option<Vec<LimbReport>>,
    /// The four `S_m`.
    pub sensitivities: Option<Vec<SensitivityReport>>,
}

fn arr(v: &nalgebra::Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// How much of the evaluation to fill in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Detail {
    /// Status, index, per-source indices, determinants, limb measure.
    Summary,
    /// Also per-limb geometry and the four `S_m` (general path).
    Full,
}

/// Evaluate one pose. `angle_tolerance` is Δθ̄ (rad), used only for `error_max`.
pub fn evaluate_pose(
    mech: &Mechanism,
    angle_tolerance: f64,
    pose: &Pose,
    detail: Detail,
) -> PoseEvaluation {
    let mut out = evaluate_unguarded(mech, angle_tolerance, pose, detail);
    out.finite_or_named();
    out
}

/// The three limbs of an assembled configuration (vectors relative to O in base axes, angles in
/// rad): `eval --json`'s `limbs`, and the Python package's `ik`.
pub fn limb_reports(cfg: &Configuration) -> Vec<LimbReport> {
    let k = k_values(cfg);
    let theta = joint_angles(cfg);
    cfg.limbs
        .iter()
        .enumerate()
        .map(|(i, l)| LimbReport {
            limb: i + 1,
            theta: theta[i],
            w1: arr(&l.w1),
            w2: arr(&l.w2),
            w5: arr(&l.w5),
            u1: arr(&l.u1),
            j3: arr(&l.j3),
            u2: arr(&l.u2),
            limb_measure: l.limb_measure,
            elbow_measure: l.elbow_measure(),
            k: k[i],
        })
        .collect()
}

/// [`evaluate_pose`] before its last guard.
fn evaluate_unguarded(
    mech: &Mechanism,
    angle_tolerance: f64,
    pose: &Pose,
    detail: Detail,
) -> PoseEvaluation {
    let mut out = PoseEvaluation {
        pose: *pose,
        status: Status::Ok,
        reason: None,
        error_index: None,
        per_source: None,
        error_max: None,
        det_q: None,
        det_m: None,
        det_jx: None,
        min_limb_measure: None,
        limbs: None,
        sensitivities: None,
    };
    let cfg = match inverse_kinematics_at(mech, pose) {
        Ok(c) => c,
        Err(e) => {
            out.status = match e {
                IkError::Unreachable { .. } => Status::Unreachable,
                IkError::LimbSingular { .. } => Status::Singular,
                IkError::NotFinite => Status::Unreachable,
            };
            out.reason = Some(e.to_string());
            return out;
        }
    };
    let s = singularity_measures(&cfg);
    out.det_q = Some(s.det_q);
    out.det_m = Some(s.det_m);
    out.det_jx = Some(s.det_jx);
    out.min_limb_measure = Some(s.min_limb_measure());
    let idx = match error_index(mech, &cfg) {
        Ok(idx) => idx,
        Err(e) => {
            out.status = Status::Singular;
            out.reason = Some(e.to_string());
            return out;
        }
    };
    out.error_index = Some(idx.total);
    out.per_source = Some(idx.per_source);
    out.error_max = Some(idx.total * mech.rp() * angle_tolerance);
    if detail == Detail::Summary {
        return out;
    }
    out.limbs = Some(limb_reports(&cfg));
    // Same regularity test as the index above, so this succeeds whenever it did.
    if let Ok(sm) = paper_sensitivities(&cfg) {
        out.sensitivities = Some(
            sm.iter()
                .enumerate()
                .map(|(m, s)| SensitivityReport {
                    source: m + 1,
                    s: std::array::from_fn(|r| std::array::from_fn(|c| s[(r, c)])),
                })
                .collect(),
        );
    }
    out
}

/// Why a pose whose numbers are not all finite is not `ok`.
pub const NOT_FINITE_REASON: &str =
    "not computable in floating point: a number of the error model at this pose is not finite";

/// Every number of an evaluation (summary, limbs and sensitivities) is finite.
fn evaluation_is_finite(e: &PoseEvaluation) -> bool {
    let some = |v: Option<f64>| v.is_none_or(f64::is_finite);
    let limbs = e.limbs.iter().flatten().all(|l| {
        l.theta
            .iter()
            .chain(&l.w1)
            .chain(&l.w2)
            .chain(&l.w5)
            .chain(&l.u1)
            .chain(&l.j3)
            .chain(&l.u2)
            .chain(&l.k)
            .chain([&l.limb_measure, &l.elbow_measure])
            .all(|x| x.is_finite())
    });
    let sens = e
        .sensitivities
        .iter()
        .flatten()
        .all(|s| s.s.iter().flatten().all(|x| x.is_finite()));
    [
        e.error_index,
        e.error_max,
        e.det_q,
        e.det_m,
        e.det_jx,
        e.min_limb_measure,
    ]
    .into_iter()
    .all(some)
        && e.per_source.is_none_or(|p| p.iter().all(|x| x.is_finite()))
        && limbs
        && sens
}

impl PoseEvaluation {
    /// The last guard of every evaluation path ([`evaluate_pose`] applies it, so `eval --pose`,
    /// `--poses`, `--grid`, `serve` and every caller get it): an `ok` evaluation with a number
    /// that is not finite becomes `singular` with [`NOT_FINITE_REASON`], and its numbers that
    /// are not finite are dropped, so that NaN or infinity is never reported under `ok`. Valid designs (lengths and ratios within the bounds of
    /// [`crate::model::mechanism::MIN_LENGTH`] and [`crate::model::mechanism::MIN_RATIO`]) do not reach it;
    /// it is there so that no path can lie if one does.
    pub fn finite_or_named(&mut self) {
        let e = self;
        if e.status != Status::Ok || evaluation_is_finite(e) {
            return;
        }
        e.status = Status::Singular;
        e.reason = Some(NOT_FINITE_REASON.to_string());
        let keep = |v: &mut Option<f64>| *v = v.filter(|x| x.is_finite());
        for v in [
            &mut e.error_index,
            &mut e.error_max,
            &mut e.det_q,
            &mut e.det_m,
            &mut e.det_jx,
            &mut e.min_limb_measure,
        ] {
            keep(v);
        }
        e.error_index = None;
        e.error_max = None;
        e.per_source = None;
        e.limbs = None;
        e.sensitivities = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::mechanism::Elbow;
    use crate::test_support::reference_mechanism;

    #[test]
    fn reference_pose_is_ok_and_complete() {
        let m = reference_mechanism([Elbow::Plus; 3]);
        let e = evaluate_pose(&m, 1e-4, &Pose::new(0.3, 0.5, 0.9), Detail::Full);
        assert_eq!(e.status, Status::Ok);
        assert!((e.error_index.unwrap() - 10.1660735361).abs() < 1e-9);
        assert!((e.error_max.unwrap() - 10.1660735361e-4).abs() < 1e-13);
        assert_eq!(e.sensitivities.as_ref().unwrap().len(), 4);
        let json = serde_json::to_string(&e);
        assert!(json.is_ok());
    }

    /// An `ok` evaluation with a number that is not finite is never reported under
    /// `ok`: the guard names it and drops the numbers; a finite one is left alone.
    #[test]
    fn non_finite_numbers_are_never_ok() {
        let m = reference_mechanism([Elbow::Plus; 3]);
        let good = evaluate_pose(&m, 1e-4, &Pose::new(0.3, 0.5, 0.9), Detail::Full);
        let mut e = good.clone();
        e.finite_or_named();
        assert_eq!(e, good, "a finite evaluation is left alone");
        for bad in [f64::NAN, f64::INFINITY] {
            let mut e = good.clone();
            e.per_source = Some([1.0, bad, 1.0, 1.0]);
            e.finite_or_named();
            assert_eq!(e.status, Status::Singular);
            assert_eq!(e.reason.as_deref(), Some(NOT_FINITE_REASON));
            assert_eq!((e.error_index, e.per_source), (None, None));
            let mut e = good.clone();
            e.limbs.as_mut().unwrap()[1].k[2] = bad;
            e.finite_or_named();
            assert_eq!(e.status, Status::Singular);
            assert!(e.limbs.is_none() && e.error_index.is_none());
            let json = serde_json::to_string(&e).unwrap();
            assert!(
                !json.contains("NaN") && !json.contains("null,null,null,null"),
                "{json}"
            );
        }
    }

    #[test]
    fn singular_home_is_named_not_nan() {
        let m = reference_mechanism([Elbow::Plus; 3]);
        let e = evaluate_pose(&m, 1e-4, &Pose::new(0.0, 0.0, 0.0), Detail::Full);
        assert_eq!(e.status, Status::Singular);
        assert!(e.error_index.is_none());
        assert!(e.reason.unwrap().contains("det Q"));
    }
}
