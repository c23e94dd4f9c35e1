#!/usr/bin/env python3
"""Benchmark of the streaming Monte Carlo and the sweep on Dask (montecarlo.py, sweep.py).

Prints Markdown tables:

1. ``million``: Experiment 4 level 4 (lane change, (3.2)/(3.6), δ = 12 steps, n = 1.5, the
   thesis' random e(0)), ``--trials`` trials (default 10^6) streamed in chunks, in one process and
   on a 2-worker LocalCluster: wall time, per-trial cost, and the peak RSS of the process tree
   (this process plus the workers, sampled every 0.1 s); targets 20 s on 2 cores, 1 GB. Beside
   it the per-trial cost of the thesis' MATLAB code under Octave as the thesis' figure
   (22.9 ms a trial at Experiment 4's 80 trials), not measured here.
2. ``sweep``: ``--points`` points (default 200: k x noise x delay) x ``--sweep-trials`` trials
   (default 2,000) on a LocalCluster of 1 worker and of 2 workers: time and speed-up (goal 1.7x).

Usage: ``python bench/bench_streaming.py [million|sweep|all] [--trials N] [--points P] [--quick]``.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any, Callable, Dict, List, Tuple

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "src"))

from trajectory_tracking import montecarlo, sweep, trajectory
from trajectory_tracking.experiments import exp34
from trajectory_tracking.experiments.common import INTEGRATOR

TARGET_MILLION_S = 20.0
"""Target wall time of 10^6 trials on 2 cores [s]."""

TARGET_RSS_MB = 1000.0
"""Target peak RSS [MB]."""

TARGET_SPEEDUP = 1.7
"""Goal of the 2-worker over the 1-worker sweep [-]."""

THESIS_OCTAVE_MS_PER_TRIAL = 22.9
"""The thesis' MATLAB code under Octave, a trial at Experiment 4's 80 trials [ms] (its figure)."""


class PeakRss:
    """Largest RSS of this process plus its children, sampled in a thread [MB], and their CPU time [s].

    The CPU time (user + system, each process's last sample, less its value at the start) does not
    depend on what else loads the machine: ``cpu_s / 2`` is the wall time on two free cores.
    """

    def __init__(self, period_s: float = 0.1) -> None:
        import psutil

        self.proc = psutil.Process()
        self.period_s = period_s
        self.peak_mb = 0.0
        self.cpu_s = 0.0
        self._cpu0: Dict[int, float] = {}
        self._cpu: Dict[int, float] = {}
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)

    def _sample(self) -> float:
        total = 0
        for p in [self.proc, *self.proc.children(recursive=True)]:
            try:
                total += p.memory_info().rss
                ct = p.cpu_times()
                self._cpu[p.pid] = ct.user + ct.system
                self._cpu0.setdefault(p.pid, self._cpu[p.pid] if p is self.proc else 0.0)
            except Exception:  # a child that just ended
                pass
        return total / 1e6

    def _run(self) -> None:
        while not self._stop.is_set():
            self.peak_mb = max(self.peak_mb, self._sample())
            self._stop.wait(self.period_s)

    def __enter__(self) -> PeakRss:
        self.peak_mb = self._sample()
        self._t.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._t.join()
        self._sample()
        self.cpu_s = sum(self._cpu[p] - self._cpu0.get(p, 0.0) for p in self._cpu)


def level4_kwargs() -> Dict[str, Any]:
    """Experiment 4 level 4's condition for :func:`montecarlo.run`."""
    return dict(e0_m=exp34.EXP4_E0_FACTOR * exp34.EXP4_E0_FRACTION * exp34.EXP4_N[3], l=exp34.EXP4_L_M,
                k=exp34.EXP4_K, m=exp34.EXP4_M, dt=exp34.EXP4_H_S, noise=exp34.exp4_noise_levels()[3],
                delay_steps=exp34.EXP4_DELAY_STEPS[3], integrator=INTEGRATOR)


def timed(fn: Callable[[], Any]) -> Tuple[float, float, float, Any]:
    """(wall time [s], peak RSS of the process tree [MB], its CPU time [s], result)."""
    with PeakRss() as rss:
        t0 = time.perf_counter()
        out = fn()
        dt = time.perf_counter() - t0
    return dt, rss.peak_mb, rss.cpu_s, out


def bench_million(trials: int) -> None:
    """Table 1."""
    traj = trajectory.load("lane_change")
    kw = level4_kwargs()
    rows: List[Tuple[str, float, float, float, Any]] = []
    dt, mb, cpu, st1 = timed(lambda: montecarlo.run(traj, "robust", trials=trials, seed=1, progress=False,
                                                    **kw))
    rows.append(("1 process", dt, mb, cpu, st1))
    client = sweep.make_client(None, 2)
    try:
        t_up = time.perf_counter()
        client.submit(montecarlo.run_chunk, traj, "robust", 0, 10, 1, kw["e0_m"],
                      {k: v for k, v in kw.items() if k != "e0_m"}).result()  # workers' imports
        warm = time.perf_counter() - t_up
        dt, mb, cpu, st2 = timed(lambda: montecarlo.run(traj, "robust", trials=trials, seed=1, progress=False,
                                                        client=client, **kw))
        rows.append((f"LocalCluster, 2 workers (+{warm:.1f} s start-up)", dt, mb, cpu, st2))
    finally:
        cluster = client.cluster
        client.close()
        cluster.close()
    same = bool((st1.e_hist == st2.e_hist).all())
    chunk = montecarlo.default_chunk(103)
    print(f"\nExperiment 4 level 4 streamed: {trials:,} trials, chunk {chunk:,} trials,"
          f" {os.cpu_count()} cores; the two runs' histograms identical: {same}\n")
    print(f"load average (1 min) after the runs: {os.getloadavg()[0]:.1f}\n")
    print("| run | wall [s] | CPU, process tree [s] | CPU a trial [µs] | on 2 free cores (CPU / 2) [s] |"
          " peak RSS, process tree [MB] | target |")
    print("|---|---|---|---|---|---|---|")
    for name, dt, mb, cpu, _ in rows:
        print(f"| {name} | {dt:.1f} | {cpu:.1f} | {1e6 * cpu / trials:.1f} | {cpu / 2:.1f} | {mb:.0f} |"
              f" {TARGET_MILLION_S:g} s, {TARGET_RSS_MB:g} MB |")
    best = min(r[3] for r in rows)
    octave_us = 1e3 * THESIS_OCTAVE_MS_PER_TRIAL
    print(f"| thesis' MATLAB code under Octave (the thesis' figure) | — | — | {octave_us:.0f} |"
          f" — | — | ratio {1e3 * THESIS_OCTAVE_MS_PER_TRIAL / (1e6 * best / trials):.0f}x |")
    q = st1.quantile(0.999).max()
    print(f"\nlevel 4: largest ‖e‖ {st1.summary_max['max']:.3f} m, largest 0.999 quantile over t {q:.3f} m")


def sweep_points(n: int) -> List[Dict[str, Any]]:
    """``n`` points of a k x noise x delay grid (the first ``n`` of 10 x 5 x 4 = 200)."""
    pts = sweep.grid({"k": [0.5 + 0.25 * i for i in range(10)], "noise": [0.3, 0.6, 0.9, 1.2, 1.5],
                      "delay": [0, 4, 8, 12]})
    return pts[:n]


def bench_sweep(points: int, trials: int) -> None:
    """Table 2."""
    pts = sweep_points(points)
    rows = []
    for workers in (1, 2):
        client = sweep.make_client(None, workers)
        try:
            client.submit(sweep.run_point, pts[0], 10, 0).result()  # workers' imports
            with tempfile.TemporaryDirectory() as tmp:
                table = Path(tmp) / "s.csv"
                dt, mb, cpu, out = timed(lambda c=client, tb=table: sweep.run_sweep(  # type: ignore[misc]
                    pts, trials, 1, tb, client=c, say=lambda s: None, progress=False))
        finally:
            cluster = client.cluster
            client.close()
            cluster.close()
        rows.append((workers, dt, mb, cpu, out))
    print(f"\nSweep: {len(pts)} points (k x noise x delay over Experiment 4 level 4) x {trials:,} trials,"
          f" {os.cpu_count()} cores\n")
    print(f"load average (1 min) after the runs: {os.getloadavg()[0]:.1f}\n")
    print("| LocalCluster | wall [s] | CPU, process tree [s] | wall a trial [µs] | peak RSS [MB] |"
          " speed-up (wall) |")
    print("|---|---|---|---|---|---|")
    for w, dt, mb, cpu, _ in rows:
        print(f"| {w} worker(s) | {dt:.1f} | {cpu:.1f} | {1e6 * dt / (len(pts) * trials):.1f} | {mb:.0f} |"
              f" {rows[0][1] / dt:.2f}x (goal {TARGET_SPEEDUP:g}x) |")
    def p99(rs: List[Dict[str, Any]]) -> Dict[str, Any]:
        return {r["point"]: r["max_p99_m"] for r in rs}

    same = p99(rows[0][4]) == p99(rows[1][4])
    print(f"\nthe two sweeps' max_p99_m identical point by point: {same}")


def main() -> int:
    """Run the benchmarks."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("which", nargs="?", default="all", choices=("million", "sweep", "all"))
    ap.add_argument("--trials", type=int, default=10**6)
    ap.add_argument("--points", type=int, default=200)
    ap.add_argument("--sweep-trials", type=int, default=2000)
    ap.add_argument("--quick", action="store_true", help="10^5 trials, 20 points x 500 trials")
    args = ap.parse_args()
    if args.quick:
        args.trials, args.points, args.sweep_trials = 10**5, 20, 500
    if args.which in ("million", "all"):
        bench_million(args.trials)
    if args.which in ("sweep", "all"):
        bench_sweep(args.points, args.sweep_trials)
    return 0


if __name__ == "__main__":
    sys.exit(main())
