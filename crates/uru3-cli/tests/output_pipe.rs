//! Every command that prints stops cleanly when its reader goes away (`uru3 … | head -1`):
//! stdout is a pipe whose reading end is closed before the command starts, so its first write
//! fails with EPIPE; the command must exit with status 0 (the reader has what it wanted), not
//! panic (status 101).

mod common;
#[path = "output_util.rs"]
mod output_util;

use output_util::{closed_pipe, run_within, uru3, TINY};
use std::time::Duration;

const LIMIT: Duration = Duration::from_secs(120);

/// Run `args` with a closed stdout (in `dir`), expect exit status 0 and no panic.
fn quits_cleanly(dir: &std::path::Path, args: &[&str]) {
    quits_with(dir, args, 0);
}

/// Run `args` with a closed stdout (in `dir`), expect exit status `code` and no panic.
fn quits_with(dir: &std::path::Path, args: &[&str], code: i32) {
    let mut c = uru3();
    c.args(args).current_dir(dir).stdout(closed_pipe());
    let o = run_within(&mut c, LIMIT, true);
    let e = common::stderr(&o);
    assert!(!e.contains("panicked"), "{args:?}: {e}");
    assert_eq!(o.status.code(), Some(code), "{args:?}: {e}");
}

/// The reference design file `d.toml` and a pose file `p.csv` in `dir`; the design's path.
fn reference(dir: &std::path::Path) -> String {
    common::write(dir, "p.csv", "xi_z,xi_x,phi\n0,0.3,0\n1,0.2,0.1\n");
    common::write(dir, "d.toml", common::REFERENCE)
        .to_string_lossy()
        .into_owned()
}

#[test]
fn design_with_a_closed_stdout_still_writes_its_set() {
    let tmp = tempfile::tempdir().unwrap();
    let mut args = vec!["design", "--out", "o"];
    args.extend(TINY);
    quits_cleanly(tmp.path(), &args);
    let mut files: Vec<_> = std::fs::read_dir(tmp.path().join("o"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    files.sort();
    assert_eq!(
        files,
        [
            ".uru3-set.json",
            "design.toml",
            "report.html",
            "summary.json"
        ]
    );
    // The tiny design (the paper's field form) misses a margin: --strict still says so.
    args.push("--strict");
    quits_with(tmp.path(), &args, 1);
}

/// Each command line quits cleanly; `D` stands for the reference design file, `p.csv` is a
/// pose file beside it.
fn each_quits_cleanly(commands: &[&[&str]]) {
    let tmp = tempfile::tempdir().unwrap();
    let d = reference(tmp.path());
    for args in commands {
        let args: Vec<&str> = args
            .iter()
            .map(|&a| if a == "D" { d.as_str() } else { a })
            .collect();
        quits_cleanly(tmp.path(), &args);
    }
}

#[test]
fn bench_with_a_closed_stdout() {
    each_quits_cleanly(&[&["bench", "--design", "D", "--poses", "p.csv"]]);
}

#[test]
fn help_with_a_closed_stdout() {
    each_quits_cleanly(&[&["--help"], &["design", "--help"]]);
}

#[test]
fn eval_with_a_closed_stdout() {
    each_quits_cleanly(&[
        &["eval", "--design", "D", "--pose", "0,0.3,0"],
        &["eval", "--design", "D", "--pose", "0,0.3,0", "--json"],
        &["eval", "--design", "D", "--poses", "p.csv"],
    ]);
}

#[test]
fn tolerance_with_a_closed_stdout() {
    let pose = [
        "tolerance",
        "--design",
        "D",
        "--pose",
        "0,0.3,0",
        "--samples",
        "50",
    ];
    each_quits_cleanly(&[&pose, &[&pose[..], &["--json"]].concat()]);
}

#[test]
fn fk_with_a_closed_stdout() {
    each_quits_cleanly(&[
        &["fk", "--design", "D", "--theta", "0.1,0.2,0.3"],
        &["fk", "--design", "D", "--theta", "0.1,0.2,0.3", "--json"],
    ]);
}

#[test]
fn serve_with_a_closed_stdout() {
    // It cannot tell anyone its address, so it stops at once.
    each_quits_cleanly(&[&["serve", "--design", "D", "--port", "0"]]);
}

#[test]
fn chart_with_a_closed_stdout() {
    let tmp = tempfile::tempdir().unwrap();
    let spec = common::write(tmp.path(), "s.toml", "[spec]\nfield = \"paper\"\n");
    let spec = spec.to_string_lossy().into_owned();
    quits_cleanly(
        tmp.path(),
        &[
            "chart",
            "--xi-x-max",
            "0.1",
            "--zeta",
            "0",
            "--budget",
            "10",
            "--quiet",
            "--spec",
            &spec,
            "--out",
            "c",
        ],
    );
}
