#!/usr/bin/env python3
"""rostest: pose gates and the trajectory gate in the running graph (see pose_gates.test).

1. The executor waits for a trajectory (``~trajectory: ""``). A Path whose start is 1e12 m
   from the robot is published: for ~refused_hold_s every cmd_vel is zero, the state is not
   running, and the executor logs one line naming max_start_error_m and the distance.
2. circle_tb3 is published as a Path (the robot starts 5 cm off it): tracking starts; after
   ~warmup_s, ~bad_poses_per_kind poses of each bad kind are published at ~bad_rate_hz on
   ``/link/zb/pose`` (stamped now, interleaved with the link's): frame_id ``map`` at the robot's
   position, a pose at (1e9, 0) m, the robot's pose with its heading turned by pi.
3. The status counters rejected_frame, rejected_arena, rejected_jump each rise by the number
   sent, less the poses the executor never decided on (its subscriber queue of 1, where a newer pose
   replaces an unread one, and a zb replaced while it waits for its zc): at most the poses seen on
   the topic around the two status readings (widened by the status period, ~status_lag_s) minus
   those the executor accepted or rejected between them; every
   cmd_vel stays within ~v_max_mps / ~w_max_radps; the true error ``‖z_r − z_b‖``
   (executor/reference against the motion capture's ``zb``) stays under ~max_true_error_m from
   the first bad pose to 1 s after the last. Prints MEASURED lines.
"""
import math
import sys
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import PointStamped, PoseStamped, Twist
from graph_test_util import CMD_VEL, LINK_ZB, MOCAP_ZB, GraphRecorder, hold, is_zero_twist, wait_until
from nav_msgs.msg import Path
from rosgraph_msgs.msg import Log

from trajectory_tracking.nodes.planner import trajectory_to_path
from trajectory_tracking.trajectory import Trajectory, load

PKG = "trajectory_tracking"


def _rot_z(q, angle):
    """The quaternion ``q`` turned by ``angle`` about z."""
    c, s = math.cos(angle / 2), math.sin(angle / 2)
    return (q.x * c + q.y * s, q.y * c - q.x * s, q.z * c + q.w * s, q.w * c - q.z * s)


class PoseGates(unittest.TestCase):
    def setUp(self):
        self.p = {k: float(rospy.get_param("~" + k, d)) for k, d in [
            ("wait_s", 20.0), ("refused_hold_s", 2.0), ("warmup_s", 3.0), ("bad_poses_per_kind", 10),
            ("bad_rate_hz", 20.0), ("status_lag_s", 0.15), ("max_true_error_m", 0.05), ("v_max_mps", 0.22),
            ("w_max_radps", 2.84)]}
        self.rec = GraphRecorder()
        self.cmd = self.rec.record(CMD_VEL, Twist, queue_size=5000)
        self.mocap = self.rec.record(MOCAP_ZB, PoseStamped)
        self.delivered = self.rec.record(LINK_ZB, PoseStamped, queue_size=5000)
        self.ref = self.rec.record("/executor/reference", PointStamped)
        self.logs = self.rec.record("/rosout", Log)
        self.pub_path = rospy.Publisher("/trajectory", Path, queue_size=1, latch=False)
        self.pub_zb = rospy.Publisher(LINK_ZB, PoseStamped, queue_size=10)

    def publish_path(self, msg):
        ok = wait_until(lambda: self.pub_path.get_num_connections() > 0, self.p["wait_s"])
        self.assertTrue(ok, "no executor subscribes to /trajectory")
        self.pub_path.publish(msg)

    def true_errors(self, t_a, t_b):
        """‖z_r − z_b‖ for each reference received in [t_a, t_b], against the latest mocap zb."""
        mocap = self.mocap.snapshot()
        out, j = [], 0
        for t, r in self.ref.snapshot():
            if not t_a <= t <= t_b:
                continue
            while j + 1 < len(mocap) and mocap[j + 1][0] <= t:
                j += 1
            if mocap and mocap[j][0] <= t:
                m = mocap[j][1].pose.position
                out.append(math.hypot(r.point.x - m.x, r.point.y - m.y))
        return out

    def test_pose_and_trajectory_gates(self):
        p = self.p
        ok = wait_until(lambda: self.mocap.count() > 5 and self.rec.status().get("poses_accepted", 0) > 5,
                        p["wait_s"])
        self.assertTrue(ok, f"no poses accepted: {self.rec.status()}")
        # -- 1. a far Path is refused
        far = Trajectory.from_arrays([0.0, 10.0], [[1e12, 0.0], [1e12 + 0.5, 0.0]])
        t_far = time.monotonic()
        self.publish_path(trajectory_to_path(far))
        hold(p["refused_hold_s"], since=t_far)
        cmds = [m for t, m in self.cmd.snapshot() if t >= t_far]
        lines = [m.msg for t, m in self.logs.snapshot() if "max_start_error_m" in m.msg]
        print(f"MEASURED far Path: {len(cmds)} cmd_vel in {p['refused_hold_s']:g} s, non-zero "
              f"{sum(not is_zero_twist(m) for m in cmds)}, state {self.rec.status().get('state')}, "
              f"log {lines[:1]}", flush=True)
        self.assertTrue(cmds and all(is_zero_twist(m) for m in cmds), "the far Path moved the robot")
        self.assertNotEqual(self.rec.status().get("state"), "running")
        self.assertEqual(len(lines), 1, "one log line naming max_start_error_m")
        self.assertIn("starts 1e+12 m from the robot", lines[0])
        # -- 2. the real trajectory is taken
        self.publish_path(trajectory_to_path(load("circle_tb3")))
        first = wait_until(lambda: self.cmd.first(lambda t, m: t > t_far and not is_zero_twist(m)),
                           p["wait_s"])
        self.assertIsNotNone(first, f"circle_tb3 as a Path did not start: {self.rec.status()}")
        hold(p["warmup_s"], since=first)
        st0 = self.rec.status()
        m_st0 = time.monotonic()
        # -- 3. bad poses
        n = int(p["bad_poses_per_kind"])
        period = 1.0 / p["bad_rate_hz"]
        t_bad = time.monotonic()
        for kind in ("frame", "arena", "flip"):
            for _ in range(n):
                real = self.mocap.last()[1]
                msg = PoseStamped()
                msg.header.stamp = rospy.Time.now()
                msg.header.frame_id = "map" if kind == "frame" else "world"
                msg.pose.position.x = 1e9 if kind == "arena" else real.pose.position.x
                msg.pose.position.y = real.pose.position.y
                q = real.pose.orientation
                qx, qy, qz, qw = _rot_z(q, math.pi) if kind == "flip" else (q.x, q.y, q.z, q.w)
                msg.pose.orientation.x, msg.pose.orientation.y = qx, qy
                msg.pose.orientation.z, msg.pose.orientation.w = qz, qw
                self.pub_zb.publish(msg)
                hold(period)
        t_end = time.monotonic()
        hold(1.0, since=t_end)
        st = self.rec.status()
        m_st = time.monotonic()
        keys = ("rejected_frame", "rejected_arena", "rejected_jump", "rejected_heading", "poses_accepted",
                "rejected_poses", "poses_received")
        d = {k: st.get(k, 0) - st0.get(k, 0) for k in keys}
        other = {k: st.get(k, 0) - st0.get(k, 0) for k in st if k.startswith("rejected_") and k not in keys
                 and isinstance(st.get(k), int) and st.get(k, 0) != st0.get(k, 0)}
        # an upper bound of the poses the executor never decided on: those on the topic from a
        # status period before the first reading to the second, less those it accepted or rejected
        seen = sum(1 for t, _ in self.delivered.snapshot() if m_st0 - p["status_lag_s"] <= t <= m_st)
        lost = max(0, seen - d["poses_accepted"] - d["rejected_poses"])
        errs = self.true_errors(t_bad, t_end + 1.0)
        before = self.true_errors(first, t_bad)
        cmds = [m for t, m in self.cmd.snapshot() if t >= first]
        vmax = max(abs(m.linear.x) for m in cmds)
        wmax = max(abs(m.angular.z) for m in cmds)
        print(f"MEASURED bad poses: counters {d}; on the topic {seen}, never decided on at most {lost}; "
              f"other rejections {other}; true error max {max(errs):.4f} m during/after "
              f"(before {max(before):.4f} m, {len(errs)} samples); |v| max {vmax:.3f}, |w| max {wmax:.3f}; "
              f"state {st.get('state')}", flush=True)
        self.assertGreaterEqual(d["rejected_frame"], n - lost)
        self.assertGreaterEqual(d["rejected_arena"], n - lost)
        self.assertGreaterEqual(d["rejected_jump"] + d["rejected_heading"], n - lost)
        self.assertGreaterEqual(d["rejected_frame"] + d["rejected_arena"] + d["rejected_jump"]
                                + d["rejected_heading"], 3 * n - lost)
        self.assertLessEqual(vmax, p["v_max_mps"] + 1e-9)
        self.assertLessEqual(wmax, p["w_max_radps"] + 1e-9)
        self.assertTrue(errs, "no reference received during the bad poses")
        self.assertLess(max(errs), p["max_true_error_m"])
        self.assertEqual(st.get("state"), "running")


if __name__ == "__main__":
    rospy.init_node("test_pose_gates")
    rostest.rosrun(PKG, "pose_gates", PoseGates, sys.argv)
