//! `uru3 prototype`: a simulated built mechanism measured at commanded poses
//! (`uru3::calibration::prototype`), written as one output set: the measurement file and the
//! marker coordinates a calibration reads, the truth it is checked against, and a summary.

use crate::args::PrototypeArgs;
use crate::output::{outln, OutputSet, SetKind};
use anyhow::Result;
use std::path::Path;
use std::process::ExitCode;
use uru3::calibration::prototype::{Prototype, PrototypeOptions};
use uru3::model::pose::Pose;
use uru3_answers::answers::calibration::{
    is_prototype_summary, MARKERS_FILE, MEASUREMENTS_FILE, TRUTH_FILE,
};
use uru3_answers::answers::calibration_runs::{
    planned_prototype_poses, prototype_options, run_prototype, MeasuringFlags, PrototypeFlags,
    MAX_PROTOTYPE_POSES,
};
use uru3_answers::io::input::{load_design, InputError};
use uru3_answers::io::pose_csv::PoseCsv;

/// The output set of `uru3 prototype`.
static PROTOTYPE_SET: SetKind = SetKind {
    name: "prototype",
    summary: "summary.json",
    is_summary: is_prototype_summary,
};

/// Read buffer of the pose file, bytes.
const BLOCK_BYTES: usize = 1 << 16;

/// Run `uru3 prototype`.
pub fn run(args: &PrototypeArgs) -> Result<ExitCode> {
    let design = load_design(&args.design)?;
    let shown = args.design.display().to_string();
    let flags = PrototypeFlags {
        measuring: MeasuringFlags {
            no_orientation: args.no_orientation,
            markers: args.markers.as_deref(),
            sigma_orientation: args.sigma_orientation.as_deref(),
            sigma_marker: args.sigma_marker.as_deref(),
        },
        seed: args.seed.as_deref(),
        outliers: args.outliers.as_deref(),
        outlier_size: args.outlier_size.as_deref(),
        n: args.n.as_deref(),
    };
    let opts = prototype_options(&design, &flags)?;
    let poses = match &args.poses {
        Some(p) => read_poses(p)?,
        None => planned_prototype_poses(&design, &shown, flags.n, &opts)?,
    };
    let mut set = OutputSet::prepare(&args.out, false, &PROTOTYPE_SET)?;
    let run = run_prototype(&design, &shown, &opts, &poses)?;
    set.write(Path::new(MEASUREMENTS_FILE), run.measurements.as_bytes())?;
    if let Some(m) = &run.markers {
        set.write(Path::new(MARKERS_FILE), m.as_bytes())?;
    }
    set.write(Path::new(TRUTH_FILE), run.truth.as_bytes())?;
    set.write(Path::new("summary.json"), run.summary.as_bytes())?;
    let out = set.shown().to_path_buf();
    set.commit()?;
    print_summary(&run.prototype, &opts, &out)?;
    Ok(ExitCode::SUCCESS)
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

/// Every pose of a pose CSV (`xi_z,xi_x,phi`), at most [`MAX_PROTOTYPE_POSES`].
fn read_poses(path: &Path) -> Result<Vec<Pose>> {
    let mut poses = Vec::new();
    let shown = path.display().to_string();
    PoseCsv::open(path)?.for_each_block(BLOCK_BYTES, Ok, |b| {
        if poses.len() + b.len() > MAX_PROTOTYPE_POSES {
            return Err(InputError(format!(
                "{shown}: more than {MAX_PROTOTYPE_POSES} poses, the most of one prototype"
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
