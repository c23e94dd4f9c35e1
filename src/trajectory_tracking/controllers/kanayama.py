"""``kanayama``: the stable tracking controller of Kanayama, Kimura, Miyazaki and Noguchi (1990).

The baseline people use for a differential drive tracking a time-parametrized posture. The
posture error in the robot frame,

    x_e = cos θ (x_r − x) + sin θ (y_r − y),   y_e = −sin θ (x_r − x) + cos θ (y_r − y),
    θ_e = θ_r − θ,

and the control rule with the reference's feed-forward ``(v_r, w_r)``:

    v = v_r cos θ_e + k_x x_e,   w = w_r + v_r (k_y y_e + k_θ sin θ_e),

clamped to the robot's limits. The reference posture is the one whose base point is ``z_r``
(:func:`~trajectory_tracking.controllers.base.reference_posture`), so ``‖z_r − z_b‖`` measures
it like the thesis' laws. Tuning: ``k_x = k`` and the linearised lateral loop
``ÿ_e + v̄ k_θ ẏ_e + v̄² k_y y_e = 0`` critically damped at ``ω_n = k`` (``k_y = k² / v̄²``,
``k_θ = 2 k / v̄``, ``v̄`` the mean reference speed), ``k`` the gain (2.18) gives the thesis'
laws on the same limits. No error bound is claimed here (the paper's is Lyapunov stability).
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

__all__ = ["Kanayama", "kanayama_command", "posture_error"]

FloatArray = np.ndarray

_MIN_SPEED = 1e-3
"""Mean reference speed [m/s] below which the tuning uses this instead (a standing reference)."""


def posture_error(x: Any, y: Any, theta: Any, x_r: Any, y_r: Any, theta_r: Any) -> Tuple[Any, Any, Any]:
    """The posture error ``(x_e, y_e, θ_e)`` [m, m, rad] in the robot frame (Kanayama 1990), wrapped θ_e."""
    c, s = np.cos(theta), np.sin(theta)
    dx, dy = x_r - x, y_r - y
    return c * dx + s * dy, -s * dx + c * dy, model.wrap_angle(theta_r - theta)


def kanayama_command(x_e: Any, y_e: Any, th_e: Any, v_r: Any, w_r: Any, k_x: float, k_y: float,
                     k_theta: float) -> Tuple[Any, Any]:
    """``v = v_r cos θ_e + k_x x_e``, ``w = w_r + v_r (k_y y_e + k_θ sin θ_e)`` (unclamped), vectorized."""
    return v_r * np.cos(th_e) + k_x * x_e, w_r + v_r * (k_y * y_e + k_theta * np.sin(th_e))


class _Run(ControllerRun):
    def __init__(self, setup: RunSetup) -> None:
        assert setup.limits is not None
        self.l, self.limits, p = setup.l, setup.limits, setup.params
        self.gains = (p["k_x"], p["k_y"], p["k_theta"])
        self.post = reference_posture(setup.ref, setup.l, reference_heading(setup.ref))

    def step(self, ref: RefSample, est: Estimate) -> Tuple[FloatArray, FloatArray]:
        s, l, th = ref.s, self.l, est.theta  # noqa: E741
        self.theta_hat = th
        xc, yc = est.xb - l * np.cos(th), est.yb - l * np.sin(th)  # the centroid (2.2)
        x_e, y_e, th_e = posture_error(xc, yc, th, self.post.x[s], self.post.y[s], self.post.theta[s])
        v, w = kanayama_command(x_e, y_e, th_e, self.post.v[s], self.post.w[s], *self.gains)
        return clamp_to_limits(np.asarray(v, dtype=float), np.asarray(w, dtype=float), self.limits)


class Kanayama(Controller):
    """Kanayama et al. (1990) posture tracking, clamped to the limits."""

    name = "kanayama"
    title = "Kanayama 1990"
    parameters = (
        Param("k_x", "1/s", 1.0, 0.0, float("inf"), "along-track gain", low_open=True),
        Param("k_y", "1/m^2", 25.0, 0.0, float("inf"), "lateral gain", low_open=True),
        Param("k_theta", "1/m", 10.0, 0.0, float("inf"), "heading gain", low_open=True),
    )
    measures = Measures(heading="estimate")
    a_priori_v = "limits"
    needs_limits = True
    baseline = True

    def tune(self, limits: model.RobotLimits, v_r_max: float, v_r_mean: float) -> Dict[str, float]:
        """``k_x = k``, ``k_y = k² / v̄²``, ``k_θ = 2 k / v̄`` with ``k`` of (2.18)."""
        k = tune_feedback(limits, v_r_max)["k"]
        vb = max(v_r_mean, _MIN_SPEED)
        return {"k_x": k, "k_y": k * k / (vb * vb), "k_theta": 2.0 * k / vb}

    def start(self, setup: RunSetup) -> ControllerRun:
        """A run tracking the reference posture."""
        return _Run(setup)
