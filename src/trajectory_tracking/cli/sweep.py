r"""``sweep``: streaming Monte Carlo over a grid or list of conditions, on Dask; Experiment 4's tubes.

Examples::

    sweep --grid k=1,2,4 --grid noise=0.5,1,1.5 --trials 2000 --out sweep_k_noise --plot max_p99_m
    sweep --points points.json --trials 10000 --scheduler tcp://HOST:8786 --out big
    sweep --experiment4-tubes --trials 100000 --out tubes

A point sets any of ``trajectory controller l k m dt epsilon p noise noise_v noise_w delay
request_delay_s drop e0 integrator estimator model`` over the base condition (Experiment 4's level
4, see :data:`trajectory_tracking.sweep.BASE`); ``estimator.NAME`` an estimator parameter; other
names are the controller's declared parameters. ``--model burger`` (or ``--grid
model=kinematic,burger``): robot_sim's calibrated Burger executes the commands; no error bound is
claimed under it (``bound_max_m`` NaN, ``bound_note`` says why).
``--out DIR`` gets ``sweep.csv`` (one row a point, appended as each finishes: an interrupted sweep
run again skips the points already there), ``sweep.parquet`` (with pyarrow) and a figure per
``--plot`` metric (a heatmap over the first two ``--grid`` axes, a line over one).

``--experiment4-tubes``: Experiment 4's four levels, ``--trials`` each, streamed; writes
``exp4_tubes.png`` (the 0.99 and 0.999 tubes with their 95 % bounds beside (3.8)) and
``exp4_tubes.md`` (how much tighter, per level). ``--experiment7-tubes``: the same for Experiment 7
(the intermittent controller on the lane change) beside (4.14).

Dask: without ``--scheduler`` a LocalCluster of ``--workers`` processes (default: the cores);
``--no-dask`` (or Dask not installed) runs in this process. Exit status 0, 2 on a bad parameter.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from trajectory_tracking.burger_model import MODELS
from trajectory_tracking.errors import TrackingError, require


def _values(text: str) -> List[Any]:
    out: List[Any] = []
    for s in text.split(","):
        s = s.strip()
        try:
            out.append(int(s))
        except ValueError:
            try:
                out.append(float(s))
            except ValueError:
                out.append(s)
    return out


def parse_args(argv: Optional[Sequence[str]]) -> argparse.Namespace:
    """The command line."""
    ap = argparse.ArgumentParser(prog="sweep", description=__doc__.split("\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--grid", action="append", default=[], metavar="NAME=V1,V2,...",
                    help="a swept axis (repeatable: the grid is their product)")
    ap.add_argument("--points", type=Path, help="a JSON list of points (dicts) instead of --grid")
    ap.add_argument("--trials", type=int, default=2000, help="trials a point [-]")
    ap.add_argument("--seed", type=int, default=2024,
                    help="the sweep's seed (each point's: from it and the point)")
    ap.add_argument("--chunk", type=int, default=None, help="trials a chunk (default: ~100 MB of arrays)")
    ap.add_argument("--out", type=Path, default=Path("sweep_out"), help="output folder")
    ap.add_argument("--scheduler", default=None, help="a Dask scheduler address, e.g. tcp://HOST:8786")
    ap.add_argument("--workers", type=int, default=None,
                    help="LocalCluster worker processes (default: cores)")
    ap.add_argument("--no-dask", action="store_true", help="run every point in this process")
    ap.add_argument("--model", choices=MODELS, default=None,
                    help="robot model of every point that does not set one (default kinematic): burger is"
                         " robot_sim's calibrated TurtleBot3 Burger, with no error bound (the guarantees"
                         " assume the kinematic robot (2.1))")
    ap.add_argument("--plot", action="append", default=[], metavar="METRIC", help="a column to draw")
    ap.add_argument("--experiment4-tubes", action="store_true", help="Experiment 4's probabilistic tubes")
    ap.add_argument("--experiment7-tubes", action="store_true",
                    help="Experiment 7's (intermittent) tubes beside (4.14)")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    return ap.parse_args(argv)


def experiment_tubes(args: argparse.Namespace, number: int) -> int:
    """Experiment 4's or 7's tubes: the figure and the table of how much tighter, per level."""
    from trajectory_tracking import tubes

    run = tubes.experiment_4_tubes if number == 4 else tubes.experiment_7_tubes
    levels = run(args.trials, args.seed, args.chunk, progress=not args.quiet)
    labels = [f"level {i + 1}" for i in range(len(levels))]
    png = args.out / f"exp{number}_tubes.png"
    tubes.plot_tubes(levels, labels, str(png), title=f"Experiment {number}: probabilistic tubes of ‖e(t)‖"
                     f" beside {'(3.8)' if number == 4 else '(4.14)'}")
    lines = ["| level | trials | worst case | p | U_p max over t [m] | U_p median over t [m] |"
             " worst case max [m] | max / U_p max | median over t of bound / U_p |",
             "|---|---|---|---|---|---|---|---|---|"]
    for lab, st in zip(labels, levels):
        for p in tubes.PROBABILITIES:
            tb = tubes.tube(st, p)
            tg = tubes.tightness(st, tb)
            has = st.bound_max is not None and tg["bound_max_m"] > 0
            if has:
                kind = st.bound_kind
            elif st.bound_max is not None:
                kind = f"{st.bound_kind} = 0 (no noise, e(0) = 0)"
            else:
                kind = "none: " + st.bound_reason.split(":")[0]
            kind = kind.replace("|", "\\|")  # a Markdown cell
            lines.append(f"| {lab} | {st.n:,} | {kind} | {p:g} | {tg['tube_max_m']:.3f} |"
                         f" {float(np.median(tb['upper'])):.3f} |"
                         f" {_fmt(has, tg['bound_max_m'])} | {_fmt(has, tg['ratio_of_max'], '{:.1f}x')} |"
                         f" {_fmt(has, tg['ratio_median'], '{:.1f}x')} |")
    text = "\n".join(lines) + "\n"
    (args.out / f"exp{number}_tubes.md").write_text(text)
    print(text)
    print(f"wrote {png}")
    return 0


def _fmt(has: bool, x: float, fmt: str = "{:.3f}") -> str:
    return fmt.format(x) if has and math.isfinite(x) else "—"


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the sweep (or Experiment 4's tubes); the exit status."""
    args = parse_args(argv)
    try:
        args.out.mkdir(parents=True, exist_ok=True)
        if args.experiment4_tubes or args.experiment7_tubes:
            return experiment_tubes(args, 4 if args.experiment4_tubes else 7)
        from trajectory_tracking import sweep

        axes: Dict[str, Sequence[Any]] = {}
        for g in args.grid:
            name, sep, vals = g.partition("=")
            require(bool(sep) and bool(name) and bool(vals), "--grid", f"needs NAME=V1,V2,..., got {g!r}")
            axes[name.strip()] = _values(vals)
        require(bool(axes) != (args.points is not None), "--grid/--points", "give --grid axes or --points")
        if args.points is not None:
            points = json.loads(args.points.read_text())
            require(isinstance(points, list) and all(isinstance(p, dict) for p in points), "--points",
                    f"{args.points} must hold a JSON list of objects")
        else:
            points = sweep.grid(axes)
        if args.model is not None and args.model != sweep.BASE["model"]:  # the base's: the points as given
            points = [p if "model" in p else {**p, "model": args.model} for p in points]
        client = None if args.no_dask else sweep.make_client(args.scheduler, args.workers)
        if client is None and not args.no_dask:
            print("sweep: Dask is not installed: the points run in this process", file=sys.stderr)
        try:
            rows = sweep.run_sweep(points, args.trials, args.seed, args.out / "sweep.csv", chunk=args.chunk,
                                   client=client, progress=not args.quiet)
        finally:
            if client is not None:
                cluster = getattr(client, "cluster", None)  # the embedded LocalCluster, not a remote one
                client.close()
                if cluster is not None:
                    cluster.close()
        for metric in args.plot:
            path = args.out / f"sweep_{metric}.png"
            sweep.plot_metric(rows, list(axes) or ["point"], metric, path)
            print(f"wrote {path}")
        return 0
    except (TrackingError, OSError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
