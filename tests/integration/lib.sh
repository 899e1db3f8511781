# lib.sh - what the integration test scripts share (sourced, not run): counters, checks and
# the expect helper. Each script prints "N passed, N failed" last with `summary`.
passed=0 failed=0
ok() { passed=$((passed + 1)); }
bad() { failed=$((failed + 1)); echo "FAILED: $*"; }
# check COMMAND...: the command's success is one check
check() { if "$@"; then ok; else bad "$*"; fi; }

# expect STATUS PATTERN -- COMMAND...: the exit status, and a stderr line matching PATTERN
# (if not empty); stdout and stderr are left in out.txt and err.txt
expect() {
  local want=$1 pattern=$2
  shift 3
  "$@" >out.txt 2>err.txt
  local got=$?
  if [ "$got" -ne "$want" ]; then
    bad "'$*' exited $got, want $want; stderr: $(cat err.txt)"
  elif [ -n "$pattern" ] && ! grep -q -- "$pattern" err.txt; then
    bad "'$*': stderr lacks '$pattern': $(cat err.txt)"
  else
    ok
  fi
}

summary() {
  echo "$passed passed, $failed failed"
  [ "$failed" -eq 0 ]
}
