//! `bench/compare.py` end to end with the standard library only (no NumPy, numba or cargo
//! needed): it writes the fixed-seed poses, runs `uru3 bench` in interleaved rounds, prints the
//! table and the checksum verdict, writes the raw JSON, and fails (status 1) when the checksums
//! disagree or a run fails.

mod common;

use std::path::Path;
use std::process::{Command, Output};

/// `python3 bench/compare.py` with the flags that keep it small and self-contained, `uru3` as
/// the binaries given, writing its poses and JSON under `dir`.
fn compare(dir: &Path, binaries: &[String]) -> Output {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../bench/compare.py");
    let mut c = Command::new("python3");
    c.arg(script).args([
        "--n",
        "300",
        "--rounds",
        "2",
        "--repeat",
        "2",
        "--no-numpy",
        "--no-peak",
        "--idle-wait",
        "0",
        "--peer",
    ]);
    c.arg(dir.join("no-peer.py"))
        .arg("--poses")
        .arg(dir.join("p.csv"))
        .arg("--json-out")
        .arg(dir.join("c.json"));
    for b in binaries {
        c.arg("--uru3").arg(b);
    }
    c.output().expect("python3 runs")
}

/// Whether `python3` runs here. Without it the tests print a SKIPPED line and pass, unless
/// `URU3_REQUIRE_PYTHON` is set (as `.ci/run` does, after installing it): then they fail.
fn python3_present() -> bool {
    let present = Command::new("python3").arg("--version").output().is_ok();
    if !present {
        assert!(
            std::env::var_os("URU3_REQUIRE_PYTHON").is_none(),
            "python3 not found and URU3_REQUIRE_PYTHON is set"
        );
        eprintln!("SKIPPED bench/compare.py test: python3 not found");
    }
    present
}

/// An executable shell script `dir/name` with `body`.
fn script(dir: &Path, name: &str, body: &str) -> String {
    let p = common::write(dir, name, &format!("#!/bin/sh\n{body}\n"));
    let mut perm = std::fs::metadata(&p).unwrap().permissions();
    std::os::unix::fs::PermissionsExt::set_mode(&mut perm, 0o755);
    std::fs::set_permissions(&p, perm).unwrap();
    p.to_string_lossy().into_owned()
}

#[test]
fn compare_runs_uru3_in_rounds_and_checks_the_checksums() {
    if !python3_present() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_uru3");
    let o = compare(dir.path(), &[format!("a={bin}"), format!("b={bin}")]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{out}\n{}", common::stderr(&o));
    // The poses: the header and 300 rows of six decimals.
    let poses = std::fs::read_to_string(dir.path().join("p.csv")).unwrap();
    assert_eq!(poses.lines().count(), 301);
    assert!(poses.starts_with("xi_z,xi_x,phi\n"));
    for needle in [
        "NumPy: skipped (--no-numpy)",
        "numba: skipped (no peer at",
        "| uru3 a |",
        "| uru3 b |",
        "÷ numpy",
        "checksums agree",
        "idle check: ",
        "CPU: ",
    ] {
        assert!(out.contains(needle), "'{needle}' not in:\n{out}");
    }
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("c.json")).unwrap()).unwrap();
    let runs = v["runs"].as_array().unwrap();
    // 2 rounds × 2 binaries × 1 and 2 threads, interleaved: round 2 starts one later.
    assert_eq!(runs.len(), 8);
    assert_eq!(runs[0]["name"], "uru3 a");
    assert_eq!(runs[4]["threads"], 2);
    assert_eq!(runs[4]["round"], 2);
    for r in runs {
        assert!(r["poses_per_second"].as_f64().unwrap() > 0.0, "{r}");
        assert!(
            r["foreign_cores"].as_f64().is_some_and(f64::is_finite),
            "{r}"
        );
        assert_eq!(r["result"]["poses"], 300);
        assert_eq!(r["result"]["repeat"], 2);
    }
    assert_eq!(v["medians"].as_array().unwrap().len(), 4);
}

#[test]
fn compare_fails_on_a_disagreeing_checksum_or_a_failed_run() {
    if !python3_present() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_uru3");
    let wrong = script(
        dir.path(),
        "wrong",
        r#"echo '{"poses": 300, "ok": 300, "seconds": 1.0, "poses_per_second": 300, "checksum": 1.0}'"#,
    );
    let o = compare(dir.path(), &[format!("a={bin}"), format!("wrong={wrong}")]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1), "{out}");
    assert!(out.contains("checksums DISAGREE"), "{out}");
    let broken = script(dir.path(), "broken", "echo nope >&2; exit 3");
    let o = compare(
        dir.path(),
        &[format!("a={bin}"), format!("broken={broken}")],
    );
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1), "{out}");
    assert!(out.contains("failed runs: round 1: uru3 broken"), "{out}");
    assert!(common::stderr(&o).contains("status 3: nope"));
}

#[test]
fn compare_uses_the_repository_s_own_numba_peer_by_default() {
    if !python3_present() {
        return;
    }
    let bench = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../bench");
    assert!(bench.join("numba_index.py").is_file());
    let o = Command::new("python3")
        .arg(bench.join("compare.py"))
        .arg("--help")
        .output()
        .expect("python3 runs");
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{out}");
    assert!(out.contains("default: bench/numba_index.py"), "{out}");
}
