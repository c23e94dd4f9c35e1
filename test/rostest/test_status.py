#!/usr/bin/env python3
"""rostest: the executor's typed status, ``executor/status`` (trajectory_tracking/TrackingStatus).

1. Waits (deadline ~wait_s) until the typed status says ``running``.
2. Records both status topics for ~window_s: the typed one comes at ~rate_hz (within
   ~rate_tolerance, measured on the header stamps, i.e. the executor's clock), each running
   message has finite ``e_norm``, ``bound`` and ``t`` with ``e_norm <= bound`` (3.8),
   ``e_upper`` NaN (closed loop), ``transmissions`` and ``commands`` non-decreasing.
3. The typed fields equal the ``executor/status_json`` dictionary of the same publication (same
   ``ros_time``; at least ~min_matched of them), through ``status_fields.to_status``.
4. The estimator's fields: with ~estimator (the executor's, e.g. ``ekf``) each running status
   names it and has a covariance with positive finite 1-σ, its ``estimator_fused`` grows, and
   at the end of the window (the start's prior ``sigma0_*`` shrunk by the fused poses) the 1-σ
   are at most ~sigma_max_m (x, y) and ~sigma_theta_max_rad; without one they are ``""``, false
   and 0 (never NaN).
5. The sweep's tube: with ~tube_probability > 0 (the executor has a matching ``tube_table``)
   each running status has ``has_tube``, a finite ``tube_m`` > 0 and that probability; with 0
   they are false and 0 (never NaN).
Prints MEASURED lines.
"""
import json
import math
import sys
import time
import unittest

import rospy
import rostest
from graph_test_util import GraphRecorder, wait_until
from std_msgs.msg import String
from trajectory_tracking.msg import TrackingStatus

from trajectory_tracking.status_fields import FIELDS, to_status

PKG = "trajectory_tracking"


class Status(unittest.TestCase):
    def setUp(self):
        self.p = {k: float(rospy.get_param("~" + k, d)) for k, d in [
            ("wait_s", 20.0), ("window_s", 5.0), ("rate_hz", 10.0), ("rate_tolerance", 0.2),
            ("min_matched", 20), ("sigma_max_m", 0.01), ("sigma_theta_max_rad", 0.1)]}
        self.estimator = str(rospy.get_param("~estimator", ""))
        self.tube_p = float(rospy.get_param("~tube_probability", 0.0))
        self.rec = GraphRecorder(status=False)
        self.typed = self.rec.record("/executor/status", TrackingStatus, queue_size=100, tcp_nodelay=False)
        self.js = self.rec.record("/executor/status_json", String, queue_size=100, tcp_nodelay=False)

    def test_status(self):
        p = self.p
        ok = wait_until(lambda: self.typed.count() and self.typed.last()[1].state == "running",
                        p["wait_s"], 0.05)
        self.assertTrue(ok, f"no running status within {p['wait_s']} s")
        n0 = self.typed.count()
        t_end = time.monotonic() + p["window_s"]
        wait_until(lambda: time.monotonic() >= t_end, p["window_s"] + 1.0, 0.05)
        msgs = [m for _, m in self.typed.snapshot()[n0:]]
        running = [m for m in msgs if m.state == "running"]
        self.assertGreater(len(running), 2)
        stamps = [m.header.stamp.to_sec() for m in running]
        rate = (len(stamps) - 1) / (stamps[-1] - stamps[0])
        print(f"MEASURED status rate {rate:.2f} Hz over {len(stamps)} running statuses", flush=True)
        self.assertLess(abs(rate - p["rate_hz"]), p["rate_tolerance"] * p["rate_hz"])
        for m in running:
            self.assertTrue(all(math.isfinite(x) for x in (m.t, m.e_norm, m.bound)), m)
            self.assertLessEqual(m.e_norm, m.bound + 1e-9)
            self.assertTrue(math.isnan(m.e_upper))
            self.assertEqual(m.controller, "robust")
        for a, b in zip(running, running[1:]):
            self.assertGreaterEqual(b.transmissions, a.transmissions)
            self.assertGreater(b.commands, a.commands)
        print(f"MEASURED e_norm last {running[-1].e_norm:.4f} m, bound {running[-1].bound:.4f} m", flush=True)
        self.check_estimator(running)
        self.check_tube(running)
        # the typed fields are the JSON dictionary's values
        js = {}
        for _, m in self.js.snapshot():
            d = json.loads(m.data)
            js[round(d["ros_time"], 6)] = d
        matched = 0
        for m in msgs:
            d = js.get(round(m.header.stamp.to_sec(), 6))
            if d is None:
                continue
            matched += 1
            typed = to_status(m)
            for f in FIELDS:
                want = d.get(f.key)
                if f.name == "e_upper" or (f.kind in ("uint32", "bool") and want is None):
                    continue
                if f.kind == "float64" and want is not None:
                    self.assertAlmostEqual(typed[f.key], float(want), places=9, msg=f.name)
                elif f.kind == "string" and want is None:
                    continue
                elif f.name == "reason" and not want:
                    continue
                else:
                    self.assertEqual(typed[f.key], want, f.name)
        print(f"MEASURED {matched} typed statuses matched with their JSON", flush=True)
        self.assertGreaterEqual(matched, p["min_matched"])

    def check_estimator(self, running):
        p = self.p
        for m in running:
            self.assertEqual(m.estimator, self.estimator)
            sig = (m.sigma_x_m, m.sigma_y_m, m.sigma_theta_rad, m.cov_xy_m2)
            self.assertTrue(all(math.isfinite(x) for x in sig), m)
            if not self.estimator:
                self.assertFalse(m.estimator_running or m.has_covariance)
                self.assertEqual(sig, (0.0, 0.0, 0.0, 0.0))
                continue
            self.assertTrue(m.estimator_running and m.has_covariance, m)
            self.assertTrue(min(sig[:3]) > 0.0, m)
            self.assertLessEqual(abs(m.cov_xy_m2), m.sigma_x_m * m.sigma_y_m * (1 + 1e-9))
        for a, b in zip(running, running[1:]):
            self.assertGreaterEqual(b.estimator_fused, a.estimator_fused)
        last = running[-1]
        print(f"MEASURED estimator {last.estimator!r}: 1-sigma x {last.sigma_x_m * 1000:.3f} mm, "
              f"y {last.sigma_y_m * 1000:.3f} mm, theta {last.sigma_theta_rad * 1000:.2f} mrad, "
              f"fused {last.estimator_fused}, rejected_gate {last.estimator_rejected_gate}, "
              f"dropped {last.estimator_dropped}", flush=True)
        if self.estimator:
            self.assertGreater(last.estimator_fused, running[0].estimator_fused)
            self.assertLessEqual(max(last.sigma_x_m, last.sigma_y_m), p["sigma_max_m"], last)
            self.assertLessEqual(last.sigma_theta_rad, p["sigma_theta_max_rad"], last)

    def check_tube(self, running):
        for m in running:
            vals = (m.tube_m, m.tube_probability)
            self.assertTrue(all(math.isfinite(x) for x in vals), m)
            if not self.tube_p:
                self.assertFalse(m.has_tube)
                self.assertEqual(vals, (0.0, 0.0))
                continue
            self.assertTrue(m.has_tube, m)
            self.assertGreater(m.tube_m, 0.0)
            self.assertAlmostEqual(m.tube_probability, self.tube_p, places=12)
        last = running[-1]
        print(f"MEASURED tube: has_tube {last.has_tube}, U_{last.tube_probability:g}"
              f" {last.tube_m * 1000:.2f} mm at t {last.t:.2f} s (e_norm {last.e_norm * 1000:.2f} mm,"
              f" bound {last.bound * 1000:.2f} mm)",
              flush=True)


if __name__ == "__main__":
    rospy.init_node("test_status", anonymous=True)
    rostest.rosrun(PKG, "status", Status, sys.argv)
