#!/usr/bin/env bash
# demq-engine's command line: success paths print one JSON object that parses; every error
# (bad options, malformed or missing input) gives a clear one-line message and the documented
# exit status, and writes no output file.
# usage: cli_engine.sh DEMQ_ENGINE
set -uo pipefail
engine=$1
here=$(cd "$(dirname "$0")" && pwd)
work=$(mktemp -d /tmp/dq.XXXXXX)
trap 'rm -rf "$work"' EXIT
cd "$work"
. "$here/lib.sh"

json_ok() {
  if python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); assert d["n"] > 0' "$1"; then
    ok
  else
    bad "$1 is not the expected JSON: $(cat "$1")"
  fi
}

# success: a generated packing, written, integrated, its output read again
expect 0 "" -- "$engine" bench --n 300 --steps 200 --warmup 10 --write-data start.data
cp out.txt bench.json
json_ok bench.json
expect 0 "" -- "$engine" integrate --input start.data --output end.data --steps 50 --mu 0.3
cp out.txt integrate.json
json_ok integrate.json
[ -f end.data ] && [ ! -e end.data.tmp ] && ok || bad "end.data missing or end.data.tmp left"
expect 0 "" -- "$engine" integrate --input end.data --output end2.data --steps 0 --mu 0.3
# the title line holds the step count; everything else must be identical
cmp -s <(tail -n +2 end.data) <(tail -n +2 end2.data) && ok || bad "0 steps changed the state"
expect 0 "" -- "$engine" --help
grep -q "integrate" out.txt && ok || bad "--help lists no commands"
expect 0 "" -- "$engine" integrate --help
grep -q -- "--steps" out.txt && ok || bad "integrate --help lacks --steps"
expect 0 "" -- "$engine" --version

# usage errors: 64
expect 64 "not a command" -- "$engine" frobnicate
expect 64 "" -- "$engine"
expect 64 "required" -- "$engine" integrate --input start.data --output x.data --steps 5
expect 64 "non-negative integer" -- "$engine" integrate --input start.data --output x.data \
  --steps -3 --mu 0.1
expect 64 "finite number" -- "$engine" integrate --input start.data --output x.data \
  --steps 3 --mu nan
expect 64 "" -- "$engine" integrate --input start.data --output x.data --steps 3 --mu 0.1 --bogus
expect 64 "not both" -- "$engine" bench --input start.data --n 10
expect 64 "needs --input" -- "$engine" bench --replicate 2
expect 0 "" -- "$engine" bench --input start.data --replicate 2 --steps 20 --warmup 0
python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); assert d["n"] == 1200, d' out.txt \
  && ok || bad "bench --replicate 2 of 300 disks did not make 1200"

# bad parameters or data: 65, and nothing written
expect 65 "must be >= 0" -- "$engine" integrate --input start.data --output x.data \
  --steps 3 --mu -1
head -c 2000 start.data > truncated.data
expect 65 "truncated.data:" -- "$engine" integrate --input truncated.data --output x.data \
  --steps 3 --mu 0.1
sed '14s/.*/1 1 2 0.75 abc 1 0 0 0 0/' start.data > garbled.data
expect 65 "garbled.data:14: invalid coordinate 'abc'" -- "$engine" integrate \
  --input garbled.data --output x.data --steps 3 --mu 0.1
printf 'not a data file\n\nhello world\n' > junk.data
expect 65 "junk.data:" -- "$engine" integrate --input junk.data --output x.data --steps 3 --mu 0.1
[ ! -e x.data ] && [ ! -e x.data.tmp ] && ok || bad "a failed run wrote x.data"

# missing input: 66; unwritable output: 73
expect 66 "cannot open 'nope.data'" -- "$engine" integrate --input nope.data --output x.data \
  --steps 3 --mu 0.1
expect 73 "cannot write" -- "$engine" integrate --input start.data \
  --output /nonexistent/dir/x.data --steps 3 --mu 0.1

# jam: a small packing, twice with the same seed (same bytes), its data export integrated,
# the packing itself integrated with its contact history (it stays static)
expect 0 "" -- "$engine" jam --mu 0.5 --seed 2 --n 64 --output j1.h5 --write-data j1.data
cp out.txt jam.json
python3 - jam.json <<'PY' && ok || bad "jam JSON: $(cat jam.json)"
import json, sys
d = json.load(open(sys.argv[1]))
assert d["n"] == 64 and 0.7 < d["phi_0"] < 0.9 and d["z"] >= 3
assert abs(d["pressure"] / d["target_pressure"] - 1) <= 0.02
assert d["n_compressions"] > 0 and d["n_dem_steps"] > 0 and d["wall_s"] > 0
PY
expect 0 "" -- "$engine" jam --mu 0.5 --seed 2 --n 64 --output j2.h5
cmp -s j1.h5 j2.h5 && ok || bad "same seed gave different packing files"
expect 0 "" -- "$engine" jam --mu 0.5 --seed 3 --n 64 --output j3.h5
cmp -s j1.h5 j3.h5 && bad "another seed gave the same packing" || ok
expect 0 "" -- "$engine" integrate --input j1.h5 --output j1i.h5 --steps 200 --mu 0.5
python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); assert d["kinetic_energy"] < 1e-12, d' \
  out.txt && ok || bad "a jammed packing integrated with its history did not stay static"
expect 0 "" -- "$engine" integrate --input j1.data --output j1i.data --steps 10 --mu 0.5
expect 0 "" -- "$engine" jam --help
expect 64 "required" -- "$engine" jam --mu 0.1 --output x.h5
expect 64 "finite number" -- "$engine" jam --mu nan --seed 1 --output x.h5
expect 65 "mu must be" -- "$engine" jam --mu -1 --seed 1 --output x.h5
expect 65 "n must be" -- "$engine" jam --mu 0.1 --seed 1 --n 1 --output x.h5
expect 65 "pressure must be" -- "$engine" jam --mu 0.1 --seed 1 --pressure 0 --output x.h5
expect 65 "pressure must be" -- "$engine" jam --mu 0.1 --seed 1 --pressure -1 --output x.h5
expect 65 "unreachable" -- "$engine" jam --mu 0.1 --seed 1 --n 32 --pressure 2 --output x.h5
[ ! -e x.h5 ] && [ ! -e x.h5.tmp ] && ok || bad "a failed jam wrote x.h5"
# an unwritable output is refused before the compression runs (a 5000-disk jam takes minutes:
# had it started, timeout would stop it with 124 instead of the 73 expected)
expect 73 "cannot write '/nonexistent/p.h5'" -- timeout 120 "$engine" jam --mu 0.1 --seed 1 \
  --n 5000 --output /nonexistent/p.h5
printf 'garbage' > bad.h5
expect 65 "bad.h5" -- "$engine" integrate --input bad.h5 --output y.data --steps 1 --mu 0.1


echo "== hostile inputs (issue 16 items 6-11): refused with a message, never a hang or a crash =="
py=/usr/bin/python3 # Debian's, with h5py and numpy
# a release build runs them in 2 GB of address space: a reader that allocates what a file
# claims (2^31 disks: 24 GB) fails instead of taking the machine (ASan needs its own space)
# (grep without -q reads all of ldd's output: with pipefail, -q's early exit could fail ldd)
is_asan=0
ldd "$engine" | grep libasan >/dev/null && is_asan=1
limited() { if [ "$is_asan" = 1 ]; then "$@"; else (ulimit -v 2000000; "$@"); fi; }
in_time() { limited timeout 60 "$@"; }
hostile() { "$py" "$here/hostile_packing.py" j1.h5 "$1" "$1.h5"; }
integ() { in_time "$engine" integrate --input "$1" --output "${2:-x.h5}" --steps 3 --mu 0.5; }
# item 6: shapes and counts checked against the file before anything is allocated
hostile n-huge && expect 65 "n = 2147483653 disks (a packing holds 1 to 10000000)" -- integ n-huge.h5
hostile sparse && expect 65 "'/particles/id' has 0 bytes of data in the file" -- integ sparse.h5
check [ "$(stat -c %s sparse.h5)" -lt 100000 ] # it says it holds 10^7 disks
hostile sparse-gzip &&
  expect 65 "'/particles/id' has 1 of its 156250 compressed chunks in the file" -- integ sparse-gzip.h5
check [ "$(stat -c %s sparse-gzip.h5)" -lt 100000 ]
# a packing that names another file (a FIFO no process writes: HDF5 blocked on it forever)
hostile elink-fifo && expect 65 "cannot open dataset '/particles/radius'" -- integ elink-fifo.h5
hostile external-fifo &&
  expect 65 "'/particles/radius' keeps its data in other files" -- integ external-fifo.h5
hostile short && expect 65 "'/particles/position' is 63 x 2 (rank 2), not 64 x 2" -- integ short.h5
hostile rank3 && expect 65 "'/particles/position' is 64 x 2 (rank 3)" -- integ rank3.h5
hostile text && expect 65 "'/particles/radius' does not hold floating-point numbers" -- integ text.h5
hostile contacts && expect 65 "1000000 contacts for 64 disks" -- integ contacts.h5
expect 65 "n = 2147483653 disks" -- in_time "$engine" run --job-dir hn --packing "$work/n-huge.h5" \
  --mu 0.5 --gamma 0.05 --seed 1 --cycles 1
# item 7: a disk far outside the box is refused if its place in the box is lost (or its image
# counter would overflow), and wrapped in one step, exactly, if not
hostile far && expect 65 "particle 1 at (1e+300, .*too far to be wrapped" -- integ far.h5
expect 65 "too far to be wrapped" -- in_time "$engine" run --job-dir far --packing "$work/far.h5" \
  --mu 0.5 --gamma 0.05 --seed 1 --cycles 1
hostile far-image && expect 65 "image counters (-1073741823, .*) beyond" -- integ far-image.h5
awk 'BEGIN { OFMT = CONVFMT = "%.17g" } NR == 12 { $5 = 1e300 } { print }' start.data >far.data
expect 65 "far.data: particle 1 at (1e+300" -- integ far.data x.data
# 2^20 box lengths out: wrapped in one step to u - 2^20 L, which is exact (Sterbenz), with the
# image counter 2^20; every other line as a 0-step integrate of the original writes it
awk 'BEGIN { OFMT = CONVFMT = "%.17g" }
     /xlo xhi/ { L = $2 - $1 } NR == 12 { $5 = $5 + 1048576 * L } { print }' \
  start.data >far6.data
expect 0 "" -- in_time "$engine" integrate --input far6.data --output far6o.data --steps 0 --mu 0.5
expect 0 "" -- in_time "$engine" integrate --input start.data --output start0.data --steps 0 \
  --mu 0.5
check cmp -s <(sed 12d far6o.data | tail -n +2) <(sed 12d start0.data | tail -n +2)
python3 - far6.data far6o.data <<'PY' && ok || bad "the far disk was not wrapped exactly"
import sys
lines = [open(f).read().split("\n") for f in sys.argv[1:3]]
box = [float(v) for v in lines[0][5].split()[:2]]
L = box[1] - box[0]
far, got = lines[0][11].split(), lines[1][11].split()
assert float(got[4]) == float(far[4]) - 1048576 * L, (far, got)
assert got[7] == "1048576" and got[5] == far[5] and got[:4] == far[:4], (far, got)
PY
[ ! -e x.h5 ] && [ ! -e x.data ] && ok || bad "a refused input wrote an output"
# item 8: disks at one position have no contact normal; said, and no file of NaN written
awk 'BEGIN { OFMT = CONVFMT = "%.17g" } NR >= 12 && NF >= 7 && !done { $5 = 5; $6 = 5 }
     /^Velocities/ { done = 1 } { print }' start.data >same.data
expect 65 "particles 1 and 2 are at the same position (5, 5)" -- integ same.data x.data
[ ! -e x.data ] && ok || bad "a NaN state was written to x.data"
# a disk at 1e300 leaves the box by 1e298 lengths in one step: said, and nothing written
# (the neighbour binning converted its cell past size_t before: UBSan, fuzz_packing)
hostile fast && expect 65 "particle 1 is at .* more than a box length outside the box" -- integ fast.h5
[ ! -e x.h5 ] && ok || bad "a state out of the box was written to x.h5"
# item 9: a character device or a FIFO named as the output is written in place, never replaced
mknod full c 1 7 && mknod null c 1 3
expect 73 "cannot write 'full': No space left on device" -- integ start.data full
check [ -c full ]
expect 0 "" -- integ start.data null
check [ -c null ]
expect 0 "" -- integ start.data reg.data
mkfifo out.fifo
expect 73 "cannot write 'out.fifo': a FIFO that no process reads" -- integ start.data out.fifo
# the reader is there before the engine opens the FIFO: fd 3 holds it open (read and write)
# while cat opens it, and is closed once the engine is done, so that cat sees the end
exec 3<>out.fifo
cat out.fifo >got.data 3>&- &
reader=$!
expect 0 "" -- integ start.data out.fifo
exec 3>&-
timeout 30 tail --pid="$reader" -f /dev/null && ok || bad "the FIFO's reader never saw its end"
check [ -p out.fifo ]
check cmp -s got.data reg.data
# item 10: a FIFO, a device or a file of /proc as input is refused at once, not waited on
mkfifo in.fifo
expect 66 "cannot read 'in.fifo': a FIFO, not a regular file" -- integ in.fifo x.data
expect 66 "a FIFO, not a regular file" -- in_time "$engine" run --job-dir fifo \
  --packing "$work/in.fifo" --mu 0.5 --gamma 0.05 --seed 1 --cycles 1
expect 66 "'/dev/zero': a character device" -- integ /dev/zero x.data
expect 65 "'/proc/self/mem' is empty" -- integ /proc/self/mem x.data
# item 11: zero cycles is no run (10001 is over the cap)
expect 65 "cycles must be in \[1, 10000\], got 0" -- "$engine" run --job-dir c0 --mu 0.1 \
  --gamma 0.05 --seed 1 --cycles 0
expect 65 "cycles must be in \[1, 10000\], got 10001" -- "$engine" run --job-dir c0 --mu 0.1 \
  --gamma 0.05 --seed 1 --cycles 10001
check [ ! -e c0/checkpoints ]

summary
