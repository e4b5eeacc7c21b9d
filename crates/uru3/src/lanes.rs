//! `N` poses side by side: a fixed-size lane vector of `f64` for the batch kernel
//! ([`crate::eval::kernel`]), and a branch-free `sin_cos` on it ([`sin_cos_all`]).
//!
//! Why by hand: the kernel must run the same arithmetic on one pose (`N = 1`) and on groups of
//! poses (`N = 4`, `8`) so that a batch and a pose-by-pose evaluation give the same bits, and its
//! wide form must be compiled for the CPU the binary finds at run time (AVX2 + FMA here) while the
//! binary itself stays portable. Portable-SIMD crates on stable Rust (`wide`, `simba`) choose
//! their instruction set at compile time from `cfg(target_feature)`, and libm's `sin_cos` does
//! not vectorise; plain arrays with element-wise loops, inlined into a function compiled with
//! `#[target_feature]`, let LLVM emit full-width vector code. Every operation is an IEEE-754
//! basic operation (no fused multiply-add, which Rust never contracts to), so all `N` and every
//! instruction set give identical results.

// Lane loops index several arrays by the lane number; iterators would hide that.
#![allow(clippy::needless_range_loop)]

use std::ops::{Add, Div, Mul, Neg, Sub};

/// `N` lanes of `f64`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct V<const N: usize>(pub [f64; N]);

macro_rules! binary {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const N: usize> $tr for V<N> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                let mut r = self.0;
                for l in 0..N {
                    r[l] $op o.0[l];
                }
                V(r)
            }
        }
    };
}
binary!(Add, add, +=);
binary!(Sub, sub, -=);
binary!(Mul, mul, *=);
binary!(Div, div, /=);

impl<const N: usize> Neg for V<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        let mut r = self.0;
        for x in r.iter_mut() {
            *x = -*x;
        }
        V(r)
    }
}

/// Element-wise unary and binary methods, as plain loops: no closure, so that everything
/// inlines into the caller's `#[target_feature]` context.
macro_rules! elementwise {
    ($(#[$doc:meta])* $name:ident, |$x:ident| $e:expr) => {
        $(#[$doc])*
        #[inline(always)]
        pub fn $name(self) -> Self {
            let mut r = self.0;
            for $x in r.iter_mut() {
                *$x = $e;
            }
            V(r)
        }
    };
    ($(#[$doc:meta])* $name:ident, |$a:ident, $b:ident| $e:expr) => {
        $(#[$doc])*
        #[inline(always)]
        pub fn $name(self, o: Self) -> Self {
            let mut r = self.0;
            for l in 0..N {
                let ($a, $b) = (r[l], o.0[l]);
                r[l] = $e;
            }
            V(r)
        }
    };
}

impl<const N: usize> V<N> {
    /// Every lane `v`.
    #[inline(always)]
    pub fn splat(v: f64) -> Self {
        V([v; N])
    }

    elementwise!(
        /// Square root (IEEE, correctly rounded).
        sqrt, |x| x.sqrt()
    );
    elementwise!(
        /// Absolute value.
        abs, |x| x.abs()
    );
    elementwise!(
        /// `a > b ? a : b` per lane (the same rule for every `N`; NaN lanes are never read).
        max, |a, b| if a > b { a } else { b }
    );
    elementwise!(
        /// `a < b ? a : b` per lane.
        min, |a, b| if a < b { a } else { b }
    );

    /// Lane `l`.
    #[inline(always)]
    pub fn at(self, l: usize) -> f64 {
        self.0[l]
    }
}

/// A 3-vector of lanes.
pub type V3<const N: usize> = [V<N>; 3];

#[inline(always)]
pub fn cross<const N: usize>(a: V3<N>, b: V3<N>) -> V3<N> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline(always)]
pub fn dot<const N: usize>(a: V3<N>, b: V3<N>) -> V<N> {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
pub fn sub<const N: usize>(a: V3<N>, b: V3<N>) -> V3<N> {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `s a + b`.
#[inline(always)]
pub fn axpy<const N: usize>(s: V<N>, a: V3<N>, b: V3<N>) -> V3<N> {
    [s * a[0] + b[0], s * a[1] + b[1], s * a[2] + b[2]]
}

/// `s a`.
#[inline(always)]
pub fn scale<const N: usize>(s: V<N>, a: V3<N>) -> V3<N> {
    [s * a[0], s * a[1], s * a[2]]
}

/// A constant 3-vector in every lane.
#[inline(always)]
pub fn splat3<const N: usize>(a: [f64; 3]) -> V3<N> {
    [V::splat(a[0]), V::splat(a[1]), V::splat(a[2])]
}

/// Beyond this `|x|` the three-part reduction below loses exactness (`q·P1` must be exact for
/// `|q| < 2^20`); such lanes fall back to libm.
const REDUCTION_LIMIT: f64 = 1.0e6;

/// `π/2 = P1 + P2 + P3 + P3T + …`, the first three with 33 significant bits (fdlibm's
/// `__ieee754_rem_pio2`: `pio2_1`, `pio2_2`, `pio2_3`, `pio2_3t`), as exact bit patterns.
const PIO2_1: f64 = f64::from_bits(0x3FF9_21FB_5440_0000);
const PIO2_2: f64 = f64::from_bits(0x3DD0_B461_1A60_0000);
const PIO2_3: f64 = f64::from_bits(0x3BA3_198A_2E00_0000);
const PIO2_3T: f64 = f64::from_bits(0x397B_839A_2520_49C1);

/// fdlibm's `__kernel_sin` (`S1…S6`) and `__kernel_cos` (`C1…C6`) minimax coefficients on
/// `[−π/4, π/4]` (error below one unit in the last place), as exact bit patterns.
const S: [f64; 6] = [
    f64::from_bits(0xBFC5_5555_5555_5549),
    f64::from_bits(0x3F81_1111_1110_F8A6),
    f64::from_bits(0xBF2A_01A0_19C1_61D5),
    f64::from_bits(0x3EC7_1DE3_57B1_FE7D),
    f64::from_bits(0xBE5A_E5E6_8A2B_9CEB),
    f64::from_bits(0x3DE5_D93A_5ACF_D57C),
];
const C: [f64; 6] = [
    f64::from_bits(0x3FA5_5555_5555_554C),
    f64::from_bits(0xBF56_C16C_16C1_5177),
    f64::from_bits(0x3EFA_01A0_19CB_1590),
    f64::from_bits(0xBE92_7E4F_809C_52AD),
    f64::from_bits(0x3E21_EE9E_BDB4_B1C4),
    f64::from_bits(0xBDA8_FAE9_BE88_38D4),
];

/// `(sin x, cos x)` per lane of each of `K` lane vectors, branch-free for `|x| ≤ 10⁶` (libm
/// beyond, with one test, one branch, for all `K` vectors): Cody–Waite reduction by `π/2` in
/// three parts, fdlibm's kernels on `[−π/4, π/4]`, quadrant by sign and swap. Agrees with libm
/// to about one unit in the last place (tested); each lane's result depends on its `x` alone.
#[inline(always)]
pub fn sin_cos_all<const N: usize, const K: usize>(x: [V<N>; K]) -> [(V<N>, V<N>); K] {
    let mut r = [(V([0.0; N]), V([0.0; N])); K];
    let mut far = false;
    for k in 0..K {
        r[k] = sin_cos_reduced(x[k]);
        for v in x[k].0 {
            far |= !reducible(v);
        }
    }
    if far {
        for k in 0..K {
            // By value, not by reference: a reference would keep the results in memory on
            // the hot path too (stored as vectors, reloaded in pieces: store-forwarding
            // stalls).
            let (sin, cos) = libm_lanes(x[k].0, r[k].0 .0, r[k].1 .0);
            r[k] = (V(sin), V(cos));
        }
    }
    r
}

/// [`sin_cos_all`] of one vector by the reduction alone (meaningless beyond `|x| = 10⁶` and for non-finite `x`).
#[inline(always)]
fn sin_cos_reduced<const N: usize>(x: V<N>) -> (V<N>, V<N>) {
    // q = round(x·2/π) by the 1.5·2^52 trick (exact for |x·2/π| < 2^51); its low bits are in
    // the sum's mantissa.
    const MAGIC: f64 = 6_755_399_441_055_744.0;
    let t = x * V::splat(std::f64::consts::FRAC_2_PI) + V::splat(MAGIC);
    let q = t - V::splat(MAGIC);
    let y = x
        - q * V::splat(PIO2_1)
        - q * V::splat(PIO2_2)
        - q * V::splat(PIO2_3)
        - q * V::splat(PIO2_3T);
    let z = y * y;
    let sr = V::splat(S[1])
        + z * (V::splat(S[2]) + z * (V::splat(S[3]) + z * (V::splat(S[4]) + z * V::splat(S[5]))));
    let s = y + z * y * (V::splat(S[0]) + z * sr);
    let cr = z
        * (V::splat(C[0])
            + z * (V::splat(C[1])
                + z * (V::splat(C[2])
                    + z * (V::splat(C[3]) + z * (V::splat(C[4]) + z * V::splat(C[5]))))));
    let hz = V::splat(0.5) * z;
    let w = V::splat(1.0) - hz;
    let c = w + (((V::splat(1.0) - w) - hz) + z * cr);
    let mut sin = s.0;
    let mut cos = c.0;
    for l in 0..N {
        // Branch-free in the quadrant q mod 4 (integer blends and sign flips, so that the
        // lanes vectorise): sin x = s, c, −s, −c and cos x = c, −s, −c, s.
        let quadrant = t.0[l].to_bits() & 3;
        let swap = 0u64.wrapping_sub(quadrant & 1);
        let (sb, cb) = (sin[l].to_bits(), cos[l].to_bits());
        let a = (sb & !swap) | (cb & swap);
        let b = (cb & !swap) | (sb & swap);
        sin[l] = f64::from_bits(a ^ ((quadrant & 2) << 62));
        cos[l] = f64::from_bits(b ^ (((quadrant + 1) & 2) << 62));
    }
    (V(sin), V(cos))
}

/// Within the reduction's range (false for NaN and infinities).
#[inline(always)]
fn reducible(x: f64) -> bool {
    x.abs() <= REDUCTION_LIMIT
}

/// The lanes beyond the reduction's range (or not finite) from libm.
#[cold]
#[inline(never)]
fn libm_lanes<const N: usize>(
    x: [f64; N],
    mut sin: [f64; N],
    mut cos: [f64; N],
) -> ([f64; N], [f64; N]) {
    for l in 0..N {
        if !reducible(x[l]) {
            (sin[l], cos[l]) = x[l].sin_cos();
        }
    }
    (sin, cos)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// [`sin_cos_all`] of one lane vector.
    fn sin_cos<const N: usize>(x: V<N>) -> (V<N>, V<N>) {
        let [r] = sin_cos_all([x]);
        r
    }

    fn ulps(a: f64, b: f64) -> f64 {
        (a - b).abs() / (f64::EPSILON * b.abs().max(f64::MIN_POSITIVE))
    }

    /// Against libm over a dense sweep, multiples of π/2 and large arguments: within 2 ulp
    /// relative, or 2 ulp of 1 absolute near the zeros.
    #[test]
    fn sin_cos_matches_libm() {
        let mut xs: Vec<f64> = (-200_000..=200_000).map(|i| i as f64 * 1.7e-4).collect();
        xs.extend((-64..=64).map(|k| k as f64 * std::f64::consts::FRAC_PI_2));
        xs.extend([
            0.0,
            -0.0,
            1e-300,
            5e-324,
            std::f64::consts::FRAC_PI_4,
            std::f64::consts::FRAC_PI_4.next_up(),
            999_999.9,
            1e6,
            1.5e6,
            1e20,
            -3e9,
        ]);
        let mut worst: f64 = 0.0;
        for chunk in xs.chunks(4) {
            let mut v = [0.0; 4];
            v[..chunk.len()].copy_from_slice(chunk);
            let (s, c) = sin_cos(V(v));
            for (l, &x) in chunk.iter().enumerate() {
                let (es, ec) = x.sin_cos();
                for (got, want) in [(s.0[l], es), (c.0[l], ec)] {
                    let e = ulps(got, want).min((got - want).abs() / f64::EPSILON);
                    worst = worst.max(e);
                    assert!(e <= 2.0, "x = {x}: {got} vs libm {want}");
                }
            }
        }
        assert!(worst > 0.0, "the polynomial should not be libm itself");
    }

    /// Several vectors at once give the bits of one at a time, also when only one lane of one
    /// of them needs libm (the shared branch taken for all).
    #[test]
    fn all_at_once_equals_one_by_one() {
        for far in [0.5, 3.0e7, f64::NAN, f64::INFINITY] {
            let a = V([0.1, -2.0, 7.5, 1e5]);
            let b = V([far, 0.3, -0.0, 3.0]);
            let c = V([-1e-300, 123.0, 0.7, -6.0]);
            let all = sin_cos_all([a, b, c]);
            for (k, v) in [a, b, c].into_iter().enumerate() {
                let one = sin_cos(v);
                for l in 0..4 {
                    assert_eq!(
                        all[k].0 .0[l].to_bits(),
                        one.0 .0[l].to_bits(),
                        "{far} {k} {l}"
                    );
                    assert_eq!(
                        all[k].1 .0[l].to_bits(),
                        one.1 .0[l].to_bits(),
                        "{far} {k} {l}"
                    );
                }
            }
            if !reducible(far) {
                let (es, ec) = far.sin_cos();
                assert_eq!(all[1].0 .0[0].to_bits(), es.to_bits(), "{far}");
                assert_eq!(all[1].1 .0[0].to_bits(), ec.to_bits(), "{far}");
            }
        }
    }

    /// One lane and four lanes give the same bits.
    #[test]
    fn widths_agree() {
        for i in 0..1000 {
            let x = [
                i as f64 * 0.37 - 150.0,
                i as f64 * 1e-3,
                -(i as f64) * 2.1,
                i as f64 * 91.0,
            ];
            let (s4, c4) = sin_cos(V(x));
            for l in 0..4 {
                let (s1, c1) = sin_cos(V([x[l]]));
                assert_eq!(s1.0[0].to_bits(), s4.0[l].to_bits());
                assert_eq!(c1.0[0].to_bits(), c4.0[l].to_bits());
            }
        }
    }
}
