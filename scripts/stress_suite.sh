#!/usr/bin/env bash
# Run `make test` N times in a row with two CPU-bound processes beside it (the load of a busy
# 2-core CI machine), and stop at the first failure.  Usage: scripts/stress_suite.sh [N] [make args]
#   N          how many runs (default 3)
#   make args  passed to make, e.g. PYTEST_ARGS="-k lockstep -x" (pytest options after `pytest tests`)
# Prints one line per run (pass/fail, pytest's summary) and the logs' directory; exits non-zero
# if a run failed.  DDS stays on loopback: `make test` sets ROS_AUTOMATIC_DISCOVERY_RANGE and a
# ROS_DOMAIN_ID of its own.
set -uo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
runs=${1:-3}
shift || true
logs=$(mktemp -d /tmp/nlg-stress.XXXXXX)
burners=()
for _ in 1 2; do
  ( while :; do :; done ) &
  burners+=($!)
done
trap 'kill "${burners[@]}" 2>/dev/null' EXIT
echo "stress: $runs run(s) of make test beside ${#burners[@]} CPU burners (pids ${burners[*]}); logs in $logs"
passed=0
for i in $(seq 1 "$runs"); do
  start=$(date +%s)
  make test "$@" > "$logs/run$i.log" 2>&1
  code=$?
  summary=$(grep -E '^(=+ )?[0-9]+ (passed|failed)|(passed|failed|error).* in [0-9.]+s' "$logs/run$i.log" | tail -1)
  echo "stress: run $i/$runs exit $code after $(( $(date +%s) - start )) s, load $(cut -d' ' -f1-3 /proc/loadavg): $summary"
  if [ "$code" -ne 0 ]; then
    grep -E '^(FAILED|ERROR) ' "$logs/run$i.log" | sed 's/^/stress:   /'
    echo "stress: run $i failed; log: $logs/run$i.log"
    exit 1
  fi
  passed=$((passed + 1))
done
echo "stress: $passed/$runs passed in a row"
