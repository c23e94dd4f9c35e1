#!/usr/bin/env python3
"""rostest: the executor's live intermittent bound against the true error on the raw motion capture.

Records the executor's status (trajectory time τ, ``bound``, ``triggers``) and the raw motion
capture (``/vrpn_client_node/zb/pose``: ground truth plus its noise, no link). Each mocap sample
between two status messages of the same plan (same trigger count) gets the bound interpolated
linearly in τ (the bound is a slow quadratic between triggers); a crossing is a true error above
it by more than ``~tolerance_m`` (the motion capture's noise). Parameters: ~trajectory,
~tolerance_m, ~expect (``hold``: no crossing; ``cross``: at least one, the bound does not hold),
~min_excess_m (``cross``: the worst excess must reach this [m], so the break is well above the
noise), ~time_limit_s.
"""
import bisect
import json
import math
import sys
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import PoseStamped
from graph_test_util import MOCAP_ZB, STATUS, GraphRecorder
from std_msgs.msg import String

from trajectory_tracking.trajectory import load

PKG = "trajectory_tracking"


class IntermittentBound(unittest.TestCase):
    def setUp(self):
        self.rec = GraphRecorder()
        self.mocap = self.rec.record(MOCAP_ZB, PoseStamped, queue_size=20, tcp_nodelay=False)
        self.status = self.rec.record(STATUS, String, queue_size=50, tcp_nodelay=False)

    def test_bound(self):
        traj = load(rospy.get_param("~trajectory"))
        tol = float(rospy.get_param("~tolerance_m", 0.002))
        expect = rospy.get_param("~expect", "hold")
        min_excess = float(rospy.get_param("~min_excess_m", tol))
        limit = float(rospy.get_param("~time_limit_s", 60.0))
        deadline = time.monotonic() + limit
        ok = self.rec.wait_state("finished", deadline)
        self.assertTrue(ok, f"the executor did not finish within {limit:g} s; last {self.rec.status()}")
        st = self.rec.status()
        t0 = st["t_start_ros"]
        rows = []  # (τ, bound, triggers) while running
        for msg in self.status.messages():
            s = json.loads(msg.data)
            if s.get("state") == "running" and s.get("bound") is not None and s.get("t") is not None:
                rows.append((float(s["t"]), float(s["bound"]), int(s["triggers"])))
        rows.sort()
        taus = [r[0] for r in rows]
        checked, crossings, worst = 0, 0, -math.inf
        for m in self.mocap.messages():
            tau = traj.t_start + m.header.stamp.to_sec() - t0
            i = bisect.bisect_right(taus, tau)
            if i == 0 or i >= len(rows):
                continue
            (ta, ba, ka), (tb, bb, kb) = rows[i - 1], rows[i]
            if ka != kb or tb <= ta or tb - ta > 0.25:
                continue  # a trigger in between (the bound jumps) or a gap in the status
            bound = ba + (bb - ba) * (tau - ta) / (tb - ta)
            zr = traj.sample(tau)
            err = math.hypot(zr[0] - m.pose.position.x, zr[1] - m.pose.position.y)
            checked += 1
            worst = max(worst, err - bound)
            crossings += err > bound + tol
        dl = rospy.get_param("/executor/delay_bound_s", 0.0)
        comp = rospy.get_param("/executor/compensate_pose_age", True)
        print(f"MEASURED intermittent bound vs true error: delay_bound_s={dl} compensate_pose_age={comp}"
              f" checked={checked} crossings(>{tol:g} m)={crossings} worst err-bound={worst:.4f} m"
              f" triggers={st['triggers']} lemma9_N={st['lemma9_N']}", flush=True)
        self.assertGreater(checked, 50)
        if expect == "hold":
            self.assertEqual(crossings, 0, f"the true error crossed the bound by up to {worst:.4f} m")
        else:
            self.assertGreater(crossings, 0, f"the bound held (worst {worst:.4f} m): nothing shown")
            self.assertGreaterEqual(worst, min_excess, f"the bound was crossed by {worst:.4f} m only,"
                                    f" under min_excess_m = {min_excess:g} m")


if __name__ == "__main__":
    rospy.init_node("check_intermittent_bound")
    rostest.rosrun(PKG, "intermittent_bound", IntermittentBound, sys.argv)
