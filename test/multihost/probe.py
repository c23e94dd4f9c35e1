#!/usr/bin/env python3
"""A recording node of the multi-host test (test/multihost/run_multihost.sh): one CSV line a message.

Each line starts with the receipt wall time (``time.time()``, one clock for every network
namespace of the machine), so that the driver's own timestamps (the link cut, its restore)
compare with it. Files are line-buffered: the driver polls them while the node runs.

    probe.py --odom FILE --cmd FILE      # on the robot's host: robot_sim's odom and the cmd_vel it receives
    probe.py --status FILE [--pose FILE --cmd FILE]
                                         # on the PC: the executor's typed status, the poses the
                                         # link delivers to it and the cmd_vel it sends

Columns: odom ``t,v,w`` (the twist robot_sim reports), cmd ``t,v,w``, status ``t,state,e_norm,tau``,
pose ``t,stamp`` (the PoseStamped's header stamp, the mocap's time).
"""
import argparse
import time

import rospy
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Odometry
from trajectory_tracking.msg import TrackingStatus


def _writer(path):
    """A line-buffered file, open for the node's life."""
    return open(path, "w", buffering=1)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--odom", help="CSV of /odom (t, v, w)")
    ap.add_argument("--cmd", help="CSV of /cmd_vel (t, v, w)")
    ap.add_argument("--status", help="CSV of /executor/status (t, state, e_norm, tau)")
    ap.add_argument("--pose", help="CSV of /link/zb/pose, the executor's poses (t, stamp)")
    ap.add_argument("--name", default="multihost_probe")
    args = ap.parse_args(rospy.myargv()[1:])
    rospy.init_node(args.name, disable_signals=False)
    files = []
    if args.odom:
        fo = _writer(args.odom)
        files.append(fo)
        rospy.Subscriber("/odom", Odometry, lambda m: fo.write(
            f"{time.time():.6f},{m.twist.twist.linear.x:.6g},{m.twist.twist.angular.z:.6g}\n"),
            queue_size=200, tcp_nodelay=True)
    if args.cmd:
        fc = _writer(args.cmd)
        files.append(fc)
        rospy.Subscriber("/cmd_vel", Twist, lambda m: fc.write(
            f"{time.time():.6f},{m.linear.x:.6g},{m.angular.z:.6g}\n"), queue_size=200, tcp_nodelay=True)
    if args.status:
        fs = _writer(args.status)
        files.append(fs)
        rospy.Subscriber("/executor/status", TrackingStatus, lambda m: fs.write(
            f"{time.time():.6f},{m.state},{m.e_norm:.6g},{m.t:.6g}\n"), queue_size=50, tcp_nodelay=True)
    if args.pose:
        fp = _writer(args.pose)
        files.append(fp)
        rospy.Subscriber("/link/zb/pose", PoseStamped, lambda m: fp.write(
            f"{time.time():.6f},{m.header.stamp.to_sec():.6f}\n"), queue_size=50, tcp_nodelay=True)
    rospy.spin()
    for f in files:
        f.close()


if __name__ == "__main__":
    main()
