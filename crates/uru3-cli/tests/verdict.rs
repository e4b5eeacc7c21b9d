//! One verdict, rendered three ways: the terminal's first line, `summary.json` (`spec_met`,
//! `verdict`), the header of `design.toml` and the report's verdict paragraph all say the same,
//! for the cases the trees used to tell apart differently: a delivered field that misses a
//! margin at the requested inclination, and a request with `zeta` free that is not reached.

mod common;

use common::{stderr, uru3, write};
use std::path::Path;

struct Rendered {
    terminal: String,
    summary: serde_json::Value,
    header: String,
    report: String,
}

/// `uru3 design` into `out`; the verdict as each output renders it.
fn design(out: &Path, extra: &[&str]) -> Rendered {
    let mut args = vec!["design", "--quiet", "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let o = uru3(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let read = |name: &str| std::fs::read_to_string(out.join(name)).unwrap();
    let toml = read("design.toml");
    Rendered {
        terminal: String::from_utf8_lossy(&o.stdout)
            .lines()
            .next()
            .unwrap()
            .to_string(),
        summary: serde_json::from_str(&read("summary.json")).unwrap(),
        header: toml.lines().next().unwrap().to_string(),
        report: read("report.html"),
    }
}

/// The report's verdict paragraph.
fn paragraph(report: &str) -> &str {
    let start = report
        .find("<p class=\"verdict")
        .expect("a verdict paragraph");
    let rest = &report[start..];
    &rest[..rest.find("</p>").unwrap()]
}

fn check_agree(r: &Rendered, met: bool) {
    assert_eq!(r.summary["verdict"], r.terminal.as_str());
    assert_eq!(r.header, format!("# uru3 design, seed 1: {}", r.terminal));
    assert_eq!(r.summary["spec_met"], met);
    // "spec met (certified):", "spec met on the grid, not certified:" or "spec NOT met".
    assert_eq!(r.terminal.starts_with("spec met"), met, "{}", r.terminal);
    let p = paragraph(&r.report);
    let class = if met { "verdict met" } else { "verdict unmet" };
    assert!(p.starts_with(&format!("<p class=\"{class}\">")), "{p}");
    assert_eq!(p.contains("Specification met."), met, "{p}");
    assert!(!p.contains("NaN") && !p.contains(" inf"), "{p}");
}

#[test]
fn a_field_that_misses_a_margin_is_said_so_everywhere() {
    // The paper's field form crosses the constraint singularity at the vertical: the bound
    // finds a continuous field up to the request, the delivered one misses a margin.
    let dir = tempfile::tempdir().unwrap();
    let r = design(
        &dir.path().join("p"),
        &["--field", "paper", "--xi-x-max", "0.5", "--budget", "96"],
    );
    check_agree(&r, false);
    assert!(
        r.terminal
            .contains("up to xi_x_max = 0.5 rad, but the delivered field misses a margin"),
        "{}",
        r.terminal
    );
    let p = paragraph(&r.report);
    assert!(
        p.contains("up to the requested ξx_max = 0.500 rad (28.6°) (surface bound ")
            && p.contains("but the delivered field misses a margin"),
        "{p}"
    );
    // Not the "not reached" sentence, which would contradict it.
    assert!(!p.contains("No design of the search box"), "{p}");
    assert!(!p.contains("largest feasible"), "{p}");
}

#[test]
fn a_free_zeta_request_is_quoted_as_a_range_everywhere() {
    let dir = tempfile::tempdir().unwrap();
    let spec = write(
        dir.path(),
        "spec.toml",
        "[spec]\nzeta_min = -0.3\nzeta_max = 0.3\n",
    );
    let spec = spec.to_str().unwrap();
    let r = design(
        &dir.path().join("miss"),
        &["--spec", spec, "--xi-x-max", "1.5", "--budget", "48"],
    );
    check_agree(&r, false);
    assert!(
        r.terminal.contains("at zeta in [-0.3, 0.3] rad;"),
        "{}",
        r.terminal
    );
    let p = paragraph(&r.report);
    assert!(
        p.contains("at ζ ∈ [-0.300 rad (-17.2°), 0.300 rad (17.2°)]; the largest feasible"),
        "{p}"
    );
    // Met with zeta free: the report names the delivered design's zeta, not the spec's default.
    let r = design(
        &dir.path().join("met"),
        &["--spec", spec, "--xi-x-max", "0.5", "--budget", "96"],
    );
    check_agree(&r, true);
    let zeta = r.summary["delivered_zeta"].as_f64().unwrap();
    assert!(zeta.abs() > 0.01, "the optimum zeta is not 0 here: {zeta}");
    assert!(
        r.terminal.contains(&format!("at zeta = {zeta} rad,")),
        "{}",
        r.terminal
    );
    let p = paragraph(&r.report);
    assert!(
        p.contains(&format!(
            "0 ≤ ξx ≤ 0.500 rad (28.6°) at ζ = {:.3} rad ({:.1}°).",
            zeta,
            zeta.to_degrees()
        )),
        "{p}"
    );
}
