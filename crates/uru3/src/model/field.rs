//! Redundant-angle fields over the workspace (CONVENTIONS §5): how the third angle is chosen at every
//! tilt `(xi_x, xi_z)`.
//!
//! Two forms are a Fourier series in `xi_z` whose coefficients are natural cubic splines in
//! `xi_x` on knots `0 = x_0 < … < x_K` (so the coefficient functions are C², as the paper asks
//! under eq. 12):
//!
//! - [`FieldKind::Torsion`] (default): the torsion `sigma = xi_z + phi` is the series,
//!   `sigma(xi_x, xi_z) = c0(xi_x) + Σ_{k=1..n} [a_k(xi_x) cos kξz + b_k(xi_x) sin kξz]`, with
//!   `a_k(0) = b_k(0) = 0`. At the vertical the orientation is `Rz(sigma)`, so this field is
//!   continuous on the whole workspace, the vertical included, and has zero net turn on every
//!   ring.
//! - [`FieldKind::Paper`]: the paper's eq. 12, `phi(xi_x, xi_z) = c0(xi_x) + Σ …` (`c0` is the
//!   paper's `a0/2`). Its torsion `xi_z + phi` turns once on every ring, so at `xi_x = 0` it
//!   takes every value: the field is discontinuous at the vertical and crosses the constraint
//!   singularity `sigma = 0` there (CONVENTIONS §5 pitfall).
//!
//! The third form is a surface over the tilt plane:
//!
//! - [`FieldKind::Surface`]: `sigma(xi_x, xi_z) = S(u, v)` with `u = xi_x·cos xi_z`,
//!   `v = xi_x·sin xi_z` (rad), and `phi = sigma − xi_z` as for the torsion kind. `S` is a uniform
//!   bicubic (tensor-product cubic) B-spline on the square `[−extent, extent]²` with
//!   `cells × cells` cells of side `h = 2·extent/cells` and `(cells + 3)²` control coefficients
//!   `c[i][j]` (rad; `i` along `u`, `j` along `v`):
//!   `S(u, v) = Σ_i Σ_j c[i][j]·B_i(u)·B_j(v)`, `B_i` the cubic B-spline on the knots
//!   `−extent + (i − 3 + m)·h`, `m = 0..4`. Outside the square `(u, v)` is clamped to it (so
//!   `S` is constant along each clamped direction there). A cubic B-spline space reproduces
//!   every polynomial of degree ≤ 3 in each variable on the square.
//!
//!   *Frame.* `(u, v)` are the components, in the base frame's X and Y axes, of the rotation
//!   vector of the pure tilt `Rz(xi_z)·Rx(xi_x)·Rz(−xi_z)`: a rotation by `xi_x` about the
//!   horizontal axis `(cos xi_z, sin xi_z, 0)`. The orientation is then
//!   `R = Rz(xi_z)·Rx(xi_x)·Rz(phi) = exp([u, v, 0]^)·Rz(S(u, v))`.
//!
//!   *Why C² across the vertical.* Both factors are smooth functions of `(u, v)` — the
//!   exponential map is analytic and `S` is C² inside each cell and across cell borders — so `R`
//!   is C² on the whole tilt disc, the vertical `u = v = 0` included, although the polar
//!   coordinates `(xi_x, xi_z)` are singular there. At `xi_x = 0` every `xi_z` gives
//!   `(u, v) = (0, 0)`, so the torsion is single-valued (`S(0, 0)`) by construction, and on every
//!   ring `sigma` is a periodic function of `xi_z`: zero net turn, no constraint to impose on the
//!   coefficients.
//!
//! Angles in radians. [`Field::max_torsion_rate`] measures how fast any field's torsion turns
//! per radian of tool-axis motion.

use crate::interval::{Interval, Jet2, Real};
use crate::model::mechanism::shown;
use crate::model::pose::Pose;

/// Which form the field takes (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FieldKind {
    /// The Fourier series is the torsion `sigma`; continuous at the vertical.
    Torsion,
    /// The Fourier series is `phi` (paper eq. 12); discontinuous at the vertical.
    Paper,
    /// The torsion is a bicubic B-spline over the tilt plane `(u, v)`; C² at the vertical.
    Surface,
}

impl FieldKind {
    /// `torsion`, `paper` or `surface`.
    pub fn as_str(self) -> &'static str {
        match self {
            FieldKind::Torsion => "torsion",
            FieldKind::Paper => "paper",
            FieldKind::Surface => "surface",
        }
    }

    /// Every kind, in the order messages list them (the default, `surface`, first).
    pub const ALL: [FieldKind; 3] = [FieldKind::Surface, FieldKind::Torsion, FieldKind::Paper];

    /// The kind named `torsion`, `paper` or `surface` (the one parser of these names).
    pub fn parse(name: &str) -> Option<FieldKind> {
        FieldKind::ALL.into_iter().find(|k| k.as_str() == name)
    }

    /// The names [`FieldKind::parse`] takes, as a message lists them:
    /// `'surface', 'torsion' or 'paper'`.
    pub fn names() -> String {
        let [a, b, c] = FieldKind::ALL.map(FieldKind::as_str);
        format!("'{a}', '{b}' or '{c}'")
    }

    /// Whether fields of this kind are continuous on the whole workspace, the vertical
    /// included (torsion and surface: yes; the paper's form: no).
    pub fn continuous_at_vertical(self) -> bool {
        self != FieldKind::Paper
    }
}

/// Largest number of cells per side of a [`FieldKind::Surface`] field.
pub const MAX_SURFACE_CELLS: usize = 64;

/// A field that cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FieldError {
    /// Knots must start at 0, increase strictly and be finite.
    #[error("knots must be finite, start at 0 and increase strictly: {0:?}")]
    BadKnots(Vec<f64>),
    /// Coefficient table of the wrong shape.
    #[error("expected {expected} coefficients per knot (1 + 2·order) at {knots} knots, got {got}")]
    BadShape {
        /// `1 + 2n`.
        expected: usize,
        /// Number of knots.
        knots: usize,
        /// What was given (first wrong row length or row count).
        got: usize,
    },
    /// A coefficient is NaN or infinite.
    #[error("coefficient {index} at knot {knot} is not finite")]
    NotFinite {
        /// Knot number.
        knot: usize,
        /// Coefficient position.
        index: usize,
    },
    /// [`Field::try_new`] builds the Fourier kinds only.
    #[error("a surface field is built from its control grid (Field::try_surface), not from Fourier coefficients")]
    NotFourier,
    /// Surface extent not a finite number > 0.
    #[error("surface extent = {} must be a finite number > 0 (rad)", shown(*.0))]
    BadExtent(f64),
    /// Surface cell count out of range.
    #[error("surface cells = {0} must be in 1..={max}", max = MAX_SURFACE_CELLS)]
    BadCells(usize),
    /// Surface control grid with the wrong number of rows.
    #[error("a surface with {cells} cells needs {expected} rows of control coefficients (cells + 3), got {got}")]
    BadSurfaceRows {
        /// Cells per side.
        cells: usize,
        /// `cells + 3`.
        expected: usize,
        /// Rows given.
        got: usize,
    },
    /// A row of the surface control grid with the wrong length.
    #[error("a surface with {cells} cells needs {expected} control coefficients per row (cells + 3), row {row} has {got}")]
    BadSurfaceRow {
        /// Cells per side.
        cells: usize,
        /// Row number (0-based, along `u`).
        row: usize,
        /// `cells + 3`.
        expected: usize,
        /// Its length.
        got: usize,
    },
    /// A surface control coefficient is NaN or infinite.
    #[error("surface control coefficient [{row}][{column}] is not finite")]
    SurfaceNotFinite {
        /// Row (along `u`).
        row: usize,
        /// Column (along `v`).
        column: usize,
    },
    /// A flat parameter vector of the wrong length ([`Field::with_surface_parameters`]).
    #[error("expected {expected} surface parameters ((cells + 3)²), got {got}")]
    BadParameterCount {
        /// `(cells + 3)²`.
        expected: usize,
        /// What was given.
        got: usize,
    },
    /// [`Field::with_surface_parameters`] on a field that is not of the surface kind.
    #[error("the field is of kind '{0}', not 'surface': it has no surface parameters")]
    NotSurface(&'static str),
    /// [`SurfaceStencils`] used with a surface of another extent or number of cells.
    #[error(
        "stencils for a surface of extent {} rad and {stencil_cells} cells used on one of extent {} rad and {cells} cells",
        shown(*stencil_extent),
        shown(*extent)
    )]
    OtherStencils {
        /// Extent the stencils were made for (rad).
        stencil_extent: f64,
        /// Cells they were made for.
        stencil_cells: usize,
        /// The field's extent (rad).
        extent: f64,
        /// The field's cells.
        cells: usize,
    },
    /// A sample of the design layer's surface fit (`design::field_fit::fit_surface`) is not
    /// usable.
    #[error("surface sample {index}: {what} = {} must be {need}", shown(*value))]
    BadSample {
        /// Sample position.
        index: usize,
        /// `xi_x`, `xi_z`, `sigma` or `weight`.
        what: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        need: &'static str,
    },
    /// The surface fit's smoothing weight not a finite number ≥ 0.
    #[error("smoothing = {} must be a finite number >= 0", shown(*.0))]
    BadSmoothing(f64),
    /// The surface fit's samples and smoothing do not determine every control coefficient.
    #[error("the {samples} samples (weights > 0) and smoothing {} do not determine the {unknowns} control coefficients: give samples at three or more non-collinear tilts, or smoothing > 0", shown(*smoothing))]
    Underdetermined {
        /// Samples with positive weight.
        samples: usize,
        /// The smoothing weight.
        smoothing: f64,
        /// `(cells + 3)²`.
        unknowns: usize,
    },
    /// A torsion field has a non-zero `xi_z` term at the vertical.
    #[error("torsion field: the xi_z-dependent coefficients must vanish at xi_x = 0 (continuity at the vertical); coefficient {index} is {}", shown(*value))]
    NotContinuousAtVertical {
        /// Coefficient position (1.. in the order a1, b1, a2, b2, …).
        index: usize,
        /// Its value.
        value: f64,
    },
}

/// A natural cubic spline through `(x_i, y_i)`, extended linearly outside the knots.
///
/// Written here rather than taken from a crate: it is forty lines, and the spline crates found
/// offer Catmull–Rom or Bézier pieces, which are only C¹.
#[derive(Debug, Clone, PartialEq)]
struct NaturalSpline {
    x: Vec<f64>,
    y: Vec<f64>,
    /// Second derivatives at the knots.
    m: Vec<f64>,
}

impl NaturalSpline {
    fn new(x: &[f64], y: &[f64]) -> Self {
        let n = x.len();
        let mut m = vec![0.0; n];
        if n >= 3 {
            // Tridiagonal system for the interior second derivatives (Thomas algorithm).
            let mut c = vec![0.0; n];
            let mut d = vec![0.0; n];
            for i in 1..n - 1 {
                let h0 = x[i] - x[i - 1];
                let h1 = x[i + 1] - x[i];
                let a = h0 / 6.0;
                let b = (h0 + h1) / 3.0;
                let cc = h1 / 6.0;
                let r = (y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0;
                let denom = b - a * c[i - 1];
                c[i] = cc / denom;
                d[i] = (r - a * d[i - 1]) / denom;
            }
            for i in (1..n - 1).rev() {
                m[i] = d[i] - c[i] * m[i + 1];
            }
        }
        Self {
            x: x.to_vec(),
            y: y.to_vec(),
            m,
        }
    }

    fn eval(&self, t: f64) -> f64 {
        self.eval_real(t)
    }

    /// The spline at `t` over any [`Real`]: at a point the one piece that holds it (the same
    /// operations as for an `f64`), over an interval the hull of every piece that may hold a
    /// part of it (each piece's polynomial enclosed over the whole interval, which holds its
    /// values on its own part). Pieces whose knot interval ends within `1e-12` of the range are
    /// counted in, so no piece is missed by rounding.
    fn eval_real<T: Real>(&self, t: T) -> T {
        let n = self.x.len();
        if n == 1 {
            return T::cst(self.y[0]);
        }
        let (x, y, m) = (&self.x, &self.y, &self.m);
        let c = T::cst;
        let h = |i: usize| c(x[i + 1]) - c(x[i]);
        // Each piece: 0 the line left of x_0, i + 1 the cubic on [x_i, x_{i+1}], n the line
        // right of x_{n−1}.
        let piece = |p: usize, t: T| -> T {
            if p == 0 {
                // Derivative at the ends (natural: m = 0 there).
                let slope =
                    (c(y[1]) - c(y[0])) / h(0) - h(0) * (c(2.0) * c(m[0]) + c(m[1])) / c(6.0);
                return c(y[0]) + slope * (t - c(x[0]));
            }
            if p == n {
                let i = n - 2;
                let end_slope = (c(y[i + 1]) - c(y[i])) / h(i)
                    + h(i) * (c(m[i]) + c(2.0) * c(m[i + 1])) / c(6.0);
                return c(y[n - 1]) + end_slope * (t - c(x[n - 1]));
            }
            let i = p - 1;
            let hi = h(i);
            let a = (c(x[i + 1]) - t) / hi;
            let b = (t - c(x[i])) / hi;
            a * c(y[i])
                + b * c(y[i + 1])
                + ((a * a * a - a) * c(m[i]) + (b * b * b - b) * c(m[i + 1])) * hi * hi / c(6.0)
        };
        // The piece of a point, as the f64 path chooses it.
        let of_point = |v: f64| -> usize {
            if v <= x[0] {
                0
            } else if v >= x[n - 1] {
                n
            } else {
                1 + match x.binary_search_by(|k| k.total_cmp(&v)) {
                    Ok(i) => i.min(n - 2),
                    Err(i) => i - 1,
                }
            }
        };
        let r = t.range();
        let wide = r.lo < r.hi;
        if T::POINT || !wide {
            return piece(of_point(r.lo), t);
        }
        // Each piece on the part of the range its knot interval holds (widened by 1e-12, so
        // that rounding misses no part), the hull of them.
        let slack = 1e-12 * (1.0 + x[n - 1].abs());
        let mut out: Option<T> = None;
        for p in 0..=n {
            let (from, to) = match p {
                0 => (f64::NEG_INFINITY, x[0]),
                p if p == n => (x[n - 1], f64::INFINITY),
                p => (x[p - 1], x[p]),
            };
            if let Some(part) = t.restrict(Interval::new(from - slack, to + slack)) {
                let v = piece(p, part);
                out = Some(match out {
                    Some(o) => o.hull(v),
                    None => v,
                });
            }
        }
        out.unwrap_or_else(|| piece(of_point(r.lo), t))
    }
}

/// The uniform cubic B-spline basis on `[−extent, extent]` with `cells` cells, at `t` (clamped to
/// the interval): the first of the four non-zero basis functions, their values and their
/// derivatives in `t` (zero outside the interval, where the clamped spline is constant).
#[inline]
pub(crate) fn bspline_basis(
    t: f64,
    extent: f64,
    cells: usize,
    h: f64,
) -> (usize, [f64; 4], [f64; 4]) {
    let inside = (-extent..=extent).contains(&t);
    let s = (t.clamp(-extent, extent) + extent) / h;
    // `as usize` saturates (NaN gives 0): never an index out of range.
    let c = (s.floor().max(0.0) as usize).min(cells - 1);
    let w = s - c as f64;
    let w2 = w * w;
    let m = 1.0 - w;
    let b = cubic_basis(w);
    let d = if inside {
        [
            -m * m / (2.0 * h),
            (3.0 * w2 - 4.0 * w) / (2.0 * h),
            (-3.0 * w2 + 2.0 * w + 1.0) / (2.0 * h),
            w2 / (2.0 * h),
        ]
    } else {
        [0.0; 4]
    };
    (c, b, d)
}

/// The four uniform cubic B-spline basis functions at the cell coordinate `w ∈ [0, 1]`:
/// `(1 − w)³/6`, `(3w³ − 6w² + 4)/6`, `(−3w³ + 3w² + 3w + 1)/6`, `w³/6`. The one home of them.
#[inline]
fn cubic_basis<T: Real>(w: T) -> [T; 4] {
    let c = T::cst;
    let w2 = w * w;
    let w3 = w2 * w;
    let m = c(1.0) - w;
    [
        m * m * m / c(6.0),
        (c(3.0) * w3 - c(6.0) * w2 + c(4.0)) / c(6.0),
        (-(c(3.0) * w3) + c(3.0) * w2 + c(3.0) * w + c(1.0)) / c(6.0),
        w3 / c(6.0),
    ]
}

/// The bicubic B-spline `S(u, v)` of a [`FieldKind::Surface`] field (see the module docs).
#[derive(Debug, Clone, PartialEq)]
struct Surface {
    extent: f64,
    cells: usize,
    /// Cell side `2·extent/cells`, rad.
    h: f64,
    /// `c[i·(cells + 3) + j]`, `i` along `u`, `j` along `v`.
    c: Vec<f64>,
}

impl Surface {
    fn side(&self) -> usize {
        self.cells + 3
    }

    /// `S(u, v)`.
    #[inline]
    fn eval(&self, u: f64, v: f64) -> f64 {
        self.eval_real(u, v)
    }

    /// The cell along one side that holds `t`, after clamping to the square.
    #[inline]
    fn cell_of(&self, t: f64) -> usize {
        let s = (t.clamp(-self.extent, self.extent) + self.extent) / self.h;
        // `as usize` saturates (NaN gives 0): never an index out of range.
        (s.floor().max(0.0) as usize).min(self.cells - 1)
    }

    /// The cell that holds the coordinate `t` (along `u` or `v`), as [`bspline_basis`] chooses
    /// it, and the argument its polynomial takes: `t` inside the square, the edge it is clamped
    /// to outside.
    fn piece<T: Real>(&self, t: T) -> (usize, T) {
        let (e, x) = (self.extent, t.range().lo);
        let arg = if (-e..=e).contains(&x) {
            t
        } else {
            T::cst(x.clamp(-e, e))
        };
        (self.cell_of(x), arg)
    }

    /// `S(u, v)` over any [`Real`]: for a plain value the same operations as
    /// [`bspline_basis`]'s (one cell), for an enclosure the composition with [`Self::jet`].
    fn eval_real<T: Real>(&self, u: T, v: T) -> T {
        if !T::POINT {
            return T::compose(u, v, self.jet(u.range(), v.range()));
        }
        self.value_at(&self.value_stencil(u, v))
    }

    /// Where the point `(u, v)` falls on the control grid ([`ValueStencil`]; a plain value's
    /// cell, as [`bspline_basis`] chooses it).
    fn value_stencil<T: Real>(&self, u: T, v: T) -> ValueStencil<T> {
        let c = T::cst;
        let local = |cell: usize, t: T| (t + c(self.extent)) / c(self.h) - c(cell as f64);
        let ((iu, au), (iv, av)) = (self.piece(u), self.piece(v));
        ValueStencil {
            iu,
            bu: cubic_basis(local(iu, au)),
            iv,
            bv: cubic_basis(local(iv, av)),
        }
    }

    /// `S` at a stencil's point: the sixteen control coefficients it weighs.
    fn value_at<T: Real>(&self, s: &ValueStencil<T>) -> T {
        let n = self.side();
        let c = T::cst;
        let mut acc = c(0.0);
        for (a, wu) in s.bu.iter().enumerate() {
            let row = &self.c[(s.iu + a) * n + s.iv..(s.iu + a) * n + s.iv + 4];
            acc = acc
                + *wu
                    * (c(row[0]) * s.bv[0]
                        + c(row[1]) * s.bv[1]
                        + c(row[2]) * s.bv[2]
                        + c(row[3]) * s.bv[3]);
        }
        acc
    }

    /// Enclosures of `S`, its gradient and its Hessian over the box `u × v` (rad): per cell
    /// that may hold a part of it, the cell's bicubic polynomial expanded exactly about the
    /// box's centre (its derivatives there computed at that point, so the basis functions'
    /// cancellation happens before any interval is wide), the hull over the cells. A side
    /// clamped to the square's edge has zero slope along it; where the edge lies inside the box
    /// the Hessian is not enclosed (a kink).
    fn jet(&self, u: Interval, v: Interval) -> Jet2 {
        let p = Interval::point;
        let (e, h) = (self.extent, self.h);
        let slack = 1e-12 * (1.0 + e);
        // Per side: (cell, its coordinate range w, clamped) pieces, and whether a kink is in.
        let side = |t: Interval| -> (Vec<(usize, Interval, bool)>, bool) {
            let mut out = Vec::new();
            let (lo, hi) = (t.lo - slack, t.hi + slack);
            if lo < -e {
                out.push((0, p(0.0), true));
            }
            if hi > -e && lo < e {
                let (a, b) = (self.cell_of(lo), self.cell_of(hi));
                for c in a..=b {
                    let w = (t + p(e)) / p(h) - p(c as f64);
                    out.push((c, w, false));
                }
            }
            if hi > e {
                out.push((self.cells - 1, p(1.0), true));
            }
            let kink = (lo < -e || hi > e) && out.len() > 1;
            (out, kink)
        };
        // The basis functions' derivatives of order 0..=3 at the point w (CONVENTIONS: the
        // uniform cubic B-spline, `cubic_basis`).
        let derivatives = |w: f64| -> [[Interval; 4]; 4] {
            let w = p(w);
            let m = p(1.0) - w;
            let half = p(0.5);
            let [b0, b1, b2, b3] = cubic_basis(w);
            [
                [b0, -(half * m.sqr()), m, p(-1.0)],
                [
                    b1,
                    p(1.5) * w.sqr() - p(2.0) * w,
                    p(3.0) * w - p(2.0),
                    p(3.0),
                ],
                [
                    b2,
                    -(p(1.5) * w.sqr()) + w + half,
                    p(1.0) - p(3.0) * w,
                    p(-3.0),
                ],
                [b3, half * w.sqr(), w, p(1.0)],
            ]
        };
        let (su, ku) = side(u);
        let (sv, kv) = side(v);
        let n = self.side();
        let factorial = [1.0, 1.0, 2.0, 6.0];
        let mut out: Option<Jet2> = None;
        for &(cu, wu, clamp_u) in &su {
            let (cwu, du) = (wu.mid(), wu - p(wu.mid()));
            let bu = derivatives(cwu);
            for &(cv, wv, clamp_v) in &sv {
                let (cwv, dv) = (wv.mid(), wv - p(wv.mid()));
                let bv = derivatives(cwv);
                // Q[a][l] = Σ_b c[a][b] ∂^l B_b(wv): the rows' sums along v, once for every k.
                let q: [[Interval; 4]; 4] = std::array::from_fn(|a| {
                    std::array::from_fn(|l| {
                        let row = &self.c[(cu + a) * n + cv..(cu + a) * n + cv + 4];
                        let mut inner = p(0.0);
                        for (cab, bvb) in row.iter().zip(&bv) {
                            inner = inner + bvb[l].scale(*cab);
                        }
                        inner
                    })
                });
                // P[k][l]: ∂^(k+l) P / ∂wu^k ∂wv^l at the centre.
                let pk: [[Interval; 4]; 4] = std::array::from_fn(|k| {
                    std::array::from_fn(|l| {
                        let mut acc = p(0.0);
                        for (bua, qa) in bu.iter().zip(&q) {
                            acc = acc + bua[k] * qa[l];
                        }
                        acc
                    })
                });
                let pow = |d: Interval| [p(1.0), d, d.sqr(), d.sqr() * d];
                let (pu, pv) = (pow(du), pow(dv));
                // ∂^(ku+kv) P over the box, by the exact expansion about the centre.
                let poly = |ku: usize, kv: usize| {
                    let mut acc = p(0.0);
                    for k in ku..4 {
                        for l in kv..4 {
                            let f = p(1.0) / p(factorial[k - ku] * factorial[l - kv]);
                            acc = acc + pk[k][l] * f * pu[k - ku] * pv[l - kv];
                        }
                    }
                    acc
                };
                let (ih, ih2) = (p(1.0) / p(h), (p(1.0) / p(h)).sqr());
                let zero = p(0.0);
                let gu = if clamp_u { zero } else { poly(1, 0) * ih };
                let gv = if clamp_v { zero } else { poly(0, 1) * ih };
                let guu = if clamp_u { zero } else { poly(2, 0) * ih2 };
                let gvv = if clamp_v { zero } else { poly(0, 2) * ih2 };
                let guv = if clamp_u || clamp_v {
                    zero
                } else {
                    poly(1, 1) * ih2
                };
                let jet = Jet2 {
                    value: poly(0, 0),
                    d: [gu, gv],
                    h: [guu, guv, gvv],
                };
                out = Some(match out {
                    Some(o) => o.hull(jet),
                    None => jet,
                });
            }
        }
        let mut jet = out.unwrap_or(Jet2 {
            value: Interval::ENTIRE,
            d: [Interval::ENTIRE; 2],
            h: [Interval::ENTIRE; 3],
        });
        if ku || kv {
            jet.h = [Interval::ENTIRE; 3];
        }
        jet
    }

    /// Where `(u, v)` falls on the control grid for the gradient ([`GradientStencil`]).
    fn gradient_stencil(&self, u: f64, v: f64) -> GradientStencil {
        let (iu, bu, du) = bspline_basis(u, self.extent, self.cells, self.h);
        let (iv, bv, dv) = bspline_basis(v, self.extent, self.cells, self.h);
        GradientStencil {
            iu,
            bu,
            du,
            iv,
            bv,
            dv,
        }
    }

    /// `(∂S/∂u, ∂S/∂v)` at a stencil's point, rad per rad (zero along a clamped direction
    /// outside the square).
    fn gradient_at(&self, s: &GradientStencil) -> (f64, f64) {
        let n = self.side();
        let (mut gu, mut gv) = (0.0, 0.0);
        for a in 0..4 {
            for b in 0..4 {
                let c = self.c[(s.iu + a) * n + s.iv + b];
                gu += c * s.du[a] * s.bv[b];
                gv += c * s.bu[a] * s.dv[b];
            }
        }
        (gu, gv)
    }

    /// The tilt `(xi_x, xi_z)` (rad) as a point of the surface's plane:
    /// `(xi_x·cos xi_z, xi_x·sin xi_z)`, with `(sin, cos) xi_z`.
    #[inline]
    fn plane_point(xi_x: f64, xi_z: f64) -> ((f64, f64), (f64, f64)) {
        let (s, c) = xi_z.sin_cos();
        ((xi_x * c, xi_x * s), (s, c))
    }

    /// The torsion at the tilt `(xi_x, xi_z)`: `S(xi_x·cos xi_z, xi_x·sin xi_z)`.
    #[inline]
    fn torsion(&self, xi_x: f64, xi_z: f64) -> f64 {
        let ((u, v), _) = Self::plane_point(xi_x, xi_z);
        self.eval(u, v)
    }

    /// Where the tilt `(xi_x, xi_z)` (rad) falls for the rate of torsion ([`RateStencil`]).
    fn rate_stencil(&self, xi_x: f64, xi_z: f64) -> RateStencil {
        if xi_x <= 0.0 {
            return RateStencil {
                gradient: self.gradient_stencil(0.0, 0.0),
                tilt: None,
            };
        }
        let ((u, v), (sz, cz)) = Self::plane_point(xi_x, xi_z);
        RateStencil {
            gradient: self.gradient_stencil(u, v),
            tilt: Some((xi_x, sz, cz, xi_x.sin())),
        }
    }

    /// The rate of torsion (rad/rad) at a stencil's tilt, as [`Field::torsion_rate`] defines it:
    /// `|∇S(0, 0)|` at the vertical, else the partials along `xi_x` and (per radian of tool
    /// axis) along `xi_z`.
    fn rate_at(&self, s: &RateStencil) -> f64 {
        let (gu, gv) = self.gradient_at(&s.gradient);
        match s.tilt {
            None => gu.hypot(gv),
            Some((x, sz, cz, sin_x)) => {
                let (dx, dz) = (gu * cz + gv * sz, x * (gv * cz - gu * sz));
                // xi_x / sin xi_x → 1 at the vertical: the xi_z partial already carries the
                // factor xi_x.
                dx.hypot(dz / sin_x)
            }
        }
    }

    /// Whether `st` was made for a surface of this extent and these cells.
    fn check_stencils(&self, st: &SurfaceStencils) -> Result<(), FieldError> {
        if st.extent == self.extent && st.cells == self.cells {
            Ok(())
        } else {
            Err(FieldError::OtherStencils {
                stencil_extent: st.extent,
                stencil_cells: st.cells,
                extent: self.extent,
                cells: self.cells,
            })
        }
    }
}

/// Where a point of the tilt plane falls on a surface's control grid for its value: per side
/// the first of the four control rows (`iu`) and columns (`iv`) it weighs and their cubic
/// B-spline weights. Everything of `S(u, v)` but the control coefficients.
#[derive(Debug, Clone, Copy)]
struct ValueStencil<T> {
    iu: usize,
    bu: [T; 4],
    iv: usize,
    bv: [T; 4],
}

/// As [`ValueStencil`] for the gradient: the weights of [`bspline_basis`] and of their
/// derivatives (per rad; zero along a side clamped to the square).
#[derive(Debug, Clone, Copy)]
struct GradientStencil {
    iu: usize,
    bu: [f64; 4],
    du: [f64; 4],
    iv: usize,
    bv: [f64; 4],
    dv: [f64; 4],
}

/// As [`GradientStencil`] for the rate of torsion at a tilt: the gradient's stencil, and off the
/// vertical `(xi_x, sin xi_z, cos xi_z, sin xi_x)`.
#[derive(Debug, Clone, Copy)]
struct RateStencil {
    gradient: GradientStencil,
    tilt: Option<(f64, f64, f64, f64)>,
}

/// Tilts fixed in advance for evaluating many surface fields of one extent and one number of
/// cells there (a polish evaluates thousands): per tilt where it falls on the control grid, so
/// a field costs the sixteen control products per tilt and no trigonometry or basis. The same
/// numbers, bit for bit, as [`Field::phi`] and [`Field::torsion_rate`] (tests).
#[derive(Debug, Clone)]
pub struct SurfaceStencils {
    extent: f64,
    cells: usize,
    /// Per tilt of `phi`: `xi_z` and the value's stencil.
    phi: Vec<(f64, ValueStencil<f64>)>,
    rate: Vec<RateStencil>,
}

impl SurfaceStencils {
    /// How many tilts of `phi` ([`Field::try_phi_at`] appends as many values).
    pub fn phi_tilts(&self) -> usize {
        self.phi.len()
    }
}

/// How a field computes its series: Fourier coefficient splines, or the tilt-plane surface.
#[derive(Debug, Clone, PartialEq)]
enum Form {
    Fourier(Vec<NaturalSpline>),
    Surface(Surface),
}

/// A redundant-angle field: Fourier-in-`xi_z` and spline-in-`xi_x`, or a surface over the tilt
/// plane (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    kind: FieldKind,
    /// Fourier order (0 for the surface kind).
    order: usize,
    /// Knots in `xi_x` (empty for the surface kind).
    knots: Vec<f64>,
    /// Fourier kinds: `coeffs[knot] = [c0, a1, b1, a2, b2, …, an, bn]`; surface kind: the control
    /// grid `coeffs[i][j]`, `i` along `u`, `j` along `v`.
    coeffs: Vec<Vec<f64>>,
    form: Form,
}

impl Field {
    /// Build a field from its knots and per-knot coefficients `[c0, a1, b1, …, an, bn]`.
    pub fn try_new(
        kind: FieldKind,
        order: usize,
        knots: Vec<f64>,
        coeffs: Vec<Vec<f64>>,
    ) -> Result<Self, FieldError> {
        if kind == FieldKind::Surface {
            return Err(FieldError::NotFourier);
        }
        let ok_knots = !knots.is_empty()
            && knots[0] == 0.0
            && knots.iter().all(|k| k.is_finite())
            && knots.windows(2).all(|w| w[1] > w[0]);
        if !ok_knots {
            return Err(FieldError::BadKnots(knots));
        }
        let width = 1 + 2 * order;
        if coeffs.len() != knots.len() {
            return Err(FieldError::BadShape {
                expected: width,
                knots: knots.len(),
                got: coeffs.len(),
            });
        }
        for (knot, row) in coeffs.iter().enumerate() {
            if row.len() != width {
                return Err(FieldError::BadShape {
                    expected: width,
                    knots: knots.len(),
                    got: row.len(),
                });
            }
            if let Some(index) = row.iter().position(|v| !v.is_finite()) {
                return Err(FieldError::NotFinite { knot, index });
            }
        }
        if kind == FieldKind::Torsion {
            if let Some(index) = (1..width).find(|&i| coeffs[0][i] != 0.0) {
                return Err(FieldError::NotContinuousAtVertical {
                    index,
                    value: coeffs[0][index],
                });
            }
        }
        let splines = (0..width)
            .map(|c| {
                let y: Vec<f64> = coeffs.iter().map(|row| row[c]).collect();
                NaturalSpline::new(&knots, &y)
            })
            .collect();
        Ok(Self {
            kind,
            order,
            knots,
            coeffs,
            form: Form::Fourier(splines),
        })
    }

    /// A torsion field that is the constant `sigma` everywhere.
    pub fn constant_torsion(sigma: f64, order: usize, knots: Vec<f64>) -> Result<Self, FieldError> {
        let width = 1 + 2 * order;
        let coeffs = knots
            .iter()
            .map(|_| {
                let mut row = vec![0.0; width];
                row[0] = sigma;
                row
            })
            .collect();
        Self::try_new(FieldKind::Torsion, order, knots, coeffs)
    }

    /// `n` evenly spaced knots on `[0, xi_x_max]` (n ≥ 1; one knot means a field constant in
    /// `xi_x`).
    pub fn uniform_knots(xi_x_max: f64, n: usize) -> Vec<f64> {
        if n <= 1 {
            return vec![0.0];
        }
        (0..n)
            .map(|i| xi_x_max * i as f64 / (n - 1) as f64)
            .collect()
    }

    /// A [`FieldKind::Surface`] field: the uniform bicubic B-spline on `[−extent, extent]²`
    /// (rad) with `cells × cells` cells and the control coefficients `coefficients[i][j]` (rad;
    /// `cells + 3` rows, `i` along `u = xi_x·cos xi_z`, each of `cells + 3` values, `j` along
    /// `v = xi_x·sin xi_z`). Needs `extent` finite and > 0, `1 ≤ cells ≤` [`MAX_SURFACE_CELLS`],
    /// every coefficient finite.
    pub fn try_surface(
        extent: f64,
        cells: usize,
        coefficients: Vec<Vec<f64>>,
    ) -> Result<Self, FieldError> {
        if !(extent.is_finite() && extent > 0.0) {
            return Err(FieldError::BadExtent(extent));
        }
        if !(1..=MAX_SURFACE_CELLS).contains(&cells) {
            return Err(FieldError::BadCells(cells));
        }
        let n = cells + 3;
        if coefficients.len() != n {
            return Err(FieldError::BadSurfaceRows {
                cells,
                expected: n,
                got: coefficients.len(),
            });
        }
        for (row, r) in coefficients.iter().enumerate() {
            if r.len() != n {
                return Err(FieldError::BadSurfaceRow {
                    cells,
                    row,
                    expected: n,
                    got: r.len(),
                });
            }
            if let Some(column) = r.iter().position(|v| !v.is_finite()) {
                return Err(FieldError::SurfaceNotFinite { row, column });
            }
        }
        let surface = Surface {
            extent,
            cells,
            h: 2.0 * extent / cells as f64,
            c: coefficients.concat(),
        };
        Ok(Self {
            kind: FieldKind::Surface,
            order: 0,
            knots: Vec::new(),
            coeffs: coefficients,
            form: Form::Surface(surface),
        })
    }

    /// The control coefficients of a [`FieldKind::Surface`] field flattened row-major
    /// (`p[i·(cells + 3) + j] = coefficients[i][j]`, rad), for an optimiser; `None` for the
    /// Fourier kinds.
    pub fn surface_parameters(&self) -> Option<Vec<f64>> {
        match &self.form {
            Form::Surface(s) => Some(s.c.clone()),
            Form::Fourier(_) => None,
        }
    }

    /// The same surface (extent, cells) with the control coefficients `p` in the order of
    /// [`Self::surface_parameters`].
    pub fn with_surface_parameters(&self, p: &[f64]) -> Result<Self, FieldError> {
        let s = self.try_surface_form()?;
        let n = s.side();
        if p.len() != n * n {
            return Err(FieldError::BadParameterCount {
                expected: n * n,
                got: p.len(),
            });
        }
        Self::try_surface(
            s.extent,
            s.cells,
            p.chunks(n).map(<[f64]>::to_vec).collect(),
        )
    }

    /// Which form.
    pub fn kind(&self) -> FieldKind {
        self.kind
    }
    /// Fourier order n (0 for the surface kind, which has no Fourier series).
    pub fn order(&self) -> usize {
        self.order
    }
    /// Knots in `xi_x`, rad (empty for the surface kind).
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }
    /// Fourier kinds: per-knot coefficients `[c0, a1, b1, …, an, bn]`. Surface kind: the control
    /// grid `[i][j]` (rad), `i` along `u`, `j` along `v`.
    pub fn coefficients(&self) -> &[Vec<f64>] {
        &self.coeffs
    }
    /// Half side of the surface's square in the tilt plane, rad (`None` for the Fourier kinds).
    pub fn extent(&self) -> Option<f64> {
        match &self.form {
            Form::Surface(s) => Some(s.extent),
            Form::Fourier(_) => None,
        }
    }
    /// Cells per side of the surface (`None` for the Fourier kinds).
    pub fn cells(&self) -> Option<usize> {
        match &self.form {
            Form::Surface(s) => Some(s.cells),
            Form::Fourier(_) => None,
        }
    }

    /// The series value at `(xi_x, xi_z)`: the Fourier series (`sigma` for a torsion field,
    /// `phi` for the paper's), or for a surface field its torsion `S(u, v)`.
    pub fn series(&self, xi_x: f64, xi_z: f64) -> f64 {
        match &self.form {
            Form::Fourier(splines) => series_sum(self.order, |i| splines[i].eval(xi_x), xi_z, None),
            Form::Surface(s) => s.torsion(xi_x, xi_z),
        }
    }

    /// The torsion `sigma` at the tilt `(xi_x, xi_z)` over any [`Real`]: for an `f64` the
    /// same number as [`Self::torsion`]; for an [`Interval`] or a [`crate::interval::Grad`] an
    /// enclosure of the torsion (and its gradient) over the box, the field being the function
    /// its stored numbers define in exact arithmetic (the certifier's field).
    pub fn torsion_real<T: Real>(&self, xi_x: T, xi_z: T) -> T {
        let series = self.series_real(xi_x, xi_z);
        match self.kind {
            FieldKind::Torsion | FieldKind::Surface => series,
            FieldKind::Paper => xi_z + series,
        }
    }

    /// [`Self::series`] over any [`Real`].
    fn series_real<T: Real>(&self, xi_x: T, xi_z: T) -> T {
        match &self.form {
            Form::Fourier(splines) => {
                series_sum(self.order, |i| splines[i].eval_real(xi_x), xi_z, None)
            }
            Form::Surface(s) => {
                let (sz, cz) = xi_z.sin_cos();
                s.eval_real(xi_x * cz, xi_x * sz)
            }
        }
    }

    /// Torsion `sigma = xi_z + phi` at `(xi_x, xi_z)`.
    pub fn torsion(&self, xi_x: f64, xi_z: f64) -> f64 {
        match self.kind {
            FieldKind::Torsion | FieldKind::Surface => self.series(xi_x, xi_z),
            FieldKind::Paper => xi_z + self.series(xi_x, xi_z),
        }
    }

    /// The redundant angle `phi` at `(xi_x, xi_z)`.
    pub fn phi(&self, xi_x: f64, xi_z: f64) -> f64 {
        phi_of(self.kind, self.series(xi_x, xi_z), xi_z)
    }

    /// The full pose the field prescribes at the tilt `(xi_x, xi_z)`.
    pub fn pose(&self, xi_x: f64, xi_z: f64) -> Pose {
        Pose::new(xi_z, xi_x, self.phi(xi_x, xi_z))
    }

    /// The field along the ring `xi_x`: for the Fourier kinds its Fourier coefficients there,
    /// the splines evaluated once (for evaluating many `xi_z` of one inclination); for the
    /// surface kind the surface and `xi_x`. The same numbers as [`Self::phi`].
    pub fn row(&self, xi_x: f64) -> FieldRow<'_> {
        FieldRow {
            kind: self.kind,
            ring: match &self.form {
                Form::Fourier(splines) => Ring::Fourier {
                    order: self.order,
                    coeffs: splines.iter().map(|s| s.eval(xi_x)).collect(),
                },
                Form::Surface(surface) => Ring::Surface { surface, xi_x },
            },
        }
    }

    /// `(∂σ/∂xi_x, ∂σ/∂xi_z)` of a Fourier kind at a tilt with `xi_x > 0`: central differences
    /// in `xi_x` and the analytic `xi_z` derivative of the series (the surface kind's are
    /// analytic, [`Surface::rate_at`]).
    fn fourier_partials(&self, splines: &[NaturalSpline], xi_x: f64, xi_z: f64) -> (f64, f64) {
        let h = 1e-6;
        let dx = (self.series(xi_x + h, xi_z) - self.series(xi_x - h, xi_z)) / (2.0 * h);
        let mut dz = if self.kind == FieldKind::Paper {
            1.0
        } else {
            0.0
        };
        for k in 1..=self.order {
            let (s, c) = (k as f64 * xi_z).sin_cos();
            let (a, b) = (splines[2 * k - 1].eval(xi_x), splines[2 * k].eval(xi_x));
            dz += k as f64 * (b * c - a * s);
        }
        (dx, dz)
    }

    /// The rate of torsion per radian of tool-axis motion at one tilt, rad/rad:
    /// `sqrt((∂σ/∂xi_x)² + (∂σ/∂xi_z / sin xi_x)²)`, the gradient's length on the unit sphere of
    /// tool axes (metric `dxi_x² + sin²xi_x·dxi_z²`). At the vertical (`xi_x ≤ 1e-6`) its limit:
    /// `|∇S(0, 0)|` for the surface kind, the value at `xi_x = 1e-6` for the Fourier kinds
    /// (huge for the paper's form, whose torsion turns once on every small ring).
    pub fn torsion_rate(&self, xi_x: f64, xi_z: f64) -> f64 {
        const VERTICAL: f64 = 1e-6;
        match &self.form {
            Form::Surface(s) => s.rate_at(&s.rate_stencil(xi_x, xi_z)),
            Form::Fourier(splines) => {
                let x = xi_x.max(VERTICAL);
                let (dx, dz) = self.fourier_partials(splines, x, xi_z);
                dx.hypot(dz / x.sin())
            }
        }
    }

    /// The largest [`Self::torsion_rate`] over the polar grid of rings
    /// `xi_x = xi_x_max·i/(n_x − 1)`, `i = 0..n_x` (one ring at the vertical if `n_x ≤ 1`), and
    /// directions `xi_z = 2πj/n_z`, `j = 0..n_z` (at least one), rad of torsion per rad of
    /// tool-axis motion. NaN if some rate is NaN (a non-finite `xi_x_max`).
    pub fn max_torsion_rate(&self, xi_x_max: f64, n_x: usize, n_z: usize) -> f64 {
        largest_rate(polar_tilts(xi_x_max, n_x, n_z).map(|(x, z)| self.torsion_rate(x, z)))
    }

    /// Stencils of this surface field's extent and cells ([`SurfaceStencils`]) at `phi_tilts`
    /// (for [`Self::try_phi_at`]) and `rate_tilts` (for [`Self::try_max_torsion_rate_at`]),
    /// tilts `(xi_x, xi_z)` in rad. [`FieldError::NotSurface`] for a Fourier kind.
    pub fn try_surface_stencils(
        &self,
        phi_tilts: impl IntoIterator<Item = (f64, f64)>,
        rate_tilts: impl IntoIterator<Item = (f64, f64)>,
    ) -> Result<SurfaceStencils, FieldError> {
        let s = self.try_surface_form()?;
        Ok(SurfaceStencils {
            extent: s.extent,
            cells: s.cells,
            phi: phi_tilts
                .into_iter()
                .map(|(x, z)| {
                    let ((u, v), _) = Surface::plane_point(x, z);
                    (z, s.value_stencil(u, v))
                })
                .collect(),
            rate: rate_tilts
                .into_iter()
                .map(|(x, z)| s.rate_stencil(x, z))
                .collect(),
        })
    }

    /// [`Self::phi`] at each of the stencils' `phi` tilts, in their order, appended to `out`
    /// (rad): the same numbers. [`FieldError::OtherStencils`] when the stencils were made for
    /// another extent or number of cells, [`FieldError::NotSurface`] for a Fourier kind.
    pub fn try_phi_at(&self, st: &SurfaceStencils, out: &mut Vec<f64>) -> Result<(), FieldError> {
        let s = self.try_surface_for(st)?;
        out.extend(
            st.phi
                .iter()
                .map(|(z, v)| phi_of(self.kind, s.value_at(v), *z)),
        );
        Ok(())
    }

    /// The largest [`Self::torsion_rate`] over the stencils' `rate` tilts (rad/rad; NaN if some
    /// rate is NaN), as [`Self::max_torsion_rate`] takes it over its grid: the same number for
    /// the same tilts. Errors as [`Self::try_phi_at`].
    pub fn try_max_torsion_rate_at(&self, st: &SurfaceStencils) -> Result<f64, FieldError> {
        let s = self.try_surface_for(st)?;
        Ok(largest_rate(st.rate.iter().map(|r| s.rate_at(r))))
    }

    /// The surface of a surface-kind field; [`FieldError::NotSurface`] for a Fourier kind.
    fn try_surface_form(&self) -> Result<&Surface, FieldError> {
        match &self.form {
            Form::Surface(s) => Ok(s),
            Form::Fourier(_) => Err(FieldError::NotSurface(self.kind.as_str())),
        }
    }

    /// The surface, if `st` was made for its extent and cells ([`Surface::check_stencils`]).
    fn try_surface_for(&self, st: &SurfaceStencils) -> Result<&Surface, FieldError> {
        let s = self.try_surface_form()?;
        s.check_stencils(st)?;
        Ok(s)
    }
}

/// The tilts `(xi_x, xi_z)` (rad) of [`Field::max_torsion_rate`]'s polar grid, ring by ring:
/// rings `xi_x = xi_x_max·i/(n_x − 1)`, `i = 0..n_x` (one ring at the vertical if `n_x ≤ 1`),
/// directions `xi_z = 2πj/n_z`, `j = 0..n_z` (at least one).
pub fn polar_tilts(xi_x_max: f64, n_x: usize, n_z: usize) -> impl Iterator<Item = (f64, f64)> {
    let n_z = n_z.max(1);
    (0..n_x.max(1)).flat_map(move |i| {
        let x = xi_x_max * i as f64 / (n_x.max(2) - 1) as f64;
        (0..n_z).map(move |j| (x, std::f64::consts::TAU * j as f64 / n_z as f64))
    })
}

/// The largest of some rates (0 for none), NaN at the first NaN.
fn largest_rate(rates: impl Iterator<Item = f64>) -> f64 {
    let mut worst: f64 = 0.0;
    for r in rates {
        if r.is_nan() {
            return f64::NAN;
        }
        worst = worst.max(r);
    }
    worst
}

/// `c0 + Σ_k (a_k cos k·xi_z + b_k sin k·xi_z)`, `coef(0) = c0`, `coef(2k−1) = a_k`,
/// `coef(2k) = b_k`; `trig[k−1] = (sin, cos)(k·xi_z)` when given. The one home of the series,
/// over any [`Real`].
#[inline]
fn series_sum<T: Real>(
    order: usize,
    coef: impl Fn(usize) -> T,
    xi_z: T,
    trig: Option<&[(T, T)]>,
) -> T {
    let mut v = coef(0);
    for k in 1..=order {
        let (s, c) = match trig {
            Some(t) => t[k - 1],
            None => (T::cst(k as f64) * xi_z).sin_cos(),
        };
        v = v + (coef(2 * k - 1) * c + coef(2 * k) * s);
    }
    v
}

fn phi_of(kind: FieldKind, series: f64, xi_z: f64) -> f64 {
    match kind {
        FieldKind::Torsion | FieldKind::Surface => series - xi_z,
        FieldKind::Paper => series,
    }
}

/// A field on one ring ([`Field::row`]).
#[derive(Debug, Clone, PartialEq)]
pub struct FieldRow<'a> {
    kind: FieldKind,
    ring: Ring<'a>,
}

#[derive(Debug, Clone, PartialEq)]
enum Ring<'a> {
    /// The Fourier coefficients on the ring.
    Fourier { order: usize, coeffs: Vec<f64> },
    /// The surface and the ring's inclination.
    Surface { surface: &'a Surface, xi_x: f64 },
}

impl FieldRow<'_> {
    /// The redundant angle `phi` at `xi_z` on this ring.
    pub fn phi(&self, xi_z: f64) -> f64 {
        let series = match &self.ring {
            Ring::Fourier { order, coeffs } => series_sum(*order, |i| coeffs[i], xi_z, None),
            Ring::Surface { surface, xi_x } => surface.torsion(*xi_x, xi_z),
        };
        phi_of(self.kind, series, xi_z)
    }

    /// [`Self::phi`] with `trig[k − 1] = (k·xi_z).sin_cos()` for `k = 1..=order` precomputed
    /// (see [`harmonics`]; the field's [`Field::order`] is 0 for the surface kind, which does not
    /// read `trig`).
    pub fn phi_with(&self, xi_z: f64, trig: &[(f64, f64)]) -> f64 {
        let series = match &self.ring {
            Ring::Fourier { order, coeffs } => series_sum(*order, |i| coeffs[i], xi_z, Some(trig)),
            Ring::Surface { surface, xi_x } => surface.torsion(*xi_x, xi_z),
        };
        phi_of(self.kind, series, xi_z)
    }
}

/// `(k·xi_z).sin_cos()` for `k = 1..=order`, for [`FieldRow::phi_with`].
pub fn harmonics(order: usize, xi_z: f64) -> Vec<(f64, f64)> {
    (1..=order).map(|k| (k as f64 * xi_z).sin_cos()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use std::f64::consts::TAU;

    /// The one parser of kind names reads back every name `as_str` writes, and nothing else;
    /// `names` lists exactly those names.
    #[test]
    fn kind_names_round_trip() {
        for k in FieldKind::ALL {
            assert_eq!(FieldKind::parse(k.as_str()), Some(k));
            assert!(FieldKind::names().contains(&format!("'{}'", k.as_str())));
        }
        for bad in ["", "Surface", "torsion ", "spiral"] {
            assert_eq!(FieldKind::parse(bad), None, "{bad}");
        }
        assert_eq!(FieldKind::names(), "'surface', 'torsion' or 'paper'");
    }

    #[test]
    fn spline_interpolates_and_is_exact_on_lines() {
        let x = [0.0, 0.3, 0.7, 1.0, 1.3];
        let y: Vec<f64> = x.iter().map(|t| 2.0 * t - 1.0).collect();
        let s = NaturalSpline::new(&x, &y);
        for t in [0.0, 0.1, 0.5, 0.99, 1.3, 1.5, -0.2] {
            assert_relative_eq!(s.eval(t), 2.0 * t - 1.0, epsilon = 1e-12);
        }
        let y2 = [0.0, 1.0, -1.0, 0.5, 2.0];
        let s2 = NaturalSpline::new(&x, &y2);
        for (xi, yi) in x.iter().zip(y2) {
            assert_relative_eq!(s2.eval(*xi), yi, epsilon = 1e-12);
        }
    }

    #[test]
    fn spline_is_c2_at_interior_knots() {
        let x = [0.0, 0.4, 0.9, 1.3];
        let y = [0.2, -0.5, 1.0, 0.3];
        let s = NaturalSpline::new(&x, &y);
        // One-sided first derivatives of the two cubic pieces meet at every interior knot.
        for i in 0..2 {
            let (h0, h1) = (x[i + 1] - x[i], x[i + 2] - x[i + 1]);
            let left = (y[i + 1] - y[i]) / h0 + h0 * (s.m[i] + 2.0 * s.m[i + 1]) / 6.0;
            let right = (y[i + 2] - y[i + 1]) / h1 - h1 * (2.0 * s.m[i + 1] + s.m[i + 2]) / 6.0;
            assert!((left - right).abs() < 1e-12, "{left} vs {right}");
        }
        // The second derivative, by finite differences just either side of each knot, is
        // continuous (its jump is only the third derivative times the 6h gap).
        let h = 1e-4;
        let d2 = |t: f64| (s.eval(t + h) - 2.0 * s.eval(t) + s.eval(t - h)) / (h * h);
        for k in &x[1..3] {
            assert!((d2(k - 3.0 * h) - d2(k + 3.0 * h)).abs() < 0.1);
            assert!((d2(*k - 3.0 * h) - s.m[x.iter().position(|v| v == k).unwrap()]).abs() < 0.1);
        }
        // Natural end conditions.
        assert_eq!((s.m[0], s.m[3]), (0.0, 0.0));
    }

    #[test]
    fn torsion_field_is_continuous_at_the_vertical() {
        let knots = Field::uniform_knots(1.3, 4);
        let mut coeffs = vec![vec![0.0; 5]; 4];
        for (i, row) in coeffs.iter_mut().enumerate() {
            row[0] = 0.8 + 0.1 * i as f64;
            if i > 0 {
                row[1] = 0.3;
                row[4] = -0.2;
            }
        }
        let f = Field::try_new(FieldKind::Torsion, 2, knots, coeffs).unwrap();
        // The orientation at xi_x → 0 tends to Rz(c0(0)) whatever xi_z.
        for z in [0.0, 1.0, 2.5, 4.0, 6.0] {
            let r = f.pose(1e-9, z).rotation();
            assert!((r - crate::model::pose::rot_z(0.8)).norm() < 1e-7);
        }
        // The paper's form with the same numbers turns once per ring: discontinuous at 0.
        let p = Field::try_new(
            FieldKind::Paper,
            2,
            f.knots().to_vec(),
            f.coefficients().to_vec(),
        )
        .unwrap();
        let a = p.pose(1e-9, 0.0).rotation();
        let b = p.pose(1e-9, TAU / 2.0).rotation();
        assert!((a - b).norm() > 1.0);
    }

    /// A ring's coefficients give the same bits as the field itself.
    #[test]
    fn row_equals_field() {
        let knots = Field::uniform_knots(1.2, 5);
        let coeffs: Vec<Vec<f64>> = (0..5)
            .map(|r| {
                // The vertical carries only the constant (continuity there).
                (0..7)
                    .map(|c| {
                        if r == 0 && c > 0 {
                            0.0
                        } else {
                            ((r * 7 + c) as f64 * 0.37).sin()
                        }
                    })
                    .collect()
            })
            .collect();
        for kind in [FieldKind::Torsion, FieldKind::Paper] {
            let f = Field::try_new(kind, 3, knots.clone(), coeffs.clone()).unwrap();
            for x in [0.0, 0.13, 0.6, 1.2, 1.3] {
                let row = f.row(x);
                for j in 0..40 {
                    let z = TAU * j as f64 / 40.0;
                    assert_eq!(row.phi(z).to_bits(), f.phi(x, z).to_bits());
                    assert_eq!(
                        row.phi_with(z, &harmonics(3, z)).to_bits(),
                        f.phi(x, z).to_bits()
                    );
                }
            }
        }
    }

    #[test]
    fn validation() {
        let k = vec![0.0, 1.0];
        assert!(Field::try_new(
            FieldKind::Torsion,
            1,
            k.clone(),
            vec![vec![0.0, 0.1, 0.0], vec![0.0; 3]]
        )
        .is_err());
        assert!(Field::try_new(
            FieldKind::Paper,
            1,
            k.clone(),
            vec![vec![0.0, 0.1, 0.0], vec![0.0; 3]]
        )
        .is_ok());
        assert!(
            Field::try_new(FieldKind::Paper, 1, vec![0.1, 1.0], vec![vec![0.0; 3]; 2]).is_err()
        );
        assert!(Field::try_new(FieldKind::Paper, 1, k.clone(), vec![vec![0.0; 2]; 2]).is_err());
        assert!(Field::try_new(
            FieldKind::Paper,
            1,
            k,
            vec![vec![f64::NAN, 0.0, 0.0], vec![0.0; 3]]
        )
        .is_err());
    }

    /// The surface whose control coefficients are `f` at the Greville abscissae
    /// `−extent + (i − 1)·h`: a smooth surface close to `f` (exact where `f` is affine).
    fn sampled_surface(extent: f64, cells: usize, f: impl Fn(f64, f64) -> f64) -> Field {
        let h = 2.0 * extent / cells as f64;
        let g = |i: usize| -extent + (i as f64 - 1.0) * h;
        let coeffs = (0..cells + 3)
            .map(|i| (0..cells + 3).map(|j| f(g(i), g(j))).collect())
            .collect();
        Field::try_surface(extent, cells, coeffs).unwrap()
    }

    /// The control grid `c[i][j] = a·u_i + b·v_j` at the Greville abscissae
    /// `−extent + (i − 1)·h` is the linear `S = a·u + b·v`.
    fn linear_surface(a: f64, b: f64, c0: f64, extent: f64, cells: usize) -> Field {
        let h = 2.0 * extent / cells as f64;
        let g = |i: usize| -extent + (i as f64 - 1.0) * h;
        let coeffs = (0..cells + 3)
            .map(|i| (0..cells + 3).map(|j| c0 + a * g(i) + b * g(j)).collect())
            .collect();
        Field::try_surface(extent, cells, coeffs).unwrap()
    }

    #[test]
    fn surface_is_single_valued_and_smooth_at_the_vertical() {
        let f = sampled_surface(0.7, 5, |u, v| 0.9 + 0.4 * u - 0.3 * v * v + 0.2 * u * u * u);
        let s0 = f.torsion(0.0, 0.0);
        for j in 0..1000 {
            let z = -10.0 + 0.0237 * j as f64;
            assert_eq!(f.torsion(0.0, z).to_bits(), s0.to_bits(), "xi_z = {z}");
            assert_eq!(f.row(0.0).phi(z), s0 - z);
        }
        // Along a straight line through the vertical (xi_z = 0 on one side, π on the other)
        // the orientation's second difference stays bounded: no kink at xi_x = 0.
        let rot = |t: f64| {
            let z = if t >= 0.0 { 0.0 } else { TAU / 2.0 };
            f.pose(t.abs(), z).rotation()
        };
        let h = 1e-3;
        let d2 = |t: f64| (rot(t + h) - 2.0 * rot(t) + rot(t - h)).norm() / (h * h);
        assert!(
            d2(0.0) < 2.0 * d2(0.01) + 1.0,
            "{} vs {}",
            d2(0.0),
            d2(0.01)
        );
        // The paper's form kinks there.
        let p = Field::try_new(FieldKind::Paper, 0, vec![0.0], vec![vec![0.9]]).unwrap();
        let prot = |t: f64| {
            let z = if t >= 0.0 { 0.0 } else { TAU / 2.0 };
            p.pose(t.abs(), z).rotation()
        };
        assert!((prot(h) - 2.0 * prot(0.0) + prot(-h)).norm() / (h * h) > 1e5);
    }

    #[test]
    fn surface_row_equals_field_and_parameters_round_trip() {
        let f = sampled_surface(0.6, 4, |u, v| 1.1 + (3.0 * u).sin() * v);
        for x in [0.0, 0.1, 0.45, 0.6, 0.8] {
            let row = f.row(x);
            for j in 0..30 {
                let z = TAU * j as f64 / 30.0;
                assert_eq!(row.phi(z).to_bits(), f.phi(x, z).to_bits());
                assert_eq!(
                    row.phi_with(z, &harmonics(f.order(), z)).to_bits(),
                    f.phi(x, z).to_bits()
                );
            }
        }
        let p = f.surface_parameters().unwrap();
        assert_eq!(p[7 + 3], f.coefficients()[1][3]);
        assert_eq!(f.with_surface_parameters(&p).unwrap(), f);
        let mut q = p.clone();
        q[0] += 1.0;
        let g = f.with_surface_parameters(&q).unwrap();
        assert_eq!(g.coefficients()[0][0], f.coefficients()[0][0] + 1.0);
        assert_eq!(
            f.with_surface_parameters(&p[1..]).unwrap_err(),
            FieldError::BadParameterCount {
                expected: 49,
                got: 48
            }
        );
        q[5] = f64::INFINITY;
        assert_eq!(
            f.with_surface_parameters(&q).unwrap_err(),
            FieldError::SurfaceNotFinite { row: 0, column: 5 }
        );
        let t = Field::constant_torsion(1.0, 1, vec![0.0, 1.0]).unwrap();
        assert_eq!(t.surface_parameters(), None);
        assert_eq!(
            t.with_surface_parameters(&p).unwrap_err(),
            FieldError::NotSurface("torsion")
        );
    }

    #[test]
    fn surface_validation() {
        let ok = vec![vec![0.0; 5]; 5];
        assert!(Field::try_surface(0.5, 2, ok.clone()).is_ok());
        assert_eq!(
            Field::try_surface(0.0, 2, ok.clone()).unwrap_err(),
            FieldError::BadExtent(0.0)
        );
        assert_eq!(
            Field::try_surface(f64::INFINITY, 2, ok.clone()).unwrap_err(),
            FieldError::BadExtent(f64::INFINITY)
        );
        assert_eq!(
            Field::try_surface(0.5, 0, ok.clone()).unwrap_err(),
            FieldError::BadCells(0)
        );
        assert_eq!(
            Field::try_surface(0.5, usize::MAX, ok.clone()).unwrap_err(),
            FieldError::BadCells(usize::MAX)
        );
        assert_eq!(
            Field::try_surface(0.5, 3, ok.clone()).unwrap_err(),
            FieldError::BadSurfaceRows {
                cells: 3,
                expected: 6,
                got: 5
            }
        );
        let mut short = ok.clone();
        short[2].pop();
        assert_eq!(
            Field::try_surface(0.5, 2, short).unwrap_err(),
            FieldError::BadSurfaceRow {
                cells: 2,
                row: 2,
                expected: 5,
                got: 4
            }
        );
        let mut nan = ok;
        nan[4][1] = f64::NAN;
        assert_eq!(
            Field::try_surface(0.5, 2, nan).unwrap_err(),
            FieldError::SurfaceNotFinite { row: 4, column: 1 }
        );
        assert_eq!(
            Field::try_new(FieldKind::Surface, 0, vec![0.0], vec![vec![0.0]]).unwrap_err(),
            FieldError::NotFourier
        );
        // Outside the square (u, v) is clamped: the value on the border.
        let f = linear_surface(0.3, -0.2, 1.0, 0.5, 3);
        assert!((f.torsion(0.9, 0.0) - f.torsion(0.5, 0.0)).abs() < 1e-15);
        assert!((f.torsion(0.5, 0.0) - 1.15).abs() < 1e-14);
        // NaN in, NaN out, no panic.
        assert!(f.torsion(f64::NAN, 0.3).is_nan());
        assert!(f.max_torsion_rate(f64::NAN, 3, 4).is_nan());
    }

    #[test]
    fn torsion_rate_of_a_linear_surface_is_its_gradient() {
        let (a, b) = (0.3, -0.4);
        let f = linear_surface(a, b, 1.2, 0.8, 4);
        // S reproduces the linear function.
        for (x, z) in [(0.0, 0.0), (0.3, 1.0), (0.7, 4.0)] {
            let want = 1.2 + a * x * f64::cos(z) + b * x * f64::sin(z);
            assert!((f.torsion(x, z) - want).abs() < 1e-14);
        }
        let g = a.hypot(b);
        assert!((f.torsion_rate(0.0, 1.0) - g).abs() < 1e-14);
        for z in [0.0, 0.7, 2.0, 5.5] {
            assert!((f.torsion_rate(1e-4, z) - g).abs() < 1e-8);
        }
        assert!((f.max_torsion_rate(1e-3, 2, 8) - g).abs() < 1e-6);
        // Larger tilts: the sphere's metric (xi_x / sin xi_x > 1 on the xi_z part).
        let x: f64 = 0.6;
        let z: f64 = 1.1;
        let (s, c) = z.sin_cos();
        let want = (a * c + b * s).hypot(x / x.sin() * (b * c - a * s));
        assert!((f.torsion_rate(x, z) - want).abs() < 1e-13);
    }

    #[test]
    fn torsion_rate_matches_finite_differences() {
        let f = sampled_surface(0.6, 6, |u, v| {
            0.8 + (2.0 * u).sin() - 0.5 * v * u + v * v * v
        });
        let h = 1e-6;
        let mut worst: f64 = 0.0;
        for i in 1..=6 {
            let x = 0.1 * i as f64 - 0.03;
            for j in 0..11 {
                let z = TAU * j as f64 / 11.0 + 0.05;
                let dx = (f.torsion(x + h, z) - f.torsion(x - h, z)) / (2.0 * h);
                let dz = (f.torsion(x, z + h) - f.torsion(x, z - h)) / (2.0 * h);
                let fd = dx.hypot(dz / x.sin());
                let r = f.torsion_rate(x, z);
                assert!((r - fd).abs() < 1e-6 * (1.0 + r), "{r} vs {fd} at {x}, {z}");
                worst = worst.max(r);
            }
        }
        assert!(worst > 0.5);
        // The Fourier kinds: a torsion whose first harmonic grows linearly, sigma = c0 + k·u.
        let k = 0.25;
        let t = Field::try_new(
            FieldKind::Torsion,
            1,
            vec![0.0, 1.0],
            vec![vec![1.0, 0.0, 0.0], vec![1.0, k, 0.0]],
        )
        .unwrap();
        assert!((t.torsion_rate(0.0, 0.4) - k).abs() < 1e-6);
        assert!((t.max_torsion_rate(0.5, 6, 12) - k * 0.5 / 0.5f64.sin()).abs() < 1e-6);
        let c = Field::constant_torsion(0.7, 2, vec![0.0, 1.0]).unwrap();
        assert!(c.max_torsion_rate(1.0, 5, 8) < 1e-9);
        // The paper's form turns once on every ring: ~1/sin(1e-6) at the vertical.
        let p = Field::try_new(FieldKind::Paper, 0, vec![0.0], vec![vec![0.9]]).unwrap();
        assert!(p.max_torsion_rate(1.0, 3, 4) > 1e5);
    }

    proptest::proptest! {
        #![proptest_config(crate::test_support::proptest_config(64))]
        /// Stencils made once give every surface field of the same extent and cells the same
        /// bits as the direct evaluation: `phi` at random tilts (some beyond the square, where
        /// the surface is clamped, some at the vertical), the largest rate over a polar grid,
        /// in order; another grid's stencils and a Fourier field are refused.
        #[test]
        fn stencils_give_the_direct_numbers(
            cells in 1usize..8,
            extent in 0.5f64..1.5,
            c in proptest::collection::vec(-2.0f64..2.0, 121),
            d in proptest::collection::vec(-2.0f64..2.0, 121),
            tilts in proptest::collection::vec((0.0f64..2.2, -7.0f64..7.0), 1..40),
            (x_max, n_x, n_z) in (0.1f64..2.0, 0usize..9, 0usize..13),
        ) {
            let n = cells + 3;
            let grid = |v: &[f64], n: usize| -> Vec<Vec<f64>> {
                (0..n).map(|i| (0..n).map(|j| v[(i * n + j) % v.len()]).collect()).collect()
            };
            let first = Field::try_surface(extent, cells, grid(&c, n)).unwrap();
            let tilts: Vec<(f64, f64)> = tilts
                .iter()
                .enumerate()
                .map(|(k, &(x, z))| (if k % 7 == 0 { 0.0 } else { x }, z))
                .collect();
            let st = first
                .try_surface_stencils(tilts.iter().copied(), polar_tilts(x_max, n_x, n_z))
                .unwrap();
            proptest::prop_assert_eq!(st.phi_tilts(), tilts.len());
            // The stencils serve another field of the same extent and cells.
            let other = first.with_surface_parameters(&d[..n * n]).unwrap();
            for f in [&first, &other] {
                let mut phi = vec![];
                f.try_phi_at(&st, &mut phi).unwrap();
                let direct: Vec<u64> = tilts.iter().map(|&(x, z)| f.phi(x, z).to_bits()).collect();
                proptest::prop_assert_eq!(phi.iter().map(|p| p.to_bits()).collect::<Vec<_>>(), direct);
                proptest::prop_assert_eq!(
                    f.try_max_torsion_rate_at(&st).unwrap().to_bits(),
                    f.max_torsion_rate(x_max, n_x, n_z).to_bits()
                );
            }
            let wider = Field::try_surface(extent * 1.5, cells, grid(&c, n)).unwrap();
            let finer = Field::try_surface(extent, cells + 1, grid(&c, n + 1)).unwrap();
            for f in [&wider, &finer] {
                let refused = matches!(
                    f.try_phi_at(&st, &mut vec![]),
                    Err(FieldError::OtherStencils { .. })
                ) && matches!(
                    f.try_max_torsion_rate_at(&st),
                    Err(FieldError::OtherStencils { .. })
                );
                proptest::prop_assert!(refused, "another grid's stencils were used");
            }
            let fourier = Field::constant_torsion(0.7, 2, vec![0.0, 1.0]).unwrap();
            proptest::prop_assert!(matches!(
                fourier.try_surface_stencils([(0.1, 0.2)], []),
                Err(FieldError::NotSurface(_))
            ));
            proptest::prop_assert!(matches!(
                fourier.try_phi_at(&st, &mut vec![]),
                Err(FieldError::NotSurface(_))
            ));
        }
    }

    /// The enclosures of a field over a box: random surface, torsion and paper fields and random
    /// boxes (some across the square's edge, some at the vertical); the enclosure with its
    /// gradient and Hessian holds the torsion at dense samples, its gradient the analytic
    /// partials, and the float path of the generic formulas gives the float path's bits.
    mod enclosures {
        use super::*;
        use crate::interval::{Grad, Hess, Interval};
        use proptest::prelude::*;

        fn arb_field() -> impl Strategy<Value = Field> {
            prop_oneof![
                (
                    1usize..7,
                    0.6f64..1.4,
                    proptest::collection::vec(-2.0f64..2.0, 100)
                )
                    .prop_map(|(cells, extent, c)| {
                        let n = cells + 3;
                        let rows = (0..n)
                            .map(|i| (0..n).map(|j| c[(i * n + j) % 100]).collect())
                            .collect();
                        Field::try_surface(extent, cells, rows).unwrap()
                    }),
                (
                    1usize..4,
                    2usize..6,
                    proptest::collection::vec(-1.0f64..1.0, 60),
                    any::<bool>()
                )
                    .prop_map(|(order, knots, c, paper)| {
                        let width = 1 + 2 * order;
                        let knots = Field::uniform_knots(1.3, knots);
                        let coeffs = (0..knots.len())
                            .map(|k| {
                                (0..width)
                                    .map(|i| {
                                        if k == 0 && i > 0 && !paper {
                                            0.0
                                        } else {
                                            c[(k * width + i) % 60]
                                        }
                                    })
                                    .collect()
                            })
                            .collect();
                        let kind = if paper {
                            FieldKind::Paper
                        } else {
                            FieldKind::Torsion
                        };
                        Field::try_new(kind, order, knots, coeffs).unwrap()
                    }),
            ]
        }

        proptest! {
            #[test]
            fn field_enclosures_hold_samples(
                f in arb_field(),
                x0 in 0.0f64..1.5,
                z0 in 0.0f64..6.3,
                wx in 1e-4f64..0.2,
                wz in 1e-4f64..0.4,
                vertical in any::<bool>(),
            ) {
                let x0 = if vertical { 0.0 } else { x0 };
                let (bx, bz) = (Interval::new(x0, x0 + wx), Interval::new(z0, z0 + wz));
                let h = f.torsion_real(Hess::variable(0, bx), Hess::variable(1, bz));
                let (cx, cz) = (bx.mid(), bz.mid());
                let at = f.torsion_real(Grad::variable(0, Interval::point(cx)), Grad::variable(1, Interval::point(cz)));
                let taylor = h.taylor(at, [cx, cz], [bx, bz]);
                for a in 0..=12 {
                    for b in 0..=12 {
                        let x = (x0 + wx * a as f64 / 12.0).min(bx.hi);
                        let z = (z0 + wz * b as f64 / 12.0).min(bz.hi);
                        let t = f.torsion(x, z);
                        prop_assert_eq!(f.torsion_real(x, z).to_bits(), t.to_bits());
                        let grow = |i: Interval, by: f64| Interval::new(i.lo - by, i.hi + by);
                        prop_assert!(grow(h.value, 1e-12).contains(t), "{t} {:?}", h.value);
                        prop_assert!(grow(taylor, 1e-12).contains(t) || taylor.lo.is_nan(), "{t} {taylor:?}");
                        let d = 1e-6;
                        if x > 2.0 * d {
                            let gx = (f.torsion(x + d, z) - f.torsion(x - d, z)) / (2.0 * d);
                            let gz = (f.torsion(x, z + d) - f.torsion(x, z - d)) / (2.0 * d);
                            // Away from the square's clamped edge (a kink).
                            let edge = f.extent().is_some_and(|e| {
                                let (u, v) = (x * z.cos(), x * z.sin());
                                (u.abs() - e).abs() < 1e-4 || (v.abs() - e).abs() < 1e-4
                            });
                            if !edge {
                                prop_assert!(grow(h.d[0], 1e-5).contains(gx), "{gx} {:?}", h.d[0]);
                                prop_assert!(grow(h.d[1], 1e-5).contains(gz), "{gz} {:?}", h.d[1]);
                            }
                        }
                    }
                }
            }
        }
    }
}
