//! Calibration of a built mechanism: its real geometry identified from measurements, the
//! actuators commanded from the identified model, and what remains compared with the
//! uncompensatable error the design predicts. Uses every layer above it in the table of the
//! crate docs.
//!
//! ## The model of a built mechanism
//!
//! A built mechanism is the nominal design plus the 69 geometric errors of
//! [`crate::accuracy::tolerance`] (23 per limb, the encoder zeros included), each an error
//! element `exp([ξ] δ)` fixed to the link that carries it ([`geometry::GeometryErrors`]). Its
//! pose at encoder readings is the exact re-closure of the three perturbed chains.
//!
//! ## Measurements (frames and units)
//!
//! A row holds the three encoder readings (rad; `reading_i = theta1_i − z_i`, `z_i` the zero
//! error `limbI.joint1.zero`), and what was measured: the platform's orientation `R` (P in B) and
//! the positions of points fixed on the platform, in the measuring instrument's frame I, in the
//! design's length unit ([`measurement`]).
//!
//! ## Observability
//!
//! How well a set of poses determines the parameters, and the choice of the poses that
//! determine them best, is linear algebra on the identification Jacobian ([`observability`]).

pub mod built;
pub mod geometry;
pub mod identifiability;
pub mod identification;
pub mod measurement;
pub mod observability;
pub mod observation;
pub mod prototype;
pub mod verification;
mod visibility;
