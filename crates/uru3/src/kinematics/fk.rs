//! Forward kinematics (issue 6): every platform orientation that a triple of actuated angles
//! assembles, found by a method that is complete, and a tracking solver that follows one
//! assembly mode along a path of actuated angles.
//!
//! Frames and units as in SPEC §1: base axes with origin at O, angles in radians, the actuated
//! angle `theta_i` of limb i measured about `w1i` from `t_i = (−sin λi, cos λi, 0)` to the
//! canonical `w2i` (SPEC §3, [`crate::kinematics::ik::actuated_angle`]).
//!
//! ## The equations
//!
//! The actuated angle fixes the joint-2 axis of limb i in the base,
//! `n_i = Rot(w1i, theta_i)·t_i` ([`crate::kinematics::ik::joint2_axis_at`]). Joints 2–4 are parallel to
//! `n_i`, so the limb lies in the plane with normal `n_i` through `U1i`, which passes through O
//! (`U1i = −rhoB·w1i` and `w1i ⊥ n_i`). With the platform rotating about O (the motion the
//! three constraint forces enforce away from `det Q = 0`, SPEC §2), `U2i = rhoP·R·v_i` with
//! `v_i` the joint-5 axis in the platform frame, and the loop of limb i closes iff
//!
//! 1. `f_i(R) = n_i · R v_i = 0` (joint 5 lies in the limb plane), and
//! 2. the limb reaches: `|l2 − l3| ≤ |U2i − U1i| ≤ l2 + l3` (SPEC §3),
//!
//! away from a limb singularity (`w1i ∥ w5i`, where the plane, and with it the actuated angle,
//! is undefined: such roots of (1) are not assemblies and are counted apart).
//!
//! Only (1) is an equation; (2) selects among its real roots. The canonical joint-2 axis
//! `w2i = unit(w1i × w5i)` of a root is `s_i·n_i` with an **axis sign** `s_i = ±1`: the joint-2
//! axis is a line, and both signs close the limb at the same actuated angle (SPEC §3). They
//! differ in the elbow label: the middle joint of the physical limb, built with elbow `e_i`
//! relative to the actuator's axis `n_i`, sits at `U1 + a·d/D + e_i·b·(n_i × d/D)`, which in
//! SPEC's canonical terms is the elbow `s_i·e_i`. So a root with `s_i = −1` is an assembly of
//! the design at these angles **closing limb i with the other elbow**; its configuration,
//! `det Q`, `det M` and error index are those of the canonical elbow triple `(s_i·e_i)`
//! ([`FkSolution::elbows`]), and its SPEC actuated angle (measured to the canonical `w2i`) reads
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
//! `∂f_i/∂ω = (w5i × n_i)ᵀ = −m_iᵀ`: minus the actuation matrix `M` of SPEC §2
//! ([`crate::kinematics::singularity::actuation_matrix_of`]). With respect to `theta_i` it is
//! `(w1i × n_i)·w5i = w1i·m_i`. So along a path of actuated angles `M ω = diag(w1i·m_i) dθ`
//! (eq. 13's first rows, as in [`crate::kinematics::singularity::actuator_rates`]): the [`Tracker`] predicts
//! with this tangent and corrects with Newton's method `δω = M⁻¹ f`, halving the step where the
//! corrector fails, and stops with a [`TrackError`] naming the step and the reason where the
//! mode cannot be continued.

use crate::kinematics::ik::{
    actuated_angle, inverse_kinematics, joint2_axis_at, limb_axes, middle_joints, Configuration,
    IkError,
};
use crate::kinematics::singularity::{
    actuation_matrix_of, constraint_matrix_of, singularity_measures,
};
use crate::model::mechanism::{Elbow, Mechanism};
use crate::model::modes::Signs;
use crate::model::pose::{wrap_angle, Pose};
use nalgebra::{
    Complex, DMatrix, Matrix3, Matrix4, Quaternion, Rotation3, SMatrix, SVector, UnitQuaternion,
    Vector3, Vector4,
};
use std::sync::OnceLock;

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
    /// Canonical `det Q` (SPEC §2), the same for every elbow triple.
    pub det_q: f64,
    /// Canonical `det M` (SPEC §2), the same for every elbow triple.
    pub det_m: f64,
    /// Signs of the canonical `det Q` and `det M`: with [`Self::elbows`], the working mode
    /// (module docs).
    pub signs: Signs,
    /// Axis sign `s_i` per limb: `+1` where the canonical `w2i = unit(w1i × w5i)` is the
    /// actuator's joint-2 axis `n_i`, `−1` where it is `−n_i` (the limb closes with the other
    /// elbow; its SPEC actuated angle reads `theta_i + π`).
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
    /// The configuration (SPEC §3, canonical axes) with [`Self::elbows`].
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

/// Sign of a determinant as `±1` (`+1` at exactly 0).
fn sign_of(x: f64) -> i8 {
    if x < 0.0 {
        -1
    } else {
        1
    }
}

/// The signs of `det Q` and `det M`.
pub fn signs_of(det_q: f64, det_m: f64) -> Signs {
    Signs {
        det_q: sign_of(det_q),
        det_m: sign_of(det_m),
    }
}

/// The joint-2 axes `n_i` that the actuated angles set (base axes).
pub fn limb_normals(mech: &Mechanism, theta: [f64; 3]) -> [Vector3<f64>; 3] {
    [0, 1, 2].map(|i| joint2_axis_at(mech, i, theta[i]))
}

/// The residuals `f_i(R) = n_i · R v_i` of equation (1), dimensionless.
pub fn limb_residuals(mech: &Mechanism, n: &[Vector3<f64>; 3], r: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::from_fn(|i, _| n[i].dot(&(r * mech.w5_platform(i))))
}

/// The symmetric 4×4 matrix `A` with `qᵀ A q = |q|²·(n · R(q) v)` for a quaternion
/// `q = (w, x, y, z)`: `A = [[n·v, (v × n)ᵀ], [v × n, −(n·v) I + n vᵀ + v nᵀ]]`.
pub fn limb_quadric(n: &Vector3<f64>, v: &Vector3<f64>) -> Matrix4<f64> {
    let nv = n.dot(v);
    let c = v.cross(n);
    let b = n * v.transpose() + v * n.transpose() - Matrix3::identity() * nv;
    let mut a = Matrix4::zeros();
    a[(0, 0)] = nv;
    for j in 0..3 {
        a[(0, j + 1)] = c[j];
        a[(j + 1, 0)] = c[j];
        for k in 0..3 {
            a[(j + 1, k + 1)] = b[(j, k)];
        }
    }
    a
}

/// The rotation of a real quaternion `(w, x, y, z)` of any non-zero length.
fn rotation_of(q: &Vector4<f64>) -> Matrix3<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))
        .to_rotation_matrix()
        .into_inner()
}

// ---------------------------------------------------------------------------------------------
// Monomials of the Macaulay construction.

/// Exponent vectors of the monomials in `(q0, q1, q2, q3)` by degree, and the index maps the
/// Macaulay matrix needs.
struct Monomials {
    /// The 10 quadratic monomials.
    deg2: Vec<[u8; 4]>,
    /// `times22[a][b]`: index among the 35 quartics of `deg2[a]·deg2[b]`.
    times22: [[usize; 10]; 10],
    /// `times3[m][j]`: index among the quartics of (cubic m)·q_j.
    times3: [[usize; 4]; 20],
}

fn monomials_of_degree(d: u8) -> Vec<[u8; 4]> {
    let mut out = Vec::new();
    for e0 in (0..=d).rev() {
        for e1 in (0..=d - e0).rev() {
            for e2 in (0..=d - e0 - e1).rev() {
                out.push([e0, e1, e2, d - e0 - e1 - e2]);
            }
        }
    }
    out
}

fn monomials() -> &'static Monomials {
    static TABLES: OnceLock<Monomials> = OnceLock::new();
    TABLES.get_or_init(|| {
        let deg2 = monomials_of_degree(2);
        let deg3 = monomials_of_degree(3);
        let deg4 = monomials_of_degree(4);
        let index4 = |e: [u8; 4]| deg4.iter().position(|&m| m == e).expect("a quartic");
        let add = |a: [u8; 4], b: [u8; 4]| [0, 1, 2, 3].map(|j| a[j] + b[j]);
        let mut times22 = [[0; 10]; 10];
        for (a, ea) in deg2.iter().enumerate() {
            for (b, eb) in deg2.iter().enumerate() {
                times22[a][b] = index4(add(*ea, *eb));
            }
        }
        let mut times3 = [[0; 4]; 20];
        for (m, em) in deg3.iter().enumerate() {
            for (j, slot) in times3[m].iter_mut().enumerate() {
                let mut e = *em;
                e[j] += 1;
                *slot = index4(e);
            }
        }
        Monomials {
            deg2,
            times22,
            times3,
        }
    })
}

/// The coefficients of `qᵀ A q` on the quadratic monomials (`A` symmetric).
fn quadric_coefficients(a: &Matrix4<f64>) -> [f64; 10] {
    let t = monomials();
    let mut c = [0.0; 10];
    for (k, e) in t.deg2.iter().enumerate() {
        let mut idx = [0usize; 2];
        let mut n = 0;
        for (j, &ej) in e.iter().enumerate() {
            for _ in 0..ej {
                idx[n] = j;
                n += 1;
            }
        }
        c[k] = if idx[0] == idx[1] {
            a[(idx[0], idx[0])]
        } else {
            2.0 * a[(idx[0], idx[1])]
        };
    }
    c
}

/// Fixed linear forms for the shifts of the null space (pseudo-random, fixed so that the same
/// input gives the same digits). Tried in pairs `(h, g)` until `h` separates the roots well.
const SHIFT_FORMS: [[f64; 4]; 4] = [
    [0.629_447, -0.804_919, 0.811_584, 0.746_026],
    [0.264_718, -0.443_004, 0.093_763, 0.915_014],
    [-0.684_774, 0.941_186, 0.914_334, -0.029_249],
    [0.600_561, -0.716_227, -0.156_477, 0.831_471],
];

/// Projective distance of two non-zero complex vectors: the sine of the angle between the lines.
/// Computed as the length of the part of `b̂` orthogonal to `â`, which keeps small distances
/// accurate (unlike `sqrt(1 − |âᴴb̂|²)`).
fn projective_distance(a: &Vector4<C64>, b: &Vector4<C64>) -> f64 {
    let a = a / C64::from(a.norm());
    let b = b / C64::from(b.norm());
    (b - a * a.dotc(&b)).norm()
}

/// `qᵀ A q` in complex arithmetic.
fn eval_quadric(a: &Matrix4<f64>, q: &Vector4<C64>) -> C64 {
    let aq = a.map(C64::from) * q;
    q.dot(&aq)
}

/// Newton's method in ℂ⁴ on `qᵀ A_i q = 0` (i = 1..3) and the linear normalisation
/// `q̄₀ᵀ q = 1` (`q₀` the start, scaled to unit length): the usual projective Newton. Returns
/// the root scaled to unit length, its residual `max_i |f_i|` and whether it converged.
fn refine_complex(a: &[Matrix4<f64>; 3], start: &Vector4<C64>) -> (Vector4<C64>, f64, bool) {
    let mut q = start / C64::from(start.norm());
    let c = q.map(|z| z.conj());
    let ac = a.map(|m| m.map(C64::from));
    let residual = |q: &Vector4<C64>| {
        let u = q / C64::from(q.norm());
        (0..3)
            .map(|i| eval_quadric(&a[i], &u).norm())
            .fold(0.0, f64::max)
    };
    for _ in 0..40 {
        let mut f = Vector4::<C64>::zeros();
        let mut j = Matrix4::<C64>::zeros();
        for i in 0..3 {
            let aq = ac[i] * q;
            f[i] = q.dot(&aq);
            j.row_mut(i).copy_from(&(aq * C64::from(2.0)).transpose());
        }
        f[3] = c.dot(&q) - C64::from(1.0);
        j.row_mut(3).copy_from(&c.transpose());
        let Some(dq) = j.lu().solve(&f) else { break };
        q -= dq;
        if dq.norm() <= 1e-15 * q.norm() {
            break;
        }
    }
    let r = residual(&q);
    (q / C64::from(q.norm()), r, r <= RESIDUAL_TOLERANCE)
}

/// The 8 common zeros in P³ of three quadrics `qᵀ A_i q`, refined (unit length, arbitrary
/// phase), with the rank numbers of the Macaulay matrix and the convergence of each.
struct QuadricRoots {
    roots: Vec<(Vector4<C64>, f64, bool)>,
    rank_gap: f64,
    null_level: f64,
}

/// All common zeros of three quadrics in P³ by the Macaulay null-space method (module docs).
fn solve_quadrics(a: &[Matrix4<f64>; 3]) -> Result<QuadricRoots, FkError> {
    let t = monomials();
    let coef = a.map(|m| quadric_coefficients(&m));
    // Degree-4 Macaulay matrix, padded with zero rows to 35×35 so the SVD gives all of V.
    let mut mac = DMatrix::<f64>::zeros(35, 35);
    for (i, c) in coef.iter().enumerate() {
        for b in 0..10 {
            for (k, ck) in c.iter().enumerate() {
                mac[(10 * i + b, t.times22[k][b])] += ck;
            }
        }
    }
    let svd = mac
        .try_svd(false, true, f64::EPSILON, 10_000)
        .ok_or(FkError::Eigen {
            reason: "the SVD of the Macaulay matrix did not converge",
        })?;
    let s = &svd.singular_values;
    let scale = s[0];
    let null_dimension = s.iter().filter(|&&x| x <= RANK_TOLERANCE * scale).count();
    let rank_gap = s[26] / scale;
    let null_level = s[27] / scale;
    if null_dimension != BEZOUT_NUMBER {
        return Err(FkError::NotIsolated {
            null_dimension,
            rank_gap,
        });
    }
    let v_t = svd.v_t.ok_or(FkError::Eigen {
        reason: "the SVD returned no right singular vectors",
    })?;
    // Null-space basis N (35×8): its columns span the quartic monomial vectors of the roots.
    let null = v_t.rows(27, BEZOUT_NUMBER).transpose();
    let shifted = |form: &[f64; 4]| {
        DMatrix::<f64>::from_fn(20, BEZOUT_NUMBER, |r, col| {
            (0..4)
                .map(|j| form[j] * null[(t.times3[r][j], col)])
                .sum::<f64>()
        })
    };
    let mut chosen = None;
    for k in 0..SHIFT_FORMS.len() {
        let bh = shifted(&SHIFT_FORMS[k]);
        let Some(sh) = bh.try_svd(true, true, f64::EPSILON, 10_000) else {
            continue;
        };
        let sv = &sh.singular_values;
        if sv[BEZOUT_NUMBER - 1] > 1e-8 * sv[0] {
            let bg = shifted(&SHIFT_FORMS[(k + 1) % SHIFT_FORMS.len()]);
            let (u, v_t) = (sh.u.expect("u"), sh.v_t.expect("v_t"));
            let inv_s = DMatrix::from_diagonal(&sv.map(|x| 1.0 / x));
            let m = v_t.transpose() * inv_s * u.transpose() * bg;
            chosen = Some(SMatrix::<f64, 8, 8>::from_fn(|r, c| m[(r, c)]));
            break;
        }
    }
    let mult = chosen.ok_or(FkError::Eigen {
        reason: "no linear form separates the roots (degree-3 rows rank-deficient)",
    })?;
    let schur =
        nalgebra::linalg::Schur::try_new(mult, f64::EPSILON, 10_000).ok_or(FkError::Eigen {
            reason: "the Schur decomposition of the 8x8 multiplication matrix did not converge",
        })?;
    let eigenvalues = schur.complex_eigenvalues();
    let mult_c = mult.map(C64::from);
    let norm = mult.norm().max(1.0);
    let mut roots = Vec::with_capacity(BEZOUT_NUMBER);
    for lambda in eigenvalues.iter() {
        let y = eigenvector(&mult_c, *lambda, norm).ok_or(FkError::Eigen {
            reason: "inverse iteration for an eigenvector failed",
        })?;
        // u = N y: the quartic monomials of the root, up to scale.
        let u: SVector<C64, 35> =
            SVector::from_fn(|r, _| (0..BEZOUT_NUMBER).map(|l| y[l] * null[(r, l)]).sum::<C64>());
        // q_j ∝ u[m·q_j] for the cubic m with the largest such entries.
        let best = (0..20)
            .max_by(|&m1, &m2| {
                let w = |m: usize| (0..4).map(|j| u[t.times3[m][j]].norm_sqr()).sum::<f64>();
                w(m1).total_cmp(&w(m2))
            })
            .unwrap_or(0);
        let q = Vector4::from_fn(|j, _| u[t.times3[best][j]]);
        roots.push(refine_complex(a, &q));
    }
    Ok(QuadricRoots {
        roots,
        rank_gap,
        null_level,
    })
}

/// An eigenvector of `m` for the eigenvalue `lambda` by inverse iteration with a shift off
/// `lambda` by `1e-11·norm` (three iterations; the shift keeps `m − μI` invertible).
fn eigenvector(m: &SMatrix<C64, 8, 8>, lambda: C64, norm: f64) -> Option<SVector<C64, 8>> {
    for attempt in 1..=3 {
        let eps = 1e-11 * norm * attempt as f64;
        let mu = lambda + C64::new(eps, 0.7 * eps);
        let shifted = m - SMatrix::<C64, 8, 8>::identity() * mu;
        let lu = shifted.lu();
        let mut y = SVector::<C64, 8>::from_fn(|k, _| C64::new(1.0, 0.1 * k as f64));
        let mut ok = true;
        for _ in 0..3 {
            match lu.solve(&y) {
                Some(z) if z.iter().all(|c| c.re.is_finite() && c.im.is_finite()) => {
                    y = z / C64::from(z.norm());
                }
                _ => {
                    ok = false;
                    break;
                }
            }
        }
        if ok {
            return Some(y);
        }
    }
    None
}

// ---------------------------------------------------------------------------------------------
// Newton's method on SO(3), shared by the polish of the roots and the tracker.

/// The outcome of [`correct`].
#[derive(Debug, Clone, Copy, PartialEq)]
struct Corrected {
    rotation: Matrix3<f64>,
    residual: f64,
    /// Sum of the Newton steps' angles, rad.
    moved: f64,
    converged: bool,
}

/// Newton's method for `f_i(R) = n_i · R v_i = 0` on the rotation group: `δω = M⁻¹ f`,
/// `R ← exp([δω]) R`, with `M` the actuation matrix built from `n_i` and `w5i = R v_i`
/// (module docs). Stops when the residual is below `tolerance`, after `max_iterations`, or where
/// `M` is singular.
fn correct(
    mech: &Mechanism,
    n: &[Vector3<f64>; 3],
    start: &Matrix3<f64>,
    tolerance: f64,
    max_iterations: usize,
) -> Corrected {
    let mut r = *start;
    let mut moved = 0.0;
    let mut f = limb_residuals(mech, n, &r);
    for _ in 0..max_iterations {
        if f.amax() <= tolerance {
            break;
        }
        let w5 = [0, 1, 2].map(|i| r * mech.w5_platform(i));
        let Some(step) = actuation_matrix_of(n, &w5).lu().solve(&f) else {
            break;
        };
        r = Rotation3::new(step).into_inner() * r;
        moved += step.norm();
        f = limb_residuals(mech, n, &r);
    }
    let residual = f.amax();
    Corrected {
        rotation: r,
        residual,
        moved,
        converged: residual <= tolerance,
    }
}

/// How a real root of (1) relates to the actuated angles.
enum RootClass {
    /// Assembled: every limb regular and in reach; the axis signs and the configuration with
    /// the canonical elbows they give.
    Assembled([i8; 3], Box<Configuration>),
    /// Some limb cannot reach.
    Unreachable,
    /// Some limb is singular.
    LimbSingular,
}

/// Limb `limb`'s axes at `r` and its axis sign: `+1` when its canonical joint-2 axis is the
/// one that `theta` (its actuated angle) sets, `−1` when it is the opposite (module docs).
fn limb_axis_sign(
    mech: &Mechanism,
    r: &Matrix3<f64>,
    theta: f64,
    limb: usize,
) -> Result<(crate::kinematics::ik::LimbAxes, i8), IkError> {
    let axes = limb_axes(mech, r, limb)?;
    let same = wrap_angle(actuated_angle(&axes.w1, &axes.w2, limb) - theta).abs()
        <= std::f64::consts::FRAC_PI_2;
    Ok((axes, if same { 1 } else { -1 }))
}

/// The canonical elbows of an assembly whose limbs have the axis signs `signs`: the design's
/// elbow times the sign, per limb (module docs).
pub fn canonical_elbows(design: [Elbow; 3], signs: [i8; 3]) -> [Elbow; 3] {
    [0, 1, 2].map(|i| match (design[i], signs[i] < 0) {
        (e, false) => e,
        (Elbow::Plus, true) => Elbow::Minus,
        (Elbow::Minus, true) => Elbow::Plus,
    })
}

/// Sort a real root of (1) by regularity and reach (module docs).
fn classify(mech: &Mechanism, theta: [f64; 3], r: &Matrix3<f64>) -> RootClass {
    let mut signs = [1i8; 3];
    for (i, th) in theta.iter().enumerate() {
        match limb_axis_sign(mech, r, *th, i) {
            Ok((_, s)) => signs[i] = s,
            Err(_) => return RootClass::LimbSingular,
        }
    }
    let elbows = canonical_elbows(mech.elbows(), signs);
    match inverse_kinematics(&mech.with_elbows(elbows), r) {
        Ok(cfg) => RootClass::Assembled(signs, Box::new(cfg)),
        Err(IkError::Unreachable { .. }) => RootClass::Unreachable,
        Err(_) => RootClass::LimbSingular,
    }
}

/// Forward kinematics: every orientation that the actuated angles `theta` (rad, SPEC §3)
/// assemble, each with the canonical elbows that the design's elbows close it in (module
/// docs), and the account of the 8 roots that shows none is missing.
///
/// ```
/// use uru3::prelude::*;
/// use uru3::kinematics::fk::forward_kinematics;
/// use uru3::kinematics::ik::actuator_angles;
/// let m = Mechanism::spec_reference([Elbow::Plus; 3]);
/// let r = Pose::new(0.3, 0.5, 0.9).rotation();
/// let theta = actuator_angles(&inverse_kinematics(&m, &r).unwrap());
/// let fk = forward_kinematics(&m, theta).unwrap();
/// assert!(fk.certificate.complete());
/// assert!(fk.solutions.iter().any(|s| (s.rotation - r).norm() < 1e-9));
/// ```
pub fn forward_kinematics(mech: &Mechanism, theta: [f64; 3]) -> Result<FkSolutions, FkError> {
    if theta.iter().any(|t| !t.is_finite()) {
        return Err(FkError::NotFinite { theta });
    }
    let n = limb_normals(mech, theta);
    let quadrics = [0, 1, 2].map(|i| limb_quadric(&n[i], &mech.w5_platform(i)));
    let roots = solve_quadrics(&quadrics)?;
    let mut min_separation = f64::INFINITY;
    for (k, a) in roots.roots.iter().enumerate() {
        for b in &roots.roots[k + 1..] {
            min_separation = min_separation.min(projective_distance(&a.0, &b.0));
        }
    }
    let mut cert = FkCertificate {
        bezout: BEZOUT_NUMBER,
        rank_gap: roots.rank_gap,
        null_level: roots.null_level,
        refined: roots.roots.iter().filter(|r| r.2).count(),
        max_residual: roots.roots.iter().map(|r| r.1).fold(0.0, f64::max),
        min_separation,
        real_roots: 0,
        complex_roots: 0,
        assembled: 0,
        flipped: 0,
        unreachable: 0,
        limb_singular: 0,
    };
    // Roots closer than SEPARATION_TOLERANCE are one root, counted with multiplicity. Each is
    // scaled so that the largest entry of the cluster's first member is 1; the cluster stands
    // for the mean. (A real double root comes out as two roots ~1e-8 apart, often a conjugate
    // pair: their mean is real to rounding.)
    let mut clusters: Vec<(Vector4<C64>, usize, Vector4<C64>, usize)> = Vec::new();
    for (q, _, _) in &roots.roots {
        match clusters
            .iter_mut()
            .find(|c| projective_distance(&c.0, q) <= SEPARATION_TOLERANCE)
        {
            Some((_, mult, sum, big)) => {
                *mult += 1;
                *sum += q / q[*big];
            }
            None => {
                let big = q.icamax();
                clusters.push((*q, 1, q / q[big], big));
            }
        }
    }
    // Real roots as rotations, polished on SO(3).
    let mut real: Vec<(Corrected, usize)> = Vec::new();
    for (_, multiplicity, sum, _) in clusters {
        let z = sum / C64::from(multiplicity as f64);
        if z.iter().map(|c| c.im.abs()).fold(0.0, f64::max) > REAL_TOLERANCE {
            cert.complex_roots += multiplicity;
            continue;
        }
        let r0 = rotation_of(&z.map(|c| c.re));
        let mut polished = correct(mech, &n, &r0, RESIDUAL_TOLERANCE, 8);
        if !polished.converged {
            // At a double root M is singular: keep the better of the two.
            let unpolished = limb_residuals(mech, &n, &r0).amax();
            if unpolished < polished.residual {
                polished = Corrected {
                    rotation: r0,
                    residual: unpolished,
                    moved: 0.0,
                    converged: false,
                };
            }
        }
        real.push((polished, multiplicity));
    }
    cert.real_roots = real.len();
    let mut solutions = Vec::new();
    for (c, multiplicity) in real {
        match classify(mech, theta, &c.rotation) {
            RootClass::Assembled(axis_signs, cfg) => {
                let s = singularity_measures(&cfg);
                cert.assembled += 1;
                if axis_signs.contains(&-1) {
                    cert.flipped += 1;
                }
                solutions.push(FkSolution {
                    rotation: c.rotation,
                    pose: Pose::from_rotation(&c.rotation),
                    det_q: s.det_q,
                    det_m: s.det_m,
                    signs: signs_of(s.det_q, s.det_m),
                    axis_signs,
                    elbows: canonical_elbows(mech.elbows(), axis_signs),
                    limb_measures: s.limb_measures,
                    elbow_measures: cfg.limbs.map(|l| l.elbow_measure()),
                    residual: c.residual,
                    multiplicity,
                    configuration: *cfg,
                });
            }
            RootClass::Unreachable => cert.unreachable += 1,
            RootClass::LimbSingular => cert.limb_singular += 1,
        }
    }
    solutions.sort_by(|a, b| {
        (a.pose.xi_x, a.pose.xi_z, a.pose.phi)
            .partial_cmp(&(b.pose.xi_x, b.pose.xi_z, b.pose.phi))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    Ok(FkSolutions {
        solutions,
        certificate: cert,
    })
}

// ---------------------------------------------------------------------------------------------
// Tracking one assembly mode along a path of actuated angles.

/// Settings of the [`Tracker`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackOptions {
    /// Residual `max |n_i·R v_i|` that ends the corrector.
    pub tolerance: f64,
    /// Most corrector iterations per step.
    pub corrector_iterations: usize,
    /// Smallest step, as a fraction `2^-max_halvings` of the segment between two path samples.
    pub max_halvings: u32,
    /// Smallest admissible `|det M|` along the path (actuation singularity below).
    pub min_det_m: f64,
    /// Smallest admissible `|det Q|` along the path (constraint singularity below).
    pub min_det_q: f64,
    /// Largest rotation (rad) by which the start may be corrected onto the first sample.
    pub max_start_correction: f64,
}

impl Default for TrackOptions {
    /// Tolerance 1e-13, 8 corrector iterations, 30 halvings, determinant floors 1e-6, start
    /// correction up to 1e-3 rad.
    fn default() -> Self {
        Self {
            tolerance: RESIDUAL_TOLERANCE,
            corrector_iterations: 8,
            max_halvings: 30,
            min_det_m: 1e-6,
            min_det_q: 1e-6,
            max_start_correction: 1e-3,
        }
    }
}

/// Why the tracker cannot continue. `step` is the 0-based index of the path sample being
/// approached; `fraction` where along the segment from the previous sample (0..1] the rejected
/// point lies (after step halving, just past the last point reached).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrackError {
    /// An actuated angle of the sample is NaN or infinite.
    #[error("step {step}: the actuated angles are not finite")]
    NotFinite {
        /// Sample index.
        step: usize,
    },
    /// The start orientation is not an assembly at the first sample.
    #[error(
        "step 0: the start orientation is not an assembly of the first actuated angles: Newton's \
         method moved it by {correction:.3e} rad (at most {allowed:.1e}) to residual {residual:.3e}"
    )]
    Start {
        /// How far the corrector moved the start, rad.
        correction: f64,
        /// The largest admissible correction, rad.
        allowed: f64,
        /// The residual reached.
        residual: f64,
    },
    /// `det M` came within the floor or changed sign: an actuation singularity, where this
    /// assembly mode meets another and cannot be followed.
    #[error(
        "step {step} (at {fraction:.6} of the segment from the previous sample): actuation singularity, \
         det M = {det_m:.3e} (the mode keeps sign {sign})"
    )]
    ActuationSingular {
        /// Sample index.
        step: usize,
        /// Fraction of the segment reached.
        fraction: f64,
        /// `det M` at the rejected point.
        det_m: f64,
        /// Sign the mode keeps.
        sign: i8,
    },
    /// `det Q` came within the floor or changed sign: a constraint singularity.
    #[error(
        "step {step} (at {fraction:.6} of the segment from the previous sample): constraint \
         singularity, det Q = {det_q:.3e} (the mode keeps sign {sign})"
    )]
    ConstraintSingular {
        /// Sample index.
        step: usize,
        /// Fraction of the segment reached.
        fraction: f64,
        /// `det Q` at the rejected point.
        det_q: f64,
        /// Sign the mode keeps.
        sign: i8,
    },
    /// A limb lost its reach.
    #[error(
        "step {step} (at {fraction:.6} of the segment from the previous sample): limb {limb_number} \
         cannot reach, |U2 - U1| = {distance:.6} is outside [{min:.6}, {max:.6}]"
    )]
    Unreachable {
        /// Sample index.
        step: usize,
        /// Fraction of the segment reached.
        fraction: f64,
        /// Limb number 1–3.
        limb_number: usize,
        /// `|U2 − U1|`.
        distance: f64,
        /// `|l2 − l3|`.
        min: f64,
        /// `l2 + l3`.
        max: f64,
    },
    /// A limb became singular (`w1 ∥ w5`) or its joint-2 axis flipped through one.
    #[error(
        "step {step} (at {fraction:.6} of the segment from the previous sample): limb {limb_number} \
         is singular, |w1 x w5| = {measure:.3e}"
    )]
    LimbSingular {
        /// Sample index.
        step: usize,
        /// Fraction of the segment reached.
        fraction: f64,
        /// Limb number 1–3.
        limb_number: usize,
        /// `|w1 × w5|`.
        measure: f64,
    },
    /// The corrector did not converge even on the smallest step.
    #[error(
        "step {step} (at {fraction:.6} of the segment from the previous sample): the corrector did not \
         converge on the smallest step (residual {residual:.3e})"
    )]
    NoConvergence {
        /// Sample index.
        step: usize,
        /// Fraction of the segment reached.
        fraction: f64,
        /// Residual reached.
        residual: f64,
    },
}

/// One tracked sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackPoint {
    /// Actuated angles of the sample, rad.
    pub theta: [f64; 3],
    /// Platform rotation.
    pub rotation: Matrix3<f64>,
    /// Z-X-Z angles of the rotation.
    pub pose: Pose,
    /// Canonical `det Q` (SPEC §2).
    pub det_q: f64,
    /// Canonical `det M` (SPEC §2).
    pub det_m: f64,
}

/// Below this `|det M|` a corrector failure on the smallest step is reported as an actuation
/// singularity rather than as a convergence failure.
const FOLD_DET_M: f64 = 1e-3;

/// Why a step was rejected (before the step index is attached).
enum Rejection {
    Actuation(f64),
    Constraint(f64),
    NoConvergence(f64),
    Unreachable {
        limb_number: usize,
        distance: f64,
        min: f64,
        max: f64,
    },
    LimbSingular {
        limb_number: usize,
        measure: f64,
    },
}

/// Follows one assembly mode (axis signs, hence canonical elbows, and the signs of the
/// canonical `det Q`, `det M`) of the design along a path of actuated angles. Consecutive
/// samples are joined by the shorter arc of each actuated angle. An axis sign can only change
/// through a limb singularity (`w1 ∥ w5`), which ends the path.
#[derive(Debug, Clone)]
pub struct Tracker<'a> {
    mech: &'a Mechanism,
    options: TrackOptions,
    theta: [f64; 3],
    rotation: Matrix3<f64>,
    axis_signs: [i8; 3],
    signs: Signs,
    step: usize,
}

impl<'a> Tracker<'a> {
    /// Start at the actuated angles `theta0` from the orientation `start`, which Newton's
    /// method corrects onto an assembly of `theta0` (by at most `max_start_correction`). Its
    /// axis signs and the signs of `det Q` and `det M` there are the mode that is kept.
    pub fn new(
        mech: &'a Mechanism,
        theta0: [f64; 3],
        start: &Matrix3<f64>,
        options: TrackOptions,
    ) -> Result<(Self, TrackPoint), TrackError> {
        if theta0.iter().any(|t| !t.is_finite()) || start.iter().any(|x| !x.is_finite()) {
            return Err(TrackError::NotFinite { step: 0 });
        }
        let n = limb_normals(mech, theta0);
        let c = correct(mech, &n, start, options.tolerance, 20);
        if !c.converged || c.moved > options.max_start_correction {
            return Err(TrackError::Start {
                correction: c.moved,
                allowed: options.max_start_correction,
                residual: c.residual,
            });
        }
        let mut axis_signs = [1i8; 3];
        for (i, th) in theta0.iter().enumerate() {
            if let Ok((_, s)) = limb_axis_sign(mech, &c.rotation, *th, i) {
                axis_signs[i] = s;
            }
        }
        let mut t = Self {
            mech,
            options,
            theta: theta0,
            rotation: c.rotation,
            axis_signs,
            signs: Signs { det_q: 1, det_m: 1 },
            step: 0,
        };
        let (det_q, det_m) = t
            .check(&c.rotation, &n, theta0, false)
            .map_err(|e| t.error(e, 0.0))?;
        t.signs = signs_of(det_q, det_m);
        t.check(&c.rotation, &n, theta0, true)
            .map_err(|e| t.error(e, 0.0))?;
        let p0 = t.point();
        Ok((t, p0))
    }

    /// The signs of the canonical `det Q` and `det M` that this tracker keeps.
    pub fn signs(&self) -> Signs {
        self.signs
    }

    /// The axis signs that this tracker keeps ([`FkSolution::axis_signs`]).
    pub fn axis_signs(&self) -> [i8; 3] {
        self.axis_signs
    }

    /// The canonical elbows of the mode followed ([`FkSolution::elbows`]).
    pub fn elbows(&self) -> [Elbow; 3] {
        canonical_elbows(self.mech.elbows(), self.axis_signs)
    }

    /// `s1·s2·s3`: the factor from determinants built on the actuator axes `n_i` to the
    /// canonical ones (module docs).
    fn axis_parity(&self) -> f64 {
        self.axis_signs.iter().map(|&s| f64::from(s)).product()
    }

    /// The current rotation.
    pub fn rotation(&self) -> Matrix3<f64> {
        self.rotation
    }

    fn point(&self) -> TrackPoint {
        let n = limb_normals(self.mech, self.theta);
        let w5 = [0, 1, 2].map(|i| self.rotation * self.mech.w5_platform(i));
        TrackPoint {
            theta: self.theta,
            rotation: self.rotation,
            pose: Pose::from_rotation(&self.rotation),
            det_q: self.axis_parity() * constraint_matrix_of(&n).determinant(),
            det_m: self.axis_parity() * actuation_matrix_of(&n, &w5).determinant(),
        }
    }

    fn error(&self, r: Rejection, fraction: f64) -> TrackError {
        let step = self.step;
        match r {
            Rejection::Actuation(det_m) => TrackError::ActuationSingular {
                step,
                fraction,
                det_m,
                sign: self.signs.det_m,
            },
            Rejection::Constraint(det_q) => TrackError::ConstraintSingular {
                step,
                fraction,
                det_q,
                sign: self.signs.det_q,
            },
            Rejection::NoConvergence(residual) => TrackError::NoConvergence {
                step,
                fraction,
                residual,
            },
            Rejection::Unreachable {
                limb_number,
                distance,
                min,
                max,
            } => TrackError::Unreachable {
                step,
                fraction,
                limb_number,
                distance,
                min,
                max,
            },
            Rejection::LimbSingular {
                limb_number,
                measure,
            } => TrackError::LimbSingular {
                step,
                fraction,
                limb_number,
                measure,
            },
        }
    }

    /// A corrector that fails on the smallest step next to a nearly singular `M` has met a
    /// fold of the mode (two assemblies merge and leave the reals): an actuation singularity.
    fn diagnose(&self, reason: Rejection) -> Rejection {
        match reason {
            Rejection::NoConvergence(_) => {
                let det_m = self.point().det_m;
                if det_m.abs() < FOLD_DET_M {
                    Rejection::Actuation(det_m)
                } else {
                    reason
                }
            }
            other => other,
        }
    }

    /// Check an assembly candidate: limbs regular with the mode's axis signs at `theta`, in
    /// reach, and (when `mode`) the canonical determinants above their floors with the mode's
    /// signs. Returns the canonical `(det Q, det M)`.
    fn check(
        &self,
        r: &Matrix3<f64>,
        n: &[Vector3<f64>; 3],
        theta: [f64; 3],
        mode: bool,
    ) -> Result<(f64, f64), Rejection> {
        let mech = self.mech;
        for (i, th) in theta.iter().enumerate() {
            let (axes, sign) = limb_axis_sign(mech, r, *th, i).map_err(|e| match e {
                IkError::LimbSingular {
                    limb_number,
                    measure,
                } => Rejection::LimbSingular {
                    limb_number,
                    measure,
                },
                _ => Rejection::NoConvergence(f64::INFINITY),
            })?;
            if sign != self.axis_signs[i] {
                // The axis flipped: the path went through w1 ∥ w5.
                return Err(Rejection::LimbSingular {
                    limb_number: i + 1,
                    measure: axes.limb_measure,
                });
            }
            if let Err(IkError::Unreachable {
                limb_number,
                distance,
                min,
                max,
            }) = middle_joints(mech, &axes, i)
            {
                return Err(Rejection::Unreachable {
                    limb_number,
                    distance,
                    min,
                    max,
                });
            }
        }
        let w5 = [0, 1, 2].map(|i| r * mech.w5_platform(i));
        let det_m = self.axis_parity() * actuation_matrix_of(n, &w5).determinant();
        let det_q = self.axis_parity() * constraint_matrix_of(n).determinant();
        if mode {
            if det_m.abs() < self.options.min_det_m || sign_of(det_m) != self.signs.det_m {
                return Err(Rejection::Actuation(det_m));
            }
            if det_q.abs() < self.options.min_det_q || sign_of(det_q) != self.signs.det_q {
                return Err(Rejection::Constraint(det_q));
            }
        }
        Ok((det_q, det_m))
    }

    /// One predictor-corrector step from `theta_a` (the current rotation) to `theta_b`.
    fn try_step(
        &self,
        theta_a: [f64; 3],
        theta_b: [f64; 3],
    ) -> Result<Matrix3<f64>, (Rejection, bool)> {
        let mech = self.mech;
        let r = self.rotation;
        let n_a = limb_normals(mech, theta_a);
        let w5 = [0, 1, 2].map(|i| r * mech.w5_platform(i));
        let m = actuation_matrix_of(&n_a, &w5);
        // Tangent: M ω = diag(w1i·m_i) Δθ.
        let rhs = Vector3::from_fn(|i, _| {
            let mi = m.row(i).transpose();
            mech.w1(i).dot(&mi) * (theta_b[i] - theta_a[i])
        });
        let omega = m
            .lu()
            .solve(&rhs)
            .ok_or((Rejection::Actuation(m.determinant()), true))?;
        let predicted = Rotation3::new(omega).into_inner() * r;
        let n_b = limb_normals(mech, theta_b);
        let c = correct(
            mech,
            &n_b,
            &predicted,
            self.options.tolerance,
            self.options.corrector_iterations,
        );
        if !c.converged {
            return Err((Rejection::NoConvergence(c.residual), true));
        }
        // A corrector that moves as far as the predictor did may have jumped to another branch.
        if c.moved > 0.25 * omega.norm() + 1e-10 {
            return Err((Rejection::NoConvergence(c.residual), true));
        }
        // Reach and limb singularities are properties of the path, not of the step: no halving.
        match self.check(&c.rotation, &n_b, theta_b, true) {
            Ok(_) => Ok(c.rotation),
            Err(e @ (Rejection::Unreachable { .. } | Rejection::LimbSingular { .. })) => {
                Err((e, false))
            }
            Err(e) => Err((e, true)),
        }
    }

    /// Follow the mode to the next sample `theta` (rad).
    pub fn advance(&mut self, theta: [f64; 3]) -> Result<TrackPoint, TrackError> {
        self.step += 1;
        if theta.iter().any(|t| !t.is_finite()) {
            return Err(TrackError::NotFinite { step: self.step });
        }
        let from = self.theta;
        let delta = [0, 1, 2].map(|i| wrap_angle(theta[i] - from[i]));
        let at = |s: f64| [0, 1, 2].map(|i| from[i] + s * delta[i]);
        let min_step = 0.5f64.powi(self.options.max_halvings as i32);
        let (mut s, mut h) = (0.0f64, 1.0f64);
        while s < 1.0 {
            let ds = h.min(1.0 - s);
            let next = if s + ds >= 1.0 { 1.0 } else { s + ds };
            match self.try_step(at(s), at(next)) {
                Ok(r) => {
                    // One Newton step of the polar decomposition keeps R orthogonal.
                    self.rotation = 1.5 * r - 0.5 * r * r.transpose() * r;
                    self.theta = at(next);
                    s = next;
                    h = (2.0 * h).min(1.0);
                }
                Err((reason, retry)) => {
                    h *= 0.5;
                    if !retry || h < min_step {
                        return Err(self.error(self.diagnose(reason), next));
                    }
                }
            }
        }
        self.theta = theta;
        Ok(self.point())
    }
}

/// Track one assembly mode along the path `theta` (at least one sample) from the orientation
/// `start` near an assembly of `theta[0]`: one [`TrackPoint`] per sample.
pub fn track_path(
    mech: &Mechanism,
    theta: &[[f64; 3]],
    start: &Matrix3<f64>,
    options: TrackOptions,
) -> Result<Vec<TrackPoint>, TrackError> {
    let Some((first, rest)) = theta.split_first() else {
        return Ok(Vec::new());
    };
    let (mut tracker, p0) = Tracker::new(mech, *first, start, options)?;
    let mut out = Vec::with_capacity(theta.len());
    out.push(p0);
    for th in rest {
        out.push(tracker.advance(*th)?);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::ik::{actuator_angles, inverse_kinematics_at};
    use crate::model::mechanism::Elbow;
    use crate::test_support::{arb_case, proptest_config, reference_mechanism};
    use proptest::prelude::*;
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    use std::collections::BTreeMap;
    use std::f64::consts::{PI, TAU};

    /// The actuated angles of any rotation where the limbs are regular, reach or not: the
    /// canonical axes of IK (SPEC §3) without the middle joints.
    fn theta_of(m: &Mechanism, r: &Matrix3<f64>) -> Option<[f64; 3]> {
        let mut t = [0.0; 3];
        for (i, ti) in t.iter_mut().enumerate() {
            let axes = limb_axes(m, r, i).ok()?;
            *ti = actuated_angle(&axes.w1, &axes.w2, i);
        }
        Some(t)
    }

    /// The design of `examples/reference.toml` (SPEC §6), its constants as written there.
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

    /// Every solution must give back the actuated angles through the closed-form IK (SPEC §3)
    /// with its canonical elbows, up to `π` exactly on the limbs whose axis sign is −1; and,
    /// independently of the canonical labels, each limb must close at `theta` with the
    /// design's own elbow measured from the actuator's joint-2 axis `n_i`:
    /// `J3 = U1 + a·d/D + e_i·b·(n_i × d/D)` (module docs).
    fn assert_solutions_give_back(m: &Mechanism, theta: [f64; 3], fk: &FkSolutions) {
        let n = limb_normals(m, theta);
        for s in &fk.solutions {
            let cfg = inverse_kinematics(&m.with_elbows(s.elbows), &s.rotation)
                .expect("a solution is reachable");
            assert_eq!(cfg, s.configuration);
            let back = actuator_angles(&cfg);
            for i in 0..3 {
                let shift = if s.axis_signs[i] < 0 { PI } else { 0.0 };
                let d = wrap_angle(back[i] - theta[i] - shift).abs();
                assert!(
                    d < 1e-9,
                    "limb {}: IK gives {} for {} (axis sign {})",
                    i + 1,
                    back[i],
                    theta[i],
                    s.axis_signs[i]
                );
                let l = &cfg.limbs[i];
                let dv = l.u2 - l.u1;
                let dist = dv.norm();
                let a = (m.l2().powi(2) - m.l3().powi(2) + dist * dist) / (2.0 * dist);
                let b = (m.l2().powi(2) - a * a).max(0.0).sqrt();
                let e = m.elbows()[i].sign();
                let j3 = l.u1 + a * dv / dist + e * b * n[i].cross(&(dv / dist));
                assert!(
                    (j3 - l.j3).norm() < 1e-9 * m.l2().max(1.0),
                    "limb {}: the design's elbow about n_i puts J3 at {j3:?}, the solution at {:?}",
                    i + 1,
                    l.j3
                );
            }
            assert!(s.residual < 1e-12);
            let q = singularity_measures(&cfg);
            assert_eq!((q.det_q, q.det_m), (s.det_q, s.det_m));
            // Every elbow triple closes the loops at the same orientation and angles.
            for bits in 0..8 {
                let e = [0, 1, 2].map(|i| {
                    if bits >> i & 1 == 1 {
                        Elbow::Plus
                    } else {
                        Elbow::Minus
                    }
                });
                let cfg = inverse_kinematics(&m.with_elbows(e), &s.rotation).unwrap();
                let back = actuator_angles(&cfg);
                assert!((0..3).all(|i| {
                    let d = wrap_angle(back[i] - theta[i]).abs();
                    d < 1e-9 || (PI - d).abs() < 1e-9
                }));
            }
        }
    }

    proptest! {
        #![proptest_config(proptest_config(256))]
        /// `qᵀAq = |q|²·n·R(q)v` against nalgebra's quaternion rotation.
        #[test]
        fn quadric_is_the_limb_equation(q in prop::array::uniform4(-1.0f64..1.0),
                                        n in prop::array::uniform3(-1.0f64..1.0),
                                        v in prop::array::uniform3(-1.0f64..1.0)) {
            let q = Vector4::from(q);
            prop_assume!(q.norm() > 0.1);
            let (n, v) = (Vector3::from(n), Vector3::from(v));
            let lhs = (q.transpose() * limb_quadric(&n, &v) * q)[0] / q.norm_squared();
            let rhs = n.dot(&(rotation_of(&q) * v));
            prop_assert!((lhs - rhs).abs() < 1e-12, "{} vs {}", lhs, rhs);
        }
    }

    /// Three quadrics with known roots, `p0² = c1 p3²`, `p1² = ∓c2 p3²`, `p2² = c3 p3²` in
    /// coordinates `p = L q` with a random `L`: 8 roots, all real or all complex.
    #[test]
    fn solver_finds_every_root_of_a_known_system() {
        let l = Matrix4::new(
            0.9, 0.2, -0.3, 0.1, -0.4, 1.1, 0.25, 0.3, 0.15, -0.35, 0.8, -0.2, 0.3, 0.1, 0.45, 1.2,
        );
        let l_inv = l.try_inverse().unwrap();
        let (c1, c2, c3) = (0.7, 1.9, 0.4);
        for sign in [1.0, -1.0] {
            let diag = |k: usize, c: f64| {
                let mut d = Matrix4::zeros();
                d[(k, k)] = 1.0;
                d[(3, 3)] = -c;
                l.transpose() * d * l
            };
            let a = [diag(0, c1), diag(1, sign * c2), diag(2, c3)];
            let roots = solve_quadrics(&a).unwrap();
            assert!(roots.rank_gap > 1e-6 && roots.null_level < 1e-13);
            let sqrt_c = |c: f64| {
                if c >= 0.0 {
                    C64::new(c.sqrt(), 0.0)
                } else {
                    C64::new(0.0, (-c).sqrt())
                }
            };
            for k in 0..8 {
                let s = |bit: usize| if k >> bit & 1 == 1 { 1.0 } else { -1.0 };
                let p = Vector4::new(
                    sqrt_c(c1) * s(0),
                    sqrt_c(sign * c2) * s(1),
                    sqrt_c(c3) * s(2),
                    C64::from(1.0),
                );
                let q = l_inv.map(C64::from) * p;
                let near = roots
                    .roots
                    .iter()
                    .map(|r| projective_distance(&r.0, &q))
                    .fold(f64::INFINITY, f64::min);
                assert!(near < 1e-12, "root {k} (sign {sign}): nearest at {near:e}");
            }
            assert!(roots.roots.iter().all(|r| r.2));
        }
    }

    /// A curve of common zeros is reported, not solved.
    #[test]
    fn dependent_equations_are_not_isolated() {
        let m = reference_mechanism([Elbow::Plus; 3]);
        let n = limb_normals(&m, [0.3, -1.0, 2.0]);
        let a1 = limb_quadric(&n[0], &m.w5_platform(0));
        let a2 = limb_quadric(&n[1], &m.w5_platform(1));
        match solve_quadrics(&[a1, a2, a1 + a2 * 0.5]) {
            Err(FkError::NotIsolated { null_dimension, .. }) => assert!(null_dimension > 8),
            other => panic!(
                "expected NotIsolated, got {:?}",
                other.map(|r| r.roots.len())
            ),
        }
        assert!(matches!(
            forward_kinematics(&m, [0.1, f64::NAN, 0.0]),
            Err(FkError::NotFinite { .. })
        ));
    }

    /// Issue 6: for 1 000 random reachable poses (500 of the reference design file, 500 of
    /// random designs), IK then FK returns the original rotation among its solutions to 1e-9
    /// (Frobenius), every solution gives back the actuated angles through IK, and the count is
    /// certified. Prints the distribution of solution counts (`--nocapture`).
    #[test]
    fn round_trip_ik_then_fk() {
        let reference = reference_design();
        let mut runner = TestRunner::new(proptest_config(1000));
        let random_designs = arb_case();
        let pose = (0.0f64..TAU, 0.0f64..1.3, -PI..PI);
        let mut cases = Vec::new();
        while cases.len() < 1000 {
            let (m, p) = if cases.len() < 500 {
                let (z, x, ph) = pose.new_tree(&mut runner).unwrap().current();
                (reference, Pose::new(z, x, ph))
            } else {
                random_designs.new_tree(&mut runner).unwrap().current()
            };
            if let Ok(cfg) = inverse_kinematics_at(&m, &p) {
                cases.push((m, cfg));
            }
        }
        // Histograms [reference design, random designs]: assembled solutions, real roots.
        let mut assembled: [BTreeMap<usize, usize>; 2] = Default::default();
        let mut real: [BTreeMap<usize, usize>; 2] = Default::default();
        let (mut worst, mut incomplete) = (0.0f64, 0);
        for (k, (m, cfg)) in cases.iter().enumerate() {
            let theta = actuator_angles(cfg);
            let fk = forward_kinematics(m, theta).unwrap();
            let err = fk
                .solutions
                .iter()
                .map(|s| (s.rotation - cfg.rotation).norm())
                .fold(f64::INFINITY, f64::min);
            let det_m = singularity_measures(cfg).det_m;
            assert!(
                err < 1e-9,
                "{m:?} at {:?} (det M {det_m:e}): nearest solution {err:e}, {:?}",
                Pose::from_rotation(&cfg.rotation),
                fk.certificate
            );
            worst = worst.max(err);
            assert_solutions_give_back(m, theta, &fk);
            if !fk.certificate.complete() {
                incomplete += 1;
            }
            *assembled[k / 500].entry(fk.solutions.len()).or_default() += 1;
            *real[k / 500].entry(fk.certificate.real_roots).or_default() += 1;
            let c = &fk.certificate;
            assert_eq!(c.real_roots + c.complex_roots, 8);
            assert_eq!(
                c.complex_roots % 2,
                0,
                "complex roots come in conjugate pairs"
            );
            assert_eq!(c.assembled, fk.solutions.len());
            assert_eq!(c.real_roots, c.assembled + c.unreachable + c.limb_singular);
        }
        for (g, name) in ["reference design", "random designs"].iter().enumerate() {
            println!("{name}: assembled solutions per case {:?}", assembled[g]);
            println!("{name}: real roots of (1) per case {:?}", real[g]);
        }
        println!("worst round-trip error {worst:e}; incomplete certificates {incomplete}");
        assert_eq!(incomplete, 0);
    }

    /// Actuated angles that are not from IK (any triple): every solution still gives them back.
    #[test]
    fn random_actuator_angles_solutions_give_back_theta() {
        let m = reference_design();
        let mut runner = TestRunner::new(proptest_config(200));
        let strat = prop::array::uniform3(-PI..PI);
        let mut counts: BTreeMap<usize, usize> = BTreeMap::new();
        for _ in 0..200 {
            let theta = strat.new_tree(&mut runner).unwrap().current();
            let fk = forward_kinematics(&m, theta).unwrap();
            assert!(fk.certificate.complete(), "{theta:?}: {:?}", fk.certificate);
            assert_solutions_give_back(&m, theta, &fk);
            *counts.entry(fk.solutions.len()).or_default() += 1;
        }
        println!("random theta, assembled solutions per case: {counts:?}");
    }

    /// Brute force, independent of the algebra: Newton's method from 4 000 rotations spread
    /// over SO(3), with steps capped at 0.4 rad, collects every real root of (1) it reaches;
    /// FK must have found the same rotations, no more and no fewer.
    #[test]
    fn brute_force_sampling_of_so3_finds_the_same_roots() {
        let m = reference_design();
        let mut thetas: Vec<[f64; 3]> = [
            Pose::new(0.3, 0.5, 0.9),
            Pose::new(2.0, 1.1, -0.4),
            Pose::new(4.5, 0.05, 1.2),
        ]
        .iter()
        .map(|p| actuator_angles(&inverse_kinematics_at(&m, p).unwrap()))
        .collect();
        thetas.extend([[0.4, -2.1, 1.3], [-1.0, 0.2, 2.8], [2.5, 2.5, -0.7]]);
        // Low-discrepancy unit quaternions (Shoemake's map of a Halton-like sequence).
        let samples: Vec<Matrix3<f64>> = (0..4000)
            .map(|k| {
                let frac = |x: f64| x - x.floor();
                let (u1, u2, u3) = (
                    frac(0.5 + k as f64 * 0.754_877_666),
                    frac(0.5 + k as f64 * 0.569_840_291),
                    frac(0.5 + k as f64 * 0.362_249_3),
                );
                let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
                let q = Vector4::new(
                    a * (TAU * u2).sin(),
                    a * (TAU * u2).cos(),
                    b * (TAU * u3).sin(),
                    b * (TAU * u3).cos(),
                );
                rotation_of(&q)
            })
            .collect();
        for theta in thetas {
            let n = limb_normals(&m, theta);
            let mut found: Vec<Matrix3<f64>> = Vec::new();
            for r0 in &samples {
                let mut r = *r0;
                for _ in 0..60 {
                    let f = limb_residuals(&m, &n, &r);
                    if f.amax() < 1e-14 {
                        break;
                    }
                    let w5 = [0, 1, 2].map(|i| r * m.w5_platform(i));
                    let Some(mut step) = actuation_matrix_of(&n, &w5).lu().solve(&f) else {
                        break;
                    };
                    if step.norm() > 0.4 {
                        step *= 0.4 / step.norm();
                    }
                    r = Rotation3::new(step).into_inner() * r;
                }
                if limb_residuals(&m, &n, &r).amax() < 1e-13
                    && !found.iter().any(|g| (g - r).norm() < 1e-6)
                {
                    found.push(r);
                }
            }
            let fk = forward_kinematics(&m, theta).unwrap();
            assert_eq!(
                found.len(),
                fk.certificate.real_roots,
                "theta {theta:?}: sampling found {} real roots, FK {:?}",
                found.len(),
                fk.certificate
            );
            // Assembled, decided here from the geometry alone (SPEC §3): every limb regular
            // (|w1 × w5| clear of 0) and in reach; the axis sign does not matter.
            let assembled: Vec<_> = found
                .iter()
                .filter(|r| {
                    (0..3).all(|i| {
                        let w1 = m.w1(i);
                        let w5 = *r * m.w5_platform(i);
                        let dist = (m.rho_p() * w5 + m.rho_b() * w1).norm();
                        w1.cross(&w5).norm() > 1e-6
                            && dist <= m.l2() + m.l3()
                            && dist >= (m.l2() - m.l3()).abs()
                    })
                })
                .collect();
            assert_eq!(assembled.len(), fk.solutions.len(), "theta {theta:?}");
            for r in assembled {
                assert!(fk.solutions.iter().any(|s| (s.rotation - r).norm() < 1e-9));
            }
            println!(
                "theta {theta:?}: {} real roots, {} assembled",
                found.len(),
                fk.solutions.len()
            );
        }
    }

    /// Issue 12's example, computed independently by a Gröbner basis: design psi = zeta =
    /// atan(1/√2), rb = 0.8, rp = 1, l2 = l3 = 3, at the actuated angles of the orientation
    /// with quaternion ∝ (1, 1/5, −1/3, 1/7). The 8 roots are 4 genuine real assemblies (three
    /// of them with some limb's axis sign −1, closing it with the other elbow) and 4
    /// limb-singular roots, which stay rejected.
    #[test]
    fn every_real_assembly_of_the_groebner_example_is_listed() {
        let angle = (1.0f64 / 2.0f64.sqrt()).atan();
        let expected = [
            [0.9239, 0.1848, -0.3080, 0.1320],
            [0.2185, 0.4617, 0.8139, -0.2770],
            [0.2170, -0.6483, 0.4927, 0.5383],
            [-0.2271, 0.5766, 0.0011, 0.7849],
        ];
        for bits in 0..8 {
            let e = [0, 1, 2].map(|i| {
                if bits >> i & 1 == 1 {
                    Elbow::Minus
                } else {
                    Elbow::Plus
                }
            });
            let m = Mechanism::try_new(1.0, 0.8, angle, angle, 3.0, 3.0, e).unwrap();
            let r = rotation_of(&Vector4::new(1.0, 1.0 / 5.0, -1.0 / 3.0, 1.0 / 7.0));
            let theta = actuator_angles(&inverse_kinematics(&m, &r).unwrap());
            let fk = forward_kinematics(&m, theta).unwrap();
            let c = &fk.certificate;
            assert_eq!(fk.solutions.len(), 4, "elbows {e:?}: {c:?}");
            assert_eq!((c.assembled, c.limb_singular, c.unreachable), (4, 4, 0));
            assert_eq!(c.real_roots + c.complex_roots, 8);
            assert!(c.flipped >= 1, "{c:?}");
            for q in expected {
                let q = Vector4::from(q).normalize();
                let hit = fk.solutions.iter().any(|s| {
                    let u = UnitQuaternion::from_matrix(&s.rotation);
                    let v = Vector4::new(u.w, u.i, u.j, u.k);
                    v.dot(&q).abs() > 1.0 - 1e-7
                });
                assert!(hit, "elbows {e:?}: no solution near {q:?}");
            }
            assert_solutions_give_back(&m, theta, &fk);
        }
    }

    /// The tracker starts on an assembly whose limb closes with the other elbow (axis sign
    /// −1) and follows it: at every sample the tracked orientation is one of FK's solutions,
    /// with the same axis signs and canonical determinants.
    #[test]
    fn tracker_follows_an_assembly_with_a_flipped_axis() {
        let angle = (1.0f64 / 2.0f64.sqrt()).atan();
        let m = Mechanism::try_new(1.0, 0.8, angle, angle, 3.0, 3.0, [Elbow::Plus; 3]).unwrap();
        let r = rotation_of(&Vector4::new(1.0, 1.0 / 5.0, -1.0 / 3.0, 1.0 / 7.0));
        let theta0 = actuator_angles(&inverse_kinematics(&m, &r).unwrap());
        let fk = forward_kinematics(&m, theta0).unwrap();
        let start = fk
            .solutions
            .iter()
            .find(|s| s.axis_signs.contains(&-1))
            .expect("a flipped assembly");
        let path: Vec<[f64; 3]> = (0..=20)
            .map(|k| {
                let t = 0.002 * k as f64;
                [theta0[0] + t, theta0[1] - t, theta0[2] + 0.5 * t]
            })
            .collect();
        let (mut tracker, p0) =
            Tracker::new(&m, path[0], &start.rotation, TrackOptions::default()).unwrap();
        assert_eq!(tracker.axis_signs(), start.axis_signs);
        assert_eq!(tracker.elbows(), start.elbows);
        assert!((p0.det_q - start.det_q).abs() < 1e-9 && (p0.det_m - start.det_m).abs() < 1e-9);
        for th in &path[1..] {
            let p = tracker.advance(*th).unwrap();
            let fk = forward_kinematics(&m, *th).unwrap();
            let s = fk
                .solutions
                .iter()
                .find(|s| (s.rotation - p.rotation).norm() < 1e-9)
                .expect("the tracked orientation is an FK solution");
            assert_eq!(s.axis_signs, start.axis_signs);
            assert!((s.det_q - p.det_q).abs() < 1e-9 && (s.det_m - p.det_m).abs() < 1e-9);
        }
    }

    /// A smooth pose path, its actuated angles by IK, and the tracker from a slightly
    /// disturbed start: the tracked orientations are the path's to 1e-9.
    #[test]
    fn tracker_reproduces_a_smooth_pose_path() {
        let m = reference_design();
        let poses: Vec<Pose> = (0..=200)
            .map(|k| {
                let t = k as f64 / 200.0;
                Pose::new(0.3 + 2.0 * t, 0.5 + 0.3 * (TAU * t).sin(), 0.9 - 0.5 * t)
            })
            .collect();
        let cfgs: Vec<_> = poses
            .iter()
            .map(|p| inverse_kinematics_at(&m, p).unwrap())
            .collect();
        for c in &cfgs {
            let s = singularity_measures(c);
            assert!(s.det_m.abs() > 0.05 && s.det_q.abs() > 0.05);
        }
        let theta: Vec<[f64; 3]> = cfgs.iter().map(actuator_angles).collect();
        let start = Rotation3::new(Vector3::new(3e-7, -2e-7, 4e-7)).into_inner() * cfgs[0].rotation;
        let tracked = track_path(&m, &theta, &start, TrackOptions::default()).unwrap();
        assert_eq!(tracked.len(), poses.len());
        let worst = tracked
            .iter()
            .zip(&cfgs)
            .map(|(t, c)| (t.rotation - c.rotation).norm())
            .fold(0.0, f64::max);
        assert!(worst < 1e-9, "worst tracking error {worst:e}");
        // Coarse samples (every 20th) need the step control and still land on the path.
        let coarse: Vec<[f64; 3]> = theta.iter().step_by(20).copied().collect();
        let tracked = track_path(&m, &coarse, &cfgs[0].rotation, TrackOptions::default()).unwrap();
        for (t, c) in tracked.iter().zip(cfgs.iter().step_by(20)) {
            assert!((t.rotation - c.rotation).norm() < 1e-9);
        }
    }

    /// A pose path that leaves the reach (a design with short legs): the tracker stops at the
    /// first sample out of reach and names the limb that IK names.
    #[test]
    fn tracker_names_the_step_where_reach_is_lost() {
        let m = Mechanism::try_new(
            1.0,
            0.8,
            55f64.to_radians(),
            0.1,
            1.0,
            1.0,
            [Elbow::Plus; 3],
        )
        .unwrap();
        let poses: Vec<Pose> = (0..=100)
            .map(|k| Pose::new(1.0, 0.05 + 0.95 * k as f64 / 100.0, 0.6))
            .collect();
        let first_out = poses
            .iter()
            .position(|p| inverse_kinematics_at(&m, p).is_err())
            .expect("the path leaves the reach");
        let limb = match inverse_kinematics_at(&m, &poses[first_out]) {
            Err(IkError::Unreachable { limb_number, .. }) => limb_number,
            other => panic!("expected unreachable, got {other:?}"),
        };
        assert!(first_out > 2);
        for p in &poses[..first_out] {
            let s = singularity_measures(&inverse_kinematics_at(&m, p).unwrap());
            assert!(s.det_m.abs() > 1e-3 && s.det_q.abs() > 1e-3, "{p:?}");
        }
        let theta: Vec<[f64; 3]> = poses
            .iter()
            .map(|p| theta_of(&m, &p.rotation()).unwrap())
            .collect();
        match track_path(&m, &theta, &poses[0].rotation(), TrackOptions::default()) {
            Err(TrackError::Unreachable {
                step, limb_number, ..
            }) => {
                assert_eq!(step, first_out);
                assert_eq!(limb_number, limb);
            }
            other => panic!("expected unreachable at {first_out}, got {other:?}"),
        }
    }

    /// A point R* of `det M = 0` (bisection along a tilt ray), and a path of actuated angles
    /// through its actuated angles θ* along the normal of the fold. On one side FK has two
    /// solutions near R* (of opposite det M), on the other none: the count changes by two.
    /// Tracking either of the two towards the fold stops there with an actuation singularity.
    #[test]
    fn tracker_stops_at_a_fold_of_the_mode() {
        let m = reference_design();
        let measures = |p: &Pose| {
            inverse_kinematics_at(&m, p)
                .ok()
                .map(|c| singularity_measures(&c))
        };
        let ray = |z: f64, sigma: f64, tilt: f64| {
            crate::model::pose::TiltTorsion {
                azimuth: z,
                tilt,
                torsion: sigma,
            }
            .to_pose()
        };
        // A ray whose det M changes sign between two regular samples.
        let (z, sigma, mut lo, mut hi) = (0..24)
            .flat_map(|a| (0..12).map(move |s| (TAU * a as f64 / 24.0, TAU * s as f64 / 12.0)))
            .find_map(|(z, sigma)| {
                (1..=100).find_map(|k| {
                    let (t0, t1) = (1.3 * (k - 1) as f64 / 100.0, 1.3 * k as f64 / 100.0);
                    let (a, b) = (measures(&ray(z, sigma, t0))?, measures(&ray(z, sigma, t1))?);
                    let regular = |s: &crate::kinematics::singularity::SingularityMeasures| {
                        s.det_q.abs() > 0.05 && s.min_limb_measure() > 0.05
                    };
                    (a.det_m.signum() != b.det_m.signum() && regular(&a) && regular(&b))
                        .then_some((z, sigma, t0, t1))
                })
            })
            .expect("some ray crosses det M = 0");
        let det_m_at = |t: f64| measures(&ray(z, sigma, t)).unwrap().det_m;
        let s_lo = det_m_at(lo).signum();
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if det_m_at(mid).signum() == s_lo {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let cfg = inverse_kinematics_at(&m, &ray(z, sigma, lo)).unwrap();
        let r_star = cfg.rotation;
        assert!(singularity_measures(&cfg).det_m.abs() < 1e-12);
        let theta_star = actuator_angles(&cfg);
        let mm = crate::kinematics::singularity::actuation_matrix(&cfg);
        let svd = mm.svd(true, false);
        let k = svd.singular_values.imin();
        let u = svd.u.unwrap().column(k).into_owned();
        // Normal of the fold in actuator space: ν = diag(w1i·m_i) u with Mᵀu = 0.
        let nu = Vector3::from_fn(|i, _| mm.row(i).transpose().dot(&m.w1(i)) * u[i]).normalize();
        // At θ* itself the two are one double root: reported once, with multiplicity 2, and
        // the count is not certified.
        let at_fold = forward_kinematics(&m, theta_star).unwrap();
        let double = at_fold
            .solutions
            .iter()
            .find(|s| (s.rotation - r_star).norm() < 1e-6)
            .expect("the double root at the fold");
        assert_eq!(double.multiplicity, 2);
        assert!(double.det_m.abs() < 1e-6);
        let reason = at_fold.certificate.incomplete_reason().unwrap();
        assert!(reason.contains("coincide"), "{reason}");
        let eps = 1e-3;
        let near = |theta: [f64; 3]| -> Vec<FkSolution> {
            forward_kinematics(&m, theta)
                .unwrap()
                .solutions
                .into_iter()
                .filter(|s| (s.rotation - r_star).norm() < 0.2)
                .collect()
        };
        let shifted = |d: f64| [0, 1, 2].map(|i| theta_star[i] + d * nu[i]);
        let (inside, outside) = (near(shifted(-eps)), near(shifted(eps)));
        let (inside, dir) = if inside.len() == 2 {
            assert!(outside.is_empty(), "{} beyond the fold", outside.len());
            (inside, 1.0)
        } else {
            assert!(inside.is_empty() && outside.len() == 2);
            (outside, -1.0)
        };
        assert_ne!(inside[0].signs.det_m, inside[1].signs.det_m);
        let path: Vec<[f64; 3]> = (0..=20)
            .map(|k| shifted(dir * (-eps + 2.0 * eps * k as f64 / 20.0)))
            .collect();
        for start in &inside {
            match track_path(&m, &path, &start.rotation, TrackOptions::default()) {
                Err(TrackError::ActuationSingular { step, det_m, .. }) => {
                    assert!(step == 10 || step == 11, "stopped at step {step}");
                    assert!(det_m.abs() < 1e-3);
                }
                other => panic!("expected an actuation singularity, got {other:?}"),
            }
        }
    }

    /// A start that is not an assembly is refused with the correction it would need.
    #[test]
    fn tracker_refuses_a_start_off_the_assembly() {
        let m = reference_design();
        let cfg = inverse_kinematics_at(&m, &Pose::new(0.3, 0.5, 0.9)).unwrap();
        let theta = actuator_angles(&cfg);
        let off = Rotation3::new(Vector3::new(0.05, 0.0, 0.0)).into_inner() * cfg.rotation;
        match Tracker::new(&m, theta, &off, TrackOptions::default()) {
            Err(TrackError::Start { correction, .. }) => assert!(correction > 1e-3),
            other => panic!("expected Start, got {:?}", other.map(|t| t.1)),
        }
    }
}
