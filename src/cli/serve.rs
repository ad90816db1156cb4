//! `rheosweep serve`: the server (API, dashboard, workers) with the embedded SQLite default.
use crate::config::{Config, Overrides};
use crate::server::{is_loopback, App};
use crate::worker::SimulationRunner;
use clap::Args;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

/// Arguments of `rheosweep serve`.
#[derive(Args, Debug)]
pub struct ServeArgs {
    /// Configuration file (default: configs/default.toml when present).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Listen address, e.g. 127.0.0.1:8080 (port 0: any free port).
    #[arg(long)]
    pub bind: Option<String>,
    /// Database URL, e.g. sqlite://data/rheosweep.sqlite.
    #[arg(long)]
    pub database: Option<String>,
    /// Worker threads (default: the number of cores).
    #[arg(long)]
    pub workers: Option<usize>,
}

/// Logs to stderr; `RUST_LOG` overrides the default level `info`.
pub fn init_tracing() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info,sqlx=warn".into());
    use std::io::IsTerminal;
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .try_init();
}

async fn shutdown_signal() {
    let ctrl_c = tokio::signal::ctrl_c();
    let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()).expect("SIGTERM handler");
    tokio::select! {
        _ = ctrl_c => tracing::info!("SIGINT: shutting down"),
        _ = term.recv() => tracing::info!("SIGTERM: shutting down"),
    }
}

async fn serve(cfg: Config) -> anyhow::Result<()> {
    let listener =
        tokio::net::TcpListener::bind(&cfg.bind).await.map_err(|e| anyhow::anyhow!("cannot bind {}: {e}", cfg.bind))?;
    let addr = listener.local_addr()?;
    anyhow::ensure!(
        is_loopback(&addr) || cfg.api_token.is_some(),
        "binding {addr} (not loopback) requires RHEOSWEEP_API_TOKEN (or api_token in the config)"
    );
    let app = App::build(cfg, Arc::new(SimulationRunner)).await?;
    // The one line on stdout: tools and tests read the address from it.
    println!("listening on http://{addr}");
    std::io::stdout().flush()?;
    tracing::info!(%addr, "listening");
    app.serve(listener, shutdown_signal()).await
}

/// The effective configuration from `file`, the environment and `flags`; on error it prints
/// the message and gives the exit code 2 (bad usage).
pub fn load_config(file: Option<&std::path::Path>, flags: &Overrides) -> Result<Config, ExitCode> {
    Config::load(file, |k| std::env::var(k).ok(), flags).map_err(|e| {
        eprintln!("error: {e:#}");
        ExitCode::from(2)
    })
}

/// The runtime of `serve` and `worker`: two async threads (the jobs run on their own threads).
pub fn runtime() -> Result<tokio::runtime::Runtime, ExitCode> {
    tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().map_err(|e| {
        eprintln!("error: runtime: {e}");
        ExitCode::from(1)
    })
}

/// Runs the command.
pub fn run(a: &ServeArgs) -> ExitCode {
    init_tracing();
    let flags = Overrides { bind: a.bind.clone(), database: a.database.clone(), workers: a.workers };
    let cfg = match super::serve::load_config(a.config.as_deref(), &flags) {
        Ok(c) => c,
        Err(code) => return code,
    };
    tracing::info!(config = ?cfg.redacted(), "effective configuration");
    let rt = match super::serve::runtime() {
        Ok(rt) => rt,
        Err(code) => return code,
    };
    match rt.block_on(serve(cfg)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}
