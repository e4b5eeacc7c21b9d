//! `uru3 bench`: time the batch kernel on a pose file.

use crate::args::BenchArgs;
use crate::input::{load_design, InputError};
use crate::output::outln;
use anyhow::Result;
use serde_json::json;
use std::time::Instant;
use uru3::eval::kernel::{evaluate_batch, Code, KernelOut, Poses};
use uru3_cli::io::pose_csv::{PoseCsv, BLOCK_BYTES};

/// Run `uru3 bench`: read the poses (not timed), evaluate them `repeat` times with the batch
/// kernel on `threads` threads (timed), print one JSON object.
pub fn run_bench(args: &BenchArgs) -> Result<i32> {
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
    let mut out = vec![KernelOut::default(); z.len()];
    let poses = Poses {
        xi_z: &z,
        xi_x: &x,
        phi: &p,
    };
    let t = Instant::now();
    pool.install(|| {
        for _ in 0..repeat {
            evaluate_batch(&design.mechanism, poses, args.per_source, &mut out);
        }
    });
    let seconds = t.elapsed().as_secs_f64();
    let checksum: f64 = out
        .iter()
        .filter(|o| o.code == Code::Ok)
        .map(|o| o.index)
        .sum();
    let evaluated = z.len() as f64 * repeat as f64;
    let v = json!({
        "poses": z.len(),
        "repeat": repeat,
        "threads": threads,
        "per_source": args.per_source,
        "seconds": seconds,
        "poses_per_second": if seconds > 0.0 { evaluated / seconds } else { 0.0 },
        "checksum": checksum,
        "ok": out.iter().filter(|o| o.code == Code::Ok).count(),
    });
    outln!("{}", serde_json::to_string_pretty(&v)?)?;
    Ok(0)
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
