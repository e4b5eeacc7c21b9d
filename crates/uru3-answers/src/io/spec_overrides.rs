//! The settings that override a spec file, validated: the one [`Spec`] of `uru3 design`,
//! `uru3 chart` and the Python package's `design` ([`settle_spec`]), and each rule's refusal
//! stated once (`--xi-x-max`, `--zeta`, `--margin`, `--field`, `--budget`). The rules themselves
//! are the library's (`uru3::io::spec_file`, `uru3::io::design_file::xi_x_max_admissible`,
//! `FieldKind::parse`), shared with the files.

use super::input::InputError;
use std::path::Path;
use uru3::design::optimisation::Spec;
use uru3::io::design_file::{xi_x_max_admissible, XI_X_MAX_RANGE};
use uru3::io::spec_file::{
    budget_admissible, budget_range, load_spec, zeta_admissible, zeta_range,
};
use uru3::io::toml_text::excerpt;
use uru3::model::field::FieldKind;
use uru3::model::mechanism::shown;
use uru3::model::modes::{margin_admissible, MARGIN_RANGE};

/// The flags that override a spec file, as a command gives them (`None`: not given). Each
/// command provides those it has: `design` all of them, `chart` the seed and the budget (its
/// `--xi-x-max` and `--zeta` are sweeps, checked value by value with [`xi_x_max_flag`] and
/// [`zeta_flag`]).
#[derive(Debug, Default, Clone, Copy)]
pub struct SpecOverrides<'a> {
    /// The spec file (TOML, section `[spec]`); without it, [`Spec::default`].
    pub spec: Option<&'a Path>,
    /// `--xi-x-max` (rad).
    pub xi_x_max: Option<f64>,
    /// `--zeta` (rad), fixed: it replaces a free range of the spec file.
    pub zeta: Option<f64>,
    /// `--field`, as typed.
    pub field: Option<&'a str>,
    /// `--seed`.
    pub seed: Option<u64>,
    /// `--budget` (objective evaluations of each global search).
    pub budget: Option<usize>,
}

/// The spec: the file's (or the paper's case), then each given flag over it. The file is
/// checked first, then the flags in the order `--xi-x-max`, `--zeta`, `--field`, `--seed`,
/// `--budget`; the first refusal is the error.
pub fn settle_spec(o: &SpecOverrides) -> Result<Spec, InputError> {
    let mut spec = match o.spec {
        Some(path) => load_spec(path).map_err(|e| InputError(e.to_string()))?,
        None => Spec::default(),
    };
    if let Some(x) = o.xi_x_max {
        spec.xi_x_max = xi_x_max_flag(x)?;
    }
    if let Some(z) = o.zeta {
        spec.zeta = zeta_flag(z)?;
        spec.zeta_range = None;
    }
    if let Some(f) = o.field {
        spec.field = FieldKind::parse(f).ok_or_else(|| {
            InputError(format!(
                "--field: '{}' must be {}",
                excerpt(f, 40),
                FieldKind::names()
            ))
        })?;
    }
    if let Some(s) = o.seed {
        spec.seed = s;
    }
    if let Some(b) = o.budget {
        if !budget_admissible(b) {
            return Err(budget_refusal(b));
        }
        spec.budget = b;
    }
    Ok(spec)
}

/// The refusal of `--budget` `b` (as the user wrote it: Python's whole numbers have no bound).
pub fn budget_refusal(b: impl std::fmt::Display) -> InputError {
    InputError(format!("--budget: {b} must be in {}", budget_range()))
}

/// The refusal of a value `v` of `--flag` outside its `range`.
fn out_of_range(flag: &str, v: f64, range: &str) -> InputError {
    InputError(format!(
        "--{flag}: {} is out of range: it must satisfy {range}",
        shown(v)
    ))
}

/// `x` (rad), a value of `--xi-x-max`, if it is an admissible inclination.
pub fn xi_x_max_flag(x: f64) -> Result<f64, InputError> {
    if xi_x_max_admissible(x) {
        Ok(x)
    } else {
        Err(out_of_range("xi-x-max", x, XI_X_MAX_RANGE))
    }
}

/// `z` (rad), a value of `--zeta`, if it is an admissible elevation.
pub fn zeta_flag(z: f64) -> Result<f64, InputError> {
    if zeta_admissible(z) {
        Ok(z)
    } else {
        Err(out_of_range("zeta", z, &zeta_range("zeta")))
    }
}

/// `m`, a value of `--margin` (dimensionless), if it is an admissible singularity margin.
pub fn margin_flag(m: f64) -> Result<f64, InputError> {
    if margin_admissible(m) {
        Ok(m)
    } else {
        Err(out_of_range("margin", m, MARGIN_RANGE))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn refusal(o: SpecOverrides) -> String {
        settle_spec(&o).unwrap_err().0
    }

    #[test]
    fn flags_override_the_paper_case() {
        assert_eq!(
            settle_spec(&SpecOverrides::default()).unwrap(),
            Spec::default()
        );
        let s = settle_spec(&SpecOverrides {
            xi_x_max: Some(0.5),
            zeta: Some(-0.2),
            field: Some("paper"),
            seed: Some(7),
            budget: Some(10),
            ..SpecOverrides::default()
        })
        .unwrap();
        assert_eq!(
            (s.xi_x_max, s.zeta, s.zeta_range, s.field, s.seed, s.budget),
            (0.5, -0.2, None, FieldKind::Paper, 7, 10)
        );
    }

    /// A fixed `--zeta` replaces the spec file's free range; the file's other keys stay.
    #[test]
    fn zeta_flag_fixes_a_free_range() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("s.toml");
        std::fs::write(&path, "[spec]\nzeta_min = -0.2\nzeta_max = 0.3\nseed = 9\n").unwrap();
        let o = SpecOverrides {
            spec: Some(&path),
            ..SpecOverrides::default()
        };
        assert_eq!(settle_spec(&o).unwrap().zeta_range, Some((-0.2, 0.3)));
        let s = settle_spec(&SpecOverrides {
            zeta: Some(0.1),
            ..o
        })
        .unwrap();
        assert_eq!((s.zeta, s.zeta_range, s.seed), (0.1, None, 9));
        // The file is checked before the flags.
        std::fs::write(&path, "[spec]\nbudget = 5\n").unwrap();
        assert!(refusal(SpecOverrides {
            budget: Some(3),
            ..o
        })
        .ends_with("s.toml:2: spec.budget: budget = 5 must be in 10..=10000000"));
    }

    #[test]
    fn each_bad_flag_is_refused_by_name() {
        let d = SpecOverrides::default;
        for (o, want) in [
            (
                SpecOverrides {
                    budget: Some(9),
                    ..d()
                },
                "--budget: 9 must be in 10..=10000000",
            ),
            (
                SpecOverrides {
                    budget: Some(10_000_001),
                    ..d()
                },
                "--budget: 10000001 must be in 10..=10000000",
            ),
            (
                SpecOverrides {
                    xi_x_max: Some(2.0),
                    ..d()
                },
                "--xi-x-max: 2 is out of range: it must satisfy 0.001 <= xi_x_max < pi/2",
            ),
            (
                SpecOverrides {
                    xi_x_max: Some(f64::NAN),
                    ..d()
                },
                "--xi-x-max: NaN is out of range: it must satisfy 0.001 <= xi_x_max < pi/2",
            ),
            (
                SpecOverrides {
                    zeta: Some(f64::INFINITY),
                    ..d()
                },
                "--zeta: inf is out of range: it must satisfy |zeta| < pi/2",
            ),
            (
                SpecOverrides {
                    field: Some("Surface"),
                    ..d()
                },
                "--field: 'Surface' must be 'surface', 'torsion' or 'paper'",
            ),
            // One line, however long or broken the value.
            (
                SpecOverrides {
                    field: Some(&"a\nb".repeat(30)),
                    ..d()
                },
                &format!(
                    "--field: '{}…' must be 'surface', 'torsion' or 'paper'",
                    "a\\nb".repeat(13) + "a"
                ),
            ),
            // The first bad flag in the order of `settle_spec` is the one named.
            (
                SpecOverrides {
                    zeta: Some(2.0),
                    field: Some("x"),
                    budget: Some(1),
                    ..d()
                },
                "--zeta: 2 is out of range: it must satisfy |zeta| < pi/2",
            ),
        ] {
            assert_eq!(refusal(o), want);
        }
    }

    #[test]
    fn sweep_values_are_refused_like_overrides() {
        assert_eq!(xi_x_max_flag(0.001).unwrap(), 0.001);
        assert_eq!(
            xi_x_max_flag(5e-324).unwrap_err().0,
            "--xi-x-max: 5e-324 is out of range: it must satisfy 0.001 <= xi_x_max < pi/2"
        );
        assert_eq!(zeta_flag(-1.5).unwrap(), -1.5);
        assert_eq!(
            zeta_flag(-1.6).unwrap_err().0,
            "--zeta: -1.6 is out of range: it must satisfy |zeta| < pi/2"
        );
        assert_eq!(margin_flag(0.0).unwrap(), 0.0);
        assert_eq!(
            margin_flag(1e20).unwrap_err().0,
            "--margin: 1e20 is out of range: it must satisfy 0 <= margin < 1"
        );
    }
}
