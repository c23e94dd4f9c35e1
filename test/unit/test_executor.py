"""Unit tests of the pure executor (no ROS): parameters, age compensation, the closed loop's guards.

A tiny exact-arc robot plays the graph (executor_sim.py); the intermittent controller's tests are
in test_executor_intermittent.py, the outputs and the node's in test_executor_outputs.py.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from executor_sim import RATE, L, Sim, circle, make, start_pose  # test/unit/executor_sim.py

from trajectory_tracking.errors import ParameterError, TrajectoryTooFastError
from trajectory_tracking.executor import (
    Executor,
    ExecutorParams,
    propagate_unicycle,
    to_json,
    yaw_from_quaternion,
)

# ---------------------------------------------------------------------- maths helpers


def test_propagate_constant_command_is_the_exact_arc() -> None:
    v, w, T = 0.1, 0.8, 2.0
    x, y, th = propagate_unicycle((0.0, 0.0, 0.3), 5.0, 5.0 + T, [(4.0, v, w)])
    r = v / w
    assert x == pytest.approx(r * (math.sin(0.3 + w * T) - math.sin(0.3)), abs=1e-12)
    assert y == pytest.approx(-r * (math.cos(0.3 + w * T) - math.cos(0.3)), abs=1e-12)
    assert th == pytest.approx(0.3 + w * T, abs=1e-12)
    # piecewise: two halves equal the whole
    hist = [(5.0, v, w), (6.0, v, w)]
    assert propagate_unicycle((0.0, 0.0, 0.3), 5.0, 7.0, hist) == pytest.approx((x, y, th), abs=1e-12)
    # at rest before the first command, straight lines exact
    assert propagate_unicycle((1.0, 2.0, 0.0), 0.0, 3.0, [(1.0, 0.5, 0.0)]) == pytest.approx((2.0, 2.0, 0.0))


def test_yaw_from_quaternion() -> None:
    for yaw in (-3.0, -1.0, 0.0, 0.5, 2.9):
        q = (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))
        assert yaw_from_quaternion(q) == pytest.approx(yaw)
        assert yaw_from_quaternion(tuple(3.0 * c for c in q)) == pytest.approx(yaw)  # not normalised
    with pytest.raises(ValueError):
        yaw_from_quaternion((0.0, 0.0, 0.0, 0.0))


# ---------------------------------------------------------------------- parameters


@pytest.mark.parametrize("name,value", [
    ("l_m", 0.0), ("l_m", -0.1), ("k", 0.0), ("k", -1.0), ("p", 1.0), ("p", -0.1), ("epsilon_m", 0.0),
    ("rate_hz", 0.0), ("rate_hz", -5.0), ("pose_timeout_s", 0.0), ("m", -1.0), ("v_max_mps", float("nan")),
    ("controller", "fast"), ("heading_source", "compass"), ("start_on", "never"), ("k", "abc"),
    ("history_s", 0.5),  # not beyond pose_timeout_s (0.5 s) + a period: a usable pose could not be predicted
])
def test_bad_parameters_name_the_parameter(name: str, value: object) -> None:
    with pytest.raises(ParameterError) as info:
        ExecutorParams.from_mapping({name: value})
    assert str(info.value).startswith(f"{name}:")


def test_gains_tuned_by_2_18_and_logged() -> None:
    ex = make()
    assert ex.k == pytest.approx(1.0)
    km = min(0.22, L * 2.84) - ex.trajectory.speed_max
    assert ex.m * ex.k == pytest.approx(0.9 * km)
    assert any("(2.18)" in line for line in ex.pop_log())


def test_too_fast_trajectory_is_refused_and_the_executor_never_moves() -> None:
    fast = circle(duration=5.0, speed=0.5)
    with pytest.raises(TrajectoryTooFastError) as info:
        make(traj=fast)
    assert "too fast" in str(info.value)
    ex = Executor(ExecutorParams())
    with pytest.raises(TrajectoryTooFastError):
        ex.set_trajectory(fast)
    assert ex.state == "error"
    ex.on_pose(1.0, 1.0, (0.5, 0.0), 0.0)
    for t in (1.0, 1.1, 2.0):
        c = ex.command(t)
        assert (c.v, c.w, c.state) == (0.0, 0.0, "error")
    assert ex.start(2.0)[0] is False


# ---------------------------------------------------------------------- age compensation


@pytest.mark.parametrize("delay", [0.0, 0.13, 0.31])
def test_age_compensation_is_exact_without_noise(delay: float) -> None:
    traj = circle()
    ex = make(traj=traj)
    sim = Sim(ex, start_pose(traj, dx=0.03), delay=delay)
    sim.run(6.0)
    # the controller's predicted base point is the true one at each command (exact arcs)
    errs = []
    for _ in range(200):
        t = sim.t
        zb_true = sim.zb()
        sim.run(1.0 / RATE)
        cmd = sim.cmds[-1][1]
        assert sim.cmds[-1][0] == pytest.approx(t)
        errs.append(math.hypot(cmd.estimate[0] - zb_true[0], cmd.estimate[1] - zb_true[1]))
    assert max(errs) < 1e-9


def test_age_compensation_constant_command_matches_closed_form() -> None:
    """Drive the executor's history by its own commands, then feed an old pose: prediction = arc."""
    traj = circle()
    ex = make(traj=traj)
    x0, y0, th0 = start_pose(traj)
    zb0 = (x0 + L * math.cos(th0), y0 + L * math.sin(th0))
    ex.on_pose(10.0, 10.0, zb0, th0)
    c0 = ex.command(10.0)
    assert c0.state == "running"
    # with e = 0 (start on the reference) the command at τ=0 is J⁻¹ ż_r; the robot runs it for 0.3 s
    v, w = c0.v, c0.w
    x, y, th = propagate_unicycle((x0, y0, th0), 10.0, 10.3, [(10.0, v, w)])
    # a pose stamped 10.3 delivered at 10.3 must give the same prediction as closed form
    ex2 = make(traj=traj)
    ex2.on_pose(10.0, 10.0, zb0, th0)
    ex2.command(10.0)
    hist = list(ex2._history)
    assert hist[-1][1:] == pytest.approx((v, w))
    pred = propagate_unicycle((x0, y0, th0), 10.0, 10.3, hist)
    assert pred == pytest.approx((x, y, th), abs=1e-12)


def test_override_last_command_is_what_the_age_compensation_integrates() -> None:
    """The public hook of the bag replay: the history holds the command actually sent."""
    traj = circle()
    ex = make(traj=traj)
    x0, y0, th0 = start_pose(traj)
    ex.on_pose(10.0, 10.0, (x0 + L * math.cos(th0), y0 + L * math.sin(th0)), th0)
    c0 = ex.command(10.0)
    assert c0.state == "running"
    v2, w2 = c0.v * 0.5, c0.w + 0.3  # "what went out" differs from what the executor computed
    # refused, nothing changed: another time than the last command's, non-finite values
    assert not ex.override_last_command(9.99, v2, w2)
    assert not ex.override_last_command(10.0, math.nan, w2)
    assert not ex.override_last_command(10.0, v2, math.inf)
    assert list(ex._history)[-1] == (10.0, c0.v, c0.w)
    assert ex.override_last_command(10.0, v2, w2)
    assert list(ex._history)[-1] == (10.0, v2, w2) and len(ex._history) == 1
    # the next tick predicts the pose of 10.0 forward with the overridden command (exact arc)
    c1 = ex.command(10.3)
    x, y, th = propagate_unicycle((x0, y0, th0), 10.0, 10.3, [(10.0, v2, w2)])
    assert c1.estimate == pytest.approx((x + L * math.cos(th), y + L * math.sin(th)), abs=1e-12)
    # a fresh executor (empty history) has nothing to override
    assert not make(traj=traj).override_last_command(10.0, 0.0, 0.0)


# ---------------------------------------------------------------------- closed loop behaviour


def test_closed_loop_converges_with_noise_and_delay() -> None:
    traj = circle(duration=25.0)
    ex = make(traj=traj, noise_v_max_mps=0.01, noise_w_max_radps=0.05)
    sim = Sim(ex, start_pose(traj, dx=0.05, dth=0.2), delay=0.05, noise=(0.01, 0.05))
    sim.run(40.0, until_state="finished")
    assert ex.state == "finished"
    zr = traj.xy[-1]
    zb = sim.zb()
    assert math.hypot(zr[0] - zb[0], zr[1] - zb[1]) < 0.01
    s = ex.summary()
    assert s["velocity_limit_violations"] == 0
    assert s["final_error_m"] < 0.01
    assert s["max_abs_v_mps"] <= 0.22 and s["max_abs_w_radps"] <= 2.84
    # the bound (3.8) is in force and holds for the measured error
    bounds = [c.bound for _, c in sim.cmds if c.bound is not None]
    assert bounds and all(b > 0 for b in bounds)
    # the summary's figures are those of the measured errors (a 5 cm start error: they vary, so
    # the RMS differs from the mean |e|)
    errs = np.array([e for _, e in ex._meas_errors])
    assert s["rms_error_m"] == pytest.approx(float(np.sqrt(np.mean(errs**2))), rel=1e-12)
    assert s["rms_error_m"] > 1.05 * float(np.mean(errs))
    assert s["max_error_m"] == pytest.approx(float(errs.max())) and s["final_error_m"] == errs[-1]


def test_non_finite_clock_is_a_stop_not_an_internal_error() -> None:
    traj = circle()
    ex = make(traj=traj)
    sim = Sim(ex, start_pose(traj))
    sim.run(2.0)
    for bad in (float("nan"), float("inf"), -float("inf")):
        c = ex.command(bad)
        assert (c.v, c.w) == (0.0, 0.0) and c.reason == "clock is not finite"
    assert ex.counters.internal_errors == 0
    sim.run(0.5)  # and the run goes on
    assert sim.cmds[-1][1].state == "running" and sim.cmds[-1][1].v != 0.0


def test_stale_pose_gives_zero_then_resumes() -> None:
    traj = circle()
    ex = make(traj=traj, pose_timeout_s=0.5)
    sim = Sim(ex, start_pose(traj))
    sim.run(3.0)
    assert sim.cmds[-1][1].state == "running"
    sim.deliver = False
    t_stop = sim.next_mocap - sim.mocap_period  # stamp of the last delivered pose
    sim.run(1.5)
    stale = [(t, c) for t, c in sim.cmds if c.state == "stale_pose"]
    assert stale
    t_first = stale[0][0]
    assert t_first - t_stop <= 0.5 + 1.0 / RATE + 1e-9
    assert all(c.v == 0.0 and c.w == 0.0 for _, c in stale)
    assert all(c.state == "stale_pose" for t, c in sim.cmds if t > t_first)
    tau_frozen = stale[-1][1].t
    assert stale[0][1].t == pytest.approx(tau_frozen)  # trajectory clock frozen meanwhile
    sim.deliver = True
    sim.run(1.0)
    assert sim.cmds[-1][1].state == "running"
    assert sim.cmds[-1][1].v != 0.0
    assert ex.status(sim.t)["stale_events"] == 1


def test_stale_pose_boundary_is_strict() -> None:
    """Dyadic ticks and 8 Hz poses (exact times): a pose exactly pose_timeout_s old is still used,
    the first tick strictly past it gives the zero (``>``, not ``>=``)."""
    traj = circle()
    ex = make(traj=traj, pose_timeout_s=0.5, rate_hz=128.0)
    sim = Sim(ex, start_pose(traj), mocap_hz=8.0, rate=128.0, t0=1024.0)
    sim.run(2.0)
    sim.deliver = False
    stamp = ex._pose.stamp
    sim.run(stamp + 0.5 - sim.t)  # the ticks before stamp + timeout
    assert sim.t - stamp == 0.5 and sim.cmds[-1][1].state == "running"
    c = ex.command(sim.t)
    assert c.state == "running" and c.v != 0.0
    c = ex.command(sim.t + 1.0 / 128.0)
    assert c.state == "stale_pose" and (c.v, c.w) == (0.0, 0.0)


def test_nan_and_out_of_order_poses_are_rejected() -> None:
    traj = circle()
    ex = make(traj=traj)
    sim = Sim(ex, start_pose(traj))
    sim.run(2.0)
    n = ex.counters.poses_accepted
    nan = float("nan")
    assert not ex.on_pose(sim.t, sim.t, (nan, 0.0), 0.0)
    assert not ex.on_pose(sim.t, sim.t, (0.0, 0.0), (0.0, 0.0, nan, 1.0))
    assert not ex.on_pose(nan, sim.t, (0.0, 0.0), 0.0)
    assert not ex.on_pose(sim.t, sim.t, (float("inf"), 0.0), 0.0)
    last = ex._pose.stamp
    assert not ex.on_pose(last, sim.t, (0.3, 0.3), 0.0)  # same stamp
    assert not ex.on_pose(last - 0.5, sim.t, (0.3, 0.3), 0.0)  # older
    assert not ex.on_pose(sim.t + 5.0, sim.t, (0.3, 0.3), 0.0)  # far future
    assert ex.counters.poses_accepted == n
    st = ex.status(sim.t)
    assert st["rejected_nonfinite"] == 4 and st["rejected_out_of_order"] == 2 and st["rejected_poses"] == 7
    sim.run(1.0)
    assert all(math.isfinite(c.v) and math.isfinite(c.w) for _, c in sim.cmds)
    assert sim.cmds[-1][1].state == "running"
    json.loads(to_json(st))  # strict JSON


@pytest.mark.parametrize("k,m,dx", [(50.0, 5.0, 1.0), (1e6, 100.0, 3.0), (1e3, 1e6, 50.0)])
def test_clamp_under_absurd_gains(k: float, m: float, dx: float) -> None:
    traj = circle()
    far = dict(max_start_error_m=100.0, arena_x_min_m=-100.0, arena_x_max_m=100.0)  # start dx away
    ex = make(traj=traj, k=k, m=m, **far)
    assert any("WARNING" in line for line in ex.pop_log()) or k * m <= 0.06
    sim = Sim(ex, start_pose(traj, dx=dx, dth=2.5))
    sim.run(4.0)
    vs = np.array([c.v for _, c in sim.cmds])
    ws = np.array([c.w for _, c in sim.cmds])
    assert np.all(np.isfinite(vs)) and np.all(np.isfinite(ws))
    assert np.max(np.abs(vs)) <= 0.22 and np.max(np.abs(ws)) <= 2.84
    assert ex.summary()["velocity_limit_violations"] == 0
    assert ex.counters.saturated > 0


def test_absurd_poses_never_give_bad_commands() -> None:
    ex = make(k=50.0, m=5.0)
    for i, p in enumerate([(1e300, -1e300), (1e-300, 0.0), (-1e308, 1e308)]):
        ex.on_pose(10.0 + i, 10.0 + i, p, 1e10)
        c = ex.command(10.0 + i)
        assert math.isfinite(c.v) and math.isfinite(c.w)
        assert abs(c.v) <= 0.22 and abs(c.w) <= 2.84


def test_end_of_trajectory_gives_zero() -> None:
    traj = circle(duration=3.0)
    ex = make(traj=traj)
    sim = Sim(ex, start_pose(traj))
    sim.run(3.5)
    fin = [(t, c) for t, c in sim.cmds if c.state == "finished"]
    assert fin
    assert all(c.v == 0.0 and c.w == 0.0 for _, c in fin)
    t0 = next(t for t, c in sim.cmds if c.state == "running")
    assert fin[0][0] - t0 == pytest.approx(3.0, abs=2.0 / RATE)
    assert ex.summary()["state"] == "finished"


def test_clock_backwards_resets_and_continues() -> None:
    traj = circle()
    ex = make(traj=traj)
    sim = Sim(ex, start_pose(traj))
    sim.run(2.0)
    assert sim.cmds[-1][1].state == "running"
    c = ex.command(sim.t - 10.0)  # e.g. a bag loop under /use_sim_time
    assert (c.v, c.w) == (0.0, 0.0)
    assert ex.state == "waiting" and ex.counters.time_resets == 1
    assert "backwards" in ex.reason
    # poses at the new (earlier) time are accepted again and the run restarts from the beginning
    sim.t -= 10.0
    sim.next_mocap = sim.t
    sim.queue.clear()
    sim.run(1.0)
    assert sim.cmds[-1][1].state == "running"
    assert sim.cmds[-1][1].t < 1.1
    assert sim.cmds[-1][1].v != 0.0 and sim.cmds[-1][1].reason == "tracking"
    assert ex.counters.internal_errors == 0
    assert not [line for line in ex.pop_log() if line.startswith("error")]
    # and again: a second jump, then the run to the end
    ex.command(sim.t - 10.0)
    sim.t -= 10.0
    sim.next_mocap = sim.t
    sim.queue.clear()
    sim.run(25.0, until_state="finished")
    assert ex.state == "finished" and ex.counters.time_resets == 2 and ex.counters.internal_errors == 0


def test_multi_segment_stops_and_continues() -> None:
    traj = circle(duration=6.0, segment_split=3.0)
    ex = make(traj=traj, segment_pause_s=0.5)
    sim = Sim(ex, start_pose(traj))
    sim.run(10.0, until_state="finished")
    states = [c.state for _, c in sim.cmds]
    assert "paused" in states and states[-1] == "finished"
    paused = [(t, c) for t, c in sim.cmds if c.state == "paused"]
    assert all(c.v == 0.0 and c.w == 0.0 for _, c in paused)
    assert paused[-1][0] - paused[0][0] == pytest.approx(0.5, abs=2.0 / RATE)
    # the start service resumes early
    ex2 = make(traj=traj, segment_pause_s=100.0)
    sim2 = Sim(ex2, start_pose(traj))
    sim2.run(5.0, until_state="paused")
    sim2.run(0.5)
    assert sim2.cmds[-1][1].state == "paused"
    assert ex2.start(sim2.t)[0]
    sim2.run(0.2)
    assert sim2.cmds[-1][1].state == "running"


def test_start_on_service() -> None:
    traj = circle()
    ex = make(traj=traj, start_on="service")
    sim = Sim(ex, start_pose(traj))
    sim.run(1.0)
    assert sim.cmds[-1][1].state == "ready" and sim.cmds[-1][1].v == 0.0
    ok, _ = ex.start(sim.t)
    assert ok
    sim.run(0.5)
    assert sim.cmds[-1][1].state == "running"
    assert ex.start(sim.t) == (False, "already running")


@pytest.mark.parametrize("source", ["two_points", "estimate"])
def test_other_heading_sources_track(source: str) -> None:
    traj = circle(duration=20.0)
    ex = make(traj=traj, heading_source=source)
    sim = Sim(ex, start_pose(traj, dx=0.03, dth=0.1), delay=0.05, noise=(0.005, 0.03))
    sim.run(25.0, until_state="finished")
    assert ex.state == "finished"
    zr, zb = traj.xy[-1], sim.zb()
    assert math.hypot(zr[0] - zb[0], zr[1] - zb[1]) < 0.015
    # heading used vs truth at the end of the run
    th_used = [c.theta for _, c in sim.cmds if c.theta is not None][-1]
    assert abs(math.remainder(th_used - sim.th, 2 * math.pi)) < 0.2


def test_open_loop_runs_the_model_from_the_start_pose() -> None:
    traj = circle(duration=5.0)
    ex = make("open_loop", traj=traj)
    sim = Sim(ex, start_pose(traj, dx=0.02))
    sim.run(6.0, until_state="finished")
    assert ex.state == "finished"
    # no feedback: the initial 2 cm offset persists (noiseless robot = model)
    zr, zb = traj.xy[-1], sim.zb()
    assert 0.005 < math.hypot(zr[0] - zb[0], zr[1] - zb[1]) < 0.05
    est = [c.estimate for _, c in sim.cmds if c.estimate is not None][-1]
    assert math.hypot(est[0] - zb[0], est[1] - zb[1]) < 1e-3  # model = robot without noise
