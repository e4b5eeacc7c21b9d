//! All common zeros of three quadrics in P³ by the Macaulay null-space method (module docs of
//! [`super`]): the monomial tables, the Macaulay matrix and its null space, the eigenvalue
//! root finder and the complex Newton refinement.

use super::*;
use nalgebra::{DMatrix, Matrix4, SMatrix, SVector, Vector4};
use std::sync::OnceLock;

// ---------------------------------------------------------------------------------------------
// Monomials of the Macaulay construction.

/// Exponent vectors of the monomials in `(q0, q1, q2, q3)` by degree, and the index maps the
/// Macaulay matrix needs.
struct Monomials {
    /// The 10 quadratic monomials.
    deg2: Vec<[u8; 4]>,
    /// `times22[a][b]`: index among the 35 quartics of `deg2[a]·deg2[b]`.
    times22: [[usize; 10]; 10],
    /// `times3[m][j]`: index among the quartics of (cubic m)·q_j.
    times3: [[usize; 4]; 20],
}

fn monomials_of_degree(d: u8) -> Vec<[u8; 4]> {
    let mut out = Vec::new();
    for e0 in (0..=d).rev() {
        for e1 in (0..=d - e0).rev() {
            for e2 in (0..=d - e0 - e1).rev() {
                out.push([e0, e1, e2, d - e0 - e1 - e2]);
            }
        }
    }
    out
}

fn monomials() -> &'static Monomials {
    static TABLES: OnceLock<Monomials> = OnceLock::new();
    TABLES.get_or_init(|| {
        let deg2 = monomials_of_degree(2);
        let deg3 = monomials_of_degree(3);
        let deg4 = monomials_of_degree(4);
        let index4 = |e: [u8; 4]| deg4.iter().position(|&m| m == e).expect("a quartic");
        let add = |a: [u8; 4], b: [u8; 4]| [0, 1, 2, 3].map(|j| a[j] + b[j]);
        let mut times22 = [[0; 10]; 10];
        for (a, ea) in deg2.iter().enumerate() {
            for (b, eb) in deg2.iter().enumerate() {
                times22[a][b] = index4(add(*ea, *eb));
            }
        }
        let mut times3 = [[0; 4]; 20];
        for (m, em) in deg3.iter().enumerate() {
            for (j, slot) in times3[m].iter_mut().enumerate() {
                let mut e = *em;
                e[j] += 1;
                *slot = index4(e);
            }
        }
        Monomials {
            deg2,
            times22,
            times3,
        }
    })
}

/// The coefficients of `qᵀ A q` on the quadratic monomials (`A` symmetric).
fn quadric_coefficients(a: &Matrix4<f64>) -> [f64; 10] {
    let t = monomials();
    let mut c = [0.0; 10];
    for (k, e) in t.deg2.iter().enumerate() {
        let mut idx = [0usize; 2];
        let mut n = 0;
        for (j, &ej) in e.iter().enumerate() {
            for _ in 0..ej {
                idx[n] = j;
                n += 1;
            }
        }
        c[k] = if idx[0] == idx[1] {
            a[(idx[0], idx[0])]
        } else {
            2.0 * a[(idx[0], idx[1])]
        };
    }
    c
}

/// Fixed linear forms for the shifts of the null space (pseudo-random, fixed so that the same
/// input gives the same digits). Tried in pairs `(h, g)` until `h` separates the roots well.
const SHIFT_FORMS: [[f64; 4]; 4] = [
    [0.629_447, -0.804_919, 0.811_584, 0.746_026],
    [0.264_718, -0.443_004, 0.093_763, 0.915_014],
    [-0.684_774, 0.941_186, 0.914_334, -0.029_249],
    [0.600_561, -0.716_227, -0.156_477, 0.831_471],
];

/// Projective distance of two non-zero complex vectors: the sine of the angle between the lines.
/// Computed as the length of the part of `b̂` orthogonal to `â`, which keeps small distances
/// accurate (unlike `sqrt(1 − |âᴴb̂|²)`).
pub(super) fn projective_distance(a: &Vector4<C64>, b: &Vector4<C64>) -> f64 {
    let a = a / C64::from(a.norm());
    let b = b / C64::from(b.norm());
    (b - a * a.dotc(&b)).norm()
}

/// `qᵀ A q` in complex arithmetic.
fn eval_quadric(a: &Matrix4<f64>, q: &Vector4<C64>) -> C64 {
    let aq = a.map(C64::from) * q;
    q.dot(&aq)
}

/// Newton's method in ℂ⁴ on `qᵀ A_i q = 0` (i = 1..3) and the linear normalisation
/// `q̄₀ᵀ q = 1` (`q₀` the start, scaled to unit length): the usual projective Newton. Returns
/// the root scaled to unit length, its residual `max_i |f_i|` and whether it converged.
fn refine_complex(a: &[Matrix4<f64>; 3], start: &Vector4<C64>) -> (Vector4<C64>, f64, bool) {
    let mut q = start / C64::from(start.norm());
    let c = q.map(|z| z.conj());
    let ac = a.map(|m| m.map(C64::from));
    let residual = |q: &Vector4<C64>| {
        let u = q / C64::from(q.norm());
        (0..3)
            .map(|i| eval_quadric(&a[i], &u).norm())
            .fold(0.0, f64::max)
    };
    for _ in 0..40 {
        let mut f = Vector4::<C64>::zeros();
        let mut j = Matrix4::<C64>::zeros();
        for i in 0..3 {
            let aq = ac[i] * q;
            f[i] = q.dot(&aq);
            j.row_mut(i).copy_from(&(aq * C64::from(2.0)).transpose());
        }
        f[3] = c.dot(&q) - C64::from(1.0);
        j.row_mut(3).copy_from(&c.transpose());
        let Some(dq) = j.lu().solve(&f) else { break };
        q -= dq;
        if dq.norm() <= 1e-15 * q.norm() {
            break;
        }
    }
    let r = residual(&q);
    (q / C64::from(q.norm()), r, r <= RESIDUAL_TOLERANCE)
}

/// The 8 common zeros in P³ of three quadrics `qᵀ A_i q`, refined (unit length, arbitrary
/// phase), with the rank numbers of the Macaulay matrix and the convergence of each.
pub(super) struct QuadricRoots {
    pub(super) roots: Vec<(Vector4<C64>, f64, bool)>,
    pub(super) rank_gap: f64,
    pub(super) null_level: f64,
}

/// All common zeros of three quadrics in P³ by the Macaulay null-space method (module docs).
pub(super) fn solve_quadrics(a: &[Matrix4<f64>; 3]) -> Result<QuadricRoots, FkError> {
    let t = monomials();
    let coef = a.map(|m| quadric_coefficients(&m));
    // Degree-4 Macaulay matrix, padded with zero rows to 35×35 so the SVD gives all of V.
    let mut mac = DMatrix::<f64>::zeros(35, 35);
    for (i, c) in coef.iter().enumerate() {
        for b in 0..10 {
            for (k, ck) in c.iter().enumerate() {
                mac[(10 * i + b, t.times22[k][b])] += ck;
            }
        }
    }
    let svd = mac
        .try_svd(false, true, f64::EPSILON, 10_000)
        .ok_or(FkError::Eigen {
            reason: "the SVD of the Macaulay matrix did not converge",
        })?;
    let s = &svd.singular_values;
    let scale = s[0];
    let null_dimension = s.iter().filter(|&&x| x <= RANK_TOLERANCE * scale).count();
    let rank_gap = s[26] / scale;
    let null_level = s[27] / scale;
    if null_dimension != BEZOUT_NUMBER {
        return Err(FkError::NotIsolated {
            null_dimension,
            rank_gap,
        });
    }
    let v_t = svd.v_t.ok_or(FkError::Eigen {
        reason: "the SVD returned no right singular vectors",
    })?;
    // Null-space basis N (35×8): its columns span the quartic monomial vectors of the roots.
    let null = v_t.rows(27, BEZOUT_NUMBER).transpose();
    let shifted = |form: &[f64; 4]| {
        DMatrix::<f64>::from_fn(20, BEZOUT_NUMBER, |r, col| {
            (0..4)
                .map(|j| form[j] * null[(t.times3[r][j], col)])
                .sum::<f64>()
        })
    };
    let mut chosen = None;
    for k in 0..SHIFT_FORMS.len() {
        let bh = shifted(&SHIFT_FORMS[k]);
        let Some(sh) = bh.try_svd(true, true, f64::EPSILON, 10_000) else {
            continue;
        };
        let sv = &sh.singular_values;
        if sv[BEZOUT_NUMBER - 1] > 1e-8 * sv[0] {
            let bg = shifted(&SHIFT_FORMS[(k + 1) % SHIFT_FORMS.len()]);
            let (u, v_t) = (sh.u.expect("u"), sh.v_t.expect("v_t"));
            let inv_s = DMatrix::from_diagonal(&sv.map(|x| 1.0 / x));
            let m = v_t.transpose() * inv_s * u.transpose() * bg;
            chosen = Some(SMatrix::<f64, 8, 8>::from_fn(|r, c| m[(r, c)]));
            break;
        }
    }
    let mult = chosen.ok_or(FkError::Eigen {
        reason: "no linear form separates the roots (degree-3 rows rank-deficient)",
    })?;
    let schur =
        nalgebra::linalg::Schur::try_new(mult, f64::EPSILON, 10_000).ok_or(FkError::Eigen {
            reason: "the Schur decomposition of the 8x8 multiplication matrix did not converge",
        })?;
    let eigenvalues = schur.complex_eigenvalues();
    let mult_c = mult.map(C64::from);
    let norm = mult.norm().max(1.0);
    let mut roots = Vec::with_capacity(BEZOUT_NUMBER);
    for lambda in eigenvalues.iter() {
        let y = eigenvector(&mult_c, *lambda, norm).ok_or(FkError::Eigen {
            reason: "inverse iteration for an eigenvector failed",
        })?;
        // u = N y: the quartic monomials of the root, up to scale.
        let u: SVector<C64, 35> =
            SVector::from_fn(|r, _| (0..BEZOUT_NUMBER).map(|l| y[l] * null[(r, l)]).sum::<C64>());
        // q_j ∝ u[m·q_j] for the cubic m with the largest such entries.
        let best = (0..20)
            .max_by(|&m1, &m2| {
                let w = |m: usize| (0..4).map(|j| u[t.times3[m][j]].norm_sqr()).sum::<f64>();
                w(m1).total_cmp(&w(m2))
            })
            .unwrap_or(0);
        let q = Vector4::from_fn(|j, _| u[t.times3[best][j]]);
        roots.push(refine_complex(a, &q));
    }
    Ok(QuadricRoots {
        roots,
        rank_gap,
        null_level,
    })
}

/// An eigenvector of `m` for the eigenvalue `lambda` by inverse iteration with a shift off
/// `lambda` by `1e-11·norm` (three iterations; the shift keeps `m − μI` invertible).
fn eigenvector(m: &SMatrix<C64, 8, 8>, lambda: C64, norm: f64) -> Option<SVector<C64, 8>> {
    for attempt in 1..=3 {
        let eps = 1e-11 * norm * attempt as f64;
        let mu = lambda + C64::new(eps, 0.7 * eps);
        let shifted = m - SMatrix::<C64, 8, 8>::identity() * mu;
        let lu = shifted.lu();
        let mut y = SVector::<C64, 8>::from_fn(|k, _| C64::new(1.0, 0.1 * k as f64));
        let mut ok = true;
        for _ in 0..3 {
            match lu.solve(&y) {
                Some(z) if z.iter().all(|c| c.re.is_finite() && c.im.is_finite()) => {
                    y = z / C64::from(z.norm());
                }
                _ => {
                    ok = false;
                    break;
                }
            }
        }
        if ok {
            return Some(y);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::mechanism::Elbow;
    use crate::test_support::reference_mechanism;

    /// Three quadrics with known roots, `p0² = c1 p3²`, `p1² = ∓c2 p3²`, `p2² = c3 p3²` in
    /// coordinates `p = L q` with a random `L`: 8 roots, all real or all complex.
    #[test]
    fn solver_finds_every_root_of_a_known_system() {
        let l = Matrix4::new(
            0.9, 0.2, -0.3, 0.1, -0.4, 1.1, 0.25, 0.3, 0.15, -0.35, 0.8, -0.2, 0.3, 0.1, 0.45, 1.2,
        );
        let l_inv = l.try_inverse().unwrap();
        let (c1, c2, c3) = (0.7, 1.9, 0.4);
        for sign in [1.0, -1.0] {
            let diag = |k: usize, c: f64| {
                let mut d = Matrix4::zeros();
                d[(k, k)] = 1.0;
                d[(3, 3)] = -c;
                l.transpose() * d * l
            };
            let a = [diag(0, c1), diag(1, sign * c2), diag(2, c3)];
            let roots = solve_quadrics(&a).unwrap();
            assert!(roots.rank_gap > 1e-6 && roots.null_level < 1e-13);
            let sqrt_c = |c: f64| {
                if c >= 0.0 {
                    C64::new(c.sqrt(), 0.0)
                } else {
                    C64::new(0.0, (-c).sqrt())
                }
            };
            for k in 0..8 {
                let s = |bit: usize| if k >> bit & 1 == 1 { 1.0 } else { -1.0 };
                let p = Vector4::new(
                    sqrt_c(c1) * s(0),
                    sqrt_c(sign * c2) * s(1),
                    sqrt_c(c3) * s(2),
                    C64::from(1.0),
                );
                let q = l_inv.map(C64::from) * p;
                let near = roots
                    .roots
                    .iter()
                    .map(|r| projective_distance(&r.0, &q))
                    .fold(f64::INFINITY, f64::min);
                assert!(near < 1e-12, "root {k} (sign {sign}): nearest at {near:e}");
            }
            assert!(roots.roots.iter().all(|r| r.2));
        }
    }

    /// A curve of common zeros is reported, not solved.
    #[test]
    fn dependent_equations_are_not_isolated() {
        let m = reference_mechanism([Elbow::Plus; 3]);
        let n = limb_normals(&m, [0.3, -1.0, 2.0]);
        let a1 = limb_quadric(&n[0], &m.w5_platform(0));
        let a2 = limb_quadric(&n[1], &m.w5_platform(1));
        match solve_quadrics(&[a1, a2, a1 + a2 * 0.5]) {
            Err(FkError::NotIsolated { null_dimension, .. }) => assert!(null_dimension > 8),
            other => panic!(
                "expected NotIsolated, got {:?}",
                other.map(|r| r.roots.len())
            ),
        }
        assert!(matches!(
            forward_kinematics(&m, [0.1, f64::NAN, 0.0]),
            Err(FkError::NotFinite { .. })
        ));
    }
}
