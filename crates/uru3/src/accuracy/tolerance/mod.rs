//! Tolerance analysis with the full geometric error model: every geometric parameter of every
//! limb, the first-order (paper-style) worst case over the tolerance box, the exact error by loop
//! re-closure, Monte Carlo, and the error budget.
//!
//! ## The parameters
//!
//! Each limb is the serial chain of [`crate::accuracy::exact`]: base, joint 1 (actuated, locked), joints
//! 2–5, platform, with **slots** 0..=5 between them. Every geometric parameter of a limb is an
//! error element in one slot: a unit twist `ξ` at the nominal configuration (about O, base axes)
//! displaced by the parameter's error `δ`, i.e. the factor `exp([ξ] δ)` in the limb's product of
//! exponentials. That is exact, not a linearisation: the link-length element, for instance, is a
//! translation along the link fixed to the link, so it *is* `l2 + δ`. The 23 parameters per limb
//! ([`ParameterKind`]) are:
//!
//! | slot | parameter | element (nominal, about O) | class |
//! | --- | --- | --- | --- |
//! | 0 | `base_radius` | translation along the radial `r = (cos λ, sin λ, 0)` | `placement_radius` |
//! | 0 | `base_angle` | rotation about the base Z axis (through the base centre and O): `λ + δ` | `placement_angle` |
//! | 0 | `base_height` | translation along `z` | `placement_height` |
//! | 0 | `joint1.elevation` | rotation about `w1 × ∂w1/∂psi` through U1: `psi + δ`, U1 kept | `axis_direction` |
//! | 0 | `joint1.azimuth` | rotation about `w1 × t` through U1, `t = (−sin λ, cos λ, 0)`: `w1` turns toward `t` | `axis_direction` |
//! | 1 | `joint1.zero` | rotation about `w1` through U1: the actuator's zero | `actuator_zero` |
//! | 1 | `joint12.angle` | rotation about `w1 × w2` through U1 (paper source 1) | `angle` |
//! | 1 | `joint12.offset` | translation along the common normal `w1 × w2` | `offset` |
//! | 2 | `joint23.twist` | rotation about `d2 = (J3 − U1)/l2` through U1 (paper source 2) | `angle` |
//! | 2 | `joint23.tilt` | rotation about `w2 × d2` through J3 (Hayati's β: axis 3 tilts toward `d2` in the plane of axes 2 and 3) | `angle` |
//! | 2 | `joint23.offset` | translation along `w2`: joint 3 axially offset from joint 2 | `offset` |
//! | 2 | `link2.length` | translation along `d2`: `l2 + δ` | `length` |
//! | 3 | `joint34.twist` | rotation about `d3 = (U2 − J3)/l3` through J3 (paper source 3) | `angle` |
//! | 3 | `joint34.tilt` | rotation about `w2 × d3` through U2 (Hayati's β) | `angle` |
//! | 3 | `joint34.offset` | translation along `w2` | `offset` |
//! | 3 | `link3.length` | translation along `d3`: `l3 + δ` | `length` |
//! | 4 | `joint45.angle` | rotation about `w4 × w5` through U2 (paper source 4) | `angle` |
//! | 4 | `joint45.offset` | translation along the common normal `w4 × w5` | `offset` |
//! | 5 | `platform_radius` | platform bracket moved along `R r` | `placement_radius` |
//! | 5 | `platform_angle` | bracket turned about the platform's Z axis (through O) | `placement_angle` |
//! | 5 | `platform_height` | bracket moved along `R z` | `placement_height` |
//! | 5 | `joint5.elevation` | bracket turned about `w5 × ∂w5/∂zeta` through U2: `zeta + δ` | `axis_direction` |
//! | 5 | `joint5.azimuth` | bracket turned about `w5 × R t` through U2 | `axis_direction` |
//!
//! Base-side elements displace the base bracket of the limb: `exp([ξ] δ)` in front of the chain.
//! A platform-side error `δ` displaces the platform bracket by `exp([ξ_b] δ)` relative to the
//! platform, so the platform is the chain's end times `exp(−[ξ_b] δ)`: the slot-5 elements carry
//! `−ξ_b`. Positive values are outward (radius), counter-clockwise about Z (angle), upward
//! (height), toward larger psi / zeta (elevation). Elements in one slot are applied in the order
//! of the table, which matters only at second order.
//!
//! This set is complete: per limb a chain of five revolute joints with the actuator locked has
//! `4·5 + 6 − 4 = 22` independent small geometric errors (Everhart's `4R + 6`, less the zeros of
//! the four passive joints, which the loop closure absorbs). The table has 23: `joint23.offset`
//! and `joint34.offset` are the same motion to every order (a translation along `w2` commutes
//! with joints 2–4), kept apart because they are two dimensions on two drawings. A rotation
//! about `w5` at the platform, or a translation along `w2` in slot 1 or 4, repeats a joint or one
//! of these and is left out.
//!
//! ## First order, worst case and normalisation
//!
//! To first order an element acts only through its twist: with the actuators locked,
//! `ΔX = [Δω; Δp] = Σ_j S_j δ_j`, `S = Jx⁻¹ Jq` for the twists (eq. 9,
//! [`crate::accuracy::error_model::twist_sensitivity`]); `Δp` is the displacement of the platform point at
//! O. The **first-order worst case** over the box `|δ_j| ≤ tol_j` is the zonotope support
//! `max |Σ_j ST_j δ_j|` ([`crate::accuracy::error_model::worst_case_norm`] of the columns `ST_j·tol_j`),
//! the same definition as the paper's ΔEmax (eq. 11) with each parameter at its own tolerance.
//! Every number reported here is **normalised like the index**: divided by `rp·Δθ̄`, with Δθ̄
//! the `angle` tolerance, so it compares directly with the paper's index. The paper's index
//! (`paper_index`) is this worst case over the four paper sources alone at Δθ̄; the
//! `linear_worst_case` of the full parameter set is larger whenever any other parameter has a
//! first-order effect on O.
//!
//! The **budget** ranks the parameters by their first-order effect on O at their tolerance,
//! `|ST_j|·tol_j/(rp·Δθ̄)`.
//!
//! ## Monte Carlo
//!
//! Each sample draws every parameter independently — uniform over `[−tol, tol]`, or normal with
//! `σ = tol/3` (untruncated: 99.73 % of draws inside the box), the usual process-capability
//! reading of a ± tolerance — re-closes the loops exactly ([`crate::accuracy::exact::exact_displacement_slots`]) and
//! records `|Δp|/(rp·Δθ̄)`. Sample `k` uses its own ChaCha8 stream (`seed`, stream `k`), so the
//! results do not depend on the number of threads. Percentiles use the nearest-rank rule: the
//! p-th percentile of n values is the `⌈p·n/100⌉`-th smallest.

mod closure;
mod first_order;
mod monte_carlo;
mod parameters;

pub use closure::{reclose, ClosureError};
pub use first_order::BudgetEntry;
pub use monte_carlo::{
    nearest_rank, Distribution, MonteCarlo, MonteCarloOptions, DEFAULT_SAMPLES, DEFAULT_SEED,
    MAX_SAMPLES,
};
pub use parameters::{Parameter, ParameterKind};

use crate::accuracy::error_model::{error_index, twist_sensitivity, ErrorModelError};
use crate::kinematics::ik::{inverse_kinematics_at, Configuration, IkError};
use crate::kinematics::singularity::singularity_measures;
#[cfg(test)]
use crate::model::mechanism::Elbow;
use crate::model::mechanism::Mechanism;
use crate::model::outcome::Status;
use crate::model::pose::Pose;
use crate::model::screw::Twist;
use crate::model::tolerances::{Tolerance, ToleranceClass};
#[cfg(test)]
use crate::test_support::reference_mechanism;
use nalgebra::DMatrix;

/// Why a pose cannot be analysed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ToleranceError {
    /// Inverse kinematics failed (unreachable or limb-singular).
    #[error(transparent)]
    Ik(#[from] IkError),
    /// `Jx` is singular: no first-order model.
    #[error(transparent)]
    Model(#[from] ErrorModelError),
}

impl ToleranceError {
    /// The status this error reports.
    pub fn status(&self) -> Status {
        match self {
            ToleranceError::Ik(IkError::LimbSingular { .. }) | ToleranceError::Model(_) => {
                Status::Singular
            }
            ToleranceError::Ik(_) => Status::Unreachable,
        }
    }
}

/// The full model at one pose: parameters, tolerances and first-order sensitivities.
#[derive(Debug, Clone)]
pub struct ToleranceModel {
    mech: Mechanism,
    cfg: Configuration,
    angle: f64,
    paper_index: f64,
    parameters: Vec<Parameter>,
    /// `S` (6×N): rows `[Δω; Δp]` per unit of each parameter.
    sensitivity: DMatrix<f64>,
}

impl ToleranceModel {
    /// Inverse kinematics at `pose`, the 69 parameters with their tolerances, and `S`.
    pub fn new(
        mech: &Mechanism,
        pose: &Pose,
        tolerance: &Tolerance,
    ) -> Result<Self, ToleranceError> {
        let cfg = inverse_kinematics_at(mech, pose)?;
        let parameters: Vec<Parameter> = (0..3)
            .flat_map(|limb| {
                let cfg = &cfg;
                ParameterKind::ALL.iter().map(move |&kind| Parameter {
                    limb,
                    kind,
                    twist: kind.twist(mech, cfg, limb),
                    tolerance: tolerance.class(kind.class(), mech.rp()),
                })
            })
            .collect();
        let twists: Vec<(usize, Twist)> = parameters.iter().map(|p| (p.limb, p.twist)).collect();
        let sensitivity = twist_sensitivity(&cfg, &twists)?;
        let paper_index = error_index(mech, &cfg)?.total;
        Ok(Self {
            mech: *mech,
            cfg,
            angle: tolerance.angle,
            paper_index,
            parameters,
            sensitivity,
        })
    }

    /// The parameters, limb-major in [`ParameterKind::ALL`] order.
    pub fn parameters(&self) -> &[Parameter] {
        &self.parameters
    }

    /// The nominal configuration.
    pub fn configuration(&self) -> &Configuration {
        &self.cfg
    }

    /// `S` (6×N): column j is `[Δω; Δp]` per unit error of parameter j, to first order.
    pub fn sensitivity(&self) -> &DMatrix<f64> {
        &self.sensitivity
    }

    /// The normaliser `rp·Δθ̄` (length unit).
    pub fn scale(&self) -> f64 {
        self.mech.rp() * self.angle
    }
}

/// Everything `uru3 tolerance` reports for one pose; numbers that cannot be computed are `None`
/// with a status and a reason, never NaN. All errors of O normalised by `rp·Δθ̄`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ToleranceReport {
    /// The pose (rad).
    pub pose: Pose,
    /// ok / unreachable / singular.
    pub status: Status,
    /// Why a number is missing, on one line.
    pub reason: Option<String>,
    /// Number of parameters of the full model (69).
    pub parameters: usize,
    /// The paper's index: first-order worst case of the four paper sources at Δθ̄.
    pub paper_index: Option<f64>,
    /// First-order worst case over the box of all parameters.
    pub linear_worst_case: Option<f64>,
    /// `paper_index / linear_worst_case`: how much of the full worst case the paper's four
    /// sources make.
    pub paper_share: Option<f64>,
    /// Exact `|Δp|` at the parameter errors of the first-order worst case (the larger of the two
    /// opposite vertices).
    pub exact_worst_case: Option<f64>,
    /// `exact_worst_case / linear_worst_case`.
    pub exact_over_linear: Option<f64>,
    /// The same ratio for the four paper sources alone (their exact worst case over
    /// `paper_index`).
    pub paper_exact_over_linear: Option<f64>,
    /// Monte Carlo samples drawn.
    pub mc_samples: usize,
    /// Samples whose loops did not close (left out of the statistics).
    pub mc_failed: Option<usize>,
    /// Largest exact `|Δp|` over the samples.
    pub mc_max: Option<f64>,
    /// Its 99th percentile (nearest rank).
    pub mc_p99: Option<f64>,
    /// Its 95th percentile (nearest rank).
    pub mc_p95: Option<f64>,
    /// Its mean.
    pub mc_mean: Option<f64>,
    /// Its root mean square.
    pub mc_rms: Option<f64>,
    /// Largest `|Δp_exact − Δp_linear|` over the samples.
    pub mc_max_remainder: Option<f64>,
    /// Distribution of the samples.
    pub distribution: Distribution,
    /// Seed of the samples.
    pub seed: u64,
    /// First-order worst case of each tolerance class alone.
    pub by_class: Option<Vec<ClassWorstCase>>,
    /// Every parameter's first-order effect on O at its tolerance, largest first.
    pub budget: Option<Vec<BudgetEntry>>,
}

/// The first-order worst case with only one class's parameters present.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ClassWorstCase {
    /// The class.
    pub class: ToleranceClass,
    /// Its tolerance (rad or length unit).
    pub tolerance: f64,
    /// Worst case over its box, normalised by `rp·Δθ̄`.
    pub linear_worst_case: f64,
}

/// Why the first-order model cannot be trusted at a pose whose largest first-order worst case
/// is `index` (normalised by `rp·Δθ̄`) at the angle tolerance `angle` (Δθ̄, rad), if it cannot:
/// a number that is not finite, or `index·Δθ̄ ≥ 1`. The linearisation's remainder relative to
/// what it reports grows as `index·Δθ̄` (the second derivative of the loop closure carries
/// `Jx⁻¹` twice, the first once): at 1 the neglected second-order terms are as large as the
/// first-order worst case, which then moves O by `rp` or more, and nothing it reports (nor the
/// exact re-closure near the nominal assembly it starts from) describes the mechanism. Near a
/// singularity `index` grows as `1/|det Q|` or `1/|det M|`, so this is where a pose that
/// `eval` still computes (`|det| ≥ 1e-10`) stops having a tolerance analysis.
pub fn first_order_breaks(index: f64, angle: f64) -> Option<String> {
    if !index.is_finite() {
        return Some(
            "not computable in floating point: the first-order worst case is not finite".into(),
        );
    }
    let moved = index * angle;
    (moved >= 1.0).then(|| {
        format!(
            "not computable at these tolerances: the first-order worst case moves O by {moved:.3e}·rp (index {index:.3e} × Δθ̄ {angle:.0e}), as much as the terms the first-order model neglects"
        )
    })
}

/// Analyse one pose: first-order worst case, exact error at its vertex, Monte Carlo, budget.
pub fn analyse_pose(
    mech: &Mechanism,
    tolerance: &Tolerance,
    pose: &Pose,
    opts: &MonteCarloOptions,
) -> ToleranceReport {
    let mut out = ToleranceReport {
        pose: *pose,
        status: Status::Ok,
        reason: None,
        parameters: 3 * ParameterKind::ALL.len(),
        paper_index: None,
        linear_worst_case: None,
        paper_share: None,
        exact_worst_case: None,
        exact_over_linear: None,
        paper_exact_over_linear: None,
        mc_samples: opts.samples,
        mc_failed: None,
        mc_max: None,
        mc_p99: None,
        mc_p95: None,
        mc_mean: None,
        mc_rms: None,
        mc_max_remainder: None,
        distribution: opts.distribution,
        seed: opts.seed,
        by_class: None,
        budget: None,
    };
    let model = match ToleranceModel::new(mech, pose, tolerance) {
        Ok(m) => m,
        Err(e) => {
            out.status = e.status();
            out.reason = Some(e.to_string());
            return out;
        }
    };
    let linear = model.linear_worst_case();
    let paper = model.paper_index();
    if let Some(why) = first_order_breaks(linear.max(paper), tolerance.angle) {
        out.status = Status::Singular;
        let s = singularity_measures(&model.cfg);
        out.reason = Some(format!(
            "{why}; det Q = {:.3e}, det M = {:.3e}",
            s.det_q, s.det_m
        ));
        return out;
    }
    out.paper_index = Some(paper);
    out.linear_worst_case = Some(linear);
    out.paper_share = (linear > 0.0).then(|| paper / linear);
    out.by_class = Some(
        ToleranceClass::ALL
            .iter()
            .map(|&class| ClassWorstCase {
                class,
                tolerance: tolerance.class(class, mech.rp()),
                linear_worst_case: model.linear_worst_case_of(|p| p.kind.class() == class),
            })
            .collect(),
    );
    out.budget = Some(model.budget());
    let mut reasons = Vec::new();
    match model.exact_worst_case_of(|_| true) {
        Ok(e) => {
            out.exact_worst_case = Some(e);
            out.exact_over_linear = (linear > 0.0).then(|| e / linear);
        }
        Err(e) => reasons.push(format!("exact re-closure at the worst-case errors: {e}")),
    }
    match model.exact_worst_case_of(|p| p.kind.paper_source().is_some()) {
        Ok(e) => out.paper_exact_over_linear = (paper > 0.0).then(|| e / paper),
        Err(e) => reasons.push(format!(
            "exact re-closure at the paper sources' worst-case errors: {e}"
        )),
    }
    match model.monte_carlo(opts) {
        Some(mc) => {
            out.mc_failed = Some(mc.failed);
            out.mc_max = Some(mc.max);
            out.mc_p99 = Some(mc.p99);
            out.mc_p95 = Some(mc.p95);
            out.mc_mean = Some(mc.mean);
            out.mc_rms = Some(mc.rms);
            out.mc_max_remainder = Some(mc.max_remainder);
        }
        None => reasons.push(format!(
            "no Monte Carlo sample of {} re-closed its loops",
            opts.samples
        )),
    }
    if !reasons.is_empty() {
        out.reason = Some(reasons.join("; "));
    }
    out
}

/// The CONVENTIONS §6 reference poses with their elbows (the tests of every part of the model).
#[cfg(test)]
fn reference_cases() -> [(Mechanism, Pose); 3] {
    [
        (
            reference_mechanism([Elbow::Plus; 3]),
            Pose::new(0.3, 0.5, 0.9),
        ),
        (
            reference_mechanism([Elbow::Minus; 3]),
            Pose::new(2.0, 1.1, -0.4),
        ),
        (
            reference_mechanism([Elbow::Plus; 3]),
            Pose::new(4.5, 0.05, 1.2),
        ),
    ]
}

#[cfg(test)]
fn model(m: &Mechanism, pose: &Pose, angle: f64) -> ToleranceModel {
    ToleranceModel::new(m, pose, &Tolerance::with_angle(angle)).unwrap()
}

#[cfg(test)]
fn unit(j: usize, n: usize, h: f64) -> Vec<f64> {
    let mut v = vec![0.0; n];
    v[j] = h;
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn singular_and_unreachable_poses_are_named() {
        let m = reference_mechanism([Elbow::Plus; 3]);
        let opts = MonteCarloOptions {
            samples: 10,
            distribution: Distribution::Uniform,
            seed: 1,
        };
        let r = analyse_pose(
            &m,
            &Tolerance::with_angle(1e-4),
            &Pose::new(0.0, 0.0, 0.0),
            &opts,
        );
        assert_eq!(r.status, Status::Singular);
        assert!(r.linear_worst_case.is_none() && r.mc_max.is_none() && r.budget.is_none());
        assert!(r.reason.unwrap().contains("det Q"));
        let short = Mechanism::try_new(1.0, 0.8, 0.96, 0.1, 0.3, 0.3, [Elbow::Plus; 3]).unwrap();
        let r = analyse_pose(
            &short,
            &Tolerance::with_angle(1e-4),
            &Pose::new(0.3, 0.5, 0.9),
            &opts,
        );
        assert_eq!(r.status, Status::Unreachable);
        let json = serde_json::to_string(&r).unwrap();
        assert!(
            json.contains("\"status\":\"unreachable\"") && !json.contains("NaN"),
            "{json}"
        );
    }

    /// At `xi_x = 3.141592653` (det Q = 6e-10, which `eval` computes) the paper's index is
    /// 4.6e10 and the worst case over all parameters was reported as 0 under `ok`, with most
    /// Monte Carlo samples failing to close: the pose is now `singular`, named, no numbers.
    #[test]
    // The pose as a user typed it, 5.9e-10 short of π: not π.
    #[allow(clippy::approx_constant)]
    fn a_nearly_singular_pose_is_not_ok() {
        let m = reference_mechanism([Elbow::Plus; 3]);
        let opts = MonteCarloOptions {
            samples: 20,
            distribution: Distribution::Uniform,
            seed: 1,
        };
        let pose = Pose::new(0.3, 3.141592653, 0.9);
        let r = analyse_pose(&m, &Tolerance::with_angle(1e-4), &pose, &opts);
        assert_eq!(r.status, Status::Singular, "{r:?}");
        let why = r.reason.unwrap();
        assert!(
            why.starts_with("not computable at these tolerances"),
            "{why}"
        );
        assert!(r.linear_worst_case.is_none() && r.paper_index.is_none() && r.mc_max.is_none());
    }

    proptest::proptest! {
        #![proptest_config(crate::test_support::proptest_config(48))]

        /// Poses approaching the constraint singularity along a path (`xi_x → π` at the
        /// reference design, det Q → 0 as `π − xi_x`, and `sigma → 0` at `xi_x = 0.05`), at
        /// tolerances from 1e-5 to 1e-2: a pose is `ok` only with finite numbers, a worst case
        /// over all parameters at least the paper's four sources' (a subset of its box),
        /// `linear·Δθ̄ < 1`, and its exact re-closure at the worst-case vertex within a factor
        /// two of the linear prediction when it closes; otherwise `singular` with a reason and
        /// no numbers.
        #[test]
        fn near_singular_poses_are_ok_only_when_first_order_holds(
            path in 0usize..2,
            e in -9.5f64..-0.5,
            azimuth in 0.0f64..std::f64::consts::TAU,
            angle_exp in -5.0f64..-2.0,
        ) {
            let eps = 10f64.powf(e);
            let (m, pose) = if path == 0 {
                (reference_mechanism([Elbow::Plus; 3]), Pose::new(azimuth, std::f64::consts::PI - eps, 0.9))
            } else {
                (reference_mechanism([Elbow::Plus; 3]), Pose::new(azimuth, 0.05, -azimuth + eps))
            };
            let angle = 10f64.powf(angle_exp);
            let opts = MonteCarloOptions { samples: 8, distribution: Distribution::Uniform, seed: 3 };
            let r = analyse_pose(&m, &Tolerance::with_angle(angle), &pose, &opts);
            match r.status {
                Status::Ok => {
                    let (paper, linear) = (r.paper_index.unwrap(), r.linear_worst_case.unwrap());
                    proptest::prop_assert!(paper.is_finite() && linear.is_finite());
                    proptest::prop_assert!(linear >= paper * (1.0 - 1e-9), "linear {} < paper {}", linear, paper);
                    proptest::prop_assert!(linear * angle < 1.0);
                    if let Some(ratio) = r.exact_over_linear {
                        proptest::prop_assert!((0.5..2.0).contains(&ratio), "exact/linear {}", ratio);
                    }
                }
                Status::Singular => {
                    proptest::prop_assert!(r.reason.is_some());
                    proptest::prop_assert!(r.linear_worst_case.is_none() && r.mc_max.is_none());
                }
                Status::Unreachable => {}
            }
        }
    }
}
