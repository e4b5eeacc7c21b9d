//! `uru3 prototype`: a simulated built mechanism measured at commanded poses
//! (`uru3::calibration::prototype`), written as one output set: the measurement file and the
//! marker coordinates a calibration reads, the truth it is checked against, and a summary.

use crate::args::PrototypeArgs;
use crate::input::{load_design, InputError};
use crate::output::{outln, OutputSet, SetKind};
use crate::settings::{amount_flag, count_flag, seed_flag, sigma_flags};
use anyhow::Result;
use nalgebra::Vector3;
use std::path::Path;
use uru3::calibration::plan::{plan, PlanOptions};
use uru3::calibration::prototype::{default_markers, simulate, Prototype, PrototypeOptions};
use uru3::io::design_file::DesignFile;
use uru3::model::mechanism::Mechanism;
use uru3::model::pose::Pose;
use uru3_cli::answers::calibration::{is_prototype_summary, prototype_summary, truth_toml};
use uru3_cli::io::measurements_csv::{marker_coordinates_to_csv, measurements_to_csv, MAX_MARKERS};
use uru3_cli::io::pose_csv::PoseCsv;

/// The output set of `uru3 prototype`.
static PROTOTYPE_SET: SetKind = SetKind {
    name: "prototype",
    summary: "summary.json",
    is_summary: is_prototype_summary,
};

/// Commanded poses of `--n` when neither `--n` nor `--poses` is given.
pub const DEFAULT_POSES: usize = 40;

/// The most commanded poses of one prototype (each is a re-closure of the built mechanism;
/// a calibration takes some hundreds).
pub const MAX_POSES: usize = 100_000;

/// Read buffer of the pose file, bytes.
const BLOCK_BYTES: usize = 1 << 16;

/// Run `uru3 prototype`.
pub fn run(args: &PrototypeArgs) -> Result<()> {
    let design = load_design(&args.design)?;
    let shown = args.design.display().to_string();
    let mech = &design.mechanism;
    let mut opts = PrototypeOptions::for_design(mech);
    opts.seed = seed_flag(args.seed.as_deref(), opts.seed)?;
    (opts.sigma_orientation, opts.sigma_marker) = sigma_flags(
        args.sigma_orientation.as_deref(),
        args.sigma_marker.as_deref(),
        (opts.sigma_orientation, opts.sigma_marker),
        false,
    )?;
    opts.outlier_size = amount_flag(
        "--outlier-size",
        args.outlier_size.as_deref(),
        opts.outlier_size,
        "rad",
        true,
    )?;
    opts.orientation = !args.no_orientation;
    let k = count_flag(
        "--markers",
        args.markers.as_deref(),
        opts.markers.len(),
        0..=MAX_MARKERS,
        "markers",
    )?;
    opts.markers = marker_layout(mech, k);
    if !opts.orientation && k == 0 {
        return Err(InputError(
            "--no-orientation with --markers 0: nothing would be measured".into(),
        )
        .into());
    }
    opts.outliers = count_flag(
        "--outliers",
        args.outliers.as_deref(),
        0,
        0..=MAX_POSES,
        "rows",
    )?;
    let poses = match &args.poses {
        Some(p) => read_poses(p)?,
        None => {
            let n = count_flag(
                "--n",
                args.n.as_deref(),
                DEFAULT_POSES,
                1..=crate::cmd::plan::MAX_POSES,
                "poses",
            )?;
            spread_poses(&design, &shown, n, &opts)?
        }
    };
    if opts.outliers > poses.len() {
        return Err(InputError(format!(
            "--outliers {}: more rows with a gross error than the {} poses",
            opts.outliers,
            poses.len()
        ))
        .into());
    }
    let mut set = OutputSet::prepare(&args.out, false, &PROTOTYPE_SET)?;
    let p = simulate(mech, &design.tolerance, &poses, &opts)
        .map_err(|e| InputError(format!("{shown}: cannot simulate the prototype: {e}")))?;
    write_outputs(&mut set, &design, &shown, &opts, &poses, &p)?;
    let out = set.shown().to_path_buf();
    set.commit()?;
    print_summary(&p, &opts, &out)
}

/// Write the set's files.
fn write_outputs(
    set: &mut OutputSet,
    design: &DesignFile,
    shown: &str,
    opts: &PrototypeOptions,
    poses: &[Pose],
    p: &Prototype,
) -> Result<()> {
    set.write(
        Path::new("measurements.csv"),
        measurements_to_csv(&p.measurements).as_bytes(),
    )?;
    if !opts.markers.is_empty() {
        set.write(
            Path::new("markers.csv"),
            marker_coordinates_to_csv(&opts.markers).as_bytes(),
        )?;
    }
    set.write(
        Path::new("truth.toml"),
        truth_toml(design, shown, opts, p).as_bytes(),
    )?;
    let summary = prototype_summary(&design.mechanism, shown, opts, poses, p);
    set.write(
        Path::new("summary.json"),
        (serde_json::to_string_pretty(&summary)? + "\n").as_bytes(),
    )
}

fn print_summary(p: &Prototype, opts: &PrototypeOptions, out: &Path) -> Result<()> {
    let rows = &p.measurements.rows;
    let largest = p
        .true_poses
        .iter()
        .map(|t| t.center_displacement.norm())
        .fold(0.0, f64::max);
    outln!(
        "prototype (seed {}): {} rows, {}{} marker(s); {} with a gross error",
        opts.seed,
        rows.len(),
        if opts.orientation {
            "orientation and "
        } else {
            ""
        },
        opts.markers.len(),
        p.outlier_rows.len()
    )?;
    outln!(
        "  noise: orientation {:e} rad, markers {:e}; largest true displacement of O {:e}",
        if opts.orientation {
            opts.sigma_orientation
        } else {
            0.0
        },
        opts.sigma_marker,
        largest
    )?;
    outln!("wrote {}", out.display())?;
    Ok(())
}

/// `k` markers on the platform (P frame, length unit): the first three are
/// [`default_markers`]; more continue on a golden-angle spiral between 0.3·rp and 0.7·rp from
/// the platform's axis at heights 0.05–0.3·rp, so that no two coincide.
pub fn marker_layout(mech: &Mechanism, k: usize) -> Vec<Vector3<f64>> {
    let rp = mech.rp();
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let mut m = default_markers(mech);
    m.truncate(k);
    for i in m.len()..k {
        let a = golden * i as f64;
        let r = rp * (0.3 + 0.4 * ((i as f64 * 0.618_033_988_75) % 1.0));
        let h = rp * (0.05 + 0.05 * (i % 6) as f64);
        m.push(Vector3::new(r * a.cos(), r * a.sin(), h));
    }
    m
}

/// Every pose of a pose CSV (`xi_z,xi_x,phi`), at most [`MAX_POSES`].
fn read_poses(path: &Path) -> Result<Vec<Pose>> {
    let mut poses = Vec::new();
    let shown = path.display().to_string();
    PoseCsv::open(path)?.for_each_block(BLOCK_BYTES, Ok, |b| {
        if poses.len() + b.len() > MAX_POSES {
            return Err(InputError(format!(
                "{shown}: more than {MAX_POSES} poses, the most of one prototype"
            ))
            .into());
        }
        poses.extend((0..b.len()).map(|i| Pose::new(b.xi_z[i], b.xi_x[i], b.phi[i])));
        Ok(())
    })?;
    if poses.is_empty() {
        return Err(InputError(format!("{shown}: the pose file has no poses")).into());
    }
    Ok(poses)
}

/// `n` poses planned over the design's saved workspace with its field for the measurements
/// this prototype makes (`uru3::calibration::plan`: D-optimal among rings × directions of
/// candidates, at least twice as many as `n`).
pub fn spread_poses(
    design: &DesignFile,
    shown: &str,
    n: usize,
    opts: &PrototypeOptions,
) -> Result<Vec<Pose>, InputError> {
    let (Some(ws), Some(field)) = (&design.workspace, &design.field) else {
        return Err(InputError(format!(
            "{shown}: --n needs the design's [workspace] and [field] sections (a design saved by uru3 design); or give --poses"
        )));
    };
    let mut plan_opts = PlanOptions::measuring(opts, n);
    plan_opts.directions = plan_opts.directions.max((2 * n).div_ceil(plan_opts.rings));
    plan(
        &design.mechanism,
        &design.tolerance,
        field,
        ws.xi_x_max,
        &plan_opts,
    )
    .map(|p| p.poses)
    .map_err(|e| InputError(format!("{shown}: cannot plan the poses: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Any number of markers: the first three are the library's, all are distinct and no
        /// three are on one line (each triangle's area is a fair part of rp²), so a marker
        /// set fixes the platform's pose.
        #[test]
        fn markers_are_distinct_and_not_collinear(k in 0usize..40) {
            let m = DesignFile::parse("[mechanism]\nrp = 2.0\nrb = 1.6\npsi = 0.96\nzeta = 0.1\nl2 = 2.4\nl3 = 2.6\nelbow = [1, 1, 1]\n", "d").unwrap().mechanism;
            let pts = marker_layout(&m, k);
            prop_assert_eq!(pts.len(), k);
            let d = default_markers(&m);
            for (a, b) in pts.iter().zip(&d) {
                prop_assert_eq!(a, b);
            }
            for i in 0..k {
                for j in i + 1..k {
                    prop_assert!((pts[i] - pts[j]).norm() > 1e-3 * m.rp());
                }
            }
            if k >= 3 {
                let area = (pts[1] - pts[0]).cross(&(pts[2] - pts[0])).norm() / 2.0;
                prop_assert!(area > 1e-2 * m.rp() * m.rp());
            }
        }
    }
}
