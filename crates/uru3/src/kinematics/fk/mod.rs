//! Forward kinematics: every platform orientation that a triple of actuated angles
//! assembles, found by a method that is complete, and a tracking solver that follows one
//! assembly mode along a path of actuated angles.
//!
//! Frames and units as in CONVENTIONS §1: base axes with origin at O, angles in radians, the actuated
//! angle `theta_i` of limb i measured about `w1i` from `t_i = (−sin λi, cos λi, 0)` to the
//! canonical `w2i` (CONVENTIONS §3, [`crate::kinematics::ik::actuated_angle`]).
//!
//! ## The equations
//!
//! The actuated angle fixes the joint-2 axis of limb i in the base,
//! `n_i = Rot(w1i, theta_i)·t_i` ([`crate::kinematics::ik::joint2_axis_at`]). Joints 2–4 are parallel to
//! `n_i`, so the limb lies in the plane with normal `n_i` through `U1i`, which passes through O
//! (`U1i = −rhoB·w1i` and `w1i ⊥ n_i`). With the platform rotating about O (the motion the
//! three constraint forces enforce away from `det Q = 0`, CONVENTIONS §2), `U2i = rhoP·R·v_i` with
//! `v_i` the joint-5 axis in the platform frame, and the loop of limb i closes iff
//!
//! 1. `f_i(R) = n_i · R v_i = 0` (joint 5 lies in the limb plane), and
//! 2. the limb reaches: `|l2 − l3| ≤ |U2i − U1i| ≤ l2 + l3` (CONVENTIONS §3),
//!
//! away from a limb singularity (`w1i ∥ w5i`, where the plane, and with it the actuated angle,
//! is undefined: such roots of (1) are not assemblies and are counted apart).
//!
//! Only (1) is an equation; (2) selects among its real roots. The canonical joint-2 axis
//! `w2i = unit(w1i × w5i)` of a root is `s_i·n_i` with an **axis sign** `s_i = ±1`: the joint-2
//! axis is a line, and both signs close the limb at the same actuated angle (CONVENTIONS §3). They
//! differ in the elbow label: the middle joint of the physical limb, built with elbow `e_i`
//! relative to the actuator's axis `n_i`, sits at `U1 + a·d/D + e_i·b·(n_i × d/D)`, which in
//! the canonical terms of CONVENTIONS §3 is the elbow `s_i·e_i`. So a root with `s_i = −1` is an assembly of
//! the design at these angles **closing limb i with the other elbow**; its configuration,
//! `det Q`, `det M` and error index are those of the canonical elbow triple `(s_i·e_i)`
//! ([`FkSolution::elbows`]), and its actuated angle (CONVENTIONS §3, measured to the canonical `w2i`) reads
//! `theta_i + π` for that limb. Of the 8 complex roots of (1), the real ones are therefore
//! assemblies (with either axis sign), out of reach, or limb-singular, and
//! `real + complex = 8` when no root is multiple ([`FkCertificate`]).
//!
//! Both mirror positions of J3 close a reaching limb, so every orientation found is also
//! assembled by the other seven elbow triples (a mechanism that can pass through a stretched
//! or folded limb, [`FkSolution::elbow_measures`] = 0, changes its elbow there); the list holds
//! each orientation once, with the elbows that the design's own elbows `e` become at it.
//!
//! The **working mode** of a solution is its canonical elbow triple together with the signs
//! of the canonical `det Q` and `det M` ([`crate::model::modes::Signs`]). Flipping one limb's
//! axis flips one column of `Q` and one row of `M`, so the canonical determinants are
//! `s1 s2 s3` times those built from the actuator axes `n_i`. `det[n1 n2 n3]` is a function
//! of `theta` alone; `det M` is what tells the assemblies of one axis-sign triple apart (a path
//! of actuated angles can only carry one assembly into another through `det M = 0`, where the
//! two merge).
//!
//! Writing `R` with a quaternion `q = (w, u)`, `|q|²·R(q)v = (w² − u·u)v + 2(u·v)u + 2w u × v`
//! is quadratic, so (1) is a homogeneous quadric `qᵀ A_i q = 0` with
//! `A_i = [[n·v, (v × n)ᵀ], [v × n, −(n·v) I + n vᵀ + v nᵀ]]` ([`limb_quadric`]). The three
//! together are three quadrics in the complex projective space P³, where `q`, `−q` and every
//! complex multiple are one point, and every real point is one rotation.
//!
//! ## Why the list is complete
//!
//! Bezout: three quadrics in P³ with finitely many common points have exactly
//! `2·2·2 = 8` of them over ℂ, counted with multiplicity ([`BEZOUT_NUMBER`]). They are computed
//! by linear algebra, not by a search:
//!
//! - The degree-4 Macaulay matrix (the 30 products `f_i · m`, `m` a quadratic monomial, over the
//!   35 quartic monomials) has rank 27 and a null space of dimension exactly 8 when the common
//!   zeros are finite: for a complete intersection of three quadrics the Hilbert function is
//!   `(1 + t)³/(1 − t)`, i.e. 1, 4, 7, 8, 8, …, and a curve of common zeros would make it
//!   grow. The singular values are checked for that gap; a larger null space is reported as
//!   [`FkError::NotIsolated`], never silently solved.
//! - The null space is spanned by the quartic monomial vectors of the 8 roots. Shifting it by
//!   two fixed linear forms `h`, `g` gives an 8×8 matrix whose eigenvalues are `g(q_k)/h(q_k)`
//!   and whose eigenvectors give back the roots (the standard null-space root finder; the
//!   degree-3 rows have rank 8 because the roots impose independent conditions on cubics,
//!   `HF(3) = 8`). All 8 roots come out, complex ones included.
//! - Each of the 8 is refined by Newton's method in complex arithmetic and must converge; the
//!   8 refined roots must be pairwise distinct. Eight distinct roots of a system that has at most
//!   eight account for all of them: nothing can be missing. [`FkCertificate`] records the
//!   numbers (rank gap, residuals, separation); when a check fails (a root that does not
//!   refine, or two that coincide: a double root at an actuation singularity) the answer is
//!   still returned but marked incomplete, with the reason.
//!
//! The real roots are then polished on SO(3) and sorted by (2) and the limb measure. This is a numerical
//! argument (floating point, no interval arithmetic), not a proof in exact arithmetic. The
//! tests check it against a dense sampling of SO(3) followed by Newton's method.
//!
//! Near an actuation singularity two real roots approach each other and the Jacobian `−M` of
//! (1) (see below) degenerates; that is where a solution is ill-conditioned and the count can
//! change by two.
//!
//! ## Tracking
//!
//! The Jacobian of (1) with respect to a small rotation `R ← exp([ω])R` is
//! `∂f_i/∂ω = (w5i × n_i)ᵀ = −m_iᵀ`: minus the actuation matrix `M` of CONVENTIONS §2
//! ([`crate::kinematics::singularity::actuation_matrix_of`]). With respect to `theta_i` it is
//! `(w1i × n_i)·w5i = w1i·m_i`. So along a path of actuated angles `M ω = diag(w1i·m_i) dθ`
//! (eq. 13's first rows, as in [`crate::kinematics::singularity::actuator_rates`]): the [`Tracker`] predicts
//! with this tangent and corrects with Newton's method `δω = M⁻¹ f`, halving the step where the
//! corrector fails, and stops with a [`TrackError`] naming the step and the reason where the
//! mode cannot be continued.

mod equations;
mod polynomial;
mod solve;
mod track;

pub use equations::{canonical_elbows, limb_normals, limb_quadric, limb_residuals, signs_of};
pub use solve::{forward_kinematics, quadric_roots};
pub use track::{track_path, TrackError, TrackOptions, TrackPoint, Tracker};

use crate::kinematics::ik::Configuration;
use crate::model::mechanism::Elbow;
#[cfg(test)]
use crate::model::mechanism::Mechanism;
use crate::model::modes::Signs;
use crate::model::pose::Pose;
use nalgebra::{Complex, Matrix3};

type C64 = Complex<f64>;

/// Bezout's number of the forward-kinematic equations: three quadrics in P³ meet in
/// `2·2·2 = 8` points over ℂ, counted with multiplicity, when they meet in finitely many.
pub const BEZOUT_NUMBER: usize = 8;

/// A singular value of the Macaulay matrix below this fraction of the largest counts as zero.
const RANK_TOLERANCE: f64 = 1e-10;

/// A refined root is real when every imaginary part of `q`, scaled so that its largest entry
/// is 1, is below this.
pub const REAL_TOLERANCE: f64 = 1e-8;

/// Two refined roots closer than this projective distance (sine of the angle between the
/// quaternion lines) are one root, counted twice.
pub const SEPARATION_TOLERANCE: f64 = 1e-7;

/// Residual `max |n_i·R v_i|` (dimensionless) below which a rotation solves (1).
pub const RESIDUAL_TOLERANCE: f64 = 1e-13;

/// Why forward kinematics has no answer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FkError {
    /// An actuated angle is NaN or infinite.
    #[error("the actuated angles are not finite: {theta:?}")]
    NotFinite {
        /// The angles given, rad.
        theta: [f64; 3],
    },
    /// The three limb equations share a curve of solutions (a self-motion) or are numerically
    /// too close to one: the Macaulay matrix has a null space larger than 8.
    #[error(
        "the solution set is not finite (or too close to a curve to separate): the Macaulay \
         matrix has {null_dimension} singular values below {RANK_TOLERANCE:e} of the largest, \
         8 are expected (27th/largest = {rank_gap:.3e})"
    )]
    NotIsolated {
        /// Number of numerically zero singular values (8 for a finite solution set).
        null_dimension: usize,
        /// The 27th singular value over the largest: the gap that a finite set keeps open.
        rank_gap: f64,
    },
    /// The eigenvalue stage did not converge or no shift separated the roots.
    #[error("the eigenvalue stage failed: {reason}")]
    Eigen {
        /// What failed.
        reason: &'static str,
    },
}

/// How the eight roots were accounted for (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct FkCertificate {
    /// Bezout's number, 8.
    pub bezout: usize,
    /// The 27th singular value of the Macaulay matrix over the largest (rank 27 kept).
    pub rank_gap: f64,
    /// The 28th over the largest (≈ machine precision: null space of dimension 8).
    pub null_level: f64,
    /// How many of the 8 roots converged under Newton's method in ℂ.
    pub refined: usize,
    /// Largest residual `max_i |f_i(q)|` over the 8 refined roots (`|q| = 1`).
    pub max_residual: f64,
    /// Smallest projective distance between two of the 8 refined roots.
    pub min_separation: f64,
    /// Real roots of (1): distinct rotations (a multiple root counts once here, and its
    /// solution carries the multiplicity).
    pub real_roots: usize,
    /// Roots with an imaginary part, with multiplicity (they come in conjugate pairs). Without
    /// multiple real roots, `real_roots + complex_roots = 8`.
    pub complex_roots: usize,
    /// Real roots that are assemblies (every limb regular and in reach), whatever their axis
    /// signs: the length of [`FkSolutions::solutions`].
    pub assembled: usize,
    /// Of those, the assemblies where some limb's canonical axis is opposite to the actuator's
    /// (axis sign −1: that limb closes with the other elbow, module docs).
    pub flipped: usize,
    /// Real roots, regular, where some limb cannot reach.
    pub unreachable: usize,
    /// Real roots at a limb singularity (`w1 ∥ w5`, where the actuated angle is undefined).
    /// `assembled + unreachable + limb_singular = real_roots`.
    pub limb_singular: usize,
}

impl FkCertificate {
    /// Whether the count is certified: all 8 roots refined and pairwise distinct.
    pub fn complete(&self) -> bool {
        self.incomplete_reason().is_none()
    }

    /// Why the count is not certified, in words; `None` when it is.
    pub fn incomplete_reason(&self) -> Option<String> {
        if self.refined < self.bezout {
            Some(format!(
                "only {} of {} roots converged under Newton's method (largest residual {:.3e})",
                self.refined, self.bezout, self.max_residual
            ))
        } else if self.min_separation <= SEPARATION_TOLERANCE {
            Some(format!(
                "two roots coincide to {:.3e} (a multiple root: an actuation singularity, det M = 0)",
                self.min_separation
            ))
        } else {
            None
        }
    }
}

/// One orientation that the actuated angles assemble.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FkSolution {
    /// Platform rotation `R` (platform → base).
    pub rotation: Matrix3<f64>,
    /// Its Z-X-Z angles (paper eq. 1, [`Pose::from_rotation`]).
    pub pose: Pose,
    /// Canonical `det Q` (CONVENTIONS §2), the same for every elbow triple.
    pub det_q: f64,
    /// Canonical `det M` (CONVENTIONS §2), the same for every elbow triple.
    pub det_m: f64,
    /// Signs of the canonical `det Q` and `det M`: with [`Self::elbows`], the working mode
    /// (module docs).
    pub signs: Signs,
    /// Axis sign `s_i` per limb: `+1` where the canonical `w2i = unit(w1i × w5i)` is the
    /// actuator's joint-2 axis `n_i`, `−1` where it is `−n_i` (the limb closes with the other
    /// elbow; its CONVENTIONS §3 actuated angle reads `theta_i + π`).
    pub axis_signs: [i8; 3],
    /// The canonical elbow triple of this assembly: the design's elbow times the axis sign,
    /// per limb. [`Self::configuration`] is built with it.
    pub elbows: [Elbow; 3],
    /// `|w1i × w5i|` per limb (limb singularity at 0).
    pub limb_measures: [f64; 3],
    /// `|sin theta3|` per limb: 0 where the two elbows coincide (limb stretched or folded).
    pub elbow_measures: [f64; 3],
    /// `max_i |n_i·R v_i|` after refinement.
    pub residual: f64,
    /// 1 for a simple root; 2 or more where roots coincide (an actuation singularity).
    pub multiplicity: usize,
    /// The configuration (CONVENTIONS §3, canonical axes) with [`Self::elbows`].
    pub configuration: Configuration,
}

/// Every assembly of one triple of actuated angles, and the account of the roots.
#[derive(Debug, Clone, PartialEq)]
pub struct FkSolutions {
    /// The assembled orientations, sorted by `(xi_x, xi_z, phi)`.
    pub solutions: Vec<FkSolution>,
    /// How the roots were counted.
    pub certificate: FkCertificate,
}

/// The design of `examples/reference.toml` (CONVENTIONS §6), its constants as written there (the
/// tests of the solver and of the tracker).
#[cfg(test)]
fn reference_design() -> Mechanism {
    Mechanism::try_new(
        1.0,
        0.8,
        0.9599310885968813,
        0.1,
        1.2,
        1.3,
        [Elbow::Plus; 3],
    )
    .unwrap()
}
