//! Storage of sweeps, jobs, results, series, snapshots and checkpoints, in SQLite or PostgreSQL
//! (sqlx), chosen by the database URL (`sqlite://PATH` or `postgres://…`).
//!
//! Both backends share one schema (migrations/sqlite and migrations/postgres are twins) and,
//! with `$N` placeholders (which SQLite accepts too), the text of every query but the few in
//! [`Dialect`]. Each method's body is compiled once per backend by `on_backend!`.
//!
//! SQLite: WAL, a busy timeout and foreign keys on every connection; every write runs in
//! `BEGIN IMMEDIATE` (the write lock is taken up front, so concurrent writers wait on the busy
//! timeout instead of failing on a snapshot upgrade). PostgreSQL: READ COMMITTED; a claim takes
//! its row with `FOR UPDATE SKIP LOCKED`, so workers on many hosts never wait on each other,
//! and submissions are serialised by a transaction-scoped advisory lock (two sweeps sharing a
//! new point must not both insert it). On both, a claim is one `UPDATE … RETURNING`, and
//! finishing, checkpointing and heartbeats are fenced by the owner: they change nothing unless
//! the caller still owns the running job.
use crate::input::Accuracy;
use crate::queue::{Counts, JobState};
use crate::sweep::{Point, SweepSpec};
use crate::time::{now_ms, now_rfc3339};
use serde_json::{json, Value};
use sqlx::postgres::{PgPool, PgPoolOptions};
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteSynchronous};
use sqlx::{Row, SqlitePool};
use std::future::Future;
use std::str::FromStr;
use std::time::Duration;
use vesicle_lbm::Outcome;

/// The highest progress a running job reports; 1 is reserved for jobs that have ended.
const RUNNING_PROGRESS_MAX: f64 = 0.999;

/// Errors of the store.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// The database failed.
    #[error("database: {0}")]
    Db(#[from] sqlx::Error),
    /// Migrations failed.
    #[error("migrations: {0}")]
    Migrate(#[from] sqlx::migrate::MigrateError),
    /// A URL or path problem.
    #[error("{0}")]
    Config(String),
    /// Stored JSON did not parse.
    #[error("stored JSON: {0}")]
    Json(#[from] serde_json::Error),
}

/// Result of a submission.
#[derive(Debug, Clone, PartialEq)]
pub struct Submitted {
    /// New sweep id.
    pub id: String,
    /// Jobs of the sweep.
    pub jobs: usize,
    /// Points already succeeded or queued/running for another sweep.
    pub cached: usize,
}

/// A claimed job.
#[derive(Debug, Clone)]
pub struct Claimed {
    /// Job id.
    pub id: String,
    /// Canonical parameters (JSON).
    pub params: String,
    /// How many times it has been claimed, this one included.
    pub attempt: i64,
}

/// A sweep as stored.
#[derive(Debug, Clone)]
pub struct SweepRow {
    /// Id.
    pub id: String,
    /// Name.
    pub name: String,
    /// RFC 3339.
    pub created_at: String,
    /// Base parameters (JSON).
    pub base: Value,
    /// Axes (JSON).
    pub axes: Value,
    /// Accuracy preset.
    pub accuracy: Option<String>,
    /// Priority.
    pub priority: i64,
    /// Cancelled (until retried).
    pub cancelled: bool,
}

/// A job as stored.
#[derive(Debug, Clone)]
pub struct JobRow {
    /// Id.
    pub id: String,
    /// State.
    pub state: JobState,
    /// Canonical parameters.
    pub params: Value,
    /// Derived lattice values.
    pub derived: Value,
    /// Warnings.
    pub warnings: Value,
    /// Progress in [0, 1].
    pub progress: f64,
    /// Steps done (last report).
    pub step: i64,
    /// Strain reached (last report).
    pub strain: f64,
    /// Running mean of η (last report).
    pub eta_so_far: Option<f64>,
    /// Claims so far.
    pub attempt: i64,
    /// The worker running it, while it runs.
    pub owner: Option<String>,
    /// Error object of a failed job.
    pub error: Option<Value>,
    /// Step of the stored checkpoint, if any.
    pub checkpoint_step: Option<i64>,
    /// Lattice updates of the whole run.
    pub cost: f64,
    /// RFC 3339.
    pub created_at: String,
    /// RFC 3339.
    pub started_at: Option<String>,
    /// RFC 3339.
    pub finished_at: Option<String>,
}

/// The database.
#[derive(Debug, Clone)]
pub struct Store {
    pool: Pool,
}

#[derive(Debug, Clone)]
enum Pool {
    Sqlite(SqlitePool),
    Postgres(PgPool),
}

/// Runs `$body` with `$p` bound to the pool of whichever backend the store has; the body is
/// compiled once per backend, so the same query code serves both.
macro_rules! on_backend {
    ($self:ident, $p:ident => $body:expr) => {
        match &$self.pool {
            Pool::Sqlite($p) => $body,
            Pool::Postgres($p) => $body,
        }
    };
}

/// One write statement in its own write transaction; rows affected.
macro_rules! write_one {
    ($self:ident, $sql:expr $(, $arg:expr)* $(,)?) => {
        on_backend!($self, p => {
            let mut tx = p.begin_write().await?;
            let n = sqlx::query($sql)$(.bind($arg))*.execute(&mut *tx).await?.rows_affected();
            tx.commit().await?;
            n
        })
    };
}

/// What differs between the backends: how a write transaction begins, and the few statements
/// whose SQL cannot be shared.
trait Dialect {
    type Db: sqlx::Database;
    /// Begins a transaction that will write.
    fn begin_write(&self) -> impl Future<Output = Result<sqlx::Transaction<'static, Self::Db>, sqlx::Error>> + Send;
    /// Serialises submissions (SQLite: `BEGIN IMMEDIATE` already does).
    const SUBMIT_LOCK: Option<&'static str>;
    /// Claims the next queued job: $1 owner, $2 lease end (unix ms), $3 now (RFC 3339).
    const CLAIM: &'static str;
    /// Raises a job's priority to at least $1: $2 job.
    const RAISE_PRIORITY: &'static str;
    /// Queues a failed or cancelled job again, priority at least $1: $2 job.
    const REQUEUE: &'static str;
    /// Mean `mlups` of the latest 50 results.
    const MEASURED_MLUPS: &'static str;
    /// Sum of `cost` and of the results' `wall_seconds` over succeeded jobs.
    const DONE_WORK: &'static str;
    /// Whether $1 is running under owner $2, locking the row until the transaction ends (so no
    /// reaper or claim can slip between the check and the write that depends on it).
    const OWNED: &'static str;
}

impl Dialect for SqlitePool {
    type Db = sqlx::Sqlite;
    fn begin_write(
        &self,
    ) -> impl Future<Output = Result<sqlx::Transaction<'static, sqlx::Sqlite>, sqlx::Error>> + Send {
        self.begin_with("BEGIN IMMEDIATE")
    }
    const SUBMIT_LOCK: Option<&'static str> = None;
    const CLAIM: &'static str =
        "UPDATE jobs SET state = 'running', owner = $1, lease_until = $2, attempt = attempt + 1, \
         started_at = COALESCE(started_at, $3) \
         WHERE id = (SELECT id FROM jobs WHERE state = 'queued' ORDER BY priority DESC, created_at, id LIMIT 1) \
         RETURNING id, params, attempt";
    const RAISE_PRIORITY: &'static str = "UPDATE jobs SET priority = MAX(priority, $1) WHERE id = $2";
    const REQUEUE: &'static str = "UPDATE jobs SET state = 'queued', error = NULL, owner = NULL, lease_until = NULL, \
         finished_at = NULL, priority = MAX(priority, $1) WHERE id = $2";
    const MEASURED_MLUPS: &'static str =
        "SELECT AVG(m) FROM (SELECT json_extract(result, '$.mlups') AS m FROM results \
         WHERE json_extract(result, '$.mlups') > 0 ORDER BY created_at DESC LIMIT 50)";
    const DONE_WORK: &'static str =
        "SELECT COALESCE(SUM(j.cost), 0), COALESCE(SUM(json_extract(r.result, '$.wall_seconds')), 0) \
         FROM jobs j JOIN results r ON r.job_id = j.id";
    // BEGIN IMMEDIATE already holds the database's write lock.
    const OWNED: &'static str = "SELECT id FROM jobs WHERE id = $1 AND owner = $2 AND state = 'running'";
}

impl Dialect for PgPool {
    type Db = sqlx::Postgres;
    fn begin_write(
        &self,
    ) -> impl Future<Output = Result<sqlx::Transaction<'static, sqlx::Postgres>, sqlx::Error>> + Send {
        self.begin()
    }
    // Any constant key works; it only has to be the same in every process.
    const SUBMIT_LOCK: Option<&'static str> = Some("SELECT pg_advisory_xact_lock(7250001)");
    const CLAIM: &'static str =
        "UPDATE jobs SET state = 'running', owner = $1, lease_until = $2, attempt = attempt + 1, \
         started_at = COALESCE(started_at, $3) \
         WHERE id = (SELECT id FROM jobs WHERE state = 'queued' ORDER BY priority DESC, created_at, id LIMIT 1 \
                     FOR UPDATE SKIP LOCKED) \
         RETURNING id, params, attempt";
    const RAISE_PRIORITY: &'static str = "UPDATE jobs SET priority = GREATEST(priority, $1) WHERE id = $2";
    const REQUEUE: &'static str = "UPDATE jobs SET state = 'queued', error = NULL, owner = NULL, lease_until = NULL, \
         finished_at = NULL, priority = GREATEST(priority, $1) WHERE id = $2";
    const MEASURED_MLUPS: &'static str = "SELECT AVG(m) FROM (SELECT (result::jsonb ->> 'mlups')::double precision AS m \
         FROM results WHERE (result::jsonb ->> 'mlups')::double precision > 0 ORDER BY created_at DESC LIMIT 50) AS latest";
    const DONE_WORK: &'static str = "SELECT COALESCE(SUM(j.cost), 0), \
         COALESCE(SUM((r.result::jsonb ->> 'wall_seconds')::double precision), 0) \
         FROM jobs j JOIN results r ON r.job_id = j.id";
    const OWNED: &'static str = "SELECT id FROM jobs WHERE id = $1 AND owner = $2 AND state = 'running' FOR UPDATE";
}

/// Statement text of the backend of `_p` (lets a body compiled for both pick its dialect).
fn dialect<P: Dialect>(_p: &P) -> DialectSql {
    DialectSql {
        submit_lock: P::SUBMIT_LOCK,
        claim: P::CLAIM,
        raise_priority: P::RAISE_PRIORITY,
        requeue: P::REQUEUE,
        measured_mlups: P::MEASURED_MLUPS,
        done_work: P::DONE_WORK,
        owned: P::OWNED,
    }
}

struct DialectSql {
    submit_lock: Option<&'static str>,
    claim: &'static str,
    raise_priority: &'static str,
    requeue: &'static str,
    measured_mlups: &'static str,
    done_work: &'static str,
    owned: &'static str,
}

fn sqlite_path(url: &str) -> Result<&str, StoreError> {
    url.strip_prefix("sqlite://").or_else(|| url.strip_prefix("sqlite:")).ok_or_else(|| {
        StoreError::Config(format!(
            "unsupported database URL {:?} (expected sqlite://PATH or postgres://USER@HOST/DB)",
            crate::config::redact_url(url)
        ))
    })
}

/// Whether a database URL names PostgreSQL.
pub fn is_postgres_url(url: &str) -> bool {
    url.starts_with("postgres://") || url.starts_with("postgresql://")
}

impl Store {
    /// Opens and migrates: SQLite (creating the file and its folder) or PostgreSQL (the database
    /// must exist; migrations take an advisory lock, so many workers may start at once).
    pub async fn open(url: &str) -> Result<Store, StoreError> {
        if is_postgres_url(url) {
            let pool =
                PgPoolOptions::new().max_connections(8).acquire_timeout(Duration::from_secs(30)).connect(url).await?;
            sqlx::migrate!("./migrations/postgres").run(&pool).await?;
            return Ok(Store { pool: Pool::Postgres(pool) });
        }
        let path = sqlite_path(url)?;
        if let Some(dir) = std::path::Path::new(path).parent() {
            if !dir.as_os_str().is_empty() {
                std::fs::create_dir_all(dir)
                    .map_err(|e| StoreError::Config(format!("cannot create {}: {e}", dir.display())))?;
            }
        }
        let opts = SqliteConnectOptions::from_str(&format!("sqlite://{path}"))?
            .create_if_missing(true)
            .journal_mode(SqliteJournalMode::Wal)
            .synchronous(SqliteSynchronous::Normal)
            .busy_timeout(Duration::from_secs(10))
            .foreign_keys(true);
        let pool = SqlitePoolOptions::new().max_connections(8).connect_with(opts).await?;
        sqlx::migrate!("./migrations/sqlite").run(&pool).await?;
        Ok(Store { pool: Pool::Sqlite(pool) })
    }

    /// "sqlite" or "postgres".
    pub fn backend(&self) -> &'static str {
        match self.pool {
            Pool::Sqlite(_) => "sqlite",
            Pool::Postgres(_) => "postgres",
        }
    }

    /// Whether the database answers.
    pub async fn healthy(&self) -> bool {
        on_backend!(self, p => sqlx::query("SELECT 1").fetch_one(p).await.is_ok())
    }

    /// Stores a sweep and its jobs; existing jobs are shared (DESIGN.md §5).
    pub async fn submit(&self, spec: &SweepSpec, points: &[Point]) -> Result<Submitted, StoreError> {
        let id = uuid::Uuid::new_v4().to_string();
        let now = now_rfc3339();
        let axes: serde_json::Map<String, Value> =
            spec.axes.iter().map(|(k, v)| (k.clone(), Value::Array(v.clone()))).collect();
        let accuracy = spec.accuracy.map(|a| match a {
            Accuracy::Draft => "draft",
            Accuracy::Standard => "standard",
            Accuracy::Paper => "paper",
        });
        let base = Value::Object(spec.base.clone()).to_string();
        let axes = Value::Object(axes).to_string();
        let mut cached = 0;
        on_backend!(self, p => {
            let sql = dialect(p);
            let mut tx = p.begin_write().await?;
            if let Some(lock) = sql.submit_lock {
                sqlx::query(lock).execute(&mut *tx).await?;
            }
            sqlx::query(
                "INSERT INTO sweeps (id, name, created_at, base, axes, accuracy, priority) VALUES ($1, $2, $3, $4, $5, $6, $7)",
            )
            .bind(&id)
            .bind(&spec.name)
            .bind(&now)
            .bind(&base)
            .bind(&axes)
            .bind(accuracy)
            .bind(spec.priority)
            .execute(&mut *tx)
            .await?;
            for pt in points {
                let job = pt.job_id.to_string();
                let state: Option<String> = sqlx::query("SELECT state FROM jobs WHERE id = $1")
                    .bind(&job)
                    .fetch_optional(&mut *tx)
                    .await?
                    .map(|r| r.get(0));
                match state.as_deref().and_then(JobState::parse) {
                    None => {
                        sqlx::query(
                            "INSERT INTO jobs (id, identity, params, derived, warnings, priority, cost, created_at) \
                             VALUES ($1, $2, $3, $4, $5, $6, $7, $8)",
                        )
                        .bind(&job)
                        .bind(&pt.identity)
                        .bind(serde_json::to_string(&pt.params)?)
                        .bind(serde_json::to_string(&pt.derived)?)
                        .bind(serde_json::to_string(&pt.warnings)?)
                        .bind(spec.priority)
                        .bind(pt.cost)
                        .bind(&now)
                        .execute(&mut *tx)
                        .await?;
                    }
                    Some(JobState::Succeeded | JobState::Queued | JobState::Running) => {
                        cached += 1;
                        sqlx::query(sql.raise_priority).bind(spec.priority).bind(&job).execute(&mut *tx).await?;
                    }
                    Some(JobState::Failed | JobState::Cancelled) => {
                        // Failed and cancelled points are not cached: queue them again.
                        sqlx::query(sql.requeue).bind(spec.priority).bind(&job).execute(&mut *tx).await?;
                    }
                }
                sqlx::query(
                    "INSERT INTO sweep_jobs (sweep_id, job_id, point) VALUES ($1, $2, $3) ON CONFLICT DO NOTHING",
                )
                .bind(&id)
                .bind(&job)
                .bind(pt.index as i64)
                .execute(&mut *tx)
                .await?;
            }
            tx.commit().await?;
        });
        Ok(Submitted { id, jobs: points.len(), cached })
    }

    /// Claims the next queued job for `owner` under a lease of `lease_ms`.
    pub async fn claim(&self, owner: &str, lease_ms: i64) -> Result<Option<Claimed>, StoreError> {
        let now = now_ms();
        let row = on_backend!(self, p => {
            let mut tx = p.begin_write().await?;
            let row = sqlx::query(dialect(p).claim)
                .bind(owner)
                .bind(now + lease_ms)
                .bind(now_rfc3339())
                .fetch_optional(&mut *tx)
                .await?
                .map(|r| Claimed { id: r.get(0), params: r.get(1), attempt: r.get(2) });
            tx.commit().await?;
            row
        });
        Ok(row)
    }

    /// Renews the lease and records progress. False when the caller no longer owns the running
    /// job (cancelled, or the lease was lost): it must stop.
    ///
    /// A running job's progress is held below 1: the last sample can report the full fraction
    /// before the result is written, and a sweep at progress 1 must mean every job has ended
    /// (clients wait on it).
    #[allow(clippy::too_many_arguments)]
    pub async fn heartbeat(
        &self,
        id: &str,
        owner: &str,
        lease_ms: i64,
        progress: f64,
        step: u64,
        strain: f64,
        eta: Option<f64>,
    ) -> Result<bool, StoreError> {
        let n = write_one!(
            self,
            "UPDATE jobs SET lease_until = $1, progress = $2, step = $3, strain = $4, eta_so_far = $5 \
             WHERE id = $6 AND owner = $7 AND state = 'running'",
            now_ms() + lease_ms,
            progress.min(RUNNING_PROGRESS_MAX),
            step as i64,
            strain,
            eta,
            id,
            owner,
        );
        Ok(n == 1)
    }

    /// Stores a checkpoint (fenced by the owner). False if the caller lost the job.
    pub async fn save_checkpoint(&self, id: &str, owner: &str, step: u64, data: &[u8]) -> Result<bool, StoreError> {
        let now = now_rfc3339();
        let stored = on_backend!(self, p => {
            let mut tx = p.begin_write().await?;
            let owned = sqlx::query(dialect(p).owned)
                .bind(id)
                .bind(owner)
                .fetch_optional(&mut *tx)
                .await?
                .is_some();
            if owned {
                sqlx::query(
                    "INSERT INTO checkpoints (job_id, step, data, created_at) VALUES ($1, $2, $3, $4) \
                     ON CONFLICT (job_id) DO UPDATE SET step = excluded.step, data = excluded.data, created_at = excluded.created_at",
                )
                .bind(id)
                .bind(step as i64)
                .bind(data)
                .bind(&now)
                .execute(&mut *tx)
                .await?;
                // The job's reported step never lags its checkpoint: a checkpoint written after
                // the last heartbeat, then a crash, would otherwise show a resumed job behind
                // the step it resumed from until its first heartbeat.
                sqlx::query("UPDATE jobs SET step = $1 WHERE id = $2 AND step < $1")
                    .bind(step as i64)
                    .bind(id)
                    .execute(&mut *tx)
                    .await?;
                tx.commit().await?;
            }
            owned
        });
        Ok(stored)
    }

    /// The stored checkpoint of a job.
    pub async fn load_checkpoint(&self, id: &str) -> Result<Option<Vec<u8>>, StoreError> {
        Ok(on_backend!(self, p => sqlx::query("SELECT data FROM checkpoints WHERE job_id = $1")
            .bind(id)
            .fetch_optional(p)
            .await?
            .map(|r| r.get(0))))
    }

    /// Drops a job's checkpoint (it could not be resumed).
    pub async fn drop_checkpoint(&self, id: &str) -> Result<(), StoreError> {
        write_one!(self, "DELETE FROM checkpoints WHERE job_id = $1", id);
        Ok(())
    }

    /// Records a success: result, series and snapshots, deletes the checkpoint. Fenced: false
    /// (and nothing written) if the caller no longer owns the running job.
    pub async fn finish_success(&self, id: &str, owner: &str, out: &Outcome) -> Result<bool, StoreError> {
        let result = serde_json::to_string(&out.result)?;
        let series = serde_json::to_string(&out.series)?;
        let snaps: Vec<(f64, String)> = out
            .snapshots
            .iter()
            .map(|s| Ok((s.strain, serde_json::to_string(s)?)))
            .collect::<Result<_, serde_json::Error>>()?;
        let now = now_rfc3339();
        let done = on_backend!(self, p => {
            let mut tx = p.begin_write().await?;
            let n = sqlx::query(
                "UPDATE jobs SET state = 'succeeded', owner = NULL, lease_until = NULL, progress = 1, step = $1, strain = $2, \
                 finished_at = $3, error = NULL WHERE id = $4 AND owner = $5 AND state = 'running'",
            )
            .bind(out.result.steps as i64)
            .bind(out.result.strain_reached)
            .bind(&now)
            .bind(id)
            .bind(owner)
            .execute(&mut *tx)
            .await?
            .rows_affected();
            if n == 1 {
                sqlx::query("INSERT INTO results (job_id, result, created_at) VALUES ($1, $2, $3)")
                    .bind(id)
                    .bind(&result)
                    .bind(&now)
                    .execute(&mut *tx)
                    .await?;
                sqlx::query(
                    "INSERT INTO series (job_id, series) VALUES ($1, $2) \
                     ON CONFLICT (job_id) DO UPDATE SET series = excluded.series",
                )
                .bind(id)
                .bind(&series)
                .execute(&mut *tx)
                .await?;
                sqlx::query("DELETE FROM snapshots WHERE job_id = $1").bind(id).execute(&mut *tx).await?;
                for (i, (strain, s)) in snaps.iter().enumerate() {
                    sqlx::query("INSERT INTO snapshots (job_id, idx, strain, snapshot) VALUES ($1, $2, $3, $4)")
                        .bind(id)
                        .bind(i as i64)
                        .bind(strain)
                        .bind(s)
                        .execute(&mut *tx)
                        .await?;
                }
                sqlx::query("DELETE FROM checkpoints WHERE job_id = $1").bind(id).execute(&mut *tx).await?;
                tx.commit().await?;
            } else {
                tx.rollback().await?;
            }
            n == 1
        });
        Ok(done)
    }

    /// Records a failure with its error object. Fenced like `finish_success`.
    pub async fn finish_failure(&self, id: &str, owner: &str, error: &Value) -> Result<bool, StoreError> {
        let n = write_one!(
            self,
            "UPDATE jobs SET state = 'failed', owner = NULL, lease_until = NULL, error = $1, finished_at = $2 \
             WHERE id = $3 AND owner = $4 AND state = 'running'",
            error.to_string(),
            now_rfc3339(),
            id,
            owner,
        );
        Ok(n == 1)
    }

    /// Gives a running job back to the queue (worker shutdown). Fenced.
    pub async fn release(&self, id: &str, owner: &str) -> Result<bool, StoreError> {
        let n = write_one!(
            self,
            "UPDATE jobs SET state = 'queued', owner = NULL, lease_until = NULL \
             WHERE id = $1 AND owner = $2 AND state = 'running'",
            id,
            owner,
        );
        Ok(n == 1)
    }

    /// Re-queues running jobs whose lease expired, or whose owner `dead(owner)` says is gone.
    /// Returns how many.
    pub async fn reap(&self, dead: impl Fn(&str) -> bool) -> Result<u64, StoreError> {
        let now = now_ms();
        let n = on_backend!(self, p => {
            let mut tx = p.begin_write().await?;
            let running: Vec<(String, String, i64)> =
                sqlx::query("SELECT id, owner, lease_until FROM jobs WHERE state = 'running'")
                    .fetch_all(&mut *tx)
                    .await?
                    .into_iter()
                    .map(|r| (r.get(0), r.get(1), r.get(2)))
                    .collect();
            let mut n = 0;
            for (id, owner, lease) in running {
                if lease < now || dead(&owner) {
                    // Fenced on the owner: a worker that renewed its lease meanwhile keeps its job.
                    n += sqlx::query(
                        "UPDATE jobs SET state = 'queued', owner = NULL, lease_until = NULL \
                         WHERE id = $1 AND owner = $2 AND state = 'running' AND lease_until = $3",
                    )
                    .bind(&id)
                    .bind(&owner)
                    .bind(lease)
                    .execute(&mut *tx)
                    .await?
                    .rows_affected();
                }
            }
            tx.commit().await?;
            n
        });
        Ok(n)
    }

    /// Cancels a sweep: its queued and running jobs that no other uncancelled sweep needs.
    /// None if the sweep does not exist.
    pub async fn cancel_sweep(&self, sweep: &str) -> Result<Option<Counts>, StoreError> {
        let now = now_rfc3339();
        let found = on_backend!(self, p => {
            let mut tx = p.begin_write().await?;
            let n = sqlx::query("UPDATE sweeps SET cancelled = 1 WHERE id = $1")
                .bind(sweep)
                .execute(&mut *tx)
                .await?
                .rows_affected();
            if n == 1 {
                sqlx::query(
                    "UPDATE jobs SET state = 'cancelled', owner = NULL, lease_until = NULL, finished_at = $1 \
                     WHERE state IN ('queued', 'running') \
                     AND id IN (SELECT job_id FROM sweep_jobs WHERE sweep_id = $2) \
                     AND NOT EXISTS (SELECT 1 FROM sweep_jobs sj JOIN sweeps s ON s.id = sj.sweep_id \
                                     WHERE sj.job_id = jobs.id AND s.id <> $2 AND s.cancelled = 0)",
                )
                .bind(&now)
                .bind(sweep)
                .execute(&mut *tx)
                .await?;
            }
            tx.commit().await?;
            n == 1
        });
        if !found {
            return Ok(None);
        }
        Ok(Some(self.counts_and_progress(sweep).await?.0))
    }

    /// Retries a sweep: queues its failed and cancelled jobs again (checkpoints are kept, so a
    /// cancelled job resumes). None if the sweep does not exist.
    pub async fn retry_sweep(&self, sweep: &str) -> Result<Option<Counts>, StoreError> {
        let found = on_backend!(self, p => {
            let mut tx = p.begin_write().await?;
            let n = sqlx::query("UPDATE sweeps SET cancelled = 0 WHERE id = $1")
                .bind(sweep)
                .execute(&mut *tx)
                .await?
                .rows_affected();
            if n == 1 {
                sqlx::query(
                    "UPDATE jobs SET state = 'queued', error = NULL, finished_at = NULL \
                     WHERE state IN ('failed', 'cancelled') AND id IN (SELECT job_id FROM sweep_jobs WHERE sweep_id = $1)",
                )
                .bind(sweep)
                .execute(&mut *tx)
                .await?;
            }
            tx.commit().await?;
            n == 1
        });
        if !found {
            return Ok(None);
        }
        Ok(Some(self.counts_and_progress(sweep).await?.0))
    }

    /// A sweep.
    pub async fn sweep(&self, id: &str) -> Result<Option<SweepRow>, StoreError> {
        let row = on_backend!(self, p => sqlx::query(
                "SELECT id, name, created_at, base, axes, accuracy, priority, cancelled FROM sweeps WHERE id = $1",
            )
            .bind(id)
            .fetch_optional(p)
            .await?
            .map(|r| (r.get(0), r.get(1), r.get(2), r.get::<String, _>(3), r.get::<String, _>(4), r.get(5), r.get(6), r.get::<i64, _>(7))));
        row.map(|(id, name, created_at, base, axes, accuracy, priority, cancelled)| -> Result<SweepRow, StoreError> {
            Ok(SweepRow {
                id,
                name,
                created_at,
                base: serde_json::from_str(&base)?,
                axes: serde_json::from_str(&axes)?,
                accuracy,
                priority,
                cancelled: cancelled != 0,
            })
        })
        .transpose()
    }

    /// (state, count) rows into counts.
    fn tally(rows: Vec<(String, i64)>) -> Counts {
        let mut c = Counts::default();
        for (s, n) in rows {
            if let Some(s) = JobState::parse(&s) {
                c.add(s, n as u64);
            }
        }
        c
    }

    /// A sweep's counts by state and its progress in [0, 1] (finished jobs count 1, the others
    /// their progress), from one query so that the two agree: read
    /// apart, a job ending between them showed progress 1 next to a running count (CI).
    pub async fn counts_and_progress(&self, sweep: &str) -> Result<(Counts, f64), StoreError> {
        let rows: Vec<(String, i64, f64)> = on_backend!(self, p => sqlx::query(
                "SELECT j.state, COUNT(*), COALESCE(SUM(j.progress), 0) FROM sweep_jobs sj \
                 JOIN jobs j ON j.id = sj.job_id WHERE sj.sweep_id = $1 GROUP BY j.state",
            )
            .bind(sweep)
            .fetch_all(p)
            .await?
            .into_iter()
            .map(|r| (r.get(0), r.get(1), r.get(2)))
            .collect());
        let n: i64 = rows.iter().map(|r| r.1).sum();
        let done: f64 = rows
            .iter()
            .map(|(state, count, sum)| match JobState::parse(state) {
                Some(s) if s.is_terminal() => *count as f64,
                _ => *sum,
            })
            .sum();
        let progress = if n == 0 { 1.0 } else { done / n as f64 };
        Ok((Self::tally(rows.into_iter().map(|(s, c, _)| (s, c)).collect()), progress))
    }

    /// The first column (text) of every row of `sql`, bound to `id`.
    async fn strings(&self, sql: &'static str, id: &str) -> Result<Vec<String>, StoreError> {
        Ok(
            on_backend!(self, p => sqlx::query(sql).bind(id).fetch_all(p).await?.into_iter().map(|r| r.get(0)).collect()),
        )
    }

    /// The first column of the row of `sql` bound to `id`, parsed as JSON.
    async fn json_by_id(&self, sql: &'static str, id: &str) -> Result<Option<Value>, StoreError> {
        let text: Option<String> =
            on_backend!(self, p => sqlx::query(sql).bind(id).fetch_optional(p).await?.map(|r| r.get(0)));
        text.map(|t| serde_json::from_str(&t).map_err(StoreError::from)).transpose()
    }

    /// Job ids of a sweep, in point order.
    pub async fn sweep_jobs(&self, sweep: &str) -> Result<Vec<String>, StoreError> {
        self.strings("SELECT job_id FROM sweep_jobs WHERE sweep_id = $1 ORDER BY point", sweep).await
    }

    /// A job.
    pub async fn job(&self, id: &str) -> Result<Option<JobRow>, StoreError> {
        type Raw = (String, String, String, String, String, f64, i64, f64, Option<f64>, i64, Option<String>);
        type Tail = (Option<i64>, f64, String, Option<String>, Option<String>, Option<String>);
        let row: Option<(Raw, Tail)> = on_backend!(self, p => sqlx::query(
            "SELECT j.id, j.state, j.params, j.derived, j.warnings, j.progress, j.step, j.strain, j.eta_so_far, \
             j.attempt, j.error, c.step, j.cost, j.created_at, j.started_at, j.finished_at, j.owner \
             FROM jobs j LEFT JOIN checkpoints c ON c.job_id = j.id WHERE j.id = $1",
        )
        .bind(id)
        .fetch_optional(p)
        .await?
        .map(|r| {
            (
                (r.get(0), r.get(1), r.get(2), r.get(3), r.get(4), r.get(5), r.get(6), r.get(7), r.get(8), r.get(9), r.get(10)),
                (r.get(11), r.get(12), r.get(13), r.get(14), r.get(15), r.get(16)),
            )
        }));
        row.map(|(raw, tail)| -> Result<JobRow, StoreError> {
            let (id, state, params, derived, warnings, progress, step, strain, eta_so_far, attempt, error) = raw;
            let (checkpoint_step, cost, created_at, started_at, finished_at, owner) = tail;
            Ok(JobRow {
                id,
                state: JobState::parse(&state).unwrap_or(JobState::Queued),
                params: serde_json::from_str(&params)?,
                derived: serde_json::from_str(&derived)?,
                warnings: serde_json::from_str(&warnings)?,
                progress,
                step,
                strain,
                eta_so_far,
                attempt,
                owner,
                error: error.map(|e| serde_json::from_str(&e)).transpose()?,
                checkpoint_step,
                cost,
                created_at,
                started_at,
                finished_at,
            })
        })
        .transpose()
    }

    /// Sweeps containing a job.
    pub async fn job_sweeps(&self, id: &str) -> Result<Vec<String>, StoreError> {
        self.strings("SELECT sweep_id FROM sweep_jobs WHERE job_id = $1 ORDER BY sweep_id", id).await
    }

    /// A job's result (RunResult JSON).
    pub async fn result(&self, id: &str) -> Result<Option<Value>, StoreError> {
        self.json_by_id("SELECT result FROM results WHERE job_id = $1", id).await
    }

    /// How many results a job has (exactly one once succeeded).
    pub async fn result_count(&self, id: &str) -> Result<i64, StoreError> {
        Ok(on_backend!(self, p => sqlx::query("SELECT COUNT(*) FROM results WHERE job_id = $1")
            .bind(id)
            .fetch_one(p)
            .await?
            .get(0)))
    }

    /// A page of sweeps, newest first, and the total count.
    pub async fn list_sweeps(&self, limit: i64, offset: i64) -> Result<(Vec<SweepRow>, u64), StoreError> {
        let (total, ids): (i64, Vec<String>) = on_backend!(self, p => {
            let total: i64 = sqlx::query("SELECT COUNT(*) FROM sweeps").fetch_one(p).await?.get(0);
            let ids = sqlx::query("SELECT id FROM sweeps ORDER BY created_at DESC, id LIMIT $1 OFFSET $2")
                .bind(limit)
                .bind(offset)
                .fetch_all(p)
                .await?
                .into_iter()
                .map(|r| r.get(0))
                .collect();
            (total, ids)
        });
        let mut rows = Vec::with_capacity(ids.len());
        for id in ids {
            if let Some(r) = self.sweep(&id).await? {
                rows.push(r);
            }
        }
        Ok((rows, total as u64))
    }

    /// Deletes a sweep and the jobs no other sweep uses (with their results, series, snapshots
    /// and checkpoints; a running one's worker notices at its next heartbeat). None if unknown.
    pub async fn delete_sweep(&self, id: &str) -> Result<Option<u64>, StoreError> {
        let deleted = on_backend!(self, p => {
            let mut tx = p.begin_write().await?;
            let orphans: Vec<String> = sqlx::query(
                "SELECT job_id FROM sweep_jobs WHERE sweep_id = $1 \
                 AND job_id NOT IN (SELECT job_id FROM sweep_jobs WHERE sweep_id <> $1)",
            )
            .bind(id)
            .fetch_all(&mut *tx)
            .await?
            .into_iter()
            .map(|r| r.get(0))
            .collect();
            let n = sqlx::query("DELETE FROM sweeps WHERE id = $1").bind(id).execute(&mut *tx).await?.rows_affected();
            if n == 1 {
                for j in &orphans {
                    sqlx::query("DELETE FROM jobs WHERE id = $1").bind(j).execute(&mut *tx).await?;
                }
            }
            tx.commit().await?;
            (n == 1).then_some(orphans.len() as u64)
        });
        Ok(deleted)
    }

    /// (point index, job id, state, result) of every job of a sweep, in point order.
    pub async fn sweep_points(&self, id: &str) -> Result<Vec<(usize, String, String, Option<Value>)>, StoreError> {
        let rows: Vec<(i64, String, String, Option<String>)> = on_backend!(self, p => sqlx::query(
                "SELECT sj.point, j.id, j.state, r.result FROM sweep_jobs sj JOIN jobs j ON j.id = sj.job_id \
                 LEFT JOIN results r ON r.job_id = j.id WHERE sj.sweep_id = $1 ORDER BY sj.point",
            )
            .bind(id)
            .fetch_all(p)
            .await?
            .into_iter()
            .map(|r| (r.get(0), r.get(1), r.get(2), r.get(3)))
            .collect());
        rows.into_iter()
            .map(|(point, job, state, result)| {
                Ok((point as usize, job, state, result.map(|t| serde_json::from_str(&t)).transpose()?))
            })
            .collect()
    }

    /// States of the given jobs that exist.
    pub async fn states(&self, ids: &[String]) -> Result<Vec<JobState>, StoreError> {
        let mut out = Vec::new();
        for id in ids {
            let state: Option<String> = on_backend!(self, p => sqlx::query("SELECT state FROM jobs WHERE id = $1")
                .bind(id)
                .fetch_optional(p)
                .await?
                .map(|r| r.get(0)));
            if let Some(s) = state.as_deref().and_then(JobState::parse) {
                out.push(s);
            }
        }
        Ok(out)
    }

    /// A job's time series (Series JSON).
    pub async fn series(&self, id: &str) -> Result<Option<Value>, StoreError> {
        self.json_by_id("SELECT series FROM series WHERE job_id = $1", id).await
    }

    /// (index, strain) of a job's snapshots.
    pub async fn snapshot_index(&self, id: &str) -> Result<Vec<(i64, f64)>, StoreError> {
        Ok(on_backend!(self, p => sqlx::query("SELECT idx, strain FROM snapshots WHERE job_id = $1 ORDER BY idx")
            .bind(id)
            .fetch_all(p)
            .await?
            .into_iter()
            .map(|r| (r.get(0), r.get(1)))
            .collect()))
    }

    /// One snapshot (Snapshot JSON).
    pub async fn snapshot(&self, id: &str, idx: i64) -> Result<Option<Value>, StoreError> {
        let text: Option<String> = on_backend!(self, p => sqlx::query(
                "SELECT snapshot FROM snapshots WHERE job_id = $1 AND idx = $2",
            )
            .bind(id)
            .bind(idx)
            .fetch_optional(p)
            .await?
            .map(|r| r.get(0)));
        text.map(|t| serde_json::from_str(&t).map_err(StoreError::from)).transpose()
    }

    /// Mean MLUPS of the latest 50 results (None before any), for cost estimates.
    pub async fn measured_mlups(&self) -> Result<Option<f64>, StoreError> {
        Ok(on_backend!(self, p => sqlx::query(dialect(p).measured_mlups).fetch_one(p).await?.get::<Option<f64>, _>(0)))
    }

    /// Jobs by state over the whole database.
    pub async fn global_counts(&self) -> Result<Counts, StoreError> {
        let rows = on_backend!(self, p => sqlx::query("SELECT state, COUNT(*) FROM jobs GROUP BY state")
            .fetch_all(p)
            .await?
            .into_iter()
            .map(|r| (r.get(0), r.get(1)))
            .collect());
        Ok(Self::tally(rows))
    }

    /// Lattice updates of all succeeded jobs and their wall seconds (for a throughput gauge).
    pub async fn done_work(&self) -> Result<(f64, f64), StoreError> {
        Ok(on_backend!(self, p => {
            let r = sqlx::query(dialect(p).done_work).fetch_one(p).await?;
            (r.get(0), r.get(1))
        }))
    }

    /// The error object for an unstable run.
    pub fn unstable_error(reason: &str, step: u64, message: &str) -> Value {
        json!({"error": "unstable", "reason": reason, "step": step, "message": message})
    }
}
