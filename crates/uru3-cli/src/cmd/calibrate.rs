//! `uru3 calibrate`: a built mechanism's geometric errors identified from a measurement file
//! (`uru3::calibration::identification`), written as one output set: the calibrated design
//! (the design with a `[calibration]` section), `summary.json` and `report.html`. With a
//! prototype's `truth.toml` the identified errors are compared with the true ones and the
//! calibration verified on rows held out of the identification
//! (`uru3::calibration::verification`).

use crate::args::CalibrateArgs;
use crate::output::{outln, OutputSet, SetKind};
use anyhow::Result;
use std::path::Path;
use std::process::ExitCode;
use uru3_answers::answers::calibration::{is_calibration_summary, residual_rms, CalibrationRun};
use uru3_answers::answers::calibration_runs::{
    calibrated_design_toml, calibration_summary_text, run_calibration, CalibrateInputs,
};
use uru3_answers::io::input::{load_design, InputError};
use uru3_answers::io::measurements_csv::{read_marker_coordinates, read_measurements};

/// The output set of `uru3 calibrate`.
static CALIBRATION_SET: SetKind = SetKind {
    name: "calibration",
    summary: "summary.json",
    is_summary: is_calibration_summary,
};

/// Run `uru3 calibrate`.
pub fn run(args: &CalibrateArgs) -> Result<ExitCode> {
    let (Some(design_path), Some(measurements_path), Some(out)) = (
        args.design.as_deref(),
        args.measurements.as_deref(),
        args.out.as_deref(),
    ) else {
        return Err(InputError("calibrate needs --design, --measurements and --out".into()).into());
    };
    let design = load_design(design_path)?;
    let set = read_measurements(measurements_path).map_err(InputError::from)?;
    let markers = args
        .markers
        .as_deref()
        .map(|p| read_marker_coordinates(p).map(|m| (m, p.display().to_string())))
        .transpose()
        .map_err(InputError::from)?;
    let truth = args
        .truth
        .as_deref()
        .map(|t| load_design(t).map(|d| (d, t.display().to_string())))
        .transpose()?;
    let design_shown = design_path.display().to_string();
    let measurements_shown = measurements_path.display().to_string();
    let inputs = CalibrateInputs {
        design: &design,
        design_shown: &design_shown,
        measurements: &set,
        measurements_shown: &measurements_shown,
        markers: markers.as_ref().map(|(m, s)| (&m[..], s.as_str())),
        truth: truth.as_ref().map(|(d, s)| (d, s.as_str())),
        held_out: args.held_out.as_deref(),
        sigma_orientation: args.sigma_orientation.as_deref(),
        sigma_marker: args.sigma_marker.as_deref(),
    };
    let mut output = OutputSet::prepare(out, false, &CALIBRATION_SET)?;
    let outcome = run_calibration(&inputs)?;
    let run = outcome.run(&inputs);
    let summary_text = calibration_summary_text(&run);
    output.write(
        Path::new("design.toml"),
        calibrated_design_toml(&outcome, &inputs).as_bytes(),
    )?;
    output.write(Path::new("summary.json"), summary_text.as_bytes())?;
    let html = crate::render::render_calibration(&run, summary_text.trim_end())?;
    output.write(Path::new("report.html"), html.as_bytes())?;
    let shown = output.shown().to_path_buf();
    output.commit()?;
    print_summary(&run)?;
    outln!("wrote {}", shown.display())?;
    Ok(ExitCode::SUCCESS)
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
