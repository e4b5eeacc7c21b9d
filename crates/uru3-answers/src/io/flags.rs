//! The value flags of the calibration and tolerance commands, validated from their text: a
//! seed, a count in a range, an amount (a noise, a size) and the two noise flags of a
//! measurement. Each rule's refusal is stated once here, for the binary and the Python package
//! alike (which passes its arguments' text, so that its refusals are the CLI's).

use super::input::{parse_number, InputError};
use std::ops::RangeInclusive;
use uru3::io::toml_text::excerpt;
use uru3::model::mechanism::shown;

/// `--seed S`: a whole number from 0 to 2^64 − 1; `default` when absent.
pub fn seed_flag(text: Option<&str>, default: u64) -> Result<u64, InputError> {
    let Some(t) = text else {
        return Ok(default);
    };
    t.trim().parse::<u64>().map_err(|_| {
        InputError(format!(
            "--seed: expected a whole number from 0 to {}, got '{}'",
            u64::MAX,
            excerpt(t, 40)
        ))
    })
}

/// `FLAG N`: a whole number in `range` (what it counts named by `what`); `default` when absent.
pub fn count_flag(
    flag: &str,
    text: Option<&str>,
    default: usize,
    range: RangeInclusive<usize>,
    what: &str,
) -> Result<usize, InputError> {
    let Some(t) = text else {
        return Ok(default);
    };
    match t.trim().parse::<usize>() {
        Ok(n) if range.contains(&n) => Ok(n),
        _ => Err(InputError(format!(
            "{flag}: expected a whole number of {what} from {} to {}, got '{}'",
            range.start(),
            range.end(),
            excerpt(t, 40)
        ))),
    }
}

/// `FLAG X`: a finite number, at least 0 or, with `positive`, above 0 (in `unit`); `default`
/// when absent.
pub fn amount_flag(
    flag: &str,
    text: Option<&str>,
    default: f64,
    unit: &str,
    positive: bool,
) -> Result<f64, InputError> {
    let Some(t) = text else {
        return Ok(default);
    };
    let x = parse_number(t, &|| flag.to_string())?;
    if x < 0.0 || (positive && x == 0.0) {
        let least = if positive { "above 0" } else { "at least 0" };
        return Err(InputError(format!(
            "{flag}: expected a number {least} ({unit}), got {}",
            shown(x)
        )));
    }
    Ok(x)
}

/// `--sigma-orientation RAD` and `--sigma-marker LEN`, the noise of a measurement (prototype and
/// calibration alike): each at least 0 or, with `positive` (a noise model, which weighs
/// residuals by its inverse), above 0; `defaults` (rad, length unit) when absent.
pub fn sigma_flags(
    orientation: Option<&str>,
    marker: Option<&str>,
    defaults: (f64, f64),
    positive: bool,
) -> Result<(f64, f64), InputError> {
    Ok((
        amount_flag(
            "--sigma-orientation",
            orientation,
            defaults.0,
            "rad",
            positive,
        )?,
        amount_flag(
            "--sigma-marker",
            marker,
            defaults.1,
            "the design's length unit",
            positive,
        )?,
    ))
}
