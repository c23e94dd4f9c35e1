#!/usr/bin/env python3
"""rostest (g): bad input is rejected with the robot stopped or unaffected.

1. NaN poses (position and orientation) and out-of-order stamps published on
   ``/link/zb/pose`` while the executor tracks: rejected and counted in the status, no NaN and
   no out-of-limit command, the executor keeps running with a small error.
2. An executor given a malformed trajectory file (namespace ``~bad_ns``, ``exit_on_error:
   false``): state ``error`` naming ``file:line``, zero velocity on its ``cmd_vel``.
3. An executor given an out-of-range parameter (``~bad_param_ns``, ``k: -1``): state ``error``
   naming the parameter, zero velocity.
Parameters: ~time_limit_s (30), ~error_max_m (0.03), ~bad_ns (/bad_trajectory),
~bad_param_ns (/bad_parameter).
"""
import math
import sys
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import PoseStamped, Twist
from graph_test_util import CMD_VEL, LINK_ZB, GraphRecorder, hold

PKG = "trajectory_tracking"


class BadInput(unittest.TestCase):
    def setUp(self):
        self.bad_ns = rospy.get_param("~bad_ns", "/bad_trajectory").rstrip("/")
        self.bad_param_ns = rospy.get_param("~bad_param_ns", "/bad_parameter").rstrip("/")
        self.rec = {ns: GraphRecorder(ns) for ns in ("", self.bad_ns, self.bad_param_ns)}
        self.cmds = {ns: rec.record(CMD_VEL, Twist, queue_size=500, tcp_nodelay=False)
                     for ns, rec in self.rec.items()}
        self.pub = rospy.Publisher(LINK_ZB, PoseStamped, queue_size=10)

    def _cmds(self, ns):
        """``(receipt time, v, w)`` of every command received on ``ns``."""
        return [(t, m.linear.x, m.angular.z) for t, m in self.cmds[ns].snapshot()]

    def _pose(self, stamp, x, y, qz=0.0, qw=1.0):
        msg = PoseStamped()
        msg.header.stamp = stamp
        msg.header.frame_id = "world"
        msg.pose.position.x, msg.pose.position.y = x, y
        msg.pose.orientation.z, msg.pose.orientation.w = qz, qw
        return msg

    def test_1_nan_and_out_of_order_poses(self):
        limit = float(rospy.get_param("~time_limit_s", 30.0))
        emax = float(rospy.get_param("~error_max_m", 0.03))
        deadline = time.monotonic() + limit
        rec = self.rec[""]
        self.assertTrue(rec.wait_state("running", deadline), f"the executor never ran: {rec.status()}")
        self.assertTrue(rec.wait_until(lambda: self.pub.get_num_connections() > 0, deadline))
        hold(2.0)  # converge first
        before = rec.status()
        nan = float("nan")
        sent_nan, sent_ooo = 0, 0
        for i in range(4):
            now = rospy.Time.now()
            if i % 2 == 0:
                self.pub.publish(self._pose(now, nan, 0.1))
            else:
                self.pub.publish(self._pose(now, 0.5, 0.0, qz=nan, qw=nan))
            sent_nan += 1
            time.sleep(0.06)
            self.pub.publish(self._pose(now - rospy.Duration(3.0), 5.0, -5.0))  # old stamp, far away
            sent_ooo += 1
            time.sleep(0.06)
        t_sent = time.monotonic()
        hold(1.5, since=t_sent)
        after = rec.status()
        cmds = self._cmds("")
        d_nan = after["rejected_nonfinite"] - before["rejected_nonfinite"]
        d_ooo = after["rejected_out_of_order"] - before["rejected_out_of_order"]
        print(f"MEASURED sent nan={sent_nan} ooo={sent_ooo}; rejected nan+={d_nan} ooo+={d_ooo};"
              f" state={after['state']} e_norm={after['e_norm']}", flush=True)
        # queue_size 1 on the executor's subscription may drop one of two close messages
        self.assertGreaterEqual(d_nan, sent_nan - 1)
        self.assertGreaterEqual(d_ooo, sent_ooo - 1)
        self.assertGreater(after["rejected_poses"], before["rejected_poses"])
        self.assertEqual(after["state"], "running")
        self.assertIsNotNone(after["e_norm"])
        self.assertLess(after["e_norm"], emax, "the bad poses disturbed the tracking")
        self.assertTrue(all(math.isfinite(v) and math.isfinite(w) and abs(v) <= 0.22 and abs(w) <= 2.84
                            for _, v, w in cmds), "bad command published")
        self.assertTrue(any(t > t_sent for t, _, _ in cmds))

    def _check_error_executor(self, ns, needle):
        deadline = time.monotonic() + 15.0
        rec = self.rec[ns]
        ok = rec.wait_until(lambda: rec.status().get("state") == "error" and self.cmds[ns].count() >= 20,
                            deadline)
        st = rec.status()
        cmds = self._cmds(ns)
        print(f"MEASURED {ns}: state={st.get('state')} reason={st.get('reason')!r} zero_cmds={len(cmds)}",
              flush=True)
        self.assertTrue(ok, f"{ns}: no error status with zero commands: {st}, {len(cmds)} commands")
        self.assertIn(needle, st["reason"])
        self.assertTrue(all(v == 0.0 and w == 0.0 for _, v, w in cmds), f"{ns}: moved")

    def test_2_malformed_trajectory(self):
        self._check_error_executor(self.bad_ns, "malformed_trajectory.csv:6:")

    def test_3_bad_parameter(self):
        self._check_error_executor(self.bad_param_ns, "k: must be > 0")


if __name__ == "__main__":
    rospy.init_node("check_bad_input")
    rostest.rosrun(PKG, "bad_input", BadInput, sys.argv)
