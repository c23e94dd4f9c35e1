#!/usr/bin/env python3
"""The estimators' cost per executor tick at 120 Hz: one row per estimator (beside ``bench_loop.py``).

What the executor does at each tick, without ROS, with ``estimator`` set: the pose of the tick
arrives (``Executor.on_pose``: the gates, the heading source, then the estimator's update) and
the command is computed (``Executor.command``: the estimator's query to now, the robust law
(3.2), the clamp). The robot is a unicycle driven by the commands, its base point 5 cm off the
reference of ``circle_tb3``; the poses are stamped ``--delay`` before the tick (a late sample:
the EKF predicts over the commands since). Ticks back to back, timed with ``time.perf_counter``:
median, p99 and max [ms] and the p99's share of the 8.33 ms period.

    ./rosenv python bench/bench_estimators.py                 # 30 s of circle_tb3 per estimator
    ./rosenv python bench/bench_estimators.py --duration 10 --delay 0.3 --json out.json
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any, Dict, List, Optional

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from trajectory_tracking import model, trajectory  # noqa: E402
from trajectory_tracking.estimators import registry as est_registry  # noqa: E402
from trajectory_tracking.executor import Executor, ExecutorParams  # noqa: E402

RATE_HZ = 120.0
"""The executor's command rate [Hz]."""
OFFSET_M = 0.05
"""The base point's start offset from the reference [m]."""
T0 = 1000.0
"""The executor's clock at the first tick [s]."""


def run_case(estimator: str, duration_s: float, delay_s: float, traj: Any) -> Dict[str, Any]:
    """Per-tick times [s] (pose + command) of one executor run with ``estimator``."""
    lim = model.BURGER
    h = 1.0 / RATE_HZ
    src = "two_points" if estimator == "two_points" else "orientation"  # the one giving zc with each pose
    params = ExecutorParams(heading_source=src, estimator=estimator, l_m=lim.l, v_max_mps=lim.v_max,
                            w_max_radps=lim.w_max, rate_hz=RATE_HZ, zc_pair_wait_s=0.0,
                            delay_s=max(delay_s, ExecutorParams().delay_s))
    ex = Executor(params, traj)
    zr0 = traj.sample(np.array([traj.t[0]]))[0]
    d = traj.sample(np.array([traj.t[0] + 0.1]))[0] - zr0
    th = math.atan2(float(d[1]), float(d[0]))
    bx, by = float(zr0[0]) - OFFSET_M * math.sin(th), float(zr0[1]) + OFFSET_M * math.cos(th)
    x, y = bx - lim.l * math.cos(th), by - lim.l * math.sin(th)
    n = min(int(duration_s * RATE_HZ), int((traj.t[-1] - traj.t[0]) * RATE_HZ) - 1)
    lag = round(delay_s * RATE_HZ)
    past: List[Any] = []
    tick = np.empty(n)
    perf = time.perf_counter
    for s in range(n):
        now = T0 + s * h
        past.append((now, (x + lim.l * math.cos(th), y + lim.l * math.sin(th)), th, (x, y)))
        t0 = perf()
        if len(past) > lag:
            stamp, zb, yaw, zc = past[-1 - lag]
            ex.on_zc_pose(stamp, now, zc)
            ex.on_pose(stamp, now, zb, yaw)
        c = ex.command(now)
        tick[s] = perf() - t0
        x += c.v * math.cos(th) * h
        y += c.v * math.sin(th) * h
        th += c.w * h
    s_ = ex.summary()
    return {"tick": tick, "ticks": n, "rms_error_m": s_["rms_error_m"],
            "internal_errors": ex.counters.internal_errors}


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=30.0,
                    help="ticks of circle_tb3 per estimator [s] (30)")
    ap.add_argument("--delay", type=float, default=0.1, help="the poses' age at arrival [s] (0.1)")
    ap.add_argument("--json", type=Path, help="write the figures there")
    args = ap.parse_args(argv)
    traj = trajectory.load("circle_tb3")
    period_ms = 1e3 / RATE_HZ
    rows = []
    print(f"bench_estimators: {args.duration:g} s of circle_tb3 at {RATE_HZ:g} Hz, poses {args.delay:g} s"
          f" old, load {os.getloadavg()[0]:.1f}")
    print(f"{'estimator':18s} {'median ms':>10s} {'p99 ms':>8s} {'max ms':>8s} {'p99/period':>11s}"
          f" {'RMS e mm':>9s}")
    for name in ("", *est_registry.NAMES, "ekf:use_yaw=1"):
        r = run_case(name, args.duration, args.delay, traj)
        t = 1e3 * r["tick"]
        med, p99, mx = float(np.median(t)), float(np.percentile(t, 99)), float(t.max())
        label = name or "(heading source)"
        print(f"{label:18s} {med:10.3f} {p99:8.3f} {mx:8.3f} {100 * p99 / period_ms:10.1f}%"
              f" {1e3 * r['rms_error_m']:9.2f}")
        rows.append({"estimator": label, "median_ms": med, "p99_ms": p99, "max_ms": mx, "ticks": r["ticks"],
                     "rms_error_m": r["rms_error_m"], "internal_errors": r["internal_errors"]})
    if args.json:
        args.json.write_text(json.dumps({"delay_s": args.delay, "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
