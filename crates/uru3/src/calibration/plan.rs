//! The poses of a calibration: N poses of the design's workspace, with its redundant-angle
//! field, chosen to make the identification as well determined as possible (D-optimality, the
//! criterion of Borm & Menq's O1; [`crate::calibration::observability`]), against N random
//! poses of the same candidates: the median of [`RANDOM_DRAWS`] draws by worst standard error
//! (one draw alone is a lottery: on `examples/optimum.toml` at N = 60, single draws' worst
//! standard errors range over a factor of about 2).
//!
//! Candidates: rings `xi_x = xi_x_max·k/rings` (k = 1..rings) × `directions` tilt directions,
//! `phi` from the field, each pose kept when it is reachable and regular. Each candidate's
//! block is the identification Jacobian of the measurements planned there (orientation and/or
//! markers, weighted by their noise) at the nominal design, its error columns the identified
//! parameters of all candidates together (scaled by their tolerances: standard errors come out
//! in tolerances), then the nuisance unknowns (the instrument's frame, unknown marker
//! coordinates), which the selection eliminates.

use crate::calibration::geometry::{GeometryErrors, PARAMETER_COUNT};
use crate::calibration::identifiability::{project_out, split};
use crate::calibration::measurement::Measurement;
use crate::calibration::observability::{
    design_quality, select_poses, DesignQuality, ObservabilityError,
};
use crate::calibration::observation::{row_terms, Instrument, Noise};
use crate::calibration::prototype::parameter_tolerances;
use crate::kinematics::ik::{actuator_angles, inverse_kinematics_at};
use crate::model::field::Field;
use crate::model::mechanism::Mechanism;
use crate::model::pose::Pose;
use crate::model::tolerances::Tolerance;
use nalgebra::{DMatrix, Matrix3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// What is planned.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanOptions {
    /// Number of poses.
    pub n: usize,
    /// Whether the orientation is measured.
    pub orientation: bool,
    /// Marker coordinates in P (length unit); empty: no markers.
    pub markers: Vec<Vector3<f64>>,
    /// Whether the marker coordinates are given (else identified).
    pub markers_known: bool,
    /// Orientation noise, rad.
    pub sigma_orientation: f64,
    /// Marker noise, length unit.
    pub sigma_marker: f64,
    /// Rings of candidates.
    pub rings: usize,
    /// Tilt directions per ring.
    pub directions: usize,
    /// Seed of the random baseline.
    pub seed: u64,
}

impl PlanOptions {
    /// `n` poses for the measurements a prototype with `prototype`'s options makes (its
    /// orientation, markers of known coordinates and noise), on 8 rings × 36 directions, the
    /// random baseline with seed 1.
    pub fn measuring(
        prototype: &crate::calibration::prototype::PrototypeOptions,
        n: usize,
    ) -> Self {
        Self {
            n,
            orientation: prototype.orientation,
            markers: prototype.markers.clone(),
            markers_known: true,
            sigma_orientation: prototype.sigma_orientation,
            sigma_marker: prototype.sigma_marker,
            rings: 8,
            directions: 36,
            seed: 1,
        }
    }
}

/// A plan.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The chosen poses.
    pub poses: Vec<Pose>,
    /// Their quality (standard errors in tolerances).
    pub planned: DesignQuality,
    /// N random candidates (the baseline): the median of [`RANDOM_DRAWS`] draws, ordered by
    /// worst standard error (a draw whose worst standard error is not determined is the worst).
    pub random_poses: Vec<Pose>,
    /// Their quality.
    pub random: DesignQuality,
    /// The worst standard error (tolerances) of the best and of the worst random draw; `None`
    /// where not determined.
    pub random_range: (Option<f64>, Option<f64>),
    /// Candidates considered.
    pub candidates: usize,
    /// Parameters identified over all candidates (the columns of interest).
    pub identified: usize,
}

/// Random draws of N candidates the baseline is the median of (odd, so that the median is a
/// draw).
pub const RANDOM_DRAWS: usize = 21;

/// Why no plan.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// Fewer usable candidates than poses asked for.
    #[error("{candidates} reachable regular candidate poses for {n} poses asked (rings × directions too small, or the workspace singular)")]
    TooFewCandidates {
        /// Usable.
        candidates: usize,
        /// Asked.
        n: usize,
    },
    /// Nothing measured.
    #[error("nothing to measure: neither the orientation nor any marker")]
    NothingMeasured,
    /// The selection failed.
    #[error(transparent)]
    Selection(#[from] ObservabilityError),
}

/// Plan the poses of a calibration of `mech` over the workspace `xi_x ≤ xi_x_max` with the
/// field `field` (module docs).
pub fn plan(
    mech: &Mechanism,
    tolerance: &Tolerance,
    field: &Field,
    xi_x_max: f64,
    opts: &PlanOptions,
) -> Result<Plan, PlanError> {
    if !opts.orientation && opts.markers.is_empty() {
        return Err(PlanError::NothingMeasured);
    }
    let noise = Noise {
        orientation: opts.sigma_orientation,
        marker: opts.sigma_marker,
    };
    let inst = (!opts.markers.is_empty()).then(|| Instrument {
        rotation: Matrix3::identity(),
        translation: Vector3::zeros(),
        markers: opts.markers.clone(),
        markers_unknown: !opts.markers_known,
    });
    let zero = Vector3::zeros();
    let mut poses = Vec::new();
    let mut blocks = Vec::new();
    for k in 1..=opts.rings {
        let xi_x = xi_x_max * k as f64 / opts.rings as f64;
        for d in 0..opts.directions {
            let xi_z = 2.0 * std::f64::consts::PI * d as f64 / opts.directions as f64;
            let pose = Pose::new(xi_z, xi_x, field.phi(xi_x, xi_z));
            let Ok(cfg) = inverse_kinematics_at(mech, &pose) else {
                continue;
            };
            if crate::accuracy::error_model::error_index(mech, &cfg).is_err() {
                continue;
            }
            let row = Measurement {
                line: 0,
                readings: actuator_angles(&cfg),
                orientation: opts
                    .orientation
                    .then(|| nalgebra::Rotation3::from_matrix_unchecked(cfg.rotation)),
                markers: vec![Some(Vector3::zeros()); opts.markers.len()],
            };
            let Ok(t) = row_terms(
                mech,
                &GeometryErrors::default(),
                &row,
                &cfg.rotation,
                inst.as_ref().map(|i| (i, &zero)),
                &noise,
                true,
            ) else {
                continue;
            };
            poses.push(pose);
            blocks.push(t.jacobian.expect("asked for it"));
        }
    }
    if poses.len() < opts.n {
        return Err(PlanError::TooFewCandidates {
            candidates: poses.len(),
            n: opts.n,
        });
    }
    let cols = blocks[0].ncols();
    let nuisance = cols - PARAMETER_COUNT;
    let rows: usize = blocks.iter().map(|b| b.nrows()).sum();
    let mut all = DMatrix::zeros(rows, cols);
    let mut at = 0;
    for b in &blocks {
        all.view_mut((at, 0), (b.nrows(), cols)).copy_from(b);
        at += b.nrows();
    }
    let tol = parameter_tolerances(mech, tolerance);
    let reduced = project_out(
        &all.columns(0, PARAMETER_COUNT).into_owned(),
        &all.columns(PARAMETER_COUNT, nuisance).into_owned(),
    );
    let base = split(&reduced, &tol).base;
    let candidates: Vec<DMatrix<f64>> = blocks
        .iter()
        .map(|b| {
            let mut c = DMatrix::zeros(b.nrows(), base.len() + nuisance);
            for (k, &j) in base.iter().enumerate() {
                c.set_column(k, &(b.column(j) * tol[j]));
            }
            for q in 0..nuisance {
                c.set_column(base.len() + q, &b.column(PARAMETER_COUNT + q));
            }
            c
        })
        .collect();
    let selection = select_poses(&candidates, nuisance, opts.n)?;
    // The draws in order from one seeded stream; each draw's quality; the median by worst
    // standard error (not determined = infinitely bad).
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let mut draws = Vec::with_capacity(RANDOM_DRAWS);
    for _ in 0..RANDOM_DRAWS {
        let mut random: Vec<usize> =
            rand::seq::index::sample(&mut rng, poses.len(), opts.n).into_vec();
        random.sort_unstable();
        let quality = design_quality(&candidates, &random, nuisance)?;
        draws.push((random, quality));
    }
    let worst = |q: &DesignQuality| {
        q.worst_standard_error
            .as_ref()
            .map_or(f64::INFINITY, |s| s.value)
    };
    // A stable sort: equal draws keep their stream order, so the same seed gives the same median.
    draws.sort_by(|a, b| worst(&a.1).total_cmp(&worst(&b.1)));
    let finite = |x: f64| x.is_finite().then_some(x);
    let random_range = (
        finite(worst(&draws[0].1)),
        finite(worst(&draws[RANDOM_DRAWS - 1].1)),
    );
    let (random, random_quality) = draws.swap_remove(RANDOM_DRAWS / 2);
    Ok(Plan {
        poses: selection.chosen.iter().map(|&k| poses[k]).collect(),
        planned: selection.quality,
        random_poses: random.iter().map(|&k| poses[k]).collect(),
        random: random_quality,
        random_range,
        candidates: poses.len(),
        identified: base.len(),
    })
}
