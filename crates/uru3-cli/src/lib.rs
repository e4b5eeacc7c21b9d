//! The parts of the `uru3` command-line tool that other targets can use too: bad-input errors
//! ([`input`]), the parallel reader of pose CSV files ([`pose_csv`]) and the rows of batch CSV
//! output ([`batch_csv`]). They are a library so that examples and benchmarks can use the very
//! same reading and writing as `uru3 eval --poses`.

pub mod batch_csv;
pub mod input;
pub mod pose_csv;
