#!/usr/bin/env python3
"""rostest: swapped zb/zc bodies are refused before any command uses them.

Waits (deadline ~wait_s) until the executor's status counts received poses, then watches
~hold_s: no pose accepted (``poses_accepted`` 0), at least ~min_refused refused for ~reason
(the status key), every cmd_vel zero and the state never ``running``. Prints MEASURED lines.
"""
import sys
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import Twist
from graph_test_util import CMD_VEL, GraphRecorder, hold, is_zero_twist, wait_until

PKG = "trajectory_tracking"


class SwappedBodies(unittest.TestCase):
    def test_swapped_bodies_are_refused(self):
        p = {k: rospy.get_param("~" + k, d) for k, d in [
            ("wait_s", 20.0), ("hold_s", 5.0), ("min_refused", 500), ("reason", "rejected_heading")]}
        graph = GraphRecorder()
        cmd = graph.record(CMD_VEL, Twist, queue_size=5000)
        states = set()
        ok = wait_until(lambda: graph.status().get("poses_received", 0) > 10, float(p["wait_s"]))
        self.assertTrue(ok, f"no poses reached the executor: {graph.status()}")
        t0 = time.monotonic()
        while time.monotonic() < t0 + float(p["hold_s"]):
            states.add(graph.status().get("state"))
            hold(0.05)
        st = graph.status()
        moving = [m for _, m in cmd.snapshot() if not is_zero_twist(m)]
        print(f"MEASURED swapped bodies: received {st.get('poses_received')}, accepted "
              f"{st.get('poses_accepted')}, {p['reason']} {st.get(p['reason'])}, zc_pair_waits "
              f"{st.get('zc_pair_waits')}, zc_pair_timeouts {st.get('zc_pair_timeouts')}, states "
              f"{sorted(s for s in states if s)}, cmd_vel {cmd.count()} of which non-zero {len(moving)}",
              flush=True)
        self.assertEqual(st.get("poses_accepted"), 0, f"swapped poses accepted: {st}")
        self.assertGreaterEqual(st.get(p["reason"], 0), int(p["min_refused"]))
        self.assertGreater(cmd.count(), 0, "no cmd_vel at all")
        self.assertEqual(moving, [], "a non-zero cmd_vel")
        self.assertNotIn("running", states)


if __name__ == "__main__":
    rospy.init_node("test_swapped_bodies")
    rostest.rosrun(PKG, "swapped_bodies", SwappedBodies, sys.argv)
