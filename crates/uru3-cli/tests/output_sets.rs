//! `uru3 design --out DIR` writes its files as one set: a reader sees the complete old set or
//! the complete new set, never a mix, whatever step the run is killed at; `--out` is checked
//! before the design runs; leftovers of killed runs are removed, never read as results.

mod common;
#[path = "output_util.rs"]
mod output_util;

use output_util::{run_within, snapshot, uru3, TINY};
use std::path::Path;
use std::process::Output;
use std::time::{Duration, Instant};

const LIMIT: Duration = Duration::from_secs(120);

fn design(out: &Path, seed: &str, fault: Option<usize>) -> Output {
    let mut c = uru3();
    c.arg("design")
        .args(TINY)
        .args(["--seed", seed, "--out"])
        .arg(out);
    if let Some(n) = fault {
        c.env("URU3_FAULT_AFTER_WRITES", n.to_string());
    }
    run_within(&mut c, LIMIT, false)
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// The files of a set of `uru3 design` (without an alternative), in name order.
const SET: [&str; 4] = [
    ".uru3-set.json",
    "design.toml",
    "report.html",
    "summary.json",
];

/// A complete set of the run with `seed`: exactly the three files and the marker listing them,
/// the design file equal to the first run's, the summary whole JSON of that seed, the report
/// whole.
fn is_complete_set(set: &[(String, Vec<u8>)], design_toml: &[u8], seed: u64) -> bool {
    let files: Vec<&str> = set.iter().map(|(n, _)| n.as_str()).collect();
    if files != SET {
        return false;
    }
    let marker: Option<serde_json::Value> = serde_json::from_slice(&set[0].1).ok();
    let summary: Option<serde_json::Value> = serde_json::from_slice(&set[3].1).ok();
    marker.is_some_and(|m| {
        m["written_by"] == "uru3"
            && m["set"] == "design"
            && m["files"] == serde_json::json!(["design.toml", "summary.json", "report.html"])
    }) && set[1].1 == design_toml
        && set[2].1.ends_with(b"</html>\n")
        && summary.is_some_and(|s| s["spec"]["seed"] == seed)
}

#[test]
fn a_run_killed_at_any_step_leaves_the_old_set_or_the_new_one() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("o");
    // The old set; every later run has the same seed, so the same design file to the last
    // digit, and a different summary (its run time), so old and new sets differ.
    let o = design(&out, "1", None);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let new_design = std::fs::read(out.join("design.toml")).unwrap();
    assert!(is_complete_set(&snapshot(&out), &new_design, 1));
    let (mut kept_old, mut got_new, mut steps) = (0, 0, 0);
    for n in 1..=60 {
        let before = snapshot(&out);
        let o = design(&out, "1", Some(n));
        if o.status.success() {
            // The hook was never reached: n is past the last step.
            steps = n - 1;
            break;
        }
        let e = common::stderr(&o);
        assert_eq!(o.status.code(), None, "step {n}: not killed: {e}");
        assert!(e.contains("test hook") && !e.contains("panicked"), "{e}");
        let after = snapshot(&out);
        if after == before {
            kept_old += 1;
        } else {
            assert!(
                is_complete_set(&after, &new_design, 1),
                "killed after step {n}: {out:?} holds neither the old set nor the new one: {:?}",
                after.iter().map(|(n, _)| n).collect::<Vec<_>>()
            );
            got_new += 1;
        }
        // Nothing else beside the folder but hidden leftovers of the killed run, which the
        // next run removes (the test clears them so that every run counts the same steps).
        for name in names(tmp.path()) {
            if name != "o" {
                assert!(name.starts_with(".o.uru3-"), "stray {name}");
                std::fs::remove_dir_all(tmp.path().join(name)).unwrap();
            }
        }
        // Files of a killed run never land in the set under a temporary name.
        assert!(names(&out).iter().all(|n| !n.ends_with(".tmp")));
    }
    // Staging folder; three files and the marker created, written, fsynced; folder fsync;
    // exchange; removal of the old set; parent fsync.
    assert_eq!(steps, 17, "file-system steps counted");
    assert!(kept_old > 0 && got_new > 0, "old {kept_old}, new {got_new}");
    // The run that is not killed succeeds and leaves nothing beside its set.
    assert!(is_complete_set(&snapshot(&out), &new_design, 1));
    assert_eq!(names(tmp.path()), ["o"]);
}

#[test]
fn leftovers_of_killed_runs_are_removed_and_never_read() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("o");
    // A staging folder of a process that cannot exist (above every pid_max), holding a
    // plausible but foreign set, and a set-aside old folder.
    for leftover in [".o.uru3-staging-4000000000", ".o.uru3-old-4000000001"] {
        let d = tmp.path().join(leftover);
        std::fs::create_dir_all(d.join("alternative")).unwrap();
        std::fs::write(d.join("summary.json"), "{\"foreign\": true}\n").unwrap();
    }
    let o = design(&out, "1", None);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert_eq!(names(tmp.path()), ["o"]);
    assert_eq!(names(&out), SET);
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert!(s.get("foreign").is_none() && s["spec"]["seed"] == 1);
}

/// `--out` that cannot take the set: exit 2 with one line naming `--out`, before the design
/// runs (the default spec takes tens of seconds; the check must answer at once), and nothing
/// written or removed.
fn refused_at_once(out: &Path, want: &str) {
    let t0 = Instant::now();
    let mut c = uru3();
    c.args(["design", "--quiet", "--out"]).arg(out);
    let o = run_within(&mut c, LIMIT, false);
    common::assert_bad_input(&o, want);
    assert!(
        common::stderr(&o).contains("--out"),
        "{}",
        common::stderr(&o)
    );
    assert!(
        t0.elapsed() < Duration::from_secs(10),
        "refused only after {:?}",
        t0.elapsed()
    );
}

#[test]
fn an_out_that_cannot_take_the_set_is_refused_before_the_design_runs() {
    let tmp = tempfile::tempdir().unwrap();
    // A file in the way.
    let file = common::write(tmp.path(), "file", "mine\n");
    refused_at_once(&file, "a file is in the way");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "mine\n");
    // A missing parent.
    refused_at_once(&tmp.path().join("missing/o"), "does not exist");
    assert!(!tmp.path().join("missing").exists());
    // A read-only parent (a read-only file system even for root).
    refused_at_once(Path::new("/proc/uru3-out"), "cannot write in /proc");
    // An existing folder that cannot be written.
    refused_at_once(Path::new("/proc"), "not a uru3 design folder");
    // A folder of unrelated files is never replaced.
    let mine = tmp.path().join("mine");
    std::fs::create_dir(&mine).unwrap();
    common::write(&mine, "notes.txt", "keep me\n");
    refused_at_once(&mine, "not a uru3 design folder");
    assert_eq!(names(&mine), ["notes.txt"]);
    assert_eq!(names(tmp.path()), ["file", "mine"]);
}

#[test]
fn the_default_out_creates_its_parent_and_an_existing_set_is_replaced_whole() {
    let tmp = tempfile::tempdir().unwrap();
    let mut c = uru3();
    c.arg("design").args(TINY).current_dir(tmp.path());
    let o = run_within(&mut c, LIMIT, false);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let out = tmp.path().join("out/design");
    assert_eq!(names(&out), SET);
    // A set uru3 wrote is replaced whole.
    let o = design(&out, "1", None);
    assert!(o.status.success(), "{}", common::stderr(&o));
    assert_eq!(names(&out), SET);
    assert_eq!(names(&tmp.path().join("out")), ["design"]);
    // A file a user added to it makes it no longer provably uru3's: refused, and kept.
    common::write(&out, "added.txt", "x");
    let before = snapshot(&out);
    refused_at_once(&out, "it holds what uru3 did not write: added.txt");
    assert_eq!(snapshot(&out), before);
}

/// The folder of the report: a file named summary.json does not make a folder uru3's.
#[test]
fn a_users_folder_with_a_summary_json_is_refused_and_kept() {
    let tmp = tempfile::tempdir().unwrap();
    let proj = tmp.path().join("proj");
    std::fs::create_dir_all(proj.join("src")).unwrap();
    common::write(&proj, "summary.json", "{}\n");
    common::write(&proj, "thesis.tex", "precious\n");
    common::write(&proj.join("src"), "main.c", "code\n");
    let before = snapshot(&proj);
    refused_at_once(
        &proj,
        "not a uru3 design folder: it has no uru3 marker .uru3-set.json (folders written by uru3 before it wrote markers have none); it holds src/, summary.json, thesis.tex",
    );
    assert_eq!(snapshot(&proj), before);
    assert_eq!(names(&proj), ["src", "summary.json", "thesis.tex"]);
}

/// A set as a uru3 that wrote no marker left it: refused, saying why, and kept.
#[test]
fn a_set_without_the_marker_is_refused_and_kept() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("o");
    let o = design(&out, "1", None);
    assert!(o.status.success(), "{}", common::stderr(&o));
    std::fs::remove_file(out.join(".uru3-set.json")).unwrap();
    let before = snapshot(&out);
    refused_at_once(
        &out,
        "folders written by uru3 before it wrote markers have none); it holds design.toml, report.html, summary.json",
    );
    assert_eq!(snapshot(&out), before);
}

/// A read-only folder, empty or a set uru3 wrote, is refused rather than swapped for a
/// writable one (root included, whom its mode does not stop).
#[test]
fn a_read_only_folder_is_refused_and_kept() {
    use std::os::unix::fs::PermissionsExt;
    let tmp = tempfile::tempdir().unwrap();
    let empty = tmp.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let set = tmp.path().join("set");
    let o = design(&set, "1", None);
    assert!(o.status.success(), "{}", common::stderr(&o));
    for dir in [&empty, &set] {
        let before = snapshot(dir);
        std::fs::set_permissions(dir, std::fs::Permissions::from_mode(0o555)).unwrap();
        refused_at_once(dir, "the folder is read-only; refusing to replace it");
        let mode = std::fs::metadata(dir).unwrap().permissions().mode();
        assert_eq!(mode & 0o777, 0o555);
        assert_eq!(snapshot(dir), before);
        std::fs::set_permissions(dir, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    assert_eq!(names(tmp.path()), ["empty", "set"]);
}
