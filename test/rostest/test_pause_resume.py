#!/usr/bin/env python3
"""rostest: ``executor/pause`` gives zero at once; ``executor/resume`` continues the reference, shifted.

1. Waits (deadline ~wait_s) until the executor tracks for ~warmup_s; ``resume`` now is refused.
2. Calls ``/executor/pause``: call to the first zero ``cmd_vel`` at most ~max_call_to_zero_s, no
   non-zero command after it, the odometry at rest (``run_control_util.check_stopped``) over
   ~rest_window_s, which is the pause's length; a second pause is refused.
3. Calls ``/executor/resume``: a non-zero command within ~resume_s and most commands of the
   next second non-zero (~min_nonzero_fraction); the first ``executor/reference`` after the
   resume is within ~max_reference_jump_m of the last one before the pause (the reference time
   was shifted by the pause; without the shift it would jump by about ``v_r`` x the pause,
   printed); the tracking error ``‖z_r − z_b‖`` (``executor/reference`` against the raw motion
   capture) is under ~error_max_m over the second from ~converge_s after the resume.

A pause hit by a host stall (the odometry witness) is repeated, at most ~max_attempts times; the
limit is never relaxed. Prints MEASURED lines.
"""
import bisect
import math
import sys
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import PointStamped, PoseStamped, Twist
from graph_test_util import (
    CMD_VEL,
    MOCAP_ZB,
    GraphRecorder,
    connected_service_proxy,
    hold,
    is_zero_twist,
    wait_tracking,
    wait_until,
)
from nav_msgs.msg import Odometry
from run_control_util import check_stopped, params, wait_moving
from std_srvs.srv import Trigger

PKG = "trajectory_tracking"
REFERENCE = "/executor/reference"


class PauseResume(unittest.TestCase):
    def setUp(self):
        self.p = params(lambda k, d: rospy.get_param("~" + k, d))
        for k, d in (("max_reference_jump_m", 0.01), ("min_nonzero_fraction", 0.8), ("converge_s", 2.0),
                     ("error_max_m", 0.03)):
            self.p[k] = float(rospy.get_param("~" + k, d))
        self.rec = GraphRecorder(status=False)
        self.cmd = self.rec.record(CMD_VEL, Twist, queue_size=4000)
        self.odom = self.rec.record("/odom", Odometry, queue_size=1000)
        self.ref = self.rec.record(REFERENCE, PointStamped, queue_size=1000)
        self.mocap = self.rec.record(MOCAP_ZB, PoseStamped, queue_size=100)
        self.srv = {name: connected_service_proxy(f"/executor/{name}", Trigger, self.p["wait_s"])
                    for name in ("pause", "resume")}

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

    def cycle(self, k):
        p = self.p
        refs = self.ref.snapshot()
        gap, conclusive = check_stopped(self, p, self.cmd, self.odom, self.srv["pause"], f"pause {k}")
        t_pause = max(t for t, _ in refs)  # the last reference before the pause
        again = self.srv["pause"]()
        self.assertFalse(again.success, "a second pause was accepted")
        print(f"MEASURED pause while paused: refused ({again.message})", flush=True)
        n_during = sum(1 for t, _ in self.ref.snapshot() if t > t_pause + 0.05)
        before = [(t, r.point) for t, r in refs if t > t_pause - 1.0]
        v_r = (math.hypot(before[-1][1].x - before[0][1].x, before[-1][1].y - before[0][1].y)
               / max(1e-9, before[-1][0] - before[0][0]))
        e_pause = self.errors(t_pause - 0.5, t_pause)

        t_resume = time.monotonic()
        resp = self.srv["resume"]()
        self.assertTrue(resp.success, f"resume refused: {resp.message}")
        t_move = wait_moving(self, self.cmd, t_resume, p["resume_s"], "the resume")
        t_ref = wait_until(lambda: self.ref.first(lambda t, _: t > t_resume), 2.0)
        self.assertIsNotNone(t_ref, "no executor/reference after the resume")
        r_after = next(r.point for t, r in self.ref.snapshot() if t > t_resume)
        r_before = before[-1][1]
        jump = math.hypot(r_after.x - r_before.x, r_after.y - r_before.y)
        paused_s = t_resume - t_pause
        hold(p["converge_s"] + 1.0, since=t_resume)
        after = [m for t, m in self.cmd.snapshot() if t_move <= t <= t_move + 1.0]
        frac = sum(not is_zero_twist(m) for m in after) / max(1, len(after))
        e_after = self.errors(t_resume + p["converge_s"], t_resume + p["converge_s"] + 1.0)
        nan = float("nan")
        print(f"MEASURED resume {k}: first non-zero cmd_vel {1e3 * (t_move - t_resume):.1f} ms after the"
              f" call, {100 * frac:.1f} % non-zero over the next second; reference jump {1e3 * jump:.2f} mm"
              f" across a {paused_s:.2f} s pause (limit {1e3 * p['max_reference_jump_m']:g} mm; unshifted it"
              f" would be ~{1e3 * v_r * paused_s:.0f} mm at v_r {v_r:.3f} m/s); {n_during} references during"
              f" the pause; error before the pause max {1e3 * max(e_pause, default=nan):.1f} mm, from"
              f" {p['converge_s']:g} s after the resume max {1e3 * max(e_after, default=nan):.1f} mm"
              f" ({len(e_after)} samples; limit {1e3 * p['error_max_m']:g} mm); {resp.message}", flush=True)
        refused = self.srv["resume"]()
        self.assertFalse(refused.success, "resume accepted while not paused")
        self.assertEqual(n_during, 0, "executor/reference published while paused")
        self.assertGreater(v_r * paused_s, 3 * p["max_reference_jump_m"], "pause too short to tell a shift")
        self.assertLessEqual(jump, p["max_reference_jump_m"], "the reference jumped at the resume")
        self.assertGreaterEqual(frac, p["min_nonzero_fraction"], "tracking did not resume")
        self.assertTrue(e_after, "no reference/mocap pairs after the resume")
        self.assertLessEqual(max(e_after), p["error_max_m"], "the error did not converge after the resume")
        return gap, conclusive

    def test_pause_resume(self):
        p = self.p
        first = wait_tracking(self.cmd, p["wait_s"], p["warmup_s"])
        self.assertIsNotNone(first, f"executor not tracking (no non-zero cmd_vel) within {p['wait_s']:g} s")
        refused = self.srv["resume"]()
        self.assertFalse(refused.success, "resume accepted while not paused")
        print(f"MEASURED resume while running: refused ({refused.message})", flush=True)
        for k in range(1, int(p["max_attempts"]) + 1):
            gap, conclusive = self.cycle(k)
            if conclusive:
                self.assertLessEqual(gap, p["max_call_to_zero_s"],
                                     f"zero cmd_vel {1e3 * gap:.1f} ms after the pause call (limit "
                                     f"{1e3 * p['max_call_to_zero_s']:.1f} ms)")
                return
        self.fail(f"every one of {int(p['max_attempts'])} pause calls hit a host stall: inconclusive")


if __name__ == "__main__":
    rospy.init_node("test_pause_resume")
    rostest.rosrun(PKG, "pause_resume", PauseResume, sys.argv)
