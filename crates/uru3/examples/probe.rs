//! Probe the design objective: time one evaluation and run a small search.
//! `cargo run --release -p uru3 --example probe -- XI_X_MAX [BUDGET]`
use std::time::Instant;
use uru3::bounds::BoundResolution;
use uru3::optimisation::{minimise, DesignProblem, Goal, Silent, SolverSettings, Spec};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let x: f64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(0.9);
    let budget: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(600);
    let spec = Spec {
        xi_x_max: x,
        ..Spec::default()
    };
    let res = BoundResolution {
        n_rings: 8,
        n_z: 36,
        n_s: 72,
    };
    let p = DesignProblem::new(spec.clone(), res, Goal::Bound);
    let t = Instant::now();
    let n = 20;
    let mut vals = vec![];
    for i in 0..n {
        let u = [
            0.5 + 0.1 * i as f64,
            0.4 + 0.05 * i as f64,
            1.0 + 0.1 * i as f64,
        ];
        vals.push(p.evaluate(&u).objective);
    }
    println!(
        "{:.2} ms per evaluation; {:?}",
        t.elapsed().as_secs_f64() * 1e3 / n as f64,
        vals
    );
    let t = Instant::now();
    let m = minimise(
        &p,
        &SolverSettings {
            population: 24,
            budget,
            local_budget: 100,
            seed: 1,
        },
        &Silent,
        None,
    );
    let c = p.evaluate(&m.x);
    println!(
        "search {:.1} s, {} evals: x = {:?} objective {} mode {:?}",
        t.elapsed().as_secs_f64(),
        m.evaluations,
        m.x,
        m.value,
        c.mode
    );
    let pr = DesignProblem::new(spec, res, Goal::Reach);
    let t = Instant::now();
    let m = minimise(
        &pr,
        &SolverSettings {
            population: 24,
            budget,
            local_budget: 60,
            seed: 1,
        },
        &Silent,
        None,
    );
    println!(
        "reach search {:.1} s: x = {:?} reach {}",
        t.elapsed().as_secs_f64(),
        m.x,
        x - m.value
    );
}
