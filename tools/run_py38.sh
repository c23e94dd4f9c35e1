#!/usr/bin/env bash
# Runs the pure-core unit tests under Python 3.8 (users' Ubuntu 20.04), in .venv38.
# Deselects `ros` (rospy/ROS modules); the rosbags-only tests (test_bagio) run with rosbags 0.9.
set -eu
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
py38=$(ls "$HOME"/.pyenv/versions/3.8*/bin/python | tail -1)
v="$root/.venv38"
if [ ! -f "$v/.stamp" ]; then
  "$py38" -m venv "$v"
  "$v/bin/pip" install -q --disable-pip-version-check "numpy<1.25" "pytest<8.4" "matplotlib<3.8" "rosbags>=0.9.20,<0.10" \
    "osqp>=0.6.2"
  touch "$v/.stamp"
fi
# a venv made before the MPC baseline: add its QP solver
"$v/bin/python" -c "import osqp" 2>/dev/null || "$v/bin/pip" install -q --disable-pip-version-check "osqp>=0.6.2"
cd "$root"
env -u PYTHONPATH -u ROS_PACKAGE_PATH MPLBACKEND=Agg "$v/bin/python" -m pytest -q -p no:cacheprovider -m "not ros" test/unit
