//! Helpers of the `uru3 chart` tests: running the binary with a time bound, and tables of
//! valid rows written without computing them (so resume and merge can be tested in
//! milliseconds).
#![allow(dead_code, unused_imports)]

#[path = "../common/mod.rs"]
mod common;

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

pub const CHART_HEADER: &str = "xi_x_max,zeta,status,rb_over_rp,psi,l2_over_rp,l3_over_rp,max_error_index,lower_bound,continuity_bound,surface_bound,field_max_torsion_rate,min_abs_det_q,min_abs_det_m,min_limb_measure,largest_feasible_xi_x_max,elbow,seed,budget,seconds";
pub const REACH_HEADER: &str = "zeta,largest_feasible_xi_x_max,max_error_index,lower_bound,continuity_bound,surface_bound,seed,budget,seconds";
pub const MARGIN_HEADER: &str = "margin,largest_xi_x_max_fixed_zeta,largest_xi_x_max_free_zeta,best_zeta,zeta,max_torsion_rate,seed,budget,seconds";

/// Run `uru3 ARGS`; fail the test if it runs longer than `limit` (it is killed then).
pub fn uru3_within(args: &[&str], limit: Duration) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_uru3"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run uru3");
    let t = Instant::now();
    loop {
        if child.try_wait().expect("wait for uru3").is_some() {
            return child.wait_with_output().expect("uru3 output");
        }
        if t.elapsed() > limit {
            child.kill().ok();
            let o = child.wait_with_output().expect("uru3 output");
            panic!(
                "uru3 {} ran longer than {limit:?} (killed); stderr: {}",
                args.join(" "),
                String::from_utf8_lossy(&o.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Run `uru3 ARGS` with the bound of a command that computes nothing (reads, checks, draws).
pub fn uru3_quick(args: &[&str]) -> Output {
    uru3_within(args, Duration::from_secs(30))
}

/// A valid `chart.csv` row for a point (`xi`, `zeta` as printed) with a design, computed with
/// `seed` and `budget` (the numbers are plausible, not computed).
pub fn chart_row(xi: &str, zeta: &str, seed: u64, budget: usize) -> Vec<String> {
    let x: f64 = xi.parse().unwrap();
    let mut r: Vec<String> = [
        xi, zeta, "ok", "1.0863", "0.9165", "1.3185", "1.3185", "6.1384", "6.0248", "6.0550",
        "6.0289", "2.4375", "0.9821", "0.6491", "0.8997",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    r.push(format!("{x:?}"));
    r.push("---".into());
    r.extend([seed.to_string(), budget.to_string(), "5.688".into()]);
    r
}

/// A valid `chart.csv` row for a point without a continuous field (one reaches half the
/// point's inclination).
pub fn chart_row_no_field(xi: &str, zeta: &str, seed: u64, budget: usize) -> Vec<String> {
    let reach = 0.5 * xi.parse::<f64>().unwrap();
    let mut r = vec![
        xi.to_string(),
        zeta.to_string(),
        "no continuous singularity-free field".into(),
    ];
    r.extend(std::iter::repeat_n(String::new(), 12));
    r.push(format!("{reach:?}"));
    r.push(String::new());
    r.extend([seed.to_string(), budget.to_string(), "3.5".into()]);
    r
}

/// A row of six given cells followed by the seed, budget and seconds columns.
fn six_then_settings(cells: [&str; 6], seed: u64, budget: usize, seconds: &str) -> Vec<String> {
    let tail = [seed.to_string(), budget.to_string(), seconds.to_string()];
    cells.iter().map(|s| s.to_string()).chain(tail).collect()
}

/// A valid `reach.csv` row.
pub fn reach_row(zeta: &str, seed: u64, budget: usize) -> Vec<String> {
    six_then_settings(
        [zeta, "1.21", "40.5", "20.1", "39.9", "40.2"],
        seed,
        budget,
        "9.25",
    )
}

/// A valid `margin.csv` row (fixed zeta 0, rate limit 2).
pub fn margin_row(margin: &str, seed: u64, budget: usize) -> Vec<String> {
    six_then_settings(
        [margin, "1.2", "1.25", "0.19", "0.000000", "2.0"],
        seed,
        budget,
        "12.5",
    )
}

/// CSV text of a header and rows (fields quoted where needed, as the chart writes them).
pub fn csv_text(header: &str, rows: &[Vec<String>]) -> String {
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_writer(vec![]);
    w.write_record(header.split(',')).unwrap();
    for r in rows {
        w.write_record(r).unwrap();
    }
    String::from_utf8(w.into_inner().unwrap()).unwrap()
}

/// The lines of a table without their last column (`seconds`, the one that differs between
/// runs).
pub fn without_seconds(text: &str) -> Vec<String> {
    text.lines()
        .map(|l| {
            l.rsplit_once(',')
                .map(|(a, _)| a.to_string())
                .unwrap_or_default()
        })
        .collect()
}

pub use common::{assert_bad_input as assert_refused, stderr};

pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}
