"""What the multi-robot planner rostests share: the planner's topics, and a robot's settled error.

Used by check_multi_planner.py (the planner of ``planner_robot:=I``) and check_multi_planner_switch.py
(the planner after its Tab).
"""
import math
import time

import rosgraph
import rospy
from graph_test_util import hold


def planner_topics(master: rosgraph.Master):
    """``(published, subscribed)``: the topics of the node ``/planner``, from the master's system state."""
    pubs, subs, _ = master.getSystemState()
    return ({t for t, nodes in pubs if "/planner" in nodes}, {t for t, nodes in subs if "/planner" in nodes})


def foreign_topics(ns: str, topics):
    """The topics that are neither robot ``ns``'s, its mocap bodies', nor ``/rosout``."""
    return sorted(t for t in topics if not (t.startswith((f"/{ns}/", f"/vrpn_client_node/{ns}/"))
                                            or t == "/rosout"))


def settled_error(mocap, end, settle_s: float):
    """Distance [m] of the robot's mean mocap base point over ``settle_s`` from now to ``end``; samples."""
    t_fin = time.monotonic()
    hold(settle_s, since=t_fin)
    pts = [(m.pose.position.x, m.pose.position.y) for t, m in mocap.snapshot() if t > t_fin]
    if len(pts) <= 2:
        return math.inf, len(pts)
    mx, my = (sum(p[i] for p in pts) / len(pts) for i in (0, 1))
    return math.hypot(mx - end[0], my - end[1]), len(pts)


def settle_s() -> float:
    """The test's ~settle_s [s] (default 0.5)."""
    return float(rospy.get_param("~settle_s", 0.5))
