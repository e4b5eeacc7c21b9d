//! Poses side by side: a lane vector of `f64` over one vector unit ([`Simd`]: one lane, SSE2,
//! AVX2 or AVX-512), its masks, and a branch-free `sin_cos` on it ([`sin_cos_all`]), for the
//! batch kernel ([`crate::eval::kernel`]) and the one-pose worst case
//! ([`crate::accuracy::worst_case`]).
//!
//! Why by hand: the kernel must give the same bits on one pose and on groups of 2, 4 or 8,
//! every path chosen at run time from the CPU while the binary stays portable. That needs each
//! operation pinned to one IEEE-754 rule on every path: no fused multiply-add (Rust never
//! contracts to one), `min`/`max` as `a < b ? a : b` / `a > b ? a : b` (the rule of `minpd` and
//! `maxpd`, which `f64::min`/`max` — what portable-SIMD crates' one-lane fallbacks use — do not
//! follow for NaN and signed zeros), selects and sign flips as bit operations. The kernel needs
//! about twenty such operations; they are written here over `core::arch` in explicit vector
//! registers (`__m128d`, `__m256d`, `__m512d` and `__mmask8`), so that LLVM keeps every value
//! in one register instead of re-vectorising `[f64; N]` arrays (which spilled and scalarised
//! much of the kernel: PERFORMANCE.md).
//!
//! Soundness: the x86 types' operations call intrinsics of their instruction set. Code generic
//! over [`Simd`] runs with such a type only inside a function compiled for that instruction
//! set and called after the CPU was checked to have it (`eval::kernel`'s dispatch, the one
//! place that chooses a type); [`Simd::available`] is that check.

// Lane loops index several arrays by the lane number; iterators would hide that.
#![allow(clippy::needless_range_loop)]

use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// The most lanes of any [`Simd`] (AVX-512: 8).
pub(crate) const MAX_LANES: usize = 8;

/// One vector unit: its register of `f64` lanes (`F`), its lane mask (`M`) and the IEEE
/// operations the kernel uses, each with one rule on every unit (module doc).
pub(crate) trait Simd: Copy + 'static {
    /// `LANES` `f64`.
    type F: Copy;
    /// `LANES` booleans.
    type M: Copy;
    /// Lanes per register.
    const LANES: usize;
    /// Whether this CPU has the unit.
    fn available() -> bool;
    fn splat(x: f64) -> Self::F;
    fn add(a: Self::F, b: Self::F) -> Self::F;
    fn sub(a: Self::F, b: Self::F) -> Self::F;
    fn mul(a: Self::F, b: Self::F) -> Self::F;
    fn div(a: Self::F, b: Self::F) -> Self::F;
    /// Correctly rounded square root.
    fn sqrt(a: Self::F) -> Self::F;
    /// The sign bit cleared.
    fn abs(a: Self::F) -> Self::F;
    /// The sign bit flipped.
    fn neg(a: Self::F) -> Self::F;
    /// `a < b ? a : b`.
    fn min(a: Self::F, b: Self::F) -> Self::F;
    /// `a > b ? a : b`.
    fn max(a: Self::F, b: Self::F) -> Self::F;
    /// `a < b` (false if either is NaN), and so on.
    fn lt(a: Self::F, b: Self::F) -> Self::M;
    fn le(a: Self::F, b: Self::F) -> Self::M;
    fn gt(a: Self::F, b: Self::F) -> Self::M;
    fn eq(a: Self::F, b: Self::F) -> Self::M;
    fn and(a: Self::M, b: Self::M) -> Self::M;
    fn or(a: Self::M, b: Self::M) -> Self::M;
    fn not(a: Self::M) -> Self::M;
    /// Whether every lane is set.
    fn all(m: Self::M) -> bool;
    /// `m ? a : b` per lane.
    fn select(m: Self::M, a: Self::F, b: Self::F) -> Self::F;
    /// The first `LANES` values of `s` (at least that long).
    fn load(s: &[f64]) -> Self::F;
    /// Into the first `LANES` places of `out` (at least that long).
    fn store(v: Self::F, out: &mut [f64]);
    /// `sin x` and `cos x` from `s = sin y`, `c = cos y` of the reduced argument and the
    /// quadrant `q mod 4` held in the low bits of `t`'s pattern: `sin x = s, c, −s, −c`,
    /// `cos x = c, −s, −c, s`, by integer blends and sign flips on the bit patterns.
    fn quadrant(t: Self::F, s: Self::F, c: Self::F) -> (Self::F, Self::F);
}

/// One lane: the one-pose path and the reference of every other unit.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Scalar;

impl Simd for Scalar {
    type F = f64;
    type M = bool;
    const LANES: usize = 1;
    fn available() -> bool {
        true
    }
    #[inline(always)]
    fn splat(x: f64) -> f64 {
        x
    }
    #[inline(always)]
    fn add(a: f64, b: f64) -> f64 {
        a + b
    }
    #[inline(always)]
    fn sub(a: f64, b: f64) -> f64 {
        a - b
    }
    #[inline(always)]
    fn mul(a: f64, b: f64) -> f64 {
        a * b
    }
    #[inline(always)]
    fn div(a: f64, b: f64) -> f64 {
        a / b
    }
    #[inline(always)]
    fn sqrt(a: f64) -> f64 {
        a.sqrt()
    }
    #[inline(always)]
    fn abs(a: f64) -> f64 {
        a.abs()
    }
    #[inline(always)]
    fn neg(a: f64) -> f64 {
        -a
    }
    #[inline(always)]
    fn min(a: f64, b: f64) -> f64 {
        if a < b {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn max(a: f64, b: f64) -> f64 {
        if a > b {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn lt(a: f64, b: f64) -> bool {
        a < b
    }
    #[inline(always)]
    fn le(a: f64, b: f64) -> bool {
        a <= b
    }
    #[inline(always)]
    fn gt(a: f64, b: f64) -> bool {
        a > b
    }
    #[inline(always)]
    fn eq(a: f64, b: f64) -> bool {
        a == b
    }
    #[inline(always)]
    fn and(a: bool, b: bool) -> bool {
        a & b
    }
    #[inline(always)]
    fn or(a: bool, b: bool) -> bool {
        a | b
    }
    #[inline(always)]
    fn not(a: bool) -> bool {
        !a
    }
    #[inline(always)]
    fn all(m: bool) -> bool {
        m
    }
    #[inline(always)]
    fn select(m: bool, a: f64, b: f64) -> f64 {
        if m {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn load(s: &[f64]) -> f64 {
        s[0]
    }
    #[inline(always)]
    fn store(v: f64, out: &mut [f64]) {
        out[0] = v;
    }
    #[inline(always)]
    fn quadrant(t: f64, s: f64, c: f64) -> (f64, f64) {
        let q = t.to_bits() & 3;
        let swap = 0u64.wrapping_sub(q & 1);
        let (sb, cb) = (s.to_bits(), c.to_bits());
        let a = (sb & !swap) | (cb & swap);
        let b = (cb & !swap) | (sb & swap);
        (
            f64::from_bits(a ^ ((q & 2) << 62)),
            f64::from_bits(b ^ (((q + 1) & 2) << 62)),
        )
    }
}

/// The x86 units: SSE2 and AVX2 by one macro (full-width compare masks, the same operations
/// by their intrinsics of each width), AVX-512 by hand (`__mmask8` masks).
#[cfg(target_arch = "x86_64")]
mod x86;
#[cfg(target_arch = "x86_64")]
pub(crate) use x86::{Avx2, Avx512, Sse2};

/// `S::LANES` values of `f64`, in one register of `S`.
#[derive(Clone, Copy)]
pub(crate) struct V<S: Simd>(S::F);

/// `S::LANES` booleans.
#[derive(Clone, Copy)]
pub(crate) struct Mask<S: Simd>(S::M);

macro_rules! binary {
    ($tr:ident, $f:ident) => {
        impl<S: Simd> $tr for V<S> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                V(S::$f(self.0, o.0))
            }
        }
    };
}
binary!(Add, add);
binary!(Sub, sub);
binary!(Mul, mul);
binary!(Div, div);

impl<S: Simd> Neg for V<S> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        V(S::neg(self.0))
    }
}

impl<S: Simd> V<S> {
    /// Every lane `v`.
    #[inline(always)]
    pub(crate) fn splat(v: f64) -> Self {
        V(S::splat(v))
    }
    /// The first `S::LANES` values of `s`.
    #[inline(always)]
    pub(crate) fn load(s: &[f64]) -> Self {
        V(S::load(s))
    }
    /// `s` (at most `S::LANES` values), the other lanes zero (a padded last group).
    #[inline(always)]
    pub(crate) fn load_padded(s: &[f64]) -> Self {
        let mut v = [0.0; MAX_LANES];
        v[..s.len()].copy_from_slice(s);
        V(S::load(&v))
    }
    /// Into the first `S::LANES` places of `out` (at least that long), as one register.
    #[inline(always)]
    pub(crate) fn store(self, out: &mut [f64]) {
        S::store(self.0, out)
    }
    /// The lanes, in the first `S::LANES` places (the rest zero).
    #[inline(always)]
    pub(crate) fn to_array(self) -> [f64; MAX_LANES] {
        let mut a = [0.0; MAX_LANES];
        S::store(self.0, &mut a);
        a
    }
    /// Square root (IEEE, correctly rounded).
    #[inline(always)]
    pub(crate) fn sqrt(self) -> Self {
        V(S::sqrt(self.0))
    }
    /// Absolute value.
    #[inline(always)]
    pub(crate) fn abs(self) -> Self {
        V(S::abs(self.0))
    }
    /// `a > b ? a : b` per lane (the same rule on every unit).
    #[inline(always)]
    pub(crate) fn max(self, o: Self) -> Self {
        V(S::max(self.0, o.0))
    }
    /// `a < b ? a : b` per lane.
    #[inline(always)]
    pub(crate) fn min(self, o: Self) -> Self {
        V(S::min(self.0, o.0))
    }
    /// `a < b` per lane (false for NaN).
    #[inline(always)]
    pub(crate) fn lt(self, o: Self) -> Mask<S> {
        Mask(S::lt(self.0, o.0))
    }
    /// `a <= b` per lane.
    #[inline(always)]
    pub(crate) fn le(self, o: Self) -> Mask<S> {
        Mask(S::le(self.0, o.0))
    }
    /// `a > b` per lane.
    #[inline(always)]
    pub(crate) fn gt(self, o: Self) -> Mask<S> {
        Mask(S::gt(self.0, o.0))
    }
    /// `a == b` per lane.
    #[inline(always)]
    pub(crate) fn eq(self, o: Self) -> Mask<S> {
        Mask(S::eq(self.0, o.0))
    }
}

impl<S: Simd> Mask<S> {
    /// `self ? a : b` per lane.
    #[inline(always)]
    pub(crate) fn select(self, a: V<S>, b: V<S>) -> V<S> {
        V(S::select(self.0, a.0, b.0))
    }
    /// Whether every lane is set.
    #[inline(always)]
    pub(crate) fn all(self) -> bool {
        S::all(self.0)
    }
}

impl<S: Simd> BitAnd for Mask<S> {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        Mask(S::and(self.0, o.0))
    }
}

impl<S: Simd> BitOr for Mask<S> {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        Mask(S::or(self.0, o.0))
    }
}

impl<S: Simd> Not for Mask<S> {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        Mask(S::not(self.0))
    }
}

/// A 3-vector of lanes.
pub(crate) type V3<S> = [V<S>; 3];

#[inline(always)]
pub(crate) fn cross<S: Simd>(a: V3<S>, b: V3<S>) -> V3<S> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline(always)]
pub(crate) fn dot<S: Simd>(a: V3<S>, b: V3<S>) -> V<S> {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// `a + b`.
#[inline(always)]
pub(crate) fn add3<S: Simd>(a: V3<S>, b: V3<S>) -> V3<S> {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// `a − b`.
#[inline(always)]
pub(crate) fn sub3<S: Simd>(a: V3<S>, b: V3<S>) -> V3<S> {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `s a`.
#[inline(always)]
pub(crate) fn scale<S: Simd>(s: V<S>, a: V3<S>) -> V3<S> {
    [s * a[0], s * a[1], s * a[2]]
}

/// A constant 3-vector in every lane.
#[inline(always)]
pub(crate) fn splat3<S: Simd>(a: [f64; 3]) -> V3<S> {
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
const KS: [f64; 6] = [
    f64::from_bits(0xBFC5_5555_5555_5549),
    f64::from_bits(0x3F81_1111_1110_F8A6),
    f64::from_bits(0xBF2A_01A0_19C1_61D5),
    f64::from_bits(0x3EC7_1DE3_57B1_FE7D),
    f64::from_bits(0xBE5A_E5E6_8A2B_9CEB),
    f64::from_bits(0x3DE5_D93A_5ACF_D57C),
];
const KC: [f64; 6] = [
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
pub(crate) fn sin_cos_all<S: Simd, const K: usize>(x: [V<S>; K]) -> [(V<S>, V<S>); K] {
    let zero = V::splat(0.0);
    let mut r = [(zero, zero); K];
    let mut near = true;
    for k in 0..K {
        r[k] = sin_cos_reduced(x[k]);
        // False for NaN and infinities.
        near &= x[k].abs().le(V::splat(REDUCTION_LIMIT)).all();
    }
    if !near {
        for k in 0..K {
            // By value, not by reference: a reference would keep the results in memory on
            // the hot path too (stored as vectors, reloaded in pieces: store-forwarding
            // stalls).
            let (sin, cos) = libm_lanes(
                x[k].to_array(),
                r[k].0.to_array(),
                r[k].1.to_array(),
                S::LANES,
            );
            r[k] = (V::load(&sin), V::load(&cos));
        }
    }
    r
}

/// [`sin_cos_all`] of one vector by the reduction alone (meaningless beyond `|x| = 10⁶` and for non-finite `x`).
#[inline(always)]
fn sin_cos_reduced<S: Simd>(x: V<S>) -> (V<S>, V<S>) {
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
    let sr = V::splat(KS[1])
        + z * (V::splat(KS[2])
            + z * (V::splat(KS[3]) + z * (V::splat(KS[4]) + z * V::splat(KS[5]))));
    let s = y + z * y * (V::splat(KS[0]) + z * sr);
    let cr = z
        * (V::splat(KC[0])
            + z * (V::splat(KC[1])
                + z * (V::splat(KC[2])
                    + z * (V::splat(KC[3]) + z * (V::splat(KC[4]) + z * V::splat(KC[5]))))));
    let hz = V::splat(0.5) * z;
    let w = V::splat(1.0) - hz;
    let c = w + (((V::splat(1.0) - w) - hz) + z * cr);
    // Branch-free in the quadrant q mod 4: sin x = s, c, −s, −c and cos x = c, −s, −c, s.
    let (sin, cos) = S::quadrant(t.0, s.0, c.0);
    (V(sin), V(cos))
}

/// Within the reduction's range (false for NaN and infinities).
#[inline(always)]
fn reducible(x: f64) -> bool {
    x.abs() <= REDUCTION_LIMIT
}

/// The lanes (the first `lanes` of each array) beyond the reduction's range (or not finite)
/// from libm.
#[cold]
#[inline(never)]
fn libm_lanes(
    x: [f64; MAX_LANES],
    mut sin: [f64; MAX_LANES],
    mut cos: [f64; MAX_LANES],
    lanes: usize,
) -> ([f64; MAX_LANES], [f64; MAX_LANES]) {
    for l in 0..lanes {
        if !reducible(x[l]) {
            (sin[l], cos[l]) = x[l].sin_cos();
        }
    }
    (sin, cos)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// [`sin_cos_all`] of `x` (up to `S::LANES` values, padded with zeros) on unit `S`.
    fn sin_cos<S: Simd>(x: &[f64]) -> ([f64; MAX_LANES], [f64; MAX_LANES]) {
        let [(s, c)] = sin_cos_all([V::<S>::load_padded(x)]);
        (s.to_array(), c.to_array())
    }

    fn ulps(a: f64, b: f64) -> f64 {
        (a - b).abs() / (f64::EPSILON * b.abs().max(f64::MIN_POSITIVE))
    }

    /// Runs `check::<S>()` on every unit this CPU has.
    macro_rules! every_unit {
        ($check:ident) => {{
            $check::<Scalar>();
            #[cfg(target_arch = "x86_64")]
            {
                $check::<Sse2>();
                if Avx2::available() {
                    $check::<Avx2>();
                }
                if Avx512::available() {
                    $check::<Avx512>();
                }
            }
        }};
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
        for &x in &xs {
            let (s, c) = sin_cos::<Scalar>(&[x]);
            let (es, ec) = x.sin_cos();
            for (got, want) in [(s[0], es), (c[0], ec)] {
                let e = ulps(got, want).min((got - want).abs() / f64::EPSILON);
                worst = worst.max(e);
                assert!(e <= 2.0, "x = {x}: {got} vs libm {want}");
            }
        }
        assert!(worst > 0.0, "the polynomial should not be libm itself");
    }

    /// Several vectors at once give the bits of one at a time, also when only one lane of one
    /// of them needs libm (the shared branch taken for all), on every unit.
    #[test]
    fn all_at_once_equals_one_by_one() {
        fn check<S: Simd>() {
            for far in [0.5, 3.0e7, f64::NAN, f64::INFINITY] {
                let a = [0.1, -2.0, 7.5, 1e5, 0.25, -0.5, 2.0, 40.0];
                let b = [far, 0.3, -0.0, 3.0, -7.0, 1e-9, 5.0, -1e3];
                let c = [-1e-300, 123.0, 0.7, -6.0, 8.5, 0.0, -2.5, 9.0];
                let v = |x: &[f64; 8]| V::<S>::load(x);
                let all = sin_cos_all([v(&a), v(&b), v(&c)]);
                for (k, x) in [a, b, c].iter().enumerate() {
                    let (s, c) = sin_cos::<S>(&x[..S::LANES]);
                    let (sa, ca) = (all[k].0.to_array(), all[k].1.to_array());
                    for l in 0..S::LANES {
                        assert_eq!(sa[l].to_bits(), s[l].to_bits(), "{far} {k} {l}");
                        assert_eq!(ca[l].to_bits(), c[l].to_bits(), "{far} {k} {l}");
                    }
                }
                if !reducible(far) {
                    let (es, ec) = far.sin_cos();
                    assert_eq!(all[1].0.to_array()[0].to_bits(), es.to_bits(), "{far}");
                    assert_eq!(all[1].1.to_array()[0].to_bits(), ec.to_bits(), "{far}");
                }
            }
        }
        every_unit!(check);
    }

    /// Every unit gives the bits of one lane, in every lane (quadrants, signs, far lanes).
    #[test]
    fn widths_agree() {
        fn check<S: Simd>() {
            for i in 0..1000 {
                let f = i as f64;
                let x = [
                    f * 0.37 - 150.0,
                    f * 1e-3,
                    -f * 2.1,
                    f * 91.0,
                    f * std::f64::consts::FRAC_PI_2,
                    -f * 0.785,
                    f * 1e4 + 3e6 * (i % 7 == 0) as u8 as f64,
                    -f * 1e-7,
                ];
                let (s, c) = sin_cos::<S>(&x[..S::LANES]);
                for l in 0..S::LANES {
                    let (s1, c1) = sin_cos::<Scalar>(&x[l..l + 1]);
                    assert_eq!(s1[0].to_bits(), s[l].to_bits(), "{i} {l}");
                    assert_eq!(c1[0].to_bits(), c[l].to_bits(), "{i} {l}");
                }
            }
        }
        every_unit!(check);
    }

    /// Each operation gives one lane's bits in every lane on every unit, NaN, infinities and
    /// signed zeros included (min/max, compares and selects by the documented rule).
    #[test]
    // The expected values spell out the mask expressions term by term.
    #[allow(clippy::double_comparisons, clippy::neg_cmp_op_on_partial_ord)]
    fn operations_agree_with_one_lane() {
        type Op = fn(f64, f64) -> f64;
        fn check<S: Simd>() {
            let special = [
                0.0,
                -0.0,
                1.0,
                -2.5,
                f64::NAN,
                f64::INFINITY,
                f64::NEG_INFINITY,
                5e-324,
                1e300,
                -3.0,
            ];
            let n = S::LANES;
            let pairs: Vec<(f64, f64)> = special
                .iter()
                .flat_map(|&a| special.iter().map(move |&b| (a, b)))
                .collect();
            for group in pairs.chunks(n) {
                let a: Vec<f64> = group.iter().map(|p| p.0).collect();
                let b: Vec<f64> = group.iter().map(|p| p.1).collect();
                let (va, vb) = (V::<S>::load_padded(&a), V::<S>::load_padded(&b));
                let ops: [(V<S>, Op); 10] = [
                    (va + vb, |a, b| a + b),
                    (va - vb, |a, b| a - b),
                    (va * vb, |a, b| a * b),
                    (va / vb, |a, b| a / b),
                    (va.sqrt(), |a, _| a.sqrt()),
                    (va.abs(), |a, _| a.abs()),
                    (-va, |a, _| -a),
                    (va.min(vb), |a, b| if a < b { a } else { b }),
                    (va.max(vb), |a, b| if a > b { a } else { b }),
                    (
                        (va.lt(vb) | va.eq(vb)).select(va, vb)
                            - (va.gt(vb) & !va.le(vb)).select(vb, va),
                        |a, b| {
                            let x = if a < b || a == b { a } else { b };
                            let y = if a > b && !(a <= b) { b } else { a };
                            x - y
                        },
                    ),
                ];
                for (k, (v, f)) in ops.iter().enumerate() {
                    let got = v.to_array();
                    for l in 0..group.len() {
                        let want = f(a[l], b[l]);
                        assert_eq!(
                            got[l].to_bits(),
                            want.to_bits(),
                            "op {k}: {} {}",
                            a[l],
                            b[l]
                        );
                    }
                }
            }
        }
        every_unit!(check);
    }
}
