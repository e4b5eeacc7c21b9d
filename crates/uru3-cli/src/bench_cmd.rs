//! `uru3 bench`: time the batch kernel on a pose file.

use crate::args::BenchArgs;
use crate::input::{load_design, InputError};
use anyhow::Result;
use serde_json::json;
use std::time::Instant;
use uru3::kernel::{evaluate_batch, Code, KernelOut, Poses};
use uru3_cli::pose_csv::{PoseCsv, BLOCK_BYTES};

/// Run `uru3 bench`: read the poses (not timed), evaluate them `repeat` times with the batch
/// kernel on `threads` threads (timed), print one JSON object.
pub fn run_bench(args: &BenchArgs) -> Result<i32> {
    let design = load_design(&args.design)?;
    let (mut z, mut x, mut p) = (Vec::new(), Vec::new(), Vec::new());
    PoseCsv::open(&args.poses)?.for_each_block(BLOCK_BYTES, Ok, |b| {
        z.extend_from_slice(&b.xi_z);
        x.extend_from_slice(&b.xi_x);
        p.extend_from_slice(&b.phi);
        Ok(())
    })?;
    let threads = match args.threads {
        Some(0) => return Err(InputError("--threads: must be at least 1".into()).into()),
        Some(t) => t,
        None => std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1),
    };
    let repeat = args.repeat.max(1);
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
    let evaluated = z.len() * repeat;
    let v = json!({
        "poses": z.len(),
        "repeat": repeat,
        "threads": threads,
        "per_source": args.per_source,
        "seconds": seconds,
        "poses_per_second": if seconds > 0.0 { evaluated as f64 / seconds } else { 0.0 },
        "checksum": checksum,
        "ok": out.iter().filter(|o| o.code == Code::Ok).count(),
    });
    println!("{}", serde_json::to_string_pretty(&v)?);
    Ok(0)
}
