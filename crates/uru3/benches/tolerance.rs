//! Criterion benchmarks of the tolerance analysis: one exact loop re-closure with all
//! 69 parameters of the full model displaced, the model's set-up at one pose, and a Monte Carlo
//! of 1000 samples. `cargo bench -p uru3 --bench tolerance`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::hint::black_box;
use uru3::accuracy::tolerance::{Distribution, MonteCarloOptions, ToleranceModel};
use uru3::model::mechanism::{Elbow, Mechanism};
use uru3::model::pose::Pose;
use uru3::model::tolerances::Tolerance;

fn bench(c: &mut Criterion) {
    let m = Mechanism::spec_reference([Elbow::Plus; 3]);
    let pose = Pose::new(0.3, 0.5, 0.9);
    let tol = Tolerance::with_angle(1e-4);
    let model = ToleranceModel::new(&m, &pose, &tol).unwrap();
    let errors = model.worst_case_errors();
    let mut g = c.benchmark_group("tolerance");
    g.bench_function("exact re-closure, 69 parameters", |b| {
        b.iter(|| black_box(model.exact(black_box(&errors)).unwrap()))
    });
    g.bench_function("model set-up at one pose", |b| {
        b.iter(|| black_box(ToleranceModel::new(&m, black_box(&pose), &tol).unwrap()))
    });
    let opts = MonteCarloOptions {
        samples: 1000,
        distribution: Distribution::Uniform,
        seed: 1,
    };
    g.throughput(Throughput::Elements(1000));
    g.sample_size(20);
    g.bench_function("Monte Carlo, 1000 samples", |b| {
        b.iter(|| black_box(model.monte_carlo(black_box(&opts)).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
