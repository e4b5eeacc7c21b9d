//! # uru3
//!
//! Kinematics, singularities and the uncompensatable error of the **3-URU pure rotational
//! parallel mechanism** (Huda, Takeda & Hanagasaki, *Meccanica* 46 (2011) 89–100), following the
//! conventions of the project's SPEC.
//!
//! The model is split the Pinocchio way: a [`mechanism::Mechanism`] is immutable and validated;
//! per-pose results ([`ik::Configuration`]) are plain values; analyses are free functions.
//!
//! | module | what |
//! | --- | --- |
//! | [`screw`] | twists, wrenches, the reciprocal product |
//! | [`mechanism`] | the kinematic constants and fixed geometry (SPEC §1) |
//! | [`pose`] | Z-X-Z angles and tilt-and-torsion (SPEC §1) |
//! | [`ik`] | closed-form inverse kinematics (SPEC §3) |
//! | [`singularity`] | `Q`, `M`, `det Q`, `det M`, `det Jx`, limb measures (SPEC §2) |
//! | [`error_model`] | `S_m = Jx⁻¹ Jq_m` and the uncompensatable error index (SPEC §4) |
//! | [`exact`] | loop re-closure with the actuators locked: the exact error (SPEC §4) |
//! | [`design_file`] | the TOML design file with line-numbered validation errors |
//! | [`report`] | one pose's full evaluation as a serialisable record |
//! | [`field`] | redundant-angle fields: Fourier torsion (continuous), the paper's eq. 12, and the bicubic tilt-plane surface (C²) (SPEC §5) |
//! | [`workspace`] | working modes, margins, evaluation of a field over the workspace |
//! | [`surface`] | the surface bound: exact decision of a continuous field with a rate limit (SPEC §5) |
//! | [`torus`] | sublevel loops on periodic grids (union-find with winding offsets) |
//! | [`bounds`] | pointwise and continuity lower bounds, best working mode, reach (SPEC §5) |
//! | [`optimisation`] | the design problem and its solver (differential evolution + compass) |
//! | [`field_fit`] | fitting a field to a design |
//! | [`design`] | the design flow end to end |
//! | [`kernel`] | the batch evaluation kernel (index, determinants, shares of many poses) |
//! | [`fk`] | forward kinematics: every assembly of the actuated angles, and path tracking |
//! | [`tolerance`] | full geometric error model: first-order worst case, exact Monte Carlo, error budget |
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

pub mod bounds;
pub mod design;
pub mod design_file;
pub mod error_model;
pub mod exact;
pub mod field;
pub mod field_fit;
pub mod fk;
pub mod ik;
pub mod kernel;
mod lanes;
pub mod mechanism;
pub mod optimisation;
pub mod pose;
pub mod report;
pub mod screw;
pub mod singularity;
pub mod spec_file;
pub mod surface;
pub mod tolerance;
pub mod torus;
pub mod verdict;
pub mod workspace;

#[cfg(test)]
mod test_support;

/// The types and functions most programs need.
pub mod prelude {
    pub use crate::error_model::{error_index, ErrorIndex, PaperSource};
    pub use crate::ik::{inverse_kinematics, inverse_kinematics_at, Configuration, IkError};
    pub use crate::mechanism::{Elbow, Mechanism};
    pub use crate::pose::{Pose, TiltTorsion};
    pub use crate::singularity::{singularity_measures, SingularityMeasures};
}
