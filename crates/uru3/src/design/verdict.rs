//! The verdict of the design flow: whether the spec is met and, when it is not, how far it is
//! missed and what was delivered instead. One decision tree, here; the terminal text, the HTML
//! report and `summary.json` of `uru3 design` only render a [`Verdict`].
//!
//! Angles are in radians; error indices are Max(ΔEmax)/(rp·Δθ̄) (dimensionless); margins are
//! dimensionless (`|det Q|`, `|det M|` and limb measures of a design with rp = 1); torsion rates
//! are radians of torsion per radian of tool-axis motion. A number that could not be computed
//! is `None`, never NaN or infinite.

use crate::certify::workspace::CounterExample;
use crate::design::flow::{DesignOutcome, Designed, JointRangeReach};
use crate::design::optimisation::Spec;
use crate::eval::hardware::HardwareSummary;
use crate::model::field::FieldKind;
use crate::model::hardware::Hardware;
use crate::model::modes::Margins;

/// The verdict on one run of the design flow: what was asked and what was found.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// What the spec asks for, as the verdict quotes it.
    pub request: Request,
    /// What the flow found.
    pub finding: Finding,
}

/// The part of the spec a verdict is about.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Request {
    /// Requested workspace inclination `xi_x_max` (rad).
    pub xi_x_max: f64,
    /// Requested `zeta`.
    pub zeta: ZetaRequest,
    /// Required margins on `|det Q|`, `|det M|` and every limb (dimensionless).
    pub margins: Margins,
    /// Rate limit of the field (rad of torsion per rad of tool-axis motion).
    pub max_torsion_rate: f64,
    /// The hardware the design must keep (lengths in units of rp; empty: none checked).
    pub hardware: Hardware,
}

/// The requested `zeta`: fixed, or free in a range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ZetaRequest {
    /// `zeta` fixed at this value (rad).
    Fixed(f64),
    /// `zeta` free in `[min, max]` (rad).
    Free {
        /// Lower end (rad).
        min: f64,
        /// Upper end (rad).
        max: f64,
    },
}

/// What the flow found.
#[derive(Debug, Clone, PartialEq)]
pub enum Finding {
    /// The delivered design meets the spec: its field keeps every margin on the refined
    /// evaluation up to the requested inclination.
    Met(MetDesign),
    /// The surface criterion finds a continuous field up to the requested inclination, but the
    /// delivered field misses a margin or a hardware limit (clearance on the delivered field);
    /// the design is delivered as it is, no field is claimed.
    MarginMissed(MarginMiss),
    /// No design admits a continuous singularity-free field up to the requested inclination at
    /// the requested `zeta`.
    NotReached(Shortfall),
}

/// The design that meets the spec.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetDesign {
    /// Form of the delivered field.
    pub field: FieldKind,
    /// Inclination the design was made for (rad; the requested one).
    pub xi_x_max: f64,
    /// The design's `zeta` (rad).
    pub zeta: f64,
    /// Its refined Max(ΔEmax)/(rp·Δθ̄); `None` when some sample is singular or out of reach.
    pub max_error_index: Option<f64>,
    /// The surface bound on the fine grid for fields with torsion rate ≤ `surface_rate`;
    /// `None` when no such continuous field exists.
    pub surface_bound: Option<f64>,
    /// The rate limit of `surface_bound` (rad/rad): the larger of the spec's and the field's.
    pub surface_rate: f64,
    /// What the proof over the continuous workspace found.
    pub certification: Certification,
}

/// Whether the margins a field keeps on the grid are proved over the continuous workspace
/// ([`crate::certify::workspace`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Certification {
    /// Not attempted (the flow was asked to decide on the grid).
    NotRun,
    /// Every box proved: the margins and working mode hold on the whole workspace, and the
    /// index is at most `index_upper` there.
    Proved {
        /// The certified upper bound of Max(ΔEmax)/(rp·Δθ̄).
        index_upper: f64,
        /// Boxes proved.
        boxes: usize,
    },
    /// Met on the grid, not certified: `undecided` of `boxes` boxes neither proved nor
    /// broken.
    Undecided {
        /// Boxes left undecided.
        undecided: usize,
        /// Boxes in all.
        boxes: usize,
    },
}

impl Certification {
    /// What `d`'s certificate says (a certificate with a counter-example never reaches a
    /// met verdict: [`Designed::keeps_limits`]).
    pub fn of(d: &Designed) -> Self {
        match &d.certificate {
            None => Certification::NotRun,
            Some(c) if c.certified() => Certification::Proved {
                index_upper: c.index.certified.unwrap_or(f64::MAX),
                boxes: c.boxes.len(),
            },
            Some(c) => Certification::Undecided {
                undecided: c.counts[2] + c.counts[1],
                boxes: c.boxes.len(),
            },
        }
    }
}

/// A design at the requested inclination whose field misses a margin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarginMiss {
    /// The design's `zeta` (rad).
    pub zeta: f64,
    /// Its surface bound on the fine grid (`None`: not computed or infinite).
    pub surface_bound: Option<f64>,
    /// Least `|det Q|` the field reaches (`None`: no regular sample).
    pub min_abs_det_q: Option<f64>,
    /// Least `|det M|` the field reaches (`None`: no regular sample).
    pub min_abs_det_m: Option<f64>,
    /// Whether the field keeps every joint in its range (`None`: the spec limits no joint).
    pub joints_in_range: Option<bool>,
    /// The spec's hardware over the workspace (`None`: the spec gives none): which limits the
    /// field breaks, the least clearance and where.
    pub hardware: Option<HardwareSummary>,
    /// A pose between the grid's samples proved to break a margin, where the grid found none.
    pub counter_example: Option<CounterExample>,
}

/// How far the request is out of reach, and what was delivered instead.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shortfall {
    /// The largest inclination (rad, to 0.01) that admits a continuous singularity-free field
    /// at the requested `zeta`.
    pub largest_feasible_xi_x_max: f64,
    /// The design delivered instead, if any.
    pub delivered: Option<Delivered>,
    /// What freeing `zeta` found.
    pub free_zeta: FreeZeta,
    /// The free-`zeta` design delivered beside it, if freeing `zeta` reaches further.
    pub alternative: Option<AlternativeVerdict>,
    /// When the spec limits joints: the delivered design's reach with and without them, and
    /// which limit binds.
    pub joint_ranges: Option<JointRangeReach>,
}

/// Where a delivered design stands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Delivered {
    /// Inclination it was made for (rad).
    pub xi_x_max: f64,
    /// Its `zeta` (rad).
    pub zeta: f64,
    /// The spec's hardware over its field's workspace (`None`: the spec gives none).
    pub hardware: Option<HardwareSummary>,
}

/// What the search over a free `zeta` found at the requested inclination.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FreeZeta {
    /// No search over `zeta` was made (the spec already left it free, or the flow skipped it).
    NotSearched,
    /// This `zeta` (rad) admits a continuous field up to the requested inclination on the search
    /// grid, with this surface bound (`None`: not computed).
    Reaches {
        /// The best `zeta` (rad).
        zeta: f64,
        /// Its surface bound on the search grid.
        surface_bound: Option<f64>,
    },
    /// No `zeta` reaches the requested inclination; the best one reaches `reach` (rad).
    FallsShort {
        /// The best `zeta` (rad).
        zeta: f64,
        /// How far it reaches (rad).
        reach: f64,
    },
}

/// The free-`zeta` design delivered beside the main one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AlternativeVerdict {
    /// Inclination it was made for (rad).
    pub xi_x_max: f64,
    /// Its `zeta` (rad).
    pub zeta: f64,
    /// How it stands against the request.
    pub status: AlternativeStatus,
}

/// How the free-`zeta` design stands against the request.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AlternativeStatus {
    /// It meets the requested inclination with a field that keeps every margin; its refined
    /// Max(ΔEmax)/(rp·Δθ̄) (`None`: some sample singular or out of reach).
    Met {
        /// Its refined Max(ΔEmax)/(rp·Δθ̄).
        max_error_index: Option<f64>,
    },
    /// Its field keeps every margin (and hardware limit), at an inclination below the request.
    MarginsMetBelowRequest,
    /// Its field misses a margin or a hardware limit.
    MarginMissed,
}

impl Verdict {
    /// Whether the spec is met.
    pub fn is_met(&self) -> bool {
        matches!(self.finding, Finding::Met(_))
    }
}

impl Request {
    /// The part of `spec` a verdict quotes.
    pub fn of(spec: &Spec) -> Self {
        Self {
            xi_x_max: spec.xi_x_max,
            zeta: match spec.zeta_range {
                Some((min, max)) => ZetaRequest::Free { min, max },
                None => ZetaRequest::Fixed(spec.zeta),
            },
            margins: spec.margins,
            max_torsion_rate: spec.max_torsion_rate,
            hardware: spec.hardware,
        }
    }
}

fn max_error_index(d: &Designed) -> Option<f64> {
    d.evaluation.max_error_index.map(|x| x.value)
}

/// The verdict on `outcome` for `spec`: "met" only when the flow says so and delivered the
/// design that meets it; else "margin missed" when the delivered design is made for the
/// requested inclination (or beyond) yet is not met; else "not reached", with what was delivered,
/// what freeing `zeta` found and the free-`zeta` design.
pub fn verdict(outcome: &DesignOutcome, spec: &Spec) -> Verdict {
    let finding = match &outcome.design {
        Some(d) if outcome.spec_met => Finding::Met(MetDesign {
            field: d.field.kind(),
            xi_x_max: d.xi_x_max,
            zeta: d.mechanism.zeta(),
            max_error_index: max_error_index(d),
            surface_bound: d.bounds.surface,
            surface_rate: d.surface_rate,
            certification: Certification::of(d),
        }),
        Some(d) if d.xi_x_max >= spec.xi_x_max => Finding::MarginMissed(MarginMiss {
            zeta: d.mechanism.zeta(),
            surface_bound: d.bounds.surface,
            min_abs_det_q: d.evaluation.min_abs_det_q.map(|e| e.value),
            min_abs_det_m: d.evaluation.min_abs_det_m.map(|e| e.value),
            joints_in_range: d.evaluation.min_joint_slack.map(|e| e.value >= 0.0),
            hardware: d.hardware,
            counter_example: d.counter_example(),
        }),
        _ => Finding::NotReached(Shortfall {
            largest_feasible_xi_x_max: outcome.largest_feasible_xi_x_max,
            delivered: outcome.design.as_ref().map(|d| Delivered {
                xi_x_max: d.xi_x_max,
                zeta: d.mechanism.zeta(),
                hardware: d.hardware,
            }),
            free_zeta: match &outcome.best_zeta {
                None => FreeZeta::NotSearched,
                Some(z) if z.feasible => FreeZeta::Reaches {
                    zeta: z.zeta,
                    surface_bound: z.surface_bound,
                },
                Some(z) => FreeZeta::FallsShort {
                    zeta: z.zeta,
                    reach: z.reach,
                },
            },
            alternative: outcome.alternative.as_ref().map(|a| AlternativeVerdict {
                xi_x_max: a.design.xi_x_max,
                zeta: a.design.mechanism.zeta(),
                status: if a.spec_met {
                    AlternativeStatus::Met {
                        max_error_index: max_error_index(&a.design),
                    }
                } else if a.design.keeps_limits() {
                    AlternativeStatus::MarginsMetBelowRequest
                } else {
                    AlternativeStatus::MarginMissed
                },
            }),
            joint_ranges: outcome.joint_ranges,
        }),
    };
    Verdict {
        request: Request::of(spec),
        finding,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::bounds::{Bounds, Mode};
    use crate::design::flow::{Alternative, ZetaFinding};
    use crate::eval::workspace::{Extremum, Resolution, WorkspaceEvaluation};
    use crate::model::field::Field;
    use crate::model::mechanism::{Elbow, Mechanism};
    use crate::model::modes::Signs;

    fn extremum(value: f64) -> Option<Extremum> {
        Some(Extremum {
            value,
            xi_x: 0.5,
            xi_z: 1.0,
        })
    }

    /// A design for `xi_x_max` at the reference mechanism of CONVENTIONS §6 (zeta = 0.1), with the given
    /// least determinants; the evaluation keeps its margins when both are ≥ 0.05.
    fn designed(xi_x_max: f64, min_q: f64, min_m: f64) -> Designed {
        let m = Mechanism::spec_reference([Elbow::Minus; 3]);
        Designed {
            xi_x_max,
            mechanism: m,
            mode: Mode {
                elbow_class: 0,
                signs: Signs {
                    det_q: -1,
                    det_m: 1,
                },
            },
            bounds: Bounds {
                pointwise: Some(20.0),
                continuity: Some(30.0),
                surface: Some(31.5),
                rings: Vec::new(),
                stopped_early: false,
            },
            field_rate: 2.5,
            surface_rate: 2.5,
            rate_curve: Vec::new(),
            field: Field::constant_torsion(1.0, 2, Field::uniform_knots(xi_x_max, 3)).unwrap(),
            evaluation: WorkspaceEvaluation {
                resolution: Resolution { n_x: 2, n_z: 4 },
                xi_x_max,
                max_error_index: extremum(33.0),
                grid_max_error_index: Some(32.5),
                refinement_change: Some(0.001),
                refinement_levels: 1,
                min_abs_det_q: extremum(min_q),
                min_abs_det_m: extremum(min_m),
                min_limb_measure: Some(0.3),
                min_elbow_measure: Some(0.3),
                min_joint_slack: None,
                unreachable: 0,
                singular: 0,
                det_q_changes_sign: false,
                det_m_changes_sign: false,
                margins_met: min_q >= 0.05 && min_m >= 0.05,
                samples: Vec::new(),
            },
            hardware: None,
            evaluations: 10,
            certificate: None,
        }
    }

    fn outcome(spec_met: bool, design: Option<Designed>, largest: f64) -> DesignOutcome {
        DesignOutcome::new(spec_met, design, largest, Vec::new())
    }

    fn spec(xi_x_max: f64) -> Spec {
        Spec {
            xi_x_max,
            zeta: 0.1,
            ..Spec::default()
        }
    }

    #[test]
    fn met_carries_the_delivered_numbers_and_the_request() {
        let v = verdict(
            &outcome(true, Some(designed(0.8, 0.07, 0.06)), 0.8),
            &spec(0.8),
        );
        assert!(v.is_met());
        assert_eq!(
            v.request,
            Request {
                xi_x_max: 0.8,
                zeta: ZetaRequest::Fixed(0.1),
                margins: Margins::default(),
                max_torsion_rate: Spec::default().max_torsion_rate,
                hardware: Hardware::default(),
            }
        );
        assert_eq!(
            v.finding,
            Finding::Met(MetDesign {
                field: FieldKind::Torsion,
                xi_x_max: 0.8,
                zeta: 0.1,
                max_error_index: Some(33.0),
                surface_bound: Some(31.5),
                surface_rate: 2.5,
                certification: Certification::NotRun,
            })
        );
    }

    #[test]
    fn met_without_a_design_is_not_met() {
        // `spec_met` with nothing delivered cannot be shown to hold: it is not met.
        let v = verdict(&outcome(true, None, 0.8), &spec(0.8));
        assert!(!v.is_met());
        assert!(matches!(
            v.finding,
            Finding::NotReached(Shortfall {
                delivered: None,
                ..
            })
        ));
    }

    #[test]
    fn a_design_at_the_request_that_is_not_met_misses_a_margin() {
        let v = verdict(
            &outcome(false, Some(designed(0.8, 0.03, 0.06)), 0.8),
            &spec(0.8),
        );
        assert!(!v.is_met());
        assert_eq!(
            v.finding,
            Finding::MarginMissed(MarginMiss {
                zeta: 0.1,
                surface_bound: Some(31.5),
                min_abs_det_q: Some(0.03),
                min_abs_det_m: Some(0.06),
                joints_in_range: None,
                hardware: None,
                counter_example: None,
            })
        );
    }

    #[test]
    fn not_reached_names_the_reach_the_free_zeta_and_the_alternative() {
        let free = |finding: ZetaFinding, alt: Option<Alternative>| DesignOutcome {
            best_zeta: Some(finding),
            alternative: alt.map(Box::new),
            ..outcome(false, Some(designed(1.2, 0.07, 0.06)), 1.2)
        };
        let falls_short = ZetaFinding {
            zeta: 0.19,
            feasible: false,
            surface_bound: None,
            reach: 1.28,
        };
        let alternative = |xi: f64, q: f64, met: bool| Alternative {
            spec_met: met,
            design: designed(xi, q, 0.06),
        };
        let s = spec(1.3);
        let alt_of = |o: &DesignOutcome| match verdict(o, &s).finding {
            Finding::NotReached(n) => n.alternative.map(|a| a.status),
            f => panic!("not reached expected: {f:?}"),
        };
        // The default run's shape: a lower inclination delivered, zeta free falls short, its
        // design at its own reach keeps the margins.
        let o = free(falls_short.clone(), Some(alternative(1.25, 0.07, false)));
        let v = verdict(&o, &s);
        assert!(!v.is_met());
        assert_eq!(
            v.finding,
            Finding::NotReached(Shortfall {
                largest_feasible_xi_x_max: 1.2,
                delivered: Some(Delivered {
                    xi_x_max: 1.2,
                    zeta: 0.1,
                    hardware: None,
                }),
                free_zeta: FreeZeta::FallsShort {
                    zeta: 0.19,
                    reach: 1.28
                },
                alternative: Some(AlternativeVerdict {
                    xi_x_max: 1.25,
                    zeta: 0.1,
                    status: AlternativeStatus::MarginsMetBelowRequest,
                }),
                joint_ranges: None,
            })
        );
        assert_eq!(
            alt_of(&free(
                falls_short.clone(),
                Some(alternative(1.25, 0.01, false))
            )),
            Some(AlternativeStatus::MarginMissed)
        );
        assert_eq!(alt_of(&free(falls_short, None)), None);
        // Freeing zeta reaches the request, and its design meets the spec.
        let reaches = ZetaFinding {
            zeta: 0.3,
            feasible: true,
            surface_bound: Some(40.0),
            reach: 1.3,
        };
        let o = free(reaches, Some(alternative(1.3, 0.07, true)));
        match verdict(&o, &s).finding {
            Finding::NotReached(n) => {
                assert_eq!(
                    n.free_zeta,
                    FreeZeta::Reaches {
                        zeta: 0.3,
                        surface_bound: Some(40.0)
                    }
                );
                assert_eq!(
                    n.alternative.map(|a| a.status),
                    Some(AlternativeStatus::Met {
                        max_error_index: Some(33.0)
                    })
                );
            }
            f => panic!("not reached expected: {f:?}"),
        }
        // No search over zeta, nothing delivered, and zeta free in the request.
        let free_spec = Spec {
            zeta_range: Some((-0.3, 0.3)),
            ..spec(1.3)
        };
        let v = verdict(&outcome(false, None, 0.9), &free_spec);
        assert_eq!(
            v.request.zeta,
            ZetaRequest::Free {
                min: -0.3,
                max: 0.3
            }
        );
        assert_eq!(
            v.finding,
            Finding::NotReached(Shortfall {
                largest_feasible_xi_x_max: 0.9,
                delivered: None,
                free_zeta: FreeZeta::NotSearched,
                alternative: None,
                joint_ranges: None,
            })
        );
    }
}
