#!/usr/bin/env bash
# daemon_stopped.sh - an attempt is "checkpointed" only if a checkpoint was written (issue 16
# item 13, schema/queue.md): an engine that exits 75 having written nothing (as demq-engine does
# for a signal before it opened the job) is recorded "stopped", no failure is counted, it is
# queued again after the backoff and `demq show` says "stopped, started over". The engine here
# is demq-engine behind a wrapper that, for seed 1 only, exits 75 at once; every other job runs
# the real engine, and its hold is "checkpointed" as before.
# usage: daemon_stopped.sh DEMQD DEMQ_ENGINE PACKING DEMQ
set -uo pipefail
demq=$(readlink -f "$4")
. "$(dirname "$0")/lib.sh"
. "$(dirname "$0")/daemon_lib.sh"
cat >wrapper.sh <<WRAP
#!/usr/bin/env bash
for a in "\$@"; do [ "\$prev" = --seed ] && [ "\$a" = 1 ] && exit 75; prev=\$a; done
exec "$engine" "\$@"
WRAP
chmod +x wrapper.sh
start_daemon --workers 1 --engine "$work/wrapper.sh" --retry-backoff 1
export DEMQ_SOCKET=$sock
P=',"n":256,"cycles":200,"inertial_number":0.01,"packing":"'"$packing"'"'
attempt() { dq get "/v1/jobs/$1" "j['job']['attempts_list'][$2]['$3'] if len(j['job']['attempts_list']) > $2 else None"; }

echo "== exit 75 with nothing written: stopped, not checkpointed; no failure; queued again =="
expect 0 "" -- dq req POST /v1/jobs '{"mu":0.1,"gamma":0.05,"seed":1'"$P"'}'
k1=$("$py" -c 'import json,sys; print(json.loads(sys.stdin.read().split(" ",1)[1])["job"]["key"])' <out.txt)
check dq wait "/v1/jobs/$k1" 'len(j["job"]["attempts_list"]) >= 1 and j["job"]["attempts_list"][0]["outcome"] is not None' 30
check [ "$(attempt "$k1" 0 outcome)" = stopped ]
check [ "$(attempt "$k1" 0 exit_status)" = 75 ]
check [ "$(dq get "/v1/jobs/$k1" 'j["job"]["failures"]')" = 0 ]
check dq get "/v1/jobs/$k1" 'j["job"]["last_error"]' | grep -q "wrote no checkpoint"
# the backoff: not restarted at once, but restarted (a second stopped attempt within seconds)
check dq wait "/v1/jobs/$k1" 'len(j["job"]["attempts_list"]) >= 2 and j["job"]["attempts_list"][1]["outcome"] is not None' 30
gap=$(dq get "/v1/jobs/$k1" 'round(j["job"]["attempts_list"][1]["started_at"] - j["job"]["attempts_list"][0]["ended_at"], 2)')
check "$py" -c "import sys; sys.exit(not float('$gap') >= 0.9)"
expect 0 "" -- "$demq" show "$k1"
check grep -q "^  attempt 1: stopped, started over (pid [0-9]* on .*, exit 75), from the start$" out.txt
expect 0 "" -- dq req POST "/v1/jobs/$k1/hold"
check dq wait "/v1/jobs/$k1" 'j["job"]["state"] == "held"' 30

echo "== the real engine, held while it runs: checkpointed, and resumed from the checkpoint =="
expect 0 "" -- dq req POST /v1/jobs '{"mu":0.1,"gamma":0.05,"seed":2'"$P"'}'
k2=$("$py" -c 'import json,sys; print(json.loads(sys.stdin.read().split(" ",1)[1])["job"]["key"])' <out.txt)
check dq wait "/v1/jobs/$k2" '(j["job"]["progress"] or {}).get("state") == "running"' 60
expect 0 "" -- dq req POST "/v1/jobs/$k2/hold"
check dq wait "/v1/jobs/$k2" 'j["job"]["state"] == "held"' 60
check [ "$(attempt "$k2" 0 outcome)" = checkpointed ]
expect 0 "" -- dq req POST "/v1/jobs/$k2/release"
check dq wait "/v1/jobs/$k2" 'len(j["job"]["attempts_list"]) >= 2 and j["job"]["attempts_list"][1]["resumed_from_step"] is not None' 60
expect 0 "" -- dq req POST "/v1/jobs/$k2/cancel"
check dq wait "/v1/jobs/$k2" 'j["job"]["state"] == "cancelled"' 60
stop_daemon
summary
