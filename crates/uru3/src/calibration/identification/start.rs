//! The starting point of the identification, in closed form from the nominal model: a
//! rotation near each row's built pose, and the instrument's frame (with the marker
//! coordinates when they are unknown).

use super::CalibrationError;
use crate::calibration::measurement::Measurement;
use crate::calibration::observation::Instrument;
use crate::kinematics::fk::forward_kinematics;
use crate::kinematics::ik::inverse_kinematics;
use crate::kinematics::singularity::singularity_measures;
use crate::model::mechanism::Mechanism;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// The nominal rotation of a row: its measured orientation, else the one nominal assembly of
/// its readings in the working mode.
pub(super) fn near_of(
    mech: &Mechanism,
    row: &Measurement,
    working_mode: Option<(f64, f64)>,
    max_tilt: Option<f64>,
) -> Result<Matrix3<f64>, CalibrationError> {
    if let Some(r) = &row.orientation {
        return Ok(r.into_inner());
    }
    let fail = |reason: String| CalibrationError::Row {
        line: row.line,
        reason,
    };
    let fk = forward_kinematics(mech, row.readings).map_err(|e| fail(e.to_string()))?;
    let candidates: Vec<Matrix3<f64>> = fk
        .solutions
        .iter()
        // A margin of 0.05 rad: the built mechanism is off its commands by about the
        // tolerances, far less.
        .filter(|s| max_tilt.is_none_or(|m| s.pose.xi_x <= m + 0.05))
        .filter(|s| {
            let Ok(cfg) = inverse_kinematics(mech, &s.rotation) else {
                return false;
            };
            match working_mode {
                Some((q, m)) => {
                    let sm = singularity_measures(&cfg);
                    sm.det_q * q > 0.0 && sm.det_m * m > 0.0
                }
                None => true,
            }
        })
        .map(|s| s.rotation)
        .collect();
    match candidates.as_slice() {
        [one] => Ok(*one),
        _ => Err(fail(format!(
            "the readings assemble {} orientations{}; measure the orientation in this row",
            candidates.len(),
            if working_mode.is_some() {
                " in the design's working mode and workspace"
            } else {
                " (no working mode given)"
            }
        ))),
    }
}

/// The nearest rotation to `m` (polar factor).
fn nearest_rotation(m: &Matrix3<f64>) -> Matrix3<f64> {
    let svd = m.svd(true, true);
    let (u, v_t) = (svd.u.expect("U"), svd.v_t.expect("V"));
    let mut d = Matrix3::identity();
    if (u * v_t).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    u * d * v_t
}

/// The instrument's frame (and marker coordinates when unknown) for the nominal model, in
/// closed form. Known coordinates: the Kabsch fit of the predicted points in B to the
/// measured ones in I. Unknown coordinates: `y = R_I R_k m' + b` is linear in `H = R_I ⊗ m'ᵀ`
/// and `b` (per marker, 9 + 3 unknowns per coordinate of I); the stacked `H`s are
/// `vec(R_I)·[m'_1ᵀ … m'_Kᵀ]`, rank one, whose leading singular pair gives `R_I` (scaled to
/// `|R_I|_F = √3`, the sign making `det R_I > 0`) and the `m'` (`m' = m − o_P`).
pub(super) fn initial_instrument(
    mech: &Mechanism,
    rows: &[Measurement],
    near: &[Matrix3<f64>],
    known: Option<&[Vector3<f64>]>,
    count: usize,
) -> Result<Instrument, CalibrationError> {
    let o_p = mech.center_in_platform();
    let o_b = mech.center_in_base();
    let underdetermined = |hint: &'static str| CalibrationError::Nuisance {
        rank: 0,
        unknowns: 6 + if known.is_some() { 0 } else { 3 * count },
        hint,
    };
    if let Some(markers) = known {
        let mut pairs = Vec::new();
        for (row, r) in rows.iter().zip(near) {
            for (k, y) in row.markers.iter().enumerate() {
                if let Some(y) = y {
                    pairs.push((o_b + r * (markers[k] - o_p), *y));
                }
            }
        }
        if pairs.len() < 3 {
            return Err(underdetermined("fewer than 3 marker positions measured"));
        }
        let n = pairs.len() as f64;
        let cx = pairs.iter().map(|p| p.0).sum::<Vector3<f64>>() / n;
        let cy = pairs.iter().map(|p| p.1).sum::<Vector3<f64>>() / n;
        let h: Matrix3<f64> = pairs
            .iter()
            .map(|(x, y)| (y - cy) * (x - cx).transpose())
            .sum();
        let rotation = nearest_rotation(&h);
        return Ok(Instrument {
            rotation,
            translation: cy - rotation * cx,
            markers: markers.to_vec(),
            markers_unknown: false,
        });
    }
    let mut h_stack = DMatrix::<f64>::zeros(9, 3 * count);
    let mut offsets = Vec::new();
    for k in 0..count {
        let seen: Vec<(Matrix3<f64>, Vector3<f64>)> = rows
            .iter()
            .zip(near)
            .filter_map(|(row, r)| row.markers[k].map(|y| (*r, y)))
            .collect();
        if seen.len() < 12 {
            return Err(underdetermined(
                "a marker seen in fewer than 12 rows: give the marker coordinates in the platform frame",
            ));
        }
        let mut a = DMatrix::<f64>::zeros(seen.len(), 10);
        for (i, (r, _)) in seen.iter().enumerate() {
            for p in 0..3 {
                for q in 0..3 {
                    a[(i, 3 * p + q)] = r[(p, q)];
                }
            }
            a[(i, 9)] = 1.0;
        }
        let svd = a.svd(true, true);
        for c in 0..3 {
            let y = DVector::from_iterator(seen.len(), seen.iter().map(|(_, y)| y[c]));
            let sol = svd.solve(&y, 1e-10).expect("U and V");
            // H[c, p, q] = R_I[c, p] m'[q]: row (c, p) of the 9 × 3 block.
            for p in 0..3 {
                for q in 0..3 {
                    h_stack[(3 * c + p, 3 * k + q)] = sol[3 * p + q];
                }
            }
            offsets.push((c, sol[9]));
        }
    }
    let svd = h_stack.svd(true, true);
    let (u, v_t) = (svd.u.expect("U"), svd.v_t.expect("V"));
    let s = svd.singular_values[0];
    let mut r = Matrix3::from_fn(|c, p| u[(3 * c + p, 0)] * 3f64.sqrt());
    let mut sign = 1.0;
    if r.determinant() < 0.0 {
        r = -r;
        sign = -1.0;
    }
    let rotation = nearest_rotation(&r);
    let markers = (0..count)
        .map(|k| Vector3::from_fn(|q, _| sign * s * v_t[(0, 3 * k + q)] / 3f64.sqrt()) + o_p)
        .collect();
    // b = R_I O + t_I, averaged over the markers.
    let mut b = Vector3::zeros();
    for (c, v) in &offsets {
        b[*c] += v / count as f64;
    }
    Ok(Instrument {
        rotation,
        translation: b - rotation * o_b,
        markers,
        markers_unknown: true,
    })
}
