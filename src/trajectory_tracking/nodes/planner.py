"""ROS node ``planner``: the hand-drawn trajectory planner window on the ROS graph.

The window is :class:`trajectory_tracking.planner_ui.PlannerApp` (pygame, ~30 fps, main
thread); this module is its ROS backend. ROS callbacks (rospy's threads) only store the
latest messages under a lock; the window polls a copy each frame, so nothing here ever delays
the executor's 120 Hz loop, which runs in its own node.

Topics:
    subscribes ``~pose_topic`` (/vrpn_client_node/zb/pose, geometry_msgs/PoseStamped, world):
        the robot's base point and heading, straight from the motion capture (so the display
        works on hardware too); ``executor/status`` (trajectory_tracking/TrackingStatus: state,
        t, e_norm, bound, transmissions, the estimator's 1-σ, ...; an old bag's JSON String too);
        ``executor/reference`` (geometry_msgs/PointStamped);
        ``link/transmissions`` (std_msgs/UInt32): each increment, for a triggered controller, is a
        trigger, drawn as a dot where the robot was.
    publishes ``trajectory`` (nav_msgs/Path, frame ``world``, each pose's ``header.stamp`` its
        time from 0, not latched: the executor takes it when it is not running and, with
        ``start_on: receipt``, starts at once); ``cmd_vel`` (geometry_msgs/Twist) only when
        quitting: ``~stop_repeats`` zero commands.

Several robots (``launch/multi.launch``): ``~robot_ns`` (``tb3_1``, or ``multi.launch
planner_robot:=1``) picks the robot driven: every topic above and ``~executor_ns`` are moved into
it (``/tb3_1/trajectory``, ``/tb3_1/executor/status``, ``/vrpn_client_node/tb3_1/zb/pose``,
``/tb3_1/cmd_vel``, the ``/tb3_1/executor/stop`` service;
:func:`trajectory_tracking.multi_robot.robot_topic`), so the window, under Xvfb too, sees and
commands that robot only. ``Tab`` in the window drives the next robot whose executor publishes
its status (:meth:`RosBackend.switch_robot`): nothing is sent or stopped, the previous robot keeps
what it was doing.

Stopping (Escape, closing the window, Ctrl-C, roslaunch shutting down): the planner calls the
executor's ``executor/stop`` service (std_srvs/Trigger, under ``~executor_ns``; at most
:data:`STOP_SERVICE_TIMEOUT_S` + 0.3 s to find and call it, one log line when it is absent or
does not answer), which ends the run with zero velocity at once, then publishes zero ``cmd_vel``
``~stop_repeats`` times and exits. ``hand_drawn.launch`` marks the planner ``required``: its
exit ends the launch, the executor's ``on_shutdown`` publishes zero and stops publishing, and
the robot's own ``cmd_vel`` watchdog (0.5 s, OpenCR firmware and ``robot_sim``) is the last
line. Between runs the executor is in ``finished`` and already commands zero.

Gains and limits: read from the executor's parameters (``~executor_ns``/k, m, tune_margin,
l_m, v_max_mps, w_max_radps), so the preview (2.15) and the speed cap use exactly what the
executor will use; ``k``/``m`` unset there means tuned per trajectory by (2.18), which the
preview mirrors. ``~k``/``~m`` here override (only for the preview: keep them equal).

Parameters: private, declared in :mod:`trajectory_tracking.params` (``PLANNER``) and
documented, each with its default, unit, range and meaning, in ``config/planner.yaml``; read
by :mod:`trajectory_tracking.nodes.planner_config`.

Command line: ``planner [--load FILE] [--screenshot PNG] [--max-frames N] [--robot-cycle] [--send]``;
``planner --offline
...`` runs :mod:`trajectory_tracking.cli.planner_offline` instead (no ROS needed).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import threading
import time
from typing import Any, Dict, List, Optional, Tuple

import rospy
from geometry_msgs.msg import PointStamped, PoseStamped, Twist
from nav_msgs.msg import Path
from std_msgs.msg import UInt32
from std_srvs.srv import Trigger

from trajectory_tracking.controllers import registry
from trajectory_tracking.errors import TrackingError
from trajectory_tracking.multi_robot import robot_topic
from trajectory_tracking.nodes.common import check_unknown_params, get_param
from trajectory_tracking.nodes.planner_config import (
    PARAMS,
    executor_settings,
    read_config,
    robot_names,
)
from trajectory_tracking.nodes.status_pub import decode_status
from trajectory_tracking.planner import yaw_from_quaternion
from trajectory_tracking.planner_robots import robots_in_graph
from trajectory_tracking.run_control import IN_PROGRESS
from trajectory_tracking.trajectory import Trajectory

RUNNING = IN_PROGRESS  # a run in progress: running, paused (segment stop), stale_pose, suspended

STOP_SERVICE_TIMEOUT_S = 0.5
SEND_READY_WAIT_S = 60.0
"""``--send``: how long to wait for a robot pose and the executor before giving up [s]."""
"""How long quitting waits for the executor's ``stop`` service to appear [s] (its answer: 0.3 s more)."""

def trajectory_to_path(traj: Trajectory, frame_id: str = "world", stamp: Optional[Any] = None) -> Path:
    """Trajectory -> nav_msgs/Path: one pose per sample, ``header.stamp`` = its time (from 0).

    Args:
        traj: the trajectory (its times are shifted so the first is 0).
        frame_id: frame of the poses.
        stamp: the Path's own header stamp (default now).

    Returns:
        The message.
    """
    msg = Path()
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp if stamp is not None else rospy.Time.now()
    t0 = float(traj.t[0])
    for t, (x, y) in zip(traj.t, traj.xy):
        ps = PoseStamped()
        ps.header.frame_id = frame_id
        ps.header.stamp = rospy.Time.from_sec(float(t) - t0)
        ps.pose.position.x = float(x)
        ps.pose.position.y = float(y)
        ps.pose.orientation.w = 1.0
        msg.poses.append(ps)
    return msg


class RosBackend:
    """The planner's backend on the ROS graph (see the module docstring).

    Args:
        controller: the executor's controller, a registry name (for the trigger display).
        pose_topic: the motion capture's base-point topic.
        send_wait_s: how long :meth:`send` waits for a subscriber on ``trajectory`` [s].
        stop_repeats: zero ``cmd_vel`` messages published by :meth:`stop`.
        cmd_vel_topic: where the zero commands of :meth:`stop` go.
        stop_service: the executor's stop service (std_srvs/Trigger) :meth:`stop` calls first
            (``""``: none).
        robot_ns: the robot driven among several (``""``: one robot): the status, reference,
            transmissions and trajectory topics are its (``/tb3_1/executor/status``, ...).
        settle_s: after ``finished``, wait this long before measuring the final error on the
            stopped robot (its base point from the motion capture against the trajectory's end) [s].
        base_names: ``(executor_ns, pose_topic, cmd_vel_topic)`` before any robot namespace, which
            :meth:`switch_robot` moves into the robot chosen (None: one robot, no switching).
    """

    def __init__(self, controller: str, pose_topic: str, send_wait_s: float = 3.0, stop_repeats: int = 5,
                 settle_s: float = 0.3, cmd_vel_topic: str = "cmd_vel", stop_service: str = "",
                 robot_ns: str = "", base_names: Optional[Tuple[str, str, str]] = None) -> None:
        self.controller = controller
        # each transmission is a trigger when the controller is triggered (its Measures)
        self._triggered = registry.get(controller).measures.triggers
        self.stop_service = stop_service
        self.settle_s = settle_s
        self.send_wait_s = send_wait_s
        self.stop_repeats = stop_repeats
        self.lock = threading.Lock()
        self._base: Optional[Tuple[float, float]] = None
        self._theta: Optional[float] = None
        self._status: Dict[str, Any] = {}
        self._ref: Optional[Tuple[float, float]] = None
        self._link_tx: Optional[int] = None
        self._triggers: List[Tuple[float, float]] = []
        self._run_id = 0
        self._was_running = False
        self._sent: Optional[Trajectory] = None
        self._summary: Optional[Dict[str, Any]] = None
        self._message = ""
        self._stopped = False
        self._finished_mono: Optional[float] = None
        self.base_names = base_names
        self._gen = 0  # the wiring's generation: a callback of an older wiring is ignored
        self.robot_ns = robot_ns
        self.subs: List[Any] = []
        self._wire(robot_ns, pose_topic, cmd_vel_topic)

    def _wire(self, robot_ns: str, pose_topic: str, cmd_vel_topic: str) -> None:
        """Publishers and subscribers on robot ``robot_ns``'s topics (``""``: the names as they are)."""
        def own(topic: str) -> str:
            return robot_topic(robot_ns, topic)  # robot_ns "": the topic as it is

        gen = self._gen
        self.pub_path = rospy.Publisher(own("trajectory"), Path, queue_size=1)
        self.pub_cmd = rospy.Publisher(cmd_vel_topic, Twist, queue_size=1)
        self.subs = [
            rospy.Subscriber(pose_topic, PoseStamped, self._on_pose, gen, queue_size=1, tcp_nodelay=True),
            # AnyMsg: the typed status, or an old bag's JSON String under replay.launch
            rospy.Subscriber(own("executor/status"), rospy.AnyMsg, self._on_status, gen, queue_size=5),
            rospy.Subscriber(own("executor/reference"), PointStamped, self._on_ref, gen, queue_size=1),
            rospy.Subscriber(own("link/transmissions"), UInt32, self._on_tx, gen, queue_size=10),
        ]

    def robots(self) -> Tuple[str, ...]:
        """The robots of the graph: the namespaces whose executor publishes its status (the master's list).

        Raises:
            TrackingError: the master does not answer.
        """
        try:
            topics = [name for name, _ in rospy.get_published_topics()]
        except (rospy.ROSException, OSError) as exc:
            raise TrackingError(f"planner: cannot list the master's topics ({exc})") from None
        return robots_in_graph(topics)

    def switch_robot(self, robot_ns: str) -> Dict[str, Any]:
        """Drive robot ``robot_ns`` from now on: unsubscribe and unpublish the old robot's topics.

        Sends nothing: the previous robot keeps doing what it was doing; what is shown, sent and
        stopped on quitting is robot ``robot_ns``'s from now on.

        Returns:
            The window's settings read from its executor (:func:`executor_settings`).

        Raises:
            TrackingError: this backend was built without the names to move (``base_names``).
            ParameterError: ``robot_ns`` is not one plain name.
        """
        if self.base_names is None:
            raise TrackingError("planner: this backend drives one robot only")
        ns, pose_topic, cmd_vel_topic = robot_names(robot_ns, *self.base_names)
        settings = executor_settings(ns)  # a bad parameter there: not switched
        triggered = registry.get(settings["controller"]).measures.triggers
        old = self.subs
        with self.lock:
            self._gen += 1
            self.subs = []
            self._base = self._theta = self._ref = self._link_tx = None
            self._status = {}
            self._triggers = []
            self._run_id = 0
            self._was_running = False
            self._sent = self._summary = None
            self._message = ""
            self._finished_mono = None
        for s in old:
            s.unregister()
        for p in (self.pub_path, self.pub_cmd):
            p.unregister()
        self.stop_service = f"{ns}/stop"
        self.robot_ns = robot_ns
        self.controller, self._triggered = settings["controller"], triggered
        self._wire(robot_ns, pose_topic, cmd_vel_topic)
        rospy.loginfo("planner: now driving robot %s (%s, %s); the previous one keeps what it was doing",
                      robot_ns, self.pub_path.resolved_name, pose_topic)
        return settings

    # -- callbacks (rospy threads): store, never compute much
    def _on_pose(self, msg: PoseStamped, gen: int) -> None:
        p, q = msg.pose.position, msg.pose.orientation
        if not all(math.isfinite(v) for v in (p.x, p.y, q.x, q.y, q.z, q.w)):
            return
        with self.lock:
            if gen != self._gen:
                return
            self._base = (p.x, p.y)
            self._theta = yaw_from_quaternion(q.x, q.y, q.z, q.w)

    def _on_status(self, msg: Any, gen: int) -> None:
        st = decode_status(msg)  # the status dictionary's keys (NaN: None)
        if st is None:
            return
        with self.lock:
            if gen != self._gen:
                return
            self._status = st
            state = str(st.get("state", ""))
            running = state in RUNNING
            if running and not self._was_running:
                self._run_id += 1
                self._summary = None
            if self._was_running and state == "finished":
                self._finished_mono = time.monotonic()
            self._was_running = running
            if state == "error":
                self._message = "executor error: " + str(st.get("error") or st.get("reason") or "")

    def _on_ref(self, msg: PointStamped, gen: int) -> None:
        with self.lock:
            if gen != self._gen:
                return
            self._ref = (msg.point.x, msg.point.y)

    def _on_tx(self, msg: UInt32, gen: int) -> None:
        with self.lock:
            if gen != self._gen:
                return
            if self._link_tx is not None and msg.data > self._link_tx and self._base is not None \
                    and self._was_running and self._triggered:
                self._triggers.append(self._base)
            self._link_tx = int(msg.data)

    # -- the Backend interface (window thread)
    def send(self, traj: Trajectory) -> None:
        """Publish the trajectory (nav_msgs/Path); waits up to ``send_wait_s`` for the executor.

        Raises:
            TrackingError: nobody subscribes to ``trajectory``, or the executor is running.
        """
        with self.lock:
            state = str(self._status.get("state", ""))
        if state in RUNNING:
            raise TrackingError(f"the executor is {state}: wait for the run to end")
        if state == "error":
            raise TrackingError("the executor is in error state (see its log); restart the launch")
        deadline = time.monotonic() + self.send_wait_s
        while self.pub_path.get_num_connections() == 0:
            if time.monotonic() > deadline or rospy.is_shutdown():
                raise TrackingError(f"no executor subscribes to {self.pub_path.resolved_name}")
            time.sleep(0.05)
        with self.lock:
            self._sent = traj
            self._triggers = []
            self._message = ""
        self.pub_path.publish(trajectory_to_path(traj))
        rospy.loginfo("planner: sent %d poses, %.2f s, max speed %.3f m/s", len(traj), traj.duration,
                      traj.speed_max)

    def ready_to_send(self) -> bool:
        """Whether ``--send`` may press space now.

        A robot pose and the executor's status are there, no run is in progress, and the executor
        subscribes to ``trajectory``.
        """
        with self.lock:
            state = str(self._status.get("state", ""))
            base = self._base
        return (base is not None and state not in ("", "error") and state not in RUNNING
                and self.pub_path.get_num_connections() > 0)

    def poll(self) -> Any:
        """A copy of the latest state (a ``RobotState``)."""
        from trajectory_tracking.planner_ui import RobotState

        with self.lock:
            st = dict(self._status)
            tx = st.get("transmissions_used")
            if not isinstance(tx, (int, float)):
                tx = self._link_tx or 0
            state = str(st.get("state", "unknown" if not st else ""))
            if self._finished_mono is not None:
                # The final error is measured on the stopped robot: wait until the motion capture
                # has a pose taken after the stop (10 Hz: 0.3 s is ample); report "running" until then.
                if time.monotonic() - self._finished_mono < self.settle_s:
                    state = "running"
                else:
                    self._finished_mono = None
                    if self._sent is not None and self._base is not None:
                        end = self._sent.xy[-1]
                        self._summary = {"final": math.hypot(end[0] - self._base[0], end[1] - self._base[1])}
            trig, self._triggers = self._triggers, []
            rs = RobotState(
                base_xy=self._base, theta=self._theta, state=state or "unknown",
                t=_f(st.get("t")), ref_xy=self._ref if state in RUNNING else None,
                e_norm=_f(st.get("e_norm")), bound=_f(st.get("bound")), transmissions=int(tx),
                run_id=self._run_id, summary=dict(self._summary) if self._summary else None,
                message=self._message, controller=str(st.get("controller") or self.controller),
                estimator=str(st.get("estimator") or ""), estimate_sigma=_sigma(st),
                estimate_cov_xy=_f(st.get("estimate_cov_xy_m2")) or 0.0, tube=_tube(st),
            )
        rs.trigger_xy = trig
        return rs

    def stop(self) -> None:
        """Leave the robot stopped: ``executor/stop``, then zero ``cmd_vel`` ``stop_repeats`` times.

        See the module docstring.
        """
        if self._stopped:
            return
        self._stopped = True
        self.call_executor_stop()
        zero = Twist()
        for _ in range(self.stop_repeats):
            try:
                self.pub_cmd.publish(zero)
            except rospy.ROSException:
                break
            time.sleep(0.02)
        rospy.loginfo("planner: published zero cmd_vel x%d", self.stop_repeats)

    def call_executor_stop(self, timeout_s: float = STOP_SERVICE_TIMEOUT_S) -> bool:
        """Call the executor's stop service (at most ``timeout_s`` + 0.3 s in all); True when it answered.

        The call runs in a thread (a ``rospy.ServiceProxy`` call has no timeout of its own), so a
        hung executor cannot keep the planner from publishing its zeros and exiting.
        """
        name = self.stop_service
        if not name:
            return False
        answer: List[Any] = []

        def call() -> None:
            try:
                rospy.wait_for_service(name, timeout=timeout_s)
                answer.append(rospy.ServiceProxy(name, Trigger)())
            except (rospy.ROSException, rospy.ServiceException) as exc:
                answer.append(exc)

        th = threading.Thread(target=call, name="planner_stop", daemon=True)
        th.start()
        th.join(timeout_s + 0.3)
        res = answer[0] if answer else None
        if res is None or isinstance(res, Exception):
            rospy.logwarn("planner: %s unavailable (%s): zero cmd_vel only", name,
                          res or f"no answer within {timeout_s:g} s")
            return False
        rospy.loginfo("planner: %s: %s", name, res.message)
        return True

    def close(self) -> None:
        """Unsubscribe and shut the node down (a required node ends the launch)."""
        for s in self.subs:
            s.unregister()
        if not rospy.is_shutdown():
            rospy.signal_shutdown("planner window closed")


def _f(x: Any) -> Optional[float]:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return None
    return float(x) if math.isfinite(float(x)) else None


def _sigma(st: Dict[str, Any]) -> Optional[Tuple[float, float, float]]:
    """The estimator's 1-σ (x, y, θ) of a status dictionary, None unless all three are numbers."""
    keys = ("estimate_sigma_x_m", "estimate_sigma_y_m", "estimate_sigma_theta_rad")
    x, y, th = (_f(st.get(k)) for k in keys)
    return None if x is None or y is None or th is None else (x, y, th)


def _tube(st: Dict[str, Any]) -> Optional[Tuple[float, float]]:
    """The sweep's tube ``(p, U_p [m])`` of a status dictionary, None unless both are numbers."""
    p, u = _f(st.get("tube_probability")), _f(st.get("tube_m"))
    return None if p is None or u is None or not st.get("has_tube", True) else (p, u)


def _press_keys_when_ready(backend: RosBackend, wait_s: float, send: bool, cycle: bool) -> None:
    """A thread posts key presses in the window's queue, as a user would (headless tests).

    ``cycle`` (``--robot-cycle``): one ``Tab`` (the next robot) once a second robot's executor is
    in the graph, then waits for the window to have switched. ``send`` (``--send``): one space
    press (the window's send) once ``ready_to_send``.
    """
    import pygame

    def _cycle(deadline: float) -> bool:
        first = backend.robot_ns
        while not rospy.is_shutdown() and time.monotonic() < deadline:
            try:
                found = backend.robots()
            except TrackingError:
                found = ()
            if len(set(found) - {first}) >= 1:
                pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_TAB))
                rospy.loginfo("planner: --robot-cycle: robots %s: Tab pressed", " ".join(found))
                while backend.robot_ns == first and time.monotonic() < deadline and not rospy.is_shutdown():
                    time.sleep(0.05)
                return backend.robot_ns != first
            time.sleep(0.2)
        rospy.logerr("planner: --robot-cycle: no second robot within %.0f s: nothing sent", wait_s)
        return False

    def _wait() -> None:
        deadline = time.monotonic() + wait_s
        if cycle and not _cycle(deadline):
            return
        while send and not rospy.is_shutdown() and time.monotonic() < deadline:
            if backend.ready_to_send():
                pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_SPACE))
                rospy.loginfo("planner: --send: robot pose and executor there: space pressed")
                return
            time.sleep(0.1)
        if send and not rospy.is_shutdown():
            rospy.logerr("planner: --send: no robot pose or no executor within %.0f s: nothing sent", wait_s)

    threading.Thread(target=_wait, name="planner_keys", daemon=True).start()


def main(argv: Optional[List[str]] = None) -> int:
    """Run the planner node; ``--offline`` runs the ROS-free planner instead."""
    args = list(sys.argv[1:] if argv is None else argv)
    if "--offline" in args:
        from trajectory_tracking.cli.planner_offline import main as offline_main

        return offline_main(args)
    rospy.init_node("planner")
    ap = argparse.ArgumentParser(prog="planner")
    ap.add_argument("--load", default="", help="trajectory file or shipped name to load at start")
    ap.add_argument("--screenshot", default="", help="screenshot file (p key / SIGUSR1)")
    ap.add_argument("--max-frames", type=int, default=None, help="quit after this many frames (tests)")
    ap.add_argument("--send", action="store_true",
                    help="send the loaded trajectory (one space press) once the robot's pose and the "
                         "executor are there; headless with SDL_VIDEODRIVER=dummy (pc.launch headless:=true)")
    ap.add_argument("--robot-cycle", action="store_true",
                    help="press Tab (the next robot) once a second robot's executor is in the graph, "
                         "before --send's space (tests)")
    a = ap.parse_args(rospy.myargv(args))
    check_unknown_params(PARAMS.values())
    try:
        cfg, pose_topic, wait_s, repeats, ns, cmd_vel_topic, robot_ns = read_config()
        load_at_start = get_param(PARAMS["load_at_start"])
        base_names = (get_param(PARAMS["executor_ns"]), get_param(PARAMS["pose_topic"]),
                      get_param(PARAMS["cmd_vel_topic"]))
    except TrackingError as exc:
        rospy.logfatal("planner: %s", exc)
        return 2
    if a.screenshot:
        cfg.screenshot_path = os.path.abspath(a.screenshot)
    from trajectory_tracking.planner_ui import PlannerApp, install_screenshot_signal

    backend = RosBackend(cfg.controller, pose_topic, wait_s, repeats,
                         cmd_vel_topic=cmd_vel_topic, stop_service=f"{ns}/stop", robot_ns=robot_ns,
                         base_names=base_names)
    try:
        app = PlannerApp(backend, cfg)
    except Exception as exc:  # pygame.error: no display, ...
        rospy.logfatal("planner: cannot open the window (%s); is DISPLAY set? (headless: Xvfb)", exc)
        backend.close()
        return 2
    install_screenshot_signal(app)

    def _on_shutdown() -> None:  # roslaunch / Ctrl-C: let the window loop end itself
        import pygame

        app.running = False
        try:
            pygame.event.post(pygame.event.Event(pygame.QUIT))
        except Exception:  # pygame may already be gone
            pass

    rospy.on_shutdown(_on_shutdown)
    load = a.load or (cfg.load_file if load_at_start else "")
    if load:
        app.load(load)
    if a.send:
        if not load:
            rospy.logfatal("planner: --send needs a trajectory (--load, or load_file + load_at_start)")
            backend.close()
            return 2
    if a.send or a.robot_cycle:
        _press_keys_when_ready(backend, SEND_READY_WAIT_S, a.send, a.robot_cycle)
    rospy.loginfo("planner: %sarena %.2f x %.2f m, controller %s, gains %s",
                  f"robot {robot_ns}, " if robot_ns else "", cfg.arena_width_m, cfg.arena_height_m,
                  cfg.controller,
                  f"k {cfg.gains.k}, m {cfg.gains.m}" if cfg.gains.fixed else "tuned by (2.18)")
    try:
        return app.run(max_frames=a.max_frames)
    finally:
        backend.stop()


if __name__ == "__main__":
    sys.exit(main())
