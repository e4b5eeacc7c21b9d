//! The two lower bounds of SPEC §5 on what any redundant-angle field can reach.
//!
//! On every ring `xi_x = const` the cost `c(xi_z, sigma)` is the normalised index where the
//! margins and the working mode's signs hold and `+∞` elsewhere, sampled on a torus grid
//! (`n_z` tilt directions × `n_s` torsions, both periodic).
//!
//! - **Pointwise bound**: `max_{xi_z} min_{sigma} c` on every ring (the minimum over `sigma`
//!   refined off the grid by golden section), then the maximum over rings. No field, continuous
//!   or not, can do better at those samples.
//! - **Continuity bound**: a field continuous on the whole workspace has constant torsion at the
//!   vertical, so on every ring its torsion is a closed loop around `xi_z` with zero net turn,
//!   homology class (1, 0) on the torus. The least level whose sublevel set holds such a loop
//!   ([`crate::torus::min_level_with_cycle`]) bounds every continuous field on that ring; the
//!   maximum over rings bounds it on the workspace. Infinite (`None`) where no continuous
//!   singularity-free field exists at all.
//!
//! Both are computed on grids: their accuracy is that of the grid (refine it to check).

use crate::kernel::KernelDesign;
use crate::mechanism::Elbow;
use crate::mechanism::Mechanism;
use crate::pose::TiltTorsion;
use crate::torus::{min_level_with_cycle, TorusGrid};
use crate::workspace::{
    evaluate_rotation, evaluate_rotation_classes_with, ClassValues, Margins, PointValue, Signs,
    ELBOW_CLASSES,
};
use std::f64::consts::TAU;

/// Grid of the bounds: rings in `xi_x` (both ends included) × tilt directions × torsions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct BoundResolution {
    /// Rings `xi_x = xi_x_max · i/(n_rings − 1)`, `i = 0..n_rings` (≥ 2).
    pub n_rings: usize,
    /// Tilt directions per ring over `[0, 2π)`.
    pub n_z: usize,
    /// Torsions per direction over `[0, 2π)`.
    pub n_s: usize,
}

impl Default for BoundResolution {
    fn default() -> Self {
        Self {
            n_rings: 14,
            n_z: 72,
            n_s: 144,
        }
    }
}

/// The cost torus of one ring: `c(j, s)` at `xi_z = 2πj/n_z`, `sigma = 2πs/n_s`.
pub fn ring_torus(
    mech: &Mechanism,
    xi_x: f64,
    n_z: usize,
    n_s: usize,
    margins: &Margins,
    signs: Signs,
) -> TorusGrid {
    TorusGrid::from_fn(n_z, n_s, |j, s| {
        let tt = TiltTorsion {
            azimuth: TAU * j as f64 / n_z as f64,
            tilt: xi_x,
            torsion: TAU * s as f64 / n_s as f64,
        };
        match evaluate_rotation(mech, &tt.rotation()) {
            PointValue::Ok(d) if d.admissible(margins, signs) => d.index,
            _ => f64::INFINITY,
        }
    })
}

/// The pointwise bound of one ring with each direction's least admissible index refined off
/// the torsion grid: golden-section search on the two cells around the grid's best torsion, so
/// that the bound does not sit above a field that passes between grid torsions. `None` if some
/// direction has no admissible torsion.
fn refined_pointwise(
    mech: &Mechanism,
    xi_x: f64,
    t: &TorusGrid,
    margins: &Margins,
    signs: Signs,
) -> Option<f64> {
    let h = TAU / t.n_s as f64;
    let cost = |z: f64, sigma: f64| {
        let tt = TiltTorsion {
            azimuth: z,
            tilt: xi_x,
            torsion: sigma,
        };
        match evaluate_rotation(mech, &tt.rotation()) {
            PointValue::Ok(d) if d.admissible(margins, signs) => d.index,
            _ => f64::INFINITY,
        }
    };
    let mut worst = f64::NEG_INFINITY;
    for j in 0..t.n_z {
        let (s_best, v_best) = (0..t.n_s)
            .map(|s| (s, t.value(j, s)))
            .min_by(|a, b| a.1.total_cmp(&b.1))?;
        if !v_best.is_finite() {
            return None;
        }
        let z = TAU * j as f64 / t.n_z as f64;
        let (mut a, mut b) = (s_best as f64 * h - h, s_best as f64 * h + h);
        let g = 0.5 * (5f64.sqrt() - 1.0);
        let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
        let (mut fc, mut fd) = (cost(z, c), cost(z, d));
        let mut best = v_best;
        for _ in 0..40 {
            best = best.min(fc).min(fd);
            if fc < fd {
                b = d;
                d = c;
                fd = fc;
                c = b - g * (b - a);
                fc = cost(z, c);
            } else {
                a = c;
                c = d;
                fc = fd;
                d = a + g * (b - a);
                fd = cost(z, d);
            }
        }
        worst = worst.max(best.min(fc).min(fd));
    }
    Some(worst)
}

/// Both bounds on one ring.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct RingBound {
    /// The ring's inclination, rad.
    pub xi_x: f64,
    /// `max_{xi_z} min_{sigma} c`; `None` if some direction has no admissible torsion.
    pub pointwise: Option<f64>,
    /// Least level with a (1, 0) loop; `None` if there is none.
    pub continuity: Option<f64>,
}

/// Both bounds over the workspace.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Bounds {
    /// Maximum over rings of the pointwise bound; `None` = infinite.
    pub pointwise: Option<f64>,
    /// Maximum over rings of the continuity bound; `None` = no continuous field exists.
    pub continuity: Option<f64>,
    /// Per ring, innermost first. Rings not evaluated after an early stop are absent.
    pub rings: Vec<RingBound>,
    /// True if the evaluation stopped early because a ring exceeded the cut-off.
    pub stopped_early: bool,
}

/// One ring's bounds.
pub fn ring_bound(
    mech: &Mechanism,
    xi_x: f64,
    res: &BoundResolution,
    margins: &Margins,
    signs: Signs,
) -> RingBound {
    let t = ring_torus(mech, xi_x, res.n_z, res.n_s, margins, signs);
    RingBound {
        xi_x,
        pointwise: refined_pointwise(mech, xi_x, &t, margins, signs),
        continuity: min_level_with_cycle(&t, (1, 0)),
    }
}

/// Both bounds over `0 ≤ xi_x ≤ xi_x_max`. Rings are visited from the outermost in, and the
/// visit stops as soon as a ring's continuity bound exceeds `cutoff` (or is infinite), since
/// the workspace bound can then only be worse: pass `f64::INFINITY` for the full answer.
pub fn workspace_bounds(
    mech: &Mechanism,
    xi_x_max: f64,
    res: &BoundResolution,
    margins: &Margins,
    signs: Signs,
    cutoff: f64,
) -> Bounds {
    let n = res.n_rings.max(2);
    let mut rings = Vec::with_capacity(n);
    let mut stopped_early = false;
    for i in (0..n).rev() {
        let x = xi_x_max * i as f64 / (n - 1) as f64;
        let rb = ring_bound(mech, x, res, margins, signs);
        let stop = rb.continuity.is_none_or(|c| c > cutoff);
        rings.push(rb);
        if stop && i > 0 {
            stopped_early = true;
            break;
        }
    }
    rings.reverse();
    let fold = |f: &dyn Fn(&RingBound) -> Option<f64>| {
        rings
            .iter()
            .try_fold(f64::NEG_INFINITY, |acc, r| f(r).map(|v| acc.max(v)))
    };
    Bounds {
        pointwise: fold(&|r| r.pointwise),
        continuity: fold(&|r| r.continuity),
        rings,
        stopped_early,
    }
}

/// A working mode: an elbow class of [`ELBOW_CLASSES`] and the signs of the determinants.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
pub struct Mode {
    /// Index into [`ELBOW_CLASSES`].
    pub elbow_class: usize,
    /// Signs kept by `det Q` and `det M`.
    pub signs: Signs,
}

impl Mode {
    /// All sixteen modes.
    pub fn all() -> Vec<Mode> {
        (0..ELBOW_CLASSES.len())
            .flat_map(|elbow_class| {
                Signs::ALL
                    .iter()
                    .map(move |&signs| Mode { elbow_class, signs })
            })
            .collect()
    }

    /// The elbows of this mode.
    pub fn elbows(&self) -> [Elbow; 3] {
        ELBOW_CLASSES[self.elbow_class]
    }
}

/// Node values of one ring for every elbow class; `None` where no mode is admissible.
type RingValues = Vec<Option<ClassValues>>;

fn ring_values(
    mech: &Mechanism,
    xi_x: f64,
    res: &BoundResolution,
    margins: &Margins,
) -> RingValues {
    let k = KernelDesign::new(mech);
    let mut v = Vec::with_capacity(res.n_z * res.n_s);
    for j in 0..res.n_z {
        for s in 0..res.n_s {
            let tt = TiltTorsion {
                azimuth: TAU * j as f64 / res.n_z as f64,
                tilt: xi_x,
                torsion: TAU * s as f64 / res.n_s as f64,
            };
            v.push(evaluate_rotation_classes_with(
                &k,
                &tt.rotation(),
                Some(margins),
            ));
        }
    }
    v
}

fn mode_torus(
    values: &RingValues,
    res: &BoundResolution,
    mode: Mode,
    margins: &Margins,
) -> TorusGrid {
    TorusGrid::from_fn(res.n_z, res.n_s, |j, s| match &values[j * res.n_s + s] {
        Some(c) if c.admissible(margins, mode.signs) => c.index[mode.elbow_class],
        _ => f64::INFINITY,
    })
}

/// The best working mode of a design by its continuity bound.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ModeSearch {
    /// The mode with the least continuity bound and that bound; `None` if no mode admits a
    /// continuous singularity-free field up to `xi_x_max`.
    pub best: Option<(Mode, f64)>,
    /// When `best` is `None`: the largest ring inclination up to which some single mode admits
    /// a (1, 0) loop on every ring from the vertical out (0 if the vertical fails).
    pub reach: f64,
}

/// The ring values of one design, computed lazily and kept: rings `i·xi_x_max/(n_rings − 1)`.
struct Rings<'a> {
    mech: &'a Mechanism,
    res: &'a BoundResolution,
    margins: &'a Margins,
    xi_x_max: f64,
    n: usize,
    grid: Vec<Option<RingValues>>,
}

impl<'a> Rings<'a> {
    fn new(
        mech: &'a Mechanism,
        xi_x_max: f64,
        res: &'a BoundResolution,
        margins: &'a Margins,
    ) -> Self {
        let n = res.n_rings.max(2);
        Self {
            mech,
            res,
            margins,
            xi_x_max,
            n,
            grid: vec![None; n],
        }
    }

    fn ring_x(&self, i: usize) -> f64 {
        self.xi_x_max * i as f64 / (self.n - 1) as f64
    }

    /// Least (1, 0) level of mode `mode` on ring `i`.
    fn level(&mut self, i: usize, mode: Mode) -> Option<f64> {
        let x = self.ring_x(i);
        let (mech, res, margins) = (self.mech, self.res, self.margins);
        let values = self.grid[i].get_or_insert_with(|| ring_values(mech, x, res, margins));
        min_level_with_cycle(&mode_torus(values, res, mode, margins), (1, 0))
    }

    /// Which modes have a (1, 0) loop on the ring at `x` (cached when `x` is a grid ring).
    fn loops_at(&mut self, x: f64) -> Vec<bool> {
        let step = self.xi_x_max / (self.n - 1) as f64;
        let i = (x / step).round();
        if (x - i * step).abs() < 1e-12 && (i as usize) < self.n {
            let i = i as usize;
            return Mode::all()
                .into_iter()
                .map(|m| self.level(i, m).is_some())
                .collect();
        }
        let values = ring_values(self.mech, x, self.res, self.margins);
        Mode::all()
            .into_iter()
            .map(|m| {
                min_level_with_cycle(&mode_torus(&values, self.res, m, self.margins), (1, 0))
                    .is_some()
            })
            .collect()
    }
}

/// Search all sixteen working modes of the design (whatever its own elbows) for the least
/// continuity bound over `0 ≤ xi_x ≤ xi_x_max`. Deterministic: modes are tried in order of
/// their outermost ring's bound and abandoned as soon as they exceed the best complete one.
pub fn best_mode(
    mech: &Mechanism,
    xi_x_max: f64,
    res: &BoundResolution,
    margins: &Margins,
) -> ModeSearch {
    best_mode_in(&mut Rings::new(mech, xi_x_max, res, margins))
}

fn best_mode_in(rings: &mut Rings) -> ModeSearch {
    let n = rings.n;
    let mut order: Vec<(Mode, f64)> = Mode::all()
        .into_iter()
        .filter_map(|m| rings.level(n - 1, m).map(|c| (m, c)))
        .collect();
    order.sort_by(|a, b| a.1.total_cmp(&b.1));
    let mut best: Option<(Mode, f64)> = None;
    for (mode, outer) in order {
        if best.is_some_and(|(_, b)| outer >= b) {
            break;
        }
        let mut run = outer;
        let mut complete = true;
        for i in (0..n - 1).rev() {
            match rings.level(i, mode) {
                Some(c) if best.is_none_or(|(_, b)| c.max(run) < b) => run = run.max(c),
                _ => {
                    complete = false;
                    break;
                }
            }
        }
        if complete {
            best = Some((mode, run));
        }
    }
    if best.is_some() {
        return ModeSearch {
            best,
            reach: rings.xi_x_max,
        };
    }
    // No mode works: how far out does some mode work from the vertical (on the grid rings)?
    let mut reach: f64 = 0.0;
    for mode in Mode::all() {
        let mut last = None;
        for i in 0..n {
            if rings.level(i, mode).is_some() {
                last = Some(i);
            } else {
                break;
            }
        }
        if let Some(i) = last {
            reach = reach.max(rings.ring_x(i));
        }
    }
    ModeSearch { best: None, reach }
}

/// Every working mode that admits a continuous field up to `xi_x_max`, with its continuity
/// bound, best first (ties in the order of [`Mode::all`]).
pub fn ranked_modes(
    mech: &Mechanism,
    xi_x_max: f64,
    res: &BoundResolution,
    margins: &Margins,
) -> Vec<(Mode, f64)> {
    let mut rings = Rings::new(mech, xi_x_max, res, margins);
    let n = rings.n;
    let mut out: Vec<(Mode, f64)> = Mode::all()
        .into_iter()
        .filter_map(|mode| {
            let mut run = f64::NEG_INFINITY;
            for i in (0..n).rev() {
                run = run.max(rings.level(i, mode)?);
            }
            Some((mode, run))
        })
        .collect();
    out.sort_by(|a, b| a.1.total_cmp(&b.1));
    out
}

/// [`best_mode`], and when no mode works, the reach refined to `tolerance` by
/// [`fine_reach`]'s bisection, sharing the ring evaluations between the two.
pub fn best_mode_or_reach(
    mech: &Mechanism,
    xi_x_max: f64,
    res: &BoundResolution,
    margins: &Margins,
    tolerance: f64,
) -> ModeSearch {
    let mut rings = Rings::new(mech, xi_x_max, res, margins);
    let search = best_mode_in(&mut rings);
    if search.best.is_some() {
        return search;
    }
    ModeSearch {
        best: None,
        reach: fine_reach_in(&mut rings, tolerance),
    }
}

/// The largest inclination `≤ limit`, to `tolerance`, up to which some single working mode
/// admits a (1, 0) loop on every ring from the vertical out: how far a continuous
/// singularity-free field can reach for this design. Rings are scanned outward at the
/// resolution's spacing `limit/(n_rings − 1)`, then the first failing interval is bisected for
/// the modes that got furthest (the bisection rings only are checked inside that interval).
/// 0 if the vertical itself fails.
pub fn fine_reach(
    mech: &Mechanism,
    limit: f64,
    res: &BoundResolution,
    margins: &Margins,
    tolerance: f64,
) -> f64 {
    fine_reach_in(&mut Rings::new(mech, limit, res, margins), tolerance)
}

fn fine_reach_in(rings: &mut Rings, tolerance: f64) -> f64 {
    let n = rings.n;
    let mut alive = rings.loops_at(0.0);
    if !alive.iter().any(|a| *a) {
        return 0.0;
    }
    let and = |a: &[bool], b: &[bool]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| *x && *y)
            .collect::<Vec<bool>>()
    };
    let mut lo = 0.0;
    for i in 1..n {
        let x = rings.ring_x(i);
        let next = and(&alive, &rings.loops_at(x));
        if !next.iter().any(|a| *a) {
            let mut hi = x;
            while hi - lo > tolerance {
                let mid = 0.5 * (lo + hi);
                let next = and(&alive, &rings.loops_at(mid));
                if next.iter().any(|a| *a) {
                    lo = mid;
                    alive = next;
                } else {
                    hi = mid;
                }
            }
            return lo;
        }
        alive = next;
        lo = x;
    }
    rings.xi_x_max
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::Field;
    use crate::test_support::reference_mechanism;
    use crate::workspace::{evaluate_workspace, Resolution};

    #[test]
    fn pointwise_le_continuity_le_field() {
        let m = reference_mechanism([Elbow::Plus; 3]);
        let res = BoundResolution {
            n_rings: 5,
            n_z: 36,
            n_s: 72,
        };
        let margins = Margins {
            det_q: 0.02,
            det_m: 0.02,
            limb: 0.02,
        };
        let signs = Signs {
            det_q: 1,
            det_m: -1,
        };
        let b = workspace_bounds(&m, 0.4, &res, &margins, signs, f64::INFINITY);
        let (p, c) = (b.pointwise.unwrap(), b.continuity.unwrap());
        assert!(p <= c, "{p} > {c}");
        // Any admissible constant-torsion field is a continuous field: its max bounds c from above.
        let mut best_field = f64::INFINITY;
        for s in 0..72 {
            let sigma = TAU * s as f64 / 72.0;
            let f = Field::constant_torsion(sigma, 1, Field::uniform_knots(0.4, 2)).unwrap();
            let ev = evaluate_workspace(
                &m,
                &f,
                0.4,
                Resolution { n_x: 5, n_z: 36 },
                &margins,
                0.005,
                0,
            );
            if ev.margins_met && ev.min_abs_det_q.unwrap().value > 0.0 {
                let v = ev.grid_max_error_index.unwrap();
                // Only fields in this working mode count.
                let s0 = ev.samples[0].value;
                if let PointValue::Ok(d) = s0 {
                    if d.det_q > 0.0 && d.det_m < 0.0 {
                        best_field = best_field.min(v);
                    }
                }
            }
        }
        assert!(best_field.is_finite());
        assert!(
            c <= best_field + 1e-12,
            "continuity {c} > constant-torsion field {best_field}"
        );
    }
}
