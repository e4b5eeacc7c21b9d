//! `uru3 chart`: what a resumed run or a merge reuses is validated, presets refuse
//! the flags they would ignore, and one folder is written by one run at a time. The tables here
//! are written by the test (valid rows with plausible numbers), so nothing is computed: every
//! run either refuses at once or reuses every row.

mod chart_support;

use chart_support::*;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The sweep the tables below belong to (seed 1 is the default).
const SWEEP: [&str; 6] = ["--xi-x-max", "0.2,0.3", "--zeta", "0", "--budget", "48"];

fn rows() -> Vec<Vec<String>> {
    vec![
        chart_row("0.200000", "0.000000", 1, 48),
        chart_row("0.300000", "0.000000", 1, 48),
    ]
}

fn resume(out: &Path) -> std::process::Output {
    let mut a = vec!["chart", "--quiet", "--out", s(out)];
    a.extend(SWEEP);
    uru3_quick(&a)
}

fn merge(out: &Path, shards: &[&Path]) -> std::process::Output {
    let mut a = vec!["chart", "merge", "--out", s(out)];
    a.extend(shards.iter().map(|p| s(p)));
    uru3_quick(&a)
}

/// A folder holding `text` as its chart.csv.
fn folder(root: &Path, name: &str, text: &[u8]) -> PathBuf {
    let d = root.join(name);
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("chart.csv"), text).unwrap();
    d
}

#[test]
fn a_valid_table_is_reused_whole() {
    let dir = tempfile::tempdir().unwrap();
    let text = csv_text(CHART_HEADER, &rows());
    let d = folder(dir.path(), "a", text.as_bytes());
    let o = resume(&d);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("(0 computed now"));
    assert_eq!(std::fs::read_to_string(d.join("chart.csv")).unwrap(), text);
    let html = std::fs::read_to_string(d.join("chart.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("6.1384"));
}

/// An infinite number in a reused table hung the axis computation of the
/// charts; now it is refused at once, naming file, line and column.
#[test]
fn an_infinite_number_in_a_reused_table_is_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    for (i, bad) in ["1e999", "inf", "-1e999", "NaN"].into_iter().enumerate() {
        let mut r = rows();
        r[1][7] = bad.into();
        let d = folder(
            dir.path(),
            &format!("t{i}"),
            csv_text(CHART_HEADER, &r).as_bytes(),
        );
        assert_refused(&resume(&d), "chart.csv:3: max_error_index");
        let m = dir.path().join(format!("m{i}"));
        assert_refused(&merge(&m, &[&d]), "chart.csv:3: max_error_index");
        assert!(!m.join("chart.html").exists());
    }
}

/// Every reused row is checked, in a resumed run and in a merge; what cannot
/// be trusted is refused with one line naming file, line and column, and the file is left as it
/// was.
#[test]
fn untrustworthy_rows_are_refused_with_their_place() {
    let dir = tempfile::tempdir().unwrap();
    type Mutation = fn(&mut Vec<Vec<String>>);
    // (what, mutation of the rows, expected message, also refused by merge)
    let cases: Vec<(&str, Mutation, &str, bool)> = vec![
        ("text", |r| r[1][3] = "abc".into(), "chart.csv:3: rb_over_rp: 'abc' is not a number", true),
        ("negative", |r| r[1][7] = "-1.5".into(), "chart.csv:3: max_error_index: -1.5 is out of range", true),
        ("negative seed", |r| r[1][17] = "-1".into(), "chart.csv:3: seed: '-1' is not a whole number", true),
        ("unknown status", |r| r[0][2] = "fine".into(), "chart.csv:2: status: unknown status 'fine'", true),
        ("empty status", |r| r[0][2] = String::new(), "chart.csv:2: status: unknown status ''", true),
        (
            "numbers where the status has none",
            |r| r[1] = {
                let mut x = chart_row_no_field("0.300000", "0.000000", 1, 48);
                x[7] = "5.0".into();
                x
            },
            "chart.csv:3: max_error_index: '5.0' where the status",
            true,
        ),
        ("elbow", |r| r[0][16] = "+x-".into(), "chart.csv:2: elbow", true),
        ("key out of range", |r| r[1][0] = "1.7".into(), "chart.csv:3: xi_x_max: 1.7 is out of range", true),
        ("short row", |r| { r[1].pop(); }, "chart.csv:3: the row has 19 fields", true),
        ("another seed", |r| r[1][17] = "2".into(), "chart.csv:3: seed: the row for xi_x_max = 0.300000, zeta = 0.000000 was computed with seed = 2, budget = 48", true),
        ("another budget", |r| r[1][18] = "1200".into(), "chart.csv:3: budget:", true),
        (
            "one point twice, differing",
            |r| {
                let mut x = r[0].clone();
                x[7] = "7.5".into();
                r.push(x);
            },
            "chart.csv:4: max_error_index: the point xi_x_max = 0.200000, zeta = 0.000000 has '7.5' here but '6.1384' at ",
            true,
        ),
        (
            "a point not in the sweep",
            |r| r.push(chart_row("0.500000", "0.000000", 1, 48)),
            "chart.csv:4: xi_x_max: the point xi_x_max = 0.500000, zeta = 0.000000 is not in this sweep",
            false,
        ),
    ];
    for (i, (what, mutate, want, merge_refuses)) in cases.into_iter().enumerate() {
        let mut r = rows();
        mutate(&mut r);
        let text = csv_text(CHART_HEADER, &r);
        let d = folder(dir.path(), &format!("c{i}"), text.as_bytes());
        let o = resume(&d);
        assert_refused(&o, want);
        assert_eq!(
            std::fs::read_to_string(d.join("chart.csv")).unwrap(),
            text,
            "{what}: the table was changed"
        );
        let m = dir.path().join(format!("m{i}"));
        let o = merge(&m, &[&d]);
        if merge_refuses {
            assert_refused(&o, want);
        } else {
            assert!(o.status.success(), "{what}: {}", stderr(&o));
        }
    }
}

/// Invalid UTF-8 made the reader drop every finished row and append new rows
/// after the garbage; now the file is refused, naming the line, and left untouched.
#[test]
fn invalid_utf8_is_refused_not_dropped() {
    let dir = tempfile::tempdir().unwrap();
    let text = csv_text(CHART_HEADER, &rows());
    let at = text.find("\n0.300000").unwrap() + 10;
    for (i, tail) in [false, true].into_iter().enumerate() {
        let mut bytes = text.as_bytes().to_vec();
        if tail {
            // Garbage after the last line end (no line end after it).
            bytes.extend_from_slice(b"0.4\xff\xfe,0");
        } else {
            bytes.insert(at, 0xff);
        }
        let d = folder(dir.path(), &format!("u{i}"), &bytes);
        let want = if tail {
            "chart.csv:4: not UTF-8"
        } else {
            "chart.csv:3: not UTF-8"
        };
        assert_refused(&resume(&d), want);
        assert_eq!(std::fs::read(d.join("chart.csv")).unwrap(), bytes);
        assert_refused(&merge(&dir.path().join(format!("m{i}")), &[&d]), want);
    }
}

/// `0.6` and `0.600000` are one point. A resumed run reuses a row whose key
/// is written differently (and writes it canonically); one point in two shards is kept once
/// when they agree and refused, naming both places, when they differ.
#[test]
fn one_point_written_two_ways_is_one_point() {
    let dir = tempfile::tempdir().unwrap();
    let mut r = rows();
    r[0][0] = "0.2".into();
    r[0][1] = "0".into();
    r[1][1] = "0.0".into();
    let d = folder(dir.path(), "a", csv_text(CHART_HEADER, &r).as_bytes());
    let o = resume(&d);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("2 points in"));
    assert!(String::from_utf8_lossy(&o.stdout).contains("(0 computed now"));
    assert_eq!(
        std::fs::read_to_string(d.join("chart.csv")).unwrap(),
        csv_text(CHART_HEADER, &rows())
    );

    let a = folder(
        dir.path(),
        "sa",
        csv_text(CHART_HEADER, &[chart_row("0.6", "0", 1, 48)]).as_bytes(),
    );
    let mut same = chart_row("0.600000", "0.000000", 1, 48);
    same[19] = "99.0".into(); // only the measured seconds differ
    let b = folder(dir.path(), "sb", csv_text(CHART_HEADER, &[same]).as_bytes());
    let m = dir.path().join("m");
    let o = merge(&m, &[&a, &b]);
    assert!(o.status.success(), "{}", stderr(&o));
    let merged = std::fs::read_to_string(m.join("chart.csv")).unwrap();
    assert_eq!(merged.lines().count(), 2, "{merged}");
    assert!(merged.contains("\n0.600000,0.000000,ok,"), "{merged}");

    let mut other = chart_row("0.600000", "0.000000", 1, 48);
    other[3] = "1.2".into();
    let c = folder(
        dir.path(),
        "sc",
        csv_text(CHART_HEADER, &[other]).as_bytes(),
    );
    let o = merge(&dir.path().join("m2"), &[&a, &c]);
    assert_refused(&o, "sc/chart.csv:2: rb_over_rp: the point xi_x_max = 0.600000, zeta = 0.000000 has '1.2' here but '1.0863' at ");
    assert!(stderr(&o).contains("sa/chart.csv:2"), "{}", stderr(&o));
    // Shards computed with other settings are not merged into one chart either.
    let d2 = folder(
        dir.path(),
        "sd",
        csv_text(CHART_HEADER, &[chart_row("0.700000", "0.000000", 2, 48)]).as_bytes(),
    );
    assert_refused(
        &merge(&dir.path().join("m3"), &[&a, &d2]),
        "sd/chart.csv:2: seed:",
    );
}

/// The reach and margin tables are validated the same way: a valid table is reused whole, the
/// table with one cell `bad` (row, column) is refused with `want`.
#[test]
fn reach_and_margin_tables_are_validated_too() {
    let dir = tempfile::tempdir().unwrap();
    let reach = vec![reach_row("0.000000", 1, 48), reach_row("0.100000", 1, 48)];
    let margin = vec![margin_row("0.020000", 1, 48), margin_row("0.080000", 1, 48)];
    let cases = [
        (
            "reach",
            "reach.csv",
            REACH_HEADER,
            reach,
            ["--zeta", "0,0.1"],
            (1, 1, "2.5"),
            "reach.csv:3: largest_feasible_xi_x_max: 2.5 is out of range",
        ),
        (
            "margin",
            "margin.csv",
            MARGIN_HEADER,
            margin,
            ["--margin", "0.02,0.08"],
            (0, 3, "nan"),
            "margin.csv:2: best_zeta: 'nan' is not a finite number",
        ),
    ];
    for (what, file, header, mut rows, sweep, (i, c, bad), want) in cases {
        let d = dir.path().join(what);
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join(file), csv_text(header, &rows)).unwrap();
        let mut args = vec!["chart", what, "--quiet", "--out", s(&d), "--budget", "48"];
        args.extend(sweep);
        let o = uru3_quick(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(String::from_utf8_lossy(&o.stdout).contains("(0 computed now"));
        rows[i][c] = bad.into();
        std::fs::write(d.join(file), csv_text(header, &rows)).unwrap();
        assert_refused(&uru3_quick(&args), want);
    }
}

/// A preset refuses the sweep flags it would ignore (fig8 --xi-x-max 0.2 ran
/// the whole of fig8), merge refuses the settings flags it would ignore, and a stray argument is
/// refused.
#[test]
fn flags_a_chart_would_ignore_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let spec = dir.path().join("spec.toml");
    std::fs::write(
        &spec,
        "[spec]\nbudget = 48\n\n[chart]\nxi_x_max = \"0.3,0.4\"\n",
    )
    .unwrap();
    let shard = folder(
        dir.path(),
        "shard",
        csv_text(CHART_HEADER, &rows()).as_bytes(),
    );
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["fig8", "--xi-x-max", "0.2"],
            "--xi-x-max: fig8 sweeps xi_x_max",
        ),
        (vec!["fig8", "--zeta", "0.1"], "--zeta: fig8 is at zeta = 0"),
        (vec!["fig9", "--zeta", "0"], "--zeta: fig9 sweeps zeta"),
        (vec!["fig9", "--xi-x-max", "0.6"], "--xi-x-max: fig9 is at"),
        (
            vec!["reach", "--xi-x-max", "1.0", "--zeta", "0"],
            "--xi-x-max: the chart searches every inclination",
        ),
        (
            vec!["fig8", "--spec", s(&spec)],
            "spec.toml:5: chart.xi_x_max: fig8 sweeps",
        ),
        (
            vec!["reach", "--spec", s(&spec)],
            "spec.toml:5: chart.xi_x_max:",
        ),
        (
            vec!["margin", "--spec", s(&spec)],
            "spec.toml:5: chart.xi_x_max:",
        ),
        (vec!["fig8", "stray"], "unexpected argument 'stray'"),
        (
            vec!["merge", "--budget", "48", s(&shard)],
            "--budget: chart merge does not take it",
        ),
        (
            vec!["merge", "--seed", "2", s(&shard)],
            "--seed: chart merge does not take it",
        ),
    ];
    for (extra, want) in cases {
        let mut a = vec!["chart"];
        a.push(extra[0]);
        a.extend(["--quiet", "--out", s(&out)]);
        a.extend(&extra[1..]);
        assert_refused(&uru3_quick(&a), want);
    }
    assert!(!out.join("chart.csv").exists());
}

/// An output that cannot be written is found before computing (a folder where
/// the table or a page goes), not after.
#[test]
fn an_unwritable_output_is_refused_before_computing() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["chart.csv", "chart.html", "psi.svg"] {
        let d = dir.path().join(name.replace('.', "_"));
        std::fs::create_dir_all(d.join(name)).unwrap();
        assert_refused(&resume(&d), name);
    }
    let file = dir.path().join("file");
    std::fs::write(&file, "x").unwrap();
    assert_refused(
        &resume(&file.join("sub")),
        "cannot create the output folder",
    );
}

/// One folder, one run. A second run is refused at once, naming the lock and
/// the process holding it; a lock left by a killed run does not block the next one (the kernel
/// releases it); a shard still being written is not merged.
#[test]
fn one_run_at_a_time_and_a_killed_run_leaves_no_lock() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().join("busy");
    let mut a = vec!["chart", "--quiet", "--out", s(&d)];
    a.extend(SWEEP);
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_uru3"))
        .args(&a)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let pid = child.id().to_string();
    let t = std::time::Instant::now();
    while std::fs::read_to_string(d.join("chart.lock"))
        .unwrap_or_default()
        .trim()
        != pid
    {
        assert!(
            t.elapsed() < Duration::from_secs(30),
            "the run took no lock"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    let o = resume(&d);
    assert_refused(&o, "chart.lock: another uru3 chart (process ");
    assert!(
        stderr(&o).contains(&format!("process {pid})")),
        "{}",
        stderr(&o)
    );
    let m = dir.path().join("m");
    assert_refused(&merge(&m, &[&d]), "is locked");
    child.kill().unwrap();
    child.wait().unwrap();
    // The killed run computed nothing yet (a point takes seconds); give the folder a complete
    // table so that the next run computes nothing either.
    std::fs::write(d.join("chart.csv"), csv_text(CHART_HEADER, &rows())).unwrap();
    assert!(d.join("chart.lock").exists());
    let o = resume(&d);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("(0 computed now"));
    let o = merge(&m, &[&d]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// A merge refuses a shard whose last row is torn (its run was interrupted) and a merge into
/// one of the shards' own folders.
#[test]
fn merge_refuses_a_torn_shard_and_its_own_folder() {
    let dir = tempfile::tempdir().unwrap();
    let text = csv_text(CHART_HEADER, &rows());
    let torn = &text[..text.len() - 7];
    let d = folder(dir.path(), "torn", torn.as_bytes());
    assert_refused(
        &merge(&dir.path().join("m"), &[&d]),
        "chart.csv:3: the last line is incomplete",
    );
    assert_eq!(std::fs::read_to_string(d.join("chart.csv")).unwrap(), torn);
    let ok = folder(dir.path(), "ok", text.as_bytes());
    assert_refused(&merge(&ok, &[&ok]), "is in the --out folder");
    // A pipe without a writer would block the reader for ever.
    let fifo = dir.path().join("fifo.csv");
    let made = std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap();
    assert!(made.success());
    assert_refused(
        &merge(&dir.path().join("m2"), &[&fifo]),
        "fifo.csv: not a regular file",
    );
}

/// A table file larger than any sweep writes is refused before it is read
/// (a 3 GB file grew the process to 2.9 GB), and a sweep of more points than one run holds is
/// refused before anything is computed or written.
#[test]
fn oversized_tables_and_sweeps_are_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let d = folder(dir.path(), "big", CHART_HEADER.as_bytes());
    // A sparse file: 65 MiB long, no disk used.
    let f = std::fs::OpenOptions::new()
        .append(true)
        .open(d.join("chart.csv"))
        .unwrap();
    f.set_len(65 << 20).unwrap();
    drop(f);
    let o = resume(&d);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("chart.csv: the chart table is larger than 67108864 bytes"),
        "{e}"
    );
    let o = merge(&dir.path().join("m"), &[&d]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    // 1 001 × 1 001 points.
    let out = dir.path().join("sweep");
    let o = uru3_quick(&[
        "chart",
        "--quiet",
        "--out",
        s(&out),
        "--xi-x-max",
        "0.1:1.1:0.001",
        "--zeta",
        "-0.5:0.5:0.001",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("points, more than the 100000 of one sweep"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
}

/// The rows of `rows()` with cell (row, column) replaced.
fn with_cell(r: usize, c: usize, v: &str) -> Vec<Vec<String>> {
    let mut x = rows();
    x[r][c] = v.into();
    x
}

/// A folder holding the valid table and its record (written by a resume of it), and the
/// record's text.
fn recorded_folder(root: &Path, name: &str) -> (PathBuf, String) {
    let d = folder(root, name, csv_text(CHART_HEADER, &rows()).as_bytes());
    let o = resume(&d);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("chart.csv: no record of the spec its rows were computed with"),
        "{}",
        stderr(&o)
    );
    let record = std::fs::read_to_string(d.join("chart.spec.json")).unwrap();
    (d, record)
}

/// Reused rows are checked against the ranges a design of the spec can have (the design
/// search's box, `l3 = l2` without `separate_l3`, the height of the platform centre, the
/// margins an `ok` row keeps), the measures' range [0, 1] and the ordering of the bounds, in
/// a resume and in a merge whose shard has the spec's record; each refusal names file, line
/// and column, and the table is left as it was. (Before, every one of these rows was kept and
/// charted.)
#[test]
fn rows_no_design_of_the_spec_can_have_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    // (cells set: (row, column, text), the refusal)
    type Edits = &'static [(usize, usize, &'static str)];
    let cases: Vec<(Edits, &str)> = vec![
        (
            &[(1, 4, "1.6")],
            "chart.csv:3: psi: 1.6 is outside [0.05, 1.52]",
        ),
        (
            &[(1, 4, "-1")],
            "chart.csv:3: psi: -1 is outside [0.05, 1.52]",
        ),
        (
            &[(0, 3, "0.1")],
            "chart.csv:2: rb_over_rp: 0.1 is outside [0.5, 3]",
        ),
        (
            &[(1, 5, "1e11"), (1, 6, "1e11")],
            "chart.csv:3: l2_over_rp: 100000000000 is outside [0.3, 4]",
        ),
        (
            &[(1, 6, "1.4")],
            "chart.csv:3: l3_over_rp: 1.4 differs from l2_over_rp = 1.3185",
        ),
        (
            &[(1, 12, "5")],
            "chart.csv:3: min_abs_det_q: 5 is out of range [0, 1]",
        ),
        (
            &[(0, 14, "1.5")],
            "chart.csv:2: min_limb_measure: 1.5 is out of range [0, 1]",
        ),
        (
            &[(1, 8, "7")],
            "chart.csv:3: lower_bound: 7 is above continuity_bound = 6.055",
        ),
        (
            &[(1, 13, "0.01")],
            "chart.csv:3: min_abs_det_m: 0.01 is below the spec's margin_det_m = 0.05",
        ),
        (
            &[(1, 3, "0.6"), (1, 4, "0.3")],
            "chart.csv:3: psi: rb/rp = 0.6, psi = 0.3 at zeta = 0 is not a design of this spec",
        ),
    ];
    let mut tables: Vec<(Vec<Vec<String>>, &str)> = cases
        .into_iter()
        .map(|(edits, want)| {
            let mut r = rows();
            for &(i, c, v) in edits {
                r[i][c] = v.into();
            }
            (r, want)
        })
        .collect();
    let mut reach_above = rows();
    reach_above[1] = chart_row_no_field("0.300000", "0.000000", 1, 48);
    reach_above[1][15] = "0.9".into();
    tables.push((
        reach_above,
        "chart.csv:3: largest_feasible_xi_x_max: 0.9 is above the point's own xi_x_max 0.3",
    ));
    let (shard, _) = recorded_folder(dir.path(), "recorded");
    for (i, (r, want)) in tables.into_iter().enumerate() {
        let text = csv_text(CHART_HEADER, &r);
        let d = folder(dir.path(), &format!("c{i}"), text.as_bytes());
        assert_refused(&resume(&d), want);
        assert_eq!(std::fs::read_to_string(d.join("chart.csv")).unwrap(), text);
        assert!(
            !d.join("chart.spec.json").exists(),
            "a record for refused rows"
        );
        // Merged with a shard whose record gives the spec, the rows are checked against it.
        let o = merge(&dir.path().join(format!("m{i}")), &[&d, &shard]);
        assert_refused(&o, want);
    }
}

/// A table records the spec its rows were computed with (`chart.spec.json`); a resume with
/// another spec (margins, rate, field kind, separate_l3, hardware) or another shard is refused,
/// naming the record and the first differing key, and nothing is written. A table without a
/// record (an older uru3's) is resumed with one warning and gets its record. (Before, a resume
/// with another spec file mixed the two specs' rows in one chart.)
#[test]
fn a_resume_with_another_spec_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (d, record) = recorded_folder(dir.path(), "a");
    assert!(
        record.contains("\"det_q\": 0.05") && record.contains("\"field\": \"surface\""),
        "{record}"
    );
    let o = resume(&d);
    assert!(
        o.status.success() && stderr(&o).is_empty(),
        "{}",
        stderr(&o)
    );
    let table = std::fs::read_to_string(d.join("chart.csv")).unwrap();
    let cases = [
        ("margin_det_q = 0.08", "chart.spec.json: spec.margins.det_q: the table's rows were computed with margins.det_q = 0.05, this run's spec has 0.08"),
        ("max_torsion_rate = 3.0", "spec.max_torsion_rate: the table's rows were computed with max_torsion_rate = 2.0, this run's spec has 3.0"),
        ("field = \"torsion\"", "spec.field: the table's rows were computed with field = \"surface\""),
        ("separate_l3 = true", "spec.separate_l3:"),
        ("min_height_ratio = 0.9", "spec.min_height_ratio:"),
    ];
    for (i, (line, want)) in cases.into_iter().enumerate() {
        let spec = dir.path().join(format!("s{i}.toml"));
        std::fs::write(&spec, format!("[spec]\n{line}\n")).unwrap();
        let mut a = vec!["chart", "--quiet", "--out", s(&d), "--spec", s(&spec)];
        a.extend(SWEEP);
        assert_refused(&uru3_quick(&a), want);
        assert_eq!(std::fs::read_to_string(d.join("chart.csv")).unwrap(), table);
        assert_eq!(
            std::fs::read_to_string(d.join("chart.spec.json")).unwrap(),
            record
        );
    }
    let mut a = vec!["chart", "--quiet", "--out", s(&d), "--shard", "0/2"];
    a.extend(SWEEP);
    assert_refused(
        &uru3_quick(&a),
        "chart.spec.json: shard: the table holds the whole sweep, this run computes shard 0/2",
    );
    // A record that is not one is refused by name.
    std::fs::write(d.join("chart.spec.json"), "{\"table\": 1}").unwrap();
    assert_refused(
        &resume(&d),
        "chart.spec.json:1: not a record uru3 chart wrote",
    );
}

/// A merge of shards with records checks that they are the whole sweep: a missing shard is
/// named, a shard whose run stopped early is named with its count, and shards of two specs
/// are refused. The merged folder gets the record of the whole sweep. (Before, a merge of an
/// incomplete set of shards drew a chart with holes.)
#[test]
fn a_merge_names_missing_and_unfinished_shards() {
    let dir = tempfile::tempdir().unwrap();
    let shard = |name: &str, k: usize, rows: &[Vec<String>]| {
        let d = folder(dir.path(), name, csv_text(CHART_HEADER, rows).as_bytes());
        let shard = format!("{k}/2");
        let mut a = vec!["chart", "--quiet", "--out", s(&d), "--shard", &shard];
        a.extend(SWEEP);
        let o = uru3_quick(&a);
        assert!(o.status.success(), "{}", stderr(&o));
        d
    };
    let r = rows();
    let s0 = shard("s0", 0, &r[..1]);
    let s1 = shard("s1", 1, &r[1..]);
    assert_refused(
        &merge(&dir.path().join("m0"), &[&s0]),
        "chart merge: the sweep has 2 shards and shard 1/2 is missing",
    );
    let m = dir.path().join("m");
    let o = merge(&m, &[&s0, &s1]);
    assert!(
        o.status.success() && stderr(&o).is_empty(),
        "{}",
        stderr(&o)
    );
    let merged = std::fs::read_to_string(m.join("chart.spec.json")).unwrap();
    assert!(
        merged.contains("\"shard\": null") && merged.contains("\"sweep_points\": 2"),
        "{merged}"
    );
    // Shard 1 with its record but without its row: its run stopped before the point.
    let unfinished = folder(dir.path(), "u1", CHART_HEADER.as_bytes());
    std::fs::write(unfinished.join("chart.csv"), format!("{CHART_HEADER}\n")).unwrap();
    std::fs::copy(
        s1.join("chart.spec.json"),
        unfinished.join("chart.spec.json"),
    )
    .unwrap();
    assert_refused(
        &merge(&dir.path().join("m1"), &[&s0, &unfinished]),
        "u1/chart.csv: shard 1/2 holds 0 of its 1 points (its run did not finish",
    );
    // Shard 1 computed with another spec.
    let other = folder(dir.path(), "o1", csv_text(CHART_HEADER, &r[1..]).as_bytes());
    let rec = std::fs::read_to_string(s1.join("chart.spec.json")).unwrap();
    std::fs::write(
        other.join("chart.spec.json"),
        rec.replace("\"limb\": 0.05", "\"limb\": 0.1"),
    )
    .unwrap();
    assert_refused(
        &merge(&dir.path().join("m2"), &[&s0, &other]),
        "o1/chart.spec.json: spec.margins.limb: this shard was computed with margins.limb = 0.1",
    );
}

/// Numbers in refusals are short: a bound or value is shown as the shortest text that reads
/// back to it, in exponent form when very small or large. (Before, the bound of a ratio was
/// printed with 308 digits: `out of range [0.0000…, 1e12]`.)
#[test]
fn numbers_in_refusals_are_short() {
    let dir = tempfile::tempdir().unwrap();
    for (i, (c, v)) in [
        (3, "5e-324"),
        (7, "-1e-300"),
        (12, "-2e-308"),
        (19, "1e300"),
    ]
    .into_iter()
    .enumerate()
    {
        let d = folder(
            dir.path(),
            &format!("n{i}"),
            csv_text(CHART_HEADER, &with_cell(1, c, v)).as_bytes(),
        );
        let o = resume(&d);
        assert_refused(
            &o,
            &format!(
                "chart.csv:3: {}: {v} is out of range [",
                CHART_HEADER.split(',').nth(c).unwrap()
            ),
        );
        let e = stderr(&o);
        assert!(
            e.trim_end().chars().count() < 200,
            "{} characters: {e}",
            e.len()
        );
    }
}

/// A run that ends removes its `chart.lock`, whether it succeeds (a resumed
/// run, a merge) or fails after taking the lock (a bad row of the reused table, an output that
/// cannot be written, in every row and output of the class); a run refused because another
/// process holds the lock leaves that process's file as it is. Nothing here is computed.
#[test]
fn a_run_that_ends_removes_its_own_lock_only() {
    let dir = tempfile::tempdir().unwrap();
    let lock = |d: &Path| d.join("chart.lock");
    // Successes: a resume reusing every row (over a stale lock of a killed run, too), a merge.
    let good = csv_text(CHART_HEADER, &rows());
    let a = folder(dir.path(), "a", good.as_bytes());
    std::fs::write(lock(&a), "999999\n").unwrap();
    let o = resume(&a);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!lock(&a).exists(), "a finished run left its lock");
    let m = dir.path().join("m");
    let o = merge(&m, &[&a]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!lock(&m).exists(), "a finished merge left its lock");
    // Failures after the lock was taken: each bad cell of the reused table, each output that
    // cannot be written.
    for row in 0..2 {
        for (col, bad) in [(3, "abc"), (7, "inf"), (7, "-1.5"), (2, "fine")] {
            let mut r = rows();
            r[row][col] = bad.into();
            let d = folder(
                dir.path(),
                &format!("bad{row}_{col}_{bad}"),
                csv_text(CHART_HEADER, &r).as_bytes(),
            );
            let o = resume(&d);
            assert_refused(&o, &format!("chart.csv:{}", row + 2));
            assert!(!lock(&d).exists(), "a refused run left its lock: {bad}");
            let mm = dir.path().join(format!("mm{row}_{col}_{bad}"));
            let o = merge(&mm, &[&d]);
            assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
            assert!(!lock(&mm).exists(), "a refused merge left its lock: {bad}");
        }
    }
    for name in ["chart.csv", "chart.html", "psi.svg"] {
        let d = dir.path().join(format!("out_{}", name.replace('.', "_")));
        std::fs::create_dir_all(d.join(name)).unwrap();
        assert_refused(&resume(&d), name);
        assert!(!lock(&d).exists(), "a refused run left its lock: {name}");
    }
    // Another process's lock: refused, its file kept with its content.
    let b = folder(dir.path(), "b", good.as_bytes());
    let held = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(true)
        .open(lock(&b))
        .unwrap();
    held.try_lock().unwrap();
    std::fs::write(lock(&b), "424242\n").unwrap();
    assert_refused(
        &resume(&b),
        "chart.lock: another uru3 chart (process 424242)",
    );
    assert_eq!(std::fs::read_to_string(lock(&b)).unwrap(), "424242\n");
    drop(held);
    let o = resume(&b);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!lock(&b).exists());
}
