from __future__ import annotations

import math

import numpy as np
import pytest

from trajectory_tracking.errors import ParameterError
from trajectory_tracking.intermittent import (
    P_CAP,
    IntermittentPolicy,
    b_coefficients,
    e_upper,
    eta1,
    guaranteed_decrease,
    next_trigger_case1,
    next_trigger_case2,
    optimal_u,
    p_k,
    p_min,
    t_final,
    triggers_needed,
    velocity_bounds,
)

SEED = 99
REL = 1e-9
GRID = 2001

# Experiment 6: v_r = 1, w_r = v_r / l, noise 10 % of the reference, eps = 0.2, p = 0.25
L = 0.3
V_R = 1.0
N_V = 0.1 * V_R
N_W = 0.1 * V_R / L
EPS = 0.2
P = 0.25
ETA1 = math.sqrt(N_V**2 + L**2 * N_W**2)


def policy(**kw: float) -> IntermittentPolicy:
    args = {"l": L, "n_v_max": N_V, "n_w_max": N_W, "epsilon": EPS, "p": P, "v_r": V_R}
    args.update(kw)
    return IntermittentPolicy(**args)


def test_eta1() -> None:
    assert eta1(0.3, 2.0, 2.0) == pytest.approx(math.sqrt(0.09 + 16.0))
    assert eta1(N_V, N_W, L) == pytest.approx(ETA1)


@pytest.mark.parametrize("p_k_", [0.05, 0.3, 0.5, 0.9, 0.99])
def test_guaranteed_decrease_equals_b1_sq_over_4b2(p_k_: float) -> None:
    b1, b2 = b_coefficients(ETA1, p_k_, V_R, N_W)
    assert guaranteed_decrease(ETA1, p_k_, V_R, N_W) == pytest.approx(b1**2 / (4 * b2), rel=REL)  # (4.19)


def test_b_coefficients_match_4_15_with_t_f() -> None:
    e_k, t_k, pk = 0.8, 1.5, 0.4
    tf = t_final(t_k, e_k, pk, ETA1)
    b1, b2 = b_coefficients(ETA1, pk, V_R, N_W)
    assert b1 == pytest.approx(e_k / (tf - t_k) - ETA1, rel=REL)
    assert b2 == pytest.approx((V_R + e_k / (tf - t_k)) * N_W / 2, rel=REL)


@pytest.mark.parametrize("e_k", [0.05, 0.2, 1.0, 3.0, 50.0])
@pytest.mark.parametrize("v_r", [0.0, 0.5, 1.0, 4.0])
def test_p_min_meets_lemma8_with_equality(e_k: float, v_r: float) -> None:
    pm = p_min(ETA1, v_r, N_W, e_k)
    assert 0.0 < pm < 1.0
    # thesis' code form
    o1 = (ETA1 / v_r) * (1 + ETA1 / (N_W * e_k)) if v_r > 0 else None
    if o1 is not None:
        o2 = ETA1**2 / (v_r * N_W * e_k)
        assert pm == pytest.approx((-o1 + math.sqrt(o1**2 + 4 * o2)) / 2, rel=1e-7)
    t_k = 2.0
    tf = t_final(t_k, e_k, pm, ETA1)
    b1, b2 = b_coefficients(ETA1, pm, v_r, N_W)
    assert tf == pytest.approx(t_k + b1 / (2 * b2), rel=REL)
    # any larger p_k satisfies t_f >= t_k + b1/(2 b2)
    for pk in np.linspace(pm, 0.99, 7):
        b1, b2 = b_coefficients(ETA1, pk, v_r, N_W)
        assert t_final(t_k, e_k, pk, ETA1) >= t_k + b1 / (2 * b2) - 1e-12


def test_p_k_cap_and_validation() -> None:
    assert p_k(0.3, 0.25) == pytest.approx(0.55)
    assert p_k(0.9, 0.25) == P_CAP
    np.testing.assert_allclose(p_k(np.array([0.1, 0.8]), 0.5), [0.6, 0.99])
    for bad in (-0.1, 1.0, 1.5, float("nan")):
        with pytest.raises(ParameterError, match="p"):
            p_k(0.1, bad)
        with pytest.raises(ParameterError, match="p"):
            policy(p=bad)


def test_optimal_u() -> None:
    e = np.array([[1.0, 2.0], [0.5, 0.0], [3.0, 3.0]])
    u = optimal_u(e, np.array([0.5, 3.0, 0.0]), 0.0, np.array([2.0, 2.0, 0.0]))
    np.testing.assert_allclose(u, [[0.5, 1.0], [0.0, 0.0], [0.0, 0.0]])
    # e_hat' = -u drives e_hat(t_f) = 0
    np.testing.assert_allclose(e[0] - 2.0 * optimal_u(e[0], 1.0, 0.0, 2.0), 0.0)


@pytest.mark.parametrize("e_k", [0.25, 0.5, 1.0, 5.0])
def test_case1_next_trigger_is_minimiser(e_k: float) -> None:
    pol = policy()
    plan = pol.plan(1.0, e_k)
    assert plan.case == 1
    dec = guaranteed_decrease(ETA1, plan.p_k, V_R, N_W)
    assert plan.e_upper(plan.t_next) == pytest.approx(e_k - plan.b1**2 / (4 * plan.b2), rel=REL)
    assert plan.guaranteed_next_error == pytest.approx(e_k - dec, rel=REL)
    assert e_upper(plan.t_next, plan.t_k, plan.e_k, plan.b1, plan.b2) == pytest.approx(e_k - dec, rel=REL)
    assert plan.t_next == pytest.approx(next_trigger_case1(plan.t_k, plan.b1, plan.b2), rel=REL)
    assert plan.t_k < plan.t_next <= plan.t_f
    t = np.linspace(plan.t_k, plan.t_f, GRID)
    assert np.all(plan.e_upper(t) >= plan.guaranteed_next_error - 1e-12)


@pytest.mark.parametrize("e_k", [0.0, 0.01, 0.1, 0.19, EPS])
@pytest.mark.parametrize("n_w", [N_W, 0.0, 5.0])
def test_case2_keeps_bound_under_eps(e_k: float, n_w: float) -> None:
    pol = policy(n_w_max=n_w)
    plan = pol.plan(0.5, e_k)
    assert plan.case == 2
    assert plan.t_next > plan.t_k
    t = np.linspace(plan.t_k, plan.t_next, GRID)
    assert np.all(plan.e_upper(t) <= EPS * (1 + 1e-9))
    # the latest such time: just after, the bound exceeds eps
    dt = 1e-6 * (plan.t_next - plan.t_k)
    assert plan.e_upper(plan.t_next + dt) > EPS
    assert plan.guaranteed_next_error == pytest.approx(EPS, rel=1e-9)
    direct = next_trigger_case2(plan.t_k, e_k, EPS, pol.eta1, plan.b1, plan.b2, plan.t_f)
    assert plan.t_next == pytest.approx(direct, rel=REL)


def test_plan_vectorized_matches_scalar() -> None:
    pol = policy()
    rng = np.random.default_rng(SEED)
    e = np.concatenate([[0.0, EPS], rng.uniform(0, 3, 50)])
    t = rng.uniform(0, 10, e.size)
    plans = pol.plan(t, e)
    for i in range(e.size):
        one = pol.plan(t[i], e[i])
        assert plans.t_next[i] == pytest.approx(one.t_next, rel=1e-12)
        assert plans.case[i] == one.case
        assert plans.guaranteed_next_error[i] == pytest.approx(one.guaranteed_next_error, rel=1e-12)


def test_no_heading_noise_linear_reading() -> None:
    pol = policy(n_w_max=0.0)
    plan = pol.plan(0.0, 1.0)
    assert plan.b2 == 0.0 and plan.case == 1
    assert plan.t_next == pytest.approx(plan.t_f)
    assert plan.guaranteed_next_error == pytest.approx(plan.p_k * 1.0)
    assert math.isfinite(plan.t_next)
    assert guaranteed_decrease(pol.eta1, 0.5, V_R, 0.0) == math.inf
    n = pol.triggers_needed(1.0)
    assert n == math.ceil(math.log(1.0 / EPS) / math.log(1.0 / pol.p_bar()))
    with pytest.raises(ParameterError, match="p"):
        policy(n_w_max=0.0, p=0.0)
    with pytest.raises(ParameterError, match="n_v_max"):
        policy(n_w_max=0.0, n_v_max=0.0)


def test_iterating_the_policy_reaches_eps_within_lemma9() -> None:
    pol = policy()
    for e0 in (0.5, 1.0, 2.0):
        n_bound = pol.triggers_needed(e0)
        e, t, n = e0, 0.0, 0
        while e > EPS:
            plan = pol.plan(t, e)
            e, t, n = plan.guaranteed_next_error, plan.t_next, n + 1
        assert 1 <= n <= n_bound


def test_triggers_needed_basic() -> None:
    assert triggers_needed(0.1, 0.2, ETA1, N_W, V_R, 0.5) == 0
    assert triggers_needed(0.2, 0.2, ETA1, N_W, V_R, 0.5) == 0
    d = guaranteed_decrease(ETA1, 0.5, V_R, N_W)
    assert triggers_needed(0.2 + 3 * d, 0.2, ETA1, N_W, V_R, 0.5) == 3
    assert triggers_needed(0.2 + 3.5 * d, 0.2, ETA1, N_W, V_R, 0.5) == 4
    assert triggers_needed(0.2 + 1e-9, 0.2, ETA1, N_W, V_R, 0.5) == 1
    with pytest.raises(ParameterError, match="p_bar"):
        triggers_needed(1.0, 0.2, ETA1, N_W, V_R, 1.0)
    with pytest.raises(ParameterError, match="epsilon"):
        triggers_needed(1.0, 0.0, ETA1, N_W, V_R, 0.5)


def test_velocity_bounds_4_25() -> None:
    vb, wb = velocity_bounds(V_R, L, ETA1, 0.5)
    assert vb == pytest.approx(V_R + 2 * ETA1)
    assert wb == pytest.approx(V_R / L + 2 * ETA1 / L)
    pv, _pw = policy().velocity_bounds()
    assert pv == pytest.approx(V_R + ETA1 / P)
    # the u of any plan respects it: ||u|| = e_k / (t_f - t_k) = eta1 / p_k <= eta1 / p
    for e in (0.01, 0.3, 10.0):
        plan = policy().plan(0.0, e)
        assert e / (plan.t_f - plan.t_k) <= ETA1 / P + 1e-12


@pytest.mark.parametrize(
    "name,value",
    [("epsilon", 0.0), ("epsilon", -1.0), ("l", 0.0), ("l", -0.3), ("n_v_max", -0.1), ("n_w_max", -1.0)],
)
def test_policy_validation(name: str, value: float) -> None:
    with pytest.raises(ParameterError, match=name):
        policy(**{name: value})


def test_function_validation() -> None:
    with pytest.raises(ParameterError, match="l"):
        eta1(0.1, 0.1, 0.0)
    with pytest.raises(ParameterError, match="epsilon"):
        next_trigger_case2(0.0, 0.1, 0.0, ETA1, 0.1, 0.1, 1.0)
    with pytest.raises(ParameterError, match="p_k"):
        b_coefficients(ETA1, 0.0, V_R, N_W)
    with pytest.raises(ParameterError, match="t_f"):
        next_trigger_case1(0.0, 0.1, 0.0)


def test_function_validation_nan_and_ranges() -> None:
    # t_final (4.16) took any p_k and a NaN ‖e(t_k)‖; plan a NaN t_k; case 1/2 a negative b₂
    with pytest.raises(ParameterError, match="p_k"):
        t_final(0.0, 1.0, 1.5, ETA1)
    with pytest.raises(ParameterError, match="p_k"):
        t_final(0.0, 1.0, math.nan, ETA1)
    with pytest.raises(ParameterError, match="e_k"):
        t_final(0.0, math.nan, 0.5, ETA1)
    with pytest.raises(ParameterError, match="t_k"):
        t_final(math.nan, 1.0, 0.5, ETA1)
    with pytest.raises(ParameterError, match="t_k"):
        policy().plan(math.nan, 1.0)
    with pytest.raises(ParameterError, match="e_norm"):
        p_min(ETA1, V_R, N_W, math.nan)
    with pytest.raises(ParameterError, match="b2"):
        next_trigger_case1(0.0, 0.1, -0.1, 1.0)
    with pytest.raises(ParameterError, match="b2"):
        next_trigger_case2(0.0, 0.1, 0.2, ETA1, 0.1, -0.1, 1.0)
    with pytest.raises(ParameterError, match="p"):
        policy(p=math.nan)
