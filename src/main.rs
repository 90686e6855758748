//! The `esph` command line. The study runner replaces this with `list` and `run`.

use clap::{Parser, Subcommand};

/// esph: SPH and ellipsoidal SPH, measured side by side.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List the kernels the workbench provides, with the dimensions each is defined in.
    List,
}

fn main() {
    match Cli::parse().command {
        Command::List => {
            for k in esph::kernel::KernelKind::ALL {
                println!("{:<20} dimensions {:?}", k.name(), k.dimensions());
            }
        }
    }
}
