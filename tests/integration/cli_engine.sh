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

summary
