//! The pose-CSV block reader of `uru3 eval --poses` on arbitrary bytes, the first picking the
//! block size (checks in `crates/uru3-cli/tests/fuzz_regressions/checks.rs`).
#![no_main]

#[allow(dead_code)]
#[path = "../../crates/uru3-cli/tests/fuzz_regressions/checks.rs"]
mod checks;
mod pose_csv_reader {
    pub use uru3_fuzz::pose_csv::PoseCsv;
}

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let path = std::env::temp_dir().join(format!("uru3-fuzz-pose-{}.csv", std::process::id()));
    checks::pose_csv(data, &path);
});
