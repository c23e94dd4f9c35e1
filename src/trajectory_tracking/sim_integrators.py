"""Integrators of the robot (2.1) for the offline simulator, and their discretisation allowance.

See :mod:`trajectory_tracking.simulation` for what each integrator is and how the allowance
enters the comparison of the simulated error with the continuous-time bounds.
"""

from __future__ import annotations

import math
from typing import Optional, Tuple

import numpy as np

from trajectory_tracking import model
from trajectory_tracking.errors import require

__all__ = ["ALLOWANCE_FORMULA", "INTEGRATORS", "INTEGRATOR_NAMES", "discretisation_allowance",
           "integrate_step", "integrate_step_trig", "step_remainder_bound"]

INTEGRATORS = ("euler", "euler_base", "rk4")
"""Integrator names accepted by :func:`simulate` (``euler_base`` is the thesis' own update)."""
ALLOWANCE_FORMULA = {
    "euler": "Σ ℓ (h w)²/2",
    "euler_base": "0",
    "rk4": "Σ ℓ (h w)²/2 + |v w| h²/2 + |v| w⁴ h⁵/2880",
}
"""Per integrator, the accumulated remainder bound of :func:`discretisation_allowance` (text)."""

INTEGRATOR_NAMES = {"euler": "Euler", "euler_base": "base-point Euler", "rk4": "RK4"}
"""Per integrator, its name in prose."""

FloatArray = np.ndarray
Trig = Tuple[FloatArray, FloatArray]
"""``(cos θ, sin θ)``."""


def integrate_step(integrator: str, xc: FloatArray, yc: FloatArray, th: FloatArray, v: FloatArray,
          w: FloatArray, h: float, l: float) -> Tuple[FloatArray, FloatArray, FloatArray]:  # noqa: E741
    """One step of the kinematics (2.1) with ``(v, w)`` held over the step.

    Args:
        integrator: ``"euler"`` (centroid form (2.1)), ``"euler_base"`` (base-point form (2.3))
            or ``"rk4"``.
        xc: centroid x [m], ``(T,)``.
        yc: centroid y [m], ``(T,)``.
        th: heading [rad], ``(T,)``.
        v: executed linear velocity [m/s], ``(T,)``.
        w: executed angular velocity [rad/s], ``(T,)``.
        h: step [s].
        l: base-point offset [m].

    Returns:
        The next ``(xc, yc, θ)``.
    """
    xc_n, yc_n, th_n, _ = integrate_step_trig(integrator, xc, yc, th, v, w, h, l)
    return xc_n, yc_n, th_n


def integrate_step_trig(integrator: str, xc: FloatArray, yc: FloatArray, th: FloatArray, v: FloatArray,
                        w: FloatArray, h: float, l: float,  # noqa: E741
                        trig: Optional[Trig] = None,
                        ) -> Tuple[FloatArray, FloatArray, FloatArray, Optional[Trig]]:
    """:func:`integrate_step` with the cosine and sine of the heading passed in and out.

    ``trig``: ``(cos θ, sin θ)`` when the caller has them (the simulator's base point needs them
    too), else computed here. Returns the next ``(xc, yc, θ)`` and ``(cos θ', sin θ')`` of the next
    heading when the step computed them (``euler_base``, ``rk4``), else None: the same numbers
    as computing them again, once.
    """
    c, s = (np.cos(th), np.sin(th)) if trig is None else trig
    if integrator == "euler":  # x[t+1] = x[t] + h f(x[t], u[t]) on (2.1)
        return xc + h * v * c, yc + h * v * s, th + h * w, None
    if integrator == "euler_base":  # z_b[t+1] = z_b[t] + h J(θ[t]) u[t] (2.3), θ[t+1] = θ[t] + h w
        xb = xc + l * c + h * (v * c - l * w * s)
        yb = yc + l * s + h * (v * s + l * w * c)
        th2 = th + h * w
        c2, s2 = np.cos(th2), np.sin(th2)
        return xb - l * c2, yb - l * s2, th2, (c2, s2)
    # rk4 on (2.1): θ is linear in time with (v, w) held, so the stages are explicit
    th_m = th + 0.5 * h * w
    th_e = th + h * w
    cm, sm = np.cos(th_m), np.sin(th_m)
    ce, se = np.cos(th_e), np.sin(th_e)
    return (xc + h * v * (c + 4.0 * cm + ce) / 6.0, yc + h * v * (s + 4.0 * sm + se) / 6.0, th_e, (ce, se))


def step_remainder_bound(integrator: str, v: FloatArray, w: FloatArray, h: float,
                         l: float) -> FloatArray:  # noqa: E741
    """Bound [m] on one step's base-point remainder ``‖Δz_b − h J(θ) [v, w]ᵀ‖`` (2.3).

    With ``(v, w)`` held over the step the base point moves, exactly, by
    ``R(θ) [v, ℓ w]ᵀ ∫₀ʰ e^{i w τ} dτ`` (complex notation); the Euler step of (2.3) is
    ``h R(θ) [v, ℓ w]ᵀ``. Per integrator:

    - ``euler`` (centroid (2.1)): the centroid moves by the chord ``h v e^{iθ}`` and the base
      point by ``ℓ (e^{i(θ + h w)} − e^{iθ})``, so ``‖r‖ = ℓ |e^{i h w} − 1 − i h w| ≤ ℓ (h w)² / 2``;
    - ``euler_base``: the Euler step of (2.3) itself, ``r = 0``;
    - ``rk4``: the centroid term is Simpson's rule for the arc ``v ∫ e^{i(θ + w τ)} dτ``, whose
      distance from the chord is ``≤ |v w| h² / 2`` and whose quadrature error is
      ``≤ |v| w⁴ h⁵ / 2880``, plus the base-point term ``ℓ (h w)² / 2`` of ``euler``.

    Args:
        integrator: one of :data:`INTEGRATORS`.
        v: executed linear velocity [m/s], any shape.
        w: executed angular velocity [rad/s], same shape.
        h: step [s].
        l: base-point offset ℓ [m].

    Returns:
        The per-step bound [m], the shape of ``v``.

    Raises:
        ParameterError: an unknown ``integrator``, ``h`` not finite and ``> 0``, or a bad ``l``.
    """
    require(integrator in INTEGRATORS, "integrator",
            f"must be one of {', '.join(INTEGRATORS)}, got {integrator!r}")
    require(math.isfinite(h) and h > 0.0, "h", f"must be > 0, got {h!r}")
    model.check_l(l)
    v = np.asarray(v, dtype=float)
    w = np.asarray(w, dtype=float)
    if integrator == "euler_base":
        return np.zeros(np.broadcast(v, w).shape)
    r = l * (h * w) ** 2 / 2.0
    if integrator == "rk4":
        av, aw = np.abs(v), np.abs(w)
        r = r + av * aw * h * h / 2.0 + av * aw ** 4 * h ** 5 / 2880.0
    return np.asarray(r + 0.0 * v, dtype=float)


def discretisation_allowance(integrator: str, v: FloatArray, w: FloatArray, h: float,
                             l: float, restart: Optional[FloatArray] = None,  # noqa: E741
                             n_v: Optional[FloatArray] = None,
                             n_w: Optional[FloatArray] = None) -> FloatArray:
    """The accumulated remainder bound ``Σ_{j<t} ‖r_j‖`` [m] (:func:`step_remainder_bound`).

    The discrete error is ``e[t+1] = e[t] + h ė[t] − r[t]`` (forward-difference reference,
    ``ė`` the right side of (3.9) at the sample), so ``Σ ‖r‖`` is what the integrator may add
    to an Euler recursion of the error dynamics: the allowance by which the simulated ``‖e‖``
    may cross a continuous-time upper bound ((3.8), (4.14)) without it counting as a violation.

    Args:
        integrator: one of :data:`INTEGRATORS`.
        v: executed linear velocity [m/s], ``(T, S)`` (the last step is not integrated).
        w: executed angular velocity [rad/s], ``(T, S)``.
        h: step [s].
        l: base-point offset ℓ [m].
        restart: ``(T, S)`` bool, samples where the bound restarts from the measured error
            (the intermittent triggers): the sum restarts there.
        n_v: the actuation noise (3.1) on ``v`` [m/s], ``(T, S)``: then ``v`` is the commanded
            velocity and the executed one ``v + n_v`` (summed only where the remainder needs it).
        n_w: the same on ``w`` [rad/s].

    Returns:
        ``(T, S)``: 0 at ``t = 0`` (and at each restart), non-decreasing in between.
    """
    if integrator == "euler_base":  # r = 0: every sum (and every restart of it) is 0
        return step_remainder_bound(integrator, v, w, h, l)
    if n_v is not None:
        v = v + n_v
    if n_w is not None:
        w = w + n_w
    r = step_remainder_bound(integrator, v, w, h, l)
    cum = np.zeros(r.shape)
    cum[:, 1:] = np.cumsum(r[:, :-1], axis=1)
    if restart is not None and np.any(restart):
        S = r.shape[1]
        last = np.maximum.accumulate(np.where(restart, np.arange(S)[None, :], 0), axis=1)
        cum = cum - np.take_along_axis(cum, last, axis=1)
    return cum

