//! The value flags of the calibration and tolerance commands, validated from their text: a
//! seed, a count in a range, an amount (a noise, a size), the two noise flags of a measurement,
//! and the Monte Carlo samples and distribution of `tolerance`. Each rule's refusal is stated
//! once here, for the binary and the Python package alike: Python passes its arguments' text
//! (so that its refusals are the CLI's) or, for a whole number or a name it has already checked
//! the type of, the value and its own argument name ([`seed_refusal`], [`samples_value`],
//! [`distribution_value`]).

use super::input::{parse_number, InputError};
use std::ops::RangeInclusive;
use uru3::accuracy::tolerance::{Distribution, DEFAULT_SAMPLES, MAX_SAMPLES};
use uru3::io::toml_text::excerpt;
use uru3::model::mechanism::shown;

/// `--seed S`: a whole number from 0 to 2^64 − 1; `default` when absent.
pub fn seed_flag(text: Option<&str>, default: u64) -> Result<u64, InputError> {
    let Some(t) = text else {
        return Ok(default);
    };
    t.trim()
        .parse::<u64>()
        .map_err(|_| seed_refusal("--seed", &format!("'{}'", excerpt(t, 40))))
}

/// The refusal of a seed that is not in `0..=u64::MAX`: `name` is the flag or argument, `got`
/// the value as its user wrote it (quoted text, or a number as Python prints it).
pub fn seed_refusal(name: &str, got: &str) -> InputError {
    InputError(format!(
        "{name}: expected a whole number from 0 to {}, got {got}",
        u64::MAX
    ))
}

/// `--samples N`, the Monte Carlo samples per pose of `tolerance`: a whole number from 1 to
/// [`MAX_SAMPLES`]; [`DEFAULT_SAMPLES`] when absent.
pub fn samples_flag(text: Option<&str>) -> Result<usize, InputError> {
    let Some(t) = text else {
        return Ok(DEFAULT_SAMPLES);
    };
    match t.trim().parse::<usize>() {
        Ok(n) if (1..=MAX_SAMPLES).contains(&n) => Ok(n),
        _ => Err(samples_refusal("--samples", &format!("'{t}'"))),
    }
}

/// The samples `n` of the argument `name` (Python's whole number, already known to be in
/// `0..=u64::MAX`), by the rule of [`samples_flag`].
pub fn samples_value(name: &str, n: u64) -> Result<usize, InputError> {
    usize::try_from(n)
        .ok()
        .filter(|s| (1..=MAX_SAMPLES).contains(s))
        .ok_or_else(|| samples_refusal(name, &n.to_string()))
}

/// The refusal of Monte Carlo samples outside `1..=MAX_SAMPLES`: `got` as its user wrote it
/// (quoted text, or a number as Python prints it).
pub fn samples_refusal(name: &str, got: &str) -> InputError {
    InputError(format!(
        "{name}: expected a whole number of samples from 1 to {MAX_SAMPLES}, got {got}"
    ))
}

/// `--distribution uniform|normal`, the law of each parameter error of `tolerance`; uniform
/// when absent.
pub fn distribution_flag(text: Option<&str>) -> Result<Distribution, InputError> {
    text.map_or(Ok(Distribution::Uniform), |t| {
        distribution_value("--distribution", t.trim())
    })
}

/// The distribution named `text` exactly (`uniform` or `normal`) of the argument `name`.
pub fn distribution_value(name: &str, text: &str) -> Result<Distribution, InputError> {
    match text {
        "uniform" => Ok(Distribution::Uniform),
        "normal" => Ok(Distribution::Normal),
        other => Err(InputError(format!(
            "{name}: expected uniform or normal, got '{other}'"
        ))),
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// One rule, two spellings: the flag's text quoted as given, Python's value as it prints it.
    #[test]
    fn samples_and_distribution_refuse_alike() {
        assert_eq!(samples_flag(None).unwrap(), DEFAULT_SAMPLES);
        assert_eq!(samples_flag(Some(" 20 ")).unwrap(), 20);
        assert_eq!(samples_value("samples", 20).unwrap(), 20);
        let cli = samples_flag(Some("0")).unwrap_err().0;
        let py = samples_value("samples", 0).unwrap_err().0;
        let rule = format!("expected a whole number of samples from 1 to {MAX_SAMPLES}, got");
        assert_eq!(cli, format!("--samples: {rule} '0'"));
        assert_eq!(py, format!("samples: {rule} 0"));
        assert!(samples_value("samples", MAX_SAMPLES as u64 + 1).is_err());
        assert!(matches!(distribution_flag(None), Ok(Distribution::Uniform)));
        assert!(matches!(
            distribution_flag(Some(" normal")),
            Ok(Distribution::Normal)
        ));
        assert!(distribution_value("distribution", " normal").is_err());
        assert_eq!(
            distribution_flag(Some("cauchy")).unwrap_err().0,
            "--distribution: expected uniform or normal, got 'cauchy'"
        );
        assert_eq!(
            seed_flag(Some("-1"), 0).unwrap_err().0,
            format!(
                "--seed: expected a whole number from 0 to {}, got '-1'",
                u64::MAX
            )
        );
    }
}
