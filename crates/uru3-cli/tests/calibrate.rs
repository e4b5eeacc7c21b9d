//! `uru3 prototype` and `uru3 calibrate` end to end, through the binary in temporary folders:
//! the prototype's files against the exact pose of the mechanism they describe, the same
//! command giving the same bytes, and every bad input refused with status 2 and one line.

mod common;

use common::{assert_bad_input, surface_design, uru3, write, REFERENCE};
use proptest::prelude::*;
use std::path::{Path, PathBuf};
use uru3::calibration::built::built_pose;
use uru3::io::design_file::DesignFile;
use uru3_answers::io::measurements_csv::{read_marker_coordinates, read_measurements};

/// A saved design (workspace and field) in `dir`.
fn saved_design(dir: &Path) -> PathBuf {
    write(dir, "design.toml", &surface_design().to_toml())
}

fn run_ok(args: &[&str]) -> String {
    let o = uru3(args);
    assert_eq!(o.status.code(), Some(0), "{args:?}: {}", common::stderr(&o));
    String::from_utf8(o.stdout).unwrap()
}

/// Every file of a folder, by name, with its bytes.
fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

/// The prototype's files describe one mechanism: re-closing the loops of the design with the
/// errors of truth.toml at each row's readings (the library's exact closure, an independent
/// route from the files) puts the markers of markers.csv, seen through summary.json's
/// instrument frame, where measurements.csv has them, and the platform at its measured
/// orientation, to within 6σ of the noise asked for; only the rows summary.json names as
/// gross errors are off, by the size asked for.
#[test]
fn prototype_files_describe_the_true_mechanism() {
    let tmp = tempfile::tempdir().unwrap();
    let design = saved_design(tmp.path());
    let out = tmp.path().join("p");
    let (so, sm) = (2e-6, 3e-6);
    run_ok(&[
        "prototype",
        "--design",
        design.to_str().unwrap(),
        "--n",
        "12",
        "--seed",
        "7",
        "--sigma-orientation",
        &so.to_string(),
        "--sigma-marker",
        &sm.to_string(),
        "--markers",
        "4",
        "--outliers",
        "2",
        "--outlier-size",
        "0.01",
        "--out",
        out.to_str().unwrap(),
    ]);
    let truth = DesignFile::load(&out.join("truth.toml")).unwrap();
    let nominal = DesignFile::load(&design).unwrap();
    assert_eq!(truth.mechanism, nominal.mechanism);
    let errors = truth.calibration.expect("truth.toml has [calibration]");
    assert!(errors.values.iter().all(|v| *v != 0.0));
    let set = read_measurements(&out.join("measurements.csv")).unwrap();
    let markers = read_marker_coordinates(&out.join("markers.csv")).unwrap();
    assert_eq!(
        (set.rows.len(), set.marker_count, markers.len()),
        (12, 4, 4)
    );
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let inst = &summary["instrument"];
    let r = nalgebra::Matrix3::from_fn(|i, j| inst["rotation"][i][j].as_f64().unwrap());
    let t = nalgebra::Vector3::from_fn(|i, _| inst["translation"][i].as_f64().unwrap());
    let outliers: Vec<u64> = summary["outlier_lines"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(outliers.len(), 2);
    let mech = &truth.mechanism;
    let o_p = mech.center_in_platform();
    for row in &set.rows {
        let near = row.orientation.unwrap().into_inner();
        let b = built_pose(mech, &errors, row.readings, &near).unwrap();
        let off = uru3::calibration::identification::rotation_angle(&near, &b.rotation);
        if outliers.contains(&(row.line as u64)) {
            assert!((off - 0.01).abs() < 1e-4, "line {}: {off}", row.line);
        } else {
            // The norm of a 3-vector of N(0, σ²): below 6σ but for odds of 1e-7.
            assert!(off < 6.0 * so, "line {}: {off}", row.line);
        }
        for (y, m) in row.markers.iter().zip(&markers) {
            let want = r * (b.center + b.rotation * (m - o_p)) + t;
            assert!(
                (y.unwrap() - want).norm() < 6.0 * sm,
                "line {}: {}",
                row.line,
                (y.unwrap() - want).norm()
            );
        }
    }
}

/// The same command gives the same bytes, in every file; another seed other measurements.
#[test]
fn prototype_is_reproducible() {
    let tmp = tempfile::tempdir().unwrap();
    let design = saved_design(tmp.path());
    let run = |name: &str, seed: &str| {
        let out = tmp.path().join(name);
        run_ok(&[
            "prototype",
            "--design",
            design.to_str().unwrap(),
            "--n",
            "8",
            "--seed",
            seed,
            "--outliers",
            "1",
            "--out",
            out.to_str().unwrap(),
        ]);
        files(&out)
    };
    let a = run("a", "3");
    assert_eq!(a, run("b", "3"));
    // Again into the same folder: replaced as a uru3 prototype set.
    assert_eq!(a, run("a", "3"));
    let c = run("c", "4");
    let m = |f: &[(String, Vec<u8>)]| f.iter().find(|(n, _)| n == "measurements.csv").cloned();
    assert_ne!(m(&a), m(&c));
}

/// The poses of a pose file are the commanded ones: each row's readings are the nominal
/// inverse kinematics of its pose (the controller commands the nominal design), by the
/// library's closed form, bit for bit through the file.
#[test]
fn poses_file_gives_the_commanded_readings() {
    use uru3::kinematics::ik::{actuator_angles, inverse_kinematics_at};
    let tmp = tempfile::tempdir().unwrap();
    let design = saved_design(tmp.path());
    let d = surface_design();
    let field = d.field.as_ref().unwrap();
    let poses: Vec<_> = (0..7)
        .map(|k| field.pose(0.08 * k as f64, 0.9 * k as f64 + 0.2))
        .collect();
    let mut text = String::from("phi,xi_x,xi_z\n");
    for p in &poses {
        text.push_str(&format!("{:?},{:?},{:?}\n", p.phi, p.xi_x, p.xi_z));
    }
    let file = write(tmp.path(), "poses.csv", &text);
    let out = tmp.path().join("p");
    run_ok(&[
        "prototype",
        "--design",
        design.to_str().unwrap(),
        "--poses",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let set = read_measurements(&out.join("measurements.csv")).unwrap();
    assert_eq!(set.rows.len(), poses.len());
    for (row, pose) in set.rows.iter().zip(&poses) {
        let cfg = inverse_kinematics_at(&d.mechanism, pose).unwrap();
        assert_eq!(row.readings, actuator_angles(&cfg));
    }
}

/// A bad value of each flag, and what the message must name.
const BAD_FLAGS: &[(&str, &str, &str)] = &[
    ("--n", "0", "--n"),
    ("--n", "-3", "--n"),
    ("--n", "many", "--n"),
    ("--n", "100001", "--n"),
    ("--seed", "-1", "--seed"),
    ("--seed", "1.5", "--seed"),
    ("--sigma-orientation", "-1e-5", "--sigma-orientation"),
    ("--sigma-orientation", "nan", "--sigma-orientation"),
    ("--sigma-orientation", "inf", "--sigma-orientation"),
    ("--sigma-marker", "x", "--sigma-marker"),
    ("--sigma-marker", "-0.1", "--sigma-marker"),
    ("--markers", "101", "--markers"),
    ("--markers", "-1", "--markers"),
    ("--outliers", "9", "--outliers"),
    ("--outliers", "two", "--outliers"),
    ("--outlier-size", "0", "--outlier-size"),
    ("--outlier-size", "-1", "--outlier-size"),
];

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Every bad flag value, alone or with a good flag before it, is refused with status 2 and
    /// one line naming the flag, and no output folder appears.
    #[test]
    fn bad_flags_are_refused(k in 0..BAD_FLAGS.len(), seed in proptest::option::of(0u64..100)) {
        let tmp = tempfile::tempdir().unwrap();
        let design = saved_design(tmp.path());
        let out = tmp.path().join("p");
        let (flag, value, want) = BAD_FLAGS[k];
        let seed_text = seed.map(|s| s.to_string());
        let mut args = vec!["prototype", "--design", design.to_str().unwrap(), "--n", "8"];
        if let Some(s) = &seed_text {
            if flag != "--seed" {
                args.extend_from_slice(&["--seed", s]);
            }
        }
        args.extend_from_slice(&[flag, value, "--out", out.to_str().unwrap()]);
        let o = uru3(&args);
        assert_bad_input(&o, want);
        prop_assert!(!out.exists());
    }
}

/// Bad files and combinations: each names the file, line and column, or the flags at fault.
#[test]
fn bad_files_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let design = saved_design(tmp.path());
    let plain = write(tmp.path(), "plain.toml", REFERENCE);
    let out = tmp.path().join("p");
    let o = out.to_str().unwrap();
    let d = design.to_str().unwrap();
    let bad_pose = write(
        tmp.path(),
        "bad.csv",
        "xi_z,xi_x,phi\n0.1,0.2,0.3\n0.1,x,0.3\n",
    );
    let empty = write(tmp.path(), "empty.csv", "xi_z,xi_x,phi\n");
    let missing = format!("{d}.missing");
    let cases: Vec<(Vec<&str>, String)> = vec![
        (
            vec!["--design", plain.to_str().unwrap(), "--n", "4"],
            "needs the design's [workspace] and [field]".into(),
        ),
        (
            vec!["--design", d, "--poses", bad_pose.to_str().unwrap()],
            format!("{}:3", bad_pose.display()),
        ),
        (
            vec!["--design", d, "--poses", empty.to_str().unwrap()],
            "no poses".into(),
        ),
        (
            vec!["--design", d, "--no-orientation", "--markers", "0"],
            "nothing would be measured".into(),
        ),
        (
            vec![
                "--design",
                d,
                "--n",
                "3",
                "--poses",
                empty.to_str().unwrap(),
            ],
            "cannot be used with".into(),
        ),
        (vec!["--design", &missing, "--n", "3"], "cannot read".into()),
    ];
    for (mut args, want) in cases {
        args.insert(0, "prototype");
        args.extend_from_slice(&["--out", o]);
        assert_bad_input(&uru3(&args), &want);
        assert!(!out.exists(), "{args:?}");
    }
    // A folder that is not uru3's is never replaced.
    std::fs::create_dir(&out).unwrap();
    write(&out, "mine.txt", "keep");
    assert_bad_input(
        &uru3(&["prototype", "--design", d, "--n", "3", "--out", o]),
        "not a uru3 prototype folder",
    );
    assert_eq!(
        std::fs::read_to_string(out.join("mine.txt")).unwrap(),
        "keep"
    );
}

/// A prototype of the saved design in `dir/p`: `n` poses, seed 5, `outliers` gross errors.
fn prototype(dir: &Path, n: usize, outliers: usize) -> (PathBuf, PathBuf) {
    let design = saved_design(dir);
    let out = dir.join("p");
    run_ok(&[
        "prototype",
        "--design",
        design.to_str().unwrap(),
        "--n",
        &n.to_string(),
        "--seed",
        "5",
        "--outliers",
        &outliers.to_string(),
        "--out",
        out.to_str().unwrap(),
    ]);
    (design, out)
}

/// `uru3 calibrate` of the prototype in `p` with its truth, the flags `extra`, into `out`.
fn calibrate(design: &Path, p: &Path, extra: &[&str], out: &Path) {
    let (m, t) = (p.join("measurements.csv"), p.join("truth.toml"));
    let mut args = vec![
        "calibrate",
        "--design",
        design.to_str().unwrap(),
        "--measurements",
        m.to_str().unwrap(),
        "--truth",
        t.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    args.extend_from_slice(&["--out", out.to_str().unwrap()]);
    run_ok(&args);
}

fn json_file(p: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap()
}

/// The round trip: a calibration of a prototype's measurements finds its true errors. Each
/// identified combination's true value is recomputed here from truth.toml and the
/// combination's terms (not taken from the summary); every estimate is within 4 standard
/// errors of it and at least 90 % within 3 (Gaussian noise: 99.7 %); the rows with a gross
/// error are the prototype's; the held-out rows fit better after than before; the calibrated
/// design file loads with the identified errors as its [calibration].
#[test]
fn calibration_recovers_the_prototype() {
    let tmp = tempfile::tempdir().unwrap();
    let (design, p) = prototype(tmp.path(), 40, 2);
    let out = tmp.path().join("c");
    let truth_path = p.join("truth.toml");
    calibrate(
        &design,
        &p,
        &[
            "--markers",
            p.join("markers.csv").to_str().unwrap(),
            "--held-out",
            "6",
        ],
        &out,
    );
    let truth = DesignFile::load(&truth_path).unwrap().calibration.unwrap();
    let s = json_file(&out.join("summary.json"));
    let identified = s["identified"].as_array().unwrap();
    assert!(!identified.is_empty());
    let mut within3 = 0;
    for i in identified {
        let value: f64 = i["combination"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| {
                let j = uru3::calibration::geometry::GeometryErrors::index_of(
                    t["parameter"].as_str().unwrap(),
                )
                .unwrap();
                t["coefficient"].as_f64().unwrap() * truth.values[j]
            })
            .sum();
        let z = (i["estimate"].as_f64().unwrap() - value) / i["standard_error"].as_f64().unwrap();
        assert!(z.abs() < 4.0, "{}: {z}", i["name"]);
        within3 += usize::from(z.abs() <= 3.0);
    }
    assert!(within3 as f64 >= 0.9 * identified.len() as f64);
    let proto = json_file(&p.join("summary.json"));
    let lines: Vec<u64> = s["outliers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|o| o["line"].as_u64().unwrap())
        .collect();
    let held: Vec<u64> = s["held_out"]["per_row"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["line"].as_u64().unwrap())
        .collect();
    let want: Vec<u64> = proto["outlier_lines"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .filter(|l| !held.contains(l))
        .collect();
    assert_eq!(lines, want);
    let h = &s["held_out"];
    assert_eq!(h["rows"], 6);
    assert!(
        h["rms_orientation_after"].as_f64().unwrap()
            < h["rms_orientation_before"].as_f64().unwrap()
    );
    let calibrated = DesignFile::load(&out.join("design.toml")).unwrap();
    assert!(calibrated.calibration.is_some());
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("<svg") && !html.contains("NaN"));
}

/// The same calibration twice gives the same bytes, in every file.
#[test]
fn calibration_is_reproducible() {
    let tmp = tempfile::tempdir().unwrap();
    let (design, p) = prototype(tmp.path(), 24, 0);
    let run = |name: &str| {
        let out = tmp.path().join(name);
        calibrate(&design, &p, &[], &out);
        files(&out)
    };
    assert_eq!(run("a"), run("b"));
}

/// Bad calibration input: each refused with status 2 and one line naming the file (and line,
/// column) or flag, before any output folder appears.
#[test]
fn bad_calibration_input_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let (design, p) = prototype(tmp.path(), 10, 0);
    let d = design.to_str().unwrap();
    let m = p.join("measurements.csv");
    let m = m.to_str().unwrap();
    let plain = write(tmp.path(), "plain.toml", REFERENCE);
    let other = write(
        tmp.path(),
        "other.toml",
        &REFERENCE.replace("rb = 0.8", "rb = 0.7"),
    );
    let two = write(
        tmp.path(),
        "two.csv",
        "marker,x,y,z\n1,0.1,0.2,0.3\n2,0.3,0.1,0.2\n",
    );
    let mut text = std::fs::read_to_string(m).unwrap();
    text.push_str("0.1,0.2,x,1,0,0,0,,,,,,,,,\n");
    let bad_row = write(tmp.path(), "bad.csv", &text);
    let out = tmp.path().join("c");
    let o = out.to_str().unwrap();
    let cases: Vec<(Vec<&str>, String)> = vec![
        (
            vec!["--measurements", "/nonexistent/m.csv"],
            "cannot read".into(),
        ),
        (
            vec!["--measurements", bad_row.to_str().unwrap()],
            format!("{}:12: column theta3", bad_row.display()),
        ),
        (
            vec!["--measurements", m, "--markers", two.to_str().unwrap()],
            "2 marker(s), but".into(),
        ),
        (
            vec!["--measurements", m, "--truth", other.to_str().unwrap()],
            "[mechanism] differs".into(),
        ),
        (
            vec!["--measurements", m, "--truth", plain.to_str().unwrap()],
            "no [calibration] section".into(),
        ),
        (
            vec!["--measurements", m, "--held-out", "1.5"],
            "--held-out".into(),
        ),
        (
            vec!["--measurements", m, "--held-out", "10"],
            "--held-out".into(),
        ),
        (
            vec!["--measurements", m, "--held-out", "-1"],
            "--held-out".into(),
        ),
        (
            vec!["--measurements", m, "--sigma-orientation", "-1"],
            "--sigma-orientation".into(),
        ),
        (
            vec!["--measurements", m, "--sigma-marker", "nan"],
            "--sigma-marker".into(),
        ),
    ];
    for (mut args, want) in cases {
        args.splice(0..0, ["calibrate", "--design", d]);
        args.extend_from_slice(&["--out", o]);
        assert_bad_input(&uru3(&args), &want);
        assert!(!out.exists(), "{args:?}");
    }
    std::fs::create_dir(&out).unwrap();
    write(&out, "mine.txt", "keep");
    assert_bad_input(
        &uru3(&["calibrate", "--design", d, "--measurements", m, "--out", o]),
        "not a uru3 calibration folder",
    );
}

/// `uru3 calibrate plan`: the planned poses file reads back as poses of the design's
/// workspace, its worst standard error is below the random baseline's (summary), the same
/// command gives the same bytes, and bad flags exit 2 with one line.
#[test]
fn plan_writes_poses_better_than_random() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let out = dir.join("p");
    let design = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/optimum.toml");
    let run = |out: &std::path::Path, extra: &[&str]| {
        let mut args = vec![
            "calibrate",
            "plan",
            "--design",
            design,
            "--n",
            "30",
            "--out",
        ];
        args.push(out.to_str().unwrap());
        args.extend_from_slice(extra);
        std::process::Command::new(env!("CARGO_BIN_EXE_uru3"))
            .args(&args)
            .output()
            .unwrap()
    };
    let o = run(&out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let poses = std::fs::read_to_string(out.join("poses.csv")).unwrap();
    let lines: Vec<&str> = poses.lines().collect();
    assert_eq!(lines[0], "xi_z,xi_x,phi");
    assert_eq!(lines.len(), 31);
    for l in &lines[1..] {
        let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
        assert!(v[1] > 0.0 && v[1] <= 1.23 + 1e-12, "{l}");
    }
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let w = |k: &str| s[k]["worst_standard_error"].as_f64().unwrap();
    assert!(w("planned") < w("random"), "{s}");
    let again = dir.join("q");
    assert!(run(&again, &[]).status.success());
    assert_eq!(
        std::fs::read(out.join("poses.csv")).unwrap(),
        std::fs::read(again.join("poses.csv")).unwrap()
    );
    for bad in [
        ["--n", "0"],
        ["--markers", "x"],
        ["--sigma-orientation", "0"],
        ["--seed", "-1"],
    ] {
        let o = run(&dir.join("bad"), &bad);
        assert_eq!(o.status.code(), Some(2), "{bad:?}");
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(e.trim_end().lines().count(), 1, "{e}");
        assert!(!dir.join("bad").exists());
    }
}

/// Markers only (no orientation): each row is placed on the one nominal assembly of its
/// readings in the design's working mode and workspace, and the calibration recovers the
/// truth (every identified combination within 4σ of the value recomputed from truth.toml).
#[test]
fn markers_only_measurements_are_calibrated() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let design = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/optimum.toml");
    let bin = env!("CARGO_BIN_EXE_uru3");
    let p = dir.join("p");
    let o = std::process::Command::new(bin)
        .args([
            "prototype",
            "--design",
            design,
            "--n",
            "60",
            "--no-orientation",
            "--out",
        ])
        .arg(&p)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let c = dir.join("c");
    let o = std::process::Command::new(bin)
        .args(["calibrate", "--design", design, "--measurements"])
        .arg(p.join("measurements.csv"))
        .arg("--markers")
        .arg(p.join("markers.csv"))
        .arg("--truth")
        .arg(p.join("truth.toml"))
        .arg("--out")
        .arg(&c)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_slice(&std::fs::read(c.join("summary.json")).unwrap()).unwrap();
    let largest = s["truth"]["largest_error_in_standard_errors"]
        .as_f64()
        .unwrap();
    assert!(largest < 4.0, "{largest}");
    // No held-out row has an orientation: compensation is not checked, and the summary says so
    // by name (no block of zeros).
    assert!(
        s["truth"]["held_out"].is_null(),
        "{}",
        s["truth"]["held_out"]
    );
    assert!(s["truth"]["compensation_not_checked"]
        .as_str()
        .is_some_and(|r| r.contains("orientation")));
    assert!(String::from_utf8_lossy(&o.stdout).contains("compensation not checked"));
    let html = std::fs::read_to_string(c.join("report.html")).unwrap();
    assert!(html.contains("Compensation not checked") && !html.contains("Compensated at 0"));
}
