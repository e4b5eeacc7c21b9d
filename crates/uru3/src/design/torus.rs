//! Bottleneck (minimax) levels on a periodic 2-D grid — pure algorithms, no mechanism knowledge.
//!
//! A [`TorusGrid`] holds a cost `c(j, s)` sampled on an `n_z × n_s` grid that is periodic in both
//! indices (a discrete torus). In the workspace application one grid is one ring (fixed
//! inclination): `j ∈ 0..n_z` is the tilt-direction index (angle `2πj/n_z`) and `s ∈ 0..n_s` the
//! torsion index (angle `2πs/n_s`). Everything here is unit-free: a *level* is a value of the cost
//! itself. The value `f64::INFINITY` marks a forbidden cell (singular, margin violated); NaN is
//! never meant to occur and is treated as forbidden as well. `−∞` is an ordinary (admissible)
//! value.
//!
//! # Homology classes
//!
//! A closed walk on the grid has a class `(a, b) ∈ Z²` = (net turns in `z`, net turns in `s`):
//! a step from `j = n_z − 1` to `j = 0` counts `+1` turn in `z`, the reverse step `−1`, all other
//! steps `0`; likewise for `s` across `s = n_s − 1 ↔ 0`. A continuous field over a ring is a loop
//! of class `(1, 0)`: once around in tilt direction, no net torsion turn.
//!
//! # The three levels
//!
//! | function | loops considered |
//! | --- | --- |
//! | [`pointwise_level`] | none: every column separately (`max_j min_s c`) |
//! | [`min_level_with_cycle`] | any closed walk of the given class in the 4-neighbour grid graph |
//! | [`bottleneck_graph_loop`] | graphs over `z` (one torsion per column), at most `max_step` torsion cells between consecutive columns, zero net torsion turn |
//!
//! Relations (all proved in the function docs and checked by the tests):
//!
//! * `pointwise_level ≤ min_level_with_cycle(·, (1, q))` for every `q`, and
//!   `pointwise_level ≤ bottleneck_graph_loop(·, m).level` for every `m` — such loops meet every
//!   column.
//! * `min_level_with_cycle(·, (1, 0)) ≤ bottleneck_graph_loop(·, 0).level` — with `max_step = 0`
//!   the graph loop is a grid row, a 4-connected `(1, 0)` cycle.
//! * `bottleneck_graph_loop(·, m).level` is non-increasing in `m` and equals `pointwise_level`
//!   once `m ≥ n_s − 1`.
//! * For `max_step ≥ 1` there is **no** general order between `min_level_with_cycle(·, (1, 0))`
//!   and the graph-loop level: a graph loop may step diagonally from `(j, s)` to `(j + 1, s ± 1)`,
//!   which is not a 4-neighbour move, so it can pass where no 4-connected cycle does (see the
//!   diagonal-valley and forced-excursion tests), while a 4-connected cycle may go back and forth
//!   in `z`, which no graph loop can.

use std::collections::VecDeque;

/// `true` for an admissible (not forbidden) cost: everything below `+∞`. NaN is not admissible.
fn admissible(v: f64) -> bool {
    v < f64::INFINITY
}

/// A cost sampled on a periodic `n_z × n_s` grid (a discrete torus).
///
/// `values` is row-major: cell `(j, s)` is `values[j * n_s + s]`, `j ∈ 0..n_z` (tilt direction,
/// periodic) and `s ∈ 0..n_s` (torsion, periodic). `f64::INFINITY` means forbidden. Values should
/// never be NaN; a NaN is treated as forbidden (`+∞`). `values.len()` should equal `n_z · n_s`;
/// if it is shorter the missing cells are forbidden, surplus entries are ignored, so no function
/// of this module panics on a malformed grid.
#[derive(Debug, Clone, PartialEq)]
pub struct TorusGrid {
    /// Number of tilt-direction samples (`j` axis, periodic; angle `2πj/n_z`).
    pub n_z: usize,
    /// Number of torsion samples (`s` axis, periodic; angle `2πs/n_s`).
    pub n_s: usize,
    /// Row-major costs, `values[j * n_s + s]`; `+∞` = forbidden.
    pub values: Vec<f64>,
}

impl TorusGrid {
    /// Samples `f(j, s)` for `j ∈ 0..n_z`, `s ∈ 0..n_s` into a row-major grid.
    ///
    /// `f` is called once per cell, in storage order (`j` outer, `s` inner). Allocates
    /// `n_z · n_s` values; an empty grid (either size 0) is returned without calling `f`.
    ///
    /// ```
    /// use uru3::design::torus::TorusGrid;
    /// let g = TorusGrid::from_fn(3, 4, |j, s| (10 * j + s) as f64);
    /// assert_eq!(g.values.len(), 12);
    /// assert_eq!(g.value(2, 1), 21.0);
    /// ```
    pub fn from_fn<F>(n_z: usize, n_s: usize, mut f: F) -> Self
    where
        F: FnMut(usize, usize) -> f64,
    {
        let mut values = Vec::new();
        if n_z > 0 && n_s > 0 {
            if let Some(n) = n_z.checked_mul(n_s) {
                // A failed reservation only means the pushes below grow the vector themselves.
                let _ = values.try_reserve_exact(n);
            }
            for j in 0..n_z {
                for s in 0..n_s {
                    values.push(f(j, s));
                }
            }
        }
        Self { n_z, n_s, values }
    }

    /// The cost of cell `(j, s)` as the algorithms see it.
    ///
    /// Returns `f64::INFINITY` (forbidden) for NaN, for indices out of range (`j ≥ n_z` or
    /// `s ≥ n_s`; indices are *not* wrapped) and for cells missing from a short `values`.
    /// O(1).
    pub fn value(&self, j: usize, s: usize) -> f64 {
        if j >= self.n_z || s >= self.n_s {
            return f64::INFINITY;
        }
        self.index(j, s).map_or(f64::INFINITY, |i| self.cost(i))
    }

    /// Storage index of an in-range cell `(j, s)` if it is stored.
    fn index(&self, j: usize, s: usize) -> Option<usize> {
        j.checked_mul(self.n_s)?
            .checked_add(s)
            .filter(|&i| i < self.values.len())
    }

    /// The cost stored at index `i` (NaN and missing → `+∞`).
    fn cost(&self, i: usize) -> f64 {
        match self.values.get(i) {
            Some(&v) if !v.is_nan() => v,
            _ => f64::INFINITY,
        }
    }

    /// Number of stored cells: `min(values.len(), n_z · n_s)`. Every index below it is a cell
    /// `(i / n_s, i % n_s)` with `i / n_s < n_z`.
    fn stored_cells(&self) -> usize {
        if self.n_z == 0 || self.n_s == 0 {
            return 0;
        }
        self.n_z
            .checked_mul(self.n_s)
            .map_or(self.values.len(), |n| n.min(self.values.len()))
    }

    /// The stored part of column `j` (raw values, possibly shorter than `n_s`).
    fn column(&self, j: usize) -> &[f64] {
        if j >= self.n_z {
            return &[];
        }
        let Some(start) = j.checked_mul(self.n_s) else {
            return &[];
        };
        let end = start.saturating_add(self.n_s).min(self.values.len());
        self.values.get(start..end).unwrap_or(&[])
    }

    /// The four 4-neighbour edges of cell `(j, s)`: the neighbour's storage index (`None` if it
    /// is not stored) and the edge's displacement in turn units, `(±1, 0)` / `(0, ±1)` when the
    /// edge crosses the `z` / `s` seam and `(0, 0)` otherwise. With `n = 1` a neighbour is the
    /// cell itself; with `n = 2` both neighbours in that direction are the same cell through two
    /// different edges, one of which crosses the seam.
    fn neighbours(&self, j: usize, s: usize) -> [(Option<usize>, [i64; 2]); 4] {
        let (n_z, n_s) = (self.n_z, self.n_s);
        let up_z = if j + 1 == n_z {
            (0, [1, 0])
        } else {
            (j + 1, [0, 0])
        };
        let down_z = if j == 0 {
            (n_z - 1, [-1, 0])
        } else {
            (j - 1, [0, 0])
        };
        let up_s = if s + 1 == n_s {
            (0, [0, 1])
        } else {
            (s + 1, [0, 0])
        };
        let down_s = if s == 0 {
            (n_s - 1, [0, -1])
        } else {
            (s - 1, [0, 0])
        };
        [
            (self.index(up_z.0, s), up_z.1),
            (self.index(down_z.0, s), down_z.1),
            (self.index(j, up_s.0), up_s.1),
            (self.index(j, down_s.0), down_s.1),
        ]
    }
}

/// `gcd(|a|, |b|) ≥ 0`.
fn gcd(a: i128, b: i128) -> i128 {
    let (mut a, mut b) = (a.abs(), b.abs());
    while b != 0 {
        (a, b) = (b, a % b);
    }
    a
}

/// Extended Euclid: `(g, p, q)` with `p·a + q·b = g = gcd(a, b) ≥ 0`.
fn ext_gcd(a: i128, b: i128) -> (i128, i128, i128) {
    let (mut r0, mut r1) = (a, b);
    let (mut p0, mut p1) = (1, 0);
    let (mut q0, mut q1) = (0, 1);
    while r1 != 0 {
        let k = r0 / r1;
        (r0, r1) = (r1, r0 - k * r1);
        (p0, p1) = (p1, p0 - k * p1);
        (q0, q1) = (q1, q0 - k * q1);
    }
    if r0 < 0 {
        (-r0, -p0, -q0)
    } else {
        (r0, p0, q0)
    }
}

/// A subgroup of `Z²` in Hermite normal form: generated by the rows `(a, b)` and `(0, c)` with
/// `a ≥ 0`, `c ≥ 0`, `b = 0` when `a = 0`, and `0 ≤ b < c` when `c > 0`. The form is unique, so
/// equal subgroups compare equal. `Default` is the trivial subgroup `{0}`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
struct Lattice {
    a: i128,
    b: i128,
    c: i128,
}

impl Lattice {
    /// Adds the generator `(x, y)` (integer row reduction with extended gcd).
    fn insert(&mut self, x: i128, y: i128) {
        if x == 0 && y == 0 {
            return;
        }
        let (g, p, q) = ext_gcd(self.a, x);
        if g == 0 {
            // a = x = 0 (and b = 0): only the second coordinate is generated.
            self.c = gcd(self.c, y);
        } else {
            // [[p, q], [x/g, −a/g]] is unimodular: it maps rows (a, b), (x, y) to (g, ·), (0, ·).
            let b = p * self.b + q * y;
            let eliminated = (x / g) * self.b - (self.a / g) * y;
            self.a = g;
            self.b = b;
            self.c = gcd(self.c, eliminated);
        }
        if self.c != 0 {
            self.b = self.b.rem_euclid(self.c);
        }
    }

    /// Replaces `self` by the subgroup generated by `self ∪ other`.
    fn merge(&mut self, other: &Lattice) {
        self.insert(other.a, other.b);
        self.insert(0, other.c);
    }

    /// Is `(x, y)` in the subgroup? `(x, y) = k·(a, b) + l·(0, c)` iff `a | x` (`x = 0` when
    /// `a = 0`) and `c | y − (x/a)·b` (equality when `c = 0`).
    fn contains(&self, x: i128, y: i128) -> bool {
        let rest = if self.a == 0 {
            if x != 0 {
                return false;
            }
            y
        } else {
            if x.rem_euclid(self.a) != 0 {
                return false;
            }
            y - (x / self.a) * self.b
        };
        if self.c == 0 {
            rest == 0
        } else {
            rest.rem_euclid(self.c) == 0
        }
    }
}

/// Union-find over grid cells where every cell knows its lift offset (in turn units, `Z²`)
/// relative to its parent, and every root the subgroup of cycle classes of its component.
struct Components {
    parent: Vec<usize>,
    /// `φ(v) − φ(parent(v))` for a fixed lift `φ` of each component to the universal cover.
    offset: Vec<[i64; 2]>,
    size: Vec<usize>,
    lattice: Vec<Lattice>,
}

impl Components {
    fn new(n: usize) -> Self {
        Self {
            parent: (0..n).collect(),
            offset: vec![[0, 0]; n],
            size: vec![1; n],
            lattice: vec![Lattice::default(); n],
        }
    }

    /// Root of `v` and `φ(v) − φ(root)`, with path compression (iterative).
    fn find(&mut self, v: usize) -> (usize, [i64; 2]) {
        let mut root = v;
        let mut total = [0i64; 2];
        while self.parent[root] != root {
            let o = self.offset[root];
            total = [total[0] + o[0], total[1] + o[1]];
            root = self.parent[root];
        }
        // Second pass: point every node of the path at the root with its full offset.
        let mut x = v;
        let mut rest = total;
        while self.parent[x] != x {
            let next = self.parent[x];
            let o = self.offset[x];
            self.parent[x] = root;
            self.offset[x] = rest;
            rest = [rest[0] - o[0], rest[1] - o[1]];
            x = next;
        }
        (root, total)
    }

    /// Processes the edge `v → u` whose lift displacement is `delta = φ(u) − φ(v)`: merges the two
    /// components (union by size), or records the closed cycle's class if they already coincide.
    fn join(&mut self, v: usize, u: usize, delta: [i64; 2]) {
        let (rv, ov) = self.find(v);
        let (ru, ou) = self.find(u);
        if rv == ru {
            let class = [ov[0] + delta[0] - ou[0], ov[1] + delta[1] - ou[1]];
            self.lattice[rv].insert(i128::from(class[0]), i128::from(class[1]));
            return;
        }
        // φ(ru) − φ(rv) = (φ(u) − ou) − (φ(v) − ov).
        let d = [delta[0] - ou[0] + ov[0], delta[1] - ou[1] + ov[1]];
        let (child, root, child_offset) = if self.size[rv] < self.size[ru] {
            (rv, ru, [-d[0], -d[1]])
        } else {
            (ru, rv, d)
        };
        self.parent[child] = root;
        self.offset[child] = child_offset;
        self.size[root] += self.size[child];
        let child_lattice = self.lattice[child];
        self.lattice[root].merge(&child_lattice);
    }
}

/// The smallest level `c` such that the cells with cost `≤ c` contain a closed walk of homology
/// class `class = (turns in z, turns in s)` in the 4-neighbour grid graph, periodic in both
/// directions; `None` if even all admissible cells together contain none (also for an empty
/// grid).
///
/// The result is always one of the grid's values. Class `(0, 0)` is realised by the trivial walk,
/// so it yields the smallest admissible value. Classes are taken as elements of the cycle
/// subgroup of a component, so e.g. `(2, 0)` is found wherever `(1, 0)` is; `(a, b)` and
/// `(−a, −b)` give the same level. Cells of a 1-wide direction have a self-loop edge that crosses
/// the seam; with 2 cells in a direction both parallel edges count (one of them closes a cycle).
///
/// Algorithm: admissible cells are added in order of increasing cost to a union-find whose nodes
/// store their lift offset (`Z²`, turn units) relative to their parent; path compression
/// accumulates offsets, union is by size. An edge to an already-added neighbour carries the seam
/// displacement; if both ends already share a component, the offset mismatch is a cycle class and
/// joins that component's subgroup (kept in 2×2 Hermite normal form; merging components merges
/// generators). After each cell the level is reported as soon as its component's subgroup
/// contains `class`.
///
/// Complexity: O(N log N) for the sort plus O(N α(N)) union-find work with an O(log N) gcd per
/// cycle-closing edge, N = `n_z · n_s`; about 90 bytes of memory per cell.
///
/// ```
/// use uru3::design::torus::{min_level_with_cycle, TorusGrid};
/// // A cheap row at s = 1 (cost 1) and expensive elsewhere (cost 5).
/// let g = TorusGrid::from_fn(4, 3, |_, s| if s == 1 { 1.0 } else { 5.0 });
/// assert_eq!(min_level_with_cycle(&g, (1, 0)), Some(1.0));
/// assert_eq!(min_level_with_cycle(&g, (0, 1)), Some(5.0));
/// ```
pub fn min_level_with_cycle(grid: &TorusGrid, class: (i64, i64)) -> Option<f64> {
    min_level_with_cycle_below(grid, class, f64::INFINITY)
}

/// [`min_level_with_cycle`] when only levels below `cap` matter: `None` also when the level is
/// `≥ cap`. Cells at or above the cap are never sorted, so a tight cap (the best bound found so
/// far, in a search) saves most of the work.
///
/// ```
/// use uru3::design::torus::{min_level_with_cycle_below, TorusGrid};
/// let g = TorusGrid::from_fn(4, 3, |_, s| if s == 1 { 1.0 } else { 5.0 });
/// assert_eq!(min_level_with_cycle_below(&g, (0, 1), 6.0), Some(5.0));
/// assert_eq!(min_level_with_cycle_below(&g, (0, 1), 5.0), None);
/// ```
pub fn min_level_with_cycle_below(grid: &TorusGrid, class: (i64, i64), cap: f64) -> Option<f64> {
    let cells = (0..grid.stored_cells()).map(|i| (i, grid.cost(i)));
    min_level_with_cycle_of(grid, cells, class, cap)
}

/// [`min_level_with_cycle_below`] on the torus of `shape`'s size whose admissible cells are
/// `cells` = `(cell, cost)`, in any order (the others, and costs that are not admissible or
/// not below `cap`, count as forbidden). The costs of `shape` are not read: a search over
/// several subsets of one grid passes each subset without building a grid for it.
pub fn min_level_with_cycle_of(
    shape: &TorusGrid,
    cells: impl IntoIterator<Item = (usize, f64)>,
    class: (i64, i64),
    cap: f64,
) -> Option<f64> {
    // Sort by the cost's bits: admissible costs are not NaN, and the bits of non-negative
    // doubles order like the doubles (negative ones are mapped so that the whole line orders as
    // by `total_cmp`). Ties may come in any order: the level is the cost at which the class
    // first appears, which does not depend on it.
    let key = |v: f64| {
        let b = v.to_bits();
        if b >> 63 == 1 {
            !b
        } else {
            b | (1 << 63)
        }
    };
    let n = shape.stored_cells();
    // A heap, not a sort: the class usually appears long before the last cell, and building
    // the heap is linear, each cell taken from it logarithmic.
    let mut order: std::collections::BinaryHeap<std::cmp::Reverse<(u64, usize)>> = cells
        .into_iter()
        .filter(|&(i, c)| i < n && admissible(c) && c < cap)
        .map(|(i, c)| std::cmp::Reverse((key(c), i)))
        .collect();
    let in_order = std::iter::from_fn(move || order.pop().map(|std::cmp::Reverse(e)| e));
    min_level_with_cycle_in_order(shape, in_order.map(|(k, i)| (i, unkey(k))), class)
}

/// Whether the admissible cells `cells` = `(cell, cost)` of a torus of `shape`'s size, taken
/// together, contain a cycle of class `class` (`min_level_with_cycle_of(…, ∞).is_some()`,
/// without sorting: components only merge and their cycle groups only grow, so the order in
/// which cells are added does not change the answer).
pub fn has_cycle_of(
    shape: &TorusGrid,
    cells: impl IntoIterator<Item = (usize, f64)>,
    class: (i64, i64),
) -> bool {
    let cells = cells.into_iter().filter(|&(_, c)| admissible(c));
    min_level_with_cycle_in_order(shape, cells, class).is_some()
}

/// The inverse of the sort key of [`min_level_with_cycle_of`].
fn unkey(k: u64) -> f64 {
    f64::from_bits(if k >> 63 == 1 { k & !(1 << 63) } else { !k })
}

/// [`min_level_with_cycle`] over the cells `cells` = `(cell, cost)` of `grid`'s shape, given
/// in non-decreasing cost (the others count as forbidden): the cost of the cell at which the
/// component containing it first contains `class`, or `None`.
fn min_level_with_cycle_in_order(
    grid: &TorusGrid,
    cells: impl IntoIterator<Item = (usize, f64)>,
    class: (i64, i64),
) -> Option<f64> {
    let n = grid.stored_cells();
    let target = (i128::from(class.0), i128::from(class.1));
    let mut added = vec![false; n];
    let mut components = Components::new(n);
    for (v, cost) in cells {
        if v >= n {
            continue;
        }
        added[v] = true;
        let (j, s) = (v / grid.n_s, v % grid.n_s);
        for (neighbour, delta) in grid.neighbours(j, s) {
            if let Some(u) = neighbour.filter(|&u| added[u]) {
                components.join(v, u, delta);
            }
        }
        let (root, _) = components.find(v);
        if components.lattice[root].contains(target.0, target.1) {
            return Some(cost);
        }
    }
    None
}

/// `max_j min_s c(j, s)`: the level below which some tilt direction has no admissible torsion at
/// all; `None` if some column is entirely forbidden or the grid is empty.
///
/// It is a lower bound of every loop level that meets every column:
/// `pointwise_level ≤ min_level_with_cycle(grid, (1, q))` for every `q` and
/// `pointwise_level ≤ bottleneck_graph_loop(grid, m).level` for every `m`. O(N).
///
/// ```
/// use uru3::design::torus::{pointwise_level, TorusGrid};
/// let g = TorusGrid::from_fn(3, 2, |j, s| (j + s) as f64);
/// assert_eq!(pointwise_level(&g), Some(2.0)); // column 2 has costs 2 and 3
/// ```
pub fn pointwise_level(grid: &TorusGrid) -> Option<f64> {
    if grid.n_z == 0 || grid.n_s == 0 {
        return None;
    }
    let mut level = f64::NEG_INFINITY;
    for j in 0..grid.n_z {
        let column_min = grid
            .column(j)
            .iter()
            .copied()
            .filter(|&v| admissible(v))
            .min_by(f64::total_cmp)?;
        level = level.max(column_min);
    }
    Some(level)
}

/// A closed loop that is a graph over `z`: one torsion cell per tilt-direction column.
#[derive(Debug, Clone, PartialEq)]
pub struct GraphLoop {
    /// The loop's level: the largest cost along it, `max_j c(j, s[j])`.
    pub level: f64,
    /// The torsion index of each column, `s[j] ∈ 0..n_s`, `s.len() == n_z`.
    pub s: Vec<usize>,
    /// The unwrapped torsion index of each column: `lift[j] ≡ s[j] (mod n_s)`,
    /// `|lift[j + 1] − lift[j]| ≤ max_step`, and the closing step satisfies
    /// `|lift[0] − lift[n_z − 1]| ≤ max_step` literally (not modulo `n_s`), which is what zero
    /// net torsion turn means. Normalised so that `lift[0] = s[0] ∈ 0..n_s`.
    pub lift: Vec<i64>,
}

/// The minimax loop that is a graph over `z`: one torsion per column, at most `max_step` torsion
/// cells between consecutive columns (including the closing step from column `n_z − 1` back to
/// column 0), zero net turn in `s`, minimising the largest cost along it. `None` if no such loop
/// exists at any finite level (also for an empty grid).
///
/// The level is exact and is one of the grid's values. `max_step ≥ n_s − 1` is as good as
/// unlimited: every choice of one cell per column then closes with zero net turn using steps of
/// at most `n_s − 1` cells, so the level equals [`pointwise_level`]; the search uses
/// `min(max_step, n_s − 1)`. The level is non-increasing in `max_step` and at least
/// `pointwise_level`; for `max_step = 0` the loop is a grid row, so the level is at least
/// `min_level_with_cycle(grid, (1, 0))`. For `max_step ≥ 1` it can be *below* that 4-connected
/// cycle level, because a graph loop may step diagonally (see the module docs).
///
/// The returned loop is deterministic: among all optimal loops with steps at most
/// `min(max_step, n_s − 1)` and `lift[0] ∈ 0..n_s`, it is the pointwise greatest (the set of such
/// loops is closed under pointwise max).
///
/// Algorithm: binary search over the sorted distinct admissible values at or above
/// [`pointwise_level`]. Feasibility of a threshold `t` is a constraint problem on a cycle:
/// integers `L_j` with `L_j mod n_s` allowed in column `j` and `|L_{j+1} − L_j| ≤ m` cyclically.
/// It is decided exactly by *top pruning*: start from the upper bounds
/// `h_j = n_s − 1 + m·min(j, n_z − j)` (snapped down to allowed lifts) and repeatedly lower an
/// `h_j` that has no support `≤ h_{j±1}` within `m` in a neighbouring column to the largest
/// supported allowed lift. No loop with `L_0 ≤ n_s − 1` is ever cut off; at the fixpoint the
/// bounds themselves form a loop (if `h_{j+1} > h_j + m`, then `h_{j+1}`'s support would be
/// `≤ h_j` and too far), and an `h_j` below `−m·min(j, n_z − j)` proves infeasibility. The
/// unwrapped excursion of an optimal loop can be as large as `m·n_z/2`, far beyond `±n_s`, so no
/// window of a few `n_s` around the start would be exact; top pruning needs none.
///
/// Complexity: O(N log N) for the sort, then O(log V) feasibility tests (V distinct values), each
/// O(N + D log n_s) where D ≤ n_z·(n_s + m·n_z) bounds the total pruning descent (typically a
/// small multiple of n_z); O(N) memory.
///
/// ```
/// use uru3::design::torus::{bottleneck_graph_loop, TorusGrid};
/// // Cost 1 + distance from the diagonal s = j. Every row costs 3 somewhere, but diagonal steps
/// // of one torsion cell avoid the anti-diagonal.
/// let g = TorusGrid::from_fn(4, 4, |j, s| 1.0 + ((s + 4 - j) % 4).min((j + 4 - s) % 4) as f64);
/// let l = bottleneck_graph_loop(&g, 1).unwrap();
/// assert_eq!(l.level, 2.0);
/// assert_eq!(l.lift.len(), 4);
/// ```
pub fn bottleneck_graph_loop(grid: &TorusGrid, max_step: usize) -> Option<GraphLoop> {
    // Also establishes n_z, n_s ≥ 1 and an admissible stored cell in every column.
    let floor = pointwise_level(grid)?;
    let mut levels: Vec<f64> = (0..grid.stored_cells())
        .map(|i| grid.cost(i))
        .filter(|&v| admissible(v) && v >= floor)
        .collect();
    levels.sort_by(f64::total_cmp);
    levels.dedup();
    if grid.n_z == 1 {
        // The closing step is column 0 → column 0: any single admissible cell is a loop.
        let s = grid.column(0).iter().rposition(|&v| v <= floor)?;
        let lift = i64::try_from(s).ok()?;
        return Some(GraphLoop {
            level: floor,
            s: vec![s],
            lift: vec![lift],
        });
    }
    // n_z ≥ 2 and column n_z − 1 is stored, so n_s < values.len() fits in i64.
    let n_s = i64::try_from(grid.n_s).ok()?;
    let step = i64::try_from(max_step.min(grid.n_s - 1)).ok()?;
    let solver = LoopSolver { grid, n_s, step };
    let (mut lo, mut hi) = (0, levels.len().checked_sub(1)?);
    let mut best = solver.solve(levels[hi])?;
    while lo < hi {
        let mid = lo + (hi - lo) / 2;
        match solver.solve(levels[mid]) {
            Some(lift) => {
                hi = mid;
                best = lift;
            }
            None => lo = mid + 1,
        }
    }
    let s = best.iter().map(|&l| l.rem_euclid(n_s) as usize).collect();
    Some(GraphLoop {
        level: levels[hi],
        s,
        lift: best,
    })
}

/// Feasibility of one threshold for [`bottleneck_graph_loop`] (`n_z ≥ 2`).
struct LoopSolver<'a> {
    grid: &'a TorusGrid,
    n_s: i64,
    /// Effective maximum step, `min(max_step, n_s − 1)`.
    step: i64,
}

/// The largest lift `≤ x` whose residue is in the sorted, non-empty residue list `column`.
fn snap(column: &[i64], n_s: i64, x: i64) -> i64 {
    let r = x.rem_euclid(n_s);
    let base = x - r;
    let k = column.partition_point(|&v| v <= r);
    match k.checked_sub(1).and_then(|i| column.get(i)) {
        Some(&v) => base + v,
        None => base - n_s + column.last().copied().unwrap_or(0),
    }
}

impl LoopSolver<'_> {
    /// The pointwise greatest loop with `lift[0] ≤ n_s − 1` through cells of cost `≤ t`, or
    /// `None` if there is none (top pruning, see [`bottleneck_graph_loop`]).
    fn solve(&self, t: f64) -> Option<Vec<i64>> {
        let n_z = self.grid.n_z;
        let (n_s, m) = (self.n_s, self.step);
        let mut columns: Vec<Vec<i64>> = Vec::with_capacity(n_z);
        for j in 0..n_z {
            let allowed: Vec<i64> = (0i64..)
                .zip(self.grid.column(j))
                .filter(|&(_, &v)| v <= t)
                .map(|(s, _)| s)
                .collect();
            if allowed.is_empty() {
                return None;
            }
            columns.push(allowed);
        }
        // |L_j − L_0| ≤ reach(j) for every loop (j steps forward or n_z − j steps backward).
        let reach = |j: usize| m.saturating_mul(j.min(n_z - j) as i64);
        let mut h: Vec<i64> = (0..n_z)
            .map(|j| snap(&columns[j], n_s, (n_s - 1).saturating_add(reach(j))))
            .collect();
        let mut queue: VecDeque<usize> = (0..n_z).collect();
        let mut queued = vec![true; n_z];
        while let Some(j) = queue.pop_front() {
            queued[j] = false;
            let neighbours = [if j == 0 { n_z - 1 } else { j - 1 }, (j + 1) % n_z];
            let mut x = h[j];
            let mut lowered = false;
            loop {
                if x < -reach(j) {
                    return None;
                }
                let mut cap = x;
                for &nb in &neighbours {
                    // Largest candidate support of x in column nb: allowed, ≤ h[nb], ≤ x + m.
                    let y = snap(&columns[nb], n_s, h[nb].min(x.saturating_add(m)));
                    if y < x - m {
                        cap = cap.min(y + m);
                    }
                }
                if cap >= x {
                    break;
                }
                x = snap(&columns[j], n_s, cap);
                lowered = true;
            }
            if lowered {
                h[j] = x;
                for &nb in &neighbours {
                    if !queued[nb] {
                        queued[nb] = true;
                        queue.push_back(nb);
                    }
                }
            }
        }
        Some(h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::collections::BTreeSet;
    use std::f64::consts::PI;

    const INF: f64 = f64::INFINITY;

    /// Periodic distance between indices `a` and `b` modulo `n`.
    fn pdist(a: usize, b: usize, n: usize) -> usize {
        let d = a.abs_diff(b) % n;
        d.min(n - d)
    }

    fn gcd64(a: i64, b: i64) -> i64 {
        let (mut a, mut b) = (a.abs(), b.abs());
        while b != 0 {
            (a, b) = (b, a % b);
        }
        a
    }

    /// Independent subgroup membership (no Hermite form): `t ∈ span(gens)` iff appending `t`
    /// changes neither the gcd of all entries nor the gcd of all 2×2 minors (the determinantal
    /// divisors, which fix the index of a sublattice of the same rank).
    fn in_span_bf(gens: &[(i64, i64)], t: (i64, i64)) -> bool {
        let divisors = |g: &[(i64, i64)]| {
            let mut d1 = 0;
            let mut d2 = 0;
            for (i, &(x, y)) in g.iter().enumerate() {
                d1 = gcd64(gcd64(d1, x), y);
                for &(u, v) in &g[i + 1..] {
                    d2 = gcd64(d2, x * v - y * u);
                }
            }
            (d1, d2)
        };
        let mut with_t = gens.to_vec();
        with_t.push(t);
        divisors(gens) == divisors(&with_t)
    }

    /// Universal-cover BFS: does the subgraph of cells with cost ≤ `level` contain a closed walk
    /// of class `class`? Each visited cell gets the lifted position it was first reached at; an
    /// edge landing on a visited cell at lifted position `P + (a·n_z, b·n_s)` realises `(a, b)`.
    /// A component realises exactly the subgroup its classes generate.
    fn bf_has_cycle(g: &TorusGrid, level: f64, class: (i64, i64)) -> bool {
        let (nz, ns) = (g.n_z as i64, g.n_s as i64);
        let ok = |j: i64, s: i64| g.value(j as usize, s as usize) <= level;
        let mut lifted: Vec<Option<(i64, i64)>> = vec![None; g.n_z * g.n_s];
        let cell = |j: i64, s: i64| (j * ns + s) as usize;
        for j0 in 0..nz {
            for s0 in 0..ns {
                if !ok(j0, s0) || lifted[cell(j0, s0)].is_some() {
                    continue;
                }
                lifted[cell(j0, s0)] = Some((j0, s0));
                let mut queue = VecDeque::from([(j0, s0)]);
                let mut classes = Vec::new();
                while let Some((pj, ps)) = queue.pop_front() {
                    for (dj, ds) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
                        let (qj, qs) = (pj + dj, ps + ds);
                        let (j, s) = (qj.rem_euclid(nz), qs.rem_euclid(ns));
                        if !ok(j, s) {
                            continue;
                        }
                        match lifted[cell(j, s)] {
                            None => {
                                lifted[cell(j, s)] = Some((qj, qs));
                                queue.push_back((qj, qs));
                            }
                            Some((rj, rs)) => classes.push(((qj - rj) / nz, (qs - rs) / ns)),
                        }
                    }
                }
                if in_span_bf(&classes, class) {
                    return true;
                }
            }
        }
        false
    }

    fn distinct_levels(g: &TorusGrid) -> Vec<f64> {
        let mut levels: Vec<f64> = (0..g.n_z)
            .flat_map(|j| (0..g.n_s).map(move |s| (j, s)))
            .map(|(j, s)| g.value(j, s))
            .filter(|&v| v < INF)
            .collect();
        levels.sort_by(f64::total_cmp);
        levels.dedup();
        levels
    }

    fn bf_cycle_level(g: &TorusGrid, class: (i64, i64)) -> Option<f64> {
        distinct_levels(g)
            .into_iter()
            .find(|&c| bf_has_cycle(g, c, class))
    }

    /// All graph loops by enumeration: start `s0`, steps `d_j ∈ [−m, m]` (the last one is the
    /// closing step) with `Σ d_j = 0`. Returns the optimal level and every optimal loop's lift.
    fn bf_graph_loops(g: &TorusGrid, m: usize) -> Option<(f64, Vec<Vec<i64>>)> {
        let (nz, ns) = (g.n_z, g.n_s);
        let width = 2 * m + 1;
        let mut best: Option<(f64, Vec<Vec<i64>>)> = None;
        for s0 in 0..ns {
            for code in 0..width.pow(nz as u32) {
                let mut c = code;
                let d: Vec<i64> = (0..nz)
                    .map(|_| {
                        let digit = (c % width) as i64 - m as i64;
                        c /= width;
                        digit
                    })
                    .collect();
                if d.iter().sum::<i64>() != 0 {
                    continue;
                }
                let mut lift = Vec::with_capacity(nz);
                let mut l = s0 as i64;
                for &dj in &d {
                    lift.push(l);
                    l += dj;
                }
                let level = lift
                    .iter()
                    .enumerate()
                    .map(|(j, &l)| g.value(j, l.rem_euclid(ns as i64) as usize))
                    .fold(f64::NEG_INFINITY, f64::max);
                if level == INF {
                    continue;
                }
                match &mut best {
                    Some((b, loops)) if level == *b => loops.push(lift),
                    Some((b, _)) if level > *b => {}
                    _ => best = Some((level, vec![lift])),
                }
            }
        }
        best
    }

    /// Independent exact reference for larger grids: for each start, propagate the set of
    /// reachable unwrapped lifts column by column (bounded by `|L − s0| ≤ m·min(k, n_z − k)`,
    /// which every loop satisfies) and ask whether `s0` itself is reached at column `n_z`.
    fn ref_loop_level(g: &TorusGrid, m: usize) -> Option<f64> {
        let (nz, ns, m) = (g.n_z, g.n_s as i64, m as i64);
        let feasible = |t: f64| {
            (0..ns).any(|a| {
                if g.value(0, a as usize) > t {
                    return false;
                }
                let mut reach = BTreeSet::from([a]);
                for k in 1..=nz {
                    let radius = m * k.min(nz - k) as i64;
                    let mut next = BTreeSet::new();
                    for &l in &reach {
                        for l2 in l - m..=l + m {
                            if (l2 - a).abs() <= radius
                                && g.value(k % nz, l2.rem_euclid(ns) as usize) <= t
                            {
                                next.insert(l2);
                            }
                        }
                    }
                    reach = next;
                }
                reach.contains(&a)
            })
        };
        distinct_levels(g).into_iter().find(|&t| feasible(t))
    }

    /// Every documented property of a returned loop.
    fn check_loop(g: &TorusGrid, m: usize, lp: &GraphLoop) {
        let (nz, ns) = (g.n_z, g.n_s);
        assert_eq!(lp.s.len(), nz);
        assert_eq!(lp.lift.len(), nz);
        assert!(
            (0..ns as i64).contains(&lp.lift[0]),
            "lift[0] = {}",
            lp.lift[0]
        );
        for j in 0..nz {
            assert!(lp.s[j] < ns);
            assert_eq!(lp.lift[j].rem_euclid(ns as i64) as usize, lp.s[j]);
            let next = lp.lift[(j + 1) % nz];
            assert!((next - lp.lift[j]).unsigned_abs() as usize <= m, "{lp:?}");
        }
        let level = (0..nz)
            .map(|j| g.value(j, lp.s[j]))
            .fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(level, lp.level);
    }

    /// Forbidden, NaN, `−∞`, or one of `range` consecutive integers centred on 0 (small ranges
    /// give many ties, large ranges many distinct levels for the binary search).
    fn cell_value(range: u16) -> impl Strategy<Value = f64> {
        prop_oneof![
            3 => Just(INF),
            1 => Just(f64::NAN),
            1 => Just(f64::NEG_INFINITY),
            12 => (0..range).prop_map(move |v| f64::from(v) - f64::from(range / 2)),
        ]
    }

    fn grid_strategy(max_nz: usize, max_ns: usize) -> impl Strategy<Value = TorusGrid> {
        (1..=max_nz, 1..=max_ns, prop_oneof![Just(6u16), Just(1000)]).prop_flat_map(
            |(n_z, n_s, range)| {
                prop::collection::vec(cell_value(range), n_z * n_s)
                    .prop_map(move |values| TorusGrid { n_z, n_s, values })
            },
        )
    }

    const CLASSES: [(i64, i64); 7] = [(1, 0), (1, 1), (0, 1), (1, -1), (2, 0), (2, 1), (0, 0)];

    #[test]
    fn valley_along_constant_torsion() {
        let (n_z, n_s, s0) = (12, 10, 3);
        let bump = |j: usize| 0.5 * (1.0 + (2.0 * PI * j as f64 / n_z as f64).cos());
        for steep in [1.0, 2.0] {
            let g = TorusGrid::from_fn(n_z, n_s, |j, s| {
                1.0 + steep * (pdist(s, s0, n_s) as f64).powi(2) + bump(j)
            });
            // Every (1, 0) cycle meets column 0, whose cheapest cell is (0, s0) = 2; the valley
            // row itself is a (1, 0) cycle whose maximum is that same cell.
            let row_max = (0..n_z).map(|j| g.value(j, s0)).fold(0.0, f64::max);
            assert_eq!(row_max, 2.0);
            assert_eq!(min_level_with_cycle(&g, (1, 0)), Some(row_max));
            assert_eq!(pointwise_level(&g), Some(row_max));
            for class in [(1, 1), (0, 1)] {
                assert_eq!(min_level_with_cycle(&g, class), bf_cycle_level(&g, class));
            }
            for m in 0..3 {
                let lp = bottleneck_graph_loop(&g, m).unwrap();
                check_loop(&g, m, &lp);
                assert_eq!(lp.level, row_max);
                if steep == 2.0 {
                    // At level 2 only the valley row is allowed (2·1² + bump > 1 off the row).
                    assert_eq!(lp.s, vec![s0; n_z]);
                    assert_eq!(lp.lift, vec![s0 as i64; n_z]);
                }
            }
        }
    }

    #[test]
    fn diagonal_valley() {
        for n in [4usize, 5, 6, 7] {
            // Cost 1 + (periodic distance of s from the diagonal s = j).
            let g = TorusGrid::from_fn(n, n, |j, s| 1.0 + pdist(s, j, n) as f64);
            let half = (n / 2) as f64;
            // Diagonal cells alone are not 4-connected; diagonal plus one side (cost 2) forms a
            // (1, 1) staircase.
            assert_eq!(min_level_with_cycle(&g, (1, 1)), Some(2.0));
            // Along a 4-connected cycle of class (a, b), s − j changes by ±1 per step and by
            // b·n − a·n in total; for (1, 0), (0, 1), (1, −1) that is ≠ 0, so s − j passes every
            // residue, including distance ⌊n/2⌋. The row s = 0 attains it.
            for class in [(1, 0), (0, 1), (1, -1)] {
                assert_eq!(min_level_with_cycle(&g, class), Some(1.0 + half));
            }
            for class in CLASSES {
                assert_eq!(min_level_with_cycle(&g, class), bf_cycle_level(&g, class));
            }
            assert_eq!(pointwise_level(&g), Some(1.0));
            // Graph loops: r_j = (L_j − j) mod n moves by ΔL − 1 ∈ [−m−1, m−1] and by −n in total,
            // so it can jump over at most m consecutive residues. m = 0: a row, 1 + ⌊n/2⌋. m = 1,
            // even n: the single residue n/2 can be skipped, level n/2 — below the 4-connected
            // (1, 0) level; odd n: the two residues at distance ⌊n/2⌋ cannot be skipped.
            let expected = [1.0 + half, if n % 2 == 0 { half } else { 1.0 + half }];
            for (m, &want) in expected.iter().enumerate() {
                let lp = bottleneck_graph_loop(&g, m).unwrap();
                check_loop(&g, m, &lp);
                assert_eq!(lp.level, want, "n = {n}, m = {m}");
                assert_eq!(Some(lp.level), bf_graph_loops(&g, m).map(|b| b.0));
            }
        }
    }

    #[test]
    fn forced_excursion_beyond_one_torsion_turn() {
        // One allowed residue per column, consecutive residues differ by ±1 mod 3, so with
        // max_step = 1 the unwrapped path is forced: up six cells, then back down.
        let residues = [0usize, 1, 2, 0, 1, 2, 0, 2, 1, 0, 2, 1];
        let g = TorusGrid::from_fn(12, 3, |j, s| if residues[j] == s { 1.0 } else { INF });
        let lp = bottleneck_graph_loop(&g, 1).unwrap();
        check_loop(&g, 1, &lp);
        assert_eq!(lp.level, 1.0);
        assert_eq!(lp.lift, vec![0, 1, 2, 3, 4, 5, 6, 5, 4, 3, 2, 1]);
        assert_eq!(ref_loop_level(&g, 1), Some(1.0));
        // The allowed cells are isolated: no 4-connected cycle, no row loop.
        assert_eq!(min_level_with_cycle(&g, (1, 0)), None);
        assert_eq!(bottleneck_graph_loop(&g, 0), None);
        assert_eq!(pointwise_level(&g), Some(1.0));
    }

    #[test]
    fn empty_and_forbidden_grids() {
        let empties = [
            TorusGrid::from_fn(0, 5, |_, _| 1.0),
            TorusGrid::from_fn(5, 0, |_, _| 1.0),
            TorusGrid::from_fn(usize::MAX, 0, |_, _| 1.0),
            TorusGrid::from_fn(3, 3, |_, _| INF),
            TorusGrid::from_fn(2, 2, |_, _| f64::NAN),
        ];
        for g in &empties {
            for class in CLASSES {
                assert_eq!(min_level_with_cycle(g, class), None);
            }
            assert_eq!(pointwise_level(g), None);
            assert_eq!(bottleneck_graph_loop(g, 1), None);
        }

        let g = TorusGrid::from_fn(5, 4, |j, _| if j == 2 { INF } else { 1.0 });
        assert_eq!(min_level_with_cycle(&g, (1, 0)), None);
        assert_eq!(min_level_with_cycle(&g, (1, 1)), None);
        assert_eq!(pointwise_level(&g), None);
        assert_eq!(bottleneck_graph_loop(&g, 3), None);
        // Loops around s inside one column are still there.
        assert_eq!(min_level_with_cycle(&g, (0, 1)), Some(1.0));
        assert_eq!(bf_cycle_level(&g, (0, 1)), Some(1.0));
    }

    #[test]
    fn tiny_grids() {
        let g = TorusGrid::from_fn(1, 1, |_, _| 3.0);
        for class in CLASSES.into_iter().chain([(3, -2)]) {
            assert_eq!(min_level_with_cycle(&g, class), Some(3.0));
            assert_eq!(bf_cycle_level(&g, class), Some(3.0));
        }
        for m in [0, 5] {
            let lp = bottleneck_graph_loop(&g, m).unwrap();
            assert_eq!((lp.level, lp.s, lp.lift), (3.0, vec![0], vec![0]));
        }

        // 2 × 2 with one allowed torsion: the two z-edges between (0, 0) and (1, 0) close (1, 0).
        let g = TorusGrid::from_fn(2, 2, |j, s| if s == 0 { 1.0 + j as f64 } else { INF });
        assert_eq!(min_level_with_cycle(&g, (1, 0)), Some(2.0));
        assert_eq!(min_level_with_cycle(&g, (2, 0)), Some(2.0));
        assert_eq!(min_level_with_cycle(&g, (0, 1)), None);
        assert_eq!(min_level_with_cycle(&g, (1, 1)), None);
        for class in CLASSES {
            assert_eq!(min_level_with_cycle(&g, class), bf_cycle_level(&g, class));
        }
        let lp = bottleneck_graph_loop(&g, 1).unwrap();
        assert_eq!((lp.level, lp.s, lp.lift), (2.0, vec![0, 0], vec![0, 0]));

        // 1 × 3 column with NaN: NaN is forbidden.
        let g = TorusGrid {
            n_z: 1,
            n_s: 3,
            values: vec![f64::NAN, 2.0, f64::NAN],
        };
        assert_eq!(g.value(0, 0), INF);
        assert_eq!(pointwise_level(&g), Some(2.0));
        assert_eq!(min_level_with_cycle(&g, (1, 0)), Some(2.0));
        assert_eq!(min_level_with_cycle(&g, (0, 1)), None);
        let lp = bottleneck_graph_loop(&g, 0).unwrap();
        assert_eq!((lp.level, lp.s, lp.lift), (2.0, vec![1], vec![1]));
    }

    #[test]
    fn malformed_grids_do_not_panic() {
        // Short values: cells 5..9 are missing, so column 2 is forbidden.
        let g = TorusGrid {
            n_z: 3,
            n_s: 3,
            values: vec![1.0; 5],
        };
        assert_eq!(g.value(1, 2), INF);
        assert_eq!(g.value(7, 0), INF);
        assert_eq!(pointwise_level(&g), None);
        assert_eq!(min_level_with_cycle(&g, (1, 0)), None);
        assert_eq!(min_level_with_cycle(&g, (0, 1)), Some(1.0));
        assert_eq!(bottleneck_graph_loop(&g, 1), None);

        // Sizes whose product overflows.
        let g = TorusGrid {
            n_z: usize::MAX,
            n_s: 2,
            values: vec![1.0, 2.0],
        };
        assert_eq!(pointwise_level(&g), None);
        assert_eq!(min_level_with_cycle(&g, (1, 0)), None);
        assert_eq!(min_level_with_cycle(&g, (0, 1)), Some(2.0));
        assert_eq!(bottleneck_graph_loop(&g, usize::MAX), None);

        let g = TorusGrid {
            n_z: 1,
            n_s: usize::MAX,
            values: vec![5.0, 4.0],
        };
        assert_eq!(pointwise_level(&g), Some(4.0));
        assert_eq!(min_level_with_cycle(&g, (1, 0)), Some(4.0));
        assert_eq!(min_level_with_cycle(&g, (0, 1)), None);
        let lp = bottleneck_graph_loop(&g, usize::MAX).unwrap();
        assert_eq!((lp.level, lp.s, lp.lift), (4.0, vec![1], vec![1]));

        // Extra values are ignored.
        let g = TorusGrid {
            n_z: 2,
            n_s: 1,
            values: vec![1.0, 2.0, -7.0],
        };
        assert_eq!(min_level_with_cycle(&g, (1, 0)), Some(2.0));
        assert_eq!(bottleneck_graph_loop(&g, 0).map(|l| l.level), Some(2.0));
    }

    #[test]
    fn smooth_field_matches_references() {
        // A smooth quantised field with a forbidden blob, generated by a seeded LCG.
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let phases: Vec<f64> = (0..6).map(|_| 2.0 * PI * next()).collect();
        let (n_z, n_s) = (48, 40);
        let g = TorusGrid::from_fn(n_z, n_s, |j, s| {
            let (z, t) = (
                2.0 * PI * j as f64 / n_z as f64,
                2.0 * PI * s as f64 / n_s as f64,
            );
            if (z - 1.0).powi(2) + (t - 2.0).powi(2) < 0.4 {
                return INF;
            }
            let v = 2.0
                + (t + phases[0]).sin()
                + 0.6 * (2.0 * t - z + phases[1]).cos()
                + 0.4 * (z + phases[2]).sin() * (t + phases[3]).cos()
                + 0.3 * (3.0 * z + t + phases[4]).sin();
            (v * 8.0).round() / 8.0
        });
        for class in [(1, 0), (1, 1), (0, 1), (1, -1)] {
            assert_eq!(min_level_with_cycle(&g, class), bf_cycle_level(&g, class));
        }
        let p = pointwise_level(&g).unwrap();
        let c = min_level_with_cycle(&g, (1, 0)).unwrap();
        assert!(p <= c);
        let mut previous = INF;
        for m in 0..4 {
            let lp = bottleneck_graph_loop(&g, m).unwrap();
            check_loop(&g, m, &lp);
            assert!(p <= lp.level && lp.level <= previous);
            if m == 0 {
                assert!(c <= lp.level);
            }
            assert_eq!(Some(lp.level), ref_loop_level(&g, m));
            previous = lp.level;
        }
        assert_eq!(bottleneck_graph_loop(&g, n_s - 1).unwrap().level, p);
    }

    proptest! {
        #![proptest_config(crate::test_support::proptest_config(300))]

        #[test]
        fn lattice_membership_matches_determinantal_divisors(
            gens in prop::collection::vec((-6i64..=6, -6i64..=6), 0..5),
            split in 0usize..5,
            coeffs in prop::collection::vec(-3i64..=3, 5),
            t in (-12i64..=12, -12i64..=12),
        ) {
            let mut l = Lattice::default();
            for &(x, y) in &gens {
                l.insert(x.into(), y.into());
            }
            prop_assert!(l.a >= 0 && l.c >= 0);
            prop_assert!(l.a != 0 || l.b == 0);
            prop_assert!(l.c == 0 || (0..l.c).contains(&l.b));
            prop_assert_eq!(l.contains(t.0.into(), t.1.into()), in_span_bf(&gens, t));
            // Integer combinations of the generators are members.
            let (cx, cy) = gens.iter().zip(&coeffs).fold((0, 0), |(x, y), (&(gx, gy), &k)| {
                (x + k * gx, y + k * gy)
            });
            prop_assert!(l.contains(cx.into(), cy.into()));
            // The normal form is canonical: merging two halves gives the same lattice.
            let (left, right) = gens.split_at(split.min(gens.len()));
            let (mut a, mut b) = (Lattice::default(), Lattice::default());
            left.iter().for_each(|&(x, y)| a.insert(x.into(), y.into()));
            right.iter().for_each(|&(x, y)| b.insert(x.into(), y.into()));
            a.merge(&b);
            prop_assert_eq!(a, l);
        }

        #[test]
        fn cycle_level_matches_universal_cover_bfs(g in grid_strategy(5, 5)) {
            for class in CLASSES {
                prop_assert_eq!(
                    min_level_with_cycle(&g, class),
                    bf_cycle_level(&g, class),
                    "class {:?}", class
                );
            }
        }

        /// A subset of cells, with a cap, equals the brute force on the grid masked to that
        /// subset and cap; existence equals the uncapped level's.
        #[test]
        fn subset_and_cap_match_masked_grid(
            g in grid_strategy(5, 5),
            keep in proptest::collection::vec(any::<bool>(), 25),
            cap_at in 0usize..6,
        ) {
            let levels = distinct_levels(&g);
            let cap = levels.get(cap_at).copied().unwrap_or(f64::INFINITY);
            let n = g.n_z * g.n_s;
            let masked = TorusGrid::from_fn(g.n_z, g.n_s, |j, s| {
                let i = j * g.n_s + s;
                let c = g.cost(i);
                if keep[i % keep.len()] && c < cap { c } else { f64::INFINITY }
            });
            // Cells given in reverse order: the subset search sorts them itself.
            let cells: Vec<(usize, f64)> = (0..n)
                .rev()
                .filter(|&i| keep[i % keep.len()])
                .map(|i| (i, g.cost(i)))
                .collect();
            for class in CLASSES {
                let want = bf_cycle_level(&masked, class);
                prop_assert_eq!(min_level_with_cycle_of(&g, cells.clone(), class, cap), want);
                let unmasked_cap = TorusGrid::from_fn(g.n_z, g.n_s, |j, s| {
                    let i = j * g.n_s + s;
                    if keep[i % keep.len()] { g.cost(i) } else { f64::INFINITY }
                });
                prop_assert_eq!(
                    has_cycle_of(&g, cells.clone(), class),
                    bf_cycle_level(&unmasked_cap, class).is_some()
                );
            }
            prop_assert_eq!(
                min_level_with_cycle_below(&g, (1, 0), cap),
                bf_cycle_level(&g, (1, 0)).filter(|&l| l < cap)
            );
        }

        #[test]
        fn graph_loop_matches_enumeration(g in grid_strategy(5, 4), m in 0usize..3) {
            let got = bottleneck_graph_loop(&g, m);
            let want = bf_graph_loops(&g, m);
            prop_assert_eq!(got.as_ref().map(|l| l.level), want.as_ref().map(|w| w.0));
            if let Some(lp) = &got {
                check_loop(&g, m, lp);
                // Greatest optimal loop with steps ≤ min(m, n_s − 1) and lift[0] ∈ 0..n_s.
                let m_eff = m.min(g.n_s - 1);
                let (level, loops) = bf_graph_loops(&g, m_eff).unwrap();
                prop_assert_eq!(level, lp.level);
                let greatest: Vec<i64> = (0..g.n_z)
                    .map(|j| loops.iter().map(|l| l[j]).max().unwrap())
                    .collect();
                prop_assert_eq!(&greatest, &lp.lift);
            }
        }

        #[test]
        fn levels_are_ordered(g in grid_strategy(7, 7)) {
            let p = pointwise_level(&g);
            let c = min_level_with_cycle(&g, (1, 0));
            let loops: Vec<Option<f64>> =
                (0..5).map(|m| bottleneck_graph_loop(&g, m).map(|l| l.level)).collect();
            if let Some(c) = c {
                prop_assert!(p.unwrap() <= c);
            }
            for q in -2..=2 {
                if let Some(cq) = min_level_with_cycle(&g, (1, q)) {
                    prop_assert!(p.unwrap() <= cq);
                }
            }
            if let Some(l0) = loops[0] {
                prop_assert!(c.unwrap() <= l0);
            }
            for w in loops.windows(2) {
                if let Some(a) = w[0] {
                    prop_assert!(w[1].unwrap() <= a);
                }
            }
            for l in loops.iter().flatten() {
                prop_assert!(p.unwrap() <= *l);
            }
            let unlimited = bottleneck_graph_loop(&g, g.n_s.saturating_sub(1)).map(|l| l.level);
            prop_assert_eq!(unlimited, p);
        }
    }

    proptest! {
        #![proptest_config(crate::test_support::proptest_config(64))]

        #[test]
        fn graph_loop_matches_lift_propagation(g in grid_strategy(20, 12), m in 0usize..4) {
            let got = bottleneck_graph_loop(&g, m);
            prop_assert_eq!(got.as_ref().map(|l| l.level), ref_loop_level(&g, m));
            if let Some(lp) = &got {
                check_loop(&g, m, lp);
            }
        }
    }
}
