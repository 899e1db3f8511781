#!/usr/bin/env bash
# A sweep of 12 small jobs (2 mu x 2 Gamma x 3 seeds) with 2 workers runs to completion: never
# more than 2 workers at once (from the attempts' start and end times), one attempt each, the
# last progress record "finished", a log per attempt, and every job's trajectory the same
# content as the same job run alone with `demq-engine run`.
# usage: daemon_sweep.sh DEMQD DEMQ_ENGINE PACKING
set -uo pipefail
. "$(dirname "$0")/lib.sh"
. "$(dirname "$0")/daemon_lib.sh"

start_daemon --workers 2 --progress-interval 0.2
expect 0 "" -- dq req POST /v1/sweeps '{"name":"sw","mu":[0.1,0.5],"gamma":[0.02,0.05],
  "seeds":[1,2,3],"n":256,"inertial_number":0.01,"cycles":3,"packing":"'"$packing"'"}'
check grep -q '"jobs":12,"created":12' out.txt
check dq wait /v1/summary 'j["sweeps"]["sw"]["succeeded"] == 12' 240
dq get /v1/summary 'j["states"]'

# at most 2 attempts overlap in time; one attempt per job, exit 0
check dq get '/v1/jobs?sweep=sw' 'len(j["jobs"]) == 12 or exit(1)'
keys=$(dq get '/v1/jobs?sweep=sw' '[x["key"] for x in j["jobs"]]')
: >attempts.txt
for k in $keys; do
  dq get "/v1/jobs/$k" '[(a["started_at"], a["ended_at"], a["outcome"], a["exit_status"]) for a in j["job"]["attempts_list"]]' >>attempts.txt
done
check [ "$(wc -l <attempts.txt)" = 12 ]
check [ "$(grep -c "'succeeded', 0)\$" attempts.txt)" = 12 ] # one tuple per line: one attempt
"$py" - attempts.txt <<'PY' >overlap.txt
import ast, sys
events = []
for line in open(sys.argv[1]):
    for start, end, _, _ in ast.literal_eval("[" + line.replace(") (", "), (") + "]"):
        events += [(start, 1), (end, -1)]
run = peak = 0
for _, d in sorted(events):
    run += d
    peak = max(peak, run)
print(peak)
PY
echo "  most workers at once: $(cat overlap.txt)"
check [ "$(cat overlap.txt)" = 2 ]

echo "== each job against the same job run alone =="
for k in $keys; do
  read -r mu gamma seed < <(dq get "/v1/jobs/$k" 'repr(j["job"]["mu"]), repr(j["job"]["gamma"]), j["job"]["seed"]')
  check [ "$(dq get "/v1/jobs/$k" 'j["job"]["progress"]["state"]')" = finished ]
  check [ -s "$state/jobs/$k/attempts/1.log" ] && check [ -f "$state/jobs/$k/result.json" ]
  expect 0 "" -- "$engine" run --job-dir "alone-$k" --mu "$mu" --gamma "$gamma" --seed "$seed" \
    --n 256 --inertial-number 0.01 --cycles 3 --packing "$packing"
  check same_traj "$state/jobs/$k" "alone-$k"
  check cmp -s "$state/jobs/$k/params.json" "alone-$k/params.json"
done
# and the comparison can fail: two different jobs of the sweep differ
set -- $keys
if same_traj "$state/jobs/$1" "$state/jobs/${12}" >/dev/null; then bad "cannot tell jobs apart"; else ok; fi
stop_daemon
summary
