//! The geometric errors of a built mechanism: one value per parameter of the full model of
//! [`crate::accuracy::tolerance`] (rad or the design's length unit), limb-major in
//! [`ParameterKind::ALL`] order, named as that model names them (`limb2.joint23.offset`).

use crate::accuracy::tolerance::ParameterKind;

/// The largest magnitude of an angular error of a built mechanism (rad); why:
/// [`GeometryErrors::max_error`].
pub const MAX_ANGULAR_ERROR: f64 = 0.1;

/// The largest magnitude of a length error of a built mechanism, as a fraction of the platform
/// radius `rp`; why: [`GeometryErrors::max_error`].
pub const MAX_RELATIVE_LENGTH_ERROR: f64 = 0.1;

/// Number of geometric parameters: 23 per limb.
pub const PARAMETER_COUNT: usize = 3 * ParameterKind::ALL.len();

/// The 69 geometric errors of a built mechanism (rad or length unit; signs as in the
/// tolerance model's table). All zero is the nominal design.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeometryErrors {
    /// `values[23·limb + k]` is the error of `ParameterKind::ALL[k]` of limb `limb` (0-based).
    pub values: [f64; PARAMETER_COUNT],
}

impl Default for GeometryErrors {
    fn default() -> Self {
        Self {
            values: [0.0; PARAMETER_COUNT],
        }
    }
}

impl GeometryErrors {
    /// The limb (0-based) and kind of parameter `index`.
    pub fn parameter(index: usize) -> (usize, ParameterKind) {
        let n = ParameterKind::ALL.len();
        (index / n, ParameterKind::ALL[index % n])
    }

    /// The index of a limb's parameter.
    pub fn index(limb: usize, kind: ParameterKind) -> usize {
        let k = ParameterKind::ALL
            .iter()
            .position(|x| *x == kind)
            .expect("every kind is in ALL");
        ParameterKind::ALL.len() * limb + k
    }

    /// Full name of parameter `index`, e.g. `limb1.base_radius` (limbs numbered 1–3).
    pub fn name(index: usize) -> String {
        let (limb, kind) = Self::parameter(index);
        format!("limb{}.{}", limb + 1, kind.name())
    }

    /// The index of a full name, if it names a parameter.
    pub fn index_of(name: &str) -> Option<usize> {
        (0..PARAMETER_COUNT).find(|&j| Self::name(j) == name)
    }

    /// The largest admissible magnitude of parameter `index`'s error in a design of platform
    /// radius `rp`: [`MAX_ANGULAR_ERROR`] rad for an angular parameter,
    /// [`MAX_RELATIVE_LENGTH_ERROR`]`·rp` (length unit) for a length. The built mechanism's pose
    /// is found by re-closing its perturbed chains starting from the nominal assembly; for
    /// larger errors that start is no longer assured to lead to the same assembly (or to any).
    pub fn max_error(index: usize, rp: f64) -> f64 {
        if Self::parameter(index).1.class().is_length() {
            MAX_RELATIVE_LENGTH_ERROR * rp
        } else {
            MAX_ANGULAR_ERROR
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_indices_round_trip() {
        for j in 0..PARAMETER_COUNT {
            let (limb, kind) = GeometryErrors::parameter(j);
            assert_eq!(GeometryErrors::index(limb, kind), j);
            assert_eq!(GeometryErrors::index_of(&GeometryErrors::name(j)), Some(j));
        }
        assert_eq!(GeometryErrors::name(23 + 10), "limb2.joint23.offset");
        assert_eq!(GeometryErrors::index_of("limb4.base_radius"), None);
    }
}
