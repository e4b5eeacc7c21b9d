//! `uru3 eval`: one pose as a table or JSON, or a CSV of poses streamed to CSV.

use crate::args::EvalArgs;
use crate::input::{load_design, parse_pose, InputError, PoseReader};
use anyhow::{Context, Result};
use std::io::Write;
use uru3::design_file::DesignFile;
use uru3::kernel::{evaluate_batch, Code, KernelOut, Poses};
use uru3::pose::Pose;
use uru3::report::{evaluate_pose, Detail, PoseEvaluation, Status};
use uru3::workspace::Resolution;

/// Run `uru3 eval`.
pub fn run(args: &EvalArgs) -> Result<()> {
    let design = load_design(&args.design)?;
    match (&args.pose, &args.poses) {
        (Some(p), None) => {
            let pose = parse_pose(p)?;
            let e = evaluate_pose(
                &design.mechanism,
                design.tolerance.angle,
                &pose,
                Detail::Full,
            );
            let mut out = std::io::stdout().lock();
            if args.json {
                serde_json::to_writer_pretty(&mut out, &e)?;
                writeln!(out)?;
            } else {
                write_table(&mut out, &design, &e)?;
            }
            Ok(())
        }
        (None, Some(path)) => batch(&design, path),
        (None, None) => match &args.grid {
            Some(g) => grid(&design, &args.design.display().to_string(), g),
            None => Err(InputError("eval: give one of --pose, --poses or --grid".into()).into()),
        },
        _ => Err(InputError("eval: give exactly one of --pose, --poses or --grid".into()).into()),
    }
}

/// Parse `NXxNZ` (NX ≥ 2 samples in xi_x including both ends, NZ ≥ 3 in xi_z).
fn parse_grid(text: &str) -> Result<Resolution, InputError> {
    let bad = || {
        InputError(format!(
            "--grid: expected NXxNZ with NX >= 2 and NZ >= 3, e.g. 14x72, got '{text}'"
        ))
    };
    let (a, b) = text.split_once(['x', 'X']).ok_or_else(bad)?;
    let n_x: usize = a.trim().parse().map_err(|_| bad())?;
    let n_z: usize = b.trim().parse().map_err(|_| bad())?;
    if n_x < 2 || n_z < 3 || n_x * n_z > 100_000_000 {
        return Err(bad());
    }
    Ok(Resolution { n_x, n_z })
}

/// Evaluate the saved field over the saved workspace: the poses `(xi_z, xi_x, phi(xi_x, xi_z))`
/// of the grid, row-major in (xi_x, xi_z), as batch CSV rows.
fn grid(design: &DesignFile, path: &str, text: &str) -> Result<()> {
    let res = parse_grid(text)?;
    let (Some(ws), Some(field)) = (&design.workspace, &design.field) else {
        return Err(InputError(format!(
            "{path}: --grid needs the design's [workspace] and [field] sections (a design saved by uru3 design)"
        ))
        .into());
    };
    let stdout = std::io::stdout().lock();
    let mut w = csv::Writer::from_writer(std::io::BufWriter::with_capacity(1 << 16, stdout));
    w.write_record(CSV_HEADER)?;
    for pose in res.field_poses(field, ws.xi_x_max) {
        let e = evaluate_pose(
            &design.mechanism,
            design.tolerance.angle,
            &pose,
            Detail::Summary,
        );
        w.write_record(csv_row(&e))?;
    }
    w.flush()?;
    Ok(())
}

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

/// Poses per chunk of batch mode: bounded memory, enough work to spread over the cores.
const CHUNK: usize = 8192;

fn batch(design: &DesignFile, path: &std::path::Path) -> Result<()> {
    let mut reader = PoseReader::open(path)?;
    let mut sink = std::io::BufWriter::with_capacity(1 << 16, std::io::stdout().lock());
    {
        let mut hw = csv::Writer::from_writer(Vec::new());
        hw.write_record(CSV_HEADER)?;
        sink.write_all(
            &hw.into_inner()
                .map_err(|e| anyhow::anyhow!("formatting the CSV header: {e}"))?,
        )?;
    }
    let (mut z, mut x, mut p) = (
        Vec::with_capacity(CHUNK),
        Vec::with_capacity(CHUNK),
        Vec::with_capacity(CHUNK),
    );
    let mut out = vec![KernelOut::default(); CHUNK];
    loop {
        z.clear();
        x.clear();
        p.clear();
        while z.len() < CHUNK {
            match reader.next_pose()? {
                Some(pose) => {
                    z.push(pose.xi_z);
                    x.push(pose.xi_x);
                    p.push(pose.phi);
                }
                None => break,
            }
        }
        if z.is_empty() {
            break;
        }
        let n = z.len();
        evaluate_batch(
            &design.mechanism,
            Poses {
                xi_z: &z,
                xi_x: &x,
                phi: &p,
            },
            true,
            &mut out[..n],
        );
        // Format the rows in parallel, in blocks, then write them in order.
        use rayon::prelude::*;
        let blocks: Vec<Result<Vec<u8>>> = (0..n)
            .collect::<Vec<usize>>()
            .par_chunks(1024)
            .map(|idx| {
                let mut bw = csv::WriterBuilder::new()
                    .has_headers(false)
                    .from_writer(Vec::with_capacity(idx.len() * 200));
                for &i in idx {
                    let k = &out[i];
                    if k.code == Code::Ok {
                        let f = |v: f64| format!("{v:?}");
                        bw.write_record([
                            f(z[i]),
                            f(x[i]),
                            f(p[i]),
                            "ok".to_string(),
                            f(k.index),
                            f(k.det_q),
                            f(k.det_m),
                            f(k.per_source[0]),
                            f(k.per_source[1]),
                            f(k.per_source[2]),
                            f(k.per_source[3]),
                            f(k.det_q * k.det_m),
                            f(k.min_limb),
                            String::new(),
                        ])?;
                    } else {
                        // Failed rows are rare: the scalar path names the limb and the reason.
                        let e = evaluate_pose(
                            &design.mechanism,
                            design.tolerance.angle,
                            &Pose::new(z[i], x[i], p[i]),
                            Detail::Summary,
                        );
                        bw.write_record(csv_row(&e))?;
                    }
                }
                bw.into_inner()
                    .map_err(|e| anyhow::anyhow!("formatting the CSV output: {e}"))
            })
            .collect();
        for b in blocks {
            sink.write_all(&b?).context("writing the CSV output")?;
        }
        if n < CHUNK {
            break;
        }
    }
    sink.flush()?;
    Ok(())
}

fn write_table(out: &mut impl Write, design: &DesignFile, e: &PoseEvaluation) -> Result<()> {
    let m = &design.mechanism;
    writeln!(
        out,
        "design   rp = {}, rb = {}, psi = {} rad, zeta = {} rad, l2 = {}, l3 = {}, tolerance = {} rad",
        m.rp(),
        m.rb(),
        m.psi(),
        m.zeta(),
        m.l2(),
        m.l3(),
        design.tolerance.angle
    )?;
    writeln!(
        out,
        "pose     xi_z = {}, xi_x = {}, phi = {} rad (torsion {:.6})",
        e.pose.xi_z,
        e.pose.xi_x,
        e.pose.phi,
        e.pose.torsion()
    )?;
    writeln!(out, "status   {}", e.status.as_str())?;
    if let Some(r) = &e.reason {
        writeln!(out, "reason   {r}")?;
    }
    let f = |v: Option<f64>| v.map(|x| format!("{x:.10}")).unwrap_or_else(|| "-".into());
    writeln!(out)?;
    writeln!(out, "error index  ΔEmax/(rp·Δθ̄) = {}", f(e.error_index))?;
    if let Some(p) = e.per_source {
        writeln!(
            out,
            "  per source  m=1 {:.6}  m=2 {:.6}  m=3 {:.6}  m=4 {:.6}",
            p[0], p[1], p[2], p[3]
        )?;
    }
    if let Some(x) = e.error_max {
        writeln!(
            out,
            "  ΔEmax = {x:.6e} (length unit, at Δθ̄ = {})",
            design.tolerance.angle
        )?;
    }
    writeln!(
        out,
        "det Q = {}   det M = {}   det Jx = {}",
        f(e.det_q),
        f(e.det_m),
        f(e.det_jx)
    )?;
    if let Some(limbs) = &e.limbs {
        writeln!(out)?;
        writeln!(
            out,
            "limb   theta1     theta2     theta3     theta4     theta5    |w1×w5|    k1        k2        k3        k4"
        )?;
        for l in limbs {
            write!(out, "{:>4}", l.limb)?;
            for t in l.theta {
                write!(out, " {t:>10.6}")?;
            }
            write!(out, " {:>9.6}", l.limb_measure)?;
            for k in l.k {
                write!(out, " {k:>9.5}")?;
            }
            writeln!(out)?;
        }
    }
    Ok(())
}
