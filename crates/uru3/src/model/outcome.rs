//! What became of one pose: computed, out of reach, or singular. The one status every
//! evaluation reports (the per-pose record, the batch rows, the tolerance analysis).

/// Outcome of evaluating one pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Every number was computed.
    Ok,
    /// Some limb cannot reach its platform joint.
    Unreachable,
    /// Limb singularity (`w1 ∥ w5`) or `Jx` singular (`det Q` or `det M` ≈ 0).
    Singular,
}

impl Status {
    /// `ok`, `unreachable` or `singular`.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Unreachable => "unreachable",
            Status::Singular => "singular",
        }
    }
}
