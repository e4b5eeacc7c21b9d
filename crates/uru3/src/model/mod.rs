//! The model: what a mechanism is, independent of any analysis. The kinematic constants and
//! fixed geometry ([`mechanism`], CONVENTIONS §1), orientations ([`pose`]), screws and rigid motions
//! ([`screw`]), redundant-angle fields ([`field`], CONVENTIONS §5), working modes and margins ([`modes`]), a pose's [`outcome`], manufacturing [`tolerances`], and
//! the [`hardware`]'s joint ranges and body sizes. Depends on nothing else in the
//! crate.

pub mod field;
pub mod hardware;
pub mod mechanism;
pub mod modes;
pub mod outcome;
pub mod pose;
pub mod screw;
pub mod tolerances;
