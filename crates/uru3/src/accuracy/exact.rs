//! Exact (nonlinear) check of the error model: perturb the geometry, re-close the three loops
//! with the actuators locked, and measure where the platform goes (CONVENTIONS §4, last paragraph).
//!
//! Each limb is a serial chain written as a product of exponentials about its nominal pose
//! (Modern Robotics ch. 4): with `ξ_k` the unit twists of its elements at the nominal
//! configuration (about O, axes of B), the platform's displacement from its nominal pose is
//! `g = Π_k exp(ξ_k θ_k)`, the product taken from the base to the platform. The elements of limb
//! i are joint 1 (locked at 0), the passive joints 2–5 (unknown), and any number of error
//! elements inserted in the **slots** between them: slot s lies between joint s and joint s + 1
//! (slot 0 before joint 1, slot 5 after joint 5). An error element is a virtual joint, revolute
//! or prismatic, displaced by a fixed amount. The paper's source m sits in slot m.
//!
//! Unknowns: the platform displacement `g ∈ SE(3)` and the twelve passive joint displacements.
//! Equations: `log(g_i(θ_i) g⁻¹) = 0` for the three limbs (18 equations). Newton on the group:
//! `g ← exp(δ) g`, `θ ← θ + δθ`, from `J_i δθ_i − δ = −r_i` with `J_i` the limb's space Jacobian.

use crate::accuracy::error_model::limb_joint_twists;
use crate::kinematics::ik::Configuration;
use crate::model::screw::{Transform, Twist};
use nalgebra::{SMatrix, SVector, Vector3, Vector6};

/// One fixed error element in a limb's chain: a unit twist (revolute `[u; p × u]` or prismatic
/// `[0; u]`) at the nominal configuration, displaced by `value` (rad or length).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorElement {
    /// Limb, 0-based.
    pub limb: usize,
    /// Slot 0..=5: between joint `slot` and joint `slot + 1` (see the module docs).
    pub slot: usize,
    /// Unit twist at the nominal configuration, about O.
    pub twist: Twist,
    /// Displacement along the twist (rad for revolute, length for prismatic).
    pub value: f64,
}

/// Settings of the Newton iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonOptions {
    /// Stop when the largest residual component is below this (rad and length units).
    pub tolerance: f64,
    /// Give up after this many iterations.
    pub max_iterations: usize,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        Self {
            tolerance: 1e-15,
            max_iterations: 50,
        }
    }
}

/// Why the loops could not be re-closed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExactError {
    /// Newton did not reach the tolerance.
    #[error(
        "loop closure did not converge: residual {residual:.3e} after {iterations} iterations"
    )]
    NotConverged {
        /// Iterations done.
        iterations: usize,
        /// Largest residual component at the end.
        residual: f64,
    },
    /// The 18×18 Newton matrix is singular (the nominal pose is a singular configuration).
    #[error("loop-closure Jacobian is singular at iteration {iteration}")]
    Singular {
        /// Iteration at which the solve failed.
        iteration: usize,
    },
    /// An error element names a limb or slot that does not exist.
    #[error(
        "error element {index}: limb {limb} / slot {slot} does not exist (limbs 0..3, slots 0..=5)"
    )]
    BadElement {
        /// Position in the list.
        index: usize,
        /// The limb given.
        limb: usize,
        /// The slot given.
        slot: usize,
    },
}

/// The exact platform displacement from the nominal pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExactDisplacement {
    /// Displacement `g` of the platform (base axes, about O).
    pub transform: Transform,
    /// `Δω`: rotation vector of `g` (rad).
    pub rotation_vector: Vector3<f64>,
    /// `Δp`: displacement of the platform point at O — the exact uncompensatable error.
    pub center_displacement: Vector3<f64>,
    /// Passive joint displacements `θ2..θ5` of each limb (rad).
    pub passive: [[f64; 4]; 3],
    /// Newton iterations used.
    pub iterations: usize,
    /// Largest residual component at the end.
    pub residual: f64,
}

/// The fixed displacements of every slot of every limb: `slots[i][s]` is the product, in the
/// order the elements were added, of `exp([ξ] value)` of limb i's error elements in slot s (see
/// the module docs). Built once per set of errors, so the Newton iteration only evaluates the
/// twelve passive joints.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlotDisplacements {
    /// `slots[limb][slot]`, limbs 0..3, slots 0..=5.
    pub slots: [[Transform; 6]; 3],
}

impl Default for SlotDisplacements {
    fn default() -> Self {
        Self {
            slots: [[Transform::identity(); 6]; 3],
        }
    }
}

impl SlotDisplacements {
    /// Append an element to limb `limb`'s slot `slot` (after the ones already there): the slot's
    /// displacement becomes `slot · exp([ξ] value)`. `limb < 3` and `slot <= 5` (panics
    /// otherwise; [`SlotDisplacements::from_elements`] checks its input).
    pub fn push(&mut self, limb: usize, slot: usize, twist: &Twist, value: f64) {
        let s = &mut self.slots[limb][slot];
        *s = s.compose(&Transform::exp(twist, value));
    }

    /// The slots of a list of error elements, each slot's elements in list order.
    pub fn from_elements(errors: &[ErrorElement]) -> Result<Self, ExactError> {
        let mut out = Self::default();
        for (index, e) in errors.iter().enumerate() {
            if e.limb > 2 || e.slot > 5 {
                return Err(ExactError::BadElement {
                    index,
                    limb: e.limb,
                    slot: e.slot,
                });
            }
            out.push(e.limb, e.slot, &e.twist, e.value);
        }
        Ok(out)
    }
}

/// Re-close the loops with joint 1 of every limb locked at its nominal angle and the error
/// elements displaced, and return where the platform goes.
///
/// ```
/// use uru3::{accuracy::exact::*, accuracy::error_model::*, kinematics::ik::inverse_kinematics_at, model::mechanism::*, model::pose::Pose};
/// let m = Mechanism::try_new(1.0, 0.8, 0.96, 0.1, 1.2, 1.3, [Elbow::Plus; 3]).unwrap();
/// let cfg = inverse_kinematics_at(&m, &Pose::new(0.3, 0.5, 0.9)).unwrap();
/// // Source 1 of limb 1 off by 1e-6 rad: the exact motion of O matches eq. 10 to first order.
/// let vj = PaperSource::BaseUJoint.virtual_joint(0, &cfg.limbs[0]);
/// let err = [ErrorElement { limb: 0, slot: 1, twist: vj.twist(), value: 1e-6 }];
/// let exact = exact_displacement(&cfg, &err, &NewtonOptions::default()).unwrap();
/// let linear = linear_displacement(&cfg, &[vj], &[1e-6]).unwrap();
/// assert!((exact.center_displacement - linear.linear).norm() < 1e-6 * linear.linear.norm());
/// ```
pub fn exact_displacement(
    cfg: &Configuration,
    errors: &[ErrorElement],
    opts: &NewtonOptions,
) -> Result<ExactDisplacement, ExactError> {
    exact_displacement_slots(cfg, &SlotDisplacements::from_elements(errors)?, opts)
}

/// [`exact_displacement`] for errors already gathered per slot. Newton starts from the nominal
/// configuration (`g = I`, every passive displacement 0) and allocates nothing.
pub fn exact_displacement_slots(
    cfg: &Configuration,
    errors: &SlotDisplacements,
    opts: &NewtonOptions,
) -> Result<ExactDisplacement, ExactError> {
    exact_displacement_from(cfg, errors, None, opts)
}

/// [`exact_displacement_slots`] started from a nearby solution `start` (its platform
/// displacement and passive joints) instead of the nominal configuration: the step of a
/// continuation that follows one assembly branch as the errors grow.
pub fn exact_displacement_from(
    cfg: &Configuration,
    errors: &SlotDisplacements,
    start: Option<&ExactDisplacement>,
    opts: &NewtonOptions,
) -> Result<ExactDisplacement, ExactError> {
    let joints: [[Twist; 5]; 3] = [0, 1, 2].map(|i| limb_joint_twists(cfg, i));
    let (mut g, mut theta) = match start {
        Some(s) => (s.transform, s.passive),
        None => (Transform::identity(), [[0.0f64; 4]; 3]),
    };
    let mut residual = f64::INFINITY;
    for iteration in 0..=opts.max_iterations {
        let system = assemble(&joints, errors, &g, &theta);
        residual = system.residual.amax();
        if residual <= opts.tolerance {
            return Ok(ExactDisplacement {
                transform: g,
                rotation_vector: g.log().angular,
                center_displacement: g.translation,
                passive: theta,
                iterations: iteration,
                residual,
            });
        }
        if iteration == opts.max_iterations {
            break;
        }
        let step = system
            .matrix
            .lu()
            .solve(&(-system.residual))
            .ok_or(ExactError::Singular { iteration })?;
        let delta = Twist::from_vector(&step.fixed_rows::<6>(0).into_owned());
        g = Transform::exp(&delta, 1.0).compose(&g);
        for (i, th) in theta.iter_mut().enumerate() {
            for (k, t) in th.iter_mut().enumerate() {
                *t += step[6 + 4 * i + k];
            }
        }
    }
    Err(ExactError::NotConverged {
        iterations: opts.max_iterations,
        residual,
    })
}

/// The closure equations at `(g, θ)`: the residuals `r_i = log(g_i(θ_i) g⁻¹)` (rows `6i..6i+6`),
/// their 18×18 derivative in the unknowns `[δg; δθ]` (`δg` a twist about O, `g ← exp(δg) g`;
/// columns `6 + 4i + k` for joint `k + 2` of limb i: the space-Jacobian column `Ad_prefix ξ`)
/// and, per limb, the chain's product in front of each slot (`prefix[i][s]`, slot 0 at the
/// identity). Exact derivative only where the residual vanishes (the log's Jacobian is the
/// identity there), which is where Newton ends and where [`closure_linearisation`] uses it.
struct ClosureSystem {
    matrix: SMatrix<f64, 18, 18>,
    residual: SVector<f64, 18>,
    prefix: [[Transform; 6]; 3],
}

fn assemble(
    joints: &[[Twist; 5]; 3],
    errors: &SlotDisplacements,
    g: &Transform,
    theta: &[[f64; 4]; 3],
) -> ClosureSystem {
    // Each limb's chain: [slot 0] J1 [slot 1] J2 [slot 2] J3 [slot 3] J4 [slot 4] J5 [slot 5],
    // with J1 locked at 0, so the chain starts with slot 0 · slot 1.
    let mut matrix = SMatrix::<f64, 18, 18>::zeros();
    let mut residual = SVector::<f64, 18>::zeros();
    let mut prefixes = [[Transform::identity(); 6]; 3];
    let g_inv = g.inverse();
    for i in 0..3 {
        prefixes[i][1] = errors.slots[i][0];
        let mut prefix = errors.slots[i][0].compose(&errors.slots[i][1]);
        for k in 0..4 {
            let twist = &joints[i][k + 1];
            // Space Jacobian column: Ad_prefix ξ.
            let col = prefix.adjoint(twist).to_vector();
            for r in 0..6 {
                matrix[(6 * i + r, 6 + 4 * i + k)] = col[r];
            }
            prefix = prefix.compose(&Transform::exp(twist, theta[i][k]));
            prefixes[i][k + 2] = prefix;
            prefix = prefix.compose(&errors.slots[i][k + 2]);
        }
        let r: Vector6<f64> = prefix.compose(&g_inv).log().to_vector();
        for k in 0..6 {
            matrix[(6 * i + k, k)] = -1.0;
            residual[6 * i + k] = r[k];
        }
    }
    ClosureSystem {
        matrix,
        residual,
        prefix: prefixes,
    }
}

/// The re-closed loops linearised at a solution of [`exact_displacement_from`]: how the
/// platform moves when an element of the chains moves a little, every other element and
/// joint 1 of every limb held. The exact derivative of the solution (implicit function
/// theorem on the closure equations, which hold there).
#[derive(Debug, Clone)]
pub struct ClosureLinearisation {
    lu: nalgebra::LU<f64, nalgebra::Const<18>, nalgebra::Const<18>>,
    prefix: [[Transform; 6]; 3],
}

impl ClosureLinearisation {
    /// The chain's product in front of slot `slot` of limb `limb` at the solution (slot 0: the
    /// identity): an element of that slot with twist `ξ` (nominal configuration, about O)
    /// moves, at the solution, along the spatial twist `Ad_prefix ξ` (elements already in the
    /// slot before it compose into the prefix: see [`ClosureLinearisation::platform_twist`]).
    pub fn prefix(&self, limb: usize, slot: usize) -> &Transform {
        &self.prefix[limb][slot]
    }

    /// The platform's twist `[δω; δp]` (about O, base axes: `δp` the velocity of the platform
    /// point at O) per unit motion of limb `limb`'s chain along the spatial twist `spatial`
    /// at the solution.
    pub fn platform_twist(&self, limb: usize, spatial: &Twist) -> Option<Vector6<f64>> {
        let mut b = SVector::<f64, 18>::zeros();
        let v = spatial.to_vector();
        for r in 0..6 {
            b[6 * limb + r] = -v[r];
        }
        self.lu.solve(&b).map(|x| x.fixed_rows::<6>(0).into_owned())
    }
}

/// The linearisation of the closure at `solution` (see [`ClosureLinearisation`]); `None`
/// when the 18×18 matrix is singular there.
pub fn closure_linearisation(
    cfg: &Configuration,
    errors: &SlotDisplacements,
    solution: &ExactDisplacement,
) -> Option<ClosureLinearisation> {
    let joints: [[Twist; 5]; 3] = [0, 1, 2].map(|i| limb_joint_twists(cfg, i));
    let system = assemble(&joints, errors, &solution.transform, &solution.passive);
    let lu = system.matrix.lu();
    if !lu.is_invertible() {
        return None;
    }
    Some(ClosureLinearisation {
        lu,
        prefix: system.prefix,
    })
}

/// The paper's four sources as error elements: `angles[m][i]` (rad) for source m+1 of limb i,
/// each in slot m+1 (CONVENTIONS §4 table).
pub fn paper_error_elements(cfg: &Configuration, angles: &[[f64; 3]; 4]) -> Vec<ErrorElement> {
    crate::accuracy::error_model::PaperSource::ALL
        .iter()
        .enumerate()
        .flat_map(|(m, s)| {
            (0..3).map(move |i| ErrorElement {
                limb: i,
                slot: m + 1,
                twist: s.virtual_joint(i, &cfg.limbs[i]).twist(),
                value: angles[m][i],
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accuracy::error_model::{linear_displacement, paper_virtual_joints};
    use crate::kinematics::ik::inverse_kinematics_at;
    use crate::test_support::arb_regular_case;
    use proptest::prelude::*;

    #[test]
    fn no_error_means_no_motion() {
        let m = crate::test_support::reference_mechanism([crate::model::mechanism::Elbow::Plus; 3]);
        let cfg = inverse_kinematics_at(&m, &crate::model::pose::Pose::new(0.3, 0.5, 0.9)).unwrap();
        let d = exact_displacement(&cfg, &[], &NewtonOptions::default()).unwrap();
        assert_eq!(d.iterations, 0);
        assert_eq!(d.center_displacement, Vector3::zeros());
    }

    #[test]
    fn link_length_error_leaves_o_in_place() {
        // Paper §3.1: errors in the limb plane (link lengths) do not move the platform.
        let m = crate::test_support::reference_mechanism([crate::model::mechanism::Elbow::Plus; 3]);
        let cfg = inverse_kinematics_at(&m, &crate::model::pose::Pose::new(0.3, 0.5, 0.9)).unwrap();
        let errs: Vec<ErrorElement> = (0..3)
            .map(|i| ErrorElement {
                limb: i,
                slot: 2,
                twist: Twist::new(Vector3::zeros(), cfg.limbs[i].d2()),
                value: 1e-3,
            })
            .collect();
        let d = exact_displacement(&cfg, &errs, &NewtonOptions::default()).unwrap();
        assert!(
            d.center_displacement.norm() < 1e-13,
            "{}",
            d.center_displacement.norm()
        );
        // With joint 1 locked the limb plane is fixed, so the whole platform stays put: the
        // planar joints 2–4 absorb the longer link.
        assert!(d.rotation_vector.norm() < 1e-13);
        assert!(d.passive.iter().flatten().any(|t| t.abs() > 1e-4));
    }

    proptest! {
        #![proptest_config(crate::test_support::proptest_config(48))]
        /// Exact over linear tends to 1, the remainder shrinking about linearly with the tolerance.
        #[test]
        fn exact_tends_to_linear((m, pose) in arb_regular_case(), raw in proptest::collection::vec(-1.0f64..1.0, 12)) {
            let cfg = inverse_kinematics_at(&m, &pose).unwrap();
            let joints = paper_virtual_joints(&cfg);
            let mut rel = Vec::new();
            for tol in [1e-3, 1e-4, 1e-5] {
                let values: Vec<f64> = raw.iter().map(|x| x * tol).collect();
                let mut angles = [[0.0; 3]; 4];
                for (c, v) in values.iter().enumerate() { angles[c / 3][c % 3] = *v; }
                let exact = exact_displacement(&cfg, &paper_error_elements(&cfg, &angles), &NewtonOptions::default()).unwrap();
                let lin = linear_displacement(&cfg, &joints, &values).unwrap();
                let n = lin.linear.norm();
                prop_assume!(n > 1e-3 * tol);
                rel.push((exact.center_displacement - lin.linear).norm() / n);
            }
            // Remainder is second order: relative remainder ~ C·tol.
            prop_assert!(rel[2] < 1e-3, "relative remainder at 1e-5: {:?}", rel);
            prop_assert!(rel[1] < rel[0] * 0.3 || rel[1] < 1e-9, "{:?}", rel);
            prop_assert!(rel[2] < rel[1] * 0.3 || rel[2] < 1e-9, "{:?}", rel);
        }
    }
}
