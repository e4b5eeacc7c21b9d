//! The objects the tool answers with, built in one place for the binary (terminal, JSON files,
//! `uru3 serve`) and the Python package (`crates/uru3-py`): one pose in full ([`pose`]), the
//! assemblies of forward kinematics ([`fk`]), the design's summary, verdict and design file
//! ([`design`]), the hardware part of the verdict in words ([`limits`]), the certificate over the continuous workspace ([`certify`]), the calibration
//! commands' summaries ([`calibration`]), their runs from the flags' text to the files'
//! ([`calibration_runs`]), and the built mechanism of a design file's
//! `[calibration]` in the pose and assembly answers ([`calibrated`]).

pub mod calibrated;
pub mod calibration;
pub mod calibration_runs;
pub mod certify;
pub mod design;
pub mod fk;
pub mod limits;
pub mod pose;
