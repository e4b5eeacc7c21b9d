//! `uru3 bench`: time the batch kernel on a pose file.

use crate::args::BenchArgs;
use crate::output::outln;
use anyhow::{Context, Result};
use serde_json::json;
use std::process::ExitCode;
use std::time::Instant;
use uru3::eval::batch::{Batch, Code, Columns};
use uru3::eval::kernel::{evaluate_batch, Poses, Simd, SIMD};
use uru3_answers::io::input::{load_design, InputError};
use uru3_answers::io::pose_csv::{PoseCsv, BLOCK_BYTES};

/// Run `uru3 bench`: read the poses (not timed), evaluate them once untimed (the output's first
/// touch and the caches; the numba peer warms up alike), then `repeat` times with the batch
/// kernel on `threads` threads, each evaluation timed on its own, print one JSON object: the
/// total (`seconds`, and `poses_per_second` = poses × repeat / total, the mean-based rate it
/// always was), the best, median, mean and slowest evaluation of the whole file (s), the rates of
/// the best and the median (poses/s), and the vector path in use (`simd`).
pub fn run(args: &BenchArgs) -> Result<ExitCode> {
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let (threads, repeat) = bench_settings(args.threads, args.repeat, cores)?;
    let design = load_design(&args.design)?;
    let (mut z, mut x, mut p) = (Vec::new(), Vec::new(), Vec::new());
    PoseCsv::open(&args.poses)?.for_each_block(BLOCK_BYTES, Ok, |b| {
        z.extend_from_slice(&b.xi_z);
        x.extend_from_slice(&b.xi_x);
        p.extend_from_slice(&b.phi);
        Ok(())
    })?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    let columns = Columns {
        per_source: args.per_source,
        measures: args.measures,
    };
    let mut out = Batch::new(z.len(), columns);
    let poses = Poses {
        xi_z: &z,
        xi_x: &x,
        phi: &p,
    };
    let mut times = Vec::with_capacity(repeat);
    pool.install(|| {
        evaluate_batch(&design.mechanism, poses, &mut out);
        for _ in 0..repeat {
            let t = Instant::now();
            evaluate_batch(&design.mechanism, poses, &mut out);
            times.push(t.elapsed().as_secs_f64());
        }
    });
    let stats = RepeatStats::of(&mut times).context("no evaluation was timed")?;
    let ok = |i: &usize| out.code[*i] == Code::Ok;
    let checksum: f64 = (0..out.len()).filter(ok).map(|i| out.index[i]).sum();
    let n = z.len() as f64;
    let v = json!({
        "poses": z.len(),
        "repeat": repeat,
        "threads": threads,
        "per_source": args.per_source,
        "measures": args.measures,
        "simd": simd_name(*SIMD),
        "seconds": stats.total,
        "best_seconds": stats.best,
        "median_seconds": stats.median,
        "mean_seconds": stats.mean,
        "max_seconds": stats.max,
        "poses_per_second": rate(n * repeat as f64, stats.total),
        "best_poses_per_second": rate(n, stats.best),
        "median_poses_per_second": rate(n, stats.median),
        "checksum": checksum,
        "ok": (0..out.len()).filter(ok).count(),
    });
    outln!("{}", serde_json::to_string_pretty(&v)?)?;
    Ok(ExitCode::SUCCESS)
}

/// The per-evaluation times of a run (s): `total` their sum, `best` ≤ `median` ≤ `max`, and
/// `best` ≤ `mean` ≤ `max` (the median of an even count is the mean of the middle two).
#[derive(Debug, Clone, Copy, PartialEq)]
struct RepeatStats {
    total: f64,
    best: f64,
    median: f64,
    mean: f64,
    max: f64,
}

impl RepeatStats {
    /// The statistics of `times` (s; sorted in place); `None` for no times.
    fn of(times: &mut [f64]) -> Option<RepeatStats> {
        times.sort_by(f64::total_cmp);
        let (&best, &max) = (times.first()?, times.last()?);
        let k = times.len();
        let total: f64 = times.iter().sum();
        let median = if k % 2 == 1 {
            times[k / 2]
        } else {
            0.5 * (times[k / 2 - 1] + times[k / 2])
        };
        Some(RepeatStats {
            total,
            best,
            median,
            // Clamped: the rounding of the sum and the division cannot push it outside.
            mean: (total / k as f64).clamp(best, max),
            max,
        })
    }
}

/// Poses per second for `evaluated` poses in `seconds`; 0 when nothing was evaluated or the
/// clock saw no time pass (an empty file), never inf or NaN.
fn rate(evaluated: f64, seconds: f64) -> f64 {
    if evaluated > 0.0 && seconds > 0.0 {
        evaluated / seconds
    } else {
        0.0
    }
}

/// The name `uru3 bench` reports for a vector path: "avx512" (8 lanes), "avx2" (4) or
/// "baseline" (2).
fn simd_name(simd: Simd) -> &'static str {
    match simd {
        Simd::Avx512 => "avx512",
        Simd::Avx2 => "avx2",
        Simd::Baseline => "baseline",
    }
}

/// Most repetitions of the pose file: beyond, a run is hours, not a benchmark.
pub const MAX_REPEAT: usize = 1_000_000;
/// Most threads per core: more only adds scheduling (10000 threads on a tiny file take minutes).
pub const THREADS_PER_CORE: usize = 4;

/// The thread count (default `cores`) and repetitions, checked: threads in
/// `1..=THREADS_PER_CORE·cores`, repeat in `1..=MAX_REPEAT`; else bad input naming the flag.
fn bench_settings(
    threads: Option<usize>,
    repeat: usize,
    cores: usize,
) -> Result<(usize, usize), InputError> {
    let most = THREADS_PER_CORE * cores.max(1);
    let threads = threads.unwrap_or(cores.max(1));
    if !(1..=most).contains(&threads) {
        return Err(InputError(format!(
            "--threads: {threads} must be in 1..={most} ({THREADS_PER_CORE} per core, {cores} cores)"
        )));
    }
    if !(1..=MAX_REPEAT).contains(&repeat) {
        return Err(InputError(format!(
            "--repeat: {repeat} must be in 1..={MAX_REPEAT}"
        )));
    }
    Ok((threads, repeat))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repeat_stats_order_and_median() {
        let s = RepeatStats::of(&mut [3.0, 1.0, 2.0]);
        assert_eq!(
            s,
            Some(RepeatStats {
                total: 6.0,
                best: 1.0,
                median: 2.0,
                mean: 2.0,
                max: 3.0
            })
        );
        assert_eq!(RepeatStats::of(&mut []), None);
        let s = RepeatStats::of(&mut [4.0, 1.0, 10.0, 2.0]).unwrap();
        assert_eq!((s.best, s.median, s.mean, s.max), (1.0, 3.0, 4.25, 10.0));
        let s = RepeatStats::of(&mut [0.5]).unwrap();
        assert_eq!(
            (s.best, s.median, s.mean, s.max, s.total),
            (0.5, 0.5, 0.5, 0.5, 0.5)
        );
        // Three equal values whose sum rounds: the mean stays within best..=max.
        let t = 0.1 + 0.2;
        let s = RepeatStats::of(&mut [t, t, t]).unwrap();
        assert!(s.best <= s.mean && s.mean <= s.max, "{s:?}");
    }

    #[test]
    fn rates_are_finite() {
        assert_eq!(rate(10.0, 2.0), 5.0);
        assert_eq!(rate(0.0, 0.0), 0.0);
        assert_eq!(rate(10.0, 0.0), 0.0);
        assert_eq!(simd_name(Simd::Avx512), "avx512");
        assert_eq!(simd_name(Simd::Baseline), "baseline");
    }

    #[test]
    fn settings_are_checked_by_flag() {
        assert_eq!(bench_settings(None, 1, 2).unwrap(), (2, 1));
        assert_eq!(bench_settings(Some(8), 3, 2).unwrap(), (8, 3));
        assert!(bench_settings(Some(0), 1, 2)
            .unwrap_err()
            .0
            .starts_with("--threads"));
        assert!(bench_settings(Some(9), 1, 2)
            .unwrap_err()
            .0
            .starts_with("--threads"));
        assert!(bench_settings(Some(1), 0, 2)
            .unwrap_err()
            .0
            .starts_with("--repeat"));
        assert!(bench_settings(Some(1), MAX_REPEAT + 1, 2)
            .unwrap_err()
            .0
            .starts_with("--repeat"));
    }
}
