//! First order: the sensitivities' position rows, the worst case over the tolerance box (the
//! zonotope support, normalised like the paper's index), its vertex, the linear displacement
//! and the error budget.

use super::*;
use crate::accuracy::error_model::{worst_case_norm, worst_case_vertex};
use crate::model::screw::Twist;
use crate::model::tolerances::ToleranceClass;
use nalgebra::{Matrix3xX, Vector3};

/// One budget line: a parameter's first-order effect on O at its tolerance.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BudgetEntry {
    /// Full name, e.g. `limb1.joint12.angle`.
    pub parameter: String,
    /// Its tolerance class.
    pub class: ToleranceClass,
    /// Its tolerance (rad or length unit).
    pub tolerance: f64,
    /// `|ST_j|·tol_j/(rp·Δθ̄)`.
    pub effect: f64,
}

impl ToleranceModel {
    /// Rows 4–6 of `S` for the parameters `keep` selects, each column times its tolerance.
    fn scaled_position_rows(&self, keep: impl Fn(&Parameter) -> bool) -> Matrix3xX<f64> {
        let cols: Vec<Vector3<f64>> = self
            .parameters
            .iter()
            .enumerate()
            .filter(|(_, p)| keep(p))
            .map(|(j, p)| self.sensitivity.fixed_view::<3, 1>(3, j) * p.tolerance)
            .collect();
        Matrix3xX::from_columns(&cols)
    }

    /// First-order worst case of `|Δp|` over the box of the parameters `keep` selects, normalised.
    pub fn linear_worst_case_of(&self, keep: impl Fn(&Parameter) -> bool) -> f64 {
        worst_case_norm(&self.scaled_position_rows(keep)) / self.scale()
    }

    /// First-order worst case of `|Δp|` over the whole tolerance box, normalised by `rp·Δθ̄`.
    pub fn linear_worst_case(&self) -> f64 {
        self.linear_worst_case_of(|_| true)
    }

    /// The paper's index `ΔEmax/(rp·Δθ̄)` at this pose ([`crate::accuracy::error_model::error_index`]):
    /// the four paper sources at Δθ̄.
    pub fn paper_index(&self) -> f64 {
        self.paper_index
    }

    /// The parameter errors of the first-order worst case: `δ_j = ±tol_j` at the box vertex
    /// where the linear `|Δp|` is largest (the opposite vertex is as bad to first order).
    pub fn worst_case_errors(&self) -> Vec<f64> {
        self.worst_case_errors_of(|_| true)
    }

    /// [`Self::worst_case_errors`] over the parameters `keep` selects, the others at 0.
    pub fn worst_case_errors_of(&self, keep: impl Fn(&Parameter) -> bool) -> Vec<f64> {
        let mut signs = worst_case_vertex(&self.scaled_position_rows(&keep)).into_iter();
        self.parameters
            .iter()
            .map(|p| {
                if keep(p) {
                    signs.next().unwrap_or(0.0) * p.tolerance
                } else {
                    0.0
                }
            })
            .collect()
    }

    /// First-order displacement `S δ` for errors `values[j]` of the parameters: `[Δω; Δp]`
    /// (rad, length unit).
    pub fn linear(&self, values: &[f64]) -> Twist {
        let x = &self.sensitivity * nalgebra::DVector::from_column_slice(values);
        Twist::new(
            Vector3::new(x[0], x[1], x[2]),
            Vector3::new(x[3], x[4], x[5]),
        )
    }

    /// The budget: every parameter's first-order effect on O at its tolerance,
    /// `|ST_j|·tol_j/(rp·Δθ̄)`, largest first (ties in parameter order).
    pub fn budget(&self) -> Vec<BudgetEntry> {
        let mut out: Vec<BudgetEntry> = self
            .parameters
            .iter()
            .enumerate()
            .map(|(j, p)| BudgetEntry {
                parameter: p.name(),
                class: p.kind.class(),
                tolerance: p.tolerance,
                effect: self.sensitivity.fixed_view::<3, 1>(3, j).norm() * p.tolerance
                    / self.scale(),
            })
            .collect();
        out.sort_by(|a, b| b.effect.total_cmp(&a.effect));
        out
    }
}

#[cfg(test)]
mod tests {
    use super::super::{model, reference_cases, unit};
    use super::*;
    use crate::accuracy::error_model::{error_index, limb_wrenches, PaperSource};
    use crate::kinematics::singularity::constraint_matrix_of;
    use crate::test_support::arb_regular_case;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    /// First-order sensitivities (`Jx⁻¹ Jq` of the twists) against central differences of the
    /// exact re-closure, every parameter, rotation and position rows.
    fn check_against_finite_differences(m: &Mechanism, pose: &Pose) {
        let tm = model(m, pose, 1e-4);
        let n = tm.parameters().len();
        let scale = (0..n)
            .map(|j| tm.sensitivity().column(j).norm())
            .fold(0.0, f64::max);
        for (j, p) in tm.parameters().iter().enumerate() {
            let h = if p.kind.class().is_length() {
                1e-5 * m.rp()
            } else {
                1e-5
            };
            let plus = tm.exact(&unit(j, n, h)).unwrap();
            let minus = tm.exact(&unit(j, n, -h)).unwrap();
            let fd_w = (plus.rotation_vector - minus.rotation_vector) / (2.0 * h);
            let fd_p = (plus.center_displacement - minus.center_displacement) / (2.0 * h);
            let s = tm.sensitivity().column(j);
            let fd = nalgebra::Vector6::new(fd_w.x, fd_w.y, fd_w.z, fd_p.x, fd_p.y, fd_p.z);
            let err = (fd - s).norm();
            assert!(
                err <= 1e-6 * s.norm() || (s.norm() < 1e-12 * scale && fd.norm() < 1e-9 * scale),
                "{}: S = {:?}, differences {:?}",
                p.name(),
                s.as_slice(),
                fd.as_slice()
            );
        }
    }

    #[test]
    fn sensitivities_match_central_differences_of_the_exact_solver() {
        for (m, pose) in reference_cases() {
            check_against_finite_differences(&m, &pose);
        }
    }

    proptest! {
        #![proptest_config(crate::test_support::proptest_config(12))]
        #[test]
        fn sensitivities_match_finite_differences_on_random_designs((m, pose) in arb_regular_case()) {
            check_against_finite_differences(&m, &pose);
        }

        /// The four paper sources, as a subset of the full model at Δθ̄, are the paper's index
        /// (closed form of `error_index`), in total and per source.
        #[test]
        fn paper_subset_reproduces_the_paper_index((m, pose) in arb_regular_case(), angle in 1e-6f64..1e-2) {
            let tm = model(&m, &pose, angle);
            let cfg = tm.configuration();
            let want = error_index(&m, cfg).unwrap();
            let subset = tm.linear_worst_case_of(|p| p.kind.paper_source().is_some());
            prop_assert!((subset - want.total).abs() <= 1e-9 * want.total, "{} vs {}", subset, want.total);
            prop_assert!((tm.paper_index() - want.total).abs() <= 1e-12 * want.total);
            for (s, source) in PaperSource::ALL.iter().enumerate() {
                let one = tm.linear_worst_case_of(|p| p.kind.paper_source() == Some(*source));
                prop_assert!((one - want.per_source[s]).abs() <= 1e-9 * want.per_source[s]);
            }
        }

        /// Only the constraint rows reach O (CONVENTIONS §4): `Q^T Δx = g`, `g_i = Σ_j k_ij δ_j` with
        /// `k_ij = F_i ∘ ξ_j`. So the full worst case is the closed form over the 8 sign patterns
        /// of g with `K_i = Σ_j |k_ij| tol_j`: an independent route to `linear_worst_case`.
        #[test]
        fn full_worst_case_equals_the_constraint_row_closed_form((m, pose) in arb_regular_case()) {
            let tm = model(&m, &pose, 1e-4);
            let cfg = tm.configuration();
            let mut k = [0.0f64; 3];
            for p in tm.parameters() {
                k[p.limb] += limb_wrenches(cfg, p.limb).constraint.reciprocal(&p.twist).abs() * p.tolerance;
            }
            let q_inv_t = constraint_matrix_of(&cfg.limbs.map(|l| l.w2)).transpose().try_inverse().unwrap();
            let mut best = 0.0f64;
            for bits in 0..8 {
                let s = Vector3::from_fn(|i, _| if bits >> i & 1 == 1 { -k[i] } else { k[i] });
                best = best.max((q_inv_t * s).norm());
            }
            let closed = best / tm.scale();
            let lin = tm.linear_worst_case();
            prop_assert!((lin - closed).abs() <= 1e-9 * closed, "{} vs {}", lin, closed);
            // The vertex of the worst case reaches it.
            let at = tm.linear(&tm.worst_case_errors()).linear.norm() / tm.scale();
            prop_assert!((at - lin).abs() <= 1e-9 * lin);
        }
    }

    #[test]
    fn budget_is_ranked_and_matches_the_columns() {
        let (m, pose) = reference_cases()[1];
        let tm = model(&m, &pose, 1e-4);
        let budget = tm.budget();
        assert_eq!(budget.len(), 69);
        assert!(budget.windows(2).all(|w| w[0].effect >= w[1].effect));
        // Each effect is that parameter's own first-order worst case.
        for b in &budget[..5] {
            let own = tm.linear_worst_case_of(|p| p.name() == b.parameter);
            assert_relative_eq!(own, b.effect, epsilon = 1e-12);
        }
        // The whole box is at least its largest entry and at most their sum.
        let lin = tm.linear_worst_case();
        assert!(lin >= budget[0].effect);
        assert!(lin <= budget.iter().map(|b| b.effect).sum::<f64>());
    }
}
