//! The certifier on the delivered design (examples/optimum.toml) against an independent dense
//! grid of the kernel: every certified bound lies on the safe side of the grid's extremes and
//! within 1 % of them.

use std::path::Path;
use uru3::certify::workspace::{certify_workspace, CertifySettings};
use uru3::eval::workspace::{evaluate_workspace, Resolution};
use uru3::io::design_file::DesignFile;

#[test]
fn optimum_is_certified_within_one_percent_of_a_dense_grid() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/optimum.toml");
    let d = DesignFile::load(&root).unwrap();
    let ws = d.workspace.unwrap();
    let field = d.field.as_ref().unwrap();
    let c = certify_workspace(
        &d.mechanism,
        field,
        ws.xi_x_max,
        &ws.margins,
        &CertifySettings::default(),
    );
    assert!(c.certified(), "{:?} {:?}", c.counts, c.counter_examples);
    assert!(c.counter_examples.is_empty());
    let grid = evaluate_workspace(
        &d.mechanism,
        field,
        ws.xi_x_max,
        Resolution {
            n_x: 200,
            n_z: 1000,
        },
        &ws.margins,
        0.005,
        1,
    );
    let within = |certified: f64, grid: f64, below: bool| {
        let safe = if below {
            certified <= grid
        } else {
            certified >= grid
        };
        safe && (certified - grid).abs() <= 0.01 * grid.abs()
    };
    let q = c.least[0].certified.unwrap();
    let m = c.least[1].certified.unwrap();
    let u = c.index.certified.unwrap();
    let gq = grid.min_abs_det_q.unwrap().value;
    let gm = grid.min_abs_det_m.unwrap().value;
    let gu = grid.max_error_index.unwrap().value;
    assert!(within(q, gq, true), "det Q {q} grid {gq}");
    assert!(within(m, gm, true), "det M {m} grid {gm}");
    assert!(within(u, gu, false), "index {u} grid {gu}");
    let gl = grid.min_limb_measure.unwrap();
    let ge = grid.min_elbow_measure.unwrap();
    assert!(
        within(c.least[2].certified.unwrap(), gl, true),
        "limb {:?} {gl}",
        c.least[2]
    );
    assert!(
        within(c.least[3].certified.unwrap(), ge, true),
        "elbow {:?} {ge}",
        c.least[3]
    );
}
