//! `uru3 fk`: forward kinematics. With `--theta`, every orientation that one triple of actuated
//! angles assembles, with the account of the eight roots that shows none is missing (table or
//! JSON list). With `--path` and `--start`, one assembly mode followed along a CSV of actuated
//! angles, streamed to CSV.

use crate::args::FkArgs;
use anyhow::{anyhow, Context, Result};
use std::io::Write;
use std::path::Path;
use std::process::ExitCode;
use uru3::certify::fk::certify_fk;
use uru3::io::design_file::DesignFile;
use uru3::kinematics::fk::{forward_kinematics, FkSolutions, TrackError, TrackOptions, Tracker};
use uru3_answers::answers::calibrated::{BuiltAssembly, BuiltStatus};
use uru3_answers::answers::fk::{built_assemblies, certified_fk_text, elbow_signs, solutions_json};
use uru3_answers::io::input::{
    load_design, parse_pose_flag, parse_triple, InputError, TripleReader,
};

/// The columns of an actuated-angle path, and the names of `--theta`'s values.
pub const THETA_COLUMNS: [&str; 3] = ["theta1", "theta2", "theta3"];

/// The CSV columns of `--path` output, in order.
pub const TRACK_HEADER: [&str; 9] = [
    "step", "theta1", "theta2", "theta3", "xi_z", "xi_x", "phi", "det_q", "det_m",
];

/// Run `uru3 fk`.
pub fn run(args: &FkArgs) -> Result<ExitCode> {
    let design = load_design(&args.design)?;
    match (&args.theta, &args.path, &args.start) {
        (Some(t), None, None) => {
            let theta = parse_triple(t, "--theta", THETA_COLUMNS)?;
            let fk = forward_kinematics(&design.mechanism, theta)
                .map_err(|e| anyhow!("fk at theta = {theta:?}: {e}"))?;
            if let Some(reason) = fk.certificate.incomplete_reason() {
                eprintln!("warning: the solution count is not certified: {reason}");
            }
            if args.json {
                let proof = certify_fk(&design.mechanism, theta);
                if !proof
                    .as_ref()
                    .is_ok_and(|c| c.complete && c.unproved.is_empty())
                {
                    eprintln!("warning: {}", certified_fk_text(&proof));
                }
            }
            let mut out = std::io::stdout().lock();
            if args.json {
                let list = solutions_json(&design, theta, &fk.solutions);
                serde_json::to_writer_pretty(&mut out, &list)?;
                writeln!(out)?;
            } else {
                write_table(&mut out, &design, theta, &fk)?;
            }
            Ok(ExitCode::SUCCESS)
        }
        (None, Some(path), Some(start)) => {
            track(&design, path, start)?;
            Ok(ExitCode::SUCCESS)
        }
        _ => Err(InputError(
            "fk: give --theta T1,T2,T3, or --path FILE.csv with --start XI_Z,XI_X,PHI".into(),
        )
        .into()),
    }
}

/// Signs as `+1 -1 +1`.
fn signed_triple(v: [i64; 3]) -> String {
    v.map(|e| format!("{e:+}")).join(" ")
}

fn sign_char(s: i8) -> char {
    if s < 0 {
        '-'
    } else {
        '+'
    }
}

fn write_table(
    out: &mut impl Write,
    design: &DesignFile,
    theta: [f64; 3],
    fk: &FkSolutions,
) -> Result<()> {
    let m = &design.mechanism;
    let elbows = signed_triple(elbow_signs(m.elbows()));
    writeln!(
        out,
        "design   rp = {}, rb = {}, psi = {} rad, zeta = {} rad, l2 = {}, l3 = {}, elbows {elbows}",
        m.rp(),
        m.rb(),
        m.psi(),
        m.zeta(),
        m.l2(),
        m.l3()
    )?;
    writeln!(
        out,
        "theta    {:.9} {:.9} {:.9} rad",
        theta[0], theta[1], theta[2]
    )?;
    let c = &fk.certificate;
    let status = match c.incomplete_reason() {
        None => "complete: 8 distinct roots account for all of them".to_string(),
        Some(r) => format!("NOT certified: {r}"),
    };
    writeln!(
        out,
        "roots    {} of {} (Bezout) refined, min separation {:.2e}, max residual {:.2e}: {status}",
        c.refined, c.bezout, c.min_separation, c.max_residual
    )?;
    writeln!(
        out,
        "         {} real: {} assembled{}, {} out of reach, {} limb-singular; {} complex",
        c.real_roots,
        c.assembled,
        if c.flipped > 0 {
            format!(
                " ({} of them closing some limb with the other elbow)",
                c.flipped
            )
        } else {
            String::new()
        },
        c.unreachable,
        c.limb_singular,
        c.complex_roots
    )?;
    writeln!(
        out,
        "proof    {}",
        certified_fk_text(&certify_fk(&design.mechanism, theta))
    )?;
    if fk.solutions.is_empty() {
        writeln!(
            out,
            "no assembly: the design does not reach these actuated angles"
        )?;
        return Ok(());
    }
    writeln!(
        out,
        "axes: + where the canonical w2 is the actuator's joint-2 axis, - where opposite (that limb closes with the other elbow);"
    )?;
    writeln!(
        out,
        "mode: the canonical elbows the design's ({elbows}) become, with the signs of det Q, det M"
    )?;
    writeln!(
        out,
        "{:>2} {:>13} {:>13} {:>13} {:>11} {:>11} {:>4} {:>10} {:>9} {:>9}",
        "#", "xi_z", "xi_x", "phi", "det Q", "det M", "axes", "mode", "min limb", "min elbow"
    )?;
    for (k, s) in fk.solutions.iter().enumerate() {
        let min = |v: [f64; 3]| v.iter().copied().fold(f64::INFINITY, f64::min);
        writeln!(
            out,
            "{:>2} {:>13.9} {:>13.9} {:>13.9} {:>11.6} {:>11.6} {:>4} {:>10} {:>9.4} {:>9.4}{}",
            k + 1,
            s.pose.xi_z,
            s.pose.xi_x,
            s.pose.phi,
            s.det_q,
            s.det_m,
            s.axis_signs.map(sign_char).iter().collect::<String>(),
            format!(
                "{} {}{}",
                s.elbows
                    .map(|e| sign_char(e.sign() as i8))
                    .iter()
                    .collect::<String>(),
                sign_char(s.signs.det_q),
                sign_char(s.signs.det_m)
            ),
            min(s.limb_measures),
            min(s.elbow_measures),
            if s.multiplicity > 1 {
                format!("  (multiplicity {})", s.multiplicity)
            } else {
                String::new()
            }
        )?;
    }
    if let Some(built) = built_assemblies(design, theta, &fk.solutions) {
        write_built(out, &built)?;
    }
    Ok(())
}

/// The table's lines for a design with `[calibration]`: where the built mechanism is at these
/// readings, per assembly (the same numbering), and O's displacement there.
fn write_built(out: &mut impl Write, built: &[BuiltAssembly]) -> Result<()> {
    writeln!(
        out,
        "calibrated: the built mechanism of [calibration] at these readings, per assembly; O's displacement in base axes (length unit)"
    )?;
    writeln!(
        out,
        "{:>2} {:>13} {:>13} {:>13} {:>13} {:>13} {:>13} {:>11}",
        "#", "xi_z", "xi_x", "phi", "dO x", "dO y", "dO z", "|dO|"
    )?;
    for (k, b) in built.iter().enumerate() {
        match (
            b.status,
            b.xi_z,
            b.xi_x,
            b.phi,
            b.center_displacement,
            b.center_displacement_norm,
        ) {
            (BuiltStatus::Ok, Some(z), Some(x), Some(p), Some(d), Some(n)) => writeln!(
                out,
                "{:>2} {z:>13.9} {x:>13.9} {p:>13.9} {:>13.6e} {:>13.6e} {:>13.6e} {n:>11.4e}",
                k + 1,
                d[0],
                d[1],
                d[2]
            )?,
            _ => writeln!(
                out,
                "{:>2} {}: {}",
                k + 1,
                b.status.as_str(),
                b.reason.as_deref().unwrap_or("")
            )?,
        }
    }
    Ok(())
}

/// Follow the mode of `--start` along the path file; rows are written as they are tracked.
fn track(design: &DesignFile, path: &Path, start: &str) -> Result<()> {
    let start = parse_pose_flag(start, "--start")?.rotation();
    let shown = path.display().to_string();
    let mut reader = TripleReader::open(path, "path file", THETA_COLUMNS)?;
    let first = reader
        .next_triple()?
        .ok_or_else(|| InputError(format!("{shown}: the path has no rows")))?;
    let (mut tracker, p0) = Tracker::new(&design.mechanism, first, &start, TrackOptions::default())
        .map_err(|e| match e {
            TrackError::Start { .. } => anyhow::Error::from(InputError(format!(
                "{shown}:{}: --start: {e}",
                reader.line()
            ))),
            e => anyhow!("{shown}:{}: tracking stopped: {e}", reader.line()),
        })?;
    let stdout = std::io::stdout().lock();
    let mut w = csv::Writer::from_writer(std::io::BufWriter::new(stdout));
    w.write_record(TRACK_HEADER)?;
    let f = |v: f64| format!("{v:?}");
    let write = |w: &mut csv::Writer<_>, step: usize, t: &uru3::kinematics::fk::TrackPoint| {
        w.write_record([
            step.to_string(),
            f(t.theta[0]),
            f(t.theta[1]),
            f(t.theta[2]),
            f(t.pose.xi_z),
            f(t.pose.xi_x),
            f(t.pose.phi),
            f(t.det_q),
            f(t.det_m),
        ])
    };
    write(&mut w, 0, &p0)?;
    let mut step = 0;
    while let Some(theta) = reader.next_triple()? {
        step += 1;
        match tracker.advance(theta) {
            Ok(point) => write(&mut w, step, &point)?,
            Err(e) => {
                w.flush()?;
                return Err(anyhow!("{shown}:{}: tracking stopped: {e}", reader.line()));
            }
        }
    }
    w.flush().context("writing the CSV output")?;
    Ok(())
}
