//! Manufacturing tolerances (CONVENTIONS §4): Δθ̄ of the paper's error model and the tolerance of each
//! parameter class of the full geometric model, with the bounds within which a first-order model
//! means something. What a design file's `[tolerance]` holds and the tolerance analysis reads.

/// A class of parameters sharing one tolerance (design file, section `[tolerance]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ToleranceClass {
    /// Δθ̄: angles between successive joint axes (U-joint right angles, twist and tilt of the
    /// parallel pairs), rad.
    Angle,
    /// Elevation and azimuth of the joint-1 and joint-5 axes on base and platform, rad.
    AxisDirection,
    /// Zero of the actuated joint 1, rad.
    ActuatorZero,
    /// Link lengths, length unit.
    Length,
    /// Offsets between successive joint axes, length unit.
    Offset,
    /// Radius of the U joints on base and platform, length unit.
    PlacementRadius,
    /// Angular position of the U joints on base and platform, rad.
    PlacementAngle,
    /// Height of the U joints off base and platform, length unit.
    PlacementHeight,
}

/// The largest angular tolerance (rad) of any class, `Δθ̄` included: 0.01 rad (0.57°). The
/// model is first order; its neglected terms grow with the square of the errors, and at
/// 0.01 rad they are about 1 % of the first-order ones, beyond which its worst case, budget
/// and normalised statistics no longer describe the mechanism (at `angle = 1e308` they were
/// NaN).
pub const MAX_ANGULAR_TOLERANCE: f64 = 1e-2;
/// The largest length tolerance of any class, relative to `rp` (0.01·rp), for the same reason.
pub const MAX_RELATIVE_LENGTH_TOLERANCE: f64 = 1e-2;
/// The smallest `Δθ̄` (rad): the normaliser `rp·Δθ̄` of every reported error, which must stay
/// well above the roundoff of the exact re-closure (about `1e-16·rp`).
pub const MIN_ANGLE_TOLERANCE: f64 = 1e-9;

impl ToleranceClass {
    /// Every class, in the design file's order.
    pub const ALL: [ToleranceClass; 8] = [
        ToleranceClass::Angle,
        ToleranceClass::AxisDirection,
        ToleranceClass::ActuatorZero,
        ToleranceClass::Length,
        ToleranceClass::Offset,
        ToleranceClass::PlacementRadius,
        ToleranceClass::PlacementAngle,
        ToleranceClass::PlacementHeight,
    ];

    /// The key in `[tolerance]`.
    pub fn key(self) -> &'static str {
        match self {
            ToleranceClass::Angle => "angle",
            ToleranceClass::AxisDirection => "axis_direction",
            ToleranceClass::ActuatorZero => "actuator_zero",
            ToleranceClass::Length => "length",
            ToleranceClass::Offset => "offset",
            ToleranceClass::PlacementRadius => "placement_radius",
            ToleranceClass::PlacementAngle => "placement_angle",
            ToleranceClass::PlacementHeight => "placement_height",
        }
    }

    /// Whether the class is a length (else an angle).
    pub fn is_length(self) -> bool {
        matches!(
            self,
            ToleranceClass::Length
                | ToleranceClass::Offset
                | ToleranceClass::PlacementRadius
                | ToleranceClass::PlacementHeight
        )
    }

    /// The largest tolerance of the class for a design of platform radius `rp` (rad, or the
    /// design's length unit): [`MAX_ANGULAR_TOLERANCE`] for an angle, `rp` times
    /// [`MAX_RELATIVE_LENGTH_TOLERANCE`] for a length.
    pub fn max_tolerance(self, rp: f64) -> f64 {
        if self.is_length() {
            MAX_RELATIVE_LENGTH_TOLERANCE * rp
        } else {
            MAX_ANGULAR_TOLERANCE
        }
    }

    /// Unit, in words.
    pub fn unit(self) -> &'static str {
        if self.is_length() {
            "length unit of the design"
        } else {
            "rad"
        }
    }
}

/// Tolerances of the error model (CONVENTIONS §4, eq. 11) and, for the full geometric model of
/// [`crate::accuracy::tolerance`], one per parameter class. `None` is "not given": the class then takes its
/// default, [`Tolerance::class`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Tolerance {
    /// Δθ̄: bound on every virtual-joint angle, rad; also the angle between successive joint
    /// axes (class `angle`) and the normaliser of every reported index (`rp·Δθ̄`).
    pub angle: f64,
    /// Elevation and azimuth of the joint-1 (base) and joint-5 (platform) axes, rad.
    pub axis_direction: Option<f64>,
    /// Zero of the actuated joint 1, rad.
    pub actuator_zero: Option<f64>,
    /// Link lengths `l2`, `l3` (length unit of the design).
    pub length: Option<f64>,
    /// Offsets between successive joint axes (length unit).
    pub offset: Option<f64>,
    /// Radius of each U joint on base and platform (length unit).
    pub placement_radius: Option<f64>,
    /// Angular position of each U joint on base and platform, rad.
    pub placement_angle: Option<f64>,
    /// Height of each U joint off the base and platform planes (length unit).
    pub placement_height: Option<f64>,
}

impl Tolerance {
    /// Only Δθ̄ given; every other class at its default.
    pub fn with_angle(angle: f64) -> Self {
        Self {
            angle,
            axis_direction: None,
            actuator_zero: None,
            length: None,
            offset: None,
            placement_radius: None,
            placement_angle: None,
            placement_height: None,
        }
    }

    /// The value given for a class, if any (`angle` is always given).
    pub fn given(&self, class: ToleranceClass) -> Option<f64> {
        match class {
            ToleranceClass::Angle => Some(self.angle),
            ToleranceClass::AxisDirection => self.axis_direction,
            ToleranceClass::ActuatorZero => self.actuator_zero,
            ToleranceClass::Length => self.length,
            ToleranceClass::Offset => self.offset,
            ToleranceClass::PlacementRadius => self.placement_radius,
            ToleranceClass::PlacementAngle => self.placement_angle,
            ToleranceClass::PlacementHeight => self.placement_height,
        }
    }

    /// The field of a class that a design file sets (`None` for `angle`, always given).
    pub(crate) fn slot(&mut self, class: ToleranceClass) -> Option<&mut Option<f64>> {
        match class {
            ToleranceClass::Angle => None,
            ToleranceClass::AxisDirection => Some(&mut self.axis_direction),
            ToleranceClass::ActuatorZero => Some(&mut self.actuator_zero),
            ToleranceClass::Length => Some(&mut self.length),
            ToleranceClass::Offset => Some(&mut self.offset),
            ToleranceClass::PlacementRadius => Some(&mut self.placement_radius),
            ToleranceClass::PlacementAngle => Some(&mut self.placement_angle),
            ToleranceClass::PlacementHeight => Some(&mut self.placement_height),
        }
    }

    /// The tolerance of a class for a design of platform radius `rp`: the value given, else
    /// `angle` for an angular class and `rp·angle` for a length class (an angle error Δθ̄ seen at
    /// the platform radius). Rad or the design's length unit.
    pub fn class(&self, class: ToleranceClass, rp: f64) -> f64 {
        self.given(class).unwrap_or(if class.is_length() {
            rp * self.angle
        } else {
            self.angle
        })
    }
}
