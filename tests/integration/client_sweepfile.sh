#!/usr/bin/env bash
# demq sweep --file and --dry-run: every campaigns/ file's dry run (its exact job count, exit 0,
# no daemon anywhere), the step count against the engine's n_q at the paper's Gamma, bad files
# (exit 2 naming the file and key), and a --file sweep submitted to a real demqd (no workers:
# nothing runs) giving the same job keys as the same sweep given by options.
# usage: client_sweepfile.sh DEMQ DEMQD DEMQ_ENGINE CAMPAIGNS_DIR
set -uo pipefail
. "$(dirname "$0")/lib.sh"
demq=$(readlink -f "$1")
export DEMQD=$(readlink -f "$2")
export DEMQ_ENGINE=$(readlink -f "$3")
campaigns=$(readlink -f "$4")
work=$(mktemp -d /tmp/dq.XXXXXX)
state=$work/s
cleanup() {
  if [ -S "$state/demqd.sock" ]; then "$demq" daemon stop --state-dir "$state" >/dev/null 2>&1; fi
  rm -rf "$work"
}
trap cleanup EXIT
cd "$work"
export DEMQ_STATE=$state
unset DEMQ_SOCKET
py=$(command -v /usr/bin/python3 || command -v python3)
jget() { "$py" -c 'import json,sys; j=json.load(sys.stdin); print('"$1"')' <out.txt; }

echo "== dry runs of campaigns/ (no daemon: $state does not exist) =="
declare -A want=([paper-n5000]=400 [reduced-n2000]=240 [validation-rate-i2e-3]=36
  [validation-rate-i2e-4]=36 [validation-size-n500]=36 [validation-size-n1000]=36
  [validation-size-n2000]=36)
for f in "$campaigns"/*.json; do
  b=$(basename "$f" .json)
  expect 0 "" -- "$demq" sweep --dry-run --file "$f" --json
  check [ "$(jget 'j["jobs"]')" = "${want[$b]:-unlisted}" ]
  check [ "$(jget 'j["core_hours"] > 0 and j["steps"] > 0 and len(j["speed"]["cpu"]) > 0')" = True ]
done
check [ ! -e "$state" ]
expect 0 "" -- "$demq" sweep --dry-run --file "$campaigns/reduced-n2000.json"
check grep -q "^sweep reduced-n2000 (dry run: nothing submitted): 240 jobs = 6 mu x 10 Gamma x 4 seeds, N 2000" out.txt
check grep -q "core-hours of shear" out.txt
check grep -q "kernel " out.txt
# the engine's steps: n_q = round(81695.37) at Gamma 0.05, I 2e-4, P 4e-3; and demq-engine run
# --gamma 0.05 --inertial-number 0.01 --cycles 1 reports n_quarter 1634, steps_total 6536
expect 0 "" -- "$demq" sweep --dry-run --name q --mu 0 --gamma 0.05 --seeds 1 --n 256 --cycles 3 --json
check [ "$(jget 'int(j["gamma"][0]["steps_per_job"])')" = $((4 * 81695 * 3)) ]
expect 0 "" -- "$demq" sweep --dry-run --name q --mu 0 --gamma 0.05 --seeds 1 --n 256 --cycles 1 \
  --inertial-number 0.01 --json
check [ "$(jget 'int(j["gamma"][0]["steps_per_job"])')" = 6536 ]
# strain 600 at Gamma 0.01 is 15000 cycles: capped at the contract's 10000
expect 0 "" -- "$demq" sweep --dry-run --name q --mu 0 --gamma 0.01 --seeds 1 --n 256 --json
check [ "$(jget 'j["gamma"][0]["cycles"], j["gamma"][0]["capped"]')" = "10000 True" ]
# the command line overrides the file
expect 0 "" -- "$demq" sweep --dry-run --file "$campaigns/reduced-n2000.json" --seeds 1 --json
check [ "$(jget 'j["jobs"]')" = 60 ]

echo "== bad files: exit 2, the file and the key named =="
expect 2 "cannot read 'nope.json'" -- "$demq" sweep --dry-run --file nope.json
echo '{"name": "a", "mu": [0, 0.1' >bad.json
expect 2 "'bad.json': not JSON: line" -- "$demq" sweep --dry-run --file bad.json
echo '[1, 2]' >array.json
expect 2 "'array.json': not a JSON object" -- "$demq" sweep --dry-run --file array.json
good='"name": "a", "mu": [0], "gamma": [0.05], "seeds": "1-2"'
echo "{$good, \"strian\": 200}" >unknown.json
expect 2 "'unknown.json': key 'strian': not a key of a sweep file" -- "$demq" sweep --dry-run --file unknown.json
echo "{$good, \"seed\": 1}" >seed.json
expect 2 "'seed.json': key 'seed': not a key" -- "$demq" sweep --dry-run --file seed.json
echo '{"name": "a", "mu": [0], "gamma": [0.05, 2], "seeds": "1-2"}' >range.json
expect 2 "'range.json: gamma' must be in (0, 1], got 2" -- "$demq" sweep --dry-run --file range.json
echo "{$good, \"n\": 10}" >n.json
expect 2 "'n.json: n' must be in \[64, 10000000\], got 10" -- "$demq" sweep --dry-run --file n.json
echo "{$good, \"inertial_number\": \"fast\"}" >text.json
expect 2 "text.json: inertial_number expects a number, got 'fast'" -- "$demq" sweep --dry-run --file text.json
echo "{$good, \"n\": true}" >type.json
expect 2 "'type.json': key 'n': expected a number or a string" -- "$demq" sweep --dry-run --file type.json
echo '{"name": "a", "mu": [], "gamma": [0.05], "seeds": "1-2"}' >empty.json
expect 2 "'empty.json': key 'mu': expected a non-empty array" -- "$demq" sweep --dry-run --file empty.json
echo '{"name": "a", "mu": [0], "gamma": [0.05], "seeds": "5-1"}' >seeds.json
expect 2 "seeds.json: seeds: '5-1' is not a range" -- "$demq" sweep --dry-run --file seeds.json
echo '{"name": "a", "gamma": [0.05], "seeds": "1"}' >missing.json
expect 2 "missing.json: name, mu, gamma and seeds are required" -- "$demq" sweep --dry-run --file missing.json
echo "{$good, \"cycles\": 3, \"strain\": 10}" >both.json
expect 2 "'both.json': key 'cycles': give cycles or strain, not both" -- "$demq" sweep --dry-run --file both.json
echo '{"name": "a b", "mu": [0], "gamma": [0.05], "seeds": "1"}' >name.json
expect 2 "name.json: name must be 1 to 100 characters" -- "$demq" sweep --dry-run --file name.json
echo '{"name": "a", "mu": [0], "gamma": [0.05], "seeds": "1", "a": 1, "a": 2}' >dup.json
expect 2 "'dup.json': not JSON" -- "$demq" sweep --dry-run --file dup.json
check [ ! -e "$state" ]

echo "== a file's sweep and the options' sweep are the same jobs =="
expect 0 "" -- "$demq" daemon start --workers 0
cat >file.json <<'EOF'
{
  "comment": "the same as the options below",
  "name": "from-file",
  "mu": [0, 0.03, 1],
  "gamma": [0.01, 0.045],
  "seeds": "1-2",
  "n": 256,
  "strain": 20,
  "inertial_number": 0.01,
  "pressure": 4e-3,
  "priority": 3
}
EOF
expect 0 "" -- "$demq" sweep --file file.json
check grep -q "^sweep from-file: 12 jobs, 12 new, 0 already existed" out.txt
expect 0 "" -- "$demq" sweep --name from-options --mu 0,0.03,1 --gamma 0.01,0.045 --seeds 1,2 \
  --n 256 --strain 20 --inertial-number 0.01 --pressure 4e-3 --priority 3
check grep -q "^sweep from-options: 12 jobs, 0 new, 12 already existed" out.txt
keys() { "$demq" ls --sweep "$1" --json | "$py" -c \
  'import json,sys; print(" ".join(sorted(j["key"] for j in json.load(sys.stdin)["jobs"])))'; }
a=$(keys from-file) b=$(keys from-options)
check [ -n "$a" ]
check [ "$a" = "$b" ]
expect 0 "" -- "$demq" ls --sweep from-file --json
check [ "$(jget 'sorted(set(x["priority"] for x in j["jobs"]))')" = "[3]" ]
expect 0 "" -- "$demq" daemon stop

summary
