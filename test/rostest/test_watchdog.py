#!/usr/bin/env python3
"""rostest (c): the motion capture stops, zero velocity follows; it resumes, tracking resumes.

1. Waits (deadline ~wait_s) until the executor tracks (non-zero cmd_vel) for ~warmup_s.
2. Calls ``/mocap_sim/pause`` true; takes the receipt time of the last pose the link delivered
   (``/link/zb/pose``) and of the first cmd_vel after it from which every command is exactly
   zero; asserts that gap <= ~pose_timeout_s + ~cmd_period_s + ~slack_s, and that the commands
   stay zero while paused (~paused_s).
3. Calls ``/mocap_sim/pause`` false; asserts poses come back and a non-zero command follows
   within ~resume_s of the first new pose, and that most commands of the next second are
   non-zero (tracking, not a single blip).

Host stalls: this VM sometimes freezes every process for 20 to 200 ms (a SCHED_FIFO sleeper
sees them too). A stall at the instant of the timeout would delay the zero for reasons that
are not the executor's, so robot_sim's 100 Hz odometry is recorded as a witness: a pause
cycle whose zero came late while the witness shows a gap over ~stall_ms around the timeout is
reported as inconclusive and repeated (at most ~max_attempts cycles). The limit itself is never relaxed;
the zero-while-paused and resume checks apply to every cycle. Prints MEASURED lines.
"""
import sys
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import PoseStamped, Twist
from graph_test_util import CMD_VEL, LINK_ZB, GraphRecorder, hold, is_zero_twist, wait_tracking, wait_until
from nav_msgs.msg import Odometry
from std_srvs.srv import SetBool

PKG = "trajectory_tracking"


class Watchdog(unittest.TestCase):
    def setUp(self):
        self.p = {k: float(rospy.get_param("~" + k, d)) for k, d in [
            ("pose_timeout_s", 0.5), ("cmd_period_s", 1.0 / 120.0), ("slack_s", 0.0), ("wait_s", 20.0),
            ("warmup_s", 2.0), ("paused_s", 1.5), ("resume_s", 1.0), ("min_nonzero_fraction", 0.8),
            ("stall_ms", 20.0), ("max_attempts", 3)]}
        self.rec = GraphRecorder(status=False)
        self.cmd = self.rec.record(CMD_VEL, Twist, queue_size=2000)
        self.pose = self.rec.record(LINK_ZB, PoseStamped)
        self.odom = self.rec.record("/odom", Odometry)
        rospy.wait_for_service("/mocap_sim/pause", timeout=self.p["wait_s"])
        self.pause = rospy.ServiceProxy("/mocap_sim/pause", SetBool)

    def witness_stall_ms(self, t_a, t_b):
        """Longest gap [ms] of the odometry witness overlapping [t_a, t_b]."""
        ts = [t for t, _ in self.odom.snapshot()]
        gaps = [b - a for a, b in zip(ts, ts[1:]) if b >= t_a and a <= t_b]
        return 1e3 * max(gaps) if gaps else float("inf")

    def cycle(self, k):
        """One pause/resume cycle; returns (gap_s, limit_s, conclusive)."""
        p, cmd, pose = self.p, self.cmd, self.pose
        self.assertFalse(is_zero_twist(cmd.last()[1]), f"cycle {k}: commands are zero before the pause")
        self.assertTrue(self.pause(True).success)
        t_pause = time.monotonic()
        n_poses = pose.count()
        hold(p["pose_timeout_s"] + p["paused_s"], since=t_pause)
        t_check = time.monotonic()
        self.assertLessEqual(pose.count() - n_poses, 1, "poses still delivered while the mocap is paused")
        t_last_pose = pose.last()[0]
        cmds = [(t, m) for t, m in cmd.snapshot() if t_last_pose < t <= t_check]
        self.assertTrue(cmds, "no cmd_vel while paused: the executor must keep publishing (zeros)")
        idx = len(cmds)  # the first command after the last pose from which every command is zero
        while idx > 0 and is_zero_twist(cmds[idx - 1][1]):
            idx -= 1
        self.assertLess(idx, len(cmds), "cmd_vel never became zero after the mocap stopped")
        t_zero = cmds[idx][0]
        gap = t_zero - t_last_pose
        limit = p["pose_timeout_s"] + p["cmd_period_s"] + p["slack_s"]
        zero_for = t_check - t_zero
        # a stall can only delay the zero: an in-time zero is conclusive whatever the witness says
        stall = self.witness_stall_ms(min(t_zero, t_last_pose + p["pose_timeout_s"] - 0.05), t_zero + 0.005)
        conclusive = gap <= limit or stall <= p["stall_ms"]
        print(f"MEASURED watchdog cycle {k}: zero {gap * 1e3:.2f} ms after the last delivered pose (limit "
              f"{limit * 1e3:.2f} ms = pose_timeout {p['pose_timeout_s'] * 1e3:g} + period "
              f"{p['cmd_period_s'] * 1e3:.2f} + slack {p['slack_s'] * 1e3:g}; "
              f"margin {(limit - gap) * 1e3:.2f} ms); zero for {zero_for:.2f} s, {len(cmds) - idx} zero "
              f"commands; witness max gap {stall:.1f} ms ({'ok' if conclusive else 'host stall'})",
              flush=True)
        self.assertGreaterEqual(zero_for, p["paused_s"] - 0.05, "commands were not zero while paused")

        self.assertTrue(self.pause(False).success)
        t_resume = time.monotonic()
        t_pose_back = wait_until(lambda: pose.first(lambda t, _: t > t_resume), 2.0)
        self.assertIsNotNone(t_pose_back, "no pose within 2 s of resuming the mocap")
        t_move = wait_until(lambda: cmd.first(lambda t, m: t > t_pose_back and not is_zero_twist(m)),
                            p["resume_s"])
        self.assertIsNotNone(t_move, f"no non-zero cmd_vel within {p['resume_s']:g} s of the first new pose")
        hold(1.0, since=t_move)
        after = [m for t, m in cmd.snapshot() if t_move <= t <= t_move + 1.0]
        frac = sum(not is_zero_twist(m) for m in after) / max(1, len(after))
        print(f"MEASURED watchdog resume {k}: first pose {1e3 * (t_pose_back - t_resume):.1f} ms after "
              f"resume, first non-zero command {1e3 * (t_move - t_pose_back):.1f} ms after it; "
              f"{100 * frac:.1f} % non-zero over the next second ({len(after)} commands)", flush=True)
        self.assertGreaterEqual(frac, p["min_nonzero_fraction"], "tracking did not resume")
        return gap, limit, conclusive

    def test_watchdog(self):
        p = self.p
        first = wait_tracking(self.cmd, p["wait_s"], p["warmup_s"])
        self.assertIsNotNone(first, f"executor not tracking (no non-zero cmd_vel) within {p['wait_s']:g} s")
        for k in range(1, int(p["max_attempts"]) + 1):
            gap, limit, conclusive = self.cycle(k)
            if conclusive:
                self.assertLessEqual(gap, limit, f"zero velocity came {gap * 1e3:.1f} ms after the last pose "
                                                 f"(limit {limit * 1e3:.1f} ms)")
                return
        self.fail(f"every one of {int(p['max_attempts'])} pause cycles hit a host stall: inconclusive")


if __name__ == "__main__":
    rospy.init_node("test_watchdog")
    rostest.rosrun(PKG, "watchdog", Watchdog, sys.argv)
