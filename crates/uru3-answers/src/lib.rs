//! The parts of the `uru3` command-line tool that other targets use too (the Python package
//! above all), without the binary's server, chart and terminal dependencies. In [`io`]: bad-input
//! errors ([`io::input`]), the parallel reader of pose CSV files ([`io::pose_csv`]) and the rows
//! of batch CSV output ([`io::batch_csv`]), a library so that the `csv_floor` example times the
//! very same reading and writing as `uru3 eval --poses`. In [`answers`]: the objects the tool
//! prints (`eval --json`, `fk --json`, `summary.json`), so that the Python package returns the
//! very same ones. In [`chart_rows`]: the typed rows of the tables of `uru3 chart`.

pub mod answers;
pub mod chart_rows;
pub mod io;
