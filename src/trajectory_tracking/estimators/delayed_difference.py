"""``estimate``: the heading (3.6) from the direction of travel between delayed positions.

Positions only: the chord between a trial's two newest ``zb`` samples has the direction of the
heading at the middle of the interval turned by ``atan2(ℓ w̄, v̄)`` (2.3), ``w̄, v̄`` the mean
commands over the interval (:func:`trajectory_tracking.robust.estimate_heading`); the commanded
turn from there to the sample's stamp is added, then the turn to the query time, which is the
``∫_{t−δ}^{t} w ds`` of (3.6). As in the executor's ``estimate`` heading source, a reading
moves the heading moved to the stamp by ``estimate_gain`` of the difference, and a chord shorter
than ``estimate_min_step_m`` (or a robot at rest) gives no reading (the heading is dead-reckoned).
The first sample's heading is the start pose's. No covariance. Registered as ``estimate`` (the
name users know from ``heading_source``).
"""

from __future__ import annotations

import numpy as np

from trajectory_tracking.estimators.base import (
    Estimator,
    EstimatorRun,
    EstimatorSetup,
    Measurement,
    Param,
    Takes,
)
from trajectory_tracking.estimators.orientation import HISTORY, OrientationRun
from trajectory_tracking.robust import estimate_heading

__all__ = ["DelayedDifference"]

FloatArray = np.ndarray


class DelayedDifferenceRun(OrientationRun):
    """:class:`OrientationRun` with the heading (3.6) from the chord of the two newest samples."""

    def __init__(self, setup: EstimatorSetup) -> None:
        """The start pose is the first sample."""
        super().__init__(setup)
        pose0 = np.asarray(setup.pose0, dtype=float)
        self.prev_zb = np.stack((pose0[:, 0] + self.l * np.cos(pose0[:, 2]),
                                 pose0[:, 1] + self.l * np.sin(pose0[:, 2])), axis=-1)
        self.prev_vi, self.prev_wi = self.log.integral(setup.t0)
        self.prev_t = np.full(self.T, float(setup.t0))
        self.gain = float(setup.params["estimate_gain"])
        self.min_step = float(setup.params["estimate_min_step_m"])

    def heading(self, stamp: float, meas: Measurement, rows: FloatArray) -> FloatArray:
        """(3.6) where a reading exists, else the kept heading moved to ``stamp``."""
        zb = np.asarray(meas.zb, dtype=float)
        vi, wi = self.log.integral(stamp)
        dt = stamp - self.prev_t
        ok = rows & (dt > 0)
        dts = np.where(ok, dt, 1.0)
        v_bar = (vi - self.prev_vi) / dts
        w_bar = (wi - self.prev_wi) / dts
        chord = np.hypot(zb[:, 0] - self.prev_zb[:, 0], zb[:, 1] - self.prev_zb[:, 1])
        ok &= (chord >= self.min_step) & ((np.abs(v_bar) > 1e-6) | (np.abs(w_bar) > 1e-6))
        prior = self.track.heading_at(stamp)
        # the chord's direction is the heading at mid-interval; the turn from there to the stamp
        reading = estimate_heading(self.prev_zb, zb, v_bar, 0.5 * w_bar * dts, w=w_bar, l=self.l)
        d = np.angle(np.exp(1j * (reading - prior)))
        th = np.where(ok, prior + self.gain * d, prior)
        self.prev_zb = np.where(rows[:, None], zb, self.prev_zb)
        self.prev_vi = np.where(rows, vi, self.prev_vi)
        self.prev_wi = np.where(rows, wi, self.prev_wi)
        self.prev_t = np.where(rows, stamp, self.prev_t)
        return th


class DelayedDifference(Estimator):
    """The heading (3.6) from delayed positions only."""

    name = "estimate"
    title = "estimate (3.6)"
    parameters = (
        HISTORY,
        Param("estimate_gain", "-", 0.5, 0.0, 1.0, "weight of a new direction-of-travel reading",
              low_open=True),
        Param("estimate_min_step_m", "m", 0.004, 0.0, 1.0, "shortest chord that gives a reading",
              low_open=True),
    )
    takes = Takes()

    def start(self, setup: EstimatorSetup) -> EstimatorRun:
        """A fresh run."""
        return DelayedDifferenceRun(setup)
