"""The executor's heading sources and pose intake: poses in, the state the controller is given.

Heading sources (``heading_source``): ``orientation`` (yaw of the ``zb`` body's quaternion),
``two_points`` (``θ = atan2(y_b − y_c, x_b − x_c)`` from the ``zb`` and ``zc`` bodies with the
same stamp, Chapter 4 footnote), ``estimate`` ((3.6) from delayed positions only: the direction
of travel between two consecutive base-point samples, corrected for the base-point offset by
the commands sent meanwhile (``angle(ż_b) = θ + atan2(ℓ w, v)`` from (2.3)), then propagated
to now by ``∫ w`` of the commands, which is the ``∫_{t−δ}^{t} w ds`` term of (3.6)).

Estimator (``estimator``, :mod:`trajectory_tracking.estimators`): with a registry name, every
accepted pose (its base point, the heading source's heading, the ``zc`` of its frame) and every
command sent go to that estimator too (``T = 1``), and the controller's pose predicted to now is
the estimator's query (e.g. the EKF's mean, its covariance in :attr:`PoseIntake.estimate_cov`);
``""`` (the default) leaves the heading source alone, as before.

Age compensation: a pose is the state at its ``header.stamp``, older than *now* by the
motion-capture and link delays. The executor keeps a short history of the commands it sent,
``(t_i, v_i, w_i)`` (command ``i`` in force on ``[t_i, t_{i+1})``), and integrates the unicycle
(2.1) exactly (arcs of constant ``v, w``) from the pose's stamp to now
(:func:`propagate_unicycle`), so the controller uses the base point predicted for now;
``compensate_pose_age: false`` skips this (the pose used as measured, as if taken now).

:class:`PoseIntake` is the part of :class:`trajectory_tracking.executor.Executor` that takes the
poses (validation, the gates, zb/zc pairing, the heading source) and keeps the prediction. No
ROS import in this module. The heading sources' and the age compensation's functions are in
:mod:`trajectory_tracking.heading_sources` (re-exported here).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import fields
from typing import Any, Dict, Optional, Sequence, Tuple

import numpy as np

from trajectory_tracking.clock_coherence import waiting_reason
from trajectory_tracking.executor_state import ExecutorState
from trajectory_tracking.heading_sources import (
    FUTURE_TOLERANCE_S,
    HEADING_SOURCES,
    STAMP_TOLERANCE_S,
    Heading,
    Pose,
    check_estimator,
    mean_command,
    propagate_unicycle,
    yaw_from_quaternion,
)
from trajectory_tracking.model import wrap_angle
from trajectory_tracking.pose_pairing import HeldPose
from trajectory_tracking.robust import estimate_heading

__all__ = [
    "FUTURE_TOLERANCE_S",
    "HEADING_SOURCES",
    "STAMP_TOLERANCE_S",
    "Heading",
    "PoseIntake",
    "check_estimator",
    "mean_command",
    "propagate_unicycle",
    "yaw_from_quaternion",
]


class PoseIntake(ExecutorState):
    """The pose intake of :class:`~trajectory_tracking.executor.Executor` (a mixin of its state)."""

    def override_last_command(self, t: float, v: float, w: float) -> bool:
        """Replace the command the executor remembers having sent at ``t`` by ``(v, w)``.

        The command history (``(t_i, v_i, w_i)``, the input of the age compensation (2.1) and of
        the ``estimate`` heading) normally holds what :meth:`command` returned. When what was
        actually sent differs, e.g. a bag replay that must continue from the *recorded* command
        of each tick (:mod:`trajectory_tracking.bag_replay`), this makes the history hold it, so
        the later predictions integrate the recorded past. Only the latest entry can be
        replaced: call it right after :meth:`command` for the same ``t``. The value is used as
        given (no clamp: it is what went out), it must be finite.

        Args:
            t: the time of the last :meth:`command` [s].
            v: linear velocity sent at ``t`` [m/s].
            w: angular velocity sent at ``t`` [rad/s].

        Returns:
            Whether the entry was replaced; ``False`` (nothing changed) when the latest command
            in the history is not at ``t`` or ``v``/``w`` is not finite.
        """
        if not (math.isfinite(v) and math.isfinite(w)):
            return False
        h = self._history
        if not h or h[-1][0] != t:
            return False
        h[-1] = (t, float(v), float(w))
        return True

    # ------------------------------------------------------------------ inputs
    def on_beat(self, name: str, now_s: float, seq: Optional[int] = None) -> None:
        """A ``heartbeat`` (link) or ``odom`` (robot) message received at ``now_s`` [s] (liveness)."""
        line = self.liveness.beat(name, now_s, seq)
        if line is not None:
            self.log.append(line)

    def on_pose(
        self,
        stamp_s: float,
        now_s: float,
        zb_xy: Sequence[float],
        quat_or_theta: Heading = None,
        zc_xy: Optional[Sequence[float]] = None,
        frame_id: Optional[str] = None,
    ) -> bool:
        """A pose of the ``zb`` body arrives (the callback of ``link/zb/pose``).

        Args:
            stamp_s: the pose's ``header.stamp`` [s].
            now_s: the clock at arrival [s].
            zb_xy: measured base point ``(x, y)`` [m].
            quat_or_theta: heading: ``θ`` [rad] or the quaternion ``(x, y, z, w)``; needed for
                ``heading_source = orientation`` (the first pose also initialises ``estimate``).
            zc_xy: the ``zc`` body at the same stamp, if the caller has it (``two_points``);
                otherwise it is paired with :meth:`on_zc_pose` by stamp.
            frame_id: the pose's ``header.frame_id``; ``None``: unknown, not checked.

        Returns:
            Whether the pose was accepted. Rejected: non-finite values, a stamp not after the
            last accepted one, a stamp in the future, a missing heading, and the pose gates
            (:class:`trajectory_tracking.gates.PoseGate`: frame, arena, jump, zc distance, heading).
        """
        self.counters.poses_received += 1
        if self._last_now is not None and math.isfinite(now_s) and now_s < self._last_now:
            # only command() (the loop) decides that the clock jumped; a callback that read the
            # clock just before a tick is merely late
            now_s = self._last_now
        vals = [stamp_s, now_s, *list(zb_xy)]
        theta: Optional[float] = None
        try:
            if quat_or_theta is not None:
                if isinstance(quat_or_theta, (int, float)):
                    theta = float(quat_or_theta)
                    vals.append(theta)
                else:
                    q = [float(c) for c in quat_or_theta]
                    vals.extend(q)
                    if all(math.isfinite(c) for c in q):
                        theta = yaw_from_quaternion(q)
            if zc_xy is not None:
                vals.extend(float(c) for c in zc_xy)
            finite = all(math.isfinite(float(v)) for v in vals)
        except (TypeError, ValueError):
            finite = False
        if not finite:
            self.counters.rejected_nonfinite += 1
            return False
        note = self.pose_ages.on_pose(stamp_s, now_s)  # too old on arrival, clock offset
        if note is not None:
            self.log.append(note)
        if self._pose is not None and stamp_s <= self._pose.stamp:
            self.counters.rejected_out_of_order += 1
            if stamp_s < self._pose.stamp and self._est_run is not None and self.gate.check_frame(frame_id):
                self._estimator_late(stamp_s, zb_xy, theta, zc_xy)
            return False
        if stamp_s > now_s + FUTURE_TOLERANCE_S:
            self.counters.rejected_future += 1
            return False
        if not self.gate.check_frame(frame_id):
            return False
        zb = (float(zb_xy[0]), float(zb_xy[1]))
        src = self.params.heading_source
        if src == "orientation" and theta is None:
            self.counters.rejected_other += 1
            return False
        if src == "two_points":
            zc = (float(zc_xy[0]), float(zc_xy[1])) if zc_xy is not None else self._zc_at(stamp_s)
            if zc is None:
                # wait for the zc sample of the same frame
                self._pending_zb = (stamp_s, now_s, zb, quat_or_theta)
                return True
            return self._accept(stamp_s, now_s, zb, math.atan2(zb[1] - zc[1], zb[0] - zc[0]), zc)
        if src == "estimate":
            return self._accept(stamp_s, now_s, zb, theta if self._pose is None else None, None)
        zc = self._zc_at(stamp_s)  # zc: the zb-zc gates; none yet: wait for it (pose_pairing)
        if zc is None and theta is not None and self.pairing.must_wait(now_s):
            self._gate_unpaired(self.pairing.hold(HeldPose(stamp_s, now_s, zb, theta)))
            return True  # held: usable once gated with its zc, or unpaired after zc_pair_wait_s
        return self._accept(stamp_s, now_s, zb, theta, zc)

    @property
    def pose_held(self) -> bool:
        """Whether a ``zb`` is waiting for its ``zc`` (accepted by :meth:`on_pose`, not usable yet)."""
        return self.pairing.held is not None

    def _gate_unpaired(self, held: Optional[HeldPose]) -> None:
        if held is not None and (self._pose is None or held.stamp > self._pose.stamp):
            self._accept(held.stamp, held.now, held.zb, held.theta, None, pair_expected=True)

    def on_zc_pose(self, stamp_s: float, now_s: float, zc_xy: Sequence[float],
                   frame_id: Optional[str] = None) -> bool:
        """A pose of the ``zc`` (centroid) body arrives (``link/zc/pose``); used by ``two_points``.

        Returns:
            Whether the sample was kept (finite).
        """
        try:
            x, y = float(zc_xy[0]), float(zc_xy[1])
            ok = all(math.isfinite(v) for v in (stamp_s, now_s, x, y))
        except (TypeError, ValueError, IndexError):
            ok = False
        if not ok:
            self.counters.rejected_nonfinite += 1
            return False
        if not self.gate.check_frame(frame_id):
            return False
        self._zc.append((float(stamp_s), x, y))
        if self.params.heading_source == "orientation":
            self.gate.note_pair(float(stamp_s), (x, y), STAMP_TOLERANCE_S)
            self.pairing.note_zc(now_s)
            held = self.pairing.take(float(stamp_s), STAMP_TOLERANCE_S)
            if held is not None and (self._pose is None or held.stamp > self._pose.stamp):
                self._accept(held.stamp, held.now, held.zb, held.theta, (x, y), arrival=now_s)
        pend = self._pending_zb
        if pend is not None and abs(pend[0] - stamp_s) <= STAMP_TOLERANCE_S:
            self._pending_zb = None
            if self._pose is None or pend[0] > self._pose.stamp:
                zb = pend[2]
                self._accept(pend[0], now_s, zb, math.atan2(zb[1] - y, zb[0] - x), (x, y), arrival=now_s)
        return True

    def _zc_at(self, stamp: float) -> Optional[Tuple[float, float]]:
        for s, x, y in reversed(self._zc):
            if abs(s - stamp) <= STAMP_TOLERANCE_S:
                return (x, y)
        return None

    def _accept(self, stamp: float, now: float, zb: Tuple[float, float], theta: Optional[float],
                zc: Optional[Tuple[float, float]], arrival: Optional[float] = None,
                pair_expected: bool = False) -> bool:
        if not self.gate.check(stamp, zb, theta, zc, pair_expected):  # unpaired: the last pair's verdict
            return False
        pose = Pose(stamp=float(stamp), arrival=float(now if arrival is None else arrival), zb=zb,
                     theta=theta, zc=zc)
        if self.params.heading_source == "estimate":
            self._update_estimate(pose)
            if self._theta_est is None:
                # no heading yet: keep the sample for the next direction reading, not usable
                self._prev_pose = pose
                self.counters.poses_accepted += 1
                return True
            pose.theta = self._theta_est[1]
        self._prev_pose = self._pose
        self._pose = pose
        self._pose_fresh = True
        self._estimator_update(pose)
        self.counters.poses_accepted += 1
        self._note_measured_error(pose)
        return True

    def _update_estimate(self, pose: Pose) -> None:
        """Heading estimate (3.6) from consecutive base-point samples and the commands meanwhile."""
        prev = self._prev_pose if self._pose is None else self._pose
        p = self.params
        if self._theta_est is None:
            if pose.theta is not None:
                self._theta_est = (pose.stamp, float(pose.theta))
                return
            if prev is None:
                return
        if prev is None:
            return
        hist = list(self._history)
        # prior: previous estimate propagated with ∫ w of the commands to this stamp
        if self._theta_est is not None:
            t_e, th_e = self._theta_est
            prior = propagate_unicycle((0.0, 0.0, th_e), t_e, pose.stamp, hist)[2]
        else:
            prior = None
        dx, dy = pose.zb[0] - prev.zb[0], pose.zb[1] - prev.zb[1]
        if math.hypot(dx, dy) >= p.estimate_min_step_m and pose.stamp > prev.stamp:
            v_bar, w_bar = mean_command(hist, prev.stamp, pose.stamp)
            if abs(v_bar) > 1e-6 or abs(w_bar) > 1e-6:
                # (3.6): the chord's direction is the heading at the middle of the interval, to which
                # the commanded turn from there to this stamp is added
                mid = 0.5 * (prev.stamp + pose.stamp)
                w_int = propagate_unicycle((0.0, 0.0, 0.0), mid, pose.stamp, hist)[2]
                reading = float(estimate_heading(prev.zb, pose.zb, v_bar, w_int, w=w_bar, l=p.l_m))
                if prior is None:
                    self._theta_est = (pose.stamp, reading)
                else:
                    d = float(wrap_angle(reading - prior))
                    self._theta_est = (pose.stamp, float(wrap_angle(prior + p.estimate_gain * d)))
                return
        if prior is not None:
            self._theta_est = (pose.stamp, float(prior))

    def _note_measured_error(self, pose: Pose) -> None:
        """Measured tracking error at the pose's stamp, for the summary (running only)."""
        if self.trajectory is None or self.state not in ("running",) or not self._tick_t:
            return
        tau = self._tau_at(pose.stamp)
        if tau is None:
            return
        zr = self.trajectory.sample(tau)
        self._meas_errors.append((tau, math.hypot(zr[0] - pose.zb[0], zr[1] - pose.zb[1])))

    def _tau_at(self, t: float) -> Optional[float]:
        ts, taus = self._tick_t, self._tick_tau
        if not ts or t < ts[0]:
            return None
        i = bisect.bisect_right(ts, t) - 1
        if i + 1 < len(ts) and taus[i + 1] > taus[i]:
            return taus[i] + (t - ts[i]) * (taus[i + 1] - taus[i]) / (ts[i + 1] - ts[i])
        return taus[i] + (t - ts[i] if self.state == "running" and i == len(ts) - 1 else 0.0)

    def _use_pose(self, now: float) -> bool:
        """Rebuild the prediction from the latest pose (age compensation). True if the pose is new."""
        pose = self._pose
        if pose is None or (not self._pose_fresh and self._pred is not None):
            return False
        l = self.params.l_m  # noqa: E741
        th = pose.theta
        if th is None:
            th = self._pred[3] if self._pred is not None else 0.0
        xc, yc = pose.zb[0] - l * math.cos(th), pose.zb[1] - l * math.sin(th)
        if self.params.compensate_pose_age:
            x, y, th1 = propagate_unicycle((xc, yc, th), pose.stamp, now, list(self._history))
        else:  # used as measured, as if taken now (Chapter 4's reading of a late measurement)
            x, y, th1 = xc, yc, th
        est = self._estimator_query(now)
        if est is not None:
            x, y, th1 = est
        self._pred = (now, x, y, th1)
        fresh = self._pose_fresh
        self._pose_fresh = False
        if fresh:
            self.counters.poses_used += 1
            if self.ctl.measures.triggers:
                self._awaiting = False
                self._awaiting_since = None
                self._request_sent = None
        return fresh

    def _advance_pred(self, now: float, zero: bool = False) -> None:
        """Move the prediction to now with the commands sent since it was last moved."""
        if self._pred is None:
            return
        t, x, y, th = self._pred
        if now <= t:
            return
        if zero:
            self._pred = (now, x, y, th)
            return
        h = self._history  # the last few commands (indexing a deque at its end is O(1), a copy is not)
        x, y, th = propagate_unicycle((x, y, th), t, now, [h[i] for i in range(-min(4, len(h)), 0)])
        self._pred = (now, x, y, th)

    # ------------------------------------------------------------------ estimator
    estimate_cov: Optional[Any] = None
    """The estimator's covariance ``(3, 3)`` of (x, y, θ) at the last pose used (None: none)."""
    _est_run: Any = None  # the estimator's run (T = 1), started at the first pose with a heading
    _est_fed = -math.inf  # the time of the last command given to it

    def estimator_status(self) -> Dict[str, Any]:
        """The estimator's part of the status (``{}`` without one).

        ``estimator`` (the parameter), ``estimator_running``, the 1-σ of the covariance at the
        last pose used (``estimate_sigma_x_m``, ``estimate_sigma_y_m``, ``estimate_sigma_theta_rad``,
        and the x-y covariance ``estimate_cov_xy_m2``; None without a covariance) and the
        estimator's counters as ``estimator_<name>``
        (``fused``, ``rejected_gate``, ``too_old``, ``dropped``, ``not_news``).
        """
        if not self.params.estimator:
            return {}
        run = self._est_run
        cov = self.estimate_cov if run is not None else None
        sig = [None] * 3 if cov is None else [math.sqrt(max(float(cov[i, i]), 0.0)) for i in range(3)]
        out: Dict[str, Any] = {"estimator": self.params.estimator, "estimator_running": run is not None,
                               "estimate_sigma_x_m": sig[0], "estimate_sigma_y_m": sig[1],
                               "estimate_sigma_theta_rad": sig[2],
                               "estimate_cov_xy_m2": None if cov is None else float(cov[0, 1])}
        if run is not None:
            out.update({f"estimator_{k}": int(v[0]) for k, v in run.counters.items()})
        return out

    def _estimator_update(self, pose: Pose) -> None:
        """Give an accepted pose to the ``estimator`` (started at the first pose with a heading)."""
        name = self.params.estimator
        if not name:
            return
        run = self._est_run
        th = pose.theta
        if run is None:
            if th is None:
                return
            from trajectory_tracking.estimators import registry as est_registry
            from trajectory_tracking.estimators.base import EstimatorSetup

            p = self.params
            base, given = est_registry.parse_spec(name)
            est = est_registry.get(base)
            l = p.l_m  # noqa: E741
            pose0 = np.array([[pose.zb[0] - l * math.cos(th), pose.zb[1] - l * math.sin(th), float(th)]])
            self._est_run = est.start(EstimatorSetup(
                T=1, l=l, pose0=pose0, t0=pose.stamp, n_v_bar=np.array([p.noise_v_max_mps]),
                n_w_bar=np.array([p.noise_w_max_radps]), params=est.resolve(given)))
            self._est_fed = -math.inf
            self.log.append(f"estimator {name}: started at the pose of {pose.stamp:.3f} s")
            return
        from trajectory_tracking.estimators.base import Measurement

        if not self._estimator_commands(run):
            return
        try:
            yaw = None if th is None else np.array([th])
            run.update(pose.stamp, Measurement(zb=np.array([pose.zb]), yaw=yaw,
                                               zc=None if pose.zc is None else np.array([pose.zc])))
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
            self.log.append(f"estimator {name}: {exc}; restarted at the next pose")
            self._est_run = None

    def _estimator_late(self, stamp: float, zb_xy: Sequence[float], theta: Optional[float],
                        zc_xy: Optional[Sequence[float]]) -> None:
        """A pose older than the newest accepted one: the estimator fuses it at its stamp.

        The pose intake refuses it (``rejected_out_of_order``: the heading source's pose stays the
        newest); an estimator with a history (the EKF) puts it in its place and re-propagates,
        its own gate judging it (its counters say what it did). The heading is the pose's own
        (the quaternion's yaw, or ``atan2(z_b − z_c)`` of its frame's ``zc``); one without (the
        ``estimate`` heading source reads consecutive poses only) is not used.
        """
        from trajectory_tracking.estimators import registry as est_registry
        from trajectory_tracking.estimators.base import Measurement

        zc = (float(zc_xy[0]), float(zc_xy[1])) if zc_xy is not None else self._zc_at(stamp)
        zb = (float(zb_xy[0]), float(zb_xy[1]))
        if self.params.heading_source == "two_points":
            theta = None if zc is None else math.atan2(zb[1] - zc[1], zb[0] - zc[0])
        elif self.params.heading_source == "estimate":
            theta = None  # (3.6) reads consecutive poses only
        takes = est_registry.get(self.params.estimator.partition(":")[0].strip()).takes
        if theta is None or (takes.zc and zc is None):
            return
        if not self._estimator_commands(self._est_run):
            return
        yaw = None if theta is None else np.array([theta])
        try:
            self._est_run.update(stamp, Measurement(zb=np.array([zb]), yaw=yaw,
                                                    zc=None if zc is None else np.array([zc])))
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
            self.log.append(f"estimator {self.params.estimator}: {exc}; restarted at the next pose")
            self._est_run = None

    def _estimator_commands(self, run: Any) -> bool:
        """Give the estimator the commands sent since the last ones (False: the clock went back)."""
        h = self._history
        if h and h[-1][0] < self._est_fed:
            self._est_run = None  # a clock reset: the estimator restarts at the next pose
            return False
        new = []
        for t, v, w in reversed(h):
            if t <= self._est_fed:
                break
            new.append((t, v, w))
        for t, v, w in reversed(new):
            run.command(t, v, w)
            self._est_fed = t
        return True

    def _estimator_query(self, now: float) -> Optional[Tuple[float, float, float]]:
        """The estimator's centroid pose at ``now`` (None: no estimator, or not started)."""
        run = self._est_run
        if run is None or not self._estimator_commands(run):
            return None
        mean, cov = run.query(now)
        x, y, th = (float(c) for c in mean[0])
        if not all(math.isfinite(c) for c in (x, y, th)):
            self.log.append("estimator: a non-finite estimate; restarted at the next pose")
            self._est_run = None
            return None
        self.estimate_cov = None if cov is None else cov[0]
        return x, y, th

    def _waiting_reason(self) -> str:
        """Why no pose is usable yet: the counts per reason (clock_coherence.waiting_reason)."""
        c = self.counters
        rejections = {f.name: getattr(c, f.name) for f in fields(c) if f.name.startswith("rejected_")}
        rejections.update({f"rejected_{r}": n for r, n in getattr(c, "gated", {}).items()})
        return waiting_reason(c.poses_received, rejections, self.pose_ages.too_old, self.pose_ages.last_age,
                              self.params.pose_timeout_s)
