//! The command line (DESIGN.md §5): one binary, subcommands.
mod bench;
pub mod run;
pub mod serve;
pub mod sweep;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "rheosweep", version, about = "Viscosity of 2D vesicle suspensions: simulations and parameter sweeps")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run the sweep server (HTTP API, workers) with its SQLite database.
    Serve(serve::ServeArgs),
    /// Run one simulation (progress bar on stderr).
    Run(run::RunArgs),
    /// Client of a running server: submit, status, curve, cancel.
    Sweep(sweep::SweepArgs),
    /// List the single-run presets of configs/presets/runs/.
    Presets,
    /// Benchmarks.
    #[command(subcommand)]
    Bench(bench::BenchCommand),
}

fn presets() -> ExitCode {
    for (name, _) in crate::presets::RUN_PRESETS {
        let text = crate::presets::run_preset_text(name).unwrap_or_default();
        println!("{name:<14} {}", crate::presets::description(&text));
    }
    ExitCode::SUCCESS
}

/// Entry point of the binary.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Serve(a) => serve::run(&a),
        Command::Run(a) => run::run(&a),
        Command::Presets => presets(),
        Command::Sweep(a) => sweep::run(&a),
        Command::Bench(b) => bench::main(b),
    }
}
