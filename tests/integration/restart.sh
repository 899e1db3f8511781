#!/usr/bin/env bash
# Checkpoints and exact restart of `demq-engine run` (docs/verification.md R1-R3, the checkpoint
# issue): R1 straight vs checkpoint + new process at the paper's parameters; R2 twenty
# SIGKILLs (half inside file writes) against an uninterrupted run, trajectory and final
# checkpoint compared; R3 truncated / byte-flipped checkpoints fall back, none valid starts
# over; a full disk (a real tmpfs) during a checkpoint; SIGTERM mid-cycle at N = 5000; the same
# files with --threads 2, and when a run is resumed with another thread count.
# usage: restart.sh DEMQ_ENGINE PACKING_5000 (a 5000-disk packing, tests/data/lammps/jam5000.data)
set -uo pipefail
engine=$(readlink -f "$1")
big_packing=$(readlink -f "$2")
here=$(cd "$(dirname "$0")" && pwd)
py=/usr/bin/python3 # Debian's, with h5py and numpy
work=$(mktemp -d /tmp/dqr.XXXXXX)
cleanup() {
  mountpoint -q "$work/full" 2>/dev/null && umount "$work/full"
  rm -rf "$work"
}
trap cleanup EXIT
cd "$work"
. "$here/lib.sh"
same() { "$py" "$here/same_content.py" "$1" "$2"; }
newest() { ls "$1"/checkpoints/ckpt-*.h5 | sort | tail -1; }

expect 0 "" -- "$engine" jam --mu 0.1 --seed 1 --n 256 --output p256.h5

echo "== R1: 2K steps straight vs K, checkpoint, new process, K (paper's I, Gamma, P, mu) =="
r1=(--packing p256.h5 --mu 0.1 --gamma 0.05 --seed 1 --cycles 1)
expect 75 "checkpointed" -- "$engine" run --job-dir r1a "${r1[@]}" --exit-after-steps 20000
expect 75 "checkpointed" -- "$engine" run --job-dir r1b "${r1[@]}" --exit-after-steps 10000
expect 75 "resuming from" -- "$engine" run --job-dir r1b --exit-after-steps 20000
check same r1a/checkpoints/ckpt-000000020000.h5 r1b/checkpoints/ckpt-000000020000.h5
# and the comparison can fail: the state at K is not the state at 2K
if same r1b/checkpoints/ckpt-000000010000.h5 r1b/checkpoints/ckpt-000000020000.h5 >/dev/null
then bad "R1 comparison cannot tell two states apart"; else ok; fi

echo "== checkpoint cadence: every cycle, but not within --checkpoint-min-wall (default 30 s) =="
cad=(--packing p256.h5 --mu 0.1 --gamma 0.05 --seed 1 --inertial-number 1e-2 --cycles 5)
expect 0 "" -- "$engine" run --job-dir cad30 "${cad[@]}"
expect 0 "" -- "$engine" run --job-dir cad0 "${cad[@]}" --checkpoint-min-wall 0
ncp() { "$py" -c 'import json,sys; print(json.load(open(sys.argv[1]))["checkpoints_this_process"])' "$1/result.json"; }
check [ "$(ncp cad30) $(ncp cad0)" = "2 6" ] # start and end; start, cycles 1-4, end
check cmp cad30/traj/strobe-000000.h5 cad0/traj/strobe-000000.h5
check [ "$(basename "$(newest cad30)")" = "$(basename "$(newest cad0)")" ]
check same "$(newest cad30)" "$(newest cad0)"
expect 64 "must be >= 0" -- "$engine" run --job-dir cadx "${cad[@]}" --checkpoint-min-wall -1

echo "== R2: 20 SIGKILLs, resumed each time, against an uninterrupted run =="
r2=(--packing p256.h5 --mu 0.1 --gamma 0.05 --seed 1 --inertial-number 1e-2 --cycles 40
    --hires-cycles 5,20 --segment-frames 8 --checkpoint-min-wall 0)
expect 0 "" -- "$engine" run --job-dir ref "${r2[@]}"
wall=$("$py" -c 'import json,sys; print(json.load(open(sys.argv[1]))["wall_s"])' ref/result.json)
echo "  uninterrupted: $wall s"
check python3 "$here/kill_resume.py" "$engine" killed 20 7 "$wall" -- "${r2[@]}"
list() { (cd "$1" && ls traj | sort); }
echo "  trajectory files: $(list ref | tr '\n' ' ')"
check [ "$(list ref)" = "$(list killed)" ]
for f in $(list ref); do check same "ref/traj/$f" "killed/traj/$f"; done
check [ "$(basename "$(newest ref)")" = "$(basename "$(newest killed)")" ]
check same "$(newest ref)" "$(newest killed)"

echo "== threads: the same files with 2 threads, and across a resume with another count =="
# N = 5000: a thread needs 2500 disks, so two run
rt=(--packing "$big_packing" --mu 0.1 --gamma 0.05 --seed 1
    --inertial-number 1e-2 --cycles 2 --hires-cycles 1 --segment-frames 1 --checkpoint-min-wall 0)
expect 0 "" -- "$engine" run --job-dir t1 "${rt[@]}"
expect 0 "" -- "$engine" run --job-dir t2 "${rt[@]}" --threads 2
check [ "$("$py" -c 'import json,sys; print(json.load(open(sys.argv[1]))["threads"])' t2/result.json)" = 2 ]
expect 75 "" -- "$engine" run --job-dir t21 "${rt[@]}" --threads 2 --exit-after-steps 8000
expect 0 "" -- "$engine" run --job-dir t21 --threads 1
for d in t2 t21; do
  check [ "$(list t1)" = "$(list $d)" ]
  for f in $(list t1); do check same "t1/traj/$f" "$d/traj/$f"; done
  check same "$(newest t1)" "$(newest $d)"
done
echo "  $(list t1 | wc -l) trajectory files each, the same content"

echo "== R3: damaged checkpoints =="
r3=(--checkpoint-min-wall 0 --packing p256.h5 --mu 0.1 --gamma 0.05 --seed 1 --inertial-number 1e-2 --cycles 3)
# checkpoints at steps 0, 6536 (cycle 1) and 10000; the newest two are kept
expect 75 "" -- "$engine" run --job-dir r3 "${r3[@]}" --exit-after-steps 10000
check [ "$(ls r3/checkpoints)" = "$(printf 'ckpt-000000006536.h5\nckpt-000000010000.h5')" ]
cp -a r3 r3-good
truncate -s -1000 r3/checkpoints/ckpt-000000010000.h5
expect 75 "not usable (truncated" -- "$engine" run --job-dir r3 --exit-after-steps 10000
grep -q "resuming from 'r3/checkpoints/ckpt-000000006536.h5'" err.txt && ok || bad "no fall back: $(cat err.txt)"
check same r3-good/checkpoints/ckpt-000000010000.h5 r3/checkpoints/ckpt-000000010000.h5
# one flipped byte anywhere: in the user block, HDF5 metadata, the data
size=$(stat -c %s r3-good/checkpoints/ckpt-000000010000.h5)
for off in 40 600 $((size / 3)) $((size / 2)) $((size - 200)); do
  rm -rf r3f && cp -a r3-good r3f
  "$py" -c "
import sys
p, off = sys.argv[1], int(sys.argv[2])
b = bytearray(open(p, 'rb').read()); b[off] ^= 0x10; open(p, 'wb').write(b)" \
    r3f/checkpoints/ckpt-000000010000.h5 "$off"
  expect 75 "not usable" -- "$engine" run --job-dir r3f --exit-after-steps 10000
  grep -q "resuming from 'r3f/checkpoints/ckpt-000000006536.h5'" err.txt && ok \
    || bad "byte $off flipped: no fall back: $(cat err.txt)"
done
# neither usable: start over, and say so
rm -rf r3n && cp -a r3-good r3n
truncate -s 100 r3n/checkpoints/ckpt-000000006536.h5
truncate -s 100 r3n/checkpoints/ckpt-000000010000.h5
expect 75 "no valid checkpoint" -- "$engine" run --job-dir r3n --exit-after-steps 10000
check same r3-good/checkpoints/ckpt-000000010000.h5 r3n/checkpoints/ckpt-000000010000.h5

echo "== a full disk during a checkpoint (tmpfs) =="
mkdir full
if mount -t tmpfs -o size=4m tmpfs full; then
  cp p256.h5 full/
  ( cd full && "$engine" run --job-dir job --packing p256.h5 "${r2[@]:2}" >../full.out 2>../full.err ) &
  pid=$!
  # once the job has checkpointed a few cycles, fill the disk
  for _ in $(seq 1 500); do
    [ "$(ls full/job/checkpoints 2>/dev/null | grep -c '\.h5$')" -ge 2 ] && break
    sleep 0.01
  done
  dd if=/dev/zero of=full/filler bs=16k 2>/dev/null
  wait "$pid"
  rc=$?
  echo "  worker exit $rc: $(grep -v '^$' full.err | tail -2 | tr '\n' ' ')"
  check [ "$rc" -eq 1 ]
  grep -q "No space left on device" full.err && ok || bad "no clear ENOSPC message: $(cat full.err)"
  grep -q "previous checkpoint is intact\|trajectory" full.err && ok || bad "message: $(cat full.err)"
  rm -f full/filler
  ( cd full && "$engine" run --job-dir job >../full2.out 2>../full2.err )
  check [ $? -eq 0 ]
  grep -q "resuming from" full2.err && ok || bad "did not resume: $(cat full2.err)"
  for f in $(list ref); do check same "ref/traj/$f" "full/job/traj/$f"; done
  check same "$(newest ref)" "$(newest full/job)"
  umount full
else
  bad "cannot mount a tmpfs (the test runs as root in CI)"
fi

echo "== SIGTERM mid-cycle at N = 5000 =="
big=(--packing "$big_packing" --mu 0.1 --gamma 0.05 --seed 1
     --inertial-number 1e-2 --cycles 1)
expect 75 "" -- "$engine" run --job-dir bigref "${big[@]}" --exit-after-steps 4000
"$engine" run --job-dir big "${big[@]}" --exit-after-steps 4000 >big.out 2>big.err &
pid=$!
for _ in $(seq 1 1000); do
  grep -q '"running"' big/progress 2>/dev/null && break
  sleep 0.01
done
sleep 0.3
t0=$(date +%s.%N)
kill -TERM "$pid"
wait "$pid"
rc=$?
t1=$(date +%s.%N)
secs=$("$py" -c "print('%.2f' % ($t1 - $t0))")
step=$(basename "$(newest big)" .h5)
echo "  exit $rc ${secs} s after SIGTERM, checkpoint $step"
check [ "$rc" -eq 75 ]
check "$py" -c "assert $secs < 5"
check [ "$step" != "ckpt-000000004000" ] # the signal, not the step limit, stopped it
expect 75 "resuming from" -- "$engine" run --job-dir big --exit-after-steps 4000
check same bigref/checkpoints/ckpt-000000004000.h5 big/checkpoints/ckpt-000000004000.h5

summary
