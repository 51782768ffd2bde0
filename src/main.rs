//! The `tessera` binary: parse the command line, run it, and turn any error into one line
//! on stderr and a non-zero exit code (never a panic).

#![deny(clippy::undocumented_unsafe_blocks)]

mod cli;

use clap::Parser;
use std::process::ExitCode;

/// Counts Rust's heap, so that `--bench` can report tessera's own memory apart from the driver's.
#[global_allocator]
static ALLOCATOR: tessera::rust_heap::CountingAllocator = tessera::rust_heap::CountingAllocator;

fn main() -> ExitCode {
    // Warnings by default so validation messages are seen; RUST_LOG overrides.
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    let cli = match cli::args::Cli::try_parse() {
        Ok(cli) => cli,
        // --help and --version are not errors: let clap print them as it likes.
        Err(err) if !err.use_stderr() => err.exit(),
        Err(err) => {
            // clap's usage errors span several lines: the problem, sometimes the arguments it
            // is about on lines of their own, tips, then the usage. Keep the problem and its
            // arguments, on one line.
            let rendered = err.to_string();
            let problem: Vec<&str> = rendered
                .lines()
                .take_while(|line| !line.starts_with("Usage:"))
                .map(str::trim)
                .filter(|line| !line.is_empty() && !line.starts_with("tip:"))
                .filter(|line| !line.starts_with("For more information"))
                .collect();
            eprintln!("tessera: {} (see tessera --help)", problem.join(" "));
            return ExitCode::from(2);
        }
    };
    match cli::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            // `{:#}` joins the context chain with ": " — one line, most general first.
            let message = format!("{err:#}").replace('\n', " ");
            eprintln!("tessera: error: {message}");
            ExitCode::FAILURE
        }
    }
}
