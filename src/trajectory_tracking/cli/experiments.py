r"""``experiments``: reproduce the thesis' simulated experiments headless (PNG figures + JSON metrics).

Examples::

    experiments all --out out/experiments
    experiments all --out out/experiments --thesis-data "$TT_THESIS_DATA"
    experiments 4 --out out/exp4 --thesis-data "$TT_THESIS_DATA" --e0-zero

The experiments integrate with the thesis' own update (``--integrator euler_base``, Euler on
the base point (2.3), the default; ``euler`` and ``rk4`` integrate the centroid form (2.1)
instead and are not the thesis' code). ``--thesis-data DIR`` (a folder in the thesis' layout:
``circle.csv``, ``lane_change.csv``, ``traffic_circle.csv``, ``logo.csv``,
``hardware_results.csv``) runs them on the thesis' own trajectories; without it the shipped
ones are used and Experiment 2 (which needs the thesis' logo and hardware run, also given as
``--logo`` and ``--hardware``) is skipped with a message. Exit status: 0 on success, 2 on a bad
parameter or input.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import List, Optional, Sequence

from trajectory_tracking.cli import common
from trajectory_tracking.simulation import INTEGRATORS

CHOICES = ("1", "2", "3", "4", "6", "7", "all")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``experiments``."""
    p = common.Parser(
        prog="experiments", description="Reproduce the thesis' simulated experiments (figures + JSON)."
    )
    p.add_argument("which", nargs="+", choices=CHOICES, help="experiment numbers, or all")
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument("--logo", type=Path, default=None, help="the thesis' logo.csv (experiment 2)")
    p.add_argument(
        "--hardware", type=Path, default=None, help="the thesis' hardware_results.csv (experiment 2)"
    )
    p.add_argument(
        "--trials", type=int, default=None, help="Monte Carlo trials per level (default: the thesis')"
    )
    p.add_argument("--seed", type=int, default=None, help="seed (default 2024)")
    p.add_argument(
        "--thesis-data",
        type=Path,
        default=None,
        help="folder with the thesis' CSVs (its layout): run on the thesis' own trajectories",
    )
    p.add_argument(
        "--integrator",
        choices=INTEGRATORS,
        default="euler_base",
        help="euler_base: the thesis' update (Euler on the base point (2.3), default); "
        "euler: Euler on the centroid (2.1); rk4: RK4 on (2.1)",
    )
    p.add_argument(
        "--e0-zero",
        action="store_true",
        help="experiment 4: start on the reference (e(0) = 0) instead of the thesis' random lateral "
        "offset 2 U(±n/5)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar, no log")
    return p


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point of ``experiments``; returns the exit status."""
    args = common.parse_args(build_parser(), argv)
    if args is None:
        return common.EXIT_BAD_INPUT
    from trajectory_tracking import experiments as ex

    which: List[int] = list(ex.EXPERIMENTS) if "all" in args.which else sorted({int(w) for w in args.which})
    if args.trials is not None and args.trials < 1:
        return common.fail(f"--trials: must be >= 1, got {args.trials}")
    for name in ("logo", "hardware"):
        f = getattr(args, name)
        if f is not None and not f.is_file():
            return common.fail(f"--{name}: {f}: no such file")
    if args.thesis_data is not None and not args.thesis_data.is_dir():
        return common.fail(f"--thesis-data: {args.thesis_data}: no such directory")

    def log(line: str) -> None:
        if not args.quiet:
            print(line)

    try:
        ex.run(
            which,
            args.out,
            logo=args.logo,
            hardware=args.hardware,
            trials=args.trials,
            seed=ex.SEED if args.seed is None else args.seed,
            quiet=args.quiet,
            log=log,
            thesis_data=args.thesis_data,
            integrator=args.integrator,
            e0_zero=args.e0_zero,
        )
    except common.INPUT_ERRORS as exc:
        return common.report(exc)
    return 0


if __name__ == "__main__":
    sys.exit(main())
