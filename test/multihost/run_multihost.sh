#!/usr/bin/env bash
# The graph spread over three hosts: three network namespaces on this machine, each with the
# environment docs/README_lab.md gives the lab's machines (ROS_MASTER_URI = the PC's address,
# ROS_IP = the host's own; no host names), and the lab's per-machine launch files:
#
#   A (the PC, 10.77.0.1):     roscore, launch/lab/pc.launch (the executor, the planner headless,
#                              sending circle_tb3 by itself); holds the switch:
#                              the bridge br0 with one port (veth) per other host
#   B (the robot, 10.77.0.2):  launch/lab/robot_sim.launch (robot_sim for the TurtleBot3)
#   C (the mocap, 10.77.0.3):  launch/lab/mocap_sim.launch (mocap_sim + link for the OptiTrack PC)
#
# Checks: the run converges across the namespaces; unplugging B's cable (its port on A's switch
# down) stops the robot within robot_sim's cmd_timeout_s, seen from inside B (a probe node there
# records robot_sim's odometry and the cmd_vel it receives); plugging it back in lets the
# executor resume (docs/README_lab.md, "A cut network"); then unplugging C (the mocap PC and the
# link) makes the executor's cmd_vel exactly zero within pose_timeout_s + one period of the last
# pose it received (seen on A: a probe there records the poses and the cmd_vel), the robot stops
# (B's odometry) and, plugged back in, the run resumes by itself. Prints MEASURED lines and
# "multihost: passed" / "multihost: FAILED".
#
# Needs root (ip netns). Not root: skips with a message, unless CI or TT_MULTIHOST_REQUIRED=1 is
# set (then it fails). Everything it creates (namespaces, processes) is removed on exit, on a
# failure or an interrupt too (trap). Run inside ./rosenv (run_all_tests.sh does).
# Parameters (environment): MH_E_MAX_M (0.01), MH_CUT_S (3), MH_SLACK_S (0.2; 0.8 with model:=burger,
# whose wheels stop 1.09 s after the last command: 0.6 s beyond cmd_timeout_s), MH_ROBOT_ARGS (extra
# robot_sim.launch arguments, e.g. "model:=burger"), MH_TCP_RTO_MAX_MS (each host's
# net.ipv4.tcp_rto_max_ms: the longest TCP retransmission timeout, Linux >= 6.15), MH_EXECUTOR_EXTRA
# (pc.launch's executor_extra, e.g. "{odom_watchdog: false}"), MH_WATCH_S (5: the window after the
# restore over which the commands' gaps and e_norm's peak are measured); MH_KEEP=1 keeps the
# logs and the probes' CSVs of a passing run (a failing run always keeps them).
# The mocap host's cut: MH_MOCAP_CUT_S (3; 0: no cut of C), MH_MOCAP_SLACK_S (0.2: the executor's zero
# beyond pose_timeout_s + one period, for a host freeze), MH_ROBOT_LAG_S (0.1: the robot's odometry
# zero beyond that; about 0.7 with model:=burger, whose wheels stop 0.6 s after the zero command).
set -u
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
here="$root/test/multihost"
e_max="${MH_E_MAX_M:-0.01}"        # [m] the executor's e_norm after convergence / after the resume
cut_s="${MH_CUT_S:-3}"             # [s] how long B's link stays down
slack="${MH_SLACK_S:-0.2}"         # [s] stop latency beyond cmd_timeout_s: one odom period + a host freeze
mocap_cut_s="${MH_MOCAP_CUT_S:-3}"  # [s] how long C's link stays down
mocap_slack="${MH_MOCAP_SLACK_S:-0.2}"  # [s] the executor's zero beyond pose_timeout_s + one period
robot_lag="${MH_ROBOT_LAG_S:-0.1}"      # [s] the robot's zero beyond the executor's limit
pose_timeout="$(sed -n 's/^pose_timeout_s: *\([0-9.]*\).*/\1/p' "$root/config/executor.yaml")"
rate_hz="$(sed -n 's/^rate_hz: *\([0-9.]*\).*/\1/p' "$root/config/executor.yaml")"
cmd_timeout="$(sed -n 's/^cmd_timeout_s: *\([0-9.]*\).*/\1/p' "$root/config/robot_sim.yaml")"
v_max="$(sed -n 's/^v_max_mps: *\([0-9.]*\).*/\1/p' "$root/config/robot_sim.yaml")"
w_max="$(sed -n 's/^w_max_radps: *\([0-9.]*\).*/\1/p' "$root/config/robot_sim.yaml")"

if [ "$(id -u)" != 0 ]; then
  if [ -n "${CI:-}" ] || [ "${TT_MULTIHOST_REQUIRED:-0}" = 1 ]; then
    echo "multihost: FAILED: needs root for ip netns (CI / TT_MULTIHOST_REQUIRED set)"; exit 1
  fi
  echo "multihost: skipped: needs root for ip netns (docs/TESTING.md)"; exit 0
fi

tag="tt$$"                                  # unique per run: parallel runs do not collide
A="${tag}a"; B="${tag}b"; C="${tag}c"
ipA=10.77.0.1; ipB=10.77.0.2; ipC=10.77.0.3
master="http://$ipA:11311"
tmp="$(mktemp -d /tmp/multihost.XXXXXX)"
pids=()
created=()
child=""

cleanup() {
  local rc=$?
  trap - EXIT INT TERM
  [ -n "$child" ] && kill "$child" 2>/dev/null
  for p in "${pids[@]}"; do kill -INT -- "-$p" 2>/dev/null; done   # roslaunch stops its nodes on SIGINT
  local end=$((SECONDS + 10))
  for p in "${pids[@]}"; do
    while kill -0 -- "-$p" 2>/dev/null && [ $SECONDS -lt $end ]; do sleep 0.2; done
    kill -KILL -- "-$p" 2>/dev/null
  done
  for ns in "${created[@]}"; do          # anything else still running in our namespaces
    for p in $(ip netns pids "$ns" 2>/dev/null); do kill -KILL "$p" 2>/dev/null; done
    ip netns del "$ns" 2>/dev/null
  done
  if [ "$rc" != 0 ]; then
    echo "multihost: FAILED (logs: $tmp)"
    for f in "$tmp"/*.log; do [ -s "$f" ] && { echo "== $f"; tail -15 "$f"; }; done
  elif [ "${MH_KEEP:-0}" = 1 ]; then
    echo "multihost: logs and probe files kept in $tmp (MH_KEEP=1)"
  else
    rm -rf "$tmp"
  fi
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

fail() { echo "multihost: $*"; exit 1; }
# run CMD...: CMD in the background, waited for (a signal's trap runs at once, not after CMD)
run() { "$@" & child=$!; wait "$child"; local rc=$?; child=""; return "$rc"; }

# -- the network: three namespaces, a bridge in A, a veth "cable" from each of B and C to it
for ns in "$A" "$B" "$C"; do
  ip netns add "$ns" || fail "cannot create network namespace $ns (ip netns add, as root)"
  created+=("$ns")
  ip -n "$ns" link set lo up
done
ip -n "$A" link add br0 type bridge
ip -n "$A" addr add "$ipA/24" dev br0
ip -n "$A" link set br0 up
for h in B C; do
  ns="${!h}"; ip="ip$h"
  ip -n "$A" link add "port$h" type veth peer name eth0 netns "$ns" || fail "cannot create the veth pair to $h"
  ip -n "$A" link set "port$h" master br0 up
  ip -n "$ns" addr add "${!ip}/24" dev eth0
  ip -n "$ns" link set eth0 up
done
if [ -n "${MH_TCP_RTO_MAX_MS:-}" ]; then   # Linux >= 6.15: cap TCP's retransmission backoff
  for ns in "$A" "$B" "$C"; do
    ip netns exec "$ns" sh -c "echo $MH_TCP_RTO_MAX_MS > /proc/sys/net/ipv4/tcp_rto_max_ms" \
      || fail "cannot set net.ipv4.tcp_rto_max_ms = $MH_TCP_RTO_MAX_MS in $ns (Linux >= 6.15, >= 1000)"
  done
fi
echo "multihost: namespaces $A (PC $ipA, bridge), $B (robot $ipB), $C (mocap $ipC) up"

# on_host NS IP LOG CMD...: CMD in namespace NS with that host's lab environment, its own process group
on_host() {
  local ns="$1" ip="$2" log="$3"; shift 3
  ip netns exec "$ns" env ROS_MASTER_URI="$master" ROS_IP="$ip" ROS_HOME="$tmp/ros_home_$ns" \
    setsid "$@" >"$log" 2>&1 &
  pids+=("$!")
}

wait_master() {  # wait_master NS DEADLINE_S IP: the master in A answers, asked from NS (address IP)
  local end=$((SECONDS + $2))
  while [ $SECONDS -lt $end ]; do
    ip netns exec "$1" env ROS_MASTER_URI="$master" ROS_IP="$3" rosparam get /run_id >/dev/null 2>&1 && return 0
    sleep 0.3
  done
  return 1
}

t0=$SECONDS
on_host "$A" "$ipA" "$tmp/roscore.log" roscore -p 11311
wait_master "$A" 30 "$ipA" || fail "roscore did not start in $A within 30 s"
wait_master "$B" 5 "$ipB" || fail "the master is not reachable from $B"
wait_master "$C" 5 "$ipC" || fail "the master is not reachable from $C"
echo "multihost: roscore in $A after $((SECONDS - t0)) s"

# shellcheck disable=SC2086  # MH_ROBOT_ARGS: extra name:=value words for robot_sim.launch
on_host "$B" "$ipB" "$tmp/robot.log" roslaunch trajectory_tracking robot_sim.launch output:=log ${MH_ROBOT_ARGS:-}
on_host "$C" "$ipC" "$tmp/mocap.log" roslaunch trajectory_tracking mocap_sim.launch output:=log
on_host "$B" "$ipB" "$tmp/probe_b.log" python "$here/probe.py" --name probe_robot \
  --odom "$tmp/odom_b.csv" --cmd "$tmp/cmd_b.csv"
on_host "$A" "$ipA" "$tmp/probe_a.log" python "$here/probe.py" --name probe_pc --status "$tmp/status_a.csv" \
  --pose "$tmp/pose_a.csv" --cmd "$tmp/cmd_a.csv"
# the executor once the robot's odometry reaches the probe in B (robot_sim is up)
end=$((SECONDS + 30))
while [ ! -s "$tmp/odom_b.csv" ] && [ $SECONDS -lt $end ]; do sleep 0.2; done
[ -s "$tmp/odom_b.csv" ] || fail "no odometry from robot_sim in $B within 30 s"
# the executor and the planner, headless: it loads circle_tb3 (robot_sim.launch's default start) and
# sends it by itself once it has the robot's pose from C and the executor subscribes
on_host "$A" "$ipA" "$tmp/pc.log" roslaunch trajectory_tracking pc.launch output:=log \
  output_dir:="$tmp/run" planner:=true headless:=true load:=circle_tb3 send:=true \
  executor_extra:="${MH_EXECUTOR_EXTRA:-{\}}"

run python "$here/check_multihost.py" converged --status "$tmp/status_a.csv" --e-max-m "$e_max" --within-s 30 \
  || exit 1

# -- unplug B: its port on A's switch down; B's own interface stays up (B's local graph lives on)
t_cut="$(date +%s.%N)"   # taken just before: the stop latency is not understated
ip -n "$A" link set portB down
echo "multihost: B's link down for $cut_s s"
run sleep "$cut_s"   # the cut's duration (what is measured is recorded by the probes meanwhile)
ip -n "$A" link set portB up
t_restore="$(date +%s.%N)"   # taken just after: the resume delays are not understated
run python "$here/check_multihost.py" cut --odom "$tmp/odom_b.csv" --cmd "$tmp/cmd_b.csv" \
  --status "$tmp/status_a.csv" --t-cut "$t_cut" --t-restore "$t_restore" --cmd-timeout-s "$cmd_timeout" \
  --slack-s "$slack" --e-max-m "$e_max" --resume-within-s 20 --watch-s "${MH_WATCH_S:-5}" \
  --v-max "$v_max" --w-max "$w_max" || exit 1

# -- unplug C (the mocap PC and the link): its port on A's switch down; the robot stays connected
if [ "$mocap_cut_s" != 0 ]; then
  t_cut="$(date +%s.%N)"
  ip -n "$A" link set portC down
  echo "multihost: C's link down for $mocap_cut_s s"
  run sleep "$mocap_cut_s"
  ip -n "$A" link set portC up
  t_restore="$(date +%s.%N)"
  period="$(python -c "print(1.0 / $rate_hz)")"
  run python "$here/check_multihost.py" cut_mocap --pose "$tmp/pose_a.csv" --cmd-pc "$tmp/cmd_a.csv" \
    --odom "$tmp/odom_b.csv" --status "$tmp/status_a.csv" --t-cut "$t_cut" --t-restore "$t_restore" \
    --pose-timeout-s "$pose_timeout" --period-s "$period" --slack-s "$mocap_slack" --robot-lag-s "$robot_lag" \
    --e-max-m "$e_max" --resume-within-s 20 --watch-s "${MH_WATCH_S:-5}" --v-max "$v_max" --w-max "$w_max" \
    || exit 1
fi
echo "multihost: passed ($((SECONDS - t0)) s)"
