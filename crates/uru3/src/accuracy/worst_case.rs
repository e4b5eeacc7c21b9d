//! The worst case of the paper's error model over the sign patterns of the virtual-joint errors
//! (CONVENTIONS §4): `max_s |Σ_i s_i K_i c_i|`. The one home of the formula, in lanes, so that the
//! one-pose path ([`crate::accuracy::error_model`]) and the batch kernel
//! ([`crate::eval::kernel`]) compute the same bits.

use crate::lanes::{scale, Scalar, Simd, V, V3};

/// `max_s |Σ_i s_i K_i c_i|` over the four sign patterns with `s_0 = +1` (the norm is even):
/// the worst case of CONVENTIONS §4 once `Q^T Δx = g` has been solved by cofactors (`c_i`, columns of
/// the cofactor matrix). The one home of this formula.
#[inline(always)]
pub(crate) fn worst_over_signs_lanes<S: Simd>(c: &[V3<S>; 3], k: [V<S>; 3]) -> V<S> {
    let a = scale(k[0], c[0]);
    let b = scale(k[1], c[1]);
    let d = scale(k[2], c[2]);
    // |a + sb b + sd d|², a nested function (not a closure) so that it inlines into the
    // caller's `#[target_feature]` context.
    #[inline(always)]
    fn n<S: Simd>(a: &V3<S>, b: &V3<S>, d: &V3<S>, sb: f64, sd: f64) -> V<S> {
        let (sb, sd) = (V::splat(sb), V::splat(sd));
        let x = a[0] + sb * b[0] + sd * d[0];
        let y = a[1] + sb * b[1] + sd * d[1];
        let z = a[2] + sb * b[2] + sd * d[2];
        x * x + y * y + z * z
    }
    n(&a, &b, &d, 1.0, 1.0)
        .max(n(&a, &b, &d, 1.0, -1.0))
        .max(n(&a, &b, &d, -1.0, 1.0))
        .max(n(&a, &b, &d, -1.0, -1.0))
        .sqrt()
}

/// [`worst_over_signs_lanes`] for one pose (the closed-form path of
/// [`crate::accuracy::error_model`]; the batch kernel uses the lanes form).
#[inline]
pub(crate) fn worst_over_signs(c: &[[f64; 3]; 3], k: [f64; 3]) -> f64 {
    let c = c.map(|v| v.map(V::<Scalar>::splat));
    worst_over_signs_lanes(&c, k.map(V::splat)).to_array()[0]
}
