#!/usr/bin/env bash
# The Python reader (python/demq, docs/python.md) on a real state directory: a daemon and its
# workers run tiny jobs (N = 256 on the shared packing, 2-3 cycles, I = 0.01) in three sweeps
# and one alone, one job held and one cancelled; demq analyze analyses some; then
# python_reader.py (Debian's python3: h5py, numpy) checks the reader against demq's --json
# answers and the engine's files, once with the daemon running and once after it stopped;
# then the example of docs/python.md runs as written. The state directory must be byte for
# byte the same after the reader has run.
# usage: python_reader.sh DEMQ DEMQD DEMQ_ENGINE PACKING
set -uo pipefail
. "$(dirname "$0")/lib.sh"
here=$(cd "$(dirname "$0")" && pwd)
demq=$(readlink -f "$1")
export DEMQD=$(readlink -f "$2")
engine=$(readlink -f "$3")
packing=$(readlink -f "$4")
py=/usr/bin/python3
if ! "$py" -c 'import h5py, numpy' 2>/dev/null; then
  echo "FAILED: $py has no h5py or numpy (apt-get install python3-h5py)"
  exit 1
fi
work=$(mktemp -d /tmp/dq.XXXXXX)
state=$work/s
cleanup() {
  if [ -S "$state/demqd.sock" ]; then "$demq" daemon stop >/dev/null 2>&1; fi
  rm -rf "$work"
}
trap cleanup EXIT
cd "$work"
export DEMQ_STATE=$state
unset DEMQ_SOCKET
J="--n 256 --inertial-number 0.01 --packing $packing"
# snapshot: every file of the state directory but the daemon's socket, lock and log, with
# its checksum (the reader must leave them as they are)
snapshot() { (cd "$state" && find . -type f ! -name 'demqd.*' -print0 | sort -z |
  xargs -0 sha256sum); }

echo "== jobs: three sweeps (one job in two), one alone, one held, one cancelled =="
expect 0 "" -- "$demq" daemon start --workers 0
expect 0 "" -- "$demq" sweep --name fig2 --mu 0.1,1 --gamma 0.05 --seeds 1 --cycles 2 $J
expect 0 "" -- "$demq" sweep --name b --mu 0.1 --gamma 0.02,0.05 --seeds 1 --cycles 2 $J
check grep -q "^sweep b: 2 jobs, 1 new, 1 already existed" out.txt
expect 0 "" -- "$demq" submit --mu 0.5 --gamma 0.05 --seed 2 --cycles 3 --hires-cycles 1 $J
expect 0 "" -- "$demq" sweep --name c --mu 0.1 --gamma 0.1 --seeds 1,2 --cycles 2 $J
expect 0 "" -- "$demq" hold 5
expect 0 "" -- "$demq" cancel 6
expect 0 "" -- "$demq" daemon stop
expect 0 "" -- "$demq" daemon start --workers 2
expect 0 "" -- "$demq" watch --interval 0.2
expect 0 "" -- "$demq" ls --state succeeded --json
ids() { "$py" -c 'import json,sys; print(sorted(j["id"] for j in json.load(sys.stdin)["jobs"]))'; }
check [ "$(ids <out.txt)" = "[1, 2, 3, 4]" ]

echo "== analyses: sweep fig2 (and its sweep.h5), job 4 alone, job 3 with only its CSV =="
# demq analyze --sweep's default output STATE/analysis/NAME needs STATE/analysis to exist
# (analyze-sweep makes only the last directory of --output)
mkdir -p "$state/analysis"
expect 0 "" -- "$demq" analyze --sweep fig2 --no-plot
check [ -s "$state/analysis/fig2/sweep.h5" ]
expect 0 "" -- "$demq" analyze 4 --no-plot
key3=$("$demq" show 3 --json |
  "$py" -c 'import json,sys; print(json.load(sys.stdin)["job"]["key"])')
check "$engine" analyze --job-dir "$state/jobs/$key3" >/dev/null
check mv "$state/jobs/$key3/analysis.h5" "$work/moved-analysis.h5"

echo "== the reader, the daemon running =="
PYTHONDONTWRITEBYTECODE=1 "$py" "$here/python_reader.py" "$state" "$demq" "$work/saved.json" \
  >py1.txt 2>&1
rc=$?
cat py1.txt
check [ "$rc" -eq 0 ]
check grep -q "^[1-9][0-9]* passed, 0 failed$" py1.txt

echo "== the reader, the daemon stopped: the same answers, nothing written =="
expect 0 "" -- "$demq" daemon stop
snapshot >before.txt
PYTHONDONTWRITEBYTECODE=1 "$py" "$here/python_reader.py" "$state" - "$work/saved.json" \
  >py2.txt 2>&1
rc=$?
cat py2.txt
check [ "$rc" -eq 0 ]
check grep -q "^[1-9][0-9]* passed, 0 failed$" py2.txt

echo "== the example of docs/python.md, as it stands, on ./demq-state =="
mkdir ex && ln -s "$state" ex/demq-state
awk '/^```python$/ {on = 1; next} /^```$/ {on = 0} on' "$here/../../docs/python.md" >ex/example.py
check [ "$(wc -l <ex/example.py)" -gt 20 ]
(cd ex && PYTHONDONTWRITEBYTECODE=1 PYTHONPATH="$here/../../python" "$py" example.py) >ex.txt 2>&1
rc=$?
cat ex.txt
check [ "$rc" -eq 0 ]
check grep -q "^\['b', 'c', 'fig2'\]$" ex.txt
check grep -q "^mu 0.1 Gamma 0.05: phi_0 = 0.8[0-9]* over 1 seeds$" ex.txt
check grep -q "xi =" ex.txt
snapshot >after.txt
check cmp -s before.txt after.txt
check [ "$(wc -l <before.txt)" -gt 20 ]
check [ ! -e "$state/demq.db-wal" ] && [ ! -e "$state/demq.db-shm" ]
summary
