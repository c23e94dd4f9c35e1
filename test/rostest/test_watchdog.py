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
Prints MEASURED lines (the gap and its margin) for the record.
"""
import sys
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import PoseStamped, Twist
from graph_test_util import Recorder, is_zero_twist, wait_until
from std_srvs.srv import SetBool

PKG = "trajectory_tracking"


class Watchdog(unittest.TestCase):
    def test_watchdog(self):
        p = {k: float(rospy.get_param("~" + k, d)) for k, d in [
            ("pose_timeout_s", 0.5), ("cmd_period_s", 1.0 / 120.0), ("slack_s", 0.0), ("wait_s", 20.0),
            ("warmup_s", 2.0), ("paused_s", 1.5), ("resume_s", 1.0), ("min_nonzero_fraction", 0.8)]}
        cmd = Recorder("/cmd_vel", Twist, queue_size=2000)
        pose = Recorder("/link/zb/pose", PoseStamped)
        rospy.wait_for_service("/mocap_sim/pause", timeout=p["wait_s"])
        pause = rospy.ServiceProxy("/mocap_sim/pause", SetBool)

        first = wait_until(lambda: next((t for t, m in cmd.snapshot() if not is_zero_twist(m)), None),
                           p["wait_s"], 0.05)
        self.assertIsNotNone(first, f"executor not tracking (no non-zero cmd_vel) within {p['wait_s']:g} s")
        wait_until(lambda: time.monotonic() - first >= p["warmup_s"], p["warmup_s"] + 1.0, 0.05)
        self.assertFalse(is_zero_twist(cmd.last()[1]), "commands are zero before the pause")

        # -- pause: zero within pose_timeout + one period of the last delivered pose
        self.assertTrue(pause(True).success)
        t_pause = time.monotonic()
        n_poses = pose.count()
        # no pose may arrive after the pause has been acknowledged (beyond one already in flight)
        wait_until(lambda: time.monotonic() - t_pause >= p["pose_timeout_s"] + p["paused_s"],
                   p["pose_timeout_s"] + p["paused_s"] + 1.0, 0.05)
        t_check = time.monotonic()
        self.assertLessEqual(pose.count() - n_poses, 1, "poses still delivered while the mocap is paused")
        t_last_pose = pose.last()[0]
        cmds = [(t, m) for t, m in cmd.snapshot() if t_last_pose < t <= t_check]
        self.assertTrue(cmds, "no cmd_vel while paused: the executor must keep publishing (zeros)")
        # the first command after the last pose from which every command is zero
        idx = len(cmds)
        while idx > 0 and is_zero_twist(cmds[idx - 1][1]):
            idx -= 1
        self.assertLess(idx, len(cmds), "cmd_vel never became zero after the mocap stopped")
        t_zero = cmds[idx][0]
        gap = t_zero - t_last_pose
        limit = p["pose_timeout_s"] + p["cmd_period_s"] + p["slack_s"]
        zero_for = t_check - t_zero
        print(f"MEASURED watchdog: zero {gap * 1e3:.2f} ms after the last delivered pose (limit "
              f"{limit * 1e3:.2f} ms = pose_timeout {p['pose_timeout_s'] * 1e3:g} + period "
              f"{p['cmd_period_s'] * 1e3:.2f} + slack {p['slack_s'] * 1e3:g}; "
              f"margin {(limit - gap) * 1e3:.2f} ms); "
              f"zero for {zero_for:.2f} s, {len(cmds) - idx} zero commands", flush=True)
        self.assertLessEqual(gap, limit, f"zero velocity came {gap * 1e3:.1f} ms after the last pose "
                                         f"(limit {limit * 1e3:.1f} ms)")
        self.assertGreaterEqual(zero_for, p["paused_s"] - 0.05, "commands were not zero while paused")

        # -- resume: poses come back, tracking resumes
        self.assertTrue(pause(False).success)
        t_resume = time.monotonic()
        t_pose_back = wait_until(lambda: next((t for t, _ in pose.snapshot() if t > t_resume), None), 2.0)
        self.assertIsNotNone(t_pose_back, "no pose within 2 s of resuming the mocap")
        t_move = wait_until(lambda: next((t for t, m in cmd.snapshot() if t > t_pose_back
                                          and not is_zero_twist(m)), None), p["resume_s"])
        self.assertIsNotNone(t_move, f"no non-zero cmd_vel within {p['resume_s']:g} s of the first new pose")
        wait_until(lambda: time.monotonic() - t_move >= 1.0, 2.0, 0.05)
        after = [m for t, m in cmd.snapshot() if t_move <= t <= t_move + 1.0]
        frac = sum(not is_zero_twist(m) for m in after) / max(1, len(after))
        print(f"MEASURED watchdog resume: first pose {1e3 * (t_pose_back - t_resume):.1f} ms after resume, "
              f"first non-zero command {1e3 * (t_move - t_pose_back):.1f} ms after it; "
              f"{100 * frac:.1f} % non-zero over the next second ({len(after)} commands)", flush=True)
        self.assertGreaterEqual(frac, p["min_nonzero_fraction"], "tracking did not resume")


if __name__ == "__main__":
    rospy.init_node("test_watchdog")
    rostest.rosrun(PKG, "watchdog", Watchdog, sys.argv)
