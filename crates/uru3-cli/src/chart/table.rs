//! The tables of `uru3 chart` (`chart.csv`, `reach.csv`, `margin.csv`): their columns, and the
//! reader that validates every row before a resumed run or a merge reuses it. A row is kept only
//! when every cell has the type and range its column holds (finite numbers; the statuses the
//! chart writes; empty cells exactly where the status leaves them empty), its point belongs to
//! the sweep being run, and it was computed with the settings of the run (seed, budget; for the
//! margin chart also `zeta` and the torsion rate limit). The key columns are canonicalised to
//! the six decimals the chart prints, so `0.6` and `0.600000` are one point; one point given
//! twice is kept once when both rows agree (all columns but `seconds`) and refused when they
//! differ. Anything else is an [`InputError`] naming file, line and column.

use crate::input::InputError;
use std::collections::{BTreeMap, BTreeSet};
use std::f64::consts::{FRAC_PI_2, TAU};
use std::path::Path;

/// Columns of `chart.csv`, in order.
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

/// Columns of `reach.csv`, in order.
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

/// Columns of `margin.csv`, in order.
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

/// Status of a chart point whose fitted field keeps every margin.
pub const STATUS_OK: &str = "ok";
/// Status of a chart point whose fitted field misses a margin.
pub const STATUS_MISSES: &str = "field misses a margin";
/// Status of a chart point that admits no continuous singularity-free field.
pub const STATUS_NO_FIELD: &str = "no continuous singularity-free field";
/// Prefix of the status of a chart point whose design flow failed (the error follows).
pub const STATUS_NO_DESIGN: &str = "no design: ";

/// Largest magnitude accepted in a number column: far beyond any value the chart computes
/// (indices, ratios, angles in rad, seconds), small enough that the charts' axis arithmetic
/// stays finite.
const MAX_MAGNITUDE: f64 = 1e12;

/// The key of a point: a coordinate as printed in the CSV (six decimals).
pub fn key_text(x: f64) -> String {
    format!("{x:.6}")
}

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

    /// Leading columns that identify a point.
    pub fn key_cols(self) -> usize {
        match self {
            Kind::Chart => 2,
            Kind::Reach | Kind::Margin => 1,
        }
    }

    /// Columns that must agree between the rows of one table: the settings the points were
    /// computed with.
    pub fn settings_cols(self) -> &'static [usize] {
        match self {
            Kind::Chart => &[17, 18],
            Kind::Reach => &[6, 7],
            Kind::Margin => &[4, 5, 6, 7],
        }
    }

    /// Every file a run of this kind writes in its folder (the table first).
    pub fn outputs(self) -> &'static [&'static str] {
        match self {
            Kind::Chart => &[
                "chart.csv",
                "max_error_index.svg",
                "continuity_bound.svg",
                "surface_bound.svg",
                "rb_over_rp.svg",
                "psi.svg",
                "l2_over_rp.svg",
                "largest_feasible.svg",
                "chart.html",
            ],
            Kind::Reach => &["reach.csv", "reach.svg", "reach_error.svg", "reach.html"],
            Kind::Margin => &["margin.csv", "margin.svg", "margin.html"],
        }
    }

    /// `name = value, …` of a row's settings columns.
    pub fn show_settings(self, values: &[String]) -> String {
        self.settings_cols()
            .iter()
            .zip(values)
            .map(|(&c, v)| format!("{} = {v}", self.header()[c]))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// What to do with a last line that has no line end (a row torn by an interrupted run).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TornTail {
    /// Drop it: the point is computed again (resume).
    Drop,
    /// Refuse the file (merge: the shard's run was interrupted).
    Refuse,
}

/// The bytes of a table file split at its last line end.
pub struct Split {
    /// Length of the complete lines (the header and the rows).
    pub complete: usize,
    /// Whether a torn last line follows them.
    pub torn: bool,
}

/// Rows read so far, keyed by their canonical key cells, and what they must satisfy.
pub struct Table {
    pub kind: Kind,
    /// The rows, each with canonical key (and settings) cells.
    pub rows: BTreeMap<Vec<String>, Vec<String>>,
    /// Where each row was read (`file:line`).
    origin: BTreeMap<Vec<String>, String>,
    /// Points a row may have, and how to name that set in messages.
    sweep: Option<(BTreeSet<Vec<String>>, String)>,
    /// The settings every row must have, and where they come from.
    settings: Option<(Vec<String>, String)>,
}

impl Table {
    /// An empty table. `sweep`: the keys a row may have (resume: the run's points) and their
    /// name in messages; `settings`: the settings columns every row must hold (resume: the
    /// run's), else the first row read sets them (merge).
    pub fn new(
        kind: Kind,
        sweep: Option<(BTreeSet<Vec<String>>, String)>,
        settings: Option<Vec<String>>,
    ) -> Self {
        Table {
            kind,
            rows: BTreeMap::new(),
            origin: BTreeMap::new(),
            sweep,
            settings: settings.map(|s| (s, "this run".to_string())),
        }
    }

    /// Read a table file into the table, validating every row. A torn last line is dropped
    /// or refused as `tail` says; the returned [`Split`] tells the caller where the complete
    /// lines end. A file without one complete line (empty, or a torn header) holds no rows:
    /// `Split::complete` is then 0 (refused with [`TornTail::Refuse`]).
    pub fn read(&mut self, path: &Path, tail: TornTail) -> Result<Split, InputError> {
        let shown = path.display().to_string();
        let bytes = read_table_file(path)?;
        let complete = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
        let (body, rest) = bytes.split_at(complete);
        let line_of = |at: usize| bytes[..at].iter().filter(|&&b| b == b'\n').count() + 1;
        let text = std::str::from_utf8(body).map_err(|e| {
            let at = e.valid_up_to();
            InputError(format!(
                "{shown}:{}: not UTF-8 text (byte {at} of the file); not a table uru3 chart wrote",
                line_of(at)
            ))
        })?;
        let header = self.kind.header().join(",");
        if !rest.is_empty() {
            let line = line_of(complete);
            // What an interrupted write leaves: text, possibly ending inside a character.
            let torn_text = match std::str::from_utf8(rest) {
                Ok(t) => Some(t),
                Err(e) if e.error_len().is_none() => {
                    std::str::from_utf8(&rest[..e.valid_up_to()]).ok()
                }
                Err(_) => None,
            };
            let Some(torn_text) = torn_text else {
                return Err(InputError(format!(
                    "{shown}:{line}: not UTF-8 text; not a table uru3 chart wrote"
                )));
            };
            if complete == 0 && !header.starts_with(torn_text) {
                return Err(InputError(format!(
                    "{shown}:1: header: not a uru3 chart file (expected {header})"
                )));
            }
            if tail == TornTail::Refuse {
                return Err(InputError(format!(
                    "{shown}:{line}: the last line is incomplete (the run writing it was interrupted); resume that run before merging"
                )));
            }
        }
        if text.is_empty() {
            if tail == TornTail::Refuse {
                return Err(InputError(format!(
                    "{shown}:1: header: the file is empty (expected {header})"
                )));
            }
            return Ok(Split {
                complete: 0,
                torn: !rest.is_empty(),
            });
        }
        let mut r = csv::ReaderBuilder::new()
            .has_headers(true)
            .from_reader(text.as_bytes());
        let h = r
            .headers()
            .map_err(|e| InputError(format!("{shown}:1: header: {e}")))?;
        if h.iter().ne(self.kind.header().iter().copied()) {
            return Err(InputError(format!(
                "{shown}:1: header: not a uru3 chart file (expected {header})"
            )));
        }
        let width = self.kind.header().len();
        for rec in r.records() {
            let rec = rec.map_err(|e| {
                let line = e.position().map_or(0, |p| p.line());
                let msg = match e.kind() {
                    csv::ErrorKind::UnequalLengths { len, .. } => {
                        format!("the row has {len} fields, the header {width}")
                    }
                    _ => e.to_string(),
                };
                InputError(format!("{shown}:{line}: {msg}"))
            })?;
            let line = rec.position().map_or(0, |p| p.line());
            let at = format!("{shown}:{line}");
            let mut cells: Vec<String> = rec.iter().map(String::from).collect();
            check_row(self.kind, &mut cells, &at)?;
            self.insert(cells, at)?;
        }
        Ok(Split {
            complete,
            torn: !rest.is_empty(),
        })
    }

    /// Add a validated row read at `at`: check its point against the sweep, its settings
    /// against the table's, and against another row for the same point.
    fn insert(&mut self, cells: Vec<String>, at: String) -> Result<(), InputError> {
        let kind = self.kind;
        let header = kind.header();
        let key = cells[..kind.key_cols()].to_vec();
        let point = || {
            header
                .iter()
                .zip(&key)
                .map(|(h, k)| format!("{h} = {k}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        if let Some((points, name)) = &self.sweep {
            if !points.contains(&key) {
                return Err(InputError(format!(
                    "{at}: {}: the point {} is not in {name} (the table holds another sweep; use another --out)",
                    header[0],
                    point()
                )));
            }
        }
        let settings: Vec<String> = kind
            .settings_cols()
            .iter()
            .map(|&c| cells[c].clone())
            .collect();
        match &self.settings {
            Some((want, from)) if *want != settings => {
                let c = kind
                    .settings_cols()
                    .iter()
                    .zip(want)
                    .find(|(&c, w)| cells[c] != **w)
                    .map_or(0, |(&c, _)| c);
                return Err(InputError(format!(
                    "{at}: {}: the row for {} was computed with {}, not {} of {from} (mixing them would chart two settings as one; use another --out)",
                    header[c],
                    point(),
                    kind.show_settings(&settings),
                    kind.show_settings(want)
                )));
            }
            Some(_) => {}
            None => self.settings = Some((settings, at.clone())),
        }
        if let Some(old) = self.rows.get(&key) {
            // All columns but the measured seconds (the last one).
            let n = header.len() - 1;
            if let Some(c) = (0..n).find(|&c| old[c] != cells[c]) {
                return Err(InputError(format!(
                    "{at}: {}: the point {} has '{}' here but '{}' at {} (two runs disagree; keep one of them)",
                    header[c],
                    point(),
                    cells[c],
                    old[c],
                    self.origin[&key]
                )));
            }
            return Ok(());
        }
        self.origin.insert(key.clone(), at);
        self.rows.insert(key, cells);
        Ok(())
    }
}

/// Largest table file read (bytes): a sweep's table of
/// [`crate::chart_cmd::MAX_SWEEP_POINTS`] rows is under 30 MB, so 64 MiB holds any table uru3
/// writes; a larger file is refused before it is read (issue 12: bounded input).
pub const MAX_TABLE_BYTES: u64 = 64 << 20;

/// The bytes of a table file. Only a regular file is read (a pipe or device could block for
/// ever or never end), of at most [`MAX_TABLE_BYTES`].
pub fn read_table_file(path: &Path) -> Result<Vec<u8>, InputError> {
    use std::io::Read;
    let shown = path.display();
    let cannot =
        |e: std::io::Error| InputError(format!("{shown}: cannot read the chart table: {e}"));
    let meta = std::fs::metadata(path).map_err(cannot)?;
    if !meta.is_file() {
        return Err(InputError(format!(
            "{shown}: not a regular file; a chart table is one"
        )));
    }
    let too_big = || {
        InputError(format!(
            "{shown}: the chart table is larger than {MAX_TABLE_BYTES} bytes (64 MiB), more than any sweep writes"
        ))
    };
    if meta.len() > MAX_TABLE_BYTES {
        return Err(too_big());
    }
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(MAX_TABLE_BYTES + 1).read_to_end(&mut bytes))
        .map_err(cannot)?;
    if bytes.len() as u64 > MAX_TABLE_BYTES {
        return Err(too_big());
    }
    Ok(bytes)
}

/// The cells of one row, with the location for messages.
struct Cells<'a> {
    cells: &'a mut [String],
    header: &'static [&'static str],
    at: &'a str,
}

impl Cells<'_> {
    fn err(&self, c: usize, why: &str) -> InputError {
        InputError(format!("{}: {}: {why}", self.at, self.header[c]))
    }

    /// A finite number in `[lo, hi]`.
    fn num(&self, c: usize, lo: f64, hi: f64) -> Result<f64, InputError> {
        let t = &self.cells[c];
        let v: f64 = t
            .parse()
            .map_err(|_| self.err(c, &format!("'{t}' is not a number")))?;
        if !v.is_finite() {
            return Err(self.err(c, &format!("'{t}' is not a finite number")));
        }
        if !(lo..=hi).contains(&v) {
            return Err(self.err(c, &format!("{t} is out of range [{lo}, {hi}]")));
        }
        Ok(v)
    }

    /// An empty cell (nothing computed) or a finite number in `[lo, hi]`.
    fn opt(&self, c: usize, lo: f64, hi: f64) -> Result<(), InputError> {
        if self.cells[c].is_empty() {
            Ok(())
        } else {
            self.num(c, lo, hi).map(|_| ())
        }
    }

    /// A key coordinate strictly inside `(lo, hi)` (or `[lo, hi)` with `closed_lo`), rewritten
    /// with the six decimals of a key.
    fn key(&mut self, c: usize, lo: f64, hi: f64, closed_lo: bool) -> Result<f64, InputError> {
        let v = self.num(c, lo, hi)?;
        if v == hi || (v == lo && !closed_lo) {
            return Err(self.err(c, &format!("{v} is out of range")));
        }
        self.cells[c] = key_text(v);
        Ok(v)
    }

    fn empty(&self, c: usize, why: &str) -> Result<(), InputError> {
        if self.cells[c].is_empty() {
            Ok(())
        } else {
            Err(self.err(c, &format!("'{}' where {why}", self.cells[c])))
        }
    }

    /// A whole number in `[lo, hi]`, rewritten without leading zeros or sign.
    fn integer(&mut self, c: usize, lo: u64, hi: u64) -> Result<(), InputError> {
        let t = &self.cells[c];
        let v: u64 = t
            .parse()
            .map_err(|_| self.err(c, &format!("'{t}' is not a whole number")))?;
        if !(lo..=hi).contains(&v) {
            return Err(self.err(c, &format!("{v} is out of range [{lo}, {hi}]")));
        }
        self.cells[c] = v.to_string();
        Ok(())
    }

    /// The seed, budget and seconds columns that end every table, from `c`.
    fn tail(&mut self, c: usize) -> Result<(), InputError> {
        self.integer(c, 0, u64::MAX)?;
        self.integer(c + 1, 10, 10_000_000)?;
        self.num(c + 2, 0.0, MAX_MAGNITUDE).map(|_| ())
    }
}

/// Validate one row of a `kind` table in place (key and settings cells canonicalised).
fn check_row(kind: Kind, cells: &mut [String], at: &str) -> Result<(), InputError> {
    let m = MAX_MAGNITUDE;
    let mut c = Cells {
        cells,
        header: kind.header(),
        at,
    };
    match kind {
        Kind::Chart => {
            let xi = c.key(0, 0.0, FRAC_PI_2, false)?;
            c.key(1, -FRAC_PI_2, FRAC_PI_2, false)?;
            let status = c.cells[2].clone();
            let designed = match status.as_str() {
                STATUS_OK | STATUS_MISSES => true,
                STATUS_NO_FIELD => false,
                s if s.starts_with(STATUS_NO_DESIGN) => false,
                s => {
                    return Err(c.err(
                        2,
                        &format!("unknown status '{s}' (expected '{STATUS_OK}', '{STATUS_MISSES}', '{STATUS_NO_FIELD}' or '{STATUS_NO_DESIGN}…')"),
                    ))
                }
            };
            if designed {
                for col in [3, 5, 6] {
                    c.num(col, f64::MIN_POSITIVE, m)?;
                }
                c.num(4, -TAU, TAU)?;
                for col in [7, 8, 9, 10, 12, 13, 14] {
                    c.opt(col, 0.0, m)?;
                }
                c.num(11, 0.0, m)?;
                let largest = c.num(15, 0.0, FRAC_PI_2)?;
                if key_text(largest) != c.cells[0] {
                    return Err(c.err(
                        15,
                        &format!("{largest} where the status '{status}' says the point's own xi_x_max {xi} is reached"),
                    ));
                }
                let e = &c.cells[16];
                if e.len() != 3 || !e.chars().all(|ch| ch == '+' || ch == '-') {
                    return Err(c.err(16, &format!("'{e}' is not three signs (+ or -)")));
                }
            } else {
                for col in (3..=14).chain([16]) {
                    c.empty(col, &format!("the status '{status}' leaves it empty"))?;
                }
                c.num(15, 0.0, FRAC_PI_2)?;
            }
            c.tail(17)
        }
        Kind::Reach => {
            c.key(0, -FRAC_PI_2, FRAC_PI_2, false)?;
            c.num(1, 0.0, REACH_LIMIT)?;
            for col in 2..=5 {
                c.opt(col, 0.0, m)?;
            }
            c.tail(6)
        }
        Kind::Margin => {
            c.key(0, 0.0, 1.0, true)?;
            c.opt(1, 0.0, REACH_LIMIT)?;
            c.opt(2, 0.0, REACH_LIMIT)?;
            c.opt(3, -FRAC_PI_2, FRAC_PI_2)?;
            c.key(4, -FRAC_PI_2, FRAC_PI_2, false)?;
            let rate = c.num(5, f64::MIN_POSITIVE, m)?;
            c.cells[5] = format!("{rate:?}");
            c.tail(6)
        }
    }
}
