# slurm_lib.sh - what the tests of demqd's Slurm executor share (sourced after lib.sh): a work
# directory from mktemp -d /tmp/dq.XXXXXX (Unix socket paths are short; munged wants it
# searchable by all), a one-node cluster of its own (scripts/slurm-local, its own port) and the
# daemons the test starts, all stopped in the EXIT trap; the API client dq.py, the database,
# and the comparisons with jobs run alone. Needs root and Debian's slurm-wlm and munge.
# usage of a test: slurm_TEST.sh DEMQD DEMQ_ENGINE PACKING SCRIPTS_DIR
demqd=$(readlink -f "$1")
engine=$(readlink -f "$2")
packing=$(readlink -f "$3")
scripts=$(readlink -f "$4")
here=$(cd "$(dirname "$0")" && pwd)
sl=$scripts/slurm-local
py=/usr/bin/python3 # Debian's, with h5py for same_content.py
work=$(mktemp -d /tmp/dq.XXXXXX)
chmod 711 "$work"
c=$work/c # the cluster
state=$work/s
sock=$state/demqd.sock
dpid=
slurm_cleanup() {
  if [ -n "$dpid" ] && kill -0 "$dpid" 2>/dev/null; then kill -KILL "$dpid"; fi
  if [ "$failed" -ne 0 ]; then
    echo "--- demqd.err (tail):" && tail -n 40 "$work/demqd.err" 2>/dev/null
    [ -d "$c/log" ] && echo "--- slurmctld.log (tail):" && tail -n 20 "$c/log/slurmctld.log"
  fi
  "$sl" start "$c" >/dev/null 2>&1 # a stopped daemon first: stop needs slurmd to end jobs
  "$sl" stop "$c" >/dev/null 2>&1
  rm -rf "$work"
}
trap slurm_cleanup EXIT
cd "$work" || exit 1
for p in slurmctld slurmd munged sbatch squeue scancel; do
  command -v "$p" >/dev/null || { bad "no $p: run scripts/install-deps"; summary; exit 1; }
done
dq() { "$py" "$here/dq.py" "$1" "$sock" "${@:2}"; }
same() { "$py" "$here/same_content.py" "$1" "$2"; }
db() {
  "$py" -c 'import sqlite3, sys
c = sqlite3.connect("file:" + sys.argv[1] + "?mode=ro", uri=True)
print("\n".join(" ".join(str(x) for x in row) for row in c.execute(sys.argv[2])))' \
    "$state/demq.db" "$1"
}
phase() { echo "-- $* (at ${SECONDS} s)"; }
eq() { if [ "$2" = "$3" ]; then ok; else bad "$1: got '$2', want '$3'"; fi; }
# wait_for SECONDS COMMAND...: poll every 0.2 s until COMMAND succeeds; status 1 on timeout
wait_for() {
  local deadline=$((SECONDS + $1))
  shift
  until "$@"; do
    [ "$SECONDS" -lt "$deadline" ] || return 1
    sleep 0.2
  done
}

# start_cluster [VAR=VALUE...]: slurm-local on a free even port (slurmd takes the next)
start_cluster() {
  local try
  for _ in 1 2 3 4 5 6; do
    try=$((7000 + 2 * ((RANDOM + $$) % 500)))
    if env SLURM_LOCAL_PORT=$try "$@" "$sl" start "$c" >"$work/start.out" 2>"$work/start.err"; then
      export SLURM_LOCAL_PORT=$try
      eval "$(cat "$work/start.out")"
      return 0
    fi
    grep -q "in use" "$work/start.err" || break
  done
  bad "slurm-local start failed: $(cat "$work/start.err")"
  summary
  exit 1
}
daemon_pid() { cat "$c/run/$1.pid"; }

# start_daemon ARGS...: demqd with the Slurm executor, in the background, until it answers;
# one poll a second, records waited for 5 s, checkpoints every cycle
start_daemon() {
  "$demqd" --state-dir "$state" --executor slurm --slurm-poll 1 --slurm-exit-grace 5 \
    --checkpoint-min-wall 0 --progress-interval 0.5 --retry-backoff 1 "$@" \
    2>>"$work/demqd.err" &
  dpid=$!
  dq up 30 || { bad "demqd did not come up: $(tail -5 "$work/demqd.err")"; summary; exit 1; }
}
stop_daemon() {
  kill -TERM "$dpid"
  wait "$dpid"
  local rc=$?
  dpid=
  [ "$rc" -eq 0 ] && ok || bad "demqd exited $rc after SIGTERM: $(tail -5 "$work/demqd.err")"
}
# submit JSON: the new job's key on stdout
submit() {
  dq req POST /v1/jobs "$1" | sed 's/^[0-9]* //' |
    "$py" -c 'import json, sys; print(json.load(sys.stdin)["job"]["key"])'
}
job() { dq get "/v1/jobs/$1" "$2"; }
common='"n":256,"inertial_number":0.01,"packing":"'"$packing"'"'

# same_traj DIR_A DIR_B: the same trajectory files, each the same content
same_traj() {
  local la lb f
  la=$(cd "$1/traj" && ls | sort) lb=$(cd "$2/traj" && ls | sort)
  [ -n "$la" ] && [ "$la" = "$lb" ] || { echo "trajectory files differ: $la / $lb"; return 1; }
  for f in $la; do same "$1/traj/$f" "$2/traj/$f" >/dev/null || { echo "$1/traj/$f differs"; return 1; }; done
}
# same_as_alone KEY CYCLES: the job's trajectory and parameters are those of the same job run
# alone with `demq-engine run` (uninterrupted, default kernel), bit for bit
same_as_alone() {
  local k=$1 mu gamma seed
  read -r mu gamma seed < <(job "$k" 'repr(j["job"]["mu"]), repr(j["job"]["gamma"]), j["job"]["seed"]')
  if [ ! -d "alone-$k" ]; then
    "$engine" run --job-dir "alone-$k" --mu "$mu" --gamma "$gamma" --seed "$seed" --n 256 \
      --inertial-number 0.01 --cycles "$2" --packing "$packing" >/dev/null 2>"alone-$k.err" ||
      { echo "the job alone failed: $(cat "alone-$k.err")"; return 1; }
  fi
  same_traj "$state/jobs/$k" "alone-$k" && cmp -s "$state/jobs/$k/params.json" "alone-$k/params.json"
}

# an engine that alternates its contact kernel from run to run of a job (the default, AVX-512
# where the CPU has it, then DEMQ_KERNEL=scalar, ...), as a job that moves between nodes with
# and without AVX-512 would; each run noted in JOBDIR/kernels.log
make_alternating_engine() {
  cat >"$work/engine-alt" <<EOF
#!/bin/sh
[ "\$1" = run ] || exec "$engine" "\$@"
dir=\$3
n=\$(cat "\$dir/.runs" 2>/dev/null || echo 0)
echo \$((n + 1)) >"\$dir/.runs"
if [ \$((n % 2)) -eq 1 ]; then DEMQ_KERNEL=scalar; export DEMQ_KERNEL; fi
echo "run \$((n + 1)) kernel \${DEMQ_KERNEL:-default} restart \${SLURM_RESTART_COUNT:-0}" >>"\$dir/kernels.log"
exec "$engine" "\$@"
EOF
  chmod +x "$work/engine-alt"
}
