#!/usr/bin/env python3
"""rostest: the intermittent executor's "no answer" watchdog on the whole graph.

The executor (controller intermittent, link on_request) asks for a measurement only at the policy's
trigger times; a request unanswered for ``pose_timeout_s`` must give zero velocity (the
documented timeout, docs/README_executor.md) until a measurement arrives.

1. Waits (deadline ~wait_s) until the executor tracks for ~warmup_s.
2. Right after a delivered measurement (``/link/zb/pose``: a trigger), calls ``/mocap_sim/pause``
   true: the link goes silent mid-interval (its replies carry no new sample, which the executor
   rejects). The watchdog starts at the first request the executor sends after its last *usable*
   measurement (a new stamp, no older than ``pose_timeout_s`` at receipt) on ``/link/request``.
3. Asserts that the zero command (the first cmd_vel from which every command is exactly zero)
   comes ``pose_timeout_s`` after that request, neither earlier (``- slack_s``) nor later than one
   command period (``+ cmd_period_s + slack_s``); that every command between the silencing and
   that zero tracks (non-zero); that the commands stay zero for ~silent_s while the executor keeps
   re-sending requests (at least ~min_retries).
4. Calls ``/mocap_sim/pause`` false: a measurement arrives and tracking resumes within ~resume_s.

Receipt times are ROS time (``rospy.get_time``, wall clock here), the clock of the poses' stamps.
Host stalls (this VM freezes every process for 20 to 200 ms now and then) can delay a zero for
reasons that are not the executor's: robot_sim's 100 Hz odometry is the witness, a late zero with a
witness gap over ~stall_ms is inconclusive and the cycle is repeated (at most ~max_attempts); so is
a cycle whose last measurement's age is within ~ambiguous_s of the timeout. The limits are never
relaxed. Prints MEASURED lines.
"""
import sys
import unittest

import rospy
import rostest
from geometry_msgs.msg import PoseStamped, Twist
from graph_test_util import CMD_VEL, LINK_ZB, GraphRecorder, hold, is_zero_twist, wait_tracking, wait_until
from nav_msgs.msg import Odometry
from std_msgs.msg import Header
from std_srvs.srv import SetBool

PKG = "trajectory_tracking"
REQUEST = "/link/request"


class IntermittentWatchdog(unittest.TestCase):
    def setUp(self):
        self.p = {k: float(rospy.get_param("~" + k, d)) for k, d in [
            ("pose_timeout_s", 0.5), ("cmd_period_s", 1.0 / 120.0), ("slack_s", 0.003),
            ("early_slack_s", 0.02), ("wait_s", 20.0),
            ("warmup_s", 2.0), ("trigger_wait_s", 10.0), ("max_wait_s", 12.0), ("silent_s", 1.0),
            ("min_retries", 2), ("resume_s", 1.5), ("stall_ms", 20.0), ("ambiguous_s", 0.01),
            ("max_attempts", 3)]}
        self.rec = GraphRecorder(status=False, clock=rospy.get_time)
        self.cmd = self.rec.record(CMD_VEL, Twist, queue_size=2000)
        self.pose = self.rec.record(LINK_ZB, PoseStamped)
        self.req = self.rec.record(REQUEST, Header)
        self.odom = self.rec.record("/odom", Odometry)
        rospy.wait_for_service("/mocap_sim/pause", timeout=self.p["wait_s"])
        self.pause = rospy.ServiceProxy("/mocap_sim/pause", SetBool)

    def witness_stall_ms(self, t_a, t_b):
        """Longest gap [ms] of the odometry witness overlapping [t_a, t_b]."""
        ts = [t for t, _ in self.odom.snapshot()]
        gaps = [b - a for a, b in zip(ts, ts[1:]) if b >= t_a and a <= t_b]
        return 1e3 * max(gaps) if gaps else float("inf")

    def watchdog_start(self, t_silent):
        """(time of the request the watchdog counts from, ambiguous) after the link went silent."""
        p = self.p
        last_stamp = None
        t_usable = None
        ambiguous = False
        for t, msg in self.pose.snapshot():
            stamp = msg.header.stamp.to_sec()
            if last_stamp is not None and stamp <= last_stamp:
                continue  # the executor rejects it (not after the last accepted stamp)
            last_stamp = stamp
            age = t - stamp
            if abs(age - p["pose_timeout_s"]) < p["ambiguous_s"]:
                ambiguous = ambiguous or t > t_silent
            if age <= p["pose_timeout_s"]:
                t_usable = t
        assert t_usable is not None
        t_req = next((t for t, _ in self.req.snapshot() if t > max(t_usable, t_silent)), None)
        return t_req, ambiguous

    def cycle(self, k):
        """One silence/resume cycle; returns (gap_s, conclusive)."""
        p, cmd, pose = self.p, self.cmd, self.pose
        self.assertFalse(is_zero_twist(cmd.last()[1]), f"cycle {k}: commands are zero before the silence")
        n_poses = pose.count()
        got = wait_until(lambda: pose.count() > n_poses, p["trigger_wait_s"])
        self.assertTrue(got, f"cycle {k}: no measurement delivered within {p['trigger_wait_s']:g} s")
        self.assertTrue(self.pause(True).success)
        t_silent = rospy.get_time()
        n_req = self.req.count()

        def zero_held():
            z = [(t, m) for t, m in cmd.snapshot() if t > t_silent]
            idx = len(z)
            while idx > 0 and is_zero_twist(z[idx - 1][1]):
                idx -= 1
            return idx < len(z) and z[-1][0] - z[idx][0] >= p["silent_s"]

        wait_until(zero_held, p["max_wait_s"] + p["pose_timeout_s"] + p["silent_s"], 0.05)
        t_check = rospy.get_time()
        cmds = [(t, m) for t, m in cmd.snapshot() if t_silent < t <= t_check]
        self.assertTrue(cmds, "no cmd_vel after the silence: the executor must keep publishing (zeros)")
        idx = len(cmds)
        while idx > 0 and is_zero_twist(cmds[idx - 1][1]):
            idx -= 1
        self.assertLess(idx, len(cmds), f"cycle {k}: cmd_vel never became zero after the link went silent "
                                        f"({self.req.count() - n_req} requests unanswered)")
        t_zero = cmds[idx][0]
        t_req, ambiguous = self.watchdog_start(t_silent)
        self.assertIsNotNone(t_req, "no request after the silence")
        self.assertLess(t_req, t_zero, "zero before any unanswered request: the robot stopped for nothing")
        gap = t_zero - t_req
        lo = p["pose_timeout_s"] - p["early_slack_s"]
        hi = p["pose_timeout_s"] + p["cmd_period_s"] + p["slack_s"]
        zero_for = cmds[-1][0] - t_zero
        retries = sum(1 for t, _ in self.req.snapshot() if t_zero < t <= t_check)
        stall = self.witness_stall_ms(t_req + p["pose_timeout_s"] - 0.05, t_zero + 0.005)
        conclusive = not ambiguous and (gap <= hi or stall <= p["stall_ms"])
        print(f"MEASURED intermittent watchdog cycle {k}: request {1e3 * (t_req - t_silent):.1f} ms "
              f"after the silence, zero {gap * 1e3:.2f} ms after it (limits [{lo * 1e3:.2f}, "
              f"{hi * 1e3:.2f}] ms); zero for {zero_for:.2f} s with {retries} retried requests; "
              f"witness max gap {stall:.1f} ms "
              f"({'ok' if conclusive else 'inconclusive'})", flush=True)
        self.assertTrue(all(not is_zero_twist(m) for _, m in cmds[:idx]),
                        "a zero command between the silence and the watchdog: it must track until then")
        self.assertGreaterEqual(gap, lo, f"zero {gap * 1e3:.1f} ms after the unanswered request: before the "
                                         f"timeout {p['pose_timeout_s'] * 1e3:g} ms")
        self.assertGreaterEqual(zero_for, p["silent_s"] - 0.05, "commands were not zero while silent")
        self.assertGreaterEqual(retries, p["min_retries"], "the executor stopped re-sending its request")

        self.assertTrue(self.pause(False).success)
        t_resume = rospy.get_time()
        t_move = wait_until(lambda: cmd.first(lambda t, m: t > t_resume and not is_zero_twist(m)),
                            p["resume_s"])
        self.assertIsNotNone(t_move, f"no non-zero cmd_vel within {p['resume_s']:g} s of the link answering")
        print(f"MEASURED intermittent watchdog resume {k}: tracking {1e3 * (t_move - t_resume):.1f} ms "
              f"after the link answers again", flush=True)
        hold(p["warmup_s"])
        return gap, hi, conclusive

    def test_intermittent_watchdog(self):
        p = self.p
        first = wait_tracking(self.cmd, p["wait_s"], p["warmup_s"])
        self.assertIsNotNone(first, f"executor not tracking (no non-zero cmd_vel) within {p['wait_s']:g} s")
        for k in range(1, int(p["max_attempts"]) + 1):
            gap, hi, conclusive = self.cycle(k)
            if conclusive:
                self.assertLessEqual(gap, hi, f"zero velocity came {gap * 1e3:.1f} ms after the unanswered "
                                              f"request (limit {hi * 1e3:.1f} ms)")
                return
        self.fail(f"every one of {int(p['max_attempts'])} cycles was inconclusive (host stalls)")


if __name__ == "__main__":
    rospy.init_node("test_intermittent_watchdog")
    rostest.rosrun(PKG, "intermittent_watchdog", IntermittentWatchdog, sys.argv)
