//! The calibration commands for Python: `uru3 prototype` (a simulated prototype's files),
//! `uru3 calibrate plan` (the poses to measure) and `uru3 calibrate` (the identified
//! design), with the CLI's flags' text and refusals; a calibration file given by its path or
//! as text in memory.

use super::*;

/// The name of what a calibration function was given, as its messages and summaries show it:
/// a design's file, or `<mechanism>`.
fn target_name(target: &Target<'_>) -> String {
    match target {
        Target::Design(d) => d.path.clone(),
        Target::Mechanism(_) => "<mechanism>".to_string(),
    }
}

/// `uru3 prototype` of `target` at `poses` (an `(n, 3)` array of `(xi_z, xi_x, phi)`, rad) or,
/// without them, at `n` poses planned over the design's workspace; the other arguments are the
/// flags' text (`None`: not given), refused with the CLI's messages. The texts of
/// `summary.json`, `measurements.csv`, `markers.csv` (None without markers) and `truth.toml`.
#[pyfunction]
#[pyo3(signature = (target, poses, n, seed, sigma_orientation, sigma_marker, markers, no_orientation, outliers, outlier_size))]
#[allow(clippy::too_many_arguments)]
pub(super) fn prototype_files(
    py: Python<'_>,
    target: Target<'_>,
    poses: Option<Bound<'_, PyAny>>,
    n: Option<String>,
    seed: Option<String>,
    sigma_orientation: Option<String>,
    sigma_marker: Option<String>,
    markers: Option<String>,
    no_orientation: bool,
    outliers: Option<String>,
    outlier_size: Option<String>,
) -> PyResult<(String, String, Option<String>, String)> {
    guard("prototype", || {
        let design = target.design();
        let shown = target_name(&target);
        let flags = PrototypeFlags {
            measuring: MeasuringFlags {
                no_orientation,
                markers: markers.as_deref(),
                sigma_orientation: sigma_orientation.as_deref(),
                sigma_marker: sigma_marker.as_deref(),
            },
            seed: seed.as_deref(),
            outliers: outliers.as_deref(),
            outlier_size: outlier_size.as_deref(),
            n: n.as_deref(),
        };
        let opts = prototype_options(&design, &flags).map_err(value_error)?;
        let given = poses
            .map(|a| pose_array(&a).and_then(|a| commanded_poses(&a)))
            .transpose()?;
        let run = py.detach(|| {
            let poses = match given {
                Some(p) => p,
                None => planned_prototype_poses(&design, &shown, flags.n, &opts)?,
            };
            run_prototype(&design, &shown, &opts, &poses)
        });
        let run = run.map_err(value_error)?;
        Ok((run.summary, run.measurements, run.markers, run.truth))
    })
}

/// The commanded poses of a prototype: an `(n, 3)` array ([`pose_array`]), 1 ≤ n ≤ the CLI's
/// pose-file limit, every pose finite and within [`POSE_LIMITS`](uru3_core::model::pose::POSE_LIMITS).
fn commanded_poses(a: &PyReadonlyArray2<'_, f64>) -> PyResult<Vec<Pose>> {
    let v = a.as_array();
    if v.nrows() == 0 || v.nrows() > MAX_PROTOTYPE_POSES {
        return Err(value_error(format!(
            "poses: {} rows, expected 1 to {MAX_PROTOTYPE_POSES} (the most of one prototype)",
            v.nrows()
        )));
    }
    v.outer_iter()
        .enumerate()
        .map(|(i, r)| {
            let p = [r[0], r[1], r[2]];
            let pose = Pose::new(p[0], p[1], p[2]);
            match pose.admissible() {
                Ok(()) => Ok(pose),
                Err(_) => Err(out_of_range(i, p)),
            }
        })
        .collect()
}

/// `uru3 calibrate plan` of `target` with the flags' text (`None`: not given), refused with the
/// CLI's messages: the text of `summary.json`, and the planned and the random poses as
/// `(xi_z, xi_x, phi)` rows (rad), the numbers of `poses.csv` and `random-poses.csv`.
#[pyfunction]
#[pyo3(signature = (target, n, seed, sigma_orientation, sigma_marker, markers, no_orientation, markers_unknown))]
#[allow(clippy::too_many_arguments)]
#[allow(clippy::type_complexity)]
pub(super) fn plan_files(
    py: Python<'_>,
    target: Target<'_>,
    n: Option<String>,
    seed: Option<String>,
    sigma_orientation: Option<String>,
    sigma_marker: Option<String>,
    markers: Option<String>,
    no_orientation: bool,
    markers_unknown: bool,
) -> PyResult<(String, Vec<[f64; 3]>, Vec<[f64; 3]>)> {
    guard("plan", || {
        let design = target.design();
        let shown = target_name(&target);
        let flags = PlanFlags {
            measuring: MeasuringFlags {
                no_orientation,
                markers: markers.as_deref(),
                sigma_orientation: sigma_orientation.as_deref(),
                sigma_marker: sigma_marker.as_deref(),
            },
            n: n.as_deref(),
            markers_unknown,
            seed: seed.as_deref(),
        };
        let run = py
            .detach(|| run_plan(&design, &shown, &flags))
            .map_err(value_error)?;
        let rows = |p: &[Pose]| p.iter().map(|p| [p.xi_z, p.xi_x, p.phi]).collect();
        Ok((
            run.summary,
            rows(&run.plan.poses),
            rows(&run.plan.random_poses),
        ))
    })
}

/// Design-file text parsed and validated; `name` stands for the file in messages. Text over
/// 1 MiB (the limit of a design file read from disk) is refused before it is parsed.
pub(super) fn design_from_text(text: &str, name: &str) -> PyResult<DesignFile> {
    if text.len() > MAX_TOML_BYTES {
        return Err(value_error(format!(
            "{}: the design file is longer than {MAX_TOML_BYTES} bytes (1 MiB), the limit of a design file",
            uru3_core::io::toml_text::excerpt(name, 80)
        )));
    }
    DesignFile::parse(text, name).map_err(value_error)
}

/// A calibration file given either by its path or as `(name, text)` in memory (the path wins
/// when both are given).
enum Source {
    Path(PathBuf),
    Text { name: String, text: String },
}

impl Source {
    fn of(path: Option<PathBuf>, text: Option<(String, String)>) -> Option<Self> {
        match (path, text) {
            (Some(p), _) => Some(Source::Path(p)),
            (None, Some((name, text))) => Some(Source::Text { name, text }),
            (None, None) => None,
        }
    }

    /// Read it with `from_path` or `from_text`: the value and the name messages give it.
    fn read<T>(
        self,
        from_path: impl FnOnce(&std::path::Path) -> PyResult<T>,
        from_text: impl FnOnce(&str, &str) -> PyResult<T>,
    ) -> PyResult<(T, String)> {
        match self {
            Source::Path(p) => Ok((from_path(&p)?, p.display().to_string())),
            Source::Text { name, text } => Ok((from_text(&name, &text)?, name)),
        }
    }
}

/// `uru3 calibrate` of `target` from a measurement file (`measurements`: a path, or
/// `(name, text)`), with the marker coordinates and a prototype's truth given the same way
/// (`None`: not given) and the flags' text, refused with the CLI's messages: the texts of
/// `summary.json` and of the calibrated `design.toml`.
#[pyfunction]
#[pyo3(signature = (target, measurements_path, measurements_text, markers_path, markers_text, truth_path, truth_text, held_out, sigma_orientation, sigma_marker))]
#[allow(clippy::too_many_arguments)]
pub(super) fn calibrate_files(
    py: Python<'_>,
    target: Target<'_>,
    measurements_path: Option<PathBuf>,
    measurements_text: Option<(String, String)>,
    markers_path: Option<PathBuf>,
    markers_text: Option<(String, String)>,
    truth_path: Option<PathBuf>,
    truth_text: Option<(String, String)>,
    held_out: Option<String>,
    sigma_orientation: Option<String>,
    sigma_marker: Option<String>,
) -> PyResult<(String, String)> {
    guard("calibrate", || {
        let design = target.design();
        let design_shown = target_name(&target);
        let (set, measurements_shown) = Source::of(measurements_path, measurements_text)
            .ok_or_else(|| {
                value_error("measurements: a file or a prototype's measurements are needed")
            })?
            .read(
                |p| read_measurements(p).map_err(value_error),
                |name, text| parse_measurements(name, text).map_err(value_error),
            )?;
        let markers = Source::of(markers_path, markers_text)
            .map(|s| {
                s.read(
                    |p| read_marker_coordinates(p).map_err(value_error),
                    |name, text| parse_marker_coordinates(name, text).map_err(value_error),
                )
            })
            .transpose()?;
        let truth = Source::of(truth_path, truth_text)
            .map(|s| {
                s.read(
                    |p| load_design(p).map_err(value_error),
                    |name, text| design_from_text(text, name),
                )
            })
            .transpose()?;
        let inputs = CalibrateInputs {
            design: &design,
            design_shown: &design_shown,
            measurements: &set,
            measurements_shown: &measurements_shown,
            markers: markers.as_ref().map(|(m, s)| (&m[..], s.as_str())),
            truth: truth.as_ref().map(|(d, s)| (d, s.as_str())),
            held_out: held_out.as_deref(),
            sigma_orientation: sigma_orientation.as_deref(),
            sigma_marker: sigma_marker.as_deref(),
        };
        let outcome = py
            .detach(|| run_calibration(&inputs))
            .map_err(value_error)?;
        Ok((
            calibration_summary_text(&outcome.run(&inputs)),
            calibrated_design_toml(&outcome, &inputs),
        ))
    })
}
