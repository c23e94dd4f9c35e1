#!/usr/bin/env python3
"""rostest: the executor's ``/diagnostics`` while tracking, on a stale pose, and after it.

1. Waits (deadline ~wait_s) until the executor tracks (non-zero cmd_vel), then ~warmup_s.
2. Every ``executor: *`` status of every /diagnostics message over ~ok_s is OK (level 0), and
   the five checks (pose age, pose rate, command rate, velocity limits, watchdog) are there.
3. Calls ``/mocap_sim/pause`` true: "pose age" and "watchdog" reach ERROR within
   ~pose_age_error_s + ~period_s + ~slack_s of the call (measured).
4. Calls ``/mocap_sim/pause`` false: every check is OK again within ~recover_s (measured).
Prints MEASURED lines.
"""
import sys
import time
import unittest

import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Twist
from graph_test_util import CMD_VEL, GraphRecorder, wait_tracking
from std_srvs.srv import SetBool

PKG = "trajectory_tracking"
CHECKS = ("pose age", "pose rate", "command rate", "velocity limits", "watchdog")
PREFIX = "executor: "


class Diagnostics(unittest.TestCase):
    def setUp(self):
        self.p = {k: float(rospy.get_param("~" + k, d)) for k, d in [
            ("wait_s", 25.0), ("warmup_s", 3.0), ("ok_s", 2.0), ("pose_age_error_s", 0.5),
            ("period_s", 1.0), ("slack_s", 0.5), ("recover_s", 6.0)]}
        self.rec = GraphRecorder(status=False)
        self.cmd = self.rec.record(CMD_VEL, Twist, queue_size=2000)
        self.diag = self.rec.record("/diagnostics", DiagnosticArray, queue_size=100)
        rospy.wait_for_service("/mocap_sim/pause", timeout=self.p["wait_s"])
        self.pause = rospy.ServiceProxy("/mocap_sim/pause", SetBool)

    def executor_statuses(self, since):
        """[(receipt time, {check: DiagnosticStatus})] of the executor's arrays received after ``since``."""
        out = []
        for t, msg in self.diag.snapshot():
            st = {s.name[len(PREFIX):]: s for s in msg.status if s.name.startswith(PREFIX)}
            if t > since and st:
                out.append((t, st))
        return out

    def first(self, since, pred, deadline):
        """Receipt time of the first executor array after ``since`` with ``pred(statuses)``, or None."""
        while time.monotonic() < deadline and not rospy.is_shutdown():
            hit = next((t for t, st in self.executor_statuses(since) if pred(st)), None)
            if hit is not None:
                return hit
            time.sleep(0.02)
        return next((t for t, st in self.executor_statuses(since) if pred(st)), None)

    def test_levels(self):
        p = self.p
        tracking = wait_tracking(self.cmd, p["wait_s"], p["warmup_s"])
        self.assertIsNotNone(tracking, "the executor never tracked")
        # 2. OK while tracking
        t0 = time.monotonic()
        self.first(t0 + p["ok_s"], lambda st: True, t0 + p["ok_s"] + 5 * p["period_s"] + p["slack_s"])
        arrays = self.executor_statuses(t0)
        self.assertGreaterEqual(len(arrays), 2, "fewer than 2 /diagnostics arrays while tracking")
        bad = [(c, s.level, s.message) for _, st in arrays for c, s in st.items()
               if s.level != DiagnosticStatus.OK]
        last = arrays[-1][1]
        print("MEASURED diagnostics while tracking: " + "; ".join(
            f"{c}: {last[c].message}" for c in CHECKS if c in last), flush=True)
        self.assertEqual(sorted(last), sorted(CHECKS), "the executor's checks")
        self.assertFalse(bad, f"not OK while tracking: {bad[:5]}")
        # 3. a stale pose: ERROR
        self.assertTrue(self.pause(True).success)
        t_pause = time.monotonic()
        limit = p["pose_age_error_s"] + p["period_s"] + p["slack_s"]

        def error(st):
            return (st["pose age"].level == DiagnosticStatus.ERROR
                    and st["watchdog"].level == DiagnosticStatus.ERROR)

        t_err = self.first(t_pause, error, t_pause + limit + 5.0)
        self.assertIsNotNone(t_err, "no ERROR on pose age and watchdog after the pause")
        st = next(st for t, st in self.executor_statuses(t_pause) if t == t_err)
        print(f"MEASURED diagnostics ERROR {t_err - t_pause:.3f} s after the pause (limit {limit:.2f} s):"
              f" pose age: {st['pose age'].message}; watchdog: {st['watchdog'].message}", flush=True)
        self.assertLessEqual(t_err - t_pause, limit)
        # 4. resumed: OK again
        self.assertTrue(self.pause(False).success)
        t_resume = time.monotonic()
        t_ok = self.first(t_resume, lambda st: all(s.level == DiagnosticStatus.OK for s in st.values()),
                          t_resume + p["recover_s"])
        after = self.executor_statuses(t_resume)
        self.assertIsNotNone(t_ok, f"not every check OK within {p['recover_s']} s of the resume: "
                             f"{[(c, s.message) for c, s in after[-1][1].items()] if after else 'no array'}")
        print(f"MEASURED diagnostics OK again {t_ok - t_resume:.3f} s after the resume", flush=True)


if __name__ == "__main__":
    rospy.init_node("test_diagnostics")
    rostest.rosrun(PKG, "diagnostics", Diagnostics, sys.argv)
