#!/usr/bin/env python3
"""rostest: a dead link stops the robot for controllers whose commands need no steady pose stream.

Parametrized by the .test (dead_link.test: intermittent, the link's heartbeat; dead_odom.test:
open loop, the robot's odometry):

1. Waits (deadline ~wait_s) until the executor tracks for ~warmup_s. With ~after_topic set (the
   link's poses, intermittent), waits for a delivered measurement first, so the next trigger is
   far away (the request watchdog alone would stop the robot only after it, seconds later).
2. Kills ~kill_node (XML-RPC shutdown, what ``rosnode kill`` does): the link, or robot_sim.
3. Asserts that the zero command (the first cmd_vel from which every command is exactly zero)
   comes ``timeout_s`` after the last message of ~signal_topic (the heartbeat or odom): not
   earlier (``- slack_s``) than after the last one the test received before the kill, not later
   (``+ cmd_period_s + slack_s``) than after the last one it received at all (one sent while the
   node shuts down can reach the test and not the executor: CI saw it), and at most
   ``timeout_s + kill_slack_s`` after the kill; that
   every command between the kill and that zero tracks; that it stays zero for ~silent_s; and
   that the status says why (``<signal>_state`` dead, ``<signal>_dead_events`` >= 1).

With the watchdog off (executor ``heartbeat_topic``/``odom_topic`` ""), the zero comes seconds
later (intermittent: next trigger + pose_timeout_s) or never (open loop): the test fails.
Receipt times are ROS time (wall clock here). Prints MEASURED lines.
"""
import sys
import unittest

import rospy
import rostest
from geometry_msgs.msg import Twist
from graph_test_util import CMD_VEL, GraphRecorder, is_zero_twist, kill_node, wait_tracking, wait_until

PKG = "trajectory_tracking"


class DeadLink(unittest.TestCase):
    def setUp(self):
        self.p = {k: float(rospy.get_param("~" + k, d)) for k, d in [
            ("timeout_s", 0.5), ("cmd_period_s", 1.0 / 120.0), ("slack_s", 0.02), ("kill_slack_s", 0.3),
            ("wait_s", 20.0), ("warmup_s", 2.0), ("trigger_wait_s", 10.0), ("max_wait_s", 8.0),
            ("silent_s", 1.0)]}
        self.signal = rospy.get_param("~signal", "heartbeat")
        self.kill = rospy.get_param("~kill_node", "/link")
        self.rec = GraphRecorder(status=True, clock=rospy.get_time)
        self.cmd = self.rec.record(CMD_VEL, Twist, queue_size=2000)
        self.beats = self.rec.record(rospy.get_param("~signal_topic", "/link/heartbeat"), rospy.AnyMsg)
        after = rospy.get_param("~after_topic", "")
        self.after = self.rec.record(after, rospy.AnyMsg) if after else None

    def test_dead_link_stops_the_robot(self):
        p, cmd = self.p, self.cmd
        first = wait_tracking(cmd, p["wait_s"], p["warmup_s"])
        self.assertIsNotNone(first, f"executor not tracking (no non-zero cmd_vel) within {p['wait_s']:g} s")
        self.assertGreater(self.beats.count(), 0, f"no {self.signal} received: nothing to watch")
        if self.after is not None:
            n = self.after.count()
            self.assertTrue(wait_until(lambda: self.after.count() > n, p["trigger_wait_s"]),
                            f"no measurement delivered within {p['trigger_wait_s']:g} s")
        self.assertFalse(is_zero_twist(cmd.last()[1]), "commands are zero before the kill")
        t_kill = rospy.get_time()
        ok, msg = kill_node(self.kill)
        self.assertTrue(ok, f"could not kill {self.kill}: {msg}")

        def zero_held():
            z = [(t, m) for t, m in cmd.snapshot() if t > t_kill]
            idx = len(z)
            while idx > 0 and is_zero_twist(z[idx - 1][1]):
                idx -= 1
            return idx < len(z) and z[-1][0] - z[idx][0] >= p["silent_s"]

        wait_until(zero_held, p["max_wait_s"], 0.05)
        cmds = [(t, m) for t, m in cmd.snapshot() if t > t_kill]
        self.assertTrue(cmds, "no cmd_vel after the kill: the executor must keep publishing (zeros)")
        idx = len(cmds)
        while idx > 0 and is_zero_twist(cmds[idx - 1][1]):
            idx -= 1
        self.assertLess(idx, len(cmds), f"cmd_vel never became zero within {p['max_wait_s']:g} s of killing "
                                        f"{self.kill} (no {self.signal} since)")
        t_zero = cmds[idx][0]
        t_last = self.beats.last()[0]
        # a message sent while the node shuts down may reach the test and not the executor: the watchdog's
        # clock starts at the last one before the kill at the earliest, at the last one at the latest
        before = [t for t, _ in self.beats.snapshot() if t <= t_kill]
        t_first_candidate = before[-1] if before else t_last
        gap, after_kill = t_zero - t_last, t_zero - t_kill
        early_gap = t_zero - t_first_candidate
        lo = p["timeout_s"] - p["slack_s"]
        hi = p["timeout_s"] + p["cmd_period_s"] + p["slack_s"]
        zero_for = cmds[-1][0] - t_zero
        st = self.rec.status()
        sig = self.signal
        print(f"MEASURED dead link ({sig}, {self.kill} killed): zero {gap * 1e3:.1f} ms after the last "
              f"{sig} (at most {hi * 1e3:.1f} ms), {early_gap * 1e3:.1f} ms after the last before the kill "
              f"(at least {lo * 1e3:.1f} ms), {after_kill * 1e3:.1f} ms after "
              f"the kill; last {self.signal} {1e3 * (t_last - t_kill):.1f} ms after the kill; zero for "
              f"{zero_for:.2f} s; status {st.get('state')} {sig}_state {st.get(sig + '_state')}, "
              f"{st.get(sig + '_received')} {sig} received, {st.get('triggers')} triggers "
              f"in t = {st.get('t') or 0.0:.2f} s of trajectory",
              flush=True)
        self.assertTrue(all(not is_zero_twist(m) for _, m in cmds[:idx]),
                        "a zero command between the kill and the watchdog: it must track until then")
        self.assertGreaterEqual(early_gap, lo, f"zero {early_gap * 1e3:.1f} ms after the last {self.signal} "
                                               f"before the kill: before the timeout "
                                               f"{p['timeout_s'] * 1e3:g} ms")
        self.assertLessEqual(gap, hi, f"zero {gap * 1e3:.1f} ms after the last {self.signal} (limit "
                                      f"{hi * 1e3:.1f} ms)")
        self.assertLessEqual(after_kill, p["timeout_s"] + p["kill_slack_s"],
                             f"zero {after_kill * 1e3:.1f} ms after the kill")
        self.assertGreaterEqual(zero_for, p["silent_s"] - 0.05, "commands were not zero while it is dead")
        self.assertEqual(st.get(f"{self.signal}_state"), "dead", f"status: {st}")
        self.assertGreaterEqual(st.get(f"{self.signal}_dead_events", 0), 1)


if __name__ == "__main__":
    rospy.init_node("test_dead_link")
    rostest.rosrun(PKG, "dead_link", DeadLink, sys.argv)
