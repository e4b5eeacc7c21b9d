//! The `uru3` binary end to end: reference rows through `eval`, batch CSV, and the messages and
//! exit statuses for bad input.

mod common;

use common::{assert_bad_input, stderr, uru3, write, REFERENCE};
use std::io::Write;
use std::path::Path;
use std::process::{Command, Output, Stdio};

/// `uru3 eval --poses` on `text` saved as `dir/name`, with the reference design.
fn eval_poses(dir: &Path, name: &str, text: &str) -> Output {
    let d = write(dir, "d.toml", REFERENCE);
    let p = write(dir, name, text);
    uru3(&[
        "eval",
        "--design",
        d.to_str().unwrap(),
        "--poses",
        p.to_str().unwrap(),
    ])
}

#[test]
fn reference_rows_through_eval_json() {
    let dir = tempfile::tempdir().unwrap();
    let plus = write(dir.path(), "plus.toml", REFERENCE);
    let minus = write(
        dir.path(),
        "minus.toml",
        &REFERENCE.replace("[1, 1, 1]", "[-1, -1, -1]"),
    );
    let rows = [
        (
            &plus,
            "0.3,0.5,0.9",
            10.1660735361,
            -0.876999862118,
            -0.576694030315,
        ),
        (
            &minus,
            "2.0,1.1,-0.4",
            15.0130316873,
            -0.433450901279,
            -0.569399226761,
        ),
        (
            &plus,
            "4.5,0.05,1.2",
            13.4118506961,
            0.784600705257,
            -0.307131997878,
        ),
    ];
    for (design, pose, index, det_q, det_m) in rows {
        let o = uru3(&[
            "eval",
            "--design",
            design.to_str().unwrap(),
            "--pose",
            pose,
            "--json",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["status"], "ok");
        assert!((v["error_index"].as_f64().unwrap() - index).abs() < 1e-9);
        assert!((v["det_q"].as_f64().unwrap() - det_q).abs() < 1e-9);
        assert!((v["det_m"].as_f64().unwrap() - det_m).abs() < 1e-9);
        let det_jx = v["det_jx"].as_f64().unwrap();
        assert!((det_jx - det_q * det_m).abs() < 1e-9);
        assert_eq!(v["per_source"].as_array().unwrap().len(), 4);
        assert_eq!(v["limbs"].as_array().unwrap().len(), 3);
        let s = v["sensitivities"].as_array().unwrap();
        assert_eq!(s.len(), 4);
        assert_eq!(s[0]["s"].as_array().unwrap().len(), 6);
        // Per-source shares never exceed the total, and the total is at most their sum.
        let per: Vec<f64> = v["per_source"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert!(per.iter().all(|p| *p <= index + 1e-9));
        assert!(per.iter().sum::<f64>() >= index - 1e-9);
    }
    // The table names the index too.
    let o = uru3(&[
        "eval",
        "--design",
        plus.to_str().unwrap(),
        "--pose",
        "0.3,0.5,0.9",
    ]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("10.1660735361"));
}

#[test]
fn singular_pose_is_named_never_nan() {
    let dir = tempfile::tempdir().unwrap();
    let d = write(dir.path(), "d.toml", REFERENCE);
    let o = uru3(&[
        "eval",
        "--design",
        d.to_str().unwrap(),
        "--pose",
        "0,0,0",
        "--json",
    ]);
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(!text.contains("NaN") && !text.contains("inf"), "{text}");
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["status"], "singular");
    assert!(v["error_index"].is_null());
    // Out of reach: a design with short links.
    let short = write(
        dir.path(),
        "short.toml",
        &REFERENCE
            .replace("l2 = 1.2", "l2 = 0.1")
            .replace("l3 = 1.3", "l3 = 0.1"),
    );
    let o = uru3(&[
        "eval",
        "--design",
        short.to_str().unwrap(),
        "--pose",
        "0.3,0.5,0.9",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["status"], "unreachable");
    assert!(v["reason"].as_str().unwrap().contains("limb 1"));
}

#[test]
fn batch_csv_keeps_order_and_empties_failed_rows() {
    let dir = tempfile::tempdir().unwrap();
    let d = write(dir.path(), "d.toml", REFERENCE);
    let poses = write(
        dir.path(),
        "p.csv",
        "xi_z,xi_x,phi\n0.3,0.5,0.9\n0,0,0\n4.5,0.05,1.2\n",
    );
    let o = uru3(&[
        "eval",
        "--design",
        d.to_str().unwrap(),
        "--poses",
        poses.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut r = csv::Reader::from_reader(o.stdout.as_slice());
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    for col in [
        "xi_z",
        "xi_x",
        "phi",
        "status",
        "error_index",
        "det_q",
        "det_m",
        "e1",
        "e2",
        "e3",
        "e4",
    ] {
        assert!(header.iter().any(|h| h == col), "missing column {col}");
    }
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
    assert_eq!(rows.len(), 3);
    assert_eq!(&rows[0][col("status")], "ok");
    let idx: f64 = rows[0][col("error_index")].parse().unwrap();
    assert!((idx - 10.1660735361).abs() < 1e-9);
    assert_eq!(&rows[1][col("status")], "singular");
    for c in ["error_index", "det_q", "det_m", "e1", "e2", "e3", "e4"] {
        assert_eq!(&rows[1][col(c)], "", "column {c} of a failed row");
    }
    let idx: f64 = rows[2][col("error_index")].parse().unwrap();
    assert!((idx - 13.4118506961).abs() < 1e-9);
    let e_sum: f64 = ["e1", "e2", "e3", "e4"]
        .iter()
        .map(|c| rows[2][col(c)].parse::<f64>().unwrap())
        .sum();
    assert!(e_sum >= idx);
}

#[test]
fn bad_design_files() {
    let dir = tempfile::tempdir().unwrap();
    let run = |text: &str| {
        let d = write(dir.path(), "bad.toml", text);
        uru3(&[
            "eval",
            "--design",
            d.to_str().unwrap(),
            "--pose",
            "0.3,0.5,0.9",
        ])
    };
    assert_bad_input(
        &run(&REFERENCE.replace("psi = 0.9599310885968813", "psi = 1.7")),
        "bad.toml:4: mechanism.psi: psi = 1.7 is out of range",
    );
    assert_bad_input(
        &run(&REFERENCE.replace("rb = 0.8", "rb = -0.8")),
        "bad.toml:3: mechanism.rb",
    );
    assert_bad_input(
        &run(&REFERENCE.replace("l2 = 1.2", "l2 = \"long\"")),
        "bad.toml:6: mechanism.l2",
    );
    assert_bad_input(
        &run(&REFERENCE.replace("zeta = 0.1", "zeta = inf")),
        "mechanism.zeta: zeta = inf is not a finite number",
    );
    assert_bad_input(
        &run(&REFERENCE.replace("[1, 1, 1]", "[1, 2, 1]")),
        "bad.toml:8: mechanism.elbow",
    );
    assert_bad_input(
        &run(&REFERENCE.replace("angle = 1e-4", "angle = 0")),
        "bad.toml:11: tolerance.angle",
    );
    assert_bad_input(
        &run(&REFERENCE.replace("l3 = 1.3", "l3 = 1.3\nradius = 2")),
        "bad.toml:8",
    );
    assert_bad_input(&run("[mechanism]\nrp = 1.0\nrb = \n"), "bad.toml:3");
    assert_bad_input(&run(""), "mechanism");
    let o = uru3(&[
        "eval",
        "--design",
        dir.path().join("none.toml").to_str().unwrap(),
        "--pose",
        "0,0.5,1",
    ]);
    assert_bad_input(&o, "none.toml: cannot read the design file");
}

#[test]
fn bad_poses() {
    let dir = tempfile::tempdir().unwrap();
    let d = write(dir.path(), "d.toml", REFERENCE);
    let ds = d.to_str().unwrap();
    let batch = |text: &str| eval_poses(dir.path(), "p.csv", text);
    assert_bad_input(
        &batch("xi_z,xi_x,phi\n0.3,0.5,0.9\n0.1,abc,0\n"),
        "p.csv:3: xi_x: 'abc' is not a number",
    );
    assert_bad_input(
        &batch("xi_z,xi_x,phi\n0.3,NaN,0.9\n"),
        "p.csv:2: xi_x: NaN is not a finite number",
    );
    assert_bad_input(&batch("xi_z,xi_x,phi\n0.3,0.5\n"), "p.csv:2");
    assert_bad_input(
        &batch("xi_z,tilt,phi\n0.3,0.5,0.9\n"),
        "p.csv:1: header: column 'xi_x' is missing",
    );
    assert_bad_input(&batch("xi_z,xi_x,phi\n0.3,,0.9\n"), "p.csv:2: xi_x");
    let o = uru3(&[
        "eval",
        "--design",
        ds,
        "--poses",
        dir.path().join("none.csv").to_str().unwrap(),
    ]);
    assert_bad_input(&o, "none.csv: cannot read the pose file");
    assert_bad_input(
        &uru3(&["eval", "--design", ds, "--pose", "0.3,0.5"]),
        "--pose",
    );
    assert_bad_input(
        &uru3(&["eval", "--design", ds, "--pose", "0.3,x,1"]),
        "--pose: xi_x: 'x' is not a number",
    );
    // Negative values are numbers, not flags.
    assert!(uru3(&["eval", "--design", ds, "--pose", "-1.0,0.5,-0.2"])
        .status
        .success());
    // Usage errors (clap) also exit with 2.
    assert_eq!(uru3(&["eval", "--design", ds]).status.code(), Some(2));
}

#[test]
fn bench_checksum_equals_eval_sum() {
    let dir = tempfile::tempdir().unwrap();
    let d = write(dir.path(), "d.toml", REFERENCE);
    let mut text = String::from("xi_z,xi_x,phi\n");
    for i in 0..500 {
        let f = i as f64;
        text.push_str(&format!(
            "{},{},{}\n",
            (f * 0.618) % std::f64::consts::TAU,
            (f * 0.377) % 1.3,
            (f * 0.911) % std::f64::consts::TAU - std::f64::consts::PI
        ));
    }
    let p = write(dir.path(), "p.csv", &text);
    let o = uru3(&[
        "eval",
        "--design",
        d.to_str().unwrap(),
        "--poses",
        p.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let mut r = csv::Reader::from_reader(o.stdout.as_slice());
    let h = r.headers().unwrap().clone();
    let (st, ix) = (
        h.iter().position(|x| x == "status").unwrap(),
        h.iter().position(|x| x == "error_index").unwrap(),
    );
    let mut sum = 0.0;
    let mut ok = 0;
    for rec in r.records() {
        let rec = rec.unwrap();
        if &rec[st] == "ok" {
            sum += rec[ix].parse::<f64>().unwrap();
            ok += 1;
        }
    }
    assert!(ok > 100, "too few regular poses to mean anything: {ok}");
    for threads in ["1", "2"] {
        let v = bench_json(&d, &p, &["--repeat", "3", "--threads", threads], None);
        assert_eq!(v["poses"], 500);
        assert_eq!(v["ok"], ok);
        let c = v["checksum"].as_f64().unwrap();
        assert!(
            (c - sum).abs() <= 1e-9 * sum,
            "bench checksum {c} vs eval sum {sum}"
        );
        assert!(v["poses_per_second"].as_f64().unwrap() > 0.0);
        assert_bench_statistics(&v, 3);
    }
    // The vector path in use is named, and URU3_SIMD narrows it; every path, the same checksum.
    let widest = bench_json(&d, &p, &[], None);
    assert_bench_statistics(&widest, 1);
    let simd = widest["simd"].as_str().unwrap().to_string();
    assert!(
        ["avx512", "avx2", "baseline"].contains(&simd.as_str()),
        "{simd}"
    );
    let avx2 = if simd == "baseline" {
        "baseline"
    } else {
        "avx2"
    };
    for (narrow, want) in [("baseline", "baseline"), ("avx2", avx2)] {
        let v = bench_json(&d, &p, &["--repeat", "2"], Some(narrow));
        assert_eq!(v["simd"], want, "URU3_SIMD={narrow}");
        assert_eq!(v["checksum"], widest["checksum"], "URU3_SIMD={narrow}");
        assert_bench_statistics(&v, 2);
    }
    assert_eq!(
        bench(&d, &p, &["--threads", "0"], None).status.code(),
        Some(2)
    );
}

/// `uru3 bench --design D --poses P EXTRA...`, with `URU3_SIMD` set to `simd` if given.
fn bench(d: &Path, p: &Path, extra: &[&str], simd: Option<&str>) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_uru3"));
    c.arg("bench")
        .arg("--design")
        .arg(d)
        .arg("--poses")
        .arg(p)
        .args(extra);
    if let Some(simd) = simd {
        c.env("URU3_SIMD", simd);
    }
    c.output().expect("run uru3")
}

/// [`bench`], which must succeed, its JSON.
fn bench_json(d: &Path, p: &Path, extra: &[&str], simd: Option<&str>) -> serde_json::Value {
    let o = bench(d, p, extra, simd);
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_slice(&o.stdout).unwrap()
}

/// `uru3 bench`'s per-evaluation statistics: present, positive, best ≤ median ≤ max and
/// best ≤ mean ≤ max, the total `seconds` = `repeat` × the mean, the rates their inverses.
fn assert_bench_statistics(v: &serde_json::Value, repeat: u64) {
    let f = |k: &str| {
        v[k].as_f64()
            .unwrap_or_else(|| panic!("{k} missing or not a number: {v}"))
    };
    assert_eq!(v["repeat"].as_u64(), Some(repeat));
    let (best, median, mean, max) = (
        f("best_seconds"),
        f("median_seconds"),
        f("mean_seconds"),
        f("max_seconds"),
    );
    assert!(best > 0.0 && best <= median && median <= max, "{v}");
    assert!(best <= mean && mean <= max, "{v}");
    let (n, total) = (f("poses"), f("seconds"));
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs();
    assert!(close(total, repeat as f64 * mean), "{v}");
    assert!(
        close(f("poses_per_second"), n * repeat as f64 / total),
        "{v}"
    );
    assert!(close(f("best_poses_per_second"), n / best), "{v}");
    assert!(close(f("median_poses_per_second"), n / median), "{v}");
    if repeat == 1 {
        assert!(best == median && median == max && close(total, best), "{v}");
    }
}

/// `--poses` with a file of several reading blocks (the binary's own block size): the first
/// bad line is the one reported although a later block has another, the rows before it come out
/// in order, and nothing after it.
#[test]
fn batch_reports_the_first_bad_line_of_a_large_file() {
    let dir = tempfile::tempdir().unwrap();
    let mut text = String::from("xi_z,xi_x,phi\n");
    for i in 0..100_000 {
        match i {
            30_000 => text.push_str("0.5,0.25,oops\n"),
            80_000 => text.push_str("0.5,0.25\n"),
            _ => text.push_str(&format!("{},0.5,0.25\n", i as f64 * 1e-5)),
        }
    }
    assert!(
        text.len() > 6 * uru3_answers::io::pose_csv::BLOCK_BYTES,
        "the file spans several blocks"
    );
    let o = eval_poses(dir.path(), "big.csv", &text);
    assert_bad_input(&o, "big.csv:30002: phi: 'oops' is not a number");
    let out = String::from_utf8(o.stdout).unwrap();
    let rows: Vec<&str> = out.lines().skip(1).collect();
    assert!(rows.len() <= 30_000, "{} rows", rows.len());
    for (i, row) in rows.iter().enumerate() {
        assert!(
            row.starts_with(&format!("{:?},0.5,0.25,", i as f64 * 1e-5)),
            "{row}"
        );
    }
    // Without the first bad line, the second is reported.
    let o = eval_poses(dir.path(), "big.csv", &text.replace("oops", "0.1"));
    assert_bad_input(&o, "big.csv:80002: row has 2 fields, the header has 3");
}

/// CRLF endings, quoted fields, blank lines, spaces and reordered or extra columns give the
/// rows of the plain file; bad lines after CRLF endings and blank lines are named by their own
/// line; a header alone (with or without a line break) gives the header alone.
#[test]
fn batch_crlf_quotes_and_header_only() {
    let dir = tempfile::tempdir().unwrap();
    let run = |name: &str, text: &str| eval_poses(dir.path(), name, text);
    let plain = run(
        "plain.csv",
        "xi_z,xi_x,phi\n0.3,0.5,0.9\n0,0,0\n4.5,0.05,1.2\n",
    );
    assert!(plain.status.success(), "{}", stderr(&plain));
    for (name, text) in [
        ("crlf.csv", "xi_z,xi_x,phi\r\n0.3,0.5,0.9\r\n0,0,0\r\n4.5,0.05,1.2\r\n"),
        (
            "quoted.csv",
            "\"xi_z\",\"xi_x\",\"phi\"\n\"0.3\",\"0.5\",\"0.9\"\n\"0\",0,\"0\"\n4.5,\"0.05\n\",1.2",
        ),
        (
            "mixed.csv",
            "note, phi ,xi_z,xi_x\r\n\"a, \"\"b\"\"\n\",0.9,0.3,0.5\n\n \t,0 , 0,0\r\n\r\nx, 1.2,4.5,0.05\r",
        ),
    ] {
        let o = run(name, text);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        assert_eq!(
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&plain.stdout),
            "{name}"
        );
    }
    assert_bad_input(
        &run("crlf.csv", "xi_z,xi_x,phi\r\n0.3,0.5,0.9\r\n0.1,abc,0\r\n"),
        "crlf.csv:3: xi_x: 'abc' is not a number",
    );
    assert_bad_input(
        &run("blank.csv", "xi_z,xi_x,phi\n\n0.3,0.5,0.9\n\n\n0.1,0.2,\n"),
        "blank.csv:6: phi: '' is not a number",
    );
    assert_bad_input(
        &run("q.csv", "xi_z,xi_x,phi\n\"0.3\",\"0.5\n\",0.9\n0.1,abc,0\n"),
        "q.csv:4: xi_x: 'abc' is not a number",
    );
    let header =
        "xi_z,xi_x,phi,status,error_index,det_q,det_m,e1,e2,e3,e4,det_jx,min_limb_measure,reason\n";
    for text in ["xi_z,xi_x,phi", "xi_z,xi_x,phi\n", "xi_z,xi_x,phi\r\n\r\n"] {
        let o = run("header.csv", text);
        assert!(o.status.success(), "{text:?}: {}", stderr(&o));
        assert_eq!(String::from_utf8_lossy(&o.stdout), header, "{text:?}");
    }
}

/// `--poses /dev/stdin` reads a pipe (no seeking), as before.
#[test]
fn batch_reads_a_pipe() {
    let dir = tempfile::tempdir().unwrap();
    let d = write(dir.path(), "d.toml", REFERENCE);
    let text = "xi_z,xi_x,phi\n0.3,0.5,0.9\n0,0,0\n4.5,0.05,1.2\n";
    let from_file = eval_poses(dir.path(), "p.csv", text);
    assert!(from_file.status.success(), "{}", stderr(&from_file));
    let mut child = Command::new(env!("CARGO_BIN_EXE_uru3"))
        .args([
            "eval",
            "--design",
            d.to_str().unwrap(),
            "--poses",
            "/dev/stdin",
        ])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run uru3");
    child
        .stdin
        .take()
        .unwrap()
        .write_all(text.as_bytes())
        .unwrap();
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(o.stdout, from_file.stdout);
}

/// `uru3 eval --grid` over a design with a surface field gives, row by row, the grid poses
/// `field.pose(xi_x, xi_z)` and the library's evaluation of each.
#[test]
fn eval_grid_of_a_surface_field_is_the_library_evaluation() {
    use uru3::eval::workspace::{evaluate_pose, PointValue};
    let dir = tempfile::tempdir().unwrap();
    let design = common::surface_design();
    let text = design.to_toml();
    assert!(text.contains("kind = \"surface\""), "{text}");
    let path = write(dir.path(), "surface.toml", &text);
    let o = uru3(&["eval", "--design", path.to_str().unwrap(), "--grid", "5x12"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut r = csv::Reader::from_reader(o.stdout.as_slice());
    let h = r.headers().unwrap().clone();
    let col = |n: &str| h.iter().position(|x| x == n).unwrap();
    let field = design.field.as_ref().unwrap();
    let rows: Vec<csv::StringRecord> = r.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 5 * 12);
    let mut ok = 0;
    for (k, rec) in rows.iter().enumerate() {
        let (i, j) = (k / 12, k % 12);
        let xi_x = 0.6 * i as f64 / 4.0;
        let xi_z = std::f64::consts::TAU * j as f64 / 12.0;
        let pose = field.pose(xi_x, xi_z);
        let get = |n: &str| rec[col(n)].parse::<f64>().unwrap();
        assert_eq!(
            (get("xi_z"), get("xi_x"), get("phi")),
            (pose.xi_z, pose.xi_x, pose.phi)
        );
        // Zero net turn, single-valued at the vertical: sigma = xi_z + phi.
        assert!((pose.xi_z + pose.phi - field.torsion(xi_x, xi_z)).abs() < 1e-14);
        match evaluate_pose(&design.mechanism, &pose) {
            PointValue::Ok(d) => {
                assert_eq!(&rec[col("status")], "ok", "row {k}");
                for (name, want) in [
                    ("error_index", d.index),
                    ("det_q", d.det_q),
                    ("det_m", d.det_m),
                ] {
                    let got = get(name);
                    assert!(
                        (got - want).abs() <= 1e-12 * want.abs().max(1.0),
                        "row {k} {name}: {got} vs {want}"
                    );
                }
                ok += 1;
            }
            other => assert_ne!(&rec[col("status")], "ok", "row {k}: library {other:?}"),
        }
    }
    // The field keeps the reference mechanism regular over this workspace.
    assert_eq!(ok, 60);
    // At the vertical every direction names the same orientation: one torsion.
    let s0: Vec<f64> = rows[..12]
        .iter()
        .map(|rec| {
            rec[col("xi_z")].parse::<f64>().unwrap() + rec[col("phi")].parse::<f64>().unwrap()
        })
        .collect();
    assert!(s0.iter().all(|s| (s - s0[0]).abs() < 1e-14), "{s0:?}");
}

/// `uru3 eval --grid` is `uru3 eval --poses` of its own poses, byte for byte: both go through
/// the batch kernel (and its scalar fallback for the rows it does not write). Grids of the saved
/// design over several sizes, its singular and unreachable rows included when the grid has them.
#[test]
fn eval_grid_is_eval_poses_of_the_same_poses() {
    let dir = tempfile::tempdir().unwrap();
    let design = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/optimum.toml");
    for grid in ["2x3", "7x13", "60x181"] {
        let g = uru3(&["eval", "--design", design, "--grid", grid]);
        assert!(g.status.success(), "{}", stderr(&g));
        let text = String::from_utf8(g.stdout.clone()).unwrap();
        let mut poses = String::from("xi_z,xi_x,phi\n");
        for line in text.lines().skip(1) {
            let cells: Vec<&str> = line.split(',').take(3).collect();
            poses.push_str(&cells.join(","));
            poses.push('\n');
        }
        let path = write(dir.path(), "grid-poses.csv", &poses);
        let p = uru3(&[
            "eval",
            "--design",
            design,
            "--poses",
            path.to_str().unwrap(),
        ]);
        assert!(p.status.success(), "{}", stderr(&p));
        assert!(
            g.stdout == p.stdout,
            "--grid {grid} and --poses of its poses differ"
        );
    }
}
