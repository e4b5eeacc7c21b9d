//! The design-file parser on arbitrary bytes (checks in
//! `crates/uru3-cli/tests/fuzz_regressions/checks.rs`).
#![no_main]

#[allow(dead_code)]
#[path = "../../crates/uru3-cli/tests/fuzz_regressions/checks.rs"]
mod checks;
mod pose_csv_reader {
    pub use uru3_fuzz::pose_csv::PoseCsv;
}

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::design_file(data));
