"""ROS node ``executor``: publishes ``cmd_vel`` at ``rate_hz`` from delivered poses and a trajectory.

A thin wrapper over :class:`trajectory_tracking.executor.Executor` (all the logic, pure and
tested without ROS), in four modules besides those of the services, status, diagnostics and
live tuning named below: this one (the subscriptions, their callbacks, the set-up
and :func:`main`), :mod:`~trajectory_tracking.nodes.executor_publish` (status, markers, the
clamped ``cmd_vel``), :mod:`~trajectory_tracking.nodes.executor_loop` (the tick and the loops),
:mod:`~trajectory_tracking.nodes.executor_end` (the end of a run: summary and run outputs
written off the loop; zeros on shutdown; error exits). The command loop runs in a dedicated
thread, independent of pose arrival (see ``~loop``); poses only update the executor's state.
Controllers, heading sources and safety behaviour: see :mod:`trajectory_tracking.executor`
and ``docs/README_executor.md``.

Topics:
    subscribes ``~zb_topic``, ``~zc_topic`` (the link's poses): geometry_msgs/PoseStamped,
        tcp_nodelay, queue 1; ``~trajectory_topic``: nav_msgs/Path whose poses'
        ``header.stamp`` are the sample times (relative to the first), used when ``~trajectory``
        is empty (or when not running); ``~heartbeat_topic`` (std_msgs/UInt32, the link's heartbeat,
        a controller with triggers) and ``~odom_topic`` (nav_msgs/Odometry, open loop, and every
        controller with ``~odom_watchdog``): the dead-link watchdogs of
        :mod:`trajectory_tracking.liveness` (``""``: not watched).
    publishes ``~cmd_vel_topic`` (geometry_msgs/Twist, ``rate_hz``), ``~request_topic`` (std_msgs/Header,
        a controller with triggers), ``executor/status`` (trajectory_tracking/TrackingStatus, typed) and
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
        :mod:`trajectory_tracking.nodes.executor_reconfigure`); every accepted change is
        published on ``executor/run_control`` too (``tuning``, stamped with its tick).

Parameters: private, declared in :mod:`trajectory_tracking.params` (``EXECUTOR``: names,
defaults, types, ranges) and documented, each with its default, unit, range and meaning, in
``config/burger.yaml`` (the robot model) and ``config/executor.yaml`` (everything else), which
every launch file loads. The control parameters are validated together by
:class:`~trajectory_tracking.executor.ExecutorParams`; the node's own (topics, loop, outputs)
by :func:`~trajectory_tracking.nodes.common.get_param`. The ``monotonic`` loop's phase lock,
pull-in and bounded catch-up: :mod:`trajectory_tracking.tick_schedule`.
"""

from __future__ import annotations

import math
import sys
import threading
import time
from typing import Any, List, Optional

import rospy
from geometry_msgs.msg import PointStamped, PoseStamped, Twist
from nav_msgs.msg import Odometry, Path
from std_msgs.msg import Header, UInt32
from std_srvs.srv import Trigger, TriggerResponse
from visualization_msgs.msg import Marker, MarkerArray

from trajectory_tracking.errors import TrackingError, TrajectoryError, require
from trajectory_tracking.executor import Executor, ExecutorParams, RollingStats
from trajectory_tracking.executor_params import FORMER_PARAMS, refuse_old_mode
from trajectory_tracking.nodes import executor_services
from trajectory_tracking.nodes.common import check_unknown_params, get_param, is_legal_topic, warn_gains
from trajectory_tracking.nodes.diagnostics import start as start_diagnostics
from trajectory_tracking.nodes.executor_end import (
    EXIT_ERROR,
    RunEnd,
    _fail_and_exit,
    _stay_in_error,
    format_summary,
    zero_before_xmlrpc_shutdown,
)
from trajectory_tracking.nodes.executor_loop import CommandLoop
from trajectory_tracking.nodes.executor_publish import DEFAULT_LIMITS, PARAMS, NodeOutputs, _due, _twist
from trajectory_tracking.nodes.status_pub import StatusPublisher
from trajectory_tracking.params import EXECUTOR_CONTROL
from trajectory_tracking.run_control import IN_PROGRESS
from trajectory_tracking.tick_schedule import TickSchedule, TickScheduleParams
from trajectory_tracking.trajectory import Trajectory, load

__all__ = [
    "DEFAULT_LIMITS",
    "EXIT_ERROR",
    "PARAMS",
    "ExecutorNode",
    "_due",
    "_twist",
    "format_summary",
    "main",
    "trajectory_from_path",
    "zero_before_xmlrpc_shutdown",
]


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


class ExecutorNode(NodeOutputs, CommandLoop, RunEnd):
    """The node (see the module docstring).

    Subscriptions, callbacks and the set-up here; the publications
    (:mod:`~trajectory_tracking.nodes.executor_publish`), the loop
    (:mod:`~trajectory_tracking.nodes.executor_loop`) and the end of a run
    (:mod:`~trajectory_tracking.nodes.executor_end`) in their modules.
    """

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
        # a former parameter (mode): refused with the renaming, the robot stays stopped
        refuse_old_mode({n: rospy.get_param("~" + n) for n in FORMER_PARAMS if rospy.has_param("~" + n)})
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
        self.sub_beats = [  # dead-link watchdogs: only the signals this controller's Measures watch
            rospy.Subscriber(topic, msg_type, self._on_beat, callback_args=name, queue_size=10,
                             tcp_nodelay=True)
            for name, topic, msg_type in (("heartbeat", get_param(PARAMS["heartbeat_topic"]), UInt32),
                                          ("odom", get_param(PARAMS["odom_topic"]), Odometry))
            if topic and name in self.ex.liveness.watched]
        self.diagnostics = start_diagnostics(self, get_param(PARAMS["cmd_vel_topic"]))  # /diagnostics
        rospy.loginfo("executor: controller %s, heading %s, %g Hz, loop %s%s; %s",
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


def main(argv: Optional[List[str]] = None) -> int:
    """Entry point of ``scripts/executor``."""
    rospy.init_node("executor", argv=argv)
    # ~tuning/*: the live tuning's mirror; ~mode: the former name, refused by ExecutorNode
    check_unknown_params(PARAMS.values(), allowed=("tuning", *FORMER_PARAMS))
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
    node.join_finish()  # the run outputs complete before the process exits
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
