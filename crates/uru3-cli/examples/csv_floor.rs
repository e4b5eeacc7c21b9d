//! The floor of `uru3 eval --poses`: what reading the pose CSV and writing the batch CSV cost by
//! themselves, with no evaluation, through the same machinery (the parallel block reader, the
//! rows of [`uru3_answers::io::batch_csv`], a buffered stdout).
//!
//! Each pose's kernel results are replaced by a few quotients of its angles, numbers of the same
//! kind (full-precision `f64`, 14 columns a row, all rows ok) at no cost, so the output has the
//! size of the real one (205 MB against 202 MB for 10^6 random poses). Compare with `uru3 eval`
//! on the same file (see PERFORMANCE.md):
//!
//! ```sh
//! cargo build --release --example csv_floor
//! /usr/bin/time -v target/release/examples/csv_floor POSES.csv > /dev/null
//! /usr/bin/time -v target/release/uru3 eval --design examples/reference.toml --poses POSES.csv > /dev/null
//! ```

use anyhow::{Context, Result};
use std::io::Write;
use uru3::eval::batch::{Code, KernelOut};
use uru3_answers::io::batch_csv::{block_rows, header_line};
use uru3_answers::io::pose_csv::{PoseBlock, PoseCsv, BLOCK_BYTES};

/// Stand-ins for the kernel's results of one pose: quotients, so that they have the 16 or 17
/// significant digits of real results.
fn stand_in(z: f64, x: f64, p: f64) -> KernelOut {
    let (a, b, c) = (z / (1.0 + x), x / (4.0 + p), p / (1.0 + z));
    KernelOut {
        code: Code::Ok,
        index: 10.0 * a + b,
        det_q: a - c,
        det_m: b + c,
        per_source: [a, b, c, a / 3.0],
        min_limb: b / 3.0,
        ..KernelOut::default()
    }
}

fn rows(poses: &PoseBlock) -> Result<Vec<u8>> {
    block_rows(
        poses,
        |i| stand_in(poses.xi_z[i], poses.xi_x[i], poses.phi[i]),
        |_, _| Ok(()),
    )
}

fn main() -> Result<()> {
    let path = std::env::args_os()
        .nth(1)
        .context("usage: csv_floor POSES.csv > OUT")?;
    let csv = PoseCsv::open(path.as_ref())?;
    let mut sink = std::io::BufWriter::with_capacity(1 << 16, std::io::stdout().lock());
    sink.write_all(&header_line()?)?;
    csv.for_each_block(
        BLOCK_BYTES,
        |b| rows(&b),
        |r| sink.write_all(&r).context("writing the CSV output"),
    )?;
    sink.flush()?;
    Ok(())
}
