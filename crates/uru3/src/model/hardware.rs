//! The hardware of a design: the joints' ranges and the bodies' sizes that the
//! kinematic constants (CONVENTIONS §1) leave out. Every limit is optional: an absent one is not
//! checked, so a design without `[hardware]` keeps its meaning.
//!
//! **Joint angles** (radians, CONVENTIONS §1 axes; `d2 = (J3 − U1)/l2`, `d3 = (U2 − J3)/l3`):
//! - each U joint is a cross (Cardan) joint: two perpendicular pins, at U1 joint 1's `w1` and
//!   joint 2's `w2`, at U2 joint 4's `w2` and joint 5's `w5`. Its *bend* is the angle of the link
//!   from the straight position, where the link's shaft is perpendicular to the cross (to both
//!   pins, as a straight Cardan joint's shafts are): at U1, link 2 from `w1 × w2`, i.e.
//!   `asin|w1·d2|` (zero when link 2 is perpendicular to the actuator's axis); at U2, link 3
//!   from `w5 × w2`, i.e. `asin|w5·d3|`. Both lie in `[0, π/2]`; a cross U joint bends at most
//!   `u_joint_max_bend` (< π/2) either way. This is joint 2's (joint 4's) angle measured from
//!   the straight position of the link relative to the cross (`theta2` and `theta4` of CONVENTIONS §3
//!   measure it from `w1` and to `w5` instead: the bends are `|π/2 − |theta2||` and
//!   `|π/2 − |theta4||`).
//! - the *elbow* is the included angle at the middle joint between the two links,
//!   `acos(−d2·d3)`: π when the limb is stretched straight, small when folded.
//!
//! **Bodies** (lengths in the design's unit, CONVENTIONS §1 frames): each link is a capsule of radius
//! `link_radius` about its segment (`U1–J3`, `J3–U2`) with a ball of radius `joint_radius` at
//! each end (the joint housings); the base is a solid cylinder of radius `rb + outline_margin`
//! about the base frame's Z axis, `−base_thickness ≤ z_B ≤ 0` (its top face the base plane,
//! which holds the base U-joint centres); the platform a solid cylinder of radius
//! `rp + outline_margin` about the platform frame's z axis, `0 ≤ z_P ≤ platform_thickness` (its
//! bottom face the plane of the platform U-joint centres). Absent sizes are zero (a segment, a
//! flat disc). Bodies joined by a joint (a link and its own
//! neighbours: the base for link 2, the platform for link 3, the other link of its limb) are
//! never compared; every other pair must keep `min_clearance`. With `min_clearance` given the
//! sizes are part of the model ([`crate::model::mechanism::Bodies`], as the joint ranges are):
//! a pose where two bodies come closer is inadmissible for the design search, its bounds and its
//! field.

use crate::model::mechanism::{shown, Bodies, JointLimits, Mechanism};
use std::f64::consts::FRAC_PI_2;

/// The hardware limits of a design; `None` is "not checked" (module doc).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Hardware {
    /// Largest bend of every U joint (rad, `0 < b < π/2`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub u_joint_max_bend: Option<f64>,
    /// Least included angle of the middle joint (rad, `0 ≤ e < elbow_max`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub elbow_min: Option<f64>,
    /// Largest included angle of the middle joint (rad, `elbow_min < e ≤ π`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub elbow_max: Option<f64>,
    /// Radius of the links' capsules (length, `≥ 0`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub link_radius: Option<f64>,
    /// Radius of the joint housings' balls (length, `≥ 0`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub joint_radius: Option<f64>,
    /// Height of the base's solid below the base plane (length, `≥ 0`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub base_thickness: Option<f64>,
    /// Height of the platform's solid beyond the platform plane (length, `≥ 0`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub platform_thickness: Option<f64>,
    /// Margin added to the base's and the platform's radii `rb`, `rp` (length, `≥ 0`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub outline_margin: Option<f64>,
    /// Least distance between two bodies not joined by a joint (length, `≥ 0`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_clearance: Option<f64>,
}

/// A hardware value outside its range: the key as in `[hardware]`, the value, the rule.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key} = {} is out of range: it must satisfy {rule}", shown(*value))]
pub struct HardwareError {
    /// The key, as in the design file's `[hardware]` section.
    pub key: &'static str,
    /// The value given.
    pub value: f64,
    /// The admissible range, in words.
    pub rule: String,
}

/// Lengths of `[hardware]` are at most this many times `rp`.
pub const MAX_RELATIVE_SIZE: f64 = 10.0;

impl Hardware {
    /// The keys of `[hardware]`, in the order of the file and of [`Self::entries`].
    pub const KEYS: [&'static str; 9] = [
        "u_joint_max_bend",
        "elbow_min",
        "elbow_max",
        "link_radius",
        "joint_radius",
        "base_thickness",
        "platform_thickness",
        "outline_margin",
        "min_clearance",
    ];

    /// Whether no limit is given (nothing is checked).
    pub fn is_empty(&self) -> bool {
        *self == Hardware::default()
    }

    /// The joint ranges it gives, as the mechanism carries them
    /// ([`crate::model::mechanism::Mechanism::with_joint_limits`]).
    pub fn joint_limits(&self) -> JointLimits {
        JointLimits {
            max_bend: self.u_joint_max_bend,
            elbow_min: self.elbow_min,
            elbow_max: self.elbow_max,
        }
    }

    /// The bodies' sizes, an absent one zero (`min_clearance` too).
    pub fn sizes(&self) -> Bodies {
        let z = |x: Option<f64>| x.unwrap_or(0.0);
        Bodies {
            link_radius: z(self.link_radius),
            joint_radius: z(self.joint_radius),
            base_thickness: z(self.base_thickness),
            platform_thickness: z(self.platform_thickness),
            outline_margin: z(self.outline_margin),
            min_clearance: z(self.min_clearance),
        }
    }

    /// The bodies the mechanism keeps clear ([`crate::model::mechanism::Mechanism::with_bodies`]):
    /// [`Self::sizes`] when `min_clearance` is given, else `None` (no clearance checked).
    pub fn bodies(&self) -> Option<Bodies> {
        self.min_clearance.map(|_| self.sizes())
    }

    /// `m` with these joint ranges and bodies: how a design or spec file's `[hardware]` enters
    /// the model (validated by the caller).
    pub fn applied_to(&self, m: &Mechanism) -> Mechanism {
        m.with_joint_limits(self.joint_limits())
            .with_bodies(self.bodies())
    }

    /// The same hardware with these joint ranges (the sizes unchanged).
    pub fn with_joint_limits(&self, l: JointLimits) -> Hardware {
        Hardware {
            u_joint_max_bend: l.max_bend,
            elbow_min: l.elbow_min,
            elbow_max: l.elbow_max,
            ..*self
        }
    }

    /// The values in [`Self::KEYS`] order.
    fn values(&self) -> [Option<f64>; 9] {
        [
            self.u_joint_max_bend,
            self.elbow_min,
            self.elbow_max,
            self.link_radius,
            self.joint_radius,
            self.base_thickness,
            self.platform_thickness,
            self.outline_margin,
            self.min_clearance,
        ]
    }

    /// From values in [`Self::KEYS`] order.
    pub fn from_values(v: [Option<f64>; 9]) -> Self {
        let [u_joint_max_bend, elbow_min, elbow_max, link_radius, joint_radius, base_thickness, platform_thickness, outline_margin, min_clearance] =
            v;
        Hardware {
            u_joint_max_bend,
            elbow_min,
            elbow_max,
            link_radius,
            joint_radius,
            base_thickness,
            platform_thickness,
            outline_margin,
            min_clearance,
        }
    }

    /// The key-value pairs in `[hardware]` order (for writing a design file back).
    pub fn entries(&self) -> [(&'static str, Option<f64>); 9] {
        let v = self.values();
        std::array::from_fn(|i| (Self::KEYS[i], v[i]))
    }

    /// Check every given value against its range (`rp` scales the lengths' upper bound); the
    /// first one out of range is the error.
    pub fn validate(&self, rp: f64) -> Result<(), HardwareError> {
        let bad = |key, value, rule: String| Err(HardwareError { key, value, rule });
        if let Some(b) = self.u_joint_max_bend {
            if !(b > 0.0 && b < FRAC_PI_2) {
                return bad(
                    "u_joint_max_bend",
                    b,
                    "0 < u_joint_max_bend < pi/2 (rad)".into(),
                );
            }
        }
        for (key, v) in [("elbow_min", self.elbow_min), ("elbow_max", self.elbow_max)] {
            if let Some(e) = v {
                if !(0.0..=std::f64::consts::PI).contains(&e) {
                    return bad(key, e, format!("0 <= {key} <= pi (rad)"));
                }
            }
        }
        if let (Some(lo), Some(hi)) = (self.elbow_min, self.elbow_max) {
            if lo >= hi {
                return bad(
                    "elbow_min",
                    lo,
                    format!("elbow_min < elbow_max = {}", shown(hi)),
                );
            }
        }
        let max = MAX_RELATIVE_SIZE * rp;
        for (key, v) in self.entries().into_iter().skip(3) {
            if let Some(x) = v {
                if !(0.0..=max).contains(&x) {
                    return bad(
                        key,
                        x,
                        format!(
                            "0 <= {key} <= {MAX_RELATIVE_SIZE}·rp = {} (length)",
                            shown(max)
                        ),
                    );
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_are_checked() {
        let ok = Hardware {
            u_joint_max_bend: Some(0.7),
            elbow_min: Some(0.3),
            elbow_max: Some(3.0),
            link_radius: Some(0.1),
            min_clearance: Some(0.01),
            ..Hardware::default()
        };
        assert_eq!(ok.validate(1.0), Ok(()));
        assert!(Hardware::default().is_empty() && Hardware::default().validate(1.0).is_ok());
        let key = |h: Hardware| h.validate(1.0).unwrap_err().key;
        assert_eq!(
            key(Hardware {
                u_joint_max_bend: Some(FRAC_PI_2),
                ..ok
            }),
            "u_joint_max_bend"
        );
        assert_eq!(
            key(Hardware {
                u_joint_max_bend: Some(f64::NAN),
                ..ok
            }),
            "u_joint_max_bend"
        );
        assert_eq!(
            key(Hardware {
                elbow_min: Some(3.0),
                ..ok
            }),
            "elbow_min"
        );
        assert_eq!(
            key(Hardware {
                elbow_max: Some(3.5),
                ..ok
            }),
            "elbow_max"
        );
        assert_eq!(
            key(Hardware {
                link_radius: Some(-0.1),
                ..ok
            }),
            "link_radius"
        );
        assert_eq!(
            key(Hardware {
                min_clearance: Some(11.0),
                ..ok
            }),
            "min_clearance"
        );
        let e = Hardware {
            elbow_min: Some(3.0),
            ..ok
        }
        .validate(1.0)
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "elbow_min = 3 is out of range: it must satisfy elbow_min < elbow_max = 3"
        );
    }
}
