//! Input files and numbers: unbounded input, non-finite results and the small validation
//! gaps, each through the binary: exit status 2 with one line naming the
//! file, the line and the field or limit, within a time bound; no NaN or infinity under `ok`.

mod common;

use common::{assert_bad_input, stderr, uru3, write, REFERENCE};
use std::path::Path;
use std::time::{Duration, Instant};

/// Run `uru3 args` and check that it took less than `secs`.
fn timed(args: &[&str], secs: u64) -> std::process::Output {
    let t = Instant::now();
    let o = uru3(args);
    assert!(
        t.elapsed() < Duration::from_secs(secs),
        "{args:?} took {:?}",
        t.elapsed()
    );
    o
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Item 4: `/dev/zero` as the design, spec, pose or path file ends at once with the limit.
#[test]
fn dev_zero_is_refused_at_its_limit() {
    let dir = tempfile::tempdir().unwrap();
    let d = write(dir.path(), "d.toml", REFERENCE);
    let zero = "/dev/zero";
    let o = timed(&["eval", "--design", zero, "--pose", "0,0.5,1"], 10);
    assert_bad_input(
        &o,
        "/dev/zero: the design file is larger than 1048576 bytes (1 MiB), the limit of a design file",
    );
    let o = timed(&["design", "--spec", zero, "--out", s(dir.path())], 10);
    assert_bad_input(&o, "/dev/zero: the spec file is larger than 1048576 bytes");
    let o = timed(&["eval", "--design", s(&d), "--poses", zero], 10);
    assert_bad_input(
        &o,
        "/dev/zero:1: the record is longer than 1048576 bytes (1 MiB), the limit of a line",
    );
    let o = timed(
        &["fk", "--design", s(&d), "--path", zero, "--start", "0,0,0"],
        10,
    );
    assert_bad_input(&o, "/dev/zero:1: the record is longer than 1048576 bytes");
}

/// Item 4: one 50 MB line of a pose file is refused in well under a second's work, at the line
/// it starts on (after CRLF endings and a blank line); a quoted record of many short lines
/// is bounded the same way; the rows before it are written.
#[test]
fn a_huge_record_is_refused_at_its_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = write(dir.path(), "d.toml", REFERENCE);
    let mut text = String::from("xi_z,xi_x,phi\r\n0.3,0.5,0.9\r\n\r\n0.1,0.2,0.3\r\n");
    text.push_str(&"1".repeat(50_000_000));
    text.push('\n');
    let p = write(dir.path(), "long.csv", &text);
    let o = timed(&["eval", "--design", s(&d), "--poses", s(&p)], 10);
    assert_bad_input(
        &o,
        "long.csv:5: the record is longer than 1048576 bytes (1 MiB), the limit of a line",
    );
    let rows = String::from_utf8_lossy(&o.stdout).lines().count();
    assert_eq!(rows, 3, "header and the two rows before it");
    let quoted = format!(
        "xi_z,xi_x,phi\n0.3,0.5,0.9\n\n\"{}\",1,2\n",
        "1\n".repeat(3_000_000)
    );
    let p = write(dir.path(), "quoted.csv", &quoted);
    let o = timed(&["eval", "--design", s(&d), "--poses", s(&p)], 10);
    assert_bad_input(&o, "quoted.csv:4: the record is longer than 1048576 bytes");
    // A header that long, too.
    let p = write(dir.path(), "header.csv", &"x".repeat(3_000_000));
    let o = timed(&["eval", "--design", s(&d), "--poses", s(&p)], 10);
    assert_bad_input(&o, "header.csv:1: the record is longer than 1048576 bytes");
    // Just under the limit is read (an ignored column).
    let ok = format!(
        "xi_z,xi_x,phi,note\n0.3,0.5,0.9,{}\n",
        "n".repeat(1_000_000)
    );
    let p = write(dir.path(), "ok.csv", &ok);
    let o = timed(&["eval", "--design", s(&d), "--poses", s(&p)], 10);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

/// Item 5: lengths × 1e300 (or rp = 1e-300) are refused by name instead of giving `ok,NaN`
/// on one path and `unreachable` on the other; the extremes of the valid range evaluate to the
/// same status and numbers on `--poses` and `--pose`, all finite.
#[test]
fn scales_are_bounded_and_paths_agree() {
    let dir = tempfile::tempdir().unwrap();
    let scaled = |k: &str| {
        REFERENCE
            .replace("rp = 1.0", &format!("rp = 1.0{k}"))
            .replace("rb = 0.8", &format!("rb = 0.8{k}"))
            .replace("l2 = 1.2", &format!("l2 = 1.2{k}"))
            .replace("l3 = 1.3", &format!("l3 = 1.3{k}"))
    };
    let poses = write(
        dir.path(),
        "p.csv",
        "xi_z,xi_x,phi\n0.3,0.5,0.9\n2,1.1,-0.4\n0,0,0\n",
    );
    for (k, want) in [
        ("e300", "big.toml:2: mechanism.rp: rp = 1e300 is out of range: it must satisfy 1e-6 <= length <= 1e6"),
        ("e-300", "big.toml:2: mechanism.rp: rp = 1e-300 is out of range"),
    ] {
        let d = write(dir.path(), "big.toml", &scaled(k));
        for args in [["--poses", s(&poses)], ["--pose", "0.3,0.5,0.9"]] {
            let o = uru3(&["eval", "--design", s(&d), args[0], args[1]]);
            assert_bad_input(&o, want);
        }
    }
    for (name, from, to, want) in [
        ("tiny.toml", "rp = 1.0", "rp = 1e-300", "tiny.toml:2: mechanism.rp"),
        ("ratio.toml", "l3 = 1.3", "l3 = 1e-4", "ratio.toml:7: mechanism.l3: l3 = 0.0001 is out of range: it must satisfy 1e-3 <= l3/rp <= 1e3"),
    ] {
        let d = write(dir.path(), name, &REFERENCE.replace(from, to));
        assert_bad_input(&uru3(&["eval", "--design", s(&d), "--pose", "0,0,0"]), want);
    }
    for k in ["e-5", "e5", ""] {
        let d = write(dir.path(), "ok.toml", &scaled(k));
        let o = uru3(&["eval", "--design", s(&d), "--poses", s(&poses)]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let csv = String::from_utf8(o.stdout).unwrap();
        for row in csv.lines().skip(1) {
            assert!(!row.contains("NaN") && !row.contains("inf"), "{row}");
            let f: Vec<&str> = row.split(',').collect();
            let o = uru3(&[
                "eval",
                "--design",
                s(&d),
                "--json",
                "--pose",
                &f[..3].join(","),
            ]);
            let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            assert_eq!(j["status"].as_str().unwrap(), f[3], "{k}: {row}");
            if f[3] == "ok" {
                let index: f64 = f[4].parse().unwrap();
                let one = j["error_index"].as_f64().unwrap();
                assert!((index - one).abs() <= 1e-9 * one, "{k}: {index} vs {one}");
            }
        }
    }
}

/// Item 5: `[tolerance] angle = 1e308` gave NaN statistics; tolerances are bounded to where a
/// first-order model means something.
#[test]
fn tolerances_are_bounded_by_the_first_order_model() {
    let dir = tempfile::tempdir().unwrap();
    for (from, to, want) in [
        ("angle = 1e-4", "angle = 1e308", "t.toml:11: tolerance.angle: angle = 1e308 is out of range: it must satisfy 1e-9 <= angle <= 0.01 (rad), where the first-order error model holds"),
        ("angle = 1e-4", "angle = 5e-324", "t.toml:11: tolerance.angle: angle = 5e-324 is out of range"),
        ("angle = 1e-4", "angle = 1e-4\nlength = 1", "t.toml:12: tolerance.length: length = 1 is out of range: it must satisfy length <= 0.01·rp = 0.01"),
    ] {
        let d = write(dir.path(), "t.toml", &REFERENCE.replace(from, to));
        for cmd in ["eval", "tolerance"] {
            let o = uru3(&[cmd, "--design", s(&d), "--pose", "0.3,0.5,0.9"]);
            assert_bad_input(&o, want);
        }
    }
}

/// Item 5, the other side: at the extremes of the valid ranges (lengths scaled by 1e-5 and 1e5,
/// every tolerance at its largest), `uru3 tolerance` reports finite numbers only (serde_json
/// writes a non-finite number as `null`; the only `null` allowed is the absent `reason`).
#[test]
fn tolerance_is_finite_at_the_extremes_of_the_valid_ranges() {
    let dir = tempfile::tempdir().unwrap();
    for (k, rp) in [("e-5", 1e-5), ("e5", 1e5)] {
        let text = REFERENCE
            .replace("rp = 1.0", &format!("rp = 1.0{k}"))
            .replace("rb = 0.8", &format!("rb = 0.8{k}"))
            .replace("l2 = 1.2", &format!("l2 = 1.2{k}"))
            .replace("l3 = 1.3", &format!("l3 = 1.3{k}"))
            .replace(
                "angle = 1e-4",
                &format!(
                    "angle = 0.01\nlength = {:e}\noffset = {:e}",
                    0.01 * rp,
                    0.01 * rp
                ),
            );
        let d = write(dir.path(), "x.toml", &text);
        let o = uru3(&[
            "tolerance",
            "--design",
            s(&d),
            "--pose",
            "0.3,0.5,0.9",
            "--json",
            "--samples",
            "300",
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["status"], "ok");
        fn nulls(v: &serde_json::Value, at: &str, found: &mut Vec<String>) {
            match v {
                serde_json::Value::Null => found.push(at.to_string()),
                serde_json::Value::Array(a) => {
                    for (i, x) in a.iter().enumerate() {
                        nulls(x, &format!("{at}[{i}]"), found);
                    }
                }
                serde_json::Value::Object(o) => {
                    for (key, x) in o {
                        nulls(x, &format!("{at}.{key}"), found);
                    }
                }
                _ => {}
            }
        }
        let mut found = Vec::new();
        nulls(&v, "", &mut found);
        assert_eq!(found, vec![".reason".to_string()], "rp = {rp}");
    }
}

/// Item 6: a subnormal range value, a fixed zeta beside a free range, and TOML type errors of a
/// spec file: refused at load time (before any search) with file, line and field.
#[test]
fn spec_files_are_validated_at_load_time() {
    let dir = tempfile::tempdir().unwrap();
    for (text, want) in [
        ("[spec]\nxi_x_max = 5e-324\n", "s.toml:2: spec.xi_x_max: xi_x_max = 5e-324 is out of range: it must satisfy 0.001 <= xi_x_max < pi/2"),
        ("[spec]\nzeta = 0\nzeta_min = -0.3\nzeta_max = 0.3\n", "s.toml:3: spec.zeta_min: zeta_min conflicts with zeta"),
        ("[spec]\nxi_x_max = \"a\"\n", "s.toml:2: spec.xi_x_max: invalid type: string \"a\", expected f64"),
        ("[spec]\nbudget = 1.5\n", "s.toml:2: spec.budget: invalid type: floating point `1.5`, expected i64"),
        ("[spec]\nmargin_det_q = [0.1]\n", "s.toml:2: spec.margin_det_q: invalid type: sequence, expected f64"),
        ("[spec]\nseed = 1\nseed = 1\n", "s.toml:3: spec.seed: duplicate key"),
        ("[spec]\nxi_x_max = 1e999\n", "s.toml:2: spec.xi_x_max"),
    ] {
        let p = write(dir.path(), "s.toml", text);
        let o = timed(&["design", "--spec", s(&p), "--out", s(dir.path())], 10);
        assert_bad_input(&o, want);
    }
    let d = write(
        dir.path(),
        "w.toml",
        &format!("{REFERENCE}\n[workspace]\nxi_x_max = 5e-324\n"),
    );
    assert_bad_input(
        &uru3(&["eval", "--design", s(&d), "--pose", "0,0,0"]),
        "w.toml:14: workspace.xi_x_max: xi_x_max = 5e-324 must satisfy 0.001 <= xi_x_max < pi/2",
    );
    let p = write(dir.path(), "bad.toml", "[mechanism]\nrp = 1\nrb = \u{0}\n");
    assert_bad_input(
        &uru3(&["eval", "--design", s(&p), "--pose", "0,0,0"]),
        "bad.toml:3",
    );
    std::fs::write(
        dir.path().join("utf.toml"),
        b"[mechanism]\nrp = 1\n\xff = 2\n",
    )
    .unwrap();
    assert_bad_input(
        &uru3(&[
            "eval",
            "--design",
            s(&dir.path().join("utf.toml")),
            "--pose",
            "0,0,0",
        ]),
        "utf.toml:3: the design file is not UTF-8 text",
    );
}
