"""``orientation``: the newest ``zb`` pose (position and the body's yaw), moved to now by the commands.

The executor's default heading source (``heading_source: orientation``) as an estimator: the yaw
of the ``zb`` rigid body is the heading at the sample's stamp, and the age compensation moves the
pose to the query time by exact arcs of the commands sent meanwhile (2.1). No covariance.
"""

from __future__ import annotations

from typing import Optional, Tuple

import numpy as np

from trajectory_tracking.estimators.base import (
    Estimator,
    EstimatorRun,
    EstimatorSetup,
    Measurement,
    Param,
    PoseTrack,
    Takes,
    centroid,
)

__all__ = ["HISTORY", "Orientation"]

FloatArray = np.ndarray

HISTORY = Param("history_s", "s", 2.0, 0.0, 60.0,
                "how far back the commands are kept (the oldest usable stamp)", low_open=True)


class OrientationRun(EstimatorRun):
    """The newest sample per trial (:class:`PoseTrack`)."""

    def __init__(self, setup: EstimatorSetup) -> None:
        """Start from the setup's pose."""
        super().__init__(setup)
        self.track = PoseTrack(self.log, setup.pose0, setup.t0)
        self.counters["not_news"] = np.zeros(self.T, dtype=int)

    def heading(self, stamp: float, meas: Measurement, rows: FloatArray) -> FloatArray:
        """The heading the sample gives ``(T,)`` (rows outside ``rows`` unused)."""
        if meas.yaw is None:
            raise ValueError("orientation needs the zb body's yaw")
        return np.asarray(meas.yaw, dtype=float)

    def update(self, stamp: float, meas: Measurement) -> None:
        """Fuse the sample where it is the trial's newest (an older one is counted, not used)."""
        got = meas.got(self.T)
        rows = self.track.fresh(stamp, got)
        self.counters["not_news"] += got & ~rows
        if not rows.any():
            return
        th = self.heading(stamp, meas, rows)
        prior = self.track.heading_at(stamp)
        th = prior + np.angle(np.exp(1j * (th - prior)))  # unwrapped next to the prior
        xy = centroid(np.asarray(meas.zb, dtype=float), th, self.l)
        self.track.set(stamp, rows, np.column_stack((xy, th)))
        self.counters["fused"] += rows

    def query(self, t: float) -> Tuple[FloatArray, Optional[FloatArray]]:
        """The newest pose moved to ``t``; no covariance."""
        return self.track.at(t), None


class Orientation(Estimator):
    """The ``zb`` body's yaw (the executor's ``orientation`` heading source)."""

    name = "orientation"
    title = "orientation (zb yaw)"
    parameters = (HISTORY,)
    takes = Takes(yaw=True)

    def start(self, setup: EstimatorSetup) -> EstimatorRun:
        """A fresh run."""
        return OrientationRun(setup)
