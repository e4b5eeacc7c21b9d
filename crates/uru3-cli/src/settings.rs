//! Settings: what the parsed command line means, validated. `args.rs` (clap) owns the syntax;
//! this module turns the parsed flags and the spec file into the one validated [`Spec`] of
//! `uru3 design` and `uru3 chart` ([`settle_spec`]), states each command-line rule's refusal
//! once (`--xi-x-max`, `--zeta`, `--margin`, `--field`, `--budget`), and decides whether
//! progress is drawn. The overrides and their refusals are in the library part
//! (`uru3_cli::io::spec_overrides`), shared with the Python package. The rules themselves are the library's (`uru3::io::spec_file`,
//! `uru3::io::design_file::xi_x_max_admissible`, `FieldKind::parse`), shared with the files.

use crate::args::{ChartArgs, DesignArgs};
use crate::input::{parse_number, InputError};
use indicatif::ProgressDrawTarget;
use std::io::IsTerminal;
use std::ops::RangeInclusive;
use uru3::io::toml_text::excerpt;
use uru3::model::mechanism::shown;
pub use uru3_cli::io::spec_overrides::{
    margin_flag, settle_spec, xi_x_max_flag, zeta_flag, SpecOverrides,
};

impl<'a> From<&'a DesignArgs> for SpecOverrides<'a> {
    fn from(a: &'a DesignArgs) -> Self {
        Self {
            spec: a.spec.as_deref(),
            xi_x_max: a.xi_x_max,
            zeta: a.zeta,
            field: a.field.as_deref(),
            seed: a.seed,
            budget: a.budget,
        }
    }
}

impl<'a> From<&'a ChartArgs> for SpecOverrides<'a> {
    fn from(a: &'a ChartArgs) -> Self {
        Self {
            spec: a.spec.as_deref(),
            seed: a.seed,
            budget: a.budget,
            ..Self::default()
        }
    }
}

/// `--seed S`: a whole number from 0 to 2^64 − 1; `default` when absent.
pub fn seed_flag(text: Option<&str>, default: u64) -> Result<u64, InputError> {
    let Some(t) = text else {
        return Ok(default);
    };
    t.trim().parse::<u64>().map_err(|_| {
        InputError(format!(
            "--seed: expected a whole number from 0 to {}, got '{}'",
            u64::MAX,
            excerpt(t, 40)
        ))
    })
}

/// `FLAG N`: a whole number in `range` (what it counts named by `what`); `default` when absent.
pub fn count_flag(
    flag: &str,
    text: Option<&str>,
    default: usize,
    range: RangeInclusive<usize>,
    what: &str,
) -> Result<usize, InputError> {
    let Some(t) = text else {
        return Ok(default);
    };
    match t.trim().parse::<usize>() {
        Ok(n) if range.contains(&n) => Ok(n),
        _ => Err(InputError(format!(
            "{flag}: expected a whole number of {what} from {} to {}, got '{}'",
            range.start(),
            range.end(),
            excerpt(t, 40)
        ))),
    }
}

/// `FLAG X`: a finite number, at least 0 or, with `positive`, above 0 (in `unit`); `default`
/// when absent.
pub fn amount_flag(
    flag: &str,
    text: Option<&str>,
    default: f64,
    unit: &str,
    positive: bool,
) -> Result<f64, InputError> {
    let Some(t) = text else {
        return Ok(default);
    };
    let x = parse_number(t, &|| flag.to_string())?;
    if x < 0.0 || (positive && x == 0.0) {
        let least = if positive { "above 0" } else { "at least 0" };
        return Err(InputError(format!(
            "{flag}: expected a number {least} ({unit}), got {}",
            shown(x)
        )));
    }
    Ok(x)
}

/// `--sigma-orientation RAD` and `--sigma-marker LEN`, the noise of a measurement (prototype and
/// calibration alike): each at least 0 or, with `positive` (a noise model, which weighs
/// residuals by its inverse), above 0; `defaults` (rad, length unit) when absent.
pub fn sigma_flags(
    orientation: Option<&str>,
    marker: Option<&str>,
    defaults: (f64, f64),
    positive: bool,
) -> Result<(f64, f64), InputError> {
    Ok((
        amount_flag(
            "--sigma-orientation",
            orientation,
            defaults.0,
            "rad",
            positive,
        )?,
        amount_flag(
            "--sigma-marker",
            marker,
            defaults.1,
            "the design's length unit",
            positive,
        )?,
    ))
}

/// Where progress bars draw: stderr when it is a terminal, nowhere with `--quiet` or when
/// stderr is a file or a pipe.
pub fn progress_target(quiet: bool) -> ProgressDrawTarget {
    if quiet || !std::io::stderr().is_terminal() {
        ProgressDrawTarget::hidden()
    } else {
        ProgressDrawTarget::stderr()
    }
}

#[cfg(test)]
mod tests {
    use uru3::io::spec_file::BUDGET_RANGE;
    use uru3::model::field::FieldKind;

    /// The --help text states the budget rule and the field names as the library has them.
    #[test]
    fn help_states_the_rules() {
        use clap::CommandFactory;
        let cli = crate::args::Cli::command();
        let design = cli.find_subcommand("design").unwrap();
        let arg = |id: &str| design.get_arguments().find(|a| a.get_id() == id).unwrap();
        let help = arg("budget").get_help().unwrap().to_string();
        let (lo, hi) = (BUDGET_RANGE.start(), BUDGET_RANGE.end());
        assert!(help.ends_with(&format!("({lo} ..= {hi})")), "{help}");
        let names = FieldKind::ALL.map(FieldKind::as_str).join("|");
        assert_eq!(arg("field").get_value_names().unwrap(), [names.as_str()]);
    }
}
