"""Offline simulator of the thesis' experiments, vectorized over Monte Carlo trials.

One call of :func:`simulate` runs ``trials`` independent noisy copies of the robot (and, when
``noise``/``delay`` are given as sequences, one group of ``trials`` per entry: Experiment 4's
four levels in a single call). Arrays are shaped ``(trials, steps, ...)``; the only Python loop
is over the time steps, each doing a handful of numpy operations over all trials.

Time discretisation (thesis, "The experiments"): the reference is sampled at step ``h`` (its own
sample period, or ``dt`` after resampling), the reference velocity is the forward difference
``ż_r[t] = (z_r[t+1] − z_r[t]) / h`` (zero at the last sample, :meth:`Trajectory.velocity`) and the controller
at step ``t`` uses reference sample ``t``. Integrators of the robot (2.1) with the command (and
the noise) held over the step:

- ``"euler_base"``: the thesis' own update (its MATLAB code): ``x[t+1] = x[t] + h f(x[t], u[t])``
  on the base-point state ``[z_b, θ]``, ``z_b[t+1] = z_b[t] + h J(θ[t]) u[t]`` (2.3),
  ``θ[t+1] = θ[t] + h w[t]``, the centroid following as ``z_b − ℓ (cos θ, sin θ)`` (2.2). The
  discrete error then obeys ``e[t+1] = e[t] − h K(e[t])`` exactly under (2.7), so the linear
  phase of (2.10) is reproduced to float rounding. Run against the thesis' code with its noise
  sequences, Experiment 4 agrees to 1e-12 m and Experiment 6 has the same trigger instants;
- ``"euler"``: the same Euler step on the centroid state ``[x, y, θ]`` of the written model
  (2.1): the centroid moves along its chord ``h v (cos θ, sin θ)``, so the base point gets an
  extra ``ℓ (e^{i h w} − 1 − i h w)`` per step (``≤ ℓ (h w)²/2``) against the thesis' update.
  It is not the thesis' code: Experiment 4 differs from it by up to 0.8 m (level 4, where
  ``h w`` is large) and Experiment 6's trigger instants shift in some seeds. Kept because under
  it the centroid chord has exactly the direction ``θ[j]``, so (3.3) holds as stated;
- ``"rk4"``: classical Runge-Kutta 4 on (2.1) with the command held over the step (the closest
  of the three to the continuous-time robot with a zero-order-hold command).

``simulate``'s default stays ``"euler"`` (it is the package's general simulator, whose callers,
tests and allowance are stated for it); :mod:`trajectory_tracking.experiments` reproduces the
thesis and passes ``"euler_base"`` explicitly.

Controllers:

- ``"open_loop"``: ``[v, w] = J(θ̂)⁻¹ ż_r`` with ``θ̂`` from an internal noiseless model started at
  the true start pose (no feedback);
- ``"continuous"``: (2.7) with the exact state;
- ``"robust"``: (3.2) with the heading estimate (3.6) from centroid samples delayed by ``δ``;
- ``"intermittent"``: (4.6)/(4.7) with the communication policy of Chapter 4 (exact state at
  the trigger instants, the noiseless model (4.1) in between).

Readings taken (the thesis is silent on them):

- robust (3.2): the error ``e = z_r − z_b`` uses the current base point (as in the proof of (3.8)).
  With no delay (``d = 0``) the controller uses the true heading ``θ[t]``, as the thesis' code
  does (``θ_e = 0``, and the (3.8) bound gets ``max |θ_e| = 0``). A delay ``d = δ / h ≥ 1``
  [steps] acts on the heading, with the reading of
  :class:`trajectory_tracking.robust.HeadingEstimator`: at step ``t`` the newest position sample is
  ``p[t − d]``, the pair ``(p[t−d−1], p[t−d])`` of *centroid* samples gives
  ``θ[t−d−1] = atan2(Δy / v, Δx / v)`` with the commanded ``v`` (the thesis' MATLAB;
  :func:`~trajectory_tracking.robust.estimate_heading` with ``l = 0``), and the commanded turn
  ``h Σ_{i=t−d−1}^{t−1} w[i]`` is added (3.6). The window is ``(d + 1) h``, so (3.3) reads
  ``|θ_e| ≤ (d + 1) h n̄_w``, which is what the (3.8) bound is given (for ``d ≥ 1``). Before a
  pair exists (the first
  ``d + 1`` steps: "before δ has elapsed") and where the direction is undefined (``v = 0``), the
  estimate is the initial measurement ``θ(0)`` dead-reckoned with the commanded ``w``. With the
  ``euler`` integrator the centroid chord has exactly the direction ``θ[j]``, so ``θ_e`` is exactly
  ``h Σ n_w`` over the window.
- intermittent: the trigger ``t_{k+1}`` is rounded *down* to a sample (at least one step after
  ``t_k``), so the bound (4.14) of the current interval covers every sample; ``u`` of (4.7) is
  applied on ``[t_k, t_f]`` with the last step weighted by the fraction of it before ``t_f``.
- command-relative noise: the a priori command bounds are ``|v| ≤ v_r,max + k m`` and
  ``|w| ≤ (v_r,max + k m) / ℓ`` (``‖ż_r + K(e)‖ ≤ v_r + k m`` for any ``θ̂``, cf. (2.15)), which
  give the ``n̄_v, n̄_w`` passed to the guarantees.

Guarantees in discrete time. The thesis' error results are continuous-time statements; the
simulated error is that of a discrete scheme, so the simulator states how it compares them:

- exact solution: for ``continuous`` without noise, (2.10) is the *exact* error of the
  continuous-time closed loop (2.9), not an upper bound. The discrete error deviates from it
  to first order in ``h`` (either side), so it is compared by its deviation
  ``max |‖e‖ − (2.10)|`` (:meth:`SimResult.exact_deviation`), never counted as violations;
- upper bounds ((3.8), ``e_upper`` (4.14)): a sample violates the bound when
  ``‖e‖ > bound + allowance`` (:meth:`SimResult.bound_violations`), where the *discretisation
  allowance* (:attr:`SimResult.discretisation_allowance`, :func:`discretisation_allowance`) is
  the accumulated bound on the integrator's base-point remainder: with the forward-difference
  reference the discrete error obeys ``e[t+1] = e[t] + h ė[t] − r[t]``, ``ė`` the right side of
  (3.9) at the sample, ``r[t]`` the difference between the integrator's base-point step and the
  Euler step ``h J(θ) [v, w]ᵀ`` of (2.3) (executed ``v, w``). ``‖r‖ ≤ ℓ (h w)² / 2`` for
  ``euler``, ``0`` for ``euler_base`` and ``ℓ (h w)² / 2 + |v w| h² / 2 + |v| w⁴ h⁵ / 2880`` for
  ``rk4`` (arc vs chord, plus Simpson's rule). The allowance sums these from ``t = 0`` (from the
  last trigger for the intermittent controller, whose bound restarts at the measured
  ``‖e(t_k)‖``); it credits none of the closed loop's contraction, so it is conservative. It
  does not cover the Euler step of (3.9) itself (``O(h²)`` per step), which the guarantees
  tests find well inside the bounds' margins;
- velocity bounds ((2.15), (4.25)) are algebraic in the sampled ``‖e‖`` and ``p_k``: they hold
  at every sample, with no allowance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from trajectory_tracking import control, intermittent, model, robust
from trajectory_tracking.errors import ParameterError, require
from trajectory_tracking.noise import NO_NOISE, NoiseModel

CONTROLLERS = ("open_loop", "continuous", "robust", "intermittent")
"""Controller names accepted by :func:`simulate`."""

INTEGRATORS = ("euler", "euler_base", "rk4")
"""Integrator names accepted by :func:`simulate` (``euler_base`` is the thesis' own update)."""

HEADING_SOURCES = ("centroid", "centroid_euler", "base")
"""Positions the robust heading estimate (3.6) differences (``heading_source`` of :func:`simulate`)."""

BOUND_TOL = 1e-9
"""Relative tolerance [-] when counting bound violations (float rounding only)."""

ALLOWANCE_FORMULA = {
    "euler": "Σ ℓ (h w)²/2",
    "euler_base": "0",
    "rk4": "Σ ℓ (h w)²/2 + |v w| h²/2 + |v| w⁴ h⁵/2880",
}
"""Per integrator, the accumulated remainder bound of :func:`discretisation_allowance` (text)."""

INTEGRATOR_NAMES = {"euler": "Euler", "euler_base": "base-point Euler", "rk4": "RK4"}
"""Per integrator, its name in prose."""

UNIFORM_TOL = 1e-6
"""Relative spread of the sample periods [-] under which a trajectory counts as uniformly sampled."""

_TINY = 1e-12

_PLAN_KEYS = ("trial", "step", "t_k", "e_k", "p_k", "t_f", "b1", "b2", "t_next", "case", "guaranteed")

FloatArray = np.ndarray


# ----------------------------------------------------------------------------------------------
# reference
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Reference:
    """A sampled reference ready for simulation.

    Attributes:
        t: sample times [s], shape ``(N,)``, uniform with step ``h``.
        zr: positions ``z_r`` [m], shape ``(N, 2)``.
        zr_dot: forward-difference velocity [m/s], shape ``(N, 2)`` (last row zero).
        v_r: reference speed ``‖ż_r‖`` [m/s], shape ``(N,)``.
        h: sample period [s].
    """

    t: FloatArray
    zr: FloatArray
    zr_dot: FloatArray
    v_r: FloatArray
    h: float


def make_reference(traj: Any, dt: Optional[float] = None) -> Reference:
    """Sample a trajectory for simulation at its own period, or at ``dt`` [s] (resampled).

    Args:
        traj: a :class:`trajectory_tracking.trajectory.Trajectory` (``t``, ``xy``, ``sample(t)``).
        dt: step [s]; ``None`` keeps the trajectory's samples (non-uniform samples, e.g. a
            multi-segment trajectory with a stop gap, are resampled at their median period).

    Returns:
        The :class:`Reference`.
    """
    t = np.asarray(traj.t, dtype=float)
    require(len(t) >= 2, "trajectory", f"needs at least 2 samples, got {len(t)}")
    if dt is not None:
        require(math.isfinite(dt) and dt > 0, "--dt", f"must be > 0, got {dt!r}")
    periods = np.diff(t)
    mean_h = float((t[-1] - t[0]) / (len(t) - 1))
    uniform = bool(np.all(np.abs(periods - mean_h) <= UNIFORM_TOL * mean_h))
    if dt is None and uniform:
        h, src = mean_h, traj
    else:
        h = float(dt) if dt is not None else float(np.median(periods))
        src = traj.resample(h)
    tt = np.asarray(src.t, dtype=float) - float(src.t[0])
    zr = np.array(src.xy, dtype=float)
    # forward difference (z[t+1] - z[t]) / h, zero at the last sample (Trajectory.velocity)
    zr_dot = np.array(src.velocity(), dtype=float)
    return Reference(t=np.asarray(tt, dtype=float), zr=zr, zr_dot=zr_dot,
                     v_r=np.hypot(zr_dot[:, 0], zr_dot[:, 1]), h=h)


def reference_heading(ref: Reference) -> float:
    """Direction [rad] of the reference velocity at the first sample where it is non-zero."""
    nz = np.nonzero(ref.v_r > _TINY)[0]
    i = int(nz[0]) if len(nz) else 0
    return float(math.atan2(ref.zr_dot[i, 1], ref.zr_dot[i, 0]))


# ----------------------------------------------------------------------------------------------
# result
# ----------------------------------------------------------------------------------------------
@dataclass
class SimResult:
    """Outcome of :func:`simulate`; per-trial arrays are shaped ``(trials, steps, ...)``.

    Attributes:
        controller: controller name.
        integrator: integrator name.
        t: times [s], ``(S,)``.
        zr: reference ``z_r`` [m], ``(S, 2)``.
        v_r: reference speed [m/s], ``(S,)``.
        zb: base point ``z_b`` [m], ``(T, S, 2)``.
        zc: centroid [m], ``(T, S, 2)``.
        theta: heading θ [rad] (unwrapped), ``(T, S)``.
        theta_hat: the controller's heading (estimate or model) [rad], ``(T, S)``, or None.
        v: commanded ``v`` [m/s], ``(T, S)`` (the last one is computed, not applied).
        w: commanded ``w`` [rad/s], ``(T, S)``.
        n_v: executed noise on ``v`` [m/s], ``(T, S)``.
        n_w: executed noise on ``w`` [rad/s], ``(T, S)``.
        e_norm: ``‖z_r − z_b‖`` [m], ``(T, S)``.
        bound: the guarantee on ``‖e‖`` [m], ``(T, S)``: an upper bound ((3.8), (4.14)), or for the
            rows of ``bound_exact`` the exact continuous-time error (2.10); rows where
            ``bound_valid`` is False hold 0 and must not be used; None when no trial has a bound.
        bound_valid: ``(T,)`` bool, which trials have a bound.
        bound_kind: ``"(2.10)"``, ``"(3.8)"``, ``"(4.14)"`` or ``""``.
        bound_exact: ``(T,)`` bool, trials whose ``bound`` is the exact continuous-time error
            (2.10) (``continuous``, no noise), not an upper bound: compared by deviation
            (:meth:`exact_deviation`), never counted as violations.
        discretisation_allowance: ``(T, S)`` [m], the accumulated bound on the integrator's
            base-point remainder (:func:`discretisation_allowance`): a sample violates an upper
            bound only when ``‖e‖ > bound + discretisation_allowance``.
        bound_reason: per group, why the bound does not exist (``""`` when it does).
        v_bound: bound on ``|v|`` [m/s] ((2.15) or (4.25)), ``(T, S)``, or None.
        w_bound: bound on ``|w|`` [rad/s], ``(T, S)``, or None.
        trigger: ``(T, S)`` bool, the instants the intermittent controller got the state.
        n_v_bar: per group, the noise bound ``n̄_v`` [m/s] used by the guarantees.
        n_w_bar: per group, ``n̄_w`` [rad/s].
        delay_steps: per group, the heading delay [steps].
        group: ``(T,)`` group index of each trial.
        group_labels: a label per group.
        limits: ``(v_max, w_max)`` [m/s, rad/s] of the robot, or None.
        params: the scalar parameters of the run.
        plans: intermittent only: one entry per trigger (all trials), 1-D arrays keyed ``trial``,
            ``step``, ``t_k``, ``e_k``, ``p_k``, ``t_f``, ``b1``, ``b2``, ``t_next``, ``case`` and
            ``guaranteed`` (``e_upper(t_next)``, in case 1 ``e_k − b₁²/(4 b₂)`` (4.19)), in
            trigger order (per trial, increasing in time).
        extra: controller-specific extras (e.g. ``triggers_needed``, ``theta_e_bound``).
    """

    controller: str
    integrator: str
    t: FloatArray
    zr: FloatArray
    v_r: FloatArray
    zb: FloatArray
    zc: FloatArray
    theta: FloatArray
    theta_hat: Optional[FloatArray]
    v: FloatArray
    w: FloatArray
    n_v: FloatArray
    n_w: FloatArray
    e_norm: FloatArray
    bound: Optional[FloatArray]
    bound_valid: FloatArray
    bound_kind: str
    bound_reason: List[str]
    v_bound: Optional[FloatArray]
    w_bound: Optional[FloatArray]
    trigger: FloatArray
    n_v_bar: List[float]
    n_w_bar: List[float]
    delay_steps: List[int]
    group: FloatArray
    group_labels: List[str]
    limits: Optional[Tuple[float, float]]
    bound_exact: FloatArray
    discretisation_allowance: FloatArray
    params: Dict[str, Any] = field(default_factory=dict)
    plans: Optional[Dict[str, FloatArray]] = None
    extra: Dict[str, Any] = field(default_factory=dict)

    @property
    def trials(self) -> int:
        """Number of trials (all groups)."""
        return int(self.e_norm.shape[0])

    @property
    def steps(self) -> int:
        """Number of time steps."""
        return int(self.e_norm.shape[1])

    def _upper_rows(self, rows: Optional[FloatArray]) -> FloatArray:
        """Trials (of ``rows``) whose bound exists and is an upper bound (not the exact (2.10))."""
        sel = self.bound_valid & ~self.bound_exact
        return sel if rows is None else (sel & rows)

    def bound_violations(self, rows: Optional[FloatArray] = None, allowance: bool = True) -> int:
        """Samples where ``‖e‖`` exceeds its upper bound ((3.8), (4.14)).

        Args:
            rows: ``(T,)`` bool, the trials to count (default all).
            allowance: count only excesses beyond :attr:`discretisation_allowance` (the
                violations); ``False`` counts every crossing of the bound (float tolerance
                ``BOUND_TOL`` only), including those within the allowance.

        Returns:
            The number of samples; the exact solution (2.10) is not an upper bound and never
            counts (see :meth:`exact_deviation`).
        """
        if self.bound is None:
            return 0
        sel = self._upper_rows(rows)
        b = self.bound[sel]
        lim = b + BOUND_TOL * np.maximum(1.0, b)
        if allowance:
            lim = lim + self.discretisation_allowance[sel]
        return int(np.sum(self.e_norm[sel] > lim))

    def exact_deviation(self, rows: Optional[FloatArray] = None) -> Optional[float]:
        """``max |‖e‖ − (2.10)|`` [m] over the trials (of ``rows``) compared with the exact solution.

        Returns:
            The largest deviation of the simulated error from the exact continuous-time error
            (2.10), the discretisation (first order in ``h``); None when no such trial.
        """
        if self.bound is None:
            return None
        sel = self.bound_valid & self.bound_exact
        if rows is not None:
            sel = sel & rows
        if not sel.any():
            return None
        return float(np.abs(self.e_norm[sel] - self.bound[sel]).max())

    def summary(self) -> List[Dict[str, Any]]:
        """Per-group metrics.

        Returns:
            One dict per group: ``label``, ``trials``, ``rms`` (RMS over time of ``‖e‖``, mean
            over trials) [m], ``max`` [m], ``final`` (mean final error) [m], ``final_max`` [m],
            ``max_v``/``max_w`` (largest commanded magnitude), ``v_bound``/``w_bound`` (largest
            guaranteed bound, or None), ``v_limit``/``w_limit`` (robot limits, or None),
            ``bound`` (kind or None), ``bound_exact`` (True: ``bound`` is the exact (2.10), not
            an upper bound), ``bound_reason``, ``exact_deviation`` (``max |‖e‖ − (2.10)|`` [m])
            and ``exact_deviation_per_h`` (the same over ``h`` [m/s]) for an exact bound, else
            None, ``allowance`` (largest :attr:`discretisation_allowance` of the group [m]),
            ``bound_violations`` (samples above the upper bound beyond the allowance; None for
            the exact (2.10) or no bound), ``bound_crossings`` (samples above the upper bound
            at all, within the allowance included; None likewise), ``velocity_violations``
            (samples beyond (2.15)/(4.25)), ``triggers`` (mean per trial), ``triggers_total``,
            ``n_v_bar``, ``n_w_bar``, ``delay_steps``.
        """
        out = []
        h = float(self.params.get("h", 0.0)) or None
        for gi, label in enumerate(self.group_labels):
            rows = self.group == gi
            e = self.e_norm[rows]
            has_bound = self.bound is not None and bool(self.bound_valid[rows].all())
            exact = has_bound and bool(self.bound_exact[rows].all())
            dev = self.exact_deviation(rows) if exact else None
            upper = has_bound and not exact
            d: Dict[str, Any] = {
                "label": label,
                "trials": int(rows.sum()),
                "rms": float(np.mean(np.sqrt(np.mean(e ** 2, axis=1)))),
                "max": float(e.max()),
                "final": float(e[:, -1].mean()),
                "final_max": float(e[:, -1].max()),
                "max_v": float(np.abs(self.v[rows]).max()),
                "max_w": float(np.abs(self.w[rows]).max()),
                "v_bound": None if self.v_bound is None else float(self.v_bound[rows].max()),
                "w_bound": None if self.w_bound is None else float(self.w_bound[rows].max()),
                "v_limit": None if self.limits is None else self.limits[0],
                "w_limit": None if self.limits is None else self.limits[1],
                "bound": self.bound_kind_of(gi) if has_bound else None,
                "bound_exact": exact,
                "bound_reason": self.bound_reason[gi],
                "exact_deviation": dev,
                "exact_deviation_per_h": None if dev is None or h is None else dev / h,
                "allowance": float(self.discretisation_allowance[rows].max()),
                "bound_violations": self.bound_violations(rows) if upper else None,
                "bound_crossings": self.bound_violations(rows, allowance=False) if upper else None,
                "velocity_violations": self.velocity_violations(rows),
                "triggers": float(self.trigger[rows].sum(axis=1).mean()),
                "triggers_total": int(self.trigger[rows].sum()),
                "n_v_bar": self.n_v_bar[gi],
                "n_w_bar": self.n_w_bar[gi],
                "delay_steps": self.delay_steps[gi],
            }
            out.append(d)
        return out

    def bound_kind_of(self, group: int) -> str:
        """The kind of error bound of one group (``bound_kind`` may join several with ``/``)."""
        if not self.bound_kind:
            return ""
        rows = self.group == group
        if self.controller == "intermittent":
            return "(4.14)"
        if self.controller in ("continuous", "robust"):
            return "(2.10)" if bool(self.bound_exact[rows].any()) else "(3.8)"
        return self.bound_kind

    def velocity_violations(self, rows: Optional[FloatArray] = None) -> int:
        """Samples where ``|v|`` or ``|w|`` exceeds its guaranteed bound ((2.15) or (4.25))."""
        if self.v_bound is None or self.w_bound is None:
            return 0
        sel = np.ones(self.trials, dtype=bool) if rows is None else rows
        vb, wb = self.v_bound[sel], self.w_bound[sel]
        bad_v = np.abs(self.v[sel]) > vb + BOUND_TOL * np.maximum(1.0, vb)
        bad_w = np.abs(self.w[sel]) > wb + BOUND_TOL * np.maximum(1.0, wb)
        return int(np.sum(bad_v | bad_w))


# ----------------------------------------------------------------------------------------------
# integrators
# ----------------------------------------------------------------------------------------------
def _step(integrator: str, xc: FloatArray, yc: FloatArray, th: FloatArray, v: FloatArray,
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
    if integrator == "euler":  # x[t+1] = x[t] + h f(x[t], u[t]) on (2.1)
        c, s = np.cos(th), np.sin(th)
        return xc + h * v * c, yc + h * v * s, th + h * w
    if integrator == "euler_base":  # z_b[t+1] = z_b[t] + h J(θ[t]) u[t] (2.3), θ[t+1] = θ[t] + h w
        c, s = np.cos(th), np.sin(th)
        xb = xc + l * c + h * (v * c - l * w * s)
        yb = yc + l * s + h * (v * s + l * w * c)
        th2 = th + h * w
        return xb - l * np.cos(th2), yb - l * np.sin(th2), th2
    # rk4 on (2.1): θ is linear in time with (v, w) held, so the stages are explicit
    th_m = th + 0.5 * h * w
    th_e = th + h * w
    c1, s1 = np.cos(th), np.sin(th)
    c2, s2 = np.cos(th_m), np.sin(th_m)
    c4, s4 = np.cos(th_e), np.sin(th_e)
    return (xc + h * v * (c1 + 4.0 * c2 + c4) / 6.0, yc + h * v * (s1 + 4.0 * s2 + s4) / 6.0, th_e)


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
                             l: float, restart: Optional[FloatArray] = None) -> FloatArray:  # noqa: E741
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

    Returns:
        ``(T, S)``: 0 at ``t = 0`` (and at each restart), non-decreasing in between.
    """
    r = step_remainder_bound(integrator, v, w, h, l)
    cum = np.zeros(r.shape)
    cum[:, 1:] = np.cumsum(r[:, :-1], axis=1)
    if restart is not None and np.any(restart):
        S = r.shape[1]
        last = np.maximum.accumulate(np.where(restart, np.arange(S)[None, :], 0), axis=1)
        cum = cum - np.take_along_axis(cum, last, axis=1)
    return cum


# ----------------------------------------------------------------------------------------------
# parameter handling
# ----------------------------------------------------------------------------------------------
def _is_count(x: Any) -> bool:
    """Whether ``x`` is a whole number (``3`` or ``3.0``; not NaN, ±inf or ``2.5``)."""
    try:
        return bool(int(x) == x)
    except (TypeError, ValueError, OverflowError):
        return False


def _as_groups(x: Any, name: str) -> Optional[List[Any]]:
    if x is None:
        return None
    if isinstance(x, (list, tuple)) or (isinstance(x, np.ndarray) and x.ndim == 1):
        require(len(x) >= 1, name, "an empty sequence")
        return list(x)
    return [x]


def _start_pose(ref: Reference, l: float, start: Optional[Sequence[float]],  # noqa: E741
                start_base: Optional[Sequence[float]]) -> Tuple[float, float, float]:
    """Centroid pose ``(x_c, y_c, θ)`` at ``t = 0``."""
    require(start is None or start_base is None, "start", "give either start or start_base, not both")
    if start is not None:
        require(len(start) == 3 and all(math.isfinite(float(a)) for a in start), "--start",
                f"needs three finite numbers X,Y,THETA, got {start!r}")
        return float(start[0]), float(start[1]), float(start[2])
    if start_base is not None:
        require(len(start_base) == 3 and all(math.isfinite(float(a)) for a in start_base), "start_base",
                f"needs three finite numbers, got {start_base!r}")
        xb, yb, th = (float(a) for a in start_base)
        return xb - l * math.cos(th), yb - l * math.sin(th), th
    th = reference_heading(ref)
    return (float(ref.zr[0, 0] - l * math.cos(th)), float(ref.zr[0, 1] - l * math.sin(th)), th)


def _robust_bound(e0: float, k: float, m: float, l: float, v_r_max: float, n_v_bar: float,  # noqa: E741
                  n_w_bar: float, theta_e_max: float, t: FloatArray) -> Tuple[Optional[FloatArray], str]:
    """The (3.8) bound over ``t`` (:class:`~trajectory_tracking.robust.RobustBound`), or why it is absent."""
    rb = robust.RobustBound(k=k, m=m, l=l, v_r_max=v_r_max, n_v_max=n_v_bar, n_w_max=n_w_bar,
                            theta_e_max=theta_e_max)
    why = rb.reason_for(e0)
    if why is not None:
        return None, why
    return np.asarray(rb.bound(t, e0), dtype=float), ""


# ----------------------------------------------------------------------------------------------
# the simulator
# ----------------------------------------------------------------------------------------------
def simulate(
    traj: Any,
    controller: str = "continuous",
    *,
    l: float,  # noqa: E741
    k: float = 1.0,
    m: float = 1.0,
    dt: Optional[float] = None,
    start: Optional[Sequence[float]] = None,
    start_base: Optional[Sequence[float]] = None,
    noise: Union[NoiseModel, Sequence[NoiseModel]] = NO_NOISE,
    delay_steps: Union[int, Sequence[int], None] = None,
    delay_s: Union[float, Sequence[float], None] = None,
    epsilon: Optional[float] = None,
    p: Optional[float] = None,
    trials: int = 1,
    seed: Optional[int] = None,
    integrator: str = "euler",
    limits: Optional[Tuple[float, float]] = None,
    group_labels: Optional[Sequence[str]] = None,
    noise_bounds: str = "a_priori",
    clamp: bool = False,
    progress: Optional[Callable[[int], None]] = None,
    heading_source: str = "centroid",
    start_offsets: Optional[FloatArray] = None,
    noise_sequences: Optional[Tuple[FloatArray, FloatArray, FloatArray, FloatArray]] = None,
) -> SimResult:
    """Simulate ``trials`` runs of a controller on a trajectory (vectorized over trials).

    ``noise`` and the delay may be sequences of equal length ``G`` (levels); then ``G`` groups of
    ``trials`` trials each are simulated together (``G × trials`` rows).

    Args:
        traj: the reference (:class:`trajectory_tracking.trajectory.Trajectory`) or a
            :class:`Reference`.
        controller: one of :data:`CONTROLLERS`.
        l: base-point offset ℓ [m], ``> 0`` (2.2).
        k: gain [1/s], ``> 0`` (2.8).
        m: saturation radius [m], ``>= 0`` (2.8).
        dt: step [s]; ``None``: the trajectory's sample period.
        start: centroid pose ``(x_c, y_c, θ)`` at ``t = 0`` [m, m, rad]; default: base point on
            ``z_r(0)`` and ``θ`` along the reference direction.
        start_base: alternatively the base-point pose ``(x_b, y_b, θ)``.
        noise: a :class:`~trajectory_tracking.noise.NoiseModel` or one per group.
        delay_steps: heading delay ``δ`` [steps] (robust controller), or one per group.
        delay_s: the delay in seconds instead (rounded to steps).
        epsilon: target radius ε [m] (intermittent).
        p: margin ``p ∈ [0, 1)`` added to ``p_min`` (intermittent, (4.16)).
        trials: trials per group.
        seed: seed of the :class:`numpy.random.Generator`.
        integrator: one of :data:`INTEGRATORS`.
        limits: robot limits ``(v_max, w_max)`` [m/s, rad/s] for the summary (clipped only with
            ``clamp``).
        group_labels: a label per group.
        noise_bounds: for command-relative noise, which ``n̄_v, n̄_w`` the guarantees get:
            ``"a_priori"`` (from ``|v| ≤ v_r,max + k m``, ``|w| ≤ (v_r,max + k m) / ℓ``, known
            before the run) or ``"observed"`` (``a`` and ``b`` times the largest commanded
            ``|v|``, ``|w|`` of the group: every trial's noise satisfies (3.1) with them, so
            Lemma 6 applies to it, but they are known only after the run). Absolute and
            reference-relative noise have exact a priori bounds either way.
        clamp: saturate the commands to ``limits`` (:func:`trajectory_tracking.model.clamp_command`)
            as a real robot does; the guarantees assume unclipped commands, so trials whose
            commands were clipped get no error bound (the reason says so).
        progress: called with the number of steps done after each step (e.g. a progress bar).
        heading_source: robust controller: which positions (3.6) differences: ``"centroid"``
            (the thesis' MATLAB, a rigid body on the centroid) or ``"base"`` (base-point samples,
            direction corrected by the commanded ``atan2(ℓ w, v)``, see
            :func:`~trajectory_tracking.robust.estimate_heading`; exact without noise under
            ``euler_base``, but the noise then also tilts the chord, beyond (3.3)), or
            ``"centroid_euler"`` (the thesis' Experiment 3 code: a centroid integrated on its own
            with the Euler step of (2.1) from the same θ and executed velocities, whose chord has
            the direction ``θ[j]`` exactly). Without delay the controller uses the true θ.
        start_offsets: ``(G × trials, 2)`` [m], a displacement of each trial's base point from
            the start (heading unchanged), e.g. a random initial error; each trial's (3.8)
            bound starts from its own ``‖e(0)‖``.
        noise_sequences: explicit noise instead of drawing it from ``noise``:
            ``(n_v_add, n_w_add, n_v_mul, n_w_mul)``, each ``(G × trials, steps)``; the robot
            executes ``v + n_v_add + n_v_mul v`` and ``w + n_w_add + n_w_mul w`` (e.g. another
            program's noise, or a biased noise). The guarantees then get the largest executed
            ``|n_v|``, ``|n_w|`` of each group as ``n̄_v``, ``n̄_w`` (known only after the run).

    Returns:
        The :class:`SimResult`.

    Raises:
        ParameterError: a bad parameter (named in the message).
    """
    require(controller in CONTROLLERS, "--controller",
            f"must be one of {', '.join(CONTROLLERS)}, got {controller!r}")
    require(integrator in INTEGRATORS, "--integrator",
            f"must be one of {', '.join(INTEGRATORS)}, got {integrator!r}")
    model.check_l(l)
    control.check_gains(k, m)
    require(_is_count(trials) and trials >= 1, "--trials", f"must be an integer >= 1, got {trials!r}")
    trials = int(trials)
    ref = traj if isinstance(traj, Reference) else make_reference(traj, dt)
    h = ref.h
    S = len(ref.t)

    noises = _as_groups(noise, "noise") or [NO_NOISE]
    for nz in noises:
        require(isinstance(nz, NoiseModel), "noise", f"must be a NoiseModel, got {nz!r}")
    require(delay_steps is None or delay_s is None, "--delay", "give --delay or --delay-steps, not both")
    if delay_s is not None:
        dls = _as_groups(delay_s, "--delay") or [0.0]
        for d in dls:
            require(math.isfinite(float(d)) and float(d) >= 0, "--delay", f"must be >= 0 s, got {d!r}")
        delays = [round(float(d) / h) for d in dls]
    else:
        dl = _as_groups(delay_steps, "--delay-steps") or [0]
        for d in dl:
            require(_is_count(d) and d >= 0, "--delay-steps", f"must be an integer >= 0, got {d!r}")
        delays = [int(d) for d in dl]
    G = max(len(noises), len(delays))
    require(len(noises) in (1, G) and len(delays) in (1, G), "noise/delay",
            f"per-group sequences must have the same length, got {len(noises)} and {len(delays)}")
    noises = noises * G if len(noises) == 1 else noises
    delays = delays * G if len(delays) == 1 else delays
    if group_labels is None:
        labels = [f"level {i + 1}" for i in range(G)] if G > 1 else ["all"]
    else:
        labels = [str(s) for s in group_labels]
        require(len(labels) == G, "group_labels", f"needs {G} labels, got {len(labels)}")
    if controller == "intermittent":
        require(epsilon is not None and math.isfinite(epsilon) and epsilon > 0, "--epsilon",
                f"must be > 0, got {epsilon!r}")
        require(p is not None and math.isfinite(p) and 0.0 <= p < 1.0, "--p",
                f"must be in [0, 1), got {p!r}")
        for nz in noises:
            require(nz.relative_to != "command", "--noise-relative-to",
                    "the intermittent controller needs a priori noise bounds: use absolute or reference")
            require(nz.a > 0 or nz.b > 0, "--noise-v/--noise-w",
                    "the intermittent policy needs n̄_v > 0 or n̄_w > 0 (η₁ > 0 in (4.16))")
    require(noise_sequences is None or controller != "intermittent", "noise_sequences",
            "the intermittent policy needs a priori noise bounds: give a NoiseModel")
    require(heading_source in HEADING_SOURCES, "heading_source",
            f"must be one of {', '.join(HEADING_SOURCES)}, got {heading_source!r}")
    require(noise_bounds in ("a_priori", "observed"), "noise_bounds",
            f"must be 'a_priori' or 'observed', got {noise_bounds!r}")
    if limits is not None:
        require(limits[0] > 0 and limits[1] > 0, "--v-max/--w-max", f"must be > 0, got {limits!r}")
    require(not clamp or limits is not None, "clamp", "needs limits")
    robot = None
    if clamp and limits is not None:
        robot = model.RobotLimits(v_max=float(limits[0]), w_max=float(limits[1]), l=l)

    T = G * trials
    group = np.repeat(np.arange(G), trials)
    rng = np.random.default_rng(seed)

    # --- noise, drawn up front (per trial, (T, S)), stored time-major (S, T) like every buffer
    # of the loop below, so that each step reads and writes contiguous rows
    v_r_max = float(ref.v_r.max())
    cmd_v_max = v_r_max + k * m  # a priori |v| bound, any θ̂ (cf. (2.15))
    if controller == "open_loop":
        cmd_v_max = v_r_max
    nv_add = np.zeros((S, T))
    nw_add = np.zeros((S, T))
    nv_mul = np.zeros((S, T))
    nw_mul = np.zeros((S, T))
    n_v_bar: List[float] = []
    n_w_bar: List[float] = []
    any_mul = False
    for gi, nz in enumerate(noises):
        rows = slice(gi * trials, (gi + 1) * trials)
        if noise_sequences is not None:  # given noise: the bounds are the executed ones, below
            n_v_bar.append(0.0)
            n_w_bar.append(0.0)
            continue
        xi_v, xi_w = nz.unit(rng, trials, S, h)
        a_v, a_w = nz.scale(xi_v, xi_w, ref.v_r, l)
        if nz.relative_to == "command":
            nv_mul[:, rows], nw_mul[:, rows] = a_v.T, a_w.T
            any_mul = any_mul or not nz.is_zero
        else:
            nv_add[:, rows], nw_add[:, rows] = a_v.T, a_w.T
        nb = nz.bounds(v_r_max, l, v_cmd_max=cmd_v_max, w_cmd_max=cmd_v_max / l)
        n_v_bar.append(nb[0])
        n_w_bar.append(nb[1])
    if noise_sequences is not None:
        require(len(noise_sequences) == 4, "noise_sequences", "needs (n_v_add, n_w_add, n_v_mul, n_w_mul)")
        seqs = [np.asarray(a, dtype=float) for a in noise_sequences]
        for a in seqs:
            require(a.shape == (T, S) and bool(np.all(np.isfinite(a))), "noise_sequences",
                    f"each must be finite and shaped (trials, steps) = {(T, S)}, got {a.shape}")
        nv_add, nw_add, nv_mul, nw_mul = (np.ascontiguousarray(a.T) for a in seqs)
        any_mul = bool(np.any(nv_mul != 0) or np.any(nw_mul != 0))

    # --- start ---------------------------------------------------------------------------------
    x0, y0, th0 = _start_pose(ref, l, start, start_base)
    xc = np.full(T, x0)
    yc = np.full(T, y0)
    th = np.full(T, th0)
    if start_offsets is not None:
        off = np.asarray(start_offsets, dtype=float)
        require(off.shape == (T, 2) and bool(np.all(np.isfinite(off))), "start_offsets",
                f"must be finite and shaped (trials, 2) = {(T, 2)}, got {off.shape}")
        xc = xc + off[:, 0]
        yc = yc + off[:, 1]

    # time-major buffers (S, T), transposed to (T, S) views after the loop
    zb_h = np.empty((S, T, 2))
    zc_h = np.empty((S, T, 2))
    th_h = np.empty((S, T))
    v_h = np.empty((S, T))
    w_h = np.empty((S, T))
    nv_h = np.empty((S, T))
    nw_h = np.empty((S, T))
    e_h = np.empty((S, T))
    trig = np.zeros((S, T), dtype=bool)
    clipped = np.zeros(T, dtype=bool)
    thh_h: Optional[FloatArray] = None if controller == "continuous" else np.empty((S, T))

    zr, zrd = ref.zr, ref.zr_dot
    rows_all = np.arange(T)
    dly = np.asarray(delays)[group]  # (T,) heading delay per trial [steps]
    # robust: direction history and cumulative commanded rotation h Σ w
    if controller == "robust":
        wcum = np.zeros((S + 1, T))  # h Σ_{i<s} w[i]
    # open loop / intermittent: the heading θ̂ of the internal noiseless model (4.1). Its position
    # ẑ_b is not needed: the input (4.6) uses θ̂ only, u of (4.7) is fixed at the trigger.
    mth = th.copy()
    # intermittent state: the plan in force per trial, and a log of every plan
    if controller == "intermittent":
        assert epsilon is not None and p is not None
        policies = [intermittent.IntermittentPolicy(l=l, n_v_max=n_v_bar[gi], n_w_max=n_w_bar[gi],
                                                    epsilon=float(epsilon), p=float(p), v_r=v_r_max)
                    for gi in range(G)]
        next_idx = np.zeros(T, dtype=int)
        ux = np.zeros(T)
        uy = np.zeros(T)
        t_f = np.zeros(T)
        plan_id = np.full((S, T), -1)
        log: Dict[str, List[FloatArray]] = {key: [] for key in _PLAN_KEYS}
        n_plans = 0

    for s in range(S):
        cs, sn = np.cos(th), np.sin(th)
        xb = xc + l * cs
        yb = yc + l * sn
        ex = zr[s, 0] - xb
        ey = zr[s, 1] - yb
        zb_h[s, :, 0] = xb
        zb_h[s, :, 1] = yb
        zc_h[s, :, 0] = xc
        zc_h[s, :, 1] = yc
        th_h[s] = th
        e_h[s] = np.hypot(ex, ey)

        if controller == "continuous":  # (2.7), exact state
            v, w = control.continuous_control(th, l, zrd[s], np.stack((ex, ey), axis=-1), k, m)
        elif controller == "robust":  # (3.2) with θ̂ of (3.6); δ = 0: the true θ (the thesis' code)
            dead = np.full(T, th0) if s == 0 else thh_h[s - 1] + h * w_h[s - 1]  # type: ignore[index]
            j = s - 1 - dly  # the newest pair (p[j], p[j+1] = p[t - d]) gives θ[j]
            ok = j >= 0
            if ok.any():
                jj = np.where(ok, j, 0)
                turn = wcum[s] - wcum[jj, rows_all]
                if heading_source == "centroid_euler":
                    # a centroid Euler-integrated on its own from the same θ and executed (v, w),
                    # (2.1): its chord is h (v + n_v)(cos θ[j], sin θ[j]); atan2(Δy / v, Δx / v)
                    # gives θ[j], turned by π where the noise reversed the commanded v
                    vj = v_h[jj, rows_all]
                    flip = (vj + nv_h[jj, rows_all]) * vj < 0.0
                    est = np.where(np.abs(vj) > _TINY,
                                   th_h[jj, rows_all] + np.where(flip, math.pi, 0.0) + turn, dead)
                elif heading_source == "centroid":  # the thesis' atan2(Δy_c / v, Δx_c / v)
                    est = robust.estimate_heading(zc_h[jj, rows_all], zc_h[jj + 1, rows_all],
                                                  v_h[jj, rows_all], turn, l=0.0, fallback=dead)
                else:  # base-point chord, corrected by atan2(ℓ w, v)
                    est = robust.estimate_heading(zb_h[jj, rows_all], zb_h[jj + 1, rows_all],
                                                  v_h[jj, rows_all], turn, w=w_h[jj, rows_all], l=l,
                                                  fallback=dead)
                thh = np.where(ok, est, dead)
            else:
                thh = dead
            thh = np.where(dly == 0, th, thh)  # no delay: the true heading, θ_e = 0
            thh_h[s] = thh  # type: ignore[index]
            v, w = robust.robust_control(thh, l, zrd[s], np.stack((ex, ey), axis=-1), k, m)
        elif controller == "open_loop":  # J(θ̂)⁻¹ ż_r, θ̂ from the noiseless model
            thh_h[s] = mth  # type: ignore[index]
            v, w = model.jacobian_inv_apply(mth, l, zrd[s, 0], zrd[s, 1])
        else:  # intermittent (4.6)/(4.7)
            fire = next_idx == s
            if fire.any():
                idx = np.nonzero(fire)[0]
                mth[idx] = th[idx]  # exact state at t_k: Δ(t_k) = 0
                trig[s, idx] = True
                for gi in np.unique(group[idx]):
                    ii = idx[group[idx] == gi]
                    plan = policies[gi].plan(np.full(len(ii), ref.t[s]), e_h[s, ii])
                    t_f[ii] = plan.t_f
                    # (4.7): u = ê(t_k) / (t_f − t_k), ê(t_k) = e(t_k)
                    u_k = intermittent.optimal_u(np.stack((ex[ii], ey[ii]), axis=-1), ref.t[s], ref.t[s],
                                                 plan.t_f)
                    ux[ii], uy[ii] = u_k[:, 0], u_k[:, 1]
                    # t_{k+1} rounded down to a sample, at least one step ahead
                    nxt = np.floor((np.asarray(plan.t_next) - ref.t[0]) / h + 1e-9)
                    next_idx[ii] = np.maximum(np.minimum(nxt, S), s + 1).astype(int)
                    plan_id[s, ii] = n_plans + np.arange(len(ii))
                    n_plans += len(ii)
                    for key, val in (("trial", ii), ("step", np.full(len(ii), s)), ("t_k", plan.t_k),
                                     ("e_k", plan.e_k), ("p_k", plan.p_k), ("t_f", plan.t_f),
                                     ("b1", plan.b1), ("b2", plan.b2), ("t_next", plan.t_next),
                                     ("case", plan.case), ("guaranteed", plan.guaranteed_next_error)):
                        log[key].append(np.broadcast_to(np.asarray(val), (len(ii),)).copy())
            thh_h[s] = mth  # type: ignore[index]
            # u on [t_k, t_f] and 0 after (4.7); the step straddling t_f is weighted by its share
            frac = np.clip((t_f - ref.t[s]) / h, 0.0, 1.0)
            # (4.6), (4.8), corrected: u inside J(θ̂)⁻¹
            v, w = model.jacobian_inv_apply(mth, l, zrd[s, 0] + frac * ux, zrd[s, 1] + frac * uy)

        v = np.asarray(v, dtype=float)
        w = np.asarray(w, dtype=float)
        if robot is not None:
            vc, wc = model.clamp_command(v, w, robot)
            clipped |= (vc != v) | (wc != w)
            v, w = np.asarray(vc, dtype=float), np.asarray(wc, dtype=float)
        v_h[s] = v
        w_h[s] = w
        # executed velocities (3.1)
        if any_mul:
            nv = nv_add[s] + nv_mul[s] * v
            nw = nw_add[s] + nw_mul[s] * w
        else:
            nv = nv_add[s]
            nw = nw_add[s]
        nv_h[s] = nv
        nw_h[s] = nw
        if progress is not None:
            progress(s + 1)
        if s == S - 1:
            break
        xc_n, yc_n, th_n = _step(integrator, xc, yc, th, v + nv, w + nw, h, l)
        if controller == "robust":
            wcum[s + 1] = wcum[s] + h * w
        elif controller in ("open_loop", "intermittent"):  # the noiseless model (4.1): θ̂' = w
            mth = mth + h * w  # the heading of every integrator's step (w held over the step)
        xc, yc, th = xc_n, yc_n, th_n

    # back to (T, S, ...) (views of the time-major buffers)
    zb_h, zc_h = zb_h.transpose(1, 0, 2), zc_h.transpose(1, 0, 2)
    th_h, v_h, w_h, nv_h, nw_h, e_h, trig = th_h.T, v_h.T, w_h.T, nv_h.T, nw_h.T, e_h.T, trig.T
    if thh_h is not None:
        thh_h = thh_h.T
    if controller == "intermittent":
        plan_id = plan_id.T

    # --- guarantees ------------------------------------------------------------------------
    if noise_sequences is not None:
        for gi in range(G):
            rows = group == gi
            n_v_bar[gi] = float(np.abs(nv_h[rows]).max())
            n_w_bar[gi] = float(np.abs(nw_h[rows]).max())
    elif noise_bounds == "observed":
        for gi, nz in enumerate(noises):
            if nz.relative_to == "command":
                rows = group == gi
                n_v_bar[gi] = float(nz.a * np.abs(v_h[rows]).max())
                n_w_bar[gi] = float(nz.b * np.abs(w_h[rows]).max())
    bound: Optional[FloatArray] = None
    plans: Optional[Dict[str, FloatArray]] = None
    bound_valid = np.zeros(T, dtype=bool)
    bound_exact = np.zeros(T, dtype=bool)
    bound_kind = ""
    reasons = [""] * G
    v_bound: Optional[FloatArray] = None
    w_bound: Optional[FloatArray] = None
    extra: Dict[str, Any] = {}
    e0 = float(e_h[0, 0])
    tt = ref.t - ref.t[0]
    if controller in ("continuous", "robust"):
        v_bound, w_bound = control.velocity_bounds(ref.v_r[None, :], e_h, k, m, l)  # (2.15)
        v_bound = np.asarray(v_bound)
        w_bound = np.asarray(w_bound)
        bound = np.zeros((T, S))
        theta_e_bounds = []
        for gi in range(G):
            rows = group == gi
            noiseless = noises[gi].is_zero if noise_sequences is None else (
                n_v_bar[gi] == 0.0 and n_w_bar[gi] == 0.0)
            # (3.3) over the estimator's window (d + 1) h (HeadingEstimator.window_s reading);
            # no delay: the true heading, window 0
            window_s = (delays[gi] + 1) * h if controller == "robust" and delays[gi] > 0 else 0.0
            theta_e_max = robust.heading_error_bound(window_s, n_w_bar[gi])
            theta_e_bounds.append(theta_e_max)
            # each trial's own ‖e(0)‖ (they differ with start_offsets)
            e0s = e_h[:, 0] if start_offsets is not None else np.full(T, e0)
            if noiseless and controller == "continuous":
                for i in np.nonzero(rows)[0]:
                    bound[i] = np.asarray(control.exact_error_norm(tt, float(e0s[i]), k, m))  # (2.10)
                bound_valid[rows] = True
                bound_exact[rows] = True  # the exact continuous-time error, not an upper bound
                kind = "(2.10)"
            else:
                kind = "(3.8)"
                for e0_i in np.unique(e0s[rows]):
                    b, why = _robust_bound(float(e0_i), k, m, l, v_r_max, n_v_bar[gi], n_w_bar[gi],
                                           theta_e_max, tt)
                    sel = rows & (e0s == e0_i)
                    if b is None:
                        reasons[gi] = reasons[gi] or why
                    else:
                        bound[sel] = b[None, :]
                        bound_valid[sel] = True
            bound_kind = kind if not bound_kind or bound_kind == kind else bound_kind + "/" + kind
        extra["theta_e_bound"] = theta_e_bounds
        if not bound_valid.any():
            bound = None
    elif controller == "intermittent":
        plans = {key: np.concatenate(val) if val else np.zeros(0) for key, val in log.items()}
        plans["trial"] = plans["trial"].astype(int)
        plans["step"] = plans["step"].astype(int)
        active = np.maximum.accumulate(plan_id, axis=1)  # the plan in force at each sample
        bound = np.empty((T, S))
        v_bound = np.empty((T, S))
        w_bound = np.empty((T, S))
        needed: List[Optional[int]] = []
        for gi in range(G):
            rows = group == gi
            pol = policies[gi]
            a_ = active[rows]
            tp = intermittent.TriggerPlan(
                t_k=plans["t_k"][a_], e_k=plans["e_k"][a_], p_k=plans["p_k"][a_], t_f=plans["t_f"][a_],
                b1=plans["b1"][a_], b2=plans["b2"][a_], t_next=plans["t_next"][a_], case=plans["case"][a_],
                guaranteed_next_error=plans["guaranteed"][a_], eta1=pol.eta1)
            bound[rows] = tp.e_upper(ref.t[None, :])  # (4.14), and η₁ τ + b₂ τ² after t_f
            # (4.25) with the smallest p_k of the run (‖u‖ = η₁ / p_k, see intermittent.velocity_bounds)
            pk_lo = float(plans["p_k"][np.isin(plans["trial"], np.nonzero(rows)[0])].min())
            vb, wb = intermittent.velocity_bounds(ref.v_r, l, pol.eta1, pk_lo)
            v_bound[rows] = np.asarray(vb)[None, :]
            w_bound[rows] = np.asarray(wb)[None, :]
            try:
                needed.append(pol.triggers_needed(e0))  # Lemma 9
            except ParameterError:
                needed.append(None)
        bound_valid[:] = True
        bound_kind = "(4.14)"
        extra["triggers_needed"] = needed
        extra["eta1"] = [pol.eta1 for pol in policies]
        extra["p_bar"] = [pol.p_bar() for pol in policies]
    else:
        reasons = ["open loop: no guarantee"] * G

    if clipped.any() and bound is not None:
        bound_valid &= ~clipped
        for gi in range(G):
            if clipped[group == gi].any() and not reasons[gi]:
                n_clip = int(clipped[group == gi].sum())
                reasons[gi] = (f"commands clipped to the limits in {n_clip} trial(s):"
                               " the guarantee assumes unclipped commands")
        if not bound_valid.any():
            bound = None
    extra["clipped_trials"] = int(clipped.sum())
    # executed velocities (3.1); the intermittent bound (4.14) restarts at every trigger
    allowance = discretisation_allowance(integrator, v_h + nv_h, w_h + nw_h, h, l,
                                         restart=trig if controller == "intermittent" else None)
    return SimResult(
        controller=controller, integrator=integrator, t=tt, zr=zr, v_r=ref.v_r, zb=zb_h, zc=zc_h,
        theta=th_h, theta_hat=thh_h, v=v_h, w=w_h, n_v=nv_h, n_w=nw_h, e_norm=e_h, bound=bound,
        bound_valid=bound_valid, bound_kind=bound_kind, bound_reason=reasons, v_bound=v_bound,
        w_bound=w_bound, trigger=trig, n_v_bar=n_v_bar, n_w_bar=n_w_bar, delay_steps=delays,
        group=group, group_labels=labels,
        limits=None if limits is None else (float(limits[0]), float(limits[1])),
        bound_exact=bound_exact, discretisation_allowance=allowance,
        params={"l": l, "k": k, "m": m, "h": h, "trials": trials, "seed": seed, "epsilon": epsilon, "p": p,
                "start": (x0, y0, th0), "noise": [nz.describe() for nz in noises],
                "noise_bounds": noise_bounds, "heading_source": heading_source},
        plans=plans, extra=extra,
    )
