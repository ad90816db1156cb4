//! `rheosweep worker`: job threads without the HTTP API, against a shared database (usually
//! PostgreSQL), on any host. They claim jobs under leases (DESIGN.md §5), resume from the
//! checkpoints stored in the database, and on SIGTERM or SIGINT checkpoint, release their jobs
//! and exit (Slurm sends SIGTERM at a job's time limit).
use crate::config::{Config, Overrides};
use crate::metrics::Metrics;
use crate::server::spawn_reaper;
use crate::store::Store;
use crate::worker::{owner_is_dead, process_owner, SimulationRunner, WorkerPool};
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Duration;

/// Arguments of `rheosweep worker`.
#[derive(Args, Debug)]
pub struct WorkerArgs {
    /// Configuration file (default: configs/default.toml when present).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Database URL shared with the server, e.g. postgres://rheosweep@db-host/rheosweep.
    #[arg(long)]
    pub database: Option<String>,
    /// Job threads, one job each (default: the number of cores).
    #[arg(long)]
    pub workers: Option<usize>,
    /// Exit once the queue is empty (for batch schedulers) instead of waiting for work.
    #[arg(long)]
    pub once: bool,
}

async fn terminated() {
    let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()).expect("SIGTERM handler");
    tokio::select! {
        _ = tokio::signal::ctrl_c() => tracing::info!("SIGINT: checkpointing and releasing jobs"),
        _ = term.recv() => tracing::info!("SIGTERM: checkpointing and releasing jobs"),
    }
}

async fn work(cfg: Config, once: bool) -> anyhow::Result<u64> {
    let workers = cfg.worker_count();
    anyhow::ensure!(workers >= 1, "--workers must be at least 1 for a worker process");
    let store = Store::open(&cfg.database).await?;
    let owner = process_owner();
    let me = owner.clone();
    let n = store.reap(|o| owner_is_dead(o, &me)).await?;
    if n > 0 {
        tracing::info!(jobs = n, "re-queued jobs left running by a stopped process on this host");
    }
    let reaper = spawn_reaper(store.clone(), owner.clone(), Duration::from_secs_f64(cfg.reap_every_s));
    let rt = tokio::runtime::Handle::current();
    let metrics = Arc::new(Metrics::default());
    let pool = WorkerPool::start(workers, store.clone(), rt, cfg, &owner, Arc::new(SimulationRunner), metrics, once)?;
    tracing::info!(workers, owner = %owner, backend = store.backend(), once, "worker started");
    let term = terminated();
    tokio::pin!(term);
    let mut tick = tokio::time::interval(Duration::from_millis(200));
    loop {
        tokio::select! {
            _ = &mut term => break,
            _ = tick.tick() => if pool.all_finished() { break },
        }
    }
    let done = pool.jobs_done();
    tokio::task::spawn_blocking(move || pool.shutdown()).await?;
    reaper.abort();
    Ok(done)
}

/// Runs the command.
pub fn run(a: &WorkerArgs) -> ExitCode {
    super::serve::init_tracing();
    let flags = Overrides { bind: None, database: a.database.clone(), workers: a.workers };
    let cfg = match super::serve::load_config(a.config.as_deref(), &flags) {
        Ok(c) => c,
        Err(code) => return code,
    };
    tracing::info!(config = ?cfg.redacted(), "effective configuration");
    let rt = match super::serve::runtime() {
        Ok(rt) => rt,
        Err(code) => return code,
    };
    match rt.block_on(work(cfg, a.once)) {
        Ok(done) => {
            // The one line on stdout, for batch logs and tests.
            println!("worker finished: {done} jobs run to an end");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}
