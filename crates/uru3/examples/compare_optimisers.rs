//! Differential evolution (metaheuristics-nature) against CMA-ES (cmaes) on the design search,
//! same objective, same budget, three seeds each, two inclinations.
//!
//! `cargo run --release -p uru3 --example compare_optimisers`
//!
//! CMA-ES runs on the box normalised to [0, 1]ⁿ (start at its centre, step 0.3) with points
//! clamped into it; DE runs on the box itself. Both evaluate their populations in parallel.
use std::time::Instant;
use uru3::design::bounds::BoundResolution;
use uru3::design::optimisation::{minimise, DesignProblem, Goal, Silent, SolverSettings, Spec};

fn main() {
    let res = BoundResolution {
        n_rings: 8,
        n_z: 36,
        n_s: 72,
    };
    let budget = 1200;
    println!("xi_x_max  solver  seed  best objective  evaluations  seconds");
    for x in [0.9, 1.1] {
        let spec = Spec {
            xi_x_max: x,
            ..Spec::default()
        };
        let p = DesignProblem::new(spec, res, Goal::Bound);
        for seed in 1..=3u64 {
            let t = Instant::now();
            let m = minimise(
                &p,
                &SolverSettings {
                    population: 24,
                    budget,
                    local_budget: 0,
                    seed,
                },
                &Silent,
                None,
            );
            println!(
                "{x:>8}  DE      {seed:>4}  {:>14.5}  {:>11}  {:>7.1}",
                m.value,
                m.evaluations,
                t.elapsed().as_secs_f64()
            );
            let b = p.search_box().to_vec();
            let f = |u: &cmaes::DVector<f64>| {
                let x: Vec<f64> = u
                    .iter()
                    .zip(&b)
                    .map(|(v, [lo, hi])| lo + v.clamp(0.0, 1.0) * (hi - lo))
                    .collect();
                p.evaluate(&x).objective
            };
            let t = Instant::now();
            let r = cmaes::CMAESOptions::new(vec![0.5; b.len()], 0.3)
                .max_function_evals(budget)
                .seed(seed)
                .build(f)
                .unwrap()
                .run_parallel();
            let best = r.overall_best.map(|i| i.value).unwrap_or(f64::NAN);
            println!(
                "{x:>8}  CMA-ES  {seed:>4}  {best:>14.5}  {:>11}  {:>7.1}",
                budget,
                t.elapsed().as_secs_f64()
            );
        }
    }
}
