//! The prescribed workspace and its evaluation (CONVENTIONS §5, design-flow steps 3–5).
//!
//! The workspace is `0 ≤ xi_x ≤ xi_x_max`, `0 ≤ xi_z < 2π`, with the redundant angle given by a
//! [`Field`]. A design works in one **working mode**: its elbows, and the signs that `det Q` and
//! `det M` keep over the whole workspace. Margins are the smallest admissible `|det Q|`, `|det M|`
//! and limb measure `|w1 × w5|`.

use crate::accuracy::error_model::error_index;
use crate::eval::batch::ClassOut;
use crate::eval::kernel::{rows_of, KernelDesign};
use crate::kinematics::hardware::joint_slack;
use crate::kinematics::ik::{inverse_kinematics, Configuration, IkError};
use crate::kinematics::singularity::singularity_measures;
use crate::model::field::Field;
use crate::model::mechanism::Mechanism;
use crate::model::modes::{keeps_hardware, Margins, Signs};
use crate::model::pose::Pose;
use nalgebra::Matrix3;
use std::f64::consts::TAU;

/// What one pose gives on the scalar path of the workspace evaluation and the design search.
/// Its own shape, not [`crate::eval::report::PoseEvaluation`]: the search evaluates millions of
/// poses and needs the measures that decide admissibility (elbow measure, joint slack,
/// clearance), not the public record's names, reasons and allocated limb reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PointValue {
    /// Everything computed.
    Ok(PointData),
    /// Out of reach (limb number 1–3).
    Unreachable(usize),
    /// Limb singular (`w1 ∥ w5`) or `Jx` singular.
    Singular,
}

/// The numbers at one regular pose.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PointData {
    /// Normalised index `ΔEmax/(rp Δθ̄)`.
    pub index: f64,
    /// Each source's own normalised index.
    pub per_source: [f64; 4],
    /// `det Q`.
    pub det_q: f64,
    /// `det M`.
    pub det_m: f64,
    /// Smallest limb measure `|w1 × w5|`.
    pub min_limb: f64,
    /// Smallest elbow measure `|d2 × d3|` (see [`crate::kinematics::ik::LimbConfiguration::elbow_measure`]).
    pub min_elbow: f64,
    /// Least joint slack of the limbs ([`joint_slack`]; `+∞` when no joint is limited).
    #[serde(skip)]
    pub joint_slack: f64,
    /// Clearance shortfall of the bodies
    /// ([`crate::eval::batch::KernelOut::clearance_shortfall`]; `0` when kept or not checked).
    #[serde(skip)]
    pub clearance_shortfall: f64,
}

impl PointData {
    /// Whether the margins hold with the given signs, every joint is in its range and every two
    /// bodies keep their clearance. The limb margin applies to both the limb measure and the
    /// elbow measure.
    pub fn admissible(&self, margins: &Margins, signs: Signs) -> bool {
        margins.hold(
            self.det_q,
            self.det_m,
            self.min_limb,
            self.min_elbow,
            Some(signs),
        ) && keeps_hardware(self.joint_slack, self.clearance_shortfall)
    }
}

fn min_elbow(cfg: &Configuration) -> f64 {
    cfg.limbs
        .iter()
        .map(|l| l.elbow_measure())
        .fold(f64::INFINITY, f64::min)
}

/// Evaluate the index and the singularity measures at rotation `r`.
pub fn evaluate_rotation(mech: &Mechanism, r: &Matrix3<f64>) -> PointValue {
    let cfg = match inverse_kinematics(mech, r) {
        Ok(c) => c,
        Err(IkError::Unreachable { limb_number, .. }) => {
            return PointValue::Unreachable(limb_number)
        }
        Err(_) => return PointValue::Singular,
    };
    let s = singularity_measures(&cfg);
    match error_index(mech, &cfg) {
        Ok(idx) => PointValue::Ok(PointData {
            index: idx.total,
            per_source: idx.per_source,
            det_q: s.det_q,
            det_m: s.det_m,
            min_limb: s.min_limb_measure(),
            min_elbow: min_elbow(&cfg),
            joint_slack: joint_slack(&mech.joint_limits(), &cfg),
            clearance_shortfall: match mech.bodies() {
                None => 0.0,
                Some(_) => KernelDesign::new(mech).clearance_shortfall(&rows_of(r)),
            },
        }),
        Err(_) => PointValue::Singular,
    }
}

/// The numbers at one rotation for every elbow class (its own shape: the search of a working
/// mode compares the four classes at once, which no one-pose record holds) of [`crate::model::modes::ELBOW_CLASSES`] at once: the
/// elbow-independent axes, determinants and limb measures are computed once, the middle joints
/// and the index once per class. The mechanism's own elbows are ignored.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClassValues {
    /// `det Q`.
    pub det_q: f64,
    /// `det M`.
    pub det_m: f64,
    /// Smallest limb measure.
    pub min_limb: f64,
    /// Smallest elbow measure (the same for every elbow class: mirrored J3).
    pub min_elbow: f64,
    /// Normalised index per elbow class.
    pub index: [f64; 4],
    /// Least joint slack of the limbs per elbow class (`+∞` when no joint is limited).
    pub joint_slack: [f64; 4],
    /// Clearance shortfall per elbow class ([`crate::eval::batch::KernelOut::clearance_shortfall`];
    /// `0` when the design keeps no clearance).
    pub clearance_shortfall: [f64; 4],
}

impl ClassValues {
    /// Whether the margins hold with the given signs (limb margin on both limb and elbow
    /// measures, as [`PointData::admissible`]), whatever the elbow class.
    pub fn admissible(&self, margins: &Margins, signs: Signs) -> bool {
        margins.hold(
            self.det_q,
            self.det_m,
            self.min_limb,
            self.min_elbow,
            Some(signs),
        )
    }

    /// Whether elbow class `class` keeps every joint in its range and every two bodies not
    /// joined by a joint at least `min_clearance` apart.
    pub fn keeps_limits(&self, class: usize) -> bool {
        keeps_hardware(self.joint_slack[class], self.clearance_shortfall[class])
    }
}

/// [`ClassValues`] at rotation `r`; `None` where a limb is singular or out of reach, or `Jx` is
/// singular (the same outcomes as [`evaluate_rotation`] for every elbow class), and, when
/// `margins` is given, also where they fail whatever the signs or no elbow class keeps its
/// joints in range and its bodies clear.
pub fn evaluate_rotation_classes(
    mech: &Mechanism,
    r: &Matrix3<f64>,
    margins: Option<&Margins>,
) -> Option<ClassValues> {
    let c = KernelDesign::new(mech).evaluate_classes(&rows_of(r))?;
    ClassValues::from_kernel(&c, margins)
}

impl ClassValues {
    /// From the kernel's class evaluation ([`KernelDesign::evaluate_classes`]); `None` where
    /// `margins` (when given) fail whatever the signs, or no class keeps its joints in range and
    /// its bodies clear.
    pub fn from_kernel(c: &ClassOut, margins: Option<&Margins>) -> Option<ClassValues> {
        let o = &c.out;
        if let Some(m) = margins {
            let any_signs = m.hold(o.det_q, o.det_m, o.min_limb, o.min_elbow, None);
            if !any_signs
                || (0..4).all(|k| !keeps_hardware(c.joint_slack[k], c.clearance_shortfall[k]))
            {
                return None;
            }
        }
        Some(ClassValues {
            det_q: o.det_q,
            det_m: o.det_m,
            min_limb: o.min_limb,
            min_elbow: o.min_elbow,
            index: c.index,
            joint_slack: c.joint_slack,
            clearance_shortfall: c.clearance_shortfall,
        })
    }
}

/// Evaluate at a Z-X-Z pose.
pub fn evaluate_pose(mech: &Mechanism, pose: &Pose) -> PointValue {
    evaluate_rotation(mech, &pose.rotation())
}

/// Grid resolution over the workspace.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Resolution {
    /// Samples in `xi_x`, both ends included (≥ 2).
    pub n_x: usize,
    /// Samples in `xi_z` over `[0, 2π)` (≥ 3).
    pub n_z: usize,
}

impl Resolution {
    /// The next grid of [`evaluate_workspace`]'s refinement: every interval halved (the
    /// samples of `self` among its own).
    pub fn doubled(&self) -> Resolution {
        Resolution {
            n_x: 2 * self.n_x - 1,
            n_z: 2 * self.n_z,
        }
    }

    /// The `xi_x` of sample `i`.
    pub fn xi_x(&self, xi_x_max: f64, i: usize) -> f64 {
        xi_x_max * i as f64 / (self.n_x - 1).max(1) as f64
    }
    /// The `xi_z` of sample `j`.
    pub fn xi_z(&self, j: usize) -> f64 {
        TAU * j as f64 / self.n_z as f64
    }

    /// The poses `(xi_z, xi_x, field.phi(xi_x, xi_z))` of the grid over `[0, xi_x_max] × [0, 2π)`,
    /// row-major in (`xi_x`, `xi_z`): the one home of the grid order that `uru3 eval --grid`,
    /// the workspace evaluation and the viewer's heat map share.
    pub fn field_poses<'a>(
        &self,
        field: &'a Field,
        xi_x_max: f64,
    ) -> impl Iterator<Item = Pose> + 'a {
        self.tilts(xi_x_max).map(move |(x, z)| field.pose(x, z))
    }

    /// The tilts `(xi_x, xi_z)` (rad) of the grid, in [`Self::field_poses`]' order.
    pub fn tilts(&self, xi_x_max: f64) -> impl Iterator<Item = (f64, f64)> {
        let res = *self;
        (0..res.n_x).flat_map(move |i| {
            let x = res.xi_x(xi_x_max, i);
            (0..res.n_z).map(move |j| (x, res.xi_z(j)))
        })
    }
}

/// One workspace sample under a field.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Sample {
    /// Inclination, rad.
    pub xi_x: f64,
    /// Direction of tilt, rad.
    pub xi_z: f64,
    /// Redundant angle from the field, rad.
    pub phi: f64,
    /// What the pose gives.
    #[serde(skip)]
    pub value: PointValue,
}

/// Where and how large the worst index is, after refinement.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Extremum {
    /// The value.
    pub value: f64,
    /// At `xi_x`, rad.
    pub xi_x: f64,
    /// At `xi_z`, rad.
    pub xi_z: f64,
}

impl WorkspaceEvaluation {
    /// The finest grid evaluated: `resolution` doubled `refinement_levels` times.
    pub fn finest_resolution(&self) -> Resolution {
        (0..self.refinement_levels).fold(self.resolution, |r, _| r.doubled())
    }
}

/// The result of evaluating a design and field over the workspace.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct WorkspaceEvaluation {
    /// The grid the samples are on (the first: the refinement doubled it
    /// `refinement_levels` times, [`Self::finest_resolution`]).
    pub resolution: Resolution,
    /// Inclination limit, rad.
    pub xi_x_max: f64,
    /// Max(ΔEmax)/(rp Δθ̄) after refinement; `None` if some pose is unreachable or singular.
    pub max_error_index: Option<Extremum>,
    /// The largest value on the grid alone.
    pub grid_max_error_index: Option<f64>,
    /// Relative change of the maximum between the last two refinement levels.
    pub refinement_change: Option<f64>,
    /// Refinement levels used (grid doublings after the first).
    pub refinement_levels: usize,
    /// Least `|det Q|` over the regular samples, refined.
    pub min_abs_det_q: Option<Extremum>,
    /// Least `|det M|` over the regular samples, refined.
    pub min_abs_det_m: Option<Extremum>,
    /// Least limb measure over the regular samples.
    pub min_limb_measure: Option<f64>,
    /// Least elbow measure over the regular samples.
    pub min_elbow_measure: Option<f64>,
    /// Least joint slack ([`joint_slack`], dimensionless; `≥ 0`: every joint in its range)
    /// over the regular samples of every grid evaluated, refined; `None` when the design
    /// limits no joint or no sample is regular.
    pub min_joint_slack: Option<Extremum>,
    /// Samples out of reach.
    pub unreachable: usize,
    /// Singular samples.
    pub singular: usize,
    /// Whether `det Q` takes both signs over the samples.
    pub det_q_changes_sign: bool,
    /// Whether `det M` takes both signs over the samples.
    pub det_m_changes_sign: bool,
    /// Whether the margins hold everywhere with one sign of each determinant, and every joint
    /// keeps its range.
    pub margins_met: bool,
    /// The grid samples, row-major in (`xi_x`, `xi_z`), for plots.
    #[serde(skip)]
    pub samples: Vec<Sample>,
}

fn sample_grid(mech: &Mechanism, field: &Field, xi_x_max: f64, res: Resolution) -> Vec<Sample> {
    res.field_poses(field, xi_x_max)
        .map(|pose| Sample {
            xi_x: pose.xi_x,
            xi_z: pose.xi_z,
            phi: pose.phi,
            value: evaluate_pose(mech, &pose),
        })
        .collect()
}

/// Local refinement: a shrinking compass (pattern) search in `(xi_x, xi_z)`
/// for the largest `f`, `xi_x` kept in `[0, xi_x_max]`. `f` returns `None` where undefined.
/// Converges to a local optimum to about 1e-7 rad in position; used only to polish grid optima.
/// Hand-written because it is twenty lines and must respect the workspace's periodic `xi_z` and
/// bounded `xi_x`, which the general-purpose Nelder–Mead of the optimiser crates does not.
fn compass_max(
    f: &dyn Fn(f64, f64) -> Option<f64>,
    start: (f64, f64, f64),
    step: (f64, f64),
    xi_x_max: f64,
) -> (f64, f64, f64) {
    let (mut x, mut z, mut best) = start;
    let (mut hx, mut hz) = step;
    while hx > 1e-7 || hz > 1e-7 {
        let mut moved = false;
        for (dx, dz) in [
            (hx, 0.0),
            (-hx, 0.0),
            (0.0, hz),
            (0.0, -hz),
            (hx, hz),
            (-hx, -hz),
            (hx, -hz),
            (-hx, hz),
        ] {
            let nx = (x + dx).clamp(0.0, xi_x_max);
            let nz = (z + dz).rem_euclid(TAU);
            if let Some(v) = f(nx, nz) {
                if v > best {
                    best = v;
                    x = nx;
                    z = nz;
                    moved = true;
                    break;
                }
            }
        }
        if !moved {
            hx *= 0.5;
            hz *= 0.5;
        }
    }
    (x, z, best)
}

/// Refine the best `count` grid values of `key` (larger is worse) by local search.
fn refine_top(
    samples: &[Sample],
    key: &dyn Fn(&PointData) -> f64,
    f: &dyn Fn(f64, f64) -> Option<f64>,
    res: Resolution,
    xi_x_max: f64,
    count: usize,
) -> Option<Extremum> {
    let mut cand: Vec<(f64, f64, f64)> = samples
        .iter()
        .filter_map(|s| match s.value {
            PointValue::Ok(d) => Some((s.xi_x, s.xi_z, key(&d))),
            _ => None,
        })
        .collect();
    if cand.is_empty() {
        return None;
    }
    cand.sort_by(|a, b| b.2.total_cmp(&a.2));
    let step = (
        xi_x_max / (res.n_x - 1).max(1) as f64 * 0.5,
        TAU / res.n_z as f64 * 0.5,
    );
    cand.iter()
        .take(count)
        .map(|&c| compass_max(f, c, step, xi_x_max))
        .map(|(x, z, v)| Extremum {
            value: v,
            xi_x: x,
            xi_z: z,
        })
        .max_by(|a, b| a.value.total_cmp(&b.value))
}

/// Evaluate a design and field over the workspace: Max(ΔEmax) and where, the least
/// determinants and limb measure, reachability and sign changes.
///
/// The maximum is not a grid artefact: the worst grid cells are refined by local search, then
/// the grid is doubled and refined again until the refined maximum changes by less than
/// `stable_to` (relative; 0.005 is 0.5 %, well below the differences between designs) or `max_levels` doublings are done. The
/// samples returned are those of the first grid.
pub fn evaluate_workspace(
    mech: &Mechanism,
    field: &Field,
    xi_x_max: f64,
    res: Resolution,
    margins: &Margins,
    stable_to: f64,
    max_levels: usize,
) -> WorkspaceEvaluation {
    let samples = sample_grid(mech, field, xi_x_max, res);
    let mut unreachable = 0;
    let mut singular = 0;
    let mut grid_max: Option<f64> = None;
    let (mut q_pos, mut q_neg, mut m_pos, mut m_neg) = (false, false, false, false);
    let mut min_limb: Option<f64> = None;
    let mut min_elb: Option<f64> = None;
    for s in &samples {
        match s.value {
            PointValue::Ok(d) => {
                grid_max = Some(grid_max.map_or(d.index, |g: f64| g.max(d.index)));
                q_pos |= d.det_q > 0.0;
                q_neg |= d.det_q < 0.0;
                m_pos |= d.det_m > 0.0;
                m_neg |= d.det_m < 0.0;
                min_limb = Some(min_limb.map_or(d.min_limb, |g: f64| g.min(d.min_limb)));
                min_elb = Some(min_elb.map_or(d.min_elbow, |g: f64| g.min(d.min_elbow)));
            }
            PointValue::Unreachable(_) => unreachable += 1,
            PointValue::Singular => singular += 1,
        }
    }
    let all_ok = unreachable == 0 && singular == 0;
    let at = |x: f64, z: f64| match evaluate_pose(mech, &field.pose(x, z)) {
        PointValue::Ok(d) => Some(d),
        _ => None,
    };
    let index_at = |x: f64, z: f64| at(x, z).map(|d| d.index);
    let neg_abs_q = |x: f64, z: f64| at(x, z).map(|d| -d.det_q.abs());
    let neg_abs_m = |x: f64, z: f64| at(x, z).map(|d| -d.det_m.abs());
    let neg_slack = |x: f64, z: f64| at(x, z).map(|d| -d.joint_slack);
    // A refined maximum of `−v` as the least `v`.
    let flip = |e: Option<Extremum>| {
        e.map(|e| Extremum {
            value: -e.value,
            ..e
        })
    };
    let limited = mech.limits_joints();
    // The least joint slack of every grid evaluated, refined from each grid's worst samples.
    let mut least_slack: Option<Extremum> = None;
    let mut slack_of = |grid: &[Sample], r: Resolution| {
        if limited {
            let e = flip(refine_top(
                grid,
                &|d| -d.joint_slack,
                &neg_slack,
                r,
                xi_x_max,
                4,
            ));
            if let Some(e) = e.filter(|e| least_slack.is_none_or(|l| e.value < l.value)) {
                least_slack = Some(e);
            }
        }
    };
    slack_of(&samples, res);

    let mut max_error_index = None;
    let mut refinement_change = None;
    let mut levels = 0;
    if all_ok {
        let mut current = refine_top(&samples, &|d| d.index, &index_at, res, xi_x_max, 6);
        let mut r = res;
        while levels < max_levels {
            r = r.doubled();
            let finer = sample_grid(mech, field, xi_x_max, r);
            slack_of(&finer, r);
            let next = refine_top(&finer, &|d| d.index, &index_at, r, xi_x_max, 6);
            levels += 1;
            let (Some(a), Some(b)) = (current, next) else {
                break;
            };
            let change = (b.value - a.value).abs() / b.value.abs().max(1e-300);
            refinement_change = Some(change);
            current = Some(if b.value >= a.value { b } else { a });
            if finer.iter().any(|s| !matches!(s.value, PointValue::Ok(_))) {
                break;
            }
            if change < stable_to {
                break;
            }
        }
        max_error_index = current;
    }
    let min_abs_det_q = flip(refine_top(
        &samples,
        &|d| -d.det_q.abs(),
        &neg_abs_q,
        res,
        xi_x_max,
        4,
    ));
    let min_abs_det_m = flip(refine_top(
        &samples,
        &|d| -d.det_m.abs(),
        &neg_abs_m,
        res,
        xi_x_max,
        4,
    ));
    let det_q_changes_sign = q_pos && q_neg;
    let det_m_changes_sign = m_pos && m_neg;
    let margins_met = all_ok
        && !det_q_changes_sign
        && !det_m_changes_sign
        && min_abs_det_q.is_some_and(|e| e.value >= margins.det_q)
        && min_abs_det_m.is_some_and(|e| e.value >= margins.det_m)
        && min_limb.is_some_and(|v| v >= margins.limb)
        && min_elb.is_some_and(|v| v >= margins.limb)
        && least_slack.is_none_or(|e| e.value >= 0.0);
    WorkspaceEvaluation {
        resolution: res,
        xi_x_max,
        max_error_index,
        grid_max_error_index: grid_max,
        refinement_change,
        refinement_levels: levels,
        min_abs_det_q,
        min_abs_det_m,
        min_limb_measure: min_limb,
        min_elbow_measure: min_elb,
        min_joint_slack: least_slack,
        unreachable,
        singular,
        det_q_changes_sign,
        det_m_changes_sign,
        margins_met,
        samples,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::field::Field;
    use crate::model::mechanism::Elbow;
    use crate::model::modes::ELBOW_CLASSES;
    use crate::test_support::reference_mechanism;
    use proptest::prelude::*;

    #[test]
    fn refined_max_matches_a_fine_brute_force() {
        // A constant-torsion field on the reference design: the refined maximum must equal the
        // maximum of a 4× finer grid to within its resolution, and never fall below the coarse
        // grid's.
        let m = reference_mechanism([Elbow::Plus; 3]);
        let field = Field::constant_torsion(1.0, 2, Field::uniform_knots(0.6, 3)).unwrap();
        let res = Resolution { n_x: 7, n_z: 24 };
        let ev = evaluate_workspace(&m, &field, 0.6, res, &Margins::default(), 0.005, 3);
        let refined = ev.max_error_index.unwrap();
        assert!(refined.value >= ev.grid_max_error_index.unwrap());
        let fine = Resolution { n_x: 121, n_z: 720 };
        let brute = (0..fine.n_x)
            .flat_map(|i| (0..fine.n_z).map(move |j| (i, j)))
            .filter_map(|(i, j)| {
                match evaluate_pose(&m, &field.pose(fine.xi_x(0.6, i), fine.xi_z(j))) {
                    PointValue::Ok(d) => Some(d.index),
                    _ => None,
                }
            })
            .fold(0.0, f64::max);
        assert!(
            refined.value >= brute - 1e-9,
            "refined {} < brute {}",
            refined.value,
            brute
        );
        assert!(
            (refined.value - brute) / brute < 1e-3,
            "refined {} vs brute {}",
            refined.value,
            brute
        );
        assert!(ev.refinement_change.unwrap() < 0.005);
    }

    proptest::proptest! {
        #![proptest_config(crate::test_support::proptest_config(256))]
        /// The all-classes kernel equals the scalar path for each elbow class.
        #[test]
        fn class_kernel_equals_scalar_path((m, pose) in crate::test_support::arb_case()) {
            let r = pose.rotation();
            let k = evaluate_rotation_classes(&m, &r, None);
            for (c, elbows) in ELBOW_CLASSES.iter().enumerate() {
                let scalar = evaluate_rotation(&m.with_elbows(*elbows), &r);
                match (k, scalar) {
                    (Some(kv), PointValue::Ok(d)) => {
                        proptest::prop_assert!((kv.index[c] - d.index).abs() <= 1e-11 * d.index);
                        proptest::prop_assert!((kv.det_q - d.det_q).abs() < 1e-13);
                        proptest::prop_assert!((kv.det_m - d.det_m).abs() < 1e-13);
                        proptest::prop_assert!((kv.min_elbow - d.min_elbow).abs() < 1e-12);
                    }
                    (None, PointValue::Ok(_)) => proptest::prop_assert!(false, "kernel failed where the scalar path did not"),
                    (Some(_), _) => proptest::prop_assert!(false, "kernel succeeded where the scalar path failed"),
                    (None, _) => {}
                }
            }
        }
    }

    #[test]
    fn home_crossing_field_is_singular() {
        // Torsion 0 at the vertical is the constraint singularity: the evaluation says so.
        let m = reference_mechanism([Elbow::Plus; 3]);
        let field = Field::constant_torsion(0.0, 1, Field::uniform_knots(0.5, 2)).unwrap();
        let ev = evaluate_workspace(
            &m,
            &field,
            0.5,
            Resolution { n_x: 5, n_z: 12 },
            &Margins::default(),
            0.005,
            1,
        );
        assert!(ev.singular > 0);
        assert!(ev.max_error_index.is_none());
        assert!(!ev.margins_met);
    }

    /// Random bodies that overlap often: links up to 0.5 rp thick, housings up to 0.6 rp, base
    /// and platform up to 10 rp thick with rims up to 3 rp (units of `rp`), each in half of the
    /// cases only up to a tenth of that or less; the clearance 0 in half of the cases.
    fn arb_overlapping_bodies() -> impl Strategy<Value = crate::model::hardware::Hardware> {
        (
            prop_oneof![0.0f64..0.03, 0.0f64..0.5],
            prop_oneof![0.0f64..0.05, 0.0f64..0.6],
            prop_oneof![0.0f64..0.3, 0.0f64..10.0],
            prop_oneof![0.0f64..0.3, 0.0f64..10.0],
            prop_oneof![0.0f64..0.3, 0.0f64..3.0],
            prop_oneof![Just(0.0), 0.0f64..0.1],
        )
            .prop_map(crate::test_support::sized_hardware)
    }

    /// Bodies that overlap are inadmissible at every clearance `≥ 0`, in the kernel's lanes
    /// (its shortfall, the design's elbows), the analysis ([`check_hardware`]) and the
    /// admissibility of a pose ([`crate::eval::workspace::evaluate_rotation`]), and bodies
    /// farther apart than the clearance are admitted by all three; the brute-force route
    /// ([`crate::test_support::brute_force_least_separation`], neither parry nor the lanes)
    /// decides which, wherever it is more than 1e-9·rp from either boundary. Over 300 random
    /// designs, poses and bodies, and the cases of each kind are counted so that the test
    /// cannot pass on cases that never overlap.
    ///
    /// [`check_hardware`]: crate::kinematics::hardware::check_hardware
    #[test]
    fn overlapping_bodies_are_inadmissible_at_every_clearance() {
        use crate::kinematics::hardware::check_hardware;
        use crate::kinematics::ik::inverse_kinematics_at;
        use crate::model::modes::{Margins, Signs};
        use proptest::test_runner::TestRunner;
        use std::cell::Cell;
        let counts = [Cell::new(0usize), Cell::new(0), Cell::new(0), Cell::new(0)];
        let mut runner = TestRunner::new(crate::test_support::proptest_config(300));
        let cases = (
            crate::test_support::arb_regular_case(),
            arb_overlapping_bodies(),
        );
        runner
            .run(&cases, |((m, pose), hw)| {
                let rp = m.rp();
                let hw = crate::test_support::hardware_in_units_of(&hw, rp);
                let m = m.with_bodies(hw.bodies());
                let c = hw.min_clearance.unwrap();
                let cfg = inverse_kinematics_at(&m, &pose).unwrap();
                let brute = crate::test_support::brute_force_least_separation(&m, &hw, &cfg);
                let tol = 1e-9 * rp;
                let (overlap, clear) = (brute < -tol, brute > c + tol);
                if !overlap && !clear {
                    counts[3].set(counts[3].get() + 1);
                    return Ok(());
                }
                let k = crate::eval::kernel::KernelDesign::new(&m)
                    .evaluate(pose.xi_z, pose.xi_x, pose.phi, false);
                prop_assert_eq!(k.code, crate::eval::batch::Code::Ok);
                let check = check_hardware(&m, &hw, &cfg);
                let PointValue::Ok(point) = evaluate_rotation(&m, &pose.rotation()) else {
                    return Err(TestCaseError::fail("the pose is regular"));
                };
                // Any signs and no margins: only the hardware decides.
                let signs = Signs {
                    det_q: point.det_q.signum() as i8,
                    det_m: point.det_m.signum() as i8,
                };
                let none = Margins {
                    det_q: 0.0,
                    det_m: 0.0,
                    limb: 0.0,
                };
                let admitted = point.admissible(&none, signs);
                if overlap {
                    counts[usize::from(c > 0.0)].set(counts[usize::from(c > 0.0)].get() + 1);
                    let want = c.max(crate::model::mechanism::INTERSECTION_SHORTFALL * rp);
                    prop_assert_eq!(k.clearance_shortfall, want, "separation {}", brute);
                    prop_assert!(
                        !check.holds() && !admitted,
                        "separation {} {:?}",
                        brute,
                        check
                    );
                } else {
                    counts[2].set(counts[2].get() + 1);
                    prop_assert_eq!(k.clearance_shortfall, 0.0, "separation {}", brute);
                    prop_assert!(
                        check.holds() && admitted,
                        "separation {} {:?}",
                        brute,
                        check
                    );
                }
                Ok(())
            })
            .unwrap();
        let [at_zero, at_positive, clear, near] = [0, 1, 2, 3].map(|i| counts[i].get());
        eprintln!(
            "overlapping at clearance 0: {at_zero}, at a positive clearance: {at_positive}, clear: {clear}, within 1e-9 rp of a boundary: {near}"
        );
        assert!(
            at_zero >= 30 && at_positive >= 30 && clear >= 30,
            "{counts:?}"
        );
    }
}
