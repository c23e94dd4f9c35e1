"""The simulator and the executor run the same controller step: the same commands fed the same poses.

``simulate`` (one trial, no noise) integrates the robot; the executor core is then fed that
robot's poses (zero age, the true heading) at the simulator's step times, and must command what
the simulator commanded, step by step, for the thesis' controllers and the baselines. The
intermittent controller is not in the list: its triggers are grid steps in the simulator and
requested measurements in continuous time in the executor (the same (4.6) in between,
``Controller.triggered_command``).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from trajectory_tracking import model
from trajectory_tracking.controllers import registry
from trajectory_tracking.executor import Executor, ExecutorParams
from trajectory_tracking.sim_reference import make_reference
from trajectory_tracking.simulation import simulate
from trajectory_tracking.trajectory import Trajectory

#: the commands of the two engines agree to this [m/s, rad/s]
SAME_TOL = 1e-12
#: step [s], a power of two: the executor's trajectory time sums the steps exactly
H = 1.0 / 128.0
#: the executor's clock at the first step [s] (exactly representable sums with H)
T0 = 1000.0
DURATION_S = 12.0
#: the robot starts this far from the reference [m] (the feedback acts)
OFFSET_M = 0.04
#: the commands must not be trivial: the largest |w| over the run at least this [rad/s]
MIN_W = 0.1
BURGER = model.BURGER
CASES = ["robust", "continuous", "kanayama", "pure_pursuit", "mpc", "open_loop"]  # the executor's controller


@pytest.fixture(scope="module")
def circle() -> Trajectory:
    """A circle of 0.4 m at 0.1 m/s sampled at H (exact sample times)."""
    t = np.arange(int(DURATION_S / H) + 1) * H
    r, v = 0.4, 0.1
    a = v / r * t
    return Trajectory(t=t, xy=np.stack((r * np.sin(a), r * (1.0 - np.cos(a))), axis=1), source="circle_h")


def _sim_and_executor(traj: Trajectory, name: str):
    ctl = registry.get(name)
    lim = BURGER
    ref = make_reference(traj)
    v_r_max, v_r_mean = float(ref.v_r.max()), float(ref.v_r.mean())
    k, m = 0.8, 0.08
    own = {q.name for q in ctl.parameters if q.own_arg}
    tuned = {n: v for n, v in ctl.tune(lim, v_r_max, v_r_mean).items() if n not in own}
    th0 = 0.3
    start_base = (OFFSET_M, -OFFSET_M, th0)
    res = simulate(traj, name, l=lim.l, k=k, m=m, trials=1, integrator="rk4", limits=(lim.v_max, lim.w_max),
                   clamp=True, start_base=start_base, controller_params=tuned)
    params = ExecutorParams(controller=name, heading_source="orientation", k=k, m=m,
                            l_m=lim.l, v_max_mps=lim.v_max, w_max_radps=lim.w_max, rate_hz=1.0 / H,
                            zc_pair_wait_s=0.0)
    ex = Executor(params, traj)
    S = len(ref.t)
    v_ex, w_ex = np.full(S - 1, np.nan), np.full(S - 1, np.nan)
    for s in range(S - 1):  # the last sample ends the trajectory (zero velocity in both)
        now = T0 + s * H
        zb = res.zb[0, s]
        assert ex.on_pose(now, now, (float(zb[0]), float(zb[1])), float(res.theta[0, s]))
        cmd = ex.command(now)
        assert cmd.reason == "tracking", (s, cmd.reason)
        v_ex[s], w_ex[s] = cmd.v, cmd.w
    return res.v[0, : S - 1], res.w[0, : S - 1], v_ex, w_ex


@pytest.mark.parametrize("name", CASES)
def test_simulate_and_executor_same_commands(circle: Trajectory, name: str) -> None:
    v_sim, w_sim, v_ex, w_ex = _sim_and_executor(circle, name)
    assert float(np.max(np.abs(w_sim))) >= MIN_W  # a real run, not zeros on both sides
    dv = float(np.max(np.abs(v_ex - v_sim)))
    dw = float(np.max(np.abs(w_ex - w_sim)))
    print(f"{name}: max |dv| = {dv:.3g} m/s, max |dw| = {dw:.3g} rad/s over {len(v_sim)} steps")
    assert dv <= SAME_TOL and dw <= SAME_TOL, (dv, dw)


def test_equivalence_fails_for_another_controller(circle: Trajectory) -> None:
    """The check has teeth: the executor running another law does not match the simulator's."""
    v_sim, w_sim, _, _ = _sim_and_executor(circle, "robust")
    _, _, v_ex, w_ex = _sim_and_executor(circle, "kanayama")
    assert max(float(np.max(np.abs(v_ex - v_sim))), float(np.max(np.abs(w_ex - w_sim)))) > 1e-4


def test_controller_parameter_checked() -> None:
    """``controller``: a registry name (default robust, (3.2)); the former ``mode`` is refused."""
    from trajectory_tracking.errors import ParameterError
    from trajectory_tracking.executor_params import refuse_old_mode

    for name in registry.NAMES:
        assert ExecutorParams(controller=name).controller_name == name
    assert ExecutorParams().controller_name == "robust"
    with pytest.raises(ParameterError, match=r"^controller: must be one of open_loop, "):
        ExecutorParams(controller="nope").validate()
    with pytest.raises(ParameterError, match=r"^controller"):
        ExecutorParams(controller="").validate()
    for old, new in (("closed_loop", "robust"), ("intermittent", "intermittent"), ("open_loop", "open_loop")):
        want = r"^~mode was renamed to ~controller \(closed_loop -> robust, " rf".*set controller: {new}$"
        with pytest.raises(ParameterError, match=want):
            refuse_old_mode({"mode": old, "k": 1.0})
    refuse_old_mode({"controller": "robust"})  # no mode: nothing to say
    assert math.isfinite(H)


def test_no_branch_on_a_controller_name() -> None:
    """Outside the registry nothing branches on a controller's name (or a former mode's): the
    executor, the nodes, the report, the planner, the replay ask the controller's Measures.

    Caught: ``mode ==``/``!=``, ``controller ==``/``!=``, ``mode in (...)``, and any comparison
    with, or ``in (...)`` of, a registered name or a former mode. The link's own mode (``stream``,
    ``on_request``, ``auto``: another concept) may be compared.
    """
    from trajectory_tracking.link_core import MODE_CHOICES

    src = Path(__file__).resolve().parents[2] / "src" / "trajectory_tracking"
    files = [f for f in sorted(src.rglob("*.py")) if f.name != "registry.py"]
    names = "|".join(sorted(set(registry.NAMES) | set(registry.OLD_MODES)))
    pats = [re.compile(r"\b(mode|controller)\s*(==|!=)"),
            re.compile(r"\b(mode|controller)\s+(not\s+)?in\s*[(\[{]"),
            re.compile(rf"(==|!=)\s*['\"]({names})['\"]"), re.compile(rf"['\"]({names})['\"]\s*(==|!=)"),
            re.compile(rf"\bin\s*[(\[{{]\s*['\"]({names})['\"]")]
    link = re.compile(rf"(==|!=)\s*['\"]({'|'.join(MODE_CHOICES)})['\"]")
    hits = [f"{f.relative_to(src)}:{i}: {line.strip()}" for f in files
            for i, line in enumerate(f.read_text(encoding="utf-8").splitlines(), 1)
            if any(p.search(line) for p in pats) and not link.search(line)]
    assert len(files) > 60 and not hits, hits
