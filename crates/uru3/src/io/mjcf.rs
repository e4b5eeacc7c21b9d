//! A MuJoCo model (MJCF XML) of the whole linkage at an assembled pose: the bodies, the
//! 15 hinges at the axes of CONVENTIONS §1, the loops closed by two welds, position actuators on the three
//! joint-1 hinges.
//!
//! **Frames.** MuJoCo's world frame is the base frame B of CONVENTIONS §1: origin at the base centre, z up,
//! x through the first base U joint; O is at `(0, 0, h)`, `h = rb·tan psi` (CONVENTIONS §1). Every body
//! but the platform is world-aligned at `qpos0` with its origin at its joint's centre; the
//! platform's frame is P (origin at the platform centre, axes `R` at the pose).
//!
//! **Joints.** Limb `i` (1–3) is the chain `limb{i}_u1_cross` (hinge `limb{i}_theta1`, axis
//! `w1` through U1), `limb{i}_link2` (`limb{i}_theta2`, axis `w2` through U1), `limb{i}_link3`
//! (`limb{i}_theta3`, `w2` through J3), `limb{i}_u2_cross` (`limb{i}_theta4`, `w2` through U2),
//! then joint 5 (`limb{i}_theta5`, `w5` through U2) to the platform for limb 1, to the body
//! `limb{i}_platform_side` for limbs 2 and 3, each welded to the platform (12 constraint rows:
//! 15 hinges less 12 leave the mechanism's 3 degrees of freedom). Each hinge's `ref` is its
//! CONVENTIONS §3 joint angle at the pose (`kinematics::ik::joint_angles`, zero references there), so MuJoCo's
//! `qpos` is the CONVENTIONS §3 theta1..theta5 and the actuators' `ctrl` the actuated angles theta1.
//!
//! Written by hand: the format is a dozen elements whose names are ours, and no XML crate would
//! check what matters here (the kinematics); numbers are written with `{:?}` (shortest digits
//! that read back exactly).

use crate::eval::report::{evaluate_pose, Detail};
use crate::io::design_file::DesignFile;
use crate::kinematics::ik::{inverse_kinematics_at, joint_angles, Configuration, IkError};
use crate::model::outcome::Status;
use crate::model::pose::Pose;
use crate::model::screw::{skew, Twist};
use nalgebra::{Matrix3, Matrix6x3, SMatrix, UnitQuaternion, Vector3, Vector6};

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
    /// The pose assembles but `uru3 eval` calls it singular (the one rule of
    /// [`crate::eval::report::evaluate_pose`]): at a constraint singularity MuJoCo's welds lose
    /// rank (the model would have more than 3 degrees of freedom), at an actuation singularity
    /// the three servos cannot hold the platform.
    #[error("the pose (xi_z, xi_x, phi) = ({xi_z}, {xi_x}, {phi}) rad is singular: {reason}")]
    Singular {
        /// The pose's angles (rad).
        xi_z: f64,
        /// Inclination (rad).
        xi_x: f64,
        /// Redundant rotation (rad).
        phi: f64,
        /// `uru3 eval`'s reason.
        reason: String,
    },
    /// The servo gains cannot be computed: the inertia the actuators see is not finite and
    /// positive (a limb at its elbow singularity, or numbers beyond floating point).
    #[error("the pose (xi_z, xi_x, phi) = ({xi_z}, {xi_x}, {phi}) rad gives no finite, positive inertia at the actuators (largest diagonal {largest:e}): the servos cannot be tuned")]
    NoDrive {
        /// The pose's angles (rad).
        xi_z: f64,
        /// Inclination (rad).
        xi_x: f64,
        /// Redundant rotation (rad).
        phi: f64,
        /// The largest diagonal element found.
        largest: f64,
    },
}

/// The default pose of the model's `qpos0` (rad): the first reference pose of CONVENTIONS §6, away from the
/// constraint singularity at the vertical.
pub const DEFAULT_MJCF_POSE: [f64; 3] = [0.3, 0.5, 0.9];

/// The simulation's time step (s). The model's time scale does not depend on the design's
/// size or proportions (the inertias are normalised and the gains follow them), so neither does
/// the step.
pub const TIMESTEP: f64 = 5e-4;

/// Natural frequency of each position servo against the inertia it drives (rad/s), critically
/// damped: a step's error falls by 1e-3 in about 0.2 s.
pub const SERVO_OMEGA: f64 = 50.0;

/// The motors' rotor inertia (MuJoCo's `armature` on the three joint-1 hinges) over the largest
/// inertia the links and the platform put on one actuator at the exported pose. A geared motor
/// is dominated by its rotor this way; it keeps the inertia each servo drives within a factor
/// of about 1.1 of its tuning at every pose until the links' share grows tenfold, as it does
/// only near a singularity.
pub const ROTOR_RATIO: f64 = 10.0;

/// Drawn sizes below this fraction of rp (a zero `link_radius`, the clearance model's line) are
/// drawn at it: MuJoCo has no geom of size 0.
pub const MIN_DRAWN_FRACTION: f64 = 0.005;

/// A moving body's mass and inertia below this fraction of the largest body's are raised to it
/// (MuJoCo refuses a moving body lighter than its `mjMINVAL`, and a chain of bodies of very
/// different inertias is ill-conditioned).
pub const MIN_INERTIA_FRACTION: f64 = 1e-4;

fn v(x: &Vector3<f64>) -> String {
    format!("{:?} {:?} {:?}", x[0], x[1], x[2])
}

/// The mass properties of one moving body: uniform density 1 (design length unit³), centre of
/// mass `com` relative to O and inertia `inertia` about it, both in the base frame's axes.
#[derive(Debug, Clone, Copy, PartialEq)]
struct MassProperties {
    mass: f64,
    com: Vector3<f64>,
    inertia: Matrix3<f64>,
}

impl MassProperties {
    /// A solid ball of radius `r` centred at `c`.
    fn ball(c: Vector3<f64>, r: f64) -> Self {
        let mass = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        MassProperties {
            mass,
            com: c,
            inertia: Matrix3::identity() * (0.4 * mass * r * r),
        }
    }

    /// A solid capsule of radius `r` about the segment `a`–`b` (a cylinder and two half balls).
    fn capsule(a: Vector3<f64>, b: Vector3<f64>, r: f64) -> Self {
        let pi = std::f64::consts::PI;
        let l = (b - a).norm();
        let d = (b - a) / l;
        let mc = pi * r * r * l;
        let ms = 4.0 / 3.0 * pi * r.powi(3);
        let axial = mc * r * r / 2.0 + ms * 0.4 * r * r;
        let across = mc * (l * l / 12.0 + r * r / 4.0)
            + ms * (0.4 * r * r + l * l / 4.0 + 3.0 * l * r / 8.0);
        let dd = d * d.transpose();
        MassProperties {
            mass: mc + ms,
            com: (a + b) / 2.0,
            inertia: (Matrix3::identity() - dd) * across + dd * axial,
        }
    }

    /// A solid cylinder of radius `r` and half height `h` centred at `c`, axis the unit `z`.
    fn disc(c: Vector3<f64>, z: Vector3<f64>, r: f64, h: f64) -> Self {
        let mass = std::f64::consts::PI * r * r * 2.0 * h;
        let axial = mass * r * r / 2.0;
        let across = mass * (3.0 * r * r + 4.0 * h * h) / 12.0;
        let zz = z * z.transpose();
        MassProperties {
            mass,
            com: c,
            inertia: (Matrix3::identity() - zz) * across + zz * axial,
        }
    }

    /// The smallest principal moment of inertia.
    fn least_moment(&self) -> f64 {
        self.inertia.symmetric_eigenvalues().min()
    }
}

/// The bodies of one limb as the model chains them: the joint-1 cross, link 2, link 3, the
/// joint-4 cross, and the body after joint 5 (the platform for limb 1).
const BODIES_PER_LIMB: usize = 5;

/// Each limb's five joint twists (unit, about O, base axes): joint 1 along `w1` through U1,
/// joints 2–4 along `w2` through U1, J3 and U2, joint 5 along `w5` through U2.
fn joint_twists(cfg: &Configuration) -> [[Vector6<f64>; 5]; 3] {
    cfg.limbs.map(|l| {
        [
            (l.w1, l.u1),
            (l.w2, l.u1),
            (l.w2, l.j3),
            (l.w2, l.u2),
            (l.w5, l.u2),
        ]
        .map(|(w, p)| Twist::revolute(w, p).to_vector())
    })
}

/// Every joint's rate per unit rate of the three actuated joints (`[limb][joint]` rows of
/// `∂q/∂θ1`, rad per rad), at `cfg`. Each limb's five rates for a platform rotation `ω` about O
/// solve `J_i q̇_i = [ω; 0]` (least squares: the limb's twists span every rotation about O); the
/// actuated rates of the three unit rotations give `∂θ1/∂ω`, inverted. `None` when it is not
/// invertible or a number is not finite.
fn joint_rates(cfg: &Configuration) -> Option<[[nalgebra::RowVector3<f64>; 5]; 3]> {
    let twists = joint_twists(cfg);
    let mut per_omega = [SMatrix::<f64, 5, 3>::zeros(); 3];
    for (i, t) in twists.iter().enumerate() {
        let j = SMatrix::<f64, 6, 5>::from_columns(t);
        let svd = j.svd(true, true);
        for axis in 0..3 {
            let mut rhs = Vector6::zeros();
            rhs[axis] = 1.0;
            let q = svd.solve(&rhs, 1e-14).ok()?;
            per_omega[i].set_column(axis, &q);
        }
    }
    let act = Matrix3::from_rows(&[0, 1, 2].map(|i| per_omega[i].row(0).into_owned()));
    let omega_per_theta = act.try_inverse()?;
    let rates: [[nalgebra::RowVector3<f64>; 5]; 3] =
        std::array::from_fn(|i| std::array::from_fn(|k| per_omega[i].row(k) * omega_per_theta));
    rates
        .iter()
        .flatten()
        .all(|r| r.iter().all(|x| x.is_finite()))
        .then_some(rates)
}

/// The inertia the three actuators see (3×3, symmetric; mass × length² per rad²): the kinetic
/// energy `½ θ̇ᵀ M θ̇` of the bodies `bodies[limb][k]` (`k` after joint `k + 1` of its limb),
/// moving with the joint rates `rates` of [`joint_rates`].
fn actuator_inertia(
    cfg: &Configuration,
    rates: &[[nalgebra::RowVector3<f64>; 5]; 3],
    bodies: &[[MassProperties; BODIES_PER_LIMB]; 3],
) -> Matrix3<f64> {
    let twists = joint_twists(cfg);
    let mut m = Matrix3::zeros();
    for i in 0..3 {
        let mut t = Matrix6x3::zeros();
        for k in 0..BODIES_PER_LIMB {
            t += twists[i][k] * rates[i][k];
            let b = &bodies[i][k];
            let w = t.fixed_rows::<3>(0).into_owned();
            // Velocity of the centre of mass: that of the body point at O plus ω × c.
            let vc = t.fixed_rows::<3>(3) - skew(&b.com) * w;
            m += vc.transpose() * vc * b.mass + w.transpose() * b.inertia * w;
        }
    }
    (m + m.transpose()) / 2.0
}

/// The model's drawn sizes, mass properties and servo gains (module doc), all in the design's
/// length unit, the normalised mass unit and seconds.
struct Dynamics {
    /// Drawn radii: links, joint crosses.
    link_r: f64,
    joint_r: f64,
    /// `[limb][body]` as chained (limb 1's fifth body is the platform), normalised.
    bodies: [[MassProperties; BODIES_PER_LIMB]; 3],
    /// Rotor inertia on each joint-1 hinge.
    rotor: f64,
    /// Each servo's stiffness and damping.
    kp: [f64; 3],
    kv: [f64; 3],
}

/// Half height of the drawn platform disc, over rp.
const PLATFORM_HALF_HEIGHT: f64 = 0.03;

fn dynamics(design: &DesignFile, cfg: &Configuration, pose: &Pose) -> Result<Dynamics, MjcfError> {
    let m = &design.mechanism;
    let rp = m.rp();
    let drawn = |given: Option<f64>, default: f64| {
        given.unwrap_or(default * rp).max(MIN_DRAWN_FRACTION * rp)
    };
    let link_r = drawn(design.hardware.link_radius, 0.04);
    let joint_r = drawn(design.hardware.joint_radius, 0.06);
    let platform_centre = cfg.rotation * -m.center_in_platform();
    let mut bodies = cfg.limbs.map(|l| {
        [
            MassProperties::ball(l.u1, joint_r),
            MassProperties::capsule(l.u1, l.j3, link_r),
            MassProperties::capsule(l.j3, l.u2, link_r),
            MassProperties::ball(l.u2, joint_r),
            MassProperties::ball(l.u2, 0.5 * joint_r),
        ]
    });
    bodies[0][4] = MassProperties::disc(
        platform_centre,
        cfg.rotation.column(2).into_owned(),
        rp,
        PLATFORM_HALF_HEIGHT * rp,
    );
    let all = || bodies.iter().flatten();
    let mass_max = all().map(|b| b.mass).fold(0.0, f64::max);
    let moment_max = all()
        .map(|b| b.inertia.symmetric_eigenvalues().max())
        .fold(0.0, f64::max);
    // Normalised so that the largest mass and the largest moment multiply to 1: both stay
    // within about 1e±12 of 1 for every design length from 1e-6 to 1e6, far from MuJoCo's
    // limits, whatever the unit.
    let scale = 1.0 / (mass_max * moment_max).sqrt();
    for b in bodies.iter_mut().flatten() {
        b.mass = b.mass.max(MIN_INERTIA_FRACTION * mass_max) * scale;
        let raise = (MIN_INERTIA_FRACTION * moment_max - b.least_moment()).max(0.0);
        b.inertia = (b.inertia + Matrix3::identity() * raise) * scale;
    }
    let no_drive = |largest: f64| MjcfError::NoDrive {
        xi_z: pose.xi_z,
        xi_x: pose.xi_x,
        phi: pose.phi,
        largest,
    };
    let rates = joint_rates(cfg).ok_or_else(|| no_drive(f64::NAN))?;
    let links = actuator_inertia(cfg, &rates, &bodies);
    let largest = links.diagonal().max();
    if !(largest.is_finite() && largest > 0.0) {
        return Err(no_drive(largest));
    }
    let rotor = ROTOR_RATIO * largest;
    let driven = links.diagonal().map(|d| d + rotor);
    Ok(Dynamics {
        link_r,
        joint_r,
        bodies,
        rotor,
        kp: std::array::from_fn(|i| SERVO_OMEGA * SERVO_OMEGA * driven[i]),
        kv: std::array::from_fn(|i| 2.0 * SERVO_OMEGA * driven[i]),
    })
}

/// The `<inertial>` element of `b` in a body frame at `origin` (relative to O) with axes `axes`
/// (columns: the frame's axes in base coordinates).
fn inertial(b: &MassProperties, origin: &Vector3<f64>, axes: &Matrix3<f64>) -> String {
    let pos = axes.transpose() * (b.com - origin);
    let i = axes.transpose() * b.inertia * axes;
    format!(
        "<inertial pos=\"{}\" mass=\"{:?}\" fullinertia=\"{:?} {:?} {:?} {:?} {:?} {:?}\"/>",
        v(&pos),
        b.mass,
        i[(0, 0)],
        i[(1, 1)],
        i[(2, 2)],
        i[(0, 1)],
        i[(0, 2)],
        i[(1, 2)]
    )
}

/// The MJCF text of `design` assembled at `pose`: refused when the pose does not assemble or
/// `uru3 eval` calls it singular. Link radii are the `[hardware]` section's `link_radius` (and
/// `joint_radius` for the U-joint crosses; lengths) when given, else 4 % and 6 % of rp, never
/// less than [`MIN_DRAWN_FRACTION`] of rp.
///
/// **Dynamics** (time in seconds; uru3 knows no masses, so the unit of mass is normalised):
/// every moving body is a uniform solid of its drawn shape, its mass and inertia raised to at
/// least [`MIN_INERTIA_FRACTION`] of the largest, then scaled together so that the largest mass
/// times the largest moment is 1. Each joint-1 hinge carries a rotor inertia (`armature`)
/// [`ROTOR_RATIO`] times the largest inertia the bodies put on one actuator at `pose`; each
/// servo is tuned to its own inertia (rotor plus bodies, the diagonal of the actuators' inertia
/// matrix) at [`SERVO_OMEGA`], critically damped. The welds are stiff (time constant two steps,
/// impedance 0.9999), so the loops stay closed to within the solver's rounding.
pub fn mjcf_model(design: &DesignFile, pose: &Pose) -> Result<String, MjcfError> {
    let m = &design.mechanism;
    let cfg = inverse_kinematics_at(m, pose).map_err(|source| MjcfError::NotAssembled {
        xi_z: pose.xi_z,
        xi_x: pose.xi_x,
        phi: pose.phi,
        source,
    })?;
    let eval = evaluate_pose(m, 1.0, pose, Detail::Summary);
    if eval.status != Status::Ok {
        return Err(MjcfError::Singular {
            xi_z: pose.xi_z,
            xi_x: pose.xi_x,
            phi: pose.phi,
            reason: eval.reason.unwrap_or_else(|| eval.status.as_str().into()),
        });
    }
    let dy = dynamics(design, &cfg, pose)?;
    let theta = joint_angles(&cfg);
    let r: Matrix3<f64> = cfg.rotation;
    let o = m.center_in_base();
    let world = |p: &Vector3<f64>| p + o;
    let rp = m.rp();
    let (link_r, joint_r) = (dy.link_r, dy.joint_r);
    let platform_centre = world(&(r * -m.center_in_platform()));
    let q = UnitQuaternion::from_matrix(&r);
    let quat = format!("{:?} {:?} {:?} {:?}", q.w, q.i, q.j, q.k);
    let id = Matrix3::identity();

    let mut out = String::new();
    let mut line = |depth: usize, s: String| {
        out.push_str(&"  ".repeat(depth));
        out.push_str(&s);
        out.push('\n');
    };
    line(0, "<mujoco model=\"uru3 3-URU\">".into());
    line(1, format!("<!-- uru3 export mjcf: rp = {:?}, rb = {:?}, psi = {:?}, zeta = {:?}, l2 = {:?}, l3 = {:?}; qpos0 at (xi_z, xi_x, phi) = ({:?}, {:?}, {:?}) rad. World = base frame B of docs/CONVENTIONS.md §1, O at (0, 0, h). qpos = CONVENTIONS §3 joint angles theta1..theta5 (hinge ref). Masses normalised (uru3 knows none); rotor inertia {:?} on each joint 1; servos at {SERVO_OMEGA} rad/s, critically damped. -->",
        m.rp(), m.rb(), m.psi(), m.zeta(), m.l2(), m.l3(), pose.xi_z, pose.xi_x, pose.phi, dy.rotor));
    line(1, "<compiler angle=\"radian\" autolimits=\"true\"/>".into());
    line(
        1,
        format!("<option gravity=\"0 0 0\" timestep=\"{TIMESTEP:?}\" integrator=\"implicitfast\">"),
    );
    line(2, "<flag contact=\"disable\"/>".into());
    line(1, "</option>".into());
    line(1, "<default>".into());
    line(
        2,
        "<joint type=\"hinge\" damping=\"0\" armature=\"0\"/>".into(),
    );
    line(2, "<geom rgba=\"0.6 0.65 0.7 1\"/>".into());
    line(
        2,
        format!(
            "<equality solref=\"{:?} 1\" solimp=\"0.9999 0.9999 0.001\"/>",
            2.0 * TIMESTEP
        ),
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
        let bodies = &dy.bodies[i];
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
        line(
            d,
            format!(
                "<joint name=\"limb{n}_theta1\" axis=\"{}\" ref=\"{:?}\" armature=\"{:?}\"/>",
                v(&l.w1),
                t[0],
                dy.rotor
            ),
        );
        line(d, inertial(&bodies[0], &l.u1, &id));
        line(
            d,
            format!("<geom type=\"sphere\" size=\"{joint_r:?}\" rgba=\"0.8 0.5 0.2 1\"/>"),
        );
        line(d, format!("<body name=\"limb{n}_link2\" pos=\"0 0 0\">"));
        d += 1;
        line(d, hinge("theta2", &l.w2, t[1]));
        line(d, inertial(&bodies[1], &l.u1, &id));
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
        line(d, inertial(&bodies[2], &l.j3, &id));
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
        line(d, inertial(&bodies[3], &l.u2, &id));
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
            line(d + 1, inertial(&bodies[4], &(platform_centre - o), &r));
            line(d + 1, format!(
                "<geom name=\"platform\" type=\"cylinder\" size=\"{:?} {:?}\" rgba=\"0.2 0.45 0.8 1\"/>",
                rp, PLATFORM_HALF_HEIGHT * rp
            ));
            line(
                d + 1,
                format!("<site name=\"platform_frame\" size=\"{:?}\"/>", 0.01 * rp),
            );
            line(d, "</body>".into());
        } else {
            line(
                d,
                format!("<body name=\"limb{n}_platform_side\" pos=\"0 0 0\">"),
            );
            line(d + 1, hinge("theta5", &l.w5, t[4]));
            line(d + 1, inertial(&bodies[4], &l.u2, &id));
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
        line(
            2,
            format!(
                "<position name=\"limb{n}_motor\" joint=\"limb{n}_theta1\" kp=\"{:?}\" kv=\"{:?}\"/>",
                dy.kp[n - 1],
                dy.kv[n - 1]
            ),
        );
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

    /// A zero radius is drawn at the floor, never as MuJoCo's refused size 0; a constraint
    /// singularity is refused by eval's rule, naming det Q.
    #[test]
    fn zero_radius_is_drawn_and_a_singular_pose_is_refused() {
        let pose = Pose::new(0.3, 0.5, 0.9);
        let zero = format!("{MECHANISM}\n[hardware]\nlink_radius = 0.0\njoint_radius = 0.0\n");
        let text = mjcf_model(&design(&zero), &pose).unwrap();
        assert!(!text.contains("size=\"0.0\""), "{text}");
        assert!(text.contains(&format!("size=\"{:?}\"/>", MIN_DRAWN_FRACTION * 2.0)));
        let reference = "[mechanism]\nrp = 1.0\nrb = 0.8\npsi = 0.9599310885968813\nzeta = 0.1\nl2 = 1.2\nl3 = 1.3\n";
        let e = mjcf_model(
            &design(reference),
            &Pose::new(0.3, std::f64::consts::PI, 0.9),
        )
        .unwrap_err();
        assert!(matches!(e, MjcfError::Singular { .. }), "{e}");
        assert!(e.to_string().contains("det Q"), "{e}");
    }
}
