"""ROS node ``executor``: publishes ``cmd_vel`` at ``rate_hz`` from delivered poses and a trajectory.

A thin wrapper over :class:`trajectory_tracking.executor.Executor` (all the logic, pure and
tested without ROS). The command loop runs in a dedicated thread, independent of pose arrival
(see ``~loop``); poses only update the executor's state. Modes, heading sources and safety
behaviour: see :mod:`trajectory_tracking.executor` and ``docs/README_executor.md``.

Topics:
    subscribes ``~zb_topic``, ``~zc_topic`` (the link's poses): geometry_msgs/PoseStamped,
        tcp_nodelay, queue 1; ``~trajectory_topic``: nav_msgs/Path whose poses'
        ``header.stamp`` are the sample times (relative to the first), used when ``~trajectory``
        is empty (or when not running); ``~heartbeat_topic`` (std_msgs/UInt32, the link's heartbeat,
        intermittent mode) and ``~odom_topic`` (nav_msgs/Odometry, open loop): the dead-link
        watchdogs of :mod:`trajectory_tracking.liveness` (``""``: not watched).
    publishes ``~cmd_vel_topic`` (geometry_msgs/Twist, ``rate_hz``), ``~request_topic`` (std_msgs/Header,
        intermittent mode), ``executor/status`` (trajectory_tracking/TrackingStatus, typed) and
        ``executor/status_json`` (std_msgs/String, the whole dictionary as JSON), both latched at
        ``~status_rate_hz`` (:mod:`trajectory_tracking.nodes.status_pub`),
        ``executor/reference`` (geometry_msgs/PointStamped, ``~reference_rate_hz``),
        ``executor/markers`` (visualization_msgs/MarkerArray, ``~marker_rate_hz``),
        ``executor/tick`` (std_msgs/Header, every tick, right after its ``cmd_vel``: ``stamp`` the
        clock reading the command was computed for, ``seq`` the tick count; ``~publish_ticks``).
    ``/diagnostics`` (diagnostic_msgs/DiagnosticArray, ``~diagnostics_rate_hz``: pose age, pose rate,
        command rate, velocity limits, watchdog; :mod:`trajectory_tracking.nodes.diagnostics`).
    service ``executor/start`` (std_srvs/Trigger): start (``start_on: service``) or resume after a
        segment's stop; ``executor/stop``, ``executor/pause``, ``executor/resume`` (std_srvs/Trigger,
        :mod:`trajectory_tracking.nodes.executor_services`); every accepted call of the four is
        published on ``executor/run_control`` (std_msgs/Header) for the bags.
    dynamic_reconfigure server ``executor/tuning`` (live tuning of ``k``, ``m``, ``epsilon_m``, ``p``,
        ``pose_timeout_s``, ``heading_source``, applied at a tick boundary:
        :mod:`trajectory_tracking.nodes.executor_reconfigure`).

Parameters: private, declared in :mod:`trajectory_tracking.params` (``EXECUTOR``: names,
defaults, types, ranges) and documented, each with its default, unit, range and meaning, in
``config/burger.yaml`` (the robot model) and ``config/executor.yaml`` (everything else), which
every launch file loads. The control parameters are validated together by
:class:`~trajectory_tracking.executor.ExecutorParams`; the node's own (topics, loop, outputs)
by :func:`~trajectory_tracking.nodes.common.get_param`. The ``monotonic`` loop's phase lock,
pull-in and bounded catch-up: :mod:`trajectory_tracking.tick_schedule`.
"""

from __future__ import annotations

import functools
import math
import sys
import threading
import time
from typing import Any, Dict, List, Optional

import rospy
from geometry_msgs.msg import Point, PointStamped, PoseStamped, Twist
from nav_msgs.msg import Odometry, Path
from std_msgs.msg import ColorRGBA, Header, UInt32
from std_srvs.srv import Trigger, TriggerResponse
from visualization_msgs.msg import Marker, MarkerArray

from trajectory_tracking.errors import TrackingError, TrajectoryError, require
from trajectory_tracking.executor import (
    Executor,
    ExecutorParams,
    RollingStats,
    write_run_outputs,
)
from trajectory_tracking.liveness import WATCHED
from trajectory_tracking.model import RobotLimits, clamp_command
from trajectory_tracking.nodes import executor_services
from trajectory_tracking.nodes.common import check_unknown_params, get_param, is_legal_topic, warn_gains
from trajectory_tracking.nodes.diagnostics import start as start_diagnostics
from trajectory_tracking.nodes.status_pub import StatusPublisher
from trajectory_tracking.params import EXECUTOR_CONTROL, declared
from trajectory_tracking.run_control import IN_PROGRESS
from trajectory_tracking.tick_schedule import TickSchedule, TickScheduleParams
from trajectory_tracking.trajectory import Trajectory, load

EXIT_ERROR = 2
"""Exit status after a bad parameter or trajectory."""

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


def trajectory_from_path(msg: Path) -> Trajectory:
    """nav_msgs/Path -> Trajectory: times are the poses' stamps relative to the first.

    Raises:
        TrajectoryError: fewer than two poses, non-increasing times, non-finite values.
    """
    if len(msg.poses) < 2:
        raise TrajectoryError(f"trajectory topic: need at least two poses, got {len(msg.poses)}")
    t0 = msg.poses[0].header.stamp.to_sec()
    t = [p.header.stamp.to_sec() - t0 for p in msg.poses]
    xy = [(p.pose.position.x, p.pose.position.y) for p in msg.poses]
    return Trajectory.from_arrays(t, xy, source="trajectory topic")


class ExecutorNode:
    """The node (see the module docstring)."""

    def __init__(self, pub_cmd: Any, pub_status: Any) -> None:
        self.lock = threading.RLock()
        self.pub_lock = threading.Lock()  # orders the loop's cmd_vel against the shutdown zeros
        self.stopping = False
        self.run_epoch = 0  # bumped by a stop/pause (under lock and pub_lock): see executor_services
        self.reconf: Optional[Any] = None  # the live tuning (nodes/executor_reconfigure), made by main()
        self.done = threading.Event()
        self.pub_cmd = pub_cmd
        self.pub_status = pub_status
        self.exit_on_error = get_param(PARAMS["exit_on_error"])
        self.exit_on_finish = get_param(PARAMS["exit_on_finish"])
        self.output_dir = get_param(PARAMS["output_dir"])
        self.frame_id = get_param(PARAMS["frame_id"])
        self.loop_kind = get_param(PARAMS["loop"])
        self.phase_lock = get_param(PARAMS["phase_lock"])
        # out of range is an error naming the parameter (a negative phase_lock_max_us would
        # shift every period, i.e. change the rate), never a silent clamp
        self.phase_max_s = get_param(PARAMS["phase_lock_max_us"]) * 1e-6
        self.phase_target_s = get_param(PARAMS["phase_lock_target_us"]) * 1e-6
        self.phase_gain = get_param(PARAMS["phase_lock_gain"])
        self.catchup_s = get_param(PARAMS["catchup_s"])
        self.catchup_margin_s = get_param(PARAMS["catchup_margin_us"]) * 1e-6
        self.pull_in_s = get_param(PARAMS["pull_in_us"]) * 1e-6
        self.wake = threading.Event()  # set by a fresh pose to pull the next tick in
        self.status_period = 1.0 / get_param(PARAMS["status_rate_hz"])
        self.reference_period = 1.0 / get_param(PARAMS["reference_rate_hz"])
        self.marker_period = 1.0 / get_param(PARAMS["marker_rate_hz"])
        values = {}
        for decl in EXECUTOR_CONTROL:  # validated together by ExecutorParams (k, m: "" = tune)
            if rospy.has_param("~" + decl.name):
                values[decl.name] = rospy.get_param("~" + decl.name)
        self.params = ExecutorParams.from_mapping(values)  # raises ParameterError naming the parameter
        self.ex = Executor(self.params)
        period = 1.0 / self.params.rate_hz
        require(self.catchup_margin_s <= period, "~catchup_margin_us",
                f"must be <= the period 1/rate_hz = {period * 1e6:.0f} us, "
                f"got {self.catchup_margin_s * 1e6:g}")
        self.schedule = TickSchedule(TickScheduleParams(
            period_s=period, catchup_s=self.catchup_s, catchup_margin_s=self.catchup_margin_s,
            phase_max_s=self.phase_max_s if self.phase_lock else 0.0,
            phase_target_s=self.phase_target_s, phase_gain=self.phase_gain, pull_in_s=self.pull_in_s))
        self.limits = self.params.limits  # the final clamp of every cmd_vel (_twist)
        self.traj_name = get_param(PARAMS["trajectory"])
        # -- the rest of the graph
        self.pub_req = rospy.Publisher(get_param(PARAMS["request_topic"]), Header, queue_size=1,
                                       tcp_nodelay=True)
        self.pub_ref = rospy.Publisher("executor/reference", PointStamped, queue_size=2)
        # one small stamped message per tick, for the bag replay's tick times (the reference's
        # queue of 2 drops under load); a deep queue: the recorder may lag by tens of ms
        self.pub_tick = (rospy.Publisher("executor/tick", Header, queue_size=100)
                         if get_param(PARAMS["publish_ticks"]) else None)
        self.pub_markers = rospy.Publisher("executor/markers", MarkerArray, queue_size=1, latch=True)
        self.period_stats = RollingStats(8192)
        self.latency_stats = RollingStats(4096)
        self.latest_arrival_mono: Optional[float] = None
        self.n_ticks = 0
        self.t_first_mono: Optional[float] = None
        self.last_tick_mono: Optional[float] = None
        self.pose_seq = 0  # fresh poses accepted so far
        self.used_seq = 0  # pose_seq when the last command was computed
        self.pull_ins = 0  # ticks run early for a fresh pose (pull_in_us)
        self.finished_handled = False
        self.req_seq = 0
        self.last_status = self.last_ref = self.last_markers = -1e9
        self.path_marker_sent = False
        self.path_marker: Optional[Marker] = None
        if self.traj_name:
            traj = load(self.traj_name)  # raises TrajectoryError (file:line: what)
            self.ex.set_trajectory(traj)  # raises TrajectoryTooFastError (2.18)
            warn_gains(self.ex.k, self.ex.m, self.limits, traj.speed_max, self.params.tune_margin)
        self._drain_log()
        self.sub_zb = rospy.Subscriber(get_param(PARAMS["zb_topic"]), PoseStamped, self._on_zb,
                                       queue_size=1, tcp_nodelay=True)
        self.sub_zc = rospy.Subscriber(get_param(PARAMS["zc_topic"]), PoseStamped, self._on_zc,
                                       queue_size=1, tcp_nodelay=True)
        self.ex.pairing.expect_zc = True  # the first zb poses wait for a zc too (pose_pairing)
        self.sub_traj = rospy.Subscriber(get_param(PARAMS["trajectory_topic"]), Path,
                                         self._on_path, queue_size=1)
        self.run_srvs = executor_services.advertise(self, lambda: _twist(0.0, 0.0, self.limits))
        self.srv = rospy.Service("executor/start", Trigger, self._on_start)
        self.sub_beats = [  # dead-link watchdogs: only the signals this mode watches
            rospy.Subscriber(topic, msg_type, self._on_beat, callback_args=name, queue_size=10,
                             tcp_nodelay=True)
            for name, topic, msg_type in (("heartbeat", get_param(PARAMS["heartbeat_topic"]), UInt32),
                                          ("odom", get_param(PARAMS["odom_topic"]), Odometry))
            if topic and name in WATCHED[self.params.mode]]
        self.diagnostics = start_diagnostics(self, get_param(PARAMS["cmd_vel_topic"]))  # /diagnostics
        rospy.loginfo("executor: mode %s, controller %s, heading %s, %g Hz, loop %s%s; %s", self.params.mode,
                      self.params.controller_name, self.params.heading_source, self.params.rate_hz,
                      self.loop_kind,
                      " (phase lock)" if self.phase_lock and self.loop_kind == "monotonic" else "",
                      "trajectory " + self.traj_name if self.traj_name
                      else "waiting for a trajectory on the topic")

    # ------------------------------------------------------------------ callbacks
    def _on_zb(self, msg: PoseStamped) -> None:
        arrival = time.monotonic()
        q = msg.pose.orientation
        with self.lock:
            now = rospy.get_time()
            gated, accepted = self.ex.gate.total, self.ex.counters.poses_accepted
            ok = self.ex.on_pose(msg.header.stamp.to_sec(), now, (msg.pose.position.x, msg.pose.position.y),
                                 (q.x, q.y, q.z, q.w), frame_id=msg.header.frame_id)
            gated = self.ex.gate.total > gated  # the gate logs its own line (once per episode)
            if self.ex.counters.poses_accepted > accepted:  # this one, or the held one it displaced
                self._fresh_pose(arrival)  # (held: usable once its zc came, _on_zc)
        if not ok and not gated:
            c = self.ex.counters
            rospy.logwarn_throttle(2.0, "executor: pose rejected (stamp %.3f): %d rejected so far"
                                   " (non-finite %d, out of order %d, future %d, other %d)",
                                   msg.header.stamp.to_sec(), c.rejected, c.rejected_nonfinite,
                                   c.rejected_out_of_order, c.rejected_future, c.rejected_other)

    def _on_beat(self, msg: Any, name: str) -> None:
        with self.lock:
            self.ex.on_beat(name, rospy.get_time(), msg.data if name == "heartbeat" else None)

    def _fresh_pose(self, arrival: float) -> None:
        """A pose became usable at ``arrival`` (monotonic): the loop may pull its tick in."""
        self.pose_seq += 1
        self.latest_arrival_mono = arrival
        if self.loop_kind == "monotonic" and self.schedule.on_pose(arrival):
            self.wake.set()  # the next tick is far away: run it now

    def _on_zc(self, msg: PoseStamped) -> None:
        if self.params.heading_source == "estimate":
            return
        arrival = time.monotonic()
        with self.lock:  # two_points: the heading; orientation: the pose gates' zb-zc checks
            now = rospy.get_time()
            accepted = self.ex.counters.poses_accepted
            self.ex.on_zc_pose(msg.header.stamp.to_sec(), now, (msg.pose.position.x, msg.pose.position.y),
                               frame_id=msg.header.frame_id)
            if self.ex.counters.poses_accepted > accepted:  # a held zb, gated with this zc
                self._fresh_pose(arrival)

    def _on_path(self, msg: Path) -> None:
        try:
            traj = trajectory_from_path(msg)
        except TrackingError as exc:
            rospy.logerr("executor: trajectory topic rejected: %s", exc)
            return
        with self.lock:
            if self.ex.state in IN_PROGRESS:
                rospy.logwarn("executor: a trajectory is running; the one received on the topic is ignored")
                return
            if self.ex.state == "error":
                return
            try:
                self.ex.set_trajectory(traj, fatal=False)
                warn_gains(self.ex.k, self.ex.m, self.limits, traj.speed_max, self.params.tune_margin)
            except TrackingError as exc:
                rospy.logerr("executor: trajectory topic rejected: %s", exc)
                self._drain_log()
                return
            self.finished_handled = False
            self.path_marker_sent = False
        rospy.loginfo("executor: trajectory received on the topic: %d samples, %.2f s", len(traj),
                      traj.duration)
        self._drain_log()
        if self.reconf is not None:
            self.reconf.sync()  # the tuning server shows the gains (2.18) chose for this trajectory

    def _on_start(self, _req: Any) -> TriggerResponse:
        with self.lock:
            now = rospy.get_time()
            ok, message = self.ex.start(now)
            self.finished_handled = False
            if ok:
                self.run_srvs.event("start", now)  # recorded: the bag replay starts there too
        rospy.loginfo("executor: start service: %s", message)
        return TriggerResponse(success=ok, message=message)

    # ------------------------------------------------------------------ the loop
    def tick(self) -> None:
        """One command: compute, publish cmd_vel (and the request, status, reference, markers)."""
        mono = time.monotonic()
        if self.last_tick_mono is not None:
            self.period_stats.add(mono - self.last_tick_mono)
        else:
            self.t_first_mono = mono
        self.last_tick_mono = mono
        self.n_ticks += 1
        with self.lock:
            now = rospy.get_time()
            if self.reconf is not None:  # live tuning: a change is applied here, between two ticks
                self.reconf.apply_pending(now)
            cmd = self.ex.command(now)
            self.used_seq = self.pose_seq
            epoch = self.run_epoch
        with self.pub_lock:
            if self.stopping:
                return
            same = epoch == self.run_epoch  # else a stop/pause came in meanwhile: zero (executor_services)
            self.pub_cmd.publish(_twist(cmd.v if same else 0.0, cmd.w if same else 0.0, self.limits))
        if self.pub_tick is not None:
            self.pub_tick.publish(Header(seq=self.n_ticks, stamp=rospy.Time.from_sec(now)))
        if cmd.new_pose and self.latest_arrival_mono is not None:
            self.latency_stats.add(time.monotonic() - self.latest_arrival_mono)
        if cmd.request:
            self.req_seq += 1
            h = Header(seq=self.req_seq, stamp=rospy.Time.from_sec(now), frame_id=self.frame_id)
            self.pub_req.publish(h)
        if cmd.reference is not None and _due(now, self.last_ref, self.reference_period):
            self.last_ref = now
            ps = PointStamped()
            ps.header.stamp = rospy.Time.from_sec(now)
            ps.header.frame_id = self.frame_id
            ps.point.x, ps.point.y = cmd.reference
            self.pub_ref.publish(ps)
        if _due(now, self.last_status, self.status_period):
            self.last_status = now
            self.publish_status(now)
        if _due(now, self.last_markers, self.marker_period):
            self.last_markers = now
            self.publish_markers(now, cmd)
        self._drain_log()
        if cmd.state == "finished" and not self.finished_handled:
            self.finished_handled = True
            self.publish_status(now)
            # summary, files and shutdown off the loop: the loop keeps publishing zero meanwhile
            threading.Thread(target=self.finish, name="executor_finish", daemon=True).start()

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

    def finish(self) -> None:
        """End of the trajectory: summary, output files, and shutdown when ``exit_on_finish``."""
        self.publish_zero()
        with self.lock:
            summary = self.ex.summary()
        st = self.status_dict(rospy.get_time())
        for key in ("rate_hz_achieved", "period_jitter_ms_p50", "period_jitter_ms_p99",
                    "period_jitter_ms_max", "latency_ms_p50", "latency_ms_p99"):
            summary[key] = st.get(key)
        print(format_summary(summary), flush=True)
        if self.output_dir:
            try:
                with self.lock:
                    paths = write_run_outputs(self.ex, self.output_dir, extra=summary)
                for p in paths.values():
                    print(f"executor: wrote {p}", flush=True)
            except Exception as exc:
                rospy.logerr("executor: could not write the run outputs to %s: %s", self.output_dir, exc)
        if self.exit_on_finish:
            self.done.set()
            rospy.signal_shutdown("trajectory finished")

    # -- loops
    def run_rate(self) -> None:
        """Thread + rospy.Rate (works under simulated time)."""
        rate = rospy.Rate(self.params.rate_hz)
        while not rospy.is_shutdown() and not self.done.is_set():
            try:
                self.tick()
                rate.sleep()
            except rospy.ROSTimeMovedBackwardsException:
                self._time_backwards()
                rate = rospy.Rate(self.params.rate_hz)
            except rospy.ROSInterruptException:
                break
            except Exception as exc:
                self._loop_error(exc)

    def run_monotonic(self) -> None:
        """Thread sleeping to absolute monotonic deadlines (wall time), as TickSchedule says.

        That is: phase lock, pull-ins that replace a tick, a stall's ticks caught up, and the rate
        cap (no 1 s window with more than floor(1.01 rate_hz) ticks).
        """
        with self.lock:
            wake_at = self.schedule.start(time.monotonic())
        while not rospy.is_shutdown() and not self.done.is_set():
            delay = wake_at - time.monotonic()
            if delay > 0 and self.wake.wait(delay):
                self.pull_ins += 1  # a fresh pose with the next tick far away: run it now
            t = time.monotonic()
            try:
                self.tick()
            except Exception as exc:
                self._loop_error(exc)
            with self.lock:
                self.wake.clear()
                wake_at = self.schedule.after_tick(t, time.monotonic())
                now = time.monotonic()
                if self.pose_seq != self.used_seq and self.latest_arrival_mono is not None \
                        and self.schedule.wants_pull_in(self.latest_arrival_mono, now):
                    # a pose arrived while the tick ran, after its command was computed (refused
                    # ahead of the grid or by the rate cap: a pull-in replaces a tick, never adds one)
                    self.pull_ins += 1
                    wake_at = now

    def run_timer(self) -> None:
        """rospy.Timer (jitter comparison); jumps of ROS time are caught in the callback."""

        def cb(_ev: Any) -> None:
            try:
                self.tick()
            except Exception as exc:
                self._loop_error(exc)

        timer = rospy.Timer(rospy.Duration(1.0 / self.params.rate_hz), cb, reset=True)
        while not rospy.is_shutdown() and not self.done.is_set():
            self.done.wait(0.2)
        timer.shutdown()

    def _time_backwards(self) -> None:
        # the executor decides at the next command (Executor._check_clock): a step back by up to
        # clock_back_tolerance_s holds the reference (zero velocity), a larger one resets it
        rospy.logdebug("executor: ROS time moved backwards (rospy.Rate): the next command decides")
        self.publish_zero(1)
        self.last_status = self.last_ref = self.last_markers = -1e9

    def _loop_error(self, exc: Exception) -> None:
        rospy.logerr_throttle(1.0, "executor: error in the command loop (zero velocity): %s: %s",
                              type(exc).__name__, exc)
        self.publish_zero(1)

    def spin(self) -> None:
        """Run the loop chosen by ``~loop`` until shutdown."""
        kind = self.loop_kind
        if kind == "monotonic" and rospy.get_param("/use_sim_time", False):
            rospy.loginfo("executor: /use_sim_time is set: using the rospy.Rate loop")
            kind = "rate"
        if kind == "timer":
            self.run_timer()
            return
        target = self.run_monotonic if kind == "monotonic" else self.run_rate
        th = threading.Thread(target=target, name="executor_loop", daemon=True)
        th.start()
        while th.is_alive() and not rospy.is_shutdown():
            th.join(0.2)

    def on_shutdown(self) -> None:
        """Stop the loop and publish zero a few times.

        Registered with ``rospy.on_shutdown`` and run first on an XML-RPC shutdown request (see
        :func:`zero_before_xmlrpc_shutdown`).
        """
        with self.pub_lock:
            first = not self.stopping
            self.stopping = True
        self.done.set()
        if first:
            self.publish_zero(times=5, spacing_s=0.02)


def zero_before_xmlrpc_shutdown(hook: Any) -> bool:
    """Run ``hook`` (publish zero) first when the node is shut down through XML-RPC.

    ``rosnode kill`` calls the node's XML-RPC ``shutdown``, which closes every connection of the
    node *before* ``signal_shutdown`` runs the ``rospy.on_shutdown`` hooks, so zeros published
    there never leave the process. This wraps ``rospy.impl.masterslave.ROSHandler.shutdown``
    (a class attribute: the already-registered handler instance picks it up at the next call)
    so that ``hook`` runs while the connections are still up, then calls the original with the
    same arguments (``*args, **kwargs``: no assumption about its signature; its own argument
    checks and return value are kept). SIGINT and ``signal_shutdown`` keep using
    ``rospy.on_shutdown``. Installing it twice wraps the original once.

    It relies on rospy internals, so it degrades to "not installed" (a debug line, return
    ``False``; ``rospy.on_shutdown`` still publishes zero, only too late on ``rosnode kill``, and
    the robot's own ``cmd_vel`` timeout stops it) when ``rospy.impl.masterslave``, its
    ``ROSHandler`` or a callable ``ROSHandler.shutdown`` is missing. A failing ``hook`` is
    reported on stderr and the original shutdown still runs.

    Returns:
        Whether the wrapper is installed.
    """
    try:
        from rospy.impl import masterslave
    except ImportError as exc:
        rospy.logdebug("executor: rospy.impl.masterslave not importable (%s): no zero before an XML-RPC"
                       " shutdown (rospy.on_shutdown still publishes zero)", exc)
        return False
    cls = getattr(masterslave, "ROSHandler", None)
    orig = getattr(cls, "shutdown", None) if cls is not None else None
    if cls is None or not callable(orig):
        rospy.logdebug("executor: rospy.impl.masterslave.ROSHandler.shutdown not found: no zero before an"
                       " XML-RPC shutdown (rospy.on_shutdown still publishes zero)")
        return False
    base = getattr(orig, "_tt_original", orig)

    @functools.wraps(base)
    def shutdown(*args: Any, **kwargs: Any) -> Any:
        try:
            hook()
        except Exception as exc:
            sys.stderr.write(f"executor: zero before shutdown failed: {exc}\n")
        return base(*args, **kwargs)

    shutdown._tt_original = base  # type: ignore[attr-defined]
    cls.shutdown = shutdown
    rospy.logdebug("executor: ROSHandler.shutdown wrapped: zero velocity before an XML-RPC shutdown")
    return True


def _ms(x: Optional[float]) -> Optional[float]:
    return None if x is None else x * 1e3


def format_summary(s: Dict[str, Any]) -> str:
    """Human-readable run summary (printed at the end)."""

    def f(key: str, scale: float = 1.0, unit: str = "", fmt: str = "{:.4f}") -> str:
        v = s.get(key)
        return "n/a" if v is None else fmt.format(v * scale) + unit

    lines = [
        "==== executor run summary ====",
        f"trajectory {s.get('trajectory')}  mode {s.get('mode')}  heading {s.get('heading_source')}"
        f"  k {f('k', fmt='{:.4g}')}  m {f('m', fmt='{:.4g}')}",
        f"duration {f('duration_s', unit=' s', fmt='{:.2f}')}  state {s.get('state')}",
        f"error ({s.get('error_source')}): RMS {f('rms_error_m', 100, ' cm', '{:.2f}')}"
        f"  max {f('max_error_m', 100, ' cm', '{:.2f}')}  final {f('final_error_m', 100, ' cm', '{:.2f}')}",
        f"transmissions used {s.get('transmissions_used')}  (triggers {s.get('triggers')},"
        f" poses accepted {s.get('poses_accepted')}, rejected {s.get('rejected_poses')})",
        f"velocity-limit violations {s.get('velocity_limit_violations')}  (saturated commands"
        f" {s.get('saturated_commands')}, max |v| {f('max_abs_v_mps', fmt='{:.3f}')} m/s,"
        f" max |w| {f('max_abs_w_radps', fmt='{:.3f}')} rad/s)",
        f"rate {f('rate_hz_achieved', fmt='{:.2f}')} Hz  jitter p50/p99/max "
        f"{f('period_jitter_ms_p50', fmt='{:.3f}')}/{f('period_jitter_ms_p99', fmt='{:.3f}')}/"
        f"{f('period_jitter_ms_max', fmt='{:.3f}')} ms  latency p50/p99 {f('latency_ms_p50', fmt='{:.2f}')}/"
        f"{f('latency_ms_p99', fmt='{:.2f}')} ms",
    ]
    return "\n".join(lines)


def _fail_and_exit(pub: Optional[Any], message: str) -> int:
    rospy.logfatal("%s: %s (robot kept stopped)", rospy.get_name(), message)
    if pub is not None:
        deadline = time.monotonic() + 1.0
        while pub.get_num_connections() == 0 and time.monotonic() < deadline and not rospy.is_shutdown():
            time.sleep(0.02)
        for _ in range(5):
            pub.publish(_twist(0.0, 0.0, DEFAULT_LIMITS))
            time.sleep(0.02)
    sys.stderr.flush()
    return EXIT_ERROR


def _stay_in_error(pub_cmd: Any, pub_status: Any, message: str, rate_hz: float) -> int:
    """``exit_on_error: false``: publish zero and the error status until shutdown."""
    rospy.logerr("%s: %s; staying up in state error, publishing zero velocity", rospy.get_name(), message)
    period = 1.0 / (rate_hz if rate_hz > 0 else PARAMS["rate_hz"].default)
    status = {"state": "error", "reason": message, "error": message}
    k = 0
    next_t = time.monotonic()
    while not rospy.is_shutdown():
        pub_cmd.publish(_twist(0.0, 0.0, DEFAULT_LIMITS))
        if k % max(1, int(0.1 / period)) == 0:
            pub_status.publish_status(status, rospy.get_time())
        k += 1
        next_t += period
        time.sleep(max(0.0, next_t - time.monotonic()))
    return 0


def main(argv: Optional[List[str]] = None) -> int:
    """Entry point of ``scripts/executor``."""
    rospy.init_node("executor", argv=argv)
    check_unknown_params(PARAMS.values(), allowed=("tuning",))  # ~tuning/*: the live tuning's mirror
    cmd_vel = PARAMS["cmd_vel_topic"]
    topic = rospy.get_param("~" + cmd_vel.name, cmd_vel.default)
    bad_topic = not (isinstance(topic, str) and is_legal_topic(topic))
    # a bad topic name is an error like any other parameter: zero on the default topic, stopped
    pub = rospy.Publisher(cmd_vel.default if bad_topic else topic, Twist, queue_size=1, tcp_nodelay=True)
    status_pub = StatusPublisher()  # executor/status (TrackingStatus) and executor/status_json
    try:
        if bad_topic:
            raise TrackingError(f"~cmd_vel_topic: must be a non-empty legal ROS topic name, got {topic!r}")
        node = ExecutorNode(pub, status_pub)
    except (TrackingError, ValueError) as exc:
        on_error, rate_hz = PARAMS["exit_on_error"], PARAMS["rate_hz"]
        if rospy.get_param("~" + on_error.name, on_error.default) is False:
            rate = rospy.get_param("~" + rate_hz.name, rate_hz.default)
            ok_rate = (isinstance(rate, (int, float)) and not isinstance(rate, bool) and math.isfinite(rate)
                       and rate > 0)
            return _stay_in_error(pub, status_pub, str(exc), float(rate) if ok_rate else rate_hz.default)
        return _fail_and_exit(pub, str(exc))
    rospy.on_shutdown(node.on_shutdown)
    zero_before_xmlrpc_shutdown(node.on_shutdown)
    from trajectory_tracking.nodes.executor_reconfigure import ExecutorReconfigure  # generated cfg: ROS only
    node.reconf = ExecutorReconfigure(node)  # executor/tuning (dynamic_reconfigure)
    node.spin()
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
