#!/usr/bin/env bash
# Recovery. (1) SIGKILL the daemon mid-sweep: its workers die with it (PR_SET_PDEATHSIG), the
# database still says running; a new daemon requeues them, every job finishes, no job ever has
# two attempts at once, none is lost, every trajectory is the same as the job run alone.
# (2) SIGTERM: the running worker checkpoints (exit 75), its job is queued again, exit 0.
# (3) A worker of a previous daemon still alive at start (made by hand: an engine started by
# this script, recorded as the running attempt): the new daemon stops it with SIGTERM (it
# checkpoints, exits 75), then runs the job itself from that checkpoint. (4) A second signal
# while draining: SIGKILL to the workers, jobs queued, no failure counted.
# usage: daemon_recovery.sh DEMQD DEMQ_ENGINE PACKING
set -uo pipefail
. "$(dirname "$0")/lib.sh"
. "$(dirname "$0")/daemon_lib.sh"

db() { "$py" -c 'import sqlite3,sys; c=sqlite3.connect(sys.argv[1]); r=c.execute(sys.argv[2]).fetchall(); c.commit(); print(" ".join(str(x) for row in r for x in row))' "$state/demq.db" "$1"; }
opts=(--workers 2 --retry-backoff 0.2 --grace 10 --progress-interval 0.1)

echo "== SIGKILL the daemon mid-sweep =="
start_daemon "${opts[@]}"
expect 0 "" -- dq req POST /v1/sweeps '{"name":"rk","mu":[0.1,0.8],"gamma":[0.03,0.06],
  "seeds":[1],"n":256,"inertial_number":0.01,"cycles":100,"packing":"'"$packing"'"}'
check dq wait '/v1/jobs?state=running' 'len(j["jobs"]) == 2 and all((x["progress"] or {}).get("cycle", 0) >= 3 for x in j["jobs"])' 120
running=$(dq get '/v1/jobs?state=running' '[x["key"] for x in j["jobs"]]')
pids=$(for k in $running; do dq get "/v1/jobs/$k" 'j["job"]["attempts_list"][-1]["pid"]'; done)
echo "  workers: $(echo $pids) of jobs $running"
kill -KILL "$dpid"
wait "$dpid" 2>/dev/null
dpid=
check pids_gone $pids
# they were killed, not left to finish unsupervised (about 5 s of work were left: a worker
# that outlived the daemon would have written result.json by the time it is gone; with 30
# cycles, 1.4 s were left, and under load a job could finish before the SIGKILL)
for k in $running; do check [ ! -e "$state/jobs/$k/result.json" ]; done
check [ "$(db "SELECT count(*) FROM jobs WHERE state = 'running'")" = 2 ]
start_daemon "${opts[@]}"
check grep -q "recovery: job .* requeued" "$work/demqd.err"
check dq wait /v1/summary 'j["sweeps"]["rk"]["succeeded"] == 4' 240
# per job: attempts one after another, never two at once; the killed ones 'lost', no failure,
# resumed from a checkpoint (the kill may land in a job just started: its checkpoint of step 0)
check [ "$(db "SELECT count(*) FROM attempts a JOIN attempts b ON a.job_id = b.job_id AND b.n = a.n + 1 WHERE b.started_at < a.ended_at")" = 0 ]
db "SELECT job_id, n, outcome, resumed_from_step, exit_status FROM attempts ORDER BY job_id, n"
check [ "$(db "SELECT count(*) FROM attempts WHERE outcome = 'lost'")" = 2 ]
check [ "$(db "SELECT count(*) FROM attempts WHERE ended_at IS NULL")" = 0 ]
check [ "$(db "SELECT sum(failures), count(*) FROM jobs")" = "0 4" ]
check [ "$(db "SELECT count(*) FROM attempts a JOIN attempts b ON a.job_id = b.job_id AND b.n = 2 AND a.n = 1 WHERE a.outcome = 'lost' AND b.resumed_from_step IS NOT NULL")" = 2 ]
for k in $(dq get '/v1/jobs?sweep=rk' '[x["key"] for x in j["jobs"]]'); do
  read -r mu gamma < <(dq get "/v1/jobs/$k" 'repr(j["job"]["mu"]), repr(j["job"]["gamma"])')
  expect 0 "" -- "$engine" run --job-dir "alone-$k" --mu "$mu" --gamma "$gamma" --seed 1 --n 256 \
    --inertial-number 0.01 --cycles 100 --packing "$packing"
  check same_traj "$state/jobs/$k" "alone-$k"
done

echo "== SIGTERM: workers checkpoint, jobs return to queued, exit 0 =="
dq req POST /v1/jobs '{"mu":0.2,"gamma":0.05,"seed":1,"n":256,"inertial_number":0.01,"cycles":2000,"packing":"'"$packing"'"}' >sub.txt
key=$("$py" -c 'import json,sys; print(json.loads(sys.stdin.read().split(" ",1)[1])["job"]["key"])' <sub.txt)
check dq wait "/v1/jobs/$key" '(j["job"]["progress"] or {}).get("cycle", 0) >= 2' 120
wpid=$(dq get "/v1/jobs/$key" 'j["job"]["attempts_list"][-1]["pid"]')
stop_daemon
check pids_gone "$wpid"
check [ "$(db "SELECT state, attempts, failures FROM jobs WHERE key = '$key'")" = "queued 1 0" ]
check [ "$(db "SELECT outcome, exit_status FROM attempts WHERE n = 1 AND job_id = (SELECT id FROM jobs WHERE key = '$key')")" = "checkpointed 75" ]

echo "== a live worker of a previous daemon is stopped (SIGTERM), then the job resumes here =="
"$engine" run --job-dir "$state/jobs/$key" --progress-interval 0.1 >old.log 2>&1 &
epid=$!
for _ in $(seq 100); do grep -q '"state":"running"' "$state/jobs/$key/progress" 2>/dev/null && break; sleep 0.1; done
db "UPDATE jobs SET state = 'running', attempts = 2 WHERE key = '$key'" >/dev/null
db "INSERT INTO attempts (job_id, n, started_at, pid, host) SELECT id, 2, $(date +%s), $epid, '$(hostname)' FROM jobs WHERE key = '$key'" >/dev/null
start_daemon "${opts[@]}"
wait "$epid"
check [ "$?" = 75 ] # it checkpointed on the daemon's SIGTERM
check grep -q "still running: SIGTERM" "$work/demqd.err"
check dq wait "/v1/jobs/$key" 'j["job"]["state"] == "running" and len(j["job"]["attempts_list"]) == 3' 60
check [ "$(db "SELECT outcome FROM attempts WHERE n = 2 AND job_id = (SELECT id FROM jobs WHERE key = '$key')")" = lost ]
check [ "$(dq get "/v1/jobs/$key" 'j["job"]["attempts_list"][2]["resumed_from_step"] > 0')" = True ]
check dq req POST "/v1/jobs/$key/cancel" >/dev/null
check dq wait "/v1/jobs/$key" 'j["job"]["state"] == "cancelled"' 60
stop_daemon

echo "== a second signal kills the workers at once =="
start_daemon "${opts[@]}" --grace 3600
check dq req POST "/v1/jobs/$key/retry" >/dev/null
check dq wait "/v1/jobs/$key" 'len(j["job"]["attempts_list"]) == 4 and j["job"]["attempts_list"][-1]["pid"]' 60
wpid=$(dq get "/v1/jobs/$key" 'j["job"]["attempts_list"][-1]["pid"]')
kill -STOP "$wpid" # it cannot answer the SIGTERM: only the second signal's SIGKILL ends it
kill -TERM "$dpid"
for _ in $(seq 100); do grep -q "signal 15: stopping 1 worker" "$work/demqd.err" && break; sleep 0.1; done
kill -INT "$dpid"
wait "$dpid"
check [ "$?" = 0 ]
dpid=
check [ "$(db "SELECT outcome, term_signal FROM attempts WHERE n = 4 AND job_id = (SELECT id FROM jobs WHERE key = '$key')")" = "crashed 9" ]
check [ "$(db "SELECT state, failures FROM jobs WHERE key = '$key'")" = "queued 0" ]
summary
