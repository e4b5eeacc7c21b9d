//! The classes of bad input made impossible by property tests. Design files,
//! spec files and pose CSVs are generated valid and then mutated (truncation at any byte, byte
//! garbage, invalid UTF-8, huge and non-finite numbers, `1e999`, duplicate and missing keys,
//! wrong types); the parsers run at library level (fast) and a sample through the binary. For
//! every case: no panic, a time bound, bad input as one located line (file and line, and the
//! field where a value was replaced), finite numbers under `ok`; and `eval --poses` agrees with
//! `eval --pose` on status and values for random designs over the whole valid range of scales.

mod common;

use common::{stderr, uru3};
use proptest::prelude::*;
use std::f64::consts::{PI, TAU};
use std::path::Path;
use std::time::{Duration, Instant};
use uru3::eval::batch::{Batch, Code, Columns};
use uru3::eval::kernel::{evaluate_batch, Poses};
use uru3::eval::report::{evaluate_pose, Detail};
use uru3::io::design_file::{DesignFile, DesignFileError};
use uru3::io::spec_file::parse_spec;
use uru3::model::mechanism::Mechanism;
use uru3::model::outcome::Status;
use uru3::model::pose::Pose;
use uru3_answers::io::pose_csv::PoseCsv;

/// Per-case time bound of the library-level cases.
const BOUND: Duration = Duration::from_secs(5);

/// A valid design, any scale in the valid range: `rp` log-uniform in [1e-5, 1e5].
fn arb_design() -> impl Strategy<Value = String> {
    (
        -5.0f64..5.0,
        (0.3f64..3.0, 0.2f64..1.4, -1.2f64..1.2, 0.5f64..3.0, 0.5f64..3.0),
        proptest::array::uniform3(prop_oneof![Just(1), Just(-1)]),
        (-6.0f64..-2.0, proptest::option::of(0.0f64..1e-2)),
    )
        .prop_map(|(e, (rb, psi, zeta, l2, l3), el, (angle, length))| {
            let rp = 10f64.powf(e);
            let mut t = format!(
                "[mechanism]\nrp = {rp:?}\nrb = {:?}\npsi = {psi:?}\nzeta = {zeta:?}\nl2 = {:?}\nl3 = {:?}\nelbow = [{}, {}, {}]\n\n[tolerance]\nangle = {:?}\n",
                rb * rp,
                l2 * rp,
                l3 * rp,
                el[0],
                el[1],
                el[2],
                10f64.powf(angle)
            );
            if let Some(l) = length {
                t.push_str(&format!("length = {:?}\n", l * rp));
            }
            t
        })
}

/// A valid spec file (every key given).
fn arb_spec() -> impl Strategy<Value = String> {
    (
        (0.01f64..1.5, -1.5f64..1.5, 0.01f64..2.9, 0.0f64..19.0),
        (0.0f64..0.99, 0.0f64..0.99, 0.0f64..0.99, 0.05f64..50.0),
        (any::<bool>(), 0usize..3, 10i64..100_000, 0i64..1000),
    )
        .prop_map(|((x, z, b, h), (q, m, l, rate), (sep, field, budget, seed))| {
            format!(
                "[spec]\nxi_x_max = {x:?}\nzeta = {z:?}\nmin_base_ratio = {b:?}\nmin_height_ratio = {h:?}\nmargin_det_q = {q:?}\nmargin_det_m = {m:?}\nmargin_limb = {l:?}\nseparate_l3 = {sep}\nfield = \"{}\"\nmax_torsion_rate = {rate:?}\nbudget = {budget}\nseed = {seed}\n",
                ["surface", "torsion", "paper"][field]
            )
        })
}

/// Values that replace a number: huge, tiny, non-finite, unparsable, of another type.
const REPLACEMENTS: [&str; 17] = [
    "1e999",
    "-1e999",
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "5e-324",
    "1e-300",
    "0",
    "-1",
    "\"a\"",
    "[1, 2]",
    "true",
    "{ a = 1 }",
    "",
    "1.5",
];

/// One mutation of a text file.
#[derive(Debug, Clone)]
enum Mutation {
    /// Cut the file at this fraction of its length.
    Truncate(f64),
    /// Insert these bytes at this fraction of the length.
    Garbage(f64, Vec<u8>),
    /// Replace the value of the key line with this index (mod the number of key lines).
    Value(usize, &'static str),
    /// Repeat this line (mod the number of lines): a duplicate key.
    Duplicate(usize),
    /// Delete this line: a missing key.
    Delete(usize),
}

fn arb_mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (0.0f64..1.0).prop_map(Mutation::Truncate),
        (0.0f64..1.0, proptest::collection::vec(any::<u8>(), 1..8))
            .prop_map(|(f, b)| Mutation::Garbage(f, b)),
        (
            0.0f64..1.0,
            prop_oneof![
                Just(vec![0xff]),
                Just(vec![0xc3]),
                Just(vec![0xed, 0xa0, 0x80])
            ]
        )
            .prop_map(|(f, b)| Mutation::Garbage(f, b)),
        (any::<usize>(), proptest::sample::select(&REPLACEMENTS[..]))
            .prop_map(|(i, v)| Mutation::Value(i, v)),
        any::<usize>().prop_map(Mutation::Duplicate),
        any::<usize>().prop_map(Mutation::Delete),
    ]
}

/// The mutated bytes, and the 1-based line of a replaced value (where the field must be
/// named).
fn mutate(text: &str, m: &Mutation) -> (Vec<u8>, Option<usize>) {
    let lines: Vec<&str> = text.lines().collect();
    let join = |l: Vec<String>| (l.join("\n") + "\n").into_bytes();
    match m {
        Mutation::Truncate(f) => {
            let n = (text.len() as f64 * f) as usize;
            (text.as_bytes()[..n].to_vec(), None)
        }
        Mutation::Garbage(f, bytes) => {
            let n = (text.len() as f64 * f) as usize;
            let mut b = text.as_bytes().to_vec();
            b.splice(n..n, bytes.iter().copied());
            (b, None)
        }
        Mutation::Value(i, v) => {
            let keys: Vec<usize> = (0..lines.len())
                .filter(|&k| lines[k].contains(" = "))
                .collect();
            if keys.is_empty() {
                // A CSV: the value becomes a line's first field.
                let mut l: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
                if !l.is_empty() {
                    let k = i % l.len();
                    l[k] = format!("{v},{}", l[k]);
                }
                return (join(l), None);
            }
            let k = keys[i % keys.len()];
            let key = lines[k].split(" = ").next().unwrap();
            let mut l: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
            l[k] = format!("{key} = {v}");
            (join(l), Some(k + 1))
        }
        Mutation::Duplicate(i) => {
            let mut l: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
            if !l.is_empty() {
                let k = i % l.len();
                l.insert(k, l[k].clone());
            }
            (join(l), None)
        }
        Mutation::Delete(i) => {
            let mut l: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
            if !l.is_empty() {
                l.remove(i % lines.len());
            }
            (join(l), None)
        }
    }
}

/// A bad-input error is one line, starts with the file, names a line, and names a field when
/// the mutation replaced a value on the line it names.
fn check_error(
    e: &DesignFileError,
    path: &str,
    replaced: Option<usize>,
) -> Result<(), TestCaseError> {
    let text = e.to_string();
    prop_assert_eq!(text.lines().count(), 1, "{}", text);
    prop_assert!(text.starts_with(&format!("{path}:")), "{}", text);
    prop_assert!(e.line.is_some(), "no line: {}", text);
    if replaced.is_some() && e.line == replaced {
        prop_assert!(e.field.is_some(), "no field: {}", text);
    }
    Ok(())
}

/// The kernel's and the one-pose path's results at these poses agree on status (with the
/// final guard both paths apply), ok numbers are finite and the index agrees closely.
fn paths_agree(m: &Mechanism, angle: f64, poses: &[[f64; 3]]) -> Result<(), TestCaseError> {
    let [z, x, p] = [0, 1, 2].map(|c| poses.iter().map(|v| v[c]).collect::<Vec<_>>());
    let mut out = Batch::new(poses.len(), Columns::ALL);
    let soa = Poses {
        xi_z: &z,
        xi_x: &x,
        phi: &p,
    };
    evaluate_batch(m, soa, &mut out);
    for (i, k) in (0..poses.len()).map(|i| (i, out.row(i))) {
        let k = &k;
        let e = evaluate_pose(m, angle, &Pose::new(z[i], x[i], p[i]), Detail::Full);
        // The batch writes the kernel's row when it is ok and finite, else the scalar path's.
        let kernel_ok = k.code == Code::Ok && k.is_finite();
        if !kernel_ok {
            continue;
        }
        prop_assert_eq!(
            e.status,
            Status::Ok,
            "kernel ok, one pose {:?} at {:?}",
            e.reason,
            poses[i]
        );
        let one = e.error_index.unwrap();
        prop_assert!(one.is_finite() && k.index.is_finite());
        prop_assert!(
            (k.index - one).abs() <= 1e-9 * one,
            "{} vs {}",
            k.index,
            one
        );
        for v in [e.det_q, e.det_m, e.det_jx, e.min_limb_measure, e.error_max] {
            prop_assert!(v.unwrap().is_finite());
        }
    }
    Ok(())
}

fn arb_poses() -> impl Strategy<Value = Vec<[f64; 3]>> {
    proptest::collection::vec(
        prop_oneof![
            // The workspace-like range, inside the admissible one (|xi_z| ≤ 2π).
            [0.0f64..TAU, 0.0f64..1.6, -3.2f64..3.2],
            // The whole admissible range of a pose (uru3::model::pose::POSE_LIMITS, rad).
            [-TAU..=TAU, 0.0f64..=PI, -TAU..=TAU],
        ],
        1..24,
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Design files, valid and mutated, through `DesignFile::load`.
    #[test]
    fn design_files(text in arb_design(), m in proptest::option::of(arb_mutation()), poses in arb_poses()) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("d.toml");
        let (bytes, replaced) = match &m {
            Some(m) => mutate(&text, m),
            None => (text.clone().into_bytes(), None),
        };
        std::fs::write(&path, &bytes).unwrap();
        let t = Instant::now();
        let r = DesignFile::load(&path);
        prop_assert!(t.elapsed() < BOUND);
        let shown = path.display().to_string();
        match r {
            Ok(d) => paths_agree(&d.mechanism, d.tolerance.angle, &poses)?,
            Err(e) => {
                prop_assert!(m.is_some(), "a valid file was refused: {}\n{}", e, text);
                check_error(&e, &shown, replaced)?;
            }
        }
    }

    /// Spec files, valid and mutated, through `parse_spec`.
    #[test]
    fn spec_files(text in arb_spec(), m in proptest::option::of(arb_mutation())) {
        let (bytes, replaced) = match &m {
            Some(m) => mutate(&text, m),
            None => (text.clone().into_bytes(), None),
        };
        // Bad UTF-8 is the reader's (`read_spec_file`); the parser takes text.
        let Ok(text2) = String::from_utf8(bytes) else { return Ok(()); };
        let t = Instant::now();
        let r = parse_spec(&text2, "s.toml");
        prop_assert!(t.elapsed() < BOUND);
        match r {
            Ok(s) => {
                prop_assert!(s.xi_x_max.is_finite() && s.xi_x_max >= 1e-3 && s.zeta.is_finite());
                prop_assert!(s.min_base_ratio >= 1e-3 && s.max_torsion_rate.is_finite());
            }
            Err(e) => {
                prop_assert!(m.is_some(), "a valid file was refused: {}\n{}", e, text);
                check_error(&e, "s.toml", replaced)?;
            }
        }
    }
}

/// A pose CSV: a header (columns in some order, maybe an extra one) and rows of numbers.
fn arb_pose_csv() -> impl Strategy<Value = String> {
    let number = prop_oneof![
        4 => (-10.0f64..10.0).prop_map(|v| format!("{v}")),
        1 => (-1e300f64..1e300).prop_map(|v| format!("{v:e}")),
        1 => proptest::sample::select(&["1e999", "nan", "-inf", "abc", "", " 0.5 ", "\"0.25\"", "5e-324"][..]).prop_map(str::to_string),
    ];
    (
        any::<bool>(),
        proptest::collection::vec(proptest::array::uniform3(number), 0..40),
        prop_oneof![Just("\n"), Just("\r\n"), Just("\r")],
    )
        .prop_map(|(extra, rows, end)| {
            let mut t = if extra {
                format!("phi,note,xi_z,xi_x{end}")
            } else {
                format!("xi_z,xi_x,phi{end}")
            };
            for [a, b, c] in rows {
                if extra {
                    t.push_str(&format!("{c},n,{a},{b}{end}"));
                } else {
                    t.push_str(&format!("{a},{b},{c}{end}"));
                }
            }
            t
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Pose CSVs, valid and mutated, through the block reader at several block sizes: every
    /// pose read is finite and admissible, and bad input is one line naming the file and a line.
    #[test]
    fn pose_csvs(text in arb_pose_csv(), m in proptest::option::of(arb_mutation()), block in prop_oneof![Just(1usize), 2usize..300, Just(1 << 16)]) {
        let (bytes, _) = match &m {
            Some(m) => mutate(&text, m),
            None => (text.into_bytes(), None),
        };
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.csv");
        std::fs::write(&path, &bytes).unwrap();
        let t = Instant::now();
        let mut poses = Vec::new();
        let r = PoseCsv::open(&path).map_err(anyhow::Error::from).and_then(|csv| {
            csv.for_each_block(block, Ok, |b| {
                poses.extend((0..b.len()).map(|i| Pose::new(b.xi_z[i], b.xi_x[i], b.phi[i])));
                Ok(())
            })
        });
        prop_assert!(t.elapsed() < BOUND);
        // Every pose read is finite and within the one range of a pose.
        prop_assert!(poses.iter().all(|p| p.admissible().is_ok()));
        if let Err(e) = r {
            let e = e.to_string();
            let shown = path.display().to_string();
            prop_assert_eq!(e.lines().count(), 1, "{}", e);
            let rest = e.strip_prefix(&format!("{shown}:")).unwrap_or("");
            prop_assert!(rest.split(':').next().is_some_and(|l| l.parse::<u64>().is_ok()), "{}", e);
        }
    }
}

/// `uru3 eval` on `design` with `args`; the status is 0 or 2, a failure is one line starting
/// with the file, and no NaN or infinity is written.
fn run_checked(design: &Path, args: &[&str]) -> Result<std::process::Output, TestCaseError> {
    let mut all = vec!["eval", "--design", design.to_str().unwrap()];
    all.extend_from_slice(args);
    let t = Instant::now();
    let o = uru3(&all);
    prop_assert!(t.elapsed() < Duration::from_secs(20));
    let e = stderr(&o);
    match o.status.code() {
        Some(0) => {
            let out = String::from_utf8_lossy(&o.stdout);
            prop_assert!(!out.contains("NaN") && !out.contains("inf"), "{}", out);
        }
        Some(2) => {
            prop_assert_eq!(e.trim_end().lines().count(), 1, "{}", e);
            prop_assert!(e.starts_with("error: "), "{}", e);
            prop_assert!(!e.contains("panicked"), "{}", e);
        }
        other => prop_assert!(false, "status {:?}: {}", other, e),
    }
    Ok(o)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]

    /// A sample through the binary: mutated design files, `--pose` and `--poses`.
    #[test]
    fn binary_sample(text in arb_design(), m in arb_mutation(), poses in arb_pose_csv()) {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path().join("d.toml");
        std::fs::write(&d, mutate(&text, &m).0).unwrap();
        let p = dir.path().join("p.csv");
        std::fs::write(&p, poses).unwrap();
        let o = run_checked(&d, &["--pose", "0.3,0.5,0.9", "--json"])?;
        if o.status.code() == Some(2) {
            let e = stderr(&o);
            prop_assert!(e.starts_with(&format!("error: {}:", d.display())), "{}", e);
        }
        run_checked(&d, &["--poses", p.to_str().unwrap()])?;
    }

    /// `eval --poses` and `eval --pose` agree on status and values for random valid designs
    /// over the whole range of scales.
    #[test]
    fn poses_and_pose_agree(text in arb_design(), poses in arb_poses()) {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path().join("d.toml");
        std::fs::write(&d, &text).unwrap();
        let mut csv = String::from("xi_z,xi_x,phi\n");
        for [z, x, p] in poses.iter().take(6) {
            csv.push_str(&format!("{z:?},{x:?},{p:?}\n"));
        }
        let p = dir.path().join("p.csv");
        std::fs::write(&p, &csv).unwrap();
        let o = run_checked(&d, &["--poses", p.to_str().unwrap()])?;
        prop_assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let rows = String::from_utf8(o.stdout).unwrap();
        for row in rows.lines().skip(1) {
            let f: Vec<&str> = row.split(',').collect();
            let o = run_checked(&d, &["--json", "--pose", &f[..3].join(",")])?;
            let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            prop_assert_eq!(j["status"].as_str().unwrap(), f[3], "{}", row);
            if f[3] == "ok" {
                let (batch, one): (f64, f64) = (f[4].parse().unwrap(), j["error_index"].as_f64().unwrap());
                prop_assert!((batch - one).abs() <= 1e-9 * one, "{} vs {}", batch, one);
            }
        }
    }
}
