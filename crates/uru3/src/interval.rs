//! Rigorous enclosures: closed intervals of `f64` with outward rounding ([`Interval`]), their
//! first- and second-order forward derivatives over a box of two variables ([`Grad`],
//! [`Hess`]), and the arithmetic the certifier's formulas are written in once for every number
//! type ([`Real`]: `f64` for a plain value, [`Interval`] at a point, [`Grad`] and [`Hess`]
//! over a box, for the mean-value and the second-order Taylor form).
//!
//! **Outward rounding.** IEEE-754 `+ − × ÷` and `sqrt` are correctly rounded to nearest, so the
//! exact result lies within half an ulp of the computed one: stepping each bound one float
//! outward (`f64::next_down` / `f64::next_up`) gives a valid enclosure. `sin` and `cos` come
//! from the platform's libm, which is not correctly rounded but within one ulp on every libm
//! Rust uses (glibc, musl, the Apple and Windows libraries, the `libm` crate): their bounds are
//! widened by `4.5` ulps (relative `1e-15`) and an absolute `1e-300`, and an extremum
//! `±1` inside the argument interval is found with a margin of `1e-12·(1 + |x|)`, so that a
//! doubtful case is always counted in. The tests check the bounds on cases whose exact values
//! are known to double-double precision.
//!
//! Why by hand: the maintained interval crate (`inari`) refuses to compile on x86-64 unless
//! the whole build requires AVX2 and FMA (its rounding-mode code), which would drop the
//! portable binary and wheel. The certifier needs about a dozen operations, each a few lines
//! on top of correctly rounded IEEE arithmetic.
//!
//! **Constants.** A formula's constant enters through [`Real::scale`], [`Real::shift`] and
//! [`Real::div_cst`] rather than as `cst(k)` in a product: over a box the constant's zero
//! derivatives are then not multiplied out (a [`Hess`] product is 17 interval products, its
//! scaling 6), and the enclosure is never wider than the product's (tested).
//!
//! An interval whose bounds are not both numbers (a NaN from an invalid operation) is
//! [`Interval::ENTIRE`]: it proves nothing, which is always sound.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// The closed interval `[lo, hi]` (`lo ≤ hi`; either may be infinite).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Interval {
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
}

/// Relative widening of libm's `sin`/`cos` results (more than 4.5 ulps of any result).
const LIBM_RELATIVE: f64 = 1e-15;
/// Absolute widening of libm's results (covers results that underflow).
const LIBM_ABSOLUTE: f64 = 1e-300;

#[inline]
fn down(x: f64) -> f64 {
    x.next_down()
}

#[inline]
fn up(x: f64) -> f64 {
    x.next_up()
}

impl Interval {
    /// Every real number: proves nothing.
    pub const ENTIRE: Interval = Interval {
        lo: f64::NEG_INFINITY,
        hi: f64::INFINITY,
    };

    /// `[lo, hi]`; [`Self::ENTIRE`] unless `lo ≤ hi` (so a NaN bound proves nothing).
    #[inline]
    pub fn new(lo: f64, hi: f64) -> Self {
        if lo <= hi {
            Interval { lo, hi }
        } else {
            Self::ENTIRE
        }
    }

    /// The point `[x, x]` (an `f64` is exact).
    #[inline]
    pub fn point(x: f64) -> Self {
        Self::new(x, x)
    }

    /// `hi − lo`, rounded up.
    #[inline]
    pub fn width(self) -> f64 {
        up(self.hi - self.lo)
    }

    /// The midpoint (a float inside the interval; `0` for an unbounded one).
    #[inline]
    pub fn mid(self) -> f64 {
        let m = 0.5 * self.lo + 0.5 * self.hi;
        if m.is_finite() {
            m.clamp(self.lo, self.hi)
        } else {
            0.0
        }
    }

    /// The smallest interval holding both.
    #[inline]
    pub fn hull(self, o: Interval) -> Interval {
        Interval::new(self.lo.min(o.lo), self.hi.max(o.hi))
    }

    /// The common part, `None` when they do not meet.
    #[inline]
    pub fn intersect(self, o: Interval) -> Option<Interval> {
        let (lo, hi) = (self.lo.max(o.lo), self.hi.min(o.hi));
        (lo <= hi).then_some(Interval { lo, hi })
    }

    /// Whether `x` lies in it.
    #[inline]
    pub fn contains(self, x: f64) -> bool {
        self.lo <= x && x <= self.hi
    }

    /// `x²` (tighter than `x·x`: never negative).
    #[inline]
    pub fn sqr(self) -> Interval {
        let (a, b) = (self.lo.abs(), self.hi.abs());
        let big = up(a.max(b) * a.max(b));
        if self.lo <= 0.0 && self.hi >= 0.0 {
            Interval::new(0.0, big)
        } else {
            Interval::new(down(a.min(b) * a.min(b)).max(0.0), big)
        }
    }

    /// `√x` over the non-negative part (the quantities whose root is taken are non-negative;
    /// a negative part is overestimation). [`Self::ENTIRE`] when wholly negative.
    #[inline]
    pub fn sqrt(self) -> Interval {
        // Wholly negative or NaN.
        if self.hi.partial_cmp(&0.0).is_none_or(|o| o.is_lt()) {
            return Self::ENTIRE;
        }
        Interval::new(down(self.lo.max(0.0).sqrt()).max(0.0), up(self.hi.sqrt()))
    }

    /// `|x|`.
    #[inline]
    pub fn abs(self) -> Interval {
        if self.lo >= 0.0 {
            self
        } else if self.hi <= 0.0 {
            -self
        } else {
            Interval::new(0.0, (-self.lo).max(self.hi))
        }
    }

    /// `max(x, y)` over both.
    #[inline]
    pub fn max(self, o: Interval) -> Interval {
        Interval::new(self.lo.max(o.lo), self.hi.max(o.hi))
    }

    /// `k·x` for an exact constant `k`: each bound's product rounded outward (the same
    /// enclosure as `[k, k]·x`, at two products instead of four).
    #[inline]
    pub fn scale(self, k: f64) -> Interval {
        let (a, b) = (self.lo * k, self.hi * k);
        if k >= 0.0 {
            Interval::new(down(a), up(b))
        } else {
            Interval::new(down(b), up(a))
        }
    }

    /// `x + k` for an exact constant `k`.
    #[inline]
    pub fn shift(self, k: f64) -> Interval {
        Interval::new(down(self.lo + k), up(self.hi + k))
    }

    /// `x / k` for an exact constant `k` ([`Self::ENTIRE`] for `k = 0`, as `x / [0, 0]`).
    #[inline]
    pub fn div_cst(self, k: f64) -> Interval {
        let (a, b) = (self.lo / k, self.hi / k);
        if k > 0.0 {
            Interval::new(down(a), up(b))
        } else if k < 0.0 {
            Interval::new(down(b), up(a))
        } else {
            Self::ENTIRE
        }
    }

    /// `(sin x, cos x)` over the interval (module doc: libm's bounds widened, the extrema
    /// counted in with a margin).
    pub fn sin_cos(self) -> (Interval, Interval) {
        use std::f64::consts::{FRAC_PI_2, PI, TAU};
        let short = (self.hi - self.lo) < TAU;
        if !short || !self.lo.is_finite() || !self.hi.is_finite() {
            let one = Interval::new(-1.0, 1.0);
            return (one, one);
        }
        let eps = 1e-12 * (1.0 + self.lo.abs().max(self.hi.abs()));
        // Whether some `offset + 2πk` lies in `[lo − eps, hi + eps]`.
        let hits = |offset: f64| {
            let k = ((self.hi + eps - offset) / TAU).floor();
            offset + TAU * k >= self.lo - eps
        };
        let widen = |v: f64| {
            let w = v.abs() * LIBM_RELATIVE + LIBM_ABSOLUTE;
            (down(v - w), up(v + w))
        };
        let bounds = |f: fn(f64) -> f64, top: f64, bottom: f64| {
            let (a0, a1) = widen(f(self.lo));
            let (b0, b1) = widen(f(self.hi));
            let mut lo = a0.min(b0);
            let mut hi = a1.max(b1);
            if hits(top) {
                hi = 1.0;
            }
            if hits(bottom) {
                lo = -1.0;
            }
            Interval::new(lo.max(-1.0), hi.min(1.0))
        };
        (
            bounds(f64::sin, FRAC_PI_2, -FRAC_PI_2),
            bounds(f64::cos, 0.0, PI),
        )
    }
}

impl Add for Interval {
    type Output = Interval;
    #[inline]
    fn add(self, o: Interval) -> Interval {
        Interval::new(down(self.lo + o.lo), up(self.hi + o.hi))
    }
}

impl Sub for Interval {
    type Output = Interval;
    #[inline]
    fn sub(self, o: Interval) -> Interval {
        Interval::new(down(self.lo - o.hi), up(self.hi - o.lo))
    }
}

impl Neg for Interval {
    type Output = Interval;
    #[inline]
    fn neg(self) -> Interval {
        Interval {
            lo: -self.hi,
            hi: -self.lo,
        }
    }
}

impl Mul for Interval {
    type Output = Interval;
    #[inline]
    fn mul(self, o: Interval) -> Interval {
        let p = [
            self.lo * o.lo,
            self.lo * o.hi,
            self.hi * o.lo,
            self.hi * o.hi,
        ];
        if p.iter().any(|x| x.is_nan()) {
            // 0 × ∞: an unbounded factor.
            return Interval::ENTIRE;
        }
        let lo = p.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = p.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Interval::new(down(lo), up(hi))
    }
}

impl Div for Interval {
    type Output = Interval;
    #[inline]
    fn div(self, o: Interval) -> Interval {
        if !(o.lo > 0.0 || o.hi < 0.0) {
            return Interval::ENTIRE;
        }
        let q = [
            self.lo / o.lo,
            self.lo / o.hi,
            self.hi / o.lo,
            self.hi / o.hi,
        ];
        if q.iter().any(|x| x.is_nan()) {
            return Interval::ENTIRE;
        }
        let lo = q.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Interval::new(down(lo), up(hi))
    }
}

/// A function of two variables `(x₀, x₁)` over a box, enclosed with its gradient: `value`
/// holds the function's values over the box and `d[j]` its partial derivative in `x_j` (for a
/// function that is only Lipschitz, as `|x|` and `max` are, its generalised gradient), so the
/// mean-value form `f(c) + Σ_j d[j]·(X_j − c_j)` encloses it too ([`Grad::mean_value`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grad {
    /// The values over the box.
    pub value: Interval,
    /// The partial derivatives over the box.
    pub d: [Interval; 2],
}

impl Grad {
    /// The variable `x_j` over `range`.
    pub fn variable(j: usize, range: Interval) -> Grad {
        let mut d = [Interval::point(0.0); 2];
        d[j] = Interval::point(1.0);
        Grad { value: range, d }
    }

    /// A constant.
    #[inline]
    pub fn constant(x: Interval) -> Grad {
        Grad {
            value: x,
            d: [Interval::point(0.0); 2],
        }
    }

    /// The enclosure over the box `x`: the mean-value form about `centre` (where the function
    /// is enclosed by `at_centre`) intersected with the natural enclosure `self.value`.
    pub fn mean_value(self, at_centre: Interval, centre: [f64; 2], x: [Interval; 2]) -> Interval {
        let mut e = at_centre;
        for j in 0..2 {
            e = e + self.d[j] * (x[j] - Interval::point(centre[j]));
        }
        e.intersect(self.value).unwrap_or(self.value)
    }

    #[inline]
    fn chain(self, value: Interval, slope: Interval) -> Grad {
        Grad {
            value,
            d: [slope * self.d[0], slope * self.d[1]],
        }
    }
}

impl Add for Grad {
    type Output = Grad;
    #[inline]
    fn add(self, o: Grad) -> Grad {
        Grad {
            value: self.value + o.value,
            d: [self.d[0] + o.d[0], self.d[1] + o.d[1]],
        }
    }
}

impl Sub for Grad {
    type Output = Grad;
    #[inline]
    fn sub(self, o: Grad) -> Grad {
        Grad {
            value: self.value - o.value,
            d: [self.d[0] - o.d[0], self.d[1] - o.d[1]],
        }
    }
}

impl Neg for Grad {
    type Output = Grad;
    #[inline]
    fn neg(self) -> Grad {
        Grad {
            value: -self.value,
            d: [-self.d[0], -self.d[1]],
        }
    }
}

impl Mul for Grad {
    type Output = Grad;
    #[inline]
    fn mul(self, o: Grad) -> Grad {
        Grad {
            value: self.value * o.value,
            d: [
                self.d[0] * o.value + self.value * o.d[0],
                self.d[1] * o.value + self.value * o.d[1],
            ],
        }
    }
}

impl Div for Grad {
    type Output = Grad;
    #[inline]
    fn div(self, o: Grad) -> Grad {
        let q = self.value / o.value;
        Grad {
            value: q,
            d: [
                (self.d[0] - q * o.d[0]) / o.value,
                (self.d[1] - q * o.d[1]) / o.value,
            ],
        }
    }
}

/// The numbers the certifier's formulas are written over, once: `f64` (a plain value),
/// [`Interval`] (a rigorous enclosure at a point or over a box) and [`Grad`] (an enclosure with
/// its gradient over a box).
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// A constant of the formula (an `f64`, exact).
    fn cst(x: f64) -> Self;
    /// `k·x` for an exact constant `k` (the value of `cst(k) * x`; over a box, each of its
    /// enclosures scaled instead of multiplied out with a constant's zero derivatives).
    fn scale(self, k: f64) -> Self;
    /// `x + k` for an exact constant `k` (the derivatives unchanged).
    fn shift(self, k: f64) -> Self;
    /// `x / k` for an exact constant `k ≠ 0`.
    fn div_cst(self, k: f64) -> Self;
    /// `x²`.
    fn sqr(self) -> Self;
    /// `√x` (over the non-negative part, see [`Interval::sqrt`]).
    fn sqrt(self) -> Self;
    /// `(sin x, cos x)`.
    fn sin_cos(self) -> (Self, Self);
    /// `|x|`.
    fn abs(self) -> Self;
    /// `max(x, y)`.
    fn max(self, o: Self) -> Self;
    /// The smallest enclosure of both (for a piecewise function whose pieces both apply;
    /// `f64`: the first, as only one piece applies at a point).
    fn hull(self, o: Self) -> Self;
    /// The bounds of the values (`[x, x]` for an `f64`).
    fn range(self) -> Interval;
    /// The same quantity on the part of the box where its value lies in `range` (`None` where
    /// it never does): its values intersected with `range`, its derivatives kept (those over
    /// the whole box hold those over any part). For a piecewise function, each piece on its
    /// own part. `f64`: itself.
    fn restrict(self, range: Interval) -> Option<Self>;
    /// Whether this type is a plain value (`f64`): a formula may then take the exact path a
    /// float evaluation takes instead of an enclosure's.
    const POINT: bool = false;
    /// `g(u, v)` for a function `g` of which `jet` encloses the value and the partial
    /// derivatives over the values of `(u, v)` (the chain rule to second order). Not for
    /// `f64` (which evaluates `g` itself): its value is `jet.value`'s midpoint.
    fn compose(u: Self, v: Self, jet: Jet2) -> Self;
}

/// `x` where `positive`, else `−x`: a sign `±1` applied exactly (no product, no rounding).
#[inline]
pub fn signed<T: Real>(positive: bool, x: T) -> T {
    if positive {
        x
    } else {
        -x
    }
}

/// Enclosures of a function `g(u, v)`, its gradient `[g_u, g_v]` and its Hessian
/// `[g_uu, g_uv, g_vv]` over a box of `(u, v)` (the Hessian [`Interval::ENTIRE`] where `g` may
/// not be twice differentiable on it), for [`Real::compose`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jet2 {
    /// The values.
    pub value: Interval,
    /// The first partial derivatives.
    pub d: [Interval; 2],
    /// The second partial derivatives.
    pub h: [Interval; 3],
}

impl Jet2 {
    /// The smallest jet holding both.
    pub fn hull(self, o: Jet2) -> Jet2 {
        Jet2 {
            value: self.value.hull(o.value),
            d: [self.d[0].hull(o.d[0]), self.d[1].hull(o.d[1])],
            h: [
                self.h[0].hull(o.h[0]),
                self.h[1].hull(o.h[1]),
                self.h[2].hull(o.h[2]),
            ],
        }
    }
}

impl Real for f64 {
    const POINT: bool = true;
    fn restrict(self, _: Interval) -> Option<f64> {
        Some(self)
    }
    fn compose(_: f64, _: f64, jet: Jet2) -> f64 {
        jet.value.mid()
    }
    #[inline]
    fn cst(x: f64) -> f64 {
        x
    }
    #[inline]
    fn scale(self, k: f64) -> f64 {
        k * self
    }
    #[inline]
    fn shift(self, k: f64) -> f64 {
        self + k
    }
    #[inline]
    fn div_cst(self, k: f64) -> f64 {
        self / k
    }
    #[inline]
    fn sqr(self) -> f64 {
        self * self
    }
    #[inline]
    fn sqrt(self) -> f64 {
        self.max(0.0).sqrt()
    }
    #[inline]
    fn sin_cos(self) -> (f64, f64) {
        f64::sin_cos(self)
    }
    #[inline]
    fn abs(self) -> f64 {
        f64::abs(self)
    }
    #[inline]
    fn max(self, o: f64) -> f64 {
        if self > o {
            self
        } else {
            o
        }
    }
    #[inline]
    fn hull(self, _: f64) -> f64 {
        self
    }
    /// `[x, x]`, NaN bounds kept (a NaN stays a NaN on the float path).
    #[inline]
    fn range(self) -> Interval {
        Interval { lo: self, hi: self }
    }
}

impl Real for Interval {
    fn restrict(self, range: Interval) -> Option<Interval> {
        self.intersect(range)
    }
    fn compose(_: Interval, _: Interval, jet: Jet2) -> Interval {
        jet.value
    }
    #[inline]
    fn cst(x: f64) -> Interval {
        Interval::point(x)
    }
    #[inline]
    fn scale(self, k: f64) -> Interval {
        Interval::scale(self, k)
    }
    #[inline]
    fn shift(self, k: f64) -> Interval {
        Interval::shift(self, k)
    }
    #[inline]
    fn div_cst(self, k: f64) -> Interval {
        Interval::div_cst(self, k)
    }
    #[inline]
    fn sqr(self) -> Interval {
        Interval::sqr(self)
    }
    #[inline]
    fn sqrt(self) -> Interval {
        Interval::sqrt(self)
    }
    #[inline]
    fn sin_cos(self) -> (Interval, Interval) {
        Interval::sin_cos(self)
    }
    #[inline]
    fn abs(self) -> Interval {
        Interval::abs(self)
    }
    #[inline]
    fn max(self, o: Interval) -> Interval {
        Interval::max(self, o)
    }
    #[inline]
    fn hull(self, o: Interval) -> Interval {
        Interval::hull(self, o)
    }
    #[inline]
    fn range(self) -> Interval {
        self
    }
}

impl Real for Grad {
    fn restrict(self, range: Interval) -> Option<Grad> {
        self.value
            .intersect(range)
            .map(|value| Grad { value, ..self })
    }
    fn compose(u: Grad, v: Grad, jet: Jet2) -> Grad {
        Grad {
            value: jet.value,
            d: [0, 1].map(|k| jet.d[0] * u.d[k] + jet.d[1] * v.d[k]),
        }
    }
    #[inline]
    fn cst(x: f64) -> Grad {
        Grad::constant(Interval::point(x))
    }
    #[inline]
    fn scale(self, k: f64) -> Grad {
        Grad {
            value: self.value.scale(k),
            d: self.d.map(|d| d.scale(k)),
        }
    }
    #[inline]
    fn shift(self, k: f64) -> Grad {
        Grad {
            value: self.value.shift(k),
            d: self.d,
        }
    }
    #[inline]
    fn div_cst(self, k: f64) -> Grad {
        Grad {
            value: self.value.div_cst(k),
            d: self.d.map(|d| d.div_cst(k)),
        }
    }
    #[inline]
    fn sqr(self) -> Grad {
        let two_x = self.value.scale(2.0);
        self.chain(self.value.sqr(), two_x)
    }
    #[inline]
    fn sqrt(self) -> Grad {
        let r = self.value.sqrt();
        self.chain(r, Interval::point(0.5) / r)
    }
    #[inline]
    fn sin_cos(self) -> (Grad, Grad) {
        let (s, c) = self.value.sin_cos();
        (self.chain(s, c), self.chain(c, -s))
    }
    #[inline]
    fn abs(self) -> Grad {
        if self.value.lo >= 0.0 {
            self
        } else if self.value.hi <= 0.0 {
            -self
        } else {
            // The generalised gradient: every slope between −d and d.
            let h = |d: Interval| d.hull(-d);
            Grad {
                value: self.value.abs(),
                d: [h(self.d[0]), h(self.d[1])],
            }
        }
    }
    #[inline]
    fn max(self, o: Grad) -> Grad {
        if self.value.lo > o.value.hi {
            self
        } else if o.value.lo > self.value.hi {
            o
        } else {
            Grad {
                value: self.value.max(o.value),
                d: [self.d[0].hull(o.d[0]), self.d[1].hull(o.d[1])],
            }
        }
    }
    #[inline]
    fn hull(self, o: Grad) -> Grad {
        Grad {
            value: self.value.hull(o.value),
            d: [self.d[0].hull(o.d[0]), self.d[1].hull(o.d[1])],
        }
    }
    #[inline]
    fn range(self) -> Interval {
        self.value
    }
}

/// A function of two variables over a box enclosed with its gradient and Hessian
/// (`h = [∂²/∂x₀², ∂²/∂x₀∂x₁, ∂²/∂x₁²]`; [`Interval::ENTIRE`] where it may not be twice
/// differentiable on the box), for the second-order Taylor form
/// `f(c) + ∇f(c)·δ + ½ δᵀ H(X) δ`, `δ = X − c` ([`Hess::taylor`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hess {
    /// The values over the box.
    pub value: Interval,
    /// The partial derivatives over the box.
    pub d: [Interval; 2],
    /// The second partial derivatives over the box.
    pub h: [Interval; 3],
}

const ZERO: Interval = Interval { lo: 0.0, hi: 0.0 };

impl Hess {
    /// The variable `x_j` over `range`.
    pub fn variable(j: usize, range: Interval) -> Hess {
        let mut d = [ZERO; 2];
        d[j] = Interval::point(1.0);
        Hess {
            value: range,
            d,
            h: [ZERO; 3],
        }
    }

    /// A constant.
    pub fn constant(x: Interval) -> Hess {
        Hess {
            value: x,
            d: [ZERO; 2],
            h: [ZERO; 3],
        }
    }

    /// The first-order part.
    pub fn grad(self) -> Grad {
        Grad {
            value: self.value,
            d: self.d,
        }
    }

    /// The second-order Taylor form over the box `x` about `centre`, where the function and its
    /// gradient are enclosed by `at_centre`.
    pub fn taylor(self, at_centre: Grad, centre: [f64; 2], x: [Interval; 2]) -> Interval {
        let d = [
            x[0] - Interval::point(centre[0]),
            x[1] - Interval::point(centre[1]),
        ];
        at_centre.value
            + at_centre.d[0] * d[0]
            + at_centre.d[1] * d[1]
            + (self.h[0] * d[0].sqr() + self.h[2] * d[1].sqr()).scale(0.5)
            + self.h[1] * (d[0] * d[1])
    }

    /// `g(self)` for a twice differentiable `g` with `g(a)`, `g'(a)`, `g''(a)` enclosed by
    /// `v`, `g1`, `g2` over the values `a`.
    #[inline]
    fn chain(self, v: Interval, g1: Interval, g2: Interval) -> Hess {
        let d = self.d;
        Hess {
            value: v,
            d: [g1 * d[0], g1 * d[1]],
            h: [
                g2 * d[0].sqr() + g1 * self.h[0],
                g2 * (d[0] * d[1]) + g1 * self.h[1],
                g2 * d[1].sqr() + g1 * self.h[2],
            ],
        }
    }
}

impl Add for Hess {
    type Output = Hess;
    #[inline]
    fn add(self, o: Hess) -> Hess {
        Hess {
            value: self.value + o.value,
            d: [self.d[0] + o.d[0], self.d[1] + o.d[1]],
            h: [self.h[0] + o.h[0], self.h[1] + o.h[1], self.h[2] + o.h[2]],
        }
    }
}

impl Sub for Hess {
    type Output = Hess;
    #[inline]
    fn sub(self, o: Hess) -> Hess {
        Hess {
            value: self.value - o.value,
            d: [self.d[0] - o.d[0], self.d[1] - o.d[1]],
            h: [self.h[0] - o.h[0], self.h[1] - o.h[1], self.h[2] - o.h[2]],
        }
    }
}

impl Neg for Hess {
    type Output = Hess;
    #[inline]
    fn neg(self) -> Hess {
        Hess {
            value: -self.value,
            d: [-self.d[0], -self.d[1]],
            h: [-self.h[0], -self.h[1], -self.h[2]],
        }
    }
}

impl Mul for Hess {
    type Output = Hess;
    #[inline]
    fn mul(self, o: Hess) -> Hess {
        let (a, b) = (self, o);
        Hess {
            value: a.value * b.value,
            d: [
                a.d[0] * b.value + a.value * b.d[0],
                a.d[1] * b.value + a.value * b.d[1],
            ],
            h: [
                a.h[0] * b.value + (a.d[0] * b.d[0]).scale(2.0) + a.value * b.h[0],
                a.h[1] * b.value + a.d[0] * b.d[1] + a.d[1] * b.d[0] + a.value * b.h[1],
                a.h[2] * b.value + (a.d[1] * b.d[1]).scale(2.0) + a.value * b.h[2],
            ],
        }
    }
}

impl Div for Hess {
    type Output = Hess;
    #[inline]
    fn div(self, o: Hess) -> Hess {
        // a · (1/b): 1/x has slopes −1/x² and 2/x³.
        let r = Interval::point(1.0) / o.value;
        let r2 = r.sqr();
        let inv = o.chain(r, -r2, r2.scale(2.0) * r);
        self * inv
    }
}

impl Real for Hess {
    fn restrict(self, range: Interval) -> Option<Hess> {
        self.value
            .intersect(range)
            .map(|value| Hess { value, ..self })
    }
    fn compose(u: Hess, v: Hess, jet: Jet2) -> Hess {
        let [gu, gv] = jet.d;
        let [guu, guv, gvv] = jet.h;
        // (j, k) for the three second derivatives, and where each is stored.
        let second = |j: usize, k: usize, i: usize| {
            guu * (u.d[j] * u.d[k])
                + guv * (u.d[j] * v.d[k] + u.d[k] * v.d[j])
                + gvv * (v.d[j] * v.d[k])
                + gu * u.h[i]
                + gv * v.h[i]
        };
        Hess {
            value: jet.value,
            d: [0, 1].map(|k| gu * u.d[k] + gv * v.d[k]),
            h: [second(0, 0, 0), second(0, 1, 1), second(1, 1, 2)],
        }
    }
    #[inline]
    fn cst(x: f64) -> Hess {
        Hess {
            value: Interval::point(x),
            d: [ZERO; 2],
            h: [ZERO; 3],
        }
    }
    #[inline]
    fn scale(self, k: f64) -> Hess {
        Hess {
            value: self.value.scale(k),
            d: self.d.map(|d| d.scale(k)),
            h: self.h.map(|h| h.scale(k)),
        }
    }
    #[inline]
    fn shift(self, k: f64) -> Hess {
        Hess {
            value: self.value.shift(k),
            ..self
        }
    }
    #[inline]
    fn div_cst(self, k: f64) -> Hess {
        Hess {
            value: self.value.div_cst(k),
            d: self.d.map(|d| d.div_cst(k)),
            h: self.h.map(|h| h.div_cst(k)),
        }
    }
    #[inline]
    fn sqr(self) -> Hess {
        self.chain(
            self.value.sqr(),
            self.value.scale(2.0),
            Interval::point(2.0),
        )
    }
    #[inline]
    fn sqrt(self) -> Hess {
        let r = self.value.sqrt();
        let g1 = Interval::point(0.5) / r;
        let g2 = -(Interval::point(0.25) / (r * self.value));
        self.chain(r, g1, g2)
    }
    #[inline]
    fn sin_cos(self) -> (Hess, Hess) {
        let (s, c) = self.value.sin_cos();
        (self.chain(s, c, -s), self.chain(c, -s, -c))
    }
    #[inline]
    fn abs(self) -> Hess {
        if self.value.lo >= 0.0 {
            self
        } else if self.value.hi <= 0.0 {
            -self
        } else {
            let g = self.grad().abs();
            Hess {
                value: g.value,
                d: g.d,
                h: [Interval::ENTIRE; 3],
            }
        }
    }
    #[inline]
    fn max(self, o: Hess) -> Hess {
        if self.value.lo > o.value.hi {
            self
        } else if o.value.lo > self.value.hi {
            o
        } else {
            let g = self.grad().max(o.grad());
            Hess {
                value: g.value,
                d: g.d,
                h: [Interval::ENTIRE; 3],
            }
        }
    }
    #[inline]
    fn hull(self, o: Hess) -> Hess {
        Hess {
            value: self.value.hull(o.value),
            d: [self.d[0].hull(o.d[0]), self.d[1].hull(o.d[1])],
            h: [
                self.h[0].hull(o.h[0]),
                self.h[1].hull(o.h[1]),
                self.h[2].hull(o.h[2]),
            ],
        }
    }
    #[inline]
    fn range(self) -> Interval {
        self.value
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// `lo ≤ h + l ≤ hi` for a double-double `h + l` (|l| ≤ ulp(h)/2), decided exactly: the
    /// bound and `h` are floats whose difference is exact when they are close.
    fn holds(i: Interval, h: f64, l: f64) -> bool {
        let below = i.lo < h || (i.lo == h && l >= 0.0);
        let above = i.hi > h || (i.hi == h && l <= 0.0);
        below && above
    }

    /// Hard cases of `sin` and `cos`, their exact values to double-double precision (computed
    /// with 200-bit arithmetic): the arguments nearest a multiple of π, where the result is
    /// tiny and libm's error is largest relative to it.
    #[test]
    fn sin_cos_hold_known_hard_cases() {
        let sin_cases = [
            (
                std::f64::consts::PI,
                1.2246467991473532e-16,
                -2.99476980971834e-33,
            ),
            (355.0, -3.014435335948845e-05, 1.3012643991046347e-21),
            (0.5, 0.479425538604203, -5.103969860556013e-18),
            (22.0, -0.008851309290403876, 2.8485303089220057e-19),
        ];
        for (x, h, l) in sin_cases {
            let (s, _) = Interval::point(x).sin_cos();
            assert!(holds(s, h, l), "sin {x}: {s:?}");
            assert!(s.width() < 1e-14 * h.abs().max(1e-300) + 1e-299, "{s:?}");
        }
        let cos_cases = [
            (
                std::f64::consts::FRAC_PI_2,
                6.123233995736766e-17,
                -1.4973849048591698e-33,
            ),
            (std::f64::consts::TAU, 1.0, -2.999519565323715e-32),
            (7.0, 0.7539022543433046, 3.728245359710072e-17),
        ];
        for (x, h, l) in cos_cases {
            let (_, c) = Interval::point(x).sin_cos();
            assert!(holds(c, h, l), "cos {x}: {c:?}");
        }
        // An extremum inside: the bound is the extremum.
        let (s, c) = Interval::new(1.5, 1.6).sin_cos();
        assert_eq!(s.hi, 1.0);
        assert!(c.lo < 0.0 && c.hi > 0.0);
        let (s, c) = Interval::new(-0.1, 0.1).sin_cos();
        assert_eq!(c.hi, 1.0);
        assert!(s.lo < -0.0998 && s.hi > 0.0998);
    }

    proptest! {
        /// Each operation on points brackets the exact result, checked exactly: the rounding
        /// error of a sum by two-sum, of a product by a fused multiply-add, a quotient and a
        /// square root by the sign of a fused multiply-add.
        #[test]
        fn operations_bracket_the_exact_result(a in -1e6f64..1e6, b in -1e6f64..1e6) {
            let (x, y) = (Interval::point(a), Interval::point(b));
            // a + b = s + e exactly (two-sum).
            let s = a + b;
            let bb = s - a;
            let e = (a - (s - bb)) + (b - bb);
            let sum = x + y;
            prop_assert!(sum.lo - s <= e && e <= sum.hi - s);
            let dif = x - y;
            let d = a - b;
            let bb = a - d;
            let e = (a - (d + bb)) + (bb - b);
            prop_assert!(dif.lo - d <= e && e <= dif.hi - d);
            // a b = p + e exactly.
            let p = a * b;
            let e = a.mul_add(b, -p);
            let prod = x * y;
            prop_assert!(prod.lo - p <= e && e <= prod.hi - p);
            if b.abs() > 1e-300 {
                // lo ≤ a/b ⟺ lo·b − a ≤ 0 for b > 0 (signs flip for b < 0).
                let q = x / y;
                let sgn = b.signum();
                prop_assert!(sgn * q.lo.mul_add(b, -a) <= 0.0);
                prop_assert!(sgn * q.hi.mul_add(b, -a) >= 0.0);
            }
            // A constant's product, sum and quotient: the same checks.
            let sc = x.scale(b);
            prop_assert!(sc.lo - p <= e && e <= sc.hi - p);
            let sh = x.shift(b);
            let s = a + b;
            let bb = s - a;
            let e = (a - (s - bb)) + (b - bb);
            prop_assert!(sh.lo - s <= e && e <= sh.hi - s);
            if b.abs() > 1e-300 {
                let q = x.div_cst(b);
                let sgn = b.signum();
                prop_assert!(sgn * q.lo.mul_add(b, -a) <= 0.0);
                prop_assert!(sgn * q.hi.mul_add(b, -a) >= 0.0);
            } else {
                prop_assert_eq!(x.div_cst(0.0), Interval::ENTIRE);
            }
            let r = Interval::point(a.abs()).sqrt();
            prop_assert!(r.lo.mul_add(r.lo, -a.abs()) <= 0.0);
            prop_assert!(r.hi.mul_add(r.hi, -a.abs()) >= 0.0);
        }

        /// Over random intervals, `sin`, `cos`, `sqr`, `sqrt`, `abs` and the products hold the
        /// values at dense samples.
        #[test]
        fn enclosures_hold_samples(lo in -20.0f64..20.0, w in 0.0f64..7.0, lo2 in -3.0f64..3.0, w2 in 0.0f64..2.0) {
            let (i, j) = (Interval::new(lo, lo + w), Interval::new(lo2, lo2 + w2));
            let (s, c) = i.sin_cos();
            for k in 0..=200 {
                let x = (lo + w * k as f64 / 200.0).min(i.hi);
                let y = (lo2 + w2 * k as f64 / 200.0).min(j.hi);
                prop_assert!(s.contains(x.sin()) && c.contains(x.cos()), "{x} {s:?} {c:?}");
                prop_assert!(i.sqr().contains(x * x) && i.abs().contains(x.abs()));
                let big = lo.abs().max((lo + w).abs());
                prop_assert!(Interval::new(0.0, big).sqrt().contains(x.abs().sqrt()));
                prop_assert!((i * j).contains(x * y) && (i - j).contains(x - y));
                if !j.contains(0.0) {
                    prop_assert!((i / j).contains(x / y));
                }
            }
        }

        /// The gradient and Hessian of a composite function, at a point against central
        /// differences, and its Taylor and mean-value enclosures over a box against samples.
        #[test]
        fn derivatives_and_taylor_forms_hold(x0 in -2.0f64..2.0, y0 in -2.0f64..2.0, wx in 1e-4f64..0.3, wy in 1e-4f64..0.3) {
            fn f<T: Real>(x: T, y: T) -> T {
                let c = T::cst;
                let (s, _) = (x * y).sin_cos();
                let (_, cy) = y.sin_cos();
                s / (c(1.0) + x.sqr()) + (c(2.0) + cy).sqrt() * x - (x - y).abs() * c(0.1)
                    + (x * c(0.3)).max(y)
                    + (x.sqr().scale(-0.7).shift(0.4) * y).div_cst(1.3)
            }
            let (bx, by) = (Interval::new(x0, x0 + wx), Interval::new(y0, y0 + wy));
            let hb = f(Hess::variable(0, bx), Hess::variable(1, by));
            let (cx, cy) = (bx.mid(), by.mid());
            let at = f(Grad::variable(0, Interval::point(cx)), Grad::variable(1, Interval::point(cy)));
            let taylor = hb.taylor(at, [cx, cy], [bx, by]);
            let mean = hb.grad().mean_value(at.value, [cx, cy], [bx, by]);
            for a in 0..=10 {
                for b in 0..=10 {
                    let (x, y) = (
                        (x0 + wx * a as f64 / 10.0).min(bx.hi),
                        (y0 + wy * b as f64 / 10.0).min(by.hi),
                    );
                    let v = f(x, y);
                    prop_assert!(hb.value.contains(v) && mean.contains(v) && taylor.contains(v),
                        "{v} {:?} {mean:?} {taylor:?}", hb.value);
                    // Central differences of a smooth point (away from the kinks of |x − y|
                    // and max) inside the gradient's enclosure, to their own error.
                    let h = 1e-6;
                    if (x - y).abs() > 1e-3 && (0.3 * x - y).abs() > 1e-3 {
                        let gx = (f(x + h, y) - f(x - h, y)) / (2.0 * h);
                        let gy = (f(x, y + h) - f(x, y - h)) / (2.0 * h);
                        let grow = |i: Interval| Interval::new(i.lo - 1e-6, i.hi + 1e-6);
                        prop_assert!(grow(hb.d[0]).contains(gx) && grow(hb.d[1]).contains(gy));
                    }
                }
            }
        }

        /// A constant's product, sum and quotient (`scale`, `shift`, `div_cst`) lie inside the
        /// generic operations with the constant as a point (`cst(k) * x`, `x + cst(k)`,
        /// `x / cst(k)`), value, gradient and Hessian alike: they are the same enclosures without
        /// the constant's zero derivatives multiplied out.
        #[test]
        fn constant_operations_lie_inside_the_generic_ones(
            x0 in -2.0f64..2.0, y0 in -2.0f64..2.0, wx in 1e-4f64..0.3, wy in 1e-4f64..0.3,
            k in prop_oneof![-3.0f64..3.0, Just(0.0), Just(1.0), Just(-1.0), Just(2.0)],
        ) {
            let (bx, by) = (Interval::new(x0, x0 + wx), Interval::new(y0, y0 + wy));
            let (hx, hy) = (Hess::variable(0, bx), Hess::variable(1, by));
            // A function with every part non-trivial.
            let (s, _) = (hx * hy).sin_cos();
            let f = s + hx.sqr() * hy;
            let inside = |a: Hess, b: Hess| {
                let sub = |i: Interval, j: Interval| j.lo <= i.lo && i.hi <= j.hi;
                sub(a.value, b.value)
                    && (0..2).all(|j| sub(a.d[j], b.d[j]))
                    && (0..3).all(|j| sub(a.h[j], b.h[j]))
            };
            let c = Hess::cst(k);
            prop_assert!(inside(f.scale(k), c * f), "{:?}\n{:?}", f.scale(k), c * f);
            prop_assert!(inside(f.shift(k), f + c));
            if k != 0.0 {
                prop_assert!(inside(f.div_cst(k), f / c));
            }
            let g = f.grad();
            let cg = Grad::cst(k);
            let inside_g = |a: Grad, b: Grad| {
                let sub = |i: Interval, j: Interval| j.lo <= i.lo && i.hi <= j.hi;
                sub(a.value, b.value) && (0..2).all(|j| sub(a.d[j], b.d[j]))
            };
            prop_assert!(inside_g(g.scale(k), cg * g));
            prop_assert!(inside_g(g.shift(k), g + cg));
            if k != 0.0 {
                prop_assert!(inside_g(g.div_cst(k), g / cg));
            }
        }
    }
}
