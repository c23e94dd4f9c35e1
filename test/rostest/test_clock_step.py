#!/usr/bin/env python3
"""rostest: a small backward step of simulated time holds the executor's reference; a large one resets.

Runs under /use_sim_time; this node publishes /clock in 5 ms steps at about real time. Once the
executor tracks (state ``running``, trajectory time ``t`` past ~run_before_s) the clock steps back
by ~back_small_s: the status must show a hold (``clock_holds`` >= 1), no reset (``time_resets``
still 0), the state ``running`` and ``t`` going on from where it was (not from 0); every
``cmd_vel`` received while the clock is behind its old time (after ~latency_s, the commands
computed before the step being still on their way) and before the executor's last tick before
the step (the hold ends when the clock passes that tick's time) is zero. Then a step of ~back_large_s must
reset as before (``time_resets`` >= 1, zero velocity).
"""
import sys
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import Twist
from graph_test_util import GraphRecorder
from rosgraph_msgs.msg import Clock

PKG = "trajectory_tracking"


class ClockStep(unittest.TestCase):
    def setUp(self):
        self.rec = GraphRecorder(clock=rospy.get_time)
        self.cmd = self.rec.record("/cmd_vel", Twist, queue_size=1000)
        self.clock = rospy.Publisher("/clock", Clock, queue_size=10)
        self.t = 1000.0

    def run_clock(self, sim_s, until=None, dt=0.005):
        """Advance the clock ``sim_s`` (or until ``until()``), at about real time; a wall deadline."""
        deadline = time.monotonic() + 4.0 * sim_s + 10.0
        end = self.t + sim_s
        while self.t < end and time.monotonic() < deadline and not rospy.is_shutdown():
            self.t += dt
            self.clock.publish(Clock(clock=rospy.Time.from_sec(self.t)))
            time.sleep(dt)
            if until is not None and until():
                return True
        return until is None

    def test_small_step_holds_large_step_resets(self):
        back_small = float(rospy.get_param("~back_small_s", 0.05))
        back_large = float(rospy.get_param("~back_large_s", 0.5))
        before_s = float(rospy.get_param("~run_before_s", 3.0))
        after_s = float(rospy.get_param("~run_after_s", 2.0))
        min_progress = float(rospy.get_param("~min_progress_s", 1.0))
        latency = float(rospy.get_param("~latency_s", 0.02))
        st = self.rec.status
        self.assertTrue(self.run_clock(60.0, until=lambda: st().get("state") == "running"),
                        f"the executor never ran under sim time: {st().get('reason')}")
        self.run_clock(before_s)
        tau0 = st().get("t") or 0.0
        t_old = self.t
        n0 = self.cmd.count()
        self.t -= back_small  # the small step back
        self.run_clock(back_small)  # back to the old time: the hold
        # received while the clock was behind its old time, after the last command computed
        # before the step had arrived (latency_s of simulated time = about as much wall time)
        # and before the executor's last tick before the step (up to one period before t_old)
        held = [m for t, m in self.cmd.snapshot()[n0:]
                if t_old - back_small + latency < t < t_old - 1.0 / 120.0 - 3e-3]
        self.run_clock(after_s)
        s = st()
        print(f"MEASURED clock step {back_small:g} s: t {tau0:.2f} -> {s.get('t')}, clock_holds"
              f" {s.get('clock_holds')}, time_resets {s.get('time_resets')}, state {s.get('state')},"
              f" {len(held)} commands while held", flush=True)
        self.assertEqual(s.get("time_resets"), 0, f"a {back_small} s step reset the run: {s.get('reason')}")
        self.assertGreaterEqual(s.get("clock_holds") or 0, 1, "no hold counted")
        self.assertEqual(s.get("state"), "running")
        self.assertGreater(s.get("t") or 0.0, tau0 + min_progress, "the trajectory time did not go on")
        self.assertTrue(all(m.linear.x == 0.0 and m.angular.z == 0.0 for m in held),
                        "a non-zero command while the clock was behind its old time")
        self.t -= back_large  # the large step back: reset, as before
        ok = self.run_clock(5.0, until=lambda: (st().get("time_resets") or 0) >= 1)
        s = st()
        print(f"MEASURED clock step {back_large:g} s: time_resets {s.get('time_resets')}, state"
              f" {s.get('state')}, reason {s.get('reason')}", flush=True)
        self.assertTrue(ok, f"a {back_large} s step did not reset: {s}")


if __name__ == "__main__":
    rospy.init_node("test_clock_step")
    rostest.rosrun(PKG, "clock_step", ClockStep, sys.argv)
