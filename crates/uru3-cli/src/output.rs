//! Writing results: text on stdout that never panics on a closed pipe ([`outln!`], [`out!`]) and
//! whole folders of result files replaced as one set ([`OutputSet`]). Single files are replaced
//! by the one atomic writer, [`uru3_answers::io::atomic`], whose refusals of a target that
//! cannot take a file `main` maps to exit status 2 like every bad input.
//!
//! # Printing on stdout
//!
//! `println!` panics when stdout is a closed pipe (`uru3 design | head -1`: exit 101). Every
//! command prints through [`outln!`] / [`out!`] instead, which take `println!`'s arguments and
//! return an [`std::io::Result`]; propagate it with `?`:
//!
//! ```ignore
//! use crate::output::outln;
//! outln!("merged {} points into {}", n, path.display())?;
//! outln!()?;
//! ```
//!
//! `main` turns an error whose cause is [`std::io::ErrorKind::BrokenPipe`] into exit status 0
//! (the reader has seen what it wanted), so the command simply stops there. Bulk output should
//! go through a locked, buffered [`std::io::stdout`] handle with `write!`/`writeln!` as usual;
//! the same mapping applies.
//!
//! # Output sets
//!
//! `uru3 design --out DIR` writes several files that belong together (`design.toml`,
//! `summary.json`, `report.html`, `alternative/…`). A reader of `DIR` must see the complete old
//! set or the complete new set, never a mix. [`OutputSet`] does this:
//!
//! 1. [`OutputSet::prepare`] (before any computation) checks that `DIR` can take a new set and
//!    creates the staging folder `.NAME.uru3-staging-PID` beside it (same parent, so on the same
//!    file system): a read-only or missing parent, or a file in the way, is an [`InputError`]
//!    (exit status 2) before the work starts (only the default `out/design` creates its missing
//!    parent `out/`, so that a fresh checkout runs `uru3 design` as is). An existing `DIR` is
//!    replaced only when it is provably uru3's own: empty, or holding uru3's marker
//!    [`MARKER`] for this kind of set, the kind's summary as uru3 writes it, and nothing the
//!    marker's manifest does not list (no other file or folder, no link, FIFO or special file).
//!    Anything else is refused by name, listing what is not uru3's, and nothing is touched: a
//!    user's files are never deleted, and a folder written by a uru3 that wrote no marker is
//!    refused too. A read-only `DIR` (by its mode, or refused to us by the system) is refused
//!    rather than swapped for a writable one. Leftover staging folders of killed runs (whose
//!    process is gone) are removed; they are hidden and never read as results.
//! 2. [`OutputSet::write`] writes each file into the staging folder and fsyncs it.
//! 3. [`OutputSet::commit`] writes the marker (the kind and the manifest of the files written),
//!    fsyncs the staging folders, then swaps the staging folder and `DIR`
//!    with one `renameat2(RENAME_EXCHANGE)` on Linux (a single atomic step: there is no moment
//!    without a complete `DIR`), removes the old set (now under the staging name) and fsyncs the
//!    parent. Where the exchange is not available (other systems, file systems without it), the
//!    old `DIR` is renamed aside and the new one renamed in: a crash between the two renames
//!    leaves no `DIR` (never a mix) and the old set under a hidden name, removed by the next run.
//!
//! # Test hook
//!
//! `URU3_FAULT_AFTER_WRITES=N` (a positive integer) aborts the process (SIGABRT, like a kill)
//! right after the N-th file-system step of an output set, saying so on stderr. It exists only
//! for the crash-consistency test (`tests/output_sets.rs`), which kills a run at every step; it
//! is a test hook, not a feature: never set it in production.

use anyhow::{Context, Result};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::OnceLock;
use uru3_answers::io::atomic::{process_alive, sync_folder};
use uru3_answers::io::input::InputError;

/// `print!` that returns an [`std::io::Result`] instead of panicking (see the module docs).
#[allow(unused_macros)]
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::output::write_stdout(format_args!($($arg)*))
    };
}
/// `println!` that returns an [`std::io::Result`] instead of panicking (see the module docs).
macro_rules! outln {
    () => {
        $crate::output::write_stdout(format_args!("\n"))
    };
    ($($arg:tt)*) => {
        $crate::output::write_stdout(format_args!("{}\n", format_args!($($arg)*)))
    };
}
#[allow(unused_imports)]
pub(crate) use {out, outln};

/// Write formatted text to stdout and flush it; errors (a closed pipe) are returned.
pub fn write_stdout(args: std::fmt::Arguments) -> std::io::Result<()> {
    let mut o = std::io::stdout().lock();
    o.write_fmt(args)?;
    o.flush()
}

/// The environment variable of the crash-consistency test hook (module docs).
pub const FAULT_ENV: &str = "URU3_FAULT_AFTER_WRITES";

/// One file-system step of an output set done; aborts the process if the test hook says so.
fn step(what: &str) {
    static LIMIT: OnceLock<Option<usize>> = OnceLock::new();
    static DONE: AtomicUsize = AtomicUsize::new(0);
    let limit = *LIMIT.get_or_init(|| {
        std::env::var(FAULT_ENV)
            .ok()
            .and_then(|v| v.trim().parse::<usize>().ok())
            .filter(|&n| n > 0)
    });
    let n = DONE.fetch_add(1, Ordering::SeqCst) + 1;
    if limit == Some(n) {
        let _ = writeln!(
            std::io::stderr(),
            "uru3: test hook {FAULT_ENV}={n}: aborting after file-system step {n} ({what})"
        );
        std::process::abort();
    }
}

/// The marker of a staging (or set-aside) folder of `name`: `.NAME.uru3-`.
fn hidden_prefix(name: &str) -> String {
    format!(".{name}.uru3-")
}

/// A kind of output set: its name, as its marker records it, and its summary file, whose
/// presence and shape are part of what proves a folder uru3's.
#[derive(Debug)]
pub struct SetKind {
    /// The kind, as the marker records it and messages name it ("design").
    pub name: &'static str,
    /// The summary file every set of this kind has (relative to the set's folder).
    pub summary: &'static str,
    /// Whether bytes are a summary of this kind as uru3 writes it.
    pub is_summary: fn(&[u8]) -> bool,
}

/// The marker file uru3 writes into every output set (hidden), with the set's manifest.
pub const MARKER: &str = ".uru3-set.json";

/// The marker's `written_by`.
const WRITTEN_BY: &str = "uru3";

/// The largest marker read, in bytes (a set's manifest is a few hundred).
const MAX_MARKER_BYTES: u64 = 1 << 16;

/// How many names of foreign entries a refusal lists.
const NAMES_SHOWN: usize = 5;

/// The marker's content: who wrote the set, its kind, and every file of it (relative paths,
/// `/`-separated; the marker itself is not listed).
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct Marker {
    written_by: String,
    set: String,
    files: Vec<String>,
}

/// A relative path of a set as its manifest spells it (`/` between components).
fn manifest_name(rel: &Path) -> String {
    rel.components()
        .map(|c| c.as_os_str().to_string_lossy())
        .collect::<Vec<_>>()
        .join("/")
}

/// A name for a message: escaped, cut short, a folder with a trailing `/`.
fn shown_name(rel: &str, folder: bool) -> String {
    let name = uru3::io::toml_text::excerpt(rel, 60);
    if folder {
        name + "/"
    } else {
        name
    }
}

/// The first [`NAMES_SHOWN`] names of `names` in a message, with how many more there are.
fn name_list(names: &[String], more: bool) -> String {
    let mut t = names[..names.len().min(NAMES_SHOWN)].join(", ");
    if names.len() > NAMES_SHOWN || more {
        t.push_str(", …");
    }
    t
}

/// Why the existing folder `dir` is not provably a set of `kind` that uru3 wrote: `None` when
/// it is empty, or has uru3's marker for this kind, this kind's summary, and nothing that is
/// not in the marker's manifest (no foreign file or folder, no link, FIFO or other special
/// file). Nothing is followed or opened but the marker and the summary.
fn not_ours(dir: &Path, kind: &SetKind) -> Option<String> {
    match std::fs::read_dir(dir).map(|mut e| e.next().is_none()) {
        Ok(true) => return None,
        Ok(false) => {}
        Err(e) => return Some(format!("it cannot be read ({e})")),
    }
    let marker = read_marker(dir, kind);
    let manifest: Vec<String> = marker.as_ref().map(|m| m.files.clone()).unwrap_or_default();
    // The folders of the manifest's files (every prefix), where the walk descends.
    let folders: std::collections::BTreeSet<String> = manifest
        .iter()
        .flat_map(|f| {
            let parts: Vec<&str> = f.split('/').collect();
            (1..parts.len()).map(move |k| parts[..k].join("/"))
        })
        .collect();
    let mut foreign = Vec::new();
    let mut todo = vec![String::new()];
    'walk: while let Some(sub) = todo.pop() {
        let Ok(entries) = std::fs::read_dir(dir.join(&sub)) else {
            foreign.push(shown_name(&sub, true));
            continue;
        };
        for e in entries {
            let Ok(e) = e else {
                foreign.push(shown_name(&sub, true));
                continue;
            };
            let name = e.file_name().to_string_lossy().into_owned();
            let rel = if sub.is_empty() {
                name
            } else {
                format!("{sub}/{name}")
            };
            let t = e.file_type().ok();
            let is_dir = t.is_some_and(|t| t.is_dir());
            let is_file = t.is_some_and(|t| t.is_file());
            let ours = if is_dir {
                folders.contains(&rel)
            } else {
                is_file && (manifest.contains(&rel) || (rel == MARKER && marker.is_ok()))
            };
            if !ours {
                foreign.push(shown_name(&rel, is_dir));
                if foreign.len() > NAMES_SHOWN {
                    break 'walk;
                }
            } else if is_dir {
                todo.push(rel);
            }
        }
    }
    foreign.sort();
    let more = foreign.len() > NAMES_SHOWN;
    if let Err(why) = marker {
        // Every entry is foreign then, and there is at least one.
        return Some(format!(
            "{why} (folders written by uru3 before it wrote markers have none); it holds {}",
            name_list(&foreign, more)
        ));
    }
    if !foreign.is_empty() {
        return Some(format!(
            "it holds what uru3 did not write: {}",
            name_list(&foreign, more)
        ));
    }
    let summary = dir.join(kind.summary);
    let is_summary = manifest.iter().any(|f| f == kind.summary)
        && std::fs::symlink_metadata(&summary).is_ok_and(|m| m.is_file())
        && std::fs::read(&summary).is_ok_and(|b| (kind.is_summary)(&b));
    if !is_summary {
        return Some(format!(
            "it has no uru3 {} (a changed or missing one)",
            kind.summary
        ));
    }
    None
}

/// The marker of `dir` for `kind`, or why there is none that uru3 wrote.
fn read_marker(dir: &Path, kind: &SetKind) -> Result<Marker, String> {
    use std::io::Read;
    let path = dir.join(MARKER);
    let no = || format!("it has no uru3 marker {MARKER}");
    let m = std::fs::symlink_metadata(&path).map_err(|_| no())?;
    if !m.is_file() || m.len() > MAX_MARKER_BYTES {
        return Err(format!("its {MARKER} is not uru3's marker"));
    }
    let mut text = String::new();
    std::fs::File::open(&path)
        .and_then(|f| f.take(MAX_MARKER_BYTES).read_to_string(&mut text))
        .map_err(|e| format!("its {MARKER} cannot be read ({e})"))?;
    let marker: Marker =
        serde_json::from_str(&text).map_err(|_| format!("its {MARKER} is not uru3's marker"))?;
    // A manifest names files inside the folder, by plain relative names only.
    let plain = |f: &String| {
        !f.is_empty()
            && f != MARKER
            && f.split('/')
                .all(|c| !c.is_empty() && c != "." && c != ".." && !c.contains('\\'))
    };
    if marker.written_by != WRITTEN_BY || !marker.files.iter().all(plain) {
        return Err(format!("its {MARKER} is not uru3's marker"));
    }
    if marker.set != kind.name {
        return Err(format!(
            "its {MARKER} marks a uru3 {} set, not a {} set",
            uru3::io::toml_text::excerpt(&marker.set, 40),
            kind.name
        ));
    }
    Ok(marker)
}

/// Why the existing folder `dir` is not one we can write (`None`: it is): read-only by its
/// mode (root included, who could write it anyway), or refused to us by the system.
fn not_writable(dir: &Path) -> Option<String> {
    match std::fs::metadata(dir) {
        Ok(m) if m.permissions().readonly() => return Some("read-only".into()),
        Ok(_) => {}
        Err(e) => return Some(format!("not readable ({e})")),
    }
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::ffi::OsStrExt;
        let c = std::ffi::CString::new(dir.as_os_str().as_bytes()).ok()?;
        // SAFETY: a valid NUL-terminated path that outlives the call; access only reads it.
        if unsafe { libc::access(c.as_ptr(), libc::W_OK | libc::X_OK) } != 0 {
            return Some(format!(
                "not writable by this user ({})",
                std::io::Error::last_os_error()
            ));
        }
    }
    None
}

/// A folder of result files, written into a staging folder and swapped into place as a whole
/// (module docs). Dropped without [`commit`](Self::commit), it removes its staging folder.
#[derive(Debug)]
pub struct OutputSet {
    /// The folder as the user named it (for messages).
    shown: PathBuf,
    /// The folder, absolute.
    target: PathBuf,
    /// Its parent, absolute.
    parent: PathBuf,
    /// The staging folder beside it.
    staging: PathBuf,
    /// Folders created inside the staging folder (relative), for the fsync before the swap.
    dirs: Vec<PathBuf>,
    /// The files written (relative), the manifest of the marker.
    files: Vec<String>,
    /// What kind of set this is (the marker's).
    kind: &'static SetKind,
    committed: bool,
}

impl OutputSet {
    /// Check that `dir` can take a new set and create the staging folder (module docs). With
    /// `create_parent` the missing parent folders are created (the default `out/design`);
    /// otherwise a missing parent is bad input. Every failure is an [`InputError`] naming
    /// `--out`.
    pub fn prepare(dir: &Path, create_parent: bool, kind: &'static SetKind) -> Result<Self> {
        let shown = dir.to_path_buf();
        let bad = |what: String| InputError(format!("--out {}: {what}", shown.display()));
        if dir.as_os_str().is_empty() {
            // Joined to the current folder it would name that folder itself.
            return Err(InputError("--out: the folder name is empty".into()).into());
        }
        let cwd = std::env::current_dir()
            .map_err(|e| bad(format!("cannot resolve the current folder: {e}")))?;
        let mut target = cwd.join(dir);
        if target.file_name().is_none() {
            // `.`, `..` or a path ending in them: the folder itself, by its real name.
            target = target
                .canonicalize()
                .map_err(|e| bad(format!("cannot resolve the folder: {e}")))?;
        }
        let Some(parent) = target.parent().map(Path::to_path_buf) else {
            return Err(bad("a root folder cannot be replaced".into()).into());
        };
        match std::fs::metadata(&parent) {
            Ok(m) if m.is_dir() => {}
            Ok(_) => return Err(bad(format!("{} is not a folder", parent.display())).into()),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound && create_parent => {
                std::fs::create_dir_all(&parent).map_err(|e| {
                    bad(format!(
                        "cannot create the folder {}: {e}",
                        parent.display()
                    ))
                })?;
                step("create the parent folder");
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Err(bad(format!(
                    "the parent folder {} does not exist (create it first)",
                    parent.display()
                ))
                .into())
            }
            Err(e) => return Err(bad(format!("cannot read {}: {e}", parent.display())).into()),
        }
        match std::fs::metadata(&target) {
            Ok(m) if m.is_dir() => {
                // A symbolic link to a folder: replace the folder it names, not the link.
                target = target
                    .canonicalize()
                    .map_err(|e| bad(format!("cannot resolve the folder: {e}")))?;
                if let Some(why) = not_ours(&target, kind) {
                    return Err(bad(format!(
                        "the folder exists and is not a uru3 {} folder: {why}; refusing to replace it: name a new or empty folder",
                        kind.name
                    ))
                    .into());
                }
                if let Some(why) = not_writable(&target) {
                    return Err(bad(format!(
                        "the folder is {why}; refusing to replace it with a writable one: make it writable or name another folder"
                    ))
                    .into());
                }
            }
            Ok(_) => return Err(bad("a file is in the way (not a folder)".into()).into()),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(bad(format!("cannot read the folder: {e}")).into()),
        }
        let (Some(parent), Some(name)) = (
            target.parent().map(Path::to_path_buf),
            target
                .file_name()
                .and_then(|n| n.to_str())
                .map(str::to_owned),
        ) else {
            return Err(bad(
                "not a folder that can be replaced (a root, or a name that is not UTF-8)".into(),
            )
            .into());
        };
        remove_leftovers(&parent, &name);
        let staging = parent.join(format!(
            "{}staging-{}",
            hidden_prefix(&name),
            std::process::id()
        ));
        if staging.exists() {
            std::fs::remove_dir_all(&staging)
                .map_err(|e| bad(format!("cannot remove {}: {e}", staging.display())))?;
        }
        std::fs::create_dir(&staging)
            .map_err(|e| bad(format!("cannot write in {}: {e}", parent.display())))?;
        step("create the staging folder");
        Ok(Self {
            shown,
            target,
            parent,
            staging,
            dirs: vec![PathBuf::new()],
            files: Vec::new(),
            kind,
            committed: false,
        })
    }

    /// The folder as the user named it.
    pub fn shown(&self) -> &Path {
        &self.shown
    }

    /// Write `bytes` to the file `rel` (a relative path, possibly in a subfolder) of the set:
    /// created, written and fsynced in the staging folder.
    pub fn write(&mut self, rel: &Path, bytes: &[u8]) -> Result<()> {
        self.write_file(rel, bytes)?;
        self.files.push(manifest_name(rel));
        Ok(())
    }

    /// [`write`](Self::write) without recording the file in the manifest (the marker itself).
    fn write_file(&mut self, rel: &Path, bytes: &[u8]) -> Result<()> {
        if let Some(sub) = rel.parent().filter(|p| !p.as_os_str().is_empty()) {
            if !self.dirs.iter().any(|d| d == sub) {
                let dir = self.staging.join(sub);
                std::fs::create_dir_all(&dir)
                    .with_context(|| format!("creating {}", dir.display()))?;
                step("create a subfolder");
                self.dirs.push(sub.to_path_buf());
            }
        }
        let path = self.staging.join(rel);
        let ctx = || format!("writing {}", path.display());
        let mut f = std::fs::File::create(&path).with_context(ctx)?;
        step("create a file");
        f.write_all(bytes).with_context(ctx)?;
        step("write a file");
        f.sync_all().with_context(ctx)?;
        step("fsync a file");
        Ok(())
    }

    /// fsync the staging folders and swap the set into place (module docs).
    pub fn commit(self) -> Result<()> {
        self.commit_with(exchange)
    }

    /// [`commit`](Self::commit) with the given atomic swap (`Ok(false)`: not available).
    fn commit_with(mut self, exchange: fn(&Path, &Path) -> std::io::Result<bool>) -> Result<()> {
        let marker = Marker {
            written_by: WRITTEN_BY.into(),
            set: self.kind.name.into(),
            files: self.files.clone(),
        };
        let text = serde_json::to_string_pretty(&marker)? + "\n";
        self.write_file(Path::new(MARKER), text.as_bytes())?;
        // Deepest first, the staging folder itself last.
        let mut dirs = self.dirs.clone();
        dirs.sort_by_key(|d| std::cmp::Reverse(d.components().count()));
        for d in &dirs {
            let dir = self.staging.join(d);
            sync_folder(&dir).with_context(|| format!("syncing {}", dir.display()))?;
            step("fsync a folder");
        }
        let ctx = || format!("moving the new set into {}", self.target.display());
        if self.target.exists() {
            if exchange(&self.staging, &self.target).with_context(ctx)? {
                step("exchange the new set with the old");
                self.committed = true;
            } else {
                let aside = self.parent.join(format!(
                    "{}old-{}",
                    hidden_prefix(self.name()),
                    std::process::id()
                ));
                std::fs::rename(&self.target, &aside).with_context(ctx)?;
                step("move the old set aside");
                if let Err(e) = std::fs::rename(&self.staging, &self.target) {
                    // Put the old set back rather than leave none.
                    let _ = std::fs::rename(&aside, &self.target);
                    return Err(e).with_context(ctx);
                }
                step("move the new set into place");
                self.committed = true;
                self.staging = aside;
            }
            // The old set, now under a hidden name.
            if let Err(e) = std::fs::remove_dir_all(&self.staging) {
                let _ = writeln!(
                    std::io::stderr(),
                    "warning: cannot remove the previous set {}: {e}",
                    self.staging.display()
                );
            }
            step("remove the old set");
        } else {
            std::fs::rename(&self.staging, &self.target).with_context(ctx)?;
            step("move the new set into place");
            self.committed = true;
        }
        sync_folder(&self.parent).with_context(|| format!("syncing {}", self.parent.display()))?;
        step("fsync the parent folder");
        Ok(())
    }

    fn name(&self) -> &str {
        self.target
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or_default()
    }
}

impl Drop for OutputSet {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.staging);
        }
    }
}

/// Remove the staging and set-aside folders of `name` in `parent` left by runs that are gone.
fn remove_leftovers(parent: &Path, name: &str) {
    let prefix = hidden_prefix(name);
    let Ok(entries) = std::fs::read_dir(parent) else {
        return;
    };
    for e in entries.flatten() {
        let file_name = e.file_name();
        let Some(rest) = file_name.to_str().and_then(|n| n.strip_prefix(&prefix)) else {
            continue;
        };
        let pid = rest
            .strip_prefix("staging-")
            .or_else(|| rest.strip_prefix("old-"))
            .and_then(|p| p.parse::<u32>().ok());
        if pid.is_some_and(|p| !process_alive(p)) && std::fs::remove_dir_all(e.path()).is_ok() {
            step("remove a leftover staging folder");
        }
    }
}

/// Swap the folders `a` and `b` in one atomic step; `Ok(false)` where this system or file
/// system cannot (the caller falls back to two renames).
#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> std::io::Result<bool> {
    use std::ffi::CString;
    use std::os::unix::ffi::OsStrExt;
    let c = |p: &Path| {
        CString::new(p.as_os_str().as_bytes())
            .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e))
    };
    let (ca, cb) = (c(a)?, c(b)?);
    // SAFETY: both arguments are valid NUL-terminated paths that outlive the call; renameat2
    // only reads them.
    let r = unsafe {
        libc::renameat2(
            libc::AT_FDCWD,
            ca.as_ptr(),
            libc::AT_FDCWD,
            cb.as_ptr(),
            libc::RENAME_EXCHANGE,
        )
    };
    if r == 0 {
        return Ok(true);
    }
    let e = std::io::Error::last_os_error();
    match e.raw_os_error() {
        Some(libc::EINVAL) | Some(libc::ENOSYS) | Some(libc::ENOTSUP) => Ok(false),
        _ => Err(e),
    }
}

/// Swap the folders `a` and `b` in one atomic step: not available here.
#[cfg(not(target_os = "linux"))]
fn exchange(_a: &Path, _b: &Path) -> std::io::Result<bool> {
    Ok(false)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::collections::BTreeMap;

    /// The design set's kind, as `uru3 design` uses it.
    static KIND: SetKind = SetKind {
        name: "design",
        summary: "summary.json",
        is_summary: uru3_answers::answers::design::is_summary,
    };

    /// A summary as uru3 writes one (its shape; the numbers do not matter here).
    const SUMMARY: &[u8] = br#"{"spec_met": true, "verdict": "met", "spec": {"seed": 1}}"#;

    /// Every regular file under `dir`, relative path to bytes (links not followed, and no FIFO
    /// opened: its open would block).
    fn files(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
        let mut m = BTreeMap::new();
        let mut todo = vec![dir.to_path_buf()];
        while let Some(d) = todo.pop() {
            for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
                let p = e.path();
                let t = e.file_type().unwrap();
                if t.is_dir() {
                    todo.push(p);
                } else if t.is_file() {
                    let rel = p.strip_prefix(dir).unwrap().to_path_buf();
                    m.insert(rel, std::fs::read(&p).unwrap());
                }
            }
        }
        m
    }

    /// Everything under `dir` without following links: each entry's relative path, type, mode,
    /// and bytes (a file) or target (a link).
    fn tree(dir: &Path) -> BTreeMap<PathBuf, (String, u32, Vec<u8>)> {
        use std::os::unix::fs::PermissionsExt;
        let mut m = BTreeMap::new();
        let mut todo = vec![dir.to_path_buf()];
        while let Some(d) = todo.pop() {
            for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
                let p = e.path();
                let md = std::fs::symlink_metadata(&p).unwrap();
                let content = if md.is_file() {
                    std::fs::read(&p).unwrap()
                } else if md.file_type().is_symlink() {
                    std::fs::read_link(&p)
                        .unwrap()
                        .into_os_string()
                        .into_encoded_bytes()
                } else {
                    Vec::new()
                };
                if md.is_dir() {
                    todo.push(p.clone());
                }
                let rel = p.strip_prefix(dir).unwrap().to_path_buf();
                m.insert(
                    rel,
                    (
                        format!("{:?}", md.file_type()),
                        md.permissions().mode(),
                        content,
                    ),
                );
            }
        }
        m
    }

    /// The entries beside the output folder, by name, in no particular order.
    fn beside(dir: &Path) -> std::collections::BTreeSet<String> {
        std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect()
    }

    /// A set of result files: relative names (some in a subfolder) and their bytes.
    fn a_set() -> impl Strategy<Value = BTreeMap<String, Vec<u8>>> {
        prop::collection::btree_map(
            prop::sample::select(vec![
                "design.toml",
                "summary.json",
                "report.html",
                "alternative/design.toml",
                "alternative/summary.json",
                "notes.txt",
            ])
            .prop_map(String::from),
            prop::collection::vec(any::<u8>(), 0..3000),
            0..6,
        )
    }

    /// Something uru3 did not write, added to a folder (`at`: where, relative).
    #[derive(Debug, Clone)]
    enum Foreign {
        File(String, Vec<u8>),
        /// A folder with a file in it.
        Folder(String),
        /// A link to a file or folder outside.
        Link(String, bool),
        Fifo(String),
        /// The marker rewritten: another kind, another writer, or not JSON.
        Marker(&'static str),
        /// The summary replaced by something that is not a uru3 summary.
        Summary(Vec<u8>),
        /// The marker removed (a folder as a uru3 without markers wrote it).
        NoMarker,
    }

    fn a_name() -> impl Strategy<Value = String> {
        prop_oneof![
            prop::sample::select(vec![
                "thesis.tex",
                "src",
                "design.toml.bak",
                ".hidden",
                "alternative/notes",
                "alternative/x/y",
                "alternative",
                "summary.json.orig",
                "weird\nname",
                "ünï",
            ])
            .prop_map(String::from),
            "[a-z]{1,8}",
        ]
    }

    fn foreign() -> impl Strategy<Value = Foreign> {
        prop_oneof![
            (a_name(), prop::collection::vec(any::<u8>(), 0..100))
                .prop_map(|(n, b)| Foreign::File(n, b)),
            a_name().prop_map(Foreign::Folder),
            (a_name(), any::<bool>()).prop_map(|(n, d)| Foreign::Link(n, d)),
            a_name().prop_map(Foreign::Fifo),
            prop::sample::select(vec![
                r#"{"written_by": "uru3", "set": "chart", "files": ["summary.json"]}"#,
                r#"{"written_by": "someone", "set": "design", "files": ["summary.json"]}"#,
                r#"{"written_by": "uru3", "set": "design", "files": ["../x"]}"#,
                "not json",
            ])
            .prop_map(Foreign::Marker),
            prop::collection::vec(any::<u8>(), 0..50).prop_map(Foreign::Summary),
            Just(Foreign::NoMarker),
        ]
    }

    /// What is at `--out` before the run.
    #[derive(Debug, Clone)]
    enum Before {
        Absent,
        Empty,
        /// A set uru3 wrote (through an output set) with these files and its summary.
        UruSet(BTreeMap<String, Vec<u8>>),
        /// Such a set with things uru3 did not write added.
        Spoiled(BTreeMap<String, Vec<u8>>, Vec<Foreign>),
        /// A folder of files uru3 did not write (a summary.json among them or not).
        Unrelated(BTreeMap<String, Vec<u8>>),
        /// A read-only folder: empty, or a set uru3 wrote.
        ReadOnly(BTreeMap<String, Vec<u8>>),
        File(Vec<u8>),
    }

    impl Before {
        fn accepted(&self) -> bool {
            matches!(self, Before::Absent | Before::Empty | Before::UruSet(_))
        }
    }

    fn before() -> impl Strategy<Value = Before> {
        prop_oneof![
            Just(Before::Absent),
            Just(Before::Empty),
            a_set().prop_map(Before::UruSet),
            (a_set(), prop::collection::vec(foreign(), 1..4))
                .prop_map(|(s, f)| Before::Spoiled(s, f)),
            (a_set(), any::<bool>())
                .prop_filter("not empty", |(s, _)| !s.is_empty())
                .prop_map(|(mut s, summary)| {
                    if summary {
                        s.insert("summary.json".into(), SUMMARY.to_vec());
                    }
                    Before::Unrelated(s)
                }),
            prop_oneof![Just(BTreeMap::new()), a_set()].prop_map(Before::ReadOnly),
            prop::collection::vec(any::<u8>(), 0..100).prop_map(Before::File),
        ]
    }

    fn lay_out(dir: &Path, set: &BTreeMap<String, Vec<u8>>) {
        for (name, bytes) in set {
            let p = dir.join(name);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(p, bytes).unwrap();
        }
    }

    /// A set written by uru3 itself: these files, with a uru3 summary, through an output set.
    fn uru_set(dir: &Path, set: &BTreeMap<String, Vec<u8>>) {
        let mut s = OutputSet::prepare(dir, false, &KIND).unwrap();
        for (name, bytes) in set.iter().filter(|(n, _)| *n != "summary.json") {
            s.write(Path::new(name), bytes).unwrap();
        }
        s.write(Path::new("summary.json"), SUMMARY).unwrap();
        s.commit().unwrap();
    }

    fn mkfifo(p: &Path) {
        use std::os::unix::ffi::OsStrExt;
        let c = std::ffi::CString::new(p.as_os_str().as_bytes()).unwrap();
        // SAFETY: a valid NUL-terminated path, only read.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
    }

    /// Add `f` to the set in `dir` (`outside`: a folder beside it, for links).
    fn spoil(dir: &Path, outside: &Path, f: &Foreign) {
        let at = |n: &str| {
            let p = dir.join(n);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            p
        };
        // Free: nothing at the name, and every folder on the way to it absent or a real folder
        // (not a link, nor a file that a name below it would need to be a folder).
        let free = |p: &Path| {
            !p.exists()
                && !p.is_symlink()
                && p.ancestors()
                    .skip(1)
                    .take_while(|a| *a != dir)
                    .all(|a| !a.is_symlink() && (a.is_dir() || !a.exists()))
        };
        match f {
            Foreign::File(n, b) if free(&dir.join(n)) => std::fs::write(at(n), b).unwrap(),
            Foreign::Folder(n) if free(&dir.join(n)) => {
                std::fs::create_dir_all(at(n)).unwrap();
                std::fs::write(dir.join(n).join("main.c"), b"code").unwrap();
            }
            Foreign::Link(n, to_dir) if free(&dir.join(n)) => {
                let target = if *to_dir {
                    outside.to_path_buf()
                } else {
                    outside.join("f")
                };
                std::os::unix::fs::symlink(target, at(n)).unwrap();
            }
            Foreign::Fifo(n) if free(&dir.join(n)) => mkfifo(&at(n)),
            Foreign::Marker(t) => std::fs::write(dir.join(MARKER), t).unwrap(),
            Foreign::Summary(b) => std::fs::write(dir.join("summary.json"), b).unwrap(),
            Foreign::NoMarker => {
                let _ = std::fs::remove_file(dir.join(MARKER));
            }
            // The name is taken: a file in its place, with other bytes, under another name.
            Foreign::File(..) | Foreign::Folder(_) | Foreign::Link(..) | Foreign::Fifo(_) => {
                std::fs::write(dir.join("taken.extra"), b"mine").unwrap()
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

        /// Accepted folders (absent, empty, a set uru3 wrote) end up holding exactly the new set
        /// and its marker, nothing beside them; every other folder (foreign files, folders,
        /// links, FIFOs, a wrong or missing marker, a summary that is not uru3's, read-only, a
        /// file in the way) is refused with one line naming --out and left exactly as it was,
        /// every entry, link and mode; a set dropped before its commit leaves the old folder.
        #[test]
        fn only_a_folder_uru3_wrote_is_replaced(
            before in before(),
            new in a_set(),
            commit in any::<bool>(),
            swap in any::<bool>(),
            leftovers in prop::collection::vec(prop::sample::select(vec!["staging", "old"]), 0..3),
        ) {
            use std::os::unix::fs::PermissionsExt;
            let tmp = tempfile::tempdir().unwrap();
            let out = tmp.path().join("o");
            let outside = tmp.path().join("outside");
            std::fs::create_dir(&outside).unwrap();
            std::fs::write(outside.join("f"), b"outside").unwrap();
            match &before {
                Before::Absent => {}
                Before::Empty => std::fs::create_dir(&out).unwrap(),
                Before::UruSet(s) => uru_set(&out, s),
                Before::Spoiled(s, foreign) => {
                    uru_set(&out, s);
                    for f in foreign {
                        spoil(&out, &outside, f);
                    }
                }
                Before::Unrelated(s) => lay_out(&out, s),
                Before::ReadOnly(s) => {
                    if s.is_empty() {
                        std::fs::create_dir(&out).unwrap();
                    } else {
                        uru_set(&out, s);
                    }
                    std::fs::set_permissions(&out, std::fs::Permissions::from_mode(0o555)).unwrap();
                }
                Before::File(b) => std::fs::write(&out, b).unwrap(),
            }
            // Leftovers of runs that are gone (no process has a pid above pid_max).
            for (i, kind) in leftovers.iter().enumerate() {
                let d = tmp.path().join(format!(".o.uru3-{kind}-{}", 4_000_000_000u32 + i as u32));
                std::fs::create_dir_all(&d).unwrap();
                std::fs::write(d.join("summary.json"), b"stale").unwrap();
            }
            let old_tree = tree(&out);
            let old_files = files(&out);
            let old_file = std::fs::read(&out).ok();
            let old_mode = std::fs::metadata(&out).ok().map(|m| m.permissions().mode());
            let prepared = OutputSet::prepare(&out, false, &KIND);
            if !before.accepted() {
                let e = prepared.unwrap_err();
                let msg = format!("{e:#}");
                prop_assert!(e.downcast_ref::<InputError>().is_some());
                prop_assert!(msg.starts_with("--out ") && !msg.contains('\n'), "{msg}");
                prop_assert_eq!(tree(&out), old_tree);
                prop_assert_eq!(std::fs::read(&out).ok(), old_file);
                prop_assert_eq!(std::fs::metadata(&out).ok().map(|m| m.permissions().mode()), old_mode);
                prop_assert_eq!(std::fs::read(outside.join("f")).unwrap(), b"outside");
                if let Some(m) = old_mode {
                    // Let the temporary folder go.
                    std::fs::set_permissions(&out, std::fs::Permissions::from_mode(m | 0o700)).unwrap();
                }
                return Ok(());
            }
            let mut set = prepared.unwrap();
            for (name, bytes) in &new {
                set.write(Path::new(name), bytes).unwrap();
            }
            if commit {
                // The atomic exchange, or the two renames where it is not available.
                let no_exchange: fn(&Path, &Path) -> std::io::Result<bool> = |_, _| Ok(false);
                set.commit_with(if swap { exchange } else { no_exchange }).unwrap();
                let mut got = files(&out);
                let marker: Marker = serde_json::from_slice(&got.remove(Path::new(MARKER)).unwrap()).unwrap();
                let want: BTreeMap<PathBuf, Vec<u8>> =
                    new.iter().map(|(n, b)| (PathBuf::from(n), b.clone())).collect();
                prop_assert_eq!(got, want);
                let mut listed = marker.files.clone();
                listed.sort();
                prop_assert_eq!(listed, new.keys().cloned().collect::<Vec<_>>());
                prop_assert_eq!((marker.written_by.as_str(), marker.set.as_str()), (WRITTEN_BY, "design"));
                prop_assert_eq!(beside(tmp.path()), ["o".to_string(), "outside".to_string()].into());
            } else {
                drop(set);
                prop_assert_eq!(files(&out), old_files);
                let left = beside(tmp.path());
                prop_assert!(left.iter().all(|n| n == "o" || n == "outside"), "{:?}", left);
                prop_assert_eq!(left.contains("o"), !matches!(before, Before::Absent));
            }
        }
    }

    #[test]
    fn the_folder_of_the_report_is_refused_and_kept() {
        // A user's folder with a file named summary.json, a thesis and a source folder.
        let tmp = tempfile::tempdir().unwrap();
        let proj = tmp.path().join("proj");
        std::fs::create_dir_all(proj.join("src")).unwrap();
        std::fs::write(proj.join("summary.json"), "{}\n").unwrap();
        std::fs::write(proj.join("thesis.tex"), "precious\n").unwrap();
        std::fs::write(proj.join("src/main.c"), "code\n").unwrap();
        let before = tree(&proj);
        let e = OutputSet::prepare(&proj, false, &KIND).unwrap_err();
        assert_eq!(
            format!("{e:#}"),
            format!(
                "--out {}: the folder exists and is not a uru3 design folder: it has no uru3 marker .uru3-set.json (folders written by uru3 before it wrote markers have none); it holds src/, summary.json, thesis.tex; refusing to replace it: name a new or empty folder",
                proj.display()
            )
        );
        assert_eq!(tree(&proj), before);
    }

    #[test]
    fn a_read_only_empty_folder_is_refused() {
        use std::os::unix::fs::PermissionsExt;
        let tmp = tempfile::tempdir().unwrap();
        let ro = tmp.path().join("ro");
        std::fs::create_dir(&ro).unwrap();
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
        let e = OutputSet::prepare(&ro, false, &KIND).unwrap_err();
        assert!(
            format!("{e:#}").contains("the folder is read-only"),
            "{e:#}"
        );
        assert_eq!(
            std::fs::metadata(&ro).unwrap().permissions().mode() & 0o777,
            0o555
        );
        assert_eq!(beside(tmp.path()), ["ro".to_string()].into());
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).unwrap();
    }

    #[test]
    fn a_root_an_empty_name_or_a_missing_parent_is_named() {
        let e = OutputSet::prepare(Path::new(""), false, &KIND).unwrap_err();
        assert_eq!(format!("{e:#}"), "--out: the folder name is empty");
        let e = OutputSet::prepare(Path::new("/"), false, &KIND).unwrap_err();
        assert!(format!("{e:#}").starts_with("--out /:"), "{e:#}");
        let tmp = tempfile::tempdir().unwrap();
        let e = OutputSet::prepare(&tmp.path().join("a/b"), false, &KIND).unwrap_err();
        assert!(format!("{e:#}").contains("does not exist"), "{e:#}");
        let set = OutputSet::prepare(&tmp.path().join("a/b"), true, &KIND).unwrap();
        set.commit().unwrap();
        assert!(tmp.path().join("a/b").is_dir());
    }
}
