#!/usr/bin/env python3
"""rostest: the command rate follows its own clock, never the pose rate (the rate contract).

1. Waits (deadline ~wait_s) for the executor to be tracking under the 240 Hz mocap of the
   launch, then records ~duration_s: every 1 s window holds at most floor((1 + ~max_share)
   ~cmd_hz) ticks; the rate of the cmd_vel received is at most ~cmd_hz (1 + ~rate_tolerance),
   and with the ticks the status says were dropped after stalls (``loop_dropped_ticks``: a
   loaded host's) at least ~cmd_hz (1 - ~rate_tolerance).
2. Publishes ~burst_poses fresh poses within ~burst_s on the executor's pose topic (copies of
   the latest delivered pose, stamped now, so that every gate takes them), and records ~after_s
   more: the executor accepted at least ~min_accepted of them (its status) and every 1 s window
   over the burst still holds at most floor((1 + ~max_share) ~cmd_hz) ticks.

The ticks are counted on the executor's own stamps (``/executor/tick``, one per ``cmd_vel``),
so the test's receipt times (which a host freeze bunches) do not count; the cmd_vel receipt
counts are printed too. Prints MEASURED lines.
"""
import math
import sys
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import PoseStamped, Twist
from graph_test_util import CMD_VEL, LINK_ZB, GraphRecorder, hold, wait_tracking
from std_msgs.msg import Header

PKG = "trajectory_tracking"


def max_in_window(times, window_s=1.0):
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
            ("burst_poses", 10000), ("burst_s", 1.0), ("after_s", 2.0), ("min_accepted", 1000),
            ("wait_s", 20.0)]}
        limit = math.floor((1.0 + p["max_share"]) * p["cmd_hz"] + 1e-9)
        graph = GraphRecorder()
        cmd = graph.record(CMD_VEL, Twist)
        ticks = graph.record("/executor/tick", Header)
        delivered = graph.record(LINK_ZB, PoseStamped)
        pub = rospy.Publisher(LINK_ZB, PoseStamped, queue_size=100, tcp_nodelay=True)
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
        worst = max_in_window(st)
        poses = [t for t, _ in delivered.snapshot() if m0 <= t]
        err = 100 * (rate - p["cmd_hz"]) / p["cmd_hz"]
        sent_or_dropped = rate + dropped / p["duration_s"]
        print(f"MEASURED 240 Hz mocap: poses delivered {len(poses) / p['duration_s']:.1f} Hz, ticks "
              f"{rate:.3f} Hz (target {p['cmd_hz']:g}, error {err:+.2f} %), "
              f"worst 1 s window {worst} ticks (limit {limit}) of {len(st)} stamps, cmd_vel receipts "
              f"{max_in_window(rc)} in their worst window; ticks dropped after stalls {dropped} "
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
        b0 = rospy.get_time()
        bm0 = time.monotonic()
        for k in range(n):
            due = bm0 + k * p["burst_s"] / n
            while time.monotonic() < due:
                pass  # pacing to a deadline within a 100 us step: a sleep is too coarse
            msg = PoseStamped()
            msg.header.frame_id = base.header.frame_id
            msg.header.stamp = rospy.Time.now()
            msg.pose = base.pose
            pub.publish(msg)
        burst_took = time.monotonic() - bm0
        hold(p["after_s"])
        b1 = rospy.get_time()
        status = graph.status()
        accepted = status.get("poses_accepted", 0) - accepted0
        st = stamps(b0 - 1.0, b1)
        worst = max_in_window(st)
        print(f"MEASURED burst: {n} poses published in {burst_took:.3f} s, {accepted} accepted by the "
              f"executor (mocap's included), worst 1 s window {worst} ticks (limit {limit}), cmd_vel "
              f"receipts {max_in_window(receipts(bm0 - 1.0, time.monotonic()))} in their worst window, "
              f"status pull_ins {status.get('pull_ins')}, loop_resyncs {status.get('loop_resyncs')}, "
              f"loop_dropped_ticks {status.get('loop_dropped_ticks')}", flush=True)
        self.assertGreaterEqual(accepted, p["min_accepted"], "the burst did not reach the executor")
        self.assertLessEqual(worst, limit)


if __name__ == "__main__":
    rospy.init_node("test_rate_contract")
    rostest.rosrun(PKG, "rate_contract", RateContract, sys.argv)
