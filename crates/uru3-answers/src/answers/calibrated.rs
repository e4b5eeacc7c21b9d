//! The built mechanism of a design file's `[calibration]` in the answers: where it is at the
//! readings of one assembly of forward kinematics (`uru3 fk`, the Python package's `fk`), and
//! the encoder readings that put it at one wanted pose (`uru3 eval --pose`, `POST /api/eval` of
//! `uru3 serve`, the Python package's `evaluate_pose`). Only a design with `[calibration]` gets
//! these objects, so every other design's answers are unchanged.
//!
//! Frames and units: rotations are P in B, angles in rad, O's displacement is in base axes and
//! the design's length unit (the platform point that sits at O in the nominal design, minus O).

use nalgebra::{Matrix3, Vector3};
use serde::Serialize;
use uru3::calibration::built::{built_pose, compensated_readings, BuiltError, BuiltPose};
use uru3::calibration::geometry::GeometryErrors;
use uru3::kinematics::ik::IkError;
use uru3::model::mechanism::Mechanism;
use uru3::model::pose::Pose;

/// Whether the built mechanism's numbers were computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BuiltStatus {
    /// Every number was computed (and is finite).
    Ok,
    /// No nominal configuration near the pose: some limb cannot reach.
    Unreachable,
    /// A limb or the closure's derivative is singular there.
    Singular,
    /// The built loops did not close, or Newton on the readings did not reach the pose.
    NotConverged,
    /// The assembly closes some limb with the other elbow than the design's, and the built
    /// model's error elements are those of the design's elbows.
    OtherElbow,
}

impl BuiltStatus {
    /// The status of a [`BuiltError`].
    fn of(e: &BuiltError) -> Self {
        match e {
            BuiltError::Nominal(IkError::Unreachable { .. }) => BuiltStatus::Unreachable,
            BuiltError::Nominal(IkError::LimbSingular { .. }) | BuiltError::Singular => {
                BuiltStatus::Singular
            }
            _ => BuiltStatus::NotConverged,
        }
    }

    /// `ok`, `unreachable`, `singular` or `not_converged`.
    pub fn as_str(self) -> &'static str {
        match self {
            BuiltStatus::Ok => "ok",
            BuiltStatus::Unreachable => "unreachable",
            BuiltStatus::Singular => "singular",
            BuiltStatus::NotConverged => "not_converged",
            BuiltStatus::OtherElbow => "other_elbow",
        }
    }
}

/// The built mechanism at the readings of one assembly: the `calibrated` object of each
/// element of `uru3 fk --theta --json` for a design with `[calibration]`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BuiltAssembly {
    /// `ok`, or why the numbers are absent.
    pub status: BuiltStatus,
    /// Why the status is not ok, on one line.
    pub reason: Option<String>,
    /// The built platform's orientation, P in B, row-major.
    pub rotation: Option<[[f64; 3]; 3]>,
    /// Its Z-X-Z angles (rad).
    pub xi_z: Option<f64>,
    /// See `xi_z`.
    pub xi_x: Option<f64>,
    /// See `xi_z`.
    pub phi: Option<f64>,
    /// O's displacement (base axes, length unit).
    pub center_displacement: Option<[f64; 3]>,
    /// Its norm (length unit).
    pub center_displacement_norm: Option<f64>,
}

/// The built mechanism at one wanted pose: the `calibrated` object of `uru3 eval --pose --json`
/// for a design with `[calibration]`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompensatedPose {
    /// `ok`, or why the numbers are absent.
    pub status: BuiltStatus,
    /// Why the status is not ok, on one line.
    pub reason: Option<String>,
    /// The encoder readings `theta1` of limbs 1–3 (rad) that put the built mechanism at the
    /// pose: what a controller compensated by the calibration commands.
    pub compensated_readings: Option<[f64; 3]>,
    /// O's displacement there (base axes, length unit): the error no reading can remove.
    pub center_displacement: Option<[f64; 3]>,
    /// Its norm (length unit).
    pub center_displacement_norm: Option<f64>,
    /// The norm over `rp·Δθ̄` (the design's tolerance): the built mechanism's error on the scale
    /// of the error index, which bounds it to first order for errors within `Δθ̄`.
    pub displacement_index: Option<f64>,
    /// `displacement_index / error_index`: the fraction of the pose's worst case the built
    /// mechanism has (absent when the index is absent or zero).
    pub fraction_of_error_index: Option<f64>,
}

fn arr(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// `Err` with the one-line reason when any of `values` is not finite, so that no NaN or
/// infinity reaches an answer.
fn finite(values: &[f64]) -> Result<(), String> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err("the built pose is not finite".into())
    }
}

/// The built mechanism `errors` at `readings` (rad) on the assembly branch of the nominal
/// solution `near` (P in B), whose axis signs are `axis_signs` (`−1` where a limb closes with
/// the other elbow than the design's).
pub fn built_assembly(
    mech: &Mechanism,
    errors: &GeometryErrors,
    readings: [f64; 3],
    near: &Matrix3<f64>,
    axis_signs: [i8; 3],
) -> BuiltAssembly {
    let failed = |status, reason| BuiltAssembly {
        status,
        reason: Some(reason),
        rotation: None,
        xi_z: None,
        xi_x: None,
        phi: None,
        center_displacement: None,
        center_displacement_norm: None,
    };
    let flipped: Vec<String> = (0..3)
        .filter(|&i| axis_signs[i] < 0)
        .map(|i| (i + 1).to_string())
        .collect();
    if !flipped.is_empty() {
        // The built chains are written about the design's elbows: an error element's twist
        // belongs to the links of that branch, so another branch is not this built mechanism's.
        return failed(
            BuiltStatus::OtherElbow,
            format!(
                "{} {} {} with the other elbow than the design's; the calibration describes the design's elbows",
                if flipped.len() == 1 { "limb" } else { "limbs" },
                flipped.join(", "),
                if flipped.len() == 1 { "closes" } else { "close" }
            ),
        );
    }
    let p: BuiltPose = match built_pose(mech, errors, readings, near) {
        Ok(p) => p,
        Err(e) => return failed(BuiltStatus::of(&e), e.to_string()),
    };
    let angles = Pose::from_rotation(&p.rotation);
    let r = &p.rotation;
    let rows = [0, 1, 2].map(|i| [r[(i, 0)], r[(i, 1)], r[(i, 2)]]);
    let d = arr(&p.center_displacement);
    let mut all: Vec<f64> = rows.iter().flatten().copied().collect();
    all.extend([angles.xi_z, angles.xi_x, angles.phi]);
    all.extend(d);
    if let Err(reason) = finite(&all) {
        return failed(BuiltStatus::NotConverged, reason);
    }
    BuiltAssembly {
        status: BuiltStatus::Ok,
        reason: None,
        rotation: Some(rows),
        xi_z: Some(angles.xi_z),
        xi_x: Some(angles.xi_x),
        phi: Some(angles.phi),
        center_displacement: Some(d),
        center_displacement_norm: Some(p.center_displacement.norm()),
    }
}

/// The readings that put the built mechanism `errors` at `pose`, and O's displacement there.
/// `rp_tolerance` is `rp·Δθ̄` (length unit) and `error_index` the pose's nominal index.
pub fn compensated_pose(
    mech: &Mechanism,
    errors: &GeometryErrors,
    pose: &Pose,
    rp_tolerance: f64,
    error_index: Option<f64>,
) -> CompensatedPose {
    let failed = |status, reason| CompensatedPose {
        status,
        reason: Some(reason),
        compensated_readings: None,
        center_displacement: None,
        center_displacement_norm: None,
        displacement_index: None,
        fraction_of_error_index: None,
    };
    let wanted = pose.rotation();
    let computed = compensated_readings(mech, errors, &wanted)
        .and_then(|t| Ok((t, built_pose(mech, errors, t, &wanted)?)));
    let (readings, p) = match computed {
        Ok(x) => x,
        Err(e) => return failed(BuiltStatus::of(&e), e.to_string()),
    };
    let d = arr(&p.center_displacement);
    let norm = p.center_displacement.norm();
    if let Err(reason) = finite(&[&readings[..], &d[..], &[norm]].concat()) {
        return failed(BuiltStatus::NotConverged, reason);
    }
    let index = Some(norm / rp_tolerance).filter(|x| x.is_finite());
    CompensatedPose {
        status: BuiltStatus::Ok,
        reason: None,
        compensated_readings: Some(readings),
        center_displacement: Some(d),
        center_displacement_norm: Some(norm),
        displacement_index: index,
        fraction_of_error_index: index
            .zip(error_index)
            .map(|(a, b)| a / b)
            .filter(|x| x.is_finite()),
    }
}
