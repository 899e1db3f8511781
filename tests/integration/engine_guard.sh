#!/usr/bin/env bash
# engine_guard.sh - what `demq-engine run` checks before it touches a job directory
# (schema/job.md): never two engines at once (the fcntl lock on DIR/lock: a second one exits
# 69 and writes nothing; the lock goes with its holder, also after SIGKILL), never a resume by
# another engine version (params.json's or a checkpoint's engine_version edited: 65, nothing
# changed), and the same bits on any CPU (a job checkpointed with the AVX-512 kernel, where
# there is one, and resumed with DEMQ_KERNEL=scalar, as on a node without it, is the
# uninterrupted run bit for bit).
# usage: engine_guard.sh DEMQ_ENGINE PACKING
set -uo pipefail
engine=$(readlink -f "$1")
packing=$(readlink -f "$2")
here=$(cd "$(dirname "$0")" && pwd)
py=/usr/bin/python3 # Debian's, with h5py
work=$(mktemp -d /tmp/dq.XXXXXX)
trap 'rm -rf "$work"' EXIT
cd "$work"
. "$here/lib.sh"
same() { "$py" "$here/same_content.py" "$1" "$2"; }
job=(--mu 0.1 --gamma 0.05 --seed 1 --n 256 --inertial-number 0.01 --packing "$packing"
  --checkpoint-min-wall 0)
# wait_for SECONDS COMMAND...: poll every 0.1 s until COMMAND succeeds
wait_for() {
  local deadline=$((SECONDS + $1))
  shift
  until "$@"; do
    [ "$SECONDS" -lt "$deadline" ] || return 1
    sleep 0.1
  done
}
running() { grep -q '"state": *"running"' "$1/progress" 2>/dev/null; }
listing() { (cd "$1" && find . -type f ! -name progress ! -name lock -printf '%p %s %T@\n' | sort); }
# same_job DIR_A DIR_B: the same trajectory files, the same content, and the same final state
same_job() {
  local f
  for f in $(cd "$1/traj" && ls); do same "$1/traj/$f" "$2/traj/$f" || return 1; done
  [ "$(cd "$1/traj" && ls)" = "$(cd "$2/traj" && ls)" ] || return 1
  same "$(ls "$1"/checkpoints/ckpt-*.h5 | tail -1)" "$(ls "$2"/checkpoints/ckpt-*.h5 | tail -1)"
}

echo "== the reference: the job uninterrupted =="
expect 0 "" -- "$engine" run --job-dir ref "${job[@]}" --cycles 6

echo "== a second engine on a running job's directory: exit 69, nothing written =="
"$engine" run --job-dir a "${job[@]}" --cycles 2000 2>a.err &
first=$!
wait_for 60 running a || bad "the first engine did not start: $(cat a.err)"
kill -STOP "$first" # frozen, it writes nothing meanwhile, and still holds the lock
before=$(listing a)
expect 69 "job directory 'a' is in use by another demq-engine ({\"host\": \"$(hostname)\", \"pid\": $first," -- \
  "$engine" run --job-dir a
expect 69 "refusing to run it twice at once" -- "$engine" run --job-dir a "${job[@]}" --cycles 2000
eq() { if [ "$2" = "$3" ]; then ok; else bad "$1: got '$2', want '$3'"; fi; }
eq "files of a after the refused engines" "$(listing a)" "$before"
# the lock goes with its holder, however it ends: SIGKILL, then a resume runs
kill -KILL "$first"
wait "$first" 2>/dev/null
expect 75 "resuming from" -- "$engine" run --job-dir a --exit-after-steps 1
check grep -q '"pid": [0-9]*' a/lock

echo "== two engines started together on a new directory: one runs it, the other exits 69 =="
for i in 1 2 3; do
  "$engine" run --job-dir "race$i" "${job[@]}" --cycles 3 >/dev/null 2>"race$i.1.err" &
  p1=$!
  "$engine" run --job-dir "race$i" "${job[@]}" --cycles 3 >/dev/null 2>"race$i.2.err" &
  p2=$!
  wait "$p1"
  s1=$?
  wait "$p2"
  s2=$?
  # the loser may also come after the winner finished: then the job is done (0, nothing to do)
  case "$s1 $s2" in
  "0 69" | "69 0" | "0 0") ok ;;
  *) bad "race $i: statuses $s1 $s2: $(cat "race$i".*.err)" ;;
  esac
done
expect 0 "" -- "$engine" run --job-dir ref3 "${job[@]}" --cycles 3
for i in 1 2 3; do check same_job "race$i" ref3; done

echo "== another engine version: refused with 65, nothing changed =="
expect 75 "checkpointed" -- "$engine" run --job-dir v1 "${job[@]}" --cycles 6 --exit-after-steps 15000
cp -a v1 v2
sed -i 's/"engine_version": "[^"]*"/"engine_version": "0.0.9"/' v1/params.json
before=$(listing v1)
expect 65 "'v1/params.json' was written by demq-engine 0.0.9, this is" -- "$engine" run --job-dir v1
eq "files of v1 after the refusal" "$(listing v1)" "$before"
ck=$(ls v2/checkpoints/ckpt-*.h5 | tail -1)
"$py" -c 'import h5py, numpy, sys
with h5py.File(sys.argv[1], "r+") as f:
    f.attrs["engine_version"] = numpy.bytes_(b"0.0.9")' "$ck"
before=$(listing v2)
expect 65 "'$ck' was written by demq-engine 0.0.9" -- "$engine" run --job-dir v2
check grep -q "continued only by the engine version that started it" err.txt
eq "files of v2 after the refusal (no checkpoint set aside)" "$(listing v2)" "$before"

echo "== the same bits on another CPU: checkpointed with the default kernel, resumed scalar =="
expect 0 "" -- "$engine" bench --n 256 --steps 10
echo "  default kernel here: $("$py" -c 'import json,sys; print(json.load(open(sys.argv[1]))["kernel"])' out.txt)"
DEMQ_KERNEL=scalar expect 0 "" -- "$engine" bench --n 256 --steps 10
check grep -q '"kernel": *"scalar"' out.txt
expect 75 "checkpointed" -- "$engine" run --job-dir k "${job[@]}" --cycles 6 --exit-after-steps 15000
DEMQ_KERNEL=scalar expect 75 "resuming from" -- "$engine" run --job-dir k --exit-after-steps 30000
expect 0 "resuming from" -- "$engine" run --job-dir k
check same_job k ref
# and the comparison can fail: another job differs
expect 0 "" -- "$engine" run --job-dir other "${job[@]}" --cycles 6 --gamma 0.06
if same_job k other >/dev/null 2>&1; then bad "same_job cannot tell two jobs apart"; else ok; fi
summary
