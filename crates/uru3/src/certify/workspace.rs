//! Certifying a design's field over its whole continuous workspace: branch and bound over
//! boxes of the tilt rectangle `xi_x ∈ [0, xi_x_max]`, `xi_z ∈ [0, 2π]`, with `phi` given by
//! the field.
//!
//! **Why the rectangle covers the vertical.** Every quantity certified is a function of the
//! orientation, and the polar map `(xi_x, xi_z) ↦ R` sends the rectangle onto the whole
//! workspace (the edge `xi_x = 0` onto the vertical). A bound proved for every point of the
//! rectangle is therefore proved for every orientation of the workspace, the vertical
//! included; the degenerate direction only means that the `xi_z`-derivatives vanish near
//! `xi_x = 0` for a field continuous there, which the mean-value form uses. (The tilt-plane
//! chart `(u, v)` would be needed for a statement about the derivatives at the vertical, not
//! for bounds on values.)
//!
//! **Per box** (`Interval`s with outward rounding): the field's `phi` and its gradient are
//! enclosed over the box (`Field::torsion_real`), then each measure of [`crate::certify::pose`]
//! by the mean-value form and the second-order Taylor form about the box's centre (the
//! gradient there enclosed at the point, the Hessian over the box), intersected with its
//! natural enclosure. A
//! box is *proved* when every margin's lower bound holds: `s_Q det Q ≥ m_Q`,
//! `s_M det M ≥ m_M`, every limb measure `≥ m_limb` and every elbow measure `≥ m_limb` (the
//! working mode's signs `s` and the margins, `Margins::hold`; a margin below the tool's
//! singular tolerance is raised to it). The working mode's signs then hold on the whole
//! workspace, as the determinants keep their signs away from zero. It is *broken* when a
//! measure's enclosure at its centre lies wholly below the margin: the centre is a certified
//! counter-example. Otherwise it is split in two along the direction whose slope times width
//! is the larger, down to [`CertifySettings::min_width`].
//!
//! **Bounds.** Each least measure is certified from below (the least lower bound over the
//! boxes) and the error index from above (the largest upper bound over the proved boxes,
//! `U`); boxes are split until each certified bound is within [`CertifySettings::tolerance`]
//! (relative) of the best value met at a box centre (which is a rigorous bound from the other
//! side), or the box budget is spent.

use crate::accuracy::error_model::DETERMINANT_SINGULAR_TOLERANCE;
use crate::certify::pose::{joint_margins, pose_measures, PoseConstants, PoseMeasures};
use crate::interval::{signed, Grad, Hess, Interval};
use crate::kinematics::ik::LIMB_SINGULAR_TOLERANCE;
use crate::model::field::Field;
use crate::model::mechanism::Mechanism;
use crate::model::modes::{Margins, Signs};
use rayon::prelude::*;

/// How far to refine.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CertifySettings {
    /// Relative gap at which a certified bound is close enough to the best value met (0.005:
    /// each certified bound within 0.5 % of a pose's value).
    pub tolerance: f64,
    /// The first boxes: `n_x × n_z` over the rectangle.
    pub initial: (usize, usize),
    /// Boxes at most (the refinement stops there; what is left undecided is said).
    pub max_boxes: usize,
    /// A box narrower than this (rad, both sides) is not split: undecided if not proved.
    pub min_width: f64,
}

impl Default for CertifySettings {
    fn default() -> Self {
        Self {
            tolerance: 0.005,
            initial: (12, 48),
            max_boxes: 600_000,
            min_width: 1e-7,
        }
    }
}

/// What is certified: the margin measures (certified from below) and the index (from above).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Measure {
    /// `s_Q det Q`, the working mode's sign times `det Q`.
    DetQ,
    /// `s_M det M`.
    DetM,
    /// The least limb measure `|w1 × w5|`.
    Limb,
    /// The least elbow measure `|sin θ3|`.
    Elbow,
    /// The least joint-range margin (`≥ 0`: every joint in its range; `+∞` when the design
    /// limits no joint): of each U joint `sin² max_bend − sin² bend`, of each middle joint
    /// `cos elbow_min − cos θ` and `cos θ − cos elbow_max` (dimensionless; each `≥ 0` exactly
    /// when the joint keeps that limit, as the kernel's joint slack decides it).
    Joint,
    /// The normalised error index `ΔEmax/(rp Δθ̄)`.
    Index,
}

impl Measure {
    /// The four margin measures, in order.
    pub const MARGINS: [Measure; 5] = [
        Measure::DetQ,
        Measure::DetM,
        Measure::Limb,
        Measure::Elbow,
        Measure::Joint,
    ];
}

/// One box of the rectangle and what is known on it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CertBox {
    /// `xi_x` range, rad.
    pub xi_x: [f64; 2],
    /// `xi_z` range, rad.
    pub xi_z: [f64; 2],
    /// Lower bounds of the margin measures over the box (order of [`Measure::MARGINS`]).
    pub lower: [f64; 5],
    /// Upper bound of the index over the box (`+∞` when not bounded).
    pub index_upper: f64,
    /// Upper bounds of the margin measures at the centre (a pose's value is below).
    pub centre_upper: [f64; 5],
    /// Lower bound of the index at the centre.
    pub centre_index_lower: f64,
    /// Which side to split: 0 along `xi_x`, 1 along `xi_z`, per measure (margins, then index).
    split: [u8; 6],
}

/// How a box ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BoxStatus {
    /// Every margin holds on the whole box.
    Proved,
    /// A margin fails at the box's centre (a certified counter-example).
    Broken,
    /// Neither, at the smallest width or the budget.
    Undecided,
}

/// A pose proved to break a margin.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct CounterExample {
    /// Which margin.
    pub measure: Measure,
    /// The tilt, rad.
    pub xi_x: f64,
    /// The direction of tilt, rad.
    pub xi_z: f64,
    /// The field's redundant angle there, rad.
    pub phi: f64,
    /// An upper bound of the measure there (below the margin).
    pub value_upper: f64,
    /// The margin.
    pub margin: f64,
}

/// A certified bound and the best value met, with where.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Bound {
    /// The certified bound over the workspace (from below for a margin measure, from above
    /// for the index); `None` where it is not certified (a box not proved).
    pub certified: Option<f64>,
    /// A rigorous bound from the other side: the value at the box centre where it is best.
    pub met: f64,
    /// That centre `(xi_x, xi_z)`, rad.
    pub at: [f64; 2],
}

/// The result of [`certify_workspace`].
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Certificate {
    /// The working mode's signs (those at the workspace's first box centre).
    pub signs: Signs,
    /// The margins certified (raised to the singular tolerances where below them).
    pub margins: Margins,
    /// Least `s_Q det Q`, `s_M det M`, limb and elbow measures (order of
    /// [`Measure::MARGINS`]).
    pub least: [Bound; 5],
    /// The largest index.
    pub index: Bound,
    /// The final boxes.
    pub boxes: Vec<CertBox>,
    /// Each final box's status.
    pub status: Vec<BoxStatus>,
    /// Boxes proved, broken, undecided.
    pub counts: [usize; 3],
    /// The counter-examples found (the worst per margin).
    pub counter_examples: Vec<CounterExample>,
    /// Boxes evaluated in all.
    pub evaluated: usize,
    /// Whether the refinement stopped at [`CertifySettings::max_boxes`].
    pub budget_spent: bool,
    /// Wall-clock seconds it took.
    pub seconds: f64,
}

impl Certificate {
    /// Whether every box is proved: the margins and working mode hold on the whole
    /// workspace, and `index.certified` bounds the index over it.
    pub fn certified(&self) -> bool {
        self.counts[1] == 0 && self.counts[2] == 0
    }
}

/// The enclosures of one box.
fn evaluate_box(
    k: &PoseConstants,
    field: &Field,
    signs: Signs,
    x: Interval,
    z: Interval,
) -> CertBox {
    let (cx, cz) = (x.mid(), z.mid());
    let (hx, hz) = (Hess::variable(0, x), Hess::variable(1, z));
    let sigma = field.torsion_real(hx, hz);
    let g: PoseMeasures<Hess> = pose_measures(k, hx, hz, sigma);
    let (px, pz) = (
        Grad::variable(0, Interval::point(cx)),
        Grad::variable(1, Interval::point(cz)),
    );
    let c: PoseMeasures<Grad> = pose_measures(k, px, pz, field.torsion_real(px, pz));
    // Natural ∩ mean-value ∩ second-order Taylor.
    let mv = |g: Hess, at: Grad| {
        let first = g.grad().mean_value(at.value, [cx, cz], [x, z]);
        let second = g.taylor(at, [cx, cz], [x, z]);
        first.intersect(second).unwrap_or(first)
    };
    let (sq, sm) = (signs.det_q > 0, signs.det_m > 0);
    let (q, m) = (signed(sq, g.det_q), signed(sm, g.det_m));
    let (qc, mc) = (signed(sq, c.det_q), signed(sm, c.det_m));
    // The side along which `g` changes most over the box (its slope times the width); where
    // its slopes are not bounded, that of the torsion (the field's spline, always bounded),
    // and where that ties, the longer side on the sphere of tool axes (a `xi_z` range is an
    // arc of `sin xi_x` times it, at least a thousandth so that boxes at the vertical split
    // along `xi_z` too).
    let change = |g: &Hess| [g.d[0].abs().hi * x.width(), g.d[1].abs().hi * z.width()];
    let by_field = {
        let s = change(&sigma);
        if s[0].is_finite() && s[1].is_finite() && s[0] != s[1] {
            u8::from(s[1] > s[0])
        } else {
            u8::from(z.width() * x.hi.sin().max(1e-3) > x.width())
        }
    };
    let smear = |g: &Hess| {
        let s = change(g);
        if s[0].is_finite() && s[1].is_finite() {
            u8::from(s[1] > s[0])
        } else {
            by_field
        }
    };
    // Least over the limbs of a squared measure, as a measure.
    let least = |sq: [Hess; 3], at: [Grad; 3]| {
        let mut lo = f64::INFINITY;
        let mut hi = f64::INFINITY;
        let mut worst = 0;
        for i in 0..3 {
            let e = mv(sq[i], at[i]);
            if e.lo < lo {
                lo = e.lo;
                worst = i;
            }
            hi = hi.min(at[i].value.hi);
        }
        (
            Interval::new(lo, lo.max(0.0)).sqrt().lo,
            Interval::new(hi.max(0.0), hi.max(0.0)).sqrt().hi,
            smear(&sq[worst]),
        )
    };
    let (limb_lo, limb_c, limb_split) = least(g.limb_sq, c.limb_sq);
    let (elbow_lo, elbow_c, elbow_split) = least(g.elbow_sq, c.elbow_sq);
    // The joint ranges: the least of the smooth margins of `pose::PoseMeasures` (module doc
    // of `Measure::Joint`), each's lower bound over the box and its value at the centre.
    let (joint_lo, joint_c, joint_split) = {
        let (over, n) = joint_margins(k, &g, Hess::constant);
        let (at, _) = joint_margins(k, &c, Grad::constant);
        let (mut lo, mut hi, mut split) = (f64::INFINITY, f64::INFINITY, 0);
        for (g, at) in over[..n].iter().zip(&at[..n]) {
            let e = mv(*g, *at);
            if e.lo < lo {
                lo = e.lo;
                split = smear(g);
            }
            hi = hi.min(at.value.hi);
        }
        (lo, hi, split)
    };
    let index = mv(g.index, c.index);
    CertBox {
        xi_x: [x.lo, x.hi],
        xi_z: [z.lo, z.hi],
        lower: [mv(q, qc).lo, mv(m, mc).lo, limb_lo, elbow_lo, joint_lo],
        index_upper: if index.hi.is_nan() {
            f64::INFINITY
        } else {
            index.hi
        },
        centre_upper: [qc.value.hi, mc.value.hi, limb_c, elbow_c, joint_c],
        centre_index_lower: if c.index.value.lo.is_finite() {
            c.index.value.lo
        } else {
            0.0
        },
        split: [
            smear(&q),
            smear(&m),
            limb_split,
            elbow_split,
            joint_split,
            smear(&g.index),
        ],
    }
}

fn halves(b: &CertBox, side: u8) -> [(Interval, Interval); 2] {
    let (x, z) = (
        Interval::new(b.xi_x[0], b.xi_x[1]),
        Interval::new(b.xi_z[0], b.xi_z[1]),
    );
    if side == 0 {
        let m = x.mid();
        [(Interval::new(x.lo, m), z), (Interval::new(m, x.hi), z)]
    } else {
        let m = z.mid();
        [(x, Interval::new(z.lo, m)), (x, Interval::new(m, z.hi))]
    }
}

/// Certify `field` on `mech` over `0 ≤ xi_x ≤ xi_x_max`, all `xi_z`, with `margins` in the
/// working mode `signs` (module doc; `None`: the signs of `det Q` and `det M` at the first
/// box's centre, since a field that keeps its margins keeps one working mode everywhere).
pub fn certify_workspace(
    mech: &Mechanism,
    field: &Field,
    xi_x_max: f64,
    margins: &Margins,
    signs: Option<Signs>,
    settings: &CertifySettings,
) -> Certificate {
    let started = std::time::Instant::now();
    let k = PoseConstants::new(mech);
    let margins = Margins {
        det_q: margins.det_q.max(DETERMINANT_SINGULAR_TOLERANCE),
        det_m: margins.det_m.max(DETERMINANT_SINGULAR_TOLERANCE),
        limb: margins.limb.max(LIMB_SINGULAR_TOLERANCE),
    };
    let thresholds = [
        margins.det_q,
        margins.det_m,
        margins.limb,
        margins.limb,
        0.0,
    ];
    let (nx, nz) = (settings.initial.0.max(1), settings.initial.1.max(1));
    let z_end = std::f64::consts::TAU.next_up();
    let at = |n: usize, i: usize, end: f64| {
        if i == n {
            end
        } else {
            end * i as f64 / n as f64
        }
    };
    let signs = signs.unwrap_or_else(|| {
        let (x0, z0) = (at(nx, 1, xi_x_max) * 0.5, at(nz, 1, z_end) * 0.5);
        let p = pose_measures(&k, x0, z0, field.torsion(x0, z0));
        let s = |v: f64| if v < 0.0 { -1 } else { 1 };
        Signs {
            det_q: s(p.det_q),
            det_m: s(p.det_m),
        }
    });
    let cells: Vec<(Interval, Interval)> = (0..nx)
        .flat_map(|i| {
            (0..nz).map(move |j| {
                (
                    Interval::new(at(nx, i, xi_x_max), at(nx, i + 1, xi_x_max)),
                    Interval::new(at(nz, j, z_end), at(nz, j + 1, z_end)),
                )
            })
        })
        .collect();
    let mut boxes: Vec<CertBox> = cells
        .par_iter()
        .map(|&(x, z)| evaluate_box(&k, field, signs, x, z))
        .collect();
    let mut evaluated = boxes.len();
    let proved = |b: &CertBox| (0..5).all(|q| b.lower[q] >= thresholds[q]);
    let mut budget_spent = false;
    loop {
        // The best values met (rigorous bounds from the other side) and the targets.
        let mut met = [f64::INFINITY; 5];
        let mut met_index: f64 = 0.0;
        for b in &boxes {
            for (m, c) in met.iter_mut().zip(b.centre_upper) {
                *m = m.min(c);
            }
            if proved(b) {
                met_index = met_index.max(b.centre_index_lower);
            }
        }
        let tol = settings.tolerance;
        let target: [f64; 5] = std::array::from_fn(|q| {
            if !met[q].is_finite() {
                // A measure the design does not have (no joint limited).
                return f64::NEG_INFINITY;
            }
            let close = met[q] - tol * met[q].abs();
            if met[q] < thresholds[q] {
                close
            } else {
                close.max(thresholds[q]).min(met[q])
            }
        });
        let index_target = met_index * (1.0 + tol);
        let wide = |b: &CertBox| {
            b.xi_x[1] - b.xi_x[0] > settings.min_width || b.xi_z[1] - b.xi_z[0] > settings.min_width
        };
        // Which side each box splits on, if it does: the first measure short of its target.
        let side = |b: &CertBox| -> Option<u8> {
            if !wide(b) {
                return None;
            }
            let broken = (0..5).any(|q| b.centre_upper[q] < thresholds[q]);
            for q in 0..5 {
                // A broken margin refines only towards its least value.
                if b.lower[q] < target[q] && !(broken && b.centre_upper[q] >= thresholds[q]) {
                    return Some(b.split[q]);
                }
            }
            (proved(b) && b.index_upper > index_target).then_some(b.split[5])
        };
        let splits: Vec<Option<u8>> = boxes.iter().map(side).collect();
        let n_split = splits.iter().filter(|s| s.is_some()).count();
        if n_split == 0 {
            break;
        }
        if boxes.len() + n_split > settings.max_boxes {
            budget_spent = true;
            break;
        }
        let children: Vec<(Interval, Interval)> = boxes
            .iter()
            .zip(&splits)
            .filter_map(|(b, s)| s.map(|s| halves(b, s)))
            .flatten()
            .collect();
        let mut next: Vec<CertBox> = boxes
            .iter()
            .zip(&splits)
            .filter(|(_, s)| s.is_none())
            .map(|(b, _)| *b)
            .collect();
        let fresh: Vec<CertBox> = children
            .par_iter()
            .map(|&(x, z)| evaluate_box(&k, field, signs, x, z))
            .collect();
        evaluated += fresh.len();
        next.extend(fresh);
        boxes = next;
    }
    let mut c = finish(
        &k,
        field,
        signs,
        margins,
        thresholds,
        boxes,
        evaluated,
        budget_spent,
    );
    c.seconds = started.elapsed().as_secs_f64();
    c
}

#[allow(clippy::too_many_arguments)]
fn finish(
    k: &PoseConstants,
    field: &Field,
    signs: Signs,
    margins: Margins,
    thresholds: [f64; 5],
    boxes: Vec<CertBox>,
    evaluated: usize,
    budget_spent: bool,
) -> Certificate {
    let centre = |b: &CertBox| {
        [
            Interval::new(b.xi_x[0], b.xi_x[1]).mid(),
            Interval::new(b.xi_z[0], b.xi_z[1]).mid(),
        ]
    };
    let status: Vec<BoxStatus> = boxes
        .iter()
        .map(|b| {
            if (0..5).all(|q| b.lower[q] >= thresholds[q]) {
                BoxStatus::Proved
            } else if (0..5).any(|q| b.centre_upper[q] < thresholds[q]) {
                BoxStatus::Broken
            } else {
                BoxStatus::Undecided
            }
        })
        .collect();
    let counts = [BoxStatus::Proved, BoxStatus::Broken, BoxStatus::Undecided]
        .map(|s| status.iter().filter(|t| **t == s).count());
    let all_proved = counts[0] == boxes.len();
    let least: [Bound; 5] = std::array::from_fn(|q| {
        let certified = boxes
            .iter()
            .map(|b| b.lower[q])
            .fold(f64::INFINITY, f64::min);
        let best = boxes
            .iter()
            .min_by(|a, b| a.centre_upper[q].total_cmp(&b.centre_upper[q]))
            .expect("at least one box");
        Bound {
            certified: (all_proved && certified.is_finite()).then_some(certified),
            met: best.centre_upper[q],
            at: centre(best),
        }
    });
    let index = {
        let upper = boxes.iter().map(|b| b.index_upper).fold(0.0, f64::max);
        let best = boxes
            .iter()
            .zip(&status)
            .filter(|(_, s)| **s == BoxStatus::Proved)
            .map(|(b, _)| b)
            .max_by(|a, b| a.centre_index_lower.total_cmp(&b.centre_index_lower));
        Bound {
            certified: (all_proved && upper.is_finite()).then_some(upper),
            met: best.map_or(0.0, |b| b.centre_index_lower),
            at: best.map_or([0.0; 2], centre),
        }
    };
    let mut counter_examples = Vec::new();
    for (q, measure) in Measure::MARGINS.into_iter().enumerate() {
        let worst = boxes
            .iter()
            .filter(|b| b.centre_upper[q] < thresholds[q])
            .min_by(|a, b| a.centre_upper[q].total_cmp(&b.centre_upper[q]));
        if let Some(b) = worst {
            // Re-proved at the pose as reported (three floats), so that it can be checked as
            // it reads.
            let [x, z] = centre(b);
            let phi = field.phi(x, z);
            let p = Interval::point;
            let v = pose_measures(k, p(x), p(z), p(z) + p(phi));
            let least = |sq: [Interval; 3]| {
                let hi = sq.iter().map(|v| v.hi).fold(f64::INFINITY, f64::min);
                Interval::new(hi.max(0.0), hi.max(0.0)).sqrt().hi
            };
            let upper = match measure {
                Measure::DetQ => signed(signs.det_q > 0, v.det_q).hi,
                Measure::DetM => signed(signs.det_m > 0, v.det_m).hi,
                Measure::Limb => least(v.limb_sq),
                Measure::Elbow => least(v.elbow_sq),
                Measure::Joint => {
                    let (m, n) = joint_margins(k, &v, |x| x);
                    m[..n].iter().map(|v| v.hi).fold(f64::INFINITY, f64::min)
                }
                Measure::Index => unreachable!("not a margin"),
            };
            if upper < thresholds[q] {
                counter_examples.push(CounterExample {
                    measure,
                    xi_x: x,
                    xi_z: z,
                    phi,
                    value_upper: upper,
                    margin: thresholds[q],
                });
            }
        }
    }
    Certificate {
        signs,
        margins,
        least,
        index,
        boxes,
        status,
        counts,
        counter_examples,
        evaluated,
        budget_spent,
        seconds: 0.0,
    }
}
