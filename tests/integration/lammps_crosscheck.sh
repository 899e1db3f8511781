#!/usr/bin/env bash
# LAMMPS cross-check (issue 2): the same data file integrated 1000 steps by demq-engine and by
# LAMMPS (shared/bench/lammps/in.nve, Debian's lammps package) must agree: every position
# within 1e-9 of the box length, velocities and spins within 1e-8 in relative norm. Then
# LAMMPS must read demq-engine's output back unchanged (0 steps, written again, compared).
# usage: lammps_crosscheck.sh DEMQ_ENGINE SHARED_DIR MU
set -euo pipefail
engine=$1 shared=$2 mu=$3
here=$(cd "$(dirname "$0")" && pwd)
kit=$shared/bench/lammps
data=$kit/dense5000.data
for f in "$data" "$kit/in.nve"; do
  [ -f "$f" ] || { echo "FAILED: missing $f (is shared/ beside the repository?)"; exit 1; }
done
command -v lmp >/dev/null || { echo "FAILED: no lmp (apt-get install lammps)"; exit 1; }
work=$(mktemp -d /tmp/dq.XXXXXX)
trap 'rm -rf "$work"' EXIT
cd "$work"

"$engine" integrate --input "$data" --output ours.data --steps 1000 --mu "$mu"
lmp -in "$kit/in.nve" -var data "$data" -var nsteps 1000 -var mu "$mu" -var out lammps.data \
    -screen none -log log.lammps
echo "demq-engine vs LAMMPS, 1000 steps, mu = $mu:"
status=0
python3 "$here/compare_data.py" ours.data lammps.data --pos-tol 1e-9 --vel-tol 1e-8 || status=1

lmp -in "$kit/in.nve" -var data ours.data -var nsteps 0 -var mu "$mu" -var out back.data \
    -screen none -log log.back
echo "LAMMPS reads demq-engine's file back:"
python3 "$here/compare_data.py" back.data ours.data --pos-tol 0 --vel-tol 0 || status=1
if [ $status -eq 0 ]; then echo "2 passed, 0 failed"; else echo "FAILED"; fi
exit $status
