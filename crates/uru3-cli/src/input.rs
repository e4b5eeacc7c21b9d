//! Bad input: the error type that the binary turns into exit status 2, and the readers that
//! produce it (design file, `--pose`; the pose CSV is read by [`crate::pose_csv`]).

use std::fmt;
use std::path::Path;
use uru3::design_file::DesignFile;
use uru3::pose::Pose;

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

/// Parse `--pose XI_Z,XI_X,PHI` (radians).
pub fn parse_pose(text: &str) -> Result<Pose, InputError> {
    let parts: Vec<&str> = text.split(',').collect();
    if parts.len() != 3 {
        return Err(InputError(format!(
            "--pose: expected three numbers XI_Z,XI_X,PHI (radians), got '{text}'"
        )));
    }
    let names = ["xi_z", "xi_x", "phi"];
    let mut v = [0.0; 3];
    for i in 0..3 {
        v[i] = parse_number(parts[i], &|| format!("--pose: {}", names[i]))?;
    }
    Ok(Pose::new(v[0], v[1], v[2]))
}
