"""Pure maths of the hand-drawn planner: transforms, resampling, (2.15) preview and cap, summary."""

from __future__ import annotations

import math

import numpy as np
import pytest

from trajectory_tracking.control import velocity_bounds
from trajectory_tracking.errors import ParameterError, TrajectoryError
from trajectory_tracking.model import BURGER, RobotLimits
from trajectory_tracking.planner import (
    ArenaTransform,
    Gains,
    clean_polyline,
    max_admissible_speed,
    path_length,
    preview_bounds,
    resample_path,
    segment_polylines,
    segment_speed,
    starting_error,
    step_speed,
    summarize_run,
    yaw_from_quaternion,
)
from trajectory_tracking.trajectory import Trajectory


def test_arena_transform_round_trip_and_orientation():
    a = ArenaTransform.fit(1.5, 1.5, -0.75, -0.75, (700, 760), margin_px=30)
    assert a.px_per_m == pytest.approx((700 - 60) / 1.5)
    xy = np.array([[-0.75, -0.75], [0.75, 0.75], [0.1, -0.3]])
    px = a.to_pixel(xy)
    np.testing.assert_allclose(a.to_world(px), xy, atol=1e-12)
    # bottom-left corner of the arena is at the bottom-left of the drawing area (pixel y down)
    np.testing.assert_allclose(px[0], [30, 30 + 1.5 * a.px_per_m])
    np.testing.assert_allclose(px[1], [30 + 1.5 * a.px_per_m, 30])
    assert a.contains(xy) and not a.contains([0.0, 0.8])
    np.testing.assert_allclose(a.clip([[2.0, -3.0]]), [[0.75, -0.75]])
    # to scale: one metre is the same number of pixels on both axes
    d = a.to_pixel([[0, 0], [1, 0], [0, 1]])
    assert abs(d[1, 0] - d[0, 0]) == pytest.approx(abs(d[2, 1] - d[0, 1]))


def test_arena_rejects_bad_sizes():
    with pytest.raises(ParameterError, match="arena_width"):
        ArenaTransform(0.0, 1.0, 0, 0, 100)
    with pytest.raises(ParameterError):
        ArenaTransform.fit(1.0, 1.0, 0, 0, (40, 40), margin_px=30)


def test_clean_polyline_and_length():
    p = np.array([[0, 0], [0, 0], [0.0005, 0], [0.1, 0], [0.1, 0.1]])
    c = clean_polyline(p, 1e-3)
    np.testing.assert_allclose(c, [[0, 0], [0.1, 0], [0.1, 0.1]])
    assert path_length(c) == pytest.approx(0.2)
    assert path_length(c[:1]) == 0.0


@pytest.mark.parametrize("speed", [0.02, 0.05, 0.1])
def test_resample_constant_speed_and_spacing(speed):
    # an L-shaped path drawn with irregular mouse samples
    s = np.sort(np.random.default_rng(0).uniform(0, 1, 40))
    leg1 = np.column_stack([0.4 * s, np.zeros_like(s)])
    leg2 = np.column_stack([np.full_like(s, 0.4), 0.3 * s])
    pts = np.vstack([[0, 0], leg1, [[0.4, 0.0]], leg2, [[0.4, 0.3]]])
    ds = 0.005
    tr = resample_path(pts, speed, ds)
    assert np.all(np.diff(tr.t) > 0)
    assert tr.t[0] == 0.0
    arc = np.hypot(*np.diff(tr.xy, axis=0).T)
    # spacing ds along the path (chord shorter only across the corner; the last step may be short)
    assert np.all(arc <= ds + 1e-12)
    assert np.median(arc) == pytest.approx(ds, rel=1e-9)
    assert np.sum(arc < ds - 1e-9) <= 2
    # speed: chord / dt = speed except at the corner and the last step; never above it
    v = tr.speed()[:-1]
    assert np.all(v <= speed * (1 + 1e-9))
    assert np.median(v) == pytest.approx(speed, rel=1e-9)
    assert tr.duration == pytest.approx(0.7 / speed, rel=1e-6)
    np.testing.assert_allclose(tr.xy[0], [0, 0])
    np.testing.assert_allclose(tr.xy[-1], [0.4, 0.3])


def test_resample_rejects_short_or_bad():
    with pytest.raises(TrajectoryError, match="cm long"):
        resample_path([[0, 0], [0.01, 0]], 0.05, 0.005)
    with pytest.raises(ParameterError):
        resample_path([[0, 0], [1, 0]], 0.0, 0.005)
    with pytest.raises(ParameterError):
        resample_path([[0, 0], [1, 0]], 0.05, -1)


def test_starting_error():
    assert starting_error([0.3, 0.4], [0.0, 0.0]) == pytest.approx(0.5)
    assert math.isinf(starting_error([0.3, 0.4], None))


def test_preview_matches_2_15():
    k, m = 1.0, 0.05
    for e0 in (0.0, 0.01, 0.05, 0.3, math.inf):
        pv = preview_bounds(0.06, e0, k, m, BURGER)
        vb, wb = velocity_bounds(0.06, min(e0, m), k, m, BURGER.l)
        assert pv.v_bound == pytest.approx(float(vb))
        assert pv.w_bound == pytest.approx(float(wb))
        assert pv.w_bound == pytest.approx((0.06 + k * min(m, e0)) / BURGER.l)


def test_cap_is_exactly_where_a_bound_reaches_a_limit():
    k, m = 1.0, 0.05
    lim = BURGER
    for e0 in (0.0, 0.02, 0.05, 1.0):
        cap = max_admissible_speed(e0, k, m, lim)
        # (2.15): l w_max = 0.1352 < v_max for the Burger, so w is the binding limit
        assert cap == pytest.approx(min(lim.v_max, lim.l * lim.w_max) - k * min(m, e0))
        assert preview_bounds(cap, e0, k, m, lim).ok
        bad = preview_bounds(cap + 1e-4, e0, k, m, lim)
        assert not bad.ok and "w_max" in bad.reason and "(2.15)" in bad.reason
    # a robot whose v limit binds
    fast_turn = RobotLimits(v_max=0.1, w_max=10.0, l=0.05)
    bad = preview_bounds(0.09, 0.05, 1.0, 0.05, fast_turn)
    assert not bad.ok and "v_max" in bad.reason
    # no speed works when the feedback alone uses the budget
    assert max_admissible_speed(1.0, 3.0, 0.05, lim) < 0
    assert "no speed works" in preview_bounds(0.01, 1.0, 3.0, 0.05, lim).reason


def test_step_speed_never_exceeds_cap():
    cap = 0.0851
    v = 0.05
    for _ in range(50):
        v, why = step_speed(v, +1, 0.005, 0.005, cap)
        assert v <= cap + 1e-12
    assert v == pytest.approx(cap) and why and "capped" in why
    v, why = step_speed(v, -1, 0.005, 0.005, cap)
    assert v == pytest.approx(0.085) and why is None
    for _ in range(50):
        v, why = step_speed(v, -1, 0.005, 0.005, cap)
    assert v == pytest.approx(0.005)
    # a speed a hair off the grid (a loaded segment's) moves a whole step
    assert step_speed(0.0699999, +1, 0.005, 0.005, cap)[0] == pytest.approx(0.075)
    assert step_speed(0.0850001, -1, 0.005, 0.005, cap)[0] == pytest.approx(0.080)
    assert step_speed(0.0720, +1, 0.005, 0.005, cap)[0] == pytest.approx(0.075)


def test_gains_fixed_and_tuned():
    fixed = Gains(k=1.0, m=0.05)
    assert fixed.resolve(0.05, BURGER) == (1.0, 0.05)
    assert fixed.speed_cap(0.02, BURGER) == pytest.approx(BURGER.l * BURGER.w_max - 0.02)
    tuned = Gains()
    k, m = tuned.resolve(0.05, BURGER)
    assert k == 1.0 and m * k == pytest.approx(0.9 * (BURGER.l * BURGER.w_max - 0.05))
    # tuned gains keep (2.15) inside the limits at every speed below the cap, any e0
    cap = tuned.speed_cap(1.0, BURGER)
    for v in np.linspace(0.005, cap, 7):
        assert tuned.preview(float(v), 1.0, BURGER).ok
    pv = tuned.preview(0.2, 0.0, BURGER)
    assert not pv.ok and "too fast" in pv.reason


def test_summary_time_weighted():
    t = np.linspace(0, 10, 101)
    e = np.full_like(t, 0.02)
    s = summarize_run(t, e, 42)
    assert s.rms == pytest.approx(0.02) and s.max == pytest.approx(0.02) and s.final == pytest.approx(0.02)
    assert s.transmissions == 42 and s.duration == pytest.approx(10)
    # irregular sampling: a burst of samples at a large error must not dominate the RMS
    t2 = np.concatenate([np.linspace(0, 0.1, 50), [10.0]])
    e2 = np.concatenate([np.full(50, 1.0), [0.0]])
    s2 = summarize_run(t2, e2, 0)
    assert s2.rms == pytest.approx(math.sqrt((0.1 * 1.0 + 0.5 * 9.9) / 10.0))
    assert s2.rms < math.sqrt(np.mean(e2**2)) and s2.max == 1.0 and s2.final == 0.0
    assert any("RMS" in line for line in s2.lines())
    with pytest.raises(ParameterError):
        summarize_run([], [], 0)


def test_segments_split_and_speed():
    t = np.array([0, 1, 2, 5, 6, 7.0])
    xy = np.array([[0, 0], [0.1, 0], [0.2, 0], [0.2, 0.0], [0.2, 0.2], [0.2, 0.4]])
    tr = Trajectory(t, xy, np.array([0, 0, 0, 1, 1, 1]))
    parts = segment_polylines(tr)
    assert len(parts) == 2
    assert parts[1].t[0] == 0.0
    assert segment_speed(parts[0]) == pytest.approx(0.1)
    assert segment_speed(parts[1]) == pytest.approx(0.2)


def test_yaw_from_quaternion():
    for yaw in (-3.0, -1.0, 0.0, 0.5, 3.1):
        assert yaw_from_quaternion(0, 0, math.sin(yaw / 2), math.cos(yaw / 2)) == pytest.approx(yaw)


@pytest.mark.parametrize("speed", [math.nan, -0.05])
def test_preview_rejects_nan_or_negative_speed(speed):
    # a NaN speed gave NaN bounds, which compared as within the limits: ok = True
    with pytest.raises(ParameterError, match="speed"):
        preview_bounds(speed, 0.01, 1.0, 0.05, BURGER)
    with pytest.raises(ParameterError, match="e0"):
        preview_bounds(0.05, math.nan, 1.0, 0.05, BURGER)


@pytest.mark.parametrize(
    "kwargs, name",
    [({"margin": math.nan}, "margin"), ({"margin": 0.0}, "margin"), ({"k": 0.0}, "k"),
     ({"k": math.nan}, "k"), ({"m": -1.0}, "m"), ({"m": math.nan, "k": 1.0}, "m")],
)
def test_gains_reject_bad_values(kwargs, name):
    with pytest.raises(ParameterError, match=f"^{name}:"):
        Gains(**kwargs)


@pytest.mark.parametrize("step", [math.nan, -1e-3])
def test_clean_polyline_rejects_bad_step(step):
    # a NaN spacing compared False everywhere and silently dropped every point but the first
    with pytest.raises(ParameterError, match="min_step_m"):
        clean_polyline([[0.0, 0.0], [1.0, 0.0]], step)


@pytest.mark.parametrize(
    "args, name",
    [((math.nan, 1, 0.005, 0.005, 0.2), "speed"), ((0.05, 1, math.nan, 0.005, 0.2), "speed_step"),
     ((0.05, 1, 0.005, 0.0, 0.2), "speed_min"), ((0.05, 1, 0.005, 0.005, math.nan), "cap")],
)
def test_step_speed_rejects_bad_numbers(args, name):
    # a NaN speed raised "cannot convert float NaN to integer" from math.floor
    with pytest.raises(ParameterError, match=f"^{name}:"):
        step_speed(*args)
