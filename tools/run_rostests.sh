#!/usr/bin/env bash
# Runs each test/rostest/*.test with rostest (its own master on a free port).
set -u
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
pass=0; fail=0; bad=()
shopt -s nullglob
tests=("$root"/test/rostest/*.test)
results="${ROS_HOME:-$HOME/.ros}/test_results/trajectory_tracking"
# the runner's own check: a rostest that always fails must be reported as failed
echo "-- rostest canary_fails.test (must fail)"
if rostest trajectory_tracking canary_fails.test >/dev/null 2>&1; then
  echo "rostest: the canary test passed: rostest does not report failures here, no result can be trusted"
  exit 1
fi
for t in "${tests[@]}"; do
  name="$(basename "$t")"
  echo "-- rostest $name"
  log="$(mktemp)"; started="$(mktemp)"  # $started: a file older than this test's results
  # not --text: in text mode rostest never reads the test's results, so a failing test node
  # still exits 0 (rostest/runner.py); without it rostest exits 2 on a failure
  if rostest trajectory_tracking "$name" >"$log" 2>&1; then
    pass=$((pass + 1)); sed 's/\x1b\[[0-9;]*m//g' "$log" | grep -E '^ \* (RESULT|TESTS|ERRORS|FAILURES)' | tr -s ' \n' ' '; echo
    # what the test measured (its MEASURED lines, kept in its XML result's system-out)
    for x in "$results"/rosunit-*.xml; do
      [ "$x" -nt "$started" ] && grep -o 'MEASURED[^&<]*' "$x" | sed 's/^/   /'
    done
  else
    fail=$((fail + 1)); bad+=("$name"); tail -40 "$log"
    # the test node's own report (assertion messages) from its XML result
    for x in "$results"/rosunit-*.xml; do
      if [ "$x" -nt "$started" ] && grep -q '<failure\|<error' "$x"; then echo "== $x"; cat "$x"; echo; fi
    done
  fi
  rm -f "$log" "$started"
done
echo "rostest: $pass passed, $fail failed ${bad[*]:-}"
[ "$fail" -eq 0 ]
