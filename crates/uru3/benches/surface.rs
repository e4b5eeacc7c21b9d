//! Criterion benchmarks of the surface bound. `cargo bench -p uru3 --bench surface`.
//!
//! The delivered design of the paper's case (`examples/optimum.toml`, 1.23 rad), its working
//! mode (elbows −1, det Q +1, det M −1), margins 0.05 × 1.005, rate limit 2, on the design
//! flow's fine grid 14 × 72 × 144.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use uru3::design::bounds::{BoundResolution, Mode};
use uru3::design::problem::mode_surface;
use uru3::design::surface::surface_bound;
use uru3::model::modes::{Margins, Signs};

fn surface(c: &mut Criterion) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/optimum.toml");
    let d = uru3::io::design_file::DesignFile::load(std::path::Path::new(path))
        .expect("examples/optimum.toml");
    let x = d.workspace.as_ref().expect("saved workspace").xi_x_max;
    let margins = Margins {
        det_q: 0.05 * 1.005,
        det_m: 0.05 * 1.005,
        limb: 0.05 * 1.005,
    };
    let mode = Mode {
        elbow_class: 1,
        signs: Signs {
            det_q: 1,
            det_m: -1,
        },
    };
    let res = BoundResolution {
        n_rings: 14,
        n_z: 72,
        n_s: 144,
    };
    c.bench_function("surface_bound_with_kernel_14x72x144", |b| {
        b.iter(|| mode_surface(black_box(&d.mechanism), x, &res, &margins, 2.0, mode))
    });
    let (g, s) = mode_surface(&d.mechanism, x, &res, &margins, 2.0, mode);
    assert!(s.is_some(), "the delivered design has a surface");
    let steps = g.steps(2.0);
    c.bench_function("surface_bound_decisions_only_14x72x144", |b| {
        b.iter(|| surface_bound(black_box(&g), &steps, f64::NEG_INFINITY, f64::INFINITY))
    });
}

criterion_group!(benches, surface);
criterion_main!(benches);
