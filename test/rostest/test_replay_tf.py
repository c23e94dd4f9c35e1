#!/usr/bin/env python3
"""rostest: a replayed bag gives the whole TF tree (replay.launch, simulated time).

1. Waits (deadline ~wait_s, wall) until the replay's clock has run ~late_s past its first value,
   so the recorded /tf_static message has been played already.
2. Only then starts a tf2 listener (a late subscriber: the static edges must come latched) and
   waits until world -> odom -> base_footprint -> base_link, world -> zb and world -> zc resolve.
Prints MEASURED lines.
"""
import sys
import time
import unittest

import rospy
import rostest
import tf2_ros
from graph_test_util import wait_until
from rosgraph_msgs.msg import Clock

PKG = "trajectory_tracking"
EDGES = [("world", "odom"), ("odom", "base_footprint"), ("base_footprint", "base_link"),
         ("world", "zb"), ("world", "zc"), ("world", "base_link")]


class ReplayTf(unittest.TestCase):
    def test_tree(self):
        wait_s = float(rospy.get_param("~wait_s", 30.0))
        late_s = float(rospy.get_param("~late_s", 1.5))
        clock = {}

        def on_clock(msg):
            t = msg.clock.to_sec()
            clock.setdefault("first", t)
            clock["last"] = t

        sub = rospy.Subscriber("/clock", Clock, on_clock, queue_size=10)
        late = wait_until(lambda: "first" in clock and clock["last"] - clock["first"] >= late_s, wait_s, 0.02)
        self.assertTrue(late, f"the replay's clock did not run {late_s} s within {wait_s} s")
        sub.unregister()
        buf = tf2_ros.Buffer()
        tf2_ros.TransformListener(buf)
        t0 = time.monotonic()
        ok = wait_until(lambda: all(buf.can_transform(a, b, rospy.Time(0)) for a, b in EDGES), wait_s, 0.05)
        missing = [f"{a} -> {b}" for a, b in EDGES if not buf.can_transform(a, b, rospy.Time(0))]
        print(f"MEASURED replay_tf: listener started {clock['last'] - clock['first']:.2f} s of bag time in;"
              f" every edge resolved {time.monotonic() - t0:.2f} s later; missing {missing}", flush=True)
        self.assertTrue(ok, f"edges that do not resolve on replay: {missing}; {buf.all_frames_as_string()}")
        z = buf.lookup_transform("base_footprint", "base_link", rospy.Time(0)).transform.translation
        self.assertAlmostEqual(z.z, 0.010, delta=1e-9)


if __name__ == "__main__":
    rospy.init_node("test_replay_tf")
    rostest.rosrun(PKG, "replay_tf", ReplayTf, sys.argv)
