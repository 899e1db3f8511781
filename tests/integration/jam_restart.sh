#!/usr/bin/env bash
# Jamming checkpoints (issue 16 item 13, docs/verification.md R6): a job stopped while jamming
# (--exit-after-jam-steps, or SIGTERM) writes DIR/jam-checkpoint.h5 and exits 75 with the
# progress record 'checkpointed'; resumed, in one or several more processes, it makes the
# packing of an uninterrupted run byte for byte, and removes the jam checkpoint; a damaged jam
# checkpoint is set aside and the jam starts over, to the same packing.
# usage: jam_restart.sh DEMQ_ENGINE
set -uo pipefail
engine=$(readlink -f "$1")
here=$(cd "$(dirname "$0")" && pwd)
work=$(mktemp -d /tmp/dqj.XXXXXX)
trap 'rm -rf "$work"' EXIT
cd "$work"
. "$here/lib.sh"
# the shear is stopped after its first step: what is compared is the jam
job=(--mu 0.1 --gamma 0.05 --seed 3 --n 256 --exit-after-steps 1)
ckpt=jam-checkpoint.h5

echo "== uninterrupted, and the jam's length =="
expect 75 "checkpointed at cycle 0" -- "$engine" run --job-dir a "${job[@]}"
check test -f a/packing.h5
check test ! -e a/$ckpt
expect 0 "" -- "$engine" jam --mu 0.1 --seed 3 --n 256 --output p.h5
total=$(sed -n 's/.*"n_dem_steps": *\([0-9]*\).*/\1/p' out.txt)
echo "jam: $total DEM steps"
check test "$total" -gt 1000
# the job's jam is the protocol's with the same parameters
check cmp -s a/packing.h5 p.h5

echo "== stopped three times while jamming (a third, two thirds, just before the end) =="
s1=$((total / 3)) s2=$((2 * total / 3)) s3=$((total - 10))
expect 75 "checkpointed while jamming" -- "$engine" run --job-dir b "${job[@]}" \
  --exit-after-jam-steps $s1
check test -f b/$ckpt
check test ! -e b/packing.h5
check grep -q '"state": *"checkpointed"' b/progress
# its user block names the jam's DEM step, for demqd (schema/checkpoint.md)
at=$(sed -n 's/.*checkpointed while jamming, at DEM step \([0-9]*\);.*/\1/p' err.txt)
check [ "$(head -c 512 b/$ckpt | tr -d '\0' | sed -n 's/^jam_step //p')" = "${at:-none}" ]
cp b/$ckpt first.h5
expect 75 "resuming the jam" -- "$engine" run --job-dir b --exit-after-steps 1 \
  --exit-after-jam-steps $s2
# and the comparison can fail: the jam moved between the two stops
if cmp -s first.h5 b/$ckpt; then bad "the jam checkpoint did not change between stops"; else ok; fi
expect 75 "resuming the jam" -- "$engine" run --job-dir b --exit-after-steps 1 \
  --exit-after-jam-steps $s3
expect 75 "checkpointed at cycle 0" -- "$engine" run --job-dir b --exit-after-steps 1
check cmp b/packing.h5 a/packing.h5
check test ! -e b/$ckpt

echo "== SIGTERM while jamming (N = 1000: seconds of jamming) =="
big=(--mu 0.1 --gamma 0.05 --seed 4 --n 1000 --exit-after-steps 1)
expect 75 "" -- "$engine" run --job-dir ca "${big[@]}"
"$engine" run --job-dir cb "${big[@]}" >cb.out 2>cb.err &
pid=$!
for _ in $(seq 100); do [ -e cb/progress ] && break; sleep 0.05; done
sleep 0.5
kill -TERM $pid
wait $pid
got=$?
check test "$got" -eq 75
if grep -q "checkpointed while jamming" cb.err; then
  ok
  check test -f cb/$ckpt
else
  bad "SIGTERM 0.5 s in did not land in the jam: $(cat cb.err)"
fi
expect 75 "" -- "$engine" run --job-dir cb --exit-after-steps 1
check cmp cb/packing.h5 ca/packing.h5

echo "== a damaged jam checkpoint: set aside, the jam starts over =="
expect 75 "checkpointed while jamming" -- "$engine" run --job-dir d "${job[@]}" \
  --exit-after-jam-steps $s1
size=$(stat -c %s d/$ckpt)
printf '\xff' | dd of=d/$ckpt bs=1 seek=$((size / 2)) conv=notrunc status=none
expect 75 "not usable" -- "$engine" run --job-dir d --exit-after-steps 1
check test -f d/$ckpt.damaged
check cmp d/packing.h5 a/packing.h5

summary
