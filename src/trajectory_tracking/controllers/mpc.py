"""``mpc``: linear time-varying MPC over a short horizon, the velocity limits as constraints (OSQP).

The unicycle (2.1) linearised about the reference posture
(:func:`~trajectory_tracking.controllers.base.reference_posture`: centroid ``(x_r, y_r)``,
heading ``θ_r``, feed-forward ``(v_r, w_r)``), discretised with the MPC step ``Δ``:

    x̃[i+1] = A_i x̃[i] + B_i ũ[i],   A_i = I + Δ [[0, 0, −v_r sin θ_r], [0, 0, v_r cos θ_r], [0, 0, 0]],
    B_i = Δ [[cos θ_r, 0], [sin θ_r, 0], [0, 1]],

with ``x̃ = (x − x_r, y − y_r, θ − θ_r)`` and ``ũ = (v − v_r, w − w_r)``. Over ``N`` steps it
minimises ``Σ_{i=1..N} x̃ᵀ Q x̃ + Σ_{i=0..N-1} ũᵀ R ũ`` subject to ``|v_r + ṽ| ≤ v_max`` and
``|w_r + w̃| ≤ w_max``: condensed, a QP in ``ũ`` with box constraints, ``H`` and the box the same
for every trial (the linearisation is about the reference), only the linear term differs. The QP
is solved by OSQP; where the unconstrained minimiser ``−H⁻¹ f`` already lies in the box it is
the QP's solution (a convex QP) and OSQP is skipped (``always_osqp = 0``). The first input is
applied (receding horizon), clamped. Tuning (Bryson's rule on the same budget as (2.18)): ``Q``
weighs position by ``1 / m²`` and heading by ``1 / (0.5 rad)²``, ``R`` the velocities by the
inverse squares of the budget ``min(v_max, ℓ w_max) − v_r,max`` and of ``w_max − w_r,max``.
"""

from __future__ import annotations

from typing import Any, Dict, Optional, Tuple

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

__all__ = ["BoxQpSolver", "Mpc", "condensed_qp", "solve_box_qp"]

FloatArray = np.ndarray

HEADING_SCALE_RAD = 0.5
"""Heading error [rad] weighted like ``m`` of position (Bryson's rule)."""

OSQP_SETTINGS = {"verbose": False, "eps_abs": 1e-7, "eps_rel": 1e-7, "max_iter": 20000}
"""OSQP settings (tight: the QP is small; no polishing, which prints even when not verbose)."""


def condensed_qp(th_r: FloatArray, v_r: FloatArray, dt: float, q: Tuple[float, float, float],
                 r: Tuple[float, float]) -> Tuple[FloatArray, FloatArray]:
    """The condensed QP of the LTV model over the horizon: ``H`` and ``F`` with ``f = F x̃0``.

    Vectorized over leading dimensions (one horizon per step of a run).

    Args:
        th_r: reference heading θ_r at the horizon's steps ``0..N−1`` [rad], ``(..., N)``.
        v_r: feed-forward ``v_r`` [m/s], ``(..., N)``.
        dt: MPC step Δ [s].
        q: the diagonal of ``Q`` (x, y, θ), on ``x̃[1..N]``.
        r: the diagonal of ``R`` (v, w), on ``ũ[0..N−1]``.

    Returns:
        ``(H, F)``, ``(..., 2N, 2N)`` and ``(..., 2N, 3)``: the cost is ``½ ũᵀ H ũ + x̃0ᵀ Fᵀ ũ`` (+ const).
    """
    th_r = np.asarray(th_r, dtype=float)
    v_r = np.asarray(v_r, dtype=float)
    lead, N = th_r.shape[:-1], th_r.shape[-1]
    A = np.zeros((*lead, N, 3, 3))
    A[..., 0, 0] = A[..., 1, 1] = A[..., 2, 2] = 1.0
    A[..., 0, 2] = -dt * v_r * np.sin(th_r)
    A[..., 1, 2] = dt * v_r * np.cos(th_r)
    B = np.zeros((*lead, N, 3, 2))
    B[..., 0, 0] = dt * np.cos(th_r)
    B[..., 1, 0] = dt * np.sin(th_r)
    B[..., 2, 1] = dt
    Phi = np.zeros((*lead, N, 3, 3))  # x̃[i+1] = Phi[i] x̃0 + Σ_j Gam[i, j] ũ[j]
    Gam = np.zeros((*lead, N, 3, N, 2))
    P = np.broadcast_to(np.eye(3), (*lead, 3, 3))
    for i in range(N):
        P = A[..., i, :, :] @ P
        Phi[..., i, :, :] = P
        Gam[..., i, :, i, :] = B[..., i, :, :]
        if i > 0:  # ũ[j], j < i: through A_i
            Gam[..., i, :, :i, :] = np.einsum("...ab,...bjc->...ajc", A[..., i, :, :],
                                              Gam[..., i - 1, :, :i, :])
    G2 = Gam.reshape(*lead, 3 * N, 2 * N)
    Qd = np.tile(np.asarray(q, dtype=float), N)
    Rd = np.tile(np.asarray(r, dtype=float), N)
    GtQ = np.swapaxes(G2, -1, -2) * Qd
    H = 2.0 * GtQ @ G2 + 2.0 * np.diag(Rd)
    F = 2.0 * GtQ @ Phi.reshape(*lead, 3 * N, 3)
    return 0.5 * (H + np.swapaxes(H, -1, -2)), F


class BoxQpSolver:
    """OSQP for ``min ½ uᵀ H u + fᵀ u`` s.t. ``lo ≤ u ≤ hi``, a batch of ``f`` rows sharing ``H``.

    The batch is one block-diagonal problem. One OSQP workspace per batch size, set up once with
    the full upper triangle of ``H`` as its pattern; later calls only update ``P``'s values,
    ``q`` and the bounds, and OSQP warm-starts from the previous solution (what a live robot
    pays per step). A row the solver leaves non-finite gets its unconstrained minimiser
    projected on the box (the final clamp keeps it safe).
    """

    def __init__(self) -> None:
        """No workspace yet; OSQP and scipy's sparse matrices imported now, when there are.

        The import costs 0.2-0.3 s on the development machine: paid when the run is made (the
        executor: at the trajectory's installation), not in the first step that needs a solve,
        which would be a 120 Hz tick stalled for that long (measured in the executor loop
        benchmark, ``bench/bench_loop.py``). Without OSQP the run still starts, and a solve fails
        as before.
        """
        self._probs: Dict[Tuple[int, int], Any] = {}
        try:
            import osqp  # noqa: F401
            from scipy import sparse  # noqa: F401
        except ImportError:
            pass

    def solve(self, H: FloatArray, f: FloatArray, lo: FloatArray, hi: FloatArray) -> FloatArray:
        """The minimisers, ``(B, n)`` for ``f`` of shape ``(B, n)``, ``H`` ``(n, n)``, bounds ``(n,)``."""
        import osqp
        from scipy import sparse

        B, n = f.shape
        cols, rows = np.triu_indices(n)  # (row <= col): column-major order of the upper triangle
        order = np.lexsort((cols, rows))
        r_i, c_i = cols[order], rows[order]  # for column j, rows 0..j
        px = np.tile(H[r_i, c_i], B)
        q, lo_b, hi_b = f.reshape(-1), np.tile(lo, B), np.tile(hi, B)
        prob = self._probs.get((B, n))
        if prob is None:
            off = (np.arange(B) * n)[:, None]
            P = sparse.csc_matrix((px, ((r_i[None, :] + off).ravel(), (c_i[None, :] + off).ravel())),
                                  shape=(B * n, B * n))
            prob = osqp.OSQP()
            prob.setup(P, q, sparse.identity(B * n, format="csc"), lo_b, hi_b, **OSQP_SETTINGS)
            self._probs[(B, n)] = prob
        else:
            prob.update(q=q, l=lo_b, u=hi_b, Px=px)
        # OSQP >= 1.0 warns unless told not to raise; a failed solve is caught below either way
        res = prob.solve(raise_error=False) if _osqp_major(osqp) >= 1 else prob.solve()
        x = np.asarray(res.x, dtype=float).reshape(B, n) if res.x is not None else np.full((B, n), np.nan)
        bad = ~np.all(np.isfinite(x), axis=1)
        if bad.any():
            x[bad] = np.clip(-np.linalg.solve(H, f[bad].T).T, lo, hi)
        return np.clip(x, lo, hi)


def _osqp_major(osqp: Any) -> int:
    try:
        return int(str(osqp.__version__).split(".")[0])
    except (AttributeError, ValueError):
        return 0


def solve_box_qp(H: FloatArray, f: FloatArray, lo: FloatArray, hi: FloatArray) -> FloatArray:
    """One :class:`BoxQpSolver` solve without a kept workspace (``(B, n)`` minimisers)."""
    return BoxQpSolver().solve(H, f, lo, hi)


class _Run(ControllerRun):
    def __init__(self, setup: RunSetup) -> None:
        assert setup.limits is not None
        p = setup.params
        self.l, self.limits, self.S = setup.l, setup.limits, setup.S
        self.N = int(p["horizon_steps"])
        self.dt = float(p["horizon_s"]) / self.N
        self.stride = max(1, round(self.dt / setup.h))
        self.q = (p["q_xy"], p["q_xy"], p["q_theta"])
        self.r = (p["r_v"], p["r_w"])
        self.always = bool(p["always_osqp"])
        self.post = reference_posture(setup.ref, setup.l, reference_heading(setup.ref))
        self.qp_solves = 0
        self.qp_rows = 0
        self.qp = BoxQpSolver()
        # the horizon of every step: the QP depends on the reference only, the same for all trials
        idx = np.minimum(np.arange(self.S)[:, None] + self.stride * np.arange(self.N)[None, :], self.S - 1)
        self.pv, self.pw = self.post.v[idx], self.post.w[idx]
        self.H, self.F = condensed_qp(self.post.theta[idx], self.pv, self.dt, self.q, self.r)
        self.K = np.linalg.solve(self.H, self.F)  # H⁻¹ F: the unconstrained minimiser is −K x̃0

    def step(self, ref: RefSample, est: Estimate) -> Tuple[FloatArray, FloatArray]:
        s, l, th = ref.s, self.l, est.theta  # noqa: E741
        self.theta_hat = th
        pv, pw, H, F = self.pv[s], self.pw[s], self.H[s], self.F[s]
        xc, yc = est.xb - l * np.cos(th), est.yb - l * np.sin(th)  # the centroid (2.2)
        x0 = np.stack((xc - self.post.x[s], yc - self.post.y[s], model.wrap_angle(th - self.post.theta[s])),
                      axis=-1)
        lo = np.empty(2 * self.N)
        hi = np.empty(2 * self.N)
        lo[0::2], hi[0::2] = -self.limits.v_max - pv, self.limits.v_max - pv  # |v_r + ṽ| ≤ v_max
        lo[1::2], hi[1::2] = -self.limits.w_max - pw, self.limits.w_max - pw  # |w_r + w̃| ≤ w_max
        u = -np.atleast_2d(x0) @ self.K[s].T  # the unconstrained minimiser −H⁻¹ F x̃0
        out = np.any((u < lo) | (u > hi), axis=1) if not self.always else np.ones(len(u), dtype=bool)
        if out.any():
            u[out] = self.qp.solve(H, np.atleast_2d(x0)[out] @ F.T, lo, hi)
            self.qp_solves += 1
            self.qp_rows += int(out.sum())
        v = pv[0] + u[:, 0]
        w = pw[0] + u[:, 1]
        return clamp_to_limits(v.reshape(np.shape(th)), w.reshape(np.shape(th)), self.limits)


class Mpc(Controller):
    """LTV MPC with the velocity limits as constraints (OSQP), clamped to the limits."""

    name = "mpc"
    title = "LTV MPC"
    parameters = (
        Param("horizon_steps", "-", 10, 1, 100, "steps N of the horizon", integer=True),
        Param("horizon_s", "s", 1.0, 0.0, float("inf"), "horizon length N Δ", low_open=True),
        Param("q_xy", "1/m^2", 100.0, 0.0, float("inf"), "weight of the position error", low_open=True),
        Param("q_theta", "1/rad^2", 1.0 / HEADING_SCALE_RAD ** 2, 0.0, float("inf"),
              "weight of the heading error"),
        Param("r_v", "s^2/m^2", 100.0, 0.0, float("inf"), "weight of ṽ", low_open=True),
        Param("r_w", "s^2/rad^2", 1.0, 0.0, float("inf"), "weight of w̃", low_open=True),
        Param("always_osqp", "-", 0, 0, 1, "1: OSQP at every step, even when the box is inactive",
              integer=True),
    )
    measures = Measures(heading="estimate")
    a_priori_v = "limits"
    needs_limits = True
    baseline = True

    def tune(self, limits: model.RobotLimits, v_r_max: float, v_r_mean: float) -> Dict[str, float]:
        """Bryson's rule on the (2.18) budget (see the module's docstring)."""
        m = tune_feedback(limits, v_r_max)["m"]
        v_b = max(min(limits.v_max, limits.l * limits.w_max) - v_r_max, 1e-6)
        w_b = max(limits.w_max - v_r_max / limits.l, 0.1 * limits.w_max)
        return {"q_xy": 1.0 / (m * m), "q_theta": 1.0 / HEADING_SCALE_RAD ** 2, "r_v": 1.0 / (v_b * v_b),
                "r_w": 1.0 / (w_b * w_b)}

    def start(self, setup: RunSetup) -> ControllerRun:
        """A run: every step's QP built up front, one OSQP call per step for the trials that need it."""
        return _Run(setup)


def osqp_available() -> Optional[str]:
    """None when OSQP imports, else why not (the MPC needs it)."""
    try:
        import osqp  # noqa: F401
        from scipy import sparse  # noqa: F401
    except ImportError as exc:
        return str(exc)
    return None

