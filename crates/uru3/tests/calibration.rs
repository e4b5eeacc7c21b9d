//! Calibration end to end on `examples/optimum.toml` with its tolerances (the targets of the
//! README's calibration section, on fewer seeds than `examples/calibration_targets.rs` runs):
//! planned poses against random ones, recovery of the identified combinations, compensation on
//! held-out poses, and gross errors found by row.

use uru3::calibration::identification::{calibrate, CalibrationOptions};
use uru3::calibration::plan::{plan, PlanOptions};
use uru3::calibration::prototype::{simulate, PrototypeOptions};
use uru3::calibration::verification::verify;
use uru3::io::design_file::DesignFile;

fn optimum() -> DesignFile {
    DesignFile::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/optimum.toml"),
    )
    .unwrap()
}

fn plan_of(d: &DesignFile, n: usize) -> uru3::calibration::plan::Plan {
    let m = d.mechanism;
    let popts = PrototypeOptions::for_design(&m);
    plan(
        &m,
        &d.tolerance,
        d.field.as_ref().unwrap(),
        d.workspace.unwrap().xi_x_max,
        &PlanOptions::measuring(&popts, n),
    )
    .unwrap()
}

/// Planned poses: at least 2× smaller worst standard error than random ones of the same
/// candidates (the median of the plan's random draws), smaller than the best draw's, and a
/// larger O1.
#[test]
fn planned_poses_beat_random_ones() {
    let d = optimum();
    let p = plan_of(&d, 60);
    let w = |q: &uru3::calibration::observability::DesignQuality| {
        q.worst_standard_error.as_ref().unwrap().value
    };
    assert!(
        w(&p.random) >= 2.0 * w(&p.planned),
        "{} vs {}",
        w(&p.planned),
        w(&p.random)
    );
    assert!(p.planned.indices.o1 > p.random.indices.o1);
    assert_eq!(p.poses.len(), 60);
    // The baseline is the median draw: within the draws' range, and the plan beats even the
    // best of them.
    let (best, worst) = (p.random_range.0.unwrap(), p.random_range.1.unwrap());
    assert!(
        best <= w(&p.random) && w(&p.random) <= worst,
        "{best} {} {worst}",
        w(&p.random)
    );
    assert!(
        w(&p.planned) < best,
        "{} vs the best draw {best}",
        w(&p.planned)
    );
}

/// Ten prototypes: the identified combinations within 3σ of the truth (coverage over all of
/// them at least 95 %), the held-out orientation error after compensation under 2× the noise
/// floor, O's displacement predicted within 5 %; with 2 % gross errors of 1° every gross row
/// is reported and nothing else.
#[test]
fn prototypes_are_recovered_compensated_and_their_outliers_named() {
    let d = optimum();
    let m = d.mechanism;
    let all = plan_of(&d, 80);
    let fit = plan_of(&d, 60).poses;
    let held: Vec<_> = all
        .random_poses
        .into_iter()
        .filter(|p| !fit.contains(p))
        .take(20)
        .collect();
    let (mut within, mut total) = (0, 0);
    for seed in 1..=10u64 {
        let mut po = PrototypeOptions::for_design(&m);
        po.seed = seed;
        po.outliers = if seed > 7 { 1 } else { 0 };
        let p = simulate(&m, &d.tolerance, &fit, &po).unwrap();
        let mut opts = CalibrationOptions::for_design(&m);
        opts.markers = Some(po.markers.clone());
        let c = calibrate(&m, &d.tolerance, &p.measurements, &opts).unwrap();
        for i in &c.identified {
            total += 1;
            let z = (i.estimate - i.combination.value(&p.truth)) / i.standard_error;
            within += usize::from(z.abs() <= 3.0);
        }
        let found: Vec<usize> = c.outliers.iter().map(|o| o.row).collect();
        assert_eq!(found, p.outlier_rows, "seed {seed}");
        let v = verify(&m, &d.tolerance, &p.truth, &c.errors, &held).unwrap();
        assert!(
            v.rms_orientation_after < 2.0 * po.sigma_orientation * 3f64.sqrt(),
            "seed {seed}"
        );
        assert!(v.max_center_miss < 0.05 * v.max_center_true, "seed {seed}");
    }
    assert!(within as f64 >= 0.95 * total as f64, "{within} of {total}");
}
