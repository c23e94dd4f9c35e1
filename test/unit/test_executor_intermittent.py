"""Unit tests of the pure executor with the intermittent controller: requests, error, watchdog, lead."""

from __future__ import annotations

import math
from typing import Tuple

import pytest
from executor_sim import RATE, L, Sim, circle, make, start_pose  # test/unit/executor_sim.py

from trajectory_tracking.executor import (
    Executor,
)
from trajectory_tracking.intermittent import IntermittentPolicy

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
