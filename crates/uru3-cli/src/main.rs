//! `uru3`: command-line front end of the uru3 library. Argument parsing lives in [`args`],
//! validated settings and the work in the command modules; the binary only maps errors to exit
//! statuses: 2 for bad input (one line naming file, line and field), 1 for anything else.

mod args;
mod bench_cmd;
mod chart_cmd;
mod design_cmd;
mod eval;
mod fk_cmd;
mod output;
mod report_html;
mod serve_cmd;
mod tolerance_cmd;

use clap::Parser;
use std::process::ExitCode;
// Bad input has one error type, the library's, so that errors of its CSV reader map to status 2
// like the binary's own; `crate::input` names it for the command modules.
use uru3_cli::input;
use uru3_cli::input::InputError;

fn main() -> ExitCode {
    let cli = args::Cli::parse();
    let result = match cli.command {
        args::Command::Eval(a) => eval::run(&a).map(|()| 0),
        args::Command::Design(a) => design_cmd::run_design(&a),
        args::Command::Chart(a) => chart_cmd::run_chart(&a),
        args::Command::Bench(a) => bench_cmd::run_bench(&a),
        args::Command::Fk(a) => fk_cmd::run_fk(&a),
        args::Command::Tolerance(a) => tolerance_cmd::run(&a).map(|()| 0),
        args::Command::Serve(a) => serve_cmd::run_serve(&a),
    };
    match result {
        Ok(code) => ExitCode::from(code as u8),
        Err(e) => {
            if let Some(io) = e.downcast_ref::<std::io::Error>() {
                if io.kind() == std::io::ErrorKind::BrokenPipe {
                    return ExitCode::SUCCESS;
                }
            }
            let code = if e.downcast_ref::<InputError>().is_some() {
                2
            } else {
                1
            };
            eprintln!("error: {}", one_line(&format!("{e:#}")));
            ExitCode::from(code)
        }
    }
}

/// Collapse a message onto one line.
fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}
