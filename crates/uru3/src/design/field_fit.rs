//! Fitting a redundant-angle field to a design: the design flow's last step, which turns the
//! best design's bound into a field that can be driven.
//!
//! 1. On every knot ring, the minimax torsion loop that is a graph over `xi_z`
//!    ([`crate::design::torus::bottleneck_graph_loop`]) on the design's cost torus: the best a
//!    continuous field can do on that ring, up to the grid.
//! 2. Its Fourier series of the field's order (the samples are uniform in `xi_z`, so this is the
//!    discrete Fourier transform, the least-squares fit). The constant terms of successive rings
//!    are put on the same branch (multiples of 2π) so the rings join continuously; at the
//!    vertical the torsion is the best constant.
//! 3. A polish of all coefficients together by the optimiser of [`crate::design::optimisation`] on the
//!    field's own worst index over a workspace grid, with margins as penalties.
//!
//! The surface kind ([`fit_surface_field`]) starts instead from the surface bound's discrete
//! field: its labels, smoothed, are the samples of a least-squares B-spline surface
//! ([`fit_surface`], the thin-plate penalised fit of [`SurfaceSample`]s), then polished the same
//! way. The model layer ([`crate::model::field`]) defines what a field is; this module how one
//! is found.

use crate::design::bounds::ring_torus;
use crate::design::optimisation::{minimise, Observer, SolverSettings};
use crate::design::torus::{bottleneck_graph_loop, TorusGrid};
use crate::eval::batch::{Batch, Code, Columns};
use crate::eval::kernel::{KernelDesign, Poses};
use crate::eval::workspace::{evaluate_pose, PointValue, Resolution};
use crate::model::field::{bspline_basis, Field, FieldError, FieldKind, MAX_SURFACE_CELLS};
use crate::model::field::{harmonics, polar_tilts};
use crate::model::mechanism::Mechanism;
use crate::model::modes::{Margins, Signs};
use crate::model::pose::Pose;
use metaheuristics_nature as mh;
use std::f64::consts::TAU;

/// Which optimiser polishes the field's coefficients (compared in the README: CMA-ES wins on
/// this many-variable, continuous minimax problem).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PolishSolver {
    /// CMA-ES (`cmaes` crate) from the fitted start.
    CmaEs,
    /// Differential evolution (`metaheuristics-nature`) in a box around the fitted start.
    DifferentialEvolution,
}

/// Settings of the fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitSettings {
    /// Fourier order n.
    pub order: usize,
    /// Knots in `xi_x` (≥ 2), uniform on `[0, xi_x_max]`.
    pub knots: usize,
    /// Torus grid of the per-ring loops: tilt directions.
    pub n_z: usize,
    /// Torus grid: torsions.
    pub n_s: usize,
    /// Workspace grid of the polish objective.
    pub polish_grid: Resolution,
    /// Objective evaluations of the polish (0 = none).
    pub polish_budget: usize,
    /// Seed of the polish.
    pub seed: u64,
    /// Solver of the polish.
    pub solver: PolishSolver,
    /// Factor (≥ 1) on the margins inside the polish objective: the evaluation refines the
    /// least determinants between grid samples, so a field that only just meets the margins on
    /// the polish grid may not meet them there.
    pub margin_factor: f64,
}

/// Why no field could be fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// Some knot ring has no admissible graph loop.
    #[error("no continuous admissible torsion loop on the ring xi_x = {xi_x:.4} rad")]
    NoLoop {
        /// The ring.
        xi_x: f64,
    },
    /// The coefficients did not make a valid field.
    #[error(transparent)]
    Field(#[from] FieldError),
}

/// Penalised worst index of a field over a grid: the largest index if every sample is
/// admissible, else `1e3 + 1e3 · (largest margin, joint-range or clearance deficit; the
/// clearance's relative to rp)`, `1e4 · (1 + reach excess)` at the
/// first unreachable sample, `1e5` at a singular one, so that the optimiser is drawn back into
/// the admissible set.
pub fn field_objective(
    mech: &Mechanism,
    field: &Field,
    xi_x_max: f64,
    grid: Resolution,
    margins: &Margins,
    signs: Signs,
) -> f64 {
    let xi_z: Vec<f64> = (0..grid.n_z).map(|j| grid.xi_z(j)).collect();
    let trig: Vec<Vec<(f64, f64)>> = xi_z.iter().map(|&z| harmonics(field.order(), z)).collect();
    objective_of_phi(mech, xi_x_max, grid, margins, signs, |x, phi| {
        let row = field.row(x);
        for (j, p) in phi.iter_mut().enumerate() {
            *p = row.phi_with(xi_z[j], &trig[j]);
        }
    })
}

/// [`field_objective`] with the field's `phi` on each ring of `grid` given by `ring_phi(xi_x,
/// phi)`, which fills `phi[j]` for `xi_z = grid.xi_z(j)` (rad).
fn objective_of_phi(
    mech: &Mechanism,
    xi_x_max: f64,
    grid: Resolution,
    margins: &Margins,
    signs: Signs,
    mut ring_phi: impl FnMut(f64, &mut [f64]),
) -> f64 {
    let k = KernelDesign::new(mech);
    let inv_rp = 1.0 / mech.rp();
    let xi_z: Vec<f64> = (0..grid.n_z).map(|j| grid.xi_z(j)).collect();
    let mut xi_x = vec![0.0; grid.n_z];
    let mut phi = vec![0.0; grid.n_z];
    let mut out = Batch::new(
        grid.n_z,
        Columns {
            per_source: false,
            measures: true,
        },
    );
    let mut worst: f64 = 0.0;
    let mut deficit: f64 = 0.0;
    for i in 0..grid.n_x {
        let x = grid.xi_x(xi_x_max, i);
        xi_x.fill(x);
        ring_phi(x, &mut phi);
        k.evaluate_many(
            Poses {
                xi_z: &xi_z,
                xi_x: &xi_x,
                phi: &phi,
            },
            &mut out,
        );
        // Column by column (no records built).
        for j in 0..grid.n_z {
            match out.code[j] {
                Code::Ok => {}
                // Graded, so the optimiser is led back into reach.
                Code::Unreachable => return 1e4 * (1.0 + out.reach_excess[j]),
                _ => return 1e5,
            }
            worst = worst.max(out.index[j]);
            deficit = deficit
                .max(margins.det_q - out.det_q[j] * signs.det_q as f64)
                .max(margins.det_m - out.det_m[j] * signs.det_m as f64)
                .max(margins.limb - out.min_limb[j])
                .max(margins.limb - out.min_elbow[j])
                // Joint ranges: a negative slack is the deficit; `+∞` when unlimited.
                .max(-out.joint_slack[j])
                // Clearance: the shortfall relative to rp (0 when kept or not checked).
                .max(out.clearance_shortfall[j] * inv_rp);
        }
    }
    if deficit > 0.0 {
        1e3 + 1e3 * deficit
    } else {
        worst
    }
}

/// Least-squares Fourier coefficients `[c0, a1, b1, …]` of uniform samples `v[j]` at
/// `xi_z = 2πj/N`.
fn fourier(v: &[f64], order: usize) -> Vec<f64> {
    let n = v.len() as f64;
    let mut out = vec![v.iter().sum::<f64>() / n];
    for k in 1..=order {
        let (mut a, mut b) = (0.0, 0.0);
        for (j, x) in v.iter().enumerate() {
            let (s, c) = (k as f64 * TAU * j as f64 / n).sin_cos();
            a += x * c;
            b += x * s;
        }
        // The Nyquist harmonic (2k = N) has half weight in the DFT's least-squares fit.
        let w = if 2 * k == v.len() { 1.0 } else { 2.0 };
        out.push(w * a / n);
        out.push(w * b / n);
    }
    out
}

/// The initial (unpolished) torsion field from the per-ring minimax loops.
pub fn initial_torsion_field(
    mech: &Mechanism,
    signs: Signs,
    xi_x_max: f64,
    margins: &Margins,
    s: &FitSettings,
) -> Result<Field, FitError> {
    let knots = Field::uniform_knots(xi_x_max, s.knots.max(2));
    let width = 1 + 2 * s.order;
    let step_cells = (2 * s.n_s).div_ceil(s.n_z).max(1);
    let mut coeffs: Vec<Vec<f64>> = Vec::with_capacity(knots.len());
    for (r, &x) in knots.iter().enumerate() {
        let torus = ring_torus(mech, x, s.n_z, s.n_s, margins, signs);
        let lp = bottleneck_graph_loop(&torus, step_cells).ok_or(FitError::NoLoop { xi_x: x })?;
        let mut row = vec![0.0; width];
        if r == 0 {
            // The vertical: torsion is one constant; take the best admissible one.
            let best = (0..s.n_s)
                .min_by(|&a, &b| torus.value(0, a).total_cmp(&torus.value(0, b)))
                .ok_or(FitError::NoLoop { xi_x: x })?;
            if !torus.value(0, best).is_finite() {
                return Err(FitError::NoLoop { xi_x: x });
            }
            row[0] = TAU * best as f64 / s.n_s as f64;
        } else {
            let sigma: Vec<f64> = lp
                .lift
                .iter()
                .map(|&l| TAU * l as f64 / s.n_s as f64)
                .collect();
            row = fourier(&sigma, s.order);
            let prev = coeffs[r - 1][0];
            row[0] -= TAU * ((row[0] - prev) / TAU).round();
        }
        coeffs.push(row);
    }
    Ok(Field::try_new(FieldKind::Torsion, s.order, knots, coeffs)?)
}

/// The paper's field (eq. 12) fitted the same way, ring by ring in `(xi_z, phi)`: the loops
/// have zero net turn in `phi`, so the torsion turns once per ring. Near the vertical no such
/// loop is admissible (the torsion must sweep through the constraint singularity `sigma = 0`),
/// so there the least-bad loop is taken, and at the vertical itself the innermost knot takes the
/// next ring's coefficients; the evaluation then reports the singular and margin-violating
/// samples: the paper's form cannot be continuous and singularity-free there.
pub fn fit_paper_field(
    mech: &Mechanism,
    signs: Signs,
    xi_x_max: f64,
    margins: &Margins,
    s: &FitSettings,
    _observer: &dyn Observer,
) -> Result<Field, FitError> {
    let knots = Field::uniform_knots(xi_x_max, s.knots.max(2));
    let step_cells = (2 * s.n_s).div_ceil(s.n_z).max(1);
    let mut coeffs: Vec<Vec<f64>> = Vec::with_capacity(knots.len());
    for &x in knots.iter().skip(1) {
        // Inadmissible cells are allowed at a price (the paper's form must cross the
        // constraint singularity near the vertical); singular or unreachable ones at a higher
        // one, so a loop always exists and is as good as the form allows.
        let torus = TorusGrid::from_fn(s.n_z, s.n_s, |j, p| {
            let z = TAU * j as f64 / s.n_z as f64;
            let phi = TAU * p as f64 / s.n_s as f64;
            match evaluate_pose(mech, &Pose::new(z, x, phi)) {
                PointValue::Ok(d) if d.admissible(margins, signs) => d.index,
                PointValue::Ok(d) => 1e3 + d.index.min(1e3),
                _ => 1e6,
            }
        });
        let lp = bottleneck_graph_loop(&torus, step_cells).ok_or(FitError::NoLoop { xi_x: x })?;
        let phi: Vec<f64> = lp
            .lift
            .iter()
            .map(|&l| TAU * l as f64 / s.n_s as f64)
            .collect();
        let mut row = fourier(&phi, s.order);
        if let Some(prev) = coeffs.last() {
            row[0] -= TAU * ((row[0] - prev[0]) / TAU).round();
        }
        coeffs.push(row);
    }
    let first = coeffs
        .first()
        .cloned()
        .ok_or(FitError::NoLoop { xi_x: 0.0 })?;
    coeffs.insert(0, first);
    Ok(Field::try_new(FieldKind::Paper, s.order, knots, coeffs)?)
}

/// The polish problem: all free coefficients of a torsion field in a box around a start.
struct Polish<'a> {
    mech: &'a Mechanism,
    signs: Signs,
    xi_x_max: f64,
    margins: Margins,
    grid: Resolution,
    template: &'a Field,
    bounds: Vec<[f64; 2]>,
}

impl Polish<'_> {
    /// The free coefficients: every c0, and the harmonics of every knot but the vertical one.
    fn to_field(&self, x: &[f64]) -> Option<Field> {
        let width = 1 + 2 * self.template.order();
        let n = self.template.knots().len();
        let mut coeffs = vec![vec![0.0; width]; n];
        let mut k = 0;
        for (r, row) in coeffs.iter_mut().enumerate() {
            let cols = if r == 0 { 1 } else { width };
            row[..cols].copy_from_slice(&x[k..k + cols]);
            k += cols;
        }
        Field::try_new(
            FieldKind::Torsion,
            self.template.order(),
            self.template.knots().to_vec(),
            coeffs,
        )
        .ok()
    }

    fn start(field: &Field) -> Vec<f64> {
        field
            .coefficients()
            .iter()
            .enumerate()
            .flat_map(|(r, row)| {
                if r == 0 {
                    row[..1].to_vec()
                } else {
                    row.clone()
                }
            })
            .collect()
    }
}

impl mh::Bounded for Polish<'_> {
    fn bound(&self) -> &[[f64; 2]] {
        &self.bounds
    }
}

impl crate::design::optimisation::Screened for Polish<'_> {}

impl mh::ObjFunc for Polish<'_> {
    type Ys = f64;
    fn fitness(&self, x: &[f64]) -> f64 {
        match self.to_field(x) {
            Some(f) => field_objective(
                self.mech,
                &f,
                self.xi_x_max,
                self.grid,
                &self.margins,
                self.signs,
            ),
            None => 1e5,
        }
    }
}

/// Settings of the surface field's fit ([`fit_surface_field`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceFitSettings {
    /// Spline cells per side of the tilt-plane square `[−xi_x_max, xi_x_max]²`.
    pub cells: usize,
    /// Weight of the control grid's second differences in the least-squares fit.
    pub smoothing: f64,
    /// Relative slack on the surface bound for the discrete field the spline is fitted
    /// through: the labelling is smoothed at `bound·(1 + slack)`.
    pub slack: f64,
    /// The polish rejects fields whose largest torsion rate exceeds the rate limit by this
    /// factor (the discrete field's steps round to whole torsion cells).
    pub rate_tolerance: f64,
}

impl Default for SurfaceFitSettings {
    fn default() -> Self {
        Self {
            cells: 10,
            smoothing: 1e-2,
            slack: 0.02,
            rate_tolerance: 1.25,
        }
    }
}

/// Fit a surface field (a C² spline of the torsion over the tilt plane, [`FieldKind::Surface`])
/// through the discrete field of the surface bound: the least labelling at
/// `bound·(1 + slack)` smoothed inside its feasible set ([`crate::design::surface::smooth_labelling`]),
/// fitted by least squares, then polished like the torsion field against the field's own worst
/// index with the margins as penalties and the rate limit `rate` (times
/// [`SurfaceFitSettings::rate_tolerance`]) as a constraint. `grid` is the mode's surface grid on
/// rings `0..=xi_x_max` (from [`crate::design::problem::WorkspaceProblem::mode_surface`]) and `bound` its surface bound.
#[allow(clippy::too_many_arguments)]
pub fn fit_surface_field(
    mech: &Mechanism,
    signs: Signs,
    xi_x_max: f64,
    margins: &Margins,
    grid: &crate::design::surface::SurfaceGrid,
    bound: f64,
    rate: f64,
    s: &FitSettings,
    fs: &SurfaceFitSettings,
) -> Result<Field, FitError> {
    use crate::design::surface::{least_labelling, smooth_labelling};
    let steps = grid.steps(rate);
    let level = bound * (1.0 + fs.slack);
    let start = least_labelling(grid, &steps, level).ok_or(FitError::NoLoop { xi_x: xi_x_max })?;
    let labels = smooth_labelling(grid, &steps, level, &start, 400);
    let h = TAU / grid.n_s as f64;
    let samples: Vec<SurfaceSample> = labels
        .iter()
        .enumerate()
        .map(|(node, &l)| {
            let (i, j) = grid.node_position(node);
            SurfaceSample {
                xi_x: grid.rings[i],
                xi_z: TAU * j as f64 / grid.n_z as f64,
                sigma: l as f64 * h,
                weight: if node == 0 {
                    grid.n_z as f64 / 4.0
                } else {
                    1.0
                },
            }
        })
        .collect();
    let start = fit_surface(xi_x_max, fs.cells, &samples, fs.smoothing)?;
    if s.polish_budget == 0 {
        return Ok(start);
    }
    let safe = inflated(margins, s);
    let limit = rate * fs.rate_tolerance;
    // Every polished field has the start's extent and cells: where each sample falls on the
    // control grid is found once ([`Field::try_surface_stencils`]), the same numbers as
    // `max_torsion_rate(xi_x_max, 14, 72)` and `field_objective`'s.
    let stencils =
        start.try_surface_stencils(s.polish_grid.tilts(xi_x_max), polar_tilts(xi_x_max, 14, 72))?;
    let objective = |f: &Field| -> Result<f64, FieldError> {
        let r = f.try_max_torsion_rate_at(&stencils)?;
        if r.is_nan() || r > limit {
            return Ok(1e3 + 1e3 * (r - limit).min(1e3));
        }
        let mut phi = Vec::with_capacity(stencils.phi_tilts());
        f.try_phi_at(&stencils, &mut phi)?;
        let mut rings = phi.chunks(s.polish_grid.n_z);
        Ok(objective_of_phi(
            mech,
            xi_x_max,
            s.polish_grid,
            &safe,
            signs,
            |_, out| out.copy_from_slice(rings.next().expect("one chunk per ring")),
        ))
    };
    let x0 = start.surface_parameters().unwrap_or_default();
    let f0 = objective(&start)?;
    let f = |x: &cmaes::DVector<f64>| {
        start
            .with_surface_parameters(x.as_slice())
            .and_then(|f| objective(&f))
            .unwrap_or(1e5)
    };
    match cmaes_minimise(x0, 0.02, s, f) {
        Some((x, value)) if value < f0 => Ok(start.with_surface_parameters(&x).unwrap_or(start)),
        _ => Ok(start),
    }
}

/// CMA-ES (`cmaes` crate) from `x0` with step `sigma`, the polish's budget and seed, the
/// population evaluated in parallel: the best point and value, `None` if it could not run.
fn cmaes_minimise(
    x0: Vec<f64>,
    sigma: f64,
    s: &FitSettings,
    f: impl Fn(&cmaes::DVector<f64>) -> f64 + Sync,
) -> Option<(Vec<f64>, f64)> {
    let run = cmaes::CMAESOptions::new(x0, sigma)
        .max_function_evals(s.polish_budget)
        .seed(s.seed)
        .build(f)
        .ok()
        .map(|mut c| c.run_parallel())?;
    run.overall_best
        .map(|best| (best.point.as_slice().to_vec(), best.value))
}

/// The margins times the polish's [`FitSettings::margin_factor`].
fn inflated(margins: &Margins, s: &FitSettings) -> Margins {
    Margins {
        det_q: margins.det_q * s.margin_factor,
        det_m: margins.det_m * s.margin_factor,
        limb: margins.limb * s.margin_factor,
    }
}

/// Fit a continuous torsion field to a design in the given working mode.
pub fn fit_torsion_field(
    mech: &Mechanism,
    signs: Signs,
    xi_x_max: f64,
    margins: &Margins,
    s: &FitSettings,
    observer: &dyn Observer,
) -> Result<Field, FitError> {
    let start = initial_torsion_field(mech, signs, xi_x_max, margins, s)?;
    if s.polish_budget == 0 {
        return Ok(start);
    }
    let x0 = Polish::start(&start);
    let half = 0.35;
    let safe = inflated(margins, s);
    let problem = Polish {
        mech,
        signs,
        xi_x_max,
        margins: safe,
        grid: s.polish_grid,
        template: &start,
        bounds: x0.iter().map(|v| [v - half, v + half]).collect(),
    };
    let f0 = mh::ObjFunc::fitness(&problem, &x0);
    let settings = SolverSettings {
        population: 24,
        budget: s.polish_budget,
        local_budget: s.polish_budget / 4,
        seed: s.seed,
    };
    let (x, value) = match s.solver {
        PolishSolver::CmaEs => {
            // CMA-ES from the fitted start, step 0.03 rad.
            let f = |x: &cmaes::DVector<f64>| mh::ObjFunc::fitness(&problem, x.as_slice());
            cmaes_minimise(x0.clone(), 0.03, s, f).unwrap_or((x0.clone(), f0))
        }
        PolishSolver::DifferentialEvolution => {
            let m = minimise(&problem, &settings, observer, Some(&x0));
            (m.x, m.value)
        }
    };
    if value < f0 {
        Ok(problem.to_field(&x).unwrap_or(start))
    } else {
        Ok(start)
    }
}

/// One sample of a torsion to fit a [`FieldKind::Surface`] field to ([`fit_surface`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SurfaceSample {
    /// Inclination, rad (≥ 0).
    pub xi_x: f64,
    /// Direction of tilt, rad.
    pub xi_z: f64,
    /// The torsion `sigma = xi_z + phi` wanted there, rad (on the real line, not wrapped).
    pub sigma: f64,
    /// Weight of its squared residual (≥ 0).
    pub weight: f64,
}

/// Fit a [`FieldKind::Surface`] field (extent and cells as [`Field::try_surface`]) to torsion
/// samples: the control grid `c` minimising
/// `Σ_s weight_s·(S(u_s, v_s) − sigma_s)² + smoothing·P(c)`, where `P` is the sum of squared
/// second differences of the grid, `Σ (Δ_uu c)² + Σ (Δ_vv c)² + 2·Σ (Δ_uv c)²` (the discrete
/// thin-plate energy, so the penalty does not prefer a direction). The penalty vanishes
/// only on grids affine in `(i, j)`, so with `smoothing > 0` every control coefficient is
/// determined as soon as three non-collinear tilts carry weight; control coefficients
/// without data are filled in smoothly.
///
/// The normal equations are solved densely (Cholesky, nalgebra): `(cells + 3)²` unknowns,
/// at most 4489. Measured (release, one core): 32 cells 0.2 s; 64 cells about 9 s and a
/// 160 MB matrix.
pub fn fit_surface(
    extent: f64,
    cells: usize,
    samples: &[SurfaceSample],
    smoothing: f64,
) -> Result<Field, FieldError> {
    if !(extent.is_finite() && extent > 0.0) {
        return Err(FieldError::BadExtent(extent));
    }
    if !(1..=MAX_SURFACE_CELLS).contains(&cells) {
        return Err(FieldError::BadCells(cells));
    }
    if !(smoothing.is_finite() && smoothing >= 0.0) {
        return Err(FieldError::BadSmoothing(smoothing));
    }
    for (index, s) in samples.iter().enumerate() {
        let bad = |what, value, need| FieldError::BadSample {
            index,
            what,
            value,
            need,
        };
        if !(s.xi_x.is_finite() && s.xi_x >= 0.0) {
            return Err(bad("xi_x", s.xi_x, "a finite number >= 0 (rad)"));
        }
        if !s.xi_z.is_finite() {
            return Err(bad("xi_z", s.xi_z, "a finite number (rad)"));
        }
        if !s.sigma.is_finite() {
            return Err(bad("sigma", s.sigma, "a finite number (rad)"));
        }
        if !(s.weight.is_finite() && s.weight >= 0.0) {
            return Err(bad("weight", s.weight, "a finite number >= 0"));
        }
    }
    let n = cells + 3;
    let h = 2.0 * extent / cells as f64;
    let unknowns = n * n;
    let mut a = nalgebra::DMatrix::<f64>::zeros(unknowns, unknowns);
    let mut rhs = nalgebra::DVector::<f64>::zeros(unknowns);
    let mut used = 0;
    for s in samples.iter().filter(|s| s.weight > 0.0) {
        used += 1;
        let (sz, cz) = s.xi_z.sin_cos();
        let (iu, bu, _) = bspline_basis(s.xi_x * cz, extent, cells, h);
        let (iv, bv, _) = bspline_basis(s.xi_x * sz, extent, cells, h);
        let mut idx = [0usize; 16];
        let mut val = [0.0; 16];
        for p in 0..4 {
            for q in 0..4 {
                idx[4 * p + q] = (iu + p) * n + iv + q;
                val[4 * p + q] = bu[p] * bv[q];
            }
        }
        for r in 0..16 {
            rhs[idx[r]] += s.weight * val[r] * s.sigma;
            for c in 0..16 {
                a[(idx[r], idx[c])] += s.weight * val[r] * val[c];
            }
        }
    }
    if smoothing > 0.0 {
        // Each second difference is a stencil `Σ w_k c_k`; add `smoothing·g·wwᵀ`.
        let mut add = |cells: &[(usize, usize, f64)], g: f64| {
            for &(i1, j1, w1) in cells {
                for &(i2, j2, w2) in cells {
                    a[(i1 * n + j1, i2 * n + j2)] += smoothing * g * w1 * w2;
                }
            }
        };
        for i in 0..n {
            for j in 0..n {
                if i + 2 < n {
                    add(&[(i, j, 1.0), (i + 1, j, -2.0), (i + 2, j, 1.0)], 1.0);
                }
                if j + 2 < n {
                    add(&[(i, j, 1.0), (i, j + 1, -2.0), (i, j + 2, 1.0)], 1.0);
                }
                if i + 1 < n && j + 1 < n {
                    add(
                        &[
                            (i, j, 1.0),
                            (i + 1, j, -1.0),
                            (i, j + 1, -1.0),
                            (i + 1, j + 1, 1.0),
                        ],
                        2.0,
                    );
                }
            }
        }
    }
    let underdetermined = FieldError::Underdetermined {
        samples: used,
        smoothing,
        unknowns,
    };
    let chol = nalgebra::linalg::Cholesky::new(a).ok_or(underdetermined.clone())?;
    // Cholesky succeeds on numerically semi-definite systems too: require a usable pivot.
    let l = chol.l_dirty();
    let diag: Vec<f64> = (0..unknowns).map(|k| l[(k, k)]).collect();
    let largest = diag.iter().cloned().fold(0.0, f64::max);
    if !diag.iter().all(|d| d.is_finite() && *d > largest * 1e-7) {
        return Err(underdetermined);
    }
    let x = chol.solve(&rhs);
    let coefficients = (0..n)
        .map(|i| (0..n).map(|j| x[i * n + j]).collect())
        .collect();
    Field::try_surface(extent, cells, coefficients).map_err(|_| underdetermined)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fourier_recovers_a_trigonometric_polynomial() {
        let n = 24;
        let v: Vec<f64> = (0..n)
            .map(|j| {
                let z = TAU * j as f64 / n as f64;
                0.4 + 0.3 * z.cos() - 0.2 * (2.0 * z).sin() + 0.05 * (3.0 * z).cos()
            })
            .collect();
        let c = fourier(&v, 4);
        let want = [0.4, 0.3, 0.0, 0.0, -0.2, 0.05, 0.0, 0.0, 0.0];
        for (a, b) in c.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{c:?}");
        }
    }

    /// The batch objective takes a surface field: a constant surface scores as the constant
    /// Fourier torsion, and a tilt-dependent one as the worst index of its own poses.
    #[test]
    fn objective_of_a_surface_field() {
        let mech = Mechanism::spec_reference([crate::model::mechanism::Elbow::Plus; 3]);
        let grid = Resolution { n_x: 4, n_z: 10 };
        let margins = Margins {
            det_q: 0.01,
            det_m: 0.01,
            limb: 0.01,
        };
        let sigma = 1.5;
        let fourier = Field::constant_torsion(sigma, 2, Field::uniform_knots(0.5, 3)).unwrap();
        let PointValue::Ok(home) = evaluate_pose(&mech, &fourier.pose(0.0, 0.0)) else {
            panic!("the reference design is regular at torsion {sigma}");
        };
        let signs = Signs {
            det_q: home.det_q.signum() as i8,
            det_m: home.det_m.signum() as i8,
        };
        let flat = Field::try_surface(0.5, 2, vec![vec![sigma; 5]; 5]).unwrap();
        let a = field_objective(&mech, &fourier, 0.5, grid, &margins, signs);
        let b = field_objective(&mech, &flat, 0.5, grid, &margins, signs);
        assert!(a < 1e3, "{a}");
        assert!((a - b).abs() < 1e-9 * a, "{a} vs {b}");
        // A tilted surface: the objective is the largest index over its grid poses.
        let h = 2.0 * 0.5 / 2.0;
        let coeffs = (0..5)
            .map(|i| {
                (0..5)
                    .map(|j| {
                        sigma + 0.2 * (-0.5 + (i as f64 - 1.0) * h) - 0.1 * (j as f64 - 2.0) * h
                    })
                    .collect()
            })
            .collect();
        let tilted = Field::try_surface(0.5, 2, coeffs).unwrap();
        let want = grid
            .field_poses(&tilted, 0.5)
            .map(|p| match evaluate_pose(&mech, &p) {
                PointValue::Ok(d) => {
                    assert!(d.admissible(&margins, signs));
                    d.index
                }
                other => panic!("{other:?}"),
            })
            .fold(0.0, f64::max);
        let got = field_objective(&mech, &tilted, 0.5, grid, &margins, signs);
        assert!((got - want).abs() < 1e-9 * want, "{got} vs {want}");
        assert!((got - a).abs() > 1e-6);
    }

    /// Dense samples of `f` on a polar grid over the disc of radius `r`, weight 1.
    fn polar_samples(r: f64, f: impl Fn(f64, f64) -> f64) -> Vec<SurfaceSample> {
        let mut out = Vec::new();
        for i in 0..=20 {
            let x = r * i as f64 / 20.0;
            for j in 0..48 {
                let z = TAU * j as f64 / 48.0;
                out.push(SurfaceSample {
                    xi_x: x,
                    xi_z: z,
                    sigma: f(x * z.cos(), x * z.sin()),
                    weight: 1.0,
                });
            }
        }
        out
    }

    fn poly(u: f64, v: f64) -> f64 {
        1.0 + 0.3 * u - 0.2 * v + 0.1 * u * v + 0.05 * u * u
    }

    #[test]
    fn surface_fit_reproduces_a_quadratic() {
        let samples = polar_samples(0.6, poly);
        for cells in [2, 4, 6] {
            let f = fit_surface(0.6, cells, &samples, 1e-12).unwrap();
            assert_eq!(f.kind(), FieldKind::Surface);
            assert_eq!((f.extent(), f.cells()), (Some(0.6), Some(cells)));
            // Off the sample points too.
            for i in 0..=13 {
                let x = 0.6 * i as f64 / 13.0;
                for j in 0..37 {
                    let z = 0.1 + TAU * j as f64 / 37.0;
                    let want = poly(x * z.cos(), x * z.sin());
                    let got = f.torsion(x, z);
                    assert!((got - want).abs() < 1e-8, "cells {cells}: {got} vs {want}");
                    assert_eq!(f.phi(x, z), got - z);
                }
            }
        }
    }

    #[test]
    fn sparse_samples_still_fit_with_smoothing() {
        let samples: Vec<SurfaceSample> = [(0.0, 0.0, 1.0), (0.5, 0.3, 1.2), (0.4, 2.5, 0.9)]
            .iter()
            .map(|&(xi_x, xi_z, sigma)| SurfaceSample {
                xi_x,
                xi_z,
                sigma,
                weight: 1.0,
            })
            .collect();
        let f = fit_surface(0.6, 8, &samples, 1e-3).unwrap();
        let p = f.surface_parameters().unwrap();
        assert_eq!(p.len(), 121);
        assert!(p.iter().all(|v| v.is_finite()));
        // Near the data (smoothing pulls a little).
        for s in &samples {
            assert!((f.torsion(s.xi_x, s.xi_z) - s.sigma).abs() < 0.05);
        }
        // Without smoothing the control grid is not determined: a typed error, no NaN.
        let e = fit_surface(0.6, 8, &samples, 0.0).unwrap_err();
        assert!(matches!(
            e,
            FieldError::Underdetermined {
                samples: 3,
                unknowns: 121,
                ..
            }
        ));
        // Two tilts (collinear with nothing else) do not fix the affine part either.
        let two = &samples[..2];
        assert!(matches!(
            fit_surface(0.6, 3, two, 1.0),
            Err(FieldError::Underdetermined { .. })
        ));
        // Bad input is named.
        let mut bad = samples.clone();
        bad[1].weight = -1.0;
        assert_eq!(
            fit_surface(0.6, 3, &bad, 1.0).unwrap_err(),
            FieldError::BadSample {
                index: 1,
                what: "weight",
                value: -1.0,
                need: "a finite number >= 0"
            }
        );
        assert_eq!(
            fit_surface(0.6, 3, &samples, f64::NAN)
                .unwrap_err()
                .to_string(),
            "smoothing = NaN must be a finite number >= 0"
        );
        assert_eq!(
            fit_surface(0.6, 65, &samples, 1.0).unwrap_err(),
            FieldError::BadCells(65)
        );
    }
}
