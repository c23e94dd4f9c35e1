#!/usr/bin/env bash
# Every test of `make test`, in order; prints one closing line "N passed, N failed".
# Run inside ./rosenv (the Makefile does).
set -u
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
# the thesis' reference data (a folder beside the checkout, or TT_THESIS_DATA): a few cross-check
# tests read it and skip with a message without it
if [ -z "${TT_THESIS_DATA:-}" ] && [ -d "$root/../shared/thesis-data" ]; then
  export TT_THESIS_DATA="$(cd "$root/../shared/thesis-data" && pwd)"
fi
echo "thesis data: ${TT_THESIS_DATA:-none (its cross-check tests skip)}"
passed=0; failed=0; failures=()
step() {  # step NAME CMD...
  local name="$1"; shift
  echo; echo "==== $name"
  if "$@"; then passed=$((passed + 1)); else failed=$((failed + 1)); failures+=("$name"); fi
}
step "lint (ruff)" .venv/bin/ruff check src scripts test bench tools
step "type check (mypy, core)" .venv/bin/mypy
step "Python 3.8 syntax and library use (vermin)" bash -c \
  '.venv/bin/vermin -q --no-tips --eval-annotations --violations -t=3.8- src scripts bench tools test && echo "vermin: every file runs on Python 3.8"'
step "catkin_lint" catkin_lint --strict -W2 "$root/.ws/src/trajectory_tracking"
step "every program and package called is installed by make setup" .venv/bin/python tools/check_installs.py
step "catkin install space (catkin_make install; scripts, launch, config resolve)" bash tools/check_install_space.sh
step "core without ROS (import check)" bash tools/check_pure_core.sh
if ls "$HOME"/.pyenv/versions/3.8*/bin/python >/dev/null 2>&1; then
  step "core tests under Python 3.8" bash tools/run_py38.sh
else
  echo "(no Python 3.8 interpreter on this machine: the 3.8 run is skipped; vermin checked the code)"
fi
step "unit and property tests (pytest)" .venv/bin/python -m pytest -q -p no:cacheprovider test/unit
step "ROS graph tests (rostest)" bash tools/run_rostests.sh
step "the graph on three hosts (network namespaces; root)" bash test/multihost/run_multihost.sh
step "planner in a real window (Xvfb + xdotool)" .venv/bin/python -m pytest -q -p no:cacheprovider test/xvfb
echo
if [ "$failed" -gt 0 ]; then echo "failed steps: ${failures[*]}"; fi
echo "make test: $passed passed, $failed failed"
[ "$failed" -eq 0 ]
