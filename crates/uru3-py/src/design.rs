//! `uru3 design` for Python: the spec settled with the CLI's overrides and refusals, the run
//! with a Python progress callback, and the texts of `summary.json` and `design.toml`.

use super::*;

/// Progress of a design run handed to a Python callable `progress(stage, done, total, best)`,
/// called with the GIL from the solver's thread. An exception in it (Ctrl-C included) is kept,
/// later calls are skipped, and the run's result is replaced by it.
struct PyProgress {
    callback: Option<Py<PyAny>>,
    stage: Mutex<String>,
    failed: AtomicBool,
    error: Mutex<Option<PyErr>>,
}

impl PyProgress {
    fn call(&self, stage: &str, done: usize, total: usize, best: f64) {
        let Some(cb) = &self.callback else { return };
        if self.failed.load(Ordering::Relaxed) {
            return;
        }
        Python::attach(|py| {
            let r = py
                .check_signals()
                .and_then(|()| cb.call1(py, (stage, done, total, best)).map(drop));
            if let Err(e) = r {
                self.failed.store(true, Ordering::Relaxed);
                *self.error.lock().unwrap_or_else(|p| p.into_inner()) = Some(e);
            }
        });
    }
}

impl Observer for PyProgress {
    fn stage(&self, name: &str) {
        *self.stage.lock().unwrap_or_else(|p| p.into_inner()) = name.to_string();
        self.call(name, 0, 0, f64::NAN);
    }

    fn observe(&self, done: usize, total: usize, best: f64) {
        let stage = self.stage.lock().unwrap_or_else(|p| p.into_inner()).clone();
        self.call(&stage, done, total, best);
    }
}

/// `uru3 design` with the spec file `spec` (or the paper's case) and the given overrides: the
/// text of `summary.json` and of `design.toml` (None when nothing is delivered).
#[pyfunction]
#[pyo3(signature = (spec, xi_x_max, zeta, field, seed, budget, progress))]
#[allow(clippy::too_many_arguments)]
pub(super) fn design_json(
    py: Python<'_>,
    spec: Option<PathBuf>,
    xi_x_max: Option<f64>,
    zeta: Option<f64>,
    field: Option<String>,
    seed: Option<Bound<'_, PyAny>>,
    budget: Option<Bound<'_, PyAny>>,
    progress: Option<Py<PyAny>>,
) -> PyResult<(String, Option<String>)> {
    guard("design", || {
        let seed = seed.map(|s| whole(&s, "seed", seed_refusal)).transpose()?;
        let budget = budget
            .map(|b| {
                whole(&b, "budget", |t| value_error(budget_refusal(t)))
                    .and_then(|b| usize::try_from(b).map_err(|_| value_error(budget_refusal(b))))
            })
            .transpose()?;
        let spec = settle_spec(&SpecOverrides {
            spec: spec.as_deref(),
            xi_x_max,
            zeta,
            field: field.as_deref(),
            seed,
            budget,
        })
        .map_err(|e| value_error(e.0))?;
        design_run(py, &spec, progress)
    })
}

/// The refusal of a seed that is not in `0..=u64::MAX` (`got` as Python prints it).
pub(super) fn seed_refusal(got: String) -> PyErr {
    value_error(flags::seed_refusal("seed", &got))
}

/// The run of [`design_json`] for a settled spec.
fn design_run(
    py: Python<'_>,
    spec: &uru3_core::design::optimisation::Spec,
    progress: Option<Py<PyAny>>,
) -> PyResult<(String, Option<String>)> {
    let observer = PyProgress {
        callback: progress,
        stage: Mutex::new(String::new()),
        failed: AtomicBool::new(false),
        error: Mutex::new(None),
    };
    let settings = FlowSettings::default();
    let t0 = std::time::Instant::now();
    let outcome = py.detach(|| run(spec, &settings, &observer));
    let seconds = t0.elapsed().as_secs_f64();
    if let Some(e) = observer
        .error
        .into_inner()
        .unwrap_or_else(|p| p.into_inner())
    {
        return Err(e);
    }
    let outcome = outcome.map_err(value_error)?;
    let text =
        serde_json::to_string_pretty(&summary(&outcome, spec, seconds)).map_err(value_error)?;
    let toml = delivered_design_file(&outcome, spec).map(|f| design_toml(&f, &outcome, spec));
    Ok((text, toml))
}
