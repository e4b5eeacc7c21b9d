//! Criterion benchmarks of the choice of calibration poses: `select_poses` on candidate blocks
//! of the sizes a calibration plan has (500 candidate poses, 60 chosen). The blocks are random
//! (entries uniform in (−1, 1), seeded), the columns scaled by 0.1–10, so every swap is worth
//! evaluating. `cargo bench -p uru3 --bench observability`.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use std::hint::black_box;
use uru3::calibration::observability::select_poses;

/// `count` candidate blocks of `rows` rows over `columns` columns.
fn candidates(count: usize, rows: usize, columns: usize, seed: u64) -> Vec<DMatrix<f64>> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let scales: Vec<f64> = (0..columns)
        .map(|_| 10f64.powf(rng.gen_range(-1.0..1.0)))
        .collect();
    (0..count)
        .map(|_| DMatrix::from_fn(rows, columns, |_, c| scales[c] * rng.gen_range(-1.0..1.0)))
        .collect()
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("select_poses");
    g.sample_size(10);
    // (rows per pose, p, q, seed). Orientation (3 rows) and 3 markers (9 rows) per pose: p = 60
    // geometric parameters, q = 15 nuisance unknowns (the instrument's frame, 6, and the
    // markers' coordinates, 9); then orientation only: 3 rows, no nuisance unknowns.
    for (rows, p, q, seed) in [(12, 60, 15, 1), (3, 30, 0, 2)] {
        let blocks = candidates(500, rows, p + q, seed);
        let s = select_poses(&blocks, q, 60).unwrap();
        eprintln!(
            "{rows} rows: {} swaps in {} passes, O1 {:.4e}",
            s.exchanges, s.passes, s.quality.indices.o1
        );
        let name = format!("500 candidates of {rows} rows, p = {p}, q = {q}, n = 60");
        g.bench_function(name, |b| {
            b.iter(|| black_box(select_poses(black_box(&blocks), q, 60).unwrap()))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
