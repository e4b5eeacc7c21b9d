//! Tolerance analysis with the full geometric error model: every geometric parameter of every
//! limb, the first-order (paper-style) worst case over the tolerance box, the exact error by loop
//! re-closure, Monte Carlo, and the error budget (issue 6).
//!
//! ## The parameters
//!
//! Each limb is the serial chain of [`crate::accuracy::exact`]: base, joint 1 (actuated, locked), joints
//! 2–5, platform, with **slots** 0..=5 between them. Every geometric parameter of a limb is an
//! error element in one slot: a unit twist `ξ` at the nominal configuration (about O, base axes)
//! displaced by the parameter's error `δ`, i.e. the factor `exp([ξ] δ)` in the limb's product of
//! exponentials. That is exact, not a linearisation: the link-length element, for instance, is a
//! translation along the link fixed to the link, so it *is* `l2 + δ`. The 23 parameters per limb
//! ([`ParameterKind`]) are:
//!
//! | slot | parameter | element (nominal, about O) | class |
//! | --- | --- | --- | --- |
//! | 0 | `base_radius` | translation along the radial `r = (cos λ, sin λ, 0)` | `placement_radius` |
//! | 0 | `base_angle` | rotation about the base Z axis (through the base centre and O): `λ + δ` | `placement_angle` |
//! | 0 | `base_height` | translation along `z` | `placement_height` |
//! | 0 | `joint1.elevation` | rotation about `w1 × ∂w1/∂psi` through U1: `psi + δ`, U1 kept | `axis_direction` |
//! | 0 | `joint1.azimuth` | rotation about `w1 × t` through U1, `t = (−sin λ, cos λ, 0)`: `w1` turns toward `t` | `axis_direction` |
//! | 1 | `joint1.zero` | rotation about `w1` through U1: the actuator's zero | `actuator_zero` |
//! | 1 | `joint12.angle` | rotation about `w1 × w2` through U1 (paper source 1) | `angle` |
//! | 1 | `joint12.offset` | translation along the common normal `w1 × w2` | `offset` |
//! | 2 | `joint23.twist` | rotation about `d2 = (J3 − U1)/l2` through U1 (paper source 2) | `angle` |
//! | 2 | `joint23.tilt` | rotation about `w2 × d2` through J3 (Hayati's β: axis 3 tilts toward `d2` in the plane of axes 2 and 3) | `angle` |
//! | 2 | `joint23.offset` | translation along `w2`: joint 3 axially offset from joint 2 | `offset` |
//! | 2 | `link2.length` | translation along `d2`: `l2 + δ` | `length` |
//! | 3 | `joint34.twist` | rotation about `d3 = (U2 − J3)/l3` through J3 (paper source 3) | `angle` |
//! | 3 | `joint34.tilt` | rotation about `w2 × d3` through U2 (Hayati's β) | `angle` |
//! | 3 | `joint34.offset` | translation along `w2` | `offset` |
//! | 3 | `link3.length` | translation along `d3`: `l3 + δ` | `length` |
//! | 4 | `joint45.angle` | rotation about `w4 × w5` through U2 (paper source 4) | `angle` |
//! | 4 | `joint45.offset` | translation along the common normal `w4 × w5` | `offset` |
//! | 5 | `platform_radius` | platform bracket moved along `R r` | `placement_radius` |
//! | 5 | `platform_angle` | bracket turned about the platform's Z axis (through O) | `placement_angle` |
//! | 5 | `platform_height` | bracket moved along `R z` | `placement_height` |
//! | 5 | `joint5.elevation` | bracket turned about `w5 × ∂w5/∂zeta` through U2: `zeta + δ` | `axis_direction` |
//! | 5 | `joint5.azimuth` | bracket turned about `w5 × R t` through U2 | `axis_direction` |
//!
//! Base-side elements displace the base bracket of the limb: `exp([ξ] δ)` in front of the chain.
//! A platform-side error `δ` displaces the platform bracket by `exp([ξ_b] δ)` relative to the
//! platform, so the platform is the chain's end times `exp(−[ξ_b] δ)`: the slot-5 elements carry
//! `−ξ_b`. Positive values are outward (radius), counter-clockwise about Z (angle), upward
//! (height), toward larger psi / zeta (elevation). Elements in one slot are applied in the order
//! of the table, which matters only at second order.
//!
//! This set is complete: per limb a chain of five revolute joints with the actuator locked has
//! `4·5 + 6 − 4 = 22` independent small geometric errors (Everhart's `4R + 6`, less the zeros of
//! the four passive joints, which the loop closure absorbs). The table has 23: `joint23.offset`
//! and `joint34.offset` are the same motion to every order (a translation along `w2` commutes
//! with joints 2–4), kept apart because they are two dimensions on two drawings. A rotation
//! about `w5` at the platform, or a translation along `w2` in slot 1 or 4, repeats a joint or one
//! of these and is left out.
//!
//! ## First order, worst case and normalisation
//!
//! To first order an element acts only through its twist: with the actuators locked,
//! `ΔX = [Δω; Δp] = Σ_j S_j δ_j`, `S = Jx⁻¹ Jq` for the twists (eq. 9,
//! [`crate::accuracy::error_model::twist_sensitivity`]); `Δp` is the displacement of the platform point at
//! O. The **first-order worst case** over the box `|δ_j| ≤ tol_j` is the zonotope support
//! `max |Σ_j ST_j δ_j|` ([`crate::accuracy::error_model::worst_case_norm`] of the columns `ST_j·tol_j`),
//! the same definition as the paper's ΔEmax (eq. 11) with each parameter at its own tolerance.
//! Every number reported here is **normalised like the index**: divided by `rp·Δθ̄`, with Δθ̄
//! the `angle` tolerance, so it compares directly with the paper's index. The paper's index
//! (`paper_index`) is this worst case over the four paper sources alone at Δθ̄; the
//! `linear_worst_case` of the full parameter set is larger whenever any other parameter has a
//! first-order effect on O.
//!
//! The **budget** ranks the parameters by their first-order effect on O at their tolerance,
//! `|ST_j|·tol_j/(rp·Δθ̄)`.
//!
//! ## Monte Carlo
//!
//! Each sample draws every parameter independently — uniform over `[−tol, tol]`, or normal with
//! `σ = tol/3` (untruncated: 99.73 % of draws inside the box), the usual process-capability
//! reading of a ± tolerance — re-closes the loops exactly ([`exact_displacement_slots`]) and
//! records `|Δp|/(rp·Δθ̄)`. Sample `k` uses its own ChaCha8 stream (`seed`, stream `k`), so the
//! results do not depend on the number of threads. Percentiles use the nearest-rank rule: the
//! p-th percentile of n values is the `⌈p·n/100⌉`-th smallest.

use crate::accuracy::error_model::{
    error_index, twist_sensitivity, worst_case_norm, worst_case_vertex, ErrorModelError,
    PaperSource,
};
use crate::accuracy::exact::{
    exact_displacement_from, exact_displacement_slots, ExactDisplacement, ExactError,
    NewtonOptions, SlotDisplacements,
};
use crate::kinematics::ik::{inverse_kinematics_at, Configuration, IkError};
use crate::model::mechanism::{limb_angle, Mechanism};
use crate::model::outcome::Status;
use crate::model::pose::Pose;
use crate::model::screw::Twist;
use crate::model::tolerances::{Tolerance, ToleranceClass};
use nalgebra::{DMatrix, Matrix3xX, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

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

    /// The paper source this parameter is, if it is one of the four (SPEC §4 table).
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

/// Why a pose cannot be analysed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ToleranceError {
    /// Inverse kinematics failed (unreachable or limb-singular).
    #[error(transparent)]
    Ik(#[from] IkError),
    /// `Jx` is singular: no first-order model.
    #[error(transparent)]
    Model(#[from] ErrorModelError),
}

impl ToleranceError {
    /// The status this error reports.
    pub fn status(&self) -> Status {
        match self {
            ToleranceError::Ik(IkError::LimbSingular { .. }) | ToleranceError::Model(_) => {
                Status::Singular
            }
            ToleranceError::Ik(_) => Status::Unreachable,
        }
    }
}

/// The loops could not be re-closed for a set of parameter errors, even by continuation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("the loops do not close near the nominal assembly (continuation reached {:.0} % of the errors; {last})", 100.0 * reached)]
pub struct ClosureError {
    /// Largest fraction of the errors for which the continuation still closed the loops.
    pub reached: f64,
    /// The last solver failure.
    pub last: ExactError,
}

/// Distribution of each parameter's error in the Monte Carlo.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Distribution {
    /// Uniform over `[−tol, tol]`.
    Uniform,
    /// Normal, mean 0, `σ = tol/3`, untruncated.
    Normal,
}

impl Distribution {
    /// `uniform` or `normal`.
    pub fn as_str(self) -> &'static str {
        match self {
            Distribution::Uniform => "uniform",
            Distribution::Normal => "normal",
        }
    }
}

/// Settings of a Monte Carlo run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MonteCarloOptions {
    /// Number of samples.
    pub samples: usize,
    /// Distribution of each parameter.
    pub distribution: Distribution,
    /// Seed; sample `k` uses ChaCha8 stream `k` of it.
    pub seed: u64,
}

/// Summary of the exact error of O over the samples, normalised by `rp·Δθ̄`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MonteCarlo {
    /// Samples drawn.
    pub samples: usize,
    /// Samples whose loops could not be re-closed (left out of the statistics).
    pub failed: usize,
    /// Largest `|Δp|`.
    pub max: f64,
    /// 99th percentile (nearest rank).
    pub p99: f64,
    /// 95th percentile (nearest rank).
    pub p95: f64,
    /// Mean.
    pub mean: f64,
    /// Root mean square.
    pub rms: f64,
    /// Largest `|Δp_exact − Δp_linear|` over the samples: the second-order remainder.
    pub max_remainder: f64,
}

/// One budget line: a parameter's first-order effect on O at its tolerance.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BudgetEntry {
    /// Full name, e.g. `limb1.joint12.angle`.
    pub parameter: String,
    /// Its tolerance class.
    pub class: ToleranceClass,
    /// Its tolerance (rad or length unit).
    pub tolerance: f64,
    /// `|ST_j|·tol_j/(rp·Δθ̄)`.
    pub effect: f64,
}

/// The full model at one pose: parameters, tolerances and first-order sensitivities.
#[derive(Debug, Clone)]
pub struct ToleranceModel {
    mech: Mechanism,
    cfg: Configuration,
    angle: f64,
    paper_index: f64,
    parameters: Vec<Parameter>,
    /// `S` (6×N): rows `[Δω; Δp]` per unit of each parameter.
    sensitivity: DMatrix<f64>,
}

/// Residual tolerance of the re-closure: `1e-14` times the mechanism's size (at least 1), a
/// few hundred roundoffs of the largest coordinate.
fn newton_options(mech: &Mechanism) -> NewtonOptions {
    let size = mech
        .rho_b()
        .max(mech.rho_p())
        .max(mech.l2() + mech.l3())
        .max(1.0);
    NewtonOptions {
        tolerance: 1e-14 * size,
        max_iterations: 30,
    }
}

impl ToleranceModel {
    /// Inverse kinematics at `pose`, the 69 parameters with their tolerances, and `S`.
    pub fn new(
        mech: &Mechanism,
        pose: &Pose,
        tolerance: &Tolerance,
    ) -> Result<Self, ToleranceError> {
        let cfg = inverse_kinematics_at(mech, pose)?;
        let parameters: Vec<Parameter> = (0..3)
            .flat_map(|limb| {
                let cfg = &cfg;
                ParameterKind::ALL.iter().map(move |&kind| Parameter {
                    limb,
                    kind,
                    twist: kind.twist(mech, cfg, limb),
                    tolerance: tolerance.class(kind.class(), mech.rp()),
                })
            })
            .collect();
        let twists: Vec<(usize, Twist)> = parameters.iter().map(|p| (p.limb, p.twist)).collect();
        let sensitivity = twist_sensitivity(&cfg, &twists)?;
        let paper_index = error_index(mech, &cfg)?.total;
        Ok(Self {
            mech: *mech,
            cfg,
            angle: tolerance.angle,
            paper_index,
            parameters,
            sensitivity,
        })
    }

    /// The parameters, limb-major in [`ParameterKind::ALL`] order.
    pub fn parameters(&self) -> &[Parameter] {
        &self.parameters
    }

    /// The nominal configuration.
    pub fn configuration(&self) -> &Configuration {
        &self.cfg
    }

    /// `S` (6×N): column j is `[Δω; Δp]` per unit error of parameter j, to first order.
    pub fn sensitivity(&self) -> &DMatrix<f64> {
        &self.sensitivity
    }

    /// The normaliser `rp·Δθ̄` (length unit).
    pub fn scale(&self) -> f64 {
        self.mech.rp() * self.angle
    }

    /// Rows 4–6 of `S` for the parameters `keep` selects, each column times its tolerance.
    fn scaled_position_rows(&self, keep: impl Fn(&Parameter) -> bool) -> Matrix3xX<f64> {
        let cols: Vec<Vector3<f64>> = self
            .parameters
            .iter()
            .enumerate()
            .filter(|(_, p)| keep(p))
            .map(|(j, p)| self.sensitivity.fixed_view::<3, 1>(3, j) * p.tolerance)
            .collect();
        Matrix3xX::from_columns(&cols)
    }

    /// First-order worst case of `|Δp|` over the box of the parameters `keep` selects, normalised.
    pub fn linear_worst_case_of(&self, keep: impl Fn(&Parameter) -> bool) -> f64 {
        worst_case_norm(&self.scaled_position_rows(keep)) / self.scale()
    }

    /// First-order worst case of `|Δp|` over the whole tolerance box, normalised by `rp·Δθ̄`.
    pub fn linear_worst_case(&self) -> f64 {
        self.linear_worst_case_of(|_| true)
    }

    /// The paper's index `ΔEmax/(rp·Δθ̄)` at this pose ([`crate::accuracy::error_model::error_index`]):
    /// the four paper sources at Δθ̄.
    pub fn paper_index(&self) -> f64 {
        self.paper_index
    }

    /// The parameter errors of the first-order worst case: `δ_j = ±tol_j` at the box vertex
    /// where the linear `|Δp|` is largest (the opposite vertex is as bad to first order).
    pub fn worst_case_errors(&self) -> Vec<f64> {
        self.worst_case_errors_of(|_| true)
    }

    /// [`Self::worst_case_errors`] over the parameters `keep` selects, the others at 0.
    pub fn worst_case_errors_of(&self, keep: impl Fn(&Parameter) -> bool) -> Vec<f64> {
        let mut signs = worst_case_vertex(&self.scaled_position_rows(&keep)).into_iter();
        self.parameters
            .iter()
            .map(|p| {
                if keep(p) {
                    signs.next().unwrap_or(0.0) * p.tolerance
                } else {
                    0.0
                }
            })
            .collect()
    }

    /// The exact `|Δp|/(rp·Δθ̄)` at the first-order worst case of the parameters `keep`
    /// selects: the larger of the two opposite vertices (the first-order error is the same at
    /// both, the second-order part adds at one and subtracts at the other).
    pub fn exact_worst_case_of(
        &self,
        keep: impl Fn(&Parameter) -> bool,
    ) -> Result<f64, ClosureError> {
        let plus = self.worst_case_errors_of(keep);
        let minus: Vec<f64> = plus.iter().map(|v| -v).collect();
        let a = self.exact(&plus)?.center_displacement.norm();
        let b = self.exact(&minus)?.center_displacement.norm();
        Ok(a.max(b) / self.scale())
    }

    /// First-order displacement `S δ` for errors `values[j]` of the parameters: `[Δω; Δp]`
    /// (rad, length unit).
    pub fn linear(&self, values: &[f64]) -> Twist {
        let x = &self.sensitivity * nalgebra::DVector::from_column_slice(values);
        Twist::new(
            Vector3::new(x[0], x[1], x[2]),
            Vector3::new(x[3], x[4], x[5]),
        )
    }

    /// The exact platform displacement for errors `values[j]` of the parameters (rad or length
    /// unit; `values.len()` must equal the number of parameters), on the assembly branch of the
    /// nominal configuration. Newton starts from the nominal configuration; if it does not
    /// converge (large errors), the errors are grown from 0 in 8, then 64 equal steps, each
    /// solve started from the previous one (continuation). When that fails too the branch ends
    /// (a fold: the mechanism cannot be assembled with these errors near its nominal
    /// configuration), and the error says how far along the continuation got.
    pub fn exact(&self, values: &[f64]) -> Result<ExactDisplacement, ClosureError> {
        assert_eq!(
            values.len(),
            self.parameters.len(),
            "one value per parameter"
        );
        let opts = newton_options(&self.mech);
        let slots = |scale: f64| {
            let mut slots = SlotDisplacements::default();
            for (p, v) in self.parameters.iter().zip(values) {
                slots.push(p.limb, p.kind.slot(), &p.twist, scale * v);
            }
            slots
        };
        let mut result = exact_displacement_slots(&self.cfg, &slots(1.0), &opts);
        let mut reached = 0.0f64;
        for steps in [8u32, 64] {
            if result.is_ok() {
                break;
            }
            let mut at: Option<ExactDisplacement> = None;
            for k in 1..=steps {
                let scale = f64::from(k) / f64::from(steps);
                result = exact_displacement_from(&self.cfg, &slots(scale), at.as_ref(), &opts);
                match &result {
                    Ok(d) => at = Some(*d),
                    Err(_) => {
                        reached = reached.max(f64::from(k - 1) / f64::from(steps));
                        break;
                    }
                }
            }
        }
        result.map_err(|last| ClosureError { reached, last })
    }

    /// The budget: every parameter's first-order effect on O at its tolerance,
    /// `|ST_j|·tol_j/(rp·Δθ̄)`, largest first (ties in parameter order).
    pub fn budget(&self) -> Vec<BudgetEntry> {
        let mut out: Vec<BudgetEntry> = self
            .parameters
            .iter()
            .enumerate()
            .map(|(j, p)| BudgetEntry {
                parameter: p.name(),
                class: p.kind.class(),
                tolerance: p.tolerance,
                effect: self.sensitivity.fixed_view::<3, 1>(3, j).norm() * p.tolerance
                    / self.scale(),
            })
            .collect();
        out.sort_by(|a, b| b.effect.total_cmp(&a.effect));
        out
    }

    /// Exact and first-order `|Δp|/(rp·Δθ̄)` of sample `k`, `None` if its loops do not close.
    fn sample(&self, opts: &MonteCarloOptions, k: usize, values: &mut [f64]) -> Option<(f64, f64)> {
        let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
        rng.set_stream(k as u64);
        for (v, p) in values.iter_mut().zip(&self.parameters) {
            *v = p.tolerance
                * match opts.distribution {
                    Distribution::Uniform => rng.gen_range(-1.0..=1.0),
                    Distribution::Normal => rng.sample::<f64, _>(rand_distr::StandardNormal) / 3.0,
                };
        }
        let exact = self.exact(values).ok()?.center_displacement;
        let linear = self.linear_center(values);
        Some((
            exact.norm() / self.scale(),
            (exact - linear).norm() / self.scale(),
        ))
    }

    /// `ST δ` without allocation.
    fn linear_center(&self, values: &[f64]) -> Vector3<f64> {
        let mut x = Vector3::zeros();
        for (j, v) in values.iter().enumerate() {
            x += self.sensitivity.fixed_view::<3, 1>(3, j) * *v;
        }
        x
    }

    /// Monte Carlo of the exact error of O, in parallel on the current rayon pool; the same
    /// digits for any number of threads. `None` when no sample closes (or `samples` is 0).
    pub fn monte_carlo(&self, opts: &MonteCarloOptions) -> Option<MonteCarlo> {
        let n = self.parameters.len();
        let results: Vec<Option<(f64, f64)>> = (0..opts.samples)
            .into_par_iter()
            .map_init(|| vec![0.0; n], |buf, k| self.sample(opts, k, buf))
            .collect();
        summarise(&results)
    }
}

/// Statistics of the samples that closed, in sample order (so independent of threads).
fn summarise(results: &[Option<(f64, f64)>]) -> Option<MonteCarlo> {
    let mut values: Vec<f64> = results.iter().flatten().map(|r| r.0).collect();
    if values.is_empty() {
        return None;
    }
    let n = values.len();
    let mean = values.iter().sum::<f64>() / n as f64;
    let rms = (values.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
    let max_remainder = results.iter().flatten().map(|r| r.1).fold(0.0, f64::max);
    values.sort_by(f64::total_cmp);
    Some(MonteCarlo {
        samples: results.len(),
        failed: results.len() - n,
        max: values[n - 1],
        p99: nearest_rank(&values, 99.0),
        p95: nearest_rank(&values, 95.0),
        mean,
        rms,
        max_remainder,
    })
}

/// The p-th percentile of sorted values by the nearest-rank rule: the `⌈p·n/100⌉`-th smallest.
pub fn nearest_rank(sorted: &[f64], p: f64) -> f64 {
    let n = sorted.len();
    let rank = ((p / 100.0) * n as f64).ceil() as usize;
    sorted[rank.clamp(1, n) - 1]
}

/// Everything `uru3 tolerance` reports for one pose; numbers that cannot be computed are `None`
/// with a status and a reason, never NaN. All errors of O normalised by `rp·Δθ̄`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ToleranceReport {
    /// The pose (rad).
    pub pose: Pose,
    /// ok / unreachable / singular.
    pub status: Status,
    /// Why a number is missing, on one line.
    pub reason: Option<String>,
    /// Number of parameters of the full model (69).
    pub parameters: usize,
    /// The paper's index: first-order worst case of the four paper sources at Δθ̄.
    pub paper_index: Option<f64>,
    /// First-order worst case over the box of all parameters.
    pub linear_worst_case: Option<f64>,
    /// `paper_index / linear_worst_case`: how much of the full worst case the paper's four
    /// sources make.
    pub paper_share: Option<f64>,
    /// Exact `|Δp|` at the parameter errors of the first-order worst case (the larger of the two
    /// opposite vertices).
    pub exact_worst_case: Option<f64>,
    /// `exact_worst_case / linear_worst_case`.
    pub exact_over_linear: Option<f64>,
    /// The same ratio for the four paper sources alone (their exact worst case over
    /// `paper_index`).
    pub paper_exact_over_linear: Option<f64>,
    /// Monte Carlo samples drawn.
    pub mc_samples: usize,
    /// Samples whose loops did not close (left out of the statistics).
    pub mc_failed: Option<usize>,
    /// Largest exact `|Δp|` over the samples.
    pub mc_max: Option<f64>,
    /// Its 99th percentile (nearest rank).
    pub mc_p99: Option<f64>,
    /// Its 95th percentile (nearest rank).
    pub mc_p95: Option<f64>,
    /// Its mean.
    pub mc_mean: Option<f64>,
    /// Its root mean square.
    pub mc_rms: Option<f64>,
    /// Largest `|Δp_exact − Δp_linear|` over the samples.
    pub mc_max_remainder: Option<f64>,
    /// Distribution of the samples.
    pub distribution: Distribution,
    /// Seed of the samples.
    pub seed: u64,
    /// First-order worst case of each tolerance class alone.
    pub by_class: Option<Vec<ClassWorstCase>>,
    /// Every parameter's first-order effect on O at its tolerance, largest first.
    pub budget: Option<Vec<BudgetEntry>>,
}

/// The first-order worst case with only one class's parameters present.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ClassWorstCase {
    /// The class.
    pub class: ToleranceClass,
    /// Its tolerance (rad or length unit).
    pub tolerance: f64,
    /// Worst case over its box, normalised by `rp·Δθ̄`.
    pub linear_worst_case: f64,
}

/// Analyse one pose: first-order worst case, exact error at its vertex, Monte Carlo, budget.
pub fn analyse_pose(
    mech: &Mechanism,
    tolerance: &Tolerance,
    pose: &Pose,
    opts: &MonteCarloOptions,
) -> ToleranceReport {
    let mut out = ToleranceReport {
        pose: *pose,
        status: Status::Ok,
        reason: None,
        parameters: 3 * ParameterKind::ALL.len(),
        paper_index: None,
        linear_worst_case: None,
        paper_share: None,
        exact_worst_case: None,
        exact_over_linear: None,
        paper_exact_over_linear: None,
        mc_samples: opts.samples,
        mc_failed: None,
        mc_max: None,
        mc_p99: None,
        mc_p95: None,
        mc_mean: None,
        mc_rms: None,
        mc_max_remainder: None,
        distribution: opts.distribution,
        seed: opts.seed,
        by_class: None,
        budget: None,
    };
    let model = match ToleranceModel::new(mech, pose, tolerance) {
        Ok(m) => m,
        Err(e) => {
            out.status = e.status();
            out.reason = Some(e.to_string());
            return out;
        }
    };
    let linear = model.linear_worst_case();
    let paper = model.paper_index();
    out.paper_index = Some(paper);
    out.linear_worst_case = Some(linear);
    out.paper_share = (linear > 0.0).then(|| paper / linear);
    out.by_class = Some(
        ToleranceClass::ALL
            .iter()
            .map(|&class| ClassWorstCase {
                class,
                tolerance: tolerance.class(class, mech.rp()),
                linear_worst_case: model.linear_worst_case_of(|p| p.kind.class() == class),
            })
            .collect(),
    );
    out.budget = Some(model.budget());
    let mut reasons = Vec::new();
    match model.exact_worst_case_of(|_| true) {
        Ok(e) => {
            out.exact_worst_case = Some(e);
            out.exact_over_linear = (linear > 0.0).then(|| e / linear);
        }
        Err(e) => reasons.push(format!("exact re-closure at the worst-case errors: {e}")),
    }
    match model.exact_worst_case_of(|p| p.kind.paper_source().is_some()) {
        Ok(e) => out.paper_exact_over_linear = (paper > 0.0).then(|| e / paper),
        Err(e) => reasons.push(format!(
            "exact re-closure at the paper sources' worst-case errors: {e}"
        )),
    }
    match model.monte_carlo(opts) {
        Some(mc) => {
            out.mc_failed = Some(mc.failed);
            out.mc_max = Some(mc.max);
            out.mc_p99 = Some(mc.p99);
            out.mc_p95 = Some(mc.p95);
            out.mc_mean = Some(mc.mean);
            out.mc_rms = Some(mc.rms);
            out.mc_max_remainder = Some(mc.max_remainder);
        }
        None => reasons.push(format!(
            "no Monte Carlo sample of {} re-closed its loops",
            opts.samples
        )),
    }
    if !reasons.is_empty() {
        out.reason = Some(reasons.join("; "));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accuracy::error_model::{error_index, limb_wrenches};
    use crate::kinematics::singularity::constraint_matrix_of;
    use crate::model::mechanism::Elbow;
    use crate::test_support::{arb_regular_case, reference_mechanism};
    use approx::assert_relative_eq;
    use nalgebra::{Rotation3, Unit};
    use proptest::prelude::*;

    /// The SPEC §6 reference poses with their elbows.
    fn reference_cases() -> [(Mechanism, Pose); 3] {
        [
            (
                reference_mechanism([Elbow::Plus; 3]),
                Pose::new(0.3, 0.5, 0.9),
            ),
            (
                reference_mechanism([Elbow::Minus; 3]),
                Pose::new(2.0, 1.1, -0.4),
            ),
            (
                reference_mechanism([Elbow::Plus; 3]),
                Pose::new(4.5, 0.05, 1.2),
            ),
        ]
    }

    fn model(m: &Mechanism, pose: &Pose, angle: f64) -> ToleranceModel {
        ToleranceModel::new(m, pose, &Tolerance::with_angle(angle)).unwrap()
    }

    fn unit(j: usize, n: usize, h: f64) -> Vec<f64> {
        let mut v = vec![0.0; n];
        v[j] = h;
        v
    }

    /// First-order sensitivities (`Jx⁻¹ Jq` of the twists) against central differences of the
    /// exact re-closure, every parameter, rotation and position rows.
    fn check_against_finite_differences(m: &Mechanism, pose: &Pose) {
        let tm = model(m, pose, 1e-4);
        let n = tm.parameters().len();
        let scale = (0..n)
            .map(|j| tm.sensitivity().column(j).norm())
            .fold(0.0, f64::max);
        for (j, p) in tm.parameters().iter().enumerate() {
            let h = if p.kind.class().is_length() {
                1e-5 * m.rp()
            } else {
                1e-5
            };
            let plus = tm.exact(&unit(j, n, h)).unwrap();
            let minus = tm.exact(&unit(j, n, -h)).unwrap();
            let fd_w = (plus.rotation_vector - minus.rotation_vector) / (2.0 * h);
            let fd_p = (plus.center_displacement - minus.center_displacement) / (2.0 * h);
            let s = tm.sensitivity().column(j);
            let fd = nalgebra::Vector6::new(fd_w.x, fd_w.y, fd_w.z, fd_p.x, fd_p.y, fd_p.z);
            let err = (fd - s).norm();
            assert!(
                err <= 1e-6 * s.norm() || (s.norm() < 1e-12 * scale && fd.norm() < 1e-9 * scale),
                "{}: S = {:?}, differences {:?}",
                p.name(),
                s.as_slice(),
                fd.as_slice()
            );
        }
    }

    #[test]
    fn sensitivities_match_central_differences_of_the_exact_solver() {
        for (m, pose) in reference_cases() {
            check_against_finite_differences(&m, &pose);
        }
    }

    proptest! {
        #![proptest_config(crate::test_support::proptest_config(12))]
        #[test]
        fn sensitivities_match_finite_differences_on_random_designs((m, pose) in arb_regular_case()) {
            check_against_finite_differences(&m, &pose);
        }

        /// The four paper sources, as a subset of the full model at Δθ̄, are the paper's index
        /// (closed form of `error_index`), in total and per source.
        #[test]
        fn paper_subset_reproduces_the_paper_index((m, pose) in arb_regular_case(), angle in 1e-6f64..1e-2) {
            let tm = model(&m, &pose, angle);
            let cfg = tm.configuration();
            let want = error_index(&m, cfg).unwrap();
            let subset = tm.linear_worst_case_of(|p| p.kind.paper_source().is_some());
            prop_assert!((subset - want.total).abs() <= 1e-9 * want.total, "{} vs {}", subset, want.total);
            prop_assert!((tm.paper_index() - want.total).abs() <= 1e-12 * want.total);
            for (s, source) in PaperSource::ALL.iter().enumerate() {
                let one = tm.linear_worst_case_of(|p| p.kind.paper_source() == Some(*source));
                prop_assert!((one - want.per_source[s]).abs() <= 1e-9 * want.per_source[s]);
            }
        }

        /// Only the constraint rows reach O (SPEC §4): `Q^T Δx = g`, `g_i = Σ_j k_ij δ_j` with
        /// `k_ij = F_i ∘ ξ_j`. So the full worst case is the closed form over the 8 sign patterns
        /// of g with `K_i = Σ_j |k_ij| tol_j`: an independent route to `linear_worst_case`.
        #[test]
        fn full_worst_case_equals_the_constraint_row_closed_form((m, pose) in arb_regular_case()) {
            let tm = model(&m, &pose, 1e-4);
            let cfg = tm.configuration();
            let mut k = [0.0f64; 3];
            for p in tm.parameters() {
                k[p.limb] += limb_wrenches(cfg, p.limb).constraint.reciprocal(&p.twist).abs() * p.tolerance;
            }
            let q_inv_t = constraint_matrix_of(&cfg.limbs.map(|l| l.w2)).transpose().try_inverse().unwrap();
            let mut best = 0.0f64;
            for bits in 0..8 {
                let s = Vector3::from_fn(|i, _| if bits >> i & 1 == 1 { -k[i] } else { k[i] });
                best = best.max((q_inv_t * s).norm());
            }
            let closed = best / tm.scale();
            let lin = tm.linear_worst_case();
            prop_assert!((lin - closed).abs() <= 1e-9 * closed, "{} vs {}", lin, closed);
            // The vertex of the worst case reaches it.
            let at = tm.linear(&tm.worst_case_errors()).linear.norm() / tm.scale();
            prop_assert!((at - lin).abs() <= 1e-9 * lin);
        }
    }

    /// Rotation of `v` by the rotation part of `exp([ξ] δ)`, and where it takes point `x`.
    fn moved(
        t: &Twist,
        delta: f64,
        v: &Vector3<f64>,
        x: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let (r, p) = t.exp(delta);
        (r * v, r * x + p)
    }

    /// Each placement and axis parameter moves the joint it names the way its name says,
    /// against the SPEC §1 formulas for the changed constant.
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

    /// Monte Carlo at Δθ̄ = 1e-4 (every class at its default): its maximum stays under the
    /// first-order worst case + 1 %, and exact over linear at the worst-case vertex is within 1 %
    /// of 1, at the three reference poses, for both distributions.
    #[test]
    fn monte_carlo_within_the_linear_worst_case_at_1e_4() {
        for (m, pose) in reference_cases() {
            let tm = model(&m, &pose, 1e-4);
            let lin = tm.linear_worst_case();
            let exact = tm.exact_worst_case_of(|_| true).unwrap();
            assert!(
                (exact / lin - 1.0).abs() < 0.01,
                "exact/linear {}",
                exact / lin
            );
            for distribution in [Distribution::Uniform, Distribution::Normal] {
                let mc = tm
                    .monte_carlo(&MonteCarloOptions {
                        samples: 2000,
                        distribution,
                        seed: 7,
                    })
                    .unwrap();
                assert_eq!(mc.failed, 0);
                assert!(mc.max <= 1.01 * lin, "{} > {}", mc.max, lin);
                assert!(mc.p95 <= mc.p99 && mc.p99 <= mc.max && mc.mean <= mc.rms);
                // The remainder is second order: tiny against the error itself.
                assert!(mc.max_remainder < 1e-2 * mc.max, "{mc:?}");
            }
        }
    }

    /// The paper sources of the full model sit where `exact::paper_error_elements` puts them:
    /// at the paper's worst-case vertex and Δθ̄ = 1e-2 (well into the nonlinear range, where the
    /// place of an element in the chain matters) both routes give the same exact error.
    #[test]
    fn paper_sources_re_close_like_the_paper_error_elements() {
        for (m, pose) in reference_cases() {
            let tm = model(&m, &pose, 1e-2);
            let paper = |p: &Parameter| p.kind.paper_source().is_some();
            let ours = tm.exact_worst_case_of(paper).unwrap();
            let values = tm.worst_case_errors_of(paper);
            let mut best = 0.0f64;
            for sign in [1.0, -1.0] {
                let mut angles = [[0.0; 3]; 4];
                for (p, v) in tm.parameters().iter().zip(&values) {
                    if let Some(s) = p.kind.paper_source() {
                        angles[s.number() - 1][p.limb] = sign * v;
                    }
                }
                let cfg = tm.configuration();
                let elements = crate::accuracy::exact::paper_error_elements(cfg, &angles);
                let d = crate::accuracy::exact::exact_displacement(
                    cfg,
                    &elements,
                    &NewtonOptions::default(),
                )
                .unwrap();
                best = best.max(d.center_displacement.norm() / tm.scale());
            }
            assert_relative_eq!(ours, best, max_relative = 1e-10);
            // And the nonlinearity is visible there: more than 0.1 % off the linear index.
            assert!((ours / tm.paper_index() - 1.0).abs() > 1e-3);
        }
    }

    /// Same digits on one and on two threads (each sample has its own RNG stream).
    #[test]
    fn monte_carlo_is_identical_for_one_and_two_threads() {
        let (m, pose) = reference_cases()[0];
        let tm = model(&m, &pose, 1e-3);
        let opts = MonteCarloOptions {
            samples: 3000,
            distribution: Distribution::Normal,
            seed: 11,
        };
        let run = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| tm.monte_carlo(&opts).unwrap())
        };
        let (one, two) = (run(1), run(2));
        assert_eq!(one, two);
        // And a different seed gives different samples.
        let other = tm
            .monte_carlo(&MonteCarloOptions { seed: 12, ..opts })
            .unwrap();
        assert_ne!(one.max, other.max);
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

    #[test]
    fn budget_is_ranked_and_matches_the_columns() {
        let (m, pose) = reference_cases()[1];
        let tm = model(&m, &pose, 1e-4);
        let budget = tm.budget();
        assert_eq!(budget.len(), 69);
        assert!(budget.windows(2).all(|w| w[0].effect >= w[1].effect));
        // Each effect is that parameter's own first-order worst case.
        for b in &budget[..5] {
            let own = tm.linear_worst_case_of(|p| p.name() == b.parameter);
            assert_relative_eq!(own, b.effect, epsilon = 1e-12);
        }
        // The whole box is at least its largest entry and at most their sum.
        let lin = tm.linear_worst_case();
        assert!(lin >= budget[0].effect);
        assert!(lin <= budget.iter().map(|b| b.effect).sum::<f64>());
    }

    #[test]
    fn singular_and_unreachable_poses_are_named() {
        let m = reference_mechanism([Elbow::Plus; 3]);
        let opts = MonteCarloOptions {
            samples: 10,
            distribution: Distribution::Uniform,
            seed: 1,
        };
        let r = analyse_pose(
            &m,
            &Tolerance::with_angle(1e-4),
            &Pose::new(0.0, 0.0, 0.0),
            &opts,
        );
        assert_eq!(r.status, Status::Singular);
        assert!(r.linear_worst_case.is_none() && r.mc_max.is_none() && r.budget.is_none());
        assert!(r.reason.unwrap().contains("det Q"));
        let short = Mechanism::try_new(1.0, 0.8, 0.96, 0.1, 0.3, 0.3, [Elbow::Plus; 3]).unwrap();
        let r = analyse_pose(
            &short,
            &Tolerance::with_angle(1e-4),
            &Pose::new(0.3, 0.5, 0.9),
            &opts,
        );
        assert_eq!(r.status, Status::Unreachable);
        let json = serde_json::to_string(&r).unwrap();
        assert!(
            json.contains("\"status\":\"unreachable\"") && !json.contains("NaN"),
            "{json}"
        );
    }

    /// Past the small-error range the loops may not close near the nominal assembly: at pose 2
    /// with every parameter at 1e-2 the worst-case vertex is beyond the branch's fold. That is
    /// reported by name with how far the continuation got, the rest of the analysis stands.
    #[test]
    fn loops_that_do_not_close_are_reported_with_the_fraction_reached() {
        let (m, pose) = reference_cases()[1];
        let tol = Tolerance::with_angle(1e-2);
        let tm = ToleranceModel::new(&m, &pose, &tol).unwrap();
        let err = tm.exact_worst_case_of(|_| true).unwrap_err();
        assert!(err.reached > 0.5 && err.reached < 1.0, "{err}");
        // The continuation's last good fraction does close.
        let at: Vec<f64> = tm
            .worst_case_errors()
            .iter()
            .map(|v| v * err.reached)
            .collect();
        let minus: Vec<f64> = at.iter().map(|v| -v).collect();
        assert!(tm.exact(&at).is_ok() || tm.exact(&minus).is_ok());
        let opts = MonteCarloOptions {
            samples: 50,
            distribution: Distribution::Uniform,
            seed: 1,
        };
        let r = analyse_pose(&m, &tol, &pose, &opts);
        assert_eq!(r.status, Status::Ok);
        assert!(
            r.exact_over_linear.is_none() && r.mc_max.is_some() && r.linear_worst_case.is_some()
        );
        assert!(r
            .reason
            .unwrap()
            .contains("do not close near the nominal assembly"));
    }

    #[test]
    fn nearest_rank_percentiles() {
        let v: Vec<f64> = (1..=200).map(f64::from).collect();
        assert_eq!(nearest_rank(&v, 99.0), 198.0);
        assert_eq!(nearest_rank(&v, 95.0), 190.0);
        assert_eq!(nearest_rank(&v, 100.0), 200.0);
        assert_eq!(nearest_rank(&[3.0], 95.0), 3.0);
    }
}
