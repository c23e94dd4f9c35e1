#!/usr/bin/env python3
"""rostest: live tuning of the executor with dynamic_reconfigure (``/executor/tuning``) mid-run.

1. Waits (deadline ~wait_s) for the tuning server and for tracking (non-zero cmd_vel for ~warmup_s).
2. Refused, old value kept (the client's returned config, then the status for ~settle_s):
   ``k`` with ``m k = bad_factor · min(v_max, l w_max)`` (breaks (2.18) whatever the trajectory's
   speed), ``p = 1`` (outside [0, 1)), ``pose_timeout_s = 0.05`` (<= delay_s).
3. Accepted: ``k -> k_factor · k``: the returned config and the status (deadline) say so, ``m``
   unchanged, the node's own ``~k`` (unset: tuned) untouched.
4. For ~hold_s after it: every cmd_vel finite and within ~v_max_mps, ~w_max_radps; the true
   error, the motion capture's base point against the reference (``/executor/reference``,
   interpolated at the pose's stamp), stays under the bound in force (status ``bound`` at that
   time, the larger of its two neighbours) + ~slack_m, on at least ~min_checked samples.
Prints MEASURED lines.
"""
import bisect
import math
import sys
import time
import unittest

import rospy
import rostest
from dynamic_reconfigure.client import Client
from geometry_msgs.msg import PointStamped, PoseStamped, Twist
from graph_test_util import CMD_VEL, MOCAP_ZB, GraphRecorder, hold, wait_tracking, wait_until

PKG = "trajectory_tracking"
SERVER = "/executor/tuning"


class Reconfigure(unittest.TestCase):
    def setUp(self):
        self.p = {k: float(rospy.get_param("~" + k, d)) for k, d in [
            ("v_max_mps", 0.22), ("w_max_radps", 2.84), ("l_m", 0.0476), ("wait_s", 30.0), ("warmup_s", 3.0),
            ("k_factor", 0.5), ("bad_factor", 1.5), ("settle_s", 3.0), ("hold_s", 10.0), ("slack_m", 0.003),
            ("min_checked", 50)]}
        self.rec = GraphRecorder()
        self.cmd = self.rec.record(CMD_VEL, Twist, queue_size=2000)
        self.ref = self.rec.record("/executor/reference", PointStamped)
        self.zb = self.rec.record(MOCAP_ZB, PoseStamped)
        self.client = Client(SERVER, timeout=self.p["wait_s"])

    def status_value(self, key):
        return self.rec.status().get(key)

    def refused(self, changes, key, old):
        got = self.client.update_configuration(changes)
        self.assertAlmostEqual(got[key], old, msg=f"{changes}: not refused (returned {key} = {got[key]})")
        t0 = time.monotonic()
        while time.monotonic() - t0 < self.p["settle_s"] and not rospy.is_shutdown():
            if key in self.rec.status():  # k, m, p, epsilon_m are in the status; the rest: the server's
                self.assertAlmostEqual(self.status_value(key), old, msg=f"{changes}: the status shows it")
            hold(0.1)
        now = self.client.get_configuration(timeout=self.p["wait_s"])[key]
        self.assertAlmostEqual(now, old, msg=f"{changes}: the server shows {key} = {now}")
        print(f"MEASURED reconfigure: {changes} refused, {key} kept at {old:g}", flush=True)

    def test_reconfigure(self):
        p = self.p
        self.assertTrue(wait_tracking(self.cmd, p["wait_s"], p["warmup_s"]), "the executor never tracked")
        self.assertTrue(wait_until(lambda: self.rec.status().get("state") == "running"
                                   and self.rec.status().get("k") is not None, p["wait_s"]), "not running")
        cfg = self.client.get_configuration(timeout=p["wait_s"])
        k0, m0 = cfg["k"], cfg["m"]
        self.assertAlmostEqual(k0, self.status_value("k"))
        self.assertAlmostEqual(m0, self.status_value("m"))
        self.assertGreater(m0, 0.0)
        cap = min(p["v_max_mps"], p["l_m"] * p["w_max_radps"])
        self.refused({"k": p["bad_factor"] * cap / m0}, "k", k0)
        self.refused({"p": 1.0}, "p", cfg["p"])
        self.refused({"pose_timeout_s": 0.05}, "pose_timeout_s", cfg["pose_timeout_s"])

        k1 = p["k_factor"] * k0
        own_k = rospy.get_param("/executor/k", None)  # the node's setting (unset: tuned by (2.18))
        t_change_ros = rospy.get_time()
        t_call = time.monotonic()
        got = self.client.update_configuration({"k": k1})
        t_change = time.monotonic()
        self.assertEqual(rospy.get_param("/executor/k", None), own_k, "the server overwrote the node's ~k")
        self.assertAlmostEqual(got["k"], k1, msg="the accepted k is not in the returned config")
        self.assertAlmostEqual(got["m"], m0, msg="m changed with k")
        self.assertTrue(wait_until(lambda: abs((self.status_value("k") or 0.0) - k1) < 1e-9, 2.0),
                        f"the status never showed k = {k1:g}")
        print(f"MEASURED reconfigure: k {k0:.4g} -> {k1:.4g} 1/s accepted (m = {m0:.4g} m); the answer"
              f" (applied at a tick) {(t_change - t_call) * 1e3:.1f} ms after the call, the status "
              f"{(time.monotonic() - t_call) * 1e3:.0f} ms", flush=True)
        bounds = []  # (ros_time, bound) of the statuses after the change
        t_end = time.monotonic() + p["hold_s"]
        while time.monotonic() < t_end and not rospy.is_shutdown():
            st = self.rec.status()
            if st.get("bound") is not None and (st.get("ros_time") or 0.0) > t_change_ros:
                if not bounds or st["ros_time"] > bounds[-1][0]:
                    bounds.append((st["ros_time"], st["bound"]))
            hold(0.05)
        self.assertEqual(self.rec.status().get("state"), "running", "the run did not go on after the change")

        cmds = [m for t, m in self.cmd.snapshot() if t >= t_change]
        self.assertGreater(len(cmds), 100)
        bad = [(m.linear.x, m.angular.z) for m in cmds
               if not (math.isfinite(m.linear.x) and math.isfinite(m.angular.z)
                       and abs(m.linear.x) <= p["v_max_mps"] and abs(m.angular.z) <= p["w_max_radps"])]
        self.assertFalse(bad, f"commands beyond the limits after the change: {bad[:5]}")
        vmax = max(abs(m.linear.x) for m in cmds)
        wmax = max(abs(m.angular.z) for m in cmds)

        refs = sorted((m.header.stamp.to_sec(), m.point.x, m.point.y) for m in self.ref.messages())
        rt = [r[0] for r in refs]
        bt = [b[0] for b in bounds]
        worst, n = -math.inf, 0
        for m in self.zb.messages():
            s = m.header.stamp.to_sec()
            i, j = bisect.bisect_right(rt, s), bisect.bisect_right(bt, s)
            if s <= t_change_ros or i == 0 or i >= len(rt) or j == 0 or j >= len(bt):
                continue
            (t_a, xa, ya), (t_b, xb, yb) = refs[i - 1], refs[i]
            a = (s - t_a) / (t_b - t_a) if t_b > t_a else 0.0
            e = math.hypot(xa + a * (xb - xa) - m.pose.position.x, ya + a * (yb - ya) - m.pose.position.y)
            bound = max(bounds[j - 1][1], bounds[j][1])
            worst = max(worst, e - bound)
            n += 1
            self.assertLessEqual(e, bound + p["slack_m"], f"error {e:.4f} m > bound {bound:.4f} m at {s:.2f}")
        print(f"MEASURED reconfigure: after the change {len(cmds)} commands, max |v| {vmax:.4f} m/s, max |w| "
              f"{wmax:.3f} rad/s; {n} mocap samples under the bound, worst e - bound {worst * 1e3:.2f} mm "
              f"(slack {p['slack_m'] * 1e3:g} mm)", flush=True)
        self.assertGreaterEqual(n, p["min_checked"])


if __name__ == "__main__":
    rospy.init_node("test_reconfigure", anonymous=True)
    rostest.rosrun(PKG, "reconfigure", Reconfigure, sys.argv)
