"""``continuous``: the state feedback (2.7) with the exact state, and the (2.10)/(3.8) guarantees.

``[v, w]ᵀ = J(θ)⁻¹ (ż_r + K(e))`` (2.7) with the saturated gain (2.8); gains tuned to the robot's
limits by (2.18). Its guarantee: without noise the exact error (2.10), with noise the tube (3.8)
(with ``θ_e = 0``); the commands obey (2.15).
"""

from __future__ import annotations

from typing import Any, Dict, List, Optional, Tuple, Type

import numpy as np

from trajectory_tracking import control, model, robust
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

__all__ = ["Continuous", "FeedbackRun", "feedback_guarantee", "robust_bound"]

FloatArray = np.ndarray

GAIN_PARAMS = (
    Param("k", "1/s", 1.0, 0.0, float("inf"), "gain k of (2.8)", low_open=True, own_arg=True),
    Param("m", "m", 1.0, 0.0, float("inf"), "saturation radius m of (2.8)", own_arg=True),
)
"""The gains of (2.8) (``simulate`` takes them as ``k``, ``m``)."""


def tune_feedback(limits: model.RobotLimits, v_r_max: float) -> Dict[str, float]:
    """``k``, ``m`` with ``m k ≤ min(v_max, ℓ w_max) − v_r,max`` (2.18) (:func:`control.tune_gains`)."""
    k, m = control.tune_gains(limits, v_r_max)
    return {"k": k, "m": m}


class FeedbackRun(ControllerRun):
    """A run of ``J(θ)⁻¹ (ż_r + K(e))`` (2.7) on the estimate's heading (the exact one here).

    :class:`~trajectory_tracking.controllers.robust.Robust`'s run is this one with the law (3.2)
    on ``θ̂`` (3.6) and the heading it used recorded (``records_heading``).
    """

    records_heading = False
    """Keep the heading of the last step in ``theta_hat`` (the simulator records it)."""

    def __init__(self, setup: RunSetup) -> None:
        self.l, self.k, self.m = setup.l, setup.k, setup.m

    def law(self, theta: Any, zr_dot: Any, ex: Any, ey: Any, e_norm: Any = None) -> Tuple[Any, Any]:
        """(2.7), exact state (the error ``(ex, ey)``, its norm when known)."""
        return control.continuous_control_xy(theta, self.l, zr_dot, ex, ey, self.k, self.m, e_norm)

    def step(self, ref: RefSample, est: Estimate) -> Tuple[FloatArray, FloatArray]:
        """The law on the estimate's heading and the error ``z_r − z_b``."""
        if self.records_heading:
            self.theta_hat = est.theta
        v, w = self.law(est.theta, ref.zr_dot, est.ex, est.ey, est.e_norm)
        return v, w


class Continuous(Controller):
    """(2.7) with the exact state (the thesis' Chapter 2).

    :class:`~trajectory_tracking.controllers.robust.Robust` is this controller with the heading
    estimate: its run (``run_type``) and its guarantee's two choices below differ.
    """

    name = "continuous"
    title = "(2.7) exact state"
    parameters = GAIN_PARAMS
    measures = Measures(heading="true")
    bound_name = "(2.10)/(3.8)"
    velocity_bound_name = "(2.15)"
    a_priori_v = "feedback"
    run_type: Type[FeedbackRun] = FeedbackRun
    exact_when_noiseless = True
    """A noiseless group gets the exact error (2.10) (the exact state), not the tube (3.8)."""
    estimate_delays = False
    """The tube's heading error (3.3) over the estimate's window (setup.delays); False: none."""

    def tune(self, limits: model.RobotLimits, v_r_max: float, v_r_mean: float) -> Dict[str, float]:
        """(2.18)."""
        return tune_feedback(limits, v_r_max)

    def start(self, setup: RunSetup) -> ControllerRun:
        """A run of the law (``run_type``)."""
        return self.run_type(setup)

    def guarantee(self, setup: RunSetup, rec: Record, run: ControllerRun) -> Guarantee:
        """(2.15); (2.10) without noise (``exact_when_noiseless``), (3.8) with it."""
        return feedback_guarantee(setup, rec, exact_when_noiseless=self.exact_when_noiseless,
                                  delays=setup.delays if self.estimate_delays else None)


def robust_bound(e0: float, k: float, m: float, l: float, v_r_max: float, n_v_bar: float,  # noqa: E741
                 n_w_bar: float, theta_e_max: float, t: FloatArray) -> Tuple[Optional[FloatArray], str]:
    """The (3.8) bound over ``t`` (:class:`~trajectory_tracking.robust.RobustBound`), or why it is absent."""
    rb = robust.RobustBound(k=k, m=m, l=l, v_r_max=v_r_max, n_v_max=n_v_bar, n_w_max=n_w_bar,
                            theta_e_max=theta_e_max)
    why = rb.reason_for(e0)
    if why is not None:
        return None, why
    return np.asarray(rb.bound(t, e0), dtype=float), ""


def feedback_guarantee(setup: RunSetup, rec: Record, exact_when_noiseless: bool,
                       delays: Optional[List[int]]) -> Guarantee:
    """The guarantees of (2.7)/(3.2): (2.15), and (2.10) or the tube (3.8).

    Args:
        setup: the run.
        rec: its arrays.
        exact_when_noiseless: a noiseless group gets the exact error (2.10) (the exact state).
        delays: per group the heading delay [steps] of the estimate (3.6): (3.3) over the
            estimator's window ``(d + 1) h`` (no delay: the true heading, window 0); None: the true
            heading in every group.
    """
    ref, k, m, l, h = setup.ref, setup.k, setup.m, setup.l, setup.h  # noqa: E741
    T, S, G, group = setup.T, setup.S, setup.G, setup.group
    e_h = rec.e_norm
    tt = ref.t - ref.t[0]
    e0 = float(e_h[0, 0])
    v_bound, w_bound = control.velocity_bounds(ref.v_r[None, :], e_h, k, m, l)  # (2.15)
    bound: Optional[FloatArray] = np.zeros((T, S))
    bound_valid = np.zeros(T, dtype=bool)
    bound_exact = np.zeros(T, dtype=bool)
    reasons = [""] * G
    kinds: List[str] = []
    bound_kind = ""
    theta_e_bounds = []
    for gi in range(G):
        rows = group == gi
        noiseless = setup.noises[gi].is_zero if not setup.noise_given else (
            setup.n_v_bar[gi] == 0.0 and setup.n_w_bar[gi] == 0.0)
        # (3.3) over the estimator's window (d + 1) h (HeadingEstimator.window_s reading)
        window_s = (delays[gi] + 1) * h if delays is not None and delays[gi] > 0 else 0.0
        theta_e_max = robust.heading_error_bound(window_s, setup.n_w_bar[gi])
        theta_e_bounds.append(theta_e_max)
        # each trial's own ‖e(0)‖ (they differ with start_offsets)
        e0s = e_h[:, 0] if setup.per_trial_e0 else np.full(T, e0)
        if noiseless and exact_when_noiseless:
            for i in np.nonzero(rows)[0]:
                bound[i] = np.asarray(control.exact_error_norm(tt, float(e0s[i]), k, m))  # type: ignore[index]  # (2.10)
            bound_valid[rows] = True
            bound_exact[rows] = True  # the exact continuous-time error, not an upper bound
            kind = "(2.10)"
        else:
            kind = "(3.8)"
            # the constants of (3.8) do not depend on e(0): built once a group
            rb = robust.RobustBound(k=k, m=m, l=l, v_r_max=setup.v_r_max, n_v_max=setup.n_v_bar[gi],
                                    n_w_max=setup.n_w_bar[gi], theta_e_max=theta_e_max)
            for e0_i in (np.unique(e0s[rows]) if rb.exists else e0s[rows][:1]):
                why = rb.reason_for(float(e0_i))
                b = None if why is not None else np.asarray(rb.bound(tt, float(e0_i)), dtype=float)
                sel = rows & (e0s == e0_i)
                if b is None:
                    reasons[gi] = reasons[gi] or (why or "")
                else:
                    bound[sel] = b[None, :]  # type: ignore[index]
                    bound_valid[sel] = True
        kinds.append(kind)
        bound_kind = kind if not bound_kind or bound_kind == kind else bound_kind + "/" + kind
    extra: Dict[str, Any] = {"theta_e_bound": theta_e_bounds}
    if not bound_valid.any():
        bound = None
    return Guarantee(bound=bound, bound_valid=bound_valid, bound_exact=bound_exact, bound_kind=bound_kind,
                     group_kinds=kinds, reasons=reasons, v_bound=np.asarray(v_bound),
                     w_bound=np.asarray(w_bound),
                     extra=extra)
