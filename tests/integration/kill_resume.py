"""R2: SIGKILL a `demq-engine run` job at random moments, resuming it each time, until it
finishes. Half the kills are at random delays, the other half the moment a checkpoint or
trajectory file is being written (a .tmp file exists), so that kills land inside writes.
The delays are drawn from 0.05 to 1 times BUDGET / KILLS, where BUDGET is the job's wall time
uninterrupted (so the kills fit in the job however fast the engine runs).

usage: kill_resume.py ENGINE JOB_DIR KILLS SEED BUDGET_S -- RUN_ARGS...
Prints what it did; exit 0 if the job finished (result.json) after KILLS kills.
Plain python3 (no numpy): it only runs processes.
"""
import os
import random
import signal
import subprocess
import sys
import time


def tmp_exists(job):
    for sub in ("checkpoints", "traj"):
        try:
            for name in os.listdir(os.path.join(job, sub)):
                if name.endswith(".tmp"):
                    return True
        except FileNotFoundError:
            pass
    return False


def main():
    engine, job, kills, seed = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
    budget = float(sys.argv[5])
    args = sys.argv[sys.argv.index("--") + 1:]
    rng = random.Random(seed)
    done, in_write, attempts = 0, 0, 0
    while True:
        attempts += 1
        if attempts > 10 * kills + 20:
            print("kill_resume: no progress after %d attempts" % attempts)
            return 1
        p = subprocess.Popen([engine, "run", "--job-dir", job] + args,
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        if done >= kills:
            _, err = p.communicate()
            if p.returncode != 0:
                print("kill_resume: the last run failed (%d): %s" % (p.returncode, err.decode()))
                return 1
            break
        target = "write" if done % 2 else "delay"
        deadline = time.monotonic() + rng.uniform(0.05, 1.0) * budget / kills
        killed = False
        while p.poll() is None:
            now = time.monotonic()
            if (target == "delay" and now >= deadline) or (target == "write" and tmp_exists(job)):
                p.send_signal(signal.SIGKILL)
                killed = True
                break
            if target == "write" and now > deadline + 5.0:
                target = "delay"  # no write seen for a long while: kill anyway
        p.wait()
        err = p.stderr.read().decode()
        if killed and p.returncode == -signal.SIGKILL:
            done += 1
            in_write += target == "write"
        elif p.returncode == 0:
            print("kill_resume: the job finished before kill %d" % (done + 1))
            return 1
        elif not killed:
            print("kill_resume: run exited %d: %s" % (p.returncode, err))
            return 1
    print("kill_resume: %d kills (%d while a file was being written), %d processes, finished"
          % (done, in_write, attempts))
    return 0 if os.path.exists(os.path.join(job, "result.json")) else 1


sys.exit(main())
