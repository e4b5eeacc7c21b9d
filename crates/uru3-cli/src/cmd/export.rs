//! `uru3 export mjcf`: the design as a MuJoCo model (`uru3::io::mjcf`), written atomically.

use crate::args::{ExportArgs, ExportFormat};
use anyhow::Result;
use std::process::ExitCode;
use uru3::io::mjcf::{mjcf_model, DEFAULT_MJCF_POSE};
use uru3::model::pose::Pose;
use uru3_answers::io::atomic::write_atomically;
use uru3_answers::io::input::{load_design, parse_pose, InputError};

/// Run `uru3 export`.
pub fn run(args: &ExportArgs) -> Result<ExitCode> {
    let design = load_design(&args.design)?;
    let pose = match &args.pose {
        Some(p) => parse_pose(p)?,
        None => {
            let [z, x, p] = DEFAULT_MJCF_POSE;
            Pose::new(z, x, p)
        }
    };
    match args.format {
        ExportFormat::Mjcf => {
            let text = mjcf_model(&design, &pose)
                .map_err(|e| InputError(format!("{}: --pose: {e}", args.design.display())))?;
            write_atomically(&args.out, &text)?;
            Ok(ExitCode::SUCCESS)
        }
    }
}
