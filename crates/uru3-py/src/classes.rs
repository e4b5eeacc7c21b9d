//! The Python classes `Mechanism` and `Design`, and [`Target`], what a function
//! evaluates: a design file or a mechanism alone.

use super::*;

/// A 3-URU design (CONVENTIONS §1): lengths in the user's unit, angles in rad.
#[pyclass(name = "Mechanism", module = "uru3", frozen, eq)]
#[derive(Clone, PartialEq)]
pub(super) struct PyMechanism {
    pub(crate) inner: Mechanism,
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
pub(super) struct PyDesign {
    pub(crate) inner: DesignFile,
    /// Where it was read from, for messages (`<memory>` for one built in Python).
    pub(crate) path: String,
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

    /// Write the file atomically, through the CLI's one writer (`uru3_answers::io::atomic`): a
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
pub(super) enum Target<'py> {
    Design(PyRef<'py, PyDesign>),
    Mechanism(PyRef<'py, PyMechanism>),
}

impl Target<'_> {
    pub(crate) fn design(&self) -> DesignFile {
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
