"""The executor node's command loop: one tick per period, in one of three loops (rospy).

Part of the node :mod:`trajectory_tracking.nodes.executor` (a mixin of
:class:`~trajectory_tracking.nodes.executor.ExecutorNode`). :meth:`CommandLoop.tick` computes a
command under the node's lock and publishes it (then the request, reference, status, markers);
``~loop`` chooses how ticks are timed: ``monotonic`` (absolute wall-clock deadlines, phase lock,
pull-ins, catch-up: :mod:`trajectory_tracking.tick_schedule`), ``rate`` (``rospy.Rate``, simulated
time) or ``timer`` (``rospy.Timer``). The end of a run is handed to a thread
(:class:`~trajectory_tracking.nodes.executor_end.RunEnd`): the loop keeps publishing zeros.
"""

from __future__ import annotations

import threading
import time
from typing import Any

import rospy
from geometry_msgs.msg import PointStamped
from std_msgs.msg import Header

from trajectory_tracking.nodes.executor_publish import _due, _twist


class CommandLoop:
    """The tick and the loops (attributes: those of ``ExecutorNode``)."""

    lock: Any
    pub_lock: Any
    ex: Any
    params: Any
    done: threading.Event
    wake: threading.Event

    def tick(self) -> None:
        """One command: compute, publish cmd_vel (and the request, status, reference, markers)."""
        mono = time.monotonic()
        if self.last_tick_mono is not None:
            self.period_stats.add(mono - self.last_tick_mono)
        else:
            self.t_first_mono = mono
        self.last_tick_mono = mono
        self.n_ticks += 1
        with self.lock:
            now = rospy.get_time()
            if self.reconf is not None:  # live tuning: a change is applied here, between two ticks
                self.reconf.apply_pending(now)
            cmd = self.ex.command(now)
            self.used_seq = self.pose_seq
            epoch = self.run_epoch
        with self.pub_lock:
            if self.stopping:
                return
            same = epoch == self.run_epoch  # else a stop/pause came in meanwhile: zero (executor_services)
            self.pub_cmd.publish(_twist(cmd.v if same else 0.0, cmd.w if same else 0.0, self.limits))
        if self.pub_tick is not None:
            self.pub_tick.publish(Header(seq=self.n_ticks, stamp=rospy.Time.from_sec(now)))
        if cmd.new_pose and self.latest_arrival_mono is not None:
            self.latency_stats.add(time.monotonic() - self.latest_arrival_mono)
        if cmd.request:
            self.req_seq += 1
            h = Header(seq=self.req_seq, stamp=rospy.Time.from_sec(now), frame_id=self.frame_id)
            self.pub_req.publish(h)
        if cmd.reference is not None and _due(now, self.last_ref, self.reference_period):
            self.last_ref = now
            ps = PointStamped()
            ps.header.stamp = rospy.Time.from_sec(now)
            ps.header.frame_id = self.frame_id
            ps.point.x, ps.point.y = cmd.reference
            self.pub_ref.publish(ps)
        if _due(now, self.last_status, self.status_period):
            self.last_status = now
            self.publish_status(now)
        if _due(now, self.last_markers, self.marker_period):
            self.last_markers = now
            self.publish_markers(now, cmd)
        self._drain_log()
        if cmd.state == "finished" and not self.finished_handled:
            self.finished_handled = True
            self.publish_status(now)
            # summary, files and shutdown off the loop: the loop keeps publishing zero meanwhile
            self.start_finish()

    def run_rate(self) -> None:
        """Thread + rospy.Rate (works under simulated time)."""
        rate = rospy.Rate(self.params.rate_hz)
        while not rospy.is_shutdown() and not self.done.is_set():
            try:
                self.tick()
                rate.sleep()
            except rospy.ROSTimeMovedBackwardsException:
                self._time_backwards()
                rate = rospy.Rate(self.params.rate_hz)
            except rospy.ROSInterruptException:
                break
            except Exception as exc:
                self._loop_error(exc)

    def run_monotonic(self) -> None:
        """Thread sleeping to absolute monotonic deadlines (wall time), as TickSchedule says.

        That is: phase lock, pull-ins that replace a tick, a stall's ticks caught up, and the rate
        cap (no 1 s window with more than floor(1.01 rate_hz) ticks).
        """
        with self.lock:
            wake_at = self.schedule.start(time.monotonic())
        while not rospy.is_shutdown() and not self.done.is_set():
            delay = wake_at - time.monotonic()
            if delay > 0 and self.wake.wait(delay):
                self.pull_ins += 1  # a fresh pose with the next tick far away: run it now
            t = time.monotonic()
            try:
                self.tick()
            except Exception as exc:
                self._loop_error(exc)
            with self.lock:
                self.wake.clear()
                wake_at = self.schedule.after_tick(t, time.monotonic())
                now = time.monotonic()
                if self.pose_seq != self.used_seq and self.latest_arrival_mono is not None \
                        and self.schedule.wants_pull_in(self.latest_arrival_mono, now):
                    # a pose arrived while the tick ran, after its command was computed (refused
                    # ahead of the grid or by the rate cap: a pull-in replaces a tick, never adds one)
                    self.pull_ins += 1
                    wake_at = now

    def run_timer(self) -> None:
        """rospy.Timer (jitter comparison); jumps of ROS time are caught in the callback."""

        def cb(_ev: Any) -> None:
            try:
                self.tick()
            except Exception as exc:
                self._loop_error(exc)

        timer = rospy.Timer(rospy.Duration(1.0 / self.params.rate_hz), cb, reset=True)
        while not rospy.is_shutdown() and not self.done.is_set():
            self.done.wait(0.2)
        timer.shutdown()

    def _time_backwards(self) -> None:
        # the executor decides at the next command (Executor._check_clock): a step back by up to
        # clock_back_tolerance_s holds the reference (zero velocity), a larger one resets it
        rospy.logdebug("executor: ROS time moved backwards (rospy.Rate): the next command decides")
        self.publish_zero(1)
        self.last_status = self.last_ref = self.last_markers = -1e9

    def _loop_error(self, exc: Exception) -> None:
        rospy.logerr_throttle(1.0, "executor: error in the command loop (zero velocity): %s: %s",
                              type(exc).__name__, exc)
        self.publish_zero(1)

    def spin(self) -> None:
        """Run the loop chosen by ``~loop`` until shutdown."""
        kind = self.loop_kind
        if kind == "monotonic" and rospy.get_param("/use_sim_time", False):
            rospy.loginfo("executor: /use_sim_time is set: using the rospy.Rate loop")
            kind = "rate"
        if kind == "timer":
            self.run_timer()
            return
        target = self.run_monotonic if kind == "monotonic" else self.run_rate
        th = threading.Thread(target=target, name="executor_loop", daemon=True)
        th.start()
        while th.is_alive() and not rospy.is_shutdown():
            th.join(0.2)
