#!/usr/bin/env bash
# The main job of `make run`: the simulated TurtleBot3 Burger with a simulated OptiTrack in a
# real ROS graph (its own master on a free port), closed loop on the shipped TurtleBot3 circle,
# headless; ends with the executor's summary and a figure of the run.
# Usage (inside ./rosenv): bash tools/run_main.sh OUT_DIR [roslaunch args...]
set -eu
out="${1:-out}"; shift || true
mkdir -p "$out/run"
out="$(cd "$out" && pwd)"
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
export ROS_MASTER_URI="http://127.0.0.1:$port"
echo "make run: simulated TurtleBot3 Burger + OptiTrack, closed loop on circle_tb3 (ROS master on port $port)"
echo "make run: results in $out/run"
rm -f "$out/run/summary.json" "$out/run/run.png" "$out/run/run.csv"
log="$out/run/roslaunch.log"
set -o pipefail
roslaunch -p "$port" trajectory_tracking sim.launch trajectory:=circle_tb3 controller:=robust \
  output_dir:="$out/run" "$@" 2>&1 | tee "$log"
echo
# roslaunch exits 0 when a required node dies: a node's failure is read from its log and the
# summary the executor writes only at the end of a completed run
if grep -qE 'REQUIRED process \[[^]]+\] has died!' "$log" && grep -qE 'exit code [1-9]' "$log"; then
  echo "make run: a required node failed (see $log)" >&2
  exit 1
fi
if [ ! -f "$out/run/summary.json" ]; then
  echo "make run: the run did not complete: no $out/run/summary.json (see $log)" >&2
  exit 1
fi
echo "make run: summary $out/run/summary.json"
echo "make run: figure  $out/run/run.png"
