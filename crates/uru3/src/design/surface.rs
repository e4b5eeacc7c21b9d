//! The surface bound (CONVENTIONS §5): the exact decision whether a whole continuous redundant-angle
//! field exists on a grid — pure algorithms, no mechanism knowledge.
//!
//! # The grid
//!
//! A [`SurfaceGrid`] holds a cost `c(i, j, s)` on rings `i` (inclination `rings[i]`, rad,
//! `rings[0] = 0` the vertical) × tilt directions `j` (`xi_z = 2πj/n_z`) × torsions `s`
//! (`sigma = 2πs/n_s`), periodic in `j` and `s`; `+∞` marks a forbidden cell (a margin or the
//! working mode's signs fail, or the pose is out of reach). At the vertical every direction
//! names the same orientation `Rz(sigma)` (CONVENTIONS §1), so ring 0 is **one node** and only its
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
//! # Staircase
//!
//! A step of `k ≥ 1` labels between neighbours must not jump over a wall thinner than the step,
//! which a continuous field cannot cross. So two neighbours are *compatible* when, besides
//! `|ℓ_a − ℓ_b| ≤ K`, the step runs as a staircase through admissible cells: up or down in one
//! column to a torsion admissible in both, across, and on in the other column — equivalently,
//! the runs of consecutive admissible labels holding `ℓ_a` (in a's column) and `ℓ_b` (in b's)
//! meet. On every ring a feasible labelling is then a 4-connected (1, 0) cycle of the ring's
//! torus, so the surface bound is at least the ring-wise continuity bound on the same grid (a
//! test checks it).
//!
//! # Why it is exact, and how it is decided
//!
//! Without the staircase this is a labelling problem with hard convex pairwise constraints
//! `|ℓ_a − ℓ_b| ≤ K_ab` and arbitrary unary ones (`ℓ_a ∈ A_a`, the labels admissible at level
//! `c`), which Ishikawa's graph ("Exact optimization for Markov random fields with convex
//! priors", 2003) decides with one minimum s–t cut; with only 0/∞ capacities no flow is needed,
//! only the closure of the source side. The closure is the propagation below, and it stays exact
//! with the staircase, because what it needs is that every pairwise relation is *closed under
//! pointwise minimum*: if `(x, y)` and `(x', y')` are compatible, so is `(min(x, x'), min(y,
//! y'))`. `|Δ| ≤ K` is; "the runs meet" is too (runs are ordered intervals: if run(x) meets
//! run(y) and run(x') meets run(y'), the lower of run(x), run(x') meets the lower of run(y),
//! run(y')), and so is their conjunction.
//!
//! Propagation ([`least_labelling`]): keep a lower bound `L_a` per node, first its least
//! admissible label; raise `L_a` to the least admissible label `≥ L_a` that has, for every
//! neighbour `b`, a compatible label `≥ L_b`; repeat until nothing moves. Every feasible
//! labelling stays `≥ L` (a raise skips only labels no feasible labelling can take, by
//! induction), and labels only rise within bounded ranges, so this stops. If a label runs out of
//! its range there is no feasible labelling. Otherwise, at the fixpoint each `L_a` has a
//! compatible `y ≥ L_b` and each `L_b` a compatible `x ≥ L_a`; min-closedness makes `(L_a, L_b)`
//! compatible: `L` is the least feasible labelling.
//!
//! The ranges lose nothing: a feasible labelling shifted by a multiple of `n_s` (the costs are
//! `2π`-periodic) is feasible, so the vertical may be taken in `0..n_s`; ring `i` is then within
//! `D_i = Σ_{k ≤ i} K_radial(k)` of it along the radial path.
//!
//! **Warm starts.** The propagation reaches the least feasible labelling from *any* lower bound
//! of it, so a bound already known saves the work below it, and the answer stays the same bits:
//! the least labelling at a higher level is a lower bound at every lower level (a labelling
//! feasible at `c` is feasible at every `c' ≥ c`), and the least labelling of the first rings is
//! one for the grid with more rings (restricted to them, a feasible labelling of the larger grid
//! is feasible for the smaller), and a fixpoint among their nodes, so that only the last of them
//! and the new rings need visiting ([`reach_rings`], [`ExtraRing`]).
//!
//! The decision is monotone in `c`, so the least level is found among the grid's distinct cost
//! values by a doubling search up from the ring-wise bound and a bisection ([`surface_bound`]),
//! after the top level alone decides whether there is any. Relations (tests): on every ring the labels of a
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

/// Who neighbours whom, with the largest step between them: read from the grid's regular
/// shape (module docs), not stored per node. The vertical neighbours every node of ring 1; a
/// node `(i, j)` of an outer ring neighbours `(i − 1, j)` (the vertical for `i = 1`), `(i + 1,
/// j)` when that ring is present, and, when `n_z > 1`, `(i, j ± 1 mod n_z)`.
#[derive(Debug, Clone)]
struct Shape {
    n_z: usize,
    n_s: usize,
    steps: Steps,
    /// `reach[i] = D_i = Σ_{k ≤ i} K_radial(k)`: ring `i`'s labels lie within it of the
    /// vertical's (module docs).
    reach: Vec<i64>,
}

impl Shape {
    fn new(g: &SurfaceGrid, steps: &Steps) -> Self {
        let mut shape = Self {
            n_z: g.n_z,
            n_s: g.n_s,
            steps: steps.clone(),
            reach: Vec::new(),
        };
        shape.set_steps(steps);
        shape
    }

    /// New steps (the same number of rings).
    fn set_steps(&mut self, steps: &Steps) {
        self.steps.clone_from(steps);
        let mut d = 0;
        self.reach = (0..steps.radial.len())
            .map(|i| {
                if i > 0 {
                    d += steps.radial[i];
                }
                d
            })
            .collect();
    }

    /// The ring of `node`.
    fn ring(&self, node: usize) -> usize {
        if node == 0 {
            0
        } else {
            1 + (node - 1) / self.n_z
        }
    }

    /// The nodes of rings `0..rings`.
    fn nodes(&self, rings: usize) -> usize {
        1 + (rings.max(1) - 1) * self.n_z
    }

    /// The lifted label range of `node`: the vertical `0..n_s`, ring `i` within `D_i` of it.
    fn range(&self, node: usize) -> (i64, i64) {
        let d = self.reach[self.ring(node)];
        (-d, self.n_s as i64 - 1 + d)
    }

    /// The neighbours of `node` among rings `0..rings`, each with its largest label step.
    fn neighbours(&self, node: usize, rings: usize) -> Neighbours {
        let mut out = Neighbours {
            span: 0..0,
            span_step: 0,
            list: [(0, 0); 4],
            len: 0,
            next: 0,
        };
        let n_z = self.n_z;
        if node == 0 {
            if rings > 1 {
                out.span = 1..1 + n_z;
                out.span_step = self.steps.radial[1];
            }
            return out;
        }
        let (i, j) = (1 + (node - 1) / n_z, (node - 1) % n_z);
        let mut push = |b: usize, k: i64| {
            out.list[out.len] = (b, k);
            out.len += 1;
        };
        push(if i == 1 { 0 } else { node - n_z }, self.steps.radial[i]);
        if i + 1 < rings {
            push(node + n_z, self.steps.radial[i + 1]);
        }
        if n_z > 1 {
            let first = node - j;
            push(first + (j + 1) % n_z, self.steps.along[i]);
            push(first + (j + n_z - 1) % n_z, self.steps.along[i]);
        }
        out
    }
}

/// The neighbours of one node ([`Shape::neighbours`]): the vertical's are a span of nodes.
struct Neighbours {
    span: std::ops::Range<usize>,
    span_step: i64,
    list: [(usize, i64); 4],
    len: usize,
    next: usize,
}

impl Iterator for Neighbours {
    type Item = (usize, i64);
    fn next(&mut self) -> Option<(usize, i64)> {
        if let Some(b) = self.span.next() {
            return Some((b, self.span_step));
        }
        (self.next < self.len).then(|| {
            self.next += 1;
            self.list[self.next - 1]
        })
    }
}

/// Whether a cell of cost `c` is admissible at `level`: its cost is finite (`+∞` marks a cell no
/// mode admits, NaN reads as `+∞`) and at most the level. At level `+∞` only whether the cost is
/// finite matters, so grids whose finite costs lie in the same cells have the same feasible
/// labellings there (the reach's propagations, [`reach_rings`] and [`ExtraRing`]).
pub fn admissible_at(c: f64, level: f64) -> bool {
    c < f64::INFINITY && c <= level
}

/// The admissible labels of every node at one level: one bit per torsion residue, so that the
/// set-up is one comparison per cell and every query (next admissible label up or down, the run
/// of consecutive admissible labels) skips 64 residues at a time.
struct Columns {
    n_s: usize,
    /// Words per node.
    words: usize,
    bits: Vec<u64>,
}

impl Columns {
    fn new(g: &SurfaceGrid, level: f64) -> Self {
        let n_s = g.n_s;
        let words = n_s.div_ceil(64);
        let mut cols = Self {
            n_s,
            words,
            bits: vec![0u64; g.nodes() * words],
        };
        cols.set_nodes(g, level, 0..g.nodes());
        cols
    }

    /// Re-read the admissible labels of `nodes` from the grid's costs (NaN reads as `+∞`).
    fn set_nodes(&mut self, g: &SurfaceGrid, level: f64, nodes: std::ops::Range<usize>) {
        let (n_s, words, n_z) = (self.n_s, self.words, g.n_z);
        for node in nodes {
            // Node (i, j) reads row i·n_z + j of the costs; the vertical, row 0.
            let row = if node == 0 { 0 } else { node + n_z - 1 };
            let costs = &g.costs[row * n_s..(row + 1) * n_s];
            let w = &mut self.bits[node * words..(node + 1) * words];
            w.fill(0);
            for (s, &c) in costs.iter().enumerate() {
                if admissible_at(c, level) {
                    w[s / 64] |= 1 << (s % 64);
                }
            }
        }
    }

    fn column(&self, node: usize) -> &[u64] {
        &self.bits[node * self.words..(node + 1) * self.words]
    }

    /// The first residue in `lo..hi` whose bit is `want`.
    fn first_in(&self, node: usize, lo: usize, hi: usize, want: bool) -> Option<usize> {
        let w = self.column(node);
        let mut p = lo;
        while p < hi {
            let (i, off) = (p / 64, p % 64);
            let word = (if want { w[i] } else { !w[i] }) & (!0u64 << off);
            if word != 0 {
                let q = i * 64 + word.trailing_zeros() as usize;
                return (q < hi).then_some(q);
            }
            p = (i + 1) * 64;
        }
        None
    }

    /// The last residue in `lo..hi` whose bit is `want`.
    fn last_in(&self, node: usize, lo: usize, hi: usize, want: bool) -> Option<usize> {
        let w = self.column(node);
        let mut p = hi;
        while p > lo {
            let (i, off) = ((p - 1) / 64, (p - 1) % 64);
            let mask = if off == 63 {
                !0
            } else {
                (1u64 << (off + 1)) - 1
            };
            let word = (if want { w[i] } else { !w[i] }) & mask;
            if word != 0 {
                let q = i * 64 + 63 - word.leading_zeros() as usize;
                return (q >= lo).then_some(q);
            }
            p = i * 64;
        }
        None
    }

    /// Distance `d ∈ 0..n_s` upward on the circle from residue `r` to the first bit `want`.
    fn up(&self, node: usize, r: usize, want: bool) -> Option<i64> {
        let n = self.n_s;
        self.first_in(node, r, n, want)
            .map(|q| q - r)
            .or_else(|| self.first_in(node, 0, r, want).map(|q| q + n - r))
            .map(|d| d as i64)
    }

    /// Distance `d ∈ 0..n_s` downward on the circle from residue `r` to the first bit `want`.
    fn down(&self, node: usize, r: usize, want: bool) -> Option<i64> {
        let n = self.n_s;
        self.last_in(node, 0, r + 1, want)
            .map(|q| r - q)
            .or_else(|| self.last_in(node, r + 1, n, want).map(|q| r + n - q))
            .map(|d| d as i64)
    }

    fn residue(&self, t: i64) -> usize {
        t.rem_euclid(self.n_s as i64) as usize
    }

    /// The least admissible label `≥ t` of `node`.
    fn at_or_above(&self, node: usize, t: i64) -> Option<i64> {
        self.up(node, self.residue(t), true).map(|d| t + d)
    }

    /// The greatest admissible label `≤ t` of `node`.
    fn at_or_below(&self, node: usize, t: i64) -> Option<i64> {
        self.down(node, self.residue(t), true).map(|d| t - d)
    }

    /// The run `[lo, hi]` of consecutive admissible labels holding the admissible label `t`
    /// (unbounded when the whole column is admissible).
    fn run(&self, node: usize, t: i64) -> (i64, i64) {
        let r = self.residue(t);
        (
            self.down(node, r, false)
                .map_or(i64::MIN / 4, |d| t - d + 1),
            self.up(node, r, false).map_or(i64::MAX / 4, |u| t + u - 1),
        )
    }

    /// Whether admissible labels `la` of `a` and `lb` of `b` may be neighbours with step `k`:
    /// `|la − lb| ≤ k` and their runs meet, so that the step runs as a staircase through
    /// admissible cells (up or down in one column, across at a torsion admissible in both, on
    /// in the other).
    fn compatible(&self, a: usize, la: i64, b: usize, lb: i64, k: i64) -> bool {
        if (la - lb).abs() > k {
            return false;
        }
        let (p, q) = self.run(a, la);
        let (r, t) = self.run(b, lb);
        p <= t && r <= q
    }

    /// The least label `≥ from` of `a` that has a neighbour label `≥ floor_b` of `b` it is
    /// [`Self::compatible`] with, or `None` if there is none `≤ hi`.
    fn least_supported(
        &self,
        a: usize,
        from: i64,
        b: usize,
        floor_b: i64,
        k: i64,
        hi: i64,
    ) -> Option<i64> {
        let mut l = self.at_or_above(a, from)?;
        while l <= hi {
            let (p, q) = self.run(a, l);
            let next_run = |q: i64| {
                if q >= i64::MAX / 8 {
                    None
                } else {
                    Some(q + 1)
                }
            };
            // b's labels whose run meets [p, q]: admissible labels in [lo*, hi*].
            let t1 = self.at_or_above(b, p.max(floor_b - 2 * self.n_s as i64 - k));
            let t1 = t1.filter(|&t| t <= q);
            let t2 = self
                .at_or_below(b, q.min(hi + k + self.n_s as i64))
                .filter(|&t| t >= p);
            if let (Some(t1), Some(t2)) = (t1, t2) {
                let lo_star = self.run(b, t1).0;
                let hi_star = self.run(b, t2).1;
                // The least candidate partner: admissible, ≥ floor_b, ≥ lo*, ≥ l − k.
                if let Some(m) = self.at_or_above(b, lo_star.max(floor_b).max(l - k)) {
                    if m <= hi_star {
                        if m <= l + k {
                            return Some(l);
                        }
                        // l is too low for the partner m: move up within the run, if it can.
                        let want = m - k;
                        if want <= q {
                            l = want;
                            continue;
                        }
                    }
                }
            }
            l = self.at_or_above(a, next_run(q)?)?;
        }
        None
    }
}

/// The least feasible labelling at `level` (module docs), or `None` if there is none.
pub fn least_labelling(g: &SurfaceGrid, steps: &Steps, level: f64) -> Option<Vec<i64>> {
    Propagation::new(g, steps, level)?.least(g.rings.len(), Warm::Below(&[]))
}

/// Where a propagation starts ([`Propagation::least`]); a node beyond the slice starts at its
/// least admissible label.
#[derive(Debug, Clone, Copy)]
enum Warm<'a> {
    /// The least labelling at the same level of the grid's first rings (a whole number of
    /// rings), as an earlier call on that prefix returned it: every feasible labelling of the
    /// grid, restricted to the prefix, is feasible there, so it is a lower bound, and a
    /// fixpoint among the prefix's nodes, so only the prefix's last ring and the rings after
    /// it are visited first.
    Prefix(&'a [i64]),
    /// Any lower bound of every feasible labelling (the least labelling at a higher level, or
    /// nothing): every node is visited.
    Below(&'a [i64]),
}

/// What the propagation reads of a grid at one level: the admissible labels and the grid's
/// shape. Built once, it answers for every prefix of the rings, and its last ring can be
/// replaced ([`Self::set_last_ring`]).
struct Propagation {
    level: f64,
    cols: Columns,
    shape: Shape,
}

impl Propagation {
    /// `None` for an empty grid (no rings, directions or torsions).
    fn new(g: &SurfaceGrid, steps: &Steps, level: f64) -> Option<Self> {
        if g.rings.is_empty() || g.n_z == 0 || g.n_s == 0 {
            return None;
        }
        Some(Self {
            level,
            cols: Columns::new(g, level),
            shape: Shape::new(g, steps),
        })
    }

    /// `g` differs from the grid this was built on only in its last ring (costs and
    /// inclination, hence `steps`): read that ring again.
    fn set_last_ring(&mut self, g: &SurfaceGrid, steps: &Steps) {
        let n = g.nodes();
        let first = if g.rings.len() <= 1 { 0 } else { n - g.n_z };
        self.cols.set_nodes(g, self.level, first..n);
        self.shape.set_steps(steps);
    }

    /// The least feasible labelling of rings `0..rings` (at least 1), raised from `warm` (the
    /// answer does not depend on it: the least feasible labelling is unique, and propagation
    /// from any lower bound of it reaches it, module docs).
    fn least(&self, rings: usize, warm: Warm) -> Option<Vec<i64>> {
        let (cols, shape) = (&self.cols, &self.shape);
        let nodes = shape.nodes(rings);
        let (below, first) = match warm {
            // The prefix is a fixpoint among its own nodes: only its last ring gains neighbours
            // (or the vertical, when the prefix is the vertical alone).
            Warm::Prefix(p) => (p, p.len().min(nodes).saturating_sub(shape.n_z)),
            Warm::Below(b) => (b, 0),
        };
        let mut lab = Vec::with_capacity(nodes);
        for a in 0..nodes {
            let (lo, hi) = shape.range(a);
            let from = below.get(a).map_or(lo, |&w| w.max(lo));
            lab.push(cols.at_or_above(a, from).filter(|&l| l <= hi)?);
        }
        let mut queue: VecDeque<u32> = (first as u32..nodes as u32).collect();
        let mut queued = vec![false; nodes];
        queued[first..].iter_mut().for_each(|q| *q = true);
        // Raise each node to its least label that every neighbour can support from its current
        // lower bound up (min-closedness makes the fixpoint a solution: module docs).
        while let Some(a) = queue.pop_front() {
            let a = a as usize;
            queued[a] = false;
            let hi = shape.range(a).1;
            let mut l = lab[a];
            loop {
                let mut moved = false;
                let mut run_a = cols.run(a, l);
                for (b, k) in shape.neighbours(a, rings) {
                    // Fast path: the neighbour's own label supports l.
                    let lb = lab[b];
                    if (l - lb).abs() <= k {
                        let (r, t) = cols.run(b, lb);
                        if run_a.0 <= t && r <= run_a.1 {
                            continue;
                        }
                    }
                    let nl = cols.least_supported(a, l, b, lb, k, hi)?;
                    if nl != l {
                        l = nl;
                        run_a = cols.run(a, l);
                        moved = true;
                    }
                }
                if !moved {
                    break;
                }
            }
            if l != lab[a] {
                lab[a] = l;
                for (b, _) in shape.neighbours(a, rings) {
                    if !queued[b] {
                        queued[b] = true;
                        queue.push_back(b as u32);
                    }
                }
            }
        }
        Some(lab)
    }
}

/// Rings `0..k` of a grid with their least labelling at level `+∞`, and one ring more whose
/// inclination and costs are tried in turn (the reach's bisection,
/// [`crate::design::problem::WorkspaceProblem::reach`]): each try reads only the new ring and
/// raises the prefix's labelling, so it answers what
/// [`least_labelling`] of the extended grid answers.
pub struct ExtraRing {
    grid: SurfaceGrid,
    prefix_cells: usize,
    rate: f64,
    warm: Vec<i64>,
    propagation: Option<Propagation>,
}

impl ExtraRing {
    /// `prefix`: rings `0..k` (`k ≥ 1`); `warm`: their least labelling at level `+∞`
    /// ([`reach_rings`] returns it); `rate`: the rate limit (rad/rad) the steps are taken for.
    pub fn new(prefix: &SurfaceGrid, warm: Vec<i64>, rate: f64) -> Self {
        let mut grid = prefix.clone();
        let prefix_cells = grid.costs.len();
        grid.rings.push(f64::NAN);
        grid.costs
            .resize(prefix_cells + grid.n_z * grid.n_s, f64::INFINITY);
        let propagation = Propagation::new(&grid, &grid.steps(rate), f64::INFINITY);
        Self {
            grid,
            prefix_cells,
            rate,
            warm,
            propagation,
        }
    }

    /// Whether the grid with the extra ring at inclination `xi_x` (rad, beyond the prefix's
    /// last), its costs appended by `fill` (`n_z·n_s` of them, row-major `(j, s)`), admits a
    /// feasible labelling.
    pub fn admits(&mut self, xi_x: f64, fill: impl FnOnce(&mut Vec<f64>)) -> bool {
        self.grid.costs.truncate(self.prefix_cells);
        fill(&mut self.grid.costs);
        *self.grid.rings.last_mut().expect("the extra ring") = xi_x;
        let Some(p) = self.propagation.as_mut() else {
            return false;
        };
        assert_eq!(
            self.grid.costs.len(),
            self.prefix_cells + self.grid.n_z * self.grid.n_s,
            "the extra ring's costs"
        );
        p.set_last_ring(&self.grid, &self.grid.steps(self.rate));
        p.least(self.grid.rings.len(), Warm::Prefix(&self.warm))
            .is_some()
    }
}

/// Whether `labels` is a feasible labelling at `level` — every node admissible at cost `≤
/// level`, every neighbour pair within its step and joined by a staircase through admissible
/// cells — checked directly from the costs: the independent check of a result.
pub fn is_feasible(g: &SurfaceGrid, steps: &Steps, level: f64, labels: &[i64]) -> bool {
    if labels.len() != g.nodes() {
        return false;
    }
    let ok = |a: usize, l: i64| admissible_at(g.cost_at(a, l), level);
    let nodes_ok = (0..g.nodes()).all(|a| ok(a, labels[a]));
    let mut edges_ok = true;
    for_each_edge(g, |a, b, ring, radial| {
        let k = if radial {
            steps.radial[ring]
        } else {
            steps.along[ring]
        };
        let (la, lb) = (labels[a], labels[b]);
        // A staircase: up or down in a's column to some t, across, on in b's column.
        let (lo, hi) = (la.min(lb), la.max(lb));
        let stair = (lo..=hi).any(|t| {
            let in_a = (la.min(t)..=la.max(t)).all(|x| ok(a, x));
            let in_b = (lb.min(t)..=lb.max(t)).all(|x| ok(b, x));
            in_a && in_b
        });
        edges_ok &= (la - lb).abs() <= k && stair;
    });
    nodes_ok && edges_ok
}

/// The surface bound: the least level `≥ lower` and `< cap` at which a feasible labelling
/// exists, with the least labelling at that level; `None` if none exists below `cap` (pass
/// `f64::INFINITY` for the full answer; `None` then means no continuous admissible field at
/// all). `lower` is a known lower bound (the ring-wise bound, say), or `-∞`.
pub fn surface_bound(g: &SurfaceGrid, steps: &Steps, lower: f64, cap: f64) -> Option<Surface> {
    let candidate = |v: &f64| v.is_finite() && *v >= lower && *v < cap;
    // First the top level (the largest candidate): infeasible there, infeasible everywhere
    // below the cap, decided by one propagation and no sort. Feasible, its least labelling is
    // below the least labelling of every lower level (whose feasible labellings are feasible at
    // the top), so every later propagation starts from the least labelling of the lowest level
    // found feasible so far.
    let top = g
        .costs
        .iter()
        .copied()
        .filter(candidate)
        .max_by(f64::total_cmp)?;
    let rings = g.rings.len();
    let at_top = Propagation::new(g, steps, top)?.least(rings, Warm::Below(&[]))?;
    let mut levels: Vec<f64> = g.costs.iter().copied().filter(candidate).collect();
    levels.sort_unstable_by(f64::total_cmp);
    levels.dedup();
    let n = levels.len();
    let mut known = at_top;
    let feasible = |level: f64, known: &[i64]| {
        if level == top {
            // Only the doubling reaches the top, and only before it found any level feasible.
            return Some(known.to_vec());
        }
        Propagation::new(g, steps, level)?.least(rings, Warm::Below(known))
    };
    // The bound is usually at or just above `lower` (the ring-wise bound): search upward from
    // the bottom with doubling strides, then bisect the last stride. Invariant of the
    // bisection: infeasible at levels[lo − 1] (or lo = 0), feasible at levels[hi], whose least
    // labelling is `known`.
    let (mut lo, mut stride) = (0usize, 1usize);
    let mut hi = loop {
        let at = (lo + stride - 1).min(n - 1);
        if let Some(l) = feasible(levels[at], &known) {
            known = l;
            break at;
        }
        lo = at + 1;
        stride *= 2;
    };
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        match feasible(levels[mid], &known) {
            Some(l) => {
                hi = mid;
                known = l;
            }
            None => lo = mid + 1,
        }
    }
    Some(Surface {
        level: levels[hi],
        labels: known,
    })
}

/// The number of rings, counted from the vertical, that admit a feasible labelling at level
/// `+∞` (every node merely admissible): `k` means rings `0..k` do and rings `0..=k` do not (0 if
/// the vertical has no admissible torsion), with the least labelling of rings `0..k` (empty for
/// 0). Feasibility of a prefix implies that of every shorter prefix, so the rings are added one
/// at a time, each prefix's labelling raised from the last.
pub fn reach_rings(g: &SurfaceGrid, steps: &Steps) -> (usize, Vec<i64>) {
    let Some(p) = Propagation::new(g, steps, f64::INFINITY) else {
        return (0, Vec::new());
    };
    let mut lab = Vec::new();
    for n in 1..=g.rings.len() {
        match p.least(n, Warm::Prefix(&lab)) {
            Some(l) => lab = l,
            None => return (n - 1, lab),
        }
    }
    (g.rings.len(), lab)
}

/// A smoother labelling at `level` from a feasible one: Gauss–Seidel sweeps that move each node
/// to the admissible label nearest its neighbours' mean that stays compatible with every
/// neighbour, so every step keeps the labelling feasible. For fitting a smooth field through
/// the discrete optimum (the least labelling hugs its walls).
pub fn smooth_labelling(
    g: &SurfaceGrid,
    steps: &Steps,
    level: f64,
    labels: &[i64],
    sweeps: usize,
) -> Vec<i64> {
    if g.rings.is_empty() || g.n_z == 0 || g.n_s == 0 {
        return labels.to_vec();
    }
    let shape = Shape::new(g, steps);
    let rings = g.rings.len();
    let cols = Columns::new(g, level);
    let mut lab = labels.to_vec();
    for _ in 0..sweeps {
        let mut moved = false;
        for a in 0..lab.len() {
            let count = shape.neighbours(a, rings).count();
            if count == 0 {
                continue;
            }
            let (mut lo, mut hi) = shape.range(a);
            let mut sum = 0i64;
            for (b, k) in shape.neighbours(a, rings) {
                let lb = lab[b];
                lo = lo.max(lb - k);
                hi = hi.min(lb + k);
                sum += lb;
            }
            let target = (sum as f64 / count as f64).round() as i64;
            let fits = |x: i64| {
                cols.at_or_above(a, x) == Some(x)
                    && shape
                        .neighbours(a, rings)
                        .all(|(b, k)| cols.compatible(a, x, b, lab[b], k))
            };
            // The nearest label to the target that fits, if nearer than the current one (which
            // always fits).
            let cur = lab[a];
            let pick = (0..(cur - target).abs().min((hi - lo).max(0) + 1))
                .flat_map(|d| [target - d, target + d])
                .find(|&x| x >= lo && x <= hi && fits(x))
                .unwrap_or(cur);
            if pick != cur {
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
    use crate::design::torus::{min_level_with_cycle, TorusGrid};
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
        assert_eq!(reach_rings(&g, &steps).0, 3);
        // Even without a rate limit no field may jump the wall between the bands.
        let free = g.steps(f64::INFINITY);
        assert!(surface_bound(&g, &free, f64::NEG_INFINITY, f64::INFINITY).is_none());
        // A bridge on ring 2 (every torsion admissible at cost 5) lets a field cross there.
        let bridged = SurfaceGrid::from_fn(
            rings,
            n_z,
            n_s,
            |i, _, s| {
                if i == 2 {
                    5.0
                } else {
                    band(i, s)
                }
            },
        );
        let s = surface_bound(&bridged, &free, f64::NEG_INFINITY, f64::INFINITY).unwrap();
        assert_eq!(s.level, 5.0);
        assert!(is_feasible(&bridged, &free, 5.0, &s.labels));
    }

    /// A band whose centre drifts with the direction: the loop must follow it along the ring,
    /// at a rate the limit allows or not.
    #[test]
    fn rate_limit_decides_whether_a_drifting_band_is_followed() {
        let (n_z, n_s) = (12, 48);
        let rings = vec![0.0, 0.5, 1.0];
        let g = SurfaceGrid::from_fn(rings, n_z, n_s, |i, j, s| {
            // Ring i: admissible torsion band centred on 3·i·sin(xi_z) labels.
            let centre = (3.0 * i as f64 * (TAU * j as f64 / n_z as f64).sin()).round() as i64;
            let d = (s as i64 - centre)
                .rem_euclid(48)
                .min((centre - s as i64).rem_euclid(48));
            if d == 0 {
                1.0
            } else if d <= 2 {
                2.0
            } else {
                f64::INFINITY
            }
        });
        let tight = g.steps(0.2);
        let loose = g.steps(4.0);
        // At level 1 only the band's centre line is admissible, and its steps between directions
        // and rings jump walls; at level 2 the band is 5 labels wide and the runs meet.
        let b = surface_bound(&g, &loose, f64::NEG_INFINITY, f64::INFINITY).unwrap();
        assert_eq!(b.level, 2.0);
        assert!(is_feasible(&g, &loose, 2.0, &b.labels));
        // A tight rate cannot follow the drift at all (ring 1 must then be constant).
        assert!(surface_bound(&g, &tight, f64::NEG_INFINITY, f64::INFINITY).is_none());
        assert!(g.rate_of(&b.labels) <= 4.0 * 1.5);
    }

    /// Costs uniform in `[0, 10)` on `rings` (rad) × `n_z` × `n_s`, each cell forbidden with
    /// probability `forbidden`.
    fn spotted_grid(
        rng: &mut rand_chacha::ChaCha8Rng,
        rings: Vec<f64>,
        [n_z, n_s]: [usize; 2],
        forbidden: f64,
    ) -> SurfaceGrid {
        SurfaceGrid::from_fn(rings, n_z, n_s, |_, _, _| {
            if rng.gen_bool(forbidden) {
                f64::INFINITY
            } else {
                rng.gen_range(0.0..10.0)
            }
        })
    }

    /// `n_r` rings `spacing` apart (rad) from the vertical.
    fn even_rings(n_r: usize, spacing: f64) -> Vec<f64> {
        (0..n_r).map(|i| spacing * i as f64).collect()
    }

    /// On random grids the surface bound is at least every ring's least (1, 0)-loop
    /// level (4-connected cycles on the ring's own costs), and its labelling is feasible on
    /// the original costs.
    #[test]
    fn surface_is_at_least_the_ring_wise_bound() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut compared = 0;
        for case in 0..200 {
            let (n_r, n_z, n_s) = [(3, 6, 12), (4, 8, 16), (2, 5, 10)][case % 3];
            let g = spotted_grid(&mut rng, even_rings(n_r, 0.4), [n_z, n_s], 0.25);
            let steps = g.steps(rng.gen_range(0.5..6.0));
            let Some(s) = surface_bound(&g, &steps, f64::NEG_INFINITY, f64::INFINITY) else {
                continue;
            };
            assert!(is_feasible(&g, &steps, s.level, &s.labels), "case {case}");
            for i in 1..n_r {
                let t = TorusGrid::from_fn(n_z, n_s, |j, k| g.costs[(i * n_z + j) * n_s + k]);
                let ring = min_level_with_cycle(&t, (1, 0)).expect("a surface has a loop per ring");
                assert!(
                    ring <= s.level,
                    "case {case} ring {i}: {ring} > {}",
                    s.level
                );
                compared += 1;
            }
        }
        assert!(compared > 20, "only {compared} rings compared");
    }

    /// A random grid whose rings are spaced unevenly and whose share of forbidden cells is
    /// itself random (10–60 %), so that prefixes stop being feasible at different rings.
    fn uneven_grid(
        rng: &mut rand_chacha::ChaCha8Rng,
        n_r: usize,
        n_z: usize,
        n_s: usize,
    ) -> SurfaceGrid {
        let mut x = 0.0;
        let rings = (0..n_r)
            .map(|i| {
                if i > 0 {
                    x += rng.gen_range(0.05..0.4);
                }
                x
            })
            .collect();
        let forbidden = rng.gen_range(0.1..0.6);
        spotted_grid(rng, rings, [n_z, n_s], forbidden)
    }

    /// The rings added one at a time, each labelling raised from the last, give what a fresh
    /// propagation of each prefix gives: the same reach and, at the reach, the same least
    /// labelling; and a replaced last ring answers as a fresh propagation of the extended grid.
    #[test]
    fn warm_propagation_equals_fresh_propagation() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(29);
        let (mut partial, mut full, mut extra_yes, mut extra_no) = (0, 0, 0, 0);
        for case in 0..300 {
            let (n_r, n_z, n_s) =
                [(5, 6, 12), (6, 8, 16), (4, 2, 10), (3, 1, 8), (6, 5, 70)][case % 5];
            let g = uneven_grid(&mut rng, n_r, n_z, n_s);
            let rate = rng.gen_range(0.3..6.0);
            let steps = g.steps(rate);
            let fresh = |n: usize| least_labelling(&g.prefix(n - 1), &steps, f64::INFINITY);
            let want = (1..=n_r).take_while(|&n| fresh(n).is_some()).count();
            let (k, labels) = reach_rings(&g, &steps);
            assert_eq!(k, want, "case {case}");
            if k == 0 {
                assert!(labels.is_empty());
                continue;
            }
            assert_eq!(Some(labels.clone()), fresh(k), "case {case}");
            if k == n_r {
                full += 1;
                continue;
            }
            partial += 1;
            // The extra ring at several inclinations between rings k − 1 and k, with new costs.
            let prefix = g.prefix(k - 1);
            let mut probe = ExtraRing::new(&prefix, labels, rate);
            for _ in 0..3 {
                let x = rng.gen_range(g.rings[k - 1]..g.rings[k]);
                let ring: Vec<f64> = (0..n_z * n_s)
                    .map(|_| {
                        if rng.gen_bool(0.4) {
                            f64::INFINITY
                        } else {
                            1.0
                        }
                    })
                    .collect();
                let mut h = prefix.clone();
                h.rings.push(x);
                h.costs.extend_from_slice(&ring);
                let want = least_labelling(&h, &h.steps(rate), f64::INFINITY).is_some();
                let got = probe.admits(x, |c| c.extend_from_slice(&ring));
                assert_eq!(got, want, "case {case} at {x}");
                if want {
                    extra_yes += 1;
                } else {
                    extra_no += 1;
                }
            }
        }
        assert!(
            partial > 30 && full > 10 && extra_yes > 10 && extra_no > 10,
            "cases: {partial} partial, {full} full, extra ring {extra_yes} yes / {extra_no} no"
        );
    }

    /// The surface bound, with its top-level test first and each propagation raised from the
    /// last feasible level's labelling, equals the least level a scan of every level with a
    /// fresh propagation finds, and its labelling that level's least labelling; with and
    /// without a lower bound and a cap.
    #[test]
    fn surface_bound_equals_a_scan_of_fresh_propagations() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(31);
        let (mut some, mut none) = (0, 0);
        for case in 0..200 {
            let (n_r, n_z, n_s) = [(4, 6, 12), (3, 8, 16), (5, 3, 10)][case % 3];
            let g = spotted_grid(&mut rng, even_rings(n_r, 0.3), [n_z, n_s], 0.15);
            let steps = g.steps(rng.gen_range(0.5..8.0));
            let (lower, cap) = match case % 4 {
                0 => (f64::NEG_INFINITY, f64::INFINITY),
                1 => (rng.gen_range(0.0..5.0), f64::INFINITY),
                2 => (f64::NEG_INFINITY, rng.gen_range(3.0..10.0)),
                _ => (rng.gen_range(0.0..3.0), rng.gen_range(5.0..10.0)),
            };
            let mut levels: Vec<f64> = g
                .costs
                .iter()
                .copied()
                .filter(|v| v.is_finite() && *v >= lower && *v < cap)
                .collect();
            levels.sort_by(f64::total_cmp);
            levels.dedup();
            let want = levels.iter().find_map(|&c| {
                least_labelling(&g, &steps, c).map(|labels| Surface { level: c, labels })
            });
            let got = surface_bound(&g, &steps, lower, cap);
            assert_eq!(got, want, "case {case}");
            if got.is_some() {
                some += 1;
            } else {
                none += 1;
            }
        }
        assert!(some > 30 && none > 30, "{some} bounds, {none} without");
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
