//! One calibration measurement: what a row of a measurement file holds, in the frames and
//! units of the crate docs' calibration section.

use nalgebra::{Rotation3, Vector3};

/// How a file gave the orientation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum OrientationForm {
    /// `qw,qx,qy,qz`: a unit quaternion, w first.
    Quaternion,
    /// `xi_z,xi_x,phi`: the Z-X-Z angles of the paper's eq. 1 (rad).
    Angles,
}

/// One pose of the built mechanism as measured.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    /// The 1-based line of the file it came from (0 when it came from no file).
    pub line: usize,
    /// Encoder readings `theta1..theta3` (rad): the true actuated angle minus the encoder's
    /// zero error.
    pub readings: [f64; 3],
    /// The platform's orientation `R` (P in B), if measured in this row.
    pub orientation: Option<Rotation3<f64>>,
    /// Marker `k`'s position in the instrument's frame I (length unit), `None` where not
    /// measured in this row; one entry per marker of the file.
    pub markers: Vec<Option<Vector3<f64>>>,
}

/// A measurement file's rows and what its header declares.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasurementSet {
    /// The rows, in file order.
    pub rows: Vec<Measurement>,
    /// How orientations were given, if the file has orientation columns.
    pub orientation_form: Option<OrientationForm>,
    /// Number of markers (`m1_x … mK_z` columns).
    pub marker_count: usize,
}
