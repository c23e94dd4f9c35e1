"""``pure_pursuit``: time-parametrized pure pursuit (the look-ahead point on ``z_r(t + T_la)``).

What nav2's Regulated Pure Pursuit and PythonRobotics users run, on a timed reference: the
goal is the reference posture's centroid ``T_la`` ahead in time
(:func:`~trajectory_tracking.controllers.base.reference_posture`), at distance ``L`` and bearing
``α`` from the robot's heading; the robot drives the circular arc through it, at the speed that
reaches it in ``T_la``:

    v = L / T_la,   w = v κ = 2 v sin α / L = 2 sin α / T_la,

so on the reference ``v`` is the reference's speed and a lag speeds it up. Clamped to the limits.
Tuning: ``T_la = max(1 / k, 2 / w_max)`` (the same time constant as (2.18)'s ``k``, and
``|w| ≤ 2 / T_la`` within ``w_max``). No error bound.
"""

from __future__ import annotations

from typing import Any, Dict, Tuple

import numpy as np

from trajectory_tracking import model
from trajectory_tracking.controllers.base import (
    Controller,
    ControllerRun,
    Estimate,
    Measures,
    Param,
    RefSample,
    RunSetup,
    clamp_to_limits,
    reference_posture,
)
from trajectory_tracking.controllers.continuous import tune_feedback
from trajectory_tracking.sim_reference import reference_heading

__all__ = ["PurePursuit", "pure_pursuit_command"]

FloatArray = np.ndarray

_TINY = 1e-9


def pure_pursuit_command(x: Any, y: Any, theta: Any, gx: Any, gy: Any,
                         look_ahead_s: float) -> Tuple[Any, Any]:
    """``v = L / T_la``, ``w = 2 sin α / T_la`` toward the goal ``(gx, gy)`` (unclamped), vectorized.

    Args:
        x: centroid x [m].
        y: centroid y [m].
        theta: heading [rad].
        gx: goal x [m].
        gy: goal y [m].
        look_ahead_s: ``T_la`` [s].

    Returns:
        ``(v, w)`` [m/s, rad/s]; ``(0, 0)`` on the goal.
    """
    dx, dy = gx - x, gy - y
    dist = np.hypot(dx, dy)
    alpha = np.arctan2(dy, dx) - theta
    on = dist > _TINY
    return np.where(on, dist / look_ahead_s, 0.0), np.where(on, 2.0 * np.sin(alpha) / look_ahead_s, 0.0)


class _Run(ControllerRun):
    def __init__(self, setup: RunSetup) -> None:
        assert setup.limits is not None
        self.l, self.limits, self.S = setup.l, setup.limits, setup.S
        self.t_la = setup.params["look_ahead_s"]
        self.n_la = max(1, round(self.t_la / setup.h))
        self.post = reference_posture(setup.ref, setup.l, reference_heading(setup.ref))

    def step(self, ref: RefSample, est: Estimate) -> Tuple[FloatArray, FloatArray]:
        l, th = self.l, est.theta  # noqa: E741
        self.theta_hat = th
        j = min(ref.s + self.n_la, self.S - 1)  # z_r(t + T_la), the last sample beyond the end
        xc, yc = est.xb - l * np.cos(th), est.yb - l * np.sin(th)  # the centroid (2.2)
        v, w = pure_pursuit_command(xc, yc, th, self.post.x[j], self.post.y[j], self.t_la)
        return clamp_to_limits(np.asarray(v, dtype=float), np.asarray(w, dtype=float), self.limits)


class PurePursuit(Controller):
    """Pure pursuit on the timed reference, clamped to the limits."""

    name = "pure_pursuit"
    title = "pure pursuit"
    parameters = (Param("look_ahead_s", "s", 1.0, 0.0, float("inf"), "look-ahead time T_la", low_open=True),)
    measures = Measures(heading="estimate")
    a_priori_v = "limits"
    needs_limits = True
    baseline = True

    def tune(self, limits: model.RobotLimits, v_r_max: float, v_r_mean: float) -> Dict[str, float]:
        """``T_la = max(1 / k, 2 / w_max)`` with ``k`` of (2.18)."""
        k = tune_feedback(limits, v_r_max)["k"]
        return {"look_ahead_s": max(1.0 / k, 2.0 / limits.w_max)}

    def start(self, setup: RunSetup) -> ControllerRun:
        """A run chasing the reference posture."""
        return _Run(setup)
