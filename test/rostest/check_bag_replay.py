#!/usr/bin/env python3
"""rostest: a regression bag played into the executor under simulated time, commands compared.

``bag_replay.test`` starts the executor (``/use_sim_time``; its 120 Hz loop on ROS time) and
``rosbag play --clock --hz=1000 -l --pause`` of the bag's delivered motion-capture topics
(``/link/zb/pose``, ``/link/zc/pose``) only. This node:

0. resumes the paused playback once ``rosbag play`` (``~bag_node``) is connected to it and to
   the executor (so a slow start-up cannot let the recorded start pass), with the start
   service's connection already open;

1. reads the recorded commands with rosbags (``trajectory_tracking.bagio``): the executor's
   tick times (the stamps of its ``executor/reference``, see ``trajectory_tracking.bag_replay``)
   and the recorded ``cmd_vel``;
2. calls ``executor/start`` when the simulated clock reaches the recorded start minus
   ``~start_lead_s`` (the recorded run was started by the service; the executor starts at its
   next tick, so this lands within about half a tick of the recorded start tick; the bag is
   played at half speed so that the call's latency is small in simulated time), on every loop;
3. records the executor's ``cmd_vel`` with the simulated time of receipt, and detects the
   clock jumping back when the bag loops;
4. after ``~loops`` loops compares each command received while running (from ``~settle_s``
   after the start) with the recorded command in force at the same simulated time.

Asserts, per loop: at least ``~min_fraction`` of the recorded running ticks got a command;
``|Δv|``, ``|Δw|`` at the 95th percentile and at the max (leaving out the ``~max_outliers``
largest, 3: ticks that fall on the other side of a trigger or pose arrival than the recorded
ones) within ``~dv_p95``, ``~dw_p95``, ``~dv_max``, ``~dw_max``; and that the executor
survived every jump back (it keeps publishing, commands zero right after the jump, and tracks
again after the next start).

The executor's ticks under simulated time do not fall at the recorded ticks' phases (the
clock comes in 1 ms steps, the loop is rospy.Rate), the start lands on another tick, and the
pose arrivals move by up to a tick: a recorded and a replayed command a few milliseconds apart
differ by what the command changes in that time, most at the ticks right after a pose. Hence
tolerances in the m/s and 0.1 rad/s range, not the deterministic test's 1e-6
(``test/unit/test_bag_replay.py``).

Parameters (private): ~bag (path), ~bag_node (/bag_play), ~loops (2), ~play_s (bag seconds per
loop, as played), ~settle_s (0.5), ~start_lead_s (0.004), ~max_outliers (3), ~min_fraction (0.8), ~dv_p95,
~dw_p95, ~dv_max, ~dw_max, ~time_limit_s (100).
"""
import math
import sys
import time
import unittest

import numpy as np
import rospy
import rostest
from geometry_msgs.msg import PointStamped, Twist
from graph_test_util import (
    CMD_VEL,
    GraphRecorder,
    connected_service_proxy,
    find_service,
    outbound_connections,
)
from std_srvs.srv import SetBool, Trigger

from trajectory_tracking import bagio
from trajectory_tracking.bag_replay import tick_times

PKG = "trajectory_tracking"

GRACE_S = 0.1
"""Commands received this soon (simulated time) after the clock jumped back may predate the jump."""


class BagReplay(unittest.TestCase):
    def setUp(self):
        self.graph = GraphRecorder(status=False, clock=rospy.get_time)  # receipt times in simulated time
        self.cmds = []  # (loop, sim time, v, w)
        self.loop = 0
        self.last_t = None
        self.jumps = []  # sim time before, after
        self.bag_path = rospy.get_param("~bag")
        bag = bagio.read_bag(self.bag_path)
        ticks, _stamped = tick_times(bag)
        cmd = bag[bagio.CMD_VEL]
        ref = bag[bagio.REFERENCE]
        self.rec_t = ticks
        self.rec_v = cmd["v"]
        self.rec_w = cmd["w"]
        self.t_start = float(ref.stamp[0])  # first running tick of the recorded run
        self.t_end = float(ref.stamp[-1])
        self.bag_start = bag.start
        self.play_s = float(rospy.get_param("~play_s", 12.0))
        self.t_end = min(self.t_end, self.bag_start + self.play_s - 0.2)
        self.loops = int(rospy.get_param("~loops", 2))
        self.settle = float(rospy.get_param("~settle_s", 0.5))
        self.start_lead = float(rospy.get_param("~start_lead_s", 0.004))
        self.stalls = {}  # loop -> (longest poll gap [s, wall], simulated time after it)
        self.starts = {}  # loop -> (sim time of the call, sim time of its return, wall latency [s])
        self.ref_stamps = []  # (loop, stamp [s]) of the executor's reference: its running ticks
        self.start_srv = None
        self.graph.subscribe(CMD_VEL, Twist, self._on_cmd, queue_size=200, tcp_nodelay=True)
        self.graph.subscribe(bagio.REFERENCE, PointStamped,
                             lambda _t, m: self.ref_stamps.append((self.loop, m.header.stamp.to_sec())),
                             queue_size=200, tcp_nodelay=True)

    def _on_cmd(self, t, msg):
        """Under ``self.graph.lock``, like the loop count it reads."""
        self.cmds.append((self.loop, t, msg.linear.x, msg.angular.z))

    def _clock(self):
        """Simulated time, counting loops (the clock jumping back)."""
        t = rospy.get_time()
        with self.graph.lock:
            if self.last_t is not None and t < self.last_t - 1.0:
                self.jumps.append((self.last_t, t))
                self.loop += 1
            self.last_t = t
        return t

    def _resume_playback(self, deadline):
        """Unpause ``rosbag play --pause`` once the graph is connected (the clock is frozen till then).

        The recorded start is half a second into the bag: were the bag played after a fixed
        delay, a test node or executor still starting up (imports, reading the bag, connecting;
        seconds on a loaded host) would miss it and start late, against poses that have moved on.
        """
        node = rospy.get_param("~bag_node", "/bag_play")
        me = rospy.get_name()
        need = {("/clock", me), ("/clock", "/executor"), ("/link/zb/pose", "/executor")}

        def ready():
            return (need <= outbound_connections(node) and rospy.get_time() > 0.0
                    and all(sub.get_num_connections() > 0 for sub in self.graph.subs))

        ok = self.graph.wait_until(ready, deadline, step_s=0.1)
        self.assertTrue(ok, f"graph not connected: {sorted(need - outbound_connections(node))} missing from "
                            f"{node}, or this node's subscriptions unconnected")
        srv = None
        while srv is None and time.monotonic() < deadline and not rospy.is_shutdown():
            srv = find_service(node, "pause_playback")
            time.sleep(0.1)
        self.assertIsNotNone(srv, f"{node} offers no pause_playback service")
        res = rospy.ServiceProxy(srv, SetBool)(False)
        self.assertTrue(res.success, f"{srv}: {res.message}")

    def _start(self, loop):
        """Call executor/start (connected beforehand: one round trip); record when, in sim time."""
        t0, w0 = rospy.get_time(), time.monotonic()
        res = self.start_srv()
        self.starts[loop] = (t0, rospy.get_time(), time.monotonic() - w0)
        return res.success, res.message

    def _first_tick(self, loop):
        """Stamp of the executor's first running tick of ``loop`` (its first reference), or None."""
        with self.graph.lock:
            return next((t for k, t in self.ref_stamps if k == loop), None)

    def test_replay(self):
        limit = float(rospy.get_param("~time_limit_s", 100.0))
        deadline = time.monotonic() + limit
        started = set()
        messages = []
        last_wall = None
        step = 0.0005
        self.start_srv = connected_service_proxy("/executor/start", Trigger)
        self._resume_playback(deadline)
        while time.monotonic() < deadline and not rospy.is_shutdown():
            t = self._clock()
            loop = self.loop
            # the longest this poll was held up beyond its sleep, per loop: a host freeze or a
            # starved process, after which the simulated clock has jumped on
            wall = time.monotonic()
            if last_wall is not None and wall - last_wall - step > self.stalls.get(loop, (0.0, 0.0))[0]:
                self.stalls[loop] = (wall - last_wall - step, t)
            last_wall = wall
            if loop >= self.loops:
                break
            if loop not in started and self.t_start - self.start_lead <= t < self.t_end:
                ok, msg = self._start(loop)
                messages.append((loop, t, ok, msg))
                started.add(loop)
            # poll fast only near the start (the call must land on the recorded start tick);
            # elsewhere the poll only counts the loops (less CPU on a shared host)
            near = loop not in started and self.t_start - 0.3 <= t < self.t_end
            step = 0.0005 if near else 0.01
            time.sleep(step)
        self.assertGreaterEqual(
            self.loop, self.loops, f"the bag did not loop {self.loops} times in {limit} s (loop {self.loop})"
        )
        for loop, _t, ok, msg in messages:
            self.assertTrue(ok, f"loop {loop}: executor/start failed: {msg}")
        with self.graph.lock:
            cmds = list(self.cmds)
        report = []
        for loop in range(self.loops):
            self._check_loop(loop, [c for c in cmds if c[0] == loop], report)
        # the executor survived each jump: it published right after it, zero, then tracked again
        # (commands received within GRACE_S of sim time after the jump may have been sent before it)
        for k, (before, after) in enumerate(self.jumps[: self.loops - 1]):
            after_jump = [c for c in cmds if c[0] == k + 1 and after + GRACE_S <= c[1] < self.t_start - 0.05]
            self.assertTrue(after_jump, f"jump {k + 1} ({before:.2f} -> {after:.2f} s): no cmd_vel after it")
            moving = [c for c in after_jump if c[2] != 0.0 or c[3] != 0.0]
            self.assertFalse(
                moving, f"jump {k + 1} ({before:.3f} -> {after:.3f} s): moving before the start: {moving[:3]}"
            )
        print("bag_replay: " + "; ".join(report), flush=True)

    def _check_loop(self, loop, cmds, report):
        t0 = self.t_start + self.settle
        got = [(t, v, w) for _, t, v, w in cmds if t0 <= t <= self.t_end]
        rec_running = np.sum((self.rec_t >= t0) & (self.rec_t <= self.t_end))
        self.assertGreater(rec_running, 100, "bag: too few recorded running ticks")
        frac = len(got) / float(rec_running)
        report.append(f"loop {loop}: {len(got)} commands ({100 * frac:.0f} % of the recorded ticks)")
        stats = {}
        if got:
            t = np.array([g[0] for g in got])
            # the recorded command in force at each receipt time
            idx = np.clip(np.searchsorted(self.rec_t, t, side="right") - 1, 0, len(self.rec_t) - 1)
            dv = np.abs(np.array([g[1] for g in got]) - self.rec_v[idx])
            dw = np.abs(np.array([g[2] for g in got]) - self.rec_w[idx])
            # max over all but the ~max_outliers largest: a tick that lands on the other side of a
            # trigger or a pose than the recorded one (the phases differ) shows as one big step
            n_out = int(rospy.get_param("~max_outliers", 3))
            stats = {"dv_p95": float(np.percentile(dv, 95)), "dw_p95": float(np.percentile(dw, 95)),
                     "dv_max": float(np.sort(dv)[-1 - n_out]) if dv.size > n_out else float(np.max(dv)),
                     "dw_max": float(np.sort(dw)[-1 - n_out]) if dw.size > n_out else float(np.max(dw))}
            worst = int(np.argmax(dv + dw))
            report[-1] += (", " + ", ".join(f"{k} {v:.2e}" for k, v in stats.items())
                           + f"; worst at {t[worst] - self.t_start:.3f} s after the start: "
                           f"v {got[worst][1]:.4f} (recorded {self.rec_v[idx[worst]]:.4f}), "
                           f"w {got[worst][2]:.4f} (recorded {self.rec_w[idx[worst]]:.4f})")
        if loop in self.stalls:
            gap, t_gap = self.stalls[loop]
            report[-1] += (f"; longest stall of this node {1e3 * gap:.0f} ms, "
                           f"at {t_gap - self.t_start:.3f} s after the start")
        if loop in self.starts:
            # when the start landed against the recorded start tick (simulated time): a late
            # start shifts the reference against the played poses, so every command differs
            t_call, t_ret, wall_s = self.starts[loop]
            first = self._first_tick(loop)
            tick = "no running tick seen" if first is None else \
                f"first running tick {1e3 * (first - self.t_start):+.1f} ms"
            report[-1] += (f"; start called {1e3 * (t_call - self.t_start):+.1f} ms from the recorded "
                           f"start tick, returned {1e3 * (t_ret - t_call):.1f} ms later "
                           f"({1e3 * wall_s:.1f} ms wall), {tick}")
        print("MEASURED bag_replay: " + report[-1], flush=True)
        self.assertGreaterEqual(frac, float(rospy.get_param("~min_fraction", 0.8)),
                                f"loop {loop}: {len(got)} commands for {rec_running} recorded ticks "
                                f"({report[-1]})")
        for key, val in stats.items():
            tol = float(rospy.get_param("~" + key))
            self.assertTrue(math.isfinite(val) and val <= tol,
                            f"loop {loop}: {key} = {val:.3g} > {tol:g} ({report[-1]})")

if __name__ == "__main__":
    rospy.init_node("check_bag_replay")
    rostest.rosrun(PKG, "bag_replay", BagReplay, sys.argv)
