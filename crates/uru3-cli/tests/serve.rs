//! API tests of `uru3 serve`: a real server process on a loopback port (`--port 0`, the address
//! read from its first line of stdout), spoken to over HTTP with ureq. Answers are checked
//! against `uru3 eval` run as a separate process (the same numbers to the last digit), against
//! the design file read by the library, and against CONVENTIONS §6.

mod common;
mod serve_common;

use serde_json::Value;
use serve_common::{bin, example, Server};
use std::path::Path;
use std::process::Command;

/// `uru3 eval --json` at the pose, as a separate process.
fn cli_eval(design: &Path, pose: (f64, f64, f64)) -> Value {
    let out = Command::new(bin())
        .args(["eval", "--json", "--design"])
        .arg(design)
        .arg("--pose")
        .arg(format!("{:?},{:?},{:?}", pose.0, pose.1, pose.2))
        .output()
        .expect("run uru3 eval");
    assert!(out.status.success());
    serde_json::from_slice(&out.stdout).expect("JSON")
}

#[test]
fn eval_answers_what_uru3_eval_json_prints() {
    let design = example("reference.toml");
    let server = Server::start(&design);
    let poses = [
        (0.3, 0.5, 0.9),
        (2.0, 1.1, -0.4),
        (4.5, 0.05, 1.2),
        (0.0, 0.0, 0.0), // singular: det Q = 0 at the vertical with zero torsion (CONVENTIONS §2)
    ];
    for pose in poses {
        assert_eq!(server.eval(pose), cli_eval(&design, pose), "pose {pose:?}");
    }
    // CONVENTIONS §6, first reference pose (this design has every elbow +1, as that row).
    let first = server.eval(poses[0]);
    let index = first["error_index"].as_f64().unwrap();
    assert!((index - 10.1660735361).abs() < 1e-9, "{index}");
    assert!((first["det_q"].as_f64().unwrap() + 0.876999862118).abs() < 1e-11);
    let singular = server.eval(poses[3]);
    assert_eq!(singular["status"], "singular");
    assert!(singular["reason"].as_str().unwrap().contains("det Q"));
    assert!(singular["error_index"].is_null());
}

#[test]
fn bad_requests_get_400_with_a_message_naming_the_field() {
    let server = Server::start(&example("reference.toml"));
    let cases: [(&[u8], &str); 11] = [
        (
            b"{\"xi_z\": 0.3, \"xi_x\": 0.5,",
            "the request body is not valid JSON",
        ),
        (b"{\"xi_z\": 0.3, \"phi\": 0.9}", "xi_x: missing"),
        (
            b"{\"xi_z\": \"NaN\", \"xi_x\": 0.5, \"phi\": 0.9}",
            "xi_z: expected a number",
        ),
        (
            b"{\"xi_z\": 0.3, \"xi_x\": NaN, \"phi\": 0.9}",
            "xi_x: the request body is not valid JSON",
        ),
        (
            b"{\"xi_z\": 0.3, \"xi_x\": 0.5, \"phi\": 1e999}",
            "phi: the request body is not valid JSON",
        ),
        (
            b"{\"xi_z\": 0.3, \"xi_x\": -0.2, \"phi\": 0.9}",
            "xi_x: -0.2 is out of range",
        ),
        (
            b"{\"xi_z\": 0.3, \"xi_x\": 3.5, \"phi\": 0.9}",
            "xi_x: 3.5 is out of range",
        ),
        (
            b"{\"xi_z\": 0.3, \"xi_x\": 0.5, \"phi\": 100}",
            "phi: 100 is out of range",
        ),
        (
            b"{\"xi_z\": 0.3, \"xi_x\": 0.5, \"phi\": 0.9, \"psi\": 1}",
            "unknown field 'psi'",
        ),
        (b"[0.3, 0.5, 0.9]", "the request body must be a JSON object"),
        (b"", "the request body is not valid JSON"),
    ];
    for path in ["/api/eval", "/api/geometry"] {
        for (body, start) in cases {
            let (status, text) = server.post(path, body);
            assert_eq!(
                status,
                400,
                "{path} {:?}: {text}",
                String::from_utf8_lossy(body)
            );
            let v: Value = serde_json::from_str(&text).expect("a JSON error");
            let msg = v["error"].as_str().expect("an error message");
            assert!(
                msg.starts_with(start),
                "{path}: '{msg}' should start with '{start}'"
            );
        }
    }
    // Over the body limit: 413, still a JSON message.
    let big = vec![b' '; 5000];
    let (status, text) = server.post("/api/eval", &big);
    assert_eq!(status, 413, "{text}");
    assert!(text.contains("\"error\""));
    // Query validation of the grid and field endpoints.
    for (path, start) in [
        ("/api/grid?nx=abc&nz=10", "nx: 'abc' is not a whole number"),
        ("/api/grid?nx=1&nz=10", "nx: 1 is out of range"),
        ("/api/grid?nx=10&nz=100000", "nz: 100000 is out of range"),
        ("/api/grid?nx=181&nz=720", "nx × nz = 130320 exceeds"),
        ("/api/grid?nx=4&nx=5", "nx: given more than once"),
        ("/api/grid?size=4", "unknown query parameter 'size'"),
        ("/api/field?xi_x=0.3", "xi_z: missing"),
        (
            "/api/field?xi_x=inf&xi_z=0",
            "xi_x: inf is not a finite number",
        ),
        (
            "/api/field?xi_x=0.3&xi_z=1e999",
            "xi_z: inf is not a finite number",
        ),
        ("/api/field?xi_x=x&xi_z=0", "xi_x: 'x' is not a number"),
    ] {
        let (status, text) = server.get(path);
        assert_eq!(status, 400, "{path}: {text}");
        let v: Value = serde_json::from_str(&text).expect("a JSON error");
        let msg = v["error"].as_str().unwrap();
        assert!(
            msg.starts_with(start),
            "{path}: '{msg}' should start with '{start}'"
        );
    }
    // The server lived through all of it.
    assert_eq!(server.eval((0.3, 0.5, 0.9))["status"], "ok");
}

#[test]
fn unreachable_pose_is_an_answer_that_names_the_limb() {
    let design = example("optimum.toml");
    let server = Server::start(&design);
    // Tilted far (beyond the design's workspace): limb 1's U joints are further apart than
    // l2 + l3.
    let pose = (0.0, 1.5, 2.1);
    let e = server.eval(pose);
    assert_eq!(e, cli_eval(&design, pose));
    assert_eq!(e["status"], "unreachable");
    let reason = e["reason"].as_str().unwrap();
    assert!(reason.starts_with("limb 1 cannot reach"), "{reason}");
    assert!(e["error_index"].is_null() && e["limbs"].is_null());
    // The geometry still draws every limb; limb 1 lacks its middle joint, for the reason given.
    let (status, text) = server.post("/api/geometry", br#"{"xi_z": 0, "xi_x": 1.5, "phi": 2.1}"#);
    assert_eq!(status, 200, "{text}");
    let g: Value = serde_json::from_str(&text).unwrap();
    let d = server.json("/api/design");
    let reach = d["mechanism"]["l2"].as_f64().unwrap() + d["mechanism"]["l3"].as_f64().unwrap();
    let limbs = g["limbs"].as_array().unwrap();
    assert_eq!(limbs[0]["problem"].as_str(), Some(reason));
    assert!(limbs[0]["j3"].is_null());
    let v = |l: &Value, k: &str| -> [f64; 3] { std::array::from_fn(|i| l[k][i].as_f64().unwrap()) };
    let (u1, u2) = (v(&limbs[0], "u1"), v(&limbs[0], "u2"));
    let dist = ((u2[0] - u1[0]).powi(2) + (u2[1] - u1[1]).powi(2) + (u2[2] - u1[2]).powi(2)).sqrt();
    assert!(dist > reach, "{dist} <= {reach}");
    for l in &limbs[1..] {
        let (j3, u1, u2) = (v(l, "j3"), v(l, "u1"), v(l, "u2"));
        let len = |a: [f64; 3], b: [f64; 3]| {
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
        };
        assert!((len(j3, u1) - d["mechanism"]["l2"].as_f64().unwrap()).abs() < 1e-12);
        assert!((len(u2, j3) - d["mechanism"]["l3"].as_f64().unwrap()).abs() < 1e-12);
    }
}

/// Parse `uru3 eval --grid` CSV into rows of text fields.
fn cli_grid(design: &Path, grid: &str) -> Vec<Vec<String>> {
    let out = Command::new(bin())
        .args(["eval", "--grid", grid, "--design"])
        .arg(design)
        .output()
        .expect("run uru3 eval --grid");
    assert!(out.status.success());
    let mut r = csv::Reader::from_reader(out.stdout.as_slice());
    r.records()
        .map(|rec| rec.unwrap().iter().map(str::to_string).collect())
        .collect()
}

#[test]
fn grid_is_eval_grid_of_the_saved_field_or_a_constant_torsion() {
    let design = example("optimum.toml");
    let server = Server::start(&design);
    let g = server.json("/api/grid?nx=4&nz=6");
    assert_eq!((g["nx"].as_u64(), g["nz"].as_u64()), (Some(4), Some(6)));
    assert_eq!(g["source"], "design");
    assert_eq!(g["xi_x_max"].as_f64(), Some(1.23));
    let cells = g["cells"].as_array().unwrap();
    let rows = cli_grid(&design, "4x6");
    assert_eq!(cells.len(), 24);
    assert_eq!(rows.len(), 24);
    let num = |c: &Value, k: &str| c[k].as_f64().map(|x| format!("{x:?}")).unwrap_or_default();
    for (c, row) in cells.iter().zip(&rows) {
        // CSV columns: xi_z, xi_x, phi, status, error_index, det_q, det_m, ...
        assert_eq!(num(c, "xi_z"), row[0]);
        assert_eq!(num(c, "xi_x"), row[1]);
        assert_eq!(num(c, "phi"), row[2]);
        assert_eq!(c["status"].as_str().unwrap(), row[3]);
        assert_eq!(num(c, "error_index"), row[4]);
        assert_eq!(num(c, "det_q"), row[5]);
        assert_eq!(num(c, "det_m"), row[6]);
    }
    // The field endpoint gives the saved field's phi, as the library computes it.
    let file = uru3::io::design_file::DesignFile::load(&design).unwrap();
    let f = server.json("/api/field?xi_x=0.7&xi_z=2.5");
    let want = file.field.as_ref().unwrap().pose(0.7, 2.5);
    assert_eq!(f["phi"].as_f64(), Some(want.phi));
    assert_eq!(f["source"], "design");
    drop(server);

    // Without a saved field: constant torsion pi/2 over xi_x <= 1.3, so phi = pi/2 - xi_z.
    let server = Server::start(&example("reference.toml"));
    let g = server.json("/api/grid?nx=3&nz=4");
    assert_eq!(g["source"], "constant torsion");
    assert_eq!(g["xi_x_max"].as_f64(), Some(1.3));
    let cells = g["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 12);
    for (k, c) in cells.iter().enumerate() {
        let (xi_x, xi_z) = (c["xi_x"].as_f64().unwrap(), c["xi_z"].as_f64().unwrap());
        assert_eq!(xi_x, 1.3 * (k / 4) as f64 / 2.0);
        assert_eq!(xi_z, std::f64::consts::TAU * (k % 4) as f64 / 4.0);
        let phi = c["phi"].as_f64().unwrap();
        assert!((phi + xi_z - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        // The grid is the batch kernel's (as `eval --grid` and `--poses`), one pose the scalar
        // path's (as `eval --pose`): the same number to rounding.
        let e = server.eval((xi_z, xi_x, phi));
        let (a, b) = (
            c["error_index"].as_f64().unwrap(),
            e["error_index"].as_f64().unwrap(),
        );
        assert!((a - b).abs() <= 1e-12 * b.abs(), "cell {k}: {a} vs {b}");
    }
    // Defaults: 25 × 72.
    assert_eq!(
        server.json("/api/grid")["cells"].as_array().unwrap().len(),
        25 * 72
    );
}

#[test]
fn design_page_script_and_unknown_routes() {
    let design = example("optimum.toml");
    let server = Server::start(&design);
    let d = server.json("/api/design");
    let file = uru3::io::design_file::DesignFile::load(&design).unwrap();
    let m = &file.mechanism;
    let got = &d["mechanism"];
    for (k, v) in [
        ("rp", m.rp()),
        ("rb", m.rb()),
        ("psi", m.psi()),
        ("zeta", m.zeta()),
        ("l2", m.l2()),
        ("l3", m.l3()),
    ] {
        assert_eq!(got[k].as_f64(), Some(v), "{k}");
    }
    // Elbows as design files write them (`elbow = [-1, -1, -1]`), not as Rust enum names.
    assert_eq!(got["elbow"], serde_json::json!([-1, -1, -1]));
    assert!(got.get("elbows").is_none(), "{got}");
    assert_eq!(d["derived"]["rho_b"].as_f64(), Some(m.rho_b()));
    assert_eq!(
        d["derived"]["center_height"].as_f64(),
        Some(m.center_height())
    );
    let ws = file.workspace.unwrap();
    assert_eq!(d["margins"]["det_q"].as_f64(), Some(ws.margins.det_q));
    assert_eq!(d["margins"]["limb"].as_f64(), Some(ws.margins.limb));
    assert_eq!(d["workspace_xi_x_max"].as_f64(), Some(ws.xi_x_max));
    assert_eq!(d["tolerance"].as_f64(), Some(file.tolerance.angle));

    let (status, page) = server.get("/");
    assert_eq!(status, 200);
    assert!(page.contains("<script src=\"/viewer.js\">") && page.contains("id=\"index\""));
    let (status, script) = server.get("/viewer.js");
    assert_eq!(status, 200);
    // The committed bundle, compiled in; the page loads nothing from elsewhere.
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../viewer");
    assert_eq!(
        script,
        std::fs::read_to_string(root.join("dist/viewer.js")).unwrap()
    );
    assert_eq!(
        page,
        std::fs::read_to_string(root.join("src/index.html")).unwrap()
    );
    assert!(
        !page.contains("http:") && !page.contains("https:"),
        "no outside address in the page"
    );

    let (status, text) = server.get("/api/nothing");
    assert_eq!(status, 404);
    assert!(text.contains("no route GET /api/nothing"), "{text}");
    let (status, text) = server.get("/api/eval");
    assert_eq!(status, 405, "{text}");
}

#[test]
fn bad_design_or_address_ends_with_a_message() {
    let out = Command::new(bin())
        .args(["serve", "--port", "0", "--design", "no/such/design.toml"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.starts_with("error: no/such/design.toml: cannot read the design file"),
        "{err}"
    );
    let out = Command::new(bin())
        .args(["serve", "--port", "0", "--bind", "localhost:80", "--design"])
        .arg(example("reference.toml"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr)
        .contains("--bind: 'localhost:80' is not an IP address"));
    // A port already taken: status 1 and a hint.
    let server = Server::start(&example("reference.toml"));
    let port = server.base.rsplit(':').next().unwrap().to_string();
    let out = Command::new(bin())
        .args(["serve", "--port", &port, "--design"])
        .arg(example("reference.toml"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot listen on 127.0.0.1:"));
}

#[test]
fn surface_field_design_summary_grid_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let design = common::surface_design();
    let path = dir.path().join("surface.toml");
    std::fs::write(&path, design.to_toml()).unwrap();
    let server = Server::start(&path);
    let d = server.json("/api/design");
    let f = &d["field"];
    assert_eq!(f["kind"], "surface");
    assert_eq!(f["source"], "design");
    assert_eq!(
        (f["extent"].as_f64(), f["cells"].as_u64()),
        (Some(0.6), Some(4))
    );
    assert!(f.get("order").is_none() && f.get("knots").is_none(), "{f}");
    let g = server.json("/api/grid?nx=3&nz=5");
    let cells = g["cells"].as_array().unwrap();
    let rows = cli_grid(&path, "3x5");
    assert_eq!((cells.len(), rows.len()), (15, 15));
    let num = |c: &Value, k: &str| c[k].as_f64().map(|x| format!("{x:?}")).unwrap_or_default();
    for (c, row) in cells.iter().zip(&rows) {
        assert_eq!(num(c, "xi_z"), row[0]);
        assert_eq!(num(c, "xi_x"), row[1]);
        assert_eq!(num(c, "phi"), row[2]);
        assert_eq!(num(c, "error_index"), row[4]);
    }
    let a = server.json("/api/field?xi_x=0.45&xi_z=4.1");
    let want = design.field.as_ref().unwrap().pose(0.45, 4.1);
    assert_eq!(a["phi"].as_f64(), Some(want.phi));
}

/// `examples/optimum.toml` with the `[hardware]` of `examples/hardware.toml`: a design with
/// hardware that some poses do not assemble (the reference mechanism reaches every tilt).
fn optimum_with_hardware(dir: &Path) -> std::path::PathBuf {
    let hw = std::fs::read_to_string(example("hardware.toml")).unwrap();
    let section = &hw[hw.find("[hardware]").expect("a [hardware] section")..];
    let file = dir.join("optimum-hardware.toml");
    let main = std::fs::read_to_string(example("optimum.toml")).unwrap();
    std::fs::write(&file, format!("{main}\n{section}")).unwrap();
    file
}

#[test]
fn hardware_design_eval_and_design_carry_its_hardware() {
    let design = example("hardware.toml");
    let file = uru3::io::design_file::DesignFile::load(&design).unwrap();
    let server = Server::start(&design);
    // Every limit held, and broken (a bend and the clearance; a bend at each U2 at the
    // vertical): `/api/eval` answers what `uru3 eval --json` prints, `hardware` included.
    let mut broken = 0;
    for (pose, holds) in [
        ((0.3, 0.5, 0.9), true),
        ((0.3, 1.0, 0.9), false),
        ((0.0, 0.0, 0.0), false),
    ] {
        let api = server.eval(pose);
        assert_eq!(api, cli_eval(&design, pose), "pose {pose:?}");
        let h = &api["hardware"];
        assert_eq!(h["angles"].as_array().map(Vec::len), Some(3), "{h}");
        assert!(h["clearance"]["distance"].as_f64().is_some(), "{h}");
        let violations = h["violations"].as_array().unwrap().len();
        assert_eq!(violations == 0, holds, "pose {pose:?}: {h}");
        broken += violations;
    }
    assert!(broken > 0, "no pose broke a limit");
    // The sizes the page draws, every key of `[hardware]` as the file gives it.
    let d = server.json("/api/design");
    let h = d["hardware"].as_object().expect("a hardware object");
    let entries = file.hardware.entries();
    assert_eq!(h.len(), entries.len());
    for (k, v) in entries {
        assert_eq!(h[k].as_f64(), v, "{k}");
    }
    // A pose that does not assemble is not checked: no `hardware` key, as `uru3 eval` prints.
    let dir = tempfile::tempdir().unwrap();
    let mixed = optimum_with_hardware(dir.path());
    let far = (0.0, 1.5, 2.1);
    let api = Server::start(&mixed).eval(far);
    assert_eq!(api, cli_eval(&mixed, far));
    assert_eq!(api["status"], "unreachable", "{api}");
    assert!(api.get("hardware").is_none(), "{api}");
    // A design without `[hardware]`: neither answer has the key.
    let plain = Server::start(&example("reference.toml"));
    assert!(plain.json("/api/design").get("hardware").is_none());
    assert!(plain.eval((0.3, 1.0, 0.9)).get("hardware").is_none());
}

/// A design with `[calibration]`: `POST /api/eval` answers with the same `calibrated` object
/// as `uru3 eval --json` (the compensated readings, O's displacement, its ratios).
#[test]
fn calibrated_design_eval_carries_the_compensation() {
    let dir = tempfile::tempdir().unwrap();
    let mut d = uru3::io::design_file::DesignFile::parse(common::REFERENCE, "r.toml").unwrap();
    let mut errors = uru3::calibration::geometry::GeometryErrors::default();
    for (j, v) in errors.values.iter_mut().enumerate() {
        *v = 1e-4 * ((j * 37 % 23) as f64 / 11.0 - 1.0);
    }
    d.calibration = Some(errors);
    let design = common::write(dir.path(), "calibrated.toml", &d.to_toml());
    let server = Server::start(&design);
    for pose in [(0.3, 0.5, 0.9), (2.0, 0.4, -0.4)] {
        let answer = server.eval(pose);
        assert_eq!(answer["calibrated"]["status"], "ok", "{answer}");
        assert_eq!(answer, cli_eval(&design, pose), "pose {pose:?}");
    }
}
