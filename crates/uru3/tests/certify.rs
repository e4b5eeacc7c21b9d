//! The certifier on the delivered design (examples/optimum.toml) against an independent dense
//! grid of the kernel: every certified bound lies on the safe side of the grid's extremes and
//! within 1 % of them.

use std::path::Path;
use uru3::certify::workspace::{certify_workspace, CertifySettings};
use uru3::eval::workspace::{evaluate_workspace, Resolution};
use uru3::io::design_file::DesignFile;

#[test]
fn optimum_is_certified_within_one_percent_of_a_dense_grid() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/optimum.toml");
    let d = DesignFile::load(&root).unwrap();
    let ws = d.workspace.unwrap();
    let field = d.field.as_ref().unwrap();
    let c = certify_workspace(
        &d.mechanism,
        field,
        ws.xi_x_max,
        &ws.margins,
        None,
        &CertifySettings::default(),
    );
    assert!(c.certified(), "{:?} {:?}", c.counts, c.counter_examples);
    assert!(c.counter_examples.is_empty());
    let grid = evaluate_workspace(
        &d.mechanism,
        field,
        ws.xi_x_max,
        Resolution {
            n_x: 200,
            n_z: 1000,
        },
        &ws.margins,
        0.005,
        1,
    );
    let within = |certified: f64, grid: f64, below: bool| {
        let safe = if below {
            certified <= grid
        } else {
            certified >= grid
        };
        safe && (certified - grid).abs() <= 0.01 * grid.abs()
    };
    let q = c.least[0].certified.unwrap();
    let m = c.least[1].certified.unwrap();
    let u = c.index.certified.unwrap();
    let gq = grid.min_abs_det_q.unwrap().value;
    let gm = grid.min_abs_det_m.unwrap().value;
    let gu = grid.max_error_index.unwrap().value;
    assert!(within(q, gq, true), "det Q {q} grid {gq}");
    assert!(within(m, gm, true), "det M {m} grid {gm}");
    assert!(within(u, gu, false), "index {u} grid {gu}");
    let gl = grid.min_limb_measure.unwrap();
    let ge = grid.min_elbow_measure.unwrap();
    assert!(
        within(c.least[2].certified.unwrap(), gl, true),
        "limb {:?} {gl}",
        c.least[2]
    );
    assert!(
        within(c.least[3].certified.unwrap(), ge, true),
        "elbow {:?} {ge}",
        c.least[3]
    );
}

/// A torsion field whose torsion dips to the constraint singularity on one ring strictly
/// between the refined grid's rings: the grid check passes, the certifier finds the broken
/// boxes and a counter-example pose that `uru3 eval` confirms.
#[test]
fn a_singular_ring_between_the_grid_rings_is_found() {
    use uru3::certify::workspace::{BoxStatus, Measure};
    use uru3::design::flow::{FlowSettings, EVALUATION_LEVELS, REFINEMENT_STABLE_TO};
    use uru3::model::field::{Field, FieldKind};
    use uru3::model::mechanism::Elbow;
    use uru3::model::modes::Margins;
    let m = uru3::model::mechanism::Mechanism::spec_reference([Elbow::Plus; 3]);
    let (xi_x_max, margins) = (0.3, Margins::default());
    let res = FlowSettings::default().workspace;
    // The constant torsion that keeps the margins best on the grid.
    let keeps = |f: &Field| {
        evaluate_workspace(
            &m,
            f,
            xi_x_max,
            res,
            &margins,
            REFINEMENT_STABLE_TO,
            EVALUATION_LEVELS,
        )
    };
    let sigma0 = (1..32)
        .map(|i| i as f64 * std::f64::consts::TAU / 32.0)
        .filter(|s| {
            keeps(&Field::constant_torsion(*s, 0, vec![0.0, xi_x_max]).unwrap()).margins_met
        })
        .max_by(|a, b| {
            let q = |s: f64| {
                let e = keeps(&Field::constant_torsion(s, 0, vec![0.0, xi_x_max]).unwrap());
                e.min_abs_det_q
                    .unwrap()
                    .value
                    .min(e.min_abs_det_m.unwrap().value)
            };
            q(*a).total_cmp(&q(*b))
        })
        .expect("some constant torsion keeps the margins");
    // The finest grid's ring spacing; the dip on the ring halfway between two rings.
    let finest = (0..EVALUATION_LEVELS).fold(res, |r, _| r.doubled());
    let spacing = xi_x_max / (finest.n_x - 1) as f64;
    let x_star = 3.5 * spacing;
    // Knots a tenth of a ring apart for two rings each side, so that the natural spline's
    // ringing (a factor 2 − √3 per knot) has died out where the knots widen.
    let delta = spacing / 10.0;
    let mut knots = vec![0.0];
    let mut values = vec![sigma0];
    for k in -20i32..=20 {
        knots.push(x_star + k as f64 * delta);
        // To sigma = 2π (a constraint singularity at small tilt, CONVENTIONS §2) at the centre.
        values.push(if k == 0 {
            std::f64::consts::TAU
        } else {
            sigma0
        });
    }
    knots.push(xi_x_max);
    values.push(sigma0);
    let f = Field::try_new(
        FieldKind::Torsion,
        0,
        knots,
        values.into_iter().map(|v| vec![v]).collect(),
    )
    .unwrap();
    let grid = keeps(&f);
    assert!(
        grid.margins_met,
        "the grid check passes: {:?} {:?}",
        grid.min_abs_det_q, grid.min_abs_det_m
    );
    let c = certify_workspace(
        &m,
        &f,
        xi_x_max,
        &margins,
        None,
        &CertifySettings::default(),
    );
    assert!(!c.certified());
    assert!(c.status.contains(&BoxStatus::Broken));
    let e = c
        .counter_examples
        .iter()
        .find(|e| e.measure == Measure::DetQ)
        .expect("a det Q counter-example");
    assert!(e.xi_x > 2.0 * spacing && e.xi_x < 5.0 * spacing, "{e:?}");
    // Confirmed by the one-pose evaluation.
    let cfg = uru3::kinematics::ik::inverse_kinematics_at(
        &m,
        &uru3::model::pose::Pose::new(e.xi_z, e.xi_x, e.phi),
    )
    .unwrap();
    let s = uru3::kinematics::singularity::singularity_measures(&cfg);
    assert!(s.det_q.abs() < margins.det_q, "{}", s.det_q);
}

/// Joint ranges: limits the grid finds kept everywhere are proved; a limit the grid finds
/// broken gives a joint counter-example, which the kernel's joint slack confirms.
#[test]
fn joint_ranges_are_proved_or_broken_as_the_grid_says() {
    use uru3::certify::workspace::Measure;
    use uru3::eval::kernel::KernelDesign;
    use uru3::model::mechanism::JointLimits;
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/optimum.toml");
    let d = DesignFile::load(&root).unwrap();
    let ws = d.workspace.unwrap();
    let field = d.field.as_ref().unwrap();
    let grid = |m: &uru3::model::mechanism::Mechanism| {
        evaluate_workspace(
            m,
            field,
            ws.xi_x_max,
            Resolution { n_x: 60, n_z: 240 },
            &ws.margins,
            0.005,
            1,
        )
    };
    // (This design bends its U joints to nearly π/2, so only its elbows keep a range.)
    let wide = d.mechanism.with_joint_limits(JointLimits {
        max_bend: None,
        elbow_min: Some(0.2),
        elbow_max: Some(3.0),
    });
    let g = grid(&wide);
    assert!(g.min_joint_slack.unwrap().value > 0.0);
    let c = certify_workspace(
        &wide,
        field,
        ws.xi_x_max,
        &ws.margins,
        None,
        &CertifySettings::default(),
    );
    assert!(c.certified(), "{:?} {:?}", c.counts, c.least[4]);
    assert!(c.least[4].certified.unwrap() >= 0.0);
    // A bend limit and an elbow range the field leaves somewhere.
    for (max_bend, elbow_min) in [(Some(1.2), None), (None, Some(0.5))] {
        let tight = d.mechanism.with_joint_limits(JointLimits {
            max_bend,
            elbow_min,
            elbow_max: None,
        });
        assert!(grid(&tight).min_joint_slack.unwrap().value < 0.0);
        let c = certify_workspace(
            &tight,
            field,
            ws.xi_x_max,
            &ws.margins,
            None,
            &CertifySettings::default(),
        );
        assert!(!c.certified());
        let e = c
            .counter_examples
            .iter()
            .find(|e| e.measure == Measure::Joint)
            .expect("a joint counter-example");
        let k = KernelDesign::new(&tight).evaluate(e.xi_z, e.xi_x, e.phi, false);
        assert!(k.joint_slack < 0.0, "{k:?}");
    }
}
