# ruff: noqa: E741
from __future__ import annotations

import math
from typing import Tuple

import numpy as np
import pytest

from trajectory_tracking.control import continuous_control
from trajectory_tracking.errors import BoundUnavailable, ParameterError
from trajectory_tracking.model import base_point, unicycle_rhs, wrap_angle
from trajectory_tracking.robust import (
    HeadingEstimator,
    RobustBound,
    estimate_heading,
    heading_error_bound,
    robust_control,
)

SEED = 7
REL = 1e-12
EXACT_TOL = 1e-9

# one parameter set, constants computed by hand:
# c1 = 2 cos 0.2; alpha^2 = beta^2 = c1/4; gamma = c1/2; eta = 0.5^2 + 1.5^2 (1/3)^2 = 0.5
# c2 = 4 * 1^2 / (c1/4) * sin^2(0.1) + 0.5 / (c1/4)
PARAMS = {"k": 1.0, "m": 3.0, "l": 1.5, "v_r_max": 1.0, "n_v_max": 0.5, "n_w_max": 1 / 3, "theta_e_max": 0.2}
HAND = {
    "eta": 0.5,
    "c1": 1.9601331556824833,
    "gamma": 0.98006657784124165,
    "c2": 0.081355404412 + 1.020338820294,
    "c3": 9 * 1.9601331556824833 - 1.1016942247059636,
    "c4": 0.98006657784124165,
}


def test_robust_bound_constants_by_hand() -> None:
    b = RobustBound(**PARAMS)
    assert b.exists and b.reason == ""
    for name, val in HAND.items():
        assert getattr(b, name) == pytest.approx(val, rel=1e-10), name
    assert b.alpha_used == pytest.approx(math.sqrt(HAND["c1"]) / 2)
    assert b.asymptote == pytest.approx(math.sqrt(HAND["c2"] / HAND["c4"]))
    assert b.asymptote_in_linear_region


def test_c2_grows_with_the_square_of_the_reference_speed() -> None:
    # at v_r = 1 m/s (the set above) v_r and v_r² agree: c2 by hand at v_r = 0.22 and 6 m/s
    # (the Burger's top speed and the thesis' lane change), c2 = (4 v_r² / α²) sin²(θ_e/2) + η / β²
    for v_r in (0.22, 6.0):
        b = RobustBound(**{**PARAMS, "v_r_max": v_r})
        a2 = HAND["c1"] / 4  # α² = β² = c1 / 4
        want = 4 * v_r**2 / a2 * math.sin(0.1) ** 2 + HAND["eta"] / a2
        assert b.c2 == pytest.approx(want, rel=1e-12), v_r


@pytest.mark.parametrize("e0", [4.0, 3.5, 3.0, 2.0, 1.2])
def test_bound_monotone_to_asymptote(e0: float) -> None:
    b = RobustBound(**PARAMS)
    t = np.linspace(0.0, 40.0, 4001)
    y = b.bound(t, e0)
    assert isinstance(y, np.ndarray) and y.shape == t.shape
    assert np.all(np.isfinite(y))
    assert y[0] == pytest.approx(e0, rel=REL)
    assert np.all(np.diff(y) <= 1e-12)
    assert y[-1] == pytest.approx(b.asymptote, rel=1e-6)
    assert np.all(y >= b.asymptote - 1e-12)
    ts = b.t_star_bound(e0)
    if e0 <= PARAMS["m"]:
        assert ts == 0.0
    else:
        assert ts > 0
        # continuous at t*: both branches give m there
        assert float(b.bound(ts, e0)) == pytest.approx(PARAMS["m"], rel=1e-9)
        assert float(b.bound(ts * (1 + 1e-9), e0)) == pytest.approx(PARAMS["m"], rel=1e-6)


def test_bound_below_asymptote_rises_to_it() -> None:
    b = RobustBound(**PARAMS)
    y = b.bound(np.linspace(0, 40, 401), 0.2)
    assert y[0] == pytest.approx(0.2) and np.all(np.diff(y) >= -1e-12)
    assert y[-1] == pytest.approx(b.asymptote, rel=1e-6)


def test_c4_nonpositive_means_no_bound() -> None:
    b = RobustBound(**{**PARAMS, "theta_e_max": 0.0}, alpha=1.0, beta=1.0)  # c1 = 2 = gamma
    assert not b.exists
    assert "c4" in b.reason
    with pytest.raises(BoundUnavailable, match="c4"):
        b.bound([0.0, 1.0], 1.0)
    with pytest.raises(BoundUnavailable):
        _ = b.asymptote
    assert b.bound_or_none([0.0, 1.0], 1.0) is None
    assert not b.asymptote_in_linear_region


def test_heading_error_beyond_half_pi_means_no_bound() -> None:
    b = RobustBound(**{**PARAMS, "theta_e_max": 2.0})
    assert not b.exists and "π/2" in b.reason
    assert b.bound_or_none(1.0, 1.0) is None


def test_initial_error_too_large_for_first_branch() -> None:
    b = RobustBound(**PARAMS)
    e0 = math.sqrt(b.c3 / b.gamma) + 0.1
    assert b.reason_for(e0) is not None
    with pytest.raises(BoundUnavailable, match="c3"):
        b.t_star_bound(e0)
    assert b.bound_or_none([0.0], e0) is None
    # m = 0: no feedback, never converges from e0 > 0
    b0 = RobustBound(**{**PARAMS, "m": 0.0})
    assert b0.bound_or_none([0.0], 0.5) is None


@pytest.mark.parametrize(
    "name,value", [("k", 0.0), ("k", -1.0), ("m", -1.0), ("l", 0.0), ("n_w_max", -0.1), ("alpha", 0.0)]
)
def test_robust_bound_validation(name: str, value: float) -> None:
    with pytest.raises(ParameterError, match=name):
        RobustBound(**{**PARAMS, name: value})


def test_heading_error_bound() -> None:
    assert heading_error_bound(0.5, 2.0) == 1.0
    with pytest.raises(ParameterError, match="delta_s"):
        heading_error_bound(-1.0, 1.0)


def test_robust_control_is_2_7_with_theta_hat() -> None:
    args = (0.4, 0.3, [1.0, 0.5], [0.2, -0.1], 2.0, 1.0)
    assert robust_control(*args) == continuous_control(*args)


def test_estimate_heading_sign_fix_when_reversing() -> None:
    # centroid moving in -x while commanded v < 0: the robot faces +x
    th = estimate_heading([1.0, 0.0], [0.9, 0.0], -0.5, 0.0)
    assert th == pytest.approx(0.0, abs=1e-12)
    th = estimate_heading([1.0, 0.0], [0.9, 0.0], 0.5, 0.1)
    assert th == pytest.approx(-math.pi + 0.1)
    # not moving: fallback
    assert estimate_heading([1.0, 0.0], [1.0, 0.0], 0.0, 0.2, fallback=1.5) == pytest.approx(1.5)


def _simulate(
    source: str, delay: int, n_v: float, n_w: float, steps: int = 600, trials: int = 8
) -> Tuple[np.ndarray, np.ndarray, float]:
    """Euler sim (2.1) with commands v, w (some reversing) and the estimator; returns theta, theta_hat."""
    rng = np.random.default_rng(SEED)
    h, l = 0.02, 0.3
    state = np.zeros((trials, 3))
    state[:, 2] = rng.uniform(-math.pi, math.pi, trials)
    est = HeadingEstimator(h, delay, theta0=state[:, 2], shape=(trials,), l=l if source == "base" else 0.0)
    samples = []
    thetas, hats = [], []
    for t in range(steps):
        pos = state[:, :2] if source == "centroid" else base_point(state[:, 0], state[:, 1], state[:, 2], l)
        samples.append(pos.copy())
        newest = samples[max(t - delay, 0)]
        theta_hat = est.estimate(newest)
        v = 0.5 * np.cos(0.01 * t + np.arange(trials)) + 0.3 * np.sign(np.cos(0.01 * t + np.arange(trials)))
        w = np.sin(0.03 * t + np.arange(trials))
        est.record(v, w)
        nv = rng.uniform(-n_v, n_v, trials)
        nw = rng.uniform(-n_w, n_w, trials)
        thetas.append(state[:, 2].copy())
        hats.append(theta_hat)
        state = state + h * unicycle_rhs(state, v + nv, w + nw)
    return np.array(thetas), np.array(hats), est.window_s


@pytest.mark.parametrize("source", ["centroid", "base"])
@pytest.mark.parametrize("delay", [0, 3])
def test_heading_estimator_exact_without_noise(source: str, delay: int) -> None:
    th, th_hat, _ = _simulate(source, delay, 0.0, 0.0)
    np.testing.assert_allclose(wrap_angle(th - th_hat), 0.0, atol=EXACT_TOL)


@pytest.mark.parametrize("delay", [0, 2, 5])
def test_heading_estimator_within_lemma5(delay: int) -> None:
    n_w = 0.4
    th, th_hat, window = _simulate("centroid", delay, 0.1, n_w)
    err = np.abs(wrap_angle(th - th_hat))
    assert np.all(err <= heading_error_bound(window, n_w) + 1e-9)
    assert err.max() > 0.0


SIM_TRIALS = 64
SIM_DT = 2e-3
SIM_T = 12.0


@pytest.mark.parametrize("e0", [4.0, 2.0, 0.5])
def test_bound_holds_for_worst_case_error_dynamics(e0: float) -> None:
    # (3.9): e' = A zr' - B K(e) - d with A = I - M(θe), B = M(θe); θe = ±θe_max, ||zr'|| = v_r,
    # d of norm sqrt(eta) pushing the error outwards (the worst case for ||e||)
    from trajectory_tracking.control import saturated_gain

    p = PARAMS
    b = RobustBound(**p)
    rng = np.random.default_rng(SEED)
    ang = rng.uniform(-math.pi, math.pi, SIM_TRIALS)
    e = e0 * np.stack([np.cos(ang), np.sin(ang)], -1)
    n = round(SIM_T / SIM_DT)
    worst = np.zeros(n + 1)
    worst[0] = e0
    sq_eta = math.sqrt(b.eta)
    for i in range(n):
        th_e = p["theta_e_max"] * rng.choice([-1.0, 1.0], SIM_TRIALS)
        c, s = np.cos(th_e), np.sin(th_e)
        phi = rng.uniform(-math.pi, math.pi, SIM_TRIALS)
        zr = p["v_r_max"] * np.stack([np.cos(phi), np.sin(phi)], -1)
        kk = saturated_gain(e, p["k"], p["m"])
        mz = np.stack([c * zr[:, 0] - s * zr[:, 1], s * zr[:, 0] + c * zr[:, 1]], -1)
        mk = np.stack([c * kk[:, 0] - s * kk[:, 1], s * kk[:, 0] + c * kk[:, 1]], -1)
        en = np.linalg.norm(e, axis=1, keepdims=True)
        d = -sq_eta * e / np.maximum(en, 1e-12)
        e = e + SIM_DT * (zr - mz - mk - d)
        worst[i + 1] = np.linalg.norm(e, axis=1).max()
    t = np.arange(n + 1) * SIM_DT
    assert np.all(worst <= b.bound(t, e0) + 1e-6)


@pytest.mark.parametrize("e0", [math.nan, -0.1, math.inf])
def test_bad_initial_error_is_a_parameter_error_not_a_missing_bound(e0: float) -> None:
    # a NaN / negative ‖e(0)‖ is bad input (ParameterError naming it), not "bound unavailable"
    b = RobustBound(**PARAMS)
    calls = (lambda: b.t_star_bound(e0), lambda: b.bound([0.0, 1.0], e0), lambda: b.bound_or_none(1.0, e0))
    for call in calls:
        with pytest.raises(ParameterError, match="e0_norm"):
            call()


@pytest.mark.parametrize("delay", [math.nan, math.inf, 1.5, -1])
def test_heading_estimator_rejects_bad_delay(delay: float) -> None:
    # NaN / inf gave a bare ValueError / OverflowError from int()
    with pytest.raises(ParameterError, match="delay_steps"):
        HeadingEstimator(0.02, delay)  # type: ignore[arg-type]
