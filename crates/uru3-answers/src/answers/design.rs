//! `uru3 design`'s summary: the object written to `summary.json` ([`summary`]), the verdict in
//! words ([`verdict_text`]) and the delivered design file ([`delivered_design_file`]). One home
//! for the command, its report and the Python package's `design`.

use super::certify::certificate_json;
use super::limits::{broken_hardware, joint_ranges_text, missed_limits};
use serde_json::{json, Value};
use uru3::design::flow::{DesignOutcome, Designed, PAPER_MAX_ERROR_INDEX, REFINEMENT_STABLE_TO};
use uru3::design::optimisation::Spec;
use uru3::design::verdict::{
    verdict, AlternativeStatus, AlternativeVerdict, Certification, Finding, FreeZeta, Verdict,
    ZetaRequest,
};
use uru3::eval::hardware::HardwareSummary;
use uru3::io::design_file::{DesignFile, WorkspaceSection, DEFAULT_ANGLE_TOLERANCE};
use uru3::model::field::{Field, FieldKind};
use uru3::model::tolerances::Tolerance;

/// What the user must know about the delivered field, if anything.
pub fn field_note(d: &Designed) -> Option<String> {
    (d.field.kind() == FieldKind::Paper).then(|| {
        let e = &d.evaluation;
        format!(
            "paper's field form (eq. 12): its torsion xi_z + phi turns once on every ring, so it is discontinuous at the vertical xi_x = 0 and crosses the constraint singularity there; {} singular samples, margins {}",
            e.singular,
            if e.margins_met { "met" } else { "NOT met" }
        )
    })
}

fn opt(v: Option<f64>) -> Value {
    match v {
        Some(x) if x.is_finite() => json!(x),
        _ => Value::Null,
    }
}

/// The field's summary: its kind and shape (Fourier order and knot count, or the surface's
/// extent and cells), whether it is continuous at the vertical, and the note.
fn field_json(field: &Field, note: Option<String>) -> Value {
    let mut v = json!({ "kind": field.kind().as_str() });
    match (field.extent(), field.cells()) {
        (Some(extent), Some(cells)) => {
            v["extent"] = json!(extent);
            v["cells"] = json!(cells);
        }
        _ => {
            v["order"] = json!(field.order());
            v["knots"] = json!(field.knots().len());
        }
    }
    v["continuous_at_vertical"] = json!(field.kind().continuous_at_vertical());
    v["note"] = json!(note);
    v
}

fn design_json(d: &Designed) -> Value {
    let m = &d.mechanism;
    let e = &d.evaluation;
    let mut v = json!({
        "xi_x_max": d.xi_x_max,
        "mechanism": {
            "rp": m.rp(), "rb": m.rb(), "psi": m.psi(), "zeta": m.zeta(), "l2": m.l2(), "l3": m.l3(),
            "rb_over_rp": m.rb() / m.rp(), "l2_over_rp": m.l2() / m.rp(), "l3_over_rp": m.l3() / m.rp(),
            "elbow": m.elbows().map(|x| x.sign() as i32),
            "platform_center_height_over_rp": m.platform_center_height() / m.rp(),
        },
        "working_mode": { "elbow": d.mode.elbows().map(|x| x.sign() as i32), "sign_det_q": d.mode.signs.det_q, "sign_det_m": d.mode.signs.det_m },
        "max_error_index": opt(e.max_error_index.map(|x| x.value)),
        "max_error_index_at": e.max_error_index.map(|x| json!({"xi_x": x.xi_x, "xi_z": x.xi_z})),
        "grid_max_error_index": opt(e.grid_max_error_index),
        "refinement": { "levels": e.refinement_levels, "relative_change": opt(e.refinement_change), "stable_to": REFINEMENT_STABLE_TO,
            "stable": e.refinement_change.is_some_and(|c| c < REFINEMENT_STABLE_TO), "grid": format!("{}x{}", e.resolution.n_x, e.resolution.n_z) },
        "lower_bound": opt(d.bounds.pointwise),
        "continuity_bound": opt(d.bounds.continuity),
        "surface_bound": opt(d.bounds.surface),
        "field_over_continuity_bound": opt(match (e.max_error_index, d.bounds.continuity) { (Some(a), Some(b)) => Some(a.value / b), _ => None }),
        "field_over_surface_bound": opt(match (e.max_error_index, d.bounds.surface) { (Some(a), Some(b)) => Some(a.value / b), _ => None }),
        "field_max_torsion_rate": opt(Some(d.field_rate)),
        "surface_bound_rate": opt(Some(d.surface_rate)),
        "surface_bound_against_rate": d.rate_curve.iter().map(|(r, b)| json!({"max_torsion_rate": r, "surface_bound": opt(*b)})).collect::<Vec<_>>(),
        "min_abs_det_q": opt(e.min_abs_det_q.map(|x| x.value)),
        "min_abs_det_m": opt(e.min_abs_det_m.map(|x| x.value)),
        "min_limb_measure": opt(e.min_limb_measure),
        "margins_met": e.margins_met,
        "unreachable_samples": e.unreachable,
        "singular_samples": e.singular,
        "det_q_changes_sign": e.det_q_changes_sign,
        "det_m_changes_sign": e.det_m_changes_sign,
        "field": field_json(&d.field, field_note(d)),
        "max_error_index_over_regular_samples": opt(e.grid_max_error_index),
        "evaluations": d.evaluations,
    });
    // Only for a spec with `[hardware]`: other summaries are unchanged.
    if let (Some(h), Some(map)) = (&d.hardware, v.as_object_mut()) {
        map.insert("hardware".into(), hardware_json(d, h));
    }
    v
}

/// The spec's hardware over the delivered field's workspace: the ranges the joints use (each
/// extreme with its pose), the least clearance with its bodies, points and pose, how many poses
/// break each limit, on the evaluation's finest grid.
fn hardware_json(d: &Designed, h: &HardwareSummary) -> Value {
    let r = d.evaluation.finest_resolution();
    json!({
        "grid": format!("{}x{}", r.n_x, r.n_z),
        "poses": h.poses,
        "checked": h.checked,
        "max_bend": h.max_bend,
        "min_elbow": h.min_elbow,
        "max_elbow": h.max_elbow,
        "least_clearance": h.least_clearance.map(|(c, pose)| json!({
            "distance": c.distance, "between": [c.a.to_string(), c.b.to_string()],
            "point_a": c.point_a, "point_b": c.point_b, "pose": pose,
        })),
        "poses_breaking": { "bend": h.broken[0], "elbow": h.broken[1], "clearance": h.broken[2] },
        "min_joint_slack": opt(d.evaluation.min_joint_slack.map(|x| x.value)),
        "holds": h.holds(),
    })
}

/// The summary object written to summary.json.
pub fn summary(outcome: &DesignOutcome, spec: &Spec, seconds: f64) -> Value {
    let d = outcome.design.as_ref();
    let design = d.map(design_json);
    let pick = |k: &str| design.as_ref().map(|v| v[k].clone()).unwrap_or(Value::Null);
    let v = verdict(outcome, spec);
    let mut s = json!({
        "spec_met": v.is_met(),
        "verdict": verdict_text(&v),
        "largest_feasible_xi_x_max": outcome.largest_feasible_xi_x_max,
        "max_error_index": pick("max_error_index"),
        "lower_bound": pick("lower_bound"),
        "continuity_bound": pick("continuity_bound"),
        "surface_bound": pick("surface_bound"),
        "field_max_torsion_rate": pick("field_max_torsion_rate"),
        "delivered_zeta": d.map(|d| d.mechanism.zeta()),
        "min_abs_det_q": pick("min_abs_det_q"),
        "min_abs_det_m": pick("min_abs_det_m"),
        "mechanism": pick("mechanism"),
        "design": design,
        "best_zeta": outcome.best_zeta,
        "alternative": outcome.alternative.as_ref().map(|a| json!({
            "spec_met": a.spec_met, "xi_x_max": a.design.xi_x_max, "zeta": a.design.mechanism.zeta(),
            "folder": "alternative", "design": design_json(&a.design),
        })),
        "paper_max_error_index": PAPER_MAX_ERROR_INDEX,
        "spec": {
            "xi_x_max": spec.xi_x_max, "zeta": spec.zeta, "zeta_range": spec.zeta_range,
            "min_base_ratio": spec.min_base_ratio, "min_height_ratio": spec.min_height_ratio,
            "margin_det_q": spec.margins.det_q, "margin_det_m": spec.margins.det_m, "margin_limb": spec.margins.limb,
            "separate_l3": spec.separate_l3, "field": spec.field.as_str(), "max_torsion_rate": spec.max_torsion_rate,
            "budget": spec.budget, "seed": spec.seed,
        },
        "certified": d.and_then(|d| d.certificate.as_ref().map(|c| certificate_json(c, &d.mechanism))),
        "seconds": seconds,
        "stage_seconds": outcome.stages.iter().map(|(n, t)| json!({"stage": n, "seconds": t})).collect::<Vec<_>>(),
    });
    // Only for a spec with `[hardware]`: other summaries are unchanged.
    if !spec.hardware.is_empty() {
        s["spec"]["hardware"] = json!(spec.hardware);
        s["joint_ranges"] = json!(outcome.joint_ranges.map(|j| json!({
            "reach_with_ranges": j.with_ranges, "reach_without_ranges": j.without_ranges,
            "search_budget": j.budget, "delivered_design": j.design, "binding": j.binding(),
        })));
    }
    s
}

/// Whether `bytes` are a `summary.json` as [`summary`] writes it: a JSON object with its
/// verdict (a boolean `spec_met`, a text `verdict`) and its `spec` (an object with a `seed`).
pub fn is_summary(bytes: &[u8]) -> bool {
    serde_json::from_slice::<Value>(bytes).is_ok_and(|v| {
        v["spec_met"].is_boolean() && v["verdict"].is_string() && v["spec"]["seed"].is_u64()
    })
}

/// One or two sentences saying whether the spec is met and what was delivered instead: the
/// [`Verdict`] as text (terminal, `summary.json`'s `verdict`, the header of `design.toml`). Every
/// claim names the zeta it is about.
pub fn verdict_text(v: &Verdict) -> String {
    let fmt = |v: Option<f64>| v.map_or_else(|| "none".into(), |c| format!("{c:.3}"));
    let req = &v.request;
    let rate = req.max_torsion_rate;
    let n = match &v.finding {
        Finding::Met(m) => {
            let (met, proof) = match m.certification {
                Certification::NotRun => ("spec met".to_string(), String::new()),
                Certification::Proved { index_upper, boxes } => (
                    "spec met (certified)".to_string(),
                    format!(
                        " Certified over the continuous workspace ({boxes} boxes, interval arithmetic): every margin and the working mode hold, Max(ΔEmax)/(rp·Δθ̄) ≤ {index_upper:.3}."
                    ),
                ),
                Certification::Undecided { undecided, boxes } => (
                    "spec met on the grid, not certified".to_string(),
                    format!(
                        " Not certified over the continuous workspace: {undecided} of {boxes} boxes neither proved nor broken."
                    ),
                ),
            };
            return format!(
                "{met}: the delivered {} field keeps every margin (refined evaluation) up to xi_x_max = {} rad at zeta = {} rad, Max(ΔEmax)/(rp·Δθ̄) = {} (surface bound {} for torsion rates ≤ {:.2}, the field's; limit {rate}).{proof}",
                m.field.as_str(),
                m.xi_x_max,
                m.zeta,
                fmt(m.max_error_index),
                fmt(m.surface_bound),
                m.surface_rate,
            );
        }
        Finding::MarginMissed(m) => {
            return format!(
                "spec NOT met: at zeta = {} rad the surface bound ({}, rate ≤ {rate}) finds a continuous field on its grid up to xi_x_max = {} rad, but the delivered field misses {}; delivered as it is, no field is claimed.",
                m.zeta,
                fmt(m.surface_bound),
                req.xi_x_max,
                missed_limits(m, req),
            );
        }
        Finding::NotReached(n) => n,
    };
    let zeta_text = match req.zeta {
        ZetaRequest::Free { min, max } => format!("zeta in [{min}, {max}] rad"),
        ZetaRequest::Fixed(z) => format!("zeta = {z} rad"),
    };
    let mut t = format!(
        "spec NOT met: no design admits a continuous singularity-free field (surface criterion, torsion rate ≤ {rate}, margins {}/{}/{}) up to xi_x_max = {} rad at {zeta_text}; the largest feasible inclination is {:.2} rad",
        req.margins.det_q, req.margins.det_m, req.margins.limb, req.xi_x_max, n.largest_feasible_xi_x_max
    );
    if let Some(d) = &n.delivered {
        let broken = d
            .hardware
            .and_then(|h| broken_hardware(&h, &req.hardware))
            .map_or(String::new(), |b| format!("; its field breaks {b}"));
        t.push_str(&format!(
            " (delivered: the design for {} rad at zeta = {} rad{broken})",
            d.xi_x_max, d.zeta
        ));
    }
    if let Some(j) = &n.joint_ranges {
        t.push_str(&joint_ranges_text(j, &req.hardware));
    }
    match &n.free_zeta {
        FreeZeta::Reaches {
            zeta,
            surface_bound,
        } => t.push_str(&format!(
            "; with zeta free, zeta = {zeta:.3} rad admits one at xi_x_max = {} rad on the search grid (surface bound {})",
            req.xi_x_max,
            fmt(*surface_bound)
        )),
        FreeZeta::FallsShort { zeta, reach } => t.push_str(&format!(
            "; with zeta free no zeta meets xi_x_max = {} rad either (best zeta {zeta:.3} rad reaches {reach:.2} rad)",
            req.xi_x_max
        )),
        FreeZeta::NotSearched => {}
    }
    match &n.alternative {
        Some(AlternativeVerdict {
            status: AlternativeStatus::Met { max_error_index },
            ..
        }) => t.push_str(&format!(
            "; that design meets the spec and is delivered in alternative/ (Max(ΔEmax)/(rp·Δθ̄) = {}).",
            fmt(*max_error_index)
        )),
        Some(a) => t.push_str(&format!(
            "; its design for xi_x_max = {} rad at zeta = {:.3} rad is delivered in alternative/{}.",
            a.xi_x_max,
            a.zeta,
            if a.status == AlternativeStatus::MarginMissed {
                if req.hardware.is_empty() {
                    " (its field misses a margin)"
                } else {
                    " (its field misses a margin or breaks a hardware limit: its summary says which)"
                }
            } else {
                " (margins met at that inclination)"
            }
        )),
        None => t.push('.'),
    }
    t
}

/// The design file of the delivered design (none if nothing is delivered), as `uru3 design`
/// writes it to `design.toml`: the default angle tolerance, the workspace and margins of the
/// spec, the field, and the spec's hardware (lengths in units of rp, and the design has rp = 1).
pub fn delivered_design_file(outcome: &DesignOutcome, spec: &Spec) -> Option<DesignFile> {
    outcome.design.as_ref().map(|d| DesignFile {
        mechanism: d.mechanism,
        tolerance: Tolerance::with_angle(DEFAULT_ANGLE_TOLERANCE),
        workspace: Some(WorkspaceSection {
            xi_x_max: d.xi_x_max,
            margins: spec.margins,
        }),
        field: Some(d.field.clone()),
        hardware: spec.hardware,
        calibration: None,
    })
}

/// The text of `design.toml`: a header with the seed and the verdict, then the file.
pub fn design_toml(file: &DesignFile, outcome: &DesignOutcome, spec: &Spec) -> String {
    let header = format!(
        "# uru3 design, seed {}: {}\n",
        spec.seed,
        verdict_text(&verdict(outcome, spec))
    );
    header + &file.to_toml()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn field_summary_of_every_kind() {
        let t = Field::constant_torsion(1.0, 2, Field::uniform_knots(0.6, 3)).unwrap();
        let v = field_json(&t, None);
        assert_eq!(v["kind"], "torsion");
        assert_eq!(
            (v["order"].as_u64(), v["knots"].as_u64()),
            (Some(2), Some(3))
        );
        assert_eq!(v["continuous_at_vertical"], true);
        assert!(v.get("extent").is_none() && v["note"].is_null());
        let p = Field::try_new(FieldKind::Paper, 0, vec![0.0], vec![vec![0.5]]).unwrap();
        assert_eq!(field_json(&p, None)["continuous_at_vertical"], false);
        let s = Field::try_surface(0.6, 2, vec![vec![1.0; 5]; 5]).unwrap();
        let v = field_json(&s, Some("n".into()));
        assert_eq!(v["kind"], "surface");
        assert_eq!(
            (v["extent"].as_f64(), v["cells"].as_u64()),
            (Some(0.6), Some(2))
        );
        assert_eq!(v["continuous_at_vertical"], true);
        assert!(v.get("order").is_none() && v.get("knots").is_none());
        assert_eq!(v["note"], "n");
    }
}
