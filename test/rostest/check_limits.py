#!/usr/bin/env python3
"""rostest (e): with aggressive gains and a large start error, cmd_vel never leaves the limits.

Records every ``/cmd_vel`` message from the start until the executor's status says
``finished`` (deadline ~time_limit_s) and checks ``|v| <= ~v_max_mps``, ``|w| <= ~w_max_radps``,
all finite; also that the clamp acted (status ``saturated_commands`` > 0: the gains asked for
more) while ``velocity_limit_violations`` stays 0.
Parameters: ~v_max_mps (0.22), ~w_max_radps (2.84), ~time_limit_s (40), ~min_messages (500).
"""
import math
import sys
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import Twist
from graph_test_util import CMD_VEL, GraphRecorder

PKG = "trajectory_tracking"


class Limits(unittest.TestCase):
    def setUp(self):
        self.rec = GraphRecorder()
        self.cmds = self.rec.record(CMD_VEL, Twist, queue_size=500, tcp_nodelay=True)

    def test_limits(self):
        v_max = float(rospy.get_param("~v_max_mps", 0.22))
        w_max = float(rospy.get_param("~w_max_radps", 2.84))
        limit = float(rospy.get_param("~time_limit_s", 40.0))
        n_min = int(rospy.get_param("~min_messages", 500))
        deadline = time.monotonic() + limit
        ok = self.rec.wait_state("finished", deadline)
        cmds = [(m.linear.x, m.angular.z) for m in self.cmds.messages()]
        status = self.rec.status()
        self.assertTrue(ok, f"the executor did not finish within {limit:g} s; last status {status}")
        self.assertGreaterEqual(len(cmds), n_min)
        bad = [(v, w) for v, w in cmds if not (math.isfinite(v) and math.isfinite(w))]
        self.assertEqual(bad, [], "NaN/Inf in cmd_vel")
        vmax = max(abs(v) for v, _ in cmds)
        wmax = max(abs(w) for _, w in cmds)
        print(f"MEASURED messages={len(cmds)} max|v|={vmax:.4f} (limit {v_max}) max|w|={wmax:.4f}"
              f" (limit {w_max}) saturated_commands={status.get('saturated_commands')}"
              f" k={status.get('k')} m={status.get('m')}", flush=True)
        self.assertLessEqual(vmax, v_max)
        self.assertLessEqual(wmax, w_max)
        self.assertEqual(status.get("velocity_limit_violations"), 0)
        self.assertGreater(status.get("saturated_commands", 0), 0,
                           "the gains never saturated: not aggressive")
        self.assertEqual((status.get("k"), status.get("m")), (50.0, 5.0))


if __name__ == "__main__":
    rospy.init_node("check_limits")
    rostest.rosrun(PKG, "limits", Limits, sys.argv)
