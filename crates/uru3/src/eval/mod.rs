//! Evaluation: the index and the determinants of many poses by the batch [`kernel`] (its results
//! as columns: [`batch`]), one pose's full record ([`report`]), the declared columns of a pose's
//! result that every tabular front end follows ([`schema`]), a design with its field over
//! the workspace ([`workspace`], CONVENTIONS §5) and against the [`hardware`] there (the kernel's lanes check the bodies' clearance
//! with `clearance`). Uses the model, kinematics and accuracy layers.

pub mod batch;
mod clearance;
pub mod hardware;
pub mod kernel;
pub mod report;
pub mod schema;
pub mod workspace;
