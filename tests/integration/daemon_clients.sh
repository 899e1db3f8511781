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

echo "== idle connections are closed after --idle-timeout; busy ones are not =="
start_daemon --workers 0 --idle-timeout 1
idle_check() {
  "$py" - "$sock" <<'PY'
import socket, sys, time
def conn():
    s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    s.connect(sys.argv[1])
    return s
req = b"GET /v1/status HTTP/1.1\r\nHost: x\r\n\r\n"
# silent: closed after about 1 s
s = conn(); s.settimeout(10); t0 = time.monotonic()
assert s.recv(100) == b"", "an idle connection got data"
dt = time.monotonic() - t0
assert 0.8 < dt < 5, "closed after %.2f s" % dt
# a request every 0.4 s for 3 s on one keep-alive connection: every one answered
s = conn(); s.settimeout(5)
for _ in range(8):
    s.sendall(req)
    got = b""
    while b"\r\n\r\n" not in got:
        got += s.recv(65536)
    head, body = got.split(b"\r\n\r\n", 1)
    n = int([l.split(b":")[1] for l in head.split(b"\r\n") if l.lower().startswith(b"content-length")][0])
    while len(body) < n:
        body += s.recv(65536)
    assert head.startswith(b"HTTP/1.1 200"), head
    time.sleep(0.4)
print("idle closed after %.2f s; 8 requests 0.4 s apart on one connection answered" % dt)
PY
}
check idle_check

echo "== SIGHUP reopens the log (rotation) =="
mv "$state/demqd.log" "$state/demqd.log.1"
kill -HUP "$dpid"
for _ in $(seq 50); do grep -q "SIGHUP: log reopened" "$state/demqd.log" 2>/dev/null && break; sleep 0.1; done
check grep -q "SIGHUP: log reopened" "$state/demqd.log"
check grep -q "listening on" "$state/demqd.log.1"
check dq req GET /v1/status # still serving
stop_daemon
check grep -q "stopped" "$state/demqd.log"
summary
