//! A design with its field over the workspace against the hardware: the largest
//! U-joint bends, the elbow angles' range and the least clearance over the grid of
//! [`crate::eval::workspace::Resolution`], each with the pose where it occurs, and how many
//! poses break each limit. Poses that do not assemble are counted, not checked. Angles in
//! radians, lengths in the design's unit (definitions: [`crate::model::hardware`]).

use crate::eval::workspace::Resolution;
use crate::kinematics::hardware::{
    check_hardware, least_clearance, Clearance, HardwareCheck, Violation,
};
use crate::kinematics::ik::inverse_kinematics_at;
use crate::model::field::Field;
use crate::model::hardware::Hardware;
use crate::model::mechanism::Mechanism;
use crate::model::pose::Pose;
use rayon::prelude::*;

/// A value over the workspace and the pose where it occurs.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct AtPose {
    /// The value.
    pub value: f64,
    /// Where (rad).
    pub pose: Pose,
}

/// The hardware over a workspace grid.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct HardwareSummary {
    /// Poses of the grid.
    pub poses: usize,
    /// Poses that assemble (reachable, not limb-singular), the ones checked.
    pub checked: usize,
    /// Largest bend of any U joint (base or platform), over all limbs.
    pub max_bend: Option<AtPose>,
    /// Least elbow angle.
    pub min_elbow: Option<AtPose>,
    /// Largest elbow angle.
    pub max_elbow: Option<AtPose>,
    /// Least clearance (when `min_clearance` is given), with its bodies, at its pose.
    pub least_clearance: Option<(Clearance, Pose)>,
    /// Poses that break a bend limit, an elbow limit, the clearance.
    pub broken: [usize; 3],
}

impl HardwareSummary {
    /// Whether every checked pose keeps every given limit.
    pub fn holds(&self) -> bool {
        self.broken == [0; 3]
    }
}

/// `b` where it is strictly larger (`larger`) or smaller than `a`, else `a` (the earlier
/// pose among equal values).
fn better(a: Option<AtPose>, b: Option<AtPose>, larger: bool) -> Option<AtPose> {
    match (a, b) {
        (Some(x), Some(y)) if (y.value > x.value && larger) || (y.value < x.value && !larger) => {
            Some(y)
        }
        (Some(x), _) => Some(x),
        (None, y) => y,
    }
}

impl HardwareSummary {
    fn of_pose(pose: Pose, c: &HardwareCheck) -> Self {
        let at = |value| Some(AtPose { value, pose });
        let bend = c
            .angles
            .iter()
            .flat_map(|a| [a.u1_bend, a.u2_bend])
            .fold(0.0, f64::max);
        let elbows = c.angles.iter().map(|a| a.elbow);
        let lo = elbows.clone().fold(f64::INFINITY, f64::min);
        let hi = elbows.fold(0.0, f64::max);
        // This pose breaks a bend, an elbow, the clearance (each counted once).
        let mut broken = [0; 3];
        for v in &c.violations {
            let kind = match v {
                Violation::Bend { .. } => 0,
                Violation::Elbow { .. } => 1,
                Violation::Clearance { .. } => 2,
            };
            broken[kind] = 1;
        }
        HardwareSummary {
            poses: 1,
            checked: 1,
            max_bend: at(bend),
            min_elbow: at(lo),
            max_elbow: at(hi),
            least_clearance: c.clearance.map(|c| (c, pose)),
            broken,
        }
    }

    fn empty(poses: usize) -> Self {
        HardwareSummary {
            poses,
            checked: 0,
            max_bend: None,
            min_elbow: None,
            max_elbow: None,
            least_clearance: None,
            broken: [0; 3],
        }
    }

    /// The two summaries together (the earlier one's place among equal values).
    fn merge(self, o: Self) -> Self {
        let clearance = match (self.least_clearance, o.least_clearance) {
            (Some(a), Some(b)) => Some(if b.0.distance < a.0.distance { b } else { a }),
            (a, None) => a,
            (None, b) => b,
        };
        HardwareSummary {
            poses: self.poses + o.poses,
            checked: self.checked + o.checked,
            max_bend: better(self.max_bend, o.max_bend, true),
            min_elbow: better(self.min_elbow, o.min_elbow, false),
            max_elbow: better(self.max_elbow, o.max_elbow, true),
            least_clearance: clearance,
            broken: [0, 1, 2].map(|k| self.broken[k] + o.broken[k]),
        }
    }
}

/// `hw` over the poses `(xi_z, xi_x, phi(xi_x, xi_z))` of the grid `res` on
/// `0 ≤ xi_x ≤ xi_x_max`, in parallel on the current rayon pool; deterministic (the grid's
/// order decides among equal values).
pub fn hardware_over_workspace(
    mech: &Mechanism,
    hw: &Hardware,
    field: &Field,
    xi_x_max: f64,
    res: Resolution,
) -> HardwareSummary {
    let rows: Vec<HardwareSummary> = (0..res.n_x)
        .into_par_iter()
        .map(|i| {
            let x = res.xi_x(xi_x_max, i);
            (0..res.n_z).fold(HardwareSummary::empty(0), |acc, j| {
                let z = res.xi_z(j);
                let pose = Pose::new(z, x, field.phi(x, z));
                let one = match inverse_kinematics_at(mech, &pose) {
                    Ok(cfg) => HardwareSummary::of_pose(pose, &check_hardware(mech, hw, &cfg)),
                    Err(_) => HardwareSummary::empty(1),
                };
                acc.merge(one)
            })
        })
        .collect();
    rows.into_iter()
        .fold(HardwareSummary::empty(0), HardwareSummary::merge)
}

/// The least clearance ([`least_clearance`]) at every pose of the grid `res` under `field`,
/// row-major in (`xi_x`, `xi_z`) as [`Resolution::field_poses`]; `None` where the pose does not
/// assemble. In parallel on the current rayon pool. For the report's map.
pub fn clearance_grid(
    mech: &Mechanism,
    hw: &Hardware,
    field: &Field,
    xi_x_max: f64,
    res: Resolution,
) -> Vec<Option<Clearance>> {
    let poses: Vec<Pose> = res.field_poses(field, xi_x_max).collect();
    poses
        .par_iter()
        .map(|pose| {
            inverse_kinematics_at(mech, pose)
                .ok()
                .map(|cfg| least_clearance(mech, hw, &cfg))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::mechanism::Elbow;
    use crate::test_support::reference_mechanism;

    /// The summary equals a direct loop over the same grid.
    #[test]
    fn summary_equals_a_direct_loop() {
        let m = reference_mechanism([Elbow::Plus; 3]);
        let field = Field::constant_torsion(1.2, 0, vec![0.0, 1.0]).unwrap();
        let hw = Hardware {
            u_joint_max_bend: Some(0.3),
            elbow_min: Some(1.0),
            link_radius: Some(0.1),
            min_clearance: Some(0.25),
            ..Hardware::default()
        };
        let res = Resolution { n_x: 5, n_z: 12 };
        let s = hardware_over_workspace(&m, &hw, &field, 1.0, res);
        let (mut bend, mut clear, mut broken, mut checked) = (0.0f64, f64::INFINITY, [0; 3], 0);
        for i in 0..res.n_x {
            for j in 0..res.n_z {
                let (x, z) = (res.xi_x(1.0, i), res.xi_z(j));
                let pose = Pose::new(z, x, field.phi(x, z));
                let Ok(cfg) = inverse_kinematics_at(&m, &pose) else {
                    continue;
                };
                checked += 1;
                let c = check_hardware(&m, &hw, &cfg);
                for a in c.angles {
                    bend = bend.max(a.u1_bend).max(a.u2_bend);
                }
                clear = clear.min(c.clearance.unwrap().distance);
                for v in &c.violations {
                    let k = match v {
                        Violation::Bend { .. } => 0,
                        Violation::Elbow { .. } => 1,
                        Violation::Clearance { .. } => 2,
                    };
                    broken[k] += 1;
                }
            }
        }
        assert_eq!((s.poses, s.checked), (60, checked));
        assert_eq!(s.max_bend.unwrap().value, bend);
        assert_eq!(s.least_clearance.unwrap().0.distance, clear);
        // Poses breaking a kind at least once; the direct count counts violations.
        assert!(s
            .broken
            .iter()
            .zip(broken)
            .all(|(a, b)| *a <= b && (*a == 0) == (b == 0)));
        assert!(!s.holds());
        // The map's least value is the summary's, at the same grid.
        let map = clearance_grid(&m, &hw, &field, 1.0, res);
        assert_eq!(map.len(), 60);
        assert_eq!(map.iter().flatten().count(), checked);
        let least = map
            .iter()
            .flatten()
            .map(|c| c.distance)
            .fold(f64::INFINITY, f64::min);
        assert_eq!(least, clear);
    }
}
