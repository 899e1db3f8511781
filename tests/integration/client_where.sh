#!/usr/bin/env bash
# Where demq finds the daemon, against real daemons (no workers): --socket, $DEMQ_SOCKET,
# --state-dir, $DEMQ_STATE, the config file ($XDG_CONFIG_HOME/demq/config or
# ~/.config/demq/config), the per-user default ($XDG_STATE_HOME/demq or ~/.local/state/demq),
# in that order; 'demq daemon status' names the rule; a malformed config file is a usage error.
# usage: client_where.sh DEMQ DEMQD
set -uo pipefail
. "$(dirname "$0")/lib.sh"
demq=$(readlink -f "$1")
export DEMQD=$(readlink -f "$2")
work=$(mktemp -d /tmp/dq.XXXXXX)
export HOME=$work/h
unset XDG_CONFIG_HOME XDG_STATE_HOME DEMQ_STATE DEMQ_SOCKET
mkdir -p "$HOME" "$work/elsewhere"
cfg=$HOME/.config/demq/config
started=()
cleanup() {
  for d in "${started[@]}"; do "$demq" --state-dir "$d" daemon stop >/dev/null 2>&1; done
  rm -rf "$work"
}
trap cleanup EXIT
cd "$work/elsewhere"
py=$(command -v /usr/bin/python3 || command -v python3)
found() { "$demq" "$@" daemon status --json | "$py" -c 'import json,sys; j=json.load(sys.stdin); print(j["found_by"], j["status"]["state_dir"])'; }

echo "== the per-user default, from any directory =="
expect 69 "no daemon at '$HOME/.local/state/demq/demqd.sock'" -- "$demq" ls
expect 0 "" -- "$demq" daemon start --workers 0
started+=("$HOME/.local/state/demq")
check grep -q "demqd started (pid [0-9]*) on '$HOME/.local/state/demq'" out.txt
check [ "$(stat -c %a "$HOME/.local/state/demq")" = 700 ]
expect 0 "" -- "$demq" daemon status
check grep -q "found by the per-user default (~/.local/state/demq)" out.txt
expect 0 "" -- sh -c "cd / && '$demq' ls"
expect 69 "no daemon at '$work/xs/demq/demqd.sock'" -- env XDG_STATE_HOME="$work/xs" "$demq" ls

echo "== the config file =="
mkdir -p "$(dirname "$cfg")"
printf '# where my daemon is\n\nstate-dir = ~/cs   # beside the others\n' >"$cfg"
expect 0 "" -- "$demq" daemon start --workers 0
started+=("$HOME/cs")
check grep -q "demqd started (pid [0-9]*) on '$HOME/cs'" out.txt
check [ "$(found)" = "state-dir in $cfg $HOME/cs" ]
mkdir -p "$work/xc/demq"
echo "state-dir = $HOME/.local/state/demq" >"$work/xc/demq/config"
check [ "$(XDG_CONFIG_HOME=$work/xc found)" = "state-dir in $work/xc/demq/config $HOME/.local/state/demq" ]
printf 'socket = ~/.local/state/demq/demqd.sock\n' >"$cfg"
check [ "$(found)" = "socket in $cfg $HOME/.local/state/demq" ]

echo "== the environment and options before the config file, in order =="
printf 'state-dir = ~/cs\n' >"$cfg"
expect 69 "no daemon at '$work/es/demqd.sock'" -- env DEMQ_STATE="$work/es" "$demq" ls
check [ "$(DEMQ_STATE=$HOME/.local/state/demq found)" = "\$DEMQ_STATE $HOME/.local/state/demq" ]
check [ "$(DEMQ_STATE=$work/es found --state-dir "$HOME/cs")" = "--state-dir $HOME/cs" ]
expect 69 "no daemon at '$work/e.sock'" -- env DEMQ_SOCKET="$work/e.sock" "$demq" --state-dir "$HOME/cs" ls
check [ "$(DEMQ_SOCKET=$HOME/cs/demqd.sock found --state-dir "$work/es")" = "\$DEMQ_SOCKET $HOME/cs" ]
check [ "$(DEMQ_SOCKET=$work/e.sock found --socket "$HOME/cs/demqd.sock")" = "--socket $HOME/cs" ]

echo "== a daemon on the config file's own socket =="
printf 'state-dir = ~/s2\nsocket = ~/s2.sock\n' >"$cfg"
expect 0 "" -- "$demq" daemon start --workers 0
started+=("$HOME/s2")
check [ -S "$HOME/s2.sock" ] && [ ! -e "$HOME/s2/demqd.sock" ]
check [ "$(found)" = "socket in $cfg $HOME/s2" ]
expect 0 "" -- "$demq" --socket "$HOME/s2.sock" daemon stop

echo "== a malformed config file is a usage error, unless the options decide =="
echo "frob = 1" >"$cfg"
expect 2 "config '$cfg' line 1: unknown key 'frob' (state-dir or socket)" -- "$demq" ls
printf '\nstate-dir = relative/dir\n' >"$cfg"
expect 2 "config '$cfg' line 2: state-dir must be an absolute path or ~/..." -- "$demq" ls
echo "state-dir" >"$cfg"
expect 2 "config '$cfg' line 1: not 'key = value'" -- "$demq" ls
expect 0 "" -- "$demq" --state-dir "$HOME/cs" ls
expect 0 "" -- env DEMQ_STATE="$HOME/cs" "$demq" ls
rm "$cfg"
for d in "${started[@]}"; do "$demq" --state-dir "$d" daemon stop >/dev/null 2>&1; done
started=()
summary
