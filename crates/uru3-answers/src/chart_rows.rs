//! The rows of the tables of `uru3 chart`, typed: one struct per table ([`ChartRow`] for
//! `chart.csv`, [`ReachRow`] for `reach.csv`, [`MarginRow`] for `margin.csv`), its status a
//! [`Status`], its point a [`Key`], the cells that may be empty `Option`s. A row is written by
//! csv's serde serializer, each column in the text it has always had (keys with six decimals,
//! other numbers as the shortest text that reads back to the same `f64`, seconds with three
//! decimals, a number that is not finite as an empty cell; a number read from a table keeps
//! the text it was read as, see [`Num`]), and read from a csv record by
//! [`Row::from_cells`], which checks every cell (type, range, emptiness as the status says) in
//! column order and names the first wrong one; the page code then works on typed fields.
//!
//! The rows are read from [`csv::StringRecord`]s rather than by `csv::Reader::deserialize`:
//! serde reports a cell that does not parse in its own words and before any check that looks
//! at two cells (the status decides which cells are empty), so it cannot name the first wrong
//! cell with messages that say what is wrong with it (`rb_over_rp: 'abc' where the status …
//! leaves it empty`).

use crate::io::input::InputError;
use serde::{Serialize, Serializer};
use std::cmp::Ordering;
use std::f64::consts::{FRAC_PI_2, TAU};
use uru3::design::flow::FlowSettings;
use uru3::design::optimisation::{DesignProblem, Goal, Spec};
use uru3::io::spec_file::BUDGET_RANGE;
use uru3::io::toml_text::excerpt;
use uru3::model::mechanism::shown;
mod cells;
pub use cells::Cells;
mod design;
use design::check_design;

/// A cell's text as a message shows it: escaped and cut short (a cell may be 1 MiB long).
fn echo(t: &str) -> String {
    excerpt(t, 40)
}

/// Columns of `chart.csv`, in order (the field names of [`ChartRow`]).
pub const CHART_HEADER: [&str; 20] = [
    "xi_x_max",
    "zeta",
    "status",
    "rb_over_rp",
    "psi",
    "l2_over_rp",
    "l3_over_rp",
    "max_error_index",
    "lower_bound",
    "continuity_bound",
    "surface_bound",
    "field_max_torsion_rate",
    "min_abs_det_q",
    "min_abs_det_m",
    "min_limb_measure",
    "largest_feasible_xi_x_max",
    "elbow",
    "seed",
    "budget",
    "seconds",
];

/// Columns of `reach.csv`, in order (the field names of [`ReachRow`]).
pub const REACH_HEADER: [&str; 9] = [
    "zeta",
    "largest_feasible_xi_x_max",
    "max_error_index",
    "lower_bound",
    "continuity_bound",
    "surface_bound",
    "seed",
    "budget",
    "seconds",
];

/// Columns of `margin.csv`, in order (the field names of [`MarginRow`]).
pub const MARGIN_HEADER: [&str; 9] = [
    "margin",
    "largest_xi_x_max_fixed_zeta",
    "largest_xi_x_max_free_zeta",
    "best_zeta",
    "zeta",
    "max_torsion_rate",
    "seed",
    "budget",
    "seconds",
];

/// The highest inclination the reach charts look at (rad).
pub const REACH_LIMIT: f64 = 1.5;

/// Largest magnitude accepted in a number column: far beyond any value the chart computes
/// (indices, ratios, angles in rad, seconds), small enough that the charts' axis arithmetic
/// stays finite.
const MAX_MAGNITUDE: f64 = 1e12;

/// Largest singularity measure: `|det Q|` and `|det M|` are determinants of three unit
/// vectors (at most 1 by Hadamard's inequality) and a limb measure is `|w1 × w5|` of two unit
/// vectors.
const MAX_MEASURE: f64 = 1.0;

/// The three tables `uru3 chart` writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// One optimum design per (`xi_x_max`, `zeta`): `chart.csv`.
    Chart,
    /// The largest feasible inclination against `zeta`: `reach.csv`.
    Reach,
    /// The largest feasible inclination against the margin: `margin.csv`.
    Margin,
}

impl Kind {
    pub const ALL: [Kind; 3] = [Kind::Chart, Kind::Reach, Kind::Margin];

    pub fn file(self) -> &'static str {
        match self {
            Kind::Chart => "chart.csv",
            Kind::Reach => "reach.csv",
            Kind::Margin => "margin.csv",
        }
    }

    pub fn header(self) -> &'static [&'static str] {
        match self {
            Kind::Chart => &CHART_HEADER,
            Kind::Reach => &REACH_HEADER,
            Kind::Margin => &MARGIN_HEADER,
        }
    }

    /// The record of the spec its rows were computed with (`uru3 chart`'s record), beside it.
    pub fn record_file(self) -> &'static str {
        match self {
            Kind::Chart => "chart.spec.json",
            Kind::Reach => "reach.spec.json",
            Kind::Margin => "margin.spec.json",
        }
    }

    /// Leading columns that identify a point.
    pub fn key_cols(self) -> usize {
        match self {
            Kind::Chart => 2,
            Kind::Reach | Kind::Margin => 1,
        }
    }

    /// Every file a run of this kind writes in its folder (the table first, its record
    /// second).
    pub fn outputs(self) -> &'static [&'static str] {
        match self {
            Kind::Chart => &[
                "chart.csv",
                "chart.spec.json",
                "max_error_index.svg",
                "continuity_bound.svg",
                "surface_bound.svg",
                "rb_over_rp.svg",
                "psi.svg",
                "l2_over_rp.svg",
                "largest_feasible.svg",
                "chart.html",
            ],
            Kind::Reach => &[
                "reach.csv",
                "reach.spec.json",
                "reach.svg",
                "reach_error.svg",
                "reach.html",
            ],
            Kind::Margin => &[
                "margin.csv",
                "margin.spec.json",
                "margin.svg",
                "margin.html",
            ],
        }
    }
}

/// The text of a key coordinate in a table: six decimals.
pub fn key_text(x: f64) -> String {
    format!("{x:.6}")
}

/// The text of a number cell: the shortest text that reads back to the same `f64`; empty for
/// nothing computed or a number that is not finite.
pub fn num_text(v: Option<f64>) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:?}"),
        _ => String::new(),
    }
}

/// A key coordinate of a point (rad; the margin chart's margin is dimensionless), held at the
/// six decimals of its text in the table, so that `0.6` and `0.600000` are one point. Ordered
/// by [`f64::total_cmp`] (the order of the table's rows).
#[derive(Debug, Clone, Copy)]
pub struct Key(f64);

impl Key {
    /// The key of a coordinate: the number its six-decimal text reads as.
    pub fn new(x: f64) -> Key {
        Key(key_text(x).parse().unwrap_or(x))
    }

    /// The coordinate, at six decimals.
    pub fn value(self) -> f64 {
        self.0
    }

    /// The key's text in the table.
    pub fn text(self) -> String {
        key_text(self.0)
    }
}

impl PartialEq for Key {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other).is_eq()
    }
}

impl Eq for Key {}

impl PartialOrd for Key {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Key {
    fn cmp(&self, other: &Self) -> Ordering {
        self.0.total_cmp(&other.0)
    }
}

impl Serialize for Key {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.text())
    }
}

/// A number cell that always holds a value (see [`num_text`]).
fn num<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(&num_text(Some(*v)))
}

/// A number cell (an `Option<Num>` where the cell may be empty): its value, and its text in
/// the table. A number computed now is written as [`num_text`] says (measured seconds with
/// three decimals); one read from a table keeps the text it was read as, so that a reused row
/// is written back byte for byte and two rows are compared as written (only keys, settings
/// and whole numbers are rewritten canonically).
#[derive(Debug, Clone, PartialEq)]
pub struct Num {
    value: f64,
    text: String,
}

impl Num {
    /// A number computed now.
    pub fn new(value: f64) -> Num {
        Num {
            value,
            text: num_text(Some(value)),
        }
    }

    /// Seconds measured now, written with three decimals.
    pub fn seconds(value: f64) -> Num {
        Num {
            value,
            text: format!("{value:.3}"),
        }
    }

    pub fn value(&self) -> f64 {
        self.value
    }

    /// The number's text in the table.
    pub fn text(&self) -> &str {
        &self.text
    }
}

impl Serialize for Num {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.text)
    }
}

/// The value of a cell that may be empty.
pub fn value(n: &Option<Num>) -> Option<f64> {
    n.as_ref().map(Num::value)
}

/// The text of a cell that may be empty.
pub fn cell_text(n: &Option<Num>) -> &str {
    n.as_ref().map_or("", Num::text)
}

/// The outcome of a chart point (`chart.csv`'s `status` column).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Status {
    /// `ok`: the fitted field keeps every margin.
    Ok,
    /// `field misses a margin`: a design whose fitted field misses a margin.
    Misses,
    /// `no continuous singularity-free field`: no design.
    NoField,
    /// `no design: …`: the design flow failed with this error (its commas written as `;`).
    NoDesign(String),
}

impl Status {
    const OK: &'static str = "ok";
    const MISSES: &'static str = "field misses a margin";
    const NO_FIELD: &'static str = "no continuous singularity-free field";
    const NO_DESIGN: &'static str = "no design: ";

    /// The status of a point whose design flow failed with `error`.
    pub fn no_design(error: impl std::fmt::Display) -> Status {
        Status::NoDesign(error.to_string().replace(',', ";"))
    }

    /// The status as written in the table.
    pub fn text(&self) -> String {
        match self {
            Status::Ok => Self::OK.into(),
            Status::Misses => Self::MISSES.into(),
            Status::NoField => Self::NO_FIELD.into(),
            Status::NoDesign(e) => format!("{}{e}", Self::NO_DESIGN),
        }
    }

    /// The status a table's text says, if it is one the chart writes.
    pub fn parse(text: &str) -> Option<Status> {
        match text {
            Self::OK => Some(Status::Ok),
            Self::MISSES => Some(Status::Misses),
            Self::NO_FIELD => Some(Status::NoField),
            t => t
                .strip_prefix(Self::NO_DESIGN)
                .map(|e| Status::NoDesign(e.into())),
        }
    }

    /// Whether the point has a design (its design columns are filled).
    pub fn designed(&self) -> bool {
        matches!(self, Status::Ok | Status::Misses)
    }
}

impl Serialize for Status {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.text())
    }
}

/// The elbow signs of a design's three limbs, `true` for `+` (written `+-+`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Elbows(pub [bool; 3]);

impl Serialize for Elbows {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let text: String = self.0.iter().map(|&p| if p { '+' } else { '-' }).collect();
        s.serialize_str(&text)
    }
}

/// The settings a chart or reach row was computed with.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunSettings {
    pub seed: u64,
    pub budget: u64,
}

/// The settings a margin row was computed with.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MarginSettings {
    /// The fixed `zeta` (rad).
    pub zeta: Key,
    /// The torsion rate limit of the field (rad per rad).
    #[serde(serialize_with = "num")]
    pub max_torsion_rate: f64,
    pub seed: u64,
    pub budget: u64,
}

/// One row of `chart.csv`: the optimum design of one (`xi_x_max`, `zeta`) point. Lengths are
/// in units of `rp`, angles in rad, indices normalised (`ΔEmax/(rp·Δθ̄)`); the design columns
/// are empty unless the status has a design.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChartRow {
    pub xi_x_max: Key,
    pub zeta: Key,
    pub status: Status,
    pub rb_over_rp: Option<Num>,
    pub psi: Option<Num>,
    pub l2_over_rp: Option<Num>,
    pub l3_over_rp: Option<Num>,
    pub max_error_index: Option<Num>,
    pub lower_bound: Option<Num>,
    pub continuity_bound: Option<Num>,
    pub surface_bound: Option<Num>,
    pub field_max_torsion_rate: Option<Num>,
    pub min_abs_det_q: Option<Num>,
    pub min_abs_det_m: Option<Num>,
    pub min_limb_measure: Option<Num>,
    /// How far a continuous field reaches (rad): the point's own `xi_x_max` when it has a design.
    pub largest_feasible_xi_x_max: Num,
    pub elbow: Option<Elbows>,
    pub seed: u64,
    pub budget: u64,
    pub seconds: Num,
}

/// One row of `reach.csv`: how far a continuous field reaches at one `zeta` (rad), and the
/// indices of the optimum design there (empty where nothing was found).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReachRow {
    pub zeta: Key,
    pub largest_feasible_xi_x_max: Num,
    pub max_error_index: Option<Num>,
    pub lower_bound: Option<Num>,
    pub continuity_bound: Option<Num>,
    pub surface_bound: Option<Num>,
    pub seed: u64,
    pub budget: u64,
    pub seconds: Num,
}

/// One row of `margin.csv`: with every singularity margin set to `margin` (dimensionless), the
/// largest inclination (rad) at the fixed `zeta` and with `zeta` free, and the free design's
/// `zeta` (empty where no design was found).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MarginRow {
    pub margin: Key,
    pub largest_xi_x_max_fixed_zeta: Option<Num>,
    pub largest_xi_x_max_free_zeta: Option<Num>,
    pub best_zeta: Option<Num>,
    pub zeta: Key,
    #[serde(serialize_with = "num")]
    pub max_torsion_rate: f64,
    pub seed: u64,
    pub budget: u64,
    pub seconds: Num,
}

/// A row of one of the chart's tables.
pub trait Row: Serialize + Clone {
    /// The table the row belongs to.
    const KIND: Kind;
    /// What identifies the row's point.
    type Key: Ord + Clone;
    /// The settings the row was computed with (they must agree across a table).
    type Settings: PartialEq + Serialize;
    fn key(&self) -> Self::Key;
    fn settings(&self) -> Self::Settings;
    /// The row of a record's cells, every cell checked: its type and range, the orderings
    /// between its columns, and, given the spec the row was computed with (`spec`: the run's
    /// when resuming, the table's record when merging), the ranges that spec allows.
    fn from_cells(c: &Cells, spec: Option<&Spec>) -> Result<Self, InputError>;
}

impl Row for ChartRow {
    const KIND: Kind = Kind::Chart;
    type Key = (Key, Key);
    type Settings = RunSettings;

    fn key(&self) -> (Key, Key) {
        (self.xi_x_max, self.zeta)
    }

    fn settings(&self) -> RunSettings {
        RunSettings {
            seed: self.seed,
            budget: self.budget,
        }
    }

    fn from_cells(c: &Cells, spec: Option<&Spec>) -> Result<Self, InputError> {
        let m = MAX_MAGNITUDE;
        let xi = c.key(0, 0.0, FRAC_PI_2, false)?;
        let zeta = Key::new(c.key(1, -FRAC_PI_2, FRAC_PI_2, false)?);
        let Some(status) = Status::parse(c.text(2)) else {
            return Err(c.err(
                2,
                &format!(
                    "unknown status '{}' (expected '{}', '{}', '{}' or '{}…')",
                    echo(c.text(2)),
                    Status::OK,
                    Status::MISSES,
                    Status::NO_FIELD,
                    Status::NO_DESIGN
                ),
            ));
        };
        let mut design: [Option<Num>; 12] = Default::default();
        let (largest, elbow);
        if status.designed() {
            for col in [3, 5, 6] {
                design[col - 3] = Some(c.number(col, f64::MIN_POSITIVE, m)?);
            }
            design[1] = Some(c.number(4, -TAU, TAU)?);
            for col in [7, 8, 9, 10] {
                design[col - 3] = c.opt(col, 0.0, m)?;
            }
            for col in [12, 13, 14] {
                design[col - 3] = c.opt(col, 0.0, MAX_MEASURE)?;
            }
            design[8] = Some(c.number(11, 0.0, m)?);
            largest = c.number(15, 0.0, FRAC_PI_2)?;
            if Key::new(largest.value) != Key::new(xi) {
                return Err(c.err(
                    15,
                    &format!(
                        "{} where the status '{}' says the point's own xi_x_max {} is reached",
                        shown(largest.value),
                        echo(c.text(2)),
                        shown(xi)
                    ),
                ));
            }
            let e = c.text(16);
            if e.len() != 3 || !e.chars().all(|ch| ch == '+' || ch == '-') {
                return Err(c.err(16, &format!("'{}' is not three signs (+ or -)", echo(e))));
            }
            let b = e.as_bytes();
            elbow = Some(Elbows([b[0] == b'+', b[1] == b'+', b[2] == b'+']));
        } else {
            let why = format!("the status '{}' leaves it empty", c.text(2));
            for col in (3..=14).chain([16]) {
                c.empty(col, &why)?;
            }
            largest = c.number(15, 0.0, FRAC_PI_2)?;
            if largest.value > xi {
                return Err(c.err(
                    15,
                    &format!(
                        "{} is above the point's own xi_x_max {} (a reach is at most the inclination asked for)",
                        shown(largest.value),
                        shown(xi)
                    ),
                ));
            }
            elbow = None;
        }
        if status.designed() {
            // pointwise ≤ ring-wise on the one fine grid of the reported bounds.
            c.ordered(8, &design[5], 9, &design[6])?;
            if let Some(spec) = spec {
                check_design(c, spec, xi, zeta.value(), &status, &design)?;
            }
        }
        let (seed, budget, seconds) = c.tail(17)?;
        let [rb_over_rp, psi, l2_over_rp, l3_over_rp, max_error_index, lower_bound, continuity_bound, surface_bound, field_max_torsion_rate, min_abs_det_q, min_abs_det_m, min_limb_measure] =
            design;
        Ok(ChartRow {
            xi_x_max: Key::new(xi),
            zeta,
            status,
            rb_over_rp,
            psi,
            l2_over_rp,
            l3_over_rp,
            max_error_index,
            lower_bound,
            continuity_bound,
            surface_bound,
            field_max_torsion_rate,
            min_abs_det_q,
            min_abs_det_m,
            min_limb_measure,
            largest_feasible_xi_x_max: largest,
            elbow,
            seed,
            budget,
            seconds,
        })
    }
}

impl Row for ReachRow {
    const KIND: Kind = Kind::Reach;
    type Key = Key;
    type Settings = RunSettings;

    fn key(&self) -> Key {
        self.zeta
    }

    fn settings(&self) -> RunSettings {
        RunSettings {
            seed: self.seed,
            budget: self.budget,
        }
    }

    fn from_cells(c: &Cells, _: Option<&Spec>) -> Result<Self, InputError> {
        let m = MAX_MAGNITUDE;
        let zeta = Key::new(c.key(0, -FRAC_PI_2, FRAC_PI_2, false)?);
        let largest_feasible_xi_x_max = c.number(1, 0.0, REACH_LIMIT)?;
        let max_error_index = c.opt(2, 0.0, m)?;
        let lower_bound = c.opt(3, 0.0, m)?;
        let continuity_bound = c.opt(4, 0.0, m)?;
        c.ordered(3, &lower_bound, 4, &continuity_bound)?;
        let surface_bound = c.opt(5, 0.0, m)?;
        let (seed, budget, seconds) = c.tail(6)?;
        Ok(ReachRow {
            zeta,
            largest_feasible_xi_x_max,
            max_error_index,
            lower_bound,
            continuity_bound,
            surface_bound,
            seed,
            budget,
            seconds,
        })
    }
}

impl Row for MarginRow {
    const KIND: Kind = Kind::Margin;
    type Key = Key;
    type Settings = MarginSettings;

    fn key(&self) -> Key {
        self.margin
    }

    fn settings(&self) -> MarginSettings {
        MarginSettings {
            zeta: self.zeta,
            max_torsion_rate: self.max_torsion_rate,
            seed: self.seed,
            budget: self.budget,
        }
    }

    fn from_cells(c: &Cells, _: Option<&Spec>) -> Result<Self, InputError> {
        let margin = Key::new(c.key(0, 0.0, 1.0, true)?);
        let largest_xi_x_max_fixed_zeta = c.opt(1, 0.0, REACH_LIMIT)?;
        let largest_xi_x_max_free_zeta = c.opt(2, 0.0, REACH_LIMIT)?;
        // The free-zeta search's range, where its design's zeta lies.
        let (lo, hi) = FlowSettings::default().zeta_range;
        let best_zeta = c.opt(3, lo, hi)?;
        let zeta = Key::new(c.key(4, -FRAC_PI_2, FRAC_PI_2, false)?);
        if (lo..=hi).contains(&zeta.value()) {
            // The fixed zeta is one of the free search's designs, so the free column is the
            // better of the two: never lower, and present whenever the fixed one is.
            match (&largest_xi_x_max_fixed_zeta, &largest_xi_x_max_free_zeta) {
                (Some(_), None) => {
                    return Err(c.err(
                        2,
                        "empty where the fixed zeta lies in the free range and reaches (the free column is the better of the two)",
                    ))
                }
                _ => c.ordered(1, &largest_xi_x_max_fixed_zeta, 2, &largest_xi_x_max_free_zeta)?,
            }
        }
        let max_torsion_rate = c.num(5, f64::MIN_POSITIVE, MAX_MAGNITUDE)?;
        let (seed, budget, seconds) = c.tail(6)?;
        Ok(MarginRow {
            margin,
            largest_xi_x_max_fixed_zeta,
            largest_xi_x_max_free_zeta,
            best_zeta,
            zeta,
            max_torsion_rate,
            seed,
            budget,
            seconds,
        })
    }
}

/// The text of the table's header line.
pub fn header_line(kind: Kind) -> Result<Vec<u8>, csv::Error> {
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(vec![]);
    w.write_record(kind.header())?;
    w.into_inner().map_err(|e| e.into_error().into())
}

/// The text of rows in the table (each row one line, no header).
pub fn row_lines<'a, R: Serialize + 'a>(
    rows: impl IntoIterator<Item = &'a R>,
) -> Result<Vec<u8>, csv::Error> {
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(vec![]);
    for r in rows {
        w.serialize(r)?;
    }
    w.into_inner().map_err(|e| e.into_error().into())
}

/// The cells of rows as the table writes them (one record per row).
pub fn records<R: Serialize>(rows: &[&R]) -> Result<Vec<csv::StringRecord>, csv::Error> {
    let bytes = row_lines(rows.iter().copied())?;
    csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(&bytes[..])
        .records()
        .collect()
}

/// The (name, text) of a flat struct's fields: its serde names, its cells as the table writes
/// them.
pub fn show_fields<R: Serialize>(r: &R) -> Result<Vec<(String, String)>, csv::Error> {
    let mut w = csv::Writer::from_writer(vec![]);
    w.serialize(r)?;
    let bytes = w.into_inner().map_err(|e| e.into_error())?;
    let mut rd = csv::Reader::from_reader(&bytes[..]);
    let names = rd.headers()?.clone();
    let values = rd.records().next().transpose()?.unwrap_or_default();
    Ok(names
        .iter()
        .zip(values.iter())
        .map(|(n, v)| (n.to_string(), v.to_string()))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chart_row() -> ChartRow {
        ChartRow {
            xi_x_max: Key::new(0.2),
            zeta: Key::new(-0.1),
            status: Status::Misses,
            rb_over_rp: Some(Num::new(1.0863)),
            psi: Some(Num::new(-0.5)),
            l2_over_rp: Some(Num::new(1.3185)),
            l3_over_rp: Some(Num::new(1.3185)),
            max_error_index: None,
            lower_bound: Some(Num::new(1e-7)),
            continuity_bound: Some(Num::new(f64::NAN)),
            surface_bound: Some(Num::new(6.0289)),
            field_max_torsion_rate: Some(Num::new(2.0)),
            min_abs_det_q: Some(Num::new(0.9821)),
            min_abs_det_m: Some(Num::new(0.6491)),
            min_limb_measure: Some(Num::new(0.8997)),
            largest_feasible_xi_x_max: Num::new(0.2),
            elbow: Some(Elbows([true, false, true])),
            seed: 7,
            budget: 48,
            seconds: Num::seconds(0.0004),
        }
    }

    /// The serde field names are the header's columns, each column is written as before
    /// (keys with six decimals, numbers `{:?}`, a non-finite one empty, seconds `{:.3}`), and
    /// what is written reads back as the same row.
    #[test]
    fn rows_are_written_as_their_header_says_and_read_back() {
        let row = chart_row();
        let fields = show_fields(&row).unwrap();
        let names: Vec<&str> = fields.iter().map(|f| f.0.as_str()).collect();
        assert_eq!(names, CHART_HEADER);
        let rec = &records(&[&row]).unwrap()[0];
        let text: Vec<&str> = rec.iter().collect();
        assert_eq!(
            text,
            [
                "0.200000",
                "-0.100000",
                "field misses a margin",
                "1.0863",
                "-0.5",
                "1.3185",
                "1.3185",
                "",
                "1e-7",
                "",
                "6.0289",
                "2.0",
                "0.9821",
                "0.6491",
                "0.8997",
                "0.2",
                "+-+",
                "7",
                "48",
                "0.000"
            ]
        );
        let back = ChartRow::from_cells(&Cells::new(rec, Kind::Chart, "t:2"), None).unwrap();
        let want = ChartRow {
            continuity_bound: None,
            seconds: Num::seconds(0.0),
            ..row
        };
        assert_eq!(back, want);

        // A number read from a table is written back as it was read; keys and whole numbers
        // canonically.
        let mut cells: Vec<String> = rec.iter().map(String::from).collect();
        cells[0] = "0.2".into();
        cells[3] = "1.08630".into();
        cells[17] = "007".into();
        cells[19] = "5.5".into();
        let read =
            ChartRow::from_cells(&Cells::new(&cells.into(), Kind::Chart, "t:2"), None).unwrap();
        let again: Vec<String> = records(&[&read]).unwrap()[0]
            .iter()
            .map(String::from)
            .collect();
        assert_eq!(
            [&again[0], &again[3], &again[17], &again[19]],
            ["0.200000", "1.08630", "7", "5.5"]
        );
        assert_eq!(value(&read.rb_over_rp), Some(1.0863));

        let reach = ReachRow {
            zeta: Key::new(0.1),
            largest_feasible_xi_x_max: Num::new(1.21),
            max_error_index: None,
            lower_bound: Some(Num::new(20.1)),
            continuity_bound: Some(Num::new(39.9)),
            surface_bound: None,
            seed: 1,
            budget: 48,
            seconds: Num::seconds(9.25),
        };
        let names: Vec<String> = show_fields(&reach)
            .unwrap()
            .into_iter()
            .map(|f| f.0)
            .collect();
        assert_eq!(names, REACH_HEADER);
        let rec = &records(&[&reach]).unwrap()[0];
        let back = ReachRow::from_cells(&Cells::new(rec, Kind::Reach, "t:2"), None).unwrap();
        assert_eq!(back, reach);

        let margin = MarginRow {
            margin: Key::new(0.05),
            largest_xi_x_max_fixed_zeta: None,
            largest_xi_x_max_free_zeta: Some(Num::new(1.2)),
            best_zeta: Some(Num::new(-0.19)),
            zeta: Key::new(0.0),
            max_torsion_rate: 2.5,
            seed: 1,
            budget: 48,
            seconds: Num::seconds(12.5),
        };
        let names: Vec<String> = show_fields(&margin)
            .unwrap()
            .into_iter()
            .map(|f| f.0)
            .collect();
        assert_eq!(names, MARGIN_HEADER);
        let rec = &records(&[&margin]).unwrap()[0];
        let back = MarginRow::from_cells(&Cells::new(rec, Kind::Margin, "t:2"), None).unwrap();
        assert_eq!(back, margin);
        let settings: Vec<String> = show_fields(&margin.settings())
            .unwrap()
            .into_iter()
            .map(|f| format!("{} = {}", f.0, f.1))
            .collect();
        assert_eq!(
            settings,
            [
                "zeta = 0.000000",
                "max_torsion_rate = 2.5",
                "seed = 1",
                "budget = 48"
            ]
        );
    }

    /// Every status the chart writes reads back as itself; commas in an error become `;`.
    #[test]
    fn statuses_round_trip() {
        for s in [
            Status::Ok,
            Status::Misses,
            Status::NoField,
            Status::no_design("a, b"),
        ] {
            assert_eq!(Status::parse(&s.text()), Some(s));
        }
        assert_eq!(Status::no_design("a, b").text(), "no design: a; b");
        assert_eq!(Status::parse("fine"), None);
    }

    /// A key is its six-decimal text: `0.6` and `0.600000` are one, `-0` is not `0`.
    #[test]
    fn keys_are_six_decimals() {
        assert_eq!(Key::new(0.6), Key::new(0.6000001));
        assert_ne!(Key::new(0.6), Key::new(0.600001));
        assert_eq!(Key::new(0.6).text(), "0.600000");
        assert_eq!(Key::new(-0.0).text(), "-0.000000");
        assert!(Key::new(-0.0) < Key::new(0.0));
    }
}
