#!/usr/bin/env bash
# Many concurrent clients submitting with duplicates (the same points racing each other, with
# and without a sweep name): every request answers 200 or 201, exactly the distinct jobs exist,
# each in the sweeps it was submitted with, exactly one 201 per job, and the daemon and its
# database are intact afterwards. --workers 0: nothing runs, the queue is under test.
# usage: daemon_clients.sh DEMQD DEMQ_ENGINE PACKING
set -uo pipefail
. "$(dirname "$0")/lib.sh"
. "$(dirname "$0")/daemon_lib.sh"

start_daemon --workers 0
clients=20 requests=500 distinct=500
expect 0 "" -- dq clients "$clients" "$requests" "$distinct" "$packing"
cat out.txt
read -r _ n_jobs want_sweeps < <(grep '^expect ' out.txt)
check [ "$n_jobs" -gt 1 ]
check [ "$(dq get /v1/summary 'j["states"]["total"], j["states"]["queued"]')" = "$n_jobs $n_jobs" ]
got_sweeps=$(dq get /v1/summary 'json.dumps({k: v["total"] for k, v in j["sweeps"].items()}, sort_keys=True)')
check [ "$got_sweeps" = "$want_sweeps" ]
# one 201 per job: the created count the clients saw
check grep -q "201: $n_jobs[,}]" out.txt
total=$((clients * requests))
check grep -q "requests in .*{.*} *; errors: 0" out.txt
# the list agrees, and no two jobs share a parameter set
check [ "$(dq get '/v1/jobs?limit=1000' 'len(j["jobs"]), len({(x["mu"], x["gamma"]) for x in j["jobs"]})')" = "$n_jobs $n_jobs" ]
check [ "$("$py" -c 'import sqlite3,sys; print(sqlite3.connect(sys.argv[1]).execute("PRAGMA integrity_check").fetchone()[0])' "$state/demq.db")" = ok ]
check dq req GET /v1/status
echo "  $total requests, $n_jobs distinct jobs"
stop_daemon
summary
