"""Unit tests of the simulated robot's pure logic (no ROS)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from trajectory_tracking.errors import ParameterError
from trajectory_tracking.robot_sim_core import (
    FIRMWARE_CMD_TIMEOUT_S,
    RobotSimCore,
    SmoothNoise,
    UniformNoise,
    firmware_clamp,
    initial_pose_from_start,
    unicycle_exact,
)


def test_firmware_clamp_each_axis_independently():
    assert firmware_clamp(0.5, -5.0, 0.22, 2.84) == (0.22, -2.84, True)
    assert firmware_clamp(-0.3, 1.0, 0.22, 2.84) == (-0.22, 1.0, True)
    assert firmware_clamp(0.1, 0.2, 0.22, 2.84) == (0.1, 0.2, True)


@pytest.mark.parametrize("v,w", [(math.nan, 0.1), (0.1, math.inf), (-math.inf, math.nan), ("x", 0.0)])
def test_non_finite_command_is_zero(v, w):
    assert firmware_clamp(v, w, 0.22, 2.84) == (0.0, 0.0, False)


def test_core_clamps_and_counts_non_finite():
    core = RobotSimCore(0.0, 0.0, 0.0, t0=0.0)
    assert core.command(1.0, 10.0, 0.0)
    assert core.active_command(0.1) == (0.22, 2.84)
    assert not core.command(math.nan, 1.0, 0.1)
    assert core.active_command(0.1) == (0.0, 0.0)
    assert core.non_finite_commands == 1
    x, y, th = core.pose
    core.advance(0.4)
    assert core.pose == (x, y, th)  # a NaN command does not move the robot


def test_integration_matches_closed_form_constant_v_w():
    v, w, r = 0.2, 0.8, 0.25
    core = RobotSimCore(0.0, 0.0, 0.0, t0=0.0, cmd_timeout_s=100.0, max_step_s=0.0025)
    core.command(v, w, 0.0)
    rng = np.random.default_rng(0)
    t = 0.0
    while t < 3.0:  # irregular timer ticks
        t = min(3.0, t + float(rng.uniform(0.0005, 0.01)))
        core.advance(t)
    th = w * 3.0
    # circle of radius v/w centred at (0, r): x = r sin(wt), y = r (1 - cos(wt))
    assert core.x == pytest.approx(r * math.sin(th), abs=1e-12)
    assert core.y == pytest.approx(r * (1.0 - math.cos(th)), abs=1e-12)
    assert core.theta == pytest.approx(th, abs=1e-12)


def test_straight_line_and_small_w_series():
    x, y, th = unicycle_exact(1.0, 2.0, math.pi / 2, 0.1, 0.0, 2.0)
    assert (x, y, th) == pytest.approx((1.0, 2.2, math.pi / 2), abs=1e-12)
    # tiny w: series branch agrees with the arc formula
    w, v, dt = 1e-7, 0.2, 1.0
    xs, ys, _ = unicycle_exact(0.0, 0.0, 0.3, v, w, dt)
    xa = (v / w) * (math.sin(0.3 + w * dt) - math.sin(0.3))
    ya = -(v / w) * (math.cos(0.3 + w * dt) - math.cos(0.3))
    assert xs == pytest.approx(xa, abs=1e-9) and ys == pytest.approx(ya, abs=1e-9)


def test_timeout_stops_exactly_at_deadline():
    core = RobotSimCore(0.0, 0.0, 0.0, t0=0.0)
    core.command(0.1, 0.0, 0.0)
    core.advance(2.0)  # silent for 2 s: moved only for cmd_timeout_s
    assert core.x == pytest.approx(0.1 * FIRMWARE_CMD_TIMEOUT_S, abs=1e-12)
    assert core.timed_out(2.0)
    assert core.v_applied == 0.0 and core.w_applied == 0.0
    core.command(0.1, 0.0, 2.0)  # a new command restarts it
    core.advance(2.1)
    assert core.x == pytest.approx(0.06, abs=1e-12)


def test_commands_refresh_the_timeout():
    core = RobotSimCore(0.0, 0.0, 0.0, t0=0.0)
    for k in range(240):  # 2 s of 120 Hz commands
        core.command(0.1, 0.0, k / 120.0)
    core.advance(2.0)
    assert core.x == pytest.approx(0.2, abs=1e-9)


def test_time_backwards_keeps_pose_and_stops():
    core = RobotSimCore(0.0, 0.0, 0.0, t0=10.0)
    core.command(0.1, 0.0, 10.0)
    core.advance(10.2)
    x = core.x
    assert not core.advance(5.0)
    assert core.x == x and core.backward_jumps == 1
    assert core.timed_out(5.1)
    assert core.advance(6.0) and core.x == x  # stopped until the next command


def test_noise_bounded_applied_only_when_moving():
    rng = np.random.default_rng(3)
    nv, nw = SmoothNoise(0.01, rng), SmoothNoise(0.05, rng)
    ts = np.linspace(0.0, 100.0, 20001)
    vals = np.array([nv(t) for t in ts])
    assert np.all(np.abs(vals) <= 0.01) and np.max(np.abs(vals)) > 0.003
    assert np.max(np.abs(np.diff(vals))) < 0.01 * 2 * math.pi * 1.0 * (ts[1] - ts[0]) * 1.01  # smooth
    core = RobotSimCore(0.0, 0.0, 0.0, t0=0.0, noise_v=nv, noise_w=nw)
    core.advance(1.0)
    assert core.pose == (0.0, 0.0, 0.0)  # at rest stays at rest
    core.command(0.1, 0.0, 1.0)
    core.advance(1.3)
    assert abs(core.x - 0.03) <= 0.01 * 0.3 + 1e-12
    assert abs(core.theta) <= 0.05 * 0.3 + 1e-12
    u = UniformNoise(0.2, np.random.default_rng(0))
    assert all(abs(u(0.0)) <= 0.2 for _ in range(1000))


def test_initial_pose_from_start_puts_base_point_at_offset():
    xy = np.array([[1.0, 1.0], [1.0, 1.0], [1.0, 1.1]])  # repeated first point, then +y
    ell = 0.0476
    x, y, th = initial_pose_from_start(xy, ell, 0.05, -0.02, 0.1)
    assert th == pytest.approx(math.pi / 2 + 0.1)
    assert x + ell * math.cos(th) == pytest.approx(1.05) and y + ell * math.sin(th) == pytest.approx(0.98)
    with pytest.raises(ParameterError):
        initial_pose_from_start(xy, 0.0)


def test_bad_parameters_raise():
    with pytest.raises(ParameterError, match="cmd_timeout_s"):
        RobotSimCore(0.0, 0.0, 0.0, t0=0.0, cmd_timeout_s=0.0)
    with pytest.raises(ParameterError):
        RobotSimCore(math.nan, 0.0, 0.0, t0=0.0)
    with pytest.raises(ParameterError):
        SmoothNoise(-1.0, np.random.default_rng(0))
