//! What a set of measurements can identify: the identification Jacobian at the nominal
//! design, its nuisance unknowns (the instrument's frame, marker coordinates) projected out,
//! scaled by the parameters' tolerances, and split by its singular values into the
//! combinations the measurements determine and the directions they cannot see.
//!
//! Scaling: column j is multiplied by parameter j's tolerance, so the reduced Jacobian maps
//! errors in units of their tolerance to residuals in units of their noise. A direction `v`
//! (unit length in those units) with singular value `s` is then estimated with standard error
//! `1/s` tolerances: it is **identified** when `s ≥ 1` (the measurements know it at least as
//! well as the drawing does), else it is reported as unidentifiable from these measurements,
//! with the measurement that would show it.

use nalgebra::{DMatrix, DVector};

use crate::calibration::geometry::{GeometryErrors, PARAMETER_COUNT};

/// Least singular value (in noise over tolerance units) of an identified direction: its
/// standard error is then at most its tolerance.
pub const MIN_INFORMATION: f64 = 1.0;

/// A linear combination `Σ c_j δ_j` of the geometric errors (rad or length unit), its leading
/// term first with coefficient 1.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Combination {
    /// `(parameter index, coefficient)`, the leading term first.
    pub terms: Vec<(usize, f64)>,
}

impl Combination {
    /// Its value for the errors `e`.
    pub fn value(&self, e: &GeometryErrors) -> f64 {
        self.terms.iter().map(|(j, c)| c * e.values[*j]).sum()
    }

    /// In words: `limb1.joint23.offset + 1·limb1.joint34.offset`.
    pub fn describe(&self) -> String {
        let mut s = String::new();
        for (k, (j, c)) in self.terms.iter().enumerate() {
            let name = GeometryErrors::name(*j);
            if k == 0 {
                s.push_str(&name);
            } else {
                let sign = if *c < 0.0 { '−' } else { '+' };
                s.push_str(&format!(" {sign} {:.4}·{name}", c.abs()));
            }
        }
        s
    }
}

/// Projects the columns of `a` onto the orthogonal complement of the columns of `nuisance`
/// (which must have full column rank: checked by the caller through [`nuisance_rank`]).
pub fn project_out(a: &DMatrix<f64>, nuisance: &DMatrix<f64>) -> DMatrix<f64> {
    if nuisance.ncols() == 0 {
        return a.clone();
    }
    let q = nuisance.clone().qr().q();
    a - &q * (q.transpose() * a)
}

/// The numerical rank of the nuisance columns (relative threshold 1e-10 on the singular
/// values, each column first scaled to unit norm).
pub fn nuisance_rank(nuisance: &DMatrix<f64>) -> usize {
    if nuisance.ncols() == 0 {
        return 0;
    }
    let mut n = nuisance.clone();
    for mut c in n.column_iter_mut() {
        let norm = c.norm();
        if norm > 0.0 {
            c /= norm;
        }
    }
    let s = n.singular_values();
    let top = s.max();
    s.iter().filter(|v| **v > 1e-10 * top).count()
}

/// The split of the reduced, scaled Jacobian.
#[derive(Debug, Clone)]
pub struct Split {
    /// The identified parameters: the first `rank` columns a column-pivoted QR picks, in
    /// parameter order.
    pub base: Vec<usize>,
    /// For each base parameter, the combination of the errors its estimate measures (the base
    /// parameter plus what the fixed ones contribute through it).
    pub combinations: Vec<Combination>,
    /// The directions the measurements cannot see (unit tolerance scale, reduced row-echelon
    /// form over the parameter order), as combinations of the errors (leading coefficient 1).
    pub unseen: Vec<Combination>,
    /// The same directions in tolerance units (69 entries each), for the visibility tests.
    pub unseen_scaled: Vec<DVector<f64>>,
    /// Singular values of the reduced, scaled Jacobian, largest first.
    pub singular_values: Vec<f64>,
}

/// Split the reduced Jacobian `reduced` (residual rows × 69, already with the nuisance
/// projected out, columns in raw units) scaled by the tolerances `tol`.
pub fn split(reduced: &DMatrix<f64>, tol: &[f64; PARAMETER_COUNT]) -> Split {
    let mut scaled = reduced.clone();
    for (j, mut c) in scaled.column_iter_mut().enumerate() {
        c *= tol[j];
    }
    let svd = scaled.clone().svd(false, true);
    let mut order: Vec<usize> = (0..svd.singular_values.len()).collect();
    order.sort_by(|a, b| svd.singular_values[*b].total_cmp(&svd.singular_values[*a]));
    let singular_values: Vec<f64> = order.iter().map(|&k| svd.singular_values[k]).collect();
    let v_t = svd.v_t.expect("asked for V");
    let rank = singular_values
        .iter()
        .filter(|s| **s >= MIN_INFORMATION)
        .count();
    // The unseen directions: right singular vectors below the threshold, plus every direction
    // beyond the row count (a short Jacobian has more columns than singular values).
    let mut unseen_basis: Vec<DVector<f64>> = order
        .iter()
        .filter(|&&k| svd.singular_values[k] < MIN_INFORMATION)
        .map(|&k| v_t.row(k).transpose())
        .collect();
    if v_t.nrows() < PARAMETER_COUNT {
        // Complete the basis: the orthogonal complement of V's rows.
        let seen = DMatrix::from_rows(
            &order
                .iter()
                .filter(|&&k| svd.singular_values[k] >= MIN_INFORMATION)
                .map(|&k| v_t.row(k).into_owned())
                .collect::<Vec<_>>(),
        );
        let all = DMatrix::<f64>::identity(PARAMETER_COUNT, PARAMETER_COUNT);
        let complement = project_out(&all, &seen.transpose());
        let c_svd = complement.svd(true, false);
        let u = c_svd.u.expect("asked for U");
        unseen_basis = (0..PARAMETER_COUNT)
            .filter(|&k| c_svd.singular_values[k] > 0.5)
            .map(|k| u.column(k).into_owned())
            .collect();
    }
    let unseen_scaled = echelon(&unseen_basis);
    let unseen = unseen_scaled
        .iter()
        .map(|v| {
            // Scaled direction v: the errors move by tol_j v_j.
            let lead = (0..PARAMETER_COUNT)
                .find(|&j| v[j].abs() > 0.0)
                .expect("non-zero");
            let d_lead = tol[lead] * v[lead];
            let mut terms = vec![(lead, 1.0)];
            for j in lead + 1..PARAMETER_COUNT {
                let c = tol[j] * v[j] / d_lead;
                if v[j].abs() > 1e-9 {
                    terms.push((j, c));
                }
            }
            Combination { terms }
        })
        .collect();
    // The base parameters by column-pivoted QR of the scaled matrix.
    let qr = scaled.clone().col_piv_qr();
    let mut order = nalgebra::RowDVector::<f64>::from_fn(PARAMETER_COUNT, |_, j| j as f64);
    qr.p().permute_columns(&mut order);
    let mut base: Vec<usize> = order.iter().take(rank).map(|v| *v as usize).collect();
    base.sort_unstable();
    let others: Vec<usize> = (0..PARAMETER_COUNT).filter(|j| !base.contains(j)).collect();
    let jb = scaled.select_columns(&base);
    let jn = scaled.select_columns(&others);
    // Jn ≈ Jb K: an estimate of the base parameters measures u_B + K u_N (tolerance units).
    let k = if base.is_empty() || others.is_empty() {
        DMatrix::zeros(base.len(), others.len())
    } else {
        jb.clone()
            .svd(true, true)
            .solve(&jn, 1e-12)
            .expect("asked for U and V")
    };
    let combinations = base
        .iter()
        .enumerate()
        .map(|(bi, &b)| {
            let mut terms = vec![(b, 1.0)];
            for (ni, &n) in others.iter().enumerate() {
                if k[(bi, ni)].abs() > 1e-6 {
                    terms.push((n, k[(bi, ni)] * tol[b] / tol[n]));
                }
            }
            Combination { terms }
        })
        .collect();
    Split {
        base,
        combinations,
        unseen,
        unseen_scaled,
        singular_values,
    }
}

/// The reduced row-echelon form of a set of directions (rows), pivoting on the parameter
/// order: each direction then has a leading parameter no other direction contains, which makes
/// it readable (`limb1.link2.length` alone, `limb1.joint23.offset − limb1.joint34.offset`).
fn echelon(rows: &[DVector<f64>]) -> Vec<DVector<f64>> {
    let mut m: Vec<DVector<f64>> = rows.to_vec();
    let mut lead_row = 0;
    for col in 0..PARAMETER_COUNT {
        if lead_row == m.len() {
            break;
        }
        let (best, value) = (lead_row..m.len())
            .map(|r| (r, m[r][col].abs()))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .expect("rows left");
        if value < 1e-8 {
            continue;
        }
        m.swap(lead_row, best);
        let pivot = m[lead_row][col];
        m[lead_row] /= pivot;
        let p = m[lead_row].clone();
        for (r, row) in m.iter_mut().enumerate() {
            if r != lead_row {
                let f = row[col];
                *row -= &p * f;
            }
        }
        lead_row += 1;
    }
    for row in m.iter_mut() {
        for v in row.iter_mut() {
            if v.abs() < 1e-9 {
                *v = 0.0;
            }
        }
    }
    m.truncate(lead_row);
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A hand-made Jacobian: parameter 0 seen alone, parameters 1 and 2 only through their
    /// sum, parameter 3 never; everything else seen alone. The split must identify 0, one of
    /// {1, 2} with the other as its partner (coefficient 1), and report 3 and `1 − 2` unseen.
    #[test]
    fn split_of_a_hand_made_jacobian() {
        let tol = [1e-4; PARAMETER_COUNT];
        let rows = 200;
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        // Random columns: full rank, each seen alone.
        let mut j =
            DMatrix::<f64>::from_fn(rows, PARAMETER_COUNT, |_, _| rng.gen_range(-1.0..1.0) * 1e6);
        for r in 0..rows {
            j[(r, 2)] = j[(r, 1)];
            j[(r, 3)] = 0.0;
        }
        let s = split(&j, &tol);
        assert_eq!(s.base.len(), PARAMETER_COUNT - 2);
        assert!(!s.base.contains(&3));
        let pair = s.base.iter().find(|b| **b == 1 || **b == 2).unwrap();
        let bi = s.base.iter().position(|b| b == pair).unwrap();
        let partner = if *pair == 1 { 2 } else { 1 };
        assert_eq!(s.combinations[bi].terms.len(), 2);
        assert_eq!(s.combinations[bi].terms[1].0, partner);
        assert!((s.combinations[bi].terms[1].1 - 1.0).abs() < 1e-9);
        assert_eq!(s.unseen.len(), 2);
        let described: Vec<String> = s.unseen.iter().map(Combination::describe).collect();
        assert!(described.contains(&"limb1.base_angle − 1.0000·limb1.base_height".to_string()));
        assert!(described.contains(&"limb1.joint1.elevation".to_string()));
    }
}
