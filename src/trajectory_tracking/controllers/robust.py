"""``robust``: the feedback (3.2) with the heading estimate (3.6), and its tube (3.8).

``[v, w]ᵀ = J(θ̂)⁻¹ (ż_r + K(e))`` (3.2), ``θ̂`` the direction of motion ``δ`` late plus the
commanded turn since (3.6), built by the simulator's heading source
(:class:`trajectory_tracking.sim_measure.DelayedHeading`). Gains tuned by (2.18); the guarantee
is (3.8) with ``|θ_e| ≤ (d + 1) h n̄_w`` (3.3), and (2.15) on the commands. It is
:class:`~trajectory_tracking.controllers.continuous.Continuous` on the estimate: the same gains,
tuning and guarantee code, (3.2) for (2.7).
"""

from __future__ import annotations

from typing import Any, Tuple, Type

from trajectory_tracking import robust
from trajectory_tracking.controllers.base import Measures
from trajectory_tracking.controllers.continuous import Continuous, FeedbackRun

__all__ = ["Robust"]


class _Run(FeedbackRun):
    records_heading = True

    def law(self, theta: Any, zr_dot: Any, ex: Any, ey: Any, e_norm: Any = None) -> Tuple[Any, Any]:
        """(3.2) with θ̂ of (3.6); δ = 0: the true θ (the thesis' code)."""
        return robust.robust_control_xy(theta, self.l, zr_dot, ex, ey, self.k, self.m, e_norm)


class Robust(Continuous):
    """(3.2)/(3.6) under noise and heading delay (the thesis' Chapter 3).

    Its guarantee is (2.15) and (3.8), also without noise (the estimate's window, not the exact
    state).
    """

    name = "robust"
    title = "(3.2) heading estimate"
    measures = Measures(heading="estimate")
    bound_name = "(3.8)"
    run_type: Type[FeedbackRun] = _Run
    exact_when_noiseless = False
    estimate_delays = True
