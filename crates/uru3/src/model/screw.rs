//! Screw algebra: twists, wrenches and the reciprocal product (SPEC §2).
//!
//! Every screw in uru3 is expressed in axes parallel to the base frame B with **origin at the
//! centre of rotation O**. A twist is `$ = [ω; v]` where `v` is the velocity of the body point
//! that is momentarily at O; a wrench is `W = [f; m]` where `m` is the moment about O.
//! The reciprocal product is `W ∘ $ = f·v + m·ω` (the instantaneous power).

use nalgebra::{Matrix3, Vector3, Vector6};

/// A twist `[ω; v]` about O (SPEC §2). Angular part in rad per unit parameter, linear part in
/// length per unit parameter (velocity of the body point at O).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Twist {
    /// Angular part ω.
    pub angular: Vector3<f64>,
    /// Linear part v: velocity of the body point currently at O.
    pub linear: Vector3<f64>,
}

/// A wrench `[f; m]` about O (SPEC §2): force f and moment m about O.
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
    /// to O): `[u; p × u]` (SPEC §2).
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

    /// The same motion expressed about another reference point: if `self` is about O, the
    /// result's linear part is the velocity of the body point at `point` (relative to O),
    /// `v + ω × point`.
    pub fn velocity_at(&self, point: &Vector3<f64>) -> Vector3<f64> {
        self.linear + self.angular.cross(point)
    }

    /// The homogeneous transform `exp([$] θ)` of a rigid motion along this twist by `theta`,
    /// as `(R, p)` with `x ↦ R x + p` (points relative to O). For a unit-axis revolute twist
    /// this is a rotation by `theta` about its axis line (Rodrigues; Modern Robotics eq. 3.88).
    pub fn exp(&self, theta: f64) -> (Matrix3<f64>, Vector3<f64>) {
        let w = self.angular;
        let v = self.linear;
        let wn = w.norm();
        if wn < 1e-300 {
            return (Matrix3::identity(), v * theta);
        }
        // Scale to a unit axis and a matching angle.
        let wu = w / wn;
        let vu = v / wn;
        let t = theta * wn;
        let k = skew(&wu);
        let (s, c) = t.sin_cos();
        let r = Matrix3::identity() + k * s + k * k * (1.0 - c);
        let g = Matrix3::identity() * t + k * (1.0 - c) + k * k * (t - s);
        (r, g * vu)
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

    /// The reciprocal product `W ∘ $ = f·v + m·ω` (SPEC §2).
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

    /// Linear combination `a·self + b·other` (the wrench systems are linear spaces).
    pub fn combine(&self, a: f64, other: &Wrench, b: f64) -> Self {
        Self {
            force: self.force * a + other.force * b,
            moment: self.moment * a + other.moment * b,
        }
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
        let t_q = t.velocity_at(&q);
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
        let (r, p) = Twist::revolute(axis, point).exp(std::f64::consts::FRAC_PI_2);
        // Points on the axis stay put; O goes to (1, -1, 0).
        assert_relative_eq!(r * point + p, point, epsilon = 1e-14);
        assert_relative_eq!(p, Vector3::new(1.0, -1.0, 0.0), epsilon = 1e-14);
        // Small angle: displacement of O is θ·v.
        let t = Twist::revolute(Vector3::new(0.0, 0.6, 0.8), Vector3::new(0.3, 1.0, -2.0));
        let (_, p) = t.exp(1e-7);
        assert_relative_eq!(p / 1e-7, t.linear, epsilon = 1e-6);
    }
}
