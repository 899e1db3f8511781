#!/usr/bin/env bash
# demqd's command line, its state directory and lock, and the API's answers with no worker
# running (--workers 0): validation (malformed JSON, unknown fields, mu < 0, Gamma = 0, huge N,
# a 10 MB body, non-HTTP bytes) with the daemon serving after each, deduplication, list filters
# and pagination, sweeps, hold / release / cancel / retry / priority, summary, 404 / 405 / 409.
# usage: daemon_cli.sh DEMQD DEMQ_ENGINE PACKING
set -uo pipefail
. "$(dirname "$0")/lib.sh"
. "$(dirname "$0")/daemon_lib.sh"

echo "== command line =="
expect 0 "" -- "$demqd" --help
check grep -q -- "--state-dir" out.txt
expect 64 "must be a number" -- "$demqd" --workers x
expect 64 "unexpected argument" -- "$demqd" --state-dir "$state" extra
expect 78 "not an executable" -- "$demqd" --state-dir "$state" --engine /nonexistent
expect 78 "not an executable" -- env DEMQ_ENGINE=/nonexistent "$demqd" --state-dir "$state"
long=$work/$(printf 'x%.0s' $(seq 120))
expect 70 "longer than 107 bytes" -- "$demqd" --state-dir "$work/s3" --workers 0 --socket "$long"
# $DEMQ_STATE is the default state dir
(cd "$work" && DEMQ_STATE=$work/s4 exec "$demqd" --workers 0 2>>"$work/demqd.err") &
dpid=$!
check "$py" "$here/dq.py" up "$work/s4/demqd.sock" 30
stop_daemon
start_daemon --workers 0
expect 69 "is in use by another demqd (pid $dpid)" -- "$demqd" --state-dir "$state"
check [ "$(stat -c %a "$sock")" = 600 ]
check [ -f "$state/demq.db" ] && check [ -f "$state/demqd.log" ] && check [ -d "$state/jobs" ]
check [ "$("$py" -c 'import sqlite3,sys; print(sqlite3.connect(sys.argv[1]).execute("PRAGMA journal_mode").fetchone()[0])' "$state/demq.db")" = wal ]
check [ "$(curl -s --unix-socket "$sock" http://x/v1/status | "$py" -c 'import json,sys; print(json.load(sys.stdin)["engine_version"])')" = 0.3.0 ]

echo "== bad requests: 4xx JSON, and the daemon keeps serving =="
# req_status WANT BODY: POST /v1/jobs answers WANT with an "error"
req_status() {
  local got
  got=$(curl -s -o reply.json -w '%{http_code}' --unix-socket "$sock" -H 'Content-Type: application/json' \
        --data-binary "$2" http://x/v1/jobs)
  if [ "$got" = "$1" ] && grep -q '"error"' reply.json; then ok; else bad "body '${2:0:60}': $got $(cat reply.json)"; fi
}
P=',"n":256,"cycles":3,"packing":"'$packing'"'
req_status 400 '{"mu":0.1,"gamma":'
req_status 400 'not json at all'
req_status 400 '{"mu":0.1,"gamma":0.05,"seed":1,"colour":"red"}'
req_status 400 '{"mu":-0.1,"gamma":0.05,"seed":1}'
req_status 400 '{"mu":0.1,"gamma":0,"seed":1}'
req_status 400 '{"mu":0.1,"gamma":1.5,"seed":1}'
req_status 400 '{"mu":0.1,"gamma":0.05,"seed":1,"n":1000000000000}'
req_status 400 '{"mu":0.1,"gamma":0.05,"seed":1,"n":10}'
req_status 400 '{"mu":0.1,"gamma":0.05,"seed":1,"packing":"relative.h5"}'
# a packing that is not there, or not a file, is refused when submitted, with the reason
req_status 400 '{"mu":0.1,"gamma":0.05,"seed":1,"packing":"/nonexistent/p.h5"}'
check grep -q "No such file or directory" reply.json
req_status 400 '{"mu":0.1,"gamma":0.05,"seed":1,"packing":"/tmp"}'
check grep -q "not a regular file" reply.json
req_status 400 '{"mu":0.1,"gamma":0.05,"seed":1,"cycles":3,"strain":10}'
req_status 400 '{"mu":0.1,"mu":0.2,"gamma":0.05,"seed":1}'
req_status 400 '[1,2]'
# cycle lists: the daemon validates with the engine's own parser (schema/contract), so a list
# the engine would refuse is refused at submission, not queued to fail later
for h in '5-3' '1--2' ',,' '5-' '7,' ''; do
  req_status 400 '{"mu":0.1,"gamma":0.05,"seed":1,"cycles":10,"hires_cycles":"'"$h"'"}'
  check grep -q "hires_cycles" reply.json
done
req_status 400 '{"mu":0.1,"gamma":0.05,"seed":1,"cycles":10,"hires_cycles":"2,10"}'
check grep -q "hires cycle 10 is not in the run" reply.json
req_status 400 '{"mu":0.1,"gamma":0.05,"seed":1,"pressure":1e308}'
head -c 10000000 /dev/zero | tr '\0' ' ' >big.json
got=$(curl -s -o reply.json -w '%{http_code}' --unix-socket "$sock" --data-binary @big.json http://x/v1/jobs)
[ "$got" = 413 ] && grep -q "larger than" reply.json && ok || bad "10 MB body: $got $(cat reply.json)"
check dq garbage
check dq req GET /v1/status
got=$(curl -s -o reply.json -w '%{http_code}' --unix-socket "$sock" http://x/v2/jobs)
check [ "$got" = 404 ]
got=$(curl -s -o reply.json -w '%{http_code}' --unix-socket "$sock" -X DELETE http://x/v1/jobs)
check [ "$got" = 405 ]
got=$(curl -s -o reply.json -w '%{http_code}' --unix-socket "$sock" http://x/v1/jobs/0123456789abcdef)
check [ "$got" = 404 ]
got=$(curl -s -o reply.json -w '%{http_code}' --unix-socket "$sock" 'http://x/v1/jobs?colour=red')
check [ "$got" = 400 ]
got=$(curl -s -o reply.json -w '%{http_code}' --unix-socket "$sock" 'http://x/v1/jobs?limit=0')
check [ "$got" = 400 ]
# and none of it made a job
check [ "$(dq get /v1/summary 'j["states"]["total"]')" = 0 ]

echo "== submit: the same point twice is one job =="
expect 0 "" -- dq req POST /v1/jobs '{"mu":0.1,"gamma":0.05,"seed":1'"$P"'}'
check grep -q '^201 .*"created":true' out.txt
key=$("$py" -c 'import json,sys; print(json.loads(sys.stdin.read().split(" ",1)[1])["job"]["key"])' <out.txt)
expect 0 "" -- dq req POST /v1/jobs '{"seed":1,"gamma":0.050,"mu":0.1'"$P"',"priority":5}'
check grep -q "^200 .*\"created\":false.*\"key\":\"$key\"" out.txt
check [ "$(dq get "/v1/jobs/$key" 'j["job"]["state"], j["job"]["priority"]')" = "queued 0" ]

echo "== sweep: 2 mu x 3 Gamma x 2 seeds =="
sw='{"name":"s1","mu":[0.1,1],"gamma":[0.02,0.05,0.1],"seeds":[1,2]'"$P"'}'
expect 0 "" -- dq req POST /v1/sweeps "$sw"
check grep -q '^201 .*"jobs":12,"created":11' out.txt # (0.1, 0.05, 1) existed
expect 0 "" -- dq req POST /v1/sweeps "$sw"
check grep -q '^200 .*"jobs":12,"created":0' out.txt
expect 1 "" -- dq req POST /v1/sweeps '{"name":"s2","mu":[0.1,-1],"gamma":[0.05],"seeds":[1]}'
check grep -q '^400 .*mu' out.txt
expect 1 "" -- dq req POST /v1/sweeps '{"name":"bad name","mu":[0.1],"gamma":[0.05],"seeds":[1]}'
expect 1 "" -- dq req POST /v1/sweeps '{"name":"s3","mu":[0.1],"gamma":[0.05],"seeds":[1],"packing":"/nonexistent/p.h5"}'
check grep -q '^400 .*No such file' out.txt
check [ "$(dq get /v1/summary 'j["states"]["total"], j["sweeps"]["s1"]["queued"]')" = "12 12" ]
check [ "$(dq get /v1/summary '"s2" in j["sweeps"] or "s3" in j["sweeps"]')" = False ]

echo "== list: filters and pagination =="
check [ "$(dq get '/v1/jobs?mu=1' 'len(j["jobs"])')" = 6 ]
check [ "$(dq get '/v1/jobs?mu=1&gamma=0.05' 'len(j["jobs"])')" = 2 ]
check [ "$(dq get '/v1/jobs?sweep=s1&state=queued' 'len(j["jobs"])')" = 12 ]
check [ "$(dq get '/v1/jobs?state=running' 'len(j["jobs"])')" = 0 ]
check [ "$(dq get '/v1/jobs?sweep=nope' 'len(j["jobs"])')" = 0 ]
# pages of 5: 5 + 5 + 2, no job twice
p1=$(dq get '/v1/jobs?limit=5' 'j["next"]')
p2=$(dq get "/v1/jobs?limit=5&after=$p1" 'j["next"]')
check [ "$(dq get "/v1/jobs?limit=5&after=$p2" 'len(j["jobs"]), j["next"]')" = "2 None" ]
all=$( (dq get '/v1/jobs?limit=5' '[x["key"] for x in j["jobs"]]'
        dq get "/v1/jobs?limit=5&after=$p1" '[x["key"] for x in j["jobs"]]'
        dq get "/v1/jobs?limit=5&after=$p2" '[x["key"] for x in j["jobs"]]') | tr ' ' '\n' | sort -u | wc -l)
check [ "$all" = 12 ]

echo "== hold, release, cancel, retry, priority =="
act() { dq req POST "/v1/jobs/$key/$1" "${@:2}" >act.txt; }
state() { dq get "/v1/jobs/$key" 'j["job"]["state"]'; }
check act hold && check [ "$(state)" = held ]
check act release && check [ "$(state)" = queued ]
check act priority '{"priority":7}'
check [ "$(dq get "/v1/jobs/$key" 'j["job"]["priority"]')" = 7 ]
expect 1 "" -- dq req POST "/v1/jobs/$key/priority" '{"priority":"high"}'
check grep -q '^400' out.txt
expect 1 "" -- dq req POST "/v1/jobs/$key/priority" '{}'
check grep -q '^400' out.txt
expect 1 "" -- dq req POST "/v1/jobs/$key/retry"
check grep -q '^409 .*queued' out.txt
check act cancel && check [ "$(state)" = cancelled ]
expect 1 "" -- dq req POST "/v1/jobs/$key/hold"
check grep -q '^409' out.txt
check act retry && check [ "$(state)" = queued ]
expect 1 "" -- dq req POST "/v1/jobs/$key/explode"
check grep -q '^404' out.txt
check [ "$(dq get /v1/summary 'j["states"]["queued"], j["states"]["cancelled"]')" = "12 0" ]
# the job's show: sweeps, attempts (none yet), progress (none)
check [ "$(dq get "/v1/jobs/$key" 'j["job"]["sweeps"], j["job"]["attempts_list"], j["job"]["progress"]')" = "['s1'] [] None" ]

echo "== restart: the queue is on disk =="
stop_daemon
check [ ! -e "$sock" ]
start_daemon --workers 0
check [ "$(dq get /v1/summary 'j["states"]["queued"], j["states"]["total"]')" = "12 12" ]
check [ "$(dq get "/v1/jobs/$key" 'j["job"]["priority"]')" = 7 ]
stop_daemon
summary
