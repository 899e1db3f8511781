"""Project (a state directory, or one sweep of it) and Job (one row of the queue and its
directory jobs/<key>/).

Jobs come from the queue (read-only) each time they are asked for, so states are those of
that moment; a Job is a snapshot of its row. Files are read when a method asks for them.
Nothing here talks to the daemon or writes anything.
"""
import math
import os

import numpy as np

from . import files, queue
from .queue import DemqError
from .table import Table, answer

# the job's parameters (its identity, schema/queue.md): Job.sp
STATEPOINT = ("mu", "gamma", "seed", "n", "pressure", "inertial_number", "cycles", "strain",
              "hires_cycles", "packing", "engine_version")
# what find_jobs filters on: the parameters, the queue's bookkeeping, sweep membership
FILTERS = STATEPOINT + ("id", "key", "state", "priority", "attempts", "failures", "sweep")
STRING_FIELDS = ("hires_cycles", "packing", "engine_version")
INT_FIELDS = ("seed", "n", "cycles")
STATES = ("queued", "running", "succeeded", "failed", "cancelled", "held")
# the job columns of the per-cycle table of a whole project (one value per job, repeated):
# table column -> job field ('pressure' there is the measured one of each frame)
CYCLE_JOB_COLUMNS = {"job_id": "id", "key": "key", "mu": "mu", "gamma": "gamma", "seed": "seed",
                     "n": "n", "target_pressure": "pressure",
                     "inertial_number": "inertial_number"}


class Project:
    """The jobs of a state directory, or of one sweep in it."""

    def __init__(self, path, sweep=None):
        self.path = os.path.abspath(path)
        self.db = os.path.join(self.path, "demq.db")
        self.sweep_name = sweep
        if not os.path.isdir(self.path):
            raise DemqError("no state directory '%s'" % path)
        names = self.sweeps()  # also checks that the queue can be read
        self.jobs_root = queue.read_jobs_root(self.db, self.path)  # demqd --jobs-root
        if sweep is not None and sweep not in names:
            raise DemqError("no sweep '%s' in '%s'; its sweeps: %s"
                            % (sweep, path, ", ".join(names) or "(none)"))

    def __repr__(self):
        what = " sweep %s" % self.sweep_name if self.sweep_name else ""
        return "<demq.Project %s%s>" % (self.path, what)

    def sweeps(self):
        """The names of the state directory's sweeps, sorted."""
        return [name for name, _ in queue.read_sweeps(self.db)]

    def sweep(self, name):
        """The Project of one sweep of this state directory."""
        return Project(self.path, name)

    def find_jobs(self, filter=None, **kw):  # noqa: A002 (signac's name)
        """The jobs whose fields match, in submission order: find_jobs(mu=0.1,
        state="succeeded"), or signac's style find_jobs({"mu": 0.1}). A value matches a
        number within a relative 1e-12 (so 0.1 finds the stored 0.10000000000000001); a list,
        tuple or set matches any of its values; state is case-insensitive; sweep=NAME keeps
        the jobs of that sweep. Keys: %s."""
        want = dict(filter or {}, **kw)
        for k in want:
            if k not in FILTERS:
                raise DemqError("cannot filter on '%s'; the fields are %s"
                                % (k, ", ".join(FILTERS)))
        if "state" in want:
            want["state"] = _check_states(want["state"])
        return [Job(self, row) for row in self._rows()
                if all(_matches(v, row["sweeps"] if k == "sweep" else row[k])
                       for k, v in want.items())]

    def _rows(self):
        """The queue's jobs, of this project's sweep if it has one."""
        rows = queue.read_jobs(self.db)
        if self.sweep_name is None:
            return rows
        return [r for r in rows if self.sweep_name in r["sweeps"]]

    find_jobs.__doc__ %= ", ".join(FILTERS)

    def __iter__(self):
        return iter(self.find_jobs())

    def __len__(self):
        return len(self.find_jobs())

    def job(self, ident):
        """One job by id (an int), key or unique key prefix."""
        rows = self._rows()
        if isinstance(ident, (int, np.integer)):
            hit = [r for r in rows if r["id"] == ident]
        else:
            hit = [r for r in rows if r["key"].startswith(str(ident).lower())]
        if len(hit) != 1:
            where = " in sweep '%s'" % self.sweep_name if self.sweep_name else ""
            raise DemqError("no job '%s'%s" % (ident, where) if not hit else
                            "'%s' is the prefix of %d keys: %s"
                            % (ident, len(hit), ", ".join(r["key"] for r in hit)))
        return Job(self, hit[0])

    def table(self, filter=None, frame=False, **kw):
        """One row per job (find_jobs' filters): id, key, state, the parameters, the sweeps
        (joined with ','), the last progress (cycle, phi), attempts, last_error and dir."""
        jobs = self.find_jobs(filter, **kw)
        t = Table()
        t["id"] = np.array([j.id for j in jobs], dtype=np.int64)
        t["key"] = np.array([j.key for j in jobs], dtype=str)
        t["state"] = np.array([j.state for j in jobs], dtype=str)
        for k in STATEPOINT:
            t[k] = _column([j.sp[k] for j in jobs], k)
        t["sweeps"] = np.array([",".join(j.sweeps) for j in jobs], dtype=str)
        for k, default in (("cycle", -1), ("phi", np.nan)):
            t[k] = np.array([(j.progress or {}).get(k, default) for j in jobs])
        t["cycle"] = t["cycle"].astype(np.int64)
        for k in ("priority", "attempts", "failures"):
            t[k] = np.array([j.row[k] for j in jobs], dtype=np.int64)
        t["last_error"] = np.array([j.last_error or "" for j in jobs], dtype=str)
        t["dir"] = np.array([j.path for j in jobs], dtype=str)
        return answer(t, frame)

    def cycles(self, filter=None, frame=False, analysis=True, **kw):
        """The per-cycle observables of every matching job with a trajectory, in one table:
        on each row the job's job_id, key, mu, gamma, seed, n, target_pressure (its parameter
        'pressure') and inertial_number, then Job.cycles()'s columns (a column some jobs
        lack, e.g. M without analysis.h5, is NaN in their rows)."""
        parts = []
        for job in self.find_jobs(filter, **kw):
            c = job.cycles(analysis=analysis)
            if not len(c):
                continue
            t = Table()
            for k, field in CYCLE_JOB_COLUMNS.items():
                v = job.row[field]
                t[k] = np.full(len(c), v, dtype=_dtype(v))
            for k, v in c.items():
                t[k] = v
            parts.append(t)
        return answer(Table.concat(parts), frame)

    def sweep_analysis(self, name=None, path=None):
        """The sweep-level results (sweep.h5) of a sweep: path, or the file demq analyze
        --sweep NAME writes by default, STATE_DIR/analysis/NAME/sweep.h5."""
        if path is None:
            name = name or self.sweep_name
            if name is None:
                raise DemqError("which sweep? give name= or path=, or open the project with "
                                "sweep=NAME")
            path = os.path.join(self.path, "analysis", name, "sweep.h5")
        return files.SweepAnalysis(path)


class Statepoint(dict):
    """The job's parameters: sp["mu"] or, as in signac, sp.mu."""

    def __getattr__(self, name):
        try:
            return self[name]
        except KeyError:
            raise AttributeError(name) from None


class Job:
    """One job: its queue row (.row, with the API's field names), parameters (.sp), state and
    directory (.path), and readers of the files in it."""

    def __init__(self, project, row):
        self.project = project
        self.row = row
        self.id = row["id"]
        self.key = row["key"]
        self.state = row["state"]
        self.sp = Statepoint((k, row[k]) for k in STATEPOINT)
        self.sweeps = row["sweeps"]
        self.progress = row["progress"]
        self.last_error = row["last_error"]
        self.path = os.path.join(project.jobs_root, self.key)

    def __repr__(self):
        return "<demq.Job %d %s: mu %g, Gamma %g, seed %d, n %d, %s>" % (
            self.id, self.key, self.sp["mu"], self.sp["gamma"], self.sp["seed"], self.sp["n"],
            self.state)

    def fn(self, name):
        """The path of a file in the job directory."""
        return os.path.join(self.path, name)

    def isfile(self, name):
        return os.path.isfile(self.fn(name))

    def to_dict(self):
        """The job as the API's job object (schema/api.md) plus 'sweeps' and 'dir'."""
        return dict(self.row, dir=self.path)

    def attempts(self):
        """The workers started for it: the API's attempts_list."""
        return queue.read_attempts(self.project.db, self.id)

    def params(self):
        """params.json, the engine's record of the job (schema/job.md), or None before it."""
        return files.read_json(self.fn("params.json"))

    def result(self):
        """result.json (the job finished: final phi, pressure, Z, costs), or None."""
        return files.read_json(self.fn("result.json"))

    def has_trajectory(self):
        return bool(files.strobe_segments(self.path))

    def trajectory(self):
        """The stroboscopic trajectory (files.Trajectory): observables, radii, positions."""
        return files.Trajectory(self.path)

    def analysis(self):
        """analysis.h5 (files.Analysis), or None if demq-engine analyze has not run."""
        p = self.fn("analysis.h5")
        return files.Analysis(p) if os.path.isfile(p) else None

    def cycles(self, frame=False, analysis=True):
        """Per-cycle observables, one row per stroboscopic frame t_w = 0, 1, ... (frame 0: the
        jammed packing, phi_0): t_w, step, time, H, phi, pressure, pressure_cycle_mean,
        sigma_xy, z, rattler_fraction, dx2 (the cycle t_w -> t_w + 1), from the trajectory;
        then, if analysis is true and the job has been analysed (analysis.h5, else
        analysis-cycles.csv), dx2_s15, dx2_s50, M, M_s15, M_s50, M_fig2d, M_xy, p_dx_gt3,
        alpha2, dr2_cg and cluster (NaN in frames the analysis did not see). Without a
        trajectory: the analysis' own rows, or an empty table."""
        t = self.trajectory().observables() if self.has_trajectory() else None
        a = self._analysis_cycles() if analysis else None
        if t is None:
            return answer(a if a is not None else Table(), frame)
        if a is not None:
            at = np.asarray(a["t_w"], dtype=np.int64)
            ok = (at >= 0) & (at < len(t))
            for k in files.ANALYSIS_ONLY:
                if k in a:
                    col = np.full(len(t), np.nan)
                    col[at[ok]] = a[k][ok]
                    t[k] = col
        return answer(t, frame)

    def _analysis_cycles(self):
        if self.isfile("analysis.h5"):
            return files.Analysis(self.fn("analysis.h5")).cycles
        if self.isfile("analysis-cycles.csv"):
            return files.read_analysis_csv(self.fn("analysis-cycles.csv"))
        return None


def _check_states(value):
    vals = value if isinstance(value, (list, tuple, set, frozenset)) else [value]
    out = []
    for v in vals:
        s = str(v).lower()
        if s not in STATES:
            raise DemqError("no state '%s'; the states are %s" % (v, ", ".join(STATES)))
        out.append(s)
    return out


def _matches(want, have):
    """want (a value or a collection of values) matches have (a value, or a list of sweeps)."""
    wants = want if isinstance(want, (list, tuple, set, frozenset)) else [want]
    if isinstance(have, list):
        return any(w in have for w in wants)
    return any(_equal(w, have) for w in wants)


def _equal(a, b):
    if a is None or b is None:
        return a is b
    if isinstance(a, str) or isinstance(b, str):
        return str(a) == str(b)
    return math.isclose(float(a), float(b), rel_tol=1e-12, abs_tol=0.0)


def _dtype(v):
    if isinstance(v, str) or v is None:
        return object if v is None else np.array(v).dtype
    return np.int64 if isinstance(v, (int, np.integer)) else float


def _column(values, field):
    """A column of one parameter: strings str (None -> ''), integers int64 (None -> -1),
    reals float (None -> NaN)."""
    if field in STRING_FIELDS:
        return np.array(["" if v is None else v for v in values], dtype=str)
    if field in INT_FIELDS:
        return np.array([-1 if v is None else v for v in values], dtype=np.int64)
    return np.array([np.nan if v is None else v for v in values], dtype=float)
