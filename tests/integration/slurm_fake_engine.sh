#!/usr/bin/env bash
# A stand-in for demq-engine in the Slurm tests, with its exit protocol and nothing else:
# `run --job-dir DIR [--exit N] [--sleep S]` sleeps S (whole) seconds and exits N (default 0); SIGTERM
# or SIGUSR1 meanwhile: "checkpoint" (DIR/checkpoint) and exit 75. A run that finds
# DIR/checkpoint "resumes" and exits 0 at once. Logs one line per event to DIR/engine.log.
[ "${1:-}" = run ] && [ "${2:-}" = --job-dir ] && [ -n "${3:-}" ] || exit 64
dir=$3
shift 3
code=0 sleep_s=0
while [ $# -gt 0 ]; do
    case $1 in
    --exit) code=$2 ;;
    --sleep) sleep_s=$2 ;;
    *) exit 64 ;;
    esac
    shift 2
done
log() { echo "$* restart=${SLURM_RESTART_COUNT:-0} pid=$$" >>"$dir/engine.log"; }

sig=
trap 'sig=TERM' TERM
trap 'sig=USR1' USR1
echo $$ >"$dir/engine.pid.tmp" && mv -f "$dir/engine.pid.tmp" "$dir/engine.pid" # traps are set
if [ -e "$dir/checkpoint" ]; then
    log resumed
    exit 0
fi
log start
# one-second naps: scancel signals every process of the job, so a nap may die of the same
# SIGTERM a moment before this shell sees it; the loop then goes on until the trap has run
end=$((SECONDS + sleep_s))
while [ -z "$sig" ] && [ "$SECONDS" -lt "$end" ]; do
    sleep 1 &
    wait $!
done
if [ -n "$sig" ]; then
    log "got $sig"
    echo "$sig" >"$dir/checkpoint"
    exit 75
fi
log "exit $code"
exit "$code"
