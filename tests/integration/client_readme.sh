#!/usr/bin/env bash
# The README's command lines, as written, read from README.md when the test runs: every line of
# the demq tour, in order, from a fresh home directory (so the per-user default state directory
# is the tour's own), and the line of "Two commands" that stops the demo's daemon. Each must
# exit 0, and where a line's comment says what it gives (the daemon's directory, the jobs a
# sweep makes, the table's columns, where the figures go), that is checked too.
# usage: client_readme.sh README.md BUILD_DIR
set -uo pipefail
. "$(dirname "$0")/lib.sh"
readme=$(readlink -f "$1")
build=$(readlink -f "$2")
work=$(mktemp -d /tmp/dq.XXXXXX)
export HOME=$work/h
mkdir -p "$HOME"
unset DEMQD DEMQ_ENGINE DEMQ_SOCKET DEMQ_STATE XDG_CONFIG_HOME XDG_STATE_HOME
export PATH=$build/client:$PATH
py=$(command -v /usr/bin/python3 || command -v python3)
cleanup() {
  demq daemon stop >/dev/null 2>&1
  demq --state-dir "$work/demq-state" daemon stop >/dev/null 2>&1
  rm -rf "$work"
}
trap cleanup EXIT
cd "$work"

# the tour: the indented block after "A tour:", one command a line ("\" continuations joined)
# with its comment (comment-only lines belong to the command above), as COMMAND<TAB>COMMENT
"$py" - "$readme" >tour.txt <<'EOF'
import re, sys
lines = open(sys.argv[1]).read().split("\n")
i = next(k for k, l in enumerate(lines) if l.rstrip().endswith("A tour:")) + 1
while not lines[i].strip():
    i += 1
tour, cont = [], False
while i < len(lines) and lines[i].startswith("    "):
    m = re.match(r"^\s*(.*?)\s*(?:#\s?(.*))?$", lines[i])
    code, comment = m.group(1), m.group(2) or ""
    if cont:
        tour[-1][0] += " " + code.rstrip("\\").strip()
        tour[-1][1] = comment
    elif code:
        tour.append([code.rstrip("\\").strip(), comment])
    elif tour:
        tour[-1][1] += " " + comment
    cont = code.endswith("\\")
    i += 1
for code, comment in tour:
    print(code + "\t" + comment)
EOF
check [ "$(grep -c "^demq " tour.txt)" -ge 10 ]
check [ "$(grep -vc "^demq " tour.txt)" = 0 ]

# ~/x in a comment is $HOME/x
home_path() { echo "${1/#\~/$HOME}"; }

echo "== the tour =="
sweep_jobs=0
while IFS=$'\t' read -r -u 3 cmd comment; do
  echo "\$ $cmd"
  expect 0 "" -- bash -c "$cmd"
  case $cmd in
  "demq daemon start"*)
    check grep -q "^demqd started (pid [0-9]*) on '$(home_path "${comment##* on }")'" out.txt ;;
  "demq sweep "*)
    said=$(echo "$comment" | grep -o "^[0-9]* jobs, [0-9]* new, [0-9]* already existed")
    check [ -n "$said" ] && grep -q "^sweep fig2: $said$" out.txt
    sweep_jobs=${said%% *} ;;
  "demq sweeps"*)
    check grep -q "^fig2  *$sweep_jobs " out.txt ;;
  "demq watch"*)
    check grep -q "^sweep fig2: $sweep_jobs/$sweep_jobs jobs finished" out.txt ;;
  "demq ls --sweep"*)
    check [ "$(grep -c " succeeded " out.txt)" = "$sweep_jobs" ]
    IFS=, read -r -a cols <<<"$comment"
    for c in "${cols[@]}"; do
      c=$(echo "$c" | tr -d ' ')
      check sh -c "head -1 out.txt | grep -qw -- '$c'"
    done ;;
  "demq ls --format"*)
    check grep -q "^ *id  mu  *Gamma  *seed  phi$" out.txt ;;
  "demq show 3"*)
    check grep -q "^job 3  key [0-9a-f]*  state succeeded" out.txt
    check grep -q "^  directory $HOME/.local/state/demq/jobs/" out.txt ;;
  "demq logs 3"*)
    check [ -s out.txt ] ;;
  "demq export"*)
    check [ "$(wc -l <fig2.csv)" = $((sweep_jobs + 1)) ]
    check "$py" -c 'import csv; r = list(csv.DictReader(open("fig2.csv"))); assert all(0.7 < float(x["phi"]) < 0.9 for x in r)' ;;
  "demq analyze"*)
    figures=$(home_path "${comment##* in }")
    check [ "$(grep -c "/analysis.h5$" out.txt)" = "$sweep_jobs" ]
    if /usr/bin/python3 -c 'import h5py, matplotlib' 2>/dev/null; then
      check grep -q "^figures: ${figures%/}/" out.txt
      check sh -c "ls '$figures' | grep -q '\.png$'"
    else
      check grep -q "^No figures" out.txt
    fi ;;
  esac
done 3<tour.txt
check [ "$sweep_jobs" -gt 0 ]

echo "== two commands: the line that stops the demo's daemon =="
"$py" - "$readme" >two.txt <<'EOF'
import re, sys
text = open(sys.argv[1]).read()
section = text.split("\n## Two commands", 1)[1].split("\n## ", 1)[0]
for line in re.findall(r"`(build/client/demq [^`]*)`", section):
    print(line)
EOF
check [ "$(wc -l <two.txt)" -ge 1 ]
ln -s "$build" build
while read -r -u 3 cmd; do
  # the daemon the demo leaves running: scripts/demo's quickstart starts it on demq-state
  expect 0 "" -- build/client/demq --state-dir demq-state daemon start --workers 0
  echo "\$ $cmd"
  expect 0 "" -- bash -c "$cmd"
  check [ ! -S demq-state/demqd.sock ]
done 3<two.txt
summary
