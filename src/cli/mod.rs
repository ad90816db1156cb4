//! The command line (DESIGN.md §5): one binary, subcommands.
mod bench;
pub mod reproduce;
pub mod run;
pub mod serve;
pub mod slurm;
pub mod sweep;
pub mod worker;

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
    /// Job threads without the API, against a shared database (PostgreSQL), on any host.
    Worker(worker::WorkerArgs),
    /// Print a Slurm job-array batch script that runs workers against the configured database.
    SlurmScript(slurm::SlurmArgs),
    /// Run one simulation (progress bar on stderr).
    Run(run::RunArgs),
    /// Client of a running server: submit, status, curve, cancel.
    Sweep(sweep::SweepArgs),
    /// List the single-run presets of configs/presets/runs/.
    Presets,
    /// Check a running server's /health (exit 0 when healthy); for container health checks.
    Health {
        /// Server URL.
        #[arg(long, env = "RHEOSWEEP_SERVER", default_value = "http://127.0.0.1:8080")]
        server: String,
    },
    /// The study's figures as preset sweeps (configs/presets/figures/): submit to a server (or
    /// --local), wait, write JSON, CSV and plots to docs/reproduction/.
    Reproduce(reproduce::ReproduceArgs),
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

fn health(server: &str) -> ExitCode {
    let agent: ureq::Agent = ureq::Agent::config_builder()
        .http_status_as_error(false)
        .timeout_global(Some(std::time::Duration::from_secs(5)))
        .build()
        .into();
    match agent.get(format!("{}/health", server.trim_end_matches('/'))).call() {
        Ok(mut r) => {
            let body = r.body_mut().read_to_string().unwrap_or_default();
            println!("{body}");
            if r.status().as_u16() == 200 {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            }
        }
        Err(e) => {
            eprintln!("error: {server}: {e}");
            ExitCode::from(1)
        }
    }
}

/// Entry point of the binary.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Serve(a) => serve::run(&a),
        Command::Run(a) => run::run(&a),
        Command::Worker(a) => worker::run(&a),
        Command::SlurmScript(a) => slurm::run(&a),
        Command::Presets => presets(),
        Command::Sweep(a) => sweep::run(&a),
        Command::Health { server } => health(&server),
        Command::Bench(b) => bench::main(b),
        Command::Reproduce(a) => reproduce::run(&a),
    }
}
