//! The choice of poses: [`select_poses`] picks `n` of many candidate poses (each a block of
//! rows of the weighted, column-scaled identification Jacobian of the parent module) to maximise
//! the determinant of the reduced information of the parameters of interest, by a greedy start
//! and Fedorov exchange passes kept exact by determinant-lemma and Woodbury updates.

use nalgebra::{Cholesky, DMatrix, DVector, Dyn};

use super::{check_candidates, design_quality, DesignQuality, ObservabilityError};

/// The result of [`select_poses`].
#[derive(Debug, Clone, PartialEq)]
pub struct Selection {
    /// The chosen candidates (indices into the candidates, ascending, each at most once).
    pub chosen: Vec<usize>,
    /// Their quality: indices and worst standard error of their reduced information (without
    /// the ridge the search uses).
    pub quality: DesignQuality,
    /// Swaps the exchange passes made after the greedy start.
    pub exchanges: usize,
    /// Exchange passes run (the last one found no improving swap when `converged`).
    pub passes: usize,
    /// Whether the last pass found no swap that improves the criterion (always, unless the
    /// passes stopped at their cap of [`MAX_PASSES`]).
    pub converged: bool,
}

/// The cap on exchange passes. Every accepted swap raises the criterion by more than
/// [`IMPROVEMENT`], so the passes end by themselves; the cap only bounds the time.
pub const MAX_PASSES: usize = 100;

/// The least rise of `ln det` of the reduced information for which a swap is made: below it a
/// difference is rounding, and requiring it makes the exchange terminate.
pub const IMPROVEMENT: f64 = 1e-9;

/// The ridge, relative to the mean information one candidate carries on each column: a prior
/// of `RIDGE` candidate's worth on every unknown, so that the criterion is finite while the
/// chosen poses cannot yet determine all unknowns (the greedy start, or unknowns no pose
/// determines). At 1e-8 of a pose it changes no choice among designs that do determine them.
pub const RIDGE: f64 = 1e-8;

/// Chooses `n` of the candidate poses (each used at most once, since a user measures a pose
/// once and a repeated pose adds no new geometry) to maximise `ln det` of the reduced
/// information of the parameters of interest (D-optimality for them, "Ds-optimality"; O1 is its
/// `2r`-th root per pose).
///
/// `candidates[i]` is pose `i`'s rows of the weighted, column-scaled Jacobian (module docs), all
/// with the same `p + q` columns, the last `nuisance = q` of them nuisance unknowns.
///
/// The criterion is evaluated as `ln det M − ln det N`, `M` the information of all `p + q`
/// unknowns and `N` that of the nuisance block alone, which equals `ln det` of the Schur
/// complement [`reduced_information`](super::reduced_information); both get the ridge [`RIDGE`] (so the complement is that
/// of the ridged matrix). The search: a greedy start adds, one at a time, the candidate that
/// raises the criterion most; then exchange passes (Fedorov's exchange in the modified form of
/// Cook & Nachtsheim, *A comparison of algorithms for constructing exact D-optimal designs*,
/// Technometrics 22(3), 1980) visit each chosen pose in turn and swap it for the outside
/// candidate that raises the criterion most, if that is by more than [`IMPROVEMENT`], until a
/// pass makes no swap. Each swap's value is exact, from the determinant lemma on the rank-k
/// changes of `M` and `N` (k the rows of the two poses), with `M⁻¹`, `N⁻¹` and every candidate's
/// `X_i M⁻¹ X_iᵀ` kept up to date by the Woodbury identity and recomputed directly after every
/// pass. Deterministic: ties go to the lowest index.
///
/// The result is a local optimum for single swaps, not necessarily the global one (which is a
/// combinatorial search).
pub fn select_poses(
    candidates: &[DMatrix<f64>],
    nuisance: usize,
    n: usize,
) -> Result<Selection, ObservabilityError> {
    let columns = check_candidates(candidates, nuisance)?;
    if n == 0 {
        return Err(ObservabilityError::NoPoses);
    }
    if n > candidates.len() {
        return Err(ObservabilityError::TooFewCandidates {
            wanted: n,
            available: candidates.len(),
        });
    }
    let blocks = Blocks::new(candidates);
    let ridge = ridge(&blocks)?;
    let mut full = Tracker::new(&blocks.x, ridge.clone());
    let mut nuisance_block = (nuisance > 0).then(|| {
        Tracker::new(
            &blocks.x.columns(columns - nuisance, nuisance).into_owned(),
            ridge[columns - nuisance..].to_vec(),
        )
    });
    let mut search = Search {
        blocks: &blocks,
        chosen: Vec::with_capacity(n),
        inside: vec![false; candidates.len()],
    };
    search.refresh(&mut full, nuisance_block.as_mut());
    search.greedy(&mut full, nuisance_block.as_mut(), n);
    let (exchanges, passes, converged) = if n < candidates.len() {
        search.exchange(&mut full, nuisance_block.as_mut())
    } else {
        (0, 0, true)
    };
    let mut chosen = search.chosen;
    chosen.sort_unstable();
    let quality = design_quality(candidates, &chosen, nuisance)?;
    Ok(Selection {
        chosen,
        quality,
        exchanges,
        passes,
        converged,
    })
}

/// The ridge on each column: [`RIDGE`] × the mean information one candidate carries on it (so
/// it scales with the column), or × the mean over the other columns where a column carries none.
fn ridge(blocks: &Blocks) -> Result<Vec<f64>, ObservabilityError> {
    let candidates = blocks.count() as f64;
    let per_column: Vec<f64> = blocks
        .x
        .column_iter()
        .map(|c| c.norm_squared() / candidates)
        .collect();
    let informative: Vec<f64> = per_column.iter().copied().filter(|v| *v > 0.0).collect();
    if informative.is_empty() {
        return Err(ObservabilityError::NoInformation);
    }
    let fallback = informative.iter().sum::<f64>() / informative.len() as f64;
    Ok(per_column
        .iter()
        .map(|&v| RIDGE * if v > 0.0 { v } else { fallback })
        .collect())
}

/// All candidates' rows stacked (R × (p + q)), with each candidate's first row and row count.
struct Blocks {
    x: DMatrix<f64>,
    offset: Vec<usize>,
    size: Vec<usize>,
}

impl Blocks {
    fn new(candidates: &[DMatrix<f64>]) -> Self {
        let size: Vec<usize> = candidates.iter().map(|c| c.nrows()).collect();
        let offset: Vec<usize> = size
            .iter()
            .scan(0, |next, &k| {
                let at = *next;
                *next += k;
                Some(at)
            })
            .collect();
        let rows: usize = size.iter().sum();
        let mut x = DMatrix::zeros(rows, candidates[0].ncols());
        for (block, &at) in candidates.iter().zip(&offset) {
            x.rows_mut(at, block.nrows()).copy_from(block);
        }
        Self { x, offset, size }
    }

    fn count(&self) -> usize {
        self.size.len()
    }
}

/// The information `M = ridge + Σ_{chosen} X_iᵀ X_i` over some of the columns, kept as `ln det M`,
/// `M⁻¹`, every candidate's `G_i = X_i M⁻¹ X_iᵀ` (its rows' leverage) and `ln det(I + G_i)`
/// (the gain of adding it).
///
/// The rows are kept transposed (`Xᵀ`, one column per row of a candidate) so that a candidate's
/// rows, and every product of all rows with a few, are contiguous columns.
struct Tracker {
    /// All candidates' rows over this tracker's columns, transposed (c × R).
    xt: DMatrix<f64>,
    ridge: Vec<f64>,
    log_det: f64,
    inverse: DMatrix<f64>,
    leverage: Vec<DMatrix<f64>>,
    add_gain: Vec<f64>,
}

/// What removing one chosen pose `j` does, for evaluating every swap with it: `ln det(I − G_j)`
/// and `Hᵀ = L⁻¹ X_j M⁻¹ Xᵀ` with `L Lᵀ = I − G_j` (k_j × R).
struct Removal {
    log_det: f64,
    h_t: DMatrix<f64>,
}

/// `Σ_l a[l]·b[l]` over two equally long slices.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Column `r` of a column-major matrix with `rows` rows.
fn column(data: &[f64], rows: usize, r: usize) -> &[f64] {
    &data[r * rows..(r + 1) * rows]
}

impl Tracker {
    /// A tracker over `x`'s columns (R × c, all candidates' rows).
    fn new(x: &DMatrix<f64>, ridge: Vec<f64>) -> Self {
        let c = x.ncols();
        Self {
            xt: x.transpose(),
            ridge,
            log_det: 0.0,
            inverse: DMatrix::zeros(c, c),
            leverage: Vec::new(),
            add_gain: Vec::new(),
        }
    }

    /// Recomputes everything from the chosen poses directly (Cholesky of `M`).
    fn refresh(&mut self, blocks: &Blocks, chosen: &[usize]) {
        let mut m = DMatrix::from_diagonal(&DVector::from_column_slice(&self.ridge));
        for &i in chosen {
            for r in blocks.offset[i]..blocks.offset[i] + blocks.size[i] {
                let row = self.xt.column(r);
                m.ger(1.0, &row, &row, 1.0);
            }
        }
        let m = (&m + m.transpose()) * 0.5;
        // The ridge is positive on every column, so M is positive definite.
        let cholesky = Cholesky::new(m).expect("a positive ridge makes M positive definite");
        self.log_det = cholesky.ln_determinant();
        self.inverse = cholesky.inverse();
        let yt = &self.inverse * &self.xt; // M⁻¹ Xᵀ
        let c = self.xt.nrows();
        let (x, y) = (self.xt.as_slice(), yt.as_slice());
        self.leverage = (0..blocks.count())
            .map(|i| {
                let (at, k) = (blocks.offset[i], blocks.size[i]);
                let mut g = DMatrix::zeros(k, k);
                for b in 0..k {
                    for a in b..k {
                        let v = dot(column(x, c, at + a), column(y, c, at + b));
                        g[(a, b)] = v;
                        g[(b, a)] = v;
                    }
                }
                g
            })
            .collect();
        self.update_add_gains();
    }

    /// `ln det(I + G_i)` of every candidate, from the current leverages.
    fn update_add_gains(&mut self) {
        let mut buffer = Vec::new();
        self.add_gain = self
            .leverage
            .iter()
            .map(|g| {
                let k = g.nrows();
                buffer.clear();
                buffer.extend_from_slice(g.as_slice());
                for a in 0..k {
                    buffer[a * k + a] += 1.0;
                }
                // I + G with G ⪰ 0 is positive definite; rounding cannot break that here.
                log_det_spd(&mut buffer, k).unwrap_or(f64::NEG_INFINITY)
            })
            .collect();
    }

    /// `ln det(I − G_j)` and its Cholesky factor, or `None` if removing chosen pose `j` would
    /// leave `M` singular to working precision.
    fn removal_factor(&self, j: usize) -> Option<Cholesky<f64, Dyn>> {
        let k = self.leverage[j].nrows();
        Cholesky::new(DMatrix::identity(k, k) - &self.leverage[j])
    }

    /// The removal of chosen pose `j`, or `None` if removing it would leave `M` singular to
    /// working precision (no swap with it is then evaluated).
    fn removal(&self, blocks: &Blocks, j: usize) -> Option<Removal> {
        let (at, k) = (blocks.offset[j], blocks.size[j]);
        let cholesky = self.removal_factor(j)?;
        let l_inverse = cholesky
            .l()
            .solve_lower_triangular(&DMatrix::identity(k, k))?;
        // L⁻¹ X_j M⁻¹, then times Xᵀ: one product with all rows.
        let w = l_inverse * (&self.inverse * self.xt.columns(at, k)).transpose();
        Some(Removal {
            log_det: cholesky.ln_determinant(),
            h_t: w * &self.xt,
        })
    }

    /// An upper bound on [`Tracker::swap_gain`] at a fraction of its cost:
    /// `ln det(I − G_j) + ln det(I + G_i) + ‖H_i‖²`, since `ln det(A + E) ≤ ln det A + tr(A⁻¹E)`
    /// (concavity) and `A⁻¹ ⪯ I` for `A = I + G_i`.
    fn swap_gain_bound(&self, blocks: &Blocks, removal: &Removal, i: usize) -> f64 {
        let (at, k) = (blocks.offset[i], blocks.size[i]);
        let kj = removal.h_t.nrows();
        let h = &removal.h_t.as_slice()[at * kj..(at + k) * kj];
        removal.log_det + self.add_gain[i] + dot(h, h)
    }

    /// `ln det` gain of swapping the removed pose for candidate `i`:
    /// `ln det(I − G_j) + ln det(I + G_i + G_ij (I − G_j)⁻¹ G_ji)`, where the second term is the
    /// gain of adding `i` to `M − X_jᵀ X_j` (Woodbury), and `G_ij (I − G_j)⁻¹ G_ji = H_i H_iᵀ`.
    fn swap_gain(
        &self,
        blocks: &Blocks,
        removal: &Removal,
        i: usize,
        buffer: &mut Vec<f64>,
    ) -> f64 {
        let (at, k) = (blocks.offset[i], blocks.size[i]);
        let (h, kj) = (removal.h_t.as_slice(), removal.h_t.nrows());
        buffer.clear();
        buffer.extend_from_slice(self.leverage[i].as_slice());
        // Only the lower triangle: log_det_spd reads no other.
        for b in 0..k {
            let hb = column(h, kj, at + b);
            for a in b..k {
                buffer[b * k + a] += dot(column(h, kj, at + a), hb);
            }
            buffer[b * k + b] += 1.0;
        }
        removal.log_det + log_det_spd(buffer, k).unwrap_or(f64::NEG_INFINITY)
    }

    /// Adds candidate `add` and removes `remove` (if any), by the Woodbury identity on
    /// `M' = M + Uᵀ S U`, `U = [X_add; X_remove]`, `S = diag(I, −I)`:
    /// `M'⁻¹ = M⁻¹ − V K⁻¹ Vᵀ` with `V = M⁻¹ Uᵀ`, `K = S + U V` (symmetric), and so
    /// `G_i' = G_i − P_i K⁻¹ P_iᵀ` with `P = X V`. `gain` is the change of `ln det M`, already
    /// computed by the caller. Returns false if `K` is singular to working precision (the
    /// caller then refreshes).
    fn update(&mut self, blocks: &Blocks, add: usize, remove: Option<usize>, gain: f64) -> bool {
        let c = self.xt.nrows();
        let parts: Vec<(usize, f64)> = std::iter::once((add, 1.0))
            .chain(remove.map(|j| (j, -1.0)))
            .collect();
        let rows: usize = parts.iter().map(|(i, _)| blocks.size[*i]).sum();
        let mut ut = DMatrix::zeros(c, rows);
        let mut signs = Vec::with_capacity(rows);
        let mut next = 0;
        for &(i, sign) in &parts {
            let k = blocks.size[i];
            ut.columns_mut(next, k)
                .copy_from(&self.xt.columns(blocks.offset[i], k));
            signs.extend(std::iter::repeat_n(sign, k));
            next += k;
        }
        let v = &self.inverse * &ut; // c × rows
        let mut k_matrix = ut.tr_mul(&v);
        for (a, s) in signs.iter().enumerate() {
            k_matrix[(a, a)] += s;
        }
        let Some(k_inverse) = k_matrix.lu().try_inverse() else {
            return false;
        };
        let vk = &v * &k_inverse;
        self.inverse -= &vk * v.transpose();
        self.inverse = (&self.inverse + self.inverse.transpose()) * 0.5;
        let pt = v.transpose() * &self.xt; // rows × R: Pᵀ = Vᵀ Xᵀ
        let qt = &k_inverse * &pt; // K⁻¹ Pᵀ
        let (p, q) = (pt.as_slice(), qt.as_slice());
        for i in 0..blocks.count() {
            let (at, k) = (blocks.offset[i], blocks.size[i]);
            let g = &mut self.leverage[i];
            for b in 0..k {
                for a in b..k {
                    let change = dot(column(q, rows, at + a), column(p, rows, at + b));
                    g[(a, b)] -= change;
                    if a != b {
                        g[(b, a)] -= change;
                    }
                }
            }
        }
        self.update_add_gains();
        self.log_det += gain;
        true
    }
}

/// The state of one search: the chosen poses, in the order of their slots.
struct Search<'a> {
    blocks: &'a Blocks,
    chosen: Vec<usize>,
    inside: Vec<bool>,
}

impl Search<'_> {
    fn refresh(&self, full: &mut Tracker, nuisance: Option<&mut Tracker>) {
        full.refresh(self.blocks, &self.chosen);
        if let Some(t) = nuisance {
            t.refresh(self.blocks, &self.chosen);
        }
    }

    /// Makes a swap (or, with `remove` `None`, an addition) in both trackers; refreshes them
    /// if an update fails.
    fn apply(
        &self,
        full: &mut Tracker,
        mut nuisance: Option<&mut Tracker>,
        add: usize,
        remove: Option<usize>,
        gains: (f64, f64),
    ) {
        let mut ok = full.update(self.blocks, add, remove, gains.0);
        if let Some(t) = nuisance.as_deref_mut() {
            ok &= t.update(self.blocks, add, remove, gains.1);
        }
        if !ok {
            self.refresh(full, nuisance);
        }
    }

    /// Adds `n` poses one at a time, each the one that raises the criterion most.
    fn greedy(&mut self, full: &mut Tracker, mut nuisance: Option<&mut Tracker>, n: usize) {
        for step in 0..n {
            let mut best: Option<(usize, f64)> = None;
            for i in (0..self.blocks.count()).filter(|&i| !self.inside[i]) {
                let gain = full.add_gain[i] - nuisance.as_deref().map_or(0.0, |t| t.add_gain[i]);
                if best.is_none_or(|b| gain > b.1) {
                    best = Some((i, gain));
                }
            }
            let (i, _) = best.expect("n ≤ candidates leaves one outside");
            let gains = (
                full.add_gain[i],
                nuisance.as_deref().map_or(0.0, |t| t.add_gain[i]),
            );
            self.chosen.push(i);
            self.inside[i] = true;
            self.apply(full, nuisance.as_deref_mut(), i, None, gains);
            // While the ridge dominates, M⁻¹ is large and the updates subtract large numbers:
            // recompute directly now and then so that rounding cannot build up.
            if (step + 1) % 16 == 0 {
                self.refresh(full, nuisance.as_deref_mut());
            }
        }
        self.refresh(full, nuisance);
    }

    /// The best swap of chosen pose `j` for an outside candidate, if one raises the criterion by
    /// more than [`IMPROVEMENT`]: (candidate, full gain, nuisance gain). Exact: a candidate is
    /// skipped only when an upper bound on its gain (the full tracker's bound minus a lower
    /// bound on the nuisance gain, `ln det(I − G_j) + ln det(I + G_i)` since `H_i H_iᵀ ⪰ 0`)
    /// shows it cannot beat the best so far.
    fn best_swap(
        &self,
        full: &Tracker,
        nuisance: Option<&Tracker>,
        j: usize,
    ) -> Option<(usize, f64, f64)> {
        let removal_full = full.removal(self.blocks, j)?;
        let nuisance_floor = match nuisance {
            Some(t) => Some(t.removal_factor(j)?.ln_determinant()),
            None => None,
        };
        let mut removal_nuisance = None;
        let mut buffer = Vec::new();
        let mut best: Option<(usize, f64, f64)> = None;
        let mut to_beat = IMPROVEMENT;
        for i in (0..self.blocks.count()).filter(|&i| !self.inside[i]) {
            let floor = match (nuisance, nuisance_floor) {
                (Some(t), Some(f)) => f + t.add_gain[i],
                _ => 0.0,
            };
            if full.swap_gain_bound(self.blocks, &removal_full, i) - floor <= to_beat {
                continue;
            }
            let gain_full = full.swap_gain(self.blocks, &removal_full, i, &mut buffer);
            if gain_full - floor <= to_beat {
                continue;
            }
            let gain_nuisance = match nuisance {
                Some(t) => {
                    if removal_nuisance.is_none() {
                        removal_nuisance = Some(t.removal(self.blocks, j)?);
                    }
                    let r = removal_nuisance.as_ref().expect("set just above");
                    t.swap_gain(self.blocks, r, i, &mut buffer)
                }
                None => 0.0,
            };
            if gain_full - gain_nuisance > to_beat {
                to_beat = gain_full - gain_nuisance;
                best = Some((i, gain_full, gain_nuisance));
            }
        }
        best
    }

    /// Exchange passes until one makes no swap: (swaps, passes, converged).
    fn exchange(
        &mut self,
        full: &mut Tracker,
        mut nuisance: Option<&mut Tracker>,
    ) -> (usize, usize, bool) {
        let mut swaps = 0;
        for pass in 1..=MAX_PASSES {
            let mut improved = false;
            for slot in 0..self.chosen.len() {
                let j = self.chosen[slot];
                if let Some((i, gain_full, gain_nuisance)) =
                    self.best_swap(full, nuisance.as_deref(), j)
                {
                    self.chosen[slot] = i;
                    self.inside[i] = true;
                    self.inside[j] = false;
                    swaps += 1;
                    improved = true;
                    self.apply(
                        full,
                        nuisance.as_deref_mut(),
                        i,
                        Some(j),
                        (gain_full, gain_nuisance),
                    );
                }
            }
            self.refresh(full, nuisance.as_deref_mut());
            if !improved {
                return (swaps, pass, true);
            }
        }
        (swaps, MAX_PASSES, false)
    }
}

/// `ln det` of a symmetric positive definite `k × k` matrix (column-major in `a`, overwritten
/// by its Cholesky factor), or `None` if it is not positive definite to working precision.
fn log_det_spd(a: &mut [f64], k: usize) -> Option<f64> {
    let mut log_det = 0.0;
    for j in 0..k {
        let mut d = a[j * k + j];
        for l in 0..j {
            d -= a[l * k + j] * a[l * k + j];
        }
        if d.is_nan() || d <= 0.0 {
            return None;
        }
        let diagonal = d.sqrt();
        a[j * k + j] = diagonal;
        log_det += d.ln();
        for i in j + 1..k {
            let mut s = a[j * k + i];
            for l in 0..j {
                s -= a[l * k + i] * a[l * k + j];
            }
            a[j * k + i] = s / diagonal;
        }
    }
    Some(log_det)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibration::observability::reduced_information;
    use crate::calibration::observability::tests::{assert_close, seeded};

    /// A random problem of 12 candidates of 1–4 rows over 6 columns (the last 2 nuisance), the
    /// columns' scales 1–6.
    fn tracked_problem() -> (Blocks, Vec<f64>) {
        let candidates: Vec<DMatrix<f64>> = (0..12)
            .map(|i| {
                let mut m = seeded(1 + i % 4, 6, i as u64);
                for (c, mut column) in m.column_iter_mut().enumerate() {
                    column *= 1.0 + c as f64;
                }
                m
            })
            .collect();
        let blocks = Blocks::new(&candidates);
        let ridge = ridge(&blocks).unwrap();
        (blocks, ridge)
    }

    #[test]
    fn updates_agree_with_recomputing_and_gains_with_determinants() {
        let (blocks, ridge) = tracked_problem();
        let mut chosen = vec![0, 3, 5, 8];
        let mut tracker = Tracker::new(&blocks.x, ridge.clone());
        tracker.refresh(&blocks, &chosen);
        let mut buffer = Vec::new();
        // Additions, then swaps: each gain against the direct ln det, then the kept state
        // against a direct recomputation.
        for (add, remove) in [
            (1, None),
            (2, Some(0)),
            (11, Some(5)),
            (7, Some(2)),
            (9, None),
        ] {
            let gain = match remove {
                None => tracker.add_gain[add],
                Some(j) => {
                    let removal = tracker.removal(&blocks, j).unwrap();
                    tracker.swap_gain(&blocks, &removal, add, &mut buffer)
                }
            };
            assert!(tracker.update(&blocks, add, remove, gain));
            chosen.retain(|&i| Some(i) != remove);
            chosen.push(add);
            let mut direct = Tracker::new(&blocks.x, ridge.clone());
            direct.refresh(&blocks, &chosen);
            assert_close(tracker.log_det, direct.log_det, 1e-10, "ln det");
            assert!((&tracker.inverse - &direct.inverse).amax() <= 1e-9 * direct.inverse.amax());
            for (a, b) in tracker.leverage.iter().zip(&direct.leverage) {
                assert!((a - b).amax() <= 1e-9 * b.amax().max(1.0));
            }
        }
    }

    #[test]
    fn the_criterion_is_ln_det_of_the_reduced_information() {
        // ln det M − ln det N (the two trackers) against ln det of the Schur complement of the
        // same ridged information.
        let (blocks, ridge) = tracked_problem();
        let chosen = [1, 2, 4, 6, 10];
        let mut full = Tracker::new(&blocks.x, ridge.clone());
        let mut nuisance = Tracker::new(&blocks.x.columns(4, 2).into_owned(), ridge[4..].to_vec());
        full.refresh(&blocks, &chosen);
        nuisance.refresh(&blocks, &chosen);
        let mut m = DMatrix::from_diagonal(&DVector::from_column_slice(&ridge));
        for &i in &chosen {
            let rows = blocks.x.rows(blocks.offset[i], blocks.size[i]);
            m += rows.transpose() * rows;
        }
        let reduced = reduced_information(&m, 2).unwrap();
        assert_close(
            full.log_det - nuisance.log_det,
            reduced.lu().determinant().ln(),
            1e-10,
            "criterion",
        );
    }
}
