//! The rows of the batch CSV output (`uru3 eval --poses` and `--grid`): the header, the row of a
//! scalar-path evaluation, and the fast row of a pose the kernel evaluated as ok.
//!
//! Numbers are written with `{:?}` (the shortest text that reads back as the same `f64`). The
//! fast row writes the bytes the csv writer would write for the same fields: numbers, `ok` and
//! an empty field never need quoting, so the fields are joined with commas and ended by `\n`;
//! a test checks the two against each other.

use crate::pose_csv::PoseBlock;
use anyhow::{anyhow, Result};
use uru3::kernel::{Code, KernelOut};
use uru3::report::{PoseEvaluation, Status};

/// The CSV columns of batch mode, in order.
pub const CSV_HEADER: [&str; 14] = [
    "xi_z",
    "xi_x",
    "phi",
    "status",
    "error_index",
    "det_q",
    "det_m",
    "e1",
    "e2",
    "e3",
    "e4",
    "det_jx",
    "min_limb_measure",
    "reason",
];

fn num(v: Option<f64>, ok: bool) -> String {
    match v {
        Some(x) if ok => format!("{x:?}"),
        _ => String::new(),
    }
}

/// The batch row of one evaluation; number columns are empty unless the status is ok.
pub fn csv_row(e: &PoseEvaluation) -> [String; 14] {
    let ok = e.status == Status::Ok;
    let src = |m: usize| num(e.per_source.map(|p| p[m]), ok);
    [
        format!("{:?}", e.pose.xi_z),
        format!("{:?}", e.pose.xi_x),
        format!("{:?}", e.pose.phi),
        e.status.as_str().to_string(),
        num(e.error_index, ok),
        num(e.det_q, ok),
        num(e.det_m, ok),
        src(0),
        src(1),
        src(2),
        src(3),
        num(e.det_jx, ok),
        num(e.min_limb_measure, ok),
        e.reason.clone().unwrap_or_default(),
    ]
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
    let [e1, e2, e3, e4] = k.per_source;
    for v in [
        k.index,
        k.det_q,
        k.det_m,
        e1,
        e2,
        e3,
        e4,
        k.det_q * k.det_m,
        k.min_limb,
    ] {
        write_f64(out, v);
        out.push(b',');
    }
    // The reason column is empty.
    out.push(b'\n');
}

/// The rows of a block of poses and their kernel results, in order: [`write_ok_row`] for the
/// ok ones, `failed(i, rows)` appends the row of pose `i` for the others.
pub fn block_rows(
    poses: &PoseBlock,
    out: &[KernelOut],
    mut failed: impl FnMut(usize, &mut Vec<u8>) -> Result<()>,
) -> Result<Vec<u8>> {
    // About 200 bytes a row.
    let mut rows = Vec::with_capacity(poses.len() * 210);
    for (i, k) in out.iter().enumerate().take(poses.len()) {
        if k.code == Code::Ok {
            write_ok_row(&mut rows, [poses.xi_z[i], poses.xi_x[i], poses.phi[i]], k);
        } else {
            failed(i, &mut rows)?;
        }
    }
    Ok(rows)
}

/// Append `v` as `format!("{v:?}")` writes it.
pub fn write_f64(out: &mut Vec<u8>, v: f64) {
    use std::io::Write;
    // Writing into a `Vec` cannot fail.
    let _ = write!(out, "{v:?}");
}

#[cfg(test)]
mod tests {
    use super::*;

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
