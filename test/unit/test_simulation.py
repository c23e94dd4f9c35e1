"""Unit tests of the simulator (trajectory_tracking.simulation) and the noise models."""

from __future__ import annotations

import math

import numpy as np
import pytest

from trajectory_tracking import trajectory
from trajectory_tracking.errors import ParameterError, TrackingError
from trajectory_tracking.noise import NoiseModel, smooth_unit_noise
from trajectory_tracking.simulation import (
    INTEGRATORS,
    _step,
    discretisation_allowance,
    make_reference,
    simulate,
    step_remainder_bound,
)

SEED = 11
L = 0.3
START = (1.6, 1.0, math.pi / 4)

#: Lag-1 autocorrelation above which noise counts as smooth (uniform i.i.d. is ~0).
SMOOTH_AUTOCORR_MIN = 0.9


@pytest.fixture(scope="module")
def circle() -> trajectory.Trajectory:
    return trajectory.load("circle")


@pytest.fixture(scope="module")
def lane() -> trajectory.Trajectory:
    return trajectory.load("lane_change")


# ----------------------------------------------------------------------------------- reference
def test_reference_forward_difference(circle):
    ref = make_reference(circle)
    assert ref.h == pytest.approx(0.02)
    np.testing.assert_allclose(ref.zr_dot[:-1], np.diff(ref.zr, axis=0) / ref.h, atol=1e-12)
    assert np.all(ref.zr_dot[-1] == 0.0)  # the reference stops at its last sample


def test_reference_resampled(circle):
    ref = make_reference(circle, dt=0.005)
    assert ref.h == 0.005
    assert len(ref.t) == math.floor(circle.duration / 0.005 + 1e-9) + 1
    np.testing.assert_allclose(ref.zr, circle.sample(ref.t + circle.t[0]), atol=1e-12)


# ----------------------------------------------------------------------------------- shapes
@pytest.mark.parametrize("controller", ["open_loop", "continuous", "robust", "intermittent"])
def test_shapes_and_finiteness(circle, controller):
    noise = NoiseModel(a=0.1, b=0.1, relative_to="reference")
    res = simulate(circle, controller, l=L, k=1.3, m=0.3, start=START, noise=noise, delay_steps=2,
                   epsilon=0.2, p=0.25, trials=7, seed=SEED)
    T, S = 7, len(circle)
    assert res.zb.shape == (T, S, 2) and res.zc.shape == (T, S, 2)
    for a in (res.theta, res.v, res.w, res.e_norm, res.n_v, res.n_w, res.trigger):
        assert a.shape == (T, S)
    for a in (res.zb, res.theta, res.v, res.w, res.e_norm):
        assert np.all(np.isfinite(a))
    if res.bound is not None:
        assert res.bound.shape == (T, S)
        assert np.all(np.isfinite(res.bound[res.bound_valid]))  # never NaN where a bound exists
    if controller == "open_loop":
        assert res.bound is None and res.v_bound is None
    if controller == "intermittent":
        assert res.trigger[:, 0].all() and res.trigger.sum() > T
    else:
        assert not res.trigger.any()
    summ = res.summary()
    assert len(summ) == 1 and summ[0]["trials"] == T


def test_base_point_geometry(circle):
    res = simulate(circle, "continuous", l=L, k=1.0, m=1.0, start=START)
    np.testing.assert_allclose(res.zb[0, :, 0], res.zc[0, :, 0] + L * np.cos(res.theta[0]), atol=1e-12)
    np.testing.assert_allclose(res.zb[0, :, 1], res.zc[0, :, 1] + L * np.sin(res.theta[0]), atol=1e-12)
    assert res.zc[0, 0].tolist() == [START[0], START[1]] and res.theta[0, 0] == START[2]


def test_default_start_is_on_the_reference(circle):
    res = simulate(circle, "continuous", l=L, k=1.0, m=1.0)
    assert res.e_norm[0, 0] < 1e-12
    assert res.e_norm.max() < 0.02  # tracks from the start (discretisation only)


def test_start_base(circle):
    res = simulate(circle, "continuous", l=L, k=1.0, m=1.0, start_base=(2.0, 1.0, 0.5))
    np.testing.assert_allclose(res.zb[0, 0], [2.0, 1.0])
    assert res.e_norm[0, 0] == pytest.approx(1.0)


def test_seeded_and_reproducible(lane):
    noise = NoiseModel(a=0.1, b=0.5, relative_to="command")
    a = simulate(lane, "robust", l=2, k=2, m=5, noise=noise, delay_steps=4, trials=30, seed=3)
    b = simulate(lane, "robust", l=2, k=2, m=5, noise=noise, delay_steps=4, trials=30, seed=3)
    c = simulate(lane, "robust", l=2, k=2, m=5, noise=noise, delay_steps=4, trials=30, seed=4)
    np.testing.assert_array_equal(a.e_norm, b.e_norm)
    assert not np.array_equal(a.e_norm, c.e_norm)
    assert len({round(float(x), 12) for x in a.e_norm[:, -1]}) == 30  # trials differ


def test_noiseless_trials_identical(circle):
    res = simulate(circle, "continuous", l=L, k=2, m=1, start=START, trials=5)
    assert np.all(res.e_norm == res.e_norm[0])


def test_vectorized_equals_one_trial_at_a_time(lane):
    """Rows are independent: a batch's rows equal separate runs with the same draws."""
    noise = NoiseModel(a=0.2, b=1.0, relative_to="command")
    # group 0 of a batch draws first from the generator: it equals a lone run with the same seed
    batch = simulate(lane, "robust", l=2, k=2, m=5, noise=[noise, noise], delay_steps=[4, 8], trials=25,
                     seed=5)
    alone = simulate(lane, "robust", l=2, k=2, m=5, noise=noise, delay_steps=4, trials=25, seed=5)
    np.testing.assert_array_equal(batch.e_norm[batch.group == 0], alone.e_norm)
    # noiseless levels: each batch row equals the separate single-trial run of its delay
    batch = simulate(lane, "robust", l=2, k=2, m=5, delay_steps=[0, 4, 8], trials=2)
    for gi, d in enumerate((0, 4, 8)):
        single = simulate(lane, "robust", l=2, k=2, m=5, delay_steps=d, trials=1)
        np.testing.assert_array_equal(batch.e_norm[batch.group == gi][0], single.e_norm[0])


def test_groups_labels_and_summary(lane):
    noises = [NoiseModel(), NoiseModel(a=0.1, b=0.5, relative_to="command")]
    res = simulate(lane, "robust", l=2, k=2, m=5, noise=noises, delay_steps=[0, 4], trials=10, seed=1,
                   group_labels=["quiet", "noisy"])
    summ = res.summary()
    assert [d["label"] for d in summ] == ["quiet", "noisy"]
    assert summ[0]["rms"] < summ[1]["rms"]
    assert summ[1]["delay_steps"] == 4


def test_open_loop_keeps_the_initial_offset(circle):
    res = simulate(circle, "open_loop", l=L, start_base=(1.2, 1.0, math.pi / 2), integrator="euler_base")
    # noiseless, base-point Euler: ė = ż_r − J J⁻¹ ż_r = 0 exactly, the offset never shrinks
    np.testing.assert_allclose(res.e_norm[0], 0.2, atol=1e-9)


@pytest.mark.parametrize("source,integrator", [("centroid", "euler"), ("base", "euler_base")])
def test_noiseless_heading_estimate_is_exact(lane, source, integrator):
    """(3.6) without noise recovers θ exactly: centroid chords under the centroid Euler, base-point
    chords (corrected by atan2(ℓ w, v)) under the base-point Euler."""
    res = simulate(lane, "robust", l=2, k=2, m=5, delay_steps=4, start_base=(0.0, 1.0, 0.3),
                   integrator=integrator, heading_source=source)
    err = np.abs(np.mod(res.theta - res.theta_hat + np.pi, 2 * np.pi) - np.pi)
    assert err.max() < 1e-9


def test_delay_seconds_round_to_steps(lane):
    res = simulate(lane, "robust", l=2, k=2, m=5, delay_s=0.33)
    assert res.delay_steps == [4]  # 0.33 s / 0.08 s = 4.1


def test_integrators_agree_as_h_shrinks(circle):
    out = {}
    for integ in ("euler", "euler_base", "rk4"):
        out[integ] = simulate(circle, "continuous", l=L, k=2, m=1, start=START, dt=0.001, integrator=integ)
    for integ in ("euler_base", "rk4"):
        assert np.abs(out[integ].e_norm - out["euler"].e_norm).max() < 2e-3


def test_clamp_respects_limits_and_drops_the_bound(circle):
    res = simulate(circle, "continuous", l=L, k=2, m=1, start=START, limits=(1.5, 5.0), clamp=True)
    assert np.abs(res.v).max() <= 1.5 and np.abs(res.w).max() <= 5.0
    assert res.bound is None and "clipped" in res.bound_reason[0]


def test_intermittent_noiseless_model_between_triggers(circle):
    """Between triggers the controller's heading is the noiseless model's: with no noise realised
    (a tiny bound) the model and the robot coincide, so θ̂ = θ."""
    res = simulate(circle, "intermittent", l=L, dt=0.01, start_base=(2.0, 1.0, 0.5),
                   noise=NoiseModel(a=1e-9, b=1e-9, relative_to="absolute"), epsilon=0.2, p=0.25)
    np.testing.assert_allclose(res.theta_hat[0], res.theta[0], atol=1e-6)


# ----------------------------------------------------------------------------------- discretisation
@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("h", [0.005, 0.08, 0.3])
def test_step_remainder_bound_holds(integrator, h):
    """‖Δz_b − h J(θ)[v, w]ᵀ‖ ≤ step_remainder_bound for every integrator, at random states."""
    rng = np.random.default_rng(SEED)
    n = 5000
    xc, yc, th = rng.uniform(-3, 3, n), rng.uniform(-3, 3, n), rng.uniform(-4, 4, n)
    v, w = rng.uniform(-5, 5, n), rng.uniform(-8, 8, n)
    for l in (0.05, 0.3, 2.0):  # noqa: E741
        x2, y2, th2 = _step(integrator, xc, yc, th, v, w, h, l)
        c, sn, c2, s2 = np.cos(th), np.sin(th), np.cos(th2), np.sin(th2)
        dzb = np.stack((x2 + l * c2 - xc - l * c, y2 + l * s2 - yc - l * sn))
        euler = h * np.stack((v * c - l * w * sn, v * sn + l * w * c))  # h J(θ) [v, w]ᵀ (2.3)
        r = np.hypot(*(dzb - euler))
        bound = step_remainder_bound(integrator, v, w, h, l)
        assert np.all(r <= bound + 1e-12), (r - bound).max()
        if integrator == "euler_base":
            assert r.max() < 1e-12
        else:
            small = np.abs(h * w) < 0.1  # the bound is tight for small turns
            assert np.max(r[small] / bound[small]) > 0.95


def test_allowance_accumulates_and_restarts_at_triggers(circle):
    res = simulate(circle, "intermittent", l=L, dt=0.01, start_base=(2.0, 1.0, 0.5),
                   noise=NoiseModel(a=0.1, b=0.1, relative_to="reference"), epsilon=0.2, p=0.25, seed=SEED)
    a = res.discretisation_allowance
    assert a.shape == res.e_norm.shape and np.all(a >= 0)
    assert np.all(a[res.trigger] == 0)  # the bound (4.14) restarts at the measured ‖e(t_k)‖
    no_trig = ~res.trigger[:, 1:]
    assert np.all(np.diff(a, axis=1)[no_trig] >= 0)
    full = discretisation_allowance("euler", res.v + res.n_v, res.w + res.n_w, 0.01, L)
    assert np.all(a <= full + 1e-15) and a[0, -1] < full[0, -1]


def test_exact_solution_is_not_an_upper_bound(circle, lane):
    """(2.10) (continuous, no noise) is compared by deviation, never counted as violations; an
    upper bound that is 0 ((3.8) without noise from e(0) = 0) is crossed only within the allowance."""
    res = simulate(circle, "continuous", l=L, k=1.3, m=0.3, start=START)
    d = res.summary()[0]
    assert res.bound_exact.all() and d["bound"] == "(2.10)" and d["bound_exact"]
    assert d["bound_violations"] is None and d["bound_crossings"] is None and res.bound_violations() == 0
    assert 1e-3 < d["exact_deviation"] < 0.02 and d["exact_deviation_per_h"] == pytest.approx(
        d["exact_deviation"] / res.params["h"])
    assert np.sum(res.e_norm > res.bound) > 50  # the discrete error is above (2.10) at many samples
    rob = simulate(lane, "robust", l=2, k=2, m=5, trials=2)
    d = rob.summary()[0]
    assert not rob.bound_exact.any() and d["bound"] == "(3.8)" and d["exact_deviation"] is None
    assert np.all(rob.bound == 0) and d["bound_crossings"] > 50  # Euler's own 1.5 mm error
    assert d["bound_violations"] == 0 and d["allowance"] > rob.e_norm.max()
    noisy = simulate(circle, "continuous", l=L, k=2, m=1, start=START, trials=3, seed=SEED,
                     noise=NoiseModel(a=0.05, b=0.1))
    assert noisy.summary()[0]["bound"] == "(3.8)" and not noisy.bound_exact.any()


def test_mixed_groups_report_their_own_bound(lane):
    res = simulate(lane, "continuous", l=2, k=2, m=5, noise=[NoiseModel(), NoiseModel(a=0.1, b=0.1)],
                   trials=2, seed=SEED)
    a, b = res.summary()
    assert a["bound"] == "(2.10)" and a["bound_exact"] and a["bound_violations"] is None
    assert b["bound"] == "(3.8)" and not b["bound_exact"] and b["bound_violations"] == 0


# ----------------------------------------------------------------------------------- noise
@pytest.mark.parametrize("model", ["uniform", "smooth"])
@pytest.mark.parametrize("relative_to", ["absolute", "reference", "command"])
def test_noise_within_its_bounds(lane, model, relative_to):
    nz = NoiseModel(a=0.3, b=0.6, model=model, relative_to=relative_to)
    res = simulate(lane, "robust", l=2, k=2, m=5, noise=nz, delay_steps=2, trials=200, seed=SEED)
    if relative_to == "absolute":
        bv, bw = 0.3, 0.6
    elif relative_to == "reference":
        bv, bw = 0.3 * res.v_r, 0.6 * res.v_r / 2
    else:
        bv, bw = 0.3 * np.abs(res.v), 0.6 * np.abs(res.w)
    assert np.all(np.abs(res.n_v) <= bv + 1e-12) and np.all(np.abs(res.n_w) <= bw + 1e-12)
    assert np.all(np.abs(res.n_v) <= res.n_v_bar[0] + 1e-9)  # the scalar bound given to (3.8)
    assert np.all(np.abs(res.n_w) <= res.n_w_bar[0] + 1e-9)
    assert np.abs(res.n_w).max() > 0.5 * np.max(bw)  # and it is used


def test_smooth_noise_is_bounded_and_smooth():
    rng = np.random.default_rng(0)
    xv, xw = smooth_unit_noise(rng, 500, 2000, 0.01)
    assert np.abs(xv).max() <= 1.0 and np.abs(xw).max() <= 1.0
    assert np.abs(xv).max() > 0.7  # reaches a good part of the bound
    ac = np.mean(xv[:, 1:] * xv[:, :-1]) / np.mean(xv * xv)
    assert ac > SMOOTH_AUTOCORR_MIN
    u = NoiseModel(a=1, b=1).unit(np.random.default_rng(0), 500, 2000, 0.01)[0]
    assert abs(np.mean(u[:, 1:] * u[:, :-1]) / np.mean(u * u)) < 0.05


def test_noise_model_validation():
    with pytest.raises(ParameterError, match="--noise-v"):
        NoiseModel(a=-1)
    with pytest.raises(ParameterError, match="--noise-model"):
        NoiseModel(model="gaussian")
    with pytest.raises(ParameterError, match="--noise-relative-to"):
        NoiseModel(relative_to="speed")


# ----------------------------------------------------------------------------------- bad parameters
@pytest.mark.parametrize("kwargs,name", [
    ({"l": 0.0}, "l"),
    ({"l": -0.1}, "l"),
    ({"k": 0.0}, "k"),
    ({"m": -1.0}, "m"),
    ({"trials": 0}, "--trials"),
    ({"controller": "pid"}, "--controller"),
    ({"integrator": "rk45"}, "--integrator"),
    ({"controller": "intermittent", "epsilon": 0.0, "p": 0.25}, "--epsilon"),
    ({"controller": "intermittent", "epsilon": 0.2, "p": 1.0}, "--p"),
    ({"controller": "intermittent", "epsilon": 0.2, "p": -0.1}, "--p"),
    ({"controller": "intermittent", "epsilon": 0.2, "p": 0.25}, "--noise-v"),  # needs noise bounds
    ({"dt": 0.0}, "--dt"),
    ({"delay_steps": -1}, "--delay-steps"),
    ({"start": (1.0, 2.0)}, "--start"),
])
def test_bad_parameters(circle, kwargs, name):
    args = {"l": L, "k": 1.0, "m": 1.0}
    args.update(kwargs)
    controller = args.pop("controller", "continuous")
    with pytest.raises(TrackingError) as exc:
        simulate(circle, controller, **args)
    assert str(exc.value).startswith(name) or name in str(exc.value)


def test_bound_unavailable_is_reported_not_nan(lane):
    noise = NoiseModel(a=0.3, b=1.5, relative_to="command")
    res = simulate(lane, "robust", l=2, k=2, m=5, noise=noise, delay_steps=12, trials=3, seed=1)
    assert res.bound is None and not res.bound_valid.any()
    assert "π/2" in res.bound_reason[0]
    assert res.summary()[0]["bound"] is None


def test_bad_numbers_are_parameter_errors(circle) -> None:
    # NaN trials / delay steps raised a bare ValueError from int(); the remainder bound took any l, h
    with pytest.raises(ParameterError, match="--trials"):
        simulate(circle, l=L, trials=math.nan)
    with pytest.raises(ParameterError, match="--delay-steps"):
        simulate(circle, "robust", l=L, delay_steps=math.nan)
    with pytest.raises(ParameterError, match="--delay-steps"):
        simulate(circle, "robust", l=L, delay_steps=[0, math.inf])
    with pytest.raises(ParameterError, match=r"^l:"):
        step_remainder_bound("euler", np.ones(3), np.ones(3), 0.02, 0.0)
    with pytest.raises(ParameterError, match=r"^h:"):
        step_remainder_bound("euler", np.ones(3), np.ones(3), 0.0, L)
    with pytest.raises(ParameterError, match="integrator"):
        step_remainder_bound("midpoint", np.ones(3), np.ones(3), 0.02, L)
    with pytest.raises(ParameterError, match=r"^l:"):
        discretisation_allowance("euler", np.ones((1, 3)), np.ones((1, 3)), 0.02, math.nan)


@pytest.mark.parametrize("relative_to", ["absolute", "reference"])
def test_noise_rejects_bad_l(relative_to: str) -> None:
    # reference-relative noise divided by l: l = 0 gave inf/NaN noise or ZeroDivisionError
    nz = NoiseModel(a=0.1, b=0.1, relative_to=relative_to)
    xi = np.zeros((1, 2))
    for call in (lambda: nz.bounds(1.0, 0.0), lambda: nz.bounds_per_step(np.ones(2), 0.0),
                 lambda: nz.scale(xi, xi, np.ones(2), 0.0)):
        with pytest.raises(ParameterError, match=r"^l:"):
            call()


def test_missing_bound_is_reported_on_the_plot(circle) -> None:
    # heading noise so large that θ_e may exceed π/2: Lemma 6 has no bound for any trial, so
    # res.bound is None; the error plot said nothing then (the notice needed some valid bound)
    mpl = pytest.importorskip("matplotlib")
    mpl.use("Agg")
    import matplotlib.pyplot as plt

    from trajectory_tracking.plotting import plot_error

    res = simulate(circle, "robust", l=L, k=1.0, m=1.0, noise=NoiseModel(a=0.0, b=200.0),
                   delay_steps=3, seed=SEED)
    assert res.bound is None and res.bound_reason[0]
    fig, ax = plt.subplots()
    try:
        for group in (None, 0):
            ax.clear()
            plot_error(ax, res, group)
            labels = ax.get_legend_handles_labels()[1]
            assert any(lab.startswith("no (3.8)") for lab in labels), labels
            ys = [np.asarray(line.get_ydata(), dtype=float) for line in ax.get_lines()]
            assert all(np.isfinite(y).all() for y in ys)
    finally:
        plt.close(fig)


def test_robust_without_delay_uses_the_true_heading(lane):
    """δ = 0: the controller's heading is the true θ (the thesis' code), so (3.8) gets θ_e = 0."""
    noise = NoiseModel(a=0.1, b=0.5, relative_to="command")
    res = simulate(lane, "robust", l=2.0, k=2, m=5, noise=noise, delay_steps=0, trials=5, seed=1,
                   integrator="euler_base")
    assert res.theta_hat is not None
    np.testing.assert_array_equal(res.theta_hat, res.theta)
    assert res.extra["theta_e_bound"] == [0.0]


def test_start_offsets_and_noise_sequences(lane):
    """Per-trial start offsets move each base point (own (3.8) from its ‖e(0)‖); given noise is executed."""
    T = 3
    steps = len(simulate(lane, "continuous", l=2.0).t)
    off = np.array([[0.0, 0.1], [0.0, -0.2], [0.0, 0.3]])
    z = np.zeros((T, steps))
    seqs = (np.full((T, steps), 0.05), z, z, z)
    res = simulate(lane, "robust", l=2.0, k=2, m=5, trials=T, start_offsets=off, noise_sequences=seqs,
                   delay_steps=2, heading_source="centroid_euler", integrator="euler_base")
    np.testing.assert_allclose(res.e_norm[:, 0], [0.1, 0.2, 0.3], atol=1e-12)
    np.testing.assert_allclose(res.n_v, 0.05)
    assert res.n_v_bar == [pytest.approx(0.05)] and res.n_w_bar == [0.0]
    if res.bound is not None:
        valid = res.bound_valid
        np.testing.assert_allclose(res.bound[valid, 0], res.e_norm[valid, 0], rtol=1e-9)
    with pytest.raises(ParameterError, match="start_offsets"):
        simulate(lane, "continuous", l=2.0, trials=2, start_offsets=np.zeros((3, 2)))


def test_centroid_euler_heading_is_exact_without_noise(lane):
    """A separately Euler-integrated centroid (the thesis' Experiment 3 code): θ̂ = θ without noise."""
    res = simulate(lane, "robust", l=2.0, k=2, m=5, delay_steps=3, heading_source="centroid_euler",
                   integrator="euler_base", start_base=(0.0, 0.3, 0.0))
    assert res.theta_hat is not None
    np.testing.assert_allclose(res.theta_hat, res.theta, atol=1e-9)
