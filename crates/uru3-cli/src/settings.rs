//! Settings: what the parsed command line means, validated. `args.rs` (clap) owns the syntax;
//! this module turns the parsed flags and the spec file into the one validated [`Spec`] of
//! `uru3 design` and `uru3 chart` ([`settle_spec`]), states each command-line rule's refusal
//! once (`--xi-x-max`, `--zeta`, `--margin`, `--field`, `--budget`), and decides whether
//! progress is drawn. The overrides and their refusals are in the library part
//! (`uru3_answers::io::spec_overrides`), shared with the Python package. The rules themselves are the library's (`uru3::io::spec_file`,
//! `uru3::io::design_file::xi_x_max_admissible`, `FieldKind::parse`), shared with the files.

use crate::args::{ChartArgs, DesignArgs};
use indicatif::ProgressDrawTarget;
use std::io::IsTerminal;
pub use uru3_answers::io::spec_overrides::{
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
