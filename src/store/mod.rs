//! Storage of sweeps, jobs, results, series, snapshots and checkpoints in SQLite (sqlx).
//!
//! Connection options set on every connection: WAL, a busy timeout, foreign keys. Every write
//! runs in `BEGIN IMMEDIATE` (the write lock is taken up front, so concurrent writers wait on
//! the busy timeout instead of failing on a snapshot upgrade). A claim is one
//! `UPDATE … RETURNING`. Finishing, checkpointing and heartbeats are fenced by the owner:
//! they change nothing unless the caller still owns the running job.
use crate::input::Accuracy;
use crate::queue::{Counts, JobState};
use crate::sweep::{Point, SweepSpec};
use crate::time::{now_ms, now_rfc3339};
use serde_json::{json, Value};
use sqlx::sqlite::{Sqlite, SqliteArguments};
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteSynchronous};
use sqlx::{Row, SqlitePool};
use std::str::FromStr;
use std::time::Duration;
use vesicle_lbm::Outcome;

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
    pool: SqlitePool,
}

fn sqlite_path(url: &str) -> Result<&str, StoreError> {
    url.strip_prefix("sqlite://")
        .or_else(|| url.strip_prefix("sqlite:"))
        .ok_or_else(|| StoreError::Config(format!("unsupported database URL {url:?} (expected sqlite://PATH)")))
}

impl Store {
    /// Opens (creating the file and its folder) and migrates.
    pub async fn open(url: &str) -> Result<Store, StoreError> {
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
        sqlx::migrate!("./migrations").run(&pool).await?;
        Ok(Store { pool })
    }

    /// Whether the database answers.
    pub async fn healthy(&self) -> bool {
        sqlx::query("SELECT 1").fetch_one(&self.pool).await.is_ok()
    }

    /// Runs one write statement in its own `BEGIN IMMEDIATE` transaction; rows affected.
    async fn write_one(&self, q: sqlx::query::Query<'_, Sqlite, SqliteArguments>) -> Result<u64, StoreError> {
        let mut tx = self.pool.begin_with("BEGIN IMMEDIATE").await?;
        let n = q.execute(&mut *tx).await?.rows_affected();
        tx.commit().await?;
        Ok(n)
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
        let mut tx = self.pool.begin_with("BEGIN IMMEDIATE").await?;
        sqlx::query(
            "INSERT INTO sweeps (id, name, created_at, base, axes, accuracy, priority) VALUES (?, ?, ?, ?, ?, ?, ?)",
        )
        .bind(&id)
        .bind(&spec.name)
        .bind(&now)
        .bind(Value::Object(spec.base.clone()).to_string())
        .bind(Value::Object(axes).to_string())
        .bind(accuracy)
        .bind(spec.priority)
        .execute(&mut *tx)
        .await?;
        let mut cached = 0;
        for p in points {
            let job = p.job_id.to_string();
            let state: Option<String> = sqlx::query("SELECT state FROM jobs WHERE id = ?")
                .bind(&job)
                .fetch_optional(&mut *tx)
                .await?
                .map(|r| r.get(0));
            match state.as_deref().and_then(JobState::parse) {
                None => {
                    sqlx::query(
                        "INSERT INTO jobs (id, identity, params, derived, warnings, priority, cost, created_at) VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                    )
                    .bind(&job)
                    .bind(&p.identity)
                    .bind(serde_json::to_string(&p.params)?)
                    .bind(serde_json::to_string(&p.derived)?)
                    .bind(serde_json::to_string(&p.warnings)?)
                    .bind(spec.priority)
                    .bind(p.cost)
                    .bind(&now)
                    .execute(&mut *tx)
                    .await?;
                }
                Some(JobState::Succeeded | JobState::Queued | JobState::Running) => {
                    cached += 1;
                    sqlx::query("UPDATE jobs SET priority = MAX(priority, ?) WHERE id = ?")
                        .bind(spec.priority)
                        .bind(&job)
                        .execute(&mut *tx)
                        .await?;
                }
                Some(JobState::Failed | JobState::Cancelled) => {
                    // Failed and cancelled points are not cached: queue them again.
                    sqlx::query(
                        "UPDATE jobs SET state = 'queued', error = NULL, owner = NULL, lease_until = NULL, finished_at = NULL, priority = MAX(priority, ?) WHERE id = ?",
                    )
                    .bind(spec.priority)
                    .bind(&job)
                    .execute(&mut *tx)
                    .await?;
                }
            }
            sqlx::query("INSERT OR IGNORE INTO sweep_jobs (sweep_id, job_id, point) VALUES (?, ?, ?)")
                .bind(&id)
                .bind(&job)
                .bind(p.index as i64)
                .execute(&mut *tx)
                .await?;
        }
        tx.commit().await?;
        Ok(Submitted { id, jobs: points.len(), cached })
    }

    /// Claims the next queued job for `owner` under a lease of `lease_ms`.
    pub async fn claim(&self, owner: &str, lease_ms: i64) -> Result<Option<Claimed>, StoreError> {
        let now = now_ms();
        let mut tx = self.pool.begin_with("BEGIN IMMEDIATE").await?;
        let row = sqlx::query(
            "UPDATE jobs SET state = 'running', owner = ?1, lease_until = ?2, attempt = attempt + 1, \
             started_at = COALESCE(started_at, ?3) \
             WHERE id = (SELECT id FROM jobs WHERE state = 'queued' ORDER BY priority DESC, created_at, id LIMIT 1) \
             RETURNING id, params, attempt",
        )
        .bind(owner)
        .bind(now + lease_ms)
        .bind(now_rfc3339())
        .fetch_optional(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok(row.map(|r| Claimed { id: r.get(0), params: r.get(1), attempt: r.get(2) }))
    }

    /// Renews the lease and records progress. False when the caller no longer owns the running
    /// job (cancelled, or the lease was lost): it must stop.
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
        let q = sqlx::query(
            "UPDATE jobs SET lease_until = ?, progress = ?, step = ?, strain = ?, eta_so_far = ? \
             WHERE id = ? AND owner = ? AND state = 'running'",
        )
        .bind(now_ms() + lease_ms)
        .bind(progress)
        .bind(step as i64)
        .bind(strain)
        .bind(eta)
        .bind(id)
        .bind(owner);
        Ok(self.write_one(q).await? == 1)
    }

    /// Stores a checkpoint (fenced by the owner). False if the caller lost the job.
    pub async fn save_checkpoint(&self, id: &str, owner: &str, step: u64, data: &[u8]) -> Result<bool, StoreError> {
        let mut tx = self.pool.begin_with("BEGIN IMMEDIATE").await?;
        let owned: Option<i64> = sqlx::query("SELECT 1 FROM jobs WHERE id = ? AND owner = ? AND state = 'running'")
            .bind(id)
            .bind(owner)
            .fetch_optional(&mut *tx)
            .await?
            .map(|r| r.get(0));
        if owned.is_none() {
            return Ok(false);
        }
        sqlx::query(
            "INSERT INTO checkpoints (job_id, step, data, created_at) VALUES (?, ?, ?, ?) \
             ON CONFLICT (job_id) DO UPDATE SET step = excluded.step, data = excluded.data, created_at = excluded.created_at",
        )
        .bind(id)
        .bind(step as i64)
        .bind(data)
        .bind(now_rfc3339())
        .execute(&mut *tx)
        .await?;
        tx.commit().await?;
        Ok(true)
    }

    /// The stored checkpoint of a job.
    pub async fn load_checkpoint(&self, id: &str) -> Result<Option<Vec<u8>>, StoreError> {
        Ok(sqlx::query("SELECT data FROM checkpoints WHERE job_id = ?")
            .bind(id)
            .fetch_optional(&self.pool)
            .await?
            .map(|r| r.get(0)))
    }

    /// Drops a job's checkpoint (it could not be resumed).
    pub async fn drop_checkpoint(&self, id: &str) -> Result<(), StoreError> {
        self.write_one(sqlx::query("DELETE FROM checkpoints WHERE job_id = ?").bind(id)).await?;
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
        let mut tx = self.pool.begin_with("BEGIN IMMEDIATE").await?;
        let n = sqlx::query(
            "UPDATE jobs SET state = 'succeeded', owner = NULL, lease_until = NULL, progress = 1, step = ?, strain = ?, \
             finished_at = ?, error = NULL WHERE id = ? AND owner = ? AND state = 'running'",
        )
        .bind(out.result.steps as i64)
        .bind(out.result.strain_reached)
        .bind(now_rfc3339())
        .bind(id)
        .bind(owner)
        .execute(&mut *tx)
        .await?
        .rows_affected();
        if n != 1 {
            tx.rollback().await?;
            return Ok(false);
        }
        sqlx::query("INSERT INTO results (job_id, result, created_at) VALUES (?, ?, ?)")
            .bind(id)
            .bind(result)
            .bind(now_rfc3339())
            .execute(&mut *tx)
            .await?;
        sqlx::query("INSERT OR REPLACE INTO series (job_id, series) VALUES (?, ?)")
            .bind(id)
            .bind(series)
            .execute(&mut *tx)
            .await?;
        sqlx::query("DELETE FROM snapshots WHERE job_id = ?").bind(id).execute(&mut *tx).await?;
        for (i, (strain, s)) in snaps.iter().enumerate() {
            sqlx::query("INSERT INTO snapshots (job_id, idx, strain, snapshot) VALUES (?, ?, ?, ?)")
                .bind(id)
                .bind(i as i64)
                .bind(strain)
                .bind(s)
                .execute(&mut *tx)
                .await?;
        }
        sqlx::query("DELETE FROM checkpoints WHERE job_id = ?").bind(id).execute(&mut *tx).await?;
        tx.commit().await?;
        Ok(true)
    }

    /// Records a failure with its error object. Fenced like `finish_success`.
    pub async fn finish_failure(&self, id: &str, owner: &str, error: &Value) -> Result<bool, StoreError> {
        let q = sqlx::query(
            "UPDATE jobs SET state = 'failed', owner = NULL, lease_until = NULL, error = ?, finished_at = ? \
             WHERE id = ? AND owner = ? AND state = 'running'",
        )
        .bind(error.to_string())
        .bind(now_rfc3339())
        .bind(id)
        .bind(owner);
        Ok(self.write_one(q).await? == 1)
    }

    /// Gives a running job back to the queue (worker shutdown). Fenced.
    pub async fn release(&self, id: &str, owner: &str) -> Result<bool, StoreError> {
        let q = sqlx::query(
            "UPDATE jobs SET state = 'queued', owner = NULL, lease_until = NULL WHERE id = ? AND owner = ? AND state = 'running'",
        )
        .bind(id)
        .bind(owner);
        Ok(self.write_one(q).await? == 1)
    }

    /// Re-queues running jobs whose lease expired, or whose owner `dead(owner)` says is gone.
    /// Returns how many.
    pub async fn reap(&self, dead: impl Fn(&str) -> bool) -> Result<u64, StoreError> {
        let now = now_ms();
        let mut tx = self.pool.begin_with("BEGIN IMMEDIATE").await?;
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
                n += sqlx::query(
                    "UPDATE jobs SET state = 'queued', owner = NULL, lease_until = NULL WHERE id = ? AND owner = ? AND state = 'running'",
                )
                .bind(&id)
                .bind(&owner)
                .execute(&mut *tx)
                .await?
                .rows_affected();
            }
        }
        tx.commit().await?;
        Ok(n)
    }

    /// Cancels a sweep: its queued and running jobs that no other uncancelled sweep needs.
    /// None if the sweep does not exist.
    pub async fn cancel_sweep(&self, sweep: &str) -> Result<Option<Counts>, StoreError> {
        let mut tx = self.pool.begin_with("BEGIN IMMEDIATE").await?;
        let n = sqlx::query("UPDATE sweeps SET cancelled = 1 WHERE id = ?")
            .bind(sweep)
            .execute(&mut *tx)
            .await?
            .rows_affected();
        if n == 0 {
            return Ok(None);
        }
        sqlx::query(
            "UPDATE jobs SET state = 'cancelled', owner = NULL, lease_until = NULL, finished_at = ?1 \
             WHERE state IN ('queued', 'running') \
             AND id IN (SELECT job_id FROM sweep_jobs WHERE sweep_id = ?2) \
             AND NOT EXISTS (SELECT 1 FROM sweep_jobs sj JOIN sweeps s ON s.id = sj.sweep_id \
                             WHERE sj.job_id = jobs.id AND s.id <> ?2 AND s.cancelled = 0)",
        )
        .bind(now_rfc3339())
        .bind(sweep)
        .execute(&mut *tx)
        .await?;
        tx.commit().await?;
        self.counts(sweep).await.map(Some)
    }

    /// Retries a sweep: queues its failed and cancelled jobs again (checkpoints are kept, so a
    /// cancelled job resumes). None if the sweep does not exist.
    pub async fn retry_sweep(&self, sweep: &str) -> Result<Option<Counts>, StoreError> {
        let mut tx = self.pool.begin_with("BEGIN IMMEDIATE").await?;
        let n = sqlx::query("UPDATE sweeps SET cancelled = 0 WHERE id = ?")
            .bind(sweep)
            .execute(&mut *tx)
            .await?
            .rows_affected();
        if n == 0 {
            return Ok(None);
        }
        sqlx::query(
            "UPDATE jobs SET state = 'queued', error = NULL, finished_at = NULL \
             WHERE state IN ('failed', 'cancelled') AND id IN (SELECT job_id FROM sweep_jobs WHERE sweep_id = ?)",
        )
        .bind(sweep)
        .execute(&mut *tx)
        .await?;
        tx.commit().await?;
        self.counts(sweep).await.map(Some)
    }

    /// A sweep.
    pub async fn sweep(&self, id: &str) -> Result<Option<SweepRow>, StoreError> {
        let row = sqlx::query(
            "SELECT id, name, created_at, base, axes, accuracy, priority, cancelled FROM sweeps WHERE id = ?",
        )
        .bind(id)
        .fetch_optional(&self.pool)
        .await?;
        row.map(|r| -> Result<SweepRow, StoreError> {
            Ok(SweepRow {
                id: r.get(0),
                name: r.get(1),
                created_at: r.get(2),
                base: serde_json::from_str(&r.get::<String, _>(3))?,
                axes: serde_json::from_str(&r.get::<String, _>(4))?,
                accuracy: r.get(5),
                priority: r.get(6),
                cancelled: r.get::<i64, _>(7) != 0,
            })
        })
        .transpose()
    }

    /// Counts of a sweep's jobs by state.
    pub async fn counts(&self, sweep: &str) -> Result<Counts, StoreError> {
        let rows = sqlx::query(
            "SELECT j.state, COUNT(*) FROM sweep_jobs sj JOIN jobs j ON j.id = sj.job_id WHERE sj.sweep_id = ? GROUP BY j.state",
        )
        .bind(sweep)
        .fetch_all(&self.pool)
        .await?;
        let mut c = Counts::default();
        for r in rows {
            if let Some(s) = JobState::parse(&r.get::<String, _>(0)) {
                c.add(s, r.get::<i64, _>(1) as u64);
            }
        }
        Ok(c)
    }

    /// Progress of a sweep in [0, 1]: finished jobs count 1, the others their progress.
    pub async fn progress(&self, sweep: &str) -> Result<f64, StoreError> {
        let r = sqlx::query(
            "SELECT COUNT(*), COALESCE(SUM(CASE WHEN j.state IN ('succeeded', 'failed', 'cancelled') THEN 1.0 ELSE j.progress END), 0) \
             FROM sweep_jobs sj JOIN jobs j ON j.id = sj.job_id WHERE sj.sweep_id = ?",
        )
        .bind(sweep)
        .fetch_one(&self.pool)
        .await?;
        let (n, s): (i64, f64) = (r.get(0), r.get(1));
        Ok(if n == 0 { 1.0 } else { s / n as f64 })
    }

    /// The first column (text) of every row of `sql`, bound to `id`.
    async fn strings(&self, sql: &'static str, id: &str) -> Result<Vec<String>, StoreError> {
        Ok(sqlx::query(sql).bind(id).fetch_all(&self.pool).await?.into_iter().map(|r| r.get(0)).collect())
    }

    /// The first column of the row of `sql` bound to `id`, parsed as JSON.
    async fn json_by_id(&self, sql: &'static str, id: &str) -> Result<Option<Value>, StoreError> {
        let r = sqlx::query(sql).bind(id).fetch_optional(&self.pool).await?;
        r.map(|r| serde_json::from_str(&r.get::<String, _>(0)).map_err(StoreError::from)).transpose()
    }

    /// Job ids of a sweep, in point order.
    pub async fn sweep_jobs(&self, sweep: &str) -> Result<Vec<String>, StoreError> {
        self.strings("SELECT job_id FROM sweep_jobs WHERE sweep_id = ? ORDER BY point", sweep).await
    }

    /// A job.
    pub async fn job(&self, id: &str) -> Result<Option<JobRow>, StoreError> {
        let row = sqlx::query(
            "SELECT j.id, j.state, j.params, j.derived, j.warnings, j.progress, j.step, j.strain, j.eta_so_far, j.attempt, j.error, \
             c.step, j.cost, j.created_at, j.started_at, j.finished_at \
             FROM jobs j LEFT JOIN checkpoints c ON c.job_id = j.id WHERE j.id = ?",
        )
        .bind(id)
        .fetch_optional(&self.pool)
        .await?;
        row.map(|r| -> Result<JobRow, StoreError> {
            Ok(JobRow {
                id: r.get(0),
                state: JobState::parse(&r.get::<String, _>(1)).unwrap_or(JobState::Queued),
                params: serde_json::from_str(&r.get::<String, _>(2))?,
                derived: serde_json::from_str(&r.get::<String, _>(3))?,
                warnings: serde_json::from_str(&r.get::<String, _>(4))?,
                progress: r.get(5),
                step: r.get(6),
                strain: r.get(7),
                eta_so_far: r.get(8),
                attempt: r.get(9),
                error: r.get::<Option<String>, _>(10).map(|e| serde_json::from_str(&e)).transpose()?,
                checkpoint_step: r.get(11),
                cost: r.get(12),
                created_at: r.get(13),
                started_at: r.get(14),
                finished_at: r.get(15),
            })
        })
        .transpose()
    }

    /// Sweeps containing a job.
    pub async fn job_sweeps(&self, id: &str) -> Result<Vec<String>, StoreError> {
        self.strings("SELECT sweep_id FROM sweep_jobs WHERE job_id = ? ORDER BY sweep_id", id).await
    }

    /// A job's result (RunResult JSON).
    pub async fn result(&self, id: &str) -> Result<Option<Value>, StoreError> {
        self.json_by_id("SELECT result FROM results WHERE job_id = ?", id).await
    }

    /// How many results a job has (exactly one once succeeded).
    pub async fn result_count(&self, id: &str) -> Result<i64, StoreError> {
        Ok(sqlx::query("SELECT COUNT(*) FROM results WHERE job_id = ?").bind(id).fetch_one(&self.pool).await?.get(0))
    }

    /// A page of sweeps, newest first, and the total count.
    pub async fn list_sweeps(&self, limit: i64, offset: i64) -> Result<(Vec<SweepRow>, u64), StoreError> {
        let total: i64 = sqlx::query("SELECT COUNT(*) FROM sweeps").fetch_one(&self.pool).await?.get(0);
        let ids: Vec<String> = sqlx::query("SELECT id FROM sweeps ORDER BY created_at DESC, id LIMIT ? OFFSET ?")
            .bind(limit)
            .bind(offset)
            .fetch_all(&self.pool)
            .await?
            .into_iter()
            .map(|r| r.get(0))
            .collect();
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
        let mut tx = self.pool.begin_with("BEGIN IMMEDIATE").await?;
        let orphans: Vec<String> = sqlx::query(
            "SELECT job_id FROM sweep_jobs WHERE sweep_id = ?1 \
             AND job_id NOT IN (SELECT job_id FROM sweep_jobs WHERE sweep_id <> ?1)",
        )
        .bind(id)
        .fetch_all(&mut *tx)
        .await?
        .into_iter()
        .map(|r| r.get(0))
        .collect();
        let n = sqlx::query("DELETE FROM sweeps WHERE id = ?").bind(id).execute(&mut *tx).await?.rows_affected();
        if n == 0 {
            return Ok(None);
        }
        for j in &orphans {
            sqlx::query("DELETE FROM jobs WHERE id = ?").bind(j).execute(&mut *tx).await?;
        }
        tx.commit().await?;
        Ok(Some(orphans.len() as u64))
    }

    /// (point index, job id, state, result) of every job of a sweep, in point order.
    pub async fn sweep_points(&self, id: &str) -> Result<Vec<(usize, String, String, Option<Value>)>, StoreError> {
        let rows = sqlx::query(
            "SELECT sj.point, j.id, j.state, r.result FROM sweep_jobs sj JOIN jobs j ON j.id = sj.job_id \
             LEFT JOIN results r ON r.job_id = j.id WHERE sj.sweep_id = ? ORDER BY sj.point",
        )
        .bind(id)
        .fetch_all(&self.pool)
        .await?;
        rows.into_iter()
            .map(|r| {
                let result: Option<String> = r.get(3);
                Ok((
                    r.get::<i64, _>(0) as usize,
                    r.get(1),
                    r.get(2),
                    result.map(|t| serde_json::from_str(&t)).transpose()?,
                ))
            })
            .collect()
    }

    /// States of the given jobs that exist.
    pub async fn states(&self, ids: &[String]) -> Result<Vec<JobState>, StoreError> {
        let mut out = Vec::new();
        for id in ids {
            if let Some(r) =
                sqlx::query("SELECT state FROM jobs WHERE id = ?").bind(id).fetch_optional(&self.pool).await?
            {
                if let Some(s) = JobState::parse(&r.get::<String, _>(0)) {
                    out.push(s);
                }
            }
        }
        Ok(out)
    }

    /// A job's time series (Series JSON).
    pub async fn series(&self, id: &str) -> Result<Option<Value>, StoreError> {
        self.json_by_id("SELECT series FROM series WHERE job_id = ?", id).await
    }

    /// (index, strain) of a job's snapshots.
    pub async fn snapshot_index(&self, id: &str) -> Result<Vec<(i64, f64)>, StoreError> {
        Ok(sqlx::query("SELECT idx, strain FROM snapshots WHERE job_id = ? ORDER BY idx")
            .bind(id)
            .fetch_all(&self.pool)
            .await?
            .into_iter()
            .map(|r| (r.get(0), r.get(1)))
            .collect())
    }

    /// One snapshot (Snapshot JSON).
    pub async fn snapshot(&self, id: &str, idx: i64) -> Result<Option<Value>, StoreError> {
        let r = sqlx::query("SELECT snapshot FROM snapshots WHERE job_id = ? AND idx = ?")
            .bind(id)
            .bind(idx)
            .fetch_optional(&self.pool)
            .await?;
        r.map(|r| serde_json::from_str(&r.get::<String, _>(0)).map_err(StoreError::from)).transpose()
    }

    /// Mean MLUPS of the latest 50 results (None before any), for cost estimates.
    pub async fn measured_mlups(&self) -> Result<Option<f64>, StoreError> {
        let r = sqlx::query(
            "SELECT AVG(m) FROM (SELECT json_extract(result, '$.mlups') AS m FROM results \
             WHERE json_extract(result, '$.mlups') > 0 ORDER BY created_at DESC LIMIT 50)",
        )
        .fetch_one(&self.pool)
        .await?;
        Ok(r.get::<Option<f64>, _>(0))
    }

    /// Jobs by state over the whole database.
    pub async fn global_counts(&self) -> Result<Counts, StoreError> {
        let rows = sqlx::query("SELECT state, COUNT(*) FROM jobs GROUP BY state").fetch_all(&self.pool).await?;
        let mut c = Counts::default();
        for r in rows {
            if let Some(s) = JobState::parse(&r.get::<String, _>(0)) {
                c.add(s, r.get::<i64, _>(1) as u64);
            }
        }
        Ok(c)
    }

    /// Lattice updates of all succeeded jobs and their wall seconds (for a throughput gauge).
    pub async fn done_work(&self) -> Result<(f64, f64), StoreError> {
        let r = sqlx::query(
            "SELECT COALESCE(SUM(j.cost), 0), COALESCE(SUM(json_extract(r.result, '$.wall_seconds')), 0) \
             FROM jobs j JOIN results r ON r.job_id = j.id",
        )
        .fetch_one(&self.pool)
        .await?;
        Ok((r.get(0), r.get(1)))
    }

    /// The error object for an unstable run.
    pub fn unstable_error(reason: &str, step: u64, message: &str) -> Value {
        json!({"error": "unstable", "reason": reason, "step": step, "message": message})
    }
}
