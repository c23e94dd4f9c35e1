"""``report BAG``: metrics (JSON) and PNG figures of a recorded run, without ROS (``rosbags`` only).

Usage::

    report run.bag [--out DIR] [--epsilon E] [--fail-on-violation] [--bound-tolerance M]
                   [--v-max V] [--w-max W] [--l L] [--rate-hz R] [--pose-topic TOPIC]
                   [--plot-status PNG]

Writes ``DIR/metrics.json`` and ``DIR/report*.png`` (default ``DIR``: the bag's name without
``.bag``, next to it) and prints the main metrics; ``--plot-status PNG`` also the executor's
status ``e_norm`` against its ``bound`` (:mod:`trajectory_tracking.status_plot`). Exit status: 0; 1 with
``--fail-on-violation`` when a velocity limit, a velocity bound (2.15) or the error bound in
force was broken; 2 when the bag cannot be used (unreadable, a topic missing, NaN messages,
bad arguments), with one ``error: ...`` line and no traceback.

A bag of several robots (``multi.launch record:=true``: ``/tb3_0/executor/reference``, ...) gets
one report per robot: ``DIR/tb3_0/metrics.json`` and its figures, one section each
(:func:`trajectory_tracking.multi_robot.robot_view`); ``--fail-on-violation`` counts them all.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path
from typing import Any, Callable, List, Optional, Tuple

from trajectory_tracking import bagio
from trajectory_tracking.cli import common
from trajectory_tracking.multi_robot import bag_robots

EXIT_VIOLATION = 1
EXIT_ERROR = common.EXIT_BAD_INPUT


def number_arg(ok: Callable[[float], bool], requirement: str) -> Callable[[str], float]:
    """Argument type: a finite number with ``ok(value)``, else ``must be <requirement>, got ...``."""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
        if not (math.isfinite(v) and ok(v)):
            raise argparse.ArgumentTypeError(f"must be {requirement}, got {text!r}")
        return v

    return parse


positive = number_arg(lambda v: v > 0, "a finite number > 0")
"""Argument type: a finite number ``> 0``."""
nonneg = number_arg(lambda v: v >= 0, "a finite number >= 0")
"""Argument type: a finite number ``>= 0``."""
finite = number_arg(lambda v: True, "finite")
"""Argument type: a finite number."""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (a :class:`common.Parser`: a bad argument is one ``error:`` line, exit 2)."""
    ap = common.Parser(
        prog="report",
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("bag", help="a ROS 1 bag recorded by record.launch (or made by hardware_to_bag)")
    ap.add_argument("--out", help="output directory (default: next to the bag, named after it)")
    ap.add_argument("--epsilon", type=positive, help="tolerance ε [m] (default: the executor's, else 0.05)")
    ap.add_argument(
        "--fail-on-violation",
        action="store_true",
        help="exit 1 when a limit, a velocity bound or the error bound was broken",
    )
    ap.add_argument(
        "--bound-tolerance",
        type=nonneg,
        default=0.005,
        help="the error breaks the bound only by more than this [m] (default 0.005)",
    )
    ap.add_argument(
        "--v-max", type=positive, help="linear velocity limit [m/s] (default: status, else 0.22)"
    )
    ap.add_argument(
        "--w-max", type=positive, help="angular velocity limit [rad/s] (default: status, else 2.84)"
    )
    ap.add_argument("--l", type=positive, help="base-point offset ℓ [m] (default: status, else 0.0476)")
    ap.add_argument("--rate-hz", type=positive, help="nominal command rate [Hz] (default: status, else 120)")
    ap.add_argument(
        "--pose-topic", default=bagio.RAW_ZB, help=f"measured base point (default {bagio.RAW_ZB})"
    )
    ap.add_argument("--no-figures", action="store_true", help="metrics only")
    ap.add_argument("--plot-status", metavar="PNG",
                    help="also plot the status' e_norm and bound (executor/status) into PNG")
    ap.add_argument("--quiet", action="store_true", help="print nothing but errors")
    return ap


def _default_out(bag_path: Path) -> Path:
    """The default output directory: next to the bag, its name without ``.bag`` (or ``.bag.active``)."""
    name = bag_path.name
    for suffix in (".bag.active", ".active", ".bag"):
        if name.endswith(suffix) and len(name) > len(suffix):
            return bag_path.with_name(name[: -len(suffix)])
    return bag_path.with_suffix("")


def main(argv: Optional[List[str]] = None) -> int:
    """Run the command; see the module docstring."""
    args = common.parse_args(build_parser(), argv)
    if args is None:
        return EXIT_ERROR
    from trajectory_tracking import report as rp

    params = rp.ReportParams(
        epsilon_m=args.epsilon,
        v_max_mps=args.v_max,
        w_max_radps=args.w_max,
        l_m=args.l,
        rate_hz=args.rate_hz,
        bound_tolerance_m=args.bound_tolerance,
        pose_topic=bagio.normalize_topic(args.pose_topic),
    )
    bag_path = Path(args.bag)
    out = Path(args.out) if args.out else _default_out(bag_path)
    with tempfile.TemporaryDirectory(prefix="report_") as tmp:
        try:
            read_path = bag_path
            if bagio.is_unindexed(bag_path):  # an interrupted recording (.bag.active)
                read_path = bagio.reindexed_copy(bag_path, tmp)
                if not args.quiet:
                    print(f"note: {bag_path} is not indexed (an interrupted recording): reading a reindexed"
                          f" copy (`rosbag reindex`); the file itself is left as it is")
            topics = bagio.bag_topics(read_path)
            robots = () if bagio.REFERENCE in topics else bag_robots(topics)
            bags = [(ns, rp.load_bag(read_path, params, ns=ns)) for ns in robots or ("",)]
        except common.INPUT_ERRORS as exc:
            return common.report(exc)
    violations = 0
    metrics_path = out
    for ns, bag in bags:
        try:
            rep, metrics_path, figures = _analyse(rp, bag, params, out / ns if ns else out,
                                                  f"{bag_path.name} {ns}".strip(), args, ns)
        except common.INPUT_ERRORS as exc:
            return common.report(exc)
        if not args.quiet:
            _print(rep.metrics, f"{bag_path} [{ns}]" if ns else str(bag_path), metrics_path, figures)
        violations += rep.violations
    if args.fail_on_violation and violations:
        where = metrics_path if len(bags) == 1 else out
        print(f"error: {violations} violation(s) in {bag_path} (see {where})", file=sys.stderr)
        return EXIT_VIOLATION
    return 0


def _analyse(rp: Any, bag: Any, params: Any, out: Path, title: str, args: argparse.Namespace,
             ns: str) -> Tuple[Any, Path, List[Path]]:
    """One run's report (a robot's, ``ns``, in a several-robot bag): metrics and figures in ``out``."""
    rep = rp.analyse(bag, params)
    metrics_path = rp.write_metrics(rep, out / "metrics.json")
    figures = [] if args.no_figures else rp.write_figures(rep, out, title=title)
    if args.plot_status:
        from trajectory_tracking.status_plot import plot_status

        png = Path(args.plot_status)
        figures.append(plot_status(bag, png.with_name(f"{png.stem}_{ns}{png.suffix}") if ns else png))
    return rep, metrics_path, figures


def _print(m: Any, name: str, metrics_path: Path, figures: List[Path]) -> None:
    """The main metrics of one run."""
    rate = m["command_rate"]
    jit = rate["jitter_ms"]
    lines = [
        f"report {name} (controller {m['controller'] or '?'}, {m['tracked_s']:.1f} s tracked, "
        f"{m['samples']} poses)",
        f"  error RMS {m['rms_error_m']:.4f} m, max {m['max_error_m']:.4f} m, "
        f"final {m['final_error_m']:.4f} m, within ε={m['epsilon_m']:g} m "
        f"{100 * m['fraction_within_epsilon']:.1f} % of the time",
        f"  bound violations {m['bound_violations']} of {m['bound_samples']} samples "
        f"(tolerance {m['bound_tolerance_m']:g} m)",
        f"  limit violations v {m['limit_violations']['v']}, w {m['limit_violations']['w']}; "
        f"velocity-bound violations {m['velocity_bound_violations']['total']}"
        + (
            ""
            if m["velocity_bound_violations"]["checked"]
            else f" (not checked: {m['velocity_bound_violations']['reason']})"
        ),
        f"  transmissions {m['transmissions']} ({m['transmissions_source']}), requests {m['requests']}",
    ]
    if rate["achieved_hz"] is not None:
        lines.append(
            f"  cmd_vel {rate['achieved_hz']:.2f} Hz (nominal {rate['nominal_hz']:g}), jitter p50 "
            f"{jit['p50']:.2f} ms, p99 {jit['p99']:.2f} ms, max {jit['max']:.2f} ms"
        )
    for note in m["notes"]:
        lines.append(f"  note: {note}")
    lines.append(f"  metrics {metrics_path}")
    for f in figures:
        lines.append(f"  figure  {f}")
    print("\n".join(lines))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
