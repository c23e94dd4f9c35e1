"""ROS node ``mocap_sim``: a simulated OptiTrack + ``vrpn_client_ros`` (two rigid bodies).

Reads the ground truth from ``odom`` (nav_msgs/Odometry of ``robot_sim``; a 2 s history) and
publishes geometry_msgs/PoseStamped exactly where ``vrpn_client_ros`` does,
``<topic_prefix>/<body>/pose`` (default ``/vrpn_client_node/zb/pose`` and
``/vrpn_client_node/zc/pose``), frame ``frame_id`` (``world``), at ``rate_hz``:

- ``zb``: the base point (2.2), ``ℓ = base_point_offset_m`` ahead of the centroid, with the
  robot's orientation;
- ``zc``: the centroid, with the robot's orientation.

Frames come from a steady clock, like a motion-capture system's cameras: frame ``k`` is
taken at ``T_k = T_0 + k / rate_hz`` (ROS time) and stamped ``T_k`` (the exposure time). Its
pose is the ground truth at ``T_k``: the latest odometry sample not after ``T_k``, carried
forward to ``T_k`` with that sample's executed twist by the exact unicycle solution (2.1)
(robot_sim publishes odometry at 100 Hz, so this spans at most ~10 ms; it is what robot_sim
itself integrates under a constant command). A frame that could not be sent on time (a
scheduling stall) is sent late with its own stamp, up to ``catchup_s``; older missed frames
are skipped. No frame is sent from ground truth older than ``max_odom_age_s`` (robot_sim
gone), while paused, or before the first odometry.

Both bodies get independent position noise (``position_noise_model``: ``gaussian`` with
standard deviation ``position_noise_m`` per axis, or ``bounded``: uniform in
``±position_noise_m`` per axis) and optional Gaussian yaw noise ``orientation_noise_rad``.
The service ``~pause`` (std_srvs/SetBool: true pauses, false resumes) stops the publication,
e.g. to test the executor's watchdog. Nothing non-finite is ever published.

TF, as ``vrpn_client_ros`` with ``broadcast_tf: true``: with each frame, ``frame_id -> base_body``
(``broadcast_tf_base_body``) and ``frame_id -> centroid_body`` (``broadcast_tf_centroid_body``) on
``/tf``, with the pose's stamp and values (noise included).

Several robots (``robot_namespaces``, e.g. ``"tb3_0 tb3_1"``; launch/multi.launch): one frame
clock for all; robot ``ns``'s ground truth from ``odom_topic`` resolved in ``ns``
(``/tb3_0/odom``), its bodies ``<ns>/<base_body>`` and ``<ns>/<centroid_body>`` (topics
``<topic_prefix>/tb3_0/zb/pose``, TF children ``tb3_0/zb``; :mod:`trajectory_tracking.multi_robot`).
Empty (the default): one robot, every name as above.

Parameters: private, declared in :mod:`trajectory_tracking.params` (``MOCAP_SIM``) and
documented, each with its default, unit, range and meaning, in ``config/mocap_sim.yaml``.
"""

from __future__ import annotations

import math
import sys
import threading
from collections import deque
from typing import Deque, List, Optional, Tuple

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import PoseStamped, TransformStamped
from nav_msgs.msg import Odometry
from std_srvs.srv import SetBool, SetBoolRequest, SetBoolResponse

from trajectory_tracking.multi_robot import body_name, parse_namespaces, topic_in
from trajectory_tracking.nodes.common import (
    all_finite,
    get_param,
    make_pose_stamped,
    pose_to_xy_yaw,
    quaternion_from_yaw,
    run_node,
)
from trajectory_tracking.params import declared
from trajectory_tracking.robot_sim_core import unicycle_exact

PARAMS = declared("mocap_sim")
"""The node's parameters (names, defaults, ranges; meanings in ``config/mocap_sim.yaml``)."""


class _Robot:
    """One robot's bodies: its ground-truth history, pose publishers and TF child names."""

    def __init__(self, ns: str, prefix: str, zb: str, zc: str, odom_topic: str, tf_b: bool,
                 tf_c: bool) -> None:
        self.ns = ns
        self.zb, self.zc = body_name(ns, zb), body_name(ns, zc)
        self.odom_topic = topic_in(ns, odom_topic)
        self.pub_b = rospy.Publisher(f"{prefix}/{self.zb}/pose", PoseStamped, queue_size=10, tcp_nodelay=True)
        self.pub_c = rospy.Publisher(f"{prefix}/{self.zc}/pose", PoseStamped, queue_size=10, tcp_nodelay=True)
        # TF children, as vrpn_client_ros' broadcast_tf: the body names ("" for one not broadcast)
        self.tf_b = self.zb if tf_b else ""
        self.tf_c = self.zc if tf_c else ""
        # odometry samples (stamp [s], x, y, yaw, v, w), oldest first, ~2 s at 100 Hz
        self.history: Deque[Tuple[float, float, float, float, float, float]] = deque(maxlen=256)


class MocapSimNode:
    """The node (see the module docstring)."""

    def __init__(self) -> None:
        rate = get_param(PARAMS["rate_hz"])
        self.l = get_param(PARAMS["base_point_offset_m"])
        self.noise = get_param(PARAMS["position_noise_m"])
        self.noise_model = get_param(PARAMS["position_noise_model"])
        self.yaw_noise = get_param(PARAMS["orientation_noise_rad"])
        seed = get_param(PARAMS["seed"])
        self.rng = np.random.default_rng(None if seed < 0 else seed)
        prefix = get_param(PARAMS["topic_prefix"]).rstrip("/")
        zb = get_param(PARAMS["base_body"])
        zc = get_param(PARAMS["centroid_body"])
        self.frame_id = get_param(PARAMS["frame_id"])
        odom_topic = get_param(PARAMS["odom_topic"])
        self.max_age = get_param(PARAMS["max_odom_age_s"])
        self.catchup_s = get_param(PARAMS["catchup_s"])
        self.period = 1.0 / rate
        namespaces = parse_namespaces(get_param(PARAMS["robot_namespaces"])) or ("",)
        tf_b = get_param(PARAMS["broadcast_tf_base_body"])
        tf_c = get_param(PARAMS["broadcast_tf_centroid_body"])
        self.robots: List[_Robot] = [_Robot(ns, prefix, zb, zc, odom_topic, tf_b, tf_c) for ns in namespaces]
        self.tf = tf2_ros.TransformBroadcaster() if tf_b or tf_c else None
        self.lock = threading.Lock()
        self.paused = False
        self.published = 0
        for robot in self.robots:
            rospy.Subscriber(robot.odom_topic, Odometry, self.on_odom, callback_args=robot, queue_size=10,
                             tcp_nodelay=True)
        rospy.Service("~pause", SetBool, self.on_pause)
        self.thread = threading.Thread(target=self.clock_loop, name="mocap_clock", daemon=True)
        self.thread.start()
        for robot in self.robots:
            rospy.loginfo("mocap_sim: %s/{%s,%s}/pose from %s at %.1f Hz, l = %.4f m, %s position noise "
                          "%.3g m", prefix, robot.zb, robot.zc, robot.odom_topic, rate, self.l,
                          self.noise_model, self.noise)

    def on_odom(self, msg: Odometry, robot: _Robot) -> None:
        """Keep the finite ground-truth samples (a short history, in stamp order)."""
        x, y, yaw = pose_to_xy_yaw(msg.pose.pose)
        v, w = float(msg.twist.twist.linear.x), float(msg.twist.twist.angular.z)
        t = msg.header.stamp.to_sec()
        if not all_finite((x, y, yaw, v, w, t)):
            return
        with self.lock:
            if robot.history and t < robot.history[-1][0]:
                robot.history.clear()  # ROS time moved backwards: start afresh
            robot.history.append((t, x, y, yaw, v, w))

    def ground_truth_at(self, robot: _Robot, t: float) -> Optional[Tuple[float, float, float]]:
        """``robot``'s centroid pose at ROS time ``t`` [s]: its last sample before ``t``, carried forward."""
        with self.lock:
            sample = next((h for h in reversed(robot.history) if h[0] <= t), None)
        if sample is None or t - sample[0] > self.max_age:
            return None
        ts, x, y, yaw, v, w = sample
        return unicycle_exact(x, y, yaw, v, w, t - ts)  # (2.1), exact for constant (v, w)

    def clock_loop(self) -> None:
        """The frame clock: frame k at T_0 + k / rate_hz (ROS time), late frames up to catchup_s."""
        next_t = rospy.get_time() + self.period
        while not rospy.is_shutdown():
            now = rospy.get_time()
            if now < next_t - 2.0 * self.period - 1.0:  # ROS time moved backwards
                next_t = now + self.period
                continue
            if now < next_t:
                try:
                    rospy.sleep(next_t - now)
                except rospy.ROSTimeMovedBackwardsException:
                    next_t = rospy.get_time() + self.period
                except rospy.ROSInterruptException:
                    return
                continue
            if now - next_t > self.catchup_s:  # long stall: skip the missed frames
                next_t += self.period * math.floor((now - next_t) / self.period)
            try:
                self.publish_frame(next_t)
            except rospy.ROSException:  # publisher closed at shutdown
                return
            next_t += self.period

    def on_pause(self, req: SetBoolRequest) -> SetBoolResponse:
        """``~pause``: true pauses the publication, false resumes it."""
        with self.lock:
            self.paused = bool(req.data)
        rospy.loginfo("mocap_sim: %s", "paused" if req.data else "resumed")
        return SetBoolResponse(success=True, message="paused" if req.data else "publishing")

    def _noise(self) -> np.ndarray:
        if self.noise == 0.0:
            return np.zeros(2)
        if self.noise_model == "gaussian":
            return self.rng.normal(0.0, self.noise, size=2)
        return self.rng.uniform(-self.noise, self.noise, size=2)

    def publish_frame(self, t: float) -> None:
        """Publish the frame taken at ROS time ``t`` [s] for every robot's two bodies (stamp ``t``)."""
        with self.lock:
            if self.paused:
                return
        sent = [self.publish_robot(robot, t) for robot in self.robots]
        if any(sent):
            self.published += 1

    def publish_robot(self, robot: _Robot, t: float) -> bool:
        """Publish ``robot``'s two bodies at ROS time ``t`` [s]; whether they were sent."""
        pose = self.ground_truth_at(robot, t)
        if pose is None:
            rospy.logwarn_throttle(5.0, "mocap_sim: no ground truth on %s younger than %.2f s; not "
                                   "publishing", robot.odom_topic, self.max_age)
            return False
        x, y, yaw = pose
        yaw_b = yaw + (self.rng.normal(0.0, self.yaw_noise) if self.yaw_noise > 0 else 0.0)
        yaw_c = yaw + (self.rng.normal(0.0, self.yaw_noise) if self.yaw_noise > 0 else 0.0)
        bx, by = np.array([x + self.l * math.cos(yaw), y + self.l * math.sin(yaw)]) + self._noise()  # (2.2)
        cx, cy = np.array([x, y]) + self._noise()
        if not all_finite((bx, by, cx, cy, yaw_b, yaw_c)):
            return False
        stamp = rospy.Time.from_sec(t)
        robot.pub_b.publish(make_pose_stamped(bx, by, yaw_b, stamp, self.frame_id))
        robot.pub_c.publish(make_pose_stamped(cx, cy, yaw_c, stamp, self.frame_id))
        if self.tf is not None:
            self.tf.sendTransform([self._transform(child, px, py, yw, stamp) for child, px, py, yw
                                   in ((robot.tf_b, bx, by, yaw_b), (robot.tf_c, cx, cy, yaw_c)) if child])
        return True

    def _transform(self, child: str, x: float, y: float, yaw: float, stamp: rospy.Time) -> TransformStamped:
        """The TF ``frame_id -> child`` of a body's pose (what its PoseStamped says)."""
        tfm = TransformStamped()
        tfm.header.stamp = stamp
        tfm.header.frame_id = self.frame_id
        tfm.child_frame_id = child
        tfm.transform.translation.x = float(x)
        tfm.transform.translation.y = float(y)
        tfm.transform.rotation = quaternion_from_yaw(yaw)
        return tfm

def _body() -> None:
    MocapSimNode()
    rospy.spin()


def main() -> int:
    """Entry point of ``scripts/mocap_sim``."""
    return run_node("mocap_sim", _body, declarations=PARAMS.values())


if __name__ == "__main__":
    sys.exit(main())
