//! A pose against the hardware: every limb's joint bends and elbow angle against
//! [`Hardware`]'s ranges, and the least distance between every two bodies not joined by a joint
//! (definitions in [`crate::model::hardware`]). Distances by `parry3d-f64` (capsules, balls and
//! cylinders, exact closest points); points relative to O in the base frame's axes (CONVENTIONS §1),
//! lengths in the design's unit, angles in radians. This is the reference of the design loop's
//! fast routes: the batch kernel's joint slack and its clearance shortfall in SIMD lanes
//! (`crate::eval::clearance`), which the tests hold to these functions.

use crate::kinematics::ik::{Configuration, LimbConfiguration};
use crate::model::hardware::Hardware;
use crate::model::mechanism::{Bodies, JointLimits, Mechanism};
use nalgebra::{Matrix3, Vector3};
use parry3d_f64::math::{Pose, Rotation, Vector};
use parry3d_f64::query::closest_points::closest_points_segment_segment_with_locations;
use parry3d_f64::query::{closest_points, ClosestPoints, PointQuery};
use parry3d_f64::shape::{Cylinder, Segment};

/// A body of the mechanism.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case", tag = "body", content = "limb")]
pub enum Body {
    /// Link 2 (`U1–J3`) of limb `0..3`.
    Link2(usize),
    /// Link 3 (`J3–U2`) of limb `0..3`.
    Link3(usize),
    /// The base.
    Base,
    /// The platform.
    Platform,
}

impl std::fmt::Display for Body {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Body::Link2(i) => write!(f, "link 2 of limb {}", i + 1),
            Body::Link3(i) => write!(f, "link 3 of limb {}", i + 1),
            Body::Base => write!(f, "the base"),
            Body::Platform => write!(f, "the platform"),
        }
    }
}

/// The 19 pairs of bodies not joined by a joint, in a fixed order: links of different limbs
/// (limbs 1–2, 1–3, 2–3; links 2–2, 2–3, 3–2, 3–3), each link 3 with the base, each link 2 with
/// the platform, the platform with the base.
pub fn unjoined_pairs() -> [(Body, Body); 19] {
    let link = |limb: usize, k: usize| [Body::Link2(limb), Body::Link3(limb)][k];
    let limbs = [(0, 1), (0, 2), (1, 2)];
    std::array::from_fn(|n| match n {
        0..12 => {
            let (i, j) = limbs[n / 4];
            (link(i, n % 4 / 2), link(j, n % 2))
        }
        12..15 => (Body::Link3(n - 12), Body::Base),
        15..18 => (Body::Link2(n - 15), Body::Platform),
        _ => (Body::Platform, Body::Base),
    })
}

/// One limb's hardware angles (rad, module doc of [`crate::model::hardware`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LimbAngles {
    /// Bend of the base U joint from its straight position: `asin|w1·d2|`, in `[0, π/2]`.
    pub u1_bend: f64,
    /// Bend of the platform U joint: `asin|w5·d3|`, in `[0, π/2]`.
    pub u2_bend: f64,
    /// Included angle at the middle joint: `acos(−d2·d3)`, in `[0, π]`.
    pub elbow: f64,
}

/// The sine and cosine of a U joint's bend (module doc of [`crate::model::hardware`]): the
/// angle of the unit link direction `d` from the plane normal to the unit axis `w`,
/// `[|w·d|, |w × d|]`, each accurate where it is small.
fn bend_sin_cos(w: &Vector3<f64>, d: &Vector3<f64>) -> [f64; 2] {
    [w.dot(d).abs(), w.cross(d).norm()]
}

/// The sine and cosine of a limb's included angle at the middle joint, `[|d2 × d3|, −d2·d3]`
/// (the angle between `−d2` and `d3`).
fn elbow_sin_cos(d2: &Vector3<f64>, d3: &Vector3<f64>) -> [f64; 2] {
    [d2.cross(d3).norm(), -d2.dot(d3)]
}

/// The sines and cosines of a limb's two bends and its elbow, as the joint slack takes them.
fn limb_sin_cos(l: &LimbConfiguration) -> ([[f64; 2]; 2], [f64; 2]) {
    let (d2, d3) = (l.d2(), l.d3());
    (
        [bend_sin_cos(&l.w1, &d2), bend_sin_cos(&l.w5, &d3)],
        elbow_sin_cos(&d2, &d3),
    )
}

/// The hardware angles of one limb (each `atan2` of its sine and cosine, accurate everywhere).
pub fn limb_angles(l: &LimbConfiguration) -> LimbAngles {
    let ([b1, b2], e) = limb_sin_cos(l);
    let angle = |[s, c]: [f64; 2]| s.atan2(c);
    LimbAngles {
        u1_bend: angle(b1),
        u2_bend: angle(b2),
        elbow: angle(e),
    }
}

/// The least joint slack of a configuration's limbs ([`JointLimits::limb_slack`] of their
/// bends' and elbows' sines and cosines): `≥ 0` exactly when every joint is in its range, `+∞`
/// when no joint is limited. The design loop's test of a pose against the joint ranges (the
/// batch kernel computes the same in closed form).
pub fn joint_slack(limits: &JointLimits, cfg: &Configuration) -> f64 {
    cfg.limbs
        .iter()
        .map(|l| {
            let (bends, elbow) = limb_sin_cos(l);
            limits.limb_slack(bends, elbow)
        })
        .fold(f64::INFINITY, f64::min)
}

/// The least distance between two bodies and where (points on each, relative to O).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Clearance {
    /// Distance (length; `0` when they touch or overlap).
    pub distance: f64,
    /// The first body.
    pub a: Body,
    /// The second body.
    pub b: Body,
    /// The closest point of `a` (the contact region's point when they overlap: `None`).
    pub point_a: Option<[f64; 3]>,
    /// The closest point of `b`.
    pub point_b: Option<[f64; 3]>,
}

/// A limit the pose breaks.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case", tag = "limit")]
pub enum Violation {
    /// A U joint bends beyond `u_joint_max_bend` (`joint` 1: at U1, 2: at U2).
    Bend {
        /// Limb `0..3`.
        limb: usize,
        /// 1 for the base U joint, 2 for the platform U joint.
        joint: usize,
        /// Its bend (rad).
        angle: f64,
        /// The limit (rad).
        max: f64,
    },
    /// The elbow's included angle is outside `[elbow_min, elbow_max]`.
    Elbow {
        /// Limb `0..3`.
        limb: usize,
        /// Its angle (rad).
        angle: f64,
        /// The range (rad; `None` where not given).
        min: Option<f64>,
        /// The range's top.
        max: Option<f64>,
    },
    /// Two bodies come closer than `min_clearance`, or touch or overlap
    /// ([`Bodies::keeps`]; `at.distance` is `0` for an overlap).
    Clearance {
        /// The least clearance and where.
        at: Clearance,
        /// The limit (length).
        min: f64,
    },
}

/// A pose against the hardware.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct HardwareCheck {
    /// Per limb.
    pub angles: [LimbAngles; 3],
    /// The least clearance over every unjoined pair (only when `min_clearance` is given).
    pub clearance: Option<Clearance>,
    /// What is broken, in the order: bends, elbows (limb by limb), clearance.
    pub violations: Vec<Violation>,
}

impl HardwareCheck {
    /// Whether every given limit holds.
    pub fn holds(&self) -> bool {
        self.violations.is_empty()
    }
}

/// A body's convex core and the radius it is swept by: a link is its segment swept by
/// `link_radius` and, where `joint_radius` is larger, its end points swept by that; the base and
/// the platform are cylinders (radius 0).
#[derive(Clone, Copy)]
enum Core {
    Segment(Segment, f64),
    Point(Vector, f64),
    Cylinder(Cylinder, Pose),
}

/// The cores of the bodies at a configuration.
struct Solids {
    /// Per limb: links 2 and 3 as segments.
    links: [[Segment; 2]; 3],
    r_link: f64,
    /// Housing radius, when it exceeds the links' (else the capsules hold the housings).
    r_joint: Option<f64>,
    base: (Cylinder, Pose),
    platform: (Cylinder, Pose),
}

fn v(x: &Vector3<f64>) -> Vector {
    Vector::new(x.x, x.y, x.z)
}

/// The base's and the platform's solid cylinders at platform rotation `r` (parry's cylinders
/// stand on their local Y axis: turned onto Z by +90° about X).
fn discs(mech: &Mechanism, b: &Bodies, r: &Matrix3<f64>) -> [(Cylinder, Pose); 2] {
    let y_to_z = Rotation::from_rotation_x(std::f64::consts::FRAC_PI_2);
    let t_base = b.base_thickness;
    let base_centre = Vector::new(0.0, 0.0, -mech.center_height() - t_base / 2.0);
    let base = (
        Cylinder::new(t_base / 2.0, mech.rb() + b.outline_margin),
        Pose::from_parts(base_centre, y_to_z),
    );
    let t_platform = b.platform_thickness;
    let centre = r * Vector3::new(0.0, 0.0, mech.rp() * mech.zeta().tan() + t_platform / 2.0);
    let rot = Rotation::from_mat3(&parry3d_f64::math::Matrix::from_cols(
        v(&r.column(0).into()),
        v(&r.column(1).into()),
        v(&r.column(2).into()),
    ));
    let platform = (
        Cylinder::new(t_platform / 2.0, mech.rp() + b.outline_margin),
        Pose::from_parts(v(&centre), rot * y_to_z),
    );
    [base, platform]
}

/// The distance between the platform and the base at platform rotation `r` (rows as columns of
/// the base frame's axes, CONVENTIONS §1; length, `0` where they touch or overlap), by parry's
/// closest points of the two cylinders: the analysis's route, which the batch kernel also takes
/// where its own bound does not decide ([`crate::eval::kernel`]).
pub fn platform_base_distance(mech: &Mechanism, b: &Bodies, r: &Matrix3<f64>) -> f64 {
    let [base, platform] = discs(mech, b, r);
    core_distance(
        &Core::Cylinder(platform.0, platform.1),
        &Core::Cylinder(base.0, base.1),
    )
    .map_or(f64::INFINITY, |d| d.0.max(0.0))
}

impl Solids {
    fn new(mech: &Mechanism, b: &Bodies, cfg: &Configuration) -> Self {
        let r_link = b.link_radius;
        let r_joint = Some(b.joint_radius).filter(|&r| r > r_link);
        let links = [0, 1, 2].map(|i| {
            let l = &cfg.limbs[i];
            [
                Segment::new(v(&l.u1), v(&l.j3)),
                Segment::new(v(&l.j3), v(&l.u2)),
            ]
        });
        let [base, platform] = discs(mech, b, &cfg.rotation);
        Solids {
            links,
            r_link,
            r_joint,
            base,
            platform,
        }
    }

    /// The cores of a body (at most three; no allocation: this runs for every pair at every pose).
    fn cores(&self, b: Body) -> [Option<Core>; 3] {
        match b {
            Body::Link2(i) | Body::Link3(i) => {
                let s = self.links[i][usize::from(matches!(b, Body::Link3(_)))];
                let ends = self
                    .r_joint
                    .map(|r| (Core::Point(s.a, r), Core::Point(s.b, r)));
                [
                    Some(Core::Segment(s, self.r_link)),
                    ends.map(|e| e.0),
                    ends.map(|e| e.1),
                ]
            }
            Body::Base => [Some(Core::Cylinder(self.base.0, self.base.1)), None, None],
            Body::Platform => [
                Some(Core::Cylinder(self.platform.0, self.platform.1)),
                None,
                None,
            ],
        }
    }

    /// The least distance between two bodies and where.
    fn clearance(&self, a: Body, b: Body) -> Clearance {
        let mut best = (f64::INFINITY, None);
        for ca in self.cores(a).into_iter().flatten() {
            for cb in self.cores(b).into_iter().flatten() {
                if let Some((d, p, q)) = core_distance(&ca, &cb) {
                    if d < best.0 {
                        best = (d, Some((p, q)));
                    }
                }
            }
        }
        let (distance, points) = (best.0.max(0.0), best.1);
        let touch = distance == 0.0;
        Clearance {
            distance,
            a,
            b,
            point_a: points.filter(|_| !touch).map(|(p, _)| [p.x, p.y, p.z]),
            point_b: points.filter(|_| !touch).map(|(_, q)| [q.x, q.y, q.z]),
        }
    }
}

/// The minimiser in `[0, 1]` of a convex function (golden-section search, 90 steps: the
/// bracket shrinks below 1e-18, the value is at its least to rounding), the ends included.
fn golden_section(f: &dyn Fn(f64) -> f64) -> f64 {
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut lo, mut hi) = (0.0, 1.0);
    let (mut x1, mut x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
    let (mut f1, mut f2) = (f(x1), f(x2));
    for _ in 0..90 {
        if f1 <= f2 {
            hi = x2;
            (x2, f2) = (x1, f1);
            x1 = hi - g * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            (x1, f1) = (x2, f2);
            x2 = lo + g * (hi - lo);
            f2 = f(x2);
        }
    }
    let mid = 0.5 * (lo + hi);
    [0.0, 1.0, mid]
        .into_iter()
        .min_by(|a, b| f(*a).total_cmp(&f(*b)))
        .expect("three candidates")
}

/// The distance between two cores less their radii (negative where they overlap), with the
/// closest points of the swept bodies. Segments and points by parry's exact segment and point
/// queries; a cylinder against a segment by its support-map closest points (GJK), against a
/// point by its exact projection.
fn core_distance(a: &Core, b: &Core) -> Option<(f64, Vector, Vector)> {
    let id = Pose::IDENTITY;
    // Closest points of the cores and the radii to take off, then moved onto the surfaces.
    let (p, q, ra, rb) = match (a, b) {
        (Core::Segment(s, ra), Core::Segment(t, rb)) => {
            let (la, lb) = closest_points_segment_segment_with_locations(&id, s, t);
            (s.point_at(&la), t.point_at(&lb), *ra, *rb)
        }
        (Core::Segment(s, ra), Core::Point(x, rb)) => {
            (s.project_local_point(*x, true).point, *x, *ra, *rb)
        }
        (Core::Point(x, ra), Core::Segment(s, rb)) => {
            (*x, s.project_local_point(*x, true).point, *ra, *rb)
        }
        (Core::Point(x, ra), Core::Point(y, rb)) => (*x, *y, *ra, *rb),
        (Core::Point(x, r), Core::Cylinder(c, pose)) => {
            (*x, c.project_point(pose, *x, true).point, *r, 0.0)
        }
        (Core::Segment(s, r), Core::Cylinder(c, pose)) => {
            // The distance from the segment's point to the (convex) cylinder is convex along
            // the segment: its least value by golden-section search over parry's exact point
            // projection (GJK's tolerance is about 1e-8 relative; this is exact to rounding).
            let at = |u: f64| s.a + (s.b - s.a) * u;
            let f = |u: f64| c.distance_to_point(pose, at(u), true);
            let u = golden_section(&f);
            let x = at(u);
            (x, c.project_point(pose, x, true).point, *r, 0.0)
        }
        (Core::Cylinder(c, pc), Core::Cylinder(e, pe)) => {
            match closest_points(pc, c, pe, e, f64::INFINITY).ok()? {
                ClosestPoints::WithinMargin(p, q) => (p, q, 0.0, 0.0),
                ClosestPoints::Intersecting => return Some((0.0, Vector::ZERO, Vector::ZERO)),
                ClosestPoints::Disjoint => return None,
            }
        }
        (Core::Cylinder(..), _) => {
            let (d, p, q) = core_distance(b, a)?;
            return Some((d, q, p));
        }
    };
    let gap = q - p;
    let len = gap.length();
    let dir = if len > 0.0 { gap / len } else { Vector::ZERO };
    Some((len - ra - rb, p + dir * ra, q - dir * rb))
}

/// The least clearance over every unjoined pair ([`unjoined_pairs`]) at a configuration: the
/// first pair in that order among equals.
pub fn least_clearance(mech: &Mechanism, hw: &Hardware, cfg: &Configuration) -> Clearance {
    let solids = Solids::new(mech, &hw.sizes(), cfg);
    // `min_by` keeps the first of equal distances.
    unjoined_pairs()
        .into_iter()
        .map(|(a, b)| solids.clearance(a, b))
        .min_by(|x, y| x.distance.total_cmp(&y.distance))
        .expect("there are unjoined pairs")
}

/// The distance between two given bodies at a configuration.
pub fn clearance_between(
    mech: &Mechanism,
    hw: &Hardware,
    cfg: &Configuration,
    a: Body,
    b: Body,
) -> Clearance {
    Solids::new(mech, &hw.sizes(), cfg).clearance(a, b)
}

/// A configuration against the hardware: angles, the least clearance when `min_clearance` is
/// given, and every broken limit.
pub fn check_hardware(mech: &Mechanism, hw: &Hardware, cfg: &Configuration) -> HardwareCheck {
    let angles = [0, 1, 2].map(|i| limb_angles(&cfg.limbs[i]));
    let sin_cos = [0, 1, 2].map(|i| limb_sin_cos(&cfg.limbs[i]));
    let limits = hw.joint_limits();
    // Each joint is decided by its slack, the rule of the design loop, never by comparing the
    // angles: the two would part where rounding decides.
    let mut violations = Vec::new();
    if let Some(max) = hw.u_joint_max_bend {
        for (limb, a) in angles.iter().enumerate() {
            let bends = sin_cos[limb].0;
            for (joint, angle, bend) in [(1, a.u1_bend, bends[0]), (2, a.u2_bend, bends[1])] {
                if limits.bend_slack(bend) < 0.0 {
                    violations.push(Violation::Bend {
                        limb,
                        joint,
                        angle,
                        max,
                    });
                }
            }
        }
    }
    for (limb, a) in angles.iter().enumerate() {
        if limits.elbow_slack(sin_cos[limb].1) < 0.0 {
            violations.push(Violation::Elbow {
                limb,
                angle: a.elbow,
                min: hw.elbow_min,
                max: hw.elbow_max,
            });
        }
    }
    let clearance = hw.min_clearance.map(|_| least_clearance(mech, hw, cfg));
    if let (Some(c), Some(min)) = (clearance, hw.min_clearance) {
        // The least distance decides: the pair nearest is the one that breaks it if any does.
        if !hw.sizes().keeps(mech.rp(), c.distance) {
            violations.push(Violation::Clearance { at: c, min });
        }
    }
    HardwareCheck {
        angles,
        clearance,
        violations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::ik::{inverse_kinematics_at, limb_joint_angles};
    use crate::model::mechanism::Elbow;
    use crate::model::pose::Pose;
    use crate::test_support::{
        arb_regular_case, brute_force_separation, hardware_in_units_of, proptest_config,
        reference_mechanism,
    };
    use proptest::prelude::*;
    use std::f64::consts::PI;

    fn arb_hardware() -> impl Strategy<Value = Hardware> {
        (
            0.0f64..0.15,
            0.0f64..0.25,
            0.0f64..0.3,
            0.0f64..0.3,
            0.0f64..0.2,
        )
            .prop_map(|(rl, rj, tb, tp, margin)| Hardware {
                link_radius: Some(rl),
                joint_radius: Some(rj),
                base_thickness: Some(tb),
                platform_thickness: Some(tp),
                outline_margin: Some(margin),
                min_clearance: Some(0.0),
                ..Hardware::default()
            })
    }

    proptest! {
        #![proptest_config(proptest_config(48))]
        /// Every unjoined pair's distance agrees with the brute-force route to 1e-9 (relative
        /// to rp) on random designs, poses and sizes (sizes in units of rp).
        #[test]
        fn distances_agree_with_brute_force((m, pose) in arb_regular_case(), hw in arb_hardware()) {
            let rp = m.rp();
            // The sizes in units of rp, min_clearance 0.
            let hw = hardware_in_units_of(&hw, rp);
            let cfg = inverse_kinematics_at(&m, &pose).unwrap();
            for (a, b) in unjoined_pairs() {
                let got = clearance_between(&m, &hw, &cfg, a, b);
                let want = brute_force_separation(&m, &hw, &cfg, a, b).max(0.0);
                prop_assert!((got.distance - want).abs() <= 1e-9 * rp,
                    "{a} – {b}: parry {} brute force {want}", got.distance);
                if let (Some(p), Some(q)) = (got.point_a, got.point_b) {
                    let d = (Vector3::from(p) - Vector3::from(q)).norm();
                    prop_assert!((d - got.distance).abs() <= 1e-9 * rp);
                }
            }
            let least = least_clearance(&m, &hw, &cfg);
            let all = unjoined_pairs()
                .into_iter()
                .map(|(a, b)| brute_force_separation(&m, &hw, &cfg, a, b).max(0.0));
            let min = all.fold(f64::INFINITY, f64::min);
            prop_assert!((least.distance - min).abs() <= 1e-9 * rp);
        }

        /// The angles agree with the joint angles of the inverse kinematics (a separate route:
        /// signed angles about w2, CONVENTIONS §3): bends |π/2 − |theta2||, |π/2 − |theta4||, elbow
        /// π − |theta3|.
        #[test]
        fn angles_agree_with_the_joint_angles((m, pose) in arb_regular_case()) {
            let cfg = inverse_kinematics_at(&m, &pose).unwrap();
            for i in 0..3 {
                let a = limb_angles(&cfg.limbs[i]);
                let t = limb_joint_angles(&cfg.rotation, i, &cfg.limbs[i]);
                let bend = |theta: f64| (PI / 2.0 - theta.abs()).abs();
                prop_assert!((a.u1_bend - bend(t[1])).abs() < 1e-12);
                prop_assert!((a.u2_bend - bend(t[3])).abs() < 1e-12);
                prop_assert!((a.elbow - (PI - t[2].abs())).abs() < 1e-12);
            }
        }
    }

    proptest! {
        #![proptest_config(proptest_config(256))]
        /// The design loop's joint slack is `≥ 0` exactly when [`check_hardware`] finds no bend
        /// or elbow violation (random ranges around the pose's own angles).
        #[test]
        fn slack_sign_agrees_with_the_check(
            (m, pose) in arb_regular_case(),
            bend in 0.05f64..1.5,
            lo in 0.0f64..1.6,
            hi in 1.5f64..PI,
        ) {
            let hw = Hardware {
                u_joint_max_bend: Some(bend),
                elbow_min: Some(lo),
                elbow_max: Some(hi),
                ..Hardware::default()
            };
            let cfg = inverse_kinematics_at(&m, &pose).unwrap();
            let slack = joint_slack(&hw.joint_limits(), &cfg);
            let check = check_hardware(&m, &hw, &cfg);
            prop_assert_eq!(slack >= 0.0, check.holds(), "slack {} {:?}", slack, check);
            prop_assert_eq!(joint_slack(&JointLimits::NONE, &cfg), f64::INFINITY);
        }
    }

    /// A limb whose link directions are `d2` and `d3` (any lengths), with joint axes `w1` and
    /// `w5`, three times: only the angles matter to the joint checks.
    fn limb_with(w1: Vector3<f64>, d2: Vector3<f64>, d3: Vector3<f64>) -> Configuration {
        let u1 = -0.7 * w1;
        let j3 = u1 + 1.3 * d2;
        let l = LimbConfiguration {
            w1,
            w2: w1.cross(&d2).normalize(),
            w5: w1,
            u1,
            j3,
            u2: j3 + 0.9 * d3,
            limb_measure: 1.0,
        };
        Configuration {
            rotation: nalgebra::Matrix3::identity(),
            limbs: [l; 3],
        }
    }

    /// A unit vector at angle `a` from the unit `v`, turned towards the unit `p ⊥ v`.
    fn at_angle(v: Vector3<f64>, p: Vector3<f64>, a: f64) -> Vector3<f64> {
        (a.cos() * v + a.sin() * p).normalize()
    }

    proptest! {
        #![proptest_config(proptest_config(2048))]
        /// Near the ends of the angles' ranges (a bend within 1e-7 rad of π/2, an elbow within
        /// 1e-7 of 0 or π), where a difference of sines or cosines cannot tell the angles apart:
        /// with the limit 1e-14 rad or more to either side of the limb's own angle, the joint
        /// slack has the sign of `limit − angle` and [`check_hardware`] agrees with it exactly,
        /// also with the limit at the angle itself and 1 ulp to either side.
        #[test]
        fn the_slack_resolves_angles_at_the_ends_of_their_ranges(
            (theta, psi, spin) in (0.0f64..PI, 0.0f64..2.0 * PI, 0.0f64..2.0 * PI),
            log_gap in -13.0f64..-7.0,
            joint in 0usize..3,
            shift in prop_oneof![
                (-3.0f64..3.0).prop_map(|k| k * 1e-14),
                (-1.0f64..1.0).prop_map(|k| k * 1e-9),
                Just(0.0),
            ],
            ulps in -1i64..=1,
        ) {
            let w1 = Vector3::new(theta.sin() * psi.cos(), theta.sin() * psi.sin(), theta.cos());
            let p = w1.cross(&Vector3::new(spin.cos(), spin.sin(), 0.3)).normalize();
            let gap = 10f64.powf(log_gap);
            // joint 0: the base U joint bent to π/2 − gap (d2 almost along w1); 1: the elbow
            // straight to π − gap (d3 ≈ d2); 2: the elbow folded to gap (d3 ≈ −d2).
            let (cfg, hw_of): (Configuration, fn(f64) -> Hardware) = match joint {
                0 => (
                    limb_with(w1, at_angle(w1, p, gap), at_angle(p, w1, 0.4)),
                    |m| Hardware { u_joint_max_bend: Some(m), ..Hardware::default() },
                ),
                1 => (
                    limb_with(p, w1, at_angle(w1, p, gap)),
                    |m| Hardware { elbow_max: Some(m), ..Hardware::default() },
                ),
                _ => (
                    limb_with(p, w1, at_angle(-w1, p, gap)),
                    |m| Hardware { elbow_min: Some(m), ..Hardware::default() },
                ),
            };
            let a = limb_angles(&cfg.limbs[0]);
            let angle = [a.u1_bend, a.elbow, a.elbow][joint];
            let limit = f64::from_bits((angle + shift).to_bits().wrapping_add_signed(ulps));
            let hw = hw_of(limit);
            let m = reference_mechanism([Elbow::Plus; 3]);
            let slack = joint_slack(&hw.joint_limits(), &cfg);
            let check = check_hardware(&m, &hw, &cfg);
            // One predicate: the check breaks a limit exactly where the slack is negative.
            prop_assert_eq!(slack >= 0.0, check.holds(), "slack {} {:?}", slack, check);
            // Upper limits (bend, elbow_max) hold above the angle, the lower one below it.
            let inside = if joint == 2 { angle - limit } else { limit - angle };
            if inside.abs() >= 1e-14 {
                prop_assert_eq!(slack >= 0.0, inside > 0.0,
                    "angle {} limit {} slack {}", angle, limit, slack);
            }
        }
    }

    /// Each limit is found exactly at its value: just below the pose's angle it is broken, just
    /// above it holds.
    #[test]
    fn a_pose_at_each_joint_limit() {
        let m = reference_mechanism([Elbow::Plus; 3]);
        let cfg = inverse_kinematics_at(&m, &Pose::new(0.3, 0.9, 0.7)).unwrap();
        let a = check_hardware(&m, &Hardware::default(), &cfg).angles;
        let bend = a
            .iter()
            .flat_map(|a| [a.u1_bend, a.u2_bend])
            .fold(0.0, f64::max);
        let eps = 1e-9;
        let with = |h: Hardware| check_hardware(&m, &h, &cfg);
        assert!(with(Hardware {
            u_joint_max_bend: Some(bend + eps),
            ..Hardware::default()
        })
        .holds());
        let broken = with(Hardware {
            u_joint_max_bend: Some(bend - eps),
            ..Hardware::default()
        });
        assert_eq!(broken.violations.len(), 1, "{broken:?}");
        assert!(matches!(broken.violations[0], Violation::Bend { angle, .. } if angle == bend));
        let lo = a.iter().map(|a| a.elbow).fold(PI, f64::min);
        let hi = a.iter().map(|a| a.elbow).fold(0.0, f64::max);
        assert!(with(Hardware {
            elbow_min: Some(lo - eps),
            elbow_max: Some(hi + eps),
            ..Hardware::default()
        })
        .holds());
        let low = with(Hardware {
            elbow_min: Some(lo + eps),
            ..Hardware::default()
        });
        assert!(matches!(low.violations[..], [Violation::Elbow { angle, .. }] if angle == lo));
        let high = with(Hardware {
            elbow_max: Some(hi - eps),
            ..Hardware::default()
        });
        assert!(matches!(high.violations[..], [Violation::Elbow { angle, .. }] if angle == hi));
    }

    /// Thick links collide (the platform U joints of two limbs are rp·√3 apart: links of radius
    /// 0.9 rp overlap there); thin ones keep their clearance and report where.
    #[test]
    fn a_pose_known_to_collide() {
        let m = reference_mechanism([Elbow::Plus; 3]);
        let cfg = inverse_kinematics_at(&m, &Pose::new(0.3, 0.5, 0.9)).unwrap();
        let thick = Hardware {
            link_radius: Some(0.9 * m.rp()),
            min_clearance: Some(0.0),
            ..Hardware::default()
        };
        let c = check_hardware(&m, &thick, &cfg);
        assert_eq!(c.clearance.unwrap().distance, 0.0);
        // Overlapping bodies break a clearance of 0 too.
        assert!(
            matches!(c.violations[..], [Violation::Clearance { at, min: 0.0 }] if at.distance == 0.0),
            "{c:?}"
        );
        let thin = Hardware {
            link_radius: Some(0.01 * m.rp()),
            min_clearance: Some(1e-3 * m.rp()),
            ..Hardware::default()
        };
        let c = check_hardware(&m, &thin, &cfg);
        let least = c.clearance.unwrap();
        assert!(least.distance > 1e-3 * m.rp() && c.holds(), "{c:?}");
        assert!(least.point_a.is_some() && least.point_b.is_some());
        // Asking for more clearance than there is names that pair.
        let strict = Hardware {
            min_clearance: Some(least.distance + 1e-6),
            ..thin
        };
        let c = check_hardware(&m, &strict, &cfg);
        assert!(
            matches!(c.violations[..], [Violation::Clearance { at, .. }] if at.a == least.a && at.b == least.b)
        );
    }

    /// A platform dipping into a thick base (a wide rim tilted below the base's plane) and a
    /// platform whose solid reaches through the base's: overlaps, so every clearance `≥ 0` is
    /// broken, and a clearance of 0 holds only where they are apart (the brute-force route's
    /// separation, independent of parry, says which).
    #[test]
    fn the_platform_inside_the_base_breaks_a_zero_clearance() {
        let m = reference_mechanism([Elbow::Plus; 3]);
        let pose = Pose::new(0.3, 0.9, 0.2);
        let cfg = inverse_kinematics_at(&m, &pose).unwrap();
        let thick = |margin: f64| Hardware {
            base_thickness: Some(10.0),
            platform_thickness: Some(10.0),
            outline_margin: Some(margin),
            min_clearance: Some(0.0),
            ..Hardware::default()
        };
        // The wide rim's case is an overlap (the test below is not vacuous).
        assert!(brute_force_separation(&m, &thick(3.0), &cfg, Body::Platform, Body::Base) < -0.1);
        for margin in [3.0, 0.1] {
            let hw = thick(margin);
            let pb = clearance_between(&m, &hw, &cfg, Body::Platform, Body::Base);
            let brute = brute_force_separation(&m, &hw, &cfg, Body::Platform, Body::Base);
            let c = check_hardware(&m, &hw, &cfg);
            if brute < -1e-6 {
                assert_eq!(pb.distance, 0.0, "margin {margin}: {pb:?}");
                assert!(!c.holds(), "margin {margin}: {c:?}");
            } else {
                assert!(
                    brute > 1e-6 && (pb.distance - brute).abs() < 1e-9,
                    "{brute} {pb:?}"
                );
            }
        }
    }
}
