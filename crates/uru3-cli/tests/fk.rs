//! `uru3 fk` end to end: the JSON list against IK and the CONVENTIONS §6 reference values, zero
//! solutions, path tracking against the pose path it came from, and the messages and exit
//! statuses for bad input.

mod common;

use common::{assert_bad_input, stderr, uru3, write, REFERENCE};
use std::path::Path;
use std::process::Output;
use uru3::kinematics::ik::{actuator_angles, inverse_kinematics_at};
use uru3::model::mechanism::Mechanism;
use uru3::model::pose::Pose;

/// `uru3 fk --design D --path P --start S`.
fn track(design: &Path, path: &Path, start: &str) -> Output {
    uru3(&[
        "fk",
        "--design",
        design.to_str().unwrap(),
        "--path",
        path.to_str().unwrap(),
        "--start",
        start,
    ])
}

fn mechanism(text: &str, dir: &Path) -> Mechanism {
    uru3::io::design_file::DesignFile::load(&write(dir, "m.toml", text))
        .unwrap()
        .mechanism
}

fn theta_arg(t: [f64; 3]) -> String {
    format!("{:?},{:?},{:?}", t[0], t[1], t[2])
}

#[test]
fn json_lists_every_solution_with_the_reference_pose_among_them() {
    let dir = tempfile::tempdir().unwrap();
    let design = write(dir.path(), "d.toml", REFERENCE);
    let m = mechanism(REFERENCE, dir.path());
    // CONVENTIONS §6, first and third rows.
    for (pose, det_q, det_m) in [
        (Pose::new(0.3, 0.5, 0.9), -0.876999862118, -0.576694030315),
        (Pose::new(4.5, 0.05, 1.2), 0.784600705257, -0.307131997878),
    ] {
        let cfg = inverse_kinematics_at(&m, &pose).unwrap();
        let theta = theta_arg(actuator_angles(&cfg));
        let args = [
            "fk",
            "--design",
            design.to_str().unwrap(),
            "--theta",
            &theta,
            "--json",
        ];
        let o = uru3(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let list = v.as_array().expect("a JSON list");
        assert!(!list.is_empty());
        let mut matched = 0;
        for s in list {
            let rows = s["rotation"].as_array().unwrap();
            assert_eq!(rows.len(), 3);
            let mut err = 0.0f64;
            for (i, row) in rows.iter().enumerate() {
                let row = row.as_array().unwrap();
                assert_eq!(row.len(), 3);
                for (j, x) in row.iter().enumerate() {
                    err += (x.as_f64().unwrap() - cfg.rotation[(i, j)]).powi(2);
                }
            }
            for key in ["xi_z", "xi_x", "phi", "det_q", "det_m", "residual"] {
                assert!(s[key].as_f64().unwrap().is_finite(), "{key}");
            }
            // The design's elbows are +1: the canonical ones are the axis signs.
            assert_eq!(s["elbows"], s["axis_signs"]);
            let sign = |k: &str| s[k].as_i64().unwrap();
            assert_eq!(
                sign("det_q_sign"),
                s["det_q"].as_f64().unwrap().signum() as i64
            );
            assert_eq!(
                sign("det_m_sign"),
                s["det_m"].as_f64().unwrap().signum() as i64
            );
            // The Z-X-Z angles are those of the rotation.
            let p = Pose::new(
                s["xi_z"].as_f64().unwrap(),
                s["xi_x"].as_f64().unwrap(),
                s["phi"].as_f64().unwrap(),
            );
            let r = p.rotation();
            let rot_err: f64 = (0..9)
                .map(|k| (r[(k / 3, k % 3)] - rows[k / 3][k % 3].as_f64().unwrap()).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(rot_err < 1e-12);
            if err.sqrt() < 1e-9 {
                matched += 1;
                assert!((s["det_q"].as_f64().unwrap() - det_q).abs() < 1e-9);
                assert!((s["det_m"].as_f64().unwrap() - det_m).abs() < 1e-9);
            }
        }
        assert_eq!(matched, 1, "the reference pose once among {}", list.len());
        // Same command, same digits.
        assert_eq!(uru3(&args).stdout, o.stdout);
    }
}

/// A design whose assemblies were computed independently (a Gröbner basis): 4 genuine real
/// assemblies, quaternions as below, plus 4 limb-singular roots; the JSON lists all 4 and the table says
/// how the 8 roots divide.
#[test]
fn every_real_assembly_is_listed() {
    let dir = tempfile::tempdir().unwrap();
    let angle = (1.0f64 / 2.0f64.sqrt()).atan();
    let text = format!(
        "[mechanism]\nrp = 1.0\nrb = 0.8\npsi = {angle:?}\nzeta = {angle:?}\nl2 = 3.0\nl3 = 3.0\nelbow = [1, -1, 1]\n"
    );
    let design = write(dir.path(), "g.toml", &text);
    let m = mechanism(&text, dir.path());
    let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        1.0,
        1.0 / 5.0,
        -1.0 / 3.0,
        1.0 / 7.0,
    ));
    let pose = Pose::from_rotation(&q.to_rotation_matrix().into_inner());
    let theta = theta_arg(actuator_angles(&inverse_kinematics_at(&m, &pose).unwrap()));
    let d = design.to_str().unwrap();
    let o = uru3(&["fk", "--design", d, "--theta", &theta, "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let list = v.as_array().unwrap();
    assert_eq!(list.len(), 4, "{v:#}");
    let expected = [
        [0.9239, 0.1848, -0.3080, 0.1320],
        [0.2185, 0.4617, 0.8139, -0.2770],
        [0.2170, -0.6483, 0.4927, 0.5383],
        [-0.2271, 0.5766, 0.0011, 0.7849],
    ];
    for e in expected {
        let hit = list.iter().any(|s| {
            let r = nalgebra::Matrix3::from_fn(|i, j| s["rotation"][i][j].as_f64().unwrap());
            let u = nalgebra::UnitQuaternion::from_matrix(&r);
            (u.w * e[0] + u.i * e[1] + u.j * e[2] + u.k * e[3]).abs() > 0.9999
        });
        assert!(hit, "{e:?} missing from {v:#}");
    }
    for s in list {
        // Canonical elbows = design elbows (+1 -1 +1) times the axis signs.
        let design = [1, -1, 1];
        for i in 0..3 {
            assert_eq!(
                s["elbows"][i].as_i64().unwrap(),
                design[i] * s["axis_signs"][i].as_i64().unwrap()
            );
        }
    }
    let o = uru3(&["fk", "--design", d, "--theta", &theta]);
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(
        table.contains("8 real: 4 assembled (3 of them closing some limb with the other elbow), 0 out of reach, 4 limb-singular; 0 complex"),
        "{table}"
    );
}

#[test]
fn no_solution_is_an_answer() {
    let dir = tempfile::tempdir().unwrap();
    // Links too short for any of the 8 real roots (the reference design's reach is 2.5, the
    // limbs' U-joint distance ranges over [0.39, 2.40]; here it is at most 1.25).
    let short = REFERENCE
        .replace("l2 = 1.2", "l2 = 0.6")
        .replace("l3 = 1.3", "l3 = 0.65");
    assert_ne!(short, REFERENCE);
    let design = write(dir.path(), "d.toml", &short);
    let d = design.to_str().unwrap();
    let o = uru3(&["fk", "--design", d, "--theta", "0,0,0", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v, serde_json::json!([]));
    let o = uru3(&["fk", "--design", d, "--theta", "0,0,0"]);
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("no assembly"), "{text}");
    assert!(
        text.contains("8 real: 0 assembled, 8 out of reach"),
        "{text}"
    );
    assert!(text.contains("complete"), "{text}");
}

#[test]
fn bad_theta_is_exit_2_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let design = write(dir.path(), "d.toml", REFERENCE);
    let d = design.to_str().unwrap();
    for (theta, want) in [
        (
            "1,2",
            "--theta: expected three numbers THETA1,THETA2,THETA3",
        ),
        ("1,2,3,4", "--theta: expected three numbers"),
        ("a,0,0", "--theta: theta1: 'a' is not a number"),
        ("0,NaN,0", "--theta: theta2: NaN is not a finite number"),
        ("0,0,inf", "--theta: theta3: inf is not a finite number"),
    ] {
        assert_bad_input(&uru3(&["fk", "--design", d, "--theta", theta]), want);
    }
    assert_bad_input(
        &uru3(&["fk", "--design", "none.toml", "--theta", "0,0,0"]),
        "none.toml",
    );
}

/// A smooth pose path, its actuated angles by IK written as the path file (with an extra
/// column), and `fk --path`: the tracked Z-X-Z rotations are the path's to 1e-9.
#[test]
fn path_tracking_reproduces_the_pose_path() {
    let dir = tempfile::tempdir().unwrap();
    let design = write(dir.path(), "d.toml", REFERENCE);
    let m = mechanism(REFERENCE, dir.path());
    let poses: Vec<Pose> = (0..=50)
        .map(|k| {
            let t = k as f64 / 50.0;
            Pose::new(0.3 + 2.0 * t, 0.5 + 0.3 * (6.0 * t).sin(), 0.9 - 0.5 * t)
        })
        .collect();
    let mut csv = String::from("note,theta3,theta1,theta2\n");
    for p in &poses {
        let t = actuator_angles(&inverse_kinematics_at(&m, p).unwrap());
        csv += &format!("x,{:?},{:?},{:?}\n", t[2], t[0], t[1]);
    }
    let path = write(dir.path(), "path.csv", &csv);
    let start = format!("{:?},{:?},{:?}", poses[0].xi_z, poses[0].xi_x, poses[0].phi);
    let o = track(&design, &path, &start);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut r = csv::Reader::from_reader(&o.stdout[..]);
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(
        header,
        ["step", "theta1", "theta2", "theta3", "xi_z", "xi_x", "phi", "det_q", "det_m"]
    );
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
    assert_eq!(rows.len(), poses.len());
    for (row, p) in rows.iter().zip(&poses) {
        let f = |i: usize| row[i].parse::<f64>().unwrap();
        let got = Pose::new(f(4), f(5), f(6)).rotation();
        assert!((got - p.rotation()).norm() < 1e-9, "step {}", &row[0]);
    }
}

#[test]
fn path_errors_name_the_file_line_and_reason() {
    let dir = tempfile::tempdir().unwrap();
    let design = write(dir.path(), "d.toml", REFERENCE);
    let d = design.to_str().unwrap();
    let m = mechanism(REFERENCE, dir.path());
    let t0 = actuator_angles(&inverse_kinematics_at(&m, &Pose::new(0.3, 0.5, 0.9)).unwrap());
    let good_row = format!("{:?},{:?},{:?}\n", t0[0], t0[1], t0[2]);
    let run = |csv: &str, start: &str| track(&design, &write(dir.path(), "p.csv", csv), start);
    let header = "theta1,theta2,theta3\n";
    assert_bad_input(
        &run(&format!("{header}{good_row}1,x,2\n"), "0.3,0.5,0.9"),
        "p.csv:3: theta2: 'x' is not a number",
    );
    assert_bad_input(
        &run(&format!("theta1,theta2\n{good_row}"), "0.3,0.5,0.9"),
        "p.csv:1: header: column 'theta3' is missing",
    );
    assert_bad_input(&run(header, "0.3,0.5,0.9"), "the path has no rows");
    assert_bad_input(
        &run(&format!("{header}{good_row}"), "0.3,0.5"),
        "--start: expected three numbers XI_Z,XI_X,PHI",
    );
    // A start 0.1 rad off the assembly.
    assert_bad_input(
        &run(&format!("{header}{good_row}"), "0.3,0.6,0.9"),
        "--start: step 0: the start orientation is not an assembly",
    );
    // --path without --start is a usage error (clap, status 2).
    let p = write(dir.path(), "q.csv", &format!("{header}{good_row}"));
    let o = uru3(&["fk", "--design", d, "--path", p.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
}

/// A design with short legs and a path of actuated angles that leaves its reach: the rows
/// before are written, then status 1 and a message naming the line, the limb and the reason.
#[test]
fn path_out_of_reach_stops_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let short = REFERENCE
        .replace("l2 = 1.2", "l2 = 1.0")
        .replace("l3 = 1.3", "l3 = 1.0");
    let design = write(dir.path(), "short.toml", &short);
    let m = mechanism(&short, dir.path());
    let mut csv = String::from("theta1,theta2,theta3\n");
    let mut first_out = None;
    for k in 0..=40 {
        let pose = Pose::new(1.0, 0.05 + 0.95 * k as f64 / 40.0, 0.6);
        if first_out.is_none() && inverse_kinematics_at(&m, &pose).is_err() {
            first_out = Some(k);
        }
        let r = pose.rotation();
        let t = [0, 1, 2].map(|i| {
            let axes = uru3::kinematics::ik::limb_axes(&m, &r, i).unwrap();
            uru3::kinematics::ik::actuated_angle(&axes.w1, &axes.w2, i)
        });
        csv += &format!("{:?},{:?},{:?}\n", t[0], t[1], t[2]);
    }
    let first_out = first_out.expect("the path leaves the reach");
    let limb = match inverse_kinematics_at(
        &m,
        &Pose::new(1.0, 0.05 + 0.95 * first_out as f64 / 40.0, 0.6),
    ) {
        Err(uru3::kinematics::ik::IkError::Unreachable { limb_number, .. }) => limb_number,
        other => panic!("expected unreachable, got {other:?}"),
    };
    let path = write(dir.path(), "p.csv", &csv);
    let o = track(&design, &path, "1.0,0.05,0.6");
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    assert!(
        e.contains(&format!(
            "p.csv:{}: tracking stopped: step {first_out}",
            first_out + 2
        )),
        "{e}"
    );
    assert!(e.contains(&format!("limb {limb} cannot reach")), "{e}");
    let rows = csv::Reader::from_reader(&o.stdout[..]).records().count();
    assert_eq!(rows, first_out);
}
