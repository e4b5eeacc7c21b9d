//! Criterion benchmarks of the workspace certificate. `cargo bench -p uru3 --bench certify`.
//! Figures and how to read them: PERFORMANCE.md.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use uru3::certify::pose::{pose_measures, PoseConstants};
use uru3::certify::workspace::{certify_workspace, CertifySettings};
use uru3::interval::{Hess, Interval};
use uru3::io::design_file::DesignFile;

/// The design `uru3 design` delivers by default (`examples/optimum.toml`, with its field).
fn optimum() -> DesignFile {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/optimum.toml");
    DesignFile::load(std::path::Path::new(path)).expect("examples/optimum.toml")
}

fn certify(c: &mut Criterion) {
    let d = optimum();
    let field = d.field.clone().expect("a field");
    let ws = d.workspace.expect("a workspace");
    let m = d.mechanism;
    // One box's measures over a box of the workspace's outer ring (the certificate's unit of
    // work, with the field's torsion over the box).
    let k = PoseConstants::new(&m);
    let (x, z) = (Interval::new(1.20, 1.21), Interval::new(2.60, 2.62));
    c.bench_function("certify_one_box_measures", |b| {
        b.iter(|| {
            let (hx, hz) = (Hess::variable(0, x), Hess::variable(1, z));
            let sigma = field.torsion_real(hx, hz);
            pose_measures(&k, black_box(hx), black_box(hz), sigma)
        })
    });
    let mut g = c.benchmark_group("certify");
    g.sample_size(10);
    // The whole certificate of the default design (49 606 boxes at the default settings).
    g.bench_function("workspace_of_the_default_design", |b| {
        b.iter(|| {
            certify_workspace(
                &m,
                &field,
                ws.xi_x_max,
                &ws.margins,
                None,
                &CertifySettings::default(),
            )
        })
    });
    g.finish();
}

criterion_group!(benches, certify);
criterion_main!(benches);
