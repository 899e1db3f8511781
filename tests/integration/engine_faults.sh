#!/usr/bin/env bash
# engine_faults.sh - `demq-engine run` through the failure points of its checkpoint and
# trajectory writes (schema/contract/fault.h; a DEMQ_FAULTS build): each write, fsync, close,
# rename and directory fsync fails with ENOSPC or EIO, or the process is killed there (crash).
# An errno fault ends the run with exit 1 and a message naming the file and the error, leaves
# no .tmp behind and the previous checkpoint intact; after a crash or an error the job resumes
# and finishes with the same trajectory files and final checkpoint, bit for bit, as a run
# that was never interrupted: nothing is lost, nothing is half-written.
# usage: engine_faults.sh DEMQ_ENGINE PACKING
set -uo pipefail
engine=$(readlink -f "$1")
packing=$(readlink -f "$2")
here=$(cd "$(dirname "$0")" && pwd)
py=/usr/bin/python3 # Debian's, with h5py and numpy
work=$(mktemp -d /tmp/dqf.XXXXXX)
trap 'rm -rf "$work"' EXIT
cd "$work"
. "$here/lib.sh"
same() { "$py" "$here/same_content.py" "$1" "$2" >/dev/null; }
list() { (cd "$1" && ls traj checkpoints); }
newest() { ls "$1"/checkpoints/ckpt-*.h5 | sort | tail -1; }
r=(--packing "$packing" --mu 0.1 --gamma 0.05 --seed 1 --inertial-number 1e-2 --cycles 3
   --hires-cycles 2 --segment-frames 8 --checkpoint-min-wall 0)

expect 0 "" -- "$engine" run --job-dir ref "${r[@]}"
# the same files as ref: names (no .tmp left), trajectories and the final checkpoint
same_as_ref() {
  [ "$(list ref)" = "$(list "$1")" ] || { echo "  files: $(list "$1" | tr '\n' ' ')"; return 1; }
  for f in ref/traj/*; do same "$f" "$1/traj/${f##*/}" || return 1; done
  same "$(newest ref)" "$(newest "$1")"
}

n=0
for fault in ckpt.write:ENOSPC:1:1 ckpt.write:ENOSPC:3:1 ckpt.fsync:EIO:2:1 ckpt.close:EIO:2:1 \
             ckpt.rename:ENOSPC:3:1 ckpt.dirsync:EIO:2:1 traj.write:ENOSPC:1:1 traj.write:EIO:2:1 \
             traj.fsync:ENOSPC:1:1 traj.close:EIO:2:1 traj.rename:EIO:1:1 traj.dirsync:EIO:2:1; do
  n=$((n + 1))
  echo "== $fault: exit 1 with the reason, nothing half-written; resumed, the same files =="
  errno=${fault#*:}
  errno=${errno%%:*}
  msg=$([ "$errno" = ENOSPC ] && echo "No space left on device" || echo "Input/output error")
  DEMQ_FAULT=$fault expect 1 "$msg" -- "$engine" run --job-dir "f$n" "${r[@]}"
  check [ -z "$(find "f$n" -name '*.tmp')" ]
  # the checkpoints left are whole: each is the uninterrupted run's of that step (or one it
  # has since pruned, which must still open)
  for c in "f$n"/checkpoints/*; do
    [ -e "$c" ] || continue
    if [ -e "ref/checkpoints/${c##*/}" ]; then check same "$c" "ref/checkpoints/${c##*/}"
    else check "$py" -c 'import h5py, sys; h5py.File(sys.argv[1], "r")["/"]' "$c"; fi
  done
  expect 0 "" -- "$engine" run --job-dir "f$n" "${r[@]}"
  check same_as_ref "f$n"
done

for fault in ckpt.write:crash:1 ckpt.write:crash:3 ckpt.fsync:crash:2 ckpt.rename:crash:2 \
             ckpt.dirsync:crash:3 traj.write:crash:1 traj.fsync:crash:2 traj.rename:crash:1 \
             traj.dirsync:crash:2; do
  n=$((n + 1))
  echo "== $fault: killed there (SIGKILL); resumed, the same files =="
  DEMQ_FAULT=$fault expect 137 "crash at '${fault%%:*}'" -- "$engine" run --job-dir "f$n" "${r[@]}"
  expect 0 "" -- "$engine" run --job-dir "f$n" "${r[@]}"
  check same_as_ref "f$n"
done
echo "== the jam checkpoint (jam-checkpoint.h5) through the same points =="
# a job jammed from its seed (N = 256), stopped while jamming; what is compared is the packing
jam=(--mu 0.1 --gamma 0.05 --seed 3 --n 256 --exit-after-steps 1)
jc=jam-checkpoint.h5
expect 75 "checkpointed at cycle 0" -- "$engine" run --job-dir jref "${jam[@]}"
expect 0 "" -- "$engine" jam --mu 0.1 --seed 3 --n 256 --output jref.h5
total=$(sed -n 's/.*"n_dem_steps": *\([0-9]*\).*/\1/p' out.txt)
s1=$((total / 3)) s2=$((2 * total / 3))
for fault in ckpt.write:ENOSPC:1:1 ckpt.fsync:EIO:1:1 ckpt.close:EIO:1:1 ckpt.rename:ENOSPC:1:1 \
             ckpt.dirsync:EIO:1:1; do
  n=$((n + 1))
  errno=${fault#*:}
  errno=${errno%%:*}
  msg=$([ "$errno" = ENOSPC ] && echo "No space left on device" || echo "Input/output error")
  echo "== $fault at the first jam checkpoint: exit 1, no checkpoint claimed; started over, the same packing =="
  DEMQ_FAULT=$fault expect 1 "jamming checkpoint at DEM step [0-9]* not written: .*$msg" -- \
    "$engine" run --job-dir "f$n" "${jam[@]}" --exit-after-jam-steps $s1
  check [ -z "$(find "f$n" -name '*.tmp')" ]
  # (a failed directory fsync leaves the renamed file, whole: the next run may resume from it)
  check [ "$(grep -c '"state": *"checkpointed"' "f$n/progress" 2>/dev/null)" = 0 ]
  expect 75 "checkpointed at cycle 0" -- "$engine" run --job-dir "f$n" --exit-after-steps 1
  check cmp "f$n/packing.h5" jref/packing.h5
  check test ! -e "f$n/$jc"
done
n=$((n + 1))
echo "== ckpt.write:ENOSPC at the second jam checkpoint: the first is left intact =="
expect 75 "checkpointed while jamming" -- "$engine" run --job-dir "f$n" "${jam[@]}" \
  --exit-after-jam-steps $s1
cp "f$n/$jc" first.h5
DEMQ_FAULT=ckpt.write:ENOSPC:1:1 expect 1 "No space left on device" -- \
  "$engine" run --job-dir "f$n" --exit-after-steps 1 --exit-after-jam-steps $s2
check cmp "f$n/$jc" first.h5
check [ -z "$(find "f$n" -name '*.tmp')" ]
expect 75 "resuming the jam" -- "$engine" run --job-dir "f$n" --exit-after-steps 1
check cmp "f$n/packing.h5" jref/packing.h5
for fault in ckpt.write:crash:1 ckpt.fsync:crash:1 ckpt.rename:crash:1 ckpt.dirsync:crash:1; do
  n=$((n + 1))
  echo "== $fault at a jam checkpoint: killed there; resumed, the same packing =="
  DEMQ_FAULT=$fault expect 137 "crash at '${fault%%:*}'" -- "$engine" run --job-dir "f$n" "${jam[@]}" \
    --exit-after-jam-steps $s1
  expect 75 "checkpointed at cycle 0" -- "$engine" run --job-dir "f$n" --exit-after-steps 1
  check cmp "f$n/packing.h5" jref/packing.h5
done

# and the comparison can fail: another seed's files are not the same
expect 0 "" -- "$engine" run --job-dir other "${r[@]}" --seed 2
if same_as_ref other >/dev/null; then bad "same_as_ref cannot tell two runs apart"; else ok; fi
summary
