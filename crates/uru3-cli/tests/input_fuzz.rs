//! The inputs kept from fuzzing (`fuzz/run.sh`) and the reported cases,
//! replayed with the fuzz targets' checks (`tests/fuzz_regressions/checks.rs`), each within a
//! time bound: `tests/fuzz_regressions/TARGET/*`, one file per input (for `pose_csv` the first
//! byte picks the block size, as in the target).

#[path = "fuzz_regressions/checks.rs"]
mod checks;

mod pose_csv_reader {
    pub use uru3_answers::io::pose_csv::PoseCsv;
}

use std::path::Path;
use std::time::{Duration, Instant};

/// Run `check` on every input of `target` (at least one), each in under 5 s.
fn replay(target: &str, check: impl Fn(&[u8])) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fuzz_regressions")
        .join(target);
    let mut all: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .collect();
    all.sort();
    assert!(!all.is_empty(), "no inputs in {}", dir.display());
    for p in all {
        let bytes = std::fs::read(&p).unwrap();
        let t = Instant::now();
        check(&bytes);
        assert!(t.elapsed() < Duration::from_secs(5), "{}", p.display());
    }
}

#[test]
fn design_file_inputs() {
    replay("design_file", checks::design_file);
}

#[test]
fn spec_file_inputs() {
    replay("spec_file", checks::spec_file);
}

#[test]
fn pose_csv_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("p.csv");
    replay("pose_csv", |b| checks::pose_csv(b, &path));
}
