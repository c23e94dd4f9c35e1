"""The executor's state machine, pure Python (no ROS): the ROS node is a thin wrapper over it.

:class:`Executor` turns delivered poses and the clock into velocity commands, and the bag-replay
tests drive it with recorded poses and no ROS. The control law is the registry's controller
(:mod:`trajectory_tracking.controllers.registry`, the ``controller`` parameter), its
step the one the simulator calls (:class:`trajectory_tracking.executor_control.LiveStep`). What the
executor does around it follows the controller's declared
:class:`~trajectory_tracking.controllers.base.Measures`, never its name:

- no position (e.g. ``open_loop``): no feedback. The executor integrates its own noiseless model (4.1)
  from the start pose; the controller gets that model's heading (the thesis' open-loop scripts).
- a pose stream (the robust law (3.2) by default, ``continuous``, or a baseline): the controller
  gets the *predicted* base point and heading (age compensation,
  :mod:`trajectory_tracking.executor_heading`); the bound in force is (3.8)
  (:class:`trajectory_tracking.robust.RobustBound`) for a controller whose bound is that tube.
- triggers (e.g. ``intermittent``): (4.6)/(4.7) with the communication policy (4.18)/(4.22): a
  measurement is *requested* (the node publishes ``link/request``) only at the policy's trigger
  times; between triggers the executor runs the noiseless model (4.1) from the last measured
  state; the bound in force is ``e_upper`` (4.14).

The watchdog, one rule for every controller: zero velocity, the state ``stale_pose`` and the
trajectory clock frozen whenever the newest input the controller depends on is older than its
timeout, until it is fresh again. The input is the one its Measures name: for a pose stream, the
last pose (older than ``pose_timeout_s``); for triggers, the requested measurement (none
``pose_timeout_s`` after the request); for open loop, which uses no pose, the robot's odometry
(``odom_timeout_s``, :mod:`trajectory_tracking.liveness`); the link heartbeat
(``heartbeat_timeout_s``) for triggers too. Open loop is thus not exempt: a dead robot link
stops it like a stale pose stops the others. With ``odom_watchdog`` (default true) every
closed-loop controller watches the robot's odometry too: a robot that stops answering is
stopped for, and the reference held, even while the motion capture still sees it
(:mod:`trajectory_tracking.executor_watchdog`).

Safety, never optional: every command goes through :func:`trajectory_tracking.model.clamp_command`
(finite, ``|v| ≤ v_max``, ``|w| ≤ w_max``) in :meth:`Executor._out`; non-finite poses and
out-of-order stamps are rejected and counted; zero velocity at the end of each segment and of
the trajectory; a clock that moves backwards resets the executor (zero, history cleared, back to
``waiting``), it never kills it.

The seams: parameters (:mod:`trajectory_tracking.executor_params`), heading sources and pose
intake (:mod:`trajectory_tracking.executor_heading`), the watchdog
(:mod:`trajectory_tracking.executor_watchdog`), the control law and its guarantees
(:mod:`trajectory_tracking.executor_control`), the run record (status, summary, files:
:mod:`trajectory_tracking.executor_record`). All times are seconds on one clock (ROS time in the
node). No ROS import in this module.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any, Deque, Dict, List, Optional, Tuple

import numpy as np

from trajectory_tracking.clock_coherence import (
    HOLD,
    RESET,
    PoseAgeMonitor,
    classify_backward_step,
)
from trajectory_tracking.executor_control import LiveControl, LiveStep, Plan, has_tube
from trajectory_tracking.executor_heading import (
    HEADING_SOURCES,
    Heading,
    Pose,
    PoseIntake,
    propagate_unicycle,
    yaw_from_quaternion,
)
from trajectory_tracking.executor_params import (
    BACKWARDS_TOLERANCE_S,
    START_ON,
    STATES,
    STATUS_PARAMS,
    ExecutorParams,
)
from trajectory_tracking.executor_record import (
    RECORD_COLUMNS,
    Command,
    Counters,
    RollingStats,
    RunOutputs,
    RunRecord,
    jsonable,
    to_json,
    write_run_outputs,
)
from trajectory_tracking.executor_watchdog import Watchdogs
from trajectory_tracking.gates import LimitsWarner, PoseGate, PoseGateParams, start_refusal
from trajectory_tracking.liveness import Liveness
from trajectory_tracking.model import clamp_command, wrap_angle
from trajectory_tracking.pose_pairing import PairWait
from trajectory_tracking.run_control import STOPPED, SUSPENDED, RunControl
from trajectory_tracking.trajectory import Trajectory

__all__ = [
    "HEADING_SOURCES",
    "RECORD_COLUMNS",
    "START_ON",
    "STATES",
    "STATUS_PARAMS",
    "Command",
    "Executor",
    "ExecutorParams",
    "RollingStats",
    "RunOutputs",
    "propagate_unicycle",
    "to_json",
    "write_run_outputs",
    "yaw_from_quaternion",
]

class Executor(PoseIntake, LiveControl, RunRecord, Watchdogs):
    """Pure executor: poses and clock in, safe velocity commands out (see the module docstring).

    Typical use (the node does exactly this)::

        ex = Executor(ExecutorParams.from_mapping(params), trajectory)
        ex.on_pose(stamp, now, (xb, yb), quaternion)   # pose callback
        cmd = ex.command(now)                           # 120 Hz timer -> cmd_vel

    Args:
        params: validated parameters.
        trajectory: the reference; may be given later by :meth:`set_trajectory`.

    Raises:
        ParameterError: bad parameters; :class:`TrajectoryTooFastError` when the trajectory is
            too fast for the robot (2.18).
    """

    def __init__(self, params: ExecutorParams, trajectory: Optional[Trajectory] = None) -> None:
        params.validate()
        self.params = params
        self.ctl = params.controller_obj  # the registry's controller (its Measures decide, not its name)
        self._live: Optional[LiveStep] = None  # its step on this robot, made with the trajectory
        self.limits = params.limits
        self.trajectory: Optional[Trajectory] = None
        self.k: Optional[float] = None
        self.m: Optional[float] = None
        self.error: Optional[str] = None
        self.counters = Counters()
        self.gate = PoseGate(PoseGateParams.from_object(params))  # trajectory_tracking.gates
        self.counters.gated = self.gate.counts
        self.pairing = PairWait(params.zc_pair_wait_s)  # a zb waits for its zc (pose_pairing)
        self.limits_warner = LimitsWarner(self.limits)
        self._traj_fatal = True
        self.log: List[str] = []  # messages for the node to log (drained by pop_log)
        self.records: List[Tuple[float, ...]] = []
        self._meas_errors: List[Tuple[float, float]] = []  # (τ, ‖z_r(τ(stamp)) − z_b‖) of accepted poses
        self._policy: Any = None
        # the parameters a report needs to check the guarantees from a bag alone: constant, so
        # built once here and merged into every status (see STATUS_PARAMS)
        self._status_params: Dict[str, Any] = jsonable({n: getattr(params, n) for n in STATUS_PARAMS})
        self._seg_ends: List[float] = []  # properties of the trajectory: kept by reset()
        self._seg_starts: List[float] = []
        # the trajectory as plain floats for the per-tick lookup (_reference), and the index of
        # the sample in force (τ only grows between segment starts: usually the same or the next)
        self._ref_t: List[float] = []
        self._ref_xy: List[List[float]] = []
        self._ref_v: List[List[float]] = []
        self._ref_i = 0
        self._max_ticks_kept = 4 * int(params.rate_hz * params.history_s) + 16
        self.pose_ages = PoseAgeMonitor(params.pose_timeout_s, params.link_delay_s,
                                        params.clock_offset_tolerance_s)  # clock_coherence
        self._clock_hold: Optional[str] = None  # the reason while a small backward clock step holds
        self.log.append(f"delays: a pose is used up to delay_s = {params.delay_s:g} s old and stale after"
                        f" pose_timeout_s = {params.pose_timeout_s:g} s;"
                        f" link_delay_s = {params.link_delay_s:g} s")
        self.liveness = Liveness(self.ctl.measures, params.heartbeat_timeout_s, params.odom_timeout_s,
                                 odom_closed_loop=params.odom_watchdog)
        self.run = RunControl()  # the stop / pause / resume services (stop, pause, resume)
        self._reset_state()
        if trajectory is not None:
            self.set_trajectory(trajectory)

    # ------------------------------------------------------------------ set-up
    def _reset_state(self) -> None:
        self.state = "waiting"
        self.reason = "waiting for trajectory" if self.trajectory is None else "waiting for a first pose"
        self._history: Deque[Tuple[float, float, float]] = deque()
        self._last_saturated = False  # the last command was saturated (status ``saturated``)
        self._pose: Optional[Pose] = None  # latest accepted pose
        self._pose_fresh = False  # accepted, not yet used by a command
        self._prev_pose: Optional[Pose] = None  # previous accepted pose (estimate heading)
        self._pending_zb: Optional[Tuple[float, float, Tuple[float, float], Heading]] = None
        self._zc: Deque[Tuple[float, float, float]] = deque(maxlen=8)  # (stamp, x, y)
        self._theta_est: Optional[Tuple[float, float]] = None  # (stamp, θ) of the estimate source
        self._pred: Optional[Tuple[float, float, float, float]] = None  # (t, x, y, θ) centroid
        self._last_now: Optional[float] = None
        self._tau: Optional[float] = None  # trajectory time
        self._tick_t: List[float] = []  # ROS time of the ticks while running (τ lookup)
        self._tick_tau: List[float] = []
        self._seg_index = 0
        self._pause_until: Optional[float] = None
        self._start_time: Optional[float] = None
        self._e0: Optional[float] = None
        self._bound_obj: Any = None
        self._bound_t0: Optional[float] = None
        self._bound_e0 = 0.0
        self._plan: Optional[Plan] = None
        self._request_sent: Optional[float] = None  # intermittent: time of the outstanding request
        self._awaiting = False  # intermittent: a measurement is requested and not yet in
        self._awaiting_since: Optional[float] = None
        self._eps_reached_t: Optional[float] = None
        self._triggers_to_eps: Optional[int] = None
        self._lemma9_n: Optional[int] = None
        self._start_requested = False
        self._resume_rebase = False  # restart (3.8) at the first tracking command after a resume

    def fail(self, message: str) -> None:
        """Enter the ``error`` state for good: zero velocity, never moves (bad parameter or input)."""
        self.state = "error"
        self.error = message
        self.reason = message
        self.log.append(f"error: {message}")

    def pop_log(self) -> List[str]:
        """Messages for the node to log since the last call."""
        out, self.log = self.gate.pop_log() + self.log, []
        return out

    def reset(self, reason: str) -> None:
        """Reset after a clock jump: zero, history and poses cleared, back to ``waiting``.

        The trajectory and the gains are kept; with ``start_on = receipt`` the run starts again
        from the trajectory's beginning when a fresh pose arrives. Counters are kept.
        """
        if self.state == "error":
            return
        self.counters.time_resets += 1
        self.log.append(f"reset: {reason}")
        self._reset_state()
        self.gate.reset()
        self.pairing.reset()
        self.liveness.disarm()
        self.reason = f"reset: {reason}"

    def start(self, now_s: float) -> Tuple[bool, str]:
        """The start service (``executor/start``): start, or resume after a segment's stop.

        Returns:
            ``(success, message)`` for the Trigger response.
        """
        if self.state == "error":
            return False, f"cannot start: {self.error}"
        if self.state == "paused":
            self._pause_until = now_s
            return True, "resuming with the next segment"
        if self.state in ("running", "stale_pose"):
            return False, "already running"
        if self.trajectory is None:
            return False, "no trajectory yet"
        refusal = self.run.start_refusal(self.state) or (start_refusal(
            self.trajectory.xy[0], self._pose.zb, self.params.max_start_error_m, self.trajectory.source
            or "trajectory") if self.state == STOPPED and self._pose is not None else None)
        if refusal is not None:
            return False, f"cannot start: {refusal}"
        if self.state in ("finished", STOPPED):
            self.state = "waiting"
        self._start_requested = True
        if self.ctl.measures.position and self._pose is None:
            return True, "will start at the first pose"
        if self._pose is None:
            return True, "starting the open-loop model on the reference (no pose)"
        return True, "starting"

    def stop(self) -> Tuple[bool, str]:
        """The stop service: zero velocity from the next command on, state ``stopped`` (run_control)."""
        ans = self.run.stop(self.state)
        if self.state not in ("error", STOPPED):
            self.state, self.reason, self._start_requested = STOPPED, "stopped by the stop service", False
        return ans.ok, ans.message

    def pause(self, now_s: float) -> Tuple[bool, str]:
        """The pause service: zero, ``τ`` frozen, state ``suspended`` until :meth:`resume` (run_control)."""
        ans = self.run.pause(self.state, self.reason, now_s)
        if ans.ok:
            self.state, self.reason = SUSPENDED, "paused by the pause service"
        return ans.ok, ans.message

    def resume(self, now_s: float) -> Tuple[bool, str]:
        """The resume service: the run continues, the reference time shifted by the pause (run_control)."""
        ans, sus, shift = self.run.resume(self.state, now_s)
        if sus is not None:
            self.state, self.reason = sus.state, sus.reason
            if self._pause_until is not None and sus.state == "paused":
                self._pause_until += shift  # the stop between segments keeps its remaining time
            self._resume_rebase = has_tube(self.ctl)
            if self.ctl.measures.triggers and sus.state != "paused":  # a fresh trigger first
                self.state, self.reason = "stale_pose", "resumed: waiting for a fresh measurement"
                self._awaiting, self._awaiting_since, self._request_sent = True, now_s, None
                self._pose_fresh = False
        return ans.ok, ans.message

    # ------------------------------------------------------------------ the command
    def _check_clock(self, now: float) -> bool:
        """Hold or reset when the clock moved backwards; return True when it did (zero velocity).

        Back by at most ``clock_back_tolerance_s``: hold (trajectory time, history and state
        kept) until the clock passes the old time again; back by more: reset.
        """
        kind, back = classify_backward_step(self._last_now, now, BACKWARDS_TOLERANCE_S,
                                            self.params.clock_back_tolerance_s)
        if kind == RESET:
            self._clock_hold = None
            self.reset(f"clock moved backwards by {back:.3f} s (> clock_back_tolerance_s ="
                       f" {self.params.clock_back_tolerance_s:g} s)")
            self._last_now = now
            return True
        if kind == HOLD:
            if self._clock_hold is None:
                self.counters.clock_holds += 1
                self.log.append(f"clock stepped back by {back:.3f} s (<= clock_back_tolerance_s ="
                                f" {self.params.clock_back_tolerance_s:g} s): zero velocity, the reference"
                                f" held until the clock passes {self._last_now:.3f} s again")
            self._clock_hold = f"clock stepped back: holding until {self._last_now:.3f} s"
            return True
        self._clock_hold = None
        if self._last_now is None or now > self._last_now:
            self._last_now = now
        return False

    def command(self, now_s: float) -> Command:
        """The command for now (the 120 Hz timer). Always finite and within the limits.

        Args:
            now_s: the clock [s].

        Returns:
            The command and what the executor knows (see :class:`Command`).
        """
        if not math.isfinite(now_s):
            return self._out(0.0, 0.0, None, "clock is not finite", now_s)
        warn = self.limits_warner.due(now_s)
        if warn is not None:
            self.log.append(warn)
        jumped = self._check_clock(now_s)
        if self.state == "error":
            return self._out(0.0, 0.0, None, self.reason, now_s)
        if jumped:
            return self._out(0.0, 0.0, None, self._clock_hold or self.reason, now_s)
        try:
            self._gate_unpaired(self.pairing.expire(now_s))  # a zb whose zc did not come in time
            return self._command(now_s)
        except Exception as exc:  # a bug must stop the robot, not crash the loop
            self.counters.internal_errors += 1
            self.log.append(f"error in command: {type(exc).__name__}: {exc}")
            return self._out(0.0, 0.0, None, f"internal error: {exc}", now_s)

    def _command(self, now: float) -> Command:
        p = self.params
        traj = self.trajectory
        if self.state == SUSPENDED:  # the pause service: zero, τ frozen (run_control)
            self._advance_pred(now)
            self._note_tick(now)
            return self._out(0.0, 0.0, None, self.reason, now)
        ms = self.ctl.measures
        if self.state in ("waiting", "ready", "finished", STOPPED):
            request = False
            if traj is not None and self.state not in ("finished", STOPPED):
                # open loop starts its model from the first pose; without one only the start
                # service starts it (the model then starts on the reference)
                need_pose = not (not ms.position and self._start_requested)
                have_pose = self._pose is not None and (now - self._pose.stamp) <= p.pose_timeout_s
                if need_pose and not have_pose:
                    self.state, self.reason = "waiting", self._waiting_reason()
                    request = ms.triggers and self._request_due(now)
                elif p.start_on == "service" and not self._start_requested:
                    self.state, self.reason = "ready", "ready: call the start service"
                else:
                    self._begin(now)
            if self.state != "running":
                cmd = self._out(0.0, 0.0, None, self.reason, now)
                cmd.request = request
                return cmd
        assert traj is not None and self._tau is not None
        dt = max(0.0, now - (self._tick_t[-1] if self._tick_t else now))

        # -- pauses between segments
        if self.state == "paused":
            if self._pause_until is not None and now >= self._pause_until:
                self._seg_index += 1
                self._tau = self._seg_starts[self._seg_index]
                self.state, self.reason = "running", "tracking"
                self._advance_pred(now, zero=True)
                self._rebase_after_stop(now)
            else:
                self._advance_pred(now)
                self._note_tick(now)
                return self._out(0.0, 0.0, None, self.reason, now)

        # -- the watchdog (one rule for every controller, see the module docstring)
        stale = self._watchdog(now)
        if stale is not None:
            return stale

        # -- trajectory time
        self._tau = self._tau + dt
        seg_end = self._seg_ends[self._seg_index]
        if self._tau >= seg_end:
            self._tau = seg_end
            last = self._seg_index + 1 >= len(self._seg_ends)
            self._advance_pred(now)
            self._note_tick(now)
            if last:
                self.state, self.reason = "finished", "end of trajectory"
                self.log.append("end of trajectory: zero velocity")
            else:
                self.state = "paused"
                self.reason = f"end of segment {self._seg_index}: stop for {p.segment_pause_s:g} s"
                self._pause_until = now + p.segment_pause_s
                self.log.append(self.reason)
            return self._out(0.0, 0.0, None, self.reason, now)

        zr, zr_dot = self._reference(self._tau)
        trigger = False
        request = False
        new_pose = False
        bound: Optional[float] = None

        ms = self.ctl.measures
        if ms.triggers:  # a requested measurement is a trigger (4.6)
            if (self._pose_fresh and self._awaiting and self._pose is not None
                    and now - self._pose.stamp <= p.pose_timeout_s):
                new_pose = self._use_pose(now)
                trigger = True
        elif ms.position:  # a pose stream: the latest pose, predicted to now
            new_pose = self._use_pose(now)
        self._advance_pred(now)  # open loop: the noiseless model (4.1) only
        _, x, y, th = self._pred if self._pred is not None else (now, 0.0, 0.0, 0.0)
        zb_hat = (x + p.l_m * math.cos(th), y + p.l_m * math.sin(th))
        e = (float(zr[0] - zb_hat[0]), float(zr[1] - zb_hat[1]))
        if trigger:
            self._plan_trigger(now, e)
        assert self._live is not None
        # the registry controller's step on this robot (T = 1), e.g. (3.2): J(θ̂)⁻¹ (ż_r + K(e))
        v, w = self._live.command(self._tau, zr, zr_dot, zb_hat, th, self._optimal_u(now) if ms.triggers
                                  else (0.0, 0.0))
        if self._resume_rebase:  # (3.8) restarts after a pause: ‖e(0)‖ = ‖e‖ now (run_control)
            self._resume_rebase = False
            self._bound_obj, self._bound_t0 = self._make_bound(math.hypot(*e)), now
        if ms.triggers:
            bound = self._e_upper(now)
            request = self._request_due(now)
        elif self._bound_obj is not None:
            bound = self._robust_bound(now)

        cmd = self._out(float(v), float(w), math.hypot(*e), "tracking", now)
        cmd.bound = bound if bound is None or math.isfinite(bound) else None
        cmd.reference = (float(zr[0]), float(zr[1]))
        cmd.estimate = zb_hat
        cmd.theta = float(wrap_angle(th))
        cmd.new_pose = new_pose
        cmd.trigger = trigger
        cmd.request = request
        self._note_tick(now)
        self._record(now, cmd)
        return cmd

    # ------------------------------------------------------------------ internals
    def _begin(self, now: float) -> None:
        """Start the trajectory now."""
        p = self.params
        traj = self.trajectory
        assert traj is not None
        if self._pose is not None and not self._start_ok(traj, self._pose.zb):
            return
        self.state, self.reason = "running", "tracking"
        self.run.new_run()
        self._tau = traj.t_start
        self._seg_index = 0
        self._start_time = now
        self._tick_t, self._tick_tau = [], []
        self.records = []
        self._meas_errors = []
        self._history.clear()
        self._plan = None
        self._eps_reached_t = None
        self._triggers_to_eps = None
        self._lemma9_n = None
        if self._pose is not None:
            self._pred = None
            self._use_pose(now)
            assert self._pred is not None
        else:
            # open loop without any pose: the model starts on the reference, heading along it
            zr0 = traj.xy[0]
            v0 = traj.velocity()[0]
            th0 = math.atan2(v0[1], v0[0]) if np.hypot(v0[0], v0[1]) > 0 else 0.0
            self._pred = (now, float(zr0[0] - p.l_m * math.cos(th0)),
                          float(zr0[1] - p.l_m * math.sin(th0)), th0)
        _, x, y, th = self._pred
        zb = (x + p.l_m * math.cos(th), y + p.l_m * math.sin(th))
        self._e0 = float(math.hypot(traj.xy[0][0] - zb[0], traj.xy[0][1] - zb[1]))
        self._bound_t0 = now
        self._bound_obj = self._make_bound(self._e0) if has_tube(self.ctl) else None
        self._prob_tube = self._lookup_tube()  # tube_status: the sweep's tube of these conditions
        self.log.append(f"start: controller {p.controller_name}, heading {p.heading_source},"
                        f" ‖e(0)‖ = {self._e0:.4f} m, "
                        f"{traj.duration:.2f} s, {len(self._seg_ends)} segment(s)")
        if self.ctl.measures.triggers:
            assert self._pose is not None
            # the first pose is the measurement at t_0
            self._plan_trigger(now, (float(traj.xy[0][0] - zb[0]), float(traj.xy[0][1] - zb[1])))
            self._awaiting = False

    def _note_tick(self, now: float) -> None:
        if self._tau is None:
            return
        if self._tick_t and now <= self._tick_t[-1]:
            return
        self._tick_t.append(now)
        self._tick_tau.append(self._tau)
        if len(self._tick_t) > self._max_ticks_kept:
            cut = len(self._tick_t) // 2
            del self._tick_t[:cut]
            del self._tick_tau[:cut]

    def _out(self, v: float, w: float, e_norm: Optional[float], reason: str, now: float) -> Command:
        """Final safety clamp (model.clamp_command), history, counters."""
        vc, wc = clamp_command(v, w, self.limits)
        vc, wc = float(vc), float(wc)
        saturated = not (math.isfinite(v) and math.isfinite(w)) or abs(vc - v) > 1e-12 or abs(wc - w) > 1e-12
        self.counters.commands += 1
        self._last_saturated = bool(saturated and reason == "tracking")
        if saturated and reason == "tracking":
            self.counters.saturated += 1
        if not (abs(vc) <= self.limits.v_max and abs(wc) <= self.limits.w_max):
            self.counters.limit_violations += 1  # cannot happen after the clamp; counted to prove it
            vc, wc = 0.0, 0.0
        elif self.limits_warner.exceeds(vc, wc):
            self.counters.limit_violations += 1  # above the robot model's (allow_limits_above_robot)
        if math.isfinite(now):
            h = self._history
            if not h or now > h[-1][0]:
                h.append((now, vc, wc))
            elif now == h[-1][0]:
                h[-1] = (now, vc, wc)
            while h and h[0][0] < now - self.params.history_s:
                h.popleft()
        en = e_norm if e_norm is not None and math.isfinite(e_norm) else None
        return Command(v=vc, w=wc, state=self.state, e_norm=en, reason=reason,
                       t=self._tau, saturated=saturated)

