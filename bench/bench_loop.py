#!/usr/bin/env python3
"""The loop benchmark: the executor core's cost per tick at 120 Hz, one row per controller and estimator.

What the executor node does at each tick, without ROS: the pose of the tick arrives
(``Executor.on_pose``, its gates and the heading source) and the command is computed
(``Executor.command``: the watchdog, the reference lookup, the registry controller's step, the
clamp). The robot is a unicycle integrated with the commands (so the loop is closed and the
MPC's box becomes active where the limits bind), its base point started 5 cm off the reference
of ``circle_tb3``. The ticks are paced on a 120 Hz grid of absolute deadlines, as in the node
(``--back-to-back``: one after the other, the cost with warm caches). Each tick is timed with
``time.perf_counter`` (pose + command, and the command alone); the table gives median, p99 and
max [ms] and the p99's share of the 8.33 ms period, the ticks longer than a period and how many
of those met a freeze of the host: ``host_freeze_probe.py`` runs beside the whole benchmark
(SCHED_FIFO when allowed), and a tick overlapping one of its gaps was stretched by the machine.
The MPC also runs with OSQP at every tick (``always_osqp = 1``, a live robot's worst case);
"install" is the executor's construction with the trajectory (the controller's run is made
there: every MPC step's QP, OSQP's import).

The estimator rows run the robust controller with each registered estimator
(``trajectory_tracking.estimators.registry``, and ``ekf:use_yaw=1``; first the heading source
alone, the row to compare with), its poses stamped ``--delay`` before the tick (a late sample:
an estimator predicts over the commands since) and the centroid's pose beside each
(``on_zc_pose``, which ``two_points`` uses); ``on_pose`` then runs the estimator's update and
``command`` its query to now.

    ./rosenv python bench/bench_loop.py                 # every case, 30 s of circle_tb3 each
    ./rosenv python bench/bench_loop.py --duration 10 --controller mpc --json out.json
    ./rosenv python bench/bench_loop.py --estimator ekf --delay 0.3 --back-to-back
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from trajectory_tracking import model, trajectory  # noqa: E402
from trajectory_tracking.controllers import mpc, registry  # noqa: E402
from trajectory_tracking.estimators import registry as est_registry  # noqa: E402
from trajectory_tracking.executor import Executor, ExecutorParams  # noqa: E402

RATE_HZ = 120.0
"""The executor's command rate [Hz]."""
CASES: List[Tuple[str, str, Dict[str, float]]] = [
    # (the run's class, for the table; controller; parameters over its tuned ones): from poses alone
    ("closed_loop", "robust", {}),
    ("closed_loop", "continuous", {}),
    ("closed_loop", "kanayama", {}),
    ("closed_loop", "pure_pursuit", {}),
    ("closed_loop", "mpc", {}),
    ("closed_loop", "mpc", {"always_osqp": 1}),  # OSQP at every tick: a live robot's worst case
    ("intermittent", "intermittent", {}),  # a pose only at the tick after a request (the link's answer)
    ("open_loop", "open_loop", {}),
]
ESTIMATOR_CONTROLLER = "robust"
"""The controller of the estimator rows."""
ESTIMATORS: Tuple[str, ...] = ("", *est_registry.NAMES, "ekf:use_yaw=1")
"""The estimator rows' ``estimator`` parameters: the heading source alone, then each registered one."""
OFFSET_M = 0.05
"""The base point's start offset from the reference [m]."""
T0 = 1000.0
"""The executor's clock at the first tick [s]."""


def run_case(mode: str, name: str, overrides: Dict[str, float], duration_s: float,
             traj: Any, paced: bool = True, estimator: Optional[str] = None,
             delay_s: float = 0.0) -> Dict[str, Any]:
    """Per-tick times [s] of one executor run: the tick (pose + command) and the command alone.

    Also the trajectory's installation (the executor's construction: the controller's run is
    made there, e.g. every MPC step's QP) and, for the MPC, its OSQP calls. ``estimator``: an
    estimator row (``""``: the heading source alone), the poses ``delay_s`` [s] old at arrival
    and the centroid's pose fed beside each; ``None``: a controller row, each pose of its tick.
    """
    lim = model.BURGER
    h = 1.0 / RATE_HZ
    est = estimator or ""
    src = "two_points" if est == "two_points" else "orientation"  # the one giving zc with each pose
    params = ExecutorParams(controller=name, heading_source=src, l_m=lim.l,
                            v_max_mps=lim.v_max, w_max_radps=lim.w_max, rate_hz=RATE_HZ,
                            zc_pair_wait_s=0.0, estimator=est,
                            delay_s=max(delay_s, ExecutorParams().delay_s))
    ctl = registry.get(name)
    tune0, solve0 = ctl.tune, mpc.BoxQpSolver.solve
    solves = [0]

    def tune(*a: Any) -> Dict[str, float]:
        return {**tune0(*a), **overrides}

    def counted_solve(*a: Any) -> Any:
        solves[0] += 1
        return solve0(*a)

    ctl.tune, mpc.BoxQpSolver.solve = tune, counted_solve  # type: ignore[method-assign]
    try:
        t_install = time.perf_counter()
        ex = Executor(params, traj)
        t_install = time.perf_counter() - t_install
        out = _ticks(ex, duration_s, traj, h, paced, estimator is not None, delay_s)
    finally:
        del ctl.tune  # the instance's override: the class's method again
        mpc.BoxQpSolver.solve = solve0  # type: ignore[method-assign]
    return {**out, "install": t_install, "osqp_calls": solves[0]}


def _ticks(ex: Executor, duration_s: float, traj: Any, h: float, paced: bool, feed_zc: bool,
           delay_s: float) -> Dict[str, Any]:
    """Run the executor tick by tick on a unicycle driven by its commands, the poses ``delay_s`` late."""
    lim = model.BURGER
    zr0 = traj.sample(np.array([traj.t[0]]))[0]
    d = traj.sample(np.array([traj.t[0] + 0.1]))[0] - zr0
    th = math.atan2(float(d[1]), float(d[0]))
    # the base point 5 cm to the side of the reference, the robot's centre l behind it
    bx, by = float(zr0[0]) - OFFSET_M * math.sin(th), float(zr0[1]) + OFFSET_M * math.cos(th)
    x, y = bx - lim.l * math.cos(th), by - lim.l * math.sin(th)
    n = min(int(duration_s * RATE_HZ), int((traj.t[-1] - traj.t[0]) * RATE_HZ) - 1)
    tick = np.empty(n)
    cmd_only = np.empty(n)
    mono = np.empty(n)  # each tick's start on the probe's clock (time.monotonic)
    tracking = 0
    perf = time.perf_counter
    triggered = bool(ex.ctl.measures.triggers)
    pose_due = True
    poses = 0
    lag = round(delay_s * RATE_HZ)  # the ticks between a pose's stamp and its arrival
    past: Any = collections.deque(maxlen=lag + 1)  # (stamp, zb, theta, zc) of the last ticks
    t_grid = time.monotonic()
    for s in range(n):
        now = T0 + s * h
        if paced:  # the node's loop: each tick at its own time on a 120 Hz grid (absolute deadlines)
            delay = t_grid + s * h - time.monotonic()
            if delay > 0:
                time.sleep(delay)
        past.append((now, (x + lim.l * math.cos(th), y + lim.l * math.sin(th)), th, (x, y)))
        mono[s] = time.monotonic()
        t0 = perf()
        if pose_due and len(past) > lag:
            stamp, zb, yaw, zc = past[0]
            if feed_zc:
                ex.on_zc_pose(stamp, now, zc)
            ex.on_pose(stamp, now, zb, yaw)
            poses += 1
        ex.on_beat("odom", now)  # open loop's liveness input
        ex.on_beat("heartbeat", now)  # the link's, for triggers (each mode watches its own)
        t1 = perf()
        c = ex.command(now)
        t2 = perf()
        pose_due = not triggered or bool(c.request)  # triggers: the measurement answers the request
        tick[s], cmd_only[s] = t2 - t0, t2 - t1
        tracking += c.reason == "tracking"
        x += c.v * math.cos(th) * h  # the unicycle, Euler over the tick
        y += c.v * math.sin(th) * h
        th += c.w * h
    return {"tick": tick, "command": cmd_only, "mono": mono, "ticks": n, "tracking": tracking, "poses": poses,
            "rms_error_m": ex.summary()["rms_error_m"], "internal_errors": ex.counters.internal_errors}


def _stats(a: np.ndarray) -> Tuple[float, float, float]:
    return 1e3 * float(np.median(a)), 1e3 * float(np.percentile(a, 99)), 1e3 * float(a.max())


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=30.0,
                    help="ticks of circle_tb3 per row [s] (30)")
    ap.add_argument("--controller", action="append",
                    help="only these controller rows (repeatable); default: every case")
    ap.add_argument("--estimator", action="append",
                    help="only these estimator rows (repeatable; '' the heading source alone); "
                         "default: every case")
    ap.add_argument("--delay", type=float, default=0.1,
                    help="the estimator rows' poses' age at arrival [s] (0.1)")
    ap.add_argument("--json", type=Path, help="write the figures there")
    ap.add_argument("--no-probe", action="store_true", help="without host_freeze_probe.py beside")
    ap.add_argument("--back-to-back", action="store_true",
                    help="the ticks one after the other (the pure cost, warm caches), not paced at 120 Hz")
    args = ap.parse_args(argv)
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    every = args.controller is None and args.estimator is None
    # (mode, controller, overrides, estimator or None for a controller row)
    cases: List[Tuple[str, str, Dict[str, float], Optional[str]]] = [
        (*c, None) for c in CASES if every or c[1] in (args.controller or ())]
    cases += [("closed_loop", ESTIMATOR_CONTROLLER, {}, e) for e in ESTIMATORS
              if every or e in (args.estimator or ())]
    if not cases:
        print(f"bench_loop: no case for {args.controller or args.estimator}; the controllers: "
              f"{[c[1] for c in CASES]}, the estimators: {list(ESTIMATORS)}", file=sys.stderr)
        return 2
    traj = trajectory.load("circle_tb3")
    probe = None
    probe_json = Path(f"/tmp/bench_loop_probe_{os.getpid()}.json")
    if not args.no_probe:
        budget = len(cases) * (args.duration * 1.5 + 5.0)  # the probe outlives the runs; stopped after them
        probe = subprocess.Popen([sys.executable, str(ROOT / "bench/host_freeze_probe.py"),
                                  "--duration", f"{budget:g}", "--json", str(probe_json)])
        time.sleep(1.0)  # its start (an interpreter) before the first tick
    period_ms = 1e3 / RATE_HZ
    runs = []
    t_start = time.monotonic()
    for mode, name, over, est in cases:
        label = name + "".join(f", {k} = {v:g}" for k, v in over.items())
        delay = 0.0
        if est is not None:
            delay = args.delay
            label += f" + {est or 'heading source alone'}, poses {delay:g} s late"
        runs.append((mode, label, run_case(mode, name, over, args.duration, traj, not args.back_to_back,
                                           est, delay)))
    elapsed = time.monotonic() - t_start
    load = os.getloadavg()[0]
    freeze: Dict[str, Any] = {}
    gaps = np.zeros((0, 2))
    if probe is not None:
        probe.terminate()  # SIGTERM: it stops and writes what it saw
        try:
            probe.wait(10)
            data = json.loads(probe_json.read_text())
            probe_json.unlink()
            freeze, gaps = data["summary"], np.asarray(data["gaps"], dtype=float).reshape(-1, 2)
        except (subprocess.TimeoutExpired, OSError, ValueError, KeyError) as exc:
            probe.kill()
            print(f"bench_loop: host_freeze_probe.py gave nothing ({exc})", file=sys.stderr)
    rows = []
    for mode, name, r in runs:
        tk, cm = _stats(r["tick"]), _stats(r["command"])
        # a tick meets a freeze when [start, end] overlaps a probe gap (±1 ms: the probe's sleep)
        start, end = r["mono"], r["mono"] + r["tick"]
        met = np.zeros(len(start), dtype=bool)
        for g0, g1 in gaps:
            met |= (start <= g1 + 1e-3) & (end >= g0 - 1e-3)
        over = r["tick"] > 1.0 / RATE_HZ
        calm = r["tick"][~met] if (~met).any() else r["tick"]
        rows.append({"mode": mode, "controller": name, "ticks": r["ticks"], "tracking": r["tracking"],
                     "poses": r["poses"], "rms_error_mm": 1e3 * r["rms_error_m"],
                     "internal_errors": r["internal_errors"],
                     "install_ms": 1e3 * r["install"], "osqp_calls": r["osqp_calls"],
                     "tick_ms": tk, "command_ms": cm, "p99_share": tk[1] / period_ms,
                     "over_period": int(over.sum()), "over_period_in_freeze": int((over & met).sum()),
                     "met_freeze": int(met.sum()),
                     "tick_p99_no_freeze_ms": 1e3 * float(np.percentile(calm, 99))})
    print(f"bench_loop: {len(cases)} cases x {args.duration:g} s of circle_tb3 at {RATE_HZ:g} Hz "
          f"({'back to back' if args.back_to_back else 'paced'}), {elapsed:.1f} s, load average {load:.1f}")
    print("| controller (mode) | ticks (tracking, poses) | tick p50 / p99 / max [ms] | command alone "
          "p50 / p99 / max [ms] | tick p99 / 8.33 ms | ticks over 8.33 ms (meeting a freeze) "
          "| tick p99 meeting no freeze [ms] | OSQP calls | install [ms] | RMS e [mm] |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        tk, cm = r["tick_ms"], r["command_ms"]
        print(f"| {r['controller']} ({r['mode']}) | {r['ticks']} ({r['tracking']}, {r['poses']}) | "
              f"{tk[0]:.3f} / {tk[1]:.3f} / {tk[2]:.1f} | {cm[0]:.3f} / {cm[1]:.3f} / {cm[2]:.1f} | "
              f"{100 * r['p99_share']:.1f} % | {r['over_period']} ({r['over_period_in_freeze']}) | "
              f"{r['tick_p99_no_freeze_ms']:.3f} | {r['osqp_calls'] if 'mpc' in r['controller'] else '—'} | "
              f"{r['install_ms']:.0f} | {r['rms_error_mm']:.2f} |")
    for r in rows:
        if r["internal_errors"]:
            print(f"bench_loop: {r['controller']}: {r['internal_errors']} internal errors", file=sys.stderr)
    if freeze:
        f_ms = period_ms + 1e3 * freeze.get("sleep_s", 1e-3)  # a gap over a period plus the probe's sleep
        lengths = gaps[:, 1] - gaps[:, 0] if len(gaps) else np.zeros(0)
        print(f"host freezes beside it (host_freeze_probe.py, "
              f"{'SCHED_FIFO' if freeze.get('sched_fifo') else 'normal priority'}, "
              f"{freeze['duration_s']:.1f} s): "
              f"{freeze['gaps']} gaps over 2 ms, {freeze['gaps_over_10ms']} over 10 ms, "
              f"{freeze['gaps_over_20ms']} over 20 ms, max {freeze['max_ms']:.1f} ms, "
              f"frozen {freeze['frozen_s']:.2f} s; "
              f"the floor: {int(np.sum(lengths > f_ms / 1e3))} freezes over {f_ms:.1f} ms, "
              "each a period missed "
              f"whatever a tick costs")
    if args.json:
        args.json.write_text(json.dumps({"rows": rows, "freeze": freeze, "load": load}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
