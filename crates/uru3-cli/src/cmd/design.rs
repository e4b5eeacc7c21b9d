//! `uru3 design`: the optimum design for a specification, written to a folder.

use crate::args::DesignArgs;
use crate::output::{outln, OutputSet, SetKind};
use crate::settings::{progress_target, settle_spec};
use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Mutex;
use std::time::Instant;
use uru3::design::flow::{self, DesignOutcome, Designed, FlowSettings, PAPER_MAX_ERROR_INDEX};
use uru3::design::optimisation::{Observer, Spec};
use uru3::design::verdict::verdict;
use uru3::eval::hardware::AtPose;
use uru3::model::hardware::Hardware;
use uru3_answers::answers::design::{
    delivered_design_file, design_toml, field_note, is_summary, summary, verdict_text,
};

/// The output set of `uru3 design`: a folder replaced only when uru3's marker says it is a
/// design set and its `summary.json` is one.
static DESIGN_SET: SetKind = SetKind {
    name: "design",
    summary: "summary.json",
    is_summary,
};

/// Progress on stderr through indicatif; hidden when stderr is not a terminal or with --quiet.
struct Progress {
    bar: ProgressBar,
    stage: Mutex<String>,
}

impl Progress {
    fn new(quiet: bool) -> Self {
        let bar = ProgressBar::with_draw_target(Some(0), progress_target(quiet));
        bar.set_style(
            ProgressStyle::with_template(
                "{spinner} {elapsed_precise} [{bar:30}] {pos}/{len} {msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        Self {
            bar,
            stage: Mutex::new(String::new()),
        }
    }
}

impl Observer for Progress {
    fn stage(&self, name: &str) {
        if let Ok(mut s) = self.stage.lock() {
            *s = name.to_string();
        }
        self.bar.set_position(0);
        self.bar.set_message(name.to_string());
    }
    fn observe(&self, done: usize, total: usize, best: f64) {
        self.bar.set_length(total as u64);
        self.bar.set_position(done.min(total) as u64);
        let stage = self.stage.lock().map(|s| s.clone()).unwrap_or_default();
        self.bar.set_message(format!("{stage}: best {best:.4}"));
    }
}

/// The hardware line of the terminal summary.
fn hardware_lines(d: &Designed, hw: &Hardware) -> Option<String> {
    let h = d.hardware.as_ref()?;
    let r = d.evaluation.finest_resolution();
    let f = |v: Option<f64>| v.map_or("not checked".into(), |x| format!("{x:.4}"));
    let at = |a: Option<AtPose>| a.map(|a| a.value);
    let mut t = format!(
        "  hardware on the {}x{} grid ({} of {} poses assemble): largest U-joint bend {} rad (limit {}), elbow {}..{} rad (range [{}, {}])",
        r.n_x,
        r.n_z,
        h.checked,
        h.poses,
        f(at(h.max_bend)),
        f(hw.u_joint_max_bend),
        f(at(h.min_elbow)),
        f(at(h.max_elbow)),
        f(hw.elbow_min),
        f(hw.elbow_max),
    );
    if let Some((c, p)) = h.least_clearance {
        t.push_str(&format!(
            "\n    least clearance {:.4} (required {}) between {} and {} at xi_z = {:.3}, xi_x = {:.3}, phi = {:.3} rad",
            c.distance,
            f(hw.min_clearance),
            c.a,
            c.b,
            p.xi_z,
            p.xi_x,
            p.phi
        ));
    }
    t.push_str(&if h.holds() {
        "\n    every hardware limit held".to_string()
    } else {
        format!(
            "\n    poses breaking: bend {}, elbow {}, clearance {}",
            h.broken[0], h.broken[1], h.broken[2]
        )
    });
    Some(t)
}

fn print_summary(outcome: &DesignOutcome, spec: &Spec, seconds: f64) -> std::io::Result<()> {
    outln!("{}", verdict_text(&verdict(outcome, spec)))?;
    let stages: Vec<String> = outcome
        .stages
        .iter()
        .map(|(n, t)| format!("{n} {t:.1} s"))
        .collect();
    outln!("stages: {}", stages.join(", "))?;
    let Some(d) = &outcome.design else {
        return outln!("no design delivered");
    };
    let m = &d.mechanism;
    let e = &d.evaluation;
    outln!()?;
    outln!(
        "design for xi_x_max = {} rad, zeta = {} rad:",
        d.xi_x_max,
        m.zeta()
    )?;
    outln!(
        "  rb/rp = {:.4}   psi = {:.4} rad ({:.2}°)   l2/rp = {:.4}   l3/rp = {:.4}   elbows {:?}   signs det Q {:+}, det M {:+}",
        m.rb() / m.rp(),
        m.psi(),
        m.psi().to_degrees(),
        m.l2() / m.rp(),
        m.l3() / m.rp(),
        m.elbows().map(|x| x.sign() as i32),
        d.mode.signs.det_q,
        d.mode.signs.det_m
    )?;
    let f = |v: Option<f64>| {
        v.map(|x| format!("{x:.4}"))
            .unwrap_or_else(|| "none (singular or unreachable)".into())
    };
    outln!(
        "  Max(ΔEmax)/(rp·Δθ̄) = {}   (paper: {PAPER_MAX_ERROR_INDEX} for xi_x_max = 1.3, zeta = 0)",
        f(e.max_error_index.map(|x| x.value))
    )?;
    if let (Some(x), Some(c)) = (e.max_error_index, e.refinement_change) {
        outln!(
            "    at xi_x = {:.4}, xi_z = {:.4} rad; grid max {}, stable to {:.2} % after {} refinement levels",
            x.xi_x,
            x.xi_z,
            f(e.grid_max_error_index),
            100.0 * c,
            e.refinement_levels
        )?;
    }
    if e.singular + e.unreachable > 0 {
        outln!(
            "    {} of {} samples are singular and {} unreachable; the largest index over the regular samples is {}",
            e.singular,
            e.samples.len(),
            e.unreachable,
            f(e.grid_max_error_index)
        )?;
    }
    if let Some(note) = field_note(d) {
        outln!("  {note}")?;
    }
    outln!(
        "  pointwise bound = {}   ring-wise bound = {}   surface bound = {} (fields with torsion rate ≤ {:.3})   field rate = {:.3} (limit {})",
        f(d.bounds.pointwise),
        f(d.bounds.continuity),
        f(d.bounds.surface),
        d.surface_rate,
        d.field_rate,
        spec.max_torsion_rate
    )?;
    outln!(
        "  margins: min |det Q| = {}   min |det M| = {}   min limb measure = {}   (required {}/{}/{}; {})",
        f(e.min_abs_det_q.map(|x| x.value)),
        f(e.min_abs_det_m.map(|x| x.value)),
        f(e.min_limb_measure),
        spec.margins.det_q,
        spec.margins.det_m,
        spec.margins.limb,
        if e.margins_met { "met" } else { "NOT met" }
    )?;
    if let Some(t) = hardware_lines(d, &spec.hardware) {
        outln!("{t}")?;
    }
    outln!("  time {seconds:.1} s")
}

/// Run `uru3 design`: check `--out` (before any work), find the design, write its output set
/// (replacing the folder as a whole, `crate::output::OutputSet`), then print the summary. The
/// files are written before anything is printed, so a closed stdout (`| head -1`) loses none.
pub fn run(args: &DesignArgs) -> Result<ExitCode> {
    let spec = settle_spec(&args.into())?;
    let mut set = match &args.out {
        Some(out) => OutputSet::prepare(out, false, &DESIGN_SET)?,
        None => OutputSet::prepare(&PathBuf::from("out/design"), true, &DESIGN_SET)?,
    };
    let settings = FlowSettings::default();
    let progress = Progress::new(args.quiet);
    let t0 = Instant::now();
    let outcome = flow::run(&spec, &settings, &progress)?;
    let seconds = t0.elapsed().as_secs_f64();
    progress.bar.finish_and_clear();
    write_outputs(&mut set, Path::new(""), &outcome, &spec, seconds)?;
    let shown = set.shown().to_path_buf();
    set.commit()?;
    let printed = print_summary(&outcome, &spec, seconds)
        .and_then(|()| outln!("\nwrote {}", shown.display()));
    match printed {
        // The reader has gone (`| head -1`): the files are written, and the status must still
        // say whether the spec is met under --strict.
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {}
        r => r?,
    }
    Ok(if args.strict && !verdict(&outcome, &spec).is_met() {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    })
}

/// Write the files of a run into the set, under the subfolder `sub` ("" for the top).
fn write_outputs(
    set: &mut OutputSet,
    sub: &Path,
    outcome: &DesignOutcome,
    spec: &Spec,
    seconds: f64,
) -> Result<()> {
    let summary = summary(outcome, spec, seconds);
    let summary_text = serde_json::to_string_pretty(&summary)?;
    if let Some(file) = delivered_design_file(outcome, spec) {
        set.write(
            &sub.join("design.toml"),
            design_toml(&file, outcome, spec).as_bytes(),
        )?;
    }
    set.write(
        &sub.join("summary.json"),
        (summary_text.clone() + "\n").as_bytes(),
    )?;
    let html = crate::render::render_report(outcome, spec, seconds, &summary_text)?;
    set.write(&sub.join("report.html"), html.as_bytes())?;
    if let Some(a) = &outcome.alternative {
        // The free-zeta design, as a run of its own: its zeta fixed, the requested inclination.
        let alt_spec = Spec {
            zeta: a.design.mechanism.zeta(),
            zeta_range: None,
            ..spec.clone()
        };
        let alt = DesignOutcome::new(
            a.spec_met,
            Some(a.design.clone()),
            a.design.xi_x_max,
            Vec::new(),
        );
        write_outputs(set, &sub.join("alternative"), &alt, &alt_spec, seconds)?;
    }
    Ok(())
}
