-- rheosweep schema (DESIGN.md §5), PostgreSQL twin of migrations/sqlite/0001_init.sql: the same
-- tables, columns and constraints; SQLite's INTEGER is BIGINT here and REAL is DOUBLE PRECISION, so
-- that the queries decode to the same Rust types (i64, f64) on both backends; BLOB is BYTEA.
-- Job states mirror queue::JobState.

CREATE TABLE sweeps (
    id          TEXT PRIMARY KEY,                 -- UUID
    name        TEXT NOT NULL,
    created_at  TEXT NOT NULL,                    -- RFC 3339 UTC
    base        TEXT NOT NULL,                    -- JSON object as submitted
    axes        TEXT NOT NULL,                    -- JSON object as submitted
    accuracy    TEXT,
    priority    BIGINT NOT NULL DEFAULT 0,
    cancelled   BIGINT NOT NULL DEFAULT 0        -- 1 after POST /cancel (until /retry)
);

CREATE TABLE jobs (
    id            TEXT PRIMARY KEY,               -- UUID v5 of the identity
    identity      TEXT NOT NULL UNIQUE,           -- sha256 of core version + canonical params
    params        TEXT NOT NULL,                  -- canonical JSON
    derived       TEXT NOT NULL,                  -- JSON
    warnings      TEXT NOT NULL,                  -- JSON array
    state         TEXT NOT NULL DEFAULT 'queued'
                  CONSTRAINT job_state CHECK (state IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
    priority      BIGINT NOT NULL DEFAULT 0,
    owner         TEXT,                           -- worker id while running
    lease_until   BIGINT,                        -- unix ms while running
    attempt       BIGINT NOT NULL DEFAULT 0,     -- number of claims
    progress      DOUBLE PRECISION NOT NULL DEFAULT 0,
    step          BIGINT NOT NULL DEFAULT 0,
    strain        DOUBLE PRECISION NOT NULL DEFAULT 0,
    eta_so_far    DOUBLE PRECISION,
    error         TEXT,                           -- JSON {"error", "reason", "step", "message"}
    cost          DOUBLE PRECISION NOT NULL DEFAULT 0,        -- lattice updates of the whole run
    created_at    TEXT NOT NULL,
    started_at    TEXT,
    finished_at   TEXT,
    CONSTRAINT running_has_owner CHECK (state <> 'running' OR (owner IS NOT NULL AND lease_until IS NOT NULL))
);
CREATE INDEX jobs_claim ON jobs (state, priority DESC, created_at, id);

CREATE TABLE sweep_jobs (
    sweep_id  TEXT NOT NULL REFERENCES sweeps (id) ON DELETE CASCADE,
    job_id    TEXT NOT NULL REFERENCES jobs (id),
    point     BIGINT NOT NULL,                   -- index of the point in the sweep
    PRIMARY KEY (sweep_id, job_id)
);
CREATE INDEX sweep_jobs_job ON sweep_jobs (job_id);

CREATE TABLE results (
    job_id      TEXT PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
    result      TEXT NOT NULL,                    -- RunResult JSON (with provenance)
    created_at  TEXT NOT NULL
);

CREATE TABLE series (
    job_id  TEXT PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
    series  TEXT NOT NULL                         -- Series JSON
);

CREATE TABLE snapshots (
    job_id    TEXT NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    idx       BIGINT NOT NULL,
    strain    DOUBLE PRECISION NOT NULL,
    snapshot  TEXT NOT NULL,                      -- Snapshot JSON
    PRIMARY KEY (job_id, idx)
);

CREATE TABLE checkpoints (
    job_id      TEXT PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
    step        BIGINT NOT NULL,
    data        BYTEA NOT NULL,                    -- Checkpoint JSON
    created_at  TEXT NOT NULL
);
