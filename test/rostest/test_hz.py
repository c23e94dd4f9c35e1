#!/usr/bin/env python3
"""rostest (b), with hztest: rates of every topic of the graph in one window, in percent.

Waits (deadline ~wait_s) for the executor to be tracking (a non-zero cmd_vel), then records
for ~duration_s and checks, from receipt times: cmd_vel never above ~cmd_hz by more than
~cmd_tolerance (fraction), and at ~cmd_hz within ~cmd_tolerance once the ticks that the
executor's status says a stall of this host dropped (``loop_dropped_ticks``: a stall longer
than ``catchup_s``; shorter ones are caught up within the rate cap) are counted; the raw
mocap poses (zb, zc) and the link's delivered poses at ~pose_hz within ~pose_tolerance, odom
at ~odom_hz within ~odom_tolerance.
Prints the measured rates and period statistics (MEASURED lines) for the record.
"""
import sys
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import PoseStamped, Twist
from graph_test_util import CMD_VEL, LINK_ZB, MOCAP_ZB, GraphRecorder, hold, percentile, wait_tracking
from nav_msgs.msg import Odometry

PKG = "trajectory_tracking"


def rate_of(items):
    if len(items) < 2:
        return 0.0
    return (len(items) - 1) / (items[-1][0] - items[0][0])


class GraphRates(unittest.TestCase):
    def test_rates(self):
        p = {k: float(rospy.get_param("~" + k, d)) for k, d in [
            ("cmd_hz", 120.0), ("cmd_tolerance", 0.02), ("pose_hz", 10.0), ("pose_tolerance", 0.02),
            ("odom_hz", 100.0), ("odom_tolerance", 0.05), ("duration_s", 8.0), ("wait_s", 20.0)]}
        graph = GraphRecorder(status=True)
        recs = {
            "cmd_vel": (graph.record(CMD_VEL, Twist), p["cmd_hz"], p["cmd_tolerance"]),
            MOCAP_ZB: (graph.record(MOCAP_ZB, PoseStamped), p["pose_hz"], p["pose_tolerance"]),
            "/vrpn_client_node/zc/pose": (graph.record("/vrpn_client_node/zc/pose", PoseStamped),
                                          p["pose_hz"], p["pose_tolerance"]),
            "link/zb/pose": (graph.record(LINK_ZB, PoseStamped), p["pose_hz"], p["pose_tolerance"]),
            "link/zc/pose": (graph.record("/link/zc/pose", PoseStamped), p["pose_hz"], p["pose_tolerance"]),
            "odom": (graph.record("/odom", Odometry), p["odom_hz"], p["odom_tolerance"]),
        }
        ok = wait_tracking(recs["cmd_vel"][0], p["wait_s"]) is not None
        self.assertTrue(ok, f"no non-zero cmd_vel within {p['wait_s']:g} s: executor not tracking")
        dropped0 = graph.status().get("loop_dropped_ticks", 0)
        t0 = time.monotonic()
        hold(p["duration_s"], since=t0)
        t1 = time.monotonic()
        dropped = graph.status().get("loop_dropped_ticks", 0) - dropped0  # the status lags <= 0.1 s
        failures = []
        for name, (rec, hz, tol) in recs.items():
            items = [it for it in rec.snapshot() if t0 <= it[0] <= t1]
            rate = rate_of(items)
            periods = [b[0] - a[0] for a, b in zip(items, items[1:])]
            dev_ms = [abs(d - 1.0 / hz) * 1e3 for d in periods]
            print(f"MEASURED {name}: {rate:.3f} Hz (target {hz:g} +- {100 * tol:g} %, error "
                  f"{100 * (rate - hz) / hz:+.2f} %), n={len(items)}, |period - 1/hz| p50/p99/max "
                  f"{percentile(dev_ms, 50):.3f}/{percentile(dev_ms, 99):.3f}/"
                  f"{max(dev_ms) if dev_ms else float('nan'):.3f} ms", flush=True)
            if name == "cmd_vel":
                # never above the rate; below it only by the ticks the host's stalls swallowed
                counted = rate + dropped / (t1 - t0)
                print(f"MEASURED cmd_vel: ticks dropped after stalls {dropped}, sent + dropped "
                      f"{counted:.3f} per s", flush=True)
                if rate > (1.0 + tol) * hz or abs(counted - hz) > tol * hz:
                    failures.append(f"cmd_vel: {rate:.3f} Hz ({counted:.3f} with the {dropped} ticks stalls "
                                    f"dropped) not within {100 * tol:g} % of {hz:g} Hz")
            elif abs(rate - hz) > tol * hz:
                failures.append(f"{name}: {rate:.3f} Hz not within {100 * tol:g} % of {hz:g} Hz")
        self.assertFalse(failures, "; ".join(failures))


if __name__ == "__main__":
    rospy.init_node("test_hz")
    rostest.rosrun(PKG, "graph_rates", GraphRates, sys.argv)
