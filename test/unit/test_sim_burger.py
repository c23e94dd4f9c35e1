"""The calibrated Burger in the offline simulator (simulate(robot_model="burger"), sim_burger).

Properties: the actuator over trials is robot_sim's actuator row by row (the same code, the
scalar case being one robot); the closed loop on circle_tb3 converges under the Burger without a
command above the limits; trials are independent (a trial of a long run is the run of that
trial alone, with per-trial streams); the default kinematic model is untouched.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from trajectory_tracking import control, model
from trajectory_tracking import trajectory as trajmod
from trajectory_tracking.burger_model import BurgerActuator, BurgerModelParams
from trajectory_tracking.errors import ParameterError
from trajectory_tracking.noise import NoiseModel
from trajectory_tracking.simulation import simulate
from trajectory_tracking.trial_streams import TrialStreams

FINAL_ERROR_MAX_M = 0.02
"""Final error allowed on circle_tb3 under the Burger (convergence_burger.test's threshold)."""

BURGER_LAG_MIN_M = 0.002
"""The Burger's final error exceeds the kinematic robot's by at least this (its lag is real)."""

DT_S = 0.02
"""Step of the closed-loop runs [s] (circle_tb3's sample period)."""


@pytest.fixture(scope="module")
def tb3():
    return trajmod.load("circle_tb3")


@pytest.fixture(scope="module")
def short(tb3):
    """circle_tb3's first 10 s."""
    return trajmod.Trajectory(t=tb3.t[:500], xy=tb3.xy[:500])


def _run(traj, robot_model="burger", trials=3, noise=None, **kw):
    k, m = control.tune_gains(model.BURGER, traj.speed_max, margin=0.9)
    bm = BurgerModelParams()
    nz = NoiseModel(a=bm.noise_v_mps, b=bm.noise_w_radps, model="uniform") if noise is None else noise
    return simulate(traj, "robust", l=model.BURGER.l, k=k, m=m, dt=DT_S, noise=nz, trials=trials,
                    limits=(model.BURGER.v_max, model.BURGER.w_max), clamp=True, robot_model=robot_model,
                    **kw)


def test_actuator_over_trials_is_the_scalar_actuator_row_by_row():
    p = BurgerModelParams()
    rng = np.random.default_rng(4)
    n, h = 4, 1.0 / 120.0
    vec = BurgerActuator(p, trials=n)
    one = [BurgerActuator(p) for _ in range(n)]
    for s in range(400):
        v = rng.uniform(-0.25, 0.25, n) * (s < 200)  # then zero: the wheels stop
        w = rng.uniform(-3.0, 3.0, n) * (s < 200)
        vec.command(v, w, s * h)
        for j, a in enumerate(one):
            a.command(v[j], w[j], s * h)
        got = {g[0]: g for g in vec.substeps(s * h, (s + 1) * h, 0.0025, 0.5)}
        for j, a in enumerate(one):
            for start, end, v1, w1 in a.substeps(s * h, (s + 1) * h, 0.0025, 0.5):
                g = got.get(start)
                if v1 is None:  # this robot at rest: its row executes nothing
                    assert all(x[2] is None or (x[2][j] == 0.0 and x[3][j] == 0.0)
                               for x in got.values() if start <= x[0] < end)
                    continue
                # a moving robot: the same sub-step and, bit for bit, the same executed velocities
                assert g is not None and g[1] == end
                assert (float(g[2][j]), float(g[3][j])) == (v1, w1)
    assert np.all(vec.wheel_r == 0.0) and np.all(vec.wheel_l == 0.0)
    assert all(a.wheel_r == 0.0 and a.wheel_l == 0.0 for a in one)


def test_burger_converges_on_circle_tb3_within_the_limits(tb3):
    res = _run(tb3, trials=3, seed=1)
    kin = _run(tb3, robot_model="kinematic", trials=3, seed=1)
    for r in (res, kin):
        for a in (r.zb, r.theta, r.v, r.w, r.n_v, r.n_w, r.e_norm):
            assert np.all(np.isfinite(a))
        assert np.abs(r.v).max() <= model.BURGER.v_max
        assert np.abs(r.w).max() <= model.BURGER.w_max
    assert res.e_norm[:, -1].max() < FINAL_ERROR_MAX_M
    assert res.e_norm[:, -1].min() > kin.e_norm[:, -1].max() + BURGER_LAG_MIN_M  # it lags: not the unicycle
    # what the wheels executed stays within the wheels' limit (plus the noise bound)
    bm = BurgerModelParams()
    v_wheels = bm.speed_gain * bm.wheel_radius_m * bm.wheel_speed_max_radps * (1 + bm.wheel_ratio) / 2
    assert np.abs(res.v + res.n_v).max() <= v_wheels + bm.noise_v_mps + 1e-12
    assert res.bound is None and not res.bound_valid.any() and "burger" in res.bound_reason[0]
    assert kin.bound is not None


def test_burger_trials_are_independent(short):
    st = TrialStreams(11)
    many = _run(short, trials=10, streams=st)
    for j in (0, 6, 9):
        one = _run(short, trials=1, streams=st.at(j))
        for name in ("zb", "theta", "v", "w", "n_v", "n_w", "e_norm"):
            np.testing.assert_array_equal(getattr(many, name)[j], getattr(one, name)[0], err_msg=name)


def test_burger_stands_still_for_the_dead_time_then_deviates_from_the_command(short):
    res = _run(short, trials=1, noise=NoiseModel())
    p = BurgerModelParams()
    first = math.floor(p.dead_time_s / DT_S)  # steps that end before the first command acts
    assert np.all(res.zb[0, : first + 1] == res.zb[0, 0])
    assert np.any(res.zb[0, first + 1] != res.zb[0, 0])
    # on a noise-free run the executed turn rate differs from the command (turn gain, lag)
    assert np.abs(res.n_w).max() > 0.0


def test_unknown_robot_model_is_one_clear_error(short):
    with pytest.raises(ParameterError, match="--model"):
        _run(short, robot_model="tank", trials=1)
    with pytest.raises(ParameterError, match="burger_substep_s"):
        _run(short, trials=1, burger_substep_s=0.0)


def test_simulate_cli_model_burger(tmp_path, capsys):
    from trajectory_tracking.cli import simulate as cli

    out = tmp_path / "run.csv"
    assert cli.main(["--trajectory", "circle_tb3", "--controller", "robust", "--k", "1", "--m", "0.05",
                     "--model", "burger", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "calibrated Burger" in text
    assert f"|n_v| <= {BurgerModelParams().noise_v_mps:g} m/s" in text  # the model's fitted noise bound
    assert out.stat().st_size > 0
    assert cli.main(["--trajectory", "circle_tb3", "--model", "tank"]) == 2


def test_chunked_monte_carlo_under_burger_does_not_depend_on_the_chunk(short):
    from trajectory_tracking import montecarlo

    bm = BurgerModelParams()
    kw = {"l": model.BURGER.l, "k": 1.0, "m": 0.05, "noise": NoiseModel(a=bm.noise_v_mps, b=bm.noise_w_radps),
          "limits": (model.BURGER.v_max, model.BURGER.w_max), "clamp": True, "robot_model": "burger"}
    whole = montecarlo.run(short, "robust", trials=8, seed=3, chunk=8, progress=False, **kw)
    parts = montecarlo.run(short, "robust", trials=8, seed=3, chunk=3, progress=False, **kw)
    np.testing.assert_array_equal(whole.e_hist, parts.e_hist)
    for name, total in whole.summary_sum.items():  # summed in another order
        np.testing.assert_allclose(total, parts.summary_sum[name], rtol=1e-12, err_msg=name)
