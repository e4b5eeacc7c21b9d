//! Criterion benchmarks of one calibration (`calibrate`, the whole identification: the
//! identifiable set, Levenberg–Marquardt, the residual test and its refits, the standard
//! errors) of a simulated prototype of `examples/optimum.toml` with its tolerances: 200 planned
//! poses measured in orientation (1e-5 rad) and three markers of known coordinates (1e-6·rp),
//! as the README's calibration target has it, without and with 4 gross errors (2 %, 1°). The prototype and its
//! poses are made once, outside the timing. `cargo bench -p uru3 --bench calibration`.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use uru3::calibration::identification::{calibrate, CalibrationOptions};
use uru3::calibration::plan::{plan, PlanOptions};
use uru3::calibration::prototype::{simulate, PrototypeOptions};
use uru3::io::design_file::DesignFile;

fn bench(c: &mut Criterion) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/optimum.toml");
    let design = DesignFile::load(std::path::Path::new(path)).unwrap();
    let (mech, tol) = (design.mechanism, design.tolerance);
    let field = design.field.unwrap();
    let xi_x_max = design.workspace.unwrap().xi_x_max;
    let popts = PrototypeOptions::for_design(&mech);
    let mut plan_opts = PlanOptions::measuring(&popts, 200);
    // As `uru3 prototype --n 200` plans: at least twice as many candidates as poses.
    plan_opts.directions = plan_opts.directions.max(400usize.div_ceil(plan_opts.rings));
    let poses = plan(&mech, &tol, &field, xi_x_max, &plan_opts)
        .unwrap()
        .poses;
    let mut g = c.benchmark_group("calibrate");
    g.sample_size(10);
    for outliers in [0, 4] {
        let p = simulate(
            &mech,
            &tol,
            &poses,
            &PrototypeOptions {
                seed: 1,
                outliers,
                ..popts.clone()
            },
        )
        .unwrap();
        let opts = CalibrationOptions {
            markers: Some(popts.markers.clone()),
            ..CalibrationOptions::for_design(&mech)
        };
        let once = calibrate(&mech, &tol, &p.measurements, &opts).unwrap();
        // What is timed is a calibration that finds what it should.
        let found: Vec<usize> = once.outliers.iter().map(|o| o.row).collect();
        assert_eq!(found, p.outlier_rows);
        eprintln!(
            "200 rows, {outliers} gross: {} identified, {} residual evaluations",
            once.identified.len(),
            once.evaluations
        );
        let name = format!(
            "optimum.toml, 200 rows (orientation, 3 known markers), {outliers} gross errors"
        );
        g.bench_function(name, |b| {
            b.iter(|| black_box(calibrate(&mech, &tol, black_box(&p.measurements), &opts).unwrap()))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
