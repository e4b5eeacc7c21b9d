//! `uru3 eval` with a design's `[hardware]`: the joint bends and elbows against the
//! ranges, the least clearance and what is broken, in text and JSON, against the library; a
//! design without `[hardware]` prints as before; bad hardware is bad input naming the field.

mod common;
use common::{assert_bad_input, uru3, write, REFERENCE};
use uru3::io::design_file::DesignFile;
use uru3::kinematics::hardware::check_hardware;
use uru3::kinematics::ik::inverse_kinematics_at;
use uru3::model::pose::Pose;

const EXAMPLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/hardware.toml");

#[test]
fn eval_reports_the_hardware_as_the_library_computes_it() {
    let d = DesignFile::load(EXAMPLE.as_ref()).unwrap();
    for (pose, holds) in [("0.3,0.5,0.9", true), ("0.3,1.0,0.9", false)] {
        let o = uru3(&["eval", "--design", EXAMPLE, "--pose", pose, "--json"]);
        assert!(o.status.success(), "{}", common::stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let h = &v["hardware"];
        let p: Vec<f64> = pose.split(',').map(|x| x.parse().unwrap()).collect();
        let cfg = inverse_kinematics_at(&d.mechanism, &Pose::new(p[0], p[1], p[2])).unwrap();
        let want = check_hardware(&d.mechanism, &d.hardware, &cfg);
        assert_eq!(h, &serde_json::to_value(&want).unwrap());
        assert_eq!(want.holds(), holds, "{want:?}");
        assert_eq!(h["violations"].as_array().unwrap().is_empty(), holds);
        let text = uru3(&["eval", "--design", EXAMPLE, "--pose", pose]);
        let text = String::from_utf8(text.stdout).unwrap();
        assert!(text.contains("least clearance"), "{text}");
        assert_eq!(text.contains("hardware limits: all held"), holds, "{text}");
        assert_eq!(text.contains("BROKEN"), !holds, "{text}");
    }
}

#[test]
fn without_hardware_nothing_is_added_and_bad_hardware_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let plain = write(dir.path(), "plain.toml", REFERENCE);
    let o = uru3(&[
        "eval",
        "--design",
        plain.to_str().unwrap(),
        "--pose",
        "0.3,0.5,0.9",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v.get("hardware").is_none());
    let text = uru3(&[
        "eval",
        "--design",
        plain.to_str().unwrap(),
        "--pose",
        "0.3,0.5,0.9",
    ]);
    assert!(!String::from_utf8(text.stdout).unwrap().contains("hardware"));
    let bad = write(
        dir.path(),
        "bad.toml",
        &format!("{REFERENCE}\n[hardware]\nlink_radius = -0.1\n"),
    );
    let o = uru3(&[
        "eval",
        "--design",
        bad.to_str().unwrap(),
        "--pose",
        "0.3,0.5,0.9",
    ]);
    assert_bad_input(
        &o,
        "bad.toml:14: hardware.link_radius: link_radius = -0.1 is out of range",
    );
}

/// `uru3 design --quiet` on the spec `text` (written as `NAME.toml` in `dir`) into `dir/NAME`:
/// its output, folder and summary; it must succeed.
fn design_run(
    dir: &std::path::Path,
    name: &str,
    text: &str,
) -> (std::process::Output, std::path::PathBuf, serde_json::Value) {
    let spec = write(dir, &format!("{name}.toml"), text);
    let out = dir.join(name);
    let o = uru3(&[
        "design",
        "--spec",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let summary =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    (o, out, summary)
}

/// [`design_run`]'s delivered design file and summary.
fn delivered(dir: &std::path::Path, name: &str, text: &str) -> (DesignFile, serde_json::Value) {
    let (_, out, summary) = design_run(dir, name, text);
    (DesignFile::load(&out.join("design.toml")).unwrap(), summary)
}

/// The grid `summary.json`'s `design.hardware` was checked on (`"27x144"`): the refined grid,
/// at least the evaluation's first one.
fn refined_grid(h: &serde_json::Value) -> [usize; 2] {
    let grid: Vec<usize> = h["grid"]
        .as_str()
        .unwrap()
        .split('x')
        .map(|n| n.parse().unwrap())
        .collect();
    assert!(grid[0] >= 27 && grid[1] >= 144, "{grid:?}");
    [grid[0], grid[1]]
}

/// The joint ranges of the spec used in the design tests: 0.5 rad of U-joint bend, the elbow in
/// [0.5, 2.8] rad (the plain design of the same spec bends its U joints past 1.2 rad).
const RANGES: &str = "[hardware]\nu_joint_max_bend = 0.5\nelbow_min = 0.5\nelbow_max = 2.8\n";

/// Every limb's bend and elbow over the poses of a `n_x × n_z` grid of the design's field, from
/// the inverse kinematics' joint angles (CONVENTIONS §3: bends `|π/2 − |theta2||`, `|π/2 − |theta4||`,
/// elbow `π − |theta3|`), a route apart from the hardware check's joint axes: (largest bend,
/// least elbow, largest elbow).
fn joint_ranges_over(d: &DesignFile, n_x: usize, n_z: usize) -> (f64, f64, f64) {
    use std::f64::consts::PI;
    use uru3::eval::workspace::Resolution;
    use uru3::kinematics::ik::limb_joint_angles;
    let field = d.field.as_ref().unwrap();
    let xi_x_max = d.workspace.as_ref().unwrap().xi_x_max;
    let (mut bend, mut lo, mut hi) = (0.0f64, PI, 0.0f64);
    for pose in (Resolution { n_x, n_z }).field_poses(field, xi_x_max) {
        let cfg = inverse_kinematics_at(&d.mechanism, &pose).unwrap();
        for i in 0..3 {
            let t = limb_joint_angles(&cfg.rotation, i, &cfg.limbs[i]);
            let b = |theta: f64| (PI / 2.0 - theta.abs()).abs();
            bend = bend.max(b(t[1])).max(b(t[3]));
            lo = lo.min(PI - t[2].abs());
            hi = hi.max(PI - t[2].abs());
        }
    }
    (bend, lo, hi)
}

/// A design run with joint ranges in the spec: the plain design of the same spec breaks them,
/// the delivered one keeps every joint in its range at every pose of the refined evaluation
/// grid (checked from the joint angles), `design.toml` carries the ranges, and the summary's
/// ranges are the ones found pose by pose.
#[test]
fn a_design_with_joint_ranges_keeps_them_on_the_refined_grid() {
    let dir = tempfile::tempdir().unwrap();
    let base = "[spec]\nxi_x_max = 0.5\nbudget = 96\n";
    let run = |name: &str, text: &str| delivered(dir.path(), name, text);
    let (plain, plain_summary) = run("plain", base);
    assert!(plain.hardware.is_empty() && plain_summary["design"].get("hardware").is_none());
    let (bend, ..) = joint_ranges_over(&plain, 27, 144);
    assert!(
        bend > 0.5,
        "the plain design bends only {bend}: the ranges would not bind"
    );

    let (d, summary) = run("limited", &format!("{base}{RANGES}"));
    assert_eq!(summary["spec_met"], true, "{summary:#}");
    assert_eq!(d.hardware.u_joint_max_bend, Some(0.5));
    assert_eq!(d.mechanism.joint_limits().elbow_max, Some(2.8));
    let h = &summary["design"]["hardware"];
    assert_eq!(h["holds"], true, "{h:#}");
    let grid = refined_grid(h);
    let (bend, lo, hi) = joint_ranges_over(&d, grid[0], grid[1]);
    assert!(bend <= 0.5 && lo >= 0.5 && hi <= 2.8, "{bend} {lo} {hi}");
    let near = |key: &str, want: f64| {
        let got = h[key]["value"].as_f64().unwrap();
        assert!((got - want).abs() < 1e-9, "{key}: {got} vs {want}");
    };
    near("max_bend", bend);
    near("min_elbow", lo);
    near("max_elbow", hi);
    assert!(
        summary["design"]["hardware"]["min_joint_slack"]
            .as_f64()
            .unwrap()
            >= 0.0
    );
}

/// The bodies of the clearance design test: the reference set's sizes and clearance
/// (`examples/hardware.toml`), no joint range.
const BODIES: &str = "[hardware]\nlink_radius = 0.1\njoint_radius = 0.15\nbase_thickness = 0.1\n\
    platform_thickness = 0.1\noutline_margin = 0.1\nmin_clearance = 0.02\n";

/// The least clearance over the poses of a `n_x × n_z` grid of the design's field with the
/// bodies `hw`, pose by pose by the analysis (parry's closest points: not the batch kernel's
/// lanes, which constrain the design search): the distance and how many poses break `hw`'s
/// `min_clearance` (bodies that touch or overlap break every clearance, 0 included).
fn least_clearance_over(
    d: &DesignFile,
    hw: &uru3::model::hardware::Hardware,
    n_x: usize,
    n_z: usize,
) -> (f64, usize) {
    use uru3::eval::workspace::Resolution;
    use uru3::kinematics::hardware::least_clearance;
    let field = d.field.as_ref().unwrap();
    let xi_x_max = d.workspace.as_ref().unwrap().xi_x_max;
    let c = hw.min_clearance.unwrap();
    let (mut least, mut breaking) = (f64::INFINITY, 0);
    for pose in (Resolution { n_x, n_z }).field_poses(field, xi_x_max) {
        let cfg = inverse_kinematics_at(&d.mechanism, &pose).unwrap();
        let dist = least_clearance(&d.mechanism, hw, &cfg).distance;
        least = least.min(dist);
        // Closer than the clearance, or touching or overlapping (distance 0): breaking any.
        breaking += usize::from(dist < c || dist == 0.0);
    }
    (least, breaking)
}

/// A design run with a clearance in the spec: the plain design of the same spec brings its
/// bodies closer than `min_clearance` with those sizes, the delivered one keeps the clearance at
/// every pose of the refined evaluation grid (pose by pose by the analysis), and the summary's
/// least clearance is the one found there.
#[test]
fn a_design_with_a_clearance_keeps_it_on_the_refined_grid() {
    let dir = tempfile::tempdir().unwrap();
    let base = "[spec]\nxi_x_max = 0.5\nbudget = 96\n";
    let bodies = uru3::model::hardware::Hardware {
        link_radius: Some(0.1),
        joint_radius: Some(0.15),
        base_thickness: Some(0.1),
        platform_thickness: Some(0.1),
        outline_margin: Some(0.1),
        min_clearance: Some(0.02),
        ..Default::default()
    };
    let run = |name: &str, text: &str| delivered(dir.path(), name, text);
    let (plain, _) = run("plain", base);
    let (least, breaking) = least_clearance_over(&plain, &bodies, 27, 144);
    assert!(
        breaking > 0 && least < 0.02,
        "the plain design keeps {least} at every pose: the clearance would not bind"
    );

    let (d, summary) = run("clear", &format!("{base}{BODIES}"));
    assert_eq!(summary["spec_met"], true, "{summary:#}");
    assert_eq!(d.hardware, bodies);
    let h = &summary["design"]["hardware"];
    assert_eq!(h["holds"], true, "{h:#}");
    assert_eq!(h["poses_breaking"]["clearance"], 0, "{h:#}");
    let grid = refined_grid(h);
    let (least, breaking) = least_clearance_over(&d, &bodies, grid[0], grid[1]);
    assert!(
        least >= 0.02 && breaking == 0,
        "{least} at {breaking} poses"
    );
    let got = h["least_clearance"]["distance"].as_f64().unwrap();
    assert!((got - least).abs() < 1e-9, "{got} vs {least}");
}

/// Bad `[hardware]` in a spec file names the file, the line and the field.
#[test]
fn bad_spec_hardware_names_file_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    for (body, line, field) in [
        ("u_joint_max_bend = 1.6", 4, "hardware.u_joint_max_bend"),
        ("elbow_min = 2.0\nelbow_max = 1.0", 4, "hardware.elbow_min"),
        ("link_radius = -0.1", 4, "hardware.link_radius"),
    ] {
        let spec = write(
            dir.path(),
            "bad.toml",
            &format!("[spec]\nxi_x_max = 0.5\n[hardware]\n{body}\n"),
        );
        let o = uru3(&[
            "design",
            "--spec",
            spec.to_str().unwrap(),
            "--out",
            dir.path().join("out").to_str().unwrap(),
        ]);
        assert_bad_input(&o, &format!("bad.toml:{line}: {field}: "));
    }
}

/// A spec the joint ranges put out of reach: the verdict names the U-joint bend as the binding
/// limit, with the reaches that show it (the search without the ranges reaches the request;
/// the delivered design with the elbow range alone reaches further than with the bend limit).
#[test]
fn the_verdict_names_the_binding_joint_limit() {
    let dir = tempfile::tempdir().unwrap();
    let (o, out, s) = design_run(
        dir.path(),
        "tight",
        "[spec]\nxi_x_max = 0.9\nbudget = 60\n[hardware]\nu_joint_max_bend = 0.35\nelbow_min = 0.3\n",
    );
    assert_eq!(s["spec_met"], false);
    let j = &s["joint_ranges"];
    assert_eq!(j["binding"], "u_joint_bend", "{j:#}");
    let with = j["reach_with_ranges"].as_f64().unwrap();
    assert_eq!(with, s["largest_feasible_xi_x_max"].as_f64().unwrap());
    assert!(
        j["reach_without_ranges"].as_f64().unwrap() > with + 0.1,
        "{j:#}"
    );
    let d = &j["delivered_design"];
    let (bend, elbow) = (
        d["bend_only"].as_f64().unwrap(),
        d["elbow_only"].as_f64().unwrap(),
    );
    assert!(bend < elbow - 0.1, "{d:#}");
    let verdict = s["verdict"].as_str().unwrap();
    assert!(
        verdict.contains("the binding limit is the U-joints' bend (u_joint_max_bend = 0.3500 rad)"),
        "{verdict}"
    );
    let stdout = String::from_utf8(o.stdout).unwrap();
    assert!(stdout.contains(verdict), "{stdout}");
    let report = std::fs::read_to_string(out.join("report.html")).unwrap();
    // The hardware section (no clearance asked for: the ranges only, no map).
    assert!(report.contains("<section id=\"hardware\">"));
    assert!(report.contains("largest U-joint bend"));
    assert!(
        report.contains("the binding limit is the U-joints&#39; bend")
            || report.contains("the binding limit is the U-joints' bend")
    );
}

/// Overlapping bodies break a clearance of 0: `uru3 eval` names the pair, and a design asked for
/// `min_clearance = 0` with thick links (the plain design of its spec overlaps them) delivers a
/// field whose bodies are apart at every pose of the refined grid (parry, pose by pose) when it
/// says the hardware holds, and says so only then.
#[test]
fn a_zero_clearance_admits_no_overlap() {
    let dir = tempfile::tempdir().unwrap();
    // The example without its joint ranges and with a clearance of 0: at this pose link 3 of
    // limb 3 enters the base.
    let example = std::fs::read_to_string(EXAMPLE).unwrap();
    let zero: String = example
        .lines()
        .filter(|l| !l.starts_with("u_joint_max_bend") && !l.starts_with("elbow_"))
        .map(|l| l.replace("min_clearance = 0.02", "min_clearance = 0.0") + "\n")
        .collect();
    let design = write(dir.path(), "zero.toml", &zero);
    let args = [
        "eval",
        "--design",
        design.to_str().unwrap(),
        "--pose",
        "0.3,1.0,0.9",
    ];
    let o = uru3(&args);
    assert!(o.status.success(), "{}", common::stderr(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(
        text.contains("BROKEN   link 3 of limb 3 and the base touch or overlap; required 0 apart"),
        "{text}"
    );
    assert!(!text.contains("all held"), "{text}");
    let o = uru3(&[&args[..], &["--json"]].concat());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        v["hardware"]["violations"][0]["limit"], "clearance",
        "{v:#}"
    );
    assert_eq!(v["hardware"]["clearance"]["distance"], 0.0, "{v:#}");

    let base = "[spec]\nxi_x_max = 0.5\nbudget = 96\n";
    let bodies = uru3::model::hardware::Hardware {
        link_radius: Some(0.1),
        joint_radius: Some(0.15),
        min_clearance: Some(0.0),
        ..Default::default()
    };
    let run = |name: &str, text: &str| delivered(dir.path(), name, text);
    let (plain, _) = run("plain", base);
    let (least, breaking) = least_clearance_over(&plain, &bodies, 27, 144);
    assert!(
        least == 0.0 && breaking > 0,
        "the plain design keeps {least} at every pose: no overlap to avoid"
    );
    let spec =
        format!("{base}[hardware]\nlink_radius = 0.1\njoint_radius = 0.15\nmin_clearance = 0.0\n");
    let (d, summary) = run("zero", &spec);
    let h = &summary["design"]["hardware"];
    let grid = refined_grid(h);
    let (least, breaking) = least_clearance_over(&d, &bodies, grid[0], grid[1]);
    assert_eq!(
        h["holds"],
        breaking == 0,
        "{least} at {breaking} poses: {h:#}"
    );
    assert_eq!(h["poses_breaking"]["clearance"], breaking, "{h:#}");
    if summary["spec_met"] == true {
        assert!(least > 0.0 && breaking == 0, "{least} at {breaking} poses");
    }
    let got = h["least_clearance"]["distance"].as_f64().unwrap();
    assert!((got - least).abs() < 1e-9, "{got} vs {least}");
}
