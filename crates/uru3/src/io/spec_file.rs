//! The design specification file (TOML, section `[spec]`), validated with errors that
//! name the file, the line and the field.
//!
//! ```toml
//! [spec]
//! xi_x_max = 1.3          # rad, 0 < xi_x_max < π/2
//! zeta = 0.0              # rad, |zeta| < π/2 (fixed)
//! # zeta_min = -0.3       # both given: zeta is free in [zeta_min, zeta_max]
//! # zeta_max = 0.3
//! min_base_ratio = 0.5
//! min_height_ratio = 1.0
//! margin_det_q = 0.05
//! margin_det_m = 0.05
//! margin_limb = 0.05
//! separate_l3 = false
//! field = "torsion"       # or "paper"
//! budget = 1200           # objective evaluations of each global search
//! seed = 1
//! ```
//!
//! Every key is optional; absent keys take the paper's case ([`Spec::default`]). An optional
//! `[hardware]` section (the keys of a design file's, [`crate::model::hardware`], lengths in
//! units of rp, as the delivered design has rp = 1) makes the joint ranges constraints of the
//! search and of the field, and the clearance a condition of the delivered design. An optional
//! `[chart]` section gives `uru3 chart` its sweep: `xi_x_max = "0.3,0.9,1.3"`,
//! `zeta = "-0.2:0.2:0.1"`.

use crate::design::optimisation::Spec;
use crate::io::design_file::{xi_x_max_admissible, RawHardware, XI_X_MAX_RANGE};
use crate::io::toml_text::{excerpt, line_of, read_text_file, toml_error, DesignFileError};
use crate::model::field::FieldKind;
use crate::model::mechanism::{shown, MIN_RATIO};
use crate::model::modes::{margin_admissible, MARGIN_RANGE};
use serde::Deserialize;
use std::f64::consts::FRAC_PI_2;
use std::ops::{Range, RangeInclusive};
use std::path::Path;
use toml::Spanned;

/// The admissible budgets: objective evaluations of each global search of the design flow.
/// The one home of the rule for spec files, the command line and chart tables.
pub const BUDGET_RANGE: RangeInclusive<usize> = 10..=10_000_000;

/// Whether `b` is an admissible budget ([`BUDGET_RANGE`]); any integer type (a spec file's
/// TOML integer is an `i64`, the command line's a `usize`).
pub fn budget_admissible<T: TryInto<usize>>(b: T) -> bool {
    b.try_into().is_ok_and(|b| BUDGET_RANGE.contains(&b))
}

/// [`BUDGET_RANGE`] as messages state it: `10..=10000000`.
pub fn budget_range() -> String {
    format!("{}..={}", BUDGET_RANGE.start(), BUDGET_RANGE.end())
}

/// Whether `z` (rad) is an admissible elevation of the joint-5 axes, fixed or a bound of its
/// free range: `|z| < π/2` (NaN is not). The one home of the rule for spec files and the
/// command line.
pub fn zeta_admissible(z: f64) -> bool {
    z.abs() < FRAC_PI_2
}

/// The rule of [`zeta_admissible`] for the value called `name` (`zeta`, `zeta_min`,
/// `zeta_max`), as messages state it: `|zeta| < pi/2`.
pub fn zeta_range(name: &str) -> String {
    format!("|{name}| < pi/2")
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    spec: Option<RawSpec>,
    /// The hardware the delivered design must keep (lengths in units of rp).
    hardware: Option<RawHardware>,
    /// A sweep for `uru3 chart` (read there, see [`parse_chart_sweep`]).
    #[allow(dead_code)]
    chart: Option<RawChart>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawChart {
    xi_x_max: Option<Spanned<String>>,
    zeta: Option<Spanned<String>>,
}

/// A sweep list as written, with its 1-based line.
pub type SweepText = Option<(String, usize)>;

/// The `[chart]` section of a spec file: the sweep lists of `uru3 chart` as written
/// (`"0.3,0.9,1.3"` or `"start:stop:step"`), each with its line for messages.
pub fn parse_chart_sweep(
    text: &str,
    path: &str,
) -> Result<(SweepText, SweepText), DesignFileError> {
    let raw: RawFile = toml::from_str(text).map_err(|e| toml_error(text, path, &e))?;
    let c = raw.chart.unwrap_or_default();
    let f = |v: Option<Spanned<String>>| v.map(|s| (s.get_ref().clone(), line_of(text, &s.span())));
    Ok((f(c.xi_x_max), f(c.zeta)))
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawSpec {
    xi_x_max: Option<Spanned<f64>>,
    zeta: Option<Spanned<f64>>,
    zeta_min: Option<Spanned<f64>>,
    zeta_max: Option<Spanned<f64>>,
    min_base_ratio: Option<Spanned<f64>>,
    min_height_ratio: Option<Spanned<f64>>,
    margin_det_q: Option<Spanned<f64>>,
    margin_det_m: Option<Spanned<f64>>,
    margin_limb: Option<Spanned<f64>>,
    separate_l3: Option<bool>,
    field: Option<Spanned<String>>,
    max_torsion_rate: Option<Spanned<f64>>,
    budget: Option<Spanned<i64>>,
    seed: Option<Spanned<i64>>,
}

/// Read a spec file's text: at most [`crate::io::toml_text::MAX_TOML_BYTES`], UTF-8; errors
/// name the file (and the line of bad UTF-8).
pub fn read_spec_file(path: &Path) -> Result<String, DesignFileError> {
    read_text_file(path, "spec file")
}

/// Read and validate a spec file ([`read_spec_file`], [`parse_spec`]).
pub fn load_spec(path: &Path) -> Result<Spec, DesignFileError> {
    parse_spec(&read_spec_file(path)?, &path.display().to_string())
}

/// Parse and validate spec-file text; `path` is used in messages only.
pub fn parse_spec(text: &str, path: &str) -> Result<Spec, DesignFileError> {
    let err = |span: Option<Range<usize>>, field: &str, message: String| DesignFileError {
        path: path.to_string(),
        line: span.map(|s| line_of(text, &s)),
        field: Some(format!("spec.{field}")).filter(|_| !field.is_empty()),
        message,
    };
    let raw: RawFile = toml::from_str(text).map_err(|e| toml_error(text, path, &e))?;
    let r = raw.spec.unwrap_or_default();
    let mut spec = Spec::default();
    let number = |v: &Option<Spanned<f64>>,
                  name: &str,
                  ok: &dyn Fn(f64) -> bool,
                  range: &str,
                  default: f64| {
        match v {
            None => Ok(default),
            Some(s) => {
                let x = *s.get_ref();
                if x.is_finite() && ok(x) {
                    Ok(x)
                } else {
                    Err(err(
                        Some(s.span()),
                        name,
                        format!(
                            "{name} = {} is out of range: it must satisfy {range}",
                            shown(x)
                        ),
                    ))
                }
            }
        }
    };
    spec.xi_x_max = number(
        &r.xi_x_max,
        "xi_x_max",
        &|x| xi_x_max_admissible(x),
        XI_X_MAX_RANGE,
        spec.xi_x_max,
    )?;
    spec.zeta = number(
        &r.zeta,
        "zeta",
        &zeta_admissible,
        &zeta_range("zeta"),
        spec.zeta,
    )?;
    let zmin = number(
        &r.zeta_min,
        "zeta_min",
        &zeta_admissible,
        &zeta_range("zeta_min"),
        f64::NAN,
    )?;
    let zmax = number(
        &r.zeta_max,
        "zeta_max",
        &zeta_admissible,
        &zeta_range("zeta_max"),
        f64::NAN,
    )?;
    // A fixed zeta and a free range conflict: refused at the later of the two keys.
    let free = (r.zeta_min.as_ref().map(|s| ("zeta_min", s)))
        .or_else(|| r.zeta_max.as_ref().map(|s| ("zeta_max", s)));
    if let (Some(z), Some((name, s))) = (&r.zeta, free) {
        let (span, field, other) = if z.span().start > s.span().start {
            (z.span(), "zeta", name)
        } else {
            (s.span(), name, "zeta")
        };
        return Err(err(
            Some(span),
            field,
            format!("{field} conflicts with {other}: give zeta (fixed) or zeta_min and zeta_max (free), not both"),
        ));
    }
    match (&r.zeta_min, &r.zeta_max) {
        (None, None) => {}
        (Some(_), Some(s)) => {
            if zmax <= zmin {
                return Err(err(
                    Some(s.span()),
                    "zeta_max",
                    format!("zeta_max = {zmax} must exceed zeta_min = {zmin}"),
                ));
            }
            spec.zeta_range = Some((zmin, zmax));
        }
        (Some(s), None) | (None, Some(s)) => {
            return Err(err(
                Some(s.span()),
                "zeta_min",
                "give both zeta_min and zeta_max, or neither".into(),
            ))
        }
    }
    spec.min_base_ratio = number(
        &r.min_base_ratio,
        "min_base_ratio",
        &|x| (MIN_RATIO..3.0).contains(&x),
        "0.001 <= min_base_ratio < 3",
        spec.min_base_ratio,
    )?;
    spec.min_height_ratio = number(
        &r.min_height_ratio,
        "min_height_ratio",
        &|x| (0.0..20.0).contains(&x),
        "0 <= min_height_ratio < 20",
        spec.min_height_ratio,
    )?;
    let margin = |v, name| number(v, name, &margin_admissible, MARGIN_RANGE, 0.05);
    spec.margins.det_q = margin(&r.margin_det_q, "margin_det_q")?;
    spec.margins.det_m = margin(&r.margin_det_m, "margin_det_m")?;
    spec.margins.limb = margin(&r.margin_limb, "margin_limb")?;
    spec.separate_l3 = r.separate_l3.unwrap_or(false);
    spec.max_torsion_rate = number(
        &r.max_torsion_rate,
        "max_torsion_rate",
        &|x| (0.05..=50.0).contains(&x),
        "0.05 <= max_torsion_rate <= 50 (rad of torsion per rad of tool-axis motion)",
        spec.max_torsion_rate,
    )?;
    if let Some(f) = &r.field {
        spec.field = FieldKind::parse(f.get_ref()).ok_or_else(|| {
            err(
                Some(f.span()),
                "field",
                format!(
                    "field = '{}' must be {}",
                    excerpt(f.get_ref(), 40),
                    FieldKind::names()
                ),
            )
        })?;
    }
    if let Some(b) = &r.budget {
        let v = *b.get_ref();
        if !budget_admissible(v) {
            return Err(err(
                Some(b.span()),
                "budget",
                format!("budget = {v} must be in {}", budget_range()),
            ));
        }
        spec.budget = v as usize;
    }
    if let Some(s) = &r.seed {
        let v = *s.get_ref();
        if v < 0 {
            return Err(err(
                Some(s.span()),
                "seed",
                format!("seed = {v} must be >= 0"),
            ));
        }
        spec.seed = v as u64;
    }
    if let Some(h) = &raw.hardware {
        // The search designs with rp = 1: the lengths are in units of rp.
        spec.hardware = h.validated(1.0).map_err(|(span, e)| DesignFileError {
            path: path.to_string(),
            line: span.map(|s| line_of(text, &s)),
            field: Some(format!("hardware.{}", e.key)),
            message: e.to_string(),
        })?;
    }
    Ok(spec)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_and_overrides() {
        assert_eq!(parse_spec("", "s.toml").unwrap(), Spec::default());
        let s = parse_spec("[spec]\nxi_x_max = 0.9\nzeta_min = -0.2\nzeta_max = 0.3\nfield = \"paper\"\nseed = 7\n", "s.toml").unwrap();
        assert_eq!(s.xi_x_max, 0.9);
        assert_eq!(s.zeta_range, Some((-0.2, 0.3)));
        assert_eq!(s.field, FieldKind::Paper);
        assert_eq!(s.seed, 7);
    }

    /// `examples/hardware-spec.toml` is the paper's case with exactly the `[hardware]` of
    /// `examples/hardware.toml` (whose design has rp = 1, so the lengths agree as given).
    #[test]
    fn the_example_hardware_spec_is_the_reference_set() {
        let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/");
        let spec = load_spec(format!("{root}hardware-spec.toml").as_ref()).unwrap();
        let design =
            crate::io::design_file::DesignFile::load(format!("{root}hardware.toml").as_ref())
                .unwrap();
        assert_eq!(design.mechanism.rp(), 1.0);
        assert_eq!(spec.hardware, design.hardware);
        assert!(!spec.hardware.joint_limits().is_none());
        assert_eq!(
            Spec {
                hardware: Default::default(),
                ..spec
            },
            Spec::default()
        );
    }

    /// The rules' bounds, each side of each, and the texts messages state them by.
    #[test]
    fn rules_at_their_bounds() {
        for (b, ok) in [
            (9_i64, false),
            (10, true),
            (10_000_000, true),
            (10_000_001, false),
        ] {
            assert_eq!(budget_admissible(b), ok, "{b}");
            assert_eq!(budget_admissible(b as usize), ok, "{b}");
        }
        assert!(!budget_admissible(-1_i64) && !budget_admissible(i64::MIN));
        assert_eq!(budget_range(), "10..=10000000");
        let below = FRAC_PI_2.next_down();
        for (z, ok) in [
            (0.0, true),
            (-below, true),
            (FRAC_PI_2, false),
            (-FRAC_PI_2, false),
        ] {
            assert_eq!(zeta_admissible(z), ok, "{z}");
        }
        assert!(!zeta_admissible(f64::NAN) && !zeta_admissible(f64::INFINITY));
        assert_eq!(zeta_range("zeta_min"), "|zeta_min| < pi/2");
        for (m, ok) in [
            (0.0, true),
            (-0.0, true),
            (1.0_f64.next_down(), true),
            (1.0, false),
        ] {
            assert_eq!(margin_admissible(m), ok, "{m}");
        }
        assert!(!margin_admissible(-1e-300) && !margin_admissible(f64::NAN));
        let e = parse_spec("[spec]\nbudget = 9\n", "s.toml").unwrap_err();
        assert_eq!(
            e.to_string(),
            "s.toml:2: spec.budget: budget = 9 must be in 10..=10000000"
        );
        let e = parse_spec("[spec]\nmargin_det_m = 1\n", "s.toml").unwrap_err();
        assert!(
            e.message.ends_with("it must satisfy 0 <= margin < 1"),
            "{e}"
        );
        assert_eq!(parse_spec("[spec]\nbudget = 10\n", "s").unwrap().budget, 10);
    }

    #[test]
    fn errors_name_line_and_field() {
        let e = parse_spec("[spec]\nzeta = 0.1\nxi_x_max = 2.0\n", "s.toml").unwrap_err();
        assert_eq!(
            (e.line, e.field.as_deref()),
            (Some(3), Some("spec.xi_x_max"))
        );
        let e = parse_spec("[spec]\nfield = \"spiral\"\n", "s.toml").unwrap_err();
        assert_eq!((e.line, e.field.as_deref()), (Some(2), Some("spec.field")));
        let e = parse_spec("[spec]\nmargin_det_q = -1\n", "s.toml").unwrap_err();
        assert_eq!(e.field.as_deref(), Some("spec.margin_det_q"));
        let e = parse_spec("[spec]\nzeta_min = 0.1\n", "s.toml").unwrap_err();
        assert!(e.message.contains("both"));
        let e = parse_spec("[spec]\nmax_torsion_rate = 0\n", "s.toml").unwrap_err();
        assert_eq!(
            (e.line, e.field.as_deref()),
            (Some(2), Some("spec.max_torsion_rate"))
        );
        let e = parse_spec("[spec]\nbogus = 1\n", "s.toml").unwrap_err();
        assert!(e.to_string().starts_with("s.toml:2"), "{e}");
    }

    /// A subnormal inclination or base ratio is refused at load time by name.
    #[test]
    fn tiny_values_are_refused_at_their_line() {
        for (text, field) in [
            ("[spec]\nxi_x_max = 5e-324\n", "spec.xi_x_max"),
            ("[spec]\nmin_base_ratio = 5e-324\n", "spec.min_base_ratio"),
        ] {
            let e = parse_spec(text, "s.toml").unwrap_err();
            assert_eq!((e.line, e.field.as_deref()), (Some(2), Some(field)), "{e}");
        }
        assert_eq!(
            parse_spec("[spec]\nxi_x_max = 0.001\n", "s")
                .unwrap()
                .xi_x_max,
            0.001
        );
    }

    /// `zeta` with `zeta_min`/`zeta_max` conflicts.
    #[test]
    fn fixed_and_free_zeta_conflict() {
        let e = parse_spec(
            "[spec]\nzeta = 0.1\nzeta_min = -0.2\nzeta_max = 0.3\n",
            "s.toml",
        )
        .unwrap_err();
        assert_eq!(
            (e.line, e.field.as_deref()),
            (Some(3), Some("spec.zeta_min"))
        );
        assert!(e.message.contains("conflicts with zeta"), "{e}");
        let e = parse_spec("[spec]\nzeta_max = 0.3\nzeta = 0.1\n", "s.toml").unwrap_err();
        assert_eq!((e.line, e.field.as_deref()), (Some(3), Some("spec.zeta")));
    }

    /// Every TOML type error names file, line and field.
    #[test]
    fn type_errors_name_the_field() {
        for (text, line, field) in [
            ("[spec]\nxi_x_max = \"a\"\n", 2, "spec.xi_x_max"),
            ("[spec]\nseed = 1\nbudget = 1.5\n", 3, "spec.budget"),
            ("[spec]\nzeta = [0.1, 0.2]\n", 2, "spec.zeta"),
            ("[spec]\nseparate_l3 = 1\n", 2, "spec.separate_l3"),
            ("[spec]\nmargin_limb = 1e999\n", 2, "spec.margin_limb"),
            ("[spec]\nseed = 1\nseed = 2\n", 3, "spec.seed"),
            ("[spec]\nfield = 3\n", 2, "spec.field"),
            ("[spec]\nfield = \"a\\nb\"\n", 2, "spec.field"),
            ("[chart]\nzeta = 0.5\n", 2, "chart.zeta"),
        ] {
            let e = parse_spec(text, "s.toml").unwrap_err();
            assert_eq!(
                (e.line, e.field.as_deref()),
                (Some(line), Some(field)),
                "{text}: {e}"
            );
            assert!(
                e.to_string()
                    .starts_with(&format!("s.toml:{line}: {field}: ")),
                "{e}"
            );
        }
    }
}
