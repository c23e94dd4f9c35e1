"""The executor's watchdog: one rule for every controller (pure, no ROS).

Zero velocity, the state ``stale_pose`` and the trajectory clock held whenever an input the run
depends on is older than its timeout, until it is fresh again. The inputs are the ones the
controller's :class:`~trajectory_tracking.controllers.base.Measures` name, and the robot's own
liveness:

- the dead-link signals of :mod:`trajectory_tracking.liveness`: the link heartbeat
  (``heartbeat_timeout_s``) for triggers; the robot's odometry (``odom_timeout_s``) for open loop,
  its only input, and, with ``odom_watchdog`` (default true), for every closed-loop controller
  too: the odometry comes from the robot itself, so its silence says that the robot (or the link
  to it) is down even while the motion capture still sees it, and the commands sent meanwhile do
  not reach it. The reference time is held from the death on (no tick advances ``τ`` while
  stale), so that on the robot's return the run continues where it stopped;
- for a pose stream, the last pose (older than ``pose_timeout_s``);
- for triggers, the requested measurement (none ``pose_timeout_s`` after the request).

A watched signal is unarmed until its first message (a graph without odometry is not watched).
An episode is logged once, at its start, with the numbers, and counted (``<signal>_dead_events``,
``stale_events``).
"""

from __future__ import annotations

from typing import Optional

from trajectory_tracking.executor_record import Command
from trajectory_tracking.executor_state import ExecutorState

__all__ = ["Watchdogs"]


class Watchdogs(ExecutorState):
    """The watchdog part of :class:`trajectory_tracking.executor.Executor` (module docstring)."""

    def _watchdog(self, now: float) -> Optional[Command]:
        """The one watchdog rule: zero while an input the run depends on is too old.

        Returns the zero command while stale (``τ`` held), ``None`` while fresh (tracking resumes).
        """
        p, ms = self.params, self.ctl.measures
        logged = len(self.log)
        dead = self.liveness.check(now, self.log)
        if dead is not None:
            if len(self.log) > logged and self._tau is not None:  # the episode's one line
                self.log[-1] += f"; reference time held at t = {self._tau:.3f} s"
            return self._stop_dead_link(now, dead)
        if ms.triggers:
            usable = (self._pose_fresh and self._pose is not None
                      and now - self._pose.stamp <= p.pose_timeout_s)
            if self._awaiting and usable:
                if self.state == "stale_pose":
                    self.state, self.reason = "running", "tracking"
                    self.log.append("the requested measurement arrived: tracking resumes")
            elif (self._awaiting and self._awaiting_since is not None
                  and now - self._awaiting_since > p.pose_timeout_s and self.state == "running"):
                self.counters.stale_events += 1
                self.state, self.reason = "stale_pose", "stale_pose"
                self.log.append(f"stale pose: no measurement {p.pose_timeout_s:g} s after the request:"
                                " zero velocity until one arrives")
            if self.state == "stale_pose":
                cmd = self._out(0.0, 0.0, None, "stale_pose", now)
                cmd.request = self._request_due(now)
                self._advance_pred(now)
                self._note_tick(now)
                return cmd
            return None
        if not ms.position:  # open loop: its input is the odometry, fresh again here
            if self.state == "stale_pose":
                self.state, self.reason = "running", "tracking"
            return None
        assert self._pose is not None
        age = now - self._pose.stamp
        if age > p.pose_timeout_s:
            if self.state != "stale_pose" or self.reason != "stale_pose":
                self.counters.stale_events += 1
                self.log.append(f"stale pose: the last pose is {age:.3f} s old (> pose_timeout_s ="
                                f" {p.pose_timeout_s:g} s): zero velocity until poses return")
            self.state, self.reason = "stale_pose", "stale_pose"
            self._advance_pred(now)
            self._note_tick(now)
            return self._out(0.0, 0.0, None, "stale_pose", now)
        if self.state == "stale_pose":
            if self.reason == "stale_pose":
                self.log.append("poses are fresh again: tracking resumes")
            self.state, self.reason = "running", "tracking"
        return None

    def _stop_dead_link(self, now: float, why: str) -> Command:
        """Zero while a watched signal is dead (``τ`` held); triggers then resume on a fresh measurement."""
        self.state, self.reason = "stale_pose", why
        if self.ctl.measures.triggers and not self._awaiting:
            self._awaiting, self._awaiting_since, self._request_sent = True, now, None
        cmd = self._out(0.0, 0.0, None, why, now)
        cmd.request = self._request_due(now)
        self._advance_pred(now)
        self._note_tick(now)
        return cmd
