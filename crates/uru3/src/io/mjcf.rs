//! A MuJoCo model (MJCF XML) of the whole linkage at an assembled pose (issue 17): the bodies, the
//! 15 hinges at the SPEC's axes, the loops closed by two welds, position actuators on the three
//! joint-1 hinges.
//!
//! **Frames.** MuJoCo's world frame is the SPEC's base frame B: origin at the base centre, z up,
//! x through the first base U joint; O is at `(0, 0, h)`, `h = rb·tan psi` (SPEC §1). Every body
//! but the platform is world-aligned at `qpos0` with its origin at its joint's centre; the
//! platform's frame is P (origin at the platform centre, axes `R` at the pose).
//!
//! **Joints.** Limb `i` (1–3) is the chain `limb{i}_u1_cross` (hinge `limb{i}_theta1`, axis
//! `w1` through U1), `limb{i}_link2` (`limb{i}_theta2`, axis `w2` through U1), `limb{i}_link3`
//! (`limb{i}_theta3`, `w2` through J3), `limb{i}_u2_cross` (`limb{i}_theta4`, `w2` through U2),
//! then joint 5 (`limb{i}_theta5`, `w5` through U2) to the platform for limb 1, to the body
//! `limb{i}_platform_side` for limbs 2 and 3, each welded to the platform (12 constraint rows:
//! 15 hinges less 12 leave the mechanism's 3 degrees of freedom). Each hinge's `ref` is its SPEC
//! joint angle at the pose (`kinematics::ik::joint_angles`, zero references there), so MuJoCo's
//! `qpos` is the SPEC's theta1..theta5 and the actuators' `ctrl` the actuated angles theta1.
//!
//! Written by hand: the format is a dozen elements whose names are ours, and no XML crate would
//! check what matters here (the kinematics); numbers are written with `{:?}` (shortest digits
//! that read back exactly).

use crate::io::design_file::DesignFile;
use crate::kinematics::ik::{inverse_kinematics_at, joint_angles, IkError};
use crate::model::pose::Pose;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// Why no model can be written.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MjcfError {
    /// The pose does not assemble.
    #[error(
        "the pose (xi_z, xi_x, phi) = ({}, {}, {}) rad does not assemble: {source}",
        crate::model::mechanism::shown(*xi_z), crate::model::mechanism::shown(*xi_x), crate::model::mechanism::shown(*phi)
    )]
    NotAssembled {
        /// The pose's angles (rad).
        xi_z: f64,
        /// Inclination (rad).
        xi_x: f64,
        /// Redundant rotation (rad).
        phi: f64,
        /// The limb that fails.
        source: IkError,
    },
}

/// The default pose of the model's `qpos0` (rad): SPEC §6's reference pose, away from the
/// constraint singularity at the vertical.
pub const DEFAULT_MJCF_POSE: [f64; 3] = [0.3, 0.5, 0.9];

fn v(x: &Vector3<f64>) -> String {
    format!("{:?} {:?} {:?}", x[0], x[1], x[2])
}

/// The MJCF text of `design` assembled at `pose`. Link radii are the `[hardware]` section's
/// `link_radius` (and `joint_radius` for the U-joint crosses; lengths) when given, else 4 % and
/// 6 % of rp.
pub fn mjcf_model(design: &DesignFile, pose: &Pose) -> Result<String, MjcfError> {
    let m = &design.mechanism;
    let cfg = inverse_kinematics_at(m, pose).map_err(|source| MjcfError::NotAssembled {
        xi_z: pose.xi_z,
        xi_x: pose.xi_x,
        phi: pose.phi,
        source,
    })?;
    let theta = joint_angles(&cfg);
    let r: Matrix3<f64> = cfg.rotation;
    let o = m.center_in_base();
    let world = |p: &Vector3<f64>| p + o;
    let rp = m.rp();
    let link_r = design.hardware.link_radius.unwrap_or(0.04 * rp);
    let joint_r = design.hardware.joint_radius.unwrap_or(0.06 * rp);
    let platform_centre = world(&(r * -m.center_in_platform()));
    let q = UnitQuaternion::from_matrix(&r);
    let quat = format!("{:?} {:?} {:?} {:?}", q.w, q.i, q.j, q.k);

    let mut out = String::new();
    let mut line = |depth: usize, s: String| {
        out.push_str(&"  ".repeat(depth));
        out.push_str(&s);
        out.push('\n');
    };
    line(0, "<mujoco model=\"uru3 3-URU\">".into());
    line(1, format!("<!-- uru3 export mjcf: rp = {:?}, rb = {:?}, psi = {:?}, zeta = {:?}, l2 = {:?}, l3 = {:?}; qpos0 at (xi_z, xi_x, phi) = ({:?}, {:?}, {:?}) rad. World = SPEC base frame B, O at (0, 0, h). qpos = SPEC joint angles theta1..theta5 (hinge ref). -->",
        m.rp(), m.rb(), m.psi(), m.zeta(), m.l2(), m.l3(), pose.xi_z, pose.xi_x, pose.phi));
    line(1, "<compiler angle=\"radian\" autolimits=\"true\"/>".into());
    line(
        1,
        "<option gravity=\"0 0 0\" timestep=\"0.001\" integrator=\"implicitfast\">".into(),
    );
    line(2, "<flag contact=\"disable\"/>".into());
    line(1, "</option>".into());
    line(1, "<default>".into());
    line(
        2,
        "<joint type=\"hinge\" damping=\"20\" armature=\"0.01\"/>".into(),
    );
    line(2, "<geom density=\"1000\" rgba=\"0.6 0.65 0.7 1\"/>".into());
    line(
        2,
        "<equality solref=\"0.002 1\" solimp=\"0.99 0.999 0.001\"/>".into(),
    );
    line(1, "</default>".into());
    line(1, "<worldbody>".into());
    line(2, format!(
        "<geom name=\"base\" type=\"cylinder\" pos=\"0 0 -{:?}\" size=\"{:?} {:?}\" rgba=\"0.3 0.3 0.35 1\"/>",
        0.05 * rp, 1.1 * m.rb(), 0.05 * rp
    ));
    for (i, l) in cfg.limbs.iter().enumerate() {
        let n = i + 1;
        let t = theta[i];
        let (u1, j3, u2) = (world(&l.u1), world(&l.j3), world(&l.u2));
        let mut d = 2;
        let hinge = |name: &str, axis: &Vector3<f64>, r: f64| {
            format!(
                "<joint name=\"limb{n}_{name}\" axis=\"{}\" ref=\"{r:?}\"/>",
                v(axis)
            )
        };
        line(
            d,
            format!("<body name=\"limb{n}_u1_cross\" pos=\"{}\">", v(&u1)),
        );
        d += 1;
        line(d, hinge("theta1", &l.w1, t[0]));
        line(
            d,
            format!("<geom type=\"sphere\" size=\"{joint_r:?}\" rgba=\"0.8 0.5 0.2 1\"/>"),
        );
        line(d, format!("<body name=\"limb{n}_link2\" pos=\"0 0 0\">"));
        d += 1;
        line(d, hinge("theta2", &l.w2, t[1]));
        line(
            d,
            format!(
                "<geom type=\"capsule\" fromto=\"0 0 0 {}\" size=\"{link_r:?}\"/>",
                v(&(j3 - u1))
            ),
        );
        line(
            d,
            format!("<body name=\"limb{n}_link3\" pos=\"{}\">", v(&(j3 - u1))),
        );
        d += 1;
        line(d, hinge("theta3", &l.w2, t[2]));
        line(
            d,
            format!(
                "<geom type=\"capsule\" fromto=\"0 0 0 {}\" size=\"{link_r:?}\"/>",
                v(&(u2 - j3))
            ),
        );
        line(
            d,
            format!("<body name=\"limb{n}_u2_cross\" pos=\"{}\">", v(&(u2 - j3))),
        );
        d += 1;
        line(d, hinge("theta4", &l.w2, t[3]));
        line(
            d,
            format!("<geom type=\"sphere\" size=\"{joint_r:?}\" rgba=\"0.8 0.5 0.2 1\"/>"),
        );
        if n == 1 {
            // The platform: frame P, joint 5 at U2 in its own axes.
            let rt = r.transpose();
            line(
                d,
                format!(
                    "<body name=\"platform\" pos=\"{}\" quat=\"{quat}\">",
                    v(&(platform_centre - u2))
                ),
            );
            line(
                d + 1,
                format!(
                    "<joint name=\"limb1_theta5\" pos=\"{}\" axis=\"{}\" ref=\"{:?}\"/>",
                    v(&(rt * (u2 - platform_centre))),
                    v(&(rt * l.w5)),
                    t[4]
                ),
            );
            line(d + 1, format!(
                "<geom name=\"platform\" type=\"cylinder\" size=\"{:?} {:?}\" rgba=\"0.2 0.45 0.8 1\"/>",
                rp, 0.03 * rp
            ));
            line(
                d + 1,
                "<site name=\"platform_frame\" size=\"0.01\"/>".into(),
            );
            line(d, "</body>".into());
        } else {
            line(
                d,
                format!("<body name=\"limb{n}_platform_side\" pos=\"0 0 0\">"),
            );
            line(d + 1, hinge("theta5", &l.w5, t[4]));
            line(
                d + 1,
                format!(
                    "<geom type=\"sphere\" size=\"{:?}\" rgba=\"0.8 0.5 0.2 1\"/>",
                    0.5 * joint_r
                ),
            );
            line(d, "</body>".into());
        }
        for _ in 0..4 {
            d -= 1;
            line(d, "</body>".into());
        }
    }
    line(1, "</worldbody>".into());
    line(1, "<equality>".into());
    for n in [2, 3] {
        line(
            2,
            format!(
                "<weld name=\"close_limb{n}\" body1=\"limb{n}_platform_side\" body2=\"platform\"/>"
            ),
        );
    }
    line(1, "</equality>".into());
    line(1, "<actuator>".into());
    for n in 1..=3 {
        line(2, format!("<position name=\"limb{n}_motor\" joint=\"limb{n}_theta1\" kp=\"2000\" kv=\"200\"/>"));
    }
    line(1, "</actuator>".into());
    line(0, "</mujoco>".into());
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn design(text: &str) -> DesignFile {
        DesignFile::parse(text, "test.toml").unwrap()
    }

    const MECHANISM: &str =
        "[mechanism]\nrp = 2.0\nrb = 1.6\npsi = 0.96\nzeta = 0.1\nl2 = 2.4\nl3 = 2.6\n";

    /// The links' radii: `[hardware]`'s lengths as they are, else fractions of rp; 15 hinges,
    /// 2 welds, 3 actuators; a pose that does not assemble is refused.
    #[test]
    fn radii_counts_and_refusal() {
        let pose = Pose::new(0.3, 0.5, 0.9);
        let plain = mjcf_model(&design(MECHANISM), &pose).unwrap();
        assert!(plain.contains("size=\"0.08\"/>") && plain.contains("size=\"0.12\""));
        let hw = format!("{MECHANISM}\n[hardware]\nlink_radius = 0.1\njoint_radius = 0.15\n");
        let sized = mjcf_model(&design(&hw), &pose).unwrap();
        assert!(sized.contains("size=\"0.1\"/>") && sized.contains("size=\"0.15\""));
        assert_eq!(plain.matches("<joint name=").count(), 15);
        assert_eq!(plain.matches("<weld ").count(), 2);
        assert_eq!(plain.matches("<position ").count(), 3);
        let short = MECHANISM
            .replace("l2 = 2.4", "l2 = 0.3")
            .replace("l3 = 2.6", "l3 = 0.3");
        let e = mjcf_model(&design(&short), &pose).unwrap_err();
        assert!(e.to_string().contains("cannot reach"), "{e}");
    }
}
