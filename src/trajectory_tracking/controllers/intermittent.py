"""``intermittent``: the event-triggered input (4.6)/(4.7) with the policy of Chapter 4, bound (4.14).

At each trigger ``t_k`` the controller gets the exact state, plans ``t_f`` and the next trigger
``t_{k+1}`` (:class:`trajectory_tracking.intermittent.IntermittentPolicy`) and applies
``[v, w]ᵀ = J(θ̂)⁻¹ (ż_r + u)`` (4.6) with ``u = ê(t_k) / (t_f − t_k)`` on ``[t_k, t_f]`` (4.7)
and ``θ̂`` of the noiseless model (4.1) in between. Guarantee: ``e_upper`` (4.14) per interval,
the velocity bounds (4.25) and the number of triggers to reach ε (Lemma 9).

Readings: the trigger ``t_{k+1}`` is rounded down to a sample (at least one step after ``t_k``);
the step straddling ``t_f`` is weighted by the fraction of it before ``t_f``; a trigger whose
pose is dropped is retried at the next step.

A late measurement (``RunSetup.request_delays``, ``d`` steps) is propagated to the trigger with
the model (4.1) and the commands sent over those steps, which gives ``ê(t_k)``. With
``delay_bound_s = Δ > 0`` the plan is the delayed policy's
(:class:`trajectory_tracking.intermittent_delay.DelayedPolicy`, bound (D.3)/(D.4), rule
(D.5)-(D.7), count (D.9)); with ``Δ = 0`` Chapter 4's (bit-identical without a delay).
"""

from __future__ import annotations

import math
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from trajectory_tracking import intermittent, intermittent_delay, model
from trajectory_tracking.controllers.base import (
    Controller,
    ControllerRun,
    Estimate,
    Guarantee,
    Measures,
    Param,
    Record,
    RefSample,
    RunSetup,
)
from trajectory_tracking.errors import ParameterError, require

__all__ = ["PLAN_KEYS", "Intermittent", "triggered_command"]

FloatArray = np.ndarray

PLAN_KEYS = ("trial", "step", "t_k", "e_k", "p_k", "t_f", "b1", "b2", "t_next", "case", "guaranteed")
"""The keys of ``SimResult.plans``."""


def triggered_command(theta_hat: Any, l: float, zr_dot: Any, u: Any) -> Tuple[Any, Any]:  # noqa: E741
    """(4.6), (4.8), corrected: ``[v, w]ᵀ = J(θ̂)⁻¹ (ż_r + u)``, ``u`` inside ``J(θ̂)⁻¹``, vectorized.

    Args:
        theta_hat: the model's heading θ̂ [rad] (4.1).
        l: base-point offset ℓ [m].
        zr_dot: ``ż_r`` [m/s], ``(2,)``.
        u: the input (4.7) in force [m/s], ``(2,)`` of arrays or floats.
    """
    return model.jacobian_inv_apply(theta_hat, l, zr_dot[0] + u[0], zr_dot[1] + u[1])


class _Run(ControllerRun):
    def __init__(self, setup: RunSetup) -> None:
        T, S = setup.T, setup.S
        assert setup.epsilon is not None and setup.p is not None
        self.setup = setup
        self.policies = [intermittent.IntermittentPolicy(l=setup.l, n_v_max=setup.n_v_bar[gi],
                                                         n_w_max=setup.n_w_bar[gi],
                                                         epsilon=float(setup.epsilon),
                                                         p=float(setup.p), v_r=setup.v_r_max)
                         for gi in range(setup.G)]
        self.mth = np.full(T, setup.th0)  # the heading θ̂ of the noiseless model (4.1)
        self.next_idx = np.zeros(T, dtype=int)
        self.ux = np.zeros(T)
        self.uy = np.zeros(T)
        self.t_f = np.zeros(T)
        self.plan_id = np.full((S, T), -1)
        self.delay_bound = float(setup.params.get("delay_bound_s", 0.0))
        self.delayed = ([intermittent_delay.DelayedPolicy(pol, self.delay_bound) for pol in self.policies]
                        if self.delay_bound > 0.0 else None)
        keys = PLAN_KEYS + (intermittent_delay.DELAY_KEYS if self.delayed is not None else ())
        self.log: Dict[str, List[FloatArray]] = {key: [] for key in keys}
        self.n_plans = 0
        self.fired = np.zeros(T, dtype=bool)
        rd = setup.request_delays
        self.req = np.asarray(rd)[setup.group] if rd and any(rd) else None  # measurement age [steps]
        # the commands sent, to propagate a late pose
        self.cmd_hist: List[Tuple[FloatArray, FloatArray]] = []
        self.u_seen = np.zeros(T)  # the largest ‖u‖ planned so far: ū of (D.1)

    def step(self, ref: RefSample, est: Estimate) -> Tuple[FloatArray, FloatArray]:
        s, r = ref.s, ref.ref
        h, l, S, group = self.setup.h, self.setup.l, self.setup.S, self.setup.group  # noqa: E741
        fire = self.next_idx == s
        if est.received is not None:  # a dropped pose: the trigger is retried at the next step
            lost = fire & ~est.received
            self.next_idx[lost] = s + 1
            fire = fire & est.received
        self.fired = fire
        if fire.any():
            idx = np.nonzero(fire)[0]
            ex, ey = est.ex, est.ey
            if self.req is None:
                self.mth[idx] = est.theta[idx]  # exact state at t_k: Δ(t_k) = 0
            else:  # measured d steps ago: propagated to t_k with the model (4.1) and the commands sent
                ex, ey = est.ex.copy(), est.ey.copy()
                xb, yb, th = self._propagate(s, idx, est)
                self.mth[idx] = th
                ex[idx], ey[idx] = ref.zr[0] - xb, ref.zr[1] - yb  # ê(t_k) = z_r − ẑ_b (4.3)
            e_norm = np.hypot(ex, ey)
            for gi in np.unique(group[idx]):
                ii = idx[group[idx] == gi]
                if self.delayed is None:
                    plan = self.policies[gi].plan(np.full(len(ii), r.t[s]), e_norm[ii])
                else:  # (D.3)-(D.7) with ū the largest ‖u‖ planned before
                    plan = self.delayed[gi].plan(np.full(len(ii), r.t[s]), e_norm[ii], self.u_seen[ii])
                self.t_f[ii] = plan.t_f
                # (4.7): u = ê(t_k) / (t_f − t_k), ê(t_k) = e(t_k)
                u_k = intermittent.optimal_u(np.stack((ex[ii], ey[ii]), axis=-1), r.t[s], r.t[s],
                                             plan.t_f)
                self.ux[ii], self.uy[ii] = u_k[:, 0], u_k[:, 1]
                self.u_seen[ii] = np.maximum(self.u_seen[ii], np.hypot(u_k[:, 0], u_k[:, 1]))
                # t_{k+1} rounded down to a sample, at least one step ahead
                nxt = np.floor((np.asarray(plan.t_next) - r.t[0]) / h + 1e-9)
                self.next_idx[ii] = np.maximum(np.minimum(nxt, S), s + 1).astype(int)
                self.plan_id[s, ii] = self.n_plans + np.arange(len(ii))
                self.n_plans += len(ii)
                for key, val in (("trial", ii), ("step", np.full(len(ii), s)), ("t_k", plan.t_k),
                                 ("e_k", plan.e_k), ("p_k", plan.p_k), ("t_f", plan.t_f),
                                 ("b1", plan.b1), ("b2", plan.b2), ("t_next", plan.t_next),
                                 ("case", plan.case), ("guaranteed", plan.guaranteed_next_error)):
                    self.log[key].append(np.broadcast_to(np.asarray(val), (len(ii),)).copy())
                if isinstance(plan, intermittent_delay.DelayedTriggerPlan):
                    self.log["drift0"].append(np.broadcast_to(np.asarray(plan.drift0), (len(ii),)).copy())
                    self.log["delay_bound"].append(np.full(len(ii), self.delay_bound))
        self.theta_hat = self.mth
        # u on [t_k, t_f] and 0 after (4.7); the step straddling t_f is weighted by its share
        frac = np.clip((self.t_f - r.t[s]) / h, 0.0, 1.0)
        return triggered_command(self.mth, l, ref.zr_dot, (frac * self.ux, frac * self.uy))

    def _propagate(self, s: int, idx: FloatArray, est: Estimate) -> Tuple[FloatArray, FloatArray, FloatArray]:
        """The pose measured at ``s − d`` carried to step ``s`` by (4.1), the commands sent (Euler, (2.3))."""
        assert self.req is not None
        h, l = self.setup.h, self.setup.l  # noqa: E741
        x, y, th = est.xb[idx].copy(), est.yb[idx].copy(), est.theta[idx].copy()
        d = self.req[idx]
        for q in range(max(s - int(d.max()), 0), s):
            on = q >= s - d  # this trial's window [s − d, s)
            v, w = self.cmd_hist[q][0][idx], self.cmd_hist[q][1][idx]
            x = np.where(on, x + h * (v * np.cos(th) - l * w * np.sin(th)), x)
            y = np.where(on, y + h * (v * np.sin(th) + l * w * np.cos(th)), y)
            th = np.where(on, th + h * w, th)
        return x, y, th

    def advance(self, v: FloatArray, w: FloatArray) -> None:
        self.mth = self.mth + self.setup.h * w  # (4.1): θ̂' = w, w held over the step
        if self.req is not None:
            self.cmd_hist.append((np.asarray(v, dtype=float).copy(), np.asarray(w, dtype=float).copy()))

    def triggers(self) -> Optional[FloatArray]:
        return self.fired


class Intermittent(Controller):
    """Chapter 4's intermittent controller (triggers, model in between)."""

    name = "intermittent"
    title = "(4.6) intermittent"
    parameters = (
        Param("epsilon", "m", 0.2, 0.0, float("inf"), "target radius ε (Lemma 9)", low_open=True,
              own_arg=True),
        Param("p", "-", 0.25, 0.0, 1.0, "margin p added to p_min (4.16), < 1", own_arg=True),
        Param("delay_bound_s", "s", 0.0, 0.0, 10.0,
              "known bound Δ on the measurement delay (D.1)-(D.9); 0: Chapter 4 exactly"),
    )
    measures = Measures(heading="model", triggers=True)
    bound_name = "(4.14)"
    velocity_bound_name = "(4.25)"
    a_priori_v = "feedback"

    def check(self, setup: RunSetup) -> None:
        """ε > 0, p ∈ [0, 1), and a priori noise bounds with η₁ > 0 (4.16)."""
        eps, p = setup.epsilon, setup.p
        require(eps is not None and math.isfinite(eps) and eps > 0, "--epsilon", f"must be > 0, got {eps!r}")
        require(p is not None and math.isfinite(p) and 0.0 <= p < 1.0, "--p", f"must be in [0, 1), got {p!r}")
        for nz in setup.noises:
            require(nz.relative_to != "command", "--noise-relative-to",
                    "the intermittent controller needs a priori noise bounds: use absolute or reference")
            require(nz.a > 0 or nz.b > 0, "--noise-v/--noise-w",
                    "the intermittent policy needs n̄_v > 0 or n̄_w > 0 (η₁ > 0 in (4.16))")
        require(not setup.noise_given, "noise_sequences",
                "the intermittent policy needs a priori noise bounds: give a NoiseModel")

    def triggered_command(self, theta_hat: Any, l: float, zr_dot: Any, u: Any) -> Tuple[Any, Any]:  # noqa: E741
        """(4.6) between triggers (:func:`triggered_command`)."""
        return triggered_command(theta_hat, l, zr_dot, u)

    def start(self, setup: RunSetup) -> ControllerRun:
        """A run; its first trigger is at ``t = 0``."""
        return _Run(setup)

    def guarantee(self, setup: RunSetup, rec: Record, run: ControllerRun) -> Guarantee:
        """(4.14) per interval (and ``η₁ τ + b₂ τ²`` after ``t_f``), (4.25), Lemma 9."""
        assert isinstance(run, _Run)
        ref, l, T, S, G, group = setup.ref, setup.l, setup.T, setup.S, setup.G, setup.group  # noqa: E741
        e0 = float(rec.e_norm[0, 0])
        plans = {key: np.concatenate(val) if val else np.zeros(0) for key, val in run.log.items()}
        plans["trial"] = plans["trial"].astype(int)
        plans["step"] = plans["step"].astype(int)
        active = np.maximum.accumulate(run.plan_id.T, axis=1)  # the plan in force at each sample
        bound = np.empty((T, S))
        v_bound = np.empty((T, S))
        w_bound = np.empty((T, S))
        needed: List[Optional[int]] = []
        xi0s: List[float] = []
        for gi in range(G):
            rows = group == gi
            pol = run.policies[gi]
            a_ = active[rows]
            fields = dict(
                t_k=plans["t_k"][a_], e_k=plans["e_k"][a_], p_k=plans["p_k"][a_], t_f=plans["t_f"][a_],
                b1=plans["b1"][a_], b2=plans["b2"][a_], t_next=plans["t_next"][a_], case=plans["case"][a_],
                guaranteed_next_error=plans["guaranteed"][a_], eta1=pol.eta1)
            if run.delayed is None:
                tp = intermittent.TriggerPlan(**fields)
            else:  # (D.3)/(D.4)
                tp = intermittent_delay.DelayedTriggerPlan(**fields, drift0=plans["drift0"][a_],
                                                           delay_bound=plans["delay_bound"][a_])
            bound[rows] = tp.e_upper(ref.t[None, :])  # (4.14), and η₁ τ + b₂ τ² after t_f
            # (4.25) with the smallest p_k of the run (‖u‖ = η₁ / p_k, see intermittent.velocity_bounds)
            pk_lo = float(plans["p_k"][np.isin(plans["trial"], np.nonzero(rows)[0])].min())
            vb, wb = intermittent.velocity_bounds(ref.v_r, l, pol.eta1, pk_lo)
            v_bound[rows] = np.asarray(vb)[None, :]
            w_bound[rows] = np.asarray(wb)[None, :]
            try:
                if run.delayed is None:
                    needed.append(pol.triggers_needed(e0))  # Lemma 9
                else:  # (D.9) from the group's largest ξ₀ = ‖ê(t₀)‖ + D₀
                    first = np.isin(plans["trial"], np.nonzero(rows)[0]) & (plans["step"] == 0)
                    xi0 = float((plans["e_k"][first] + plans["drift0"][first]).max())
                    xi0s.append(xi0)
                    needed.append(run.delayed[gi].triggers_needed(xi0))
            except ParameterError:
                needed.append(None)
        extra = {"triggers_needed": needed, "eta1": [pol.eta1 for pol in run.policies],
                 "p_bar": [pol.p_bar() for pol in run.policies]}
        if run.delayed is not None:
            extra["xi0"] = xi0s
            extra["delay_bound_s"] = run.delay_bound
        return Guarantee(bound=bound, bound_valid=np.ones(T, dtype=bool), bound_exact=np.zeros(T, dtype=bool),
                         bound_kind="(4.14)", group_kinds=["(4.14)"] * G, reasons=[""] * G, v_bound=v_bound,
                         w_bound=w_bound, plans=plans, extra=extra)

    def tune(self, limits: model.RobotLimits, v_r_max: float, v_r_mean: float) -> Dict[str, float]:
        """No tuning from the limits (ε and p are the user's)."""
        return {}
