//! The paper's design flow end to end (CONVENTIONS §5): search the constants and working mode
//! by their continuity bound, fit the field to the best design, evaluate it over the
//! workspace, and, when the specification cannot be met, find how far it can be met.

mod finish;
mod joint_ranges;

pub use finish::{
    finish, EVALUATION_LEVELS, FIELD_RATE_GRID, FINE_CHECKS, MARGIN_FACTORS, MODES_FITTED,
    MODE_BOUND_FACTOR, SURFACE_SLACK_STEP,
};
pub use joint_ranges::{BindingLimit, DesignRangeReach, JointRangeReach, JOINT_RANGE_BUDGET_SHARE};

use crate::certify::workspace::{Certificate, CertifySettings, CounterExample};
use crate::design::bounds::{BoundResolution, Bounds, Mode};
use crate::design::field_fit::{FitError, FitSettings};
use crate::design::optimisation::{
    floor_to_tolerance, minimise, DesignProblem, Goal, Observer, SolverSettings, Spec, INFEASIBLE,
    REACH_TOLERANCE,
};
use crate::eval::hardware::HardwareSummary;
use crate::eval::workspace::{Resolution, WorkspaceEvaluation};
use crate::model::field::Field;
use crate::model::mechanism::Mechanism;
use crate::model::modes::Margins;

/// The paper's optimum `Max(ΔEmax)/(rp·Δθ̄)` for `xi_x_max = 1.3`, `zeta = 0` (Huda et al. 2011,
/// §5.3): the figure every output compares a delivered design with.
pub const PAPER_MAX_ERROR_INDEX: f64 = 37.5;

/// How far the delivered field's refined maximum may still move (relative) when its
/// evaluation stops doubling the grid: 0.005, i.e. 0.5 %, well below the digits a report shows
/// (see `evaluate_workspace`).
/// The one home of the number for the flow and the summary that reports it.
pub const REFINEMENT_STABLE_TO: f64 = 0.005;

/// A delivered field within this fraction above the surface bound ends the fitting of the modes
/// tied with the best ([`finish`]): the bound is a lower bound for each of them (on its grid).
pub const TIED_MODES_SLACK: f64 = 0.005;

/// Resolutions and budgets of a design run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlowSettings {
    /// Bound grid used inside the search.
    pub search: BoundResolution,
    /// Bound grid of the final design's reported bounds.
    pub fine: BoundResolution,
    /// Grid of the reported surface bound (finer than `fine`: on 14 × 72 × 144 the discrete
    /// torsions can miss a narrow admissible window by up to 5 %, README).
    pub surface_check: BoundResolution,
    /// Workspace grid of the final evaluation (refined further to 0.5 %).
    pub workspace: Resolution,
    /// Solver settings of each search (the seed is the spec's).
    pub population: usize,
    /// Evaluations of each compass refinement.
    pub local_budget: usize,
    /// Field fit.
    pub fit: FitSettings,
    /// Search for the best `zeta` at the requested inclination when the spec is not met.
    pub search_zeta: bool,
    /// When the spec is not met, design for the largest feasible inclination (else only report
    /// that inclination: design charts do this).
    pub deliver_when_unmet: bool,
    /// Range of that `zeta` search (rad).
    pub zeta_range: (f64, f64),
    /// Certify the delivered field over the continuous workspace
    /// ([`crate::certify::workspace`]); `None`: the grid alone decides (design charts).
    pub certify: Option<CertifySettings>,
}

impl Default for FlowSettings {
    fn default() -> Self {
        Self {
            search: BoundResolution {
                n_rings: 8,
                n_z: 36,
                n_s: 72,
            },
            fine: BoundResolution {
                n_rings: 14,
                n_z: 72,
                n_s: 144,
            },
            surface_check: BoundResolution {
                n_rings: 27,
                n_z: 144,
                n_s: 288,
            },
            workspace: Resolution { n_x: 14, n_z: 72 },
            population: 24,
            local_budget: 120,
            fit: FitSettings {
                order: 6,
                knots: 7,
                n_z: 72,
                n_s: 144,
                polish_grid: Resolution { n_x: 27, n_z: 144 },
                polish_budget: 4000,
                seed: 1,
                margin_factor: 1.0,
                solver: crate::design::field_fit::PolishSolver::CmaEs,
            },
            search_zeta: true,
            deliver_when_unmet: true,
            zeta_range: (-0.87, 0.87),
            certify: Some(CertifySettings::default()),
        }
    }
}

/// One finished design at one inclination.
#[derive(Debug, Clone, PartialEq)]
pub struct Designed {
    /// Workspace inclination it was designed for.
    pub xi_x_max: f64,
    /// The design (rp = 1), elbows of its mode.
    pub mechanism: Mechanism,
    /// Its working mode.
    pub mode: Mode,
    /// The three bounds on the fine grid, for its mode (pointwise ≤ ring-wise ≤ surface).
    pub bounds: Bounds,
    /// The delivered field's largest rate of torsion per radian of tool-axis motion (rad/rad)
    /// over a 27 × 144 polar grid of its workspace.
    pub field_rate: f64,
    /// The rate limit `bounds.surface` is computed for: the larger of the spec's and
    /// `field_rate`, so that the surface bound bounds the delivered field as well.
    pub surface_rate: f64,
    /// The price of smoothness: the surface bound on the fine grid for each rate of
    /// [`RATE_CURVE`] (`None`: no continuous field with that rate).
    pub rate_curve: Vec<(f64, Option<f64>)>,
    /// The fitted field (for `xi_x_max`, which the fine-grid check may have lowered below the
    /// search's by a few hundredths).
    pub field: Field,
    /// The field evaluated over the workspace.
    pub evaluation: WorkspaceEvaluation,
    /// The spec's `[hardware]` over the evaluation's finest grid ([`crate::eval::hardware::hardware_over_workspace`]):
    /// the joint angles' ranges used, the least clearance and where; `None` when the spec
    /// gives no hardware.
    pub hardware: Option<HardwareSummary>,
    /// Objective evaluations of the search that found it.
    pub evaluations: usize,
    /// The delivered field certified over the continuous workspace, in its working mode
    /// (`None`: not asked for, or its refined evaluation already misses a margin).
    pub certificate: Option<Certificate>,
}

impl Designed {
    /// Whether the delivered field keeps every margin and every hardware limit (joint ranges
    /// on the refined evaluation, [`WorkspaceEvaluation::margins_met`]; clearance on its finest
    /// grid), and the certificate, where one was made, found no pose breaking a margin.
    pub fn keeps_limits(&self) -> bool {
        self.evaluation.margins_met
            && self.hardware.as_ref().is_none_or(|h| h.holds())
            && self.counter_example().is_none()
    }

    /// A pose between the grid's samples proved to break a margin (the worst), if the
    /// certificate found one: then the field does not keep its margins, whatever the grid says.
    pub fn counter_example(&self) -> Option<CounterExample> {
        self.certificate
            .as_ref()
            .and_then(|c| c.counter_examples.first().copied())
    }
}

/// How a requested `zeta` search came out.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ZetaFinding {
    /// The best `zeta` found (rad).
    pub zeta: f64,
    /// Whether a continuous singularity-free field (the surface criterion, on the search grid)
    /// exists there up to the requested inclination.
    pub feasible: bool,
    /// Its surface bound on the search grid if feasible.
    pub surface_bound: Option<f64>,
    /// Its reach if not (rad).
    pub reach: f64,
}

/// The outcome of the flow.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignOutcome {
    /// Whether the delivered design meets the spec at its `xi_x_max` and `zeta` with a
    /// continuous field that keeps every margin. (When the continuity bound is finite but the
    /// fitted field misses a margin, this is false and the design is delivered as it is, with
    /// `largest_feasible_xi_x_max` equal to the request.)
    pub spec_met: bool,
    /// The delivered design: at the requested inclination if met, else at the largest feasible.
    pub design: Option<Designed>,
    /// The largest inclination (to 0.01 rad) that admits a continuous singularity-free field at
    /// the requested `zeta` (equal to the request when met).
    pub largest_feasible_xi_x_max: f64,
    /// Best `zeta` for the requested inclination (searched only when the spec is not met).
    pub best_zeta: Option<ZetaFinding>,
    /// When the spec is not met at the requested `zeta` and freeing `zeta` (in
    /// [`FlowSettings::zeta_range`]) reaches further: that design, finished at the requested
    /// inclination if it meets it, else at its own largest feasible inclination.
    pub alternative: Option<Box<Alternative>>,
    /// When the spec is not reached and gives joint ranges: how far the delivered design
    /// reaches with them, without them and with each alone (which one binds).
    pub joint_ranges: Option<JointRangeReach>,
    /// Wall-clock seconds of each stage, in order.
    pub stages: Vec<(String, f64)>,
}

impl DesignOutcome {
    /// An outcome with no `zeta` search, alternative or joint-range reach (set those fields
    /// after, where the flow found them): whether the spec is met, the delivered design, the
    /// largest feasible inclination (rad) and the stages' wall-clock seconds.
    pub fn new(
        spec_met: bool,
        design: Option<Designed>,
        largest_feasible_xi_x_max: f64,
        stages: Vec<(String, f64)>,
    ) -> Self {
        Self {
            spec_met,
            design,
            largest_feasible_xi_x_max,
            best_zeta: None,
            alternative: None,
            joint_ranges: None,
            stages,
        }
    }
}

/// The design delivered beside the main one when freeing `zeta` reaches further.
#[derive(Debug, Clone, PartialEq)]
pub struct Alternative {
    /// Whether it meets the requested inclination with a field that keeps every margin.
    pub spec_met: bool,
    /// The design (its `zeta` is the mechanism's).
    pub design: Designed,
}

/// Records stage timings and forwards stage names to the observer.
struct Stages<'a> {
    observer: &'a dyn Observer,
    current: Option<(String, std::time::Instant)>,
    done: Vec<(String, f64)>,
}

impl Stages<'_> {
    fn begin(&mut self, name: &str) {
        self.end();
        self.observer.stage(name);
        self.current = Some((name.to_string(), std::time::Instant::now()));
    }
    fn end(&mut self) {
        if let Some((name, t)) = self.current.take() {
            self.done.push((name, t.elapsed().as_secs_f64()));
        }
    }
    fn finish(mut self) -> Vec<(String, f64)> {
        self.end();
        self.done
    }
}

/// Why the flow failed outright.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DesignError {
    /// The field could not be fitted to the best design.
    #[error(transparent)]
    Fit(#[from] FitError),
    /// Not even a small inclination admits a continuous singularity-free field.
    #[error("no design admits a continuous singularity-free field even near the vertical (reach {reach:.3} rad)")]
    NothingFeasible {
        /// Best reach found.
        reach: f64,
    },
}

/// Rate limits (rad/rad) of [`Designed::rate_curve`].
pub const RATE_CURVE: [f64; 10] = [0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0];

/// Relative safety on the margins while searching and fitting (not in what is reported): an
/// optimum sits on its margin constraint, and the margins are checked on grids, so without it the
/// refined least determinant between grid samples falls just short of the margin.
pub const MARGIN_SAFETY: f64 = 1.005;

fn safe_margins(m: &Margins) -> Margins {
    Margins {
        det_q: m.det_q * MARGIN_SAFETY,
        det_m: m.det_m * MARGIN_SAFETY,
        limb: m.limb * MARGIN_SAFETY,
    }
}

/// The spec the searches see: margins with [`MARGIN_SAFETY`].
fn search_spec(spec: &Spec) -> Spec {
    Spec {
        margins: safe_margins(&spec.margins),
        ..spec.clone()
    }
}

fn solver(settings: &FlowSettings, spec: &Spec) -> SolverSettings {
    SolverSettings::for_spec(settings.population, settings.local_budget, spec)
}

/// Run the whole flow for a spec.
pub fn run(
    spec: &Spec,
    settings: &FlowSettings,
    observer: &dyn Observer,
) -> Result<DesignOutcome, DesignError> {
    let mut st = Stages {
        observer,
        current: None,
        done: Vec::new(),
    };
    st.begin("search by surface bound");
    let p = DesignProblem::new(search_spec(spec), settings.search, Goal::Bound);
    let m = minimise(&p, &solver(settings, spec), observer, None);
    let best = p.evaluate(&m.x);
    let mut fine_largest = None;
    if best.objective < INFEASIBLE {
        if let Some(mech) = best.mechanism {
            st.begin("field fit and evaluation");
            let d = finish(&mech, spec, settings, m.evaluations, observer)?;
            match d {
                Some(d) if d.xi_x_max >= spec.xi_x_max && d.keeps_limits() => {
                    return Ok(DesignOutcome::new(
                        true,
                        Some(d),
                        spec.xi_x_max,
                        st.finish(),
                    ));
                }
                Some(d) if d.xi_x_max < spec.xi_x_max => fine_largest = Some(d.xi_x_max),
                Some(d) => {
                    // A continuous field exists (finite bound) but the fitted one misses the
                    // margins: deliver it, marked, rather than pretend the spec is met.
                    return Ok(DesignOutcome::new(
                        false,
                        Some(d),
                        spec.xi_x_max,
                        st.finish(),
                    ));
                }
                None => {}
            }
        }
    }
    if !settings.deliver_when_unmet {
        // Report the reach of the best design as checked on the fine grid (denser rings than
        // the search's), so that it does not depend on where the search's rings fell.
        // (Only when `finish` did not already step down to the fine grid's reach.)
        let largest = fine_largest.unwrap_or_else(|| {
            let fine = best.mechanism.map(|m| {
                search_spec(spec)
                    .problem(&m, settings.fine)
                    .reach(REACH_TOLERANCE)
            });
            floor_to_tolerance(fine.unwrap_or(best.reach))
        });
        return Ok(DesignOutcome::new(false, None, largest, st.finish()));
    }
    // Not met. Every candidate was infeasible, so the search maximised the reach: its best
    // design reaches furthest. Design for that inclination, starting from it.
    let largest = floor_to_tolerance(best.reach);
    if largest <= 0.0 {
        return Err(DesignError::NothingFeasible { reach: best.reach });
    }
    let reduced = Spec {
        xi_x_max: largest,
        ..spec.clone()
    };
    st.begin("search at the largest feasible inclination");
    let p2 = DesignProblem::new(search_spec(&reduced), settings.search, Goal::Bound);
    let m2 = minimise(&p2, &solver(settings, spec), observer, Some(&m.x));
    let c2 = p2.evaluate(&m2.x);
    st.begin("field fit and evaluation");
    let design = match (c2.mechanism, c2.objective < INFEASIBLE) {
        (Some(mech), true) => finish(&mech, &reduced, settings, m2.evaluations, observer)?,
        // The second search's rings found none of its designs feasible at that inclination
        // (the hardware limits can make feasibility hang on where the rings fall): finish the
        // first search's best, which reached it (`finish` steps down to the fine grid's reach).
        _ => match best.mechanism {
            Some(mech) => finish(&mech, &reduced, settings, m.evaluations, observer)?,
            None => None,
        },
    };
    // The fine grid may have stepped the inclination down: that is the verified largest.
    let largest = design.as_ref().map_or(largest, |d| d.xi_x_max);
    let mut alternative = None;
    let best_zeta = if settings.search_zeta && spec.zeta_range.is_none() {
        st.begin("search for the best zeta");
        let free = Spec {
            zeta_range: Some(settings.zeta_range),
            ..spec.clone()
        };
        let p3 = DesignProblem::new(search_spec(&free), settings.search, Goal::Bound);
        let m3 = minimise(&p3, &solver(settings, spec), observer, None);
        let c3 = p3.evaluate(&m3.x);
        let finding = ZetaFinding {
            zeta: c3.mechanism.map(|m| m.zeta()).unwrap_or(spec.zeta),
            feasible: c3.objective < INFEASIBLE,
            surface_bound: c3.surface_bound,
            reach: c3.reach,
        };
        // Deliver it too when it reaches further than the requested zeta does.
        if let Some(mech) = c3.mechanism.filter(|_| finding.reach > largest + 1e-9) {
            st.begin("field fit of the free-zeta design");
            let x = if finding.feasible {
                spec.xi_x_max
            } else {
                floor_to_tolerance(finding.reach)
            };
            let fixed = Spec {
                xi_x_max: x,
                zeta: mech.zeta(),
                zeta_range: None,
                ..spec.clone()
            };
            alternative = finish(&mech, &fixed, settings, m3.evaluations, observer)?.map(|d| {
                Box::new(Alternative {
                    spec_met: d.xi_x_max >= spec.xi_x_max && d.keeps_limits(),
                    design: d,
                })
            });
        }
        Some(finding)
    } else {
        None
    };
    // Which joint limit binds the reach (only when the spec limits joints and a design was
    // delivered).
    let joint_ranges = (!spec.hardware.joint_limits().is_none())
        .then_some(design.as_ref())
        .flatten()
        .map(|d| {
            st.begin("reach without the joint ranges");
            JointRangeReach::of(spec, largest, &d.mechanism, settings, observer)
        });
    Ok(DesignOutcome {
        best_zeta,
        alternative,
        joint_ranges,
        ..DesignOutcome::new(false, design, largest, st.finish())
    })
}
