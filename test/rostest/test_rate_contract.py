#!/usr/bin/env python3
"""rostest: the command rate follows its own clock, never the pose rate (the rate contract).

1. Waits (deadline ~wait_s) for the executor to be tracking under the 240 Hz mocap of the
   launch, then records ~duration_s: every 1 s window holds at most floor((1 + ~max_share)
   ~cmd_hz) ticks; the rate of the cmd_vel received is at most ~cmd_hz (1 + ~rate_tolerance),
   and with the ticks the status says were dropped after stalls (``loop_dropped_ticks``: a
   loaded host's) at least ~cmd_hz (1 - ~rate_tolerance).
2. Offers ~burst_poses fresh poses within ~burst_s on the executor's pose topic (copies of
   the latest delivered pose, stamped at their due times, so that every gate takes them) from
   ~burst_publishers processes (``pose_burst.py``: one Python publisher manages 2,000-5,000 a
   second); asserts that they really wrote at least ~burst_poses within ~burst_s (the offered
   count), records ~after_s more: the executor accepted at least ~min_accepted of them (its
   status) and every 1 s window over the burst still holds at most floor((1 + ~max_share)
   ~cmd_hz) ticks.

The ticks are counted on the executor's own stamps (``/executor/tick``, one per ``cmd_vel``),
so the test's receipt times (which a host freeze bunches) do not count; a stamp is the clock
read inside the tick, up to ~stamp_jitter_s after the tick's time the cap is kept on, so the
windows are ``1 s - ~stamp_jitter_s`` long. The cmd_vel receipt counts are printed too.
Prints MEASURED lines.
"""
import math
import sys
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import PoseStamped, Twist
from graph_test_util import CMD_VEL, LINK_ZB, GraphRecorder, hold, wait_tracking
from pose_burst import offer_burst
from std_msgs.msg import Header

PKG = "trajectory_tracking"


def max_in_window(times, window_s):
    """The most of ``times`` (sorted) in any half-open window ``[s, s + window_s)``."""
    best, j = 0, 0
    for i, t in enumerate(times):
        while j < len(times) and times[j] < t + window_s:
            j += 1
        best = max(best, j - i)
    return best


class RateContract(unittest.TestCase):
    def test_rate_contract(self):
        p = {k: float(rospy.get_param("~" + k, d)) for k, d in [
            ("cmd_hz", 120.0), ("max_share", 0.01), ("rate_tolerance", 0.01), ("duration_s", 10.0),
            ("burst_poses", 10000), ("burst_s", 1.0), ("burst_publishers", 3), ("after_s", 2.0),
            ("min_accepted", 1000), ("stamp_jitter_s", 0.005), ("wait_s", 20.0)]}
        window = 1.0 - p["stamp_jitter_s"]
        limit = math.floor((1.0 + p["max_share"]) * p["cmd_hz"] + 1e-9)
        graph = GraphRecorder()
        cmd = graph.record(CMD_VEL, Twist)
        ticks = graph.record("/executor/tick", Header)
        delivered = graph.record(LINK_ZB, PoseStamped)
        self.assertIsNotNone(wait_tracking(cmd, p["wait_s"]), "executor not tracking")

        def stamps(t0, t1):
            return sorted(m.stamp.to_sec() for _, m in ticks.snapshot() if t0 <= m.stamp.to_sec() < t1)

        def receipts(t0, t1):
            return [t for t, _ in cmd.snapshot() if t0 <= t < t1]

        # 1. the 240 Hz mocap
        dropped0 = graph.status().get("loop_dropped_ticks", 0)
        w0 = rospy.get_time()
        m0 = time.monotonic()
        hold(p["duration_s"], since=m0)
        w1 = rospy.get_time()
        dropped = graph.status().get("loop_dropped_ticks", 0) - dropped0  # the status lags <= 0.1 s
        st = stamps(w0, w1)
        rc = receipts(m0, time.monotonic())
        rate = (len(rc) - 1) / (rc[-1] - rc[0])  # /executor/tick may lose messages, cmd_vel is the rate
        worst = max_in_window(st, window)
        poses = [t for t, _ in delivered.snapshot() if m0 <= t]
        err = 100 * (rate - p["cmd_hz"]) / p["cmd_hz"]
        sent_or_dropped = rate + dropped / p["duration_s"]
        print(f"MEASURED 240 Hz mocap: poses delivered {len(poses) / p['duration_s']:.1f} Hz, ticks "
              f"{rate:.3f} Hz (target {p['cmd_hz']:g}, error {err:+.2f} %), "
              f"worst 1 s window {worst} ticks (limit {limit}) of {len(st)} stamps, cmd_vel receipts "
              f"{max_in_window(rc, 1.0)} in their worst 1 s; ticks dropped after stalls {dropped} "
              f"(sent + dropped {sent_or_dropped:.2f} per s)", flush=True)
        self.assertLessEqual(worst, limit)
        self.assertLessEqual(rate, (1.0 + p["rate_tolerance"]) * p["cmd_hz"])
        # below the rate only by the ticks the host's stalls swallowed (counted, not sent)
        self.assertGreaterEqual(sent_or_dropped, (1.0 - p["rate_tolerance"]) * p["cmd_hz"])

        # 2. the burst
        last = delivered.last()
        self.assertIsNotNone(last, "no pose delivered")
        base = last[1]
        accepted0 = graph.status().get("poses_accepted", 0)
        n = int(p["burst_poses"])
        pulls0 = graph.status().get("pull_ins", 0)
        start, offered, reports = offer_burst(LINK_ZB, base, n, p["burst_s"], int(p["burst_publishers"]))
        hold(p["after_s"])
        status = graph.status()
        accepted = status.get("poses_accepted", 0) - accepted0
        st = stamps(start - 1.0, rospy.get_time())
        worst = max_in_window(st, window)
        per = [(r.get("offered"), r.get("written"), r.get("connected")) for r in reports]
        rc_worst = max_in_window(receipts(time.monotonic() - 30.0, time.monotonic()), 1.0)
        print(f"MEASURED burst: {offered} poses offered within {p['burst_s']:g} s (asked {n}) by "
              f"{len(reports)} processes {per} (offered, written, connected), {accepted} accepted by the "
              f"executor (mocap's included), worst window {worst} ticks (limit {limit}), cmd_vel receipts "
              f"{rc_worst} in their worst 1 s, "
              f"pull_ins {status.get('pull_ins', 0) - pulls0}, loop_caught_up_ticks "
              f"{status.get('loop_caught_up_ticks')}, loop_dropped_ticks {status.get('loop_dropped_ticks')}",
              flush=True)
        self.assertGreaterEqual(offered, n, "the burst did not offer its poses in time")
        self.assertGreaterEqual(accepted, p["min_accepted"], "the burst did not reach the executor")
        self.assertLessEqual(worst, limit)


if __name__ == "__main__":
    rospy.init_node("test_rate_contract")
    rostest.rosrun(PKG, "rate_contract", RateContract, sys.argv)
