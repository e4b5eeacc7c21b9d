//! This CPU's double-precision peak on one thread, measured with independent accumulator
//! chains on the widest vector unit it has (AVX-512, else AVX2 + FMA, else SSE2): once with
//! separate multiplies and adds (half the chains `p ← p·m`, half `s ← s + a`, one flop per
//! lane each) and once with fused multiply-adds (`f ← f·m + a`, two flops per lane); and the
//! divider's throughput: square roots (`x ← √(x + 1.5)`, counted as one operation per lane;
//! the add runs on another port) and divisions (`x ← 1.5 / x`). The ceilings the batch kernel
//! is measured against (PERFORMANCE.md).
//!
//!     cargo run --release -p uru3 --example peak_flops [-- --json] [-- --unit avx2|sse2]
//!
//! Prints GFLOP/s (10⁹ double-precision operations per second, the best of five timed runs of
//! about 0.25 s each, after a calibration) and divider operations per second (10⁹ lanes per
//! second: `sqrt_glanes`, `div_glanes`); `--json` prints one JSON object instead: `unit`,
//! `lanes`, `mul_add_gflops`, `fma_gflops` (`null` where the unit has no FMA), `sqrt_glanes`,
//! `div_glanes`, `chains`.
//! Run it on an idle core: another process on the same core halves the figure.
//!
//! The chains are long enough (8 + 8 and 12 in flight) to cover a latency of 4 cycles on two
//! vector ports, and their values stay near 1 (no overflow, no subnormals: `m` = 1 − 2⁻⁴⁰ and
//! `a` = 2⁻⁴⁰, hidden from the compiler by `black_box`).

use std::hint::black_box;
use std::time::Instant;

/// A vector unit: its name and doubles per register.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Unit {
    Avx512,
    Avx2,
    Sse2,
}

impl Unit {
    fn name(self) -> &'static str {
        match self {
            Unit::Avx512 => "avx512",
            Unit::Avx2 => "avx2",
            Unit::Sse2 => "sse2",
        }
    }

    fn lanes(self) -> usize {
        match self {
            Unit::Avx512 => 8,
            Unit::Avx2 => 4,
            Unit::Sse2 => 2,
        }
    }

    fn parse(s: &str) -> Option<Unit> {
        [Unit::Avx512, Unit::Avx2, Unit::Sse2]
            .into_iter()
            .find(|u| u.name() == s)
    }

    /// Whether this CPU has the unit (AVX2 counts only with FMA).
    fn available(self) -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            match self {
                Unit::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
                Unit::Avx2 => {
                    std::arch::is_x86_feature_detected!("avx2")
                        && std::arch::is_x86_feature_detected!("fma")
                }
                Unit::Sse2 => true,
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            false
        }
    }

    /// The `(multiply chains, add chains, FMA chains)` of the unit: the register file has 32
    /// registers with AVX-512, 16 below.
    fn chains(self) -> (usize, usize, usize) {
        match self {
            Unit::Avx512 => (8, 8, 12),
            Unit::Avx2 | Unit::Sse2 => (6, 6, 12),
        }
    }
}

/// The kinds of loop.
#[derive(Debug, Clone, Copy)]
enum Kind {
    MulAdd,
    Fma,
    Sqrt,
    Div,
}

/// Independent chains of the divider loops (its latency is about its throughput; 8 keep it
/// busy).
const DIVIDER_CHAINS: usize = 8;

#[cfg(target_arch = "x86_64")]
mod kernels {
    //! One function per unit and kind: `iters` rounds over all chains; returns the sum of the
    //! accumulators' lanes (so that nothing is dead code).
    use std::arch::x86_64::*;

    /// For each unit: `pub fn $mul_add<const N: usize>(iters, m, a)`, `iters` rounds of `N`
    /// chains from 1, the even ones `p ← p·m`, the odd ones `s ← s + a` (the loop over the
    /// chains is unrolled, so the choice is made at compile time), and, where the unit has
    /// FMA, `pub fn $fma<const N: usize>(iters, m, a)`, `N` chains `f ← f·m + a`. Each
    /// returns the sum of its accumulators' lanes.
    macro_rules! kernels {
        ($($feature:literal, $v:ty, $set1:ident, $zero:ident, $mul:ident, $add:ident, $sum:path
           => $mul_add:ident $(, $fmadd:ident => $fma:ident)?;)*) => {$(
            #[target_feature(enable = $feature)]
            pub fn $mul_add<const N: usize>(iters: u64, m: f64, a: f64) -> f64 {
                let (vm, va) = ($set1(m), $set1(a));
                let mut acc: [$v; N] = [$set1(1.0); N];
                for _ in 0..iters {
                    for (k, x) in acc.iter_mut().enumerate() {
                        *x = if k % 2 == 0 { $mul(*x, vm) } else { $add(*x, va) };
                    }
                }
                $sum(acc.into_iter().fold($zero(), |t, x| $add(t, x)))
            }
            $(
            #[target_feature(enable = $feature)]
            pub fn $fma<const N: usize>(iters: u64, m: f64, a: f64) -> f64 {
                let (vm, va) = ($set1(m), $set1(a));
                let mut acc: [$v; N] = [$set1(1.0); N];
                for _ in 0..iters {
                    for x in acc.iter_mut() {
                        *x = $fmadd(*x, vm, va);
                    }
                }
                $sum(acc.into_iter().fold($zero(), |t, x| $add(t, x)))
            }
            )?
        )*};
    }

    /// For each unit: `$sqrt::<N>(iters)`, `N` chains `x ← √(x + 1.5)` (the values stay near
    /// the irrational fixed point, so no early-out operand), and `$div::<N>(iters)`, `N` chains
    /// `x ← 1.5 / x` (alternating between two non-trivial values); each returns the sum of its
    /// accumulators' lanes.
    macro_rules! dividers {
        ($($feature:literal, $v:ty, $set1:ident, $zero:ident, $add:ident, $sqrtpd:ident,
           $divpd:ident, $sum:path => $sqrt:ident, $div:ident;)*) => {$(
            #[target_feature(enable = $feature)]
            pub fn $sqrt<const N: usize>(iters: u64, a: f64) -> f64 {
                let va = $set1(a);
                let mut acc: [$v; N] = [$set1(1.1); N];
                for _ in 0..iters {
                    for x in acc.iter_mut() {
                        *x = $sqrtpd($add(*x, va));
                    }
                }
                $sum(acc.into_iter().fold($zero(), |t, x| $add(t, x)))
            }
            #[target_feature(enable = $feature)]
            pub fn $div<const N: usize>(iters: u64, a: f64) -> f64 {
                let va = $set1(a);
                let mut acc: [$v; N] = [$set1(1.1); N];
                for _ in 0..iters {
                    for x in acc.iter_mut() {
                        *x = $divpd(va, *x);
                    }
                }
                $sum(acc.into_iter().fold($zero(), |t, x| $add(t, x)))
            }
        )*};
    }

    dividers! {
        "avx512f", __m512d, _mm512_set1_pd, _mm512_setzero_pd, _mm512_add_pd, _mm512_sqrt_pd,
            _mm512_div_pd, _mm512_reduce_add_pd => sqrt_512, div_512;
        "avx2", __m256d, _mm256_set1_pd, _mm256_setzero_pd, _mm256_add_pd, _mm256_sqrt_pd,
            _mm256_div_pd, sum256 => sqrt_256, div_256;
        "sse2", __m128d, _mm_set1_pd, _mm_setzero_pd, _mm_add_pd, _mm_sqrt_pd, _mm_div_pd,
            sum128 => sqrt_128, div_128;
    }

    /// The lanes of a `__m256d`, added.
    #[target_feature(enable = "avx2")]
    fn sum256(t: __m256d) -> f64 {
        let mut l = [0.0; 4];
        // SAFETY: `l` holds 4 doubles; the unaligned store needs no alignment.
        unsafe { _mm256_storeu_pd(l.as_mut_ptr(), t) };
        l.iter().sum()
    }

    /// The lanes of a `__m128d`, added.
    #[target_feature(enable = "sse2")]
    fn sum128(t: __m128d) -> f64 {
        let mut l = [0.0; 2];
        // SAFETY: `l` holds 2 doubles; the unaligned store needs no alignment.
        unsafe { _mm_storeu_pd(l.as_mut_ptr(), t) };
        l[0] + l[1]
    }

    // SSE2, the x86_64 baseline, has no FMA.
    kernels! {
        "avx512f", __m512d, _mm512_set1_pd, _mm512_setzero_pd, _mm512_mul_pd, _mm512_add_pd,
            _mm512_reduce_add_pd => mul_add_512, _mm512_fmadd_pd => fma_512;
        "avx2,fma", __m256d, _mm256_set1_pd, _mm256_setzero_pd, _mm256_mul_pd, _mm256_add_pd,
            sum256 => mul_add_256, _mm256_fmadd_pd => fma_256;
        "sse2", __m128d, _mm_set1_pd, _mm_setzero_pd, _mm_mul_pd, _mm_add_pd,
            sum128 => mul_add_128;
    }
}

/// Run `iters` rounds of `kind` on `unit` (available, checked by the caller); `None` for FMA on
/// SSE2 or off x86_64.
fn run(unit: Unit, kind: Kind, iters: u64) -> Option<f64> {
    let (m, a) = (black_box(1.0 - 2f64.powi(-40)), black_box(2f64.powi(-40)));
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: the caller checked `unit.available()`, the target features each function
        // enables.
        unsafe {
            match (unit, kind) {
                (Unit::Avx512, Kind::MulAdd) => Some(kernels::mul_add_512::<16>(iters, m, a)),
                (Unit::Avx512, Kind::Fma) => Some(kernels::fma_512::<12>(iters, m, a)),
                (Unit::Avx2, Kind::MulAdd) => Some(kernels::mul_add_256::<12>(iters, m, a)),
                (Unit::Avx2, Kind::Fma) => Some(kernels::fma_256::<12>(iters, m, a)),
                (Unit::Sse2, Kind::MulAdd) => Some(kernels::mul_add_128::<12>(iters, m, a)),
                (Unit::Sse2, Kind::Fma) => None,
                (Unit::Avx512, Kind::Sqrt) => Some(kernels::sqrt_512::<DIVIDER_CHAINS>(iters, 1.5)),
                (Unit::Avx512, Kind::Div) => Some(kernels::div_512::<DIVIDER_CHAINS>(iters, 1.5)),
                (Unit::Avx2, Kind::Sqrt) => Some(kernels::sqrt_256::<DIVIDER_CHAINS>(iters, 1.5)),
                (Unit::Avx2, Kind::Div) => Some(kernels::div_256::<DIVIDER_CHAINS>(iters, 1.5)),
                (Unit::Sse2, Kind::Sqrt) => Some(kernels::sqrt_128::<DIVIDER_CHAINS>(iters, 1.5)),
                (Unit::Sse2, Kind::Div) => Some(kernels::div_128::<DIVIDER_CHAINS>(iters, 1.5)),
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (unit, kind, iters, m, a);
        None
    }
}

/// Flops of one round of `kind` on `unit`.
fn flops_per_round(unit: Unit, kind: Kind) -> f64 {
    let (mul, add, fma) = unit.chains();
    let ops = match kind {
        Kind::MulAdd => mul + add,
        Kind::Fma => 2 * fma,
        Kind::Sqrt | Kind::Div => DIVIDER_CHAINS,
    };
    (ops * unit.lanes()) as f64
}

/// The best GFLOP/s of five timed runs of about `TARGET_S` each; `None` where the unit cannot
/// run `kind`.
fn measure(unit: Unit, kind: Kind) -> Option<f64> {
    const TARGET_S: f64 = 0.25;
    let time = |iters: u64| -> Option<f64> {
        let t = Instant::now();
        black_box(run(unit, kind, black_box(iters))?);
        Some(t.elapsed().as_secs_f64())
    };
    // Calibrate: double until a run takes 50 ms, then scale to the target.
    let mut iters: u64 = 1 << 16;
    let mut took = time(iters)?;
    while took < 0.05 {
        iters *= 2;
        took = time(iters)?;
    }
    let iters = ((iters as f64) * TARGET_S / took).ceil() as u64;
    let best = (0..5)
        .filter_map(|_| time(iters))
        .fold(f64::INFINITY, f64::min);
    Some(flops_per_round(unit, kind) * iters as f64 / best / 1e9)
}

/// The widest unit this CPU has.
fn widest() -> Option<Unit> {
    [Unit::Avx512, Unit::Avx2, Unit::Sse2]
        .into_iter()
        .find(|u| u.available())
}

/// The command line: `--json` and `--unit NAME`; an error message for anything else.
fn parse_args(args: &[String]) -> Result<(bool, Option<Unit>), String> {
    let (mut json, mut unit) = (false, None);
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--json" => json = true,
            "--unit" => {
                let v = it
                    .next()
                    .ok_or("--unit: a value (avx512, avx2, sse2) is needed")?;
                unit = Some(
                    Unit::parse(v)
                        .ok_or(format!("--unit: '{v}' is not one of avx512, avx2, sse2"))?,
                );
            }
            other => return Err(format!("unknown argument '{other}' (--json, --unit NAME)")),
        }
    }
    Ok((json, unit))
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (json, unit) = match parse_args(&args) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("peak_flops: {e}");
            std::process::exit(2);
        }
    };
    let Some(unit) = unit.or_else(widest) else {
        eprintln!("peak_flops: measures x86_64 vector units only");
        std::process::exit(1);
    };
    if !unit.available() {
        eprintln!("peak_flops: --unit: this CPU has no {}", unit.name());
        std::process::exit(2);
    }
    let mul_add = measure(unit, Kind::MulAdd);
    let fma = measure(unit, Kind::Fma);
    let (sqrt, div) = (measure(unit, Kind::Sqrt), measure(unit, Kind::Div));
    let (mc, ac, fc) = unit.chains();
    let num = |g: Option<f64>| g.map_or("null".to_string(), |g| format!("{g:.2}"));
    if json {
        println!(
            "{{\"unit\": \"{}\", \"lanes\": {}, \"mul_add_gflops\": {}, \"fma_gflops\": {}, \
             \"sqrt_glanes\": {}, \"div_glanes\": {}, \
             \"chains\": {{\"mul\": {mc}, \"add\": {ac}, \"fma\": {}, \"divider\": {DIVIDER_CHAINS}}}}}",
            unit.name(),
            unit.lanes(),
            num(mul_add),
            num(fma),
            num(sqrt),
            num(div),
            if fma.is_some() { fc } else { 0 },
        );
    } else {
        println!(
            "peak_flops: {} ({} doubles per register), one thread, best of 5",
            unit.name(),
            unit.lanes()
        );
        println!(
            "  separate multiplies and adds: {} GFLOP/s ({mc} + {ac} chains)",
            num(mul_add)
        );
        match fma {
            Some(_) => println!(
                "  fused multiply-add:           {} GFLOP/s ({fc} chains)",
                num(fma)
            ),
            None => println!("  fused multiply-add:           not on this unit"),
        }
        println!(
            "  square roots:                 {} G lanes/s ({DIVIDER_CHAINS} chains)",
            num(sqrt)
        );
        println!(
            "  divisions:                    {} G lanes/s ({DIVIDER_CHAINS} chains)",
            num(div)
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arguments_are_checked() {
        let a = |v: &[&str]| parse_args(&v.iter().map(|s| s.to_string()).collect::<Vec<_>>());
        assert_eq!(a(&[]), Ok((false, None)));
        assert_eq!(
            a(&["--json", "--unit", "avx2"]),
            Ok((true, Some(Unit::Avx2)))
        );
        assert!(a(&["--unit"]).unwrap_err().starts_with("--unit"));
        assert!(a(&["--unit", "avx3"]).unwrap_err().contains("avx3"));
        assert!(a(&["-x"]).unwrap_err().contains("-x"));
    }

    #[test]
    fn flop_counts() {
        assert_eq!(flops_per_round(Unit::Avx512, Kind::MulAdd), 128.0);
        assert_eq!(flops_per_round(Unit::Avx512, Kind::Fma), 192.0);
        assert_eq!(flops_per_round(Unit::Sse2, Kind::MulAdd), 24.0);
    }

    #[test]
    fn the_chains_compute_what_they_say() {
        let (m, a) = (1.0 - 2f64.powi(-40), 2f64.powi(-40));
        let Some(unit) = widest() else {
            return; // not x86_64: nothing to measure
        };
        let (mc, _, fc) = unit.chains();
        let lanes = unit.lanes() as f64;
        // Half the chains m^1000, half 1 + 1000·a, for every lane.
        let want = mc as f64 * lanes * (m.powi(1000) + 1.0 + 1000.0 * a);
        let got = run(unit, Kind::MulAdd, 1000).unwrap();
        assert!((got - want).abs() < 1e-9 * want, "{got} vs {want}");
        // x ← √(x + 1.5) from 1.1 reaches the fixed point (1 + √7)/2; x ← 1.5/x from 1.1
        // returns to 1.1 after an even number of steps.
        let fixed = (1.0 + 7f64.sqrt()) / 2.0;
        let got = run(unit, Kind::Sqrt, 1000).unwrap();
        let want = DIVIDER_CHAINS as f64 * lanes * fixed;
        assert!((got - want).abs() < 1e-9 * want, "{got} vs {want}");
        let got = run(unit, Kind::Div, 1000).unwrap();
        let want = DIVIDER_CHAINS as f64 * lanes * 1.1;
        assert!((got - want).abs() < 1e-9 * want, "{got} vs {want}");
        if let Some(got) = run(unit, Kind::Fma, 1000) {
            // f ← f·m + a from 1: close to m^1000 + 1000·a.
            let want = fc as f64 * lanes * (m.powi(1000) + 1000.0 * a);
            assert!((got - want).abs() < 1e-9 * want, "{got} vs {want}");
        }
    }
}
