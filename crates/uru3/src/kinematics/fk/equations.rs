//! The limb equations (1) `n_i · R v_i = 0` (module docs of [`super`]): the joint-2 axes that
//! the actuated angles set, the residuals, their quadric form in a quaternion, the labels of a
//! root (axis signs, canonical elbows, determinant signs), and Newton's method on SO(3) shared
//! by the polish of the roots and the tracker.

use crate::kinematics::ik::{actuated_angle, joint2_axis_at, limb_axes, IkError};
use crate::kinematics::singularity::actuation_matrix_of;
use crate::model::mechanism::{Elbow, Mechanism};
use crate::model::modes::Signs;
use crate::model::pose::wrap_angle;
use nalgebra::{Matrix3, Matrix4, Quaternion, Rotation3, UnitQuaternion, Vector3, Vector4};

/// Sign of a determinant as `±1` (`+1` at exactly 0).
pub(super) fn sign_of(x: f64) -> i8 {
    if x < 0.0 {
        -1
    } else {
        1
    }
}

/// The signs of `det Q` and `det M`.
pub fn signs_of(det_q: f64, det_m: f64) -> Signs {
    Signs {
        det_q: sign_of(det_q),
        det_m: sign_of(det_m),
    }
}

/// The joint-2 axes `n_i` that the actuated angles set (base axes).
pub fn limb_normals(mech: &Mechanism, theta: [f64; 3]) -> [Vector3<f64>; 3] {
    [0, 1, 2].map(|i| joint2_axis_at(mech, i, theta[i]))
}

/// The residuals `f_i(R) = n_i · R v_i` of equation (1), dimensionless.
pub fn limb_residuals(mech: &Mechanism, n: &[Vector3<f64>; 3], r: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::from_fn(|i, _| n[i].dot(&(r * mech.w5_platform(i))))
}

/// The symmetric 4×4 matrix `A` with `qᵀ A q = |q|²·(n · R(q) v)` for a quaternion
/// `q = (w, x, y, z)`: `A = [[n·v, (v × n)ᵀ], [v × n, −(n·v) I + n vᵀ + v nᵀ]]`.
pub fn limb_quadric(n: &Vector3<f64>, v: &Vector3<f64>) -> Matrix4<f64> {
    let nv = n.dot(v);
    let c = v.cross(n);
    let b = n * v.transpose() + v * n.transpose() - Matrix3::identity() * nv;
    let mut a = Matrix4::zeros();
    a[(0, 0)] = nv;
    for j in 0..3 {
        a[(0, j + 1)] = c[j];
        a[(j + 1, 0)] = c[j];
        for k in 0..3 {
            a[(j + 1, k + 1)] = b[(j, k)];
        }
    }
    a
}

/// The rotation of a real quaternion `(w, x, y, z)` of any non-zero length.
pub(super) fn rotation_of(q: &Vector4<f64>) -> Matrix3<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))
        .to_rotation_matrix()
        .into_inner()
}

/// Limb `limb`'s axes at `r` and its axis sign: `+1` when its canonical joint-2 axis is the
/// one that `theta` (its actuated angle) sets, `−1` when it is the opposite (module docs).
pub(super) fn limb_axis_sign(
    mech: &Mechanism,
    r: &Matrix3<f64>,
    theta: f64,
    limb: usize,
) -> Result<(crate::kinematics::ik::LimbAxes, i8), IkError> {
    let axes = limb_axes(mech, r, limb)?;
    let same = wrap_angle(actuated_angle(&axes.w1, &axes.w2, limb) - theta).abs()
        <= std::f64::consts::FRAC_PI_2;
    Ok((axes, if same { 1 } else { -1 }))
}

/// The canonical elbows of an assembly whose limbs have the axis signs `signs`: the design's
/// elbow times the sign, per limb (module docs).
pub fn canonical_elbows(design: [Elbow; 3], signs: [i8; 3]) -> [Elbow; 3] {
    [0, 1, 2].map(|i| match (design[i], signs[i] < 0) {
        (e, false) => e,
        (Elbow::Plus, true) => Elbow::Minus,
        (Elbow::Minus, true) => Elbow::Plus,
    })
}
// ---------------------------------------------------------------------------------------------
// Newton's method on SO(3), shared by the polish of the roots and the tracker.

/// The outcome of [`correct`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Corrected {
    pub(super) rotation: Matrix3<f64>,
    pub(super) residual: f64,
    /// Sum of the Newton steps' angles, rad.
    pub(super) moved: f64,
    pub(super) converged: bool,
}

/// Newton's method for `f_i(R) = n_i · R v_i = 0` on the rotation group: `δω = M⁻¹ f`,
/// `R ← exp([δω]) R`, with `M` the actuation matrix built from `n_i` and `w5i = R v_i`
/// (module docs). Stops when the residual is below `tolerance`, after `max_iterations`, or where
/// `M` is singular.
pub(super) fn correct(
    mech: &Mechanism,
    n: &[Vector3<f64>; 3],
    start: &Matrix3<f64>,
    tolerance: f64,
    max_iterations: usize,
) -> Corrected {
    let mut r = *start;
    let mut moved = 0.0;
    let mut f = limb_residuals(mech, n, &r);
    for _ in 0..max_iterations {
        if f.amax() <= tolerance {
            break;
        }
        let w5 = [0, 1, 2].map(|i| r * mech.w5_platform(i));
        let Some(step) = actuation_matrix_of(n, &w5).lu().solve(&f) else {
            break;
        };
        r = Rotation3::new(step).into_inner() * r;
        moved += step.norm();
        f = limb_residuals(mech, n, &r);
    }
    let residual = f.amax();
    Corrected {
        rotation: r,
        residual,
        moved,
        converged: residual <= tolerance,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::proptest_config;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(proptest_config(256))]
        /// `qᵀAq = |q|²·n·R(q)v` against nalgebra's quaternion rotation.
        #[test]
        fn quadric_is_the_limb_equation(q in prop::array::uniform4(-1.0f64..1.0),
                                        n in prop::array::uniform3(-1.0f64..1.0),
                                        v in prop::array::uniform3(-1.0f64..1.0)) {
            let q = Vector4::from(q);
            prop_assume!(q.norm() > 0.1);
            let (n, v) = (Vector3::from(n), Vector3::from(v));
            let lhs = (q.transpose() * limb_quadric(&n, &v) * q)[0] / q.norm_squared();
            let rhs = n.dot(&(rotation_of(&q) * v));
            prop_assert!((lhs - rhs).abs() < 1e-12, "{} vs {}", lhs, rhs);
        }
    }
}
