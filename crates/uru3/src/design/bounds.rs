//! The two lower bounds of CONVENTIONS §5 on what any redundant-angle field can reach.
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
//!   ([`crate::design::torus::min_level_with_cycle`]) bounds every continuous field on that ring; the
//!   maximum over rings bounds it on the workspace. Infinite (`None`) where no continuous
//!   singularity-free field exists at all.
//!
//! Both are computed on grids: their accuracy is that of the grid (refine it to check).
//!
//! The **wall map** ([`wall_map`]) shows where they come from: per ring and tilt direction, the
//! fraction of torsions that are admissible, and the rings that hold no zero-net-turn loop.

use crate::design::surface::{surface_bound, SurfaceGrid};
use crate::design::torus::{min_level_with_cycle, TorusGrid};
use crate::eval::workspace::{evaluate_rotation, PointValue};
use crate::model::mechanism::{Elbow, Mechanism};
use crate::model::modes::{Margins, Signs, ELBOW_CLASSES};
use crate::model::pose::TiltTorsion;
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

/// Grid of the singularity-wall map ([`wall_map`]): rings × tilt directions × torsions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WallResolution {
    /// Rings `xi_x = xi_x_max · i/(n_rings − 1)`, `i = 0..n_rings` (≥ 2).
    pub n_rings: usize,
    /// Tilt directions `xi_z = 2πj/n_z` per ring over `[0, 2π)`.
    pub n_z: usize,
    /// Torsions `sigma = 2πs/n_s` per direction over `[0, 2π)`.
    pub n_s: usize,
}

impl Default for WallResolution {
    /// The report's map: 14 rings × 48 directions × 96 torsions.
    fn default() -> Self {
        Self {
            n_rings: 14,
            n_z: 48,
            n_s: 96,
        }
    }
}

/// Where a design's singularity walls stand over a workspace `0 ≤ xi_x ≤ xi_x_max` (rad):
/// per ring and tilt direction, how much of the torsion circle is admissible (reachable, with
/// the margins and the working mode's signs, as in [`ring_torus`]). A cell with no admissible
/// torsion is a wall that no redundant-angle field can cross.
#[derive(Debug, Clone, PartialEq)]
pub struct WallMap {
    /// The grid the map was sampled on.
    pub resolution: WallResolution,
    /// The workspace's largest inclination (rad): the last ring.
    pub xi_x_max: f64,
    /// Per ring `i` and direction `j`, at index `i · n_z + j`: the fraction (in `[0, 1]`,
    /// dimensionless) of the `n_s` torsions at which the pose is admissible.
    pub admissible: Vec<f64>,
    /// The rings (their `xi_x`, rad, in increasing order) whose admissible set holds no
    /// zero-net-turn loop around `xi_z` (homology class (1, 0) on the ring's torus,
    /// [`min_level_with_cycle`]): no continuous field exists on them.
    pub no_loop: Vec<f64>,
}

impl WallMap {
    /// The inclination of ring `i` (rad).
    pub fn xi_x(&self, i: usize) -> f64 {
        ring_xi_x(self.xi_x_max, i, self.resolution.n_rings)
    }

    /// The number of cells with no admissible torsion (walls).
    pub fn walls(&self) -> usize {
        self.admissible.iter().filter(|v| **v == 0.0).count()
    }
}

/// Ring `i` of `n` over `[0, xi_x_max]`, both ends included (rad).
fn ring_xi_x(xi_x_max: f64, i: usize, n: usize) -> f64 {
    xi_x_max * i as f64 / (n - 1) as f64
}

/// The singularity-wall map of `mech` with working-mode `signs` over `0 ≤ xi_x ≤ xi_x_max`
/// (rad, > 0) on grid `res` (`n_rings ≥ 2`): each ring's cost torus ([`ring_torus`]), the
/// fraction of admissible torsions of each direction, and whether the ring holds a
/// zero-net-turn loop of admissible torsions.
pub fn wall_map(
    mech: &Mechanism,
    xi_x_max: f64,
    res: WallResolution,
    margins: &Margins,
    signs: Signs,
) -> WallMap {
    let mut admissible = Vec::with_capacity(res.n_rings * res.n_z);
    let mut no_loop = Vec::new();
    for i in 0..res.n_rings {
        let xi_x = ring_xi_x(xi_x_max, i, res.n_rings);
        let t = ring_torus(mech, xi_x, res.n_z, res.n_s, margins, signs);
        for j in 0..res.n_z {
            let ok = (0..res.n_s).filter(|&s| t.value(j, s).is_finite()).count();
            admissible.push(ok as f64 / res.n_s as f64);
        }
        if min_level_with_cycle(&t, (1, 0)).is_none() {
            no_loop.push(xi_x);
        }
    }
    WallMap {
        resolution: res,
        xi_x_max,
        admissible,
        no_loop,
    }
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

/// The three bounds over the workspace.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Bounds {
    /// Maximum over rings of the pointwise bound; `None` = infinite.
    pub pointwise: Option<f64>,
    /// Maximum over rings of the ring-wise continuity bound; `None` = no ring-wise loop on some
    /// ring (then no continuous field exists).
    pub continuity: Option<f64>,
    /// The surface bound with the rate limit ([`crate::design::surface`]); `None` = no continuous
    /// field with that rate (or not computed after an early stop).
    pub surface: Option<f64>,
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
    ring_bound_and_torus(mech, xi_x, res, margins, signs).0
}

fn ring_bound_and_torus(
    mech: &Mechanism,
    xi_x: f64,
    res: &BoundResolution,
    margins: &Margins,
    signs: Signs,
) -> (RingBound, TorusGrid) {
    let t = ring_torus(mech, xi_x, res.n_z, res.n_s, margins, signs);
    let b = RingBound {
        xi_x,
        pointwise: refined_pointwise(mech, xi_x, &t, margins, signs),
        continuity: min_level_with_cycle(&t, (1, 0)),
    };
    (b, t)
}

/// The three bounds over `0 ≤ xi_x ≤ xi_x_max` for the design's own elbows and `signs`, the
/// surface bound with rate limit `rate`. Rings are visited from the outermost in, and the visit
/// stops as soon as a ring's continuity bound exceeds `cutoff` (or is infinite), since the
/// workspace bound can then only be worse (the surface bound is then not computed): pass
/// `f64::INFINITY` for the full answer.
pub fn workspace_bounds(
    mech: &Mechanism,
    xi_x_max: f64,
    res: &BoundResolution,
    margins: &Margins,
    signs: Signs,
    rate: f64,
    cutoff: f64,
) -> Bounds {
    let (mut bounds, tori) = ring_wise_bounds(mech, xi_x_max, res, margins, signs, cutoff);
    bounds.surface = (!bounds.stopped_early)
        .then(|| {
            let g = SurfaceGrid {
                rings: bounds.rings.iter().map(|r| r.xi_x).collect(),
                n_z: res.n_z,
                n_s: res.n_s,
                costs: tori.into_iter().flat_map(|t| t.values).collect(),
            };
            let steps = g.steps(rate);
            surface_bound(&g, &steps, bounds.continuity?, f64::INFINITY).map(|s| s.level)
        })
        .flatten();
    bounds
}

/// [`workspace_bounds`] without the surface bound (`surface` is `None`), for a caller that
/// decides the surface on another grid: the pointwise and ring-wise bounds of every ring, and
/// the rings' cost tori (innermost first) the surface would be decided on.
pub fn ring_wise_bounds(
    mech: &Mechanism,
    xi_x_max: f64,
    res: &BoundResolution,
    margins: &Margins,
    signs: Signs,
    cutoff: f64,
) -> (Bounds, Vec<TorusGrid>) {
    let n = res.n_rings.max(2);
    let mut rings = Vec::with_capacity(n);
    let mut tori = Vec::with_capacity(n);
    let mut stopped_early = false;
    for i in (0..n).rev() {
        let x = xi_x_max * i as f64 / (n - 1) as f64;
        let (rb, t) = ring_bound_and_torus(mech, x, res, margins, signs);
        let stop = rb.continuity.is_none_or(|c| c > cutoff);
        rings.push(rb);
        tori.push(t);
        if stop && i > 0 {
            stopped_early = true;
            break;
        }
    }
    rings.reverse();
    tori.reverse();
    let fold = |f: &dyn Fn(&RingBound) -> Option<f64>| {
        rings
            .iter()
            .try_fold(f64::NEG_INFINITY, |acc, r| f(r).map(|v| acc.max(v)))
    };
    let bounds = Bounds {
        pointwise: fold(&|r| r.pointwise),
        continuity: fold(&|r| r.continuity),
        surface: None,
        rings,
        stopped_early,
    };
    (bounds, tori)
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

    /// This mode's position in [`Mode::all`] (`0..16`).
    pub fn index(&self) -> usize {
        let p = Signs::ALL
            .iter()
            .position(|&s| s == self.signs)
            .expect("one of the four sign pairs");
        self.elbow_class * Signs::ALL.len() + p
    }

    /// The elbows of this mode.
    pub fn elbows(&self) -> [Elbow; 3] {
        ELBOW_CLASSES[self.elbow_class]
    }
}

/// A working mode's bounds over the workspace: the ring-wise continuity bound (necessary) and
/// the surface bound (the exact decision on the grid, [`crate::design::surface`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ModeBound {
    /// The mode.
    pub mode: Mode,
    /// Maximum over rings of the least (1, 0)-loop level.
    pub ring_wise: f64,
    /// Least level at which a whole continuous field with the rate limit exists.
    pub surface: f64,
}

/// The best working mode of a design by its surface bound.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ModeSearch {
    /// The mode with the least surface bound, and its bounds; `None` if no mode admits a
    /// continuous singularity-free field (with the rate limit) up to `xi_x_max`.
    pub best: Option<ModeBound>,
    /// When `best` is `None`: the largest inclination up to which some single mode admits a
    /// whole continuous field from the vertical out (0 if the vertical fails); else `xi_x_max`.
    pub reach: f64,
}

/// `level` with its last 20 mantissa bits cleared: bounds that agree to 2⁻³² relative rank as
/// ties, which keep the order of [`Mode::all`]. Modes related by the mechanism's symmetry have
/// equal bounds in exact arithmetic; their computed values differ in the last bits, and which
/// one is delivered must not hang on rounding (a kernel evaluating the same formulas in another
/// order would otherwise deliver the mirror mode).
pub(crate) fn tie_key(level: f64) -> f64 {
    f64::from_bits(level.to_bits() & !((1u64 << 20) - 1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::workspace::{evaluate_workspace, Resolution};
    use crate::model::field::Field;
    use crate::test_support::reference_mechanism;

    const MARGINS: Margins = Margins {
        det_q: 0.02,
        det_m: 0.02,
        limb: 0.02,
    };

    /// A mode's index is its position in `Mode::all`, and the sixteen modes are distinct.
    #[test]
    fn mode_index_is_the_position_in_all() {
        let all = Mode::all();
        assert_eq!(all.len(), 16);
        for (i, m) in all.iter().enumerate() {
            assert_eq!(m.index(), i, "{m:?}");
        }
    }

    #[test]
    fn pointwise_le_continuity_le_field() {
        let m = reference_mechanism([Elbow::Plus; 3]);
        let res = BoundResolution {
            n_rings: 5,
            n_z: 36,
            n_s: 72,
        };
        let margins = MARGINS;
        let signs = Signs {
            det_q: 1,
            det_m: -1,
        };
        let b = workspace_bounds(&m, 0.4, &res, &margins, signs, 2.0, f64::INFINITY);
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

    /// The wall map against a direct evaluation of each pose by the scalar path
    /// ([`crate::eval::report::evaluate_pose`]: inverse kinematics, determinants, limb
    /// measure), with a zero limb margin (the elbow measure, which that path does not report,
    /// is never negative); and its loop verdicts against what walls imply: a ring with a
    /// direction of no admissible torsion has no loop, one admissible everywhere has one.
    #[test]
    fn wall_map_matches_a_direct_evaluation() {
        use crate::eval::report::{evaluate_pose, Detail};
        use crate::model::outcome::Status;
        let m = reference_mechanism([Elbow::Plus; 3]);
        let margins = Margins {
            det_q: 0.02,
            det_m: 0.02,
            limb: 0.0,
        };
        let res = WallResolution {
            n_rings: 4,
            n_z: 12,
            n_s: 36,
        };
        let xi_x_max = 1.2;
        let mut walls_seen = false;
        for signs in Signs::ALL {
            let map = wall_map(&m, xi_x_max, res, &margins, signs);
            assert_eq!(map.admissible.len(), res.n_rings * res.n_z);
            for i in 0..res.n_rings {
                let xi_x = xi_x_max * i as f64 / 3.0;
                assert_eq!(map.xi_x(i), xi_x);
                let row = &map.admissible[i * res.n_z..(i + 1) * res.n_z];
                for (j, got) in row.iter().enumerate() {
                    let mut ok = 0;
                    let mut near = 0;
                    for s in 0..res.n_s {
                        let tt = TiltTorsion {
                            azimuth: TAU * j as f64 / res.n_z as f64,
                            tilt: xi_x,
                            torsion: TAU * s as f64 / res.n_s as f64,
                        };
                        let e = evaluate_pose(&m, 0.005, &tt.to_pose(), Detail::Summary);
                        if e.status != Status::Ok {
                            continue;
                        }
                        let (q, mm) = (e.det_q.unwrap(), e.det_m.unwrap());
                        let (q, mm) = (q * signs.det_q as f64, mm * signs.det_m as f64);
                        if (q - 0.02).abs() < 1e-9 || (mm - 0.02).abs() < 1e-9 {
                            near += 1;
                        }
                        if q >= 0.02 && mm >= 0.02 {
                            ok += 1;
                        }
                    }
                    let got = got * res.n_s as f64;
                    assert!(
                        (got - ok as f64).abs() <= near as f64 + 1e-9,
                        "ring {i}, direction {j}: map {got}, direct {ok}"
                    );
                }
                let in_no_loop = map.no_loop.contains(&xi_x);
                if row.contains(&0.0) {
                    walls_seen = true;
                    assert!(in_no_loop, "ring {i} has a wall but a loop");
                }
                if row.iter().all(|v| *v == 1.0) {
                    assert!(
                        !in_no_loop,
                        "ring {i} is admissible everywhere but has no loop"
                    );
                }
            }
        }
        assert!(walls_seen, "the test covers no wall");
    }
}
