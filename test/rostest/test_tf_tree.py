#!/usr/bin/env python3
"""rostest: the TF tree of the simulated graph, as ``tf2_tools``' view_frames.py sees it.

A ``tf2_ros.Buffer`` fed by a ``TransformListener`` (what view_frames reads through its
``all_frames_as_yaml``): waits (deadline ~wait_s) until every edge resolves, then checks
1. the parents: odom <- world, base_footprint <- odom, base_link <- base_footprint (REP 105),
   zb <- world, zc <- world (vrpn_client_ros' broadcast_tf), and the chain world -> base_link;
2. base_footprint -> base_link is (0, 0, ~base_link_z_m) with no rotation;
3. zb in zc's frame (one mocap frame, noise off) is (~l_m, 0, 0): zb is l ahead along the heading;
4. zb agrees with the ground truth's base point (world -> base_footprint, plus l along its
   heading) within ~ground_truth_tol_m at zb's stamp;
5. world -> zb and odom -> base_footprint are updated (rate >= ~min_rate_hz over 1 s), not latched once.
Prints MEASURED lines.
"""
import math
import sys
import time
import unittest

import rospy
import rostest
import tf2_ros
import yaml
from graph_test_util import wait_until

PKG = "trajectory_tracking"
EDGES = [("world", "odom"), ("odom", "base_footprint"), ("base_footprint", "base_link"),
         ("world", "zb"), ("world", "zc")]


def _yaw(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


class TfTree(unittest.TestCase):
    def setUp(self):
        self.p = {k: float(rospy.get_param("~" + k, d)) for k, d in [
            ("wait_s", 25.0), ("l_m", 0.0476), ("base_link_z_m", 0.010), ("geometry_tol_m", 1e-6),
            ("ground_truth_tol_m", 0.005), ("min_rate_hz", 5.0)]}
        self.buf = tf2_ros.Buffer(cache_time=rospy.Duration(10.0))
        self.listener = tf2_ros.TransformListener(self.buf)

    def resolves(self, parent, child):
        return self.buf.can_transform(parent, child, rospy.Time(0))

    def test_tree(self):
        p, buf = self.p, self.buf
        ok = wait_until(lambda: all(self.resolves(a, b) for a, b in EDGES), p["wait_s"], 0.1)
        missing = [f"{a} -> {b}" for a, b in EDGES if not self.resolves(a, b)]
        self.assertTrue(ok, f"TF edges that do not resolve after {p['wait_s']} s: {missing}; "
                            f"frames: {buf.all_frames_as_string()}")
        # 1. parents, as view_frames draws them
        frames = yaml.safe_load(buf.all_frames_as_yaml()) or {}
        parents = {name: f.get("parent") for name, f in frames.items()}
        print(f"MEASURED tf_tree parents {sorted(parents.items())}", flush=True)
        for parent, child in EDGES:
            self.assertEqual(parents.get(child), parent, f"{child}'s parent is {parents.get(child)!r}")
        self.assertTrue(self.resolves("world", "base_link"), "world -> base_link does not resolve")
        # 2. base_link above base_footprint
        t = buf.lookup_transform("base_footprint", "base_link", rospy.Time(0)).transform
        print(f"MEASURED tf_tree base_link in base_footprint ({t.translation.x:.4f}, {t.translation.y:.4f}, "
              f"{t.translation.z:.4f}) m", flush=True)
        self.assertAlmostEqual(t.translation.x, 0.0, delta=1e-9)
        self.assertAlmostEqual(t.translation.y, 0.0, delta=1e-9)
        self.assertAlmostEqual(t.translation.z, p["base_link_z_m"], delta=1e-9)
        self.assertAlmostEqual(abs(t.rotation.w), 1.0, delta=1e-9)
        # 3. zb ahead of zc by l along the heading (one mocap frame: both at the same stamp)
        z = buf.lookup_transform("zc", "zb", rospy.Time(0)).transform.translation
        print(f"MEASURED tf_tree zb in zc ({z.x:.6f}, {z.y:.6f}, {z.z:.6f}) m, l = {p['l_m']} m", flush=True)
        self.assertAlmostEqual(z.x, p["l_m"], delta=p["geometry_tol_m"])
        self.assertAlmostEqual(z.y, 0.0, delta=p["geometry_tol_m"])
        self.assertAlmostEqual(z.z, 0.0, delta=p["geometry_tol_m"])
        # 4. zb where the ground truth's base point is, at zb's stamp
        zb = buf.lookup_transform("world", "zb", rospy.Time(0))
        wait_until(lambda: buf.can_transform("world", "base_footprint", zb.header.stamp), 2.0, 0.05)
        gt = buf.lookup_transform("world", "base_footprint", zb.header.stamp).transform
        th = _yaw(gt.rotation)
        bx, by = gt.translation.x + p["l_m"] * math.cos(th), gt.translation.y + p["l_m"] * math.sin(th)
        d = math.hypot(zb.transform.translation.x - bx, zb.transform.translation.y - by)
        print(f"MEASURED tf_tree |zb - ground-truth base point| = {d * 1e3:.3f} mm", flush=True)
        self.assertLess(d, p["ground_truth_tol_m"])
        # 5. the moving edges are updated
        for parent, child in (("world", "zb"), ("odom", "base_footprint")):
            updates = self.count_updates(parent, child, 1.0)
            print(f"MEASURED tf_tree {parent} to {child}: {updates} new stamps in 1 s", flush=True)
            self.assertGreaterEqual(updates, p["min_rate_hz"], f"{parent} -> {child} is not updated")

    def count_updates(self, parent, child, duration_s):
        """New stamps of the latest ``parent -> child`` seen during ``duration_s`` (polled every 10 ms)."""
        seen = [0, self.buf.lookup_transform(parent, child, rospy.Time(0)).header.stamp]
        t0 = time.monotonic()

        def done():
            s = self.buf.lookup_transform(parent, child, rospy.Time(0)).header.stamp
            if s != seen[1]:
                seen[0], seen[1] = seen[0] + 1, s
            return time.monotonic() - t0 >= duration_s

        wait_until(done, duration_s + 1.0, 0.01)
        return seen[0]

if __name__ == "__main__":
    rospy.init_node("test_tf_tree")
    rostest.rosrun(PKG, "tf_tree", TfTree, sys.argv)
