#!/usr/bin/env bash
# The local executor's exits: a worker SIGKILLed mid-run is retried after a backoff, resumes
# from its checkpoint and finishes with the same trajectory as the job run alone (two attempts
# recorded); cancel and hold of a running job (SIGTERM: the worker checkpoints, exits 75) and
# release (resumes, same bytes); exit 65 fails without a retry; a job that keeps crashing
# (exit 66: its packing went missing after submission) fails after --max-attempts, and retry
# starts it again; a worker that does not answer SIGTERM (stopped) is SIGKILLed after --grace.
# usage: daemon_kill_worker.sh DEMQD DEMQ_ENGINE PACKING
set -uo pipefail
. "$(dirname "$0")/lib.sh"
. "$(dirname "$0")/daemon_lib.sh"

start_daemon --workers 2 --retry-backoff 0.2 --max-attempts 3 --grace 10 --progress-interval 0.1
# submit JSON: the job's key
submit() {
  dq req POST /v1/jobs "$1" >sub.txt || { bad "submit $1: $(cat sub.txt)"; return 1; }
  "$py" -c 'import json,sys; print(json.loads(sys.stdin.read().split(" ",1)[1])["job"]["key"])' <sub.txt
}
job() { dq get "/v1/jobs/$1" "$2"; }
common='"n":256,"inertial_number":0.01,"packing":"'"$packing"'"'
# run_alone DIR CYCLES MU: the reference run
run_alone() {
  expect 0 "" -- "$engine" run --job-dir "$1" --mu "$3" --gamma 0.05 --seed 1 --n 256 \
    --inertial-number 0.01 --cycles "$2" --packing "$packing"
}

echo "== SIGKILL a worker mid-run =="
a=$(submit '{"mu":0.1,"gamma":0.05,"seed":1,"cycles":40,'"$common"'}')
check dq wait "/v1/jobs/$a" '(j["job"]["progress"] or {}).get("cycle", 0) >= 3' 120
pid=$(job "$a" 'j["job"]["attempts_list"][0]["pid"]')
check grep -q "demq-engine" "/proc/$pid/cmdline"
kill -KILL "$pid"
check dq wait "/v1/jobs/$a" 'j["job"]["state"] == "succeeded"' 180
job "$a" '[(x["n"], x["outcome"], x["exit_status"], x["term_signal"], x["resumed_from_step"]) for x in j["job"]["attempts_list"]]'
check [ "$(job "$a" 'len(j["job"]["attempts_list"]), j["job"]["failures"], j["job"]["attempts"]')" = "2 1 2" ]
check [ "$(job "$a" 'repr([(x["outcome"], x["term_signal"]) for x in j["job"]["attempts_list"]][0])')" = "('crashed', 9)" ]
check [ "$(job "$a" 'j["job"]["attempts_list"][1]["resumed_from_step"] > 0, j["job"]["attempts_list"][1]["outcome"]')" = "True succeeded" ]
check grep -q "resuming from" "$state/jobs/$a/attempts/2.log"
run_alone alone-a 40 0.1
check same_traj "$state/jobs/$a" alone-a

echo "== cancel, hold and release of running jobs =="
b=$(submit '{"mu":0.2,"gamma":0.05,"seed":1,"cycles":2000,'"$common"'}')
c=$(submit '{"mu":0.3,"gamma":0.05,"seed":1,"cycles":30,'"$common"'}')
check dq wait "/v1/jobs/$b" '(j["job"]["progress"] or {}).get("cycle", 0) >= 1' 120
check dq wait "/v1/jobs/$c" '(j["job"]["progress"] or {}).get("cycle", 0) >= 2' 120
pb=$(job "$b" 'j["job"]["attempts_list"][0]["pid"]')
check dq req POST "/v1/jobs/$b/cancel" >/dev/null
check dq req POST "/v1/jobs/$c/hold" >/dev/null
check dq wait "/v1/jobs/$b" 'j["job"]["state"] == "cancelled"' 60
check dq wait "/v1/jobs/$c" 'j["job"]["state"] == "held"' 60
check pids_gone "$pb"
check [ "$(job "$b" 'repr([(x["outcome"], x["exit_status"]) for x in j["job"]["attempts_list"]])')" = "[('checkpointed', 75)]" ]
check [ "$(job "$c" 'j["job"]["failures"], j["job"]["attempts_list"][0]["exit_status"]')" = "0 75" ]
check dq req POST "/v1/jobs/$c/release" >/dev/null
check dq wait "/v1/jobs/$c" 'j["job"]["state"] == "succeeded"' 180
check [ "$(job "$c" 'len(j["job"]["attempts_list"]), j["job"]["attempts_list"][1]["resumed_from_step"] > 0')" = "2 True" ]
run_alone alone-c 30 0.3
check same_traj "$state/jobs/$c" alone-c
# the comparison can fail: different jobs, different trajectories
if same_traj alone-a alone-c >/dev/null; then bad "cannot tell jobs apart"; else ok; fi

echo "== exit 65: failed, no retry; exit 66 every time: failed after 3 attempts =="
# a packing the daemon can read but the engine finds malformed: the job is wrong, not unlucky
printf 'not a packing\n' >"$work/junk.h5"
d=$(submit '{"mu":0.1,"gamma":0.05,"seed":1,"cycles":3,"n":256,"inertial_number":0.01,"packing":"'"$work/junk.h5"'"}')
check dq wait "/v1/jobs/$d" 'j["job"]["state"] == "failed"' 60
check [ "$(job "$d" 'j["job"]["attempts"], j["job"]["attempts_list"][0]["exit_status"]')" = "1 65" ]
check grep -q "junk.h5" "$state/jobs/$d/attempts/1.log"
# the daemon refuses a packing missing at submission (daemon_cli); one that goes missing while
# its job is queued: both workers busy, submit, remove the file, free the workers
cp "$packing" "$work/missing.h5"
g1=$(submit '{"mu":0.7,"gamma":0.05,"seed":1,"cycles":2000,'"$common"'}')
g2=$(submit '{"mu":0.8,"gamma":0.05,"seed":1,"cycles":2000,'"$common"'}')
check dq wait "/v1/jobs/$g1" 'j["job"]["state"] == "running"' 60
check dq wait "/v1/jobs/$g2" 'j["job"]["state"] == "running"' 60
e=$(submit '{"mu":0.1,"gamma":0.05,"seed":1,"cycles":3,"n":256,"inertial_number":0.01,"packing":"'"$work/missing.h5"'"}')
check [ "$(job "$e" 'j["job"]["state"]')" = queued ]
rm "$work/missing.h5"
check dq req POST "/v1/jobs/$g1/cancel" >/dev/null
check dq req POST "/v1/jobs/$g2/cancel" >/dev/null
check dq wait "/v1/jobs/$e" 'j["job"]["state"] == "failed"' 60
check [ "$(job "$e" 'j["job"]["attempts"], j["job"]["failures"], [x["exit_status"] for x in j["job"]["attempts_list"]]')" = "3 3 [66, 66, 66]" ]
check [ "$(job "$e" 'j["job"]["last_error"]')" = "worker exited 66" ]
# retry: a new round of attempts (the packing exists now)
cp "$packing" "$work/missing.h5"
check dq req POST "/v1/jobs/$e/retry" >/dev/null
check dq wait "/v1/jobs/$e" 'j["job"]["state"] == "succeeded"' 60
check [ "$(job "$e" 'j["job"]["attempts"], j["job"]["failures"]')" = "4 0" ]
stop_daemon

echo "== cancel of a worker that does not answer SIGTERM: SIGKILL after --grace =="
start_daemon --workers 2 --grace 1 --progress-interval 0.1
f=$(submit '{"mu":0.6,"gamma":0.05,"seed":1,"cycles":2000,'"$common"'}')
check dq wait "/v1/jobs/$f" 'j["job"]["state"] == "running" and j["job"]["attempts_list"][-1]["pid"]' 60
pf=$(job "$f" 'j["job"]["attempts_list"][-1]["pid"]')
kill -STOP "$pf"
check dq req POST "/v1/jobs/$f/cancel" >/dev/null
check dq wait "/v1/jobs/$f" 'j["job"]["state"] == "cancelled"' 60
check [ "$(job "$f" 'repr([(x["outcome"], x["term_signal"]) for x in j["job"]["attempts_list"]])')" = "[('crashed', 9)]" ]
check [ "$(job "$f" 'j["job"]["failures"]')" = 0 ]
check grep -q "no exit 1 s after SIGTERM: SIGKILL" "$work/demqd.err"
stop_daemon
summary
