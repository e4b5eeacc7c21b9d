//! The design columns of a `chart.csv` row checked against the spec it was computed with, by
//! the design problem's own rules.

use super::*;

/// The design columns of a `chart.csv` row (`design`: columns 3–14 in order) against the spec
/// it was computed with, by the design problem's own rules ([`DesignProblem`], one home): each
/// dimension inside the search box, `l3 = l2` unless the spec optimises them apart, a
/// mechanism that exists with the platform centre at least at the spec's height, and, when the
/// status says the field keeps every margin, the least measures at least those margins.
pub(super) fn check_design(
    c: &Cells,
    spec: &Spec,
    xi: f64,
    zeta: f64,
    status: &Status,
    design: &[Option<Num>; 12],
) -> Result<(), InputError> {
    let at = Spec {
        xi_x_max: xi,
        zeta,
        zeta_range: None,
        ..spec.clone()
    };
    let problem = DesignProblem::new(at, FlowSettings::default().search, Goal::Bound);
    let v = |col: usize| value(&design[col - 3]).unwrap_or(f64::NAN);
    let mut u = vec![v(3), v(4), v(5)];
    let mut cols = vec![3, 4, 5];
    if spec.separate_l3 {
        u.push(v(6));
        cols.push(6);
    } else if v(6) != v(5) {
        return Err(c.err(
            6,
            &format!(
                "{} differs from l2_over_rp = {}, but the spec does not optimise l3 apart (separate_l3 = false)",
                shown(v(6)),
                shown(v(5))
            ),
        ));
    }
    for (&col, (&x, &[lo, hi])) in cols.iter().zip(u.iter().zip(problem.search_box())) {
        if !(lo..=hi).contains(&x) {
            return Err(c.err(
                col,
                &format!(
                    "{} is outside [{}, {}], the design search's range for this spec",
                    shown(x),
                    shown(lo),
                    shown(hi)
                ),
            ));
        }
    }
    let (mech, shortfall) = problem.decode(&u);
    // The table holds zeta to six decimals, so the height `rb tan psi + tan zeta` it gives may
    // differ from the one the design was searched at by half a unit of the sixth decimal times
    // d(tan zeta)/d(zeta) = 1/cos² zeta.
    let zeta_rounding = 0.5e-6 / zeta.cos().powi(2);
    if mech.is_none() || shortfall > zeta_rounding {
        return Err(c.err(
            4,
            &format!(
                "rb/rp = {}, psi = {} at zeta = {} is not a design of this spec (the platform centre must be at least {} rp above the base)",
                shown(u[0]),
                shown(u[1]),
                shown(zeta),
                shown(spec.min_height_ratio)
            ),
        ));
    }
    if *status == Status::Ok {
        let m = &spec.margins;
        for (col, margin, name) in [
            (12, m.det_q, "margin_det_q"),
            (13, m.det_m, "margin_det_m"),
            (14, m.limb, "margin_limb"),
        ] {
            if let Some(x) = value(&design[col - 3]).filter(|&x| x < margin) {
                return Err(c.err(
                    col,
                    &format!(
                        "{} is below the spec's {name} = {} where the status 'ok' says every margin is kept",
                        shown(x),
                        shown(margin)
                    ),
                ));
            }
        }
    }
    Ok(())
}
