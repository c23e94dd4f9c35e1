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
roslaunch -p "$port" trajectory_tracking sim.launch trajectory:=circle_tb3 mode:=closed_loop \
  output_dir:="$out/run" "$@"
echo
echo "make run: summary $out/run/summary.json"
echo "make run: figure  $out/run/run.png"
