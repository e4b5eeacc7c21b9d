//! Evaluation for Python: the checked `(n, 3)` pose arrays, `evaluate` (the batch kernel
//! on all cores into NumPy columns, the scalar path for its rare rows that are not ok) and
//! `uru3 eval --pose --json` at one pose.

use super::*;

/// A pose `(xi_z, xi_x, phi)` (rad), finite and within the one admissible range of a pose
/// ([`POSE_LIMITS`](uru3_core::model::pose::POSE_LIMITS), the CLI's and the server's): e.g. `pose: xi_x: 30 is out of range: it must
/// lie in [0, 3.141592653589793] rad`.
pub(super) fn pose_of(p: (f64, f64, f64)) -> PyResult<Pose> {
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
pub(super) fn pose_array<'py>(poses: &Bound<'py, PyAny>) -> PyResult<PyReadonlyArray2<'py, f64>> {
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
pub(super) fn out_of_range(row: usize, pose: [f64; 3]) -> PyErr {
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
pub(super) fn evaluate_columns() -> &'static [&'static str] {
    &CSV_HEADER[POSE.len()..CSV_LEN - 1]
}

/// `unit; doc` of each number column of `evaluate` (the `.pyi`'s comments, checked by the tests).
pub(super) fn column_docs() -> Vec<(&'static str, String)> {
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
    !public && s.is_measure()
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
pub(super) fn evaluate<'py>(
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
pub(super) fn status_names() -> PyResult<Vec<&'static str>> {
    guard("status_names", || {
        Ok(STATUSES.iter().map(|s| s.as_str()).collect())
    })
}

/// `uru3 eval --pose --json` at `pose`, as JSON text.
#[pyfunction]
pub(super) fn evaluate_pose_json(target: Target<'_>, pose: (f64, f64, f64)) -> PyResult<String> {
    guard("evaluate_pose", || {
        let answer = pose_answer(&target.design(), &pose_of(pose)?);
        // Through a `Value`: its keys in alphabetical order, as the CLI prints them.
        let v = serde_json::to_value(&answer).map_err(value_error)?;
        Ok(v.to_string())
    })
}
