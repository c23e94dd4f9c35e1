#!/usr/bin/env python3
"""Benchmark of the vectorized Monte Carlo simulator on Experiment 4 (lane change, robust controller).

Prints a table: the 4 levels x 20 trials of the thesis (target < 20 ms) and 10,000 trials per
level (target < 5 s), each vectorized over the trials, beside a loop running the same simulator
one trial at a time (for 10,000 trials per level the loop is timed on a subsample and
extrapolated linearly; the table says so), and the ratio.

A second table: the cost per trial-step of the robot models (``simulate(robot_model=...)``), the
kinematic unicycle against robot_sim's calibrated Burger (its sub-steps at robot_sim's integration
period), on the first 10 s of circle_tb3 with the robust controller.

Usage: ``python bench/bench_montecarlo.py [--quick]`` (``--quick``: fewer repeats, 1,000 trials).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from typing import Callable, List, Tuple

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "src"))

from trajectory_tracking import control, model, trajectory
from trajectory_tracking.burger_model import BurgerModelParams
from trajectory_tracking.experiments import exp34
from trajectory_tracking.noise import NoiseModel
from trajectory_tracking.sim_burger import SUBSTEP_S
from trajectory_tracking.simulation import simulate

TARGET_SMALL_S = 0.020
"""Target for 4 levels x 20 trials [s]."""

TARGET_LARGE_S = 5.0
"""Target for 4 levels x 10,000 trials [s]."""

LOOP_SUBSAMPLE = 100
"""Trials per level timed one at a time for the large case (then extrapolated)."""


def best_of(fn: Callable[[], object], repeats: int) -> float:
    """Smallest wall time of ``repeats`` calls [s]."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    traj = trajectory.load("lane_change")
    noises = exp34.exp4_noise_levels()
    delays = list(exp34.EXP4_DELAY_STEPS)
    kw = {"l": exp34.EXP4_L_M, "k": exp34.EXP4_K, "m": exp34.EXP4_M}
    n_large = 1000 if args.quick else 10000
    repeats = 5 if args.quick else 20

    def vec_levels(trials: int) -> None:  # all levels in one call
        simulate(traj, "robust", noise=noises, delay_steps=delays, trials=trials, seed=1, **kw)

    def vec_per_level(trials: int) -> None:  # one call per level (bounded memory)
        for nz, d in zip(noises, delays):
            simulate(traj, "robust", noise=nz, delay_steps=d, trials=trials, seed=1, **kw)

    def loop(trials: int) -> None:  # the same simulator, one trial at a time
        for nz, d in zip(noises, delays):
            for i in range(trials):
                simulate(traj, "robust", noise=nz, delay_steps=d, trials=1, seed=i, **kw)

    vec_levels(20)  # warm-up
    rows: List[Tuple[str, str, float, float, str, float]] = []
    t_vec = best_of(lambda: vec_levels(20), repeats)
    t_loop = best_of(lambda: loop(20), max(3, repeats // 5))
    rows.append(("4 levels x 20 trials", "1 call, 80 rows", t_vec, t_loop, "measured", TARGET_SMALL_S))
    t_vec = best_of(lambda: vec_per_level(n_large), 1 if not args.quick else 2)
    t_sub = best_of(lambda: loop(LOOP_SUBSAMPLE), 1)
    t_loop = t_sub * n_large / LOOP_SUBSAMPLE
    rows.append((f"4 levels x {n_large:,} trials", f"4 calls, {n_large:,} rows", t_vec, t_loop,
                 f"extrapolated from {LOOP_SUBSAMPLE}/level", TARGET_LARGE_S))
    steps = len(traj)
    print(f"Experiment 4 Monte Carlo, robust controller (3.2)/(3.6), lane change {steps} samples, h = "
          f"{traj.t[1] - traj.t[0]:g} s, {os.cpu_count()} CPU(s), numpy {__import__('numpy').__version__}")
    head = ("case", "vectorized", "time", "target", "one trial at a time", "loop time", "ratio")
    print("| " + " | ".join(head) + " |")
    print("|" + "|".join("---" for _ in head) + "|")
    ok = True
    for name, how, tv, tl, loop_note, target in rows:
        ok = ok and tv < target
        verdict = "ok" if tv < target else "MISSED"
        print(f"| {name} | {how} | {tv * 1e3:.1f} ms | < {target * 1e3:g} ms {verdict} "
              f"| {loop_note} | {tl * 1e3:.0f} ms | {tl / tv:.0f}x |")
    models_table(args.quick)
    return 0 if ok else 1


def models_table(quick: bool) -> None:
    """Print the cost per trial-step of the kinematic and the Burger robot models."""
    full = trajectory.load("circle_tb3")
    n = round(10.0 / (full.t[1] - full.t[0])) + 1
    traj = trajectory.Trajectory(t=full.t[:n], xy=full.xy[:n])
    k, m = control.tune_gains(model.BURGER, full.speed_max)
    bm = BurgerModelParams()
    kw = {"l": model.BURGER.l, "k": k, "m": m, "noise": NoiseModel(a=bm.noise_v_mps, b=bm.noise_w_radps),
          "seed": 1, "limits": (model.BURGER.v_max, model.BURGER.w_max), "clamp": True}
    h = float(traj.t[1] - traj.t[0])
    print(f"\nRobot models, robust controller on circle_tb3's first {traj.duration:g} s ({n} steps, "
          f"h = {h:g} s), the Burger's sub-steps <= {SUBSTEP_S * 1e3:g} ms")
    head = ("trials", "kinematic", "per trial-step", "burger", "per trial-step", "ratio")
    print("| " + " | ".join(head) + " |")
    print("|" + "|".join("---" for _ in head) + "|")
    for trials in ((10, 200) if quick else (10, 1000)):
        t = {}
        for rm in ("kinematic", "burger"):
            def run(rm: str = rm, trials: int = trials) -> object:
                return simulate(traj, "robust", trials=trials, robot_model=rm, **kw)

            t[rm] = best_of(run, 2 if quick else 3)
        per = {rm: t[rm] / (trials * n) * 1e6 for rm in t}
        ratio = t["burger"] / t["kinematic"]
        print(f"| {trials:,} | {t['kinematic'] * 1e3:.0f} ms | {per['kinematic']:.2f} µs "
              f"| {t['burger'] * 1e3:.0f} ms | {per['burger']:.2f} µs | {ratio:.1f}x |")


if __name__ == "__main__":
    sys.exit(main())
