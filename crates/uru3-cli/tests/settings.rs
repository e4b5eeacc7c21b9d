//! The settings of `uru3 design` and `uru3 chart` (`src/settings.rs`): each bad flag or spec
//! key is refused with status 2 and one line, and a rule the two commands share is refused by
//! both in the same words. Nothing is computed: every case fails before the design search.

use std::path::Path;
use std::process::Command;

/// Run `uru3 ARGS` in `dir`; its status and stderr.
fn uru3(dir: &Path, args: &[&str]) -> (Option<i32>, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_uru3"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("run uru3");
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// `args` given to `design` and to `chart` (with an output folder): both refuse them with
/// `error: WANT`, one line.
fn both_refuse(dir: &Path, args: &[&str], want: &str) {
    let design = [&["design", "--quiet", "--out", "d"], args].concat();
    let chart = [&["chart", "--quiet", "--out", "c"], args].concat();
    for cmd in [&design[..], &chart[..]] {
        assert_eq!(
            uru3(dir, cmd),
            (Some(2), format!("error: {want}\n")),
            "{cmd:?}"
        );
    }
    assert!(
        !dir.join("d").exists() && !dir.join("c").exists(),
        "nothing written"
    );
}

#[test]
fn shared_rules_are_refused_alike() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cases: &[(&[&str], &str)] = &[
        (&["--budget", "9"], "--budget: 9 must be in 10..=10000000"),
        (
            &["--budget", "10000001"],
            "--budget: 10000001 must be in 10..=10000000",
        ),
        (
            &["--budget", "-1"],
            "invalid value '-1' for '--budget <BUDGET>': invalid digit found in string",
        ),
        (
            &["--seed", "-1"],
            "invalid value '-1' for '--seed <SEED>': invalid digit found in string",
        ),
        (
            &["--xi-x-max", "2"],
            "--xi-x-max: 2 is out of range: it must satisfy 0.001 <= xi_x_max < pi/2",
        ),
        (
            &["--xi-x-max", "-1"],
            "--xi-x-max: -1 is out of range: it must satisfy 0.001 <= xi_x_max < pi/2",
        ),
        (
            &["--zeta", "-2"],
            "--zeta: -2 is out of range: it must satisfy |zeta| < pi/2",
        ),
    ];
    for (args, want) in cases {
        both_refuse(d, args, want);
    }
    // The spec file is read before the flags and refused at its line.
    for (key, want) in [
        ("budget = 5", "budget = 5 must be in 10..=10000000"),
        (
            "field = \"spiral\"",
            "field = 'spiral' must be 'surface', 'torsion' or 'paper'",
        ),
        (
            "margin_limb = 1",
            "margin_limb = 1 is out of range: it must satisfy 0 <= margin < 1",
        ),
        (
            "zeta_min = -2\nzeta_max = 0",
            "zeta_min = -2 is out of range: it must satisfy |zeta_min| < pi/2",
        ),
    ] {
        std::fs::write(d.join("s.toml"), format!("[spec]\n{key}\n")).unwrap();
        let field = key.split(' ').next().unwrap();
        both_refuse(
            d,
            &["--spec", "s.toml", "--budget", "5"],
            &format!("s.toml:2: spec.{field}: {want}"),
        );
    }
}

#[test]
fn command_flags_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let field = |v: &str| uru3(d, &["design", "--quiet", "--out", "d", "--field", v]);
    assert_eq!(
        field("Surface"),
        (
            Some(2),
            "error: --field: 'Surface' must be 'surface', 'torsion' or 'paper'\n".into()
        )
    );
    // A long or broken value is cut and escaped to one line.
    let (code, e) = field(&"x\n".repeat(100));
    assert_eq!(code, Some(2));
    assert_eq!(
        e,
        format!(
            "error: --field: '{}…' must be 'surface', 'torsion' or 'paper'\n",
            "x\\n".repeat(20)
        )
    );
    let margin = |v: &str| {
        uru3(
            d,
            &["chart", "margin", "--quiet", "--out", "c", "--margin", v],
        )
    };
    for (v, shown) in [
        ("1", "1"),
        ("0.5,1e20", "1e20"),
        ("-0.5", "-0.5"),
        ("0.1:2:0.5", "1.1"),
    ] {
        assert_eq!(
            margin(v),
            (
                Some(2),
                format!(
                    "error: --margin: {shown} is out of range: it must satisfy 0 <= margin < 1\n"
                )
            ),
            "{v}"
        );
    }
    assert_eq!(
        uru3(
            d,
            &["chart", "margin", "--quiet", "--out", "c", "--zeta", "1.6"]
        ),
        (
            Some(2),
            "error: --zeta: 1.6 is out of range: it must satisfy |zeta| < pi/2\n".into()
        )
    );
    // A value of the spec file's [chart] sweep is refused at its line and key.
    for (key, flag, want) in [
        (
            "xi_x_max = \"0.5,2\"",
            "xi-x-max",
            "2 is out of range: it must satisfy 0.001 <= xi_x_max < pi/2",
        ),
        (
            "zeta = \"-2:0:1\"",
            "zeta",
            "-2 is out of range: it must satisfy |zeta| < pi/2",
        ),
    ] {
        std::fs::write(
            d.join("s.toml"),
            format!("[spec]\nseed = 2\n[chart]\n{key}\n"),
        )
        .unwrap();
        let field = key.split(' ').next().unwrap();
        assert_eq!(
            uru3(d, &["chart", "--quiet", "--out", "c", "--spec", "s.toml"]),
            (
                Some(2),
                format!("error: s.toml:4: chart.{field}: --{flag}: {want}\n")
            ),
            "{key}"
        );
    }
    assert!(!d.join("c").exists());
    assert_eq!(
        uru3(d, &["chart", "reach", "--quiet", "--out", "c", "--xi-x-max", "1"]),
        (
            Some(2),
            "error: --xi-x-max: the chart searches every inclination up to 1.5 rad itself; drop the flag (without a preset, --xi-x-max and --zeta give any sweep)\n".into()
        )
    );
}
