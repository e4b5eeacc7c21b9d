//! The subcommands, one module each: it turns validated settings into work on the library and
//! writes the command's outputs. Each is entered one way, `NAME::run(&args) ->
//! anyhow::Result<ExitCode>` (the exit status of a run that succeeds; `main` maps the errors).
//! Flags are parsed in [`crate::args`] and validated in [`crate::settings`]; pages are drawn in
//! [`crate::render`].

pub mod bench;
pub mod calibrate;
pub mod certify;
pub mod chart;
pub mod design;
pub mod eval;
pub mod export;
pub mod fk;
pub mod plan;
pub mod prototype;
pub mod serve;
pub mod tolerance;
