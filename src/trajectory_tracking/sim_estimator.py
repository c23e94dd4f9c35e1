"""The simulator's motion capture fed to a registered estimator (``simulate(estimator=NAME)``).

See :class:`EstimatorFeed`; the estimators are :mod:`trajectory_tracking.estimators`.
"""

from __future__ import annotations

from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from trajectory_tracking.estimators.base import Measurement
from trajectory_tracking.sim_measure import History

__all__ = ["EstimatorFeed"]

FloatArray = np.ndarray


class EstimatorFeed:
    """A registered estimator (:mod:`trajectory_tracking.estimators`) fed the simulated motion capture.

    The whole pose is measured late: at step ``s`` a trial's newest sample is the frame of step
    ``s − d`` (``d`` its group's delay [steps]), stamped with that step's time, lost where the
    pose drops say so; the estimator gets every command (after the clamp). One estimator run
    per distinct delay (its stamps are one time for all its trials). What the controller is given
    is the estimator's pose at ``s`` (its base point (2.2) and heading), recorded with the
    heading's variance where the estimator has a covariance.

    Motion-capture noise (``pose_noise``: ``σ_p`` [m], ``σ_yaw`` [rad]): Gaussian, independent on
    each body's position and on the yaw, drawn per frame for all trials at once from
    ``noise_rng`` (so a trial's draws depend on how many trials run; none when both are 0).
    """

    def __init__(self, name: str, params: Optional[Dict[str, float]], S: int, T: int, delays: FloatArray,
                 pose0: FloatArray, h: float, l: float, n_v_bar: FloatArray, n_w_bar: FloatArray,  # noqa: E741
                 received: Optional[FloatArray], pose_noise: Tuple[float, float] = (0.0, 0.0),
                 noise_rng: Optional[np.random.Generator] = None) -> None:
        """Start one run per distinct delay; ``received`` ``(S, T)`` bool (None: no drops)."""
        from trajectory_tracking.estimators import registry as est_registry
        from trajectory_tracking.estimators.base import EstimatorSetup

        self.est = est_registry.get(name)
        given = dict(params or {})
        if "noise_step_s" in {p.name for p in self.est.parameters} and "noise_step_s" not in given:
            given["noise_step_s"] = h  # the simulator draws one actuation noise per step (3.1)
        resolved = self.est.resolve(given)
        self.params = resolved
        self.h = h
        self.l = l
        self.received = received
        self.dly = np.asarray(delays, dtype=int)
        self.parts: List[Tuple[int, FloatArray, Any]] = []
        for d in sorted(set(int(x) for x in self.dly)):
            rows = np.nonzero(self.dly == d)[0]
            setup = EstimatorSetup(T=len(rows), l=l, pose0=pose0[rows], t0=0.0, n_v_bar=n_v_bar[rows],
                                   n_w_bar=n_w_bar[rows], params=resolved)
            self.parts.append((d, rows, self.est.start(setup)))
        self.sigma_p, self.sigma_yaw = float(pose_noise[0]), float(pose_noise[1])
        self.noisy = self.sigma_p > 0 or self.sigma_yaw > 0
        self.rng = noise_rng if noise_rng is not None else np.random.default_rng()
        if self.noisy:  # the frames as measured, (S, T, 5): zb, zc, yaw (filled as the run goes)
            self.frames = np.empty((S, T, 5))
        self.theta = np.empty((S, T))
        self.var_theta = np.full((S, T), np.nan)
        self.pos_err = np.empty((S, T))

    def measure(self, s: int, hist: History) -> Tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """The estimate ``(x_b, y_b, θ̂, received)`` at step ``s`` (the buffers up to step ``s``)."""
        T = hist.zb.shape[1]
        if self.noisy:
            f = self.frames[s]
            f[:, 0:2] = hist.zb[s] + self.sigma_p * self.rng.standard_normal((T, 2))
            f[:, 2:4] = hist.zc[s] + self.sigma_p * self.rng.standard_normal((T, 2))
            f[:, 4] = hist.th[s] + self.sigma_yaw * self.rng.standard_normal(T)
        xb, yb, th = np.empty(T), np.empty(T), np.empty(T)
        got = np.zeros(T, dtype=bool)
        for d, rows, run in self.parts:
            k = s - d
            if k >= 1:
                mask = None if self.received is None else self.received[k, rows]
                if self.noisy:
                    f = self.frames[k, rows]
                    meas = Measurement(zb=f[:, 0:2], zc=f[:, 2:4], yaw=f[:, 4], mask=mask)
                else:
                    meas = Measurement(zb=hist.zb[k, rows], yaw=hist.th[k, rows], zc=hist.zc[k, rows],
                                       mask=mask)
                run.update(k * self.h, meas)
                got[rows] = True if mask is None else mask
            mean, cov = run.query(s * self.h)
            xb[rows] = mean[:, 0] + self.l * np.cos(mean[:, 2])
            yb[rows] = mean[:, 1] + self.l * np.sin(mean[:, 2])
            th[rows] = mean[:, 2]
            if cov is not None:
                self.var_theta[s, rows] = cov[:, 2, 2]
        self.theta[s] = th
        self.pos_err[s] = np.hypot(xb - hist.zb[s, :, 0], yb - hist.zb[s, :, 1])
        return xb, yb, th, got

    def command(self, s: int, v: FloatArray, w: FloatArray) -> None:
        """The command applied over step ``s`` (after the clamp)."""
        for _, rows, run in self.parts:
            run.command(s * self.h, v[rows], w[rows])

    def counters(self) -> Dict[str, FloatArray]:
        """Each counter of the runs, ``(T,)``."""
        out: Dict[str, FloatArray] = {}
        for _, rows, run in self.parts:
            for k, c in run.counters.items():
                out.setdefault(k, np.zeros(len(self.dly), dtype=int))[rows] = c
        return out
