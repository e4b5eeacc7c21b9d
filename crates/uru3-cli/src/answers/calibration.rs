//! The answers of the calibration commands: `uru3 prototype`'s summary and truth file.
//! Numbers that cannot be computed are `null` under a named key, never NaN.

use nalgebra::{Matrix3, Vector3};
use serde_json::{json, Value};
use uru3::calibration::prototype::{Prototype, PrototypeOptions};
use uru3::io::design_file::DesignFile;
use uru3::model::mechanism::Mechanism;
use uru3::model::pose::Pose;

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

/// The angle between two rotations (rad, in [0, π]).
pub fn rotation_angle(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    let r = nalgebra::Rotation3::from_matrix_unchecked(a * b.transpose());
    r.angle()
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
