"""Robust feedback under actuation noise and measurement delay, thesis Chapter 3 (pure numpy).

The robot executes ``v + n_v``, ``w + n_w`` with ``|n_v| ≤ n̄_v``, ``|n_w| ≤ n̄_w`` (3.1); the
controller sees the base point ``δ`` seconds late and no heading, so it runs (2.7) with a
heading estimate ``θ̂`` (3.2), (3.6). :class:`RobustBound` is the tracking-error guarantee
of Lemma 6 (3.8) and its asymptote (3.20).

Where the centroid positions come from. (3.6) needs the direction of the centroid velocity
at ``t − δ``. The thesis' MATLAB reads it from consecutive *centroid* samples (and on
hardware a second rigid body sits on the centroid). The controller of this package only
receives base-point positions, so :func:`estimate_heading` accepts either: with
``l = 0`` the two samples are centroid positions (the thesis' reading, direction
``atan2(Δy / v, Δx / v)``); with ``l > 0`` they are base-point positions and the direction
of ``Δz_b = h J(θ) [v, w]ᵀ = h R(θ) [v, l w]ᵀ`` (2.3) is corrected by the commanded
``atan2(l w, v)``, which is exact without noise and equals the centroid form when ``l = 0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Optional, Tuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajectory_tracking.control import check_gains, continuous_control, continuous_control_xy
from trajectory_tracking.errors import BoundUnavailable, require
from trajectory_tracking.model import check_l, wrap_angle

__all__ = [
    "HeadingEstimator",
    "RobustBound",
    "estimate_heading",
    "heading_error_bound",
    "robust_control",
    "robust_control_xy",
]

FloatArray = NDArray[np.float64]

#: Displacements (or ``|v|``) below this are treated as "not moving": the direction is undefined.
MIN_DISPLACEMENT = 1e-12


def robust_control(
    theta_hat: ArrayLike,
    l: float,  # noqa: E741
    zr_dot: ArrayLike,
    e: ArrayLike,
    k: float,
    m: float,
) -> Tuple[Any, Any]:
    """Robust feedback ``[v, w]ᵀ = J(θ̂)⁻¹ (ż_r + K(e))`` (3.2): (2.7) with the estimate ``θ̂``.

    Args:
        theta_hat: heading estimate ``θ̂`` [rad], shape ``(...)``.
        l: base-point offset [m], ``> 0``.
        zr_dot: reference velocity [m/s], shape ``(..., 2)``.
        e: (delayed) error ``z_r − z_b`` [m], shape ``(..., 2)``.
        k: gain [1/s], ``> 0``.
        m: saturation radius [m], ``>= 0``.

    Returns:
        ``(v, w)`` [m/s, rad/s], shape ``(...)``.
    """
    return continuous_control(theta_hat, l, zr_dot, e, k, m)


def robust_control_xy(theta_hat: ArrayLike, l: float, zr_dot: ArrayLike, ex: ArrayLike,  # noqa: E741
                      ey: ArrayLike, k: float, m: float,
                      e_norm: Optional[ArrayLike] = None) -> Tuple[Any, Any]:
    """:func:`robust_control` (3.2) on the error's components ``ex``, ``ey`` [m].

    See :func:`~trajectory_tracking.control.continuous_control_xy` (``e_norm``: ``‖e‖`` when known).
    """
    return continuous_control_xy(theta_hat, l, zr_dot, ex, ey, k, m, e_norm)


def _is_plus_zero(x: float) -> bool:
    """``x`` is ``+0.0`` (not ``-0.0``)."""
    return x == 0.0 and math.copysign(1.0, x) > 0.0


def estimate_heading(
    delayed_xy_prev: ArrayLike,
    delayed_xy: ArrayLike,
    v: ArrayLike,
    w_integral: ArrayLike,
    *,
    w: ArrayLike = 0.0,
    l: float = 0.0,  # noqa: E741
    h: Optional[float] = None,
    fallback: Optional[ArrayLike] = None,
) -> Any:
    """Heading estimate (3.6): direction of motion at ``t − δ`` plus ``∫_{t−δ}^{t} w ds``.

    Discrete reading: ``delayed_xy_prev`` and ``delayed_xy`` are two consecutive samples
    ``p[j]``, ``p[j+1]`` (Euler step ``h``) and ``v``, ``w`` the command applied during that
    step; then ``θ[j] = atan2(Δy, Δx) − atan2(l w, v)`` (see ``h`` for the discrete form; for
    ``l = 0`` this is the thesis'
    ``atan2(Δy / v, Δx / v)``: dividing by ``v`` flips the direction when reversing), and
    ``θ̂ = θ[j] + w_integral`` with ``w_integral = h Σ_{i=j}^{t−1} w[i]`` the commanded turn
    since. Without noise the estimate is exact. With noise and centroid samples ``θ − θ̂`` is
    the integral of ``n_w`` over the window (Lemma 5, (3.3)) as long as the noise does not flip
    the sign of ``v``; with base-point samples the correction ``atan2(l w, v)`` uses the
    commanded, not the executed, velocities, which adds
    ``atan2(l (w + n_w), v + n_v) − atan2(l w, v)`` to the error (not covered by (3.3)).

    Args:
        delayed_xy_prev: sample ``p[j]`` [m], shape ``(..., 2)``; centroid positions if
            ``l = 0``, base-point positions if ``l > 0``.
        delayed_xy: sample ``p[j+1]`` [m], shape ``(..., 2)``.
        v: commanded linear velocity during step ``j`` [m/s] (only its sign matters if
            ``l = 0``), shape ``(...)``.
        w_integral: ``∫ w ds`` of the commands from ``t_j`` to ``t`` [rad], shape ``(...)``.
        w: commanded angular velocity during step ``j`` [rad/s] (used only if ``l > 0``).
        l: ``0`` for centroid samples, the base-point offset [m] for base-point samples.
        h: the step [s] between the samples, if they come from an Euler step of the centroid
            state (the thesis' simulation): the base-point correction is then the exact
            discrete one, ``atan2(l sin(h w), h v − l (1 − cos(h w)))``. ``None``: the
            continuous-time form ``atan2(l w, v)`` of (2.3). Irrelevant when ``l = 0``.
        fallback: the estimate to return where the direction is undefined (no motion, or
            ``v = 0`` with centroid samples); default ``w_integral`` alone (direction 0).

    Returns:
        ``θ̂`` wrapped to ``[-π, π)``, shape ``(...)``.
    """
    require(math.isfinite(l) and l >= 0.0, "l", f"must be >= 0 (0: centroid samples), got {l!r}")
    p0 = np.asarray(delayed_xy_prev, dtype=float)
    p1 = np.asarray(delayed_xy, dtype=float)
    d = p1 - p0
    va = np.asarray(v, dtype=float)
    wa = np.asarray(w, dtype=float)
    if h is None and _is_plus_zero(l) and wa.ndim == 0 and _is_plus_zero(float(wa)):
        # centroid samples: atan2(+0, v) is 0 or π by the sign of v and hypot(v, +0) = |v|, exactly
        direction = np.arctan2(d[..., 1], d[..., 0]) - np.where(np.signbit(va), math.pi, 0.0)
        moving = np.hypot(d[..., 0], d[..., 1]) > MIN_DISPLACEMENT
        moving &= np.abs(va) > MIN_DISPLACEMENT
        est = direction + np.asarray(w_integral, dtype=float)
        fb = np.asarray(w_integral if fallback is None else fallback, dtype=float)
        return wrap_angle(np.where(moving, est, fb))
    if h is None:  # (2.3): dz_b ∝ R(θ) [v, l w]
        fx, fy = va, l * wa
    else:  # exact for an Euler step of the centroid: R(θ) [h v − l (1 − cos hw), l sin hw]
        require(math.isfinite(h) and h > 0.0, "h", f"must be > 0, got {h!r}")
        fx, fy = h * va - l * (1.0 - np.cos(h * wa)), l * np.sin(h * wa)
    direction = np.arctan2(d[..., 1], d[..., 0]) - np.arctan2(fy, fx)
    moving = np.hypot(d[..., 0], d[..., 1]) > MIN_DISPLACEMENT
    moving = moving & (np.hypot(fx, fy) > MIN_DISPLACEMENT)
    est = direction + np.asarray(w_integral, dtype=float)
    fb = np.asarray(w_integral if fallback is None else fallback, dtype=float)
    return wrap_angle(np.where(moving, est, fb))


class HeadingEstimator:
    """Vectorized discrete heading estimator (3.6) with a delay of ``delay_steps`` samples.

    Use per control step ``t`` (Euler step ``h``)::

        theta_hat = est.estimate(newest_sample)   # p[t - d], the newest sample delivered
        v, w = robust_control(theta_hat, ...)
        est.record(v, w)                          # the command applied during step t

    Reading: at step ``t`` the newest pair ``(p[t−d−1], p[t−d])`` gives the heading at step
    ``t−d−1`` (see :func:`estimate_heading`), to which the commanded turn
    ``h Σ_{i=t−d−1}^{t−1} w[i]`` is added. The window is therefore ``d + 1`` steps, so the
    heading error of Lemma 5 is bounded by ``heading_error_bound(est.window_s, n̄_w)``
    (``window_s = (d + 1) h``: one step more than the delay, the price of the finite
    difference). Until a pair is available (the first ``d + 1`` steps), and wherever the
    direction is undefined (robot at rest), the estimate is dead reckoning
    ``θ̂[t] = θ̂[t−1] + h w[t−1]`` from ``theta0``.

    No delay: (3.6) with ``δ = 0`` is the true heading, and that is what the thesis' code
    uses then (``θ_e = 0``). This estimator sees positions only, so with ``delay_steps = 0`` it
    still needs a one-step chord (window ``h``); where the true heading is measured, use it
    instead (the simulator does, :func:`trajectory_tracking.simulation.simulate`).

    Args:
        h: step [s], ``> 0``.
        delay_steps: delay ``d = δ / h`` in steps, ``>= 0``.
        theta0: initial heading [rad] (known at start), scalar or shape ``shape``.
        shape: batch shape (e.g. ``(trials,)``); ``()`` for a single robot.
        l: ``0`` if the samples are centroid positions, the base-point offset [m] if they
            are base-point positions.
    """

    def __init__(
        self,
        h: float,
        delay_steps: int,
        theta0: ArrayLike = 0.0,
        shape: Tuple[int, ...] = (),
        l: float = 0.0,  # noqa: E741
    ) -> None:
        require(math.isfinite(h) and h > 0.0, "h", f"must be > 0, got {h!r}")
        require(
            math.isfinite(delay_steps) and int(delay_steps) == delay_steps and delay_steps >= 0,
            "delay_steps",
            f"must be an int >= 0, got {delay_steps!r}",
        )
        require(math.isfinite(l) and l >= 0.0, "l", f"must be >= 0 (0: centroid samples), got {l!r}")
        self.h = float(h)
        self.delay_steps = int(delay_steps)
        self.l = float(l)
        self.shape = tuple(shape)
        n = self.delay_steps + 1
        self._v = np.zeros((n, *self.shape))
        self._w = np.zeros((n, *self.shape))
        self._count = 0  # commands recorded so far (= current step t)
        self._prev_sample: Optional[FloatArray] = None
        self._theta_hat = np.broadcast_to(np.asarray(theta0, dtype=float), self.shape).copy()

    @property
    def window_s(self) -> float:
        """Length ``(d + 1) h`` [s] of the integration window; use it as ``δ`` in (3.3)."""
        return (self.delay_steps + 1) * self.h

    def estimate(self, newest_sample: ArrayLike) -> Any:
        """Return ``θ̂[t]`` (3.6) given the newest delivered sample ``p[t − d]``.

        Args:
            newest_sample: position sample [m], shape ``(*shape, 2)``.

        Returns:
            ``θ̂[t]`` [rad], shape ``shape``.
        """
        p = np.asarray(newest_sample, dtype=float)
        n = self.delay_steps + 1
        dead_reckoning = self._theta_hat
        if self._count > 0:
            last = (self._count - 1) % n
            dead_reckoning = self._theta_hat + self.h * self._w[last]
        if self._count >= n and self._prev_sample is not None:
            oldest = self._count % n  # slot of command t - d - 1
            est = estimate_heading(
                self._prev_sample,
                p,
                self._v[oldest],
                self.h * np.sum(self._w, axis=0),
                w=self._w[oldest],
                l=self.l,
                h=self.h,
                fallback=dead_reckoning,
            )
        else:
            est = wrap_angle(dead_reckoning)
        self._prev_sample = p.copy()
        self._theta_hat = np.asarray(est, dtype=float).reshape(self.shape)
        return est

    def record(self, v: ArrayLike, w: ArrayLike) -> None:
        """Store the command applied during the current step (call once per step).

        Args:
            v: commanded linear velocity [m/s], shape ``shape``.
            w: commanded angular velocity [rad/s], shape ``shape``.
        """
        slot = self._count % (self.delay_steps + 1)
        self._v[slot] = v
        self._w[slot] = w
        self._count += 1


def heading_error_bound(delta_s: float, n_w_max: float) -> float:
    """``|θ_e| ≤ δ · n̄_w`` (Lemma 5, (3.3)); ``δ = 0`` (the true heading) gives 0.

    Args:
        delta_s: delay ``δ`` [s] (for :class:`HeadingEstimator` use its ``window_s``), ``>= 0``.
        n_w_max: ``n̄_w`` [rad/s], ``>= 0``.

    Returns:
        The bound on ``|θ − θ̂|`` [rad].
    """
    require(math.isfinite(delta_s) and delta_s >= 0.0, "delta_s", f"must be >= 0, got {delta_s!r}")
    require(math.isfinite(n_w_max) and n_w_max >= 0.0, "n_w_max", f"must be >= 0, got {n_w_max!r}")
    return delta_s * n_w_max


def _check_e0(e0_norm: float) -> None:
    require(math.isfinite(e0_norm) and e0_norm >= 0.0, "e0_norm", f"must be finite and >= 0, got {e0_norm!r}")


@dataclass(frozen=True)
class RobustBound:
    """Tracking-error guarantee of Lemma 6 (3.8) and its asymptote (3.20).

    With ``η = n̄_v² + l² n̄_w²`` (bound on ``‖d‖²``, (3.10)) and Young constants
    ``α, β > 0`` (default ``α = β = ½√c₁``, the thesis' code), ``γ = α² + β²``::

        c₁ = 2 k cos(θ_e_max)
        c₂ = (4 v_r² / α²) sin²(θ_e_max / 2) + η / β²      (corrected: the thesis prints 2 v_r²)
        c₃ = m² c₁ − c₂,    c₄ = c₁ − γ

    The ``4`` comes from ``λ_max(AᵀA) = 4 sin²(θ_e / 2)`` for ``A = I − M(θ_e)`` (corrected: the
    thesis prints ``2 sin²``). Then ``‖e(t)‖² ≤ (‖e(0)‖² − c₃/γ) e^{γ t} + c₃/γ`` for ``t ≤ t*``
    and ``(m² − c₂/c₄) e^{−c₄ (t − t*)} + c₂/c₄`` after, ``t* ≤ (1/γ) ln((m² − c₃/γ) / (‖e(0)‖² − c₃/γ))``.

    Readings taken:

    - The bound exists for the parameters (``exists``) iff ``θ_e_max < π/2``, ``c₁ > 0`` and
      ``c₄ > 0``; ``reason`` says which fails.
    - For a given ``‖e(0)‖ > m`` the first branch decreases (reaches ``m``) only when
      ``‖e(0)‖² < c₃/γ``; otherwise it grows for ever, ``t*`` does not exist and
      :meth:`bound` raises :class:`BoundUnavailable` (``bound_or_none`` returns ``None``).
    - If ``‖e(0)‖ ≤ m`` the ``t ≤ t*`` branch is skipped: ``t* = 0`` and the second branch
      starts from ``‖e(0)‖²`` instead of ``m²``.
    - The second branch (and so the asymptote ``sqrt(c₂/c₄)``) is the thesis' as printed; it
      presumes the error stays in the linear region ``‖e‖ ≤ m``, which holds when
      ``c₂/c₄ ≤ m²`` (``asymptote_in_linear_region``).

    Attributes:
        k: gain [1/s].
        m: saturation radius [m].
        l: base-point offset [m].
        v_r_max: largest reference speed [m/s].
        n_v_max: ``n̄_v`` [m/s].
        n_w_max: ``n̄_w`` [rad/s].
        theta_e_max: bound on ``|θ_e|`` [rad], e.g. :func:`heading_error_bound`.
        alpha: Young constant ``α`` (``None``: ``½√c₁``).
        beta: Young constant ``β`` (``None``: ``½√c₁``).
    """

    k: float
    m: float
    l: float  # noqa: E741
    v_r_max: float
    n_v_max: float
    n_w_max: float
    theta_e_max: float
    alpha: Optional[float] = None
    beta: Optional[float] = None
    eta: float = field(init=False)
    c1: float = field(init=False)
    c2: float = field(init=False)
    c3: float = field(init=False)
    c4: float = field(init=False)
    gamma: float = field(init=False)
    alpha_used: float = field(init=False)
    beta_used: float = field(init=False)
    exists: bool = field(init=False)
    reason: str = field(init=False)

    def __post_init__(self) -> None:
        """Validate the parameters and compute the constants.

        Raises:
            ParameterError: a parameter out of range (named in the message).
        """
        check_gains(self.k, self.m)
        check_l(self.l)
        for name in ("v_r_max", "n_v_max", "n_w_max", "theta_e_max"):
            val = getattr(self, name)
            require(math.isfinite(val) and val >= 0.0, name, f"must be >= 0, got {val!r}")
        for name in ("alpha", "beta"):
            val = getattr(self, name)
            if val is not None:
                require(math.isfinite(val) and val > 0.0, name, f"must be > 0, got {val!r}")

        eta = self.n_v_max**2 + self.l**2 * self.n_w_max**2  # (3.10)
        c1 = 2.0 * self.k * math.cos(self.theta_e_max)  # (3.8)
        reason = ""
        if self.theta_e_max >= math.pi / 2:
            reason = f"|θ_e| ≤ {self.theta_e_max:g} rad is not < π/2: Lemma 6 does not apply (c1 = {c1:g})"
        elif c1 <= 0.0:
            reason = f"c1 = 2 k cos(θ_e_max) = {c1:g} <= 0"
        default_ab = 0.5 * math.sqrt(c1) if c1 > 0.0 else 0.0
        alpha = default_ab if self.alpha is None else float(self.alpha)
        beta = default_ab if self.beta is None else float(self.beta)
        gamma = alpha**2 + beta**2
        if reason:
            c2 = math.inf
        else:
            # (3.8), corrected: 4 v_r^2 from lambda_max(A^T A) = 4 sin^2(θ_e/2)
            c2 = (4.0 * self.v_r_max**2 / alpha**2) * math.sin(self.theta_e_max / 2.0) ** 2 + eta / beta**2
        c3 = self.m**2 * c1 - c2
        c4 = c1 - gamma
        if not reason and c4 <= 0.0:
            reason = f"c4 = c1 - γ = {c1:g} - {gamma:g} = {c4:g} <= 0: choose smaller α, β"
        for name, val in (
            ("eta", eta),
            ("c1", c1),
            ("c2", c2),
            ("c3", c3),
            ("c4", c4),
            ("gamma", gamma),
            ("alpha_used", alpha),
            ("beta_used", beta),
            ("exists", not reason),
            ("reason", reason),
        ):
            object.__setattr__(self, name, val)

    def _require_exists(self) -> None:
        if not self.exists:
            raise BoundUnavailable(f"Lemma 6 bound unavailable: {self.reason}")

    @property
    def asymptote(self) -> float:
        """``lim sup ‖e‖ ≤ sqrt(c₂ / c₄)`` [m] (3.20).

        Raises:
            BoundUnavailable: the bound does not exist for the parameters.
        """
        self._require_exists()
        return math.sqrt(self.c2 / self.c4)

    @property
    def asymptote_in_linear_region(self) -> bool:
        """Whether ``c₂ / c₄ ≤ m²``, so the second branch of (3.8) stays in ``‖e‖ ≤ m``."""
        return self.exists and self.c2 / self.c4 <= self.m**2

    def reason_for(self, e0_norm: float) -> Optional[str]:
        """Why the bound does not exist for this ``‖e(0)‖``, or ``None`` if it does.

        Args:
            e0_norm: ``‖e(0)‖`` [m].

        Returns:
            ``None`` or the reason.
        """
        if not self.exists:
            return self.reason
        if not (math.isfinite(e0_norm) and e0_norm >= 0.0):
            return f"e0_norm must be finite and >= 0, got {e0_norm!r}"
        if e0_norm <= self.m:
            return None
        a = self.c3 / self.gamma
        if not e0_norm**2 < a:
            return (
                f"‖e(0)‖² = {e0_norm**2:g} >= c3/γ = {a:g}: the t <= t* branch of (3.8) grows and"
                f" never reaches m = {self.m:g}"
            )
        return None

    def t_star_bound(self, e0_norm: float) -> float:
        """Upper bound on ``t*``, the time the error reaches ``m`` (3.8).

        ``t* ≤ (1/γ) ln((m² − c₃/γ) / (‖e(0)‖² − c₃/γ))``; ``0`` when ``‖e(0)‖ ≤ m``.

        Args:
            e0_norm: ``‖e(0)‖`` [m], ``>= 0``.

        Returns:
            The bound on ``t*`` [s].

        Raises:
            BoundUnavailable: no such bound (see :meth:`reason_for`).
            ParameterError: ``e0_norm`` NaN, infinite or negative.
        """
        _check_e0(e0_norm)
        why = self.reason_for(e0_norm)
        if why is not None:
            raise BoundUnavailable(f"Lemma 6 bound unavailable: {why}")
        if e0_norm <= self.m:
            return 0.0
        a = self.c3 / self.gamma
        return math.log((self.m**2 - a) / (e0_norm**2 - a)) / self.gamma

    def bound(self, t: ArrayLike, e0_norm: float) -> FloatArray:
        """The bound on ``‖e(t)‖`` of Lemma 6 (3.8), vectorized over ``t``.

        Args:
            t: times [s] since the start, ``>= 0``, any shape.
            e0_norm: ``‖e(0)‖`` [m], ``>= 0``.

        Returns:
            The bound [m], an array of the shape of ``t``.

        Raises:
            BoundUnavailable: the bound does not exist (see :meth:`reason_for`).
            ParameterError: negative or NaN ``t``, or a bad ``e0_norm``.
        """
        ta = np.asarray(t, dtype=float)
        require(bool(np.all(ta >= 0.0)), "t", "must be >= 0")
        t_star = self.t_star_bound(e0_norm)  # raises BoundUnavailable
        asym2 = self.c2 / self.c4
        if e0_norm <= self.m:
            start2 = e0_norm**2
            # (start2 − asym2) e^{−c4 t} + asym2 written without the cancellation of a small ‖e(0)‖²
            # against a large asym2 (which put the bound at t = 0 up to 1e-9 m below ‖e(0)‖)
            ex = np.exp(-self.c4 * ta)
            return np.asarray(np.sqrt(np.maximum(start2 * ex - asym2 * np.expm1(-self.c4 * ta), 0.0)))
        a = self.c3 / self.gamma
        first = (e0_norm**2 - a) * np.exp(self.gamma * np.minimum(ta, t_star)) + a
        second = (self.m**2 - asym2) * np.exp(-self.c4 * np.maximum(ta - t_star, 0.0)) + asym2
        sq = np.where(ta <= t_star, first, second)
        return np.asarray(np.sqrt(np.maximum(sq, 0.0)))  # >= 0 by construction; guards rounding only

    def bound_or_none(self, t: ArrayLike, e0_norm: float) -> Optional[FloatArray]:
        """Like :meth:`bound` but ``None`` when the bound does not exist.

        Args:
            t: times [s], ``>= 0``.
            e0_norm: ``‖e(0)‖`` [m].

        Returns:
            The bound or ``None``.

        Raises:
            ParameterError: ``e0_norm`` NaN, infinite or negative (bad input, not a missing bound).
        """
        _check_e0(e0_norm)
        if self.reason_for(e0_norm) is not None:
            return None
        return self.bound(t, e0_norm)
