//! `uru3 calibrate`: a built mechanism's geometric errors identified from a measurement file
//! (`uru3::calibration::identification`), written as one output set: the calibrated design
//! (the design with a `[calibration]` section), `summary.json` and `report.html`. With a
//! prototype's `truth.toml` the identified errors are compared with the true ones and the
//! calibration verified on rows held out of the identification
//! (`uru3::calibration::verification`).

use crate::args::CalibrateArgs;
use crate::input::{load_design, InputError};
use crate::output::{outln, OutputSet, SetKind};
use crate::settings::sigma_flags;
use anyhow::Result;
use std::path::Path;
use uru3::calibration::identification::{calibrate, CalibrationOptions};
use uru3::calibration::measurement::MeasurementSet;
use uru3::io::design_file::DesignFile;
use uru3_cli::answers::calibration::{
    calibration_summary, held_out_rows, is_calibration_summary, residual_rms, CalibrationRun,
    Verification,
};
use uru3_cli::io::measurements_csv::{read_marker_coordinates, read_measurements};

/// The output set of `uru3 calibrate`.
static CALIBRATION_SET: SetKind = SetKind {
    name: "calibration",
    summary: "summary.json",
    is_summary: is_calibration_summary,
};

/// The fraction of rows held out for the verification when a truth is given and `--held-out`
/// is not.
pub const DEFAULT_HELD_OUT: f64 = 0.2;

/// Run `uru3 calibrate`.
pub fn run(args: &CalibrateArgs) -> Result<()> {
    let (Some(design_path), Some(measurements_path), Some(out)) = (
        args.design.as_deref(),
        args.measurements.as_deref(),
        args.out.as_deref(),
    ) else {
        return Err(InputError("calibrate needs --design, --measurements and --out".into()).into());
    };
    let design = load_design(design_path)?;
    let mech = &design.mechanism;
    let set = read_measurements(measurements_path).map_err(InputError::from)?;
    let markers = match &args.markers {
        Some(p) => {
            let m = read_marker_coordinates(p).map_err(InputError::from)?;
            if m.len() != set.marker_count {
                return Err(InputError(format!(
                    "{}: {} marker(s), but {} has columns for {}",
                    p.display(),
                    m.len(),
                    measurements_path.display(),
                    set.marker_count
                ))
                .into());
            }
            Some(m)
        }
        None => None,
    };
    let defaults = CalibrationOptions::for_design(mech);
    let (sigma_orientation, sigma_marker) = sigma_flags(
        args.sigma_orientation.as_deref(),
        args.sigma_marker.as_deref(),
        (defaults.sigma_orientation, defaults.sigma_marker),
        true,
    )?;
    let truth = args
        .truth
        .as_deref()
        .map(|t| load_truth(t, &design, design_path))
        .transpose()?;
    let held = held_out_flag(args.held_out.as_deref(), set.rows.len(), truth.is_some())?;
    let mut output = OutputSet::prepare(out, false, &CALIBRATION_SET)?;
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
    let opts = CalibrationOptions {
        sigma_orientation,
        sigma_marker,
        markers,
        working_mode,
        max_tilt: design.workspace.map(|ws| ws.xi_x_max),
        ..defaults
    };
    let cal = calibrate(mech, &design.tolerance, &identification, &opts).map_err(|e| {
        InputError(format!(
            "{}: cannot calibrate: {e}",
            measurements_path.display()
        ))
    })?;
    let verification = Verification::new(
        mech,
        &design.tolerance,
        &cal,
        &held_set,
        truth.as_ref(),
        &opts,
    )
    .map_err(|e| {
        InputError(format!(
            "{}: cannot verify on the held-out rows: {e}",
            measurements_path.display()
        ))
    })?;
    let run = CalibrationRun {
        design: &design,
        design_path: &design_path.display().to_string(),
        measurements_path: &measurements_path.display().to_string(),
        options: &opts,
        calibration: &cal,
        truth: truth.as_ref(),
        verification: &verification,
    };
    let summary = calibration_summary(&run);
    let summary_text = serde_json::to_string_pretty(&summary)?;
    let calibrated = DesignFile {
        calibration: Some(cal.errors),
        ..design.clone()
    };
    let header = format!(
        "# uru3 calibrate: {} calibrated from {} ({} rows, {} identified combinations, {} not identifiable)\n",
        uru3::io::toml_text::excerpt(&design_path.display().to_string(), 200),
        uru3::io::toml_text::excerpt(&measurements_path.display().to_string(), 200),
        identification.rows.len(),
        cal.identified.len(),
        cal.unidentifiable.len()
    );
    output.write(
        Path::new("design.toml"),
        (header + &calibrated.to_toml()).as_bytes(),
    )?;
    output.write(
        Path::new("summary.json"),
        (summary_text.clone() + "\n").as_bytes(),
    )?;
    let html = crate::render::render_calibration(&run, &summary_text)?;
    output.write(Path::new("report.html"), html.as_bytes())?;
    let shown = output.shown().to_path_buf();
    output.commit()?;
    print_summary(&run)?;
    outln!("wrote {}", shown.display())?;
    Ok(())
}

/// A prototype's `truth.toml`: a design file of the same mechanism with a `[calibration]`.
fn load_truth(path: &Path, design: &DesignFile, design_path: &Path) -> Result<TruthErrors> {
    let t = load_design(path)?;
    if t.mechanism != design.mechanism {
        return Err(InputError(format!(
            "{}: [mechanism] differs from {}'s: the truth of another design",
            path.display(),
            design_path.display()
        ))
        .into());
    }
    t.calibration.ok_or_else(|| {
        InputError(format!(
            "{}: no [calibration] section: not a prototype's truth (uru3 prototype writes one)",
            path.display()
        ))
        .into()
    })
}

/// The true errors a `--truth` file gives.
type TruthErrors = uru3::calibration::geometry::GeometryErrors;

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

fn print_summary(run: &CalibrationRun) -> Result<()> {
    let c = run.calibration;
    let f = |v: Option<f64>, unit: &str| {
        v.map_or_else(|| "none".to_string(), |x| format!("{x:.3e} {unit}"))
    };
    outln!(
        "calibration: {} identified combinations, {} not identifiable, {} outlier row(s); {} residual evaluations, variance factor {:.3}",
        c.identified.len(),
        c.unidentifiable.len(),
        c.outliers.len(),
        c.evaluations,
        c.variance_factor
    )?;
    outln!(
        "  rms orientation residual {} before, {} after; rms marker residual {} before, {} after",
        f(residual_rms(c, &c.before, |r| r.orientation), "rad"),
        f(residual_rms(c, &c.after, |r| r.orientation), "rad"),
        f(residual_rms(c, &c.before, |r| r.marker_rms), ""),
        f(residual_rms(c, &c.after, |r| r.marker_rms), "")
    )?;
    if !c.outliers.is_empty() {
        let lines: Vec<String> = c.outliers.iter().map(|o| o.line.to_string()).collect();
        outln!("  outliers at lines {}", lines.join(", "))?;
    }
    let v = run.verification;
    if v.rows > 0 {
        outln!(
            "  held out {} rows: rms orientation error {} before, {} after",
            v.rows,
            f(v.rms_before, "rad"),
            f(v.rms_after, "rad")
        )?;
        if !v.gross_lines.is_empty() {
            let lines: Vec<String> = v.gross_lines.iter().map(|l| l.to_string()).collect();
            outln!(
                "  held-out rows failing the residual test (left out of those RMS): lines {}",
                lines.join(", ")
            )?;
        }
    }
    if let Some(t) = &v.truth {
        let h = &t.held_out;
        let bound = h.poses.iter().map(|p| p.bound_full).fold(0.0, f64::max);
        outln!(
            "  against the truth: largest |estimate - truth| {:.2} standard errors over the identified combinations",
            t.largest_z
        )?;
        if h.poses.is_empty() {
            outln!("  compensation not checked: no held-out row measures the orientation (the wanted poses)")?;
            return Ok(());
        }
        outln!(
            "  compensated at {} held-out orientations: rms orientation error {:.3e} rad before, {:.3e} after; O moved {:.3e} at most (bound {:.3e}), predicted to {:.3e} up to an offset of {:.3e}",
            h.poses.len(),
            h.rms_orientation_before,
            h.rms_orientation_after,
            h.max_center_true,
            bound,
            h.max_center_miss,
            nalgebra::Vector3::from(h.center_offset).norm()
        )?;
    }
    Ok(())
}
