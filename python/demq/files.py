"""The engine's files, read with h5py: the stroboscopic trajectory (schema/trajectory.md), a
job's analysis.h5 or analysis-cycles.csv and a sweep's sweep.h5 (schema/analysis.md).

Readers only: nothing here writes, and a file is opened, read whole and closed (the files of
a job are small next to memory; positions are read per frame on request). Unfinished writes
(`*.tmp`) are ignored, as the engine's own reader does.
"""
import glob
import json
import os

import numpy as np

from .queue import DemqError
from .table import Table

# per-frame observables of a stroboscopic segment, in the order of schema/trajectory.md
# (gamma is left out: it is 0 in every stroboscopic frame)
TRAJ_OBSERVABLES = ("H", "phi", "pressure", "pressure_cycle_mean", "sigma_xy", "z",
                    "rattler_fraction")
# since engine 0.3.0: the pressure band of the cycle that ends at the frame (NaN at frame 0;
# a trajectory of an older engine has none: read as NaN)
TRAJ_BAND = ("pressure_cycle_min", "pressure_cycle_p05", "pressure_cycle_p95",
             "pressure_cycle_max")
# the per-cycle columns of analysis.h5 that the trajectory does not have
ANALYSIS_ONLY = ("dx2_s15", "dx2_s50", "M", "M_s15", "M_s50", "M_fig2d", "M_xy", "p_dx_gt3",
                 "alpha2", "dr2_cg", "cluster")


def _h5py():
    try:
        import h5py
    except ImportError:
        raise ImportError("reading demq's HDF5 files needs h5py (Debian: apt-get install "
                          "python3-h5py, and run /usr/bin/python3)") from None
    return h5py


def read_json(path):
    """The JSON object of path, or None if there is no such file."""
    try:
        with open(path) as f:
            return json.load(f)
    except FileNotFoundError:
        return None
    except ValueError as e:
        raise DemqError("'%s' is not JSON: %s" % (path, e)) from None


def _attrs(obj):
    return {k: _plain(v) for k, v in obj.attrs.items()}


def _plain(v):
    if isinstance(v, bytes):
        return v.decode()
    if isinstance(v, np.ndarray):
        if v.dtype.kind in "SO":
            return [x.decode() if isinstance(x, bytes) else x for x in v.tolist()]
        return v
    if isinstance(v, np.generic):
        return v.item()
    return v


def strobe_segments(job_dir):
    """The complete stroboscopic segments of a job, in name (= frame) order."""
    return sorted(glob.glob(os.path.join(glob.escape(job_dir), "traj", "strobe-*.h5")))


class Trajectory:
    """The stroboscopic series of one job: frame t is the state after t cycles (t_w = t).

    Observables are read at once; positions per frame, on request. A running job has the
    frames of its complete segments (the rest wait in its checkpoint)."""

    def __init__(self, job_dir):
        h5py = _h5py()
        self.segments = strobe_segments(job_dir)
        if not self.segments:
            raise DemqError("no trajectory segment in '%s'" % os.path.join(job_dir, "traj"))
        obs = {k: [] for k in ("cycle", "step", "time", "dx2") + TRAJ_OBSERVABLES + TRAJ_BAND}
        self._first = []
        for path in self.segments:
            with h5py.File(path, "r") as f:
                first = int(f["demq"].attrs["first_frame"])
                done = sum(len(c) for c in obs["cycle"])
                if first != done:
                    raise DemqError("'%s' starts at frame %d, but the segments before it end "
                                    "at %d" % (path, first, done))
                self._first.append(first)
                o = f["observables"]
                obs["cycle"].append(o["cycle/value"][()])
                obs["step"].append(o["phi/step"][()])
                obs["time"].append(o["phi/time"][()])
                for k in ("dx2",) + TRAJ_OBSERVABLES:
                    obs[k].append(o[k + "/value"][()])
                for k in TRAJ_BAND:
                    obs[k].append(o[k + "/value"][()] if k in o
                                  else np.full(len(obs["cycle"][-1]), np.nan))
                if path == self.segments[0]:
                    self.parameters = _attrs(f["parameters"])
                    p = f["particles/all"]
                    self.radius = p["radius"][()]
                    self.id = p["id"][()]
                    self.boundary = p["boundary"][()]
        self._obs = {k: np.concatenate(v) for k, v in obs.items()}
        self.n_frames = len(self._obs["cycle"])

    def observables(self):
        """A Table, one row per frame: t_w, step, time, H, phi, pressure,
        pressure_cycle_mean, sigma_xy, z, rattler_fraction, the pressure band of the cycle
        that ends at the frame (pressure_cycle_min, _p05, _p95, _max: NaN at frame 0 and in
        trajectories of engines before 0.3.0), and dx2 = Dx2(1)(t_w) of the cycle
        t_w -> t_w + 1 (the analysis' convention: the trajectory stores it at frame t_w + 1;
        NaN in the last frame)."""
        o = self._obs
        t = Table({"t_w": o["cycle"], "step": o["step"], "time": o["time"]})
        for k in TRAJ_OBSERVABLES + TRAJ_BAND:
            t[k] = o[k]
        t["dx2"] = np.append(o["dx2"][1:], np.nan)
        return t

    def positions(self, frames=None):
        """Disk centres: an array [T, N, 2] of the frames asked for (an int, a list of ints or
        None for all), in the container's coordinates (schema/trajectory.md)."""
        h5py = _h5py()
        single = np.ndim(frames) == 0 and frames is not None
        want = range(self.n_frames) if frames is None else np.atleast_1d(frames)
        out = []
        for t in want:
            t = int(t)
            if t < 0:
                t += self.n_frames
            if not 0 <= t < self.n_frames:
                raise IndexError("frame %d: the trajectory has frames 0 .. %d"
                                 % (t, self.n_frames - 1))
            k = int(np.searchsorted(self._first, t, side="right")) - 1
            with h5py.File(self.segments[k], "r") as f:
                out.append(f["particles/all/position/value"][t - self._first[k]])
        return out[0] if single else np.array(out).reshape(-1, len(self.radius), 2)


class Group(dict):
    """An HDF5 group read whole: its datasets as numpy arrays (dict items), its attributes as
    .attrs, its subgroups as Groups."""

    def __init__(self, h5group):
        super().__init__()
        self.attrs = _attrs(h5group)
        for name, obj in h5group.items():
            self[name] = Group(obj) if hasattr(obj, "keys") else obj[()]

    def __getattr__(self, name):
        try:
            return self[name]
        except KeyError:
            raise AttributeError(name) from None


class Analysis:
    """DIR/analysis.h5 of demq-engine analyze (schema/analysis.md), read whole.

    .cycles (a Table of /cycles), .vanhove, .msd, .clustering, .stmap, .voronoi (Groups:
    arrays by name, attributes in .attrs), .d2min (cycle name -> Group), .parameters,
    .settings, .attrs (/demq: n_frames, is_complete, ...)."""

    def __init__(self, path):
        h5py = _h5py()
        if not os.path.isfile(path):
            raise DemqError("no analysis '%s' (demq analyze, or demq-engine analyze --job-dir, "
                            "writes it)" % path)
        with h5py.File(path, "r") as f:
            self.attrs = _attrs(f["demq"])
            if self.attrs.get("format") != "demq-analysis":
                raise DemqError("'%s' is not a demq analysis file (format %r)"
                                % (path, self.attrs.get("format")))
            self.path = path
            self.parameters = _attrs(f["parameters"])
            self.settings = _attrs(f["settings"])
            cyc = f["cycles"]
            names = ["t_w"] + [k for k in cyc if k != "t_w"]
            self.cycles = Table({k: cyc[k][()] for k in names})
            for g in ("vanhove", "msd", "clustering", "stmap", "voronoi"):
                setattr(self, g, Group(f[g] if g in f else _Empty()))
            self.d2min = {k: Group(v) for k, v in f["d2min"].items()} if "d2min" in f else {}

    @property
    def is_complete(self):
        return bool(self.attrs.get("is_complete"))

    def __repr__(self):
        return "<demq.Analysis %s: %d frames>" % (self.path, len(self.cycles))


class _Empty:
    """Stands for a group a file does not have: no datasets, no attributes."""
    attrs = {}

    def items(self):
        return ()


def read_analysis_csv(path):
    """DIR/analysis-cycles.csv as a Table (the same columns as analysis.h5's /cycles)."""
    with open(path) as f:
        header = f.readline().strip().split(",")
        data = np.loadtxt(f, delimiter=",", ndmin=2, dtype=float)
    if data.size and data.shape[1] != len(header):
        raise DemqError("'%s': %d columns in the header, %d in the rows"
                        % (path, len(header), data.shape[1]))
    t = Table()
    for i, name in enumerate(header):
        col = data[:, i] if data.size else np.array([])
        t[name] = col.astype(np.int64) if name == "t_w" else col
    return t


class SweepAnalysis:
    """OUT/sweep.h5 of demq-engine analyze-sweep (schema/analysis.md): .points (a Table, one
    row per (mu, Gamma)), .state (a Table, one row per mu: gamma_opt, gamma_nc, gamma_c,
    gamma_ela, is_opt_at_edge; since format 2 also gamma_nc_phi0 and the seed-bootstrap
    percentiles gamma_opt_p16 ... gamma_nc_p975; since format 3 Gamma_C's bootstrap
    gamma_c_p16 ..., its cross-checks gamma_c_aging, gamma_c_msd, gamma_c_d2min and
    gamma_c_agree), .rules, .job_dirs."""

    def __init__(self, path):
        h5py = _h5py()
        if not os.path.isfile(path):
            raise DemqError("no sweep analysis '%s' (demq analyze --sweep NAME writes it)" % path)
        with h5py.File(path, "r") as f:
            self.attrs = _attrs(f["demq"])
            if self.attrs.get("format") != "demq-sweep":
                raise DemqError("'%s' is not a demq sweep file (format %r)"
                                % (path, self.attrs.get("format")))
            self.path = path
            self.rules = _attrs(f["rules"])
            self.job_dirs = _attrs(f["jobs"]).get("dirs", [])
            self.points = _table(f["points"], ("mu", "gamma"))
            self.state = _table(f["state"], ("mu",))

    def __repr__(self):
        return "<demq.SweepAnalysis %s: %d points, %d mu>" % (self.path, len(self.points),
                                                               len(self.state))


def _table(group, first):
    """The datasets of group as a Table, the columns named in first leading."""
    names = [k for k in first if k in group] + sorted(k for k in group if k not in first)
    return Table({k: group[k][()] for k in names})
