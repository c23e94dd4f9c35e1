#!/usr/bin/env python3
"""rostest: the planner's Tab (``--robot-cycle``) moves it from robot ~first_ns to ~robot_ns.

The planner starts on ~first_ns (``multi.launch planner_robot:=0``), presses Tab once the second
executor is there, then sends (``--send``). Checks, before ~time_limit_s: every topic ``/planner``
publishes or subscribes is under ``/<robot_ns>/``, its mocap body ``/vrpn_client_node/<robot_ns>/``
or ``/rosout`` (nothing of ~first_ns left); ~robot_ns runs what was sent to its end, its raw mocap
base point over ~settle_s after the end within ~final_error_max_m of the trajectory's last point;
~first_ns got no ``trajectory`` message, never reported a run, and no nonzero ``cmd_vel``.
Parameters (test node, private): ~first_ns (tb3_0), ~robot_ns (tb3_1), ~trajectory,
~final_error_max_m (0.03), ~time_limit_s (90), ~settle_s (0.5).
"""
import json
import sys
import time
import unittest

import rosgraph
import rospy
import rostest
from geometry_msgs.msg import PoseStamped, Twist
from graph_test_util import GraphRecorder, is_zero_twist
from multi_planner_util import foreign_topics, planner_topics, settle_s, settled_error
from nav_msgs.msg import Path
from std_msgs.msg import String

from trajectory_tracking.run_control import IN_PROGRESS
from trajectory_tracking.trajectory import load

PKG = "trajectory_tracking"


class MultiPlannerSwitch(unittest.TestCase):
    def test_tab_moves_the_planner_to_the_next_robot(self):
        first = str(rospy.get_param("~first_ns", "tb3_0"))
        ns = str(rospy.get_param("~robot_ns", "tb3_1"))
        end = load(str(rospy.get_param("~trajectory"))).xy[-1]
        emax = float(rospy.get_param("~final_error_max_m", 0.03))
        deadline = time.monotonic() + float(rospy.get_param("~time_limit_s", 90.0))
        own = GraphRecorder(ns=f"/{ns}")
        old = GraphRecorder(ns=f"/{first}", status=False)
        old_paths = old.record("/trajectory", Path, queue_size=10)
        old_cmds = old.record("/cmd_vel", Twist, queue_size=1000)
        old_states = old.record("/executor/status_json", String, queue_size=100)
        mocap = GraphRecorder(status=False).record(f"/vrpn_client_node/{ns}/zb/pose", PoseStamped,
                                                   queue_size=10, tcp_nodelay=False)
        master = rosgraph.Master(rospy.get_name())

        self.assertTrue(own.wait_state("running", deadline), f"{ns} never ran what was sent; {own.status()}")
        pubs, subs = planner_topics(master)
        self.assertIn(f"/{ns}/trajectory", pubs, f"the planner does not publish {ns}'s trajectory")
        self.assertIn(f"/{ns}/executor/status", subs, f"the planner does not subscribe {ns}'s status")
        self.assertEqual(foreign_topics(ns, pubs | subs), [], f"after the switch the planner still uses "
                                                               f"topics not {ns}'s")
        self.assertTrue(own.wait_state("finished", deadline), f"{ns} did not finish; {own.status()}")
        err, n = settled_error(mocap, end, settle_s())
        self.assertGreater(n, 2, f"{ns}: no motion-capture samples after the end")
        states = {json.loads(m.data).get("state") for m in old_states.messages()}
        moving = [m for m in old_cmds.messages() if not is_zero_twist(m)]
        print(f"MEASURED planner_topics={len(pubs | subs)} robot={ns} final_error_m={err:.5f} "
              f"threshold={emax} {first}_trajectories={old_paths.count()} {first}_states={sorted(states)} "
              f"{first}_cmd_vel={old_cmds.count()} nonzero={len(moving)}", flush=True)
        self.assertLess(err, emax, f"{ns}: final error {err:.4f} m >= {emax} m")
        self.assertEqual(old_paths.count(), 0, f"{first} received a trajectory after the switch")
        self.assertTrue(states, f"{first}: no executor status seen")
        self.assertFalse(states & set(IN_PROGRESS), f"{first} ran: states {sorted(states)}")
        self.assertEqual(moving, [], f"{first} got {len(moving)} nonzero commands")


if __name__ == "__main__":
    rospy.init_node("check_multi_planner_switch")
    rostest.rosrun(PKG, "multi_planner_switch", MultiPlannerSwitch, sys.argv)
