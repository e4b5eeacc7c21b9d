//! Helpers of the output tests (`output_sets.rs`, `output_pipe.rs`, `output_props.rs`, which
//! include this file): running the binary under a time bound and a stdout whose reader is gone.
#![allow(dead_code)]

use std::io::Read;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// The flags of a tiny, fast design (about a second): the paper's field form on a small
/// workspace with the smallest budget.
pub const TINY: [&str; 7] = [
    "--quiet",
    "--xi-x-max",
    "0.1",
    "--budget",
    "10",
    "--field",
    "paper",
];

/// The binary under test.
pub fn uru3() -> Command {
    Command::new(env!("CARGO_BIN_EXE_uru3"))
}

/// Run `cmd` (its stdin closed; stdout piped unless set already) and wait at most `limit`:
/// a run that takes longer is killed and fails the test (no hang).
pub fn run_within(cmd: &mut Command, limit: Duration, stdout_set: bool) -> Output {
    cmd.stdin(Stdio::null()).stderr(Stdio::piped());
    if !stdout_set {
        cmd.stdout(Stdio::piped());
    }
    let mut child = cmd.spawn().expect("spawn uru3");
    let drain = |r: Option<Box<dyn Read + Send>>| {
        std::thread::spawn(move || {
            let mut buf = Vec::new();
            if let Some(mut r) = r {
                let _ = r.read_to_end(&mut buf);
            }
            buf
        })
    };
    let out = drain(
        child
            .stdout
            .take()
            .map(|s| Box::new(s) as Box<dyn Read + Send>),
    );
    let err = drain(
        child
            .stderr
            .take()
            .map(|s| Box::new(s) as Box<dyn Read + Send>),
    );
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait for uru3") {
            break s;
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{cmd:?} ran longer than {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    Output {
        status,
        stdout: out.join().unwrap(),
        stderr: err.join().unwrap(),
    }
}

/// A stdout whose reading end is already closed: every write fails with EPIPE, from the
/// first one on (no race with the reader).
pub fn closed_pipe() -> Stdio {
    use std::os::fd::{FromRawFd, OwnedFd};
    let mut fds = [0; 2];
    // SAFETY: `fds` has room for the two descriptors pipe(2) writes.
    assert_eq!(unsafe { libc::pipe(fds.as_mut_ptr()) }, 0, "pipe(2)");
    // SAFETY: both descriptors were just created by pipe(2) and are owned by nobody else.
    let (read, write) = unsafe { (OwnedFd::from_raw_fd(fds[0]), OwnedFd::from_raw_fd(fds[1])) };
    drop(read);
    Stdio::from(write)
}

/// Every file under `dir` (relative path, bytes), sorted; hidden staging folders included.
pub fn snapshot(dir: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    fn walk(root: &std::path::Path, dir: &std::path::Path, out: &mut Vec<(String, Vec<u8>)>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                let rel = p.strip_prefix(root).unwrap().to_string_lossy().into_owned();
                out.push((rel, std::fs::read(&p).unwrap()));
            }
        }
    }
    let mut v = Vec::new();
    walk(dir, dir, &mut v);
    v.sort();
    v
}
