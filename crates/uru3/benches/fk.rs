//! Criterion benchmarks of forward kinematics and its certification. `cargo bench -p uru3 --bench fk`.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use uru3::certify::fk::certify_fk;
use uru3::kinematics::fk::{forward_kinematics, track_path, TrackOptions};
use uru3::kinematics::ik::{actuator_angles, inverse_kinematics_at};
use uru3::model::pose::Pose;

/// The reference design (CONVENTIONS §6) from `examples/reference.toml`.
fn reference() -> uru3::model::mechanism::Mechanism {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/reference.toml");
    uru3::io::design_file::DesignFile::load(std::path::Path::new(path))
        .expect("examples/reference.toml")
        .mechanism
}

fn fk(c: &mut Criterion) {
    let m = reference();
    let theta = actuator_angles(&inverse_kinematics_at(&m, &Pose::new(0.3, 0.5, 0.9)).unwrap());
    c.bench_function("fk_one_solve", |b| {
        b.iter(|| forward_kinematics(black_box(&m), black_box(theta)))
    });
    // The same actuation certified (8 roots proved, count complete, real ones classified).
    c.bench_function("certify_fk", |b| {
        b.iter(|| certify_fk(black_box(&m), black_box(theta)))
    });
    // 101 samples of a smooth pose path, tracked from its first pose.
    let poses: Vec<Pose> = (0..=100)
        .map(|k| {
            let t = k as f64 / 100.0;
            Pose::new(0.3 + 2.0 * t, 0.5 + 0.3 * (6.0 * t).sin(), 0.9 - 0.5 * t)
        })
        .collect();
    let path: Vec<[f64; 3]> = poses
        .iter()
        .map(|p| actuator_angles(&inverse_kinematics_at(&m, p).unwrap()))
        .collect();
    let start = poses[0].rotation();
    c.bench_function("track_101_samples", |b| {
        b.iter(|| {
            track_path(
                black_box(&m),
                black_box(&path),
                &start,
                TrackOptions::default(),
            )
        })
    });
}

criterion_group!(benches, fk);
criterion_main!(benches);
