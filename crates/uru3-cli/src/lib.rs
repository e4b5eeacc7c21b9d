//! The parts of the `uru3` command-line tool that other targets use too, in [`io`]: bad-input
//! errors ([`io::input`]), the parallel reader of pose CSV files ([`io::pose_csv`]) and the rows of
//! batch CSV output ([`io::batch_csv`]). They are a library so that the `csv_floor` example times
//! the very same reading and writing as `uru3 eval --poses`, without the evaluation.

pub mod io;
