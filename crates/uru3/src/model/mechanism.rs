//! The kinematic constants of a 3-URU design (CONVENTIONS §1), validated on construction and immutable,
//! with the ranges of its passive joints ([`JointLimits`]; none unless given).
//!
//! Frames: base frame B has its origin at the base centre, XY the base plane and X through the
//! first base U joint. The centre of rotation O lies on B's Z axis at height `h = rb·tan psi`.
//! Every vector this crate returns is expressed in axes parallel to B with origin at O.

use crate::lanes::{Scalar, Simd, V};
use nalgebra::Vector3;
use std::f64::consts::{FRAC_PI_2, PI};

/// Which of the two mirror positions the middle joint J3 of a limb takes (CONVENTIONS §3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Elbow {
    /// `e_i = +1`.
    Plus,
    /// `e_i = −1`.
    Minus,
}

impl Elbow {
    /// `+1.0` or `−1.0`.
    pub fn sign(self) -> f64 {
        match self {
            Elbow::Plus => 1.0,
            Elbow::Minus => -1.0,
        }
    }

    /// From `+1` / `−1`; any other integer is `None`.
    pub fn from_sign(s: i64) -> Option<Self> {
        match s {
            1 => Some(Elbow::Plus),
            -1 => Some(Elbow::Minus),
            _ => None,
        }
    }
}

/// A number as messages show it: as written for moderate magnitudes (`1.7`, `0.0001`), in
/// exponent form beyond (`1e300`, `5e-324`), so that no message is hundreds of digits long.
pub fn shown(x: f64) -> String {
    if x == 0.0 || !x.is_finite() || (1e-5..1e16).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// A constant of the mechanism that failed validation, with the offending value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MechanismError {
    /// A constant is NaN or infinite.
    #[error("{name} = {} is not a finite number", shown(*value))]
    NotFinite {
        /// Constant name as in CONVENTIONS §1.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// A constant lies outside its admissible range.
    #[error("{name} = {} is out of range: it must satisfy {range}", shown(*value))]
    OutOfRange {
        /// Constant name as in CONVENTIONS §1.
        name: &'static str,
        /// The value given.
        value: f64,
        /// The admissible range, in words.
        range: &'static str,
    },
}

/// The ranges of a design's passive joints (the angles' definitions are
/// [`crate::model::hardware`]'s): the largest U-joint bend and the middle joint's included-angle
/// range, radians; `None` is "not limited". Part of the model (as a robot model's joint limits
/// are): every pose outside them is inadmissible for the design search, its bounds and its
/// field, as a pose too near a singularity is. Validated with the rest of `[hardware]`
/// ([`crate::model::hardware::Hardware::validate`]).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct JointLimits {
    /// Largest bend of every U joint (rad, in `(0, π/2)`).
    pub max_bend: Option<f64>,
    /// Least included angle of the middle joint (rad, in `[0, π]`).
    pub elbow_min: Option<f64>,
    /// Largest included angle of the middle joint (rad, in `[0, π]`).
    pub elbow_max: Option<f64>,
}

impl JointLimits {
    /// No joint limited.
    pub const NONE: JointLimits = JointLimits {
        max_bend: None,
        elbow_min: None,
        elbow_max: None,
    };

    /// Whether no joint is limited.
    pub fn is_none(&self) -> bool {
        *self == Self::NONE
    }

    /// The limits as the slack compares them: the sine and cosine of each limit, `None` where
    /// absent ([`SlackConstants`]).
    pub(crate) fn slack_constants(&self) -> SlackConstants {
        let sc = |a: Option<f64>| a.map(|a| [a.sin(), a.cos()]);
        SlackConstants {
            max_bend: sc(self.max_bend),
            elbow_min: sc(self.elbow_min),
            elbow_max: sc(self.elbow_max),
        }
    }

    /// The slack of one U joint (dimensionless; `+∞` when bends are not limited): the
    /// [`angle_slack`] of its bend against `max_bend`, `≥ 0` exactly when the bend is in range.
    /// `bend` is `[sin, cos]` of the bend, `[|w·d|, |w × d|]` for the joint's axis `w` and its
    /// link's unit direction `d`.
    pub fn bend_slack(&self, bend: [f64; 2]) -> f64 {
        one_lane(
            self.slack_constants()
                .bend_in_lanes(bend.map(V::<Scalar>::splat)),
        )
    }

    /// The slack of one middle joint (dimensionless; `+∞` when the elbow is not limited): the
    /// least [`angle_slack`] of `elbow_min` against the elbow and of the elbow against
    /// `elbow_max`, `≥ 0` exactly when the elbow is in range. `elbow` is `[sin, cos]` of the
    /// included angle, `[|d2 × d3|, −d2·d3]`.
    pub fn elbow_slack(&self, elbow: [f64; 2]) -> f64 {
        one_lane(
            self.slack_constants()
                .elbow_in_lanes(elbow.map(V::<Scalar>::splat)),
        )
    }

    /// The joint slack of one limb (dimensionless): the least of [`Self::bend_slack`] of its
    /// two U joints (`bends`, each `[sin, cos]`) and [`Self::elbow_slack`]; `≥ 0` exactly when
    /// every joint of the limb is in its range, `+∞` when nothing is limited. The one home of
    /// the rule: it is `SlackConstants::limb_in_lanes` on one lane, which the batch kernel
    /// runs on its vector lanes (the same code, so the same bits), and the hardware check
    /// decides each joint by it.
    pub fn limb_slack(&self, bends: [[f64; 2]; 2], elbow: [f64; 2]) -> f64 {
        let c = self.slack_constants();
        let elbow = c.elbow_in_lanes(elbow.map(V::<Scalar>::splat));
        one_lane(c.limb_in_lanes(bends.map(|b| b.map(V::splat)), elbow))
    }
}

/// The first lane of a one-lane value.
fn one_lane(v: V<Scalar>) -> f64 {
    v.to_array()[0]
}

/// Whether an angle `a` keeps below a limit `lim`, both in `[0, π]` and given by their sines
/// and cosines, as one number (dimensionless) that is `≥ 0` exactly when `a ≤ lim`: a
/// continuous increasing function of `lim − a`, `sin(lim − a)` where `|lim − a| ≤ π/2`
/// (`sin(lim)cos(a) − cos(lim)sin(a)`) and `±(2 − |sin(lim − a)|)` beyond, with the sign of
/// `cos(a) − cos(lim)` (which is at least 1 in size there, so it cannot be rounded wrong).
/// Accurate to a few ulps of angle at every `a` and `lim`, also near `0`, `π/2` and `π`, where
/// a difference of sines or of cosines of the angles is not (`sin(π/2 − δ)` rounds to 1 for
/// `δ` below about 1.5e-8).
pub fn angle_slack(a: [f64; 2], lim: [f64; 2]) -> f64 {
    one_lane(angle_slack_in_lanes::<Scalar>(
        a.map(V::splat),
        lim.map(V::splat),
    ))
}

/// [`angle_slack`] in SIMD lanes (the batch kernel's).
#[inline(always)]
pub(crate) fn angle_slack_in_lanes<S: Simd>(a: [V<S>; 2], lim: [V<S>; 2]) -> V<S> {
    let ([sa, ca], [sl, cl]) = (a, lim);
    let sin_d = sl * ca - cl * sa;
    let cos_d = cl * ca + sl * sa;
    let beyond = V::splat(2.0) - sin_d.abs();
    let far = cl.le(ca).select(beyond, -beyond);
    V::splat(0.0).le(cos_d).select(sin_d, far)
}

/// A design's joint ranges as the slack uses them: `[sin, cos]` of each limit, `None` where
/// absent ([`JointLimits::slack_constants`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SlackConstants {
    max_bend: Option<[f64; 2]>,
    elbow_min: Option<[f64; 2]>,
    elbow_max: Option<[f64; 2]>,
}

// No closures here (`map_or`, `array::map`): a closure does not take the vector unit's target
// features of the kernel function it is called from, and its lanes' operations would be calls.
impl SlackConstants {
    /// [`JointLimits::bend_slack`] in lanes.
    #[inline(always)]
    pub(crate) fn bend_in_lanes<S: Simd>(&self, bend: [V<S>; 2]) -> V<S> {
        match self.max_bend {
            Some([s, c]) => angle_slack_in_lanes(bend, [V::splat(s), V::splat(c)]),
            None => V::splat(f64::INFINITY),
        }
    }

    /// [`JointLimits::limb_slack`] in lanes, from the `[sin, cos]` of the limb's two U joints
    /// and its middle joint's slack ([`Self::elbow_in_lanes`], which depends on the elbow's
    /// included angle only, so that a caller with both elbows computes it once).
    #[inline(always)]
    pub(crate) fn limb_in_lanes<S: Simd>(&self, bends: [[V<S>; 2]; 2], elbow_slack: V<S>) -> V<S> {
        self.bend_in_lanes(bends[0])
            .min(self.bend_in_lanes(bends[1]))
            .min(elbow_slack)
    }

    /// [`JointLimits::elbow_slack`] in lanes.
    #[inline(always)]
    pub(crate) fn elbow_in_lanes<S: Simd>(&self, elbow: [V<S>; 2]) -> V<S> {
        let low = match self.elbow_min {
            Some([s, c]) => angle_slack_in_lanes([V::splat(s), V::splat(c)], elbow),
            None => V::splat(f64::INFINITY),
        };
        let high = match self.elbow_max {
            Some([s, c]) => angle_slack_in_lanes(elbow, [V::splat(s), V::splat(c)]),
            None => V::splat(f64::INFINITY),
        };
        low.min(high)
    }
}

/// The bodies of a design as its clearance check sees them (the bodies are defined in
/// [`crate::model::hardware`]): the sizes in the design's unit, an absent size zero, and the least
/// distance `min_clearance` every two bodies not joined by a joint keep. Part of the model when
/// `[hardware]` gives `min_clearance` (as [`JointLimits`] are): a pose where two bodies come
/// closer, or touch or overlap, is inadmissible for the design search, its bounds and its field
/// ([`Bodies::keeps`], the one rule).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Bodies {
    /// Radius of the links' capsules.
    pub link_radius: f64,
    /// Radius of the joint housings' balls (inside the capsules unless larger than `link_radius`).
    pub joint_radius: f64,
    /// Height of the base's solid below the base plane.
    pub base_thickness: f64,
    /// Height of the platform's solid beyond the platform plane.
    pub platform_thickness: f64,
    /// Margin added to the radii `rb` and `rp` of the base's and the platform's discs.
    pub outline_margin: f64,
    /// Least distance between two bodies not joined by a joint.
    pub min_clearance: f64,
}

/// The least shortfall of two bodies that touch or overlap, relative to `rp`
/// ([`Bodies::shortfall`]): an intersection falls short by all of `min_clearance` and never by
/// less than this, so that it is inadmissible also at `min_clearance = 0`. Below the accuracy of
/// every distance computed here (1e-9·rp, tested), so it is no claim about a depth.
pub const INTERSECTION_SHORTFALL: f64 = 1e-9;

impl Bodies {
    /// The clearance rule, its one home: two bodies not joined by a joint at distance `d` (length,
    /// `0` where they touch or overlap: the distance of closed solids is zero exactly when they
    /// intersect) keep it when they are disjoint, `d > 0`, and `d ≥ min_clearance`. So any
    /// overlap is inadmissible at every `min_clearance ≥ 0`; a NaN distance is not kept.
    /// `rp` (length) scales [`INTERSECTION_SHORTFALL`] only.
    pub fn keeps(&self, rp: f64, d: f64) -> bool {
        self.shortfall(rp, d) == 0.0
    }

    /// By how much two bodies at distance `d` miss the clearance (length, [`Self::keeps`]
    /// exactly when `0`): `min_clearance − d` where they are disjoint and closer than that (in
    /// `(0, min_clearance)`, growing as they approach: what the design loop's objective needs to
    /// lead a field out of a near miss), and where they touch or overlap (`d ≤ 0`, also a
    /// signed separation's negative values) all of `min_clearance`, at least
    /// `INTERSECTION_SHORTFALL·rp`. Flat inside an overlap: parry's cylinder queries give no exact
    /// penetration depth to agree with, and the objective needs none (any shortfall makes a field
    /// infeasible).
    pub fn shortfall(&self, rp: f64, d: f64) -> f64 {
        let floor = self.intersection_shortfall(rp);
        self.shortfall_in_lanes::<Scalar>(floor, V::splat(d))
            .to_array()[0]
    }

    /// The shortfall of an intersection, `max(min_clearance, INTERSECTION_SHORTFALL·rp)`.
    pub(crate) fn intersection_shortfall(&self, rp: f64) -> f64 {
        self.min_clearance.max(INTERSECTION_SHORTFALL * rp)
    }

    /// [`Self::shortfall`] in SIMD lanes (the batch kernel's), `intersection` from
    /// [`Self::intersection_shortfall`].
    #[inline(always)]
    pub(crate) fn shortfall_in_lanes<S: Simd>(&self, intersection: f64, d: V<S>) -> V<S> {
        let zero = V::splat(0.0);
        let c = V::splat(self.min_clearance);
        d.gt(zero).select((c - d).max(zero), V::splat(intersection))
    }
}

/// The kinematic constants of one 3-URU design (CONVENTIONS §1) and its joint ranges. Lengths in the
/// user's unit, angles in radians. Built only through [`Mechanism::try_new`], so every instance
/// is valid.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Mechanism {
    rp: f64,
    rb: f64,
    psi: f64,
    zeta: f64,
    l2: f64,
    l3: f64,
    elbows: [Elbow; 3],
    /// The passive joints' ranges (none unless given by [`Mechanism::with_joint_limits`]).
    #[serde(skip_serializing_if = "JointLimits::is_none")]
    joint_limits: JointLimits,
    /// The bodies whose clearance every pose keeps (none unless given by
    /// [`Mechanism::with_bodies`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    bodies: Option<Bodies>,
    /// Derived on construction: the joint-1 axes (fixed in B).
    #[serde(skip)]
    w1_axes: [Vector3<f64>; 3],
    /// Derived on construction: the joint-5 axes in the platform frame.
    #[serde(skip)]
    w5_axes: [Vector3<f64>; 3],
    /// Derived: `rb / cos psi`.
    #[serde(skip)]
    rho_b: f64,
    /// Derived: `rp / cos zeta`.
    #[serde(skip)]
    rho_p: f64,
}

/// How far `psi` stays from 0 and π/2 and `zeta` from ±π/2 (rad), so that `tan psi`,
/// `1/cos psi` and `1/cos zeta` stay below about `1e9`.
pub const ANGLE_GUARD: f64 = 1e-9;

/// Angle `lambda_i = 2π(i−1)/3` of limb `i` (0-based here: `2π·i/3`) on base and platform.
pub fn limb_angle(limb: usize) -> f64 {
    2.0 * PI * limb as f64 / 3.0
}

/// Every length (`rp`, `rb`, `l2`, `l3`, in the design's unit) lies in
/// `[MIN_LENGTH, MAX_LENGTH]`: far enough inside the range of `f64` that the squares, products
/// and quotients of the kinematics and of the error model (lengths up to the fourth power and
/// divided by `rp`) neither overflow nor lose their digits to underflow.
pub const MIN_LENGTH: f64 = 1e-6;
/// See [`MIN_LENGTH`].
pub const MAX_LENGTH: f64 = 1e6;
/// The index is scale-free (CONVENTIONS §1: results are divided by `rp`), so only the ratios `rb/rp`,
/// `l2/rp`, `l3/rp` shape it; each lies in `[MIN_RATIO, MAX_RATIO]`, so that no length is lost
/// beside another in a sum (a ratio of `1e300` makes the batch kernel and the one-pose path
/// disagree).
pub const MIN_RATIO: f64 = 1e-3;
/// See [`MIN_RATIO`].
pub const MAX_RATIO: f64 = 1e3;

impl Mechanism {
    /// Validate and build: `rp > 0`, `rb > 0`, `0 < psi < π/2`, `|zeta| < π/2`, `l2, l3 > 0`,
    /// all finite; lengths in `[MIN_LENGTH, MAX_LENGTH]` and `rb/rp`, `l2/rp`,
    /// `l3/rp` in `[MIN_RATIO, MAX_RATIO]` (so that every path computes the same finite
    /// numbers). The angle checks are strict, so a
    /// subnormal `psi` (e.g. `5e-324`) passes as `> 0`; `psi` must also keep `tan psi` and
    /// `1/cos psi` representable, which `[1e-9, π/2 − 1e-9]` does.
    ///
    /// ```
    /// use uru3::model::mechanism::{Elbow, Mechanism};
    /// let m = Mechanism::try_new(1.0, 0.8, 55f64.to_radians(), 0.1, 1.2, 1.3, [Elbow::Plus; 3]).unwrap();
    /// approx::assert_relative_eq!(m.center_height(), 0.8 * 55f64.to_radians().tan());
    /// assert!(Mechanism::try_new(1.0, -0.8, 0.9, 0.1, 1.2, 1.3, [Elbow::Plus; 3]).is_err());
    /// ```
    pub fn try_new(
        rp: f64,
        rb: f64,
        psi: f64,
        zeta: f64,
        l2: f64,
        l3: f64,
        elbows: [Elbow; 3],
    ) -> Result<Self, MechanismError> {
        let finite = |name, value: f64| {
            if value.is_finite() {
                Ok(())
            } else {
                Err(MechanismError::NotFinite { name, value })
            }
        };
        let check = |name, value: f64, ok: bool, range| {
            finite(name, value)?;
            if ok {
                Ok(())
            } else {
                Err(MechanismError::OutOfRange { name, value, range })
            }
        };
        let length = |v: f64| (MIN_LENGTH..=MAX_LENGTH).contains(&v);
        let ratio = |v: f64| (MIN_RATIO..=MAX_RATIO).contains(&(v / rp));
        const LENGTH: &str = "1e-6 <= length <= 1e6 (design unit)";
        check("rp", rp, rp > 0.0, "rp > 0")?;
        check("rp", rp, length(rp), LENGTH)?;
        check("rb", rb, rb > 0.0, "rb > 0")?;
        check("rb", rb, length(rb), LENGTH)?;
        check("rb", rb, ratio(rb), "1e-3 <= rb/rp <= 1e3")?;
        check("psi", psi, psi > 0.0 && psi < FRAC_PI_2, "0 < psi < pi/2")?;
        check(
            "psi",
            psi,
            (ANGLE_GUARD..=FRAC_PI_2 - ANGLE_GUARD).contains(&psi),
            "1e-9 <= psi <= pi/2 - 1e-9",
        )?;
        check("zeta", zeta, zeta.abs() < FRAC_PI_2, "|zeta| < pi/2")?;
        check(
            "zeta",
            zeta,
            zeta.abs() <= FRAC_PI_2 - ANGLE_GUARD,
            "|zeta| <= pi/2 - 1e-9",
        )?;
        check("l2", l2, l2 > 0.0, "l2 > 0")?;
        check("l2", l2, length(l2), LENGTH)?;
        check("l2", l2, ratio(l2), "1e-3 <= l2/rp <= 1e3")?;
        check("l3", l3, l3 > 0.0, "l3 > 0")?;
        check("l3", l3, length(l3), LENGTH)?;
        check("l3", l3, ratio(l3), "1e-3 <= l3/rp <= 1e3")?;
        let (sp, cp) = psi.sin_cos();
        let (sz, cz) = zeta.sin_cos();
        let at = |limb: usize| limb_angle(limb).sin_cos();
        let w1_axes = [0, 1, 2].map(|i| {
            let (sl, cl) = at(i);
            Vector3::new(-cp * cl, -cp * sl, sp)
        });
        let w5_axes = [0, 1, 2].map(|i| {
            let (sl, cl) = at(i);
            Vector3::new(cz * cl, cz * sl, sz)
        });
        Ok(Self {
            rp,
            rb,
            psi,
            zeta,
            l2,
            l3,
            elbows,
            joint_limits: JointLimits::NONE,
            bodies: None,
            w1_axes,
            w5_axes,
            rho_b: rb / cp,
            rho_p: rp / cz,
        })
    }

    /// The design of the reference values (CONVENTIONS §6): `rp = 1, rb = 0.8, psi = 55°, zeta = 0.1,
    /// l2 = 1.2, l3 = 1.3`, with the given elbows (benchmarks, examples and tests use it).
    pub fn spec_reference(elbows: [Elbow; 3]) -> Self {
        Self::try_new(1.0, 0.8, 55f64.to_radians(), 0.1, 1.2, 1.3, elbows)
            .expect("the design of CONVENTIONS §6 is valid")
    }

    /// Platform radius `rp`.
    pub fn rp(&self) -> f64 {
        self.rp
    }
    /// Base radius `rb`.
    pub fn rb(&self) -> f64 {
        self.rb
    }
    /// Elevation `psi` of the joint-1 axes above the base plane, rad.
    pub fn psi(&self) -> f64 {
        self.psi
    }
    /// Elevation `zeta` of the joint-5 axes above the platform plane, rad.
    pub fn zeta(&self) -> f64 {
        self.zeta
    }
    /// Length `l2 = |J3 − U1|`.
    pub fn l2(&self) -> f64 {
        self.l2
    }
    /// Length `l3 = |U2 − J3|`.
    pub fn l3(&self) -> f64 {
        self.l3
    }
    /// The elbows of limbs 1–3.
    pub fn elbows(&self) -> [Elbow; 3] {
        self.elbows
    }

    /// The same design with other elbows.
    pub fn with_elbows(&self, elbows: [Elbow; 3]) -> Self {
        Self { elbows, ..*self }
    }

    /// The same design with these joint ranges (validated by the caller, as `[hardware]` is).
    pub fn with_joint_limits(&self, joint_limits: JointLimits) -> Self {
        Self {
            joint_limits,
            ..*self
        }
    }

    /// The passive joints' ranges.
    pub fn joint_limits(&self) -> JointLimits {
        self.joint_limits
    }

    /// Whether any passive joint is limited (then every analysis computes the joint slack).
    pub fn limits_joints(&self) -> bool {
        !self.joint_limits.is_none()
    }

    /// The same design with these bodies kept clear (`None`: no clearance checked; validated by
    /// the caller, as `[hardware]` is).
    pub fn with_bodies(&self, bodies: Option<Bodies>) -> Self {
        Self { bodies, ..*self }
    }

    /// The bodies whose clearance every pose keeps (`None`: not checked).
    pub fn bodies(&self) -> Option<Bodies> {
        self.bodies
    }

    /// Whether the design limits a joint or keeps a clearance: the hardware the design loop
    /// checks at every pose.
    pub fn limits_hardware(&self) -> bool {
        self.limits_joints() || self.bodies.is_some()
    }

    /// `rhoB = rb / cos psi`: distance from O to each base U joint (CONVENTIONS §1).
    pub fn rho_b(&self) -> f64 {
        self.rho_b
    }

    /// `rhoP = rp / cos zeta`: distance from O to each platform U joint (CONVENTIONS §1).
    pub fn rho_p(&self) -> f64 {
        self.rho_p
    }

    /// Height of O above the base plane, `h = rb·tan psi` (CONVENTIONS §1).
    pub fn center_height(&self) -> f64 {
        self.rb * self.psi.tan()
    }

    /// Height of the platform centre above the base plane at the home orientation,
    /// `h + rp·tan zeta` (CONVENTIONS §5, design flow step 3).
    pub fn platform_center_height(&self) -> f64 {
        self.center_height() + self.rp * self.zeta.tan()
    }

    /// Position of O in the base frame B: `(0, 0, h)`.
    pub fn center_in_base(&self) -> Vector3<f64> {
        Vector3::new(0.0, 0.0, self.center_height())
    }

    /// Position of O in the platform frame P: `(0, 0, −rp·tan zeta)` (CONVENTIONS §1).
    pub fn center_in_platform(&self) -> Vector3<f64> {
        Vector3::new(0.0, 0.0, -self.rp * self.zeta.tan())
    }

    /// Unit axis of joint 1 of limb `limb` (0-based), fixed in B:
    /// `w1 = (−cos psi cos λ, −cos psi sin λ, sin psi)` (CONVENTIONS §1).
    pub fn w1(&self, limb: usize) -> Vector3<f64> {
        self.w1_axes[limb]
    }

    /// Centre of the base U joint of limb `limb`, relative to O: `U1 = −rhoB·w1` (CONVENTIONS §1).
    pub fn u1(&self, limb: usize) -> Vector3<f64> {
        -self.rho_b() * self.w1(limb)
    }

    /// Unit axis of joint 5 of limb `limb` in the platform frame:
    /// `(cos zeta cos λ, cos zeta sin λ, sin zeta)`; in B it is `R` times this (CONVENTIONS §1).
    pub fn w5_platform(&self, limb: usize) -> Vector3<f64> {
        self.w5_axes[limb]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn reference() -> Mechanism {
        Mechanism::spec_reference([Elbow::Plus; 3])
    }

    #[test]
    fn base_joints_lie_in_the_base_plane_at_radius_rb() {
        let m = reference();
        for i in 0..3 {
            let u1_in_base = m.u1(i) + m.center_in_base();
            assert_relative_eq!(u1_in_base.z, 0.0, epsilon = 1e-15);
            assert_relative_eq!(u1_in_base.xy().norm(), 0.8, epsilon = 1e-15);
        }
        // X through the first base joint.
        assert!(m.u1(0).x > 0.0 && m.u1(0).y.abs() < 1e-15);
    }

    #[test]
    fn platform_joints_at_radius_rp_in_the_platform_plane() {
        let m = reference();
        for i in 0..3 {
            let u2 = m.rho_p() * m.w5_platform(i) + m.center_in_platform();
            assert_relative_eq!(u2.z, 0.0, epsilon = 1e-15);
            assert_relative_eq!(u2.xy().norm(), 1.0, epsilon = 1e-15);
        }
    }

    #[test]
    fn validation_names_the_constant() {
        let e = Mechanism::try_new(1.0, 0.8, 1.6, 0.1, 1.2, 1.3, [Elbow::Plus; 3]).unwrap_err();
        assert!(matches!(e, MechanismError::OutOfRange { name: "psi", .. }));
        let e =
            Mechanism::try_new(f64::NAN, 0.8, 0.9, 0.1, 1.2, 1.3, [Elbow::Plus; 3]).unwrap_err();
        assert!(matches!(e, MechanismError::NotFinite { name: "rp", .. }));
        let e = Mechanism::try_new(1.0, 0.8, 0.9, -1.6, 1.2, 1.3, [Elbow::Plus; 3]).unwrap_err();
        assert!(e.to_string().contains("zeta"));
        assert!(Mechanism::try_new(1.0, 0.8, 0.9, 0.1, 0.0, 1.3, [Elbow::Plus; 3]).is_err());
        assert!(Mechanism::try_new(1.0, 0.8, 0.9, 0.1, 1.0, -1.0, [Elbow::Plus; 3]).is_err());
    }

    /// Scales whose arithmetic overflows or underflows, and ratios that lose a
    /// length beside another, are refused by name; the extremes of the valid range are built.
    #[test]
    fn lengths_and_ratios_are_bounded() {
        let p = [Elbow::Plus; 3];
        let name = |e: MechanismError| match e {
            MechanismError::OutOfRange { name, .. } | MechanismError::NotFinite { name, .. } => {
                name
            }
        };
        let s = 1e300;
        let e = Mechanism::try_new(s, 0.8 * s, 0.9, 0.1, 1.2 * s, 1.3 * s, p).unwrap_err();
        assert_eq!(name(e), "rp");
        let e = Mechanism::try_new(1e-300, 0.8, 0.9, 0.1, 1.2, 1.3, p).unwrap_err();
        assert_eq!(name(e.clone()), "rp");
        assert!(e.to_string().contains("1e-6 <= length <= 1e6"), "{e}");
        let e = Mechanism::try_new(1e-6, 0.8, 0.9, 0.1, 1.2, 1.3, p).unwrap_err();
        assert_eq!(name(e.clone()), "rb");
        assert!(e.to_string().contains("rb/rp"), "{e}");
        let e = Mechanism::try_new(1.0, 0.8, 0.9, 0.1, 1.2, 1e-4, p).unwrap_err();
        assert_eq!(name(e), "l3");
        let e = Mechanism::try_new(1.0, 0.8, 5e-324, 0.1, 1.2, 1.3, p).unwrap_err();
        assert_eq!(name(e), "psi");
        let e = Mechanism::try_new(1.0, 0.8, 0.9, FRAC_PI_2 - 1e-12, 1.2, 1.3, p).unwrap_err();
        assert_eq!(name(e), "zeta");
        for s in [1.25e-6, 7e5] {
            Mechanism::try_new(s, 0.8 * s, 0.9, 0.1, 1.2 * s, 1.3 * s, p).unwrap();
        }
        Mechanism::try_new(1e3, 1.0, 0.9, 0.1, 1e6, 1.0, p).unwrap();
    }

    /// The reported case: a bend limit 9.7e-14 rad below π/2, whose sine is 1.0, and a U joint
    /// bent to π/2 − 1e-11 whose computed sine rounds up to 1 + 2⁻⁵²: in range, with the slack
    /// of the angles' difference (the difference of the sines was −2.2e-16). A bend nearer π/2
    /// than the limit is out of range.
    #[test]
    // The limit is this near π/2 on purpose.
    #[allow(clippy::approx_constant)]
    fn a_bend_limit_next_to_a_right_angle() {
        let limits = JointLimits {
            max_bend: Some(1.5707963267948),
            ..JointLimits::NONE
        };
        let slack = limits.bend_slack([1.0 + f64::EPSILON, 1e-11]);
        // sin(max − bend) = sin(1e-11 − (π/2 − max)); π/2 is FRAC_PI_2 + 6.123e-17 (its next
        // binary digits).
        let want =
            1e-11 - ((std::f64::consts::FRAC_PI_2 - 1.5707963267948) + 6.123233995736766e-17);
        assert!((slack - want).abs() < 1e-24, "{slack} vs {want}");
        assert!(limits.bend_slack([1.0, 1e-14]) < 0.0);
        assert_eq!(JointLimits::NONE.bend_slack([1.0, 0.0]), f64::INFINITY);
    }

    use proptest::prelude::*;

    proptest! {
        #![proptest_config(crate::test_support::proptest_config(4096))]
        /// [`angle_slack`] has the sign of `lim − a` for every two angles of `[0, π]` at least
        /// 1e-14 rad apart (near the ends, at π/2, and far apart, where it changes form), and
        /// a size within 1e-15 of `sin(lim − a)` where `|lim − a| ≤ π/2`.
        #[test]
        fn angle_slack_has_the_sign_of_the_difference(
            a in prop_oneof![
                0.0f64..std::f64::consts::PI,
                (0.0f64..1e-6),
                (0.0f64..1e-6).prop_map(|x| std::f64::consts::PI - x),
                (-1e-6f64..1e-6).prop_map(|x| std::f64::consts::FRAC_PI_2 + x),
            ],
            d in prop_oneof![
                -std::f64::consts::PI..std::f64::consts::PI,
                (-1e-9f64..1e-9),
                (-1e-12f64..1e-12),
            ],
        ) {
            let lim = (a + d).clamp(0.0, std::f64::consts::PI);
            let gap = lim - a;
            let slack = angle_slack([a.sin(), a.cos()], [lim.sin(), lim.cos()]);
            if gap.abs() >= 1e-14 {
                prop_assert_eq!(slack >= 0.0, gap > 0.0, "a {} lim {} slack {}", a, lim, slack);
            }
            if gap.abs() <= std::f64::consts::FRAC_PI_2 - 1e-9 {
                prop_assert!((slack - gap.sin()).abs() <= 1e-15, "{} vs {}", slack, gap.sin());
            }
        }
    }
}
