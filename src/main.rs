//! The `esph` binary: see [`esph::cli`] for the commands and exit codes.

use clap::Parser;

fn main() -> std::process::ExitCode {
    restore_default_sigpipe();
    esph::cli::main_with(esph::cli::Cli::parse())
}

/// Rust ignores `SIGPIPE`, so a write to a closed pipe (`esph baseline diff | head -1`)
/// fails, and `println!` then panics with exit 101. The default action ends the process
/// quietly, as other command-line tools do.
fn restore_default_sigpipe() {
    #[cfg(unix)]
    // SAFETY: `signal` with `SIG_DFL` changes the disposition of one signal and touches no
    // memory; it runs first in `main`, before any thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}
