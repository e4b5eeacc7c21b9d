//! One pose's singularity measures and normalised error index over any [`Real`]
//! (CONVENTIONS §2–§4): the kernel's closed form (`crate::eval::kernel`) written for
//! enclosures. With `f64` it gives the kernel's numbers (tested to 1e-12); with
//! [`crate::interval::Interval`] a rigorous enclosure at a point; with
//! [`crate::interval::Grad`] an enclosure and its gradient over a box of tilts, for the
//! mean-value form.
//!
//! Per limb, with `w = R·w5ᴾ` (the joint-5 axis in the base frame), `c = w1 × w`, `cos = w1·w`:
//! the limb measure `|w1 × w5| = |c|`; `|d|² = ρP² + ρB² + 2ρBρP·cos` (`d = U2 − U1`); the
//! elbow measure `|sin θ3| = |d2 × d3|`, whose square is
//! `(l2²|d|² − ((l2² − l3² + |d|²)/2)²)/(l2² l3²)` (twice the triangle's area over `l2 l3`; it is
//! positive exactly when the limb reaches, so a certified elbow margin certifies reach); the
//! joint-2 axis `w2 = c/|c|`, the row `m = w2 × w` of `M`; `k2`, `k3` as in the kernel and
//! `K = ρB + ρP + |k2| + |k3|`. Then `det Q = w2₀·(w2₁ × w2₂)`, `det M = m₀·(m₁ × m₂)` and the
//! index `max_s |Σ s_i K_i c_i| / (rp |det Q|)` over the sign patterns, `c_i` the cofactor
//! columns of `Q` (CONVENTIONS §4, `crate::accuracy::worst_case`).
//!
//! Measures are returned squared where a root is not needed to compare them with a margin, so
//! that an enclosure near zero stays tight (`√` has an unbounded slope there).

use crate::interval::{signed, Interval, Real};
use crate::model::mechanism::{JointLimits, Mechanism};

/// A design's constants as the enclosures use them (base frame, lengths in the design's
/// unit).
#[derive(Debug, Clone, Copy)]
pub struct PoseConstants {
    w1: [[f64; 3]; 3],
    w5p: [[f64; 3]; 3],
    rho_b: f64,
    rho_p: f64,
    l2: f64,
    l3: f64,
    rp: f64,
    elbow: [f64; 3],
    /// The design's joint ranges (rad; `None` where a joint is not limited).
    limits: JointLimits,
    /// Enclosures of `sin² max_bend`, `cos elbow_min`, `cos elbow_max` (computed once).
    limit_values: [Option<Interval>; 3],
}

impl PoseConstants {
    /// The design's joint ranges (rad).
    pub fn limits(&self) -> JointLimits {
        self.limits
    }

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
            rp: m.rp(),
            elbow: m.elbows().map(|e| e.sign()),
            limits: m.joint_limits(),
            limit_values: {
                let l = m.joint_limits();
                let p = Interval::point;
                [
                    l.max_bend.map(|b| p(b).sin_cos().0.sqr()),
                    l.elbow_min.map(|e| p(e).sin_cos().1),
                    l.elbow_max.map(|e| p(e).sin_cos().1),
                ]
            },
        }
    }
}

/// One pose's measures (dimensionless), over a [`Real`].
#[derive(Debug, Clone, Copy)]
pub struct PoseMeasures<T> {
    /// `det Q`.
    pub det_q: T,
    /// `det M`.
    pub det_m: T,
    /// `|w1 × w5|²` of each limb.
    pub limb_sq: [T; 3],
    /// `sin²θ3 = |d2 × d3|²` of each limb (negative: out of reach).
    pub elbow_sq: [T; 3],
    /// `ΔEmax/(rp Δθ̄)` (meaningful where the limbs reach and `det Q ≠ 0`).
    pub index: T,
    /// Per limb, `sin²` of the bends of its two U joints (`|w1·d2|²`, `|w5·d3|²`; a bend is in
    /// `[0, π/2]`, so it keeps below `max_bend` exactly when its `sin²` keeps below
    /// `sin² max_bend`). Computed only when the design limits the bends (`0` otherwise, as
    /// [`joint_margins`] then does not read it).
    pub bend_sq: [[T; 2]; 3],
    /// Per limb, the cosine of the middle joint's included angle `−d2·d3 =
    /// (l2² + l3² − |d|²)/(2 l2 l3)` (the angle is in `[0, π]`, where the cosine decreases).
    /// Computed only when the design limits the middle joints (`0` otherwise).
    pub elbow_cos: [T; 3],
}

fn cross<T: Real>(a: [T; 3], b: [T; 3]) -> [T; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot<T: Real>(a: [T; 3], b: [T; 3]) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// `k × b` for a constant vector `k` (a design's axis).
fn cross_cst<T: Real>(k: [f64; 3], b: [T; 3]) -> [T; 3] {
    [
        b[2].scale(k[1]) - b[1].scale(k[2]),
        b[0].scale(k[2]) - b[2].scale(k[0]),
        b[1].scale(k[0]) - b[0].scale(k[1]),
    ]
}

/// `a · k` for a constant vector `k`.
fn dot_cst<T: Real>(a: [T; 3], k: [f64; 3]) -> T {
    a[0].scale(k[0]) + a[1].scale(k[1]) + a[2].scale(k[2])
}

/// `R = Rz(xi_z) Rx(xi_x) Rz(phi)` (paper eq. 1) written as the tilt times the torsion,
/// `R = T(xi_x, xi_z)·Rz(sigma)` with `sigma = xi_z + phi` and `T = Rz(xi_z) Rx(xi_x) Rz(−xi_z)`
/// the rotation by `xi_x` about the horizontal axis `a = (cos xi_z, sin xi_z, 0)`:
/// `T = cos xi_x·I + sin xi_x·[a]× + (1 − cos xi_x)·a aᵀ` (rows), with
/// `1 − cos xi_x = 2 sin²(xi_x/2)`. In this form `xi_z` enters only through terms of order
/// `xi_x`, so an enclosure over a box near the vertical stays as narrow as the tilt is.
fn rotation<T: Real>(xi_x: T, xi_z: T, sigma: T) -> [[T; 3]; 3] {
    let ((sz, cz), (sx, cx), (ss, cs)) = (xi_z.sin_cos(), xi_x.sin_cos(), sigma.sin_cos());
    let vers = xi_x.scale(0.5).sin_cos().0.sqr().scale(2.0);
    let t = [
        [cx + vers * cz.sqr(), vers * cz * sz, sx * sz],
        [vers * cz * sz, cx + vers * sz.sqr(), -(sx * cz)],
        [-(sx * sz), sx * cz, cx],
    ];
    // Times Rz(sigma) = [[cs, −ss, 0], [ss, cs, 0], [0, 0, 1]].
    t.map(|row| [row[0] * cs + row[1] * ss, row[1] * cs - row[0] * ss, row[2]])
}

/// The measures at the tilt `(xi_x, xi_z)` with torsion `sigma = xi_z + phi` (rad; CONVENTIONS
/// §1).
pub fn pose_measures<T: Real>(k: &PoseConstants, xi_x: T, xi_z: T, sigma: T) -> PoseMeasures<T> {
    let c = T::cst;
    let r = rotation(xi_x, xi_z, sigma);
    let (rb, rp) = (k.rho_b, k.rho_p);
    let (l2s, l3s) = (k.l2 * k.l2, k.l3 * k.l3);
    let zero = c(0.0);
    let mut w2 = [[zero; 3]; 3];
    let mut m = [[zero; 3]; 3];
    let mut limb_sq = [zero; 3];
    let mut elbow_sq = [zero; 3];
    let mut ksum = [zero; 3];
    let mut bend_sq = [[zero; 2]; 3];
    let mut elbow_cos = [zero; 3];
    for i in 0..3 {
        let p = k.w5p[i];
        let w = [dot_cst(r[0], p), dot_cst(r[1], p), dot_cst(r[2], p)];
        let w1 = k.w1[i];
        let cr = cross_cst(w1, w);
        let cos = dot_cst(w, w1);
        let lsq = dot(cr, cr);
        let measure = lsq.sqrt();
        limb_sq[i] = lsq;
        let dd = cos.scale(2.0 * rb * rp).shift(rp * rp + rb * rb);
        let half = dd.shift(l2s - l3s).scale(0.5);
        elbow_sq[i] = (dd.scale(l2s) - half.sqr()).div_cst(l2s * l3s);
        let n = [cr[0] / measure, cr[1] / measure, cr[2] / measure];
        // J3's foot along d and its height, over |d|: t = a/|d|, s = b/|d| (CONVENTIONS §3).
        let t = half / dd;
        let s = (c(l2s) / dd - t.sqr()).sqrt();
        let area = measure.scale(-(rb * rp));
        let d_u1 = cos.scale(-(rb * rp)).shift(-(rb * rb));
        let d_u2 = cos.scale(rb * rp).shift(rp * rp);
        let ss = signed(k.elbow[i] > 0.0, s);
        let one_minus_t = (-t).shift(1.0);
        let k2 = (t * area + ss * d_u1).div_cst(k.l2);
        let k3 = (one_minus_t * area - ss * d_u2).div_cst(k.l3);
        ksum[i] = (k2.abs() + k3.abs()).shift(rb + rp);
        // The bends, as the kernel's joint slack computes them (`eval::kernel`): with
        // d2 = (t d + σ s n × d)/l2 and d3 = ((1 − t) d − σ s n × d)/l3,
        // w1·d2 = (t (ρP cos + ρB) − σ s ρP |w1 × w|)/l2, w·d3 = ((1 − t)(ρP + ρB cos) −
        // σ s ρB |w1 × w|)/l3.
        let [bend_limit, low_limit, high_limit] = k.limit_values;
        if bend_limit.is_some() {
            let along1 = cos.scale(rp).shift(rb);
            let along2 = cos.scale(rb).shift(rp);
            let bend1 = (t * along1 - ss * measure.scale(rp)).div_cst(k.l2);
            let bend2 = (one_minus_t * along2 - ss * measure.scale(rb)).div_cst(k.l3);
            bend_sq[i] = [bend1.sqr(), bend2.sqr()];
        }
        if low_limit.is_some() || high_limit.is_some() {
            elbow_cos[i] = (-dd).shift(l2s + l3s).div_cst(2.0 * k.l2 * k.l3);
        }
        w2[i] = n;
        m[i] = cross(n, w);
    }
    let cof = [
        cross(w2[1], w2[2]),
        cross(w2[2], w2[0]),
        cross(w2[0], w2[1]),
    ];
    let det_q = dot(w2[0], cof[0]);
    let det_m = dot(m[0], cross(m[1], m[2]));
    let a = cof[0].map(|x| ksum[0] * x);
    let b = cof[1].map(|x| ksum[1] * x);
    let d = cof[2].map(|x| ksum[2] * x);
    let pattern = |sb: f64, sd: f64| {
        let e = [0, 1, 2].map(|j| a[j] + signed(sb > 0.0, b[j]) + signed(sd > 0.0, d[j]));
        e[0].sqr() + e[1].sqr() + e[2].sqr()
    };
    let worst = pattern(1.0, 1.0)
        .max(pattern(1.0, -1.0))
        .max(pattern(-1.0, 1.0))
        .max(pattern(-1.0, -1.0))
        .sqrt();
    PoseMeasures {
        det_q,
        det_m,
        limb_sq,
        elbow_sq,
        index: worst / det_q.abs().scale(k.rp),
        bend_sq,
        elbow_cos,
    }
}

/// The joint-range margins of one pose (`crate::certify::workspace::Measure::Joint`), each
/// `≥ 0` exactly when its joint keeps that limit: per limb `sin² max_bend − sin² bend` of
/// both U joints, `cos elbow_min − cos θ` and `cos θ − cos elbow_max`; only the limits the
/// design has (the first `n` of the array). `constant` makes a formula constant of an
/// enclosure.
pub fn joint_margins<T: Real>(
    k: &PoseConstants,
    m: &PoseMeasures<T>,
    constant: impl Fn(Interval) -> T,
) -> ([T; 12], usize) {
    let mut out = [T::cst(0.0); 12];
    let mut n = 0;
    let [bend, low, high] = k.limit_values;
    let mut push = |v: T| {
        out[n] = v;
        n += 1;
    };
    for i in 0..3 {
        if let Some(s2) = bend {
            push(constant(s2) - m.bend_sq[i][0]);
            push(constant(s2) - m.bend_sq[i][1]);
        }
        if let Some(c) = low {
            push(constant(c) - m.elbow_cos[i]);
        }
        if let Some(c) = high {
            push(m.elbow_cos[i] - constant(c));
        }
    }
    (out, n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::batch::Code;
    use crate::eval::kernel::KernelDesign;
    use crate::interval::Grad;
    use crate::test_support::{arb_case, proptest_config};
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(proptest_config(400))]

        /// With `f64` the formulas give the kernel's numbers; a point enclosure holds them and
        /// is a few ulps wide.
        #[test]
        fn equals_the_kernel_at_points((m, pose) in arb_case()) {
            let (k, kd) = (PoseConstants::new(&m), KernelDesign::new(&m));
            let (z, x, p) = (pose.xi_z, pose.xi_x, pose.phi);
            let out = kd.evaluate(z, x, p, false);
            prop_assume!(out.code == Code::Ok);
            let e = pose_measures(&k, x, z, z + p);
            // Without joint limits the joint measures are not computed.
            prop_assert!(e.bend_sq.iter().flatten().chain(&e.elbow_cos).all(|v| *v == 0.0));
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-11 * (1.0 + b.abs());
            prop_assert!(close(e.det_q, out.det_q), "{} {}", e.det_q, out.det_q);
            prop_assert!(close(e.det_m, out.det_m));
            prop_assert!(close(e.index, out.index), "{} {}", e.index, out.index);
            let least = |v: [f64; 3]| v.iter().fold(f64::INFINITY, |a, b| a.min(b.sqrt()));
            prop_assert!(close(least(e.limb_sq), out.min_limb));
            prop_assert!(close(least(e.elbow_sq), out.min_elbow), "{} {}", least(e.elbow_sq), out.min_elbow);
            // The joints in range exactly when the kernel's joint slack is ≥ 0 (away from 0).
            let limited = m.with_joint_limits(JointLimits {
                max_bend: Some(0.9),
                elbow_min: Some(0.6),
                elbow_max: Some(2.4),
            });
            let slack = KernelDesign::new(&limited).evaluate(z, x, p, false).joint_slack;
            let l = PoseConstants::new(&limited).limits();
            let e = pose_measures(&PoseConstants::new(&limited), x, z, z + p);
            let sb = l.max_bend.unwrap().sin().powi(2);
            let (cmin, cmax) = (l.elbow_min.unwrap().cos(), l.elbow_max.unwrap().cos());
            let inside = (0..3).all(|i| {
                e.bend_sq[i][0] <= sb && e.bend_sq[i][1] <= sb
                    && e.elbow_cos[i] <= cmin && e.elbow_cos[i] >= cmax
            });
            if slack.abs() > 1e-9 {
                prop_assert_eq!(inside, slack >= 0.0, "slack {}", slack);
            }
            let pt = Interval::point;
            let iv = pose_measures(&k, pt(x), pt(z), pt(z) + pt(p));
            prop_assert!(iv.det_q.contains(e.det_q) && iv.det_m.contains(e.det_m));
            prop_assert!(iv.index.contains(e.index));
            prop_assert!(iv.det_q.width() < 1e-12 && iv.index.width() < 1e-9 * e.index);
        }

        /// Over a random box (with `phi` an affine function of the tilt), the natural and the
        /// mean-value enclosures hold the values on a dense 9 × 9 grid of the box.
        #[test]
        fn box_enclosures_hold_dense_samples(
            (m, pose) in arb_case(),
            wx in 1e-4f64..0.05,
            wz in 1e-4f64..0.1,
            (px, pz) in (-1.0f64..1.0, -1.0f64..1.0),
        ) {
            // With every joint limited, so that the joint measures are computed too (the
            // limits change no other measure).
            let k = PoseConstants::new(&m.with_joint_limits(JointLimits {
                max_bend: Some(0.9),
                elbow_min: Some(0.6),
                elbow_max: Some(2.4),
            }));
            let (x0, z0, p0) = (pose.xi_x, pose.xi_z, pose.phi);
            let (bx, bz) = (Interval::new(x0, x0 + wx), Interval::new(z0, z0 + wz));
            let phi = |x: Grad, z: Grad| {
                Grad::cst(p0) + Grad::cst(px) * (x - Grad::cst(x0)) + Grad::cst(pz) * (z - Grad::cst(z0))
            };
            let (gx, gz) = (Grad::variable(0, bx), Grad::variable(1, bz));
            let e = pose_measures(&k, gx, gz, gz + phi(gx, gz));
            let (cx, cz) = (bx.mid(), bz.mid());
            let pt = Interval::point;
            let pc = pt(p0) + pt(px) * (pt(cx) - pt(x0)) + pt(pz) * (pt(cz) - pt(z0));
            let ec = pose_measures(&k, pt(cx), pt(cz), pt(cz) + pc);
            let mv = |g: Grad, at: Interval| g.mean_value(at, [cx, cz], [bx, bz]);
            let (q, mm, ix) = (mv(e.det_q, ec.det_q), mv(e.det_m, ec.det_m), mv(e.index, ec.index));
            for a in 0..=8 {
                for b in 0..=8 {
                    let x = (x0 + wx * a as f64 / 8.0).min(bx.hi);
                    let z = (z0 + wz * b as f64 / 8.0).min(bz.hi);
                    let f = pose_measures(&k, x, z, z + p0 + px * (x - x0) + pz * (z - z0));
                    prop_assert!(q.contains(f.det_q), "{q:?} {}", f.det_q);
                    prop_assert!(mm.contains(f.det_m), "{mm:?} {}", f.det_m);
                    for i in 0..3 {
                        prop_assert!(e.limb_sq[i].value.contains(f.limb_sq[i]));
                        prop_assert!(e.elbow_sq[i].value.contains(f.elbow_sq[i]));
                        prop_assert!(e.elbow_cos[i].value.contains(f.elbow_cos[i]));
                        if f.elbow_sq[i] > 0.0 {
                            prop_assert!(e.bend_sq[i][0].value.contains(f.bend_sq[i][0]));
                            prop_assert!(e.bend_sq[i][1].value.contains(f.bend_sq[i][1]));
                        }
                    }
                    // The index where every limb reaches (elsewhere its formula is not the
                    // index).
                    if f.elbow_sq.iter().all(|v| *v > 0.0) && f.index.is_finite() {
                        prop_assert!(ix.contains(f.index), "{ix:?} {}", f.index);
                    }
                }
            }
        }
    }
}
