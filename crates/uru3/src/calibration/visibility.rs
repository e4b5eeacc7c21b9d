//! Which measurement would show a direction of the errors that a calibration's measurements
//! cannot see: the reduced Jacobian of richer measurement sets, tried in the order of
//! [`Visibility`], at the rows' poses and the probe poses.

use crate::calibration::geometry::{GeometryErrors, PARAMETER_COUNT};
use crate::calibration::identifiability::{project_out, Split};
use crate::calibration::identification::{Unidentifiable, Visibility};
use crate::calibration::measurement::Measurement;
use crate::calibration::observation::{row_terms, Instrument, Noise};
use crate::calibration::prototype::default_markers;
use crate::kinematics::ik::{actuator_angles, inverse_kinematics_at};
use crate::model::mechanism::Mechanism;
use crate::model::pose::Pose;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// A measurement set's kinds.
#[derive(Debug, Clone)]
struct Kinds {
    orientation: bool,
    /// Marker coordinates in P, if markers are measured.
    markers: Option<Vec<Vector3<f64>>>,
    coordinates_unknown: bool,
    instrument_known: bool,
}

/// The reduced Jacobian (raw units) of `kinds` at the poses `(readings, rotation)`.
fn reduced(mech: &Mechanism, poses: &[([f64; 3], Matrix3<f64>)], kinds: &Kinds) -> DMatrix<f64> {
    let unit = Noise {
        orientation: 1.0,
        marker: 1.0,
    };
    let inst = kinds.markers.as_ref().map(|m| Instrument {
        rotation: Matrix3::identity(),
        translation: Vector3::zeros(),
        markers: m.clone(),
        markers_unknown: kinds.coordinates_unknown,
    });
    let zero = Vector3::zeros();
    let blocks: Vec<DMatrix<f64>> = poses
        .iter()
        .filter_map(|(readings, r)| {
            let row = Measurement {
                line: 0,
                readings: *readings,
                orientation: kinds
                    .orientation
                    .then(|| nalgebra::Rotation3::from_matrix_unchecked(*r)),
                markers: kinds
                    .markers
                    .as_ref()
                    .map_or(Vec::new(), |m| vec![Some(Vector3::zeros()); m.len()]),
            };
            row_terms(
                mech,
                &GeometryErrors::default(),
                &row,
                r,
                inst.as_ref().map(|i| (i, &zero)),
                &unit,
                true,
            )
            .ok()
            .and_then(|t| t.jacobian)
        })
        .collect();
    let rows: usize = blocks.iter().map(|b| b.nrows()).sum();
    let cols = blocks.first().map_or(PARAMETER_COUNT, |b| b.ncols());
    let mut j = DMatrix::zeros(rows, cols);
    let mut at = 0;
    for b in &blocks {
        j.view_mut((at, 0), (b.nrows(), cols)).copy_from(b);
        at += b.nrows();
    }
    let errors = j.columns(0, PARAMETER_COUNT).into_owned();
    if kinds.instrument_known || cols == PARAMETER_COUNT {
        let mut e = errors;
        if kinds.instrument_known && kinds.coordinates_unknown && cols > PARAMETER_COUNT + 6 {
            // Only the marker coordinates remain unknown.
            let n = j
                .columns(PARAMETER_COUNT + 6, cols - PARAMETER_COUNT - 6)
                .into_owned();
            e = project_out(&e, &n);
        }
        return e;
    }
    let nuisance = j
        .columns(PARAMETER_COUNT, cols - PARAMETER_COUNT)
        .into_owned();
    project_out(&errors, &nuisance)
}

fn visible(j: &DMatrix<f64>, tol: &[f64; PARAMETER_COUNT], v: &DVector<f64>) -> bool {
    let scaled = DMatrix::from_fn(j.nrows(), PARAMETER_COUNT, |r, c| j[(r, c)] * tol[c]);
    let typical = scaled.norm() / (PARAMETER_COUNT as f64).sqrt();
    typical > 0.0 && (&scaled * v).norm() > 1e-7 * typical
}

/// For every unseen direction of `split`, the first richer measurement that shows it.
pub(crate) fn classify(
    mech: &Mechanism,
    rows: &[Measurement],
    near: &[Matrix3<f64>],
    probe: &[Pose],
    split: &Split,
    tol: &[f64; PARAMETER_COUNT],
    instrument: Option<&Instrument>,
) -> Vec<Unidentifiable> {
    if split.unseen.is_empty() {
        return Vec::new();
    }
    let mut poses: Vec<([f64; 3], Matrix3<f64>)> = rows
        .iter()
        .zip(near)
        .map(|(r, n)| (r.readings, *n))
        .collect();
    for p in probe {
        if let Ok(cfg) = inverse_kinematics_at(mech, p) {
            poses.push((actuator_angles(&cfg), cfg.rotation));
        }
    }
    let data = Kinds {
        orientation: rows.iter().any(|r| r.orientation.is_some()),
        markers: instrument.map(|i| i.markers.clone()),
        coordinates_unknown: instrument.is_some_and(|i| i.markers_unknown),
        instrument_known: false,
    };
    let mut ladder: Vec<(Visibility, Kinds)> = vec![(Visibility::MorePoses, data.clone())];
    let mut k = data;
    if !k.orientation {
        k.orientation = true;
        ladder.push((Visibility::Orientation, k.clone()));
    }
    if k.markers.is_none() {
        k.markers = Some(default_markers(mech));
        k.coordinates_unknown = true;
        ladder.push((Visibility::Markers, k.clone()));
    }
    if k.coordinates_unknown {
        k.coordinates_unknown = false;
        ladder.push((Visibility::MarkerCoordinates, k.clone()));
    }
    k.instrument_known = true;
    ladder.push((Visibility::InstrumentFrame, k));
    let matrices: Vec<(Visibility, DMatrix<f64>)> = ladder
        .into_iter()
        .map(|(v, kinds)| (v, reduced(mech, &poses, &kinds)))
        .collect();
    split
        .unseen
        .iter()
        .zip(&split.unseen_scaled)
        .map(|(direction, v)| Unidentifiable {
            direction: direction.clone(),
            visible_with: matrices
                .iter()
                .find(|(_, j)| visible(j, tol, v))
                .map_or(Visibility::Never, |(vis, _)| *vis),
        })
        .collect()
}
