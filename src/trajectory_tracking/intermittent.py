"""Intermittent (event-triggered) feedback, thesis Chapter 4 (pure numpy, no ROS).

The controller receives the exact state only at trigger instants ``t_k``; in between it runs
the noiseless model (4.1) from that state, giving ``ẑ_b``, ``θ̂`` and ``ê = z_r − ẑ_b``
(4.3)-(4.5). The input is (4.6), (4.8) **(corrected: u inside the inverse)**
``[v, w]ᵀ = J(θ̂)⁻¹ (ż_r + u)`` so that ``ė̂ = −u``, with the minimum-energy ``u`` (4.7) that
drives ``ê(t_f) = 0``. This module gives the bound ``e_upper`` (4.14)/(4.15), the trigger
times (4.18), (4.22)-(4.24), the guaranteed decrease (4.20), Lemma 9's trigger count, the
velocity bounds (4.25) and the communication policy :class:`IntermittentPolicy`.

Readings taken (see each function):

- ``v_r`` is the *largest* reference speed of the trajectory (the conservative choice:
  ``b₂`` grows with ``v_r``), not the instantaneous one.
- After ``t_f`` the input is zero, ``ê`` stays 0 and ``‖e‖ = ‖Δ‖ ≤ η₁ τ + b₂ τ²`` with
  ``τ = t − t_k``: the bound behind (4.24). :meth:`TriggerPlan.e_upper` is (4.14) on
  ``[t_k, t_f]`` and that after; they agree at ``t_f``.
- ``n̄_w = 0`` (no heading drift) makes ``b₂ = 0``: (4.14) is linear and decreasing on
  ``[t_k, t_f]``, its minimum is at ``t_f`` (so (4.18) reads ``t_{k+1} = t_f``, the error is
  guaranteed to shrink to ``p_k ‖e(t_k)‖``), Lemma 8's condition is vacuous (``p_min = 0``),
  (4.20) is unbounded and Lemma 9 becomes geometric. No division by ``b₂ = 0`` happens.
- ``n̄_v = n̄_w = 0`` (``η₁ = 0``) is rejected: (4.16) would give ``t_f = ∞``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional, Tuple, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajectory_tracking.errors import require
from trajectory_tracking.model import check_l

__all__ = [
    "P_CAP",
    "IntermittentPolicy",
    "TriggerPlan",
    "b_coefficients",
    "e_upper",
    "eta1",
    "guaranteed_decrease",
    "next_trigger_case1",
    "next_trigger_case2",
    "optimal_u",
    "p_k",
    "p_min",
    "t_final",
    "triggers_needed",
    "velocity_bounds",
]

FloatArray = NDArray[np.float64]
FloatOrArray = Union[float, FloatArray]

#: Upper cap on ``p_k`` used by the thesis' code: ``p_k = min(p_min + p, 0.99)``.
P_CAP = 0.99

#: Relative slack when rounding Lemma 9's count up, so that e.g. ``3 + 1e-15`` counts as 3.
CEIL_RTOL = 1e-9


def _nonneg(value: float, name: str) -> None:
    require(math.isfinite(value) and value >= 0.0, name, f"must be >= 0, got {value!r}")


def _pos(value: float, name: str) -> None:
    require(math.isfinite(value) and value > 0.0, name, f"must be > 0, got {value!r}")


def _check_e_norm(e_norm: ArrayLike, name: str) -> None:
    e = np.asarray(e_norm, dtype=float)
    if not bool(np.all(np.isfinite(e)) and np.all(e >= 0.0)):  # the message only on failure: repr is slow
        require(False, name, f"must be finite and >= 0, got {e_norm!r}")


def _check_p_k_open(p_k: ArrayLike) -> FloatArray:
    pk = np.asarray(p_k, dtype=float)
    if not bool(np.all((pk > 0.0) & (pk < 1.0))):
        require(False, "p_k", f"must be in (0, 1), got {p_k!r}")
    return pk


def _check_p(p: float) -> None:
    require(math.isfinite(p) and 0.0 <= p < 1.0, "p", f"must be in [0, 1), got {p!r}")


def _check_b2(b2: ArrayLike) -> None:
    if not bool(np.all(np.asarray(b2, dtype=float) >= 0.0)):
        require(False, "b2", f"must be >= 0 (4.15), got {b2!r}")


def eta1(n_v_max: float, n_w_max: float, l: float) -> float:  # noqa: E741
    """``η₁ = sqrt(n̄_v² + l² n̄_w²)``, the bound on ``‖d‖`` (Chapter 4, before (4.16)).

    Args:
        n_v_max: ``n̄_v`` [m/s], ``>= 0``.
        n_w_max: ``n̄_w`` [rad/s], ``>= 0``.
        l: base-point offset [m], ``> 0``.

    Returns:
        ``η₁`` [m/s].
    """
    _nonneg(n_v_max, "n_v_max")
    _nonneg(n_w_max, "n_w_max")
    check_l(l)
    return math.sqrt(n_v_max**2 + l**2 * n_w_max**2)


def p_min(eta1: float, v_r: float, n_w_max: float, e_norm: ArrayLike) -> Any:
    """Smallest ``p_k`` meeting Lemma 8's condition ``t_f ≥ t_k + b₁ / (2 b₂)``.

    With ``o₁ = (η₁ / v_r)(1 + η₁ / (n̄_w ‖e‖))``, ``o₂ = η₁² / (v_r n̄_w ‖e‖)``:
    ``p_min = (−o₁ + sqrt(o₁² + 4 o₂)) / 2`` (the thesis' code). Computed in the equivalent
    cancellation-free form ``2c / (b + sqrt(b² + 4ac))`` of ``a p² + b p − c = 0`` with
    ``a = v_r n̄_w ‖e‖``, ``b = η₁ n̄_w ‖e‖ + η₁²``, ``c = η₁²``, which also covers ``v_r = 0``
    (``p_min = c / b``) and ``‖e‖ = 0`` (``p_min = 1``). Reading for ``n̄_w = 0``: ``0`` (the
    condition is vacuous, see the module docstring).

    Args:
        eta1: ``η₁`` [m/s], ``> 0``.
        v_r: (largest) reference speed [m/s], ``>= 0``.
        n_w_max: ``n̄_w`` [rad/s], ``>= 0``.
        e_norm: ``‖e(t_k)‖`` [m], ``>= 0``, any shape.

    Returns:
        ``p_min`` in ``[0, 1]``, shape of ``e_norm``.
    """
    _pos(eta1, "eta1")
    _nonneg(v_r, "v_r")
    _nonneg(n_w_max, "n_w_max")
    _check_e_norm(e_norm, "e_norm")
    e = np.asarray(e_norm, dtype=float)
    if n_w_max == 0.0:
        return np.zeros(e.shape)[()]
    a = v_r * n_w_max * e
    b = eta1 * n_w_max * e + eta1**2
    c = eta1**2
    return (2.0 * c / (b + np.sqrt(b * b + 4.0 * a * c)))[()]


def p_k(p_min: ArrayLike, p: float) -> Any:
    """``p_k = min(p_min + p, 0.99)`` (the thesis' code, used in (4.16)).

    Args:
        p_min: from :func:`p_min`, any shape.
        p: user margin, in ``[0, 1)`` (0.25 in Experiment 6).

    Returns:
        ``p_k``, shape of ``p_min``.

    Raises:
        ParameterError: ``p`` not in ``[0, 1)``.
    """
    _check_p(p)
    return np.minimum(np.asarray(p_min, dtype=float) + p, P_CAP)[()]


def t_final(t_k: ArrayLike, e_k: ArrayLike, p_k: ArrayLike, eta1: float) -> Any:
    """``t_f = t_k + p_k ‖e(t_k)‖ / η₁`` (4.16).

    Args:
        t_k: trigger time [s].
        e_k: ``‖e(t_k)‖`` [m].
        p_k: in ``[0, 1)``.
        eta1: ``η₁`` [m/s], ``> 0``.

    Returns:
        ``t_f`` [s] (broadcast shape).

    Raises:
        ParameterError: ``η₁ ≤ 0``, ``t_k`` not finite, ``‖e(t_k)‖ < 0`` or ``p_k ∉ [0, 1)`` (NaN included).
    """
    _pos(eta1, "eta1")
    if not bool(np.all(np.isfinite(np.asarray(t_k, dtype=float)))):
        require(False, "t_k", f"must be finite, got {t_k!r}")
    _check_e_norm(e_k, "e_k")
    pk = np.asarray(p_k, dtype=float)
    if not bool(np.all((pk >= 0.0) & (pk < 1.0))):
        require(False, "p_k", f"must be in [0, 1), got {p_k!r}")
    return (np.asarray(t_k, dtype=float) + np.asarray(p_k, dtype=float) * np.asarray(e_k) / eta1)[()]


def optimal_u(e_hat_k: ArrayLike, t: ArrayLike, t_k: ArrayLike, t_f: ArrayLike) -> FloatArray:
    """Minimum-energy input ``u(t) = ê(t_k) / (t_f − t_k)`` for ``t ≤ t_f``, 0 after (4.7).

    Used as ``[v, w]ᵀ = J(θ̂)⁻¹ (ż_r + u)`` (4.6), (4.8) **(corrected: u inside the inverse)**.
    Reading: where ``t_f ≤ t_k`` (nothing to drive, ``‖e(t_k)‖ = 0``) ``u = 0``.

    Args:
        e_hat_k: ``ê(t_k) = e(t_k)`` [m], shape ``(..., 2)``.
        t: current time [s], shape ``(...)``.
        t_k: trigger time [s], shape ``(...)``.
        t_f: ``t_f`` [s], shape ``(...)``.

    Returns:
        ``u`` [m/s], shape ``(..., 2)``.
    """
    e = np.asarray(e_hat_k, dtype=float)
    tt = np.asarray(t, dtype=float)
    tk = np.asarray(t_k, dtype=float)
    tf = np.asarray(t_f, dtype=float)
    span = tf - tk
    active = (span > 0.0) & (tt <= tf)
    scale = np.where(active, 1.0 / np.where(span > 0.0, span, 1.0), 0.0)
    return np.asarray(scale)[..., None] * e


def b_coefficients(eta1: float, p_k: ArrayLike, v_r: float, n_w_max: float) -> Tuple[Any, Any]:
    """``b₁``, ``b₂`` of the bound (4.14) (4.15), with ``t_f`` from (4.16) substituted.

    ``b₁ = ‖e(t_k)‖ / (t_f − t_k) − η₁ = η₁ (1 − p_k) / p_k``,
    ``b₂ = (v_r + ‖e(t_k)‖ / (t_f − t_k)) n̄_w / 2 = (v_r + η₁ / p_k) n̄_w / 2``.

    Args:
        eta1: ``η₁`` [m/s], ``> 0``.
        p_k: in ``(0, 1)``, any shape.
        v_r: (largest) reference speed [m/s], ``>= 0``.
        n_w_max: ``n̄_w`` [rad/s], ``>= 0``.

    Returns:
        ``(b1, b2)`` [m/s, m/s²].
    """
    _pos(eta1, "eta1")
    _nonneg(v_r, "v_r")
    _nonneg(n_w_max, "n_w_max")
    pk = _check_p_k_open(p_k)
    b1 = eta1 * (1.0 - pk) / pk
    b2 = (v_r + eta1 / pk) * n_w_max / 2.0
    return b1[()], np.asarray(b2)[()]


def e_upper(t: ArrayLike, t_k: ArrayLike, e_k: ArrayLike, b1: ArrayLike, b2: ArrayLike) -> Any:
    """``e_upper(t) = ‖e(t_k)‖ − b₁ (t − t_k) + b₂ (t − t_k)²`` (4.14), valid on ``[t_k, t_f]``.

    See :meth:`TriggerPlan.e_upper` for the bound after ``t_f``.

    Args:
        t: times [s] (broadcast).
        t_k: trigger time [s].
        e_k: ``‖e(t_k)‖`` [m].
        b1: from :func:`b_coefficients`.
        b2: from :func:`b_coefficients`.

    Returns:
        The bound [m].
    """
    tau = np.asarray(t, dtype=float) - np.asarray(t_k, dtype=float)
    return (np.asarray(e_k, dtype=float) - np.asarray(b1) * tau + np.asarray(b2) * tau * tau)[()]


def next_trigger_case1(t_k: ArrayLike, b1: ArrayLike, b2: ArrayLike, t_f: Optional[ArrayLike] = None) -> Any:
    """Case 1 (``‖e(t_k)‖ > ε``): ``t_{k+1} = t_k + b₁ / (2 b₂)``, the minimiser of (4.14) (4.18).

    Reading: with ``t_f`` given the result is ``t_k + min(b₁ / (2 b₂), t_f − t_k)``, the
    minimiser of the bound actually in force (it grows after ``t_f``); with ``p_k ≥ p_min``
    (Lemma 8) this is exactly (4.18). Where ``b₂ = 0`` it is ``t_f`` (required then).

    Args:
        t_k: trigger time [s].
        b1: ``b₁``.
        b2: ``b₂`` (``>= 0``).
        t_f: ``t_f`` [s], optional (needed where ``b₂ = 0``).

    Returns:
        ``t_{k+1}`` [s].
    """
    _check_b2(b2)
    tk = np.asarray(t_k, dtype=float)
    b1a = np.asarray(b1, dtype=float)
    b2a = np.asarray(b2, dtype=float)
    pos = b2a > 0.0
    tau = np.where(pos, b1a / (2.0 * np.where(pos, b2a, 1.0)), np.inf)
    if t_f is None:
        require(bool(np.all(pos)), "t_f", "is needed when b2 = 0 (no heading noise)")
        return (tk + tau)[()]
    return (tk + np.minimum(tau, np.asarray(t_f, dtype=float) - tk))[()]


def next_trigger_case2(
    t_k: ArrayLike,
    e_k: ArrayLike,
    epsilon: float,
    eta1: float,
    b1: ArrayLike,
    b2: ArrayLike,
    t_f: ArrayLike,
) -> Any:
    """Case 2 (``‖e(t_k)‖ ≤ ε``): the latest time the bound stays under ``ε`` (4.22)-(4.24).

    ``t_{k+1} = t_k + (b₁ + sqrt(b₁² − 4 b₂ (‖e(t_k)‖ − ε))) / (2 b₂)`` if that is ``≤ t_f``,
    else ``t_k + max((−η₁ + sqrt(η₁² + 4 b₂ ε)) / (2 b₂), t_f − t_k)``. The second root is
    computed as ``2ε / (η₁ + sqrt(η₁² + 4 b₂ ε))`` (same value, defined at ``b₂ = 0``:
    ``ε / η₁``); the first is ``+inf`` where ``b₂ = 0`` (the linear bound never comes back up).

    Args:
        t_k: trigger time [s].
        e_k: ``‖e(t_k)‖ ≤ ε`` [m].
        epsilon: ``ε`` [m], ``> 0``.
        eta1: ``η₁`` [m/s], ``> 0``.
        b1: ``b₁``.
        b2: ``b₂`` (``>= 0``).
        t_f: ``t_f`` [s].

    Returns:
        ``t_{k+1}`` [s].
    """
    _pos(epsilon, "epsilon")
    _pos(eta1, "eta1")
    _check_b2(b2)
    tk = np.asarray(t_k, dtype=float)
    ek = np.asarray(e_k, dtype=float)
    b1a = np.asarray(b1, dtype=float)
    b2a = np.asarray(b2, dtype=float)
    span = np.asarray(t_f, dtype=float) - tk
    pos = b2a > 0.0
    disc = np.maximum(b1a * b1a - 4.0 * b2a * (ek - epsilon), 0.0)  # >= b1² when e_k <= ε
    root = np.where(pos, (b1a + np.sqrt(disc)) / (2.0 * np.where(pos, b2a, 1.0)), np.inf)  # (4.22)
    after = 2.0 * epsilon / (eta1 + np.sqrt(eta1 * eta1 + 4.0 * b2a * epsilon))  # (4.24)
    return (tk + np.where(root <= span, root, np.maximum(after, span)))[()]


def guaranteed_decrease(eta1: float, p_k: ArrayLike, v_r: float, n_w_max: float) -> Any:
    """Guaranteed decrease per trigger ``η₁² (1 − p_k)² / (2 n̄_w (v_r p_k² + η₁ p_k))`` (4.20).

    Equals ``b₁² / (4 b₂)`` of (4.19). Reading for ``n̄_w = 0``: ``+inf`` (the actual decrease
    is then ``(1 − p_k) ‖e(t_k)‖``, see :class:`TriggerPlan`).

    Args:
        eta1: ``η₁`` [m/s], ``> 0``.
        p_k: in ``(0, 1)``.
        v_r: (largest) reference speed [m/s], ``>= 0``.
        n_w_max: ``n̄_w`` [rad/s], ``>= 0``.

    Returns:
        The decrease [m].
    """
    _pos(eta1, "eta1")
    _nonneg(v_r, "v_r")
    _nonneg(n_w_max, "n_w_max")
    pk = _check_p_k_open(p_k)
    if n_w_max == 0.0:
        return np.full(pk.shape, np.inf)[()]
    return (eta1**2 * (1.0 - pk) ** 2 / (2.0 * n_w_max * (v_r * pk * pk + eta1 * pk)))[()]


def triggers_needed(e0: float, epsilon: float, eta1: float, n_w_max: float, v_r: float, p_bar: float) -> int:
    """Triggers after which ``‖e‖ ≤ ε`` for good, given ``p_k ≤ p̄`` (Lemma 9).

    ``N = ceil(2 n̄_w (v_r p̄² + η₁ p̄)(‖e(t₀)‖ − ε) / (η₁² (1 − p̄)²))``, ``0`` if ``e0 ≤ ε``
    (the quotient is rounded up with a relative slack of ``1e-9``). Reading for ``n̄_w = 0``:
    each trigger scales the bound by ``p_k ≤ p̄``, so ``N = ceil(ln(e0 / ε) / ln(1 / p̄))``.

    Args:
        e0: ``‖e(t₀)‖`` [m], ``>= 0``.
        epsilon: ``ε`` [m], ``> 0``.
        eta1: ``η₁`` [m/s], ``> 0``.
        n_w_max: ``n̄_w`` [rad/s], ``>= 0``.
        v_r: (largest) reference speed [m/s], ``>= 0``.
        p_bar: upper bound on every ``p_k``, in ``(0, 1)``.

    Returns:
        ``N``.
    """
    _nonneg(e0, "e0")
    _pos(epsilon, "epsilon")
    _pos(eta1, "eta1")
    _nonneg(n_w_max, "n_w_max")
    _nonneg(v_r, "v_r")
    require(math.isfinite(p_bar) and 0.0 < p_bar < 1.0, "p_bar", f"must be in (0, 1), got {p_bar!r}")
    if e0 <= epsilon:
        return 0
    if n_w_max == 0.0:
        q = math.log(e0 / epsilon) / math.log(1.0 / p_bar)
    else:
        q = 2.0 * n_w_max * (v_r * p_bar**2 + eta1 * p_bar) * (e0 - epsilon) / (eta1**2 * (1.0 - p_bar) ** 2)
    return max(1, math.ceil(q * (1.0 - CEIL_RTOL)))


def velocity_bounds(v_r: ArrayLike, l: float, eta1: float, p_bar: float) -> Tuple[Any, Any]:  # noqa: E741
    """``|v| ≤ v_r + η₁ / p̄``, ``|w| ≤ w_r + η₁ / (l p̄)``, ``w_r = v_r / l`` (Lemma 11, (4.25)).

    Reading: ``‖u‖ = ‖e(t_k)‖ / (t_f − t_k) = η₁ / p_k``, so ``p̄`` here must bound every
    ``p_k`` from *below* (e.g. ``min(p, 0.99)`` for the policy, as ``p_k ≥ min(p, 0.99)``).

    Args:
        v_r: reference speed [m/s], any shape.
        l: base-point offset [m], ``> 0``.
        eta1: ``η₁`` [m/s], ``>= 0``.
        p_bar: lower bound on the ``p_k`` used, in ``(0, 1)``.

    Returns:
        ``(v_bound, w_bound)`` [m/s, rad/s].
    """
    check_l(l)
    _nonneg(eta1, "eta1")
    require(math.isfinite(p_bar) and 0.0 < p_bar < 1.0, "p_bar", f"must be in (0, 1), got {p_bar!r}")
    vb = np.asarray(v_r, dtype=float) + eta1 / p_bar
    return vb[()], (vb / l)[()]


def _piecewise_bound(
    tau: ArrayLike, span: ArrayLike, e_k: ArrayLike, b1: ArrayLike, b2: ArrayLike, eta1: float
) -> Any:
    """(4.14) for ``0 ≤ τ ≤ t_f − t_k``, ``η₁ τ + b₂ τ²`` after (ê = 0 then: ‖e‖ = ‖Δ‖, cf. (4.24))."""
    ta = np.asarray(tau, dtype=float)
    before = e_upper(ta, 0.0, e_k, b1, b2)  # (4.14)
    after = eta1 * ta + np.asarray(b2, dtype=float) * ta * ta
    return np.where(ta <= np.asarray(span, dtype=float), before, after)[()]


@dataclass(frozen=True)
class TriggerPlan:
    """What the policy decided at trigger ``t_k`` (scalars, or arrays for a batch of trials).

    Attributes:
        t_k: trigger time [s].
        e_k: ``‖e(t_k)‖`` [m].
        p_k: ``p_k`` used in (4.16).
        t_f: ``t_f`` [s] (4.16); ``u`` of (4.7) is active on ``[t_k, t_f]``.
        b1: ``b₁`` (4.15).
        b2: ``b₂`` (4.15).
        t_next: next trigger time [s], (4.18) or (4.22)-(4.24).
        case: 1 (``e_k > ε``) or 2 (``e_k ≤ ε``).
        guaranteed_next_error: ``e_upper(t_next)`` [m]; in case 1 ``e_k − b₁² / (4 b₂)`` (4.19).
        eta1: ``η₁`` [m/s].
    """

    t_k: FloatOrArray
    e_k: FloatOrArray
    p_k: FloatOrArray
    t_f: FloatOrArray
    b1: FloatOrArray
    b2: FloatOrArray
    t_next: FloatOrArray
    case: Any
    guaranteed_next_error: FloatOrArray
    eta1: float

    def e_upper(self, t: ArrayLike) -> Any:
        """The bound in force at ``t ≥ t_k``: (4.14) up to ``t_f``, ``η₁ τ + b₂ τ²`` after.

        Args:
            t: times [s] (broadcast with the plan's fields).

        Returns:
            The bound on ``‖e(t)‖`` [m].
        """
        tk = np.asarray(self.t_k)
        tau = np.asarray(t, dtype=float) - tk
        return _piecewise_bound(tau, np.asarray(self.t_f) - tk, self.e_k, self.b1, self.b2, self.eta1)


class IntermittentPolicy:
    """Communication policy of Chapter 4: when to take the next measurement.

    At each trigger ``t_k`` with measured ``‖e(t_k)‖``: ``p_k = min(p_min + p, 0.99)``,
    ``t_f`` (4.16), ``b₁``, ``b₂`` (4.15); case 1 (``‖e(t_k)‖ > ε``) triggers next at the
    minimiser (4.18), case 2 at the latest time the bound stays under ``ε`` (4.22)-(4.24).
    Between triggers run ``u`` of :func:`optimal_u` with ``ê(t_k) = e(t_k)``.

    Args:
        l: base-point offset [m], ``> 0``.
        n_v_max: ``n̄_v`` [m/s], ``>= 0``.
        n_w_max: ``n̄_w`` [rad/s], ``>= 0`` (``0``: linear reading, see module docstring).
        epsilon: target radius ``ε`` [m], ``> 0``.
        p: margin added to ``p_min``, in ``[0, 1)`` (must be ``> 0`` if ``n_w_max = 0``).
        v_r: the trajectory's *largest* reference speed [m/s] (conservative), ``>= 0``.

    Raises:
        ParameterError: a parameter out of range, or ``n̄_v = n̄_w = 0``.
    """

    def __init__(
        self,
        l: float,  # noqa: E741
        n_v_max: float,
        n_w_max: float,
        epsilon: float,
        p: float,
        v_r: float,
    ) -> None:
        check_l(l)
        _nonneg(n_v_max, "n_v_max")
        _nonneg(n_w_max, "n_w_max")
        require(
            n_v_max > 0.0 or n_w_max > 0.0,
            "n_v_max",
            "n_v_max and n_w_max cannot both be 0 (η1 = 0 makes t_f infinite in (4.16))",
        )
        _pos(epsilon, "epsilon")
        _check_p(p)
        require(
            n_w_max > 0.0 or p > 0.0, "p", "must be > 0 when n_w_max = 0 (p_min = 0 would give t_f = t_k)"
        )
        _nonneg(v_r, "v_r")
        self.l = float(l)
        self.n_v_max = float(n_v_max)
        self.n_w_max = float(n_w_max)
        self.epsilon = float(epsilon)
        self.p = float(p)
        self.v_r = float(v_r)
        self.eta1 = eta1(n_v_max, n_w_max, l)

    def plan(self, t_k: ArrayLike, e_k_norm: ArrayLike) -> TriggerPlan:
        """Decide ``p_k``, ``t_f`` (4.16), ``b₁``, ``b₂`` (4.15), the next trigger (4.18) or (4.22)-(4.24).

        Args:
            t_k: trigger time [s] (scalar or per trial).
            e_k_norm: ``‖e(t_k)‖`` [m], ``>= 0`` (scalar or per trial).

        Returns:
            The plan (fields broadcast to the inputs' shape).
        """
        tk = np.asarray(t_k, dtype=float)
        ek = np.asarray(e_k_norm, dtype=float)
        if not bool(np.all(np.isfinite(tk))):
            require(False, "t_k", f"must be finite, got {t_k!r}")
        _check_e_norm(ek, "e_k_norm")
        pm = p_min(self.eta1, self.v_r, self.n_w_max, ek)
        pk = np.asarray(p_k(pm, self.p), dtype=float)
        tf = np.asarray(t_final(tk, ek, pk, self.eta1), dtype=float)
        b1, b2 = b_coefficients(self.eta1, pk, self.v_r, self.n_w_max)
        case1 = ek > self.epsilon
        t1 = next_trigger_case1(tk, b1, b2, tf)
        t2 = next_trigger_case2(tk, ek, self.epsilon, self.eta1, b1, b2, tf)
        t_next = np.where(case1, t1, t2)
        shape = np.broadcast(tk, ek).shape
        case = np.where(case1, 1, 2)
        guaranteed = _piecewise_bound(t_next - tk, tf - tk, ek, b1, b2, self.eta1)
        return TriggerPlan(
            t_k=np.broadcast_to(tk, shape)[()],
            e_k=np.broadcast_to(ek, shape)[()],
            p_k=np.broadcast_to(pk, shape)[()],
            t_f=np.broadcast_to(tf, shape)[()],
            b1=np.broadcast_to(b1, shape)[()],
            b2=np.broadcast_to(b2, shape)[()],
            t_next=np.broadcast_to(t_next, shape)[()],
            case=int(case) if shape == () else np.broadcast_to(case, shape),
            guaranteed_next_error=np.broadcast_to(guaranteed, shape)[()],
            eta1=self.eta1,
        )

    def velocity_bounds(self, v_r: Optional[ArrayLike] = None) -> Tuple[Any, Any]:
        """Velocity bounds (4.25) of this policy, with ``p_k ≥ min(p, 0.99)``.

        Args:
            v_r: reference speed [m/s]; default the policy's (largest) ``v_r``.

        Returns:
            ``(v_bound, w_bound)`` [m/s, rad/s].

        Raises:
            ParameterError: ``p = 0`` (then ``p_k`` has no positive lower bound over all errors).
        """
        require(self.p > 0.0, "p", "must be > 0 for (4.25): p_k has no positive lower bound when p = 0")
        vr = self.v_r if v_r is None else v_r
        return velocity_bounds(vr, self.l, self.eta1, min(self.p, P_CAP))

    def p_bar(self) -> float:
        """Largest ``p_k`` used in case 1: ``min(p_min(‖e‖ = ε) + p, 0.99)``.

        ``p_min`` decreases with ``‖e‖`` and case 1 has ``‖e(t_k)‖ > ε``, so this bounds every
        ``p_k`` of case 1 from above, as Lemma 9 needs.

        Returns:
            ``p̄``.
        """
        return float(p_k(p_min(self.eta1, self.v_r, self.n_w_max, self.epsilon), self.p))

    def triggers_needed(self, e0: float, p_bar: Optional[float] = None) -> int:
        """Lemma 9's count for this policy.

        Args:
            e0: ``‖e(t₀)‖`` [m].
            p_bar: upper bound on ``p_k`` in ``(0, 1)``; default :meth:`p_bar`.

        Returns:
            ``N``.
        """
        pb = self.p_bar() if p_bar is None else p_bar
        return triggers_needed(e0, self.epsilon, self.eta1, self.n_w_max, self.v_r, pb)
