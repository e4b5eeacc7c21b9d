//! The 23 geometric parameters of a limb (the table in the module docs of [`super`]): their
//! names, tolerance classes, slots in the chain, paper sources and unit twists at the nominal
//! configuration.

use crate::accuracy::error_model::PaperSource;
use crate::kinematics::ik::Configuration;
use crate::model::mechanism::{limb_angle, Mechanism};
use crate::model::screw::Twist;
use crate::model::tolerances::ToleranceClass;
use nalgebra::Vector3;

/// One kind of geometric parameter of a limb (table in the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ParameterKind {
    /// Radius of the base U joint.
    BaseRadius,
    /// Angular position of the base U joint about the base Z axis.
    BaseAngle,
    /// Height of the base U joint.
    BaseHeight,
    /// Elevation psi of the joint-1 axis.
    Joint1Elevation,
    /// Azimuth of the joint-1 axis.
    Joint1Azimuth,
    /// Zero of the actuated joint 1.
    Joint1Zero,
    /// Angle between joints 1 and 2 (paper source 1).
    Joint12Angle,
    /// Offset between joints 1 and 2 along their common normal.
    Joint12Offset,
    /// Twist between joints 2 and 3 about `d2` (paper source 2).
    Joint23Twist,
    /// Tilt of joint 3 against joint 2 in their common plane (Hayati).
    Joint23Tilt,
    /// Axial offset of joint 3 against joint 2.
    Joint23Offset,
    /// Length `l2`.
    Link2Length,
    /// Twist between joints 3 and 4 about `d3` (paper source 3).
    Joint34Twist,
    /// Tilt of joint 4 against joint 3 in their common plane (Hayati).
    Joint34Tilt,
    /// Axial offset of joint 4 against joint 3.
    Joint34Offset,
    /// Length `l3`.
    Link3Length,
    /// Angle between joints 4 and 5 (paper source 4).
    Joint45Angle,
    /// Offset between joints 4 and 5 along their common normal.
    Joint45Offset,
    /// Radius of the platform U joint.
    PlatformRadius,
    /// Angular position of the platform U joint about the platform's Z axis.
    PlatformAngle,
    /// Height of the platform U joint.
    PlatformHeight,
    /// Elevation zeta of the joint-5 axis.
    Joint5Elevation,
    /// Azimuth of the joint-5 axis.
    Joint5Azimuth,
}

impl ParameterKind {
    /// All 23, in chain order (the order of the module docs' table and of the slots).
    pub const ALL: [ParameterKind; 23] = [
        ParameterKind::BaseRadius,
        ParameterKind::BaseAngle,
        ParameterKind::BaseHeight,
        ParameterKind::Joint1Elevation,
        ParameterKind::Joint1Azimuth,
        ParameterKind::Joint1Zero,
        ParameterKind::Joint12Angle,
        ParameterKind::Joint12Offset,
        ParameterKind::Joint23Twist,
        ParameterKind::Joint23Tilt,
        ParameterKind::Joint23Offset,
        ParameterKind::Link2Length,
        ParameterKind::Joint34Twist,
        ParameterKind::Joint34Tilt,
        ParameterKind::Joint34Offset,
        ParameterKind::Link3Length,
        ParameterKind::Joint45Angle,
        ParameterKind::Joint45Offset,
        ParameterKind::PlatformRadius,
        ParameterKind::PlatformAngle,
        ParameterKind::PlatformHeight,
        ParameterKind::Joint5Elevation,
        ParameterKind::Joint5Azimuth,
    ];

    /// Name within a limb, e.g. `joint23.offset`.
    pub fn name(self) -> &'static str {
        use ParameterKind::*;
        match self {
            BaseRadius => "base_radius",
            BaseAngle => "base_angle",
            BaseHeight => "base_height",
            Joint1Elevation => "joint1.elevation",
            Joint1Azimuth => "joint1.azimuth",
            Joint1Zero => "joint1.zero",
            Joint12Angle => "joint12.angle",
            Joint12Offset => "joint12.offset",
            Joint23Twist => "joint23.twist",
            Joint23Tilt => "joint23.tilt",
            Joint23Offset => "joint23.offset",
            Link2Length => "link2.length",
            Joint34Twist => "joint34.twist",
            Joint34Tilt => "joint34.tilt",
            Joint34Offset => "joint34.offset",
            Link3Length => "link3.length",
            Joint45Angle => "joint45.angle",
            Joint45Offset => "joint45.offset",
            PlatformRadius => "platform_radius",
            PlatformAngle => "platform_angle",
            PlatformHeight => "platform_height",
            Joint5Elevation => "joint5.elevation",
            Joint5Azimuth => "joint5.azimuth",
        }
    }

    /// Its tolerance class.
    pub fn class(self) -> ToleranceClass {
        use ParameterKind::*;
        use ToleranceClass as C;
        match self {
            BaseRadius | PlatformRadius => C::PlacementRadius,
            BaseAngle | PlatformAngle => C::PlacementAngle,
            BaseHeight | PlatformHeight => C::PlacementHeight,
            Joint1Elevation | Joint1Azimuth | Joint5Elevation | Joint5Azimuth => C::AxisDirection,
            Joint1Zero => C::ActuatorZero,
            Joint12Angle | Joint23Twist | Joint23Tilt | Joint34Twist | Joint34Tilt
            | Joint45Angle => C::Angle,
            Joint12Offset | Joint23Offset | Joint34Offset | Joint45Offset => C::Offset,
            Link2Length | Link3Length => C::Length,
        }
    }

    /// Slot in the limb's chain (between joint `slot` and joint `slot + 1`).
    pub fn slot(self) -> usize {
        use ParameterKind::*;
        match self {
            BaseRadius | BaseAngle | BaseHeight | Joint1Elevation | Joint1Azimuth => 0,
            Joint1Zero | Joint12Angle | Joint12Offset => 1,
            Joint23Twist | Joint23Tilt | Joint23Offset | Link2Length => 2,
            Joint34Twist | Joint34Tilt | Joint34Offset | Link3Length => 3,
            Joint45Angle | Joint45Offset => 4,
            PlatformRadius | PlatformAngle | PlatformHeight | Joint5Elevation | Joint5Azimuth => 5,
        }
    }

    /// The paper source this parameter is, if it is one of the four (CONVENTIONS §4 table).
    pub fn paper_source(self) -> Option<PaperSource> {
        match self {
            ParameterKind::Joint12Angle => Some(PaperSource::BaseUJoint),
            ParameterKind::Joint23Twist => Some(PaperSource::Parallel23),
            ParameterKind::Joint34Twist => Some(PaperSource::Parallel34),
            ParameterKind::Joint45Angle => Some(PaperSource::PlatformUJoint),
            _ => None,
        }
    }

    /// The element's unit twist in limb `limb` at the nominal configuration (about O, base axes;
    /// table in the module docs, platform-side ones already negated).
    pub fn twist(self, mech: &Mechanism, cfg: &Configuration, limb: usize) -> Twist {
        use ParameterKind::*;
        let l = &cfg.limbs[limb];
        let r = &cfg.rotation;
        if let Some(source) = self.paper_source() {
            return source.virtual_joint(limb, l).twist();
        }
        let (sl, cl) = limb_angle(limb).sin_cos();
        let radial = Vector3::new(cl, sl, 0.0);
        let tangent = Vector3::new(-sl, cl, 0.0);
        let z = Vector3::z();
        let prismatic = |u: Vector3<f64>| Twist::new(Vector3::zeros(), u);
        // Platform bracket: the element is the inverse of the bracket's displacement.
        let platform = |t: Twist| t.scaled(-1.0);
        let (sp, cp) = mech.psi().sin_cos();
        let (sz, cz) = mech.zeta().sin_cos();
        match self {
            BaseRadius => prismatic(radial),
            // The base Z axis passes through the base centre and O.
            BaseAngle => Twist::revolute(z, -mech.center_in_base()),
            BaseHeight => prismatic(z),
            Joint1Elevation => {
                let dw1 = Vector3::new(sp * cl, sp * sl, cp);
                Twist::revolute(l.w1.cross(&dw1), l.u1)
            }
            Joint1Azimuth => Twist::revolute(l.w1.cross(&tangent), l.u1),
            Joint1Zero => Twist::revolute(l.w1, l.u1),
            Joint12Offset => prismatic(l.w1.cross(&l.w2)),
            Joint23Tilt => Twist::revolute(l.w2.cross(&l.d2()), l.j3),
            Joint23Offset | Joint34Offset => prismatic(l.w2),
            Link2Length => prismatic(l.d2()),
            Joint34Tilt => Twist::revolute(l.w2.cross(&l.d3()), l.u2),
            Link3Length => prismatic(l.d3()),
            Joint45Offset => prismatic(l.w2.cross(&l.w5)),
            PlatformRadius => platform(prismatic(r * radial)),
            // The platform's Z axis passes through the platform centre and O.
            PlatformAngle => platform(Twist::revolute(r * z, r * (-mech.center_in_platform()))),
            PlatformHeight => platform(prismatic(r * z)),
            Joint5Elevation => {
                let dw5 = r * Vector3::new(-sz * cl, -sz * sl, cz);
                platform(Twist::revolute(l.w5.cross(&dw5), l.u2))
            }
            Joint5Azimuth => platform(Twist::revolute(l.w5.cross(&(r * tangent)), l.u2)),
            Joint12Angle | Joint23Twist | Joint34Twist | Joint45Angle => {
                unreachable!("paper sources returned above")
            }
        }
    }
}

/// One parameter of the full model at one pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Parameter {
    /// Limb, 0-based.
    pub limb: usize,
    /// What it is.
    pub kind: ParameterKind,
    /// Unit twist of its element at the nominal configuration (about O, base axes).
    pub twist: Twist,
    /// Its tolerance: the bound on `|δ|`, rad or length unit.
    pub tolerance: f64,
}

impl Parameter {
    /// Full name, e.g. `limb2.joint23.offset` (limbs numbered 1–3).
    pub fn name(&self) -> String {
        format!("limb{}.{}", self.limb + 1, self.kind.name())
    }
}

#[cfg(test)]
mod tests {
    use super::super::{model, reference_cases, unit};
    use super::*;
    use crate::kinematics::ik::inverse_kinematics_at;
    use crate::model::mechanism::Elbow;
    use crate::model::pose::Pose;
    use crate::model::screw::Transform;
    use crate::test_support::reference_mechanism;
    use approx::assert_relative_eq;
    use nalgebra::{Rotation3, Unit};

    /// Rotation of `v` by the rotation part of `exp([ξ] δ)`, and where it takes point `x`.
    fn moved(
        t: &Twist,
        delta: f64,
        v: &Vector3<f64>,
        x: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let g = Transform::exp(t, delta);
        (g.rotation * v, g.rotation * x + g.translation)
    }

    /// Each placement and axis parameter moves the joint it names the way its name says,
    /// against the CONVENTIONS §1 formulas for the changed constant.
    #[test]
    fn parameters_move_the_joints_they_name() {
        let m = reference_mechanism([Elbow::Plus; 3]);
        let pose = Pose::new(0.3, 0.5, 0.9);
        let cfg = inverse_kinematics_at(&m, &pose).unwrap();
        let r = cfg.rotation;
        let d = 1e-3;
        let (psi, zeta, h) = (m.psi(), m.zeta(), m.center_height());
        let w1_of = |psi: f64, lambda: f64| {
            Vector3::new(
                -psi.cos() * lambda.cos(),
                -psi.cos() * lambda.sin(),
                psi.sin(),
            )
        };
        let w5p_of = |zeta: f64, lambda: f64| {
            Vector3::new(
                zeta.cos() * lambda.cos(),
                zeta.cos() * lambda.sin(),
                zeta.sin(),
            )
        };
        let o_in_p = m.center_in_platform();
        for i in 0..3 {
            let l = &cfg.limbs[i];
            let lam = limb_angle(i);
            let radial = Vector3::new(lam.cos(), lam.sin(), 0.0);
            let tw = |k: ParameterKind| k.twist(&m, &cfg, i);
            // Base: U1 in B is U1 + (0, 0, h).
            let (w, u) = moved(&tw(ParameterKind::BaseRadius), d, &l.w1, &l.u1);
            assert_relative_eq!(w, l.w1, epsilon = 1e-15);
            assert_relative_eq!(u, l.u1 + d * radial, epsilon = 1e-15);
            let (w, u) = moved(&tw(ParameterKind::BaseAngle), d, &l.w1, &l.u1);
            let u1_b = l.u1 + Vector3::new(0.0, 0.0, h);
            let want_u1_b = Rotation3::from_axis_angle(&Vector3::z_axis(), d) * u1_b;
            assert_relative_eq!(w, w1_of(psi, lam + d), epsilon = 1e-14);
            assert_relative_eq!(u + Vector3::new(0.0, 0.0, h), want_u1_b, epsilon = 1e-14);
            let (w, u) = moved(&tw(ParameterKind::BaseHeight), d, &l.w1, &l.u1);
            assert_relative_eq!(w, l.w1, epsilon = 1e-15);
            assert_relative_eq!(u, l.u1 + Vector3::new(0.0, 0.0, d), epsilon = 1e-15);
            let (w, u) = moved(&tw(ParameterKind::Joint1Elevation), d, &l.w1, &l.u1);
            assert_relative_eq!(w, w1_of(psi + d, lam), epsilon = 1e-14);
            assert_relative_eq!(u, l.u1, epsilon = 1e-14);
            let (w, u) = moved(&tw(ParameterKind::Joint1Azimuth), d, &l.w1, &l.u1);
            let tangent = Vector3::new(-lam.sin(), lam.cos(), 0.0);
            assert_relative_eq!((w - l.w1) / d, tangent, epsilon = 1e-3);
            assert!(w.dot(&radial.cross(&Vector3::z())).abs() > 0.9 * d);
            assert_relative_eq!(u, l.u1, epsilon = 1e-14);
            // Platform: the bracket's displacement is the inverse of the element's.
            let bracket = |k: ParameterKind| tw(k).scaled(-1.0);
            let u2_of = |zeta: f64, lambda: f64, rp: f64| {
                r * (rp / zeta.cos() * w5p_of(zeta, lambda) + o_in_p - o_in_p)
            };
            let (w, u) = moved(&bracket(ParameterKind::PlatformRadius), d, &l.w5, &l.u2);
            assert_relative_eq!(w, l.w5, epsilon = 1e-15);
            assert_relative_eq!(u, l.u2 + d * (r * radial), epsilon = 1e-15);
            let (w, u) = moved(&bracket(ParameterKind::PlatformAngle), d, &l.w5, &l.u2);
            assert_relative_eq!(w, r * w5p_of(zeta, lam + d), epsilon = 1e-14);
            assert_relative_eq!(u, u2_of(zeta, lam + d, m.rp()), epsilon = 1e-14);
            let (w, u) = moved(&bracket(ParameterKind::PlatformHeight), d, &l.w5, &l.u2);
            assert_relative_eq!(w, l.w5, epsilon = 1e-15);
            assert_relative_eq!(u, l.u2 + d * (r * Vector3::z()), epsilon = 1e-15);
            let (w, u) = moved(&bracket(ParameterKind::Joint5Elevation), d, &l.w5, &l.u2);
            assert_relative_eq!(w, r * w5p_of(zeta + d, lam), epsilon = 1e-14);
            assert_relative_eq!(u, l.u2, epsilon = 1e-14);
            let (w, _) = moved(&bracket(ParameterKind::Joint5Azimuth), d, &l.w5, &l.u2);
            assert_relative_eq!((w - l.w5) / d, r * tangent, epsilon = 1e-3);
            // Parallel pairs: twist and tilt keep the next joint's centre and turn its axis
            // about d (twist) or toward d (tilt).
            for (twist, tilt, centre, dir) in [
                (
                    ParameterKind::Joint23Twist,
                    ParameterKind::Joint23Tilt,
                    l.j3,
                    l.d2(),
                ),
                (
                    ParameterKind::Joint34Twist,
                    ParameterKind::Joint34Tilt,
                    l.u2,
                    l.d3(),
                ),
            ] {
                let (w, u) = moved(&tw(twist), d, &l.w2, &centre);
                assert_relative_eq!(u, centre, epsilon = 1e-14);
                assert_relative_eq!(
                    w,
                    Rotation3::from_axis_angle(&Unit::new_normalize(dir), d) * l.w2,
                    epsilon = 1e-14
                );
                let (w, u) = moved(&tw(tilt), d, &l.w2, &centre);
                assert_relative_eq!(u, centre, epsilon = 1e-14);
                assert_relative_eq!(w, l.w2 * d.cos() + dir * d.sin(), epsilon = 1e-14);
            }
        }
    }

    /// What the model says about the paper's "link-length errors have no effect": link lengths,
    /// and the U joints' common-normal offsets, lie in the limb plane and are absorbed by the
    /// planar joints 2–4, so neither O nor the platform moves, to first order (S column below
    /// 1e-12 of the largest) and exactly (finite errors, re-closed loops). The actuator zero and
    /// the placement angles turn a limb about an axis through O: the platform turns (that error
    /// is compensatable), O stays exactly.
    #[test]
    fn parameters_without_effect_on_o() {
        for (m, pose) in reference_cases() {
            let tm = model(&m, &pose, 1e-4);
            let n = tm.parameters().len();
            let scale = (0..n)
                .map(|j| tm.sensitivity().column(j).norm())
                .fold(0.0, f64::max);
            for (j, p) in tm.parameters().iter().enumerate() {
                let s = tm.sensitivity().column(j);
                let on_o = s.fixed_rows::<3>(3).norm();
                let finite = tm.exact(&unit(j, n, 1e-3)).unwrap();
                match p.kind {
                    ParameterKind::Link2Length
                    | ParameterKind::Link3Length
                    | ParameterKind::Joint12Offset
                    | ParameterKind::Joint45Offset => {
                        assert!(s.norm() < 1e-12 * scale, "{}: {}", p.name(), s.norm());
                        assert!(finite.center_displacement.norm() < 1e-13, "{}", p.name());
                        assert!(finite.rotation_vector.norm() < 1e-13, "{}", p.name());
                    }
                    ParameterKind::Joint1Zero
                    | ParameterKind::BaseAngle
                    | ParameterKind::PlatformAngle => {
                        assert!(on_o < 1e-12 * scale, "{}: {}", p.name(), on_o);
                        assert!(finite.center_displacement.norm() < 1e-13, "{}", p.name());
                        assert!(finite.rotation_vector.norm() > 1e-5, "{}", p.name());
                    }
                    // Everything else moves O, to first order and exactly.
                    _ => {
                        assert!(on_o > 1e-3 * scale, "{}: {}", p.name(), on_o);
                        assert!(finite.center_displacement.norm() > 1e-7, "{}", p.name());
                    }
                }
            }
        }
    }
}
