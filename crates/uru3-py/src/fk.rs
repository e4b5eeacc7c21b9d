//! Inverse and forward kinematics for Python at one pose or one set of actuated angles, as
//! the JSON text of `uru3 eval --json`'s limbs and `uru3 fk --theta --json`.

use super::*;

/// Inverse kinematics at `pose`, as JSON text: the rotation (platform → base, row-major), the
/// actuated angles and the limbs of `eval --json`; `ValueError` where a limb cannot assemble.
#[pyfunction]
pub(super) fn ik_json(target: Target<'_>, pose: (f64, f64, f64)) -> PyResult<String> {
    guard("ik", || {
        let d = target.design();
        let pose = pose_of(pose)?;
        let cfg = inverse_kinematics_at(&d.mechanism, &pose).map_err(|e| {
            value_error(format!(
                // `{:?}`: the shortest round trip, short at every magnitude (`{}` writes 1e-300 in
                // full).
                "pose ({:?}, {:?}, {:?}) rad: {e}",
                pose.xi_z, pose.xi_x, pose.phi
            ))
        })?;
        let r = &cfg.rotation;
        let rows: Vec<[f64; 3]> = (0..3).map(|i| [r[(i, 0)], r[(i, 1)], r[(i, 2)]]).collect();
        let v = serde_json::json!({
            "pose": pose,
            "rotation": rows,
            "actuated": actuator_angles(&cfg),
            "limbs": limb_reports(&cfg),
        });
        Ok(v.to_string())
    })
}

/// Forward kinematics at the actuated angles, as the JSON text of `uru3 fk --theta --json`, and
/// the reason the solution count is not certified (None when it is).
#[pyfunction]
pub(super) fn fk_json(
    target: Target<'_>,
    theta: (f64, f64, f64),
) -> PyResult<(String, Option<String>)> {
    guard("fk", || {
        let d = target.design();
        let t = [theta.0, theta.1, theta.2];
        let fk = forward_kinematics(&d.mechanism, t).map_err(|e| {
            value_error(format!(
                "theta ({:?}, {:?}, {:?}) rad: {e}",
                t[0], t[1], t[2]
            ))
        })?;
        let list = solutions_json(&d, t, &fk.solutions);
        Ok((
            serde_json::Value::from(list).to_string(),
            fk.certificate.incomplete_reason().map(|r| r.to_string()),
        ))
    })
}

/// What interval arithmetic proved about the roots of forward kinematics at `theta`: `None`
/// when every root is proved and the count complete, else the sentence saying what was not.
#[pyfunction]
pub(super) fn fk_proof(target: Target<'_>, theta: (f64, f64, f64)) -> PyResult<Option<String>> {
    guard("fk", || {
        let d = target.design();
        let proof = certify_fk(&d.mechanism, [theta.0, theta.1, theta.2]);
        let proved = proof
            .as_ref()
            .is_ok_and(|c| c.complete && c.unproved.is_empty());
        Ok((!proved).then(|| certified_fk_text(&proof)))
    })
}

/// The certificate of a design's field over its saved workspace, as the JSON text of
/// `uru3 certify --json`; `ValueError` for a design without `[workspace]` and `[field]`.
#[pyfunction]
pub(super) fn certify_json(target: Target<'_>) -> PyResult<String> {
    guard("certify", || {
        let d = target.design();
        let c = certify_design(&d, "design", &CertifySettings::default())
            .map_err(|e| value_error(e.0))?;
        Ok(timed_certificate_json(&c, &d.mechanism).to_string())
    })
}
