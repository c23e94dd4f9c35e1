"""Unit tests of the calibrated Burger actuation (burger_model) inside robot_sim's core (no ROS)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from trajectory_tracking.burger_fit import path_distance, replay
from trajectory_tracking.burger_model import (
    DYNAMIXEL_VELOCITY_UNIT_RADPS,
    BurgerActuator,
    BurgerModelParams,
)
from trajectory_tracking.cli.fit_burger import main as fit_burger_main
from trajectory_tracking.errors import ParameterError
from trajectory_tracking.robot_sim_core import (
    FIRMWARE_V_MAX_MPS,
    FIRMWARE_W_MAX_RADPS,
    RobotSimCore,
    SmoothNoise,
)

QUIET = BurgerModelParams(noise_v_mps=0.0, noise_w_radps=0.0)
"""The fitted model without noise."""


def _core(params: BurgerModelParams = QUIET, noise: bool = False, seed: int = 0) -> RobotSimCore:
    rng = np.random.default_rng(seed)
    nv = SmoothNoise(params.noise_v_mps, rng) if noise else None
    nw = SmoothNoise(params.noise_w_radps, rng) if noise else None
    return RobotSimCore(0.0, 0.0, 0.0, 0.0, noise_v=nv, noise_w=nw, actuator=BurgerActuator(params))


def test_defaults_are_valid_and_the_data_sheet_step():
    p = BurgerModelParams()
    assert p.wheel_speed_step_radps == pytest.approx(DYNAMIXEL_VELOCITY_UNIT_RADPS, rel=1e-3)
    assert p.wheel_speed_max_radps * p.wheel_radius_m == pytest.approx(FIRMWARE_V_MAX_MPS, rel=1e-3)


@pytest.mark.parametrize("field,value", [("dead_time_s", -0.01), ("wheel_tau_s", math.nan),
                                         ("wheel_accel_max_radps2", 0.0), ("speed_gain", -1.0),
                                         ("noise_v_mps", math.inf)])
def test_bad_parameter_is_named(field, value):
    with pytest.raises(ParameterError, match=f"burger_{field}"):
        replace(BurgerModelParams(), **{field: value})


@pytest.mark.parametrize("dead_time_s", [0.03, 0.075, 0.2])
def test_dead_time_delays_the_first_motion(dead_time_s):
    core = _core(replace(QUIET, dead_time_s=dead_time_s))
    core.command(0.1, 0.0, 0.0)
    core.advance(dead_time_s - 1e-4)
    assert core.pose == (0.0, 0.0, 0.0), "moved before the dead time"
    core.advance(dead_time_s + 0.05)
    assert core.x > 0.0


def test_dead_time_delays_a_change_by_whole_loop_steps():
    """At a 33.3 Hz loop, the dead time shifts the executed speed profile by that much time."""
    h, d = 0.03, 0.06
    core = _core(replace(QUIET, dead_time_s=d, wheel_tau_s=0.0, wheel_accel_max_radps2=1e6))
    applied = []
    for i in range(12):
        core.command(0.1 if i >= 4 else 0.0, 0.0, i * h)
        core.advance(i * h + h / 2)
        applied.append(core.v_applied)
    first = next(i for i, v in enumerate(applied) if v > 0)
    assert first == 4 + round(d / h)


@pytest.mark.parametrize("v,w", [(1.0, 0.0), (0.0, 10.0), (-1.0, -10.0), (0.22, 2.84), (0.3, -3.0)])
def test_executed_velocity_never_exceeds_the_clamp(v, w):
    """Firmware clamp, then the per-wheel limit: |v| <= 0.22 m/s, |w| <= 2.84 rad/s.

    With the nominal wheels (unit gains); the fitted ones execute what their true radii give
    (a right wheel 3 % larger drives 0.5 % faster than 0.22 m/s while turning left at 2.84 rad/s).
    """
    core = _core(replace(QUIET, wheel_speed_max_radps=100.0, speed_gain=1.0, turn_gain=1.0, wheel_ratio=1.0))
    core.command(v, w, 0.0)
    for k in range(1, 200):
        core.advance(k * 0.01)
        assert abs(core.v_applied) <= FIRMWARE_V_MAX_MPS + 1e-9
        assert abs(core.w_applied) <= FIRMWARE_W_MAX_RADPS + 1e-9
        assert max(abs(core.actuator.wheel_r), abs(core.actuator.wheel_l)) <= 100.0


@pytest.mark.parametrize("v,w", [(1.0, 0.0), (0.22, 2.84), (-0.3, -3.0)])
def test_fitted_wheels_stay_within_their_gains_of_the_clamp(v, w):
    p = QUIET
    core = _core(p)
    core.command(v, w, 0.0)
    core.advance(2.0)
    factor = p.speed_gain * max(1.0, p.wheel_ratio)
    assert abs(core.v_applied) <= FIRMWARE_V_MAX_MPS * factor + 1e-9
    assert abs(core.w_applied) <= FIRMWARE_W_MAX_RADPS * factor * p.turn_gain * (1 + p.wheel_ratio) / 2 + 1e-9


def test_per_wheel_limit():
    act = BurgerActuator(replace(QUIET, wheel_speed_max_radps=5.0))
    r, l = act.wheel_targets(0.22, 2.84)  # noqa: E741
    assert max(abs(r), abs(l)) <= 5.0


def test_wheel_targets_are_quantized():
    p = QUIET
    act = BurgerActuator(p)
    for v, w in [(0.05, 0.3), (0.0123, -1.7), (0.2, 0.0)]:
        for s in act.wheel_targets(v, w):
            steps = s / p.wheel_speed_step_radps
            assert steps == pytest.approx(round(steps), abs=1e-9)
    # a command below half a step does not move the wheels
    assert act.wheel_targets(0.4 * p.wheel_speed_step_radps * p.wheel_radius_m, 0.0) == (0.0, 0.0)


def test_acceleration_limit_and_lag():
    p = replace(QUIET, dead_time_s=0.0, wheel_accel_max_radps2=10.0, wheel_tau_s=0.0)
    core = _core(p)
    core.command(0.2, 0.0, 0.0)
    core.advance(0.1)
    # 10 rad/s^2 for 0.1 s: at most 1 rad/s of wheel speed, 0.033 m/s
    assert core.actuator.wheel_r == pytest.approx(1.0, abs=1e-6)
    lag = _core(replace(p, wheel_accel_max_radps2=1e6, wheel_tau_s=0.1))
    lag.command(0.2, 0.0, 0.0)
    lag.advance(0.1)
    target = lag.actuator.wheel_targets(0.2, 0.0)[0]
    assert lag.actuator.wheel_r == pytest.approx(target * (1 - math.exp(-1.0)), rel=1e-3)


def test_timeout_stops_the_wheels_and_rest_stays_rest():
    core = _core()
    core.command(0.1, 0.5, 0.0)
    core.advance(0.4)
    assert core.v_applied > 0
    core.advance(core.cmd_timeout_s + 2.0)
    assert core.v_applied == 0.0 and core.w_applied == 0.0
    pose = core.pose
    core.advance(10.0)
    assert core.pose == pose


def test_wheel_ratio_turns_while_driving_straight():
    core = _core(replace(QUIET, wheel_ratio=1.02))
    for k in range(40):
        core.command(0.1, 0.0, k * 0.03)
    core.advance(1.2)
    assert core.pose[2] > 0.0, "the right wheel is larger: turns left"


def test_pose_reports_the_tracked_body_heading():
    core = _core(replace(QUIET, heading_offset_rad=0.05, wheel_ratio=1.0))
    assert core.pose[2] == pytest.approx(0.0) and core.theta == pytest.approx(-0.05)
    core.command(0.1, 0.0, 0.0)
    core.advance(1.0)
    # the wheels drive along the wheels' heading, 0.05 rad right of the reported one
    assert math.atan2(core.y, core.x) == pytest.approx(-0.05, abs=1e-9)
    assert core.pose[2] == pytest.approx(0.0, abs=1e-12)


def test_no_nan_under_bad_and_wild_commands():
    core = _core(BurgerModelParams(), noise=True)
    rng = np.random.default_rng(3)
    t = 0.0
    for _ in range(500):
        v, w = rng.normal(0, 1.0), rng.normal(0, 10.0)
        if rng.random() < 0.05:
            v = math.nan
        core.command(v, w, t)
        t += rng.uniform(0.0, 0.05)
        core.advance(t)
        assert all(math.isfinite(c) for c in (*core.pose, core.v_applied, core.w_applied))
    assert core.non_finite_commands > 0


def test_time_backwards_resets_the_actuator():
    core = _core()
    core.command(0.1, 0.0, 1.0)
    core.advance(1.5)
    assert not core.advance(0.5)
    assert core.actuator.wheel_r == 0.0 and not core.actuator.pending
    pose = core.pose
    core.advance(1.0)
    assert core.pose == pose


def test_replay_engine_without_the_thesis_data():
    """The replay (robot_sim's engine in the real run's loop) on a straight line: both robots
    converge from a 2 cm offset; the Burger's dead time and lag leave it behind the kinematic one."""
    n, h = 400, 0.03
    ref = np.c_[np.arange(n) * 0.05 * h, np.zeros(n)]
    start = (0.0, 0.02, 0.0)
    kin = replay(ref, start, None)
    bur = replay(ref, start, QUIET)
    e_kin, e_bur = (np.hypot(*(ref - r.zb).T) for r in (kin, bur))
    assert e_kin[-1] < 1e-3 and e_bur[-1] < 5e-3
    assert e_bur[:20].mean() > e_kin[:20].mean()
    assert np.all(np.isfinite(bur.zb)) and np.all(np.abs(bur.v) <= FIRMWARE_V_MAX_MPS)
    assert path_distance(kin.zb, kin.zb) == 0.0


def test_fit_burger_bad_csv_is_one_error_line(tmp_path, capsys):
    bad = tmp_path / "run.csv"
    bad.write_text("1,2,x\n")
    assert fit_burger_main([str(bad), "--no-fit"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and "run.csv" in err[0]
