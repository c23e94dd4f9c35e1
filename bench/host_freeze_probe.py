#!/usr/bin/env python3
"""Does this machine freeze? A 1 ms sleeper that records every gap it did not ask for (not a test).

A process that does nothing but ``sleep(1 ms)`` and read the monotonic clock sees a gap much
longer than 1 ms only when it could not run: the whole machine (a VM whose vCPUs the host
stopped) or its CPU was taken. Run at ``SCHED_FIFO`` (root, or CAP_SYS_NICE) it preempts every
normal process, so its gaps are freezes of the machine, not load. ``bench_graph.py`` runs it
beside the ROS graph to tell the graph's own timing from the host's.

    python3 bench/host_freeze_probe.py --duration 30             # prints a table
    python3 bench/host_freeze_probe.py --duration 60 --json out.json
    (SIGTERM ends it early, with the table or JSON of the time it ran)

Measured on this project's 2-core VM (2026-12): 40-90 gaps over 20 ms a minute, up to 150 ms,
clustered at two fixed phases of the wall-clock second 0.5 s apart, idle or loaded, with the
guest's DAMON reclaim on or off: the host's doing.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import time
from pathlib import Path
from typing import List, Optional, Tuple

SLEEP_S = 1e-3  # the probe's sleep [s]
GAP_MIN_S = 2e-3  # a gap longer than this is recorded [s] (a freeze of about 1 ms or more)


def set_fifo(priority: int = 50) -> bool:
    """Try SCHED_FIFO at ``priority``; False (and a normal process) without the privilege."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))  # type: ignore[attr-defined]
        return True
    except (AttributeError, PermissionError, OSError):
        return False


_STOP = False
"""Set by SIGTERM: the probe ends early and reports what it saw (``--duration`` is an upper bound)."""


def _on_term(_sig: int, _frame: object) -> None:
    global _STOP
    _STOP = True


def probe(duration_s: float, sleep_s: float = SLEEP_S,
          gap_min_s: float = GAP_MIN_S) -> List[Tuple[float, float]]:
    """Gaps (start, end) [s, time.monotonic()] longer than ``gap_min_s`` over ``duration_s``."""
    gaps: List[Tuple[float, float]] = []
    t_end = time.monotonic() + duration_s
    last = time.monotonic()
    while last < t_end and not _STOP:
        time.sleep(sleep_s)
        now = time.monotonic()
        if now - last > gap_min_s:
            gaps.append((last, now))
        last = now
    return gaps


def summary(gaps: List[Tuple[float, float]], duration_s: float) -> dict:
    lengths = [b - a for a, b in gaps]
    return {"duration_s": duration_s, "gaps": len(gaps),
            "gaps_over_10ms": sum(x > 0.010 for x in lengths),
            "gaps_over_20ms": sum(x > 0.020 for x in lengths),
            "max_ms": 1e3 * max(lengths) if lengths else 0.0,
            "frozen_s": sum(lengths)}


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=30.0, help="how long to probe [s] (30)")
    ap.add_argument("--json", type=Path, help="write the gaps and the summary there")
    args = ap.parse_args(argv)
    fifo = set_fifo()
    signal.signal(signal.SIGTERM, _on_term)
    t0 = time.monotonic()
    gaps = probe(args.duration)
    s = summary(gaps, min(args.duration, time.monotonic() - t0))
    s["sched_fifo"] = fifo
    s["sleep_s"] = SLEEP_S  # a gap is a freeze plus at most this sleep
    if args.json:
        args.json.write_text(json.dumps({"summary": s, "gaps": gaps}))
    else:
        print(f"host_freeze_probe: {args.duration:g} s, {'SCHED_FIFO' if fifo else 'normal priority'}")
        print("| gaps > 2 ms | > 10 ms | > 20 ms | max [ms] | frozen [s] |")
        print("|---|---|---|---|---|")
        print(f"| {s['gaps']} | {s['gaps_over_10ms']} | {s['gaps_over_20ms']} | {s['max_ms']:.1f} "
              f"| {s['frozen_s']:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
