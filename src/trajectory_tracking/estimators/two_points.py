"""``two_points``: the heading from the ``zb`` and ``zc`` bodies of one frame, moved to now.

The executor's ``two_points`` heading source (Chapter 4 footnote) as an estimator:
``θ = atan2(y_b − y_c, x_b − x_c)`` at the frame's stamp, then the pose moved to the query time by
the commands (2.1), as :mod:`.orientation` does. No covariance.
"""

from __future__ import annotations

import numpy as np

from trajectory_tracking.estimators.base import Estimator, EstimatorRun, EstimatorSetup, Measurement, Takes
from trajectory_tracking.estimators.orientation import HISTORY, OrientationRun

__all__ = ["TwoPoints"]

FloatArray = np.ndarray


class TwoPointsRun(OrientationRun):
    """:class:`OrientationRun` with the heading of the ``zb``–``zc`` segment."""

    def heading(self, stamp: float, meas: Measurement, rows: FloatArray) -> FloatArray:
        """``atan2(z_b − z_c)`` of the frame."""
        if meas.zc is None:
            raise ValueError("two_points needs the zc body")
        d = np.asarray(meas.zb, dtype=float) - np.asarray(meas.zc, dtype=float)
        return np.arctan2(d[:, 1], d[:, 0])


class TwoPoints(Estimator):
    """The heading of the ``zb``–``zc`` segment of one frame."""

    name = "two_points"
    title = "two points (zb, zc)"
    parameters = (HISTORY,)
    takes = Takes(zc=True)

    def start(self, setup: EstimatorSetup) -> EstimatorRun:
        """A fresh run."""
        return TwoPointsRun(setup)
