//! The design file (TOML): a mechanism and its tolerances, validated with errors that name the
//! file, the line and the field.
//!
//! ```toml
//! [mechanism]
//! rp = 1.0          # platform radius (length unit of the design)
//! rb = 0.8          # base radius
//! psi = 0.959931    # joint-1 elevation, rad (0, π/2)
//! zeta = 0.1        # joint-5 elevation, rad (−π/2, π/2)
//! l2 = 1.2
//! l3 = 1.3
//! elbow = [1, 1, 1] # optional, default all +1
//!
//! [tolerance]
//! angle = 1e-4      # Δθ̄, rad (optional, default 1e-4)
//! # Optional, for `uru3 tolerance` (the full geometric error model, `crate::accuracy::tolerance`); angles
//! # in rad default to `angle`, lengths in the design's length unit (that of rp) to rp·angle:
//! axis_direction = 1e-4    # elevation and azimuth of the joint-1 and joint-5 axes
//! actuator_zero = 1e-4     # zero of the actuated joint 1
//! length = 1e-4            # link lengths l2, l3
//! offset = 1e-4            # offsets between successive joint axes
//! placement_radius = 1e-4  # radius of each U joint on base and platform
//! placement_angle = 1e-4   # angle of each U joint on base and platform, rad
//! placement_height = 1e-4  # height of each U joint off base and platform plane
//! ```
//!
//! A saved design (`uru3 design`) adds `[workspace]` (`xi_x_max`, margins) and `[field]`, the
//! redundant-angle field ([`crate::model::field`]), in one of two shapes:
//!
//! ```toml
//! [field]                 # Fourier kinds: "torsion" (sigma is the series) or "paper" (phi is)
//! kind = "torsion"
//! order = 1               # Fourier order n
//! knots = [0.0, 0.65, 1.3]          # in xi_x, rad
//! coefficients = [[0.9, 0.0, 0.0], [1.0, 0.1, -0.2], [1.1, 0.2, 0.0]]  # [c0, a1, b1, …] per knot
//! ```
//!
//! ```toml
//! [field]                 # sigma = S(xi_x cos xi_z, xi_x sin xi_z), S bicubic B-spline
//! kind = "surface"
//! extent = 0.6            # S lives on [-extent, extent]², rad
//! cells = 1               # cells per side (1..=64)
//! coefficients = [[1, 1, 1, 1], [1, 1, 1, 1], [1, 1, 1, 1], [1, 1, 1, 1]]  # (cells+3)², [i along u][j along v]
//! ```
//!
//! Optionally `[hardware]`: joint ranges and body sizes ([`crate::model::hardware`], where the
//! angles' zero positions and the bodies are defined); every key optional, an absent one is
//! not checked:
//!
//! ```toml
//! [hardware]
//! u_joint_max_bend = 0.698  # largest bend of each U joint from the straight yoke, rad (0, π/2)
//! elbow_min = 0.35          # the middle joint's included angle, rad, elbow_min < elbow_max
//! elbow_max = 3.0           #   (π: the limb stretched straight)
//! link_radius = 0.1         # links as capsules, length
//! joint_radius = 0.12       # joint housings as balls at U1, J3, U2, length
//! base_thickness = 0.1      # base and platform as solid discs, length
//! platform_thickness = 0.1
//! outline_margin = 0.1      # added to rb and rp for the discs' radii, length
//! min_clearance = 0.02      # least distance between bodies not joined by a joint, length
//! ```
//!
//! Optionally `[calibration]`: the geometric errors of the built mechanism, as a calibration
//! identified them ([`crate::calibration::geometry`]: rad for angles, the design's length unit
//! for lengths, signs of the tolerance model), by the tolerance model's names, which hold dots
//! and so are quoted; every name optional (an absent one is 0), each value at most 0.1 rad or
//! 0.1·rp in magnitude ([`GeometryErrors::max_error`] says why):
//!
//! ```toml
//! [calibration]
//! errors = { "limb1.base_radius" = 1.2e-5, "limb2.joint1.zero" = -3e-4 }
//! # or, as `to_toml` writes it, one line per parameter:
//! # [calibration.errors]
//! # "limb1.base_radius" = 1.2e-5
//! ```
//!
//! Unknown sections and keys are errors (a misspelt key must not be silently ignored), and so
//! is a key of the other field shape; later versions add sections here.

use crate::calibration::geometry::{GeometryErrors, MAX_RELATIVE_LENGTH_ERROR};
pub use crate::io::toml_text::DesignFileError;
use crate::io::toml_text::{excerpt, line_of, read_text_file, toml_error};
use crate::model::field::{Field, FieldError, FieldKind, MAX_SURFACE_CELLS};
use crate::model::hardware::{Hardware, HardwareError};
use crate::model::mechanism::{shown, Elbow, Mechanism, MechanismError};
use crate::model::modes::{margin_admissible, Margins};
use crate::model::tolerances::{
    Tolerance, ToleranceClass, MAX_ANGULAR_TOLERANCE, MAX_RELATIVE_LENGTH_TOLERANCE,
    MIN_ANGLE_TOLERANCE,
};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::ops::Range;
use std::path::Path;
use toml::Spanned;

mod sections;
use sections::{
    calibration_section, field_section, hardware_section, mechanism_section, tolerance_section,
    workspace_section,
};

/// Default angular tolerance Δθ̄ (rad) when `[tolerance] angle` is absent.
pub const DEFAULT_ANGLE_TOLERANCE: f64 = 1e-4;

/// The smallest `xi_x_max` (rad) of a workspace, in a design or spec file: a smaller one
/// leaves no rings to sample (`5e-324` passed as `> 0` and failed later).
pub const MIN_XI_X_MAX: f64 = 1e-3;

/// The admissible range of a workspace's `xi_x_max`, as messages state it.
pub const XI_X_MAX_RANGE: &str = "0.001 <= xi_x_max < pi/2";

/// Whether `x` (rad) is an admissible `xi_x_max`: `MIN_XI_X_MAX <= x < π/2` (NaN is not).
/// The one home of the rule for design files, spec files and the command line.
pub fn xi_x_max_admissible(x: f64) -> bool {
    (MIN_XI_X_MAX..std::f64::consts::FRAC_PI_2).contains(&x)
}

/// The least spacing of a Fourier field's knots in `xi_x` (rad).
pub const MIN_KNOT_SPACING: f64 = 1e-6;

/// The prescribed workspace of a saved design.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct WorkspaceSection {
    /// Largest inclination, rad.
    pub xi_x_max: f64,
    /// Margins the design was made for.
    pub margins: Margins,
}

/// A loaded, validated design file.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignFile {
    /// The kinematic constants.
    pub mechanism: Mechanism,
    /// The tolerances.
    pub tolerance: Tolerance,
    /// The workspace (`[workspace]`), if saved.
    pub workspace: Option<WorkspaceSection>,
    /// The redundant-angle field (`[field]`), if saved.
    pub field: Option<Field>,
    /// The hardware limits (`[hardware]`; every key optional, absent ones not checked).
    pub hardware: Hardware,
    /// The built mechanism's geometric errors (`[calibration]`), if calibrated.
    pub calibration: Option<GeometryErrors>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    mechanism: Spanned<RawMechanism>,
    tolerance: Option<RawTolerance>,
    workspace: Option<Spanned<RawWorkspace>>,
    field: Option<Spanned<RawField>>,
    hardware: Option<RawHardware>,
    calibration: Option<RawCalibration>,
}

/// `[calibration]` as read: the errors by name, each name and value with its span.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCalibration {
    errors: Option<BTreeMap<Spanned<String>, Spanned<toml::Value>>>,
}

/// `[hardware]` as read (a design file's and a spec file's: one home of its keys and rules).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RawHardware {
    u_joint_max_bend: Option<Spanned<f64>>,
    elbow_min: Option<Spanned<f64>>,
    elbow_max: Option<Spanned<f64>>,
    link_radius: Option<Spanned<f64>>,
    joint_radius: Option<Spanned<f64>>,
    base_thickness: Option<Spanned<f64>>,
    platform_thickness: Option<Spanned<f64>>,
    outline_margin: Option<Spanned<f64>>,
    min_clearance: Option<Spanned<f64>>,
}

impl RawHardware {
    /// The values, and the span of each one given, in [`Hardware::KEYS`] order.
    fn values(&self) -> (Hardware, [Option<Range<usize>>; 9]) {
        let raw = [
            &self.u_joint_max_bend,
            &self.elbow_min,
            &self.elbow_max,
            &self.link_radius,
            &self.joint_radius,
            &self.base_thickness,
            &self.platform_thickness,
            &self.outline_margin,
            &self.min_clearance,
        ];
        (
            Hardware::from_values(raw.map(|v| v.as_ref().map(|s| *s.get_ref()))),
            raw.map(|v| v.as_ref().map(|s| s.span())),
        )
    }

    /// The values validated for a design of platform radius `rp`
    /// ([`Hardware::validate`]), or the error with the span of the key at fault.
    pub(crate) fn validated(
        &self,
        rp: f64,
    ) -> Result<Hardware, (Option<Range<usize>>, HardwareError)> {
        let (hardware, spans) = self.values();
        hardware.validate(rp).map_err(|e| {
            let at = Hardware::KEYS.iter().position(|k| *k == e.key);
            (at.and_then(|i| spans[i].clone()), e)
        })?;
        Ok(hardware)
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawWorkspace {
    xi_x_max: Spanned<f64>,
    margin_det_q: Option<Spanned<f64>>,
    margin_det_m: Option<Spanned<f64>>,
    margin_limb: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawField {
    kind: Spanned<String>,
    /// Fourier kinds only.
    order: Option<Spanned<i64>>,
    /// Fourier kinds only.
    knots: Option<Spanned<Vec<f64>>>,
    /// Surface kind only.
    extent: Option<Spanned<f64>>,
    /// Surface kind only.
    cells: Option<Spanned<i64>>,
    coefficients: Spanned<Vec<Vec<f64>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMechanism {
    rp: Spanned<f64>,
    rb: Spanned<f64>,
    psi: Spanned<f64>,
    zeta: Spanned<f64>,
    l2: Spanned<f64>,
    l3: Spanned<f64>,
    elbow: Option<Spanned<Vec<i64>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTolerance {
    angle: Option<Spanned<f64>>,
    axis_direction: Option<Spanned<f64>>,
    actuator_zero: Option<Spanned<f64>>,
    length: Option<Spanned<f64>>,
    offset: Option<Spanned<f64>>,
    placement_radius: Option<Spanned<f64>>,
    placement_angle: Option<Spanned<f64>>,
    placement_height: Option<Spanned<f64>>,
}

impl RawTolerance {
    fn get(&self, class: ToleranceClass) -> &Option<Spanned<f64>> {
        match class {
            ToleranceClass::Angle => &self.angle,
            ToleranceClass::AxisDirection => &self.axis_direction,
            ToleranceClass::ActuatorZero => &self.actuator_zero,
            ToleranceClass::Length => &self.length,
            ToleranceClass::Offset => &self.offset,
            ToleranceClass::PlacementRadius => &self.placement_radius,
            ToleranceClass::PlacementAngle => &self.placement_angle,
            ToleranceClass::PlacementHeight => &self.placement_height,
        }
    }
}

impl DesignFile {
    /// Read and validate a design file.
    pub fn load(path: &Path) -> Result<Self, DesignFileError> {
        let text = read_text_file(path, "design file")?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parse and validate design-file text; `path` is used in error messages only.
    pub fn parse(text: &str, path: &str) -> Result<Self, DesignFileError> {
        let err =
            |span: Option<&Range<usize>>, field: Option<String>, message: String| DesignFileError {
                path: path.to_string(),
                line: span.map(|s| line_of(text, s)),
                field,
                message,
            };
        let raw: RawFile = toml::from_str(text).map_err(|e| toml_error(text, path, &e))?;
        let m = raw.mechanism.get_ref();
        let elbows = match &m.elbow {
            None => [Elbow::Plus; 3],
            Some(e) => {
                let v = e.get_ref();
                let bad = || {
                    err(
                        Some(&e.span()),
                        Some("mechanism.elbow".into()),
                        format!("must be three values each +1 or -1, got {v:?}"),
                    )
                };
                if v.len() != 3 {
                    return Err(bad());
                }
                let mut out = [Elbow::Plus; 3];
                for (o, s) in out.iter_mut().zip(v) {
                    *o = Elbow::from_sign(*s).ok_or_else(bad)?;
                }
                out
            }
        };
        let mechanism = Mechanism::try_new(
            *m.rp.get_ref(),
            *m.rb.get_ref(),
            *m.psi.get_ref(),
            *m.zeta.get_ref(),
            *m.l2.get_ref(),
            *m.l3.get_ref(),
            elbows,
        )
        .map_err(|e| {
            let name = match &e {
                MechanismError::NotFinite { name, .. }
                | MechanismError::OutOfRange { name, .. } => *name,
            };
            let span = match name {
                "rp" => m.rp.span(),
                "rb" => m.rb.span(),
                "psi" => m.psi.span(),
                "zeta" => m.zeta.span(),
                "l2" => m.l2.span(),
                _ => m.l3.span(),
            };
            err(
                Some(&span),
                Some(format!("mechanism.{name}")),
                e.to_string(),
            )
        })?;
        let angle = match raw.tolerance.as_ref().and_then(|t| t.angle.as_ref()) {
            None => DEFAULT_ANGLE_TOLERANCE,
            Some(a) => {
                let v = *a.get_ref();
                if !(v.is_finite() && v > 0.0) {
                    return Err(err(
                        Some(&a.span()),
                        Some("tolerance.angle".into()),
                        format!("angle = {} must be a finite number > 0 (rad)", shown(v)),
                    ));
                }
                if !(MIN_ANGLE_TOLERANCE..=MAX_ANGULAR_TOLERANCE).contains(&v) {
                    return Err(err(
                        Some(&a.span()),
                        Some("tolerance.angle".into()),
                        format!(
                            "angle = {} is out of range: it must satisfy {MIN_ANGLE_TOLERANCE:e} <= angle <= {MAX_ANGULAR_TOLERANCE} (rad), where the first-order error model holds", shown(v)
                        ),
                    ));
                }
                v
            }
        };
        let mut tolerance = Tolerance::with_angle(angle);
        if let Some(t) = &raw.tolerance {
            for class in ToleranceClass::ALL {
                let (Some(v), Some(slot)) = (t.get(class), tolerance.slot(class)) else {
                    continue;
                };
                let x = *v.get_ref();
                let (key, max) = (class.key(), class.max_tolerance(mechanism.rp()));
                let problem = if !(x.is_finite() && x >= 0.0) {
                    Some("must be a finite number >= 0".to_string())
                } else if x > max {
                    let bound = if class.is_length() {
                        format!("{MAX_RELATIVE_LENGTH_TOLERANCE}·rp = {max}")
                    } else {
                        format!("{max}")
                    };
                    Some(format!("is out of range: it must satisfy {key} <= {bound}"))
                } else {
                    None
                };
                if let Some(problem) = problem {
                    let bounded = if x > max {
                        ", where the first-order error model holds"
                    } else {
                        ""
                    };
                    return Err(err(
                        Some(&v.span()),
                        Some(format!("tolerance.{key}")),
                        format!("{key} = {} {problem} ({}){bounded}", shown(x), class.unit()),
                    ));
                }
                *slot = Some(x);
            }
        }
        let workspace = match &raw.workspace {
            None => None,
            Some(w) => {
                let w = w.get_ref();
                let x = *w.xi_x_max.get_ref();
                if !xi_x_max_admissible(x) {
                    return Err(err(
                        Some(&w.xi_x_max.span()),
                        Some("workspace.xi_x_max".into()),
                        format!(
                            "xi_x_max = {} must satisfy {XI_X_MAX_RANGE} (rad)",
                            shown(x)
                        ),
                    ));
                }
                let margin = |m: &Option<Spanned<f64>>,
                              name: &str|
                 -> Result<f64, DesignFileError> {
                    match m {
                        None => Ok(0.05),
                        Some(v) => {
                            let x = *v.get_ref();
                            if margin_admissible(x) {
                                Ok(x)
                            } else {
                                Err(err(
                                    Some(&v.span()),
                                    Some(format!("workspace.{name}")),
                                    format!("{name} = {} must satisfy 0 <= {name} < 1", shown(x)),
                                ))
                            }
                        }
                    }
                };
                Some(WorkspaceSection {
                    xi_x_max: x,
                    margins: Margins {
                        det_q: margin(&w.margin_det_q, "margin_det_q")?,
                        det_m: margin(&w.margin_det_m, "margin_det_m")?,
                        limb: margin(&w.margin_limb, "margin_limb")?,
                    },
                })
            }
        };
        let field = match &raw.field {
            None => None,
            Some(table) => {
                let f = table.get_ref();
                let kind = match FieldKind::parse(f.kind.get_ref()) {
                    Some(k) => k,
                    None => {
                        let other = f.kind.get_ref();
                        return Err(err(
                            Some(&f.kind.span()),
                            Some("field.kind".into()),
                            format!(
                                "kind = '{}' must be 'torsion', 'paper' or 'surface'",
                                excerpt(other, 40)
                            ),
                        ));
                    }
                };
                let name = kind.as_str();
                let keys = if kind == FieldKind::Surface {
                    "extent, cells and coefficients"
                } else {
                    "order, knots and coefficients"
                };
                // A key of the other form is an error at its line, a missing one at the table's.
                let foreign = |key: &str, span: Option<Range<usize>>| match span {
                    Some(span) => Err(err(
                        Some(&span),
                        Some(format!("field.{key}")),
                        format!("{key} is not a key of kind = '{name}', which has {keys}"),
                    )),
                    None => Ok(()),
                };
                let missing = |key: &str| {
                    err(
                        Some(&table.span()),
                        Some(format!("field.{key}")),
                        format!("missing key '{key}': kind = '{name}' needs {keys}"),
                    )
                };
                let field = if kind == FieldKind::Surface {
                    foreign("order", f.order.as_ref().map(Spanned::span))?;
                    foreign("knots", f.knots.as_ref().map(Spanned::span))?;
                    let extent = f.extent.as_ref().ok_or_else(|| missing("extent"))?;
                    let cells = f.cells.as_ref().ok_or_else(|| missing("cells"))?;
                    let n = *cells.get_ref();
                    if !(1..=MAX_SURFACE_CELLS as i64).contains(&n) {
                        return Err(err(
                            Some(&cells.span()),
                            Some("field.cells".into()),
                            format!("cells = {n} must be an integer in 1..={MAX_SURFACE_CELLS}"),
                        ));
                    }
                    let x = *extent.get_ref();
                    // A positive but tiny (or huge) extent divides the cell size to nothing.
                    if x > 0.0 && !(MIN_XI_X_MAX..=std::f64::consts::PI).contains(&x) {
                        return Err(err(
                            Some(&extent.span()),
                            Some("field.extent".into()),
                            format!(
                                "extent = {} is out of range: it must satisfy 0.001 <= extent <= pi (rad)",
                                shown(x)
                            ),
                        ));
                    }
                    Field::try_surface(
                        *extent.get_ref(),
                        n as usize,
                        f.coefficients.get_ref().clone(),
                    )
                    .map_err(|e| {
                        let (span, name) = match e {
                            FieldError::BadExtent(_) => (extent.span(), "field.extent"),
                            FieldError::BadCells(_) => (cells.span(), "field.cells"),
                            _ => (f.coefficients.span(), "field.coefficients"),
                        };
                        err(Some(&span), Some(name.into()), e.to_string())
                    })?
                } else {
                    foreign("extent", f.extent.as_ref().map(Spanned::span))?;
                    foreign("cells", f.cells.as_ref().map(Spanned::span))?;
                    let order = f.order.as_ref().ok_or_else(|| missing("order"))?;
                    let knots = f.knots.as_ref().ok_or_else(|| missing("knots"))?;
                    let o = *order.get_ref();
                    if !(0..=32).contains(&o) {
                        return Err(err(
                            Some(&order.span()),
                            Some("field.order".into()),
                            format!("order = {o} must be an integer in 0..=32"),
                        ));
                    }
                    // Knots closer than this make the splines' divided differences overflow.
                    if let Some(w) = knots
                        .get_ref()
                        .windows(2)
                        .find(|w| w[1] > w[0] && w[1] - w[0] < MIN_KNOT_SPACING && w[1].is_finite())
                    {
                        return Err(err(
                            Some(&knots.span()),
                            Some("field.knots".into()),
                            format!(
                                "knots {} and {} are closer than {MIN_KNOT_SPACING:e} rad",
                                shown(w[0]),
                                shown(w[1])
                            ),
                        ));
                    }
                    Field::try_new(
                        kind,
                        o as usize,
                        knots.get_ref().clone(),
                        f.coefficients.get_ref().clone(),
                    )
                    .map_err(|e| {
                        let (span, name) = match e {
                            FieldError::BadKnots(_) => (knots.span(), "field.knots"),
                            _ => (f.coefficients.span(), "field.coefficients"),
                        };
                        err(Some(&span), Some(name.into()), e.to_string())
                    })?
                };
                Some(field)
            }
        };
        if field.is_some() != workspace.is_some() {
            // At the section that is there.
            let (span, name) = match (&raw.workspace, &raw.field) {
                (Some(w), _) => (w.span(), "workspace"),
                (_, Some(f)) => (f.span(), "field"),
                _ => (0..0, "workspace"),
            };
            return Err(err(
                Some(&span),
                Some(name.into()),
                "a saved design needs both [workspace] and [field], or neither".into(),
            ));
        }
        let hardware = match &raw.hardware {
            None => Hardware::default(),
            Some(h) => h.validated(mechanism.rp()).map_err(|(span, e)| {
                err(
                    span.as_ref(),
                    Some(format!("hardware.{}", e.key)),
                    e.to_string(),
                )
            })?,
        };
        let calibration = match &raw.calibration {
            None => None,
            Some(c) => Some(
                calibration_errors(c, mechanism.rp()).map_err(|(span, key, m)| {
                    let field = match key {
                        Some(k) => format!("calibration.errors.\"{}\"", excerpt(&k, 60)),
                        None => "calibration.errors".into(),
                    };
                    err(Some(&span), Some(field), m)
                })?,
            ),
        };
        Ok(Self {
            // The joint ranges and bodies are part of the model: every analysis of the design keeps them.
            mechanism: hardware.applied_to(&mechanism),
            tolerance,
            workspace,
            field,
            hardware,
            calibration,
        })
    }

    /// The design as TOML text that [`DesignFile::parse`] reads back to the same values
    /// (floats printed in shortest round-trip form): `[mechanism]`, `[tolerance]` and, for a
    /// saved design, `[workspace]` and `[field]`, one writer per section, blank lines between.
    pub fn to_toml(&self) -> String {
        let mut sections = vec![
            mechanism_section(&self.mechanism),
            tolerance_section(&self.tolerance),
        ];
        if let (Some(w), Some(f)) = (&self.workspace, &self.field) {
            sections.push(workspace_section(w));
            sections.push(field_section(f));
        }
        if !self.hardware.is_empty() {
            sections.push(hardware_section(&self.hardware));
        }
        if let Some(c) = &self.calibration {
            sections.push(calibration_section(c));
        }
        sections.join("\n")
    }
}

/// The errors of `[calibration]` for a design of platform radius `rp`, or what is wrong: the
/// span, the key (when one is at fault) and the message.
fn calibration_errors(
    raw: &RawCalibration,
    rp: f64,
) -> Result<GeometryErrors, (Range<usize>, Option<String>, String)> {
    let mut errors = GeometryErrors::default();
    for (key, value) in raw.errors.iter().flatten() {
        let name = key.get_ref();
        let fail = |span: Range<usize>, message: String| Err((span, Some(name.clone()), message));
        let Some(j) = GeometryErrors::index_of(name) else {
            // An unquoted dotted name makes a table of its first part.
            let hint = if value.get_ref().is_table() {
                ": a name holds dots, so write it quoted, e.g. \"limb1.base_radius\" = 1e-5"
            } else {
                " (a name is limb1, limb2 or limb3, a dot and a parameter of the tolerance model, e.g. limb1.joint23.offset)"
            };
            return fail(
                key.span(),
                format!("'{}' is not a geometric parameter{hint}", excerpt(name, 60)),
            );
        };
        let x = match value.get_ref() {
            toml::Value::Float(x) => *x,
            toml::Value::Integer(i) => *i as f64,
            other => {
                return fail(
                    value.span(),
                    format!("{name} must be a number, got a {}", other.type_str()),
                )
            }
        };
        let unit = GeometryErrors::parameter(j).1.class().unit();
        if !x.is_finite() {
            return fail(
                value.span(),
                format!("{name} = {} is not a finite number ({unit})", shown(x)),
            );
        }
        let max = GeometryErrors::max_error(j, rp);
        if x.abs() > max {
            let bound = if GeometryErrors::parameter(j).1.class().is_length() {
                format!("{MAX_RELATIVE_LENGTH_ERROR}·rp = {}", shown(max))
            } else {
                shown(max)
            };
            return fail(
                value.span(),
                format!(
                    "{name} = {} is out of range: it must satisfy |{name}| <= {bound} ({unit}), where re-closing the built mechanism from the nominal assembly is assured",
                    shown(x)
                ),
            );
        }
        errors.values[j] = x;
    }
    Ok(errors)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibration::geometry::PARAMETER_COUNT;
    use crate::io::toml_text::MAX_TOML_BYTES;

    const GOOD: &str = "[mechanism]\nrp = 1\nrb = 0.8\npsi = 0.9599310885968813\nzeta = 0.1\nl2 = 1.2\nl3 = 1.3\nelbow = [1, -1, 1]\n\n[tolerance]\nangle = 2e-4\n";

    #[test]
    fn reads_a_good_file_and_round_trips() {
        let d = DesignFile::parse(GOOD, "d.toml").unwrap();
        assert_eq!(d.mechanism.rp(), 1.0);
        assert_eq!(
            d.mechanism.elbows(),
            [Elbow::Plus, Elbow::Minus, Elbow::Plus]
        );
        assert_eq!(d.tolerance.angle, 2e-4);
        assert_eq!(DesignFile::parse(&d.to_toml(), "x").unwrap(), d);
    }

    #[test]
    fn field_and_workspace_round_trip() {
        let field = Field::try_new(
            FieldKind::Torsion,
            1,
            vec![0.0, 0.5, 1.0],
            vec![
                vec![0.7, 0.0, 0.0],
                vec![0.8, 0.1, -0.2],
                vec![0.9, 0.3, 0.05],
            ],
        )
        .unwrap();
        let mut d = DesignFile::parse(GOOD, "d.toml").unwrap();
        d.workspace = Some(WorkspaceSection {
            xi_x_max: 1.0,
            margins: Margins::default(),
        });
        d.field = Some(field);
        let text = d.to_toml();
        assert_eq!(DesignFile::parse(&text, "x").unwrap(), d);
        let bad = text.replace("kind = \"torsion\"", "kind = \"spiral\"");
        let e = DesignFile::parse(&bad, "x.toml").unwrap_err();
        assert_eq!(e.field.as_deref(), Some("field.kind"));
        // A line break in the string does not break the one-line message.
        let bad = text.replace("kind = \"torsion\"", "kind = \"a\\nb\"");
        let e = DesignFile::parse(&bad, "x.toml").unwrap_err();
        assert!(e.to_string().contains("kind = 'a\\nb' must be"), "{e}");
        assert_eq!(e.to_string().lines().count(), 1);
        let bad = text.replace("[0.8, 0.1, -0.2]", "[0.8, 0.1]");
        let e = DesignFile::parse(&bad, "x.toml").unwrap_err();
        assert_eq!(e.field.as_deref(), Some("field.coefficients"));
        let bad = text.replace("xi_x_max = 1.0", "xi_x_max = 2.0");
        let e = DesignFile::parse(&bad, "x.toml").unwrap_err();
        assert_eq!(e.field.as_deref(), Some("workspace.xi_x_max"));
    }

    fn surface_design() -> DesignFile {
        let samples: Vec<_> = (0..60)
            .map(|k| {
                let (xi_x, xi_z) = (0.6 * (k % 6) as f64 / 5.0, 0.37 * k as f64);
                crate::design::field_fit::SurfaceSample {
                    xi_x,
                    xi_z,
                    sigma: 1.1 + 0.2 * xi_x * xi_z.cos() - 0.1 * xi_x * xi_x,
                    weight: 1.0,
                }
            })
            .collect();
        let mut d = DesignFile::parse(GOOD, "d.toml").unwrap();
        d.workspace = Some(WorkspaceSection {
            xi_x_max: 0.6,
            margins: Margins::default(),
        });
        d.field = Some(crate::design::field_fit::fit_surface(0.6, 3, &samples, 1e-3).unwrap());
        d
    }

    /// The written text, byte for byte: a file in the written layout (the saved optimum's,
    /// below its header comments, and a one-cell surface field) comes back unchanged.
    #[test]
    fn written_text_is_the_saved_layout() {
        let saved = include_str!("../../../../../examples/optimum.toml");
        let body: String = saved
            .lines()
            .skip_while(|l| l.starts_with("# "))
            .map(|l| format!("{l}\n"))
            .collect();
        assert!(body.starts_with("[mechanism]\n"), "{body}");
        assert_eq!(
            DesignFile::parse(&body, "optimum.toml").unwrap().to_toml(),
            body
        );
        let surface = "[mechanism]\nrp = 1.0\nrb = 0.8\npsi = 0.9599310885968813\nzeta = 0.1\nl2 = 1.2\nl3 = 1.3\nelbow = [1, -1, 1]\n\n[tolerance]\nangle = 0.0002\nlength = 1e-5\n\n[workspace]\nxi_x_max = 0.6\nmargin_det_q = 0.05\nmargin_det_m = 0.05\nmargin_limb = 0.05\n\n[field]\n# surface: sigma = S(u, v), u = xi_x cos(xi_z), v = xi_x sin(xi_z) (rad); S is the uniform bicubic B-spline\n# on [-extent, extent]^2 with cells x cells cells, (u, v) clamped to the square; phi = sigma - xi_z.\n# coefficients[i][j]: control coefficient i along u, j along v (rad), cells + 3 rows of cells + 3.\nkind = \"surface\"\nextent = 0.6\ncells = 1\ncoefficients = [\n  [1.0, 1.1, 1.2, 1.3],\n  [0.9, 1.0, 1.1, 1.2],\n  [0.8, 0.9, 1.0, 1.1],\n  [0.7, 0.8, 0.9, 1.0],\n]\n";
        assert_eq!(
            DesignFile::parse(surface, "s.toml").unwrap().to_toml(),
            surface
        );
    }

    #[test]
    fn surface_field_round_trips() {
        let d = surface_design();
        let text = d.to_toml();
        assert!(
            text.contains("kind = \"surface\"\nextent = 0.6\ncells = 3\n"),
            "{text}"
        );
        assert!(!text.contains("order") && !text.contains("knots"), "{text}");
        let back = DesignFile::parse(&text, "x").unwrap();
        assert_eq!(back, d);
        // Bit for bit: the same torsion anywhere.
        let (f, g) = (d.field.as_ref().unwrap(), back.field.as_ref().unwrap());
        assert_eq!(
            f.torsion(0.31, 2.2).to_bits(),
            g.torsion(0.31, 2.2).to_bits()
        );
    }

    #[test]
    fn bad_surface_field_names_file_line_and_field() {
        let text = surface_design().to_toml();
        let line_of_key = |t: &str, key: &str| {
            t.lines()
                .position(|l| l.starts_with(key))
                .map(|i| i + 1)
                .unwrap()
        };
        // A short row of the control grid.
        let first_row = text
            .lines()
            .find(|l| l.starts_with("  ["))
            .unwrap()
            .to_string();
        let short = first_row
            .trim_end_matches("],")
            .rsplit_once(',')
            .unwrap()
            .0
            .to_string()
            + "],";
        let bad = text.replacen(&first_row, &short, 1);
        let e = DesignFile::parse(&bad, "s.toml").unwrap_err();
        assert_eq!(e.field.as_deref(), Some("field.coefficients"));
        assert_eq!(e.line, Some(line_of_key(&bad, "coefficients")));
        assert!(
            e.to_string().starts_with(&format!(
                "s.toml:{}: field.coefficients: a surface with 3 cells needs 6 control coefficients per row (cells + 3), row 0 has 5",
                line_of_key(&bad, "coefficients")
            )),
            "{e}"
        );
        // Too few rows for the cells.
        let bad = text.replace("cells = 3", "cells = 4");
        let e = DesignFile::parse(&bad, "s.toml").unwrap_err();
        assert_eq!(e.field.as_deref(), Some("field.coefficients"));
        assert!(e.message.contains("needs 7 rows"), "{e}");
        // Extent and cells out of range.
        for (from, to, field, msg) in [
            (
                "extent = 0.6",
                "extent = -0.6",
                "field.extent",
                "extent = -0.6 must be",
            ),
            (
                "extent = 0.6",
                "extent = nan",
                "field.extent",
                "extent = NaN must be",
            ),
            (
                "extent = 0.6",
                "extent = 5e-324",
                "field.extent",
                "extent = 5e-324 is out of range",
            ),
            (
                "cells = 3",
                "cells = 0",
                "field.cells",
                "cells = 0 must be an integer in 1..=64",
            ),
            (
                "cells = 3",
                "cells = 65",
                "field.cells",
                "cells = 65 must be",
            ),
        ] {
            let bad = text.replace(from, to);
            let e = DesignFile::parse(&bad, "s.toml").unwrap_err();
            assert_eq!(e.field.as_deref(), Some(field), "{e}");
            let key = field.trim_start_matches("field.");
            assert_eq!(e.line, Some(line_of_key(&bad, key)), "{e}");
            assert!(e.message.contains(msg), "{e}");
            assert_eq!(e.to_string().lines().count(), 1);
        }
        // A coefficient that is not finite.
        let inf_row = format!("  [inf,{}", first_row.split_once(',').unwrap().1);
        let bad = text.replacen(&first_row, &inf_row, 1);
        let e = DesignFile::parse(&bad, "s.toml").unwrap_err();
        assert_eq!(e.field.as_deref(), Some("field.coefficients"));
        assert!(
            e.message
                .contains("surface control coefficient [0][0] is not finite"),
            "{e}"
        );
        // Keys of the other shape, or missing ones.
        let bad = text.replace("cells = 3", "cells = 3\norder = 2");
        let e = DesignFile::parse(&bad, "s.toml").unwrap_err();
        assert_eq!(e.field.as_deref(), Some("field.order"));
        assert_eq!(e.line, Some(line_of_key(&bad, "order")));
        let bad = text.replace("extent = 0.6\n", "");
        let e = DesignFile::parse(&bad, "s.toml").unwrap_err();
        assert_eq!(e.field.as_deref(), Some("field.extent"));
        assert!(e.message.contains("missing key 'extent'"), "{e}");
        let bad = text.replace("kind = \"surface\"", "kind = \"torsion\"");
        let e = DesignFile::parse(&bad, "s.toml").unwrap_err();
        assert_eq!(e.field.as_deref(), Some("field.extent"));
    }

    #[test]
    fn old_fourier_files_load_unchanged() {
        // The [field] of a torsion design exactly as earlier versions wrote it.
        let text = format!(
            "{GOOD}\n[workspace]\nxi_x_max = 1.0\nmargin_det_q = 0.05\nmargin_det_m = 0.05\nmargin_limb = 0.05\n\n[field]\nkind = \"paper\"\norder = 1\nknots = [0.0, 1.0]\ncoefficients = [\n  [0.7, 0.1, 0.0],\n  [0.8, 0.1, -0.2],\n]\n"
        );
        let d = DesignFile::parse(&text, "old.toml").unwrap();
        let f = d.field.as_ref().unwrap();
        assert_eq!(
            (f.kind(), f.order(), f.knots()),
            (FieldKind::Paper, 1, &[0.0, 1.0][..])
        );
        assert_eq!(DesignFile::parse(&d.to_toml(), "x").unwrap(), d);
        let e = DesignFile::parse(&text.replace("order = 1\n", ""), "old.toml").unwrap_err();
        assert_eq!(e.field.as_deref(), Some("field.order"));
        // Knots a subnormal apart.
        let e = DesignFile::parse(&text.replace("[0.0, 1.0]", "[0.0, 5e-324]"), "old.toml")
            .unwrap_err();
        assert_eq!(e.field.as_deref(), Some("field.knots"), "{e}");
        assert!(e.message.contains("closer than 1e-6"), "{e}");
        let e = DesignFile::parse(
            &text.replace("order = 1", "order = 1\ncells = 2"),
            "old.toml",
        )
        .unwrap_err();
        assert_eq!(e.field.as_deref(), Some("field.cells"));
    }

    /// `[hardware]` reads, writes back the keys given, and is absent from a file without it.
    #[test]
    fn hardware_round_trips() {
        let text = format!("{GOOD}\n[hardware]\nu_joint_max_bend = 0.7\nelbow_min = 0.3\nlink_radius = 0.1\nmin_clearance = 0.02\n");
        let d = DesignFile::parse(&text, "d.toml").unwrap();
        assert_eq!(d.hardware.u_joint_max_bend, Some(0.7));
        assert_eq!(d.hardware.elbow_max, None);
        let again = DesignFile::parse(&d.to_toml(), "d.toml").unwrap();
        assert_eq!(again, d);
        assert!(d.to_toml().contains("[hardware]\n"));
        let plain = DesignFile::parse(GOOD, "d.toml").unwrap();
        assert!(plain.hardware.is_empty() && !plain.to_toml().contains("[hardware]"));
    }

    /// Bad hardware values name the file, the line and the field.
    #[test]
    fn bad_hardware_names_file_line_and_field() {
        for (body, line, field) in [
            ("link_radius = -0.1", 14, "hardware.link_radius"),
            ("elbow_min = 2.0\nelbow_max = 1.0", 14, "hardware.elbow_min"),
            (
                "min_clearance = 0.0\nu_joint_max_bend = 1.5707963267948966",
                15,
                "hardware.u_joint_max_bend",
            ),
            ("joint_radius = nan", 14, "hardware.joint_radius"),
            ("link_radius = 11.0", 14, "hardware.link_radius"),
        ] {
            let text = format!("{GOOD}\n[hardware]\n{body}\n");
            let e = DesignFile::parse(&text, "d.toml").unwrap_err();
            assert_eq!(
                (e.line, e.field.as_deref()),
                (Some(line), Some(field)),
                "{e}"
            );
            assert!(
                e.to_string()
                    .starts_with(&format!("d.toml:{line}: {field}:")),
                "{e}"
            );
        }
        let e = DesignFile::parse(&format!("{GOOD}\n[hardware]\nlink_radus = 0.1\n"), "d.toml")
            .unwrap_err();
        assert!(e.to_string().contains("link_radus"), "{e}");
    }

    #[test]
    fn default_tolerance_and_elbows() {
        let text = "[mechanism]\nrp = 1\nrb = 0.8\npsi = 0.9\nzeta = 0.1\nl2 = 1.2\nl3 = 1.3\n";
        let d = DesignFile::parse(text, "d.toml").unwrap();
        assert_eq!(d.tolerance.angle, DEFAULT_ANGLE_TOLERANCE);
        assert_eq!(d.mechanism.elbows(), [Elbow::Plus; 3]);
    }

    #[test]
    fn tolerance_classes_parse_default_and_round_trip() {
        let text = GOOD.replace(
            "angle = 2e-4\n",
            "angle = 2e-4\nlength = 0.01\noffset = 0\nplacement_angle = 3e-4\n",
        );
        let d = DesignFile::parse(&text, "d.toml").unwrap();
        let t = d.tolerance;
        assert_eq!(t.class(ToleranceClass::Length, 2.0), 0.01);
        assert_eq!(t.class(ToleranceClass::Offset, 2.0), 0.0);
        assert_eq!(t.class(ToleranceClass::PlacementAngle, 2.0), 3e-4);
        // Defaults: angle for angles, rp·angle for lengths.
        assert_eq!(t.class(ToleranceClass::AxisDirection, 2.0), 2e-4);
        assert_eq!(t.class(ToleranceClass::PlacementHeight, 2.0), 4e-4);
        assert_eq!(t.given(ToleranceClass::PlacementHeight), None);
        assert_eq!(DesignFile::parse(&d.to_toml(), "x").unwrap(), d);
        // A design without the new keys writes none of them.
        let plain = DesignFile::parse(GOOD, "d.toml").unwrap().to_toml();
        assert!(!plain.contains("length") && plain.contains("angle = 0.0002"));
    }

    #[test]
    fn negative_class_tolerance_names_line_and_field() {
        let text = GOOD.replace(
            "angle = 2e-4\n",
            "angle = 2e-4\noffset = 1e-4\nlength = -1e-3\n",
        );
        let e = DesignFile::parse(&text, "d.toml").unwrap_err();
        assert_eq!(e.line, Some(13));
        assert_eq!(e.field.as_deref(), Some("tolerance.length"));
        assert!(
            e.to_string().starts_with(
                "d.toml:13: tolerance.length: length = -0.001 must be a finite number >= 0"
            ),
            "{e}"
        );
        let e = DesignFile::parse(
            &GOOD.replace("angle = 2e-4", "angle = 2e-4\nwidth = 1"),
            "d.toml",
        )
        .unwrap_err();
        assert!(e.message.contains("width"), "{e}");
    }

    #[test]
    fn out_of_range_names_file_line_and_field() {
        let text = GOOD.replace("psi = 0.9599310885968813", "psi = 2.0");
        let e = DesignFile::parse(&text, "d.toml").unwrap_err();
        assert_eq!(e.line, Some(4));
        assert_eq!(e.field.as_deref(), Some("mechanism.psi"));
        assert!(
            e.to_string()
                .starts_with("d.toml:4: mechanism.psi: psi = 2 is out of range"),
            "{e}"
        );
    }

    /// Tolerances are bounded to where the first-order model holds.
    #[test]
    fn tolerances_are_bounded() {
        for (from, to, line, field) in [
            ("angle = 2e-4", "angle = 1e308", 11, "tolerance.angle"),
            ("angle = 2e-4", "angle = 5e-324", 11, "tolerance.angle"),
            (
                "angle = 2e-4",
                "angle = 2e-4\nlength = 0.5",
                12,
                "tolerance.length",
            ),
            (
                "angle = 2e-4",
                "angle = 2e-4\naxis_direction = 1",
                12,
                "tolerance.axis_direction",
            ),
        ] {
            let e = DesignFile::parse(&GOOD.replace(from, to), "d.toml").unwrap_err();
            assert_eq!(
                (e.line, e.field.as_deref()),
                (Some(line), Some(field)),
                "{e}"
            );
            assert!(e.message.contains("out of range"), "{e}");
        }
        // At the bounds: 0.01 rad and 0.01·rp.
        let text = GOOD.replace("angle = 2e-4", "angle = 0.01\nlength = 0.01\noffset = 0");
        DesignFile::parse(&text, "d.toml").unwrap();
    }

    /// Every TOML type error and missing key names file, line and field.
    #[test]
    fn type_errors_and_missing_keys_name_the_field() {
        for (from, to, line, field) in [
            ("rb = 0.8", "rb = [0.8, 1]", 3, "mechanism.rb"),
            ("rb = 0.8", "rb = 1e999", 3, "mechanism.rb"),
            ("l2 = 1.2", "l2 = 1.2\nl2 = 1.3", 7, "mechanism.l2"),
            (
                "elbow = [1, -1, 1]",
                "elbow = [1, 1.5, 1]",
                8,
                "mechanism.elbow",
            ),
            ("angle = 2e-4", "angle = true", 11, "tolerance.angle"),
            ("rp = 1\n", "", 1, "mechanism.rp"),
            ("[tolerance]", "[mechanism]", 10, "mechanism"),
        ] {
            let e = DesignFile::parse(&GOOD.replace(from, to), "d.toml").unwrap_err();
            assert_eq!(
                (e.line, e.field.as_deref()),
                (Some(line), Some(field)),
                "{to}: {e}"
            );
        }
        let e = DesignFile::parse("[tolerance]\nangle = 1e-4\n", "d.toml").unwrap_err();
        assert_eq!(e.field.as_deref(), Some("mechanism"), "{e}");
        // An element of a multi-line array names the array's key.
        let text = format!("{GOOD}\n[workspace]\nxi_x_max = 1.0\n\n[field]\nkind = \"paper\"\norder = 0\nknots = [0.0, 1.0]\ncoefficients = [\n  [0.7],\n  [\"x\"],\n]\n");
        let e = DesignFile::parse(&text, "d.toml").unwrap_err();
        assert_eq!(
            (e.line, e.field.as_deref()),
            (Some(22), Some("field.coefficients")),
            "{e}"
        );
        // A garbage line is not blamed on the key before it.
        let e =
            DesignFile::parse(&GOOD.replace("l3 = 1.3", "l3 = 1.3\nxyz"), "d.toml").unwrap_err();
        assert_eq!((e.line, e.field.as_deref()), (Some(8), None), "{e}");
        let e = DesignFile::parse(
            &GOOD.replace("workspace", "x").replace(
                "[mechanism]\nrp = 1",
                "[workspace]\nxi_x_max = 5e-324\n[mechanism]\nrp = 1",
            ),
            "d.toml",
        )
        .unwrap_err();
        assert_eq!(
            (e.line, e.field.as_deref()),
            (Some(2), Some("workspace.xi_x_max")),
            "{e}"
        );
    }

    /// At most `MAX_TOML_BYTES` are read, and bad UTF-8 is located.
    #[test]
    fn reading_is_capped_and_utf8_is_located() {
        let e = read_text_file(Path::new("/dev/zero"), "design file").unwrap_err();
        assert!(
            e.to_string()
                .starts_with("/dev/zero: the design file is larger than 1048576 bytes"),
            "{e}"
        );
        let dir = std::env::temp_dir().join(format!("uru3-design-file-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("bad.toml");
        std::fs::write(&p, b"[mechanism]\nrp = 1\nrb = \xff\n").unwrap();
        let e = DesignFile::load(&p).unwrap_err();
        assert_eq!(e.line, Some(3), "{e}");
        assert!(e.message.contains("not UTF-8"), "{e}");
        std::fs::write(&p, vec![b' '; MAX_TOML_BYTES]).unwrap();
        assert!(DesignFile::load(&p)
            .unwrap_err()
            .message
            .contains("missing field"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// `[calibration]` text with `entries` (name, value as written) as an inline table.
    fn calibrated(entries: &[(&str, &str)]) -> String {
        let body: Vec<String> = entries
            .iter()
            .map(|(k, v)| format!("\"{k}\" = {v}"))
            .collect();
        format!(
            "{GOOD}\n[calibration]\nerrors = {{ {} }}\n",
            body.join(", ")
        )
    }

    /// The line of `[calibration]` in [`calibrated`]'s text (GOOD has 11 lines).
    const CALIBRATION_LINE: usize = 13;

    #[test]
    fn calibration_reads_names_and_defaults_to_zero() {
        let text = calibrated(&[
            ("limb1.base_radius", "1.2e-5"),
            ("limb3.joint5.azimuth", "-0.1"),
            ("limb2.link3.length", "0"),
            ("limb2.joint1.zero", "0.1"),
        ]);
        let d = DesignFile::parse(&text, "d.toml").unwrap();
        let c = d.calibration.unwrap();
        // Indices by hand from the table's order: 23 per limb, joint5.azimuth last,
        // link3.length 16th, joint1.zero 6th.
        let mut want = [0.0; PARAMETER_COUNT];
        want[0] = 1.2e-5;
        want[46 + 22] = -0.1;
        want[23 + 5] = 0.1;
        assert_eq!(c.values, want);
        // The table form reads the same.
        let table = format!("{GOOD}\n[calibration.errors]\n\"limb1.base_radius\" = 1.2e-5\n'limb3.joint5.azimuth' = -0.1\n\"limb2.joint1.zero\" = 0.1\n");
        assert_eq!(
            DesignFile::parse(&table, "d.toml").unwrap().calibration,
            Some(c)
        );
        // An empty section is a calibrated design with no errors; none is not calibrated.
        let empty = format!("{GOOD}\n[calibration]\n");
        assert_eq!(
            DesignFile::parse(&empty, "d.toml").unwrap().calibration,
            Some(GeometryErrors::default())
        );
        let plain = DesignFile::parse(GOOD, "d.toml").unwrap();
        assert_eq!(plain.calibration, None);
        assert!(!plain.to_toml().contains("calibration"));
    }

    #[test]
    fn written_calibration_lists_every_parameter_in_order() {
        let mut d = DesignFile::parse(GOOD, "d.toml").unwrap();
        let mut c = GeometryErrors::default();
        c.values[7] = -2.5e-7;
        d.calibration = Some(c);
        let text = d.to_toml();
        let lines: Vec<&str> = text
            .lines()
            .skip_while(|l| *l != "[calibration.errors]")
            .skip(1)
            .collect();
        assert_eq!(lines.len(), PARAMETER_COUNT, "{text}");
        for (j, line) in lines.iter().enumerate() {
            let value = if j == 7 { "-2.5e-7" } else { "0.0" };
            assert_eq!(*line, format!("\"{}\" = {value}", GeometryErrors::name(j)));
        }
        assert_eq!(lines[7], "\"limb1.joint12.offset\" = -2.5e-7");
    }

    #[test]
    fn bad_calibration_names_file_line_and_field() {
        let at = CALIBRATION_LINE + 1;
        for (entries, line, field, message) in [
            (
                vec![("limb4.base_radius", "1e-5")],
                at,
                "calibration.errors.\"limb4.base_radius\"",
                "'limb4.base_radius' is not a geometric parameter (a name is limb1",
            ),
            (
                vec![("limb1.base_radius", "0.1000001")],
                at,
                "calibration.errors.\"limb1.base_radius\"",
                "limb1.base_radius = 0.1000001 is out of range: it must satisfy |limb1.base_radius| <= 0.1·rp = 0.1 (length unit of the design)",
            ),
            (
                vec![("limb1.base_radius", "0"), ("limb2.joint23.tilt", "-0.2")],
                at,
                "calibration.errors.\"limb2.joint23.tilt\"",
                "limb2.joint23.tilt = -0.2 is out of range: it must satisfy |limb2.joint23.tilt| <= 0.1 (rad)",
            ),
            (
                vec![("limb1.joint1.zero", "nan")],
                at,
                "calibration.errors.\"limb1.joint1.zero\"",
                "limb1.joint1.zero = NaN is not a finite number (rad)",
            ),
            (
                vec![("limb1.joint1.zero", "-inf")],
                at,
                "calibration.errors.\"limb1.joint1.zero\"",
                "limb1.joint1.zero = -inf is not a finite number (rad)",
            ),
            (
                vec![("limb1.joint1.zero", "\"small\"")],
                at,
                "calibration.errors.\"limb1.joint1.zero\"",
                "limb1.joint1.zero must be a number, got a string",
            ),
        ] {
            let e = DesignFile::parse(&calibrated(&entries), "d.toml").unwrap_err();
            assert_eq!(
                (e.line, e.field.as_deref()),
                (Some(line), Some(field)),
                "{e}"
            );
            assert!(e.message.starts_with(message), "{e}");
            assert_eq!(e.to_string().lines().count(), 1);
        }
        // Lengths scale with rp: 0.15 is inside 0.1·rp for rp = 2, outside for rp = 1.
        let wide = calibrated(&[("limb1.link2.length", "0.15")]);
        assert!(DesignFile::parse(&wide, "d.toml").is_err());
        DesignFile::parse(&wide.replace("rp = 1\n", "rp = 2\n"), "d.toml").unwrap();
        // An unquoted dotted name, on its own line of the table form.
        let text = format!(
            "{GOOD}\n[calibration.errors]\n\"limb1.base_radius\" = 0\nlimb1.base_height = 1e-5\n"
        );
        let e = DesignFile::parse(&text, "d.toml").unwrap_err();
        assert_eq!(
            (e.line, e.field.as_deref()),
            (Some(15), Some("calibration.errors.\"limb1\"")),
            "{e}"
        );
        assert!(e.message.contains("write it quoted"), "{e}");
        // A key of the section that is not `errors`, and a name given twice.
        let e = DesignFile::parse(&format!("{GOOD}\n[calibration]\nerror = {{}}\n"), "d.toml")
            .unwrap_err();
        assert_eq!(e.line, Some(at), "{e}");
        assert!(e.message.contains("error"), "{e}");
        let twice = calibrated(&[("limb1.base_radius", "0"), ("limb1.base_radius", "1e-5")]);
        let e = DesignFile::parse(&twice, "d.toml").unwrap_err();
        assert_eq!(e.line, Some(at), "{e}");
        assert!(e.message.contains("duplicate"), "{e}");
    }

    proptest::proptest! {
        #![proptest_config(crate::test_support::proptest_config(64))]

        /// Any admissible errors come back bit for bit, whatever their size (zeros of either
        /// sign, subnormals, the bounds themselves), and a file with only some names given
        /// (written here by hand, not by `to_toml`) reads those and zero for the rest.
        #[test]
        fn calibration_round_trips_bit_exactly(
            raw in proptest::collection::vec((0u8..6, -1.0f64..1.0), PARAMETER_COUNT),
            rp in 0.5f64..3.0,
            given in proptest::collection::btree_set(0..PARAMETER_COUNT, 0..10),
        ) {
            let text = GOOD.replace("rp = 1\n", &format!("rp = {rp:?}\n"));
            let mut d = DesignFile::parse(&text, "d.toml").unwrap();
            let mut c = GeometryErrors::default();
            for (j, (shape, u)) in raw.iter().enumerate() {
                let max = GeometryErrors::max_error(j, rp);
                c.values[j] = match shape {
                    0 => u * max,
                    1 => u * 1e-6 * max,
                    2 => u.signum() * max,
                    3 => u * 1e-310,
                    4 => if *u < 0.0 { -0.0 } else { 0.0 },
                    _ => u * max * 1e-12,
                };
            }
            d.calibration = Some(c);
            let back = DesignFile::parse(&d.to_toml(), "x").unwrap();
            let got = back.calibration.unwrap();
            for j in 0..PARAMETER_COUNT {
                proptest::prop_assert_eq!(got.values[j].to_bits(), c.values[j].to_bits(), "{}", GeometryErrors::name(j));
            }
            proptest::prop_assert_eq!(&back, &d);
            let entries: Vec<String> = given
                .iter()
                .map(|&j| format!("\"{}\" = {:e}", GeometryErrors::name(j), c.values[j]))
                .collect();
            let partial = format!("{text}\n[calibration.errors]\n{}\n", entries.join("\n"));
            let read = DesignFile::parse(&partial, "p.toml").unwrap().calibration.unwrap();
            for j in 0..PARAMETER_COUNT {
                let want = if given.contains(&j) { c.values[j] } else { 0.0 };
                proptest::prop_assert_eq!(read.values[j].to_bits(), want.to_bits(), "{}", GeometryErrors::name(j));
            }
        }
    }

    #[test]
    fn malformed_and_unknown_keys() {
        let e =
            DesignFile::parse(&GOOD.replace("rb = 0.8", "rb = \"wide\""), "d.toml").unwrap_err();
        assert_eq!(e.line, Some(3));
        assert_eq!(e.field.as_deref(), Some("mechanism.rb"));
        let e =
            DesignFile::parse(&GOOD.replace("l3 = 1.3", "l3 = 1.3\nl4 = 2"), "d.toml").unwrap_err();
        assert!(e.message.contains("l4"), "{e}");
        assert_eq!(e.line, Some(8));
        let e = DesignFile::parse(&GOOD.replace("rp = 1\n", ""), "d.toml").unwrap_err();
        assert!(e.message.contains("rp"), "{e}");
        let e = DesignFile::parse(&GOOD.replace("[1, -1, 1]", "[1, 0, 1]"), "d.toml").unwrap_err();
        assert_eq!(e.field.as_deref(), Some("mechanism.elbow"));
        let e = DesignFile::parse(&GOOD.replace("2e-4", "-1.0"), "d.toml").unwrap_err();
        assert_eq!(
            (e.line, e.field.as_deref()),
            (Some(11), Some("tolerance.angle"))
        );
        let e = DesignFile::parse(&GOOD.replace("zeta = 0.1", "zeta = nan"), "d.toml").unwrap_err();
        assert!(
            e.to_string()
                .contains("mechanism.zeta: zeta = NaN is not a finite number"),
            "{e}"
        );
        let e = DesignFile::parse("[mechanism\nrp = 1", "d.toml").unwrap_err();
        assert_eq!(e.line, Some(1));
    }
}
