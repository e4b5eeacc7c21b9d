//! The declared columns of one pose's result: the one list from which every tabular front end
//! follows (the batch CSV of `uru3 eval --poses` and `--grid`, the NumPy arrays of the Python
//! package's `evaluate` and its type stub), and the finiteness rule of a kernel row.
//!
//! A pose's result is a status, the numbers of [`NUMBERS`] (each meaningful only where the
//! status is `ok`) and, where it is not, a reason. Each [`Column`] says how to read its number
//! from both paths that compute one: the batch kernel's row ([`KernelOut`], for the poses it
//! decides ok) and the scalar path's record ([`PoseEvaluation`], for every other pose and for
//! `eval --pose`). A column derived from others (as `det_jx` from `det_q` and `det_m`) is
//! declared here alone; one the kernel must compute in its lanes also needs its lane value in
//! [`crate::eval::kernel`] and its field in [`crate::eval::batch`].

use crate::eval::batch::{KernelOut, Stored};
use crate::eval::report::PoseEvaluation;

/// The unit of a column's numbers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unit {
    /// A pure number: the normalised index and its shares (CONVENTIONS §4), the determinants
    /// and measures of unit vectors.
    Dimensionless,
    /// The design's length unit.
    Length,
    /// Radians.
    Radian,
}

impl Unit {
    /// As the docs write it: `1`, `length` or `rad`.
    pub const fn as_str(self) -> &'static str {
        match self {
            Unit::Dimensionless => "1",
            Unit::Length => "length",
            Unit::Radian => "rad",
        }
    }
}

/// One number column of a pose's result.
#[derive(Debug, Clone, Copy)]
pub struct Column {
    /// Its name: the CSV header's and the Python dict's key.
    pub name: &'static str,
    /// Its unit.
    pub unit: Unit,
    /// What it is, in a line.
    pub doc: &'static str,
    /// Its number in a kernel row decided ok.
    pub of_row: fn(&KernelOut) -> f64,
    /// Its number in a scalar-path record (`None` where not computed).
    pub of_evaluation: fn(&PoseEvaluation) -> Option<f64>,
    /// The kernel column it is, which a front end's array can lend to the kernel to be written
    /// in place; `None` for a column derived from others, which a front end fills from the row
    /// with [`Self::of_row`].
    pub stored: Option<Stored>,
}

/// The number columns of a pose's result, in their order in every front end.
pub const NUMBERS: &[Column] = &[
    Column {
        name: "error_index",
        unit: Unit::Dimensionless,
        doc: "the normalised uncompensatable error index ΔEmax/(rp Δθ̄)",
        of_row: |k| k.index,
        of_evaluation: |e| e.error_index,
        stored: Some(Stored::Index),
    },
    Column {
        name: "det_q",
        unit: Unit::Dimensionless,
        doc: "det Q",
        of_row: |k| k.det_q,
        of_evaluation: |e| e.det_q,
        stored: Some(Stored::DetQ),
    },
    Column {
        name: "det_m",
        unit: Unit::Dimensionless,
        doc: "det M",
        of_row: |k| k.det_m,
        of_evaluation: |e| e.det_m,
        stored: Some(Stored::DetM),
    },
    Column {
        name: "e1",
        unit: Unit::Dimensionless,
        doc: "the index's share of error source 1",
        of_row: |k| k.per_source[0],
        of_evaluation: |e| e.per_source.map(|p| p[0]),
        stored: Some(Stored::PerSource(0)),
    },
    Column {
        name: "e2",
        unit: Unit::Dimensionless,
        doc: "the index's share of error source 2",
        of_row: |k| k.per_source[1],
        of_evaluation: |e| e.per_source.map(|p| p[1]),
        stored: Some(Stored::PerSource(1)),
    },
    Column {
        name: "e3",
        unit: Unit::Dimensionless,
        doc: "the index's share of error source 3",
        of_row: |k| k.per_source[2],
        of_evaluation: |e| e.per_source.map(|p| p[2]),
        stored: Some(Stored::PerSource(2)),
    },
    Column {
        name: "e4",
        unit: Unit::Dimensionless,
        doc: "the index's share of error source 4",
        of_row: |k| k.per_source[3],
        of_evaluation: |e| e.per_source.map(|p| p[3]),
        stored: Some(Stored::PerSource(3)),
    },
    Column {
        name: "det_jx",
        unit: Unit::Dimensionless,
        doc: "det Jx = det Q det M",
        of_row: |k| k.det_q * k.det_m,
        of_evaluation: |e| e.det_jx,
        stored: None,
    },
    Column {
        name: "min_limb_measure",
        unit: Unit::Dimensionless,
        doc: "the least limb measure |w1 × w5|",
        of_row: |k| k.min_limb,
        of_evaluation: |e| e.min_limb_measure,
        stored: Some(Stored::MinLimb),
    },
];

/// The pose's columns, before the status (rad).
pub const POSE: [&str; 3] = ["xi_z", "xi_x", "phi"];
/// The status column (`ok`, `unreachable`, `singular`), after the pose.
pub const STATUS: &str = "status";
/// Why the status is not `ok` (empty when it is), after the numbers.
pub const REASON: &str = "reason";

/// The number of columns of [`CSV_HEADER`].
pub const CSV_LEN: usize = POSE.len() + 1 + NUMBERS.len() + 1;

/// The columns of the batch CSV, in order: the pose, the status, the numbers, the reason.
pub const CSV_HEADER: [&str; CSV_LEN] = {
    let mut h = [""; CSV_LEN];
    let mut i = 0;
    while i < POSE.len() {
        h[i] = POSE[i];
        i += 1;
    }
    h[POSE.len()] = STATUS;
    let mut j = 0;
    while j < NUMBERS.len() {
        h[POSE.len() + 1 + j] = NUMBERS[j].name;
        j += 1;
    }
    h[CSV_LEN - 1] = REASON;
    h
};

/// Whether every number of a kernel row is finite. A row the kernel decided ok that is not
/// takes the scalar path, whose [`crate::eval::report::evaluate_pose`] names it, so that no
/// front end reports NaN or infinity under `ok`: the rule of every path that reads the kernel's
/// rows (the CSV, the server's grid, the Python arrays).
#[inline]
pub fn row_is_finite(k: &KernelOut) -> bool {
    NUMBERS.iter().all(|c| (c.of_row)(k).is_finite())
}

impl KernelOut {
    /// [`row_is_finite`] of this row.
    #[inline]
    pub fn is_finite(&self) -> bool {
        row_is_finite(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The names are distinct and none is a pose, status or reason column.
    #[test]
    fn names_are_distinct() {
        let mut names = CSV_HEADER.to_vec();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), CSV_LEN);
        assert!(CSV_HEADER.iter().all(|n| !n.is_empty()));
    }

    /// A stored column's `of_row` reads the kernel's column it names.
    #[test]
    fn stored_columns_read_their_kernel_column() {
        use crate::eval::batch::{Batch, Columns};
        let mut b = Batch::new(3, Columns::ALL);
        for (k, s) in Stored::ALL.iter().enumerate() {
            let mut code = vec![crate::eval::batch::Code::Ok; 3];
            let mut cols: Vec<Vec<f64>> = Stored::ALL.iter().map(|_| vec![0.0; 3]).collect();
            cols[s.number()][1] = 10.0 + k as f64;
            let mut it = cols.iter_mut();
            let rows =
                crate::eval::batch::BatchMut::try_new_with(&mut code, |_| it.next().unwrap())
                    .unwrap();
            assert_eq!(rows.column(*s)[1], 10.0 + k as f64);
            for c in NUMBERS.iter().filter(|c| c.stored == Some(*s)) {
                assert_eq!((c.of_row)(&rows.row(1)), 10.0 + k as f64, "{}", c.name);
            }
        }
        b.index[0] = 1.0;
        assert_eq!((NUMBERS[0].of_row)(&b.row(0)), 1.0);
    }

    /// The rule covers every number: one that is not finite makes the row not finite.
    #[test]
    fn one_non_finite_number_makes_the_row_not_finite() {
        assert!(row_is_finite(&KernelOut::default()));
        let rows = [
            KernelOut {
                index: f64::NAN,
                ..KernelOut::default()
            },
            KernelOut {
                per_source: [0.0, 0.0, f64::INFINITY, 0.0],
                ..KernelOut::default()
            },
            KernelOut {
                det_q: 1e200,
                det_m: 1e200,
                ..KernelOut::default()
            },
            KernelOut {
                min_limb: f64::NEG_INFINITY,
                ..KernelOut::default()
            },
        ];
        for k in rows {
            assert!(!row_is_finite(&k), "{k:?}");
        }
    }
}
