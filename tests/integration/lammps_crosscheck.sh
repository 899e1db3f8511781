#!/usr/bin/env bash
# LAMMPS cross-check (issue 2): the same data file integrated 1000 steps by demq-engine and by
# LAMMPS (tests/data/lammps/in.nve, Debian's lammps package) must agree: every position
# within 1e-9 of the box length, velocities and spins within 1e-8 in relative norm. The same
# check must fail when the engine's mu is off by 0.1% (so that it can fail at all: the run
# has sliding contacts). Then LAMMPS must read demq-engine's output back unchanged (0 steps,
# written again, compared).
# usage: lammps_crosscheck.sh DEMQ_ENGINE DATA MU   (DATA: a data file, e.g. jam --write-data)
set -euo pipefail
engine=$(readlink -f "$1") data=$(readlink -f "$2") mu=$3
here=$(cd "$(dirname "$0")" && pwd)
deck=$here/../data/lammps/in.nve
for f in "$data" "$deck"; do
  [ -f "$f" ] || { echo "FAILED: missing $f"; exit 1; }
done
command -v lmp >/dev/null || { echo "FAILED: no lmp (apt-get install lammps)"; exit 1; }
work=$(mktemp -d /tmp/dq.XXXXXX)
trap 'rm -rf "$work"' EXIT
cd "$work"
compare() { python3 "$here/compare_data.py" "$@" --pos-tol 1e-9 --vel-tol 1e-8; }

"$engine" integrate --input "$data" --output ours.data --steps 1000 --mu "$mu" >/dev/null
lmp -in "$deck" -var data "$data" -var nsteps 1000 -var mu "$mu" -var out lammps.data \
    -screen none -log log.lammps
echo "demq-engine vs LAMMPS, $(basename "$data"), 1000 steps, mu = $mu:"
passed=0 failed=0
if compare ours.data lammps.data; then passed=$((passed + 1)); else failed=$((failed + 1)); fi

wrong=$(python3 -c "import sys; print(repr(float(sys.argv[1]) * 1.001))" "$mu")
"$engine" integrate --input "$data" --output wrong.data --steps 1000 --mu "$wrong" >/dev/null
echo "the same with the engine's mu = $wrong (0.1% off) must fail:"
if compare wrong.data lammps.data | sed 's/FAILED$/not within the tolerances, as it must be/'
then echo "FAILED: a 0.1% error in mu passes the cross-check"; failed=$((failed + 1))
else passed=$((passed + 1)); fi

lmp -in "$deck" -var data ours.data -var nsteps 0 -var mu "$mu" -var out back.data \
    -screen none -log log.back
echo "LAMMPS reads demq-engine's file back:"
if python3 "$here/compare_data.py" back.data ours.data --pos-tol 0 --vel-tol 0
then passed=$((passed + 1)); else failed=$((failed + 1)); fi
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
