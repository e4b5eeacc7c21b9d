//! Property tests of the `design` and `bench` command lines: any bad flag value (non-finite,
//! huge, out of range, garbage, missing) or bad `--out` is exit status 2 with one line naming
//! the flag, at once (no design runs, no hang); valid `bench` settings give finite numbers.

mod common;
#[path = "output_util.rs"]
mod output_util;

use output_util::{run_within, uru3};
use proptest::prelude::*;
use std::time::{Duration, Instant};

/// Far below the default design's run time: a bad flag must be refused before any work.
const AT_ONCE: Duration = Duration::from_secs(10);

/// A value that no numeric flag accepts whole: garbage, non-finite, empty, an extra number.
fn garbage() -> impl Strategy<Value = String> {
    prop_oneof![
        "[a-zA-Z_%#]{1,8}",
        Just("NaN".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just(String::new()),
        Just("1,2".to_string()),
        Just("0x10".to_string()),
        Just("1e999999".to_string()),
        "\\PC{1,6}",
    ]
    .prop_filter("not a finite number", |s| {
        s.trim().parse::<f64>().map_or(true, |x| !x.is_finite())
    })
}

/// One bad design flag: (the flag the message must name, the arguments).
fn bad_design_flag() -> impl Strategy<Value = (String, Vec<String>)> {
    let num = |flag: &'static str, bad: BoxedStrategy<String>| {
        bad.prop_map(move |v| (flag.to_string(), vec![flag.to_string(), v]))
    };
    prop_oneof![
        num(
            "--xi-x-max",
            prop_oneof![
                garbage(),
                (-1e308f64..=0.0).prop_map(|x| x.to_string()),
                (std::f64::consts::FRAC_PI_2..1e308).prop_map(|x| x.to_string()),
            ]
            .boxed()
        ),
        num(
            "--zeta",
            prop_oneof![
                garbage(),
                (std::f64::consts::FRAC_PI_2..1e308).prop_map(|x| x.to_string()),
                (-1e308..-std::f64::consts::FRAC_PI_2).prop_map(|x| x.to_string()),
            ]
            .boxed()
        ),
        num(
            "--budget",
            prop_oneof![
                garbage(),
                (0usize..10).prop_map(|b| b.to_string()),
                (10_000_001u64..u64::MAX).prop_map(|b| b.to_string()),
                Just("-5".to_string()),
                Just("99999999999999999999999".to_string()),
            ]
            .boxed()
        ),
        num(
            "--seed",
            prop_oneof![garbage(), Just("-1".to_string())].boxed()
        ),
        num(
            "--field",
            "[a-z]{1,10}"
                .prop_filter("a real field", |f| !["surface", "torsion", "paper"]
                    .contains(&f.as_str()))
                .boxed()
        ),
        // A flag cut off before its value.
        prop::sample::select(vec!["--xi-x-max", "--zeta", "--budget", "--seed", "--out"])
            .prop_map(|f| (f.to_string(), vec![f.to_string()])),
    ]
}

/// The cores the binary sees too.
fn cores() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

fn refused_at_once(args: &[String], want: &str) {
    let t0 = Instant::now();
    let o = run_within(uru3().args(args), AT_ONCE, false);
    common::assert_bad_input(&o, want);
    assert!(t0.elapsed() < AT_ONCE);
}

#[test]
fn the_issues_bench_settings_are_refused_at_once() {
    let tmp = tempfile::tempdir().unwrap();
    let design = common::write(tmp.path(), "d.toml", common::REFERENCE);
    let poses = common::write(tmp.path(), "p.csv", "xi_z,xi_x,phi\n0,0.3,0\n");
    for (flag, value) in [
        ("--threads", "10000"),
        ("--threads", "0"),
        ("--repeat", "0"),
    ] {
        let args: Vec<String> = [
            "bench",
            "--design",
            &design.to_string_lossy(),
            "--poses",
            &poses.to_string_lossy(),
            flag,
            value,
        ]
        .map(String::from)
        .to_vec();
        refused_at_once(&args, flag);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn a_bad_design_flag_is_named_at_once((flag, bad) in bad_design_flag(), out_kind in 0..4u8) {
        let tmp = tempfile::tempdir().unwrap();
        // The other flags valid; the default spec would run for tens of seconds.
        let out = match out_kind {
            0 => tmp.path().join("new"),
            1 => { std::fs::create_dir(tmp.path().join("empty")).unwrap(); tmp.path().join("empty") }
            2 => tmp.path().join("missing/new"),
            _ => common::write(tmp.path(), "file", "x"),
        };
        let mut args: Vec<String> = vec!["design".into(), "--quiet".into()];
        if flag != "--out" {
            args.extend(["--out".to_string(), out.to_string_lossy().into_owned()]);
        }
        args.extend(bad);
        // Flags are checked before --out, and --out before any work: the flag is named.
        let o = run_within(uru3().args(&args), AT_ONCE, false);
        let e = common::stderr(&o);
        common::assert_bad_input(&o, "error:");
        prop_assert!(e.contains(&flag), "{args:?}: {e}");
        // Nothing written: the new folder not created, the empty one still empty.
        prop_assert!(!tmp.path().join("new").exists() && !tmp.path().join("missing").exists());
        if out_kind == 1 {
            prop_assert_eq!(std::fs::read_dir(&out).unwrap().count(), 0);
        }
    }

    #[test]
    fn bench_settings_are_checked_and_its_numbers_finite(
        threads in prop_oneof![
            3 => 1..=4 * cores(),
            1 => Just(0usize),
            1 => 4 * cores() + 1..1_000_000,
        ],
        repeat in prop_oneof![4 => 1usize..=20, 1 => Just(0usize), 1 => 1_000_001usize..usize::MAX],
        rows in prop::collection::vec((0.0..std::f64::consts::TAU, 0.0..1.2f64, -3.0..3.0f64), 0..40),
    ) {
        let tmp = tempfile::tempdir().unwrap();
        let design = common::write(tmp.path(), "d.toml", common::REFERENCE);
        let mut csv = String::from("xi_z,xi_x,phi\n");
        for (z, x, p) in &rows {
            csv.push_str(&format!("{z},{x},{p}\n"));
        }
        let poses = common::write(tmp.path(), "p.csv", &csv);
        let args: Vec<String> = [
            "bench", "--design", &design.to_string_lossy(), "--poses", &poses.to_string_lossy(),
            "--threads", &threads.to_string(), "--repeat", &repeat.to_string(),
        ].map(String::from).to_vec();
        if !(1..=4 * cores()).contains(&threads) {
            refused_at_once(&args, "--threads");
        } else if !(1..=1_000_000).contains(&repeat) {
            refused_at_once(&args, "--repeat");
        } else {
            let o = run_within(uru3().args(&args), Duration::from_secs(60), false);
            prop_assert!(o.status.success(), "{}", common::stderr(&o));
            let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            for key in ["poses", "repeat", "threads", "seconds", "poses_per_second", "checksum", "ok",
                "best_seconds", "median_seconds", "mean_seconds", "max_seconds",
                "best_poses_per_second", "median_poses_per_second"] {
                let x = v[key].as_f64();
                prop_assert!(x.is_some_and(f64::is_finite), "{key}: {}", v[key]);
            }
            let s = |k: &str| v[k].as_f64().unwrap();
            prop_assert!(s("best_seconds") <= s("median_seconds") && s("median_seconds") <= s("max_seconds"), "{v}");
            prop_assert!(s("best_seconds") <= s("mean_seconds") && s("mean_seconds") <= s("max_seconds"), "{v}");
            prop_assert!(v["simd"].as_str().is_some_and(|n| ["avx512", "avx2", "baseline"].contains(&n)), "{v}");
            prop_assert_eq!(v["poses"].as_u64(), Some(rows.len() as u64));
            prop_assert_eq!(v["repeat"].as_u64(), Some(repeat as u64));
            prop_assert_eq!(v["threads"].as_u64(), Some(threads as u64));
        }
    }

    #[test]
    fn garbage_bench_flags_are_named(flag in prop::sample::select(vec!["--threads", "--repeat"]), v in garbage()) {
        let tmp = tempfile::tempdir().unwrap();
        let design = common::write(tmp.path(), "d.toml", common::REFERENCE);
        let poses = common::write(tmp.path(), "p.csv", "xi_z,xi_x,phi\n0,0.3,0\n");
        let args: Vec<String> = ["bench", "--design", &design.to_string_lossy(), "--poses",
            &poses.to_string_lossy(), flag, &v].map(String::from).to_vec();
        refused_at_once(&args, flag);
    }
}
