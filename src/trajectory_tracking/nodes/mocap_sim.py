"""ROS node ``mocap_sim``: a simulated OptiTrack + ``vrpn_client_ros`` (two rigid bodies).

Reads the ground truth from ``odom`` (nav_msgs/Odometry of ``robot_sim``; latest only) and
publishes geometry_msgs/PoseStamped exactly where ``vrpn_client_ros`` does,
``<topic_prefix>/<body>/pose`` (default ``/vrpn_client_node/zb/pose`` and
``/vrpn_client_node/zc/pose``), frame ``frame_id`` (``world``), at ``rate_hz``:

- ``zb``: the base point (2.2), ``ℓ = base_point_offset_m`` ahead of the centroid, with the
  robot's orientation;
- ``zc``: the centroid, with the robot's orientation.

Both get independent position noise (``position_noise_model``: ``gaussian`` with standard
deviation ``position_noise_m`` per axis, or ``bounded``: uniform in ``±position_noise_m`` per
axis) and optional Gaussian yaw noise ``orientation_noise_rad``. The header stamp is the time
of the ground-truth sample (the odometry stamp), as a motion-capture frame is stamped with its
exposure time. The service ``~pause`` (std_srvs/SetBool: true pauses, false resumes) stops the
publication, e.g. to test the executor's watchdog. Nothing non-finite is ever published.

Parameters (private; defaults in brackets; all in ``config/mocap_sim.yaml``):
    ~rate_hz (float, 10): publication rate [Hz], > 0.
    ~base_point_offset_m (float, 0.0476): ℓ [m], > 0.
    ~position_noise_m (float, 0.0005): position noise magnitude [m], >= 0.
    ~position_noise_model (str, gaussian): ``gaussian`` or ``bounded``.
    ~orientation_noise_rad (float, 0.0): standard deviation of the yaw noise [rad], >= 0.
    ~seed (int, 1): seed of the noise; -1 draws one from the OS.
    ~topic_prefix (str, /vrpn_client_node): prefix of the pose topics.
    ~base_body (str, zb), ~centroid_body (str, zc): rigid-body names.
    ~frame_id (str, world): frame of the poses.
    ~odom_topic (str, odom): ground-truth topic.
    ~max_odom_age_s (float, 0.5): skip publishing when the latest odometry is older [s].
"""

from __future__ import annotations

import math
import sys
import threading
from typing import Optional, Tuple

import numpy as np
import rospy
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from std_srvs.srv import SetBool, SetBoolRequest, SetBoolResponse

from trajectory_tracking.nodes.common import (
    all_finite,
    get_param,
    make_pose_stamped,
    pose_to_xy_yaw,
    run_node,
)


class MocapSimNode:
    """The node (see the module docstring)."""

    def __init__(self) -> None:
        rate = get_param("~rate_hz", 10.0, minimum=0.0, exclusive_minimum=True)
        self.l = get_param("~base_point_offset_m", 0.0476, minimum=0.0, exclusive_minimum=True)
        self.noise = get_param("~position_noise_m", 0.0005, minimum=0.0)
        self.noise_model = get_param("~position_noise_model", "gaussian", str,
                                     choices=("gaussian", "bounded"))
        self.yaw_noise = get_param("~orientation_noise_rad", 0.0, minimum=0.0)
        seed = get_param("~seed", 1, int, minimum=-1)
        self.rng = np.random.default_rng(None if seed < 0 else seed)
        prefix = get_param("~topic_prefix", "/vrpn_client_node", str).rstrip("/")
        zb = get_param("~base_body", "zb", str, allow_empty=False)
        zc = get_param("~centroid_body", "zc", str, allow_empty=False)
        self.frame_id = get_param("~frame_id", "world", str, allow_empty=False)
        odom_topic = get_param("~odom_topic", "odom", str, allow_empty=False)
        self.max_age = get_param("~max_odom_age_s", 0.5, minimum=0.0, exclusive_minimum=True)
        self.pub_b = rospy.Publisher(f"{prefix}/{zb}/pose", PoseStamped, queue_size=10, tcp_nodelay=True)
        self.pub_c = rospy.Publisher(f"{prefix}/{zc}/pose", PoseStamped, queue_size=10, tcp_nodelay=True)
        self.lock = threading.Lock()
        self.latest: Optional[Tuple[rospy.Time, float, float, float]] = None
        self.paused = False
        self.published = 0
        rospy.Subscriber(odom_topic, Odometry, self.on_odom, queue_size=1, tcp_nodelay=True)
        rospy.Service("~pause", SetBool, self.on_pause)
        self.timer = rospy.Timer(rospy.Duration(1.0 / rate), self.on_timer, reset=True)
        rospy.loginfo("mocap_sim: %s/{%s,%s}/pose at %.1f Hz, l = %.4f m, %s position noise %.3g m",
                      prefix, zb, zc, rate, self.l, self.noise_model, self.noise)

    def on_odom(self, msg: Odometry) -> None:
        """Keep the latest finite ground truth."""
        x, y, yaw = pose_to_xy_yaw(msg.pose.pose)
        if all_finite((x, y, yaw)):
            with self.lock:
                self.latest = (msg.header.stamp, x, y, yaw)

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

    def on_timer(self, _event: rospy.timer.TimerEvent) -> None:
        """Publish one frame of both bodies from the latest ground truth."""
        with self.lock:
            if self.paused or self.latest is None:
                return
            stamp, x, y, yaw = self.latest
        age = rospy.get_time() - stamp.to_sec()
        if age > self.max_age:
            rospy.logwarn_throttle(5.0, "mocap_sim: ground truth is %.2f s old; not publishing", age)
            return
        yaw_b = yaw + (self.rng.normal(0.0, self.yaw_noise) if self.yaw_noise > 0 else 0.0)
        yaw_c = yaw + (self.rng.normal(0.0, self.yaw_noise) if self.yaw_noise > 0 else 0.0)
        bx, by = np.array([x + self.l * math.cos(yaw), y + self.l * math.sin(yaw)]) + self._noise()  # (2.2)
        cx, cy = np.array([x, y]) + self._noise()
        if not all_finite((bx, by, cx, cy, yaw_b, yaw_c)):
            return
        self.pub_b.publish(make_pose_stamped(bx, by, yaw_b, stamp, self.frame_id))
        self.pub_c.publish(make_pose_stamped(cx, cy, yaw_c, stamp, self.frame_id))
        self.published += 1


def _body() -> None:
    MocapSimNode()
    rospy.spin()


def main() -> int:
    """Entry point of ``scripts/mocap_sim``."""
    return run_node("mocap_sim", _body)


if __name__ == "__main__":
    sys.exit(main())
