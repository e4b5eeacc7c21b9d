//! Optimum design (CONVENTIONS §5 design flow): the kinematic constants and working
//! mode whose surface bound — the least Max(ΔEmax) any continuous singularity-free field with the
//! rate limit can reach, decided exactly on the search grid ([`crate::design::surface`]) — is smallest,
//! subject to the specification. The ring-wise continuity bound screens the modes.
//!
//! The problem ([`DesignProblem`]), the solver (differential evolution on the
//! `metaheuristics-nature` crate's random streams — its `De` step for step, population evaluated
//! in parallel through rayon — then a deterministic compass refinement) and the observer
//! ([`Observer`], for progress) are kept apart. Every run is reproducible: a fixed seed,
//! per-individual random streams, and objective values that do not depend on thread timing.
//! The solver tells the objective what each evaluation must beat ([`Screened`]): a trial that
//! cannot beat the individual it would replace is dropped as soon as that is known (its reach
//! bisection stopped, its modes' surface bounds decided below the value), and the path is the
//! same as with every evaluation finished (tests).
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
        self.candidate(u, f64::INFINITY)
    }

    /// [`Self::evaluate`] where only an objective below `threshold` matters
    /// ([`Screened::fitness_below`]): a candidate whose objective is `≥ threshold` may come
    /// back with an objective `≥ threshold` that is not its own (and its other fields
    /// unfinished); below it, everything is exact. The reach's bisection stops once its upper
    /// end scores `≥ threshold`, the modes' surface bounds are decided below `threshold`.
    fn candidate(&self, u: &[f64], threshold: f64) -> Candidate {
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
            let score = |reach: f64| self.spec.xi_x_max - reach;
            let reach = self
                .spec
                .problem(&mech, self.resolution)
                .reach_screened(REACH_TOLERANCE, |above| score(above) >= threshold);
            return Candidate {
                mechanism: Some(mech),
                mode: None,
                continuity_bound: None,
                surface_bound: None,
                reach,
                objective: score(reach),
            };
        }
        let score = |reach: f64| INFEASIBLE * (2.0 - reach / self.spec.xi_x_max);
        let search = self
            .spec
            .problem(&mech, self.resolution)
            .best_mode_or_reach_screened(REACH_TOLERANCE, threshold, |above| {
                score(above) >= threshold
            });
        match search.best {
            Some(b) => Candidate {
                mechanism: Some(mech.with_elbows(b.mode.elbows())),
                mode: Some(b.mode),
                continuity_bound: Some(b.ring_wise),
                surface_bound: Some(b.surface),
                reach: self.spec.xi_x_max,
                objective: b.surface,
            },
            // Screened out (a finite threshold only): some mode has a surface bound, none
            // below the threshold.
            None if search.reach >= self.spec.xi_x_max => Candidate {
                mechanism: Some(mech),
                mode: None,
                continuity_bound: None,
                surface_bound: None,
                reach: search.reach,
                objective: score(search.reach).max(threshold),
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
                    objective: score(reach),
                }
            }
        }
    }
}

impl Screened for DesignProblem {
    fn fitness_below(&self, xs: &[f64], threshold: f64) -> f64 {
        self.candidate(xs, threshold).objective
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

/// An objective [`minimise`] can tell which values matter: differential evolution keeps a
/// trial only when it scores below the individual it would replace, and the compass a probe only
/// when it scores below the best, so an objective that can tell early that a point scores no
/// better may skip the rest of its work. The search's path is the same either way.
pub trait Screened: mh::ObjFunc<Ys = f64> {
    /// The objective at `xs` when it is below `threshold`; otherwise any value `≥ threshold`
    /// (by default the objective itself).
    fn fitness_below(&self, xs: &[f64], threshold: f64) -> f64 {
        let _ = threshold;
        self.fitness(xs)
    }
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

impl<P: Screened> Screened for Counted<'_, P> {
    fn fitness_below(&self, xs: &[f64], threshold: f64) -> f64 {
        self.count.fetch_add(1, Ordering::Relaxed);
        self.inner.fitness_below(xs, threshold)
    }
}

/// The crate's differential evolution DE/best/1 with continued crossover (`mh::De::default()`:
/// F = 0.6, CR = 0.9), its random streams drawn in the same order, so the same path for a seed,
/// but each trial evaluated with [`Screened::fitness_below`] the value of the individual it
/// would replace (which `mh::Solver` cannot pass on). `pop` individuals drawn uniformly over the
/// box, or normally about `start` with standard deviations `spread` (not clamped: the crate's
/// `gaussian_pool`), evaluated in parallel; `generations` generations; `observe` is called with
/// the best value before each generation and after the last. Returns the best point and value.
fn differential_evolution<P: Screened>(
    problem: &P,
    pop: usize,
    generations: u64,
    seed: u64,
    start: Option<(&[f64], &[f64])>,
    mut observe: impl FnMut(f64),
) -> (Vec<f64>, f64) {
    use mh::random::{Rng, SeedOpt};
    // The crate's defaults (its default strategy, DE/best/1 with continued crossover, is the one
    // written out below).
    let mh::De { f, cross, .. } = mh::De::default();
    let bounds = problem.bound();
    let dim = bounds.len();
    let range = |s: usize| bounds[s][0]..=bounds[s][1];
    let mut rng = Rng::new(SeedOpt::U64(seed));
    let mut pool: Vec<Vec<f64>> = (0..pop)
        .map(|_| {
            (0..dim)
                .map(|s| match start {
                    Some((mean, spread)) => rng.normal(mean[s], spread[s]),
                    None => rng.range(range(s)),
                })
                .collect()
        })
        .collect();
    let mut pool_y: Vec<f64> = pool.par_iter().map(|x| problem.fitness(x)).collect();
    // The best so far: the first, then each strictly better one in order.
    let better = |best: &mut (Vec<f64>, f64), x: &[f64], y: f64| {
        if y < best.1 {
            *best = (x.to_vec(), y);
        }
    };
    let mut best = (pool[0].clone(), pool_y[0]);
    for (x, &y) in pool.iter().zip(&pool_y).skip(1) {
        better(&mut best, x, y);
    }
    let mut generation = 0;
    loop {
        observe(best.1);
        if generation >= generations {
            break;
        }
        generation += 1;
        let streams = rng.stream(pop);
        let (old, leader) = (&pool, &best.0);
        let kept: Vec<Option<(Vec<f64>, f64)>> = streams
            .into_par_iter()
            .zip(pool.par_iter().zip(&pool_y))
            .map(|(mut rng, (xs, &ys))| {
                let [v0, v1]: [usize; 2] = rng.array(0..pop);
                let mut trial = xs.clone();
                for (i, s) in (0..dim).cycle().skip(rng.ub(dim)).take(dim).enumerate() {
                    // At least one variable is changed.
                    if i >= 1 && !rng.maybe(cross) {
                        break;
                    }
                    trial[s] = rng.clamp(leader[s] + f * (old[v0][s] - old[v1][s]), range(s));
                }
                let y = problem.fitness_below(&trial, ys);
                (y < ys).then_some((trial, y))
            })
            .collect();
        for (i, k) in kept.into_iter().enumerate() {
            if let Some((x, y)) = k {
                better(&mut best, &x, y);
                pool[i] = x;
                pool_y[i] = y;
            }
        }
    }
    best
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
    P: Screened,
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
    let (mut x, mut best) = differential_evolution(
        &counted,
        pop,
        generations,
        settings.seed,
        start.map(|mean| (mean, spread.as_slice())),
        |best| observer.observe(count.load(Ordering::Relaxed), total, best),
    );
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
                .map(|y| problem.fitness_below(y, best))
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

    /// A multimodal test function on a box (Rastrigin-like, shifted), without screening.
    struct Bumps {
        b: Vec<[f64; 2]>,
    }
    impl mh::Bounded for Bumps {
        fn bound(&self) -> &[[f64; 2]] {
            &self.b
        }
    }
    impl mh::ObjFunc for Bumps {
        type Ys = f64;
        fn fitness(&self, x: &[f64]) -> f64 {
            x.iter()
                .enumerate()
                .map(|(i, v)| {
                    let t = v - 0.3 * i as f64;
                    t * t - 0.5 * (5.0 * t).cos()
                })
                .sum()
        }
    }
    impl Screened for Bumps {}

    /// Our differential evolution is the crate's: on a multimodal function in 2–5 variables,
    /// several populations, generations and seeds, uniform and normal first populations, the
    /// same best point and value, bit for bit, as `mh::Solver` with `mh::De::default()`.
    #[test]
    fn differential_evolution_follows_the_crates_path() {
        for (dim, pop, generations, seed) in [(2, 5, 3, 1), (3, 12, 20, 7), (5, 24, 40, 42)] {
            let p = Bumps {
                b: (0..dim)
                    .map(|i| [-1.0 - i as f64, 2.0 + 0.5 * i as f64])
                    .collect(),
            };
            let mean: Vec<f64> = (0..dim).map(|i| 0.1 * i as f64).collect();
            let spread = vec![0.4; dim];
            for start in [None, Some((mean.as_slice(), spread.as_slice()))] {
                let pool = match start {
                    Some((m, s)) => mh::Pool::Func(mh::gaussian_pool(m, s)),
                    None => mh::Pool::Func(mh::uniform_pool()),
                };
                let crate_de = mh::Solver::build(mh::De::default(), Bumps { b: p.b.clone() })
                    .seed(seed)
                    .pop_num(pop)
                    .init_pool(pool)
                    .task(move |ctx| ctx.gen >= generations)
                    .solve();
                let mut observed = 0;
                let ours =
                    differential_evolution(&p, pop, generations, seed, start, |_| observed += 1);
                assert_eq!(
                    ours.0,
                    crate_de.as_best_xs(),
                    "{dim} {pop} {generations} {seed}"
                );
                assert_eq!(ours.1.to_bits(), crate_de.as_best_fit().to_bits());
                assert_eq!(observed, generations + 1);
            }
        }
    }

    /// A design problem that does not screen: the same objective, evaluated in full.
    struct Unscreened<'a>(&'a DesignProblem);
    impl mh::Bounded for Unscreened<'_> {
        fn bound(&self) -> &[[f64; 2]] {
            self.0.search_box()
        }
    }
    impl mh::ObjFunc for Unscreened<'_> {
        type Ys = f64;
        fn fitness(&self, x: &[f64]) -> f64 {
            self.0.evaluate(x).objective
        }
    }
    impl Screened for Unscreened<'_> {}

    /// Screening changes nothing but the work: below its threshold a screened objective is
    /// the objective's bits, at or above it at least the threshold (random design vectors, and
    /// thresholds just below, at and above their objective, on a workspace within and one
    /// beyond the designs' reach, both goals, and with `zeta` free); and the search with
    /// screening takes the path of the search without it (the same minimum, evaluations
    /// counted alike).
    #[test]
    fn screening_keeps_the_search_path() {
        use rand::{Rng, SeedableRng};
        let res = BoundResolution {
            n_rings: 4,
            n_z: 12,
            n_s: 24,
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(30);
        let (mut below, mut above, mut screened) = (0, 0, 0);
        for (xi_x_max, goal, free) in [
            (0.6, Goal::Bound, false),
            (1.5, Goal::Bound, false),
            (1.5, Goal::Reach, false),
            (1.0, Goal::Bound, true),
        ] {
            let spec = Spec {
                xi_x_max,
                zeta_range: free.then_some((-0.5, 0.5)),
                budget: 60,
                ..Spec::default()
            };
            let p = DesignProblem::new(spec.clone(), res, goal);
            for _ in 0..25 {
                let u: Vec<f64> = p
                    .search_box()
                    .iter()
                    .map(|[lo, hi]| rng.gen_range(*lo..*hi))
                    .collect();
                let exact = p.evaluate(&u).objective;
                let spread = exact.abs().max(1.0) * 0.05;
                for t in [exact - spread, exact, exact + spread, f64::INFINITY] {
                    let got = p.fitness_below(&u, t);
                    if exact < t {
                        assert_eq!(got.to_bits(), exact.to_bits(), "{u:?} below {t}");
                        below += 1;
                    } else {
                        assert!(got >= t, "{u:?}: {got} under the threshold {t}");
                        above += 1;
                        screened += usize::from(got.to_bits() != exact.to_bits());
                    }
                }
            }
            let settings = SolverSettings::for_spec(8, 12, &spec);
            assert_eq!(
                minimise(&p, &settings, &Silent, None),
                minimise(&Unscreened(&p), &settings, &Silent, None),
                "{xi_x_max} {goal:?}"
            );
        }
        assert!(below > 100 && above > 100, "{below} below, {above} above");
        // Some evaluations did stop early (their value is not their objective).
        assert!(screened > 10, "only {screened} evaluations screened out");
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
        impl Screened for Bowl {}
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
