#!/usr/bin/env python3
"""rostest: the README's ROS API section lists every topic and service of the simulated graph.

Reads the master's system state (publishers, subscribers, services) and each topic's and
service's type, and checks that each name is a row of a table in the README's ``## ROS API``
section with that type (``| `name` | `pkg/Type` | ...``). Names every node has (rosout, the
logger services) and the test's own node are left out. Prints MEASURED lines.
"""
import os
import re
import sys
import time
import unittest

import rosgraph
import rospy
import rosservice
import rostest
from graph_test_util import wait_until

PKG = "trajectory_tracking"
README = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "README.md")
TICKED = re.compile(r"`([^`]+)`")
COMMON = ("/rosout", "/rosout_agg")
COMMON_SERVICE_SUFFIXES = ("/get_loggers", "/set_logger_level")


def documented(path=README):
    """``{name: type}`` of the rows of the README's ROS API section."""
    rows, inside = {}, False
    with open(path, encoding="utf-8") as f:
        for line in f:
            if line.startswith("## "):
                inside = line.strip() == "## ROS API"
            elif inside and line.startswith("|"):
                cells = line.split("|")[1:3]  # names, type
                kinds = TICKED.findall(cells[1]) if len(cells) == 2 else []
                for name in TICKED.findall(cells[0]) if len(kinds) == 1 else []:
                    rows[name] = kinds[0]
    return rows


class RosApi(unittest.TestCase):
    def test_every_name_documented(self):
        wait_s = float(rospy.get_param("~wait_s", 30.0))
        master = rosgraph.Master(rospy.get_name())
        me = rospy.get_name()

        def up():
            _pubs, _subs, srvs = master.getSystemState()
            return any(s == "/executor/stop" for s, _ in srvs) and any(
                t == "/cmd_vel" for t, _ in _pubs)
        self.assertTrue(wait_until(up, wait_s, 0.2), f"the graph was not up after {wait_s} s")
        settle_s, deadline = float(rospy.get_param("~settle_s", 2.0)), time.monotonic() + wait_s
        state, since = master.getSystemState(), time.monotonic()
        while time.monotonic() - since < settle_s and time.monotonic() < deadline:
            rospy.rostime.wallsleep(0.2)
            now = master.getSystemState()
            if now != state:  # a node still connecting
                state, since = now, time.monotonic()
        pubs, subs, srvs = state
        types = dict(master.getTopicTypes())
        graph = {}
        for topic, nodes in pubs + subs:
            others = [n for n in nodes if n != me]
            if topic not in COMMON and others:
                graph[topic] = types.get(topic, "?")
        for name, nodes in srvs:
            if not name.endswith(COMMON_SERVICE_SUFFIXES) and me not in nodes:
                graph[name] = rosservice.get_service_type(name)
        doc = documented()
        print(f"MEASURED ros_api graph names {len(graph)}, documented rows {len(doc)}", flush=True)
        missing = {n: t for n, t in graph.items() if n not in doc}
        wrong = {n: (t, doc[n]) for n, t in graph.items() if n in doc and doc[n] != t}
        self.assertEqual(missing, {}, "in the graph but not in the README's ROS API section")
        self.assertEqual(wrong, {}, "the README's type differs from the graph's (graph, README)")


if __name__ == "__main__":
    rospy.init_node("test_ros_api")
    rostest.rosrun(PKG, "ros_api", RosApi, sys.argv)
