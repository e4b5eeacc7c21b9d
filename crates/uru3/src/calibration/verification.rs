//! Compensation and its verification on held-out poses: the identified model's inverse
//! kinematics commands the actuators, and what remains is compared with the error the design
//! predicts cannot be compensated.
//!
//! For each wanted orientation `W`: the nominal commands (the design's inverse kinematics) and
//! the compensated ones ([`compensated_readings`] of the identified model) are sent to the
//! true mechanism; its orientation error `|log(R W⁻¹)|` is reported for both. At the
//! compensated commands the displacement of the platform point at O (the uncompensatable
//! error) is predicted by the identified model and compared with the true one, and both with
//! the design's first-order bounds at `W`: the paper's index and the full model's worst case,
//! times `rp·Δθ̄`.
//!
//! A constant offset of O is invisible to positions measured in an unknown instrument frame (a
//! translation of the whole mechanism in B is one of the instrument's unknowns), so the
//! prediction is compared up to the mean offset over the held-out poses, which is reported.

use crate::accuracy::error_model::error_index;
use crate::accuracy::tolerance::ToleranceModel;
use crate::calibration::built::{built_pose, compensated_readings, BuiltError};
use crate::calibration::geometry::GeometryErrors;
use crate::calibration::identification::rotation_angle;
use crate::kinematics::ik::{actuator_angles, inverse_kinematics_at};
use crate::model::mechanism::Mechanism;
use crate::model::pose::Pose;
use crate::model::tolerances::Tolerance;
use nalgebra::Vector3;

/// One held-out pose.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct HeldOutPose {
    /// The wanted orientation's angles (rad).
    pub pose: Pose,
    /// Orientation error of the true mechanism under the nominal commands, rad.
    pub orientation_error_before: f64,
    /// Under the compensated commands, rad.
    pub orientation_error_after: f64,
    /// O's true displacement at the compensated commands (B axes, length unit).
    pub center_true: [f64; 3],
    /// O's displacement the identified model predicts there.
    pub center_predicted: [f64; 3],
    /// The paper's index at the pose times `rp·Δθ̄` (length unit).
    pub bound_paper: f64,
    /// The full model's first-order worst case at the pose times `rp·Δθ̄` (length unit).
    pub bound_full: f64,
}

/// The held-out comparison.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Verification {
    /// Pose by pose.
    pub poses: Vec<HeldOutPose>,
    /// Mean of `center_true − center_predicted` (length unit): the part no position in an
    /// unknown instrument frame sees.
    pub center_offset: [f64; 3],
    /// Largest `|center_true − center_predicted − center_offset|` (length unit).
    pub max_center_miss: f64,
    /// Largest `|center_true|` (length unit).
    pub max_center_true: f64,
    /// RMS orientation error before and after compensation, rad.
    pub rms_orientation_before: f64,
    /// After.
    pub rms_orientation_after: f64,
}

/// Why a pose cannot be verified.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("held-out pose {index} (xi_z = {xi_z}, xi_x = {xi_x}, phi = {phi}): {reason}")]
pub struct VerificationError {
    /// 0-based.
    pub index: usize,
    /// Angles, rad.
    pub xi_z: f64,
    /// Angles, rad.
    pub xi_x: f64,
    /// Angles, rad.
    pub phi: f64,
    /// Why.
    pub reason: String,
}

/// Compare the identified model `identified` with the true one `truth` at the held-out
/// `poses` (module docs).
pub fn verify(
    mech: &Mechanism,
    tolerance: &Tolerance,
    truth: &GeometryErrors,
    identified: &GeometryErrors,
    poses: &[Pose],
) -> Result<Verification, VerificationError> {
    let scale = mech.rp() * tolerance.angle;
    let mut out = Vec::with_capacity(poses.len());
    for (index, pose) in poses.iter().enumerate() {
        let fail = |reason: String| VerificationError {
            index,
            xi_z: pose.xi_z,
            xi_x: pose.xi_x,
            phi: pose.phi,
            reason,
        };
        let cfg = inverse_kinematics_at(mech, pose).map_err(|e| fail(e.to_string()))?;
        let wanted = cfg.rotation;
        let built = |e: &GeometryErrors, r: [f64; 3]| {
            built_pose(mech, e, r, &wanted).map_err(|e: BuiltError| fail(e.to_string()))
        };
        let before = built(truth, actuator_angles(&cfg))?;
        let commands =
            compensated_readings(mech, identified, &wanted).map_err(|e| fail(e.to_string()))?;
        let after = built(truth, commands)?;
        let predicted = built(identified, commands)?;
        let index_paper = error_index(mech, &cfg)
            .map_err(|e| fail(e.to_string()))?
            .total;
        let full = ToleranceModel::new(mech, pose, tolerance)
            .map_err(|e| fail(e.to_string()))?
            .linear_worst_case();
        out.push(HeldOutPose {
            pose: *pose,
            orientation_error_before: rotation_angle(&before.rotation, &wanted),
            orientation_error_after: rotation_angle(&after.rotation, &wanted),
            center_true: after.center_displacement.into(),
            center_predicted: predicted.center_displacement.into(),
            bound_paper: index_paper * scale,
            bound_full: full * scale,
        });
    }
    let n = out.len().max(1) as f64;
    let diff = |p: &HeldOutPose| Vector3::from(p.center_true) - Vector3::from(p.center_predicted);
    let offset: Vector3<f64> = out.iter().map(diff).sum::<Vector3<f64>>() / n;
    let rms = |f: &dyn Fn(&HeldOutPose) -> f64| {
        (out.iter().map(|p| f(p).powi(2)).sum::<f64>() / n).sqrt()
    };
    Ok(Verification {
        center_offset: offset.into(),
        max_center_miss: out
            .iter()
            .map(|p| (diff(p) - offset).norm())
            .fold(0.0, f64::max),
        max_center_true: out
            .iter()
            .map(|p| Vector3::from(p.center_true).norm())
            .fold(0.0, f64::max),
        rms_orientation_before: rms(&|p| p.orientation_error_before),
        rms_orientation_after: rms(&|p| p.orientation_error_after),
        poses: out,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibration::identification::{calibrate, CalibrationOptions};
    use crate::calibration::prototype::{simulate, PrototypeOptions};
    use crate::model::mechanism::Elbow;
    use crate::test_support::reference_mechanism;

    /// The loop closed: a prototype calibrated on 60 poses and verified on 20 others. After
    /// compensation the orientation error is at the noise floor (≤ 2× the orientation noise
    /// per component, RMS); O's displacement is predicted within 5 % of its size (up to the
    /// constant offset no instrument sees); and the true displacement stays under the full
    /// model's first-order bound at every pose.
    #[test]
    fn compensation_removes_what_can_be_removed_and_o_is_predicted() {
        let m = reference_mechanism([Elbow::Plus; 3]);
        let tol = Tolerance::with_angle(1e-4);
        let popts = PrototypeOptions::for_design(&m);
        let all = crate::calibration::identification::tests::spread_poses(80);
        let (fit, held) = all.split_at(60);
        let p = simulate(&m, &tol, fit, &popts).unwrap();
        let mut opts = CalibrationOptions::for_design(&m);
        opts.markers = Some(popts.markers.clone());
        let c = calibrate(&m, &tol, &p.measurements, &opts).unwrap();
        let v = verify(&m, &tol, &p.truth, &c.errors, held).unwrap();
        assert!(
            v.rms_orientation_before > 100.0 * v.rms_orientation_after,
            "{v:?}"
        );
        assert!(
            v.rms_orientation_after < 2.0 * popts.sigma_orientation * 3f64.sqrt(),
            "{}",
            v.rms_orientation_after
        );
        assert!(
            v.max_center_miss < 0.05 * v.max_center_true,
            "{} of {}",
            v.max_center_miss,
            v.max_center_true
        );
        for h in &v.poses {
            assert!(Vector3::from(h.center_true).norm() <= h.bound_full * 1.01);
        }
    }
}
