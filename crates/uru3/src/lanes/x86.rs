//! The x86 vector units of [`super::Simd`]: SSE2 and AVX2 by one macro (full-width compare
//! masks, the same operations by their intrinsics of each width), AVX-512 by hand (`__mmask8`
//! masks). Their own file: each is the same list of operations spelled in its intrinsics, and
//! the soundness argument of the parent module covers them all.

use super::Simd;
use std::arch::x86_64::*;

/// SSE2: 2 lanes (the x86-64 baseline).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Sse2;
/// AVX2: 4 lanes.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Avx2;
/// AVX-512 (F, DQ, VL): 8 lanes, `__mmask8` masks.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Avx512;

// SAFETY (every `unsafe` block below): the unit's instructions exist on this CPU (the parent
// doc: generic code runs with a unit only where the CPU was checked to have it); loads
// and stores are bounds-checked first.
macro_rules! full_mask_unit {
    ($unit:ident, $f:ty, $lanes:expr, $detect:expr,
     set1 = $set1:ident, add = $add:ident, sub = $sub:ident, mul = $mul:ident,
     div = $div:ident, sqrt = $sqrt:ident, min = $min:ident, max = $max:ident,
     and = $and:ident, andnot = $andnot:ident, or = $or:ident, xor = $xor:ident,
     cmp = ($($cmp:tt)*), movemask = $movemask:ident, all = $allbits:expr,
     loadu = $loadu:ident, storeu = $storeu:ident,
     cast_i = $cast_i:ident, cast_f = $cast_f:ident, set1_i = $set1_i:ident,
     iand = $iand:ident, iandnot = $iandnot:ident, ior = $ior:ident, ixor = $ixor:ident,
     slli = $slli:ident, iadd = $iadd:ident, isub = $isub:ident, izero = $izero:ident) => {
        impl Simd for $unit {
            type F = $f;
            type M = $f;
            const LANES: usize = $lanes;
            fn available() -> bool {
                $detect
            }
            #[inline(always)]
            fn splat(x: f64) -> $f {
                unsafe { $set1(x) }
            }
            #[inline(always)]
            fn add(a: $f, b: $f) -> $f {
                unsafe { $add(a, b) }
            }
            #[inline(always)]
            fn sub(a: $f, b: $f) -> $f {
                unsafe { $sub(a, b) }
            }
            #[inline(always)]
            fn mul(a: $f, b: $f) -> $f {
                unsafe { $mul(a, b) }
            }
            #[inline(always)]
            fn div(a: $f, b: $f) -> $f {
                unsafe { $div(a, b) }
            }
            #[inline(always)]
            fn sqrt(a: $f) -> $f {
                unsafe { $sqrt(a) }
            }
            #[inline(always)]
            fn abs(a: $f) -> $f {
                unsafe { $andnot($set1(-0.0), a) }
            }
            #[inline(always)]
            fn neg(a: $f) -> $f {
                unsafe { $xor(a, $set1(-0.0)) }
            }
            #[inline(always)]
            fn min(a: $f, b: $f) -> $f {
                // `a < b ? a : b` (the instruction returns the second operand when the
                // comparison is false, NaN and equal zeros included).
                unsafe { $min(a, b) }
            }
            #[inline(always)]
            fn max(a: $f, b: $f) -> $f {
                unsafe { $max(a, b) }
            }
            #[inline(always)]
            fn lt(a: $f, b: $f) -> $f {
                full_mask_unit!(@cmp $($cmp)*, lt, a, b)
            }
            #[inline(always)]
            fn le(a: $f, b: $f) -> $f {
                full_mask_unit!(@cmp $($cmp)*, le, a, b)
            }
            #[inline(always)]
            fn gt(a: $f, b: $f) -> $f {
                full_mask_unit!(@cmp $($cmp)*, gt, a, b)
            }
            #[inline(always)]
            fn eq(a: $f, b: $f) -> $f {
                full_mask_unit!(@cmp $($cmp)*, eq, a, b)
            }
            #[inline(always)]
            fn and(a: $f, b: $f) -> $f {
                unsafe { $and(a, b) }
            }
            #[inline(always)]
            fn or(a: $f, b: $f) -> $f {
                unsafe { $or(a, b) }
            }
            #[inline(always)]
            fn not(a: $f) -> $f {
                unsafe { $xor(a, $cast_f($set1_i(-1))) }
            }
            #[inline(always)]
            fn all(m: $f) -> bool {
                unsafe { $movemask(m) == $allbits }
            }
            #[inline(always)]
            fn select(m: $f, a: $f, b: $f) -> $f {
                unsafe { $or($and(m, a), $andnot(m, b)) }
            }
            #[inline(always)]
            fn load(s: &[f64]) -> $f {
                let s = &s[..$lanes];
                unsafe { $loadu(s.as_ptr()) }
            }
            #[inline(always)]
            fn store(v: $f, out: &mut [f64]) {
                let out = &mut out[..$lanes];
                unsafe { $storeu(out.as_mut_ptr(), v) }
            }
            #[inline(always)]
            fn quadrant(t: $f, s: $f, c: $f) -> ($f, $f) {
                unsafe {
                    let (q, one) = ($iand($cast_i(t), $set1_i(3)), $set1_i(1));
                    let swap = $isub($izero(), $iand(q, one));
                    let (sb, cb) = ($cast_i(s), $cast_i(c));
                    let a = $ior($iandnot(swap, sb), $iand(cb, swap));
                    let b = $ior($iandnot(swap, cb), $iand(sb, swap));
                    let two = $set1_i(2);
                    let sin = $ixor(a, $slli::<62>($iand(q, two)));
                    let cos = $ixor(b, $slli::<62>($iand($iadd(q, one), two)));
                    ($cast_f(sin), $cast_f(cos))
                }
            }
        }
    };
    (@cmp sse, lt, $a:ident, $b:ident) => { unsafe { _mm_cmplt_pd($a, $b) } };
    (@cmp sse, le, $a:ident, $b:ident) => { unsafe { _mm_cmple_pd($a, $b) } };
    (@cmp sse, gt, $a:ident, $b:ident) => { unsafe { _mm_cmpgt_pd($a, $b) } };
    (@cmp sse, eq, $a:ident, $b:ident) => { unsafe { _mm_cmpeq_pd($a, $b) } };
    (@cmp avx, lt, $a:ident, $b:ident) => { unsafe { _mm256_cmp_pd::<_CMP_LT_OQ>($a, $b) } };
    (@cmp avx, le, $a:ident, $b:ident) => { unsafe { _mm256_cmp_pd::<_CMP_LE_OQ>($a, $b) } };
    (@cmp avx, gt, $a:ident, $b:ident) => { unsafe { _mm256_cmp_pd::<_CMP_GT_OQ>($a, $b) } };
    (@cmp avx, eq, $a:ident, $b:ident) => { unsafe { _mm256_cmp_pd::<_CMP_EQ_OQ>($a, $b) } };
}

full_mask_unit!(
    Sse2,
    __m128d,
    2,
    true,
    set1 = _mm_set1_pd,
    add = _mm_add_pd,
    sub = _mm_sub_pd,
    mul = _mm_mul_pd,
    div = _mm_div_pd,
    sqrt = _mm_sqrt_pd,
    min = _mm_min_pd,
    max = _mm_max_pd,
    and = _mm_and_pd,
    andnot = _mm_andnot_pd,
    or = _mm_or_pd,
    xor = _mm_xor_pd,
    cmp = (sse),
    movemask = _mm_movemask_pd,
    all = 0b11,
    loadu = _mm_loadu_pd,
    storeu = _mm_storeu_pd,
    cast_i = _mm_castpd_si128,
    cast_f = _mm_castsi128_pd,
    set1_i = _mm_set1_epi64x,
    iand = _mm_and_si128,
    iandnot = _mm_andnot_si128,
    ior = _mm_or_si128,
    ixor = _mm_xor_si128,
    slli = _mm_slli_epi64,
    iadd = _mm_add_epi64,
    isub = _mm_sub_epi64,
    izero = _mm_setzero_si128
);

full_mask_unit!(
    Avx2,
    __m256d,
    4,
    std::arch::is_x86_feature_detected!("avx2"),
    set1 = _mm256_set1_pd,
    add = _mm256_add_pd,
    sub = _mm256_sub_pd,
    mul = _mm256_mul_pd,
    div = _mm256_div_pd,
    sqrt = _mm256_sqrt_pd,
    min = _mm256_min_pd,
    max = _mm256_max_pd,
    and = _mm256_and_pd,
    andnot = _mm256_andnot_pd,
    or = _mm256_or_pd,
    xor = _mm256_xor_pd,
    cmp = (avx),
    movemask = _mm256_movemask_pd,
    all = 0b1111,
    loadu = _mm256_loadu_pd,
    storeu = _mm256_storeu_pd,
    cast_i = _mm256_castpd_si256,
    cast_f = _mm256_castsi256_pd,
    set1_i = _mm256_set1_epi64x,
    iand = _mm256_and_si256,
    iandnot = _mm256_andnot_si256,
    ior = _mm256_or_si256,
    ixor = _mm256_xor_si256,
    slli = _mm256_slli_epi64,
    iadd = _mm256_add_epi64,
    isub = _mm256_sub_epi64,
    izero = _mm256_setzero_si256
);

impl Simd for Avx512 {
    type F = __m512d;
    type M = __mmask8;
    const LANES: usize = 8;
    fn available() -> bool {
        std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512dq")
            && std::arch::is_x86_feature_detected!("avx512vl")
    }
    #[inline(always)]
    fn splat(x: f64) -> __m512d {
        unsafe { _mm512_set1_pd(x) }
    }
    #[inline(always)]
    fn add(a: __m512d, b: __m512d) -> __m512d {
        unsafe { _mm512_add_pd(a, b) }
    }
    #[inline(always)]
    fn sub(a: __m512d, b: __m512d) -> __m512d {
        unsafe { _mm512_sub_pd(a, b) }
    }
    #[inline(always)]
    fn mul(a: __m512d, b: __m512d) -> __m512d {
        unsafe { _mm512_mul_pd(a, b) }
    }
    #[inline(always)]
    fn div(a: __m512d, b: __m512d) -> __m512d {
        unsafe { _mm512_div_pd(a, b) }
    }
    #[inline(always)]
    fn sqrt(a: __m512d) -> __m512d {
        unsafe { _mm512_sqrt_pd(a) }
    }
    #[inline(always)]
    fn abs(a: __m512d) -> __m512d {
        unsafe { _mm512_andnot_pd(_mm512_set1_pd(-0.0), a) }
    }
    #[inline(always)]
    fn neg(a: __m512d) -> __m512d {
        unsafe { _mm512_xor_pd(a, _mm512_set1_pd(-0.0)) }
    }
    #[inline(always)]
    fn min(a: __m512d, b: __m512d) -> __m512d {
        unsafe { _mm512_min_pd(a, b) }
    }
    #[inline(always)]
    fn max(a: __m512d, b: __m512d) -> __m512d {
        unsafe { _mm512_max_pd(a, b) }
    }
    #[inline(always)]
    fn lt(a: __m512d, b: __m512d) -> __mmask8 {
        unsafe { _mm512_cmp_pd_mask::<_CMP_LT_OQ>(a, b) }
    }
    #[inline(always)]
    fn le(a: __m512d, b: __m512d) -> __mmask8 {
        unsafe { _mm512_cmp_pd_mask::<_CMP_LE_OQ>(a, b) }
    }
    #[inline(always)]
    fn gt(a: __m512d, b: __m512d) -> __mmask8 {
        unsafe { _mm512_cmp_pd_mask::<_CMP_GT_OQ>(a, b) }
    }
    #[inline(always)]
    fn eq(a: __m512d, b: __m512d) -> __mmask8 {
        unsafe { _mm512_cmp_pd_mask::<_CMP_EQ_OQ>(a, b) }
    }
    #[inline(always)]
    fn and(a: __mmask8, b: __mmask8) -> __mmask8 {
        a & b
    }
    #[inline(always)]
    fn or(a: __mmask8, b: __mmask8) -> __mmask8 {
        a | b
    }
    #[inline(always)]
    fn not(a: __mmask8) -> __mmask8 {
        !a
    }
    #[inline(always)]
    fn all(m: __mmask8) -> bool {
        m == 0xFF
    }
    #[inline(always)]
    fn select(m: __mmask8, a: __m512d, b: __m512d) -> __m512d {
        // The blend takes its second operand where the mask is set.
        unsafe { _mm512_mask_blend_pd(m, b, a) }
    }
    #[inline(always)]
    fn load(s: &[f64]) -> __m512d {
        let s = &s[..8];
        unsafe { _mm512_loadu_pd(s.as_ptr()) }
    }
    #[inline(always)]
    fn store(v: __m512d, out: &mut [f64]) {
        let out = &mut out[..8];
        unsafe { _mm512_storeu_pd(out.as_mut_ptr(), v) }
    }
    #[inline(always)]
    fn quadrant(t: __m512d, s: __m512d, c: __m512d) -> (__m512d, __m512d) {
        unsafe {
            let q = _mm512_and_si512(_mm512_castpd_si512(t), _mm512_set1_epi64(3));
            let one = _mm512_set1_epi64(1);
            let swap = _mm512_sub_epi64(_mm512_setzero_si512(), _mm512_and_si512(q, one));
            let (sb, cb) = (_mm512_castpd_si512(s), _mm512_castpd_si512(c));
            let a = _mm512_or_si512(_mm512_andnot_si512(swap, sb), _mm512_and_si512(cb, swap));
            let b = _mm512_or_si512(_mm512_andnot_si512(swap, cb), _mm512_and_si512(sb, swap));
            let two = _mm512_set1_epi64(2);
            let sin = _mm512_xor_si512(a, _mm512_slli_epi64::<62>(_mm512_and_si512(q, two)));
            let cos = _mm512_xor_si512(
                b,
                _mm512_slli_epi64::<62>(_mm512_and_si512(_mm512_add_epi64(q, one), two)),
            );
            (_mm512_castsi512_pd(sin), _mm512_castsi512_pd(cos))
        }
    }
}
