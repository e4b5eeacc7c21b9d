//! Which margin closes the continuous loops of a design at a given inclination? (A negative
//! margin lets that determinant take either sign, i.e. ignores that singularity.)
//!
//! `cargo run --release -p uru3 --example walls -- [RB PSI L XI_X [ZETA]]`: rp = 1, l2 = l3 = L,
//! lengths in units of rp, angles in rad. Without arguments: the README's delivered design
//! (rb/rp = 0.5895, psi = 1.0381, l2/rp = l3/rp = 1.0671) at the paper's xi_x_max = 1.3, zeta = 0.
use std::io::Write;
use std::process::ExitCode;
use uru3::design::bounds::{BoundResolution, ModeSearch};
use uru3::design::problem::best_mode_or_reach;
use uru3::model::mechanism::{Elbow, Mechanism};
use uru3::model::modes::Margins;

const USAGE: &str = "usage: walls [RB PSI L XI_X [ZETA]]   (rp = 1, l2 = l3 = L, angles in rad; no arguments: 0.5895 1.0381 1.0671 1.3 0)";
const DEFAULTS: [f64; 5] = [0.5895, 1.0381, 1.0671, 1.3, 0.0];
const NAMES: [&str; 5] = ["RB", "PSI", "L", "XI_X", "ZETA"];

/// The five numbers RB PSI L XI_X ZETA from the arguments (none: the defaults; ZETA optional).
fn parse(args: &[String]) -> Result<[f64; 5], String> {
    if args.iter().any(|a| a == "-h" || a == "--help") {
        return Err(String::new());
    }
    if !(args.is_empty() || args.len() == 4 || args.len() == 5) {
        return Err(format!("expected 0, 4 or 5 numbers, got {}", args.len()));
    }
    let mut v = DEFAULTS;
    for (i, a) in args.iter().enumerate() {
        v[i] = a
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("{}: '{a}' is not a finite number", NAMES[i]))?;
    }
    if !(0.0 < v[3] && v[3] < std::f64::consts::FRAC_PI_2) {
        return Err(format!("XI_X: {} must satisfy 0 < XI_X < pi/2", v[3]));
    }
    Ok(v)
}

/// One line about a search: the best working mode and its bounds, or how far a field reaches.
fn describe(s: &ModeSearch, xi_x: f64) -> String {
    match &s.best {
        Some(b) => format!(
            "continuous field up to {xi_x} rad: elbows {:?}, det Q {:+}, det M {:+}; surface bound {:.4}, ring-wise bound {:.4}",
            b.mode.elbows().map(|e| e.sign() as i32),
            b.mode.signs.det_q,
            b.mode.signs.det_m,
            b.surface,
            b.ring_wise
        ),
        None => format!("no continuous field up to {xi_x} rad; the furthest reaches {:.3} rad", s.reach),
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let a = match parse(&args) {
        Ok(a) => a,
        Err(e) if e.is_empty() => {
            println!("{USAGE}");
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            eprintln!("error: {e}\n{USAGE}");
            return ExitCode::from(2);
        }
    };
    let m = match Mechanism::try_new(1.0, a[0], a[1], a[4], a[2], a[2], [Elbow::Plus; 3]) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("error: not a mechanism: {e}\n{USAGE}");
            return ExitCode::from(2);
        }
    };
    // Not println!, which panics when the reader has gone (`| head -1`).
    let mut out = std::io::stdout().lock();
    let header = writeln!(
        out,
        "rb/rp = {}, psi = {} rad, l2/rp = l3/rp = {}, zeta = {} rad; at xi_x_max = {} rad (grid 14 x 72 x 144):",
        a[0], a[1], a[2], a[4], a[3]
    );
    if header.is_err() {
        return ExitCode::SUCCESS;
    }
    let res = BoundResolution {
        n_rings: 14,
        n_z: 72,
        n_s: 144,
    };
    for (name, mg) in [
        (
            "all margins 0.05",
            Margins {
                det_q: 0.05,
                det_m: 0.05,
                limb: 0.05,
            },
        ),
        (
            "det Q margin only",
            Margins {
                det_q: 0.05,
                det_m: 1e-9,
                limb: 1e-9,
            },
        ),
        (
            "det M margin only",
            Margins {
                det_q: 1e-9,
                det_m: 0.05,
                limb: 1e-9,
            },
        ),
        (
            "limb margin only",
            Margins {
                det_q: 1e-9,
                det_m: 1e-9,
                limb: 0.05,
            },
        ),
        (
            "no margins",
            Margins {
                det_q: 1e-9,
                det_m: 1e-9,
                limb: 1e-9,
            },
        ),
        (
            "det Q may vanish",
            Margins {
                det_q: -2.0,
                det_m: 0.05,
                limb: 0.05,
            },
        ),
        (
            "det M may vanish",
            Margins {
                det_q: 0.05,
                det_m: -2.0,
                limb: 0.05,
            },
        ),
        (
            "both may vanish",
            Margins {
                det_q: -2.0,
                det_m: -2.0,
                limb: 0.05,
            },
        ),
        (
            "both vanish, no limb",
            Margins {
                det_q: -2.0,
                det_m: -2.0,
                limb: 1e-9,
            },
        ),
    ] {
        // Without a field up to XI_X: how far one reaches, bisected to 1 mrad.
        let s = best_mode_or_reach(
            &m,
            a[3],
            &res,
            &mg,
            uru3::design::optimisation::DEFAULT_MAX_TORSION_RATE,
            1e-3,
        );
        if writeln!(out, "{name:>20}: {}", describe(&s, a[3])).is_err() {
            break;
        }
    }
    ExitCode::SUCCESS
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strings(a: &[&str]) -> Vec<String> {
        a.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn arguments_default_or_are_named_when_bad() {
        assert_eq!(parse(&[]).unwrap(), DEFAULTS);
        assert_eq!(
            parse(&strings(&["0.8", "0.9", "1.2", "0.6"])).unwrap(),
            [0.8, 0.9, 1.2, 0.6, 0.0]
        );
        assert_eq!(
            parse(&strings(&["0.8", "0.9", "1.2", "0.6", "0.1"])).unwrap()[4],
            0.1
        );
        assert!(parse(&strings(&["0.8", "0.9"]))
            .unwrap_err()
            .contains("got 2"));
        assert!(parse(&strings(&["x", "0.9", "1.2", "0.6"]))
            .unwrap_err()
            .starts_with("RB:"));
        assert!(parse(&strings(&["0.8", "NaN", "1.2", "0.6"]))
            .unwrap_err()
            .starts_with("PSI:"));
        assert!(parse(&strings(&["0.8", "0.9", "1.2", "2.0"]))
            .unwrap_err()
            .starts_with("XI_X:"));
        assert_eq!(parse(&strings(&["--help"])).unwrap_err(), "");
    }

    #[test]
    fn output_is_sentences_not_debug_structs() {
        let m = Mechanism::try_new(1.0, 0.8, 0.9599, 0.1, 1.2, 1.2, [Elbow::Plus; 3]).unwrap();
        let res = BoundResolution {
            n_rings: 4,
            n_z: 12,
            n_s: 24,
        };
        let mg = Margins {
            det_q: 0.01,
            det_m: 0.01,
            limb: 0.01,
        };
        for xi_x in [0.2, 1.5] {
            let line = describe(&best_mode_or_reach(&m, xi_x, &res, &mg, 2.0, 1e-2), xi_x);
            assert!(line.contains("continuous field"), "{line}");
            assert!(
                !line.contains("Some(") && !line.contains("None") && !line.contains("Mode"),
                "{line}"
            );
        }
    }
}
