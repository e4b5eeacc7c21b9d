//! `uru3 chart`: design charts (the paper's Figs. 8 and 9), one optimum design per point of a
//! sweep, and two reach charts: the largest inclination with a continuous singularity-free field
//! against `zeta` (`reach`) and against the singularity margin (`margin`). Rows are appended to
//! the table as points finish, so an interrupted run resumes where it stopped; `--shard K/N` and
//! `merge` spread a sweep over machines. What a resumed run or a merge reuses is validated row
//! by row as it is read into typed rows ([`uru3_answers::chart_rows`], [`table`]); one run at a time writes a
//! folder (`DIR/chart.lock`); a kill at any write leaves a folder that the next run resumes:
//! the header is written whole or not at all, a torn last row is cut off and computed again,
//! every other output is written to a temporary name and renamed, the table before the pages
//! drawn from it.

mod record;
mod table;

use crate::args::ChartArgs;
use crate::output::outln;
use crate::settings::{margin_flag, progress_target, settle_spec, xi_x_max_flag, zeta_flag};
use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};
use std::collections::{BTreeMap, BTreeSet};
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;
use uru3::design::flow::{self, FlowSettings, MARGIN_SAFETY};
use uru3::design::optimisation::{search_reach, Silent, SolverSettings, Spec};
use uru3::io::spec_file::{parse_chart_sweep, SweepText};
use uru3::model::modes::Margins;
use uru3_answers::io::atomic::write_atomically;
use uru3_answers::io::input::InputError;

use record::Record;
use std::process::ExitCode;
use table::{Table, TornTail};
use uru3_answers::chart_rows::{
    self, cell_text, value, ChartRow, Elbows, Key, Kind, MarginRow, MarginSettings, Num, ReachRow,
    Row, RunSettings, Status, REACH_LIMIT,
};
mod merge;
use merge::merge;
mod points;
use points::{chart_row, margin_row, reach_row};

/// The margin chart's default sweep.
const MARGIN_SWEEP: &str = "0.01:0.1:0.01";

/// `0.3,0.9,1.3` or `start:stop:step` (stop included), in radians.
pub fn parse_list(flag: &str, text: &str) -> Result<Vec<f64>, InputError> {
    let bad = |why: &str| {
        InputError(format!(
            "--{flag}: {why} in '{text}' (give a list a,b,c or start:stop:step)"
        ))
    };
    let num = |s: &str| -> Result<f64, InputError> {
        match s.trim().parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(bad(&format!("'{}' is not a finite number", s.trim()))),
        }
    };
    let parts: Vec<&str> = text.split(':').collect();
    let v = match parts.len() {
        1 if text.split(',').count() > MAX_SWEEP_POINTS => return Err(bad("too many points")),
        1 => text.split(',').map(num).collect::<Result<Vec<_>, _>>()?,
        3 => {
            let (a, b, h) = (num(parts[0])?, num(parts[1])?, num(parts[2])?);
            if h <= 0.0 || b < a {
                return Err(bad("the step must be > 0 and stop >= start"));
            }
            let n = ((b - a) / h + 1e-9).floor() as usize;
            if n >= MAX_SWEEP_POINTS {
                return Err(bad("too many points"));
            }
            (0..=n).map(|k| round9(a + h * k as f64)).collect()
        }
        _ => return Err(bad("malformed range")),
    };
    if v.is_empty() {
        return Err(bad("empty list"));
    }
    Ok(v)
}

/// Most points of one sweep, and of one list or range of values: far more than a chart is
/// drawn from (each point is a design search of seconds), few enough that the sweep, its
/// table and its pages stay small (no input makes a command run without end).
pub const MAX_SWEEP_POINTS: usize = 100_000;

fn round9(x: f64) -> f64 {
    (x * 1e9).round() / 1e9
}

/// Points of the sweep, in canonical order (by `xi_x_max`, then `zeta`).
fn sweep(args: &ChartArgs, spec: &Spec) -> Result<Vec<(f64, f64)>> {
    let (fx, fz) = chart_section(args)?;
    let what = args.what.as_deref();
    // A refusal of a value from the spec file's [chart] section names its file, line and key.
    let located = |line: Option<usize>, flag: &str, e: InputError| match line {
        None => e,
        Some(line) => {
            let file = args
                .spec
                .as_ref()
                .map(|p| p.display().to_string())
                .unwrap_or_default();
            InputError(format!(
                "{file}:{line}: chart.{}: {}",
                flag.replace('-', "_"),
                e.0
            ))
        }
    };
    // Each axis's values, with their line when the spec file gave them.
    let ((xs, x_line), (zs, z_line)) = match what {
        Some("fig8") => {
            refuse_fixed(args, "xi-x-max", &fx, "fig8 sweeps xi_x_max = 0.1:1.3:0.1 itself")?;
            refuse_fixed(args, "zeta", &fz, "fig8 is at zeta = 0")?;
            ((parse_list("xi-x-max", "0.1:1.3:0.1")?, None), (vec![0.0], None))
        }
        Some("fig9") => {
            refuse_fixed(args, "xi-x-max", &fx, "fig9 is at xi_x_max = 0.6 and 1.3")?;
            refuse_fixed(args, "zeta", &fz, "fig9 sweeps zeta = -0.87:0.87:0.087 itself")?;
            ((vec![0.6, 1.3], None), (parse_list("zeta", "-0.87:0.87:0.087")?, None))
        }
        None | Some("reach") => {
            if what == Some("reach") {
                refuse_fixed(args, "xi-x-max", &fx, &reach_searches())?;
            }
            // Flags first, then the spec file's [chart] section, then the spec's own values.
            let axis = |given: &Option<String>, from_file: SweepText, flag: &str, default: f64| {
                match (given, from_file) {
                    (Some(t), _) => Ok((parse_list(flag, t)?, None)),
                    (None, Some((t, line))) => parse_list(flag, &t)
                        .map(|v| (v, Some(line)))
                        .map_err(|e| located(Some(line), flag, e)),
                    (None, None) => Ok((vec![default], None)),
                }
            };
            let xs = axis(&args.xi_x_max, fx, "xi-x-max", spec.xi_x_max)?;
            let zs = axis(&args.zeta, fz, "zeta", spec.zeta)?;
            (xs, zs)
        }
        Some(other) => {
            return Err(InputError(format!("chart: unknown chart '{other}' (fig8, fig9, reach, margin, merge, or none with --xi-x-max/--zeta)")).into())
        }
    };
    for &x in &xs {
        xi_x_max_flag(x).map_err(|e| located(x_line, "xi-x-max", e))?;
    }
    for &z in &zs {
        zeta_flag(z).map_err(|e| located(z_line, "zeta", e))?;
    }
    if xs.len().saturating_mul(zs.len()) > MAX_SWEEP_POINTS {
        return Err(InputError(format!(
            "chart: {} inclinations × {} zeta values = {} points, more than the {MAX_SWEEP_POINTS} of one sweep",
            xs.len(),
            zs.len(),
            xs.len().saturating_mul(zs.len())
        ))
        .into());
    }
    let mut pts: Vec<(f64, f64)> = xs
        .iter()
        .flat_map(|&x| zs.iter().map(move |&z| (x, z)))
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    pts.dedup_by(|a, b| ChartRow::key_at(*a) == ChartRow::key_at(*b));
    Ok(pts)
}

/// Why the reach and margin charts take no inclinations.
fn reach_searches() -> String {
    format!("the chart searches every inclination up to {REACH_LIMIT} rad itself")
}

/// The `[chart]` sweep of the spec file (`xi_x_max`, `zeta` texts with their lines), if any.
fn chart_section(args: &ChartArgs) -> Result<(SweepText, SweepText), InputError> {
    let Some(p) = &args.spec else {
        return Ok((None, None));
    };
    let text = uru3::io::spec_file::read_spec_file(p).map_err(|e| InputError(e.to_string()))?;
    parse_chart_sweep(&text, &p.display().to_string()).map_err(|e| InputError(e.to_string()))
}

/// Refuse a sweep axis (`flag`: `xi-x-max` or `zeta`) that the chart sets itself (`why`), when
/// the flag or the spec file's `[chart]` section (`from_file`) gives it: it would be ignored.
fn refuse_fixed(
    args: &ChartArgs,
    flag: &str,
    from_file: &SweepText,
    why: &str,
) -> Result<(), InputError> {
    let given = match flag {
        "xi-x-max" => args.xi_x_max.is_some(),
        _ => args.zeta.is_some(),
    };
    let hint = "without a preset, --xi-x-max and --zeta give any sweep";
    if given {
        return Err(InputError(format!(
            "--{flag}: {why}; drop the flag ({hint})"
        )));
    }
    if let (Some((_, line)), Some(p)) = (from_file, &args.spec) {
        return Err(InputError(format!(
            "{}:{line}: chart.{}: {why}; remove it from the spec file ({hint})",
            p.display(),
            flag.replace('-', "_")
        )));
    }
    Ok(())
}

/// `K/N` with `0 ≤ K < N`.
fn parse_shard(text: &str) -> Result<(usize, usize), InputError> {
    let bad = || {
        InputError(format!(
            "--shard: expected K/N with 0 <= K < N, got '{text}'"
        ))
    };
    let (k, n) = text.split_once('/').ok_or_else(bad)?;
    let k: usize = k.trim().parse().map_err(|_| bad())?;
    let n: usize = n.trim().parse().map_err(|_| bad())?;
    if n == 0 || k >= n {
        return Err(bad());
    }
    Ok((k, n))
}

/// Write the table atomically, its rows in the order of their points.
fn write_table<R: Row>(path: &Path, rows: &BTreeMap<R::Key, R>) -> Result<()> {
    let mut text = chart_rows::header_line(R::KIND)?;
    text.extend(chart_rows::row_lines(rows.values())?);
    Ok(write_atomically(path, &String::from_utf8(text)?)?)
}

fn progress(quiet: bool, n: usize) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(n as u64), progress_target(quiet));
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:30}] {pos}/{len} points, ETA {eta} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

/// A table's sweep: how its points are keyed, named and computed, the settings a run gives
/// its rows, and the page drawn from the table.
trait Sweep: Row {
    /// A point's coordinates as the sweep gives them (rad; the margin chart's margin is
    /// dimensionless).
    type At: Copy;
    fn key_at(at: Self::At) -> Self::Key;
    fn label(at: Self::At) -> String;
    fn compute(spec: &Spec, at: Self::At) -> Self;
    /// The settings of a row computed now with `spec`.
    fn expected(spec: &Spec) -> Self::Settings;
    /// The progress bar's message once this row is done (`best`: the least index so far).
    fn progress(&self, best: &mut Option<f64>) -> Option<String>;
    fn write_page(out: &Path, rows: &BTreeMap<Self::Key, Self>) -> Result<()>;
}

/// The progress message of the design and reach charts: the least index so far.
fn least_index(best: &mut Option<f64>, index: Option<f64>) -> Option<String> {
    if let Some(v) = index.filter(|v| v.is_finite()) {
        *best = Some(best.map_or(v, |b: f64| b.min(v)));
    }
    best.map(|b| format!("best Max(ΔEmax) so far {b:.3}"))
}

fn run_settings(spec: &Spec) -> RunSettings {
    RunSettings {
        seed: spec.seed,
        budget: spec.budget as u64,
    }
}

impl Sweep for ChartRow {
    type At = (f64, f64);

    fn key_at((xi, zeta): (f64, f64)) -> (Key, Key) {
        (Key::new(xi), Key::new(zeta))
    }

    fn label((xi, zeta): (f64, f64)) -> String {
        format!("xi_x_max = {xi}, zeta = {zeta}")
    }

    fn compute(spec: &Spec, (xi, zeta): (f64, f64)) -> Self {
        chart_row(spec, xi, zeta)
    }

    fn expected(spec: &Spec) -> RunSettings {
        run_settings(spec)
    }

    fn progress(&self, best: &mut Option<f64>) -> Option<String> {
        least_index(best, value(&self.max_error_index))
    }

    fn write_page(out: &Path, rows: &BTreeMap<(Key, Key), Self>) -> Result<()> {
        crate::render::chart_pages::write_chart_page(out, rows)
    }
}

impl Sweep for ReachRow {
    type At = f64;

    fn key_at(zeta: f64) -> Key {
        Key::new(zeta)
    }

    fn label(zeta: f64) -> String {
        format!("zeta = {zeta}")
    }

    fn compute(spec: &Spec, zeta: f64) -> Self {
        reach_row(spec, zeta)
    }

    fn expected(spec: &Spec) -> RunSettings {
        run_settings(spec)
    }

    fn progress(&self, best: &mut Option<f64>) -> Option<String> {
        least_index(best, value(&self.max_error_index))
    }

    fn write_page(out: &Path, rows: &BTreeMap<Key, Self>) -> Result<()> {
        crate::render::chart_pages::write_reach_page(out, rows)
    }
}

impl Sweep for MarginRow {
    type At = f64;

    fn key_at(margin: f64) -> Key {
        Key::new(margin)
    }

    fn label(margin: f64) -> String {
        format!("margin = {margin}")
    }

    fn compute(spec: &Spec, margin: f64) -> Self {
        margin_row(spec, margin)
    }

    fn expected(spec: &Spec) -> MarginSettings {
        MarginSettings {
            zeta: Key::new(spec.zeta),
            max_torsion_rate: spec.max_torsion_rate,
            seed: spec.seed,
            budget: spec.budget as u64,
        }
    }

    fn progress(&self, _: &mut Option<f64>) -> Option<String> {
        Some(format!(
            "margin {}: reach {} rad at zeta fixed, {} rad with zeta free",
            self.margin.text(),
            cell_text(&self.largest_xi_x_max_fixed_zeta),
            cell_text(&self.largest_xi_x_max_free_zeta)
        ))
    }

    fn write_page(out: &Path, rows: &BTreeMap<Key, Self>) -> Result<()> {
        crate::render::chart_pages::write_margin_page(out, rows)
    }
}

/// The margin chart's sweep (`--margin`, default 0.01:0.1:0.01), sorted, and its spec: `zeta`
/// from `--zeta` (one value) or the spec's.
fn margin_sweep(args: &ChartArgs, spec: &mut Spec) -> Result<Vec<f64>> {
    let (fx, fz) = chart_section(args)?;
    refuse_fixed(args, "xi-x-max", &fx, &reach_searches())?;
    if let (Some((_, line)), Some(p)) = (&fz, &args.spec) {
        return Err(InputError(format!(
            "{}:{line}: chart.zeta: the margin chart is at one zeta, from --zeta or [spec] zeta; remove it from the spec file",
            p.display()
        ))
        .into());
    }
    if let Some(t) = &args.zeta {
        let z = parse_list("zeta", t)?;
        let [z] = z[..] else {
            return Err(InputError(format!(
                "--zeta: the margin chart takes one value, got {} in '{t}'",
                z.len()
            ))
            .into());
        };
        spec.zeta = zeta_flag(z)?;
    }
    let mut ms = parse_list("margin", args.margin.as_deref().unwrap_or(MARGIN_SWEEP))?;
    for &m in &ms {
        margin_flag(m)?;
    }
    ms.sort_by(f64::total_cmp);
    ms.dedup_by(|a, b| Key::new(*a) == Key::new(*b));
    Ok(ms)
}

/// The name of the lock file in a chart's output folder.
const LOCK_FILE: &str = "chart.lock";

/// An exclusive advisory lock on an output folder (`DIR/chart.lock`, holding the owner's process
/// id), held while the value lives. The kernel releases it when the process ends, however it
/// ends, so a killed run leaves no lock behind that blocks the next one; a run that ends
/// (success or error) removes the file too, while still holding it and only if the path is
/// still its own file (so that no stale lock is left for a reader to wonder about, and
/// another run's lock is never removed).
struct FolderLock {
    file: File,
    path: PathBuf,
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        // Removed before the lock is released: a run that opened the file meanwhile and takes
        // the lock next finds it unlinked ([`is_at`]) and starts over on a new file.
        if is_at(&self.file, &self.path) {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// Whether `path` names the open file `file` (the same device and inode): the file a lock was
/// taken on is still the folder's lock file.
#[cfg(unix)]
fn is_at(file: &File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt;
    match (file.metadata(), std::fs::symlink_metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

/// Elsewhere an open file cannot be unlinked by another run: the path is the file.
#[cfg(not(unix))]
fn is_at(_file: &File, path: &Path) -> bool {
    path.exists()
}

/// How many times a run opens the lock file again when the one it locked was removed by the
/// run that held it before: each retry follows another run's whole life, so a few suffice.
const LOCK_ATTEMPTS: usize = 100;

/// Create `out` if needed, check that it is writable and take its lock; another `uru3 chart`
/// writing the folder is refused at once, naming the lock file and its process.
fn lock_folder(out: &Path) -> Result<FolderLock, InputError> {
    let shown = out.display();
    std::fs::create_dir_all(out)
        .map_err(|e| InputError(format!("{shown}: cannot create the output folder: {e}")))?;
    let path = out.join(LOCK_FILE);
    let mut attempts = 0;
    let file = loop {
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(|e| InputError(format!("{shown}: cannot write to the output folder: {e}")))?;
        match file.try_lock() {
            // Locked, but perhaps a file the run before removed as it ended: then again.
            Ok(()) if !is_at(&file, &path) && attempts < LOCK_ATTEMPTS => attempts += 1,
            Ok(()) if !is_at(&file, &path) => {
                return Err(InputError(format!(
                "{}: cannot lock: the file was replaced {LOCK_ATTEMPTS} times while being locked",
                path.display()
            )))
            }
            Ok(()) => break file,
            Err(e) => return Err(refuse_lock(&path, e)),
        }
    };
    // Held from here: an error below removes the file as the end of a run does.
    let mut lock = FolderLock { file, path };
    let written = lock
        .file
        .set_len(0)
        .and_then(|()| writeln!(lock.file, "{}", std::process::id()))
        .and_then(|()| lock.file.sync_data());
    // The folder itself must take new files: every output is written to a temporary name in it
    // and renamed into place.
    let probe = out.join(format!(".{LOCK_FILE}.{}.probe", std::process::id()));
    let probed = File::create(&probe).and_then(|_| std::fs::remove_file(&probe));
    written
        .and(probed)
        .map_err(|e| InputError(format!("{shown}: cannot write to the output folder: {e}")))?;
    Ok(lock)
}

/// The refusal of a lock that [`File::try_lock`] did not take: another run holds it (named by
/// the process id it wrote) or the lock itself failed.
fn refuse_lock(path: &Path, e: std::fs::TryLockError) -> InputError {
    match e {
        std::fs::TryLockError::WouldBlock => {
            let pid = std::fs::read_to_string(path).unwrap_or_default();
            let pid = if pid.trim().is_empty() {
                "?"
            } else {
                pid.trim()
            };
            InputError(format!(
                "{}: another uru3 chart (process {pid}) is writing this folder; wait for it to end or use another --out",
                path.display()
            ))
        }
        std::fs::TryLockError::Error(e) => {
            InputError(format!("{}: cannot lock: {e}", path.display()))
        }
    }
}

/// The folder of a shard given to merge (a folder, or a table in one).
fn shard_folder(shard: &Path) -> PathBuf {
    match shard.parent() {
        _ if shard.is_dir() => shard.to_path_buf(),
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Whether another process holds the lock file `lock`.
fn locked(lock: &Path) -> bool {
    File::open(lock)
        .is_ok_and(|f| matches!(f.try_lock_shared(), Err(std::fs::TryLockError::WouldBlock)))
}

/// Prepare `out` for this kind's outputs: each must be replaceable by a file (not a folder),
/// checked before computing; and remove what an interrupted write left, the temporary files
/// (`NAME.tmp`) that outputs are written to before their rename. They are never read.
fn prepare_outputs(out: &Path, kind: Kind) -> Result<()> {
    for name in kind.outputs() {
        let path = out.join(name);
        if path.is_dir() {
            return Err(InputError(format!(
                "{}: is a folder; uru3 chart writes a file there (use another --out)",
                path.display()
            ))
            .into());
        }
        let tmp = out.join(format!("{name}.tmp"));
        match std::fs::remove_file(&tmp) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => {
                return Err(InputError(format!("{}: cannot remove: {e}", tmp.display())).into())
            }
        }
    }
    Ok(())
}

/// Refuse the flags a command does not use (`what` names it): they would be ignored.
fn refuse_flags(args: &ChartArgs, what: &str, flags: &[(&str, bool)]) -> Result<(), InputError> {
    match flags.iter().find(|f| f.1) {
        Some((flag, _)) => Err(InputError(format!(
            "{flag}: {what} does not take it; drop the flag"
        ))),
        None if what != "chart merge" && !args.inputs.is_empty() => Err(InputError(format!(
            "chart: unexpected argument '{}' (only chart merge takes tables or folders)",
            args.inputs[0].display()
        ))),
        None => Ok(()),
    }
}

/// Run `uru3 chart`.
pub fn run(args: &ChartArgs) -> Result<ExitCode> {
    if args.what.as_deref() == Some("merge") {
        return merge(args);
    }
    refuse_flags(args, "chart", &[])?;
    let mut spec = settle_spec(&args.into())?;
    if args.what.as_deref() == Some("margin") {
        let points = margin_sweep(args, &mut spec)?;
        return resume::<MarginRow>(args, &spec, points);
    }
    if args.margin.is_some() {
        return Err(InputError(
            "--margin: only the margin chart takes it (uru3 chart margin); set margins in the spec file"
                .into(),
        )
        .into());
    }
    let pts = sweep(args, &spec)?;
    if args.what.as_deref() == Some("reach") {
        // The reach chart sweeps zeta only.
        let first = pts[0].0;
        let zs = pts.into_iter().filter(|p| p.0 == first).map(|p| p.1);
        return resume::<ReachRow>(args, &spec, zs.collect());
    }
    resume::<ChartRow>(args, &spec, pts)
}

/// Run the sweep of `points` (or this run's shard of it) into `args.out`, reusing the rows its
/// table already holds.
fn resume<R: Sweep>(args: &ChartArgs, spec: &Spec, mut points: Vec<R::At>) -> Result<ExitCode> {
    let kind = R::KIND;
    let mut sweep_name = "this sweep".to_string();
    let sweep_points = points.len();
    let shard = args.shard.as_deref().map(parse_shard).transpose()?;
    if let Some((k, n)) = shard {
        sweep_name = format!("this sweep's shard {k}/{n}");
        points = points
            .into_iter()
            .enumerate()
            .filter(|(i, _)| i % n == k)
            .map(|(_, p)| p)
            .collect();
    }
    let _lock = lock_folder(&args.out)?;
    prepare_outputs(&args.out, kind)?;
    let path = args.out.join(kind.file());
    let record_path = args.out.join(kind.record_file());
    let record = Record::of(kind, spec, shard, sweep_points);
    let recorded = Record::read(&record_path)?;
    let has_rows = record::holds_rows(&path)?;
    // Rows computed with another spec, shard or sweep would be charted as this run's.
    if let Some(old) = recorded.as_ref().filter(|old| has_rows && **old != record) {
        return Err(record_mismatch(&record_path, old, &record).into());
    }
    let keys: BTreeSet<R::Key> = points.iter().map(|&p| R::key_at(p)).collect();
    let mut table = Table::<R>::new(
        Some((keys, sweep_name)),
        Some(R::expected(spec)),
        Some(spec.clone()),
    );
    let split = if path.exists() {
        Some(table.read(&path, TornTail::Drop)?)
    } else {
        None
    };
    if recorded.is_none() && has_rows {
        // Said once the rows are known to be valid, so that a refusal stays one line.
        eprintln!(
            "warning: {}: no record of the spec its rows were computed with ({} is missing: a table of an older uru3); its rows were checked against this run's spec and are kept",
            path.display(),
            record_path.display()
        );
    }
    // Before the first row is appended, so that no row is ever in the table without it.
    if recorded.as_ref() != Some(&record) {
        record.write(&record_path)?;
    }
    match split {
        // No table, or not one complete line of it: start one (atomically, so that a kill
        // leaves either no table or its whole header).
        None | Some(table::Split { complete: 0, .. }) => {
            write_atomically(&path, &String::from_utf8(chart_rows::header_line(kind)?)?)?;
        }
        // A row torn by an interrupted run: cut it off (one truncation; the point is computed
        // again).
        Some(table::Split {
            complete,
            torn: true,
            ..
        }) => {
            let f = std::fs::OpenOptions::new().write(true).open(&path)?;
            f.set_len(complete as u64)?;
            f.sync_data()?;
        }
        Some(_) => {}
    }
    let mut rows = table.rows;
    // Opened before computing, so that a table that cannot be written is found now.
    let mut appender = std::fs::OpenOptions::new()
        .append(true)
        .open(&path)
        .map_err(|e| InputError(format!("{}: cannot write: {e}", path.display())))?;
    let todo: Vec<R::At> = points
        .iter()
        .copied()
        .filter(|&p| !rows.contains_key(&R::key_at(p)))
        .collect();
    let computing = todo.len();
    let bar = progress(args.quiet, points.len());
    bar.set_position((points.len() - todo.len()) as u64);
    let t0 = Instant::now();
    let mut best: Option<f64> = None;
    for p in todo {
        bar.set_message(R::label(p));
        let row = R::compute(spec, p);
        // Append the finished row at once, so an interruption loses at most the current point.
        appender.write_all(&chart_rows::row_lines([&row])?)?;
        appender.sync_data()?;
        bar.inc(1);
        if let Some(message) = row.progress(&mut best) {
            bar.set_message(message);
        }
        rows.insert(row.key(), row);
    }
    drop(appender);
    bar.finish_and_clear();
    // The table first (every page is drawn from it), then the pages: a run interrupted here
    // leaves a complete table that the next run draws again.
    write_table(&path, &rows)?;
    R::write_page(&args.out, &rows)?;
    outln!(
        "{} points in {} ({} computed now in {:.1} s); wrote {}",
        rows.len(),
        path.display(),
        computing,
        t0.elapsed().as_secs_f64(),
        args.out.display()
    )?;
    Ok(ExitCode::SUCCESS)
}

/// Why a resumed run may not reuse a table whose record is `old` (`new`: this run's).
fn record_mismatch(at: &Path, old: &Record, new: &Record) -> InputError {
    let shown = at.display();
    if let Some((key, was, now)) = old.spec_difference(new) {
        return InputError(format!(
            "{shown}: spec.{key}: the table's rows were computed with {key} = {was}, this run's spec has {now} (mixing them would chart two specs as one; use another --out)"
        ));
    }
    let shard = |s: Option<[usize; 2]>| {
        s.map_or("the whole sweep".into(), |[k, n]| format!("shard {k}/{n}"))
    };
    if old.shard != new.shard {
        return InputError(format!(
            "{shown}: shard: the table holds {}, this run computes {} (use another --out)",
            shard(old.shard),
            shard(new.shard)
        ));
    }
    InputError(format!(
        "{shown}: sweep_points: the table's sweep has {} points, this run's {} (the table holds another sweep; use another --out)",
        old.sweep_points, new.sweep_points
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_and_ranges() {
        assert_eq!(parse_list("x", "0.3,0.9,1.3").unwrap(), vec![0.3, 0.9, 1.3]);
        let r = parse_list("x", "0.1:1.3:0.1").unwrap();
        assert_eq!(r.len(), 13);
        assert_eq!(r[12], 1.3);
        assert_eq!(parse_list("z", "-0.87:0.87:0.087").unwrap().len(), 21);
        assert!(parse_list("x", "0.1:0.0:0.1").is_err());
        assert!(parse_list("x", "a,b").is_err());
        assert_eq!(parse_shard("1/4").unwrap(), (1, 4));
        assert!(parse_shard("4/4").is_err());
    }
}
