"""Live tuning (dynamic_reconfigure): the generated ExecutorConfig is params.py's, bad changes are refused.

The generator test runs ``cfg/Executor.cfg`` (dynamic_reconfigure's generator) into a temporary
folder and compares the ExecutorConfig it writes with the declarations of
``trajectory_tracking.params`` and the meanings of ``config/executor.yaml``; when the workspace
is built (``./rosenv``), the devel space's ExecutorConfig too. The rest is pure: the decision of
:func:`trajectory_tracking.reconfigure.check_tuning` and :meth:`Executor.apply_tuning` on a
simulated closed-loop run (the bound in force after a change of ``k``).
"""

from __future__ import annotations

import importlib.util
import math
import subprocess
import sys
from dataclasses import replace
from pathlib import Path
from types import ModuleType
from typing import Any, List, Optional

import pytest
from test_executor import Sim, circle, make, start_pose

from trajectory_tracking import params as P
from trajectory_tracking.control import admissible_km
from trajectory_tracking.executor import ExecutorParams
from trajectory_tracking.reconfigure import (
    TUNABLE,
    UNSET_DEFAULTS,
    TuningContext,
    check_tuning,
    reference_meanings,
)

ROOT = Path(__file__).resolve().parents[2]
CFG = ROOT / "cfg" / "Executor.cfg"
V_R = 0.07  # the test circle's speed [m/s]
DR_SHARE = ("/usr/share/dynamic_reconfigure", "/opt/ros/noetic/share/dynamic_reconfigure")
"""Where dynamic_reconfigure's share folder (the generator's templates) is: Debian, Noetic."""


def _load(path: Path) -> ModuleType:
    spec = importlib.util.spec_from_file_location("ExecutorConfig_under_test", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _configs(tmp_path: Path) -> List[ModuleType]:
    if importlib.util.find_spec("dynamic_reconfigure") is None:
        pytest.skip("dynamic_reconfigure is not importable (python3-dynamic-reconfigure): no generator")
    base = next((d for d in DR_SHARE if (Path(d) / "templates" / "ConfigType.py.template").is_file()), None)
    if base is None:
        pytest.skip(f"dynamic_reconfigure's templates are in none of {DR_SHARE}")
    share, inc, py = tmp_path / "share", tmp_path / "include", tmp_path / "py"
    subprocess.run([sys.executable, str(CFG), base, str(share), str(inc), str(py)],
                   check=True, capture_output=True, timeout=120)
    mods = [_load(py / "cfg" / "ExecutorConfig.py")]
    try:  # the one the workspace built (devel space), when run under ./rosenv
        from trajectory_tracking.cfg import ExecutorConfig  # type: ignore[import-not-found]
        mods.append(ExecutorConfig)
    except ImportError:
        pass
    return mods


def test_generated_config_is_the_declarations(tmp_path: Path) -> None:
    decls = P.declared("executor")
    lines = (ROOT / "config" / "executor.yaml").read_text(encoding="utf-8").splitlines()
    yaml_comment = {n: next(raw.split("  # ", 1)[1].strip() for raw in lines
                            if raw.lstrip("# ").startswith(n + ":")) for n in TUNABLE}
    assert reference_meanings()["k"] == yaml_comment["k"].replace('""', "empty")
    for cfg in _configs(tmp_path):
        assert set(cfg.defaults) == set(TUNABLE)
        params = {p["name"]: p for p in cfg.extract_params(cfg.config_description)}
        for name in TUNABLE:
            d = decls[name]
            assert params[name]["description"] == yaml_comment[name].replace('""', "empty")
            if d.kind is str:
                assert cfg.type[name] == "str" and cfg.defaults[name] == d.default
                enum = eval(params[name]["edit_method"])["enum"]  # the generator writes a repr
                assert tuple(c["value"] for c in enum) == d.choices
                continue
            assert cfg.type[name] == "double"
            assert cfg.defaults[name] == (d.default if d.default is not None else UNSET_DEFAULTS[name])
            assert cfg.min[name] == (d.minimum if d.minimum is not None else -math.inf)
            assert cfg.max[name] == (d.maximum if d.maximum is not None else math.inf)
    assert decls["p"].maximum == 1.0 and decls["k"].default is None  # what the readings are about


def _ctx(k: float = 1.0, m: float = 0.05, v_r: Optional[float] = V_R,
         zc_age: Optional[float] = None) -> TuningContext:
    return TuningContext(gains=(k, m), v_r_max=v_r, zc_age_s=zc_age)


def test_a_change_within_2_18_is_accepted_and_fixes_only_that_gain() -> None:
    p = ExecutorParams()
    d = check_tuning(p, {"k": 1.2}, _ctx())  # m k = 0.06 <= 0.135 - 0.07
    assert d.accepted and d.gains == (1.2, 0.05) and d.params is not None
    assert d.params.k == 1.2 and d.params.m is None  # m stays tuned per trajectory
    assert p.k is None  # the parameters in force are not touched


@pytest.mark.parametrize("k_factor", [1.0001, 1.5, 100.0])
def test_a_change_breaking_2_18_is_refused_with_the_numbers(k_factor: float) -> None:
    p = ExecutorParams()
    km = admissible_km(p.v_max_mps, p.w_max_radps, p.l_m, V_R)
    k = k_factor * km / 0.05
    d = check_tuning(p, {"k": k}, _ctx())
    assert not d.accepted and d.params is None and d.gains is None
    assert "(2.18)" in d.reason and f"{km:.4g}" in d.reason
    assert check_tuning(p, {"k": 0.9999 * km / 0.05}, _ctx()).accepted


def test_m_is_checked_with_k_in_force() -> None:
    p = ExecutorParams()
    km = admissible_km(p.v_max_mps, p.w_max_radps, p.l_m, V_R)
    assert not check_tuning(p, {"m": 1.01 * km / 2.0}, _ctx(k=2.0)).accepted
    assert check_tuning(p, {"m": 0.99 * km / 2.0}, _ctx(k=2.0)).accepted


@pytest.mark.parametrize("changes, name", [
    ({"k": 0.0}, "k"), ({"k": -1.0}, "k"), ({"m": -0.1}, "m"), ({"epsilon_m": 0.0}, "epsilon_m"),
    ({"p": 1.0}, "p"), ({"p": -0.1}, "p"), ({"pose_timeout_s": 0.0}, "pose_timeout_s"),
    ({"pose_timeout_s": 0.1}, "pose_timeout_s"),  # <= delay_s = 0.12: clock_coherence's rule
    ({"pose_timeout_s": 2.999}, "history_s"),  # history_s = 3 must exceed it by one period
    ({"heading_source": "compass"}, "heading_source"), ({"k": "2"}, "k"), ({"k": math.nan}, "k"),
    ({"k": math.inf}, "k"), ({"controller": "open_loop"}, "controller"), ({"rate_hz": 50.0}, "rate_hz"),
])
def test_out_of_range_or_incoherent_changes_are_refused(changes: Any, name: str) -> None:
    d = check_tuning(ExecutorParams(), changes, _ctx())
    assert not d.accepted and d.reason.startswith(name), d.reason


def test_a_gain_change_that_loses_the_bound_in_force_is_refused() -> None:
    p = ExecutorParams()
    ctx = TuningContext(gains=(1.0, 0.05), v_r_max=V_R, bound_e0=0.02)
    d = check_tuning(p, {"m": 0.001}, ctx)
    assert not d.accepted and d.reason.startswith("m: the bound (3.8) in force would not exist"), d.reason
    assert check_tuning(p, {"m": 0.03}, ctx).accepted
    assert check_tuning(p, {"m": 0.001}, replace(ctx, bound_e0=None)).accepted  # no bound in force


def test_without_a_trajectory_only_the_ranges_are_checked() -> None:
    d = check_tuning(ExecutorParams(), {"k": 40.0}, TuningContext())
    assert d.accepted and d.gains is None and d.params is not None and d.params.k == 40.0


def test_two_points_needs_fresh_zc_samples() -> None:
    p = ExecutorParams()
    assert "zc" in check_tuning(p, {"heading_source": "two_points"}, _ctx()).reason
    assert not check_tuning(p, {"heading_source": "two_points"}, _ctx(zc_age=0.6)).accepted
    assert check_tuning(p, {"heading_source": "two_points"}, _ctx(zc_age=0.1)).accepted
    assert check_tuning(p, {"heading_source": "estimate"}, _ctx()).accepted
    assert check_tuning(replace(p, heading_source="two_points"), {"pose_timeout_s": 0.4}, _ctx()).accepted


def _bound_holds(ex: Any, since_tau: float, slack_m: float) -> int:
    """Each measured error (the true one: the sim's mocap has no noise) from ``since_tau`` on is
    under the bound in force at its time; returns the number checked."""
    recs = [(r[0], r[11]) for r in ex.records if math.isfinite(r[11])]
    n = 0
    for tau, e in ex._meas_errors:
        if tau <= since_tau:
            continue
        bound = max((b for t, b in recs if abs(t - tau) <= 1.0 / 120.0), default=None)
        if bound is not None:
            assert e <= bound + slack_m, (tau, e, bound)
            n += 1
    return n


def test_k_changed_mid_run_keeps_the_limits_and_the_bound() -> None:
    traj = circle(duration=20.0, speed=V_R)
    ex = make(traj=traj, noise_v_max_mps=0.01, noise_w_max_radps=0.05)
    sim = Sim(ex, start_pose(traj, dx=0.05, dth=0.2), delay=0.05, noise=(0.01, 0.05))
    sim.run(5.0)
    k0, m0 = ex.k, ex.m
    assert k0 is not None and m0 is not None and ex.state == "running"
    km = admissible_km(0.22, 2.84, 0.0476, traj.speed_max)
    ok, why = ex.apply_tuning({"k": 3.0 * km / m0}, sim.t)  # breaks (2.18): refused, old gains kept
    assert not ok and "(2.18)" in why and (ex.k, ex.m) == (k0, m0) and ex.params.k is None
    tau_change = ex._tau
    assert tau_change is not None
    bound_before = ex._robust_bound(sim.t)
    assert bound_before is not None
    ok, why = ex.apply_tuning({"m": 0.001}, sim.t)  # within (2.18), but (3.8) would not exist from ‖e‖ now
    assert not ok and "(3.8)" in why and ex.m == m0 and ex._robust_bound(sim.t) == bound_before
    ok, why = ex.apply_tuning({"k": 0.5 * k0}, sim.t)
    assert ok, why
    assert ex.k == 0.5 * k0 and ex.m == m0 and ex.status(sim.t)["k"] == 0.5 * k0
    # (3.8) restarts at the change, for the new gains, from at least the bound that held up to it
    assert ex._bound_t0 == sim.t and ex._bound_obj is not None and ex._bound_obj.k == 0.5 * k0
    assert ex._bound_e0 >= bound_before and ex._robust_bound(sim.t) == pytest.approx(ex._bound_e0)
    log = ex.pop_log()
    assert any(line.startswith("tuning refused: k: (2.18)") for line in log)
    assert any(line.startswith("tuning applied: k") for line in log)
    sim.run(40.0, until_state="finished")
    assert ex.state == "finished"
    s = ex.summary()
    assert s["velocity_limit_violations"] == 0 and s["max_abs_v_mps"] <= 0.22 and s["max_abs_w_radps"] <= 2.84
    assert _bound_holds(ex, tau_change, slack_m=1e-3) > 100


def test_tuning_applies_epsilon_p_and_pose_timeout() -> None:
    ex = make()
    ok, _ = ex.apply_tuning({"epsilon_m": 0.02, "p": 0.5, "pose_timeout_s": 0.8}, 1000.0)
    assert ok and ex.params.epsilon_m == 0.02 and ex.params.p == 0.5
    assert ex.pose_ages.pose_timeout_s == 0.8 and ex.status(1000.0)["epsilon_m"] == 0.02
    ok, why = ex.apply_tuning({"pose_timeout_s": 0.05}, 1000.0)
    assert not ok and "delay_s" in why and ex.params.pose_timeout_s == 0.8


def test_heading_source_switched_mid_run_keeps_tracking() -> None:
    traj = circle(duration=20.0, speed=V_R)
    ex = make(traj=traj)
    sim = Sim(ex, start_pose(traj, dx=0.02), delay=0.05)
    sim.run(4.0)
    ok, why = ex.apply_tuning({"heading_source": "estimate"}, sim.t)
    assert ok, why
    n0 = len(sim.cmds)
    sim.run(40.0, until_state="finished")
    assert ex.state == "finished" and ex.params.heading_source == "estimate"
    assert all(c.state != "stale_pose" for _, c in sim.cmds[n0:])
    assert ex.summary()["final_error_m"] < 0.01
    ok, why = ex.apply_tuning({"heading_source": "two_points"}, sim.t)  # zc samples arrive: accepted
    assert ok, why


def test_intermittent_epsilon_and_p_rebuild_the_policy_for_the_next_trigger() -> None:
    traj = circle(duration=20.0, speed=V_R)
    ex = make("intermittent", traj=traj, noise_v_max_mps=0.01, noise_w_max_radps=0.05)
    sim = Sim(ex, start_pose(traj, dx=0.05), on_request=True)
    sim.run(4.0)
    plan_before, triggers = ex._plan, ex.counters.triggers
    assert plan_before is not None and ex._policy is not None and ex._policy.epsilon == 0.05
    ok, why = ex.apply_tuning({"epsilon_m": 0.03, "p": 0.4}, sim.t)
    assert ok, why
    assert ex._policy.epsilon == 0.03 and ex._policy.p == 0.4
    assert ex._plan is plan_before  # the plan in force (its e_upper) runs to its next trigger
    sim.run(40.0, until_state="finished")
    assert ex.state == "finished" and ex.counters.triggers > triggers
    assert ex.summary()["velocity_limit_violations"] == 0
