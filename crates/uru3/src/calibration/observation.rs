//! The measurement model: what a row of measurements should read for a built mechanism, the
//! weighted residual, and its exact derivatives in the unknowns of a calibration.
//!
//! Frames and units: the orientation `R` is P in B; a marker with coordinates `m` in P sits at
//! `x = c + R (m − o_P)` in B (`c` the platform point at the nominal O, `o_P` O's coordinates
//! in P), and the instrument reads `y = R_I x + t_I` (I's frame; `R_I = exp([ε]) R_I0`, `ε` the
//! unknown rotation about the starting estimate `R_I0`). Residuals are predicted minus
//! measured, divided by the noise's standard deviation: the orientation's is
//! `log(R R_meas⁻¹) / σ_o` (rotation vector, B axes, rad over rad), a marker's
//! `(y_pred − y_meas) / σ_m`. The unknowns' columns are, in order: the 69 geometric errors, then
//! the nuisance unknowns (the instrument's `ε` and `t_I`, then every marker's `m` when the
//! marker coordinates are unknown).

use crate::calibration::built::{built_derivatives, built_pose, BuiltError, BuiltPose};
use crate::calibration::geometry::{GeometryErrors, PARAMETER_COUNT};
use crate::calibration::measurement::Measurement;
use crate::model::mechanism::Mechanism;
use crate::model::screw::{skew, Transform, Twist};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// What the instrument is and what is known of it.
#[derive(Debug, Clone, PartialEq)]
pub struct Instrument {
    /// Its starting rotation `R_I0` (B → I); the unknown `ε` turns it: `R_I = exp([ε]) R_I0`.
    pub rotation: Matrix3<f64>,
    /// Its translation `t_I` (length unit).
    pub translation: Vector3<f64>,
    /// Marker coordinates in P (length unit).
    pub markers: Vec<Vector3<f64>>,
    /// Whether the marker coordinates are unknowns (else given).
    pub markers_unknown: bool,
}

impl Instrument {
    /// Number of nuisance unknowns: 6 for the frame, 3 per unknown marker.
    pub fn unknowns(&self) -> usize {
        6 + if self.markers_unknown {
            3 * self.markers.len()
        } else {
            0
        }
    }

    /// The instrument moved by the nuisance unknowns `x` (`ε`, `t_I`, then the markers).
    pub fn moved(&self, x: &[f64]) -> Instrument {
        let eps = Vector3::new(x[0], x[1], x[2]);
        let mut out = self.clone();
        out.rotation = rotation_of(&eps) * self.rotation;
        out.translation = self.translation + Vector3::new(x[3], x[4], x[5]);
        if self.markers_unknown {
            for (k, m) in out.markers.iter_mut().enumerate() {
                *m += Vector3::new(x[6 + 3 * k], x[7 + 3 * k], x[8 + 3 * k]);
            }
        }
        out
    }

    /// The transform B → I.
    pub fn transform(&self) -> Transform {
        Transform {
            rotation: self.rotation,
            translation: self.translation,
        }
    }
}

/// The noise model: standard deviations of the measurements.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Noise {
    /// Each component of the orientation's rotation vector, rad.
    pub orientation: f64,
    /// Each coordinate of a marker, length unit.
    pub marker: f64,
}

/// A rotation by the rotation vector `w` (rad).
pub fn rotation_of(w: &Vector3<f64>) -> Matrix3<f64> {
    Transform::exp(&Twist::new(*w, Vector3::zeros()), 1.0).rotation
}

/// The rotation vector of `r` (rad), for angles below π.
pub fn rotation_vector(r: &Matrix3<f64>) -> Vector3<f64> {
    Transform {
        rotation: *r,
        translation: Vector3::zeros(),
    }
    .log()
    .angular
}

/// `J_l⁻¹(φ)`: the inverse of SO(3)'s left Jacobian, so that
/// `log(exp([δ]) exp([φ])) = φ + J_l⁻¹(φ) δ + O(δ²)`.
fn left_jacobian_inverse(phi: &Vector3<f64>) -> Matrix3<f64> {
    let a = phi.norm();
    let k = skew(phi);
    let c = if a < 1e-4 {
        1.0 / 12.0 + a * a / 720.0
    } else {
        (1.0 - (a / 2.0) / (a / 2.0).tan()) / (a * a)
    };
    Matrix3::identity() - k * 0.5 + k * k * c
}

/// `J_l(ε)`: SO(3)'s left Jacobian, `exp([ε + δ]) = exp([J_l(ε) δ]) exp([ε]) + O(δ²)`.
fn left_jacobian(eps: &Vector3<f64>) -> Matrix3<f64> {
    let a = eps.norm();
    let k = skew(eps);
    let (b, c) = if a < 1e-4 {
        (0.5 - a * a / 24.0, 1.0 / 6.0 - a * a / 120.0)
    } else {
        ((1.0 - a.cos()) / (a * a), (a - a.sin()) / (a * a * a))
    };
    Matrix3::identity() + k * b + k * k * c
}

/// Number of residuals of a row.
pub fn row_dimension(row: &Measurement) -> usize {
    3 * (usize::from(row.orientation.is_some()) + row.markers.iter().flatten().count())
}

/// One row's weighted residuals and, when asked, their derivatives (one row of the matrix per
/// residual; columns: the 69 errors, then the nuisance unknowns of `instrument`, whose
/// rotation unknown `ε` is at `eps`), and the built pose.
pub struct RowTerms {
    /// The built pose at the row's readings.
    pub pose: BuiltPose,
    /// Weighted residuals.
    pub residuals: DVector<f64>,
    /// Their derivatives, if asked for.
    pub jacobian: Option<DMatrix<f64>>,
}

/// The terms of one row (see [`RowTerms`]). `near` is a rotation close to the built pose.
pub fn row_terms(
    mech: &Mechanism,
    errors: &GeometryErrors,
    row: &Measurement,
    near: &Matrix3<f64>,
    instrument: Option<(&Instrument, &Vector3<f64>)>,
    noise: &Noise,
    derivatives: bool,
) -> Result<RowTerms, BuiltError> {
    let dim = row_dimension(row);
    let nuisance = instrument.map_or(0, |(i, _)| i.unknowns());
    let (pose, d) = if derivatives {
        let d = built_derivatives(mech, errors, row.readings, near)?;
        (d.pose, Some(d))
    } else {
        (built_pose(mech, errors, row.readings, near)?, None)
    };
    let mut residuals = DVector::zeros(dim);
    let mut jacobian = derivatives.then(|| DMatrix::zeros(dim, PARAMETER_COUNT + nuisance));
    let mut at = 0;
    if let Some(measured) = &row.orientation {
        let phi = rotation_vector(&(pose.rotation * measured.matrix().transpose()));
        residuals
            .rows_mut(at, 3)
            .copy_from(&(phi / noise.orientation));
        if let (Some(j), Some(d)) = (jacobian.as_mut(), d.as_ref()) {
            let jl = left_jacobian_inverse(&phi) / noise.orientation;
            for c in 0..PARAMETER_COUNT {
                let w = d.errors.fixed_view::<3, 1>(0, c).into_owned();
                j.view_mut((at, c), (3, 1)).copy_from(&(jl * w));
            }
        }
        at += 3;
    }
    if let Some((inst, eps)) = instrument {
        let o_p = mech.center_in_platform();
        let jl = left_jacobian(eps);
        for (k, y) in row.markers.iter().enumerate() {
            let Some(y) = y else { continue };
            let arm = pose.rotation * (inst.markers[k] - o_p);
            let x = pose.center + arm;
            let yi = inst.rotation * x;
            let pred = yi + inst.translation;
            residuals
                .rows_mut(at, 3)
                .copy_from(&((pred - y) / noise.marker));
            if let (Some(j), Some(d)) = (jacobian.as_mut(), d.as_ref()) {
                let s = 1.0 / noise.marker;
                for c in 0..PARAMETER_COUNT {
                    let w = d.errors.fixed_view::<3, 1>(0, c).into_owned();
                    let v = d.errors.fixed_view::<3, 1>(3, c).into_owned();
                    let dx = v + w.cross(&arm);
                    j.view_mut((at, c), (3, 1))
                        .copy_from(&(inst.rotation * dx * s));
                }
                let base = PARAMETER_COUNT;
                j.view_mut((at, base), (3, 3))
                    .copy_from(&(-skew(&yi) * jl * s));
                j.view_mut((at, base + 3), (3, 3))
                    .copy_from(&(Matrix3::identity() * s));
                if inst.markers_unknown {
                    j.view_mut((at, base + 6 + 3 * k), (3, 3))
                        .copy_from(&(inst.rotation * pose.rotation * s));
                }
            }
            at += 3;
        }
    }
    Ok(RowTerms {
        pose,
        residuals,
        jacobian,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::ik::{actuator_angles, inverse_kinematics_at};
    use crate::model::mechanism::Elbow;
    use crate::model::pose::Pose;
    use crate::model::screw::Transform;
    use crate::test_support::reference_mechanism;
    use nalgebra::Rotation3;

    /// Every column of a row's derivatives against central differences of its residuals, for
    /// the errors, the instrument's rotation (away from its starting estimate) and translation,
    /// and unknown marker coordinates.
    #[test]
    fn row_derivatives_match_finite_differences() {
        let m = reference_mechanism([Elbow::Plus; 3]);
        let rp = m.rp();
        // Errors of a built mechanism (1e-4 rad or 1e-4·rp, every parameter different), a row
        // measured at one pose with small reading errors in orientation and markers, and an
        // instrument turned and moved a few platform radii away.
        let mut errors = GeometryErrors::default();
        for (k, v) in errors.values.iter_mut().enumerate() {
            let (_, kind) = GeometryErrors::parameter(k);
            *v = 1e-4
                * (1.7 * k as f64 + 0.3).sin()
                * if kind.class().is_length() { rp } else { 1.0 };
        }
        let cfg = inverse_kinematics_at(&m, &Pose::new(0.3, 0.5, 0.9)).unwrap();
        let readings = actuator_angles(&cfg);
        let built = built_pose(&m, &errors, readings, &cfg.rotation).unwrap();
        let markers = vec![
            Vector3::new(0.6 * rp, 0.1 * rp, 0.15 * rp),
            Vector3::new(-0.2 * rp, 0.55 * rp, 0.25 * rp),
            Vector3::new(-0.35 * rp, -0.4 * rp, 0.1 * rp),
        ];
        let instrument = Transform {
            rotation: rotation_of(&Vector3::new(0.4, -1.1, 2.0)),
            translation: Vector3::new(2.0 * rp, -1.5 * rp, 0.7 * rp),
        };
        let o_p = m.center_in_platform();
        let row = &Measurement {
            line: 0,
            readings,
            orientation: Some(Rotation3::from_matrix_unchecked(
                rotation_of(&Vector3::new(2e-5, -1e-5, 3e-5)) * built.rotation,
            )),
            markers: markers
                .iter()
                .enumerate()
                .map(|(k, mk)| {
                    let x = built.center + built.rotation * (mk - o_p);
                    Some(
                        instrument.rotation * x
                            + instrument.translation
                            + Vector3::new(1e-6, -2e-6, 1.5e-6) * (k as f64 + 1.0),
                    )
                })
                .collect(),
        };
        let noise = Noise {
            orientation: 1e-5,
            marker: 1e-6,
        };
        let inst = Instrument {
            rotation: instrument.rotation,
            translation: instrument.translation,
            markers,
            markers_unknown: true,
        };
        let eps = Vector3::new(0.01, -0.02, 0.015);
        let near = row.orientation.unwrap().into_inner();
        let n = PARAMETER_COUNT + inst.unknowns();
        // The unknowns as one vector: errors, then ε, t (offsets from `inst`), markers.
        let eval = |x: &DVector<f64>| {
            let mut e = errors;
            e.values.copy_from_slice(&x.as_slice()[..PARAMETER_COUNT]);
            let nu = &x.as_slice()[PARAMETER_COUNT..];
            let moved = inst.moved(nu);
            let eps_now = Vector3::new(nu[0], nu[1], nu[2]);
            row_terms(&m, &e, row, &near, Some((&moved, &eps_now)), &noise, false)
                .unwrap()
                .residuals
        };
        let mut x0 = DVector::zeros(n);
        x0.as_mut_slice()[..PARAMETER_COUNT].copy_from_slice(&errors.values);
        x0[PARAMETER_COUNT] = eps[0];
        x0[PARAMETER_COUNT + 1] = eps[1];
        x0[PARAMETER_COUNT + 2] = eps[2];
        let moved = inst.moved(&x0.as_slice()[PARAMETER_COUNT..]);
        let t = row_terms(&m, &errors, row, &near, Some((&moved, &eps)), &noise, true).unwrap();
        let j = t.jacobian.unwrap();
        assert_eq!(j.nrows(), 12);
        for c in 0..n {
            // Steps well above the re-closure's tolerance (1e-14), whose noise the differences divide.
            let h = 1e-5;
            let (mut a, mut b) = (x0.clone(), x0.clone());
            a[c] += h;
            b[c] -= h;
            let fd = (eval(&a) - eval(&b)) / (2.0 * h);
            let col = j.column(c);
            let scale = col.norm().max(1.0);
            assert!(
                (col - &fd).norm() < 1e-5 * scale,
                "column {c}: {} vs {}",
                col.norm(),
                fd.norm()
            );
        }
    }
}
