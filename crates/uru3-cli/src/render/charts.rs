//! The plotters figures of the pages: heat maps over the workspace with their colour bars,
//! and line charts (the report's per-ring and rate charts, and the chart pages' line charts),
//! each drawn into an SVG string that the pages insert as markup of ours.
//!
//! Text needs no font file: the crate is built without plotters' `ttf` and `ab_glyph`
//! features, so plotters uses its built-in "naive" font, which only estimates text extents for
//! the layout, and the SVG backend writes every label as an SVG `<text>` element that the
//! browser renders with its own fonts. (`ttf` would pull in font-kit, which looks up system
//! fonts through fontconfig and needs system font files; `ab_glyph` needs a font file
//! registered at run time. Neither is needed for SVG output.)

use anyhow::Result;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::f64::consts::TAU;
use uru3::design::bounds::RingBound;
use uru3::design::flow::Designed;
use uru3::eval::workspace::{PointData, PointValue};

/// Colour of samples that are not regular (out of reach or singular).
const NEUTRAL: RGBColor = RGBColor(150, 150, 150);
/// The font family of every label (the browser's sans-serif).
pub(super) const FONT: &str = "sans-serif";
const SOURCE_COLOURS: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
];

/// The paper's four error sources, as the report names them.
pub(super) const SOURCE_NAMES: [&str; 4] = [
    "1: U1 right angle (joints 1–2)",
    "2: twist joints 2–3",
    "3: twist joints 3–4",
    "4: U2 right angle (joints 4–5)",
];

// ---------------------------------------------------------------------------------------------
// Colour scales

#[derive(Debug, Clone, Copy)]
pub(super) enum Scale {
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
    pub(super) fn range(&self) -> (f64, f64) {
        match *self {
            Scale::Diverging(l) => (-l, l),
            Scale::Sequential(lo, hi) => (lo, hi),
        }
    }

    pub(super) fn colour(&self, v: f64) -> RGBColor {
        let (lo, hi) = self.range();
        let t = (v - lo) / (hi - lo);
        match self {
            Scale::Diverging(_) => interpolate(&DIVERGING, t),
            Scale::Sequential(..) => interpolate(&VIRIDIS, t),
        }
    }

    /// A sequential scale over the finite values (a unit range if there are none).
    pub(super) fn sequential(values: impl Iterator<Item = f64>) -> Scale {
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
    pub(super) fn diverging(values: impl Iterator<Item = f64>) -> Scale {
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
pub(super) struct Grid {
    pub(super) n_x: usize,
    pub(super) n_z: usize,
    pub(super) x_max: f64,
    pub(super) values: Vec<Option<f64>>,
}

impl Grid {
    pub(super) fn from_design(d: &Designed, f: impl Fn(f64, f64, f64, &PointData) -> f64) -> Grid {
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

    pub(super) fn finite(&self) -> impl Iterator<Item = f64> + '_ {
        self.values.iter().flatten().copied()
    }

    fn missing(&self) -> usize {
        self.values.iter().filter(|v| v.is_none()).count()
    }

    fn xi_x(&self, i: usize) -> f64 {
        self.x_max * i as f64 / (self.n_x - 1).max(1) as f64
    }

    /// Largest value of each row (`None` if the row has no value).
    pub(super) fn row_max(&self) -> Vec<(f64, Option<f64>)> {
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
    pub(super) fn argmax(&self) -> Option<(f64, f64, f64)> {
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
pub(super) struct Mark {
    pub(super) xi_z: f64,
    pub(super) xi_x: f64,
    pub(super) label: String,
}

/// A horizontal line across a heat map at `xi_x`.
pub(super) struct HLine {
    pub(super) xi_x: f64,
    pub(super) label: String,
}

pub(super) struct HeatMap<'a> {
    pub(super) title: &'a str,
    pub(super) grid: &'a Grid,
    pub(super) scale: Scale,
    pub(super) scale_label: &'a str,
    pub(super) marks: Vec<Mark>,
    pub(super) lines: Vec<HLine>,
    /// Colour of cells whose value is exactly 0, if special.
    pub(super) zero: Option<RGBColor>,
    /// Rows (`xi_x`) flagged by a red dot at the right edge.
    pub(super) flags: Vec<f64>,
    pub(super) size: (u32, u32),
}

impl<'a> HeatMap<'a> {
    /// A map of `grid` on `scale` (its bar labelled `scale_label`), `size` px, with no marks,
    /// lines, special zero colour or flags.
    pub(super) fn new(
        title: &'a str,
        grid: &'a Grid,
        scale: Scale,
        scale_label: &'a str,
        size: (u32, u32),
    ) -> Self {
        HeatMap {
            title,
            grid,
            scale,
            scale_label,
            marks: vec![],
            lines: vec![],
            zero: None,
            flags: vec![],
            size,
        }
    }
}

/// Remove the SVG namespace attribute: inline SVG in HTML needs none, and the page then holds no
/// URL at all.
pub(super) fn finish_svg(svg: String) -> String {
    svg.replacen(" xmlns=\"http://www.w3.org/2000/svg\"", "", 1)
}

pub(super) fn heat_map(h: &HeatMap) -> Result<String> {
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

/// Points `(xi_x, value)` of a line, `None` where undefined.
pub(super) type Rows = Vec<(f64, Option<f64>)>;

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

/// Draw one line of `rows` on `chart`: its contiguous runs as lines `width` px wide, a dot at
/// each defined point, and a legend entry `name`.
fn draw_rows(
    chart: &mut Chart2d,
    rows: &[(f64, Option<f64>)],
    name: &str,
    colour: RGBColor,
    width: u32,
) -> Result<()> {
    for seg in segments(rows) {
        chart.draw_series(LineSeries::new(seg, colour.stroke_width(width)))?;
    }
    chart
        .draw_series(
            rows.iter()
                .filter_map(|&(x, v)| v.map(|v| Circle::new((x, v), 3, colour.filled()))),
        )?
        .label(name)
        .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], colour.stroke_width(width)));
    Ok(())
}

/// A line chart of the report in an SVG string: `size` px, `caption`, axes over `range`
/// described by `desc` (x, y), the series that `draw` puts on it, and their legend at `legend`.
fn index_chart(
    size: (u32, u32),
    caption: &str,
    range: (std::ops::Range<f64>, std::ops::Range<f64>),
    desc: (&str, &str),
    legend: SeriesLabelPosition,
    draw: impl FnOnce(&mut Chart2d) -> Result<()>,
) -> Result<String> {
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, size).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(caption, (FONT, 18))
            .margin(10)
            .x_label_area_size(44)
            .y_label_area_size(62)
            .build_cartesian_2d(range.0, range.1)?;
        chart
            .configure_mesh()
            .light_line_style(BLACK.mix(0.06))
            .x_desc(desc.0)
            .y_desc(desc.1)
            .label_style((FONT, 13))
            .draw()?;
        draw(&mut chart)?;
        chart
            .configure_series_labels()
            .position(legend)
            .label_font((FONT, 13))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .draw()?;
        root.present()?;
    }
    Ok(finish_svg(buf))
}

/// The report's per-ring chart of the error sources: the largest index over `xi_z` on every
/// ring, `rows_total` for all sources together and `rows[k]` for source `k` alone (normalised
/// index against `xi_x`, rad, up to `x_max`).
pub(super) fn ring_maxima_chart(rows_total: &Rows, rows: &[Rows], x_max: f64) -> Result<String> {
    let y_max = rows_total
        .iter()
        .chain(rows.iter().flatten())
        .filter_map(|r| r.1)
        .fold(0.0, f64::max);
    let y_max = if y_max > 0.0 { y_max * 1.08 } else { 1.0 };
    index_chart(
        (640, 400),
        "largest index over ξz, per ring",
        (0.0..x_max, 0.0..y_max),
        ("ξx (rad)", "normalised index"),
        SeriesLabelPosition::UpperLeft,
        |chart| {
            let mut series: Vec<(String, RGBColor, u32, &Rows)> =
                vec![("all sources".to_string(), BLACK, 3, rows_total)];
            for (k, r) in rows.iter().enumerate() {
                series.push((
                    format!("source {}", SOURCE_NAMES[k]),
                    SOURCE_COLOURS[k],
                    2,
                    r,
                ));
            }
            for (name, colour, width, r) in series {
                draw_rows(chart, r, &name, colour, width)?;
            }
            Ok(())
        },
    )
}

/// The report's chart of the bounds per ring (normalised index against `xi_x`, rad): the
/// pointwise and continuity bounds of `rings` (infinite ones as triangles at the top edge) and
/// the fitted field's largest index per ring, `field`, up to `xi_x_max`.
pub(super) fn bounds_chart(rings: &[RingBound], field: &Rows, xi_x_max: f64) -> Result<String> {
    let pointwise: Vec<(f64, Option<f64>)> = rings.iter().map(|r| (r.xi_x, r.pointwise)).collect();
    let continuity: Vec<(f64, Option<f64>)> =
        rings.iter().map(|r| (r.xi_x, r.continuity)).collect();
    let (finite_min, finite_max) = pointwise
        .iter()
        .chain(&continuity)
        .chain(field)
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
    let x_max = xi_x_max
        .max(rings.iter().map(|r| r.xi_x).fold(0.0, f64::max))
        .max(1e-6);
    index_chart(
        (900, 420),
        "bounds and field maximum per ring",
        (0.0..x_max, y_bottom..y_top),
        ("ξx (rad)", "normalised index"),
        SeriesLabelPosition::UpperLeft,
        |chart| {
            let series = [
                ("pointwise bound", RGBColor(31, 119, 180), &pointwise),
                ("continuity bound", RGBColor(214, 39, 40), &continuity),
                ("fitted field: max over ξz", BLACK, field),
            ];
            for (name, colour, r) in series {
                draw_rows(chart, r, name, colour, 2)?;
            }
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
            if !pts.is_empty() {
                chart
                    .draw_series(
                        pts.iter()
                            .map(|&(x, y, c)| TriangleMarker::new((x, y), 6, c.filled())),
                    )?
                    .label("bound infinite on this ring")
                    .legend(|(x, y)| TriangleMarker::new((x + 8, y), 5, BLACK.filled()));
            }
            Ok(())
        },
    )
}

/// The report's chart of the price of smoothness: the surface bound (normalised index) against
/// the largest torsion rate (rad/rad) of `curve` (`None`: no continuous field at that rate),
/// with the spec's `limit` rate.
pub(super) fn rate_chart(curve: &[(f64, Option<f64>)], limit: f64) -> Result<String> {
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
    let x_max = curve.iter().map(|r| r.0).fold(limit, f64::max) * 1.05;
    index_chart(
        (900, 380),
        "surface bound against the torsion-rate limit",
        (0.0..x_max, y_bottom..y_top),
        (
            "max torsion rate (rad of torsion per rad of tool-axis motion)",
            "surface bound (normalised index)",
        ),
        SeriesLabelPosition::UpperRight,
        |chart| {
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
                .legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 16, y)], colour.stroke_width(2))
                });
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
            chart
                .draw_series(LineSeries::new(
                    [(limit, y_bottom), (limit, y_top)],
                    BLACK.mix(0.5).stroke_width(1),
                ))?
                .label("the spec's limit")
                .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], BLACK.mix(0.5)));
            Ok(())
        },
    )
}

/// Whether a coordinate can be drawn: finite and small enough that the axis arithmetic (spans,
/// padding) stays finite.
fn drawable(v: f64) -> bool {
    v.is_finite() && v.abs() < 1e100
}

/// One series of a chart: a label and `(x, y)` points.
pub(crate) type Series = (String, Vec<(f64, f64)>);

pub(crate) fn line_chart(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (640, 400)).into_drawing_area();
        root.fill(&WHITE)?;
        // Only finite points are drawn (a table's rows are validated, but an axis over an
        // infinite range would never finish its tick marks).
        let series: Vec<Series> = series
            .iter()
            .map(|(n, p)| {
                let finite = p.iter().copied().filter(|q| drawable(q.0) && drawable(q.1));
                (n.clone(), finite.collect())
            })
            .collect();
        let pts: Vec<(f64, f64)> = series.iter().flat_map(|s| s.1.iter().copied()).collect();
        let (mut x0, mut x1) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
            (a.0.min(p.0), a.1.max(p.0))
        });
        let (mut y0, mut y1) = pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, p| {
            (a.0.min(p.1), a.1.max(p.1))
        });
        if !x0.is_finite() {
            (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
        }
        if x1 - x0 < 1e-9 {
            x0 -= 0.5;
            x1 += 0.5;
        }
        let pad = ((y1 - y0) * 0.08).max(1e-3);
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FONT, 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, (y0 - pad).min(0.0_f64.max(y0 - pad))..(y1 + pad))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .draw()?;
        let colours = [RED, BLUE, GREEN, MAGENTA, CYAN, BLACK];
        for (i, (name, p)) in series.iter().enumerate() {
            let c = colours[i % colours.len()];
            chart
                .draw_series(LineSeries::new(p.iter().copied(), c.stroke_width(2)))?
                .label(name.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 16, y)], c.stroke_width(2))
                });
            chart.draw_series(p.iter().map(|&q| Circle::new(q, 3, c.filled())))?;
        }
        chart
            .configure_series_labels()
            .border_style(BLACK)
            .background_style(WHITE.mix(0.8))
            .draw()?;
        root.present()?;
    }
    Ok(finish_svg(svg))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scales_and_segments() {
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

    /// An infinite or huge value among a chart's points once made the axis computation loop
    /// for ever; such points are left out of the drawing, in bounded time.
    #[test]
    fn charts_of_infinite_and_huge_values_end() {
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let cases: [Vec<(f64, f64)>; 4] = [
                vec![(0.1, 1.0), (0.2, f64::INFINITY)],
                vec![(0.1, f64::NEG_INFINITY), (f64::NAN, 2.0)],
                vec![(0.1, 1e308), (0.2, -1e308)],
                vec![(f64::INFINITY, f64::INFINITY)],
            ];
            for pts in cases {
                let svg = line_chart("t", "x", "y", &[("s".into(), pts)]).unwrap();
                tx.send(svg.contains("<svg")).unwrap();
            }
        });
        for _ in 0..4 {
            let drawn = rx
                .recv_timeout(std::time::Duration::from_secs(20))
                .expect("a chart did not finish");
            assert!(drawn);
        }
    }
}
