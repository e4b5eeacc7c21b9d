//! Shared fixtures for the unit tests: the CONVENTIONS §6 reference design, proptest strategies for
//! random designs and poses, and the brute-force route of the bodies' distances.

use crate::kinematics::hardware::{unjoined_pairs, Body};
use crate::kinematics::ik::{inverse_kinematics_at, Configuration};
use crate::kinematics::singularity::singularity_measures;
use crate::model::hardware::Hardware;
use crate::model::mechanism::{Elbow, Mechanism};
use crate::model::pose::Pose;
use nalgebra::Vector3;
use proptest::prelude::*;
use std::f64::consts::TAU;

/// A proptest configuration with a fixed seed (the same command gives the same cases) and no
/// failure-persistence files.
pub fn proptest_config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x0075_7233),
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// CONVENTIONS §6: `rp = 1, rb = 0.8, psi = 55°, zeta = 0.1, l2 = 1.2, l3 = 1.3`.
pub fn reference_mechanism(elbows: [Elbow; 3]) -> Mechanism {
    Mechanism::spec_reference(elbows)
}

fn arb_elbow() -> impl Strategy<Value = Elbow> {
    prop_oneof![Just(Elbow::Plus), Just(Elbow::Minus)]
}

/// A random valid design (any scale) and a random pose in a large workspace.
pub fn arb_case() -> impl Strategy<Value = (Mechanism, Pose)> {
    (
        (
            0.2f64..5.0,
            0.5f64..1.5,
            0.3f64..1.3,
            -0.8f64..0.8,
            0.8f64..2.5,
            0.8f64..2.5,
        ),
        [arb_elbow(), arb_elbow(), arb_elbow()],
        (
            0.0f64..std::f64::consts::TAU,
            0.0f64..1.3,
            -std::f64::consts::PI..std::f64::consts::PI,
        ),
    )
        .prop_map(|((rp, rb, psi, zeta, l2, l3), elbows, (z, x, p))| {
            let m = Mechanism::try_new(rp, rb * rp, psi, zeta, l2 * rp, l3 * rp, elbows).unwrap();
            (m, Pose::new(z, x, p))
        })
}

/// Like [`arb_case`], but reachable and at least 0.05 from every singularity, the elbow
/// singularity of the passive chain (limb stretched or folded) included.
pub fn arb_regular_case() -> impl Strategy<Value = (Mechanism, Pose)> {
    arb_case().prop_filter(
        "reachable and regular",
        |(m, pose)| match inverse_kinematics_at(m, pose) {
            Ok(cfg) => {
                let s = singularity_measures(&cfg);
                s.det_q.abs() > 0.05
                    && s.det_m.abs() > 0.05
                    && s.min_limb_measure() > 0.05
                    && cfg.limbs.iter().all(|l| l.elbow_measure() > 0.05)
            }
            Err(_) => false,
        },
    )
}

/// The bodies of link radius, housing radius, base and platform thickness, outline margin
/// and `min_clearance` (no joint ranges).
pub fn sized_hardware((rl, rj, tb, tp, margin, c): (f64, f64, f64, f64, f64, f64)) -> Hardware {
    Hardware {
        link_radius: Some(rl),
        joint_radius: Some(rj),
        base_thickness: Some(tb),
        platform_thickness: Some(tp),
        outline_margin: Some(margin),
        min_clearance: Some(c),
        ..Default::default()
    }
}

/// `hw` with its lengths (the sizes and `min_clearance`) given in units of `rp` turned into
/// lengths of a design with that `rp`.
pub fn hardware_in_units_of(hw: &Hardware, rp: f64) -> Hardware {
    let s = |x: Option<f64>| x.map(|v| v * rp);
    Hardware {
        link_radius: s(hw.link_radius),
        joint_radius: s(hw.joint_radius),
        base_thickness: s(hw.base_thickness),
        platform_thickness: s(hw.platform_thickness),
        outline_margin: s(hw.outline_margin),
        min_clearance: s(hw.min_clearance),
        ..*hw
    }
}

/// The least value of a convex function on `[lo, hi]` by ternary search (the bracket shrinks
/// by (2/3)^64 ≈ 5e-12, so the value is within about that times the slope): the brute-force
/// route of the clearance tests.
fn ternary(f: &dyn Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    for _ in 0..64 {
        let (a, b) = (lo + (hi - lo) / 3.0, hi - (hi - lo) / 3.0);
        if f(a) <= f(b) {
            hi = b;
        } else {
            lo = a;
        }
    }
    f(0.5 * (lo + hi)).min(f(lo)).min(f(hi))
}

fn at(a: &Vector3<f64>, b: &Vector3<f64>, s: f64) -> Vector3<f64> {
    a + (b - a) * s
}

/// Distance between segments `ab` and `cd`: nested ternary search (the distance from a point
/// of one segment to the other is convex along it).
fn segments(a: &Vector3<f64>, b: &Vector3<f64>, c: &Vector3<f64>, d: &Vector3<f64>) -> f64 {
    ternary(
        &|s| ternary(&|t| (at(a, b, s) - at(c, d, t)).norm(), 0.0, 1.0),
        0.0,
        1.0,
    )
}

/// The signed distance from point `p` to the solid cylinder of axis `n` (unit) through `c`,
/// radius `r`, from `c` to `c + h n` (closed form): the distance outside, minus the depth below
/// the nearest face inside. Convex in `p` (the signed distance of a convex solid).
fn point_cylinder(p: &Vector3<f64>, c: &Vector3<f64>, n: &Vector3<f64>, r: f64, h: f64) -> f64 {
    let q = p - c;
    let z = q.dot(n);
    let rho = (q - n * z).norm();
    let (dr, dz) = (rho - r, (-z).max(z - h));
    if dr <= 0.0 && dz <= 0.0 {
        dr.max(dz)
    } else {
        dr.max(0.0).hypot(dz.max(0.0))
    }
}

fn segment_cylinder(
    a: &Vector3<f64>,
    b: &Vector3<f64>,
    cyl: &(Vector3<f64>, Vector3<f64>, f64, f64),
) -> f64 {
    ternary(
        &|s| point_cylinder(&at(a, b, s), &cyl.0, &cyl.1, cyl.2, cyl.3),
        0.0,
        1.0,
    )
}

/// The brute-force separation of two bodies (links as capsules with housing balls, the base
/// and the platform as cylinders, by [`crate::model::hardware`]'s definitions), independent of
/// parry and of the batch kernel's lanes: their distance where they are disjoint (to about
/// 1e-11 relative), negative where they overlap by more than that (a link's core nearer than
/// its radius or inside a solid, a point of the platform inside the base), length. The
/// platform against the base: the base's signed distance least over the platform's solid
/// (convex in the point: radius and height by ternary search for each direction of a dense
/// sweep, refined around the best direction).
pub fn brute_force_separation(
    mech: &Mechanism,
    hw: &Hardware,
    cfg: &Configuration,
    a: Body,
    b: Body,
) -> f64 {
    let (rl, rj) = (
        hw.link_radius.unwrap_or(0.0),
        hw.joint_radius.unwrap_or(0.0),
    );
    let margin = hw.outline_margin.unwrap_or(0.0);
    let seg = |body: Body| {
        let (i, k) = match body {
            Body::Link2(i) => (i, 0),
            Body::Link3(i) => (i, 1),
            _ => unreachable!(),
        };
        let l = &cfg.limbs[i];
        let p = [l.u1, l.j3, l.u2];
        (p[k], p[k + 1])
    };
    let z = Vector3::z();
    let tb = hw.base_thickness.unwrap_or(0.0);
    let base_c = Vector3::new(0.0, 0.0, -mech.center_height() - tb);
    let base = (base_c, z, mech.rb() + margin, tb);
    let n = cfg.rotation * z;
    let plat_c = cfg.rotation * Vector3::new(0.0, 0.0, mech.rp() * mech.zeta().tan());
    let tp = hw.platform_thickness.unwrap_or(0.0);
    let plat = (plat_c, n, mech.rp() + margin, tp);
    let link_to = |body: Body, cyl: &(Vector3<f64>, Vector3<f64>, f64, f64)| {
        let (p, q) = seg(body);
        let caps = segment_cylinder(&p, &q, cyl) - rl;
        let balls = [p, q]
            .iter()
            .map(|e| point_cylinder(e, &cyl.0, &cyl.1, cyl.2, cyl.3) - rj)
            .fold(f64::INFINITY, f64::min);
        caps.min(balls)
    };
    match (a, b) {
        (Body::Platform, Body::Base) => {
            let e1 = cfg.rotation * Vector3::x();
            let e2 = cfg.rotation * Vector3::y();
            let f = |th: f64| {
                let dir = e1 * th.cos() + e2 * th.sin();
                ternary(
                    &|rho| {
                        ternary(
                            &|h| {
                                let p = plat.0 + dir * rho + n * h;
                                point_cylinder(&p, &base.0, &base.1, base.2, base.3)
                            },
                            0.0,
                            tp,
                        )
                    },
                    0.0,
                    plat.2,
                )
            };
            let k = 180;
            let (mut best, mut th0) = (f64::INFINITY, 0.0);
            for j in 0..k {
                let th = TAU * j as f64 / k as f64;
                let d = f(th);
                if d < best {
                    (best, th0) = (d, th);
                }
            }
            let step = TAU / k as f64;
            ternary(&f, th0 - step, th0 + step).min(best)
        }
        (l, Body::Base) => link_to(l, &base),
        (l, Body::Platform) => link_to(l, &plat),
        (l, m) => {
            let ((p, q), (r, s)) = (seg(l), seg(m));
            let mut d = segments(&p, &q, &r, &s) - 2.0 * rl;
            if rj > rl {
                for e in [p, q] {
                    d = d.min(segments(&e, &e, &r, &s) - rl - rj);
                    for f in [r, s] {
                        d = d.min((e - f).norm() - 2.0 * rj);
                    }
                }
                for f in [r, s] {
                    d = d.min(segments(&p, &q, &f, &f) - rl - rj);
                }
            }
            d
        }
    }
}

/// The least [`brute_force_separation`] over every unjoined pair at a configuration.
pub fn brute_force_least_separation(mech: &Mechanism, hw: &Hardware, cfg: &Configuration) -> f64 {
    unjoined_pairs()
        .into_iter()
        .map(|(a, b)| brute_force_separation(mech, hw, cfg, a, b))
        .fold(f64::INFINITY, f64::min)
}
