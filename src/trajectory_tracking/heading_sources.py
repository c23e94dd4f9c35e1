"""The executor's heading sources and age compensation: the maths its pose intake uses (no ROS).

Heading sources (``heading_source``, :data:`HEADING_SOURCES`): ``orientation`` (yaw of the
``zb`` body's quaternion, :func:`yaw_from_quaternion`), ``two_points`` (``zb`` and ``zc`` with the
same stamp), ``estimate`` ((3.6) from delayed positions and the commands meanwhile); what each
does with a pose is :class:`trajectory_tracking.executor_heading.PoseIntake`'s.

Age compensation: :func:`propagate_unicycle` integrates the unicycle (2.1) exactly (arcs of
constant ``v, w``) under the command history from a pose's stamp to now; :func:`mean_command`
is the commands' time-average over an interval. :func:`check_estimator` checks the ``estimator``
parameter against the heading source.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Optional, Sequence, Tuple, Union

from trajectory_tracking.errors import require

HEADING_SOURCES = ("orientation", "two_points", "estimate")
"""Values of the ``heading_source`` parameter."""

STAMP_TOLERANCE_S = 1e-3
"""Two stamps closer than this are the same motion-capture frame (zb and zc pairing) [s]."""

FUTURE_TOLERANCE_S = 0.2
"""A pose stamped later than now by more than this is rejected (clock mismatch) [s]."""

Heading = Union[float, Sequence[float], None]
"""A heading: ``θ`` [rad], a quaternion ``(x, y, z, w)``, or ``None``."""


def check_estimator(name: str, heading_source: str = "orientation") -> None:
    """The ``estimator`` parameter: ``""`` or ``NAME[:PARAM=VALUE:...]`` of a registered estimator.

    ParameterError naming the choices, or the parameter and its range.

    One that needs the ``zc`` body with every pose needs ``heading_source: two_points`` (the one that
    pairs them).
    """
    if name:
        from trajectory_tracking.estimators import registry as est_registry

        base = name.partition(":")[0].strip()
        require(base in est_registry.NAMES, "estimator",
                f"must be empty (the heading source alone) or one of {', '.join(est_registry.NAMES)}"
                f" (NAME or NAME:PARAM=VALUE:...), got {name!r}")
        est_registry.parse_spec(name)  # its parameters: names and ranges
        require(not est_registry.get(base).takes.zc or heading_source == "two_points", "estimator",
                f"{base} needs the zc body with every pose: give heading_source two_points")


def yaw_from_quaternion(q: Sequence[float]) -> float:
    """Yaw ``θ`` [rad] of a quaternion ``(x, y, z, w)`` (rotation about the world z axis).

    Args:
        q: quaternion ``(x, y, z, w)``, need not be normalised.

    Returns:
        The yaw in ``[-π, π]``.

    Raises:
        ValueError: non-finite components or a zero quaternion.
    """
    x, y, z, w = (float(c) for c in q)
    n = x * x + y * y + z * z + w * w
    if not (math.isfinite(n) and n > 1e-12):
        raise ValueError(f"invalid quaternion {tuple(q)!r}")
    return math.atan2(2.0 * (w * z + x * y), w * w + x * x - y * y - z * z)


def _arc(x: float, y: float, th: float, v: float, w: float, dt: float) -> Tuple[float, float, float]:
    """Exact solution of the unicycle (2.1) for constant ``v, w`` over ``dt`` from ``(x, y, θ)``."""
    if dt <= 0.0:
        return x, y, th
    dth = w * dt
    if abs(dth) < 1e-9:
        # second-order expansion of the arc (exact to rounding for straight lines)
        thm = th + 0.5 * dth
        return x + v * dt * math.cos(thm), y + v * dt * math.sin(thm), th + dth
    r = v / w
    th1 = th + dth
    return x + r * (math.sin(th1) - math.sin(th)), y - r * (math.cos(th1) - math.cos(th)), th1


def propagate_unicycle(
    state: Tuple[float, float, float],
    t0: float,
    t1: float,
    history: Sequence[Tuple[float, float, float]],
) -> Tuple[float, float, float]:
    """Integrate the unicycle (2.1) exactly from ``t0`` to ``t1`` under a command history.

    Command ``i`` of ``history`` (sorted by time) is in force on ``[t_i, t_{i+1})``, the last one
    until ``t1``; before the first command the robot is taken at rest. This is the executor's
    age compensation: a pose measured at ``t0`` (its stamp) is predicted at ``t1`` (now) with
    the commands sent meanwhile.

    Args:
        state: centroid ``(x, y, θ)`` at ``t0`` [m, m, rad].
        t0: start time [s].
        t1: end time [s]; nothing is done when ``t1 <= t0``.
        history: ``(t_i, v_i, w_i)`` [s, m/s, rad/s], sorted by ``t_i``.

    Returns:
        The centroid ``(x, y, θ)`` at ``t1`` (``θ`` not wrapped).
    """
    x, y, th = state
    if t1 <= t0:
        return x, y, th
    times = [h[0] for h in history]
    i = bisect.bisect_right(times, t0) - 1  # command in force at t0 (-1: none, at rest)
    t = t0
    while t < t1:
        t_next = times[i + 1] if i + 1 < len(times) else t1
        t_next = min(t_next, t1)
        if i >= 0:
            _, v, w = history[i]
            x, y, th = _arc(x, y, th, v, w, t_next - t)
        t = t_next
        i += 1
    return x, y, th


@dataclass
class Pose:
    """An accepted pose: stamp and arrival [s], base point [m], heading [rad] when known, zc [m]."""

    stamp: float
    arrival: float
    zb: Tuple[float, float]
    theta: Optional[float]  # heading at the stamp, when the source gives it
    zc: Optional[Tuple[float, float]] = None


def mean_command(history: Sequence[Tuple[float, float, float]], t0: float, t1: float) -> Tuple[float, float]:
    """Time-average of the commanded ``(v, w)`` over ``[t0, t1]`` (0 before the first command)."""
    if t1 <= t0:
        return 0.0, 0.0
    times = [h[0] for h in history]
    i = bisect.bisect_right(times, t0) - 1
    t = t0
    sv = sw = 0.0
    while t < t1:
        t_next = min(times[i + 1] if i + 1 < len(times) else t1, t1)
        if i >= 0:
            sv += history[i][1] * (t_next - t)
            sw += history[i][2] * (t_next - t)
        t = t_next
        i += 1
    return sv / (t1 - t0), sw / (t1 - t0)
