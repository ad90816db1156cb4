-- rheosweep schema (DESIGN.md §5). Job states mirror queue::JobState.

CREATE TABLE sweeps (
    id          TEXT PRIMARY KEY,                 -- UUID
    name        TEXT NOT NULL,
    created_at  TEXT NOT NULL,                    -- RFC 3339 UTC
    base        TEXT NOT NULL,                    -- JSON object as submitted
    axes        TEXT NOT NULL,                    -- JSON object as submitted
    accuracy    TEXT,
    priority    INTEGER NOT NULL DEFAULT 0,
    cancelled   INTEGER NOT NULL DEFAULT 0        -- 1 after POST /cancel (until /retry)
);

CREATE TABLE jobs (
    id            TEXT PRIMARY KEY,               -- UUID v5 of the identity
    identity      TEXT NOT NULL UNIQUE,           -- sha256 of core version + canonical params
    params        TEXT NOT NULL,                  -- canonical JSON
    derived       TEXT NOT NULL,                  -- JSON
    warnings      TEXT NOT NULL,                  -- JSON array
    state         TEXT NOT NULL DEFAULT 'queued'
                  CONSTRAINT job_state CHECK (state IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
    priority      INTEGER NOT NULL DEFAULT 0,
    owner         TEXT,                           -- worker id while running
    lease_until   INTEGER,                        -- unix ms while running
    attempt       INTEGER NOT NULL DEFAULT 0,     -- number of claims
    progress      REAL NOT NULL DEFAULT 0,
    step          INTEGER NOT NULL DEFAULT 0,
    strain        REAL NOT NULL DEFAULT 0,
    eta_so_far    REAL,
    error         TEXT,                           -- JSON {"error", "reason", "step", "message"}
    cost          REAL NOT NULL DEFAULT 0,        -- lattice updates of the whole run
    created_at    TEXT NOT NULL,
    started_at    TEXT,
    finished_at   TEXT,
    CONSTRAINT running_has_owner CHECK (state <> 'running' OR (owner IS NOT NULL AND lease_until IS NOT NULL))
);
CREATE INDEX jobs_claim ON jobs (state, priority DESC, created_at, id);

CREATE TABLE sweep_jobs (
    sweep_id  TEXT NOT NULL REFERENCES sweeps (id) ON DELETE CASCADE,
    job_id    TEXT NOT NULL REFERENCES jobs (id),
    point     INTEGER NOT NULL,                   -- index of the point in the sweep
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
    idx       INTEGER NOT NULL,
    strain    REAL NOT NULL,
    snapshot  TEXT NOT NULL,                      -- Snapshot JSON
    PRIMARY KEY (job_id, idx)
);

CREATE TABLE checkpoints (
    job_id      TEXT PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
    step        INTEGER NOT NULL,
    data        BLOB NOT NULL,                    -- Checkpoint JSON
    created_at  TEXT NOT NULL
);
