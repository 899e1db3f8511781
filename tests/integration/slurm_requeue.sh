#!/usr/bin/env bash
# slurm_requeue.sh - jobs that Slurm itself stops and runs again, through demqd --executor
# slurm on a real one-node cluster: (1) a job requeued three times with `scontrol requeue`
# while it runs (the engine checkpoints on the SIGTERM and exits 75; Slurm holds it PENDING/
# BeginTime, then runs it again) finishes as one attempt whose Slurm job ran four times, with
# the bytes of the job run alone; (2) slurmd SIGKILLed while a job runs, its engine frozen
# (SIGSTOP: a node that hangs; an engine left running would just finish meanwhile): the node
# goes down, Slurm requeues the job (or ends it NODE_FAIL and demq submits it again), slurmd
# comes back and kills the old run, the job resumes from its checkpoint and its bytes are
# those of the job alone. Each run of a job alternates the
# contact kernel (AVX-512 where there is one, then DEMQ_KERNEL=scalar), as a job moving between
# nodes with and without AVX-512 would: the bytes must not care.
# usage: slurm_requeue.sh DEMQD DEMQ_ENGINE PACKING SCRIPTS_DIR
set -uo pipefail
. "$(dirname "$0")/lib.sh"
. "$(dirname "$0")/slurm_lib.sh"

make_alternating_engine
start_cluster
start_daemon --engine "$work/engine-alt"

phase "a job requeued three times by scontrol requeue"
# 150 cycles: each run must still be shearing when its requeue comes, however loaded the machine
# (with 40, a loaded one saw the second run reach cycle 35 before the test did, and finish)
k=$(submit '{"mu":0.1,"gamma":0.05,"seed":2,"cycles":150,'"$common"'}')
dir=$state/jobs/$k
cycle() { "$py" -c 'import json,sys; print(json.load(open(sys.argv[1])).get("cycle", 0))' "$dir/progress" 2>/dev/null || echo 0; }
# run_beyond RUNS CYCLE: the job's RUNS-th run is shearing beyond CYCLE
run_beyond() { [ "$(wc -l 2>/dev/null <"$dir/kernels.log")" = "$1" ] && [ "$(cycle)" -gt "$2" ]; }
slurm_id=
last=0
for i in 1 2 3; do
  check wait_for 180 run_beyond "$i" "$last"
  last=$(cycle)
  slurm_id=$(job "$k" 'j["job"]["slurm"]["job_id"]')
  echo "  run $i at cycle $last: scontrol requeue $slurm_id"
  scontrol requeue "$slurm_id" || bad "scontrol requeue $slurm_id failed"
  ended_run() { grep -q "\"restart_count\": $((i - 1)),.*\"status\": 75" "$dir/slurm/attempt-1.json"; }
  check wait_for 60 ended_run
done
check dq wait "/v1/jobs/$k" 'j["job"]["state"] == "succeeded"' 300
eq "attempts (one Slurm job, three requeues)" \
  "$(job "$k" '[(a["n"], a["outcome"], a["slurm"]["job_id"], a["slurm"]["restarts"]) for a in j["job"]["attempts_list"]]')" \
  "(1, 'succeeded', $slurm_id, 3)"
eq "runs and kernels" "$(cut -d' ' -f1-4 "$dir/kernels.log" | tr '\n' ';')" \
  "run 1 kernel default;run 2 kernel scalar;run 3 kernel default;run 4 kernel scalar;"
cat "$dir/kernels.log"
check grep -q '"restart_count": 3,.*"status": 0' "$dir/slurm/attempt-1.json"
eq "runs in the attempt's log" "$(grep -c ': starting' "$dir/attempts/1.log")" 4
check same_as_alone "$k" 150

phase "slurmd SIGKILLed while a job runs"
k=$(submit '{"mu":0.1,"gamma":0.05,"seed":3,"cycles":200,'"$common"'}')
dir=$state/jobs/$k
check wait_for 180 run_beyond 1 2
slurm_id=$(job "$k" 'j["job"]["slurm"]["job_id"]')
epid=$(pgrep -f -- "--job-dir $dir" | while read -r p; do [ "$(cat /proc/$p/comm)" = demq-engine ] && echo "$p"; done)
check [ -n "$epid" ]
kill -KILL "$(daemon_pid slurmd)"
kill -STOP $epid
echo "  slurmd killed, engine $epid frozen at cycle $(cycle) of Slurm job $slurm_id"
# the node goes down after SlurmdTimeout (+ up to 20 s): the job is requeued (--requeue) or ends
node_failed() {
  squeue -h -t all -j "$slurm_id" -O 'State:|,RestartCnt:|,Reason:|' 2>/dev/null |
    grep -Eq '^(PENDING\|1|REQUEUED|NODE_FAIL)'
}
check wait_for 120 node_failed
echo "  Slurm says: $(squeue -h -t all -j "$slurm_id" -O 'State:|,RestartCnt:|,Reason:|'), the job's engine at cycle $(cycle)"
eq "the job in demq while its node is down" "$(job "$k" 'j["job"]["state"]')" running
expect 0 "slurmd up" -- "$sl" start "$c"
# slurmd kills what is left of the old run (a frozen process dies of SIGKILL too)
gone() { ! kill -0 $epid 2>/dev/null || [ "$(ps -o stat= -p $epid | cut -c1)" = Z ]; }
check wait_for 60 gone
check dq wait "/v1/jobs/$k" 'j["job"]["state"] == "succeeded"' 400
job "$k" '[(a["n"], a["outcome"], a["slurm"]["state"], a["slurm"]["restarts"]) for a in j["job"]["attempts_list"]]'
cat "$dir/kernels.log"
eq "failures after the node failure" "$(job "$k" 'j["job"]["failures"]')" 0
check [ "$(wc -l <"$dir/kernels.log")" -ge 2 ] # it ran again after the node came back
check grep -q "resuming from" "$dir"/attempts/*.log # from the checkpoint the frozen run left
check same_as_alone "$k" 200
stop_daemon
summary
