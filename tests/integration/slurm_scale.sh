#!/usr/bin/env bash
# slurm_scale.sh - 1000 queued jobs through demqd --executor slurm --slurm-max-jobs 50 on a
# real one-node cluster: never more than 50 demq jobs inside Slurm (squeue sampled by the test,
# and the names each poll asks about), one squeue call per poll interval for all of them (the
# calls counted by a wrapper on PATH), every job finished, one attempt each. The engine is a
# stand-in (the jobs' physics is not the point; 1000 real ones would take an hour here) that
# waits for a gate file: first the queue fills Slurm up to the cap and stays there, then the
# gate opens and the 1000 drain. The node is oversubscribed (a partition with
# OverSubscribe=FORCE:25) so that more than two 1-CPU jobs run at once.
# usage: slurm_scale.sh DEMQD DEMQ_ENGINE PACKING SCRIPTS_DIR
set -uo pipefail
. "$(dirname "$0")/lib.sh"
. "$(dirname "$0")/slurm_lib.sh"

# squeue on PATH notes each call (its time and how many names it asks about)
real_squeue=$(command -v squeue)
mkdir -p "$work/bin"
cat >"$work/bin/squeue" <<EOF
#!/bin/sh
for a in "\$@"; do
  case \$a in --name=*) n=\$(printf '%s' "\${a#--name=}" | tr ',' '\n' | grep -c .) ;; esac
done
echo "\$(date +%s.%N) \${n:-0}" >>"$work/squeue.calls"
exec "$real_squeue" "\$@"
EOF
chmod +x "$work/bin/squeue"
cat >"$work/engine-fake" <<EOF
#!/bin/sh
# a stand-in for demq-engine: its version, and a run that ends with status 0 once the gate is open
[ "\$1" = --version ] && { echo "demq-engine 0.1.0 (stand-in)"; exit 0; }
until [ -e "$work/gate" ]; do sleep 1; done
exit 0
EOF
chmod +x "$work/engine-fake"
export PATH=$work/bin:$PATH

start_cluster SLURM_LOCAL_EXTRA="PartitionName=wide Nodes=localhost MaxTime=INFINITE State=UP OverSubscribe=FORCE:25"
start_daemon --engine "$work/engine-fake" --slurm-partition wide --slurm-max-jobs 50
t0=$(date +%s.%N)

phase "1000 jobs queued, at most 50 in Slurm"
expect 0 "" -- dq req POST /v1/sweeps '{"name":"big","mu":[0,0.1,0.2,0.3,0.4,0.5,0.6,0.7,0.8,0.9],
  "gamma":[0.01,0.02,0.03,0.04,0.05,0.06,0.07,0.08,0.09,0.1],"seeds":[1,2,3,4,5,6,7,8,9,10],
  "cycles":1,'"$common"'}'
check grep -q '"jobs":1000,"created":1000' out.txt
# in Slurm: not ended (squeue's default states), sampled by the test, directly
peak=0
in_slurm() { "$real_squeue" -h -o %j 2>/dev/null | grep -c '^demq-'; }
sample() {
  local n
  n=$(in_slurm)
  [ "$n" -gt "$peak" ] && peak=$n
}
# the gate closed: Slurm fills up to the cap, and no further, for 10 polls
full() { sample; [ "$(dq get /v1/status 'j["slurm"]["in_slurm"]')" = 50 ] && [ "$(in_slurm)" = 50 ]; }
check wait_for 300 full
polls0=$(dq get /v1/status 'j["slurm"]["polls"]')
ten_more() { sample; [ "$(dq get /v1/status 'j["slurm"]["polls"]')" -ge $((polls0 + 10)) ]; }
check wait_for 120 ten_more
eq "demq jobs in Slurm after 10 more polls" "$(in_slurm)" 50
eq "the queue meanwhile" "$(dq get /v1/summary '(j["states"]["running"], j["states"]["queued"])')" "50 950"
touch "$work/gate"
done_all() { sample; [ "$(dq get /v1/summary 'j["sweeps"]["big"]["succeeded"]')" = 1000 ]; }
check wait_for 1500 done_all
t1=$(date +%s.%N)
dq get /v1/summary 'j["sweeps"]["big"]'
echo "  most demq jobs in Slurm at once (sampled): $peak"
eq "most demq jobs in Slurm at once" "$peak" 50
eq "attempts" "$(db "SELECT count(*), count(DISTINCT job_id), sum(outcome = 'succeeded') FROM attempts")" \
  "1000 1000 1000"
# the daemon's squeue calls: one per poll (1 s), each for at most 50 names
"$py" - "$work/squeue.calls" "$t0" "$t1" <<'PY'
import sys
calls = [tuple(map(float, line.split())) for line in open(sys.argv[1])]
t0, t1 = float(sys.argv[2]), float(sys.argv[3])
calls = [c for c in calls if t0 <= c[0] <= t1]
gaps = [b[0] - a[0] for a, b in zip(calls, calls[1:])]
names = [int(c[1]) for c in calls]
median = sorted(gaps)[len(gaps) // 2]
print("  squeue calls during the sweep: %d in %.0f s; names per call: max %d; gaps: min %.2f s,"
      " median %.2f s" % (len(calls), t1 - t0, max(names), min(gaps), median))
# (a single gap may look short: under load the wrapper itself may start late)
ok = max(names) <= 50 and median >= 0.9 and len(calls) <= (t1 - t0) / 1.0 + 2
sys.exit(0 if ok else 1)
PY
check [ $? -eq 0 ]
# (a poll counts its squeue call when it starts and itself when it ends: one may be under way)
check dq wait /v1/status 'j["slurm"]["in_slurm"] == 0 and j["slurm"]["squeue_calls"] == j["slurm"]["polls"]' 15
stop_daemon
summary
