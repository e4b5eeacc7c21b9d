//! The calibration's targets, measured: prototypes of a design (default `examples/optimum.toml`)
//! with its tolerances, orientation noise 1e-5 rad, marker noise 1e-6·rp, three markers of
//! known coordinates, N planned poses (default 60) and 20 held-out ones, over many seeds
//! (default 100). Prints, per run and in total: the share of identified combinations within 3σ
//! of the truth, the held-out orientation error after compensation over the noise floor, O's
//! predicted displacement against the true one, the time of one calibration, and the planned
//! against the random poses' worst standard error; with `--outliers K`, K gross errors of 1°.
//!
//! `cargo run --release -p uru3 --example calibration_targets -- [DESIGN] [--seeds N] [--n N] [--outliers K]`

use std::time::Instant;
use uru3::calibration::identification::{calibrate, CalibrationOptions};
use uru3::calibration::plan::{plan, PlanOptions};
use uru3::calibration::prototype::{simulate, PrototypeOptions};
use uru3::calibration::verification::verify;
use uru3::io::design_file::DesignFile;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut path = "examples/optimum.toml".to_string();
    let (mut seeds, mut n, mut outliers) = (100u64, 60usize, 0usize);
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = || it.next().ok_or(format!("{a} needs a value")).cloned();
        match a.as_str() {
            "--seeds" => seeds = value()?.parse()?,
            "--n" => n = value()?.parse()?,
            "--outliers" => outliers = value()?.parse()?,
            p => path = p.to_string(),
        }
    }
    let design = DesignFile::load(std::path::Path::new(&path))?;
    let mech = design.mechanism;
    let tol = design.tolerance;
    let field = design.field.ok_or("the design has no field")?;
    let xi_x_max = design
        .workspace
        .ok_or("the design has no workspace")?
        .xi_x_max;
    let popts = PrototypeOptions::for_design(&mech);
    let plan_opts = PlanOptions::measuring(&popts, n + 20);
    let fit_plan = plan(
        &mech,
        &tol,
        &field,
        xi_x_max,
        &PlanOptions {
            n,
            ..plan_opts.clone()
        },
    )?;
    let worst = |q: &uru3::calibration::observability::DesignQuality| {
        q.worst_standard_error
            .as_ref()
            .map_or(f64::INFINITY, |s| s.value)
    };
    println!(
        "plan: {} candidates, {} identified; worst standard error (tolerances) planned {:.4} random {:.4} (ratio {:.2}); O1 {:.3e} vs {:.3e}",
        fit_plan.candidates,
        fit_plan.identified,
        worst(&fit_plan.planned),
        worst(&fit_plan.random),
        worst(&fit_plan.random) / worst(&fit_plan.planned),
        fit_plan.planned.indices.o1,
        fit_plan.random.indices.o1
    );
    // Held-out poses: the random baseline of a larger plan, outside the planned ones.
    let held: Vec<_> = plan(&mech, &tol, &field, xi_x_max, &plan_opts)?
        .random_poses
        .into_iter()
        .filter(|p| !fit_plan.poses.contains(p))
        .take(20)
        .collect();
    let (mut within, mut total, mut runs_all_within) = (0usize, 0usize, 0usize);
    let (mut worst_floor, mut worst_center, mut worst_time) = (0.0f64, 0.0f64, 0.0f64);
    let mut outliers_found = 0usize;
    for seed in 1..=seeds {
        let mut po = popts.clone();
        po.seed = seed;
        po.outliers = outliers;
        let p = simulate(&mech, &tol, &fit_plan.poses, &po)?;
        let mut opts = CalibrationOptions::for_design(&mech);
        opts.markers = Some(po.markers.clone());
        let t = Instant::now();
        let c = calibrate(&mech, &tol, &p.measurements, &opts)?;
        let dt = t.elapsed().as_secs_f64();
        let here = c
            .identified
            .iter()
            .filter(|i| {
                ((i.estimate - i.combination.value(&p.truth)) / i.standard_error).abs() <= 3.0
            })
            .count();
        total += c.identified.len();
        within += here;
        runs_all_within += usize::from(here == c.identified.len());
        let found: Vec<usize> = c.outliers.iter().map(|o| o.row).collect();
        outliers_found += usize::from(found == p.outlier_rows);
        let v = verify(&mech, &tol, &p.truth, &c.errors, &held)?;
        let floor = v.rms_orientation_after / (po.sigma_orientation * 3f64.sqrt());
        let center = v.max_center_miss / v.max_center_true;
        worst_floor = worst_floor.max(floor);
        worst_center = worst_center.max(center);
        worst_time = worst_time.max(dt);
        println!(
            "seed {seed}: {} identified, {} within 3σ; outliers {:?} (true {:?}); after/floor {:.2}; O miss {:.2} %; {} evaluations; {:.3} s",
            c.identified.len(),
            here,
            found,
            p.outlier_rows,
            floor,
            100.0 * center,
            c.evaluations,
            dt
        );
    }
    println!(
        "total: {within}/{total} combinations within 3σ ({:.2} %); runs with all within 3σ {runs_all_within}/{seeds}; outlier rows exactly found {outliers_found}/{seeds}; worst held-out orientation error after / noise floor {worst_floor:.2}; worst O miss {:.2} %; slowest calibration {worst_time:.3} s",
        100.0 * within as f64 / total as f64,
        100.0 * worst_center
    );
    Ok(())
}
