//! The Python package's build stays free of the command line: `crates/uru3-py` depends on the
//! library and on uru3-answers only, so that none of the binary's server, chart, terminal and
//! argument crates (nor the binary itself) is compiled into the wheel. The check reads the
//! package's Cargo.lock, the resolution cargo builds it with, brought up to date with its
//! Cargo.toml first (`cargo metadata` writes a missing lock and drops what the manifest no
//! longer names; the lock is not tracked by git).

use std::path::Path;
use std::process::Command;

/// Crates the Python build must not hold: the binary and what only the binary needs.
const FORBIDDEN: [&str; 8] = [
    "axum",
    "tokio",
    "hyper",
    "plotters",
    "maud",
    "clap",
    "indicatif",
    "uru3-cli",
];

/// The `name = "…"` of every package in a Cargo.lock.
fn locked_packages(lock: &str) -> Vec<&str> {
    lock.lines()
        .filter_map(|l| l.strip_prefix("name = \""))
        .filter_map(|l| l.strip_suffix('"'))
        .collect()
}

#[test]
fn the_python_build_holds_no_command_line_crate() {
    let py = Path::new(env!("CARGO_MANIFEST_DIR")).join("../uru3-py");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let status = Command::new(cargo)
        .args(["metadata", "--format-version", "1", "--manifest-path"])
        .arg(py.join("Cargo.toml"))
        .stdout(std::process::Stdio::null())
        .status()
        .expect("run cargo metadata");
    assert!(status.success(), "cargo metadata of crates/uru3-py failed");
    let lock =
        std::fs::read_to_string(py.join("Cargo.lock")).expect("read crates/uru3-py/Cargo.lock");
    let packages = locked_packages(&lock);
    assert!(packages.contains(&"uru3-answers"), "{packages:?}");
    let held: Vec<&str> = packages
        .iter()
        .copied()
        .filter(|p| FORBIDDEN.contains(p))
        .collect();
    assert!(
        held.is_empty(),
        "crates/uru3-py/Cargo.lock holds {held:?}, which only the command line needs"
    );
}

/// The lock reader finds packages as cargo writes them.
#[test]
fn locked_packages_reads_names() {
    let lock =
        "[[package]]\nname = \"axum\"\nversion = \"0.8.0\"\n\n[[package]]\nname = \"uru3\"\n";
    assert_eq!(locked_packages(lock), ["axum", "uru3"]);
}
