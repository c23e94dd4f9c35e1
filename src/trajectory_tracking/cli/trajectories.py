"""Command-line tools for trajectory files.

* ``scripts/generate_trajectories [--out DIR] [--check] [--table]``: regenerate the shipped
  trajectories (:mod:`trajectory_tracking.generate`) into ``trajectories/``; ``--check`` writes
  nothing and exits 1 when a file on disk differs from the generator's output.
* ``scripts/import_thesis_trajectory IN OUT --h 0.02 [--scale S|SX,SY] [--offset X,Y] [--rows 0,1]``:
  convert a file in the thesis' layout (one row per coordinate, one column per sample) into the
  project's ``t,x,y`` format.

Exit status: 0 success, 1 ``--check`` found differences, 2 bad input (``error: <message>`` on stderr).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import List, Optional, Sequence, Tuple

from .. import generate
from ..errors import TrackingError
from ..trajectory import Trajectory, import_thesis_csv, save_csv

#: The Burger's limits used for the (2.18) margin column of ``--table``.
_BURGER = (0.22, 2.84, 0.0476)


def default_out_dir() -> Path:
    """The source tree's ``trajectories/`` folder (three levels up from ``generate.py``)."""
    return Path(generate.__file__).resolve().parents[2] / "trajectories"


def _floats(text: str, n: Tuple[int, ...], what: str) -> Tuple[float, ...]:
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{what}: expected comma-separated numbers, got {text!r}") from None
    if len(vals) not in n:
        raise argparse.ArgumentTypeError(f"{what}: expected {' or '.join(map(str, n))} numbers, got {text!r}")
    return vals


def _scale(text: str) -> Tuple[float, ...]:
    return _floats(text, (1, 2), "--scale")


def _pair(text: str) -> Tuple[float, ...]:
    return _floats(text, (2,), "--offset")


def _rows(text: str) -> Tuple[int, int]:
    vals = _floats(text, (2,), "--rows")
    if any(v != int(v) or v < 0 for v in vals):
        raise argparse.ArgumentTypeError(f"--rows: expected two non-negative integers, got {text!r}")
    return int(vals[0]), int(vals[1])


def summary_row(name: str, traj: Trajectory) -> str:
    """One Markdown table row: duration, length, max ``v_r``, max heading rate, ``w_r``, margin."""
    l_m = generate.suggested_l(name)
    dt = float(traj.t[1] - traj.t[0])
    rate = float(max(abs(traj.heading_rate())))
    row = (f"| `{name}` | {traj.n_segments} | {len(traj)} | {dt:g} | {traj.duration:.2f} | {traj.length:.2f} "
           f"| {traj.speed_max:.4f} | {rate:.3f} | {traj.w_r_max(l_m):.2f} (ℓ = {l_m:g}) |")
    if name.endswith("_tb3"):
        v_max, w_max, l_b = _BURGER
        row += f" {min(v_max, l_b * w_max) - traj.speed_max:.4f} |"
    else:
        row += " – |"
    return row


TABLE_HEADER = (
    "| name | segments | samples | dt [s] | duration [s] | length [m] | max v_r [m/s] "
    "| max heading rate [rad/s] | max w_r = v_r/ℓ [rad/s] | Burger (2.18) margin [m/s] |\n"
    "|---|---|---|---|---|---|---|---|---|---|"
)


def main_generate(argv: Optional[Sequence[str]] = None) -> int:
    """``generate_trajectories``: write (or ``--check``) every shipped trajectory file."""
    ap = argparse.ArgumentParser(
        prog="generate_trajectories",
        description="Regenerate the shipped trajectories (trajectories/*.csv) "
                    "from trajectory_tracking.generate.")
    ap.add_argument("--out", type=Path, default=None,
                    help="output directory (default: the source tree's trajectories/)")
    ap.add_argument("--check", action="store_true",
                    help="write nothing; exit 1 if a file on disk differs from the generator's output")
    ap.add_argument("--only", action="append", choices=sorted(generate.GENERATORS), metavar="NAME",
                    help="only this trajectory (repeatable)")
    ap.add_argument("--table", action="store_true", help="print a Markdown summary table")
    args = ap.parse_args(argv)
    try:
        out = args.out if args.out is not None else default_out_dir()
        if not out.is_dir():
            raise TrackingError(f"{out}: no such directory (pass --out DIR)")
        names: List[str] = args.only or list(generate.GENERATORS)
        if args.check:
            problems = generate.check_all(out, names)
            for p in problems:
                print(f"differs: {p}", file=sys.stderr)
            if problems:
                print("run scripts/generate_trajectories to regenerate", file=sys.stderr)
                return 1
            print(f"{len(names)} trajectories in {out} match the generators")
        else:
            for path in generate.write_all(out, names):
                print(f"wrote {path}")
        if args.table:
            print(TABLE_HEADER)
            for name in names:
                print(summary_row(name, generate.GENERATORS[name]()))
    except (TrackingError, OSError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


def main_import(argv: Optional[Sequence[str]] = None) -> int:
    """``import_thesis_trajectory``: thesis layout (rows = coordinates, no time) -> ``t,x,y`` CSV."""
    ap = argparse.ArgumentParser(
        prog="import_thesis_trajectory",
        description="Convert a thesis trajectory file (one row per coordinate, one column per sample, "
                    "no time) into the project's t,x,y CSV: t = i*h, x = x_in*sx + ox, y = y_in*sy + oy.")
    ap.add_argument("input", type=Path, help="thesis CSV (e.g. the thesis' circle.csv)")
    ap.add_argument("output", type=Path, help="output CSV in the project's format")
    ap.add_argument("--h", type=float, required=True,
                    help="sample period [s] (circle 0.02, lane change 0.08)")
    ap.add_argument("--scale", type=_scale, default=(1.0,), metavar="S|SX,SY",
                    help="factor(s) applied before the offset, e.g. 0.0254 for inches (default 1)")
    ap.add_argument("--offset", type=_pair, default=(0.0, 0.0), metavar="X,Y",
                    help="added after scaling [m] (default 0,0)")
    ap.add_argument("--rows", type=_rows, default=(0, 1), metavar="RX,RY",
                    help="rows holding x and y (default 0,1)")
    args = ap.parse_args(argv)
    try:
        scale = args.scale[0] if len(args.scale) == 1 else args.scale
        traj = import_thesis_csv(args.input, args.h, scale=scale, offset=args.offset, rows=args.rows)
        save_csv(args.output, traj)
    except (TrackingError, OSError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {args.output}: {len(traj)} samples, {traj.duration:.3f} s, "
          f"max speed {traj.speed_max:.4f} m/s")
    return 0
