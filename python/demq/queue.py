"""The daemon's SQLite queue (schema/queue.md), read-only: jobs, sweeps, attempts.

Every query opens demq.db with a read-only URI (file:...?mode=ro), reads and closes, so the
reader never holds a lock the daemon waits for and never changes the database. The queue is
in WAL mode: while a daemon has it open, demq.db-wal and -shm exist and a read-only
connection uses them. After the daemon has closed it cleanly they are gone, everything is in
demq.db, and a read-only connection would create them (empty, left behind); then the file is
opened with immutable=1 instead, which creates nothing (a daemon starting meanwhile writes
to a new -wal, not to demq.db, until its first checkpoint). Only named columns are
selected, so a later migration that adds columns does not break the reader.
"""
import json
import os
import sqlite3
import urllib.parse

# the schema versions (PRAGMA user_version) whose columns this reader knows: 1, 2 (the
# executors: each attempt's, and what Slurm said of it; the settings table) and 3 (where an
# attempt resumed a jam)
KNOWN_USER_VERSION = 3

JOB_COLUMNS = ("id", "key", "state", "engine_version", "mu", "gamma", "seed", "n", "pressure",
               "inertial_number", "cycles", "strain", "hires_cycles", "packing", "priority",
               "attempts", "failures", "next_eligible", "last_error", "progress",
               "created_at", "updated_at", "stop_requested")
ATTEMPT_COLUMNS = ("n", "started_at", "ended_at", "pid", "host", "resumed_from_step",
                   "exit_status", "term_signal", "outcome")
# version 2: the API's "slurm" object of an attempt (and of a job: its last attempt's)
SLURM_COLUMNS = ("slurm_job_id", "slurm_job_name", "slurm_node", "slurm_state", "slurm_reason",
                 "slurm_restarts")
SLURM_FIELDS = ("job_id", "job_name", "node", "state", "reason", "restarts")


class DemqError(Exception):
    """A state directory, job or file the reader cannot use; the message says why."""


def _connect(db):
    if not os.path.isfile(db):
        raise DemqError("no queue '%s': not a demq state directory (demqd creates demq.db)" % db)
    uri = "file:%s?mode=ro" % urllib.parse.quote(os.path.abspath(db))
    if not os.path.exists(db + "-wal"):
        uri += "&immutable=1"
    try:
        con = sqlite3.connect(uri, uri=True, timeout=5.0)
        version = con.execute("PRAGMA user_version").fetchone()[0]
    except sqlite3.Error as e:
        raise DemqError("cannot read '%s': %s" % (db, e)) from None
    if version < 1:
        con.close()
        raise DemqError("'%s' has no demq schema (user_version %d)" % (db, version))
    return con


def _version(con):
    return con.execute("PRAGMA user_version").fetchone()[0]


def _slurm(values):
    """The API's "slurm" object from the SLURM_COLUMNS values, or None (not in Slurm)"""
    return dict(zip(SLURM_FIELDS, values)) if values[1] is not None else None


def _query(db, sql, params=()):
    con = _connect(db)
    try:
        return con.execute(sql, params).fetchall()
    except sqlite3.Error as e:
        raise DemqError("cannot read '%s': %s" % (db, e)) from None
    finally:
        con.close()


def read_jobs(db):
    """Every job, in submission order: a list of dicts with the API's field names
    (schema/api.md), progress parsed, and 'sweeps' (names, sorted)."""
    con = _connect(db)
    try:
        v2 = _version(con) >= 2
        cols = ["j." + c for c in JOB_COLUMNS]
        if v2:  # the executor, and the last attempt's Slurm columns
            cols += ["j.executor"] + ["a." + c for c in SLURM_COLUMNS]
        rows = con.execute("SELECT %s FROM jobs j %s ORDER BY j.id" % (
            ", ".join(cols), "LEFT JOIN attempts a ON a.job_id = j.id AND a.n = j.attempts"
            if v2 else "")).fetchall()
        member = con.execute("SELECT sj.job_id, s.name FROM sweep_jobs sj "
                             "JOIN sweeps s ON s.id = sj.sweep_id ORDER BY s.name").fetchall()
    except sqlite3.Error as e:
        raise DemqError("cannot read '%s': %s" % (db, e)) from None
    finally:
        con.close()
    sweeps = {}
    for job_id, name in member:
        sweeps.setdefault(job_id, []).append(name)
    jobs = []
    n = len(JOB_COLUMNS)
    for row in rows:
        j = dict(zip(JOB_COLUMNS, row))
        if len(row) > n:
            j["executor"] = row[n]
            j["slurm"] = _slurm(row[n + 1:])
        j["progress"] = _json_or_none(j["progress"])
        j["sweeps"] = sweeps.get(j["id"], [])
        jobs.append(j)
    return jobs


def read_sweeps(db):
    """The sweeps: a list of (name, number of jobs), by name."""
    return _query(db, "SELECT s.name, COUNT(sj.job_id) FROM sweeps s LEFT JOIN sweep_jobs sj "
                      "ON sj.sweep_id = s.id GROUP BY s.id ORDER BY s.name")


def read_attempts(db, job_id):
    """The attempts of one job, in order: dicts with the API's attempts_list fields."""
    con = _connect(db)
    try:
        version = _version(con)
        v2 = version >= 2
        cols = (ATTEMPT_COLUMNS + (("resumed_from_jam_step",) if version >= 3 else ())
                + (("executor",) + SLURM_COLUMNS if v2 else ()))
        rows = con.execute("SELECT %s FROM attempts WHERE job_id = ? ORDER BY n"
                           % ", ".join(cols), (job_id,)).fetchall()
    except sqlite3.Error as e:
        raise DemqError("cannot read '%s': %s" % (db, e)) from None
    finally:
        con.close()
    n = len(ATTEMPT_COLUMNS)
    out = []
    for r in rows:
        a = dict(zip(ATTEMPT_COLUMNS, r))
        if version >= 3:  # in the API's order: after resumed_from_step
            a["resumed_from_jam_step"] = r[n]
            r = r[:n] + r[n + 1:]
        if len(r) > n:
            a["executor"] = r[n]
            a["slurm"] = _slurm(r[n + 1:])
        out.append(a)
    return out


def read_jobs_root(db, state_dir):
    """Where the job directories are: the settings' jobs_root (demqd --jobs-root), else
    STATE/jobs."""
    con = _connect(db)
    try:
        row = None
        if _version(con) >= 2:
            row = con.execute("SELECT value FROM settings WHERE name = 'jobs_root'").fetchone()
    except sqlite3.Error as e:
        raise DemqError("cannot read '%s': %s" % (db, e)) from None
    finally:
        con.close()
    if row is None or row[0] == "jobs":
        return os.path.join(state_dir, "jobs")
    return row[0]


def _json_or_none(text):
    if text is None:
        return None
    try:
        return json.loads(text)
    except ValueError:
        return None
