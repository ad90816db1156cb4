//! Workers: dedicated OS threads, one job each (never on the async runtime, never rayon tasks,
//! DESIGN.md §1). A worker claims a job, runs `Simulation::run` with an observer that renews
//! the lease and records progress (at most every `progress_every_s`), checkpoints every
//! `checkpoint_every_s`, stops within one sample when its job was cancelled or its lease lost,
//! and on shutdown checkpoints, releases the job and exits. Panics fail that job only.
use crate::config::Config;
use crate::metrics::Metrics;
use crate::store::{Claimed, Store};
use serde_json::json;
use std::ops::ControlFlow;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use tokio::runtime::Handle;
use vesicle_lbm::{Checkpoint, CoreError, Observer, Outcome, Params, Progress, Simulation};

/// What runs a job (the simulation; tests substitute faults).
pub trait Runner: Send + Sync + 'static {
    /// Runs `params`, resuming from `checkpoint` when given.
    fn run(&self, params: Params, checkpoint: Option<Checkpoint>, obs: &mut JobObserver) -> Result<Outcome, CoreError>;
}

/// The real runner.
pub struct SimulationRunner;

impl Runner for SimulationRunner {
    fn run(&self, params: Params, checkpoint: Option<Checkpoint>, obs: &mut JobObserver) -> Result<Outcome, CoreError> {
        let mut sim = match checkpoint {
            Some(cp) => Simulation::resume(&cp)?,
            None => Simulation::new(params)?,
        };
        sim.run(obs)
    }
}

/// Wakes idle workers when work arrives (submission, retry) instead of waiting for their poll.
#[derive(Default)]
pub struct Wake {
    generation: Mutex<u64>,
    cv: Condvar,
}

impl Wake {
    /// Wakes every idle worker.
    pub fn notify(&self) {
        *self.generation.lock().expect("wake lock") += 1;
        self.cv.notify_all();
    }

    fn wait(&self, timeout: Duration) {
        let g = self.generation.lock().expect("wake lock");
        let start = *g;
        let _ = self.cv.wait_timeout_while(g, timeout, |g| *g == start);
    }
}

/// Identity of this process: `host:pid:nonce`; workers append `:wN`.
pub fn process_owner() -> String {
    format!("{}:{}:{:08x}", hostname(), std::process::id(), uuid::Uuid::new_v4().as_u128() as u32)
}

fn hostname() -> String {
    let mut buf = [0u8; 256];
    // SAFETY: gethostname writes at most buf.len() bytes into the buffer we own.
    let rc = unsafe { libc::gethostname(buf.as_mut_ptr() as *mut libc::c_char, buf.len()) };
    if rc != 0 {
        return "localhost".into();
    }
    let end = buf.iter().position(|&b| b == 0).unwrap_or(buf.len());
    String::from_utf8_lossy(&buf[..end]).into_owned()
}

/// Whether `owner` was a process on this host that is gone: another pid that no longer exists,
/// or our own pid with another nonce (a restarted container where we are pid 1 again). Such
/// jobs need not wait for their lease to expire.
pub fn owner_is_dead(owner: &str, me: &str) -> bool {
    let mut o = owner.split(':');
    let mut m = me.split(':');
    let (Some(oh), Some(op), Some(on)) = (o.next(), o.next(), o.next()) else { return false };
    let (Some(mh), Some(mp), Some(mn)) = (m.next(), m.next(), m.next()) else { return false };
    if oh != mh {
        return false;
    }
    if op == mp {
        return on != mn;
    }
    match op.parse::<i32>() {
        // SAFETY: kill with signal 0 only checks for existence.
        Ok(pid) => unsafe { libc::kill(pid, 0) != 0 && *libc::__errno_location() == libc::ESRCH },
        Err(_) => false,
    }
}

/// How a job's run ended from the observer's point of view.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    /// Still running.
    No,
    /// Cancelled, or the lease was lost: stop without writing anything.
    Lost,
    /// The worker is shutting down: checkpointed, release the job.
    Shutdown,
}

/// The observer of a job's simulation: lease, progress, checkpoints, cancellation, shutdown.
pub struct JobObserver {
    store: Store,
    rt: Handle,
    job: String,
    owner: String,
    lease_ms: i64,
    progress_every: Duration,
    checkpoint_every: Duration,
    shutdown: Arc<AtomicBool>,
    metrics: Arc<Metrics>,
    cells: u64,
    last_step: u64,
    last_beat: Instant,
    last_checkpoint: Instant,
    checkpointed_for_shutdown: bool,
    /// Why the run was stopped.
    pub stop: Stop,
}

impl Observer for JobObserver {
    fn on_sample(&mut self, p: &Progress) -> ControlFlow<()> {
        if self.shutdown.load(Ordering::Relaxed) {
            if self.checkpointed_for_shutdown {
                self.stop = Stop::Shutdown;
                return ControlFlow::Break(());
            }
            return ControlFlow::Continue(()); // checkpoint_due asks for the checkpoint first
        }
        if self.last_beat.elapsed() >= self.progress_every {
            self.last_beat = Instant::now();
            self.metrics.add_updates(p.step.saturating_sub(self.last_step) * self.cells);
            self.last_step = p.step;
            let beat = self.rt.block_on(self.store.heartbeat(
                &self.job,
                &self.owner,
                self.lease_ms,
                p.fraction,
                p.step,
                p.strain,
                p.eta,
            ));
            match beat {
                Ok(true) => {}
                Ok(false) => {
                    self.stop = Stop::Lost;
                    return ControlFlow::Break(());
                }
                Err(e) => tracing::warn!(job = %self.job, "heartbeat failed: {e}"),
            }
        }
        ControlFlow::Continue(())
    }

    fn checkpoint_due(&mut self, _p: &Progress) -> bool {
        self.shutdown.load(Ordering::Relaxed) || self.last_checkpoint.elapsed() >= self.checkpoint_every
    }

    fn on_checkpoint(&mut self, c: &Checkpoint) {
        self.last_checkpoint = Instant::now();
        let data = match serde_json::to_vec(c) {
            Ok(d) => d,
            Err(e) => return tracing::error!(job = %self.job, "checkpoint does not serialise: {e}"),
        };
        match self.rt.block_on(self.store.save_checkpoint(&self.job, &self.owner, c.state.step, &data)) {
            Ok(true) => tracing::debug!(job = %self.job, step = c.state.step, bytes = data.len(), "checkpoint"),
            Ok(false) => self.stop = Stop::Lost,
            Err(e) => tracing::warn!(job = %self.job, "checkpoint not stored: {e}"),
        }
        if self.shutdown.load(Ordering::Relaxed) {
            self.checkpointed_for_shutdown = true;
        }
    }
}

/// The running workers.
pub struct WorkerPool {
    jobs_done: Arc<std::sync::atomic::AtomicU64>,
    threads: Vec<JoinHandle<()>>,
    shutdown: Arc<AtomicBool>,
    wake: Arc<Wake>,
}

#[derive(Clone)]
struct WorkerContext {
    store: Store,
    rt: Handle,
    cfg: Config,
    runner: Arc<dyn Runner>,
    shutdown: Arc<AtomicBool>,
    wake: Arc<Wake>,
    metrics: Arc<Metrics>,
    once: bool,
    jobs_done: Arc<std::sync::atomic::AtomicU64>,
}

impl WorkerPool {
    /// Starts `n` worker threads. With `once`, each exits as soon as it finds the queue empty
    /// (for batch schedulers); otherwise they wait for work until shut down.
    #[allow(clippy::too_many_arguments)]
    pub fn start(
        n: usize,
        store: Store,
        rt: Handle,
        cfg: Config,
        owner: &str,
        runner: Arc<dyn Runner>,
        metrics: Arc<Metrics>,
        once: bool,
    ) -> std::io::Result<WorkerPool> {
        let shutdown = Arc::new(AtomicBool::new(false));
        let wake = Arc::new(Wake::default());
        let jobs_done = Arc::new(std::sync::atomic::AtomicU64::new(0));
        let ctx = WorkerContext {
            store,
            rt,
            cfg,
            runner,
            shutdown: shutdown.clone(),
            wake: wake.clone(),
            metrics,
            once,
            jobs_done: jobs_done.clone(),
        };
        let mut threads = Vec::with_capacity(n);
        for i in 0..n {
            let ctx = ctx.clone();
            let me = format!("{owner}:w{i}");
            threads.push(std::thread::Builder::new().name(format!("worker-{i}")).spawn(move || worker_loop(ctx, me))?);
        }
        Ok(WorkerPool { jobs_done, threads, shutdown, wake })
    }

    /// Whether every worker thread has exited (with `once`: the queue was found empty).
    pub fn all_finished(&self) -> bool {
        self.threads.iter().all(|t| t.is_finished())
    }

    /// Jobs this pool ran to an end (succeeded or failed) so far.
    pub fn jobs_done(&self) -> u64 {
        self.jobs_done.load(Ordering::Relaxed)
    }

    /// The wake-up handle (the API notifies it on submissions).
    pub fn wake(&self) -> Arc<Wake> {
        self.wake.clone()
    }

    /// Asks every worker to checkpoint, release its job and exit, and waits for them.
    pub fn shutdown(self) {
        self.shutdown.store(true, Ordering::Relaxed);
        self.wake.notify();
        for t in self.threads {
            let _ = t.join();
        }
    }
}

fn worker_loop(ctx: WorkerContext, me: String) {
    let lease_ms = (ctx.cfg.lease_s * 1000.0) as i64;
    while !ctx.shutdown.load(Ordering::Relaxed) {
        match ctx.rt.block_on(ctx.store.claim(&me, lease_ms)) {
            Ok(Some(job)) => run_job(&ctx, &me, job),
            Ok(None) if ctx.once => break,
            Ok(None) => ctx.wake.wait(Duration::from_millis(500)),
            Err(e) => {
                tracing::error!(worker = %me, "claim failed: {e}");
                std::thread::sleep(Duration::from_secs(1));
            }
        }
    }
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "panic".into())
}

/// Records a success (fenced).
fn finish(ctx: &WorkerContext, me: &str, id: &str, out: &Outcome) {
    match ctx.rt.block_on(ctx.store.finish_success(id, me, out)) {
        Ok(true) => {
            ctx.jobs_done.fetch_add(1, Ordering::Relaxed);
            tracing::info!(steps = out.result.steps, seconds = out.result.wall_seconds, "succeeded")
        }
        Ok(false) => tracing::warn!("finish rejected: the job was cancelled or its lease lost"),
        Err(e) => tracing::error!("recording the result: {e}"),
    }
}

fn run_job(ctx: &WorkerContext, me: &str, job: Claimed) {
    let span = tracing::info_span!("job", id = %job.id, attempt = job.attempt);
    let _g = span.enter();
    let fail = |error: serde_json::Value| match ctx.rt.block_on(ctx.store.finish_failure(&job.id, me, &error)) {
        Ok(true) => {
            ctx.jobs_done.fetch_add(1, Ordering::Relaxed);
            tracing::warn!("failed: {error}")
        }
        Ok(false) => tracing::warn!("failure not recorded: the job is no longer ours"),
        Err(e) => tracing::error!("recording the failure: {e}"),
    };
    let params: Params = match serde_json::from_str(&job.params) {
        Ok(p) => p,
        Err(e) => return fail(json!({"error": "invalid_params", "message": e.to_string()})),
    };
    let checkpoint = match ctx.rt.block_on(ctx.store.load_checkpoint(&job.id)) {
        Ok(Some(bytes)) => match serde_json::from_slice::<Checkpoint>(&bytes) {
            Ok(cp) if cp.params == params && cp.core_version == vesicle_lbm::simulation::CORE_VERSION => Some(cp),
            _ => {
                tracing::warn!("discarding a checkpoint that does not fit this job or core");
                let _ = ctx.rt.block_on(ctx.store.drop_checkpoint(&job.id));
                None
            }
        },
        Ok(None) => None,
        Err(e) => {
            tracing::warn!("loading the checkpoint: {e}");
            None
        }
    };
    if let Some(cp) = &checkpoint {
        tracing::info!(step = cp.state.step, "resuming from checkpoint");
    }
    let cells = params.derive().map_or(0, |d| (d.lx * d.ly) as u64);
    let first_step = checkpoint.as_ref().map_or(0, |c| c.state.step);
    let mut obs = JobObserver {
        store: ctx.store.clone(),
        rt: ctx.rt.clone(),
        job: job.id.clone(),
        owner: me.to_string(),
        lease_ms: (ctx.cfg.lease_s * 1000.0) as i64,
        progress_every: Duration::from_secs_f64(ctx.cfg.progress_every_s),
        checkpoint_every: Duration::from_secs_f64(ctx.cfg.checkpoint_every_s),
        shutdown: ctx.shutdown.clone(),
        metrics: ctx.metrics.clone(),
        cells,
        last_step: first_step,
        last_beat: Instant::now(),
        last_checkpoint: Instant::now(),
        checkpointed_for_shutdown: false,
        stop: Stop::No,
    };
    let outcome = catch_unwind(AssertUnwindSafe(|| ctx.runner.run(params, checkpoint, &mut obs)));
    match outcome {
        Ok(Ok(out)) => {
            ctx.metrics.add_updates(out.result.steps.saturating_sub(obs.last_step) * cells);
            finish(ctx, me, &job.id, &out)
        }
        Ok(Err(CoreError::Cancelled { step })) => match obs.stop {
            Stop::Shutdown => match ctx.rt.block_on(ctx.store.release(&job.id, me)) {
                Ok(_) => tracing::info!(step, "released at shutdown (checkpointed)"),
                Err(e) => tracing::error!("release: {e}"),
            },
            _ => tracing::info!(step, "stopped: cancelled or lease lost"),
        },
        Ok(Err(CoreError::Unstable { reason, step, message })) => {
            fail(Store::unstable_error(reason.code(), step, &message));
        }
        Ok(Err(e)) => fail(json!({"error": "run_failed", "message": e.to_string()})),
        Err(p) => fail(json!({"error": "panic", "message": panic_message(p.as_ref())})),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dead_owners_on_this_host_are_recognised() {
        let me = format!("h:{}:aaaa", std::process::id());
        assert!(owner_is_dead(&format!("h:{}:bbbb:w0", std::process::id()), &me), "own pid, other nonce");
        assert!(!owner_is_dead(&format!("h:{}:aaaa:w0", std::process::id()), &me), "ourselves");
        assert!(!owner_is_dead("other:1:aaaa:w0", &me), "another host: wait for the lease");
        // pid 1 exists on Linux; a very large pid does not.
        assert!(!owner_is_dead("h:1:cccc:w0", &me));
        assert!(owner_is_dead("h:4000000:cccc:w0", &me));
    }
}
