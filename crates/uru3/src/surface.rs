//! The surface bound (SPEC §5): the exact decision whether a whole continuous redundant-angle
//! field exists on a grid — pure algorithms, no mechanism knowledge.
//!
//! # The grid
//!
//! A [`SurfaceGrid`] holds a cost `c(i, j, s)` on rings `i` (inclination `rings[i]`, rad,
//! `rings[0] = 0` the vertical) × tilt directions `j` (`xi_z = 2πj/n_z`) × torsions `s`
//! (`sigma = 2πs/n_s`), periodic in `j` and `s`; `+∞` marks a forbidden cell (a margin or the
//! working mode's signs fail, or the pose is out of reach). At the vertical every direction
//! names the same orientation `Rz(sigma)` (SPEC §1), so ring 0 is **one node** and only its
//! row `j = 0` is read.
//!
//! A discrete field gives every node — the vertical, and `(i, j)` for `i ≥ 1` — a torsion
//! *label* `ℓ ∈ Z` on the torsion lifted to the real line (`sigma = ℓ·h`, `h = 2π/n_s`); the
//! node's cost is `c(i, j, ℓ mod n_s)`. The field is continuous with rate limit `L` (rad of
//! torsion per rad of tool-axis motion) when neighbours differ by at most
//! `K = round(L·d/h)` labels, `d` the angle between their tool axes on the unit sphere:
//!
//! - along ring `i` (directions `j`, `j + 1 mod n_z`, the wrap-around included, with the lifted
//!   labels compared as they are: **zero net turn**): `d = 2·asin(sin(xi_x)·sin(π/n_z))`;
//! - across rings (`(i − 1, j)`, `(i, j)`; the vertical and every node of ring 1):
//!   `d = rings[i] − rings[i − 1]`.
//!
//! The **surface bound** is the least level `c` for which such a labelling exists with every
//! node's cost `≤ c`.
//!
//! # Why it is exact, and how it is decided
//!
//! This is a labelling problem with hard convex pairwise constraints `|ℓ_a − ℓ_b| ≤ K_ab` and
//! arbitrary unary ones (`ℓ_a ∈ A_a`, the labels admissible at level `c`): Ishikawa's graph
//! ("Exact optimization for Markov random fields with convex priors", 2003) decides it with one
//! minimum s–t cut. With only 0/∞ capacities no flow is needed: the cut is finite iff the
//! closure of the source side, found by graph search, stays inside every column. That search is
//! the propagation below, written on labels:
//!
//! The feasible labellings are closed under pointwise `min` and `max` (both constraint kinds
//! are), so if any exists there is a least one. Start every node at its least admissible label;
//! whenever `ℓ_b < ℓ_a − K_ab`, raise `ℓ_b` to its least admissible label `≥ ℓ_a − K_ab`. By
//! induction every feasible labelling stays `≥` the current labels (a raise only goes to values
//! every feasible labelling must exceed), labels only rise, and they are bounded, so this stops:
//! either with all constraints met — the least feasible labelling — or with a label past its
//! range — no feasible labelling ([`least_labelling`]).
//!
//! The ranges lose nothing: a feasible labelling shifted by a multiple of `n_s` (the costs are
//! `2π`-periodic) is feasible, so the vertical may be taken in `0..n_s`; ring `i` is then within
//! `D_i = Σ_{k ≤ i} K_radial(k)` of it along the radial path.
//!
//! The decision is monotone in `c`, so the least level is found by bisection over the grid's
//! distinct cost values ([`surface_bound`]). Relations (tests): on every ring the labels of a
//! feasible field form a graph loop of class (1, 0), so `pointwise ≤ ring-wise continuity bound ≤
//! surface bound`; and any continuous field whose rate stays within the limit, sampled on the
//! grid, is such a labelling up to the torsion grid's rounding.

use std::collections::VecDeque;
use std::f64::consts::{PI, TAU};

/// Costs on rings × tilt directions × torsions (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceGrid {
    /// Ring inclinations `xi_x`, rad, increasing from `rings[0] = 0` (the vertical).
    pub rings: Vec<f64>,
    /// Tilt directions per ring (`xi_z = 2πj/n_z`).
    pub n_z: usize,
    /// Torsions per direction (`sigma = 2πs/n_s`).
    pub n_s: usize,
    /// `costs[(i·n_z + j)·n_s + s]`; `+∞` (or NaN) = forbidden. Ring 0 reads only `j = 0`.
    pub costs: Vec<f64>,
}

/// Largest label difference allowed between neighbours, from a rate limit.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Steps {
    /// `along[i]`: between neighbouring directions of ring `i` (`along[0]` unused).
    pub along: Vec<i64>,
    /// `radial[i]`: between ring `i − 1` and ring `i` (`radial[0]` unused).
    pub radial: Vec<i64>,
}

/// A discrete field: one lifted torsion label per node, and the level it keeps.
#[derive(Debug, Clone, PartialEq)]
pub struct Surface {
    /// Largest node cost of the labelling (the bound, when it comes from [`surface_bound`]).
    pub level: f64,
    /// Node labels: `labels[0]` the vertical, then ring-major `1 + (i − 1)·n_z + j`.
    pub labels: Vec<i64>,
}

impl SurfaceGrid {
    /// Build from `f(i, j, s)`; ring 0 is sampled at `j = 0` only (its other rows copy it).
    pub fn from_fn(
        rings: Vec<f64>,
        n_z: usize,
        n_s: usize,
        mut f: impl FnMut(usize, usize, usize) -> f64,
    ) -> Self {
        let mut costs = Vec::with_capacity(rings.len() * n_z * n_s);
        for i in 0..rings.len() {
            for j in 0..n_z {
                for s in 0..n_s {
                    costs.push(if i == 0 && j > 0 {
                        costs[s]
                    } else {
                        f(i, j, s)
                    });
                }
            }
        }
        Self {
            rings,
            n_z,
            n_s,
            costs,
        }
    }

    /// Number of nodes: the vertical and `n_z` per outer ring.
    pub fn nodes(&self) -> usize {
        if self.rings.is_empty() {
            0
        } else {
            1 + (self.rings.len() - 1) * self.n_z
        }
    }

    /// `(ring, direction)` of a node (the vertical is `(0, 0)`).
    pub fn node_position(&self, node: usize) -> (usize, usize) {
        if node == 0 {
            (0, 0)
        } else {
            (1 + (node - 1) / self.n_z, (node - 1) % self.n_z)
        }
    }

    /// The node at `(ring, direction)`.
    pub fn node(&self, ring: usize, j: usize) -> usize {
        if ring == 0 {
            0
        } else {
            1 + (ring - 1) * self.n_z + j
        }
    }

    /// The cost of `node` at torsion index `s` (`0 ≤ s < n_s`); NaN reads as `+∞`.
    pub fn cost(&self, node: usize, s: usize) -> f64 {
        let (i, j) = self.node_position(node);
        let v = self.costs[(i * self.n_z + j) * self.n_s + s];
        if v.is_nan() {
            f64::INFINITY
        } else {
            v
        }
    }

    /// The cost of `node` at lifted label `label`.
    pub fn cost_at(&self, node: usize, label: i64) -> f64 {
        self.cost(node, label.rem_euclid(self.n_s as i64) as usize)
    }

    /// The rings `0..=last` alone.
    pub fn prefix(&self, last: usize) -> SurfaceGrid {
        let n = (last + 1).min(self.rings.len());
        SurfaceGrid {
            rings: self.rings[..n].to_vec(),
            n_z: self.n_z,
            n_s: self.n_s,
            costs: self.costs[..n * self.n_z * self.n_s].to_vec(),
        }
    }

    /// The label steps of rate limit `max_rate` (rad of torsion per rad of tool-axis motion;
    /// `+∞` = no limit, i.e. any step within one turn): `K = round(L·d/h)` (module docs).
    pub fn steps(&self, max_rate: f64) -> Steps {
        let h = TAU / self.n_s as f64;
        let cap = self.n_s as i64;
        let k = |d: f64| -> i64 {
            let v = (max_rate * d / h).round();
            if v.is_nan() || v >= cap as f64 {
                cap
            } else {
                (v as i64).max(0)
            }
        };
        let half = (PI / self.n_z.max(1) as f64).sin();
        let along = self
            .rings
            .iter()
            .map(|&x| k(2.0 * (x.sin().abs() * half).min(1.0).asin()))
            .collect();
        let radial = std::iter::once(0)
            .chain(self.rings.windows(2).map(|w| k(w[1] - w[0])))
            .collect();
        Steps { along, radial }
    }

    /// The largest lifted-label step a labelling actually takes, as a rate: the largest
    /// `|ℓ_a − ℓ_b|·h / d_ab` over neighbouring nodes (rad of torsion per rad of tool-axis
    /// motion; 0 for a constant field).
    pub fn rate_of(&self, labels: &[i64]) -> f64 {
        let h = TAU / self.n_s as f64;
        let half = (PI / self.n_z.max(1) as f64).sin();
        let mut worst: f64 = 0.0;
        for_each_edge(self, |a, b, ring, radial| {
            let d = if radial {
                self.rings[ring] - self.rings[ring - 1]
            } else {
                2.0 * (self.rings[ring].sin().abs() * half).min(1.0).asin()
            };
            let dl = (labels[a] - labels[b]).abs() as f64 * h;
            if dl > 0.0 {
                worst = worst.max(dl / d);
            }
        });
        worst
    }
}

/// Calls `f(a, b, ring, radial)` once for every edge: `radial` edges join ring `ring − 1` to
/// `ring`, the others join neighbouring directions of `ring`.
fn for_each_edge(g: &SurfaceGrid, mut f: impl FnMut(usize, usize, usize, bool)) {
    let n_r = g.rings.len();
    for i in 1..n_r {
        for j in 0..g.n_z {
            let a = g.node(i, j);
            f(g.node(i - 1, j), a, i, true);
            if g.n_z > 1 {
                f(a, g.node(i, (j + 1) % g.n_z), i, false);
            }
        }
    }
}

/// Adjacency: per node, `(neighbour, K)`.
fn adjacency(g: &SurfaceGrid, steps: &Steps) -> Vec<Vec<(u32, i64)>> {
    let mut adj = vec![Vec::new(); g.nodes()];
    for_each_edge(g, |a, b, ring, radial| {
        let k = if radial {
            steps.radial[ring]
        } else {
            steps.along[ring]
        };
        if a != b {
            adj[a].push((b as u32, k));
            adj[b].push((a as u32, k));
        }
    });
    adj
}

/// The lifted label range of every node: the vertical `0..n_s`, ring `i` within `D_i` of it.
fn ranges(g: &SurfaceGrid, steps: &Steps) -> Vec<(i64, i64)> {
    let n_s = g.n_s as i64;
    let mut d = 0i64;
    let mut out = Vec::with_capacity(g.nodes());
    out.push((0, n_s - 1));
    for i in 1..g.rings.len() {
        d += steps.radial[i];
        for _ in 0..g.n_z {
            out.push((-d, n_s - 1 + d));
        }
    }
    out
}

/// Per node and residue, the distance to the next admissible residue upward (`gap_up`) and
/// downward (`gap_down`) at `level`; `u32::MAX` where the node has none.
struct Gaps {
    n_s: usize,
    up: Vec<u32>,
    down: Vec<u32>,
}

impl Gaps {
    fn new(g: &SurfaceGrid, level: f64) -> Self {
        let n_s = g.n_s;
        let nodes = g.nodes();
        let mut up = vec![u32::MAX; nodes * n_s];
        let mut down = vec![u32::MAX; nodes * n_s];
        for node in 0..nodes {
            let ok = |s: usize| {
                let c = g.cost(node, s);
                c < f64::INFINITY && c <= level
            };
            let (u, dn) = (
                &mut up[node * n_s..(node + 1) * n_s],
                &mut down[node * n_s..(node + 1) * n_s],
            );
            // Two passes around the circle settle every residue.
            let mut run = u32::MAX;
            for t in (0..2 * n_s).rev() {
                let s = t % n_s;
                run = if ok(s) { 0 } else { run.saturating_add(1) };
                if t < n_s {
                    u[s] = run;
                }
            }
            let mut run = u32::MAX;
            for t in 0..2 * n_s {
                let s = t % n_s;
                run = if ok(s) { 0 } else { run.saturating_add(1) };
                if t >= n_s {
                    dn[s] = run;
                }
            }
            for s in 0..n_s {
                if u[s] as usize >= n_s {
                    u[s] = u32::MAX;
                    dn[s] = u32::MAX;
                }
            }
        }
        Self { n_s, up, down }
    }

    /// The least admissible label `≥ t` of `node` (`None` if it has none).
    fn at_or_above(&self, node: usize, t: i64) -> Option<i64> {
        let r = t.rem_euclid(self.n_s as i64) as usize;
        let gap = self.up[node * self.n_s + r];
        (gap != u32::MAX).then(|| t + gap as i64)
    }

    /// The greatest admissible label `≤ t` of `node`.
    fn at_or_below(&self, node: usize, t: i64) -> Option<i64> {
        let r = t.rem_euclid(self.n_s as i64) as usize;
        let gap = self.down[node * self.n_s + r];
        (gap != u32::MAX).then(|| t - gap as i64)
    }
}

/// The least feasible labelling at `level` (module docs), or `None` if there is none.
pub fn least_labelling(g: &SurfaceGrid, steps: &Steps, level: f64) -> Option<Vec<i64>> {
    extreme_labelling(g, steps, level, false)
}

/// The greatest feasible labelling at `level` with the vertical in `0..n_s` (the mirror image of
/// [`least_labelling`]), or `None` if there is none.
pub fn greatest_labelling(g: &SurfaceGrid, steps: &Steps, level: f64) -> Option<Vec<i64>> {
    extreme_labelling(g, steps, level, true)
}

fn extreme_labelling(g: &SurfaceGrid, steps: &Steps, level: f64, down: bool) -> Option<Vec<i64>> {
    if g.rings.is_empty() || g.n_z == 0 || g.n_s == 0 {
        return None;
    }
    let nodes = g.nodes();
    let gaps = Gaps::new(g, level);
    let adj = adjacency(g, steps);
    let range = ranges(g, steps);
    // Work on `dir·ℓ`, so that "down" is the same propagation with labels negated.
    let dir: i64 = if down { -1 } else { 1 };
    let lo = |a: usize| {
        if down {
            -range[a].1
        } else {
            range[a].0
        }
    };
    let hi = |a: usize| {
        if down {
            -range[a].0
        } else {
            range[a].1
        }
    };
    let next = |a: usize, t: i64| -> Option<i64> {
        if down {
            gaps.at_or_below(a, -t).map(|l| -l)
        } else {
            gaps.at_or_above(a, t)
        }
    };
    let mut lab = Vec::with_capacity(nodes);
    for a in 0..nodes {
        let l = next(a, lo(a)).filter(|&l| l <= hi(a))?;
        lab.push(l);
    }
    let mut queue: VecDeque<u32> = (0..nodes as u32).collect();
    let mut queued = vec![true; nodes];
    while let Some(a) = queue.pop_front() {
        let a = a as usize;
        queued[a] = false;
        let la = lab[a];
        for &(b, k) in &adj[a] {
            let b = b as usize;
            let need = la - k;
            if lab[b] < need {
                let l = next(b, need).filter(|&l| l <= hi(b))?;
                lab[b] = l;
                if !queued[b] {
                    queued[b] = true;
                    queue.push_back(b as u32);
                }
            }
        }
    }
    Some(lab.into_iter().map(|l| dir * l).collect())
}

/// Whether `labels` is a feasible labelling at `level` (every node admissible at cost `≤
/// level`, every neighbour pair within its step): the independent check of a result.
pub fn is_feasible(g: &SurfaceGrid, steps: &Steps, level: f64, labels: &[i64]) -> bool {
    if labels.len() != g.nodes() {
        return false;
    }
    let nodes_ok = (0..g.nodes()).all(|a| {
        let c = g.cost_at(a, labels[a]);
        c < f64::INFINITY && c <= level
    });
    let mut edges_ok = true;
    for_each_edge(g, |a, b, ring, radial| {
        let k = if radial {
            steps.radial[ring]
        } else {
            steps.along[ring]
        };
        edges_ok &= (labels[a] - labels[b]).abs() <= k;
    });
    nodes_ok && edges_ok
}

/// The surface bound: the least level `≥ lower` and `< cap` at which a feasible labelling
/// exists, with the least labelling at that level; `None` if none exists below `cap` (pass
/// `f64::INFINITY` for the full answer; `None` then means no continuous admissible field at
/// all). `lower` is a known lower bound (the ring-wise bound, say), or `-∞`.
pub fn surface_bound(g: &SurfaceGrid, steps: &Steps, lower: f64, cap: f64) -> Option<Surface> {
    let mut levels: Vec<f64> = g
        .costs
        .iter()
        .copied()
        .filter(|v| v.is_finite() && *v >= lower && *v < cap)
        .collect();
    levels.sort_unstable_by(f64::total_cmp);
    levels.dedup();
    let &top = levels.last()?;
    let mut best = least_labelling(g, steps, top)?;
    let (mut lo, mut hi) = (0usize, levels.len() - 1);
    // Invariant: feasible at levels[hi]; infeasible below levels[lo] (or lo = 0).
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        match least_labelling(g, steps, levels[mid]) {
            Some(l) => {
                hi = mid;
                best = l;
            }
            None => lo = mid + 1,
        }
    }
    Some(Surface {
        level: levels[hi],
        labels: best,
    })
}

/// The number of rings, counted from the vertical, that admit a feasible labelling at level
/// `+∞` (every node merely admissible): `k` means rings `0..k` do and rings `0..=k` do not (0 if
/// the vertical has no admissible torsion). Feasibility of a prefix implies that of every
/// shorter prefix, so this is a bisection.
pub fn reach_rings(g: &SurfaceGrid, steps: &Steps) -> usize {
    let ok = |n: usize| n == 0 || least_labelling(&g.prefix(n - 1), steps, f64::INFINITY).is_some();
    let (mut lo, mut hi) = (0usize, g.rings.len());
    if ok(hi) {
        return hi;
    }
    // ok(lo), !ok(hi)
    while hi - lo > 1 {
        let mid = (lo + hi) / 2;
        if ok(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// A smoother labelling at `level` from a feasible one: Gauss–Seidel sweeps that move each node
/// to the admissible label nearest its neighbours' mean within the interval its neighbours
/// allow, so every step keeps the labelling feasible. For fitting a smooth field through the
/// discrete optimum (the least labelling hugs its walls).
pub fn smooth_labelling(
    g: &SurfaceGrid,
    steps: &Steps,
    level: f64,
    labels: &[i64],
    sweeps: usize,
) -> Vec<i64> {
    let adj = adjacency(g, steps);
    let range = ranges(g, steps);
    let gaps = Gaps::new(g, level);
    let mut lab = labels.to_vec();
    for _ in 0..sweeps {
        let mut moved = false;
        for a in 0..lab.len() {
            let (mut lo, mut hi) = range[a];
            let mut sum = 0i64;
            for &(b, k) in &adj[a] {
                let lb = lab[b as usize];
                lo = lo.max(lb - k);
                hi = hi.min(lb + k);
                sum += lb;
            }
            if adj[a].is_empty() {
                continue;
            }
            let n = adj[a].len() as f64;
            let target = (sum as f64 / n).round() as i64;
            let t = target.clamp(lo, hi);
            let up = gaps.at_or_above(a, t).filter(|&l| l <= hi);
            let dn = gaps.at_or_below(a, t).filter(|&l| l >= lo);
            let pick = match (up, dn) {
                (Some(u), Some(d)) => {
                    if u - t < t - d {
                        u
                    } else {
                        d
                    }
                }
                (Some(u), None) => u,
                (None, Some(d)) => d,
                (None, None) => lab[a],
            };
            if pick != lab[a] {
                lab[a] = pick;
                moved = true;
            }
        }
        if !moved {
            break;
        }
    }
    lab
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::torus::{min_level_with_cycle, TorusGrid};
    use rand::{Rng, SeedableRng};

    fn random_grid(
        rng: &mut rand_chacha::ChaCha8Rng,
        n_r: usize,
        n_z: usize,
        n_s: usize,
    ) -> SurfaceGrid {
        let rings = (0..n_r).map(|i| 0.3 * i as f64).collect();
        SurfaceGrid::from_fn(rings, n_z, n_s, |_, _, _| {
            if rng.gen_bool(0.3) {
                f64::INFINITY
            } else {
                rng.gen_range(0..20) as f64
            }
        })
    }

    /// Brute force: every labelling with the vertical in `0..n_s` and every other node within
    /// `span` of it (wider than the propagation's own ranges), the least max cost.
    fn brute_force(g: &SurfaceGrid, steps: &Steps, span: i64) -> Option<f64> {
        let nodes = g.nodes();
        let n_s = g.n_s as i64;
        let mut best: Option<f64> = None;
        let mut lab = vec![0i64; nodes];
        fn rec(
            g: &SurfaceGrid,
            steps: &Steps,
            span: i64,
            a: usize,
            lab: &mut Vec<i64>,
            worst: f64,
            best: &mut Option<f64>,
        ) {
            if best.is_some_and(|b| worst >= b) {
                return;
            }
            if a == lab.len() {
                if is_feasible(g, steps, worst, lab) {
                    *best = Some(worst);
                }
                return;
            }
            let (i, j) = g.node_position(a);
            for l in lab[0] - span..=lab[0] + span {
                let c = g.cost_at(a, l);
                if !c.is_finite() {
                    continue;
                }
                // Edges to nodes already labelled: the radial one, the previous direction, and
                // the wrap-around at the last direction.
                let within = |b: usize, k: i64| (l - lab[b]).abs() <= k;
                if !within(g.node(i - 1, j), steps.radial[i])
                    || (j > 0 && !within(g.node(i, j - 1), steps.along[i]))
                    || (j + 1 == g.n_z && j > 0 && !within(g.node(i, 0), steps.along[i]))
                {
                    continue;
                }
                lab[a] = l;
                rec(g, steps, span, a + 1, lab, worst.max(c), best);
            }
        }
        for l0 in 0..n_s {
            let c = g.cost_at(0, l0);
            if !c.is_finite() {
                continue;
            }
            lab[0] = l0;
            rec(g, steps, span, 1, &mut lab, c, &mut best);
        }
        best
    }

    #[test]
    fn bound_equals_brute_force_on_small_grids() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut finite = 0;
        for case in 0..60 {
            let (n_r, n_z, n_s) = [(2, 3, 4), (3, 3, 4), (3, 2, 5), (2, 4, 6), (3, 3, 3)][case % 5];
            let g = random_grid(&mut rng, n_r, n_z, n_s);
            let steps = Steps {
                along: (0..n_r).map(|_| rng.gen_range(0..2)).collect(),
                radial: (0..n_r).map(|_| rng.gen_range(0..3)).collect(),
            };
            let got = surface_bound(&g, &steps, f64::NEG_INFINITY, f64::INFINITY);
            let want = brute_force(&g, &steps, 2 * n_s as i64);
            assert_eq!(
                got.as_ref().map(|s| s.level),
                want,
                "case {case}: {g:?} {steps:?}"
            );
            if let Some(s) = got {
                finite += 1;
                assert!(is_feasible(&g, &steps, s.level, &s.labels));
                let top = greatest_labelling(&g, &steps, s.level).unwrap();
                assert!(is_feasible(&g, &steps, s.level, &top));
                assert!(top.iter().zip(&s.labels).all(|(a, b)| a >= b));
                let smooth = smooth_labelling(&g, &steps, s.level, &s.labels, 20);
                assert!(is_feasible(&g, &steps, s.level, &smooth));
            }
        }
        assert!(finite >= 10, "only {finite} feasible cases");
    }

    /// Each ring holds a (1, 0) loop, but the loops sit half a turn apart and the rate limit
    /// lets no field join them: ring-wise bound finite, surface bound infinite.
    #[test]
    fn rings_with_loops_need_not_make_a_surface() {
        let (n_z, n_s) = (8, 16);
        let rings = vec![0.0, 0.1, 0.2, 0.3];
        let band = |i: usize, s: usize| {
            let centre = if i == 3 { 8 } else { 0 };
            let d = (s as i64 - centre)
                .rem_euclid(16)
                .min((centre - s as i64).rem_euclid(16));
            if d <= 2 {
                1.0 + d as f64
            } else {
                f64::INFINITY
            }
        };
        let g = SurfaceGrid::from_fn(rings.clone(), n_z, n_s, |i, _, s| band(i, s));
        for i in 0..rings.len() {
            let t = TorusGrid::from_fn(n_z, n_s, |_, s| band(i, s));
            assert_eq!(min_level_with_cycle(&t, (1, 0)), Some(1.0), "ring {i}");
        }
        let steps = g.steps(2.0);
        assert!(surface_bound(&g, &steps, f64::NEG_INFINITY, f64::INFINITY).is_none());
        assert_eq!(reach_rings(&g, &steps), 3);
        // Without a rate limit every ring may jump: a field exists at the ring-wise level.
        let free = g.steps(f64::INFINITY);
        assert_eq!(
            surface_bound(&g, &free, f64::NEG_INFINITY, f64::INFINITY)
                .unwrap()
                .level,
            1.0
        );
    }

    /// A band whose centre drifts with the direction: the loop must follow it along the ring,
    /// at a rate the limit allows or not.
    #[test]
    fn rate_limit_decides_whether_a_drifting_band_is_followed() {
        let (n_z, n_s) = (12, 48);
        let rings = vec![0.0, 0.5, 1.0];
        let g = SurfaceGrid::from_fn(rings, n_z, n_s, |i, j, s| {
            // ring 2: admissible torsion band centred on 6·sin(xi_z) labels.
            let centre = if i == 2 {
                (6.0 * (TAU * j as f64 / n_z as f64).sin()).round() as i64
            } else {
                0
            };
            let d = (s as i64 - centre)
                .rem_euclid(48)
                .min((centre - s as i64).rem_euclid(48));
            if d == 0 {
                1.0
            } else if d <= 1 {
                2.0
            } else {
                f64::INFINITY
            }
        });
        let tight = g.steps(0.2);
        let loose = g.steps(4.0);
        let a = surface_bound(&g, &tight, f64::NEG_INFINITY, f64::INFINITY);
        let b = surface_bound(&g, &loose, f64::NEG_INFINITY, f64::INFINITY).unwrap();
        assert!(a.is_none_or(|a| a.level >= b.level));
        assert_eq!(b.level, 1.0);
        assert!(g.rate_of(&b.labels) <= 4.0 * 1.5);
    }

    #[test]
    fn steps_follow_the_sphere_distance() {
        let g = SurfaceGrid::from_fn(vec![0.0, 0.5, 1.0], 36, 72, |_, _, _| 0.0);
        let s = g.steps(1.0);
        let h = TAU / 72.0;
        assert_eq!(s.radial[1], (0.5 / h).round() as i64);
        let d = 2.0 * (1f64.sin() * (PI / 36.0).sin()).asin();
        assert_eq!(s.along[2], (d / h).round() as i64);
        // A constant field has rate 0 and is feasible for every rate.
        let flat = vec![3i64; g.nodes()];
        assert_eq!(g.rate_of(&flat), 0.0);
        assert!(is_feasible(&g, &g.steps(0.0), 0.0, &flat));
    }
}
