//! How well a set of poses determines the parameters of a calibration, and the choice of poses
//! that determines them best. Pure linear algebra on an identification Jacobian.
//!
//! ## The Jacobian and its units
//!
//! An identification Jacobian `J` (m × (p + q)) has one row per measured scalar, the derivative
//! of that measurement's residual with respect to the unknowns, **divided by the measurement's
//! standard deviation** (so every row is dimensionless and `JᵀJ` is the Fisher information of
//! the unknowns under independent Gaussian noise), and one column per unknown, **multiplied by
//! that unknown's scale** (for example its tolerance, so that the unknowns are measured in
//! scales and the columns are comparable). Standard errors below are then in those scales:
//! multiply by a column's scale to get radians or length units.
//!
//! The first `p` columns are the parameters of interest (the identifiable geometric errors); the
//! last `q` are nuisance unknowns shared by all poses (the instrument's frame, the markers'
//! coordinates on the platform): they must be estimated with the rest, but information about
//! them is not the goal. [`reduced_information`] removes them.
//!
//! ## The indices
//!
//! [`ObservabilityIndices`] are the four indices compared by Sun & Hollerbach (*Observability
//! index selection for robot calibration*, IEEE CASE 2008), from the singular values
//! `σ1 ≥ … ≥ σr` of the (reduced) Jacobian of `n` poses, or equivalently from the eigenvalues
//! `σi²` of its information matrix.
//!
//! ## The choice of poses
//!
//! [`select_poses`] picks `n` of many candidate poses (each a block of rows of `J`) to maximise
//! the determinant of the reduced information (D-optimality for the parameters of interest, the
//! criterion behind O1), by a greedy start and Fedorov exchange passes.

use nalgebra::{DMatrix, Dyn, SymmetricEigen};
use serde::Serialize;
use thiserror::Error;

mod selection;
pub use selection::{select_poses, Selection, IMPROVEMENT, MAX_PASSES, RIDGE};

/// Why an observability quantity could not be computed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ObservabilityError {
    /// A Jacobian or information matrix without rows or columns.
    #[error("the matrix has {rows} rows and {columns} columns; it needs at least one of each")]
    Empty {
        /// Its rows.
        rows: usize,
        /// Its columns.
        columns: usize,
    },
    /// A NaN or infinite entry.
    #[error("entry (row {row}, column {column}) is {value}, not a finite number")]
    NotFinite {
        /// Row of the entry (0-based; in a candidate, the row within that candidate).
        row: usize,
        /// Column of the entry (0-based).
        column: usize,
        /// The entry.
        value: f64,
    },
    /// An information matrix that is not square.
    #[error("an information matrix is square; this one is {rows} × {columns}")]
    NotSquare {
        /// Its rows.
        rows: usize,
        /// Its columns.
        columns: usize,
    },
    /// An information matrix that is not symmetric beyond rounding.
    #[error(
        "an information matrix is symmetric; entries ({row}, {column}) and ({column}, {row}) \
         differ by {difference:e}, with entries up to {scale:e}"
    )]
    NotSymmetric {
        /// Row of the first entry.
        row: usize,
        /// Column of the first entry.
        column: usize,
        /// The two entries' difference.
        difference: f64,
        /// The largest entry's magnitude.
        scale: f64,
    },
    /// No singular values at all.
    #[error("no singular values: an observability index needs at least one parameter")]
    NoSingularValues,
    /// A negative or non-finite singular value.
    #[error("singular value {index} is {value}; singular values are finite and ≥ 0")]
    InvalidSingularValue {
        /// Its position in the list given.
        index: usize,
        /// The value.
        value: f64,
    },
    /// As many nuisance columns as columns (or more): no parameter of interest is left.
    #[error("{nuisance} nuisance columns of {columns} leave no parameter of interest")]
    NoParameters {
        /// Nuisance columns asked for.
        nuisance: usize,
        /// Columns of the matrix.
        columns: usize,
    },
    /// An index per pose asked of zero poses.
    #[error("the number of poses is 0; an observability index is of at least one pose")]
    NoPoses,
    /// The measurements say nothing about the parameters of interest.
    #[error("the measurements carry no information on the parameters (largest singular value 0)")]
    NoInformation,
    /// No candidate poses.
    #[error("no candidate poses to choose from")]
    NoCandidates,
    /// A candidate whose column count differs from the first candidate's.
    #[error("candidate {candidate} has {columns} columns, candidate 0 has {expected}")]
    ColumnMismatch {
        /// The candidate (0-based).
        candidate: usize,
        /// Its columns.
        columns: usize,
        /// The first candidate's columns.
        expected: usize,
    },
    /// A candidate without rows (a pose at which nothing is measured).
    #[error("candidate {candidate} has no rows: nothing is measured at it")]
    EmptyCandidate {
        /// The candidate (0-based).
        candidate: usize,
    },
    /// A NaN or infinite entry in a candidate.
    #[error("candidate {candidate}: {source}")]
    CandidateNotFinite {
        /// The candidate (0-based).
        candidate: usize,
        /// The entry.
        #[source]
        source: Box<ObservabilityError>,
    },
    /// A chosen index that names no candidate.
    #[error("pose {index} was chosen but there are {count} candidates (0-based indices)")]
    UnknownCandidate {
        /// The index.
        index: usize,
        /// The number of candidates.
        count: usize,
    },
    /// More poses wanted than there are candidates (each candidate is used at most once).
    #[error(
        "{wanted} poses wanted from {available} candidates; each candidate is used at most once"
    )]
    TooFewCandidates {
        /// Poses wanted.
        wanted: usize,
        /// Candidates given.
        available: usize,
    },
}

/// The four observability indices of a calibration experiment, from the singular values
/// `σ1 ≥ … ≥ σr` of its weighted, column-scaled identification Jacobian (`r` parameters) and
/// its number of poses `n`. Larger is better for all four; all are in the columns' inverse
/// scale units (O2 is dimensionless) and finite.
///
/// - `o1 = (σ1 σ2 ⋯ σr)^(1/r) / √n`, Borm & Menq (*Determination of optimal measurement
///   configurations for robot calibration based on observability measure*, Int. J. Robotics
///   Research 10(1), 1991): the volume of the error ellipsoid, per pose; maximising it is
///   D-optimality.
/// - `o2 = σr / σ1`, the inverse condition number, Driels & Pathre (*Significance of observation
///   strategy on the design of robot calibration experiments*, J. Robotic Systems 7(2), 1990).
/// - `o3 = σr`, the minimum singular value, Nahvi, Hollerbach & Hayward (*Calibration of a
///   parallel robot using multiple kinematic closed loops*, IEEE ICRA 1994): the worst
///   direction's sensitivity.
/// - `o4 = σr² / σ1`, the noise amplification index, Nahvi & Hollerbach (*The noise
///   amplification index for optimal pose selection in robot calibration*, IEEE ICRA 1996).
///
/// A rank-deficient Jacobian (`σr = 0`) has `o1 = o2 = o3 = o4 = 0`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ObservabilityIndices {
    /// Borm & Menq's index, `(σ1⋯σr)^(1/r)/√n`.
    pub o1: f64,
    /// The inverse condition number, `σr/σ1`.
    pub o2: f64,
    /// The minimum singular value, `σr`.
    pub o3: f64,
    /// The noise amplification index, `σr²/σ1`.
    pub o4: f64,
}

impl ObservabilityIndices {
    /// The indices from the singular values (any order) of the Jacobian of `poses` poses.
    pub fn from_singular_values(
        singular_values: &[f64],
        poses: usize,
    ) -> Result<Self, ObservabilityError> {
        if poses == 0 {
            return Err(ObservabilityError::NoPoses);
        }
        if singular_values.is_empty() {
            return Err(ObservabilityError::NoSingularValues);
        }
        if let Some((index, &value)) = singular_values
            .iter()
            .enumerate()
            .find(|(_, s)| !(s.is_finite() && **s >= 0.0))
        {
            return Err(ObservabilityError::InvalidSingularValue { index, value });
        }
        let largest = singular_values.iter().copied().fold(0.0, f64::max);
        let smallest = singular_values.iter().copied().fold(largest, f64::min);
        if largest == 0.0 {
            return Err(ObservabilityError::NoInformation);
        }
        // The geometric mean through logarithms: the product of 60 singular values can
        // overflow or underflow where their mean cannot.
        let geometric_mean = if smallest == 0.0 {
            0.0
        } else {
            let r = singular_values.len() as f64;
            (singular_values.iter().map(|s| s.ln()).sum::<f64>() / r).exp()
        };
        let o2 = smallest / largest;
        Ok(Self {
            o1: geometric_mean / (poses as f64).sqrt(),
            o2,
            o3: smallest,
            // σr·(σr/σ1), not σr²/σ1: σr² can overflow where the index does not.
            o4: smallest * o2,
        })
    }

    /// The indices of a weighted, column-scaled Jacobian (m × r, one row per measured scalar)
    /// of `poses` poses. With fewer rows than columns the missing singular values are 0.
    pub fn from_jacobian(
        jacobian: &DMatrix<f64>,
        poses: usize,
    ) -> Result<Self, ObservabilityError> {
        check_matrix(jacobian)?;
        let mut sigma: Vec<f64> = jacobian.singular_values().iter().copied().collect();
        sigma.resize(jacobian.ncols(), 0.0);
        Self::from_singular_values(&sigma, poses)
    }

    /// The indices from an information matrix `JᵀJ` (r × r, symmetric positive semi-definite)
    /// of `poses` poses: its eigenvalues are the `σi²` (negative ones, rounding, count as 0).
    pub fn from_information(
        information: &DMatrix<f64>,
        poses: usize,
    ) -> Result<Self, ObservabilityError> {
        Spectrum::of(information)?.indices(poses)
    }
}

/// The largest standard error of the parameters of interest: `max_j sqrt((I⁻¹)_jj)` for an
/// information matrix `I`, in the columns' scale units (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StandardError {
    /// The column (parameter of interest, 0-based) with the largest standard error.
    pub column: usize,
    /// Its standard error (column scale units).
    pub value: f64,
}

/// The worst standard error of an information matrix (symmetric positive semi-definite), or
/// `None` when it is singular to working precision (its smallest eigenvalue at most
/// `r·ε·λmax`, ε the double precision's): then some combination of the parameters is not
/// determined at all and its standard error is unbounded.
pub fn worst_standard_error(
    information: &DMatrix<f64>,
) -> Result<Option<StandardError>, ObservabilityError> {
    Ok(Spectrum::of(information)?.worst_standard_error())
}

/// How good a set of poses is: the indices and the worst standard error of its reduced
/// information.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DesignQuality {
    /// The observability indices of the reduced information.
    pub indices: ObservabilityIndices,
    /// The worst standard error (column scale units); `None` when the reduced information is
    /// singular (some combination of the parameters of interest is not determined).
    pub worst_standard_error: Option<StandardError>,
}

/// The quality of the poses `chosen` (indices into `candidates`, each a block of rows of the
/// Jacobian, all with the same `p + q` columns, the last `nuisance = q` of them nuisance
/// unknowns). A pose chosen twice counts twice.
pub fn design_quality(
    candidates: &[DMatrix<f64>],
    chosen: &[usize],
    nuisance: usize,
) -> Result<DesignQuality, ObservabilityError> {
    let columns = check_candidates(candidates, nuisance)?;
    if chosen.is_empty() {
        return Err(ObservabilityError::NoPoses);
    }
    let mut information = DMatrix::zeros(columns, columns);
    for &index in chosen {
        let block = candidates
            .get(index)
            .ok_or(ObservabilityError::UnknownCandidate {
                index,
                count: candidates.len(),
            })?;
        information.gemm_tr(1.0, block, block, 1.0);
    }
    let spectrum = Spectrum::of(&reduced_information(&information, nuisance)?)?;
    Ok(DesignQuality {
        indices: spectrum.indices(chosen.len())?,
        worst_standard_error: spectrum.worst_standard_error(),
    })
}

/// The information on the first `p` unknowns when the last `nuisance = q` are unknown too:
/// the Schur complement `A − B C⁺ Bᵀ` of `I = [[A, B], [Bᵀ, C]]` (`I = JᵀJ`, (p + q) square).
///
/// It is the information matrix of the first `p` columns of `J` projected on the orthogonal
/// complement of the nuisance columns, i.e. what the measurements tell about the parameters
/// once every nuisance value consistent with them is allowed. `C⁺` is the pseudo-inverse
/// (eigenvalues of `C` at most `q·ε·λmax(C)` dropped): for a Gram matrix `JᵀJ`, `Bᵀ` lies in
/// the range of `C`, so this is the same complement when `C` is singular (a nuisance combination
/// the poses cannot determine, which then costs the parameters nothing). The result is
/// symmetrised. It is the Gram matrix of the identification's reduced Jacobian
/// ([`crate::calibration::identifiability::project_out`]), in the form the planner can sum
/// pose by pose; the tests check that the two agree.
pub fn reduced_information(
    information: &DMatrix<f64>,
    nuisance: usize,
) -> Result<DMatrix<f64>, ObservabilityError> {
    check_square(information)?;
    let columns = information.ncols();
    if nuisance >= columns {
        return Err(ObservabilityError::NoParameters { nuisance, columns });
    }
    let p = columns - nuisance;
    let a = information.view((0, 0), (p, p)).into_owned();
    if nuisance == 0 {
        return Ok(a);
    }
    let b = information.view((0, p), (p, nuisance));
    let c = information.view((p, p), (nuisance, nuisance)).into_owned();
    let c = (&c + c.transpose()) * 0.5;
    let eigen = SymmetricEigen::new(c);
    let largest = eigen.eigenvalues.iter().copied().fold(0.0, f64::max);
    let cutoff = nuisance as f64 * f64::EPSILON * largest;
    // B C⁺ Bᵀ = Σ_k (B v_k)(B v_k)ᵀ / λ_k over the kept eigenpairs.
    let projected = b * &eigen.eigenvectors; // p × q, column k is B v_k
    let mut reduced = a;
    for (k, &lambda) in eigen.eigenvalues.iter().enumerate() {
        if lambda > cutoff {
            let column = projected.column(k);
            reduced.ger(-1.0 / lambda, &column, &column, 1.0);
        }
    }
    Ok((&reduced + reduced.transpose()) * 0.5)
}

/// The eigen-decomposition of a validated information matrix, the one source of its indices
/// and standard errors.
struct Spectrum {
    eigen: SymmetricEigen<f64, Dyn>,
}

impl Spectrum {
    fn of(information: &DMatrix<f64>) -> Result<Self, ObservabilityError> {
        check_square(information)?;
        let scale = information.amax();
        let n = information.nrows();
        for column in 0..n {
            for row in column + 1..n {
                let difference = (information[(row, column)] - information[(column, row)]).abs();
                if difference > 1e-10 * scale {
                    return Err(ObservabilityError::NotSymmetric {
                        row,
                        column,
                        difference,
                        scale,
                    });
                }
            }
        }
        let symmetric = (information + information.transpose()) * 0.5;
        Ok(Self {
            eigen: SymmetricEigen::new(symmetric),
        })
    }

    fn indices(&self, poses: usize) -> Result<ObservabilityIndices, ObservabilityError> {
        let sigma: Vec<f64> = self
            .eigen
            .eigenvalues
            .iter()
            .map(|l| l.max(0.0).sqrt())
            .collect();
        ObservabilityIndices::from_singular_values(&sigma, poses)
    }

    fn worst_standard_error(&self) -> Option<StandardError> {
        let values = &self.eigen.eigenvalues;
        let largest = values.iter().copied().fold(0.0, f64::max);
        let smallest = values.iter().copied().fold(largest, f64::min);
        if largest == 0.0 || smallest <= values.len() as f64 * f64::EPSILON * largest {
            return None;
        }
        // (I⁻¹)_jj = Σ_k V_jk² / λ_k.
        let vectors = &self.eigen.eigenvectors;
        (0..vectors.nrows())
            .map(|j| {
                let variance: f64 = values
                    .iter()
                    .enumerate()
                    .map(|(k, l)| vectors[(j, k)].powi(2) / l)
                    .sum();
                StandardError {
                    column: j,
                    value: variance.sqrt(),
                }
            })
            .fold(None, |worst: Option<StandardError>, e| match worst {
                Some(w) if w.value >= e.value => Some(w),
                _ => Some(e),
            })
    }
}

fn check_matrix(m: &DMatrix<f64>) -> Result<(), ObservabilityError> {
    if m.nrows() == 0 || m.ncols() == 0 {
        return Err(ObservabilityError::Empty {
            rows: m.nrows(),
            columns: m.ncols(),
        });
    }
    for column in 0..m.ncols() {
        for row in 0..m.nrows() {
            let value = m[(row, column)];
            if !value.is_finite() {
                return Err(ObservabilityError::NotFinite { row, column, value });
            }
        }
    }
    Ok(())
}

fn check_square(m: &DMatrix<f64>) -> Result<(), ObservabilityError> {
    check_matrix(m)?;
    if m.nrows() != m.ncols() {
        return Err(ObservabilityError::NotSquare {
            rows: m.nrows(),
            columns: m.ncols(),
        });
    }
    Ok(())
}

/// The candidates' common column count, after checking them.
pub(super) fn check_candidates(
    candidates: &[DMatrix<f64>],
    nuisance: usize,
) -> Result<usize, ObservabilityError> {
    let first = candidates.first().ok_or(ObservabilityError::NoCandidates)?;
    let expected = first.ncols();
    for (candidate, block) in candidates.iter().enumerate() {
        if block.ncols() != expected {
            return Err(ObservabilityError::ColumnMismatch {
                candidate,
                columns: block.ncols(),
                expected,
            });
        }
        if block.nrows() == 0 {
            return Err(ObservabilityError::EmptyCandidate { candidate });
        }
        check_matrix(block).map_err(|e| ObservabilityError::CandidateNotFinite {
            candidate,
            source: Box::new(e),
        })?;
    }
    if nuisance >= expected {
        return Err(ObservabilityError::NoParameters {
            nuisance,
            columns: expected,
        });
    }
    Ok(expected)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibration::identifiability::project_out;
    use crate::test_support::proptest_config;
    use proptest::prelude::*;

    /// A random matrix with entries in (−1, 1) and each column scaled by 10^(−1..1), so that the
    /// columns' scales differ as scaled Jacobians' still do.
    fn arb_matrix(rows: usize, columns: usize) -> impl Strategy<Value = DMatrix<f64>> {
        (
            proptest::collection::vec(-1.0f64..1.0, rows * columns),
            proptest::collection::vec(-1.0f64..1.0, columns),
        )
            .prop_map(move |(entries, scales)| {
                let mut m = DMatrix::from_vec(rows, columns, entries);
                for (mut column, s) in m.column_iter_mut().zip(scales) {
                    column *= 10f64.powf(s);
                }
                m
            })
    }

    /// A random Jacobian of 1–12 rows and 1–7 columns.
    fn arb_jacobian() -> impl Strategy<Value = DMatrix<f64>> {
        (1usize..=12, 1usize..=7).prop_flat_map(|(m, r)| arb_matrix(m, r))
    }

    /// The indices straight from their definitions over nalgebra's SVD (the product itself, not
    /// its logarithm; missing singular values of a short matrix are 0).
    fn direct_indices(j: &DMatrix<f64>, poses: usize) -> [f64; 4] {
        let mut s: Vec<f64> = j
            .clone()
            .svd(false, false)
            .singular_values
            .iter()
            .copied()
            .collect();
        s.resize(j.ncols(), 0.0);
        s.sort_by(|a, b| b.partial_cmp(a).unwrap());
        let (first, last, r) = (s[0], s[s.len() - 1], s.len() as f64);
        let product: f64 = s.iter().product();
        [
            product.powf(1.0 / r) / (poses as f64).sqrt(),
            last / first,
            last,
            last * last / first,
        ]
    }

    fn as_array(i: &ObservabilityIndices) -> [f64; 4] {
        [i.o1, i.o2, i.o3, i.o4]
    }

    /// The information of the first p columns with the last q eliminated, by the projection
    /// the identification uses ([`project_out`]: the columns minus their part in the span of
    /// the nuisance columns' independent ones, `basis`), then `J1⊥ᵀ J1⊥`. No Schur complement
    /// involved: the tests that compare the two check that the planner's information and the
    /// identification's reduced Jacobian are one quantity.
    fn projected_information(j: &DMatrix<f64>, p: usize, basis: &DMatrix<f64>) -> DMatrix<f64> {
        let perp = project_out(&j.columns(0, p).into_owned(), basis);
        perp.transpose() * perp
    }

    /// `ln det` of the information of the first p columns by the projection route, the
    /// nuisance columns being the last q (full column rank in the tests that use it).
    fn projected_log_det(j: &DMatrix<f64>, q: usize) -> f64 {
        let p = j.ncols() - q;
        let basis = j.columns(p, q).into_owned();
        let info = projected_information(j, p, &basis);
        info.lu().determinant().ln()
    }

    fn stacked(candidates: &[DMatrix<f64>], chosen: &[usize]) -> DMatrix<f64> {
        let rows: usize = chosen.iter().map(|&i| candidates[i].nrows()).sum();
        let mut j = DMatrix::zeros(rows, candidates[0].ncols());
        let mut at = 0;
        for &i in chosen {
            j.rows_mut(at, candidates[i].nrows())
                .copy_from(&candidates[i]);
            at += candidates[i].nrows();
        }
        j
    }

    fn subsets(n: usize, k: usize) -> Vec<Vec<usize>> {
        if k == 0 {
            return vec![Vec::new()];
        }
        if n < k {
            return Vec::new();
        }
        let mut with_last = subsets(n - 1, k - 1);
        for s in &mut with_last {
            s.push(n - 1);
        }
        let mut all = subsets(n - 1, k);
        all.extend(with_last);
        all
    }

    pub(super) fn assert_close(a: f64, b: f64, tolerance: f64, what: &str) {
        assert!(
            (a - b).abs() <= tolerance * b.abs().max(1e-300),
            "{what}: {a} against {b} (relative {:e})",
            (a - b).abs() / b.abs()
        );
    }

    proptest! {
        #![proptest_config(proptest_config(256))]

        #[test]
        fn indices_of_a_jacobian_match_a_direct_svd(j in arb_jacobian(), poses in 1usize..100) {
            let got = ObservabilityIndices::from_jacobian(&j, poses).unwrap();
            let want = direct_indices(&j, poses);
            for (k, (g, w)) in as_array(&got).iter().zip(want).enumerate() {
                prop_assert!((g - w).abs() <= 1e-12 * w.abs() + 1e-14 * want[2].max(1e-300),
                    "O{}: {} against {}", k + 1, g, w);
            }
        }

        #[test]
        fn indices_of_the_information_match_the_svd_and_the_determinant(
            (j, poses) in (1usize..=6).prop_flat_map(|r| ((r + 2)..=14).prop_map(move |m| (m, r)))
                .prop_flat_map(|(m, r)| (arb_matrix(m, r), 1usize..100))
        ) {
            let want = direct_indices(&j, poses);
            // The information's eigenvalues carry σr² to ε·σ1²: compare where σr is not lost.
            prop_assume!(want[1] > 1e-3);
            let info = j.transpose() * &j;
            let got = ObservabilityIndices::from_information(&info, poses).unwrap();
            for (k, (g, w)) in as_array(&got).iter().zip(want).enumerate() {
                prop_assert!((g - w).abs() <= 1e-8 * w, "O{}: {} against {}", k + 1, g, w);
            }
            // O1 from the determinant (LU), a third route: det(JᵀJ) = (σ1⋯σr)².
            let r = j.ncols() as f64;
            let o1 = info.clone().lu().determinant().powf(0.5 / r) / (poses as f64).sqrt();
            prop_assert!((got.o1 - o1).abs() <= 1e-9 * o1);
        }

        #[test]
        fn worst_standard_error_matches_the_inverse(
            j in (1usize..=6).prop_flat_map(|r| ((r + 2)..=14).prop_flat_map(move |m| arb_matrix(m, r)))
        ) {
            prop_assume!(direct_indices(&j, 1)[1] > 1e-3);
            let info = j.transpose() * &j;
            let inverse = info.clone().try_inverse().unwrap();
            let (column, variance) = inverse
                .diagonal()
                .iter()
                .copied()
                .enumerate()
                .fold((0, f64::MIN), |b, (k, v)| if v > b.1 { (k, v) } else { b });
            let got = worst_standard_error(&info).unwrap().expect("regular");
            prop_assert!((got.value - variance.sqrt()).abs() <= 1e-8 * variance.sqrt());
            prop_assert_eq!(got.column, column);
        }

        #[test]
        fn the_schur_complement_is_the_projection(
            (j, p, q) in (1usize..=5, 0usize..=4)
                .prop_flat_map(|(p, q)| ((p + q + 1)..=16).prop_map(move |m| (m, p, q)))
                .prop_flat_map(|(m, p, q)| (arb_matrix(m, p + q), Just(p), Just(q)))
        ) {
            let info = j.transpose() * &j;
            let got = reduced_information(&info, q).unwrap();
            let want = projected_information(&j, p, &j.columns(p, q).into_owned());
            prop_assert!((&got - &want).amax() <= 1e-10 * info.amax(), "{} against {}", got, want);
        }

        /// Nuisance columns that the poses cannot tell apart (the third is the sum of the first
        /// two): `C` is singular and the pseudo-inverse must give the projection on their span.
        #[test]
        fn the_schur_complement_with_a_singular_nuisance_block_is_the_projection(
            (j, p) in (1usize..=4)
                .prop_flat_map(|p| ((p + 3)..=16).prop_map(move |m| (m, p)))
                .prop_flat_map(|(m, p)| (arb_matrix(m, p + 2), Just(p)))
        ) {
            let mut wide = j.clone().insert_column(p + 2, 0.0);
            let sum = j.column(p) + j.column(p + 1);
            wide.set_column(p + 2, &sum);
            let info = wide.transpose() * &wide;
            let got = reduced_information(&info, 3).unwrap();
            let want = projected_information(&wide, p, &j.columns(p, 2).into_owned());
            prop_assert!((&got - &want).amax() <= 1e-9 * info.amax(), "{} against {}", got, want);
        }
    }

    #[test]
    fn a_rank_deficient_jacobian_has_zero_indices_and_no_standard_error() {
        // The third column is the sum of the first two: the combination δ1 + δ2 − δ3 moves no
        // measurement, so σ3 = 0 (to rounding) and every index vanishes with it.
        let mut j = seeded(8, 3, 1);
        let sum = j.column(0) + j.column(1);
        j.set_column(2, &sum);
        let got = ObservabilityIndices::from_jacobian(&j, 4).unwrap();
        let sigma1 = j.clone().svd(false, false).singular_values.max();
        assert!(got.o3 <= 1e-14 * sigma1, "{got:?}");
        assert!(got.o2 <= 1e-14 && got.o4 <= 1e-14 * sigma1, "{got:?}");
        assert_eq!(worst_standard_error(&(j.transpose() * &j)).unwrap(), None);
        // Fewer rows than columns: the missing singular values are exactly 0.
        let short = DMatrix::from_row_slice(2, 3, &[1.0, 2.0, 0.5, -1.0, 0.3, 2.0]);
        let got = ObservabilityIndices::from_jacobian(&short, 1).unwrap();
        assert_eq!(as_array(&got), [0.0; 4]);
    }

    #[test]
    fn bad_input_is_an_error_naming_what_is_wrong() {
        use ObservabilityError as E;
        let ok = DMatrix::from_row_slice(2, 2, &[1.0, 0.5, 0.5, 2.0]);
        assert_eq!(
            ObservabilityIndices::from_information(&ok, 0),
            Err(E::NoPoses)
        );
        assert_eq!(
            ObservabilityIndices::from_singular_values(&[], 3),
            Err(E::NoSingularValues)
        );
        assert_eq!(
            ObservabilityIndices::from_singular_values(&[1.0, -0.5], 3),
            Err(E::InvalidSingularValue {
                index: 1,
                value: -0.5
            })
        );
        assert_eq!(
            ObservabilityIndices::from_singular_values(&[0.0, 0.0], 3),
            Err(E::NoInformation)
        );
        let mut nan = ok.clone();
        nan[(1, 0)] = f64::NAN;
        assert!(matches!(
            ObservabilityIndices::from_information(&nan, 1),
            Err(E::NotFinite {
                row: 1,
                column: 0,
                ..
            })
        ));
        let wide = DMatrix::zeros(2, 3);
        assert_eq!(
            reduced_information(&wide, 1),
            Err(E::NotSquare {
                rows: 2,
                columns: 3
            })
        );
        assert_eq!(
            reduced_information(&ok, 2),
            Err(E::NoParameters {
                nuisance: 2,
                columns: 2
            })
        );
        let skew = DMatrix::from_row_slice(2, 2, &[1.0, 0.5, 0.4, 2.0]);
        assert!(matches!(
            worst_standard_error(&skew),
            Err(E::NotSymmetric {
                row: 1,
                column: 0,
                ..
            })
        ));
        assert_eq!(
            ObservabilityIndices::from_jacobian(&DMatrix::zeros(0, 3), 1),
            Err(E::Empty {
                rows: 0,
                columns: 3
            })
        );
        let blocks = vec![ok.clone(), DMatrix::zeros(1, 3)];
        assert_eq!(
            select_poses(&blocks, 0, 1),
            Err(E::ColumnMismatch {
                candidate: 1,
                columns: 3,
                expected: 2
            })
        );
        assert_eq!(
            select_poses(&[ok.clone(), DMatrix::zeros(0, 2)], 0, 1),
            Err(E::EmptyCandidate { candidate: 1 })
        );
        assert_eq!(
            select_poses(std::slice::from_ref(&ok), 0, 2),
            Err(E::TooFewCandidates {
                wanted: 2,
                available: 1
            })
        );
        assert_eq!(select_poses(&[], 0, 1), Err(E::NoCandidates));
        assert_eq!(
            select_poses(std::slice::from_ref(&ok), 0, 0),
            Err(E::NoPoses)
        );
        assert_eq!(
            select_poses(&[DMatrix::zeros(2, 2)], 0, 1),
            Err(E::NoInformation)
        );
        let err = select_poses(&[ok.clone(), nan], 0, 1).unwrap_err();
        assert_eq!(
            err.to_string(),
            "candidate 1: entry (row 1, column 0) is NaN, not a finite number"
        );
        assert_eq!(
            design_quality(&[ok], &[3], 0),
            Err(E::UnknownCandidate { index: 3, count: 1 })
        );
    }

    proptest! {
        #![proptest_config(proptest_config(256))]

        /// Arbitrary shapes, empty blocks, non-finite entries and counts: an error or a result,
        /// never a panic; a result has n distinct candidates.
        #[test]
        fn select_poses_never_panics(
            blocks in proptest::collection::vec(
                (0usize..3, 1usize..4, proptest::collection::vec(
                    prop_oneof![8 => -2.0f64..2.0, 1 => Just(0.0), 1 => Just(f64::NAN)], 12)),
                0..6),
            nuisance in 0usize..4,
            n in 0usize..7,
        ) {
            let candidates: Vec<DMatrix<f64>> = blocks
                .iter()
                .map(|(rows, columns, entries)| {
                    DMatrix::from_column_slice(*rows, *columns, &entries[..rows * columns])
                })
                .collect();
            if let Ok(s) = select_poses(&candidates, nuisance, n) {
                prop_assert_eq!(s.chosen.len(), n);
                let mut distinct = s.chosen.clone();
                distinct.dedup();
                prop_assert_eq!(distinct.len(), n);
            }
        }
    }

    /// Random candidate blocks: 8–10 poses of 2–3 rows over p = 3 parameters and q = 0–2
    /// nuisance unknowns, each pose's rows scaled by 0.2–2 so that some poses are worth more.
    fn arb_problem() -> impl Strategy<Value = (Vec<DMatrix<f64>>, usize, usize)> {
        (8usize..=10, 0usize..=2, 3usize..=4).prop_flat_map(|(count, q, n)| {
            (
                proptest::collection::vec(
                    (2usize..=3, 0.2f64..2.0).prop_flat_map(move |(rows, scale)| {
                        arb_matrix(rows, 3 + q).prop_map(move |m| m * scale)
                    }),
                    count,
                ),
                Just(q),
                Just(n),
            )
        })
    }

    proptest! {
        #![proptest_config(proptest_config(48))]

        /// Against brute force over every subset (the projection route, no Schur complement):
        /// the exchange's choice is within 0.9 of the optimum's det^(1/p), no single swap of one
        /// chosen pose for one outside it improves it, and its reported O1 is its determinant's.
        #[test]
        fn exchange_is_near_the_brute_force_optimum_and_swap_optimal(
            (candidates, q, n) in arb_problem()
        ) {
            let p = 3;
            let selection = select_poses(&candidates, q, n).unwrap();
            prop_assert!(selection.converged);
            let chosen = selection.chosen.clone();
            let value = |set: &[usize]| projected_log_det(&stacked(&candidates, set), q);
            let got = value(&chosen);
            let best = subsets(candidates.len(), n)
                .iter()
                .map(|s| value(s))
                .fold(f64::NEG_INFINITY, f64::max);
            prop_assert!(((got - best) / p as f64).exp() >= 0.9,
                "det^(1/p) {} against the optimum's {}", (got / 3.0).exp(), (best / 3.0).exp());
            for slot in 0..n {
                for i in (0..candidates.len()).filter(|i| !chosen.contains(i)) {
                    let mut swapped = chosen.clone();
                    swapped[slot] = i;
                    prop_assert!(value(&swapped) <= got + 1e-6,
                        "swapping {} for {} raises ln det by {}", chosen[slot], i, value(&swapped) - got);
                }
            }
            let o1 = (got / (2.0 * p as f64)).exp() / (n as f64).sqrt();
            prop_assert!((selection.quality.indices.o1 - o1).abs() <= 1e-8 * o1);
        }
    }

    #[test]
    fn the_two_informative_poses_are_chosen_among_uninformative_ones() {
        // p = 2, q = 1. Two poses of two rows each determine both parameters with the nuisance
        // unknown; every other pose is a thousandth as sensitive. Any pair but the two
        // informative ones has a reduced determinant below 1e-3 of theirs (a pair with a weak
        // pose has at most one direction of order one), wherever the two sit in the list.
        let informative = [
            DMatrix::from_row_slice(2, 3, &[1.0, 0.2, 0.5, 0.1, 0.8, -0.4]),
            DMatrix::from_row_slice(2, 3, &[-0.3, 1.0, 0.6, 0.9, 0.1, 0.2]),
        ];
        for (a, b) in [(0, 1), (3, 7), (0, 9), (8, 9), (5, 2)] {
            let candidates: Vec<DMatrix<f64>> = (0..10)
                .map(|i| match i {
                    _ if i == a => informative[0].clone(),
                    _ if i == b => informative[1].clone(),
                    _ => seeded(2, 3, i as u64) * 1e-3,
                })
                .collect();
            let selection = select_poses(&candidates, 1, 2).unwrap();
            assert_eq!(selection.chosen, [a.min(b), a.max(b)]);
        }
    }

    #[test]
    fn the_exchange_repairs_a_greedy_start() {
        // p = 2, q = 0, n = 2. A = [0.9, 0.9] alone carries the most information (1.62 against
        // 1), so the greedy start takes it first and then B = [1, 0] (B and C = [0, 1] tie):
        // det {A, B} = (0.9·0 − 0.9·1)² = 0.81. The best pair is {B, C}, det 1: one swap.
        let candidates = vec![
            DMatrix::from_row_slice(1, 2, &[0.9, 0.9]),
            DMatrix::from_row_slice(1, 2, &[1.0, 0.0]),
            DMatrix::from_row_slice(1, 2, &[0.0, 1.0]),
        ];
        let selection = select_poses(&candidates, 0, 2).unwrap();
        assert_eq!(selection.chosen, [1, 2]);
        assert_eq!((selection.exchanges, selection.passes), (1, 2));
        assert_close(selection.quality.indices.o1, 0.5f64.sqrt(), 1e-7, "O1");
    }

    #[test]
    fn eliminating_the_nuisance_changes_the_choice() {
        // p = 1, q = 1, rows (∂/∂δ, ∂/∂ν). A = [1, 1], B = [1, −1] determine δ together; C =
        // [0, 100] measures only ν; D = [0.1, 0]. By hand, the reduced information
        // a − b²/c of each pair: {A,B}: 2 − 0/2 = 2; {A,C} and {B,C}: 1 − 1/10001 ≈ 0.9999;
        // {A,D}, {B,D}: 1.01 − 1/1 = 0.01; {C,D}: 0.01. So the choice for δ is {A,B}, with O1 =
        // √2/√2 = 1. The full determinant (both unknowns of interest) would take {A,C}:
        // det = 10001 − 1 = 10000 against 4 for {A,B}.
        let candidates = vec![
            DMatrix::from_row_slice(1, 2, &[1.0, 1.0]),
            DMatrix::from_row_slice(1, 2, &[1.0, -1.0]),
            DMatrix::from_row_slice(1, 2, &[0.0, 100.0]),
            DMatrix::from_row_slice(1, 2, &[0.1, 0.0]),
        ];
        let reduced = select_poses(&candidates, 1, 2).unwrap();
        assert_eq!(reduced.chosen, [0, 1]);
        assert_close(reduced.quality.indices.o1, 1.0, 1e-7, "O1");
        let se = reduced.quality.worst_standard_error.unwrap();
        assert_close(se.value, 0.5f64.sqrt(), 1e-7, "standard error");
        let full = select_poses(&candidates, 0, 2).unwrap();
        assert_eq!(full.chosen, [0, 2]);
    }

    /// A random matrix from a seed, entries in (−1, 1).
    pub(super) fn seeded(rows: usize, columns: usize, seed: u64) -> DMatrix<f64> {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        DMatrix::from_fn(rows, columns, |_, _| rng.gen_range(-1.0..1.0))
    }
}
