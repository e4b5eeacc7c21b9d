//! Property tests of the `uru3 serve` API: generated request bodies and queries, valid and
//! mutated (truncated, garbage bytes, huge and non-finite numbers, duplicate, missing and
//! unknown keys, wrong types), sent to one real server. Every answer comes within a time bound,
//! is 200 with finite numbers where the pose is `ok`, or a 4xx JSON error that names the field
//! the mutation touched; the server survives all of it. Generated request heads, well formed
//! and not (bytes in the request line and header lines, every kind of `Content-Length`, any
//! `Transfer-Encoding`), sent as raw bytes: each gets a whole answer in time with a JSON body,
//! the status the rules give.

mod serve_common;

use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRunner};
use serde_json::Value;
use serve_common::{example, read_answer, Server};
use std::io::Write;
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

/// A header line of a generated head.
#[derive(Debug, Clone)]
enum HeaderLine {
    /// `X-name: value`, well formed.
    Plain(String, String),
    /// Bytes that need not be a header at all (no line break).
    Bytes(Vec<u8>),
    /// `Content-Length: value`, the value as written.
    Length(String),
    /// `Transfer-Encoding: value`.
    Encoding(&'static str),
}

impl HeaderLine {
    fn bytes(&self) -> Vec<u8> {
        match self {
            Self::Plain(k, v) => format!("X-{k}: {v}").into_bytes(),
            Self::Bytes(b) => b.clone(),
            Self::Length(v) => format!("Content-Length: {v}").into_bytes(),
            Self::Encoding(v) => format!("Transfer-Encoding: {v}").into_bytes(),
        }
    }
}

/// A request line: well formed, or bytes that need not be one.
#[derive(Debug, Clone)]
enum RequestLine {
    Post,
    Get,
    Version(u8, u8),
    Bytes(Vec<u8>),
    /// The POST line with the byte at this index replaced.
    Flipped(usize, u8),
}

const POST: &str = "POST /api/eval HTTP/1.1";

impl RequestLine {
    fn bytes(&self) -> Vec<u8> {
        match self {
            Self::Post => POST.into(),
            Self::Get => "GET /api/design HTTP/1.1".into(),
            Self::Version(a, b) => format!("POST /api/eval HTTP/{a}.{b}").into_bytes(),
            Self::Bytes(b) => b.clone(),
            Self::Flipped(i, b) => {
                let mut l = POST.as_bytes().to_vec();
                l[i % POST.len()] = *b;
                l
            }
        }
    }
}

/// Bytes of one line: anything but a line break.
fn line_bytes() -> impl Strategy<Value = Vec<u8>> {
    prop::collection::vec(
        any::<u8>().prop_filter("no line break", |b| *b != b'\n'),
        0..40,
    )
}

fn length_value() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => (0u64..6000).prop_map(|n| n.to_string()),
        1 => "[0-9]{1,30}",
        1 => prop::sample::select(vec![
            "-1", "+5", "5,5", "5, 6", "0x10", "", "1e3", "٣", "4096", "4097", "10485760",
            "18446744073709551615", "18446744073709551616",
        ])
        .prop_map(String::from),
        1 => "[ -~]{0,8}",
    ]
}

fn header_line() -> impl Strategy<Value = HeaderLine> {
    prop_oneof![
        2 => ("[A-Za-z0-9-]{1,10}", "[!-~][ -~]{0,20}").prop_map(|(k, v)| HeaderLine::Plain(k, v)),
        1 => line_bytes().prop_map(HeaderLine::Bytes),
        2 => length_value().prop_map(HeaderLine::Length),
        1 => prop::sample::select(vec!["chunked", "gzip", "gzip, chunked", ""]).prop_map(HeaderLine::Encoding),
    ]
}

fn request_line() -> impl Strategy<Value = RequestLine> {
    prop_oneof![
        2 => Just(RequestLine::Post),
        1 => Just(RequestLine::Get),
        1 => (0u8..10, 0u8..10).prop_map(|(a, b)| RequestLine::Version(a, b)),
        1 => line_bytes().prop_map(RequestLine::Bytes),
        2 => (0usize..64, any::<u8>().prop_filter("no line break", |b| *b != b'\n'))
            .prop_map(|(i, b)| RequestLine::Flipped(i, b)),
    ]
}

/// What the server must answer a head whose lines are all well formed (a well-formed request
/// line and only `Plain`, `Length` and `Encoding` headers), by RFC 9110/9112 as this server
/// applies them, header by header: `Some(status)` for a refusal of the head, `None` when the
/// head is accepted with the body length returned in `length`.
fn expected_refusal(headers: &[HeaderLine], length: &mut u64) -> Option<u16> {
    let mut declared: Option<u64> = None;
    for h in headers {
        match h {
            HeaderLine::Encoding(_) => return Some(411),
            HeaderLine::Length(v) => {
                if v.is_empty() || !v.bytes().all(|b| b.is_ascii_digit()) {
                    return Some(400);
                }
                let Ok(n) = v.parse::<u64>() else {
                    return Some(400);
                };
                if declared.is_some_and(|d| d != n) {
                    return Some(400);
                }
                declared = Some(n);
            }
            _ => {}
        }
    }
    *length = declared.unwrap_or(0);
    (*length > 4096).then_some(413)
}

/// The body length the generated headers declare, if one well-formed length is given.
fn declared_length(headers: &[HeaderLine]) -> Option<u64> {
    let lengths: Vec<u64> = headers
        .iter()
        .filter_map(|h| match h {
            HeaderLine::Length(v) if v.bytes().all(|b| b.is_ascii_digit()) => v.parse().ok(),
            _ => None,
        })
        .collect();
    match lengths[..] {
        [] => Some(0),
        [n, ..] if lengths.iter().all(|&m| m == n) => Some(n),
        _ => None,
    }
}

#[test]
fn generated_malformed_heads_get_a_json_answer_in_time() {
    let server = Server::start_with(&example("reference.toml"), &["--timeout-ms", "3000"]);
    let host = server.addr().to_string();
    let pose = br#"{"xi_z": 0.3, "xi_x": 0.5, "phi": 0.9}"#;
    let mut runner = TestRunner::new(Config {
        cases: 400,
        failure_persistence: None,
        ..Config::default()
    });
    let (refused, answered) = (std::cell::Cell::new(0), std::cell::Cell::new(0));
    runner
        .run(
            &(request_line(), prop::collection::vec(header_line(), 0..5)),
            |(line, headers)| {
                let mut head = line.bytes();
                head.extend_from_slice(
                    format!("\r\nHost: {host}\r\nContent-Type: application/json\r\n").as_bytes(),
                );
                for h in &headers {
                    head.extend(h.bytes());
                    head.extend_from_slice(b"\r\n");
                }
                head.extend_from_slice(b"\r\n");
                // The body as long as declared (the pose padded with spaces or cut), when
                // the declared length is one the server could wait for.
                if let Some(n) = declared_length(&headers).filter(|&n| n <= 4096) {
                    let mut body = pose.to_vec();
                    body.resize(n as usize, b' ');
                    head.extend(body);
                }
                let mut s = server.connect();
                s.set_read_timeout(Some(BOUND)).unwrap();
                let t = Instant::now();
                let _ = s.write_all(&head);
                let answer = read_answer(&mut s);
                prop_assert!(t.elapsed() < BOUND, "{:?}", t.elapsed());
                let Some((status, head_text, body)) = answer else {
                    return Err(TestCaseError::fail(format!(
                        "no whole answer to {:?}",
                        String::from_utf8_lossy(&head)
                    )));
                };
                let text = String::from_utf8_lossy(&body);
                let v: Value = serde_json::from_str(&text).map_err(|e| {
                    TestCaseError::fail(format!("{status} {head_text}: not JSON ({e}): {text:?}"))
                })?;
                prop_assert!(
                    [200, 400, 404, 405, 411, 413, 415, 431, 505].contains(&status),
                    "{} {}",
                    status,
                    text
                );
                if status >= 400 {
                    let msg = v["error"].as_str().unwrap_or_default();
                    prop_assert!(!msg.is_empty() && !msg.contains('\n'), "{}", text);
                }
                // Well-formed lines: the status is the one the rules give.
                let well_formed = matches!(line, RequestLine::Post | RequestLine::Get)
                    && headers.iter().all(|h| !matches!(h, HeaderLine::Bytes(_)));
                if well_formed {
                    let mut length = 0;
                    match expected_refusal(&headers, &mut length) {
                        Some(want) => {
                            prop_assert_eq!(status, want, "{}", text);
                            refused.set(refused.get() + 1);
                        }
                        None => {
                            prop_assert!(
                                ![411, 413, 431, 505].contains(&status),
                                "{} {}",
                                status,
                                text
                            );
                            answered.set(answered.get() + 1);
                        }
                    }
                }
                if let RequestLine::Version(a, b) = line {
                    if (a, b) != (1, 0) && (a, b) != (1, 1) && status != 400 {
                        prop_assert_eq!(status, 505, "{}", text);
                    }
                }
                Ok(())
            },
        )
        .unwrap();
    let (refused, answered) = (refused.get(), answered.get());
    eprintln!("well-formed heads: {refused} refused by their headers, {answered} passed on");
    assert!(refused > 20 && answered > 20, "{refused} {answered}");
    assert_eq!(server.eval((0.3, 0.5, 0.9))["status"], "ok");
}

/// A request followed on the same connection by a head the gate refuses (here the case the
/// generated heads found: an empty header line ends the first head, so `X-A: a` is read as the
/// next request line): the first request's answer arrives whole before the refusal closes the
/// connection, every time, also when the first answer is slow to start. The end of the stream
/// that a refusal gives hyper used to race that answer, and could drop it.
#[test]
fn a_refused_pipelined_head_does_not_cut_off_the_answer_before_it() {
    let server = Server::start_with(&example("reference.toml"), &["--timeout-ms", "3000"]);
    let host = server.addr().to_string();
    let pose = r#"{"xi_z": 0.3, "xi_x": 0.5, "phi": 0.9}"#;
    let firsts = [
        format!("POST /api/eval HTTP/1.1\r\nHost: {host}\r\nContent-Type: application/json\r\n\r\n"),
        format!(
            "POST /api/eval HTTP/1.1\r\nHost: {host}\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{pose}",
            pose.len()
        ),
        format!("GET /api/design HTTP/1.1\r\nHost: {host}\r\n\r\n"),
    ];
    for round in 0..60 {
        let first = &firsts[round % firsts.len()];
        let mut s = server.connect();
        s.set_read_timeout(Some(BOUND)).unwrap();
        let bytes = format!("{first}X-A: a\r\n\r\n");
        s.write_all(bytes.as_bytes()).unwrap();
        let answer = read_answer(&mut s);
        let Some((status, _, body)) = answer else {
            panic!("round {round}: no whole answer to {bytes:?}");
        };
        let v: Value = serde_json::from_slice(&body).unwrap_or_else(|e| {
            panic!(
                "round {round}: {status}: not JSON ({e}): {:?}",
                String::from_utf8_lossy(&body)
            )
        });
        assert!(
            status == 200 || v["error"].is_string(),
            "round {round}: {status} {v}"
        );
    }
}
