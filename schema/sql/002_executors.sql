-- 002_executors: the executor of each attempt (local workers or Slurm jobs, schema/slurm.md),
-- what the Slurm executor knows of its attempts, and the daemon's settings. Applied once, in
-- one transaction, when PRAGMA user_version < 2.
ALTER TABLE attempts ADD COLUMN executor TEXT NOT NULL DEFAULT 'local'
    CHECK (executor IN ('local', 'slurm'));
ALTER TABLE attempts ADD COLUMN slurm_job_name TEXT;  -- demq-KEY-N: committed before sbatch runs
ALTER TABLE attempts ADD COLUMN slurm_job_id INTEGER; -- what sbatch --parsable printed (a cross-check)
ALTER TABLE attempts ADD COLUMN slurm_state TEXT;     -- squeue's State at the last poll that listed it
ALTER TABLE attempts ADD COLUMN slurm_reason TEXT;    -- squeue's Reason
ALTER TABLE attempts ADD COLUMN slurm_node TEXT;      -- squeue's NodeList, else the run record's host
ALTER TABLE attempts ADD COLUMN slurm_restarts INTEGER; -- squeue's RestartCnt: runs after the first
-- the open attempts of one executor, for recovery and adoption
CREATE INDEX attempts_open ON attempts (executor, job_id) WHERE ended_at IS NULL;

-- the executor of a job's last attempt (NULL: never started), for the list's filter
ALTER TABLE jobs ADD COLUMN executor TEXT;
UPDATE jobs SET executor = 'local' WHERE attempts > 0;
CREATE INDEX jobs_executor ON jobs (executor);

-- what a state directory keeps across daemons: jobs_root, where its job directories are
CREATE TABLE settings (
    name  TEXT PRIMARY KEY,
    value TEXT NOT NULL
) WITHOUT ROWID;
