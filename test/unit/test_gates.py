"""Pose gates, the trajectory gate and the robot-model limits (trajectory_tracking.gates + Executor).

Each test fails when its gate is disabled: the bad input is then accepted (counted as accepted,
moves the controller's estimate or starts the run).
"""

from __future__ import annotations

import math
from typing import Any, List, Optional, Tuple

import numpy as np
import pytest

from trajectory_tracking.errors import ParameterError, TrajectoryError
from trajectory_tracking.executor import Executor, ExecutorParams
from trajectory_tracking.gates import (
    PoseGate,
    PoseGateParams,
    base_speed_max,
    heading_mismatch,
    jump_allowance,
    outside_arena,
    start_refusal,
    zc_distance_error,
)
from trajectory_tracking.model import BURGER
from trajectory_tracking.trajectory import Trajectory

L = BURGER.l
T0 = 1000.0


def circle(r: float = 0.5, speed: float = 0.07) -> Trajectory:
    t = np.linspace(0.0, 2 * math.pi * r / speed, 400)
    a = t * speed / r
    return Trajectory.from_arrays(t, np.stack([r * np.cos(a), r * np.sin(a)], axis=1), source="circle")


def make(traj: Optional[Trajectory] = None, **kw: Any) -> Executor:
    return Executor(ExecutorParams.from_mapping(kw), traj if traj is not None else circle())


def quat(th: float) -> Tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(th / 2), math.cos(th / 2))


def feed(ex: Executor, n: int, t: float, zb: Tuple[float, float] = (0.5, 0.0), th: float = math.pi / 2,
         period: float = 0.1, **kw: Any) -> float:
    """``n`` good poses of a robot at rest (with its zc after the zb, as the link delivers them)."""
    for _ in range(n):
        t += period
        ex.on_pose(t, t, zb, quat(th), **kw)
        ex.on_zc_pose(t, t, (zb[0] - L * math.cos(th), zb[1] - L * math.sin(th)))
        ex.command(t)
    return t


def gate_lines(ex: Executor) -> List[str]:
    return [ln for ln in ex.pop_log() if ln.startswith("pose gate")]


# ------------------------------------------------------------------ the pure functions


def test_vectorized_helpers() -> None:
    assert base_speed_max(0.22, 2.84, L) == pytest.approx(math.hypot(0.22, L * 2.84))
    np.testing.assert_allclose(jump_allowance([0.1, -0.2], 1.0, 0.5, 0.01), [0.16, 0.31])
    box = (-1.0, 1.0, -2.0, 2.0)
    np.testing.assert_array_equal(outside_arena([[0, 0], [1.5, 0], [0, -3], [np.nan, 0]], box),
                                  [False, True, True, True])
    zb = np.array([[L, 0.0], [0.0, 0.2]])
    np.testing.assert_allclose(zc_distance_error(zb, [[0.0, 0.0]], L), [0.0, 0.2 - L], atol=1e-12)
    np.testing.assert_allclose(heading_mismatch([0.0, math.pi], zb[:1], [[0.0, 0.0]]), [0.0, math.pi],
                               atol=1e-12)


# ------------------------------------------------------------------ pose gates


def test_frame_gate_rejects_a_wrong_frame_once_per_episode() -> None:
    ex = make()
    t = feed(ex, 3, T0, frame_id="world")
    ex.pop_log()
    n = ex.counters.poses_accepted
    for _ in range(3):
        t += 0.1
        assert not ex.on_pose(t, t, (0.5, 0.0), quat(math.pi / 2), frame_id="map")
    lines = gate_lines(ex)
    assert len(lines) == 1 and "'map'" in lines[0] and "'world'" in lines[0]
    st = ex.status(t)
    assert st["rejected_frame"] == 3 and st["rejected_poses"] >= 3 and ex.counters.poses_accepted == n
    t = feed(ex, 1, t, frame_id="world")  # ends the episode
    assert ex.counters.poses_accepted == n + 1
    ex.on_pose(t + 0.1, t + 0.1, (0.5, 0.0), quat(math.pi / 2), frame_id="map")
    assert len(gate_lines(ex)) == 1  # a new episode, a new line
    assert ex.on_pose(t + 0.2, t + 0.2, (0.5, 0.0), quat(math.pi / 2))  # frame unknown: not checked


def test_empty_frame_id_accepts_any_frame() -> None:
    ex = make(frame_id="")
    assert ex.on_pose(T0, T0, (0.5, 0.0), quat(1.0), frame_id="anything")


@pytest.mark.parametrize("far", [1e9, 5.5, -7.0])
def test_arena_gate_rejects_a_pose_outside_the_box(far: float) -> None:
    ex = make()
    assert not ex.on_pose(T0, T0, (far, 0.0), quat(0.0))  # the first pose: the jump gate cannot see it
    assert ex.status(T0)["rejected_arena"] == 1 and ex._pose is None
    assert "outside the arena" in gate_lines(ex)[0]
    c = ex.command(T0)
    assert c.state == "waiting" and (c.v, c.w) == (0.0, 0.0)


def test_jump_gate_rejects_a_teleport_and_accepts_once_the_robot_could_be_there() -> None:
    ex = make(zc_pair_wait_s=0.0)  # no waiting for a zc (pose_pairing): gated at once
    t = feed(ex, 5, T0)
    ex.pop_log()
    assert not ex.on_pose(t + 0.1, t + 0.1, (1.5, 0.0), quat(math.pi / 2))  # 1 m in 0.1 s
    line = gate_lines(ex)[0]
    assert "moved 1 m in 0.100 s" in line and ex.status(t)["rejected_jump"] == 1
    assert ex._pose is not None and ex._pose.zb == (0.5, 0.0)
    # another robot 0.3 m away, interleaved: every one refused, one line
    for i in range(2, 6):
        ex.on_pose(t + 0.1 * i - 0.05, t + 0.1 * i, (0.8, 0.0), quat(math.pi / 2))
    assert ex.status(t)["rejected_jump"] == 5 and gate_lines(ex) == []
    # the allowance grows with the time since the last accepted pose: (0.258 + 0.25) 2 s + 0.05 > 1 m
    assert ex.on_pose(t + 2.0, t + 2.0, (1.5, 0.0), quat(math.pi / 2))


def test_jump_gate_rejects_a_flipped_heading() -> None:
    ex = make(zc_pair_wait_s=0.0)
    t = feed(ex, 5, T0, th=0.3)
    assert not ex.on_pose(t + 0.1, t + 0.1, (0.5, 0.0), quat(0.3 + math.pi))
    assert ex.status(t)["rejected_jump"] == 1
    assert "heading turned 3.142 rad" in gate_lines(ex)[0]
    assert ex._pose is not None and ex._pose.theta == pytest.approx(0.3)


def test_zc_distance_gate_two_points() -> None:
    ex = make(heading_source="two_points")
    zb = (0.5, 0.0)
    assert ex.on_pose(T0, T0, zb, None, zc_xy=(0.5, -L))
    assert not ex.on_pose(T0 + 0.1, T0 + 0.1, zb, None, zc_xy=(0.5, -0.2))  # zc of another body
    assert ex.status(T0)["rejected_zc_distance"] == 1
    assert "|zb - zc| = 0.2000 m" in gate_lines(ex)[0]
    # paired later by stamp (on_zc_pose): the same gate
    ex.on_pose(T0 + 0.2, T0 + 0.2, zb, None)
    ex.on_zc_pose(T0 + 0.2, T0 + 0.2, (0.3, 0.0))
    assert ex.status(T0)["rejected_zc_distance"] == 2 and ex._pose.stamp == T0


def test_heading_gate_orientation_against_zc() -> None:
    ex = make()
    zb, th = (0.5, 0.0), math.pi / 2
    zc = (zb[0] - L * math.cos(th), zb[1] - L * math.sin(th))
    # zc of the frame already there: the flipped quaternion of the first pose is refused at once
    ex.on_zc_pose(T0, T0, zc)
    assert not ex.on_pose(T0, T0, zb, quat(th + math.pi))
    assert ex.status(T0)["rejected_heading"] == 1 and ex._pose is None
    assert "differs from atan2(zb - zc) by 3.142 rad" in gate_lines(ex)[0]
    # zc after its zb (the simulated link's order): the zb waits for it (pose_pairing) and is
    # gated with it, so a flipped one is never accepted
    t = T0 + 0.1
    assert ex.on_pose(t, t, zb, quat(th)) and ex.pose_held and ex._pose is None
    ex.on_zc_pose(t, t + 1e-3, zc)
    assert not ex.pose_held and ex._pose is not None and ex._pose.stamp == t
    for i in range(1, 4):  # a body defined flipped: the heading turns slowly (no jump)
        flipped = th + math.pi if i > 1 else th
        ex.on_pose(t + 0.1 * i, t + 0.1 * i, zb, quat(th + 0.1 * i if i == 1 else flipped))
        ex.on_zc_pose(t + 0.1 * i, t + 0.1 * i + 1e-3, zc)
    assert ex._pose.stamp == pytest.approx(t + 0.1)  # the flipped ones never accepted
    assert ex.status(T0)["rejected_heading"] >= 3


def test_defaults_pass_a_robot_at_its_limits_with_noise_at_240_and_10_hz() -> None:
    """The gates' defaults do not reject a Burger at full v and w, 1 mm mocap noise, any rate."""
    rng = np.random.default_rng(3)
    for rate in (10.0, 120.0, 240.0):
        gate = PoseGate(PoseGateParams.from_object(ExecutorParams()))
        x = y = th = 0.0
        dt = 1.0 / rate
        for i in range(int(20 * rate)):
            w = BURGER.w_max * (1 if (i // int(rate)) % 2 else -1)
            x, y, th = x + BURGER.v_max * dt * math.cos(th), y + BURGER.v_max * dt * math.sin(th), th + w * dt
            zb = (x + L * math.cos(th) + rng.normal(0, 1e-3), y + L * math.sin(th) + rng.normal(0, 1e-3))
            zc = (x + rng.normal(0, 1e-3), y + rng.normal(0, 1e-3))
            assert gate.check(i * dt, zb, th + rng.normal(0, 0.01), zc), (rate, i, gate.log)
        assert gate.total == 0


# ------------------------------------------------------------------ the trajectory gate


def test_start_refusal_text() -> None:
    why = start_refusal((1e12, 0.0), (0.0, 0.0), 1.0, "trajectory topic")
    assert why is not None and "starts 1e+12 m from the robot" in why and "max_start_error_m = 1" in why
    assert start_refusal((0.5, 0.0), (0.0, 0.0), 1.0) is None


def test_path_far_from_the_robot_is_refused_on_arrival() -> None:
    ex = Executor(ExecutorParams())
    t = feed(ex, 3, T0)
    far = Trajectory.from_arrays([0.0, 10.0], [[1e12, 0.0], [1e12 + 0.5, 0.0]], source="trajectory topic")
    with pytest.raises(TrajectoryError, match="starts 1e\\+12 m from the robot"):
        ex.set_trajectory(far, fatal=False)
    assert ex.trajectory is None and ex.state == "waiting"
    c = ex.command(t + 0.01)
    assert (c.v, c.w) == (0.0, 0.0) and c.state == "waiting"
    ex.set_trajectory(circle(), fatal=False)  # a near one is taken
    assert ex.trajectory is not None


def test_far_start_checked_at_the_start_when_the_pose_comes_after_the_trajectory() -> None:
    traj = circle()
    ex = make(traj)  # a parameter trajectory: fatal
    t = feed(ex, 3, T0, zb=(3.0, 0.0))
    assert ex.state == "error" and "starts 2.5 m from the robot" in str(ex.error)
    assert (ex.command(t + 0.01).v, ex.command(t + 0.02).w) == (0.0, 0.0)
    ex2 = Executor(ExecutorParams())
    ex2.set_trajectory(traj, fatal=False)  # from the topic: dropped, waits for another
    feed(ex2, 3, T0, zb=(3.0, 0.0))
    assert ex2.trajectory is None and ex2.state == "waiting" and ex2.error is None
    ex3 = make(traj, max_start_error_m=3.0)
    feed(ex3, 3, T0, zb=(3.0, 0.0))
    assert ex3.state == "running"


# ------------------------------------------------------------------ limits


@pytest.mark.parametrize("name,value", [("v_max_mps", 1.0), ("w_max_radps", 10.0)])
def test_limits_above_the_robot_are_refused(name: str, value: float) -> None:
    with pytest.raises(ParameterError, match=f"^{name}: .*above the robot model's"):
        ExecutorParams.from_mapping({name: value})
    allowed = ExecutorParams.from_mapping({name: value, "allow_limits_above_robot": True})
    assert getattr(allowed, name) == value
    with pytest.raises(ParameterError, match="allow_limits_above_robot"):
        ExecutorParams.from_mapping({"allow_limits_above_robot": "yes"})


def test_allowed_limits_above_the_robot_warn_each_minute_and_count_violations() -> None:
    ex = make(v_max_mps=1.0, w_max_radps=10.0, allow_limits_above_robot=True, k=5.0, m=1.0,
              max_start_error_m=2.0)
    t = feed(ex, 2, T0, zb=(0.0, 1.0), th=0.0)  # 1.1 m from the start: large commands
    warns = [ln for ln in ex.pop_log() if "limits above the robot model's" in ln]
    assert len(warns) == 1 and "v_max_mps = 1 > 0.22" in warns[0] and "w_max_radps = 10 > 2.84" in warns[0]
    above = ex.status(t)["velocity_limit_violations"]  # the feed's commands
    for i in range(1, 121 * 60):  # one minute and a bit at 120 Hz, poses at 10 Hz
        now = t + i / 120.0
        if i % 12 == 0:
            t_pose = now
            ex.on_pose(t_pose, now, (0.0, 1.0), quat(0.0))
        c = ex.command(now)
        above += abs(c.v) > BURGER.v_max or abs(c.w) > BURGER.w_max
    warns = [ln for ln in ex.pop_log() if "limits above the robot model's" in ln]
    assert len(warns) == 1  # the second, 60 s after the first
    st = ex.status(now)
    assert above > 0 and st["velocity_limit_violations"] == above


def test_default_limits_count_no_violation() -> None:
    ex = make(k=50.0, m=5.0)
    t = feed(ex, 20, T0, zb=(0.0, 0.6), th=0.0)
    assert ex.status(t)["velocity_limit_violations"] == 0 and ex.counters.saturated > 0
