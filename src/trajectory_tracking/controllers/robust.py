"""``robust``: the feedback (3.2) with the heading estimate (3.6), and its tube (3.8).

``[v, w]ᵀ = J(θ̂)⁻¹ (ż_r + K(e))`` (3.2), ``θ̂`` the direction of motion ``δ`` late plus the
commanded turn since (3.6), built by the simulator's heading source
(:class:`trajectory_tracking.sim_measure.DelayedHeading`). Gains tuned by (2.18); the guarantee
is (3.8) with ``|θ_e| ≤ (d + 1) h n̄_w`` (3.3), and (2.15) on the commands.
"""

from __future__ import annotations

from typing import Dict, Tuple

import numpy as np

from trajectory_tracking import model, robust
from trajectory_tracking.controllers.base import (
    Controller,
    ControllerRun,
    Estimate,
    Guarantee,
    Measures,
    Record,
    RefSample,
    RunSetup,
)
from trajectory_tracking.controllers.continuous import GAIN_PARAMS, feedback_guarantee, tune_feedback

__all__ = ["Robust"]

FloatArray = np.ndarray


class _Run(ControllerRun):
    def __init__(self, setup: RunSetup) -> None:
        self.l, self.k, self.m = setup.l, setup.k, setup.m

    def step(self, ref: RefSample, est: Estimate) -> Tuple[FloatArray, FloatArray]:
        self.theta_hat = est.theta
        # (3.2) with θ̂ of (3.6); δ = 0: the true θ (the thesis' code)
        return robust.robust_control(est.theta, self.l, ref.zr_dot, np.stack((est.ex, est.ey), axis=-1),
                                     self.k, self.m)


class Robust(Controller):
    """(3.2)/(3.6) under noise and heading delay (the thesis' Chapter 3)."""

    name = "robust"
    title = "(3.2) heading estimate"
    parameters = GAIN_PARAMS
    measures = Measures(heading="estimate")
    bound_name = "(3.8)"
    velocity_bound_name = "(2.15)"
    a_priori_v = "feedback"

    def tune(self, limits: model.RobotLimits, v_r_max: float, v_r_mean: float) -> Dict[str, float]:
        """(2.18)."""
        return tune_feedback(limits, v_r_max)

    def start(self, setup: RunSetup) -> ControllerRun:
        """A run of (3.2)."""
        return _Run(setup)

    def guarantee(self, setup: RunSetup, rec: Record, run: ControllerRun) -> Guarantee:
        """(2.15) and (3.8) (also without noise: the estimate's window, not the exact state)."""
        return feedback_guarantee(setup, rec, exact_when_noiseless=False, delays=setup.delays)
