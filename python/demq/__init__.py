"""demq: read a demq state directory from Python (docs/python.md).

    import demq
    project = demq.open("demq-state")                  # or demq.open("demq-state", sweep="fig2")
    for job in project.find_jobs(mu=0.1, state="succeeded"):
        print(job.sp.gamma, job.cycles()["phi"])       # phi(t_w), t_w = 0, 1, ...
    table = project.cycles(sweep="fig2")               # every job's cycles in one table

Jobs, parameters and states come from the daemon's queue (demq.db, opened read-only); per-cycle
observables from each job's trajectory (traj/, H5MD) and analysis.h5; sweep results from
sweep.h5. Answers are numpy arrays in demq.Table objects, or pandas DataFrames with
frame=True (pandas optional). Only reads: never writes a file, never talks to the daemon.
"""
from .files import Analysis, Group, SweepAnalysis, Trajectory, read_analysis_csv
from .project import Job, Project, Statepoint
from .queue import DemqError
from .table import Table

__version__ = "0.1.0"
__all__ = ["open", "Project", "Job", "Statepoint", "Table", "Trajectory", "Analysis",
           "SweepAnalysis", "Group", "DemqError", "read_trajectory", "read_analysis",
           "read_sweep", "read_analysis_csv"]


def open(path, sweep=None):  # noqa: A001 (demq.open, as signac.get_project)
    """The Project of a state directory (where demqd ran: demq.db and jobs/), or, with
    sweep=NAME, of one of its sweeps."""
    return Project(path, sweep)


def read_trajectory(job_dir):
    """The stroboscopic trajectory of a job directory (no queue needed)."""
    return Trajectory(job_dir)


def read_analysis(path):
    """An analysis.h5 file, or the one in a job directory."""
    if path.endswith(".h5"):
        return Analysis(path)
    return Analysis(path.rstrip("/") + "/analysis.h5")


def read_sweep(path):
    """A sweep.h5 file (demq-engine analyze-sweep), or the one in its output directory."""
    if path.endswith(".h5"):
        return SweepAnalysis(path)
    return SweepAnalysis(path.rstrip("/") + "/sweep.h5")
