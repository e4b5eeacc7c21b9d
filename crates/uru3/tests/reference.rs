//! CONVENTIONS §6 reference values: the index, det Q and det M at three poses of the reference design,
//! through both the closed-form and the general path, and the k values of limb 1.

use uru3::accuracy::error_model::{error_index, error_index_general, k_values};
use uru3::prelude::*;

/// (pose, elbow of all limbs, index, det Q, det M).
type Row = ((f64, f64, f64), Elbow, f64, f64, f64);

const ROWS: [Row; 3] = [
    (
        (0.3, 0.5, 0.9),
        Elbow::Plus,
        10.1660735361,
        -0.876999862118,
        -0.576694030315,
    ),
    (
        (2.0, 1.1, -0.4),
        Elbow::Minus,
        15.0130316873,
        -0.433450901279,
        -0.569399226761,
    ),
    (
        (4.5, 0.05, 1.2),
        Elbow::Plus,
        13.4118506961,
        0.784600705257,
        -0.307131997878,
    ),
];

fn reference(elbow: Elbow) -> Mechanism {
    Mechanism::try_new(1.0, 0.8, 55f64.to_radians(), 0.1, 1.2, 1.3, [elbow; 3]).unwrap()
}

#[test]
fn reference_rows_to_1e9() {
    let mut worst_rel = 0.0f64;
    for ((z, x, p), elbow, index, det_q, det_m) in ROWS {
        let m = reference(elbow);
        let cfg = inverse_kinematics_at(&m, &Pose::new(z, x, p)).unwrap();
        let s = singularity_measures(&cfg);
        let fast = error_index(&m, &cfg).unwrap();
        let general = error_index_general(&m, &cfg).unwrap();
        for (got, want) in [
            (fast.total, index),
            (general.total, index),
            (s.det_q, det_q),
            (s.det_m, det_m),
        ] {
            assert!(
                (got - want).abs() < 1e-9,
                "pose ({z}, {x}, {p}): {got} vs {want}"
            );
            worst_rel = worst_rel.max(((got - want) / want).abs());
        }
    }
    println!("worst relative error against CONVENTIONS §6: {worst_rel:.2e}");
}

#[test]
fn reference_k_values() {
    let m = reference(Elbow::Plus);
    let cfg = inverse_kinematics_at(&m, &Pose::new(0.3, 0.5, 0.9)).unwrap();
    let k = k_values(&cfg)[0];
    let want = [1.394757436, -1.363006919, -1.004975312, 1.005020918];
    for i in 0..4 {
        assert!(
            (k[i] - want[i]).abs() < 1e-9,
            "k{}: {} vs {}",
            i + 1,
            k[i],
            want[i]
        );
    }
}

#[test]
fn index_is_scale_free() {
    // Scaling every length by s leaves the normalised index and the determinants unchanged.
    let m = reference(Elbow::Plus);
    let s = 3.7;
    let big =
        Mechanism::try_new(s, 0.8 * s, m.psi(), m.zeta(), 1.2 * s, 1.3 * s, m.elbows()).unwrap();
    let pose = Pose::new(0.3, 0.5, 0.9);
    let a = error_index(&m, &inverse_kinematics_at(&m, &pose).unwrap()).unwrap();
    let b = error_index(&big, &inverse_kinematics_at(&big, &pose).unwrap()).unwrap();
    assert!((a.total - b.total).abs() < 1e-12);
}
