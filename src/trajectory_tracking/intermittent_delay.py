"""Intermittent feedback under a known bound on the measurement delay (pure numpy, no ROS).

Chapter 4 assumes a requested measurement arrives at once. Here the state applied at the
trigger ``t_k`` was measured at ``t_k − Δ_k``, ``0 ≤ Δ_k ≤ Δ`` (``Δ`` known), and the controller
propagates it to ``t_k`` with its noiseless model (4.1) driven by the commands it sent over the
window (docs/THEORY.md, section 4.1, equations (D.1)-(D.9)). Then ``Δ(t_k) ≠ 0`` and
``θ̂(t_k) ≠ θ(t_k)``; with ``ū`` the largest ``‖u‖`` in force over the window:

- the drift at application (D.1): ``‖Δ(t_k)‖ ≤ D(ū) = η₁ Δ + (v_r + ū) n̄_w Δ² / 2`` and
  ``|θ_e(t)| ≤ n̄_w (Δ + t − t_k)`` (D.2);
- the bound (D.3)/(D.4): ``e_upper^Δ = D + ‖ê(t_k)‖ − b₁ τ + b₂ (τ² + 2 Δ τ)`` on ``[t_k, t_f]``,
  ``D + η₁ τ + b₂ (τ² + 2 Δ τ)`` after, ``b₁``, ``b₂`` of (4.15) with ``‖ê(t_k)‖``;
- the trigger rule (D.5)-(D.7) with the shrunk radius ``ε_Δ = ε − 2 D̄`` (``D̄`` the drift of the
  next application), the decrease per trigger (D.8) and the trigger count ``N^Δ`` (D.9).

With ``Δ = 0`` every formula is Chapter 4's; :class:`DelayedPolicy` is then not used at all (the
controller keeps :class:`~trajectory_tracking.intermittent.IntermittentPolicy`, bit-identical).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from trajectory_tracking.errors import ParameterError, require
from trajectory_tracking.intermittent import (
    CEIL_RTOL,
    FloatOrArray,
    IntermittentPolicy,
    TriggerPlan,
    b_coefficients,
    p_k,
    p_min,
    t_final,
)

__all__ = [
    "DELAY_KEYS",
    "DelayedPolicy",
    "DelayedTriggerPlan",
    "delayed_bound",
    "delayed_decrease",
    "drift_at_application",
]

DELAY_KEYS = ("drift0", "delay_bound")
"""The plan keys the delayed policy logs on top of the controller's ``PLAN_KEYS``."""

#: Relative guard so that a trigger rule never divides by a vanishing ``b₂``.
_TINY = 1e-300


def drift_at_application(eta1: float, delay_bound_s: float, v_r: float, n_w_max: float,
                         u_window: ArrayLike) -> Any:
    """``D = η₁ Δ + (v_r + ū) n̄_w Δ² / 2``, the model's drift at the measurement's application (D.1).

    The model restarts at the state measured at ``t_k − Δ_k`` and is propagated with the commands
    sent, whose base-point velocity has length ``‖ż_r + u‖ ≤ v_r + ū``; the noise adds at most
    ``η₁`` per second and the heading error ``n̄_w s`` (D.2) rotates that velocity, as in (4.14).

    Args:
        eta1: ``η₁`` [m/s].
        delay_bound_s: ``Δ`` [s], ``>= 0``.
        v_r: (largest) reference speed [m/s].
        n_w_max: ``n̄_w`` [rad/s].
        u_window: ``ū`` [m/s], the largest ``‖u‖`` in force over the window (any shape).

    Returns:
        ``D`` [m].
    """
    d = float(delay_bound_s)
    return (eta1 * d + (v_r + np.asarray(u_window, dtype=float)) * n_w_max * d * d / 2.0)[()]


def delayed_bound(tau: ArrayLike, span: ArrayLike, e_hat_k: ArrayLike, drift0: ArrayLike, b1: ArrayLike,
                  b2: ArrayLike, eta1: float, delay_bound_s: ArrayLike) -> Any:
    """``e_upper^Δ`` at ``τ = t − t_k ≥ 0`` (D.3) on ``[t_k, t_f]`` and (D.4) after.

    ``D + ‖ê(t_k)‖ − b₁ τ + b₂ (τ² + 2 Δ τ)`` up to ``t_f``, ``D + η₁ τ + b₂ (τ² + 2 Δ τ)`` after
    (continuous at ``t_f``, where ``b₁ (t_f − t_k) = ‖ê(t_k)‖ − η₁ (t_f − t_k)``). With ``Δ = 0`` and
    ``D = 0``: (4.14) and the drift after ``t_f`` of :meth:`TriggerPlan.e_upper`.
    """
    ta = np.asarray(tau, dtype=float)
    b2a = np.asarray(b2, dtype=float)
    heading = b2a * (ta * ta + 2.0 * np.asarray(delay_bound_s, dtype=float) * ta)
    before = np.asarray(e_hat_k, dtype=float) - np.asarray(b1, dtype=float) * ta
    after = eta1 * ta
    return (np.asarray(drift0, dtype=float) + np.where(ta <= np.asarray(span, dtype=float), before, after)
            + heading)[()]


def delayed_decrease(eta1: float, p_k_: ArrayLike, v_r: float, n_w_max: float, delay_bound_s: float,
                     drift_next: ArrayLike) -> Any:
    """Guaranteed decrease of ``ξ = ‖ê‖ + D`` per Case-1 trigger, ``(b₁ − 2 b₂ Δ)² / (4 b₂) − 2 D̄`` (D.8).

    Negative where ``b₁ ≤ 2 b₂ Δ`` (no decrease: the bound rises from ``t_k``). Decreasing in ``p_k``
    while ``b₁ − 2 b₂ Δ > 0`` (docs/THEORY.md), so a bound ``p_k ≤ p̄`` gives a uniform decrease.
    """
    b1, b2 = b_coefficients(eta1, p_k_, v_r, n_w_max)
    b1d = np.asarray(b1, dtype=float) - 2.0 * np.asarray(b2, dtype=float) * delay_bound_s
    dec = np.where(b1d > 0.0, b1d * b1d / (4.0 * np.maximum(b2, _TINY)), -np.inf)
    return (dec - 2.0 * np.asarray(drift_next, dtype=float))[()]


@dataclass(frozen=True)
class DelayedTriggerPlan(TriggerPlan):
    """A :class:`TriggerPlan` under a delay bound: ``e_k`` is ``‖ê(t_k)‖``, the bound is (D.3)/(D.4).

    Attributes:
        drift0: ``D`` of (D.1) at this application [m].
        delay_bound: ``Δ`` [s].
    """

    drift0: FloatOrArray = 0.0
    delay_bound: FloatOrArray = 0.0

    def e_upper(self, t: ArrayLike) -> Any:
        """``e_upper^Δ(t)`` (D.3) up to ``t_f``, (D.4) after, for ``t ≥ t_k``."""
        tk = np.asarray(self.t_k)
        return delayed_bound(np.asarray(t, dtype=float) - tk, np.asarray(self.t_f) - tk, self.e_k,
                             self.drift0,
                             self.b1, self.b2, self.eta1, self.delay_bound)


class DelayedPolicy:
    """The Chapter 4 policy with a known bound ``Δ`` on the measurement delay (D.5)-(D.9).

    ``p_k`` and ``t_f`` are Chapter 4's ((4.16), ``p_min`` of Lemma 8) with ``‖ê(t_k)‖``; the
    minimiser (D.5) comes ``Δ`` earlier than (4.18), so Lemma 8 still puts it before ``t_f``.

    Args:
        base: the Chapter 4 policy (ℓ, ``n̄_v``, ``n̄_w > 0``, ε, p, v_r).
        delay_bound_s: ``Δ`` [s], ``> 0``.

    Raises:
        ParameterError: ``Δ`` not finite and ``> 0``, or ``n̄_w = 0`` (the linear reading of
            Chapter 4 is not extended here).
    """

    def __init__(self, base: IntermittentPolicy, delay_bound_s: float) -> None:
        require(math.isfinite(delay_bound_s) and delay_bound_s > 0.0, "delay_bound_s",
                f"must be > 0 s for the delayed policy, got {delay_bound_s!r}")
        require(base.n_w_max > 0.0, "n_w_max",
                "the delayed policy (D.5)-(D.9) needs n_w_max > 0 (the linear reading is not extended)")
        self.base = base
        self.delay_bound_s = float(delay_bound_s)
        self.eta1 = base.eta1
        self.epsilon = base.epsilon

    def drift(self, u_window: ArrayLike) -> Any:
        """``D(ū)`` (D.1) for this policy."""
        b = self.base
        return drift_at_application(self.eta1, self.delay_bound_s, b.v_r, b.n_w_max, u_window)

    def plan(self, t_k: ArrayLike, e_hat_norm: ArrayLike, u_window: ArrayLike) -> DelayedTriggerPlan:
        """Plan from the propagated model error ``‖ê(t_k)‖`` (D.3)-(D.7).

        Args:
            t_k: application time [s].
            e_hat_norm: ``‖ê(t_k)‖`` [m], the measured state propagated to ``t_k``.
            u_window: ``ū`` [m/s], the largest ``‖u‖`` in force over ``[t_k − Δ, t_k]``.

        Returns:
            The plan; ``e_upper`` is (D.3)/(D.4), ``t_next`` (D.6) or (D.7).
        """
        b, dl = self.base, self.delay_bound_s
        tk = np.asarray(t_k, dtype=float)
        ek = np.asarray(e_hat_norm, dtype=float)
        ua = np.asarray(u_window, dtype=float)
        if not bool(np.all(np.isfinite(tk)) and np.all(np.isfinite(ek)) and np.all(ek >= 0.0)
                    and np.all(np.isfinite(ua)) and np.all(ua >= 0.0)):
            require(False, "t_k/e_hat_norm/u_window",
                    f"must be finite (and >= 0), got {t_k!r}, {e_hat_norm!r}, {u_window!r}")
        pk = np.asarray(p_k(p_min(self.eta1, b.v_r, b.n_w_max, ek), b.p), dtype=float)
        tf = np.asarray(t_final(tk, ek, pk, self.eta1), dtype=float)
        span = tf - tk
        b1, b2 = b_coefficients(self.eta1, pk, b.v_r, b.n_w_max)
        b1a, b2a = np.asarray(b1, dtype=float), np.maximum(np.asarray(b2, dtype=float), _TINY)
        d0 = np.asarray(self.drift(ua), dtype=float)  # (D.1) at this application
        u_k = np.where(span > 0.0, self.eta1 / pk, 0.0)  # ‖u‖ = η₁ / p_k (4.16)
        d_next = np.asarray(self.drift(np.maximum(ua, u_k)), dtype=float)  # D̄: the next application
        eps_d = self.epsilon - 2.0 * d_next  # ε_Δ (D.6)
        xi = ek + d0  # ξ_k ≥ ‖e(t_k)‖
        b1d = b1a - 2.0 * b2a * dl  # the slope of (D.3) at t_k
        # case 1 (D.5): the minimiser of (D.3), t_f at the latest; none (re-measure) when b1d <= 0
        t1 = np.clip(b1d / (2.0 * b2a), 0.0, span)
        # case 2 (D.7): the latest τ with e_upper^Δ <= ε_Δ, on [0, t_f] then after t_f
        disc = np.maximum(b1d * b1d - 4.0 * b2a * (xi - eps_d), 0.0)
        root = (b1d + np.sqrt(disc)) / (2.0 * b2a)
        c1 = self.eta1 + 2.0 * b2a * dl
        rest = np.maximum(eps_d - d0, 0.0)
        after = 2.0 * rest / (c1 + np.sqrt(c1 * c1 + 4.0 * b2a * rest))
        t2 = np.where(root <= span, root, np.maximum(after, span))
        case1 = xi > eps_d
        t_next = tk + np.where(case1, t1, t2)
        shape = np.broadcast(tk, ek, ua).shape
        guaranteed = delayed_bound(t_next - tk, span, ek, d0, b1a, b2a, self.eta1, dl)

        def bc(x: Any) -> Any:
            return np.broadcast_to(np.asarray(x), shape)[()]

        case = np.where(case1, 1, 2)
        return DelayedTriggerPlan(
            t_k=bc(tk), e_k=bc(ek), p_k=bc(pk), t_f=bc(tf), b1=bc(b1a), b2=bc(b2a), t_next=bc(t_next),
            case=int(case) if shape == () else np.broadcast_to(case, shape),
            guaranteed_next_error=bc(guaranteed),
            eta1=self.eta1, drift0=bc(d0), delay_bound=bc(np.full(shape, dl)))

    def u_max(self, xi0: float) -> float:
        """A priori ``ū = η₁ / p_lo``, ``p_lo = min(p_min(max(ξ₀, ε)) + p, 0.99)`` (``‖ê_k‖ ≤ ξ_k ≤ ξ₀``)."""
        b = self.base
        lo = float(p_k(p_min(self.eta1, b.v_r, b.n_w_max, max(xi0, self.epsilon)), b.p))
        return self.eta1 / lo

    def p_bar(self, xi0: float) -> float:
        """``p̄_Δ = min(p_min(ε − 3 D̄) + p, 0.99)``: bounds every Case-1 ``p_k`` (D.9).

        Raises:
            ParameterError: ``ε ≤ 3 D̄`` (the delay's drift leaves no room inside ε).
        """
        b = self.base
        d_bar = float(self.drift(self.u_max(xi0)))
        require(self.epsilon > 3.0 * d_bar, "delay_bound_s",
                f"the drift over the delay D = {d_bar:.4g} m needs epsilon > 3 D = {3 * d_bar:.4g} m (D.9)")
        return float(p_k(p_min(self.eta1, b.v_r, b.n_w_max, self.epsilon - 3.0 * d_bar), b.p))

    def decrease(self, xi0: float) -> float:
        """The uniform Case-1 decrease ``g`` of (D.8) at ``p̄_Δ`` and the a priori ``D̄``."""
        b = self.base
        d_bar = float(self.drift(self.u_max(xi0)))
        pb = self.p_bar(xi0)
        return float(delayed_decrease(self.eta1, pb, b.v_r, b.n_w_max, self.delay_bound_s, d_bar))

    def triggers_needed(self, xi0: float) -> int:
        """``N^Δ = ⌈(ξ₀ − ε) / g⌉`` (D.9): after it, ``‖e‖ ≤ ε`` for good; ``0`` if ``ξ₀ ≤ ε``.

        Args:
            xi0: ``ξ₀ = ‖ê(t₀)‖ + D₀`` [m].

        Raises:
            ParameterError: ``g ≤ 0`` or ``ε ≤ 3 D̄`` (no such guarantee for these parameters).
        """
        require(math.isfinite(xi0) and xi0 >= 0.0, "xi0", f"must be finite and >= 0, got {xi0!r}")
        if xi0 <= self.epsilon:
            return 0
        g = self.decrease(xi0)
        if not g > 0.0:
            raise ParameterError("delay_bound_s: no guaranteed decrease per trigger (D.8): "
                                 f"g = {g:.4g} m <= 0 "
                                 f"for delay_bound_s = {self.delay_bound_s:g} s")
        return max(1, math.ceil((xi0 - self.epsilon) / g * (1.0 - CEIL_RTOL)))
