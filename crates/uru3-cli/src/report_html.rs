//! The HTML report of `uru3 design`: one self-contained page (inline CSS and inline SVG, no
//! script, font or URL from outside) with the verdict and the paper's figures 10, 12, 13 and 14
//! redrawn for the delivered design, each error source's share, the bounds per ring, the
//! singularity walls of the requested workspace when the spec is not met, and the run summary.
//!
//! Every chart is drawn by `plotters` into a string (`SVGBackend::with_string`). Text needs no
//! font file: the crate is built without its `ttf` and `ab_glyph` features, so plotters uses its
//! built-in "naive" font, which only estimates text extents for the layout, and the SVG backend
//! writes every label as an SVG `<text>` element that the browser renders with its own fonts.
//! (`ttf` would pull in font-kit, which looks up system fonts through fontconfig and needs
//! system font files; `ab_glyph` needs a font file registered at run time. Neither is needed
//! for SVG output.)

use anyhow::Result;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::f64::consts::TAU;
use std::fmt::Write as _;
use uru3::design::bounds::ring_torus;
use uru3::design::flow::{DesignOutcome, Designed, PAPER_MAX_ERROR_INDEX};
use uru3::design::optimisation::Spec;
use uru3::design::torus::min_level_with_cycle;
use uru3::design::verdict::{verdict, AlternativeStatus, Finding, FreeZeta, Verdict, ZetaRequest};
use uru3::eval::workspace::{PointData, PointValue};
use uru3::kinematics::ik::{inverse_kinematics_at, Configuration};
use uru3::model::mechanism::Elbow;

/// Grid of the singularity-wall map (figure 8 of the page): rings × directions × torsions.
const WALL_RINGS: usize = 14;
const WALL_DIRECTIONS: usize = 48;
const WALL_TORSIONS: usize = 96;

/// Colour of samples that are not regular (out of reach or singular).
const NEUTRAL: RGBColor = RGBColor(150, 150, 150);
const FONT: &str = "sans-serif";
const LIMB_COLOURS: [RGBColor; 3] = [
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(31, 119, 180),
];
const SOURCE_COLOURS: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
];

/// Render the complete report page of `uru3 design`.
///
/// `seconds` is the run time, `summary_json` the run's JSON summary (shown verbatim, escaped).
pub fn render_report(
    outcome: &DesignOutcome,
    spec: &Spec,
    seconds: f64,
    summary_json: &str,
) -> Result<String> {
    let mut page = String::with_capacity(1 << 20);
    page.push_str(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>uru3 design report</title>\n<style>\n",
    );
    page.push_str(STYLE);
    page.push_str("</style>\n</head>\n<body>\n<h1>3-URU pure rotational parallel mechanism: design report</h1>\n");
    let verdict = verdict(outcome, spec);
    page.push_str(&verdict_paragraph(&verdict, outcome, spec, seconds));
    match &outcome.design {
        None => page.push_str(
            "<p class=\"note\">No design was delivered, so the design figures (mechanism, \
             singularity measures, redundant angle, error index, bounds) are not drawn.</p>\n",
        ),
        Some(d) => {
            page.push_str(&figure_mechanism(d)?);
            page.push_str(&figure_singularity(d, spec)?);
            page.push_str(&figure_redundant_angle(d)?);
            page.push_str(&figure_error_index(d)?);
            page.push_str(&figure_sources(d)?);
            page.push_str(&figure_bounds(d)?);
            page.push_str(&figure_rate(d, spec)?);
            if !verdict.is_met() {
                page.push_str(&figure_walls(outcome, d, spec)?);
            }
        }
    }
    page.push_str("<section>\n<h2>Run summary (JSON)</h2>\n<pre class=\"json\">");
    page.push_str(&escape(summary_json));
    page.push_str("</pre>\n</section>\n</body>\n</html>\n");
    Ok(page)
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

/// HTML-escape text for element content and attribute values.
fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + s.len() / 16);
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

/// A number with `digits` decimals, or an em dash if it is not finite (never "NaN").
fn num(v: f64, digits: usize) -> String {
    if v.is_finite() {
        format!("{v:.digits$}")
    } else if v == f64::INFINITY {
        "∞".into()
    } else {
        "—".into()
    }
}

/// An angle in radians with its value in degrees.
fn angle(v: f64) -> String {
    format!("{} rad ({}°)", num(v, 3), num(v.to_degrees(), 1))
}

fn opt_num(v: Option<f64>, digits: usize, none: &str) -> String {
    v.map_or_else(|| none.to_string(), |v| num(v, digits))
}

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

fn sign_text(s: i8) -> &'static str {
    if s > 0 {
        "&gt; 0"
    } else {
        "&lt; 0"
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
fn verdict_paragraph(v: &Verdict, outcome: &DesignOutcome, spec: &Spec, seconds: f64) -> String {
    let mut p = String::new();
    let class = if v.is_met() { "met" } else { "unmet" };
    let _ = write!(p, "<p class=\"verdict {class}\">");
    let req = &v.request;
    let at_zeta = match req.zeta {
        ZetaRequest::Fixed(z) => format!("ζ = {}", angle(z)),
        ZetaRequest::Free { min, max } => format!("ζ ∈ [{}, {}]", angle(min), angle(max)),
    };
    match &v.finding {
        Finding::Met(m) => {
            let _ = write!(
                p,
                "<b>Specification met.</b> A design admits a continuous, singularity-free redundant-angle \
                 field over the whole requested workspace 0 ≤ ξx ≤ {} at ζ = {}. ",
                angle(req.xi_x_max),
                angle(m.zeta)
            );
        }
        Finding::MarginMissed(m) => {
            let _ = write!(
                p,
                "<b>Specification not met.</b> At ζ = {} the surface bound finds a continuous, \
                 singularity-free field on its grid up to the requested ξx_max = {} (surface bound {}), \
                 but the delivered field misses a margin (min |det Q| = {}, min |det M| = {}); it is \
                 delivered as it is, and no field is claimed. ",
                angle(m.zeta),
                angle(req.xi_x_max),
                opt_num(m.surface_bound, 2, "not computed"),
                opt_num(m.min_abs_det_q, 4, "—"),
                opt_num(m.min_abs_det_m, 4, "—")
            );
        }
        Finding::NotReached(n) => {
            let _ = write!(
                p,
                "<b>Specification not met.</b> No design of the search box admits a continuous, \
                 singularity-free field up to the requested ξx_max = {} at {at_zeta}; the largest feasible \
                 ξx_max there is <b>{}</b>. ",
                angle(req.xi_x_max),
                angle(n.largest_feasible_xi_x_max)
            );
            match &n.free_zeta {
                FreeZeta::Reaches {
                    zeta,
                    surface_bound,
                } => {
                    let _ = write!(
                        p,
                        "Freeing ζ, the requested inclination becomes feasible at ζ = {} on the search grid (surface bound {}). ",
                        angle(*zeta),
                        opt_num(*surface_bound, 2, "not computed")
                    );
                }
                FreeZeta::FallsShort { zeta, reach } => {
                    let _ = write!(
                        p,
                        "Freeing ζ does not make it feasible either: the best ζ found, {}, reaches ξx = {}. ",
                        angle(*zeta),
                        angle(*reach)
                    );
                }
                FreeZeta::NotSearched => p.push_str("No search over ζ was made. "),
            }
            if let Some(a) = &n.alternative {
                let _ = write!(
                    p,
                    "The free-ζ design (ζ = {}, ξx_max = {}) is delivered in <code>alternative/</code> with                  its own report; it {} the requested inclination with a field that keeps every margin. ",
                    angle(a.zeta),
                    angle(a.xi_x_max),
                    if matches!(a.status, AlternativeStatus::Met { .. }) {
                        "meets"
                    } else {
                        "does not meet"
                    }
                );
            }
        }
    }
    match &outcome.design {
        None => p.push_str("<b>No design was delivered.</b> "),
        Some(d) => {
            let m = &d.mechanism;
            let rp = m.rp();
            let ev = &d.evaluation;
            let _ = write!(
                p,
                "The delivered design, for ξx_max = {}: r<sub>b</sub>/r<sub>p</sub> = {}, ψ = {}, ζ = {}, \
                 l<sub>2</sub>/r<sub>p</sub> = {}, l<sub>3</sub>/r<sub>p</sub> = {}, elbows {} \
                 (class {}), working mode det Q {} and det M {}; {} field. ",
                angle(d.xi_x_max),
                num(m.rb() / rp, 4),
                angle(m.psi()),
                angle(m.zeta()),
                num(m.l2() / rp, 4),
                num(m.l3() / rp, 4),
                elbow_text(m.elbows()),
                d.mode.elbow_class,
                sign_text(d.mode.signs.det_q),
                sign_text(d.mode.signs.det_m),
                d.field.kind().as_str()
            );
            match ev.max_error_index {
                Some(e) => {
                    let _ = write!(
                        p,
                        "Its Max(ΔE<sub>max</sub>)/(r<sub>p</sub>·Δθ̄) = <b>{}</b> (at ξx = {}, ξz = {}), \
                         beside the paper's {PAPER_MAX_ERROR_INDEX} (its optimum for ξx_max = 1.3 rad, ζ = 0). ",
                        num(e.value, 2),
                        num(e.xi_x, 3),
                        num(e.xi_z, 3)
                    );
                }
                None => {
                    let _ = write!(
                        p,
                        "Its Max(ΔE<sub>max</sub>)/(r<sub>p</sub>·Δθ̄) is <b>undefined</b>: some workspace \
                         samples are out of reach or singular (largest value on the regular samples: {}; \
                         the paper's optimum is {PAPER_MAX_ERROR_INDEX} for ξx_max = 1.3 rad, ζ = 0). ",
                        opt_num(ev.grid_max_error_index, 2, "none")
                    );
                }
            }
            let _ = write!(
                p,
                "Lower bounds for any field: pointwise {}, ring-wise continuity {}, surface {} (fields whose torsion rate stays ≤ {} rad/rad); the delivered field's largest torsion rate is {} rad/rad{}. ",
                opt_num(d.bounds.pointwise, 2, "∞"),
                opt_num(
                    d.bounds.continuity,
                    2,
                    "∞ (no continuous singularity-free field)"
                ),
                opt_num(
                    d.bounds.surface,
                    2,
                    "∞ (no continuous singularity-free field with that rate)"
                ),
                num(d.surface_rate, 2),
                num(d.field_rate, 2),
                if d.bounds.stopped_early {
                    " (ring evaluation stopped early)"
                } else {
                    ""
                }
            );
            let _ =
                write!(
                p,
                "Margins reached: min |det Q| = {} (required {}), min |det M| = {} (required {}), \
                 min limb measure |w1 × w5| = {} (required {}); margins {}. ",
                opt_num(ev.min_abs_det_q.map(|e| e.value), 4, "—"),
                num(spec.margins.det_q, 3),
                opt_num(ev.min_abs_det_m.map(|e| e.value), 4, "—"),
                num(spec.margins.det_m, 3),
                opt_num(ev.min_limb_measure, 4, "—"),
                num(spec.margins.limb, 3),
                if ev.margins_met { "held everywhere" } else { "<b>not held everywhere</b>" }
            );
            let (u, s) = irregular_counts(d);
            if u + s > 0 {
                let _ = write!(p, "{u} samples are out of reach and {s} singular. ");
            }
        }
    }
    let _ = write!(p, "Run time {} s", num(seconds, 1));
    if !outcome.stages.is_empty() {
        let parts: Vec<String> = outcome
            .stages
            .iter()
            .map(|(name, t)| format!("{} {} s", escape(name), num(*t, 1)))
            .collect();
        let _ = write!(p, " ({})", parts.join(", "));
    }
    let _ = writeln!(p, ".</p>");
    p
}

// ---------------------------------------------------------------------------------------------
// Colour scales

#[derive(Debug, Clone, Copy)]
enum Scale {
    /// Blue–white–red around 0, from −limit to +limit.
    Diverging(f64),
    /// Viridis from lo to hi.
    Sequential(f64, f64),
}

const VIRIDIS: [(u8, u8, u8); 9] = [
    (68, 1, 84),
    (71, 44, 122),
    (59, 81, 139),
    (44, 113, 142),
    (33, 144, 141),
    (39, 173, 129),
    (92, 200, 99),
    (170, 220, 50),
    (253, 231, 37),
];
const DIVERGING: [(u8, u8, u8); 5] = [
    (33, 102, 172),
    (103, 169, 207),
    (247, 247, 247),
    (239, 138, 98),
    (178, 24, 43),
];

fn interpolate(stops: &[(u8, u8, u8)], t: f64) -> RGBColor {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (stops.len() - 1) as f64;
    let i = (x.floor() as usize).min(stops.len() - 2);
    let f = x - i as f64;
    let lerp = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * f).round() as u8;
    let (a, b) = (stops[i], stops[i + 1]);
    RGBColor(lerp(a.0, b.0), lerp(a.1, b.1), lerp(a.2, b.2))
}

impl Scale {
    fn range(&self) -> (f64, f64) {
        match *self {
            Scale::Diverging(l) => (-l, l),
            Scale::Sequential(lo, hi) => (lo, hi),
        }
    }

    fn colour(&self, v: f64) -> RGBColor {
        let (lo, hi) = self.range();
        let t = (v - lo) / (hi - lo);
        match self {
            Scale::Diverging(_) => interpolate(&DIVERGING, t),
            Scale::Sequential(..) => interpolate(&VIRIDIS, t),
        }
    }

    /// A sequential scale over the finite values (a unit range if there are none).
    fn sequential(values: impl Iterator<Item = f64>) -> Scale {
        let (lo, hi) = values
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        if !lo.is_finite() {
            return Scale::Sequential(0.0, 1.0);
        }
        let pad = if hi - lo < 1e-9 {
            0.5 * lo.abs().max(1e-3)
        } else {
            0.0
        };
        Scale::Sequential(lo - pad, hi + pad)
    }

    /// A diverging scale symmetric about 0 over the finite values.
    fn diverging(values: impl Iterator<Item = f64>) -> Scale {
        let l = values
            .filter(|v| v.is_finite())
            .fold(0.0_f64, |a, v| a.max(v.abs()));
        Scale::Diverging(if l > 1e-12 { l } else { 1.0 })
    }
}

// ---------------------------------------------------------------------------------------------
// Heat maps

/// Values on a workspace-like grid: rows `xi_x = x_max·i/(n_x − 1)`, columns `xi_z = 2πj/n_z`,
/// row-major; `None` where the sample is not regular.
struct Grid {
    n_x: usize,
    n_z: usize,
    x_max: f64,
    values: Vec<Option<f64>>,
}

impl Grid {
    fn from_design(d: &Designed, f: impl Fn(f64, f64, f64, &PointData) -> f64) -> Grid {
        let res = d.evaluation.resolution;
        let values = (0..res.n_x * res.n_z)
            .map(|k| {
                d.evaluation.samples.get(k).and_then(|s| match s.value {
                    PointValue::Ok(p) => {
                        Some(f(s.xi_x, s.xi_z, s.phi, &p)).filter(|v| v.is_finite())
                    }
                    _ => None,
                })
            })
            .collect();
        Grid {
            n_x: res.n_x,
            n_z: res.n_z,
            x_max: d.evaluation.xi_x_max,
            values,
        }
    }

    fn finite(&self) -> impl Iterator<Item = f64> + '_ {
        self.values.iter().flatten().copied()
    }

    fn missing(&self) -> usize {
        self.values.iter().filter(|v| v.is_none()).count()
    }

    fn xi_x(&self, i: usize) -> f64 {
        self.x_max * i as f64 / (self.n_x - 1).max(1) as f64
    }

    /// Largest value of each row (`None` if the row has no value).
    fn row_max(&self) -> Vec<(f64, Option<f64>)> {
        (0..self.n_x)
            .map(|i| {
                let row = &self.values[i * self.n_z..(i + 1) * self.n_z];
                let m = row
                    .iter()
                    .flatten()
                    .copied()
                    .fold(None, |a: Option<f64>, v| Some(a.map_or(v, |a| a.max(v))));
                (self.xi_x(i), m)
            })
            .collect()
    }

    /// Largest value and its `(xi_x, xi_z)`.
    fn argmax(&self) -> Option<(f64, f64, f64)> {
        let mut best: Option<(f64, f64, f64)> = None;
        for i in 0..self.n_x {
            for j in 0..self.n_z {
                if let Some(v) = self.values[i * self.n_z + j] {
                    if !matches!(best, Some(b) if b.0 >= v) {
                        best = Some((v, self.xi_x(i), TAU * j as f64 / self.n_z as f64));
                    }
                }
            }
        }
        best
    }
}

/// A point marked on a heat map.
struct Mark {
    xi_z: f64,
    xi_x: f64,
    label: String,
}

/// A horizontal line across a heat map at `xi_x`.
struct HLine {
    xi_x: f64,
    label: String,
}

struct HeatMap<'a> {
    title: &'a str,
    grid: &'a Grid,
    scale: Scale,
    scale_label: &'a str,
    marks: Vec<Mark>,
    lines: Vec<HLine>,
    /// Colour of cells whose value is exactly 0, if special.
    zero: Option<RGBColor>,
    /// Rows (`xi_x`) flagged by a red dot at the right edge.
    flags: Vec<f64>,
    size: (u32, u32),
}

/// Remove the SVG namespace attribute: inline SVG in HTML needs none, and the page then holds no
/// URL at all.
fn finish_svg(svg: String) -> String {
    svg.replacen(" xmlns=\"http://www.w3.org/2000/svg\"", "", 1)
}

fn heat_map(h: &HeatMap) -> Result<String> {
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, h.size).into_drawing_area();
        root.fill(&WHITE)?;
        let (main, legend) = root.split_horizontally(h.size.0.saturating_sub(100));
        draw_heat(&main, h)?;
        draw_colour_bar(&legend, h.scale, h.scale_label, h.grid.missing() > 0)?;
        root.present()?;
    }
    Ok(finish_svg(buf))
}

fn draw_heat(area: &DrawingArea<SVGBackend, Shift>, h: &HeatMap) -> Result<()> {
    let g = h.grid;
    let x_max = if g.x_max > 0.0 { g.x_max } else { 1e-6 };
    let mut chart = ChartBuilder::on(area)
        .caption(h.title, (FONT, 18))
        .margin(6)
        .margin_right(10)
        .x_label_area_size(42)
        .y_label_area_size(56)
        .build_cartesian_2d(0.0..TAU, 0.0..x_max)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("ξz (rad)")
        .y_desc("ξx (rad)")
        .x_labels(8)
        .y_labels(6)
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 14))
        .draw()?;
    let dz = TAU / g.n_z as f64;
    let dx = x_max / (g.n_x - 1).max(1) as f64;
    let mut cells = Vec::with_capacity(g.values.len() + g.n_x);
    for i in 0..g.n_x {
        let x = g.xi_x(i);
        let (x0, x1) = ((x - 0.5 * dx).max(0.0), (x + 0.5 * dx).min(x_max));
        for j in 0..g.n_z {
            let colour = match g.values[i * g.n_z + j] {
                None => NEUTRAL,
                Some(v) if v == 0.0 && h.zero.is_some() => h.zero.unwrap_or(BLACK),
                Some(v) => h.scale.colour(v),
            };
            let z = dz * j as f64;
            let (z0, z1) = ((z - 0.5 * dz).max(0.0), (z + 0.5 * dz).min(TAU));
            cells.push(Rectangle::new([(z0, x0), (z1, x1)], colour.filled()));
            if j == 0 {
                // The first column's left half wraps round to the right edge.
                cells.push(Rectangle::new(
                    [(TAU - 0.5 * dz, x0), (TAU, x1)],
                    colour.filled(),
                ));
            }
        }
    }
    chart.draw_series(cells)?;
    for l in &h.lines {
        chart.draw_series(LineSeries::new(
            [(0.0, l.xi_x), (TAU, l.xi_x)],
            WHITE.stroke_width(4),
        ))?;
        chart.draw_series(LineSeries::new(
            [(0.0, l.xi_x), (TAU, l.xi_x)],
            BLACK.stroke_width(2),
        ))?;
        let below = l.xi_x > 0.85 * x_max;
        label_box(
            &mut chart,
            (0.05, l.xi_x),
            &l.label,
            (0, if below { 5 } else { -5 }),
            Pos::new(HPos::Left, if below { VPos::Top } else { VPos::Bottom }),
        )?;
    }
    if !h.flags.is_empty() {
        chart.draw_series(h.flags.iter().map(|&x| {
            EmptyElement::at((TAU, x))
                + Circle::new((-6, 0), 5, RED.filled())
                + Circle::new((-6, 0), 5, WHITE)
        }))?;
    }
    for m in &h.marks {
        let at = (m.xi_z.rem_euclid(TAU), m.xi_x.clamp(0.0, x_max));
        let left = at.0 > 0.75 * TAU;
        let below = at.1 > 0.85 * x_max;
        let anchor = Pos::new(
            if left { HPos::Right } else { HPos::Left },
            if below { VPos::Top } else { VPos::Bottom },
        );
        let offset = (if left { -9 } else { 9 }, if below { 6 } else { -6 });
        chart.draw_series(std::iter::once(
            EmptyElement::at(at)
                + Cross::new((0, 0), 6, WHITE.stroke_width(4))
                + Cross::new((0, 0), 6, BLACK.stroke_width(2)),
        ))?;
        label_box(&mut chart, at, &m.label, offset, anchor)?;
    }
    Ok(())
}

type Chart2d<'a, 'b> =
    ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Draw a label on a light box, `offset` pixels from `at`, anchored at `anchor` (the box is sized
/// from an estimate of the text width, 6.5 px a character).
fn label_box(
    chart: &mut Chart2d,
    at: (f64, f64),
    text: &str,
    offset: (i32, i32),
    anchor: Pos,
) -> Result<()> {
    let w = (text.chars().count() as f64 * 6.5).ceil() as i32 + 6;
    let hgt = 16;
    let x0 = match anchor.h_pos {
        HPos::Left => offset.0 - 3,
        HPos::Center => offset.0 - w / 2,
        HPos::Right => offset.0 - w + 3,
    };
    let y0 = match anchor.v_pos {
        VPos::Top => offset.1 - 2,
        VPos::Center => offset.1 - hgt / 2,
        VPos::Bottom => offset.1 - hgt + 2,
    };
    chart.draw_series(std::iter::once(
        EmptyElement::at(at)
            + Rectangle::new([(x0, y0), (x0 + w, y0 + hgt)], WHITE.mix(0.8).filled())
            + Text::new(
                text.to_string(),
                offset,
                TextStyle::from((FONT, 14)).color(&BLACK).pos(anchor),
            ),
    ))?;
    Ok(())
}

fn draw_colour_bar(
    area: &DrawingArea<SVGBackend, Shift>,
    scale: Scale,
    label: &str,
    neutral: bool,
) -> Result<()> {
    let (lo, hi) = scale.range();
    let h = area.dim_in_pixel().1;
    let bottom = if neutral { 70 } else { 44 };
    let mut chart = ChartBuilder::on(area)
        .margin_top(30)
        .margin_bottom(bottom)
        .margin_left(8)
        .margin_right(6)
        .y_label_area_size(0)
        .right_y_label_area_size(50)
        .build_cartesian_2d(0.0..1.0, lo..hi)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(6)
        .label_style((FONT, 12))
        .draw()?;
    let steps = 64;
    chart.draw_series((0..steps).map(|k| {
        let a = lo + (hi - lo) * k as f64 / steps as f64;
        let b = lo + (hi - lo) * (k + 1) as f64 / steps as f64;
        Rectangle::new([(0.0, a), (1.0, b)], scale.colour(0.5 * (a + b)).filled())
    }))?;
    chart.draw_series(std::iter::once(Rectangle::new(
        [(0.0, lo), (1.0, hi)],
        BLACK.stroke_width(1),
    )))?;
    area.draw(&Text::new(
        label.to_string(),
        (4, 12),
        TextStyle::from((FONT, 13)).color(&BLACK),
    ))?;
    if neutral {
        let y = h as i32 - 56;
        area.draw(&Rectangle::new([(4, y), (18, y + 14)], NEUTRAL.filled()))?;
        area.draw(&Text::new(
            "not regular",
            (22, y + 2),
            TextStyle::from((FONT, 12)).color(&BLACK),
        ))?;
    }
    Ok(())
}

fn figure(id: &str, title: &str, body: &str, caption: &str) -> String {
    format!(
        "<section id=\"{id}\">\n<h2>{title}</h2>\n<figure>\n<div class=\"row\">{body}</div>\n\
         <figcaption>{caption}</figcaption>\n</figure>\n</section>\n"
    )
}

// ---------------------------------------------------------------------------------------------
// Fig. 10: the mechanism in 3-D

/// Points of one configuration in the base frame.
struct Drawn {
    u1: [(f64, f64, f64); 3],
    j3: [(f64, f64, f64); 3],
    u2: [(f64, f64, f64); 3],
    w2: [(f64, f64, f64); 3],
    o: (f64, f64, f64),
}

/// Base-frame `(X, Y, Z)` to plotters' 3-D axes, whose second axis is the vertical one:
/// `(X, Z, −Y)` keeps the drawing right-handed.
fn to_plot(p: (f64, f64, f64)) -> (f64, f64, f64) {
    (p.0, p.2, -p.1)
}

fn drawn(cfg: &Configuration, o: nalgebra::Vector3<f64>) -> Drawn {
    let b = |v: nalgebra::Vector3<f64>| {
        let p = v + o;
        (p.x, p.y, p.z)
    };
    let l = &cfg.limbs;
    Drawn {
        u1: [b(l[0].u1), b(l[1].u1), b(l[2].u1)],
        j3: [b(l[0].j3), b(l[1].j3), b(l[2].j3)],
        u2: [b(l[0].u2), b(l[1].u2), b(l[2].u2)],
        w2: [0, 1, 2].map(|i| (l[i].w2.x, l[i].w2.y, l[i].w2.z)),
        o: (o.x, o.y, o.z),
    }
}

fn figure_mechanism(d: &Designed) -> Result<String> {
    let m = &d.mechanism;
    let o = m.center_in_base();
    let worst_z = d.evaluation.max_error_index.map_or(0.0, |e| e.xi_z);
    let poses = [
        (d.field.pose(0.0, 0.0), "home pose ξx = 0".to_string()),
        (
            d.field.pose(d.xi_x_max, worst_z),
            format!(
                "most inclined: ξx = {}, ξz = {}",
                num(d.xi_x_max, 3),
                num(worst_z, 3)
            ),
        ),
    ];
    let configs: Vec<(Option<Drawn>, String, String)> = poses
        .iter()
        .map(|(p, t)| match inverse_kinematics_at(m, p) {
            Ok(c) => (Some(drawn(&c, o)), t.clone(), String::new()),
            Err(e) => (None, t.clone(), e.to_string()),
        })
        .collect();
    let force_len = 0.5 * m.rp();
    // Common cubic ranges so both views share one scale.
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    let mut grow = |p: (f64, f64, f64)| {
        for (k, v) in [p.0, p.1, p.2].into_iter().enumerate() {
            lo[k] = lo[k].min(v);
            hi[k] = hi[k].max(v);
        }
    };
    grow((0.0, 0.0, 0.0));
    for dr in configs.iter().filter_map(|c| c.0.as_ref()) {
        for p in dr.u1.iter().chain(&dr.j3).chain(&dr.u2) {
            grow(to_plot(*p));
        }
        for w in &dr.w2 {
            grow(to_plot((
                dr.o.0 + force_len * w.0,
                dr.o.1 + force_len * w.1,
                dr.o.2 + force_len * w.2,
            )));
            grow(to_plot((
                dr.o.0 - force_len * w.0,
                dr.o.1 - force_len * w.1,
                dr.o.2 - force_len * w.2,
            )));
        }
    }
    let half = (0..3)
        .map(|k| 0.5 * (hi[k] - lo[k]))
        .fold(0.0, f64::max)
        .max(0.1)
        * 1.05;
    let centre = [0, 1, 2].map(|k| 0.5 * (hi[k] + lo[k]));
    let range = |k: usize| (centre[k] - half)..(centre[k] + half);

    let (w, h) = (1100u32, 560u32);
    // The depth axis carries −Y: label it with Y.
    let y_label = |v: &f64| format!("{:.1}", -v + 0.0);
    let tick = |v: &f64| format!("{v:.1}");
    let grey = RGBColor(90, 90, 90);
    let orange = RGBColor(230, 140, 0);
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let (strip, charts) = root.split_vertically(30);
        // Legend strip, shared by both views.
        let mut x = 12;
        let mut item = |label: &str, colour: RGBColor, width: u32, dot: bool| -> Result<()> {
            let y = 16;
            if dot {
                strip.draw(&Circle::new((x + 9, y), 5, colour.filled()))?;
            } else {
                strip.draw(&PathElement::new(
                    [(x, y), (x + 18, y)],
                    colour.stroke_width(width),
                ))?;
            }
            strip.draw(&Text::new(
                label.to_string(),
                (x + 24, y),
                TextStyle::from((FONT, 14))
                    .color(&BLACK)
                    .pos(Pos::new(HPos::Left, VPos::Center)),
            ))?;
            x += 40 + (label.chars().count() as i32) * 7;
            Ok(())
        };
        item("base (U1 centres)", grey, 3, false)?;
        item("platform (U2 centres)", orange, 3, false)?;
        for (i, c) in LIMB_COLOURS.iter().enumerate() {
            item(&format!("limb {} U1–J3–U2", i + 1), *c, 2, false)?;
        }
        item("O", BLACK, 0, true)?;
        item(
            "constraint forces along w2",
            RGBColor(120, 120, 120),
            1,
            false,
        )?;
        let areas = charts.split_evenly((1, 2));
        for (area, (dr, title, err)) in areas.iter().zip(&configs) {
            let mut chart = ChartBuilder::on(area)
                .caption(title, (FONT, 18))
                .margin(8)
                .margin_left(24)
                .build_cartesian_3d(range(0), range(1), range(2))?;
            chart.with_projection(|mut pb| {
                pb.yaw = 0.55;
                pb.pitch = 0.3;
                pb.scale = 0.85;
                pb.into_matrix()
            });
            chart
                .configure_axes()
                .light_grid_style(BLACK.mix(0.08))
                .max_light_lines(4)
                .label_style((FONT, 12))
                .x_formatter(&tick)
                .y_formatter(&tick)
                .z_formatter(&y_label)
                .draw()?;
            let Some(dr) = dr else {
                area.draw(&Text::new(
                    format!("inverse kinematics failed: {err}"),
                    (20, 60),
                    TextStyle::from((FONT, 15)).color(&RED),
                ))?;
                continue;
            };
            let p = |v: (f64, f64, f64)| to_plot(v);
            // Base and platform triangles.
            let base: Vec<_> = [0, 1, 2, 0].iter().map(|&i| p(dr.u1[i])).collect();
            let plat: Vec<_> = [0, 1, 2, 0].iter().map(|&i| p(dr.u2[i])).collect();
            chart.draw_series(LineSeries::new(base, grey.stroke_width(3)))?;
            chart.draw_series(LineSeries::new(plat, orange.stroke_width(3)))?;
            for (i, c) in LIMB_COLOURS.iter().enumerate() {
                let limb = [p(dr.u1[i]), p(dr.j3[i]), p(dr.u2[i])];
                chart.draw_series(LineSeries::new(limb, c.stroke_width(2)))?;
                chart.draw_series(
                    limb.iter()
                        .map(|&q| EmptyElement::at(q) + Circle::new((0, 0), 4, c.filled())),
                )?;
                // Constraint force through O along w2.
                let wv = dr.w2[i];
                let a = (
                    dr.o.0 - force_len * wv.0,
                    dr.o.1 - force_len * wv.1,
                    dr.o.2 - force_len * wv.2,
                );
                let b = (
                    dr.o.0 + force_len * wv.0,
                    dr.o.1 + force_len * wv.1,
                    dr.o.2 + force_len * wv.2,
                );
                chart.draw_series(LineSeries::new([p(a), p(b)], c.mix(0.7).stroke_width(1)))?;
            }
            // The base frame's axes at the base centre.
            let len = 0.35 * m.rp();
            for (name, tip) in [
                ("X", (len, 0.0, 0.0)),
                ("Y", (0.0, len, 0.0)),
                ("Z", (0.0, 0.0, len)),
            ] {
                chart.draw_series(LineSeries::new(
                    [p((0.0, 0.0, 0.0)), p(tip)],
                    BLACK.stroke_width(1),
                ))?;
                chart.draw_series(std::iter::once(
                    EmptyElement::at(p(tip)) + Text::new(name, (3, -14), (FONT, 13)),
                ))?;
            }
            chart.draw_series(std::iter::once(
                EmptyElement::at(p(dr.o))
                    + Circle::new((0, 0), 5, BLACK.filled())
                    + Text::new("O", (7, -14), (FONT, 15)),
            ))?;
        }
        root.present()?;
    }
    let caption = format!(
        "The delivered design (r<sub>p</sub> = {}) in the base frame B, at the field's home pose and at its most \
         inclined pose (ξx = ξx_max, in the direction ξz of the largest error index), both on one scale. \
         Axes: X and Y of B horizontal, Z vertical (the short triad at the base centre); base triangle through the U1 centres, platform triangle through the U2 centres, \
         each limb drawn U1–J3–U2 with its joint centres, and the three constraint forces through O along w2 \
         (thin lines, length ±{} r<sub>p</sub>). Cf. the paper's Fig. 10.",
        num(m.rp(), 3),
        num(force_len / m.rp(), 2)
    );
    Ok(figure(
        "fig10",
        "Fig. 10 — the mechanism",
        &finish_svg(buf),
        &caption,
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

fn figure_singularity(d: &Designed, spec: &Spec) -> Result<String> {
    let q = Grid::from_design(d, |_, _, _, p| p.det_q);
    let m = Grid::from_design(d, |_, _, _, p| p.det_m);
    let ev = &d.evaluation;
    let size = (550, 380);
    let svg_q = heat_map(&HeatMap {
        title: "det Q (constraint)",
        grid: &q,
        scale: Scale::diverging(q.finite()),
        scale_label: "det Q",
        marks: extremum_mark(ev.min_abs_det_q, "min |det Q| ", 3),
        lines: vec![],
        zero: None,
        flags: vec![],
        size,
    })?;
    let svg_m = heat_map(&HeatMap {
        title: "det M (actuation)",
        grid: &m,
        scale: Scale::diverging(m.finite()),
        scale_label: "det M",
        marks: extremum_mark(ev.min_abs_det_m, "min |det M| ", 3),
        lines: vec![],
        zero: None,
        flags: vec![],
        size,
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
    let caption = format!(
        "Distances to the constraint singularity (det Q) and the actuation singularity (det M) over the \
         workspace, on a diverging scale around 0 (blue negative, red positive). Working mode: det Q {}, \
         det M {}. Margin |det Q| ≥ <b>{}</b>: reached min |det Q| = {}{}; margin |det M| ≥ <b>{}</b>: reached \
         min |det M| = {}{} (crosses). {} Cf. the paper's Fig. 12.",
        sign_text(d.mode.signs.det_q),
        sign_text(d.mode.signs.det_m),
        num(spec.margins.det_q, 3),
        place(ev.min_abs_det_q),
        if ev.det_q_changes_sign { " — <b>det Q changes sign</b>" } else { "" },
        num(spec.margins.det_m, 3),
        place(ev.min_abs_det_m),
        if ev.det_m_changes_sign { " — <b>det M changes sign</b>" } else { "" },
        irregular_caption(d)
    );
    Ok(figure(
        "fig12",
        "Fig. 12 — singularity measures det Q and det M",
        &(svg_q + &svg_m),
        &caption,
    ))
}

// ---------------------------------------------------------------------------------------------
// Fig. 13: the redundant angle and the torsion

fn figure_redundant_angle(d: &Designed) -> Result<String> {
    // The field's own values on the regular samples (it is defined everywhere, but irregular
    // samples are shown as such on every map).
    let phi = Grid::from_design(d, |_, _, phi, _| phi);
    let sigma = Grid::from_design(d, |_, z, phi, _| z + phi);
    let size = (550, 380);
    let svg_phi = heat_map(&HeatMap {
        title: "redundant angle φ (rad)",
        grid: &phi,
        scale: Scale::sequential(phi.finite()),
        scale_label: "φ (rad)",
        marks: vec![],
        lines: vec![],
        zero: None,
        flags: vec![],
        size,
    })?;
    let svg_sigma = heat_map(&HeatMap {
        title: "torsion σ = ξz + φ (rad)",
        grid: &sigma,
        scale: Scale::sequential(sigma.finite()),
        scale_label: "σ (rad)",
        marks: vec![],
        lines: vec![],
        zero: None,
        flags: vec![],
        size,
    })?;
    let at0 = d.field.torsion(0.0, 0.0);
    let caption = format!(
        "The fitted {} field: the redundant angle φ(ξx, ξz) and the torsion σ = ξz + φ over the workspace \
         (values not wrapped). Torsion at the vertical: σ(0, 0) = {}. {} Cf. the paper's Fig. 13.",
        d.field.kind().as_str(),
        angle(at0),
        irregular_caption(d)
    );
    Ok(figure(
        "fig13",
        "Fig. 13 — redundant angle φ and torsion σ",
        &(svg_phi + &svg_sigma),
        &caption,
    ))
}

// ---------------------------------------------------------------------------------------------
// Fig. 14: the error index

fn figure_error_index(d: &Designed) -> Result<String> {
    let g = Grid::from_design(d, |_, _, _, p| p.index);
    let ev = &d.evaluation;
    let marks = extremum_mark(ev.max_error_index, "max ", 2);
    let svg = heat_map(&HeatMap {
        title: "ΔEmax / (rp·Δθ̄)",
        grid: &g,
        scale: Scale::sequential(g.finite()),
        scale_label: "index",
        marks,
        lines: vec![],
        zero: None,
        flags: vec![],
        size: (900, 420),
    })?;
    let max_text = match ev.max_error_index {
        Some(e) => format!(
            "Refined maximum <b>{}</b> at ξx = {}, ξz = {} (cross; {} refinement level(s), last relative change {})",
            num(e.value, 3),
            num(e.xi_x, 4),
            num(e.xi_z, 4),
            ev.refinement_levels,
            opt_num(ev.refinement_change, 5, "—")
        ),
        None => "No refined maximum: some samples are not regular".to_string(),
    };
    let caption = format!(
        "The normalised uncompensatable error index ΔE<sub>max</sub>/(r<sub>p</sub>·Δθ̄) over the workspace. \
         {max_text}; largest grid value {}. The paper's optimum for ξx_max = 1.3 rad, ζ = 0 is {PAPER_MAX_ERROR_INDEX}. \
         {} Cf. the paper's Fig. 14.",
        opt_num(ev.grid_max_error_index, 3, "—"),
        irregular_caption(d)
    );
    Ok(figure(
        "fig14",
        "Fig. 14 — error index over the workspace",
        &svg,
        &caption,
    ))
}

// ---------------------------------------------------------------------------------------------
// Error sources

const SOURCE_NAMES: [&str; 4] = [
    "1: U1 right angle (joints 1–2)",
    "2: twist joints 2–3",
    "3: twist joints 3–4",
    "4: U2 right angle (joints 4–5)",
];

fn figure_sources(d: &Designed) -> Result<String> {
    let total = Grid::from_design(d, |_, _, _, p| p.index);
    let grids: Vec<Grid> = (0..4)
        .map(|k| Grid::from_design(d, move |_, _, _, p| p.per_source[k]))
        .collect();
    // Maxima over xi_z per ring, as lines.
    let rows_total = total.row_max();
    let rows: Vec<Vec<(f64, Option<f64>)>> = grids.iter().map(Grid::row_max).collect();
    let y_max = rows_total
        .iter()
        .chain(rows.iter().flatten())
        .filter_map(|r| r.1)
        .fold(0.0, f64::max);
    let y_max = if y_max > 0.0 { y_max * 1.08 } else { 1.0 };
    let x_max = if total.x_max > 0.0 { total.x_max } else { 1e-6 };
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (640, 400)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption("largest index over ξz, per ring", (FONT, 18))
            .margin(10)
            .x_label_area_size(44)
            .y_label_area_size(62)
            .build_cartesian_2d(0.0..x_max, 0.0..y_max)?;
        chart
            .configure_mesh()
            .light_line_style(BLACK.mix(0.06))
            .x_desc("ξx (rad)")
            .y_desc("normalised index")
            .label_style((FONT, 13))
            .draw()?;
        let mut series: Vec<(String, RGBColor, u32, &Rows)> =
            vec![("all sources".to_string(), BLACK, 3, &rows_total)];
        for (k, r) in rows.iter().enumerate() {
            series.push((
                format!("source {}", SOURCE_NAMES[k]),
                SOURCE_COLOURS[k],
                2,
                r,
            ));
        }
        for (name, colour, width, r) in series {
            for seg in segments(r) {
                chart.draw_series(LineSeries::new(seg, colour.stroke_width(width)))?;
            }
            chart
                .draw_series(
                    r.iter()
                        .filter_map(|&(x, v)| v.map(|v| Circle::new((x, v), 3, colour.filled()))),
                )?
                .label(name)
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 16, y)], colour.stroke_width(width))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .label_font((FONT, 13))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .draw()?;
        root.present()?;
    }
    let lines_svg = finish_svg(buf);
    // Four small maps on one common scale, so the shares compare.
    let scale = Scale::sequential(grids.iter().flat_map(|g| g.finite()));
    let mut maps = String::new();
    for (k, g) in grids.iter().enumerate() {
        let title = format!("source {}", SOURCE_NAMES[k]);
        maps.push_str(&heat_map(&HeatMap {
            title: &title,
            grid: g,
            scale,
            scale_label: "index",
            marks: vec![],
            lines: vec![],
            zero: None,
            flags: vec![],
            size: (550, 300),
        })?);
    }
    // Table of maxima.
    let total_max = total.argmax().map(|t| t.0);
    let mut table = String::from(
        "<table><tr><th>error source</th><th>max over workspace</th><th>at ξx</th><th>at ξz</th>\
         <th>ratio to Max(ΔEmax)</th></tr>\n",
    );
    for (k, g) in grids.iter().enumerate() {
        match g.argmax() {
            Some((v, x, z)) => {
                let ratio = total_max.filter(|t| *t > 0.0).map(|t| v / t);
                let _ = writeln!(
                    table,
                    "<tr><th>{}</th><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                    SOURCE_NAMES[k],
                    num(v, 3),
                    num(x, 3),
                    num(z, 3),
                    opt_num(ratio, 3, "—")
                );
            }
            None => {
                let _ = writeln!(
                    table,
                    "<tr><th>{}</th><td>—</td><td>—</td><td>—</td><td>—</td></tr>",
                    SOURCE_NAMES[k]
                );
            }
        }
    }
    let _ = writeln!(
        table,
        "<tr><th>all sources together</th><td>{}</td><td>{}</td><td>{}</td><td>1</td></tr></table>",
        opt_num(total_max, 3, "—"),
        opt_num(total.argmax().map(|t| t.1), 3, "—"),
        opt_num(total.argmax().map(|t| t.2), 3, "—")
    );
    let caption = format!(
        "Each error source alone (only its three virtual-joint errors, one per limb, each |Δθ| ≤ Δθ̄, the \
         other sources absent): its normalised worst-case error of O. Left: the largest value over ξz on every ring; right: the four \
         sources on one common scale. Maxima over the grid in the table (the sources' worst cases do not add: \
         the combined index is the worst case of their sum). {}",
        irregular_caption(d)
    );
    let body = format!("{lines_svg}{maps}");
    let mut s = figure("sources", "Each error source's share", &body, &caption);
    // Put the table inside the section, after the figure.
    let end = s.rfind("</section>").unwrap_or(s.len());
    s.insert_str(end, &table);
    Ok(s)
}

/// Points `(xi_x, value)` of a line, `None` where undefined.
type Rows = Vec<(f64, Option<f64>)>;

/// Contiguous runs of defined points.
fn segments(r: &[(f64, Option<f64>)]) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur = Vec::new();
    for &(x, v) in r {
        match v {
            Some(v) => cur.push((x, v)),
            None => {
                if cur.len() > 1 {
                    out.push(std::mem::take(&mut cur));
                }
                cur.clear();
            }
        }
    }
    if cur.len() > 1 {
        out.push(cur);
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Bounds per ring

fn figure_bounds(d: &Designed) -> Result<String> {
    let rings = &d.bounds.rings;
    let pointwise: Vec<(f64, Option<f64>)> = rings.iter().map(|r| (r.xi_x, r.pointwise)).collect();
    let continuity: Vec<(f64, Option<f64>)> =
        rings.iter().map(|r| (r.xi_x, r.continuity)).collect();
    let field = Grid::from_design(d, |_, _, _, p| p.index).row_max();
    let (finite_min, finite_max) = pointwise
        .iter()
        .chain(&continuity)
        .chain(&field)
        .filter_map(|r| r.1)
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, 0.0_f64), |(a, b), v| (a.min(v), b.max(v)));
    let y_top = if finite_max > 0.0 {
        finite_max * 1.15
    } else {
        1.0
    };
    // Start the axis near the smallest value when the values lie far from 0.
    let y_bottom = if finite_min.is_finite() && finite_min > 0.4 * finite_max {
        (finite_min - 0.15 * (finite_max - finite_min)).max(0.0)
    } else {
        0.0
    };
    let x_max = d
        .xi_x_max
        .max(rings.iter().map(|r| r.xi_x).fold(0.0, f64::max))
        .max(1e-6);
    let infinite: usize = rings
        .iter()
        .map(|r| r.pointwise.is_none() as usize + r.continuity.is_none() as usize)
        .sum();
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (900, 420)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption("bounds and field maximum per ring", (FONT, 18))
            .margin(10)
            .x_label_area_size(44)
            .y_label_area_size(62)
            .build_cartesian_2d(0.0..x_max, y_bottom..y_top)?;
        chart
            .configure_mesh()
            .light_line_style(BLACK.mix(0.06))
            .x_desc("ξx (rad)")
            .y_desc("normalised index")
            .label_style((FONT, 13))
            .draw()?;
        let series = [
            ("pointwise bound", RGBColor(31, 119, 180), &pointwise),
            ("continuity bound", RGBColor(214, 39, 40), &continuity),
            ("fitted field: max over ξz", BLACK, &field),
        ];
        for (name, colour, r) in series {
            for seg in segments(r) {
                chart.draw_series(LineSeries::new(seg, colour.stroke_width(2)))?;
            }
            chart
                .draw_series(
                    r.iter()
                        .filter_map(|&(x, v)| v.map(|v| Circle::new((x, v), 3, colour.filled()))),
                )?
                .label(name)
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 16, y)], colour.stroke_width(2))
                });
        }
        if infinite > 0 {
            // Infinite bounds: triangles at the top edge.
            let top = y_top * 0.985;
            let pts: Vec<(f64, f64, RGBColor)> = rings
                .iter()
                .flat_map(|r| {
                    let a = r
                        .pointwise
                        .is_none()
                        .then_some((r.xi_x, top, RGBColor(31, 119, 180)));
                    let b = r
                        .continuity
                        .is_none()
                        .then_some((r.xi_x, top, RGBColor(214, 39, 40)));
                    a.into_iter().chain(b)
                })
                .collect();
            chart
                .draw_series(
                    pts.iter()
                        .map(|&(x, y, c)| TriangleMarker::new((x, y), 6, c.filled())),
                )?
                .label("bound infinite on this ring")
                .legend(|(x, y)| TriangleMarker::new((x + 8, y), 5, BLACK.filled()));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .label_font((FONT, 13))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .draw()?;
        root.present()?;
    }
    let caption = format!(
        "Per ring ξx = const: the pointwise bound (best index over the torsion alone, worst direction), the \
         continuity bound (least level whose sublevel set holds a zero-net-turn loop) and the fitted field's \
         largest index on the workspace grid's rings. Workspace bounds: pointwise {}, continuity {}. {} ring(s) \
         evaluated{}{}.",
        opt_num(d.bounds.pointwise, 3, "∞"),
        opt_num(d.bounds.continuity, 3, "∞"),
        rings.len(),
        if d.bounds.stopped_early {
            ", the evaluation stopped early (outer rings already exceeded the cut-off)"
        } else {
            ""
        },
        if infinite > 0 {
            format!("; {infinite} infinite ring bound(s) are marked by triangles at the top edge")
        } else {
            String::new()
        }
    );
    Ok(figure(
        "bounds",
        "Bounds per ring",
        &finish_svg(buf),
        &caption,
    ))
}

// ---------------------------------------------------------------------------------------------
// The price of smoothness

fn figure_rate(d: &Designed, spec: &Spec) -> Result<String> {
    let curve = &d.rate_curve;
    let finite: Vec<f64> = curve.iter().filter_map(|r| r.1).collect();
    let (lo, hi) = finite
        .iter()
        .fold((f64::INFINITY, 0.0_f64), |(a, b), &v| (a.min(v), b.max(v)));
    let (y_bottom, y_top) = if finite.is_empty() {
        (0.0, 1.0)
    } else {
        let pad = 0.15 * (hi - lo).max(0.02 * hi).max(1e-9);
        ((lo - pad).max(0.0), hi + pad)
    };
    let x_max = curve
        .iter()
        .map(|r| r.0)
        .fold(spec.max_torsion_rate, f64::max)
        * 1.05;
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (900, 380)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption("surface bound against the torsion-rate limit", (FONT, 18))
            .margin(10)
            .x_label_area_size(44)
            .y_label_area_size(62)
            .build_cartesian_2d(0.0..x_max, y_bottom..y_top)?;
        chart
            .configure_mesh()
            .light_line_style(BLACK.mix(0.06))
            .x_desc("max torsion rate (rad of torsion per rad of tool-axis motion)")
            .y_desc("surface bound (normalised index)")
            .label_style((FONT, 13))
            .draw()?;
        let colour = RGBColor(214, 39, 40);
        for seg in segments(curve) {
            chart.draw_series(LineSeries::new(seg, colour.stroke_width(2)))?;
        }
        chart
            .draw_series(
                curve
                    .iter()
                    .filter_map(|&(x, v)| v.map(|v| Circle::new((x, v), 4, colour.filled()))),
            )?
            .label("surface bound (14 × 72 × 144 grid)")
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], colour.stroke_width(2)));
        let top = y_top * 0.985 + y_bottom * 0.015;
        chart
            .draw_series(
                curve
                    .iter()
                    .filter(|r| r.1.is_none())
                    .map(|&(x, _)| TriangleMarker::new((x, top), 6, BLACK.filled())),
            )?
            .label("no continuous field with this rate")
            .legend(|(x, y)| TriangleMarker::new((x + 8, y), 5, BLACK.filled()));
        let limit = spec.max_torsion_rate;
        chart
            .draw_series(LineSeries::new(
                [(limit, y_bottom), (limit, y_top)],
                BLACK.mix(0.5).stroke_width(1),
            ))?
            .label("the spec's limit")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], BLACK.mix(0.5)));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font((FONT, 13))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .draw()?;
        root.present()?;
    }
    let caption = format!(
        "The price of smoothness: the least Max(ΔE<sub>max</sub>)/(r<sub>p</sub>·Δθ̄) any continuous field \
         can reach when its torsion may change by at most the given rate, for the delivered design and \
         working mode (surface bound on the 14 × 72 × 144 grid, exact margins). The spec's limit is {} \
         rad/rad; the delivered field's largest rate is {} rad/rad.",
        num(spec.max_torsion_rate, 2),
        num(d.field_rate, 2)
    );
    Ok(figure(
        "rate",
        "Surface bound against the rate limit",
        &finish_svg(buf),
        &caption,
    ))
}

// ---------------------------------------------------------------------------------------------
// Singularity walls over the requested workspace

fn figure_walls(outcome: &DesignOutcome, d: &Designed, spec: &Spec) -> Result<String> {
    let x_max = spec.xi_x_max.max(1e-6);
    let mut values = Vec::with_capacity(WALL_RINGS * WALL_DIRECTIONS);
    let mut no_loop = Vec::new();
    for i in 0..WALL_RINGS {
        let xi_x = x_max * i as f64 / (WALL_RINGS - 1) as f64;
        let t = ring_torus(
            &d.mechanism,
            xi_x,
            WALL_DIRECTIONS,
            WALL_TORSIONS,
            &spec.margins,
            d.mode.signs,
        );
        for j in 0..WALL_DIRECTIONS {
            let ok = (0..WALL_TORSIONS)
                .filter(|&s| t.value(j, s).is_finite())
                .count();
            values.push(Some(ok as f64 / WALL_TORSIONS as f64));
        }
        if min_level_with_cycle(&t, (1, 0)).is_none() {
            no_loop.push(xi_x);
        }
    }
    let grid = Grid {
        n_x: WALL_RINGS,
        n_z: WALL_DIRECTIONS,
        x_max,
        values,
    };
    let walls = grid.finite().filter(|v| *v == 0.0).count();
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
        title: "admissible fraction of torsions σ",
        grid: &grid,
        scale: Scale::Sequential(0.0, grid.finite().fold(0.0, f64::max).max(1e-3)),
        scale_label: "fraction",
        marks: vec![],
        lines,
        zero: Some(BLACK),
        flags: no_loop.clone(),
        size: (900, 420),
    })?;
    let caption = format!(
        "Singularity walls of the delivered design over the <b>requested</b> workspace 0 ≤ ξx ≤ {}: at each \
         ring ξx and direction ξz, the fraction of the {WALL_TORSIONS} torsions σ at which the pose is \
         reachable and keeps the margins (|det Q| ≥ {}, |det M| ≥ {}, limb measure ≥ {}) with the working \
         mode's signs; 0 (black) is a wall that no field can cross. {walls} of {} cells are walls. \
         A continuous field also needs, on every ring, a zero-net-turn loop of admissible torsions around \
         ξz: {}. Grid: {WALL_RINGS} rings × {WALL_DIRECTIONS} directions × {WALL_TORSIONS} torsions.",
        angle(spec.xi_x_max),
        num(spec.margins.det_q, 3),
        num(spec.margins.det_m, 3),
        num(spec.margins.limb, 3),
        WALL_RINGS * WALL_DIRECTIONS,
        if no_loop.is_empty() {
            "every ring has one on this grid".to_string()
        } else {
            format!(
                "the rings marked by red dots at the right edge have none (ξx = {})",
                no_loop.iter().map(|x| num(*x, 3)).collect::<Vec<_>>().join(", ")
            )
        }
    );
    Ok(figure(
        "walls",
        "Singularity walls over the requested workspace",
        &svg,
        &caption,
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

    /// A small real design: the SPEC's reference mechanism with a constant-torsion field.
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
            stages: vec![],
        };
        let page = render_report(&outcome, &spec(1.3), 2.0, SUMMARY).unwrap();
        check_common(&page);
        assert!(page.contains("No design was delivered"));
        assert!(page.contains("surface bound 40.00"));
        assert_eq!(svg_count(&page), 0);
    }

    #[test]
    fn helpers() {
        assert_eq!(
            escape("<a href='x'>&\"</a>"),
            "&lt;a href=&#39;x&#39;&gt;&amp;&quot;&lt;/a&gt;"
        );
        assert_eq!(num(f64::NAN, 2), "—");
        assert_eq!(num(f64::INFINITY, 2), "∞");
        assert_eq!(num(1.23456, 2), "1.23");
        let s = Scale::Diverging(2.0);
        assert_eq!(s.colour(0.0), RGBColor(247, 247, 247));
        assert_eq!(s.colour(-5.0), RGBColor(33, 102, 172));
        assert_eq!(s.colour(f64::NAN), RGBColor(33, 102, 172));
        assert_eq!(
            Scale::sequential([3.0, 3.0].into_iter()).range(),
            (1.5, 4.5)
        );
        assert_eq!(
            segments(&[
                (0.0, Some(1.0)),
                (1.0, Some(2.0)),
                (2.0, None),
                (3.0, Some(1.0))
            ])
            .len(),
            1
        );
    }
}
