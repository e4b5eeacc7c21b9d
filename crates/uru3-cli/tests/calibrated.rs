//! `uru3 fk` and `uru3 eval --pose` on a design file with `[calibration]`, through the binary:
//! the readings that compensate the built mechanism put it, by the binary's own forward
//! kinematics, at the wanted orientation (the independent route: the wanted rotation itself);
//! a section of zeros gives the nominal answers; an unreachable pose is named, never NaN; and a
//! design without the section prints exactly what the calibrated one prints without its
//! calibrated parts.

mod common;

use common::{uru3, write, REFERENCE};
use proptest::prelude::*;
use serde_json::Value;
use std::path::{Path, PathBuf};
use uru3::calibration::built::compensated_readings;
use uru3::calibration::geometry::{GeometryErrors, PARAMETER_COUNT};
use uru3::io::design_file::DesignFile;
use uru3::model::pose::Pose;

/// The reference design with `errors` as its `[calibration]`, written by the library.
fn calibrated_design(dir: &Path, errors: &GeometryErrors) -> PathBuf {
    let mut d = DesignFile::parse(REFERENCE, "reference.toml").unwrap();
    d.calibration = Some(*errors);
    write(dir, "calibrated.toml", &d.to_toml())
}

fn stdout_of(args: &[&str]) -> String {
    let o = uru3(args);
    assert_eq!(o.status.code(), Some(0), "{args:?}: {}", common::stderr(&o));
    String::from_utf8(o.stdout).unwrap()
}

fn json_of(args: &[&str]) -> Value {
    serde_json::from_str(&stdout_of(args)).unwrap()
}

fn triple(v: [f64; 3]) -> String {
    format!("{:?},{:?},{:?}", v[0], v[1], v[2])
}

fn fk_json(design: &Path, theta: [f64; 3]) -> Vec<Value> {
    let v = json_of(&[
        "fk",
        "--design",
        design.to_str().unwrap(),
        "--theta",
        &triple(theta),
        "--json",
    ]);
    v.as_array().unwrap().clone()
}

fn eval_json(design: &Path, pose: &Pose) -> Value {
    json_of(&[
        "eval",
        "--design",
        design.to_str().unwrap(),
        "--pose",
        &triple([pose.xi_z, pose.xi_x, pose.phi]),
        "--json",
    ])
}

fn numbers(v: &Value) -> Vec<f64> {
    match v {
        Value::Array(a) => a.iter().flat_map(numbers).collect(),
        Value::Number(n) => vec![n.as_f64().unwrap()],
        other => panic!("not a number: {other}"),
    }
}

/// Largest entry of `|R − W|` over the row-major rotation `rotation` and `W`.
fn rotation_gap(rotation: &Value, wanted: &nalgebra::Matrix3<f64>) -> f64 {
    let r = numbers(rotation);
    (0..9)
        .map(|k| (r[k] - wanted[(k / 3, k % 3)]).abs())
        .fold(0.0, f64::max)
}

/// The built pose `fk` reports closest to `wanted` among the assemblies it computed, as the
/// gap and the assembly's `calibrated` object.
fn closest_built(list: &[Value], wanted: &nalgebra::Matrix3<f64>) -> (f64, Value) {
    list.iter()
        .map(|s| s["calibrated"].clone())
        .filter(|c| c["status"] == "ok")
        .map(|c| (rotation_gap(&c["rotation"], wanted), c))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .expect("no built assembly computed")
}

/// Errors of `size` (rad or rp) in every one of the 69 parameters, from `unit` in [−1, 1].
fn errors_of(unit: &[f64], size: f64) -> GeometryErrors {
    let mut e = GeometryErrors::default();
    for (v, u) in e.values.iter_mut().zip(unit) {
        *v = size * u;
    }
    e
}

/// A pose of the reference design's torsion band (`xi_z + phi` near π/2), where it assembles.
fn pose_strategy() -> impl Strategy<Value = Pose> {
    (0.0..std::f64::consts::TAU, 0.05..0.6f64, 1.4..1.75f64)
        .prop_map(|(z, x, s)| Pose::new(z, x, s - z))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 6, ..ProptestConfig::default() })]

    /// At the readings the library's compensation gives, `fk`'s built pose on the design's
    /// branch is the wanted rotation; `eval`'s compensated readings are those readings, and fed
    /// back to `fk` give the pose again, with the same displacement of O as `eval` reports.
    #[test]
    fn compensated_readings_reach_the_pose(
        pose in pose_strategy(),
        unit in proptest::collection::vec(-1.0..1.0f64, PARAMETER_COUNT),
        size in 1e-5..2e-3f64,
    ) {
        let dir = tempfile::tempdir().unwrap();
        let errors = errors_of(&unit, size);
        let design = calibrated_design(dir.path(), &errors);
        let wanted = pose.rotation();
        let loaded = DesignFile::load(&design).unwrap();
        let library = compensated_readings(&loaded.mechanism, &errors, &wanted).unwrap();
        let (gap, _) = closest_built(&fk_json(&design, library), &wanted);
        prop_assert!(gap < 1e-10, "library readings: built pose {gap:e} from the wanted one");

        let e = eval_json(&design, &pose);
        let c = &e["calibrated"];
        prop_assert_eq!(&c["status"], "ok");
        let readings = numbers(&c["compensated_readings"]);
        let readings = [readings[0], readings[1], readings[2]];
        for i in 0..3 {
            prop_assert!((readings[i] - library[i]).abs() < 1e-12);
        }
        let (gap, built) = closest_built(&fk_json(&design, readings), &wanted);
        prop_assert!(gap < 1e-10, "eval's readings: built pose {gap:e} from the wanted one");
        // fk's built pose is written about the nominal solution at the readings, eval's about
        // the wanted pose: the same physical mechanism.
        let (a, b) = (numbers(&built["center_displacement"]), numbers(&c["center_displacement"]));
        for i in 0..3 {
            prop_assert!((a[i] - b[i]).abs() < 1e-11, "{a:?} against {b:?}");
        }
        // The ratios against the numbers they are ratios of.
        let norm = (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
        let index = c["displacement_index"].as_f64().unwrap();
        prop_assert!((index - norm / (loaded.mechanism.rp() * loaded.tolerance.angle)).abs() <= 1e-12 * index.max(1.0));
        let fraction = c["fraction_of_error_index"].as_f64().unwrap();
        prop_assert!((fraction * e["error_index"].as_f64().unwrap() - index).abs() <= 1e-12 * index.max(1.0));
    }

    /// A section of zeros: the built mechanism is the nominal one: `fk`'s built pose is each
    /// design-branch assembly's own rotation with O in place, and `eval`'s compensated readings
    /// are the nominal actuated angles of the pose's limbs.
    #[test]
    fn zeros_give_the_nominal_answers(pose in pose_strategy()) {
        let dir = tempfile::tempdir().unwrap();
        let design = calibrated_design(dir.path(), &GeometryErrors::default());
        let e = eval_json(&design, &pose);
        let c = &e["calibrated"];
        prop_assert_eq!(&c["status"], "ok");
        let readings = numbers(&c["compensated_readings"]);
        let limbs = e["limbs"].as_array().unwrap();
        for i in 0..3 {
            let nominal = numbers(&limbs[i]["theta"])[0];
            let turn = (readings[i] - nominal + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
            prop_assert!(turn.abs() < 1e-12, "limb {i}: {} against {nominal}", readings[i]);
        }
        prop_assert!(numbers(&c["center_displacement"]).iter().all(|x| x.abs() < 1e-13));
        let list = fk_json(&design, [readings[0], readings[1], readings[2]]);
        let mut seen = 0;
        for s in &list {
            let b = &s["calibrated"];
            if b["status"] == "ok" {
                seen += 1;
                let nominal = numbers(&s["rotation"]);
                let built = numbers(&b["rotation"]);
                for k in 0..9 {
                    prop_assert!((nominal[k] - built[k]).abs() < 1e-12);
                }
                prop_assert!(numbers(&b["center_displacement"]).iter().all(|x| x.abs() < 1e-13));
            } else {
                prop_assert_eq!(&b["status"], "other_elbow");
                prop_assert!(numbers(&s["axis_signs"]).iter().any(|&x| x < 0.0));
            }
        }
        prop_assert!(seen >= 1, "the design's own assembly is among fk's");
    }
}

/// `value` without its `calibrated` keys, at any depth.
fn without_calibrated(value: &Value) -> Value {
    match value {
        Value::Object(m) => Value::Object(
            m.iter()
                .filter(|(k, _)| k.as_str() != "calibrated")
                .map(|(k, v)| (k.clone(), without_calibrated(v)))
                .collect(),
        ),
        Value::Array(a) => Value::Array(a.iter().map(without_calibrated).collect()),
        v => v.clone(),
    }
}

/// A design without `[calibration]` prints byte for byte what the same design with one prints
/// without its calibrated parts (the JSON's `calibrated` keys, the text's calibrated block),
/// for `fk` and `eval`, text and JSON.
#[test]
fn without_the_section_the_outputs_are_unchanged() {
    let dir = tempfile::tempdir().unwrap();
    let plain = write(dir.path(), "plain.toml", REFERENCE);
    let unit: Vec<f64> = (0..PARAMETER_COUNT)
        .map(|j| ((j * 37 % 23) as f64 / 11.0) - 1.0)
        .collect();
    let calibrated = calibrated_design(dir.path(), &errors_of(&unit, 1e-3));
    let (p, c) = (plain.to_str().unwrap(), calibrated.to_str().unwrap());
    for args in [
        vec!["eval", "--pose", "0.3,0.4,1.2"],
        vec!["fk", "--theta", "0.5,2.6,4.7"],
    ] {
        let run = |design: &str, json: bool| {
            let mut a = vec![args[0], "--design", design];
            a.extend(&args[1..]);
            if json {
                a.push("--json");
            }
            stdout_of(&a)
        };
        let (plain_text, cal_text) = (run(p, false), run(c, false));
        assert!(!plain_text.contains("calibrated"), "{plain_text}");
        let cut = cal_text
            .find("\ncalibrated:")
            .expect("the calibrated block");
        // eval's block is preceded by an empty line of its own; fk's follows the table.
        let kept = if args[0] == "eval" {
            &cal_text[..cut]
        } else {
            &cal_text[..=cut]
        };
        assert_eq!(plain_text, kept, "{args:?}");

        let (plain_json, cal_json) = (run(p, true), run(c, true));
        assert!(!plain_json.contains("calibrated"));
        let cal: Value = serde_json::from_str(&cal_json).unwrap();
        assert!(cal_json.contains("\"calibrated\""));
        assert_eq!(
            plain_json,
            serde_json::to_string_pretty(&without_calibrated(&cal)).unwrap() + "\n",
            "{args:?}"
        );
    }
}

/// A pose the design cannot reach: the built mechanism's numbers are absent with a named status
/// and a reason, in JSON (null, never NaN) and in the text.
#[test]
fn an_unreachable_pose_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let mut d = DesignFile::parse(
        &REFERENCE
            .replace("l2 = 1.2", "l2 = 0.3")
            .replace("l3 = 1.3", "l3 = 0.3"),
        "short.toml",
    )
    .unwrap();
    d.calibration = Some(GeometryErrors::default());
    let design = write(dir.path(), "short.toml", &d.to_toml());
    let pose = Pose::new(0.3, 0.4, 1.2);
    let e = eval_json(&design, &pose);
    assert_eq!(e["status"], "unreachable");
    let c = &e["calibrated"];
    assert_eq!(c["status"], "unreachable");
    assert!(
        c["reason"].as_str().unwrap().contains("cannot reach"),
        "{c}"
    );
    assert!(c["compensated_readings"].is_null() && c["displacement_index"].is_null());
    let text = stdout_of(&[
        "eval",
        "--design",
        design.to_str().unwrap(),
        "--pose",
        "0.3,0.4,1.2",
    ]);
    assert!(text.contains("\n  unreachable: "), "{text}");
}
