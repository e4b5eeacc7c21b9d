//! Property tests of the `uru3 serve` API: generated request bodies and queries, valid and
//! mutated (truncated, garbage bytes, huge and non-finite numbers, duplicate, missing and
//! unknown keys, wrong types), sent to one real server. Every answer comes within a time bound,
//! is 200 with finite numbers where the pose is `ok`, or a 4xx JSON error that names the field
//! the mutation touched; the server survives all of it.

mod serve_common;

use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRunner};
use serde_json::Value;
use serve_common::{example, Server};
use std::time::{Duration, Instant};

const FIELDS: [&str; 3] = ["xi_z", "xi_x", "phi"];
const LIMITS: [(f64, f64); 3] = [
    (-std::f64::consts::TAU, std::f64::consts::TAU),
    (0.0, std::f64::consts::PI),
    (-std::f64::consts::TAU, std::f64::consts::TAU),
];
const BOUND: Duration = Duration::from_secs(5);

/// How a body is built from three angles.
#[derive(Debug, Clone)]
enum Mutation {
    None,
    /// Cut to this many bytes (less than the whole).
    Truncate(usize),
    /// These bytes inserted at this offset.
    Garbage(usize, Vec<u8>),
    /// The field's value replaced by this token (a huge, non-finite or ill-typed value).
    Token(usize, &'static str),
    /// The field given twice.
    Duplicate(usize),
    /// The field left out.
    Missing(usize),
    /// An extra key.
    Unknown,
}

fn body(v: [f64; 3], m: &Mutation) -> Vec<u8> {
    let pairs: Vec<(String, String)> = FIELDS
        .iter()
        .zip(v)
        .map(|(k, x)| (k.to_string(), format!("{x:?}")))
        .collect();
    let mut pairs = pairs;
    match m {
        Mutation::Token(i, t) => pairs[*i].1 = t.to_string(),
        Mutation::Duplicate(i) => pairs.push(pairs[*i].clone()),
        Mutation::Missing(i) => {
            pairs.remove(*i);
        }
        Mutation::Unknown => pairs.push(("psi".into(), "1".into())),
        _ => {}
    }
    let text = format!(
        "{{{}}}",
        pairs
            .iter()
            .map(|(k, x)| format!("\"{k}\": {x}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let mut bytes = text.into_bytes();
    match m {
        Mutation::Truncate(n) => bytes.truncate(n % bytes.len()),
        Mutation::Garbage(at, g) => {
            let at = at % (bytes.len() + 1);
            bytes.splice(at..at, g.iter().copied());
        }
        _ => {}
    }
    bytes
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let token = prop::sample::select(vec![
        "1e308",
        "-1e308",
        "1e999",
        "-1e999",
        "NaN",
        "Infinity",
        "-Infinity",
        "\"0.5\"",
        "[0.5]",
        "null",
        "true",
        "{}",
        "18446744073709551616",
    ]);
    prop_oneof![
        2 => Just(Mutation::None),
        1 => (0usize..200).prop_map(Mutation::Truncate),
        1 => (0usize..200, prop::collection::vec(any::<u8>(), 1..6))
            .prop_map(|(a, g)| Mutation::Garbage(a, g)),
        1 => (0usize..3, token).prop_map(|(i, t)| Mutation::Token(i, t)),
        1 => (0usize..3).prop_map(Mutation::Duplicate),
        1 => (0usize..3).prop_map(Mutation::Missing),
        1 => Just(Mutation::Unknown),
    ]
}

/// Angles mostly within the limits, sometimes beyond.
fn angles() -> impl Strategy<Value = [f64; 3]> {
    [-8.0f64..8.0, -1.0f64..4.0, -8.0f64..8.0]
}

/// Under status `ok` every number of an evaluation is there (no `null` but `reason`).
fn check_ok_numbers(v: &Value, key: &str) -> Result<(), TestCaseError> {
    match v {
        Value::Null => prop_assert!(key == "reason", "{key} is null in an ok answer"),
        Value::Number(n) => prop_assert!(n.as_f64().is_some_and(f64::is_finite)),
        Value::Array(a) => {
            for x in a {
                check_ok_numbers(x, key)?;
            }
        }
        Value::Object(o) => {
            for (k, x) in o {
                check_ok_numbers(x, k)?;
            }
        }
        _ => {}
    }
    Ok(())
}

/// A refusal: status 400 and a JSON error; starting with `start` when given.
fn check_refusal(status: u16, text: &str, start: Option<&str>) -> Result<(), TestCaseError> {
    prop_assert_eq!(status, 400, "{}", text);
    let v: Value = serde_json::from_str(text).map_err(|e| TestCaseError::fail(e.to_string()))?;
    let msg = v["error"].as_str().unwrap_or_default();
    prop_assert!(!msg.is_empty() && !msg.contains('\n'), "{}", text);
    if let Some(start) = start {
        prop_assert!(
            msg.starts_with(start),
            "'{}' should start with '{}'",
            msg,
            start
        );
    }
    Ok(())
}

#[test]
fn generated_pose_bodies_get_an_answer_or_a_named_refusal() {
    let server = Server::start(&example("optimum.toml"));
    let mut runner = TestRunner::new(Config {
        cases: 512,
        failure_persistence: None,
        ..Config::default()
    });
    runner
        .run(&(angles(), mutation(), any::<bool>()), |(v, m, geo)| {
            let path = if geo { "/api/geometry" } else { "/api/eval" };
            let b = body(v, &m);
            let t = Instant::now();
            let (status, text) = server.post(path, &b);
            prop_assert!(t.elapsed() < BOUND, "{:?}", t.elapsed());
            // The first angle out of range, in the order the server checks them.
            let out = (0..3).find(|&i| !(LIMITS[i].0..=LIMITS[i].1).contains(&v[i]));
            let named = |i: usize| format!("{}: ", FIELDS[i]);
            match &m {
                Mutation::None => match out {
                    Some(i) => check_refusal(
                        status,
                        &text,
                        Some(&format!("{}{:?} is out of range", named(i), v[i])),
                    )?,
                    None => {
                        prop_assert_eq!(status, 200, "{}", text);
                        let a: Value = serde_json::from_str(&text).unwrap();
                        if !geo && a["status"] == "ok" {
                            check_ok_numbers(&a, "")?;
                        }
                    }
                },
                Mutation::Token(i, _) | Mutation::Duplicate(i) | Mutation::Missing(i) => {
                    // A token that is not JSON and a duplicate are refused before the values
                    // are read; otherwise an earlier field out of range is named first.
                    let before_values = match &m {
                        Mutation::Duplicate(_) => true,
                        Mutation::Token(_, t) => serde_json::from_str::<Value>(t).is_err(),
                        _ => false,
                    };
                    let first = match out {
                        Some(j) if j < *i && !before_values => j,
                        _ => *i,
                    };
                    check_refusal(status, &text, Some(&named(first)))?;
                }
                Mutation::Unknown => check_refusal(status, &text, Some("unknown field 'psi'"))?,
                Mutation::Truncate(_) => check_refusal(status, &text, None)?,
                Mutation::Garbage(..) => {
                    // Garbage can leave valid JSON (a digit or a space in the right place).
                    if status != 200 {
                        check_refusal(status, &text, None)?;
                    }
                }
            }
            Ok(())
        })
        .unwrap();
    assert_eq!(server.eval((0.3, 0.5, 0.9))["status"], "ok");
}

/// Query values: numbers within and beyond the limits, non-finite and not numbers.
fn query_value() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => (-8.0f64..8.0).prop_map(|x| format!("{x:?}")),
        1 => Just("inf".to_string()),
        1 => Just("NaN".to_string()),
        1 => Just("1e999".to_string()),
        1 => Just("1e308".to_string()),
        1 => Just("".to_string()),
        1 => Just("abc".to_string()),
        1 => Just("%zz".to_string()),
    ]
}

#[test]
fn generated_field_and_grid_queries_get_an_answer_or_a_named_refusal() {
    let server = Server::start(&example("optimum.toml"));
    let d = server.json("/api/design");
    let phi_limits = (
        d["limits"]["phi"][0].as_f64().unwrap(),
        d["limits"]["phi"][1].as_f64().unwrap(),
    );
    let mut runner = TestRunner::new(Config {
        cases: 256,
        failure_persistence: None,
        ..Config::default()
    });
    runner
        .run(
            &(query_value(), query_value(), any::<bool>(), any::<bool>()),
            |(x, z, swap, dup)| {
                let mut parts = vec![format!("xi_x={x}"), format!("xi_z={z}")];
                if swap {
                    parts.reverse();
                }
                if dup {
                    parts.push(parts[0].clone());
                }
                let q = parts.join("&");
                let t = Instant::now();
                let (status, text) = server.get(&format!("/api/field?{q}"));
                prop_assert!(t.elapsed() < BOUND);
                if status == 200 {
                    let a: Value = serde_json::from_str(&text).unwrap();
                    let phi = a["phi"].as_f64();
                    prop_assert!(phi.is_some_and(|p| (phi_limits.0..=phi_limits.1).contains(&p)));
                    prop_assert!(a["torsion"].as_f64().is_some_and(f64::is_finite));
                    prop_assert!(!dup);
                } else {
                    let v: Value = serde_json::from_str(&text)
                        .map_err(|e| TestCaseError::fail(e.to_string()))?;
                    let msg = v["error"].as_str().unwrap_or_default();
                    prop_assert_eq!(status, 400, "{}", text);
                    prop_assert!(
                        ["xi_x: ", "xi_z: ", "query: "]
                            .iter()
                            .any(|p| msg.starts_with(p)),
                        "{}",
                        msg
                    );
                }
                Ok(())
            },
        )
        .unwrap();
    runner
        .run(&(0usize..12, 0usize..12), |(nx, nz)| {
            let (status, text) = server.get(&format!("/api/grid?nx={nx}&nz={nz}"));
            if (2..=181).contains(&nx) && (3..=720).contains(&nz) {
                prop_assert_eq!(status, 200, "{}", text);
                let g: Value = serde_json::from_str(&text).unwrap();
                let cells = g["cells"].as_array().unwrap();
                prop_assert_eq!(cells.len(), nx * nz);
                for c in cells {
                    let phi = c["phi"].as_f64().unwrap();
                    prop_assert!((phi_limits.0..=phi_limits.1).contains(&phi));
                    if c["status"] == "ok" {
                        prop_assert!(c["error_index"].as_f64().is_some_and(f64::is_finite));
                    }
                }
            } else {
                let name = if (2..=181).contains(&nx) {
                    "nz: "
                } else {
                    "nx: "
                };
                check_refusal(status, &text, Some(name))?;
            }
            Ok(())
        })
        .unwrap();
}
