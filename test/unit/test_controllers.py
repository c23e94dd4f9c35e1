"""Unit tests of the controller interface, the registry and the baselines (``controllers``)."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from trajectory_tracking import model
from trajectory_tracking import trajectory as trajmod
from trajectory_tracking.controllers import base, kanayama, mpc, pure_pursuit, registry
from trajectory_tracking.errors import ParameterError
from trajectory_tracking.noise import NoiseModel
from trajectory_tracking.sim_reference import make_reference
from trajectory_tracking.simulation import CONTROLLERS, simulate

SRC = Path(__file__).resolve().parents[2] / "src" / "trajectory_tracking"
GOLDEN = Path(__file__).resolve().parent / "data" / "simulate_golden.json"
BURGER = model.BURGER
LIMITS = (BURGER.v_max, BURGER.w_max)
BASELINES = ("kanayama", "pure_pursuit", "mpc")

#: circle_tb3 from a 5 cm start offset: ‖e‖ after 20 s below this [m] (measured ~1e-3 or less)
CONVERGED_M = 0.01
SETTLE_S = 20.0
OFFSET_M = 0.05
#: with the law broken the error stays above this after SETTLE_S [m]
BROKEN_M = 0.03
#: the refactored simulate against the numbers recorded before it [m, m/s, rad/s]
EQUIV_TOL = 1e-12


@pytest.fixture(scope="module")
def circle_tb3() -> trajmod.Trajectory:
    return trajmod.load("circle_tb3")


def _run(traj, name, trials=3, seed=1, noise=None, **kw):
    ctl = registry.get(name)
    ref = make_reference(traj)
    tuned = ctl.tune(BURGER, float(ref.v_r.max()), float(ref.v_r.mean()))
    k, m = tuned.pop("k", 1.0), tuned.pop("m", 1.0)
    ang = np.linspace(0.0, 2 * math.pi, trials, endpoint=False)
    off = OFFSET_M * np.stack((np.cos(ang), np.sin(ang)), axis=-1)
    return simulate(ref, name, l=BURGER.l, k=k, m=m, trials=trials, seed=seed, limits=LIMITS, clamp=True,
                    start_offsets=off, controller_params={**tuned, **kw},
                    noise=noise if noise is not None else NoiseModel(a=0.01, b=0.05))


# --- registry ---------------------------------------------------------------------------------
def test_registry_names_and_lookup():
    names = registry.names()
    assert len(set(names)) == len(names) == 7
    assert set(names) == {"open_loop", "continuous", "robust", "intermittent", *BASELINES}
    assert CONTROLLERS == names
    assert set(registry.THESIS) == {"open_loop", "continuous", "robust", "intermittent"}
    for n in names:
        c = registry.get(n)
        assert c.name == n and c.title
        assert c.measures.heading in base.HEADINGS
        for p in c.parameters:
            assert p.unit and p.doc
            assert p.check(p.default) == float(p.default)  # defaults inside their range
    with pytest.raises(ParameterError, match="--controller"):
        registry.get("pid")


def test_no_branch_on_a_controller_name_outside_the_registry():
    pat = re.compile(r"(mode|controller)\s*==")
    files = [SRC / "simulation.py", *sorted((SRC / "controllers").glob("*.py")),
             *sorted(SRC.glob("sim_*.py")), SRC / "compare.py"]
    hits = [f"{f.name}:{i}" for f in files for i, line in enumerate(f.read_text().splitlines(), 1)
            if pat.search(line)]
    assert hits == []


def test_parameters_are_checked():
    with pytest.raises(ParameterError, match="look_ahead_s"):
        registry.get("pure_pursuit").resolve({"look_ahead_s": -1.0})
    with pytest.raises(ParameterError, match="has no parameter"):
        registry.get("kanayama").resolve({"gain": 1.0})
    with pytest.raises(ParameterError, match="own argument"):
        registry.get("continuous").resolve({"k": 2.0})
    with pytest.raises(ParameterError, match="whole number"):
        registry.get("mpc").resolve({"horizon_steps": 2.5})


@pytest.mark.parametrize("name", BASELINES)
def test_baselines_need_the_limits(circle_tb3, name):
    with pytest.raises(ParameterError, match="limits"):
        simulate(circle_tb3, name, l=BURGER.l)


def test_tuning_uses_the_limits():
    ref = make_reference(trajmod.load("circle_tb3"))
    vr = float(ref.v_r.max())
    slow = model.RobotLimits(v_max=0.1, w_max=2.84, l=BURGER.l)
    for n in ("continuous", "robust"):
        t = registry.get(n).tune(BURGER, vr, vr)
        assert t["m"] * t["k"] <= min(BURGER.v_max, BURGER.l * BURGER.w_max) - vr  # (2.18)
    assert registry.get("mpc").tune(slow, vr, vr)["r_v"] > registry.get("mpc").tune(BURGER, vr, vr)["r_v"]
    assert registry.get("pure_pursuit").tune(BURGER, vr, vr)["look_ahead_s"] >= 2.0 / BURGER.w_max


# --- the baselines in simulate ----------------------------------------------------------------
@pytest.mark.parametrize("name", BASELINES)
def test_baseline_converges_on_circle_tb3(circle_tb3, name):
    res = _run(circle_tb3, name)
    s = int(SETTLE_S / float(res.params["h"]))
    assert res.e_norm[:, 0].min() > 0.9 * OFFSET_M
    assert res.e_norm[:, s:-int(2 / res.params["h"])].max() < CONVERGED_M


@pytest.mark.parametrize("name", BASELINES)
def test_baseline_never_exceeds_the_limits(circle_tb3, name):
    res = _run(circle_tb3, name, noise=NoiseModel(a=0.05, b=0.5))
    assert not res.extra["clipped"].any()  # the law clamps itself: the simulator's clamp never acts
    assert np.abs(res.v).max() <= BURGER.v_max + 1e-12
    assert np.abs(res.w).max() <= BURGER.w_max + 1e-12
    assert np.all(np.isfinite(res.v)) and np.all(np.isfinite(res.w))


_ORIG_KAN = kanayama.kanayama_command
_ORIG_PP = pure_pursuit.pure_pursuit_command
_ORIG_QP = mpc.condensed_qp


def _broken_kanayama(x_e, y_e, th_e, v_r, w_r, k_x, k_y, k_theta):
    return _ORIG_KAN(x_e, -y_e, th_e, v_r, w_r, k_x, k_y, k_theta)  # lateral sign flipped


def _broken_pure_pursuit(x, y, theta, gx, gy, look_ahead_s):
    v, w = _ORIG_PP(x, y, theta, gx, gy, look_ahead_s)
    return v, -w  # turns away from the goal


def _broken_condensed_qp(th_r, v_r, dt, q, r):
    H, F = _ORIG_QP(th_r, v_r, dt, q, r)
    return H, -F  # the gradient's sign flipped: drives the error up


@pytest.mark.parametrize("name,module,attr,broken", [
    ("kanayama", kanayama, "kanayama_command", _broken_kanayama),
    ("pure_pursuit", pure_pursuit, "pure_pursuit_command", _broken_pure_pursuit),
    ("mpc", mpc, "condensed_qp", _broken_condensed_qp),
])
def test_baseline_test_fails_when_the_law_is_broken(circle_tb3, monkeypatch, name, module, attr, broken):
    monkeypatch.setattr(module, attr, broken)
    res = _run(circle_tb3, name)
    s = int(SETTLE_S / float(res.params["h"]))
    assert res.e_norm[:, s:].max() > BROKEN_M


def test_mpc_always_osqp_matches_the_shortcut(circle_tb3):
    pytest.importorskip("osqp")
    kw = dict(l=BURGER.l, trials=2, seed=2, limits=LIMITS, clamp=True,
              start_offsets=np.array([[0.05, 0.0], [0.0, -0.1]]))
    short = simulate(circle_tb3.resample(0.05), "mpc", controller_params={"always_osqp": 0}, **kw)
    full = simulate(circle_tb3.resample(0.05), "mpc", controller_params={"always_osqp": 1}, **kw)
    assert np.abs(short.v - full.v).max() < 1e-4 and np.abs(short.w - full.w).max() < 1e-3


def test_condensed_qp_predicts_the_linear_model():
    rng = np.random.default_rng(0)
    N, dt = 6, 0.1
    th, vr = rng.uniform(-3, 3, N), rng.uniform(0.05, 0.2, N)
    q, r = (2.0, 3.0, 0.5), (0.7, 0.2)
    H, F = mpc.condensed_qp(th, vr, dt, q, r)
    x0, u = rng.normal(size=3), rng.normal(size=2 * N)
    x, cost = x0.copy(), 0.0
    for i in range(N):  # x̃[i+1] = A_i x̃[i] + B_i ũ[i]
        A = np.array([[1, 0, -dt * vr[i] * math.sin(th[i])], [0, 1, dt * vr[i] * math.cos(th[i])], [0, 0, 1]])
        B = dt * np.array([[math.cos(th[i]), 0], [math.sin(th[i]), 0], [0, 1]])
        x = A @ x + B @ u[2 * i:2 * i + 2]
        cost += x @ (np.array(q) * x) + u[2 * i:2 * i + 2] @ (np.array(r) * u[2 * i:2 * i + 2])
    # the cost minus its ũ-free part: ½ ũᵀ H ũ + x̃0ᵀ Fᵀ ũ
    cost0 = 0.0
    x = x0.copy()
    for i in range(N):
        A = np.array([[1, 0, -dt * vr[i] * math.sin(th[i])], [0, 1, dt * vr[i] * math.cos(th[i])], [0, 0, 1]])
        x = A @ x
        cost0 += x @ (np.array(q) * x)
    assert math.isclose(cost - cost0, 0.5 * u @ H @ u + (F @ x0) @ u, rel_tol=1e-10, abs_tol=1e-12)


def test_box_qp_by_osqp_matches_a_projected_gradient():
    pytest.importorskip("osqp")
    rng = np.random.default_rng(1)
    M = rng.normal(size=(4, 4))
    H = M @ M.T + 0.5 * np.eye(4)
    f = rng.normal(size=(3, 4)) * 3
    lo, hi = -np.ones(4) * 0.3, np.ones(4) * 0.2
    got = mpc.solve_box_qp(H, f, lo, hi)
    step = 1.0 / np.linalg.eigvalsh(H).max()
    for i in range(3):
        u = np.zeros(4)
        for _ in range(20000):
            u = np.clip(u - step * (H @ u + f[i]), lo, hi)
        assert np.abs(got[i] - u).max() < 1e-5


def test_pose_drops_leave_the_noise_unchanged(circle_tb3):
    a = simulate(circle_tb3, "robust", l=BURGER.l, trials=2, seed=4, noise=NoiseModel(a=0.01, b=0.1))
    b = simulate(circle_tb3, "robust", l=BURGER.l, trials=2, seed=4, noise=NoiseModel(a=0.01, b=0.1),
                 pose_drop=0.3)
    assert np.array_equal(a.n_v, b.n_v) and np.array_equal(a.n_w, b.n_w)
    got = b.extra["poses_received"] / b.steps
    assert np.all(np.abs(got - 0.7) < 0.05)
    assert not np.array_equal(a.v, b.v)
    assert b.e_norm.max() < 0.01  # held poses still track


# --- the refactor: the thesis' controllers give the numbers they gave before -----------------
def test_simulate_reproduces_the_numbers_recorded_before_the_registry():
    """Recorded by ``simulate`` before the controller interface (the 4-branch loop)."""
    g = json.loads(GOLDEN.read_text())
    traj = trajmod.load(g["trajectory"])
    for c in g["cases"]:
        kw = {k: v for k, v in c.items()
              if k in ("seed", "integrator", "clamp", "delay_steps", "heading_source", "epsilon", "p")}
        r = simulate(traj, c["controller"], l=g["l"], k=g["k"], m=g["m"], trials=g["trials"],
                     start=g["start"], limits=tuple(g["limits"]), noise=NoiseModel(**c["noise"]), **kw)
        sl = slice(None, None, g["every"])
        for key in ("e_norm", "v", "w"):
            dev = np.abs(getattr(r, key)[:, sl] - np.array(c[key])).max()
            assert dev <= EQUIV_TOL, (c["controller"], key, dev)
        assert int(r.trigger.sum()) == c["triggers"] and r.bound_kind == c["bound_kind"]
        assert r.bound_violations() == c["bound_violations"]
        if c["bound"] is None:
            assert r.bound is None
        else:
            assert np.abs(r.bound[:, sl] - np.array(c["bound"])).max() <= EQUIV_TOL
