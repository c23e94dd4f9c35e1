"""Unit tests of the pure executor (no ROS): a tiny exact-arc robot plays the graph."""

from __future__ import annotations

import json
import math
import re
from typing import List, Optional, Tuple

import numpy as np
import pytest

from trajectory_tracking.errors import ParameterError, TrajectoryTooFastError
from trajectory_tracking.executor import (
    Command,
    Executor,
    ExecutorParams,
    RollingStats,
    propagate_unicycle,
    to_json,
    write_run_outputs,
    yaw_from_quaternion,
)
from trajectory_tracking.intermittent import IntermittentPolicy
from trajectory_tracking.trajectory import Trajectory

L = 0.0476
RATE = 120.0


def circle(duration: float = 20.0, radius: float = 0.5, speed: float = 0.07, dt: float = 0.05,
           segment_split: Optional[float] = None) -> Trajectory:
    t = np.arange(0.0, duration + 1e-9, dt)
    s = speed * t / radius
    xy = np.stack([radius * np.cos(s), radius * np.sin(s)], axis=1)
    seg = None
    if segment_split is not None:
        seg = (t > segment_split).astype(int)
        # the stop between the segments: hold a moment
        t = t + np.where(seg > 0, 0.5, 0.0)
    return Trajectory.from_arrays(t, xy, seg, source="test circle")


def start_pose(traj: Trajectory, dx: float = 0.0, dth: float = 0.0) -> Tuple[float, float, float]:
    v0 = traj.velocity()[0]
    th = math.atan2(v0[1], v0[0]) + dth
    zb = traj.xy[0] + np.array([dx, 0.0])
    return float(zb[0] - L * math.cos(th)), float(zb[1] - L * math.sin(th)), th


class Sim:
    """Exact-arc unicycle, 10 Hz mocap with delay, commands at 120 Hz."""

    def __init__(self, ex: Executor, state: Tuple[float, float, float], delay: float = 0.0,
                 mocap_hz: float = 10.0, noise: Tuple[float, float] = (0.0, 0.0), seed: int = 0,
                 on_request: bool = False, rate: float = RATE, t0: float = 1000.0) -> None:
        self.ex = ex
        self.rate = rate
        self.x, self.y, self.th = state
        self.delay = delay
        self.mocap_period = 1.0 / mocap_hz
        self.noise = noise
        self.rng = np.random.default_rng(seed)
        self.on_request = on_request
        self.requested = False
        self.t = t0  # arbitrary clock origin
        self.next_mocap = self.t
        self.queue: List[Tuple[float, float, Tuple[float, float], float, Tuple[float, float]]] = []
        self.cmds: List[Tuple[float, Command]] = []
        self.deliver = True
        self.transmissions = 0

    def zb(self) -> Tuple[float, float]:
        return self.x + L * math.cos(self.th), self.y + L * math.sin(self.th)

    def run(self, duration: float, until_state: Optional[str] = None) -> None:
        end = self.t + duration
        h = 1.0 / self.rate
        while self.t < end - 1e-12:
            while self.t >= self.next_mocap - 1e-9:
                if self.deliver and (not self.on_request or self.requested):
                    self.queue.append((self.next_mocap + self.delay, self.next_mocap, self.zb(), self.th,
                                       (self.x, self.y)))
                    self.requested = False
                    self.transmissions += 1
                self.next_mocap += self.mocap_period
            for item in [q for q in self.queue if q[0] <= self.t + 1e-9]:
                self.queue.remove(item)
                self.ex.on_pose(item[1], self.t, item[2], item[3])
                self.ex.on_zc_pose(item[1], self.t, item[4])
            cmd = self.ex.command(self.t)
            assert self.ex.counters.internal_errors == 0, self.ex.log
            self.cmds.append((self.t, cmd))
            if cmd.request:
                self.requested = True
            if until_state is not None and cmd.state == until_state:
                return
            nv = self.noise[0] * math.sin(1.3 * self.t)
            nw = self.noise[1] * math.sin(0.7 * self.t + 1.0)
            moving = cmd.v != 0.0 or cmd.w != 0.0
            v, w = cmd.v + (nv if moving else 0.0), cmd.w + (nw if moving else 0.0)
            self.x, self.y, self.th = propagate_unicycle((self.x, self.y, self.th), 0.0, h, [(0.0, v, w)])
            self.t += h


def make(controller: str = "robust", traj: Optional[Trajectory] = None, **kw: object) -> Executor:
    params = ExecutorParams.from_mapping({"controller": controller, **kw})
    return Executor(params, traj if traj is not None else circle())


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


# ---------------------------------------------------------------------- intermittent


def test_intermittent_requests_follow_the_policy() -> None:
    traj = circle(duration=30.0)
    kw = dict(epsilon_m=0.01, p=0.25, noise_v_max_mps=0.005, noise_w_max_radps=0.05)
    ex = make("intermittent", traj=traj, **kw)
    sim = Sim(ex, start_pose(traj, dx=0.05), on_request=True, noise=(0.004, 0.04))
    sim.run(31.0, until_state="finished")
    pol = IntermittentPolicy(l=L, n_v_max=0.005, n_w_max=0.05, epsilon=0.01, p=0.25, v_r=traj.speed_max)
    triggers = [(t, c) for t, c in sim.cmds if c.trigger]
    requests = [t for t, c in sim.cmds if c.request and c.state == "running"]
    assert len(triggers) >= 3
    # each request (after the first trigger) is at the plan's t_next of the trigger before it
    for (t_k, c_k), (t_k1, _) in zip(triggers, triggers[1:]):
        plan = pol.plan(t_k, c_k.e_norm)
        first_req = min(r for r in requests if r > t_k)
        assert first_req == pytest.approx(float(plan.t_next), abs=1.0 / RATE + 1e-9)
        assert t_k1 >= first_req
    # far fewer measurements than the 10 Hz stream; the model error stays under e_upper (4.14)
    assert sim.transmissions < 0.25 * 10 * 30
    assert ex.summary()["triggers"] == len(triggers) + 1  # + the first measurement at the start
    s = ex.status(sim.t)
    assert s["eps_reached_t_ros"] is not None
    assert ex.counters.limit_violations == 0


def test_intermittent_error_stays_under_eps_after_t_n() -> None:
    traj = circle(duration=40.0)
    eps = 0.02
    ex = make("intermittent", traj=traj, epsilon_m=eps, p=0.25, noise_v_max_mps=0.01, noise_w_max_radps=0.1)
    sim = Sim(ex, start_pose(traj, dx=0.06), on_request=True, noise=(0.008, 0.08))
    errs = []
    while ex.state != "finished" and sim.t < 1100.0:
        sim.run(0.05)
        t, c = sim.cmds[-1]
        if c.reference is not None:
            zb = sim.zb()
            errs.append((t, math.hypot(c.reference[0] - zb[0], c.reference[1] - zb[1])))
    t_n = ex.status(sim.t)["eps_reached_t_ros"]
    assert t_n is not None
    after = [e for t, e in errs if t > t_n]
    assert after and max(after) <= eps
    assert sim.transmissions < 10 * 40 / 2


#: Intermittent watchdog tests: the executor's pose_timeout_s (a request unanswered this long
#: stops the robot) and a dyadic tick (1/128 s) and clock origin, so that tick times, their
#: differences and the timeout are exact in floating point and the boundary tick is decidable.
WATCHDOG_TIMEOUT_S = 0.5
DYADIC_RATE_HZ = 128.0
DYADIC_T0_S = 1024.0


def _silence_mid_interval(ex: Executor, sim: Sim, n_triggers: int = 3) -> Tuple[float, float]:
    """Run until ``n_triggers`` measurements were used, then silence the link halfway to the next
    request; returns ``(t_silenced, t_next)`` (``t_next``: the plan's next trigger time)."""
    while ex.counters.triggers < n_triggers:
        sim.run(1.0 / sim.rate)
        assert sim.t < 1100.0, "too few triggers"
    plan = ex._plan
    assert plan is not None and ex.state == "running"
    t_req = plan.t_next - ex.params.request_lead_s
    assert t_req - sim.t > 4.0 / sim.rate, "interval too short to silence the link inside it"
    sim.run(0.5 * (t_req - sim.t))  # mid-interval
    sim.deliver = False
    return sim.t, float(plan.t_next)


def _first_stale(sim: Sim, after: float) -> float:
    return next(t for t, c in sim.cmds if t > after and c.state == "stale_pose")


@pytest.mark.parametrize("rate", [RATE, DYADIC_RATE_HZ])
def test_intermittent_watchdog_fires_within_its_timeout_not_before(rate: float) -> None:
    """The link goes silent mid-interval: the next request is unanswered; the first zero command
    comes at the first tick more than pose_timeout_s after that request (within one period), every
    command before it tracks, every one after it is zero, requests go on every request_retry_s,
    and tracking resumes when the link answers again."""
    traj = circle(duration=40.0)
    ex = make("intermittent", traj=traj, pose_timeout_s=WATCHDOG_TIMEOUT_S, rate_hz=rate)
    sim = Sim(ex, start_pose(traj, dx=0.05), on_request=True, rate=rate, t0=DYADIC_T0_S)
    t_silent, t_next = _silence_mid_interval(ex, sim)
    sim.run(WATCHDOG_TIMEOUT_S + (t_next - sim.t) + 1.0)
    period = 1.0 / rate
    t_req = next(t for t, c in sim.cmds if t > t_silent and c.request)
    assert t_req == pytest.approx(t_next, abs=period + 1e-9)  # the policy's request, unanswered
    t_stale = _first_stale(sim, t_silent)
    waited = t_stale - t_req
    assert WATCHDOG_TIMEOUT_S < waited <= WATCHDOG_TIMEOUT_S + period + 1e-9, waited
    before = [c for t, c in sim.cmds if t_silent < t < t_stale]
    assert before and all(c.state == "running" and (c.v, c.w) != (0.0, 0.0) for c in before)
    after = [(t, c) for t, c in sim.cmds if t >= t_stale]
    assert all(c.state == "stale_pose" and (c.v, c.w) == (0.0, 0.0) for _, c in after)
    retries = [t for t, c in after if c.request]
    assert len(retries) >= 2
    assert all(b - a == pytest.approx(ex.params.request_retry_s, abs=period + 1e-9)
               for a, b in zip(retries, retries[1:]))
    assert ex.counters.stale_events == 1
    sim.deliver = True
    sim.run(1.0)
    assert ex.state == "running" and sim.cmds[-1][1].v != 0.0


def test_intermittent_watchdog_boundary_is_strict() -> None:
    """Exact tick arithmetic: at ``t_req + pose_timeout_s`` the robot still tracks; the first tick
    strictly past it is the zero (``>``, not ``>=``: one tick later, never earlier)."""
    traj = circle(duration=40.0)
    ex = make("intermittent", traj=traj, pose_timeout_s=WATCHDOG_TIMEOUT_S, rate_hz=DYADIC_RATE_HZ)
    sim = Sim(ex, start_pose(traj, dx=0.05), on_request=True, rate=DYADIC_RATE_HZ, t0=DYADIC_T0_S)
    t_silent, _ = _silence_mid_interval(ex, sim)
    while not any(c.request for t, c in sim.cmds if t > t_silent):
        sim.run(1.0 / DYADIC_RATE_HZ)
    t_req = sim.cmds[-1][0]
    assert sim.cmds[-1][1].request and ex._awaiting_since == t_req
    sim.run(WATCHDOG_TIMEOUT_S - 1.0 / DYADIC_RATE_HZ)  # the ticks after t_req, before t_req + timeout
    assert sim.t - t_req == WATCHDOG_TIMEOUT_S  # exact: dyadic ticks
    c = ex.command(sim.t)  # age exactly pose_timeout_s: not yet
    assert c.state == "running" and (c.v, c.w) != (0.0, 0.0)
    c = ex.command(sim.t + 1.0 / DYADIC_RATE_HZ)  # the first tick strictly past it
    assert c.state == "stale_pose" and (c.v, c.w) == (0.0, 0.0)


@pytest.mark.parametrize("lead", [0.1, 0.25])
def test_intermittent_request_lead_makes_the_sample_arrive_at_the_trigger(lead: float) -> None:
    """``request_lead_s``: each request goes out ``lead`` before the plan's ``t_next``; with a link
    delay equal to the lead the measurement is used at ``t_next`` (within two ticks), so the
    decrease (4.19) the plan guarantees is the one in force at the actual trigger:
    ``e_upper_k(t_{k+1}) ≤ ‖e(t_k)‖ − b₁² / (4 b₂) + b₂ (2 h)²`` in case 1, and the measured
    ``‖e(t_{k+1})‖`` is under ``e_upper_k(t_{k+1})`` (4.14)."""
    traj = circle(duration=30.0)
    noise = dict(noise_v_max_mps=0.005, noise_w_max_radps=0.05)
    ex = make("intermittent", traj=traj, epsilon_m=0.01, p=0.25, request_lead_s=lead, **noise)
    # motion capture at the command rate: the sample is taken at the request's tick
    sim = Sim(ex, start_pose(traj, dx=0.05), delay=lead, mocap_hz=RATE, on_request=True, noise=(0.004, 0.04))
    sim.run(31.0, until_state="finished")
    pol = IntermittentPolicy(l=L, n_v_max=0.005, n_w_max=0.05, epsilon=0.01, p=0.25, v_r=traj.speed_max)
    h = 1.0 / RATE
    triggers = [(t, c) for t, c in sim.cmds if c.trigger]
    requests = [t for t, c in sim.cmds if c.request and c.state == "running"]
    assert len(triggers) >= 5
    case1 = 0
    for (t_k, c_k), (t_k1, c_k1) in zip(triggers, triggers[1:]):
        plan = pol.plan(t_k, c_k.e_norm)
        t_next = float(plan.t_next)
        first_req = min(r for r in requests if r > t_k)
        if t_next - lead > t_k + h:
            assert first_req == pytest.approx(t_next - lead, abs=h + 1e-9)  # lead before t_next
        assert t_next - h - 1e-9 <= t_k1 <= t_next + 2 * h + 1e-9  # used at t_next, not 2 lead late
        e_up = float(plan.e_upper(t_k1))
        assert c_k1.e_norm <= e_up + 1e-9  # (4.14) at the trigger
        if plan.case == 1:
            case1 += 1
            guaranteed = c_k.e_norm - float(plan.b1) ** 2 / (4.0 * float(plan.b2))  # (4.19)
            assert e_up <= guaranteed + float(plan.b2) * (2 * h) ** 2 + 1e-12
    assert case1 >= 2
    assert ex.counters.stale_events == 0 and ex.counters.limit_violations == 0


# ---------------------------------------------------------------------- outputs


def test_status_and_outputs(tmp_path: object) -> None:
    traj = circle(duration=2.0)
    ex = make(traj=traj)
    sim = Sim(ex, start_pose(traj, dx=0.01))
    sim.run(2.5)
    st = ex.status(sim.t)
    for key in ("state", "t", "e_norm", "bound", "transmissions_used", "rejected_poses", "rate_hz"):
        assert key in st
    paths = write_run_outputs(ex, str(tmp_path), extra={"rate_hz_achieved": 120.0}, figure=True)
    head = open(paths["csv"]).readline().strip().split(",")
    assert head[:4] == ["t", "ros_time", "ref_x", "ref_y"] and "trigger" in head
    summ = json.load(open(paths["summary"]))
    assert summ["velocity_limit_violations"] == 0 and summ["rate_hz_achieved"] == 120.0
    assert open(paths["figure"], "rb").read(4) == b"\x89PNG"


def test_status_carries_the_parameters_a_report_needs() -> None:
    """STATUS_PARAMS with the gains: the report checks (2.15), (3.8), (4.14), (4.25) from a bag."""
    traj = circle(duration=2.0)
    given = {"epsilon_m": 0.04, "v_max_mps": 0.2, "w_max_radps": 2.5, "l_m": 0.05, "p": 0.3,
             "noise_v_max_mps": 0.02, "noise_w_max_radps": 0.15, "delay_s": 0.1, "delay_bound_s": 0.08}
    ex = make("intermittent", traj=traj, k=1.5, m=0.05, **given)
    st = ex.status(0.0)
    assert {key: st[key] for key in given} == given
    assert (st["controller"], st["k"], st["m"]) == ("intermittent", 1.5, 0.05)
    json.loads(to_json(st))
    # the constant part is built once and is not shared with the caller's dictionaries
    st["p"] = 0.9
    assert ex.status(1.0)["p"] == 0.3
    # tuned gains are the ones in force
    st = make(traj=traj).status(0.0)
    assert st["k"] == 1.0 and st["m"] > 0 and st["p"] == 0.25 and st["controller"] == "robust"


def test_open_loop_waits_for_the_start_pose_or_the_service() -> None:
    traj = circle(duration=2.0)
    ex = make("open_loop", traj=traj)
    assert ex.command(5.0).state == "waiting"
    assert ex.command(6.0).state == "waiting"
    ok, msg = ex.start(6.0)
    assert ok and "no pose" in msg
    c = ex.command(6.01)
    assert c.state == "running" and c.estimate == pytest.approx(tuple(traj.xy[0]))


def test_a_late_pose_callback_is_not_a_clock_jump() -> None:
    traj = circle()
    ex = make(traj=traj)
    sim = Sim(ex, start_pose(traj))
    sim.run(1.0)
    zb = sim.zb()
    assert ex.on_pose(sim.t - 0.05, sim.t - 0.01, zb, sim.th)  # clock read 10 ms before the last tick
    assert ex.counters.time_resets == 0 and ex.state == "running"


def test_a_too_fast_topic_trajectory_is_only_refused() -> None:
    ex = make(traj=circle())
    with pytest.raises(TrajectoryTooFastError):
        ex.set_trajectory(circle(duration=5.0, speed=0.5), fatal=False)
    assert ex.state == "waiting" and ex.trajectory is not None


# The node tests need ROS (rospy and the message packages, Debian python3-rospy etc.): they are
# marked `ros` (the Python 3.8 core run deselects them) and import it outright. Never an
# importorskip here: a broken import of the package's own node module must fail these tests.


@pytest.mark.ros
def test_trajectory_from_path_message() -> None:
    import rospy
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path

    from trajectory_tracking.nodes.executor import trajectory_from_path

    path = Path()
    for i in range(5):
        ps = PoseStamped()
        ps.header.stamp = rospy.Time.from_sec(100.0 + 0.5 * i)
        ps.pose.position.x, ps.pose.position.y = 0.1 * i, 0.0
        path.poses.append(ps)
    traj = trajectory_from_path(path)
    assert traj.t[0] == 0.0 and traj.t_end == pytest.approx(2.0)
    assert traj.speed_max == pytest.approx(0.2)
    path.poses = path.poses[:1]
    with pytest.raises(Exception, match="at least two"):
        trajectory_from_path(path)


# ---------------------------------------------------------------------- node: XML-RPC shutdown patch


@pytest.mark.ros
def test_zero_before_xmlrpc_shutdown_wraps_and_degrades_safely(monkeypatch: pytest.MonkeyPatch) -> None:
    """The patch of rospy internals: hook first, original after; missing internals: no patch."""
    import types

    import rospy.impl

    from trajectory_tracking.nodes import executor as node
    calls: List[object] = []

    class Handler:
        def shutdown(self, caller_id: str, msg: str = "") -> Tuple[int, str, int]:
            calls.append(("orig", caller_id, msg))
            return 1, "shutdown", 0

    fake = types.SimpleNamespace(ROSHandler=Handler)
    monkeypatch.setattr(rospy.impl, "masterslave", fake, raising=False)
    assert node.zero_before_xmlrpc_shutdown(lambda: calls.append("hook"))
    assert node.zero_before_xmlrpc_shutdown(lambda: calls.append("hook"))  # twice: wraps the original once
    assert Handler().shutdown("/rosnode", "bye") == (1, "shutdown", 0)
    assert calls == ["hook", ("orig", "/rosnode", "bye")]
    calls.clear()

    def boom() -> None:
        raise RuntimeError("publisher gone")

    assert node.zero_before_xmlrpc_shutdown(boom)
    assert Handler().shutdown("/rosnode") == (1, "shutdown", 0)  # a failing hook: shutdown still runs
    assert calls == [("orig", "/rosnode", "")]
    # rospy without ROSHandler.shutdown, or without ROSHandler: nothing patched, False
    class Bare:
        pass

    monkeypatch.setattr(rospy.impl, "masterslave", types.SimpleNamespace(ROSHandler=Bare))
    assert not node.zero_before_xmlrpc_shutdown(lambda: None)
    assert not hasattr(Bare, "shutdown")
    monkeypatch.setattr(rospy.impl, "masterslave", types.SimpleNamespace())
    assert not node.zero_before_xmlrpc_shutdown(lambda: None)
    # the real rospy class has it (restored after the test)
    monkeypatch.undo()
    from rospy.impl import masterslave

    monkeypatch.setattr(masterslave.ROSHandler, "shutdown", masterslave.ROSHandler.shutdown)
    assert node.zero_before_xmlrpc_shutdown(lambda: None)
    assert masterslave.ROSHandler.shutdown._tt_original is not None


# ---------------------------------------------------------------------- node: final clamp, parameters


@pytest.mark.ros
def test_node_every_cmd_vel_goes_through_the_clamp(monkeypatch: pytest.MonkeyPatch) -> None:
    """The node builds every cmd_vel with ``_twist`` (model.clamp_command): tick, zeros, shutdown, error."""
    import inspect
    import re
    import threading
    import types

    from trajectory_tracking.model import RobotLimits
    from trajectory_tracking.nodes import executor as node
    lim = RobotLimits(v_max=0.22, w_max=2.84, l=0.0476)
    for (v, w), (ve, we) in {(1.0, -5.0): (0.22, -2.84), (float("nan"), float("inf")): (0.0, 0.0),
                             (-0.1, 0.5): (-0.1, 0.5), (0.0, 0.0): (0.0, 0.0)}.items():
        msg = node._twist(v, w, lim)
        assert (msg.linear.x, msg.angular.z) == (ve, we)
    # statically: a Twist is built only in _twist, and every cmd_vel publication is a _twist, in
    # every module of the node (the subscriptions, the publications, the loop, the end of a run)
    from trajectory_tracking.nodes import executor_end, executor_loop, executor_publish
    src = "".join(inspect.getsource(mod) for mod in (node, executor_publish, executor_loop, executor_end))
    assert src.count("Twist()") == 1
    cmd_pubs = re.findall(r"(?:pub_cmd|\bpub)\.publish\(([^\n]*)", src)
    assert len(cmd_pubs) == 4 and all(a.startswith("_twist(") for a in cmd_pubs), cmd_pubs
    # the shutdown path: zeros through the clamp, once (the second hook publishes nothing)
    sent: List[Tuple[float, float]] = []
    fake = types.SimpleNamespace(
        pub_lock=threading.Lock(), stopping=False, done=threading.Event(), limits=lim,
        pub_cmd=types.SimpleNamespace(publish=lambda m: sent.append((m.linear.x, m.angular.z))))
    fake.publish_zero = lambda times=3, spacing_s=0.02: node.ExecutorNode.publish_zero(fake, times, 0.0)
    node.ExecutorNode.on_shutdown(fake)
    node.ExecutorNode.on_shutdown(fake)
    assert sent == [(0.0, 0.0)] * 5 and fake.stopping and fake.done.is_set()


@pytest.mark.ros
def test_node_loop_parameters_out_of_range_are_errors(monkeypatch: pytest.MonkeyPatch) -> None:
    """Out-of-range loop parameters name the parameter (no silent clamp); throttles after a clock jump."""
    import rospy

    from trajectory_tracking.errors import TrackingError
    from trajectory_tracking.nodes import executor as node
    for name, value, want in [("catchup_s", -0.1, ">= 0"), ("phase_lock_max_us", -150.0, ">= 0"),
                              ("pull_in_us", -1.0, ">= 0"), ("phase_lock_target_us", float("nan"), "finite"),
                              ("status_rate_hz", 0.0, "> 0"), ("marker_rate_hz", -2.0, "> 0"),
                              ("loop", "fast", "one of monotonic, rate, timer"),
                              ("catchup_margin_us", 0.0, "> 0"),
                              ("catchup_margin_us", 9000.0, "<= the period"),
                              ("phase_lock_gain", 1.5, "<= 1"), ("phase_lock_gain", 0.0, "> 0")]:
        values = {"~" + name: value}
        monkeypatch.setattr(rospy, "get_param", lambda n, default=None, v=values: v.get(n, default))
        monkeypatch.setattr(rospy, "has_param", lambda n, v=values: n in v)
        # the node's own parameters are read before any publisher or subscriber is made
        with pytest.raises(TrackingError, match=rf"^~{name}: must be {re.escape(want)}"):
            node.ExecutorNode(None, None)
    # status/reference/marker throttles: due after the period, and at once after a backwards jump
    assert node._due(10.1, 10.0, 0.1 - 1e-12) and not node._due(10.05, 10.0, 0.1)
    assert node._due(9.5, 10.0, 0.1)


def test_rolling_stats_percentiles_at_once() -> None:
    """``percentiles`` (the node's 10 Hz status) equals the single-percentile calls, also centred."""
    rng = np.random.default_rng(3)
    st = RollingStats(500)
    assert st.percentiles((50, 99)) is None
    for x in rng.normal(1 / 120, 1e-4, 800):
        st.add(float(x))
    st.add(float("nan"))  # ignored
    kept = np.array(list(st._buf))
    assert kept.size == 500
    assert st.percentiles((50, 99, 100)) == [st.percentile(50), st.percentile(99), st.percentile(100)]
    jit = st.percentiles((50, 99, 100), center=1 / 120)
    assert jit == [float(np.percentile(np.abs(kept - 1 / 120), q)) for q in (50, 99, 100)]


@pytest.mark.ros
@pytest.mark.parametrize("params,want", [
    ({"~cmd_vel_topic": 5}, "~cmd_vel_topic: must be a non-empty legal ROS topic name"),
    ({"~k": -1.0}, "k: must be > 0"),
    ({"~catchup_s": -1.0}, "~catchup_s: must be >= 0"),
    ({"~mode": "closed_loop"}, "~mode was renamed to ~controller (closed_loop -> robust, intermittent ->"),
    ({"~mode": "intermittent", "~controller": "intermittent"}, "set controller: intermittent"),
])
def test_node_bad_parameter_exits_2_publishing_only_clamped_zeros(
    monkeypatch: pytest.MonkeyPatch, params: dict, want: str
) -> None:
    """``main`` with a bad parameter: exit status 2, the error names it, only zeros on ``cmd_vel``."""
    import rospy

    from trajectory_tracking.nodes import executor as node
    sent: List[Tuple[str, float, float]] = []
    fatal: List[str] = []

    class Pub:
        def __init__(self, name: str, *_a: object, **_k: object) -> None:
            self.name = name

        def get_num_connections(self) -> int:
            return 1

        def publish(self, msg: object) -> None:
            if hasattr(msg, "linear"):
                sent.append((self.name, msg.linear.x, msg.angular.z))  # type: ignore[attr-defined]

    monkeypatch.setattr(rospy, "init_node", lambda *a, **k: None)
    monkeypatch.setattr(rospy, "Publisher", Pub)
    monkeypatch.setattr(rospy, "get_param", lambda n, default=None: params.get(n, default))
    monkeypatch.setattr(rospy, "has_param", lambda n: n in params)
    monkeypatch.setattr(rospy, "get_name", lambda: "/executor")
    monkeypatch.setattr(rospy, "logfatal", lambda fmt, *a: fatal.append(fmt % a))
    monkeypatch.setattr(rospy, "is_shutdown", lambda: False)
    monkeypatch.setattr(node.time, "sleep", lambda s: None)
    assert node.main([]) == node.EXIT_ERROR
    assert len(fatal) == 1 and want in fatal[0] and "robot kept stopped" in fatal[0]
    assert sent and all(s == ("cmd_vel", 0.0, 0.0) for s in sent)


@pytest.mark.ros
def test_the_run_outputs_are_written_without_the_lock(monkeypatch: pytest.MonkeyPatch,
                                                      tmp_path: object) -> None:
    """The end of a run copies it under the node's lock and writes the files after releasing it.

    The loop (which takes that lock every tick) goes on meanwhile; the node waits for the files
    before it exits (``join_finish``).
    """
    import threading
    import time
    import types
    from typing import Any, Dict

    import rospy

    from trajectory_tracking.executor import RunOutputs
    from trajectory_tracking.nodes import executor_end

    traj = circle()
    ex = make(traj=traj)
    Sim(ex, start_pose(traj)).run(3.0)
    lock = threading.RLock()
    seen: List[bool] = []

    def slow_write(run: Any, out: str, extra: Any = None) -> Dict[str, str]:
        got: List[bool] = []
        def other_thread() -> None:  # a tick's lock, taken from the loop's thread
            got.append(lock.acquire(timeout=0.5))
            if got[-1]:
                lock.release()

        th = threading.Thread(target=other_thread)
        th.start()
        th.join()
        seen.append(got == [True] and isinstance(run, RunOutputs) and len(run.records) == len(ex.records))
        time.sleep(0.3)  # matplotlib's seconds, shortened
        return {}

    monkeypatch.setattr(executor_end, "write_run_outputs", slow_write)
    monkeypatch.setattr(rospy, "get_time", lambda: 10.0)
    fake = types.SimpleNamespace(lock=lock, ex=ex, output_dir=str(tmp_path), exit_on_finish=False,
                                 done=threading.Event(), finish_thread=None,
                                 publish_zero=lambda *a, **k: None, status_dict=lambda now: {})
    fake.finish = lambda: executor_end.RunEnd.finish(fake)
    fake._finish_after = lambda prev: executor_end.RunEnd._finish_after(fake, prev)
    executor_end.RunEnd.start_finish(fake)
    first = fake.finish_thread
    executor_end.RunEnd.start_finish(fake)  # a second end waits for the first one's files
    assert fake.finish_thread is not first
    t0 = time.monotonic()
    with lock:  # what a tick does: not blocked by the writing
        assert time.monotonic() - t0 < 0.2
    executor_end.RunEnd.join_finish(fake, 5.0)
    assert not fake.finish_thread.is_alive() and not first.is_alive() and seen == [True, True]
