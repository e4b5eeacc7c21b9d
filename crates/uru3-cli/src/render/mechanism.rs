//! The custom drawing of the mechanism (the paper's Fig. 10): the base frame's triad, the base
//! and platform triangles, the limbs and the constraint forces, in plotters' 3-D coordinates.

use super::charts::{finish_svg, FONT};
use super::num;
use anyhow::Result;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use uru3::design::flow::Designed;
use uru3::kinematics::ik::{inverse_kinematics_at, Configuration};

/// Half length of each drawn constraint force, in units of `rp`.
pub(super) const FORCE_LENGTH: f64 = 0.5;

const LIMB_COLOURS: [RGBColor; 3] = [
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(31, 119, 180),
];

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

/// The mechanism of design `d` in 3-D, in the base frame B: two views on one scale, at the
/// field's home pose and at its most inclined pose (`xi_x = xi_x_max`, in the direction `xi_z`
/// of the largest error index), with the base and platform triangles, each limb U1–J3–U2 and
/// the constraint forces through O along `w2` (±[`FORCE_LENGTH`] `rp` long). An SVG string.
pub(super) fn draw_mechanism(d: &Designed) -> Result<String> {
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
    let force_len = FORCE_LENGTH * m.rp();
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
    Ok(finish_svg(buf))
}
