//! What the batch kernel ([`crate::eval::kernel`]) reports: one pose's outcome ([`Code`]) and
//! record ([`KernelOut`]), and a batch's results as columns ([`Batch`], structure of arrays,
//! stored by the kernel one vector register at a time), with the choice of optional columns
//! ([`Columns`]).
//!
//! These are the kernel's shapes, not the public record of a pose: they hold what the lanes
//! compute (also the measures the design search needs and no front end prints), in the layout
//! the lanes store, with zeros where a number is not reported. The public columns, how each
//! reads from a kernel row and the finiteness rule are declared once in
//! [`crate::eval::schema`].
//!
//! Every number is meaningful only where the pose's code is [`Code::Ok`] (the determinants and
//! least measures also where the limbs passed but a determinant was too small); elsewhere it is
//! zero, never NaN. Units: the index is `ΔEmax/(rp Δθ̄)` (dimensionless, CONVENTIONS §4), the
//! determinants and measures are dimensionless (unit vectors), the reach excess is a length.

/// Outcome code of one pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[repr(u8)]
pub enum Code {
    /// Computed.
    #[default]
    Ok = 0,
    /// A limb cannot reach.
    Unreachable = 1,
    /// Limb singular, or `|det Q|` or `|det M|` below the tolerance.
    Singular = 2,
    /// Non-finite input.
    NotFinite = 3,
}

impl Code {
    /// The code of its number (`0..=3`, as [`Code`]'s discriminants); the low two bits are read.
    #[inline(always)]
    pub(crate) fn from_number(n: usize) -> Code {
        // A table, not a `match`: no branch.
        const CODES: [Code; 4] = [Code::Ok, Code::Unreachable, Code::Singular, Code::NotFinite];
        CODES[n & 3]
    }
}

/// One pose's results as the kernel's lanes give them (a lane of [`Batch`]'s columns). Numbers
/// are meaningful only when `code` is [`Code::Ok`]; the public columns read from it are
/// declared in [`crate::eval::schema::NUMBERS`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct KernelOut {
    /// Outcome.
    pub code: Code,
    /// `ΔEmax/(rp Δθ̄)`.
    pub index: f64,
    /// `det Q`.
    pub det_q: f64,
    /// `det M`.
    pub det_m: f64,
    /// Per-source normalised indices (zero unless requested).
    pub per_source: [f64; 4],
    /// Smallest limb measure `|w1 × w5|`.
    pub min_limb: f64,
    /// Smallest elbow measure `|d2 × d3|`.
    pub min_elbow: f64,
    /// When unreachable: how far `|U2 − U1|` lies outside `[|l2 − l3|, l2 + l3]` (length).
    pub reach_excess: f64,
    /// The least joint slack of the limbs
    /// ([`crate::model::mechanism::JointLimits::limb_slack`]; `≥ 0`: every joint in its
    /// range; `+∞` when the design limits no joint).
    pub joint_slack: f64,
    /// How far the least distance between two bodies not joined by a joint falls short of
    /// `min_clearance` (length, in `[0, min_clearance]`; `0`: every pair keeps it, or the design
    /// keeps no clearance; [`crate::model::mechanism::Bodies`]).
    pub clearance_shortfall: f64,
}

/// One pose's results for every elbow class of [`crate::model::modes::ELBOW_CLASSES`] (the
/// kernel's class evaluation): the elbow-independent ones, and per class the index, the
/// joint slack and the clearance shortfall.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClassOut {
    /// Code, determinants and least measures (index, shares and slack not filled).
    pub out: KernelOut,
    /// The normalised index per class.
    pub index: [f64; 4],
    /// The least joint slack of the limbs per class (as [`KernelOut::joint_slack`]).
    pub joint_slack: [f64; 4],
    /// The clearance shortfall per class (as [`KernelOut::clearance_shortfall`]) where the
    /// class keeps every joint in range (`joint_slack ≥ 0`); where it does not (inadmissible
    /// whatever its clearance), only the bodies of the limbs in range are counted.
    pub clearance_shortfall: [f64; 4],
}

/// The optional columns of a [`Batch`]: code, index, `det Q` and `det M` are always filled.
/// What is not asked for is not computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Columns {
    /// The four per-source shares ([`KernelOut::per_source`]).
    pub per_source: bool,
    /// The least limb and elbow measures, the reach excess, the joint slack and the clearance
    /// shortfall ([`KernelOut::min_limb`], [`KernelOut::min_elbow`],
    /// [`KernelOut::reach_excess`], [`KernelOut::joint_slack`],
    /// [`KernelOut::clearance_shortfall`]).
    pub measures: bool,
}

impl Columns {
    /// Every column.
    pub const ALL: Columns = Columns {
        per_source: true,
        measures: true,
    };
}

/// The results of `len()` poses, one column per quantity (structure of arrays). Columns not
/// asked for ([`Columns`]) are empty; [`Batch::row`] gives one pose's [`KernelOut`] with zeros
/// in them.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Batch {
    /// Outcome per pose.
    pub code: Vec<Code>,
    /// `ΔEmax/(rp Δθ̄)` per pose.
    pub index: Vec<f64>,
    /// `det Q` per pose.
    pub det_q: Vec<f64>,
    /// `det M` per pose.
    pub det_m: Vec<f64>,
    /// Per-source shares, one column per source (empty unless asked for).
    pub per_source: [Vec<f64>; 4],
    /// Least limb measure (empty unless the measures are asked for).
    pub min_limb: Vec<f64>,
    /// Least elbow measure (empty unless the measures are asked for).
    pub min_elbow: Vec<f64>,
    /// Reach excess (empty unless the measures are asked for).
    pub reach_excess: Vec<f64>,
    /// Least joint slack (empty unless the measures are asked for).
    pub joint_slack: Vec<f64>,
    /// Clearance shortfall (empty unless the measures are asked for).
    pub clearance_shortfall: Vec<f64>,
}

impl Batch {
    /// `n` poses' columns, zeroed: the optional ones as `columns` asks.
    pub fn new(n: usize, columns: Columns) -> Self {
        let col = |on: bool| if on { vec![0.0; n] } else { Vec::new() };
        Batch {
            code: vec![Code::Ok; n],
            index: vec![0.0; n],
            det_q: vec![0.0; n],
            det_m: vec![0.0; n],
            per_source: [0, 1, 2, 3].map(|_| col(columns.per_source)),
            min_limb: col(columns.measures),
            min_elbow: col(columns.measures),
            reach_excess: col(columns.measures),
            joint_slack: col(columns.measures),
            clearance_shortfall: col(columns.measures),
        }
    }

    /// Number of poses.
    pub fn len(&self) -> usize {
        self.code.len()
    }

    /// Whether there is no pose.
    pub fn is_empty(&self) -> bool {
        self.code.is_empty()
    }

    /// The optional columns it holds (none for an empty batch).
    pub fn columns(&self) -> Columns {
        Columns {
            per_source: !self.per_source[0].is_empty(),
            measures: !self.min_limb.is_empty(),
        }
    }

    /// Pose `i`'s results (zeros in the columns it does not hold). Panics if `i >= len()`.
    pub fn row(&self, i: usize) -> KernelOut {
        let get = |c: &Vec<f64>| c.get(i).copied().unwrap_or(0.0);
        KernelOut {
            code: self.code[i],
            index: self.index[i],
            det_q: self.det_q[i],
            det_m: self.det_m[i],
            per_source: [0, 1, 2, 3].map(|s| get(&self.per_source[s])),
            min_limb: get(&self.min_limb),
            min_elbow: get(&self.min_elbow),
            reach_excess: get(&self.reach_excess),
            joint_slack: get(&self.joint_slack),
            clearance_shortfall: get(&self.clearance_shortfall),
        }
    }

    /// The columns as slices, to be split into runs ([`BatchMut::split_at`]).
    pub(crate) fn as_mut(&mut self) -> BatchMut<'_> {
        let [s0, s1, s2, s3] = &mut self.per_source;
        BatchMut {
            code: &mut self.code,
            index: &mut self.index,
            det_q: &mut self.det_q,
            det_m: &mut self.det_m,
            per_source: [s0, s1, s2, s3],
            min_limb: &mut self.min_limb,
            min_elbow: &mut self.min_elbow,
            reach_excess: &mut self.reach_excess,
            joint_slack: &mut self.joint_slack,
            clearance_shortfall: &mut self.clearance_shortfall,
        }
    }
}

/// A run of a [`Batch`]'s rows: its columns as slices (the optional ones empty when the batch
/// does not hold them). Front ends that own their arrays (the Python package's NumPy columns)
/// lend them with [`BatchMut::try_new`], so that the kernel writes into them directly.
#[derive(Debug)]
pub struct BatchMut<'a> {
    pub(crate) code: &'a mut [Code],
    pub(crate) index: &'a mut [f64],
    pub(crate) det_q: &'a mut [f64],
    pub(crate) det_m: &'a mut [f64],
    pub(crate) per_source: [&'a mut [f64]; 4],
    pub(crate) min_limb: &'a mut [f64],
    pub(crate) min_elbow: &'a mut [f64],
    pub(crate) reach_excess: &'a mut [f64],
    pub(crate) joint_slack: &'a mut [f64],
    pub(crate) clearance_shortfall: &'a mut [f64],
}

/// One of the `f64` columns the kernel stores (a field of [`Batch`] and of [`BatchMut`]): the
/// typed name by which a front end lends its own array for it ([`BatchMut::try_new_with`]) and
/// the schema says which public column it is ([`crate::eval::schema::Column::stored`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stored {
    /// [`KernelOut::index`].
    Index,
    /// [`KernelOut::det_q`].
    DetQ,
    /// [`KernelOut::det_m`].
    DetM,
    /// [`KernelOut::per_source`] of source `0..4`.
    PerSource(usize),
    /// [`KernelOut::min_limb`].
    MinLimb,
    /// [`KernelOut::min_elbow`].
    MinElbow,
    /// [`KernelOut::reach_excess`].
    ReachExcess,
    /// [`KernelOut::joint_slack`].
    JointSlack,
    /// [`KernelOut::clearance_shortfall`].
    ClearanceShortfall,
}

impl Stored {
    /// Every stored column, in the order of [`Self::number`].
    pub const ALL: [Stored; 12] = [
        Stored::Index,
        Stored::DetQ,
        Stored::DetM,
        Stored::PerSource(0),
        Stored::PerSource(1),
        Stored::PerSource(2),
        Stored::PerSource(3),
        Stored::MinLimb,
        Stored::MinElbow,
        Stored::ReachExcess,
        Stored::JointSlack,
        Stored::ClearanceShortfall,
    ];

    /// Its place in [`Self::ALL`].
    pub fn number(self) -> usize {
        match self {
            Stored::Index => 0,
            Stored::DetQ => 1,
            Stored::DetM => 2,
            Stored::PerSource(s) => 3 + s.min(3),
            Stored::MinLimb => 7,
            Stored::MinElbow => 8,
            Stored::ReachExcess => 9,
            Stored::JointSlack => 10,
            Stored::ClearanceShortfall => 11,
        }
    }

    /// Whether it is one of the five measure columns (least limb and elbow measures, reach
    /// excess, joint slack, clearance shortfall), which [`BatchMut::try_new`] takes all or none.
    pub fn is_measure(self) -> bool {
        matches!(
            self,
            Stored::MinLimb
                | Stored::MinElbow
                | Stored::ReachExcess
                | Stored::JointSlack
                | Stored::ClearanceShortfall
        )
    }
}

/// `s` split at `mid`, an empty column staying empty on both sides.
fn split<T>(s: &mut [T], mid: usize) -> (&mut [T], &mut [T]) {
    if s.is_empty() {
        (&mut [], &mut [])
    } else {
        s.split_at_mut(mid)
    }
}

impl<'a> BatchMut<'a> {
    /// Rows over borrowed columns: `code`, `index`, `det_q` and `det_m` of one length `n`; the
    /// four per-source columns all of length `n` or all empty; the five measure columns
    /// (`min_limb`, `min_elbow`, `reach_excess`, `joint_slack`, `clearance_shortfall`) likewise.
    /// None when the lengths do not fit that.
    #[allow(clippy::too_many_arguments)]
    pub fn try_new(
        code: &'a mut [Code],
        index: &'a mut [f64],
        det_q: &'a mut [f64],
        det_m: &'a mut [f64],
        per_source: [&'a mut [f64]; 4],
        min_limb: &'a mut [f64],
        min_elbow: &'a mut [f64],
        reach_excess: &'a mut [f64],
        joint_slack: &'a mut [f64],
        clearance_shortfall: &'a mut [f64],
    ) -> Option<Self> {
        let n = code.len();
        let all_or_none =
            |cols: &[usize]| cols.iter().all(|l| *l == n) || cols.iter().all(|l| *l == 0);
        let measures = [
            min_limb.len(),
            min_elbow.len(),
            reach_excess.len(),
            joint_slack.len(),
            clearance_shortfall.len(),
        ];
        let fits = [index.len(), det_q.len(), det_m.len()]
            .iter()
            .all(|l| *l == n)
            && all_or_none(&per_source.each_ref().map(|c| c.len()))
            && all_or_none(&measures);
        fits.then_some(BatchMut {
            code,
            index,
            det_q,
            det_m,
            per_source,
            min_limb,
            min_elbow,
            reach_excess,
            joint_slack,
            clearance_shortfall,
        })
    }

    /// [`Self::try_new`] with each `f64` column lent by `column` (called once per
    /// [`Stored::ALL`], in order).
    pub fn try_new_with(
        code: &'a mut [Code],
        mut column: impl FnMut(Stored) -> &'a mut [f64],
    ) -> Option<Self> {
        let [index, det_q, det_m, s0, s1, s2, s3, min_limb, min_elbow, reach, slack, short] =
            Stored::ALL.map(&mut column);
        Self::try_new(
            code,
            index,
            det_q,
            det_m,
            [s0, s1, s2, s3],
            min_limb,
            min_elbow,
            reach,
            slack,
            short,
        )
    }

    /// The same rows, borrowed again (to evaluate into and read afterwards).
    pub fn reborrow(&mut self) -> BatchMut<'_> {
        let [s0, s1, s2, s3] = &mut self.per_source;
        BatchMut {
            code: self.code,
            index: self.index,
            det_q: self.det_q,
            det_m: self.det_m,
            per_source: [s0, s1, s2, s3],
            min_limb: self.min_limb,
            min_elbow: self.min_elbow,
            reach_excess: self.reach_excess,
            joint_slack: self.joint_slack,
            clearance_shortfall: self.clearance_shortfall,
        }
    }

    /// The codes.
    pub fn code(&self) -> &[Code] {
        self.code
    }

    /// A stored column (empty when not held).
    pub fn column(&self, s: Stored) -> &[f64] {
        match s {
            Stored::Index => self.index,
            Stored::DetQ => self.det_q,
            Stored::DetM => self.det_m,
            Stored::PerSource(k) => self.per_source[k.min(3)],
            Stored::MinLimb => self.min_limb,
            Stored::MinElbow => self.min_elbow,
            Stored::ReachExcess => self.reach_excess,
            Stored::JointSlack => self.joint_slack,
            Stored::ClearanceShortfall => self.clearance_shortfall,
        }
    }

    /// Row `i` (zeros in the columns not held), as [`Batch::row`]. Panics if `i >= len()`.
    pub fn row(&self, i: usize) -> KernelOut {
        let get = |s: Stored| self.column(s).get(i).copied().unwrap_or(0.0);
        KernelOut {
            code: self.code[i],
            index: self.index[i],
            det_q: self.det_q[i],
            det_m: self.det_m[i],
            per_source: [0, 1, 2, 3].map(|k| get(Stored::PerSource(k))),
            min_limb: get(Stored::MinLimb),
            min_elbow: get(Stored::MinElbow),
            reach_excess: get(Stored::ReachExcess),
            joint_slack: get(Stored::JointSlack),
            clearance_shortfall: get(Stored::ClearanceShortfall),
        }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.code.len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.code.is_empty()
    }

    /// The optional columns held.
    pub fn columns(&self) -> Columns {
        Columns {
            per_source: !self.per_source[0].is_empty(),
            measures: !self.min_limb.is_empty(),
        }
    }

    /// Rows `..mid` and `mid..`.
    pub(crate) fn split_at(self, mid: usize) -> (BatchMut<'a>, BatchMut<'a>) {
        let (c0, c1) = self.code.split_at_mut(mid);
        let (i0, i1) = self.index.split_at_mut(mid);
        let (q0, q1) = self.det_q.split_at_mut(mid);
        let (m0, m1) = self.det_m.split_at_mut(mid);
        let [p0, p1, p2, p3] = self.per_source;
        let ((a0, a1), (b0, b1)) = (split(p0, mid), split(p1, mid));
        let ((d0, d1), (e0, e1)) = (split(p2, mid), split(p3, mid));
        let (l0, l1) = split(self.min_limb, mid);
        let (w0, w1) = split(self.min_elbow, mid);
        let (r0, r1) = split(self.reach_excess, mid);
        let (j0, j1) = split(self.joint_slack, mid);
        let (s0, s1) = split(self.clearance_shortfall, mid);
        (
            BatchMut {
                code: c0,
                index: i0,
                det_q: q0,
                det_m: m0,
                per_source: [a0, b0, d0, e0],
                min_limb: l0,
                min_elbow: w0,
                reach_excess: r0,
                joint_slack: j0,
                clearance_shortfall: s0,
            },
            BatchMut {
                code: c1,
                index: i1,
                det_q: q1,
                det_m: m1,
                per_source: [a1, b1, d1, e1],
                min_limb: l1,
                min_elbow: w1,
                reach_excess: r1,
                joint_slack: j1,
                clearance_shortfall: s1,
            },
        )
    }

    /// Consecutive runs of `size` rows (the last shorter).
    pub(crate) fn chunks(self, size: usize) -> Vec<BatchMut<'a>> {
        let mut runs = Vec::with_capacity(self.len().div_ceil(size.max(1)));
        let mut rest = self;
        while rest.len() > size {
            let (head, tail) = rest.split_at(size);
            runs.push(head);
            rest = tail;
        }
        runs.push(rest);
        runs
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs cover the rows in order, each column split alike (empty ones stay empty), and a
    /// row reads back what was written through its run.
    #[test]
    fn runs_cover_the_rows_and_rows_read_back() {
        for columns in [Columns::default(), Columns::ALL] {
            let n = 10;
            let mut b = Batch::new(n, columns);
            let runs = b.as_mut().chunks(4);
            assert_eq!(runs.iter().map(|r| r.len()).collect::<Vec<_>>(), [4, 4, 2]);
            for (c, r) in runs.into_iter().enumerate() {
                for j in 0..r.len() {
                    let i = (c * 4 + j) as f64;
                    r.index[j] = i;
                    r.det_q[j] = -i;
                    r.code[j] = Code::from_number(c * 4 + j);
                    if columns.measures {
                        r.reach_excess[j] = 2.0 * i;
                    }
                    if columns.per_source {
                        r.per_source[3][j] = 3.0 * i;
                    }
                }
                assert_eq!(r.min_limb.len(), if columns.measures { r.len() } else { 0 });
            }
            assert_eq!(b.columns(), columns);
            for i in 0..n {
                let row = b.row(i);
                let x = i as f64;
                assert_eq!(
                    (row.index, row.det_q, row.code),
                    (x, -x, Code::from_number(i))
                );
                let m = if columns.measures { 2.0 * x } else { 0.0 };
                let s = if columns.per_source { 3.0 * x } else { 0.0 };
                assert_eq!((row.reach_excess, row.per_source[3]), (m, s));
            }
        }
    }
}
