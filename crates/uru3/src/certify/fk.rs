//! Certified forward kinematics: for one triple of actuated angles `theta` (rad, CONVENTIONS
//! §3), a proof by interval arithmetic with outward rounding ([`crate::interval`]) of what
//! [`crate::kinematics::fk::forward_kinematics`] claims: that the limb equations have exactly 8
//! complex roots, which of them are real, and which real ones the limbs assemble.
//!
//! **The system.** As in the module docs of [`crate::kinematics::fk`]: the actuated angle sets
//! the joint-2 axis `n_i = cos θ_i·t_i + sin θ_i·(w1i × t_i)` (base axes,
//! [`crate::kinematics::ik::joint2_axis_at`], `t_i` = [`actuator_reference`]), and limb i closes
//! where `f_i(q) = qᵀ A_i q = 0`, `A_i = [[n·v, (v × n)ᵀ], [v × n, −(n·v) I + n vᵀ + v nᵀ]]`
//! (`v = w5ᴾ_i`, [`crate::kinematics::fk::limb_quadric`]), three homogeneous quadrics in the
//! quaternion `q = (w, x, y, z) ∈ P³`. The design's data are the floats the model stores (`w1`,
//! `w5ᴾ`, `ρB`, `ρP`, `l2`, `l3`) and `t_i` as [`actuator_reference`] gives it, taken as exact
//! (as [`crate::certify::pose`] does); `sin θ_i`, `cos θ_i` are enclosed by
//! [`Interval::sin_cos`] and every operation after that is outward rounded, so each entry of
//! `A_i` is an interval holding the true one, and every statement below holds for the true
//! system.
//!
//! **The chart.** Each root is proved in the affine chart of P³ where its largest-modulus
//! coordinate `q_k` of the solver's approximation is fixed to 1 (a real normalisation): the
//! other three coordinates `z ∈ ℂ³` are the unknowns, and `g_i(z) = f_i(q(z))` are 3
//! polynomials in 3 unknowns with Jacobian `∂g_i/∂z_j = 2 (A_i q)_j`. This chart keeps every
//! coordinate of the root at most about 1 in modulus, so the boxes and the Jacobian's
//! enclosure stay narrow for every root; a single random hyperplane `c·q = 1` can pass
//! arbitrarily close to a root and blow its coordinates up. Because the chart is real,
//! complex conjugation maps it to itself, and a projective point is real iff its chart
//! coordinates are.
//!
//! **The proof of a root** (Krawczyk's operator in Rump's form, S. M. Rump, *Verification
//! methods*, Acta Numerica 19, 2010): with `z̃` the approximation, `Y ≈ J(z̃)⁻¹` (floating
//! point, any matrix will do) and a box `X ∋ 0` of offsets, if
//! `K = −Y g(z̃) + (I − Y·J(z̃ + X))·X ⊂ int X`, with `J(z̃ + X)` an enclosure of the Jacobian
//! over the box, then `Y` and every Jacobian in the box are nonsingular and `z̃ + X` holds
//! exactly one zero of `g`, which lies in `z̃ + K`. In rectangular complex interval arithmetic
//! ([`ComplexInterval`]) the operator is, formula for formula, the real Krawczyk operator of
//! the map `ℝ⁶ → ℝ⁶` that `g` is (its real Jacobian is the real form `[[Re J, −Im J], [Im J,
//! Re J]]` of the complex one), so the real theorem applies. `X` is found by ε-inflation
//! (`X ← 1.1·K` plus a few ulps, at most [`MAX_ITERATIONS`] times, never wider than
//! [`MAX_RADIUS`]).
//!
//! **Count complete.** Each proved root is simple (the Jacobian is nonsingular on its box), so
//! it is an isolated point of the common zeros in P³. Two proved boxes `P`, `P'` (each as a
//! vector of 4 complex intervals, 1 at the chart coordinate) are disjoint as sets of projective
//! points when some 2 × 2 minor `P_a P'_b − P_b P'_a` excludes 0 (equal points make every minor
//! vanish); this test does not care whether the two charts are the same. Eight proved, pairwise
//! disjoint boxes are 8 distinct isolated roots. By the refined Bezout theorem (Fulton,
//! *Intersection Theory*, Example 8.4.6: the degrees of the irreducible components of the
//! intersection of hypersurfaces of degrees `d_j` sum to at most `∏ d_j`), three quadrics in
//! P³ have at most `2·2·2 = 8` isolated common points even when they also share a curve; 8
//! distinct isolated points use the whole bound, so there is no other root and no curve of
//! roots: the list is **complete**. When a box fails (a near-double root at an actuation
//! singularity `det M = 0`, or an approximation that is not near a root) or two boxes meet,
//! [`CertifiedFk::complete`] is `false` and [`CertifiedFk::unproved`] says which roots and why.
//!
//! **Real or not.** A root near the real subspace is proved in a box `X` symmetric under
//! conjugation (real centre, imaginary parts `[−s, s]`). The system is real, so the conjugate of
//! its unique zero in `X` is a zero in `X` too: the root is **real**. A proved box whose some
//! imaginary part excludes 0 holds no real point: the root is **non-real**. Otherwise the
//! reality is undecided (said in [`CertifiedFk::unproved`]).
//!
//! **Assembled or not.** For a real root the real parts of its box hold its quaternion; over
//! them (outward rounded) each limb's joint-5 axis `w5i = R(q)·w5ᴾ_i`, with
//! `|q|² R(q) v = (w² − u·u) v + 2(u·v) u + 2w u × v` (`q = (w, u)`), its limb measure
//! `|w1i × w5i|` (CONVENTIONS §2) and `|U2i − U1i|² = ρP² + ρB² + 2ρBρP·(w1i·w5i)`
//! (CONVENTIONS §3, `crate::certify::pose`) are enclosed. As in forward kinematics, a root is
//! **limb-singular** when some limb measure is below
//! [`LIMB_SINGULAR_TOLERANCE`] (an exact zero, `w1 ∥ w5`, cannot be proved by enclosures; below
//! the tool's tolerance can), else **unreachable** when some limb's distance is outside
//! `[|l2 − l3|, l2 + l3]`, else **assembled** (every limb measure at least the tolerance, so
//! regular, and every distance inside, so every limb reaches). Each is proved from the
//! enclosures or the status is [`RootStatus::Undecided`]. The axis sign of each limb,
//! `sign(n_i·(w1i × w5i))` (module docs of [`crate::kinematics::fk`]), is proved where its
//! enclosure excludes 0.
//!
//! The counts of [`CertifiedFk`] are of proved statements: when the result is not complete
//! they are lower bounds.

use crate::interval::Interval;
use crate::kinematics::fk::{quadric_roots, FkError, BEZOUT_NUMBER};
use crate::kinematics::ik::{actuator_reference, LIMB_SINGULAR_TOLERANCE};
use crate::model::mechanism::Mechanism;
use nalgebra::{Complex, Matrix3, Vector3, Vector4};
use std::ops::{Add, Mul, Neg, Sub};

type C64 = Complex<f64>;

/// ε-inflation steps at most per root.
pub const MAX_ITERATIONS: usize = 12;

/// A box of offsets wider than this (half-width of any real or imaginary part, in chart
/// coordinates, which are at most about 1) is given up: the root is not proved.
pub const MAX_RADIUS: f64 = 1e-6;

/// An approximation whose chart coordinates all have imaginary parts below this is first tried
/// as a real root (in a box symmetric under conjugation).
const REAL_GUESS: f64 = 1e-6;

/// A rectangular complex interval `re + i·im`: every complex number whose real part lies in
/// `re` and imaginary part in `im`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ComplexInterval {
    /// The real parts.
    pub re: Interval,
    /// The imaginary parts.
    pub im: Interval,
}

const ZERO: Interval = Interval { lo: 0.0, hi: 0.0 };

impl ComplexInterval {
    /// The point `z` (both parts exact floats).
    pub fn point(z: C64) -> Self {
        Self {
            re: Interval::point(z.re),
            im: Interval::point(z.im),
        }
    }

    /// A real interval.
    pub fn real(x: Interval) -> Self {
        Self { re: x, im: ZERO }
    }

    /// `x·self` for a real interval `x`.
    pub fn scale(self, x: Interval) -> Self {
        Self {
            re: x * self.re,
            im: x * self.im,
        }
    }

    /// Whether 0 lies in it.
    pub fn contains_zero(self) -> bool {
        self.re.contains(0.0) && self.im.contains(0.0)
    }

    /// Whether `z` lies in it.
    pub fn contains(self, z: C64) -> bool {
        self.re.contains(z.re) && self.im.contains(z.im)
    }

    /// Whether it lies in the interior of `o` (both parts strictly inside).
    fn inside_interior(self, o: ComplexInterval) -> bool {
        let strictly = |a: Interval, b: Interval| b.lo < a.lo && a.hi < b.hi;
        strictly(self.re, o.re) && strictly(self.im, o.im)
    }

    /// The larger half-width of the two parts (rounded up).
    pub fn radius(self) -> f64 {
        (0.5 * self.re.width()).max(0.5 * self.im.width()).next_up()
    }

    fn is_finite(self) -> bool {
        [self.re.lo, self.re.hi, self.im.lo, self.im.hi]
            .iter()
            .all(|x| x.is_finite())
    }
}

impl Add for ComplexInterval {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Self {
            re: self.re + o.re,
            im: self.im + o.im,
        }
    }
}

impl Sub for ComplexInterval {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        Self {
            re: self.re - o.re,
            im: self.im - o.im,
        }
    }
}

impl Neg for ComplexInterval {
    type Output = Self;
    fn neg(self) -> Self {
        Self {
            re: -self.re,
            im: -self.im,
        }
    }
}

impl Mul for ComplexInterval {
    type Output = Self;
    /// `(a + ib)(c + id) = (ac − bd) + i(ad + bc)`, each part in interval arithmetic.
    fn mul(self, o: Self) -> Self {
        Self {
            re: self.re * o.re - self.im * o.im,
            im: self.re * o.im + self.im * o.re,
        }
    }
}

const CZERO: ComplexInterval = ComplexInterval { re: ZERO, im: ZERO };

/// The three limb quadrics at one actuation, their matrices enclosed entry by entry (module
/// docs).
#[derive(Debug, Clone, Copy)]
struct Quadrics {
    a: [[[Interval; 4]; 4]; 3],
}

fn ivec(v: Vector3<f64>) -> [Interval; 3] {
    [v.x, v.y, v.z].map(Interval::point)
}

fn idot(a: [Interval; 3], b: [Interval; 3]) -> Interval {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn icross(a: [Interval; 3], b: [Interval; 3]) -> [Interval; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// `n_i = cos θ_i·t_i + sin θ_i·(w1i × t_i)`, enclosed (base axes).
fn normals(mech: &Mechanism, theta: [f64; 3]) -> [[Interval; 3]; 3] {
    [0, 1, 2].map(|i| {
        let t = ivec(actuator_reference(i));
        let w1 = ivec(mech.w1(i));
        let (s, c) = Interval::point(theta[i]).sin_cos();
        let wt = icross(w1, t);
        [0, 1, 2].map(|j| c * t[j] + s * wt[j])
    })
}

impl Quadrics {
    fn new(mech: &Mechanism, n: &[[Interval; 3]; 3]) -> Self {
        let a = [0, 1, 2].map(|i| {
            let n = n[i];
            let v = ivec(mech.w5_platform(i));
            let nv = idot(n, v);
            let c = icross(v, n);
            let mut a = [[ZERO; 4]; 4];
            a[0][0] = nv;
            for j in 0..3 {
                a[0][j + 1] = c[j];
                a[j + 1][0] = c[j];
                for k in 0..3 {
                    let mut b = n[j] * v[k] + v[j] * n[k];
                    if j == k {
                        b = b - nv;
                    }
                    a[j + 1][k + 1] = b;
                }
            }
            a
        });
        Self { a }
    }

    /// `f_i(q) = qᵀ A_i q` and the gradient rows `2 A_i q` over the complex box `q`.
    fn eval(&self, q: &[ComplexInterval; 4]) -> ([ComplexInterval; 3], [[ComplexInterval; 4]; 3]) {
        let mut f = [CZERO; 3];
        let mut grad = [[CZERO; 4]; 3];
        for i in 0..3 {
            let aq: [ComplexInterval; 4] =
                [0, 1, 2, 3].map(|j| (0..4).fold(CZERO, |s, l| s + q[l].scale(self.a[i][j][l])));
            f[i] = (0..4).fold(CZERO, |s, j| s + q[j] * aq[j]);
            grad[i] = aq.map(|x| x.scale(Interval::point(2.0)));
        }
        (f, grad)
    }
}

/// The free coordinates of the chart `q_k = 1`.
fn free(k: usize) -> [usize; 3] {
    match k {
        0 => [1, 2, 3],
        1 => [0, 2, 3],
        2 => [0, 1, 3],
        _ => [0, 1, 2],
    }
}

/// The quaternion box of chart `k` with free coordinates `z`.
fn embed(k: usize, z: &[ComplexInterval; 3]) -> [ComplexInterval; 4] {
    let mut q = [ComplexInterval::real(Interval::point(1.0)); 4];
    for (j, &c) in free(k).iter().enumerate() {
        q[c] = z[j];
    }
    q
}

/// A proved root: its enclosure (holds the unique zero) and its uniqueness box, both in the
/// chart's free coordinates.
#[derive(Debug, Clone, Copy)]
struct Proof {
    enclosure: [ComplexInterval; 3],
    symmetric: bool,
}

/// Krawczyk's test (module docs) for the zero of the chart-`k` system near `centre` (free
/// coordinates). `symmetric`: the centre is taken real and the boxes symmetric under
/// conjugation. `Err` says why it failed.
fn krawczyk(
    quadrics: &Quadrics,
    k: usize,
    centre: [C64; 3],
    symmetric: bool,
) -> Result<Proof, &'static str> {
    let m = if symmetric {
        centre.map(|z| C64::new(z.re, 0.0))
    } else {
        centre
    };
    if m.iter().any(|z| !(z.re.is_finite() && z.im.is_finite())) {
        return Err("the approximation is not finite");
    }
    let mc = m.map(ComplexInterval::point);
    let (f, grad) = quadrics.eval(&embed(k, &mc));
    let cols = free(k);
    let mid = |c: ComplexInterval| C64::new(c.re.mid(), c.im.mid());
    let jm = Matrix3::<C64>::from_fn(|i, j| mid(grad[i][cols[j]]));
    let y = jm
        .try_inverse()
        .ok_or("the Jacobian at the approximation is singular")?;
    if y.iter().any(|z| !(z.re.is_finite() && z.im.is_finite())) {
        return Err("the Jacobian at the approximation is singular");
    }
    let yc = Matrix3::from_fn(|i, j| ComplexInterval::point(y[(i, j)]));
    // −Y g(z̃), enclosed.
    let e: [ComplexInterval; 3] =
        [0, 1, 2].map(|i| -(0..3).fold(CZERO, |s, l| s + yc[(i, l)] * f[l]));
    let scale = m.iter().fold(1.0f64, |a, z| a.max(z.norm()));
    let floor = 4.0 * f64::EPSILON * scale;
    let mut x = e;
    for _ in 0..MAX_ITERATIONS {
        // Inflate: 1.1 times the half-width plus the floor, about the same midpoint, holding 0.
        let inflate = |i: Interval, sym: bool| {
            let (c, r) = (i.mid(), 0.5 * i.width());
            let r = 1.1 * r + floor;
            let (lo, hi) = ((c - r).min(0.0), (c + r).max(0.0));
            if sym {
                let s = lo.abs().max(hi.abs());
                Interval::new(-s, s)
            } else {
                Interval::new(lo, hi)
            }
        };
        let xi = x.map(|c| ComplexInterval {
            re: inflate(c.re, false),
            im: inflate(c.im, symmetric),
        });
        if xi.iter().any(|c| c.radius() > MAX_RADIUS || !c.is_finite()) {
            return Err("the box outgrew the largest radius before the Krawczyk test held");
        }
        let zbox: [ComplexInterval; 3] = [0, 1, 2].map(|j| mc[j] + xi[j]);
        let (_, gx) = quadrics.eval(&embed(k, &zbox));
        // K = −Y g(z̃) + (I − Y·J(z̃ + X))·X.
        let mut kx = e;
        for i in 0..3 {
            for l in 0..3 {
                let yj = (0..3).fold(CZERO, |s, r| s + yc[(i, r)] * gx[r][cols[l]]);
                let entry = if i == l {
                    ComplexInterval::real(Interval::point(1.0)) - yj
                } else {
                    -yj
                };
                kx[i] = kx[i] + entry * xi[l];
            }
        }
        if !kx.iter().all(|c| c.is_finite()) {
            return Err("the Krawczyk operator is not finite");
        }
        if (0..3).all(|j| kx[j].inside_interior(xi[j])) {
            return Ok(Proof {
                enclosure: [0, 1, 2].map(|j| mc[j] + kx[j]),
                symmetric,
            });
        }
        x = kx;
    }
    Err("the Krawczyk test did not hold within the inflation steps")
}

/// Whether two quaternion boxes share no projective point: some 2 × 2 minor excludes 0.
fn projectively_disjoint(p: &[ComplexInterval; 4], r: &[ComplexInterval; 4]) -> bool {
    (0..4).any(|a| {
        (a + 1..4).any(|b| {
            let minor = p[a] * r[b] - p[b] * r[a];
            !minor.contains_zero()
        })
    })
}

/// Whether a root is real (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Nature {
    /// Proved real: its box is mapped to itself by conjugation.
    Real,
    /// Proved non-real: its box holds no real point.
    NonReal,
    /// Proved a root, but neither proved real nor non-real.
    Undecided,
    /// Not proved a root.
    Unproved,
}

/// What a real root is to the mechanism (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RootStatus {
    /// Every limb regular (measure at least [`LIMB_SINGULAR_TOLERANCE`]) and in reach.
    Assembled,
    /// Every limb regular, some limb out of reach.
    Unreachable,
    /// Some limb's measure below [`LIMB_SINGULAR_TOLERANCE`].
    LimbSingular,
    /// The enclosures do not decide.
    Undecided,
}

/// One limb over a real root's box.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LimbEnclosure {
    /// `|w1 × w5|`, dimensionless (CONVENTIONS §2).
    pub limb_measure: Interval,
    /// `|U2 − U1|`, in the design's length unit (CONVENTIONS §3).
    pub distance: Interval,
    /// `sign(n·(w1 × w5))` where proved: `+1` where the canonical joint-2 axis is the
    /// actuator's, `−1` where it is opposite (the limb closes with the other elbow).
    pub axis_sign: Option<i8>,
}

/// A real root as a rotation: its quaternion enclosed and the limbs over it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct RealRoot {
    /// The quaternion `(w, x, y, z)` of the platform rotation in the root's chart (the chart
    /// coordinate exactly 1), enclosed: the rotation `R(q)` of the root has `q` in this box.
    pub quaternion: [Interval; 4],
    /// Limb by limb.
    pub limbs: [LimbEnclosure; 3],
    /// Assembled, unreachable, limb-singular or undecided.
    pub status: RootStatus,
}

/// One of the 8 roots, in the solver's order.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CertifiedRoot {
    /// The quaternion coordinate fixed to 1 (0 = `w`, 1..3 = `x, y, z`).
    pub chart: usize,
    /// The solver's approximation in the chart, `[re, im]` per coordinate (`None` when it is
    /// not finite).
    pub approximation: Option<[[f64; 2]; 4]>,
    /// The certified box in the chart: it holds exactly one root (`None`: not proved).
    pub enclosure: Option<[ComplexInterval; 4]>,
    /// The largest half-width of the box's real and imaginary parts (`None`: not proved).
    pub radius: Option<f64>,
    /// Real, non-real, undecided or unproved.
    pub nature: Nature,
    /// For a root proved real: the rotation and the limbs.
    pub real: Option<RealRoot>,
}

/// What was not proved.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Unproved {
    /// The Krawczyk test failed for this root.
    Root {
        /// Index in [`CertifiedFk::roots`].
        root: usize,
        /// Why.
        reason: String,
    },
    /// Two proved boxes may share a point: the two may be one root.
    Overlap {
        /// Indices in [`CertifiedFk::roots`].
        roots: [usize; 2],
    },
    /// A proved root neither proved real nor non-real.
    Reality {
        /// Index in [`CertifiedFk::roots`].
        root: usize,
    },
    /// A real root whose status the enclosures do not decide.
    Status {
        /// Index in [`CertifiedFk::roots`].
        root: usize,
    },
}

/// Certified forward kinematics of one actuation (module docs).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CertifiedFk {
    /// The actuated angles, rad (CONVENTIONS §3).
    pub theta: [f64; 3],
    /// The 8 roots, in the solver's order.
    pub roots: Vec<CertifiedRoot>,
    /// Proved: exactly these 8 roots, pairwise distinct, and no other (module docs).
    pub complete: bool,
    /// Roots proved real.
    pub real: usize,
    /// Roots proved non-real.
    pub non_real: usize,
    /// Real roots proved assembled.
    pub assembled: usize,
    /// Real roots proved unreachable.
    pub unreachable: usize,
    /// Real roots proved limb-singular.
    pub limb_singular: usize,
    /// What was not proved (empty: every root proved, its reality and its status decided).
    pub unproved: Vec<Unproved>,
}

/// Why there is nothing to certify.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CertifyFkError {
    /// The solver gave no approximations (angles not finite, or a curve of solutions).
    #[error("forward kinematics has no roots to certify: {0}")]
    Solver(#[from] FkError),
    /// The solver gave a number of approximations other than 8.
    #[error("the solver gave {found} roots, {BEZOUT_NUMBER} expected")]
    RootCount {
        /// How many.
        found: usize,
    },
}

/// Certify the forward kinematics of `mech` at the actuated angles `theta` (rad, CONVENTIONS
/// §3): the 8 roots of [`crate::kinematics::fk::quadric_roots`] each proved a unique root in a
/// small box, their count complete, their reality and, for the real ones, assembled,
/// unreachable or limb-singular (module docs).
///
/// ```
/// use uru3::prelude::*;
/// use uru3::certify::fk::certify_fk;
/// use uru3::kinematics::ik::actuator_angles;
/// let m = Mechanism::spec_reference([Elbow::Plus; 3]);
/// let theta = actuator_angles(&inverse_kinematics(&m, &Pose::new(0.3, 0.5, 0.9).rotation()).unwrap());
/// let c = certify_fk(&m, theta).unwrap();
/// assert!(c.complete && c.unproved.is_empty());
/// assert_eq!(c.real + c.non_real, 8);
/// assert!(c.assembled >= 1);
/// ```
pub fn certify_fk(mech: &Mechanism, theta: [f64; 3]) -> Result<CertifiedFk, CertifyFkError> {
    let roots = quadric_roots(mech, theta)?;
    certify_roots(mech, theta, &roots)
}

/// [`certify_fk`] from given approximations of the roots (each any non-zero multiple).
fn certify_roots(
    mech: &Mechanism,
    theta: [f64; 3],
    approx: &[Vector4<C64>],
) -> Result<CertifiedFk, CertifyFkError> {
    if approx.len() != BEZOUT_NUMBER {
        return Err(CertifyFkError::RootCount {
            found: approx.len(),
        });
    }
    let n = normals(mech, theta);
    let quadrics = Quadrics::new(mech, &n);
    let mut roots = Vec::with_capacity(BEZOUT_NUMBER);
    let mut unproved = Vec::new();
    let mut boxes: Vec<Option<[ComplexInterval; 4]>> = Vec::with_capacity(BEZOUT_NUMBER);
    for (index, q) in approx.iter().enumerate() {
        let k = q.icamax();
        let z = q / q[k];
        let finite = z.iter().all(|c| c.re.is_finite() && c.im.is_finite());
        let cols = free(k);
        let centre = cols.map(|c| z[c]);
        let proof = if !finite {
            Err("the approximation is not finite")
        } else {
            let near_real = centre.iter().all(|c| c.im.abs() <= REAL_GUESS);
            let first = krawczyk(&quadrics, k, centre, near_real);
            match first {
                Ok(p) => Ok(p),
                // A near-real approximation that fails symmetric is tried as it stands.
                Err(_) if near_real => krawczyk(&quadrics, k, centre, false),
                Err(e) => Err(e),
            }
            .map(|p| {
                // A general box that touches the real subspace is tried symmetric (a
                // near-real approximation was tried so first).
                if !near_real && p.enclosure.iter().all(|c| c.im.contains(0.0)) {
                    krawczyk(&quadrics, k, centre, true).unwrap_or(p)
                } else {
                    p
                }
            })
        };
        let approximation = finite.then(|| [0, 1, 2, 3].map(|j| [z[j].re, z[j].im]));
        match proof {
            Err(reason) => {
                unproved.push(Unproved::Root {
                    root: index,
                    reason: reason.to_string(),
                });
                boxes.push(None);
                roots.push(CertifiedRoot {
                    chart: k,
                    approximation,
                    enclosure: None,
                    radius: None,
                    nature: Nature::Unproved,
                    real: None,
                });
            }
            Ok(p) => {
                let enclosure = embed(k, &p.enclosure);
                let radius = p.enclosure.iter().fold(0.0f64, |a, c| a.max(c.radius()));
                let nature = if p.symmetric {
                    Nature::Real
                } else if p.enclosure.iter().any(|c| !c.im.contains(0.0)) {
                    Nature::NonReal
                } else {
                    unproved.push(Unproved::Reality { root: index });
                    Nature::Undecided
                };
                let real = (nature == Nature::Real).then(|| {
                    let r = real_root(mech, &n, enclosure.map(|c| c.re));
                    if r.status == RootStatus::Undecided {
                        unproved.push(Unproved::Status { root: index });
                    }
                    r
                });
                boxes.push(Some(enclosure));
                roots.push(CertifiedRoot {
                    chart: k,
                    approximation,
                    enclosure: Some(enclosure),
                    radius: Some(radius),
                    nature,
                    real,
                });
            }
        }
    }
    let mut disjoint = true;
    for a in 0..boxes.len() {
        for b in a + 1..boxes.len() {
            if let (Some(p), Some(r)) = (&boxes[a], &boxes[b]) {
                if !projectively_disjoint(p, r) {
                    disjoint = false;
                    unproved.push(Unproved::Overlap { roots: [a, b] });
                }
            }
        }
    }
    let complete = disjoint && boxes.iter().all(|b| b.is_some());
    let count = |f: &dyn Fn(&CertifiedRoot) -> bool| roots.iter().filter(|r| f(r)).count();
    let status = |s: RootStatus| move |r: &CertifiedRoot| r.real.is_some_and(|x| x.status == s);
    Ok(CertifiedFk {
        theta,
        complete,
        real: count(&|r| r.nature == Nature::Real),
        non_real: count(&|r| r.nature == Nature::NonReal),
        assembled: count(&status(RootStatus::Assembled)),
        unreachable: count(&status(RootStatus::Unreachable)),
        limb_singular: count(&status(RootStatus::LimbSingular)),
        roots,
        unproved,
    })
}

/// The limbs over a real root's quaternion box `q` (module docs).
fn real_root(mech: &Mechanism, n: &[[Interval; 3]; 3], q: [Interval; 4]) -> RealRoot {
    let pt = Interval::point;
    let (w, u) = (q[0], [q[1], q[2], q[3]]);
    // |q|² ≥ 1: one coordinate is exactly 1.
    let norm_sq = w.sqr() + u[0].sqr() + u[1].sqr() + u[2].sqr();
    let (rb, rp) = (pt(mech.rho_b()), pt(mech.rho_p()));
    let (l2, l3) = (pt(mech.l2()), pt(mech.l3()));
    let (min_sq, max_sq) = ((l2 - l3).sqr(), (l2 + l3).sqr());
    let tol_sq = pt(LIMB_SINGULAR_TOLERANCE).sqr();
    let limbs = [0, 1, 2].map(|i| {
        let v = ivec(mech.w5_platform(i));
        let w1 = ivec(mech.w1(i));
        let uv = idot(u, v);
        let uxv = icross(u, v);
        let a = w.sqr() - idot(u, u);
        let two = pt(2.0);
        let w5 = [0, 1, 2].map(|j| (a * v[j] + two * uv * u[j] + two * w * uxv[j]) / norm_sq);
        let c = icross(w1, w5);
        let lsq = idot(c, c);
        let dd = rp.sqr() + rb.sqr() + two * rb * rp * idot(w1, w5);
        let s = idot(n[i], c);
        let axis_sign = if s.lo > 0.0 {
            Some(1)
        } else if s.hi < 0.0 {
            Some(-1)
        } else {
            None
        };
        (
            LimbEnclosure {
                limb_measure: lsq.sqrt(),
                distance: dd.sqrt(),
                axis_sign,
            },
            lsq,
            dd,
        )
    });
    let singular = limbs.iter().any(|(_, lsq, _)| lsq.hi < tol_sq.lo);
    let regular = limbs.iter().all(|(_, lsq, _)| lsq.lo >= tol_sq.hi);
    let out = limbs
        .iter()
        .any(|(_, _, dd)| dd.hi < min_sq.lo || dd.lo > max_sq.hi);
    let reach = limbs
        .iter()
        .all(|(_, _, dd)| dd.lo > 0.0 && dd.lo >= min_sq.hi && dd.hi <= max_sq.lo);
    let status = if singular {
        RootStatus::LimbSingular
    } else if regular && out {
        RootStatus::Unreachable
    } else if regular && reach {
        RootStatus::Assembled
    } else {
        RootStatus::Undecided
    };
    RealRoot {
        quaternion: q,
        limbs: limbs.map(|l| l.0),
        status,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::fk::forward_kinematics;
    use crate::kinematics::ik::{actuator_angles, inverse_kinematics_at};
    use crate::kinematics::singularity::singularity_measures;
    use crate::model::mechanism::Elbow;
    use crate::model::pose::Pose;
    use crate::test_support::{arb_case, arb_regular_case, proptest_config, reference_mechanism};
    use nalgebra::{Matrix3, UnitQuaternion};
    use proptest::prelude::*;

    /// The quaternion of `r` in chart `k` (`q_k = 1`).
    fn in_chart(r: &Matrix3<f64>, k: usize) -> [f64; 4] {
        let u = UnitQuaternion::from_matrix(r);
        let q = [u.w, u.i, u.j, u.k];
        q.map(|x| x / q[k])
    }

    /// Whether `r` lies in a proved real root's box with the given status.
    fn holds_rotation(c: &CertifiedFk, r: &Matrix3<f64>, status: RootStatus) -> bool {
        c.roots.iter().any(|root| {
            root.real.is_some_and(|x| {
                let q = in_chart(r, root.chart);
                x.status == status && (0..4).all(|j| x.quaternion[j].contains(q[j]))
            })
        })
    }

    /// Every claim of a certificate against forward kinematics' floating-point answer, where
    /// both are complete.
    fn agrees_with_fk(m: &Mechanism, c: &CertifiedFk) -> Result<(), TestCaseError> {
        let fk = forward_kinematics(m, c.theta).unwrap();
        let f = &fk.certificate;
        prop_assert!(f.complete(), "{f:?}");
        prop_assert_eq!(c.real, f.real_roots, "{:?} {:?}", c, f);
        prop_assert_eq!(c.non_real, f.complex_roots);
        prop_assert_eq!(c.assembled, f.assembled);
        prop_assert_eq!(c.unreachable, f.unreachable);
        prop_assert_eq!(c.limb_singular, f.limb_singular);
        // Each assembly of FK inside a certified assembled box, with its axis signs.
        for s in &fk.solutions {
            let inside = c.roots.iter().any(|root| {
                root.real.is_some_and(|x| {
                    let q = in_chart(&s.rotation, root.chart);
                    x.status == RootStatus::Assembled
                        && (0..4).all(|j| x.quaternion[j].contains(q[j]))
                        && (0..3).all(|i| x.limbs[i].axis_sign == Some(s.axis_signs[i]))
                })
            });
            prop_assert!(inside, "{:?} not in a certified box", s.rotation);
        }
        Ok(())
    }

    proptest! {
        #![proptest_config(proptest_config(300))]

        /// Random designs and poses at least 0.05 from every singularity: all 8 roots proved
        /// in boxes narrower than 1e-9, the count complete, every reality and status decided,
        /// the pose started from inside a certified assembled box, and the counts those of
        /// forward kinematics.
        #[test]
        fn generic_cases_are_certified((m, pose) in arb_regular_case()) {
            let cfg = inverse_kinematics_at(&m, &pose).unwrap();
            let theta = actuator_angles(&cfg);
            let c = certify_fk(&m, theta).unwrap();
            prop_assert!(c.complete && c.unproved.is_empty(), "{:?}", c.unproved);
            prop_assert_eq!(c.real + c.non_real, 8);
            prop_assert_eq!(c.real, c.assembled + c.unreachable + c.limb_singular);
            prop_assert!(c.roots.iter().all(|r| r.radius.is_some_and(|x| x < 1e-9)));
            prop_assert!(holds_rotation(&c, &cfg.rotation, RootStatus::Assembled));
            agrees_with_fk(&m, &c)?;
        }

        /// Any design and pose the IK reaches, singular ones included: whatever is claimed
        /// agrees with forward kinematics, and a complete certificate accounts for 8 roots.
        #[test]
        fn every_claim_is_consistent((m, pose) in arb_case()) {
            let Ok(cfg) = inverse_kinematics_at(&m, &pose) else { return Ok(()) };
            let theta = actuator_angles(&cfg);
            let c = certify_fk(&m, theta).unwrap();
            if c.complete {
                prop_assert_eq!(c.roots.iter().filter(|r| r.nature != Nature::Unproved).count(), 8);
            }
            if c.complete && c.unproved.is_empty() && forward_kinematics(&m, theta).unwrap().certificate.complete() {
                agrees_with_fk(&m, &c)?;
            }
        }
    }

    /// The reference design (examples/reference.toml): all 8 roots proved at poses across the
    /// workspace and at actuations that are not from IK.
    #[test]
    fn reference_design_all_eight_proved() {
        let m = reference_mechanism([Elbow::Plus; 3]);
        let mut thetas: Vec<[f64; 3]> = [
            Pose::new(0.3, 0.5, 0.9),
            Pose::new(2.0, 1.1, -0.4),
            Pose::new(4.5, 0.05, 1.2),
            Pose::new(0.0, 0.0, 0.0),
        ]
        .iter()
        .map(|p| actuator_angles(&inverse_kinematics_at(&m, p).unwrap()))
        .collect();
        thetas.extend([[0.4, -2.1, 1.3], [-1.0, 0.2, 2.8], [2.5, 2.5, -0.7]]);
        for theta in thetas {
            let c = certify_fk(&m, theta).unwrap();
            assert!(c.complete, "{theta:?}: {:?}", c.unproved);
            assert!(c.roots.iter().all(|r| r.nature != Nature::Unproved));
            assert_eq!(c.real + c.non_real, 8, "{theta:?}");
            let fk = forward_kinematics(&m, theta).unwrap();
            assert_eq!(c.assembled, fk.solutions.len());
            let json = serde_json::to_string(&c).unwrap();
            assert!(json.contains("\"complete\":true") && json.contains("\"unproved\":[]"));
        }
    }

    /// An approximation moved 1e-3 off its root is not proved (the inclusion `K ⊂ int X` is
    /// what rejects it), the other seven are, and completeness is not claimed; a root given
    /// twice is proved twice but the two boxes overlap, and completeness is not claimed.
    #[test]
    fn a_wrong_approximation_is_not_proved() {
        let m = reference_mechanism([Elbow::Plus; 3]);
        let theta = actuator_angles(&inverse_kinematics_at(&m, &Pose::new(0.3, 0.5, 0.9)).unwrap());
        let good = quadric_roots(&m, theta).unwrap();
        assert!(certify_roots(&m, theta, &good).unwrap().complete);
        let mut moved = good.clone();
        let k = moved[0].icamax();
        let j = (k + 1) % 4;
        let big = moved[0][k];
        moved[0][j] += big * C64::new(1e-3, 0.0);
        let c = certify_roots(&m, theta, &moved).unwrap();
        assert!(!c.complete);
        assert_eq!(c.roots[0].nature, Nature::Unproved);
        assert!(matches!(c.unproved[0], Unproved::Root { root: 0, .. }));
        assert!(c.roots[1..].iter().all(|r| r.nature != Nature::Unproved));
        // The Krawczyk test itself, at the moved centre: rejected.
        let quadrics = Quadrics::new(&m, &normals(&m, theta));
        let z = moved[0] / moved[0][k];
        let centre = free(k).map(|c| z[c]);
        assert!(krawczyk(&quadrics, k, centre, false).is_err());
        assert!(krawczyk(&quadrics, k, centre, true).is_err());
        // A duplicate.
        let mut twice = good.clone();
        twice[1] = good[0] * C64::new(0.3, -0.8);
        let c = certify_roots(&m, theta, &twice).unwrap();
        assert!(!c.complete);
        assert!(c.unproved.contains(&Unproved::Overlap { roots: [0, 1] }));
        assert!(matches!(
            certify_roots(&m, theta, &good[..7]),
            Err(CertifyFkError::RootCount { found: 7 })
        ));
        assert!(matches!(
            certify_fk(&m, [0.0, f64::NAN, 0.0]),
            Err(CertifyFkError::Solver(FkError::NotFinite { .. }))
        ));
    }

    /// Along a path of poses that crosses `det M = 0` (the first found on a scan of tilts
    /// `xi_x` for a few `(xi_z, phi)` and elbows of the reference design, the limbs regular at
    /// both ends), bisection brings the actuation ever closer to the singularity, where two
    /// real roots merge. Near it (`|det M| < 1e-3`) both are proved in disjoint boxes; at the
    /// bisection's limit they cannot be told apart and completeness is not claimed. At every
    /// step a complete certificate has 8 pairwise disjoint boxes and holds the pose.
    #[test]
    fn near_double_root_is_not_claimed_complete() {
        let measures = |m: &Mechanism, p: &Pose| {
            inverse_kinematics_at(m, p)
                .ok()
                .map(|c| singularity_measures(&c))
        };
        let mut found = None;
        'search: for bits in 0..8 {
            let e = [0, 1, 2].map(|i| {
                if bits >> i & 1 == 1 {
                    Elbow::Minus
                } else {
                    Elbow::Plus
                }
            });
            let m = reference_mechanism(e);
            for zi in 0..12 {
                for pi in 0..7 {
                    let (z, ph) = (zi as f64 * 0.5, -3.0 + pi as f64);
                    for k in 0..150 {
                        let (a, b) = (k as f64 * 0.01, (k + 1) as f64 * 0.01);
                        let (Some(sa), Some(sb)) = (
                            measures(&m, &Pose::new(z, a, ph)),
                            measures(&m, &Pose::new(z, b, ph)),
                        ) else {
                            continue;
                        };
                        if sa.det_m.signum() != sb.det_m.signum()
                            && sa.min_limb_measure().min(sb.min_limb_measure()) > 0.05
                            && sa.det_m.abs().max(sb.det_m.abs()) < 0.05
                        {
                            found = Some((m, z, ph, a, b));
                            break 'search;
                        }
                    }
                }
            }
        }
        let (m, z, ph, mut a, mut b) = found.expect("det M changes sign along some path");
        println!(
            "path: elbows {:?}, xi_z {z}, phi {ph}, xi_x in [{a}, {b}]",
            m.elbows()
        );
        let pose = |t: f64| Pose::new(z, t, ph);
        let det_m = |t: f64| measures(&m, &pose(t)).unwrap().det_m;
        let mut proved_near = false;
        for _ in 0..80 {
            let c = 0.5 * (a + b);
            if c == a || c == b {
                break;
            }
            if det_m(a).signum() == det_m(c).signum() {
                a = c;
            } else {
                b = c;
            }
            let cfg = inverse_kinematics_at(&m, &pose(c)).unwrap();
            let d = singularity_measures(&cfg).det_m;
            let cert = certify_fk(&m, actuator_angles(&cfg)).unwrap();
            if cert.complete {
                let boxes: Vec<_> = cert.roots.iter().map(embed_check).collect();
                for x in 0..8 {
                    for y in x + 1..8 {
                        assert!(projectively_disjoint(&boxes[x], &boxes[y]));
                    }
                }
                assert!(
                    holds_rotation(&cert, &cfg.rotation, RootStatus::Assembled),
                    "det M {d:e}"
                );
                if d.abs() < 1e-3 {
                    proved_near = true;
                }
            }
            println!(
                "det M {d:.3e}: complete {}, unproved {:?}",
                cert.complete, cert.unproved
            );
        }
        assert!(proved_near, "no complete certificate within |det M| < 1e-3");
        let cfg = inverse_kinematics_at(&m, &pose(a)).unwrap();
        let cert = certify_fk(&m, actuator_angles(&cfg)).unwrap();
        assert!(
            !cert.complete,
            "at det M = {:e}",
            singularity_measures(&cfg).det_m
        );
        assert!(!cert.unproved.is_empty());
    }

    fn embed_check(r: &CertifiedRoot) -> [ComplexInterval; 4] {
        r.enclosure
            .expect("a complete certificate proves every root")
    }

    proptest! {
        #![proptest_config(proptest_config(500))]
        /// The complex product and sum hold the exact-sample values.
        #[test]
        fn complex_operations_hold_samples(a in prop::array::uniform4(-3.0f64..3.0), w in prop::array::uniform4(0.0f64..0.5), s in prop::array::uniform4(0.0f64..1.0)) {
            let x = ComplexInterval { re: Interval::new(a[0], a[0] + w[0]), im: Interval::new(a[1], a[1] + w[1]) };
            let y = ComplexInterval { re: Interval::new(a[2], a[2] + w[2]), im: Interval::new(a[3], a[3] + w[3]) };
            let p = C64::new((a[0] + s[0] * w[0]).min(x.re.hi), (a[1] + s[1] * w[1]).min(x.im.hi));
            let q = C64::new((a[2] + s[2] * w[2]).min(y.re.hi), (a[3] + s[3] * w[3]).min(y.im.hi));
            prop_assert!((x * y).contains(p * q));
            prop_assert!((x + y).contains(p + q) && (x - y).contains(p - q) && (-x).contains(-p));
            prop_assert!(x.scale(y.re).contains(p * q.re));
        }
    }

    /// The enclosed quadrics hold forward kinematics' own floating-point matrices.
    #[test]
    fn quadrics_hold_the_solvers_matrices() {
        use crate::kinematics::fk::{limb_normals, limb_quadric};
        let m = reference_mechanism([Elbow::Plus; 3]);
        let theta = [0.4, -2.1, 1.3];
        let q = Quadrics::new(&m, &normals(&m, theta));
        let n = limb_normals(&m, theta);
        for (i, ni) in n.iter().enumerate() {
            let a = limb_quadric(ni, &m.w5_platform(i));
            for j in 0..4 {
                for k in 0..4 {
                    let e = q.a[i][j][k];
                    let x = a[(j, k)];
                    assert!(
                        e.lo - 1e-15 <= x && x <= e.hi + 1e-15 && e.width() < 1e-13,
                        "{e:?} {x}"
                    );
                }
            }
        }
    }
}
