//! Singularity measures at one configuration (CONVENTIONS §2).
//!
//! - `Q = [w21 w22 w23]`: its columns are the constraint-force directions (paper eq. 14,
//!   `f = Q τ`). `det Q = 0` is a **constraint singularity**.
//! - `M` has rows `m_i^T = (w2i × w5i)^T`, the actuation couples. `det M = 0` is an
//!   **actuation singularity**.
//! - `Jx = [[M, 0], [0, Q^T]]` (eq. 13, rows: actuation couples then constraint forces, columns
//!   `[ω; v]`), so `det Jx = det M · det Q`.
//! - Each limb's transmission measure is `|w1 × w5| = |m·w1|` (limb singularity at 0).
//!
//! All vectors are unit, so both determinants lie in `[−1, 1]` and are dimensionless distances to
//! singularity.

use crate::kinematics::ik::Configuration;
use nalgebra::{Matrix3, Matrix6, Vector3};

/// The singularity measures of one configuration.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SingularityMeasures {
    /// `det Q`, constraint singularity at 0.
    pub det_q: f64,
    /// `det M`, actuation singularity at 0.
    pub det_m: f64,
    /// `det Jx = det M · det Q`.
    pub det_jx: f64,
    /// `|w1i × w5i|` per limb (0-based), limb singularity at 0.
    pub limb_measures: [f64; 3],
}

impl SingularityMeasures {
    /// The smallest limb measure.
    pub fn min_limb_measure(&self) -> f64 {
        self.limb_measures
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
    }
}

/// `Q = [w21 w22 w23]` from the three joint-2 axes: columns = constraint-force directions
/// (eq. 14). The one home of this formula.
pub fn constraint_matrix_of(w2: &[Vector3<f64>; 3]) -> Matrix3<f64> {
    Matrix3::from_columns(w2)
}

/// `M` with rows `m_i^T = (w2i × w5i)^T` from the joint-2 and joint-5 axes: the actuation-couple
/// directions. The one home of this formula.
pub fn actuation_matrix_of(w2: &[Vector3<f64>; 3], w5: &[Vector3<f64>; 3]) -> Matrix3<f64> {
    Matrix3::from_rows(&[0, 1, 2].map(|i| w2[i].cross(&w5[i]).transpose()))
}

/// `Q = [w21 w22 w23]`, columns = constraint-force directions (eq. 14).
pub fn constraint_matrix(cfg: &Configuration) -> Matrix3<f64> {
    constraint_matrix_of(&cfg.limbs.map(|l| l.w2))
}

/// `M` with rows `m_i^T = (w2i × w5i)^T`, the actuation-couple directions.
pub fn actuation_matrix(cfg: &Configuration) -> Matrix3<f64> {
    actuation_matrix_of(&cfg.limbs.map(|l| l.w2), &cfg.limbs.map(|l| l.w5))
}

fn measures_of(
    w2: &[Vector3<f64>; 3],
    w5: &[Vector3<f64>; 3],
    limb: [f64; 3],
) -> SingularityMeasures {
    let det_q = constraint_matrix_of(w2).determinant();
    let det_m = actuation_matrix_of(w2, w5).determinant();
    SingularityMeasures {
        det_q,
        det_m,
        det_jx: det_q * det_m,
        limb_measures: limb,
    }
}

/// `Jx = [[M, 0], [0, Q^T]]` (eq. 13) acting on the twist `[ω; v]`.
///
/// The velocity relation it expresses is `Jx [ω; v] = [diag(m_i·w1i) θ̇; 0]`: the paper writes
/// the right-hand side as `[θ̇; 0]`, which hides the diagonal factor `m_i·w1i = −|w1i × w5i|`
/// (the power of the actuation couple on joint 1's unit twist).
pub fn jacobian_x(cfg: &Configuration) -> Matrix6<f64> {
    let mut j = Matrix6::zeros();
    j.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&actuation_matrix(cfg));
    j.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&constraint_matrix(cfg).transpose());
    j
}

/// `det Q`, `det M`, `det Jx` and the limb measures.
pub fn singularity_measures(cfg: &Configuration) -> SingularityMeasures {
    measures_of(
        &cfg.limbs.map(|l| l.w2),
        &cfg.limbs.map(|l| l.w5),
        cfg.limbs.map(|l| l.limb_measure),
    )
}

/// Actuator rates for a platform angular velocity `omega` (rad per unit time, base axes):
/// `θ̇1i = (m_i·ω) / (m_i·w1i)`, from the first three rows of eq. 13.
pub fn actuator_rates(cfg: &Configuration, omega: &nalgebra::Vector3<f64>) -> [f64; 3] {
    cfg.limbs.map(|l| {
        let m = l.m();
        m.dot(omega) / m.dot(&l.w1)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::ik::inverse_kinematics;
    use crate::model::mechanism::Elbow;
    use crate::model::pose::Pose;
    use crate::test_support::{arb_case, reference_mechanism};
    use approx::assert_relative_eq;
    use nalgebra::{Rotation3, Unit, Vector3};
    use proptest::prelude::*;

    #[test]
    fn home_with_zero_torsion_is_constraint_singular() {
        // CONVENTIONS §2: at xi_x = 0 the constraint singularity is at sigma = 0 and sigma = π.
        let m = reference_mechanism([Elbow::Plus; 3]);
        for sigma in [0.0, std::f64::consts::PI] {
            let cfg = inverse_kinematics(&m, &Pose::new(0.0, 0.0, sigma).rotation()).unwrap();
            assert!(singularity_measures(&cfg).det_q.abs() < 1e-12);
        }
        let cfg = inverse_kinematics(&m, &Pose::new(0.0, 0.0, 0.7).rotation()).unwrap();
        assert!(singularity_measures(&cfg).det_q.abs() > 0.1);
    }

    #[test]
    fn det_jx_is_the_product() {
        let m = reference_mechanism([Elbow::Plus; 3]);
        let cfg = inverse_kinematics(&m, &Pose::new(0.3, 0.5, 0.9).rotation()).unwrap();
        let s = singularity_measures(&cfg);
        assert_relative_eq!(jacobian_x(&cfg).determinant(), s.det_jx, epsilon = 1e-14);
        for l in &cfg.limbs {
            assert_relative_eq!(l.m().dot(&l.w1).abs(), l.limb_measure, epsilon = 1e-14);
        }
    }

    proptest! {
        #![proptest_config(crate::test_support::proptest_config(256))]
        /// Eq. 13 against numerically differentiated inverse kinematics: rotate the platform by
        /// `exp(t ω)` and difference theta1 of every limb (central, step 1e-6).
        #[test]
        fn eq13_matches_differentiated_ik((m, pose) in arb_case(), wx in -1.0f64..1.0, wy in -1.0f64..1.0, wz in -1.0f64..1.0) {
            let omega = Vector3::new(wx, wy, wz);
            prop_assume!(omega.norm() > 0.1);
            let r0 = pose.rotation();
            let cfg = match inverse_kinematics(&m, &r0) { Ok(c) => c, Err(_) => return Ok(()) };
            prop_assume!(cfg.limbs.iter().all(|l| l.limb_measure > 0.05));
            let h = 1e-6;
            let rot = |t: f64| Rotation3::from_axis_angle(&Unit::new_normalize(omega), t * omega.norm()).into_inner() * r0;
            let plus = match inverse_kinematics(&m, &rot(h)) { Ok(c) => c, Err(_) => return Ok(()) };
            let minus = match inverse_kinematics(&m, &rot(-h)) { Ok(c) => c, Err(_) => return Ok(()) };
            let rates = actuator_rates(&cfg, &omega);
            for (i, rate) in rates.iter().enumerate() {
                let fd = crate::model::pose::wrap_angle(crate::kinematics::ik::joint_angles(&plus)[i][0] - crate::kinematics::ik::joint_angles(&minus)[i][0]) / (2.0 * h);
                prop_assert!((fd - rate).abs() < 1e-6 * (1.0 + rate.abs()), "limb {}: fd {} vs eq13 {}", i + 1, fd, rate);
            }
            // Pure rotation about O: the constraint rows see no velocity of O (v = 0).
            let jx = jacobian_x(&cfg);
            let twist = nalgebra::Vector6::new(wx, wy, wz, 0.0, 0.0, 0.0);
            let out = jx * twist;
            for (i, (l, rate)) in cfg.limbs.iter().zip(rates).enumerate() {
                prop_assert!((out[i] - l.m().dot(&l.w1) * rate).abs() < 1e-12);
                prop_assert!(out[3 + i].abs() < 1e-15);
            }
        }
    }
}
