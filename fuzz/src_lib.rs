//! The pose-CSV reader's own source files, compiled as uru3-answers compiles them (`#[path]`,
//! inside an `io` module as in uru3-answers, so that their `crate::io::...` paths resolve), so
//! that the fuzz build builds neither the rest of uru3-answers nor the command line.

pub mod io {
    #[allow(dead_code)]
    #[path = "../../crates/uru3-answers/src/io/input.rs"]
    pub mod input;
    #[allow(dead_code)]
    #[path = "../../crates/uru3-answers/src/io/pose_csv.rs"]
    pub mod pose_csv;
}
pub use io::pose_csv;
