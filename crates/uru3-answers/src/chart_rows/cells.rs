//! The reading of one record of a chart table, cell by cell: each cell checked for its type,
//! range and emptiness, and the first wrong one named with the record's `file:line` and its
//! column.

use super::*;

/// The cells of one record of a table, with its location (`file:line`) for messages.
pub struct Cells<'a> {
    record: &'a csv::StringRecord,
    header: &'static [&'static str],
    at: &'a str,
}

impl<'a> Cells<'a> {
    pub fn new(record: &'a csv::StringRecord, kind: Kind, at: &'a str) -> Self {
        Cells {
            record,
            header: kind.header(),
            at,
        }
    }

    pub(crate) fn text(&self, c: usize) -> &str {
        self.record.get(c).unwrap_or_default()
    }

    pub(crate) fn err(&self, c: usize, why: &str) -> InputError {
        InputError(format!("{}: {}: {why}", self.at, self.header[c]))
    }

    /// A finite number in `[lo, hi]`.
    pub(crate) fn num(&self, c: usize, lo: f64, hi: f64) -> Result<f64, InputError> {
        let t = self.text(c);
        let v: f64 = t
            .parse()
            .map_err(|_| self.err(c, &format!("'{}' is not a number", echo(t))))?;
        if !v.is_finite() {
            return Err(self.err(c, &format!("'{}' is not a finite number", echo(t))));
        }
        if !(lo..=hi).contains(&v) {
            return Err(self.err(
                c,
                &format!(
                    "{} is out of range [{}, {}]",
                    shown(v),
                    shown(lo),
                    shown(hi)
                ),
            ));
        }
        Ok(v)
    }

    /// A finite number in `[lo, hi]`, with its text.
    pub(crate) fn number(&self, c: usize, lo: f64, hi: f64) -> Result<Num, InputError> {
        let value = self.num(c, lo, hi)?;
        Ok(Num {
            value,
            text: self.text(c).to_string(),
        })
    }

    /// An empty cell (nothing computed) or a finite number in `[lo, hi]`.
    pub(crate) fn opt(&self, c: usize, lo: f64, hi: f64) -> Result<Option<Num>, InputError> {
        if self.text(c).is_empty() {
            Ok(None)
        } else {
            self.number(c, lo, hi).map(Some)
        }
    }

    /// Two cells that must be ordered, `lo ≤ hi` (either may be empty: nothing to compare).
    pub(crate) fn ordered(
        &self,
        c_lo: usize,
        lo: &Option<Num>,
        c_hi: usize,
        hi: &Option<Num>,
    ) -> Result<(), InputError> {
        match (lo, hi) {
            (Some(a), Some(b)) if a.value > b.value => Err(self.err(
                c_lo,
                &format!(
                    "{} is above {} = {}, which it cannot exceed",
                    shown(a.value),
                    self.header[c_hi],
                    shown(b.value)
                ),
            )),
            _ => Ok(()),
        }
    }

    /// A key coordinate strictly inside `(lo, hi)` (or `[lo, hi)` with `closed_lo`), as read.
    pub(crate) fn key(
        &self,
        c: usize,
        lo: f64,
        hi: f64,
        closed_lo: bool,
    ) -> Result<f64, InputError> {
        let v = self.num(c, lo, hi)?;
        if v == hi || (v == lo && !closed_lo) {
            return Err(self.err(c, &format!("{} is out of range", shown(v))));
        }
        Ok(v)
    }

    pub(crate) fn empty(&self, c: usize, why: &str) -> Result<(), InputError> {
        match self.text(c) {
            "" => Ok(()),
            t => Err(self.err(c, &format!("'{}' where {why}", echo(t)))),
        }
    }

    /// A whole number in `[lo, hi]`.
    pub(crate) fn integer(&self, c: usize, lo: u64, hi: u64) -> Result<u64, InputError> {
        let t = self.text(c);
        let v: u64 = t
            .parse()
            .map_err(|_| self.err(c, &format!("'{}' is not a whole number", echo(t))))?;
        if !(lo..=hi).contains(&v) {
            return Err(self.err(c, &format!("{v} is out of range [{lo}, {hi}]")));
        }
        Ok(v)
    }

    /// The seed, budget and seconds columns that end every table, from `c`.
    pub(crate) fn tail(&self, c: usize) -> Result<(u64, u64, Num), InputError> {
        let seed = self.integer(c, 0, u64::MAX)?;
        let budget = self.integer(
            c + 1,
            *BUDGET_RANGE.start() as u64,
            *BUDGET_RANGE.end() as u64,
        )?;
        let seconds = self.number(c + 2, 0.0, MAX_MAGNITUDE)?;
        Ok((seed, budget, seconds))
    }
}
