//! `uru3`: command-line front end of the uru3 library. Argument parsing lives in [`args`],
//! validated settings and the work in the command modules; the binary only maps errors to exit
//! statuses: 2 for bad input (one line naming file, line and field), 1 for anything else.

mod args;
mod cmd;
mod output;
mod render;
mod settings;

use clap::Parser;
use std::io::Write;
use std::process::ExitCode;
// Bad input has one error type, uru3-answers', so that errors of its CSV reader map to status 2
// like the binary's own.
use uru3_answers::io::atomic::WriteError;
use uru3_answers::io::input::InputError;

fn main() -> ExitCode {
    let cli = match args::Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return usage_error(e),
    };
    // Every subcommand is entered one way: `cmd::NAME::run(&args) -> Result<ExitCode>`.
    let result = match cli.command {
        args::Command::Eval(a) => cmd::eval::run(&a),
        args::Command::Design(a) => cmd::design::run(&a),
        args::Command::Chart(a) => cmd::chart::run(&a),
        args::Command::Bench(a) => cmd::bench::run(&a),
        args::Command::Fk(a) => cmd::fk::run(&a),
        args::Command::Certify(a) => cmd::certify::run(&a),
        args::Command::Tolerance(a) => cmd::tolerance::run(&a),
        args::Command::Serve(a) => cmd::serve::run(&a),
        args::Command::Export(a) => cmd::export::run(&a),
        args::Command::Prototype(a) => cmd::prototype::run(&a),
        args::Command::Calibrate(args::CalibrateArgs {
            command: Some(args::CalibrateCommand::Plan(a)),
            ..
        }) => cmd::plan::run(&a),
        args::Command::Calibrate(a) => cmd::calibrate::run(&a),
    };
    match result {
        Ok(code) => code,
        // The reader closed stdout (`uru3 … | head -1`): it has what it wanted.
        Err(e) if is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            let code = if is_bad_input(&e) { 2 } else { 1 };
            // Not eprintln!, which panics when stderr is closed.
            let _ = writeln!(std::io::stderr(), "error: {}", one_line(&format!("{e:#}")));
            ExitCode::from(code)
        }
    }
}

/// Whether an error is bad input (exit status 2): an [`InputError`], or a file the atomic writer
/// refuses to replace because its target cannot take a file.
fn is_bad_input(e: &anyhow::Error) -> bool {
    e.downcast_ref::<InputError>().is_some()
        || e.downcast_ref::<WriteError>()
            .is_some_and(WriteError::is_bad_input)
}

/// Whether an error, or any error it wraps, is a write to a closed pipe.
fn is_broken_pipe(e: &anyhow::Error) -> bool {
    use std::io::ErrorKind::BrokenPipe;
    // serde_json and csv wrap the io::Error without naming it as their source.
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == BrokenPipe)
            || c.downcast_ref::<serde_json::Error>()
                .is_some_and(|j| j.io_error_kind() == Some(BrokenPipe))
            || c.downcast_ref::<csv::Error>().is_some_and(
                |c| matches!(c.kind(), csv::ErrorKind::Io(io) if io.kind() == BrokenPipe),
            )
    })
}

/// A command line clap rejects: one line on stderr and exit status 2, like every bad input
/// (clap's own message spans several lines: the error, the usage, a hint). Help and version
/// requests print as clap prints them.
fn usage_error(e: clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    if matches!(
        e.kind(),
        ErrorKind::DisplayHelp
            | ErrorKind::DisplayVersion
            | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
    ) {
        // Help on stdout: a closed pipe is not an error.
        let _ = e.print();
        return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
    }
    let _ = writeln!(std::io::stderr(), "{}", usage_line(&e.render().to_string()));
    ExitCode::from(2)
}

/// The one line of a clap error's text: its message (the first paragraph), then its "did you
/// mean" tips (`tip: a similar subcommand exists: 'design'`), each after "; "; the usage and
/// the `--help` hint are left out.
fn usage_line(text: &str) -> String {
    let mut paragraphs = text.split("\n\n");
    let mut line = one_line(paragraphs.next().unwrap_or_default());
    for tip in paragraphs.filter(|p| p.trim_start().starts_with("tip:")) {
        line.push_str("; ");
        line.push_str(&one_line(tip));
    }
    line
}

/// Collapse a message onto one line.
fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}
