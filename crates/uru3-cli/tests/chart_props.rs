//! `uru3 chart`: property tests of resume and merge over generated tables. A valid
//! table of the sweep is generated (every status the chart writes, optional cells empty or
//! not), then mutated: a cell replaced by text, `nan`, `inf`, `1e999`, a negative or huge
//! number; random bytes inserted (invalid UTF-8, quotes, line ends); the last line torn; a point
//! given twice, once conflicting, once written another way (`0.2` for `0.200000`); another seed
//! or budget; another header. Resume and merge must end within a time bound, never panic, and
//! either refuse with exit status 2 and one line naming the file and line, or succeed with a
//! table of finite numbers; where the mutation says which, that one.

mod chart_support;

use chart_support::*;
use proptest::prelude::*;
use std::path::Path;
use std::process::Output;

/// The chart table's columns.
fn header() -> Vec<&'static str> {
    CHART_HEADER.split(',').collect()
}

/// One generated row: its point, status (0 ok, 1 misses a margin, 2 no field, 3 no design),
/// twelve values in (0.01, 6) and which optional cells are empty.
#[derive(Debug, Clone)]
struct Gen {
    status: u8,
    values: [f64; 12],
    empty: [bool; 7],
    elbow: [bool; 3],
    seconds: f64,
}

fn gen() -> impl Strategy<Value = Gen> {
    (
        0u8..4,
        prop::array::uniform12(0.01f64..6.0),
        prop::array::uniform7(any::<bool>()),
        prop::array::uniform3(any::<bool>()),
        0.0f64..100.0,
    )
        .prop_map(|(status, values, empty, elbow, seconds)| Gen {
            status,
            values,
            empty,
            elbow,
            seconds,
        })
}

/// Columns 3–14 of a row with a design, from twelve values in (0.01, 6): a design the default
/// spec can have (`rb/rp` in [0.5, 3], `psi` in [0.05, 1.52] with the platform centre at least
/// rp above the base for `zeta ≥ −0.1`, `l3 = l2` in [0.3, 4]), `lower_bound ≤
/// continuity_bound`, and measures between the margin 0.05 and 1.
fn design_values(v: &[f64; 12]) -> [f64; 12] {
    let f = |x: f64| x / 6.0;
    let rb = 0.5 + 2.5 * f(v[0]);
    // tan(0.1) < 0.11: rb tan psi + tan zeta ≥ 1 at zeta = −0.1.
    let psi = ((1.11 + f(v[1])) / rb).atan();
    let l2 = 0.3 + 3.7 * f(v[2]);
    let measure = |x: f64| 0.05 + 0.95 * f(x);
    [
        rb,
        psi,
        l2,
        l2,
        v[4],
        v[5].min(v[6]),
        v[5].max(v[6]),
        v[7],
        v[8],
        measure(v[9]),
        measure(v[10]),
        measure(v[11]),
    ]
}

fn row(xi: f64, zeta: f64, g: &Gen) -> Vec<String> {
    let mut r = vec![format!("{xi:.6}"), format!("{zeta:.6}")];
    let num = |v: f64| format!("{v:?}");
    if g.status < 2 {
        r.push(["ok", "field misses a margin"][g.status as usize].into());
        let values = design_values(&g.values);
        let mut opt = g.empty.iter();
        for (c, &v) in (3..=14).zip(&values) {
            let optional = [7, 8, 9, 10, 12, 13, 14].contains(&c);
            if optional && *opt.next().unwrap() {
                r.push(String::new());
            } else {
                r.push(num(v));
            }
        }
        r.push(num(xi));
        r.push(g.elbow.iter().map(|&b| if b { '+' } else { '-' }).collect());
    } else {
        r.push(
            [
                "no continuous singularity-free field",
                "no design: boom; it failed",
            ][g.status as usize - 2]
                .into(),
        );
        r.extend(std::iter::repeat_n(String::new(), 12));
        r.push(num(if g.status == 2 { xi * 0.5 } else { 0.0 }));
        r.push(String::new());
    }
    r.extend(["1".into(), "48".into(), format!("{:.3}", g.seconds)]);
    r
}

#[derive(Debug, Clone)]
enum Mutation {
    None,
    /// Replace the cell (row, column) by the text.
    Cell(usize, usize, String),
    /// Tear the last row, keeping this fraction of it (but not its line end).
    Torn(f64),
    /// Insert bytes at this fraction of the file.
    Bytes(f64, Vec<u8>),
    /// Append a copy of a row with one value changed.
    Conflict(usize),
    /// Append a copy of a row with its key written another way and other seconds.
    SameTwoWays(usize),
    /// Another seed (true) or budget (false) in a row.
    Settings(usize, bool),
    /// A value no design of the spec can have in a row (which kind, and how far out, in
    /// (0, 1)).
    Corrupt(usize, u8, f64),
    /// Another header.
    Header,
}

/// The row `r` with a value no design of the default spec can have (`kind`, `x` in (0, 1)),
/// and the column the refusal must name.
fn corrupt(r: &mut [String], kind: u8, x: f64) -> usize {
    let num = |v: f64| format!("{v:?}");
    match kind % 8 {
        0 => {
            r[4] = num(1.52 + 1.5 * x);
            4
        }
        1 => {
            r[4] = num(-x);
            4
        }
        2 => {
            r[3] = num(0.5 * (1.0 - 0.99 * x));
            3
        }
        3 => {
            let l = num(4.0 + 10f64.powf(11.0 * x));
            r[5] = l.clone();
            r[6] = l;
            5
        }
        4 => {
            let l2: f64 = r[5].parse().unwrap_or(1.0);
            r[6] = num(l2 + 0.01 + 0.1 * x);
            6
        }
        5 => {
            let c = 12 + (x * 2.99) as usize;
            r[c] = num(1.0 + x);
            c
        }
        6 => {
            let cont: f64 = r[9].parse().unwrap_or(1.0);
            r[9] = num(cont);
            r[8] = num(cont * (1.0 + x) + 1e-3);
            8
        }
        _ => {
            // Below the margin 0.05: refused under `ok` only.
            r[13] = num(0.05 * (1.0 - 0.99 * x));
            13
        }
    }
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let text = prop_oneof![
        Just("abc".to_string()),
        Just("nan".to_string()),
        Just("NaN".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("1e999".to_string()),
        Just("-1e999".to_string()),
        Just("-1".to_string()),
        Just("-0.5".to_string()),
        Just("1e300".to_string()),
        Just(String::new()),
        Just(" 1".to_string()),
        "[ -~]{0,8}",
    ];
    prop_oneof![
        2 => Just(Mutation::None),
        4 => (0usize..4, 0usize..20, text).prop_map(|(r, c, t)| Mutation::Cell(r, c, t)),
        1 => (0.01f64..0.99).prop_map(Mutation::Torn),
        2 => (0.0f64..1.0, prop::collection::vec(any::<u8>(), 1..6)).prop_map(|(a, b)| Mutation::Bytes(a, b)),
        1 => (0usize..4).prop_map(Mutation::Conflict),
        1 => (0usize..4).prop_map(Mutation::SameTwoWays),
        1 => (0usize..4, any::<bool>()).prop_map(|(r, s)| Mutation::Settings(r, s)),
        4 => (0usize..4, any::<u8>(), 0.001f64..0.999).prop_map(|(r, k, x)| Mutation::Corrupt(r, k, x)),
        1 => Just(Mutation::Header),
    ]
}

/// What the mutation implies for a run.
#[derive(Debug, PartialEq)]
enum Expect {
    /// Success; the table written is this text.
    Table(String),
    /// Refused, the message containing this.
    Refused(String),
    /// Either a located refusal or a success with finite numbers.
    Either,
}

fn is_non_finite(t: &str) -> bool {
    t.parse::<f64>().is_ok_and(|v| !v.is_finite())
}

/// The files of one kind of chart: its table, its page and the table's width.
#[derive(Clone, Copy)]
struct Files {
    table: &'static str,
    page: &'static str,
    width: usize,
}

const CHART: Files = Files {
    table: "chart.csv",
    page: "chart.html",
    width: 20,
};

/// Check a run against the expectation and the general rules.
fn check(o: &Output, out: &Path, expect: &Expect) -> Result<(), TestCaseError> {
    check_files(o, out, expect, CHART)
}

/// [`check`] for the table and page of `f`.
fn check_files(o: &Output, out: &Path, expect: &Expect, f: Files) -> Result<(), TestCaseError> {
    let e = stderr(o);
    prop_assert!(!e.contains("panicked"), "{}", e);
    match o.status.code() {
        Some(2) => {
            prop_assert_eq!(e.trim_end().lines().count(), 1, "{}", e);
            // Located: a file and line (chart.csv:N).
            let file = format!("{}:", f.table);
            let at = e.find(&file).map(|i| &e[i + file.len()..]);
            prop_assert!(
                at.is_some_and(|a| a.starts_with(|c: char| c.is_ascii_digit())),
                "not located: {}",
                e
            );
            match expect {
                Expect::Table(_) => prop_assert!(false, "refused a valid table: {}", e),
                Expect::Refused(want) => {
                    prop_assert!(e.contains(want.as_str()), "expected '{}' in {}", want, e)
                }
                Expect::Either => {}
            }
        }
        Some(0) => {
            let text = std::fs::read_to_string(out.join(f.table)).unwrap();
            let mut r = csv::Reader::from_reader(text.as_bytes());
            for rec in r.records() {
                let rec = rec.unwrap();
                prop_assert_eq!(rec.len(), f.width);
                for cell in rec.iter() {
                    prop_assert!(!is_non_finite(cell), "non-finite '{}' in\n{}", cell, text);
                }
            }
            prop_assert!(out.join(f.page).exists());
            match expect {
                Expect::Table(want) => prop_assert_eq!(&text, want),
                Expect::Refused(want) => prop_assert!(false, "accepted ({}): {}", want, text),
                Expect::Either => {}
            }
        }
        other => prop_assert!(false, "exit {:?}: {}", other, e),
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 40, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn resume_and_merge_of_generated_tables(
        two_zetas in any::<bool>(),
        gens in prop::array::uniform4(gen()),
        m in mutation(),
    ) {
        let xs = [0.2, 0.4];
        let zs: &[f64] = if two_zetas { &[-0.1, 0.0] } else { &[0.0] };
        let points: Vec<(f64, f64)> = xs.iter().flat_map(|&x| zs.iter().map(move |&z| (x, z))).collect();
        let rows: Vec<Vec<String>> = points.iter().zip(&gens).map(|(&(x, z), g)| row(x, z, g)).collect();
        let n = rows.len();
        let valid = csv_text(CHART_HEADER, &rows);
        let mut sweep = points.clone();
        let (text, resume_expect, merge_expect): (Vec<u8>, Expect, Expect) = match &m {
            Mutation::None => (valid.clone().into_bytes(), Expect::Table(valid.clone()), Expect::Table(valid.clone())),
            Mutation::Cell(r, c, t) => {
                let (r, c) = (r % n, *c);
                let mut rs = rows.clone();
                rs[r][c] = t.clone();
                let located = format!("chart.csv:{}: {}", r + 2, header()[c]);
                let e = if is_non_finite(t) {
                    Expect::Refused(located)
                } else {
                    Expect::Either
                };
                let e2 = if is_non_finite(t) { Expect::Refused(format!("chart.csv:{}:", r + 2)) } else { Expect::Either };
                (csv_text(CHART_HEADER, &rs).into_bytes(), e, e2)
            }
            Mutation::Torn(f) => {
                let last_start = valid[..valid.len() - 1].rfind('\n').unwrap() + 1;
                let keep = last_start + ((valid.len() - 1 - last_start) as f64 * f).max(1.0) as usize;
                sweep.pop();
                let kept = valid[..last_start].to_string();
                (
                    valid.as_bytes()[..keep].to_vec(),
                    Expect::Table(kept),
                    Expect::Refused(format!("chart.csv:{}: the last line is incomplete", n + 1)),
                )
            }
            Mutation::Bytes(f, b) => {
                let mut t = valid.clone().into_bytes();
                let at = ((t.len() as f64) * f) as usize;
                t.splice(at..at, b.iter().copied());
                (t, Expect::Either, Expect::Either)
            }
            Mutation::Conflict(r) => {
                let r = r % n;
                let mut rs = rows.clone();
                let mut x = rows[r].clone();
                if gens[r].status < 2 {
                    // Another design of the spec: the largest base keeps the height.
                    x[3] = "3".into();
                } else {
                    x[2] = "no design: another failure".into();
                }
                rs.push(x);
                let want = format!("chart.csv:{}: {}: the point", n + 2, if gens[r].status < 2 { "rb_over_rp" } else { "status" });
                (csv_text(CHART_HEADER, &rs).into_bytes(), Expect::Refused(want.clone()), Expect::Refused(want))
            }
            Mutation::SameTwoWays(r) => {
                let r = r % n;
                let mut rs = rows.clone();
                let mut x = rows[r].clone();
                x[0] = format!("{:?}", points[r].0);
                x[1] = format!("{:?}", points[r].1);
                x[19] = "123.0".into();
                rs.push(x);
                (csv_text(CHART_HEADER, &rs).into_bytes(), Expect::Table(valid.clone()), Expect::Table(valid.clone()))
            }
            Mutation::Settings(r, seed) => {
                let r = r % n;
                let mut rs = rows.clone();
                let (c, v) = if *seed { (17, "2") } else { (18, "1200") };
                rs[r][c] = v.into();
                let name = header()[c];
                (
                    csv_text(CHART_HEADER, &rs).into_bytes(),
                    Expect::Refused(format!("chart.csv:{}: {name}: the row for", r + 2)),
                    Expect::Refused(format!(": {name}: the row for")),
                )
            }
            Mutation::Corrupt(r, kind, x) => {
                let r = r % n;
                let mut rs = rows.clone();
                let c = corrupt(&mut rs[r], *kind, *x);
                // Under 'field misses a margin' a measure below the margin is a valid row.
                let e = if kind % 8 == 7 && gens[r].status == 1 {
                    Expect::Either
                } else {
                    Expect::Refused(format!("chart.csv:{}: {}", r + 2, header()[c]))
                };
                let e2 = match &e {
                    Expect::Refused(w) => Expect::Refused(w.clone()),
                    _ => Expect::Either,
                };
                (csv_text(CHART_HEADER, &rs).into_bytes(), e, e2)
            }
            Mutation::Header => {
                let h = CHART_HEADER.replace("seed,budget", "budget,seed");
                (
                    csv_text(&h, &rows).into_bytes(),
                    Expect::Refused("chart.csv:1: header".into()),
                    Expect::Refused("chart.csv:1: header".into()),
                )
            }
        };
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path().join("resume");
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("chart.csv"), &text).unwrap();
        let list = |v: Vec<f64>| {
            let mut v: Vec<String> = v.iter().map(|x| x.to_string()).collect();
            v.dedup();
            v.join(",")
        };
        let xs_arg = list(sweep.iter().map(|p| p.0).collect());
        let mut zs_sorted: Vec<f64> = sweep.iter().map(|p| p.1).collect();
        zs_sorted.sort_by(f64::total_cmp);
        let zs_arg = list(zs_sorted);
        // The sweep arguments give the product of their lists: a torn table's sweep drops its
        // last point, which with two zetas is not a product; then only the shard holding the
        // kept points is run.
        let mut args = vec!["chart", "--quiet", "--out", s(&d), "--budget", "48", "--xi-x-max", &xs_arg, "--zeta", &zs_arg];
        let product = xs_arg.split(',').count() * zs_arg.split(',').count();
        if product != sweep.len() {
            // Only with a torn table of four points: keep the first three with xi 0.2, zeta
            // -0.1 and 0; the two at 0.2 form a sweep.
            prop_assume!(false);
        }
        let o = uru3_quick(&args);
        check(&o, &d, &resume_expect)?;
        if resume_expect == Expect::Either && o.status.success() {
            // A success reuses every row: nothing was computed.
            prop_assert!(String::from_utf8_lossy(&o.stdout).contains("(0 computed now"), "{}", String::from_utf8_lossy(&o.stdout));
        }
        args.clear();

        // Merge: the mutated table as one shard, a valid copy of one of its rows (other
        // seconds) as another.
        let a = dir.path().join("a");
        let b = dir.path().join("b");
        std::fs::create_dir_all(&a).unwrap();
        std::fs::create_dir_all(&b).unwrap();
        std::fs::write(a.join("chart.csv"), &text).unwrap();
        let mut copy = rows[0].clone();
        copy[19] = "0.5".into();
        std::fs::write(b.join("chart.csv"), csv_text(CHART_HEADER, &[copy])).unwrap();
        // Resumed alone, the valid shard gets the record of its spec, against which the
        // merge checks the other shard's rows.
        let (bx, bz) = (points[0].0.to_string(), points[0].1.to_string());
        let o = uru3_quick(&["chart", "--quiet", "--out", s(&b), "--budget", "48", "--xi-x-max", &bx, "--zeta", &bz]);
        prop_assert!(o.status.success(), "{}", stderr(&o));
        prop_assert!(b.join("chart.spec.json").exists());
        let m = dir.path().join("merged");
        let o = uru3_quick(&["chart", "merge", "--out", s(&m), s(&a), s(&b)]);
        check(&o, &m, &merge_expect)?;
    }
}

/// A generated reach or margin table: kind 0 reach (zeta -0.1 and 0), 1 margin (0.02, 0.08);
/// per row six values in (0, 1.2) and which optional cells are empty.
fn reach_or_margin(
    kind: usize,
    values: &[[f64; 6]; 2],
    empty: &[[bool; 4]; 2],
) -> Vec<Vec<String>> {
    let num = |v: f64| format!("{v:?}");
    (0..2)
        .map(|i| {
            let (v, e) = (&values[i], &empty[i]);
            let opt = |j: usize, x: f64| if e[j] { String::new() } else { num(x) };
            let mut r = if kind == 0 {
                let zeta = ["-0.100000", "0.000000"][i];
                vec![
                    zeta.into(),
                    num(v[0]),
                    opt(0, v[1] * 50.0),
                    // lower_bound ≤ continuity_bound.
                    opt(1, v[2].min(v[3]) * 50.0),
                    opt(2, v[2].max(v[3]) * 50.0),
                    opt(3, v[4] * 50.0),
                ]
            } else {
                let margin = ["0.020000", "0.080000"][i];
                vec![
                    margin.into(),
                    // zeta 0 lies in the free range: the free reach is the better of the
                    // two, given whenever the fixed one is.
                    if e[1] {
                        String::new()
                    } else {
                        opt(0, v[0].min(v[1]))
                    },
                    opt(1, v[0].max(v[1])),
                    opt(2, v[2] - 0.6),
                    "0.000000".into(),
                    "2.0".into(),
                ]
            };
            r.extend(["1".into(), "48".into(), format!("{:.3}", v[5] * 10.0)]);
            r
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, failure_persistence: None, ..ProptestConfig::default() })]

    /// The reach and margin tables through resume and merge: valid, a cell replaced, bytes
    /// inserted.
    #[test]
    fn resume_and_merge_of_generated_reach_and_margin_tables(
        kind in 0usize..2,
        values in prop::array::uniform2(prop::array::uniform6(0.001f64..1.2)),
        empty in prop::array::uniform2(prop::array::uniform4(any::<bool>())),
        m in mutation(),
    ) {
        let rows = reach_or_margin(kind, &values, &empty);
        let (f, header, what, sweep) = if kind == 0 {
            (Files { table: "reach.csv", page: "reach.html", width: 9 }, REACH_HEADER, "reach", ["--zeta", "-0.1,0"])
        } else {
            (Files { table: "margin.csv", page: "margin.html", width: 9 }, MARGIN_HEADER, "margin", ["--margin", "0.02,0.08"])
        };
        let valid = csv_text(header, &rows);
        let names: Vec<&str> = header.split(',').collect();
        let (text, expect) = match &m {
            Mutation::Cell(r, c, t) => {
                let (r, c) = (r % 2, c % 9);
                let mut rs = rows.clone();
                rs[r][c] = t.clone();
                let e = if is_non_finite(t) {
                    Expect::Refused(format!("{}:{}: {}", f.table, r + 2, names[c]))
                } else {
                    Expect::Either
                };
                (csv_text(header, &rs).into_bytes(), e)
            }
            Mutation::Bytes(x, b) => {
                let mut t = valid.clone().into_bytes();
                let at = ((t.len() as f64) * x) as usize;
                t.splice(at..at, b.iter().copied());
                (t, Expect::Either)
            }
            _ => (valid.clone().into_bytes(), Expect::Table(valid.clone())),
        };
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path().join("resume");
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join(f.table), &text).unwrap();
        let mut args = vec!["chart", what, "--quiet", "--out", s(&d), "--budget", "48"];
        args.extend(sweep);
        let o = uru3_quick(&args);
        check_files(&o, &d, &expect, f)?;
        if o.status.success() {
            prop_assert!(String::from_utf8_lossy(&o.stdout).contains("(0 computed now"));
        }
        let a = dir.path().join("a");
        std::fs::create_dir_all(&a).unwrap();
        std::fs::write(a.join(f.table), &text).unwrap();
        let merged = dir.path().join("merged");
        let o = uru3_quick(&["chart", "merge", "--out", s(&merged), s(&a)]);
        check_files(&o, &merged, &expect, f)?;
    }
}
