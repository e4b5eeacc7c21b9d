//! `uru3 design` end to end on a small, fast specification: reproducibility, the saved design
//! re-evaluating to the reported numbers through `eval --grid`, the order of the bounds, and the
//! exit statuses for a bad spec and for `--strict`.

use std::path::Path;
use std::process::{Command, Output};

fn uru3(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_uru3"))
        .args(args)
        .output()
        .expect("run uru3")
}

fn design(out: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["design", "--quiet", "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    uru3(&args)
}

#[test]
fn small_design_is_reproducible_and_re_evaluates_to_its_summary() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let flags = ["--xi-x-max", "0.5", "--budget", "96"];
    let oa = design(&a, &flags);
    assert!(
        oa.status.success(),
        "{}",
        String::from_utf8_lossy(&oa.stderr)
    );
    let ob = design(&b, &flags);
    assert!(ob.status.success());
    // Same seed, same design to the last digit.
    let ta = std::fs::read_to_string(a.join("design.toml")).unwrap();
    assert_eq!(ta, std::fs::read_to_string(b.join("design.toml")).unwrap());
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["spec_met"], true);
    for key in [
        "largest_feasible_xi_x_max",
        "max_error_index",
        "lower_bound",
        "continuity_bound",
        "min_abs_det_q",
        "min_abs_det_m",
        "mechanism",
        "spec",
        "seconds",
    ] {
        assert!(!s[key].is_null(), "summary.{key} is null");
    }
    let (p, c, f) = (
        s["lower_bound"].as_f64().unwrap(),
        s["continuity_bound"].as_f64().unwrap(),
        s["max_error_index"].as_f64().unwrap(),
    );
    assert!(p <= c + 1e-12, "pointwise {p} > continuity {c}");
    // The field is evaluated off the bound's torus grid, so it can dip below the grid bound by
    // the grid's resolution, but never below the pointwise bound.
    assert!(f >= p && f >= 0.98 * c, "field {f}, bounds {p} {c}");
    assert!(std::fs::read_to_string(a.join("report.html"))
        .unwrap()
        .contains("<svg"));
    // No temporary files left behind.
    assert!(std::fs::read_dir(&a).unwrap().all(|e| !e
        .unwrap()
        .file_name()
        .to_string_lossy()
        .ends_with(".tmp")));

    // The saved design re-evaluates to the reported grid numbers.
    let o = uru3(&[
        "eval",
        "--design",
        a.join("design.toml").to_str().unwrap(),
        "--grid",
        "14x72",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut r = csv::Reader::from_reader(o.stdout.as_slice());
    let h = r.headers().unwrap().clone();
    let col = |n: &str| h.iter().position(|x| x == n).unwrap();
    let (mut max, mut min_q, mut min_m, mut rows) = (0.0f64, f64::INFINITY, f64::INFINITY, 0);
    for rec in r.records() {
        let rec = rec.unwrap();
        assert_eq!(&rec[col("status")], "ok");
        max = max.max(rec[col("error_index")].parse().unwrap());
        min_q = min_q.min(rec[col("det_q")].parse::<f64>().unwrap().abs());
        min_m = min_m.min(rec[col("det_m")].parse::<f64>().unwrap().abs());
        rows += 1;
    }
    assert_eq!(rows, 14 * 72);
    let grid_max = s["design"]["grid_max_error_index"].as_f64().unwrap();
    assert!(
        (max - grid_max).abs() <= 1e-12 * grid_max,
        "eval --grid max {max} vs reported grid max {grid_max}"
    );
    assert!(f >= max, "refined max {f} below the grid max {max}");
    assert!(min_q >= s["min_abs_det_q"].as_f64().unwrap() - 1e-12);
    assert!(min_m >= s["min_abs_det_m"].as_f64().unwrap() - 1e-12);
    assert!(min_m >= 0.05 && min_q >= 0.05);
}

#[test]
fn bad_spec_file_is_exit_2_with_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("spec.toml");
    std::fs::write(&spec, "[spec]\nxi_x_max = 0.9\nfield = \"spiral\"\n").unwrap();
    let o = design(&dir.path().join("out"), &["--spec", spec.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("spec.toml:3: spec.field"), "{e}");
    assert_eq!(e.trim_end().lines().count(), 1);
    let o = design(&dir.path().join("out"), &["--xi-x-max", "2.0"]);
    assert_eq!(o.status.code(), Some(2));
    // A subnormal inclination is refused on the command line as in a spec file, by
    // `design` and by `chart`, with the number in a readable form.
    for cmd in [&["design"][..], &["chart", "--zeta", "0"][..]] {
        let out = dir.path().join("sub");
        let mut args = cmd.to_vec();
        args.extend([
            "--xi-x-max",
            "5e-324",
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ]);
        let o = uru3(&args);
        assert_eq!(o.status.code(), Some(2), "{cmd:?}");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(
            e.contains(
                "--xi-x-max: 5e-324 is out of range: it must satisfy 0.001 <= xi_x_max < pi/2"
            ),
            "{cmd:?}: {e}"
        );
        assert_eq!(e.trim_end().lines().count(), 1);
        assert!(!out.exists(), "{cmd:?}: nothing computed, nothing written");
    }
    let o = uru3(&["eval", "--design", spec.to_str().unwrap(), "--grid", "3x3"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn strict_turns_an_unmet_spec_into_exit_1() {
    // 1.5 rad at zeta = 0 is beyond every design's reach in this model (the default 1.3 already
    // is); a tiny budget keeps the run short.
    let dir = tempfile::tempdir().unwrap();
    let o = design(
        &dir.path().join("s"),
        &["--xi-x-max", "1.5", "--budget", "48", "--strict"],
    );
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(out.contains("spec NOT met"), "{out}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("s/summary.json")).unwrap())
            .unwrap();
    assert_eq!(s["spec_met"], false);
    assert!(s["largest_feasible_xi_x_max"].as_f64().unwrap() < 1.5);
}
