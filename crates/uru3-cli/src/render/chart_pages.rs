//! The pages of `uru3 chart` (`chart.html`), `chart reach` (`reach.html`) and `chart margin`
//! (`margin.html`), each with its SVG charts written beside it, drawn from the rows of the
//! chart's table; the findings against the paper that `chart.html` lists.

use super::charts::{line_chart, Series};
use anyhow::Result;
use maud::{html, Markup, PreEscaped};
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use uru3::design::flow::FlowSettings;
use uru3_answers::chart_rows::{
    self, num_text, value, ChartRow, Key, MarginRow, ReachRow, Status, CHART_HEADER, MARGIN_HEADER,
    REACH_HEADER, REACH_LIMIT,
};
use uru3_answers::io::atomic::write_atomically;

/// The chart pages' style sheets: the body, the inline figures, the table.
const BODY_STYLE: &str = "body{font-family:sans-serif;margin:2em}";
const FIGURE_STYLE: &str = "figure{display:inline-block;margin:0.5em}";
const TABLE_STYLE: &str = "table{border-collapse:collapse;font-size:12px}td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}";

/// `format!` text as markup, escaped by the engine.
macro_rules! text {
    ($($t:tt)*) => {
        html! { (format!($($t)*)) }
    };
}

/// A value that can be charted: a finite number.
fn finite(v: Option<f64>) -> Option<f64> {
    v.filter(|x| x.is_finite())
}

/// A charted column of `chart.csv`.
type Column = fn(&ChartRow) -> Option<f64>;

pub(crate) fn write_chart_page(out: &Path, rows: &BTreeMap<(Key, Key), ChartRow>) -> Result<()> {
    let v: Vec<&ChartRow> = rows.values().collect();
    let xs: BTreeSet<Key> = v.iter().map(|r| r.xi_x_max).collect();
    let zs: BTreeSet<Key> = v.iter().map(|r| r.zeta).collect();
    // The swept variable is the one with more values; series are the other's values.
    let by_zeta = zs.len() > xs.len();
    let (x_label, series_name) = if by_zeta {
        ("zeta (rad)", "xi_x_max")
    } else {
        ("xi_x_max (rad)", "zeta")
    };
    let series_for = |column: Column| -> Vec<Series> {
        let mut m: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
        for r in &v {
            let (sx, sk) = if by_zeta {
                (r.zeta, r.xi_x_max)
            } else {
                (r.xi_x_max, r.zeta)
            };
            if let Some(y) = finite(column(r)) {
                m.entry(format!("{series_name} = {}", sk.text()))
                    .or_default()
                    .push((sx.value(), y));
            }
        }
        m.into_iter().collect()
    };
    let charts: [(&str, &str, Column); 7] = [
        (
            "max_error_index.svg",
            "Max(ΔEmax)/(rp·Δθ̄) of the optimum",
            |r| value(&r.max_error_index),
        ),
        ("continuity_bound.svg", "ring-wise continuity bound", |r| {
            value(&r.continuity_bound)
        }),
        (
            "surface_bound.svg",
            "surface bound (continuous field with the rate limit)",
            |r| value(&r.surface_bound),
        ),
        ("rb_over_rp.svg", "optimum rb/rp", |r| value(&r.rb_over_rp)),
        ("psi.svg", "optimum psi (rad)", |r| value(&r.psi)),
        ("l2_over_rp.svg", "optimum l2/rp (= l3/rp)", |r| {
            value(&r.l2_over_rp)
        }),
        (
            "largest_feasible.svg",
            "largest inclination with a continuous field",
            |r| Some(r.largest_feasible_xi_x_max.value()),
        ),
    ];
    let mut figures = Vec::new();
    for (file, title, column) in charts {
        let svg = line_chart(title, x_label, title, &series_for(column))?;
        write_atomically(&out.join(file), &svg)?;
        figures.push(html! {
            figure { (PreEscaped(svg)) figcaption { (title) } }
            "\n"
        });
    }
    let body = html! {
        p {
            "One optimum design per point (the same flow and seed as " code { "uru3 design" }
            " for that point alone). A point whose status says "
            i { "no continuous singularity-free field" }
            " admits none at the given margins; its " code { "largest_feasible_xi_x_max" }
            " says how far one reaches. A point whose status says " i { "field misses a margin" }
            " has a finite continuity bound, but the fitted field does not keep every margin (its \
             numbers are shown for what they are). Normalised index ΔEmax/(rp·Δθ̄)."
        }
        h2 { "Findings against the paper" }
        (findings(&v, by_zeta))
        @for f in &figures { (f) }
        h2 { "Table" }
        (html_table(&CHART_HEADER, &v, "\n")?)
    };
    let style = format!("{BODY_STYLE}{FIGURE_STYLE}{TABLE_STYLE}");
    let html = page("uru3 design chart", Some(&style), "uru3 design chart", body);
    Ok(write_atomically(&out.join("chart.html"), &html)?)
}

/// What the sweep says about the paper's statements (Huda et al. 2011, §5.2), computed from
/// the rows (in the order of their points), as an HTML list.
fn findings(v: &[&ChartRow], by_zeta: bool) -> Markup {
    // Only points whose field keeps every margin count as numbers.
    let ok = |r: &ChartRow| r.status == Status::Ok;
    let index = |r: &ChartRow| finite(value(&r.max_error_index));
    // The `(x, index)` points of the rows whose field keeps every margin.
    let ok_points = |rows: &[&ChartRow], x: fn(&ChartRow) -> Key| -> Vec<(f64, f64)> {
        rows.iter()
            .filter(|r| ok(r))
            .filter_map(|r| Some((x(r).value(), index(r)?)))
            .collect()
    };
    let mut items: Vec<Markup> = Vec::new();
    if !by_zeta {
        for (zeta, rows) in groups(v, |r| r.zeta) {
            let pts = ok_points(&rows, |r| r.xi_x_max);
            let rising = pts.windows(2).all(|w| w[1].1 >= w[0].1 - 1e-9);
            let pts_text = pts
                .iter()
                .map(|(x, y)| format!("{x:.2} → {y:.2}"))
                .collect::<Vec<_>>()
                .join(", ");
            items.push(html! {
                "zeta = " (zeta) ": Max(ΔEmax) "
                @if rising { "rises monotonically" } @else { "does " b { "not" } " rise monotonically" }
                " with xi_x_max over the points with a field (" (pts_text) "); the paper: it grows."
            });
            let mean = |f: &dyn Fn(f64) -> bool| {
                let r: Vec<f64> = rows
                    .iter()
                    .filter(|r| f(r.xi_x_max.value()))
                    .filter_map(|r| finite(value(&r.rb_over_rp)))
                    .collect();
                (!r.is_empty()).then(|| r.iter().sum::<f64>() / r.len() as f64)
            };
            if let (Some(lo), Some(hi)) = (mean(&|x| x <= 1.0), mean(&|x| x > 1.0)) {
                items.push(text!("mean optimum rb/rp {hi:.3} for xi_x_max > 1 against {lo:.3} for ≤ 1; the paper: a small rb/rp is better above 1."));
            }
            for r in rows.iter().filter(|r| !ok(r)) {
                let reach = r.largest_feasible_xi_x_max.text();
                items.push(text!(
                    "xi_x_max = {}: no continuous singularity-free field; one reaches {} rad.",
                    r.xi_x_max.text(),
                    if reach.is_empty() { "?" } else { reach }
                ));
            }
        }
    } else {
        for (xi, rows) in groups(v, |r| r.xi_x_max) {
            let pts = ok_points(&rows, |r| r.zeta);
            let Some(&(zbest, best)) = pts.iter().min_by(|a, b| a.1.total_cmp(&b.1)) else {
                let bounds: Vec<(f64, f64)> = rows
                    .iter()
                    .filter_map(|r| Some((r.zeta.value(), finite(value(&r.surface_bound))?)))
                    .collect();
                match bounds.iter().min_by(|a, b| a.1.total_cmp(&b.1)) {
                    Some(&(z, c)) => items.push(text!(
                        "xi_x_max = {xi}: no point has a fitted field that keeps the margins; {} of {} points have a finite surface bound (least {c:.3} at zeta = {z:.3}), the others admit no continuous singularity-free field (zeta = 0 among them: {}).",
                        bounds.len(),
                        rows.len(),
                        if bounds.iter().any(|b| b.0.abs() < 1e-9) { "no" } else { "yes" }
                    )),
                    None => items.push(text!("xi_x_max = {xi}: no zeta admits a continuous singularity-free field.")),
                }
                continue;
            };
            let near: Vec<f64> = pts
                .iter()
                .filter(|p| p.1 <= 1.25 * best)
                .map(|p| p.0)
                .collect();
            let at0 = rows.iter().find(|r| r.zeta.value().abs() < 1e-9);
            let at0 = match at0.filter(|r| ok(r)).and_then(|r| index(r)) {
                Some(v) => format!("{v:.3}"),
                None => "no continuous field".into(),
            };
            let infeasible = rows.iter().filter(|r| !ok(r)).count();
            items.push(text!(
                "xi_x_max = {xi}: least Max(ΔEmax) {best:.3} at zeta = {zbest:.3}; at zeta = 0: {at0}; within 25 % of the least for zeta in [{:.3}, {:.3}] (not necessarily contiguous); {infeasible} of {} points have no field that keeps the margins. The paper: a flat valley for −0.4 ≤ zeta ≤ 0.4 at 0.6 rad, a sharp minimum at zeta = 0 at 1.3 rad.",
                near.iter().copied().fold(f64::INFINITY, f64::min),
                near.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                rows.len()
            ));
        }
    }
    html! {
        ul {
            @for i in &items { li { (i) } }
        }
    }
}

/// The rows grouped by the text of their `key` (groups in the order of the texts, rows in their
/// order).
fn groups<'a>(
    v: &[&'a ChartRow],
    key: fn(&ChartRow) -> Key,
) -> BTreeMap<String, Vec<&'a ChartRow>> {
    let mut groups: BTreeMap<String, Vec<&ChartRow>> = BTreeMap::new();
    for &r in v {
        groups.entry(key(r).text()).or_default().push(r);
    }
    groups
}

/// The `(key, value)` points of the rows (in the order of their keys) where the value can be
/// charted.
fn points<R>(rows: &BTreeMap<Key, R>, value: impl Fn(&R) -> Option<f64>) -> Vec<(f64, f64)> {
    rows.iter()
        .filter_map(|(k, r)| Some((k.value(), finite(value(r))?)))
        .collect()
}

pub(crate) fn write_reach_page(out: &Path, rows: &BTreeMap<Key, ReachRow>) -> Result<()> {
    let reach = line_chart(
        "largest inclination with a continuous singularity-free field",
        "zeta (rad)",
        "xi_x_max (rad)",
        &[(
            "reach".into(),
            points(rows, |r| Some(r.largest_feasible_xi_x_max.value())),
        )],
    )?;
    let err = line_chart(
        "Max(ΔEmax)/(rp·Δθ̄) of the optimum at that inclination",
        "zeta (rad)",
        "index",
        &[
            ("field".into(), points(rows, |r| value(&r.max_error_index))),
            (
                "ring-wise continuity bound".into(),
                points(rows, |r| value(&r.continuity_bound)),
            ),
            (
                "surface bound".into(),
                points(rows, |r| value(&r.surface_bound)),
            ),
        ],
    )?;
    write_atomically(&out.join("reach.svg"), &reach)?;
    write_atomically(&out.join("reach_error.svg"), &err)?;
    let v: Vec<&ReachRow> = rows.values().collect();
    let body = html! {
        (PreEscaped(reach)) (PreEscaped(err)) (html_table(&REACH_HEADER, &v, "")?)
    };
    let html = page(
        "uru3 reach chart",
        None,
        "Reach of a continuous field against zeta",
        body,
    );
    Ok(write_atomically(&out.join("reach.html"), &html)?)
}

/// The margin chart's page: both reach curves against the margin, and the table.
pub(crate) fn write_margin_page(out: &Path, rows: &BTreeMap<Key, MarginRow>) -> Result<()> {
    let v: Vec<&MarginRow> = rows.values().collect();
    let zeta = v.first().map_or(String::new(), |r| r.zeta.text());
    let rate = v
        .first()
        .map_or(String::new(), |r| num_text(Some(r.max_torsion_rate)));
    let (lo, hi) = FlowSettings::default().zeta_range;
    let svg = line_chart(
        "largest inclination with a continuous singularity-free field",
        "margin on |det Q|, |det M| and limb measures (dimensionless, rp = 1)",
        "largest xi_x_max (rad)",
        &[
            (
                format!("zeta = {zeta} rad fixed"),
                points(rows, |r| value(&r.largest_xi_x_max_fixed_zeta)),
            ),
            (
                format!("zeta free in [{lo}, {hi}] rad"),
                points(rows, |r| value(&r.largest_xi_x_max_free_zeta)),
            ),
        ],
    )?;
    write_atomically(&out.join("margin.svg"), &svg)?;
    let body = html! {
        p {
            "For each margin (one value for |det Q|, |det M| and the limb measures), the largest \
             inclination xi_x_max (to 0.01 rad, searched up to " (REACH_LIMIT) " rad) up to which \
             some design admits a continuous singularity-free field with torsion rate ≤ " (rate)
            " (the surface criterion): at zeta = " (zeta) " rad fixed, and with zeta free in ["
            (lo) ", " (hi) "] rad (" code { "best_zeta" } " is that design's). Each value is \
             the best design of a heuristic search, confirmed on the fine grid; when the fixed \
             zeta lies in the free range, the free-zeta value is the better of the free search"
            // The page has always written this apostrophe as a reference.
            (PreEscaped("&#39;"))
            "s design and the fixed-zeta one (which that range contains), so it is never below \
             the fixed value. An empty cell: no design was found."
        }
        figure { (PreEscaped(svg)) }
        h2 { "Table" }
        (html_table(&MARGIN_HEADER, &v, "")?)
    };
    let style = format!("{BODY_STYLE}{TABLE_STYLE}");
    let html = page(
        "uru3 margin chart",
        Some(&style),
        "Reach of a continuous field against the singularity margin",
        body,
    );
    Ok(write_atomically(&out.join("margin.html"), &html)?)
}

/// A chart page: `title`, an optional style sheet, the heading `h1`, then `body`.
fn page(title: &str, style: Option<&str>, h1: &str, body: Markup) -> String {
    html! {
        (PreEscaped("<!doctype html>"))
        html {
            head {
                meta charset="utf-8";
                title { (title) }
                @if let Some(style) = style { style { (PreEscaped(style)) } }
            }
            body { h1 { (h1) } (body) }
        }
        "\n"
    }
    .into_string()
}

/// An HTML table of rows (their cells as the table file writes them, escaped) under a header,
/// `sep` after each table row.
fn html_table<R: Serialize>(header: &[&str], rows: &[&R], sep: &str) -> Result<Markup> {
    let records = chart_rows::records(rows)?;
    Ok(html! {
        table {
            tr { @for h in header { th { (h) } } }
            (sep)
            @for r in &records {
                tr { @for c in r.iter() { td { (c) } } }
                (sep)
            }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Serialize)]
    struct Cell {
        text: String,
    }

    /// Cells and text of ours go through the engine's escaping; the page's frame is as the
    /// chart pages have always written it.
    #[test]
    fn tables_and_text_are_escaped() {
        let cell = Cell {
            text: "the \"flow\" <b> & 'x'".into(),
        };
        let table = html_table(&["h<1>"], &[&cell], "\n").unwrap().into_string();
        assert_eq!(
            table,
            "<table><tr><th>h&lt;1&gt;</th></tr>\n\
             <tr><td>the &quot;flow&quot; &lt;b&gt; &amp; 'x'</td></tr>\n</table>"
        );
        assert_eq!(text!("x > {}", 1).into_string(), "x &gt; 1");
        let page = page("t&", Some("a>b"), "h", html! { "<" });
        assert_eq!(
            page,
            "<!doctype html><html><head><meta charset=\"utf-8\"><title>t&amp;</title>\
             <style>a>b</style></head><body><h1>h</h1>&lt;</body></html>\n"
        );
    }
}
