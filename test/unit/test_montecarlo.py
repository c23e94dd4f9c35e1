"""Streaming Monte Carlo (montecarlo.py, trial_streams.py) and the probabilistic tubes (tubes.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from trajectory_tracking import montecarlo as mc
from trajectory_tracking import trajectory, tubes
from trajectory_tracking.experiments import exp34
from trajectory_tracking.noise import NoiseModel
from trajectory_tracking.simulation import simulate
from trajectory_tracking.trial_streams import TrialStreams

TRIALS = 300
"""Trials of the chunking tests [-]."""

CHUNKS = (TRIALS, 64, 37)
"""Chunk sizes whose results must agree [trials]."""

FLOAT_RTOL = 1e-12
"""Relative tolerance of the float sums between chunkings (their summation order differs)."""

COVERAGE_REPS = 300
"""Repetitions of the tube coverage test [-]."""

COVERAGE_MIN = 0.92
"""Smallest acceptable coverage of a 95 % bound over COVERAGE_REPS repetitions (about 3 sigma below)."""


def _exp4(level: int):
    return dict(l=exp34.EXP4_L_M, k=exp34.EXP4_K, m=exp34.EXP4_M, dt=exp34.EXP4_H_S,
                noise=exp34.exp4_noise_levels()[level], delay_steps=exp34.EXP4_DELAY_STEPS[level],
                integrator="euler_base")


@pytest.fixture(scope="module")
def lane():
    return trajectory.load("lane_change")


def test_trial_streams_rows_do_not_depend_on_the_chunk():
    whole = TrialStreams(5).uniform(1, 50, 7)
    for first, n in ((0, 3), (3, 10), (13, 37), (49, 1)):
        assert np.array_equal(TrialStreams(5, first).uniform(1, n, 7), whole[first:first + n])
    assert not np.array_equal(TrialStreams(6).uniform(1, 50, 7), whole)
    assert not np.array_equal(TrialStreams(5).uniform(2, 50, 7), whole)


def test_simulate_with_streams_is_per_trial(lane):
    kw = _exp4(2)
    kw["pose_drop"] = 0.2
    full = simulate(lane, "robust", trials=40, streams=TrialStreams(3), **kw)
    part = simulate(lane, "robust", trials=15, streams=TrialStreams(3, 20), **kw)
    np.testing.assert_array_equal(part.e_norm, full.e_norm[20:35])
    np.testing.assert_array_equal(part.n_w, full.n_w[20:35])


@pytest.mark.parametrize("level", [1, 3])
def test_results_for_a_seed_do_not_depend_on_the_chunk_size(lane, level):
    e0 = exp34.EXP4_E0_FACTOR * exp34.EXP4_E0_FRACTION * exp34.EXP4_N[level]
    runs = [mc.run(lane, "robust", trials=TRIALS, seed=11, chunk=c, e0_m=e0, progress=False, **_exp4(level))
            for c in CHUNKS]
    ref = runs[0]
    assert ref.n == TRIALS
    for st in runs[1:]:
        assert np.array_equal(st.e_hist, ref.e_hist)
        for name in mc.SUMMARIES:
            assert np.array_equal(st.summary_hist[name], ref.summary_hist[name])
            assert st.summary_max[name] == ref.summary_max[name]
            assert st.summary_min[name] == ref.summary_min[name]
            assert math.isclose(st.summary_sum[name], ref.summary_sum[name], rel_tol=FLOAT_RTOL)
        assert (st.violations, st.violating_trials, st.transmissions) == \
            (ref.violations, ref.violating_trials, ref.transmissions)
        if ref.bound_max is None:
            assert st.bound_max is None
        else:
            np.testing.assert_array_equal(st.bound_max, ref.bound_max)


def test_histogram_quantiles_within_the_stated_error(lane):
    kw = _exp4(3)
    streams = TrialStreams(2)
    res = simulate(lane, "robust", trials=TRIALS, streams=streams,
                   start_offsets=mc.lateral_offsets(lane, streams, TRIALS, 0.6), **kw)
    st = mc.run(lane, "robust", trials=TRIALS, seed=2, chunk=50, e0_m=0.6, progress=False, **kw)
    for p in (0.5, 0.9, 0.99, 1.0):
        exact = np.quantile(res.e_norm, p, axis=0, method="inverted_cdf")
        q = st.quantile(p)
        assert np.all(q >= exact)  # never below: a tube read from the histogram stays a bound
        assert np.all(q <= np.maximum(exact, mc.E_MIN_M) * (1.0 + mc.QUANTILE_REL_ERROR) * (1 + 1e-12))
    np.testing.assert_allclose(st.summary_max["max"], res.e_norm.max())
    np.testing.assert_allclose(st.summary_sum["final"] / TRIALS, res.e_norm[:, -1].mean(), rtol=1e-12)


def _synthetic(samples: np.ndarray) -> mc.MonteCarloStats:
    """Stats of samples ``(n, S)`` as if they were ‖e‖."""
    n, S = samples.shape
    st = mc.MonteCarloStats.empty(np.arange(S, dtype=float))
    idx = mc.bin_index(samples) + (np.arange(S) * mc.N_BINS)[None, :]
    st.e_hist += np.bincount(idx.ravel(), minlength=S * mc.N_BINS).reshape(S, mc.N_BINS)
    st.n = n
    return st


@pytest.mark.parametrize("method", tubes.METHODS)
def test_tube_bound_covers_the_true_quantile(method):
    rng = np.random.default_rng(0)
    p, n = 0.99, 3000
    q_true = -math.log(1.0 - p)  # exponential(1)
    hits = 0
    for _ in range(COVERAGE_REPS):
        st = _synthetic(rng.exponential(1.0, size=(n, 1)))
        tb = tubes.tube(st, p, 0.95, method=method, simultaneous=False)
        hits += bool(tb["upper"][0] >= q_true)
        assert tb["upper"][0] >= tb["quantile"][0]
    assert hits / COVERAGE_REPS >= COVERAGE_MIN


def test_binomial_rank_properties():
    from scipy.stats import binom

    for n, p, a in ((1000, 0.99, 0.05), (10**6, 0.999, 0.05 / 103), (50, 0.5, 0.1)):
        r = tubes.binomial_rank(n, p, a)
        assert binom.cdf(r - 1, n, p) >= 1 - a
        assert r == 1 or binom.cdf(r - 2, n, p) < 1 - a
    assert tubes.binomial_rank(100, 0.999, 0.05) == 101  # too few trials: no bound
    assert math.isinf(tubes.tube(_synthetic(np.ones((100, 2))), 0.999)["upper"][0])


def test_streaming_runs_the_intermittent_controller_and_counts_transmissions():
    circle = trajectory.load("circle")
    kw = dict(l=0.3, k=2.0, m=1.0, dt=0.01, epsilon=0.2, p=0.25, noise=NoiseModel(a=0.1, b=0.1,
              relative_to="reference"))
    a = mc.run(circle, "intermittent", trials=40, seed=1, chunk=40, progress=False, **kw)
    b = mc.run(circle, "intermittent", trials=40, seed=1, chunk=9, progress=False, **kw)
    assert a.bound_kind and a.bound_max is not None
    assert 0 < a.transmissions == b.transmissions and a.violations == b.violations
    assert np.array_equal(a.e_hist, b.e_hist)


def test_streaming_the_burger_claims_no_bound_and_does_not_depend_on_the_chunks():
    circle = trajectory.load("circle_tb3")
    kw = dict(l=0.0476, k=1.0, m=0.06, dt=0.08, delay_steps=2, noise=NoiseModel(a=0.005, b=0.05))
    a = mc.run(circle, "robust", trials=12, seed=3, chunk=12, progress=False, robot_model="burger", **kw)
    b = mc.run(circle, "robust", trials=12, seed=3, chunk=5, progress=False, robot_model="burger", **kw)
    kin = mc.run(circle, "robust", trials=12, seed=3, chunk=12, progress=False, **kw)
    assert kin.bound_max is not None and a.bound_max is None and a.bound_trials == 0
    assert "burger" in a.bound_reason and math.isnan(a.summary_row()["bound_max_m"])
    assert np.array_equal(a.e_hist, b.e_hist) and not np.array_equal(a.e_hist, kin.e_hist)


def test_chunks_on_a_local_dask_cluster_give_the_serial_result(lane):
    pytest.importorskip("dask.distributed")
    from trajectory_tracking import sweep

    kw = _exp4(3)
    ref = mc.run(lane, "robust", trials=TRIALS, seed=4, chunk=50, e0_m=0.6, progress=False, **kw)
    client = sweep.make_client(None, 2)
    try:
        st = mc.run(lane, "robust", trials=TRIALS, seed=4, chunk=50, e0_m=0.6, progress=False, client=client,
                    **kw)
    finally:
        cluster = client.cluster
        client.close()
        cluster.close()
    assert np.array_equal(st.e_hist, ref.e_hist)
    for a, b in zip(st.summary_row().values(), ref.summary_row().values()):  # merged in the same order
        assert a == b or (a != a and b != b)


def test_a_level_without_error_is_said_not_drawn_at_the_histogram_floor(lane, tmp_path):
    """Experiment 4's level 1 (no noise, e(0) = 0): its panel states the error, not the 1 µm floor."""
    kw = dict(trials=20, seed=1, progress=False, label="x")
    quiet = mc.run(lane, "robust", e0_m=0.0, **kw, **_exp4(0))
    noisy = mc.run(lane, "robust", e0_m=0.05, **kw, **_exp4(1))
    assert tubes.below_floor(quiet) and not tubes.below_floor(noisy)
    png = tmp_path / "t.png"
    drawn = tubes.plot_tubes([quiet, noisy], ["quiet", "noisy"], str(png))
    assert png.stat().st_size > 0 and len(drawn) == 2 * len(tubes.PROBABILITIES)
