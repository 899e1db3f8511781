#!/usr/bin/env bash
# demq-engine run, the whole shear job through its command line and files (issue: shear
# protocol). N = 256 disks at I = 2e-3 (five times the paper's rate ... a hundred times, see
# docs/shear.md): a jammed packing, a small-Gamma job with a high-resolution cycle and a
# progress descriptor, a large-Gamma job, a dilute cell; then the checks of shear_check.py on
# the files (h5py), the exit statuses of bad parameters, a finished directory that is never
# rewritten, and a strain-length job resumed with its --strain.
# usage: shear_run.sh DEMQ_ENGINE
set -uo pipefail
engine=$(readlink -f "$1")
here=$(cd "$(dirname "$0")" && pwd)
py=/usr/bin/python3 # Debian's, with h5py and numpy
work=$(mktemp -d /tmp/dqs.XXXXXX)
trap 'rm -rf "$work"' EXIT
cd "$work"
. "$here/lib.sh"

# results of the python checks count as one test each, their own lines are shown
pycheck() {
  if "$py" "$here/shear_check.py" "$@"; then ok; else bad "shear_check.py $*"; fi
}

expect 0 "" -- "$engine" jam --mu 0.1 --seed 1 --n 256 --output p256.h5
common=(--mu 0.1 --seed 1 --n 256 --packing p256.h5 --inertial-number 2e-3)
expect 0 "" -- "$engine" run --job-dir small "${common[@]}" --gamma 0.02 --cycles 30 \
  --hires-cycles 3 --progress-fd 3 --progress-interval 0.2 3>fd.log
cat out.txt
expect 0 "" -- "$engine" run --job-dir large "${common[@]}" --gamma 0.15 --cycles 4
cat out.txt
pycheck small small large

# the progress descriptor: JSON lines, running then finished
if "$py" - fd.log <<'PY'; then ok; else bad "progress lines on the descriptor"; fi
import json, sys
lines = [json.loads(l) for l in open(sys.argv[1])]
states = [l["state"] for l in lines]
print("  progress lines: %d, states %s" % (len(lines), sorted(set(states))))
assert "running" in states and states[-1] == "finished", states
assert all("cycle" in l and "phi" in l and "eta_s" in l for l in lines if l["state"] == "running")
PY

# a dilute cell (a 16 x 16 lattice of spacing 5, no contacts): no non-affine motion. The drive,
# not the barostat, is under test: a slow barostat keeps the lattice apart (the default, seeing
# no pressure, closes the cell within a cycle, as a barostat should; test_shear does the same)
"$py" - <<'PY'
n, a = 16, 5.0
with open("dilute.data", "w") as f:
    f.write("dilute lattice\n\n%d atoms\n2 atom types\n\n" % (n * n))
    f.write("0 %r xlo xhi\n0 %r ylo yhi\n-0.5 0.5 zlo zhi\n\nAtoms # sphere\n\n" % (n * a, n * a))
    for i in range(n * n):
        big = (i + i // n) % 2
        f.write("%d %d %r 1 %r %r 0\n" % (i + 1, 1 + big, 2.8 if big else 2.0,
                                          (i % n + 0.5) * a, (i // n + 0.5) * a))
PY
expect 0 "" -- "$engine" run --job-dir dilute --mu 0.3 --seed 1 --packing dilute.data \
  --gamma 0.03 --inertial-number 1e-2 --cycles 2 --barostat-time 1e4
pycheck dilute dilute

# bad parameters: 65; usage: 64; nothing is written for them
expect 65 "Gamma" -- "$engine" run --job-dir e1 --mu 0.1 --gamma 0 --seed 1 --n 256
expect 65 "Gamma" -- "$engine" run --job-dir e1 --mu 0.1 --gamma 1.5 --seed 1 --n 256
expect 65 "Gamma" -- "$engine" run --job-dir e1 --mu 0.1 --gamma nan --seed 1 --n 256
expect 65 "mu" -- "$engine" run --job-dir e1 --mu -0.1 --gamma 0.1 --seed 1 --n 256
expect 65 "mu" -- "$engine" run --job-dir e1 --mu nan --gamma 0.1 --seed 1 --n 256
expect 65 "too small" -- "$engine" run --job-dir e1 --mu 0.1 --gamma 0.1 --seed 1 --n 20
expect 65 "pressure" -- "$engine" run --job-dir e1 --mu 0.1 --gamma 0.1 --seed 1 --pressure -1
expect 65 "cap" -- "$engine" run --job-dir e1 --mu 0.1 --gamma 0.1 --seed 1 --cycles 20000
expect 65 "hires" -- "$engine" run --job-dir e1 --mu 0.1 --gamma 0.1 --seed 1 --cycles 5 \
  --hires-cycles 7
expect 65 "packing" -- "$engine" run --job-dir e1 --mu 0.1 --gamma 0.1 --seed 1 --n 300 \
  --packing p256.h5 --cycles 1
expect 64 "required" -- "$engine" run --mu 0.1 --gamma 0.1 --seed 1
expect 64 "needs --mu" -- "$engine" run --job-dir e2 --gamma 0.1 --seed 1
expect 64 "not both" -- "$engine" run --job-dir e2 --mu 0.1 --gamma 0.1 --seed 1 --cycles 2 \
  --strain 4
expect 64 "descriptor" -- "$engine" run --job-dir e2 --mu 0.1 --gamma 0.1 --seed 1 \
  --progress-fd 99
expect 64 "number" -- "$engine" run --job-dir e2 --mu abc --gamma 0.1 --seed 1
expect 64 "hires" -- "$engine" run --job-dir e2 --mu 0.1 --gamma 0.1 --seed 1 --hires-cycles 3-1
[ ! -e e2 ] && ok || bad "a refused command created its job directory"
expect 66 "missing.h5" -- "$engine" run --job-dir e3 --mu 0.1 --gamma 0.1 --seed 1 \
  --packing missing.h5
expect 0 "" -- "$engine" run --help
grep -q -- "--hires-cycles" out.txt && ok || bad "run --help lacks --hires-cycles"

# a finished job directory is never rewritten: same parameters -> 0 and nothing touched;
# conflicting ones -> 65
sum() { find small -type f -exec sha256sum {} + | sort; }
before=$(sum)
expect 0 "finished" -- "$engine" run --job-dir small
expect 0 "finished" -- "$engine" run --job-dir small --mu 0.1 --gamma 0.02
expect 65 "conflicts" -- "$engine" run --job-dir small --gamma 0.05
expect 65 "conflicts" -- "$engine" run --job-dir small --cycles 31
[ "$before" = "$(sum)" ] && ok || bad "a finished job directory was rewritten"

# a strain-length job records its strain in params.json, so that a resume told --strain again
# (as every attempt the daemon starts is) is the same job; another strain conflicts
expect 75 "checkpointed" -- "$engine" run --job-dir strain "${common[@]}" --gamma 0.1 \
  --strain 0.8 --exit-after-steps 3000
grep -q '"strain": 0.80000000000000004' strain/params.json && ok || bad "no strain in params.json"
expect 0 "resuming from" -- "$engine" run --job-dir strain "${common[@]}" --gamma 0.1 --strain 0.8
expect 65 "conflicts" -- "$engine" run --job-dir strain --strain 0.9
expect 0 "finished" -- "$engine" run --job-dir strain --strain 0.8

summary
