//! Criterion benchmarks of the evaluation paths. `cargo bench -p uru3 --bench kernel`.
//! Figures and how to read them: PERFORMANCE.md.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use std::hint::black_box;
use uru3::accuracy::error_model::error_index;
use uru3::design::optimisation::{DesignProblem, Goal, Screened, Spec, INFEASIBLE};
use uru3::eval::batch::{Batch, Columns};
use uru3::eval::kernel::{evaluate_batch, KernelDesign, Poses, Simd, SIMD};
use uru3::eval::workspace::{evaluate_workspace, Resolution};
use uru3::kinematics::ik::inverse_kinematics_at;
use uru3::model::field::Field;
use uru3::model::mechanism::{Elbow, Mechanism};
use uru3::model::modes::Margins;
use uru3::model::pose::Pose;

fn reference() -> Mechanism {
    Mechanism::spec_reference([Elbow::Plus; 3])
}

/// A million poses spread over a 1.3 rad workspace (deterministic).
fn poses(n: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let z = (0..n)
        .map(|i| (i as f64 * 0.618_034).rem_euclid(std::f64::consts::TAU))
        .collect();
    let x = (0..n)
        .map(|i| (i as f64 * 0.414_214).rem_euclid(1.3))
        .collect();
    let p = (0..n)
        .map(|i| (i as f64 * 0.732_051).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI)
        .collect();
    (z, x, p)
}

fn single(c: &mut Criterion) {
    let m = reference();
    let pose = Pose::new(0.3, 0.5, 0.9);
    c.bench_function("ik_one_pose", |b| {
        b.iter(|| inverse_kinematics_at(black_box(&m), black_box(&pose)))
    });
    let cfg = inverse_kinematics_at(&m, &pose).unwrap();
    c.bench_function("index_one_pose_scalar_path", |b| {
        b.iter(|| error_index(black_box(&m), black_box(&cfg)))
    });
    let k = KernelDesign::new(&m);
    c.bench_function("index_one_pose_kernel", |b| {
        b.iter(|| k.evaluate(black_box(0.3), black_box(0.5), black_box(0.9), false))
    });
}

fn batch(c: &mut Criterion) {
    let m = reference();
    let k = KernelDesign::new(&m);
    let n = 1_000_000;
    let (z, x, p) = poses(n);
    let poses = Poses {
        xi_z: &z,
        xi_x: &x,
        phi: &p,
    };
    let mut out = Batch::new(n, Columns::default());
    let mut g = c.benchmark_group("batch_1e6");
    g.throughput(Throughput::Elements(n as u64));
    g.sample_size(10);
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        g.bench_function(format!("threads_{threads}"), |b| {
            b.iter(|| pool.install(|| evaluate_batch(&m, poses, &mut out)))
        });
    }
    // The same million poses on the calling thread through each vector path this CPU has.
    for simd in [Simd::Baseline, Simd::Avx2, Simd::Avx512] {
        if simd <= *SIMD {
            g.bench_function(format!("one_thread_{simd:?}"), |b| {
                b.iter(|| k.evaluate_many_with(simd, poses, &mut out))
            });
        }
    }
    g.finish();
}

fn workspace(c: &mut Criterion) {
    let m = reference().with_elbows([Elbow::Minus; 3]);
    let field = Field::constant_torsion(1.0, 6, Field::uniform_knots(0.9, 7)).unwrap();
    let mut g = c.benchmark_group("workspace");
    g.sample_size(10);
    g.bench_function("evaluate_14x72_refined", |b| {
        b.iter(|| {
            evaluate_workspace(
                &m,
                &field,
                0.9,
                Resolution { n_x: 14, n_z: 72 },
                &Margins::default(),
                0.005,
                3,
            )
        })
    });
    // The design flow's search grid (8 rings × 36 × 72).
    let search = uru3::design::flow::FlowSettings::default().search;
    let problem = DesignProblem::new(
        Spec {
            xi_x_max: 0.9,
            ..Spec::default()
        },
        search,
        Goal::Bound,
    );
    g.bench_function("design_objective_one_evaluation", |b| {
        b.iter(|| problem.evaluate(black_box(&[0.55, 1.1, 1.05])))
    });
    // The paper's spec (xi_x_max = 1.3) is beyond every design's reach: each candidate's
    // objective is its reach (rings, surface decisions and the bisection's extra rings), what
    // the default `uru3 design` evaluates.
    let unreachable = DesignProblem::new(Spec::default(), search, Goal::Bound);
    g.bench_function("design_objective_one_evaluation_beyond_reach", |b| {
        b.iter(|| unreachable.evaluate(black_box(&[0.59, 1.04, 1.07])))
    });
    // The same candidates screened by a value they do not beat, what the search evaluates for
    // the trials it drops (`Screened::fitness_below`): a parent 2 % better, and one that
    // reaches 0.05 rad further.
    let parent = 0.98 * problem.evaluate(&[0.55, 1.1, 1.05]).objective;
    g.bench_function("design_objective_one_evaluation_screened", |b| {
        b.iter(|| problem.fitness_below(black_box(&[0.55, 1.1, 1.05]), parent))
    });
    let parent = unreachable.evaluate(&[0.59, 1.04, 1.07]).objective - INFEASIBLE * 0.05 / 1.3;
    g.bench_function(
        "design_objective_one_evaluation_beyond_reach_screened",
        |b| b.iter(|| unreachable.fitness_below(black_box(&[0.59, 1.04, 1.07]), parent)),
    );
    g.bench_function("design_step_one_generation_of_24", |b| {
        b.iter_batched(
            || {
                (0..24)
                    .map(|i| {
                        vec![
                            0.5 + 0.02 * i as f64,
                            1.0 + 0.005 * i as f64,
                            1.0 + 0.01 * i as f64,
                        ]
                    })
                    .collect::<Vec<_>>()
            },
            |xs| {
                use rayon::prelude::*;
                xs.par_iter()
                    .map(|x| problem.evaluate(x).objective)
                    .sum::<f64>()
            },
            BatchSize::SmallInput,
        )
    });
    g.finish();
}

criterion_group!(benches, single, batch, workspace);
criterion_main!(benches);
