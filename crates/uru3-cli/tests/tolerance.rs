//! `uru3 tolerance` end to end: the JSON keys and their values against the CONVENTIONS §6 reference,
//! reproducibility (also across thread counts), `--grid` over a saved design, poses reported by
//! name, and bad input (exit 2, one line naming the field).

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const REFERENCE: &str = "[mechanism]\nrp = 1.0\nrb = 0.8\npsi = 0.9599310885968813\nzeta = 0.1\nl2 = 1.2\nl3 = 1.3\nelbow = [1, 1, 1]\n\n[tolerance]\nangle = 1e-4\n";

/// The reference design with a saved workspace and a constant torsion field.
const SAVED: &str = "\n[workspace]\nxi_x_max = 0.6\n\n[field]\nkind = \"torsion\"\norder = 0\nknots = [0.0, 0.6]\ncoefficients = [[1.2], [1.2]]\n";

fn uru3_env(args: &[&str], threads: Option<&str>) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_uru3"));
    c.args(args);
    if let Some(t) = threads {
        c.env("RAYON_NUM_THREADS", t);
    }
    c.output().expect("run uru3")
}

fn uru3(args: &[&str]) -> Output {
    uru3_env(args, None)
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn stdout(o: &Output) -> String {
    assert_eq!(
        o.status.code(),
        Some(0),
        "stderr: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout.clone()).unwrap()
}

fn assert_bad_input(o: &Output, want: &str) {
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "stderr: {e}");
    assert_eq!(e.trim_end().lines().count(), 1, "not one line: {e}");
    assert!(!e.contains("panicked"), "{e}");
    assert!(e.contains(want), "expected '{want}' in: {e}");
}

const KEYS: [&str; 10] = [
    "linear_worst_case",
    "mc_max",
    "mc_p99",
    "mc_p95",
    "mc_mean",
    "mc_rms",
    "exact_over_linear",
    "budget",
    "paper_index",
    "pose",
];

#[test]
fn pose_json_has_every_key_and_the_reference_index() {
    let dir = tempfile::tempdir().unwrap();
    let d = write(dir.path(), "d.toml", REFERENCE);
    let o = uru3(&[
        "tolerance",
        "--design",
        d.to_str().unwrap(),
        "--pose",
        "0.3,0.5,0.9",
        "--samples",
        "400",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    for k in KEYS {
        assert!(!v[k].is_null(), "{k} missing in {v}");
    }
    assert_eq!(v["status"], "ok");
    // CONVENTIONS §6: the paper's index at this pose.
    let paper = v["paper_index"].as_f64().unwrap();
    assert!((paper - 10.1660735361).abs() < 1e-9, "{paper}");
    let lin = v["linear_worst_case"].as_f64().unwrap();
    assert!(lin > paper);
    let get = |k: &str| v[k].as_f64().unwrap();
    assert!(get("mc_max") <= 1.01 * lin);
    assert!(get("mc_p95") <= get("mc_p99") && get("mc_p99") <= get("mc_max"));
    assert!((get("exact_over_linear") - 1.0).abs() < 0.01);
    let budget = v["budget"].as_array().unwrap();
    assert_eq!(budget.len(), 69);
    let effects: Vec<f64> = budget
        .iter()
        .map(|b| {
            assert!(b["parameter"].as_str().unwrap().starts_with("limb"));
            b["effect"].as_f64().unwrap()
        })
        .collect();
    assert!(effects.windows(2).all(|w| w[0] >= w[1]));
    assert_eq!(v["mc_samples"], 400);
    assert_eq!(v["distribution"], "uniform");
    assert_eq!(v["seed"], 1);
}

#[test]
fn same_command_same_digits_on_one_and_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let d = write(dir.path(), "d.toml", REFERENCE);
    let args = [
        "tolerance",
        "--design",
        d.to_str().unwrap(),
        "--pose",
        "2.0,1.1,-0.4",
        "--samples",
        "600",
        "--distribution",
        "normal",
        "--seed",
        "5",
        "--json",
    ];
    let one = stdout(&uru3_env(&args, Some("1")));
    let two = stdout(&uru3_env(&args, Some("2")));
    assert_eq!(one, two);
    let v: serde_json::Value = serde_json::from_str(&one).unwrap();
    assert_eq!(v["distribution"], "normal");
    // Another seed, other samples.
    let mut other = args;
    other[10] = "6";
    assert_ne!(stdout(&uru3(&other)), one);
}

#[test]
fn singular_pose_is_named_and_table_prints() {
    let dir = tempfile::tempdir().unwrap();
    let d = write(dir.path(), "d.toml", REFERENCE);
    let o = uru3(&[
        "tolerance",
        "--design",
        d.to_str().unwrap(),
        "--pose",
        "0,0,0",
        "--json",
    ]);
    let text = stdout(&o);
    assert!(!text.contains("NaN") && !text.contains("inf"), "{text}");
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["status"], "singular");
    assert!(v["linear_worst_case"].is_null() && v["mc_max"].is_null());
    assert!(v["reason"].as_str().unwrap().contains("det Q"));
    let table = stdout(&uru3(&[
        "tolerance",
        "--design",
        d.to_str().unwrap(),
        "--pose",
        "0.3,0.5,0.9",
        "--samples",
        "100",
    ]));
    assert!(table.contains("paper index (4 sources, first order)            10.166074"));
    assert!(table.contains("budget"), "{table}");
    assert_eq!(table.matches("  limb").count(), 69, "{table}");
}

#[test]
fn grid_over_a_saved_design_uses_the_eval_grid_poses() {
    let dir = tempfile::tempdir().unwrap();
    let d = write(dir.path(), "d.toml", &(REFERENCE.to_string() + SAVED));
    let path = d.to_str().unwrap();
    let o = uru3(&[
        "tolerance",
        "--design",
        path,
        "--grid",
        "2x3",
        "--samples",
        "50",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), 6);
    // The same poses, in the same order, as eval --grid.
    let csv_text = stdout(&uru3(&["eval", "--design", path, "--grid", "2x3"]));
    let mut r = csv::Reader::from_reader(csv_text.as_bytes());
    for (row, rec) in rows.iter().zip(r.records()) {
        let rec = rec.unwrap();
        for (k, c) in ["xi_z", "xi_x", "phi"].iter().zip(0..3) {
            let want: f64 = rec[c].parse().unwrap();
            assert_eq!(row["pose"][k].as_f64().unwrap(), want);
        }
        if row["status"] == "ok" {
            let want: f64 = rec[4].parse().unwrap();
            assert!((row["paper_index"].as_f64().unwrap() - want).abs() < 1e-9 * want);
        }
    }
    // The table has a row per pose.
    let table = stdout(&uru3(&[
        "tolerance",
        "--design",
        path,
        "--grid",
        "2x3",
        "--samples",
        "20",
    ]));
    assert_eq!(table.lines().count(), 2 + 6, "{table}");
    // Without a saved field --grid is bad input.
    let plain = write(dir.path(), "plain.toml", REFERENCE);
    let o = uru3(&[
        "tolerance",
        "--design",
        plain.to_str().unwrap(),
        "--grid",
        "2x3",
    ]);
    assert_bad_input(&o, "--grid needs the design's [workspace] and [field]");
}

#[test]
fn bad_input_exits_2_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let d = write(dir.path(), "d.toml", REFERENCE);
    let path = d.to_str().unwrap();
    let run = |extra: &[&str]| {
        let mut a = vec!["tolerance", "--design", path];
        a.extend_from_slice(extra);
        uru3(&a)
    };
    assert_bad_input(&run(&["--pose", "0.3,0.5"]), "--pose");
    assert_bad_input(&run(&["--pose", "0.3,abc,0.9"]), "--pose: xi_x");
    assert_bad_input(
        &run(&["--pose", "0.3,0.5,0.9", "--samples", "abc"]),
        "--samples",
    );
    assert_bad_input(
        &run(&["--pose", "0.3,0.5,0.9", "--samples", "0"]),
        "--samples",
    );
    assert_bad_input(
        &run(&["--pose", "0.3,0.5,0.9", "--samples", "-5"]),
        "--samples",
    );
    assert_bad_input(
        &run(&["--pose", "0.3,0.5,0.9", "--distribution", "foo"]),
        "--distribution: expected uniform or normal, got 'foo'",
    );
    assert_bad_input(&run(&["--pose", "0.3,0.5,0.9", "--seed", "x"]), "--seed");
    assert_bad_input(&run(&["--grid", "1x3"]), "--grid");
    // A grid and sample count whose product is a run of days is refused at once (no
    // input makes a command run without end); 181×720 poses × 10⁶ samples.
    let optimum = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/optimum.toml");
    let t0 = std::time::Instant::now();
    assert_bad_input(
        &uru3(&[
            "tolerance",
            "--design",
            optimum,
            "--grid",
            "181x720",
            "--samples",
            "1000000",
        ]),
        "130320 poses × 1000000 samples = 1.303e11 re-closures, more than the 1e9 of one run",
    );
    assert!(t0.elapsed().as_secs() < 30);
    let neg = write(
        dir.path(),
        "neg.toml",
        &REFERENCE.replace("angle = 1e-4\n", "angle = 1e-4\nplacement_height = -2e-4\n"),
    );
    let o = uru3(&[
        "tolerance",
        "--design",
        neg.to_str().unwrap(),
        "--pose",
        "0.3,0.5,0.9",
    ]);
    assert_bad_input(
        &o,
        "neg.toml:12: tolerance.placement_height: placement_height = -0.0002 must be a finite number >= 0",
    );
}

#[test]
fn grid_over_a_surface_field_uses_the_field_poses() {
    let dir = tempfile::tempdir().unwrap();
    let design = common::surface_design();
    let d = write(dir.path(), "s.toml", &design.to_toml());
    let o = uru3(&[
        "tolerance",
        "--design",
        d.to_str().unwrap(),
        "--grid",
        "3x4",
        "--samples",
        "20",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), 12);
    let field = design.field.as_ref().unwrap();
    for (k, row) in rows.iter().enumerate() {
        let pose = field.pose(
            0.6 * (k / 4) as f64 / 2.0,
            std::f64::consts::TAU * (k % 4) as f64 / 4.0,
        );
        assert_eq!(row["pose"]["xi_z"].as_f64(), Some(pose.xi_z));
        assert_eq!(row["pose"]["xi_x"].as_f64(), Some(pose.xi_x));
        assert_eq!(row["pose"]["phi"].as_f64(), Some(pose.phi));
        assert_eq!(row["status"], "ok");
    }
}
