//! Helpers shared by the CLI test files: the reference design file, running the binary, and
//! the check of a bad-input failure.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub const REFERENCE: &str = "[mechanism]\nrp = 1.0\nrb = 0.8\npsi = 0.9599310885968813\nzeta = 0.1\nl2 = 1.2\nl3 = 1.3\nelbow = [1, 1, 1]\n\n[tolerance]\nangle = 1e-4\n";

pub fn uru3(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_uru3"))
        .args(args)
        .output()
        .expect("run uru3")
}

pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Bad input: status 2, exactly one line on stderr, no panic, and the message contains `want`.
pub fn assert_bad_input(o: &Output, want: &str) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(2), "stderr: {e}");
    assert_eq!(e.trim_end().lines().count(), 1, "not one line: {e}");
    assert!(!e.contains("panicked"), "{e}");
    assert!(e.contains(want), "expected '{want}' in: {e}");
}
