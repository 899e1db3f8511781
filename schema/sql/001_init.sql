-- 001_init: the job queue of demqd (schema/queue.md). Applied once, in one transaction, when
-- PRAGMA user_version < 1; the daemon then sets user_version = 1.
CREATE TABLE jobs (
    id              INTEGER PRIMARY KEY,
    key             TEXT NOT NULL UNIQUE,      -- hash of canonical: the job directory's name
    canonical       TEXT NOT NULL UNIQUE,      -- canonical parameter set (sorted compact JSON)
    engine_version  TEXT NOT NULL,
    mu              REAL NOT NULL,
    gamma           REAL NOT NULL,
    seed            INTEGER NOT NULL,
    n               INTEGER NOT NULL,
    pressure        REAL NOT NULL,
    inertial_number REAL NOT NULL,
    cycles          INTEGER,                   -- NULL when the length is given as strain
    strain          REAL,
    hires_cycles    TEXT,
    packing         TEXT,                      -- absolute path, or NULL: jammed from the seed
    state           TEXT NOT NULL DEFAULT 'queued'
                    CHECK (state IN ('queued', 'running', 'succeeded', 'failed', 'cancelled',
                                     'held')),
    stop_requested  TEXT CHECK (stop_requested IN ('cancel', 'hold')),
    priority        INTEGER NOT NULL DEFAULT 0,
    attempts        INTEGER NOT NULL DEFAULT 0, -- workers started
    failures        INTEGER NOT NULL DEFAULT 0, -- attempts that crashed (reset by retry)
    next_eligible   REAL NOT NULL DEFAULT 0,    -- unix time: backoff after a crash
    last_error      TEXT,
    progress        TEXT,                       -- last progress record (JSON) of any attempt
    progress_at     REAL,
    created_at      REAL NOT NULL,
    updated_at      REAL NOT NULL
);
CREATE INDEX jobs_claim ON jobs (state, priority DESC, id);
-- list filters: each index is ordered by (value, id), as the list is
CREATE INDEX jobs_mu ON jobs (mu);
CREATE INDEX jobs_gamma ON jobs (gamma);
CREATE INDEX jobs_state ON jobs (state);

CREATE TABLE attempts (
    id                INTEGER PRIMARY KEY,
    job_id            INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    n                 INTEGER NOT NULL,         -- 1, 2, ... per job: attempts/<n>.log
    started_at        REAL NOT NULL,
    ended_at          REAL,
    pid               INTEGER,
    host              TEXT NOT NULL,
    resumed_from_step INTEGER,                  -- newest checkpoint on disk at the start
    exit_status       INTEGER,
    term_signal       INTEGER,
    outcome           TEXT,                     -- succeeded, checkpointed, failed, crashed,
                                                -- spawn-error, lost
    UNIQUE (job_id, n)
);

CREATE TABLE sweeps (
    id         INTEGER PRIMARY KEY,
    name       TEXT NOT NULL UNIQUE,
    created_at REAL NOT NULL
);

CREATE TABLE sweep_jobs (
    sweep_id INTEGER NOT NULL REFERENCES sweeps (id) ON DELETE CASCADE,
    job_id   INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    PRIMARY KEY (sweep_id, job_id)
) WITHOUT ROWID;
CREATE INDEX sweep_jobs_job ON sweep_jobs (job_id);
