//! Writing results: text on stdout that never panics on a closed pipe ([`outln!`], [`out!`]),
//! single files replaced atomically ([`write_atomically`]) and whole folders of result files
//! replaced as one set ([`OutputSet`]).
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
//!    parent `out/`, so that a fresh checkout runs `uru3 design` as is). An existing `DIR` is replaced only if it is empty or
//!    holds a `summary.json` (it is a uru3 design folder); any other folder is refused, so a user's
//!    unrelated files are never deleted. The *whole* folder is replaced: files a user added to a
//!    uru3 design folder go with the old set. Leftover staging folders of killed runs (whose
//!    process is gone) are removed; they are hidden and never read as results.
//! 2. [`OutputSet::write`] writes each file into the staging folder and fsyncs it.
//! 3. [`OutputSet::commit`] fsyncs the staging folders, then swaps the staging folder and `DIR`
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

use crate::input::InputError;
use anyhow::{Context, Result};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::OnceLock;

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

/// Write `text` to `path` through `path.tmp` and a rename.
pub fn write_atomically(path: &Path, text: &str) -> Result<()> {
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    let mut f =
        std::fs::File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
    f.write_all(text.as_bytes())?;
    f.sync_all()?;
    drop(f);
    std::fs::rename(&tmp, path)
        .with_context(|| format!("renaming {} to {}", tmp.display(), path.display()))?;
    Ok(())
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

/// Whether the process `pid` is running (Linux: `/proc/PID`; elsewhere: assume it is gone).
fn process_alive(pid: u32) -> bool {
    pid == std::process::id()
        || (cfg!(target_os = "linux") && Path::new("/proc").join(pid.to_string()).exists())
}

/// fsync a folder (its entries), so that renames and new files in it survive a crash.
fn sync_dir(dir: &Path) -> std::io::Result<()> {
    std::fs::File::open(dir)?.sync_all()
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
    committed: bool,
}

impl OutputSet {
    /// Check that `dir` can take a new set and create the staging folder (module docs). With
    /// `create_parent` the missing parent folders are created (the default `out/design`);
    /// otherwise a missing parent is bad input. Every failure is an [`InputError`] naming
    /// `--out`.
    pub fn prepare(dir: &Path, create_parent: bool) -> Result<Self> {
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
                let entries: Vec<_> = std::fs::read_dir(&target)
                    .map_err(|e| bad(format!("cannot read the folder: {e}")))?
                    .filter_map(|e| e.ok().map(|e| e.file_name()))
                    .collect();
                if !(entries.is_empty() || entries.iter().any(|n| n == "summary.json")) {
                    return Err(bad("the folder exists and is not a uru3 design folder (no summary.json); refusing to replace it: name a new or empty folder".into()).into());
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
        // Deepest first, the staging folder itself last.
        let mut dirs = self.dirs.clone();
        dirs.sort_by_key(|d| std::cmp::Reverse(d.components().count()));
        for d in &dirs {
            let dir = self.staging.join(d);
            sync_dir(&dir).with_context(|| format!("syncing {}", dir.display()))?;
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
        sync_dir(&self.parent).with_context(|| format!("syncing {}", self.parent.display()))?;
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

    /// Every file under `dir`, relative path to bytes.
    fn files(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
        let mut m = BTreeMap::new();
        let mut todo = vec![dir.to_path_buf()];
        while let Some(d) = todo.pop() {
            for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
                let p = e.path();
                if p.is_dir() {
                    todo.push(p);
                } else {
                    let rel = p.strip_prefix(dir).unwrap().to_path_buf();
                    m.insert(rel, std::fs::read(&p).unwrap());
                }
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

    /// What is at `--out` before the run.
    #[derive(Debug, Clone)]
    enum Before {
        Absent,
        Empty,
        /// A uru3 design folder (has summary.json) with these other files.
        UruSet(BTreeMap<String, Vec<u8>>),
        /// A folder of files without summary.json.
        Unrelated(BTreeMap<String, Vec<u8>>),
        File(Vec<u8>),
    }

    fn before() -> impl Strategy<Value = Before> {
        prop_oneof![
            Just(Before::Absent),
            Just(Before::Empty),
            a_set().prop_map(Before::UruSet),
            a_set()
                .prop_filter("no summary.json", |s| !s.contains_key("summary.json"))
                .prop_filter("not empty", |s| !s.is_empty())
                .prop_map(Before::Unrelated),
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

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

        /// Accepted folders end up holding exactly the new set, nothing beside them; refused
        /// ones (unrelated files, a file in the way) are untouched, with one line naming
        /// --out; a set dropped before its commit leaves the old folder as it was.
        #[test]
        fn the_folder_holds_the_old_set_or_exactly_the_new_one(
            before in before(),
            new in a_set(),
            commit in any::<bool>(),
            swap in any::<bool>(),
            leftovers in prop::collection::vec(prop::sample::select(vec!["staging", "old"]), 0..3),
        ) {
            let tmp = tempfile::tempdir().unwrap();
            let out = tmp.path().join("o");
            match &before {
                Before::Absent => {}
                Before::Empty => std::fs::create_dir(&out).unwrap(),
                Before::UruSet(s) => {
                    std::fs::create_dir(&out).unwrap();
                    lay_out(&out, s);
                    std::fs::write(out.join("summary.json"), b"{}").unwrap();
                }
                Before::Unrelated(s) => lay_out(&out, s),
                Before::File(b) => std::fs::write(&out, b).unwrap(),
            }
            // Leftovers of runs that are gone (no process has a pid above pid_max).
            for (i, kind) in leftovers.iter().enumerate() {
                let d = tmp.path().join(format!(".o.uru3-{kind}-{}", 4_000_000_000u32 + i as u32));
                std::fs::create_dir_all(&d).unwrap();
                std::fs::write(d.join("summary.json"), b"stale").unwrap();
            }
            let old_files = files(&out);
            let old_file = std::fs::read(&out).ok();
            let mut set = match OutputSet::prepare(&out, false) {
                Ok(set) => set,
                Err(e) => {
                    prop_assert!(matches!(before, Before::Unrelated(_) | Before::File(_)), "{e:#}");
                    let msg = format!("{e:#}");
                    prop_assert!(e.downcast_ref::<InputError>().is_some());
                    prop_assert!(msg.starts_with("--out ") && !msg.contains('\n'), "{msg}");
                    prop_assert_eq!(files(&out), old_files);
                    prop_assert_eq!(std::fs::read(&out).ok(), old_file);
                    return Ok(());
                }
            };
            prop_assert!(!matches!(before, Before::Unrelated(_) | Before::File(_)));
            for (name, bytes) in &new {
                set.write(Path::new(name), bytes).unwrap();
            }
            if commit {
                // The atomic exchange, or the two renames where it is not available.
                let no_exchange: fn(&Path, &Path) -> std::io::Result<bool> = |_, _| Ok(false);
                set.commit_with(if swap { exchange } else { no_exchange }).unwrap();
                let want: BTreeMap<PathBuf, Vec<u8>> =
                    new.iter().map(|(n, b)| (PathBuf::from(n), b.clone())).collect();
                prop_assert_eq!(files(&out), want);
                prop_assert_eq!(beside(tmp.path()), ["o".to_string()].into());
            } else {
                drop(set);
                prop_assert_eq!(files(&out), old_files);
                let left = beside(tmp.path());
                prop_assert_eq!(left.is_empty(), matches!(before, Before::Absent), "{:?}", left);
                prop_assert!(left.iter().all(|n| n == "o"), "{:?}", left);
            }
        }
    }

    #[test]
    fn a_root_an_empty_name_or_a_missing_parent_is_named() {
        let e = OutputSet::prepare(Path::new(""), false).unwrap_err();
        assert_eq!(format!("{e:#}"), "--out: the folder name is empty");
        let e = OutputSet::prepare(Path::new("/"), false).unwrap_err();
        assert!(format!("{e:#}").starts_with("--out /:"), "{e:#}");
        let tmp = tempfile::tempdir().unwrap();
        let e = OutputSet::prepare(&tmp.path().join("a/b"), false).unwrap_err();
        assert!(format!("{e:#}").contains("does not exist"), "{e:#}");
        let set = OutputSet::prepare(&tmp.path().join("a/b"), true).unwrap();
        set.commit().unwrap();
        assert!(tmp.path().join("a/b").is_dir());
    }
}
