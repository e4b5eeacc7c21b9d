//! Which joint limit binds a design's reach: the flow's reach with the spec's joint ranges
//! against a search without them, and the delivered design's reach with each kind alone.

use super::{search_spec, solver, FlowSettings};
use crate::design::optimisation::{
    floor_to_tolerance, minimise, DesignProblem, Goal, Observer, Spec, INFEASIBLE, REACH_TOLERANCE,
};
use crate::model::mechanism::{JointLimits, Mechanism};

/// How a spec's joint ranges limit the reach (rad): the flow's largest feasible inclination
/// with every range of the spec against what a design search without them finds (the same
/// search with a share [`JOINT_RANGE_BUDGET_SHARE`] of the budget: at least that far, at most
/// the requested inclination), and, for the delivered design, its [`crate::design::problem::WorkspaceProblem::reach`] with each kind
/// of range alone (which one stops it).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct JointRangeReach {
    /// With every range of the spec (the flow's largest feasible inclination).
    pub with_ranges: f64,
    /// What the search without any joint range reaches.
    pub without_ranges: f64,
    /// Objective evaluations of that search.
    pub budget: usize,
    /// The delivered design's own reach with the ranges, without, with each kind alone, and
    /// without the clearance.
    pub design: DesignRangeReach,
}

/// One design's [`crate::design::problem::WorkspaceProblem::reach`] (fine grid, every working mode, the spec's margins and rate
/// limit, to [`REACH_TOLERANCE`], up to the requested inclination) under kinds of joint range.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct DesignRangeReach {
    /// With every range of the spec.
    pub with_ranges: f64,
    /// With none.
    pub without_ranges: f64,
    /// With the U-joint bend limit alone (`None`: the spec gives none).
    pub bend_only: Option<f64>,
    /// With the elbow range alone (`None`: the spec gives none).
    pub elbow_only: Option<f64>,
    /// With every range of the spec but no clearance kept (`None`: the spec keeps none; every
    /// other reach keeps the spec's clearance).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub without_clearance: Option<f64>,
}

/// The share of the spec's budget of [`JointRangeReach`]'s search.
pub const JOINT_RANGE_BUDGET_SHARE: f64 = 0.25;

/// Which joint limit binds a design's reach ([`JointRangeReach::binding`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BindingLimit {
    /// The ranges cost no reach: singularities and margins bind.
    None,
    /// The U-joints' bend limit alone costs as much reach as every range together.
    UJointBend,
    /// The elbow range alone does.
    ElbowRange,
    /// Neither alone does: both together.
    Both,
}

impl JointRangeReach {
    /// The limit that binds: the ranges bind when the search without them reaches further
    /// (by more than half of [`REACH_TOLERANCE`]); then one kind binds when the delivered
    /// design with it alone reaches no further than with every range.
    pub fn binding(&self) -> BindingLimit {
        let tol = REACH_TOLERANCE / 2.0;
        let d = &self.design;
        let as_short = |r: Option<f64>| r.is_some_and(|r| r <= d.with_ranges + tol);
        if self.without_ranges <= self.with_ranges + tol {
            BindingLimit::None
        } else if as_short(d.bend_only) {
            BindingLimit::UJointBend
        } else if as_short(d.elbow_only) {
            BindingLimit::ElbowRange
        } else {
            BindingLimit::Both
        }
    }

    /// For `spec`, whose flow reached `with_ranges` (rad) and delivered `mech` (its elbows do
    /// not matter: every mode is tried).
    pub fn of(
        spec: &Spec,
        with_ranges: f64,
        mech: &Mechanism,
        settings: &FlowSettings,
        observer: &dyn Observer,
    ) -> Self {
        let limits = spec.hardware.joint_limits();
        let budget = ((spec.budget as f64 * JOINT_RANGE_BUDGET_SHARE) as usize).max(1);
        let free = Spec {
            hardware: spec.hardware.with_joint_limits(JointLimits::NONE),
            budget,
            ..spec.clone()
        };
        let p = DesignProblem::new(search_spec(&free), settings.search, Goal::Bound);
        let m = minimise(&p, &solver(settings, &free), observer, None);
        let c = p.evaluate(&m.x);
        let without_ranges = if c.objective < INFEASIBLE {
            spec.xi_x_max
        } else {
            floor_to_tolerance(c.reach).min(spec.xi_x_max)
        };
        let searched = search_spec(spec);
        let reach_of = |m: &Mechanism| searched.problem(m, settings.fine).reach(REACH_TOLERANCE);
        let reach = |l: JointLimits| reach_of(&mech.with_joint_limits(l));
        let bend = JointLimits {
            elbow_min: None,
            elbow_max: None,
            ..limits
        };
        let elbow = JointLimits {
            max_bend: None,
            ..limits
        };
        Self {
            with_ranges,
            without_ranges,
            budget,
            design: DesignRangeReach {
                with_ranges: reach(limits),
                without_ranges: reach(JointLimits::NONE),
                bend_only: limits.max_bend.map(|_| reach(bend)),
                elbow_only: (!elbow.is_none()).then(|| reach(elbow)),
                without_clearance: mech
                    .bodies()
                    .map(|_| reach_of(&mech.with_joint_limits(limits).with_bodies(None))),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reach(with: f64, without: f64, bend: Option<f64>, elbow: Option<f64>) -> JointRangeReach {
        JointRangeReach {
            with_ranges: with,
            without_ranges: without,
            budget: 300,
            design: DesignRangeReach {
                with_ranges: with,
                without_ranges: without,
                bend_only: bend,
                elbow_only: elbow,
                without_clearance: None,
            },
        }
    }

    /// The ranges bind only when the search without them reaches further by more than half the
    /// reach tolerance; then the kind that alone stops the design as short binds.
    #[test]
    fn binding_limit_follows_the_reaches() {
        let b = |r: JointRangeReach| r.binding();
        assert_eq!(
            b(reach(1.0, 1.004, Some(1.0), Some(1.0))),
            BindingLimit::None
        );
        assert_eq!(
            b(reach(1.0, 1.3, Some(1.0), Some(1.3))),
            BindingLimit::UJointBend
        );
        assert_eq!(
            b(reach(1.0, 1.3, Some(1.2), Some(1.004))),
            BindingLimit::ElbowRange
        );
        assert_eq!(b(reach(1.0, 1.3, Some(1.2), Some(1.1))), BindingLimit::Both);
        assert_eq!(
            b(reach(1.0, 1.3, None, Some(1.0))),
            BindingLimit::ElbowRange
        );
    }
}
