#!/usr/bin/env python3
"""rostest: the planner of multi.launch planner_robot:=I uses robot I's topics only.

Waits (deadline ~time_limit_s) for the other robot's executor (~other_ns) to run its trajectory
and for the planner to be wired; then, from the master's system state: every topic ``/planner``
publishes or subscribes is under ``/<robot_ns>/``, its mocap body ``/vrpn_client_node/<robot_ns>/``,
or ``/rosout``, among them ``/<robot_ns>/trajectory`` (published) and
``/<robot_ns>/executor/status`` (subscribed); and ``<robot_ns>``'s executor, which takes the
drawn trajectory, is still ``waiting`` ~waiting_s later (nothing was drawn).
Parameters (test node, private): ~robot_ns (tb3_1), ~other_ns (tb3_0), ~time_limit_s (60),
~waiting_s (2).
"""
import sys
import time
import unittest

import rosgraph
import rospy
import rostest
from graph_test_util import GraphRecorder, hold

PKG = "trajectory_tracking"


class MultiPlanner(unittest.TestCase):
    def test_the_planner_drives_its_robot_only(self):
        ns = str(rospy.get_param("~robot_ns", "tb3_1"))
        other = str(rospy.get_param("~other_ns", "tb3_0"))
        deadline = time.monotonic() + float(rospy.get_param("~time_limit_s", 60.0))
        own, oth = GraphRecorder(ns=f"/{ns}"), GraphRecorder(ns=f"/{other}")
        self.assertTrue(oth.wait_state("running", deadline), f"{other} never ran; {oth.status()}")
        self.assertTrue(own.wait_until(lambda: bool(own.status()), deadline), f"no status of {ns}")
        master = rosgraph.Master(rospy.get_name())

        def planner_topics():
            pubs, subs, _ = master.getSystemState()
            return ({t for t, nodes in pubs if "/planner" in nodes},
                    {t for t, nodes in subs if "/planner" in nodes})

        wired = own.wait_until(lambda: f"/{ns}/trajectory" in planner_topics()[0]
                               and f"/{ns}/executor/status" in planner_topics()[1], deadline, step_s=0.2)
        self.assertTrue(wired, f"the planner is not wired to {ns}: {planner_topics()}")
        pubs, subs = planner_topics()
        for t in pubs | subs:
            self.assertTrue(t.startswith((f"/{ns}/", f"/vrpn_client_node/{ns}/")) or t == "/rosout",
                            f"the planner uses {t}, not {ns}'s")
        print(f"MEASURED planner_topics={len(pubs | subs)} robot={ns}", flush=True)
        hold(float(rospy.get_param("~waiting_s", 2.0)))
        self.assertEqual(own.status().get("state"), "waiting", own.status())
        self.assertEqual(oth.status().get("state"), "running", oth.status())


if __name__ == "__main__":
    rospy.init_node("check_multi_planner")
    rostest.rosrun(PKG, "multi_planner", MultiPlanner, sys.argv)
