"""ROS node ``robot_sim``: a simulated TurtleBot3 Burger (unicycle (2.1), firmware clamp, noise).

Subscribes ``cmd_vel`` (geometry_msgs/Twist, tcp_nodelay); integrates the unicycle with the
OpenCR firmware's behaviour (clamp to ``v_max_mps``/``w_max_radps``, stop after
``cmd_timeout_s`` of silence, NaN/Inf command -> zero, logged once) and bounded smooth
actuation noise (3.1) (:mod:`trajectory_tracking.robot_sim_core`); with ``model: burger`` the
command goes through the calibrated Burger's dead time and wheel dynamics
(:mod:`trajectory_tracking.burger_model`, ``burger_*`` parameters, whose noise bounds then
replace ``noise_v_mps``/``noise_w_radps``); publishes the ground truth
as nav_msgs/Odometry on ``odom`` (frame ``odom_frame``, child ``base_frame``; the twist is the
velocity actually executed, noise included) and the TF ``odom_frame -> base_frame``.

A steady ``rospy.Timer`` (``reset=True``: survives ROS time jumping backwards, which also
stops the robot until the next command) integrates at ``integration_rate_hz``; every command
first integrates the previous one up to its arrival, so timing does not depend on that rate.

Parameters: private, declared in :mod:`trajectory_tracking.params` (``ROBOT_SIM``) and
documented, each with its default, unit, range and meaning, in ``config/robot_sim.yaml``.
"""

from __future__ import annotations

import sys
import threading

import numpy as np
import rospy
import tf2_ros
from geometry_msgs.msg import TransformStamped, Twist
from nav_msgs.msg import Odometry

from trajectory_tracking.burger_model import BurgerActuator, BurgerModelParams
from trajectory_tracking.nodes.common import (
    LogOnce,
    all_finite,
    get_param,
    quaternion_from_yaw,
    run_node,
    twist_to_vw,
)
from trajectory_tracking.params import declared
from trajectory_tracking.robot_sim_core import RobotSimCore, initial_pose_from_start, make_noise

PARAMS = declared("robot_sim")
"""The node's parameters (names, defaults, ranges; meanings in ``config/robot_sim.yaml``)."""


def _initial_pose() -> tuple:
    name = get_param(PARAMS["initial_pose_from_trajectory"])
    if not name:
        return (get_param(PARAMS["initial_x_m"]), get_param(PARAMS["initial_y_m"]),
                get_param(PARAMS["initial_theta_rad"]))
    from trajectory_tracking.trajectory import load  # imported late: only when needed

    traj = load(name)
    l = get_param(PARAMS["base_point_offset_m"])  # noqa: E741
    pose = initial_pose_from_start(traj.xy, l, get_param(PARAMS["initial_offset_x_m"]),
                                   get_param(PARAMS["initial_offset_y_m"]),
                                   get_param(PARAMS["initial_offset_theta_rad"]))
    rospy.loginfo("robot_sim: initial pose from trajectory %s: centroid (%.4f, %.4f) m, theta %.4f rad",
                  name, *pose)
    return pose


def _burger_params() -> BurgerModelParams:
    """The calibrated Burger model's parameters (config/burger_model.yaml)."""
    return BurgerModelParams(
        dead_time_s=get_param(PARAMS["burger_dead_time_s"]),
        wheel_tau_s=get_param(PARAMS["burger_wheel_tau_s"]),
        wheel_accel_max_radps2=get_param(PARAMS["burger_wheel_accel_max_radps2"]),
        wheel_speed_step_radps=get_param(PARAMS["burger_wheel_speed_step_radps"]),
        wheel_speed_max_radps=get_param(PARAMS["burger_wheel_speed_max_radps"]),
        wheel_radius_m=get_param(PARAMS["burger_wheel_radius_m"]),
        wheel_separation_m=get_param(PARAMS["burger_wheel_separation_m"]),
        speed_gain=get_param(PARAMS["burger_speed_gain"]),
        turn_gain=get_param(PARAMS["burger_turn_gain"]),
        wheel_ratio=get_param(PARAMS["burger_wheel_ratio"]),
        heading_offset_rad=get_param(PARAMS["burger_heading_offset_rad"]),
        noise_v_mps=get_param(PARAMS["burger_noise_v_mps"]),
        noise_w_radps=get_param(PARAMS["burger_noise_w_radps"]))


class RobotSimNode:
    """The node: parameters, subscriptions, timers (see the module docstring)."""

    def __init__(self) -> None:
        rate = get_param(PARAMS["integration_rate_hz"])
        odom_rate = get_param(PARAMS["odom_rate_hz"])
        seed = get_param(PARAMS["seed"])
        rng = np.random.default_rng(None if seed < 0 else seed)
        kind = get_param(PARAMS["noise_model"])
        f_max = get_param(PARAMS["noise_f_max_hz"])
        model = get_param(PARAMS["model"])
        burger = _burger_params()
        actuator = BurgerActuator(burger) if model == "burger" else None
        bound_v = burger.noise_v_mps if actuator else get_param(PARAMS["noise_v_mps"])
        bound_w = burger.noise_w_radps if actuator else get_param(PARAMS["noise_w_radps"])
        noise_v = make_noise(kind, bound_v, rng, f_max)
        noise_w = make_noise(kind, bound_w, rng, f_max)
        x, y, theta = _initial_pose()
        self.odom_frame = get_param(PARAMS["odom_frame"])
        self.base_frame = get_param(PARAMS["base_frame"])
        publish_tf = get_param(PARAMS["publish_tf"])
        self.core = RobotSimCore(
            x, y, theta, rospy.get_time(),
            v_max=get_param(PARAMS["v_max_mps"]),
            w_max=get_param(PARAMS["w_max_radps"]),
            cmd_timeout_s=get_param(PARAMS["cmd_timeout_s"]),
            noise_v=noise_v, noise_w=noise_w, max_step_s=1.0 / rate, actuator=actuator)
        self.lock = threading.Lock()
        self.warn_nan = LogOnce("robot_sim: non-finite cmd_vel treated as zero")
        self.warn_back = LogOnce("robot_sim: ROS time moved backwards; robot stopped, clock reset")
        self.odom_pub = rospy.Publisher("odom", Odometry, queue_size=10)
        self.tf = tf2_ros.TransformBroadcaster() if publish_tf else None
        world_frame = get_param(PARAMS["world_frame"])
        if publish_tf and world_frame:
            self.static_tf = tf2_ros.StaticTransformBroadcaster()
            ident = TransformStamped()
            ident.header.stamp = rospy.Time.now()
            ident.header.frame_id = world_frame
            ident.child_frame_id = self.odom_frame
            ident.transform.rotation.w = 1.0
            self.static_tf.sendTransform(ident)
        self.odom_period = 1.0 / odom_rate
        self.next_odom = 0.0
        self.was_timed_out = True
        rospy.Subscriber("cmd_vel", Twist, self.on_cmd, queue_size=10, tcp_nodelay=True)
        self.timer = rospy.Timer(rospy.Duration(1.0 / rate), self.on_timer, reset=True)
        rospy.loginfo("robot_sim: integrating at %.0f Hz, odom at %.0f Hz, clamp %.3g m/s %.3g rad/s, "
                      "timeout %.2f s, noise %s ±%.3g m/s ±%.3g rad/s, model %s", rate, odom_rate,
                      self.core.v_max, self.core.w_max, self.core.cmd_timeout_s, kind, bound_v, bound_w,
                      model)
        if actuator:
            rospy.loginfo("robot_sim: Burger model %s", ", ".join(
                f"{k} {v:.4g}" for k, v in burger.as_dict().items()))

    def on_cmd(self, msg: Twist) -> None:
        """A command: integrate the previous one up to now, then take it (NaN/Inf -> zero)."""
        v, w = twist_to_vw(msg)
        with self.lock:
            t = rospy.get_time()
            if t < self.core.t:
                self.warn_back()
            if not self.core.command(v, w, t):
                self.warn_nan()

    def on_timer(self, _event: rospy.timer.TimerEvent) -> None:
        """Integrate to now; publish odometry and TF at ``odom_rate_hz``."""
        with self.lock:
            now = rospy.get_time()
            if not self.core.advance(now):
                self.warn_back()
                self.next_odom = now
            elif self.next_odom > now + self.odom_period:
                # ROS time moved backwards but on_cmd saw it first (it resets the core's clock,
                # so advance() succeeds here): without this the odometry waits for the old time
                self.next_odom = now
            timed_out = self.core.timed_out(now)
            if timed_out and not self.was_timed_out:
                rospy.loginfo_throttle(5.0, "robot_sim: cmd_vel silent for %.2f s: stopped",
                                       self.core.cmd_timeout_s)
            self.was_timed_out = timed_out
            if now < self.next_odom:
                return
            self.next_odom = max(self.next_odom + self.odom_period, now - self.odom_period)
            x, y, theta = self.core.pose
            v, w = self.core.v_applied, self.core.w_applied
        if not all_finite((x, y, theta, v, w)):  # cannot happen with finite inputs; never publish NaN
            rospy.logerr_throttle(5.0, "robot_sim: non-finite state, odometry not published")
            return
        try:
            self.publish(rospy.Time.from_sec(now), x, y, theta, v, w)
        except rospy.ROSException:  # publisher closed at shutdown (a last timer tick), as in mocap_sim
            return

    def publish(self, stamp: rospy.Time, x: float, y: float, theta: float, v: float, w: float) -> None:
        """Publish ``odom`` and the TF for the pose ``(x, y, θ)`` and executed ``(v, w)``."""
        q = quaternion_from_yaw(theta)
        odom = Odometry()
        odom.header.stamp = stamp
        odom.header.frame_id = self.odom_frame
        odom.child_frame_id = self.base_frame
        odom.pose.pose.position.x = x
        odom.pose.pose.position.y = y
        odom.pose.pose.orientation = q
        odom.twist.twist.linear.x = v
        odom.twist.twist.angular.z = w
        self.odom_pub.publish(odom)
        if self.tf is not None:
            tfm = TransformStamped()
            tfm.header.stamp = stamp
            tfm.header.frame_id = self.odom_frame
            tfm.child_frame_id = self.base_frame
            tfm.transform.translation.x = x
            tfm.transform.translation.y = y
            tfm.transform.rotation = q
            self.tf.sendTransform(tfm)


def _body() -> None:
    RobotSimNode()
    rospy.spin()


def main() -> int:
    """Entry point of ``scripts/robot_sim``."""
    return run_node("robot_sim", _body, declarations=PARAMS.values())


if __name__ == "__main__":
    sys.exit(main())
