//! The batch evaluation kernel: the normalised uncompensatable error index, `det Q`,
//! `det M` and the per-source shares of many poses of one design, with no heap allocation per
//! pose, SIMD across poses, and rayon across cores.
//!
//! It computes what [`crate::eval::report::evaluate_pose`] reports for the summary columns
//! (CONVENTIONS §3 inverse kinematics, CONVENTIONS §4 closed form), rewritten without the general-purpose types and
//! reduced to what the index needs: per pose, three `sin_cos`, `R`, and per limb `w = R w5`,
//! `c = w1 × w` and `cos = w1·w`, from which `|d|² = ρP² + ρB² + 2 ρB ρP cos`, one division for
//! `1/|c|` and `1/|d|²`, the middle joint's `t = a/|d|` and `s = b/|d|`, and `k_2`, `k_3` in
//! closed form (`k_1 = rhoB`, `k_4 = rhoP`; see `KernelDesign::limb`) follow; then the
//! cofactors of `Q`, `det M` and the four sign patterns of the worst case. The tests check it
//! against the scalar path (1e-11 relative on random designs and poses).
//!
//! The arithmetic is written once, on `crate::lanes::V` over a vector unit: one lane for one
//! pose, 8 (AVX-512), 4 (AVX2) or 2 (SSE2) for the batch, the widest the CPU has (checked at run
//! time), each value in one register. Every lane runs the whole computation; what fails (out of
//! reach, singular) is decided in lanes by masks and selects, as each limb is computed, in the
//! same order as the scalar path (limb by limb: singular, then out of reach, the first failure
//! wins; then the determinants), and each group of lanes is stored straight into the output's
//! columns ([`crate::eval::batch::Batch`]), one vector store per quantity; a column not asked
//! for is not computed. Only the design's own elbow is computed for the batch. One pose and a
//! batch give identical bits on every unit. With `[hardware]` the lanes also give the joint
//! slack (closed form, below) and the bodies' clearance shortfall (`crate::eval::clearance`).

// Lane loops index several arrays by the lane number; iterators would hide that.
#![allow(clippy::needless_range_loop)]

use crate::accuracy::error_model::DETERMINANT_SINGULAR_TOLERANCE;
use crate::accuracy::worst_case::worst_over_signs_lanes;
use crate::eval::batch::{Batch, BatchMut, ClassOut, Code, Columns, KernelOut};
use crate::eval::clearance::{ClearanceConstants, LimbPoints};
use crate::kinematics::ik::LIMB_SINGULAR_TOLERANCE;
use crate::lanes::{
    add3, cross, dot, scale, sin_cos_all, splat3, sub3, Mask, Scalar, Simd as Unit, V, V3,
};
#[cfg(target_arch = "x86_64")]
use crate::lanes::{Avx2, Avx512, Sse2};
use crate::model::mechanism::{Mechanism, SlackConstants};
use rayon::prelude::*;

mod classes;

/// `R = Rz(xi_z) Rx(xi_x) Rz(phi)` (paper eq. 1), rows, per lane: the kernel's one home of it.
#[inline(always)]
fn rotation<S: Unit>(xi_z: V<S>, xi_x: V<S>, phi: V<S>) -> [V3<S>; 3] {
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

/// The rows of a rotation matrix, as the kernel's class and clearance entry points take it.
pub fn rows_of(r: &nalgebra::Matrix3<f64>) -> [[f64; 3]; 3] {
    [0, 1, 2].map(|i| [r[(i, 0)], r[(i, 1)], r[(i, 2)]])
}

/// The design's constants in the kernel's layout.
#[derive(Debug, Clone, Copy)]
pub struct KernelDesign {
    w1: [[f64; 3]; 3],
    w5p: [[f64; 3]; 3],
    rho_b: f64,
    rho_p: f64,
    l2: f64,
    l3: f64,
    inv_l2: f64,
    inv_l3: f64,
    elbow: [f64; 3],
    inv_rp: f64,
    /// Whether the design limits a joint: only then are the joint slacks computed.
    limited: bool,
    /// [`crate::model::mechanism::JointLimits::slack_constants`].
    joint: SlackConstants,
    /// The bodies' clearance check, when the design keeps one (`crate::eval::clearance`).
    clearance: Option<ClearanceConstants>,
}

/// Per-lane intermediate of [`KernelDesign`]: the outcome decided in lanes ([`Self::code`]),
/// the determinants, the least limb and elbow measures, the reach excess, the cofactor columns
/// of `Q`, the scale, and per limb and elbow (`[+1, −1]`) the `k_2`, `k_3`, `K = Σ|k|` and the
/// joint slack (`+∞` unless the design limits a joint).
#[derive(Clone, Copy)]
struct Limbs<S: Unit> {
    /// Outcome per lane, as a [`Code`] number (`0.0` ok, `1.0` unreachable, `2.0` singular,
    /// `3.0` not finite): the first failure in the scalar path's order wins.
    code: V<S>,
    /// Whether every limb passed (singular or not reachable decided before the determinants):
    /// the determinants and least measures are reported.
    limbs_passed: Mask<S>,
    /// When unreachable: how far `|U2 − U1|` lies outside `[|l2 − l3|, l2 + l3]` (length).
    reach_excess: V<S>,
    det_q: V<S>,
    det_m: V<S>,
    min_limb: V<S>,
    min_elbow: V<S>,
    c: [V3<S>; 3],
    scale: V<S>,
    k2: [[V<S>; 2]; 3],
    k3: [[V<S>; 2]; 3],
    ksum: [[V<S>; 2]; 3],
    joint: [[V<S>; 2]; 3],
    /// The limbs' points, computed only when the design keeps a clearance.
    points: LimbPoints<S>,
}

/// One group's results as they are reported: zero where the outcome does not report them (as
/// [`KernelOut`] documents), the one home of that rule: the index and shares only where ok,
/// the determinants and least measures where every limb passed, the reach excess where
/// unreachable. `code` holds [`Code`] numbers.
#[derive(Clone, Copy)]
struct Reported<S: Unit> {
    code: V<S>,
    index: V<S>,
    det_q: V<S>,
    det_m: V<S>,
    per_source: [V<S>; 4],
    min_limb: V<S>,
    min_elbow: V<S>,
    reach_excess: V<S>,
    joint_slack: V<S>,
    clearance_shortfall: V<S>,
}

impl<S: Unit> Reported<S> {
    /// `limits`: the pose's least joint slack and its clearance shortfall (reported where every
    /// limb passed).
    #[inline(always)]
    fn new(l: &Limbs<S>, index: V<S>, shares: &[V<S>; 4], limits: [V<S>; 2]) -> Self {
        let [joint_slack, clearance_shortfall] = limits;
        let zero = V::splat(0.0);
        let (ok, passed) = (l.code.eq(zero), l.limbs_passed);
        Reported {
            code: l.code,
            index: ok.select(index, zero),
            det_q: passed.select(l.det_q, zero),
            det_m: passed.select(l.det_m, zero),
            per_source: [
                ok.select(shares[0], zero),
                ok.select(shares[1], zero),
                ok.select(shares[2], zero),
                ok.select(shares[3], zero),
            ],
            min_limb: passed.select(l.min_limb, zero),
            min_elbow: passed.select(l.min_elbow, zero),
            // Zero unless this lane was decided out of reach.
            reach_excess: l.reach_excess,
            joint_slack: passed.select(joint_slack, zero),
            clearance_shortfall: passed.select(clearance_shortfall, zero),
        }
    }

    /// Into `out` (`S::LANES` records).
    #[inline(always)]
    fn store_rows(&self, out: &mut [KernelOut]) {
        let columns = [
            self.code.to_array(),
            self.index.to_array(),
            self.det_q.to_array(),
            self.det_m.to_array(),
            self.per_source[0].to_array(),
            self.per_source[1].to_array(),
            self.per_source[2].to_array(),
            self.per_source[3].to_array(),
            self.min_limb.to_array(),
            self.min_elbow.to_array(),
            self.reach_excess.to_array(),
            self.joint_slack.to_array(),
            self.clearance_shortfall.to_array(),
        ];
        let out = &mut out[..S::LANES];
        for j in 0..S::LANES {
            let c = |k: usize| columns[k][j];
            out[j] = KernelOut {
                code: Code::from_number(c(0) as usize),
                index: c(1),
                det_q: c(2),
                det_m: c(3),
                per_source: [c(4), c(5), c(6), c(7)],
                min_limb: c(8),
                min_elbow: c(9),
                reach_excess: c(10),
                joint_slack: c(11),
                clearance_shortfall: c(12),
            };
        }
    }

    /// Its first `k` lanes (`k ≤ S::LANES`) into rows `at..at + k` of `out`: whole registers
    /// for a full group; the optional columns only when `PER_SOURCE`, `MEASURES`.
    #[inline(always)]
    fn store_columns<const PER_SOURCE: bool, const MEASURES: bool>(
        &self,
        out: &mut BatchMut,
        at: usize,
        k: usize,
    ) {
        #[inline(always)]
        fn put<S: Unit>(v: V<S>, column: &mut [f64], at: usize, k: usize) {
            if k == S::LANES {
                v.store(&mut column[at..]);
            } else {
                column[at..at + k].copy_from_slice(&v.to_array()[..k]);
            }
        }
        let code = self.code.to_array();
        for (j, c) in out.code[at..at + k].iter_mut().enumerate() {
            *c = Code::from_number(code[j] as usize);
        }
        put(self.index, out.index, at, k);
        put(self.det_q, out.det_q, at, k);
        put(self.det_m, out.det_m, at, k);
        if PER_SOURCE {
            for s in 0..4 {
                put(self.per_source[s], out.per_source[s], at, k);
            }
        }
        if MEASURES {
            put(self.min_limb, out.min_limb, at, k);
            put(self.min_elbow, out.min_elbow, at, k);
            put(self.reach_excess, out.reach_excess, at, k);
            put(self.joint_slack, out.joint_slack, at, k);
            put(self.clearance_shortfall, out.clearance_shortfall, at, k);
        }
    }
}

impl KernelDesign {
    /// From a mechanism (its elbows are used).
    pub fn new(m: &Mechanism) -> Self {
        let v = |x: nalgebra::Vector3<f64>| [x.x, x.y, x.z];
        Self {
            w1: [0, 1, 2].map(|i| v(m.w1(i))),
            w5p: [0, 1, 2].map(|i| v(m.w5_platform(i))),
            rho_b: m.rho_b(),
            rho_p: m.rho_p(),
            l2: m.l2(),
            l3: m.l3(),
            inv_l2: 1.0 / m.l2(),
            inv_l3: 1.0 / m.l3(),
            elbow: m.elbows().map(|e| e.sign()),
            inv_rp: 1.0 / m.rp(),
            limited: m.limits_joints(),
            joint: m.joint_limits().slack_constants(),
            clearance: ClearanceConstants::new(m),
        }
    }

    /// Evaluate one pose `(xi_z, xi_x, phi)` (paper eq. 1); per-source shares when asked.
    #[inline]
    pub fn evaluate(&self, xi_z: f64, xi_x: f64, phi: f64, per_source: bool) -> KernelOut {
        let mut out = [KernelOut::default()];
        let (z, x, p) = (V::splat(xi_z), V::splat(xi_x), V::splat(phi));
        let r = if per_source {
            self.evaluate_lanes::<Scalar, true>(z, x, p)
        } else {
            self.evaluate_lanes::<Scalar, false>(z, x, p)
        };
        r.store_rows(&mut out);
        out[0]
    }

    /// Evaluate many poses into `out` (the shortest of the two lengths; the columns it holds)
    /// on the calling thread, with the widest vector unit this CPU has: the same bits as
    /// [`Self::evaluate`] one by one.
    pub fn evaluate_many(&self, poses: Poses, out: &mut Batch) {
        self.evaluate_many_with(*SIMD, poses, out);
    }

    /// [`Self::evaluate_many`] with at most the vector unit `simd` (never wider than the CPU
    /// has): to compare the paths. Every path gives the same bits.
    pub fn evaluate_many_with(&self, simd: Simd, poses: Poses, out: &mut Batch) {
        let n = poses.len().min(out.len());
        let columns = out.columns();
        let (run, _) = out.as_mut().split_at(n);
        evaluate_chunk(simd, self, poses.range(0, n), columns, run);
    }

    /// Evaluate `S::LANES` poses (paper eq. 1 angles per lane); the per-source shares when
    /// `PER_SOURCE`. Branch-free: the outcome is decided in lanes.
    #[inline(always)]
    fn evaluate_lanes<S: Unit, const PER_SOURCE: bool>(
        &self,
        xi_z: V<S>,
        xi_x: V<S>,
        phi: V<S>,
    ) -> Reported<S> {
        // Non-finite lanes compute on zeros and are reported by name.
        let (inf, zero) = (V::splat(f64::INFINITY), V::splat(0.0));
        let finite = xi_z.abs().lt(inf) & xi_x.abs().lt(inf) & phi.abs().lt(inf);
        let (z, x, p) = (
            finite.select(xi_z, zero),
            finite.select(xi_x, zero),
            finite.select(phi, zero),
        );
        let code = finite.select(zero, V::splat(3.0));
        let r = rotation(z, x, p);
        // The limbs' points only for a design that keeps a clearance (a constant, so a plain
        // design's lanes do not carry them).
        let l = if self.clearance.is_some() {
            self.limbs::<S, false, true>(&r, code)
        } else {
            self.limbs::<S, false, false>(&r, code)
        };
        // Plain arrays and `if`, not `array::map` or closures: those would not inline into the
        // vector context.
        // The design's own elbows are in slot 0 (see `Self::limb`).
        let ksum = [l.ksum[0][0], l.ksum[1][0], l.ksum[2][0]];
        let index = worst_over_signs_lanes(&l.c, ksum) * l.scale;
        let shares = if PER_SOURCE {
            let k2 = [l.k2[0][0].abs(), l.k2[1][0].abs(), l.k2[2][0].abs()];
            let k3 = [l.k3[0][0].abs(), l.k3[1][0].abs(), l.k3[2][0].abs()];
            [
                worst_over_signs_lanes(&l.c, [V::splat(self.rho_b); 3]) * l.scale,
                worst_over_signs_lanes(&l.c, k2) * l.scale,
                worst_over_signs_lanes(&l.c, k3) * l.scale,
                worst_over_signs_lanes(&l.c, [V::splat(self.rho_p); 3]) * l.scale,
            ]
        } else {
            [zero; 4]
        };
        let joint = l.joint[0][0].min(l.joint[1][0]).min(l.joint[2][0]);
        let clear = self.own_clearance(&l, &r);
        Reported::new(&l, index, &shares, [joint, clear])
    }

    /// The clearance shortfall of the design's own elbows ([`KernelOut::clearance_shortfall`])
    /// in the lanes of `l`, computed at rotation `r` (rows); `0` when it keeps no clearance.
    #[inline(always)]
    fn own_clearance<S: Unit>(&self, l: &Limbs<S>, r: &[V3<S>; 3]) -> V<S> {
        let Some(c) = &self.clearance else {
            return V::splat(0.0);
        };
        let n = [r[0][2], r[1][2], r[2][2]];
        let p = &l.points;
        let mut s = c.platform_base(r);
        for i in 0..3 {
            s = s.max(c.limb_solids(p, i, 0, n));
        }
        s.max(c.limb_pair(p, (0, 0), (1, 0)))
            .max(c.limb_pair(p, (0, 0), (2, 0)))
            .max(c.limb_pair(p, (1, 0), (2, 0)))
    }

    /// The clearance shortfall of the design's own elbows at rotation `r` (rows; length, `0`
    /// when every two bodies keep `min_clearance` or none is kept), as
    /// [`KernelOut::clearance_shortfall`]: for the scalar path's poses
    /// ([`crate::eval::workspace::evaluate_rotation`]). Meaningful where every limb reaches.
    pub fn clearance_shortfall(&self, r: &[[f64; 3]; 3]) -> f64 {
        if self.clearance.is_none() {
            return 0.0;
        }
        let r = r.map(|row| row.map(V::<Scalar>::splat));
        let l = self.limbs::<Scalar, false, true>(&r, V::splat(0.0));
        self.own_clearance(&l, &r).to_array()[0]
    }

    /// The elbow-independent geometry and the `k` of every limb at rotation `r` (rows), for
    /// both elbows (`BOTH`) or only the design's own, computed in every lane whatever its
    /// outcome, and the outcome decided in lanes as the scalar path decides it, starting from
    /// `code` (`3.0` marks a lane already decided not finite): limbs in order (singular, then
    /// out of reach; the first failure wins), then `det Q`, `det M`.
    #[inline(always)]
    fn limbs<S: Unit, const BOTH: bool, const POINTS: bool>(
        &self,
        r: &[V3<S>; 3],
        code: V<S>,
    ) -> Limbs<S> {
        let zero = V::splat(0.0);
        let mut w2 = [[zero; 3]; 3];
        let mut m = [[zero; 3]; 3];
        let mut l = Limbs {
            code,
            limbs_passed: zero.eq(zero),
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
            joint: [[V::splat(f64::INFINITY); 2]; 3],
            points: LimbPoints {
                u1: [[zero; 3]; 3],
                u2: [[zero; 3]; 3],
                j3: [[[zero; 3]; 2]; 3],
            },
        };
        // The least |(J3 − U1) × (U2 − J3)| (= l2 l3 |d2 × d3|).
        let mut min_elbow_raw = V::splat(f64::INFINITY);
        let (lo, hi) = ((self.l2 - self.l3).abs(), self.l2 + self.l3);
        let (lo2, hi2) = ((self.l2 - self.l3).powi(2), hi.powi(2));
        let limits = [lo, hi, lo2, hi2];
        // Each limb's `w2` and the row `w2 × w5` of `M` (not `w5`: fewer live vectors). The
        // three limbs spelled out (LLVM kept a loop, with its values on the stack).
        macro_rules! limb {
            ($i:literal) => {
                let (w2i, w5i) =
                    self.limb::<S, BOTH, POINTS>($i, r, limits, &mut l, &mut min_elbow_raw);
                w2[$i] = w2i;
                m[$i] = cross(w2i, w5i);
            };
        }
        limb!(0);
        limb!(1);
        limb!(2);
        l.min_elbow = min_elbow_raw * V::splat(self.inv_l2 * self.inv_l3);
        l.c = [
            cross(w2[1], w2[2]),
            cross(w2[2], w2[0]),
            cross(w2[0], w2[1]),
        ];
        l.det_q = dot(w2[0], l.c[0]);
        l.det_m = dot(m[0], cross(m[1], m[2]));
        l.scale = V::splat(self.inv_rp) / l.det_q.abs();
        let tol = V::splat(DETERMINANT_SINGULAR_TOLERANCE);
        let passed = l.code.eq(zero);
        let singular = l.det_q.abs().lt(tol) | l.det_m.abs().lt(tol);
        l.limbs_passed = passed;
        l.code = (passed & singular).select(V::splat(2.0), l.code);
        l
    }

    /// Limb `i` of [`Self::limbs`] at rotation `r`: its `k` into `l`, its verdict (singular,
    /// else out of reach by how far) into the lanes no earlier limb failed, its least
    /// `|(J3 − U1) × (U2 − J3)|` into `min_elbow_raw`; returns its `w2` and `w5` (unit vectors).
    /// `limits` are `|l2 − l3|`, `l2 + l3` and their squares.
    #[inline(always)]
    fn limb<S: Unit, const BOTH: bool, const POINTS: bool>(
        &self,
        i: usize,
        r: &[V3<S>; 3],
        limits: [f64; 4],
        l: &mut Limbs<S>,
        min_elbow_raw: &mut V<S>,
    ) -> (V3<S>, V3<S>) {
        let [lo, hi, lo2, hi2] = limits;
        let (zero, l2, l3) = (V::splat(0.0), V::splat(self.l2), V::splat(self.l3));
        let p = splat3(self.w5p[i]);
        let w = [dot(r[0], p), dot(r[1], p), dot(r[2], p)];
        let w1 = splat3(self.w1[i]);
        let c = cross(w1, w);
        let measure = dot(c, c).sqrt();
        l.min_limb = l.min_limb.min(measure);
        // With U1 = −ρB w1, U2 = ρP w and |w1| = |w| = 1, everything below depends on w only
        // through cos = w1·w and |w1 × w| (the limb's closed form, CONVENTIONS §3, §4):
        // d = U2 − U1, |d|² = ρP² + ρB² + 2 ρB ρP cos, d·U1 = −ρB ρP cos − ρB²,
        // d·U2 = ρP² + ρB ρP cos.
        let cos = dot(w1, w);
        let (rb, rp) = (self.rho_b, self.rho_p);
        let rbrp = V::splat(rb * rp);
        let dd = V::splat(rp * rp + rb * rb) + V::splat(2.0 * rb * rp) * cos;
        // One division for `1/|c|` and `1/|d|²` (the divider is the kernel's scarcest unit).
        let inv = V::splat(1.0) / (measure * dd);
        let (inv_measure, inv_dd) = (dd * inv, measure * inv);
        let n = scale(inv_measure, c);
        // This limb's verdict where no earlier one failed: singular (or not finite), else
        // out of reach (with how far).
        let open = l.code.eq(zero);
        // `tol <= m < ∞`, not `m < tol || !m.is_finite()` written out: NaN fails both.
        let regular =
            V::splat(LIMB_SINGULAR_TOLERANCE).le(measure) & measure.lt(V::splat(f64::INFINITY));
        let singular = !regular;
        let unreachable = !singular & (dd.gt(V::splat(hi2)) | dd.lt(V::splat(lo2)) | dd.eq(zero));
        // over > under ? over : under (|d| only for this: computed only where reported).
        let dist = dd.sqrt();
        let excess = (dist - V::splat(hi)).max(V::splat(lo) - dist);
        l.reach_excess = (open & unreachable).select(excess, l.reach_excess);
        let verdict = singular.select(V::splat(2.0), V::splat(1.0));
        l.code = (open & (singular | unreachable)).select(verdict, l.code);
        // J3 = U1 + t d + σ s (n × d), σ the elbow: t = a/|d| and s = b/|d| for the distance
        // a of J3's foot from U1 along d and its height b (CONVENTIONS §3), without |d| itself.
        let t = (l2 * l2 - l3 * l3 + dd) * V::splat(0.5) * inv_dd;
        let s = (l2 * l2 * inv_dd - t * t).max(zero).sqrt();
        // n ⊥ w1, w, so n·U1 = n·U2 = n·d = 0, and n·(U1 × U2) = −ρB ρP |w1 × w| = A:
        // k2 l2 = n·(U1 × J3) = t A + σ s d·U1, k3 l3 = n·(J3 × U2) = (1 − t) A − σ s d·U2.
        let area = -(rbrp * measure);
        let d_u1 = -(rbrp * cos) - V::splat(rb * rb);
        let d_u2 = V::splat(rp * rp) + rbrp * cos;
        let (t2, t3) = (t * area, (V::splat(1.0) - t) * area);
        // |(J3 − U1) × (U2 − J3)| = |σ s d × (n × d)| = s |d|², the same for both elbows.
        *min_elbow_raw = min_elbow_raw.min(s * dd);
        // The joint slack (`JointLimits::limb_slack`) only for a design that limits a joint,
        // from each joint's sine and cosine. With d2 = (t d + σ s n × d)/l2,
        // d3 = ((1 − t) d − σ s n × d)/l3, n = (w1 × w)/|w1 × w|, w1·d = ρP cos + ρB,
        // w·d = ρP + ρB cos, w1 × d = ρP |w1 × w| n, w × d = −ρB |w1 × w| n,
        // w1 × (n × d) = (w1·d) n and w × (n × d) = (w·d) n:
        // sin(bend at U1) = |w1·d2| = |t (ρP cos + ρB) − σ s ρP |w1 × w|| / l2,
        // cos(bend at U1) = |w1 × d2| = |t ρP |w1 × w| + σ s (ρP cos + ρB)| / l2,
        // sin(bend at U2) = |w·d3| = |(1 − t)(ρP + ρB cos) − σ s ρB |w1 × w|| / l3,
        // cos(bend at U2) = |w × d3| = |(1 − t) ρB |w1 × w| + σ s (ρP + ρB cos)| / l3, and the
        // elbow's cos = −d2·d3 = (l2² + l3² − |d|²)/(2 l2 l3) (the law of cosines) and
        // sin = |d2 × d3| = s |d|²/(l2 l3) (both elbows).
        let zero4 = [zero; 4];
        let (mut u1, mut u2, mut elbow_slack) = (zero4, zero4, zero);
        if self.limited {
            let inv_l23 = V::splat(self.inv_l2 * self.inv_l3);
            let cos_elbow = (V::splat(self.l2 * self.l2 + self.l3 * self.l3) - dd)
                * V::splat(0.5 * self.inv_l2 * self.inv_l3);
            let sin_elbow = s * dd * inv_l23;
            elbow_slack = self.joint.elbow_in_lanes([sin_elbow, cos_elbow]);
            let (along1, along2) = (
                V::splat(rp) * cos + V::splat(rb),
                V::splat(rp) + V::splat(rb) * cos,
            );
            let (across1, across2) = (V::splat(rp) * measure, V::splat(rb) * measure);
            let u = V::splat(1.0) - t;
            u1 = [t * along1, s * across1, t * across1, s * along1];
            u2 = [u * along2, s * across2, u * across2, s * along2];
        }
        let (mut d, mut nd) = ([zero; 3], [zero; 3]);
        if POINTS {
            let p = &mut l.points;
            p.u1[i] = scale(V::splat(-rb), w1);
            p.u2[i] = scale(V::splat(rp), w);
            d = sub3(p.u2[i], p.u1[i]);
            nd = cross(n, d);
        }
        // Both elbows in slots `[+1, −1]`, or only the design's own, in slot 0 (a constant
        // slot keeps the vectors in registers).
        for e in 0..if BOTH { 2 } else { 1 } {
            let sign = if BOTH { [1.0, -1.0][e] } else { self.elbow[i] };
            let ss = V::splat(sign) * s;
            let k2 = (t2 + ss * d_u1) * V::splat(self.inv_l2);
            let k3 = (t3 - ss * d_u2) * V::splat(self.inv_l3);
            l.k2[i][e] = k2;
            l.k3[i][e] = k3;
            l.ksum[i][e] = V::splat(self.rho_b + self.rho_p) + k2.abs() + k3.abs();
            if POINTS {
                // J3 = U1 + t d + σ s (n × d) (CONVENTIONS §3), with U1 = −ρB w1, U2 = ρP w.
                let p = &mut l.points;
                p.j3[i][e] = add3(p.u1[i], add3(scale(t, d), scale(ss, nd)));
            }
            if self.limited {
                let sg = V::splat(sign);
                // A joint's [sin, cos] = [|a − σ b|, |c + σ e|]/l from the terms above.
                let (il2, il3) = (V::splat(self.inv_l2), V::splat(self.inv_l3));
                let bend1 = [
                    ((u1[0] - sg * u1[1]) * il2).abs(),
                    ((u1[2] + sg * u1[3]) * il2).abs(),
                ];
                let bend2 = [
                    ((u2[0] - sg * u2[1]) * il3).abs(),
                    ((u2[2] + sg * u2[3]) * il3).abs(),
                ];
                l.joint[i][e] = self.joint.limb_in_lanes([bend1, bend2], elbow_slack);
            }
        }
        (n, w)
    }

    /// Evaluate a run of poses into `out` (as long; the optional `columns`, which `out` holds) on the calling
    /// thread, in groups of `S::LANES` lanes (the last group padded), each group stored
    /// straight into the columns.
    #[inline(always)]
    fn evaluate_chunk<S: Unit>(&self, poses: Poses, columns: Columns, mut out: BatchMut) {
        match (columns.per_source, columns.measures) {
            (false, false) => self.evaluate_groups::<S, false, false>(poses, &mut out),
            (false, true) => self.evaluate_groups::<S, false, true>(poses, &mut out),
            (true, false) => self.evaluate_groups::<S, true, false>(poses, &mut out),
            (true, true) => self.evaluate_groups::<S, true, true>(poses, &mut out),
        }
    }

    #[inline(always)]
    fn evaluate_groups<S: Unit, const PER_SOURCE: bool, const MEASURES: bool>(
        &self,
        poses: Poses,
        out: &mut BatchMut,
    ) {
        let n = out.len();
        let full = n - n % S::LANES;
        for from in (0..full).step_by(S::LANES) {
            let lanes = |s: &[f64]| V::<S>::load(&s[from..]);
            let r = self.evaluate_lanes::<S, PER_SOURCE>(
                lanes(poses.xi_z),
                lanes(poses.xi_x),
                lanes(poses.phi),
            );
            r.store_columns::<PER_SOURCE, MEASURES>(out, from, S::LANES);
        }
        if full < n {
            let lanes = |s: &[f64]| V::<S>::load_padded(&s[full..n]);
            let r = self.evaluate_lanes::<S, PER_SOURCE>(
                lanes(poses.xi_z),
                lanes(poses.xi_x),
                lanes(poses.phi),
            );
            r.store_columns::<PER_SOURCE, MEASURES>(out, full, n - full);
        }
    }
}

/// Defines `$name`, which runs `KernelDesign::$body` compiled for the widest vector unit this
/// CPU has (checked at run time): AVX-512 with 8 lanes (one register per value), AVX2 with 4,
/// else the baseline (SSE2 on x86-64) with 2. All compile the same IEEE operations, so they
/// give the same bits. (A closure passed to a `#[target_feature]` function is not inlined
/// into it, so each entry point is spelled out.) This is the one place that chooses a
/// [`Simd`] unit for the batch (the soundness argument of `crate::lanes`).
macro_rules! dispatched {
    ($name:ident, $body:ident, ($($arg:ident: $ty:ty),*)) => {
        fn $name(simd: Simd, k: &KernelDesign, $($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2,fma")]
                fn avx512(k: &KernelDesign, $($arg: $ty),*) {
                    k.$body::<Avx512>($($arg),*)
                }
                #[target_feature(enable = "avx2,fma")]
                fn avx2(k: &KernelDesign, $($arg: $ty),*) {
                    k.$body::<Avx2>($($arg),*)
                }
                match simd.min(*SIMD) {
                    // SAFETY: the CPU has the features the function is compiled for (detected,
                    // and `simd` is never wider than what was detected).
                    Simd::Avx512 => return unsafe { avx512(k, $($arg),*) },
                    Simd::Avx2 => return unsafe { avx2(k, $($arg),*) },
                    Simd::Baseline => return k.$body::<Sse2>($($arg),*),
                }
            }
            #[cfg(not(target_arch = "x86_64"))]
            k.$body::<Scalar>($($arg),*)
        }
    };
}
dispatched!(evaluate_chunk, evaluate_chunk, (poses: Poses, columns: Columns, out: BatchMut));
dispatched!(classes_poses_chunk, classes_poses_chunk, (poses: Poses, out: &mut [Option<ClassOut>]));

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
    let best = if Avx512::available() {
        Simd::Avx512
    } else if Avx2::available() && std::arch::is_x86_feature_detected!("fma") {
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

/// Evaluate every pose into `out` (the shortest of the two lengths; the columns it holds), in
/// parallel on the current rayon pool in runs of 4096 poses.
pub fn evaluate_batch(m: &Mechanism, poses: Poses, out: &mut Batch) {
    evaluate_rows(m, poses, out.as_mut());
}

/// [`evaluate_batch`] into borrowed columns ([`BatchMut::try_new`]): every row of every column
/// held is written, up to the shorter of the two lengths.
pub fn evaluate_rows(m: &Mechanism, poses: Poses, out: BatchMut) {
    let k = KernelDesign::new(m);
    let n = poses.len().min(out.len());
    let columns = out.columns();
    let (rows, _) = out.split_at(n);
    rows.chunks(CHUNK)
        .into_par_iter()
        .enumerate()
        .for_each(|(c, run)| {
            let from = c * CHUNK;
            let p = poses.range(from, from + run.len());
            evaluate_chunk(*SIMD, &k, p, columns, run);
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

    /// Random joint ranges for [`joint_slack_equals_scalar_path`]: a bend limit in
    /// `(0.1, 1.5)` and an elbow range inside `[0, π]` (either end possibly absent).
    fn arb_limits() -> impl Strategy<Value = crate::model::mechanism::JointLimits> {
        use std::f64::consts::PI;
        (
            proptest::option::of(0.1f64..1.5),
            proptest::option::of(0.0f64..PI / 2.0),
            proptest::option::of(PI / 2.0..PI),
        )
            .prop_map(|(max_bend, elbow_min, elbow_max)| {
                crate::model::mechanism::JointLimits {
                    max_bend,
                    elbow_min,
                    elbow_max,
                }
            })
    }

    proptest! {
        #![proptest_config(proptest_config(512))]
        /// The kernel's joint slack (the design's elbows, and every elbow class) equals the
        /// scalar one from the configuration's joint axes ([`crate::kinematics::hardware::joint_slack`]).
        #[test]
        fn joint_slack_equals_scalar_path((m, pose) in arb_case(), limits in arb_limits()) {
            use crate::kinematics::hardware::joint_slack;
            use crate::kinematics::ik::inverse_kinematics_at;
            let m = m.with_joint_limits(limits);
            let k = KernelDesign::new(&m).evaluate(pose.xi_z, pose.xi_x, pose.phi, false);
            if k.code == Code::Ok {
                let cfg = inverse_kinematics_at(&m, &pose).unwrap();
                let want = joint_slack(&limits, &cfg);
                // Equal (both `+∞` when nothing is limited) or within 1e-12.
                let near = |a: f64, b: f64| a == b || (a - b).abs() < 1e-12;
                prop_assert!(near(k.joint_slack, want), "{} vs {}", k.joint_slack, want);
                let r = pose.rotation();
                let rows = rows_of(&r);
                let classes = KernelDesign::new(&m).evaluate_classes(&rows).unwrap();
                for (c, elbows) in crate::model::modes::ELBOW_CLASSES.iter().enumerate() {
                    let mc = m.with_elbows(*elbows);
                    let cfg = inverse_kinematics_at(&mc, &pose).unwrap();
                    let want = joint_slack(&limits, &cfg);
                    prop_assert!(near(classes.joint_slack[c], want), "class {c}: {} vs {}", classes.joint_slack[c], want);
                }
            }
            if limits.is_none() {
                prop_assert!(k.code != Code::Ok || k.joint_slack == f64::INFINITY);
            }
        }
    }

    /// Random bodies for [`clearance_equals_the_analysis`], in units of `rp`: thick enough that
    /// links, base and platform often come within `min_clearance` or overlap, with a
    /// clearance of 0 in about a third of the cases.
    fn arb_bodies() -> impl Strategy<Value = crate::model::hardware::Hardware> {
        (
            0.0f64..0.12,
            0.0f64..0.2,
            0.0f64..0.2,
            0.0f64..0.2,
            0.0f64..0.3,
            prop_oneof![Just(0.0), 0.0f64..0.1, 0.0f64..0.1],
        )
            .prop_map(crate::test_support::sized_hardware)
    }

    /// The analysis's shortfall of `min_clearance` at a pose (parry's closest points).
    fn analysis_shortfall(
        m: &Mechanism,
        hw: &crate::model::hardware::Hardware,
        pose: &crate::model::pose::Pose,
    ) -> f64 {
        let cfg = crate::kinematics::ik::inverse_kinematics_at(m, pose).unwrap();
        let d = crate::kinematics::hardware::least_clearance(m, hw, &cfg).distance;
        hw.sizes().shortfall(m.rp(), d)
    }

    proptest! {
        #![proptest_config(proptest_config(384))]
        /// The kernel's clearance shortfall (the design's elbows, and every elbow class) equals
        /// the analysis's (parry's exact closest points over every unjoined pair) to 1e-9 rp,
        /// on random designs, poses and bodies.
        #[test]
        fn clearance_equals_the_analysis(
            (m, pose) in crate::test_support::arb_regular_case(),
            hw in arb_bodies(),
            limits in proptest::option::of(arb_limits()),
        ) {
            let rp = m.rp();
            let hw = crate::test_support::hardware_in_units_of(&hw, rp);
            let m = m
                .with_bodies(hw.bodies())
                .with_joint_limits(limits.unwrap_or(crate::model::mechanism::JointLimits::NONE));
            let k = KernelDesign::new(&m).evaluate(pose.xi_z, pose.xi_x, pose.phi, false);
            prop_assert_eq!(k.code, Code::Ok);
            let want = analysis_shortfall(&m, &hw, &pose);
            prop_assert!((k.clearance_shortfall - want).abs() <= 1e-9 * rp,
                "kernel {} analysis {want}", k.clearance_shortfall);
            let r = pose.rotation();
            let rows = rows_of(&r);
            let classes = KernelDesign::new(&m).evaluate_classes(&rows).unwrap();
            for (c, elbows) in crate::model::modes::ELBOW_CLASSES.iter().enumerate() {
                let want = analysis_shortfall(&m.with_elbows(*elbows), &hw, &pose);
                let got = classes.clearance_shortfall[c];
                // Exact where the class keeps its joints in range; elsewhere the bodies of the
                // limbs in range only, so no more than the whole.
                if classes.joint_slack[c] >= 0.0 {
                    prop_assert!((got - want).abs() <= 1e-9 * rp,
                        "class {c}: kernel {got} analysis {want}");
                } else {
                    prop_assert!(got <= want + 1e-9 * rp, "class {c}: kernel {got} analysis {want}");
                }
            }
            // Without bodies nothing is checked.
            let plain = KernelDesign::new(&m.with_bodies(None)).evaluate(pose.xi_z, pose.xi_x, pose.phi, false);
            prop_assert_eq!(plain.clearance_shortfall, 0.0);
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
        // With joint ranges: the slack's lanes too.
        let limits = crate::model::mechanism::JointLimits {
            max_bend: Some(0.7),
            elbow_min: Some(0.4),
            elbow_max: Some(2.6),
        };
        every_simd_path_equals_one_pose_for(&short.with_joint_limits(limits), true);
        // With bodies kept clear: the clearance's lanes, with its bounds deciding some groups
        // and not others, and parry's lanes for the platform against the base.
        let thick = crate::model::mechanism::Bodies {
            link_radius: 0.12,
            joint_radius: 0.2,
            base_thickness: 0.2,
            platform_thickness: 0.3,
            outline_margin: 0.4,
            min_clearance: 0.05,
        };
        every_simd_path_equals_one_pose_for(&short.with_bodies(Some(thick)), true);
        // Both: the classes' clearance only where their limbs are in range.
        every_simd_path_equals_one_pose_for(
            &short.with_joint_limits(limits).with_bodies(Some(thick)),
            true,
        );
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
            let r = rotation::<Scalar>(V::splat(z[i]), V::splat(x[i]), V::splat(p[i]));
            let mut o = [None];
            k.classes_lanes(&r, &mut o);
            o[0]
        };
        for simd in [Simd::Baseline, Simd::Avx2, Simd::Avx512] {
            if simd > *SIMD {
                continue;
            }
            for columns in [
                Columns::default(),
                Columns {
                    per_source: true,
                    measures: false,
                },
                Columns {
                    per_source: false,
                    measures: true,
                },
                Columns::ALL,
            ] {
                let mut out = Batch::new(n, columns);
                evaluate_chunk(simd, &k, poses, columns, out.as_mut());
                let mut seen = [0; 4];
                for i in 0..n {
                    let mut want = k.evaluate(z[i], x[i], p[i], columns.per_source);
                    if !columns.measures {
                        (want.min_limb, want.min_elbow, want.reach_excess) = (0.0, 0.0, 0.0);
                        (want.joint_slack, want.clearance_shortfall) = (0.0, 0.0);
                    }
                    let row = out.row(i);
                    assert_eq!(row, want, "{simd:?} {columns:?} pose {i}");
                    seen[row.code as usize] += 1;
                    if columns.measures {
                        assert_reported_only(&row);
                    }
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
                [o.det_q, o.det_m, o.min_limb, o.min_elbow, o.joint_slack],
                [0.0; 5],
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
        let mut out = Batch::new(n, Columns::ALL);
        evaluate_batch(
            &m,
            Poses {
                xi_z: &z,
                xi_x: &x,
                phi: &p,
            },
            &mut out,
        );
        let k = KernelDesign::new(&m);
        for i in (0..n).step_by(97) {
            assert_eq!(out.row(i), k.evaluate(z[i], x[i], p[i], true));
        }
    }

    /// Borrowed columns full of a sentinel (codes `NotFinite`, numbers 12345) come out of
    /// [`evaluate_rows`] equal to [`evaluate_batch`]'s zeroed batch, row for row: the kernel
    /// writes every element of every column it holds (the Python package hands it uninitialised
    /// NumPy arrays on that ground). Columns of unequal lengths are refused.
    #[test]
    fn rows_into_borrowed_columns_overwrite_every_element() {
        use crate::model::mechanism::Elbow;
        let elbows = [Elbow::Plus, Elbow::Minus, Elbow::Plus];
        let short = Mechanism::try_new(1.0, 1.4, 0.9, 0.5, 1.5, 1.5, elbows).unwrap();
        let n = 9001;
        let mut z: Vec<f64> = (0..n).map(|i| i as f64 * 0.0917).collect();
        let mut x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.377).rem_euclid(3.0)).collect();
        let mut p: Vec<f64> = (0..n)
            .map(|i| (i as f64 * 0.911).rem_euclid(6.0) - 3.0)
            .collect();
        z[7] = f64::NAN;
        // The vertical without torsion: a constraint singularity.
        for i in (11..n).step_by(101) {
            (z[i], x[i], p[i]) = (0.0, 0.0, 0.0);
        }
        let poses = Poses {
            xi_z: &z,
            xi_x: &x,
            phi: &p,
        };
        let mut want = Batch::new(n, Columns::ALL);
        evaluate_batch(&short, poses, &mut want);
        let mut code = vec![Code::NotFinite; n];
        let mut cols: [Vec<f64>; 12] = std::array::from_fn(|_| vec![12345.0; n]);
        let [index, det_q, det_m, e1, e2, e3, e4, limb, elbow, reach, slack, clear] =
            cols.each_mut();
        let rows = BatchMut::try_new(
            &mut code,
            index,
            det_q,
            det_m,
            [e1, e2, e3, e4],
            limb,
            elbow,
            reach,
            slack,
            clear,
        )
        .unwrap();
        evaluate_rows(&short, poses, rows);
        let got = Batch {
            code,
            index: cols[0].clone(),
            det_q: cols[1].clone(),
            det_m: cols[2].clone(),
            per_source: [3, 4, 5, 6].map(|c| cols[c].clone()),
            min_limb: cols[7].clone(),
            min_elbow: cols[8].clone(),
            reach_excess: cols[9].clone(),
            joint_slack: cols[10].clone(),
            clearance_shortfall: cols[11].clone(),
        };
        let mut seen = [0; 4];
        for i in 0..n {
            assert_eq!(got.row(i), want.row(i), "pose {i}");
            seen[got.code[i] as usize] += 1;
        }
        assert!(seen.iter().all(|c| *c > 0), "every code occurs: {seen:?}");
        let short_col = &mut vec![0.0; n - 1];
        let mut code = vec![Code::Ok; n];
        let [mut a, mut b] = [0, 1].map(|_| vec![0.0; n]);
        let empty = || -> &mut [f64] { &mut [] };
        assert!(BatchMut::try_new(
            &mut code,
            &mut a,
            &mut b,
            short_col,
            [empty(), empty(), empty(), empty()],
            empty(),
            empty(),
            empty(),
            empty(),
            empty()
        )
        .is_none());
    }
}
