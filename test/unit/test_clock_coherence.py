"""Delay and clock coherence: delay vs timeout at start, why no pose is usable, clock offset,
and a small backward clock step holding the reference (pure, no ROS)."""

from __future__ import annotations

import math
from typing import List, Tuple

import numpy as np
import pytest

from trajectory_tracking.clock_coherence import (
    HOLD,
    RESET,
    PoseAgeMonitor,
    check_delay_coherence,
    classify_backward_step,
    waiting_reason,
)
from trajectory_tracking.errors import ParameterError
from trajectory_tracking.executor import Command, Executor, ExecutorParams, propagate_unicycle
from trajectory_tracking.trajectory import Trajectory

L = 0.0476
RATE = 120.0


def circle(duration: float = 30.0, radius: float = 0.5, speed: float = 0.07) -> Trajectory:
    t = np.arange(0.0, duration + 1e-9, 0.05)
    s = speed * t / radius
    return Trajectory.from_arrays(t, np.stack([radius * np.cos(s), radius * np.sin(s)], axis=1),
                                  source="test circle")


class Robot:
    """Exact unicycle on the circle's start, a 10 Hz mocap whose poses arrive ``age_s`` after their stamp."""

    def __init__(self, ex: Executor, age_s: float = 0.0, t0: float = 1000.0) -> None:
        self.ex = ex
        traj = ex.trajectory
        assert traj is not None
        v0 = traj.velocity()[0]
        self.th = math.atan2(v0[1], v0[0])
        self.x = float(traj.xy[0][0] - L * math.cos(self.th))
        self.y = float(traj.xy[0][1] - L * math.sin(self.th))
        self.age_s = age_s
        self.t = t0
        self.next_mocap = t0
        self.cmds: List[Tuple[float, Command]] = []

    def zb(self) -> Tuple[float, float]:
        return self.x + L * math.cos(self.th), self.y + L * math.sin(self.th)

    def step(self, h: float = 1.0 / RATE) -> Command:
        """One tick at the clock ``self.t`` (a pose first when one is due), then the robot moves ``h``."""
        if self.t >= self.next_mocap - 1e-9:
            self.ex.on_pose(self.t - self.age_s, self.t, self.zb(), self.th)  # stamped age_s ago
            self.next_mocap = self.t + 0.1
        cmd = self.ex.command(self.t)
        self.cmds.append((self.t, cmd))
        self.x, self.y, self.th = propagate_unicycle((self.x, self.y, self.th), 0.0, h, [(0.0, cmd.v, cmd.w)])
        self.t += h
        return cmd

    def run(self, duration: float) -> None:
        end = self.t + duration
        while self.t < end - 1e-12:
            self.step()


def make(**kw) -> Executor:
    ex = Executor(ExecutorParams.from_mapping({"controller": "robust", **kw}))
    ex.set_trajectory(circle())
    return ex


# ---------------------------------------------------------------- delay against pose timeout


@pytest.mark.parametrize("delay_s,timeout_s,link_s,ok", [
    (0.12, 0.5, 0.0, True), (0.49, 0.5, 0.2, True),
    (1.12, 0.5, 1.0, False),  # sim.launch delay:=1.0 with the default timeout: never starts
    (0.5, 0.5, 0.0, False),  # a pose of the assumed age is already stale
    (0.12, 0.5, 0.2, False),  # the assumption is fresher than the link delivers
])
def test_a_delay_the_timeout_cannot_serve_is_refused_at_start(delay_s, timeout_s, link_s, ok):
    values = {"delay_s": delay_s, "pose_timeout_s": timeout_s, "link_delay_s": link_s}
    if ok:
        check_delay_coherence(delay_s, timeout_s, link_s)
        ExecutorParams.from_mapping(values)
        return
    with pytest.raises(ParameterError) as info:
        ExecutorParams.from_mapping(values)
    msg = str(info.value)
    assert msg.startswith(("pose_timeout_s:", "delay_s:")) and f"{delay_s:g}" in msg


# ---------------------------------------------------------------- why no pose is usable


def test_waiting_status_says_why_no_pose_was_usable_too_old():
    """Poses 1.12 s old against pose_timeout_s = 1.0 (coherent params, a slower link): counted, named."""
    ex = make(delay_s=0.3, pose_timeout_s=1.0)
    robot = Robot(ex, age_s=1.12)
    robot.run(3.0)
    st = ex.status(robot.t)
    assert st["state"] == "waiting"
    assert st["poses_received"] >= 25 and st["poses_too_old"] == st["poses_received"]
    assert "none usable" in st["reason"] and "too old" in st["reason"]
    assert "pose_timeout_s = 1 s" in st["reason"]
    assert st["last_pose_age_s"] == pytest.approx(1.12, abs=1e-6)
    assert all(c.v == 0.0 and c.w == 0.0 for _, c in robot.cmds)


def test_waiting_status_counts_future_poses_per_reason():
    ex = make()
    robot = Robot(ex, age_s=-0.5)  # stamps 0.5 s ahead of this clock: rejected as future
    robot.run(2.0)
    st = ex.status(robot.t)
    assert st["state"] == "waiting" and st["rejected_future"] == st["poses_received"] > 10
    assert "in the future" in st["reason"]
    assert all(c.v == 0.0 and c.w == 0.0 for _, c in robot.cmds)


def test_waiting_reason_orders_the_causes():
    assert waiting_reason(0, {}, 0, None, 0.5) == "waiting for a first pose"
    r = waiting_reason(10, {"rejected_future": 3, "rejected_frame_id": 7}, 0, None, 0.5)
    assert r.index("7 frame id") < r.index("3 in the future")


# ---------------------------------------------------------------- clock offset


@pytest.mark.parametrize("age_s,link_s,warned", [(0.3, 0.0, True), (0.01, 0.0, False), (0.22, 0.2, False),
                                                 (0.06, 0.0, True), (0.04, 0.0, False)])
def test_a_clock_offset_beyond_the_tolerance_is_estimated_and_warned_once(age_s, link_s, warned):
    ex = make(link_delay_s=link_s, delay_s=max(0.12, age_s + 0.05), clock_offset_tolerance_s=0.05)
    robot = Robot(ex, age_s=age_s)
    robot.run(6.0)
    st = ex.status(robot.t)
    assert st["clock_offset_s"] == pytest.approx(age_s - link_s, abs=1e-6)
    lines = [line for line in ex.pop_log() if line.startswith("clock offset:")]
    assert len(lines) == (1 if warned else 0), lines
    assert st["clock_offset_warnings"] == (1 if warned else 0)
    if warned:
        assert f"{age_s - link_s:.3f} s behind" in lines[0]


def test_clock_offset_minimum_over_a_window():
    mon = PoseAgeMonitor(pose_timeout_s=0.5, link_delay_s=0.0, tolerance_s=0.05, window=10, min_samples=5)
    for i in range(4):
        assert mon.on_pose(i, i + 0.01) is None and mon.offset() is None  # too few
    mon.on_pose(4, 4.01)
    assert mon.offset() == pytest.approx(0.01)
    msgs = [mon.on_pose(5 + i, 5 + i + 0.3) for i in range(10)]  # the clock falls 0.3 s behind
    assert mon.offset() == pytest.approx(0.3)  # the 0.01 s ages left the window
    assert sum(m is not None and m.startswith("clock offset:") for m in msgs) == 1
    back = [mon.on_pose(20 + i, 20 + i) for i in range(10)]
    assert any(m is not None and "back within" in m for m in back)


# ---------------------------------------------------------------- backward steps of the clock


def test_classify_backward_step():
    assert classify_backward_step(None, 5.0, 1e-3, 0.1)[0] == "forward"
    assert classify_backward_step(5.0, 4.9995, 1e-3, 0.1)[0] == "forward"
    assert classify_backward_step(5.0, 4.95, 1e-3, 0.1) == (HOLD, pytest.approx(0.05))
    assert classify_backward_step(5.0, 4.8, 1e-3, 0.1) == (RESET, pytest.approx(0.2))


@pytest.mark.parametrize("back_s,tolerance_s", [(0.05, 0.1), (0.099, 0.1)])
def test_a_small_backward_step_holds_the_reference(back_s, tolerance_s):
    ex = make(clock_back_tolerance_s=tolerance_s)
    robot = Robot(ex)
    robot.run(5.0)
    assert ex.state == "running"
    tau_before, t_before = ex._tau, robot.t - 1.0 / RATE
    robot.t = t_before - back_s  # the clock steps back
    n0 = len(robot.cmds)
    while robot.t < t_before - 1e-3:  # back by more than the 1 ms scheduling noise
        robot.step()
    held = robot.cmds[n0:]
    assert held and all(c.v == 0.0 and c.w == 0.0 for _, c in held)  # safe while held
    assert all(c.state == "running" and c.t == pytest.approx(tau_before) for _, c in held)  # τ kept
    assert ex.counters.time_resets == 0 and ex.counters.clock_holds == 1
    robot.run(2.0)  # the clock passed the old time: tracking goes on from τ, no restart
    assert ex.state == "running" and ex._tau == pytest.approx(tau_before + 2.0, abs=0.05)
    assert np.hypot(*(np.array(robot.zb()) - ex._reference(ex._tau)[0])) < 0.02
    assert any(line.startswith("clock stepped back") for line in ex.pop_log())


@pytest.mark.parametrize("back_s,tolerance_s", [(0.15, 0.1), (0.05, 0.0)])
def test_a_larger_backward_step_still_resets(back_s, tolerance_s):
    ex = make(clock_back_tolerance_s=tolerance_s)
    robot = Robot(ex)
    robot.run(5.0)
    robot.t -= 1.0 / RATE + back_s
    cmd = robot.step()
    assert cmd.v == 0.0 and cmd.w == 0.0 and ex.counters.time_resets == 1 and ex.counters.clock_holds == 0
    assert ex.state == "waiting"
