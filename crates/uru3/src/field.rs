//! Redundant-angle fields over the workspace (SPEC §5): how the third angle is chosen at every
//! tilt `(xi_x, xi_z)`.
//!
//! Both forms are a Fourier series in `xi_z` whose coefficients are natural cubic splines in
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
//!   singularity `sigma = 0` there (SPEC §5 pitfall).
//!
//! Angles in radians.

use crate::pose::Pose;

/// Which quantity the Fourier series describes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FieldKind {
    /// The series is the torsion `sigma`; continuous at the vertical.
    Torsion,
    /// The series is `phi` (paper eq. 12); discontinuous at the vertical.
    Paper,
}

impl FieldKind {
    /// `torsion` or `paper`.
    pub fn as_str(self) -> &'static str {
        match self {
            FieldKind::Torsion => "torsion",
            FieldKind::Paper => "paper",
        }
    }
}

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
    /// A torsion field has a non-zero `xi_z` term at the vertical.
    #[error("torsion field: the xi_z-dependent coefficients must vanish at xi_x = 0 (continuity at the vertical); coefficient {index} is {value}")]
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
        let n = self.x.len();
        if n == 1 {
            return self.y[0];
        }
        let (x, y, m) = (&self.x, &self.y, &self.m);
        let slope = |i: usize| {
            // Derivative at the ends (natural: m = 0 there).
            let h = x[i + 1] - x[i];
            (y[i + 1] - y[i]) / h - h * (2.0 * m[i] + m[i + 1]) / 6.0
        };
        if t <= x[0] {
            return y[0] + slope(0) * (t - x[0]);
        }
        if t >= x[n - 1] {
            let i = n - 2;
            let h = x[i + 1] - x[i];
            let end_slope = (y[i + 1] - y[i]) / h + h * (m[i] + 2.0 * m[i + 1]) / 6.0;
            return y[n - 1] + end_slope * (t - x[n - 1]);
        }
        let i = match x.binary_search_by(|v| v.total_cmp(&t)) {
            Ok(i) => i.min(n - 2),
            Err(i) => i - 1,
        };
        let h = x[i + 1] - x[i];
        let a = (x[i + 1] - t) / h;
        let b = (t - x[i]) / h;
        a * y[i]
            + b * y[i + 1]
            + ((a * a * a - a) * m[i] + (b * b * b - b) * m[i + 1]) * h * h / 6.0
    }
}

/// A Fourier-in-`xi_z`, spline-in-`xi_x` redundant-angle field (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    kind: FieldKind,
    order: usize,
    knots: Vec<f64>,
    /// `coeffs[knot] = [c0, a1, b1, a2, b2, …, an, bn]`.
    coeffs: Vec<Vec<f64>>,
    splines: Vec<NaturalSpline>,
}

impl Field {
    /// Build a field from its knots and per-knot coefficients `[c0, a1, b1, …, an, bn]`.
    pub fn try_new(
        kind: FieldKind,
        order: usize,
        knots: Vec<f64>,
        coeffs: Vec<Vec<f64>>,
    ) -> Result<Self, FieldError> {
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
            splines,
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

    /// Which form.
    pub fn kind(&self) -> FieldKind {
        self.kind
    }
    /// Fourier order n.
    pub fn order(&self) -> usize {
        self.order
    }
    /// Knots in `xi_x`, rad.
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }
    /// Per-knot coefficients `[c0, a1, b1, …, an, bn]`.
    pub fn coefficients(&self) -> &[Vec<f64>] {
        &self.coeffs
    }

    /// The Fourier series value at `(xi_x, xi_z)`: `sigma` for a torsion field, `phi` for the
    /// paper's.
    pub fn series(&self, xi_x: f64, xi_z: f64) -> f64 {
        series_sum(self.order, |i| self.splines[i].eval(xi_x), xi_z, None)
    }

    /// Torsion `sigma = xi_z + phi` at `(xi_x, xi_z)`.
    pub fn torsion(&self, xi_x: f64, xi_z: f64) -> f64 {
        match self.kind {
            FieldKind::Torsion => self.series(xi_x, xi_z),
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

    /// The field along the ring `xi_x`: its Fourier coefficients there, the splines evaluated
    /// once (for evaluating many `xi_z` of one inclination; the same numbers as [`Self::phi`]).
    pub fn row(&self, xi_x: f64) -> FieldRow {
        FieldRow {
            kind: self.kind,
            order: self.order,
            coeffs: self.splines.iter().map(|s| s.eval(xi_x)).collect(),
        }
    }
}

/// `c0 + Σ_k (a_k cos k·xi_z + b_k sin k·xi_z)`, `coef(0) = c0`, `coef(2k−1) = a_k`,
/// `coef(2k) = b_k`; `trig[k−1] = (sin, cos)(k·xi_z)` when given. The one home of the series.
#[inline]
fn series_sum(
    order: usize,
    coef: impl Fn(usize) -> f64,
    xi_z: f64,
    trig: Option<&[(f64, f64)]>,
) -> f64 {
    let mut v = coef(0);
    for k in 1..=order {
        let (s, c) = match trig {
            Some(t) => t[k - 1],
            None => (k as f64 * xi_z).sin_cos(),
        };
        v += coef(2 * k - 1) * c + coef(2 * k) * s;
    }
    v
}

fn phi_of(kind: FieldKind, series: f64, xi_z: f64) -> f64 {
    match kind {
        FieldKind::Torsion => series - xi_z,
        FieldKind::Paper => series,
    }
}

/// A field's coefficients on one ring ([`Field::row`]).
#[derive(Debug, Clone, PartialEq)]
pub struct FieldRow {
    kind: FieldKind,
    order: usize,
    coeffs: Vec<f64>,
}

impl FieldRow {
    /// The redundant angle `phi` at `xi_z` on this ring.
    pub fn phi(&self, xi_z: f64) -> f64 {
        phi_of(
            self.kind,
            series_sum(self.order, |i| self.coeffs[i], xi_z, None),
            xi_z,
        )
    }

    /// [`Self::phi`] with `trig[k − 1] = (k·xi_z).sin_cos()` for `k = 1..=order` precomputed
    /// (see [`harmonics`]).
    pub fn phi_with(&self, xi_z: f64, trig: &[(f64, f64)]) -> f64 {
        phi_of(
            self.kind,
            series_sum(self.order, |i| self.coeffs[i], xi_z, Some(trig)),
            xi_z,
        )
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
            assert!((r - crate::pose::rot_z(0.8)).norm() < 1e-7);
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
}
