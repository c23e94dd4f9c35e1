"""The simulator's shortcuts give the numbers of the general code, bit for bit.

Each shortcut (trig passed between the integrator steps, the delayed heading (3.6) on rows of
the buffers, the centroid estimate without ``atan2(0, v)``, the feedback on the error's
components, the in-place histogram bins) is compared with the code it replaces.
"""

import math

import numpy as np
import pytest

from trajectory_tracking import control, montecarlo, robust
from trajectory_tracking.sim_integrators import INTEGRATORS, integrate_step_trig
from trajectory_tracking.sim_measure import DelayedHeading, History

N = 4000
"""Samples a comparison draws."""


def _same(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and np.array_equal(a, b, equal_nan=True) and \
        np.array_equal(np.signbit(a), np.signbit(b))


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_integrator_trig_in_and_out(integrator):
    rng = np.random.default_rng(1)
    xc, yc, th = rng.standard_normal((3, N)) * 3.0
    v, w = rng.standard_normal((2, N))
    given = integrate_step_trig(integrator, xc, yc, th, v, w, 0.1, 0.2, (np.cos(th), np.sin(th)))
    own = integrate_step_trig(integrator, xc, yc, th, v, w, 0.1, 0.2)
    for a, b in zip(given[:3], own[:3]):
        assert _same(a, b)
    if given[3] is not None:  # the next heading's trig, as computing it again
        assert _same(given[3][0], np.cos(given[2])) and _same(given[3][1], np.sin(given[2]))


def test_centroid_estimate_shortcut():
    rng = np.random.default_rng(2)
    p0 = rng.standard_normal((N, 2))
    p1 = p0 + rng.standard_normal((N, 2)) * 10.0 ** rng.integers(-14, 1, (N, 1))
    p1[::29] = p0[::29]
    v = rng.standard_normal(N) * 10.0 ** rng.integers(-14, 1, N)
    v[::17], v[::19], v[::23] = 0.0, -0.0, math.nan
    turn, fb = rng.standard_normal((2, N)) * 4.0
    short = robust.estimate_heading(p0, p1, v, turn, l=0.0, fallback=fb)
    general = robust.estimate_heading(p0, p1, v, turn, w=np.zeros(N), l=0.0, fallback=fb)  # w an array
    assert _same(short, general)


def test_feedback_on_components():
    rng = np.random.default_rng(3)
    th = rng.standard_normal(N) * 3.0
    e = rng.standard_normal((N, 2)) * 10.0 ** rng.integers(-3, 1, (N, 1))
    zr_dot = np.array([0.3, -0.1])
    ref = control.continuous_control(th, 0.2, zr_dot, e, 1.5, 0.05)
    for norm in (None, np.hypot(e[:, 0], e[:, 1])):
        got = control.continuous_control_xy(th, 0.2, zr_dot, e[:, 0], e[:, 1], 1.5, 0.05, norm)
        assert _same(got[0], ref[0]) and _same(got[1], ref[1])


@pytest.mark.parametrize("source", ["centroid", "base", "centroid_euler"])
def test_delayed_heading_rows_match_the_gather(source):
    S, T, d, h, l = 12, 300, 3, 0.1, 0.2  # noqa: E741
    rng = np.random.default_rng(4)
    hist = History(S, T, record_heading=True)
    for a in (hist.zb, hist.zc, hist.th, hist.v, hist.w, hist.nv):
        a[...] = rng.standard_normal(a.shape)
    common = DelayedHeading(S, T, np.full(T, d), 0.1, h, l, source)
    general = DelayedHeading(S, T, np.full(T, d), 0.1, h, l, source)
    general.common = None  # the per-trial gather
    for s in range(S):
        a = common.estimate(s, hist, hist.th[s])
        b = general.estimate(s, hist, hist.th[s])
        assert _same(a, b)
        for est in (common, general):
            est.record(s, a, hist.w[s])
            est.advance(s, hist.w[s])


def test_bin_index_in_place():
    x = np.concatenate([10.0 ** np.random.default_rng(5).uniform(-8.0, 4.0, N), montecarlo.upper_edges()[:-1],
                        [0.0, -0.0, -1.0, math.nan, math.inf, -math.inf]])
    with np.errstate(divide="ignore"):
        j = np.ceil(np.log10(np.maximum(x, 0.0) / montecarlo.E_MIN_M) * montecarlo.BINS_PER_DECADE)
    ref = np.clip(np.nan_to_num(j, nan=montecarlo.N_BINS - 1, neginf=0.0), 0, montecarlo.N_BINS - 1)
    assert np.array_equal(montecarlo.bin_index(x), ref.astype(np.int64))
    y = x[:6300].reshape(2, -1)
    assert np.array_equal(montecarlo.bin_index(y.T), ref[:6300].reshape(2, -1).T)  # any layout
    assert montecarlo.bin_index(0.01) == montecarlo.bin_index(np.array([0.01]))[0]
