#!/usr/bin/env python3
"""Benchmark of the whole simulated ROS graph (not a test): cmd_vel rate, jitter, latency, CPU.

Starts ``test/launch/sim_graph.launch`` with ``roslaunch -p PORT`` (its own master on a free
port), waits until the executor tracks, then measures for ``--duration`` seconds (60):

- from this process' receipt times: the achieved ``cmd_vel`` rate, the period jitter
  ``|Δt − 1/120 s|`` p50/p99/max, and the delay from a delivered pose (``link/zb/pose``)
  to the next ``cmd_vel`` (an upper bound of "pose arrival to first command using it", as seen
  by a third process: it includes both messages' transport);
- from the executor's own statistics (``executor/status`` JSON: ``rate_hz_achieved``,
  ``period_jitter_ms_p50/p99/max``, ``latency_ms_p50/p99``: pose arrival in the executor to
  the first command computed with it), the last values of the window;
- the CPU use of each node (``/proc/PID/stat``, percent of one core);
- host stalls: this 2-core VM at times freezes every process for 20 to 200 ms (a SCHED_FIFO
  sleeper sees them too); the gaps over 20 ms of robot_sim's 100 Hz odometry mark them, and
  the jitter and latency p99 are also given outside those windows.

Targets (issue 3): rate 120 Hz within 0.5 %, jitter p99 < 2 ms, latency p99 < 5 ms.

    ./rosenv python bench/bench_graph.py                    # 60 s, figure_eight_tb3
    ./rosenv python bench/bench_graph.py --duration 20 --launch-arg mode:=intermittent
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
import xmlrpc.client
from pathlib import Path
from typing import Dict, List, Optional

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
NODES = ("/executor", "/robot_sim", "/mocap_sim", "/link")
TARGET_RATE_HZ = 120.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def cpu_seconds(pid: int) -> Optional[float]:
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return None


def pct(x: List[float], q: float) -> float:
    return float(np.percentile(x, q)) if len(x) else float("nan")


def parse_args(argv: Optional[List[str]] = None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=60.0, help="measurement window [s] (60)")
    ap.add_argument("--warmup", type=float, default=3.0, help="tracking time before measuring [s] (3)")
    ap.add_argument("--trajectory", default="figure_eight_tb3",
                    help="trajectory (default figure_eight_tb3: 67 s, longer than the window)")
    ap.add_argument("--port", type=int, default=0, help="master port (0: a free one)")
    ap.add_argument("--launch-arg", action="append", default=[], metavar="NAME:=VALUE",
                    help="extra sim_graph.launch argument (repeatable)")
    ap.add_argument("--json", type=Path, help="also write the results there")
    return ap.parse_args(argv)


def main(argv: Optional[List[str]] = None) -> int:
    args = parse_args(argv)
    port = args.port or free_port()
    env = dict(os.environ, ROS_MASTER_URI=f"http://localhost:{port}")
    os.environ["ROS_MASTER_URI"] = env["ROS_MASTER_URI"]
    log = open(f"/tmp/bench_graph_{port}.log", "w")
    cmd = ["roslaunch", "-p", str(port), str(ROOT / "test/launch/sim_graph.launch"),
           f"trajectory:={args.trajectory}", "executor_extra:={exit_on_finish: false}", *args.launch_arg]
    print(f"bench_graph: {' '.join(cmd)} (log {log.name})", flush=True)
    launch = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        return run(args, launch)
    finally:
        if launch.poll() is None:
            os.killpg(launch.pid, signal.SIGINT)
            try:
                launch.wait(20)
            except subprocess.TimeoutExpired:
                os.killpg(launch.pid, signal.SIGKILL)
        log.close()


def run(args: argparse.Namespace, launch: subprocess.Popen) -> int:
    import rosgraph
    import rospy
    from geometry_msgs.msg import PoseStamped, Twist
    from nav_msgs.msg import Odometry
    from std_msgs.msg import String

    deadline = time.monotonic() + 30.0
    while not rosgraph.is_master_online():
        if time.monotonic() > deadline or launch.poll() is not None:
            print("bench_graph: the master did not come up", file=sys.stderr)
            return 1
        time.sleep(0.2)
    rospy.init_node("bench_graph", disable_signals=True)
    lock = threading.Lock()
    cmd_t: List[float] = []
    pose_t: List[float] = []
    odom_t: List[float] = []
    cmd_nonzero = threading.Event()
    status: Dict[str, object] = {}

    def on_cmd(msg: Twist) -> None:
        t = time.monotonic()
        with lock:
            cmd_t.append(t)
        if msg.linear.x != 0.0 or msg.angular.z != 0.0:
            cmd_nonzero.set()

    def on_pose(_msg: PoseStamped) -> None:
        t = time.monotonic()
        with lock:
            pose_t.append(t)

    def on_odom(_msg: Odometry) -> None:
        t = time.monotonic()
        with lock:
            odom_t.append(t)

    def on_status(msg: String) -> None:
        try:
            d = json.loads(msg.data)
        except ValueError:
            return
        with lock:
            status.clear()
            status.update(d)

    rospy.Subscriber("/cmd_vel", Twist, on_cmd, queue_size=1000, tcp_nodelay=True)
    rospy.Subscriber("/link/zb/pose", PoseStamped, on_pose, queue_size=100, tcp_nodelay=True)
    rospy.Subscriber("/executor/status", String, on_status, queue_size=10)
    rospy.Subscriber("/odom", Odometry, on_odom, queue_size=1000, tcp_nodelay=True)
    if not cmd_nonzero.wait(40.0):
        print("bench_graph: the executor is not tracking (no non-zero cmd_vel in 40 s)", file=sys.stderr)
        return 1
    time.sleep(args.warmup)  # benchmark, not a test: a plain warm-up
    master = rosgraph.Master("/bench_graph")
    pids = {}
    for n in NODES:
        try:
            pids[n] = xmlrpc.client.ServerProxy(master.lookupNode(n)).getPid("/bench_graph")[2]
        except Exception:  # a node may be missing (e.g. executor:=false)
            pass
    cpu0 = {n: cpu_seconds(p) for n, p in pids.items()}
    t0 = time.monotonic()
    print(f"bench_graph: measuring {args.duration:g} s ...", flush=True)
    while time.monotonic() - t0 < args.duration:
        if launch.poll() is not None:
            print("bench_graph: the launch ended early", file=sys.stderr)
            return 1
        time.sleep(0.5)
    t1 = time.monotonic()
    cpu1 = {n: cpu_seconds(p) for n, p in pids.items()}
    with lock:
        cmds = np.array([t for t in cmd_t if t0 <= t <= t1])
        poses = np.array([t for t in pose_t if t0 <= t <= t1])
        odoms = np.array([t for t in odom_t if t0 <= t <= t1])
        st = dict(status)
    rate = (len(cmds) - 1) / (cmds[-1] - cmds[0])
    period = 1.0 / TARGET_RATE_HZ
    jit = np.abs(np.diff(cmds) - period) * 1e3
    idx = np.searchsorted(cmds, poses, side="right")
    lat = [(cmds[i] - tp) * 1e3 for tp, i in zip(poses, idx) if i < len(cmds)]
    # Host stalls (every process frozen; see the module docstring): gaps over 20 ms of robot_sim's
    # 100 Hz odometry. Excluding the command periods and poses within [gap start, gap end + 50 ms]
    # shows the graph's own timing next to the raw figures.
    stalls = [(a, b + 0.05) for a, b in zip(odoms, odoms[1:]) if b - a > 0.02] if len(odoms) > 1 else []

    def in_stall(t: float) -> bool:
        return any(a <= t <= b for a, b in stalls)

    jit_clean = [j for j, a, b in zip(jit, cmds, cmds[1:]) if not (in_stall(a) or in_stall(b))]
    lat_clean = [x for x, tp in zip(lat, poses) if not in_stall(tp) and not in_stall(tp + x * 1e-3)]
    cpu = {n: 100.0 * (cpu1[n] - cpu0[n]) / (t1 - t0) for n in pids
           if cpu0.get(n) is not None and cpu1.get(n) is not None}

    def s(key: str, fmt: str = "{:.3f}") -> str:
        v = st.get(key)
        return fmt.format(v) if isinstance(v, (int, float)) else "n/a"

    rows = [
        ("cmd_vel rate [Hz]", f"{rate:.3f}", s("rate_hz_achieved"), "120 ± 0.5 % (119.4 to 120.6)",
         abs(rate - 120.0) <= 0.6),
        ("period jitter p50 [ms]", f"{pct(jit, 50):.3f}", s("period_jitter_ms_p50"), "", None),
        ("period jitter p99 [ms]", f"{pct(jit, 99):.3f}", s("period_jitter_ms_p99"), "< 2",
         pct(jit, 99) < 2.0),
        ("period jitter max [ms]", f"{float(np.max(jit)):.3f}", s("period_jitter_ms_max"), "", None),
        ("pose -> command p50 [ms]", f"{pct(lat, 50):.3f}", s("latency_ms_p50"), "", None),
        ("pose -> command p99 [ms]", f"{pct(lat, 99):.3f}", s("latency_ms_p99"), "< 5", None),
        ("jitter p99, no stall [ms]", f"{pct(jit_clean, 99):.3f}", "", "(outside host stalls)", None),
        ("pose -> cmd p99, no stall", f"{pct(lat_clean, 99):.3f}", "", "(outside host stalls)", None),
    ]
    ex_lat99 = st.get("latency_ms_p99")
    if isinstance(ex_lat99, (int, float)):
        rows[5] = (*rows[5][:4], ex_lat99 < 5.0)
    print(f"\nbench_graph: {args.duration:g} s, trajectory {args.trajectory}, "
          f"{len(cmds)} commands, {len(poses)} poses, {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}")
    print(f"| {'metric':26} | {'bench (receipt)':>15} | {'executor (own)':>14} | {'target':28} | ok |")
    print(f"|{'-' * 28}|{'-' * 17}|{'-' * 16}|{'-' * 30}|----|")
    for name, a, b, target, ok in rows:
        mark = "" if ok is None else ("yes" if ok else "NO")
        print(f"| {name:26} | {a:>15} | {b:>14} | {target:28} | {mark:2} |")
    gaps = np.diff(odoms) * 1e3 if len(odoms) > 1 else np.array([float("nan")])
    late = int(np.sum(np.diff(cmds) > 2.0 * period))
    print(f"cmd_vel periods > 2/120 s: {late}; robot_sim odom (100 Hz, another process) max gap "
          f"{float(np.max(gaps)):.1f} ms, gaps > 20 ms: {int(np.sum(gaps > 20.0))} (machine-wide stalls)")
    late_poses = sum(x > 5.0 for x in lat)
    print(f"poses whose next command came > 5 ms later: {late_poses} of {len(lat)} "
          f"({sum(x > 5.0 for x in lat_clean)} outside host stalls)")
    print("CPU [% of one core]: " + ", ".join(f"{n.lstrip('/')} {c:.1f}" for n, c in cpu.items()))
    result = {"duration_s": args.duration, "trajectory": args.trajectory, "commands": len(cmds),
              "rate_hz": rate, "jitter_ms_p50": pct(jit, 50), "jitter_ms_p99": pct(jit, 99),
              "jitter_ms_max": float(np.max(jit)), "pose_to_cmd_ms_p50": pct(lat, 50),
              "pose_to_cmd_ms_p99": pct(lat, 99), "executor_status": st, "cpu_percent": cpu,
              "cmd_periods_over_2x": late, "stalls": len(stalls), "poses_over_5ms": late_poses,
              "jitter_ms_p99_outside_stalls": pct(jit_clean, 99),
              "pose_to_cmd_ms_p99_outside_stalls": pct(lat_clean, 99), "odom_max_gap_ms": float(np.max(gaps)),
              "load_avg_1min": os.getloadavg()[0]}
    if args.json:
        args.json.write_text(json.dumps(result, indent=2, default=str))
    rospy.signal_shutdown("bench done")
    return 0


if __name__ == "__main__":
    sys.exit(main())
