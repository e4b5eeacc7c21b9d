//! The answers of the calibration commands: `uru3 prototype`'s summary and truth file, and
//! `uru3 calibrate`'s summary with its verification on held-out rows. Numbers that cannot be
//! computed are `null` under a named key, never NaN; nothing depends on the clock, so a run
//! repeated gives the same bytes.

use nalgebra::{Matrix3, Vector3};
use serde_json::{json, Value};
use uru3::calibration::built::built_pose;
use uru3::calibration::geometry::GeometryErrors;
use uru3::calibration::identifiability::Combination;
use uru3::calibration::identification::{
    rotation_angle, Calibration, CalibrationOptions, RowResidual,
};
use uru3::calibration::measurement::MeasurementSet;
use uru3::calibration::prototype::{Prototype, PrototypeOptions};
use uru3::calibration::verification::{verify, Verification as HeldOutPoses, VerificationError};
use uru3::io::design_file::DesignFile;
use uru3::model::mechanism::Mechanism;
use uru3::model::pose::Pose;
use uru3::model::tolerances::Tolerance;

/// The name of each file of a prototype's output set.
pub const MEASUREMENTS_FILE: &str = "measurements.csv";
/// The marker coordinates (P frame), written when there are markers.
pub const MARKERS_FILE: &str = "markers.csv";
/// The design with the true errors as its `[calibration]`.
pub const TRUTH_FILE: &str = "truth.toml";

/// A 3×3 matrix as JSON rows.
pub fn matrix_json(m: &Matrix3<f64>) -> Value {
    json!((0..3)
        .map(|i| (0..3).map(|j| m[(i, j)]).collect::<Vec<_>>())
        .collect::<Vec<_>>())
}

/// A vector as a JSON array.
pub fn vector_json(v: &Vector3<f64>) -> Value {
    json!([v.x, v.y, v.z])
}

/// The file lines of a prototype's rows with a gross error, ascending.
pub fn outlier_lines(p: &Prototype) -> Vec<usize> {
    p.outlier_rows
        .iter()
        .map(|&k| p.measurements.rows[k].line)
        .collect()
}

/// `summary.json` of `uru3 prototype`: how it was made (`design` names the design file as
/// given), where the files are, the instrument's frame (B → I: `y = rotation·x +
/// translation`, length unit), the measurement file's lines with a gross error, and how far
/// the built mechanism was from the commanded poses (the largest rotation, rad, and the
/// largest displacement of O, length unit). Nothing depends on the clock, so a run repeated
/// gives the same bytes.
pub fn prototype_summary(
    mech: &Mechanism,
    design: &str,
    opts: &PrototypeOptions,
    poses: &[Pose],
    p: &Prototype,
) -> Value {
    let largest_rotation = p
        .true_poses
        .iter()
        .zip(poses)
        .map(|(t, c)| rotation_angle(&t.rotation, &c.rotation()))
        .fold(0.0, f64::max);
    let largest_displacement = p
        .true_poses
        .iter()
        .map(|t| t.center_displacement.norm())
        .fold(0.0, f64::max);
    json!({
        "prototype": {
            "design": design,
            "rp": mech.rp(),
            "seed": opts.seed,
            "distribution": opts.distribution.as_str(),
            "poses": poses.len(),
            "orientation": opts.orientation,
            "markers": opts.markers.len(),
            "sigma_orientation": opts.sigma_orientation,
            "sigma_marker": opts.sigma_marker,
            "outliers": opts.outliers,
            "outlier_size": opts.outlier_size,
        },
        "files": {
            "measurements": MEASUREMENTS_FILE,
            "markers": (!opts.markers.is_empty()).then_some(MARKERS_FILE),
            "truth": TRUTH_FILE,
        },
        "instrument": {
            "rotation": matrix_json(&p.instrument.rotation),
            "translation": vector_json(&p.instrument.translation),
        },
        "outlier_lines": outlier_lines(p),
        "largest_rotation_from_commanded": largest_rotation,
        "largest_center_displacement": largest_displacement,
    })
}

/// Whether `bytes` are a `summary.json` as [`prototype_summary`] writes it.
pub fn is_prototype_summary(bytes: &[u8]) -> bool {
    serde_json::from_slice::<Value>(bytes).is_ok_and(|v| {
        v["prototype"]["seed"].is_u64()
            && v["files"]["truth"].is_string()
            && v["outlier_lines"].is_array()
    })
}

/// Whether `bytes` is the `summary.json` of a `uru3 calibrate plan` set.
pub fn is_plan_summary(bytes: &[u8]) -> bool {
    serde_json::from_slice::<Value>(bytes).is_ok_and(|v| {
        v["plan"]["poses"].is_u64() && v["planned"].is_object() && v["random"].is_object()
    })
}

/// The `summary.json` of `uru3 calibrate plan`: what was planned, and the quality of the
/// planned and of the random poses (the median of the random draws, and the range of the
/// draws' worst standard errors) (observability indices O1–O4 of the reduced, scaled
/// identification Jacobian; the worst standard error in tolerances, with the parameter).
pub fn plan_summary(
    design: &str,
    opts: &uru3::calibration::plan::PlanOptions,
    plan: &uru3::calibration::plan::Plan,
) -> Value {
    let quality = |q: &uru3::calibration::observability::DesignQuality| {
        json!({
            "o1": q.indices.o1,
            "o2": q.indices.o2,
            "o3": q.indices.o3,
            "o4": q.indices.o4,
            "worst_standard_error": q.worst_standard_error.as_ref().map(|s| s.value),
            "worst_parameter": q.worst_standard_error.as_ref().map(|s| s.column),
        })
    };
    json!({
        "plan": {
            "design": design,
            "poses": opts.n,
            "orientation": opts.orientation,
            "markers": opts.markers.len(),
            "markers_known": opts.markers_known,
            "sigma_orientation": opts.sigma_orientation,
            "sigma_marker": opts.sigma_marker,
            "candidates": plan.candidates,
            "identified_parameters": plan.identified,
            "seed": opts.seed,
        },
        "standard_error_unit": "tolerances",
        "planned": quality(&plan.planned),
        "random": quality(&plan.random),
        "random_draws": {
            "draws": uru3::calibration::plan::RANDOM_DRAWS,
            "baseline": "the median draw by worst standard error",
            "best_worst_standard_error": plan.random_range.0,
            "worst_worst_standard_error": plan.random_range.1,
        },
        "files": {"poses": "poses.csv", "random_poses": "random-poses.csv"},
    })
}

/// The text of `truth.toml`: the design with the prototype's true geometric errors as its
/// `[calibration]` (so `uru3 eval --design truth.toml` evaluates the real mechanism, and
/// `uru3 calibrate --truth` reads it as any design file), headed by comments that state the
/// seed, the instrument's frame and the rows with a gross error.
pub fn truth_toml(
    design: &DesignFile,
    shown: &str,
    opts: &PrototypeOptions,
    p: &Prototype,
) -> String {
    let row =
        |m: &Matrix3<f64>, i: usize| format!("[{:?}, {:?}, {:?}]", m[(i, 0)], m[(i, 1)], m[(i, 2)]);
    let r = &p.instrument.rotation;
    let t = &p.instrument.translation;
    let lines = outlier_lines(p);
    let mut head = format!(
        "# The truth of a prototype simulated by uru3 prototype (seed {}) from {}: the design with the\n\
         # built mechanism's true geometric errors as its [calibration]. A calibration never reads it;\n\
         # uru3 calibrate --truth compares what it identified with it.\n\
         # instrument frame (B -> I: y = R x + t, length unit):\n\
         #   R = [{}, {}, {}]\n\
         #   t = [{:?}, {:?}, {:?}]\n",
        opts.seed,
        uru3::io::toml_text::excerpt(shown, 200),
        row(r, 0),
        row(r, 1),
        row(r, 2),
        t.x,
        t.y,
        t.z
    );
    head.push_str(&if lines.is_empty() {
        "# no row has a gross error\n".to_string()
    } else {
        format!(
            "# rows with a gross error ({} rad): {MEASUREMENTS_FILE} lines {}\n",
            opts.outlier_size,
            lines
                .iter()
                .map(|l| l.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )
    });
    let file = DesignFile {
        calibration: Some(p.truth),
        ..design.clone()
    };
    head + &file.to_toml()
}

/// A finite number, or `None` (JSON `null` under its name) where it is not.
fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// The rows (indices, ascending) held out of an identification of `rows` rows when `held` are
/// held out: spread evenly over the file (row `k` when `⌊(k+1)·held/rows⌋ > ⌊k·held/rows⌋`),
/// so that they cover the workspace as the rows do, and the same for the same file.
pub fn held_out_rows(rows: usize, held: usize) -> Vec<usize> {
    (0..rows)
        .filter(|&k| (k + 1) * held / rows.max(1) > k * held / rows.max(1))
        .collect()
}

/// A combination as JSON: its terms by parameter name.
fn combination_json(c: &Combination) -> Value {
    json!(c
        .terms
        .iter()
        .map(|&(j, k)| json!({"parameter": GeometryErrors::name(j), "coefficient": k}))
        .collect::<Vec<_>>())
}

/// The comparison of one identified combination with the truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgainstTruth {
    /// The true value of the combination (rad or length unit).
    pub truth: f64,
    /// `(estimate − truth) / standard error`; `None` where the standard error is 0.
    pub z: Option<f64>,
}

/// What the truth says of a calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct TruthCheck {
    /// One per identified combination, in the calibration's order.
    pub identified: Vec<AgainstTruth>,
    /// The largest `|z|`.
    pub largest_z: f64,
    /// Compensation verified against the true mechanism at the held-out rows' measured
    /// orientations.
    pub held_out: HeldOutPoses,
}

/// The verification of a calibration on the rows held out of it.
#[derive(Debug, Clone, PartialEq)]
pub struct Verification {
    /// Rows held out.
    pub rows: usize,
    /// Each held-out row's line and the angle between its measured orientation and the one the
    /// nominal (before) and the identified (after) model give at its readings, rad; `None`
    /// where the row has no orientation or the model no pose there.
    pub per_row: Vec<(usize, Option<f64>, Option<f64>)>,
    /// RMS of the `before` angles that exist, over the rows that pass the residual test.
    pub rms_before: Option<f64>,
    /// RMS of the `after` angles that exist, over the rows that pass the residual test.
    pub rms_after: Option<f64>,
    /// Held-out rows whose orientation under the identified model fails the calibration's
    /// residual test (a gross error in the row, as in the fitted rows): lines.
    pub gross_lines: Vec<usize>,
    /// With a truth.
    pub truth: Option<TruthCheck>,
}

/// The root mean square of the values, `None` for none.
pub fn rms(v: impl Iterator<Item = f64>) -> Option<f64> {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
    (n > 0).then(|| (s / n as f64).sqrt())
}

impl Verification {
    /// Verify `cal` on the held-out rows `held` (their measured orientations against the
    /// nominal and the identified model's at their readings; a pose a model cannot close at is
    /// `None` in `per_row`) and, with the true errors `truth`, compare it with them: each
    /// identified combination's error in standard errors, and compensation ([`verify`]) at
    /// the held-out rows' measured orientations.
    pub fn new(
        mech: &Mechanism,
        tolerance: &Tolerance,
        cal: &Calibration,
        held: &MeasurementSet,
        truth: Option<&GeometryErrors>,
        opts: &CalibrationOptions,
    ) -> Result<Self, VerificationError> {
        let nominal = GeometryErrors::default();
        let per_row: Vec<_> = held
            .rows
            .iter()
            .map(|r| {
                let angle = |e: &GeometryErrors| {
                    let m = r.orientation?.into_inner();
                    let b = built_pose(mech, e, r.readings, &m).ok()?;
                    finite(rotation_angle(&m, &b.rotation))
                };
                (r.line, angle(&nominal), angle(&cal.errors))
            })
            .collect();
        let truth = match truth {
            None => None,
            Some(t) => {
                let identified: Vec<AgainstTruth> = cal
                    .identified
                    .iter()
                    .map(|i| {
                        let truth = i.combination.value(t);
                        let z = (i.standard_error > 0.0)
                            .then(|| (i.estimate - truth) / i.standard_error)
                            .and_then(finite);
                        AgainstTruth { truth, z }
                    })
                    .collect();
                let poses: Vec<Pose> = held
                    .rows
                    .iter()
                    .filter_map(|r| r.orientation.map(|o| Pose::from_rotation(o.matrix())))
                    .collect();
                Some(TruthCheck {
                    largest_z: identified
                        .iter()
                        .filter_map(|a| a.z)
                        .fold(0.0, |m, z| m.max(z.abs())),
                    identified,
                    held_out: verify(mech, tolerance, t, &cal.errors, &poses)?,
                })
            }
        };
        // The orientation part of the residual test: three weighted components.
        let limit = opts.sigma_orientation
            * uru3::calibration::identification::chi_square_quantile(3, opts.outlier_probability)
                .sqrt();
        let gross_lines: Vec<usize> = per_row
            .iter()
            .filter(|r| r.2.is_some_and(|a| a > limit))
            .map(|r| r.0)
            .collect();
        let kept = || per_row.iter().filter(|r| !gross_lines.contains(&r.0));
        Ok(Self {
            rows: held.rows.len(),
            rms_before: rms(kept().filter_map(|r| r.1)),
            rms_after: rms(kept().filter_map(|r| r.2)),
            gross_lines: gross_lines.clone(),
            per_row,
            truth,
        })
    }
}

/// Everything a calibration run reports.
pub struct CalibrationRun<'a> {
    /// The design calibrated.
    pub design: &'a DesignFile,
    /// Its file as given.
    pub design_path: &'a str,
    /// The measurement file as given.
    pub measurements_path: &'a str,
    /// The options of the identification.
    pub options: &'a CalibrationOptions,
    /// The identification.
    pub calibration: &'a Calibration,
    /// The true errors, with `--truth`.
    pub truth: Option<&'a GeometryErrors>,
    /// The verification on held-out rows.
    pub verification: &'a Verification,
}

/// The RMS over rows of one residual (`pick`), over the rows that have it and that the
/// residual test of `cal` kept (a rejected row's gross error would dominate it; the rejected
/// rows are listed apart, with their statistics).
pub fn residual_rms(
    cal: &Calibration,
    rows: &[RowResidual],
    pick: fn(&RowResidual) -> Option<f64>,
) -> Option<f64> {
    let rejected = |r: &RowResidual| cal.outliers.iter().any(|o| o.line == r.line);
    rms(rows.iter().filter(|r| !rejected(r)).filter_map(pick)).and_then(finite)
}

/// The correlations above this magnitude are listed: estimates that far from independent
/// are worth a look (more or other poses separate them).
pub const HIGH_CORRELATION: f64 = 0.9;

/// `summary.json` of `uru3 calibrate` (module docs: nothing depends on the clock).
pub fn calibration_summary(run: &CalibrationRun) -> Value {
    let c = run.calibration;
    let truth = run.verification.truth.as_ref();
    let identified: Vec<Value> = c
        .identified
        .iter()
        .enumerate()
        .map(|(k, i)| {
            let mut v = json!({
                "name": i.name,
                "combination": combination_json(&i.combination),
                "estimate": finite(i.estimate),
                "standard_error": finite(i.standard_error),
            });
            if let Some(t) = truth {
                v["truth"] = json!(finite(t.identified[k].truth));
                v["error_in_standard_errors"] = json!(t.identified[k].z);
            }
            v
        })
        .collect();
    let mut correlations = Vec::new();
    for a in 0..c.identified.len() {
        for b in a + 1..c.identified.len() {
            let r = c.correlations[(a, b)];
            if r.abs() > HIGH_CORRELATION {
                correlations.push(json!({
                    "a": c.identified[a].name, "b": c.identified[b].name, "correlation": finite(r),
                }));
            }
        }
    }
    let residual = |r: &RowResidual| json!({"line": r.line, "orientation": r.orientation.and_then(finite), "marker_rms": r.marker_rms.and_then(finite)});
    let v = run.verification;
    let mut s = json!({
        "calibration": {
            "design": run.design_path,
            "measurements": run.measurements_path,
            "rows": c.before.len(),
            "sigma_orientation": run.options.sigma_orientation,
            "sigma_marker": run.options.sigma_marker,
            "markers_given": run.options.markers.is_some(),
            "evaluations": c.evaluations,
            "variance_factor": finite(c.variance_factor),
        },
        "identified": identified,
        "unidentifiable": c.unidentifiable.iter().map(|u| json!({
            "direction": combination_json(&u.direction),
            "visible_with": u.visible_with,
            "visible_with_text": u.visible_with.describe(),
        })).collect::<Vec<_>>(),
        "high_correlations": correlations,
        "outliers": c.outliers.iter().map(|o| json!({
            "line": o.line, "statistic": finite(o.statistic), "threshold": finite(o.threshold),
        })).collect::<Vec<_>>(),
        "residuals": {
            "rms_orientation_before": residual_rms(c, &c.before, |r| r.orientation),
            "rms_orientation_after": residual_rms(c, &c.after, |r| r.orientation),
            "rms_marker_before": residual_rms(c, &c.before, |r| r.marker_rms),
            "rms_marker_after": residual_rms(c, &c.after, |r| r.marker_rms),
            "before": c.before.iter().map(residual).collect::<Vec<_>>(),
            "after": c.after.iter().map(residual).collect::<Vec<_>>(),
        },
        "instrument": c.instrument.as_ref().map(|t| json!({
            "rotation": matrix_json(&t.rotation), "translation": vector_json(&t.translation),
        })),
        "markers": c.markers.iter().map(vector_json).collect::<Vec<_>>(),
        "held_out": {
            "rows": v.rows,
            "rms_orientation_before": v.rms_before,
            "rms_orientation_after": v.rms_after,
            "gross_lines": v.gross_lines,
            "per_row": v.per_row.iter().map(|(l, b, a)| json!({"line": l, "orientation_before": b, "orientation_after": a})).collect::<Vec<_>>(),
        },
        "truth": Value::Null,
    });
    if let Some(t) = truth {
        let h = &t.held_out;
        let finite_or_null = |x: f64| json!(finite(x));
        // Compensation is checked at the held-out rows' measured orientations (the wanted
        // poses): without any, it is not checked, and said so by name rather than as zeros.
        let held_out = if h.poses.is_empty() {
            Value::Null
        } else {
            json!({
                "poses": h.poses.iter().map(|p| json!({
                    "pose": p.pose,
                    "orientation_error_before": finite_or_null(p.orientation_error_before),
                    "orientation_error_after": finite_or_null(p.orientation_error_after),
                    "center_displacement_true": p.center_true,
                    "center_displacement_predicted": p.center_predicted,
                    "bound_paper": finite_or_null(p.bound_paper),
                    "bound_full": finite_or_null(p.bound_full),
                })).collect::<Vec<_>>(),
                "center_offset": h.center_offset,
                "max_center_miss": finite_or_null(h.max_center_miss),
                "max_center_true": finite_or_null(h.max_center_true),
                "rms_orientation_before": finite_or_null(h.rms_orientation_before),
                "rms_orientation_after": finite_or_null(h.rms_orientation_after),
            })
        };
        s["truth"] = json!({
            "largest_error_in_standard_errors": t.largest_z,
            "held_out": held_out,
            "compensation_not_checked": h.poses.is_empty().then_some(
                "no held-out row measures the orientation (the wanted poses)"
            ),
        });
    }
    s
}

/// Whether `bytes` are a `summary.json` as [`calibration_summary`] writes it.
pub fn is_calibration_summary(bytes: &[u8]) -> bool {
    serde_json::from_slice::<Value>(bytes).is_ok_and(|v| {
        v["calibration"]["measurements"].is_string()
            && v["identified"].is_array()
            && v["unidentifiable"].is_array()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Exactly `held` rows are held out, each once, and evenly: between two held-out rows
        /// (and before the first) there are fewer than ⌈rows/held⌉ others.
        #[test]
        fn held_out_rows_are_evenly_spread(rows in 1usize..500, f in 0.0f64..1.0) {
            let held = (f * rows as f64) as usize;
            let h = held_out_rows(rows, held);
            prop_assert_eq!(h.len(), held);
            prop_assert!(h.windows(2).all(|w| w[0] < w[1]));
            prop_assert!(h.iter().all(|&k| k < rows));
            if held > 0 {
                let step = rows.div_ceil(held);
                let mut last = None;
                for &k in &h {
                    let gap = last.map_or(k, |l: usize| k - l - 1);
                    prop_assert!(gap < step, "gap {} step {}", gap, step);
                    last = Some(k);
                }
            }
        }
    }
}
