//! One range for every pose a user gives, the library's
//! [`uru3::model::pose::POSE_LIMITS`] (`0 <= xi_x <= π`, `|xi_z|, |phi| <= 2π`, rad). Generated
//! poses, inside (ends included) and with one angle outside (degrees typed for radians, just past
//! an end, far out): every command that reads a pose (`eval --pose`, `eval --poses`, `tolerance
//! --pose`, `export mjcf --pose`, `fk --start`, `prototype --poses`, `serve`'s `/api/eval`)
//! refuses the same ones, with status 2 (400 for the server) and one line naming the place and
//! the angle, and accepts the same ones (no range refusal; a pose may still be unreachable).

mod common;
mod serve_common;

use common::{stderr, uru3, write};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRunner};
use serve_common::{error_of, example, Server};
use std::f64::consts::{PI, TAU};
use std::path::Path;
use uru3::model::pose::{Pose, POSE_LIMITS, TURN_BOUND, XI_X_RANGE};

const NAMES: [&str; 3] = ["xi_z", "xi_x", "phi"];

fn up(x: f64) -> f64 {
    x.next_up()
}

fn down(x: f64) -> f64 {
    x.next_down()
}

/// A value in `[lo, hi]`, its ends often.
fn inside(lo: f64, hi: f64) -> BoxedStrategy<f64> {
    prop_oneof![
        1 => Just(lo),
        1 => Just(hi),
        1 => Just(down(hi)),
        1 => Just(0.0),
        6 => lo..=hi,
    ]
    .boxed()
}

/// A value outside `[lo, hi]`: just past an end, a few units past (degrees typed for radians),
/// far out.
fn outside(lo: f64, hi: f64) -> BoxedStrategy<f64> {
    prop_oneof![
        Just(up(hi)),
        up(hi)..=360.0,
        360.0..1e12,
        Just(down(lo)),
        -360.0..down(lo),
        -1e12..-360.0,
    ]
    .boxed()
}

fn range(k: usize) -> (f64, f64) {
    POSE_LIMITS.of(NAMES[k])
}

fn admissible_pose() -> impl Strategy<Value = [f64; 3]> {
    (
        inside(range(0).0, range(0).1),
        inside(range(1).0, range(1).1),
        inside(range(2).0, range(2).1),
    )
        .prop_map(|(a, b, c)| [a, b, c])
}

/// A pose with angle `k` (returned) outside its range, the others inside.
fn inadmissible_pose() -> impl Strategy<Value = ([f64; 3], usize)> {
    (admissible_pose(), 0usize..3)
        .prop_flat_map(|(p, k)| {
            let (lo, hi) = range(k);
            (Just(p), Just(k), outside(lo, hi))
        })
        .prop_map(|(mut p, k, v)| {
            p[k] = v;
            (p, k)
        })
}

fn text(p: [f64; 3]) -> String {
    format!("{:?},{:?},{:?}", p[0], p[1], p[2])
}

/// What each command answers for pose `p`: (command, refused for its range, the message).
fn answers(dir: &Path, server: &Server, p: [f64; 3]) -> Vec<(&'static str, bool, String)> {
    let design = example("optimum.toml");
    let d = design.to_str().unwrap();
    let pose = text(p);
    let csv = write(dir, "poses.csv", &format!("xi_z,xi_x,phi\n{pose}\n"));
    let path = write(dir, "path.csv", "theta1,theta2,theta3\n0.1,0.2,0.3\n");
    let (mjcf, proto) = (dir.join("m.xml"), dir.join("proto"));
    let runs: Vec<(&'static str, Vec<&str>)> = vec![
        ("eval --pose", vec!["eval", "--design", d, "--pose", &pose]),
        (
            "eval --poses",
            vec!["eval", "--design", d, "--poses", csv.to_str().unwrap()],
        ),
        (
            "tolerance --pose",
            vec![
                "tolerance",
                "--design",
                d,
                "--pose",
                &pose,
                "--samples",
                "8",
            ],
        ),
        (
            "export --pose",
            vec![
                "export",
                "mjcf",
                "--design",
                d,
                "--pose",
                &pose,
                "--out",
                mjcf.to_str().unwrap(),
            ],
        ),
        (
            "fk --start",
            vec![
                "fk",
                "--design",
                d,
                "--path",
                path.to_str().unwrap(),
                "--start",
                &pose,
            ],
        ),
        (
            "prototype --poses",
            vec![
                "prototype",
                "--design",
                d,
                "--poses",
                csv.to_str().unwrap(),
                "--out",
                proto.to_str().unwrap(),
            ],
        ),
    ];
    let mut out: Vec<_> = runs
        .into_iter()
        .map(|(name, args)| {
            let o = uru3(&args);
            let e = stderr(&o);
            let refused = e.contains("is out of range");
            if refused {
                assert_eq!(o.status.code(), Some(2), "{name}: {e}");
                assert_eq!(e.trim_end().lines().count(), 1, "{name}: not one line: {e}");
            }
            assert!(!e.contains("panicked"), "{name}: {e}");
            (name, refused, e.trim_end().to_string())
        })
        .collect();
    let body = format!(
        r#"{{"xi_z": {:?}, "xi_x": {:?}, "phi": {:?}}}"#,
        p[0], p[1], p[2]
    );
    let (status, answer) = server.post("/api/eval", body.as_bytes());
    let refused = status == 400;
    assert!(refused || status == 200, "serve: {status} {answer}");
    out.push((
        "serve /api/eval",
        refused,
        if refused { error_of(&answer) } else { answer },
    ));
    out
}

#[test]
fn every_command_has_the_one_range() {
    let dir = tempfile::tempdir().unwrap();
    let server = Server::start(&example("optimum.toml"));
    let mut runner = TestRunner::new(Config {
        cases: 24,
        failure_persistence: None,
        ..Config::default()
    });
    runner
        .run(&admissible_pose(), |p| {
            prop_assert!(Pose::new(p[0], p[1], p[2]).admissible().is_ok());
            for (name, refused, msg) in answers(dir.path(), &server, p) {
                prop_assert!(!refused, "{name} refused the admissible {p:?}: {msg}");
            }
            Ok(())
        })
        .unwrap();
    runner
        .run(&inadmissible_pose(), |(p, k)| {
            let e = Pose::new(p[0], p[1], p[2]).admissible().unwrap_err();
            prop_assert_eq!(e.name, NAMES[k]);
            let place = |name: &str| match name {
                "eval --pose" | "tolerance --pose" | "export --pose" => "--pose: ".to_string(),
                "fk --start" => "--start: ".to_string(),
                "eval --poses" | "prototype --poses" => "poses.csv:2: ".to_string(),
                _ => String::new(),
            };
            for (name, refused, msg) in answers(dir.path(), &server, p) {
                prop_assert!(refused, "{name} accepted the inadmissible {p:?}: {msg}");
                let want = format!("{}{}: ", place(name), NAMES[k]);
                if !msg.contains(&want) {
                    return Err(TestCaseError::fail(format!(
                        "{name}: '{want}' not in: {msg}"
                    )));
                }
            }
            Ok(())
        })
        .unwrap();
}

/// The bounds, with their units: what the messages state and the server's `/api/design` reports.
#[test]
fn the_range_is_named_in_the_messages_and_reported() {
    assert_eq!(XI_X_RANGE, (0.0, PI));
    assert_eq!(TURN_BOUND, TAU);
    let o = uru3(&[
        "eval",
        "--design",
        example("optimum.toml").to_str().unwrap(),
        "--pose",
        "17,30,50",
    ]);
    common::assert_bad_input(
        &o,
        "--pose: xi_z: 17 is out of range: it must lie in [-6.283185307179586, 6.283185307179586] rad",
    );
    let o = uru3(&[
        "eval",
        "--design",
        example("optimum.toml").to_str().unwrap(),
        "--pose",
        "0.3,3.2,0.9",
    ]);
    common::assert_bad_input(
        &o,
        "--pose: xi_x: 3.2 is out of range: it must lie in [0, 3.141592653589793] rad",
    );
    let server = Server::start(&example("optimum.toml"));
    let limits = &server.json("/api/design")["limits"];
    assert_eq!(limits["xi_x"], serde_json::json!([0.0, PI]));
    assert_eq!(limits["phi"], serde_json::json!([-TAU, TAU]));
}
