//! The viewer in a real browser: runs `viewer/tests/browser.mjs` (node + playwright-core driving
//! Debian's Chromium) against this build's `uru3 serve`. It loads the page, moves the sliders
//! (mouse and keyboard), clicks the heat map, tries an unreachable and a singular pose, and
//! compares every read-out with `uru3 eval --json` at the pose the page shows; then saves a
//! screenshot (to `$URU3_SCREENSHOT`, default this test's temporary folder). Then, on
//! `examples/hardware.toml`, checks that the links are drawn at `link_radius` and exactly the
//! bodies `uru3 eval --json` finds breaking a hardware limit are red (screenshot `…-hardware.png`).
//!
//! Without node, Chromium or `viewer/node_modules` (`npm ci` in `viewer/`) it prints why and
//! passes, unless `URU3_REQUIRE_BROWSER=1` (set by `.ci/run`), where it fails.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

#[test]
fn viewer_in_chromium_agrees_with_uru3_eval() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .expect("the repository root");
    let chromium = std::env::var("URU3_CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into());
    let mut missing = Vec::new();
    let node_ok = Command::new("node")
        .arg("--version")
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false);
    if !node_ok {
        missing.push("node".to_string());
    }
    if !Path::new(&chromium).exists() {
        missing.push(chromium.clone());
    }
    if !root.join("viewer/node_modules/playwright-core").is_dir() {
        missing.push("viewer/node_modules/playwright-core (run `npm ci` in viewer/)".into());
    }
    if !missing.is_empty() {
        let msg = format!("browser test: missing {}", missing.join(", "));
        if std::env::var("URU3_REQUIRE_BROWSER").as_deref() == Ok("1") {
            panic!("{msg} (URU3_REQUIRE_BROWSER=1)");
        }
        // Straight to stderr, past the test harness's capture, so the skip is seen.
        let _ = writeln!(std::io::stderr(), "SKIPPED {msg}");
        return;
    }
    let shot = std::env::var_os("URU3_SCREENSHOT")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_TARGET_TMPDIR")).join("viewer.png"));
    let status = Command::new("node")
        .arg(root.join("viewer/tests/browser.mjs"))
        .arg("--uru3")
        .arg(env!("CARGO_BIN_EXE_uru3"))
        .arg("--design")
        .arg(root.join("examples/optimum.toml"))
        .arg("--hardware-design")
        .arg(root.join("examples/hardware.toml"))
        .arg("--screenshot")
        .arg(&shot)
        .env("URU3_CHROMIUM", &chromium)
        .status()
        .expect("run node");
    assert!(
        status.success(),
        "viewer/tests/browser.mjs failed: {status}"
    );
    assert!(shot.is_file(), "no screenshot at {}", shot.display());
    let hardware_shot = shot.with_file_name(format!(
        "{}-hardware.png",
        shot.file_stem().unwrap().to_string_lossy()
    ));
    assert!(
        hardware_shot.is_file(),
        "no screenshot at {}",
        hardware_shot.display()
    );
}
