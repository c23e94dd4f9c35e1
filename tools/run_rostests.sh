#!/usr/bin/env bash
# Runs each test/rostest/*.test with rostest (its own master on a free port).
set -u
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
pass=0; fail=0; bad=()
shopt -s nullglob
tests=("$root"/test/rostest/*.test)
for t in "${tests[@]}"; do
  name="$(basename "$t")"
  echo "-- rostest $name"
  log="$(mktemp)"
  if rostest --text trajectory_tracking "$name" >"$log" 2>&1; then
    pass=$((pass + 1)); grep -E '^ \* (RESULT|TESTS|ERRORS|FAILURES)' "$log" | tr -s ' \n' ' '; echo
  else
    fail=$((fail + 1)); bad+=("$name"); tail -60 "$log"
  fi
  rm -f "$log"
done
echo "rostest: $pass passed, $fail failed ${bad[*]:-}"
[ "$fail" -eq 0 ]
