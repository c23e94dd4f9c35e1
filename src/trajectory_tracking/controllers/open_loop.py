"""``open_loop``: ``[v, w]ᵀ = J(θ̂)⁻¹ ż_r`` with ``θ̂`` of the noiseless model (4.1), no feedback.

The internal model starts at the true start heading and turns with the commanded ``w``
(``θ̂' = w``, (4.1)); the input map is (2.6) without feedback. No guarantee.
"""

from __future__ import annotations

from typing import Tuple

import numpy as np

from trajectory_tracking import model
from trajectory_tracking.controllers.base import (
    Controller,
    ControllerRun,
    Estimate,
    Measures,
    RefSample,
    RunSetup,
)

__all__ = ["OpenLoop"]

FloatArray = np.ndarray


class _Run(ControllerRun):
    def __init__(self, setup: RunSetup) -> None:
        self.l, self.h = setup.l, setup.h
        self.mth = np.full(setup.T, setup.th0)  # the heading θ̂ of the noiseless model (4.1)

    def step(self, ref: RefSample, est: Estimate) -> Tuple[FloatArray, FloatArray]:
        th = self.mth if est.model_theta is None else est.model_theta  # the engine's model, if it keeps one
        self.theta_hat = th
        # J(θ̂)⁻¹ ż_r (2.6), θ̂ from the noiseless model
        return model.jacobian_inv_apply(th, self.l, ref.zr_dot[0], ref.zr_dot[1])

    def advance(self, v: FloatArray, w: FloatArray) -> None:
        self.mth = self.mth + self.h * w  # (4.1): θ̂' = w, w held over the step


class OpenLoop(Controller):
    """The reference's velocity through the model's inverse, no feedback."""

    name = "open_loop"
    title = "open loop"
    measures = Measures(heading="model", position=False)
    a_priori_v = "reference"

    def start(self, setup: RunSetup) -> ControllerRun:
        """A run from the true start heading."""
        return _Run(setup)
