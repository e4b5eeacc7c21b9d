//! Which margin closes the continuous loops of a design at a given inclination? (A negative
//! margin lets that determinant take either sign, i.e. ignores that singularity.)
//! `cargo run --release -p uru3 --example walls -- RB PSI L XI_X [ZETA]` (rp = 1, l2 = l3 = L).
use uru3::bounds::{best_mode, BoundResolution};
use uru3::mechanism::{Elbow, Mechanism};
use uru3::workspace::Margins;
fn main() {
    let a: Vec<f64> = std::env::args()
        .skip(1)
        .map(|s| s.parse().unwrap())
        .collect();
    let m = Mechanism::try_new(
        1.0,
        a[0],
        a[1],
        *a.get(4).unwrap_or(&0.0),
        a[2],
        a[2],
        [Elbow::Plus; 3],
    )
    .unwrap();
    let res = BoundResolution {
        n_rings: 14,
        n_z: 72,
        n_s: 144,
    };
    for (name, mg) in [
        (
            "all margins 0.05",
            Margins {
                det_q: 0.05,
                det_m: 0.05,
                limb: 0.05,
            },
        ),
        (
            "det Q margin only",
            Margins {
                det_q: 0.05,
                det_m: 1e-9,
                limb: 1e-9,
            },
        ),
        (
            "det M margin only",
            Margins {
                det_q: 1e-9,
                det_m: 0.05,
                limb: 1e-9,
            },
        ),
        (
            "limb margin only",
            Margins {
                det_q: 1e-9,
                det_m: 1e-9,
                limb: 0.05,
            },
        ),
        (
            "no margins",
            Margins {
                det_q: 1e-9,
                det_m: 1e-9,
                limb: 1e-9,
            },
        ),
        (
            "det Q may vanish",
            Margins {
                det_q: -2.0,
                det_m: 0.05,
                limb: 0.05,
            },
        ),
        (
            "det M may vanish",
            Margins {
                det_q: 0.05,
                det_m: -2.0,
                limb: 0.05,
            },
        ),
        (
            "both may vanish",
            Margins {
                det_q: -2.0,
                det_m: -2.0,
                limb: 0.05,
            },
        ),
        (
            "both vanish, no limb",
            Margins {
                det_q: -2.0,
                det_m: -2.0,
                limb: 1e-9,
            },
        ),
    ] {
        let s = best_mode(
            &m,
            a[3],
            &res,
            &mg,
            uru3::optimisation::DEFAULT_MAX_TORSION_RATE,
        );
        println!(
            "{name:>18}: best {:?} reach {:.3}",
            s.best.map(|b| (
                b.mode.elbow_class,
                b.mode.signs.det_q,
                b.mode.signs.det_m,
                b.surface
            )),
            s.reach
        );
    }
}
