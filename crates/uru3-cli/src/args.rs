//! Command-line arguments (clap). Only syntax here; meaning and validation are in the commands.

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

/// Kinematic design of the 3-URU pure rotational parallel mechanism: singularities and the
/// uncompensatable error of the centre of rotation (Huda, Takeda & Hanagasaki, Meccanica 2011).
#[derive(Debug, Parser)]
#[command(name = "uru3", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Evaluate a design at one pose (--pose) or at every pose of a CSV file (--poses).
    Eval(EvalArgs),
}

#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("input").required(true).args(["pose", "poses"])))]
pub struct EvalArgs {
    /// Design file (TOML, sections [mechanism] and [tolerance]).
    #[arg(long, value_name = "FILE")]
    pub design: PathBuf,
    /// One pose as XI_Z,XI_X,PHI in radians (paper eq. 1).
    #[arg(long, value_name = "XI_Z,XI_X,PHI", allow_hyphen_values = true)]
    pub pose: Option<String>,
    /// CSV of poses with the header xi_z,xi_x,phi; results go to stdout as CSV, in order.
    #[arg(long, value_name = "POSES.csv")]
    pub poses: Option<PathBuf>,
    /// With --pose: print one JSON object instead of the table.
    #[arg(long, requires = "pose")]
    pub json: bool,
}
