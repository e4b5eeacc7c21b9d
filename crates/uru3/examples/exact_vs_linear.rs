//! Exact over linear uncompensatable error at the worst-case tolerance vertex of the CONVENTIONS §6
//! reference poses, for several tolerance levels.
//!
//! `cargo run --release -p uru3 --example exact_vs_linear`
//!
//! For each pose, the twelve virtual-joint angles are set to the sign vertex `±Δθ̄` that maximises
//! the linear error of O (brute force over 4096 vertices of eq. 10); the loops are then re-closed
//! exactly with the actuators locked, and `|Δp_exact| / |Δp_linear|` is printed.

use nalgebra::{DVector, Matrix3xX};
use uru3::accuracy::error_model::{paper_virtual_joints, sensitivity};
use uru3::accuracy::exact::{exact_displacement, paper_error_elements, NewtonOptions};
use uru3::prelude::*;

fn main() {
    let rows = [
        ((0.3, 0.5, 0.9), Elbow::Plus),
        ((2.0, 1.1, -0.4), Elbow::Minus),
        ((4.5, 0.05, 1.2), Elbow::Plus),
    ];
    println!("pose               tolerance   exact/linear   |exact-linear|/|linear|  iterations");
    for ((z, x, p), elbow) in rows {
        let m = Mechanism::spec_reference([elbow; 3]);
        let cfg = inverse_kinematics_at(&m, &Pose::new(z, x, p)).unwrap();
        let joints = paper_virtual_joints(&cfg);
        let s = sensitivity(&cfg, &joints).unwrap();
        let st = Matrix3xX::from_fn(12, |r, c| s[(r + 3, c)]);
        let best = (0u32..4096)
            .max_by(|a, b| {
                let n = |bits: u32| {
                    (&st * DVector::from_fn(12, |c, _| if bits >> c & 1 == 1 { 1.0 } else { -1.0 }))
                        .norm()
                };
                n(*a).total_cmp(&n(*b))
            })
            .unwrap();
        for tol in [1e-2, 1e-3, 1e-4, 1e-5] {
            let values: Vec<f64> = (0..12)
                .map(|c| if best >> c & 1 == 1 { tol } else { -tol })
                .collect();
            let mut angles = [[0.0; 3]; 4];
            for (c, v) in values.iter().enumerate() {
                angles[c / 3][c % 3] = *v;
            }
            let linear = &st * DVector::from_column_slice(&values);
            let exact = exact_displacement(
                &cfg,
                &paper_error_elements(&cfg, &angles),
                &NewtonOptions::default(),
            )
            .unwrap();
            let e = exact.center_displacement;
            println!(
                "({z:>3}, {x:>4}, {p:>4})   {tol:>8.0e}   {:>12.8}   {:>22.3e}   {:>4}",
                e.norm() / linear.norm(),
                (e - nalgebra::Vector3::new(linear[0], linear[1], linear[2])).norm()
                    / linear.norm(),
                exact.iterations
            );
        }
    }
}
