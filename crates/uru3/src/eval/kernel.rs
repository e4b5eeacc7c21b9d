//! The batch evaluation kernel (issue 5): the normalised uncompensatable error index, `det Q`,
//! `det M` and the per-source shares of many poses of one design, with no heap allocation per
//! pose, SIMD across poses, and rayon across cores.
//!
//! It computes exactly what [`crate::eval::report::evaluate_pose`] reports for the summary columns, by
//! the same formulas (SPEC §3 inverse kinematics, SPEC §4 closed form), rewritten without the
//! general-purpose types: per pose, three `sin_cos`, the three limbs' axes and middle joints,
//! `k_2`, `k_3` in closed form (`k_1 = rhoB`, `k_4 = rhoP`), the cofactors of `Q`, and the four
//! sign patterns of the worst case. The tests check it against the scalar path.
//!
//! The arithmetic is written once, on `lanes::V<N>` lanes: `N = 1` for one pose, `N = 8`
//! (AVX-512), `4` (AVX2 + FMA) or `2` (baseline) for the batch, the widest the CPU has (checked
//! at run time). Every lane runs the whole computation; what fails (out of reach, singular) is
//! decided in lanes, branch-free, as each limb is computed, in the same order as the scalar
//! path (limb by limb: singular, then out of reach, the first failure wins; then the
//! determinants), and each group of lanes is stored straight into the output. Only the design's
//! own elbow is computed for the batch. One pose and a batch give identical bits.

// Lane loops index several arrays by the lane number; iterators would hide that.
#![allow(clippy::needless_range_loop)]

use crate::accuracy::error_model::DETERMINANT_SINGULAR_TOLERANCE;
use crate::accuracy::worst_case::worst_over_signs_lanes;
use crate::kinematics::ik::LIMB_SINGULAR_TOLERANCE;
use crate::lanes::{axpy, cross, dot, scale, sin_cos_all, splat3, sub, V, V3};
use crate::model::mechanism::Mechanism;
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

/// `s` (at most `L` values) in lanes, the rest zero (a padded last group).
#[inline(always)]
fn gather<const L: usize>(s: &[f64]) -> V<L> {
    let mut v = [0.0; L];
    v[..s.len()].copy_from_slice(s);
    V(v)
}

/// `R = Rz(xi_z) Rx(xi_x) Rz(phi)` (paper eq. 1), rows, per lane: the kernel's one home of it.
#[inline(always)]
fn rotation<const N: usize>(xi_z: V<N>, xi_x: V<N>, phi: V<N>) -> [V3<N>; 3] {
    let [(sz, cz), (sx, cx), (sp, cp)] = sin_cos_all([xi_z, xi_x, phi]);
    [
        [cz * cp - sz * cx * sp, -(cz * sp) - sz * cx * cp, sz * sx],
        [
            sz * cp + cz * cx * sp,
            -(sz * sp) + cz * cx * cp,
            -(cz * sx),
        ],
        [sx * sp, sx * cp, cx],
    ]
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

/// Per-lane intermediate of [`KernelDesign`]: the outcome decided in lanes ([`Self::code`]),
/// the determinants, the least limb and elbow measures, the reach excess, the cofactor columns
/// of `Q`, the scale, and per limb and elbow (`[+1, −1]`) the `k_2`, `k_3` and `K = Σ|k|`.
#[derive(Debug, Clone, Copy)]
struct Limbs<const N: usize> {
    /// Outcome per lane, as a [`Code`] number (`0.0` ok, `1.0` unreachable, `2.0` singular,
    /// `3.0` not finite): the first failure in the scalar path's order wins.
    code: V<N>,
    /// Whether every limb passed (singular or not reachable decided before the determinants):
    /// the determinants and least measures are reported.
    limbs_passed: [bool; N],
    /// When unreachable: how far `|U2 − U1|` lies outside `[|l2 − l3|, l2 + l3]` (length).
    reach_excess: V<N>,
    det_q: V<N>,
    det_m: V<N>,
    min_limb: V<N>,
    min_elbow: V<N>,
    c: [V3<N>; 3],
    scale: V<N>,
    k2: [[V<N>; 2]; 3],
    k3: [[V<N>; 2]; 3],
    ksum: [[V<N>; 2]; 3],
}

/// The [`Code`] of each code number of [`Limbs::code`] (a table, not a `match`: no branch).
const CODES: [Code; 4] = [Code::Ok, Code::Unreachable, Code::Singular, Code::NotFinite];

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
        let mut out = [KernelOut::default()];
        if per_source {
            self.evaluate_lanes::<1, true>(V([xi_z]), V([xi_x]), V([phi]), &mut out);
        } else {
            self.evaluate_lanes::<1, false>(V([xi_z]), V([xi_x]), V([phi]), &mut out);
        }
        out[0]
    }

    /// Evaluate many poses into `out` (the shortest of the four lengths) on the calling
    /// thread, with the widest vector unit this CPU has: the same bits as [`Self::evaluate`]
    /// one by one.
    pub fn evaluate_many(&self, poses: Poses, per_source: bool, out: &mut [KernelOut]) {
        self.evaluate_many_with(*SIMD, poses, per_source, out);
    }

    /// [`Self::evaluate_many`] with at most the vector unit `simd` (never wider than the CPU
    /// has): to compare the paths. Every path gives the same bits.
    pub fn evaluate_many_with(
        &self,
        simd: Simd,
        poses: Poses,
        per_source: bool,
        out: &mut [KernelOut],
    ) {
        let n = poses.len().min(out.len());
        evaluate_chunk(simd, self, poses.range(0, n), per_source, &mut out[..n]);
    }

    /// Evaluate `N` poses into `out` (paper eq. 1 angles per lane); the per-source shares when
    /// `PER_SOURCE`. Branch-free: the outcome is decided in lanes, then every lane is stored.
    #[inline(always)]
    fn evaluate_lanes<const N: usize, const PER_SOURCE: bool>(
        &self,
        xi_z: V<N>,
        xi_x: V<N>,
        phi: V<N>,
        out: &mut [KernelOut; N],
    ) {
        // Non-finite lanes compute on zeros and are reported by name.
        let mut finite = [true; N];
        let (mut z, mut x, mut p) = (xi_z, xi_x, phi);
        let (inf, zero) = (f64::INFINITY, 0.0);
        for l in 0..N {
            finite[l] = (xi_z.0[l].abs() < inf) & (xi_x.0[l].abs() < inf) & (phi.0[l].abs() < inf);
            z.0[l] = if finite[l] { z.0[l] } else { zero };
            x.0[l] = if finite[l] { x.0[l] } else { zero };
            p.0[l] = if finite[l] { p.0[l] } else { zero };
        }
        let mut code = V::splat(0.0);
        for l in 0..N {
            code.0[l] = if finite[l] { 0.0 } else { 3.0 };
        }
        let l = self.limbs::<N, false>(&rotation(z, x, p), code);
        // Plain arrays and `if`, not `array::map` or closures: those would not inline into the
        // vector context.
        // The design's own elbows are in slot 0 (see `Self::limb`).
        let e = [0; 3];
        let ksum = [l.ksum[0][0], l.ksum[1][0], l.ksum[2][0]];
        let index = worst_over_signs_lanes(&l.c, ksum) * l.scale;
        let shares = if PER_SOURCE {
            let k2 = [
                l.k2[0][e[0]].abs(),
                l.k2[1][e[1]].abs(),
                l.k2[2][e[2]].abs(),
            ];
            let k3 = [
                l.k3[0][e[0]].abs(),
                l.k3[1][e[1]].abs(),
                l.k3[2][e[2]].abs(),
            ];
            [
                worst_over_signs_lanes(&l.c, [V::splat(self.rho_b); 3]) * l.scale,
                worst_over_signs_lanes(&l.c, k2) * l.scale,
                worst_over_signs_lanes(&l.c, k3) * l.scale,
                worst_over_signs_lanes(&l.c, [V::splat(self.rho_p); 3]) * l.scale,
            ]
        } else {
            [V::splat(0.0); 4]
        };
        store(&l, index, &shares, out);
    }

    /// The normalised index of every elbow class of [`crate::model::modes::ELBOW_CLASSES`] at
    /// rotation `r` (rows), with the determinants, least limb and elbow measures; `None` where
    /// a limb is singular or out of reach or `Jx` is singular.
    pub fn evaluate_classes(&self, r: &[[f64; 3]; 3]) -> Option<(KernelOut, [f64; 4])> {
        let mut out = [None];
        self.classes_lanes(&r.map(|row| row.map(|x| V([x]))), &mut out);
        out[0]
    }

    /// [`Self::evaluate_classes`] at the rotations of many poses (paper eq. 1, computed in the
    /// kernel's own arithmetic), into `out` (the shortest length), on the calling thread.
    /// Non-finite angles give `None`.
    pub fn evaluate_classes_poses(&self, poses: Poses, out: &mut [Option<(KernelOut, [f64; 4])>]) {
        let n = poses.len().min(out.len());
        classes_poses_chunk(*SIMD, self, poses.range(0, n), &mut out[..n])
    }

    #[inline(always)]
    fn classes_poses_chunk<const L: usize>(
        &self,
        poses: Poses,
        out: &mut [Option<(KernelOut, [f64; 4])>],
    ) {
        let n = out.len();
        for from in (0..n).step_by(L) {
            let to = (from + L).min(n);
            let lanes = |s: &[f64]| gather::<L>(&s[from..to]);
            let mut o = [None; L];
            // Non-finite angles need no care: their sin_cos is NaN (libm), so the lane is
            // decided singular.
            let r = rotation(lanes(poses.xi_z), lanes(poses.xi_x), lanes(poses.phi));
            self.classes_lanes(&r, &mut o);
            out[from..to].copy_from_slice(&o[..to - from]);
        }
    }

    #[inline(always)]
    fn classes_lanes<const N: usize>(
        &self,
        r: &[V3<N>; 3],
        out: &mut [Option<(KernelOut, [f64; 4])>; N],
    ) {
        let l = self.limbs::<N, true>(r, V::splat(0.0));
        // A loop, not `array::map`: its closure would not inline into the vector context.
        let mut idx = [V::splat(0.0); 4];
        for (c, elbows) in crate::model::modes::ELBOW_CLASSES.iter().enumerate() {
            let e = |i: usize| usize::from(elbows[i].sign() < 0.0);
            let k = [l.ksum[0][e(0)], l.ksum[1][e(1)], l.ksum[2][e(2)]];
            idx[c] = worst_over_signs_lanes(&l.c, k) * l.scale;
        }
        let mut k = [KernelOut::default(); N];
        store(&l, V::splat(0.0), &[V::splat(0.0); 4], &mut k);
        for (lane, o) in out.iter_mut().enumerate() {
            *o = if k[lane].code == Code::Ok {
                let at = [
                    idx[0].at(lane),
                    idx[1].at(lane),
                    idx[2].at(lane),
                    idx[3].at(lane),
                ];
                Some((k[lane], at))
            } else {
                None
            };
        }
    }

    /// The elbow-independent geometry and the `k` of every limb at rotation `r` (rows), for
    /// both elbows (`BOTH`) or only the design's own, computed in every lane whatever its
    /// outcome, and the outcome decided in lanes as the scalar path decides it, starting from
    /// `code` (`3.0` marks a lane already decided not finite): limbs in order (singular, then
    /// out of reach; the first failure wins), then `det Q`, `det M`.
    #[inline(always)]
    fn limbs<const N: usize, const BOTH: bool>(&self, r: &[V3<N>; 3], code: V<N>) -> Limbs<N> {
        let zero = V::splat(0.0);
        let mut w2 = [[zero; 3]; 3];
        let mut w5 = [[zero; 3]; 3];
        let mut l = Limbs {
            code,
            limbs_passed: [false; N],
            reach_excess: zero,
            det_q: zero,
            det_m: zero,
            min_limb: V::splat(f64::INFINITY),
            min_elbow: zero,
            c: [[zero; 3]; 3],
            scale: zero,
            k2: [[zero; 2]; 3],
            k3: [[zero; 2]; 3],
            ksum: [[zero; 2]; 3],
        };
        // The least |(J3 − U1) × (U2 − J3)|², its square root taken once at the end: the
        // square root and the positive scale are monotone, so this is the least measure bit
        // for bit.
        let mut min_elbow2 = V::splat(f64::INFINITY);
        let (lo, hi) = ((self.l2 - self.l3).abs(), self.l2 + self.l3);
        let (lo2, hi2) = ((self.l2 - self.l3).powi(2), hi.powi(2));
        let limits = [lo, hi, lo2, hi2];
        for i in 0..3 {
            (w2[i], w5[i]) = self.limb::<N, BOTH>(i, r, limits, &mut l, &mut min_elbow2);
        }
        l.min_elbow = min_elbow2.sqrt() * V::splat(self.inv_l2 * self.inv_l3);
        l.c = [
            cross(w2[1], w2[2]),
            cross(w2[2], w2[0]),
            cross(w2[0], w2[1]),
        ];
        l.det_q = dot(w2[0], l.c[0]);
        let m = [
            cross(w2[0], w5[0]),
            cross(w2[1], w5[1]),
            cross(w2[2], w5[2]),
        ];
        l.det_m = dot(m[0], cross(m[1], m[2]));
        l.scale = V::splat(self.inv_rp) / l.det_q.abs();
        for j in 0..N {
            let passed = l.code.0[j] == 0.0;
            let singular = (l.det_q.0[j].abs() < DETERMINANT_SINGULAR_TOLERANCE)
                | (l.det_m.0[j].abs() < DETERMINANT_SINGULAR_TOLERANCE);
            l.limbs_passed[j] = passed;
            l.code.0[j] = if passed & singular { 2.0 } else { l.code.0[j] };
        }
        l
    }

    /// Limb `i` of [`Self::limbs`] at rotation `r`: its `k` into `l`, its verdict (singular,
    /// else out of reach by how far) into the lanes no earlier limb failed, its least
    /// `|(J3 − U1) × (U2 − J3)|²` into `min_elbow2`; returns its `w2` and `w5` (unit vectors).
    /// `limits` are `|l2 − l3|`, `l2 + l3` and their squares.
    #[inline(always)]
    fn limb<const N: usize, const BOTH: bool>(
        &self,
        i: usize,
        r: &[V3<N>; 3],
        limits: [f64; 4],
        l: &mut Limbs<N>,
        min_elbow2: &mut V<N>,
    ) -> (V3<N>, V3<N>) {
        let [lo, hi, lo2, hi2] = limits;
        let (zero, l2, l3) = (V::splat(0.0), V::splat(self.l2), V::splat(self.l3));
        let p = splat3(self.w5p[i]);
        let w = [dot(r[0], p), dot(r[1], p), dot(r[2], p)];
        let c = cross(splat3(self.w1[i]), w);
        let measure = dot(c, c).sqrt();
        l.min_limb = l.min_limb.min(measure);
        let n = scale(V::splat(1.0) / measure, c);
        let u1 = splat3(self.u1[i]);
        let u2 = scale(V::splat(self.rho_p), w);
        let d = sub(u2, u1);
        let dd = dot(d, d);
        let dist = dd.sqrt();
        // This limb's verdict where no earlier one failed: singular (or not finite), else
        // out of reach (with how far).
        for j in 0..N {
            let (m, q) = (measure.0[j], dd.0[j]);
            let open = l.code.0[j] == 0.0;
            // Not `m < tol || !m.is_finite()` written out: NaN fails both comparisons.
            let regular = (LIMB_SINGULAR_TOLERANCE..f64::INFINITY).contains(&m);
            let singular = !regular;
            let unreachable = !singular & ((q > hi2) | (q < lo2) | (q == 0.0));
            let (over, under) = (dist.0[j] - hi, lo - dist.0[j]);
            let excess = if over > under { over } else { under };
            l.reach_excess.0[j] = if open & unreachable {
                excess
            } else {
                l.reach_excess.0[j]
            };
            let verdict = if singular { 2.0 } else { 1.0 };
            l.code.0[j] = if open & (singular | unreachable) {
                verdict
            } else {
                l.code.0[j]
            };
        }
        let inv_dist = V::splat(1.0) / dist;
        let a = (l2 * l2 - l3 * l3 + dd) * V::splat(0.5) * inv_dist;
        let b = (l2 * l2 - a * a).max(zero).sqrt();
        let side = cross(n, d);
        let base = axpy(a * inv_dist, d, u1);
        // Both elbows in slots `[+1, −1]`, or only the design's own, in slot 0 (a constant
        // slot keeps the vectors in registers).
        for e in 0..if BOTH { 2 } else { 1 } {
            let sign = if BOTH { [1.0, -1.0][e] } else { self.elbow[i] };
            let j3 = axpy(V::splat(sign) * b * inv_dist, side, base);
            let k2 = dot(n, cross(u1, j3)) * V::splat(self.inv_l2);
            let k3 = dot(n, cross(j3, u2)) * V::splat(self.inv_l3);
            l.k2[i][e] = k2;
            l.k3[i][e] = k3;
            l.ksum[i][e] = V::splat(self.rho_b + self.rho_p) + k2.abs() + k3.abs();
            // |d2 × d3| = |(J3 − U1) × (U2 − J3)| / (l2 l3), the same for both elbows.
            let x = cross(sub(j3, u1), sub(u2, j3));
            *min_elbow2 = min_elbow2.min(dot(x, x));
        }
        (n, w)
    }

    /// Evaluate a run of poses into `out` on the calling thread, in groups of `L` lanes (the
    /// last group padded), each group stored straight into `out`.
    #[inline(always)]
    fn evaluate_chunk<const L: usize>(
        &self,
        poses: Poses,
        per_source: bool,
        out: &mut [KernelOut],
    ) {
        if per_source {
            self.evaluate_groups::<L, true>(poses, out)
        } else {
            self.evaluate_groups::<L, false>(poses, out)
        }
    }

    #[inline(always)]
    fn evaluate_groups<const L: usize, const PER_SOURCE: bool>(
        &self,
        poses: Poses,
        out: &mut [KernelOut],
    ) {
        let n = out.len();
        let full = n - n % L;
        for (g, o) in out[..full].chunks_exact_mut(L).enumerate() {
            let from = g * L;
            let lanes = |s: &[f64]| V::<L>(s[from..from + L].try_into().expect("L poses"));
            let o: &mut [KernelOut; L] = o.try_into().expect("L outputs");
            self.evaluate_lanes::<L, PER_SOURCE>(
                lanes(poses.xi_z),
                lanes(poses.xi_x),
                lanes(poses.phi),
                o,
            );
        }
        if full < n {
            let lanes = |s: &[f64]| gather::<L>(&s[full..n]);
            let mut o = [KernelOut::default(); L];
            self.evaluate_lanes::<L, PER_SOURCE>(
                lanes(poses.xi_z),
                lanes(poses.xi_x),
                lanes(poses.phi),
                &mut o,
            );
            out[full..].copy_from_slice(&o[..n - full]);
        }
    }
}

/// Store `N` lanes of results into `out`, zero where the outcome does not report them (as
/// [`KernelOut`] documents): the index and shares only where ok, the determinants and least
/// measures where every limb passed, the reach excess where unreachable.
#[inline(always)]
fn store<const N: usize>(l: &Limbs<N>, index: V<N>, shares: &[V<N>; 4], out: &mut [KernelOut; N]) {
    let mut ok = [false; N];
    for j in 0..N {
        ok[j] = l.code.0[j] == 0.0;
    }
    let passed = &l.limbs_passed;
    // The columns as whole vectors, zeroed in lanes (selects), then put in memory
    // (`black_box`): else LLVM scalarises the last vector operations (the worst case's square
    // root, the scale) into the lane-by-lane stores below.
    let columns = std::hint::black_box([
        l.code,
        keep(&ok, index),
        keep(passed, l.det_q),
        keep(passed, l.det_m),
        keep(&ok, shares[0]),
        keep(&ok, shares[1]),
        keep(&ok, shares[2]),
        keep(&ok, shares[3]),
        keep(passed, l.min_limb),
        keep(passed, l.min_elbow),
        // Zero unless this lane was decided out of reach.
        l.reach_excess,
    ]);
    for j in 0..N {
        let c = |k: usize| columns[k].0[j];
        out[j] = KernelOut {
            code: CODES[(c(0) as usize) & 3],
            index: c(1),
            det_q: c(2),
            det_m: c(3),
            per_source: [c(4), c(5), c(6), c(7)],
            min_limb: c(8),
            min_elbow: c(9),
            reach_excess: c(10),
        };
    }
}

/// `v` where `mask`, else zero, per lane.
#[inline(always)]
fn keep<const N: usize>(mask: &[bool; N], v: V<N>) -> V<N> {
    let mut r = v;
    for j in 0..N {
        r.0[j] = if mask[j] { v.0[j] } else { 0.0 };
    }
    r
}

/// Defines `$name`, which runs `KernelDesign::$body` compiled for the widest vector unit this
/// CPU has (checked at run time): AVX-512 with 8 lanes (one register per value), AVX2 + FMA
/// with 4, else the baseline (SSE2 on x86-64) with 2. All compile the same IEEE operations, so
/// they give the same bits. (A closure passed to a `#[target_feature]` function is not inlined
/// into it, so each entry point is spelled out.)
macro_rules! dispatched {
    ($name:ident, $body:ident, ($($arg:ident: $ty:ty),*)) => {
        fn $name(simd: Simd, k: &KernelDesign, $($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2,fma")]
                fn avx512(k: &KernelDesign, $($arg: $ty),*) {
                    k.$body::<8>($($arg),*)
                }
                #[target_feature(enable = "avx2,fma")]
                fn avx2(k: &KernelDesign, $($arg: $ty),*) {
                    k.$body::<4>($($arg),*)
                }
                match simd.min(*SIMD) {
                    // SAFETY: the CPU has the features the function is compiled for (detected,
                    // and `simd` is never wider than what was detected).
                    Simd::Avx512 => return unsafe { avx512(k, $($arg),*) },
                    Simd::Avx2 => return unsafe { avx2(k, $($arg),*) },
                    Simd::Baseline => {}
                }
            }
            k.$body::<2>($($arg),*)
        }
    };
}
dispatched!(evaluate_chunk, evaluate_chunk, (poses: Poses, per_source: bool, out: &mut [KernelOut]));
dispatched!(classes_poses_chunk, classes_poses_chunk, (poses: Poses, out: &mut [Option<(KernelOut, [f64; 4])>]));

/// The vector unit the batch kernel uses on this CPU (ordered narrow to wide).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Simd {
    /// The target's baseline: 2 lanes.
    Baseline,
    /// AVX2 + FMA: 4 lanes.
    Avx2,
    /// AVX-512 (F, DQ, VL): 8 lanes.
    Avx512,
}

/// Detected once. `URU3_SIMD=avx2|baseline` narrows it (to compare the paths in benchmarks).
pub static SIMD: std::sync::LazyLock<Simd> = std::sync::LazyLock::new(|| {
    #[cfg(target_arch = "x86_64")]
    let best = if std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx512dq")
        && std::arch::is_x86_feature_detected!("avx512vl")
    {
        Simd::Avx512
    } else if std::arch::is_x86_feature_detected!("avx2")
        && std::arch::is_x86_feature_detected!("fma")
    {
        Simd::Avx2
    } else {
        Simd::Baseline
    };
    #[cfg(not(target_arch = "x86_64"))]
    let best = Simd::Baseline;
    match std::env::var("URU3_SIMD").as_deref() {
        Ok("baseline") => Simd::Baseline,
        Ok("avx2") if best == Simd::Avx512 => Simd::Avx2,
        _ => best,
    }
});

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

impl<'a> Poses<'a> {
    /// Number of complete poses: the shortest of the three slices.
    pub fn len(&self) -> usize {
        self.xi_z.len().min(self.xi_x.len()).min(self.phi.len())
    }

    /// Whether there is no complete pose.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn range(&self, from: usize, to: usize) -> Poses<'a> {
        Poses {
            xi_z: &self.xi_z[from..to],
            xi_x: &self.xi_x[from..to],
            phi: &self.phi[from..to],
        }
    }
}

/// Poses per rayon task of [`evaluate_batch`].
const CHUNK: usize = 4096;

/// Evaluate every pose into `out` (the shortest of the four lengths), in parallel on the
/// current rayon pool in chunks of 4096 poses.
pub fn evaluate_batch(m: &Mechanism, poses: Poses, per_source: bool, out: &mut [KernelOut]) {
    let k = KernelDesign::new(m);
    let n = poses.len().min(out.len());
    out[..n]
        .par_chunks_mut(CHUNK)
        .enumerate()
        .for_each(|(c, chunk)| {
            let from = c * CHUNK;
            let p = poses.range(from, from + chunk.len());
            evaluate_chunk(*SIMD, &k, p, per_source, chunk);
        });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::report::{evaluate_pose, Detail};
    use crate::model::outcome::Status;
    use crate::test_support::{arb_case, proptest_config, reference_mechanism};
    use proptest::prelude::*;

    #[test]
    fn reference_rows() {
        let m = reference_mechanism([crate::model::mechanism::Elbow::Plus; 3]);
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
                let cfg = crate::kinematics::ik::inverse_kinematics_at(&m, &pose).unwrap();
                let min_elbow = cfg.limbs.iter().map(|l| l.elbow_measure()).fold(f64::INFINITY, f64::min);
                prop_assert!((k.min_elbow - min_elbow).abs() < 1e-12);
                for (a, b) in k.per_source.iter().zip(s.per_source.unwrap()) {
                    prop_assert!((a - b).abs() <= 1e-11 * (1.0 + b));
                }
            }
        }
    }

    /// Every vector path this CPU has gives the bits of the one-pose path, also for a padded
    /// last group, non-finite and far-out angles.
    #[test]
    fn every_simd_path_equals_one_pose() {
        use crate::model::mechanism::Elbow;
        // The reference design reaches every pose; shorter links reach about half of them
        // (out-of-reach lanes mixed with ok ones in the same groups).
        let elbows = [Elbow::Plus, Elbow::Minus, Elbow::Plus];
        let short = Mechanism::try_new(1.0, 1.4, 0.9, 0.5, 1.5, 1.5, elbows).unwrap();
        every_simd_path_equals_one_pose_for(&reference_mechanism([Elbow::Plus; 3]), false);
        every_simd_path_equals_one_pose_for(&short, true);
    }

    fn every_simd_path_equals_one_pose_for(m: &Mechanism, out_of_reach: bool) {
        let k = KernelDesign::new(m);
        let n = 1003;
        let mut z: Vec<f64> = (0..n).map(|i| i as f64 * 0.0917 - 40.0).collect();
        // Inclinations up to 3.1 rad: some poses out of reach or singular.
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.377).rem_euclid(3.1)).collect();
        let p: Vec<f64> = (0..n)
            .map(|i| (i as f64 * 0.911).rem_euclid(7.0) - 3.5)
            .collect();
        z[5] = f64::NAN;
        z[17] = 3.0e7;
        z[18] = f64::INFINITY;
        let poses = Poses {
            xi_z: &z,
            xi_x: &x,
            phi: &p,
        };
        // One pose's classes through one lane.
        let one = |i: usize| {
            let r = rotation(V([z[i]]), V([x[i]]), V([p[i]]));
            let mut o = [None];
            k.classes_lanes(&r, &mut o);
            o[0]
        };
        for simd in [Simd::Baseline, Simd::Avx2, Simd::Avx512] {
            if simd > *SIMD {
                continue;
            }
            for per_source in [false, true] {
                let mut out = vec![KernelOut::default(); n];
                evaluate_chunk(simd, &k, poses, per_source, &mut out);
                let mut seen = [0; 4];
                for i in 0..n {
                    assert_eq!(
                        out[i],
                        k.evaluate(z[i], x[i], p[i], per_source),
                        "{simd:?} pose {i}"
                    );
                    seen[out[i].code as usize] += 1;
                    assert_reported_only(&out[i]);
                }
                // Ok, not finite and (the short links) out of reach occur, mixed within groups.
                assert!(
                    seen[Code::Ok as usize] > 0 && seen[Code::NotFinite as usize] > 0,
                    "{seen:?}"
                );
                let unreachable = seen[Code::Unreachable as usize];
                assert_eq!(unreachable > 100, out_of_reach, "{seen:?}");
            }
            let mut classes = vec![None; n];
            classes_poses_chunk(simd, &k, poses, &mut classes);
            for i in 0..n {
                assert_eq!(classes[i], one(i), "{simd:?} pose {i}");
            }
        }
        assert_eq!(k.evaluate(z[5], x[5], p[5], false).code, Code::NotFinite);
    }

    /// The fields an outcome does not report are zero (as [`KernelOut`] documents): index and
    /// shares unless ok, the determinants and least measures unless every limb passed, the
    /// reach excess unless unreachable (then positive).
    fn assert_reported_only(o: &KernelOut) {
        if o.code != Code::Ok {
            assert_eq!((o.index, o.per_source), (0.0, [0.0; 4]), "{o:?}");
        }
        if matches!(o.code, Code::Unreachable | Code::NotFinite) {
            assert_eq!(
                [o.det_q, o.det_m, o.min_limb, o.min_elbow],
                [0.0; 4],
                "{o:?}"
            );
        }
        if o.code == Code::Unreachable {
            assert!(o.reach_excess > 0.0, "{o:?}");
        } else {
            assert_eq!(o.reach_excess, 0.0, "{o:?}");
        }
    }

    #[test]
    fn batch_equals_one_by_one() {
        let m = reference_mechanism([crate::model::mechanism::Elbow::Minus; 3]);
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
