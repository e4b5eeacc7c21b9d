//! The table files of `uru3 chart` (`chart.csv`, `reach.csv`, `margin.csv`): their bytes, and
//! the reader that validates every row before a resumed run or a merge reuses it. A row is kept
//! only when every cell has the type and range its column holds (checked as the record is read
//! into its typed row, [`uru3_answers::chart_rows`]: finite numbers; the statuses the chart writes; empty
//! cells exactly where the status leaves them empty), its point belongs to the sweep being run,
//! and it was computed with the settings of the run (seed, budget; for the margin chart also
//! `zeta` and the torsion rate limit). The key columns are canonicalised to the six decimals
//! the chart prints, so `0.6` and `0.600000` are one point; one point given twice is kept once
//! when both rows agree (all columns but `seconds`, as written) and refused when they differ.
//! Anything else is an [`InputError`] naming file, line and column.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use uru3::design::optimisation::Spec;
use uru3_answers::chart_rows::{records, show_fields, Cells, Row};
use uru3_answers::io::input::InputError;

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
    /// Rows read (a point given twice counted twice).
    pub rows: usize,
}

/// Rows read so far, keyed by their points, and what they must satisfy.
pub struct Table<R: Row> {
    /// The rows, by point.
    pub rows: BTreeMap<R::Key, R>,
    /// Where each row was read (`file:line`).
    origin: BTreeMap<R::Key, String>,
    /// Points a row may have, and how to name that set in messages.
    sweep: Option<(BTreeSet<R::Key>, String)>,
    /// The settings every row must have, and where they come from.
    settings: Option<(R::Settings, String)>,
    /// The spec the rows were computed with, when known: their ranges are checked against it.
    pub spec: Option<Spec>,
}

impl<R: Row> Table<R> {
    /// An empty table. `sweep`: the points a row may have (resume: the run's) and their name
    /// in messages; `settings`: the settings every row must have (resume: the run's), else the
    /// first row read sets them (merge).
    pub fn new(
        sweep: Option<(BTreeSet<R::Key>, String)>,
        settings: Option<R::Settings>,
        spec: Option<Spec>,
    ) -> Self {
        Table {
            rows: BTreeMap::new(),
            origin: BTreeMap::new(),
            sweep,
            settings: settings.map(|s| (s, "this run".to_string())),
            spec,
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
        let kind = R::KIND;
        let header = kind.header().join(",");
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
                rows: 0,
            });
        }
        let mut r = csv::ReaderBuilder::new()
            .has_headers(true)
            .from_reader(text.as_bytes());
        let h = r
            .headers()
            .map_err(|e| InputError(format!("{shown}:1: header: {e}")))?;
        if h.iter().ne(kind.header().iter().copied()) {
            return Err(InputError(format!(
                "{shown}:1: header: not a uru3 chart file (expected {header})"
            )));
        }
        let width = kind.header().len();
        let mut rows = 0;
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
            let row = R::from_cells(&Cells::new(&rec, kind, &at), self.spec.as_ref())?;
            self.insert(row, at)?;
            rows += 1;
        }
        Ok(Split {
            complete,
            torn: !rest.is_empty(),
            rows,
        })
    }

    /// Add a validated row read at `at`: check its point against the sweep, its settings
    /// against the table's, and against another row for the same point. Cells are compared as
    /// the table writes them.
    fn insert(&mut self, row: R, at: String) -> Result<(), InputError> {
        let kind = R::KIND;
        let header = kind.header();
        let written = |e: csv::Error| InputError(format!("{at}: {e}"));
        let cells = records(&[&row])
            .map_err(written)?
            .into_iter()
            .next()
            .unwrap_or_default();
        let point = || {
            header
                .iter()
                .zip(&cells)
                .take(kind.key_cols())
                .map(|(h, k)| format!("{h} = {k}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let key = row.key();
        if let Some((points, name)) = &self.sweep {
            if !points.contains(&key) {
                return Err(InputError(format!(
                    "{at}: {}: the point {} is not in {name} (the table holds another sweep; use another --out)",
                    header[0],
                    point()
                )));
            }
        }
        let settings = row.settings();
        match &self.settings {
            Some((want, from)) if *want != settings => {
                let (have, want) = (
                    show_fields(&settings).map_err(written)?,
                    show_fields(want).map_err(written)?,
                );
                let column = have
                    .iter()
                    .zip(&want)
                    .find(|(h, w)| h.1 != w.1)
                    .map_or(header[0], |(h, _)| h.0.as_str());
                return Err(InputError(format!(
                    "{at}: {column}: the row for {} was computed with {}, not {} of {from} (mixing them would chart two settings as one; use another --out)",
                    point(),
                    show(&have),
                    show(&want)
                )));
            }
            Some(_) => {}
            None => self.settings = Some((settings, at.clone())),
        }
        if let Some(old) = self.rows.get(&key) {
            let old = records(&[old])
                .map_err(written)?
                .into_iter()
                .next()
                .unwrap_or_default();
            // All columns but the measured seconds (the last one).
            let n = header.len() - 1;
            if let Some(c) = (0..n).find(|&c| old.get(c) != cells.get(c)) {
                return Err(InputError(format!(
                    "{at}: {}: the point {} has '{}' here but '{}' at {} (two runs disagree; keep one of them)",
                    header[c],
                    point(),
                    &cells[c],
                    &old[c],
                    self.origin[&key]
                )));
            }
            return Ok(());
        }
        self.origin.insert(key.clone(), at);
        self.rows.insert(key, row);
        Ok(())
    }
}

/// `name = value, …`.
fn show(fields: &[(String, String)]) -> String {
    fields
        .iter()
        .map(|(n, v)| format!("{n} = {v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Largest table file read (bytes): a sweep's table of
/// [`crate::cmd::chart::MAX_SWEEP_POINTS`] rows is under 30 MB, so 64 MiB holds any table uru3
/// writes; a larger file is refused before it is read (no input costs unbounded memory).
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
