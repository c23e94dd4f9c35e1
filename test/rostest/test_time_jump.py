#!/usr/bin/env python3
"""rostest: ROS time jumping backwards (and NaN commands) do not kill the simulator nodes.

Runs under /use_sim_time; this node is the clock. It drives the robot (v = ~v_mps) for
~phase_s of simulated time from t = 1000 s, then moves the clock back to t = 500 s and drives
again, then sends NaN commands. Asserts: robot_sim's odometry, mocap_sim's frames and the
link's deliveries all continue after the jump (stamps after the new time); the robot moves
again at ~v_mps (within the noise bound) after the jump; a NaN cmd_vel stops it (odometry
twist exactly zero) and nothing published is ever NaN.

The jump reaches robot_sim by two threads, its timer and its cmd_vel callback (this node
publishes the clock, then the command); which sees it first is a race, so a node that handles
only one order fails here now and then (the deterministic check of both orders:
test/unit/test_robot_sim_node.py). Thresholds (~min_odom_hz, ~min_mocap_hz) apply to the
simulated time the clock actually ran after the jump.
"""
import math
import sys
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import PoseStamped, Twist
from graph_test_util import LINK_ZB, MOCAP_ZB, GraphRecorder
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock

PKG = "trajectory_tracking"


class TimeJump(unittest.TestCase):
    def setUp(self):
        self.rec = GraphRecorder(status=False)
        self.odom = self.rec.record("/odom", Odometry, queue_size=1000, tcp_nodelay=False)
        self.mocap = self.rec.record(MOCAP_ZB, PoseStamped, queue_size=100, tcp_nodelay=False)
        self.link = self.rec.record(LINK_ZB, PoseStamped, queue_size=100, tcp_nodelay=False)
        self.clock = rospy.Publisher("/clock", Clock, queue_size=10)
        self.cmd = rospy.Publisher("/cmd_vel", Twist, queue_size=10)
        self.t = 1000.0

    def drive(self, v, sim_s, dt=0.005):
        """Run the clock ``sim_s`` on (steps of ``dt``, about real time), commanding ``v``.

        Stops early at a wall deadline (a loaded host); returns the simulated seconds driven.
        """
        deadline = time.monotonic() + 4.0 * sim_s + 5.0
        t0 = self.t
        end = self.t + sim_s
        while self.t < end and time.monotonic() < deadline and not rospy.is_shutdown():
            self.t += dt
            self.clock.publish(Clock(clock=rospy.Time.from_sec(self.t)))
            tw = Twist()
            tw.linear.x = v
            self.cmd.publish(tw)
            time.sleep(dt)
        return self.t - t0

    def after(self, stream, t0):
        return [m for m in stream.messages() if m.header.stamp.to_sec() >= t0]

    def test_time_jump_and_nan(self):
        v = float(rospy.get_param("~v_mps", 0.1))
        noise = float(rospy.get_param("~noise_v_mps", 0.01))
        phase = float(rospy.get_param("~phase_s", 2.0))
        odom_hz = float(rospy.get_param("~min_odom_hz", 50.0))
        mocap_hz = float(rospy.get_param("~min_mocap_hz", 5.0))
        # wait for the nodes (deadline): odometry flows once the clock runs
        deadline = time.monotonic() + 20.0
        while not self.after(self.odom, 0.0) and time.monotonic() < deadline:
            self.drive(0.0, 0.05)
        self.assertTrue(self.after(self.odom, 0.0), "no odometry under sim time")
        self.drive(v, phase)
        before = self.odom.count()
        self.t = 500.0  # ROS time moves backwards by 500 s
        wall0 = time.monotonic()
        driven = self.drive(v, phase)
        wall = time.monotonic() - wall0
        odom_after = self.after(self.odom, 500.0)
        odom_after = [m for m in odom_after if m.header.stamp.to_sec() < 900.0]
        mocap_after = [m for m in self.after(self.mocap, 500.0) if m.header.stamp.to_sec() < 900.0]
        link_after = [m for m in self.after(self.link, 500.0) if m.header.stamp.to_sec() < 900.0]
        print(f"MEASURED time jump: odometry {before} before, {len(odom_after)} after; mocap frames after "
              f"{len(mocap_after)}, link deliveries after {len(link_after)}; clock driven {driven:.2f} s "
              f"after the jump in {wall:.2f} s wall", flush=True)
        # the rates over the simulated time the clock actually ran (the drive stops early at its
        # wall deadline on a loaded host)
        self.assertGreater(driven, 0.5 * phase, f"the test's clock ran {driven:.2f} s in {wall:.1f} s wall")
        self.assertGreater(len(odom_after), odom_hz * driven, "robot_sim stopped publishing after the jump")
        self.assertGreater(len(mocap_after), mocap_hz * driven, "mocap_sim stopped after the jump")
        self.assertGreater(len(link_after), mocap_hz * driven, "the link stopped after the jump")
        moving = [m.twist.twist.linear.x for m in odom_after[len(odom_after) // 2:]]
        self.assertTrue(all(abs(x - v) <= noise + 1e-9 for x in moving),
                        f"robot not driving at {v} m/s after the jump: {moving[:5]}")
        t_nan = self.t
        self.drive(math.nan, 0.5)
        stopped = [m for m in self.after(self.odom, t_nan + 0.05) if m.header.stamp.to_sec() < 900.0]
        self.assertTrue(stopped and all(m.twist.twist.linear.x == 0.0 and m.twist.twist.angular.z == 0.0
                                        for m in stopped), "a NaN cmd_vel did not stop the robot")
        values = [(m.pose.pose.position.x, m.pose.pose.position.y, m.twist.twist.linear.x)
                  for m in self.odom.messages()] + [(m.pose.position.x, m.pose.position.y, 0.0)
                                                    for m in self.mocap.messages() + self.link.messages()]
        self.assertTrue(all(math.isfinite(c) for row in values for c in row), "a NaN was published")


if __name__ == "__main__":
    rospy.init_node("test_time_jump")
    rostest.rosrun(PKG, "time_jump", TimeJump, sys.argv)
