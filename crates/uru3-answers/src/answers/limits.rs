//! The hardware part of the design verdict in words, one home for the terminal
//! summary, `summary.json`'s `verdict`, `design.toml`'s header and the report: what a delivered
//! field misses (margins, joint ranges, clearance, with where), and which joint limit binds the
//! reach. Angles in radians, lengths in units of rp.

use uru3::design::flow::{BindingLimit, JointRangeReach};
use uru3::design::verdict::{MarginMiss, Request};
use uru3::eval::hardware::{AtPose, HardwareSummary};
use uru3::model::hardware::Hardware;

/// What a delivered field at the requested inclination misses: the margins (with the least
/// determinants), a joint range, the clearance (with the bodies, the distance and the pose).
pub fn missed_limits(m: &MarginMiss, req: &Request) -> String {
    let fmt = |v: Option<f64>| v.map_or_else(|| "none".into(), |c| format!("{c:.3}"));
    let mut missed = Vec::new();
    let hardware = m.hardware.as_ref();
    let joints = m.joints_in_range == Some(false);
    let clearance = hardware.is_some_and(|h| h.broken[2] > 0);
    let below = |v: Option<f64>, margin: f64| v.is_none_or(|v| v < margin);
    if let Some(e) = &m.counter_example {
        missed.push(format!(
            "a margin between the grid's samples ({})",
            super::certify::counter_example_text(e)
        ));
    } else if below(m.min_abs_det_q, req.margins.det_q)
        || below(m.min_abs_det_m, req.margins.det_m)
        || (!joints && !clearance)
    {
        missed.push(format!(
            "a margin (min |det Q| {}, min |det M| {})",
            fmt(m.min_abs_det_q),
            fmt(m.min_abs_det_m)
        ));
    }
    if joints {
        // Both kinds, with their limits: either may be the one broken.
        let value = |a: Option<AtPose>| a.map(|a| a.value);
        let limit = |v: Option<f64>| v.map_or("none".into(), |b| format!("{b:.3}"));
        let hw = &req.hardware;
        missed.push(format!(
            "a joint range (largest U-joint bend {} rad, limit {}; elbow {}..{} rad, range [{}, {}])",
            fmt(hardware.and_then(|h| value(h.max_bend))),
            limit(hw.u_joint_max_bend),
            fmt(hardware.and_then(|h| value(h.min_elbow))),
            fmt(hardware.and_then(|h| value(h.max_elbow))),
            limit(hw.elbow_min),
            limit(hw.elbow_max),
        ));
    }
    if let (true, Some(h)) = (clearance, hardware) {
        missed.push(clearance_text(h, &req.hardware));
    }
    missed.join(" and ")
}

/// What a delivered field breaks of the hardware (`None` when it holds every limit): the
/// clearance ([`clearance_text`]) if it breaks that, else a joint range.
pub fn broken_hardware(h: &HardwareSummary, hw: &Hardware) -> Option<String> {
    (!h.holds()).then(|| {
        if h.broken[2] > 0 {
            clearance_text(h, hw)
        } else {
            "a joint range".to_string()
        }
    })
}

/// The clearance a field breaks: at how many poses, the least distance, its bodies and pose,
/// and where it was checked.
pub fn clearance_text(h: &HardwareSummary, hw: &Hardware) -> String {
    let least = h.least_clearance.map_or(String::new(), |(c, p)| {
        format!(
            ": least {:.4} between {} and {} at xi_z = {:.3}, xi_x = {:.3}, phi = {:.3} rad",
            c.distance, c.a, c.b, p.xi_z, p.xi_x, p.phi
        )
    });
    // Said where it is claimed: the search and the field keep the clearance on their own
    // grids, so a break lies between their samples.
    format!(
        "the clearance {} at {} of {} poses{least} (checked pose by pose on the finest grid; the search and the field keep it on their own grids)",
        hw.min_clearance.unwrap_or(0.0),
        h.broken[2],
        h.poses
    )
}

/// Which joint limit binds the reach, with the reaches that show it.
pub fn joint_ranges_text(j: &JointRangeReach, hw: &Hardware) -> String {
    let d = &j.design;
    // The clearance stays a constraint of these searches and reaches.
    let kept = if hw.min_clearance.is_some() {
        " (the clearance kept)"
    } else {
        ""
    };
    let search = format!(
        "a search of {} evaluations without the joint ranges{kept} reaches {:.2} rad",
        j.budget, j.without_ranges
    );
    let own = format!(
        "the delivered design reaches {:.2} rad with every range{}{}, {:.2} rad with none{}",
        d.with_ranges,
        d.bend_only.map_or(String::new(), |r| format!(
            ", {r:.2} rad with the bend limit alone"
        )),
        d.elbow_only.map_or(String::new(), |r| format!(
            ", {r:.2} rad with the elbow range alone"
        )),
        d.without_ranges,
        d.without_clearance.map_or(String::new(), |r| format!(
            ", {r:.2} rad with every range and no clearance"
        )),
    );
    let limit = |v: Option<f64>| v.map_or("none".into(), |x| format!("{x:.4}"));
    match j.binding() {
        BindingLimit::None => {
            format!("; without the joint ranges the reach is no larger ({search}; {own})")
        }
        BindingLimit::UJointBend => format!(
            "; the binding limit is the U-joints' bend (u_joint_max_bend = {} rad): {search}, and {own}",
            limit(hw.u_joint_max_bend)
        ),
        BindingLimit::ElbowRange => format!(
            "; the binding limit is the elbow range ([{}, {}] rad): {search}, and {own}",
            limit(hw.elbow_min),
            limit(hw.elbow_max)
        ),
        BindingLimit::Both => {
            format!("; the bend and elbow limits bind together: {search}, and {own}")
        }
    }
}
