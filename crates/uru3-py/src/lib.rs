//! `uru3._uru3`, the native half of the Python package `uru3`: thin PyO3 wrappers over
//! the library and over the tool's answers (`uru3_cli::answers`), so that every number a Python
//! user gets is the one the command line prints. The Python half (`python/uru3/__init__.py`)
//! turns the JSON answers into attribute objects and adapts progress callbacks.
//!
//! Frames and units are those of CONVENTIONS §1: poses are Z-X-Z angles `(xi_z, xi_x, phi)` in rad (paper eq. 1),
//! lengths are in the design's unit, vectors are relative to O in base axes.
//!
//! Errors: bad input raises `ValueError` with the library's one-line message (file, line and
//! field where there is a file), a value of the wrong Python type `TypeError` (PyO3's argument
//! conversion, or [`whole`]), a file that cannot be written `OSError`. Nothing here panics on
//! user input, and no panic crosses into Python: every exported function runs its body through
//! [`guard`], which turns one into `RuntimeError` naming the function (a bug to report, not
//! bad input).

use numpy::ndarray::Axis;
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArrayDescrMethods, PyArrayMethods, PyReadonlyArray2,
    PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use uru3_cli::answers::calibration_runs::{
    calibrated_design_toml, calibration_summary_text, planned_prototype_poses, prototype_options,
    run_calibration, run_plan, run_prototype, CalibrateInputs, MeasuringFlags, PlanFlags,
    PrototypeFlags, MAX_PROTOTYPE_POSES,
};
use uru3_cli::answers::design::{delivered_design_file, design_toml, summary};
use uru3_cli::answers::fk::solutions_json;
use uru3_cli::answers::pose::pose_answer;
use uru3_cli::io::atomic::write_atomically;
use uru3_cli::io::input::{grid_poses, load_design};
use uru3_cli::io::measurements_csv::{
    parse_marker_coordinates, parse_measurements, read_marker_coordinates, read_measurements,
};
use uru3_cli::io::spec_overrides::{budget_refusal, settle_spec, SpecOverrides};
use uru3_core::accuracy::tolerance::{
    analyse_pose, Distribution, MonteCarloOptions, DEFAULT_SAMPLES, DEFAULT_SEED, MAX_SAMPLES,
};
use uru3_core::design::flow::{run, FlowSettings};
use uru3_core::design::optimisation::Observer;
use uru3_core::eval::batch::{BatchMut, Code, Stored};
use uru3_core::eval::kernel::{evaluate_rows, Poses};
use uru3_core::eval::report::{evaluate_pose, limb_reports, Detail};
use uru3_core::eval::schema::{row_is_finite, Column, CSV_HEADER, CSV_LEN, NUMBERS, POSE};
use uru3_core::io::design_file::{DesignFile, DEFAULT_ANGLE_TOLERANCE};
use uru3_core::io::toml_text::MAX_TOML_BYTES;
use uru3_core::kinematics::fk::forward_kinematics;
use uru3_core::kinematics::ik::{actuator_angles, inverse_kinematics_at};
use uru3_core::model::hardware::Hardware;
use uru3_core::model::mechanism::{Elbow, Mechanism};
use uru3_core::model::outcome::Status;
use uru3_core::model::pose::Pose;
use uru3_core::model::tolerances::Tolerance;

/// Bad input as Python's `ValueError`.
fn value_error(e: impl ToString) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Run the body of the exported function `what`, the last resort against a panic crossing into
/// Python (PyO3 would raise `PanicException`, which is not an `Exception`): a panic, here or on
/// a rayon thread of the body, becomes `RuntimeError` with its message.
fn guard<T>(what: &str, body: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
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
fn whole(v: &Bound<'_, PyAny>, name: &str, refuse: impl Fn(String) -> PyErr) -> PyResult<u64> {
    let int = integer(v, name)?;
    int.extract::<u64>()
        .map_err(|_| refuse(int.str().map(|s| s.to_string()).unwrap_or_default()))
}

/// The Python integer of `v` (its `__index__`): `TypeError` naming `name` unless it is a Python
/// or NumPy integer (a bool is not).
fn integer<'py>(v: &Bound<'py, PyAny>, name: &str) -> PyResult<Bound<'py, PyAny>> {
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
fn _panic_for_test(message: String) -> PyResult<()> {
    guard("_panic_for_test", || panic!("{message}"))
}

/// A 3-URU design (CONVENTIONS §1): lengths in the user's unit, angles in rad.
#[pyclass(name = "Mechanism", module = "uru3", frozen, eq)]
#[derive(Clone, PartialEq)]
struct PyMechanism {
    inner: Mechanism,
}

#[pymethods]
impl PyMechanism {
    #[new]
    #[pyo3(signature = (rp, rb, psi, zeta, l2, l3, elbow = None))]
    fn new(
        rp: f64,
        rb: f64,
        psi: f64,
        zeta: f64,
        l2: f64,
        l3: f64,
        elbow: Option<(Bound<'_, PyAny>, Bound<'_, PyAny>, Bound<'_, PyAny>)>,
    ) -> PyResult<Self> {
        guard("Mechanism", || {
            let e = |s: &Bound<'_, PyAny>| {
                let int = integer(s, "elbow")?;
                int.extract::<i64>()
                    .ok()
                    .and_then(Elbow::from_sign)
                    .ok_or_else(|| value_error(format!("elbow: {} is not +1 or -1", int)))
            };
            // None: the default elbows (+1, +1, +1).
            let elbows = match &elbow {
                Some((a, b, c)) => [e(a)?, e(b)?, e(c)?],
                None => [Elbow::Plus; 3],
            };
            Mechanism::try_new(rp, rb, psi, zeta, l2, l3, elbows)
                .map(|inner| PyMechanism { inner })
                .map_err(value_error)
        })
    }

    /// The `[mechanism]` of a design file (with its `[hardware]` limits, as the CLI reads it).
    #[staticmethod]
    fn from_file(path: PathBuf) -> PyResult<Self> {
        guard("Mechanism.from_file", || {
            Ok(PyMechanism {
                inner: load_design(&path).map_err(value_error)?.mechanism,
            })
        })
    }

    #[getter]
    fn rp(&self) -> f64 {
        self.inner.rp()
    }
    #[getter]
    fn rb(&self) -> f64 {
        self.inner.rb()
    }
    #[getter]
    fn psi(&self) -> f64 {
        self.inner.psi()
    }
    #[getter]
    fn zeta(&self) -> f64 {
        self.inner.zeta()
    }
    #[getter]
    fn l2(&self) -> f64 {
        self.inner.l2()
    }
    #[getter]
    fn l3(&self) -> f64 {
        self.inner.l3()
    }
    #[getter]
    fn elbow(&self) -> (i64, i64, i64) {
        let [a, b, c] = self.inner.elbows().map(|e| e.sign() as i64);
        (a, b, c)
    }

    fn __repr__(&self) -> String {
        let m = &self.inner;
        let (a, b, c) = self.elbow();
        format!(
            "Mechanism(rp={:?}, rb={:?}, psi={:?}, zeta={:?}, l2={:?}, l3={:?}, elbow=({a}, {b}, {c}))",
            m.rp(),
            m.rb(),
            m.psi(),
            m.zeta(),
            m.l2(),
            m.l3()
        )
    }
}

/// A design file: mechanism, tolerances, and (as `uru3 design` saves it) workspace, field and
/// hardware.
#[pyclass(name = "Design", module = "uru3", frozen)]
struct PyDesign {
    inner: DesignFile,
    /// Where it was read from, for messages (`<memory>` for one built in Python).
    path: String,
}

#[pymethods]
impl PyDesign {
    /// Read and validate a design file (TOML); a bad file raises `ValueError` naming the file,
    /// line and field.
    #[staticmethod]
    fn from_file(path: PathBuf) -> PyResult<Self> {
        guard("Design.from_file", || {
            Ok(PyDesign {
                inner: load_design(&path).map_err(value_error)?,
                path: path.display().to_string(),
            })
        })
    }

    /// Parse design-file text; `name` stands for the file in messages. Text over 1 MiB (the
    /// limit of a design file read from disk) raises `ValueError` before it is parsed.
    #[staticmethod]
    #[pyo3(signature = (text, name = "<string>"))]
    fn from_toml(text: &str, name: &str) -> PyResult<Self> {
        guard("Design.from_toml", || {
            Ok(PyDesign {
                inner: design_from_text(text, name)?,
                path: name.to_string(),
            })
        })
    }

    /// The file's text, as `uru3` writes design files.
    fn to_toml(&self) -> PyResult<String> {
        guard("Design.to_toml", || Ok(self.inner.to_toml()))
    }

    /// Write the file atomically, through the CLI's one writer (`uru3_cli::io::atomic`): a
    /// temporary file beside it, fsynced, renamed over it, the folder fsynced. A target that is
    /// not a regular file (device, FIFO, socket, folder) or in a missing folder raises
    /// `ValueError`, a failed write (no space left) `OSError`; both name the file, and no
    /// temporary file is left.
    fn to_file(&self, path: PathBuf) -> PyResult<()> {
        guard("Design.to_file", || {
            write_atomically(&path, self.inner.to_toml()).map_err(|e| {
                if e.is_bad_input() {
                    value_error(e)
                } else {
                    PyOSError::new_err(e.to_string())
                }
            })
        })
    }

    #[getter]
    fn mechanism(&self) -> PyMechanism {
        PyMechanism {
            inner: self.inner.mechanism,
        }
    }

    /// Δθ̄ of the `[tolerance]` section (rad).
    #[getter]
    fn angle_tolerance(&self) -> f64 {
        self.inner.tolerance.angle
    }

    /// `xi_x_max` of the `[workspace]` section (rad), or None.
    #[getter]
    fn xi_x_max(&self) -> Option<f64> {
        self.inner.workspace.as_ref().map(|w| w.xi_x_max)
    }

    /// Whether the file has a redundant-rotation field (`[field]`).
    #[getter]
    fn has_field(&self) -> bool {
        self.inner.field.is_some()
    }

    /// The field's redundant rotation `phi(xi_x, xi_z)` (rad); `ValueError` without a field.
    fn phi(&self, xi_x: f64, xi_z: f64) -> PyResult<f64> {
        guard("Design.phi", || match &self.inner.field {
            Some(f) => Ok(f.phi(xi_x, xi_z)),
            None => Err(value_error(format!(
                "{}: the design has no [field]",
                self.path
            ))),
        })
    }

    /// The poses of `uru3 eval --grid NXxNZ`, an `(n_x·n_z, 3)` array of `(xi_z, xi_x, phi)`
    /// rows, row-major in (xi_x, xi_z). `n_x`, `n_z` whole numbers (`TypeError` otherwise), in
    /// the range of `--grid` (`ValueError` otherwise, however large).
    fn grid<'py>(
        &self,
        py: Python<'py>,
        n_x: &Bound<'py, PyAny>,
        n_z: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        guard("Design.grid", || {
            // As `--grid NXxNZ` spells them, so that its own rule refuses what it refuses.
            let (n_x, n_z) = (integer(n_x, "n_x")?, integer(n_z, "n_z")?);
            // One flat row-major buffer (no vector per pose), shaped (n, 3).
            let flat: Vec<f64> = grid_poses(&self.inner, &self.path, &format!("{n_x}x{n_z}"))
                .map_err(value_error)?
                .flat_map(|p| [p.xi_z, p.xi_x, p.phi])
                .collect();
            let n = flat.len() / 3;
            let a = numpy::ndarray::Array2::from_shape_vec((n, 3), flat).map_err(value_error)?;
            Ok(a.into_pyarray(py))
        })
    }

    fn __repr__(&self) -> String {
        let xi_x_max = self
            .xi_x_max()
            .map_or("None".to_string(), |x| format!("{x:?}"));
        let field = if self.has_field() { "True" } else { "False" };
        format!(
            "Design({}, xi_x_max={xi_x_max}, has_field={field})",
            PyMechanism {
                inner: self.inner.mechanism
            }
            .__repr__()
        )
    }
}

/// What a function evaluates: a design file, or a mechanism alone (with the default angle
/// tolerance, no workspace, field or hardware).
#[derive(FromPyObject)]
enum Target<'py> {
    Design(PyRef<'py, PyDesign>),
    Mechanism(PyRef<'py, PyMechanism>),
}

impl Target<'_> {
    fn design(&self) -> DesignFile {
        match self {
            Target::Design(d) => d.inner.clone(),
            Target::Mechanism(m) => DesignFile {
                mechanism: m.inner,
                tolerance: Tolerance::with_angle(DEFAULT_ANGLE_TOLERANCE),
                workspace: None,
                field: None,
                hardware: Hardware::default(),
                calibration: None,
            },
        }
    }
}

/// A pose `(xi_z, xi_x, phi)` (rad), finite and within the one admissible range of a pose
/// ([`POSE_LIMITS`](uru3_core::model::pose::POSE_LIMITS), the CLI's and the server's): e.g. `pose: xi_x: 30 is out of range: it must
/// lie in [0, 3.141592653589793] rad`.
fn pose_of(p: (f64, f64, f64)) -> PyResult<Pose> {
    let pose = Pose::new(p.0, p.1, p.2);
    if !pose.is_finite() {
        return Err(value_error(format!("pose: {p:?} is not finite")));
    }
    pose.admissible()
        .map(|()| pose)
        .map_err(|e| value_error(format!("pose: {e}")))
}

/// The `(n, 3)` float64 poses, checked: every other layout, dtype and shape is refused by name.
/// (A non-finite value is found by the kernel, which gives its row `Code::NotFinite`, and
/// refused after it: [`not_finite`].)
fn pose_array<'py>(poses: &Bound<'py, PyAny>) -> PyResult<PyReadonlyArray2<'py, f64>> {
    let arr = poses
        .cast::<PyUntypedArray>()
        .map_err(|_| value_error("poses: not a NumPy array (use numpy.asarray)"))?;
    let shape = arr.shape().to_vec();
    if arr.ndim() != 2 || shape[1] != 3 {
        return Err(value_error(format!("poses: shape {shape:?} is not (n, 3)")));
    }
    if !arr.dtype().is_equiv_to(&numpy::dtype::<f64>(poses.py())) {
        return Err(value_error(format!(
            "poses: dtype {} is not float64 (use poses.astype(numpy.float64))",
            arr.dtype()
        )));
    }
    if !arr.is_c_contiguous() && !arr.is_fortran_contiguous() {
        return Err(value_error(
            "poses: the array is not contiguous (use numpy.ascontiguousarray)",
        ));
    }
    if !arr.is_aligned() {
        // A view at an odd byte offset of another buffer: its float64s cannot be read in place.
        return Err(value_error(
            "poses: the array is not aligned for float64 (a view at an odd byte offset; use numpy.ascontiguousarray or .copy())",
        ));
    }
    poses
        .cast::<PyArray2<f64>>()?
        .try_readonly()
        .map_err(value_error)
}

/// The first row of `poses` that is not finite or lies outside [`POSE_LIMITS`](uru3_core::model::pose::POSE_LIMITS), refused by row
/// and column ([`not_finite`], [`out_of_range`]); `Ok` when every row is admissible.
fn admissible_rows(poses: Poses<'_>) -> PyResult<()> {
    let (z, x, p) = (poses.xi_z, poses.xi_x, poses.phi);
    match (0..z.len()).find(|&i| Pose::new(z[i], x[i], p[i]).admissible().is_err()) {
        None => Ok(()),
        Some(i) => Err(out_of_range(i, [z[i], x[i], p[i]])),
    }
}

/// The refusal of the pose of row `row`, not finite or outside [`POSE_LIMITS`](uru3_core::model::pose::POSE_LIMITS), by row and
/// column: e.g. `poses: row 3, column 1 (xi_x): 30 is out of range: it must lie in [0,
/// 3.141592653589793] rad`.
fn out_of_range(row: usize, pose: [f64; 3]) -> PyErr {
    if pose.iter().any(|v| !v.is_finite()) {
        return not_finite(row, pose);
    }
    match Pose::new(pose[0], pose[1], pose[2]).admissible() {
        Err(e) => {
            let k = POSE_NAMES.iter().position(|n| *n == e.name).unwrap_or(0);
            // As a non-finite value is named: `poses: row 3, column 1 (xi_x): 30 is out of …`.
            let message = e.to_string();
            let after = message.strip_prefix(e.name).unwrap_or(&message);
            value_error(format!("poses: row {row}, column {k} ({}){after}", e.name))
        }
        Ok(()) => value_error(format!("poses: row {row}: {pose:?} is admissible")),
    }
}

/// The refusal of a non-finite pose value, by row and column.
fn not_finite(row: usize, pose: [f64; 3]) -> PyErr {
    let k = pose.iter().position(|v| !v.is_finite()).unwrap_or(0);
    value_error(format!(
        "poses: row {row}, column {k} ({}): {} is not finite",
        POSE_NAMES[k], pose[k]
    ))
}

/// The names of the pose columns, in order (paper eq. 1).
const POSE_NAMES: [&str; 3] = ["xi_z", "xi_x", "phi"];

/// Checked poses as the kernel reads them: three columns, borrowed from a Fortran-ordered array
/// (its columns are contiguous), or the rows of a C-ordered one, copied into columns once.
enum PoseLayout<'a> {
    Columns([&'a [f64]; 3]),
    Rows(&'a [f64]),
}

impl<'a> PoseLayout<'a> {
    fn of(a: &'a PyReadonlyArray2<'_, f64>) -> Self {
        let col = |k: usize| a.as_array().index_axis_move(Axis(1), k).to_slice();
        match (col(0), col(1), col(2)) {
            (Some(z), Some(x), Some(p)) => PoseLayout::Columns([z, x, p]),
            _ => PoseLayout::Rows(a.as_slice().unwrap_or_default()),
        }
    }

    /// The three columns; for rows, copied (in parallel runs) into `cols`, kept between calls.
    fn columns<'b>(&self, cols: &'b mut [Vec<f64>; 3]) -> [&'b [f64]; 3]
    where
        'a: 'b,
    {
        match *self {
            PoseLayout::Columns(c) => c,
            PoseLayout::Rows(rows) => {
                let n = rows.len() / 3;
                for c in cols.iter_mut() {
                    c.resize(n, 0.0);
                }
                let [z, x, p] = cols;
                z[..n]
                    .par_chunks_mut(RUN)
                    .zip(x[..n].par_chunks_mut(RUN))
                    .zip(p[..n].par_chunks_mut(RUN))
                    .zip(rows.par_chunks(3 * RUN))
                    .for_each(|(((z, x), p), rows)| {
                        for (j, r) in rows.chunks_exact(3).enumerate() {
                            (z[j], x[j], p[j]) = (r[0], r[1], r[2]);
                        }
                    });
                [&z[..n], &x[..n], &p[..n]]
            }
        }
    }
}

thread_local! {
    /// The pose columns copied from C-ordered arrays, kept between calls up to [`KEPT_ROWS`].
    static POSE_COLUMNS: std::cell::RefCell<[Vec<f64>; 3]> = std::cell::RefCell::default();
}

/// The most rows of scratch a calling thread keeps between calls of `evaluate` ([`Scratch`],
/// [`POSE_COLUMNS`]): 2²⁰, at most 64 MiB per thread (40 MiB for poses in Fortran order). A
/// larger call allocates its scratch and frees it when it returns, so memory never grows
/// with the largest call; calls up to 2²⁰ rows (`bench/python_binding.py`'s 10⁶) reuse it.
const KEPT_ROWS: usize = 1 << 20;

/// Free the calling thread's scratch if it holds more than [`KEPT_ROWS`] rows.
fn bound_scratch() {
    let big = |v: usize| v > KEPT_ROWS;
    POSE_COLUMNS.with_borrow_mut(|cols| {
        if cols.iter().any(|c| big(c.capacity())) {
            *cols = Default::default();
        }
    });
    SCRATCH.with_borrow_mut(|s| {
        if big(s.code.capacity()) || s.kernel.iter().any(|c| big(c.capacity())) {
            *s = Scratch::default();
        }
    });
}

/// The columns of `evaluate`: the status and the numbers of a pose's result
/// ([`uru3_core::eval::schema`]), as `uru3 eval --poses`' CSV has them.
fn evaluate_columns() -> &'static [&'static str] {
    &CSV_HEADER[POSE.len()..CSV_LEN - 1]
}

/// `unit; doc` of each number column of `evaluate` (the `.pyi`'s comments, checked by the tests).
fn column_docs() -> Vec<(&'static str, String)> {
    NUMBERS
        .iter()
        .map(|c| (c.name, format!("{}; {}", c.unit.as_str(), c.doc)))
        .collect()
}

/// Rows per rayon task (the kernel's own run length): small enough that a run's ten columns stay
/// in cache from the kernel to the status pass.
const RUN: usize = 4096;

/// The kernel's own columns that `evaluate` does not return (the codes, and the stored columns
/// no public column is, [`kernel_only`]), kept per thread between calls so that a call allocates
/// and clears none of them: about 40 bytes per pose (with `POSE_COLUMNS`, 64 for poses given in
/// C order), of the largest call so far up to [`KEPT_ROWS`] rows; a larger call's are freed as
/// it returns. `kernel` is indexed by [`Stored::number`] (the public ones stay empty).
#[derive(Default)]
struct Scratch {
    code: Vec<Code>,
    kernel: [Vec<f64>; 12],
}

/// Whether the kernel stores `s` with no public column to write it into: then the scratch
/// holds it. The measures are stored all or none, so those besides the public ones are kept.
fn kernel_only(s: Stored) -> bool {
    let public = NUMBERS.iter().any(|c| c.stored == Some(s));
    let measure = matches!(
        s,
        Stored::MinLimb
            | Stored::MinElbow
            | Stored::ReachExcess
            | Stored::JointSlack
            | Stored::ClearanceShortfall
    );
    !public && measure
}

thread_local! {
    static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::new(Scratch::default());
}

/// One output column: a new array, or the one of `out` under that name (1-D, `n` long, the dtype,
/// contiguous and writeable).
fn output_column<'py, T: numpy::Element>(
    py: Python<'py>,
    out: Option<&Bound<'py, PyDict>>,
    name: &str,
    n: usize,
) -> PyResult<Bound<'py, PyArray1<T>>> {
    let Some(out) = out else {
        // SAFETY: uninitialised, and every element is written before Python sees the array
        // (the kernel writes every row of every column it holds, `Run::evaluate` det Jx and the
        // statuses; an error drops the array unseen).
        return Ok(unsafe { PyArray1::<T>::new(py, n, false) });
    };
    let a = out
        .get_item(name)?
        .ok_or_else(|| value_error(format!("out: no array '{name}'")))?;
    let a = a.cast::<PyArray1<T>>().map_err(|_| {
        value_error(format!(
            "out['{name}']: not a 1-D array of the dtype evaluate returns"
        ))
    })?;
    if a.len() != n || !a.is_c_contiguous() || !a.is_aligned() {
        return Err(value_error(format!(
            "out['{name}']: expected a contiguous, aligned, writeable array of {n} rows, got shape {:?}{}",
            a.shape(),
            if a.is_aligned() { "" } else { " (not aligned)" }
        )));
    }
    Ok(a.clone())
}

/// Evaluate `poses` (see the Python docs): the kernel on all cores with the GIL released, writing
/// straight into the returned (or the given) arrays, and for its rare rows that are not ok and
/// finite the scalar path, as `uru3 eval --poses` does.
#[pyfunction]
#[pyo3(signature = (target, poses, out = None))]
fn evaluate<'py>(
    py: Python<'py>,
    target: Target<'py>,
    poses: &Bound<'py, PyAny>,
    out: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    guard("evaluate", || {
        let r = evaluate_into(py, &target, poses, out);
        bound_scratch();
        r
    })
}

/// The body of [`evaluate`].
fn evaluate_into<'py>(
    py: Python<'py>,
    target: &Target<'py>,
    poses: &Bound<'py, PyAny>,
    out: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let design = target.design();
    let poses = pose_array(poses)?;
    let layout = PoseLayout::of(&poses);
    let n = poses.as_array().nrows();
    let names = evaluate_columns();
    let status = output_column::<u8>(py, out, names[0], n)?;
    let numbers = names[1..]
        .iter()
        .map(|name| output_column::<f64>(py, out, name, n))
        .collect::<PyResult<Vec<_>>>()?;
    {
        // Refused by name: a read-only array, or one array given under two names.
        let borrow = |name: &str, e: numpy::BorrowError| value_error(format!("out['{name}']: {e}"));
        let mut st = status.try_readwrite().map_err(|e| borrow(names[0], e))?;
        let mut rw = names[1..]
            .iter()
            .zip(&numbers)
            .map(|(name, a)| a.try_readwrite().map_err(|e| borrow(name, e)))
            .collect::<PyResult<Vec<_>>>()?;
        let st = st.as_slice_mut().map_err(value_error)?;
        let mut cols = rw
            .iter_mut()
            .map(|c| c.as_slice_mut().map_err(value_error))
            .collect::<PyResult<Vec<&mut [f64]>>>()?
            .into_iter();
        let mut rows = Rows {
            status: st,
            numbers: cols.by_ref().collect(),
        };
        let m = design.mechanism;
        let angle = design.tolerance.angle;
        py.detach(|| {
            POSE_COLUMNS.with_borrow_mut(|cols| {
                let [z, x, p] = layout.columns(cols);
                SCRATCH.with_borrow_mut(|scratch| {
                    scratch.code.resize(n, Code::Ok);
                    for s in Stored::ALL.into_iter().filter(|s| kernel_only(*s)) {
                        scratch.kernel[s.number()].resize(n, 0.0);
                    }
                    let poses = Poses {
                        xi_z: z,
                        xi_x: x,
                        phi: p,
                    };
                    rows.evaluate(&m, angle, poses, scratch, n)
                })
            })
        })?;
    }
    let d = PyDict::new(py);
    d.set_item(names[0], status)?;
    for (name, col) in names[1..].iter().zip(numbers) {
        d.set_item(name, col)?;
    }
    Ok(d)
}

/// The columns `evaluate` returns, borrowed from their arrays: the CSV's columns of
/// `uru3 eval --poses`, NaN where its cell is empty (a row that is not ok). `numbers` in the
/// order of [`NUMBERS`].
struct Rows<'a> {
    status: &'a mut [u8],
    numbers: Vec<&'a mut [f64]>,
}

/// The next run of a column split in runs (all columns have as many).
fn next<'a, T>(runs: &mut std::slice::ChunksMut<'a, T>) -> &'a mut [T] {
    runs.next().unwrap_or_default()
}

/// One run of rows of every column: the kernel's (the public arrays of the stored columns and
/// the scratch), the status and the derived public columns.
struct Run<'a> {
    from: usize,
    status: &'a mut [u8],
    kernel: BatchMut<'a>,
    /// The public columns that are not stored: their column and this run of their array.
    derived: Vec<(&'static Column, &'a mut [f64])>,
}

impl Run<'_> {
    /// The kernel on this run, then, while its rows are in cache, the status codes and the
    /// derived columns; the rows to redo on the scalar path (not ok, or not finite: the rule of
    /// [`row_is_finite`], as `uru3 eval --poses`).
    fn evaluate(&mut self, m: &Mechanism, poses: Poses) -> Vec<usize> {
        let len = self.status.len();
        let run = self.from..self.from + len;
        let poses = Poses {
            xi_z: &poses.xi_z[run.clone()],
            xi_x: &poses.xi_x[run.clone()],
            phi: &poses.phi[run],
        };
        evaluate_rows(m, poses, self.kernel.reborrow());
        let k = &self.kernel;
        // The status code of each kernel code (its discriminant, 0..=3).
        let table = [Code::Ok, Code::Unreachable, Code::Singular, Code::NotFinite]
            .map(|c| code_status(c).map_or(u8::MAX, status_code));
        for (s, c) in self.status.iter_mut().zip(k.code()) {
            *s = table[*c as usize & 3];
        }
        for (c, col) in &mut self.derived {
            for (i, v) in col.iter_mut().enumerate() {
                *v = (c.of_row)(&k.row(i));
            }
        }
        // Every public column of a row, stored or derived: their arrays.
        let public: Vec<&[f64]> = NUMBERS
            .iter()
            .filter_map(|c| c.stored.map(|s| k.column(s)))
            .chain(self.derived.iter().map(|(_, col)| &col[..]))
            .collect();
        let code = &k.code()[..len];
        let mut redo = Vec::new();
        // A sum with a non-finite term is not finite: a cheap sieve over blocks of rows (in
        // vector lanes), then the rule itself for the rows of a block it flags (a finite row whose
        // sum overflows stays the kernel's).
        const BLOCK: usize = 16;
        for from in (0..len).step_by(BLOCK) {
            let to = (from + BLOCK).min(len);
            let mut sum = [0.0; BLOCK];
            for col in &public {
                for (s, v) in sum.iter_mut().zip(&col[from..to]) {
                    *s += v;
                }
            }
            let flagged =
                code[from..to].iter().any(|c| *c != Code::Ok) || sum.iter().any(|s| !s.is_finite());
            if !flagged {
                continue;
            }
            for (i, c) in code.iter().enumerate().take(to).skip(from) {
                if !(*c == Code::Ok && row_is_finite(&k.row(i))) {
                    redo.push(self.from + i);
                }
            }
        }
        redo
    }
}

impl Rows<'_> {
    /// Every row: the kernel and the status codes and the derived columns, run by run in
    /// parallel (one pass over the memory), then each row that is not ok and finite redone on
    /// the scalar path, whose status and numbers replace the kernel's (what `uru3 eval --poses`
    /// writes for it). A row with a non-finite pose is refused, the first by row and column.
    fn evaluate(
        &mut self,
        m: &Mechanism,
        angle: f64,
        poses: Poses,
        scratch: &mut Scratch,
        n: usize,
    ) -> PyResult<()> {
        let code = scratch.code[..n].chunks_mut(RUN);
        let mut status = self.status.chunks_mut(RUN);
        // Each column's runs: the stored ones by their kernel column (public arrays, else the
        // scratch's), the derived ones by their place in `NUMBERS`.
        let mut stored: Vec<Option<std::slice::ChunksMut<'_, f64>>> =
            Stored::ALL.iter().map(|_| None).collect();
        let mut derived = Vec::new();
        for (c, col) in NUMBERS.iter().zip(self.numbers.iter_mut()) {
            match c.stored {
                Some(s) => stored[s.number()] = Some(col.chunks_mut(RUN)),
                None => derived.push((c, col.chunks_mut(RUN))),
            }
        }
        for (s, col) in Stored::ALL.iter().zip(scratch.kernel.iter_mut()) {
            if kernel_only(*s) {
                stored[s.number()] = Some(col[..n].chunks_mut(RUN));
            }
        }
        let mut runs = Vec::with_capacity(n.div_ceil(RUN));
        let mut from = 0;
        for code in code {
            let kernel = BatchMut::try_new_with(code, |s| match &mut stored[s.number()] {
                Some(runs) => next(runs),
                None => &mut [],
            })
            .ok_or_else(|| value_error("evaluate: the columns do not fit the kernel's"))?;
            runs.push(Run {
                from,
                status: next(&mut status),
                kernel,
                derived: derived.iter_mut().map(|(c, r)| (*c, next(r))).collect(),
            });
            from += RUN;
        }
        let redo: Vec<usize> = runs
            .into_par_iter()
            .flat_map_iter(|mut run| run.evaluate(m, poses))
            .collect();
        let (z, x, p) = (poses.xi_z, poses.xi_x, poses.phi);
        // The first row that is not finite or lies outside the one admissible range of a pose
        // (as `uru3 eval --poses` refuses its line) is the one named.
        admissible_rows(poses)?;
        for i in redo {
            let r = evaluate_pose(m, angle, &Pose::new(z[i], x[i], p[i]), Detail::Summary);
            let ok = r.status == Status::Ok;
            self.status[i] = status_code(r.status);
            for (c, col) in NUMBERS.iter().zip(self.numbers.iter_mut()) {
                col[i] = (c.of_evaluation)(&r).filter(|_| ok).unwrap_or(f64::NAN);
            }
        }
        Ok(())
    }
}

/// The statuses of `evaluate`, in the order of their codes `0, 1, 2`.
const STATUSES: [Status; 3] = [Status::Ok, Status::Unreachable, Status::Singular];

/// The code of a status in `evaluate`'s `status` column.
fn status_code(s: Status) -> u8 {
    STATUSES.iter().position(|x| *x == s).unwrap_or(0) as u8
}

/// The status of a kernel code; none for `NotFinite`, which finite input never gives (the rows
/// are redone on the scalar path anyway).
fn code_status(c: Code) -> Option<Status> {
    match c {
        Code::Ok => Some(Status::Ok),
        Code::Unreachable => Some(Status::Unreachable),
        Code::Singular => Some(Status::Singular),
        Code::NotFinite => None,
    }
}

/// The names of the status codes of `evaluate`, in code order.
#[pyfunction]
fn status_names() -> PyResult<Vec<&'static str>> {
    guard("status_names", || {
        Ok(STATUSES.iter().map(|s| s.as_str()).collect())
    })
}

/// `uru3 eval --pose --json` at `pose`, as JSON text.
#[pyfunction]
fn evaluate_pose_json(target: Target<'_>, pose: (f64, f64, f64)) -> PyResult<String> {
    guard("evaluate_pose", || {
        let answer = pose_answer(&target.design(), &pose_of(pose)?);
        // Through a `Value`: its keys in alphabetical order, as the CLI prints them.
        let v = serde_json::to_value(&answer).map_err(value_error)?;
        Ok(v.to_string())
    })
}

/// Inverse kinematics at `pose`, as JSON text: the rotation (platform → base, row-major), the
/// actuated angles and the limbs of `eval --json`; `ValueError` where a limb cannot assemble.
#[pyfunction]
fn ik_json(target: Target<'_>, pose: (f64, f64, f64)) -> PyResult<String> {
    guard("ik", || {
        let d = target.design();
        let pose = pose_of(pose)?;
        let cfg = inverse_kinematics_at(&d.mechanism, &pose).map_err(|e| {
            value_error(format!(
                // `{:?}`: the shortest round trip, short at every magnitude (`{}` writes 1e-300 in
                // full).
                "pose ({:?}, {:?}, {:?}) rad: {e}",
                pose.xi_z, pose.xi_x, pose.phi
            ))
        })?;
        let r = &cfg.rotation;
        let rows: Vec<[f64; 3]> = (0..3).map(|i| [r[(i, 0)], r[(i, 1)], r[(i, 2)]]).collect();
        let v = serde_json::json!({
            "pose": pose,
            "rotation": rows,
            "actuated": actuator_angles(&cfg),
            "limbs": limb_reports(&cfg),
        });
        Ok(v.to_string())
    })
}

/// Forward kinematics at the actuated angles, as the JSON text of `uru3 fk --theta --json`, and
/// the reason the solution count is not certified (None when it is).
#[pyfunction]
fn fk_json(target: Target<'_>, theta: (f64, f64, f64)) -> PyResult<(String, Option<String>)> {
    guard("fk", || {
        let d = target.design();
        let t = [theta.0, theta.1, theta.2];
        let fk = forward_kinematics(&d.mechanism, t).map_err(|e| {
            value_error(format!(
                "theta ({:?}, {:?}, {:?}) rad: {e}",
                t[0], t[1], t[2]
            ))
        })?;
        let list = solutions_json(&d, t, &fk.solutions);
        Ok((
            serde_json::Value::from(list).to_string(),
            fk.certificate.incomplete_reason().map(|r| r.to_string()),
        ))
    })
}

/// `uru3 tolerance --pose --json` at `pose`, as JSON text.
#[pyfunction]
#[pyo3(signature = (target, pose, samples, seed, distribution))]
fn tolerance_json(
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
    let refuse_samples = |got: String| {
        value_error(format!(
            "samples: expected a whole number of samples from 1 to {MAX_SAMPLES}, got {got}"
        ))
    };
    let samples = whole(samples, "samples", refuse_samples)?;
    let samples = usize::try_from(samples)
        .ok()
        .filter(|s| (1..=MAX_SAMPLES).contains(s))
        .ok_or_else(|| refuse_samples(samples.to_string()))?;
    let seed = whole(seed, "seed", seed_refusal)?;
    let distribution = match distribution {
        "uniform" => Distribution::Uniform,
        "normal" => Distribution::Normal,
        other => {
            return Err(value_error(format!(
                "distribution: expected uniform or normal, got '{other}'"
            )))
        }
    };
    let opts = MonteCarloOptions {
        samples,
        distribution,
        seed,
    };
    let report = py.detach(|| analyse_pose(&d.mechanism, &d.tolerance, &pose, &opts));
    serde_json::to_string(&report).map_err(value_error)
}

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
fn design_json(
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
fn seed_refusal(got: String) -> PyErr {
    value_error(format!(
        "seed: expected a whole number from 0 to {}, got {got}",
        u64::MAX
    ))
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
fn prototype_files(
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
fn plan_files(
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
fn design_from_text(text: &str, name: &str) -> PyResult<DesignFile> {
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
fn calibrate_files(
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

#[pymodule]
fn _uru3(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyMechanism>()?;
    m.add_class::<PyDesign>()?;
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(status_names, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate_pose_json, m)?)?;
    m.add_function(wrap_pyfunction!(ik_json, m)?)?;
    m.add_function(wrap_pyfunction!(fk_json, m)?)?;
    m.add_function(wrap_pyfunction!(tolerance_json, m)?)?;
    m.add_function(wrap_pyfunction!(design_json, m)?)?;
    m.add_function(wrap_pyfunction!(prototype_files, m)?)?;
    m.add_function(wrap_pyfunction!(plan_files, m)?)?;
    m.add_function(wrap_pyfunction!(calibrate_files, m)?)?;
    m.add_function(wrap_pyfunction!(_panic_for_test, m)?)?;
    m.add("COLUMNS", evaluate_columns().to_vec())?;
    m.add("COLUMN_DOCS", column_docs())?;
    m.add("DEFAULT_SAMPLES", DEFAULT_SAMPLES)?;
    m.add("DEFAULT_SEED", DEFAULT_SEED)?;
    Ok(())
}
