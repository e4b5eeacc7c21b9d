//! The parts of the `uru3` command-line tool that other targets use too: bad-input errors
//! ([`input`]), the parallel reader of pose CSV files ([`pose_csv`]) and the rows of batch CSV
//! output ([`batch_csv`]). They are a library so that the `csv_floor` example times the very
//! same reading and writing as `uru3 eval --poses`, without the evaluation.

pub mod batch_csv;
pub mod input;
pub mod pose_csv;
