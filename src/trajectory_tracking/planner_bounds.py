"""The (2.15) preview of the hand-drawn planner: starting error, bounds, speed cap, gains (no ROS).

Before a drawn trajectory is sent, the planner previews the velocity bounds (2.15) of the
continuous law (2.7) with the gains ``k``, ``m`` in force and the robot's *actual* starting
error ``‖e(0)‖ = ‖z_r(0) − z_b(0)‖`` (2.4). The speed the user picks is capped where those bounds
would exceed the robot's limits, the per-trajectory form of (2.18); :func:`step_speed` is one
press of the speed selector under that cap. Re-exported by :mod:`trajectory_tracking.planner`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Optional, Tuple

import numpy as np
from numpy.typing import ArrayLike

from trajectory_tracking.control import check_gains, tune_gains, velocity_bounds
from trajectory_tracking.errors import TrackingError, require
from trajectory_tracking.model import RobotLimits

__all__ = [
    "SPEED_EPS",
    "BoundPreview",
    "Gains",
    "max_admissible_speed",
    "preview_bounds",
    "starting_error",
    "step_speed",
]

#: Tolerance used when comparing a speed against its admissible cap [m/s].
SPEED_EPS = 1e-9


def starting_error(first_ref_xy: ArrayLike, base_xy: Optional[ArrayLike]) -> float:
    """The starting error ``‖e(0)‖ = ‖z_r(0) − z_b(0)‖`` (2.4).

    Args:
        first_ref_xy: the trajectory's first point [m], shape ``(2,)``.
        base_xy: the robot's current base point [m], shape ``(2,)``; ``None`` when unknown.

    Returns:
        ``‖e(0)‖`` [m]; ``inf`` when the robot's position is unknown (the bound then uses ``m``).
    """
    if base_xy is None:
        return math.inf
    d = np.asarray(first_ref_xy, dtype=float) - np.asarray(base_xy, dtype=float)
    return float(np.hypot(d[0], d[1]))


@dataclass(frozen=True)
class BoundPreview:
    """Predicted command bounds of a trajectory before it is sent (2.15).

    Attributes:
        speed: reference speed ``v_r`` [m/s].
        e0: starting error ``‖e(0)‖`` [m] (``inf`` if the robot's position is unknown).
        v_bound: ``v_r + k min(m, ‖e(0)‖)`` [m/s] (2.15).
        w_bound: ``w_r + k min(m, ‖e(0)‖) / l`` [rad/s] (2.15).
        v_max: the robot's limit [m/s].
        w_max: the robot's limit [rad/s].
        speed_cap: the largest admissible speed [m/s] (may be ``<= 0``).
        ok: both bounds within the limits.
        reason: why not (empty when ``ok``).
    """

    speed: float
    e0: float
    v_bound: float
    w_bound: float
    v_max: float
    w_max: float
    speed_cap: float
    ok: bool
    reason: str


def max_admissible_speed(e0: float, k: float, m: float, limits: RobotLimits) -> float:
    """Largest reference speed whose (2.15) bounds stay within the limits.

    With ``‖e(t)‖`` non-increasing under (2.9) (Lemma 2, (2.10)), the bounds (2.15) are largest at
    ``t = 0``: ``v_r + k min(m, ‖e(0)‖) ≤ v_max`` and ``(v_r + k min(m, ‖e(0)‖)) / l ≤ w_max``,
    i.e. ``v_r ≤ min(v_max, l w_max) − k min(m, ‖e(0)‖)``, the per-trajectory form of (2.18)
    (which uses the worst case ``‖e‖ ≥ m``).

    Args:
        e0: starting error [m], ``>= 0`` (``inf`` allowed: the saturated worst case).
        k: gain [1/s].
        m: saturation radius [m].
        limits: the robot's limits.

    Returns:
        The cap [m/s]; ``<= 0`` means no speed is admissible (the feedback alone saturates).
    """
    check_gains(k, m)
    require(e0 >= 0, "e0", f"must be >= 0, got {e0!r}")
    return min(limits.v_max, limits.l * limits.w_max) - k * min(m, e0)  # (2.15), (2.18)


def preview_bounds(speed: float, e0: float, k: float, m: float, limits: RobotLimits) -> BoundPreview:
    """Bounds (2.15) on ``|v|`` and ``|w|`` for a trajectory at ``speed`` from error ``e0``.

    Args:
        speed: reference speed ``v_r`` [m/s], ``>= 0``.
        e0: starting error [m] (``inf``: unknown, the saturated worst case ``m``).
        k: gain [1/s].
        m: saturation radius [m].
        limits: the robot's limits.

    Returns:
        The preview, with ``reason`` naming the violated limit and the cap.

    Raises:
        ParameterError: ``speed`` or ``e0`` NaN or negative, or bad gains.
    """
    require(speed >= 0, "speed", f"must be >= 0, got {speed!r}")
    require(e0 >= 0, "e0", f"must be >= 0, got {e0!r}")
    vb, wb = velocity_bounds(speed, min(e0, m), k, m, limits.l)  # (2.15)
    vb = float(vb)
    wb = float(wb)
    cap = max_admissible_speed(e0, k, m, limits)
    reasons: List[str] = []
    e0_txt = "unknown" if math.isinf(e0) else f"{e0 * 100:.1f} cm"
    if vb > limits.v_max + SPEED_EPS:
        reasons.append(f"|v| bound {vb:.3f} > v_max {limits.v_max:.2f} m/s")
    if wb > limits.w_max + SPEED_EPS:
        reasons.append(f"|w| bound {wb:.2f} > w_max {limits.w_max:.2f} rad/s")
    if reasons:
        if cap > 0:
            tail = f"max speed {cap:.3f} m/s"
        else:
            tail = f"no speed works: k min(m, e0) = {k * min(m, e0):.3f} m/s uses the whole budget"
        reason = "; ".join(reasons) + f" (2.15) at e0 = {e0_txt}: {tail}"
    else:
        reason = ""
    return BoundPreview(speed, e0, vb, wb, limits.v_max, limits.w_max, cap, not reasons, reason)


@dataclass(frozen=True)
class Gains:
    """The gains ``k``, ``m`` of (2.8) the executor will use, fixed or tuned per trajectory by (2.18).

    When both are given they are used as they are. When either is missing the executor tunes it
    with :func:`trajectory_tracking.control.tune_gains` from the trajectory's largest speed, and
    so does the preview here (same rule, same ``margin``).

    Attributes:
        k: gain [1/s] or ``None`` (tuned).
        m: saturation radius [m] or ``None`` (tuned).
        margin: fraction of the admissible ``m k`` used when tuning (2.18).
    """

    k: Optional[float] = None
    m: Optional[float] = None
    margin: float = 0.9

    def __post_init__(self) -> None:
        """Validate the given gains and the margin.

        Raises:
            ParameterError: ``k`` given and not ``> 0``, ``m`` given and not ``>= 0``, or ``margin``
                not in ``(0, 1]`` (NaN included).
        """
        check_gains(1.0 if self.k is None else self.k, 0.0 if self.m is None else self.m)
        require(math.isfinite(self.margin) and 0.0 < self.margin <= 1.0, "margin",
                f"must be in (0, 1], got {self.margin!r}")

    @property
    def fixed(self) -> bool:
        """Whether both gains are given."""
        return self.k is not None and self.m is not None

    def resolve(self, v_r_max: float, limits: RobotLimits) -> Tuple[float, float]:
        """The ``(k, m)`` in force for a trajectory of largest speed ``v_r_max`` (2.18).

        Args:
            v_r_max: largest reference speed [m/s].
            limits: the robot's limits.

        Returns:
            ``(k, m)``.

        Raises:
            TrajectoryTooFastError: tuning impossible (``v_r_max >= min(v_max, l w_max)``).
        """
        if self.k is not None and self.m is not None:
            check_gains(self.k, self.m)
            return float(self.k), float(self.m)
        return tune_gains(limits, v_r_max, m=self.m, k=self.k, margin=self.margin)  # (2.18)

    def speed_cap(self, e0: float, limits: RobotLimits) -> float:
        """Largest admissible reference speed from starting error ``e0`` [m/s] ((2.15), (2.18)).

        Fixed gains: :func:`max_admissible_speed`. Tuned gains: ``k m ≤ margin (min(v_max, l w_max)
        − v_r)`` keeps (2.15) inside the limits for every ``v_r < min(v_max, l w_max)``; the cap is
        then that speed less 1 %, since the feedback budget vanishes as ``v_r`` approaches it.

        Args:
            e0: starting error [m].
            limits: the robot's limits.

        Returns:
            The cap [m/s] (``<= 0``: no admissible speed).
        """
        if self.k is not None and self.m is not None:
            return max_admissible_speed(e0, self.k, self.m, limits)
        return 0.99 * min(limits.v_max, limits.l * limits.w_max)  # (2.18)

    def preview(self, speed: float, e0: float, limits: RobotLimits) -> BoundPreview:
        """:func:`preview_bounds` with the gains in force at ``speed`` (2.15).

        Args:
            speed: reference speed [m/s], ``> 0``.
            e0: starting error [m].
            limits: the robot's limits.

        Returns:
            The preview (``ok`` False with a reason when the gains cannot be tuned).
        """
        try:
            k, m = self.resolve(speed, limits)
        except TrackingError as exc:
            cap = self.speed_cap(e0, limits)
            inf = math.inf
            return BoundPreview(speed, e0, inf, inf, limits.v_max, limits.w_max, cap, False, str(exc))
        pv = preview_bounds(speed, e0, k, m, limits)
        if not self.fixed:
            pv = BoundPreview(pv.speed, pv.e0, pv.v_bound, pv.w_bound, pv.v_max, pv.w_max,
                              self.speed_cap(e0, limits), pv.ok, pv.reason)
        return pv


def step_speed(
    speed: float, direction: int, step: float, v_min: float, cap: float
) -> Tuple[float, Optional[str]]:
    """One up/down arrow press on the speed selector, never above the admissible cap.

    Args:
        speed: current speed [m/s].
        direction: ``+1`` (up) or ``-1`` (down).
        step: increment [m/s], ``> 0``.
        v_min: smallest selectable speed [m/s], ``> 0``.
        cap: admissible cap from :func:`max_admissible_speed` [m/s].

    Returns:
        ``(new_speed, reason)``: ``reason`` says why the press was refused or limited (else ``None``).

    Raises:
        ParameterError: ``step`` or ``v_min`` not finite and ``> 0``, ``speed`` NaN or negative, ``cap`` NaN.
    """
    require(math.isfinite(step) and step > 0, "speed_step", f"must be > 0, got {step!r}")
    require(math.isfinite(speed) and speed >= 0, "speed", f"must be >= 0, got {speed!r}")
    require(math.isfinite(v_min) and v_min > 0, "speed_min", f"must be > 0, got {v_min!r}")
    require(not math.isnan(cap), "cap", "must not be NaN")
    # Next point of the step grid in the pressed direction, so presses give round numbers; a speed
    # within 0.1 % of a step of a grid point (e.g. a loaded segment's 0.0699999 m/s) counts as on it.
    if direction > 0:
        target = (math.floor(speed / step + 1e-3) + 1) * step
    else:
        target = (math.ceil(speed / step - 1e-3) - 1) * step
    if direction > 0 and target > cap + SPEED_EPS:
        if speed >= cap - SPEED_EPS:
            return min(speed, max(cap, v_min)), f"speed capped at {cap:.3f} m/s by (2.15)"
        return max(cap, v_min), f"speed capped at {cap:.3f} m/s by (2.15)"
    if target < v_min - SPEED_EPS:
        return v_min, f"minimum speed {v_min:.3f} m/s"
    return target, None
