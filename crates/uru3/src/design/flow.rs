//! The paper's design flow end to end (CONVENTIONS §5, issue 3): search the constants and working mode
//! by their continuity bound, fit the field to the best design, evaluate it over the
//! workspace, and, when the specification cannot be met, find how far it can be met.

use crate::design::bounds::{
    fine_reach, mode_surface, ranked_modes, surface_against_rate, tie_key, workspace_bounds,
    BoundResolution, Bounds, Mode,
};
use crate::design::field_fit::{
    fit_paper_field, fit_surface_field, fit_torsion_field, FitError, FitSettings,
    SurfaceFitSettings,
};
use crate::design::optimisation::{
    floor_to_tolerance, minimise, DesignProblem, Goal, Observer, SolverSettings, Spec, INFEASIBLE,
    REACH_TOLERANCE,
};
use crate::eval::hardware::{hardware_over_workspace, HardwareSummary};
use crate::eval::workspace::{evaluate_workspace, Resolution, WorkspaceEvaluation};
use crate::model::field::{Field, FieldKind};
use crate::model::mechanism::{JointLimits, Mechanism};

/// The paper's optimum `Max(ΔEmax)/(rp·Δθ̄)` for `xi_x_max = 1.3`, `zeta = 0` (Huda et al. 2011,
/// §5.3): the figure every output compares a delivered design with.
pub const PAPER_MAX_ERROR_INDEX: f64 = 37.5;

/// How far the delivered field's refined maximum may still move (relative) when its
/// evaluation stops doubling the grid: 0.005, the 0.5 % (see `evaluate_workspace`).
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
    /// The spec's `[hardware]` over the evaluation's finest grid ([`hardware_over_workspace`]):
    /// the joint angles' ranges used, the least clearance and where; `None` when the spec
    /// gives no hardware.
    pub hardware: Option<HardwareSummary>,
    /// Objective evaluations of the search that found it.
    pub evaluations: usize,
}

impl Designed {
    /// Whether the delivered field keeps every margin and every hardware limit (joint ranges
    /// on the refined evaluation, [`WorkspaceEvaluation::margins_met`]; clearance on its finest
    /// grid).
    pub fn keeps_limits(&self) -> bool {
        self.evaluation.margins_met && self.hardware.as_ref().is_none_or(|h| h.holds())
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

/// How a spec's joint ranges limit the reach (rad): the flow's largest feasible inclination
/// with every range of the spec against what a design search without them finds (the same
/// search with a share [`JOINT_RANGE_BUDGET_SHARE`] of the budget: at least that far, at most
/// the requested inclination), and, for the delivered design, its [`fine_reach`] with each kind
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

/// One design's [`fine_reach`] (fine grid, every working mode, the spec's margins and rate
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
        let reach = |l: JointLimits| {
            fine_reach(
                &mech.with_joint_limits(l),
                spec.xi_x_max,
                &settings.fine,
                &safe_margins(&spec.margins),
                spec.max_torsion_rate,
                REACH_TOLERANCE,
            )
        };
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
                without_clearance: mech.bodies().map(|_| {
                    fine_reach(
                        &mech.with_joint_limits(limits).with_bodies(None),
                        spec.xi_x_max,
                        &settings.fine,
                        &safe_margins(&spec.margins),
                        spec.max_torsion_rate,
                        REACH_TOLERANCE,
                    )
                }),
            },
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

fn safe_margins(m: &crate::model::modes::Margins) -> crate::model::modes::Margins {
    crate::model::modes::Margins {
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

/// How well an evaluated field keeps its margins: the least of `|det Q|/margin`,
/// `|det M|/margin` and limb measure/margin (≥ 1 when met); −1 when some sample is not regular.
fn margin_ratio(e: &WorkspaceEvaluation, m: &crate::model::modes::Margins) -> f64 {
    if e.max_error_index.is_none() {
        return -1.0;
    }
    let r = |v: Option<f64>, margin: f64| {
        v.map_or(-1.0, |v| {
            if margin > 0.0 {
                v / margin
            } else {
                f64::INFINITY
            }
        })
    };
    r(e.min_abs_det_q.map(|x| x.value), m.det_q)
        .min(r(e.min_abs_det_m.map(|x| x.value), m.det_m))
        .min(r(e.min_limb_measure, m.limb))
        .min(r(e.min_elbow_measure, m.limb))
}

/// Finish a design: mode and bounds on the fine grid, field fit, workspace evaluation.
pub fn finish(
    mech: &Mechanism,
    spec: &Spec,
    settings: &FlowSettings,
    evaluations: usize,
    observer: &dyn Observer,
) -> Result<Option<Designed>, DesignError> {
    // The search grid found the design feasible; check on the fine grid, and step the
    // inclination down to the fine grid's reach if it disagrees.
    let mut spec = spec.clone();
    let mut modes = Vec::new();
    for _ in 0..4 {
        modes = ranked_modes(
            mech,
            spec.xi_x_max,
            &settings.fine,
            &safe_margins(&spec.margins),
            spec.max_torsion_rate,
        );
        if !modes.is_empty() {
            break;
        }
        let tol = REACH_TOLERANCE;
        let reach = fine_reach(
            mech,
            spec.xi_x_max,
            &settings.fine,
            &safe_margins(&spec.margins),
            spec.max_torsion_rate,
            tol,
        );
        let next = floor_to_tolerance(reach).min(spec.xi_x_max - tol);
        if next <= 0.0 {
            return Ok(None);
        }
        spec.xi_x_max = next;
    }
    if modes.is_empty() {
        return Ok(None);
    }
    let spec = &spec;
    let best_bound = modes[0].surface;
    let fit = FitSettings {
        seed: spec.seed,
        ..settings.fit
    };
    // Fit, evaluate, and if the refined margins fall short between grid samples, fit again
    // against more inflated margins; modes whose bound is within 5 % of the best are tried in
    // turn (equal bounds do not mean equally fittable fields). Of the modes whose bound ties
    // with the best (mirror images under the mechanism's symmetry: `tie_key`), each is fitted
    // in turn until a field that meets the margins lies within `TIED_MODES_SLACK` of the bound
    // (the bound holds for every tied mode, so no other can do better by more), and the field
    // with the least delivered index that meets the margins is kept: the choice does not hang
    // on rounding; after them, the first field that meets the margins; otherwise the one with
    // the best margins among the last attempts.
    let mut attempt: Option<(Mode, Field, WorkspaceEvaluation)> = None;
    let kept_met = |a: &Option<(Mode, Field, WorkspaceEvaluation)>| {
        a.as_ref().is_some_and(|k| k.2.margins_met)
    };
    let safe = safe_margins(&spec.margins);
    let max_index = |e: &WorkspaceEvaluation| e.max_error_index.map_or(f64::INFINITY, |x| x.value);
    'modes: for mb in modes.iter().take(4) {
        let mode = mb.mode;
        let tied = tie_key(mb.surface) == tie_key(best_bound);
        if mb.surface > best_bound * 1.05 || (kept_met(&attempt) && !tied) {
            break;
        }
        let m = mech.with_elbows(mode.elbows());
        // The mode's discrete field, decided once for all attempts (surface kind only).
        let discrete = (spec.field == FieldKind::Surface).then(|| {
            mode_surface(
                &m,
                spec.xi_x_max,
                &settings.fine,
                &safe,
                spec.max_torsion_rate,
                mode,
            )
        });
        for (attempt_no, factor) in [1.0, 1.01, 1.03].into_iter().enumerate() {
            let fit = FitSettings {
                margin_factor: factor,
                seed: fit.seed + attempt_no as u64,
                ..fit
            };
            let field = match spec.field {
                FieldKind::Surface => {
                    let Some((grid, Some(surface))) = &discrete else {
                        continue 'modes;
                    };
                    fit_surface_field(
                        &m,
                        mode.signs,
                        spec.xi_x_max,
                        &safe,
                        grid,
                        surface.level,
                        spec.max_torsion_rate,
                        &fit,
                        &SurfaceFitSettings {
                            slack: 0.02 * (1 + attempt_no) as f64,
                            ..SurfaceFitSettings::default()
                        },
                    )?
                }
                FieldKind::Torsion => {
                    fit_torsion_field(&m, mode.signs, spec.xi_x_max, &safe, &fit, observer)?
                }
                FieldKind::Paper => {
                    fit_paper_field(&m, mode.signs, spec.xi_x_max, &safe, &fit, observer)?
                }
            };
            let evaluation = evaluate_workspace(
                &m,
                &field,
                spec.xi_x_max,
                settings.workspace,
                &spec.margins,
                REFINEMENT_STABLE_TO,
                3,
            );
            let met = evaluation.margins_met;
            let better = match &attempt {
                None => true,
                // A tied mode's field that meets the margins with a smaller index.
                Some((_, _, e)) if e.margins_met => met && max_index(&evaluation) < max_index(e),
                Some((_, _, e)) => {
                    met || margin_ratio(&evaluation, &spec.margins) > margin_ratio(e, &spec.margins)
                }
            };
            if better {
                attempt = Some((mode, field, evaluation));
            }
            if spec.field == FieldKind::Paper {
                break 'modes;
            }
            if met {
                // Within the slack of the bound no tied mode can do better by more than it.
                let kept = attempt
                    .as_ref()
                    .map_or(f64::INFINITY, |(_, _, e)| max_index(e));
                if kept <= best_bound * (1.0 + TIED_MODES_SLACK) {
                    break 'modes;
                }
                continue 'modes;
            }
        }
    }
    let Some((mode, field, evaluation)) = attempt else {
        return Ok(None);
    };
    let m = mech.with_elbows(mode.elbows());
    // The reported surface bound is for every field at most as steep as the delivered one (the
    // spec's rate or, where the polish's tolerance let the field be steeper, its own), so that it
    // bounds the delivered field too: pointwise ≤ ring-wise ≤ surface ≤ delivered.
    let field_rate = field.max_torsion_rate(spec.xi_x_max, 27, 144);
    let surface_rate = spec.max_torsion_rate.max(field_rate);
    let mut bounds = workspace_bounds(
        &m,
        spec.xi_x_max,
        &settings.fine,
        &spec.margins,
        mode.signs,
        surface_rate,
        f64::INFINITY,
    );
    bounds.surface = mode_surface(
        &m,
        spec.xi_x_max,
        &settings.surface_check,
        &spec.margins,
        surface_rate,
        mode,
    )
    .1
    .map(|s| s.level);
    let rate_curve = surface_against_rate(
        &m,
        spec.xi_x_max,
        &settings.fine,
        &spec.margins,
        mode,
        &RATE_CURVE,
    );
    let hardware = (!spec.hardware.is_empty()).then(|| {
        hardware_over_workspace(
            &m,
            &spec.hardware,
            &field,
            spec.xi_x_max,
            evaluation.finest_resolution(),
        )
    });
    Ok(Some(Designed {
        xi_x_max: spec.xi_x_max,
        mechanism: m,
        mode,
        bounds,
        field_rate,
        surface_rate,
        rate_curve,
        field,
        evaluation,
        hardware,
        evaluations,
    }))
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
                    return Ok(DesignOutcome {
                        spec_met: true,
                        largest_feasible_xi_x_max: spec.xi_x_max,
                        design: Some(d),
                        best_zeta: None,
                        alternative: None,
                        joint_ranges: None,
                        stages: st.finish(),
                    });
                }
                Some(d) if d.xi_x_max < spec.xi_x_max => fine_largest = Some(d.xi_x_max),
                Some(d) => {
                    // A continuous field exists (finite bound) but the fitted one misses the
                    // margins: deliver it, marked, rather than pretend the spec is met.
                    return Ok(DesignOutcome {
                        spec_met: false,
                        largest_feasible_xi_x_max: spec.xi_x_max,
                        design: Some(d),
                        best_zeta: None,
                        alternative: None,
                        joint_ranges: None,
                        stages: st.finish(),
                    });
                }
                None => {}
            }
        }
    }
    if !settings.deliver_when_unmet {
        // Report the reach of the best design as checked on the fine grid (denser rings than
        // the search's), so that it does not depend on where the search's rings fell.
        let tol = REACH_TOLERANCE;
        let fine = best.mechanism.map(|m| {
            fine_reach(
                &m,
                spec.xi_x_max,
                &settings.fine,
                &safe_margins(&spec.margins),
                spec.max_torsion_rate,
                tol,
            )
        });
        let reach = fine.unwrap_or(best.reach);
        let largest = fine_largest.unwrap_or(floor_to_tolerance(reach));
        return Ok(DesignOutcome {
            spec_met: false,
            design: None,
            largest_feasible_xi_x_max: largest,
            best_zeta: None,
            alternative: None,
            joint_ranges: None,
            stages: st.finish(),
        });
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
        spec_met: false,
        design,
        largest_feasible_xi_x_max: largest,
        best_zeta,
        alternative,
        joint_ranges,
        stages: st.finish(),
    })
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
