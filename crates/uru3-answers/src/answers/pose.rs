//! One pose in full: the object `uru3 eval --pose --json` prints, `POST /api/eval` of `uru3
//! serve` answers and the Python package's `evaluate_pose` returns (the one place it is built).

use crate::answers::calibrated::{compensated_pose, CompensatedPose};
use uru3::eval::report::{evaluate_pose, Detail, PoseEvaluation};
use uru3::io::design_file::DesignFile;
use uru3::kinematics::hardware::{check_hardware, HardwareCheck};
use uru3::kinematics::ik::inverse_kinematics_at;
use uru3::model::pose::Pose;

/// One pose in full (the module says where it is used).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PoseAnswer {
    /// [`evaluate_pose`] with [`Detail::Full`]; its keys are the answer's top-level keys.
    #[serde(flatten)]
    pub evaluation: PoseEvaluation,
    /// [`hardware_check`]: only for a design with `[hardware]` at a pose that assembles, so
    /// that other designs' answers are unchanged.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hardware: Option<HardwareCheck>,
    /// [`compensated_pose`]: only for a design with `[calibration]`, so that other designs'
    /// answers are unchanged.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub calibrated: Option<CompensatedPose>,
}

/// The [`PoseAnswer`] of `design` at `pose`.
pub fn pose_answer(design: &DesignFile, pose: &Pose) -> PoseAnswer {
    let evaluation = evaluate_pose(
        &design.mechanism,
        design.tolerance.angle,
        pose,
        Detail::Full,
    );
    let calibrated = design.calibration.as_ref().map(|errors| {
        compensated_pose(
            &design.mechanism,
            errors,
            pose,
            design.mechanism.rp() * design.tolerance.angle,
            evaluation.error_index,
        )
    });
    PoseAnswer {
        evaluation,
        hardware: hardware_check(design, pose),
        calibrated,
    }
}

/// The pose against the design's `[hardware]` (none when the file has no limits or the pose
/// does not assemble).
fn hardware_check(design: &DesignFile, pose: &Pose) -> Option<HardwareCheck> {
    if design.hardware.is_empty() {
        return None;
    }
    let cfg = inverse_kinematics_at(&design.mechanism, pose).ok()?;
    Some(check_hardware(&design.mechanism, &design.hardware, &cfg))
}
