#!/usr/bin/env python3
"""rostest (f): shutting the executor down mid-trajectory leaves the robot commanded to zero.

Waits (deadline ~wait_s) until the executor tracks (non-zero cmd_vel) for ~warmup_s, then
asks it to shut down through its XML-RPC API (what ``rosnode kill /executor`` does), waits
until it has left the graph and cmd_vel has been silent for ~silence_s, and asserts:
the last cmd_vel received is exactly zero (all six components); the robot's odometry twist is
zero within ~stop_s of that last command (the simulated robot obeyed it).
"""
import sys
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import Twist
from graph_test_util import (
    CMD_VEL,
    GraphRecorder,
    is_zero_twist,
    kill_node,
    node_alive,
    wait_tracking,
    wait_until,
)
from nav_msgs.msg import Odometry

PKG = "trajectory_tracking"


class Shutdown(unittest.TestCase):
    def test_shutdown_publishes_zero(self):
        p = {k: float(rospy.get_param("~" + k, d)) for k, d in [
            ("wait_s", 20.0), ("warmup_s", 2.0), ("silence_s", 1.0), ("gone_s", 5.0), ("stop_s", 0.1)]}
        node = rospy.get_param("~node", "/executor")
        rec = GraphRecorder(status=False)
        cmd = rec.record(CMD_VEL, Twist, queue_size=2000)
        odom = rec.record("/odom", Odometry)
        first = wait_tracking(cmd, p["wait_s"], p["warmup_s"])
        self.assertIsNotNone(first, f"executor not tracking within {p['wait_s']:g} s")
        self.assertFalse(is_zero_twist(cmd.last()[1]), "commands are already zero before the shutdown")

        t_kill = time.monotonic()
        ok, msg = kill_node(node)
        self.assertTrue(ok, f"shutdown request refused: {msg}")
        gone = wait_until(lambda: not node_alive(node), p["gone_s"], 0.05)
        self.assertTrue(gone, f"{node} still registered {p['gone_s']:g} s after the shutdown request")
        silent = wait_until(lambda: time.monotonic() - cmd.last()[0] >= p["silence_s"],
                            p["silence_s"] + p["gone_s"], 0.05)
        self.assertTrue(silent, "cmd_vel still published after the executor left")
        t_last, last = cmd.last()
        after_kill = [m for t, m in cmd.snapshot() if t >= t_kill]
        n_zero_tail = 0
        for m in reversed(after_kill):
            if not is_zero_twist(m):
                break
            n_zero_tail += 1
        print(f"MEASURED shutdown: last cmd_vel {1e3 * (t_last - t_kill):.1f} ms after the request, "
              f"linear.x={last.linear.x!r} angular.z={last.angular.z!r}; {len(after_kill)} commands after "
              f"the request, the last {n_zero_tail} zero", flush=True)
        self.assertTrue(is_zero_twist(last), f"last cmd_vel is not zero: {last}")
        stopped = wait_until(lambda: odom.first(lambda t, m: t > t_last and m.twist.twist.linear.x == 0.0
                                                and m.twist.twist.angular.z == 0.0), p["stop_s"] + 0.5)
        self.assertIsNotNone(stopped, "the simulated robot did not stop after the zero command")
        print(f"MEASURED shutdown: odometry twist zero {1e3 * (stopped - t_last):.1f} ms after the last "
              f"command (limit {1e3 * p['stop_s']:g} ms)", flush=True)
        self.assertLessEqual(stopped - t_last, p["stop_s"])


if __name__ == "__main__":
    rospy.init_node("test_shutdown")
    rostest.rosrun(PKG, "shutdown", Shutdown, sys.argv)
