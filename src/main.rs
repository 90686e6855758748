//! The `esph` binary: see [`esph::cli`] for the commands and exit codes.

use clap::Parser;

fn main() -> std::process::ExitCode {
    esph::cli::main_with(esph::cli::Cli::parse())
}
