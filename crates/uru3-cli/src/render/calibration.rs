//! The calibration report's page (`report.html` of `uru3 calibrate`): one self-contained page
//! with the outcome in numbers, the residual of every row before and after, the identified
//! combinations with ±3 standard errors (against the truth when known), O's displacement over
//! the held-out poses against the bound `index·rp·Δθ̄`, and the run summary.

use super::charts::{finish_svg, FONT};
use super::num;
use super::page::report_page;
use anyhow::Result;
use maud::{html, Markup, PreEscaped};
use plotters::prelude::*;
use uru3::calibration::verification::HeldOutPose;
use uru3_answers::answers::calibration::{residual_rms, CalibrationRun};

/// One series of points: a label, a colour and `(x, y)` points.
struct Points {
    label: String,
    colour: RGBColor,
    points: Vec<(f64, f64)>,
    /// Vertical bars `(x, low, high)` drawn with the points.
    bars: Vec<(f64, f64, f64)>,
    /// Joined by lines.
    line: bool,
}

/// A chart of point series (finite points only), as SVG.
fn points_chart(title: &str, x_label: &str, y_label: &str, series: &[Points]) -> Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (720, 380)).into_drawing_area();
        root.fill(&WHITE)?;
        let ok = |x: f64| x.is_finite() && x.abs() < 1e100;
        let mut xs: Vec<f64> = Vec::new();
        let mut ys: Vec<f64> = Vec::new();
        for s in series {
            for &(x, y) in s.points.iter().filter(|p| ok(p.0) && ok(p.1)) {
                xs.push(x);
                ys.push(y);
            }
            for &(x, lo, hi) in s.bars.iter().filter(|b| ok(b.0) && ok(b.1) && ok(b.2)) {
                xs.push(x);
                ys.extend([lo, hi]);
            }
        }
        let span = |v: &[f64]| {
            let (a, b) = v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |m, &x| {
                (m.0.min(x), m.1.max(x))
            });
            if !a.is_finite() {
                (0.0, 1.0)
            } else if b - a <= 1e-300_f64.max(1e-12 * a.abs()) {
                (a - 0.5 * a.abs().max(1e-300), b + 0.5 * b.abs().max(1e-300))
            } else {
                let pad = 0.06 * (b - a);
                (a - pad, b + pad)
            }
        };
        let (x0, x1) = span(&xs);
        let (y0, y1) = span(&ys);
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FONT, 17))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .draw()?;
        for s in series {
            let c = s.colour;
            let pts: Vec<(f64, f64)> = s
                .points
                .iter()
                .copied()
                .filter(|p| ok(p.0) && ok(p.1))
                .collect();
            for &(x, lo, hi) in s.bars.iter().filter(|b| ok(b.0) && ok(b.1) && ok(b.2)) {
                chart.draw_series(std::iter::once(PathElement::new(
                    vec![(x, lo), (x, hi)],
                    c.stroke_width(1),
                )))?;
            }
            if s.line {
                chart.draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(1)))?;
            }
            chart
                .draw_series(pts.iter().map(|&q| Circle::new(q, 3, c.filled())))?
                .label(s.label.clone())
                .legend(move |(x, y)| Circle::new((x + 8, y), 3, c.filled()));
        }
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.85))
            .draw()?;
        root.present()?;
    }
    Ok(finish_svg(svg))
}

const BEFORE: RGBColor = RGBColor(200, 80, 40);
const AFTER: RGBColor = RGBColor(31, 119, 180);
const TRUTH: RGBColor = RGBColor(30, 30, 30);
const PURPLE: RGBColor = RGBColor(148, 103, 189);

/// log10 of a positive number (residuals span decades: they are drawn on a log axis).
fn log10(x: f64) -> Option<f64> {
    (x > 0.0).then(|| x.log10())
}

/// The residual figures: each row's orientation residual and marker RMS, before and after.
fn residual_figures(run: &CalibrationRun) -> Result<Vec<String>> {
    let c = run.calibration;
    let mut out = Vec::new();
    type Pick = fn(&uru3::calibration::identification::RowResidual) -> Option<f64>;
    let kinds: [(&str, &str, Pick); 2] = [
        ("orientation residual", "log10 angle (rad)", |r| {
            r.orientation
        }),
        (
            "marker residual (RMS)",
            "log10 distance (length unit)",
            |r| r.marker_rms,
        ),
    ];
    for (what, unit, pick) in kinds {
        let series =
            |label: &str, colour, rows: &[uru3::calibration::identification::RowResidual]| Points {
                label: label.into(),
                colour,
                points: rows
                    .iter()
                    .filter_map(|r| Some((r.line as f64, log10(pick(r)?)?)))
                    .collect(),
                bars: Vec::new(),
                line: false,
            };
        let s = [
            series("nominal model (before)", BEFORE, &c.before),
            series("identified model (after)", AFTER, &c.after),
        ];
        if s.iter().all(|s| s.points.is_empty()) {
            continue;
        }
        out.push(points_chart(
            &format!("{what} of each row"),
            "line of the measurement file",
            unit,
            &s,
        )?);
    }
    Ok(out)
}

/// The identified combinations (rad or length unit, as their base parameter): each estimate
/// with ±3 standard errors, and the truth when known.
fn estimates_figure(run: &CalibrationRun) -> Result<Option<String>> {
    let c = run.calibration;
    if c.identified.is_empty() {
        return Ok(None);
    }
    let truth = run.verification.truth.as_ref();
    let est = Points {
        label: "estimate ± 3 standard errors".into(),
        colour: AFTER,
        points: c
            .identified
            .iter()
            .enumerate()
            .map(|(k, i)| (k as f64, i.estimate))
            .collect(),
        bars: c
            .identified
            .iter()
            .enumerate()
            .map(|(k, i)| {
                (
                    k as f64,
                    i.estimate - 3.0 * i.standard_error,
                    i.estimate + 3.0 * i.standard_error,
                )
            })
            .collect(),
        line: false,
    };
    let mut series = vec![est];
    if let Some(t) = truth {
        series.push(Points {
            label: "truth".into(),
            colour: TRUTH,
            points: t
                .identified
                .iter()
                .enumerate()
                .map(|(k, a)| (k as f64, a.truth))
                .collect(),
            bars: Vec::new(),
            line: false,
        });
    }
    Ok(Some(points_chart(
        "identified combinations",
        "combination (table below)",
        "value (rad or length unit)",
        &series,
    )?))
}

/// O's displacement over the held-out poses (compensated): true, predicted (plus the offset
/// no instrument sees), and the design's bounds.
fn displacement_figure(run: &CalibrationRun) -> Result<Option<String>> {
    let Some(h) = run
        .verification
        .truth
        .as_ref()
        .map(|t| &t.held_out)
        .filter(|h| !h.poses.is_empty())
    else {
        return Ok(None);
    };
    let offset = nalgebra::Vector3::from(h.center_offset);
    let series = |label: &str, colour, f: &dyn Fn(&HeldOutPose) -> f64| Points {
        label: label.into(),
        colour,
        points: h
            .poses
            .iter()
            .enumerate()
            .map(|(k, p)| (k as f64, f(p)))
            .collect(),
        bars: Vec::new(),
        line: true,
    };
    let norm = |v: [f64; 3]| nalgebra::Vector3::from(v).norm();
    Ok(Some(points_chart(
        "displacement of O over the held-out poses (compensated)",
        "held-out pose",
        "length unit",
        &[
            series("true |ΔO|", TRUTH, &|p| norm(p.center_true)),
            series(
                "predicted by the identified model (+ offset)",
                AFTER,
                &|p| (nalgebra::Vector3::from(p.center_predicted) + offset).norm(),
            ),
            series("bound: paper index·rp·Δθ̄", BEFORE, &|p| p.bound_paper),
            series("bound: full model·rp·Δθ̄", PURPLE, &|p| p.bound_full),
        ],
    )?))
}

/// Render the report page of `uru3 calibrate`; `summary_json` is shown verbatim (escaped).
pub fn render_calibration(run: &CalibrationRun, summary_json: &str) -> Result<String> {
    let c = run.calibration;
    let truth = run.verification.truth.as_ref();
    let e = |x: Option<f64>| x.map_or_else(|| "none".to_string(), |v| format!("{v:.3e}"));
    let mut figures: Vec<(String, String)> = residual_figures(run)?
        .into_iter()
        .map(|s| (s, "Each row's residual under the nominal design (before) and under the identified errors (after), on a log axis.".to_string()))
        .collect();
    if let Some(s) = estimates_figure(run)? {
        figures.push((s, "Each identified combination's estimate with ±3 standard errors; with a truth, its true value.".into()));
    }
    if let Some(s) = displacement_figure(run)? {
        figures.push((s, "The displacement of O the built mechanism really has at each held-out pose, what the identified model predicts, and the design's bound index·rp·Δθ̄ there.".into()));
    }
    let content = html! {
        p {
            "Design " code { (run.design_path) } ", measurements " code { (run.measurements_path) } ": "
            (c.before.len()) " rows, " (c.identified.len()) " identified combinations, "
            (c.unidentifiable.len()) " not identifiable, " (c.outliers.len()) " outlier row(s); "
            (c.evaluations) " residual evaluations, variance factor " (num(c.variance_factor, 3)) ". "
            "RMS orientation residual " (e(residual_rms(c, &c.before, |r| r.orientation))) " rad before, "
            (e(residual_rms(c, &c.after, |r| r.orientation))) " rad after; RMS marker residual "
            (e(residual_rms(c, &c.before, |r| r.marker_rms))) " before, " (e(residual_rms(c, &c.after, |r| r.marker_rms))) " after."
        }
        "\n"
        @for (svg, caption) in &figures {
            figure { "\n" (PreEscaped(svg.as_str())) "\n" figcaption { (caption) } "\n" }
            "\n"
        }
        h2 { "Identified combinations" }
        "\n"
        (identified_table(run))
        "\n"
        @if !c.unidentifiable.is_empty() {
            h2 { "Not identifiable" }
            "\n"
            table {
                tr { th { "combination" } th { "visible with" } }
                @for u in &c.unidentifiable {
                    tr { td { (u.direction.describe()) } td { (u.visible_with.describe()) } }
                }
            }
            "\n"
        }
        @if let Some(t) = truth {
            p {
                "Against the truth: the largest |estimate − truth| is " (num(t.largest_z, 2))
                " standard errors. "
                @if t.held_out.poses.is_empty() {
                    "Compensation not checked: no held-out row measures the orientation (the wanted poses)."
                } @else {
                    "Compensated at " (t.held_out.poses.len()) " held-out orientations: RMS orientation error "
                    (format!("{:.3e}", t.held_out.rms_orientation_before)) " rad with the nominal commands, "
                    (format!("{:.3e}", t.held_out.rms_orientation_after)) " rad with the compensated ones; O moved "
                    (format!("{:.3e}", t.held_out.max_center_true)) " at most, predicted to "
                    (format!("{:.3e}", t.held_out.max_center_miss)) " up to a constant offset no instrument sees."
                }
            }
            "\n"
        }
    };
    Ok(report_page(
        "uru3 calibration report",
        "3-URU pure rotational parallel mechanism: calibration report",
        content,
        summary_json,
    ))
}

fn identified_table(run: &CalibrationRun) -> Markup {
    let c = run.calibration;
    let truth = run.verification.truth.as_ref();
    html! {
        table {
            tr {
                th { "#" } th { "combination" } th { "estimate" } th { "standard error" }
                @if truth.is_some() { th { "truth" } th { "(estimate − truth)/σ" } }
            }
            @for (k, i) in c.identified.iter().enumerate() {
                tr {
                    td { (k) } td { (i.combination.describe()) }
                    td { (format!("{:.4e}", i.estimate)) } td { (format!("{:.2e}", i.standard_error)) }
                    @if let Some(t) = truth {
                        td { (format!("{:.4e}", t.identified[k].truth)) }
                        td { (t.identified[k].z.map_or_else(|| "none".to_string(), |z| num(z, 2))) }
                    }
                }
            }
        }
    }
}
