#!/usr/bin/env bash
# slurm_restart.sh - the daemon and the controller going away mid-sweep, through demqd
# --executor slurm on a real one-node cluster: (1) demqd SIGKILLed: its Slurm jobs run on
# (one finishes while no daemon is there), a new demqd adopts them (no new attempt for a job
# that is still in Slurm), a second engine on an adopted job's directory is refused by the lock
# while the adopted one runs, no engine ever ran twice at once (every run record and the
# attempts' logs say so), none is lost, every trajectory is the one of the job alone;
# (2) slurmctld stopped for 30 s: the jobs stay running in the queue, /v1/status says Slurm
# does not answer and since when, the jobs say unknown, nothing is resubmitted (no attempt
# added, none ended) even as jobs end meanwhile, and all finish once it is back.
# usage: slurm_restart.sh DEMQD DEMQ_ENGINE PACKING SCRIPTS_DIR
set -uo pipefail
. "$(dirname "$0")/lib.sh"
. "$(dirname "$0")/slurm_lib.sh"

start_cluster
start_daemon --slurm-max-jobs 4

phase "demqd SIGKILLed mid-sweep, started again: its Slurm jobs adopted"
expect 0 "" -- dq req POST /v1/sweeps '{"name":"rk","mu":[0.1,0.5,0.9],"gamma":[0.05],
  "seeds":[1,2],"cycles":100,'"$common"'}'
two_running() {
  dq get '/v1/jobs?state=running' 'len([x for x in j["jobs"] if (x["slurm"] or {}).get("state") == "RUNNING" and (x["progress"] or {}).get("cycle", 0) >= 2]) == 2 or exit(1)' >/dev/null
}
check wait_for 180 two_running
in_slurm=$(db "SELECT a.slurm_job_name FROM attempts a WHERE a.ended_at IS NULL ORDER BY a.id")
echo "  in Slurm: $(echo $in_slurm)"
kill -KILL "$dpid"
wait "$dpid" 2>/dev/null
dpid=
n_attempts=$(db "SELECT count(*) FROM attempts")
# the jobs outlive the daemon: one of them finishes while there is none
finished_alone() { ls "$state"/jobs/*/result.json >/dev/null 2>&1; }
check wait_for 120 finished_alone
start_daemon --slurm-max-jobs 4
check grep -q "recovery: 4 attempt(s) in Slurm from a previous daemon: adopted" "$work/demqd.err"
# the lock: while an adopted engine runs, a second one on its directory is refused
adopted=$(db "SELECT j.key FROM jobs j JOIN attempts a ON a.job_id = j.id AND a.ended_at IS NULL")
# an engine runs it: the wrapper says so and the engine has opened the job (params.json is
# written under the lock; before that, a probe would be a new job without parameters)
running() { grep -q '"state": "running"' "$state/jobs/$1/slurm/attempt-1.json" 2>/dev/null && [ -f "$state/jobs/$1/params.json" ]; }
one_runs() {
  local k
  for k in $adopted; do running "$k" && return 0; done
  return 1
}
check wait_for 60 one_runs
probed=0
for k in $adopted; do
  running "$k" || continue
  # (harmless if the lock is free after all: it resumes and checkpoints at once, exit 75)
  "$engine" run --job-dir "$state/jobs/$k" --exit-after-steps 1 >probe.out 2>probe.err
  st=$?
  if [ "$st" = 69 ] && grep -q "in use by another demq-engine" probe.err; then
    probed=$((probed + 1))
  elif [ "$st" != 0 ] && [ "$st" != 75 ]; then # 0: it had just finished; 75: between runs
    bad "a second engine on adopted job $k: exit $st: $(cat probe.err)"
  fi
done
echo "  second engines refused by the lock: $probed"
check [ "$probed" -ge 1 ]
check dq wait /v1/summary 'j["sweeps"]["rk"]["succeeded"] == 6' 300
# nothing adopted was submitted again, nothing lost: one attempt per job, one run per attempt
eq "attempts per job" "$(db "SELECT group_concat(n) FROM (SELECT count(*) AS n FROM attempts GROUP BY job_id)")" "1,1,1,1,1,1"
eq "outcomes" "$(db "SELECT group_concat(outcome) FROM attempts")" \
  "succeeded,succeeded,succeeded,succeeded,succeeded,succeeded"
eq "attempts made before the kill, kept" \
  "$(db "SELECT count(*) FROM attempts WHERE slurm_job_name IN ('$(echo $in_slurm | sed "s/ /','/g")')")" "$n_attempts"
for k in $(dq get '/v1/jobs?sweep=rk' '[x["key"] for x in j["jobs"]]'); do
  eq "runs of job $k" "$(grep -c ': starting' "$state/jobs/$k/attempts/1.log")" 1
  check grep -q '"restart_count": 0,.*"status": 0' "$state/jobs/$k/slurm/attempt-1.json"
  check same_as_alone "$k" 100
done
check [ -z "$(grep -l 'in use by another' "$state"/jobs/*/attempts/*.log)" ]

phase "slurmctld stopped for 30 s mid-sweep"
expect 0 "" -- dq req POST /v1/sweeps '{"name":"ct","mu":[0.2,0.6],"gamma":[0.05],
  "seeds":[1,2],"cycles":60,'"$common"'}'
check wait_for 180 two_running
before=$(db "SELECT count(*), sum(ended_at IS NULL) FROM attempts")
kill -TERM "$(daemon_pid slurmctld)"
ctld_gone() { ! "$sl" status "$c" | grep -q "slurmctld: up"; }
check wait_for 30 ctld_gone
t_stop=$SECONDS
unknown() { dq get /v1/status 'j["slurm"]["reachable"] is False and j["slurm"]["unreachable_since"] > 0 or exit(1)' >/dev/null; }
check wait_for 20 unknown
dq get /v1/status 'j["slurm"]["message"]'
# for 30 s: every job still running in the queue and unknown, no attempt added or ended
n_bad=0
while [ $((SECONDS - t_stop)) -lt 30 ]; do
  [ "$(db "SELECT count(*), sum(ended_at IS NULL) FROM attempts")" = "$before" ] || n_bad=$((n_bad + 1))
  [ "$(dq get '/v1/jobs?sweep=ct' 'sum(x["state"] == "running" and "unknown_since" in x["slurm"] for x in j["jobs"])')" = 4 ] ||
    n_bad=$((n_bad + 1))
  sleep 1
done
eq "checks during the outage that found a change" "$n_bad" 0
echo "  jobs whose engine ended during the outage: $(ls "$state"/jobs/*/result.json | wc -l) of 10 results"
expect 0 "slurmctld up" -- "$sl" start "$c"
check dq wait /v1/status 'j["slurm"]["reachable"] is True' 60
check dq wait /v1/summary 'j["sweeps"]["ct"]["succeeded"] == 4' 300
eq "attempts after the outage (none resubmitted)" "$(db "SELECT count(*) FROM attempts")" \
  "$(echo "$before" | cut -d' ' -f1)"
for k in $(dq get '/v1/jobs?sweep=ct' '[x["key"] for x in j["jobs"]]'); do
  eq "attempts of job $k" "$(job "$k" 'len(j["job"]["attempts_list"])')" 1
  check same_as_alone "$k" 60
done
stop_daemon
summary
