"""Continuous state feedback of the thesis, Chapter 2: (2.7)-(2.18) (pure numpy, no ROS).

The control law (2.7) ``[v, w]ᵀ = J(θ)⁻¹ (ż_r + K(e))`` with the saturated gain (2.8) drives
the base-point error ``e = z_r − z_b`` by ``ė = −K(e)`` (2.9). This module also gives the
exact error of that closed loop (2.10), the velocity bounds (2.15) and gain tuning for
hardware limits (2.18). Vectors have shape ``(..., 2)`` and broadcast with ``theta`` of
shape ``(...)``; scalars work too.
"""

from __future__ import annotations

import math
from typing import Any, Optional, Tuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajectory_tracking.errors import TrajectoryTooFastError, require
from trajectory_tracking.model import RobotLimits, check_l, jacobian_inv_apply

__all__ = [
    "DEFAULT_K",
    "admissible_km",
    "check_gains",
    "continuous_control",
    "continuous_control_xy",
    "exact_error_norm",
    "exact_t_star",
    "saturated_gain",
    "tune_gains",
    "velocity_bounds",
]

FloatArray = NDArray[np.float64]

#: Gain ``k`` [1/s] chosen by :func:`tune_gains` when neither ``k`` nor ``m`` is given
#: (the thesis' choice in Experiments 2, 3 and 5): a 1 s time constant in the linear region.
DEFAULT_K = 1.0


def check_gains(k: float, m: float) -> None:
    """Validate the gains of (2.8).

    Args:
        k: gain [1/s], must be finite and ``> 0``.
        m: saturation radius [m], must be finite and ``>= 0``.

    Raises:
        ParameterError: naming ``k`` or ``m``.
    """
    require(bool(np.isfinite(k)) and k > 0.0, "k", f"must be > 0, got {k!r}")
    require(bool(np.isfinite(m)) and m >= 0.0, "m", f"must be >= 0, got {m!r}")


def saturated_gain(e: ArrayLike, k: float, m: float) -> FloatArray:
    """Saturated feedback ``K(e)`` (2.8).

    ``K(e) = k e`` if ``‖e‖ ≤ m``, else ``k m e / ‖e‖``. ``K`` is Lipschitz with constant ``2k``
    (Lemma 1) and ``‖K(e)‖ ≤ k m``. With ``m = 0`` it is identically zero (no feedback).

    Args:
        e: errors [m], shape ``(..., 2)``.
        k: gain [1/s], ``> 0``.
        m: saturation radius [m], ``>= 0``.

    Returns:
        ``K(e)`` [m/s], shape ``(..., 2)``.
    """
    check_gains(k, m)
    ea = np.asarray(e, dtype=float)
    n = np.hypot(ea[..., 0], ea[..., 1])
    return gain_factor(n, k, m)[..., None] * ea


def gain_factor(e_norm: ArrayLike, k: float, m: float) -> FloatArray:
    """The factor ``K(e) / e`` of (2.8): ``k`` if ``‖e‖ ≤ m``, else ``k m / ‖e‖`` (``e_norm`` [m])."""
    n = np.asarray(e_norm, dtype=float)
    sat = n > m
    factor = np.where(sat, m / np.where(sat, n, 1.0), 1.0)
    return k * factor


def continuous_control(
    theta: ArrayLike,
    l: float,  # noqa: E741
    zr_dot: ArrayLike,
    e: ArrayLike,
    k: float,
    m: float,
) -> Tuple[Any, Any]:
    """Continuous state feedback ``[v, w]ᵀ = J(θ)⁻¹ (ż_r + K(e))`` (2.7).

    Uses the closed-form inverse ``J⁻¹ = [[cos θ, sin θ], [−sin θ / l, cos θ / l]]``
    (:func:`trajectory_tracking.model.jacobian_inv_apply`).

    Args:
        theta: heading [rad], shape ``(...)``.
        l: base-point offset [m], ``> 0``.
        zr_dot: reference velocity ``ż_r`` [m/s], shape ``(..., 2)``.
        e: error ``z_r − z_b`` [m], shape ``(..., 2)``.
        k: gain [1/s], ``> 0``.
        m: saturation radius [m], ``>= 0``.

    Returns:
        ``(v, w)`` [m/s, rad/s], each of the broadcast shape ``(...)`` (numpy scalars for
        scalar input).
    """
    u = np.asarray(zr_dot, dtype=float) + saturated_gain(e, k, m)
    v, w = jacobian_inv_apply(theta, l, u[..., 0], u[..., 1])
    return np.asarray(v)[()], np.asarray(w)[()]


def continuous_control_xy(theta: ArrayLike, l: float, zr_dot: ArrayLike, ex: ArrayLike,  # noqa: E741
                          ey: ArrayLike, k: float, m: float,
                          e_norm: Optional[ArrayLike] = None) -> Tuple[Any, Any]:
    """:func:`continuous_control` (2.7) on the error's components ``ex``, ``ey`` [m], shape ``(...)``.

    The same numbers, without stacking the error; ``e_norm``: ``‖e‖`` [m] when the caller has it
    (``np.hypot(ex, ey)``, as :func:`saturated_gain` computes it), else computed here.
    """
    check_gains(k, m)
    x = np.asarray(ex, dtype=float)
    y = np.asarray(ey, dtype=float)
    f = gain_factor(np.hypot(x, y) if e_norm is None else e_norm, k, m)  # K(e) = f e (2.8)
    zd = np.asarray(zr_dot, dtype=float)
    v, w = jacobian_inv_apply(theta, l, zd[..., 0] + f * x, zd[..., 1] + f * y)
    return np.asarray(v)[()], np.asarray(w)[()]


def exact_t_star(e0_norm: ArrayLike, k: float, m: float) -> Any:
    """Time the exact error reaches ``m`` (Lemma 2, (2.10)).

    ``t* = (‖e(0)‖ − m) / (m k)`` if ``‖e(0)‖ > m``, else ``0`` (the error starts in the linear
    region). Reading for ``m = 0``: ``K ≡ 0``, the error never changes, so ``t* = +inf`` when
    ``‖e(0)‖ > 0`` (and ``0`` when ``e(0) = 0``).

    Args:
        e0_norm: ``‖e(0)‖`` [m], ``>= 0``, any shape.
        k: gain [1/s], ``> 0``.
        m: saturation radius [m], ``>= 0``.

    Returns:
        ``t*`` [s], same shape as ``e0_norm``.
    """
    check_gains(k, m)
    e0 = np.asarray(e0_norm, dtype=float)
    require(bool(np.all(e0 >= 0.0)), "e0_norm", f"must be >= 0, got {e0_norm!r}")
    if m == 0.0:
        return np.where(e0 > 0.0, np.inf, 0.0)[()]
    return np.maximum(e0 - m, 0.0)[()] / (m * k)


def exact_error_norm(t: ArrayLike, e0_norm: float, k: float, m: float) -> Any:
    """Exact ``‖e(t)‖`` of the noiseless closed loop ``ė = −K(e)`` (Lemma 2, (2.10)).

    If ``‖e(0)‖ > m``: ``‖e(0)‖ − k m t`` for ``t ≤ t*`` and ``m e^{−k (t − t*)}`` after, with
    ``t* = (‖e(0)‖ − m) / (m k)``; if ``‖e(0)‖ ≤ m``: ``‖e(0)‖ e^{−k t}``.
    Reading for ``m = 0``: ``K ≡ 0`` (no feedback at all), so ``‖e(t)‖ = ‖e(0)‖`` for all ``t``.

    Args:
        t: times [s] since the start, ``>= 0``, any shape.
        e0_norm: ``‖e(0)‖`` [m], ``>= 0``.
        k: gain [1/s], ``> 0``.
        m: saturation radius [m], ``>= 0``.

    Returns:
        ``‖e(t)‖`` [m], shape of ``t``.
    """
    check_gains(k, m)
    require(math.isfinite(e0_norm) and e0_norm >= 0.0, "e0_norm", f"must be >= 0, got {e0_norm!r}")
    ta = np.asarray(t, dtype=float)
    require(bool(np.all(ta >= 0.0)), "t", "must be >= 0")
    if m == 0.0:
        return np.full(ta.shape, float(e0_norm))[()]
    if e0_norm <= m:
        return (e0_norm * np.exp(-k * ta))[()]
    t_star = exact_t_star(e0_norm, k, m)
    lin = e0_norm - k * m * ta
    expo = m * np.exp(-k * np.maximum(ta - t_star, 0.0))
    return np.where(ta <= t_star, lin, expo)[()]


def velocity_bounds(v_r: ArrayLike, e_norm: ArrayLike, k: float, m: float, l: float) -> Tuple[Any, Any]:  # noqa: E741
    """Bounds on the commands of (2.7) (Lemma 3, (2.15)).

    ``|v| ≤ v_r + k min(m, ‖e‖)``, ``|w| ≤ w_r + k min(m, ‖e‖) / l`` with ``w_r = v_r / l``.

    Args:
        v_r: reference speed ``‖ż_r‖`` [m/s], any shape.
        e_norm: ``‖e‖`` [m], any shape (broadcast with ``v_r``).
        k: gain [1/s], ``> 0``.
        m: saturation radius [m], ``>= 0``.
        l: base-point offset [m], ``> 0``.

    Returns:
        ``(v_bound, w_bound)`` [m/s, rad/s].

    Raises:
        ParameterError: bad gains or ``l``, a ``v_r`` that is NaN or negative (a NaN bound would
            compare as "within the limits"), or a negative ``‖e‖``.
    """
    check_gains(k, m)
    check_l(l)
    vr = np.asarray(v_r, dtype=float)
    en = np.asarray(e_norm, dtype=float)
    if not bool(np.all(vr >= 0.0)):  # the message only on failure (an array's repr is slow)
        require(False, "v_r", f"must be >= 0 (not NaN), got {v_r!r}")
    require(not bool(np.any(en < 0.0)), "e_norm", f"must be >= 0, got {e_norm!r}")
    fb = np.minimum(m, en)
    fb *= k
    # v_r + k min(m, ‖e‖), in fb's buffer when it has the broadcast shape
    full = isinstance(fb, np.ndarray) and fb.shape == np.broadcast(fb, vr).shape
    vb = np.add(fb, vr, out=fb) if full else vr + fb
    return vb[()], (vb / l)[()]


def admissible_km(v_max: float, w_max: float, l: float, v_r_max: float) -> float:  # noqa: E741
    """Largest product ``m k`` keeping (2.7) within the limits (Lemma 4, (2.18)).

    ``m k ≤ min(v_max, l w_max) − v_r_max``, with ``v_r_max`` the largest reference speed of the
    trajectory.

    Args:
        v_max: largest ``|v|`` [m/s], ``> 0``.
        w_max: largest ``|w|`` [rad/s], ``> 0``.
        l: base-point offset [m], ``> 0``.
        v_r_max: largest reference speed [m/s], ``>= 0``.

    Returns:
        The right side of (2.18) [m/s], ``> 0``.

    Raises:
        TrajectoryTooFastError: when the right side is ``≤ 0`` (no room for feedback).
        ParameterError: bad limits.
    """
    check_l(l)
    require(math.isfinite(v_max) and v_max > 0.0, "v_max", f"must be > 0, got {v_max!r}")
    require(math.isfinite(w_max) and w_max > 0.0, "w_max", f"must be > 0, got {w_max!r}")
    require(math.isfinite(v_r_max) and v_r_max >= 0.0, "v_r_max", f"must be >= 0, got {v_r_max!r}")
    cap = min(v_max, l * w_max)
    rhs = cap - v_r_max
    if not rhs > 0.0:
        raise TrajectoryTooFastError(
            f"v_r_max: the trajectory is too fast for the robot: (2.18) needs m k <= min(v_max, l w_max)"
            f" - v_r_max = min({v_max:g}, {l:g} * {w_max:g}) - {v_r_max:g} = {cap:g} - {v_r_max:g}"
            f" = {rhs:g} <= 0 m/s; slow the trajectory below {cap:g} m/s"
        )
    return rhs


def tune_gains(
    limits: RobotLimits,
    v_r_max: float,
    m: Optional[float] = None,
    k: Optional[float] = None,
    margin: float = 0.9,
) -> Tuple[float, float]:
    """Pick gains ``(k, m)`` satisfying (2.18) ``m k ≤ min(v_max, l w_max) − v_r_max``.

    Rule: the budget is ``margin · km`` with ``km`` from :func:`admissible_km`.

    - ``m`` given (``> 0``): ``k = budget / m``.
    - ``k`` given: ``m = budget / k``.
    - neither: ``k = DEFAULT_K = 1 /s`` (the thesis' usual choice), ``m = budget / k``; the error
      scale where the law switches from constant-speed approach to exponential decay is then
      ``budget · 1 s``.
    - both: they are checked against (2.18) (without the margin) and returned unchanged.

    Args:
        limits: the robot's limits (``v_max``, ``w_max``, ``l``).
        v_r_max: largest reference speed of the trajectory [m/s].
        m: saturation radius [m], optional.
        k: gain [1/s], optional.
        margin: fraction of the admissible ``m k`` to use, in ``(0, 1]``.

    Returns:
        ``(k, m)``.

    Raises:
        TrajectoryTooFastError: the trajectory leaves no room for feedback.
        ParameterError: bad ``margin``, ``k`` or ``m`` (or both given and violating (2.18)).
    """
    require(math.isfinite(margin) and 0.0 < margin <= 1.0, "margin", f"must be in (0, 1], got {margin!r}")
    km = admissible_km(limits.v_max, limits.w_max, limits.l, v_r_max)
    budget = margin * km
    if k is not None and m is not None:
        check_gains(k, m)
        require(
            m * k <= km * (1.0 + 1e-12),
            "k",
            f"k = {k:g} and m = {m:g} give m k = {m * k:g} > {km:g} allowed by (2.18)",
        )
        return float(k), float(m)
    if m is not None:
        require(math.isfinite(m) and m > 0.0, "m", f"must be > 0 to derive k from it, got {m!r}")
        return budget / m, float(m)
    k_used = DEFAULT_K if k is None else k
    check_gains(k_used, 0.0)
    return float(k_used), budget / k_used
