//! Forward kinematics of one triple of actuated angles: the 8 roots of the quadrics, clustered,
//! the real ones polished on SO(3) and sorted by regularity and reach into assemblies, with
//! the certificate that accounts for all 8.

use super::equations::{correct, limb_axis_sign, rotation_of, Corrected};
use super::polynomial::{projective_distance, solve_quadrics};
use super::*;
use crate::kinematics::ik::{inverse_kinematics, Configuration, IkError};
use crate::kinematics::singularity::singularity_measures;
use crate::model::mechanism::Mechanism;
use crate::model::pose::Pose;
use nalgebra::{Matrix3, Vector4};

/// How a real root of (1) relates to the actuated angles.
enum RootClass {
    /// Assembled: every limb regular and in reach; the axis signs and the configuration with
    /// the canonical elbows they give.
    Assembled([i8; 3], Box<Configuration>),
    /// Some limb cannot reach.
    Unreachable,
    /// Some limb is singular.
    LimbSingular,
}

/// Sort a real root of (1) by regularity and reach (module docs).
fn classify(mech: &Mechanism, theta: [f64; 3], r: &Matrix3<f64>) -> RootClass {
    let mut signs = [1i8; 3];
    for (i, th) in theta.iter().enumerate() {
        match limb_axis_sign(mech, r, *th, i) {
            Ok((_, s)) => signs[i] = s,
            Err(_) => return RootClass::LimbSingular,
        }
    }
    let elbows = canonical_elbows(mech.elbows(), signs);
    match inverse_kinematics(&mech.with_elbows(elbows), r) {
        Ok(cfg) => RootClass::Assembled(signs, Box::new(cfg)),
        Err(IkError::Unreachable { .. }) => RootClass::Unreachable,
        Err(_) => RootClass::LimbSingular,
    }
}

/// The joint-2 axes at `theta` and the 8 refined roots of the quadrics (module docs of
/// [`super`]).
fn roots_at(
    mech: &Mechanism,
    theta: [f64; 3],
) -> Result<([nalgebra::Vector3<f64>; 3], super::polynomial::QuadricRoots), FkError> {
    if theta.iter().any(|t| !t.is_finite()) {
        return Err(FkError::NotFinite { theta });
    }
    let n = limb_normals(mech, theta);
    let quadrics = [0, 1, 2].map(|i| limb_quadric(&n[i], &mech.w5_platform(i)));
    Ok((n, solve_quadrics(&quadrics)?))
}

/// The 8 complex roots in P³ of the limb quadrics `qᵀ A_i q = 0` at the actuated angles
/// `theta` (rad, CONVENTIONS §3), as [`forward_kinematics`] computes them before it clusters
/// and sorts them (module docs): quaternions `q = (w, x, y, z)` in ℂ⁴ scaled to unit length,
/// with an arbitrary complex phase, refined by Newton's method in ℂ, in the eigenvalue
/// solver's order. A root that did not converge is returned as it stands (its residual tells):
/// these are approximations, for a certifier to prove or refute.
pub fn quadric_roots(mech: &Mechanism, theta: [f64; 3]) -> Result<Vec<Vector4<C64>>, FkError> {
    let (_, roots) = roots_at(mech, theta)?;
    Ok(roots.roots.into_iter().map(|r| r.0).collect())
}

/// Forward kinematics: every orientation that the actuated angles `theta` (rad, CONVENTIONS §3)
/// assemble, each with the canonical elbows that the design's elbows close it in (module
/// docs), and the account of the 8 roots that shows none is missing.
///
/// ```
/// use uru3::prelude::*;
/// use uru3::kinematics::fk::forward_kinematics;
/// use uru3::kinematics::ik::actuator_angles;
/// let m = Mechanism::spec_reference([Elbow::Plus; 3]);
/// let r = Pose::new(0.3, 0.5, 0.9).rotation();
/// let theta = actuator_angles(&inverse_kinematics(&m, &r).unwrap());
/// let fk = forward_kinematics(&m, theta).unwrap();
/// assert!(fk.certificate.complete());
/// assert!(fk.solutions.iter().any(|s| (s.rotation - r).norm() < 1e-9));
/// ```
pub fn forward_kinematics(mech: &Mechanism, theta: [f64; 3]) -> Result<FkSolutions, FkError> {
    let (n, roots) = roots_at(mech, theta)?;
    let mut min_separation = f64::INFINITY;
    for (k, a) in roots.roots.iter().enumerate() {
        for b in &roots.roots[k + 1..] {
            min_separation = min_separation.min(projective_distance(&a.0, &b.0));
        }
    }
    let mut cert = FkCertificate {
        bezout: BEZOUT_NUMBER,
        rank_gap: roots.rank_gap,
        null_level: roots.null_level,
        refined: roots.roots.iter().filter(|r| r.2).count(),
        max_residual: roots.roots.iter().map(|r| r.1).fold(0.0, f64::max),
        min_separation,
        real_roots: 0,
        complex_roots: 0,
        assembled: 0,
        flipped: 0,
        unreachable: 0,
        limb_singular: 0,
    };
    // Roots closer than SEPARATION_TOLERANCE are one root, counted with multiplicity. Each is
    // scaled so that the largest entry of the cluster's first member is 1; the cluster stands
    // for the mean. (A real double root comes out as two roots ~1e-8 apart, often a conjugate
    // pair: their mean is real to rounding.)
    let mut clusters: Vec<(Vector4<C64>, usize, Vector4<C64>, usize)> = Vec::new();
    for (q, _, _) in &roots.roots {
        match clusters
            .iter_mut()
            .find(|c| projective_distance(&c.0, q) <= SEPARATION_TOLERANCE)
        {
            Some((_, mult, sum, big)) => {
                *mult += 1;
                *sum += q / q[*big];
            }
            None => {
                let big = q.icamax();
                clusters.push((*q, 1, q / q[big], big));
            }
        }
    }
    // Real roots as rotations, polished on SO(3).
    let mut real: Vec<(Corrected, usize)> = Vec::new();
    for (_, multiplicity, sum, _) in clusters {
        let z = sum / C64::from(multiplicity as f64);
        if z.iter().map(|c| c.im.abs()).fold(0.0, f64::max) > REAL_TOLERANCE {
            cert.complex_roots += multiplicity;
            continue;
        }
        let r0 = rotation_of(&z.map(|c| c.re));
        let mut polished = correct(mech, &n, &r0, RESIDUAL_TOLERANCE, 8);
        if !polished.converged {
            // At a double root M is singular: keep the better of the two.
            let unpolished = limb_residuals(mech, &n, &r0).amax();
            if unpolished < polished.residual {
                polished = Corrected {
                    rotation: r0,
                    residual: unpolished,
                    moved: 0.0,
                    converged: false,
                };
            }
        }
        real.push((polished, multiplicity));
    }
    cert.real_roots = real.len();
    let mut solutions = Vec::new();
    for (c, multiplicity) in real {
        match classify(mech, theta, &c.rotation) {
            RootClass::Assembled(axis_signs, cfg) => {
                let s = singularity_measures(&cfg);
                cert.assembled += 1;
                if axis_signs.contains(&-1) {
                    cert.flipped += 1;
                }
                solutions.push(FkSolution {
                    rotation: c.rotation,
                    pose: Pose::from_rotation(&c.rotation),
                    det_q: s.det_q,
                    det_m: s.det_m,
                    signs: signs_of(s.det_q, s.det_m),
                    axis_signs,
                    elbows: canonical_elbows(mech.elbows(), axis_signs),
                    limb_measures: s.limb_measures,
                    elbow_measures: cfg.limbs.map(|l| l.elbow_measure()),
                    residual: c.residual,
                    multiplicity,
                    configuration: *cfg,
                });
            }
            RootClass::Unreachable => cert.unreachable += 1,
            RootClass::LimbSingular => cert.limb_singular += 1,
        }
    }
    solutions.sort_by(|a, b| {
        (a.pose.xi_x, a.pose.xi_z, a.pose.phi)
            .partial_cmp(&(b.pose.xi_x, b.pose.xi_z, b.pose.phi))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    Ok(FkSolutions {
        solutions,
        certificate: cert,
    })
}

#[cfg(test)]
mod tests {
    use super::super::reference_design;
    use super::*;
    use crate::kinematics::ik::{actuator_angles, inverse_kinematics_at};
    use crate::kinematics::singularity::actuation_matrix_of;
    use crate::model::mechanism::Elbow;
    use crate::model::pose::wrap_angle;
    use crate::test_support::{arb_case, proptest_config};
    use nalgebra::{Rotation3, UnitQuaternion};
    use proptest::prelude::*;
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    use std::collections::BTreeMap;
    use std::f64::consts::{PI, TAU};

    /// Every solution must give back the actuated angles through the closed-form IK (CONVENTIONS §3)
    /// with its canonical elbows, up to `π` exactly on the limbs whose axis sign is −1; and,
    /// independently of the canonical labels, each limb must close at `theta` with the
    /// design's own elbow measured from the actuator's joint-2 axis `n_i`:
    /// `J3 = U1 + a·d/D + e_i·b·(n_i × d/D)` (module docs).
    fn assert_solutions_give_back(m: &Mechanism, theta: [f64; 3], fk: &FkSolutions) {
        let n = limb_normals(m, theta);
        for s in &fk.solutions {
            let cfg = inverse_kinematics(&m.with_elbows(s.elbows), &s.rotation)
                .expect("a solution is reachable");
            assert_eq!(cfg, s.configuration);
            let back = actuator_angles(&cfg);
            for i in 0..3 {
                let shift = if s.axis_signs[i] < 0 { PI } else { 0.0 };
                let d = wrap_angle(back[i] - theta[i] - shift).abs();
                assert!(
                    d < 1e-9,
                    "limb {}: IK gives {} for {} (axis sign {})",
                    i + 1,
                    back[i],
                    theta[i],
                    s.axis_signs[i]
                );
                let l = &cfg.limbs[i];
                let dv = l.u2 - l.u1;
                let dist = dv.norm();
                let a = (m.l2().powi(2) - m.l3().powi(2) + dist * dist) / (2.0 * dist);
                let b = (m.l2().powi(2) - a * a).max(0.0).sqrt();
                let e = m.elbows()[i].sign();
                let j3 = l.u1 + a * dv / dist + e * b * n[i].cross(&(dv / dist));
                assert!(
                    (j3 - l.j3).norm() < 1e-9 * m.l2().max(1.0),
                    "limb {}: the design's elbow about n_i puts J3 at {j3:?}, the solution at {:?}",
                    i + 1,
                    l.j3
                );
            }
            assert!(s.residual < 1e-12);
            let q = singularity_measures(&cfg);
            assert_eq!((q.det_q, q.det_m), (s.det_q, s.det_m));
            // Every elbow triple closes the loops at the same orientation and angles.
            for bits in 0..8 {
                let e = [0, 1, 2].map(|i| {
                    if bits >> i & 1 == 1 {
                        Elbow::Plus
                    } else {
                        Elbow::Minus
                    }
                });
                let cfg = inverse_kinematics(&m.with_elbows(e), &s.rotation).unwrap();
                let back = actuator_angles(&cfg);
                assert!((0..3).all(|i| {
                    let d = wrap_angle(back[i] - theta[i]).abs();
                    d < 1e-9 || (PI - d).abs() < 1e-9
                }));
            }
        }
    }

    /// For 1 000 random reachable poses (500 of the reference design file, 500 of
    /// random designs), IK then FK returns the original rotation among its solutions to 1e-9
    /// (Frobenius), every solution gives back the actuated angles through IK, and the count is
    /// certified. Prints the distribution of solution counts (`--nocapture`).
    #[test]
    fn round_trip_ik_then_fk() {
        let reference = reference_design();
        let mut runner = TestRunner::new(proptest_config(1000));
        let random_designs = arb_case();
        let pose = (0.0f64..TAU, 0.0f64..1.3, -PI..PI);
        let mut cases = Vec::new();
        while cases.len() < 1000 {
            let (m, p) = if cases.len() < 500 {
                let (z, x, ph) = pose.new_tree(&mut runner).unwrap().current();
                (reference, Pose::new(z, x, ph))
            } else {
                random_designs.new_tree(&mut runner).unwrap().current()
            };
            if let Ok(cfg) = inverse_kinematics_at(&m, &p) {
                cases.push((m, cfg));
            }
        }
        // Histograms [reference design, random designs]: assembled solutions, real roots.
        let mut assembled: [BTreeMap<usize, usize>; 2] = Default::default();
        let mut real: [BTreeMap<usize, usize>; 2] = Default::default();
        let (mut worst, mut incomplete) = (0.0f64, 0);
        for (k, (m, cfg)) in cases.iter().enumerate() {
            let theta = actuator_angles(cfg);
            let fk = forward_kinematics(m, theta).unwrap();
            let err = fk
                .solutions
                .iter()
                .map(|s| (s.rotation - cfg.rotation).norm())
                .fold(f64::INFINITY, f64::min);
            let det_m = singularity_measures(cfg).det_m;
            assert!(
                err < 1e-9,
                "{m:?} at {:?} (det M {det_m:e}): nearest solution {err:e}, {:?}",
                Pose::from_rotation(&cfg.rotation),
                fk.certificate
            );
            worst = worst.max(err);
            assert_solutions_give_back(m, theta, &fk);
            if !fk.certificate.complete() {
                incomplete += 1;
            }
            *assembled[k / 500].entry(fk.solutions.len()).or_default() += 1;
            *real[k / 500].entry(fk.certificate.real_roots).or_default() += 1;
            let c = &fk.certificate;
            assert_eq!(c.real_roots + c.complex_roots, 8);
            assert_eq!(
                c.complex_roots % 2,
                0,
                "complex roots come in conjugate pairs"
            );
            assert_eq!(c.assembled, fk.solutions.len());
            assert_eq!(c.real_roots, c.assembled + c.unreachable + c.limb_singular);
        }
        for (g, name) in ["reference design", "random designs"].iter().enumerate() {
            println!("{name}: assembled solutions per case {:?}", assembled[g]);
            println!("{name}: real roots of (1) per case {:?}", real[g]);
        }
        println!("worst round-trip error {worst:e}; incomplete certificates {incomplete}");
        assert_eq!(incomplete, 0);
    }

    /// Actuated angles that are not from IK (any triple): every solution still gives them back.
    #[test]
    fn random_actuator_angles_solutions_give_back_theta() {
        let m = reference_design();
        let mut runner = TestRunner::new(proptest_config(200));
        let strat = prop::array::uniform3(-PI..PI);
        let mut counts: BTreeMap<usize, usize> = BTreeMap::new();
        for _ in 0..200 {
            let theta = strat.new_tree(&mut runner).unwrap().current();
            let fk = forward_kinematics(&m, theta).unwrap();
            assert!(fk.certificate.complete(), "{theta:?}: {:?}", fk.certificate);
            assert_solutions_give_back(&m, theta, &fk);
            *counts.entry(fk.solutions.len()).or_default() += 1;
        }
        println!("random theta, assembled solutions per case: {counts:?}");
    }

    /// Brute force, independent of the algebra: Newton's method from 4 000 rotations spread
    /// over SO(3), with steps capped at 0.4 rad, collects every real root of (1) it reaches;
    /// FK must have found the same rotations, no more and no fewer.
    #[test]
    fn brute_force_sampling_of_so3_finds_the_same_roots() {
        let m = reference_design();
        let mut thetas: Vec<[f64; 3]> = [
            Pose::new(0.3, 0.5, 0.9),
            Pose::new(2.0, 1.1, -0.4),
            Pose::new(4.5, 0.05, 1.2),
        ]
        .iter()
        .map(|p| actuator_angles(&inverse_kinematics_at(&m, p).unwrap()))
        .collect();
        thetas.extend([[0.4, -2.1, 1.3], [-1.0, 0.2, 2.8], [2.5, 2.5, -0.7]]);
        // Low-discrepancy unit quaternions (Shoemake's map of a Halton-like sequence).
        let samples: Vec<Matrix3<f64>> = (0..4000)
            .map(|k| {
                let frac = |x: f64| x - x.floor();
                let (u1, u2, u3) = (
                    frac(0.5 + k as f64 * 0.754_877_666),
                    frac(0.5 + k as f64 * 0.569_840_291),
                    frac(0.5 + k as f64 * 0.362_249_3),
                );
                let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
                let q = Vector4::new(
                    a * (TAU * u2).sin(),
                    a * (TAU * u2).cos(),
                    b * (TAU * u3).sin(),
                    b * (TAU * u3).cos(),
                );
                rotation_of(&q)
            })
            .collect();
        for theta in thetas {
            let n = limb_normals(&m, theta);
            let mut found: Vec<Matrix3<f64>> = Vec::new();
            for r0 in &samples {
                let mut r = *r0;
                for _ in 0..60 {
                    let f = limb_residuals(&m, &n, &r);
                    if f.amax() < 1e-14 {
                        break;
                    }
                    let w5 = [0, 1, 2].map(|i| r * m.w5_platform(i));
                    let Some(mut step) = actuation_matrix_of(&n, &w5).lu().solve(&f) else {
                        break;
                    };
                    if step.norm() > 0.4 {
                        step *= 0.4 / step.norm();
                    }
                    r = Rotation3::new(step).into_inner() * r;
                }
                if limb_residuals(&m, &n, &r).amax() < 1e-13
                    && !found.iter().any(|g| (g - r).norm() < 1e-6)
                {
                    found.push(r);
                }
            }
            let fk = forward_kinematics(&m, theta).unwrap();
            assert_eq!(
                found.len(),
                fk.certificate.real_roots,
                "theta {theta:?}: sampling found {} real roots, FK {:?}",
                found.len(),
                fk.certificate
            );
            // Assembled, decided here from the geometry alone (CONVENTIONS §3): every limb regular
            // (|w1 × w5| clear of 0) and in reach; the axis sign does not matter.
            let assembled: Vec<_> = found
                .iter()
                .filter(|r| {
                    (0..3).all(|i| {
                        let w1 = m.w1(i);
                        let w5 = *r * m.w5_platform(i);
                        let dist = (m.rho_p() * w5 + m.rho_b() * w1).norm();
                        w1.cross(&w5).norm() > 1e-6
                            && dist <= m.l2() + m.l3()
                            && dist >= (m.l2() - m.l3()).abs()
                    })
                })
                .collect();
            assert_eq!(assembled.len(), fk.solutions.len(), "theta {theta:?}");
            for r in assembled {
                assert!(fk.solutions.iter().any(|s| (s.rotation - r).norm() < 1e-9));
            }
            println!(
                "theta {theta:?}: {} real roots, {} assembled",
                found.len(),
                fk.solutions.len()
            );
        }
    }

    /// A design whose assemblies were computed independently by a Gröbner basis: psi = zeta =
    /// atan(1/√2), rb = 0.8, rp = 1, l2 = l3 = 3, at the actuated angles of the orientation
    /// with quaternion ∝ (1, 1/5, −1/3, 1/7). The 8 roots are 4 genuine real assemblies (three
    /// of them with some limb's axis sign −1, closing it with the other elbow) and 4
    /// limb-singular roots, which stay rejected.
    #[test]
    fn every_real_assembly_of_the_groebner_example_is_listed() {
        let angle = (1.0f64 / 2.0f64.sqrt()).atan();
        let expected = [
            [0.9239, 0.1848, -0.3080, 0.1320],
            [0.2185, 0.4617, 0.8139, -0.2770],
            [0.2170, -0.6483, 0.4927, 0.5383],
            [-0.2271, 0.5766, 0.0011, 0.7849],
        ];
        for bits in 0..8 {
            let e = [0, 1, 2].map(|i| {
                if bits >> i & 1 == 1 {
                    Elbow::Minus
                } else {
                    Elbow::Plus
                }
            });
            let m = Mechanism::try_new(1.0, 0.8, angle, angle, 3.0, 3.0, e).unwrap();
            let r = rotation_of(&Vector4::new(1.0, 1.0 / 5.0, -1.0 / 3.0, 1.0 / 7.0));
            let theta = actuator_angles(&inverse_kinematics(&m, &r).unwrap());
            let fk = forward_kinematics(&m, theta).unwrap();
            let c = &fk.certificate;
            assert_eq!(fk.solutions.len(), 4, "elbows {e:?}: {c:?}");
            assert_eq!((c.assembled, c.limb_singular, c.unreachable), (4, 4, 0));
            assert_eq!(c.real_roots + c.complex_roots, 8);
            assert!(c.flipped >= 1, "{c:?}");
            for q in expected {
                let q = Vector4::from(q).normalize();
                let hit = fk.solutions.iter().any(|s| {
                    let u = UnitQuaternion::from_matrix(&s.rotation);
                    let v = Vector4::new(u.w, u.i, u.j, u.k);
                    v.dot(&q).abs() > 1.0 - 1e-7
                });
                assert!(hit, "elbows {e:?}: no solution near {q:?}");
            }
            assert_solutions_give_back(&m, theta, &fk);
        }
    }
}
