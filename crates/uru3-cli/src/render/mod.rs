//! The HTML pages and SVG figures of the binary: the design report of `uru3 design`
//! ([`page`]), the calibration report of `uru3 calibrate` ([`calibration`]), the pages of `uru3 chart`, `chart reach` and `chart margin` ([`chart_pages`]),
//! the plotters figures both draw ([`charts`]) and the custom mechanism drawing
//! ([`mechanism`]). Every page is self-contained (inline CSS and SVG, no script or URL).
//!
//! **Template engine: maud.** Pages, the verdict and the captions are `maud::html!`
//! templates: checked at compile time, typed (the values are Rust expressions, no context
//! maps), and every value and literal is HTML-escaped unless wrapped in `PreEscaped`, which is
//! used only for markup this crate generates itself: the SVG written by plotters or by
//! [`mechanism`], the style sheets, and one `&#39;` the margin page has always written. Why not
//! askama, the first choice: its HTML escaper (0.16) writes numeric references (`&#34;`,
//! `&#38;`, `&#60;`, `&#62;`, `&#39;`), so every escaped byte of the pages would change (the
//! report embeds its JSON summary: every quote), and only a custom escaper, another
//! hand-written one, would keep them. maud writes `&amp;`, `&lt;`, `&gt;` and `&quot;`, the
//! references the pages already used (it leaves `'`, which needs no escaping in text or in the
//! double-quoted attributes maud writes). minijinja's templates are checked at run time only,
//! and it also escapes `/`, which the pages hold in plain text. maud writes no whitespace of its
//! own: every line break of a page is an explicit `"\n"`.

mod calibration;
pub(crate) mod chart_pages;
mod charts;
mod mechanism;
mod page;

pub use calibration::render_calibration;
pub use page::render_report;

/// A number with `digits` decimals, `∞` for +∞, or an em dash if it is not finite otherwise
/// (never "NaN").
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

/// [`num`] of a value, or `none` if there is none.
fn opt_num(v: Option<f64>, digits: usize, none: &str) -> String {
    v.map_or_else(|| none.to_string(), |v| num(v, digits))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_never_nan() {
        assert_eq!(num(f64::NAN, 2), "—");
        assert_eq!(num(f64::INFINITY, 2), "∞");
        assert_eq!(num(f64::NEG_INFINITY, 2), "—");
        assert_eq!(num(1.23456, 2), "1.23");
        assert_eq!(opt_num(None, 2, "none"), "none");
        assert_eq!(angle(1.0), "1.000 rad (57.3°)");
    }
}
