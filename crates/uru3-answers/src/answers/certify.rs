//! The certificate of a field over the continuous workspace as the tool answers with it:
//! `summary.json`'s `certified` object (`uru3 design`), `uru3 certify --json`, Python's
//! `uru3.certify`, and the sentences the terminal prints. Numbers that are not certified are
//! `null` with the reason in `not_certified`, never NaN.

use crate::io::input::InputError;
use serde_json::{json, Value};
use uru3::certify::workspace::{
    certify_workspace, BoxStatus, Certificate, CertifySettings, CounterExample, Measure,
};
use uru3::io::design_file::DesignFile;
use uru3::model::mechanism::Mechanism;

/// What the certificate of a field on `mech` does not cover, in words: the clearance of the
/// design's `[hardware]` bodies is not proved by it (the grid checks it); its joint ranges
/// are.
pub fn not_covered(mech: &Mechanism) -> Vec<&'static str> {
    let mut out = Vec::new();
    if mech.bodies().is_some() {
        out.push("clearance of [hardware] (checked on the grid only)");
    }
    out
}

fn measure_name(m: Measure) -> &'static str {
    match m {
        Measure::DetQ => "det_q",
        Measure::DetM => "det_m",
        Measure::Limb => "limb",
        Measure::Elbow => "elbow",
        Measure::Joint => "joint",
        Measure::Index => "index",
    }
}

/// The certificate as JSON: the verdict (`certified`), the working mode and margins, the
/// certified least measures (`s·det Q`, `s·det M`, limb, elbow: from below) and the index
/// (from above), each with the best value met at a box centre and where, the boxes by status,
/// the counter-examples and what the proof does not cover (no time: the same design gives the
/// same object; [`timed_certificate_json`] adds it).
pub fn certificate_json(c: &Certificate, mech: &Mechanism) -> Value {
    let bound = |b: &uru3::certify::workspace::Bound| json!({"certified": b.certified, "met": b.met, "at": {"xi_x": b.at[0], "xi_z": b.at[1]}});
    // The joint ranges only for a design that limits a joint.
    let least: serde_json::Map<String, Value> = Measure::MARGINS
        .iter()
        .zip(&c.least)
        .filter(|(m, _)| **m != Measure::Joint || mech.limits_joints())
        .map(|(m, b)| (measure_name(*m).to_string(), bound(b)))
        .collect();
    json!({
        "certified": c.certified(),
        "verdict": certificate_text(c),
        "signs": {"det_q": c.signs.det_q, "det_m": c.signs.det_m},
        "margins": {"det_q": c.margins.det_q, "det_m": c.margins.det_m, "limb": c.margins.limb},
        "least": least,
        "max_error_index": bound(&c.index),
        "boxes": {
            "total": c.boxes.len(), "proved": c.counts[0], "broken": c.counts[1],
            "undecided": c.counts[2], "evaluated": c.evaluated, "budget_spent": c.budget_spent,
        },
        "counter_examples": c.counter_examples.iter().map(|e| json!({
            "measure": measure_name(e.measure), "xi_z": e.xi_z, "xi_x": e.xi_x, "phi": e.phi,
            "value_upper": e.value_upper, "margin": e.margin,
        })).collect::<Vec<_>>(),
        "not_covered": not_covered(mech),
    })
}

/// [`certificate_json`] with the seconds it took (`uru3 certify --json`, Python's `certify`).
pub fn timed_certificate_json(c: &Certificate, mech: &Mechanism) -> Value {
    let mut v = certificate_json(c, mech);
    v["seconds"] = json!(c.seconds);
    v
}

/// A counter-example in words: which measure, its certified upper bound against the margin,
/// and the pose (rad, as `uru3 eval --pose` takes it).
pub fn counter_example_text(e: &CounterExample) -> String {
    format!(
        "certified counter-example: {} ≤ {:.6} < margin {} at xi_z,xi_x,phi = {},{},{}",
        measure_name(e.measure),
        e.value_upper,
        e.margin,
        e.xi_z,
        e.xi_x,
        e.phi
    )
}

/// One sentence: proved, broken (with the worst counter-example) or undecided.
pub fn certificate_text(c: &Certificate) -> String {
    let f = |b: &uru3::certify::workspace::Bound| {
        b.certified
            .map_or("none".to_string(), |v| format!("{v:.5}"))
    };
    if let Some(e) = c.counter_examples.first() {
        return format!(
            "margin broken between the grid's samples: {}",
            counter_example_text(e)
        );
    }
    if c.certified() {
        let joints = if c.least[4].met.is_finite() {
            format!(
                ", every joint in its range (least margin {})",
                f(&c.least[4])
            )
        } else {
            String::new()
        };
        format!(
            "certified over the continuous workspace ({} boxes): s·det Q ≥ {}, s·det M ≥ {}, limb ≥ {}, elbow ≥ {} (margins {}/{}/{}, signs {:+}/{:+}){joints}; Max(ΔEmax)/(rp·Δθ̄) ≤ {} (best pose met {:.4})",
            c.boxes.len(), f(&c.least[0]), f(&c.least[1]), f(&c.least[2]), f(&c.least[3]),
            c.margins.det_q, c.margins.det_m, c.margins.limb, c.signs.det_q, c.signs.det_m,
            c.index.certified.map_or("none".to_string(), |u| format!("{u:.4}")), c.index.met
        )
    } else {
        format!(
            "not certified: {} of {} boxes undecided{} (no pose found breaking a margin)",
            c.counts[2],
            c.boxes.len(),
            if c.budget_spent {
                ", box budget spent"
            } else {
                ""
            }
        )
    }
}

/// One row of `boxes.csv`: a box of the tilt rectangle and what is known on it.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BoxRow {
    /// `xi_x` from (rad).
    pub xi_x_lo: f64,
    /// `xi_x` to (rad).
    pub xi_x_hi: f64,
    /// `xi_z` from (rad).
    pub xi_z_lo: f64,
    /// `xi_z` to (rad).
    pub xi_z_hi: f64,
    /// `proved`, `broken` or `undecided`.
    pub status: &'static str,
    /// Lower bound of `s·det Q` over the box (empty where unbounded, also below).
    pub det_q_lower: Option<f64>,
    /// Lower bound of `s·det M`.
    pub det_m_lower: Option<f64>,
    /// Lower bound of the least limb measure.
    pub limb_lower: Option<f64>,
    /// Lower bound of the least elbow measure.
    pub elbow_lower: Option<f64>,
    /// Lower bound of the least joint-range margin (empty where no joint is limited).
    pub joint_lower: Option<f64>,
    /// Upper bound of the index (empty where not bounded).
    pub index_upper: Option<f64>,
}

/// The certificate's boxes as rows.
pub fn box_rows(c: &Certificate) -> Vec<BoxRow> {
    // Empty where a bound is unbounded.
    let finite = |v: f64| v.is_finite().then_some(v);
    c.boxes
        .iter()
        .zip(&c.status)
        .map(|(b, s)| BoxRow {
            xi_x_lo: b.xi_x[0],
            xi_x_hi: b.xi_x[1],
            xi_z_lo: b.xi_z[0],
            xi_z_hi: b.xi_z[1],
            status: match s {
                BoxStatus::Proved => "proved",
                BoxStatus::Broken => "broken",
                BoxStatus::Undecided => "undecided",
            },
            det_q_lower: finite(b.lower[0]),
            det_m_lower: finite(b.lower[1]),
            limb_lower: finite(b.lower[2]),
            elbow_lower: finite(b.lower[3]),
            joint_lower: finite(b.lower[4]),
            index_upper: b.index_upper.is_finite().then_some(b.index_upper),
        })
        .collect()
}

/// Certify a saved design's field over its saved workspace with its margins (the working mode
/// the field keeps, read at the workspace's first box): what `uru3 certify` and Python's
/// `uru3.certify` run. `path` names the file in a refusal.
pub fn certify_design(
    design: &DesignFile,
    path: &str,
    settings: &CertifySettings,
) -> Result<Certificate, InputError> {
    let (Some(ws), Some(field)) = (&design.workspace, &design.field) else {
        return Err(InputError(format!(
            "{path}: certify needs the design's [workspace] and [field] sections (a design saved by uru3 design)"
        )));
    };
    Ok(certify_workspace(
        &design.mechanism,
        field,
        ws.xi_x_max,
        &ws.margins,
        None,
        settings,
    ))
}

/// The boxes as CSV text (header and one row per box, [`BoxRow`]).
pub fn boxes_csv(c: &Certificate) -> Result<Vec<u8>, csv::Error> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for row in box_rows(c) {
        w.serialize(row)?;
    }
    w.into_inner().map_err(|e| e.into_error().into())
}
