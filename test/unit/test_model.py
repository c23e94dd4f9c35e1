# ruff: noqa: E741
from __future__ import annotations

import math

import numpy as np
import pytest

from trajectory_tracking.errors import ParameterError
from trajectory_tracking.model import (
    BURGER,
    RobotLimits,
    base_point,
    base_point_velocity,
    centroid_from_base,
    clamp_command,
    jacobian,
    jacobian_inv,
    jacobian_inv_apply,
    unicycle_rhs,
    wrap_angle,
)

SEED = 1234
N_SAMPLES = 10_000
TOL = 1e-12


def test_jacobian_times_inverse_is_identity_and_det_is_l() -> None:
    rng = np.random.default_rng(SEED)
    theta = rng.uniform(-10.0, 10.0, N_SAMPLES)
    for l in (1e-3, 0.0476, 0.3, 2.0):
        j = jacobian(theta, l)
        ji = jacobian_inv(theta, l)
        assert j.shape == (N_SAMPLES, 2, 2)
        np.testing.assert_allclose(j @ ji, np.broadcast_to(np.eye(2), j.shape), atol=1e-12)
        np.testing.assert_allclose(ji @ j, np.broadcast_to(np.eye(2), j.shape), atol=1e-9)
        det = j[:, 0, 0] * j[:, 1, 1] - j[:, 0, 1] * j[:, 1, 0]
        np.testing.assert_allclose(det, l, rtol=1e-12)


def test_jacobian_scalar_and_nd_shapes() -> None:
    assert jacobian(0.3, 0.5).shape == (2, 2)
    assert jacobian_inv(np.zeros((3, 4)), 0.5).shape == (3, 4, 2, 2)
    np.testing.assert_allclose(jacobian(0.0, 0.5), [[1.0, 0.0], [0.0, 0.5]])


def test_base_point_round_trip_and_velocity() -> None:
    rng = np.random.default_rng(SEED)
    xc, yc, th = rng.normal(size=(3, 100))
    l = 0.3
    zb = base_point(xc, yc, th, l)
    np.testing.assert_allclose(np.hypot(*(zb - np.stack([xc, yc], -1)).T), l)
    zc = centroid_from_base(zb[:, 0], zb[:, 1], th, l)
    np.testing.assert_allclose(zc, np.stack([xc, yc], -1), atol=TOL)
    v, w = rng.normal(size=(2, 100))
    zbd = base_point_velocity(th, v, w, l)
    ref = np.einsum("nij,nj->ni", jacobian(th, l), np.stack([v, w], -1))
    np.testing.assert_allclose(zbd, ref, atol=TOL)
    # (2.3) is the derivative of (2.2) along (2.1): finite difference check
    h = 1e-7
    state = np.stack([xc, yc, th], -1)
    s2 = state + h * unicycle_rhs(state, v, w)
    fd = (base_point(s2[:, 0], s2[:, 1], s2[:, 2], l) - zb) / h
    np.testing.assert_allclose(fd, zbd, atol=1e-5)


def test_unicycle_rhs() -> None:
    out = unicycle_rhs([0.0, 0.0, math.pi / 2], 2.0, 0.5)
    np.testing.assert_allclose(out, [0.0, 2.0, 0.5], atol=TOL)
    assert unicycle_rhs(np.zeros((5, 3)), np.ones(5), 0.0).shape == (5, 3)


def test_wrap_angle() -> None:
    a = np.linspace(-20, 20, 1001)
    wa = wrap_angle(a)
    assert np.all(wa >= -math.pi) and np.all(wa < math.pi)
    np.testing.assert_allclose(np.cos(wa), np.cos(a), atol=1e-12)
    np.testing.assert_allclose(np.sin(wa), np.sin(a), atol=1e-12)
    assert isinstance(wrap_angle(3 * math.pi), float)


@pytest.mark.parametrize("l", [0.0, -0.1, float("nan")])
def test_l_must_be_positive(l: float) -> None:
    with pytest.raises(ParameterError, match="l"):
        jacobian(0.0, l)
    with pytest.raises(ParameterError, match=r"^l: must be > 0"):
        jacobian_inv(0.0, l)
    with pytest.raises(ParameterError, match="l"):
        RobotLimits(v_max=1.0, w_max=1.0, l=l)


@pytest.mark.parametrize("name", ["v_max", "w_max"])
@pytest.mark.parametrize("value", [0.0, -1.0, float("inf")])
def test_limits_validation(name: str, value: float) -> None:
    kwargs = {"v_max": 1.0, "w_max": 1.0, "l": 0.1}
    kwargs[name] = value
    with pytest.raises(ParameterError, match=name):
        RobotLimits(**kwargs)


def test_burger() -> None:
    assert (BURGER.v_max, BURGER.w_max, BURGER.l) == (0.22, 2.84, 0.0476)
    with pytest.raises(Exception):  # noqa: B017 - frozen dataclass
        BURGER.v_max = 1.0  # type: ignore[misc]


def test_clamp_command_never_outputs_nan_or_above_limits() -> None:
    rng = np.random.default_rng(SEED)
    v = rng.normal(scale=2.0, size=1000)
    w = rng.normal(scale=10.0, size=1000)
    v[::7] = np.nan
    w[::11] = np.inf
    v[::13] = -np.inf
    cv, cw = clamp_command(v, w, BURGER)
    assert np.all(np.isfinite(cv)) and np.all(np.isfinite(cw))
    assert np.all(np.abs(cv) <= BURGER.v_max) and np.all(np.abs(cw) <= BURGER.w_max)
    assert np.all(cv[::7] == 0.0) and np.all(cw[::11] == 0.0)
    ok = np.isfinite(v) & (np.abs(v) <= BURGER.v_max)
    np.testing.assert_array_equal(cv[ok], v[ok])
    sv, sw = clamp_command(float("nan"), 5.0, BURGER)
    assert sv == 0.0 and sw == BURGER.w_max
    sv, sw = clamp_command(-1.0, -0.1, BURGER)
    assert sv == -BURGER.v_max and sw == -0.1


def test_jacobian_inv_apply_matches_the_matrix() -> None:
    rng = np.random.default_rng(SEED)
    theta = rng.uniform(-math.pi, math.pi, 50)
    u = rng.normal(size=(50, 2))
    v, w = jacobian_inv_apply(theta, 0.3, u[:, 0], u[:, 1])
    ref = np.einsum("...ij,...j->...i", jacobian_inv(theta, 0.3), u)
    np.testing.assert_allclose(np.stack((v, w), axis=-1), ref, rtol=0, atol=TOL)
    with pytest.raises(ParameterError, match="l"):
        jacobian_inv_apply(0.0, 0.0, 1.0, 0.0)
