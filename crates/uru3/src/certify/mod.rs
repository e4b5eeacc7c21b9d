//! Certified claims: what holds over the whole continuous workspace, proved by interval
//! arithmetic with outward rounding ([`crate::interval`]), not sampled on a grid.
//!
//! - [`pose`]: one pose's singularity measures and error index written once over
//!   [`crate::interval::Real`], so that the same formulas give a plain value, a rigorous
//!   enclosure at a point and an enclosure with its gradient over a box of tilts;
//! - [`workspace`]: branch and bound over boxes of the tilt rectangle `(xi_x, xi_z)`: the
//!   margins and working mode held (certified least values), the error index bounded from
//!   above, each box proved, broken (with a counter-example pose) or undecided;
//! - [`fk`]: one actuation's forward kinematics certified: each of the 8 complex roots of the
//!   limb quadrics proved a unique root in a small box (Krawczyk, complex intervals), the count
//!   complete by Bezout, each root real or not, each real one assembled, unreachable or
//!   limb-singular, or what is left unproved said.

pub mod fk;
pub mod pose;
pub mod workspace;
