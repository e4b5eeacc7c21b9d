//! A simulated built mechanism, the test bench of a calibration: its 69 geometric errors drawn
//! from the design's tolerances, a measuring instrument placed at random, and the measurements
//! it would give at commanded poses, with noise and, optionally, gross errors.
//!
//! Random streams (ChaCha8 of the seed): stream 0 the geometric errors, 1 the instrument's
//! placement, 2 the measurement noise, 3 the choice and direction of the gross errors. So the
//! same seed gives the same mechanism whatever the poses or noise, and the same digits.

use crate::accuracy::tolerance::{Distribution, ParameterKind};
use crate::calibration::built::{built_pose, BuiltError, BuiltPose};
use crate::calibration::geometry::{GeometryErrors, PARAMETER_COUNT};
use crate::calibration::measurement::{Measurement, MeasurementSet, OrientationForm};
use crate::calibration::observation::rotation_of;
use crate::kinematics::ik::{actuator_angles, inverse_kinematics_at};
use crate::model::mechanism::Mechanism;
use crate::model::pose::Pose;
use crate::model::screw::Transform;
use crate::model::tolerances::Tolerance;
use nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// How a prototype is made and measured.
#[derive(Debug, Clone, PartialEq)]
pub struct PrototypeOptions {
    /// Seed of every random draw (module docs).
    pub seed: u64,
    /// How each geometric error is drawn from its tolerance.
    pub distribution: Distribution,
    /// Standard deviation of each component of the orientation noise (rad; a rotation
    /// `exp([n]) R` with `n ~ N(0, σ² I)`).
    pub sigma_orientation: f64,
    /// Standard deviation of each coordinate of a marker's position (length unit).
    pub sigma_marker: f64,
    /// Whether the orientation is measured.
    pub orientation: bool,
    /// Marker coordinates in the platform frame P (length unit); empty: no markers.
    pub markers: Vec<Vector3<f64>>,
    /// Number of rows given one gross error.
    pub outliers: usize,
    /// Size of a gross error: the orientation turned by this angle (rad) about a random axis,
    /// or, in a row without orientation, its markers moved by this times `rp`.
    pub outlier_size: f64,
}

impl PrototypeOptions {
    /// The defaults for a design: seed 1, normal errors (`σ = tol/3`), orientation noise
    /// 1e-5 rad, marker noise `1e-6·rp`, orientation and the three markers of
    /// [`default_markers`], no gross errors (size 1° when asked for).
    pub fn for_design(mech: &Mechanism) -> Self {
        Self {
            seed: 1,
            distribution: Distribution::Normal,
            sigma_orientation: 1e-5,
            sigma_marker: 1e-6 * mech.rp(),
            orientation: true,
            markers: default_markers(mech),
            outliers: 0,
            outlier_size: 1f64.to_radians(),
        }
    }
}

/// Three markers on the platform (P frame, length unit): a scalene triangle above the
/// platform plane, so that no symmetry of the limbs maps it to itself.
pub fn default_markers(mech: &Mechanism) -> Vec<Vector3<f64>> {
    let rp = mech.rp();
    vec![
        Vector3::new(0.6 * rp, 0.1 * rp, 0.15 * rp),
        Vector3::new(-0.2 * rp, 0.55 * rp, 0.25 * rp),
        Vector3::new(-0.35 * rp, -0.4 * rp, 0.1 * rp),
    ]
}

/// `k` markers on the platform (P frame, length unit): the first three are
/// [`default_markers`]; more continue on a golden-angle spiral between 0.3·rp and 0.7·rp from
/// the platform's axis at heights 0.05–0.3·rp, so that no two coincide.
pub fn marker_layout(mech: &Mechanism, k: usize) -> Vec<Vector3<f64>> {
    let rp = mech.rp();
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let mut m = default_markers(mech);
    m.truncate(k);
    for i in m.len()..k {
        let a = golden * i as f64;
        let r = rp * (0.3 + 0.4 * ((i as f64 * 0.618_033_988_75) % 1.0));
        let h = rp * (0.05 + 0.05 * (i % 6) as f64);
        m.push(Vector3::new(r * a.cos(), r * a.sin(), h));
    }
    m
}

/// A simulated built mechanism and its measurements.
#[derive(Debug, Clone, PartialEq)]
pub struct Prototype {
    /// Its true geometric errors.
    pub truth: GeometryErrors,
    /// The instrument's frame: `y = R x + t` takes a point `x` in B to its coordinates in I.
    pub instrument: Transform,
    /// The measurements, one row per pose, numbered as a file with a header line writes them
    /// (row k on line k + 2).
    pub measurements: MeasurementSet,
    /// The rows (indices into `measurements.rows`) given a gross error.
    pub outlier_rows: Vec<usize>,
    /// Where the built mechanism really was at each row.
    pub true_poses: Vec<BuiltPose>,
}

/// The geometric errors of a prototype: each parameter's tolerance (the design's `[tolerance]`
/// classes) times a draw of `distribution`, stream 0 of `seed`.
pub fn draw_errors(
    mech: &Mechanism,
    tolerance: &Tolerance,
    distribution: Distribution,
    seed: u64,
) -> GeometryErrors {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(0);
    let mut e = GeometryErrors::default();
    for j in 0..PARAMETER_COUNT {
        let (_, kind) = GeometryErrors::parameter(j);
        e.values[j] = tolerance.class(kind.class(), mech.rp()) * distribution.draw(&mut rng);
    }
    e
}

/// The tolerance of each of the 69 parameters (rad or length unit), in their order.
pub fn parameter_tolerances(mech: &Mechanism, tolerance: &Tolerance) -> [f64; PARAMETER_COUNT] {
    std::array::from_fn(|j| {
        let kind: ParameterKind = GeometryErrors::parameter(j).1;
        tolerance.class(kind.class(), mech.rp())
    })
}

/// A random unit vector.
fn direction(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::new(
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
        );
        let n = v.norm();
        if n > 1e-3 && n <= 1.0 {
            return v / n;
        }
    }
}

fn gaussian(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    Vector3::from_fn(|_, _| rng.sample::<f64, _>(rand_distr::StandardNormal))
}

/// Why a prototype cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PrototypeError {
    /// A commanded pose has no nominal configuration.
    #[error("pose {index} (xi_z = {xi_z}, xi_x = {xi_x}, phi = {phi}): {reason}")]
    Pose {
        /// 0-based index of the pose.
        index: usize,
        /// Its angles, rad.
        xi_z: f64,
        /// Its angles, rad.
        xi_x: f64,
        /// Its angles, rad.
        phi: f64,
        /// Why.
        reason: String,
    },
    /// Nothing would be measured.
    #[error("nothing to measure: neither the orientation nor any marker")]
    NothingMeasured,
    /// More gross errors than rows.
    #[error("{outliers} gross errors asked for {rows} rows")]
    TooManyOutliers {
        /// Asked for.
        outliers: usize,
        /// Rows.
        rows: usize,
    },
}

/// Make the prototype of a design and measure it at the commanded `poses`: each pose's
/// nominal inverse kinematics gives the encoder readings the controller commands; the built
/// mechanism goes where its re-closed loops put it at those readings.
pub fn simulate(
    mech: &Mechanism,
    tolerance: &Tolerance,
    poses: &[Pose],
    opts: &PrototypeOptions,
) -> Result<Prototype, PrototypeError> {
    if !opts.orientation && opts.markers.is_empty() {
        return Err(PrototypeError::NothingMeasured);
    }
    if opts.outliers > poses.len() {
        return Err(PrototypeError::TooManyOutliers {
            outliers: opts.outliers,
            rows: poses.len(),
        });
    }
    let truth = draw_errors(mech, tolerance, opts.distribution, opts.seed);
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    rng.set_stream(1);
    // An instrument a few platform radii away, turned at random.
    let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::from_vector(
        nalgebra::Vector4::from_fn(|_, _| rng.sample::<f64, _>(rand_distr::StandardNormal)),
    ));
    let instrument = Transform {
        rotation: q.to_rotation_matrix().into_inner(),
        translation: Vector3::from_fn(|_, _| rng.gen_range(-3.0..3.0) * mech.rp()),
    };
    let mut noise = ChaCha8Rng::seed_from_u64(opts.seed);
    noise.set_stream(2);
    let o_p = mech.center_in_platform();
    let mut rows = Vec::with_capacity(poses.len());
    let mut true_poses = Vec::with_capacity(poses.len());
    for (index, pose) in poses.iter().enumerate() {
        let fail = |reason: String| PrototypeError::Pose {
            index,
            xi_z: pose.xi_z,
            xi_x: pose.xi_x,
            phi: pose.phi,
            reason,
        };
        let cfg = inverse_kinematics_at(mech, pose).map_err(|e| fail(e.to_string()))?;
        let readings = actuator_angles(&cfg);
        let built = built_pose(mech, &truth, readings, &cfg.rotation)
            .map_err(|e: BuiltError| fail(e.to_string()))?;
        let orientation = opts.orientation.then(|| {
            rotation_of(&(opts.sigma_orientation * gaussian(&mut noise))) * built.rotation
        });
        let markers = opts
            .markers
            .iter()
            .map(|m| {
                let x = built.center + built.rotation * (m - o_p);
                Some(
                    instrument.rotation * x
                        + instrument.translation
                        + opts.sigma_marker * gaussian(&mut noise),
                )
            })
            .collect();
        rows.push(Measurement {
            line: index + 2,
            readings,
            orientation: orientation.map(nalgebra::Rotation3::from_matrix_unchecked),
            markers,
        });
        true_poses.push(built);
    }
    let mut gross = ChaCha8Rng::seed_from_u64(opts.seed);
    gross.set_stream(3);
    let outlier_rows = {
        let mut chosen = rand::seq::index::sample(&mut gross, rows.len(), opts.outliers).into_vec();
        chosen.sort_unstable();
        chosen
    };
    for &k in &outlier_rows {
        let axis = direction(&mut gross);
        let row = &mut rows[k];
        if let Some(r) = row.orientation {
            row.orientation = Some(nalgebra::Rotation3::from_matrix_unchecked(
                rotation_of(&(opts.outlier_size * axis)) * r.into_inner(),
            ));
        } else {
            for y in row.markers.iter_mut().flatten() {
                *y += opts.outlier_size * mech.rp() * axis;
            }
        }
    }
    Ok(Prototype {
        truth,
        instrument,
        measurements: MeasurementSet {
            rows,
            orientation_form: opts.orientation.then_some(OrientationForm::Quaternion),
            marker_count: opts.markers.len(),
        },
        outlier_rows,
        true_poses,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::mechanism::Elbow;
    use crate::test_support::reference_mechanism;
    use nalgebra::Matrix3;
    use proptest::prelude::*;

    /// The errors follow the tolerances: every draw inside ±tol for the uniform distribution,
    /// the same seed the same bits, another seed other values.
    #[test]
    fn errors_are_drawn_within_their_tolerances() {
        let m = reference_mechanism([Elbow::Plus; 3]);
        let mut tol = Tolerance::with_angle(1e-4);
        tol.length = Some(3e-5);
        let limits = parameter_tolerances(&m, &tol);
        let a = draw_errors(&m, &tol, Distribution::Uniform, 5);
        for (v, t) in a.values.iter().zip(&limits) {
            assert!(v.abs() <= *t && v.abs() > 0.0);
        }
        assert_eq!(a, draw_errors(&m, &tol, Distribution::Uniform, 5));
        assert_ne!(a, draw_errors(&m, &tol, Distribution::Uniform, 6));
    }

    /// The measurements are what the instrument sees of the true pose: with no noise, a
    /// marker's coordinates map back through the instrument's frame to the platform point the
    /// true pose puts there, and the orientation is the true one; gross errors land in the
    /// rows named, at the size asked.
    #[test]
    fn noiseless_measurements_are_the_true_pose() {
        let m = reference_mechanism([Elbow::Plus; 3]);
        let tol = Tolerance::with_angle(1e-4);
        let poses = [
            Pose::new(0.3, 0.5, 0.9),
            Pose::new(1.3, 0.6, 0.6),
            Pose::new(4.5, 0.05, 1.2),
        ];
        let mut opts = PrototypeOptions::for_design(&m);
        opts.sigma_orientation = 0.0;
        opts.sigma_marker = 0.0;
        opts.outliers = 1;
        let p = simulate(&m, &tol, &poses, &opts).unwrap();
        let o_p = m.center_in_platform();
        for (k, row) in p.measurements.rows.iter().enumerate() {
            let t = &p.true_poses[k];
            let r = row.orientation.unwrap().into_inner();
            let off = (r * t.rotation.transpose() - Matrix3::identity()).norm();
            if p.outlier_rows.contains(&k) {
                assert!((off / 2f64.sqrt() - opts.outlier_size).abs() < 1e-3 * opts.outlier_size);
            } else {
                assert!(off < 1e-15);
            }
            for (y, mk) in row.markers.iter().zip(&opts.markers) {
                let x = p.instrument.rotation.transpose() * (y.unwrap() - p.instrument.translation);
                assert!((x - (t.center + t.rotation * (mk - o_p))).norm() < 1e-14);
            }
            // The built mechanism is off the commanded pose by about the tolerance.
            let want = poses[k].rotation();
            let miss = (t.rotation * want.transpose() - Matrix3::identity()).norm();
            assert!(miss > 1e-6 && miss < 1e-2, "{miss}");
        }
        assert_eq!(p.outlier_rows.len(), 1);
    }

    proptest! {
        /// Any number of markers: the first three are the library's, all are distinct, and the
        /// first three are not on one line (their triangle's area is a fair part of rp²), so
        /// a marker set of three or more fixes the platform's pose.
        #[test]
        fn markers_are_distinct_and_not_collinear(k in 0usize..40) {
            let m = reference_mechanism([Elbow::Plus; 3]);
            let pts = marker_layout(&m, k);
            prop_assert_eq!(pts.len(), k);
            let d = default_markers(&m);
            for (a, b) in pts.iter().zip(&d) {
                prop_assert_eq!(a, b);
            }
            for i in 0..k {
                for j in i + 1..k {
                    prop_assert!((pts[i] - pts[j]).norm() > 1e-3 * m.rp());
                }
            }
            if k >= 3 {
                let area = (pts[1] - pts[0]).cross(&(pts[2] - pts[0])).norm() / 2.0;
                prop_assert!(area > 1e-2 * m.rp() * m.rp());
            }
        }
    }
}
