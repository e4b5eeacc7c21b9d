//! `uru3 tolerance --pose` for Python: the Monte Carlo samples, seed and distribution
//! validated by the CLI's rules (`uru3_answers::io::flags`), and the report as JSON text.

use super::*;

/// `uru3 tolerance --pose --json` at `pose`, as JSON text.
#[pyfunction]
#[pyo3(signature = (target, pose, samples, seed, distribution))]
pub(super) fn tolerance_json(
    py: Python<'_>,
    target: Target<'_>,
    pose: (f64, f64, f64),
    samples: &Bound<'_, PyAny>,
    seed: &Bound<'_, PyAny>,
    distribution: &str,
) -> PyResult<String> {
    guard("tolerance", || {
        tolerance_of(py, &target, pose, samples, seed, distribution)
    })
}

/// The body of [`tolerance_json`].
fn tolerance_of(
    py: Python<'_>,
    target: &Target<'_>,
    pose: (f64, f64, f64),
    samples: &Bound<'_, PyAny>,
    seed: &Bound<'_, PyAny>,
    distribution: &str,
) -> PyResult<String> {
    let d = target.design();
    let pose = pose_of(pose)?;
    let samples = whole(samples, "samples", |got| {
        value_error(samples_refusal("samples", &got))
    })?;
    let samples = samples_value("samples", samples).map_err(value_error)?;
    let seed = whole(seed, "seed", seed_refusal)?;
    let distribution = distribution_value("distribution", distribution).map_err(value_error)?;
    let opts = MonteCarloOptions {
        samples,
        distribution,
        seed,
    };
    let report = py.detach(|| analyse_pose(&d.mechanism, &d.tolerance, &pose, &opts));
    serde_json::to_string(&report).map_err(value_error)
}
