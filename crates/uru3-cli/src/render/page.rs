//! The design report's page (`report.html` of `uru3 design`): one self-contained page (inline
//! CSS and inline SVG, no script, font or URL from outside) with the verdict and the paper's
//! figures 10, 12, 13 and 14 redrawn for the delivered design, each error source's share, the
//! bounds per ring, the singularity walls of the requested workspace when the spec is not met,
//! and the run summary. This file assembles the page and writes the captions; the figures are
//! drawn by [`super::charts`] and [`super::mechanism`], the wall map computed by the library
//! ([`uru3::design::bounds::wall_map`]).

use super::charts::{
    bounds_chart, heat_map, rate_chart, ring_maxima_chart, Grid, HLine, HeatMap, Mark, Scale,
    SOURCE_NAMES,
};
use super::mechanism::{draw_mechanism, FORCE_LENGTH};
use super::{angle, num, opt_num};
use anyhow::Result;
use maud::{html, Markup, PreEscaped, DOCTYPE};
use plotters::style::colors::{BLACK, RED};
use uru3::design::bounds::{wall_map, WallResolution};
use uru3::design::flow::{DesignOutcome, Designed, PAPER_MAX_ERROR_INDEX};
use uru3::design::optimisation::Spec;
use uru3::design::verdict::{verdict, AlternativeStatus, Finding, FreeZeta, Verdict, ZetaRequest};
use uru3::eval::hardware::{clearance_grid, AtPose, HardwareSummary};
use uru3::eval::workspace::PointValue;
use uru3::model::mechanism::Elbow;
use uru3_answers::answers::limits::{broken_hardware, joint_ranges_text, missed_limits};

/// Render the complete report page of `uru3 design`.
///
/// `seconds` is the run time, `summary_json` the run's JSON summary (shown verbatim, escaped).
pub fn render_report(
    outcome: &DesignOutcome,
    spec: &Spec,
    seconds: f64,
    summary_json: &str,
) -> Result<String> {
    let verdict = verdict(outcome, spec);
    let mut figures = Vec::new();
    if let Some(d) = &outcome.design {
        figures.extend([
            figure_mechanism(d)?,
            figure_singularity(d, spec)?,
            figure_redundant_angle(d)?,
            figure_error_index(d)?,
            figure_sources(d)?,
            figure_bounds(d)?,
            figure_rate(d, spec)?,
        ]);
        if !verdict.is_met() {
            figures.push(figure_walls(outcome, d, spec)?);
        }
        if let Some(h) = &d.hardware {
            figures.push(figure_hardware(d, h, spec)?);
        }
    }
    let content = html! {
        (verdict_paragraph(&verdict, outcome, spec, seconds))
        @if outcome.design.is_none() {
            p class="note" {
                "No design was delivered, so the design figures (mechanism, singularity \
                 measures, redundant angle, error index, bounds) are not drawn."
            }
            "\n"
        }
        @for f in &figures { (f) }
    };
    Ok(report_page(
        "uru3 design report",
        "3-URU pure rotational parallel mechanism: design report",
        content,
        summary_json,
    ))
}

/// A report page: the head (`title`, the style sheet), the heading, the `content`, and the
/// run summary (`summary_json`, shown verbatim, escaped) at the end.
pub(super) fn report_page(
    title: &str,
    heading: &str,
    content: Markup,
    summary_json: &str,
) -> String {
    let page = html! {
        (DOCTYPE) "\n"
        html lang="en" {
            "\n"
            head {
                "\n"
                meta charset="utf-8";
                "\n"
                meta name="viewport" content="width=device-width, initial-scale=1";
                "\n"
                title { (title) }
                "\n"
                style { "\n" (PreEscaped(STYLE)) }
                "\n"
            }
            "\n"
            body {
                "\n"
                h1 { (heading) }
                "\n"
                (content)
                section {
                    "\n"
                    h2 { "Run summary (JSON)" }
                    "\n"
                    pre class="json" { (summary_json) }
                    "\n"
                }
                "\n"
            }
            "\n"
        }
        "\n"
    };
    page.into_string()
}

const STYLE: &str = "body{font-family:system-ui,-apple-system,'Segoe UI',Helvetica,Arial,sans-serif;\
max-width:1140px;margin:1.5em auto;padding:0 1em;color:#222;line-height:1.45}\n\
h1{font-size:1.5em;margin-bottom:.4em}h2{font-size:1.15em;margin-top:2em;border-bottom:1px solid #ddd}\n\
.verdict{padding:.8em 1em;border-left:6px solid #888;background:#f6f6f6}\n\
.verdict.met{border-color:#2a8a3a;background:#eef8ef}.verdict.unmet{border-color:#c0392b;background:#fcefee}\n\
.note{color:#555;font-style:italic}\n\
figure{margin:1em 0}figcaption{font-size:.9em;color:#444;margin-top:.3em}\n\
.row{display:flex;flex-wrap:wrap;gap:8px}\n\
svg{max-width:100%;height:auto}\n\
table{border-collapse:collapse;font-size:.9em;margin:.6em 0}\
td,th{border:1px solid #ccc;padding:.25em .6em;text-align:right}th{background:#f0f0f0}\n\
pre.json{background:#f7f7f7;border:1px solid #ddd;padding:.8em;overflow:auto;font-size:.8em;max-height:40em}\n";

// ---------------------------------------------------------------------------------------------
// Text helpers

fn elbow_text(e: [Elbow; 3]) -> String {
    let s: Vec<&str> = e
        .iter()
        .map(|e| match e {
            Elbow::Plus => "+1",
            Elbow::Minus => "−1",
        })
        .collect();
    format!("({})", s.join(", "))
}

/// The sign of a working mode's determinant as text: "> 0" or "< 0".
fn sign_text(s: i8) -> &'static str {
    if s > 0 {
        "> 0"
    } else {
        "< 0"
    }
}

/// Count of samples that are not regular, split by cause.
fn irregular_counts(d: &Designed) -> (usize, usize) {
    let mut unreachable = 0;
    let mut singular = 0;
    for s in &d.evaluation.samples {
        match s.value {
            PointValue::Ok(_) => {}
            PointValue::Unreachable(_) => unreachable += 1,
            PointValue::Singular => singular += 1,
        }
    }
    (unreachable, singular)
}

fn irregular_caption(d: &Designed) -> String {
    let (u, s) = irregular_counts(d);
    let total = d.evaluation.samples.len();
    if u + s == 0 {
        format!("All {total} samples are regular.")
    } else {
        format!(
            "Grey cells: {} of {total} samples are not regular ({u} out of reach, {s} singular) and carry no value.",
            u + s
        )
    }
}

// ---------------------------------------------------------------------------------------------
// Verdict

/// The verdict paragraph: the [`Verdict`] in words, then the delivered design, its bounds and
/// margins, and the run time.
fn verdict_paragraph(v: &Verdict, outcome: &DesignOutcome, spec: &Spec, seconds: f64) -> Markup {
    let class = if v.is_met() { "met" } else { "unmet" };
    let req = &v.request;
    let at_zeta = match req.zeta {
        ZetaRequest::Fixed(z) => format!("ζ = {}", angle(z)),
        ZetaRequest::Free { min, max } => format!("ζ ∈ [{}, {}]", angle(min), angle(max)),
    };
    let stages: Vec<String> = outcome
        .stages
        .iter()
        .map(|(name, t)| format!("{name} {} s", num(*t, 1)))
        .collect();
    html! {
        p class={ "verdict " (class) } {
            @match &v.finding {
                Finding::Met(m) => {
                    b { "Specification met." }
                    " A design admits a continuous, singularity-free redundant-angle field over \
                     the whole requested workspace 0 ≤ ξx ≤ " (angle(req.xi_x_max)) " at ζ = "
                    (angle(m.zeta)) ". "
                }
                Finding::MarginMissed(m) => {
                    b { "Specification not met." }
                    " At ζ = " (angle(m.zeta)) " the surface bound finds a continuous, \
                     singularity-free field on its grid up to the requested ξx_max = "
                    (angle(req.xi_x_max)) " (surface bound "
                    (opt_num(m.surface_bound, 2, "not computed"))
                    "), but the delivered field misses "
                    @if m.joints_in_range == Some(false)
                        || m.hardware.is_some_and(|h| h.broken[2] > 0) {
                        (missed_limits(m, req))
                    } @else {
                        "a margin (min |det Q| = " (opt_num(m.min_abs_det_q, 4, "—"))
                        ", min |det M| = " (opt_num(m.min_abs_det_m, 4, "—")) ")"
                    }
                    "; it is delivered as it is, and no field is claimed. "
                }
                Finding::NotReached(n) => {
                    b { "Specification not met." }
                    " No design of the search box admits a continuous, singularity-free field up \
                     to the requested ξx_max = " (angle(req.xi_x_max)) " at " (at_zeta)
                    "; the largest feasible ξx_max there is "
                    b { (angle(n.largest_feasible_xi_x_max)) } ". "
                    @if let Some(b) = n.delivered.and_then(|d| d.hardware)
                        .and_then(|h| broken_hardware(&h, &req.hardware)) {
                        b { "The delivered design's field breaks " (b) "." } " "
                    }
                    @if let Some(j) = &n.joint_ranges {
                        (joint_ranges_text(j, &req.hardware).trim_start_matches("; ")) ". "
                    }
                    @match &n.free_zeta {
                        FreeZeta::Reaches { zeta, surface_bound } => {
                            "Freeing ζ, the requested inclination becomes feasible at ζ = "
                            (angle(*zeta)) " on the search grid (surface bound "
                            (opt_num(*surface_bound, 2, "not computed")) "). "
                        }
                        FreeZeta::FallsShort { zeta, reach } => {
                            "Freeing ζ does not make it feasible either: the best ζ found, "
                            (angle(*zeta)) ", reaches ξx = " (angle(*reach)) ". "
                        }
                        FreeZeta::NotSearched => "No search over ζ was made. ",
                    }
                    @if let Some(a) = &n.alternative {
                        "The free-ζ design (ζ = " (angle(a.zeta)) ", ξx_max = "
                        (angle(a.xi_x_max)) ") is delivered in " code { "alternative/" }
                        " with its own report; it "
                        @if matches!(a.status, AlternativeStatus::Met { .. }) { "meets" }
                        @else { "does not meet" }
                        " the requested inclination with a field that keeps every margin. "
                    }
                }
            }
            @match &outcome.design {
                None => { b { "No design was delivered." } " " }
                Some(d) => { (delivered(d, spec)) }
            }
            "Run time " (num(seconds, 1)) " s"
            @if !stages.is_empty() { " (" (stages.join(", ")) ")" }
            "."
        }
        "\n"
    }
}

/// The verdict's sentences on the delivered design `d`: its dimensions and working mode, its
/// index beside the paper's, the lower bounds and the margins reached.
fn delivered(d: &Designed, spec: &Spec) -> Markup {
    let m = &d.mechanism;
    let rp = m.rp();
    let ev = &d.evaluation;
    let (u, s) = irregular_counts(d);
    html! {
        "The delivered design, for ξx_max = " (angle(d.xi_x_max)) ": r" sub { "b" } "/r"
        sub { "p" } " = " (num(m.rb() / rp, 4)) ", ψ = " (angle(m.psi())) ", ζ = "
        (angle(m.zeta())) ", l" sub { "2" } "/r" sub { "p" } " = " (num(m.l2() / rp, 4))
        ", l" sub { "3" } "/r" sub { "p" } " = " (num(m.l3() / rp, 4)) ", elbows "
        (elbow_text(m.elbows())) " (class " (d.mode.elbow_class) "), working mode det Q "
        (sign_text(d.mode.signs.det_q)) " and det M " (sign_text(d.mode.signs.det_m)) "; "
        (d.field.kind().as_str()) " field. "
        @match ev.max_error_index {
            Some(e) => {
                "Its Max(ΔE" sub { "max" } ")/(r" sub { "p" } "·Δθ̄) = " b { (num(e.value, 2)) }
                " (at ξx = " (num(e.xi_x, 3)) ", ξz = " (num(e.xi_z, 3)) "), beside the paper's "
                (PAPER_MAX_ERROR_INDEX) " (its optimum for ξx_max = 1.3 rad, ζ = 0). "
            }
            None => {
                "Its Max(ΔE" sub { "max" } ")/(r" sub { "p" } "·Δθ̄) is " b { "undefined" }
                ": some workspace samples are out of reach or singular (largest value on the \
                 regular samples: " (opt_num(ev.grid_max_error_index, 2, "none"))
                "; the paper's optimum is " (PAPER_MAX_ERROR_INDEX)
                " for ξx_max = 1.3 rad, ζ = 0). "
            }
        }
        "Lower bounds for any field: pointwise " (opt_num(d.bounds.pointwise, 2, "∞"))
        ", ring-wise continuity "
        (opt_num(d.bounds.continuity, 2, "∞ (no continuous singularity-free field)"))
        ", surface "
        (opt_num(d.bounds.surface, 2, "∞ (no continuous singularity-free field with that rate)"))
        " (fields whose torsion rate stays ≤ " (num(d.surface_rate, 2))
        " rad/rad); the delivered field's largest torsion rate is " (num(d.field_rate, 2))
        " rad/rad"
        @if d.bounds.stopped_early { " (ring evaluation stopped early)" }
        ". "
        "Margins reached: min |det Q| = " (opt_num(ev.min_abs_det_q.map(|e| e.value), 4, "—"))
        " (required " (num(spec.margins.det_q, 3)) "), min |det M| = "
        (opt_num(ev.min_abs_det_m.map(|e| e.value), 4, "—")) " (required "
        (num(spec.margins.det_m, 3)) "), min limb measure |w1 × w5| = "
        (opt_num(ev.min_limb_measure, 4, "—")) " (required " (num(spec.margins.limb, 3))
        "); margins "
        @if ev.margins_met { "held everywhere" } @else { b { "not held everywhere" } }
        ". "
        @if u + s > 0 { (u) " samples are out of reach and " (s) " singular. " }
    }
}

/// A figure's section: `title`, the figure's `body` (SVG of ours), its `caption`, then `after`
/// (e.g. a table).
fn figure(id: &str, title: &str, body: &str, caption: Markup, after: Option<Markup>) -> Markup {
    html! {
        section id=(id) {
            "\n"
            h2 { (title) }
            "\n"
            figure {
                "\n"
                div class="row" { (PreEscaped(body)) }
                "\n"
                figcaption { (caption) }
                "\n"
            }
            "\n"
            @if let Some(after) = after { (after) }
        }
        "\n"
    }
}

// ---------------------------------------------------------------------------------------------
// Fig. 10: the mechanism in 3-D

fn figure_mechanism(d: &Designed) -> Result<Markup> {
    let m = &d.mechanism;
    let svg = draw_mechanism(d)?;
    let caption = html! {
        "The delivered design (r" sub { "p" } " = " (num(m.rp(), 3)) ") in the base frame B, at \
         the field's home pose and at its most inclined pose (ξx = ξx_max, in the direction ξz of \
         the largest error index), both on one scale. Axes: X and Y of B horizontal, Z vertical \
         (the short triad at the base centre); base triangle through the U1 centres, platform \
         triangle through the U2 centres, each limb drawn U1–J3–U2 with its joint centres, and \
         the three constraint forces through O along w2 (thin lines, length ±"
        (num(FORCE_LENGTH, 2)) " r" sub { "p" } "). Cf. the paper's Fig. 10."
    };
    Ok(figure(
        "fig10",
        "Fig. 10 — the mechanism",
        &svg,
        caption,
        None,
    ))
}

// ---------------------------------------------------------------------------------------------
// Fig. 12: det Q and det M

fn extremum_mark(
    e: Option<uru3::eval::workspace::Extremum>,
    prefix: &str,
    digits: usize,
) -> Vec<Mark> {
    e.map(|e| Mark {
        xi_z: e.xi_z,
        xi_x: e.xi_x,
        label: format!("{prefix}{}", num(e.value, digits)),
    })
    .into_iter()
    .collect()
}

fn figure_singularity(d: &Designed, spec: &Spec) -> Result<Markup> {
    let q = Grid::from_design(d, |_, _, _, p| p.det_q);
    let m = Grid::from_design(d, |_, _, _, p| p.det_m);
    let ev = &d.evaluation;
    let size = (550, 380);
    let svg_q = heat_map(&HeatMap {
        marks: extremum_mark(ev.min_abs_det_q, "min |det Q| ", 3),
        ..HeatMap::new(
            "det Q (constraint)",
            &q,
            Scale::diverging(q.finite()),
            "det Q",
            size,
        )
    })?;
    let svg_m = heat_map(&HeatMap {
        marks: extremum_mark(ev.min_abs_det_m, "min |det M| ", 3),
        ..HeatMap::new(
            "det M (actuation)",
            &m,
            Scale::diverging(m.finite()),
            "det M",
            size,
        )
    })?;
    let place = |e: Option<uru3::eval::workspace::Extremum>| {
        e.map_or("—".to_string(), |e| {
            format!(
                "{} at ξx = {}, ξz = {}",
                num(e.value, 4),
                num(e.xi_x, 3),
                num(e.xi_z, 3)
            )
        })
    };
    let caption = html! {
        "Distances to the constraint singularity (det Q) and the actuation singularity (det M) \
         over the workspace, on a diverging scale around 0 (blue negative, red positive). Working \
         mode: det Q " (sign_text(d.mode.signs.det_q)) ", det M " (sign_text(d.mode.signs.det_m))
        ". Margin |det Q| ≥ " b { (num(spec.margins.det_q, 3)) } ": reached min |det Q| = "
        (place(ev.min_abs_det_q))
        @if ev.det_q_changes_sign { " — " b { "det Q changes sign" } }
        "; margin |det M| ≥ " b { (num(spec.margins.det_m, 3)) } ": reached min |det M| = "
        (place(ev.min_abs_det_m))
        @if ev.det_m_changes_sign { " — " b { "det M changes sign" } }
        " (crosses). " (irregular_caption(d)) " Cf. the paper's Fig. 12."
    };
    Ok(figure(
        "fig12",
        "Fig. 12 — singularity measures det Q and det M",
        &(svg_q + &svg_m),
        caption,
        None,
    ))
}

// ---------------------------------------------------------------------------------------------
// Hardware: the ranges the joints use and the least clearance over the workspace

fn figure_hardware(d: &Designed, h: &HardwareSummary, spec: &Spec) -> Result<Markup> {
    let hw = &spec.hardware;
    let res = d.evaluation.resolution;
    let limit = |v: Option<f64>| v.map_or("not checked".to_string(), |x| num(x, 4));
    let at = |a: Option<AtPose>| {
        a.map_or("—".to_string(), |a| {
            format!(
                "{} rad at ξz = {}, ξx = {}, φ = {}",
                num(a.value, 4),
                num(a.pose.xi_z, 3),
                num(a.pose.xi_x, 3),
                num(a.pose.phi, 3)
            )
        })
    };
    let fine = d.evaluation.finest_resolution();
    let ranges = html! {
        "On the " (fine.n_x) " × " (fine.n_z) " grid of the evaluation (" (h.checked) " of "
        (h.poses) " poses assemble): largest U-joint bend " (at(h.max_bend)) " (limit "
        (limit(hw.u_joint_max_bend)) "); elbow from " (at(h.min_elbow)) " to " (at(h.max_elbow))
        " (range [" (limit(hw.elbow_min)) ", " (limit(hw.elbow_max)) "]). "
        @if h.holds() { "Every hardware limit is held." } @else {
            b { "Poses breaking a limit: bend " (h.broken[0]) ", elbow " (h.broken[1])
                ", clearance " (h.broken[2]) "." }
        }
    };
    // The map only when a clearance is asked for (its distances are computed then).
    let Some(min) = hw.min_clearance else {
        return Ok(html! {
            section id="hardware" { "\n" h2 { "Hardware" } "\n" p { (ranges) } "\n" }
            "\n"
        });
    };
    let map = clearance_grid(&d.mechanism, hw, &d.field, d.evaluation.xi_x_max, res);
    let g = Grid {
        n_x: res.n_x,
        n_z: res.n_z,
        x_max: d.evaluation.xi_x_max,
        values: map.iter().map(|c| c.map(|c| c.distance)).collect(),
    };
    let marks = h
        .least_clearance
        .map(|(c, p)| Mark {
            xi_z: p.xi_z,
            xi_x: p.xi_x,
            label: format!("least {}", num(c.distance, 3)),
        })
        .into_iter()
        .collect();
    let svg = heat_map(&HeatMap {
        marks,
        zero: Some(RED),
        ..HeatMap::new(
            "least clearance between unjoined bodies",
            &g,
            Scale::sequential(g.finite()),
            "clearance",
            (900, 420),
        )
    })?;
    let caption = html! {
        "The least distance between any two bodies not joined by a joint (links as capsules of          radius " (limit(hw.link_radius)) ", joint housings " (limit(hw.joint_radius))
        ", base and platform as discs) at each pose of the delivered field, on the "
        (res.n_x) " × " (res.n_z) " grid; red where bodies touch or overlap. Required "
        b { (num(min, 4)) } ". "
        @if let Some((c, p)) = h.least_clearance {
            "Least " b { (num(c.distance, 4)) } " between " (c.a.to_string()) " and "
            (c.b.to_string()) " at ξz = " (num(p.xi_z, 3)) ", ξx = " (num(p.xi_x, 3))
            ", φ = " (num(p.phi, 3)) " (cross; on the finer grid). "
        }
        (ranges)
    };
    Ok(figure(
        "hardware",
        "Hardware — joint ranges and least clearance",
        &svg,
        caption,
        None,
    ))
}

// ---------------------------------------------------------------------------------------------
// Fig. 13: the redundant angle and the torsion

fn figure_redundant_angle(d: &Designed) -> Result<Markup> {
    // The field's own values on the regular samples (it is defined everywhere, but irregular
    // samples are shown as such on every map).
    let phi = Grid::from_design(d, |_, _, phi, _| phi);
    let sigma = Grid::from_design(d, |_, z, phi, _| z + phi);
    let size = (550, 380);
    let svg_phi = heat_map(&HeatMap::new(
        "redundant angle φ (rad)",
        &phi,
        Scale::sequential(phi.finite()),
        "φ (rad)",
        size,
    ))?;
    let svg_sigma = heat_map(&HeatMap::new(
        "torsion σ = ξz + φ (rad)",
        &sigma,
        Scale::sequential(sigma.finite()),
        "σ (rad)",
        size,
    ))?;
    let at0 = d.field.torsion(0.0, 0.0);
    let caption = html! {
        "The fitted " (d.field.kind().as_str()) " field: the redundant angle φ(ξx, ξz) and the \
         torsion σ = ξz + φ over the workspace (values not wrapped). Torsion at the vertical: \
         σ(0, 0) = " (angle(at0)) ". " (irregular_caption(d)) " Cf. the paper's Fig. 13."
    };
    Ok(figure(
        "fig13",
        "Fig. 13 — redundant angle φ and torsion σ",
        &(svg_phi + &svg_sigma),
        caption,
        None,
    ))
}

// ---------------------------------------------------------------------------------------------
// Fig. 14: the error index

fn figure_error_index(d: &Designed) -> Result<Markup> {
    let g = Grid::from_design(d, |_, _, _, p| p.index);
    let ev = &d.evaluation;
    let marks = extremum_mark(ev.max_error_index, "max ", 2);
    let svg = heat_map(&HeatMap {
        marks,
        ..HeatMap::new(
            "ΔEmax / (rp·Δθ̄)",
            &g,
            Scale::sequential(g.finite()),
            "index",
            (900, 420),
        )
    })?;
    let caption = html! {
        "The normalised uncompensatable error index ΔE" sub { "max" } "/(r" sub { "p" }
        "·Δθ̄) over the workspace. "
        @match ev.max_error_index {
            Some(e) => {
                "Refined maximum " b { (num(e.value, 3)) } " at ξx = " (num(e.xi_x, 4))
                ", ξz = " (num(e.xi_z, 4)) " (cross; " (ev.refinement_levels)
                " refinement level(s), last relative change "
                (opt_num(ev.refinement_change, 5, "—")) ")"
            }
            None => "No refined maximum: some samples are not regular",
        }
        "; largest grid value " (opt_num(ev.grid_max_error_index, 3, "—"))
        ". The paper's optimum for ξx_max = 1.3 rad, ζ = 0 is " (PAPER_MAX_ERROR_INDEX) ". "
        (irregular_caption(d)) " Cf. the paper's Fig. 14."
    };
    Ok(figure(
        "fig14",
        "Fig. 14 — error index over the workspace",
        &svg,
        caption,
        None,
    ))
}

// ---------------------------------------------------------------------------------------------
// Error sources

fn figure_sources(d: &Designed) -> Result<Markup> {
    let total = Grid::from_design(d, |_, _, _, p| p.index);
    let grids: Vec<Grid> = (0..4)
        .map(|k| Grid::from_design(d, move |_, _, _, p| p.per_source[k]))
        .collect();
    // Maxima over xi_z per ring, as lines.
    let rows_total = total.row_max();
    let rows: Vec<Vec<(f64, Option<f64>)>> = grids.iter().map(Grid::row_max).collect();
    let x_max = if total.x_max > 0.0 { total.x_max } else { 1e-6 };
    let lines_svg = ring_maxima_chart(&rows_total, &rows, x_max)?;
    // Four small maps on one common scale, so the shares compare.
    let scale = Scale::sequential(grids.iter().flat_map(|g| g.finite()));
    let mut maps = String::new();
    for (k, g) in grids.iter().enumerate() {
        let title = format!("source {}", SOURCE_NAMES[k]);
        maps.push_str(&heat_map(&HeatMap::new(
            &title,
            g,
            scale,
            "index",
            (550, 300),
        ))?);
    }
    // Table of maxima.
    let total_max = total.argmax().map(|t| t.0);
    let table = html! {
        table {
            tr {
                th { "error source" } th { "max over workspace" } th { "at ξx" } th { "at ξz" }
                th { "ratio to Max(ΔEmax)" }
            }
            "\n"
            @for (k, g) in grids.iter().enumerate() {
                tr {
                    th { (SOURCE_NAMES[k]) }
                    @match g.argmax() {
                        Some((v, x, z)) => {
                            @let ratio = total_max.filter(|t| *t > 0.0).map(|t| v / t);
                            td { (num(v, 3)) } td { (num(x, 3)) } td { (num(z, 3)) }
                            td { (opt_num(ratio, 3, "—")) }
                        }
                        None => { td { "—" } td { "—" } td { "—" } td { "—" } }
                    }
                }
                "\n"
            }
            tr {
                th { "all sources together" }
                td { (opt_num(total_max, 3, "—")) }
                td { (opt_num(total.argmax().map(|t| t.1), 3, "—")) }
                td { (opt_num(total.argmax().map(|t| t.2), 3, "—")) }
                td { "1" }
            }
        }
        "\n"
    };
    let caption = html! {
        "Each error source alone (only its three virtual-joint errors, one per limb, each |Δθ| ≤ \
         Δθ̄, the other sources absent): its normalised worst-case error of O. Left: the largest \
         value over ξz on every ring; right: the four sources on one common scale. Maxima over \
         the grid in the table (the sources' worst cases do not add: the combined index is the \
         worst case of their sum). " (irregular_caption(d))
    };
    let body = format!("{lines_svg}{maps}");
    Ok(figure(
        "sources",
        "Each error source's share",
        &body,
        caption,
        Some(table),
    ))
}

// ---------------------------------------------------------------------------------------------
// Bounds per ring

fn figure_bounds(d: &Designed) -> Result<Markup> {
    let rings = &d.bounds.rings;
    let field = Grid::from_design(d, |_, _, _, p| p.index).row_max();
    let svg = bounds_chart(rings, &field, d.xi_x_max)?;
    let infinite: usize = rings
        .iter()
        .map(|r| r.pointwise.is_none() as usize + r.continuity.is_none() as usize)
        .sum();
    let caption = html! {
        "Per ring ξx = const: the pointwise bound (best index over the torsion alone, worst \
         direction), the continuity bound (least level whose sublevel set holds a zero-net-turn \
         loop) and the fitted field's largest index on the workspace grid's rings. Workspace \
         bounds: pointwise " (opt_num(d.bounds.pointwise, 3, "∞")) ", continuity "
        (opt_num(d.bounds.continuity, 3, "∞")) ". " (rings.len()) " ring(s) evaluated"
        @if d.bounds.stopped_early {
            ", the evaluation stopped early (outer rings already exceeded the cut-off)"
        }
        @if infinite > 0 {
            "; " (infinite) " infinite ring bound(s) are marked by triangles at the top edge"
        }
        "."
    };
    Ok(figure("bounds", "Bounds per ring", &svg, caption, None))
}

// ---------------------------------------------------------------------------------------------
// The price of smoothness

fn figure_rate(d: &Designed, spec: &Spec) -> Result<Markup> {
    let svg = rate_chart(&d.rate_curve, spec.max_torsion_rate)?;
    let caption = html! {
        "The price of smoothness: the least Max(ΔE" sub { "max" } ")/(r" sub { "p" } "·Δθ̄) any \
         continuous field can reach when its torsion may change by at most the given rate, for \
         the delivered design and working mode (surface bound on the 14 × 72 × 144 grid, exact \
         margins). The spec's limit is " (num(spec.max_torsion_rate, 2)) " rad/rad; the \
         delivered field's largest rate is " (num(d.field_rate, 2)) " rad/rad."
    };
    Ok(figure(
        "rate",
        "Surface bound against the rate limit",
        &svg,
        caption,
        None,
    ))
}

// ---------------------------------------------------------------------------------------------
// Singularity walls over the requested workspace

fn figure_walls(outcome: &DesignOutcome, d: &Designed, spec: &Spec) -> Result<Markup> {
    let map = wall_map(
        &d.mechanism,
        spec.xi_x_max.max(1e-6),
        WallResolution::default(),
        &spec.margins,
        d.mode.signs,
    );
    let res = map.resolution;
    let no_loop = &map.no_loop;
    let grid = Grid {
        n_x: res.n_rings,
        n_z: res.n_z,
        x_max: map.xi_x_max,
        values: map.admissible.iter().map(|v| Some(*v)).collect(),
    };
    let walls = map.walls();
    let mut lines = vec![HLine {
        xi_x: outcome.largest_feasible_xi_x_max,
        label: format!(
            "largest feasible ξx_max = {}",
            num(outcome.largest_feasible_xi_x_max, 3)
        ),
    }];
    if (d.xi_x_max - outcome.largest_feasible_xi_x_max).abs() > 1e-9 {
        lines.push(HLine {
            xi_x: d.xi_x_max,
            label: format!("design ξx_max = {}", num(d.xi_x_max, 3)),
        });
    }
    let svg = heat_map(&HeatMap {
        lines,
        zero: Some(BLACK),
        flags: no_loop.clone(),
        ..HeatMap::new(
            "admissible fraction of torsions σ",
            &grid,
            Scale::Sequential(0.0, grid.finite().fold(0.0, f64::max).max(1e-3)),
            "fraction",
            (900, 420),
        )
    })?;
    let no_loop_text = no_loop
        .iter()
        .map(|x| num(*x, 3))
        .collect::<Vec<_>>()
        .join(", ");
    let caption = html! {
        "Singularity walls of the delivered design over the " b { "requested" }
        " workspace 0 ≤ ξx ≤ " (angle(spec.xi_x_max)) ": at each ring ξx and direction ξz, the \
         fraction of the " (res.n_s) " torsions σ at which the pose is reachable and keeps the \
         margins (|det Q| ≥ " (num(spec.margins.det_q, 3)) ", |det M| ≥ "
        (num(spec.margins.det_m, 3)) ", limb measure ≥ " (num(spec.margins.limb, 3))
        ") with the working mode's signs; 0 (black) is a wall that no field can cross. " (walls)
        " of " (res.n_rings * res.n_z) " cells are walls. A continuous field also needs, on \
         every ring, a zero-net-turn loop of admissible torsions around ξz: "
        @if no_loop.is_empty() { "every ring has one on this grid" } @else {
            "the rings marked by red dots at the right edge have none (ξx = " (no_loop_text) ")"
        }
        ". Grid: " (res.n_rings) " rings × " (res.n_z) " directions × " (res.n_s) " torsions."
    };
    Ok(figure(
        "walls",
        "Singularity walls over the requested workspace",
        &svg,
        caption,
        None,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use uru3::design::bounds::{workspace_bounds, BoundResolution, Mode};
    use uru3::design::flow::ZetaFinding;
    use uru3::eval::workspace::{evaluate_workspace, Resolution};
    use uru3::model::field::Field;
    use uru3::model::mechanism::Mechanism;
    use uru3::model::modes::{Margins, Signs};

    const SUMMARY: &str = "{\n  \"spec_met\": true,\n  \"note\": \"<a & b>\"\n}";

    /// A small real design: the reference mechanism of CONVENTIONS §6 with a constant-torsion field.
    fn designed(xi_x_max: f64, margins: &Margins) -> Designed {
        let m = Mechanism::spec_reference([Elbow::Plus; 3]);
        let field = Field::constant_torsion(1.0, 2, Field::uniform_knots(xi_x_max, 3)).unwrap();
        let evaluation = evaluate_workspace(
            &m,
            &field,
            xi_x_max,
            Resolution { n_x: 5, n_z: 24 },
            margins,
            0.005,
            1,
        );
        let signs = match evaluation.samples[0].value {
            PointValue::Ok(p) => Signs {
                det_q: if p.det_q > 0.0 { 1 } else { -1 },
                det_m: if p.det_m > 0.0 { 1 } else { -1 },
            },
            _ => Signs {
                det_q: 1,
                det_m: -1,
            },
        };
        let res = BoundResolution {
            n_rings: 4,
            n_z: 24,
            n_s: 48,
        };
        let bounds = workspace_bounds(&m, xi_x_max, &res, margins, signs, 2.0, f64::INFINITY);
        Designed {
            xi_x_max,
            mechanism: m,
            mode: Mode {
                elbow_class: 0,
                signs,
            },
            bounds,
            field_rate: field.max_torsion_rate(xi_x_max, 5, 12),
            surface_rate: 2.0,
            rate_curve: vec![(1.0, Some(5.0)), (2.0, Some(4.0)), (4.0, None)],
            field,
            evaluation,
            hardware: None,
            evaluations: 0,
        }
    }

    fn margins() -> Margins {
        Margins {
            det_q: 0.02,
            det_m: 0.02,
            limb: 0.02,
        }
    }

    fn spec(xi_x_max: f64) -> Spec {
        Spec {
            xi_x_max,
            zeta: 0.1,
            margins: margins(),
            ..Spec::default()
        }
    }

    fn check_common(page: &str) {
        assert!(page.starts_with("<!DOCTYPE html>"));
        assert!(page.trim_end().ends_with("</html>"));
        assert!(!page.contains("NaN"), "page contains NaN");
        assert!(!page.contains("inf<") && !page.contains(">inf"));
        // Self-contained: no scripts, no external resources.
        assert!(!page.contains("<script"));
        assert!(!page.contains("http://") && !page.contains("https://"));
        assert!(!page.contains("src=") && !page.contains("<link"));
        // The summary JSON, escaped, in a <pre>.
        assert!(page.contains("<pre class=\"json\">{\n  &quot;spec_met&quot;: true,"));
        assert!(page.contains("&lt;a &amp; b&gt;"));
        assert!(!page.contains("<a & b>"));
    }

    fn svg_count(page: &str) -> usize {
        page.matches("<svg").count()
    }

    /// The page's text between `<section id="{id}"` and its end.
    fn section<'a>(page: &'a str, id: &str) -> &'a str {
        let start = page
            .find(&format!("<section id=\"{id}\""))
            .unwrap_or_else(|| panic!("no section {id}"));
        let rest = &page[start..];
        &rest[..rest.find("</section>").unwrap()]
    }

    #[test]
    fn met_report_has_verdict_every_figure_and_the_summary() {
        let d = designed(0.4, &margins());
        let outcome = DesignOutcome {
            spec_met: true,
            design: Some(d),
            largest_feasible_xi_x_max: 0.4,
            best_zeta: None,
            alternative: None,
            joint_ranges: None,
            stages: vec![],
        };
        let page = render_report(&outcome, &spec(0.4), 12.34, SUMMARY).unwrap();
        check_common(&page);
        assert!(page.contains("Specification met."));
        assert!(page.contains("Run time 12.3 s"));
        assert!(page.contains("37.5"));
        assert!(page.contains("pointwise") && page.contains("continuity"));
        assert!(page.contains("min |det Q|") && page.contains("min |det M|"));
        for id in ["fig10", "fig12", "fig13", "fig14", "sources", "bounds"] {
            assert!(
                section(&page, id).contains("<svg"),
                "figure {id} has no chart"
            );
        }
        assert!(
            !page.contains("id=\"walls\""),
            "walls are only drawn when the spec is not met"
        );
        // 1 (mechanism) + 2 (det Q, det M) + 2 (phi, sigma) + 1 (index) + 1 + 4 (sources) + 1
        // (bounds) + 1 (rate).
        assert_eq!(svg_count(&page), 13);
        assert!(section(&page, "rate").contains("<svg"));
        assert!(section(&page, "sources").contains("<table>"));
        // Plotters wrote the text as SVG text elements.
        assert!(section(&page, "fig14").contains("<text"));
        assert!(page.len() < 3_000_000);
    }

    #[test]
    fn unmet_report_adds_the_wall_map_and_counts_irregular_samples() {
        // Requested 1.2 rad, delivered 0.4 rad: the wall map covers the requested workspace.
        let d = designed(0.4, &margins());
        let outcome = DesignOutcome {
            spec_met: false,
            design: Some(d),
            largest_feasible_xi_x_max: 0.4,
            best_zeta: Some(ZetaFinding {
                zeta: 0.3,
                feasible: false,
                surface_bound: None,
                reach: 0.5,
            }),
            alternative: None,
            joint_ranges: None,
            stages: vec![
                ("search".to_string(), 0.75),
                ("fit <field>".to_string(), 0.25),
            ],
        };
        let page = render_report(&outcome, &spec(1.2), 1.0, SUMMARY).unwrap();
        check_common(&page);
        assert!(page.contains("Specification not met."));
        assert!(page.contains("Run time 1.0 s (search 0.8 s, fit &lt;field&gt; 0.2 s)."));
        assert!(page.contains("largest feasible ξx_max there is <b>0.400 rad"));
        let walls = section(&page, "walls");
        assert!(walls.contains("<svg"));
        assert!(walls.contains("largest feasible ξx_max = 0.400"));
        assert_eq!(svg_count(&page), 14);
    }

    #[test]
    fn irregular_samples_are_grey_and_counted() {
        // Torsion 0 at the vertical is the constraint singularity: some samples are singular.
        let mut d = designed(0.4, &margins());
        let field = Field::constant_torsion(0.0, 1, Field::uniform_knots(0.4, 2)).unwrap();
        d.evaluation = evaluate_workspace(
            &d.mechanism,
            &field,
            0.4,
            Resolution { n_x: 5, n_z: 12 },
            &margins(),
            0.005,
            0,
        );
        d.field = field;
        let bad = d.evaluation.singular + d.evaluation.unreachable;
        assert!(bad > 0);
        let outcome = DesignOutcome {
            spec_met: true,
            design: Some(d),
            largest_feasible_xi_x_max: 0.4,
            best_zeta: None,
            alternative: None,
            joint_ranges: None,
            stages: vec![],
        };
        let page = render_report(&outcome, &spec(0.4), 0.5, SUMMARY).unwrap();
        check_common(&page);
        assert!(page.contains(&format!("{bad} of 60 samples are not regular")));
        assert!(page.contains("is <b>undefined</b>"));
        assert!(
            page.contains("fill=\"#969696\""),
            "irregular samples are drawn in the neutral grey"
        );
    }

    #[test]
    fn no_design_says_so() {
        let outcome = DesignOutcome {
            spec_met: false,
            design: None,
            largest_feasible_xi_x_max: 0.2,
            best_zeta: Some(ZetaFinding {
                zeta: 0.5,
                feasible: true,
                surface_bound: Some(40.0),
                reach: 1.3,
            }),
            alternative: None,
            joint_ranges: None,
            stages: vec![],
        };
        let page = render_report(&outcome, &spec(1.3), 2.0, SUMMARY).unwrap();
        check_common(&page);
        assert!(page.contains("No design was delivered"));
        assert!(page.contains("surface bound 40.00"));
        assert_eq!(svg_count(&page), 0);
    }
}
