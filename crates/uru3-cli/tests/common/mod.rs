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

/// A saved design on the reference mechanism (CONVENTIONS §6) with a `kind = "surface"` field over
/// `xi_x ≤ 0.6`, small margins: the surface fitted to the torsion
/// `sigma = π/2 + 0.1·u − 0.05·v + 0.08·(u² + v²)`, `(u, v) = xi_x·(cos xi_z, sin xi_z)`.
pub fn surface_design() -> uru3::io::design_file::DesignFile {
    use uru3::design::field_fit::{fit_surface, SurfaceSample};
    use uru3::io::design_file::{DesignFile, WorkspaceSection};
    let mut d = DesignFile::parse(REFERENCE, "reference.toml").unwrap();
    let mut samples = Vec::new();
    for i in 0..=12 {
        let x = 0.6 * i as f64 / 12.0;
        for j in 0..36 {
            let z = std::f64::consts::TAU * j as f64 / 36.0;
            let (u, v) = (x * z.cos(), x * z.sin());
            samples.push(SurfaceSample {
                xi_x: x,
                xi_z: z,
                sigma: std::f64::consts::FRAC_PI_2 + 0.1 * u - 0.05 * v + 0.08 * (u * u + v * v),
                weight: 1.0,
            });
        }
    }
    d.workspace = Some(WorkspaceSection {
        xi_x_max: 0.6,
        margins: uru3::model::modes::Margins {
            det_q: 0.01,
            det_m: 0.01,
            limb: 0.01,
        },
    });
    d.field = Some(fit_surface(0.6, 4, &samples, 1e-6).unwrap());
    d
}

/// A character device node of the kernel's `null` (minor 3) or `full` (minor 7) driver, made in
/// `dir` for a test of a refusal, so that the test never aims at the machine's own `/dev`: a
/// regression that renamed over its target would then replace this node, not `/dev/null`. As
/// root the node is made with mknod; an unprivileged user, who cannot make one, gets the
/// machine's own node, which such a user cannot replace either (`/dev` is not theirs to write).
pub fn device_node(dir: &Path, minor: u32) -> PathBuf {
    use std::os::unix::ffi::OsStrExt;
    let p = dir.join(format!("dev-1-{minor}"));
    let c = std::ffi::CString::new(p.as_os_str().as_bytes()).unwrap();
    // SAFETY: a valid NUL-terminated path; mknod only creates the node.
    let made = unsafe { libc::mknod(c.as_ptr(), libc::S_IFCHR | 0o666, libc::makedev(1, minor)) };
    if made == 0 {
        return p;
    }
    // SAFETY: geteuid has no preconditions.
    assert_ne!(
        unsafe { libc::geteuid() },
        0,
        "root cannot make a device node here ({}); refusing to test on the machine's /dev",
        std::io::Error::last_os_error()
    );
    PathBuf::from(if minor == 7 { "/dev/full" } else { "/dev/null" })
}
