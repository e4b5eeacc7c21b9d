//! The clearance of the bodies in the batch kernel's lanes: by how much a pose's
//! least distance between two bodies not joined by a joint falls short of `min_clearance`, for
//! the design's own elbows or for every elbow class, so that the design search, its bounds and
//! its field treat a collision as they treat a singular pose. The bodies are
//! [`crate::model::hardware`]'s; the analysis ([`crate::kinematics::hardware`], parry's exact
//! closest points) is the reference the tests hold this to (1e-9 relative to `rp`).
//!
//! Why by hand: the kernel evaluates poses side by side in SIMD lanes with the same bits on every
//! vector unit (`crate::lanes`); no geometry crate computes in such lanes. Each pair is first
//! bounded from below, cheaply, and computed exactly only in a group of lanes where the bound
//! does not clear every lane:
//! - link against link (capsules of radius `link_radius` with housing balls of radius
//!   `joint_radius` at the ends): bounding spheres about the links' midpoints, then the exact
//!   segment–segment distance (Ericson's clamped closed form, *Real-Time Collision Detection*
//!   §5.1.9) and the balls' point–segment and point–point distances;
//! - link against the base or the platform (solid cylinders whose axes pass through O): the
//!   segment clipped to the slab within reach of the cylinder's faces, and its least distance
//!   from the axis, then the exact distance by golden-section search over the closed-form
//!   point–cylinder distance (convex along the segment; 60 steps shrink the bracket by
//!   `0.618^60 ≈ 3e-13`), stopped early once a convexity bound of its samples puts every lane
//!   beyond `min_clearance` (where the shortfall is zero whatever the distance), and the balls'
//!   point–cylinder distances;
//! - the platform against the base: the platform's lowest point, exact when it lies over the
//!   base's disc (the half-space bound and that point's distance agree); elsewhere parry's
//!   closest points, lane by lane ([`crate::kinematics::hardware::platform_base_distance`]).
//!
//! A bound clears a lane only when the exact distance exceeds `min_clearance`, where the
//! shortfall is zero either way, so the result of a lane does not depend on its neighbours: one
//! pose and a batch give the same bits. Each pair's separation is computed signed where it is
//! computed (the cores' distance less the radii: negative where the bodies overlap, `0` where an
//! overlap test decides it), and [`Bodies::shortfall`]'s rule turns it into the shortfall, so
//! that bodies that touch or overlap miss the clearance at every `min_clearance ≥ 0`.

// Lane loops index several arrays by the lane number; iterators would hide that.
#![allow(clippy::needless_range_loop)]

use crate::kinematics::hardware::platform_base_distance;
use crate::lanes::{add3, dot, scale, sub3, Mask, Simd as Unit, MAX_LANES, V, V3};
use crate::model::mechanism::{Bodies, Mechanism};
use nalgebra::Matrix3;

/// A solid cylinder whose axis passes through O: `z0 ≤ p·n ≤ z1` along its unit axis `n`,
/// radius `radius` about it (lengths).
#[derive(Debug, Clone, Copy)]
struct Disc {
    z0: f64,
    z1: f64,
    radius: f64,
}

/// The constants of the clearance check of one design (lengths in its unit).
#[derive(Debug, Clone, Copy)]
pub(crate) struct ClearanceConstants {
    mech: Mechanism,
    bodies: Bodies,
    /// Radius of the links' capsules.
    r_link: f64,
    /// The housings' radius where it exceeds the links' (else the capsules hold the balls).
    r_ball: Option<f64>,
    /// The radius every body's core is swept by at most.
    r_max: f64,
    /// `min_clearance`.
    min: f64,
    /// The shortfall of bodies that touch or overlap ([`Bodies::shortfall`]).
    intersection: f64,
    /// The base about the Z axis: `−h − base_thickness ≤ z ≤ −h`.
    base: Disc,
    /// The platform about `R e_z`: `rp tan zeta ≤ z ≤ rp tan zeta + platform_thickness`.
    platform: Disc,
    /// `−h`, the base plane's height relative to O.
    base_top: f64,
    l2: f64,
    l3: f64,
}

/// The points of the limbs in lanes, relative to O in the base frame's axes: `u1`, `u2` per
/// limb and `j3` per limb and elbow (`[+1, −1]`, or the design's own in slot 0).
#[derive(Clone, Copy)]
pub(crate) struct LimbPoints<S: Unit> {
    pub(crate) u1: [V3<S>; 3],
    pub(crate) u2: [V3<S>; 3],
    pub(crate) j3: [[V3<S>; 2]; 3],
}

/// `x` clamped to `[0, 1]`.
#[inline(always)]
fn clamp01<S: Unit>(x: V<S>) -> V<S> {
    x.max(V::splat(0.0)).min(V::splat(1.0))
}

/// `|p − q|²`.
#[inline(always)]
fn distance_sq<S: Unit>(p: V3<S>, q: V3<S>) -> V<S> {
    let g = sub3(p, q);
    dot(g, g)
}

/// `|p − (a + clamp(u) d)|²` for the `u` closest to `p`, `inv_dd = 1/|d|²`.
#[inline(always)]
fn point_segment_sq<S: Unit>(p: V3<S>, a: V3<S>, d: V3<S>, inv_dd: V<S>) -> V<S> {
    let ap = sub3(p, a);
    let u = clamp01(dot(ap, d) * inv_dd);
    let q = sub3(ap, scale(u, d));
    dot(q, q)
}

/// The squared distance between segments `p1 + s d1` and `p2 + t d2` (`s, t ∈ [0, 1]`;
/// `a = |d1|²`, `e = |d2|²`, both positive): Ericson's closed form with its clamps as selects.
#[inline(always)]
fn segment_segment_sq<S: Unit>(p1: V3<S>, d1: V3<S>, p2: V3<S>, d2: V3<S>, a: f64, e: f64) -> V<S> {
    let (zero, one) = (V::splat(0.0), V::splat(1.0));
    let r = sub3(p1, p2);
    let (b, c, f) = (dot(d1, d2), dot(d1, r), dot(d2, r));
    let (va, ve) = (V::splat(a), V::splat(e));
    let denom = va * ve - b * b;
    // Parallel segments (denom = 0): any s; Ericson takes 0.
    let s0 = denom
        .gt(zero)
        .select(clamp01((b * f - c * ve) / denom), zero);
    let t0 = (b * s0 + f) * V::splat(1.0 / e);
    let below = t0.lt(zero);
    let above = t0.gt(one);
    let ia = V::splat(1.0 / a);
    let s = below.select(clamp01(-c * ia), above.select(clamp01((b - c) * ia), s0));
    let t = below.select(zero, above.select(one, t0));
    let q = sub3(add3(r, scale(s, d1)), scale(t, d2));
    dot(q, q)
}

/// The squared distance from `p` to a disc about unit axis `n` through O.
#[inline(always)]
fn point_disc_sq<S: Unit>(p: V3<S>, n: V3<S>, d: &Disc) -> V<S> {
    let zero = V::splat(0.0);
    let z = dot(p, n);
    let q = sub3(p, scale(z, n));
    let dr = (dot(q, q).sqrt() - V::splat(d.radius)).max(zero);
    let dz = (V::splat(d.z0) - z).max(z - V::splat(d.z1)).max(zero);
    dr * dr + dz * dz
}

/// The least squared distance from the segment `a + u (b − a)`, `u ∈ [0, 1]`, to a disc:
/// golden-section search (module doc), the ends and the bracket's last points included. `None`
/// when every lane of `lanes` is proved farther than `beyond_sq` on the way
/// ([`convex_lower_bound`]), so that the search can stop: the caller needs the distance only
/// where it is nearer.
#[inline(always)]
fn segment_disc_sq<S: Unit>(
    a: V3<S>,
    b: V3<S>,
    n: V3<S>,
    d: &Disc,
    lanes: Mask<S>,
    beyond_sq: f64,
) -> Option<V<S>> {
    let ab = sub3(b, a);
    // (Helper functions, not closures: a closure would not inline into the vector context.)
    #[inline(always)]
    fn f<S: Unit>(a: V3<S>, ab: V3<S>, u: V<S>, n: V3<S>, d: &Disc) -> V<S> {
        point_disc_sq(add3(a, scale(u, ab)), n, d)
    }
    let g = V::splat((5f64.sqrt() - 1.0) / 2.0);
    let (mut lo, mut hi) = (V::splat(0.0), V::splat(1.0));
    let (f_a, f_b) = (point_disc_sq(a, n, d), point_disc_sq(b, n, d));
    let (mut f_lo, mut f_hi) = (f_a, f_b);
    let (mut x1, mut x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
    let (mut f1, mut f2) = (f(a, ab, x1, n, d), f(a, ab, x2, n, d));
    let beyond = V::splat(beyond_sq * (1.0 + CONVEXITY_SLACK));
    for step in 0..60 {
        if step % 4 == 0
            && step <= CONVEXITY_CHECKS_UNTIL
            && (!lanes | convex_lower_bound([lo, x1, x2, hi], [f_lo, f1, f2, f_hi]).gt(beyond))
                .all()
        {
            return None;
        }
        // f1 ≤ f2: the least lies in [lo, x2], x1 stays as the new x2; else in [x1, hi].
        let left = f1.le(f2);
        lo = left.select(lo, x1);
        hi = left.select(x2, hi);
        f_lo = left.select(f_lo, f1);
        f_hi = left.select(f2, f_hi);
        let (keep, f_keep) = (left.select(x1, x2), left.select(f1, f2));
        let x = left.select(hi - g * (hi - lo), lo + g * (hi - lo));
        let fx = f(a, ab, x, n, d);
        x1 = left.select(x, keep);
        x2 = left.select(keep, x);
        f1 = left.select(fx, f_keep);
        f2 = left.select(f_keep, fx);
    }
    let ends = f_a.min(f_b);
    Some(
        ends.min(f(a, ab, V::splat(0.5) * (lo + hi), n, d))
            .min(f1)
            .min(f2),
    )
}

/// Relative slack of [`convex_lower_bound`]'s decision: far above the rounding of the samples
/// and of the bound's slopes while the points are at least `0.618^20 ≈ 7e-5` apart
/// ([`CONVEXITY_CHECKS_UNTIL`]), far below any clearance that matters.
const CONVEXITY_SLACK: f64 = 1e-6;

/// The last golden-section step at which [`segment_disc_sq`] tries to stop early.
const CONVEXITY_CHECKS_UNTIL: usize = 20;

/// A lower bound over `[0, 1]` of a convex function sampled at `u0 < u1 < u2 < u3` in
/// `[0, 1]` (values `f`): on each piece between and beyond the samples, the function lies above
/// the chord through the two nearest samples on the other side of it, extended (convexity),
/// and a line's least on a piece is at one of its ends.
#[inline(always)]
fn convex_lower_bound<S: Unit>(u: [V<S>; 4], f: [V<S>; 4]) -> V<S> {
    let (zero, one) = (V::splat(0.0), V::splat(1.0));
    let slope = |i: usize, j: usize| (f[j] - f[i]) / (u[j] - u[i]);
    let (s01, s12, s23) = (slope(0, 1), slope(1, 2), slope(2, 3));
    // [0, u0]: the chord u0–u1; [u0, u1]: u1–u2; [u1, u2]: u0–u1 and u2–u3; [u2, u3]: u1–u2;
    // [u3, 1]: u2–u3.
    let before = f[0].min(f[0] - u[0] * s01);
    let first = f[1].min(f[1] - (u[1] - u[0]) * s12);
    let gap = u[2] - u[1];
    let middle = (f[1] + (s01 * gap).min(zero)).max(f[2] - (s23 * gap).max(zero));
    let last = f[2].min(f[2] + (u[3] - u[2]) * s12);
    let after = f[3].min(f[3] + (one - u[3]) * s23);
    before.min(first).min(middle).min(last).min(after)
}

/// A parameter interval `[lo, hi]` of the segment, within `[0, 1]` (empty where `lo > hi`).
type Part<S> = (V<S>, V<S>);

/// Whether two parts overlap.
#[inline(always)]
fn meets<S: Unit>(a: Part<S>, b: Part<S>) -> Mask<S> {
    a.0.max(b.0).le(a.1.min(b.1))
}

/// The part of the segment `u ∈ [0, 1]` where `z0 ≤ za + u dz ≤ z1` (`inv_dz = 1/dz`, `flat`
/// where `dz = 0`).
#[inline(always)]
fn slab_part<S: Unit>(za: V<S>, inv_dz: V<S>, flat: Mask<S>, z0: f64, z1: f64) -> Part<S> {
    let (zero, one) = (V::splat(0.0), V::splat(1.0));
    let (lo_z, hi_z) = (V::splat(z0), V::splat(z1));
    let (ua, ub) = ((lo_z - za) * inv_dz, (hi_z - za) * inv_dz);
    let inside = lo_z.le(za) & za.le(hi_z);
    (
        flat.select(inside.select(zero, one), ua.min(ub).max(zero)),
        flat.select(inside.select(one, zero), ua.max(ub).min(one)),
    )
}

/// The segment's distance from an axis: `|a⊥ + u ab⊥|² = qa u² + 2 qb u + qc`.
struct Radial<S: Unit> {
    qa: V<S>,
    qb: V<S>,
    qc: V<S>,
    /// Where `ab⊥ = 0` (the segment parallel to the axis).
    parallel: Mask<S>,
    inv_qa: V<S>,
}

impl<S: Unit> Radial<S> {
    #[inline(always)]
    fn new(ap: V3<S>, abp: V3<S>) -> Self {
        let qa = dot(abp, abp);
        let parallel = qa.eq(V::splat(0.0));
        Radial {
            qa,
            qb: dot(ap, abp),
            qc: dot(ap, ap),
            parallel,
            inv_qa: V::splat(1.0) / parallel.select(V::splat(1.0), qa),
        }
    }

    /// The part of the segment within distance `r` of the axis: the roots of the quadratic in
    /// their cancellation-free form (`t = −(qb + sign(qb)·√disc)`, roots `t/qa` and `c0/t`).
    #[inline(always)]
    fn part(&self, r: f64) -> Part<S> {
        let (zero, one) = (V::splat(0.0), V::splat(1.0));
        let c0 = self.qc - V::splat(r * r);
        let disc = self.qb * self.qb - self.qa * c0;
        let root = disc.max(zero).sqrt();
        let t = -(self.qb + self.qb.lt(zero).select(-root, root));
        let r1 = t * self.inv_qa;
        let r2 = t.eq(zero).select(r1, c0 / t.eq(zero).select(one, t));
        let none = disc.lt(zero);
        let within = c0.le(zero);
        (
            self.parallel.select(
                within.select(zero, one),
                none.select(one, r1.min(r2).max(zero)),
            ),
            self.parallel.select(
                within.select(one, zero),
                none.select(zero, r1.max(r2).min(one)),
            ),
        )
    }
}

impl ClearanceConstants {
    /// The constants of `m`'s clearance check; `None` when it keeps no clearance.
    pub(crate) fn new(m: &Mechanism) -> Option<Self> {
        let b = m.bodies()?;
        let h = m.center_height();
        let z0 = m.rp() * m.zeta().tan();
        Some(Self {
            mech: *m,
            bodies: b,
            r_link: b.link_radius,
            r_ball: Some(b.joint_radius).filter(|&r| r > b.link_radius),
            r_max: b.link_radius.max(b.joint_radius),
            min: b.min_clearance,
            intersection: b.intersection_shortfall(m.rp()),
            base: Disc {
                z0: -h - b.base_thickness,
                z1: -h,
                radius: m.rb() + b.outline_margin,
            },
            platform: Disc {
                z0,
                z1: z0 + b.platform_thickness,
                radius: m.rp() + b.outline_margin,
            },
            base_top: -h,
            l2: m.l2(),
            l3: m.l3(),
        })
    }

    /// The shortfall ([`Bodies::shortfall`]) of a pair's separation `d` (length; signed, `≤ 0`
    /// where the bodies touch or overlap).
    #[inline(always)]
    fn shortfall<S: Unit>(&self, d: V<S>) -> V<S> {
        self.bodies.shortfall_in_lanes(self.intersection, d)
    }

    /// The shortfall between link `a` (`a0 → a1`, length `la`) and link `b` of another limb.
    #[inline(always)]
    fn link_link<S: Unit>(&self, a: [V3<S>; 2], la: f64, b: [V3<S>; 2], lb: f64) -> V<S> {
        // Twice the midpoints' distance against twice the spheres' reach.
        let gap = sub3(add3(a[0], a[1]), add3(b[0], b[1]));
        let reach = la + lb + 4.0 * self.r_max + 2.0 * self.min;
        // Every lane's links are farther apart than their spheres reach: nothing to add.
        if dot(gap, gap).gt(V::splat(reach * reach)).all() {
            return V::splat(0.0);
        }
        let (da, db) = (sub3(a[1], a[0]), sub3(b[1], b[0]));
        let axes = segment_segment_sq(a[0], da, b[0], db, la * la, lb * lb).sqrt();
        let capsules = axes - V::splat(2.0 * self.r_link);
        let d = match self.r_ball {
            // The balls lie on the axes, so no two are nearer than the axes are: they matter
            // only where the axes come within `min_clearance + 2 joint_radius` (the balls are
            // larger than the links here; at exactly that distance they may touch).
            Some(rj) if !V::splat(self.min + 2.0 * rj).lt(axes).all() => {
                let (ia, ib) = (V::splat(1.0 / (la * la)), V::splat(1.0 / (lb * lb)));
                let ball_link = point_segment_sq(a[0], b[0], db, ib)
                    .min(point_segment_sq(a[1], b[0], db, ib))
                    .min(point_segment_sq(b[0], a[0], da, ia))
                    .min(point_segment_sq(b[1], a[0], da, ia));
                let balls = distance_sq(a[0], b[0])
                    .min(distance_sq(a[0], b[1]))
                    .min(distance_sq(a[1], b[0]))
                    .min(distance_sq(a[1], b[1]));
                capsules
                    .min(ball_link.sqrt() - V::splat(self.r_link + rj))
                    .min(balls.sqrt() - V::splat(2.0 * rj))
            }
            _ => capsules,
        };
        self.shortfall(d)
    }

    /// The shortfall between a link (`a → b`, its ball ends included) and a disc about `n`.
    /// The capsule is decided in lanes where it can be (module doc): clear, when the segment
    /// misses the disc's `delta`-neighbourhood's bounding cylinder (`delta = min_clearance +
    /// link_radius`), so the capsule is farther than `min_clearance`; touching or overlapping,
    /// when it meets the disc widened by `link_radius` radially or axially (both inside the
    /// capsule's reach), so its separation is at most 0; else by the exact distance. The balls
    /// are exact.
    #[inline(always)]
    fn link_disc<S: Unit>(&self, a: V3<S>, b: V3<S>, n: V3<S>, disc: &Disc) -> V<S> {
        let zero = V::splat(0.0);
        let (za, zb) = (dot(a, n), dot(b, n));
        let ab = sub3(b, a);
        let dz = zb - za;
        let flat = dz.eq(zero);
        let inv_dz = V::splat(1.0) / flat.select(V::splat(1.0), dz);
        // The segment's part off the axis: a⊥ + u ab⊥.
        let (ap, abp) = (sub3(a, scale(za, n)), sub3(ab, scale(dz, n)));
        let radial = Radial::new(ap, abp);
        let (r, delta) = (self.r_link, self.min + self.r_link);
        let (z0, z1, rc) = (disc.z0, disc.z1, disc.radius);
        let reach = meets(
            slab_part(za, inv_dz, flat, z0 - delta, z1 + delta),
            radial.part(rc + delta),
        );
        // The capsule's separation where it decides the shortfall (cleared: more than
        // `min_clearance`, which `+∞` stands for; touching or overlapping: `0`).
        let far = V::splat(f64::INFINITY);
        let mut capsule = far;
        if !(!reach).all() {
            let overlap = meets(slab_part(za, inv_dz, flat, z0, z1), radial.part(rc + r))
                | meets(slab_part(za, inv_dz, flat, z0 - r, z1 + r), radial.part(rc));
            capsule = reach.select(zero, far);
            let ambiguous = reach & !overlap;
            if !(!ambiguous).all() {
                // Only a distance below `min_clearance` counts (the shortfall is 0 beyond it,
                // whatever the distance), so the search may stop once every ambiguous lane is
                // proved beyond it: `+∞` stands for such a separation.
                let beyond = (self.min + r) * (self.min + r);
                capsule = match segment_disc_sq(a, b, n, disc, ambiguous, beyond) {
                    Some(sq) => ambiguous.select(sq.sqrt() - V::splat(r), capsule),
                    None => ambiguous.select(far, capsule),
                };
            }
        }
        let mut d = capsule;
        if let Some(rj) = self.r_ball {
            let ends = point_disc_sq(a, n, disc).min(point_disc_sq(b, n, disc));
            d = d.min(ends.sqrt() - V::splat(rj));
        }
        self.shortfall(d)
    }

    /// The shortfall of every link of limb `i` with elbow slot `e` against the solid it is not
    /// joined to: link 3 against the base, link 2 against the platform (axis `n`).
    #[inline(always)]
    pub(crate) fn limb_solids<S: Unit>(
        &self,
        p: &LimbPoints<S>,
        i: usize,
        e: usize,
        n: V3<S>,
    ) -> V<S> {
        let ez = [V::splat(0.0), V::splat(0.0), V::splat(1.0)];
        let j3 = p.j3[i][e];
        self.link_disc(j3, p.u2[i], ez, &self.base)
            .max(self.link_disc(p.u1[i], j3, n, &self.platform))
    }

    /// The shortfall between the links of limbs `i` (elbow slot `ei`) and `j` (slot `ej`).
    #[inline(always)]
    pub(crate) fn limb_pair<S: Unit>(
        &self,
        p: &LimbPoints<S>,
        (i, ei): (usize, usize),
        (j, ej): (usize, usize),
    ) -> V<S> {
        let (a2, a3) = ([p.u1[i], p.j3[i][ei]], [p.j3[i][ei], p.u2[i]]);
        let (b2, b3) = ([p.u1[j], p.j3[j][ej]], [p.j3[j][ej], p.u2[j]]);
        let (l2, l3) = (self.l2, self.l3);
        self.link_link(a2, l2, b2, l2)
            .max(self.link_link(a2, l2, b3, l3))
            .max(self.link_link(a3, l3, b2, l2))
            .max(self.link_link(a3, l3, b3, l3))
    }

    /// The shortfall between the platform and the base at rotation `r` (rows).
    #[inline(always)]
    pub(crate) fn platform_base<S: Unit>(&self, r: &[V3<S>; 3]) -> V<S> {
        let zero = V::splat(0.0);
        // The platform's axis n = R e_z and its lowest point: at the face nearer the base, on
        // the rim, downhill (along −(e_z − n_z n)).
        let n = [r[0][2], r[1][2], r[2][2]];
        let nz = n[2];
        let (z0, z1) = (V::splat(self.platform.z0), V::splat(self.platform.z1));
        let face = (nz * z0).le(nz * z1).select(z0, z1);
        let tilt = (V::splat(1.0) - nz * nz).max(zero).sqrt();
        let rim = V::splat(self.platform.radius);
        let low_z = face * nz - rim * tilt;
        let gap = low_z - V::splat(self.base_top);
        // Above the base's plane by at least `min_clearance` (and by more than 0: disjoint).
        let clear = V::splat(self.min).le(gap) & gap.gt(zero);
        // Over the base's disc, the lowest point's distance equals the half-space bound.
        let inv_tilt = V::splat(1.0) / tilt.gt(zero).select(tilt, V::splat(1.0));
        let x = face * n[0] + rim * (nz * n[0]) * inv_tilt;
        let y = face * n[1] + rim * (nz * n[1]) * inv_tilt;
        let over = (x * x + y * y).le(V::splat(self.base.radius.powi(2)))
            & V::splat(self.base.z0).le(low_z);
        let decided = clear | over;
        // Where decided, `gap` is the bodies' signed separation or (clear) exceeds `min_clearance`.
        let exact = self.shortfall(gap);
        if decided.all() {
            return exact;
        }
        // Elsewhere parry, lane by lane (rare: the platform reaches past the base's rim).
        let mut rows = [[[0.0; MAX_LANES]; 3]; 3];
        for a in 0..3 {
            for b in 0..3 {
                rows[a][b] = r[a][b].to_array();
            }
        }
        let (decided_lanes, exact_lanes) = (
            decided.select(V::splat(1.0), zero).to_array(),
            exact.to_array(),
        );
        let mut out = [0.0; MAX_LANES];
        for k in 0..S::LANES {
            out[k] = if decided_lanes[k] == 1.0 {
                exact_lanes[k]
            } else {
                let m = Matrix3::from_fn(|a, b| rows[a][b][k]);
                if m.iter().all(|x| x.is_finite()) {
                    let d = platform_base_distance(&self.mech, &self.bodies, &m);
                    self.bodies.shortfall(self.mech.rp(), d)
                } else {
                    0.0
                }
            };
        }
        V::load(&out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lanes::Scalar;
    use crate::test_support::proptest_config;
    use proptest::prelude::*;

    type S = Scalar;

    fn v3(p: [f64; 3]) -> V3<S> {
        p.map(V::splat)
    }

    fn unit(n: [f64; 3]) -> [f64; 3] {
        let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt().max(1e-9);
        n.map(|x| x / l)
    }

    fn at(a: [f64; 3], b: [f64; 3], u: f64) -> [f64; 3] {
        [0, 1, 2].map(|k| a[k] + u * (b[k] - a[k]))
    }

    /// The squared distance of one point from the disc, as a float.
    fn point_sq(p: [f64; 3], n: [f64; 3], d: &Disc) -> f64 {
        point_disc_sq::<S>(v3(p), v3(n), d).to_array()[0]
    }

    /// The least over 4001 evenly spaced points of the segment (brute force).
    fn dense_least(a: [f64; 3], b: [f64; 3], n: [f64; 3], d: &Disc) -> f64 {
        (0..=4000)
            .map(|i| point_sq(at(a, b, i as f64 / 4000.0), n, d))
            .fold(f64::INFINITY, f64::min)
    }

    fn arb_segment_and_disc() -> impl Strategy<Value = ([f64; 3], [f64; 3], [f64; 3], Disc)> {
        let p = || [-2.0f64..2.0, -2.0f64..2.0, -2.0f64..2.0];
        (p(), p(), p(), -1.0f64..0.5, 0.01f64..0.5, 0.1f64..1.5).prop_map(
            |(a, b, n, z0, t, radius)| {
                (
                    a,
                    b,
                    unit(n),
                    Disc {
                        z0,
                        z1: z0 + t,
                        radius,
                    },
                )
            },
        )
    }

    proptest! {
        #![proptest_config(proptest_config(300))]

        /// The chord bound of four samples of a segment's squared distance from a disc (convex
        /// along the segment) lies below its least over the segment, found by brute force.
        #[test]
        fn convexity_bound_lies_below_the_least(
            (a, b, n, d) in arb_segment_and_disc(),
            mut u in prop::array::uniform4(0.0f64..1.0),
        ) {
            u.sort_by(f64::total_cmp);
            prop_assume!(u[1] - u[0] > 1e-4 && u[2] - u[1] > 1e-4 && u[3] - u[2] > 1e-4);
            let f = u.map(|x| point_sq(at(a, b, x), n, &d));
            let bound = convex_lower_bound::<S>(u.map(V::splat), f.map(V::splat)).to_array()[0];
            let least = dense_least(a, b, n, &d);
            prop_assert!(bound <= least * (1.0 + 1e-12) + 1e-15, "{bound} > {least}");
        }

        /// Stopping early never hides a distance the caller needs: where the search stops, the
        /// full search's least (and the brute-force least) lie beyond the threshold; where it
        /// does not, it gives the full search's bits.
        #[test]
        fn stopping_early_keeps_every_distance_below_the_threshold(
            (a, b, n, d) in arb_segment_and_disc(),
            factor in 0.3f64..1.5,
        ) {
            let all = V::<S>::splat(0.0).le(V::splat(0.0));
            let (va, vb, vn) = (v3(a), v3(b), v3(n));
            let full = segment_disc_sq(va, vb, vn, &d, all, f64::INFINITY)
                .expect("never stops for an infinite threshold")
                .to_array()[0];
            let beyond = full * factor;
            match segment_disc_sq(va, vb, vn, &d, all, beyond) {
                None => {
                    prop_assert!(full > beyond, "{full} {beyond}");
                    prop_assert!(dense_least(a, b, n, &d) > beyond);
                }
                Some(sq) => prop_assert_eq!(sq.to_array()[0].to_bits(), full.to_bits()),
            }
            // A lane outside the mask never holds the search.
            let none = !all;
            prop_assert!(segment_disc_sq(va, vb, vn, &d, none, 0.0).is_none());
        }
    }

    /// On generated segments whose distance is well beyond the threshold the search does stop
    /// early (the property above would hold without it).
    #[test]
    fn far_segments_stop_early() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let all = V::<S>::splat(0.0).le(V::splat(0.0));
        let d = Disc {
            z0: -0.1,
            z1: 0.1,
            radius: 1.0,
        };
        let (mut far, mut stopped) = (0, 0);
        for _ in 0..500 {
            let p = |rng: &mut rand_chacha::ChaCha8Rng| [0; 3].map(|_| rng.gen_range(-2.0..2.0));
            let (a, b) = (p(&mut rng), p(&mut rng));
            let full = dense_least(a, b, [0.0, 0.0, 1.0], &d);
            if full > 0.01 {
                far += 1;
                let got = segment_disc_sq(v3(a), v3(b), v3([0.0, 0.0, 1.0]), &d, all, full * 0.5);
                stopped += usize::from(got.is_none());
            }
        }
        assert!(far > 100 && stopped * 2 > far, "{stopped} of {far}");
    }
}
