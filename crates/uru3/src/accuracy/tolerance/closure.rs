//! The exact error by loop re-closure: the platform displacement for finite parameter errors
//! (Newton from the nominal configuration, then continuation), and the exact error at the
//! first-order worst-case vertex.

use super::*;
use crate::accuracy::exact::{
    exact_displacement_from, exact_displacement_slots, ExactDisplacement, ExactError,
    NewtonOptions, SlotDisplacements,
};
use crate::kinematics::ik::Configuration;
use crate::model::mechanism::Mechanism;

/// The loops could not be re-closed for a set of parameter errors, even by continuation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("the loops do not close near the nominal assembly (continuation reached {:.0} % of the errors; {last})", 100.0 * reached)]
pub struct ClosureError {
    /// Largest fraction of the errors for which the continuation still closed the loops.
    pub reached: f64,
    /// The last solver failure.
    pub last: ExactError,
}

/// Residual tolerance of the re-closure: `1e-14` times the mechanism's size (at least 1), a
/// few hundred roundoffs of the largest coordinate.
fn newton_options(mech: &Mechanism) -> NewtonOptions {
    let size = mech
        .rho_b()
        .max(mech.rho_p())
        .max(mech.l2() + mech.l3())
        .max(1.0);
    NewtonOptions {
        tolerance: 1e-14 * size,
        max_iterations: 30,
    }
}

impl ToleranceModel {
    /// The exact `|Δp|/(rp·Δθ̄)` at the first-order worst case of the parameters `keep`
    /// selects: the larger of the two opposite vertices (the first-order error is the same at
    /// both, the second-order part adds at one and subtracts at the other).
    pub fn exact_worst_case_of(
        &self,
        keep: impl Fn(&Parameter) -> bool,
    ) -> Result<f64, ClosureError> {
        let plus = self.worst_case_errors_of(keep);
        let minus: Vec<f64> = plus.iter().map(|v| -v).collect();
        let a = self.exact(&plus)?.center_displacement.norm();
        let b = self.exact(&minus)?.center_displacement.norm();
        Ok(a.max(b) / self.scale())
    }

    /// The exact platform displacement for errors `values[j]` of the parameters (rad or length
    /// unit; `values.len()` must equal the number of parameters), on the assembly branch of the
    /// nominal configuration. Newton starts from the nominal configuration; if it does not
    /// converge (large errors), the errors are grown from 0 in 8, then 64 equal steps, each
    /// solve started from the previous one (continuation). When that fails too the branch ends
    /// (a fold: the mechanism cannot be assembled with these errors near its nominal
    /// configuration), and the error says how far along the continuation got.
    pub fn exact(&self, values: &[f64]) -> Result<ExactDisplacement, ClosureError> {
        assert_eq!(
            values.len(),
            self.parameters.len(),
            "one value per parameter"
        );
        reclose(&self.mech, &self.cfg, |scale| {
            let mut slots = SlotDisplacements::default();
            for (p, v) in self.parameters.iter().zip(values) {
                slots.push(p.limb, p.kind.slot(), &p.twist, scale * v);
            }
            slots
        })
    }
}

/// Re-close the loops of `mech` about the nominal configuration `cfg` with the slot
/// displacements `slots(1.0)`: Newton from the nominal configuration; if it does not converge
/// (large errors), the displacements `slots(s)` are grown from `s = 0` to 1 in 8, then 64 equal
/// steps, each solve started from the previous one (continuation, on the nominal assembly
/// branch). When that fails too the branch ends (a fold), and the error says how far along the
/// continuation got. `slots(s)` must be the displacements of the errors scaled by `s`.
pub fn reclose(
    mech: &Mechanism,
    cfg: &Configuration,
    slots: impl Fn(f64) -> SlotDisplacements,
) -> Result<ExactDisplacement, ClosureError> {
    let opts = newton_options(mech);
    let mut result = exact_displacement_slots(cfg, &slots(1.0), &opts);
    let mut reached = 0.0f64;
    for steps in [8u32, 64] {
        if result.is_ok() {
            break;
        }
        let mut at: Option<ExactDisplacement> = None;
        for k in 1..=steps {
            let scale = f64::from(k) / f64::from(steps);
            result = exact_displacement_from(cfg, &slots(scale), at.as_ref(), &opts);
            match &result {
                Ok(d) => at = Some(*d),
                Err(_) => {
                    reached = reached.max(f64::from(k - 1) / f64::from(steps));
                    break;
                }
            }
        }
    }
    result.map_err(|last| ClosureError { reached, last })
}

#[cfg(test)]
mod tests {
    use super::super::{model, reference_cases};
    use super::*;
    use approx::assert_relative_eq;

    /// The paper sources of the full model sit where `exact::paper_error_elements` puts them:
    /// at the paper's worst-case vertex and Δθ̄ = 1e-2 (well into the nonlinear range, where the
    /// place of an element in the chain matters) both routes give the same exact error.
    #[test]
    fn paper_sources_re_close_like_the_paper_error_elements() {
        for (m, pose) in reference_cases() {
            let tm = model(&m, &pose, 1e-2);
            let paper = |p: &Parameter| p.kind.paper_source().is_some();
            let ours = tm.exact_worst_case_of(paper).unwrap();
            let values = tm.worst_case_errors_of(paper);
            let mut best = 0.0f64;
            for sign in [1.0, -1.0] {
                let mut angles = [[0.0; 3]; 4];
                for (p, v) in tm.parameters().iter().zip(&values) {
                    if let Some(s) = p.kind.paper_source() {
                        angles[s.number() - 1][p.limb] = sign * v;
                    }
                }
                let cfg = tm.configuration();
                let elements = crate::accuracy::exact::paper_error_elements(cfg, &angles);
                let d = crate::accuracy::exact::exact_displacement(
                    cfg,
                    &elements,
                    &NewtonOptions::default(),
                )
                .unwrap();
                best = best.max(d.center_displacement.norm() / tm.scale());
            }
            assert_relative_eq!(ours, best, max_relative = 1e-10);
            // And the nonlinearity is visible there: more than 0.1 % off the linear index.
            assert!((ours / tm.paper_index() - 1.0).abs() > 1e-3);
        }
    }

    /// Past the small-error range the loops may not close near the nominal assembly: at pose 2
    /// with every parameter at 1e-2 the worst-case vertex is beyond the branch's fold. That is
    /// reported by name with how far the continuation got, the rest of the analysis stands.
    #[test]
    fn loops_that_do_not_close_are_reported_with_the_fraction_reached() {
        let (m, pose) = reference_cases()[1];
        let tol = Tolerance::with_angle(1e-2);
        let tm = ToleranceModel::new(&m, &pose, &tol).unwrap();
        let err = tm.exact_worst_case_of(|_| true).unwrap_err();
        assert!(err.reached > 0.5 && err.reached < 1.0, "{err}");
        // The continuation's last good fraction does close.
        let at: Vec<f64> = tm
            .worst_case_errors()
            .iter()
            .map(|v| v * err.reached)
            .collect();
        let minus: Vec<f64> = at.iter().map(|v| -v).collect();
        assert!(tm.exact(&at).is_ok() || tm.exact(&minus).is_ok());
        let opts = MonteCarloOptions {
            samples: 50,
            distribution: Distribution::Uniform,
            seed: 1,
        };
        let r = analyse_pose(&m, &tol, &pose, &opts);
        assert_eq!(r.status, Status::Ok);
        assert!(
            r.exact_over_linear.is_none() && r.mc_max.is_some() && r.linear_worst_case.is_some()
        );
        assert!(r
            .reason
            .unwrap()
            .contains("do not close near the nominal assembly"));
    }
}
