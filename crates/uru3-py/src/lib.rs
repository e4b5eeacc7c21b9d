//! `uru3._uru3`, the native half of the Python package `uru3`: thin PyO3 wrappers over the
//! library and over what every front end shares (`uru3_answers`: the tool's answers, its input
//! readers, the validation of its settings), so that every number a Python user gets is the one
//! the command line prints, and every refusal is the CLI's. The Python half
//! (`python/uru3/__init__.py`) turns the JSON answers into attribute objects and adapts progress
//! callbacks.
//!
//! One module per Python-facing area: [`classes`] (`Mechanism`, `Design`, and what a function
//! evaluates), [`eval`] (the batch kernel into NumPy columns, one pose's answer), [`fk`]
//! (inverse and forward kinematics), [`tolerance`], [`design`] (a design run with progress),
//! [`calibration`] (prototype, plan, calibrate), and [`errors`] (errors and argument conversion
//! at the boundary); this file registers them as the module `_uru3`. The modules share the
//! imports below (`use super::*`).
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

mod calibration;
mod classes;
mod design;
mod errors;
mod eval;
mod fk;
mod tolerance;

use calibration::{calibrate_files, design_from_text, plan_files, prototype_files};
use classes::{PyDesign, PyMechanism, Target};
use design::{design_json, seed_refusal};
use errors::{_panic_for_test, guard, integer, value_error, whole};
use eval::{
    column_docs, evaluate, evaluate_columns, evaluate_pose_json, out_of_range, pose_array, pose_of,
    status_names,
};
use fk::{certify_json, fk_json, fk_proof, ik_json};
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
use tolerance::tolerance_json;
use uru3_answers::answers::calibration_runs::{
    calibrated_design_toml, calibration_summary_text, planned_prototype_poses, prototype_options,
    run_calibration, run_plan, run_prototype, CalibrateInputs, MeasuringFlags, PlanFlags,
    PrototypeFlags, MAX_PROTOTYPE_POSES,
};
use uru3_answers::answers::certify::{certify_design, timed_certificate_json};
use uru3_answers::answers::design::{delivered_design_file, design_toml, summary};
use uru3_answers::answers::fk::{certified_fk_text, solutions_json};
use uru3_answers::answers::pose::pose_answer;
use uru3_answers::io::atomic::write_atomically;
use uru3_answers::io::flags::{self, distribution_value, samples_refusal, samples_value};
use uru3_answers::io::input::{grid_poses, load_design};
use uru3_answers::io::measurements_csv::{
    parse_marker_coordinates, parse_measurements, read_marker_coordinates, read_measurements,
};
use uru3_answers::io::spec_overrides::{budget_refusal, settle_spec, SpecOverrides};
use uru3_core::accuracy::tolerance::{
    analyse_pose, MonteCarloOptions, DEFAULT_SAMPLES, DEFAULT_SEED,
};
use uru3_core::certify::fk::certify_fk;
use uru3_core::certify::workspace::CertifySettings;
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

#[pymodule]
fn _uru3(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyMechanism>()?;
    m.add_class::<PyDesign>()?;
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(status_names, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate_pose_json, m)?)?;
    m.add_function(wrap_pyfunction!(ik_json, m)?)?;
    m.add_function(wrap_pyfunction!(fk_json, m)?)?;
    m.add_function(wrap_pyfunction!(fk_proof, m)?)?;
    m.add_function(wrap_pyfunction!(certify_json, m)?)?;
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
