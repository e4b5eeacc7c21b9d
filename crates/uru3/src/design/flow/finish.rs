//! Finishing a design the search found (CONVENTIONS §5, design flow steps 4–5): check its modes
//! on the fine grid (stepping the inclination down to the fine grid's reach where it
//! disagrees), fit a field to the best modes in turn, and report the delivered design with its
//! bounds. Each step is a function: [`finish`] runs `fine_check`, `fit_modes` and `designed`.

use super::{
    search_spec, DesignError, Designed, FlowSettings, RATE_CURVE, REFINEMENT_STABLE_TO,
    TIED_MODES_SLACK,
};
use crate::certify::workspace::certify_workspace;
use crate::design::bounds::{ring_wise_bounds, tie_key, Mode, ModeBound};
use crate::design::field_fit::{
    fit_paper_field, fit_surface_field, fit_torsion_field, FitSettings, SurfaceFitSettings,
};
use crate::design::optimisation::{floor_to_tolerance, Observer, Spec, REACH_TOLERANCE};
use crate::design::problem::WorkspaceProblem;
use crate::eval::hardware::hardware_over_workspace;
use crate::eval::workspace::{evaluate_workspace, WorkspaceEvaluation};
use crate::model::field::{Field, FieldKind};
use crate::model::mechanism::Mechanism;
use crate::model::modes::Margins;

/// How well an evaluated field keeps its margins: the least of `|det Q|/margin`,
/// `|det M|/margin` and limb measure/margin (≥ 1 when met); −1 when some sample is not regular.
fn margin_ratio(e: &WorkspaceEvaluation, m: &Margins) -> f64 {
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

/// How many times [`finish`] ranks the modes on the fine grid before it gives up: after each
/// ranking that finds no mode, the inclination steps down to the fine grid's reach (at least
/// [`REACH_TOLERANCE`] lower). The search grid's 8 rings and the fine grid's 14 fall at other
/// inclinations, so they can disagree on where a design stops being feasible (by a few
/// hundredths of a radian, [`Designed::field`]); each check costs a ranking of all sixteen
/// modes, and the bound keeps a design the fine grid keeps rejecting from costing one per
/// tolerance step.
pub const FINE_CHECKS: usize = 4;

/// At most this many working modes, best surface bound first, are fitted by [`finish`]: the
/// best mode's ties under the mechanism's symmetry and the near-ties of [`MODE_BOUND_FACTOR`]
/// (each fit is a polish of thousands of evaluations, so the count bounds the finishing time).
pub const MODES_FITTED: usize = 4;

/// A mode is fitted only while its surface bound is within this factor of the best one's
/// (dimensionless): on the fine grid the discrete torsions can miss a narrow admissible window
/// by up to 5 % ([`FlowSettings::surface_check`]), so bounds within 5 % do not rank the modes,
/// and equal bounds do not mean equally fittable fields.
pub const MODE_BOUND_FACTOR: f64 = 1.05;

/// The margin factors (dimensionless, [`FitSettings::margin_factor`]) of one mode's successive
/// fits: when the refined evaluation finds a margin missed between grid samples, the field is
/// fitted again against margins inflated by 1 %, then 3 %. The fit keeps the margins on its
/// grid, so what the refinement finds short between samples is small: a small inflation
/// covers it, and every percent of inflation costs index.
pub const MARGIN_FACTORS: [f64; 3] = [1.0, 1.01, 1.03];

/// The surface fit's slack (relative, above the surface bound) grows by this much with each of
/// [`MARGIN_FACTORS`]' attempts: `0.02·(1 + attempt)`, room for the inflated margins to move the
/// field off the discrete labelling.
pub const SURFACE_SLACK_STEP: f64 = 0.02;

/// The polar grid (rings × tilt directions) over which the delivered field's largest torsion
/// rate ([`Designed::field_rate`]) is measured: 27 × 144, the field polish's own grid
/// ([`FitSettings::polish_grid`]), so the rate is that of the samples the field was fitted on.
pub const FIELD_RATE_GRID: (usize, usize) = (27, 144);

/// Grid doublings of the delivered field's evaluation at most ([`evaluate_workspace`]'s
/// `max_levels`): the evaluation stops earlier once the refined maximum moves by less than
/// [`REFINEMENT_STABLE_TO`] (the default design's does after one), and the cap bounds the
/// evaluation's time where it does not settle.
pub const EVALUATION_LEVELS: usize = 3;

/// One fitted field of one working mode, and its evaluation over the workspace.
#[derive(Debug, Clone)]
struct Attempt {
    mode: Mode,
    field: Field,
    evaluation: WorkspaceEvaluation,
}

impl Attempt {
    /// Whether the refined evaluation keeps every margin.
    fn met(&self) -> bool {
        self.evaluation.margins_met
    }

    /// The refined Max(ΔEmax)/(rp·Δθ̄) (dimensionless); `+∞` when some sample is not regular.
    fn max_index(&self) -> f64 {
        self.evaluation
            .max_error_index
            .map_or(f64::INFINITY, |x| x.value)
    }

    /// Whether this attempt replaces `kept`: any attempt beats none; a kept field that meets
    /// the margins is beaten only by one that meets them with a smaller index (a tied mode's);
    /// one that misses them by any that meets them or keeps them better ([`margin_ratio`]
    /// against the spec's `margins`).
    fn beats(&self, kept: Option<&Attempt>, margins: &Margins) -> bool {
        match kept {
            None => true,
            Some(k) if k.met() => self.met() && self.max_index() < k.max_index(),
            Some(k) => {
                self.met()
                    || margin_ratio(&self.evaluation, margins)
                        > margin_ratio(&k.evaluation, margins)
            }
        }
    }
}

/// What the fit of one mode leaves to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum AfterMode {
    /// Try the next mode.
    Next,
    /// The kept field is good enough: no other mode can do better by more than the slack.
    Done,
}

/// Finish a design: mode and bounds on the fine grid, field fit, workspace evaluation. `None`
/// when the fine grid finds no mode feasible even after stepping the inclination down, or when
/// no field could be fitted.
pub fn finish(
    mech: &Mechanism,
    spec: &Spec,
    settings: &FlowSettings,
    evaluations: usize,
    observer: &dyn Observer,
) -> Result<Option<Designed>, DesignError> {
    let Some((mut problem, modes)) = fine_check(mech, &search_spec(spec), settings) else {
        return Ok(None);
    };
    let spec = Spec {
        xi_x_max: problem.xi_x_max(),
        ..spec.clone()
    };
    let Some(attempt) = fit_modes(&mut problem, &modes, mech, &spec, settings, observer)? else {
        return Ok(None);
    };
    Ok(Some(designed(mech, &spec, settings, attempt, evaluations)))
}

/// The search grid found the design feasible; check it on the fine grid, and step the
/// inclination down to the fine grid's reach (floored to [`REACH_TOLERANCE`], and at least one
/// tolerance lower each time) where it disagrees, at most [`FINE_CHECKS`] times. Returns the
/// fine-grid problem at the checked inclination (`searched`'s margins, already inflated, and
/// rate limit; its rings kept for the fit) and its feasible modes, best first.
fn fine_check(
    mech: &Mechanism,
    searched: &Spec,
    settings: &FlowSettings,
) -> Option<(WorkspaceProblem, Vec<ModeBound>)> {
    let mut xi_x_max = searched.xi_x_max;
    for check in 1..=FINE_CHECKS {
        let mut problem = WorkspaceProblem::new(
            mech,
            xi_x_max,
            settings.fine,
            searched.margins,
            searched.max_torsion_rate,
        );
        let modes = problem.ranked_modes();
        if !modes.is_empty() {
            return Some((problem, modes));
        }
        if check == FINE_CHECKS {
            break;
        }
        let next =
            floor_to_tolerance(problem.reach(REACH_TOLERANCE)).min(xi_x_max - REACH_TOLERANCE);
        if next <= 0.0 {
            break;
        }
        xi_x_max = next;
    }
    None
}

/// Fit, evaluate, and if the refined margins fall short between grid samples, fit again
/// against more inflated margins ([`MARGIN_FACTORS`]); modes whose bound is within
/// [`MODE_BOUND_FACTOR`] of the best are tried in turn, at most [`MODES_FITTED`]. Of the modes
/// whose bound ties with the best (mirror images under the mechanism's symmetry: `tie_key`),
/// each is fitted in turn until a field that meets the margins lies within
/// [`TIED_MODES_SLACK`] of the bound (the bound holds for every tied mode, so no other can do
/// better by more), and the field with the least delivered index that meets the margins is
/// kept: the choice does not hang on rounding; after them, the first field that meets the
/// margins; otherwise the one with the best margins among the last attempts.
///
/// `problem` is the fine-grid problem of `mech` at `spec.xi_x_max` with the inflated margins
/// the fits keep; `modes` its ranking (not empty).
fn fit_modes(
    problem: &mut WorkspaceProblem,
    modes: &[ModeBound],
    mech: &Mechanism,
    spec: &Spec,
    settings: &FlowSettings,
    observer: &dyn Observer,
) -> Result<Option<Attempt>, DesignError> {
    let best_bound = modes[0].surface;
    let mut kept: Option<Attempt> = None;
    for mb in modes.iter().take(MODES_FITTED) {
        let tied = tie_key(mb.surface) == tie_key(best_bound);
        let kept_met = kept.as_ref().is_some_and(Attempt::met);
        if mb.surface > best_bound * MODE_BOUND_FACTOR || (kept_met && !tied) {
            break;
        }
        let after = fit_mode(
            problem, mb.mode, best_bound, &mut kept, mech, spec, settings, observer,
        )?;
        if after == AfterMode::Done {
            break;
        }
    }
    Ok(kept)
}

/// One mode's fits of [`fit_modes`], one per factor of [`MARGIN_FACTORS`] until a field meets
/// the margins, each replacing `kept` when it [`Attempt::beats`] it. A paper field is fitted
/// once (its fit does not depend on the margins' inflation).
#[allow(clippy::too_many_arguments)]
fn fit_mode(
    problem: &mut WorkspaceProblem,
    mode: Mode,
    best_bound: f64,
    kept: &mut Option<Attempt>,
    mech: &Mechanism,
    spec: &Spec,
    settings: &FlowSettings,
    observer: &dyn Observer,
) -> Result<AfterMode, DesignError> {
    let m = mech.with_elbows(mode.elbows());
    let safe = problem.margins();
    // The mode's discrete field, decided once for all attempts (surface kind only), on the
    // rings the ranking already evaluated.
    let discrete = (spec.field == FieldKind::Surface).then(|| problem.mode_surface(mode));
    for (attempt_no, factor) in MARGIN_FACTORS.into_iter().enumerate() {
        let fit = FitSettings {
            margin_factor: factor,
            seed: spec.seed + attempt_no as u64,
            ..settings.fit
        };
        let field = match spec.field {
            FieldKind::Surface => {
                let Some((grid, Some(surface))) = &discrete else {
                    return Ok(AfterMode::Next);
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
                        slack: SURFACE_SLACK_STEP * (1 + attempt_no) as f64,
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
            EVALUATION_LEVELS,
        );
        let attempt = Attempt {
            mode,
            field,
            evaluation,
        };
        let met = attempt.met();
        if attempt.beats(kept.as_ref(), &spec.margins) {
            *kept = Some(attempt);
        }
        if spec.field == FieldKind::Paper {
            return Ok(AfterMode::Done);
        }
        if met {
            // Within the slack of the bound no tied mode can do better by more than it.
            let kept_index = kept.as_ref().map_or(f64::INFINITY, Attempt::max_index);
            return Ok(if kept_index <= best_bound * (1.0 + TIED_MODES_SLACK) {
                AfterMode::Done
            } else {
                AfterMode::Next
            });
        }
    }
    Ok(AfterMode::Next)
}

/// The delivered design of the kept attempt, with its reported bounds (the spec's margins, not
/// the inflated ones). The reported surface bound is for every field at most as steep as the
/// delivered one (the spec's rate or, where the polish's tolerance let the field be steeper,
/// its own), so that it bounds the delivered field too: pointwise ≤ ring-wise ≤ surface ≤
/// delivered. It is decided on [`FlowSettings::surface_check`]; the pointwise and ring-wise
/// bounds and the rate curve on [`FlowSettings::fine`].
fn designed(
    mech: &Mechanism,
    spec: &Spec,
    settings: &FlowSettings,
    attempt: Attempt,
    evaluations: usize,
) -> Designed {
    let Attempt {
        mode,
        field,
        evaluation,
    } = attempt;
    let m = mech.with_elbows(mode.elbows());
    let (n_x, n_z) = FIELD_RATE_GRID;
    let field_rate = field.max_torsion_rate(spec.xi_x_max, n_x, n_z);
    let surface_rate = spec.max_torsion_rate.max(field_rate);
    let (mut bounds, _) = ring_wise_bounds(
        &m,
        spec.xi_x_max,
        &settings.fine,
        &spec.margins,
        mode.signs,
        f64::INFINITY,
    );
    bounds.surface = WorkspaceProblem::new(
        &m,
        spec.xi_x_max,
        settings.surface_check,
        spec.margins,
        surface_rate,
    )
    .mode_surface(mode)
    .1
    .map(|s| s.level);
    let rate_curve = spec
        .problem(&m, settings.fine)
        .rate_curve(mode, &RATE_CURVE);
    let hardware = (!spec.hardware.is_empty()).then(|| {
        hardware_over_workspace(
            &m,
            &spec.hardware,
            &field,
            spec.xi_x_max,
            evaluation.finest_resolution(),
        )
    });
    // The proof over the continuous workspace, for a field the refined grid finds keeping
    // its margins (one that misses them on the grid needs no proof that it misses them).
    let certificate = settings
        .certify
        .filter(|_| evaluation.margins_met)
        .map(|c| {
            certify_workspace(
                &m,
                &field,
                spec.xi_x_max,
                &spec.margins,
                Some(mode.signs),
                &c,
            )
        });
    Designed {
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
        certificate,
    }
}
