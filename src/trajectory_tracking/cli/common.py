"""What the command-line entry points share: argument types, and bad input as ``error: ...``, exit 2.

A bad command line or a bad input is one ``error: <what and where>`` line on stderr (no usage
text, no traceback) and the exit status :data:`EXIT_BAD_INPUT`::

    args = common.parse_args(build_parser(), argv)   # build_parser() returns a common.Parser
    if args is None:
        return common.EXIT_BAD_INPUT
    try:
        ...
    except common.INPUT_ERRORS as exc:
        return common.report(exc)
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import TYPE_CHECKING, NoReturn, Optional, Sequence, Tuple

from trajectory_tracking.errors import TrackingError

if TYPE_CHECKING:
    from trajectory_tracking.model import RobotLimits

EXIT_BAD_INPUT = 2
"""Exit status of a bad parameter or input."""

INPUT_ERRORS = (TrackingError, OSError)
"""What a bad input raises (a parameter, a file's content, a file that cannot be read or written)."""


class ArgError(Exception):
    """A bad command line (what :class:`Parser` raises instead of exiting)."""


class Parser(argparse.ArgumentParser):
    """An argument parser that raises :class:`ArgError` instead of printing its usage and exiting."""

    def error(self, message: str) -> NoReturn:
        """Raise :class:`ArgError` with argparse's message."""
        raise ArgError(message)


def fail(message: str) -> int:
    """Print ``error: <message>`` on stderr; returns :data:`EXIT_BAD_INPUT`."""
    print(f"error: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT


def report(exc: BaseException) -> int:
    """:func:`fail` with the message of one of :data:`INPUT_ERRORS` (for an OSError: file and reason)."""
    if isinstance(exc, OSError):
        return fail(f"{exc.filename or ''}: {exc.strerror or exc}")
    return fail(str(exc))


def parse_args(
    parser: argparse.ArgumentParser, argv: Optional[Sequence[str]]
) -> Optional[argparse.Namespace]:
    """``parser.parse_args(argv)`` (a :class:`Parser`), or None after ``error: ... (see PROG --help)``."""
    try:
        return parser.parse_args(argv)
    except ArgError as exc:
        fail(f"{exc} (see {parser.prog} --help)")
        return None


def pose_arg(text: str) -> Tuple[float, float, float]:
    """Argument type ``X,Y,THETA``: three finite comma-separated numbers."""
    parts = text.split(",")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"expected X,Y,THETA (three comma-separated numbers), got {text!r}")
    try:
        vals = tuple(float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y,THETA (three numbers), got {text!r}") from None
    if not all(math.isfinite(v) for v in vals):
        raise argparse.ArgumentTypeError(f"expected finite numbers, got {text!r}")
    return vals[0], vals[1], vals[2]


def limit_arguments(p: argparse.ArgumentParser) -> None:
    """``--l``, ``--v-max``, ``--w-max``: the robot's geometry and limits, each defaulting to the Burger's."""
    from trajectory_tracking.model import BURGER

    for flag, what, value in (("--l", "base-point offset l [m]", BURGER.l),
                              ("--v-max", "v_max [m/s]", BURGER.v_max),
                              ("--w-max", "w_max [rad/s]", BURGER.w_max)):
        p.add_argument(flag, type=float, default=None, help=f"{what} (default: Burger {value:g})")


MODEL_HELP = ("robot model: kinematic (the unicycle (2.1)) or burger (robot_sim's calibrated TurtleBot3"
              " Burger, config/burger_model.yaml; no error bound is claimed under it: the guarantees"
              " assume (2.1))")
"""The help of ``--model`` (every offline CLI that simulates has it)."""


def model_argument(p: argparse.ArgumentParser, default: Optional[str] = "kinematic") -> None:
    """``--model kinematic|burger``: the robot model ``simulate`` runs (its ``robot_model``)."""
    from trajectory_tracking.burger_model import MODELS

    p.add_argument("--model", choices=MODELS, default=default, help=MODEL_HELP)


def limits(args: argparse.Namespace) -> RobotLimits:
    """The limits :func:`limit_arguments` read: each one given, or the Burger's."""
    from trajectory_tracking.model import BURGER, RobotLimits

    return RobotLimits(v_max=BURGER.v_max if args.v_max is None else args.v_max,
                       w_max=BURGER.w_max if args.w_max is None else args.w_max,
                       l=BURGER.l if args.l is None else args.l)
