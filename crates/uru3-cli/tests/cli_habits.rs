//! The habits of the command line a new user trips over. A mistyped
//! subcommand or flag is answered with clap's "did you mean" tip on the one line of the refusal
//! (status 2); `uru3 --help` names every chart the `chart` subcommand draws.

mod common;

use common::{assert_bad_input, stderr, uru3};
use proptest::prelude::*;

/// The subcommands long enough for a one-letter slip to stay closest to its own name.
const SUBCOMMANDS: [&str; 9] = [
    "eval",
    "design",
    "chart",
    "bench",
    "tolerance",
    "serve",
    "export",
    "prototype",
    "calibrate",
];

/// Flags of `uru3 design`, none a slip away from another.
const DESIGN_FLAGS: [&str; 7] = [
    "spec", "field", "xi-x-max", "zeta", "seed", "budget", "strict",
];

/// `name` with one slip: the letter at `at` doubled or swapped with the next one (`kind`).
fn slip(name: &str, at: usize, kind: bool) -> String {
    let mut c: Vec<char> = name.chars().collect();
    let at = at % (c.len() - 1);
    if kind && c[at] != c[at + 1] {
        c.swap(at, at + 1);
    } else {
        c.insert(at, c[at]);
    }
    c.into_iter().collect()
}

#[test]
fn the_issues_examples_get_their_tip() {
    let o = uru3(&["desgin"]);
    assert_bad_input(&o, "unrecognized subcommand 'desgin'");
    assert_bad_input(&o, "tip: a similar subcommand exists: 'design'");
    let o = uru3(&["design", "--seeed", "1"]);
    assert_bad_input(&o, "unexpected argument '--seeed'");
    assert_bad_input(&o, "tip: a similar argument exists: '--seed'");
    // No usage paragraph, no --help hint: the one line only.
    assert!(!stderr(&o).contains("Usage:"), "{}", stderr(&o));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Every subcommand with one slip is refused with status 2 on one line naming the
    /// subcommand meant.
    #[test]
    fn a_mistyped_subcommand_names_the_one_meant(i in 0..SUBCOMMANDS.len(), at in 0usize..16, kind: bool) {
        let typed = slip(SUBCOMMANDS[i], at, kind);
        let o = uru3(&[&typed]);
        assert_bad_input(&o, &format!("unrecognized subcommand '{typed}'"));
        assert_bad_input(&o, &format!("'{}'", SUBCOMMANDS[i]));
        prop_assert!(stderr(&o).contains("tip: a similar subcommand exists") || stderr(&o).contains("tip: some similar subcommands exist"), "{}", stderr(&o));
    }

    /// Every flag of `uru3 design` with one slip is refused with status 2 on one line naming
    /// the flag meant, before anything is computed.
    #[test]
    fn a_mistyped_flag_names_the_one_meant(i in 0..DESIGN_FLAGS.len(), at in 0usize..16, kind: bool) {
        let typed = format!("--{}", slip(DESIGN_FLAGS[i], at, kind));
        let o = uru3(&["design", &typed, "1"]);
        assert_bad_input(&o, &format!("unexpected argument '{typed}'"));
        assert_bad_input(&o, &format!("tip: a similar argument exists: '--{}'", DESIGN_FLAGS[i]));
    }
}

/// `uru3 --help` names every chart of `uru3 chart` (it left out `margin`), and so does
/// `uru3 chart --help`'s summary.
#[test]
fn the_help_names_every_chart() {
    for args in [&["--help"][..], &["help"], &["chart", "--help"]] {
        let o = uru3(args);
        assert!(o.status.success(), "{}", stderr(&o));
        let text = String::from_utf8_lossy(&o.stdout);
        let line = text
            .lines()
            .find(|l| l.contains("Design charts"))
            .unwrap_or_else(|| panic!("no chart summary in {args:?}: {text}"));
        for chart in ["fig8", "fig9", "reach", "margin", "merge"] {
            assert!(line.contains(chart), "{args:?}: '{chart}' not in: {line}");
        }
    }
}
