//! Kinematics: closed-form inverse kinematics ([`ik`], CONVENTIONS §3), the constraint and actuation
//! matrices and singularity measures ([`singularity`], CONVENTIONS §2), and forward kinematics with
//! path tracking ([`fk`]), and a pose against the hardware's joint ranges and clearances
//! ([`hardware`]). Uses only [`crate::model`].

pub mod fk;
pub mod hardware;
pub mod ik;
pub mod singularity;
