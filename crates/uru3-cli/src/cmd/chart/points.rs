//! The work of one point of a sweep: the optimum design of a chart point, or the largest
//! feasible inclination of a reach or margin point, as the typed row of its table.

use super::*;

/// One chart point: the optimum design of `uru3 design` for it alone (same flow and seed,
/// without the `zeta` search), or the largest feasible inclination when it cannot be met.
pub(super) fn chart_row(spec: &Spec, xi: f64, zeta: f64) -> ChartRow {
    let s = Spec {
        xi_x_max: xi,
        zeta,
        zeta_range: None,
        ..spec.clone()
    };
    let settings = FlowSettings {
        search_zeta: false,
        deliver_when_unmet: false,
        // A chart point is decided on the grid, as the paper's charts are; `uru3 design`
        // certifies a point's design.
        certify: None,
        ..FlowSettings::default()
    };
    let t = Instant::now();
    let outcome = flow::run(&s, &settings, &Silent);
    let seconds = t.elapsed().as_secs_f64();
    let empty = ChartRow {
        xi_x_max: Key::new(xi),
        zeta: Key::new(zeta),
        status: Status::NoField,
        rb_over_rp: None,
        psi: None,
        l2_over_rp: None,
        l3_over_rp: None,
        max_error_index: None,
        lower_bound: None,
        continuity_bound: None,
        surface_bound: None,
        field_max_torsion_rate: None,
        min_abs_det_q: None,
        min_abs_det_m: None,
        min_limb_measure: None,
        largest_feasible_xi_x_max: Num::new(0.0),
        elbow: None,
        seed: spec.seed,
        budget: spec.budget as u64,
        seconds: Num::seconds(seconds),
    };
    match outcome {
        Ok(o) => match o.design.as_ref() {
            Some(d) => {
                let m = &d.mechanism;
                let e = &d.evaluation;
                ChartRow {
                    status: if o.spec_met {
                        Status::Ok
                    } else {
                        Status::Misses
                    },
                    rb_over_rp: Some(Num::new(m.rb() / m.rp())),
                    psi: Some(Num::new(m.psi())),
                    l2_over_rp: Some(Num::new(m.l2() / m.rp())),
                    l3_over_rp: Some(Num::new(m.l3() / m.rp())),
                    max_error_index: e.max_error_index.map(|x| Num::new(x.value)),
                    lower_bound: d.bounds.pointwise.map(Num::new),
                    continuity_bound: d.bounds.continuity.map(Num::new),
                    surface_bound: d.bounds.surface.map(Num::new),
                    field_max_torsion_rate: Some(Num::new(d.field_rate)),
                    min_abs_det_q: e.min_abs_det_q.map(|x| Num::new(x.value)),
                    min_abs_det_m: e.min_abs_det_m.map(|x| Num::new(x.value)),
                    min_limb_measure: e.min_limb_measure.map(Num::new),
                    largest_feasible_xi_x_max: Num::new(xi),
                    elbow: Some(Elbows(m.elbows().map(|x| x.sign() > 0.0))),
                    ..empty
                }
            }
            None => ChartRow {
                largest_feasible_xi_x_max: Num::new(o.largest_feasible_xi_x_max),
                ..empty
            },
        },
        Err(e) => ChartRow {
            status: Status::no_design(e),
            ..empty
        },
    }
}

/// The reach chart's point: how far a continuous field reaches at this `zeta`, and the optimum
/// design there.
pub(super) fn reach_row(spec: &Spec, zeta: f64) -> ReachRow {
    let t = Instant::now();
    let s = Spec {
        xi_x_max: REACH_LIMIT,
        zeta,
        zeta_range: None,
        ..spec.clone()
    };
    let settings = FlowSettings {
        search_zeta: false,
        ..FlowSettings::default()
    };
    let o = flow::run(&s, &settings, &Silent);
    let seconds = t.elapsed().as_secs_f64();
    let (largest, d) = match &o {
        Ok(o) => (o.largest_feasible_xi_x_max, o.design.as_ref()),
        Err(_) => (0.0, None),
    };
    ReachRow {
        zeta: Key::new(zeta),
        largest_feasible_xi_x_max: Num::new(largest),
        // Only a field that keeps every margin gives a number.
        max_error_index: d
            .filter(|d| d.evaluation.margins_met)
            .and_then(|d| d.evaluation.max_error_index.map(|x| Num::new(x.value))),
        lower_bound: d.and_then(|d| d.bounds.pointwise).map(Num::new),
        continuity_bound: d.and_then(|d| d.bounds.continuity).map(Num::new),
        surface_bound: d.and_then(|d| d.bounds.surface).map(Num::new),
        seed: spec.seed,
        budget: spec.budget as u64,
        seconds: Num::seconds(seconds),
    }
}

/// The margin chart's point: with every margin (`|det Q|`, `|det M|`, limb measures) set to
/// `margin`, the largest inclination up to [`REACH_LIMIT`] that some design admits a continuous
/// singularity-free field for, at the spec's `zeta` and with `zeta` free in the design flow's
/// range, each found by a reach search (the flow's search grid, solver, seed and budget, margins
/// × [`MARGIN_SAFETY`] as the flow searches them) and confirmed on the flow's fine grid.
pub(super) fn margin_row(spec: &Spec, margin: f64) -> MarginRow {
    let t = Instant::now();
    let flow = FlowSettings::default();
    let safe = margin * MARGIN_SAFETY;
    let fixed = Spec {
        xi_x_max: REACH_LIMIT,
        zeta_range: None,
        margins: Margins {
            det_q: safe,
            det_m: safe,
            limb: safe,
        },
        ..spec.clone()
    };
    let free = Spec {
        zeta_range: Some(flow.zeta_range),
        ..fixed.clone()
    };
    let solver = SolverSettings::for_spec(flow.population, flow.local_budget, spec);
    let a = search_reach(&fixed, flow.search, &flow.fine, &solver, &Silent);
    let b = search_reach(&free, flow.search, &flow.fine, &solver, &Silent);
    // The fixed-zeta design belongs to the free family when its zeta lies in the range, so the
    // free column is the better of the two designs (a heuristic search need not find it again).
    let (lo, hi) = flow.zeta_range;
    let witness = a.reach.filter(|_| (lo..=hi).contains(&spec.zeta));
    let (free_reach, best_zeta) = match (witness, b.reach) {
        (Some(ra), rb) if rb.is_none_or(|rb| ra > rb) => (Some(ra), Some(spec.zeta)),
        (_, rb) => (rb, b.mechanism.map(|m| m.zeta())),
    };
    let seconds = t.elapsed().as_secs_f64();
    let MarginSettings {
        zeta,
        max_torsion_rate,
        seed,
        budget,
    } = MarginRow::expected(spec);
    MarginRow {
        margin: Key::new(margin),
        largest_xi_x_max_fixed_zeta: a.reach.map(Num::new),
        largest_xi_x_max_free_zeta: free_reach.map(Num::new),
        best_zeta: best_zeta.map(Num::new),
        zeta,
        max_torsion_rate,
        seed,
        budget,
        seconds: Num::seconds(seconds),
    }
}
