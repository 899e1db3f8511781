#!/usr/bin/env bash
# The client demq against a real demqd and real engine workers: help and usage errors (2), no
# daemon (69), daemon-reported errors (1), then every subcommand on its success path, and every
# --json output parsed. Small jobs (N = 256, 2 cycles, I = 1e-2) on the shared packing.
# usage: client.sh DEMQ DEMQD DEMQ_ENGINE PACKING
set -uo pipefail
. "$(dirname "$0")/lib.sh"
demq=$(readlink -f "$1")
export DEMQD=$(readlink -f "$2")
packing=$(readlink -f "$4")
work=$(mktemp -d /tmp/dqc.XXXXXX)
state=$work/s
cleanup() {
  if [ -S "$state/demqd.sock" ]; then "$demq" daemon stop --state-dir "$state" >/dev/null 2>&1; fi
  rm -rf "$work"
}
trap cleanup EXIT
cd "$work"
export DEMQ_STATE=$state
unset DEMQ_SOCKET
# Debian's python3 if there (a pyenv shim can take seconds to start); jsonok: out.txt is one JSON
# document; jget EXPR: a Python expression of it (j)
py=$(command -v /usr/bin/python3 || command -v python3)
jsonok() { "$py" -c 'import json,sys; json.load(sys.stdin)' <out.txt; }
jget() { "$py" -c 'import json,sys; j=json.load(sys.stdin); print('"$1"')' <out.txt; }
J="--n 256 --cycles 2 --inertial-number 0.01 --packing $packing"

echo "== help and usage =="
expect 0 "" -- "$demq" --help
check grep -q "submit" out.txt
for c in submit sweep ls show watch cancel hold release retry priority logs export analyze daemon quickstart; do
  expect 0 "" -- "$demq" $c --help
  check grep -q "^example: demq $c" out.txt
done
expect 2 "usage: demq .*COMMAND" -- "$demq"
expect 2 "'frobnicate' is not a command; see 'demq --help'" -- "$demq" frobnicate
expect 0 "" -- "$demq" --version
check grep -q "^demq [0-9][0-9.]*$" out.txt
expect 0 "" -- "$demq" help show
check grep -q "^example: demq show" out.txt
expect 0 "" -- "$demq" --help ls
check grep -q "^example: demq ls" out.txt
expect 0 "" -- "$demq" help
check grep -q "^  submit" out.txt
expect 2 "'frob' is not a command" -- "$demq" help frob
expect 2 "'sumbit' is not a command (did you mean 'submit'?)" -- "$demq" sumbit
expect 2 "unknown option '--stat' (did you mean '--state'?); see 'demq ls --help'" -- "$demq" ls --stat x
expect 2 "unknown option '--frob'; see 'demq --help'" -- "$demq" --frob ls
expect 2 "option '--state-dir' needs a value" -- "$demq" --state-dir
# --json is honoured (every --json output below is parsed) or refused, never ignored
for c in "watch" "logs 1" "analyze 1" "quickstart"; do
  expect 2 "--json is not for 'demq ${c% *}'" -- "$demq" $c --json
  expect 2 "--json is not for 'demq ${c% *}'" -- "$demq" --json $c
done
expect 2 "--json and --format csv: give one of them" -- "$demq" export --json --format csv
expect 2 "are required" -- "$demq" submit --gamma 0.05 --seed 1
expect 2 "--mu expects a number, got 'x'" -- "$demq" submit --mu x --gamma 0.05 --seed 1
expect 2 "unknown option '--colour'" -- "$demq" ls --colour red
expect 2 "needs a value" -- "$demq" ls --state
expect 2 "not a range" -- "$demq" sweep --name s --mu 0 --gamma 0.05 --seeds 5-1
expect 2 "unknown action 'frob'" -- "$demq" daemon frob
expect 2 "not a job id" -- "$demq" show zz
expect 2 "which jobs" -- "$demq" cancel
expect 2 "'csv' or 'json'" -- "$demq" export --format xml
expect 2 "which jobs" -- "$demq" analyze
expect 2 "not both" -- "$demq" analyze 1 --sweep s
expect 2 "'x' is not a number" -- "$demq" analyze 1 --transient x
# job options are checked here by the contract, as demqd checks them: usage errors (2) before
# any daemon is asked, naming the option as typed and what it takes
expect 2 "demq submit: --gamma must be in (0, 1], got 2 (the strain amplitude Gamma); see 'demq submit --help'" -- "$demq" submit --mu 0.1 --gamma 2 --seed 1
expect 2 "--n must be in \[64, 10000000\], got 10" -- "$demq" submit --mu 0.1 --gamma 0.05 --seed 1 --n 10
expect 2 "--seeds expects a non-negative integer, got 'x'" -- "$demq" sweep --name s --mu 0 --gamma 0.05 --seeds 1,x
expect 2 "--gamma must be in (0, 1], got 0" -- "$demq" sweep --name s --mu 0 --gamma 0.05,0 --seeds 1
expect 2 "give --cycles or --strain, not both" -- "$demq" submit --mu 0.1 --gamma 0.05 --seed 1 --cycles 3 --strain 5
expect 2 "--hires-cycles expects cycles and ranges like 10,100-102" -- "$demq" submit --mu 0.1 --gamma 0.05 --seed 1 --hires-cycles 5-3
expect 2 "hires cycle 9 is not in the run" -- "$demq" sweep --name s --mu 0 --gamma 0.05 --seeds 1 --cycles 3 --hires-cycles 9
expect 2 "--priority must be an integer in \[-1e9, 1e9\]" -- "$demq" submit --mu 0.1 --gamma 0.05 --seed 1 --priority 2000000000
expect 2 "--name must be 1 to 100 characters of \[A-Za-z0-9._-\], not 'bad name'" -- "$demq" sweep --name "bad name" --mu 0.1 --gamma 0.05 --seeds 1
expect 2 "--sweep must be" -- "$demq" submit --mu 0.1 --gamma 0.05 --seed 1 --sweep ..
expect 2 "--state: 'bogus' is not a state (queued, starting, running, succeeded, failed, cancelled, held)" -- "$demq" ls --state bogus

echo "== no daemon: 69 and what to do =="
for args in "ls" "show 1" "submit --mu 0.1 --gamma 0.05 --seed 1" \
            "sweep --name s --mu 0 --gamma 0.05 --seeds 1" "cancel 1" "hold 1" "release 1" \
            "retry 1" "priority 3 1" "logs 1" "watch" "export" "analyze 1" "daemon status" \
            "daemon stop"; do
  expect 69 "no daemon at '$state/demqd.sock'; start one with 'demq daemon start'" -- "$demq" $args
done
expect 69 "no daemon at '$work/x.sock'" -- "$demq" ls --socket "$work/x.sock"
expect 69 "no daemon at '$work/g.sock'" -- "$demq" --socket "$work/g.sock" ls
expect 69 "no daemon at '$work/g.sock'" -- "$demq" --socket="$work/g.sock" --json ls
expect 69 "no daemon at '$work/gs/demqd.sock'" -- "$demq" --state-dir "$work/gs" daemon stop
expect 69 "no daemon at '$work/e.sock'" -- env DEMQ_SOCKET="$work/e.sock" "$demq" ls
expect 69 "no daemon at '$work/h/.local/state/demq/demqd.sock'" -- \
  env -u DEMQ_STATE -u XDG_STATE_HOME -u XDG_CONFIG_HOME HOME="$work/h" "$demq" ls
expect 1 "demqd exited with status" -- env DEMQD=/bin/false "$demq" daemon start
expect 69 "cannot find demqd" -- env DEMQD=/nonexistent "$demq" daemon start

echo "== daemon start, no workers: the queue stays still =="
expect 0 "" -- "$demq" daemon start --workers 0
check grep -q "demqd started (pid [0-9]*) on '$state', 0 workers" out.txt
check [ -S "$state/demqd.sock" ]
expect 0 "" -- "$demq" daemon start
check grep -q "already answers" out.txt
expect 0 "" -- "$demq" daemon start --json
check jsonok
expect 0 "" -- "$demq" daemon status --json
check jsonok
check [ "$(jget 'j["status"]["workers"], j["summary"]["states"]["total"]')" = "0 0" ]
expect 0 "" -- "$demq" daemon status
check grep -q "workers 0, running 0" out.txt
expect 0 "" -- env -u DEMQ_STATE "$demq" --state-dir "$state" --json daemon status
check jsonok
expect 0 "" -- "$demq" --json ls
check [ "$(jget 'j["jobs"]')" = "[]" ]

echo "== submit and sweep =="
expect 0 "" -- "$demq" submit --mu 0.1 --gamma 0.05 --seed 1 $J
check grep -q "^submitted job 1 (key [0-9a-f]\{16\}): mu 0.1, Gamma 0.05, seed 1, queued" out.txt
expect 0 "" -- "$demq" submit --mu 0.1 --gamma 0.05 --seed 1 $J --json
check jsonok
check [ "$(jget 'j["created"], j["job"]["id"]')" = "False 1" ]
key=$(jget 'j["job"]["key"]')
expect 2 "--mu must be >= 0" -- "$demq" submit --mu -1 --gamma 0.05 --seed 1
expect 1 "packing '$work/none.h5': No such file or directory" -- "$demq" submit --mu 0.1 --gamma 0.05 --seed 1 --packing none.h5
expect 0 "" -- "$demq" sweep --name s --mu 0.1,1 --gamma 0.05 --seeds 1-2 $J
check grep -q "^sweep s: 4 jobs, 3 new, 1 already existed" out.txt
expect 0 "" -- "$demq" sweep --name s --mu 0.1,1 --gamma 0.05 --seeds 1,2 $J --json
check jsonok
check [ "$(jget 'j["jobs"], j["created"]')" = "4 0" ]

echo "== ls and show =="
expect 0 "" -- "$demq" ls
check grep -q "^ *id *key *mu *Gamma *seed *state *cycle/total *phi *rate *ETA" out.txt
check [ "$(grep -c " queued " out.txt)" = 4 ]
expect 0 "" -- "$demq" ls --json
check jsonok
check [ "$(jget 'len(j["jobs"])')" = 4 ]
expect 0 "" -- "$demq" ls --sweep s --mu 1 --json
check [ "$(jget 'sorted(x["seed"] for x in j["jobs"])')" = "[1, 2]" ]
expect 0 "" -- "$demq" ls --state held
check grep -q "(no jobs)" out.txt
expect 0 "" -- "$demq" ls --state QUEUED --json
check [ "$(jget 'len(j["jobs"])')" = 4 ]
expect 0 "" -- "$demq" ls --state Starting
check grep -q "(no jobs)" out.txt
expect 0 "" -- "$demq" show 1
check grep -q "^job 1  key $key  state queued" out.txt
check grep -q "directory $state/jobs/$key" out.txt
expect 0 "" -- "$demq" show "$key" --json
check jsonok
check [ "$(jget 'j["job"]["id"], j["job"]["sweeps"], j["job"]["dir"]')" = "1 ['s'] $state/jobs/$key" ]
expect 1 "no job 999" -- "$demq" show 999
expect 1 "no job" -- "$demq" show 0123456789abcdef

echo "== ls: priority and sweep columns, --format; key prefixes; sweeps =="
expect 0 "" -- "$demq" ls
check grep -q "^ *id  *key  *mu  *Gamma  *seed  *state  *cycle/total  *phi  *rate  *ETA  *prio  sweep$" out.txt
check grep -q "^ *1  $key  0.1 .* queued  *0/2  -  .*  0  s$" out.txt
expect 0 "" -- "$demq" ls --format id,state,sweep,priority,n
check grep -q "^ *id  state  *sweep  *prio  *N$" out.txt
check [ "$(grep -c "^ *[1-4]  queued  *s  *0  *256$" out.txt)" = 4 ]
expect 2 "--format: 'frob' is not a column (id, key, mu, gamma" -- "$demq" ls --format id,frob
expect 2 "--format is for the table" -- "$demq" ls --format id --json
expect 0 "" -- "$demq" ls --json
check [ "$(jget '[x["sweeps"] for x in j["jobs"]]')" = "[['s'], ['s'], ['s'], ['s']]" ]
# a key prefix, as git takes an abbreviated hash: the shortest of 8 or more digits that is
# no id (a decimal number without a leading zero)
pfx=
for n in $(seq 8 15); do p=${key:0:$n}; case $p in 0* | *[a-f]*) pfx=$p; break ;; esac; done
if [ -n "$pfx" ]; then
  expect 0 "" -- "$demq" show "$pfx" --json
  check [ "$(jget 'j["job"]["key"]')" = "$key" ]
  expect 0 "" -- "$demq" show "${pfx^^}"
  check grep -q "^job 1  key $key" out.txt
fi
expect 1 "no job with a key starting '0000000a'" -- "$demq" show 0000000a
expect 2 "not a job id (a number) or key (16 hex digits, or at least the first 4)" -- "$demq" show abc
expect 0 "" -- "$demq" sweeps
check grep -q "^sweep  *total  *queued  *running  *succeeded  *failed  *cancelled  *held$" out.txt
check grep -q "^s  *4  *4  *0  *0  *0  *0  *0$" out.txt
expect 0 "" -- "$demq" sweeps --json
check [ "$(jget 'j["sweeps"]["s"]["total"], j["sweeps"]["s"]["queued"]')" = "4 4" ]

echo "== hold, release, cancel, retry, priority =="
st() { "$demq" show 1 --json | "$py" -c 'import json,sys; j=json.load(sys.stdin)["job"]; print(j["state"], j["priority"])'; }
expect 0 "" -- "$demq" hold 1
check grep -q "^job 1 ($key): held" out.txt
check [ "$(st)" = "held 0" ]
expect 0 "" -- "$demq" release "$key"
check [ "$(st)" = "queued 0" ]
expect 1 "cannot retry job '$key': it is queued" -- "$demq" retry 1
expect 0 "" -- "$demq" cancel 1 --json
check jsonok
check [ "$(jget 'j["action"], j["jobs"][0]["state"]')" = "cancel cancelled" ]
expect 1 "cannot hold" -- "$demq" hold 1
expect 0 "" -- "$demq" retry 1
check [ "$(st)" = "queued 0" ]
expect 0 "" -- "$demq" priority 7 1
check [ "$(st)" = "queued 7" ]
expect 2 "not an integer" -- "$demq" priority high 1

echo "== ids that name no job: no crash, the other jobs done, one line per failure =="
# issue 16 item 12: these segfaulted (an uninitialised json_t *), and 'cancel 1 999999' freed a
# reply twice; valgrind, when installed, sees that even where the heap survives it
memcheck=
if [ "$(ldd "$demq" 2>/dev/null | grep -c libasan)" != 0 ]; then
  echo "(an AddressSanitizer build: it checks demq's memory itself)"
elif command -v valgrind >/dev/null; then
  memcheck="valgrind -q --error-exitcode=99 --leak-check=no"
else
  echo "(valgrind not found: demq's memory errors are not checked here)"
fi
for a in cancel hold release retry; do
  expect 1 "no job 999999; list them with 'demq ls'" -- $memcheck "$demq" $a 999999
  check [ "$(wc -l <err.txt)" = 1 ]
done
expect 1 "no job 999999" -- $memcheck "$demq" cancel 1 999999
check grep -q "^job 1 ($key): cancelled" out.txt
check [ "$(st)" = "cancelled 7" ]
expect 1 "no job 999998" -- $memcheck "$demq" retry 999998 1 999999
check grep -q "^job 1 ($key): queued" out.txt
check [ "$(grep -c "^demq: no job 99999[89]" err.txt)" = 2 ] && [ "$(wc -l <err.txt)" = 2 ]
check [ "$(st)" = "queued 7" ]
expect 0 "" -- "$demq" hold --sweep s --json
check jsonok
check [ "$(jget 'len(j["jobs"]), j["skipped"]')" = "4 0" ]
expect 0 "" -- "$demq" release --sweep s
check grep -q "^release: 4 jobs of sweep s, 0 skipped" out.txt
expect 1 "sweep 'nope' has no jobs" -- "$demq" cancel --sweep nope
expect 1 "not started yet" -- "$demq" logs 1

echo "== restart with workers: watch, logs, export =="
expect 0 "" -- "$demq" daemon stop --json
check jsonok
check [ "$(jget 'j["stopped"]')" = True ]
check [ ! -S "$state/demqd.sock" ]
expect 69 "no daemon" -- "$demq" ls
expect 0 "" -- "$demq" daemon start --workers 2
expect 0 "" -- "$demq" watch --sweep s --interval 0.2
check grep -q "^sweep s: 4/4 jobs finished \[#*\] 8/8 cycles" out.txt
check grep -q "^job 1 mu 0.1 Gamma 0.05 seed 1: succeeded, cycle 2/2" out.txt
expect 1 "no jobs in sweep nope" -- "$demq" watch --sweep nope
expect 0 "" -- "$demq" ls --state succeeded --json
check [ "$(jget 'len(j["jobs"])')" = 4 ]
expect 0 "" -- "$demq" ls --state succeeded
check grep -q " succeeded  *2/2  0\.8" out.txt
expect 0 "" -- "$demq" show 1
check grep -q "attempt 1: succeeded" out.txt
expect 0 "" -- "$demq" logs 1
check [ -s out.txt ]
expect 0 "" -- "$demq" logs 1 --attempt 1 --follow
check [ -s out.txt ]
expect 1 "cannot open" -- "$demq" logs 1 --attempt 9
expect 0 "" -- "$demq" export --sweep s
check [ "$(head -1 out.txt)" = "id,key,state,mu,gamma,seed,n,pressure,inertial_number,attempts,cycles_done,steps,phi,pressure_cycle_mean,z,wall_s,dir" ]
check [ "$(grep -c ",succeeded,.*,2,[0-9]*,0\.8[0-9]*," out.txt)" = 4 ]
check "$py" -c 'import csv,sys; r=list(csv.DictReader(open("out.txt"))); assert len(r)==4 and all(0.7<float(x["phi"])<0.9 for x in r)'
expect 0 "" -- "$demq" export --format json
check jsonok
check [ "$(jget 'len(j["jobs"]), j["jobs"][0]["mu"], j["jobs"][0]["cycles_done"]')" = "4 0.1 2" ]
expect 0 "" -- "$demq" --json export --sweep s
check [ "$(jget 'len(j["jobs"])')" = 4 ]

echo "== analyze: one job, then the sweep (engine analysis, sweep level, figures) =="
expect 0 "" -- "$demq" analyze 1 --no-plot
check grep -q "^job 1 (mu 0.1, Gamma 0.05, seed 1, succeeded): $state/jobs/$key/analysis.h5" out.txt
check [ -s "$state/jobs/$key/analysis.h5" ] && [ -s "$state/jobs/$key/analysis-cycles.csv" ]
check "$py" -c 'import csv,sys; r=list(csv.DictReader(open(sys.argv[1]))); assert len(r)==3 and r[0]["t_w"]=="0"' "$state/jobs/$key/analysis-cycles.csv"
expect 0 "" -- "$demq" analyze --sweep s --output "$work/an"
check [ "$(grep -c "/analysis.h5$" out.txt)" = 4 ]
check grep -q "^sweep: $work/an/sweep.h5 and sweep.csv" out.txt
check [ -s "$work/an/sweep.h5" ] && [ -s "$work/an/sweep.csv" ]
if /usr/bin/python3 -c 'import h5py, matplotlib' 2>/dev/null; then
  check grep -q "^figures: $work/an/figures/" out.txt
  check [ -s "$work/an/figures/fig1cde-phi.png" ]
else
  check grep -q "^No figures" out.txt
fi
expect 0 "" -- env DEMQ_PLOT_ANALYSIS=/nonexistent "$demq" analyze 1 --output "$work/an1"
check grep -q "^No figures: scripts/plot-analysis or /usr/bin/python3 was not found; with Debian's python3-h5py and python3-matplotlib run" out.txt
expect 1 "sweep 'nope' has no jobs" -- "$demq" analyze --sweep nope

echo "== quickstart (made small): on the running daemon, its summary on screen and on disk =="
expect 0 "" -- "$demq" quickstart --n 256 --cycles 2 --packing "$packing"
check grep -q "^a daemon already answers" out.txt
check grep -q "^sweep quickstart: .* 6 jobs, 4 new, 2 already existed" out.txt # Gamma 0.05, seed 1: in sweep s
check grep -q "^6 of 6 jobs succeeded. Summary: $state/quickstart.csv" out.txt
check "$py" -c 'import csv,sys; r=list(csv.DictReader(open(sys.argv[1]))); assert len(r)==6 and all(x["state"]=="succeeded" and 0.7<float(x["phi"])<0.9 for x in r)' "$state/quickstart.csv"
expect 2 "unknown option '--mu'" -- "$demq" quickstart --mu 1

echo "== show: the cycles a job runs, each attempt's resume point, a failed attempt's error line =="
# state_of ID [FIELD]: the job's state (or progress field), polled by until_state
state_of() { "$demq" show "$1" --json | "$py" -c 'import json,sys; j=json.load(sys.stdin)["job"]; p=j["progress"] or {}; print(j["state"] if len(sys.argv) < 2 else p.get(sys.argv[1]))' ${2:+"$2"}; }
until_state() { for _ in $(seq 600); do [ "$(state_of "$1" ${3:+"$3"})" = "$2" ] && return 0; sleep 0.1; done; return 1; }
expect 0 "" -- "$demq" submit --mu 0.3 --gamma 0.05 --seed 9 --n 64 --strain 0.2 --packing "$packing" --json
bad=$(jget 'j["job"]["id"]')
check until_state "$bad" failed
expect 0 "" -- "$demq" show "$bad"
check grep -q "^  attempt 1: failed (pid [0-9]* on .*, exit 65), from the start$" out.txt
check grep -q "^    error: demq-engine run: --n 64 but the packing '$packing' has 256 disks$" out.txt
check grep -q "^    log $state/jobs/[0-9a-f]*/attempts/1.log$" out.txt
check grep -q "  cycles 1 (from strain 0.2)  " out.txt
expect 0 "" -- "$demq" submit --mu 0.3 --gamma 0.05 --seed 8 --n 256 --cycles 100 --inertial-number 0.01 --packing "$packing" --json
res=$(jget 'j["job"]["id"]')
check until_state "$res" running state
expect 0 "" -- "$demq" hold "$res"
check until_state "$res" held
expect 0 "" -- "$demq" release "$res"
check until_state "$res" succeeded
expect 0 "" -- "$demq" show "$res"
check grep -q "  cycles 100  " out.txt
check grep -q "^  attempt 1: checkpointed (pid [0-9]* on .*, exit 75), from the start$" out.txt
check grep -q "^  attempt 2: succeeded (pid [0-9]* on .*, exit 0), resumed from step [1-9][0-9]* (cycle [0-9]*)$" out.txt

echo "== ls --state starting: a running job still jamming its packing =="
# N = 5000: FIRE jams 256 disks in well under a second, faster than the state is polled, and the
# hold below must land while it still jams
expect 0 "" -- "$demq" submit --mu 0.2 --gamma 0.05 --seed 5 --n 5000 --cycles 1 --inertial-number 0.01 --json
jid=$(jget 'j["job"]["id"]')
check until_state "$jid" jamming state # the progress record while jamming (schema/job.md)
# watch shows the jam: its pressure against the target, how far it is, the jam's ETA
timeout 3 "$demq" watch >watch.txt 2>&1 # every job: this one is the one running
check grep -Eq "^job $jid mu 0.2 Gamma 0.05 seed 5: starting, jamming, pressure [0-9.e-]+ of 0.004, [0-9]+% of the jam, cycle 0/1, ETA .* \(of the jam\)$" watch.txt
expect 0 "" -- "$demq" show "$jid"
check grep -Eq "^  progress: jamming the packing, phi 0\.[0-9]+, pressure [0-9.e-]+ \(target 0\.004\), about [0-9]+% done" out.txt
expect 0 "" -- "$demq" ls --state starting --format id,state
check grep -q "^ *$jid  starting$" out.txt
expect 0 "" -- "$demq" ls --state running --format id,state
check [ "$(grep -c "^ *$jid " out.txt)" = 0 ]
echo "== hold while jamming: the jam is checkpointed, and the next attempt says where it resumed =="
# (issue 16: the jam checkpoint's user block names its DEM step, schema/checkpoint.md)
jkey=$("$demq" show "$jid" --json | "$py" -c 'import json,sys; print(json.load(sys.stdin)["job"]["key"])')
expect 0 "" -- "$demq" hold "$jid"
check until_state "$jid" held
jstep=$(head -c 512 "$state/jobs/$jkey/jam-checkpoint.h5" | tr -d '\0' | sed -n 's/^jam_step \([0-9]*\)$/\1/p')
check [ "${jstep:-0}" -gt 0 ]
expect 0 "" -- "$demq" show "$jid"
check grep -q "^  attempt 1: checkpointed (pid [0-9]* on .*, exit 75), from the start$" out.txt
expect 0 "" -- "$demq" release "$jid"
check until_state "$jid" jamming state
expect 0 "" -- "$demq" show "$jid"
check grep -q "^  attempt 2: .*, resumed the jam from DEM step $jstep$" out.txt
expect 0 "" -- "$demq" cancel "$jid"
check until_state "$jid" cancelled
expect 0 "" -- "$demq" rm "$jid" --purge

echo "== rm: finished jobs and sweeps leave the queue, their directories kept or purged =="
key_of() { "$demq" show "$1" --json | "$py" -c 'import json,sys; print(json.load(sys.stdin)["job"]["key"])'; }
bkey=$(key_of "$bad") rkey=$(key_of "$res")
expect 2 "which jobs? give ids or keys, or --sweep NAME" -- "$demq" rm
expect 0 "" -- "$demq" rm "$bad"
check grep -q "^removed job $bad ($bkey); kept $state/jobs/$bkey$" out.txt
check [ -s "$state/jobs/$bkey/attempts/1.log" ]
expect 1 "no job $bad" -- "$demq" show "$bad"
expect 0 "" -- "$demq" rm "$rkey" --purge --json
check jsonok
check [ "$(jget 'j["purged"], j["removed"][0]["id"]')" = "True $res" ]
check [ ! -e "$state/jobs/$rkey" ] && [ -d "$state/jobs" ]
expect 0 "" -- "$demq" rm --sweep quickstart # 6 jobs, 2 of them also in sweep s
check grep -q "^sweep quickstart: 4 jobs removed, their directories kept; 2 left in other sweeps, 0 not finished$" out.txt
expect 1 "no sweep 'quickstart'" -- "$demq" rm --sweep quickstart
expect 0 "" -- "$demq" sweeps
check [ "$(grep -c "^quickstart " out.txt)" = 0 ] && grep -q "^s  *4 " out.txt
expect 0 "" -- "$demq" submit --mu 0.4 --gamma 0.05 --seed 8 --n 256 --cycles 100 --inertial-number 0.01 --packing "$packing" --sweep h --json
hid=$(jget 'j["job"]["id"]') hkey=$(jget 'j["job"]["key"]')
expect 0 "" -- "$demq" hold "$hid"
check until_state "$hid" held
expect 1 "cannot remove job '$hkey': it is held" -- "$demq" rm 999999 "$hid"
check grep -q "^demq: no job 999999" err.txt && [ "$(wc -l <err.txt)" = 2 ]
expect 1 "sweep 'h' stays with 1 jobs that have not finished" -- "$demq" rm --sweep h
expect 0 "" -- "$demq" cancel "$hid"
expect 0 "" -- "$demq" rm --sweep h --purge
check grep -q "^sweep h: 1 jobs removed, their directories deleted; 0 left in other sweeps, 0 not finished$" out.txt
check [ ! -e "$state/jobs/$hkey" ]

echo "== after a crash: SIGKILL the daemon mid-sweep, start it again; watch waits for it =="
expect 0 "" -- "$demq" sweep --name r --mu 0.5 --gamma 0.02,0.05 --seeds 1-2 --n 256 --cycles 30 \
  --inertial-number 0.01 --packing "$packing"
check grep -q "^sweep r: 4 jobs, 4 new" out.txt
"$demq" watch --sweep r --interval 0.2 >watch.out 2>watch.err &
wpid=$!
for _ in $(seq 300); do grep -q "^job .*: running" watch.out && break; sleep 0.1; done
check grep -q "^job .*: running" watch.out
dpid=$("$demq" daemon status --json | "$py" -c 'import json,sys; print(json.load(sys.stdin)["status"]["pid"])')
kill -STOP "$dpid" # still: the jobs running now are those the next daemon finds
n_running=$("$py" -c 'import sqlite3,sys; print(sqlite3.connect("file:" + sys.argv[1] + "?mode=ro", uri=True).execute("SELECT count(*) FROM jobs WHERE state = ?", ("running",)).fetchone()[0])' "$state/demq.db")
echo "($n_running jobs running at the SIGKILL)"
kill -KILL "$dpid"
for _ in $(seq 100); do kill -0 "$dpid" 2>/dev/null || break; sleep 0.1; done
expect 69 "no daemon" -- "$demq" ls
for _ in $(seq 300); do grep -q "not answering" watch.err && break; sleep 0.1; done
check grep -q "^demq: the daemon at '$state/demqd.sock' is not answering; waiting for it to come back" watch.err
check kill -0 "$wpid"
expect 0 "" -- "$demq" daemon start --workers 2
if [ "$n_running" -gt 0 ]; then
  check grep -q "^recovery: requeued $n_running jobs\? that w[a-z]* running under the previous daemon; " out.txt
else
  check [ "$(grep -c "^recovery" out.txt)" = 0 ]
fi
for _ in $(seq 1800); do kill -0 "$wpid" 2>/dev/null || break; sleep 0.1; done
if kill -0 "$wpid" 2>/dev/null; then bad "watch did not end with its sweep"; kill "$wpid"; fi
wait "$wpid"
check [ $? = 0 ]
check grep -q "^demq: the daemon answers again$" watch.err
check [ "$(wc -l <watch.err)" = 2 ]
check grep -q "^sweep r: 4/4 jobs finished \[#*\] 120/120 cycles" watch.out
expect 0 "" -- "$demq" watch --sweep r --interval 0.2
check grep -q "^sweep r: 4/4 jobs finished" out.txt
expect 0 "" -- "$demq" ls --sweep r --state succeeded --json
check [ "$(jget 'len(j["jobs"])')" = 4 ]
expect 0 "" -- env -u DEMQ_STATE "$demq" --state-dir "$state" daemon stop
check [ ! -S "$state/demqd.sock" ]
summary
