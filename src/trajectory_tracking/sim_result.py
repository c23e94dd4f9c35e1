"""The outcome of the offline simulator: :class:`SimResult` and its metrics.

The guarantees in discrete time (upper bounds with the discretisation allowance, the exact
solution (2.10) compared by its deviation, the velocity bounds at every sample) are described in
:mod:`trajectory_tracking.simulation`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

__all__ = ["BOUND_TOL", "SimResult"]

BOUND_TOL = 1e-9
"""Relative tolerance [-] when counting bound violations (float rounding only)."""

FloatArray = np.ndarray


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
        extra: controller-specific extras (e.g. ``triggers_needed``, ``theta_e_bound``), and
            ``clipped_trials``, ``clipped`` (``(T, S)`` bool, the samples whose command the clamp
            changed), ``step_time_s`` (the controller's compute time per step and trial [s]),
            ``pose_drop`` (per group) and ``poses_received`` (``(T,)``, the fresh poses of each trial).
        group_bound_kinds: per group, the kind of its error bound (``""`` for none).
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
    group_bound_kinds: Optional[List[str]] = None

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
        if self.group_bound_kinds is not None:
            return self.group_bound_kinds[group]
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

