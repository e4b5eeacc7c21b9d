//! Bad input: the error type that the binary turns into exit status 2, and the readers that
//! produce it (design file, `--pose`, `--grid`, the actuated-angle CSV of `fk --path`; the pose
//! CSV is read by [`crate::pose_csv`]).

use std::fmt;
use std::fs::File;
use std::path::{Path, PathBuf};
use uru3::design_file::DesignFile;
use uru3::pose::Pose;
use uru3::workspace::Resolution;

/// Bad user input: a one-line message naming the file, line and field where known.
#[derive(Debug)]
pub struct InputError(pub String);

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for InputError {}

/// Load and validate a design file.
pub fn load_design(path: &Path) -> Result<DesignFile, InputError> {
    DesignFile::load(path).map_err(|e| InputError(e.to_string()))
}

/// Parse one finite number (surrounding whitespace ignored); `what` names the field in the
/// message.
pub fn parse_number(text: &str, what: &dyn Fn() -> String) -> Result<f64, InputError> {
    let t = text.trim();
    match t.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(v) => Err(InputError(format!(
            "{}: {v} is not a finite number",
            what()
        ))),
        Err(_) => Err(InputError(format!("{}: '{t}' is not a number", what()))),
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
    if n_x < 2 || n_z < 3 || n_x * n_z > 100_000_000 {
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

/// Parse `--pose XI_Z,XI_X,PHI` (radians).
pub fn parse_pose(text: &str) -> Result<Pose, InputError> {
    parse_triple(text, "--pose", POSE_COLUMNS).map(|[z, x, p]| Pose::new(z, x, p))
}

/// Streaming reader of a CSV with three named number columns (any column order; other
/// columns are ignored). Holds one record at a time.
pub struct TripleReader {
    path: PathBuf,
    reader: csv::Reader<File>,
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
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_reader(file);
        let header = reader
            .headers()
            .map_err(|e| InputError(format!("{shown}:1: cannot read the header: {e}")))?
            .clone();
        let mut columns = [0usize; 3];
        for (c, name) in names.iter().enumerate() {
            columns[c] = header.iter().position(|h| h == *name).ok_or_else(|| {
                InputError(format!(
                    "{shown}:1: header: column '{name}' is missing (expected {}, got '{}')",
                    names.join(","),
                    header.iter().collect::<Vec<_>>().join(",")
                ))
            })?;
        }
        Ok(Self {
            path: path.to_path_buf(),
            reader,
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
                let line = e
                    .position()
                    .map(|p| p.line().to_string())
                    .unwrap_or_else(|| "?".into());
                let msg = match e.kind() {
                    csv::ErrorKind::UnequalLengths {
                        expected_len, len, ..
                    } => {
                        format!("row has {len} fields, the header has {expected_len}")
                    }
                    _ => e.to_string(),
                };
                Err(InputError(format!("{}:{line}: {msg}", shown())))
            }
        }
    }
}
