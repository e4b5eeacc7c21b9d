//! The text of a written design file, one `[table]` at a time: numbers in the shortest form
//! that parses back to the same `f64`, so that a file written and read again gives the same
//! design bit for bit.

use super::WorkspaceSection;
use crate::calibration::geometry::{GeometryErrors, PARAMETER_COUNT};
use crate::model::field::Field;
use crate::model::hardware::Hardware;
use crate::model::mechanism::{Elbow, Mechanism};
use crate::model::tolerances::{Tolerance, ToleranceClass};

/// One `[table]` of a written design file, line by line. Numbers are written with `{:?}`, the
/// shortest text that parses back to the same `f64`.
struct Section(String);

impl Section {
    fn new(table: &str) -> Self {
        Self(format!("[{table}]\n"))
    }

    /// A `# comment` line.
    fn comment(mut self, text: &str) -> Self {
        self.0.push_str(&format!("# {text}\n"));
        self
    }

    /// `key = value` with the value as written (an integer, an array, a quoted identifier).
    fn value(mut self, key: &str, value: impl std::fmt::Display) -> Self {
        self.0.push_str(&format!("{key} = {value}\n"));
        self
    }

    /// `key = x` for a float, in shortest round-trip form.
    fn number(self, key: &str, x: f64) -> Self {
        self.value(key, format!("{x:?}"))
    }

    /// `key = [` then one `  [row],` line per row, then `]`: the table's last entry.
    fn rows(mut self, key: &str, rows: &[Vec<f64>]) -> String {
        self.0.push_str(&format!("{key} = [\n"));
        for row in rows {
            self.0.push_str(&format!("  [{}],\n", float_list(row)));
        }
        self.0.push_str("]\n");
        self.0
    }

    fn finish(self) -> String {
        self.0
    }
}

/// Floats in shortest round-trip form, separated by `, `.
fn float_list(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:?}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// `[mechanism]`: the six constants and the elbows (`1` or `-1` per limb).
pub(super) fn mechanism_section(m: &Mechanism) -> String {
    let e = m
        .elbows()
        .map(|e| if e == Elbow::Plus { "1" } else { "-1" });
    Section::new("mechanism")
        .number("rp", m.rp())
        .number("rb", m.rb())
        .number("psi", m.psi())
        .number("zeta", m.zeta())
        .number("l2", m.l2())
        .number("l3", m.l3())
        .value("elbow", format!("[{}, {}, {}]", e[0], e[1], e[2]))
        .finish()
}

/// `[hardware]`: the keys given, in [`Hardware::entries`] order.
pub(super) fn hardware_section(h: &Hardware) -> String {
    h.entries()
        .into_iter()
        .filter_map(|(key, v)| v.map(|x| (key, x)))
        .fold(
            Section::new("hardware").comment(
                "angles in rad (bends from the straight yoke, the elbow's included angle), lengths in the design's unit",
            ),
            |s, (key, x)| s.number(key, x),
        )
        .finish()
}

/// `[tolerance]`: `angle`, then each other class that the file gave, in class order.
pub(super) fn tolerance_section(t: &Tolerance) -> String {
    ToleranceClass::ALL
        .iter()
        .filter(|c| **c != ToleranceClass::Angle)
        .filter_map(|c| t.given(*c).map(|v| (c.key(), v)))
        .fold(
            Section::new("tolerance").number("angle", t.angle),
            |s, (key, v)| s.number(key, v),
        )
        .finish()
}

/// `[calibration]`: a comment on units and signs, then `[calibration.errors]` with all
/// [`PARAMETER_COUNT`] errors in parameter order, in shortest round-trip form.
pub(super) fn calibration_section(c: &GeometryErrors) -> String {
    let head = Section::new("calibration")
        .comment("the built mechanism's geometric errors as identified: rad for angles, the design's length unit")
        .comment("for lengths, signs of the tolerance model; a name left out is 0")
        .finish();
    let errors = (0..PARAMETER_COUNT).fold(Section::new("calibration.errors"), |s, j| {
        s.number(&format!("\"{}\"", GeometryErrors::name(j)), c.values[j])
    });
    format!("{head}\n{}", errors.finish())
}

/// `[workspace]`: the inclination and the margins the design was made for.
pub(super) fn workspace_section(w: &WorkspaceSection) -> String {
    Section::new("workspace")
        .number("xi_x_max", w.xi_x_max)
        .number("margin_det_q", w.margins.det_q)
        .number("margin_det_m", w.margins.det_m)
        .number("margin_limb", w.margins.limb)
        .finish()
}

/// `[field]`: a comment on its form, its kind and shape keys, and the coefficient rows.
pub(super) fn field_section(f: &Field) -> String {
    let kind = format!("\"{}\"", f.kind().as_str());
    let s = Section::new("field");
    let s = match (f.extent(), f.cells()) {
        (Some(extent), Some(cells)) => s
            .comment("surface: sigma = S(u, v), u = xi_x cos(xi_z), v = xi_x sin(xi_z) (rad); S is the uniform bicubic B-spline")
            .comment("on [-extent, extent]^2 with cells x cells cells, (u, v) clamped to the square; phi = sigma - xi_z.")
            .comment("coefficients[i][j]: control coefficient i along u, j along v (rad), cells + 3 rows of cells + 3.")
            .value("kind", kind)
            .number("extent", extent)
            .value("cells", cells),
        _ => s
            .comment("torsion: sigma = c0 + sum a_k cos(k xi_z) + b_k sin(k xi_z); paper: the same series is phi.")
            .comment("One row per knot: [c0, a1, b1, a2, b2, ...], coefficients are natural cubic splines in xi_x.")
            .value("kind", kind)
            .value("order", f.order())
            .value("knots", format!("[{}]", float_list(f.knots()))),
    };
    s.rows("coefficients", f.coefficients())
}
