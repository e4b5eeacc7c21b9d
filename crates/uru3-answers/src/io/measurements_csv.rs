//! The calibration files: the measurement file (the encoder readings of each pose of a built
//! mechanism and what was measured there) and the marker-coordinates file (points fixed on the
//! platform), read with errors that name the file, the line and the column, and written so
//! that reading back gives the same numbers.
//!
//! A measurement file is CSV with a header, one pose a row, rows in any order:
//!
//! - `theta1,theta2,theta3`: the encoder readings (rad), in every row;
//! - the platform's orientation `R` (P in B), either `qw,qx,qy,qz` (a unit quaternion, w
//!   first; its norm must be 1 within [`QUATERNION_NORM_TOLERANCE`], and it is normalised) or
//!   `xi_z,xi_x,phi` (the Z-X-Z angles of a pose, rad), not both;
//! - markers `m1_x,m1_y,m1_z, m2_x, …`: positions of points fixed on the platform in the
//!   measuring instrument's frame I (the design's length unit), numbered 1..K without gaps.
//!
//! A blank cell is "not measured in this row"; the orientation, and each marker, is blank as a
//! whole or given as a whole, and a row measures something. The marker-coordinates file,
//! `marker,x,y,z`, gives each marker's position in the platform frame P (the design's length
//! unit), every marker 1..K once, in any order.
//!
//! Files are read whole, at most [`MAX_CALIBRATION_FILE_BYTES`]: a calibration takes some
//! hundreds of poses, far below that, and the cap keeps `/dev/zero` or a huge file named by
//! mistake from growing memory. Comment lines are not allowed (as in the pose CSV): a `#`
//! line is a row like any other. Numbers are written with `{:?}`, the shortest text that
//! reads back as the same `f64`.

use crate::io::input::{csv_problem, number, InputError};
use crate::io::pose_csv::skipped_line_breaks;
use nalgebra::{Quaternion, Rotation3, UnitQuaternion, Vector3};
use std::io::Read;
use std::path::Path;
use uru3::calibration::measurement::{Measurement, MeasurementSet, OrientationForm};
use uru3::io::toml_text::excerpt;
use uru3::model::mechanism::shown;
use uru3::model::pose::Pose;

/// The largest calibration file read, in bytes (16 MiB): some 100,000 rows of a measurement
/// file with three markers.
pub const MAX_CALIBRATION_FILE_BYTES: usize = 16 << 20;

/// The most markers a file may number: a handful of points is what an instrument tracks on a
/// platform; the bound keeps a row's memory (32 bytes a marker, blank or not) within a few
/// times its text.
pub const MAX_MARKERS: usize = 100;

/// How far from 1 a measured quaternion's norm may be: a measured quaternion is unit up to
/// the instrument's rounding, which is far below this; a larger difference is a wrong column
/// or a wrong number, not noise, and is refused rather than silently normalised.
pub const QUATERNION_NORM_TOLERANCE: f64 = 1e-6;

/// The encoder columns.
const THETA: [&str; 3] = ["theta1", "theta2", "theta3"];
/// The quaternion columns, w first.
const QUATERNION: [&str; 4] = ["qw", "qx", "qy", "qz"];
/// The Z-X-Z angle columns.
const ANGLES: [&str; 3] = ["xi_z", "xi_x", "phi"];
/// The axes of a marker's columns.
const AXES: [&str; 3] = ["x", "y", "z"];
/// The columns of a marker-coordinates file.
const MARKER_FILE: [&str; 4] = ["marker", "x", "y", "z"];

/// A calibration file that cannot be read: where and why, on one line
/// (`FILE:LINE: column NAME: what is wrong`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{path}{}{}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default(), column.as_ref().map(|c| format!(": column {c}")).unwrap_or_default())]
pub struct MeasurementFileError {
    /// The file as given.
    pub path: String,
    /// The 1-based line, where known (1 is the header).
    pub line: Option<u64>,
    /// The column at fault, where one is.
    pub column: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl From<MeasurementFileError> for InputError {
    fn from(e: MeasurementFileError) -> Self {
        InputError(e.to_string())
    }
}

/// A problem of one row or the header: the column at fault (if one is) and the message.
type Problem = (Option<String>, String);

/// A problem at a named column.
fn at(column: &str, message: String) -> Problem {
    (Some(column.to_string()), message)
}

/// A calibration file read whole, and its csv reader.
struct CsvText {
    shown: String,
    data: Vec<u8>,
}

impl CsvText {
    /// Read at most [`MAX_CALIBRATION_FILE_BYTES`] of `path` (`what` names it in messages).
    fn read(path: &Path, what: &str) -> Result<Self, MeasurementFileError> {
        let shown = path.display().to_string();
        let fail = |message: String| MeasurementFileError {
            path: shown.clone(),
            line: None,
            column: None,
            message,
        };
        let mut data = Vec::new();
        std::fs::File::open(path)
            .and_then(|f| {
                f.take(MAX_CALIBRATION_FILE_BYTES as u64 + 1)
                    .read_to_end(&mut data)
            })
            .map_err(|e| fail(format!("cannot read the {what}: {e}")))?;
        if data.len() > MAX_CALIBRATION_FILE_BYTES {
            return Err(fail(format!(
                "the {what} is larger than {MAX_CALIBRATION_FILE_BYTES} bytes (16 MiB), the limit of a {what}"
            )));
        }
        Ok(Self { shown, data })
    }

    /// Text given in memory (`shown` names it in messages), at most
    /// [`MAX_CALIBRATION_FILE_BYTES`] as a file.
    fn from_text(shown: &str, text: &str, what: &str) -> Result<Self, MeasurementFileError> {
        if text.len() > MAX_CALIBRATION_FILE_BYTES {
            return Err(MeasurementFileError {
                path: shown.to_string(),
                line: None,
                column: None,
                message: format!(
                    "the {what} is larger than {MAX_CALIBRATION_FILE_BYTES} bytes (16 MiB), the limit of a {what}"
                ),
            });
        }
        Ok(Self {
            shown: shown.to_string(),
            data: text.as_bytes().to_vec(),
        })
    }

    fn error(&self, line: u64, (column, message): Problem) -> MeasurementFileError {
        MeasurementFileError {
            path: self.shown.clone(),
            line: Some(line),
            column,
            message,
        }
    }

    /// The line on which the record at `pos` starts (the csv crate's position stands before
    /// the blank lines and CRLF ends it skips first).
    fn line(&self, pos: Option<&csv::Position>) -> u64 {
        pos.map_or(1, |p| {
            let rest = usize::try_from(p.byte())
                .ok()
                .and_then(|b| self.data.get(b..))
                .unwrap_or_default();
            p.line() + skipped_line_breaks(rest)
        })
    }

    /// The reader (fields trimmed, every row as long as the header) and the header's names.
    fn open(&self) -> Result<(csv::Reader<&[u8]>, Vec<String>), MeasurementFileError> {
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_reader(&self.data[..]);
        let header = reader
            .headers()
            .map_err(|e| self.error(1, (None, format!("cannot read the header: {e}"))))?
            .iter()
            .map(str::to_string)
            .collect();
        Ok((reader, header))
    }

    /// The next record and its line, `None` at the end of the file.
    fn next(
        &self,
        reader: &mut csv::Reader<&[u8]>,
        record: &mut csv::StringRecord,
    ) -> Result<Option<u64>, MeasurementFileError> {
        match reader.read_record(record) {
            Ok(false) => Ok(None),
            Ok(true) => Ok(Some(self.line(record.position()))),
            Err(e) => Err(self.error(self.line(e.position()), (None, csv_problem(&e)))),
        }
    }
}

/// The header's columns by name: each known name's column index, or the problem (unknown,
/// unnamed or repeated columns). `known` maps a name to its slot among `slots`.
fn header_slots(
    header: &[String],
    slots: usize,
    known: impl Fn(&str) -> Option<usize>,
    expected: &str,
) -> Result<Vec<Option<usize>>, Problem> {
    let mut found = vec![None; slots];
    for (c, name) in header.iter().enumerate() {
        if name.is_empty() {
            return Err(at(
                &format!("#{}", c + 1),
                format!("the header's column {} has no name", c + 1),
            ));
        }
        let Some(slot) = known(name) else {
            return Err(at(
                &excerpt(name, 40),
                format!("unknown column (the columns are {expected})"),
            ));
        };
        if let Some(first) = found[slot] {
            return Err(at(
                name,
                format!(
                    "appears twice in the header (columns {} and {})",
                    first + 1,
                    c + 1
                ),
            ));
        }
        found[slot] = Some(c);
    }
    Ok(found)
}

/// The columns of a measurement file: a slot per name (three readings, four quaternion
/// components, three angles, then three per marker).
fn measurement_slot(name: &str) -> Option<usize> {
    let fixed = THETA.iter().chain(&QUATERNION).chain(&ANGLES);
    if let Some(i) = fixed.clone().position(|n| *n == name) {
        return Some(i);
    }
    let (k, axis) = name.strip_prefix('m')?.split_once('_')?;
    let number_ok = !k.is_empty() && k.len() <= 3 && k.bytes().all(|b| b.is_ascii_digit());
    let k: usize = k
        .parse()
        .ok()
        .filter(|_| number_ok && !k.starts_with('0'))?;
    let axis = AXES.iter().position(|a| *a == axis)?;
    (k <= MAX_MARKERS).then_some(fixed.count() + 3 * (k - 1) + axis)
}

/// The name of a measurement file's slot.
fn measurement_column(slot: usize) -> String {
    let fixed: Vec<&str> = THETA
        .iter()
        .chain(&QUATERNION)
        .chain(&ANGLES)
        .copied()
        .collect();
    match fixed.get(slot) {
        Some(n) => n.to_string(),
        None => {
            let m = slot - fixed.len();
            format!("m{}_{}", m / 3 + 1, AXES[m % 3])
        }
    }
}

/// Where a measurement file's columns are.
struct Layout {
    theta: [usize; 3],
    /// The orientation's form and columns (4 or 3).
    orientation: Option<(OrientationForm, Vec<usize>)>,
    /// Each marker's `x, y, z` columns.
    markers: Vec<[usize; 3]>,
}

/// The present names of a group given in part, for a message.
fn present(names: &[String], found: &[Option<usize>]) -> String {
    names
        .iter()
        .zip(found)
        .filter(|(_, f)| f.is_some())
        .map(|(n, _)| n.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

/// A group of columns (an orientation form, a marker): all present, none, or the problem at
/// the first missing one.
fn group(
    names: &[String],
    found: &[Option<usize>],
    what: &str,
) -> Result<Option<Vec<usize>>, Problem> {
    match found.iter().position(Option::is_none) {
        None => Ok(Some(found.iter().flatten().copied().collect())),
        Some(_) if found.iter().all(Option::is_none) => Ok(None),
        Some(missing) => Err(at(
            &names[missing],
            format!(
                "missing: the header has {}, and {what} needs {}",
                present(names, found),
                names.join(",")
            ),
        )),
    }
}

impl Layout {
    fn new(header: &[String]) -> Result<Self, Problem> {
        let slots = THETA.len() + QUATERNION.len() + ANGLES.len() + 3 * MAX_MARKERS;
        let expected = format!("theta1,theta2,theta3, qw,qx,qy,qz or xi_z,xi_x,phi, and m1_x,m1_y,m1_z, m2_x, … for markers 1 to at most {MAX_MARKERS}");
        let found = header_slots(header, slots, measurement_slot, &expected)?;
        let names = |range: std::ops::Range<usize>| -> Vec<String> {
            range.map(measurement_column).collect()
        };
        let mut theta = [0; 3];
        for (i, t) in theta.iter_mut().enumerate() {
            *t = found[i].ok_or_else(|| {
                at(
                    THETA[i],
                    format!(
                        "missing: a measurement file has theta1,theta2,theta3 (got '{}')",
                        excerpt(&header.join(","), 200)
                    ),
                )
            })?;
        }
        let q = group(&names(3..7), &found[3..7], "a quaternion")?;
        let a = group(&names(7..10), &found[7..10], "an orientation by angles")?;
        let orientation = match (q, a) {
            (Some(_), Some(_)) => {
                return Err(at(
                    ANGLES[0],
                    "the header gives the orientation twice, as qw,qx,qy,qz and as xi_z,xi_x,phi: keep one form".into(),
                ))
            }
            (Some(c), None) => Some((OrientationForm::Quaternion, c)),
            (None, Some(c)) => Some((OrientationForm::Angles, c)),
            (None, None) => None,
        };
        let marker_found = &found[10..];
        let count = marker_found
            .iter()
            .rposition(Option::is_some)
            .map_or(0, |s| s / 3 + 1);
        let mut markers = Vec::with_capacity(count);
        for k in 0..count {
            let cols = &marker_found[3 * k..3 * k + 3];
            let names = names(10 + 3 * k..13 + 3 * k);
            if cols.iter().all(Option::is_none) {
                return Err(at(
                    &names[0],
                    format!(
                        "missing: the header has markers up to m{count}, and markers are numbered 1..{count} without gaps"
                    ),
                ));
            }
            let c = group(&names, cols, &format!("marker {}", k + 1))?.unwrap_or_default();
            markers.push([c[0], c[1], c[2]]);
        }
        if orientation.is_none() && markers.is_empty() {
            return Err((
                None,
                "the header has no orientation (qw,qx,qy,qz or xi_z,xi_x,phi) and no markers (m1_x,m1_y,m1_z, …): its rows would measure nothing".into(),
            ));
        }
        Ok(Self {
            theta,
            orientation,
            markers,
        })
    }

    /// One row as a measurement on `line`.
    fn row(
        &self,
        record: &csv::StringRecord,
        line: u64,
        header: &[String],
    ) -> Result<Measurement, Problem> {
        let cell = |c: usize| record.get(c).unwrap_or("");
        let value = |c: usize| number(cell(c)).map_err(|m| at(&header[c], m));
        let mut readings = [0.0; 3];
        for (r, &c) in readings.iter_mut().zip(&self.theta) {
            if cell(c).is_empty() {
                return Err(at(
                    &header[c],
                    "blank: every row needs the three encoder readings (rad)".into(),
                ));
            }
            *r = value(c)?;
        }
        // A group is blank as a whole or given whole.
        let whole = |cols: &[usize], what: &str| -> Result<Option<Vec<f64>>, Problem> {
            let blank: Vec<bool> = cols.iter().map(|&c| cell(c).is_empty()).collect();
            if blank.iter().all(|b| *b) {
                return Ok(None);
            }
            let values = cols
                .iter()
                .zip(&blank)
                .filter(|(_, b)| !**b)
                .map(|(&c, _)| value(c))
                .collect::<Result<Vec<f64>, Problem>>()?;
            if let Some(i) = blank.iter().position(|b| *b) {
                let given: Vec<&str> = cols
                    .iter()
                    .zip(&blank)
                    .filter(|(_, b)| !**b)
                    .map(|(&c, _)| header[c].as_str())
                    .collect();
                return Err(at(
                    &header[cols[i]],
                    format!(
                        "blank while {} given: {what} is measured whole or left blank whole",
                        given.join(", ") + if given.len() == 1 { " is" } else { " are" }
                    ),
                ));
            }
            Ok(Some(values))
        };
        let orientation = match &self.orientation {
            None => None,
            Some((form, cols)) => match whole(cols, "the orientation")? {
                None => None,
                Some(v) => Some(match form {
                    OrientationForm::Quaternion => {
                        let q = Quaternion::new(v[0], v[1], v[2], v[3]);
                        let norm = safe_norm(&v);
                        if (norm - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
                            return Err(at(
                                &header[cols[0]],
                                format!(
                                    "the quaternion ({}, {}, {}, {}) has norm {}, not 1 within {QUATERNION_NORM_TOLERANCE:e}",
                                    shown(v[0]), shown(v[1]), shown(v[2]), shown(v[3]), shown(norm)
                                ),
                            ));
                        }
                        UnitQuaternion::from_quaternion(q).to_rotation_matrix()
                    }
                    OrientationForm::Angles => {
                        Rotation3::from_matrix_unchecked(Pose::new(v[0], v[1], v[2]).rotation())
                    }
                }),
            },
        };
        let mut markers = Vec::with_capacity(self.markers.len());
        for (k, cols) in self.markers.iter().enumerate() {
            let m = whole(cols, &format!("marker {}", k + 1))?;
            markers.push(m.map(|v| Vector3::new(v[0], v[1], v[2])));
        }
        if orientation.is_none() && markers.iter().all(Option::is_none) {
            return Err((
                None,
                "the row measures nothing: its orientation and every marker are blank".into(),
            ));
        }
        Ok(Measurement {
            line: line as usize,
            readings,
            orientation,
            markers,
        })
    }
}

/// The Euclidean norm of finite numbers, without overflow or underflow on the way.
fn safe_norm(v: &[f64]) -> f64 {
    let m = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if m == 0.0 {
        return 0.0;
    }
    m * v.iter().map(|x| (x / m) * (x / m)).sum::<f64>().sqrt()
}

/// Read a measurement file (module docs). Each [`Measurement`]'s `line` is its 1-based file
/// line; rows are in file order.
pub fn read_measurements(path: &Path) -> Result<MeasurementSet, MeasurementFileError> {
    measurements(&CsvText::read(path, "measurement file")?)
}

/// [`read_measurements`] of a measurement file's text; `shown` names it in messages.
pub fn parse_measurements(shown: &str, text: &str) -> Result<MeasurementSet, MeasurementFileError> {
    measurements(&CsvText::from_text(shown, text, "measurement file")?)
}

/// The rows of a measurement file read whole.
fn measurements(text: &CsvText) -> Result<MeasurementSet, MeasurementFileError> {
    let (mut reader, header) = text.open()?;
    let layout = Layout::new(&header).map_err(|p| text.error(1, p))?;
    let mut rows = Vec::new();
    let mut record = csv::StringRecord::new();
    while let Some(line) = text.next(&mut reader, &mut record)? {
        rows.push(
            layout
                .row(&record, line, &header)
                .map_err(|p| text.error(line, p))?,
        );
    }
    Ok(MeasurementSet {
        rows,
        orientation_form: layout.orientation.as_ref().map(|(f, _)| *f),
        marker_count: layout.markers.len(),
    })
}

/// A measurement file's text for `set`: the header its form and marker count declare, one row
/// per measurement in order (blank cells where not measured). A set without an orientation
/// form writes its rows' orientations, if any, as quaternions (w ≥ 0). The readings and marker
/// positions read back bit for bit; an orientation reads back as the rotation of the written
/// quaternion or angles, the same to a few units in the last place (a rotation matrix is not
/// exactly a function of the four or three numbers that encode it).
pub fn measurements_to_csv(set: &MeasurementSet) -> String {
    let form = set.orientation_form.or_else(|| {
        set.rows
            .iter()
            .any(|r| r.orientation.is_some())
            .then_some(OrientationForm::Quaternion)
    });
    let mut header: Vec<String> = THETA.iter().map(|s| s.to_string()).collect();
    let width = match form {
        Some(OrientationForm::Quaternion) => 4,
        Some(OrientationForm::Angles) => 3,
        None => 0,
    };
    match form {
        Some(OrientationForm::Quaternion) => header.extend(QUATERNION.map(String::from)),
        Some(OrientationForm::Angles) => header.extend(ANGLES.map(String::from)),
        None => {}
    }
    for k in 1..=set.marker_count {
        header.extend(AXES.map(|a| format!("m{k}_{a}")));
    }
    let mut out = header.join(",");
    out.push('\n');
    let blanks = |n: usize| vec![String::new(); n];
    for row in &set.rows {
        let mut cells: Vec<String> = row.readings.iter().map(|x| format!("{x:?}")).collect();
        let orientation = row.orientation.as_ref().map(|r| match form {
            Some(OrientationForm::Angles) => {
                let p = Pose::from_rotation(r.matrix());
                vec![p.xi_z, p.xi_x, p.phi]
            }
            _ => {
                let q = UnitQuaternion::from_rotation_matrix(r);
                let s = if q.w < 0.0 { -1.0 } else { 1.0 };
                vec![s * q.w, s * q.i, s * q.j, s * q.k]
            }
        });
        match orientation {
            Some(v) => cells.extend(v.iter().map(|x| format!("{x:?}"))),
            None => cells.extend(blanks(width)),
        }
        for k in 0..set.marker_count {
            match row.markers.get(k).copied().flatten() {
                Some(m) => cells.extend(m.iter().map(|x| format!("{x:?}"))),
                None => cells.extend(blanks(3)),
            }
        }
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    out
}

/// Read a marker-coordinates file (`marker,x,y,z`; module docs): marker `k`'s position in
/// the platform frame P (the design's length unit) at index `k − 1`.
pub fn read_marker_coordinates(path: &Path) -> Result<Vec<Vector3<f64>>, MeasurementFileError> {
    marker_coordinates(&CsvText::read(path, "marker file")?)
}

/// [`read_marker_coordinates`] of a marker file's text; `shown` names it in messages.
pub fn parse_marker_coordinates(
    shown: &str,
    text: &str,
) -> Result<Vec<Vector3<f64>>, MeasurementFileError> {
    marker_coordinates(&CsvText::from_text(shown, text, "marker file")?)
}

/// The markers of a marker file read whole.
fn marker_coordinates(text: &CsvText) -> Result<Vec<Vector3<f64>>, MeasurementFileError> {
    let (mut reader, header) = text.open()?;
    let found = header_slots(
        &header,
        4,
        |n| MARKER_FILE.iter().position(|m| *m == n),
        "marker,x,y,z",
    )
    .map_err(|p| text.error(1, p))?;
    let mut cols = [0; 4];
    for (i, c) in cols.iter_mut().enumerate() {
        *c = found[i].ok_or_else(|| {
            text.error(
                1,
                at(
                    MARKER_FILE[i],
                    format!(
                        "missing: a marker file has marker,x,y,z (got '{}')",
                        excerpt(&header.join(","), 200)
                    ),
                ),
            )
        })?;
    }
    // Each marker's position and the line that gave it.
    let mut given: Vec<Option<(Vector3<f64>, u64)>> = Vec::new();
    let (mut highest, mut highest_line) = (0, 1);
    let mut record = csv::StringRecord::new();
    while let Some(line) = text.next(&mut reader, &mut record)? {
        let cell = |i: usize| record.get(cols[i]).unwrap_or("");
        let fail = |i: usize, m: String| text.error(line, at(MARKER_FILE[i], m));
        let k = cell(0);
        let k = match k.parse::<usize>() {
            Ok(k) if (1..=MAX_MARKERS).contains(&k) => k,
            _ if k.is_empty() => return Err(fail(0, "blank: every row names its marker".into())),
            _ => {
                return Err(fail(
                    0,
                    format!(
                        "'{}' is not a marker number (an integer from 1 to {MAX_MARKERS})",
                        excerpt(k, 40)
                    ),
                ))
            }
        };
        let mut v = Vector3::zeros();
        for i in 0..3 {
            if cell(i + 1).is_empty() {
                return Err(fail(
                    i + 1,
                    format!(
                        "blank: marker {k} needs x,y,z (platform frame, the design's length unit)"
                    ),
                ));
            }
            v[i] = number(cell(i + 1)).map_err(|m| fail(i + 1, m))?;
        }
        if given.len() < k {
            given.resize(k, None);
        }
        if let Some((_, first)) = given[k - 1] {
            return Err(fail(
                0,
                format!("marker {k} is given twice (lines {first} and {line})"),
            ));
        }
        given[k - 1] = Some((v, line));
        if k > highest {
            (highest, highest_line) = (k, line);
        }
    }
    if given.is_empty() {
        return Err(text.error(1, (None, "the marker file lists no markers".into())));
    }
    let mut markers = Vec::with_capacity(given.len());
    for (i, g) in given.iter().enumerate() {
        match g {
            Some((v, _)) => markers.push(*v),
            None => {
                return Err(text.error(
                    highest_line,
                    at(
                        "marker",
                        format!(
                            "marker {highest} needs markers 1..{highest} without gaps, and marker {} is missing",
                            i + 1
                        ),
                    ),
                ))
            }
        }
    }
    Ok(markers)
}

/// A marker-coordinates file's text: marker `k` (from 1) at `markers[k − 1]`, in the platform
/// frame P (the design's length unit); reads back bit for bit.
pub fn marker_coordinates_to_csv(markers: &[Vector3<f64>]) -> String {
    let mut out = MARKER_FILE.join(",");
    out.push('\n');
    for (k, m) in markers.iter().enumerate() {
        out.push_str(&format!("{},{:?},{:?},{:?}\n", k + 1, m.x, m.y, m.z));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3;
    use proptest::prelude::*;
    use std::io::Write;

    /// `text` in a temporary file, read by `read`; the file's name comes back for messages.
    fn with_file<T>(text: &[u8], read: impl Fn(&Path) -> T) -> (T, String) {
        let mut f = tempfile::NamedTempFile::new().unwrap();
        f.write_all(text).unwrap();
        (read(f.path()), f.path().display().to_string())
    }

    /// The message reading `text` as a measurement file gives, with the file's name as `P`.
    fn measurement_error(text: &str) -> String {
        let (r, p) = with_file(text.as_bytes(), read_measurements);
        r.unwrap_err().to_string().replacen(&p, "P", 1)
    }

    fn marker_error(text: &str) -> String {
        let (r, p) = with_file(text.as_bytes(), read_marker_coordinates);
        r.unwrap_err().to_string().replacen(&p, "P", 1)
    }

    fn measurements(text: &str) -> MeasurementSet {
        with_file(text.as_bytes(), read_measurements).0.unwrap()
    }

    /// `R` of a unit quaternion by the Euler–Rodrigues formula, `I + 2w[v]× + 2[v]×²`: a route
    /// independent of nalgebra's conversion.
    fn rodrigues(w: f64, x: f64, y: f64, z: f64) -> Matrix3<f64> {
        let k = Matrix3::new(0.0, -z, y, z, 0.0, -x, -y, x, 0.0);
        Matrix3::identity() + 2.0 * w * k + 2.0 * k * k
    }

    /// `R = Rz(xi_z) Rx(xi_x) Rz(phi)` from the elementary rotations written out.
    fn zxz(z: f64, x: f64, p: f64) -> Matrix3<f64> {
        let rz =
            |a: f64| Matrix3::new(a.cos(), -a.sin(), 0.0, a.sin(), a.cos(), 0.0, 0.0, 0.0, 1.0);
        let rx = Matrix3::new(1.0, 0.0, 0.0, 0.0, x.cos(), -x.sin(), 0.0, x.sin(), x.cos());
        rz(z) * rx * rz(p)
    }

    const H: &str = "theta1,theta2,theta3,qw,qx,qy,qz,m1_x,m1_y,m1_z\n";

    #[test]
    fn reads_both_orientation_forms_blanks_and_lines() {
        let (s, c) = (0.6f64.sin(), 0.6f64.cos());
        let text = format!(
            "{H}0.1,0.2,0.3,{c},{s},0,0,,,\n-1e-3, 2 ,3,,,,,1.5,-2.5,1e-7\n0,0,0,1,0,0,0,0,0,0\n"
        );
        let set = measurements(&text);
        assert_eq!(set.orientation_form, Some(OrientationForm::Quaternion));
        assert_eq!(set.marker_count, 1);
        let lines: Vec<usize> = set.rows.iter().map(|r| r.line).collect();
        assert_eq!(lines, [2, 3, 4]);
        assert_eq!(set.rows[0].readings, [0.1, 0.2, 0.3]);
        assert_eq!(set.rows[0].markers, [None]);
        let r = set.rows[0].orientation.unwrap();
        assert!((r.matrix() - rodrigues(c, s, 0.0, 0.0)).amax() < 1e-15);
        assert_eq!(set.rows[1].orientation, None);
        assert_eq!(set.rows[1].markers, [Some(Vector3::new(1.5, -2.5, 1e-7))]);
        // Angles: xi_z, xi_x, phi in any column order.
        let text = "phi,theta3,xi_x,theta1,theta2,xi_z\n0.3,3,1.1,1,2,-0.7\n";
        let set = measurements(text);
        assert_eq!(set.orientation_form, Some(OrientationForm::Angles));
        assert_eq!(set.marker_count, 0);
        assert_eq!(set.rows[0].readings, [1.0, 2.0, 3.0]);
        let r = set.rows[0].orientation.unwrap();
        assert!((r.matrix() - zxz(-0.7, 1.1, 0.3)).amax() < 1e-15);
        // A quaternion off unit by less than the tolerance is normalised: (1 + 9e-7, 0, 0, 0)
        // is the identity, and a general one is the rotation of the normalised quaternion.
        let set = measurements(&format!(
            "{H}0,0,0,1.0000009,0,0,0,,,\n0,0,0,0.5,0.5,0.5,0.5000008,,,\n"
        ));
        assert_eq!(
            *set.rows[0].orientation.unwrap().matrix(),
            Matrix3::identity()
        );
        let n = (0.75f64 + 0.5000008f64.powi(2)).sqrt();
        let want = rodrigues(0.5 / n, 0.5 / n, 0.5 / n, 0.5000008 / n);
        assert!((set.rows[1].orientation.unwrap().matrix() - want).amax() < 1e-15);
    }

    /// Lines are those of the file, past CRLF endings and blank lines, in rows and in errors.
    #[test]
    fn lines_past_crlf_and_blank_lines() {
        let text = "theta1,theta2,theta3,m1_x,m1_y,m1_z\r\n\r\n1,2,3,4,5,6\r\n\r\n\r\n1,2,3,4,5,6\n\n7,8,9,1,2,3\n";
        let lines: Vec<usize> = measurements(text).rows.iter().map(|r| r.line).collect();
        assert_eq!(lines, [3, 6, 8]);
        let bad = text.replace("7,8,9", "7,x,9");
        assert_eq!(
            measurement_error(&bad),
            "P:8: column theta2: 'x' is not a number"
        );
        let bad = text.replacen(
            "1,2,3,4,5,6\r\n\r\n\r\n1,2,3,4,5,6",
            "1,2,3,4,5,6\r\n\r\n\r\n1,2,3,4,5",
            1,
        );
        assert_eq!(
            measurement_error(&bad),
            "P:6: row has 5 fields, the header has 6"
        );
        // With a byte-order mark, and no line break at the end.
        let set = measurements("\u{feff}theta1,theta2,theta3,m1_x,m1_y,m1_z\n1,2,3,4,5,6");
        assert_eq!(set.rows[0].line, 2);
    }

    #[test]
    fn header_rules_and_their_messages() {
        let expected = "the columns are theta1,theta2,theta3, qw,qx,qy,qz or xi_z,xi_x,phi, and m1_x,m1_y,m1_z, m2_x, … for markers 1 to at most 100";
        for (header, want) in [
            ("theta1,theta2,qw,qx,qy,qz", "P:1: column theta3: missing: a measurement file has theta1,theta2,theta3 (got 'theta1,theta2,qw,qx,qy,qz')".to_string()),
            ("", "P:1: column theta1: missing: a measurement file has theta1,theta2,theta3 (got '')".into()),
            ("theta1,theta2,theta3,qw,qx,qy,qz,foo", format!("P:1: column foo: unknown column ({expected})")),
            ("theta1,theta2,theta3,m0_x,m0_y,m0_z", format!("P:1: column m0_x: unknown column ({expected})")),
            ("theta1,theta2,theta3,m01_x", format!("P:1: column m01_x: unknown column ({expected})")),
            ("theta1,theta2,theta3,m101_x", format!("P:1: column m101_x: unknown column ({expected})")),
            ("theta1,theta2,theta3,m1_w", format!("P:1: column m1_w: unknown column ({expected})")),
            ("theta1,theta2,theta3,qw,qx,qy,qz,theta1", "P:1: column theta1: appears twice in the header (columns 1 and 8)".into()),
            ("theta1,theta2,theta3,m1_x,m1_y,m1_z, m1_y ", "P:1: column m1_y: appears twice in the header (columns 5 and 7)".into()),
            ("theta1,,theta2,theta3", "P:1: column #2: the header's column 2 has no name".into()),
            ("theta1,theta2,theta3,qw,qx,qy,qz,xi_z,xi_x,phi", "P:1: column xi_z: the header gives the orientation twice, as qw,qx,qy,qz and as xi_z,xi_x,phi: keep one form".into()),
            ("theta1,theta2,theta3,qw,qx,qy", "P:1: column qz: missing: the header has qw, qx, qy, and a quaternion needs qw,qx,qy,qz".into()),
            ("theta1,theta2,theta3,phi,xi_z", "P:1: column xi_x: missing: the header has xi_z, phi, and an orientation by angles needs xi_z,xi_x,phi".into()),
            ("theta1,theta2,theta3,m1_x,m1_y,m1_z,m3_x,m3_y,m3_z", "P:1: column m2_x: missing: the header has markers up to m3, and markers are numbered 1..3 without gaps".into()),
            ("theta1,theta2,theta3,m1_x,m1_z", "P:1: column m1_y: missing: the header has m1_x, m1_z, and marker 1 needs m1_x,m1_y,m1_z".into()),
            ("theta1,theta2,theta3", "P:1: the header has no orientation (qw,qx,qy,qz or xi_z,xi_x,phi) and no markers (m1_x,m1_y,m1_z, …): its rows would measure nothing".into()),
        ] {
            assert_eq!(measurement_error(&format!("{header}\n")), want, "{header}");
        }
        // Marker 100 is the last one allowed.
        let header: Vec<String> = (1..=100)
            .flat_map(|k| AXES.map(|a| format!("m{k}_{a}")))
            .collect();
        let text = format!("theta1,theta2,theta3,{}\n", header.join(","));
        assert_eq!(measurements(&text).marker_count, 100);
    }

    #[test]
    fn row_rules_and_their_messages() {
        for (row, want) in [
            ("0.1,,0.3,1,0,0,0,,,", "P:2: column theta2: blank: every row needs the three encoder readings (rad)"),
            ("0.1,abc,0.3,1,0,0,0,,,", "P:2: column theta2: 'abc' is not a number"),
            ("0.1,0.2,inf,1,0,0,0,,,", "P:2: column theta3: inf is not a finite number"),
            ("0.1,0.2,0.3,1,0,0,0,1e999,0,0", "P:2: column m1_x: inf is not a finite number"),
            ("0.1,0.2,0.3,NaN,0,0,0,,,", "P:2: column qw: NaN is not a finite number"),
            ("0,0,0,1,0,,0,,,", "P:2: column qy: blank while qw, qx, qz are given: the orientation is measured whole or left blank whole"),
            ("0,0,0,,,,,1,,", "P:2: column m1_y: blank while m1_x is given: marker 1 is measured whole or left blank whole"),
            ("0,0,0,1,0,,x,,,", "P:2: column qz: 'x' is not a number"),
            ("0,0,0,1.1,0,0,0,,,", "P:2: column qw: the quaternion (1.1, 0, 0, 0) has norm 1.1, not 1 within 1e-6"),
            ("0,0,0,0.5,0.5,0.5,0.5000021,,,", "P:2: column qw: the quaternion (0.5, 0.5, 0.5, 0.5000021) has norm 1.0000010500016536, not 1 within 1e-6"),
            ("0,0,0,0,0,0,0,,,", "P:2: column qw: the quaternion (0, 0, 0, 0) has norm 0, not 1 within 1e-6"),
            ("0,0,0,1e300,1e300,0,0,,,", "P:2: column qw: the quaternion (1e300, 1e300, 0, 0) has norm 1.4142135623730952e300, not 1 within 1e-6"),
            ("0,0,0,,,,,,,", "P:2: the row measures nothing: its orientation and every marker are blank"),
            ("0,0,0", "P:2: row has 3 fields, the header has 10"),
            ("# a note", "P:2: row has 1 fields, the header has 10"),
        ] {
            assert_eq!(measurement_error(&format!("{H}{row}\n")), want, "{row}");
        }
        // The first bad row is the one reported, after good ones.
        let text = format!("{H}0,0,0,1,0,0,0,,,\n0,0,0,1,0,0,0,,,\n0,0,,1,0,0,0,,,\n0,0\n");
        assert!(measurement_error(&text).starts_with("P:4: column theta3: blank"));
        // A header without rows is an empty set.
        assert_eq!(measurements(H).rows, []);
    }

    #[test]
    fn marker_file_rules_and_their_messages() {
        let (m, _) = with_file(
            b"z,marker,x,y\n-3,2,1e-7,0\n3, 1 ,-2,0.5\n",
            read_marker_coordinates,
        );
        assert_eq!(
            m.unwrap(),
            [Vector3::new(-2.0, 0.5, 3.0), Vector3::new(1e-7, 0.0, -3.0)]
        );
        for (text, want) in [
            ("marker,x,y\n", "P:1: column z: missing: a marker file has marker,x,y,z (got 'marker,x,y')"),
            ("marker,x,y,z,w\n", "P:1: column w: unknown column (the columns are marker,x,y,z)"),
            ("marker,x,y,z,x\n", "P:1: column x: appears twice in the header (columns 2 and 5)"),
            ("marker,x,y,z\n", "P:1: the marker file lists no markers"),
            ("marker,x,y,z\n,1,2,3\n", "P:2: column marker: blank: every row names its marker"),
            ("marker,x,y,z\n1.5,1,2,3\n", "P:2: column marker: '1.5' is not a marker number (an integer from 1 to 100)"),
            ("marker,x,y,z\n0,1,2,3\n", "P:2: column marker: '0' is not a marker number (an integer from 1 to 100)"),
            ("marker,x,y,z\n101,1,2,3\n", "P:2: column marker: '101' is not a marker number (an integer from 1 to 100)"),
            ("marker,x,y,z\n1,1,,3\n", "P:2: column y: blank: marker 1 needs x,y,z (platform frame, the design's length unit)"),
            ("marker,x,y,z\n1,1,2,-inf\n", "P:2: column z: -inf is not a finite number"),
            ("marker,x,y,z\n2,1,2,3\n1,0,0,0\n\n2,1,2,3\n", "P:5: column marker: marker 2 is given twice (lines 2 and 5)"),
            ("marker,x,y,z\n1,1,2,3\n3,0,0,0\n4,0,0,0\n", "P:4: column marker: marker 4 needs markers 1..4 without gaps, and marker 2 is missing"),
            ("marker,x,y,z\n1,1,2,3\n1,2\n", "P:3: row has 2 fields, the header has 4"),
        ] {
            assert_eq!(marker_error(text), want, "{text}");
        }
    }

    #[test]
    fn files_are_capped() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("big.csv");
        let mut text = H.to_string().into_bytes();
        text.resize(MAX_CALIBRATION_FILE_BYTES + 1, b'\n');
        std::fs::write(&p, &text).unwrap();
        let e = read_measurements(&p).unwrap_err().to_string();
        assert_eq!(e, format!("{}: the measurement file is larger than 16777216 bytes (16 MiB), the limit of a measurement file", p.display()));
        // At the cap it reads (blank lines only after the header).
        text.truncate(MAX_CALIBRATION_FILE_BYTES);
        std::fs::write(&p, &text).unwrap();
        assert_eq!(read_measurements(&p).unwrap().rows, []);
        let e = read_marker_coordinates(&dir.path().join("none.csv")).unwrap_err();
        assert!(
            e.to_string().contains(": cannot read the marker file: "),
            "{e}"
        );
    }

    /// A small deterministic generator (SplitMix64) for the sets of the property tests.
    struct Rng(u64);

    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^ (z >> 31)
        }

        fn below(&mut self, n: u64) -> u64 {
            self.next() % n
        }

        fn unit(&mut self) -> f64 {
            (self.next() >> 11) as f64 / (1u64 << 53) as f64
        }

        /// A finite number of any kind a file may hold.
        fn number(&mut self) -> f64 {
            match self.below(8) {
                0 => -0.0,
                1 => 5e-324 * (self.below(100) as f64 - 50.0),
                2 => Some(f64::from_bits(self.next()) % 1e300)
                    .filter(|x| x.is_finite())
                    .unwrap_or(1e-300),
                3 => self.below(2000) as f64 - 1000.0,
                _ => (self.unit() - 0.5) * 10f64.powi(self.below(12) as i32 - 6),
            }
        }

        fn vector(&mut self) -> Vector3<f64> {
            Vector3::new(self.number(), self.number(), self.number())
        }
    }

    /// A set as a file would give it: form, 0–4 markers, blanks, every row measuring
    /// something, lines 2, 3, … as written.
    fn generated_set(seed: u64) -> MeasurementSet {
        let mut g = Rng(seed);
        let form = [
            None,
            Some(OrientationForm::Quaternion),
            Some(OrientationForm::Angles),
        ][g.below(3) as usize];
        let marker_count = g.below(5) as usize;
        let marker_count = if form.is_none() {
            marker_count.max(1)
        } else {
            marker_count
        };
        let rows = (0..g.below(12))
            .map(|i| {
                let readings = [g.number(), g.number(), g.number()];
                let mut orientation = (form.is_some() && g.below(4) > 0).then(|| {
                    let axis = Vector3::new(g.unit() - 0.5, g.unit() - 0.5, g.unit() - 0.5);
                    let angle = std::f64::consts::PI * (g.unit() * 2.0 - 1.0);
                    UnitQuaternion::from_scaled_axis(axis.normalize() * angle).to_rotation_matrix()
                });
                let mut markers: Vec<_> = (0..marker_count)
                    .map(|_| (g.below(3) > 0).then(|| g.vector()))
                    .collect();
                if orientation.is_none() && markers.iter().all(Option::is_none) {
                    match markers.first_mut() {
                        Some(m) => *m = Some(g.vector()),
                        None => orientation = Some(Rotation3::identity()),
                    }
                }
                Measurement {
                    line: i as usize + 2,
                    readings,
                    orientation,
                    markers,
                }
            })
            .collect();
        MeasurementSet {
            rows,
            orientation_form: form,
            marker_count,
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 200, failure_persistence: None, ..ProptestConfig::default() })]

        /// Written and read back: the same rows, lines, form and markers, the readings and
        /// marker positions bit for bit, each orientation the same rotation to rounding.
        #[test]
        fn measurements_round_trip(seed in any::<u64>()) {
            let set = generated_set(seed);
            if let Err(m) = reads_back(&set) {
                prop_assert!(false, "{}", m);
            }
        }

        #[test]
        fn marker_coordinates_round_trip(seed in any::<u64>(), n in 1usize..8) {
            let mut g = Rng(seed);
            let markers: Vec<_> = (0..n).map(|_| g.vector()).collect();
            let (back, _) = with_file(marker_coordinates_to_csv(&markers).as_bytes(), read_marker_coordinates);
            let back = back.unwrap();
            prop_assert_eq!(back.len(), n);
            for (a, b) in markers.iter().zip(&back) {
                prop_assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits));
            }
        }

        /// A written file corrupted (a cell deleted, a header name changed, garbage inserted,
        /// the file cut short, a number replaced) is read without panicking, and when refused
        /// the one-line message names the file and a line of it.
        #[test]
        fn corrupted_files_name_a_line(seed in any::<u64>(), edits in 1usize..4) {
            if let Err(m) = read_corrupted(seed, edits) {
                prop_assert!(false, "{}", m);
            }
        }
    }

    /// Most corruptions are refused, so the property above checks messages, not only success.
    #[test]
    fn most_corruptions_are_refused() {
        let refused: usize = (0..300)
            .map(|seed| read_corrupted(seed, 1 + seed as usize % 3).unwrap())
            .sum();
        assert!(refused > 450, "{refused} of 600 corrupted files refused");
    }

    /// A reader of either file, its value dropped.
    type Reader = fn(&Path) -> Result<(), MeasurementFileError>;

    /// Both files written from `seed`'s set and markers, corrupted by `edits` random edits,
    /// each read by both readers: how many files their own reader refused, or the first refusal whose
    /// message is not one line naming the file and one of its lines.
    fn read_corrupted(seed: u64, edits: usize) -> Result<usize, String> {
        let mut g = Rng(seed);
        let set = generated_set(seed);
        let markers: Vec<_> = (0..1 + g.below(4)).map(|_| g.vector()).collect();
        let mut refused = 0;
        let files = [
            measurements_to_csv(&set).into_bytes(),
            marker_coordinates_to_csv(&markers).into_bytes(),
        ];
        // Each file by its own reader (counted), then by the other one.
        let readers: [Reader; 2] = [
            |p| read_measurements(p).map(|_| ()),
            |p| read_marker_coordinates(p).map(|_| ()),
        ];
        for (kind, mut text) in files.into_iter().enumerate() {
            for _ in 0..edits {
                corrupt(&mut text, &mut g);
            }
            let lines = text.iter().filter(|&&b| b == b'\n').count() as u64 + 1;
            for (reader, read) in readers.iter().enumerate() {
                let (r, path) = with_file(&text, read);
                let Err(e) = r else { continue };
                refused += usize::from(reader == kind);
                let m = e.to_string();
                let line: u64 = m
                    .strip_prefix(&format!("{path}:"))
                    .and_then(|rest| rest.split(':').next())
                    .and_then(|l| l.parse().ok())
                    .unwrap_or(0);
                if m.lines().count() != 1 || !(1..=lines).contains(&line) || e.line != Some(line) {
                    return Err(format!("seed {seed}: {m}"));
                }
            }
        }
        Ok(refused)
    }

    /// Write `set`, read it back and compare: the same form, marker count, rows and lines, the
    /// readings and marker positions bit for bit, each orientation the same rotation to
    /// rounding (entries within 2e-15); or the first difference.
    fn reads_back(set: &MeasurementSet) -> Result<(), String> {
        let text = measurements_to_csv(set);
        let back = with_file(text.as_bytes(), read_measurements)
            .0
            .map_err(|e| e.to_string())?;
        let same = (back.orientation_form, back.marker_count, back.rows.len())
            == (set.orientation_form, set.marker_count, set.rows.len());
        if !same {
            return Err(format!("header or row count differ:\n{text}"));
        }
        let bits = |m: &[Option<Vector3<f64>>]| -> Vec<Option<[u64; 3]>> {
            m.iter()
                .map(|v| v.map(|v| v.map(f64::to_bits).into()))
                .collect()
        };
        for (a, b) in set.rows.iter().zip(&back.rows) {
            let line = a.line;
            if a.line != b.line
                || a.readings.map(f64::to_bits) != b.readings.map(f64::to_bits)
                || bits(&a.markers) != bits(&b.markers)
                || a.orientation.is_some() != b.orientation.is_some()
            {
                return Err(format!("line {line} differs: {a:?} read back as {b:?}"));
            }
            if let (Some(ra), Some(rb)) = (a.orientation, b.orientation) {
                let d = (ra.matrix() - rb.matrix()).amax();
                if d >= 2e-15 {
                    return Err(format!("orientation off by {d:e} in line {line}"));
                }
            }
        }
        Ok(())
    }

    /// A simulated prototype's measurements, markers and true errors (a calibrated design
    /// file) read back from the files written for them.
    #[test]
    fn a_prototype_reads_back_from_its_files() {
        use uru3::calibration::prototype::{simulate, PrototypeOptions};
        use uru3::io::design_file::DesignFile;
        let text = "[mechanism]\nrp = 1.5\nrb = 1.2\npsi = 0.9599310885968813\nzeta = 0.1\nl2 = 1.8\nl3 = 1.95\n\n[tolerance]\nangle = 1e-3\n";
        let mut d = DesignFile::parse(text, "d.toml").unwrap();
        let poses = [
            Pose::new(0.3, 0.5, 0.9),
            Pose::new(1.3, 0.6, 0.6),
            Pose::new(4.5, 0.05, 1.2),
            Pose::new(2.5, 0.3, 0.8),
        ];
        let mut opts = PrototypeOptions::for_design(&d.mechanism);
        opts.outliers = 1;
        let p = simulate(&d.mechanism, &d.tolerance, &poses, &opts).unwrap();
        reads_back(&p.measurements).unwrap();
        opts.orientation = false;
        let p = simulate(&d.mechanism, &d.tolerance, &poses, &opts).unwrap();
        reads_back(&p.measurements).unwrap();
        let (markers, _) = with_file(
            marker_coordinates_to_csv(&opts.markers).as_bytes(),
            read_marker_coordinates,
        );
        assert_eq!(markers.unwrap(), opts.markers);
        d.calibration = Some(p.truth);
        let back = DesignFile::parse(&d.to_toml(), "c.toml").unwrap();
        assert_eq!(
            back.calibration.map(|c| c.values.map(f64::to_bits)),
            Some(p.truth.values.map(f64::to_bits))
        );
        assert!(p.truth.values.iter().any(|x| *x != 0.0));
    }

    /// One random corruption of a file's text.
    fn corrupt(text: &mut Vec<u8>, g: &mut Rng) {
        let line_starts: Vec<usize> = std::iter::once(0)
            .chain(
                text.iter()
                    .enumerate()
                    .filter(|(_, &b)| b == b'\n')
                    .map(|(i, _)| i + 1),
            )
            .filter(|&i| i < text.len())
            .collect();
        let pick = |g: &mut Rng, n: usize| {
            if n == 0 {
                0
            } else {
                g.below(n as u64) as usize
            }
        };
        match g.below(5) {
            0 => {
                // Delete one cell with its comma.
                let commas: Vec<usize> = (0..text.len()).filter(|&i| text[i] == b',').collect();
                if let Some(&c) = commas.get(pick(g, commas.len())) {
                    let end = (c + 1..text.len())
                        .find(|&i| matches!(text[i], b',' | b'\n'))
                        .unwrap_or(text.len());
                    text.drain(c..end);
                }
            }
            1 => {
                // Change one header name.
                let names = [
                    "theta4", "qw", "m0_x", "m1_w", "", "xi_z", "m7_x", "THETA1", "marker", "x",
                    "m2_y",
                ];
                let end = text.iter().position(|&b| b == b'\n').unwrap_or(text.len());
                let mut header: Vec<String> = String::from_utf8_lossy(&text[..end])
                    .split(',')
                    .map(String::from)
                    .collect();
                let i = pick(g, header.len());
                header[i] = names[pick(g, names.len())].to_string();
                text.splice(..end, header.join(",").into_bytes());
            }
            2 => {
                // Insert garbage.
                let pool = [
                    b',', b'"', b'\n', b'\r', 0xff, b'x', b'#', b' ', b'1', b'e', b'-', 0xc3,
                ];
                let at = pick(g, text.len() + 1);
                let junk: Vec<u8> = (0..1 + g.below(5))
                    .map(|_| pool[pick(g, pool.len())])
                    .collect();
                text.splice(at..at, junk);
            }
            3 => {
                let at = pick(g, text.len() + 1);
                text.truncate(at);
            }
            _ => {
                // Replace a cell of some row with a bad or odd token.
                let tokens = ["nan", "inf", "1e999", "", "--1", "0x1", "\"1,2\"", "2", "0"];
                if let Some(&start) = line_starts.get(pick(g, line_starts.len())) {
                    let end = (start..text.len())
                        .find(|&i| matches!(text[i], b',' | b'\n'))
                        .unwrap_or(text.len());
                    text.splice(start..end, tokens[pick(g, tokens.len())].bytes());
                }
            }
        }
    }
}
