#!/usr/bin/env bash
# slurm_local.sh SCRIPTS_DIR - scripts/slurm-local and the batch wrapper scripts/demq-slurm-job
# against a real one-node cluster (munged, slurmctld, slurmd) in a /tmp directory on a port
# of its own, always stopped at the end. The engine is a stand-in (slurm_fake_engine.sh) with
# the real exit protocol: each job checks how Slurm and the wrapper's record report one ending
# (schema/slurm.md). Needs root and Debian's slurm-wlm and munge (scripts/install-deps).
here=$(cd "$(dirname "$0")" && pwd)
source "$here/lib.sh"
scripts=$(cd "${1:?usage: slurm_local.sh SCRIPTS_DIR}" && pwd)
sl=$scripts/slurm-local
wrapper=$scripts/demq-slurm-job
fake=$here/slurm_fake_engine.sh
py=/usr/bin/python3
work=$(mktemp -d /tmp/dq.XXXXXX)
c=$work/c # the cluster
chmod 711 "$work" # munged wants every directory above its socket searchable by all
cleanup() {
    if [ "$failed" -ne 0 ] && [ -d "$c/log" ]; then
        for f in "$work"/j-*/slurm.out; do echo "--- $f:" && cat "$f"; done
        echo "--- slurmctld.log:" && tail -n 25 "$c/log/slurmctld.log"
        echo "--- slurmd.log:" && tail -n 15 "$c/log/slurmd.log"
    fi
    "$sl" stop "$c" 2>/dev/null
    "$sl" stop "$work/c2" 2>/dev/null
    rm -rf "$work"
}
trap cleanup EXIT
cd "$work" || exit 1

for p in slurmctld slurmd munged sbatch; do
    command -v "$p" >/dev/null || { bad "no $p: run scripts/install-deps"; summary; exit 1; }
done

phase() { echo "-- $* (at ${SECONDS} s)"; }
# eq WHAT GOT WANT
eq() { if [ "$2" = "$3" ]; then ok; else bad "$1: got '$2', want '$3'"; fi; }
# rec FILE KEY: one field of a JSON record (strings bare, the rest as JSON)
rec() {
    "$py" -c 'import json, sys
v = json.load(open(sys.argv[1])).get(sys.argv[2], "<missing>")
print(v if isinstance(v, str) else json.dumps(v))' "$1" "$2" 2>/dev/null || echo "<no record>"
}
# wait_for SECONDS COMMAND...: poll every 0.1 s until COMMAND succeeds; status 1 on timeout
wait_for() {
    local deadline=$((SECONDS + $1))
    shift
    until "$@"; do
        [ "$SECONDS" -lt "$deadline" ] || return 1
        sleep 0.1
    done
}
# dead PID: not running (gone, or a zombie that init has not reaped yet)
dead() {
    local s
    s=$(ps -o stat= -p "$1" 2>/dev/null)
    [ -z "$s" ] || [ "${s:0:1}" = Z ]
}
is_state() { grep -q "\"state\": \"$2\"" "$1" 2>/dev/null; }

# --- the wrapper alone, outside Slurm -----------------------------------------------------
phase "the wrapper alone"
mkdir -p w1 w2
DEMQ_ATTEMPT=7 "$wrapper" "$fake" "$work/w1" --exit 3 2>w1.err
eq "wrapper status for an engine exit 3" "$?" 3
r=w1/slurm/attempt-7.json
eq "record state" "$(rec $r state)" exited
eq "record exit_code" "$(rec $r exit_code)" 3
eq "record signal" "$(rec $r signal)" null
eq "record attempt" "$(rec $r attempt)" 7
eq "record slurm_job_id outside Slurm" "$(rec $r slurm_job_id)" null
eq "files in w1/slurm (no tmp left)" "$(ls -A w1/slurm)" attempt-7.json

DEMQ_ATTEMPT=8 "$wrapper" "$fake" "$work/w2" --sleep 60 2>w2.err &
w=$!
wait_for 20 test -s w2/engine.pid || bad "the engine of the wrapper did not start"
check is_state w2/slurm/attempt-8.json running
kill -TERM "$w" # the wrapper alone: only forwarding can reach the engine
wait "$w"
eq "wrapper status after SIGTERM to the wrapper" "$?" 75
eq "forwarded" "$(rec w2/slurm/attempt-8.json forwarded)" '["TERM"]'
check grep -q "got TERM" w2/engine.log

# SIGTERM to the wrapper and the engine at once (as scancel does), at random moments: the
# status must survive (bash itself loses a child's status in this race: scripts/demq-slurm-job)
lost=0
for i in $(seq 12); do
    mkdir -p "r$i"
    "$wrapper" "$fake" "$work/r$i" --sleep 30 2>/dev/null &
    w=$!
    wait_for 20 test -s "r$i/engine.pid" || bad "race $i: the engine did not start"
    sleep "0.$((RANDOM % 5))"
    kill -TERM "$w" "$(cat "r$i/engine.pid")" 2>/dev/null
    wait "$w"
    st=$?
    [ "$st" -eq 75 ] && [ "$(rec "r$i/slurm/attempt-local.json" status)" = 75 ] || lost=$((lost + 1))
done
eq "runs of 12 whose status 75 was lost in the SIGTERM race" "$lost" 0

expect 64 "attempt tag must be" -- env DEMQ_ATTEMPT=../x "$wrapper" "$fake" "$work/w3"
check test ! -e w3
expect 64 "usage" -- "$wrapper" "$fake"

# --- slurm-local: start, idempotent start, port clash ---------------------------------------
phase "slurm-local start"
# an even port of our own (slurmd takes the next one); another instance of this test may run
port=
for _ in 1 2 3 4 5; do
    try=$((6900 + 2 * ((RANDOM + $$) % 400)))
    SLURM_LOCAL_PORT=$try "$sl" start "$c" >start.out 2>start.err && { port=$try; break; }
    grep -q "in use" start.err || break
done
if [ -z "$port" ]; then
    bad "slurm-local start failed: $(cat start.err)"
    summary
    exit 1
fi
export SLURM_LOCAL_PORT=$port
eq "start's stdout" "$(cat start.out)" "export SLURM_CONF=$c/etc/slurm.conf"
eval "$(cat start.out)"
expect 0 "" -- "$sl" status "$c"
pids=$(cat "$c"/run/{munged,slurmctld,slurmd}.pid)
expect 0 "" -- "$sl" start "$c"
eq "second start's stdout" "$(cat out.txt)" "export SLURM_CONF=$c/etc/slurm.conf"
eq "pids after a second start" "$(cat "$c"/run/{munged,slurmctld,slurmd}.pid)" "$pids"
expect 0 "" -- "$sl" env "$c"
eq "env's stdout" "$(cat out.txt)" "export SLURM_CONF=$c/etc/slurm.conf"
expect 1 "port $port is in use" -- "$sl" start "$work/c2"
expect 3 "" -- "$sl" status "$work/c2"
expect 64 "usage" -- "$sl" start

# --- jobs through sbatch and the wrapper -----------------------------------------------------
phase "jobs through sbatch"
# submit NAME SBATCH_OPTION... -- ENGINE_ARG...: one attempt (tag 1) in job dir j-NAME. The
# tag is an argument: --export=ALL,DEMQ_ATTEMPT=1 would make slurmd load root's login
# environment first (Slurm 22.05 sets SLURM_GET_USER_ENV=1 for it: 4 to 5 s more per job here)
submit() {
    local name=$1 opts=()
    shift
    while [ "$1" != -- ]; do opts+=("$1"); shift; done
    shift
    mkdir -p "j-$name"
    sbatch --parsable --job-name="t-$name" --output="$work/j-$name/slurm.out" --open-mode=append \
        --requeue "${opts[@]}" "$wrapper" --attempt 1 "$fake" "$work/j-$name" "$@" \
        >"j-$name/id" 2>>sbatch.err || bad "sbatch of $name failed: $(cat sbatch.err)"
}
# sq NAME: "JobID State exit_code Reason RestartCnt" of job t-NAME, polled by name with the
# fields of schema/slurm.md ("|" after each: -O's default widths cut at 20 characters)
sq() {
    squeue -h -t all --name="t-$1" -O 'JobID:|,Name:|,State:|,exit_code:|,Reason:|,RestartCnt:|' |
        awk -F'|' -v name="t-$1" '$2 == name { print $1, $3, $4, $5, $6 }'
}
ended() {
    case $(sq "$1" | cut -d' ' -f2) in
    COMPLETED | FAILED | CANCELLED | TIMEOUT | NODE_FAIL | PREEMPTED | BOOT_FAIL | OUT_OF_MEMORY) return 0 ;;
    esac
    return 1
}
engine_up() { test -s "j-$1/engine.pid"; }

# both cores are taken by the first two; the others wait their turn
submit usr1 --time=1 --signal=B:USR1@50 -- --sleep 120
submit exit0 -- --sleep 0
submit exit3 -- --exit 3
submit kill -- --sleep 60
submit cancel -- --sleep 60
submit requeue -- --sleep 60

wait_for 120 engine_up kill || bad "job kill did not start"
kill -KILL "$(cat j-kill/engine.pid)" # the engine only: the wrapper must live on and report
wait_for 120 engine_up cancel || bad "job cancel did not start"
scancel "$(cat j-cancel/id)"
wait_for 120 engine_up requeue || bad "job requeue did not start"
scontrol requeue "$(cat j-requeue/id)"
# the first run's record (75, restart 0), then PENDING/BeginTime while the credential expires
wait_for 60 grep -q '"status": 75' j-requeue/slurm/attempt-1.json ||
    bad "requeue: no record of exit 75: $(cat j-requeue/slurm/attempt-1.json)"
eq "requeue: first run's restart_count" "$(rec j-requeue/slurm/attempt-1.json restart_count)" 0
held() { sq requeue | grep -q " PENDING [0-9]* BeginTime 1$"; }
wait_for 30 held || bad "requeue: never PENDING/BeginTime with RestartCnt 1: $(sq requeue)"

for j in usr1 exit0 exit3 kill cancel requeue; do
    wait_for 150 ended "$j" || bad "job $j did not end: $(sq "$j")"
done
phase "all jobs ended"

# sq_is NAME "STATE exit_code Reason RestartCnt": squeue's view, the id that sbatch printed
sq_is() { eq "squeue of $1" "$(sq "$1")" "$(cat "j-$1/id") $2"; }
# rec_is NAME STATUS EXIT_CODE SIGNAL RESTARTS FORWARDED: the wrapper's record of the last run
rec_is() {
    local r=j-$1/slurm/attempt-1.json
    eq "$1: record state" "$(rec "$r" state)" exited
    eq "$1: record status" "$(rec "$r" status)" "$2"
    eq "$1: record exit_code" "$(rec "$r" exit_code)" "$3"
    eq "$1: record signal" "$(rec "$r" signal)" "$4"
    eq "$1: record restart_count" "$(rec "$r" restart_count)" "$5"
    eq "$1: record forwarded" "$(rec "$r" forwarded)" "$6"
    eq "$1: record slurm_job_id" "$(rec "$r" slurm_job_id)" "$(cat "j-$1/id")"
    eq "$1: record slurm_job_name" "$(rec "$r" slurm_job_name)" "t-$1"
    eq "$1: record attempt" "$(rec "$r" attempt)" 1
    eq "$1: files in slurm/" "$(ls -A "j-$1/slurm")" attempt-1.json
}
# squeue's exit_code is the raw wait status: 768 = 3 << 8, 19200 = 75 << 8, 35072 = 137 << 8
sq_is exit0 "COMPLETED 0 None 0"
rec_is exit0 0 0 null 0 '[]'
sq_is exit3 "FAILED 768 NonZeroExitCode 0"
rec_is exit3 3 3 null 0 '[]'
sq_is kill "FAILED 35072 NonZeroExitCode 0"
rec_is kill 137 null 9 0 '[]'
# scancel: SIGTERM to every process of the job; the engine checkpoints and exits 75 in time
sq_is cancel "CANCELLED 19200 None 0"
rec_is cancel 75 75 null 0 '["TERM"]'
check grep -q "got TERM" j-cancel/engine.log
# --signal=B:USR1 signals the batch shell only: the engine gets it from the wrapper
sq_is usr1 "FAILED 19200 NonZeroExitCode 0"
rec_is usr1 75 75 null 0 '["USR1"]'
check grep -q "got USR1" j-usr1/engine.log
# requeue: the rerun resumes from the "checkpoint" and replaces the record
sq_is requeue "COMPLETED 0 None 1"
rec_is requeue 0 0 null 1 '[]'
check grep -q "got TERM restart=0" j-requeue/engine.log
check grep -q "resumed restart=1" j-requeue/engine.log
eq "requeue: runs in the appended output" "$(grep -c ': starting' j-requeue/slurm.out)" 2

# --- slurm-local: status 1, restart of one daemon, stop, warm start -------------------------
phase "slurm-local restart, stop, warm start"
kill -KILL "$(cat "$c/run/slurmd.pid")"
some_up() { "$sl" status "$c" >/dev/null; [ $? -eq 1 ]; }
wait_for 10 some_up || bad "status is not 1 with slurmd killed"
expect 0 "slurmd up" -- "$sl" start "$c"
eq "munged and slurmctld pids after restarting slurmd" \
    "$(cat "$c"/run/{munged,slurmctld}.pid)" "$(head -n 2 <<<"$pids")"
check test "$(cat "$c/run/slurmd.pid")" != "$(tail -n 1 <<<"$pids")"
expect 0 "" -- "$sl" status "$c"

submit sleeper -- --sleep 300 # stop cancels it
wait_for 120 engine_up sleeper || bad "job sleeper did not start"
pids=$(cat "$c"/run/{munged,slurmctld,slurmd}.pid)
expect 0 "stopped" -- "$sl" stop "$c"
expect 3 "" -- "$sl" status "$c"
for p in $pids; do check dead "$p"; done
check dead "$(cat j-sleeper/engine.pid)"
expect 0 "" -- "$sl" stop "$c"
check test ! -s err.txt # a second stop has nothing to do or say

# warm start: job records live in DIR/state
expect 0 "" -- "$sl" start "$c"
sq_is exit3 "FAILED 768 NonZeroExitCode 0"
eq "sleeper after stop" "$(sq sleeper | cut -d' ' -f2)" CANCELLED
expect 0 "stopped" -- "$sl" stop "$c"

phase end
summary
