//! `uru3 eval`: one pose as a table or JSON, or a CSV of poses streamed to CSV.

use crate::args::EvalArgs;
use anyhow::{Context, Result};
use std::io::Write;
use std::path::Path;
use std::process::ExitCode;
use uru3::eval::batch::{Batch, Columns};
use uru3::eval::kernel::evaluate_batch;
use uru3::eval::report::{evaluate_pose, Detail, PoseEvaluation};
use uru3::io::design_file::DesignFile;
use uru3::kinematics::hardware::{HardwareCheck, Violation};
use uru3::model::hardware::Hardware;
use uru3::model::pose::Pose;
use uru3_answers::answers::calibrated::CompensatedPose;
use uru3_answers::answers::pose::pose_answer;
use uru3_answers::io::batch_csv::{block_rows, csv_row, header_line, write_record};
use uru3_answers::io::input::{grid_poses, load_design, parse_pose, InputError};
use uru3_answers::io::pose_csv::{PoseBlock, PoseCsv, BLOCK_BYTES};

/// Run `uru3 eval`.
pub fn run(args: &EvalArgs) -> Result<ExitCode> {
    let design = load_design(&args.design)?;
    match (&args.pose, &args.poses) {
        (Some(p), None) => {
            let pose = parse_pose(p)?;
            let answer = pose_answer(&design, &pose);
            let mut out = std::io::stdout().lock();
            if args.json {
                // Through a `Value`: its keys in alphabetical order, as this command has
                // always printed them.
                serde_json::to_writer_pretty(&mut out, &serde_json::to_value(&answer)?)?;
                writeln!(out)?;
            } else {
                write_table(&mut out, &design, &answer.evaluation)?;
                if let Some(h) = &answer.hardware {
                    write_hardware(&mut out, &design.hardware, h)?;
                }
                if let Some(c) = &answer.calibrated {
                    write_calibrated(&mut out, c, answer.evaluation.error_index)?;
                }
            }
            Ok(())
        }
        (None, Some(path)) => batch(&design, path),
        (None, None) => match &args.grid {
            Some(g) => grid(&design, &args.design.display().to_string(), g),
            None => Err(InputError("eval: give one of --pose, --poses or --grid".into()).into()),
        },
        _ => Err(InputError("eval: give exactly one of --pose, --poses or --grid".into()).into()),
    }?;
    Ok(ExitCode::SUCCESS)
}

/// Evaluate the saved field over the saved workspace: the poses `(xi_z, xi_x, phi(xi_x, xi_z))`
/// of the grid, row-major in (xi_x, xi_z), as batch CSV rows: through the same kernel and
/// scalar fallback as `--poses` ([`batch_rows`]), so a grid pose written to a pose file gives
/// the same row, digit for digit.
fn grid(design: &DesignFile, path: &str, text: &str) -> Result<()> {
    /// Poses per kernel call.
    const GRID_BLOCK: usize = 4096;
    let mut poses = grid_poses(design, path, text)?.peekable();
    let mut sink = std::io::BufWriter::with_capacity(1 << 16, std::io::stdout().lock());
    sink.write_all(&header_line()?)
        .context("writing the CSV output")?;
    while poses.peek().is_some() {
        let mut block = PoseBlock {
            xi_z: Vec::with_capacity(GRID_BLOCK),
            xi_x: Vec::with_capacity(GRID_BLOCK),
            phi: Vec::with_capacity(GRID_BLOCK),
        };
        for p in poses.by_ref().take(GRID_BLOCK) {
            block.xi_z.push(p.xi_z);
            block.xi_x.push(p.xi_x);
            block.phi.push(p.phi);
        }
        let rows = batch_rows(design, &block)?;
        sink.write_all(&rows).context("writing the CSV output")?;
    }
    sink.flush().context("writing the CSV output")?;
    Ok(())
}

/// Run `uru3 eval --poses`: the batch rows of every pose of the file, in order, on stdout.
fn batch(design: &DesignFile, path: &Path) -> Result<()> {
    let mut sink = std::io::BufWriter::with_capacity(1 << 16, std::io::stdout().lock());
    batch_to(design, path, BLOCK_BYTES, &mut sink)?;
    sink.flush().context("writing the CSV output")?;
    Ok(())
}

/// [`batch`] into `sink`, reading the file in blocks of about `block_bytes` (see
/// [`uru3_answers::io::pose_csv`]). The header is checked before anything is written.
fn batch_to(
    design: &DesignFile,
    path: &Path,
    block_bytes: usize,
    sink: &mut impl Write,
) -> Result<()> {
    let csv = PoseCsv::open(path)?;
    sink.write_all(&header_line()?)
        .context("writing the CSV output")?;
    csv.for_each_block(
        block_bytes,
        |poses| batch_rows(design, &poses),
        |rows| sink.write_all(&rows).context("writing the CSV output"),
    )
}

/// The batch rows of one block of poses: the kernel for all of them (on the rayon pool), and
/// the scalar path for the rare failed rows, which names the limb and the reason.
fn batch_rows(design: &DesignFile, poses: &PoseBlock) -> Result<Vec<u8>> {
    let mut out = Batch::new(poses.len(), Columns::ALL);
    evaluate_batch(&design.mechanism, poses.poses(), &mut out);
    block_rows(
        poses,
        |i| out.row(i),
        |i, rows| {
            let pose = Pose::new(poses.xi_z[i], poses.xi_x[i], poses.phi[i]);
            write_record(rows, csv_row(&summary(design, &pose)))
        },
    )
}

/// The scalar path's summary of one pose (finite or named, [`evaluate_pose`]): the row of
/// `--grid` and of the `--poses` rows that the kernel does not write.
fn summary(design: &DesignFile, pose: &Pose) -> PoseEvaluation {
    evaluate_pose(
        &design.mechanism,
        design.tolerance.angle,
        pose,
        Detail::Summary,
    )
}

/// The hardware lines of the table: each limb's bends and elbow against the ranges, the least
/// clearance and where, and what is broken.
fn write_hardware(out: &mut impl Write, hw: &Hardware, h: &HardwareCheck) -> Result<()> {
    let lim = |v: Option<f64>| v.map_or("not checked".to_string(), |x| format!("{x}"));
    writeln!(out)?;
    writeln!(
        out,
        "hardware (rad): U-joint bend ≤ {}, elbow's included angle in [{}, {}]",
        lim(hw.u_joint_max_bend),
        lim(hw.elbow_min),
        lim(hw.elbow_max)
    )?;
    writeln!(out, "limb   U1 bend    U2 bend    elbow")?;
    for (i, a) in h.angles.iter().enumerate() {
        writeln!(
            out,
            "{:>4} {:>10.6} {:>10.6} {:>10.6}",
            i + 1,
            a.u1_bend,
            a.u2_bend,
            a.elbow
        )?;
    }
    if let (Some(c), Some(min)) = (&h.clearance, hw.min_clearance) {
        let at = match (c.point_a, c.point_b) {
            (Some(p), Some(q)) => format!(
                " at ({:.6}, {:.6}, {:.6}) and ({:.6}, {:.6}, {:.6})",
                p[0], p[1], p[2], q[0], q[1], q[2]
            ),
            _ => " (touching or overlapping)".into(),
        };
        writeln!(
            out,
            "least clearance {:.6} between {} and {}{at}; required {min}",
            c.distance, c.a, c.b
        )?;
    }
    if h.holds() {
        writeln!(out, "hardware limits: all held")?;
    } else {
        for v in &h.violations {
            let line = match v {
                Violation::Bend {
                    limb,
                    joint,
                    angle,
                    max,
                } => format!(
                    "limb {}: U{joint} bends {angle:.6} rad, beyond {max}",
                    limb + 1
                ),
                Violation::Elbow { limb, angle, .. } => format!(
                    "limb {}: elbow {angle:.6} rad, outside [{}, {}]",
                    limb + 1,
                    lim(hw.elbow_min),
                    lim(hw.elbow_max)
                ),
                // Distance 0: they touch or overlap, which breaks every clearance (also 0).
                Violation::Clearance { at, min } if at.distance == 0.0 => format!(
                    "{} and {} touch or overlap; required {min} apart",
                    at.a, at.b
                ),
                Violation::Clearance { at, min } => format!(
                    "{} and {} {:.6} apart, less than {min}",
                    at.a, at.b, at.distance
                ),
            };
            writeln!(out, "BROKEN   {line}")?;
        }
    }
    Ok(())
}

/// The table's lines for a design with `[calibration]`: the readings that put the built
/// mechanism at the pose, O's displacement there, and that on the error index's scale.
fn write_calibrated(
    out: &mut impl Write,
    c: &CompensatedPose,
    error_index: Option<f64>,
) -> Result<()> {
    writeln!(out)?;
    writeln!(out, "calibrated: the built mechanism of [calibration]")?;
    let (Some(t), Some(d), Some(n)) = (
        c.compensated_readings,
        c.center_displacement,
        c.center_displacement_norm,
    ) else {
        writeln!(
            out,
            "  {}: {}",
            c.status.as_str(),
            c.reason.as_deref().unwrap_or("")
        )?;
        return Ok(());
    };
    let f = |v: Option<f64>| v.map(|x| format!("{x:.10}")).unwrap_or_else(|| "-".into());
    writeln!(
        out,
        "  compensated readings  theta1 = {:.12}, theta2 = {:.12}, theta3 = {:.12} rad",
        t[0], t[1], t[2]
    )?;
    writeln!(
        out,
        "  O displaced there     ({:.6e}, {:.6e}, {:.6e}), |dO| = {n:.6e} (base axes, length unit)",
        d[0], d[1], d[2]
    )?;
    writeln!(
        out,
        "  |dO|/(rp·Δθ̄) = {}   against the error index {}: {} of it",
        f(c.displacement_index),
        f(error_index),
        f(c.fraction_of_error_index)
    )?;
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

#[cfg(test)]
mod tests {
    use super::*;
    use uru3::eval::batch::Code;
    use uru3::eval::kernel::Poses;
    use uru3::eval::schema::NUMBERS;
    use uru3_answers::io::batch_csv::CSV_HEADER;

    /// The rows the batch path wrote before it read in parallel blocks, one pose at a time:
    /// one csv reader over the whole file, the kernel on that pose alone, `{:?}` and the csv
    /// writer for ok rows, the scalar path's `csv_row` for the others.
    fn one_pose_at_a_time(design: &DesignFile, text: &str) -> Vec<u8> {
        let mut r = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_reader(text.as_bytes());
        let h = r.headers().unwrap().clone();
        let col = |n: &str| h.iter().position(|x| x == n).unwrap();
        let c = [col("xi_z"), col("xi_x"), col("phi")];
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record(CSV_HEADER).unwrap();
        for rec in r.records() {
            let rec = rec.unwrap();
            let [z, x, p] = c.map(|i| rec[i].parse::<f64>().unwrap());
            let mut k = Batch::new(1, Columns::ALL);
            let poses = Poses {
                xi_z: &[z],
                xi_x: &[x],
                phi: &[p],
            };
            evaluate_batch(&design.mechanism, poses, &mut k);
            let k = k.row(0);
            if k.code == Code::Ok {
                let f = |v: f64| format!("{v:?}");
                let pose = [z, x, p].map(f).into_iter();
                let numbers = NUMBERS.iter().map(|c| f((c.of_row)(&k)));
                let row = pose
                    .chain(["ok".to_string()])
                    .chain(numbers)
                    .chain([String::new()]);
                w.write_record(row).unwrap();
            } else {
                let e = evaluate_pose(
                    &design.mechanism,
                    design.tolerance.angle,
                    &Pose::new(z, x, p),
                    Detail::Summary,
                );
                w.write_record(csv_row(&e)).unwrap();
            }
        }
        w.into_inner().unwrap()
    }

    /// Poses over the whole workspace and beyond it (singular and unreachable rows among them),
    /// with CRLF and LF endings, blank lines, quoted fields and reordered columns.
    fn poses_text(n: usize) -> String {
        let mut t = String::from("phi,\"xi_z\",xi_x,note\r\n");
        for i in 0..n {
            let f = i as f64;
            let z = (f * 0.618).rem_euclid(std::f64::consts::TAU);
            let x = (f * 0.377).rem_euclid(2.0);
            let p = (f * 0.911).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
            match i % 5 {
                0 => t.push_str("0,0,0,singular\n"),
                1 => t.push_str(&format!("\"{p}\",{z},{x},\"a,\nb\"\r\n")),
                2 => t.push_str(&format!("\n{p}, {z} ,{x},\r\n")),
                _ => t.push_str(&format!("{p:e},{z},{x},x\n")),
            }
        }
        t
    }

    #[test]
    fn batch_blocks_equal_one_pose_at_a_time() {
        let dir = tempfile::tempdir().unwrap();
        let reference = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/reference.toml"),
        )
        .unwrap();
        let short = reference
            .replace("l2 = 1.2", "l2 = 0.6")
            .replace("l3 = 1.3", "l3 = 0.7");
        let text = poses_text(2000);
        let poses = dir.path().join("poses.csv");
        std::fs::write(&poses, &text).unwrap();
        for (name, toml) in [("reference.toml", &reference), ("short.toml", &short)] {
            let path = dir.path().join(name);
            std::fs::write(&path, toml).unwrap();
            let design = load_design(&path).unwrap();
            let want = one_pose_at_a_time(&design, &text);
            let body = String::from_utf8_lossy(&want);
            let statuses: &[&str] = match name {
                "reference.toml" => &["ok", "singular"],
                _ => &["ok", "unreachable"],
            };
            for status in statuses {
                assert!(
                    body.contains(&format!(",{status},")),
                    "{name}: no {status} rows"
                );
            }
            for block in [50, 333, 4096, BLOCK_BYTES] {
                let mut got = Vec::new();
                batch_to(&design, &poses, block, &mut got).unwrap();
                assert!(got == want, "{name}, block {block}: output differs");
            }
        }
    }
}
