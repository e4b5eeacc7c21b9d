//! Command-line arguments (clap). Only syntax here; meaning and validation are in
//! [`crate::settings`] (the spec and the flags that override it) and the commands.

// The doc comments here are the --help text, which names TOML sections as [mechanism] etc.;
// they are not intra-doc links.
#![allow(rustdoc::broken_intra_doc_links)]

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
    /// Evaluate a design at one pose (--pose), at every pose of a CSV file (--poses), or over
    /// its saved workspace and field (--grid).
    Eval(EvalArgs),
    /// Find the optimum design for a specification (default: the paper's case, xi_x_max = 1.3,
    /// zeta = 0) and write design.toml, summary.json and report.html.
    Design(DesignArgs),
    /// Design charts: one optimum design per point of a sweep (presets fig8, fig9; reach;
    /// margin; merge of shards), resumable and shardable.
    Chart(ChartArgs),
    /// Time the batch evaluation kernel on a pose file; prints one JSON object.
    Bench(BenchArgs),
    /// Forward kinematics: every orientation that actuated angles assemble (--theta), or one
    /// assembly mode tracked along a CSV path of actuated angles (--path, --start).
    Fk(FkArgs),
    /// Prove a saved design's field over its continuous workspace by interval arithmetic: every
    /// margin and the working mode held, an upper bound of the error index, or a pose that
    /// breaks a margin (exit status 1 unless certified).
    Certify(CertifyArgs),
    /// Tolerance analysis with the full geometric error model at one pose (--pose) or over the
    /// saved workspace (--grid): first-order worst case, exact Monte Carlo, error budget.
    Tolerance(ToleranceArgs),
    /// Serve an interactive 3-D viewer of a design and its JSON API over HTTP (loopback).
    ///
    /// Limits: a request head must arrive within 10 s (also the longest idle time of a
    /// kept-alive connection), a request body within 10 s (else 408), and a response the client
    /// stops reading for 10 s ends the connection; at most 1024 connections at once, beyond
    /// which the one silent for longest with no request being answered is closed; request heads
    /// of at most 8 KiB (else 431) and bodies of at most 4 KiB (else 413, from the header); at
    /// most 2 /api/grid answers at once (else 503, Retry-After: 1). Bodies must be
    /// application/json (else 415) with each key once (else 400 naming it). Bound to a loopback
    /// address, only requests with Host localhost, 127.0.0.1, [::1] or the bound address, with
    /// the port, are answered (else 421): a guard against DNS rebinding. Refusals are JSON
    /// {"error": "..."} naming the field, header or limit.
    Serve(ServeArgs),
    /// Export a design to another tool's format: `mjcf`, a MuJoCo model of the whole linkage
    /// assembled at --pose (README: MuJoCo).
    Export(ExportArgs),
    /// Simulate a built mechanism (a prototype): its 69 geometric errors drawn from the
    /// design's [tolerance], an instrument placed at random, and what it would measure at
    /// commanded poses (noise, optional gross errors); writes measurements.csv, markers.csv,
    /// truth.toml and summary.json.
    Prototype(PrototypeArgs),
    /// Identify a built mechanism's geometric errors from measurements (Levenberg–Marquardt on
    /// the exact closure; identifiability, standard errors, gross errors) and write the
    /// calibrated design.toml, summary.json and report.html.
    Calibrate(CalibrateArgs),
}

#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("where").args(["poses", "n"])))]
pub struct PrototypeArgs {
    /// Design file (TOML, sections [mechanism] and [tolerance]; [workspace] and [field] for --n).
    #[arg(long, value_name = "FILE")]
    pub design: PathBuf,
    /// The commanded poses: a CSV with the header xi_z,xi_x,phi (what eval --poses reads).
    #[arg(long, value_name = "POSES.csv")]
    pub poses: Option<PathBuf>,
    /// Number of commanded poses, planned over the design's [workspace] with its [field] as
    /// calibrate plan chooses them for these measurements (default 40).
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub n: Option<String>,
    /// Random seed of the errors, the instrument and the noise (default 1).
    #[arg(long, value_name = "S", allow_hyphen_values = true)]
    pub seed: Option<String>,
    /// Standard deviation of the orientation noise per axis, rad (default 1e-5).
    #[arg(long, value_name = "RAD", allow_hyphen_values = true)]
    pub sigma_orientation: Option<String>,
    /// Standard deviation of each marker coordinate, length unit (default 1e-6·rp).
    #[arg(long, value_name = "LEN", allow_hyphen_values = true)]
    pub sigma_marker: Option<String>,
    /// Do not measure the orientation (markers only).
    #[arg(long)]
    pub no_orientation: bool,
    /// Number of markers on the platform (default 3; 0: orientation only).
    #[arg(long, value_name = "K", allow_hyphen_values = true)]
    pub markers: Option<String>,
    /// Number of rows given a gross error (default 0).
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub outliers: Option<String>,
    /// Size of a gross error, rad (markers: this times rp; default 0.0175, 1°).
    #[arg(long, value_name = "RAD", allow_hyphen_values = true)]
    pub outlier_size: Option<String>,
    /// Output folder: replaced as a whole, only if it is new, empty or a uru3 prototype folder.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct CalibrateArgs {
    /// `plan`: choose the poses of a calibration instead.
    #[command(subcommand)]
    pub command: Option<CalibrateCommand>,
    /// Design file (TOML, sections [mechanism] and [tolerance]).
    #[arg(long, value_name = "FILE", required = true)]
    pub design: Option<PathBuf>,
    /// The measurement file (CSV: theta1,theta2,theta3, then qw,qx,qy,qz or xi_z,xi_x,phi,
    /// and markers m1_x,m1_y,m1_z, ...).
    #[arg(long, value_name = "M.csv", required = true)]
    pub measurements: Option<PathBuf>,
    /// The markers' coordinates in the platform frame (CSV marker,x,y,z); without it they are
    /// identified with the instrument's frame.
    #[arg(long, value_name = "P.csv")]
    pub markers: Option<PathBuf>,
    /// Standard deviation of the orientation measurement per axis, rad (default 1e-5).
    #[arg(long, value_name = "RAD", allow_hyphen_values = true)]
    pub sigma_orientation: Option<String>,
    /// Standard deviation of each marker coordinate, length unit (default 1e-6·rp).
    #[arg(long, value_name = "LEN", allow_hyphen_values = true)]
    pub sigma_marker: Option<String>,
    /// A prototype's truth.toml: compare the identified errors with the true ones and verify
    /// the calibration on held-out rows.
    #[arg(long, value_name = "T.toml")]
    pub truth: Option<PathBuf>,
    /// Rows held out of the identification for the verification: a fraction in [0, 1) or a
    /// whole number of rows (default 0.2 with --truth, else 0).
    #[arg(long, value_name = "FRACTION|N", allow_hyphen_values = true)]
    pub held_out: Option<String>,
    /// Output folder: replaced as a whole, only if it is new, empty or a uru3 calibration folder.
    #[arg(long, value_name = "DIR", required = true)]
    pub out: Option<PathBuf>,
}

/// The subcommands of `uru3 calibrate`.
#[derive(Debug, Subcommand)]
pub enum CalibrateCommand {
    /// Choose N poses of the design's workspace (with its field) that make the identification
    /// as well determined as possible (D-optimality), against N random ones: writes poses.csv
    /// (what prototype --poses and eval --poses read), random-poses.csv and summary.json (the
    /// observability indices O1–O4 and the worst standard error of both).
    Plan(PlanArgs),
}

#[derive(Debug, Args)]
pub struct PlanArgs {
    /// Design file (TOML, sections [mechanism], [tolerance], [workspace] and [field]).
    #[arg(long, value_name = "FILE")]
    pub design: PathBuf,
    /// Number of poses (default 60).
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub n: Option<String>,
    /// Do not plan orientation measurements (markers only).
    #[arg(long)]
    pub no_orientation: bool,
    /// Number of markers measured (default 3, the layout of prototype; 0: orientation only).
    #[arg(long, value_name = "K", allow_hyphen_values = true)]
    pub markers: Option<String>,
    /// The marker coordinates will be identified (not given in the platform frame).
    #[arg(long)]
    pub markers_unknown: bool,
    /// Standard deviation of the orientation noise per axis, rad (default 1e-5).
    #[arg(long, value_name = "RAD", allow_hyphen_values = true)]
    pub sigma_orientation: Option<String>,
    /// Standard deviation of each marker coordinate, length unit (default 1e-6·rp).
    #[arg(long, value_name = "LEN", allow_hyphen_values = true)]
    pub sigma_marker: Option<String>,
    /// Seed of the random baseline (default 1).
    #[arg(long, value_name = "S", allow_hyphen_values = true)]
    pub seed: Option<String>,
    /// Output folder: replaced as a whole, only if it is new, empty or a uru3 plan folder.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

/// What `uru3 export` writes.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum ExportFormat {
    /// MuJoCo MJCF XML.
    Mjcf,
}

#[derive(Debug, Args)]
pub struct CertifyArgs {
    /// Design file (TOML with [workspace] and [field], as uru3 design saves it).
    #[arg(long, value_name = "FILE")]
    pub design: PathBuf,
    /// Print the certificate as JSON instead of the verdict.
    #[arg(long)]
    pub json: bool,
    /// Write the final boxes (tilt ranges, status, bounds) to this CSV (atomically).
    #[arg(long, value_name = "FILE.csv")]
    pub boxes: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The format.
    #[arg(value_enum)]
    pub format: ExportFormat,
    /// Design file (TOML, section [mechanism]; [hardware] radii, when given, size the links).
    #[arg(long, value_name = "FILE")]
    pub design: PathBuf,
    /// The assembled pose of the model's qpos0, XI_Z,XI_X,PHI in radians (default 0.3,0.5,0.9).
    #[arg(long, value_name = "XI_Z,XI_X,PHI", allow_hyphen_values = true)]
    pub pose: Option<String>,
    /// Output file (written atomically).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
}

#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("input").required(true).args(["theta", "path"])))]
pub struct FkArgs {
    /// Design file (TOML, section [mechanism]).
    #[arg(long, value_name = "FILE")]
    pub design: PathBuf,
    /// Actuated angles THETA1,THETA2,THETA3 in radians (CONVENTIONS §3).
    #[arg(long, value_name = "T1,T2,T3", allow_hyphen_values = true)]
    pub theta: Option<String>,
    /// CSV of actuated angles with the header theta1,theta2,theta3: follow one assembly mode
    /// from --start along its rows; CSV on stdout.
    #[arg(long, value_name = "PATH.csv", requires = "start")]
    pub path: Option<PathBuf>,
    /// With --path: the orientation XI_Z,XI_X,PHI (rad) at the first row, to within 1e-3 rad.
    #[arg(
        long,
        value_name = "XI_Z,XI_X,PHI",
        allow_hyphen_values = true,
        requires = "path"
    )]
    pub start: Option<String>,
    /// With --theta: print a JSON list of the solutions instead of the table.
    #[arg(long, requires = "theta")]
    pub json: bool,
}

#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("where").required(true).args(["pose", "grid"])))]
pub struct ToleranceArgs {
    /// Design file (TOML; tolerances per parameter class in [tolerance]).
    #[arg(long, value_name = "FILE")]
    pub design: PathBuf,
    /// One pose as XI_Z,XI_X,PHI in radians (paper eq. 1).
    #[arg(long, value_name = "XI_Z,XI_X,PHI", allow_hyphen_values = true)]
    pub pose: Option<String>,
    /// The design's saved [workspace] and [field] on an NXxNZ grid, as in eval --grid.
    #[arg(long, value_name = "NXxNZ")]
    pub grid: Option<String>,
    /// Monte Carlo samples per pose (default 10000).
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub samples: Option<String>,
    /// Distribution of each parameter error: uniform over ±tolerance (default) or normal with
    /// sigma = tolerance/3.
    #[arg(long, value_name = "uniform|normal")]
    pub distribution: Option<String>,
    /// Random seed (default 1).
    #[arg(long, value_name = "S", allow_hyphen_values = true)]
    pub seed: Option<String>,
    /// JSON: one object per pose (an array with --grid).
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct ServeArgs {
    /// Design file (TOML); its [workspace] and [field], when saved, drive the heat map.
    #[arg(long, value_name = "FILE")]
    pub design: PathBuf,
    /// TCP port; 0 picks a free one (the address is printed on stdout).
    #[arg(long, default_value_t = 8080)]
    pub port: u16,
    /// Address to bind (default loopback only).
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1")]
    pub bind: String,
    /// The connection timeout in milliseconds (head, idle, body, stalled response); hidden, for
    /// tests.
    #[arg(long, value_name = "MS", hide = true)]
    pub timeout_ms: Option<u64>,
}

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Design file.
    #[arg(long, value_name = "FILE")]
    pub design: PathBuf,
    /// Poses (CSV with the header xi_z,xi_x,phi), read before timing.
    #[arg(long, value_name = "POSES.csv")]
    pub poses: PathBuf,
    /// Evaluate the whole file this many times (1 ..= 1000000), each timed on its own (the
    /// JSON gives the best, median, mean and slowest).
    #[arg(long, default_value_t = 1, allow_hyphen_values = true)]
    pub repeat: usize,
    /// Threads (default: all cores; at most 4 × the cores).
    #[arg(long, allow_hyphen_values = true)]
    pub threads: Option<usize>,
    /// Also compute the four per-source shares.
    #[arg(long)]
    pub per_source: bool,
    /// Also compute the least limb and elbow measures and the reach excess (by default the
    /// outcome, the index, det Q and det M: what the numba peer computes).
    #[arg(long)]
    pub measures: bool,
}

#[derive(Debug, Args)]
pub struct ChartArgs {
    /// fig8 (zeta = 0, xi_x_max = 0.1..1.3), fig9 (xi_x_max 0.6 and 1.3, zeta = -0.87..0.87),
    /// reach (largest inclination with a continuous field against --zeta), margin (largest
    /// inclination against the singularity margin, at --zeta fixed and with zeta free), merge
    /// (join the shards given after --out); none: the sweep of --xi-x-max and --zeta. A preset
    /// sets its own sweep: --xi-x-max or --zeta (or a [chart] key of the spec file) for an axis
    /// it fixes is refused, not ignored.
    pub what: Option<String>,
    /// With merge: the shards' chart.csv, reach.csv or margin.csv files, or their folders.
    pub inputs: Vec<PathBuf>,
    /// Output folder (chart.csv, SVG charts, chart.html). Re-running resumes: the rows already
    /// there are reused only when they belong to the sweep and were computed with the same
    /// settings (else the run is refused). One run at a time: DIR/chart.lock holds the
    /// folder while a run writes it.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Inclinations: a list a,b,c or start:stop:step (rad); not with fig8, fig9, reach, margin.
    #[arg(long, value_name = "LIST", allow_hyphen_values = true)]
    pub xi_x_max: Option<String>,
    /// Joint-5 elevations: a list or start:stop:step (rad); not with fig8, fig9; one value with
    /// margin.
    #[arg(long, value_name = "LIST", allow_hyphen_values = true)]
    pub zeta: Option<String>,
    /// Margin chart: margins on |det Q|, |det M| and the limb measures (one value for all
    /// three per point), a list or start:stop:step (default 0.01:0.1:0.01).
    #[arg(long, value_name = "LIST", allow_hyphen_values = true)]
    pub margin: Option<String>,
    /// Specification file (TOML [spec]) for everything else.
    #[arg(long, value_name = "FILE")]
    pub spec: Option<PathBuf>,
    /// Run only every N-th point starting at K (0 <= K < N).
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// Objective evaluations of each design search.
    #[arg(long, allow_hyphen_values = true)]
    pub budget: Option<usize>,
    /// Random seed.
    #[arg(long, allow_hyphen_values = true)]
    pub seed: Option<u64>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

#[derive(Debug, Args)]
pub struct DesignArgs {
    /// Specification file (TOML, section [spec]); without it, the paper's case.
    #[arg(long, value_name = "FILE")]
    pub spec: Option<PathBuf>,
    /// Output folder (default out/design): replaced as a whole, only if it is new, empty or a
    /// uru3 design folder (holds summary.json); its parent must exist (out/ is created for the
    /// default).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Field form: surface (default: a C² spline over the tilt plane through the surface bound's
    /// discrete field), torsion (Fourier in xi_z) or paper (eq. 12).
    #[arg(long, value_name = "surface|torsion|paper")]
    pub field: Option<String>,
    /// Largest inclination of the workspace (rad); overrides the spec file.
    #[arg(long, value_name = "RAD", allow_hyphen_values = true)]
    pub xi_x_max: Option<f64>,
    /// Elevation of the joint-5 axes (rad), fixed; overrides the spec file.
    #[arg(long, value_name = "RAD", allow_hyphen_values = true)]
    pub zeta: Option<f64>,
    /// Random seed of the optimiser.
    #[arg(long, allow_hyphen_values = true)]
    pub seed: Option<u64>,
    /// Objective evaluations of each global search (10 ..= 10000000).
    #[arg(long, allow_hyphen_values = true)]
    pub budget: Option<usize>,
    /// Exit with status 1 when the specification cannot be met.
    #[arg(long)]
    pub strict: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("input").required(true).args(["pose", "poses", "grid"])))]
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
    /// Evaluate the design's saved [workspace] and [field] on an NXxNZ grid (xi_x from 0 to
    /// xi_x_max, xi_z over [0, 2π)), CSV on stdout as with --poses.
    #[arg(long, value_name = "NXxNZ")]
    pub grid: Option<String>,
    /// With --pose: print one JSON object instead of the table.
    #[arg(long, requires = "pose")]
    pub json: bool,
}
