//! The server: store, reaper, workers and the HTTP API, with a `serve(listener, shutdown)`
//! seam so tests bind 127.0.0.1:0 and stop it with a signal of their own.
use crate::api::{router, AppState};
use crate::config::Config;
use crate::store::Store;
use crate::worker::{owner_is_dead, process_owner, Runner, WorkerPool};
use std::future::Future;
use std::sync::Arc;
use std::time::Duration;
use tokio::net::TcpListener;

/// A built application, not yet serving.
pub struct App {
    state: AppState,
    pool: WorkerPool,
    reaper: tokio::task::JoinHandle<()>,
}

impl App {
    /// Opens the store, re-queues what a dead predecessor left running, and starts the reaper
    /// and the workers. Must be called inside a tokio runtime.
    pub async fn build(cfg: Config, runner: Arc<dyn Runner>) -> anyhow::Result<App> {
        let store = Store::open(&cfg.database).await?;
        let owner = process_owner();
        let me = owner.clone();
        let n = store.reap(|o| owner_is_dead(o, &me)).await?;
        if n > 0 {
            tracing::info!(jobs = n, "re-queued jobs left running by a stopped server");
        }
        let reaper = spawn_reaper(store.clone(), owner.clone(), Duration::from_secs_f64(cfg.reap_every_s));
        let workers = cfg.worker_count();
        let metrics = Arc::new(crate::metrics::Metrics::default());
        let rt = tokio::runtime::Handle::current();
        let pool = WorkerPool::start(workers, store.clone(), rt, cfg.clone(), &owner, runner, metrics.clone(), false)?;
        tracing::info!(workers, owner = %owner, "workers started");
        let state = AppState { store, cfg: Arc::new(cfg), wake: pool.wake(), metrics };
        Ok(App { state, pool, reaper })
    }

    /// Serves until `shutdown` resolves, then stops the workers (each checkpoints and releases
    /// its job).
    pub async fn serve(
        self,
        listener: TcpListener,
        shutdown: impl Future<Output = ()> + Send + 'static,
    ) -> anyhow::Result<()> {
        let app = router(self.state.clone());
        axum::serve(listener, app).with_graceful_shutdown(shutdown).await?;
        tracing::info!("stopping workers");
        let pool = self.pool;
        tokio::task::spawn_blocking(move || pool.shutdown()).await?;
        self.reaper.abort();
        tracing::info!("stopped");
        Ok(())
    }
}

/// Re-queues, every `every`, running jobs whose lease expired or whose owner on this host is
/// gone. Every server and every worker process runs one: the passes are fenced, so any number
/// of them may race.
pub fn spawn_reaper(store: Store, me: String, every: Duration) -> tokio::task::JoinHandle<()> {
    tokio::spawn(async move {
        let mut tick = tokio::time::interval(every);
        loop {
            tick.tick().await;
            match store.reap(|o| owner_is_dead(o, &me)).await {
                Ok(0) => {}
                Ok(n) => tracing::info!(jobs = n, "re-queued jobs with expired leases"),
                Err(e) => tracing::warn!("reaper: {e}"),
            }
        }
    })
}

/// Whether an address is loopback (the only place the server may run without a token).
pub fn is_loopback(addr: &std::net::SocketAddr) -> bool {
    addr.ip().is_loopback()
}
