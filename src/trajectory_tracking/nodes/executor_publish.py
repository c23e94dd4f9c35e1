"""The executor node's publications besides the command: status, markers, zeros (rospy).

Part of the node :mod:`trajectory_tracking.nodes.executor` (a mixin of
:class:`~trajectory_tracking.nodes.executor.ExecutorNode`): every ``cmd_vel`` is built by
:func:`_twist` (the final clamp, :func:`trajectory_tracking.model.clamp_command`); the status
(``executor/status``, ``executor/status_json``) is the executor's plus the loop's timing figures;
``executor/markers`` shows the reference path, the reference point, the robot and the error bound.
"""

from __future__ import annotations

import math
import time
from typing import Any, Dict, Optional

import rospy
from geometry_msgs.msg import Point, Twist
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from trajectory_tracking.executor import ExecutorParams
from trajectory_tracking.model import RobotLimits, clamp_command
from trajectory_tracking.params import declared

PARAMS = declared("executor")
"""The node's parameters (names, defaults, ranges; meanings in ``config/burger.yaml`` and
``config/executor.yaml``)."""

DEFAULT_LIMITS = ExecutorParams().limits
"""The default limits: what the zeros published before the parameters are validated (a bad
parameter) are clamped to (zero stays zero under any limits)."""


def _twist(v: float, w: float, limits: RobotLimits) -> Twist:
    """The ``cmd_vel`` message of ``(v, w)`` after the final clamp (``model.clamp_command``).

    Every ``cmd_vel`` the node publishes is built here, the zeros included: ``|v| ≤ v_max``,
    ``|w| ≤ w_max``, NaN/Inf → 0 whatever the caller passes.
    """
    vc, wc = clamp_command(v, w, limits)
    msg = Twist()
    msg.linear.x = float(vc)
    msg.angular.z = float(wc)
    return msg


def _due(now: float, last: float, period: float) -> bool:
    """Whether a throttled publication (status, reference, markers) is due at ``now``.

    Also when the clock is before the last one (ROS time moved backwards): the status then
    shows the reset at once instead of after the clock has caught up.
    """
    return now < last or now - last >= period


def _ms(x: Optional[float]) -> Optional[float]:
    return None if x is None else x * 1e3


class NodeOutputs:
    """The node's status, markers and zero commands (attributes: those of ``ExecutorNode``)."""

    # set by ExecutorNode.__init__
    lock: Any
    ex: Any
    params: Any
    limits: RobotLimits
    pub_cmd: Any
    pub_status: Any
    pub_markers: Any
    frame_id: str
    loop_kind: str
    schedule: Any
    period_stats: Any
    latency_stats: Any
    n_ticks: int
    pull_ins: int
    t_first_mono: Optional[float]
    last_tick_mono: Optional[float]
    path_marker_sent: bool
    path_marker: Optional[Marker]

    def status_dict(self, now: float) -> Dict[str, Any]:
        """The executor's status plus the node's timing statistics."""
        with self.lock:
            st = self.ex.status(now)
        # one copy of each sample buffer (8192 periods, 4096 latencies) at 10 Hz, not six
        p50 = self.period_stats.percentile(50)
        jit = self.period_stats.percentiles((50, 99, 100), center=1.0 / self.params.rate_hz) or [None] * 3
        lat = self.latency_stats.percentiles((50, 99)) or [None] * 2
        st.update({
            "rate_hz_achieved": (self.n_ticks - 1) / (self.last_tick_mono - self.t_first_mono)
            if self.n_ticks > 1 and self.last_tick_mono and self.t_first_mono
            and self.last_tick_mono > self.t_first_mono else None,
            "period_ms_p50": _ms(p50),
            "period_jitter_ms_p50": _ms(jit[0]),
            "period_jitter_ms_p99": _ms(jit[1]),
            "period_jitter_ms_max": _ms(jit[2]),
            "latency_ms_p50": _ms(lat[0]),
            "latency_ms_p99": _ms(lat[1]),
            "latency_samples": self.latency_stats.count,
            "pull_ins": self.pull_ins,
            "loop_behind_ms": (_ms(self.schedule.behind_s(time.monotonic()))
                               if self.loop_kind == "monotonic" else None),
            "loop_stalled_ticks": self.schedule.stalled_ticks,
            "loop_caught_up_ticks": self.schedule.caught_up_ticks,
            "loop_resyncs": self.schedule.resyncs,
            "loop_dropped_ticks": self.schedule.dropped_ticks,
            "loop": self.loop_kind,
            "ros_time": now,
        })
        return st

    def publish_status(self, now: float) -> None:
        """Publish ``executor/status`` (TrackingStatus) and ``executor/status_json`` (strict JSON)."""
        self.pub_status.publish_status(self.status_dict(now), now, self.frame_id)

    def publish_markers(self, now: float, cmd: Any) -> None:
        """Reference path (once per trajectory), reference point, robot, error-bound circle.

        With an estimator that has a covariance, also its 3-σ position ellipse (``estimate_3sigma``).
        """
        arr = MarkerArray()
        stamp = rospy.Time.from_sec(now)
        traj = self.ex.trajectory

        def marker(mid: int, mtype: int, ns: str, rgba: tuple) -> Marker:
            m = Marker()
            m.header.frame_id = self.frame_id
            m.header.stamp = stamp
            m.ns, m.id, m.type, m.action = ns, mid, mtype, Marker.ADD
            m.pose.orientation.w = 1.0
            m.color = ColorRGBA(*rgba)
            return m

        if traj is not None:
            # built once per trajectory, sent every time (the topic is latched: late RViz sees it)
            if not self.path_marker_sent or self.path_marker is None:
                m = marker(0, Marker.LINE_STRIP, "reference_path", (0.2, 0.4, 1.0, 0.8))
                step = max(1, len(traj) // 2000)
                m.points = [Point(float(x), float(y), 0.0) for x, y in traj.xy[::step]]
                m.scale.x = 0.005
                self.path_marker = m
                self.path_marker_sent = True
            self.path_marker.header.stamp = stamp
            arr.markers.append(self.path_marker)
        if cmd is not None and cmd.reference is not None:
            m = marker(1, Marker.SPHERE, "reference", (0.1, 0.3, 1.0, 1.0))
            m.pose.position.x, m.pose.position.y = cmd.reference
            m.scale.x = m.scale.y = m.scale.z = 0.02
            arr.markers.append(m)
            if cmd.bound is not None and cmd.bound > 0:
                b = marker(3, Marker.CYLINDER, "error_bound", (1.0, 0.6, 0.0, 0.25))
                b.pose.position.x, b.pose.position.y = cmd.reference
                b.scale.x = b.scale.y = 2.0 * min(cmd.bound, 10.0)
                b.scale.z = 0.002
                arr.markers.append(b)
        if cmd is not None and cmd.estimate is not None and cmd.theta is not None:
            r = marker(2, Marker.ARROW, "robot", (0.1, 0.8, 0.2, 1.0))
            th = cmd.theta
            l = self.params.l_m  # noqa: E741
            xc, yc = cmd.estimate[0] - l * math.cos(th), cmd.estimate[1] - l * math.sin(th)
            r.pose.position.x, r.pose.position.y = xc, yc
            r.pose.orientation.z, r.pose.orientation.w = math.sin(th / 2), math.cos(th / 2)
            r.scale.x, r.scale.y, r.scale.z = 0.1, 0.02, 0.02
            arr.markers.append(r)
            cov = getattr(self.ex, "estimate_cov", None)  # the estimator's, when it has one
            if cov is not None:
                from trajectory_tracking.estimators.base import covariance_ellipse

                a, b_, ang = covariance_ellipse(cov, 3.0)
                u = marker(4, Marker.CYLINDER, "estimate_3sigma", (0.8, 0.1, 0.8, 0.35))
                u.pose.position.x, u.pose.position.y = xc, yc
                u.pose.orientation.z, u.pose.orientation.w = math.sin(ang / 2), math.cos(ang / 2)
                u.scale.x, u.scale.y, u.scale.z = 2.0 * min(a, 10.0), 2.0 * min(b_, 10.0), 0.003
                arr.markers.append(u)
        if arr.markers:
            self.pub_markers.publish(arr)

    def publish_zero(self, times: int = 3, spacing_s: float = 0.02) -> None:
        """Publish zero velocity a few times (end, error, shutdown)."""
        for i in range(times):
            try:
                self.pub_cmd.publish(_twist(0.0, 0.0, self.limits))
            except Exception:
                return
            if i + 1 < times:
                time.sleep(spacing_s)

    def _drain_log(self) -> None:
        for line in self.ex.pop_log():
            if line.startswith("error"):
                rospy.logerr("executor: %s", line)
            elif "WARNING" in line or line.startswith(("stale", "reset", "clock", "pose gate",
                                                       "tuning refused")):
                rospy.logwarn("executor: %s", line)
            else:
                rospy.loginfo("executor: %s", line)
