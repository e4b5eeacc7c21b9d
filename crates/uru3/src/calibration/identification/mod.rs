//! Identification of a built mechanism from measurements: Levenberg–Marquardt over the exact
//! closure of the perturbed chains, on the combinations the measurements can identify
//! ([`crate::calibration::identifiability`]), with standard errors from the noise model and a
//! residual test that names the rows it rejects.
//!
//! Steps: (1) a rotation near each row's built pose (its measured orientation, else the one
//! nominal assembly of its readings in the design's working mode); (2) the instrument's frame
//! (and unknown marker coordinates) from the nominal model, in closed form; (3) the split into
//! identified and unseen directions at the nominal design; (4) Levenberg–Marquardt
//! (`levenberg-marquardt`, MINPACK's algorithm) on the identified parameters and the nuisance
//! unknowns; (5) the residual test: a row whose weighted squared residual exceeds the
//! chi-square quantile of its dimension at `1 − outlier_probability` is rejected, the worst
//! first, and the fit repeated, until every row kept passes; (6) the covariance
//! `(JᵀJ)⁻¹` of the weighted problem at the solution: standard errors and correlations.

use crate::calibration::built::BuiltError;
use crate::calibration::geometry::{GeometryErrors, PARAMETER_COUNT};
use crate::calibration::identifiability::{nuisance_rank, project_out, split, Combination, Split};
use crate::calibration::measurement::{Measurement, MeasurementSet};
use crate::calibration::observation::{rotation_vector, row_terms, Instrument, Noise};
use crate::calibration::prototype::parameter_tolerances;
use crate::model::mechanism::{shown, Mechanism};
use crate::model::pose::Pose;
use crate::model::tolerances::Tolerance;
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use rayon::prelude::*;
use std::cell::RefCell;

mod start;
use start::{initial_instrument, near_of};

/// How a calibration reads its measurements.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationOptions {
    /// Standard deviation of each component of a measured orientation's error, rad.
    pub sigma_orientation: f64,
    /// Standard deviation of each coordinate of a measured marker, length unit.
    pub sigma_marker: f64,
    /// Marker coordinates in P (length unit) when known (e.g. measured on a CMM); `None`: they
    /// are unknowns of the calibration.
    pub markers: Option<Vec<Vector3<f64>>>,
    /// False-alarm probability of the residual test for one clean row.
    pub outlier_probability: f64,
    /// Largest fraction of the rows the residual test may reject before the calibration stops
    /// as not describing the measurements.
    pub max_outlier_fraction: f64,
    /// The signs of `det Q` and `det M` of the design's working mode: which nominal assembly
    /// of a row's readings is meant when the row has no orientation.
    pub working_mode: Option<(f64, f64)>,
    /// The largest tilt `xi_x` (rad) of the design's workspace: a row without orientation is on
    /// an assembly inside it.
    pub max_tilt: Option<f64>,
    /// Further poses (beyond the rows') at which to test which measurement would show the
    /// directions these measurements cannot see.
    pub probe_poses: Vec<Pose>,
}

impl CalibrationOptions {
    /// The defaults for a design: noise 1e-5 rad and `1e-6·rp`, markers unknown, residual test
    /// at 1e-6, at most 20 % of the rows rejected.
    pub fn for_design(mech: &Mechanism) -> Self {
        Self {
            sigma_orientation: 1e-5,
            sigma_marker: 1e-6 * mech.rp(),
            markers: None,
            outlier_probability: 1e-6,
            max_outlier_fraction: 0.2,
            working_mode: None,
            max_tilt: None,
            probe_poses: Vec::new(),
        }
    }
}

/// Why a calibration cannot be done.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrationError {
    /// No rows.
    #[error("no measurements")]
    NoRows,
    /// A noise level that is not a positive finite number.
    #[error("{what} must be a positive number, not {}", shown(*value))]
    BadNoise {
        /// Which.
        what: &'static str,
        /// The value.
        value: f64,
    },
    /// The marker coordinates given do not match the file's markers.
    #[error("{given} marker coordinates given for {file} markers in the measurements")]
    MarkerCount {
        /// Given.
        given: usize,
        /// In the measurement file.
        file: usize,
    },
    /// A row's pose cannot be computed.
    #[error("line {line}: {reason}")]
    Row {
        /// The row's line.
        line: usize,
        /// Why.
        reason: String,
    },
    /// The instrument's frame or the marker coordinates cannot be determined.
    #[error("the instrument's frame and the marker coordinates are not determined by these measurements (rank {rank} of {unknowns}): {hint}")]
    Nuisance {
        /// Rank found.
        rank: usize,
        /// Unknowns.
        unknowns: usize,
        /// What would help.
        hint: &'static str,
    },
    /// The least-squares solver stopped without a minimum.
    #[error("the identification did not converge: {0}")]
    NotConverged(String),
    /// Too many rows fail the residual test.
    #[error("{rejected} of {rows} rows fail the residual test (worst: line {line}, statistic {} against {}): the noise model or the design does not describe these measurements", shown(*statistic), shown(*threshold))]
    TooManyOutliers {
        /// Rejected so far.
        rejected: usize,
        /// Rows.
        rows: usize,
        /// The next row that fails.
        line: usize,
        /// Its statistic.
        statistic: f64,
        /// Its threshold.
        threshold: f64,
    },
}

/// One identified combination.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Identified {
    /// The base parameter (index) whose estimate measures the combination.
    pub parameter: usize,
    /// Its name.
    pub name: String,
    /// What its estimate measures: the base parameter plus the fixed ones through it.
    pub combination: Combination,
    /// The estimate (rad or length unit).
    pub estimate: f64,
    /// Its standard error from the noise model.
    pub standard_error: f64,
}

/// Which measurement would show a direction these measurements cannot see.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Visibility {
    /// The same kinds of measurement at more, or better spread, poses.
    MorePoses,
    /// The platform's orientation.
    Orientation,
    /// Positions of markers on the platform.
    Markers,
    /// The marker coordinates in P, given (measured on the platform) instead of identified.
    MarkerCoordinates,
    /// The instrument's frame known in B (the direction moves the whole mechanism in B).
    InstrumentFrame,
    /// Nothing on the platform: the direction changes no pose of the platform (the planar
    /// joints absorb it, or two parameters are the same motion).
    Never,
}

impl Visibility {
    /// In words.
    pub fn describe(self) -> &'static str {
        match self {
            Visibility::MorePoses => "more or better spread poses of the same measurements",
            Visibility::Orientation => "measuring the platform's orientation",
            Visibility::Markers => "measuring marker positions",
            Visibility::MarkerCoordinates => "giving the marker coordinates in the platform frame",
            Visibility::InstrumentFrame => "knowing the instrument's frame in the base frame (the direction moves the whole mechanism)",
            Visibility::Never => "no measurement of the platform (it changes no platform pose)",
        }
    }
}

/// A direction of the errors these measurements cannot see.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Unidentifiable {
    /// Moving the errors along this direction changes none of the measured quantities (to
    /// first order, at the standard error of the tolerance).
    pub direction: Combination,
    /// The first measurement, in the order of [`Visibility`], that shows it.
    pub visible_with: Visibility,
}

/// A row the residual test rejected.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Outlier {
    /// Index in the set's rows.
    pub row: usize,
    /// Its file line.
    pub line: usize,
    /// Its weighted squared residual under the final model.
    pub statistic: f64,
    /// The chi-square quantile it exceeds.
    pub threshold: f64,
}

/// A row's fit.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RowResidual {
    /// Its file line.
    pub line: usize,
    /// Angle between the predicted and measured orientation, rad.
    pub orientation: Option<f64>,
    /// RMS distance between predicted and measured markers, length unit.
    pub marker_rms: Option<f64>,
}

/// The result of a calibration.
#[derive(Debug, Clone)]
pub struct Calibration {
    /// The identified errors (the base parameters' estimates; the others at 0).
    pub errors: GeometryErrors,
    /// The identified combinations.
    pub identified: Vec<Identified>,
    /// The directions the measurements cannot see.
    pub unidentifiable: Vec<Unidentifiable>,
    /// Correlations between the identified estimates, in `identified`'s order.
    pub correlations: DMatrix<f64>,
    /// The rows the residual test rejected.
    pub outliers: Vec<Outlier>,
    /// Every row's fit under the nominal model (its instrument frame fitted to it).
    pub before: Vec<RowResidual>,
    /// Every row's fit under the identified model.
    pub after: Vec<RowResidual>,
    /// A posteriori variance factor `χ²/(m − n)` over the rows kept (1 when the noise model
    /// holds).
    pub variance_factor: f64,
    /// Residual evaluations of the solver, every fit included.
    pub evaluations: usize,
    /// The instrument's frame (B → I) when markers were measured.
    pub instrument: Option<crate::model::screw::Transform>,
    /// The marker coordinates in P (given or identified).
    pub markers: Vec<Vector3<f64>>,
    /// Singular values of the reduced, scaled identification Jacobian (noise over tolerance).
    pub singular_values: Vec<f64>,
}

/// The least-squares problem of the solver: the identified parameters, then the nuisance.
struct Problem<'a> {
    mech: &'a Mechanism,
    rows: &'a [Measurement],
    active: Vec<usize>,
    base: Vec<usize>,
    instrument: Option<Instrument>,
    noise: Noise,
    /// Whether the geometric errors are unknowns (false: only the nuisance is fitted).
    fit_errors: bool,
    x: DVector<f64>,
    near: RefCell<Vec<Matrix3<f64>>>,
}

struct Evaluated {
    residuals: DVector<f64>,
    jacobian: Option<DMatrix<f64>>,
    /// Per active row: its squared weighted residual and dimension.
    rows: Vec<(f64, usize)>,
}

impl Problem<'_> {
    fn base_count(&self) -> usize {
        if self.fit_errors {
            self.base.len()
        } else {
            0
        }
    }

    fn errors(&self) -> GeometryErrors {
        let mut e = GeometryErrors::default();
        for (k, &j) in self.base.iter().enumerate().take(self.base_count()) {
            e.values[j] = self.x[k];
        }
        e
    }

    fn instrument_now(&self) -> Option<(Instrument, Vector3<f64>)> {
        self.instrument.as_ref().map(|i| {
            let nu = &self.x.as_slice()[self.base_count()..];
            (i.moved(nu), Vector3::new(nu[0], nu[1], nu[2]))
        })
    }

    fn evaluate(&self, derivatives: bool) -> Result<Evaluated, CalibrationError> {
        let errors = self.errors();
        let inst = self.instrument_now();
        let near = self.near.borrow().clone();
        let (mech, rows, noise) = (self.mech, self.rows, self.noise);
        let terms: Vec<_> = self
            .active
            .par_iter()
            .map(|&k| {
                let row = &rows[k];
                row_terms(
                    mech,
                    &errors,
                    row,
                    &near[k],
                    inst.as_ref().map(|(i, e)| (i, e)),
                    &noise,
                    derivatives,
                )
                .map_err(|e: BuiltError| CalibrationError::Row {
                    line: row.line,
                    reason: e.to_string(),
                })
            })
            .collect::<Result<_, _>>()?;
        let m: usize = terms.iter().map(|t| t.residuals.len()).sum();
        let nb = self.base_count();
        let n = self.x.len();
        let mut residuals = DVector::zeros(m);
        let mut jacobian = derivatives.then(|| DMatrix::zeros(m, n));
        let mut rows = Vec::with_capacity(terms.len());
        let mut at = 0;
        {
            let mut near = self.near.borrow_mut();
            for (t, &k) in terms.iter().zip(&self.active) {
                let d = t.residuals.len();
                residuals.rows_mut(at, d).copy_from(&t.residuals);
                if let (Some(j), Some(tj)) = (jacobian.as_mut(), t.jacobian.as_ref()) {
                    for (c, &b) in self.base.iter().enumerate().take(nb) {
                        j.view_mut((at, c), (d, 1)).copy_from(&tj.column(b));
                    }
                    let q = n - nb;
                    if q > 0 {
                        j.view_mut((at, nb), (d, q))
                            .copy_from(&tj.view((0, PARAMETER_COUNT), (d, q)));
                    }
                }
                rows.push((t.residuals.norm_squared(), d));
                near[k] = t.pose.rotation;
                at += d;
            }
        }
        Ok(Evaluated {
            residuals,
            jacobian,
            rows,
        })
    }
}

type Lm = nalgebra_lm::Dyn;

impl LeastSquaresProblem<f64, Lm, Lm> for Problem<'_> {
    type ResidualStorage = nalgebra_lm::base::storage::Owned<f64, Lm>;
    type JacobianStorage = nalgebra_lm::base::storage::Owned<f64, Lm, Lm>;
    type ParameterStorage = nalgebra_lm::base::storage::Owned<f64, Lm>;

    fn set_params(&mut self, x: &nalgebra_lm::DVector<f64>) {
        self.x = DVector::from_column_slice(x.as_slice());
    }

    fn params(&self) -> nalgebra_lm::DVector<f64> {
        nalgebra_lm::DVector::from_column_slice(self.x.as_slice())
    }

    fn residuals(&self) -> Option<nalgebra_lm::DVector<f64>> {
        let e = self.evaluate(false).ok()?;
        Some(nalgebra_lm::DVector::from_column_slice(
            e.residuals.as_slice(),
        ))
    }

    fn jacobian(&self) -> Option<nalgebra_lm::DMatrix<f64>> {
        let e = self.evaluate(true).ok()?;
        let j = e.jacobian?;
        Some(nalgebra_lm::DMatrix::from_column_slice(
            j.nrows(),
            j.ncols(),
            j.as_slice(),
        ))
    }
}

/// Run the solver from the problem's current unknowns; the number of evaluations.
fn solve(problem: Problem<'_>) -> Result<(Problem<'_>, usize), CalibrationError> {
    if problem.x.is_empty() {
        return Ok((problem, 0));
    }
    let (problem, report) = LevenbergMarquardt::new()
        .with_ftol(1e-14)
        .with_xtol(1e-12)
        .with_gtol(1e-12)
        .with_patience(200)
        .minimize(problem);
    if !report.termination.was_successful()
        && !matches!(
            report.termination,
            levenberg_marquardt::TerminationReason::NoImprovementPossible(_)
        )
    {
        return Err(CalibrationError::NotConverged(format!(
            "{:?}",
            report.termination
        )));
    }
    Ok((problem, report.number_of_evaluations))
}

/// The residual test's threshold for a row of `dof` weighted residuals: the chi-square quantile
/// at `1 − p`, `p` the false-alarm probability.
pub fn chi_square_quantile(dof: usize, p: f64) -> f64 {
    use statrs::distribution::{ChiSquared, ContinuousCDF};
    ChiSquared::new(dof as f64)
        .expect("positive degrees of freedom")
        .inverse_cdf(1.0 - p)
}

fn row_residuals(
    mech: &Mechanism,
    rows: &[Measurement],
    near: &[Matrix3<f64>],
    errors: &GeometryErrors,
    inst: Option<&(Instrument, Vector3<f64>)>,
) -> Result<Vec<RowResidual>, CalibrationError> {
    let unit = Noise {
        orientation: 1.0,
        marker: 1.0,
    };
    rows.par_iter()
        .zip(near)
        .map(|(row, r)| {
            let t = row_terms(
                mech,
                errors,
                row,
                r,
                inst.map(|(i, e)| (i, e)),
                &unit,
                false,
            )
            .map_err(|e| CalibrationError::Row {
                line: row.line,
                reason: e.to_string(),
            })?;
            let mut at = 0;
            let orientation = row.orientation.map(|_| {
                at = 3;
                t.residuals.rows(0, 3).norm()
            });
            let n = row.markers.iter().flatten().count();
            let marker_rms = (n > 0 && inst.is_some())
                .then(|| (t.residuals.rows(at, 3 * n).norm_squared() / n as f64).sqrt());
            Ok(RowResidual {
                line: row.line,
                orientation,
                marker_rms,
            })
        })
        .collect()
}

/// Identify the built mechanism of design `mech` (tolerances `tolerance`) from `set`.
pub fn calibrate(
    mech: &Mechanism,
    tolerance: &Tolerance,
    set: &MeasurementSet,
    opts: &CalibrationOptions,
) -> Result<Calibration, CalibrationError> {
    let rows = &set.rows;
    if rows.is_empty() {
        return Err(CalibrationError::NoRows);
    }
    for (what, value) in [
        ("the orientation noise", opts.sigma_orientation),
        ("the marker noise", opts.sigma_marker),
    ] {
        if !(value.is_finite() && value > 0.0) {
            return Err(CalibrationError::BadNoise { what, value });
        }
    }
    let count = set.marker_count;
    if let Some(m) = &opts.markers {
        if m.len() != count {
            return Err(CalibrationError::MarkerCount {
                given: m.len(),
                file: count,
            });
        }
    }
    let noise = Noise {
        orientation: opts.sigma_orientation,
        marker: opts.sigma_marker,
    };
    let near: Vec<Matrix3<f64>> = rows
        .iter()
        .map(|r| near_of(mech, r, opts.working_mode, opts.max_tilt))
        .collect::<Result<_, _>>()?;
    let with_markers = count > 0 && rows.iter().any(|r| r.markers.iter().any(Option::is_some));
    let instrument = if with_markers {
        Some(initial_instrument(
            mech,
            rows,
            &near,
            opts.markers.as_deref(),
            count,
        )?)
    } else {
        None
    };
    let tol = parameter_tolerances(mech, tolerance);
    let all: Vec<usize> = (0..rows.len()).collect();
    let nuisance = instrument.as_ref().map_or(0, Instrument::unknowns);

    // The instrument fitted to the nominal model: the "before" state, and a better start.
    let mut evaluations = 0;
    let nominal = Problem {
        mech,
        rows,
        active: all.clone(),
        base: Vec::new(),
        instrument: instrument.clone(),
        noise,
        fit_errors: false,
        x: DVector::zeros(nuisance),
        near: RefCell::new(near.clone()),
    };
    let (nominal, used) = solve(nominal)?;
    evaluations += used;
    let nominal_inst = nominal.instrument_now();
    let before = row_residuals(
        mech,
        rows,
        &near,
        &GeometryErrors::default(),
        nominal_inst.as_ref(),
    )?;
    let instrument = nominal_inst.map(|(i, _)| i);

    // Identifiability at the nominal design.
    let start = Problem {
        mech,
        rows,
        active: all.clone(),
        base: (0..PARAMETER_COUNT).collect(),
        instrument: instrument.clone(),
        noise,
        fit_errors: true,
        x: DVector::zeros(PARAMETER_COUNT + nuisance),
        near: RefCell::new(near.clone()),
    };
    let j = start
        .evaluate(true)?
        .jacobian
        .expect("asked for the Jacobian");
    let jn = j.columns(PARAMETER_COUNT, nuisance).into_owned();
    let rank = nuisance_rank(&jn);
    if rank < nuisance {
        return Err(CalibrationError::Nuisance {
            rank,
            unknowns: nuisance,
            hint: "measure more markers or more varied orientations, or give the marker coordinates in the platform frame",
        });
    }
    let reduced = project_out(&j.columns(0, PARAMETER_COUNT).into_owned(), &jn);
    let sp: Split = split(&reduced, &tol);

    // The fit, with the residual test.
    let mut problem = Problem {
        mech,
        rows,
        active: all.clone(),
        base: sp.base.clone(),
        instrument: instrument.clone(),
        noise,
        fit_errors: true,
        x: DVector::zeros(sp.base.len() + nuisance),
        near: RefCell::new(near.clone()),
    };
    let mut rejected: Vec<usize> = Vec::new();
    loop {
        let (p, used) = solve(problem)?;
        problem = p;
        evaluations += used;
        let e = problem.evaluate(false)?;
        let worst = e
            .rows
            .iter()
            .zip(&problem.active)
            .map(|((q, d), &k)| {
                let t = chi_square_quantile(*d, opts.outlier_probability);
                (k, *q, t)
            })
            .filter(|(_, q, t)| q > t)
            .max_by(|a, b| (a.1 / a.2).total_cmp(&(b.1 / b.2)));
        match worst {
            None => break,
            Some((k, q, t)) => {
                if (rejected.len() + 1) as f64 > opts.max_outlier_fraction * rows.len() as f64 {
                    return Err(CalibrationError::TooManyOutliers {
                        rejected: rejected.len() + 1,
                        rows: rows.len(),
                        line: rows[k].line,
                        statistic: q,
                        threshold: t,
                    });
                }
                rejected.push(k);
                problem.active.retain(|r| *r != k);
            }
        }
    }

    // Covariance of the weighted problem.
    let final_eval = problem.evaluate(true)?;
    let jf = final_eval.jacobian.as_ref().expect("asked for it");
    let info = jf.transpose() * jf;
    let cov = info
        .clone()
        .cholesky()
        .map(|c| c.inverse())
        .ok_or_else(|| {
            CalibrationError::NotConverged(
                "the information matrix is singular at the solution".into(),
            )
        })?;
    let m: usize = final_eval.rows.iter().map(|r| r.1).sum();
    let chi2: f64 = final_eval.rows.iter().map(|r| r.0).sum();
    let dof = m.saturating_sub(problem.x.len()).max(1);
    let errors = problem.errors();
    let nb = sp.base.len();
    let identified: Vec<Identified> = sp
        .base
        .iter()
        .enumerate()
        .map(|(k, &j)| Identified {
            parameter: j,
            name: GeometryErrors::name(j),
            combination: sp.combinations[k].clone(),
            estimate: problem.x[k],
            standard_error: cov[(k, k)].sqrt(),
        })
        .collect();
    let correlations = DMatrix::from_fn(nb, nb, |a, b| {
        cov[(a, b)] / (cov[(a, a)] * cov[(b, b)]).sqrt()
    });
    let inst_now = problem.instrument_now();
    let final_near = problem.near.borrow().clone();
    let after = row_residuals(mech, rows, &final_near, &errors, inst_now.as_ref())?;
    // The rejected rows' statistics under the final model.
    let outliers = {
        let test = Problem {
            mech,
            rows,
            active: rejected.clone(),
            base: problem.base.clone(),
            instrument: problem.instrument.clone(),
            noise,
            fit_errors: true,
            x: problem.x.clone(),
            near: RefCell::new(final_near.clone()),
        };
        let e = test.evaluate(false)?;
        let mut out: Vec<Outlier> = rejected
            .iter()
            .zip(&e.rows)
            .map(|(&k, (q, d))| Outlier {
                row: k,
                line: rows[k].line,
                statistic: *q,
                threshold: chi_square_quantile(*d, opts.outlier_probability),
            })
            .collect();
        out.sort_by_key(|o| o.row);
        out
    };
    let unidentifiable = super::visibility::classify(
        mech,
        rows,
        &near,
        &opts.probe_poses,
        &sp,
        &tol,
        instrument.as_ref(),
    );
    Ok(Calibration {
        errors,
        identified,
        unidentifiable,
        correlations,
        outliers,
        before,
        after,
        variance_factor: chi2 / dof as f64,
        evaluations,
        instrument: inst_now.as_ref().map(|(i, _)| i.transform()),
        markers: inst_now.map(|(i, _)| i.markers).unwrap_or_default(),
        singular_values: sp.singular_values,
    })
}

/// The angle between two rotations, rad.
pub fn rotation_angle(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    rotation_vector(&(a * b.transpose())).norm()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::calibration::prototype::{simulate, PrototypeOptions};
    use crate::model::mechanism::Elbow;
    use crate::test_support::reference_mechanism;

    pub(crate) fn spread_poses(n: usize) -> Vec<Pose> {
        (0..n)
            .map(|k| {
                let t = k as f64 / n as f64;
                Pose::new(
                    2.0 * std::f64::consts::PI * (t * 7.0).fract(),
                    0.2 + 0.7 * (t * 3.0).fract(),
                    0.9 + 0.3 * (t * 11.0).fract(),
                )
            })
            .collect()
    }

    /// A prototype of the reference design, 60 spread poses, orientation and three markers
    /// of known coordinates: every identified combination within 4σ of its true value, the
    /// variance factor near 1, and the directions a derivation shows invisible reported so:
    /// the link lengths and the U joints' common-normal offsets (absorbed by the planar joints),
    /// `joint23.offset − joint34.offset` (one motion), and a base U joint slid along its own
    /// joint-1 axis (`base_radius − tan(psi)·base_height`: the axis is a line).
    #[test]
    fn recovers_a_prototype() {
        let m = reference_mechanism([Elbow::Plus; 3]);
        let tol = Tolerance::with_angle(1e-4);
        let popts = PrototypeOptions::for_design(&m);
        let p = simulate(&m, &tol, &spread_poses(60), &popts).unwrap();
        let mut opts = CalibrationOptions::for_design(&m);
        opts.markers = Some(popts.markers.clone());
        let c = calibrate(&m, &tol, &p.measurements, &opts).unwrap();
        for i in &c.identified {
            let truth = i.combination.value(&p.truth);
            let z = (i.estimate - truth) / i.standard_error;
            assert!(z.abs() < 4.0, "{}: z = {z}", i.combination.describe());
        }
        assert!(
            (c.variance_factor - 1.0).abs() < 0.2,
            "{}",
            c.variance_factor
        );
        assert!(c.outliers.is_empty());
        let never: Vec<String> = c
            .unidentifiable
            .iter()
            .filter(|u| u.visible_with == Visibility::Never)
            .map(|u| u.direction.describe())
            .collect();
        let tan_psi = m.psi().tan();
        for limb in 1..=3 {
            for name in [
                "link2.length",
                "link3.length",
                "joint12.offset",
                "joint45.offset",
            ] {
                assert!(
                    never.contains(&format!("limb{limb}.{name}")),
                    "{name}: {never:?}"
                );
            }
            assert!(never.contains(&format!(
                "limb{limb}.joint23.offset − 1.0000·limb{limb}.joint34.offset"
            )));
        }
        // Limbs 2 and 3 (limb 1's slide is mixed into the instrument's directions).
        for limb in 2..=3 {
            assert!(
                never.contains(&format!(
                    "limb{limb}.base_radius − {tan_psi:.4}·limb{limb}.base_height"
                )),
                "{never:?}"
            );
        }
    }
}
