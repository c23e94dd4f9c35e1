#!/usr/bin/env python3
"""Solve time of the MPC baseline for one robot at the executor's 120 Hz (``controllers/mpc.py``).

Runs circle_tb3 resampled at 1/120 s, one trial, from a 5 cm start offset with the Burger's limits
and actuation noise, the MPC tuned to those limits; times every step of the controller (the
whole step: linearised horizon lookup, unconstrained minimiser, OSQP where the box is active)
and every OSQP call, in two settings: OSQP at every step (``always_osqp = 1``, what a live robot
would pay at worst) and the default (OSQP only where the unconstrained minimiser leaves the
box). Also the run's start (every step's QP built up front). Prints a table; the period is
8.33 ms.

Usage: ``python bench/bench_mpc.py [--quick]`` (``--quick``: 20 s of the trajectory).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from typing import Any, Dict, List

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "src"))

from trajectory_tracking import model, trajectory
from trajectory_tracking.controllers import mpc
from trajectory_tracking.noise import NoiseModel
from trajectory_tracking.sim_reference import make_reference
from trajectory_tracking.simulation import simulate

RATE_HZ = 120.0
"""The executor's command rate [Hz]."""


def measure(always: int, duration_s: float) -> Dict[str, Any]:
    """Per-step and per-OSQP-call times [s] of one MPC run."""
    traj = trajectory.load("circle_tb3").resample(1.0 / RATE_HZ)
    ref = make_reference(traj)
    n = min(len(ref.t), int(duration_s * RATE_HZ) + 1)
    from trajectory_tracking.sim_reference import Reference

    ref = Reference(t=ref.t[:n], zr=ref.zr[:n], zr_dot=ref.zr_dot[:n], v_r=ref.v_r[:n], h=ref.h)
    b = model.BURGER
    ctl = mpc.Mpc()
    tuned = ctl.tune(b, float(ref.v_r.max()), float(ref.v_r.mean()))
    steps: List[float] = []
    solves: List[float] = []
    starts: List[float] = []
    step0, solve0, start0 = mpc._Run.step, mpc.BoxQpSolver.solve, mpc.Mpc.start

    def timed_step(self: Any, r: Any, e: Any) -> Any:
        t0 = time.perf_counter()
        out = step0(self, r, e)
        steps.append(time.perf_counter() - t0)
        return out

    def timed_solve(*a: Any) -> Any:
        t0 = time.perf_counter()
        out = solve0(*a)
        solves.append(time.perf_counter() - t0)
        return out

    def timed_start(self: Any, setup: Any) -> Any:
        t0 = time.perf_counter()
        out = start0(self, setup)
        starts.append(time.perf_counter() - t0)
        return out

    mpc._Run.step, mpc.BoxQpSolver.solve, mpc.Mpc.start = timed_step, timed_solve, timed_start  # type: ignore
    try:
        simulate(ref, "mpc", l=b.l, trials=1, seed=1, limits=(b.v_max, b.w_max), clamp=True,
                 start_offsets=np.array([[0.0, 0.05]]), noise=NoiseModel(a=0.01, b=0.05),
                 controller_params={**tuned, "always_osqp": always})
    finally:
        mpc._Run.step, mpc.BoxQpSolver.solve, mpc.Mpc.start = step0, solve0, start0  # type: ignore
    return {"steps": np.array(steps), "solves": np.array(solves), "start": starts[0], "n": n}


def _ms(a: np.ndarray) -> str:
    if len(a) == 0:
        return "—"
    return f"{1e3 * np.median(a):.3f} / {1e3 * np.percentile(a, 99):.3f} / {1e3 * a.max():.3f}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    dur = 20.0 if args.quick else 1e9
    print("| setting | steps | step p50 / p99 / max [ms] | OSQP calls | OSQP p50 / p99 / max [ms] |"
          " start [ms] | period [ms] |")
    print("|---|---|---|---|---|---|---|")
    for always in (1, 0):
        r = measure(always, dur)
        name = "OSQP every step" if always else "OSQP where the box is active (default)"
        print(f"| {name} | {r['n']} | {_ms(r['steps'])} | {len(r['solves'])} | {_ms(r['solves'])} |"
              f" {1e3 * r['start']:.0f} | {1e3 / RATE_HZ:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
