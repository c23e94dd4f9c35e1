"""``ekf``: an extended Kalman filter on the unicycle (2.1) over late, out-of-order and dropped poses.

State: the centroid ``(x, y)`` [m] and the heading ``θ`` [rad], per trial; covariance ``P``
``(T, 3, 3)``. Vectorized over trials (arrays ``(T, ...)``), so the simulator runs thousands of
filters in one set of numpy operations and the executor runs one (``T = 1``).

Prediction: the commanded ``(v, w)`` in force over each interval (:class:`~.base.CommandLog`),
exact arcs for the mean (:func:`~.base.arc_step`); the Jacobian of an arc with respect to the
state is ``F = [[1, 0, −Δy], [0, 1, Δx], [0, 0, 1]]`` (``Δ`` the arc's chord). Process noise: the
actuation noise (3.1), ``v + n_v``, ``w + n_w`` with ``|n_v| ≤ n̄_v``, ``|n_w| ≤ n̄_w`` uniform
(variance ``n̄²/3``), held ``noise_step_s`` at a time, so an interval ``dt`` adds
``dt · noise_step_s · (σ_v² g gᵀ + σ_w² e₃ e₃ᵀ)``, ``g = (cos θ_m, sin θ_m, 0)`` at mid-arc
(white-noise scaling; exact for ``dt = noise_step_s``); ``σ`` never below the floors
``sigma_v_floor_mps``, ``sigma_w_floor_radps`` (unmodelled effects: the clamp, the integrator).
With ``use_odom`` the robot's odometry twist replaces the commands as the input, with the
odometry's own noise.

Measurements: the ``zb`` position ``z_b = (x, y) + ℓ (cos θ, sin θ)`` (2.2) (``H = [[1, 0, −ℓ sin θ],
[0, 1, ℓ cos θ]]``), with ``use_zc`` also the ``zc`` position (the centroid), with ``use_yaw`` also
the ``zb`` body's yaw (innovation wrapped to ``(−π, π]``); noise ``sigma_position_m``,
``sigma_yaw_rad``; Joseph-form update.

Delays: a sample is fused *at its stamp*. The filter keeps its posterior at each fused stamp for
``history_s``; a sample stamped before newer ones is fused at its place (a node inserted at its
stamp) and the later nodes are re-propagated with the commands and their own samples re-fused
(with the gate decisions they had), so a late sample gives the filter it would have had in order;
a sample older than the history is counted ``too_old`` and not used. The query moves the newest
node to the query time with the commands: the prediction to *now*.

Gate: a sample whose squared Mahalanobis distance ``νᵀ S⁻¹ ν`` exceeds the chi-square quantile
of ``gate_probability`` for the measurement's dimension (2 for ``zb`` alone: 13.8 at 0.999) is
rejected and counted (``rejected_gate``); the covariance is not touched. A trial that missed a
sample (drop, ``mask`` False) counts ``dropped``.

Why it is written out rather than taken from filterpy: filterpy's filters hold one state each
(a Python object per trial, a loop over 10,000 trials per step) and keep no history for
out-of-sequence samples; this one is a few array operations for every trial at once.
"""

from __future__ import annotations

import bisect
import math
from typing import Any, List, Optional, Tuple

import numpy as np

from trajectory_tracking.estimators.base import (
    CommandLog,
    Estimator,
    EstimatorRun,
    EstimatorSetup,
    Measurement,
    Param,
    Takes,
    arcs,
)
from trajectory_tracking.estimators.orientation import HISTORY

__all__ = ["Ekf", "EkfRun", "gate_threshold"]

FloatArray = np.ndarray


def _chi2_cdf(x: float, dof: int) -> float:
    """The chi-square CDF: the regularized lower gamma ``P(dof/2, x/2)`` by its series."""
    if x <= 0.0:
        return 0.0
    a, z = 0.5 * dof, 0.5 * x
    term = math.exp(a * math.log(z) - z - math.lgamma(a + 1.0))
    total = term
    n = 1
    while term > 1e-17 * total and n < 10000:
        term *= z / (a + n)
        total += term
        n += 1
    return min(1.0, total)


def gate_threshold(probability: float, dof: int) -> float:
    """Chi-square quantile of ``probability`` with ``dof`` degrees of freedom (the gate on ``νᵀ S⁻¹ ν``).

    Closed form for 2 degrees of freedom, else bisection on the CDF (standard library only: no
    SciPy import in the executor's loop).
    """
    if dof == 2:
        return -2.0 * math.log(1.0 - probability)
    lo, hi = 0.0, 10.0 * dof + 100.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if _chi2_cdf(mid, dof) < probability:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


class EkfRun(EstimatorRun):
    """One vectorized EKF with its history of fused stamps (see the module's docstring)."""

    def __init__(self, setup: EstimatorSetup) -> None:
        """Start from ``setup.pose0`` with the prior covariance of the parameters."""
        super().__init__(setup)
        p = setup.params
        T = self.T
        self.use_yaw = bool(p["use_yaw"])
        self.use_zc = bool(p["use_zc"])
        self.use_odom = bool(p["use_odom"])
        self.noise_step = float(p["noise_step_s"])
        self.history_s = float(p["history_s"])
        nvb = np.broadcast_to(np.asarray(setup.n_v_bar, dtype=float), (T,))
        nwb = np.broadcast_to(np.asarray(setup.n_w_bar, dtype=float), (T,))
        self.qv = np.maximum(nvb ** 2 / 3.0, p["sigma_v_floor_mps"] ** 2)
        self.qw = np.maximum(nwb ** 2 / 3.0, p["sigma_w_floor_radps"] ** 2)
        if self.use_odom:
            self.qv = np.full(T, p["sigma_odom_v_mps"] ** 2)
            self.qw = np.full(T, p["sigma_odom_w_radps"] ** 2)
            self.odom_log = CommandLog(T, self.log.horizon_s)
        dof = 2 + 2 * self.use_zc + self.use_yaw
        self.gate = gate_threshold(float(p["gate_probability"]), dof)
        r = [p["sigma_position_m"] ** 2] * (2 + 2 * self.use_zc) + [p["sigma_yaw_rad"] ** 2] * self.use_yaw
        self.R = np.diag(r)
        P0 = np.diag([p["sigma0_position_m"] ** 2] * 2 + [p["sigma0_heading_rad"] ** 2])
        self.nt: List[float] = [float(setup.t0)]
        self.nx: List[FloatArray] = [np.array(setup.pose0, dtype=float)]
        self.nP: List[FloatArray] = [np.broadcast_to(P0, (T, 3, 3)).copy()]
        self.nm: List[List[Tuple[Measurement, FloatArray]]] = [[]]
        for k in ("rejected_gate", "too_old", "dropped"):
            self.counters[k] = np.zeros(T, dtype=int)
        self.last_nis = np.zeros(T)

    # ------------------------------------------------------------------ inputs
    def command(self, t: float, v: Any, w: Any) -> None:
        """The command sent at ``t`` (the prediction's input unless ``use_odom``).

        Without samples for half the history the newest node is moved to ``t`` (no sample fused),
        so the commands it needs are never trimmed from the log.
        """
        self.log.add(t, v, w)
        if t - self.nt[-1] > 0.5 * self.history_s:
            x, P = self._predict(self.nx[-1], self.nP[-1], self.nt[-1], t)
            self.nt.append(float(t))
            self.nx.append(x)
            self.nP.append(P)
            self.nm.append([])

    def odom(self, t: float, v: Any, w: Any) -> None:
        """The odometry twist at ``t`` (the prediction's input with ``use_odom``)."""
        if self.use_odom:
            self.odom_log.add(t, v, w)

    def _input(self) -> CommandLog:
        return self.odom_log if self.use_odom else self.log

    # ------------------------------------------------------------------ filter
    def _predict(self, x: FloatArray, P: FloatArray, t0: float, t1: float) -> Tuple[FloatArray, FloatArray]:
        """Mean and covariance moved from ``t0`` to ``t1`` by the input's arcs (2.1).

        All the intervals at once, without a loop over them: the arcs' Jacobians
        ``F_i = I + a_i e₃ᵀ`` (``a_i = (−Δy_i, Δx_i, 0)``) compose to ``I + (Σ a_i) e₃ᵀ``, so
        ``P ← F P Fᵀ + Σ_i F_{i→} Q_i F_{i→}ᵀ`` with ``F_{i→}`` the arcs after interval ``i``,
        which leaves the noise on ``v`` as it is and turns the noise on ``θ`` into
        ``(−(y₁ − y_i), x₁ − x_i, 1)`` (``(x_i, y_i)`` the centroid after interval ``i``).
        """
        segs = self._input().segments(t0, t1)
        if not segs:
            return x, P
        arc = arcs(x, segs)
        x1 = arc.end
        DX, DY = x1[:, 0] - x[:, 0], x1[:, 1] - x[:, 1]
        c, s, dt = arc.cos_mid, arc.sin_mid, arc.dt
        Pc = P.copy()  # F P Fᵀ, F = I + (−ΔY, ΔX, 0) e₃ᵀ: columns then rows
        Pc[:, :, 0] += Pc[:, :, 2] * (-DY)[:, None]
        Pc[:, :, 1] += Pc[:, :, 2] * DX[:, None]
        Pc[:, 0, :] += Pc[:, 2, :] * (-DY)[:, None]
        Pc[:, 1, :] += Pc[:, 2, :] * DX[:, None]
        qv = self.qv * (dt * self.noise_step)  # (n, T)
        qw = self.qw * (dt * self.noise_step)
        ax, ay = -(x1[:, 1] - arc.y), x1[:, 0] - arc.x  # the heading noise of interval i seen at t1
        sxx = np.sum(qv * c * c + qw * ax * ax, axis=0)
        sxy = np.sum(qv * c * s + qw * ax * ay, axis=0)
        syy = np.sum(qv * s * s + qw * ay * ay, axis=0)
        sxt = np.sum(qw * ax, axis=0)
        syt = np.sum(qw * ay, axis=0)
        Pc[:, 0, 0] += sxx
        Pc[:, 0, 1] += sxy
        Pc[:, 1, 0] += sxy
        Pc[:, 1, 1] += syy
        Pc[:, 0, 2] += sxt
        Pc[:, 2, 0] += sxt
        Pc[:, 1, 2] += syt
        Pc[:, 2, 1] += syt
        Pc[:, 2, 2] += np.sum(qw, axis=0)
        return x1, Pc

    def _model(self, x: FloatArray, meas: Measurement) -> Tuple[FloatArray, FloatArray]:
        """Innovation ``(T, m)`` and ``H`` ``(T, m, 3)`` of a sample at the state ``x``."""
        T = self.T
        c, s = np.cos(x[:, 2]), np.sin(x[:, 2])
        zb = np.asarray(meas.zb, dtype=float)
        nu = [zb[:, 0] - (x[:, 0] + self.l * c), zb[:, 1] - (x[:, 1] + self.l * s)]
        rows = [[1.0, 0.0, -self.l * s], [0.0, 1.0, self.l * c]]
        if self.use_zc:
            if meas.zc is None:
                raise ValueError("ekf with use_zc needs the zc body")
            zc = np.asarray(meas.zc, dtype=float)
            nu += [zc[:, 0] - x[:, 0], zc[:, 1] - x[:, 1]]
            rows += [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
        if self.use_yaw:
            if meas.yaw is None:
                raise ValueError("ekf with use_yaw needs the zb body's yaw")
            nu.append(np.angle(np.exp(1j * (np.asarray(meas.yaw, dtype=float) - x[:, 2]))))
            rows.append([0.0, 0.0, 1.0])
        H = np.empty((T, len(rows), 3))
        for i, r in enumerate(rows):
            for j, e in enumerate(r):
                H[:, i, j] = e
        return np.stack(nu, axis=-1), H

    def _fuse(self, x: FloatArray, P: FloatArray, meas: Measurement,
              use: Optional[FloatArray]) -> Tuple[FloatArray, FloatArray, FloatArray]:
        """Fuse a sample: ``use`` the trials to fuse (None: the gate decides). Returns x, P, used."""
        nu, H = self._model(x, meas)
        Ht = H.transpose(0, 2, 1)
        PHt = P @ Ht
        S = H @ PHt + self.R
        Sinv_nu = np.linalg.solve(S, nu[..., None])[..., 0]
        nis = np.einsum("ti,ti->t", nu, Sinv_nu)
        if use is None:
            got = meas.got(self.T)
            ok = got & (nis <= self.gate)
            self.counters["rejected_gate"] += got & ~ok
            self.counters["dropped"] += ~got
            self.counters["fused"] += ok
            self.last_nis = np.where(got, nis, self.last_nis)
            use = ok
        K = np.linalg.solve(S, PHt.transpose(0, 2, 1)).transpose(0, 2, 1)  # P Hᵀ S⁻¹ (S symmetric)
        x_new = x + np.einsum("tij,tj->ti", K, nu)
        A = np.eye(3) - K @ H
        P_new = A @ P @ A.transpose(0, 2, 1) + K @ self.R @ K.transpose(0, 2, 1)  # Joseph form
        return np.where(use[:, None], x_new, x), np.where(use[:, None, None], P_new, P), use

    def update(self, stamp: float, meas: Measurement) -> None:
        """Fuse the sample at its stamp; re-propagate the newer nodes (see the module's docstring)."""
        got = meas.got(self.T)
        if stamp < self.nt[0]:
            self.counters["too_old"] += got
            return
        i = bisect.bisect_right(self.nt, stamp) - 1
        if self.nt[i] != stamp:
            x, P = self._predict(self.nx[i], self.nP[i], self.nt[i], stamp)
            i += 1
            self.nt.insert(i, float(stamp))
            self.nx.insert(i, x)
            self.nP.insert(i, P)
            self.nm.insert(i, [])
        x, P, used = self._fuse(self.nx[i], self.nP[i], meas, None)
        self.nx[i], self.nP[i] = x, P
        self.nm[i].append((meas, used))
        for j in range(i + 1, len(self.nt)):
            x, P = self._predict(self.nx[j - 1], self.nP[j - 1], self.nt[j - 1], self.nt[j])
            for m, u in self.nm[j]:
                x, P, _ = self._fuse(x, P, m, u)
            self.nx[j], self.nP[j] = x, P
        # keep the nodes of the last history_s (and the one before: the start of that window)
        cut = bisect.bisect_right(self.nt, self.nt[-1] - self.history_s) - 1
        if cut > 0:
            del self.nt[:cut], self.nx[:cut], self.nP[:cut], self.nm[:cut]

    def query(self, t: float) -> Tuple[FloatArray, Optional[FloatArray]]:
        """The newest node moved to ``t`` (mean ``(T, 3)``, covariance ``(T, 3, 3)``)."""
        return self._predict(self.nx[-1], self.nP[-1], self.nt[-1], max(t, self.nt[-1]))


class Ekf(Estimator):
    """The vectorized EKF (see the module's docstring)."""

    name = "ekf"
    title = "EKF"
    covariance = True
    parameters = (
        HISTORY,
        Param("sigma_position_m", "m", 0.001, 0.0, 1.0, "motion-capture position noise (1 σ)",
              low_open=True),
        Param("sigma_yaw_rad", "rad", 0.01, 0.0, 3.2, "motion-capture yaw noise (1 σ; use_yaw)",
              low_open=True),
        Param("sigma0_position_m", "m", 0.01, 0.0, 10.0, "prior position uncertainty (1 σ)", low_open=True),
        Param("sigma0_heading_rad", "rad", 0.1, 0.0, 3.2, "prior heading uncertainty (1 σ)", low_open=True),
        Param("sigma_v_floor_mps", "m/s", 0.002, 0.0, 1.0, "floor of the process noise on v (1 σ)"),
        Param("sigma_w_floor_radps", "rad/s", 0.02, 0.0, 10.0, "floor of the process noise on w (1 σ)"),
        Param("noise_step_s", "s", 0.02, 0.0, 1.0, "how long one actuation-noise draw is held (3.1)",
              low_open=True),
        Param("gate_probability", "-", 0.999, 0.5, 1.0, "Mahalanobis gate: chi-square quantile kept",
              low_open=True),
        Param("use_yaw", "-", 0.0, 0.0, 1.0, "1: fuse the zb body's yaw too (full pose)", integer=True),
        Param("use_zc", "-", 0.0, 0.0, 1.0, "1: fuse the zc position too", integer=True),
        Param("use_odom", "-", 0.0, 0.0, 1.0,
              "1: the odometry twist, not the commands, drives the prediction", integer=True),
        Param("sigma_odom_v_mps", "m/s", 0.005, 0.0, 1.0, "odometry noise on v (1 σ; use_odom)",
              low_open=True),
        Param("sigma_odom_w_radps", "rad/s", 0.05, 0.0, 10.0, "odometry noise on w (1 σ; use_odom)",
              low_open=True),
    )
    takes = Takes(odom=True)

    def start(self, setup: EstimatorSetup) -> EstimatorRun:
        """A fresh filter."""
        return EkfRun(setup)
