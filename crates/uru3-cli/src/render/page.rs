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
use uru3::certify::workspace::{BoxStatus, Certificate};
use uru3::design::bounds::{wall_map, WallResolution};
use uru3::design::flow::{DesignOutcome, Designed, PAPER_MAX_ERROR_INDEX};
use uru3::design::optimisation::Spec;
use uru3::design::verdict::{verdict, AlternativeStatus, Finding, FreeZeta, Verdict, ZetaRequest};
use uru3::eval::hardware::{clearance_grid, AtPose, HardwareSummary};
use uru3::eval::workspace::PointValue;
use uru3::model::mechanism::Elbow;
use uru3_answers::answers::certify::{certificate_text, not_covered};
use uru3_answers::answers::limits::{broken_hardware, joint_ranges_text, missed_limits};
mod figures;
use figures::{
    figure_bounds, figure_certificate, figure_error_index, figure_hardware, figure_mechanism,
    figure_rate, figure_redundant_angle, figure_singularity, figure_sources, figure_walls,
};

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
        ]);
        if let Some(c) = &d.certificate {
            figures.push(figure_certificate(d, c)?);
        }
        figures.extend([figure_sources(d)?, figure_bounds(d)?, figure_rate(d, spec)?]);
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
            certificate: None,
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
