# daemon_lib.sh - what the demqd tests share (sourced after lib.sh): a work directory under
# /tmp (socket paths must stay under 108 bytes), starting and stopping the daemons they own,
# the API client dq.py. usage of a test: TEST.sh DEMQD DEMQ_ENGINE PACKING
demqd=$(readlink -f "$1")
engine=$(readlink -f "$2")
packing=$(readlink -f "$3")
here=$(cd "$(dirname "$0")" && pwd)
py=/usr/bin/python3 # Debian's, with h5py for same_content.py
work=$(mktemp -d /tmp/dqd.XXXXXX)
state=$work/s
sock=$state/demqd.sock
dpid=
cleanup() {
  if [ -n "$dpid" ] && kill -0 "$dpid" 2>/dev/null; then kill -KILL "$dpid"; fi
  rm -rf "$work"
}
trap cleanup EXIT
cd "$work"
dq() { "$py" "$here/dq.py" "$1" "$sock" "${@:2}"; }
same() { "$py" "$here/same_content.py" "$1" "$2"; }

# start_daemon ARGS...: in the background, until its socket answers
start_daemon() {
  # a checkpoint every cycle, whatever it costs: the tests kill jobs seconds long mid-run
  "$demqd" --state-dir "$state" --checkpoint-min-wall 0 "$@" 2>>"$work/demqd.err" &
  dpid=$!
  dq up 30 || { bad "demqd did not come up: $(tail -5 "$work/demqd.err")"; summary; exit 1; }
}

# stop_daemon: SIGTERM, then its exit status must be 0
stop_daemon() {
  kill -TERM "$dpid"
  wait "$dpid"
  local rc=$?
  dpid=
  [ "$rc" -eq 0 ] && ok || bad "demqd exited $rc after SIGTERM: $(tail -5 "$work/demqd.err")"
}

# pids_gone PID...: every process has exited (bounded polling, 10 s)
pids_gone() {
  for _ in $(seq 100); do
    local alive=0
    for p in "$@"; do kill -0 "$p" 2>/dev/null && alive=1; done
    [ "$alive" -eq 0 ] && return 0
    sleep 0.1
  done
  return 1
}

# same_traj DIR_A DIR_B: the same trajectory files, each the same content
same_traj() {
  local la lb f
  la=$(cd "$1/traj" && ls | sort) lb=$(cd "$2/traj" && ls | sort)
  [ -n "$la" ] && [ "$la" = "$lb" ] || { echo "trajectory files differ: $la / $lb"; return 1; }
  for f in $la; do same "$1/traj/$f" "$2/traj/$f" >/dev/null || { echo "$1/traj/$f differs"; return 1; }; done
}
