//! Bad input: the error type that the binary turns into exit status 2, and the readers that
//! produce it (design file, `--pose`, `--grid`, the actuated-angle CSV of `fk --path`; the pose
//! CSV is read by [`crate::io::pose_csv`]).

use std::fmt;
use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use uru3::eval::workspace::Resolution;
use uru3::io::design_file::DesignFile;
use uru3::io::toml_text::excerpt;
use uru3::model::pose::Pose;

/// Bad user input: a one-line message naming the file, line and field where known.
#[derive(Debug)]
pub struct InputError(pub String);

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for InputError {}

/// The longest record (line, or lines of one quoted record) read from a CSV input (pose file,
/// path file), in bytes: 1 MiB, some 35,000 times a pose row. A longer one is bad input, found
/// after at most this many bytes, so `/dev/zero` or a 50 MB line costs neither memory nor
/// time.
pub const MAX_RECORD_BYTES: usize = 1 << 20;

/// The message of a record over [`MAX_RECORD_BYTES`] that starts on `line` of `shown`.
pub fn record_too_long(shown: &str, line: u64) -> InputError {
    InputError(format!(
        "{shown}:{line}: the record is longer than {MAX_RECORD_BYTES} bytes (1 MiB), the limit of a line"
    ))
}

/// The message of a CSV header that cannot be read (line 1 of `shown`).
pub fn header_error(shown: &str, e: &csv::Error) -> InputError {
    match e.kind() {
        csv::ErrorKind::Io(io) if is_too_long(io) => record_too_long(shown, 1),
        _ => InputError(format!("{shown}:1: cannot read the header: {e}")),
    }
}

/// The I/O error a [`Bounded`] reader fails with.
#[derive(Debug)]
pub struct RecordTooLong;

impl fmt::Display for RecordTooLong {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "a record is longer than {MAX_RECORD_BYTES} bytes")
    }
}

impl std::error::Error for RecordTooLong {}

/// Whether `e` is a [`Bounded`] reader's [`RecordTooLong`].
pub fn is_too_long(e: &std::io::Error) -> bool {
    e.get_ref().is_some_and(|i| i.is::<RecordTooLong>())
}

/// Slack over [`MAX_RECORD_BYTES`] for what a CSV reader buffers ahead of its record (8 KiB
/// by default).
const READ_AHEAD: u64 = 1 << 16;

/// A reader that fails with [`RecordTooLong`] once more than [`MAX_RECORD_BYTES`] (plus the
/// read-ahead of a CSV reader) have been read past the mark, the byte where the current record
/// started, which its owner moves on after each record.
pub struct Bounded<R> {
    inner: R,
    read: u64,
    mark: Arc<AtomicU64>,
}

impl<R> Bounded<R> {
    /// Wrap `inner`; the mark starts at byte 0. Returns the handle that moves it.
    pub fn new(inner: R) -> (Self, Arc<AtomicU64>) {
        let mark = Arc::new(AtomicU64::new(0));
        (
            Self {
                inner,
                read: 0,
                mark: mark.clone(),
            },
            mark,
        )
    }
}

impl<R: Read> Read for Bounded<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let past = self.read.saturating_sub(self.mark.load(Ordering::Relaxed));
        if past > MAX_RECORD_BYTES as u64 + READ_AHEAD {
            return Err(std::io::Error::other(RecordTooLong));
        }
        let n = self.inner.read(buf)?;
        self.read += n as u64;
        Ok(n)
    }
}

/// Load and validate a design file.
pub fn load_design(path: &Path) -> Result<DesignFile, InputError> {
    DesignFile::load(path).map_err(|e| InputError(e.to_string()))
}

/// Parse one finite number (surrounding whitespace ignored); `what` names the field in the
/// message.
pub fn parse_number(text: &str, what: &dyn Fn() -> String) -> Result<f64, InputError> {
    number(text).map_err(|problem| InputError(format!("{}: {problem}", what())))
}

/// One finite number (surrounding whitespace ignored), or what is wrong with the text (the
/// part of a message after the field's name, e.g. `'abc' is not a number`).
pub fn number(text: &str) -> Result<f64, String> {
    let t = text.trim();
    match t.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(v) => Err(format!("{v} is not a finite number")),
        Err(_) => Err(format!("'{}' is not a number", excerpt(t, 40))),
    }
}

/// What is wrong with a CSV record the csv crate refused, on one line: a row with the wrong
/// number of fields in words, anything else in the crate's own words.
pub fn csv_problem(e: &csv::Error) -> String {
    match e.kind() {
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => format!("row has {len} fields, the header has {expected_len}"),
        _ => e.to_string(),
    }
}

/// Parse `FLAG A,B,C`: three finite numbers, named `names` in messages (radians).
pub fn parse_triple(text: &str, flag: &str, names: [&str; 3]) -> Result<[f64; 3], InputError> {
    let parts: Vec<&str> = text.split(',').collect();
    if parts.len() != 3 {
        return Err(InputError(format!(
            "{flag}: expected three numbers {} (radians), got '{text}'",
            names.map(|n| n.to_uppercase()).join(",")
        )));
    }
    let mut v = [0.0; 3];
    for i in 0..3 {
        v[i] = parse_number(parts[i], &|| format!("{flag}: {}", names[i]))?;
    }
    Ok(v)
}

/// Parse `--grid NXxNZ` (NX ≥ 2 samples in xi_x including both ends, NZ ≥ 3 in xi_z).
pub fn parse_grid(text: &str) -> Result<Resolution, InputError> {
    let bad = || {
        InputError(format!(
            "--grid: expected NXxNZ with NX >= 2 and NZ >= 3, e.g. 14x72, got '{text}'"
        ))
    };
    let (a, b) = text.split_once(['x', 'X']).ok_or_else(bad)?;
    let n_x: usize = a.trim().parse().map_err(|_| bad())?;
    let n_z: usize = b.trim().parse().map_err(|_| bad())?;
    // Checked: a product that wraps would pass the bound.
    if n_x < 2 || n_z < 3 || n_x.checked_mul(n_z).is_none_or(|n| n > 100_000_000) {
        return Err(bad());
    }
    Ok(Resolution { n_x, n_z })
}

/// The poses `(xi_z, xi_x, phi(xi_x, xi_z))` of a `--grid NXxNZ` over a saved design's
/// `[workspace]` and `[field]` (xi_x from 0 to xi_x_max, xi_z over [0, 2π)), row-major in
/// (xi_x, xi_z), produced one at a time. `path` names the design in the message when those
/// sections are missing.
pub fn grid_poses<'a>(
    design: &'a DesignFile,
    path: &str,
    text: &str,
) -> Result<impl Iterator<Item = Pose> + 'a, InputError> {
    let res = parse_grid(text)?;
    let (Some(ws), Some(field)) = (&design.workspace, &design.field) else {
        return Err(InputError(format!(
            "{path}: --grid needs the design's [workspace] and [field] sections (a design saved by uru3 design)"
        )));
    };
    Ok(res.field_poses(field, ws.xi_x_max))
}

/// The columns of a pose: Z-X-Z angles (paper eq. 1).
pub const POSE_COLUMNS: [&str; 3] = ["xi_z", "xi_x", "phi"];

/// Parse `--pose XI_Z,XI_X,PHI` (radians), within the one admissible range of a pose
/// ([`uru3::model::pose::POSE_LIMITS`]).
pub fn parse_pose(text: &str) -> Result<Pose, InputError> {
    parse_pose_flag(text, "--pose")
}

/// Parse the pose flag `flag` (`--pose`, `--start`): `XI_Z,XI_X,PHI` in radians, within
/// [`uru3::model::pose::POSE_LIMITS`]; a refusal names the flag and the angle.
pub fn parse_pose_flag(text: &str, flag: &str) -> Result<Pose, InputError> {
    let [z, x, p] = parse_triple(text, flag, POSE_COLUMNS)?;
    admissible_pose(Pose::new(z, x, p), &|| flag.to_string())
}

/// `pose` if it lies within [`uru3::model::pose::POSE_LIMITS`], else the refusal of its first
/// angle outside, after `place` (a flag, or `FILE:LINE`): e.g. `--pose: xi_x: 30 is out of
/// range: it must lie in [0, 3.141592653589793] rad`.
pub fn admissible_pose(pose: Pose, place: &dyn Fn() -> String) -> Result<Pose, InputError> {
    pose.admissible()
        .map(|()| pose)
        .map_err(|e| InputError(format!("{}: {e}", place())))
}

/// Streaming reader of a CSV with three named number columns (any column order; other
/// columns are ignored). Holds one record at a time.
pub struct TripleReader {
    path: PathBuf,
    reader: csv::Reader<Bounded<File>>,
    /// Where the current record starts, for the bound on its length.
    mark: Arc<AtomicU64>,
    /// The line where the reader stood after the last record (or the header).
    after: u64,
    names: [&'static str; 3],
    columns: [usize; 3],
    record: csv::StringRecord,
    line: u64,
}

impl TripleReader {
    /// Open the file (`what` names it in messages, e.g. "pose file") and check that its
    /// header has the three columns `names`.
    pub fn open(path: &Path, what: &str, names: [&'static str; 3]) -> Result<Self, InputError> {
        let shown = path.display().to_string();
        let file = File::open(path)
            .map_err(|e| InputError(format!("{shown}: cannot read the {what}: {e}")))?;
        let (file, mark) = Bounded::new(file);
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_reader(file);
        let header = reader
            .headers()
            .map_err(|e| header_error(&shown, &e))?
            .clone();
        mark.store(reader.position().byte(), Ordering::Relaxed);
        let after = reader.position().line();
        let mut columns = [0usize; 3];
        for (c, name) in names.iter().enumerate() {
            columns[c] = header.iter().position(|h| h == *name).ok_or_else(|| {
                InputError(format!(
                    "{shown}:1: header: column '{name}' is missing (expected {}, got '{}')",
                    names.join(","),
                    excerpt(&header.iter().collect::<Vec<_>>().join(","), 200)
                ))
            })?;
        }
        Ok(Self {
            path: path.to_path_buf(),
            reader,
            mark,
            after,
            names,
            columns,
            record: csv::StringRecord::new(),
            line: 1,
        })
    }

    /// The file line of the last record read (1 = the header).
    pub fn line(&self) -> u64 {
        self.line
    }

    /// The next row's three numbers, `None` at the end of the file.
    pub fn next_triple(&mut self) -> Result<Option<[f64; 3]>, InputError> {
        let shown = || self.path.display().to_string();
        match self.reader.read_record(&mut self.record) {
            Ok(false) => Ok(None),
            Ok(true) => {
                let line = self.record.position().map(|p| p.line()).unwrap_or(0);
                self.line = line;
                self.mark
                    .store(self.reader.position().byte(), Ordering::Relaxed);
                self.after = self.reader.position().line();
                let mut v = [0.0; 3];
                for (slot, (name, column)) in v.iter_mut().zip(self.names.iter().zip(self.columns))
                {
                    let field = self.record.get(column).ok_or_else(|| {
                        InputError(format!("{}:{line}: {name}: the field is missing", shown()))
                    })?;
                    *slot = parse_number(field, &|| format!("{}:{line}: {name}", shown()))?;
                }
                Ok(Some(v))
            }
            Err(e) => {
                if let csv::ErrorKind::Io(io) = e.kind() {
                    if is_too_long(io) {
                        // The record starts where the reader stood after the last one (blank
                        // lines before it are counted to it).
                        return Err(record_too_long(&shown(), self.after));
                    }
                }
                let line = e
                    .position()
                    .map(|p| p.line().to_string())
                    .unwrap_or_else(|| "?".into());
                Err(InputError(format!(
                    "{}:{line}: {}",
                    shown(),
                    csv_problem(&e)
                )))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Found by fuzzing (`tests/fuzz_regressions/pose_csv/quoted_line_break_in_message`): a
    /// quoted field with a line break made a two-line message; a long one, a huge message.
    #[test]
    fn bad_number_text_is_escaped_and_cut() {
        let what = || "p.csv:2: xi_z".to_string();
        let e = parse_number("0.\r\n\"0.3", &what).unwrap_err().to_string();
        assert_eq!(e, "p.csv:2: xi_z: '0.\\r\\n\\\"0.3' is not a number");
        let e = parse_number(&"x".repeat(100_000), &what)
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            format!("p.csv:2: xi_z: '{}…' is not a number", "x".repeat(40))
        );
        let e = parse_number("abc", &what).unwrap_err().to_string();
        assert_eq!(e, "p.csv:2: xi_z: 'abc' is not a number");
    }

    /// A path-file record over the limit is refused at the line after the last record
    /// (here the one it starts on), with the rows before it read; a quoted record of many short
    /// lines too.
    #[test]
    fn triple_reader_bounds_a_record() {
        let dir = tempfile::tempdir().unwrap();
        let names = ["theta1", "theta2", "theta3"];
        for (i, tail) in [
            "1".repeat(3_000_000),
            format!("\"{}\"", "1\n".repeat(2_000_000)),
        ]
        .iter()
        .enumerate()
        {
            let p = dir.path().join(format!("path{i}.csv"));
            std::fs::write(
                &p,
                format!("theta1,theta2,theta3\n0,0.5,1\n0,0.5,1\n{tail},1,2\n"),
            )
            .unwrap();
            let mut r = TripleReader::open(&p, "path file", names).unwrap();
            assert_eq!(r.next_triple().unwrap(), Some([0.0, 0.5, 1.0]));
            assert_eq!(r.next_triple().unwrap(), Some([0.0, 0.5, 1.0]));
            let e = r.next_triple().unwrap_err().to_string();
            let want = format!("{}:4: the record is longer than 1048576 bytes", p.display());
            assert!(e.starts_with(&want), "{e}");
        }
        let p = dir.path().join("header.csv");
        std::fs::write(&p, "t".repeat(2_000_000)).unwrap();
        let e = TripleReader::open(&p, "path file", names)
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains(":1: the record is longer than"), "{e}");
    }
}
