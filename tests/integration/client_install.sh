#!/usr/bin/env bash
# 'cmake --install' of the build tree into a fresh prefix, then what is installed, as a user
# meets it: the programs find each other (demq -> demqd -> demq-engine), the man pages render
# and have every command, the bash completion completes commands, options and their values,
# and offers every option each command's help names; the zsh one parses and loads (if zsh is
# installed).
# usage: client_install.sh BUILD_DIR
set -uo pipefail
. "$(dirname "$0")/lib.sh"
build=$(readlink -f "$1")
work=$(mktemp -d /tmp/dq.XXXXXX)
prefix=$work/p
cleanup() {
  [ -S "$work/s/demqd.sock" ] && "$prefix/bin/demq" --state-dir "$work/s" daemon stop >/dev/null 2>&1
  rm -rf "$work"
}
trap cleanup EXIT
cd "$work"
unset DEMQD DEMQ_ENGINE DEMQ_SOCKET DEMQ_STATE XDG_CONFIG_HOME XDG_STATE_HOME
export HOME=$work/h
py=$(command -v /usr/bin/python3 || command -v python3)

echo "== cmake --install =="
expect 0 "" -- cmake --install "$build" --prefix "$prefix"
for f in bin/demq bin/demqd bin/demq-engine bin/demq-plot-phi bin/demq-plot-analysis \
  share/bash-completion/completions/demq share/zsh/site-functions/_demq \
  share/man/man1/demq.1 share/man/man1/demq-engine.1 share/man/man8/demqd.8; do
  check [ -s "$prefix/$f" ]
done
check [ -x "$prefix/bin/demq-plot-phi" ] && [ -x "$prefix/bin/demq-plot-analysis" ]
demq=$prefix/bin/demq

echo "== the installed programs find each other =="
expect 0 "" -- "$demq" --state-dir "$work/s" daemon start --workers 0
check grep -q "^demqd started (pid [0-9]*) on '$work/s', 0 workers" out.txt
expect 0 "" -- "$demq" --state-dir "$work/s" daemon status --json
check [ "$("$py" -c 'import json,sys; print(json.load(sys.stdin)["status"]["engine"])' <out.txt)" = "$prefix/bin/demq-engine" ]
expect 0 "" -- "$demq" --state-dir "$work/s" daemon stop

echo "== man pages =="
for page in man1/demq.1 man1/demq-engine.1 man8/demqd.8; do
  expect 0 "" -- groff -man -Tutf8 -ww -z "$prefix/share/man/$page"
  check [ ! -s err.txt ]
done
for c in $("$demq" --help | awk '/^Commands:$/ { on = 1; next } on && /^$/ { exit } on { print $1 }'); do
  check grep -q "^\.SS $c$" "$prefix/share/man/man1/demq.1"
done
check grep -q "^\.SS analyze-sweep$" "$prefix/share/man/man1/demq-engine.1"
check grep -q "^\.SH NAME" "$prefix/share/man/man8/demqd.8"
if command -v man >/dev/null; then
  check sh -c "MANWIDTH=100 man -l '$prefix/share/man/man1/demq.1' 2>/dev/null | grep -q '^DEMQ(1)'"
fi

echo "== bash completion =="
. "$prefix/share/bash-completion/completions/demq"
check complete -p demq >/dev/null
comp() { COMP_WORDS=("$@") COMP_CWORD=$(($# - 1)) COMPREPLY=(); _demq; echo "${COMPREPLY[*]}"; }
check [ "$(comp demq ca)" = cancel ]
check [ "$(comp demq sw)" = "sweep sweeps" ]
check [ "$(comp demq --state-dir /x --js)" = --json ]
check [ "$(comp demq ls --st)" = "--state --state-dir" ]
check [ "$(comp demq ls --state su)" = succeeded ]
check [ "$(comp demq ls --format pr)" = "priority pressure" ]
check [ "$(comp demq --state-dir /x daemon st)" = "start stop status" ]
check [ "$(comp demq export --format j)" = json ]
check [ "$(comp demq help wa)" = watch ]
check [ "$(comp demq submit --mu '')" = "" ]
check [ "$(comp demq watch --j)" = "" ] # watch refuses --json
mkdir -p "$work/dir.d"
check [ "$(comp demq --state-dir "$work/dir.")" = "$work/dir.d" ]
# every command of the help, and every option each command's help names
all=$(comp demq '')
for c in $("$demq" --help | awk '/^Commands:$/ { on = 1; next } on && /^$/ { exit } on { print $1 }'); do
  case " $all " in *" $c "*) ok ;; *) bad "'$c' is not completed" ;; esac
  offered=" $(comp demq "$c" --) "
  for o in $("$demq" "$c" --help | grep -o -- '--[a-z][a-z-]*' | sort -u); do
    case $offered in *" $o "*) ok ;; *) bad "'demq $c --help' names $o, completion does not offer it" ;; esac
  done
done

echo "== zsh completion =="
if command -v zsh >/dev/null; then
  check zsh -n "$prefix/share/zsh/site-functions/_demq"
  check zsh -fc "fpath=('$prefix/share/zsh/site-functions' \$fpath); autoload -Uz compinit; compinit -u -D; autoload -Uz _demq; whence -w _demq | grep -q function"
else
  echo "(zsh not installed: the zsh completion is not checked here)"
fi
summary
