#!/usr/bin/env python3
"""rostest: ``executor/stop`` gives zero velocity at once, the robot rests, ``executor/start`` runs again.

1. Waits (deadline ~wait_s) until the executor tracks (non-zero cmd_vel) for ~warmup_s.
2. Calls ``/executor/stop``: the time from the call to the first zero ``cmd_vel`` is at most
   ~max_call_to_zero_s (two ticks at 120 Hz plus a margin), no non-zero command follows, and
   the odometry says the robot is at rest (``|v|``, ``|w|`` under ~rest_v_max_mps,
   ~rest_w_max_radps over ~rest_window_s). The executor stays stopped although poses keep
   coming (``start_on: receipt``): a pause then makes no sense (refused), a second stop is fine.
3. Calls ``/executor/start``: it runs again (a non-zero command within ~resume_s).

A call hit by a host stall (the odometry witness, ``run_control_util``) is repeated (stop,
start, stop again), at most ~max_attempts times; the limit is never relaxed. Prints MEASURED lines.
"""
import sys
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import Twist
from graph_test_util import CMD_VEL, GraphRecorder, connected_service_proxy, wait_tracking
from nav_msgs.msg import Odometry
from run_control_util import check_stopped, params, wait_moving
from std_srvs.srv import Trigger

PKG = "trajectory_tracking"


class Stop(unittest.TestCase):
    def setUp(self):
        self.p = params(lambda k, d: rospy.get_param("~" + k, d))
        self.rec = GraphRecorder(status=False)
        self.cmd = self.rec.record(CMD_VEL, Twist, queue_size=4000)
        self.odom = self.rec.record("/odom", Odometry, queue_size=1000)
        self.srv = {name: connected_service_proxy(f"/executor/{name}", Trigger, self.p["wait_s"])
                    for name in ("stop", "start", "pause", "resume")}

    def start_again(self, k):
        t = time.monotonic()
        resp = self.srv["start"]()
        self.assertTrue(resp.success, f"start after the stop refused: {resp.message}")
        t_move = wait_moving(self, self.cmd, t, self.p["resume_s"], "the start after the stop")
        print(f"MEASURED start after stop {k}: first non-zero cmd_vel {1e3 * (t_move - t):.1f} ms after the"
              f" call ({resp.message})", flush=True)
        wait_tracking(self.cmd, 1.0, self.p["warmup_s"])

    def test_stop(self):
        p = self.p
        first = wait_tracking(self.cmd, p["wait_s"], p["warmup_s"])
        self.assertIsNotNone(first, f"executor not tracking (no non-zero cmd_vel) within {p['wait_s']:g} s")
        for k in range(1, int(p["max_attempts"]) + 1):
            gap, conclusive = check_stopped(self, p, self.cmd, self.odom, self.srv["stop"], f"stop {k}")
            refused = self.srv["pause"]()
            self.assertFalse(refused.success, "pause accepted while stopped")
            print(f"MEASURED pause while stopped: refused ({refused.message})", flush=True)
            self.assertTrue(self.srv["stop"]().success, "a second stop must be accepted")
            self.start_again(k)
            if conclusive:
                self.assertLessEqual(gap, p["max_call_to_zero_s"],
                                     f"zero cmd_vel {1e3 * gap:.1f} ms after the stop call (limit "
                                     f"{1e3 * p['max_call_to_zero_s']:.1f} ms)")
                return
        self.fail(f"every one of {int(p['max_attempts'])} stop calls hit a host stall: inconclusive")


if __name__ == "__main__":
    rospy.init_node("test_stop")
    rostest.rosrun(PKG, "stop", Stop, sys.argv)
