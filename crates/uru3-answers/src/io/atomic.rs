//! Replacing one file atomically, the one writer of every file uru3 replaces (`export mjcf
//! --out`, a chart's table and pages, Python's `Design.to_file`).
//!
//! [`write_atomically`] never replaces what is not a regular file: an existing device, FIFO,
//! socket or folder at the target (or a symbolic link to one) is refused by name
//! ([`WriteError::NotRegular`]) before anything is written, so `--out /dev/full` or a named pipe
//! stays what it was. A symbolic link to a regular file is followed: the file it names is
//! replaced and the link kept. Otherwise the bytes go to a temporary file beside the target
//! (same folder, so on the same file system), which is fsynced, renamed over the target (one
//! atomic step: a reader sees the whole old file or the whole new one), and the folder is
//! fsynced so that the rename survives a crash. A replaced file keeps its permission bits.
//!
//! Every failure removes the temporary file (a write that runs out of space, a failed fsync or
//! rename), and every error names the target. A run killed mid-write leaves its temporary
//! (`.NAME.uru3-tmp-PID-N.tmp`, hidden); the next write of the same file removes those of
//! processes that are gone.

use std::fmt;
use std::fs::{File, OpenOptions};
use std::io::{ErrorKind, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// What an existing target is, when it is not a regular file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileKind {
    Folder,
    Fifo,
    Socket,
    BlockDevice,
    CharDevice,
    /// A symbolic link that names nothing.
    DanglingLink,
    Other,
}

impl fmt::Display for FileKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            FileKind::Folder => "a folder",
            FileKind::Fifo => "a named pipe (FIFO)",
            FileKind::Socket => "a socket",
            FileKind::BlockDevice => "a block device",
            FileKind::CharDevice => "a character device",
            FileKind::DanglingLink => "a symbolic link to nothing",
            FileKind::Other => "not a regular file",
        })
    }
}

/// The step of a write that failed (for its message).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Step {
    /// Reading what the target is.
    Inspect,
    /// Creating the temporary file beside the target.
    CreateTemporary,
    /// Writing the bytes.
    Write,
    /// fsync of the written file.
    Sync,
    /// The rename of the temporary file over the target.
    Rename,
    /// fsync of the folder after the rename (the file is in place; its durability is not sure).
    SyncFolder,
}

impl fmt::Display for Step {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Step::Inspect => "cannot read what it is",
            Step::CreateTemporary => "cannot create a temporary file beside it",
            Step::Write => "cannot write it",
            Step::Sync => "cannot flush it to disk",
            Step::Rename => "cannot move the new file into place",
            Step::SyncFolder => "written, but its folder cannot be flushed to disk",
        })
    }
}

/// Why a file could not be replaced; each message names the file the caller gave.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// The target exists and is not a regular file: refused, nothing written.
    #[error("{}: is {kind}, not a regular file; refusing to replace it (name a regular file or a new one)", path.display())]
    NotRegular { path: PathBuf, kind: FileKind },
    /// The path ends in no file name (empty, `..`, a root folder).
    #[error("{}: not a file name", path.display())]
    NotAFileName { path: PathBuf },
    /// A file-system call failed; the temporary file is removed.
    #[error("{}: {step}: {error}", path.display())]
    Io {
        path: PathBuf,
        step: Step,
        error: std::io::Error,
    },
}

impl WriteError {
    /// Whether the caller named a target that cannot take a file (bad input, the CLI's exit
    /// status 2): not a regular file, no file name, or a folder that is missing or not writable.
    /// A write that fails on its way (no space, an I/O error) is not.
    pub fn is_bad_input(&self) -> bool {
        match self {
            WriteError::NotRegular { .. } | WriteError::NotAFileName { .. } => true,
            WriteError::Io {
                step: Step::CreateTemporary,
                error,
                ..
            } => matches!(
                error.kind(),
                ErrorKind::NotFound
                    | ErrorKind::PermissionDenied
                    | ErrorKind::ReadOnlyFilesystem
                    | ErrorKind::NotADirectory
            ),
            WriteError::Io { .. } => false,
        }
    }
}

/// The kind of a file that is not regular; `None` for a regular file.
fn irregular(m: &std::fs::Metadata) -> Option<FileKind> {
    let t = m.file_type();
    if t.is_file() {
        return None;
    }
    if t.is_dir() {
        return Some(FileKind::Folder);
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return Some(FileKind::Fifo);
        }
        if t.is_socket() {
            return Some(FileKind::Socket);
        }
        if t.is_block_device() {
            return Some(FileKind::BlockDevice);
        }
        if t.is_char_device() {
            return Some(FileKind::CharDevice);
        }
    }
    Some(FileKind::Other)
}

/// The file-system calls of a write after its checks: a seam through which the tests inject
/// the failures a real disk gives rarely (no space, a failed fsync or rename).
trait Ops {
    fn write(&self, f: &mut File, bytes: &[u8]) -> std::io::Result<()> {
        f.write_all(bytes)
    }
    fn sync(&self, f: &File) -> std::io::Result<()> {
        f.sync_all()
    }
    fn rename(&self, from: &Path, to: &Path) -> std::io::Result<()> {
        std::fs::rename(from, to)
    }
    fn sync_folder(&self, dir: &Path) -> std::io::Result<()> {
        sync_folder(dir)
    }
}

/// The real file system.
struct Real;
impl Ops for Real {}

/// fsync a folder (its entries), so that renames and new files in it survive a crash.
pub fn sync_folder(dir: &Path) -> std::io::Result<()> {
    File::open(dir)?.sync_all()
}

/// Whether the process `pid` is running (Linux: `/proc/PID`; elsewhere only this process is
/// known to be).
pub fn process_alive(pid: u32) -> bool {
    pid == std::process::id()
        || (cfg!(target_os = "linux") && Path::new("/proc").join(pid.to_string()).exists())
}

/// The start of the temporary files of `name`: `.NAME.uru3-tmp-`.
fn temporary_prefix(name: &str) -> String {
    format!(".{name}.uru3-tmp-")
}

/// Remove the temporaries of `name` in `dir` left by processes that are gone.
fn remove_stale_temporaries(dir: &Path, name: &str) {
    let prefix = temporary_prefix(name);
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let file_name = e.file_name();
        let pid = file_name
            .to_str()
            .and_then(|n| n.strip_prefix(&prefix))
            .and_then(|rest| rest.strip_suffix(".tmp"))
            .and_then(|rest| rest.split_once('-'))
            .filter(|(_, n)| n.parse::<u64>().is_ok())
            .and_then(|(pid, _)| pid.parse::<u32>().ok());
        if pid.is_some_and(|p| !process_alive(p)) {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// Replace the file `path` with `bytes`, atomically (module docs). `path` as given is the name
/// in every message.
pub fn write_atomically(path: &Path, bytes: impl AsRef<[u8]>) -> Result<(), WriteError> {
    write_with(&Real, path, bytes.as_ref())
}

fn write_with(ops: &dyn Ops, path: &Path, bytes: &[u8]) -> Result<(), WriteError> {
    let io = |step: Step| {
        move |error: std::io::Error| WriteError::Io {
            path: path.to_path_buf(),
            step,
            error,
        }
    };
    let not_regular = |kind: FileKind| WriteError::NotRegular {
        path: path.to_path_buf(),
        kind,
    };
    let mut target = path.to_path_buf();
    let mut mode = None;
    match std::fs::symlink_metadata(path) {
        Ok(m) => {
            let m = if m.file_type().is_symlink() {
                // Replace the file the link names (and keep the link), if it is regular.
                match std::fs::metadata(path) {
                    Ok(m) => m,
                    Err(e) if e.kind() == ErrorKind::NotFound => {
                        return Err(not_regular(FileKind::DanglingLink))
                    }
                    Err(e) => return Err(io(Step::Inspect)(e)),
                }
            } else {
                m
            };
            if let Some(kind) = irregular(&m) {
                return Err(not_regular(kind));
            }
            if target.is_symlink() {
                target = path.canonicalize().map_err(io(Step::Inspect))?;
            }
            mode = Some(m.permissions());
        }
        Err(e) if e.kind() == ErrorKind::NotFound => {}
        Err(e) => return Err(io(Step::Inspect)(e)),
    }
    let Some(name) = target.file_name().map(|n| n.to_string_lossy().into_owned()) else {
        return Err(WriteError::NotAFileName {
            path: path.to_path_buf(),
        });
    };
    let dir = match target.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    remove_stale_temporaries(&dir, &name);
    static SERIAL: AtomicU64 = AtomicU64::new(0);
    let tmp = dir.join(format!(
        "{}{}-{}.tmp",
        temporary_prefix(&name),
        std::process::id(),
        SERIAL.fetch_add(1, Ordering::Relaxed)
    ));
    // create_new: never through a file or link someone else put at that name.
    let mut f = OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&tmp)
        .map_err(io(Step::CreateTemporary))?;
    let written = (|| {
        ops.write(&mut f, bytes).map_err(io(Step::Write))?;
        if let Some(p) = mode {
            // Best effort: a file we may not chmod still gets the bytes.
            let _ = f.set_permissions(p);
        }
        ops.sync(&f).map_err(io(Step::Sync))?;
        drop(f);
        ops.rename(&tmp, &target).map_err(io(Step::Rename))
    })();
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    ops.sync_folder(&dir).map_err(io(Step::SyncFolder))
}

#[cfg(all(test, unix))]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// What is at the target before the write.
    #[derive(Debug, Clone, Copy)]
    enum Before {
        Absent,
        Regular,
        Folder,
        Fifo,
        Socket,
        DanglingLink,
        LinkToRegular,
        LinkToFolder,
        LinkToFifo,
    }

    /// The step a write fails at, with the error it gets.
    #[derive(Debug, Clone, Copy)]
    enum Fail {
        Nowhere,
        Write(i32),
        Sync(i32),
        Rename(i32),
        SyncFolder(i32),
    }

    struct Failing(Fail);
    impl Ops for Failing {
        fn write(&self, f: &mut File, bytes: &[u8]) -> std::io::Result<()> {
            match self.0 {
                Fail::Write(e) => {
                    // A part written, as a disk that fills up mid-write gives.
                    f.write_all(&bytes[..bytes.len() / 2])?;
                    Err(std::io::Error::from_raw_os_error(e))
                }
                _ => f.write_all(bytes),
            }
        }
        fn sync(&self, f: &File) -> std::io::Result<()> {
            match self.0 {
                Fail::Sync(e) => Err(std::io::Error::from_raw_os_error(e)),
                _ => f.sync_all(),
            }
        }
        fn rename(&self, from: &Path, to: &Path) -> std::io::Result<()> {
            match self.0 {
                Fail::Rename(e) => Err(std::io::Error::from_raw_os_error(e)),
                _ => std::fs::rename(from, to),
            }
        }
        fn sync_folder(&self, dir: &Path) -> std::io::Result<()> {
            match self.0 {
                Fail::SyncFolder(e) => Err(std::io::Error::from_raw_os_error(e)),
                _ => sync_folder(dir),
            }
        }
    }

    fn errno() -> impl Strategy<Value = i32> {
        prop::sample::select(vec![libc::ENOSPC, libc::EIO, libc::EDQUOT, libc::EXDEV])
    }

    fn fail() -> impl Strategy<Value = Fail> {
        prop_oneof![
            Just(Fail::Nowhere),
            errno().prop_map(Fail::Write),
            errno().prop_map(Fail::Sync),
            errno().prop_map(Fail::Rename),
            errno().prop_map(Fail::SyncFolder),
        ]
    }

    fn before() -> impl Strategy<Value = Before> {
        prop::sample::select(vec![
            Before::Absent,
            Before::Regular,
            Before::Folder,
            Before::Fifo,
            Before::Socket,
            Before::DanglingLink,
            Before::LinkToRegular,
            Before::LinkToFolder,
            Before::LinkToFifo,
        ])
    }

    /// Every entry of `dir` with its kind and, for regular files, bytes (links not followed).
    fn listing(dir: &Path) -> Vec<(String, String, Vec<u8>)> {
        let mut v: Vec<_> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| {
                let e = e.unwrap();
                let m = std::fs::symlink_metadata(e.path()).unwrap();
                let bytes = if m.is_file() {
                    std::fs::read(e.path()).unwrap()
                } else {
                    Vec::new()
                };
                let kind = format!("{:?}", m.file_type());
                (e.file_name().to_string_lossy().into_owned(), kind, bytes)
            })
            .collect();
        v.sort();
        v
    }

    fn mkfifo(p: &Path) {
        use std::os::unix::ffi::OsStrExt;
        let c = std::ffi::CString::new(p.as_os_str().as_bytes()).unwrap();
        // SAFETY: a valid NUL-terminated path, only read.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

        /// Whatever is at the target and wherever the write fails: a non-regular target is
        /// refused and left as it was; a failed write leaves the old file (or none) and no
        /// temporary; a write that succeeds leaves exactly the new bytes (through a link, in
        /// the file it names, the link kept); every message names the target, on one line.
        #[test]
        fn a_write_replaces_a_regular_file_or_nothing_and_leaves_no_temporary(
            before in before(),
            fail in fail(),
            old in prop::collection::vec(any::<u8>(), 0..200),
            new in prop::collection::vec(any::<u8>(), 0..5000),
        ) {
            let tmp = tempfile::tempdir().unwrap();
            let d = tmp.path();
            let target = d.join("model.xml");
            let real = d.join("real");
            match before {
                Before::Absent => {}
                Before::Regular => std::fs::write(&target, &old).unwrap(),
                Before::Folder => std::fs::create_dir(&target).unwrap(),
                Before::Fifo => mkfifo(&target),
                Before::Socket => {
                    let _l = std::os::unix::net::UnixListener::bind(&target).unwrap();
                }
                Before::DanglingLink => std::os::unix::fs::symlink(d.join("nowhere"), &target).unwrap(),
                Before::LinkToRegular => {
                    std::fs::write(&real, &old).unwrap();
                    std::os::unix::fs::symlink(&real, &target).unwrap();
                }
                Before::LinkToFolder => {
                    std::fs::create_dir(&real).unwrap();
                    std::os::unix::fs::symlink(&real, &target).unwrap();
                }
                Before::LinkToFifo => {
                    mkfifo(&real);
                    std::os::unix::fs::symlink(&real, &target).unwrap();
                }
            }
            let was = listing(d);
            let r = write_with(&Failing(fail), &target, &new);
            let refused = !matches!(before, Before::Absent | Before::Regular | Before::LinkToRegular);
            match &r {
                Err(e) => {
                    let msg = e.to_string();
                    prop_assert!(msg.starts_with(&format!("{}: ", target.display())), "{msg}");
                    prop_assert!(!msg.contains('\n'), "{msg}");
                    prop_assert_eq!(e.is_bad_input(), refused, "{}", msg);
                }
                Ok(()) => prop_assert!(!refused && matches!(fail, Fail::Nowhere)),
            }
            if refused {
                let not_regular = matches!(r, Err(WriteError::NotRegular { .. }));
                prop_assert!(not_regular);
                prop_assert_eq!(listing(d), was);
                return Ok(());
            }
            let holder = if matches!(before, Before::LinkToRegular) { &real } else { &target };
            match fail {
                Fail::Nowhere | Fail::SyncFolder(_) => {
                    prop_assert_eq!(std::fs::read(holder).unwrap(), new);
                }
                _ => {
                    prop_assert!(r.is_err());
                    prop_assert_eq!(listing(d), was);
                }
            }
            if matches!(before, Before::LinkToRegular) {
                prop_assert!(target.is_symlink());
            }
            let names: Vec<String> = listing(d).into_iter().map(|e| e.0).collect();
            prop_assert!(names.iter().all(|n| !n.ends_with(".tmp")), "{:?}", names);
        }
    }

    #[test]
    fn a_full_disk_is_named_and_leaves_no_temporary() {
        let tmp = tempfile::tempdir().unwrap();
        let target = tmp.path().join("model.xml");
        let e = write_with(&Failing(Fail::Write(libc::ENOSPC)), &target, b"<mujoco/>").unwrap_err();
        assert_eq!(
            e.to_string(),
            format!(
                "{}: cannot write it: No space left on device (os error 28)",
                target.display()
            )
        );
        assert!(!e.is_bad_input());
        assert_eq!(std::fs::read_dir(tmp.path()).unwrap().count(), 0);
    }

    #[test]
    fn a_device_is_refused_by_name() {
        // A node of the `full` driver made for the test (as root), so that a regression
        // replaces it and not the machine's /dev/full; without root, /dev/full itself, which
        // an unprivileged user cannot replace.
        let tmp = tempfile::tempdir().unwrap();
        let node = tmp.path().join("full");
        let c = std::ffi::CString::new(node.to_str().unwrap()).unwrap();
        // SAFETY: a valid NUL-terminated path; mknod only creates the node.
        let made = unsafe { libc::mknod(c.as_ptr(), libc::S_IFCHR | 0o666, libc::makedev(1, 7)) };
        // SAFETY: geteuid has no preconditions.
        assert!(
            made == 0 || unsafe { libc::geteuid() } != 0,
            "root cannot make a device node"
        );
        let dev = if made == 0 {
            node
        } else {
            PathBuf::from("/dev/full")
        };
        let e = write_atomically(&dev, b"x").unwrap_err();
        assert_eq!(
            e.to_string(),
            format!(
                "{}: is a character device, not a regular file; refusing to replace it (name a regular file or a new one)",
                dev.display()
            )
        );
        assert!(e.is_bad_input());
        assert!(irregular(&std::fs::symlink_metadata(&dev).unwrap()).is_some());
    }

    #[test]
    fn temporaries_of_gone_processes_are_removed_and_others_kept() {
        let tmp = tempfile::tempdir().unwrap();
        let d = tmp.path();
        let gone = d.join(".t.csv.uru3-tmp-4000000000-0.tmp");
        let mine = d.join(format!(".t.csv.uru3-tmp-{}-99.tmp", std::process::id()));
        let other = d.join(".u.csv.uru3-tmp-4000000000-0.tmp");
        let user = d.join(".t.csv.uru3-tmp-notes.tmp");
        for p in [&gone, &mine, &other, &user] {
            std::fs::write(p, b"x").unwrap();
        }
        write_atomically(&d.join("t.csv"), b"new").unwrap();
        assert!(!gone.exists() && mine.exists() && other.exists() && user.exists());
        assert_eq!(std::fs::read(d.join("t.csv")).unwrap(), b"new");
    }

    #[test]
    fn a_replaced_file_keeps_its_permissions() {
        use std::os::unix::fs::PermissionsExt;
        let tmp = tempfile::tempdir().unwrap();
        let p = tmp.path().join("f");
        std::fs::write(&p, b"old").unwrap();
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o640)).unwrap();
        write_atomically(&p, b"new").unwrap();
        let mode = std::fs::metadata(&p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o640);
    }
}
