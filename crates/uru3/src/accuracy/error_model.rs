//! The uncompensatable error of O (CONVENTIONS §4; paper §3, eqs. 2–11).
//!
//! A manufacturing error is modelled as a virtual revolute joint inserted in a limb at the
//! nominal pose and displaced by a small angle `Δθ_V`. With the actuators locked, the platform's
//! small displacement `ΔX = [Δω; Δp]` (`Δp`: displacement of the platform point at O, axes of B)
//! satisfies, for every limb `i` and every wrench `W` of that limb's two-system of wrenches
//! reciprocal to joints 2–5, `W ∘ ΔX = Σ_{V in limb i} (W ∘ S_V) Δθ_V`. Stacking the six rows
//! (actuation couple `C_i`, constraint force `F_i`) gives `Jx ΔX = Jq Δq` and
//! `S = Jx⁻¹ Jq` (eq. 9). Rows 4–6 of `S` map the errors to `Δx`, the uncompensatable error
//! (eq. 10).
//!
//! Two routes compute the index:
//! - the **general path** ([`sensitivity`], [`error_index_general`]): any list of virtual joints,
//!   any basis of each limb's two-system, an LU solve of the 6×6 system, and the exact worst case
//!   over the tolerance box by zonotope vertex enumeration ([`worst_case_norm`]);
//! - the **closed form** ([`error_index`]): only the constraint rows reach `Δx`, so
//!   `Q^T Δx = g` with `g_i = Σ_m k_mi Δθ_Vmi`, `k_mi = w2i·(p_Vmi × u_Vmi)`. Every `g_i` ranges
//!   independently over `±K_i Δθ̄` (`K_i = Σ_m |k_mi|`), so the worst case is at one of the
//!   `2³/2 = 4` sign patterns of `g`: `ΔEmax = Δθ̄ max_s |Q^{-T} diag(K) s|`.
//!
//! Indices are reported **normalised**, `ΔEmax / (rp·Δθ̄)`, so they do not depend on Δθ̄.

use crate::kinematics::ik::{Configuration, LimbConfiguration};
use crate::kinematics::singularity::{constraint_matrix, singularity_measures};
use crate::model::mechanism::Mechanism;
use crate::model::screw::{Twist, Wrench};
use nalgebra::{DMatrix, Matrix3, Matrix3xX, Matrix6, Matrix6x3, Vector3};

/// Below this `|det Q|` or `|det M|` the first-order model of eq. 9 does not exist (`Jx`
/// singular) and the index is reported as singular, not as a number.
pub const DETERMINANT_SINGULAR_TOLERANCE: f64 = 1e-10;

/// Why the error model cannot be evaluated at a configuration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ErrorModelError {
    /// `Jx` is singular: constraint (`det Q`) or actuation (`det M`) singularity.
    #[error("singular configuration: det Q = {det_q:.3e}, det M = {det_m:.3e} (tolerance {tolerance:.0e})")]
    Singular {
        /// `det Q`.
        det_q: f64,
        /// `det M`.
        det_m: f64,
        /// The tolerance applied to both.
        tolerance: f64,
    },
    /// A virtual joint names a limb outside `0..3`.
    #[error("virtual joint {index} names limb index {limb}, but limbs are 0, 1, 2")]
    BadLimb {
        /// Position of the joint in the list.
        index: usize,
        /// The limb index given.
        limb: usize,
    },
}

/// A virtual revolute joint (CONVENTIONS §4): unit axis `axis` through `point` (relative to O, axes of
/// B), inserted in limb `limb` (0-based) between the base and joint 5.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct VirtualJoint {
    /// Limb, 0-based.
    pub limb: usize,
    /// Unit axis `u_V`.
    pub axis: Vector3<f64>,
    /// A point `p_V` on the axis, relative to O.
    pub point: Vector3<f64>,
}

impl VirtualJoint {
    /// Unit twist `[u; p × u]` of the virtual joint.
    pub fn twist(&self) -> Twist {
        Twist::revolute(self.axis, self.point)
    }
}

/// The four error sources of the paper (CONVENTIONS §4 table), `m = 1..4`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
pub enum PaperSource {
    /// m = 1: right angle of the base U joint (joints 1–2), axis `w1 × w2` through U1.
    BaseUJoint,
    /// m = 2: twist between parallel joints 2 and 3, axis `(J3 − U1)/l2` through U1.
    Parallel23,
    /// m = 3: twist between parallel joints 3 and 4, axis `(U2 − J3)/l3` through J3.
    Parallel34,
    /// m = 4: right angle of the platform U joint (joints 4–5), axis `w4 × w5` through U2.
    PlatformUJoint,
}

impl PaperSource {
    /// All four, in the paper's order m = 1..4.
    pub const ALL: [PaperSource; 4] = [
        PaperSource::BaseUJoint,
        PaperSource::Parallel23,
        PaperSource::Parallel34,
        PaperSource::PlatformUJoint,
    ];

    /// The paper's number m (1..4).
    pub fn number(self) -> usize {
        self as usize + 1
    }

    /// The virtual joint of this source in one limb at its nominal pose (CONVENTIONS §4 table).
    pub fn virtual_joint(self, limb: usize, l: &LimbConfiguration) -> VirtualJoint {
        let (axis, point) = match self {
            PaperSource::BaseUJoint => (l.w1.cross(&l.w2), l.u1),
            PaperSource::Parallel23 => (l.d2(), l.u1),
            PaperSource::Parallel34 => (l.d3(), l.j3),
            PaperSource::PlatformUJoint => (l.w2.cross(&l.w5), l.u2),
        };
        VirtualJoint { limb, axis, point }
    }
}

/// The paper's twelve virtual joints, source-major: `[m=1: limbs 1,2,3, m=2: …]`, so column
/// `3(m−1) + (i−1)` of a sensitivity built from them belongs to source m, limb i.
pub fn paper_virtual_joints(cfg: &Configuration) -> Vec<VirtualJoint> {
    PaperSource::ALL
        .iter()
        .flat_map(|s| (0..3).map(move |i| s.virtual_joint(i, &cfg.limbs[i])))
        .collect()
}

/// One limb's two-system of wrenches reciprocal to joints 2–5 (CONVENTIONS §2).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimbWrenches {
    /// Actuation couple `C_i = [0; w2 × w5]`; not reciprocal to joint 1.
    pub actuation: Wrench,
    /// Constraint force `F_i = [w2; 0]` through O; reciprocal to joint 1 too.
    pub constraint: Wrench,
}

/// The standard basis `(C_i, F_i)` of limb `limb`'s two-system.
pub fn limb_wrenches(cfg: &Configuration, limb: usize) -> LimbWrenches {
    let l = &cfg.limbs[limb];
    LimbWrenches {
        actuation: Wrench::couple(l.m()),
        constraint: Wrench::force_through(l.w2, Vector3::zeros()),
    }
}

/// The twist of each joint of limb `limb` (joints 1–5) at its nominal pose, about O.
pub fn limb_joint_twists(cfg: &Configuration, limb: usize) -> [Twist; 5] {
    let l = &cfg.limbs[limb];
    [
        Twist::revolute(l.w1, l.u1),
        Twist::revolute(l.w2, l.u1),
        Twist::revolute(l.w2, l.j3),
        Twist::revolute(l.w2, l.u2),
        Twist::revolute(l.w5, l.u2),
    ]
}

/// `k_mi = w2i·(p_Vmi × u_Vmi)` for every limb (rows, 0-based) and paper source (columns, m−1):
/// the power of the constraint force `F_i` on the virtual joint's unit twist (CONVENTIONS §4).
/// `k_1i = rhoB` and `k_4i = rhoP` at every pose.
pub fn k_values(cfg: &Configuration) -> [[f64; 4]; 3] {
    let mut k = [[0.0; 4]; 3];
    for (i, row) in k.iter_mut().enumerate() {
        let f = limb_wrenches(cfg, i).constraint;
        for (m, s) in PaperSource::ALL.iter().enumerate() {
            row[m] = f.reciprocal(&s.virtual_joint(i, &cfg.limbs[i]).twist());
        }
    }
    k
}

fn check_regular(cfg: &Configuration) -> Result<(), ErrorModelError> {
    let s = singularity_measures(cfg);
    if s.det_q.abs() < DETERMINANT_SINGULAR_TOLERANCE
        || s.det_m.abs() < DETERMINANT_SINGULAR_TOLERANCE
    {
        return Err(ErrorModelError::Singular {
            det_q: s.det_q,
            det_m: s.det_m,
            tolerance: DETERMINANT_SINGULAR_TOLERANCE,
        });
    }
    Ok(())
}

/// General path, with any basis of the two-systems: `wrenches[r] = (limb, W_r)` are the six rows
/// of `Jx` (two per limb, independent), `joints` any list of virtual joints. Returns
/// `S = Jx⁻¹ Jq` (6×N, columns in the order of `joints`, rows `[Δω; Δp]`, per radian of each
/// virtual joint), eq. 9.
pub fn sensitivity_with_wrenches(
    cfg: &Configuration,
    wrenches: &[(usize, Wrench); 6],
    joints: &[VirtualJoint],
) -> Result<DMatrix<f64>, ErrorModelError> {
    let twists: Vec<(usize, Twist)> = joints.iter().map(|j| (j.limb, j.twist())).collect();
    twist_sensitivity_with_wrenches(cfg, wrenches, &twists)
}

/// The general path for any error twists: `twists[c] = (limb, ξ_c)`, each the unit twist (about
/// O, base axes, at the nominal configuration) of an error element of that limb — a virtual
/// revolute joint `[u; p × u]`, a prismatic one `[0; u]`, or any screw. Returns `S = Jx⁻¹ Jq`
/// (6×N, rows `[Δω; Δp]` per unit of each element: rad or length), eq. 9 with
/// `Jq[r, c] = W_r ∘ ξ_c` for the rows `W_r` of the element's limb. To first order the place of an
/// element in its limb's chain does not matter, only its twist at the nominal configuration.
pub fn twist_sensitivity_with_wrenches(
    cfg: &Configuration,
    wrenches: &[(usize, Wrench); 6],
    twists: &[(usize, Twist)],
) -> Result<DMatrix<f64>, ErrorModelError> {
    check_regular(cfg)?;
    if let Some((index, (limb, _))) = twists.iter().enumerate().find(|(_, (l, _))| *l > 2) {
        return Err(ErrorModelError::BadLimb { index, limb: *limb });
    }
    let mut jx = Matrix6::zeros();
    for (r, (_, w)) in wrenches.iter().enumerate() {
        jx.set_row(r, &w.row().transpose());
    }
    let mut jq = DMatrix::zeros(6, twists.len());
    for (c, (limb_c, t)) in twists.iter().enumerate() {
        for (r, (limb, w)) in wrenches.iter().enumerate() {
            if limb == limb_c {
                jq[(r, c)] = w.reciprocal(t);
            }
        }
    }
    let lu = jx.lu();
    let det = lu.determinant();
    if det.abs() < DETERMINANT_SINGULAR_TOLERANCE.powi(2) {
        let s = singularity_measures(cfg);
        return Err(ErrorModelError::Singular {
            det_q: s.det_q,
            det_m: s.det_m,
            tolerance: DETERMINANT_SINGULAR_TOLERANCE,
        });
    }
    let mut s = DMatrix::zeros(6, twists.len());
    for c in 0..twists.len() {
        let col = nalgebra::Vector6::from_iterator(jq.column(c).iter().copied());
        // `det` is far from zero here, so the solve exists.
        let x = lu.solve(&col).ok_or_else(|| {
            let m = singularity_measures(cfg);
            ErrorModelError::Singular {
                det_q: m.det_q,
                det_m: m.det_m,
                tolerance: DETERMINANT_SINGULAR_TOLERANCE,
            }
        })?;
        s.set_column(c, &x);
    }
    Ok(s)
}

/// [`twist_sensitivity_with_wrenches`] with the standard wrenches.
pub fn twist_sensitivity(
    cfg: &Configuration,
    twists: &[(usize, Twist)],
) -> Result<DMatrix<f64>, ErrorModelError> {
    twist_sensitivity_with_wrenches(cfg, &standard_wrenches(cfg), twists)
}

/// The standard rows of `Jx`: actuation couples `C_1..C_3`, then constraint forces `F_1..F_3`
/// (CONVENTIONS §2, eq. 13).
pub fn standard_wrenches(cfg: &Configuration) -> [(usize, Wrench); 6] {
    let w = [0, 1, 2].map(|i| limb_wrenches(cfg, i));
    [
        (0, w[0].actuation),
        (1, w[1].actuation),
        (2, w[2].actuation),
        (0, w[0].constraint),
        (1, w[1].constraint),
        (2, w[2].constraint),
    ]
}

/// General path with the standard wrenches: `S = Jx⁻¹ Jq` (6×N) for any list of virtual joints.
pub fn sensitivity(
    cfg: &Configuration,
    joints: &[VirtualJoint],
) -> Result<DMatrix<f64>, ErrorModelError> {
    sensitivity_with_wrenches(cfg, &standard_wrenches(cfg), joints)
}

/// The paper's four sensitivity matrices `S_m` (6×3, eq. 9): column i is limb i's virtual joint of
/// source m; rows `[Δω; Δp]` per radian.
pub fn paper_sensitivities(cfg: &Configuration) -> Result<[Matrix6x3<f64>; 4], ErrorModelError> {
    let s = sensitivity(cfg, &paper_virtual_joints(cfg))?;
    Ok([0, 1, 2, 3].map(|m| s.fixed_view::<6, 3>(0, 3 * m).into_owned()))
}

/// The worst-case Euclidean norm `max_{s ∈ [−1, 1]^N} |T s|` of a linear map `T` (3×N) over the
/// unit box: the largest distance from the centre to a vertex of the zonotope `T·[−1, 1]^N`.
///
/// Exact, `O(N³)` after merging parallel columns: every vertex of a 3-D zonotope is the
/// maximiser of `d·x` for a direction `d` in an open cell of the arrangement of the great circles
/// `t_j·d = 0`, and every cell touches a point `±t_j × t_k` of that arrangement; around such a
/// point the columns orthogonal to it form a 2-D zonogon whose vertices are enumerated the same
/// way. This replaces the `2^N` brute force (4096 for the paper's twelve sources), which the
/// tests use as the reference.
pub fn worst_case_norm(t: &Matrix3xX<f64>) -> f64 {
    worst_case_point(t).norm()
}

/// The vertex `s* ∈ {−1, 1}^N` of the unit box where `|T s|` is largest (see
/// [`worst_case_norm`]): `s*_j = sign(t_j · x*)` (`+1` for a zero product) with `x*` the farthest
/// point of the zonotope. The ball of radius `|x*|` holds the zonotope and touches it at `x*`, so
/// `x*/|x*|` is a direction in which that vertex is extreme, and its image is a farthest point too.
pub fn worst_case_vertex(t: &Matrix3xX<f64>) -> Vec<f64> {
    let x = worst_case_point(t);
    t.column_iter()
        .map(|c| if c.dot(&x) >= 0.0 { 1.0 } else { -1.0 })
        .collect()
}

/// The farthest point from the centre of the zonotope `T·[−1, 1]^N` (algorithm in
/// [`worst_case_norm`]).
fn worst_case_point(t: &Matrix3xX<f64>) -> Vector3<f64> {
    let scale = t.column_iter().map(|c| c.norm()).fold(0.0, f64::max);
    if scale == 0.0 {
        return Vector3::zeros();
    }
    // Merge (anti)parallel columns: their box is a segment of summed length.
    let mut gens: Vec<Vector3<f64>> = Vec::new();
    for c in t.column_iter() {
        let c: Vector3<f64> = c.into_owned();
        if c.norm() <= 1e-14 * scale {
            continue;
        }
        match gens
            .iter_mut()
            .find(|g| g.cross(&c).norm() <= 1e-12 * g.norm() * c.norm())
        {
            Some(g) => {
                if g.dot(&c) >= 0.0 {
                    *g += c
                } else {
                    *g -= c
                }
            }
            None => gens.push(c),
        }
    }
    let n = gens.len();
    if n == 0 {
        return Vector3::zeros();
    }
    if n == 1 {
        return gens[0];
    }
    let mut best = Vector3::zeros();
    let mut signs = vec![0.0f64; n];
    let mut zero_set: Vec<usize> = Vec::with_capacity(n);
    for j in 0..n {
        for k in (j + 1)..n {
            let d0 = gens[j].cross(&gens[k]);
            let d0n = d0.norm();
            for dir in [d0, -d0] {
                zero_set.clear();
                let mut fixed = Vector3::zeros();
                for (l, g) in gens.iter().enumerate() {
                    let p = g.dot(&dir);
                    if p.abs() <= 1e-12 * g.norm() * d0n {
                        zero_set.push(l);
                        signs[l] = 0.0;
                    } else {
                        signs[l] = p.signum();
                        fixed += g * signs[l];
                    }
                }
                // `fixed` is a vertex (every generator with a sign) when rounding left no
                // generator orthogonal to `dir`, as with nearly parallel generators.
                if zero_set.is_empty() && fixed.norm() > best.norm() {
                    best = fixed;
                }
                // The columns in `zero_set` span the plane orthogonal to `dir`: enumerate the
                // vertices of their zonogon around each of their normal directions.
                for &l in &zero_set {
                    let e0 = dir.cross(&gens[l]);
                    for e in [e0, -e0] {
                        let mut part = fixed;
                        for &q in &zero_set {
                            if q != l {
                                part += gens[q] * gens[q].dot(&e).signum();
                            }
                        }
                        for candidate in [part + gens[l], part - gens[l]] {
                            if candidate.norm() > best.norm() {
                                best = candidate;
                            }
                        }
                    }
                }
            }
        }
    }
    ascend(&gens, best)
}

/// From a vertex `x` of the zonotope of `gens`, the vertex extreme in the direction `x`,
/// repeated while the norm grows: `|Σ sign(g·x) g| ≥ (Σ sign(g·x) g)·x/|x| ≥ |x|`, so each step
/// is a vertex at least as far out. Where rounding hid a cell from the enumeration above
/// (generators a few 1e-4 rad from parallel, when `t_j·(t_j × t_k)` is rounding noise) this
/// reaches the farthest vertex from the one found.
fn ascend(gens: &[Vector3<f64>], mut x: Vector3<f64>) -> Vector3<f64> {
    // Each step strictly increases |x| over finitely many vertices; 2·N + 2 bounds what
    // rounding could add.
    for _ in 0..2 * gens.len() + 2 {
        let next: Vector3<f64> = gens
            .iter()
            .map(|g| if g.dot(&x) >= 0.0 { *g } else { -*g })
            .sum();
        if next.norm() <= x.norm() {
            break;
        }
        x = next;
    }
    x
}

/// The uncompensatable error index at one configuration, **normalised** by `rp·Δθ̄`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ErrorIndex {
    /// `ΔEmax / (rp Δθ̄)` with all twelve paper tolerances at once (eq. 11, Euclidean norm).
    pub total: f64,
    /// The same maximum with only source m present, m = 1..4 (index m−1).
    pub per_source: [f64; 4],
}

/// Cofactor columns of `Q^{-T}` times `det Q`: `Δx = Σ_i g_i c_i / det Q` solves `Q^T Δx = g`.
fn cofactor_columns(q: &Matrix3<f64>) -> [Vector3<f64>; 3] {
    let (a, b, c) = (q.column(0), q.column(1), q.column(2));
    [b.cross(&c), c.cross(&a), a.cross(&b)]
}

/// `max_s |Σ_i s_i K_i c_i|` over sign patterns with `s_0 = +1` (the norm is even); the formula
/// lives in [`crate::accuracy::worst_case`], shared with the batch kernel.
fn worst_over_signs(c: &[Vector3<f64>; 3], k: [f64; 3]) -> f64 {
    crate::accuracy::worst_case::worst_over_signs(&c.map(|v| [v.x, v.y, v.z]), k)
}

/// Closed-form index (CONVENTIONS §4): `ΔEmax/(rp Δθ̄) = max_s |Q^{-T} diag(K) s| / rp` with
/// `K_i = Σ_m |k_mi|`; per source with `K_i = |k_mi|`. Agrees with [`error_index_general`].
///
/// ```
/// use uru3::{kinematics::ik::inverse_kinematics_at, model::mechanism::{Elbow, Mechanism}, model::pose::Pose};
/// use uru3::accuracy::error_model::error_index;
/// let m = Mechanism::try_new(1.0, 0.8, 55f64.to_radians(), 0.1, 1.2, 1.3, [Elbow::Plus; 3]).unwrap();
/// let cfg = inverse_kinematics_at(&m, &Pose::new(0.3, 0.5, 0.9)).unwrap();
/// let idx = error_index(&m, &cfg).unwrap();
/// approx::assert_relative_eq!(idx.total, 10.1660735361, epsilon = 1e-9); // CONVENTIONS §6
/// ```
pub fn error_index(mech: &Mechanism, cfg: &Configuration) -> Result<ErrorIndex, ErrorModelError> {
    check_regular(cfg)?;
    let q = constraint_matrix(cfg);
    let c = cofactor_columns(&q);
    let k = k_values(cfg);
    let scale = 1.0 / (q.determinant().abs() * mech.rp());
    let per_source =
        [0, 1, 2, 3].map(|m| worst_over_signs(&c, [0, 1, 2].map(|i| k[i][m].abs())) * scale);
    Ok(ErrorIndex {
        total: total_index(&c, &k, scale),
        per_source,
    })
}

/// `max_s |Σ_i s_i K_i c_i| · scale` with `K_i = Σ_m |k_mi|`: the one home of the total.
fn total_index(c: &[Vector3<f64>; 3], k: &[[f64; 4]; 3], scale: f64) -> f64 {
    worst_over_signs(c, [0, 1, 2].map(|i| k[i].iter().map(|x| x.abs()).sum())) * scale
}

/// General-path index: `S` from [`sensitivity`] for the paper's twelve joints, its position rows
/// `ST`, and the exact worst case over the box by [`worst_case_norm`]; normalised by `rp`.
pub fn error_index_general(
    mech: &Mechanism,
    cfg: &Configuration,
) -> Result<ErrorIndex, ErrorModelError> {
    let s = sensitivity(cfg, &paper_virtual_joints(cfg))?;
    let st = Matrix3xX::from_fn(s.ncols(), |r, c| s[(r + 3, c)]);
    let total = worst_case_norm(&st) / mech.rp();
    let per_source = [0, 1, 2, 3].map(|m| {
        let cols = Matrix3xX::from_fn(3, |r, c| st[(r, 3 * m + c)]);
        worst_case_norm(&cols) / mech.rp()
    });
    Ok(ErrorIndex { total, per_source })
}

/// Linear prediction of the platform displacement `ΔX = S Δθ` for given virtual-joint angles
/// (`angles[c]` for `joints[c]`, rad): eq. 7.
pub fn linear_displacement(
    cfg: &Configuration,
    joints: &[VirtualJoint],
    angles: &[f64],
) -> Result<Twist, ErrorModelError> {
    let s = sensitivity(cfg, joints)?;
    let x = &s * nalgebra::DVector::from_column_slice(angles);
    Ok(Twist::new(
        Vector3::new(x[0], x[1], x[2]),
        Vector3::new(x[3], x[4], x[5]),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::ik::inverse_kinematics_at;
    use crate::model::mechanism::Elbow;
    use crate::model::pose::Pose;
    use crate::test_support::{arb_regular_case, reference_mechanism};
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    /// The same `k` values as [`k_values`] by their closed forms (CONVENTIONS §4), the independent
    /// route the tests check the definition against: `k_1 = rhoB`,
    /// `k_2 = w2·(U1 × (J3 − U1))/l2`, `k_3 = w2·(J3 × (U2 − J3))/l3`, `k_4 = rhoP`.
    fn k_values_closed_form(mech: &Mechanism, cfg: &Configuration) -> [[f64; 4]; 3] {
        cfg.limbs.map(|l| {
            [
                mech.rho_b(),
                l.w2.dot(&l.u1.cross(&(l.j3 - l.u1))) / mech.l2(),
                l.w2.dot(&l.j3.cross(&(l.u2 - l.j3))) / mech.l3(),
                mech.rho_p(),
            ]
        })
    }

    /// `a·x + b·y` of two wrenches (the wrench systems are linear spaces).
    fn combine(x: &Wrench, a: f64, y: &Wrench, b: f64) -> Wrench {
        Wrench::new(x.force * a + y.force * b, x.moment * a + y.moment * b)
    }

    fn brute_force(t: &Matrix3xX<f64>) -> f64 {
        let n = t.ncols();
        (0..(1u64 << n))
            .map(|bits| {
                let mut x = Vector3::zeros();
                for c in 0..n {
                    let s = if bits >> c & 1 == 1 { 1.0 } else { -1.0 };
                    x += t.column(c) * s;
                }
                x.norm()
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn k_values_match_spec_reference() {
        let m = reference_mechanism([Elbow::Plus; 3]);
        let cfg = inverse_kinematics_at(&m, &Pose::new(0.3, 0.5, 0.9)).unwrap();
        let k = k_values(&cfg);
        let want = [1.394757436, -1.363006919, -1.004975312, 1.005020918];
        for m in 0..4 {
            assert_relative_eq!(k[0][m], want[m], epsilon = 1e-9);
        }
    }

    #[test]
    fn worst_case_norm_handles_degenerate_generators() {
        // Parallel, coplanar, zero and single columns against brute force.
        let cases = [
            Matrix3xX::from_columns(&[Vector3::new(1.0, 0.0, 0.0), Vector3::new(-2.0, 0.0, 0.0)]),
            Matrix3xX::from_columns(&[
                Vector3::new(1.0, 0.0, 0.0),
                Vector3::new(0.0, 1.0, 0.0),
                Vector3::new(1.0, 1.0, 0.0),
                Vector3::new(0.5, -0.2, 0.0),
            ]),
            Matrix3xX::from_columns(&[Vector3::zeros(), Vector3::new(0.0, 0.0, 3.0)]),
            Matrix3xX::from_columns(&[
                Vector3::new(1.0, 2.0, 3.0),
                Vector3::new(2.0, 4.0, 6.0),
                Vector3::new(0.0, 1.0, 0.0),
                Vector3::new(0.0, 0.0, 1.0),
                Vector3::new(1.0, 0.0, 0.0),
            ]),
            Matrix3xX::from_columns(&[Vector3::zeros()]),
        ];
        for t in &cases {
            assert_relative_eq!(worst_case_norm(t), brute_force(t), epsilon = 1e-12);
        }
    }

    proptest! {
        #![proptest_config(crate::test_support::proptest_config(256))]
        #[test]
        fn worst_case_norm_equals_brute_force(cols in proptest::collection::vec((-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0), 1..12)) {
            let t = Matrix3xX::from_columns(&cols.iter().map(|&(a, b, c)| Vector3::new(a, b, c)).collect::<Vec<_>>());
            let (fast, slow) = (worst_case_norm(&t), brute_force(&t));
            prop_assert!((fast - slow).abs() <= 1e-12 * (1.0 + slow), "{} vs {}", fast, slow);
            // The vertex reaches the same maximum.
            let s = worst_case_vertex(&t);
            prop_assert!(s.iter().all(|x| x.abs() == 1.0));
            let at = (&t * nalgebra::DVector::from_vec(s)).norm();
            prop_assert!((at - slow).abs() <= 1e-12 * (1.0 + slow), "{} vs {}", at, slow);
        }

        /// Nearly parallel columns (the position rows of `S` near a constraint singularity,
        /// all along the null direction of `Q^T`): within 1e-12 and 1e-2 rad of one direction,
        /// against brute force. (The enumeration alone returned 0 for them: rounding left no
        /// generator orthogonal to a cross product of two.)
        #[test]
        fn worst_case_norm_of_nearly_parallel_columns(
            dir in (-1.0f64..1.0, -1.0f64..1.0, 0.1f64..1.0),
            spread in -12.0f64..-2.0,
            cols in proptest::collection::vec((-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0, 0.01f64..3.0, any::<bool>()), 2..11),
        ) {
            let d = Vector3::new(dir.0, dir.1, dir.2).normalize();
            let eps = 10f64.powf(spread);
            let t = Matrix3xX::from_columns(&cols.iter().map(|&(a, b, c, len, flip)| {
                let v = (d + eps * Vector3::new(a, b, c)).normalize() * len;
                if flip { -v } else { v }
            }).collect::<Vec<_>>());
            let (fast, slow) = (worst_case_norm(&t), brute_force(&t));
            prop_assert!((fast - slow).abs() <= 1e-9 * slow, "{} vs {}", fast, slow);
        }

        /// The closed form, the general path and the 4096-vertex brute force agree; k_1 = rhoB,
        /// k_4 = rhoP.
        #[test]
        fn closed_form_equals_general_and_brute_force((m, pose) in arb_regular_case()) {
            let cfg = inverse_kinematics_at(&m, &pose).unwrap();
            let fast = error_index(&m, &cfg).unwrap();
            let general = error_index_general(&m, &cfg).unwrap();
            let s = sensitivity(&cfg, &paper_virtual_joints(&cfg)).unwrap();
            let st = Matrix3xX::from_fn(12, |r, c| s[(r + 3, c)]);
            let brute = brute_force(&st) / m.rp();
            prop_assert!((fast.total - general.total).abs() < 1e-9 * fast.total);
            prop_assert!((fast.total - brute).abs() < 1e-9 * fast.total);
            for src in 0..4 {
                prop_assert!((fast.per_source[src] - general.per_source[src]).abs() < 1e-9 * (1.0 + fast.per_source[src]));
            }
            let k = k_values(&cfg);
            for row in &k {
                prop_assert!((row[0] - m.rho_b()).abs() < 1e-12);
                prop_assert!((row[3] - m.rho_p()).abs() < 1e-12);
            }
            let kc = k_values_closed_form(&m, &cfg);
            for i in 0..3 {
                for j in 0..4 {
                    prop_assert!((k[i][j] - kc[i][j]).abs() < 1e-12 * (1.0 + k[i][j].abs()));
                }
            }
            // Q^T ST_m = diag(k_m): only the constraint rows reach Δx.
            let q = constraint_matrix(&cfg);
            for src in 0..4 {
                let stm = nalgebra::Matrix3::from_fn(|r, c| st[(r, 3 * src + c)]);
                let lhs = q.transpose() * stm;
                for i in 0..3 {
                    for j in 0..3 {
                        let want = if i == j { k[i][src] } else { 0.0 };
                        prop_assert!((lhs[(i, j)] - want).abs() < 1e-9);
                    }
                }
            }
        }

        /// S is the same whichever independent members of each limb's two-system are the rows of
        /// Jx: replace C_i by a·F'_i + c·F_i and F_i by d·F_i, with F'_i the force along w2 through U2.
        #[test]
        fn sensitivity_independent_of_two_system_basis((m, pose) in arb_regular_case(), a in 0.3f64..2.0, c in -2.0f64..2.0, d in 0.3f64..2.0) {
            let cfg = inverse_kinematics_at(&m, &pose).unwrap();
            let joints = paper_virtual_joints(&cfg);
            let s0 = sensitivity(&cfg, &joints).unwrap();
            let mut w = standard_wrenches(&cfg);
            for i in 0..3 {
                let l = &cfg.limbs[i];
                let f_u2 = Wrench::force_through(l.w2, l.u2);
                // f_u2 belongs to the two-system: reciprocal to joints 2–5.
                for t in &limb_joint_twists(&cfg, i)[1..] {
                    prop_assert!(f_u2.reciprocal(t).abs() < 1e-12);
                    prop_assert!(w[i].1.reciprocal(t).abs() < 1e-12);
                    prop_assert!(w[3 + i].1.reciprocal(t).abs() < 1e-12);
                }
                // f_u2 = F_i − rhoP·C_i, so (act, con) stays a basis: its determinant on
                // (C_i, F_i) is −a·rhoP·d ≠ 0.
                let act = combine(&f_u2, a, &w[3 + i].1, c);
                let con = combine(&w[3 + i].1, d, &f_u2, 0.0);
                w[i].1 = act;
                w[3 + i].1 = con;
            }
            let s1 = sensitivity_with_wrenches(&cfg, &w, &joints).unwrap();
            prop_assert!((&s1 - &s0).abs().max() < 1e-8 * (1.0 + s0.abs().max()));
        }
    }
}
