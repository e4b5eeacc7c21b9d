//! Numbers in messages are readable: a value or bound printed with `{}` of an `f64` is written
//! out digit by digit (`5e-324` takes 327 characters, `1e300` 301), so every message that shows
//! a number goes through `uru3::model::mechanism::shown` (shortest round-trip text, exponent
//! form for very small and very large magnitudes). These properties put generated values of
//! every magnitude into each numeric key of a design file and a spec file and check that a
//! refusal is one short line that shows the value as text reading back to the same number.

use proptest::prelude::*;
use uru3::io::design_file::DesignFile;
use uru3::io::spec_file::parse_spec;
use uru3::model::mechanism::shown;

/// The longest message accepted: a line a terminal shows whole.
const MAX_MESSAGE: usize = 200;

const DESIGN: &str = "[mechanism]\nrp = 1\nrb = 0.8\npsi = 0.9599310885968813\nzeta = 0.1\nl2 = 1.2\nl3 = 1.3\nelbow = [1, -1, 1]\n\n[tolerance]\nangle = 2e-4\nlength = 1e-4\noffset = 1e-4\n\n[hardware]\nu_joint_max_bend = 1.2\nelbow_min = 0.3\nelbow_max = 2.8\n";

const SPEC: &str = "[spec]\nxi_x_max = 1.3\nzeta = 0.0\nmin_base_ratio = 0.5\nmin_height_ratio = 1.0\nmargin_det_q = 0.05\nmargin_det_m = 0.05\nmargin_limb = 0.05\nmax_torsion_rate = 2.0\n\n[hardware]\nu_joint_max_bend = 1.2\nelbow_min = 0.3\nelbow_max = 2.8\n";

/// Values of every magnitude and sign, subnormals and the extremes included.
fn any_magnitude() -> impl Strategy<Value = f64> {
    prop_oneof![
        (-324i32..=308, 1.0f64..10.0, any::<bool>()).prop_map(|(e, m, neg)| {
            let v = format!("{m}e{e}").parse::<f64>().unwrap_or(0.0);
            if neg {
                -v
            } else {
                v
            }
        }),
        Just(5e-324),
        Just(-5e-324),
        Just(f64::MIN_POSITIVE),
        Just(f64::MAX),
        Just(f64::MIN),
        any::<f64>().prop_filter("finite", |v| v.is_finite()),
    ]
}

/// `text` with the value of `key` (the first line starting `key = `) replaced by `v`, written
/// in exponent form so that TOML reads back the same `f64`.
fn with_value(text: &str, key: &str, v: f64) -> String {
    let prefix = format!("{key} = ");
    text.lines()
        .map(|l| {
            if l.starts_with(&prefix) {
                format!("{prefix}{v:e}")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// A refusal of `v` is one short line and shows `v` as text that reads back to `v`.
fn check_message(message: &str, v: f64) -> Result<(), TestCaseError> {
    prop_assert!(!message.contains('\n'), "two lines: {message}");
    prop_assert!(
        message.chars().count() < MAX_MESSAGE,
        "{} characters: {message}",
        message.chars().count()
    );
    let text = shown(v);
    prop_assert!(message.contains(&text), "{message} does not show {text}");
    prop_assert_eq!(text.parse::<f64>().ok(), Some(v));
    Ok(())
}

#[test]
fn shown_is_short_and_reads_back() {
    for v in [
        5e-324,
        -5e-324,
        f64::MIN_POSITIVE,
        f64::MAX,
        1e16,
        1e-5,
        0.1,
        -0.0,
        1.7,
    ] {
        let t = shown(v);
        assert!(t.len() <= 24, "{t}");
        assert_eq!(t.parse::<f64>().unwrap().to_bits(), v.to_bits(), "{t}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 512,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x0075_7233),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// The text of any finite number: at most 24 characters, and it reads back bit for bit.
    #[test]
    fn any_number_is_shown_short_and_exact(v in any_magnitude()) {
        let t = shown(v);
        prop_assert!(t.len() <= 24, "{}", t);
        prop_assert_eq!(t.parse::<f64>().map(f64::to_bits), Ok(v.to_bits()));
    }

    /// Every numeric key of a design file, at every magnitude: accepted, or refused in one
    /// short line that shows the value.
    #[test]
    fn design_file_refusals_show_the_value_short(
        key in prop::sample::select(vec![
            "rp", "rb", "psi", "zeta", "l2", "l3", "angle", "length", "offset",
            "u_joint_max_bend", "elbow_min", "elbow_max",
        ]),
        v in any_magnitude(),
    ) {
        let text = with_value(DESIGN, key, v);
        if let Err(e) = DesignFile::parse(&text, "d.toml") {
            check_message(&e.to_string(), v)?;
        }
    }

    /// Every numeric key of a spec file, at every magnitude: the same.
    #[test]
    fn spec_file_refusals_show_the_value_short(
        key in prop::sample::select(vec![
            "xi_x_max", "zeta", "min_base_ratio", "min_height_ratio", "margin_det_q",
            "margin_det_m", "margin_limb", "max_torsion_rate", "u_joint_max_bend", "elbow_min",
            "elbow_max",
        ]),
        v in any_magnitude(),
    ) {
        let text = with_value(SPEC, key, v);
        if let Err(e) = parse_spec(&text, "s.toml") {
            check_message(&e.to_string(), v)?;
        }
    }
}
