#!/usr/bin/env bash
# slurm_sweep.sh - demqd --executor slurm against a real one-node cluster (slurm-local):
# (1) a sweep of 12 jobs finishes, one sbatch and one Slurm job per job, and every trajectory
# is byte-identical to the same job run alone with `demq-engine run`; /v1/status shows the
# executor and that Slurm answers, the list filters by executor; (2) hold, release, cancel and
# retry of a job running in Slurm (scancel: the engine checkpoints, exit 75), and cancel of one
# still pending in Slurm; (3) a job whose directory another engine holds: its attempt exits 69,
# the daemon queues it again after a backoff without a failure, and once the other engine is
# gone it finishes with the bytes of the job alone; (4) a bad --slurm-partition: a clear
# last_error from sbatch's stderr, no failure counted, sbatch backed off (calls counted by a
# wrapper on PATH: doubling gaps, no busy loop), /v1/status says why.
# usage: slurm_sweep.sh DEMQD DEMQ_ENGINE PACKING SCRIPTS_DIR
set -uo pipefail
. "$(dirname "$0")/lib.sh"
. "$(dirname "$0")/slurm_lib.sh"

# sbatch on PATH notes each call (its time), then runs the real one
real_sbatch=$(command -v sbatch)
mkdir -p "$work/bin"
printf '#!/bin/sh\ndate +%%s.%%N >>"%s/sbatch.calls"\nexec "%s" "$@"\n' "$work" "$real_sbatch" \
  >"$work/bin/sbatch"
chmod +x "$work/bin/sbatch"
export PATH=$work/bin:$PATH
n_sbatch() { wc -l <"$work/sbatch.calls" 2>/dev/null || echo 0; }

start_cluster
start_daemon --slurm-max-jobs 12

phase "a sweep of 12 jobs through Slurm, each against the job run alone"
expect 0 "" -- dq req POST /v1/sweeps '{"name":"sw","mu":[0.1,0.5],"gamma":[0.02,0.05],
  "seeds":[1,2,3],"cycles":3,'"$common"'}'
check grep -q '"jobs":12,"created":12' out.txt
check dq wait /v1/summary 'j["sweeps"]["sw"]["succeeded"] == 12' 400
keys=$(dq get '/v1/jobs?sweep=sw' '[x["key"] for x in j["jobs"]]')
eq "sbatch calls for 12 jobs" "$(n_sbatch)" 12
for k in $keys; do
  eq "job $k: attempt, executor, Slurm state, node, outcome" \
    "$(job "$k" '[(a["n"], a["executor"], a["slurm"]["state"], a["slurm"]["node"], a["outcome"], a["exit_status"], a["slurm"]["job_name"] == "demq-" + j["job"]["key"] + "-1") for a in j["job"]["attempts_list"]]')" \
    "(1, 'slurm', 'COMPLETED', 'localhost', 'succeeded', 0, True)" # one attempt: one tuple
  check [ "$(job "$k" 'j["job"]["progress"]["state"]')" = finished ]
  check grep -q '"state": "exited"' "$state/jobs/$k/slurm/attempt-1.json"
  check same_as_alone "$k" 3
done
set -- $keys
if same_traj "$state/jobs/$1" "$state/jobs/${12}" >/dev/null; then bad "cannot tell jobs apart"; else ok; fi
eq "Slurm job ids, all different" "$(db "SELECT count(DISTINCT slurm_job_id) FROM attempts")" 12
check dq get /v1/status 'j["executor"] == "slurm" and j["slurm"]["reachable"] is True and j["slurm"]["in_slurm"] == 0 or exit(1)'
"$(dirname "$demqd")/../client/demq" --socket "$sock" daemon status >status.txt
check grep -q "^  executor slurm, jobs in Slurm at most 12, running 0$" status.txt
check grep -q "^  slurm: answers, 0 demq jobs in it, partition (default), time limit" status.txt
check grep -qx "  jobs root $state/jobs" status.txt
eq "jobs listed with executor=slurm" "$(dq get '/v1/jobs?executor=slurm&limit=1000' 'len(j["jobs"])')" 12
eq "jobs listed with executor=local" "$(dq get '/v1/jobs?executor=local' 'len(j["jobs"])')" 0
# the client: ls filters by executor and shows the Slurm columns, show names the Slurm job
demq=$(dirname "$demqd")/../client/demq
set -- $keys
sid=$(db "SELECT slurm_job_id FROM attempts a JOIN jobs j ON j.id = a.job_id WHERE j.key = '$1'")
eq "demq ls --executor slurm" "$("$demq" --socket "$sock" ls --executor slurm --format id | tail -n +2 | wc -l)" 12
eq "demq ls --executor local" "$("$demq" --socket "$sock" ls --executor local --format id | tail -n 1)" "(no jobs)"
"$demq" --socket "$sock" ls --format id,slurm,node,executor >ls.txt
check grep -Eq "^ +[0-9]+ +$sid  localhost +slurm$" ls.txt
"$demq" --socket "$sock" show "$1" >show.txt
check grep -q "attempt 1: succeeded (Slurm job $sid on localhost, COMPLETED, exit 0), from the start" show.txt
check grep -q "engine $("$engine" --version | awk '{print $2}')  executor slurm" show.txt
check grep -qx "  directory $state/jobs/$1" show.txt
expect 2 "'local' or 'slurm'" -- "$demq" --socket "$sock" ls --executor pbs

phase "hold, release, cancel and retry of a job running in Slurm"
k=$(submit '{"mu":0.2,"gamma":0.05,"seed":4,"cycles":2000,'"$common"'}')
running_at() { job "$k" '(j["job"]["slurm"] or {}).get("state") == "RUNNING" and j["job"]["attempts"] == '"$1"' and (j["job"]["progress"] or {}).get("cycle", 0) >= 2 or exit(1)' >/dev/null; }
check wait_for 120 running_at 1
expect 0 "" -- dq req POST "/v1/jobs/$k/hold"
check dq wait "/v1/jobs/$k" 'j["job"]["state"] == "held"' 60
eq "held: the attempt" "$(job "$k" '(j["job"]["attempts_list"][-1]["outcome"], j["job"]["attempts_list"][-1]["exit_status"], j["job"]["slurm"]["state"], j["job"]["failures"])')" \
  "checkpointed 75 CANCELLED 0"
check grep -q '"forwarded": \["TERM"' "$state/jobs/$k/slurm/attempt-1.json"
expect 0 "" -- dq req POST "/v1/jobs/$k/release"
check wait_for 120 running_at 2
check job "$k" 'j["job"]["attempts_list"][-1]["resumed_from_step"] > 0 or exit(1)'
expect 0 "" -- dq req POST "/v1/jobs/$k/cancel"
check dq wait "/v1/jobs/$k" 'j["job"]["state"] == "cancelled"' 60
expect 0 "" -- dq req POST "/v1/jobs/$k/retry"
check wait_for 120 running_at 3
# two more that fill the node's two cores: the third waits in Slurm, and is cancelled there
k2=$(submit '{"mu":0.2,"gamma":0.05,"seed":5,"cycles":2000,'"$common"'}')
k3=$(submit '{"mu":0.2,"gamma":0.05,"seed":6,"cycles":2000,'"$common"'}')
check dq wait "/v1/jobs/$k3" '(j["job"]["slurm"] or {}).get("state") == "PENDING"' 60
expect 0 "" -- dq req POST "/v1/jobs/$k3/cancel"
check dq wait "/v1/jobs/$k3" 'j["job"]["state"] == "cancelled"' 30
eq "cancelled while pending in Slurm" "$(job "$k3" '(j["job"]["attempts_list"][-1]["outcome"], j["job"]["slurm"]["state"], j["job"]["failures"])')" \
  "cancelled CANCELLED 0"
check [ ! -e "$state/jobs/$k3/slurm/attempt-1.json" ] # it never ran
for x in "$k" "$k2"; do expect 0 "" -- dq req POST "/v1/jobs/$x/cancel"; done
check dq wait "/v1/jobs?state=running" 'len(j["jobs"]) == 0' 60

phase "a job directory another engine holds: exit 69, queued again without a failure"
# (100 cycles, about 5 s: the other engine must still run when it is stopped below; 30 cycles
# could end before, under load)
k=$(submit '{"mu":0.3,"gamma":0.05,"seed":1,"cycles":100,'"$common"'}')
expect 0 "" -- dq req POST "/v1/jobs/$k/hold"
check dq wait "/v1/jobs/$k" 'j["job"]["state"] == "held"' 60
"$engine" run --job-dir "$state/jobs/$k" --mu 0.3 --gamma 0.05 --seed 1 --n 256 \
  --inertial-number 0.01 --cycles 100 --packing "$packing" --checkpoint-min-wall 0 \
  >other.out 2>other.err &
other=$!
check wait_for 60 grep -q "\"pid\": $other," "$state/jobs/$k/lock"
kill -STOP "$other" # it holds the lock and does nothing
expect 0 "" -- dq req POST "/v1/jobs/$k/release"
check dq wait "/v1/jobs/$k" 'any(a["outcome"] == "locked" for a in j["job"]["attempts_list"])' 120
eq "the locked attempt" "$(job "$k" '[(a["exit_status"], j["job"]["failures"]) for a in j["job"]["attempts_list"] if a["outcome"] == "locked"][0]')" \
  "69 0"
check job "$k" '"in use by another engine" in j["job"]["last_error"] or exit(1)'
check grep -q "is in use by another demq-engine ({\"host\": \"$(hostname)\", \"pid\": $other," \
  "$state/jobs/$k/attempts/"*.log
kill -CONT "$other"
kill -TERM "$other" # it checkpoints and exits 75: the lock is free
wait "$other"
eq "the other engine's status" "$?" 75
check dq wait "/v1/jobs/$k" 'j["job"]["state"] == "succeeded"' 240
eq "failures of the locked job" "$(job "$k" 'j["job"]["failures"]')" 0
check same_as_alone "$k" 100
stop_daemon

phase "a bad --slurm-partition: last_error from sbatch, backoff, no busy loop"
state=$work/s2 sock=$work/s2/demqd.sock
: >"$work/sbatch.calls"
start_daemon --slurm-partition nope
k=$(submit '{"mu":0.1,"gamma":0.05,"seed":9,"cycles":3,'"$common"'}')
k2=$(submit '{"mu":0.1,"gamma":0.05,"seed":10,"cycles":3,'"$common"'}')
check dq wait "/v1/jobs/$k" '"invalid partition" in (j["job"]["last_error"] or "").lower()' 60
job "$k" 'j["job"]["last_error"]'
t0=$SECONDS
n0=$(n_sbatch)
sleep_until() { [ "$SECONDS" -ge $((t0 + 12)) ]; }
wait_for 20 sleep_until
n1=$(n_sbatch)
echo "  sbatch calls: $n0 before, $n1 after 12 s more: $(tr '\n' ' ' <"$work/sbatch.calls")"
# the backoff doubles from --retry-backoff 1: 1, 2, 4, 8 s: at most 5 calls in 13 s, not hundreds
check [ "$n1" -le 5 ]
"$py" -c 'import sys
t = [float(x) for x in open(sys.argv[1])]
gaps = [b - a for a, b in zip(t, t[1:])]
print("  gaps between sbatch calls:", " ".join("%.2f" % g for g in gaps))
sys.exit(0 if len(gaps) >= 2 and all(b > 1.5 * a for a, b in zip(gaps, gaps[1:])) and gaps[0] > 0.8 else 1)' \
  "$work/sbatch.calls"
check [ $? -eq 0 ]
eq "state, failures, outcome" "$(job "$k" '(j["job"]["state"], j["job"]["failures"], j["job"]["attempts_list"][0]["outcome"], j["job"]["next_eligible"] > 0)')" \
  "queued 0 submit-error True"
check dq get /v1/status '"invalid partition" in j["slurm"]["sbatch_error"].lower() and j["slurm"]["sbatch_backoff_until"] > 0 and j["slurm"]["partition"] == "nope" or exit(1)'
check grep -qi "^  sbatch failed: .*invalid partition" <("$(dirname "$demqd")/../client/demq" --socket "$sock" daemon status)
check [ "$(job "$k2" 'j["job"]["state"]')" = queued ]
stop_daemon
summary
