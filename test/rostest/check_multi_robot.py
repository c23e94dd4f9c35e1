#!/usr/bin/env python3
"""rostest: several robots in one graph (multi.launch), each converging, none using another's topics.

For each robot namespace of ~robots: waits (deadline ~time_limit_s) for its executor's status
(``/<ns>/executor/status_json``) to say ``running`` and then ``finished``; averages its raw mocap
base point (``/vrpn_client_node/<ns>/zb/pose``) over ~settle_s after its end and compares it with
the last point of its trajectory (~trajectories, the same order): under ~final_error_max_m, no
velocity-limit violation, every command within the Burger's limits and the last one zero.

Isolation (the master's system state, once every executor publishes its status): every topic that a node of
``/<ns>/`` publishes or subscribes is under ``/<ns>/``, or one of its own mocap bodies
(``/vrpn_client_node/<ns>/...``), or shared (~shared_topics: TF, clock, rosout, diagnostics);
and the one mocap_sim publishes every robot's bodies.
Parameters (test node, private): ~robots ("tb3_0 tb3_1 tb3_2"), ~trajectories, ~final_error_max_m
(0.03), ~time_limit_s (100), ~settle_s (0.5), ~shared_topics.
"""
import math
import sys
import time
import unittest

import rosgraph
import rospy
import rostest
from geometry_msgs.msg import PoseStamped, Twist
from graph_test_util import CMD_VEL, GraphRecorder, hold

from trajectory_tracking.trajectory import load

PKG = "trajectory_tracking"
MOCAP_PREFIX = "/vrpn_client_node"


def _own(topic, ns, shared):
    return topic.startswith(f"/{ns}/") or topic.startswith(f"{MOCAP_PREFIX}/{ns}/") or topic in shared


class MultiRobot(unittest.TestCase):
    def setUp(self):
        self.names = str(rospy.get_param("~robots", "tb3_0 tb3_1 tb3_2")).split()
        self.trajs = str(rospy.get_param("~trajectories")).split()
        self.assertEqual(len(self.names), len(self.trajs), "one trajectory per robot")
        self.shared = set(str(rospy.get_param("~shared_topics", "/tf /tf_static /clock /rosout")).split())
        self.recs = {ns: GraphRecorder(ns=f"/{ns}") for ns in self.names}
        self.cmds = {ns: self.recs[ns].record(CMD_VEL, Twist, queue_size=200, tcp_nodelay=False)
                     for ns in self.names}
        root = GraphRecorder(status=False)
        self.mocap = {ns: root.record(f"{MOCAP_PREFIX}/{ns}/zb/pose", PoseStamped, queue_size=10,
                                      tcp_nodelay=False) for ns in self.names}

    def _check_isolation(self):
        pubs, subs, _services = rosgraph.Master(rospy.get_name()).getSystemState()
        checked = 0
        for kind, rows in (("publishes", pubs), ("subscribes", subs)):
            for topic, nodes in rows:
                for node in nodes:
                    ns = node.split("/")[1] if node.count("/") >= 2 else ""
                    if ns not in self.names:
                        continue
                    checked += 1
                    self.assertTrue(_own(topic, ns, self.shared), f"{node} {kind} {topic}: not its own")
        mocap_pubs = {t for t, nodes in pubs if "/mocap_sim" in nodes}
        for ns in self.names:
            for body in ("zb", "zc"):
                self.assertIn(f"{MOCAP_PREFIX}/{ns}/{body}/pose", mocap_pubs)
            for node in ("executor", "link", "robot_sim"):
                self.assertTrue(any(f"/{ns}/{node}" in nodes for _t, nodes in subs),
                                f"/{ns}/{node} subscribes nothing (not running?)")
        print(f"MEASURED isolation_topic_endpoints={checked} robots={len(self.names)}", flush=True)

    def test_each_converges_alone(self):
        emax = float(rospy.get_param("~final_error_max_m", 0.03))
        limit = float(rospy.get_param("~time_limit_s", 100.0))
        settle = float(rospy.get_param("~settle_s", 0.5))
        deadline = time.monotonic() + limit
        for ns in self.names:  # every executor up (its first status), then the graph's wiring
            ok = self.recs[ns].wait_until(lambda r=self.recs[ns]: bool(r.status()), deadline)
            self.assertTrue(ok, f"{ns}: no executor status")
        self._check_isolation()
        for ns in self.names:
            ok = self.recs[ns].wait_state("running", deadline)
            self.assertTrue(ok, f"{ns}: the executor never started; last status {self.recs[ns].status()}")
        t_fin = {}
        for ns in self.names:
            ok = self.recs[ns].wait_state("finished", deadline)
            self.assertTrue(ok, f"{ns}: not finished in {limit:g} s; last status {self.recs[ns].status()}")
            t_fin[ns] = time.monotonic()
        hold(settle, since=max(t_fin.values()))
        for ns, path in zip(self.names, self.trajs):
            end = load(path).xy[-1]
            pts = [(m.pose.position.x, m.pose.position.y)
                   for t, m in self.mocap[ns].snapshot() if t > t_fin[ns]]
            self.assertGreater(len(pts), 2, f"{ns}: no motion-capture samples after the end")
            mx = sum(p[0] for p in pts) / len(pts)
            my = sum(p[1] for p in pts) / len(pts)
            err = math.hypot(mx - end[0], my - end[1])
            status = self.recs[ns].status()
            cmds = [(m.linear.x, m.angular.z) for m in self.cmds[ns].messages()]
            print(f"MEASURED {ns} final_error_m={err:.5f} threshold={emax} commands={len(cmds)}", flush=True)
            self.assertLess(err, emax, f"{ns}: final error {err:.4f} m >= {emax} m")
            self.assertEqual(status.get("velocity_limit_violations"), 0, ns)
            self.assertTrue(cmds, f"{ns}: no cmd_vel seen")
            self.assertTrue(all(math.isfinite(v) and math.isfinite(w) and abs(v) <= 0.22 and abs(w) <= 2.84
                                for v, w in cmds), ns)
            self.assertEqual(cmds[-1], (0.0, 0.0), f"{ns}: last cmd_vel is not zero")


if __name__ == "__main__":
    rospy.init_node("check_multi_robot")
    rostest.rosrun(PKG, "multi_robot", MultiRobot, sys.argv)
