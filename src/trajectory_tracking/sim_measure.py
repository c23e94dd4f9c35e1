"""What the simulated controller measures: its heading source and the pose drops.

The offline simulator (:func:`trajectory_tracking.simulation.simulate`) builds, each step, the
:class:`~trajectory_tracking.controllers.base.Estimate` a controller's
:class:`~trajectory_tracking.controllers.base.Measures` ask for:

- heading ``"true"`` or ``"model"``: the true heading θ (a ``"model"`` controller uses it at its
  triggers only);
- heading ``"estimate"``: the estimate (3.6) from delayed position samples
  (:class:`DelayedHeading`), the true heading when the delay is 0;
- pose drops: a dropped pose leaves the controller with the last received base point (held) and
  that pose's heading dead-reckoned with the commanded ``w`` (:class:`PoseHold`);
- a late requested measurement (a triggered controller, ``request_delay_s`` of ``simulate``): the
  pose measured ``d`` steps before the step it is applied at (:func:`delayed_pose`).
"""

from __future__ import annotations

import math
from typing import Optional, Tuple

import numpy as np

from trajectory_tracking import robust

__all__ = ["HEADING_SOURCES", "DelayedHeading", "History", "PoseHold", "delayed_pose"]

HEADING_SOURCES = ("centroid", "centroid_euler", "base")
"""Positions the heading estimate (3.6) differences (``heading_source`` of ``simulate``)."""

_TINY = 1e-12

FloatArray = np.ndarray


class History:
    """The time-major buffers of a run, ``(S, T, ...)``, which the delayed estimate reads."""

    def __init__(self, S: int, T: int, record_heading: bool) -> None:
        """Allocate the buffers (``theta_hat`` only when ``record_heading``)."""
        self.zb = np.empty((S, T, 2))
        self.zc = np.empty((S, T, 2))
        self.th = np.empty((S, T))
        self.v = np.empty((S, T))
        self.w = np.empty((S, T))
        self.nv = np.empty((S, T))
        self.nw = np.empty((S, T))
        self.e = np.empty((S, T))
        self.trig = np.zeros((S, T), dtype=bool)
        self.thh: Optional[FloatArray] = np.empty((S, T)) if record_heading else None


class DelayedHeading:
    """The heading estimate (3.6) from centroid (or base-point) samples delayed by ``d`` steps.

    At step ``t`` the newest position sample is ``p[t − d]``; the pair ``(p[t−d−1], p[t−d])``
    gives ``θ[t−d−1]`` and the commanded turn ``h Σ_{i=t−d−1}^{t−1} w[i]`` is added (3.6). Before
    a pair exists, and where the direction is undefined (``v = 0``), the estimate is the previous
    one dead-reckoned with the commanded ``w`` (from ``θ(0)``). With ``d = 0`` the true heading
    (``θ_e = 0``, the thesis' code). See :mod:`trajectory_tracking.simulation` for the readings.
    """

    def __init__(self, S: int, T: int, delays: FloatArray, th0: float, h: float, l: float,  # noqa: E741
                 source: str) -> None:
        """Set up for ``T`` trials with per-trial delays ``delays`` [steps]."""
        self.wcum = np.zeros((S + 1, T))  # h Σ_{i<s} w[i]
        self.dly = delays
        self.th0 = th0
        self.h = h
        self.l = l
        self.source = source
        self.rows = np.nonzero(np.asarray(delays) > 0)[0]  # the trials with a delay: the others get θ
        self.T = T
        # one delay d > 0 for every trial: the pair is one row of the buffers (views, no gather)
        d_all = np.unique(np.asarray(delays, dtype=int))
        self.common = int(d_all[0]) if len(d_all) == 1 and d_all[0] > 0 else None
        self.prev: Optional[FloatArray] = None
        self.prev_w: Optional[FloatArray] = None

    def estimate(self, s: int, hist: History, th: FloatArray) -> FloatArray:
        """θ̂ at step ``s`` (3.6) from the buffers up to step ``s − 1``; ``th`` the true heading.

        Computed for the delayed trials only (element by element, so the same numbers as over all
        trials); the others get the true heading (no delay: θ_e = 0).
        """
        if self.common is not None:
            return self._estimate_common(s, hist, self.common)
        out = th.copy()
        r = self.rows
        if len(r) == 0:
            return out
        h, l, dly = self.h, self.l, self.dly[r]  # noqa: E741
        dead = np.full(len(r), self.th0) if s == 0 else self.prev[r] + h * self.prev_w[r]  # type: ignore[index]
        j = s - 1 - dly  # the newest pair (p[j], p[j+1] = p[t - d]) gives θ[j]
        ok = j >= 0
        if ok.any():
            jj = np.where(ok, j, 0)
            turn = self.wcum[s, r] - self.wcum[jj, r]
            if self.source == "centroid_euler":
                # a centroid Euler-integrated on its own from the same θ and executed (v, w),
                # (2.1): its chord is h (v + n_v)(cos θ[j], sin θ[j]); atan2(Δy / v, Δx / v)
                # gives θ[j], turned by π where the noise reversed the commanded v
                vj = hist.v[jj, r]
                flip = (vj + hist.nv[jj, r]) * vj < 0.0
                est = np.where(np.abs(vj) > _TINY, hist.th[jj, r] + np.where(flip, math.pi, 0.0) + turn, dead)
            elif self.source == "centroid":  # the thesis' atan2(Δy_c / v, Δx_c / v)
                est = robust.estimate_heading(hist.zc[jj, r], hist.zc[jj + 1, r], hist.v[jj, r], turn, l=0.0,
                                              fallback=dead)
            else:  # base-point chord, corrected by atan2(ℓ w, v)
                est = robust.estimate_heading(hist.zb[jj, r], hist.zb[jj + 1, r], hist.v[jj, r], turn,
                                              w=hist.w[jj, r], l=l, fallback=dead)
            out[r] = np.where(ok, est, dead)
        else:
            out[r] = dead
        return out

    def _estimate_common(self, s: int, hist: History, d: int) -> FloatArray:
        """:meth:`estimate` when every trial has the delay ``d > 0``: the same numbers, on views."""
        h, l = self.h, self.l  # noqa: E741
        dead = np.full(self.T, self.th0) if s == 0 else \
            np.asarray(self.prev + h * self.prev_w)  # type: ignore[operator]
        j = s - 1 - d  # the newest pair (p[j], p[j+1] = p[t - d]) gives θ[j]
        if j < 0:
            return dead
        turn = self.wcum[s] - self.wcum[j]
        if self.source == "centroid_euler":
            vj = hist.v[j]
            flip = (vj + hist.nv[j]) * vj < 0.0
            return np.where(np.abs(vj) > _TINY, hist.th[j] + np.where(flip, math.pi, 0.0) + turn, dead)
        if self.source == "centroid":
            est = robust.estimate_heading(hist.zc[j], hist.zc[j + 1], hist.v[j], turn, l=0.0, fallback=dead)
        else:
            est = robust.estimate_heading(hist.zb[j], hist.zb[j + 1], hist.v[j], turn, w=hist.w[j], l=l,
                                          fallback=dead)
        return np.asarray(est)

    def record(self, s: int, theta_hat: FloatArray, w: FloatArray) -> None:
        """The heading used at step ``s`` and the command ``w`` applied over it (after the clamp)."""
        self.prev = theta_hat
        self.prev_w = w

    def advance(self, s: int, w: FloatArray) -> None:
        """Accumulate the commanded turn of step ``s`` (called for every step but the last)."""
        row = np.multiply(self.h, w, out=self.wcum[s + 1])
        row += self.wcum[s]


class PoseHold:
    """Pose drops: the last received base point, its heading dead-reckoned with the commanded ``w``."""

    def __init__(self, received: FloatArray, h: float) -> None:
        """``received``: ``(S, T)`` bool, the steps at which each trial's pose arrives."""
        self.received = received
        self.h = h
        self.xb = np.zeros(0)
        self.yb = np.zeros(0)
        self.th = np.zeros(0)

    def measure(self, s: int, xb: FloatArray, yb: FloatArray,
                th: FloatArray) -> Tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """The measured ``(x_b, y_b, θ, received)`` at step ``s`` (the first pose always arrives)."""
        got = self.received[s] if s > 0 else np.ones(len(xb), dtype=bool)
        if s == 0:
            self.xb, self.yb, self.th = xb.copy(), yb.copy(), th.copy()
        else:
            self.xb = np.where(got, xb, self.xb)
            self.yb = np.where(got, yb, self.yb)
            self.th = np.where(got, th, self.th)
        return self.xb, self.yb, self.th, got

    def advance(self, w: FloatArray) -> None:
        """Dead-reckon the held heading with the commanded ``w`` over the step."""
        self.th = self.th + self.h * w


def delayed_pose(s: int, hist: History, delays: FloatArray) -> Tuple[FloatArray, FloatArray, FloatArray]:
    """The pose ``(x_b, y_b, θ)`` measured at step ``s − d`` (per trial ``d`` = ``delays``), applied at ``s``.

    Before the start (``s − d < 0``) the robot stood still at its start pose (no command, no
    noise), so the pose of step 0 is the one measured then.
    """
    j = np.maximum(s - np.asarray(delays, dtype=int), 0)
    cols = np.arange(len(j))
    return hist.zb[j, cols, 0], hist.zb[j, cols, 1], hist.th[j, cols]
