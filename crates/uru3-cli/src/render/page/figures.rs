//! The report's figures, each a section with its SVG (drawn by [`super::super::charts`] and
//! [`super::super::mechanism`]) and its caption: the mechanism, the singularity measures, the
//! hardware clearances, the redundant angle, the error index and its sources, the bounds per
//! ring, the torsion rate and the singularity walls.

use super::*;

/// A figure's section: `title`, the figure's `body` (SVG of ours), its `caption`, then `after`
/// (e.g. a table).
pub(super) fn figure(
    id: &str,
    title: &str,
    body: &str,
    caption: Markup,
    after: Option<Markup>,
) -> Markup {
    html! {
        section id=(id) {
            "\n"
            h2 { (title) }
            "\n"
            figure {
                "\n"
                div class="row" { (PreEscaped(body)) }
                "\n"
                figcaption { (caption) }
                "\n"
            }
            "\n"
            @if let Some(after) = after { (after) }
        }
        "\n"
    }
}

// ---------------------------------------------------------------------------------------------
// Fig. 10: the mechanism in 3-D

pub(super) fn figure_mechanism(d: &Designed) -> Result<Markup> {
    let m = &d.mechanism;
    let svg = draw_mechanism(d)?;
    let caption = html! {
        "The delivered design (r" sub { "p" } " = " (num(m.rp(), 3)) ") in the base frame B, at \
         the field's home pose and at its most inclined pose (ξx = ξx_max, in the direction ξz of \
         the largest error index), both on one scale. Axes: X and Y of B horizontal, Z vertical \
         (the short triad at the base centre); base triangle through the U1 centres, platform \
         triangle through the U2 centres, each limb drawn U1–J3–U2 with its joint centres, and \
         the three constraint forces through O along w2 (thin lines, length ±"
        (num(FORCE_LENGTH, 2)) " r" sub { "p" } "). Cf. the paper's Fig. 10."
    };
    Ok(figure(
        "fig10",
        "Fig. 10 — the mechanism",
        &svg,
        caption,
        None,
    ))
}

// ---------------------------------------------------------------------------------------------
// Fig. 12: det Q and det M

pub(super) fn extremum_mark(
    e: Option<uru3::eval::workspace::Extremum>,
    prefix: &str,
    digits: usize,
) -> Vec<Mark> {
    e.map(|e| Mark {
        xi_z: e.xi_z,
        xi_x: e.xi_x,
        label: format!("{prefix}{}", num(e.value, digits)),
    })
    .into_iter()
    .collect()
}

pub(super) fn figure_singularity(d: &Designed, spec: &Spec) -> Result<Markup> {
    let q = Grid::from_design(d, |_, _, _, p| p.det_q);
    let m = Grid::from_design(d, |_, _, _, p| p.det_m);
    let ev = &d.evaluation;
    let size = (550, 380);
    let svg_q = heat_map(&HeatMap {
        marks: extremum_mark(ev.min_abs_det_q, "min |det Q| ", 3),
        ..HeatMap::new(
            "det Q (constraint)",
            &q,
            Scale::diverging(q.finite()),
            "det Q",
            size,
        )
    })?;
    let svg_m = heat_map(&HeatMap {
        marks: extremum_mark(ev.min_abs_det_m, "min |det M| ", 3),
        ..HeatMap::new(
            "det M (actuation)",
            &m,
            Scale::diverging(m.finite()),
            "det M",
            size,
        )
    })?;
    let place = |e: Option<uru3::eval::workspace::Extremum>| {
        e.map_or("—".to_string(), |e| {
            format!(
                "{} at ξx = {}, ξz = {}",
                num(e.value, 4),
                num(e.xi_x, 3),
                num(e.xi_z, 3)
            )
        })
    };
    let caption = html! {
        "Distances to the constraint singularity (det Q) and the actuation singularity (det M) \
         over the workspace, on a diverging scale around 0 (blue negative, red positive). Working \
         mode: det Q " (sign_text(d.mode.signs.det_q)) ", det M " (sign_text(d.mode.signs.det_m))
        ". Margin |det Q| ≥ " b { (num(spec.margins.det_q, 3)) } ": reached min |det Q| = "
        (place(ev.min_abs_det_q))
        @if ev.det_q_changes_sign { " — " b { "det Q changes sign" } }
        "; margin |det M| ≥ " b { (num(spec.margins.det_m, 3)) } ": reached min |det M| = "
        (place(ev.min_abs_det_m))
        @if ev.det_m_changes_sign { " — " b { "det M changes sign" } }
        " (crosses). " (irregular_caption(d)) " Cf. the paper's Fig. 12."
    };
    Ok(figure(
        "fig12",
        "Fig. 12 — singularity measures det Q and det M",
        &(svg_q + &svg_m),
        caption,
        None,
    ))
}

// ---------------------------------------------------------------------------------------------
// Hardware: the ranges the joints use and the least clearance over the workspace

pub(super) fn figure_hardware(d: &Designed, h: &HardwareSummary, spec: &Spec) -> Result<Markup> {
    let hw = &spec.hardware;
    let res = d.evaluation.resolution;
    let limit = |v: Option<f64>| v.map_or("not checked".to_string(), |x| num(x, 4));
    let at = |a: Option<AtPose>| {
        a.map_or("—".to_string(), |a| {
            format!(
                "{} rad at ξz = {}, ξx = {}, φ = {}",
                num(a.value, 4),
                num(a.pose.xi_z, 3),
                num(a.pose.xi_x, 3),
                num(a.pose.phi, 3)
            )
        })
    };
    let fine = d.evaluation.finest_resolution();
    let ranges = html! {
        "On the " (fine.n_x) " × " (fine.n_z) " grid of the evaluation (" (h.checked) " of "
        (h.poses) " poses assemble): largest U-joint bend " (at(h.max_bend)) " (limit "
        (limit(hw.u_joint_max_bend)) "); elbow from " (at(h.min_elbow)) " to " (at(h.max_elbow))
        " (range [" (limit(hw.elbow_min)) ", " (limit(hw.elbow_max)) "]). "
        @if h.holds() { "Every hardware limit is held." } @else {
            b { "Poses breaking a limit: bend " (h.broken[0]) ", elbow " (h.broken[1])
                ", clearance " (h.broken[2]) "." }
        }
    };
    // The map only when a clearance is asked for (its distances are computed then).
    let Some(min) = hw.min_clearance else {
        return Ok(html! {
            section id="hardware" { "\n" h2 { "Hardware" } "\n" p { (ranges) } "\n" }
            "\n"
        });
    };
    let map = clearance_grid(&d.mechanism, hw, &d.field, d.evaluation.xi_x_max, res);
    let g = Grid {
        n_x: res.n_x,
        n_z: res.n_z,
        x_max: d.evaluation.xi_x_max,
        values: map.iter().map(|c| c.map(|c| c.distance)).collect(),
    };
    let marks = h
        .least_clearance
        .map(|(c, p)| Mark {
            xi_z: p.xi_z,
            xi_x: p.xi_x,
            label: format!("least {}", num(c.distance, 3)),
        })
        .into_iter()
        .collect();
    let svg = heat_map(&HeatMap {
        marks,
        zero: Some(RED),
        ..HeatMap::new(
            "least clearance between unjoined bodies",
            &g,
            Scale::sequential(g.finite()),
            "clearance",
            (900, 420),
        )
    })?;
    let caption = html! {
        "The least distance between any two bodies not joined by a joint (links as capsules of          radius " (limit(hw.link_radius)) ", joint housings " (limit(hw.joint_radius))
        ", base and platform as discs) at each pose of the delivered field, on the "
        (res.n_x) " × " (res.n_z) " grid; red where bodies touch or overlap. Required "
        b { (num(min, 4)) } ". "
        @if let Some((c, p)) = h.least_clearance {
            "Least " b { (num(c.distance, 4)) } " between " (c.a.to_string()) " and "
            (c.b.to_string()) " at ξz = " (num(p.xi_z, 3)) ", ξx = " (num(p.xi_x, 3))
            ", φ = " (num(p.phi, 3)) " (cross; on the finer grid). "
        }
        (ranges)
    };
    Ok(figure(
        "hardware",
        "Hardware — joint ranges and least clearance",
        &svg,
        caption,
        None,
    ))
}

// ---------------------------------------------------------------------------------------------
// Fig. 13: the redundant angle and the torsion

pub(super) fn figure_redundant_angle(d: &Designed) -> Result<Markup> {
    // The field's own values on the regular samples (it is defined everywhere, but irregular
    // samples are shown as such on every map).
    let phi = Grid::from_design(d, |_, _, phi, _| phi);
    let sigma = Grid::from_design(d, |_, z, phi, _| z + phi);
    let size = (550, 380);
    let svg_phi = heat_map(&HeatMap::new(
        "redundant angle φ (rad)",
        &phi,
        Scale::sequential(phi.finite()),
        "φ (rad)",
        size,
    ))?;
    let svg_sigma = heat_map(&HeatMap::new(
        "torsion σ = ξz + φ (rad)",
        &sigma,
        Scale::sequential(sigma.finite()),
        "σ (rad)",
        size,
    ))?;
    let at0 = d.field.torsion(0.0, 0.0);
    let caption = html! {
        "The fitted " (d.field.kind().as_str()) " field: the redundant angle φ(ξx, ξz) and the \
         torsion σ = ξz + φ over the workspace (values not wrapped). Torsion at the vertical: \
         σ(0, 0) = " (angle(at0)) ". " (irregular_caption(d)) " Cf. the paper's Fig. 13."
    };
    Ok(figure(
        "fig13",
        "Fig. 13 — redundant angle φ and torsion σ",
        &(svg_phi + &svg_sigma),
        caption,
        None,
    ))
}

// ---------------------------------------------------------------------------------------------
// Fig. 14: the error index

pub(super) fn figure_error_index(d: &Designed) -> Result<Markup> {
    let g = Grid::from_design(d, |_, _, _, p| p.index);
    let ev = &d.evaluation;
    let marks = extremum_mark(ev.max_error_index, "max ", 2);
    let svg = heat_map(&HeatMap {
        marks,
        ..HeatMap::new(
            "ΔEmax / (rp·Δθ̄)",
            &g,
            Scale::sequential(g.finite()),
            "index",
            (900, 420),
        )
    })?;
    let caption = html! {
        "The normalised uncompensatable error index ΔE" sub { "max" } "/(r" sub { "p" }
        "·Δθ̄) over the workspace. "
        @match ev.max_error_index {
            Some(e) => {
                "Refined maximum " b { (num(e.value, 3)) } " at ξx = " (num(e.xi_x, 4))
                ", ξz = " (num(e.xi_z, 4)) " (cross; " (ev.refinement_levels)
                " refinement level(s), last relative change "
                (opt_num(ev.refinement_change, 5, "—")) ")"
            }
            None => "No refined maximum: some samples are not regular",
        }
        "; largest grid value " (opt_num(ev.grid_max_error_index, 3, "—"))
        ". The paper's optimum for ξx_max = 1.3 rad, ζ = 0 is " (PAPER_MAX_ERROR_INDEX) ". "
        (irregular_caption(d)) " Cf. the paper's Fig. 14."
    };
    Ok(figure(
        "fig14",
        "Fig. 14 — error index over the workspace",
        &svg,
        caption,
        None,
    ))
}

// ---------------------------------------------------------------------------------------------
// Error sources

pub(super) fn figure_sources(d: &Designed) -> Result<Markup> {
    let total = Grid::from_design(d, |_, _, _, p| p.index);
    let grids: Vec<Grid> = (0..4)
        .map(|k| Grid::from_design(d, move |_, _, _, p| p.per_source[k]))
        .collect();
    // Maxima over xi_z per ring, as lines.
    let rows_total = total.row_max();
    let rows: Vec<Vec<(f64, Option<f64>)>> = grids.iter().map(Grid::row_max).collect();
    let x_max = if total.x_max > 0.0 { total.x_max } else { 1e-6 };
    let lines_svg = ring_maxima_chart(&rows_total, &rows, x_max)?;
    // Four small maps on one common scale, so the shares compare.
    let scale = Scale::sequential(grids.iter().flat_map(|g| g.finite()));
    let mut maps = String::new();
    for (k, g) in grids.iter().enumerate() {
        let title = format!("source {}", SOURCE_NAMES[k]);
        maps.push_str(&heat_map(&HeatMap::new(
            &title,
            g,
            scale,
            "index",
            (550, 300),
        ))?);
    }
    // Table of maxima.
    let total_max = total.argmax().map(|t| t.0);
    let table = html! {
        table {
            tr {
                th { "error source" } th { "max over workspace" } th { "at ξx" } th { "at ξz" }
                th { "ratio to Max(ΔEmax)" }
            }
            "\n"
            @for (k, g) in grids.iter().enumerate() {
                tr {
                    th { (SOURCE_NAMES[k]) }
                    @match g.argmax() {
                        Some((v, x, z)) => {
                            @let ratio = total_max.filter(|t| *t > 0.0).map(|t| v / t);
                            td { (num(v, 3)) } td { (num(x, 3)) } td { (num(z, 3)) }
                            td { (opt_num(ratio, 3, "—")) }
                        }
                        None => { td { "—" } td { "—" } td { "—" } td { "—" } }
                    }
                }
                "\n"
            }
            tr {
                th { "all sources together" }
                td { (opt_num(total_max, 3, "—")) }
                td { (opt_num(total.argmax().map(|t| t.1), 3, "—")) }
                td { (opt_num(total.argmax().map(|t| t.2), 3, "—")) }
                td { "1" }
            }
        }
        "\n"
    };
    let caption = html! {
        "Each error source alone (only its three virtual-joint errors, one per limb, each |Δθ| ≤ \
         Δθ̄, the other sources absent): its normalised worst-case error of O. Left: the largest \
         value over ξz on every ring; right: the four sources on one common scale. Maxima over \
         the grid in the table (the sources' worst cases do not add: the combined index is the \
         worst case of their sum). " (irregular_caption(d))
    };
    let body = format!("{lines_svg}{maps}");
    Ok(figure(
        "sources",
        "Each error source's share",
        &body,
        caption,
        Some(table),
    ))
}

// ---------------------------------------------------------------------------------------------
// Bounds per ring

pub(super) fn figure_bounds(d: &Designed) -> Result<Markup> {
    let rings = &d.bounds.rings;
    let field = Grid::from_design(d, |_, _, _, p| p.index).row_max();
    let svg = bounds_chart(rings, &field, d.xi_x_max)?;
    let infinite: usize = rings
        .iter()
        .map(|r| r.pointwise.is_none() as usize + r.continuity.is_none() as usize)
        .sum();
    let caption = html! {
        "Per ring ξx = const: the pointwise bound (best index over the torsion alone, worst \
         direction), the continuity bound (least level whose sublevel set holds a zero-net-turn \
         loop) and the fitted field's largest index on the workspace grid's rings. Workspace \
         bounds: pointwise " (opt_num(d.bounds.pointwise, 3, "∞")) ", continuity "
        (opt_num(d.bounds.continuity, 3, "∞")) ". " (rings.len()) " ring(s) evaluated"
        @if d.bounds.stopped_early {
            ", the evaluation stopped early (outer rings already exceeded the cut-off)"
        }
        @if infinite > 0 {
            "; " (infinite) " infinite ring bound(s) are marked by triangles at the top edge"
        }
        "."
    };
    Ok(figure("bounds", "Bounds per ring", &svg, caption, None))
}

// ---------------------------------------------------------------------------------------------
// The price of smoothness

pub(super) fn figure_rate(d: &Designed, spec: &Spec) -> Result<Markup> {
    let svg = rate_chart(&d.rate_curve, spec.max_torsion_rate)?;
    let caption = html! {
        "The price of smoothness: the least Max(ΔE" sub { "max" } ")/(r" sub { "p" } "·Δθ̄) any \
         continuous field can reach when its torsion may change by at most the given rate, for \
         the delivered design and working mode (surface bound on the 14 × 72 × 144 grid, exact \
         margins). The spec's limit is " (num(spec.max_torsion_rate, 2)) " rad/rad; the \
         delivered field's largest rate is " (num(d.field_rate, 2)) " rad/rad."
    };
    Ok(figure(
        "rate",
        "Surface bound against the rate limit",
        &svg,
        caption,
        None,
    ))
}

// ---------------------------------------------------------------------------------------------
// Singularity walls over the requested workspace

pub(super) fn figure_walls(outcome: &DesignOutcome, d: &Designed, spec: &Spec) -> Result<Markup> {
    let map = wall_map(
        &d.mechanism,
        spec.xi_x_max.max(1e-6),
        WallResolution::default(),
        &spec.margins,
        d.mode.signs,
    );
    let res = map.resolution;
    let no_loop = &map.no_loop;
    let grid = Grid {
        n_x: res.n_rings,
        n_z: res.n_z,
        x_max: map.xi_x_max,
        values: map.admissible.iter().map(|v| Some(*v)).collect(),
    };
    let walls = map.walls();
    let mut lines = vec![HLine {
        xi_x: outcome.largest_feasible_xi_x_max,
        label: format!(
            "largest feasible ξx_max = {}",
            num(outcome.largest_feasible_xi_x_max, 3)
        ),
    }];
    if (d.xi_x_max - outcome.largest_feasible_xi_x_max).abs() > 1e-9 {
        lines.push(HLine {
            xi_x: d.xi_x_max,
            label: format!("design ξx_max = {}", num(d.xi_x_max, 3)),
        });
    }
    let svg = heat_map(&HeatMap {
        lines,
        zero: Some(BLACK),
        flags: no_loop.clone(),
        ..HeatMap::new(
            "admissible fraction of torsions σ",
            &grid,
            Scale::Sequential(0.0, grid.finite().fold(0.0, f64::max).max(1e-3)),
            "fraction",
            (900, 420),
        )
    })?;
    let no_loop_text = no_loop
        .iter()
        .map(|x| num(*x, 3))
        .collect::<Vec<_>>()
        .join(", ");
    let caption = html! {
        "Singularity walls of the delivered design over the " b { "requested" }
        " workspace 0 ≤ ξx ≤ " (angle(spec.xi_x_max)) ": at each ring ξx and direction ξz, the \
         fraction of the " (res.n_s) " torsions σ at which the pose is reachable and keeps the \
         margins (|det Q| ≥ " (num(spec.margins.det_q, 3)) ", |det M| ≥ "
        (num(spec.margins.det_m, 3)) ", limb measure ≥ " (num(spec.margins.limb, 3))
        ") with the working mode's signs; 0 (black) is a wall that no field can cross. " (walls)
        " of " (res.n_rings * res.n_z) " cells are walls. A continuous field also needs, on \
         every ring, a zero-net-turn loop of admissible torsions around ξz: "
        @if no_loop.is_empty() { "every ring has one on this grid" } @else {
            "the rings marked by red dots at the right edge have none (ξx = " (no_loop_text) ")"
        }
        ". Grid: " (res.n_rings) " rings × " (res.n_z) " directions × " (res.n_s) " torsions."
    };
    Ok(figure(
        "walls",
        "Singularity walls over the requested workspace",
        &svg,
        caption,
        None,
    ))
}

// ---------------------------------------------------------------------------------------------
// The certificate over the continuous workspace

/// The certificate's boxes over the tilt rectangle: at each point of a 31 × 144 grid the
/// width (`xi_x`, rad, log scale) of the box that holds it, so that the map shows where the
/// proof needed small boxes; points of boxes not proved are blank, counter-examples marked.
pub(super) fn figure_certificate(d: &Designed, c: &Certificate) -> Result<Markup> {
    let (n_x, n_z) = (31, 144);
    let x_max = d.xi_x_max;
    let mut values: Vec<Option<f64>> = vec![None; n_x * n_z];
    for (b, s) in c.boxes.iter().zip(&c.status) {
        if *s != BoxStatus::Proved {
            continue;
        }
        let i0 = (b.xi_x[0] / x_max * (n_x - 1) as f64).ceil().max(0.0) as usize;
        let i1 = ((b.xi_x[1] / x_max * (n_x - 1) as f64).floor() as usize).min(n_x - 1);
        let tau = std::f64::consts::TAU;
        let j0 = (b.xi_z[0] / tau * n_z as f64).ceil().max(0.0) as usize;
        let j1 = ((b.xi_z[1] / tau * n_z as f64).floor() as usize).min(n_z - 1);
        let width = (b.xi_x[1] - b.xi_x[0]).log10();
        for i in i0..=i1 {
            for j in j0..=j1 {
                values[i * n_z + j] = Some(width);
            }
        }
    }
    let grid = Grid {
        n_x,
        n_z,
        x_max,
        values,
    };
    let marks = c
        .counter_examples
        .iter()
        .map(|e| Mark {
            xi_z: e.xi_z,
            xi_x: e.xi_x,
            label: "counter-example".to_string(),
        })
        .collect();
    let svg = heat_map(&HeatMap {
        marks,
        ..HeatMap::new(
            "boxes of the proof: log10 of their ξx width",
            &grid,
            Scale::sequential(grid.finite()),
            "log10 width",
            (900, 420),
        )
    })?;
    let caption = html! {
        (certificate_text(c)) ". Boxes: " (c.counts[0]) " proved, " (c.counts[1]) " broken, "
        (c.counts[2]) " undecided; " (c.evaluated) " evaluated. \
        Each box of the tilt rectangle is proved by interval arithmetic (outward rounding; \
        mean-value and second-order Taylor forms): the darker, the smaller the boxes the proof \
        needed there; blank where a box is not proved."
        @for n in not_covered(&d.mechanism) { " Not covered: " (n) "." }
    };
    Ok(figure(
        "certificate",
        "Certificate — the margins and the index over the continuous workspace",
        &svg,
        caption,
        None,
    ))
}
