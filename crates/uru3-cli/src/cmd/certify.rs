//! `uru3 certify`: prove a saved design's field over its continuous workspace (margins,
//! working mode, an upper bound of the error index), print the verdict (or the certificate
//! as JSON), and write the boxes to a CSV when asked.

use crate::args::CertifyArgs;
use anyhow::Result;
use std::io::Write;
use std::process::ExitCode;
use uru3::certify::workspace::CertifySettings;
use uru3_answers::answers::certify::{
    boxes_csv, certificate_text, certify_design, not_covered, timed_certificate_json,
};
use uru3_answers::io::atomic::write_atomically;
use uru3_answers::io::input::load_design;

/// Run `uru3 certify`: exit status 0 when certified, 1 when a margin is broken or boxes are
/// left undecided (the verdict says which).
pub fn run(args: &CertifyArgs) -> Result<ExitCode> {
    let design = load_design(&args.design)?;
    let path = args.design.display().to_string();
    let c = certify_design(&design, &path, &CertifySettings::default())?;
    let mut out = std::io::stdout().lock();
    if args.json {
        serde_json::to_writer_pretty(&mut out, &timed_certificate_json(&c, &design.mechanism))?;
        writeln!(out)?;
    } else {
        writeln!(out, "{path}: {}", certificate_text(&c))?;
        for n in not_covered(&design.mechanism) {
            writeln!(out, "not covered: {n}")?;
        }
        writeln!(out, "{} boxes evaluated in {:.2} s", c.evaluated, c.seconds)?;
    }
    if let Some(p) = &args.boxes {
        write_atomically(p, boxes_csv(&c)?)?;
    }
    Ok(if c.certified() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
