#!/usr/bin/env python3
"""rostest (a): closed loop on the TurtleBot3 circle converges (final error under ~final_error_max_m).

Waits (deadline ~time_limit_s) for the executor's status to say ``finished``, then averages the
raw motion-capture base point (``/vrpn_client_node/zb/pose``, ground truth plus the mocap's
noise, no link delay) over ~settle_s and compares it with the trajectory's last point.
Parameters (test node, private): ~trajectory (circle_tb3), ~final_error_max_m (0.02),
~time_limit_s (90), ~settle_s (0.5).
"""
import math
import sys
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import PoseStamped, Twist
from graph_test_util import CMD_VEL, MOCAP_ZB, GraphRecorder, hold

from trajectory_tracking.trajectory import load

PKG = "trajectory_tracking"


class Convergence(unittest.TestCase):
    def setUp(self):
        self.rec = GraphRecorder()
        self.mocap = self.rec.record(MOCAP_ZB, PoseStamped, queue_size=10, tcp_nodelay=False)
        self.cmds = self.rec.record(CMD_VEL, Twist, queue_size=200, tcp_nodelay=False)

    def test_converges(self):
        traj = load(rospy.get_param("~trajectory", "circle_tb3"))
        emax = float(rospy.get_param("~final_error_max_m", 0.02))
        limit = float(rospy.get_param("~time_limit_s", 90.0))
        settle = float(rospy.get_param("~settle_s", 0.5))
        deadline = time.monotonic() + limit
        rec = self.rec
        ok = rec.wait_state("running", deadline)
        self.assertTrue(ok, f"the executor never started; last status {rec.status()}")
        ok = rec.wait_state("finished", deadline)
        self.assertTrue(ok, f"the executor did not finish within {limit:g} s; last status {rec.status()}")
        t_fin = time.monotonic()
        hold(settle, since=t_fin)
        pts = [(m.pose.position.x, m.pose.position.y) for t, m in self.mocap.snapshot() if t > t_fin]
        status = rec.status()
        cmds = [(m.linear.x, m.angular.z) for m in self.cmds.messages()]
        self.assertGreater(len(pts), 2, "no motion-capture samples after the end")
        mx = sum(p[0] for p in pts) / len(pts)
        my = sum(p[1] for p in pts) / len(pts)
        err = math.hypot(mx - traj.xy[-1][0], my - traj.xy[-1][1])
        rospy.loginfo("check_convergence: final error %.4f m (threshold %.4f m, margin %.1f x), status %s",
                      err, emax, emax / max(err, 1e-9), status)
        print(f"MEASURED final_error_m={err:.5f} threshold={emax}", flush=True)
        self.assertLess(err, emax, f"final error {err:.4f} m >= {emax} m")
        self.assertEqual(status.get("velocity_limit_violations"), 0)
        self.assertTrue(all(math.isfinite(v) and math.isfinite(w) and abs(v) <= 0.22 and abs(w) <= 2.84
                            for v, w in cmds))
        self.assertTrue(cmds and cmds[-1] == (0.0, 0.0), "last cmd_vel is not zero")


if __name__ == "__main__":
    rospy.init_node("check_convergence")
    rostest.rosrun(PKG, "convergence", Convergence, sys.argv)
