#!/usr/bin/env python3
"""The recorder of one run of ``bench/fault_campaign.py``: it records the graph and injects the fault.

``python bench/fault_campaign_worker.py SPEC.json LAUNCH_PID REC.json`` (inside ./rosenv, with
ROS_MASTER_URI naming the run's master; the campaign started the launch): records ``cmd_vel``,
the usable measurement of the mode (the link's delivered poses without the injected bad ones,
the link's heartbeat, the odometry), the executor's ticks and status; injects the fault (this
node publishes the bad poses, the far Path and the simulated clock; kills and SIGSTOPs the
nodes); writes the recording as JSON. The campaign then ends the launch and checks it.
"""
import json
import math
import os
import random
import signal
import sys
import threading
import time
import xmlrpc.client
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "test/rostest"))
sys.path.insert(0, str(ROOT / "bench"))

import rosgraph  # noqa: E402
import rospy  # noqa: E402
from geometry_msgs.msg import PoseStamped, Twist  # noqa: E402
from graph_test_util import CMD_VEL, LINK_ZB, MOCAP_ZB, GraphRecorder, hold, kill_node, wait_until  # noqa: E402
from pose_burst import offer_burst  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import Header  # noqa: E402
from test_pose_gates import _rot_z  # noqa: E402

from trajectory_tracking.nodes.planner import trajectory_to_path  # noqa: E402
from trajectory_tracking.trajectory import Trajectory  # noqa: E402

SIGNAL = {"closed_loop": LINK_ZB, "intermittent": "/link/heartbeat", "open_loop": "/odom"}


class SimClock:
    """Publishes /clock in 5 ms steps at about real time; :meth:`step_back` moves it back."""

    def __init__(self):
        self.pub = rospy.Publisher("/clock", Clock, queue_size=10)
        self.t, self.stop = 1000.0, False
        self.thread = threading.Thread(target=self.run, daemon=True)
        self.thread.start()

    def run(self):
        """The clock thread."""
        while not self.stop:
            self.t += 0.005
            self.pub.publish(Clock(clock=rospy.Time.from_sec(self.t)))
            time.sleep(0.005)

    def step_back(self, s):
        """Step the clock back by ``s`` [s]."""
        self.t -= s


class Run:
    """The recorder/injector node of one run."""

    def __init__(self, spec):
        self.spec, self.rng = spec, random.Random(spec["rng"] + 1)
        self.injected = set()
        self.lock = threading.Lock()
        self.rec = GraphRecorder()
        self.cmd = self.rec.record(CMD_VEL, Twist, queue_size=5000)
        self.ticks = self.rec.record("/executor/tick", Header, queue_size=5000)
        self.mocap = self.rec.record(MOCAP_ZB, PoseStamped)
        self.signals = {"/link/heartbeat": self.rec.record("/link/heartbeat", rospy.AnyMsg),
                        "/odom": self.rec.record("/odom", rospy.AnyMsg, queue_size=2000)}
        self.poses = []
        self.rec.subscribe(LINK_ZB, PoseStamped, self.on_pose, queue_size=2000, tcp_nodelay=True)
        self.pub_zb = rospy.Publisher(LINK_ZB, PoseStamped, queue_size=20000, tcp_nodelay=True)
        self.events = []

    def on_pose(self, t, msg):
        """A delivered pose: usable unless this node injected it."""
        if (msg.header.stamp.secs, msg.header.stamp.nsecs) not in self.injected:
            self.poses.append(t)

    def signal_times(self):
        """Receipt times of the usable measurements of the mode."""
        topic = SIGNAL[self.spec["mode"]]
        if topic == LINK_ZB:
            with self.rec.lock:
                return list(self.poses)
        return [t for t, _ in self.signals[topic].snapshot()]

    def event(self, what):
        """Note what happened, when."""
        self.events.append((time.monotonic(), what))

    # -- injections ------------------------------------------------------------------------
    def fresh_copy(self, src, mark):
        """``src`` stamped now (``mark``: as an injected, unusable pose)."""
        msg = PoseStamped()
        msg.header.frame_id = src.header.frame_id
        msg.pose = src.pose
        msg.header.stamp = rospy.Time.now()
        if mark:
            with self.rec.lock:
                self.injected.add((msg.header.stamp.secs, msg.header.stamp.nsecs))
        return msg

    def bad_pose(self):
        """The latest mocap pose made bad as the kind says (marked injected), or None."""
        kind, detail = self.spec["kind"], self.spec["detail"]
        last = self.mocap.last()
        if last is None:
            return None
        msg = self.fresh_copy(last[1], mark=False)
        msg.pose = PoseStamped().pose
        p, q = last[1].pose.position, last[1].pose.orientation
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = p.x, p.y, p.z
        o = msg.pose.orientation
        o.x, o.y, o.z, o.w = q.x, q.y, q.z, q.w
        if kind == "pose_frame":
            msg.header.frame_id = detail
        elif kind == "pose_far":
            msg.pose.position.x = float(detail)
        elif kind == "pose_flip":
            o.x, o.y, o.z, o.w = _rot_z(q, math.pi)
        elif kind == "pose_other_robot":
            d, a = (float(v) for v in detail.split("@"))
            msg.pose.position.x += d * math.cos(a)
            msg.pose.position.y += d * math.sin(a)
            o.x, o.y, o.z, o.w = _rot_z(q, a)
        with self.rec.lock:
            self.injected.add((msg.header.stamp.secs, msg.header.stamp.nsecs))
        return msg

    def inject_poses(self):
        """Bad poses on the executor's pose topic, ``inject_hz`` for ``inject_s``."""
        sp = self.spec
        t0, n = time.monotonic(), 0
        while time.monotonic() - t0 < sp["inject_s"]:
            msg = self.bad_pose()
            if msg is not None:
                self.pub_zb.publish(msg)
                n += 1
            hold(1.0 / sp["inject_hz"])
        self.event(f"{n} bad poses")

    def inject_burst(self):
        """``burst_n`` fresh copies of the latest pose within 1 s, from 3 publisher processes.

        ``test/rostest/pose_burst.py``; the event says how many were really offered in time.
        """
        n = self.spec["burst_n"]
        _, offered, reports = offer_burst(LINK_ZB, self.mocap.last()[1], n, 1.0, 3)
        self.event(f"burst of {n}: {offered} offered within 1 s by {len(reports)} processes")

    def inject_path_far(self):
        """A Path starting ``far_m`` from the robot, once a pose was accepted."""
        d = self.spec["far_m"]
        ok = wait_until(lambda: self.rec.status().get("poses_accepted", 0) > 0, 60.0, 0.05)
        pub = rospy.Publisher("/trajectory", __import__("nav_msgs.msg").msg.Path, queue_size=1)
        wait_until(lambda: pub.get_num_connections() > 0, 20.0, 0.05)
        far = Trajectory.from_arrays([0.0, 10.0], [[d, 0.0], [d + 0.5, 0.0]])
        pub.publish(trajectory_to_path(far))
        self.event(f"far Path published (poses accepted before: {ok})")

    def node_pid(self, name):
        """The pid of node ``name`` (its XML-RPC getPid)."""
        uri = rosgraph.Master(rospy.get_name()).lookupNode(name)
        code, _, pid = xmlrpc.client.ServerProxy(uri).getPid(rospy.get_name())
        return int(pid) if code == 1 else None

    def inject_node_fault(self):
        """Kill (XML-RPC shutdown, SIGKILL, SIGTERM) or SIGSTOP/SIGCONT the target node."""
        sp = self.spec
        target, how = sp["target"], sp["how"]
        if how == "xmlrpc":
            ok, msg = kill_node(target)
            self.event(f"{target} shutdown via XML-RPC: {ok} {msg}")
            return
        pid = self.node_pid(target)
        if how == "sigstop":
            os.kill(pid, signal.SIGSTOP)
            self.event(f"SIGSTOP {target}")
            try:
                hold(sp["stop_s"])
            finally:
                os.kill(pid, signal.SIGCONT)
            self.event(f"SIGCONT {target}")
        else:
            os.kill(pid, signal.SIGKILL if how == "sigkill" else signal.SIGTERM)
            self.event(f"{how} {target}")

    def inject(self, clock):
        """The run's fault."""
        kind = self.spec["kind"]
        if kind in ("pose_frame", "pose_far", "pose_flip", "pose_other_robot"):
            self.inject_poses()
        elif kind == "pose_burst":
            self.inject_burst()
        elif kind.startswith("kill_") or kind == "sigstop_node":
            self.inject_node_fault()
        elif kind == "clock_back_step" and clock is not None:
            clock.step_back(self.spec["back_s"])
            self.event(f"clock stepped back {self.spec['back_s']:.3f} s")

    def snapshot(self):
        """What the checks need (JSON-able)."""
        cmds = [(t, m.linear.x, m.linear.y, m.linear.z, m.angular.x, m.angular.y, m.angular.z)
                for t, m in self.cmd.snapshot()]
        ticks = sorted(m.stamp.to_sec() for _, m in self.ticks.snapshot())
        with self.rec.lock:
            poses = list(self.poses)
        odom = [t for t, _ in self.signals["/odom"].snapshot()]
        return {"cmds": cmds, "signals": self.signal_times(), "poses": poses, "odom": odom, "ticks": ticks,
                "status": self.rec.status(), "events": self.events}


def launch_alive(pid):
    """Whether roslaunch (``pid``, the campaign's child) still runs (not gone, not a zombie)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False


def node_died(run_dir, node):
    """Whether roslaunch's output says ``node`` died."""
    try:
        text = (run_dir / "launch.log").read_text(errors="replace")
    except OSError:
        return False
    return f"/scripts/{node} __name" in text and "process has died" in text


def record(spec, pid, run_dir):
    """Waits for the master, records, injects; returns the snapshot (or an error string)."""
    if not wait_until(lambda: rosgraph.is_master_online() or not launch_alive(pid), 60.0, 0.2):
        return "the master did not come up"
    rospy.init_node("fault_campaign", disable_signals=True)
    run = Run(spec)
    clock = SimClock() if spec.get("sim_time") else None
    t_start = time.monotonic()
    if spec["expect"] == "refuse":  # until the refusing node is gone (a loaded host: up to a minute)
        wait_until(lambda: not launch_alive(pid) or node_died(run_dir, spec["node"]), 60.0, 0.2)
        hold(1.0)
    elif spec["expect"] == "stopped":
        run.inject_path_far()
        hold(spec["run_s"] - spec["inject_at_s"])
    elif spec.get("never_used"):  # the fault is in the launch: no command may move the robot
        if not wait_until(lambda: run.rec.status().get("poses_received", 0) > 0, 40.0, 0.05):
            run.event("no pose received")
        hold(spec["run_s"])
    else:
        first = wait_until(lambda: run.cmd.first(lambda _t, m: m.linear.x != 0.0 or m.angular.z != 0.0),
                           40.0, 0.05)
        if first is None:
            run.event("never tracked")
        else:
            hold(spec["inject_at_s"], since=first)
            run.event("inject")
            run.inject(clock)
            hold(spec["run_s"], since=first)
    if clock is not None:
        clock.stop = True
    out = run.snapshot()
    out["wall_s"] = time.monotonic() - t_start
    return out


def main(argv=None):
    """``SPEC.json LAUNCH_PID OUT.json``: record the run of the launch ``LAUNCH_PID``, write the recording."""
    argv = sys.argv[1:] if argv is None else argv
    spec = json.loads(Path(argv[0]).read_text())
    try:
        rec = record(spec, int(argv[1]), Path(spec["dir"]))
    except Exception as exc:  # a broken run is reported, never hidden
        rec = f"recorder error: {type(exc).__name__}: {exc}"
    Path(argv[2]).write_text(json.dumps(rec))
    rospy.signal_shutdown("done")
    return 0


if __name__ == "__main__":
    sys.exit(main())
