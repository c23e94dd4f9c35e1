"""The thesis' experiments: figures + JSON are produced headless, and their metrics make sense."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from thesis_data import thesis_file  # test/unit/thesis_data.py

from trajectory_tracking.cli import experiments as cli
from trajectory_tracking.experiments import common, exp12, exp34, exp67

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"



def thesis_dir() -> Path:
    """The folder of the thesis' data, or skip (with why)."""
    return thesis_file("lane_change.csv").parent


#: The thesis code's Experiment 4 figures (mean over 20 trials of the per-trial max ‖e‖, levels 2-4) [m]
#: and the tolerance: 3 standard errors of a 20-trial mean (per-trial sd measured 0.08 / 0.16 / 0.28 m),
#: since the thesis' figure is itself a 20-trial mean (ours uses 200 trials).
EXP4_CODE = {False: (0.17, 0.42, 0.69), True: (0.16, 0.39, 0.64)}
EXP4_TOL_M = (0.055, 0.11, 0.19)
EXP4_TRIALS = 200
EXP6_CODE_TRIGGERS = 14


def _check_outputs(out: Path, n: int) -> dict:
    data = json.loads((out / f"exp{n}.json").read_text(encoding="utf-8"))
    assert data["experiment"] == n
    assert data["figures"]
    for f in data["figures"]:
        assert (out / f).read_bytes()[:8] == PNG_MAGIC
    assert "NaN" not in (out / f"exp{n}.json").read_text(encoding="utf-8")
    return data


def test_experiment_1(tmp_path, capsys):
    assert cli.main(["1", "--out", str(tmp_path)]) == 0
    assert "experiment 1" in capsys.readouterr().out
    data = _check_outputs(tmp_path, 1)
    assert {"exp1_paths.png", "exp1_error.png"} <= set(data["figures"])
    c1, c2 = data["cases"]
    # Case 1 (k m = 2) violates (2.18) and exceeds w_max; Case 2 (k m = 0.39) respects both
    assert not c1["satisfies_2_18"] and not c1["within_limits"]
    assert c2["satisfies_2_18"] and c2["within_limits"]
    assert c2["t_star_2_10"] > 1.0  # Case 2 starts saturated: a linear phase
    for c in (c1, c2):
        assert c["max_abs_sim_minus_2_10"] < 0.02  # Euler at h = 0.02 s vs (2.10)
        # (2.10) is exact, not an upper bound: a deviation, no violations
        assert c["bound_exact"] and c["exact_deviation"] == c["max_abs_sim_minus_2_10"]
        assert c["bound_violations"] is None
        assert c["velocity_violations"] == 0


def test_experiment_6(tmp_path):
    assert cli.main(["6", "--out", str(tmp_path), "--trials", "5", "--quiet"]) == 0
    data = _check_outputs(tmp_path, 6)
    assert {"exp6_error.png", "exp6_triggers.png"} <= set(data["figures"])
    s = data["summary"]
    assert s["bound"] == "(4.14)" and s["bound_violations"] == 0 and s["velocity_violations"] == 0
    assert s["final_max"] <= exp67.EXP6_EPSILON_M
    assert data["case1_triggers"] > 0 and data["case2_triggers"] > 0
    assert data["min_margin_4_19"] >= 0.0


def test_experiment_2_skipped_without_files(tmp_path, capsys):
    assert cli.main(["2", "--out", str(tmp_path)]) == 0
    assert "skipped" in capsys.readouterr().out
    data = json.loads((tmp_path / "exp2.json").read_text(encoding="utf-8"))
    assert "skipped" in data and data["figures"] == []


@pytest.mark.thesis_data
def test_experiment_2_with_thesis_data(tmp_path):
    thesis_file("logo.csv"), thesis_file("hardware_results.csv")
    assert cli.main(["2", "--out", str(tmp_path), "--thesis-data", str(thesis_dir()), "--quiet"]) == 0
    data = _check_outputs(tmp_path, 2)
    hw = data["hardware_run"]
    # the real run: one sample per 0.03 s step, 5059 steps at ~0.05 m/s; measured 0.39 / 3.18 / 0.62 cm
    assert hw["samples"] == 5059 and hw["h"] == exp12.EXP2_HW_H_S
    assert hw["speed"] == pytest.approx(exp12.EXP2_HW_SPEED_MPS, rel=0.01)
    assert hw["hardware_error"]["rms"] < 0.006 and hw["hardware_error"]["max"] < 0.04
    assert hw["simulation_error"]["max"] < hw["hardware_error"]["max"]
    dev = data["path_deviation"]
    assert dev["hardware"]["mean"] < 0.01 and dev["simulation"]["mean"] < 0.05
    assert dev["simulation_clipped"]["mean"] > dev["simulation"]["mean"]  # too fast for the Burger
    assert data["summary_clipped"][0]["max_v"] <= 0.22 + 1e-12  # clipped to the Burger's limits
    assert data["summary"][0]["bound"] == "(2.10)" and data["summary_clipped"][0]["bound"] is None
    assert "too fast" in data["check_2_18"]


def test_experiment_4_levels(tmp_path):
    data = exp34.experiment_4(tmp_path, trials=20)
    assert data["params"]["integrator"] == "euler_base"  # the thesis' own update by default
    levels = data["levels"]
    assert len(levels) == 4
    assert [lv["delay_steps"] for lv in levels] == [0, 4, 8, 12]
    assert [lv["n"] for lv in levels] == [0.0, 0.5, 1.0, 1.5]
    rms = [lv["rms"] for lv in levels]
    assert rms == sorted(rms)  # more noise and delay, more error
    assert levels[0]["bound_a_priori"] == "(3.8)"
    # level 1: no noise, no delay (the true heading), e(0) = 0: the thesis' update tracks exactly
    assert levels[0]["max"] < 1e-9 and levels[0]["bound_violations"] == 0
    assert all(lv["bound_observed_violations"] == 0 for lv in levels)
    # the random initial lateral offset 2 U(±n/5): within it, and not all zero
    for lv in levels[1:]:
        assert 0 < lv["e0_max"] <= 2 * lv["n"] / 5
    assert all(lv["bound_observed"] == "(3.8)" for lv in levels)
    assert (tmp_path / "exp4_lane_change.png").is_file()


@pytest.mark.slow
def test_experiment_3(tmp_path):
    assert cli.main(["3", "--out", str(tmp_path), "--quiet"]) == 0
    d3 = _check_outputs(tmp_path, 3)
    assert d3["params"]["k"] == 10 and d3["text"]["params"]["k"] == 1  # the code's and the text's
    for s in (d3["summary"], d3["text"]["summary"]):
        assert s["bound_violations"] in (None, 0)
    assert d3["text"]["summary"]["bound"] == "(3.8)"


@pytest.mark.slow
@pytest.mark.parametrize("source", ["shipped", pytest.param("thesis", marks=pytest.mark.thesis_data)])
def test_experiment_7_levels(tmp_path, source):
    """The thesis code's levels: fewer communications at low noise, ‖e‖ ≤ ε after t_N, (4.14) holds."""
    args = ["7", "--out", str(tmp_path), "--quiet"]
    if source == "thesis":
        args += ["--thesis-data", str(thesis_dir())]
    assert cli.main(args) == 0
    d7 = _check_outputs(tmp_path, 7)
    assert d7["params"]["p"] == 0 and d7["params"]["e0"] == 0.002
    assert [lv[0] for lv in d7["params"]["levels"]] == [0.5, 0.5, 1.5, 1.5]  # ε per level
    levels = d7["levels"]
    comm = d7["communications_per_level"]
    print(f"MEASURED exp7 {source}: communications {comm}, max after t_N "
          f"{[round(lv['max_error_after_t_N'], 3) for lv in levels]}")
    # at equal ε, more noise needs more communications; the quietest level needs the fewest
    assert comm[0] < comm[1] and comm[2] < comm[3] and comm[0] == min(comm)
    assert d7["fewer_at_low_noise"] and d7["fewest_at_lowest_noise"]
    for lv in levels:
        assert lv["bound"] == "(4.14)" and lv["bound_crossings"] == 0 and lv["bound_violations"] == 0
        assert lv["min_margin_4_14"] >= 0.0
        assert lv["trials_reaching_t_N"] == lv["trials"]  # Lemma 9's t_N reached in every trial
        assert lv["max_error_after_t_N"] <= lv["epsilon"] and lv["below_epsilon_after_t_N"]
        assert lv["velocity_violations"] == 0  # (4.25)


@pytest.mark.slow
@pytest.mark.thesis_data
@pytest.mark.parametrize("e0_zero", [False, True])
def test_experiment_4_matches_the_thesis_code(e0_zero):
    """On the thesis' lane change (106 samples), the mean per-trial max ‖e‖ of levels 2-4 is the code's."""
    traj = common.thesis_trajectory("lane_change", thesis_dir())
    assert len(traj.t) == 106
    res = exp34.experiment_4_run(trials=EXP4_TRIALS, traj=traj, e0_zero=e0_zero)
    got = exp34.mean_max_error(res)[1:]
    print(f"MEASURED exp4 e0_zero={e0_zero}: mean max {[round(g, 3) for g in got]} vs {EXP4_CODE[e0_zero]}")
    for g, want, tol in zip(got, EXP4_CODE[e0_zero], EXP4_TOL_M):
        assert abs(g - want) <= tol


@pytest.mark.slow
@pytest.mark.thesis_data
def test_experiment_6_triggers_as_the_thesis_code():
    """On the thesis' circle resampled at h = 0.005 s: 14 communications per lap, as the code."""
    traj = common.thesis_trajectory("circle", thesis_dir())
    res = exp67.experiment_6_run(trials=8, traj=traj)
    per_lap = res.trigger.sum(axis=1)
    print(f"MEASURED exp6 triggers per lap: {per_lap.tolist()}")
    assert all(int(n) == EXP6_CODE_TRIGGERS for n in per_lap)
