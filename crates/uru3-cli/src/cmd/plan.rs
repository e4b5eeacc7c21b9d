//! `uru3 calibrate plan`: the poses of a calibration (`uru3::calibration::plan`), written as
//! one output set: the planned poses and the random baseline as pose files, and a summary with
//! the observability indices of both.

use crate::args::PlanArgs;
use crate::cmd::prototype::marker_layout;
use crate::input::{load_design, InputError};
use crate::output::{outln, OutputSet, SetKind};
use crate::settings::{count_flag, seed_flag, sigma_flags};
use anyhow::Result;
use std::fmt::Write;
use std::path::Path;
use uru3::calibration::plan::{plan, PlanOptions};
use uru3::calibration::prototype::PrototypeOptions;
use uru3::model::pose::Pose;
use uru3_cli::answers::calibration::{is_plan_summary, plan_summary};
use uru3_cli::io::measurements_csv::MAX_MARKERS;

static PLAN_SET: SetKind = SetKind {
    name: "calibration plan",
    summary: "summary.json",
    is_summary: is_plan_summary,
};

/// Poses planned when `--n` is not given.
pub const DEFAULT_POSES: usize = 60;

/// The most poses one plan chooses (the candidates grow with it; the exchange's cost with
/// their product).
pub const MAX_POSES: usize = 1000;

fn poses_csv(poses: &[Pose]) -> String {
    let mut s = String::from("xi_z,xi_x,phi\n");
    for p in poses {
        let _ = writeln!(s, "{:?},{:?},{:?}", p.xi_z, p.xi_x, p.phi);
    }
    s
}

/// Run `uru3 calibrate plan`.
pub fn run(args: &PlanArgs) -> Result<()> {
    let design = load_design(&args.design)?;
    let shown = args.design.display().to_string();
    let mech = &design.mechanism;
    let (Some(ws), Some(field)) = (&design.workspace, &design.field) else {
        return Err(InputError(format!(
            "{shown}: calibrate plan needs the design's [workspace] and [field] sections (a design saved by uru3 design)"
        ))
        .into());
    };
    let mut proto = PrototypeOptions::for_design(mech);
    proto.orientation = !args.no_orientation;
    let k = count_flag(
        "--markers",
        args.markers.as_deref(),
        proto.markers.len(),
        0..=MAX_MARKERS,
        "markers",
    )?;
    proto.markers = marker_layout(mech, k);
    if !proto.orientation && k == 0 {
        return Err(InputError(
            "--no-orientation with --markers 0: nothing would be measured".into(),
        )
        .into());
    }
    (proto.sigma_orientation, proto.sigma_marker) = sigma_flags(
        args.sigma_orientation.as_deref(),
        args.sigma_marker.as_deref(),
        (proto.sigma_orientation, proto.sigma_marker),
        true,
    )?;
    let n = count_flag(
        "--n",
        args.n.as_deref(),
        DEFAULT_POSES,
        1..=MAX_POSES,
        "poses",
    )?;
    let mut opts = PlanOptions::measuring(&proto, n);
    opts.markers_known = !args.markers_unknown;
    opts.seed = seed_flag(args.seed.as_deref(), opts.seed)?;
    // At least twice as many candidates as poses.
    opts.directions = opts.directions.max((2 * n).div_ceil(opts.rings));
    let mut set = OutputSet::prepare(&args.out, false, &PLAN_SET)?;
    let planned = plan(mech, &design.tolerance, field, ws.xi_x_max, &opts)
        .map_err(|e| InputError(format!("{shown}: cannot plan the calibration: {e}")))?;
    set.write(Path::new("poses.csv"), poses_csv(&planned.poses).as_bytes())?;
    set.write(
        Path::new("random-poses.csv"),
        poses_csv(&planned.random_poses).as_bytes(),
    )?;
    let summary = plan_summary(&shown, &opts, &planned);
    set.write(
        Path::new("summary.json"),
        format!("{}\n", serde_json::to_string_pretty(&summary)?).as_bytes(),
    )?;
    let out = set.shown().to_path_buf();
    set.commit()?;
    let worst = |q: &uru3::calibration::observability::DesignQuality| {
        q.worst_standard_error
            .as_ref()
            .map_or("not determined".to_string(), |s| format!("{:.4}", s.value))
    };
    outln!(
        "calibration plan: {n} poses of {} candidates, {} parameters identified",
        planned.candidates,
        planned.identified
    )?;
    outln!(
        "  planned: O1 = {:.4e}  O2 = {:.4e}  O3 = {:.4e}  O4 = {:.4e}  worst standard error = {} tolerances",
        planned.planned.indices.o1, planned.planned.indices.o2, planned.planned.indices.o3, planned.planned.indices.o4, worst(&planned.planned)
    )?;
    outln!(
        "  random:  O1 = {:.4e}  O2 = {:.4e}  O3 = {:.4e}  O4 = {:.4e}  worst standard error = {} tolerances",
        planned.random.indices.o1, planned.random.indices.o2, planned.random.indices.o3, planned.random.indices.o4, worst(&planned.random)
    )?;
    outln!(
        "wrote {}/poses.csv, random-poses.csv, summary.json",
        out.display()
    )?;
    Ok(())
}
