//! The rows of the batch CSV output (`uru3 eval --poses` and `--grid`): the header, the row of a
//! scalar-path evaluation, and the fast row of a pose the kernel evaluated as ok.
//!
//! Numbers are written as `{:?}` writes them (the shortest text that reads back as the same
//! `f64`): the scalar-path rows with `{:?}` itself, the fast rows with [`write_f64`], which
//! gives the same bytes in about half the time. The fast row writes the bytes the csv writer
//! would write for the same fields: numbers, `ok` and an empty field never need quoting, so the
//! fields are joined with commas and ended by `\n`. Tests check both claims.

use crate::io::pose_csv::PoseBlock;
use anyhow::{anyhow, Result};
use uru3::eval::batch::{Code, KernelOut};
use uru3::eval::report::PoseEvaluation;
use uru3::eval::schema::{CSV_LEN, NUMBERS, POSE};
use uru3::model::outcome::Status;

/// The CSV columns of batch mode, in order ([`uru3::eval::schema::CSV_HEADER`]).
pub use uru3::eval::schema::CSV_HEADER;

/// The batch row of one evaluation, in [`CSV_HEADER`]'s order; number columns are empty unless
/// the status is ok.
pub fn csv_row(e: &PoseEvaluation) -> [String; CSV_LEN] {
    let ok = e.status == Status::Ok;
    let pose = [e.pose.xi_z, e.pose.xi_x, e.pose.phi];
    let reason = CSV_LEN - 1;
    std::array::from_fn(|i| match i {
        _ if i < POSE.len() => format!("{:?}", pose[i]),
        _ if i == POSE.len() => e.status.as_str().to_string(),
        _ if i == reason => e.reason.clone().unwrap_or_default(),
        _ => match (NUMBERS[i - POSE.len() - 1].of_evaluation)(e) {
            Some(x) if ok => format!("{x:?}"),
            _ => String::new(),
        },
    })
}

/// Append one record, quoted where needed, with the csv crate's writer.
pub fn write_record<I, T>(out: &mut Vec<u8>, fields: I) -> Result<()>
where
    I: IntoIterator<Item = T>,
    T: AsRef<[u8]>,
{
    let mut w = csv::WriterBuilder::new()
        .buffer_capacity(512)
        .from_writer(&mut *out);
    w.write_record(fields)?;
    w.flush()?;
    Ok(())
}

/// The header line.
pub fn header_line() -> Result<Vec<u8>> {
    let mut out = Vec::new();
    write_record(&mut out, CSV_HEADER).map_err(|e| anyhow!("formatting the CSV header: {e}"))?;
    Ok(out)
}

/// Append the row of the pose `(xi_z, xi_x, phi)` that the kernel evaluated as ok (`k.code` is
/// `Code::Ok`, per-source shares computed): the same bytes as [`write_record`] of the row with
/// the kernel's numbers.
pub fn write_ok_row(out: &mut Vec<u8>, pose: [f64; 3], k: &KernelOut) {
    for v in pose {
        write_f64(out, v);
        out.push(b',');
    }
    out.extend_from_slice(b"ok,");
    for c in NUMBERS {
        write_f64(out, (c.of_row)(k));
        out.push(b',');
    }
    // The reason column is empty.
    out.push(b'\n');
}

/// The rows of a block of poses and their kernel results (`result(i)`, with the per-source
/// shares and the least limb measure), in order: [`write_ok_row`] for the ok ones with finite
/// numbers, `failed(i, rows)` appends the row of pose `i` for the others.
pub fn block_rows(
    poses: &PoseBlock,
    result: impl Fn(usize) -> KernelOut,
    mut failed: impl FnMut(usize, &mut Vec<u8>) -> Result<()>,
) -> Result<Vec<u8>> {
    // About 200 bytes a row.
    let mut rows = Vec::with_capacity(poses.len() * 210);
    for i in 0..poses.len() {
        let k = &result(i);
        if k.code == Code::Ok && k.is_finite() {
            write_ok_row(&mut rows, [poses.xi_z[i], poses.xi_x[i], poses.phi[i]], k);
        } else {
            failed(i, &mut rows)?;
        }
    }
    Ok(rows)
}

/// Append `v` exactly as `format!("{v:?}")` writes it.
///
/// Finite numbers go through `ryu`, which halves the time `uru3 eval --poses` spends on them.
/// `ryu` and the standard library both find the shortest digits that read back as `v` and, of
/// those, the nearest to `v` (both are proven algorithms with the same interval bounds), and
/// lay them out alike (`-0.0`, `1.0`, `0.001`, `1e16`, `1.5e-7`). They differ in two places,
/// which are taken care of here:
/// - `1e-5 <= |v| < 1e-4`, which `ryu` writes as `0.0000…` and `{:?}` as `…e-5`: these, and
///   non-finite values, take `{:?}` itself;
/// - a tie, `v` exactly halfway between the two nearest shortest decimals, which `ryu` breaks
///   to the even last digit and the standard library away from zero (e.g. `1e15 + 0.25` is
///   `1000000000000000.3`, where `ryu` writes `…0.2`). Only a `v` whose exact decimal value has
///   at most 18 significant digits, the last a 5, can be one (`exact_decimal`); then the last
///   digit is raised where `ryu` took the lower one (it is even, so there is no carry).
///
/// The tests compare the two on millions of values of every kind, ties among them.
pub fn write_f64(out: &mut Vec<u8>, v: f64) {
    if !v.is_finite() || (1e-5..1e-4).contains(&v.abs()) {
        out.extend_from_slice(format!("{v:?}").as_bytes());
        return;
    }
    let mut buffer = ryu::Buffer::new();
    let text = buffer.format_finite(v).as_bytes();
    let start = out.len();
    out.extend_from_slice(text);
    let Some(exact) = exact_decimal(v).filter(|d| d % 10 == 5) else {
        return;
    };
    // The significant digits `ryu` wrote: before any exponent, without sign, point and
    // leading zeros (there are no trailing ones, outside the integer layout `123000.0`, which
    // cannot hold a tie: its value would be an integer ending in 5 or a half-integer, either of
    // which is too near its neighbours to lose a digit).
    let mantissa = &out[start..];
    let mantissa = &mantissa[..mantissa
        .iter()
        .position(|&b| b == b'e')
        .unwrap_or(mantissa.len())];
    let digits = mantissa
        .iter()
        .filter(|b| b.is_ascii_digit())
        .skip_while(|&&b| b == b'0');
    let lower = (exact / 10).to_string();
    if digits.eq(lower.as_bytes()) {
        let last = start + mantissa.len() - 1;
        out[last] += 1;
    }
}

/// `|v|` as the integer `D` of its exact decimal value `D·10^q` without trailing zeros, if `D`
/// has at most 18 digits; `None` otherwise (almost always) and for zero.
fn exact_decimal(v: f64) -> Option<u64> {
    const LIMIT: u128 = 1_000_000_000_000_000_000;
    let bits = v.to_bits() & !(1u64 << 63);
    let biased = (bits >> 52) as i32;
    let fraction = bits & ((1u64 << 52) - 1);
    let (mut m, mut e) = if biased == 0 {
        (fraction, -1074)
    } else {
        (fraction | (1u64 << 52), biased - 1075)
    };
    if m == 0 {
        return None;
    }
    let tz = m.trailing_zeros();
    m >>= tz;
    e += tz as i32;
    // |v| = m·2^e with m odd.
    let d = if e < 0 {
        // m·5^k / 10^k: m·5^k is odd, so it has no trailing zeros.
        let k = e.unsigned_abs();
        if k > 26 {
            return None;
        }
        u128::from(m) * 5u128.pow(k)
    } else {
        // An integer: divide out the factors of ten, min(e, powers of five in m).
        let mut twos = e.unsigned_abs();
        while twos > 0 && m % 5 == 0 {
            m /= 5;
            twos -= 1;
        }
        if twos >= 64 {
            return None;
        }
        u128::from(m) << twos
    };
    (d < LIMIT).then_some(d as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An `ok` evaluation or kernel row with a number that is not finite is never
    /// written under `ok`: the library's guard names it, and the kernel row goes to the scalar
    /// path.
    #[test]
    fn non_finite_numbers_are_never_ok() {
        let m = uru3::model::mechanism::Mechanism::spec_reference(
            [uru3::model::mechanism::Elbow::Plus; 3],
        );
        let pose = uru3::model::pose::Pose::new(0.3, 0.5, 0.9);
        let good =
            uru3::eval::report::evaluate_pose(&m, 1e-4, &pose, uru3::eval::report::Detail::Full);
        for bad in [f64::NAN, f64::INFINITY] {
            // What the library's guard leaves of a non-finite evaluation prints no NaN.
            let mut e = good.clone();
            e.per_source = Some([1.0, bad, 1.0, 1.0]);
            e.finite_or_named();
            let row = csv_row(&e).join(",");
            assert!(!row.contains("NaN") && !row.contains("inf"), "{row}");
            let k = KernelOut {
                index: bad,
                ..KernelOut::default()
            };
            assert!(!k.is_finite());
            let poses = PoseBlock {
                xi_z: vec![0.3],
                xi_x: vec![0.5],
                phi: vec![0.9],
            };
            let mut failed = 0;
            let rows = block_rows(
                &poses,
                |_| k,
                |_, rows| {
                    failed += 1;
                    rows.extend_from_slice(b"named\n");
                    Ok(())
                },
            )
            .unwrap();
            assert_eq!((failed, &rows[..]), (1, &b"named\n"[..]));
        }
        assert!(KernelOut::default().is_finite());
    }

    /// SplitMix64: a fixed, dependency-free stream of test bits.
    fn bits(seed: &mut u64) -> u64 {
        *seed = seed.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = *seed;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn assert_same(v: f64) {
        let mut fast = Vec::new();
        write_f64(&mut fast, v);
        assert_eq!(
            std::str::from_utf8(&fast).unwrap(),
            format!("{v:?}"),
            "bits {:#018x}",
            v.to_bits()
        );
    }

    /// `write_f64` writes the bytes of `{:?}`: every kind of value, both signs.
    #[test]
    fn write_f64_equals_debug() {
        let mut seed = 0x5eed_u64;
        let check = |v: f64| {
            assert_same(v);
            assert_same(-v);
        };
        // Special values and the edges of the layouts: zero, subnormals, the smallest normal,
        // the largest finite, 1e-5, 1e-4 and 1e16 with their neighbours, non-finite values.
        for v in [
            0.0,
            5e-324,
            1e-323,
            2.225073858507201e-308,
            f64::MIN_POSITIVE,
            f64::MAX,
            f64::EPSILON,
            f64::INFINITY,
            f64::NAN,
            1e-5,
            1e-4,
            1e15,
            1e16,
            1e17,
            0.1,
            0.3,
            2.5,
            1.0 / 3.0,
        ] {
            let b = v.to_bits();
            for d in 0..=4u64 {
                check(f64::from_bits(b.saturating_add(d)));
                check(f64::from_bits(b.saturating_sub(d)));
            }
        }
        // Integers, powers of two and of ten with their neighbours, halves and decimals.
        for i in 0..20_000u64 {
            check(i as f64);
            check(i as f64 + 0.5);
            check(i as f64 / 1000.0);
            check((i * 1_000_003) as f64 * 1e9);
        }
        for e in -1074..=1023 {
            let p = 2f64.powi(e);
            let b = p.to_bits();
            check(p);
            check(f64::from_bits(b + 1));
            check(f64::from_bits(b - 1));
        }
        for e in -325..=308 {
            let p: f64 = format!("1e{e}").parse().unwrap();
            let b = p.to_bits();
            check(p);
            check(f64::from_bits(b + 1));
            check(f64::from_bits(b.saturating_sub(1)));
        }
        // Random bit patterns (all exponents, subnormals among them), random subnormals, and
        // random values of the sizes of poses and results.
        for _ in 0..1_000_000 {
            let r = bits(&mut seed);
            check(f64::from_bits(r));
            check(f64::from_bits(r & 0x000f_ffff_ffff_ffff));
            let u = (r >> 11) as f64 / (1u64 << 53) as f64;
            check(u * std::f64::consts::TAU);
            check(u * 1e-4);
            check(u * 1e3);
        }
    }

    /// Ties: values exactly halfway between two shortest decimals, and values of few exact
    /// digits, of both kinds (`m·2^-k` and integers `m·2^e`), where `ryu` and `{:?}` could part.
    #[test]
    fn write_f64_equals_debug_on_ties() {
        let mut seed = 0x71e5_u64;
        for k in 1..=30 {
            for _ in 0..20_000 {
                let m = bits(&mut seed) >> (11 + bits(&mut seed) % 40);
                let v = m as f64 * 2f64.powi(-k);
                assert_same(v);
                assert_same(-v);
            }
        }
        for e in 0..=80 {
            for _ in 0..5_000 {
                let r = bits(&mut seed);
                let m = (r >> (11 + r % 30)) * 5u64.pow((r % 12) as u32);
                let v = (m >> 11) as f64 * 2f64.powi(e);
                assert_same(v);
            }
        }
        // The case that shows the difference of the two tie rules.
        assert_same(1e15 + 0.25);
        let mut out = Vec::new();
        write_f64(&mut out, 1e15 + 0.25);
        assert_eq!(out, b"1000000000000000.3");
    }

    /// The fast row equals the csv writer's row of the same numbers, for ordinary values and the
    /// ones with other forms (integers, exponents, negative zero, subnormals, extremes).
    #[test]
    fn ok_row_equals_csv_writer() {
        let specials = [
            0.3,
            -0.0,
            0.0,
            1.0,
            -2.0,
            1e16,
            1.5e-5,
            1e-4,
            9.999e15,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            -f64::MAX,
            123456789.0,
            std::f64::consts::PI,
        ];
        for (i, &a) in specials.iter().enumerate() {
            let b = specials[(i + 3) % specials.len()];
            let c = specials[(i + 7) % specials.len()];
            let k = KernelOut {
                code: Code::Ok,
                index: a,
                det_q: b,
                det_m: c,
                per_source: [c, a, b, a],
                min_limb: b,
                ..KernelOut::default()
            };
            let mut fast = Vec::new();
            write_ok_row(&mut fast, [a, b, c], &k);
            let f = |v: f64| format!("{v:?}");
            let fields = [
                f(a),
                f(b),
                f(c),
                "ok".to_string(),
                f(a),
                f(b),
                f(c),
                f(c),
                f(a),
                f(b),
                f(a),
                f(b * c),
                f(b),
                String::new(),
            ];
            let mut slow = Vec::new();
            write_record(&mut slow, &fields).unwrap();
            assert_eq!(
                String::from_utf8(fast).unwrap(),
                String::from_utf8(slow).unwrap()
            );
        }
    }
}
