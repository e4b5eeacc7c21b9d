//! `uru3 eval` with a design's `[hardware]` (issue 15): the joint bends and elbows against the
//! ranges, the least clearance and what is broken, in text and JSON, against the library; a
//! design without `[hardware]` prints as before; bad hardware is bad input naming the field.

mod common;
use common::{assert_bad_input, uru3, write, REFERENCE};
use uru3::io::design_file::DesignFile;
use uru3::kinematics::hardware::check_hardware;
use uru3::kinematics::ik::inverse_kinematics_at;
use uru3::model::pose::Pose;

const EXAMPLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../examples/hardware.toml");

#[test]
fn eval_reports_the_hardware_as_the_library_computes_it() {
    let d = DesignFile::load(EXAMPLE.as_ref()).unwrap();
    for (pose, holds) in [("0.3,0.5,0.9", true), ("0.3,1.0,0.9", false)] {
        let o = uru3(&["eval", "--design", EXAMPLE, "--pose", pose, "--json"]);
        assert!(o.status.success(), "{}", common::stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let h = &v["hardware"];
        let p: Vec<f64> = pose.split(',').map(|x| x.parse().unwrap()).collect();
        let cfg = inverse_kinematics_at(&d.mechanism, &Pose::new(p[0], p[1], p[2])).unwrap();
        let want = check_hardware(&d.mechanism, &d.hardware, &cfg);
        assert_eq!(h, &serde_json::to_value(&want).unwrap());
        assert_eq!(want.holds(), holds, "{want:?}");
        assert_eq!(h["violations"].as_array().unwrap().is_empty(), holds);
        let text = uru3(&["eval", "--design", EXAMPLE, "--pose", pose]);
        let text = String::from_utf8(text.stdout).unwrap();
        assert!(text.contains("least clearance"), "{text}");
        assert_eq!(text.contains("hardware limits: all held"), holds, "{text}");
        assert_eq!(text.contains("BROKEN"), !holds, "{text}");
    }
}

#[test]
fn without_hardware_nothing_is_added_and_bad_hardware_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let plain = write(dir.path(), "plain.toml", REFERENCE);
    let o = uru3(&[
        "eval",
        "--design",
        plain.to_str().unwrap(),
        "--pose",
        "0.3,0.5,0.9",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v.get("hardware").is_none());
    let text = uru3(&[
        "eval",
        "--design",
        plain.to_str().unwrap(),
        "--pose",
        "0.3,0.5,0.9",
    ]);
    assert!(!String::from_utf8(text.stdout).unwrap().contains("hardware"));
    let bad = write(
        dir.path(),
        "bad.toml",
        &format!("{REFERENCE}\n[hardware]\nlink_radius = -0.1\n"),
    );
    let o = uru3(&[
        "eval",
        "--design",
        bad.to_str().unwrap(),
        "--pose",
        "0.3,0.5,0.9",
    ]);
    assert_bad_input(
        &o,
        "bad.toml:14: hardware.link_radius: link_radius = -0.1 is out of range",
    );
}
