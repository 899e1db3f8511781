"""python_reader.py - the Python reader (python/demq) against the daemon's and the engine's own
answers: jobs, parameters, states and sweeps against 'demq ls/show/daemon status --json';
per-cycle observables against the trajectory segments, analysis.h5 and result.json read here
with h5py and json directly; sweep results against each job's phi_0; errors. Run by
python_reader.sh with Debian's python3 (h5py, numpy; pandas if installed).

usage: python_reader.py STATE_DIR DEMQ SAVED.json     asks demq (a daemon answers), saves its
                                                       answers in SAVED.json
       python_reader.py STATE_DIR - SAVED.json         the daemon has stopped: SAVED.json's
"""
import glob
import json
import math
import os
import subprocess
import sys

import h5py
import numpy as np

here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(here, "..", "..", "python"))
import demq  # noqa: E402

passed = failed = 0


def check(cond, what):
    global passed, failed
    if cond:
        passed += 1
    else:
        failed += 1
        print("FAILED: %s" % what)


def equal(a, b):
    """a and b the same numbers (NaN equal to NaN), same shape."""
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")


def raises(fn, text):
    """fn() raises DemqError with text in its message."""
    try:
        fn()
    except demq.DemqError as e:
        if text in str(e):
            return True
        print("  the message was: %s" % e)
    return False


def api_answers(state, demq_bin, saved):
    """The daemon's view: status summary, the job list, each job's show."""
    if demq_bin == "-":
        with open(saved) as f:
            return json.load(f)
    env = dict(os.environ, DEMQ_STATE=state)

    def run(*args):
        out = subprocess.run([demq_bin] + list(args) + ["--json"], env=env, check=True,
                             capture_output=True, text=True).stdout
        return json.loads(out)

    ans = {"status": run("daemon", "status"), "jobs": run("ls")["jobs"], "show": {},
           "sweep_ls": {}}
    for j in ans["jobs"]:
        ans["show"][str(j["id"])] = run("show", str(j["id"]))["job"]
    for name in ans["status"]["summary"]["sweeps"]:
        ans["sweep_ls"][name] = [j["id"] for j in run("ls", "--sweep", name)["jobs"]]
    with open(saved, "w") as f:
        json.dump(ans, f)
    return ans


def check_jobs(project, ans):
    api = {j["id"]: j for j in ans["jobs"]}
    jobs = project.find_jobs()
    check([j.id for j in jobs] == sorted(api), "find_jobs() ids %s, demq ls %s"
          % ([j.id for j in jobs], sorted(api)))
    check(len(project) == len(api), "len(project) %d" % len(project))
    for job in jobs:
        show = ans["show"][str(job.id)]
        d = job.to_dict()
        for k, v in show.items():
            if k == "attempts_list":
                check(job.attempts() == v, "job %d attempts %s, demq show %s"
                      % (job.id, job.attempts(), v))
            else:
                check(d.get(k, "(absent)") == v, "job %d field %s: reader %r, demq show %r"
                      % (job.id, k, d.get(k, "(absent)"), v))
        check(job.path == show["dir"] and os.path.isdir(job.path) == (show["attempts"] > 0),
              "job %d path %s" % (job.id, job.path))
        check(job.sp["mu"] == show["mu"] and job.sp.gamma == show["gamma"],
              "job %d sp %s" % (job.id, job.sp))
        pj = job.params()
        if show["attempts"] > 0:
            check(pj is not None and all(pj[k] == show[k] for k in ("mu", "gamma", "seed", "n")),
                  "job %d params.json %s" % (job.id, pj))
        else:
            check(pj is None, "job %d never started, params.json %s" % (job.id, pj))
    # filters against the daemon's own selection
    for f in ({"mu": 0.1}, {"mu": [0.1, 1], "gamma": 0.05}, {"state": "succeeded"},
              {"state": "HELD"}, {"gamma": 0.050000000000000003, "seed": 1}):
        def ok(j, f=f):
            for k, v in f.items():
                vals = v if isinstance(v, list) else [v]
                if k == "state":
                    vals = [x.lower() for x in vals]
                if j[k] not in vals:
                    return False
            return True
        want = [i for i, j in sorted(api.items()) if ok(j)]
        got = [j.id for j in project.find_jobs(**f)]
        check(got == want and want, "find_jobs(%s) %s, want %s" % (f, got, want))
        check([j.id for j in project.find_jobs(f)] == want, "find_jobs(dict %s)" % f)
    # a number matches within a relative 1e-12: 0.3 - 0.2 is 0.09999999999999998
    check([j.id for j in project.find_jobs(mu=0.3 - 0.2)] == [j.id for j in
                                                               project.find_jobs(mu=0.1)],
          "find_jobs(mu=0.3 - 0.2)")
    # sweeps: names, membership, the counts of demq daemon status
    summary = ans["status"]["summary"]
    check(project.sweeps() == sorted(summary["sweeps"]), "sweeps %s, daemon %s"
          % (project.sweeps(), sorted(summary["sweeps"])))
    for name, ids in ans["sweep_ls"].items():
        sub = demq.open(project.path, sweep=name)
        check([j.id for j in sub] == sorted(ids), "sweep %s: %s, demq ls --sweep %s"
              % (name, [j.id for j in sub], ids))
        check([j.id for j in project.find_jobs(sweep=name)] == sorted(ids), "sweep= " + name)
        for st, count in summary["sweeps"][name].items():
            if st != "total":
                check(len(sub.find_jobs(state=st)) == count, "sweep %s state %s: %d, daemon %d"
                      % (name, st, len(sub.find_jobs(state=st)), count))
    for st, count in summary["states"].items():
        n = len(project) if st == "total" else len(project.find_jobs(state=st))
        check(n == count, "state %s: %d jobs, daemon says %d" % (st, n, count))
    t = project.table()
    check(list(t["id"]) == sorted(api) and list(t["state"]) == [api[i]["state"] for i in
                                                                  sorted(api)],
          "table() ids and states")
    check(list(t["mu"]) == [api[i]["mu"] for i in sorted(api)], "table() mu")


def direct_traj(job_dir):
    """phi, dx2 and positions of frame 0 as h5py reads them (schema/trajectory.md's recipe)."""
    segs = sorted(glob.glob(os.path.join(job_dir, "traj", "strobe-*.h5")))
    out = {"phi": [], "dx2": [], "cycle": []}
    for s in segs:
        with h5py.File(s, "r") as f:
            for k in out:
                out[k].append(f["observables/%s/value" % k][()])
            if s == segs[0]:
                pos0 = f["particles/all/position/value"][0]
                radius = f["particles/all/radius"][()]
    return {k: np.concatenate(v) for k, v in out.items()}, pos0, radius, len(segs)


def check_cycles(project, saved_h5):
    n_traj = 0
    for job in project.find_jobs():
        c = job.cycles()
        if job.state != "succeeded":
            check(len(c) == 0 and job.result() is None and job.analysis() is None,
                  "job %d (%s): no rows, no result, no analysis" % (job.id, job.state))
            continue
        n_traj += 1
        d, pos0, radius, n_segs = direct_traj(job.path)
        T = job.sp["cycles"] + 1
        check(len(c) == T, "job %d: %d rows, want %d" % (job.id, len(c), T))
        check(equal(c["phi"], d["phi"]), "job %d phi %s, h5py %s" % (job.id, c["phi"], d["phi"]))
        check(equal(c["t_w"], np.arange(T)) and equal(d["cycle"], np.arange(T)),
              "job %d t_w %s" % (job.id, c["t_w"]))
        check(equal(c["dx2"][:-1], d["dx2"][1:]) and math.isnan(c["dx2"][-1]),
              "job %d dx2 %s, trajectory %s" % (job.id, c["dx2"], d["dx2"]))
        r = job.result()
        check(r["phi"] == c["phi"][-1] and r["z"] == c["z"][-1] and r["H"] == c["H"][-1],
              "job %d last row %s vs result.json %s" % (job.id, c["phi"][-1], r["phi"]))
        tr = job.trajectory()
        check(equal(tr.positions(0), pos0) and tr.positions().shape == (T, len(radius), 2)
              and equal(tr.positions(-1), tr.positions()[-1]) and equal(tr.radius, radius),
              "job %d positions" % job.id)
        a = job.analysis()
        path = job.fn("analysis.h5")
        if os.path.exists(path):
            with h5py.File(path, "r") as f:
                cyc = {k: f["cycles"][k][()] for k in f["cycles"]}
                xi = f["vanhove"].attrs["xi"]
                msd = f["msd/value"][()]
            check(a is not None and equal(a.cycles["M"], cyc["M"]) and
                  equal(a.vanhove.attrs["xi"], xi) and equal(a.msd["value"], msd),
                  "job %d analysis.h5" % job.id)
            for k in demq.files.ANALYSIS_ONLY:
                check(equal(c[k], cyc[k]), "job %d %s %s, analysis.h5 %s"
                      % (job.id, k, c[k], cyc[k]))
            ok = np.isfinite(cyc["dx2"])
            check(equal(c["dx2"][ok], cyc["dx2"][ok]) and ok.sum() == T - 1,
                  "job %d dx2 of the trajectory and of analysis.h5 (bit for bit)" % job.id)
            check(len(a.d2min) == (1 if job.sp["hires_cycles"] else 0), "job %d d2min %s"
                  % (job.id, list(a.d2min)))
        elif os.path.exists(job.fn("analysis-cycles.csv")):  # the one whose .h5 was moved
            with h5py.File(saved_h5, "r") as f:
                cyc = {k: f["cycles"][k][()] for k in f["cycles"]}
            for k in ("M", "alpha2", "p_dx_gt3", "dx2_s15"):
                check(equal(c[k], cyc[k]), "job %d %s from the CSV %s, the .h5 had %s"
                      % (job.id, k, c[k], cyc[k]))
            check(a is None, "job %d: analysis() without analysis.h5" % job.id)
        else:
            check("M" not in c and a is None, "job %d: no analysis columns" % job.id)
        check("M" not in job.cycles(analysis=False), "job %d analysis=False" % job.id)
    check(n_traj >= 3, "jobs with trajectories: %d" % n_traj)


def check_sweep_tables(project):
    for name in project.sweeps():
        sub = project.sweep(name)
        jobs = [j for j in sub.find_jobs() if j.has_trajectory()]
        t = sub.cycles()
        check(len(t) == sum(len(j.cycles()) for j in jobs), "sweep %s: %d rows" % (name, len(t)))
        for j in jobs:
            rows = t["job_id"] == j.id
            c = j.cycles()
            check(equal(t["phi"][rows], c["phi"]) and equal(t["pressure"][rows], c["pressure"])
                  and set(t["mu"][rows]) == {j.sp.mu} and set(t["key"][rows]) == {j.key}
                  and set(t["target_pressure"][rows]) == {j.sp.pressure},
                  "sweep %s job %d rows" % (name, j.id))
            if "M" in t and "M" not in c:
                check(np.isnan(t["M"][rows]).all(), "sweep %s job %d: M NaN" % (name, j.id))
        check(len(project.cycles(sweep=name, state="held")) == 0, "held jobs have no cycles")
    # sweep.h5 where demq analyze --sweep puts it: phi_0 is each point's phi at t_w = 0
    s = project.sweep_analysis("fig2")
    for mu, g, phi0, n in zip(s.points["mu"], s.points["gamma"], s.points["phi_0"],
                              s.points["n_jobs"]):
        jobs = project.find_jobs(sweep="fig2", mu=mu, gamma=g)
        mean = np.mean([j.cycles()["phi"][0] for j in jobs])
        check(n == len(jobs) and phi0 == mean, "sweep fig2 point (%g, %g): phi_0 %r n %d, "
              "jobs %r %d" % (mu, g, phi0, n, mean, len(jobs)))
    check(len(s.points) == 2 and len(s.state) == 2 and "gamma_opt" in s.state,
          "sweep fig2: %d points, %d state rows" % (len(s.points), len(s.state)))
    check(demq.read_sweep(os.path.dirname(s.path)).points.columns == s.points.columns,
          "read_sweep(dir)")


def check_frames_and_errors(project, state):
    job = project.find_jobs(state="succeeded")[0]
    try:
        import pandas  # noqa: F401
        has_pandas = True
    except ImportError:
        has_pandas = False
    if has_pandas:
        df = job.cycles(frame=True)
        check(list(df.columns) == job.cycles().columns and equal(df["phi"].to_numpy(),
                                                                 job.cycles()["phi"]),
              "cycles(frame=True)")
        check(len(project.table(frame=True)) == len(project), "table(frame=True)")
    else:
        try:
            job.cycles(frame=True)
            check(False, "frame=True without pandas did not raise")
        except ImportError as e:
            check("python3-pandas" in str(e), "ImportError message: %s" % e)
    print("pandas: %s" % ("installed, DataFrames checked" if has_pandas else
                          "absent, its ImportError checked"))
    check(raises(lambda: demq.open(state + "/nope"), "no state directory"), "open(nope)")
    check(raises(lambda: demq.open(os.path.dirname(state)), "not a demq state directory"),
          "open(not a state dir)")
    check(raises(lambda: demq.open(state, sweep="nope"), "its sweeps: b, c, fig2"), "sweep nope")
    check(raises(lambda: project.find_jobs(colour=1), "cannot filter on 'colour'"), "colour")
    check(raises(lambda: project.find_jobs(state="bogus"), "no state 'bogus'"), "bad state")
    check(raises(lambda: project.job(999), "no job '999'"), "job 999")
    check(project.job(job.key[:6]).id == job.id and project.job(job.id).key == job.key,
          "job by key prefix and id")
    check(raises(lambda: project.sweep("b").job(project.find_jobs(sweep="c")[0].id),
                 "in sweep 'b'"), "job of another sweep")
    check(raises(lambda: project.sweep_analysis("b"), "no sweep analysis"), "no sweep.h5")
    check(raises(lambda: project.sweep_analysis(), "which sweep"), "sweep_analysis()")


def main():
    state, demq_bin, saved = sys.argv[1:4]
    ans = api_answers(state, demq_bin, saved)
    project = demq.open(state)
    check_jobs(project, ans)
    check_cycles(project, os.path.join(os.path.dirname(saved), "moved-analysis.h5"))
    check_sweep_tables(project)
    check_frames_and_errors(project, state)
    print("%d passed, %d failed" % (passed, failed))
    sys.exit(1 if failed else 0)


main()
