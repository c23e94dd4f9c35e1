# ruff: noqa: E741
from __future__ import annotations

import math

import numpy as np
import pytest

from trajectory_tracking.control import (
    DEFAULT_K,
    admissible_km,
    continuous_control,
    exact_error_norm,
    exact_t_star,
    saturated_gain,
    tune_gains,
    velocity_bounds,
)
from trajectory_tracking.errors import ParameterError, TrajectoryTooFastError
from trajectory_tracking.model import BURGER, RobotLimits, base_point_velocity

SEED = 2024
N_PAIRS = 20_000
LIPSCHITZ_SLACK = 1e-9
ODE_DT = 1e-3
ODE_TOL = 2e-3


def test_saturated_gain_cases() -> None:
    np.testing.assert_allclose(saturated_gain([0.3, 0.4], 2.0, 1.0), [0.6, 0.8])
    np.testing.assert_allclose(saturated_gain([3.0, 4.0], 2.0, 1.0), [1.2, 1.6])
    np.testing.assert_allclose(saturated_gain([0.0, 0.0], 2.0, 1.0), [0.0, 0.0])
    np.testing.assert_allclose(saturated_gain([3.0, 4.0], 2.0, 0.0), [0.0, 0.0])
    np.testing.assert_allclose(saturated_gain([0.0, 0.0], 2.0, 0.0), [0.0, 0.0])
    assert saturated_gain(np.ones((4, 5, 2)), 1.0, 1.0).shape == (4, 5, 2)


@pytest.mark.parametrize("k,m", [(1.0, 1.0), (2.0, 0.3), (0.5, 3.0)])
def test_lemma1_lipschitz_2k_and_bounded_by_km(k: float, m: float) -> None:
    rng = np.random.default_rng(SEED)
    scale = rng.choice([0.1 * m, m, 5 * m], size=(N_PAIRS, 1))
    a = rng.normal(size=(N_PAIRS, 2)) * scale
    b = a + rng.normal(size=(N_PAIRS, 2)) * rng.choice([1e-3, 0.1, 1.0, 10.0], size=(N_PAIRS, 1)) * m
    ka, kb = saturated_gain(a, k, m), saturated_gain(b, k, m)
    lhs = np.linalg.norm(ka - kb, axis=1)
    rhs = 2 * k * np.linalg.norm(a - b, axis=1)
    assert np.all(lhs <= rhs + LIPSCHITZ_SLACK)
    assert np.all(np.linalg.norm(ka, axis=1) <= k * m * (1 + 1e-12))


def test_continuous_control_gives_zb_dot_equal_zr_dot_plus_k() -> None:
    rng = np.random.default_rng(SEED)
    n = 500
    theta = rng.uniform(-4, 4, n)
    zr_dot = rng.normal(size=(n, 2))
    e = rng.normal(size=(n, 2))
    l, k, m = 0.3, 2.0, 1.0
    v, w = continuous_control(theta, l, zr_dot, e, k, m)
    assert v.shape == (n,) and w.shape == (n,)
    zb_dot = base_point_velocity(theta, v, w, l)
    np.testing.assert_allclose(zb_dot, zr_dot + saturated_gain(e, k, m), atol=1e-12)  # (2.9)
    vs, ws = continuous_control(0.1, l, [1.0, 0.0], [0.0, 0.0], k, m)
    assert isinstance(vs, float) and isinstance(ws, float)


@pytest.mark.parametrize("e0,k,m", [(3.0, 2.0, 1.0), (0.5, 1.3, 1.0), (2.0, 1.3, 0.3), (1.0, 1.0, 1.0)])
def test_closed_loop_matches_exact_error(e0: float, k: float, m: float) -> None:
    # integrate e' = -K(e) with RK4 on a fine grid, compare with (2.10)
    t_end = exact_t_star(e0, k, m) + 3.0 / k
    n = round(t_end / ODE_DT)
    e = np.array([e0 * 0.6, -e0 * 0.8])
    norms = np.empty(n + 1)
    norms[0] = e0
    h = ODE_DT
    for i in range(n):
        k1 = -saturated_gain(e, k, m)
        k2 = -saturated_gain(e + 0.5 * h * k1, k, m)
        k3 = -saturated_gain(e + 0.5 * h * k2, k, m)
        k4 = -saturated_gain(e + h * k3, k, m)
        e = e + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        norms[i + 1] = math.hypot(e[0], e[1])
    t = np.arange(n + 1) * h
    exact = exact_error_norm(t, e0, k, m)
    np.testing.assert_allclose(norms, exact, atol=ODE_TOL * max(e0, 1.0))


def test_exact_error_norm_branches() -> None:
    assert exact_t_star(3.0, 2.0, 1.0) == pytest.approx(1.0)
    assert exact_t_star(0.5, 2.0, 1.0) == 0.0
    assert exact_error_norm(1.0, 3.0, 2.0, 1.0) == pytest.approx(1.0)
    assert exact_error_norm(0.5, 3.0, 2.0, 1.0) == pytest.approx(2.0)
    assert exact_error_norm(2.0, 3.0, 2.0, 1.0) == pytest.approx(math.exp(-2.0))
    assert exact_error_norm(1.0, 0.5, 2.0, 1.0) == pytest.approx(0.5 * math.exp(-2.0))
    # m = 0: K = 0, the error stays put and never reaches m
    np.testing.assert_allclose(exact_error_norm([0.0, 5.0], 2.0, 1.0, 0.0), [2.0, 2.0])
    assert exact_t_star(2.0, 1.0, 0.0) == math.inf
    assert exact_t_star(0.0, 1.0, 0.0) == 0.0


def test_velocity_bounds() -> None:
    vb, wb = velocity_bounds(1.0, 5.0, 2.0, 1.0, 0.5)
    assert vb == pytest.approx(3.0) and wb == pytest.approx(6.0)
    vb, wb = velocity_bounds(np.array([1.0, 1.0]), np.array([0.1, 9.0]), 2.0, 1.0, 0.5)
    np.testing.assert_allclose(vb, [1.2, 3.0])
    np.testing.assert_allclose(wb, [2.4, 6.0])


def test_admissible_km_and_too_fast() -> None:
    assert admissible_km(1.5, 5.0, 0.3, 1.0) == pytest.approx(0.5)
    assert admissible_km(0.22, 2.84, 0.0476, 0.07) == pytest.approx(0.0476 * 2.84 - 0.07)
    with pytest.raises(TrajectoryTooFastError, match=r"0\.2"):
        admissible_km(0.22, 2.84, 0.0476, 0.2)


LIMIT_CASES = [
    (RobotLimits(1.5, 5.0, 0.3), 1.0),
    (BURGER, 0.07),
    (BURGER, 0.1),
    (RobotLimits(2.0, 1.0, 2.0), 0.5),
]


@pytest.mark.parametrize("limits,v_r_max", LIMIT_CASES)
@pytest.mark.parametrize("given", ["none", "k", "m"])
def test_tuned_gains_keep_bounds_within_limits(limits: RobotLimits, v_r_max: float, given: str) -> None:
    kwargs = {"k": {"k": 2.0}, "m": {"m": 0.2}, "none": {}}[given]
    k, m = tune_gains(limits, v_r_max, **kwargs)
    assert k > 0 and m > 0
    if given == "k":
        assert k == 2.0
    if given == "m":
        assert m == 0.2
    if given == "none":
        assert k == DEFAULT_K
    rng = np.random.default_rng(SEED)
    v_r = rng.uniform(0, v_r_max, 1000)
    e = rng.exponential(scale=3 * m, size=1000)
    vb, wb = velocity_bounds(v_r, e, k, m, limits.l)
    assert np.all(vb <= limits.v_max + 1e-12)
    assert np.all(wb <= limits.w_max + 1e-12)


def test_tune_gains_errors() -> None:
    with pytest.raises(TrajectoryTooFastError):
        tune_gains(BURGER, 0.3)
    with pytest.raises(ParameterError, match="margin"):
        tune_gains(BURGER, 0.05, margin=0.0)
    with pytest.raises(ParameterError, match="k"):
        tune_gains(BURGER, 0.05, k=10.0, m=1.0)
    assert tune_gains(BURGER, 0.05, k=0.5, m=0.1) == (0.5, 0.1)


@pytest.mark.parametrize("k", [0.0, -1.0, float("nan")])
def test_k_must_be_positive(k: float) -> None:
    with pytest.raises(ParameterError, match="k"):
        saturated_gain([1.0, 0.0], k, 1.0)
    with pytest.raises(ParameterError, match="k"):
        continuous_control(0.0, 0.3, [0.0, 0.0], [1.0, 0.0], k, 1.0)


def test_m_must_be_nonnegative_and_l_positive() -> None:
    with pytest.raises(ParameterError, match="m"):
        saturated_gain([1.0, 0.0], 1.0, -0.1)
    with pytest.raises(ParameterError, match="l"):
        continuous_control(0.0, 0.0, [0.0, 0.0], [1.0, 0.0], 1.0, 1.0)
    with pytest.raises(ParameterError, match="l"):
        velocity_bounds(1.0, 1.0, 1.0, 1.0, -1.0)


@pytest.mark.parametrize("v_r", [math.nan, -0.1])
def test_velocity_bounds_reject_nan_or_negative_speed(v_r: float) -> None:
    # a NaN bound compares as "within the limits": it must be refused, naming v_r
    with pytest.raises(ParameterError, match="v_r"):
        velocity_bounds(v_r, 0.1, 1.0, 1.0, 0.3)
    with pytest.raises(ParameterError, match="e_norm"):
        velocity_bounds(0.1, -1.0, 1.0, 1.0, 0.3)
