//! `uru3 calibrate plan`: the poses of a calibration (`uru3::calibration::plan`), written as
//! one output set: the planned poses and the random baseline as pose files, and a summary with
//! the observability indices of both.

use crate::args::PlanArgs;
use crate::output::{outln, OutputSet, SetKind};
use anyhow::Result;
use std::path::Path;
use std::process::ExitCode;
use uru3_answers::answers::calibration::is_plan_summary;
use uru3_answers::answers::calibration_runs::{run_plan, MeasuringFlags, PlanFlags};
use uru3_answers::io::input::load_design;

/// The output set of `uru3 calibrate plan`.
static PLAN_SET: SetKind = SetKind {
    name: "calibration plan",
    summary: "summary.json",
    is_summary: is_plan_summary,
};

/// Run `uru3 calibrate plan`.
pub fn run(args: &PlanArgs) -> Result<ExitCode> {
    let design = load_design(&args.design)?;
    let shown = args.design.display().to_string();
    let flags = PlanFlags {
        measuring: MeasuringFlags {
            no_orientation: args.no_orientation,
            markers: args.markers.as_deref(),
            sigma_orientation: args.sigma_orientation.as_deref(),
            sigma_marker: args.sigma_marker.as_deref(),
        },
        n: args.n.as_deref(),
        markers_unknown: args.markers_unknown,
        seed: args.seed.as_deref(),
    };
    let mut set = OutputSet::prepare(&args.out, false, &PLAN_SET)?;
    let planned = run_plan(&design, &shown, &flags)?;
    set.write(Path::new("poses.csv"), planned.poses.as_bytes())?;
    set.write(
        Path::new("random-poses.csv"),
        planned.random_poses.as_bytes(),
    )?;
    set.write(Path::new("summary.json"), planned.summary.as_bytes())?;
    let out = set.shown().to_path_buf();
    set.commit()?;
    let n = planned.options.n;
    let planned = &planned.plan;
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
    let or_none = |x: Option<f64>| x.map_or("not determined".to_string(), |v| format!("{v:.4}"));
    outln!(
        "  (random: the median of {} draws by worst standard error; the draws range from {} to {})",
        uru3::calibration::plan::RANDOM_DRAWS,
        or_none(planned.random_range.0),
        or_none(planned.random_range.1)
    )?;
    outln!(
        "wrote {}/poses.csv, random-poses.csv, summary.json",
        out.display()
    )?;
    Ok(ExitCode::SUCCESS)
}
