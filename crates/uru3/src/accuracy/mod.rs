//! Accuracy: the uncompensatable error of O. The paper's index `S_m = Jx⁻¹ Jq_m` and its
//! worst case ([`error_model`], CONVENTIONS §4), the exact error by loop re-closure ([`exact`]), and
//! the full geometric error model with tolerance analysis ([`tolerance`]); the worst case over
//! the error signs shared with the batch kernel ([`worst_case`]). Uses
//! [`crate::model`] and [`crate::kinematics`].

pub mod error_model;
pub mod exact;
pub mod tolerance;
pub mod worst_case;
