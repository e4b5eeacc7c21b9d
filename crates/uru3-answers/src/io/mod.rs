//! Input and tabular output shared by the binary and the other targets: bad-input errors
//! ([`input`]), the one atomic writer of single files ([`atomic`]), the parallel reader of pose
//! CSV files ([`pose_csv`]) and the rows of batch CSV output ([`batch_csv`]), the calibration
//! files ([`measurements_csv`]: measurements and marker coordinates), the value flags of the
//! calibration and tolerance commands ([`flags`]), and the settings that
//! override a spec file ([`spec_overrides`]).

pub mod atomic;
pub mod batch_csv;
pub mod flags;
pub mod input;
pub mod measurements_csv;
pub mod pose_csv;
pub mod spec_overrides;
