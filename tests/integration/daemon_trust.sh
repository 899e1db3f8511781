#!/usr/bin/env bash
# daemon_trust.sh - demqd against hostile surroundings and clients (issue 16): a state
# directory (or a directory above it, jobs/, the database) that others could change is refused;
# a job directory swapped for a file or a symlink fails its attempts instead of aborting the
# daemon or writing elsewhere; a live socket is never taken over, a stale one is, and a daemon
# removes only its own socket; a request trickled byte by byte gets 408 after
# --request-timeout; connections past the limit get 503; a sweep of 10^5 jobs leaves the
# daemon answering other requests while it is inserted.
# usage: daemon_trust.sh DEMQD DEMQ_ENGINE PACKING
set -uo pipefail
. "$(dirname "$0")/lib.sh"
. "$(dirname "$0")/daemon_lib.sh"
abuse() { "$py" "$here/daemon_abuse.py" "$1" "$sock" "${@:2}"; }

echo "== trust: state directories others could change are refused =="
mkdir "$work/open" && chmod 0777 "$work/open"
expect 69 "writable by group or others" -- "$demqd" --state-dir "$work/open" --workers 0
mkdir "$work/theirs" && chown nobody "$work/theirs"
expect 69 "owned by uid" -- "$demqd" --state-dir "$work/theirs" --workers 0
mkdir "$work/pub" && chmod 0777 "$work/pub" && mkdir -m 0700 "$work/pub/s"
expect 69 "'$work/pub' is writable by group or others" -- "$demqd" --state-dir "$work/pub/s" \
  --workers 0
chmod 1777 "$work/pub" # sticky, as /tmp: others cannot replace what is ours
start_daemon_at() { "$demqd" --state-dir "$1" --workers 0 "${@:2}" 2>>"$work/demqd.err" & dpid=$!; }
start_daemon_at "$work/pub/s" --socket "$work/pub.sock"
sock=$work/pub.sock check dq up 30
kill -TERM "$dpid" && wait "$dpid"
dpid=
chmod 0775 "$work/pub/s/jobs"
expect 69 "jobs' is writable by group or others" -- "$demqd" --state-dir "$work/pub/s" --workers 0
chmod 0755 "$work/pub/s/jobs"
mkdir -m 0700 "$work/ln" && touch "$work/elsewhere.db" && ln -s "$work/elsewhere.db" "$work/ln/demq.db"
expect 69 "demq.db' is not a regular file" -- "$demqd" --state-dir "$work/ln" --workers 0

echo "== a job directory that is a file or a symlink: its attempts fail, the daemon stays up =="
start_daemon --workers 0
common='"n":256,"cycles":2,"inertial_number":0.01,"packing":"'"$packing"'"'
k1=$(dq req POST /v1/jobs '{"mu":0.1,"gamma":0.05,"seed":1,'"$common"'}' | sed 's/^[0-9]* //' |
     "$py" -c 'import json,sys; print(json.load(sys.stdin)["job"]["key"])')
k2=$(dq req POST /v1/jobs '{"mu":0.2,"gamma":0.05,"seed":1,'"$common"'}' | sed 's/^[0-9]* //' |
     "$py" -c 'import json,sys; print(json.load(sys.stdin)["job"]["key"])')
stop_daemon
echo "not a directory" >"$state/jobs/$k1"
mkdir "$work/target" && ln -s "$work/target" "$state/jobs/$k2"
start_daemon --workers 1 --max-attempts 2 --retry-backoff 0.1
check dq wait "/v1/jobs/$k1" 'j["job"]["state"] == "failed"' 60
check dq wait "/v1/jobs/$k2" 'j["job"]["state"] == "failed"' 60
check [ "$(dq get "/v1/jobs/$k1" 'j["job"]["attempts"]')" = 2 ]
check dq get "/v1/jobs/$k1" '"cannot create" in j["job"]["last_error"] or exit(1)'
check dq get "/v1/jobs/$k2" '"symlink" in j["job"]["last_error"] or exit(1)'
check [ -z "$(ls -A "$work/target")" ] # nothing was written where the link pointed
check dq get /v1/status 'j["pid"]'     # still up
# once the cause is gone, retry runs the job
rm "$state/jobs/$k1"
check dq req POST "/v1/jobs/$k1/retry"
check dq wait "/v1/jobs/$k1" 'j["job"]["state"] == "succeeded"' 120
stop_daemon

echo "== a live socket is never taken; a stale one is; each daemon removes only its own =="
xs=$work/x.sock
start_daemon_at "$work/a" --socket "$xs"
pa=$dpid
sock=$xs check dq up 30
expect 70 "another daemon answers on '$xs'" -- "$demqd" --state-dir "$work/b" --workers 0 --socket "$xs"
sock=$xs check dq get /v1/status 'j["pid"] == '"$pa"' or exit(1)' # the first is still reachable
kill -KILL "$pa" && wait "$pa" 2>/dev/null
check [ -S "$xs" ] # left behind, stale
start_daemon_at "$work/b" --socket "$xs"
pb=$dpid
sock=$xs check dq up 30
sock=$xs check dq get /v1/status 'j["pid"] == '"$pb"' or exit(1)'
# b's socket replaced under it by c's: b stopping must not remove c's
rm "$xs"
start_daemon_at "$work/c" --socket "$xs"
pc=$dpid
sock=$xs check dq up 30
kill -TERM "$pb" && wait "$pb"
sock=$xs check dq get /v1/status 'j["pid"] == '"$pc"' or exit(1)'
kill -TERM "$pc" && wait "$pc"
dpid=
check [ ! -e "$xs" ]
echo "not a socket" >"$xs"
expect 70 "is not a socket" -- "$demqd" --state-dir "$work/b" --workers 0 --socket "$xs"
check grep -q "not a socket" "$xs"

echo "== --jobs-root: trusted as the state directory is, fixed at the first start =="
mkdir -m 0777 "$work/jr-open"
expect 69 "jr-open' is writable by group or others" -- "$demqd" --state-dir "$work/jr1" --workers 0 \
  --jobs-root "$work/jr-open"
mkdir "$work/jr-theirs" && chown nobody "$work/jr-theirs"
expect 69 "jr-theirs' is owned by uid" -- "$demqd" --state-dir "$work/jr2" --workers 0 \
  --jobs-root "$work/jr-theirs"
mkdir "$work/jr" # its parent: the "shared filesystem"; the jobs root itself is made
jsock=$work/jr3/demqd.sock
state=$work/jr3 sock=$jsock start_daemon --workers 1 --jobs-root "$work/jr/jobs"
sock=$jsock check dq get /v1/status 'j["jobs_root"] == "'"$work/jr/jobs"'" or exit(1)'
kj=$(sock=$jsock dq req POST /v1/jobs '{"mu":0.1,"gamma":0.05,"seed":3,'"$common"'}' | sed 's/^[0-9]* //' |
     "$py" -c 'import json,sys; print(json.load(sys.stdin)["job"]["key"])')
sock=$jsock check dq wait "/v1/jobs/$kj" 'j["job"]["state"] == "succeeded"' 120
sock=$jsock check dq get "/v1/jobs/$kj" 'j["job"]["dir"] == "'"$work/jr/jobs/$kj"'" or exit(1)'
check [ -f "$work/jr/jobs/$kj/result.json" ] && check [ ! -e "$work/jr3/jobs/$kj" ]
kill -TERM "$dpid" && wait "$dpid"
dpid=
expect 69 "keeps its job directories in '$work/jr/jobs'" -- "$demqd" --state-dir "$work/jr3" \
  --workers 0 --jobs-root "$work/jr-other"
check [ ! -e "$work/jr-other" ]
mv "$work/jr" "$work/jr-moved" # as a filesystem that is not mounted
expect 69 "not mounted" -- "$demqd" --state-dir "$work/jr3" --workers 0
check [ ! -e "$work/jr/jobs" ] # never made again
mv "$work/jr-moved" "$work/jr"

echo "== slowloris, a connection flood, a sweep of 10^5 jobs =="
start_daemon --workers 0 --request-timeout 2
# a packing the engine cannot read is refused at submission (issue 16 item 14): /proc/self/mem
# is a regular file by stat, and so is an empty file
: >"$work/empty.h5"
for p in /proc/self/mem /sys/kernel/mm/transparent_hugepage/enabled "$work/empty.h5"; do
  out=$(dq req POST /v1/jobs '{"mu":0.1,"gamma":0.05,"seed":9,"n":256,"cycles":1,"packing":"'"$p"'"}')
  case $out in
    "400 "*"not a packing file"*) ok ;;
    *) bad "packing $p: $out" ;;
  esac
done
check abuse slowloris 2
check abuse flood 1100
check abuse sweep 100000
stop_daemon
summary
