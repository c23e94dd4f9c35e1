"""Simulation-based property tests of the thesis' guarantees.

Each test runs the vectorized simulator and checks one guarantee on every sample of every
trial: (2.10), (2.15), (3.3), (3.8), (4.19), (4.25) and Lemma 9. Thresholds are module
constants; the measured margins are in the comments (seeded runs).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from trajectory_tracking import control, intermittent, trajectory
from trajectory_tracking.experiments import exp12, exp34, exp67
from trajectory_tracking.model import wrap_angle
from trajectory_tracking.noise import NoiseModel
from trajectory_tracking.simulation import simulate

SEED = 7
L_CIRCLE = 0.3
START_EXP1 = (1.0 + 2 * L_CIRCLE, 1.0, math.pi / 4)  # centroid at z_r(0) + (2ℓ, 0), θ(0) = π/4

#: (2.10) vs Euler at step h: |‖e‖ − (2.10)| ≤ DISC_C_MPS · h (first order; measured 0.52 h for
#: k = 2, m = 1 and 0.20 h for k = 1.3, m = 0.3, with the euler and rk4 integrators alike: the
#: zero-order hold of the command and the forward-difference reference dominate).
DISC_C_MPS = 1.0
FINE_STEPS_S = (0.005, 0.001)

#: Float tolerance [m] for the exact Euler identities.
FLOAT_TOL_M = 1e-12

#: Monte Carlo trials per Experiment 4 level for (3.8) (2000 × 4 levels run in ~0.2 s).
EXP4_MC_TRIALS = 2000

#: Trials for the intermittent guarantees (Experiment 6).
EXP6_MC_TRIALS = 100


@pytest.fixture(scope="module")
def circle() -> trajectory.Trajectory:
    return trajectory.load("circle")


def euler_remainder(res) -> np.ndarray:
    """Accumulated Euler-on-centroid remainder ``Σ_{s<t} ℓ (h w_s)² / 2`` [m], shape (T, S).

    With ``integrator="euler"`` the base point moves by ``h J(θ) u + r`` with
    ``‖r‖ = ℓ ‖e^{i h w} − 1 − i h w‖ ≤ ℓ (h w)² / 2`` (w executed), the only difference from the
    base-point form, in which ``e[t+1] = e[t] − h K(e[t])`` holds exactly. This is the allowance
    the simulator exposes (``SimResult.discretisation_allowance``), so the tests, the summary and
    the figures apply the same one; :func:`test_allowance_is_the_euler_remainder` checks that.
    """
    return res.discretisation_allowance


def test_allowance_is_the_euler_remainder(circle):
    """The simulator's allowance is Σ ℓ (h w)²/2 with the executed w, recomputed here."""
    noise = NoiseModel(a=0.1, b=0.3, relative_to="reference")
    res = simulate(circle, "robust", l=L_CIRCLE, k=2.0, m=1.0, start=START_EXP1, noise=noise,
                   delay_steps=2, trials=5, seed=SEED)
    h = res.params["h"]
    lw = L_CIRCLE * (h * (res.w + res.n_w)) ** 2 / 2.0
    expected = np.zeros_like(lw)
    expected[:, 1:] = np.cumsum(lw[:, :-1], axis=1)
    np.testing.assert_allclose(res.discretisation_allowance, expected, rtol=1e-12, atol=1e-15)


# ---------------------------------------------------------------------------------- (2.10)
@pytest.mark.parametrize("k,m", exp12.EXP1_CASES)
@pytest.mark.parametrize("dt", FINE_STEPS_S)
def test_exact_error_2_10_within_discretisation(circle, k, m, dt):
    res = simulate(circle, "continuous", l=L_CIRCLE, k=k, m=m, dt=dt, start=START_EXP1)
    assert res.bound_kind == "(2.10)" and res.bound is not None and res.bound_exact.all()
    dev = np.abs(res.e_norm[0] - res.bound[0]).max()
    assert dev <= DISC_C_MPS * dt, f"|sim - (2.10)| = {dev:.3g} m > {DISC_C_MPS} * {dt}"
    d = res.summary()[0]  # the summary reports the same deviation, and no violations against it
    assert d["exact_deviation"] == dev and d["exact_deviation_per_h"] == pytest.approx(dev / dt)
    assert d["bound_violations"] is None and res.bound_violations() == 0


def test_exact_error_2_10_first_order_convergence(circle):
    devs = []
    for dt in (0.004, 0.002, 0.001):
        res = simulate(circle, "continuous", l=L_CIRCLE, k=2.0, m=1.0, dt=dt, start=START_EXP1)
        devs.append(np.abs(res.e_norm[0] - res.bound[0]).max())
    ratios = [devs[i] / devs[i + 1] for i in range(2)]
    assert all(1.7 < r < 2.3 for r in ratios), ratios  # halving h halves the error: first order


def test_euler_base_linear_phase_is_exact(circle):
    """Experiment 1 Case 2 (linear phase of (2.10)): ‖e[n]‖ = ‖e(0)‖ − k m n h to float rounding.

    With Euler on the base-point form (2.3) and the forward-difference reference, the discrete
    closed loop is exactly ``e[t+1] = e[t] − h K(e[t])``; saturated, ``K`` is parallel to ``e``.
    """
    k, m = exp12.EXP1_CASES[1]
    res = simulate(circle, "continuous", l=L_CIRCLE, k=k, m=m, start=START_EXP1, integrator="euler_base")
    e0 = res.e_norm[0, 0]
    t_star = control.exact_t_star(e0, k, m)
    lin = res.t <= t_star
    assert lin.sum() > 50  # 70 samples
    dev = np.abs(res.e_norm[0, lin] - (e0 - k * m * res.t[lin])).max()
    assert dev <= FLOAT_TOL_M, dev  # measured 1.2e-15 m


def test_euler_centroid_linear_phase_within_remainder(circle):
    """The thesis' Euler on the centroid (2.1): the linear phase is *not* exact (measured 4.1e-3 m
    over 70 steps at h = 0.02); its deviation is bounded by the accumulated remainder
    ``Σ ℓ (h w)² / 2`` (see :func:`euler_remainder`), measured 0.025 m there."""
    k, m = exp12.EXP1_CASES[1]
    res = simulate(circle, "continuous", l=L_CIRCLE, k=k, m=m, start=START_EXP1, integrator="euler")
    e0 = res.e_norm[0, 0]
    closed = e0 - k * m * res.t
    lin = (closed > m) & (res.e_norm[0] > m)
    dev = np.abs(res.e_norm[0, lin] - closed[lin])
    allowance = euler_remainder(res)[0, lin]
    assert dev.max() > 1e-4  # not exact: the reading "exact up to rounding" holds for euler_base only
    assert np.all(dev <= allowance + FLOAT_TOL_M), (dev.max(), allowance.max())


# ---------------------------------------------------------------------------------- (2.15), (4.25)
@pytest.mark.parametrize("controller,noise,delay", [
    ("continuous", NoiseModel(), 0),
    ("continuous", NoiseModel(a=0.3, b=0.3, relative_to="reference"), 0),
    ("robust", NoiseModel(a=0.1, b=0.5, relative_to="command"), 4),
    ("robust", NoiseModel(a=0.2, b=1.0, relative_to="command", model="smooth"), 8),
])
def test_velocity_bounds_2_15_never_exceeded(circle, controller, noise, delay):
    res = simulate(circle, controller, l=L_CIRCLE, k=2.0, m=1.0, start=START_EXP1, noise=noise,
                   delay_steps=delay, trials=200, seed=SEED)
    assert res.v_bound is not None and res.w_bound is not None
    assert res.velocity_violations() == 0
    # the bound is not vacuous: the commands come within 10 % of it somewhere
    assert np.max(np.abs(res.v) / res.v_bound) > 0.9


@pytest.mark.parametrize("a,eps", [(0.1, 0.2), (0.3, 0.3)])
def test_velocity_bounds_4_25_never_exceeded(circle, a, eps):
    res = simulate(circle, "intermittent", l=L_CIRCLE, dt=0.01, start_base=(2.0, 1.0, math.pi / 6),
                   noise=NoiseModel(a=a, b=a, relative_to="reference"), epsilon=eps, p=0.25,
                   trials=50, seed=SEED)
    assert res.v_bound is not None
    assert res.velocity_violations() == 0
    # the proven bound must hold with the a priori p̄ = min(p, 0.99) too (it is larger)
    pol_vb, pol_wb = intermittent.IntermittentPolicy(
        l=L_CIRCLE, n_v_max=res.n_v_bar[0], n_w_max=res.n_w_bar[0], epsilon=eps, p=0.25,
        v_r=float(res.v_r.max())).velocity_bounds(res.v_r)
    assert np.all(np.abs(res.v) <= pol_vb + 1e-9) and np.all(np.abs(res.w) <= pol_wb + 1e-9)


# ---------------------------------------------------------------------------------- (3.3)
@pytest.mark.parametrize("delay", [0, 4, 12])
@pytest.mark.parametrize("shape", ["uniform", "smooth"])
def test_heading_error_3_3(delay, shape):
    """|θ_e| ≤ δ max|n_w| with δ the estimator window (d + 1) h; measured ratio ≤ 0.90."""
    traj = trajectory.load("lane_change")
    noise = NoiseModel(a=0.2, b=1.0, relative_to="command", model=shape)
    res = simulate(traj, "robust", l=2.0, k=2.0, m=5.0, noise=noise, delay_steps=delay, trials=300, seed=SEED)
    theta_e = np.abs(wrap_angle(res.theta - res.theta_hat))
    window = (delay + 1) * res.params["h"]
    bound = window * np.abs(res.n_w).max(axis=1, keepdims=True)  # (3.3) per trial
    assert np.all(theta_e <= bound + 1e-12), (theta_e - bound).max()
    assert np.all(theta_e <= res.extra["theta_e_bound"][0] + 1e-12)  # a priori δ n̄_w


# ---------------------------------------------------------------------------------- (3.8)
@pytest.mark.slow
@pytest.mark.parametrize("noise_bounds", ["a_priori", "observed"])
def test_robust_bound_3_8_experiment_4(noise_bounds):
    """(3.8) is never crossed over EXP4_MC_TRIALS trials per Experiment 4 level where it exists.

    Allowance: the Euler-on-centroid remainder (:func:`euler_remainder`, ≤ 0.03 m here), which
    matters only at the noiseless level 1, where e(0) = 0 makes the bound 0 and the scheme's
    own 1.5 mm error would otherwise count. Measured margins (t > 0): a priori level 2: 10.8 m;
    observed levels 2, 3, 4: 0.15, 0.48, 1.6 m. A priori, levels 3 and 4 have no bound
    (|θ_e| ≤ δ n̄_w exceeds π/2); with the observed n̄ all four have one.
    """
    # the centroid Euler this test's allowance is stated for
    res = exp34.experiment_4_run(trials=EXP4_MC_TRIALS, seed=SEED, noise_bounds=noise_bounds,
                                 integrator="euler", e0_zero=True)
    allowance = euler_remainder(res)
    exists, missing = [], []
    for gi, d in enumerate(res.summary()):
        rows = res.group == gi
        if not res.bound_valid[rows].all():
            missing.append(f"{d['label']}: {d['bound_reason']}")
            continue
        exists.append(d["label"])
        excess = res.e_norm[rows] - res.bound[rows] - allowance[rows]
        assert excess.max() <= 1e-12, f"{d['label']}: (3.8) crossed by {excess.max():.3g} m"
        assert d["bound_violations"] == 0  # the summary applies the same allowance
    print(f"(3.8) [{noise_bounds}] exists for: {exists}; not for: {missing}")
    assert exists, f"(3.8) exists for no level: {missing}"
    if noise_bounds == "a_priori":
        assert len(exists) >= 2  # levels 1 and 2
    else:
        assert len(exists) == 4


def test_robust_bound_3_8_traffic_circle():
    """Experiment 3's tube: (3.8) exists for the large initial error and is never crossed."""
    # the text's parameters, the centroid Euler
    m3 = exp34.experiment_3_run(trials=200, seed=SEED, variant="text", integrator="euler")
    assert m3.bound is not None and m3.bound_valid.all()
    assert m3.e_norm[0, 0] > exp34.EXP3_TEXT_M  # starts in the saturated region
    excess = m3.e_norm - m3.bound - euler_remainder(m3)
    assert excess.max() <= 1e-12


# ---------------------------------------------------------------------------------- Chapter 4
@pytest.fixture(scope="module")
def exp6():
    return exp67.experiment_6_run(trials=EXP6_MC_TRIALS, seed=SEED)


def test_e_upper_4_14_never_crossed(exp6):
    assert exp6.bound is not None
    assert exp6.bound_violations() == 0
    assert (exp6.bound - exp6.e_norm).min() >= -1e-12


def test_decrease_4_19_at_every_trigger(exp6):
    """At every trigger t_{k+1}: ‖e(t_{k+1})‖ ≤ e_upper_k(t_{k+1}); in case 1 also
    ≤ ‖e(t_k)‖ − b₁² / (4 b₂) + b₂ h² (the trigger is rounded down to a sample, < h before the
    minimiser of (4.14)). Measured margin 0.036 m."""
    P = exp6.plans
    h = exp6.params["h"]
    checked = 0
    for i in range(exp6.trials):
        sel = np.nonzero(P["trial"] == i)[0]
        for a, b in zip(sel[:-1], sel[1:]):
            s = int(P["step"][b])
            e_next = exp6.e_norm[i, s]
            plan = intermittent.TriggerPlan(
                t_k=P["t_k"][a], e_k=P["e_k"][a], p_k=P["p_k"][a], t_f=P["t_f"][a], b1=P["b1"][a],
                b2=P["b2"][a], t_next=P["t_next"][a], case=int(P["case"][a]),
                guaranteed_next_error=P["guaranteed"][a], eta1=exp6.extra["eta1"][0])
            assert e_next <= plan.e_upper(exp6.t[s]) + 1e-12  # the bound in force until the reset
            if P["case"][a] == 1:
                guaranteed = P["e_k"][a] - P["b1"][a] ** 2 / (4.0 * P["b2"][a])  # (4.19)
                assert e_next <= guaranteed + P["b2"][a] * h * h + 1e-12
                assert e_next < P["e_k"][a]  # it decreases
                checked += 1
    assert checked >= exp6.trials  # several case-1 triggers per trial


def _exp6_policy(res) -> intermittent.IntermittentPolicy:
    """The policy the simulator ran (its a priori n̄ from the reference-relative noise)."""
    return intermittent.IntermittentPolicy(
        l=res.params["l"], n_v_max=res.n_v_bar[0], n_w_max=res.n_w_bar[0], epsilon=res.params["epsilon"],
        p=res.params["p"], v_r=float(res.v_r.max()))


def test_lemma_9_error_stays_within_epsilon(exp6):
    """Lemma 9 on Experiment 6, each ingredient checked where it can fail.

    - N is exactly the count (4.20) at p̄ implies: ``(N − 1) D(p̄) < ‖e(t₀)‖ − ε ≤ N D(p̄)``
      with ``D`` the guaranteed decrease (4.20) (an N off by one either way fails);
    - the premise ``p_k ≤ p̄`` at every case-1 trigger;
    - per case-1 trigger the decrease is at least ``D(p̄) − b₂ h²`` ((4.19) at ``p_k``, ``D``
      decreasing in ``p_k``, the trigger rounded down to a sample): measured at least 0.048 m
      against D(p̄) = 0.0092 m (p_k ≤ 0.606 against p̄ = 0.620); so at most N case-1 triggers
      (8 against N = 88 here);
    - from the first case-2 trigger on, ‖e‖ ≤ ε for good (measured max 0.191 m vs ε = 0.2 m).
    ``t_N`` itself is not reached in this run (14 triggers): see
    :func:`test_lemma_9_error_within_epsilon_after_t_n`.
    """
    P = exp6.plans
    eps = exp6.params["epsilon"]
    h = exp6.params["h"]
    n_needed = exp6.extra["triggers_needed"][0]
    assert n_needed is not None
    pol = _exp6_policy(exp6)
    assert pol.triggers_needed(exp6.e_norm[0, 0]) == n_needed
    p_bar = pol.p_bar()
    d_bar = float(intermittent.guaranteed_decrease(pol.eta1, p_bar, pol.v_r, pol.n_w_max))  # (4.20)
    e0 = exp6.e_norm[0, 0]
    assert (n_needed - 1) * d_bar < e0 - eps <= n_needed * d_bar * (1 + 1e-12)
    case1_total = 0
    for i in range(exp6.trials):
        mine = np.nonzero(P["trial"] == i)[0]
        c1 = mine[P["case"][mine] == 1]
        assert np.all(P["p_k"][c1] <= p_bar + 1e-12)  # Lemma 9's premise
        for a, b in zip(mine[:-1], mine[1:]):
            if P["case"][a] == 1:
                drop = P["e_k"][a] - exp6.e_norm[i, int(P["step"][b])]
                assert drop >= d_bar - P["b2"][a] * h * h - 1e-12, (i, drop, d_bar)
        case1_total += len(c1)
        assert len(c1) <= n_needed
        first2 = int(P["step"][mine[P["case"][mine] == 2]].min())
        assert exp6.e_norm[i, first2:].max() <= eps
    assert case1_total >= exp6.trials


#: A setting where Lemma 9's t_N comes within the run: the circle with Experiment 6's noise and
#: ε, a 0.4 m initial offset and p = 0.05 give N = 5 against 9 or 10 triggers per trial.
LEMMA9_OFFSET_M = 0.4
LEMMA9_P = 0.05
LEMMA9_TRIALS = 50


def test_lemma_9_error_within_epsilon_after_t_n(circle):
    """Lemma 9's claim itself: ‖e(t)‖ ≤ ε for every t ≥ t_N (the N-th trigger after t₀), in a
    setting whose every trial reaches t_N (asserted, not assumed). Measured max 0.024 m vs ε = 0.2 m."""
    z0 = circle.xy[0]
    res = simulate(circle, "intermittent", l=exp67.EXP6_L_M, dt=exp67.EXP6_H_S,
                   start_base=(z0[0] + LEMMA9_OFFSET_M, z0[1], exp67.EXP6_THETA0_RAD),
                   noise=NoiseModel(a=exp67.EXP6_NOISE[0], b=exp67.EXP6_NOISE[1], relative_to="reference"),
                   epsilon=exp67.EXP6_EPSILON_M, p=LEMMA9_P, trials=LEMMA9_TRIALS, seed=SEED)
    P = res.plans
    eps = res.params["epsilon"]
    n_needed = res.extra["triggers_needed"][0]
    assert n_needed is not None and n_needed >= 2
    assert res.e_norm[0, 0] > eps  # case 1 at t₀: Lemma 9 has something to say
    for i in range(res.trials):
        steps = P["step"][P["trial"] == i]  # steps[0] is t₀
        assert len(steps) > n_needed, f"trial {i}: t_N not reached ({len(steps)} triggers, N = {n_needed})"
        t_n = int(steps[n_needed])
        assert res.e_norm[i, t_n:].max() <= eps
