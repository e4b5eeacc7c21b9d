//! Screw algebra: twists, wrenches, the reciprocal product (CONVENTIONS §2) and rigid transforms with
//! the exponential and logarithm of twists (SE(3)).
//!
//! Every screw in uru3 is expressed in axes parallel to the base frame B with **origin at the
//! centre of rotation O**. A twist is `$ = [ω; v]` where `v` is the velocity of the body point
//! that is momentarily at O; a wrench is `W = [f; m]` where `m` is the moment about O.
//! The reciprocal product is `W ∘ $ = f·v + m·ω` (the instantaneous power).

use nalgebra::{Matrix3, Vector3, Vector6};

/// A twist `[ω; v]` about O (CONVENTIONS §2). Angular part in rad per unit parameter, linear part in
/// length per unit parameter (velocity of the body point at O).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Twist {
    /// Angular part ω.
    pub angular: Vector3<f64>,
    /// Linear part v: velocity of the body point currently at O.
    pub linear: Vector3<f64>,
}

/// A wrench `[f; m]` about O (CONVENTIONS §2): force f and moment m about O.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wrench {
    /// Force f.
    pub force: Vector3<f64>,
    /// Moment m about O.
    pub moment: Vector3<f64>,
}

impl Twist {
    /// The twist `[ω; v]`.
    pub fn new(angular: Vector3<f64>, linear: Vector3<f64>) -> Self {
        Self { angular, linear }
    }

    /// Unit twist of a revolute joint with unit axis `axis` through the point `point` (relative
    /// to O): `[u; p × u]` (CONVENTIONS §2).
    ///
    /// ```
    /// use nalgebra::Vector3;
    /// use uru3::model::screw::Twist;
    /// // A joint along z through (1, 0, 0): the body point at O moves along −y.
    /// let t = Twist::revolute(Vector3::z(), Vector3::x());
    /// approx::assert_relative_eq!(t.linear, Vector3::new(0.0, -1.0, 0.0));
    /// ```
    pub fn revolute(axis: Vector3<f64>, point: Vector3<f64>) -> Self {
        Self {
            angular: axis,
            linear: point.cross(&axis),
        }
    }

    /// The 6-vector `[ω; v]`.
    pub fn to_vector(&self) -> Vector6<f64> {
        Vector6::new(
            self.angular.x,
            self.angular.y,
            self.angular.z,
            self.linear.x,
            self.linear.y,
            self.linear.z,
        )
    }

    /// From the 6-vector `[ω; v]`.
    pub fn from_vector(v: &Vector6<f64>) -> Self {
        Self {
            angular: v.fixed_rows::<3>(0).into_owned(),
            linear: v.fixed_rows::<3>(3).into_owned(),
        }
    }

    /// This twist scaled by `s`.
    pub fn scaled(&self, s: f64) -> Self {
        Self {
            angular: self.angular * s,
            linear: self.linear * s,
        }
    }
}

impl Wrench {
    /// The wrench `[f; m]`.
    pub fn new(force: Vector3<f64>, moment: Vector3<f64>) -> Self {
        Self { force, moment }
    }

    /// A pure force of direction `force` along the line through `point` (relative to O):
    /// `[f; point × f]`.
    pub fn force_through(force: Vector3<f64>, point: Vector3<f64>) -> Self {
        Self {
            force,
            moment: point.cross(&force),
        }
    }

    /// A pure couple `[0; m]`.
    pub fn couple(moment: Vector3<f64>) -> Self {
        Self {
            force: Vector3::zeros(),
            moment,
        }
    }

    /// The reciprocal product `W ∘ $ = f·v + m·ω` (CONVENTIONS §2).
    ///
    /// ```
    /// use nalgebra::Vector3;
    /// use uru3::model::screw::{Twist, Wrench};
    /// // A force whose line meets a revolute axis does no work on it.
    /// let joint = Twist::revolute(Vector3::z(), Vector3::new(1.0, 0.0, 0.0));
    /// let force = Wrench::force_through(Vector3::y(), Vector3::new(1.0, 0.0, 0.0));
    /// assert!(force.reciprocal(&joint).abs() < 1e-15);
    /// ```
    pub fn reciprocal(&self, twist: &Twist) -> f64 {
        self.force.dot(&twist.linear) + self.moment.dot(&twist.angular)
    }

    /// The row vector of the reciprocal product in the twist's `[ω; v]` order: `[m; f]`, so that
    /// `W ∘ $ = row · $`.
    pub fn row(&self) -> Vector6<f64> {
        Vector6::new(
            self.moment.x,
            self.moment.y,
            self.moment.z,
            self.force.x,
            self.force.y,
            self.force.z,
        )
    }
}

/// A rigid transform `x ↦ R x + p` (points relative to O, axes of B).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform {
    /// Rotation.
    pub rotation: Matrix3<f64>,
    /// Translation: where the point at O goes.
    pub translation: Vector3<f64>,
}

impl Transform {
    /// The identity.
    pub fn identity() -> Self {
        Self {
            rotation: Matrix3::identity(),
            translation: Vector3::zeros(),
        }
    }

    /// The exponential `exp([ξ] θ)` of the twist `ξ = [ω; v]` (about O) times `theta`: the
    /// rigid motion along it, `x ↦ R x + p` (points relative to O). For a unit-axis revolute
    /// twist this is a rotation by `theta` about its axis line (Rodrigues; Modern Robotics
    /// eq. 3.88); for `ω = 0` a translation by `v θ`. The one SE(3) exponential of uru3.
    ///
    /// ```
    /// use nalgebra::Vector3;
    /// use uru3::model::screw::{Transform, Twist};
    /// // A quarter turn about the z-parallel line through (1, 0, 0) takes O to (1, −1, 0).
    /// let g = Transform::exp(&Twist::revolute(Vector3::z(), Vector3::x()), std::f64::consts::FRAC_PI_2);
    /// approx::assert_relative_eq!(g.translation, Vector3::new(1.0, -1.0, 0.0), epsilon = 1e-15);
    /// ```
    pub fn exp(twist: &Twist, theta: f64) -> Self {
        let w = twist.angular;
        let v = twist.linear;
        let wn = w.norm();
        if wn < 1e-300 {
            return Self {
                rotation: Matrix3::identity(),
                translation: v * theta,
            };
        }
        // Scale to a unit axis and a matching angle.
        let wu = w / wn;
        let vu = v / wn;
        let t = theta * wn;
        let k = skew(&wu);
        let (s, c) = t.sin_cos();
        let r = Matrix3::identity() + k * s + k * k * (1.0 - c);
        let g = Matrix3::identity() * t + k * (1.0 - c) + k * k * (t - s);
        Self {
            rotation: r,
            translation: g * vu,
        }
    }

    /// `self · other`.
    pub fn compose(&self, other: &Transform) -> Self {
        Self {
            rotation: self.rotation * other.rotation,
            translation: self.rotation * other.translation + self.translation,
        }
    }

    /// `self⁻¹`.
    pub fn inverse(&self) -> Self {
        let rt = self.rotation.transpose();
        Self {
            rotation: rt,
            translation: -(rt * self.translation),
        }
    }

    /// Adjoint map on twists `[ω; v]` about O: `[Rω; p × Rω + R v]`.
    pub fn adjoint(&self, t: &Twist) -> Twist {
        let w = self.rotation * t.angular;
        Twist::new(w, self.translation.cross(&w) + self.rotation * t.linear)
    }

    /// The twist coordinates `[ω; v]` of `log(self)`, for rotation angles below π (Modern
    /// Robotics eq. 3.92, with a Taylor series near the identity).
    pub fn log(&self) -> Twist {
        let r = &self.rotation;
        let cos = ((r.trace() - 1.0) / 2.0).clamp(-1.0, 1.0);
        let axis_sin = Vector3::new(
            r[(2, 1)] - r[(1, 2)],
            r[(0, 2)] - r[(2, 0)],
            r[(1, 0)] - r[(0, 1)],
        ) / 2.0;
        let sin = axis_sin.norm();
        let angle = sin.atan2(cos);
        // ω = angle · axis; axis_sin = sin(angle) · axis.
        let omega = if angle < 1e-8 {
            axis_sin * (1.0 + angle * angle / 6.0)
        } else {
            axis_sin * (angle / sin)
        };
        let k = skew(&omega);
        // V⁻¹ = I − ½[ω] + c [ω]², c = (1 − (θ/2) cot(θ/2)) / θ².
        let c = if angle < 1e-4 {
            1.0 / 12.0 + angle * angle / 720.0
        } else {
            (1.0 - (angle / 2.0) / (angle / 2.0).tan()) / (angle * angle)
        };
        let v_inv = Matrix3::identity() - k * 0.5 + k * k * c;
        Twist::new(omega, v_inv * self.translation)
    }
}

/// The skew-symmetric matrix `[v]×` with `[v]× x = v × x`.
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn revolute_through_origin_has_no_linear_part() {
        let t = Twist::revolute(Vector3::new(0.0, 0.6, 0.8), Vector3::zeros());
        assert_relative_eq!(t.linear, Vector3::zeros());
    }

    #[test]
    fn reciprocal_of_force_and_parallel_axis_is_zero() {
        // Parallel lines are always reciprocal (force along u, joint along u anywhere).
        let u = Vector3::new(0.0, 0.6, 0.8);
        let f = Wrench::force_through(u, Vector3::new(0.3, -1.0, 2.0));
        let j = Twist::revolute(u, Vector3::new(-4.0, 0.5, 1.0));
        assert!(f.reciprocal(&j).abs() < 1e-14);
        // A couple is reciprocal to every pure translation and to rotations orthogonal to it.
        let c = Wrench::couple(Vector3::x());
        assert!(
            c.reciprocal(&Twist::new(Vector3::y(), Vector3::new(5.0, 1.0, 2.0)))
                .abs()
                < 1e-15
        );
        assert_relative_eq!(
            c.reciprocal(&Twist::new(Vector3::x(), Vector3::zeros())),
            1.0
        );
    }

    #[test]
    fn reciprocal_product_is_the_power_at_any_reference_point() {
        // Moving the reference from O to a point q changes both screws but not the power.
        let w = Wrench::force_through(Vector3::new(1.0, 2.0, -1.0), Vector3::new(0.2, 0.1, 3.0));
        let t = Twist::revolute(Vector3::new(0.0, 0.0, 1.0), Vector3::new(1.0, -2.0, 0.5));
        let q = Vector3::new(0.7, -0.3, 1.1);
        // The twist about q: the velocity of the body point at q, v + ω × q.
        let t_q = t.linear + t.angular.cross(&q);
        let m_q = w.moment - q.cross(&w.force);
        let p_q = w.force.dot(&t_q) + m_q.dot(&t.angular);
        assert_relative_eq!(w.reciprocal(&t), p_q, epsilon = 1e-14);
        assert_relative_eq!(
            w.row().dot(&t.to_vector()),
            w.reciprocal(&t),
            epsilon = 1e-14
        );
    }

    #[test]
    fn exp_of_revolute_rotates_about_its_line() {
        let axis = Vector3::new(0.0, 0.0, 1.0);
        let point = Vector3::new(1.0, 0.0, 0.0);
        let g = Transform::exp(&Twist::revolute(axis, point), std::f64::consts::FRAC_PI_2);
        let (r, p) = (g.rotation, g.translation);
        // Points on the axis stay put; O goes to (1, -1, 0).
        assert_relative_eq!(r * point + p, point, epsilon = 1e-14);
        assert_relative_eq!(p, Vector3::new(1.0, -1.0, 0.0), epsilon = 1e-14);
        // Small angle: displacement of O is θ·v.
        let t = Twist::revolute(Vector3::new(0.0, 0.6, 0.8), Vector3::new(0.3, 1.0, -2.0));
        let p = Transform::exp(&t, 1e-7).translation;
        assert_relative_eq!(p / 1e-7, t.linear, epsilon = 1e-6);
    }

    #[test]
    fn log_inverts_exp() {
        let t = Twist::new(Vector3::new(0.3, -0.2, 0.5), Vector3::new(1.0, 0.4, -0.7));
        for s in [1e-9, 1e-5, 0.1, 1.0, 2.5] {
            let back = Transform::exp(&t, s).log();
            assert_relative_eq!(back.to_vector(), t.to_vector() * s, epsilon = 1e-12);
        }
    }
}
