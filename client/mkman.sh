#!/bin/sh
# mkman.sh - a man page made from a program's own --help and, with --commands, from the
# --help of each command its help lists (the command table), so the page says what the
# program says. Run at build time for demq.1, demqd.8 and demq-engine.1 (client/CMakeLists.txt).
# usage: mkman.sh OUT SECTION NAME 'WHAT IT IS' VERSION PROGRAM [--commands]
set -eu
out=$1 section=$2 name=$3 what=$4 version=$5 prog=$6 with_commands=${7:-}

# roff: backslashes escaped, a leading . or ' made literal, no-fill so the help's layout stays
block() {
  echo ".nf"
  sed -e 's/\\/\\e/g' -e "s/^\\([.']\\)/\\\\\\&\\1/"
  echo ".fi"
}

# the commands of a help text: the first word of each line under "Commands:" / "commands:"
commands() {
  awk '/^[Cc]ommands:$/ { on = 1; next } on && /^$/ { exit } on && NF { print $1 }'
}

tmp=$out.tmp
{
  upper=$(echo "$name" | tr a-z- A-Z-)
  echo ".TH $upper $section \"\" \"demq $version\" \"demq manual\""
  echo ".SH NAME"
  echo "$name \\- $what"
  echo ".SH DESCRIPTION"
  "$prog" --help | block
  if [ "$with_commands" = --commands ]; then
    echo ".SH COMMANDS"
    for c in $("$prog" --help | commands); do
      echo ".SS $c"
      "$prog" "$c" --help | block
    done
  fi
  echo ".SH SEE ALSO"
  echo "demq(1), demqd(8), demq-engine(1); in the source tree: README.md, schema/api.md,"
  echo "schema/job.md, docs/engine.md"
} >"$tmp"
mv "$tmp" "$out"
