//! # uru3
//!
//! Kinematics, singularities and the uncompensatable error of the **3-URU pure rotational
//! parallel mechanism** (Huda, Takeda & Hanagasaki, *Meccanica* 46 (2011) 89–100), following the
//! conventions of the project's `docs/CONVENTIONS.md` (cited as "CONVENTIONS §n").
//!
//! The model is split the Pinocchio way: a [`model::mechanism::Mechanism`] is immutable and
//! validated; per-pose results ([`kinematics::ik::Configuration`]) are plain values; analyses
//! are free functions.
//!
//! The folders are the layers, each using only those above it in this table (a test,
//! `layers_import_only_downwards`, checks it); [`io`] may use any of them and none uses it.
//! `ARCHITECTURE.md` tells how a pose and a design flow through them.
//!
//! | layer | modules | what |
//! | --- | --- | --- |
//! | [`model`] | `mechanism`, `pose`, `screw`, `field` | the kinematic constants and fixed geometry (CONVENTIONS §1), Z-X-Z angles and tilt-and-torsion, twists and wrenches, redundant-angle fields (CONVENTIONS §5) |
//! | [`kinematics`] | `ik`, `singularity`, `fk` | closed-form inverse kinematics (CONVENTIONS §3), `Q`, `M` and the singularity measures (CONVENTIONS §2), forward kinematics and path tracking |
//! | [`accuracy`] | `error_model`, `exact`, `tolerance` | the uncompensatable error index (CONVENTIONS §4), the exact error by re-closure, the full geometric error model |
//! | [`eval`] | `kernel`, `report`, `workspace` | the batch kernel, one pose's record, a field over the workspace |
//! | [`design`] | `torus`, `surface`, `bounds`, `optimisation`, `field_fit`, `flow` | lower bounds, the surface bound, the design problem and its solver, the flow end to end |
//! | [`calibration`] | `geometry`, `built`, `measurement`, `observation`, `identifiability`, `identification`, `observability`, `plan`, `prototype`, `verification` | a built mechanism: its geometric errors and exact pose, its measurements and their model, what they identify, the identification, the choice of poses, a simulated prototype, compensation and its check |
//! | [`io`] | `design_file`, `spec_file` | the TOML files with line-numbered errors |
//!
//! ```
//! use uru3::prelude::*;
//! let m = Mechanism::try_new(1.0, 0.8, 55f64.to_radians(), 0.1, 1.2, 1.3, [Elbow::Minus; 3]).unwrap();
//! let cfg = inverse_kinematics_at(&m, &Pose::new(2.0, 1.1, -0.4)).unwrap();
//! let s = singularity_measures(&cfg);
//! approx::assert_relative_eq!(s.det_q, -0.433450901279, epsilon = 1e-11);
//! approx::assert_relative_eq!(error_index(&m, &cfg).unwrap().total, 15.0130316873, epsilon = 1e-9);
//! ```
#![warn(missing_docs)]

pub mod accuracy;
pub mod calibration;
pub mod design;
pub mod eval;
pub mod io;
pub mod kinematics;
mod lanes;
pub mod model;

#[cfg(test)]
mod test_support;

/// The types and functions most programs need.
pub mod prelude {
    pub use crate::accuracy::error_model::{error_index, ErrorIndex, PaperSource};
    pub use crate::kinematics::ik::{
        inverse_kinematics, inverse_kinematics_at, Configuration, IkError,
    };
    pub use crate::kinematics::singularity::{singularity_measures, SingularityMeasures};
    pub use crate::model::mechanism::{Elbow, Mechanism};
    pub use crate::model::pose::{Pose, TiltTorsion};
}
