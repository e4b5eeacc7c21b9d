//! Optimum design (CONVENTIONS §5 design flow): the kinematic constants and working
//! mode whose surface bound — the least Max(ΔEmax) any continuous singularity-free field with the
//! rate limit can reach, decided exactly on the search grid ([`crate::design::surface`]) — is smallest,
//! subject to the specification. The ring-wise continuity bound screens the modes.
//!
//! The problem ([`DesignProblem`]), the solver (differential evolution from the
//! `metaheuristics-nature` crate, population evaluated in parallel through rayon, then a
//! deterministic compass refinement) and the observer ([`Observer`], for progress) are kept
//! apart. Every run is reproducible: a fixed seed, per-individual random streams, and objective
//! values that do not depend on thread timing.
//!
//! Design variables (rp = 1): `rb/rp`, `psi`, `l2/rp` (and `l3/rp` when asked, else `l3 = l2`),
//! and `zeta` when it is free. The working mode is searched exhaustively inside the objective
//! ([`crate::design::problem::WorkspaceProblem::best_mode`]).

use crate::design::bounds::{BoundResolution, Mode};
use crate::design::problem::WorkspaceProblem;
use crate::model::field::FieldKind;
use crate::model::hardware::Hardware;
use crate::model::mechanism::{Elbow, Mechanism};
use crate::model::modes::Margins;
use metaheuristics_nature as mh;
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// The application's specification (`[spec]` of a spec file): what the design must achieve.
/// Angles in radians.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Spec {
    /// Largest inclination of the workspace.
    pub xi_x_max: f64,
    /// Elevation of the joint-5 axes (places O relative to the platform).
    pub zeta: f64,
    /// When given, `zeta` is free within this range instead of fixed.
    pub zeta_range: Option<(f64, f64)>,
    /// Least `rb/rp` (default 0.5).
    pub min_base_ratio: f64,
    /// Least platform-centre height over `rp` (default 1).
    pub min_height_ratio: f64,
    /// Margins on `|det Q|`, `|det M|`, `|w1 × w5|` (default 0.05 each).
    pub margins: Margins,
    /// Optimise `l3/rp` separately from `l2/rp` (default: `l3 = l2`).
    pub separate_l3: bool,
    /// Field form.
    pub field: FieldKind,
    /// Rate limit of the field: largest rate of torsion per radian of tool-axis motion (rad/rad),
    /// the continuity the surface bound and the delivered field respect.
    pub max_torsion_rate: f64,
    /// Objective evaluations of the global search.
    pub budget: usize,
    /// Random seed.
    pub seed: u64,
    /// The hardware the design must keep (lengths in units of rp; nothing checked by
    /// default): its joint ranges constrain every candidate and field, its clearance the
    /// delivered design ([`crate::design::flow`]).
    #[serde(skip_serializing_if = "Hardware::is_empty")]
    pub hardware: Hardware,
}

impl Spec {
    /// The bound problem of `mech` for this spec on grid `res`: its workspace (`xi_x_max`), its
    /// margins as they are (a search passes a spec whose margins are already inflated) and its
    /// torsion-rate limit.
    pub fn problem(&self, mech: &Mechanism, res: BoundResolution) -> WorkspaceProblem {
        WorkspaceProblem::new(
            mech,
            self.xi_x_max,
            res,
            self.margins,
            self.max_torsion_rate,
        )
    }
}

impl Default for Spec {
    /// The paper's case: `xi_x_max = 1.3`, `zeta = 0`, `rb/rp ≥ 0.5`, height ≥ rp.
    fn default() -> Self {
        Self {
            xi_x_max: 1.3,
            zeta: 0.0,
            zeta_range: None,
            min_base_ratio: 0.5,
            min_height_ratio: 1.0,
            margins: Margins::default(),
            separate_l3: false,
            field: FieldKind::Surface,
            max_torsion_rate: DEFAULT_MAX_TORSION_RATE,
            budget: 1200,
            seed: 1,
            hardware: Hardware::default(),
        }
    }
}

/// Upper limits of the search box (lower limits come from the spec where it sets them).
const MAX_BASE_RATIO: f64 = 3.0;
const PSI_RANGE: [f64; 2] = [0.05, 1.52];
const LINK_RANGE: [f64; 2] = [0.3, 4.0];

/// Default rate limit of the field, rad of torsion per rad of tool-axis motion (README: the
/// price of smoothness, measured).
pub const DEFAULT_MAX_TORSION_RATE: f64 = 2.0;

/// Resolution of the reach (rad): 0.01 rad, the precision to which every reach is bisected
/// and floored ([`floor_to_tolerance`]).
pub const REACH_TOLERANCE: f64 = 0.01;

/// Objective values above this are infeasible designs (penalties).
pub const INFEASIBLE: f64 = 1e3;

/// A candidate's evaluation.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Candidate {
    /// The design (rp = 1), with the elbows of its best mode.
    pub mechanism: Option<Mechanism>,
    /// Its best working mode.
    pub mode: Option<Mode>,
    /// Ring-wise continuity bound of its mode at the search resolution; `None` if infeasible.
    pub continuity_bound: Option<f64>,
    /// Surface bound at the search resolution (the objective); `None` if infeasible.
    pub surface_bound: Option<f64>,
    /// When infeasible, how far a continuous field reaches (rad).
    pub reach: f64,
    /// The objective value (the bound, or a penalty ≥ [`INFEASIBLE`]).
    pub objective: f64,
}

/// What to minimise.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Goal {
    /// The surface bound at `xi_x_max`; an infeasible design scores
    /// `INFEASIBLE·(2 − reach/xi_x_max)`, so a search that finds no feasible design maximises
    /// the reach of a continuous field instead.
    Bound,
    /// Maximise the reach of a continuous field, to [`REACH_TOLERANCE`] (objective
    /// `xi_x_max − reach`, 0 when the whole workspace is reached).
    Reach,
}

/// The design problem: spec, search box, bound grid and goal.
#[derive(Debug, Clone)]
pub struct DesignProblem {
    spec: Spec,
    resolution: BoundResolution,
    goal: Goal,
    bounds: Vec<[f64; 2]>,
}

impl DesignProblem {
    /// Set up the problem.
    pub fn new(spec: Spec, resolution: BoundResolution, goal: Goal) -> Self {
        let mut bounds = vec![
            [
                spec.min_base_ratio,
                MAX_BASE_RATIO.max(2.0 * spec.min_base_ratio),
            ],
            PSI_RANGE,
            LINK_RANGE,
        ];
        if spec.separate_l3 {
            bounds.push(LINK_RANGE);
        }
        if let Some((lo, hi)) = spec.zeta_range {
            bounds.push([lo, hi]);
        }
        Self {
            spec,
            resolution,
            goal,
            bounds,
        }
    }

    /// The spec.
    pub fn spec(&self) -> &Spec {
        &self.spec
    }

    /// The search box, one `[lower, upper]` per variable.
    pub fn search_box(&self) -> &[[f64; 2]] {
        &self.bounds
    }

    /// The mechanism (rp = 1, elbows +1) of variable vector `u`, and its height shortfall
    /// `max(0, min_height − (rb tan psi + tan zeta))`.
    pub fn decode(&self, u: &[f64]) -> (Option<Mechanism>, f64) {
        let rb = u[0];
        let psi = u[1];
        let l2 = u[2];
        let mut k = 3;
        let l3 = if self.spec.separate_l3 {
            k += 1;
            u[3]
        } else {
            l2
        };
        let zeta = if self.spec.zeta_range.is_some() {
            u[k]
        } else {
            self.spec.zeta
        };
        let height = rb * psi.tan() + zeta.tan();
        let shortfall = (self.spec.min_height_ratio - height).max(0.0);
        (
            Mechanism::try_new(1.0, rb, psi, zeta, l2, l3, [Elbow::Plus; 3])
                .ok()
                .map(|m| self.spec.hardware.applied_to(&m)),
            shortfall,
        )
    }

    /// Evaluate one variable vector.
    pub fn evaluate(&self, u: &[f64]) -> Candidate {
        let (mech, shortfall) = self.decode(u);
        let infeasible_geometry = Candidate {
            mechanism: mech,
            mode: None,
            continuity_bound: None,
            surface_bound: None,
            reach: 0.0,
            objective: 2.0 * INFEASIBLE * (1.0 + shortfall),
        };
        let Some(mech) = mech else {
            return infeasible_geometry;
        };
        if shortfall > 0.0 {
            return infeasible_geometry;
        }
        if self.goal == Goal::Reach {
            let reach = self
                .spec
                .problem(&mech, self.resolution)
                .reach(REACH_TOLERANCE);
            return Candidate {
                mechanism: Some(mech),
                mode: None,
                continuity_bound: None,
                surface_bound: None,
                reach,
                objective: self.spec.xi_x_max - reach,
            };
        }
        let search = self
            .spec
            .problem(&mech, self.resolution)
            .best_mode_or_reach(REACH_TOLERANCE);
        match search.best {
            Some(b) => Candidate {
                mechanism: Some(mech.with_elbows(b.mode.elbows())),
                mode: Some(b.mode),
                continuity_bound: Some(b.ring_wise),
                surface_bound: Some(b.surface),
                reach: self.spec.xi_x_max,
                objective: b.surface,
            },
            None => {
                // Infeasible: how far does a continuous field reach? (to REACH_TOLERANCE)
                let reach = search.reach;
                Candidate {
                    mechanism: Some(mech),
                    mode: None,
                    continuity_bound: None,
                    surface_bound: None,
                    reach,
                    objective: INFEASIBLE * (2.0 - reach / self.spec.xi_x_max),
                }
            }
        }
    }
}

impl mh::Bounded for DesignProblem {
    fn bound(&self) -> &[[f64; 2]] {
        &self.bounds
    }
}

impl mh::ObjFunc for DesignProblem {
    type Ys = f64;
    fn fitness(&self, xs: &[f64]) -> f64 {
        self.evaluate(xs).objective
    }
}

/// Told about progress of a search; called from the solver's thread.
pub trait Observer: Sync {
    /// A new stage of the run begins (a short name for progress displays).
    fn stage(&self, _name: &str) {}
    /// `done` of `total` evaluations so far, best objective `best`.
    fn observe(&self, done: usize, total: usize, best: f64);
}

/// An observer that ignores everything.
pub struct Silent;

impl Observer for Silent {
    fn observe(&self, _: usize, _: usize, _: f64) {}
}

/// Settings of the solver.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolverSettings {
    /// Population of differential evolution.
    pub population: usize,
    /// Objective evaluations of the global stage (population × generations, rounded up).
    pub budget: usize,
    /// Evaluations of the local compass refinement after it.
    pub local_budget: usize,
    /// Seed.
    pub seed: u64,
}

impl SolverSettings {
    /// The design flow's solver for a spec: its budget and seed, the given population, and a
    /// compass refinement of `local_budget` evaluations but at most a quarter of the budget.
    pub fn for_spec(population: usize, local_budget: usize, spec: &Spec) -> Self {
        Self {
            population,
            budget: spec.budget,
            local_budget: local_budget.min(spec.budget / 4),
            seed: spec.seed,
        }
    }
}

/// The outcome of a search.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Minimum {
    /// Best variable vector.
    pub x: Vec<f64>,
    /// Its objective value.
    pub value: f64,
    /// Objective evaluations used.
    pub evaluations: usize,
}

/// A problem with its evaluations counted (the count never feeds back into the search).
struct Counted<'a, P> {
    inner: &'a P,
    count: std::sync::Arc<AtomicUsize>,
}

impl<P> Clone for Counted<'_, P> {
    fn clone(&self) -> Self {
        Self {
            inner: self.inner,
            count: self.count.clone(),
        }
    }
}

impl<P: mh::Bounded> mh::Bounded for Counted<'_, P> {
    fn bound(&self) -> &[[f64; 2]] {
        self.inner.bound()
    }
}

impl<P: mh::ObjFunc<Ys = f64>> mh::ObjFunc for Counted<'_, P> {
    type Ys = f64;
    fn fitness(&self, xs: &[f64]) -> f64 {
        self.count.fetch_add(1, Ordering::Relaxed);
        self.inner.fitness(xs)
    }
}

/// Minimise a bounded objective: differential evolution (the crate's DE/best/1, F = 0.6,
/// CR = 0.9) over the box, population evaluated in parallel, then a deterministic compass search
/// from its best point with step halving. With `start`, the first population is drawn around it
/// (normal, 10 % of the box width) instead of uniformly over the box.
pub fn minimise<P>(
    problem: &P,
    settings: &SolverSettings,
    observer: &dyn Observer,
    start: Option<&[f64]>,
) -> Minimum
where
    P: mh::ObjFunc<Ys = f64>,
{
    let pop = settings.population.max(5);
    let generations = settings.budget.div_ceil(pop).saturating_sub(1) as u64;
    let total = pop * (generations as usize + 1) + settings.local_budget;
    let count = std::sync::Arc::new(AtomicUsize::new(0));
    let counted = Counted {
        inner: problem,
        count: count.clone(),
    };
    let spread: Vec<f64> = problem
        .bound()
        .iter()
        .map(|[lo, hi]| 0.1 * (hi - lo))
        .collect();
    let pool = match start {
        Some(mean) => mh::Pool::Func(mh::gaussian_pool(mean, &spread)),
        None => mh::Pool::Func(mh::uniform_pool()),
    };
    let solver = mh::Solver::build(mh::De::default(), counted.clone())
        .seed(settings.seed)
        .pop_num(pop)
        .init_pool(pool)
        .task(move |ctx| ctx.gen >= generations)
        .callback(|ctx| observer.observe(count.load(Ordering::Relaxed), total, ctx.best.get_eval()))
        .solve();
    let mut x = solver.as_best_xs().to_vec();
    let mut best = *solver.as_best_fit();
    let bounds = problem.bound().to_vec();
    let mut step: Vec<f64> = bounds.iter().map(|[lo, hi]| (hi - lo) * 0.02).collect();
    let mut used = 0;
    while used < settings.local_budget && step.iter().any(|s| *s > 1e-6) {
        // This round's probes in the compass's order (each direction up, then down; a probe
        // the box clamps back onto `x` is skipped), as many as the budget has left. The
        // sequential compass takes the first that improves; probes are evaluated a few at a
        // time in parallel (one per thread) and scanned in that order, so the path is the
        // sequential one: the probes after the first improving one are look-ahead it does not
        // take, and are not counted.
        let probes: Vec<Vec<f64>> = (0..x.len())
            .flat_map(|d| [(d, 1.0), (d, -1.0)])
            .filter_map(|(d, sign)| {
                let mut y = x.clone();
                y[d] = (y[d] + sign * step[d]).clamp(bounds[d][0], bounds[d][1]);
                (y[d] != x[d]).then_some(y)
            })
            .take(settings.local_budget - used)
            .collect();
        let mut improved = false;
        for chunk in probes.chunks(rayon::current_num_threads().max(1)) {
            let values: Vec<f64> = chunk
                .par_iter()
                .map(|y| mh::ObjFunc::fitness(problem, y))
                .collect();
            match values.iter().position(|&v| v < best) {
                Some(i) => {
                    used += i + 1;
                    x = chunk[i].clone();
                    best = values[i];
                    improved = true;
                    break;
                }
                None => used += chunk.len(),
            }
        }
        if !improved {
            step.iter_mut().for_each(|s| *s *= 0.5);
        }
        observer.observe(count.load(Ordering::Relaxed) + used, total, best);
    }
    Minimum {
        x,
        value: best,
        evaluations: count.load(Ordering::Relaxed) + used,
    }
}

/// The outcome of [`search_reach`].
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ReachSearch {
    /// The design that reaches furthest (rp = 1); `None` when no candidate had a valid geometry.
    pub mechanism: Option<Mechanism>,
    /// Its reach on the search grid (rad).
    pub search_reach: f64,
    /// Its reach confirmed by [`WorkspaceProblem::reach`] on the confirmation grid, floored to
    /// [`REACH_TOLERANCE`] (rad); `None` without a mechanism.
    pub reach: Option<f64>,
    /// Objective evaluations of the search.
    pub evaluations: usize,
}

/// Floor an inclination to [`REACH_TOLERANCE`] (a whole number of hundredths, printed cleanly).
pub fn floor_to_tolerance(x: f64) -> f64 {
    let k = (x / REACH_TOLERANCE + 1e-9).floor();
    (k * REACH_TOLERANCE * 1e9).round() / 1e9
}

/// How far a continuous singularity-free field can reach for the best design of `spec`, up to
/// `spec.xi_x_max`: a [`Goal::Reach`] search on the `search` grid (every spec setting applies,
/// margins as given: inflate them first where the caller's flow does), then the best design's
/// reach checked on the `confirm` grid (denser rings than the search's, so that the answer
/// does not depend on where the search's rings fell).
pub fn search_reach(
    spec: &Spec,
    search: BoundResolution,
    confirm: &BoundResolution,
    solver: &SolverSettings,
    observer: &dyn Observer,
) -> ReachSearch {
    let p = DesignProblem::new(spec.clone(), search, Goal::Reach);
    let m = minimise(&p, solver, observer, None);
    let best = p.evaluate(&m.x);
    // A geometry that breaks the spec (height, or no mechanism) scores a penalty: no design.
    let mechanism = best.mechanism.filter(|_| best.objective < INFEASIBLE);
    let reach = mechanism
        .map(|mech| floor_to_tolerance(spec.problem(&mech, *confirm).reach(REACH_TOLERANCE)));
    ReachSearch {
        mechanism,
        search_reach: best.reach,
        reach,
        evaluations: m.evaluations,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reach_floors_to_whole_hundredths() {
        assert_eq!(floor_to_tolerance(1.2399999), 1.23);
        assert_eq!(floor_to_tolerance(1.23), 1.23);
        assert_eq!(format!("{:?}", floor_to_tolerance(0.7)), "0.7");
        assert_eq!(floor_to_tolerance(0.0), 0.0);
    }

    /// The solver (global stage and compass refinement) finds the known minimum of a small
    /// synthetic problem: a shifted, scaled sphere plus a kink.
    #[test]
    fn minimise_finds_known_minimum_of_synthetic_problem() {
        struct Bowl {
            b: Vec<[f64; 2]>,
        }
        impl mh::Bounded for Bowl {
            fn bound(&self) -> &[[f64; 2]] {
                &self.b
            }
        }
        impl mh::ObjFunc for Bowl {
            type Ys = f64;
            fn fitness(&self, x: &[f64]) -> f64 {
                2.0 + (x[0] - 0.7).powi(2) + (x[1] - 1.1).abs() + 3.0 * (x[2] - 2.0).powi(2)
            }
        }
        let p = Bowl {
            b: vec![[0.5, 3.0], PSI_RANGE, LINK_RANGE],
        };
        let settings = SolverSettings {
            population: 16,
            budget: 800,
            local_budget: 300,
            seed: 3,
        };
        let m = minimise(&p, &settings, &Silent, None);
        assert!((m.value - 2.0).abs() < 1e-6, "{m:?}");
        assert!(
            (m.x[0] - 0.7).abs() < 1e-3
                && (m.x[1] - 1.1).abs() < 1e-6
                && (m.x[2] - 2.0).abs() < 1e-3,
            "{m:?}"
        );
        assert!(m.evaluations <= 800 + 300);
        // Same seed, same answer to the last digit, and the same on any number of threads:
        // with one the compass probes one at a time, with more it looks ahead in parallel and
        // takes the same path.
        assert_eq!(minimise(&p, &settings, &Silent, None), m);
        for threads in [1, 2, 3, 5] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            assert_eq!(
                pool.install(|| minimise(&p, &settings, &Silent, None)),
                m,
                "{threads} threads"
            );
        }
    }
}
