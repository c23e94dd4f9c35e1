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
import math
import sys
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import PoseStamped
from graph_test_util import MOCAP_ZB, GraphRecorder, hold
from std_msgs.msg import UInt32

from trajectory_tracking.trajectory import load

PKG = "trajectory_tracking"
TRANSMISSIONS = "/link/transmissions"


class Intermittent(unittest.TestCase):
    def setUp(self):
        self.rec = GraphRecorder()
        self.mocap = self.rec.record(MOCAP_ZB, PoseStamped, queue_size=20, tcp_nodelay=False)
        self.rec.keep_latest(TRANSMISSIONS, UInt32, lambda msg: int(msg.data))

    def test_intermittent(self):
        traj = load(rospy.get_param("~trajectory"))
        eps = float(rospy.get_param("~epsilon_m", 0.03))
        tol = float(rospy.get_param("~tolerance_m", 0.003))
        stream_hz = float(rospy.get_param("~stream_hz", 10.0))
        limit = float(rospy.get_param("~time_limit_s", 60.0))
        max_fraction = float(rospy.get_param("~max_fraction", 0.5))
        deadline = time.monotonic() + limit
        rec = self.rec
        ok = rec.wait_state("finished", deadline)
        self.assertTrue(ok, f"the executor did not finish within {limit:g} s; last status {rec.status()}")
        hold(1.2)  # the link republishes its (latched) count at 1 Hz
        st = rec.status()
        samples = [(m.header.stamp.to_sec(), m.pose.position.x, m.pose.position.y)
                   for m in self.mocap.messages()]
        tx = rec.latest(TRANSMISSIONS)
        self.assertEqual(st["controller"], "intermittent")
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
