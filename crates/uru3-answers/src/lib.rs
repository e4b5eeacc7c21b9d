//! What every front end of uru3 shares: the command line (`uru3`), its server (`uru3 serve`)
//! and the Python package (`crates/uru3-py`), so that each answers, reads, refuses and writes
//! alike, without the server, chart and terminal dependencies of the command line.
//!
//! - [`answers`]: the objects the tool answers with (`eval --json`, `fk --json`,
//!   `summary.json`, the calibration commands' summaries and runs).
//! - [`io`]: bad-input errors ([`io::input`]), the one atomic writer of single files
//!   ([`io::atomic`]), the parallel reader of pose CSV files ([`io::pose_csv`]) and the rows of
//!   batch CSV output ([`io::batch_csv`]), so that the `csv_floor` example times the very same
//!   reading and writing as `uru3 eval --poses`; the calibration files
//!   ([`io::measurements_csv`]); the validation of every value flag that the command line and
//!   Python both take ([`io::flags`]: seeds, counts, amounts, Monte Carlo samples and
//!   distribution) and of the settings that override a spec file ([`io::spec_overrides`]).
//! - [`chart_rows`]: the typed rows of the tables of `uru3 chart`, as the tables are written and
//!   read; drawing them is the command line's.

pub mod answers;
pub mod chart_rows;
pub mod io;
