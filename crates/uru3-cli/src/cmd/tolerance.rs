//! `uru3 tolerance`: the full geometric error model at one pose (`--pose`) or over a saved
//! design's workspace (`--grid`): the paper's index, the first-order worst case of every
//! parameter, the exact error by Monte Carlo, and the error budget (`uru3::accuracy::tolerance`).

use crate::args::ToleranceArgs;
use anyhow::Result;
use std::io::Write;
use std::process::ExitCode;
use uru3::accuracy::tolerance::{analyse_pose, MonteCarloOptions, ToleranceReport, DEFAULT_SEED};
use uru3::io::design_file::DesignFile;
use uru3::model::pose::Pose;
use uru3::model::tolerances::ToleranceClass;
use uru3_answers::io::flags::{distribution_flag, samples_flag, seed_flag};
use uru3_answers::io::input::{grid_poses, load_design, parse_pose, InputError};

/// Most Monte Carlo samples of one run, poses × samples per pose: about an hour on two cores
/// (≈ 2·10⁵ re-closures/s measured on a 2-core Intel Xeon), so that no grid and sample count
/// asks for a run of days (no input makes a command run without end).
pub const MAX_TOTAL_SAMPLES: usize = 1_000_000_000;

/// Run `uru3 tolerance`.
pub fn run(args: &ToleranceArgs) -> Result<ExitCode> {
    let design = load_design(&args.design)?;
    let opts = MonteCarloOptions {
        samples: samples_flag(args.samples.as_deref())?,
        distribution: distribution_flag(args.distribution.as_deref())?,
        seed: seed_flag(args.seed.as_deref(), DEFAULT_SEED)?,
    };
    let path = args.design.display().to_string();
    let analyse = |pose: &Pose| analyse_pose(&design.mechanism, &design.tolerance, pose, &opts);
    let mut out = std::io::stdout().lock();
    match (&args.pose, &args.grid) {
        (Some(p), None) => {
            let report = analyse(&parse_pose(p)?);
            if args.json {
                serde_json::to_writer_pretty(&mut out, &report)?;
                writeln!(out)?;
            } else {
                write_pose_table(&mut out, &design, &path, &report)?;
            }
        }
        (None, Some(g)) => {
            let poses: Vec<Pose> = grid_poses(&design, &path, g)?.collect();
            let total = poses.len().saturating_mul(opts.samples);
            if total > MAX_TOTAL_SAMPLES {
                return Err(InputError(format!(
                    "--grid {g} with --samples {}: {} poses × {} samples = {total:.3e} re-closures, \
                     more than the {MAX_TOTAL_SAMPLES:.0e} of one run (about an hour on two cores); \
                     use a coarser grid or fewer samples",
                    opts.samples,
                    poses.len(),
                    opts.samples,
                    total = total as f64
                ))
                .into());
            }
            if args.json {
                let reports: Vec<ToleranceReport> = poses.iter().map(analyse).collect();
                serde_json::to_writer_pretty(&mut out, &reports)?;
                writeln!(out)?;
            } else {
                write_grid_header(&mut out, &design, &path, &opts)?;
                for pose in &poses {
                    write_grid_row(&mut out, &analyse(pose))?;
                }
            }
        }
        _ => {
            return Err(InputError("tolerance: give exactly one of --pose or --grid".into()).into())
        }
    }
    out.flush()?;
    Ok(ExitCode::SUCCESS)
}

fn tolerance_line(design: &DesignFile) -> String {
    let t = &design.tolerance;
    ToleranceClass::ALL
        .iter()
        .map(|&c| {
            let unit = if c.is_length() { "" } else { " rad" };
            let given = if t.given(c).is_some() { "" } else { "*" };
            format!(
                "{} {:e}{unit}{given}",
                c.key(),
                t.class(c, design.mechanism.rp())
            )
        })
        .collect::<Vec<_>>()
        .join(", ")
}

fn f(v: Option<f64>, digits: usize) -> String {
    v.map(|x| format!("{x:.digits$}"))
        .unwrap_or_else(|| "-".into())
}

/// The Monte Carlo max, p99, p95, mean and rms, formatted.
fn mc_stats(r: &ToleranceReport, digits: usize) -> [String; 5] {
    [r.mc_max, r.mc_p99, r.mc_p95, r.mc_mean, r.mc_rms].map(|v| f(v, digits))
}

fn write_pose_table(
    out: &mut impl Write,
    design: &DesignFile,
    path: &str,
    r: &ToleranceReport,
) -> Result<()> {
    let scale = design.mechanism.rp() * design.tolerance.angle;
    writeln!(out, "design      {path} (rp = {})", design.mechanism.rp())?;
    writeln!(
        out,
        "pose        xi_z = {}, xi_x = {}, phi = {} rad",
        r.pose.xi_z, r.pose.xi_x, r.pose.phi
    )?;
    writeln!(out, "status      {}", r.status.as_str())?;
    if let Some(reason) = &r.reason {
        writeln!(out, "reason      {reason}")?;
    }
    writeln!(
        out,
        "tolerances  {} (lengths in the design's unit; * = default)",
        tolerance_line(design)
    )?;
    writeln!(out)?;
    writeln!(
        out,
        "errors of O normalised by rp·Δθ̄ = {scale:e} (like the paper's index)"
    )?;
    writeln!(
        out,
        "  {:<48}{}",
        "paper index (4 sources, first order)",
        f(r.paper_index, 6)
    )?;
    writeln!(
        out,
        "  {:<48}{}   paper share {}",
        format!(
            "linear worst case ({} parameters, first order)",
            r.parameters
        ),
        f(r.linear_worst_case, 6),
        r.paper_share
            .map(|s| format!("{:.1} %", 100.0 * s))
            .unwrap_or_else(|| "-".into())
    )?;
    writeln!(
        out,
        "  {:<48}{}   exact/linear {}   (paper sources alone {})",
        "exact at the worst-case errors",
        f(r.exact_worst_case, 6),
        f(r.exact_over_linear, 6),
        f(r.paper_exact_over_linear, 6)
    )?;
    writeln!(
        out,
        "  Monte Carlo, {} samples, {}, seed {} (exact re-closure, {} failed):",
        r.mc_samples,
        r.distribution.as_str(),
        r.seed,
        r.mc_failed
            .map(|n| n.to_string())
            .unwrap_or_else(|| "-".into())
    )?;
    let [max, p99, p95, mean, rms] = mc_stats(r, 6);
    writeln!(
        out,
        "    max {max}   p99 {p99}   p95 {p95}   mean {mean}   rms {rms}   largest |exact - linear| {}",
        f(r.mc_max_remainder, 6)
    )?;
    if let Some(classes) = &r.by_class {
        writeln!(out)?;
        writeln!(out, "worst case of each class alone (first order)")?;
        for c in classes {
            writeln!(
                out,
                "  {:<18} {:>10.3e}  {:>10.6}",
                c.class.key(),
                c.tolerance,
                c.linear_worst_case
            )?;
        }
    }
    if let Some(budget) = &r.budget {
        writeln!(out)?;
        writeln!(
            out,
            "budget: first-order effect on O of each parameter at its tolerance"
        )?;
        writeln!(
            out,
            "  rank  parameter                 class               tolerance      effect"
        )?;
        for (k, b) in budget.iter().enumerate() {
            writeln!(
                out,
                "  {:>4}  {:<25} {:<18} {:>10.3e}  {:>10.6}",
                k + 1,
                b.parameter,
                b.class.key(),
                b.tolerance,
                b.effect
            )?;
        }
    }
    Ok(())
}

fn write_grid_header(
    out: &mut impl Write,
    design: &DesignFile,
    path: &str,
    opts: &MonteCarloOptions,
) -> Result<()> {
    writeln!(
        out,
        "design {path}; tolerances {}; Monte Carlo {} samples, {}, seed {}; errors of O / (rp·Δθ̄)",
        tolerance_line(design),
        opts.samples,
        opts.distribution.as_str(),
        opts.seed
    )?;
    writeln!(
        out,
        "{:>9} {:>9} {:>9} {:<11} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10} {:>9}  top parameter",
        "xi_z", "xi_x", "phi", "status", "paper", "linear", "mc_max", "mc_p99", "mc_p95", "mc_mean",
        "mc_rms", "ex/lin"
    )?;
    Ok(())
}

fn write_grid_row(out: &mut impl Write, r: &ToleranceReport) -> Result<()> {
    let top = r
        .budget
        .as_ref()
        .and_then(|b| b.first())
        .map(|b| b.parameter.as_str())
        .unwrap_or("-");
    let [max, p99, p95, mean, rms] = mc_stats(r, 4);
    writeln!(
        out,
        "{:>9.5} {:>9.5} {:>9.5} {:<11} {:>10} {:>10} {max:>10} {p99:>10} {p95:>10} {mean:>10} {rms:>10} {:>9}  {top}",
        r.pose.xi_z,
        r.pose.xi_x,
        r.pose.phi,
        r.status.as_str(),
        f(r.paper_index, 4),
        f(r.linear_worst_case, 4),
        f(r.exact_over_linear, 5)
    )?;
    Ok(())
}
