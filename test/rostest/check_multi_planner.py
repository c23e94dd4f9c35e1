#!/usr/bin/env python3
"""rostest: the planner of multi.launch planner_robot:=I drives robot I, and only it.

Waits (deadline ~time_limit_s) for the other robot's executor (~other_ns) to run its own
trajectory and for the planner to be wired; then, from the master's system state: every topic
``/planner`` publishes or subscribes is under ``/<robot_ns>/``, its mocap body
``/vrpn_client_node/<robot_ns>/``, or ``/rosout``, among them ``/<robot_ns>/trajectory``
(published) and ``/<robot_ns>/executor/status`` (subscribed). Then ``<robot_ns>``'s executor runs
what the planner sent (``--load ~trajectory --send``) to its end: its raw mocap base point, over
~settle_s after the end, within ~final_error_max_m of the trajectory's last point.
Parameters (test node, private): ~robot_ns (tb3_1), ~other_ns (tb3_0), ~trajectory,
~final_error_max_m (0.03), ~time_limit_s (90), ~settle_s (0.5).
"""
import sys
import time
import unittest

import rosgraph
import rospy
import rostest
from geometry_msgs.msg import PoseStamped
from graph_test_util import GraphRecorder
from multi_planner_util import foreign_topics, planner_topics, settle_s, settled_error

from trajectory_tracking.trajectory import load

PKG = "trajectory_tracking"


class MultiPlanner(unittest.TestCase):
    def test_the_planner_drives_its_robot_only(self):
        ns = str(rospy.get_param("~robot_ns", "tb3_1"))
        other = str(rospy.get_param("~other_ns", "tb3_0"))
        end = load(str(rospy.get_param("~trajectory"))).xy[-1]
        emax = float(rospy.get_param("~final_error_max_m", 0.03))
        deadline = time.monotonic() + float(rospy.get_param("~time_limit_s", 90.0))
        own, oth = GraphRecorder(ns=f"/{ns}"), GraphRecorder(ns=f"/{other}")
        mocap = GraphRecorder(status=False).record(f"/vrpn_client_node/{ns}/zb/pose", PoseStamped,
                                                   queue_size=10, tcp_nodelay=False)
        self.assertTrue(oth.wait_state("running", deadline), f"{other} never ran; {oth.status()}")
        master = rosgraph.Master(rospy.get_name())

        def is_wired():
            pubs, subs = planner_topics(master)
            return f"/{ns}/trajectory" in pubs and f"/{ns}/executor/status" in subs

        wired = own.wait_until(is_wired, deadline, step_s=0.2)
        self.assertTrue(wired, f"the planner is not wired to {ns}: {planner_topics(master)}")
        pubs, subs = planner_topics(master)
        self.assertEqual(foreign_topics(ns, pubs | subs), [], f"the planner uses topics not {ns}'s")
        self.assertTrue(own.wait_state("running", deadline), f"{ns} never ran what was sent; {own.status()}")
        self.assertTrue(own.wait_state("finished", deadline), f"{ns} did not finish; {own.status()}")
        err, n = settled_error(mocap, end, settle_s())
        self.assertGreater(n, 2, f"{ns}: no motion-capture samples after the end")
        print(f"MEASURED planner_topics={len(pubs | subs)} robot={ns} final_error_m={err:.5f} "
              f"threshold={emax}", flush=True)
        self.assertLess(err, emax, f"{ns}: final error {err:.4f} m >= {emax} m")


if __name__ == "__main__":
    rospy.init_node("check_multi_planner")
    rostest.rosrun(PKG, "multi_planner", MultiPlanner, sys.argv)
