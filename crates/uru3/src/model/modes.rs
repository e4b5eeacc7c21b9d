//! Working modes and margins (CONVENTIONS §2, §5): the signs `det Q` and `det M` keep over a
//! workspace, the four elbow classes up to the mechanism's symmetry, and the smallest admissible
//! distances to singularity. Facts of the model that every analysis above it uses.

use crate::model::mechanism::Elbow;

/// Smallest admissible distances to singularity (CONVENTIONS §5 design flow, step 4). Dimensionless.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Margins {
    /// Least `|det Q|`.
    pub det_q: f64,
    /// Least `|det M|`.
    pub det_m: f64,
    /// Least `|w1 × w5|` of every limb.
    pub limb: f64,
}

impl Margins {
    /// Whether a pose's singularity measures keep the margins: `det Q` and `det M` at least
    /// their margins with the working mode's `signs` (`None`: with whichever sign each has,
    /// `|det Q|` and `|det M|`), the least limb and elbow measures at least the limb margin. The
    /// one admissibility rule of the measures (the whole rule adds [`keeps_hardware`]); NaN
    /// keeps no margin.
    pub fn hold(
        &self,
        det_q: f64,
        det_m: f64,
        min_limb: f64,
        min_elbow: f64,
        signs: Option<Signs>,
    ) -> bool {
        let (q, m) = match signs {
            Some(s) => (det_q * s.det_q as f64, det_m * s.det_m as f64),
            None => (det_q.abs(), det_m.abs()),
        };
        q >= self.det_q && m >= self.det_m && min_limb >= self.limb && min_elbow >= self.limb
    }
}

/// Whether a pose keeps a design's hardware: every joint in its range (joint slack `≥ 0`, `+∞`
/// when none is limited) and every two bodies at least `min_clearance` apart (clearance
/// shortfall `0`, also when none is kept). With [`Margins::hold`], the one admissibility rule of
/// a pose.
pub fn keeps_hardware(joint_slack: f64, clearance_shortfall: f64) -> bool {
    joint_slack >= 0.0 && clearance_shortfall == 0.0
}

impl Default for Margins {
    /// 0.05 each: a twentieth of the largest value of each measure (unit vectors).
    fn default() -> Self {
        Self {
            det_q: 0.05,
            det_m: 0.05,
            limb: 0.05,
        }
    }
}

/// The admissible range of a singularity margin (on `|det Q|`, `|det M|` or a limb measure;
/// dimensionless), as messages state it.
pub const MARGIN_RANGE: &str = "0 <= margin < 1";

/// Whether `m` is an admissible singularity margin: `0 <= m < 1` (NaN is not). The one home of
/// the rule for spec files, design files and the command line.
pub fn margin_admissible(m: f64) -> bool {
    (0.0..1.0).contains(&m)
}

/// Signs kept by `det Q` and `det M` over the workspace (the elbows live in the mechanism).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub struct Signs {
    /// Sign of `det Q`: +1 or −1.
    pub det_q: i8,
    /// Sign of `det M`: +1 or −1.
    pub det_m: i8,
}

impl Signs {
    /// The four sign pairs.
    pub const ALL: [Signs; 4] = [
        Signs { det_q: 1, det_m: 1 },
        Signs {
            det_q: 1,
            det_m: -1,
        },
        Signs {
            det_q: -1,
            det_m: 1,
        },
        Signs {
            det_q: -1,
            det_m: -1,
        },
    ];
}

/// The four elbow classes up to the 120° symmetry of the mechanism: all +1, all −1, two +1 and
/// one −1, one +1 and two −1. (A limb permutation is a rotation of the workspace by 120° in
/// `xi_z`, which leaves every workspace maximum unchanged.)
pub const ELBOW_CLASSES: [[Elbow; 3]; 4] = [
    [Elbow::Plus, Elbow::Plus, Elbow::Plus],
    [Elbow::Minus, Elbow::Minus, Elbow::Minus],
    [Elbow::Plus, Elbow::Plus, Elbow::Minus],
    [Elbow::Plus, Elbow::Minus, Elbow::Minus],
];
