//! The bound problem of one design (CONVENTIONS §5): a mechanism, the workspace's largest
//! inclination `xi_x_max` (rad), the grid of rings × tilt directions × torsions
//! ([`BoundResolution`]), the margins a cell must keep, and the limit on the torsion's rate (rad
//! of torsion per rad of tool-axis motion). Its questions (the working modes ranked by their
//! surface bound, the best mode, a mode's surface and its discrete field, the price of
//! smoothness, how far a continuous field reaches) all read the same rings' node values, so
//! [`WorkspaceProblem`] evaluates each ring once, on first use, and keeps it: asking several
//! questions of one problem costs one set of kernel evaluations. The cache is a pure memo: every
//! answer is bit for bit the one a fresh problem gives.
//!
//! The free functions ([`best_mode`], [`ranked_modes`], [`mode_surface`],
//! [`surface_against_rate`], [`best_mode_or_reach`], [`fine_reach`]) ask one question of a fresh
//! problem.

use crate::design::bounds::{tie_key, BoundResolution, Mode, ModeBound, ModeSearch};
use crate::design::surface::{
    admissible_at, reach_rings, surface_bound, ExtraRing, Surface, SurfaceGrid,
};
use crate::design::torus::{has_cycle_of, min_level_with_cycle_of, TorusGrid};
use crate::eval::kernel::{KernelDesign, Poses};
use crate::eval::workspace::ClassValues;
use crate::model::mechanism::Mechanism;
use crate::model::modes::{Margins, Signs};
use std::f64::consts::TAU;

/// The node values of one ring `xi_x` (rad) for every elbow class, node by node in row-major
/// `(j, s)` order, passed to `each` (`None` where no mode is admissible: the kernel's
/// [`ClassValues::from_kernel`] with `margins`).
fn ring_values(
    mech: &Mechanism,
    xi_x: f64,
    res: &BoundResolution,
    margins: &Margins,
    mut each: impl FnMut(Option<ClassValues>),
) {
    let k = KernelDesign::new(mech);
    let n = res.n_z * res.n_s;
    // Node (j, s): azimuth 2πj/n_z, torsion 2πs/n_s, so phi = torsion − azimuth (paper eq. 1
    // angles); in blocks, so the intermediate arrays stay small.
    const BLOCK: usize = 256;
    let (mut z, x, mut p) = (
        Vec::with_capacity(BLOCK),
        vec![xi_x; BLOCK],
        Vec::with_capacity(BLOCK),
    );
    let mut out = vec![None; BLOCK];
    for from in (0..n).step_by(BLOCK) {
        z.clear();
        p.clear();
        for node in from..(from + BLOCK).min(n) {
            let (j, s) = (node / res.n_s, node % res.n_s);
            let azimuth = TAU * j as f64 / res.n_z as f64;
            z.push(azimuth);
            p.push(TAU * s as f64 / res.n_s as f64 - azimuth);
        }
        let m = z.len();
        let out = &mut out[..m];
        k.evaluate_classes_poses(
            Poses {
                xi_z: &z,
                xi_x: &x[..m],
                phi: &p,
            },
            out,
        );
        for o in out.iter() {
            each(
                o.as_ref()
                    .and_then(|c| ClassValues::from_kernel(c, Some(margins))),
            );
        }
    }
}

/// What the bound problem reads of one ring's node values ([`ring_values`]), its torus shape,
/// and per sign pair of [`Signs::ALL`] the cells admissible with it.
#[derive(Debug, Clone)]
struct Ring {
    /// Per cell (row-major `(j, s)`), the index of each elbow class ([`ClassValues::index`]);
    /// read only at the cells of `by_signs`.
    index: Vec<[f64; 4]>,
    /// Per cell, bit `c` set where elbow class `c` keeps its limits
    /// ([`ClassValues::keeps_limits`]).
    keeps: Vec<u8>,
    shape: TorusGrid,
    by_signs: [Vec<u32>; 4],
    /// Whether the mechanism limits its joints or keeps a clearance: then a cell's admissibility
    /// also depends on the elbow class ([`ClassValues::keeps_limits`]), and so does
    /// [`Ring::has_loop`].
    limited: bool,
    /// [`Ring::has_loop`] per sign pair and, when `limited`, elbow class (`p·4 + class`).
    loops: [std::cell::OnceCell<bool>; 16],
    /// [`Ring::admissible_at_infinity`] per mode ([`Mode::index`]).
    masks: [std::cell::OnceCell<Vec<u64>>; 16],
}

impl Ring {
    /// The admissible cells of `mode` with their index.
    fn cells(&self, mode: Mode) -> impl Iterator<Item = (usize, f64)> + '_ {
        let p = Signs::ALL
            .iter()
            .position(|&s| s == mode.signs)
            .unwrap_or(4);
        let c = mode.elbow_class;
        self.by_signs
            .get(p)
            .into_iter()
            .flatten()
            .filter_map(move |&cell| {
                let cell = cell as usize;
                // Joints out of range or bodies too close with this elbow class: inadmissible,
                // like a singular cell (an unlimited design's slack is `+∞`, its shortfall 0).
                (self.keeps[cell] & (1 << c) != 0).then_some((cell, self.index[cell][c]))
            })
    }

    /// Least (1, 0) level of `mode` if below `cap`. Only the cells admissible with the mode's
    /// signs are sorted (a cell admits at most one sign pair), and only those below the cap.
    fn level_below(&self, mode: Mode, cap: f64) -> Option<f64> {
        min_level_with_cycle_of(&self.shape, self.cells(mode), (1, 0), cap)
    }

    /// Whether `mode` has a (1, 0) loop at all (no sorting needed). That depends only on which
    /// cells are admissible, so only on the mode's signs (and its elbow class when the joints
    /// are limited or a clearance kept): computed once per sign pair (and class).
    fn has_loop(&self, mode: Mode) -> bool {
        let p = Signs::ALL
            .iter()
            .position(|&s| s == mode.signs)
            .unwrap_or(0);
        let key = 4 * p + if self.limited { mode.elbow_class } else { 0 };
        *self.loops[key].get_or_init(|| has_cycle_of(&self.shape, self.cells(mode), (1, 0)))
    }

    /// The cells (row-major `(j, s)`, one bit each) where `mode` is admissible at level `+∞`
    /// ([`admissible_at`]): all that a propagation at `+∞` reads of the mode's costs on this ring,
    /// so modes with equal masks on a grid's rings share its reach.
    fn admissible_at_infinity(&self, mode: Mode) -> &[u64] {
        self.masks[mode.index()].get_or_init(|| {
            let mut mask = vec![0u64; self.index.len().div_ceil(64)];
            for (cell, v) in self.cells(mode) {
                if admissible_at(v, f64::INFINITY) {
                    mask[cell / 64] |= 1 << (cell % 64);
                }
            }
            mask
        })
    }

    /// The mode's cost of every cell, row-major `(j, s)`, `+∞` where not admissible.
    fn costs_into(&self, mode: Mode, out: &mut Vec<f64>) {
        let from = out.len();
        out.resize(from + self.index.len(), f64::INFINITY);
        for (cell, v) in self.cells(mode) {
            out[from + cell] = v;
        }
    }

    /// The ring `xi_x` (rad) of `mech` on `res`'s grid, with `margins` (the kernel's values,
    /// [`ring_values`]).
    fn new(
        mech: &Mechanism,
        xi_x: f64,
        res: &BoundResolution,
        margins: &Margins,
        limited: bool,
    ) -> Self {
        let n = res.n_z * res.n_s;
        let mut by_signs: [Vec<u32>; 4] = Default::default();
        let (mut index, mut keeps) = (Vec::with_capacity(n), Vec::with_capacity(n));
        ring_values(mech, xi_x, res, margins, |v| {
            let cell = index.len() as u32;
            match v {
                Some(v) => {
                    for (p, &signs) in Signs::ALL.iter().enumerate() {
                        if v.admissible(margins, signs) {
                            by_signs[p].push(cell);
                        }
                    }
                    index.push(v.index);
                    keeps.push((0..4).fold(0u8, |k, c| k | u8::from(v.keeps_limits(c)) << c));
                }
                None => {
                    index.push([f64::INFINITY; 4]);
                    keeps.push(0);
                }
            }
        });
        Self {
            index,
            keeps,
            shape: TorusGrid::from_fn(res.n_z, res.n_s, |_, _| 0.0),
            by_signs,
            limited,
            loops: Default::default(),
            masks: Default::default(),
        }
    }
}

/// One design's bound problem over the rings `xi_x = i·xi_x_max/(n_rings − 1)` (rad), `i =
/// 0..n_rings`, both ends included: see the module docs. Every ring's node values are computed
/// on first use and kept ([`Self::ranked_modes`], [`Self::mode_surface`], [`Self::reach`], … share
/// them). The node values do not depend on the mechanism's own elbows (every elbow class is
/// evaluated), so one problem serves every working mode of the design.
///
/// Methods take `&mut self` (they fill the cache); the problem is `Send`, and a thread that
/// wants the same answers builds its own.
#[derive(Debug, Clone)]
pub struct WorkspaceProblem {
    mech: Mechanism,
    xi_x_max: f64,
    res: BoundResolution,
    margins: Margins,
    /// Rate limit of the surface (rad of torsion per rad of tool-axis motion).
    rate: f64,
    /// Rings: `res.n_rings`, at least 2.
    n: usize,
    /// Ring `i`'s values once computed.
    rings: Vec<Option<Ring>>,
    /// Per mode (its index in [`Mode::all`]), once computed: [`SurfaceReach`].
    reaches: Vec<Option<SurfaceReach>>,
}

/// How far one mode's continuous fields reach at level `+∞` (every admissible cell allowed) on
/// the problem's rings: rings `0..rings` admit a feasible labelling, whose least labelling is
/// `labels`; the mode's ring-wise reach, which bounds it, is `ring_wise`.
#[derive(Debug, Clone)]
struct SurfaceReach {
    ring_wise: usize,
    rings: usize,
    labels: Vec<i64>,
}

impl WorkspaceProblem {
    /// The problem of `mech` over `0 ≤ xi_x ≤ xi_x_max` (rad) on grid `res` (`n_rings` below 2
    /// counts as 2), with cells admissible when they keep `margins` (pass the margins the
    /// question is asked with: a search's are inflated, a report's are the spec's), and fields
    /// whose torsion turns at most `rate` rad per rad of tool-axis motion.
    pub fn new(
        mech: &Mechanism,
        xi_x_max: f64,
        res: BoundResolution,
        margins: Margins,
        rate: f64,
    ) -> Self {
        let n = res.n_rings.max(2);
        Self {
            mech: *mech,
            xi_x_max,
            res,
            margins,
            rate,
            n,
            rings: vec![None; n],
            reaches: vec![None; Mode::all().len()],
        }
    }

    /// The workspace's largest inclination (rad).
    pub fn xi_x_max(&self) -> f64 {
        self.xi_x_max
    }

    /// The rate limit (rad/rad).
    pub fn rate(&self) -> f64 {
        self.rate
    }

    /// The grid.
    pub fn resolution(&self) -> BoundResolution {
        self.res
    }

    /// The margins a cell keeps.
    pub fn margins(&self) -> Margins {
        self.margins
    }

    /// Every working mode that admits a continuous field (with the rate limit) up to
    /// `xi_x_max`, with its bounds, best surface first (ties, to 2⁻³² relative, in the order of
    /// [`Mode::all`]).
    pub fn ranked_modes(&mut self) -> Vec<ModeBound> {
        let mut out: Vec<ModeBound> = Mode::all()
            .into_iter()
            .filter_map(|mode| {
                let ring_wise = self.ring_wise_below(mode, f64::INFINITY)?;
                let (_, s) = self.surface(mode, ring_wise, f64::INFINITY)?;
                Some(ModeBound {
                    mode,
                    ring_wise,
                    surface: s.level,
                })
            })
            .collect();
        out.sort_by(|a, b| tie_key(a.surface).total_cmp(&tie_key(b.surface)));
        out
    }

    /// The working mode (all sixteen, whatever the design's own elbows) with the least surface
    /// bound. First, whether any mode's rings admit a feasible labelling at all (none: no
    /// mode has a bound). Then the cheap ring-wise bound screens: modes are tried in order of
    /// their outermost ring's level, and a mode's surface is decided only when its ring-wise
    /// bound is below the best surface so far (ring-wise ≤ surface). Deterministic.
    pub fn best_mode(&mut self) -> ModeSearch {
        self.best_mode_below(f64::INFINITY)
    }

    /// Whether some mode admits a continuous field (with the rate limit) up to `xi_x_max`, so
    /// has a surface bound: its rings admit a feasible labelling at level `+∞`.
    fn any_surface(&mut self) -> bool {
        let n = self.n;
        Mode::all()
            .into_iter()
            .any(|m| self.ring_wise_reach(m) == n && self.surface_reach(m).rings == n)
    }

    /// [`Self::best_mode`] among the modes whose surface bound is below `cap`: the same answer
    /// when the best mode's bound is below `cap` (modes are taken in the same order, and one is
    /// kept only below the best so far), else no mode. The screened search's question
    /// ([`crate::design::optimisation::Screened`]).
    pub fn best_mode_below(&mut self, cap: f64) -> ModeSearch {
        let n = self.n;
        // A mode whose rings admit no feasible labelling even at level +∞ has no surface bound
        // below any cap. When no mode's do (a candidate beyond reach, most of what a search
        // beyond the designs' reach evaluates), the ordering's sorts and the ring-wise bounds
        // are not needed: the propagations that decide it are kept for `reach`.
        if !self.any_surface() {
            return ModeSearch {
                best: None,
                reach: 0.0,
            };
        }
        let mut order: Vec<(Mode, f64)> = Mode::all()
            .into_iter()
            .filter_map(|m| self.level_below(n - 1, m, f64::INFINITY).map(|c| (m, c)))
            .collect();
        order.sort_by(|a, b| tie_key(a.1).total_cmp(&tie_key(b.1)));
        let mut best: Option<ModeBound> = None;
        for (mode, outer) in order {
            let cap = best.map_or(cap, |b| b.surface);
            if outer >= cap {
                break;
            }
            let Some(ring_wise) = self.ring_wise_below(mode, cap) else {
                continue;
            };
            if let Some((_, s)) = self.surface(mode, ring_wise, cap) {
                best = Some(ModeBound {
                    mode,
                    ring_wise,
                    surface: s.level,
                });
            }
        }
        ModeSearch {
            best,
            reach: if best.is_some() { self.xi_x_max } else { 0.0 },
        }
    }

    /// [`Self::best_mode`], and when no mode works, the reach refined to `tolerance` (rad) by
    /// [`Self::reach`].
    pub fn best_mode_or_reach(&mut self, tolerance: f64) -> ModeSearch {
        self.best_mode_or_reach_screened(tolerance, f64::INFINITY, |_| false)
    }

    /// [`Self::best_mode_or_reach`] screened: the best mode only if its surface bound is below
    /// `cap` ([`Self::best_mode_below`]), and when no mode has a surface bound, the reach
    /// screened by `stop` ([`Self::reach_screened`]). When some mode has a bound but none below
    /// `cap`, no mode and the reach `xi_x_max`.
    pub fn best_mode_or_reach_screened(
        &mut self,
        tolerance: f64,
        cap: f64,
        stop: impl Fn(f64) -> bool,
    ) -> ModeSearch {
        if let Some(above) = self.screened_at_ring(&stop) {
            return ModeSearch {
                best: None,
                reach: above,
            };
        }
        let search = self.best_mode_below(cap);
        if search.best.is_some() {
            return search;
        }
        // The ring test above was already asked.
        let reach = if self.any_surface() {
            self.xi_x_max
        } else {
            self.reach_past_the_ring_test(tolerance, stop)
        };
        ModeSearch { best: None, reach }
    }

    /// The surface grid of `mode` over all rings (kernel values, the problem's margins: the
    /// grid to re-decide other rate limits on), and the least labelling at its surface bound
    /// with the problem's rate limit: the discrete field a smooth field is fitted through.
    pub fn mode_surface(&mut self, mode: Mode) -> (SurfaceGrid, Option<Surface>) {
        let g = self.surface_grid(mode, self.n - 1);
        let steps = g.steps(self.rate);
        let s = surface_bound(&g, &steps, f64::NEG_INFINITY, f64::INFINITY);
        (g, s)
    }

    /// The price of smoothness: the surface bound of `mode` for each rate limit of `rates`
    /// (rad/rad; the problem's own rate limit is not used), `None` where no continuous field
    /// with that rate exists. The bound is non-increasing in the rate.
    pub fn rate_curve(&mut self, mode: Mode, rates: &[f64]) -> Vec<(f64, Option<f64>)> {
        let g = self.surface_grid(mode, self.n - 1);
        rates
            .iter()
            .map(|&rate| {
                let s = surface_bound(&g, &g.steps(rate), f64::NEG_INFINITY, f64::INFINITY);
                (rate, s.map(|s| s.level))
            })
            .collect()
    }

    /// Ring `i`'s inclination (rad).
    fn ring_x(&self, i: usize) -> f64 {
        self.xi_x_max * i as f64 / (self.n - 1) as f64
    }

    /// Ring `i`, evaluated on first use.
    fn ring(&mut self, i: usize) -> &Ring {
        let x = self.ring_x(i);
        let (mech, res, margins) = (&self.mech, &self.res, &self.margins);
        self.rings[i]
            .get_or_insert_with(|| Ring::new(mech, x, res, margins, mech.limits_hardware()))
    }

    /// A ring at inclination `x` (rad) off the grid, not kept.
    fn fresh_ring(&self, x: f64) -> Ring {
        Ring::new(
            &self.mech,
            x,
            &self.res,
            &self.margins,
            self.mech.limits_hardware(),
        )
    }

    /// The rings `0..r` that each hold a (1, 0) loop of `mode`, counted from the vertical.
    fn ring_wise_reach(&mut self, mode: Mode) -> usize {
        let mut r = 0;
        while r < self.n && self.ring(r).has_loop(mode) {
            r += 1;
        }
        r
    }

    /// Whether modes `a` and `b` are admissible in the same cells of rings `0..rings` at level
    /// `+∞` ([`Ring::admissible_at_infinity`]): then every propagation at `+∞` on those rings
    /// answers the same for both (modes of one sign pair but different elbow classes, for a
    /// design without joint limits or clearance, say).
    fn same_admissible(&mut self, a: Mode, b: Mode, rings: usize) -> bool {
        (0..rings).all(|i| {
            let r = self.ring(i);
            r.admissible_at_infinity(a) == r.admissible_at_infinity(b)
        })
    }

    /// `mode`'s [`SurfaceReach`], computed on first use: its ring-wise reach, then the rings
    /// within it added one at a time ([`reach_rings`]); taken from a mode already decided when
    /// both have the same ring-wise reach and are admissible in the same cells of its rings
    /// ([`Self::same_admissible`]: the propagations would be the same).
    fn surface_reach(&mut self, mode: Mode) -> &SurfaceReach {
        let key = mode.index();
        if self.reaches[key].is_none() {
            let ring_wise = self.ring_wise_reach(mode);
            let decided: Vec<Mode> = Mode::all()
                .into_iter()
                .filter(|m| {
                    self.reaches[m.index()]
                        .as_ref()
                        .is_some_and(|r| r.ring_wise == ring_wise)
                })
                .collect();
            let twin = decided
                .into_iter()
                .find(|&m| self.same_admissible(m, mode, ring_wise));
            let reach = match twin {
                Some(m) => self.reaches[m.index()].clone().expect("decided"),
                None => {
                    let (rings, labels) = if ring_wise == 0 {
                        (0, Vec::new())
                    } else {
                        let g = self.surface_grid(mode, ring_wise - 1);
                        reach_rings(&g, &g.steps(self.rate))
                    };
                    SurfaceReach {
                        ring_wise,
                        rings,
                        labels,
                    }
                }
            };
            self.reaches[key] = Some(reach);
        }
        self.reaches[key].as_ref().expect("just computed")
    }

    /// The screened reach's first test: the outermost ring `j` whose inclination `stop` accepts
    /// (`stop` holds below some inclination and not above it), evaluated first; when no mode
    /// has a (1, 0) loop there, every mode's ring-wise reach, so its reach, stops below it, and
    /// that inclination is returned (the rings inside it are then never evaluated). `None`:
    /// the test does not decide.
    fn screened_at_ring(&mut self, stop: &impl Fn(f64) -> bool) -> Option<f64> {
        let j = (0..self.n).rev().find(|&j| stop(self.ring_x(j)))?;
        let ring = self.ring(j);
        let no_loop = Mode::all().into_iter().all(|m| !ring.has_loop(m));
        no_loop.then(|| self.ring_x(j))
    }

    /// Least (1, 0) level of `mode` on ring `i` if it is below `cap`, else `None`.
    fn level_below(&mut self, i: usize, mode: Mode, cap: f64) -> Option<f64> {
        self.ring(i).level_below(mode, cap)
    }

    /// The surface grid of `mode` on rings `0..=last`.
    fn surface_grid(&mut self, mode: Mode, last: usize) -> SurfaceGrid {
        let rings: Vec<f64> = (0..=last).map(|i| self.ring_x(i)).collect();
        let mut costs = Vec::new();
        for i in 0..=last {
            self.ring(i).costs_into(mode, &mut costs);
        }
        SurfaceGrid {
            rings,
            n_z: self.res.n_z,
            n_s: self.res.n_s,
            costs,
        }
    }

    /// The mode's surface bound over all rings, between `lower` and `cap`.
    fn surface(&mut self, mode: Mode, lower: f64, cap: f64) -> Option<(SurfaceGrid, Surface)> {
        let g = self.surface_grid(mode, self.n - 1);
        let steps = g.steps(self.rate);
        surface_bound(&g, &steps, lower, cap).map(|s| (g, s))
    }

    /// The mode's ring-wise bound over all rings if below `cap`.
    fn ring_wise_below(&mut self, mode: Mode, cap: f64) -> Option<f64> {
        let mut run = f64::NEG_INFINITY;
        for i in (0..self.n).rev() {
            run = run.max(self.level_below(i, mode, cap)?);
        }
        Some(run)
    }

    /// The largest inclination `≤ xi_x_max` (rad), to `tolerance` (rad), up to which some single
    /// working mode admits a whole continuous field (the surface criterion, the problem's rate
    /// limit) from the vertical out: how far a continuous singularity-free field can reach for
    /// this design. On the problem's rings the longest feasible prefix is found per mode (bounded
    /// by its ring-wise reach, which is necessary), then the next interval is bisected with one
    /// extra ring (not kept) for the modes that got furthest. 0 if the vertical itself fails.
    pub fn reach(&mut self, tolerance: f64) -> f64 {
        self.reach_screened(tolerance, |_| false)
    }

    /// [`Self::reach`], stopped early where only a reach beyond some inclination matters: as
    /// soon as the reach is known to lie below an inclination `above` (rad) for which
    /// `stop(above)` holds, that `above` is returned instead (not the reach, but above it). The
    /// screened search's question ([`crate::design::optimisation::Screened`]).
    pub fn reach_screened(&mut self, tolerance: f64, stop: impl Fn(f64) -> bool) -> f64 {
        match self.screened_at_ring(&stop) {
            Some(above) => above,
            None => self.reach_past_the_ring_test(tolerance, stop),
        }
    }

    /// [`Self::reach_screened`] once [`Self::screened_at_ring`] did not decide.
    fn reach_past_the_ring_test(&mut self, tolerance: f64, stop: impl Fn(f64) -> bool) -> f64 {
        let n = self.n;
        // Per mode, its ring-wise reach (rings 0..r hold a (1, 0) loop), which bounds its surface
        // reach; modes are decided in decreasing ring-wise reach and skipped once they cannot beat
        // the best surface reach found.
        let mut by_ring_wise: Vec<(Mode, usize)> = Mode::all()
            .into_iter()
            .map(|mode| (mode, self.ring_wise_reach(mode)))
            .filter(|(_, r)| *r > 0)
            .collect();
        by_ring_wise.sort_by_key(|b| std::cmp::Reverse(b.1));
        // Every mode stops before the ring past the furthest ring-wise reach.
        if let Some(&(_, r)) = by_ring_wise.first() {
            if r < n && stop(self.ring_x(r)) {
                return self.ring_x(r);
            }
        }
        let mut best_k = 0;
        let mut reach: Vec<(Mode, usize)> = Vec::new();
        for (mode, r) in by_ring_wise {
            if r < best_k {
                break;
            }
            let k = self.surface_reach(mode).rings;
            if k > 0 && k >= best_k {
                best_k = k;
                reach.push((mode, k));
            }
        }
        if best_k == 0 {
            return 0.0;
        }
        if best_k == n {
            return self.xi_x_max;
        }
        if stop(self.ring_x(best_k)) {
            return self.ring_x(best_k);
        }
        // The modes that got furthest, in groups admissible in the same cells of rings
        // 0..best_k (so with the same least labelling there): each group with its first mode's
        // grid on those rings, their least labelling, and one ring more for the bisection.
        let k = best_k;
        let mut alive: Vec<(ExtraRing, Vec<Mode>)> = Vec::new();
        for (mode, kk) in reach {
            if kk != k {
                continue;
            }
            match alive
                .iter()
                .position(|(_, modes)| self.same_admissible(modes[0], mode, k))
            {
                Some(i) => alive[i].1.push(mode),
                None => {
                    let g = self.surface_grid(mode, k - 1);
                    let labels = self.surface_reach(mode).labels.clone();
                    alive.push((ExtraRing::new(&g, labels, self.rate), vec![mode]));
                }
            }
        }
        let (mut lo, mut hi) = (self.ring_x(k - 1), self.ring_x(k));
        while hi - lo > tolerance {
            let mid = 0.5 * (lo + hi);
            let extra = self.fresh_ring(mid);
            // Per group, which modes admit the extra ring: one propagation per distinct mask of
            // the extra ring among the group's modes (the same mask, the same answer).
            let admitted: Vec<Vec<bool>> = alive
                .iter_mut()
                .map(|(probe, modes)| {
                    let mut decided: Vec<(&[u64], bool)> = Vec::new();
                    modes
                        .iter()
                        .map(|&mode| {
                            let mask = extra.admissible_at_infinity(mode);
                            if let Some(&(_, a)) = decided.iter().find(|(m, _)| *m == mask) {
                                return a;
                            }
                            let a = probe.admits(mid, |costs| extra.costs_into(mode, costs));
                            decided.push((mask, a));
                            a
                        })
                        .collect()
                })
                .collect();
            if admitted.iter().flatten().any(|&a| a) {
                lo = mid;
                for ((_, modes), admitted) in alive.iter_mut().zip(&admitted) {
                    let mut a = admitted.iter();
                    modes.retain(|_| *a.next().expect("one answer per mode"));
                }
                alive.retain(|(_, modes)| !modes.is_empty());
            } else {
                hi = mid;
                if stop(hi) {
                    return hi;
                }
            }
        }
        lo
    }
}

/// [`WorkspaceProblem::best_mode`] of a fresh problem.
pub fn best_mode(
    mech: &Mechanism,
    xi_x_max: f64,
    res: &BoundResolution,
    margins: &Margins,
    rate: f64,
) -> ModeSearch {
    WorkspaceProblem::new(mech, xi_x_max, *res, *margins, rate).best_mode()
}

/// [`WorkspaceProblem::ranked_modes`] of a fresh problem.
pub fn ranked_modes(
    mech: &Mechanism,
    xi_x_max: f64,
    res: &BoundResolution,
    margins: &Margins,
    rate: f64,
) -> Vec<ModeBound> {
    WorkspaceProblem::new(mech, xi_x_max, *res, *margins, rate).ranked_modes()
}

/// [`WorkspaceProblem::mode_surface`] of a fresh problem.
pub fn mode_surface(
    mech: &Mechanism,
    xi_x_max: f64,
    res: &BoundResolution,
    margins: &Margins,
    rate: f64,
    mode: Mode,
) -> (SurfaceGrid, Option<Surface>) {
    WorkspaceProblem::new(mech, xi_x_max, *res, *margins, rate).mode_surface(mode)
}

/// [`WorkspaceProblem::rate_curve`] of a fresh problem.
pub fn surface_against_rate(
    mech: &Mechanism,
    xi_x_max: f64,
    res: &BoundResolution,
    margins: &Margins,
    mode: Mode,
    rates: &[f64],
) -> Vec<(f64, Option<f64>)> {
    WorkspaceProblem::new(mech, xi_x_max, *res, *margins, f64::INFINITY).rate_curve(mode, rates)
}

/// [`WorkspaceProblem::best_mode_or_reach`] of a fresh problem.
pub fn best_mode_or_reach(
    mech: &Mechanism,
    xi_x_max: f64,
    res: &BoundResolution,
    margins: &Margins,
    rate: f64,
    tolerance: f64,
) -> ModeSearch {
    WorkspaceProblem::new(mech, xi_x_max, *res, *margins, rate).best_mode_or_reach(tolerance)
}

/// [`WorkspaceProblem::reach`] of a fresh problem over `0 ≤ xi_x ≤ limit` (rad).
pub fn fine_reach(
    mech: &Mechanism,
    limit: f64,
    res: &BoundResolution,
    margins: &Margins,
    rate: f64,
    tolerance: f64,
) -> f64 {
    WorkspaceProblem::new(mech, limit, *res, *margins, rate).reach(tolerance)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::torus::min_level_with_cycle;
    use crate::model::mechanism::Elbow;
    use crate::model::pose::TiltTorsion;
    use crate::test_support::reference_mechanism;

    const MARGINS: Margins = Margins {
        det_q: 0.02,
        det_m: 0.02,
        limb: 0.02,
    };

    /// The ring's batched node values equal the one-rotation path at every node (to rounding:
    /// the batch builds the rotation from angles in the kernel), and each mode's level from
    /// the per-sign cell lists equals the level of the mode's masked torus.
    #[test]
    fn ring_values_and_levels_match_direct_routes() {
        let free = reference_mechanism([Elbow::Plus; 3]);
        // With a joint range the elbow classes keep their limits in different cells.
        let limited = free.with_joint_limits(crate::model::mechanism::JointLimits {
            max_bend: Some(0.9),
            ..crate::model::mechanism::JointLimits::NONE
        });
        let res = BoundResolution {
            n_rings: 3,
            n_z: 24,
            n_s: 48,
        };
        let margins = MARGINS;
        for (m, xi_x) in [free, limited]
            .into_iter()
            .flat_map(|m| [0.0, 0.4, 0.9].map(|x| (m, x)))
        {
            let mut values = Vec::new();
            ring_values(&m, xi_x, &res, &margins, |v| values.push(v));
            let mut some = 0;
            for j in 0..res.n_z {
                for s in 0..res.n_s {
                    let r = TiltTorsion {
                        azimuth: TAU * j as f64 / res.n_z as f64,
                        tilt: xi_x,
                        torsion: TAU * s as f64 / res.n_s as f64,
                    }
                    .rotation();
                    let direct =
                        crate::eval::workspace::evaluate_rotation_classes(&m, &r, Some(&margins));
                    let got = &values[j * res.n_s + s];
                    assert_eq!(got.is_some(), direct.is_some(), "node ({j}, {s}) at {xi_x}");
                    if let (Some(a), Some(b)) = (got, direct) {
                        some += 1;
                        assert!((a.det_q - b.det_q).abs() < 1e-12);
                        assert!((a.det_m - b.det_m).abs() < 1e-12);
                        for c in 0..4 {
                            assert!((a.index[c] - b.index[c]).abs() <= 1e-11 * b.index[c]);
                        }
                    }
                }
            }
            assert!(some > res.n_z * res.n_s / 4, "only {some} admissible nodes");
            let ring = Ring::new(&m, xi_x, &res, &margins, m.limits_hardware());
            let mut with_loop = 0;
            for mode in Mode::all() {
                let grid =
                    TorusGrid::from_fn(res.n_z, res.n_s, |j, s| match &values[j * res.n_s + s] {
                        Some(c)
                            if c.admissible(&margins, mode.signs)
                                && c.keeps_limits(mode.elbow_class) =>
                        {
                            c.index[mode.elbow_class]
                        }
                        _ => f64::INFINITY,
                    });
                let want = min_level_with_cycle(&grid, (1, 0));
                assert_eq!(
                    ring.level_below(mode, f64::INFINITY),
                    want,
                    "{mode:?} at {xi_x}"
                );
                assert_eq!(ring.has_loop(mode), want.is_some());
                with_loop += usize::from(want.is_some());
            }
            assert!(with_loop > 0, "no mode has a loop at {xi_x}");
        }
    }

    /// Every answer of one problem, asked in one order on one shared ring cache, as text
    /// (`{:?}` of an `f64` names its bits, up to NaN payloads).
    fn answers_shared(mech: &Mechanism, xi_x_max: f64, res: BoundResolution) -> Vec<String> {
        let mut p = WorkspaceProblem::new(mech, xi_x_max, res, MARGINS, 2.0);
        let ranked = p.ranked_modes();
        let mut out = vec![format!("{ranked:?}")];
        for mode in Mode::all() {
            out.push(format!("{:?}", p.mode_surface(mode)));
            out.push(format!("{:?}", p.rate_curve(mode, &[0.5, 2.0, 8.0])));
        }
        out.push(format!("{:?}", p.reach(1e-2)));
        out.push(format!("{:?}", p.best_mode()));
        out.push(format!("{:?}", p.best_mode_or_reach(1e-2)));
        out
    }

    /// The same answers, each from a fresh problem (no cache shared).
    fn answers_fresh(mech: &Mechanism, xi_x_max: f64, res: BoundResolution) -> Vec<String> {
        let m = &MARGINS;
        let mut out = vec![format!("{:?}", ranked_modes(mech, xi_x_max, &res, m, 2.0))];
        for mode in Mode::all() {
            out.push(format!(
                "{:?}",
                mode_surface(mech, xi_x_max, &res, m, 2.0, mode)
            ));
            out.push(format!(
                "{:?}",
                surface_against_rate(mech, xi_x_max, &res, m, mode, &[0.5, 2.0, 8.0])
            ));
        }
        out.push(format!(
            "{:?}",
            fine_reach(mech, xi_x_max, &res, m, 2.0, 1e-2)
        ));
        out.push(format!("{:?}", best_mode(mech, xi_x_max, &res, m, 2.0)));
        out.push(format!(
            "{:?}",
            best_mode_or_reach(mech, xi_x_max, &res, m, 2.0, 1e-2)
        ));
        out
    }

    const SMALL: BoundResolution = BoundResolution {
        n_rings: 4,
        n_z: 12,
        n_s: 24,
    };

    /// The ring cache is a pure memo: on the reference design (feasible modes) and at a
    /// workspace too large for any mode (the reach's bisection), every answer of a shared
    /// problem equals bit for bit the answer of a fresh one; and the node values do not depend
    /// on the design's own elbows, so a problem serves every mode.
    #[test]
    fn shared_cache_answers_equal_fresh_answers() {
        for xi_x_max in [0.8, 1.6] {
            let m = reference_mechanism([Elbow::Plus; 3]);
            let shared = answers_shared(&m, xi_x_max, SMALL);
            assert_eq!(shared, answers_fresh(&m, xi_x_max, SMALL), "at {xi_x_max}");
            let other = m.with_elbows([Elbow::Minus, Elbow::Plus, Elbow::Minus]);
            assert_eq!(shared, answers_shared(&other, xi_x_max, SMALL));
        }
        let mut p = WorkspaceProblem::new(
            &reference_mechanism([Elbow::Plus; 3]),
            0.8,
            SMALL,
            MARGINS,
            2.0,
        );
        assert!(
            !p.ranked_modes().is_empty(),
            "the test covers no feasible mode"
        );
        assert_eq!(p.reach(1e-2), 0.8);
    }

    /// The reach by a route that shares nothing: per mode, the longest prefix of rings that
    /// admits a feasible labelling at level `+∞` (a fresh propagation of each prefix), then
    /// that mode's own bisection with the extra ring appended to a fresh grid; the problem's
    /// reach is the furthest mode's (a mode that stops rings earlier stops below every mode
    /// that passes them, and bisecting modes in step keeps the furthest path).
    fn reach_mode_by_mode(p: &mut WorkspaceProblem, tolerance: f64) -> f64 {
        let n = p.n;
        let mut best = 0.0f64;
        for mode in Mode::all() {
            let full = p.surface_grid(mode, n - 1);
            let prefix = |k: usize| SurfaceGrid {
                rings: full.rings[..k].to_vec(),
                costs: full.costs[..k * full.n_z * full.n_s].to_vec(),
                ..full.clone()
            };
            let admits = |g: &SurfaceGrid| {
                crate::design::surface::least_labelling(g, &g.steps(p.rate), f64::INFINITY)
                    .is_some()
            };
            let k = (1..=n).take_while(|&k| admits(&prefix(k))).count();
            let reach = match k {
                0 => 0.0,
                k if k == n => p.xi_x_max,
                k => {
                    let (mut lo, mut hi) = (p.ring_x(k - 1), p.ring_x(k));
                    while hi - lo > tolerance {
                        let mid = 0.5 * (lo + hi);
                        let mut g = prefix(k);
                        g.rings.push(mid);
                        p.fresh_ring(mid).costs_into(mode, &mut g.costs);
                        if admits(&g) {
                            lo = mid;
                        } else {
                            hi = mid;
                        }
                    }
                    lo
                }
            };
            best = best.max(reach);
        }
        best
    }

    /// The reach, which decides modes admissible in the same cells once (the elbow classes
    /// of one sign pair, without joint limits) and bisects only where they differ, equals the
    /// furthest mode's reach found mode by mode with fresh propagations, bit for bit: on 80
    /// random designs and workspaces, half of them with a joint range (which makes the elbow
    /// classes differ). The cases cover the bisection with modes decided together and apart.
    /// The best mode, which decides first whether any mode's rings admit a field, is the first
    /// of the ranking of every mode's surface bound.
    #[test]
    fn reach_equals_the_furthest_mode_by_mode() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(30);
        let (mut bisected, mut shared_groups, mut split_groups, mut feasible) = (0, 0, 0, 0);
        for case in 0..80 {
            let elbow = |b: bool| if b { Elbow::Plus } else { Elbow::Minus };
            let m = Mechanism::try_new(
                1.0,
                rng.gen_range(0.5..1.5),
                rng.gen_range(0.3..1.3),
                rng.gen_range(-0.8..0.8),
                rng.gen_range(0.8..2.5),
                rng.gen_range(0.8..2.5),
                [elbow(rng.gen()), elbow(rng.gen()), elbow(rng.gen())],
            )
            .expect("a valid design");
            let m = if case % 2 == 1 {
                m.with_joint_limits(crate::model::mechanism::JointLimits {
                    max_bend: Some(rng.gen_range(0.6..1.4)),
                    ..crate::model::mechanism::JointLimits::NONE
                })
            } else {
                m
            };
            let xi_x_max = rng.gen_range(0.3..1.8);
            let mut shared = WorkspaceProblem::new(&m, xi_x_max, SMALL, MARGINS, 2.0);
            let mut fresh = WorkspaceProblem::new(&m, xi_x_max, SMALL, MARGINS, 2.0);
            let got = shared.reach(1e-3);
            let want = reach_mode_by_mode(&mut fresh, 1e-3);
            assert_eq!(
                got.to_bits(),
                want.to_bits(),
                "case {case}: {got} against {want}"
            );
            // The best mode, which screens modes by their shared reach first, is the ranking's
            // first (which decides every mode's surface bound), up to ties.
            let best = shared.best_mode().best.map(|b| tie_key(b.surface));
            let ranked = fresh.ranked_modes().first().map(|b| tie_key(b.surface));
            assert_eq!(best, ranked, "case {case}");
            feasible += usize::from(best.is_some());
            if got > 0.0 && got < xi_x_max {
                bisected += 1;
                // Whether the modes of one sign pair were decided together here.
                let k = (0..SMALL.n_rings)
                    .take_while(|&i| shared.ring_x(i) <= got)
                    .count();
                let together = Mode::all().into_iter().any(|a| {
                    Mode::all().into_iter().any(|b| {
                        a.signs == b.signs
                            && a.elbow_class < b.elbow_class
                            && shared.ring_wise_reach(a) >= k
                            && shared.same_admissible(a, b, k)
                    })
                });
                if together {
                    shared_groups += 1;
                } else {
                    split_groups += 1;
                }
            }
        }
        assert!(bisected >= 20, "only {bisected} cases bisect");
        assert!(feasible >= 10, "only {feasible} cases have a best mode");
        assert!(
            shared_groups >= 5,
            "only {shared_groups} cases share a group"
        );
        assert!(
            split_groups >= 3,
            "only {split_groups} cases decide every class apart"
        );
    }

    proptest::proptest! {
        #![proptest_config(crate::test_support::proptest_config(6))]
        /// The same on random designs and workspaces.
        #[test]
        fn shared_cache_is_a_pure_memo_on_random_designs(
            (m, pose) in crate::test_support::arb_case()
        ) {
            let xi_x_max = 0.2 + pose.xi_x;
            proptest::prop_assert_eq!(
                answers_shared(&m, xi_x_max, SMALL),
                answers_fresh(&m, xi_x_max, SMALL)
            );
        }
    }
}
