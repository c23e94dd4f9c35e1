#!/usr/bin/env python3
"""rostest (d): intermittent feedback keeps ‖e‖ <= ε after t_N (Lemma 9), with fewer transmissions.

``t_N`` is the executor's ``eps_reached_t_ros`` (status): the first trigger whose measured
‖e(t_k)‖ is under ε, reached after ``triggers_to_eps`` triggers, which Lemma 9 bounds by
``lemma9_N``. The true error is measured on the *raw* motion capture
(``/vrpn_client_node/zb/pose``: ground truth plus its noise, no link) against the reference at
the sample's stamp, ``z_r(stamp − t_start_ros)`` (single-segment trajectory, no stale pose).
Transmissions: the final ``link/transmissions`` count against ``10 Hz × duration``.
Parameters: ~trajectory, ~epsilon_m (0.03), ~tolerance_m (0.003: mocap noise),
~stream_hz (10), ~time_limit_s (60), ~max_fraction (0.5: at most this share of the stream).
"""
import json
import math
import sys
import threading
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import PoseStamped
from std_msgs.msg import String, UInt32

from trajectory_tracking.trajectory import load

PKG = "trajectory_tracking"


class Intermittent(unittest.TestCase):
    def setUp(self):
        self.lock = threading.Lock()
        self.status = None
        self.mocap = []
        self.transmissions = None
        rospy.Subscriber("/executor/status", String, self._on_status, queue_size=10)
        rospy.Subscriber("/vrpn_client_node/zb/pose", PoseStamped, self._on_mocap, queue_size=20)
        rospy.Subscriber("/link/transmissions", UInt32, self._on_tx, queue_size=10)

    def _on_status(self, msg):
        with self.lock:
            self.status = json.loads(msg.data)

    def _on_mocap(self, msg):
        with self.lock:
            self.mocap.append((msg.header.stamp.to_sec(), msg.pose.position.x, msg.pose.position.y))

    def _on_tx(self, msg):
        with self.lock:
            self.transmissions = int(msg.data)

    def _wait(self, cond, deadline):
        while time.monotonic() < deadline and not rospy.is_shutdown():
            with self.lock:
                if cond():
                    return True
            time.sleep(0.05)
        return False

    def test_intermittent(self):
        traj = load(rospy.get_param("~trajectory"))
        eps = float(rospy.get_param("~epsilon_m", 0.03))
        tol = float(rospy.get_param("~tolerance_m", 0.003))
        stream_hz = float(rospy.get_param("~stream_hz", 10.0))
        limit = float(rospy.get_param("~time_limit_s", 60.0))
        max_fraction = float(rospy.get_param("~max_fraction", 0.5))
        deadline = time.monotonic() + limit
        ok = self._wait(lambda: self.status is not None and self.status.get("state") == "finished", deadline)
        self.assertTrue(ok, f"the executor did not finish within {limit:g} s; last status {self.status}")
        time.sleep(1.2)  # the link republishes its (latched) count at 1 Hz
        with self.lock:
            st = dict(self.status)
            samples = list(self.mocap)
            tx = self.transmissions
        self.assertEqual(st["mode"], "intermittent")
        self.assertEqual(st["stale_events"], 0, "stale poses: the reference-time reconstruction is invalid")
        t0 = st["t_start_ros"]
        t_n = st["eps_reached_t_ros"]
        self.assertIsNotNone(t_n, "‖e(t_k)‖ never came under ε")
        self.assertIsNotNone(st["lemma9_N"])
        self.assertLessEqual(st["triggers_to_eps"], st["lemma9_N"], "more triggers than Lemma 9's N")
        t_end = t0 + (traj.t_end - traj.t_start)
        errs = []
        for stamp, x, y in samples:
            if t_n < stamp <= t_end:
                zr = traj.sample(traj.t_start + stamp - t0)
                errs.append(math.hypot(zr[0] - x, zr[1] - y))
        self.assertGreater(len(errs), 10)
        duration = t_end - t0
        stream = stream_hz * duration
        print(f"MEASURED t_N-t0={t_n - t0:.2f}s triggers_to_eps={st['triggers_to_eps']}"
              f" lemma9_N={st['lemma9_N']}"
              f" max_err_after_tN={max(errs):.4f} eps={eps} (+tol {tol}) samples={len(errs)}"
              f" transmissions={tx} stream={stream:.0f} triggers={st['triggers']}", flush=True)
        self.assertLessEqual(max(errs), eps + tol, f"‖e‖ = {max(errs):.4f} m > ε after t_N")
        self.assertIsNotNone(tx, "no link/transmissions received")
        self.assertLess(tx, max_fraction * stream, f"{tx} transmissions vs {stream:.0f} for the 10 Hz stream")


if __name__ == "__main__":
    rospy.init_node("check_intermittent")
    rostest.rosrun(PKG, "intermittent", Intermittent, sys.argv)
