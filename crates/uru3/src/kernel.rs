//! The batch evaluation kernel (issue 5): the normalised uncompensatable error index, `det Q`,
//! `det M` and the per-source shares of many poses of one design, with no heap allocation per
//! pose, plain `f64` arithmetic on fixed-size arrays, and rayon across cores.
//!
//! It computes exactly what [`crate::report::evaluate_pose`] reports for the summary columns, by
//! the same formulas (SPEC §3 inverse kinematics, SPEC §4 closed form), rewritten without the
//! general-purpose types: per pose, three `sin_cos`, the three limbs' axes and middle joints,
//! `k_2`, `k_3` in closed form (`k_1 = rhoB`, `k_4 = rhoP`), the cofactors of `Q`, and the four
//! sign patterns of the worst case. The tests check it against the scalar path.

use crate::error_model::DETERMINANT_SINGULAR_TOLERANCE;
use crate::ik::LIMB_SINGULAR_TOLERANCE;
use crate::mechanism::Mechanism;
use rayon::prelude::*;

/// Outcome code of one pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[repr(u8)]
pub enum Code {
    /// Computed.
    #[default]
    Ok = 0,
    /// A limb cannot reach.
    Unreachable = 1,
    /// Limb singular, or `|det Q|` or `|det M|` below the tolerance.
    Singular = 2,
    /// Non-finite input.
    NotFinite = 3,
}

/// One pose's results. Numbers are meaningful only when `code` is [`Code::Ok`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct KernelOut {
    /// Outcome.
    pub code: Code,
    /// `ΔEmax/(rp Δθ̄)`.
    pub index: f64,
    /// `det Q`.
    pub det_q: f64,
    /// `det M`.
    pub det_m: f64,
    /// Per-source normalised indices (zero unless requested).
    pub per_source: [f64; 4],
    /// Smallest limb measure `|w1 × w5|`.
    pub min_limb: f64,
    /// Smallest elbow measure `|d2 × d3|`.
    pub min_elbow: f64,
    /// When unreachable: how far `|U2 − U1|` lies outside `[|l2 − l3|, l2 + l3]` (length).
    pub reach_excess: f64,
}

#[inline(always)]
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline(always)]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
fn axpy(s: f64, a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [s * a[0] + b[0], s * a[1] + b[1], s * a[2] + b[2]]
}

/// `max_s |Σ_i s_i K_i c_i|` over the four sign patterns with `s_0 = +1` (the norm is even):
/// the worst case of SPEC §4 once `Q^T Δx = g` has been solved by cofactors. The one home of
/// this formula.
#[inline(always)]
pub(crate) fn worst_over_signs(c: &[[f64; 3]; 3], k: [f64; 3]) -> f64 {
    let a = [c[0][0] * k[0], c[0][1] * k[0], c[0][2] * k[0]];
    let b = [c[1][0] * k[1], c[1][1] * k[1], c[1][2] * k[1]];
    let d = [c[2][0] * k[2], c[2][1] * k[2], c[2][2] * k[2]];
    let n = |sb: f64, sd: f64| {
        let x = a[0] + sb * b[0] + sd * d[0];
        let y = a[1] + sb * b[1] + sd * d[1];
        let z = a[2] + sb * b[2] + sd * d[2];
        x * x + y * y + z * z
    };
    n(1.0, 1.0)
        .max(n(1.0, -1.0))
        .max(n(-1.0, 1.0))
        .max(n(-1.0, -1.0))
        .sqrt()
}

/// The design's constants in the kernel's layout.
#[derive(Debug, Clone, Copy)]
pub struct KernelDesign {
    w1: [[f64; 3]; 3],
    w5p: [[f64; 3]; 3],
    u1: [[f64; 3]; 3],
    rho_b: f64,
    rho_p: f64,
    l2: f64,
    l3: f64,
    inv_l2: f64,
    inv_l3: f64,
    elbow: [f64; 3],
    inv_rp: f64,
}

impl KernelDesign {
    /// From a mechanism (its elbows are used).
    pub fn new(m: &Mechanism) -> Self {
        let v = |x: nalgebra::Vector3<f64>| [x.x, x.y, x.z];
        Self {
            w1: [0, 1, 2].map(|i| v(m.w1(i))),
            w5p: [0, 1, 2].map(|i| v(m.w5_platform(i))),
            u1: [0, 1, 2].map(|i| v(m.u1(i))),
            rho_b: m.rho_b(),
            rho_p: m.rho_p(),
            l2: m.l2(),
            l3: m.l3(),
            inv_l2: 1.0 / m.l2(),
            inv_l3: 1.0 / m.l3(),
            elbow: m.elbows().map(|e| e.sign()),
            inv_rp: 1.0 / m.rp(),
        }
    }

    /// Evaluate one pose `(xi_z, xi_x, phi)` (paper eq. 1); per-source shares when asked.
    #[inline]
    pub fn evaluate(&self, xi_z: f64, xi_x: f64, phi: f64, per_source: bool) -> KernelOut {
        if !(xi_z.is_finite() && xi_x.is_finite() && phi.is_finite()) {
            return KernelOut {
                code: Code::NotFinite,
                ..KernelOut::default()
            };
        }
        let (sz, cz) = xi_z.sin_cos();
        let (sx, cx) = xi_x.sin_cos();
        let (sp, cp) = phi.sin_cos();
        // R = Rz(xi_z) Rx(xi_x) Rz(phi), rows (paper eq. 1).
        let r = [
            [cz * cp - sz * cx * sp, -cz * sp - sz * cx * cp, sz * sx],
            [sz * cp + cz * cx * sp, -sz * sp + cz * cx * cp, -cz * sx],
            [sx * sp, sx * cp, cx],
        ];
        let mut out = KernelOut::default();
        let Some(limbs) = self.limbs(&r, &mut out, false) else {
            return out;
        };
        let (e0, e1, e2) = (self.elbow_slot(0), self.elbow_slot(1), self.elbow_slot(2));
        let ksum = [limbs.ksum[0][e0], limbs.ksum[1][e1], limbs.ksum[2][e2]];
        out.min_elbow = limbs.min_elbow;
        out.index = worst_over_signs(&limbs.c, ksum) * limbs.scale;
        if per_source {
            let k2 = [limbs.k2[0][e0], limbs.k2[1][e1], limbs.k2[2][e2]];
            let k3 = [limbs.k3[0][e0], limbs.k3[1][e1], limbs.k3[2][e2]];
            out.per_source = [
                worst_over_signs(&limbs.c, [self.rho_b; 3]) * limbs.scale,
                worst_over_signs(&limbs.c, k2.map(f64::abs)) * limbs.scale,
                worst_over_signs(&limbs.c, k3.map(f64::abs)) * limbs.scale,
                worst_over_signs(&limbs.c, [self.rho_p; 3]) * limbs.scale,
            ];
        }
        out
    }

    fn elbow_slot(&self, i: usize) -> usize {
        usize::from(self.elbow[i] < 0.0)
    }

    /// The normalised index of every elbow class of [`crate::workspace::ELBOW_CLASSES`] at
    /// rotation `r` (rows), with the determinants, least limb and elbow measures; `None` where
    /// a limb is singular or out of reach or `Jx` is singular.
    pub fn evaluate_classes(&self, r: &[[f64; 3]; 3]) -> Option<(KernelOut, [f64; 4])> {
        let mut out = KernelOut::default();
        let limbs = self.limbs(r, &mut out, true)?;
        out.min_elbow = limbs.min_elbow;
        let mut idx = [0.0; 4];
        for (c, elbows) in crate::workspace::ELBOW_CLASSES.iter().enumerate() {
            let e = elbows.map(|x| usize::from(x.sign() < 0.0));
            idx[c] = worst_over_signs(
                &limbs.c,
                [
                    limbs.ksum[0][e[0]],
                    limbs.ksum[1][e[1]],
                    limbs.ksum[2][e[2]],
                ],
            ) * limbs.scale;
        }
        Some((out, idx))
    }

    /// The elbow-independent geometry and the `k` of every limb at rotation `r`, for both
    /// elbows (`both`) or only the design's own; sets `out.code`, `det_q`, `det_m`, `min_limb`,
    /// and returns `None` unless regular.
    #[inline(always)]
    fn limbs(&self, r: &[[f64; 3]; 3], out: &mut KernelOut, both: bool) -> Option<Limbs> {
        let mut w2 = [[0.0; 3]; 3];
        let mut w5 = [[0.0; 3]; 3];
        let mut l = Limbs::default();
        let mut min_limb = f64::INFINITY;
        let (lo2, hi2) = ((self.l2 - self.l3).powi(2), (self.l2 + self.l3).powi(2));
        for i in 0..3 {
            let p = self.w5p[i];
            let w = [dot(r[0], p), dot(r[1], p), dot(r[2], p)];
            w5[i] = w;
            let c = cross(self.w1[i], w);
            let measure = dot(c, c).sqrt();
            if measure < LIMB_SINGULAR_TOLERANCE || !measure.is_finite() {
                out.code = Code::Singular;
                return None;
            }
            min_limb = min_limb.min(measure);
            let inv = 1.0 / measure;
            let n = [c[0] * inv, c[1] * inv, c[2] * inv];
            w2[i] = n;
            let u1 = self.u1[i];
            let u2 = [self.rho_p * w[0], self.rho_p * w[1], self.rho_p * w[2]];
            let d = [u2[0] - u1[0], u2[1] - u1[1], u2[2] - u1[2]];
            let dd = dot(d, d);
            if dd > hi2 || dd < lo2 || dd == 0.0 {
                // Limbs in order, the first failure wins: as the scalar path.
                out.code = Code::Unreachable;
                let dist = dd.sqrt();
                out.reach_excess =
                    (dist - (self.l2 + self.l3)).max((self.l2 - self.l3).abs() - dist);
                return None;
            }
            let dist = dd.sqrt();
            let a = (self.l2 * self.l2 - self.l3 * self.l3 + dd) / (2.0 * dist);
            let b = (self.l2 * self.l2 - a * a).max(0.0).sqrt();
            let side = cross(n, d);
            let base = axpy(a / dist, d, u1);
            for (e, sign) in [(0, 1.0), (1, -1.0)] {
                if !both && e != self.elbow_slot(i) {
                    continue;
                }
                let j3 = axpy(sign * b / dist, side, base);
                let k2 = dot(n, cross(u1, j3)) * self.inv_l2;
                let k3 = dot(n, cross(j3, u2)) * self.inv_l3;
                l.k2[i][e] = k2;
                l.k3[i][e] = k3;
                l.ksum[i][e] = self.rho_b + self.rho_p + k2.abs() + k3.abs();
                {
                    // |d2 × d3| = |(J3 − U1) × (U2 − J3)| / (l2 l3), the same for both elbows.
                    let x = cross(
                        [j3[0] - u1[0], j3[1] - u1[1], j3[2] - u1[2]],
                        [u2[0] - j3[0], u2[1] - j3[1], u2[2] - j3[2]],
                    );
                    l.min_elbow = l
                        .min_elbow
                        .min(dot(x, x).sqrt() * self.inv_l2 * self.inv_l3);
                }
            }
        }
        l.c = [
            cross(w2[1], w2[2]),
            cross(w2[2], w2[0]),
            cross(w2[0], w2[1]),
        ];
        let det_q = dot(w2[0], l.c[0]);
        let m = [
            cross(w2[0], w5[0]),
            cross(w2[1], w5[1]),
            cross(w2[2], w5[2]),
        ];
        let det_m = dot(m[0], cross(m[1], m[2]));
        out.det_q = det_q;
        out.det_m = det_m;
        out.min_limb = min_limb;
        if det_q.abs() < DETERMINANT_SINGULAR_TOLERANCE
            || det_m.abs() < DETERMINANT_SINGULAR_TOLERANCE
        {
            out.code = Code::Singular;
            return None;
        }
        l.scale = self.inv_rp / det_q.abs();
        Some(l)
    }
}

/// Per-pose intermediate of [`KernelDesign`]: cofactor columns of `Q`, scale, and per limb and
/// elbow (`[+1, −1]`) the `k_2`, `k_3` and `K = Σ|k|`.
#[derive(Debug, Clone, Copy)]
struct Limbs {
    c: [[f64; 3]; 3],
    scale: f64,
    k2: [[f64; 2]; 3],
    k3: [[f64; 2]; 3],
    ksum: [[f64; 2]; 3],
    min_elbow: f64,
}

impl Default for Limbs {
    fn default() -> Self {
        Self {
            c: [[0.0; 3]; 3],
            scale: 0.0,
            k2: [[0.0; 2]; 3],
            k3: [[0.0; 2]; 3],
            ksum: [[0.0; 2]; 3],
            min_elbow: f64::INFINITY,
        }
    }
}

/// Poses in structure-of-arrays form (rad).
#[derive(Debug, Clone, Copy)]
pub struct Poses<'a> {
    /// Tilt directions.
    pub xi_z: &'a [f64],
    /// Inclinations.
    pub xi_x: &'a [f64],
    /// Redundant angles.
    pub phi: &'a [f64],
}

/// Evaluate every pose into `out` (same length), in parallel on the current rayon pool in
/// chunks of 4096 poses.
pub fn evaluate_batch(m: &Mechanism, poses: Poses, per_source: bool, out: &mut [KernelOut]) {
    let k = KernelDesign::new(m);
    let n = out
        .len()
        .min(poses.xi_z.len())
        .min(poses.xi_x.len())
        .min(poses.phi.len());
    out[..n]
        .par_chunks_mut(4096)
        .enumerate()
        .for_each(|(c, chunk)| {
            let base = c * 4096;
            for (j, o) in chunk.iter_mut().enumerate() {
                let i = base + j;
                *o = k.evaluate(poses.xi_z[i], poses.xi_x[i], poses.phi[i], per_source);
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::{evaluate_pose, Detail, Status};
    use crate::test_support::{arb_case, proptest_config, reference_mechanism};
    use proptest::prelude::*;

    #[test]
    fn reference_rows() {
        let m = reference_mechanism([crate::mechanism::Elbow::Plus; 3]);
        let k = KernelDesign::new(&m).evaluate(0.3, 0.5, 0.9, true);
        assert_eq!(k.code, Code::Ok);
        assert!((k.index - 10.1660735361).abs() < 1e-9);
        assert!((k.det_q + 0.876999862118).abs() < 1e-11);
        assert!((k.det_m + 0.576694030315).abs() < 1e-11);
    }

    proptest! {
        #![proptest_config(proptest_config(512))]
        /// The kernel equals the scalar path (status, index, determinants, per-source shares).
        #[test]
        fn kernel_equals_scalar_path((m, pose) in arb_case()) {
            let k = KernelDesign::new(&m).evaluate(pose.xi_z, pose.xi_x, pose.phi, true);
            let s = evaluate_pose(&m, 1e-4, &pose, Detail::Summary);
            let code = match s.status { Status::Ok => Code::Ok, Status::Unreachable => Code::Unreachable, Status::Singular => Code::Singular };
            prop_assert_eq!(k.code, code);
            if code == Code::Ok {
                let idx = s.error_index.unwrap();
                prop_assert!((k.index - idx).abs() <= 1e-11 * idx, "{} vs {}", k.index, idx);
                prop_assert!((k.det_q - s.det_q.unwrap()).abs() < 1e-13);
                prop_assert!((k.det_m - s.det_m.unwrap()).abs() < 1e-13);
                prop_assert!((k.min_limb - s.min_limb_measure.unwrap()).abs() < 1e-14);
                let pd = match crate::workspace::evaluate_pose(&m, &pose) { crate::workspace::PointValue::Ok(d) => d, _ => unreachable!() };
                prop_assert!((k.min_elbow - pd.min_elbow).abs() < 1e-12);
                for (a, b) in k.per_source.iter().zip(s.per_source.unwrap()) {
                    prop_assert!((a - b).abs() <= 1e-11 * (1.0 + b));
                }
            }
        }
    }

    #[test]
    fn batch_equals_one_by_one() {
        let m = reference_mechanism([crate::mechanism::Elbow::Minus; 3]);
        let n = 10_007;
        let z: Vec<f64> = (0..n)
            .map(|i| (i as f64 * 0.618).rem_euclid(std::f64::consts::TAU))
            .collect();
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.377).rem_euclid(1.3)).collect();
        let p: Vec<f64> = (0..n)
            .map(|i| (i as f64 * 0.911).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI)
            .collect();
        let mut out = vec![KernelOut::default(); n];
        evaluate_batch(
            &m,
            Poses {
                xi_z: &z,
                xi_x: &x,
                phi: &p,
            },
            true,
            &mut out,
        );
        let k = KernelDesign::new(&m);
        for i in (0..n).step_by(97) {
            assert_eq!(out[i], k.evaluate(z[i], x[i], p[i], true));
        }
    }
}
