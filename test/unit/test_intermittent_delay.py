"""The intermittent policy under a known measurement-delay bound Δ: (D.1)-(D.9) of docs/THEORY.md.

Formulas reduce to Chapter 4's at Δ = 0; Monte Carlo (Experiment 7's noise levels, late
measurements) shows the extended bound (D.3)/(D.4) is never crossed and ‖e‖ ≤ ε after the
extended count (D.9), while Chapter 4's (4.14) under the same delays is crossed.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Dict, List, Tuple

import numpy as np
import pytest

from trajectory_tracking import trajectory as trajmod
from trajectory_tracking.errors import ParameterError
from trajectory_tracking.experiments.exp67 import EXP7_L_M, EXP7_LEVELS, exp7_initial_offsets
from trajectory_tracking.intermittent import (
    IntermittentPolicy,
    TriggerPlan,
    b_coefficients,
    e_upper,
    guaranteed_decrease,
)
from trajectory_tracking.intermittent_delay import (
    DelayedPolicy,
    delayed_bound,
    delayed_decrease,
    drift_at_application,
)
from trajectory_tracking.noise import NoiseModel
from trajectory_tracking.simulation import simulate

TRIALS = 200
SEED = 7
TOL = 1e-9  # euler_base: no integrator remainder, float rounding only
EXP7_P = 0.0
# (actual delay [s], bound Δ [s]); the lane change's step is 0.08 s: 0.2 s -> 2 steps (0.16 s)
DELAYS = ((0.2, 0.2), (0.08, 0.1), (0.4, 0.4))

# Experiment 6's policy for the formula checks
L, V_R, N_V, N_W, EPS, P = 0.3, 1.0, 0.1, 0.1 / 0.3, 0.2, 0.25


def base_policy(**kw: float) -> IntermittentPolicy:
    args = {"l": L, "n_v_max": N_V, "n_w_max": N_W, "epsilon": EPS, "p": P, "v_r": V_R}
    args.update(kw)
    return IntermittentPolicy(**args)


def test_drift_is_eta1_delta_plus_heading_term() -> None:
    eta = base_policy().eta1
    assert drift_at_application(eta, 0.0, V_R, N_W, 3.0) == 0.0
    assert drift_at_application(eta, 0.2, V_R, N_W, 0.5) == pytest.approx(eta * 0.2 + 1.5 * N_W * 0.02)


@pytest.mark.parametrize("p_k_", [0.1, 0.4, 0.9])
def test_reduces_to_chapter4_at_zero_delay(p_k_: float) -> None:
    eta = base_policy().eta1
    b1, b2 = b_coefficients(eta, p_k_, V_R, N_W)
    e_k, t_k = 0.7, 2.0
    t_f = t_k + p_k_ * e_k / eta
    tp = TriggerPlan(t_k=t_k, e_k=e_k, p_k=p_k_, t_f=t_f, b1=b1, b2=b2, t_next=t_f, case=1,
                     guaranteed_next_error=0.0, eta1=eta)
    t = np.linspace(t_k, t_k + 3.0 * (t_f - t_k), 301)
    np.testing.assert_allclose(delayed_bound(t - t_k, t_f - t_k, e_k, 0.0, b1, b2, eta, 0.0), tp.e_upper(t),
                               rtol=1e-12, atol=1e-15)  # (D.3)/(D.4) -> (4.14)
    assert delayed_decrease(eta, p_k_, V_R, N_W, 0.0, 0.0) == pytest.approx(
        guaranteed_decrease(eta, p_k_, V_R, N_W), rel=1e-12)  # (D.8) -> (4.20)


@pytest.mark.parametrize("dl", [0.01, 0.05])
def test_bound_is_4_14_plus_drift_and_carried_heading_error(dl: float) -> None:
    """(D.3) = (4.14) with ‖ê‖ + D + 2 b₂ Δ τ on [t_k, t_f]; (D.4) = η₁ τ + b₂ τ² + D + 2 b₂ Δ τ after."""
    pol = DelayedPolicy(base_policy(), dl)
    pl = pol.plan(0.0, 0.8, 0.2)
    span = float(pl.t_f)
    tau = np.linspace(0.0, 3.0 * span, 401)
    d0, b1, b2 = float(pl.drift0), float(pl.b1), float(pl.b2)
    ch4 = np.where(tau <= span, e_upper(tau, 0.0, 0.8, b1, b2), pol.eta1 * tau + b2 * tau * tau)
    np.testing.assert_allclose(pl.e_upper(tau), ch4 + d0 + 2.0 * b2 * dl * tau, rtol=1e-12, atol=1e-15)


def test_case1_is_the_minimiser_and_every_case1_p_k_is_under_p_bar() -> None:
    base = base_policy()
    pol = DelayedPolicy(base, 0.03)
    xi0 = 1.0
    u_bar = pol.u_max(xi0)
    d_bar = float(pol.drift(u_bar))
    p_bar = pol.p_bar(xi0)
    for e_hat in np.linspace(EPS - 3.0 * d_bar + 1e-6, xi0, 60):
        pl = pol.plan(0.0, float(e_hat), u_bar)
        xi = float(e_hat) + float(pl.drift0)
        if xi > EPS - 2.0 * d_bar:  # (D.5): case 1 wherever ξ is outside ε_Δ
            assert pl.case == 1
            assert float(pl.p_k) <= p_bar + 1e-12  # (D.9): p̄_Δ bounds every Case-1 p_k
            grid = np.linspace(0.0, float(pl.t_f), 2001)
            assert float(pl.guaranteed_next_error) <= float(np.min(pl.e_upper(grid))) + 1e-12  # the minimiser
            dec = xi - float(pl.guaranteed_next_error) - 2.0 * d_bar
            assert dec >= pol.decrease(xi0) - 1e-12  # (D.8) at p̄_Δ bounds each decrease


def test_decrease_falls_with_p_and_with_delay() -> None:
    eta = base_policy().eta1
    ps = np.linspace(0.05, 0.6, 40)
    dec = np.asarray(delayed_decrease(eta, ps, V_R, N_W, 0.05, 0.0))
    assert np.all(np.diff(dec[np.isfinite(dec)]) < 0)  # (D.8) decreasing in p_k: Lemma 9's argument holds
    d = [float(delayed_decrease(eta, 0.3, V_R, N_W, dl, drift_at_application(eta, dl, V_R, N_W, eta / 0.3)))
         for dl in (0.0, 0.01, 0.02, 0.04)]
    assert d == sorted(d, reverse=True)


def test_count_tends_to_lemma9_as_delay_vanishes() -> None:
    base = base_policy()
    n9 = base.triggers_needed(1.0)
    counts = [DelayedPolicy(base, dl).triggers_needed(1.0) for dl in (1e-9, 1e-3, 5e-3)]
    assert counts[0] == n9
    assert counts == sorted(counts)


def test_rejects_a_delay_that_eats_epsilon() -> None:
    pol = DelayedPolicy(base_policy(), 0.5)
    with pytest.raises(ParameterError, match="delay_bound_s"):
        pol.triggers_needed(1.0)
    with pytest.raises(ParameterError, match="n_w_max"):
        DelayedPolicy(base_policy(n_w_max=0.0, p=0.2), 0.1)
    with pytest.raises(ParameterError, match="delay_bound_s"):
        DelayedPolicy(base_policy(), 0.0)


@pytest.mark.parametrize("u_window", [0.0, 0.3])
def test_plan_bound_at_application_and_rule(u_window: float) -> None:
    pol = DelayedPolicy(base_policy(), 0.02)
    for e_hat in (0.05, 0.15, 0.6, 2.0):
        pl = pol.plan(1.0, e_hat, u_window)
        xi = e_hat + float(pl.drift0)
        assert float(pl.e_upper(1.0)) == pytest.approx(xi)  # (D.3) at t_k: ‖ê‖ + D
        assert pl.t_k <= pl.t_next <= pl.t_f + 1e-12 or pl.case == 2
        d_next = float(pol.drift(max(u_window, pol.eta1 / float(pl.p_k))))  # D̄: this plan's ‖u‖ too
        if pl.case == 2:  # (D.6)/(D.7): the latest time the bound is within ε − 2 D̄
            assert float(pl.guaranteed_next_error) == pytest.approx(EPS - 2.0 * d_next, rel=1e-9)
            later = np.linspace(float(pl.t_next) + 1e-6, float(pl.t_next) + 5.0, 50)
            assert bool(np.all(pl.e_upper(later) > EPS - 2.0 * d_next))
        t = np.linspace(1.0, float(pl.t_next), 200)
        assert float(np.max(pl.e_upper(t))) <= max(xi, float(pl.guaranteed_next_error)) + 1e-12


# ---------------------------------------------------------------------------------------------- MC
_TRAJ: Dict[str, Any] = {}


def lane_change() -> Any:
    if "t" not in _TRAJ:
        _TRAJ["t"] = trajmod.load("lane_change")
    return _TRAJ["t"]


def run(level: int, e0: float, delay_s: float, bound_s: float) -> Any:
    eps, nv, nw = EXP7_LEVELS[level]
    traj = lane_change()
    return simulate(traj, "intermittent", l=EXP7_L_M, noise=NoiseModel(a=nv, b=nw, relative_to="absolute"),
                    epsilon=eps, p=EXP7_P, trials=TRIALS, seed=SEED + level, integrator="euler_base",
                    start_offsets=exp7_initial_offsets(traj, TRIALS, e0), request_delay_s=delay_s,
                    controller_params={"delay_bound_s": bound_s})


def after_eps(res: Any, eps: float, needed: int) -> Tuple[List[int], float, float]:
    """Per trial the Case-1 triggers before ξ ≤ ε, the largest ‖e‖ after it and after t_N."""
    P = res.plans
    counts: List[int] = []
    worst_inv, worst_n = 0.0, 0.0
    for i in range(res.e_norm.shape[0]):
        sel = np.nonzero(P["trial"] == i)[0]
        xi = P["e_k"][sel] + P["drift0"][sel]
        inside = np.nonzero(xi <= eps)[0]
        if len(inside):
            counts.append(int(inside[0]))
            worst_inv = max(worst_inv, float(res.e_norm[i, int(P["step"][sel[inside[0]]]):].max()) - eps)
        steps = np.nonzero(res.trigger[i])[0]
        if len(steps) > needed:
            worst_n = max(worst_n, float(res.e_norm[i, steps[needed]:].max()) - eps)
    return counts, worst_inv, worst_n


@pytest.mark.parametrize("level", range(len(EXP7_LEVELS)))
@pytest.mark.parametrize("delay_s,bound_s", DELAYS)
@pytest.mark.parametrize("start", ["exp7", "outside"])
def test_extended_bound_never_crossed_and_eps_after_n(level: int, delay_s: float, bound_s: float,
                                                      start: str) -> None:
    eps = EXP7_LEVELS[level][0]
    e0 = 0.002 if start == "exp7" else eps + 1.0  # Experiment 7's offset, or one needing Case 1
    res = run(level, e0, delay_s, bound_s)
    assert res.bound is not None and bool(res.bound_valid.all())
    margin = float((res.bound - res.e_norm).min())
    crossings = int((res.e_norm > res.bound + TOL).sum())
    needed = res.extra["triggers_needed"][0]
    counts, worst_inv, worst_n = after_eps(res, eps, needed if needed is not None else 10**9)
    print(f"MEASURED delayed intermittent level {level + 1} e0={e0:g} delay={delay_s:g}s Δ={bound_s:g}s: "
          f"crossings {crossings}, min margin {margin:.3g} m, N^Δ={needed}, case-1 triggers to ξ<=ε max "
          f"{max(counts) if counts else None}, triggers mean {res.trigger.sum(axis=1).mean():.2f}, "
          f"max ‖e‖-ε after ξ<=ε {worst_inv:.3g} m, after t_N {worst_n:.3g} m")
    assert crossings == 0 and margin >= -TOL
    assert worst_inv <= TOL and worst_n <= TOL  # ‖e‖ <= ε once ξ <= ε, and after t_N
    if needed is None:  # (D.8) gives no decrease: only the bound (D.3)/(D.4) is claimed
        assert bound_s > 0.2, "the link's 0.2 s delay must keep the count (D.9)"
        return
    assert len(counts) == TRIALS and max(counts) <= needed  # (D.9) bounds the count


@pytest.mark.parametrize("level", range(len(EXP7_LEVELS)))
def test_chapter4_bound_is_crossed_under_a_real_delay(level: int) -> None:
    """Same runs with delay_bound_s = 0 (Chapter 4's (4.14)) under the link's 0.2 s delay."""
    eps = EXP7_LEVELS[level][0]
    res0 = run(level, eps + 1.0, 0.2, 0.0)
    resd = run(level, eps + 1.0, 0.2, 0.2)
    c0 = int((res0.e_norm > res0.bound + TOL).sum())
    trials0 = int((res0.e_norm > res0.bound + TOL).any(axis=1).sum())
    cd = int((resd.e_norm > resd.bound + TOL).sum())
    print(f"MEASURED chapter-4 policy under 0.2 s delay, level {level + 1}: (4.14) crossed at {c0} samples"
          f" in {trials0}/{TRIALS} trials, worst excess {float((res0.e_norm - res0.bound).max()):.3g} m; "
          f"extended (D.3): {cd} crossings, triggers mean {res0.trigger.sum(axis=1).mean():.2f} -> "
          f"{resd.trigger.sum(axis=1).mean():.2f}")
    assert c0 > 0 and cd == 0


def test_drift_at_each_application_uses_the_largest_u_planned_before() -> None:
    """(D.1) at trigger k with ū = max ‖u_j‖ (j < k), ‖u_j‖ = ‖ê(t_j)‖ / (t_f − t_j) (4.7)."""
    res = run(3, 2.5, 0.2, 0.2)
    P = res.plans
    eps, nv, nw = EXP7_LEVELS[3]
    base = IntermittentPolicy(l=EXP7_L_M, n_v_max=nv, n_w_max=nw, epsilon=eps, p=EXP7_P,
                              v_r=float(res.v_r.max()))
    pol = DelayedPolicy(base, 0.2)
    for i in range(5):
        sel = np.nonzero(P["trial"] == i)[0]
        span = P["t_f"][sel] - P["t_k"][sel]
        u = np.where(span > 0, P["e_k"][sel] / np.where(span > 0, span, 1.0), 0.0)
        u_before = np.concatenate(([0.0], np.maximum.accumulate(u)[:-1]))
        np.testing.assert_allclose(P["drift0"][sel], pol.drift(u_before), rtol=1e-9)


def test_zero_delay_bound_is_chapter4_bitwise() -> None:
    eps, nv, nw = EXP7_LEVELS[1]
    kw: Dict[str, Any] = dict(l=EXP7_L_M, noise=NoiseModel(a=nv, b=nw, relative_to="absolute"), epsilon=eps,
                              p=EXP7_P, trials=20, seed=3,
                              start_offsets=exp7_initial_offsets(lane_change(), 20, 1.0))
    a = simulate(lane_change(), "intermittent", **kw)
    b = simulate(lane_change(), "intermittent", controller_params={"delay_bound_s": 0.0}, request_delay_s=0.0,
                 **kw)
    for name in ("e_norm", "v", "w", "bound", "trigger"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert set(a.plans) == set(b.plans)
    assert math.isfinite(float(a.bound.max()))


# ---------------------------------------------------------------------------------------- executor
EX_EPS = 0.03  # [m]: with p = 0 and these noise bounds (D.8) gives a decrease under Δ = 0.21 s (D.9)

def executor_run(bound_s: float, link_delay: float = 0.2,
                 **kw: Any) -> Tuple[Any, List[Tuple[float, Any, float]]]:
    """The executor on a circle, a link delaying each requested sample by ``link_delay`` (request lead
    the same); per tick ``(t, command, true ‖e‖)``; ``kw``: further executor parameters."""
    from test_executor import RATE, Sim, circle, make, start_pose

    traj = circle(duration=30.0)
    ex = make("intermittent", traj=traj, epsilon_m=EX_EPS, p=0.0, request_lead_s=link_delay,
              noise_v_max_mps=0.005, noise_w_max_radps=0.05, delay_s=link_delay + 0.02,
              pose_timeout_s=link_delay + 0.3, delay_bound_s=bound_s, **kw)
    sim = Sim(ex, start_pose(traj, dx=0.1), delay=link_delay, mocap_hz=RATE, on_request=True,
              noise=(0.004, 0.04))
    rows: List[Tuple[float, Any, float]] = []
    command = ex.command

    def recorded(t: float) -> Any:
        c = command(t)
        if c.reference is not None:
            zb = sim.zb()
            rows.append((t, c, math.hypot(c.reference[0] - zb[0], c.reference[1] - zb[1])))
        return c

    ex.command = recorded  # type: ignore[method-assign]
    sim.run(31.0, until_state="finished")
    return ex, rows


def test_executor_delayed_policy_bound_holds_where_chapter4_is_crossed() -> None:
    """The executor's live bound under a 0.2 s link delay: (D.3)/(D.4) holds on the true error
    at every tick and ‖e‖ ≤ ε after t_N; Chapter 4's (4.14) in the same setup is crossed."""
    out = {}
    for bound_s in (0.0, 0.2 + 1.0 / 120.0 + 1e-3):
        ex, rows = executor_run(bound_s)
        st = ex.status(rows[-1][0])
        t_first = min(t for t, c, _ in rows if c.bound is not None)
        cross = [(t, e - c.bound) for t, c, e in rows if c.bound is not None and e > c.bound + 1e-9]
        t_n = st["eps_reached_t_ros"]
        after = max((e for t, c, e in rows if t_n is not None and t >= t_n), default=None)
        out[bound_s] = (len(cross), max((x for _, x in cross), default=0.0), st["triggers"], st["lemma9_N"],
                        st["triggers_to_eps"], after, t_first)
        print(f"MEASURED executor Δ={bound_s:.4g}s link 0.2 s: (bound) crossed at {len(cross)} ticks "
              f"(worst {out[bound_s][1]:.3g} m), triggers {st['triggers']}, N {st['lemma9_N']}, "
              f"triggers to eps {st['triggers_to_eps']}, max true ‖e‖ after t_N {after}")
        assert ex.counters.stale_events == 0 and ex.counters.limit_violations == 0
    (c0, *_), (cd, _, _, n_d, k_d, after_d, _) = out[0.0], out[max(out)]
    assert c0 > 0  # Chapter 4's (4.14) does not bound the true error under the delay
    assert cd == 0
    assert n_d is not None and k_d is not None and k_d <= n_d
    assert after_d is not None and after_d <= EX_EPS


def test_executor_warns_once_when_a_pose_is_older_than_the_bound() -> None:
    ex, _ = executor_run(0.1)  # the link delays by 0.2 s: the bound does not cover it
    warnings = [line for line in ex.log if "delay_bound_s" in line and "WARNING" in line]
    assert len(warnings) == 1 and "more than delay_bound_s = 0.1 s" in warnings[0]
    ex, _ = executor_run(0.2 + 1.0 / 120.0 + 1e-3)
    assert not [line for line in ex.log if "WARNING" in line and "delay_bound_s" in line]


# ------------------------------------------------------------------ a late pose used as measured
CIRCLE_V_R_MPS = 0.07  # [m/s]: the reference speed of the executor's circle


@pytest.mark.parametrize("share", [0.5])
def test_executor_uncompensated_pose_breaks_chapter4_by_speed_times_age(share: float) -> None:
    """compensate_pose_age false (Chapter 4's reading: a late pose used as if taken now), Δ = 0:
    the true error crosses (4.14) by at least ``share`` of ``v_r`` times the link's delay, far more
    than with the pose propagated to now."""
    worst = {}
    for comp in (True, False):
        ex, rows = executor_run(0.0, compensate_pose_age=comp)
        worst[comp] = max(e - c.bound for t, c, e in rows if c.bound is not None)
        st = ex.status(rows[-1][0])
        print(f"MEASURED executor Δ=0 link 0.2 s compensate_pose_age={comp}: worst ‖e‖ − bound "
              f"{worst[comp] * 1000:.2f} mm, triggers {st['triggers']}, N {st['lemma9_N']}")
        assert ex.counters.stale_events == 0 and ex.counters.limit_violations == 0
    assert worst[False] >= share * CIRCLE_V_R_MPS * 0.2
    assert worst[False] > 2.0 * worst[True]


@pytest.mark.parametrize("bad", [{"delay_bound_s": 0.21}, {"estimator": "ekf"}])
def test_uncompensated_pose_is_refused_where_something_propagates_it(bad: Dict[str, Any]) -> None:
    from test_executor import make

    with pytest.raises(ParameterError, match="compensate_pose_age"):
        make("intermittent", compensate_pose_age=False, **bad)


@pytest.mark.parametrize("share", [0.5])
def test_simulator_uncompensated_pose_breaks_chapter4_by_speed_times_age(share: float) -> None:
    """simulate(compensate_pose_age=False): the controller is not told the pose's age; under a
    0.2 s delay the true error crosses (4.14) by about ``v_r Δ``; told it, by far less (the
    rostest's arc, ε = 0.1 m, p = 0, 0.25 m start offset)."""
    traj = trajmod.load(str(Path(__file__).resolve().parents[1] / "rostest" / "data" / "arc_25s.csv"))
    worst = {}
    for comp in (True, False):
        noise = NoiseModel(a=0.01, b=0.05, relative_to="absolute")  # robot_sim's actuation noise
        res = simulate(traj, "intermittent", l=0.0476, noise=noise, epsilon=0.1, p=0.0, trials=20, seed=SEED,
                       request_delay_s=0.2, compensate_pose_age=comp,
                       start_offsets=np.tile([[0.25, 0.0]], (20, 1)))
        worst[comp] = float((res.e_norm - res.bound).max())
        v_r = float(res.v_r.max())
        print(f"MEASURED simulator Δ=0 delay 0.2 s compensate_pose_age={comp}: worst ‖e‖ − bound "
              f"{worst[comp] * 1000:.2f} mm (v_r Δ = {v_r * 200:.1f} mm), triggers mean "
              f"{res.trigger.sum(axis=1).mean():.2f}")
    assert worst[False] >= share * v_r * 0.2
    assert worst[False] > 2.0 * worst[True]
