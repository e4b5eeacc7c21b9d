//! The calibration commands from their inputs, as given, to the texts of their files: the
//! settings of `uru3 prototype`, `uru3 calibrate plan` and `uru3 calibrate` validated from their
//! flags' text ([`crate::io::flags`]), the library's run, and what is written. One place for the
//! binary, which writes the texts as an output set, and the Python package, which returns them,
//! so that both give the same numbers and the same refusals.

use crate::answers::calibration::{
    calibration_summary, held_out_rows, plan_summary, prototype_summary, truth_toml,
    CalibrationRun, Verification,
};
use crate::io::flags::{amount_flag, count_flag, seed_flag, sigma_flags};
use crate::io::input::InputError;
use crate::io::measurements_csv::{marker_coordinates_to_csv, measurements_to_csv, MAX_MARKERS};
use nalgebra::Vector3;
use std::fmt::Write;
use uru3::calibration::geometry::GeometryErrors;
use uru3::calibration::identification::{calibrate, Calibration, CalibrationOptions};
use uru3::calibration::measurement::MeasurementSet;
use uru3::calibration::plan::{plan, Plan, PlanOptions};
use uru3::calibration::prototype::{marker_layout, simulate, Prototype, PrototypeOptions};
use uru3::io::design_file::DesignFile;
use uru3::model::pose::Pose;

/// Commanded poses of a prototype when neither a count nor poses are given.
pub const DEFAULT_PROTOTYPE_POSES: usize = 40;

/// The most commanded poses of one prototype (each is a re-closure of the built mechanism; a
/// calibration takes some hundreds).
pub const MAX_PROTOTYPE_POSES: usize = 100_000;

/// Poses of a calibration plan when no count is given.
pub const DEFAULT_PLAN_POSES: usize = 60;

/// The most poses of one plan (the planner's information matrices grow with the candidates,
/// twice the poses).
pub const MAX_PLAN_POSES: usize = 1000;

/// The fraction of rows held out for the verification when a truth is given and no held-out
/// count is.
pub const DEFAULT_HELD_OUT: f64 = 0.2;

/// What is measured, as a command gives it: `--no-orientation`, `--markers K` and the noise
/// flags (`None`: not given).
#[derive(Debug, Clone, Copy, Default)]
pub struct MeasuringFlags<'a> {
    /// No orientation is measured.
    pub no_orientation: bool,
    /// Number of markers (default 3).
    pub markers: Option<&'a str>,
    /// `--sigma-orientation` (rad).
    pub sigma_orientation: Option<&'a str>,
    /// `--sigma-marker` (length unit).
    pub sigma_marker: Option<&'a str>,
}

impl MeasuringFlags<'_> {
    /// The measuring part of a prototype's options for `design`: the orientation or not, the
    /// markers laid out by [`marker_layout`], the noise (above 0 with `positive`, a noise
    /// model that weighs residuals; else at least 0).
    fn settle(&self, design: &DesignFile, positive: bool) -> Result<PrototypeOptions, InputError> {
        let mech = &design.mechanism;
        let mut opts = PrototypeOptions::for_design(mech);
        opts.orientation = !self.no_orientation;
        let k = count_flag(
            "--markers",
            self.markers,
            opts.markers.len(),
            0..=MAX_MARKERS,
            "markers",
        )?;
        opts.markers = marker_layout(mech, k);
        if !opts.orientation && k == 0 {
            return Err(InputError(
                "--no-orientation with --markers 0: nothing would be measured".into(),
            ));
        }
        (opts.sigma_orientation, opts.sigma_marker) = sigma_flags(
            self.sigma_orientation,
            self.sigma_marker,
            (opts.sigma_orientation, opts.sigma_marker),
            positive,
        )?;
        Ok(opts)
    }
}

/// The flags of `uru3 prototype` but its poses file (`None`: not given).
#[derive(Debug, Clone, Copy, Default)]
pub struct PrototypeFlags<'a> {
    /// What is measured, and its noise.
    pub measuring: MeasuringFlags<'a>,
    /// `--seed`.
    pub seed: Option<&'a str>,
    /// `--outliers N`: rows with a gross error.
    pub outliers: Option<&'a str>,
    /// `--outlier-size RAD`.
    pub outlier_size: Option<&'a str>,
    /// `--n N`: planned poses, when no poses are given.
    pub n: Option<&'a str>,
}

/// A prototype's options from its flags, checked in the order measuring, seed, outlier size,
/// outliers; the first refusal is the error.
pub fn prototype_options(
    design: &DesignFile,
    flags: &PrototypeFlags,
) -> Result<PrototypeOptions, InputError> {
    let mut opts = flags.measuring.settle(design, false)?;
    opts.seed = seed_flag(flags.seed, opts.seed)?;
    opts.outlier_size = amount_flag(
        "--outlier-size",
        flags.outlier_size,
        opts.outlier_size,
        "rad",
        true,
    )?;
    opts.outliers = count_flag(
        "--outliers",
        flags.outliers,
        0,
        0..=MAX_PROTOTYPE_POSES,
        "rows",
    )?;
    Ok(opts)
}

/// `--n` poses (default [`DEFAULT_PROTOTYPE_POSES`]) planned over the design's saved workspace
/// with its field for the measurements `opts` makes (`uru3::calibration::plan`: D-optimal among
/// rings × directions of candidates, at least twice as many as the poses). `shown` names the
/// design file in messages.
pub fn planned_prototype_poses(
    design: &DesignFile,
    shown: &str,
    n: Option<&str>,
    opts: &PrototypeOptions,
) -> Result<Vec<Pose>, InputError> {
    let n = count_flag(
        "--n",
        n,
        DEFAULT_PROTOTYPE_POSES,
        1..=MAX_PLAN_POSES,
        "poses",
    )?;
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

/// A simulated prototype and the texts of its files.
#[derive(Debug, Clone)]
pub struct PrototypeRun {
    /// The simulated mechanism and its measurements.
    pub prototype: Prototype,
    /// `measurements.csv`.
    pub measurements: String,
    /// `markers.csv` (P frame), when there are markers.
    pub markers: Option<String>,
    /// `truth.toml`: the design with the true errors as its `[calibration]`.
    pub truth: String,
    /// `summary.json`, with its final line break.
    pub summary: String,
}

/// Simulate the prototype of `design` (`shown` as given) at `poses` and make its files' texts.
pub fn run_prototype(
    design: &DesignFile,
    shown: &str,
    opts: &PrototypeOptions,
    poses: &[Pose],
) -> Result<PrototypeRun, InputError> {
    if opts.outliers > poses.len() {
        return Err(InputError(format!(
            "--outliers {}: more rows with a gross error than the {} poses",
            opts.outliers,
            poses.len()
        )));
    }
    let p = simulate(&design.mechanism, &design.tolerance, poses, opts)
        .map_err(|e| InputError(format!("{shown}: cannot simulate the prototype: {e}")))?;
    let summary = prototype_summary(&design.mechanism, shown, opts, poses, &p);
    Ok(PrototypeRun {
        measurements: measurements_to_csv(&p.measurements),
        markers: (!opts.markers.is_empty()).then(|| marker_coordinates_to_csv(&opts.markers)),
        truth: truth_toml(design, shown, opts, &p),
        summary: pretty(&summary),
        prototype: p,
    })
}

/// The flags of `uru3 calibrate plan` (`None`: not given).
#[derive(Debug, Clone, Copy, Default)]
pub struct PlanFlags<'a> {
    /// What is measured, and its noise.
    pub measuring: MeasuringFlags<'a>,
    /// `--n N` poses.
    pub n: Option<&'a str>,
    /// The marker coordinates on the platform are unknowns of the calibration.
    pub markers_unknown: bool,
    /// `--seed` of the random poses compared.
    pub seed: Option<&'a str>,
}

/// A calibration plan and the texts of its files.
#[derive(Debug, Clone)]
pub struct PlanRun {
    /// The plan's options.
    pub options: PlanOptions,
    /// The plan.
    pub plan: Plan,
    /// `poses.csv`: the planned poses (`xi_z,xi_x,phi`, rad).
    pub poses: String,
    /// `random-poses.csv`: the random poses compared.
    pub random_poses: String,
    /// `summary.json`, with its final line break.
    pub summary: String,
}

/// Plan the calibration of `design` (`shown` as given) from the flags, checked in the order
/// sections, measuring, `--n`, seed.
pub fn run_plan(
    design: &DesignFile,
    shown: &str,
    flags: &PlanFlags,
) -> Result<PlanRun, InputError> {
    let (Some(ws), Some(field)) = (&design.workspace, &design.field) else {
        return Err(InputError(format!(
            "{shown}: calibrate plan needs the design's [workspace] and [field] sections (a design saved by uru3 design)"
        )));
    };
    let proto = flags.measuring.settle(design, true)?;
    let n = count_flag(
        "--n",
        flags.n,
        DEFAULT_PLAN_POSES,
        1..=MAX_PLAN_POSES,
        "poses",
    )?;
    let mut options = PlanOptions::measuring(&proto, n);
    options.markers_known = !flags.markers_unknown;
    options.seed = seed_flag(flags.seed, options.seed)?;
    options.directions = options.directions.max((2 * n).div_ceil(options.rings));
    let planned = plan(
        &design.mechanism,
        &design.tolerance,
        field,
        ws.xi_x_max,
        &options,
    )
    .map_err(|e| InputError(format!("{shown}: cannot plan the calibration: {e}")))?;
    Ok(PlanRun {
        poses: poses_csv(&planned.poses),
        random_poses: poses_csv(&planned.random_poses),
        summary: pretty(&plan_summary(shown, &options, &planned)),
        options,
        plan: planned,
    })
}

/// A pose file's text (`xi_z,xi_x,phi`, rad; every digit, so it reads back bit for bit).
pub fn poses_csv(poses: &[Pose]) -> String {
    let mut s = String::from("xi_z,xi_x,phi\n");
    for p in poses {
        let _ = writeln!(s, "{:?},{:?},{:?}", p.xi_z, p.xi_x, p.phi);
    }
    s
}

/// What `uru3 calibrate` reads, loaded: the design, the measurements, the marker coordinates
/// and the truth, each with its name as given, and the value flags' text.
#[derive(Debug, Clone, Copy)]
pub struct CalibrateInputs<'a> {
    /// The design calibrated.
    pub design: &'a DesignFile,
    /// Its file as given.
    pub design_shown: &'a str,
    /// The measurements.
    pub measurements: &'a MeasurementSet,
    /// Their file as given.
    pub measurements_shown: &'a str,
    /// The marker coordinates (P frame) and their file as given; without them, unknowns.
    pub markers: Option<(&'a [Vector3<f64>], &'a str)>,
    /// A prototype's truth file, loaded, and its name as given.
    pub truth: Option<(&'a DesignFile, &'a str)>,
    /// `--held-out FRACTION|N`.
    pub held_out: Option<&'a str>,
    /// `--sigma-orientation` (rad).
    pub sigma_orientation: Option<&'a str>,
    /// `--sigma-marker` (length unit).
    pub sigma_marker: Option<&'a str>,
}

/// A calibration, its verification and the texts of its files.
#[derive(Debug, Clone)]
pub struct CalibrateOutcome {
    /// The options of the identification.
    pub options: CalibrationOptions,
    /// The identification.
    pub calibration: Calibration,
    /// The true errors, with a truth.
    pub truth: Option<GeometryErrors>,
    /// The verification on the held-out rows.
    pub verification: Verification,
    /// Rows identified from.
    pub identification_rows: usize,
}

impl CalibrateOutcome {
    /// Everything the run reports, for the summary and the report page.
    pub fn run<'a>(&'a self, inputs: &CalibrateInputs<'a>) -> CalibrationRun<'a> {
        CalibrationRun {
            design: inputs.design,
            design_path: inputs.design_shown,
            measurements_path: inputs.measurements_shown,
            options: &self.options,
            calibration: &self.calibration,
            truth: self.truth.as_ref(),
            verification: &self.verification,
        }
    }
}

/// The true errors of a prototype's truth file: a design file of the same mechanism with a
/// `[calibration]`.
fn truth_errors(
    truth: &DesignFile,
    truth_shown: &str,
    design: &DesignFile,
    design_shown: &str,
) -> Result<GeometryErrors, InputError> {
    if truth.mechanism != design.mechanism {
        return Err(InputError(format!(
            "{truth_shown}: [mechanism] differs from {design_shown}'s: the truth of another design"
        )));
    }
    truth.calibration.ok_or_else(|| {
        InputError(format!(
            "{truth_shown}: no [calibration] section: not a prototype's truth (uru3 prototype writes one)"
        ))
    })
}

/// `--held-out FRACTION|N`: a fraction in [0, 1) of the rows or a whole number of rows, leaving
/// at least one row to identify from; default [`DEFAULT_HELD_OUT`] with a truth, else none.
pub fn held_out_flag(text: Option<&str>, rows: usize, truth: bool) -> Result<usize, InputError> {
    let Some(t) = text else {
        return Ok(if truth {
            (DEFAULT_HELD_OUT * rows as f64).floor() as usize
        } else {
            0
        });
    };
    let bad = || {
        InputError(format!(
            "--held-out: expected a fraction in [0, 1) or a whole number of rows below the {rows} of the file, got '{}'",
            uru3::io::toml_text::excerpt(t, 40)
        ))
    };
    let t = t.trim();
    if let Ok(n) = t.parse::<usize>() {
        return if n < rows { Ok(n) } else { Err(bad()) };
    }
    match t.parse::<f64>() {
        Ok(f) if (0.0..1.0).contains(&f) => Ok((f * rows as f64).floor() as usize),
        _ => Err(bad()),
    }
}

/// Calibrate: the inputs checked (marker count, noise, truth, held-out rows, in that order),
/// the rows held out of the identification ([`held_out_rows`]) set apart, the identification
/// (rows without orientation placed by the design's working mode and tilt limit), and its
/// verification on the held-out rows.
pub fn run_calibration(inputs: &CalibrateInputs) -> Result<CalibrateOutcome, InputError> {
    let design = inputs.design;
    let mech = &design.mechanism;
    let set = inputs.measurements;
    let shown = inputs.measurements_shown;
    if let Some((m, path)) = inputs.markers {
        if m.len() != set.marker_count {
            return Err(InputError(format!(
                "{path}: {} marker(s), but {shown} has columns for {}",
                m.len(),
                set.marker_count
            )));
        }
    }
    let defaults = CalibrationOptions::for_design(mech);
    let (sigma_orientation, sigma_marker) = sigma_flags(
        inputs.sigma_orientation,
        inputs.sigma_marker,
        (defaults.sigma_orientation, defaults.sigma_marker),
        true,
    )?;
    let truth = inputs
        .truth
        .map(|(t, s)| truth_errors(t, s, design, inputs.design_shown))
        .transpose()?;
    let held = held_out_flag(inputs.held_out, set.rows.len(), truth.is_some())?;
    let held_rows = held_out_rows(set.rows.len(), held);
    let (used, kept): (Vec<_>, Vec<_>) = set
        .rows
        .iter()
        .enumerate()
        .partition(|(k, _)| !held_rows.contains(k));
    let identification = MeasurementSet {
        rows: used.into_iter().map(|(_, r)| r.clone()).collect(),
        ..set.clone()
    };
    let held_set = MeasurementSet {
        rows: kept.into_iter().map(|(_, r)| r.clone()).collect(),
        ..set.clone()
    };
    // The design's working mode (the signs of det Q and det M along its field, which a saved
    // design keeps over its workspace): which assembly a row without orientation is on.
    let working_mode = design
        .workspace
        .zip(design.field.as_ref())
        .and_then(|(ws, field)| {
            let pose = field.pose(0.5 * ws.xi_x_max, 0.0);
            let cfg = uru3::kinematics::ik::inverse_kinematics_at(mech, &pose).ok()?;
            let s = uru3::kinematics::singularity::singularity_measures(&cfg);
            Some((s.det_q.signum(), s.det_m.signum()))
        });
    let options = CalibrationOptions {
        sigma_orientation,
        sigma_marker,
        markers: inputs.markers.map(|(m, _)| m.to_vec()),
        working_mode,
        max_tilt: design.workspace.map(|ws| ws.xi_x_max),
        ..defaults
    };
    let calibration = calibrate(mech, &design.tolerance, &identification, &options)
        .map_err(|e| InputError(format!("{shown}: cannot calibrate: {e}")))?;
    let verification = Verification::new(
        mech,
        &design.tolerance,
        &calibration,
        &held_set,
        truth.as_ref(),
        &options,
    )
    .map_err(|e| InputError(format!("{shown}: cannot verify on the held-out rows: {e}")))?;
    Ok(CalibrateOutcome {
        options,
        calibration,
        truth,
        verification,
        identification_rows: identification.rows.len(),
    })
}

/// `summary.json` of a calibration, with its final line break.
pub fn calibration_summary_text(run: &CalibrationRun) -> String {
    pretty(&calibration_summary(run))
}

/// The calibrated design file: the design with the identified errors as its `[calibration]`,
/// under a header naming where it came from.
pub fn calibrated_design_toml(outcome: &CalibrateOutcome, inputs: &CalibrateInputs) -> String {
    let calibrated = DesignFile {
        calibration: Some(outcome.calibration.errors),
        ..inputs.design.clone()
    };
    format!(
        "# uru3 calibrate: {} calibrated from {} ({} rows, {} identified combinations, {} not identifiable)\n{}",
        uru3::io::toml_text::excerpt(inputs.design_shown, 200),
        uru3::io::toml_text::excerpt(inputs.measurements_shown, 200),
        outcome.identification_rows,
        outcome.calibration.identified.len(),
        outcome.calibration.unidentifiable.len(),
        calibrated.to_toml()
    )
}

/// A summary's text: pretty JSON and a final line break.
fn pretty(v: &serde_json::Value) -> String {
    // A `Value` of strings, numbers and containers always serialises.
    serde_json::to_string_pretty(v).unwrap_or_default() + "\n"
}
