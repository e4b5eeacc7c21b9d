//! The pose-CSV reader's own source files, compiled as uru3-cli compiles them (`#[path]`, inside
//! an `io` module as in uru3-cli, so that their `crate::io::...` paths resolve), so that the fuzz
//! build does not build the server and chart dependencies of uru3-cli.

pub mod io {
    #[allow(dead_code)]
    #[path = "../../crates/uru3-cli/src/io/input.rs"]
    pub mod input;
    #[allow(dead_code)]
    #[path = "../../crates/uru3-cli/src/io/pose_csv.rs"]
    pub mod pose_csv;
}
pub use io::pose_csv;
