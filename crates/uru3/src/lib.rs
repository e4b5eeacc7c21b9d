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
//! The folders are the layers, each using only those above it in this table (`tests/layers.rs`
//! checks it; a test of `ARCHITECTURE.md` checks that the table lists every module); [`io`]
//! may use any of them and none uses it.
//! `ARCHITECTURE.md` tells how a pose and a design flow through them.
//!
//! | layer | modules | what |
//! | --- | --- | --- |
//! | [`model`] | `mechanism`, `pose`, `screw`, `field`, `modes`, `outcome`, `hardware`, `tolerances` | the kinematic constants and fixed geometry (CONVENTIONS §1), Z-X-Z angles and tilt-and-torsion, twists and wrenches, redundant-angle fields (CONVENTIONS §5), working modes and margins, a pose's status, the hardware's ranges and bodies, the tolerance classes |
//! | [`kinematics`] | `ik`, `singularity`, `fk`, `hardware` | closed-form inverse kinematics (CONVENTIONS §3), `Q`, `M` and the singularity measures (CONVENTIONS §2), forward kinematics and path tracking, a pose against the hardware |
//! | [`accuracy`] | `error_model`, `worst_case`, `exact`, `tolerance` | the uncompensatable error index (CONVENTIONS §4), its worst case over the error signs, the exact error by re-closure, the full geometric error model |
//! | [`eval`] | `schema`, `kernel`, `batch`, `report`, `workspace`, `clearance`, `hardware` | the columns of a pose's result declared once, the batch kernel and its columns, one pose's record, a field over the workspace, the clearance in the kernel's lanes, a field against the hardware |
//! | [`certify`] | `fk`, `pose`, `workspace` | one pose's measures over any number type (a value, an enclosure, an enclosure with derivatives), branch and bound over the continuous workspace: margins and working mode proved, the index bounded from above, counter-examples; one actuation's forward kinematics certified (8 roots proved, count complete, real and assembled ones) |
//! | [`design`] | `torus`, `surface`, `bounds`, `problem`, `optimisation`, `field_fit`, `flow`, `verdict` | lower bounds, the surface bound, one design's bound problem with its ring cache, the design problem and its solver, the flow end to end, its one verdict |
//! | [`calibration`] | `geometry`, `built`, `measurement`, `observation`, `identifiability`, `visibility`, `identification`, `observability`, `plan`, `prototype`, `verification` | a built mechanism: its geometric errors and exact pose, its measurements and their model, what they identify and what would show the rest, the identification, the choice of poses, a simulated prototype, compensation and its check |
//! | [`io`] | `toml_text`, `design_file`, `spec_file`, `mjcf` | the TOML files with line-numbered errors and bounded reads, the MuJoCo export |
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
pub mod certify;
pub mod design;
pub mod eval;
pub mod interval;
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
