//! `uru3 chart`: an interrupted sweep resumes to the same table and charts as an uninterrupted
//! one; shards merge to the same table.

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const SWEEP: [&str; 6] = ["--xi-x-max", "0.2:0.4:0.1", "--zeta", "0", "--budget", "48"];

fn uru3(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_uru3"))
        .args(args)
        .output()
        .expect("run uru3")
}

fn chart(out: &Path, extra: &[&str]) -> Output {
    let mut a = vec!["chart", "--quiet", "--out", out.to_str().unwrap()];
    a.extend_from_slice(&SWEEP);
    a.extend_from_slice(extra);
    uru3(&a)
}

/// The table without its timing column (the only column that differs between runs).
fn table(dir: &Path) -> Vec<String> {
    std::fs::read_to_string(dir.join("chart.csv"))
        .unwrap()
        .lines()
        .map(|l| {
            l.rsplit_once(',')
                .map(|(a, _)| a.to_string())
                .unwrap_or_default()
        })
        .collect()
}

#[test]
fn interrupted_sweep_resumes_to_the_same_files_and_shards_merge() {
    let dir = tempfile::tempdir().unwrap();
    let full = dir.path().join("full");
    let o = chart(&full, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let reference = table(&full);
    assert_eq!(reference.len(), 4, "{reference:?}");
    assert!(
        reference[1..].iter().all(|r| r.contains(",ok,")),
        "{reference:?}"
    );

    // Interrupt after the first point is written, then tear the file as a crash mid-write would.
    let part = dir.path().join("part");
    let mut child = Command::new(env!("CARGO_BIN_EXE_uru3"))
        .args(["chart", "--quiet", "--out", part.to_str().unwrap()])
        .args(SWEEP)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t = Instant::now();
    loop {
        let lines = std::fs::read_to_string(part.join("chart.csv"))
            .map(|s| s.lines().count())
            .unwrap_or(0);
        if lines >= 2 || t.elapsed() > Duration::from_secs(120) {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let before = std::fs::read_to_string(part.join("chart.csv")).unwrap();
    assert!(
        before.lines().count() < 4,
        "the run finished before it could be interrupted"
    );
    std::fs::write(part.join("chart.csv"), before + "0.400000,0.0000").unwrap();
    let o = chart(&part, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(table(&part), reference);
    for svg in [
        "max_error_index.svg",
        "rb_over_rp.svg",
        "psi.svg",
        "l2_over_rp.svg",
    ] {
        assert_eq!(
            std::fs::read_to_string(part.join(svg)).unwrap(),
            std::fs::read_to_string(full.join(svg)).unwrap(),
            "{svg} differs after resume"
        );
    }

    // Two shards and a merge give the same table.
    let (s0, s1, merged) = (
        dir.path().join("s0"),
        dir.path().join("s1"),
        dir.path().join("merged"),
    );
    assert!(chart(&s0, &["--shard", "0/2"]).status.success());
    assert!(chart(&s1, &["--shard", "1/2"]).status.success());
    assert_eq!(table(&s0).len() + table(&s1).len(), 2 + 3);
    let o = uru3(&[
        "chart",
        "merge",
        "--out",
        merged.to_str().unwrap(),
        s0.to_str().unwrap(),
        s1.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(table(&merged), reference);
    assert!(std::fs::read_to_string(merged.join("chart.html"))
        .unwrap()
        .contains("<svg"));
}

#[test]
fn infeasible_point_names_its_largest_feasible_inclination() {
    let dir = tempfile::tempdir().unwrap();
    let o = uru3(&[
        "chart",
        "--quiet",
        "--out",
        dir.path().to_str().unwrap(),
        "--xi-x-max",
        "1.5",
        "--zeta",
        "0",
        "--budget",
        "48",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut r = csv::Reader::from_path(dir.path().join("chart.csv")).unwrap();
    let h = r.headers().unwrap().clone();
    let rec = r.records().next().unwrap().unwrap();
    assert_eq!(rec.len(), h.len());
    let col = |n: &str| h.iter().position(|x| x == n).unwrap();
    assert_eq!(&rec[col("status")], "no continuous singularity-free field");
    assert_eq!(&rec[col("max_error_index")], "");
    let largest: f64 = rec[col("largest_feasible_xi_x_max")].parse().unwrap();
    assert!(largest > 0.0 && largest < 1.5, "{largest}");
}

#[test]
fn bad_chart_input_is_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let o = uru3(&[
        "chart",
        "--out",
        dir.path().to_str().unwrap(),
        "--xi-x-max",
        "0.2:0.1:0.1",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let o = uru3(&[
        "chart",
        "--out",
        dir.path().to_str().unwrap(),
        "--xi-x-max",
        "0.2",
        "--shard",
        "2/2",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let o = uru3(&["chart", "fig10", "--out", dir.path().to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let spec = dir.path().join("spec.toml");
    std::fs::write(
        &spec,
        "[spec]\nbudget = 48\n\n[chart]\nxi_x_max = \"0.3:0.1:0.1\"\n",
    )
    .unwrap();
    let o = uru3(&[
        "chart",
        "--out",
        dir.path().to_str().unwrap(),
        "--spec",
        spec.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("spec.toml:5: chart.xi_x_max"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let not_chart = dir.path().join("x.csv");
    std::fs::write(&not_chart, "a,b\n1,2\n").unwrap();
    let o = uru3(&[
        "chart",
        "merge",
        "--out",
        dir.path().join("m").to_str().unwrap(),
        not_chart.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("x.csv:1: header"));
}

/// The margin chart: two margins at a tiny budget; the table, its chart and page; values in
/// range and consistent; a re-run resumes without recomputing.
#[test]
fn margin_chart_writes_both_reaches_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("margin");
    let args = [
        "chart",
        "margin",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
        "--margin",
        "0.02,0.08",
        "--budget",
        "48",
    ];
    let o = uru3(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["margin.csv", "margin.svg", "margin.html"] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let svg = std::fs::read_to_string(out.join("margin.svg")).unwrap();
    assert!(svg.contains("largest xi_x_max (rad)") && svg.contains("margin on"));
    assert!(std::fs::read_to_string(out.join("margin.html"))
        .unwrap()
        .contains("<svg"));
    let first = std::fs::read_to_string(out.join("margin.csv")).unwrap();
    let mut r = csv::Reader::from_reader(first.as_bytes());
    let h = r.headers().unwrap().clone();
    assert_eq!(
        h.iter().collect::<Vec<_>>(),
        [
            "margin",
            "largest_xi_x_max_fixed_zeta",
            "largest_xi_x_max_free_zeta",
            "best_zeta",
            "zeta",
            "max_torsion_rate",
            "seed",
            "budget",
            "seconds"
        ]
    );
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
    assert_eq!(rows.len(), 2, "{first}");
    let v = |rec: &csv::StringRecord, c: usize| -> f64 { rec[c].parse().unwrap() };
    assert_eq!(v(&rows[0], 0), 0.02);
    assert_eq!(v(&rows[1], 0), 0.08);
    for rec in &rows {
        assert_eq!(rec.len(), h.len());
        let (fixed, free, zeta) = (v(rec, 1), v(rec, 2), v(rec, 3));
        for x in [fixed, free] {
            assert!((0.0..=1.5).contains(&x), "{first}");
            // Whole hundredths.
            assert!(((x * 100.0).round() - x * 100.0).abs() < 1e-9, "{first}");
        }
        // The fixed-zeta design (zeta = 0) is in the free range, so free >= fixed.
        assert!(free >= fixed, "{first}");
        assert!((-0.87..=0.87).contains(&zeta), "{first}");
        assert_eq!(&rec[4], "0.000000");
        assert_eq!(&rec[7], "48");
    }
    // A larger margin shrinks the admissible set: the reach does not grow (up to the search's
    // and grid's resolution).
    assert!(v(&rows[1], 1) <= v(&rows[0], 1) + 0.02, "{first}");

    // Re-running resumes: nothing recomputed, the table (seconds included) unchanged.
    let o = uru3(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("0 computed now"));
    assert_eq!(
        std::fs::read_to_string(out.join("margin.csv")).unwrap(),
        first
    );

    // Two shards merge to the same table (but for the measured seconds).
    let strip = |t: &str| -> Vec<String> {
        t.lines()
            .map(|l| {
                l.rsplit_once(',')
                    .map(|(a, _)| a.to_string())
                    .unwrap_or_default()
            })
            .collect()
    };
    let mut shards = Vec::new();
    for k in ["0/2", "1/2"] {
        let d = dir.path().join(format!("shard{}", &k[..1]));
        let mut a = args.to_vec();
        a[4] = d.to_str().unwrap();
        a.extend(["--shard", k]);
        let o = uru3(&a);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        shards.push(d);
    }
    let merged = dir.path().join("merged");
    let o = uru3(&[
        "chart",
        "merge",
        "--out",
        merged.to_str().unwrap(),
        shards[0].to_str().unwrap(),
        shards[1].to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        strip(&std::fs::read_to_string(merged.join("margin.csv")).unwrap()),
        strip(&first)
    );
    assert!(merged.join("margin.svg").exists() && merged.join("margin.html").exists());

    // Resuming with other settings is refused, as are bad margins and several zetas.
    let mut other = args.to_vec();
    other.extend(["--seed", "2"]);
    let o = uru3(&other);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("seed = 1"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let bad = dir.path().join("bad");
    for (flag, value, says) in [
        ("--margin", "0.02,1.5", "--margin: 1.5 is out of range"),
        ("--margin", "x", "--margin:"),
        (
            "--zeta",
            "0,0.1",
            "--zeta: the margin chart takes one value",
        ),
        ("--xi-x-max", "1.2", "--xi-x-max:"),
    ] {
        let o = uru3(&[
            "chart",
            "margin",
            "--quiet",
            "--out",
            bad.to_str().unwrap(),
            flag,
            value,
        ]);
        assert_eq!(o.status.code(), Some(2), "{flag} {value}");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(
            e.contains(says) && e.lines().count() == 1,
            "{flag} {value}: {e}"
        );
    }
    let o = uru3(&["chart", "--out", bad.to_str().unwrap(), "--margin", "0.02"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!bad.join("margin.csv").exists());
}
