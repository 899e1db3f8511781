#!/usr/bin/env bash
# daemon_faults.sh - demqd through its failure points (schema/contract/fault.h; a DEMQ_FAULTS
# build): the log, the SQLite layer and the worker spawn fail with ENOSPC or EIO, or the daemon
# is killed at the point (crash). Each time the daemon stays up (or, after a crash, comes back),
# every job it acknowledged is in the queue, none it refused is, and the jobs still finish.
# usage: daemon_faults.sh DEMQD DEMQ_ENGINE PACKING
set -uo pipefail
. "$(dirname "$0")/lib.sh"
. "$(dirname "$0")/daemon_lib.sh"
common='"n":256,"cycles":1,"inertial_number":0.01,"packing":"'"$packing"'"'
# submit SEED: prints the HTTP status (000 if the connection failed)
submit() {
  curl -s -o "sub.$1.json" -w '%{http_code}' --unix-socket "$sock" \
    --data-binary '{"mu":0.1,"gamma":0.05,"seed":'"$1"','"$common"'}' http://x/v1/jobs
}
key_of() { "$py" -c 'import json,sys; print(json.load(open(sys.argv[1]))["job"]["key"])' "sub.$1.json"; }
# submit_all N: seeds 1..N; the acknowledged ones (201) in acked.txt, the others in refused.txt
submit_all() {
  : >acked.txt
  : >refused.txt
  for s in $(seq "$1"); do
    code=$(submit "$s")
    if [ "$code" = 201 ]; then echo "$s $(key_of "$s")" >>acked.txt; else echo "$s $code" >>refused.txt; fi
  done
}
# every acknowledged job is in the queue
all_acked_there() {
  while read -r s k; do
    dq get "/v1/jobs/$k" 'j["job"]["seed"] == '"$s"' or exit(1)' >/dev/null || return 1
  done <acked.txt
}
restart() {
  start_daemon "$@"
}

# (db.prepare: from its 9th call, past the 8 of the start-up, which refuses to start on it)
for fault in "db.step:ENOSPC:30:3" "db.step:EIO:30:3" "db.commit:EIO:5:2" "db.prepare:ENOMEM:9:2"; do
  echo "== $fault while submitting: refused requests, the daemon stays up, nothing acknowledged is lost =="
  rm -rf "$state"
  DEMQ_FAULT=$fault start_daemon --workers 0
  submit_all 20
  check [ -s refused.txt ] # the fault was hit
  check dq get /v1/status 'j["pid"]'
  check all_acked_there
  # what was refused is not half there: submitting it again creates it
  # (a request refused after its commit, when the job could not be read back, finds it there:
  # 200, the same job)
  while read -r s code; do
    check [ "$code" -ge 500 ]
    code=$(submit "$s")
    check [ "$code" = 201 -o "$code" = 200 ]
  done <refused.txt
  check dq get /v1/summary 'j["states"]["total"] == 20 or exit(1)'
  stop_daemon
done

echo "== crash at a commit: after the restart every acknowledged job is there =="
rm -rf "$state"
DEMQ_FAULT=db.commit:crash:12 start_daemon --workers 0
submit_all 20
check pids_gone "$dpid"
dpid=
check [ -s refused.txt ]
restart --workers 0
check all_acked_there
n_acked=$(wc -l <acked.txt)
check dq get /v1/summary 'j["states"]["total"] in ('"$n_acked"', '"$n_acked"' + 1) or exit(1)'
stop_daemon

echo "== the log cannot be written for a while: lines lost are counted, logging goes on =="
rm -rf "$state"
DEMQ_FAULT=log.write:ENOSPC:2:2 start_daemon --workers 1
check [ "$(submit 1)" = 201 ] # its attempt's start and end are logged
check dq wait "/v1/jobs/$(key_of 1)" 'j["job"]["state"] == "succeeded"' 120
stop_daemon
check grep -q "log line(s) lost" "$state/demqd.log"
check grep -q "stopped" "$state/demqd.log" # written after the loss, without a SIGHUP

for fault in "exec.spawn:EIO:1:2" "exec.mkdir:ENOSPC:1:2"; do
  echo "== $fault: the attempts fail, are retried, and the job finishes =="
  rm -rf "$state"
  DEMQ_FAULT=$fault start_daemon --workers 1 --retry-backoff 0.1 --max-attempts 5
  check [ "$(submit 1)" = 201 ]
  k=$(key_of 1)
  check dq wait "/v1/jobs/$k" 'j["job"]["state"] == "succeeded"' 120
  check dq get "/v1/jobs/$k" 'j["job"]["attempts"] == 3 or exit(1)'
  check dq get "/v1/jobs/$k" '[a["outcome"] for a in j["job"]["attempts_list"]] == ["spawn-error", "spawn-error", "succeeded"] or exit(1)'
  check dq get /v1/status 'j["pid"]'
  stop_daemon
done

echo "== crash at a worker's spawn: after the restart the job runs =="
rm -rf "$state"
DEMQ_FAULT=exec.spawn:crash:1 start_daemon --workers 1
submit 1 >/dev/null
check pids_gone "$dpid"
dpid=
restart --workers 1
k=$(dq get /v1/jobs 'j["jobs"][0]["key"]') # its submission was never answered
check dq wait "/v1/jobs/$k" 'j["job"]["state"] == "succeeded"' 120
stop_daemon
summary
