//! `telar`: wiring only. Parse the command line, dispatch (each command
//! starts tracing with its own defaults).

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    telar::cli::main(telar::cli::Cli::parse())
}
