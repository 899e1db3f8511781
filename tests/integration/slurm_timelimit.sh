#!/usr/bin/env bash
# slurm_timelimit.sh - a job longer than one Slurm job's wall limit, through demqd --executor
# slurm --slurm-time 1 (one minute) on a real one-node cluster: Slurm signals the batch shell
# (--signal=B:USR1@30: half the limit, since it is under 6 minutes), the wrapper forwards USR1,
# the engine checkpoints and exits 75 (or Slurm's TIMEOUT SIGTERM does the same), demqd submits
# the next attempt at once without counting a failure, and the job finishes as a chain of Slurm
# jobs, the attempts table showing the chain, with the bytes of the job run alone. Each run
# alternates the contact kernel (AVX-512 where there is one, then scalar). Minutes: label slow.
# usage: slurm_timelimit.sh DEMQD DEMQ_ENGINE PACKING SCRIPTS_DIR
set -uo pipefail
. "$(dirname "$0")/lib.sh"
. "$(dirname "$0")/slurm_lib.sh"

make_alternating_engine
start_cluster
start_daemon --engine "$work/engine-alt" --slurm-time 1

# about 60 to 120 s of shearing on this machine: two to four Slurm jobs of at most a minute
# about 170 s of work on a quiet Zen 5 (400 cycles, 27 s, fit in one 1-minute Slurm job)
cycles=2500
phase "a job of $cycles cycles with a 1-minute limit per Slurm job"
k=$(submit '{"mu":0.1,"gamma":0.05,"seed":7,"cycles":'$cycles','"$common"'}')
check dq wait "/v1/jobs/$k" 'j["job"]["state"] == "succeeded"' 900
dq get "/v1/jobs/$k" '"\n".join("  attempt %d: %s exit %s, Slurm job %s %s on %s, restarts %s, resumed from step %s" % (a["n"], a["outcome"], a["exit_status"], a["slurm"]["job_id"], a["slurm"]["state"], a["slurm"]["node"], a["slurm"]["restarts"], a["resumed_from_step"]) for a in j["job"]["attempts_list"])'
chain=$(job "$k" '[a["outcome"] for a in j["job"]["attempts_list"]]')
echo "  chain: $chain"
n=$(job "$k" 'len(j["job"]["attempts_list"])')
check [ "$n" -ge 2 ]
# every attempt but the last checkpointed (75) at its limit, each a Slurm job of its own,
# each resumed from the checkpoint the previous one left; no failure counted
eq "the chain" "$chain" "$(for _ in $(seq $((n - 1))); do printf 'checkpointed '; done)succeeded"
check job "$k" 'all(a["exit_status"] == 75 and a["slurm"]["state"] in ("FAILED", "TIMEOUT", "CANCELLED") for a in j["job"]["attempts_list"][:-1]) or exit(1)'
check job "$k" 'len(set(a["slurm"]["job_id"] for a in j["job"]["attempts_list"])) == len(j["job"]["attempts_list"]) or exit(1)'
check job "$k" 'all(b["resumed_from_step"] and b["resumed_from_step"] > (a["resumed_from_step"] or 0) for a, b in zip(j["job"]["attempts_list"], j["job"]["attempts_list"][1:])) or exit(1)'
eq "failures" "$(job "$k" 'j["job"]["failures"]')" 0
check grep -q '"forwarded": \["USR1"' "$state/jobs/$k/slurm/attempt-1.json"
cat "$state/jobs/$k/kernels.log"
check grep -q "kernel scalar" "$state/jobs/$k/kernels.log"
check same_as_alone "$k" "$cycles"
stop_daemon
summary
