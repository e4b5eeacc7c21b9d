//! The pose-CSV reader's own source files, compiled as uru3-cli compiles them (`#[path]`), so
//! that the fuzz build does not build the server and chart dependencies of uru3-cli.

#[allow(dead_code)]
#[path = "../crates/uru3-cli/src/input.rs"]
pub mod input;
#[allow(dead_code)]
#[path = "../crates/uru3-cli/src/pose_csv.rs"]
pub mod pose_csv;
