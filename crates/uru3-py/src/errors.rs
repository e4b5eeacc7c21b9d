//! Errors and argument conversion at the Python boundary: bad input as `ValueError`, the
//! guard that turns a panic into `RuntimeError`, and whole-number arguments (`TypeError`
//! unless an integer).

use super::*;

/// Bad input as Python's `ValueError`.
pub(super) fn value_error(e: impl ToString) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Run the body of the exported function `what`, the last resort against a panic crossing into
/// Python (PyO3 would raise `PanicException`, which is not an `Exception`): a panic, here or on
/// a rayon thread of the body, becomes `RuntimeError` with its message.
pub(super) fn guard<T>(what: &str, body: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(body)) {
        Ok(r) => r,
        Err(payload) => {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "no message".into());
            Err(PyRuntimeError::new_err(format!(
                "uru3.{what}: internal error (please report it): {msg}"
            )))
        }
    }
}

/// A whole number argument `name` in `0..=u64::MAX`: `TypeError` unless it is a Python or NumPy
/// integer (a bool is not); `refuse(text)`, with the number as Python prints it, when it does not
/// fit (negative, or ≥ 2⁶⁴: Python's integers have no bound).
pub(super) fn whole(
    v: &Bound<'_, PyAny>,
    name: &str,
    refuse: impl Fn(String) -> PyErr,
) -> PyResult<u64> {
    let int = integer(v, name)?;
    int.extract::<u64>()
        .map_err(|_| refuse(int.str().map(|s| s.to_string()).unwrap_or_default()))
}

/// The Python integer of `v` (its `__index__`): `TypeError` naming `name` unless it is a Python
/// or NumPy integer (a bool is not).
pub(super) fn integer<'py>(v: &Bound<'py, PyAny>, name: &str) -> PyResult<Bound<'py, PyAny>> {
    if v.hasattr("__index__")? && !v.is_instance_of::<pyo3::types::PyBool>() {
        return v.call_method0("__index__");
    }
    Err(PyTypeError::new_err(format!(
        "{name}: expected a whole number, got {} {}",
        v.get_type().name()?,
        v.repr()?
    )))
}

/// A test hook, not a feature: panics inside [`guard`] with `message`, so that the tests can
/// check that a panic reaches Python as `RuntimeError`.
#[pyfunction]
pub(super) fn _panic_for_test(message: String) -> PyResult<()> {
    guard("_panic_for_test", || panic!("{message}"))
}
