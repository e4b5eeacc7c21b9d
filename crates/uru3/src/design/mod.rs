//! Design: the search for dimensions and a redundant-angle field that keep the error smallest
//! (CONVENTIONS §5, the paper's sections 4–5). Sublevel loops on periodic grids ([`torus`]), the
//! surface bound ([`surface`]), lower bounds and working modes ([`bounds`]), one design's
//! bound problem with its ring cache ([`problem`]), the design search and its solver
//! ([`optimisation`]), fitting a field ([`field_fit`]), the flow end
//! to end ([`flow`]), and its [`verdict`]. Uses every layer below; nothing below uses it.

pub mod bounds;
pub mod field_fit;
pub mod flow;
pub mod optimisation;
pub mod problem;
pub mod surface;
pub mod torus;
pub mod verdict;
