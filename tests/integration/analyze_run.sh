#!/usr/bin/env bash
# demq-engine analyze on a small real job (N = 256, 40 cycles at Gamma = 0.1, I = 2e-3, two
# high-resolution cycles, segments of 10 frames): analyze_check.py compares analysis.h5 and the
# CSV with the trajectory's own observables (phi, Dx2(1)) and recomputes the rest with numpy;
# then a job still running (a .tmp segment, no result.json), and the exit statuses of bad
# input: no directory, no trajectory, a missing segment, a file that is not HDF5, usage.
# usage: analyze_run.sh DEMQ_ENGINE
set -uo pipefail
engine=$(readlink -f "$1")
here=$(cd "$(dirname "$0")" && pwd)
py=/usr/bin/python3 # Debian's, with h5py and numpy
work=$(mktemp -d /tmp/dqa.XXXXXX)
trap 'rm -rf "$work"' EXIT
cd "$work"
. "$here/lib.sh"

expect 0 "" -- "$engine" jam --mu 0.1 --seed 1 --n 256 --output p256.h5
expect 0 "" -- "$engine" run --job-dir job --mu 0.1 --seed 1 --n 256 --packing p256.h5 \
  --inertial-number 2e-3 --gamma 0.1 --cycles 40 --hires-cycles 3,20 --segment-frames 10
# --transient 1: G_s, the stationary MSD and the late clustering level from t_w = 10
expect 0 "" -- "$engine" analyze --job-dir job --transient 1
cat out.txt
if "$py" "$here/analyze_check.py" job 1; then ok; else bad "analyze_check.py job"; fi

# a job still running: complete segments only, a .tmp is ignored, is_complete false
cp -r job running
rm running/result.json running/traj/strobe-000040.h5
head -c 1000 job/traj/strobe-000030.h5 >running/traj/strobe-000040.h5.tmp
expect 0 "" -- "$engine" analyze --job-dir running
grep -q '"n_frames":40,' out.txt && grep -q '"is_complete":false' out.txt && ok ||
  bad "running job: $(cat out.txt)"
"$py" - <<'PY' && ok || bad "running job: analysis.h5"
import h5py, numpy as np
a = h5py.File("running/analysis.h5", "r")
assert a["/demq"].attrs["n_frames"] == 40 and a["/demq"].attrs["is_complete"] == 0
assert np.isnan(a["/cycles/dx2"][-1]) and np.isnan(a["/cycles/dr2_cg"][-15:]).all()
print("  running job: 40 frames analysed, last dx2 and last 15 dr2_cg NaN")
PY

# too few frames for the windows: NaN and said so
mkdir -p short/traj
cp job/traj/strobe-000000.h5 short/traj/
expect 0 "" -- "$engine" analyze --job-dir short
grep -q "fewer than 2 t_f frames" out.txt && ok || bad "short job: $(cat out.txt)"

# bad input
expect 66 "no job directory" -- "$engine" analyze --job-dir nowhere
mkdir -p empty
expect 66 "cannot open" -- "$engine" analyze --job-dir empty
mkdir -p empty/traj
expect 66 "no 'strobe-\*.h5'" -- "$engine" analyze --job-dir empty
cp -r job gap
rm gap/traj/strobe-000020.h5
expect 65 "missing" -- "$engine" analyze --job-dir gap
cp -r job junk
echo "not hdf5" >junk/traj/strobe-000010.h5
expect 65 "not an HDF5 file" -- "$engine" analyze --job-dir junk
[ ! -e gap/analysis.h5.tmp ] && [ ! -e junk/analysis.h5.tmp ] && ok || bad "a refused analysis left a .tmp"
expect 64 "required" -- "$engine" analyze
expect 64 "" -- "$engine" analyze --job-dir job --bogus
expect 64 "unexpected" -- "$engine" analyze --job-dir job extra
expect 64 "non-negative integer" -- "$engine" analyze --job-dir job --msd-every -1
expect 0 "" -- "$engine" analyze --help
grep -q -- "--job-dir" out.txt && ok || bad "analyze --help lacks --job-dir"

summary
