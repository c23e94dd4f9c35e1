#!/usr/bin/env python3
"""Benchmark of the whole simulated ROS graph (not a test): cmd_vel rate, jitter, latency, CPU.

Starts ``test/launch/sim_graph.launch`` with ``roslaunch -p PORT`` (its own master on a free
port), waits until the executor tracks, then measures for ``--duration`` seconds (60):

- from this process' receipt times: the achieved ``cmd_vel`` rate, the period jitter
  ``|Δt − 1/120 s|`` p50/p99/max, and the delay from a delivered pose (``link/zb/pose``)
  to the next ``cmd_vel`` (an upper bound of "pose arrival to first command using it", as seen
  by a third process: it includes both messages' transport);
- from the executor's own statistics (``executor/status_json`` JSON: ``rate_hz_achieved``,
  ``period_jitter_ms_p50/p99/max``, ``latency_ms_p50/p99``: pose arrival in the executor to
  the first command computed with it), the last values of the window;
- the CPU use of each node (``/proc/PID/stat``, percent of one core);
- host freezes: this 2-core VM at times freezes every process for 2 to 150 ms.
  ``bench/host_freeze_probe.py`` runs beside the graph at SCHED_FIFO (when allowed) and records
  every gap over 2 ms of its 1 ms sleep; a period or a pose-to-command interval that overlaps
  such a gap was stretched by the host, not by the graph. The table gives the p99 of the
  intervals that overlap none next to the raw ones, and the *floor*: a freeze longer than
  ``1/120 s + 2 ms`` stretches the period that spans it past 2 ms of jitter, so when more than
  1 % of the periods span one, no scheduler on this host can have a jitter p99 under 2 ms.

Targets: rate 120 Hz within 0.5 %, jitter p99 < 2 ms, latency p99 < 5 ms.

    ./rosenv python bench/bench_graph.py                    # 60 s, figure_eight_tb3
    ./rosenv python bench/bench_graph.py --duration 20 --launch-arg controller:=intermittent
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
    from std_msgs.msg import Header, String

    deadline = time.monotonic() + 30.0
    while not rosgraph.is_master_online():
        if time.monotonic() > deadline or launch.poll() is not None:
            print("bench_graph: the master did not come up", file=sys.stderr)
            return 1
        time.sleep(0.2)
    rospy.init_node("bench_graph", disable_signals=True)
    lock = threading.Lock()
    cmd_t: List[float] = []
    tick_t: List[float] = []  # the executor's own tick times (executor/tick stamps, monotonic)
    wall_minus_mono = time.time() - time.monotonic()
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

    def on_tick(msg: Header) -> None:
        with lock:
            tick_t.append(msg.stamp.to_sec() - wall_minus_mono)

    rospy.Subscriber("/cmd_vel", Twist, on_cmd, queue_size=1000, tcp_nodelay=True)
    rospy.Subscriber("/executor/tick", Header, on_tick, queue_size=1000, tcp_nodelay=True)
    rospy.Subscriber("/link/zb/pose", PoseStamped, on_pose, queue_size=100, tcp_nodelay=True)
    rospy.Subscriber("/executor/status_json", String, on_status, queue_size=10)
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
    probe_json = Path(f"/tmp/bench_graph_probe_{os.getpid()}.json")
    probe = subprocess.Popen([sys.executable, str(ROOT / "bench/host_freeze_probe.py"),
                              "--duration", f"{args.duration + 1.0:g}", "--json", str(probe_json)])
    t0 = time.monotonic()
    print(f"bench_graph: measuring {args.duration:g} s (and host_freeze_probe.py beside) ...", flush=True)
    while time.monotonic() - t0 < args.duration:
        if launch.poll() is not None:
            print("bench_graph: the launch ended early", file=sys.stderr)
            return 1
        time.sleep(0.5)
    t1 = time.monotonic()
    cpu1 = {n: cpu_seconds(p) for n, p in pids.items()}
    try:
        probe.wait(30)
        probe_data = json.loads(probe_json.read_text())
        probe_json.unlink()
    except (subprocess.TimeoutExpired, OSError, ValueError) as exc:
        print(f"bench_graph: host_freeze_probe.py gave nothing ({exc}); no freeze analysis", file=sys.stderr)
        probe.kill()
        probe_data = {"summary": {}, "gaps": []}
    with lock:
        cmds = np.array([t for t in cmd_t if t0 <= t <= t1])
        ticks = np.array(sorted(t for t in tick_t if t0 <= t <= t1))
        poses = np.array([t for t in pose_t if t0 <= t <= t1])
        odoms = np.array([t for t in odom_t if t0 <= t <= t1])
        st = dict(status)
    rate = (len(cmds) - 1) / (cmds[-1] - cmds[0])
    period = 1.0 / TARGET_RATE_HZ
    jit = np.abs(np.diff(cmds) - period) * 1e3
    idx = np.searchsorted(cmds, poses, side="right")
    lat = [(cmds[i] - tp) * 1e3 for tp, i in zip(poses, idx) if i < len(cmds)]
    # Host freezes (every process frozen; see the module docstring): the probe's gaps, widened
    # by 1 ms on each side for the wake-up of the processes that were frozen with it
    freezes = sorted((a - 1e-3, b + 1e-3) for a, b in probe_data["gaps"] if b > t0 and a < t1)
    f_start = np.array([f[0] for f in freezes])
    f_end = np.array([f[1] for f in freezes])

    def overlaps(a: float, b: float) -> bool:
        """True when the interval [a, b] meets a freeze."""
        i = int(np.searchsorted(f_end, a))
        return i < len(freezes) and f_start[i] <= b

    jit_clean = [j for j, a, b in zip(jit, cmds, cmds[1:]) if not overlaps(a, b)]
    tick_jit = np.abs(np.diff(ticks) - period) * 1e3 if len(ticks) > 1 else np.array([])
    tick_jit_clean = [j for j, a, b in zip(tick_jit, ticks, ticks[1:]) if not overlaps(a, b)]
    lat_clean = [x for x, tp in zip(lat, poses) if not overlaps(tp, tp + x * 1e-3)]
    # a gap of the probe is the freeze plus up to one of its sleeps: count a freeze as surely
    # longer than a period + 2 ms only when the gap minus that sleep is
    sleep_s = float(probe_data["summary"].get("sleep_s", 1e-3))
    long_freezes = [(a, b) for a, b in probe_data["gaps"]
                    if b - a - sleep_s > period + 2e-3 and b > t0 and a < t1]
    floor_periods = len(long_freezes)
    floor_share = floor_periods / max(1, len(jit))
    # a shorter freeze F delays a tick due in it: by more than 2 ms when the tick falls in its
    # first F - 2 ms, which for ticks at fixed times happens with probability min(1, (F - 2 ms)/T)
    expected_floor = sum(min(1.0, max(0.0, b - a - sleep_s - 2e-3) / period)
                         for a, b in probe_data["gaps"] if b > t0 and a < t1)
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
        ("jitter p99, no freeze [ms]", f"{pct(jit_clean, 99):.3f}", f"{pct(tick_jit_clean, 99):.3f}",
         "< 2 (periods meeting no freeze)", pct(tick_jit_clean, 99) < 2.0),
        ("pose -> cmd p99, no freeze", f"{pct(lat_clean, 99):.3f}", "", "< 5 (poses meeting no freeze)",
         pct(lat_clean, 99) < 5.0),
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
    ps = probe_data["summary"]
    prio = "SCHED_FIFO" if ps.get("sched_fifo") else "normal priority"
    print(f"host freezes (host_freeze_probe.py, {prio}): "
          f"{ps.get('gaps', 'n/a')} over 2 ms, {ps.get('gaps_over_10ms', 'n/a')} over 10 ms, "
          f"{ps.get('gaps_over_20ms', 'n/a')} over 20 ms, max {ps.get('max_ms', float('nan')):.1f} ms, "
          f"{ps.get('frozen_s', float('nan')):.2f} s frozen in all; robot_sim's 100 Hz odometry max gap "
          f"{float(np.max(gaps)):.1f} ms")
    verdict = ("so a jitter p99 under 2 ms is impossible on this host in this run" if floor_share > 0.01
               else "under 1 %: the host allows a jitter p99 under 2 ms")
    print(f"floor: {floor_periods} freezes longer than 1/120 s + 2 ms = {100 * floor_share:.2f} % of the "
          f"{len(jit)} periods, {verdict}; counting the shorter freezes that delay a tick due in them "
          f"by over 2 ms, expected {expected_floor:.0f} periods "
          f"= {100 * expected_floor / max(1, len(jit)):.2f} %")
    print(f"periods meeting no freeze: {len(jit_clean)} of {len(jit)}; poses meeting no freeze: "
          f"{len(lat_clean)} of {len(lat)}, of which > 5 ms: {sum(x > 5.0 for x in lat_clean)}")
    late_poses = sum(x > 5.0 for x in lat)
    print(f"poses whose next command came > 5 ms later: {late_poses} of {len(lat)}")
    loop = {k: st.get(k) for k in ("pull_ins", "loop_resyncs", "loop_dropped_ticks")}
    print("executor loop: " + ", ".join(f"{k} {v}" for k, v in loop.items()))
    print("CPU [% of one core]: " + ", ".join(f"{n.lstrip('/')} {c:.1f}" for n, c in cpu.items()))
    result = {"duration_s": args.duration, "trajectory": args.trajectory, "commands": len(cmds),
              "rate_hz": rate, "jitter_ms_p50": pct(jit, 50), "jitter_ms_p99": pct(jit, 99),
              "jitter_ms_max": float(np.max(jit)), "pose_to_cmd_ms_p50": pct(lat, 50),
              "pose_to_cmd_ms_p99": pct(lat, 99), "executor_status": st, "cpu_percent": cpu,
              "poses_over_5ms": late_poses, "host_freezes": ps, "floor_periods": floor_periods,
              "floor_share": floor_share, "expected_floor_periods": expected_floor,
              "jitter_ms_p99_no_freeze": pct(jit_clean, 99),
              "executor_jitter_ms_p99_no_freeze": pct(tick_jit_clean, 99),
              "pose_to_cmd_ms_p99_no_freeze": pct(lat_clean, 99), "odom_max_gap_ms": float(np.max(gaps)),
              "load_avg_1min": os.getloadavg()[0]}
    if args.json:
        args.json.write_text(json.dumps(result, indent=2, default=str))
    rospy.signal_shutdown("bench done")
    return 0


if __name__ == "__main__":
    sys.exit(main())
