//! Kinematics: closed-form inverse kinematics ([`ik`], SPEC §3), the constraint and actuation
//! matrices and singularity measures ([`singularity`], SPEC §2), and forward kinematics with
//! path tracking ([`fk`]). Uses only [`crate::model`].

pub mod fk;
pub mod ik;
pub mod singularity;
