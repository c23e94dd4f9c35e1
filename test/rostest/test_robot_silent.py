#!/usr/bin/env python3
"""rostest: the robot's odometry stops reaching the executor (the motion capture still sees it).

The test relays robot_sim's ``/odom`` to the executor's ``odom_topic`` (``~gated_topic``) and
mutes the relay; the poses keep flowing, as over a cut robot link seen by a motion capture that
is not cut off.

1. Waits (deadline ~wait_s) until the executor tracks for ~warmup_s.
2. Mutes the relay: the first cmd_vel from which every command is exactly zero comes at most
   ~timeout_s + ~cmd_period_s + ~slack_s after the last odometry relayed (not before
   ~timeout_s − ~slack_s); the commands stay zero over ~silent_s; the status says ``stale_pose``
   with the odometry dead, and its trajectory time ``t`` does not move (by more than
   ~max_tau_drift_s) while held.
3. Unmutes: ``running`` again within ~resume_s, the trajectory time continuing from the held one
   (the first ``t`` after the return at most ~max_tau_step_s past it), and the tracking error
   ``‖z_r − z_b‖`` (``executor/reference`` against the raw motion capture) under ~error_max_m
   from the return on (~check_s long): the run continues where it stopped.

Prints MEASURED lines.
"""
import bisect
import json
import math
import sys
import threading
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import PointStamped, PoseStamped, Twist
from graph_test_util import CMD_VEL, MOCAP_ZB, STATUS, GraphRecorder, hold, is_zero_twist, wait_tracking
from nav_msgs.msg import Odometry
from std_msgs.msg import String

PKG = "trajectory_tracking"
REFERENCE = "/executor/reference"


class RobotSilent(unittest.TestCase):
    def setUp(self):
        self.p = {k: float(rospy.get_param("~" + k, d)) for k, d in [
            ("timeout_s", 0.5), ("cmd_period_s", 1.0 / 120.0), ("slack_s", 0.15), ("wait_s", 20.0),
            ("warmup_s", 3.0), ("silent_s", 2.0), ("max_tau_drift_s", 1e-6), ("max_tau_step_s", 0.15),
            ("resume_s", 1.0), ("error_max_m", 0.03), ("check_s", 3.0)]}
        self.gated = rospy.get_param("~gated_topic", "/odom_gated")
        self.lock = threading.Lock()
        self.muted = False
        self.last_relayed = None
        self.pub = rospy.Publisher(self.gated, Odometry, queue_size=10, tcp_nodelay=True)
        self.rec = GraphRecorder(status=False)
        self.cmd = self.rec.record(CMD_VEL, Twist, queue_size=4000)
        self.status = self.rec.record(STATUS, String, queue_size=200)
        self.ref = self.rec.record(REFERENCE, PointStamped, queue_size=2000)
        self.mocap = self.rec.record(MOCAP_ZB, PoseStamped, queue_size=200)
        self.sub = rospy.Subscriber("/odom", Odometry, self.relay, queue_size=10, tcp_nodelay=True)

    def relay(self, msg):
        with self.lock:
            if self.muted:
                return
            self.pub.publish(msg)
            self.last_relayed = time.monotonic()

    def statuses(self, t_a, t_b):
        return [(t, json.loads(m.data)) for t, m in self.status.snapshot() if t_a <= t <= t_b]

    def errors(self, t_a, t_b):
        """``‖z_r − z_b‖`` of each reference received in ``[t_a, t_b]`` against the latest mocap pose."""
        mocap = self.mocap.snapshot()
        ts = [t for t, _ in mocap]
        out = []
        for t, r in self.ref.snapshot():
            i = bisect.bisect_right(ts, t) - 1
            if t_a <= t <= t_b and i >= 0:
                m = mocap[i][1].pose.position
                out.append(math.hypot(r.point.x - m.x, r.point.y - m.y))
        return out

    def test_robot_silent(self):
        p = self.p
        first = wait_tracking(self.cmd, p["wait_s"], p["warmup_s"])
        self.assertIsNotNone(first, f"executor not tracking (no non-zero cmd_vel) within {p['wait_s']:g} s")
        self.assertFalse(is_zero_twist(self.cmd.last()[1]), "commands are zero before the odometry stops")
        with self.lock:
            self.muted = True
            t_last = self.last_relayed
        self.assertIsNotNone(t_last, "no odometry relayed before the mute")
        hold(p["timeout_s"] + p["silent_s"], since=t_last)
        t_check = time.monotonic()
        cmds = [(t, m) for t, m in self.cmd.snapshot() if t_last < t <= t_check]
        idx = len(cmds)  # the first command after the last odometry from which every command is zero
        while idx > 0 and is_zero_twist(cmds[idx - 1][1]):
            idx -= 1
        self.assertLess(idx, len(cmds), "cmd_vel never became zero after the odometry stopped")
        t_zero = cmds[idx][0]
        gap = t_zero - t_last
        limit = p["timeout_s"] + p["cmd_period_s"] + p["slack_s"]
        held = self.statuses(t_zero + 0.2, t_check)
        taus = [s.get("t") for _, s in held]
        span = f"t in [{min(taus):.3f}, {max(taus):.3f}] s" if taus else "no status"
        print(f"MEASURED robot_silent: zero {gap * 1e3:.1f} ms after the last odometry relayed (limit"
              f" {limit * 1e3:.1f} ms = odom_timeout {p['timeout_s'] * 1e3:g} + period"
              f" {p['cmd_period_s'] * 1e3:.2f} + slack {p['slack_s'] * 1e3:g}); zero for"
              f" {t_check - t_zero:.2f} s; {len(held)} statuses while held, {span}", flush=True)
        self.assertLessEqual(gap, limit, "zero velocity came late")
        self.assertGreaterEqual(gap, p["timeout_s"] - p["slack_s"], "zero velocity came before the timeout")
        self.assertGreaterEqual(t_check - t_zero, p["silent_s"] - 0.05, "commands were not zero while silent")
        self.assertTrue(held, "no status while the odometry was silent")
        for _, s in held:
            self.assertEqual(s.get("state"), "stale_pose", s.get("reason"))
            self.assertEqual(s.get("odom_state"), "dead", s.get("reason"))
            self.assertIn("odom", s.get("reason", ""))
        self.assertLessEqual(max(taus) - min(taus), p["max_tau_drift_s"],
                             "the reference time moved while held")
        self.assertGreaterEqual(held[-1][1].get("odom_dead_events", 0), 1)

        with self.lock:
            self.muted = False
        t_back = time.monotonic()
        ok = self.rec.wait_until(lambda: any(s.get("state") == "running"
                                             for _, s in self.statuses(t_back, time.monotonic())),
                                 t_back + p["resume_s"])
        after = self.statuses(t_back, time.monotonic())
        run = next(((t, s) for t, s in after if s.get("state") == "running"), None)
        self.assertTrue(ok and run is not None,
                        f"not running within {p['resume_s']:g} s of the odometry's return")
        step = run[1]["t"] - max(taus)
        hold(p["check_s"], since=t_back)
        errs = self.errors(t_back, t_back + p["check_s"])
        self.assertTrue(errs, "no reference after the return")
        print(f"MEASURED robot_silent resume: running {1e3 * (run[0] - t_back):.0f} ms after the return,"
              f" t moved on by {step:.3f} s from the held {max(taus):.3f} s; error after the return at most"
              f" {max(errs) * 100:.2f} cm over {p['check_s']:g} s ({len(errs)} references; limit"
              f" {p['error_max_m'] * 100:g} cm)", flush=True)
        self.assertGreaterEqual(step, 0.0)
        self.assertLessEqual(step, p["max_tau_step_s"], "the reference time jumped at the return")
        self.assertLessEqual(max(errs), p["error_max_m"], "the run did not continue where it stopped")


if __name__ == "__main__":
    rospy.init_node("test_robot_silent")
    rostest.rosrun(PKG, "robot_silent", RobotSilent, sys.argv)
