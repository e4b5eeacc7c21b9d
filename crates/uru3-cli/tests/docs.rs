//! The README's lists of output columns are the columns the tool writes: each list is read out
//! of the README's text and compared with the header of a real run, so a column added to a
//! table without its documentation (or a documented column that is gone) fails here.

use std::path::Path;
use std::process::Command;

const README: &str = include_str!("../../../README.md");

/// The comma-separated names inside the first backtick span that follows `anchor` in the
/// README, line breaks and spaces removed.
fn listed_after(anchor: &str) -> Vec<String> {
    let at = README
        .find(anchor)
        .unwrap_or_else(|| panic!("README no longer contains {anchor:?}"));
    let rest = &README[at + anchor.len()..];
    let open = rest.find('`').expect("a backtick span after the anchor") + 1;
    let close = open + rest[open..].find('`').expect("the span's closing backtick");
    rest[open..close]
        .split(',')
        .map(|s| s.split_whitespace().collect::<String>())
        .collect()
}

fn header_of(text: &str) -> Vec<String> {
    text.lines()
        .next()
        .expect("a header line")
        .split(',')
        .map(str::to_string)
        .collect()
}

fn uru3(dir: &Path, args: &[&str]) -> std::process::Output {
    let o = Command::new(env!("CARGO_BIN_EXE_uru3"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("run uru3");
    assert!(
        o.status.success(),
        "uru3 {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn examples() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples")
}

#[test]
fn readme_lists_the_columns_of_eval_poses() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("p.csv"), "xi_z,xi_x,phi\n0.3,0.5,0.9\n").unwrap();
    let design = examples().join("reference.toml");
    let o = uru3(
        dir.path(),
        &[
            "eval",
            "--design",
            design.to_str().unwrap(),
            "--poses",
            "p.csv",
        ],
    );
    assert_eq!(
        listed_after("with the columns"),
        header_of(&String::from_utf8_lossy(&o.stdout))
    );
}

#[test]
fn readme_lists_the_columns_of_chart_csv() {
    let dir = tempfile::tempdir().unwrap();
    uru3(
        dir.path(),
        &[
            "chart",
            "--quiet",
            "--out",
            "c",
            "--xi-x-max",
            "0.2",
            "--zeta",
            "0",
            "--budget",
            "10",
        ],
    );
    let table = std::fs::read_to_string(dir.path().join("c/chart.csv")).unwrap();
    let header: Vec<String> = header_of(
        table
            .lines()
            .find(|l| !l.starts_with('#'))
            .expect("a header line"),
    );
    assert_eq!(listed_after("tabulated in `DIR/chart.csv` ("), header);
}
