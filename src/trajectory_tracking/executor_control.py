"""The executor's control law: a registry controller's step on the one robot, and its guarantees live.

:class:`LiveStep` runs the :meth:`~trajectory_tracking.controllers.base.ControllerRun.step` of the
controller in force (``ExecutorParams.controller``) on ``T = 1`` trials: the
same function :func:`trajectory_tracking.simulation.simulate` calls over its Monte Carlo trials,
given the executor's reference at the trajectory time ``τ`` and its estimate (the age-compensated
base point and heading; for a controller whose heading is its own noiseless model (4.1), the
executor's model heading ``θ̂``). A triggered controller (Chapter 4) gets its measurements on
request in continuous time (the policy below plans ``t_{k+1}`` and ``t_f`` from each one); its
command between triggers is its :meth:`~trajectory_tracking.controllers.base.Controller.triggered_command`
(4.6), the function its simulated step applies on the simulator's grid.

:class:`LiveControl` (a mixin of :class:`trajectory_tracking.executor.Executor`) holds what depends
on the controller's declarations, never on its name: the gains (2.18) and the trajectory check,
the live tuning, the bound in force ((3.8) for a controller whose bound is the tube, ``e_upper``
(4.14) for a triggered one) and the requests of the communication policy (4.18)/(4.22).
No ROS import in this module.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Any, Mapping, Optional, Tuple

import numpy as np

from trajectory_tracking.control import admissible_km, tune_gains
from trajectory_tracking.controllers.base import Controller, ControllerRun, Estimate, RefSample, RunSetup
from trajectory_tracking.errors import ParameterError, TrackingError, TrajectoryError, TrajectoryTooFastError
from trajectory_tracking.executor_params import STATUS_PARAMS, ExecutorParams
from trajectory_tracking.executor_record import jsonable
from trajectory_tracking.executor_state import ExecutorState
from trajectory_tracking.gates import start_refusal
from trajectory_tracking.intermittent import IntermittentPolicy, optimal_u
from trajectory_tracking.intermittent_delay import DelayedPolicy
from trajectory_tracking.noise import NoiseModel
from trajectory_tracking.robust import RobustBound, heading_error_bound
from trajectory_tracking.run_control import IN_PROGRESS, STOPPED
from trajectory_tracking.sim_reference import make_reference
from trajectory_tracking.trajectory import Trajectory

__all__ = ["LiveControl", "LiveStep", "Plan", "has_tube"]


def has_tube(ctl: Controller) -> bool:
    """Whether the controller's error bound is the tube (3.8) (the executor keeps it in force)."""
    return "(3.8)" in ctl.bound_name


class LiveStep:
    """A registry controller's step on the executor's one robot (``T = 1`` trials).

    Args:
        ctl: the controller.
        params: the executor's parameters (ℓ, the limits, the noise bounds, ε, p).
        k: gain k [1/s] of (2.8) in force.
        m: saturation radius m [m] of (2.8) in force.
        trajectory: the reference; its samples are the controller's sampled reference (the
            baselines' reference posture and horizon;
            :func:`~trajectory_tracking.sim_reference.make_reference`).
        controller_params: the controller's declared parameters; ``None``: tuned to the limits
            (:meth:`~trajectory_tracking.controllers.base.Controller.tune`), as ``compare`` does.
    """

    def __init__(self, ctl: Controller, params: ExecutorParams, k: float, m: float, trajectory: Trajectory,
                 controller_params: Optional[Mapping[str, float]] = None) -> None:
        self.ctl = ctl
        ref = make_reference(trajectory)
        self.t0 = float(trajectory.t[0])
        v_r_max, v_r_mean = float(ref.v_r.max()), float(ref.v_r.mean())
        if controller_params is None:
            own = {q.name for q in ctl.parameters if q.own_arg}
            controller_params = {n: v for n, v in ctl.tune(params.limits, v_r_max, v_r_mean).items()
                                 if n not in own}
        self.setup = RunSetup(ref=ref, l=params.l_m, k=k, m=m, h=ref.h, trials=1,
                              group=np.zeros(1, dtype=int), delays=[0], noises=[NoiseModel()],
                              n_v_bar=[params.noise_v_max_mps], n_w_bar=[params.noise_w_max_radps],
                              v_r_max=v_r_max, th0=0.0,
                              limits=params.limits, params=ctl.resolve(controller_params),
                              epsilon=params.epsilon_m, p=params.p)
        self.run: Optional[ControllerRun] = None if ctl.measures.triggers else ctl.start(self.setup)

    def set_gains(self, k: float, m: float) -> None:
        """New gains (live tuning): a fresh run of the controller with them (nothing when unchanged)."""
        if (k, m) == (self.setup.k, self.setup.m):
            return
        self.setup.k, self.setup.m = k, m
        if self.run is not None:
            self.run = self.ctl.start(self.setup)

    def command(self, tau: float, zr: Tuple[float, float], zr_dot: Tuple[float, float],
                zb: Tuple[float, float], theta: float,
                u: Tuple[float, float] = (0.0, 0.0)) -> Tuple[float, float]:
        """``(v, w)`` [m/s, rad/s] of the controller for the reference at ``τ`` and the estimate.

        Args:
            tau: trajectory time τ [s].
            zr: ``z_r(τ)`` [m].
            zr_dot: ``ż_r(τ)`` [m/s].
            zb: the base point the controller uses (predicted to now) [m].
            theta: its heading [rad] (the heading source's, or the executor's model's (4.1)).
            u: a triggered controller's planned input (4.7) [m/s].
        """
        if self.run is None:  # triggered: (4.6) between triggers with the model's heading
            v, w = self.ctl.triggered_command(theta, self.setup.l, zr_dot, u)
            return float(v), float(w)
        ref = self.setup.ref
        s = min(max(math.floor((tau - self.t0) / ref.h + 1e-9), 0), len(ref.t) - 1)
        th = np.array([theta])
        est = Estimate(xb=np.array([zb[0]]), yb=np.array([zb[1]]), ex=np.array([zr[0] - zb[0]]),
                       ey=np.array([zr[1] - zb[1]]), theta=th, model_theta=th)
        va, wa = self.run.step(RefSample(s=s, t=tau - self.t0, zr=np.asarray(zr), zr_dot=np.asarray(zr_dot),
                                         ref=ref), est)
        return float(np.asarray(va).reshape(-1)[0]), float(np.asarray(wa).reshape(-1)[0])

@dataclass
class Plan:
    """Intermittent plan from trigger ``t_k`` (ROS time) with the model error ``ê(t_k)``."""

    t_k: float
    t_next: float
    t_f: float
    e_hat_k: Tuple[float, float]
    plan: Any = None  # the policy's TriggerPlan
    u_seen: float = 0.0  # the largest ‖u‖ (4.7) planned in this run so far [m/s]: ū of (D.1)


class LiveControl(ExecutorState):
    """The controller-dependent part of :class:`~trajectory_tracking.executor.Executor` (a mixin)."""

    def set_trajectory(self, trajectory: Trajectory, fatal: bool = True) -> None:
        """Install a trajectory and choose the gains (2.18); only when not running.

        Args:
            trajectory: the reference.
            fatal: a refused trajectory puts the executor in ``error`` for good (a trajectory
                given by parameter); ``False`` (a trajectory from the topic): it is only refused,
                the executor keeps waiting for a better one.

        Raises:
            TrajectoryTooFastError: the trajectory is too fast for the robot (2.18); with
                ``fatal`` the executor goes to ``error`` and never moves.
            ParameterError: bad gains, or a run is in progress.
        """
        if self.state in IN_PROGRESS:
            raise ParameterError("trajectory: a trajectory is running; the new one is ignored")
        v_r_max = trajectory.speed_max
        try:
            km = admissible_km(self.limits.v_max, self.limits.w_max, self.limits.l, v_r_max)
            p = self.params
            if p.k is not None and p.m is not None:
                k, m = float(p.k), float(p.m)
                note = f"gains from parameters: k = {k:g} 1/s, m = {m:g} m"
                if m * k > km:
                    note += (f"; WARNING m k = {m * k:g} m/s exceeds {km:g} m/s allowed by (2.18) for"
                             f" v_r_max = {v_r_max:.3g} m/s: commands will saturate (clamped to the limits)")
            else:
                k, m = tune_gains(self.limits, v_r_max, m=p.m, k=p.k, margin=p.tune_margin)
                note = (f"gains tuned by (2.18): k = {k:.4g} 1/s, m = {m:.4g} m (m k = {m * k:.4g} <= "
                        f"{p.tune_margin:g} x {km:.4g} m/s, v_r_max = {v_r_max:.4g} m/s)")
        except (TrajectoryTooFastError, ParameterError) as exc:
            if fatal:
                self.fail(str(exc))
            raise
        why = (start_refusal(trajectory.xy[0], self._pose.zb, self.params.max_start_error_m, trajectory.source
                             or "trajectory") if self._pose is not None else None)  # the trajectory gate
        if why is not None:
            if fatal:
                self.fail(why)
            raise TrajectoryError(why)
        try:  # the controller's run on this trajectory (its sampled reference, tuned parameters)
            live = LiveStep(self.ctl, self.params, k, m, trajectory)
        except (TrackingError, ImportError) as exc:
            msg = f"controller {self.ctl.name}: {type(exc).__name__}: {exc}"
            if fatal:
                self.fail(msg)
            raise ParameterError(msg) from exc
        self.trajectory, self._traj_fatal = trajectory, fatal
        self.k, self.m = k, m
        self.log.append(note)
        segs = trajectory.segments()
        self._seg_starts = [s.t_start for s in segs]
        self._seg_ends = [s.t_end for s in segs]
        self._ref_t = trajectory.t.tolist()
        self._ref_xy = trajectory.xy.tolist()
        self._ref_v = trajectory.velocity().tolist()
        self._ref_i = 0
        self._policy = self._make_policy(v_r_max) if self.ctl.measures.triggers else None
        self._live = live
        if self.state in ("waiting", "finished", "ready", STOPPED):
            self.state = "waiting"
            self.reason = "waiting for a first pose"
            self._tau = None
            self._seg_index = 0
            self.records = []
            self._meas_errors = []
            self._start_requested = False

    def _start_ok(self, traj: Trajectory, zb: Tuple[float, float]) -> bool:
        """The trajectory gate: its start within ``max_start_error_m`` of the robot, else refused.

        Refused: a trajectory given by parameter (``fatal``) puts the executor in ``error``; one
        from the topic is dropped (back to waiting for a trajectory), with one error line.
        """
        why = start_refusal(traj.xy[0], zb, self.params.max_start_error_m, traj.source or "trajectory")
        if why is None:
            return True
        if self._traj_fatal:
            self.fail(why)
        else:
            self.log.append(f"error: {why}")
            if self.trajectory is traj:
                self.trajectory = None
                self.state, self.reason = "waiting", f"waiting for trajectory ({why})"
        return False

    def _make_policy(self, v_r_max: float) -> Any:
        """The intermittent communication policy (4.18)/(4.22) of :mod:`trajectory_tracking.intermittent`."""
        p = self.params
        base = IntermittentPolicy(
            epsilon=p.epsilon_m, p=p.p, l=p.l_m, n_v_max=p.noise_v_max_mps, n_w_max=p.noise_w_max_radps,
            v_r=max(v_r_max, 1e-6),
        )
        return DelayedPolicy(base, p.delay_bound_s) if p.delay_bound_s > 0.0 else base

    def apply_tuning(self, changes: Mapping[str, Any], now_s: float) -> Tuple[bool, str]:
        """A live change (dynamic_reconfigure), applied between two commands; refused: nothing changes.

        Checked by :func:`trajectory_tracking.reconfigure.check_tuning` against the run in force.
        Accepted with a new ``k`` or ``m`` while a closed-loop run is under way, (3.8) restarts
        now from ``‖e(0)‖ = max(‖ê(now)‖, the old bound now)``: the old bound held up to the change
        and (3.8) grows with ``‖e(0)‖``, so the restarted one bounds the error under the new gains.
        ``epsilon_m``, ``p``: the intermittent policy is rebuilt; the plan in force (its (4.14)
        ``e_upper``) runs to its next trigger, planned with the new values.

        Returns:
            ``(accepted, reason)`` (also logged).
        """
        from trajectory_tracking.reconfigure import TuningContext, check_tuning  # imports this module

        zc_age = now_s - self._zc[-1][0] if self._zc else None
        gains = (self.k, self.m) if self.k is not None and self.m is not None else None
        old_bound, e0 = self._robust_bound(now_s), None
        if (has_tube(self.ctl) and self._bound_t0 is not None and self._pred is not None
                and self._tau is not None and self.trajectory is not None):
            _, x, y, th = self._pred
            zr, l = self.trajectory.sample(self._tau), self.params.l_m  # noqa: E741
            e0 = max(math.hypot(zr[0] - x - l * math.cos(th), zr[1] - y - l * math.sin(th)), old_bound or 0.0)
        d = check_tuning(self.params, changes, TuningContext(
            gains, self.trajectory.speed_max if self.trajectory is not None else None, zc_age,
            e0 if old_bound is not None else None))
        self.log.append(f"tuning {'applied' if d.accepted else 'refused'}: {d.reason}")
        if not d.accepted or d.params is None:
            return False, d.reason
        p = d.params
        if p.heading_source == "estimate" != self.params.heading_source and self._pred is not None:
            self._theta_est = (self._pred[0], self._pred[3])  # the estimate starts from the heading now
        self.params, self.pose_ages.pose_timeout_s = p, p.pose_timeout_s
        self._status_params = jsonable({n: getattr(p, n) for n in STATUS_PARAMS})
        if self.ctl.measures.triggers and self.trajectory is not None:
            self._policy = self._make_policy(self.trajectory.speed_max)
        if d.gains is not None:
            self.k, self.m = d.gains
            if self._live is not None:
                self._live.set_gains(*d.gains)
        if {"k", "m"} & set(changes) and e0 is not None:
            self._bound_obj, self._bound_t0 = self._make_bound(e0), now_s  # (3.8) restarts now
        return True, d.reason

    def _rebase_after_stop(self, now: float) -> None:
        """After a segment stop: restart the bound's clock (and intermittent: request a sample)."""
        if (has_tube(self.ctl) and self._pred is not None and self.trajectory is not None
                and self._tau is not None):
            _, x, y, th = self._pred
            zr = self.trajectory.sample(self._tau)
            zb = (x + self.params.l_m * math.cos(th), y + self.params.l_m * math.sin(th))
            self._bound_obj = self._make_bound(math.hypot(zr[0] - zb[0], zr[1] - zb[1]))
            self._bound_t0 = now
        if self.ctl.measures.triggers and self._plan is not None:
            self._plan.t_next = now  # ask for a fresh measurement at once

    def _reference(self, tau: float) -> Tuple[Tuple[float, float], Tuple[float, float]]:
        """``(z_r(τ), ż_r(τ))`` as floats: :meth:`Trajectory.sample` and :meth:`Trajectory.velocity_at`.

        The same arithmetic on the same samples (bit-identical), without numpy's per-call cost on
        2-vectors and without a search at every tick: the index in force is kept, and only
        searched (``bisect``, as ``searchsorted(side="right")``) when ``τ`` left its interval.
        """
        if not math.isfinite(tau):
            raise ParameterError("t: query times must be finite")
        ts = self._ref_t
        n = len(ts)
        i = self._ref_i
        if not (ts[i] <= tau and (i + 1 == n or tau < ts[i + 1])):
            i = min(max(bisect.bisect_right(ts, tau) - 1, 0), n - 1)
            self._ref_i = i
        xy, vel = self._ref_xy[i], self._ref_v[i]
        if tau < ts[0]:
            return (xy[0], xy[1]), (0.0, 0.0)
        dt = max(tau - ts[i], 0.0)
        return (xy[0] + vel[0] * dt, xy[1] + vel[1] * dt), (vel[0], vel[1])


    # -- bounds
    def _make_bound(self, e0: float) -> Any:
        """(3.8) for the parameters and ``‖e(0)‖``; ``None`` (logged) when it does not exist.

        ``θ_e_max = δ n̄_w`` (3.3) with ``δ = delay_s``, the assumed worst age of a pose when used.
        """
        p = self.params
        traj = self.trajectory
        assert traj is not None and self.k is not None and self.m is not None
        try:
            b = RobustBound(k=self.k, m=self.m, l=p.l_m, v_r_max=traj.speed_max, n_v_max=p.noise_v_max_mps,
                            n_w_max=p.noise_w_max_radps,
                            theta_e_max=heading_error_bound(p.delay_s, p.noise_w_max_radps))
            why = b.reason_for(e0)
        except TrackingError as exc:
            why = str(exc)
        if why is not None:
            self.log.append(f"bound (3.8) unavailable for these parameters: {why}")
            return None
        self._bound_e0 = e0
        return b

    def _robust_bound(self, now: float) -> Optional[float]:
        b = self._bound_obj
        if b is None or self._bound_t0 is None:
            return None
        try:
            val = float(b.bound(max(0.0, now - self._bound_t0), self._bound_e0))
        except TrackingError:
            return None
        return val if math.isfinite(val) else None

    # -- intermittent
    def _request_due(self, now: float) -> bool:
        """Intermittent: whether to (re)send a measurement request now."""
        p = self.params
        if not self.ctl.measures.triggers or self.state in ("error", "finished", "paused"):
            return False
        due = False
        if self._awaiting or self._plan is None:
            due = self._request_sent is None or now - self._request_sent >= p.request_retry_s
        elif now >= self._plan.t_next - p.request_lead_s:
            due = True
        if due:
            if not self._awaiting:
                self._awaiting = True
                self._awaiting_since = now
            self._request_sent = now
            self.counters.requests += 1
        return due

    def _plan_trigger(self, now: float, e_hat: Tuple[float, float]) -> None:
        """A measurement came in: plan the next trigger with the policy (4.16)-(4.24)."""
        e_k = math.hypot(*e_hat)
        self.counters.triggers += 1
        pol = self._policy
        u_seen = self._plan.u_seen if self._plan is not None else 0.0  # ū of (D.1)
        plan: Any
        if isinstance(pol, DelayedPolicy):  # (D.3)-(D.7): the pose was propagated to now (age compensation)
            plan = pol.plan(now, e_k, u_seen)
            xi = e_k + float(plan.drift0)  # ξ_k ≥ ‖e(t_k)‖
            age = now - self._pose.stamp if self._pose is not None else 0.0
            if age > pol.delay_bound_s and not getattr(self, "_delay_bound_warned", False):
                self._delay_bound_warned = True  # once per executor: the log is not a stream
                self.log.append(f"WARNING a requested pose was {age:.3f} s old when used, more than "
                                f"delay_bound_s = {pol.delay_bound_s:g} s: the bound (D.3) does not cover it")
        else:
            plan = pol.plan(now, e_k) if pol is not None else None
            xi = e_k
        t_next = float(getattr(plan, "t_next", now + 0.1))
        t_f = float(getattr(plan, "t_f", now))
        if not (math.isfinite(t_next) and t_next > now):
            t_next = now + self.params.request_retry_s  # never a request storm
        if not (math.isfinite(t_f) and t_f >= now):
            t_f = now
        if t_f > now:
            u_seen = max(u_seen, e_k / (t_f - now))  # ‖u‖ of (4.7), the running maximum
        if self._lemma9_n is None and self._plan is None and pol is not None:  # the run's first trigger
            try:
                self._lemma9_n = int(pol.triggers_needed(xi))  # Lemma 9 ((D.9)) from the first measurement
            except TrackingError:
                self._lemma9_n = None
        if xi <= self.params.epsilon_m and self._eps_reached_t is None:  # case 2 of the policy
            self._eps_reached_t = now
            self._triggers_to_eps = self.counters.triggers
        self._plan = Plan(t_k=now, t_next=t_next, t_f=t_f, e_hat_k=e_hat, plan=plan, u_seen=u_seen)

    def _optimal_u(self, now: float) -> Tuple[float, float]:
        """(4.7): ``u = ê(t_k) / (t_f − t_k)`` on ``[t_k, t_f]``, 0 after."""
        pl = self._plan
        if pl is None:
            return (0.0, 0.0)
        u = optimal_u(pl.e_hat_k, now, pl.t_k, pl.t_f)
        return (float(u[0]), float(u[1]))

    def _e_upper(self, now: float) -> Optional[float]:
        pl = self._plan
        if pl is None or pl.plan is None:
            return None
        try:
            val = float(pl.plan.e_upper(now))
        except Exception:
            return None
        return val if math.isfinite(val) else None

