//! Shared fixtures for the unit tests: the SPEC §6 reference design and proptest strategies for
//! random designs and poses.

use crate::kinematics::ik::inverse_kinematics_at;
use crate::kinematics::singularity::singularity_measures;
use crate::model::mechanism::{Elbow, Mechanism};
use crate::model::pose::Pose;
use proptest::prelude::*;

/// A proptest configuration with a fixed seed (the same command gives the same cases) and no
/// failure-persistence files.
pub fn proptest_config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x0075_7233),
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// SPEC §6: `rp = 1, rb = 0.8, psi = 55°, zeta = 0.1, l2 = 1.2, l3 = 1.3`.
pub fn reference_mechanism(elbows: [Elbow; 3]) -> Mechanism {
    Mechanism::spec_reference(elbows)
}

fn arb_elbow() -> impl Strategy<Value = Elbow> {
    prop_oneof![Just(Elbow::Plus), Just(Elbow::Minus)]
}

/// A random valid design (any scale) and a random pose in a large workspace.
pub fn arb_case() -> impl Strategy<Value = (Mechanism, Pose)> {
    (
        (
            0.2f64..5.0,
            0.5f64..1.5,
            0.3f64..1.3,
            -0.8f64..0.8,
            0.8f64..2.5,
            0.8f64..2.5,
        ),
        [arb_elbow(), arb_elbow(), arb_elbow()],
        (
            0.0f64..std::f64::consts::TAU,
            0.0f64..1.3,
            -std::f64::consts::PI..std::f64::consts::PI,
        ),
    )
        .prop_map(|((rp, rb, psi, zeta, l2, l3), elbows, (z, x, p))| {
            let m = Mechanism::try_new(rp, rb * rp, psi, zeta, l2 * rp, l3 * rp, elbows).unwrap();
            (m, Pose::new(z, x, p))
        })
}

/// Like [`arb_case`], but reachable and at least 0.05 from every singularity, the elbow
/// singularity of the passive chain (limb stretched or folded) included.
pub fn arb_regular_case() -> impl Strategy<Value = (Mechanism, Pose)> {
    arb_case().prop_filter(
        "reachable and regular",
        |(m, pose)| match inverse_kinematics_at(m, pose) {
            Ok(cfg) => {
                let s = singularity_measures(&cfg);
                s.det_q.abs() > 0.05
                    && s.det_m.abs() > 0.05
                    && s.min_limb_measure() > 0.05
                    && cfg.limbs.iter().all(|l| l.elbow_measure() > 0.05)
            }
            Err(_) => false,
        },
    )
}
