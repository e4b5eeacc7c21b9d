//! One assembly of forward kinematics as JSON: the elements of the list `uru3 fk --theta --json`
//! prints and the Python package's `fk` returns.

use crate::answers::calibrated::{built_assembly, BuiltAssembly};
use serde_json::{json, Value};
use uru3::certify::fk::{CertifiedFk, CertifyFkError, Unproved};
use uru3::io::design_file::DesignFile;
use uru3::kinematics::fk::FkSolution;
use uru3::model::mechanism::Elbow;

/// Elbows as `±1`.
pub fn elbow_signs(elbows: [Elbow; 3]) -> [i64; 3] {
    elbows.map(|e| e.sign() as i64)
}

/// One solution as JSON: the rotation row-major, its Z-X-Z angles, the canonical determinants,
/// the axis signs and the working mode (canonical elbows, signs of det Q and det M).
pub fn solution_json(s: &FkSolution) -> Value {
    let r = &s.rotation;
    let rows: Vec<[f64; 3]> = (0..3).map(|i| [r[(i, 0)], r[(i, 1)], r[(i, 2)]]).collect();
    json!({
        "rotation": rows,
        "xi_z": s.pose.xi_z,
        "xi_x": s.pose.xi_x,
        "phi": s.pose.phi,
        "det_q": s.det_q,
        "det_m": s.det_m,
        "axis_signs": s.axis_signs,
        "elbows": elbow_signs(s.elbows),
        "det_q_sign": s.signs.det_q,
        "det_m_sign": s.signs.det_m,
        "limb_measures": s.limb_measures,
        "elbow_measures": s.elbow_measures,
        "multiplicity": s.multiplicity,
        "residual": s.residual,
    })
}

/// The built mechanism of `design`'s `[calibration]` at the readings `theta` (rad), one per
/// assembly of `solutions`, each on the branch of that nominal solution; `None` for a design
/// without `[calibration]`.
pub fn built_assemblies(
    design: &DesignFile,
    theta: [f64; 3],
    solutions: &[FkSolution],
) -> Option<Vec<BuiltAssembly>> {
    let errors = design.calibration.as_ref()?;
    Some(
        solutions
            .iter()
            .map(|s| built_assembly(&design.mechanism, errors, theta, &s.rotation, s.axis_signs))
            .collect(),
    )
}

/// The list `uru3 fk --theta --json` prints: [`solution_json`] of each assembly, with, for a
/// design with `[calibration]`, its [`built_assemblies`] element under `calibrated`.
pub fn solutions_json(
    design: &DesignFile,
    theta: [f64; 3],
    solutions: &[FkSolution],
) -> Vec<Value> {
    let mut list: Vec<Value> = solutions.iter().map(solution_json).collect();
    if let Some(built) = built_assemblies(design, theta, solutions) {
        for (v, b) in list.iter_mut().zip(built) {
            if let Value::Object(map) = v {
                map.insert("calibrated".into(), json!(b));
            }
        }
    }
    list
}

/// What interval arithmetic proved about one actuation's roots, in one line
/// ([`uru3::certify::fk`]): all 8 roots proved unique in their boxes and the count complete,
/// with the real, assembled, unreachable and limb-singular ones; or what was not proved.
pub fn certified_fk_text(c: &Result<CertifiedFk, CertifyFkError>) -> String {
    match c {
        Err(e) => format!("not proved: {e}"),
        Ok(c) if c.complete && c.unproved.is_empty() => format!(
            "proved (interval Krawczyk test): 8 distinct roots, none missing (Bezout); {} real ({} assembled, {} out of reach, {} limb-singular), {} complex",
            c.real, c.assembled, c.unreachable, c.limb_singular, c.non_real
        ),
        Ok(c) => {
            let what: Vec<String> = c
                .unproved
                .iter()
                .map(|u| match u {
                    Unproved::Root { root, reason } => format!("root {root}: {reason}"),
                    Unproved::Overlap { roots } => {
                        format!("roots {} and {} may be one (a multiple root)", roots[0], roots[1])
                    }
                    Unproved::Reality { root } => format!("root {root}: real or not undecided"),
                    Unproved::Status { root } => {
                        format!("root {root}: assembled or not undecided")
                    }
                })
                .collect();
            format!(
                "NOT proved{}: {}; proved so far: {} real ({} assembled), {} complex",
                if c.complete { "" } else { " complete" },
                what.join("; "),
                c.real,
                c.assembled,
                c.non_real
            )
        }
    }
}
