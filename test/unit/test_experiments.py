"""The thesis' experiments: figures + JSON are produced headless, and their metrics make sense."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from trajectory_tracking import experiments as ex
from trajectory_tracking.cli import experiments as cli

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

THESIS_DATA_ENV = "TT_THESIS_DATA"
"""Environment variable naming the folder of the thesis' data (not shipped with the repository)."""


def thesis_file(name: str) -> Path:
    """A file of the thesis' data, or skip the test (with why) when it is not available."""
    folder = os.environ.get(THESIS_DATA_ENV)
    if not folder:
        pytest.skip(f"thesis data not configured: set {THESIS_DATA_ENV} to the folder of the thesis' data")
    path = Path(folder) / name
    if not path.is_file():
        pytest.skip(f"thesis data not available: {path} ({THESIS_DATA_ENV} = {folder})")
    return path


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
    assert s["final_max"] <= ex.EXP6_EPSILON_M
    assert data["case1_triggers"] > 0 and data["case2_triggers"] > 0
    assert data["min_margin_4_19"] >= 0.0


def test_experiment_2_skipped_without_files(tmp_path, capsys):
    assert cli.main(["2", "--out", str(tmp_path)]) == 0
    assert "skipped" in capsys.readouterr().out
    data = json.loads((tmp_path / "exp2.json").read_text(encoding="utf-8"))
    assert "skipped" in data and data["figures"] == []


@pytest.mark.thesis_data
def test_experiment_2_with_thesis_data(tmp_path):
    logo, hw = thesis_file("logo.csv"), thesis_file("hardware_results.csv")
    assert cli.main(["2", "--out", str(tmp_path), "--logo", str(logo), "--hardware", str(hw), "--quiet"]) == 0
    data = _check_outputs(tmp_path, 2)
    dev = data["path_deviation"]
    assert dev["hardware"]["mean"] < 0.01 and dev["simulation"]["mean"] < 0.05
    assert dev["simulation_clipped"]["mean"] > dev["simulation"]["mean"]  # too fast for the Burger
    assert data["summary_clipped"][0]["max_v"] <= 0.22 + 1e-12  # clipped to the Burger's limits
    assert data["summary"][0]["bound"] == "(2.10)" and data["summary_clipped"][0]["bound"] is None
    assert "too fast" in data["check_2_18"]


def test_experiment_4_levels(tmp_path):
    data = ex.experiment_4(tmp_path, trials=20)
    levels = data["levels"]
    assert len(levels) == 4
    assert [lv["delay_steps"] for lv in levels] == [0, 4, 8, 12]
    assert [lv["n"] for lv in levels] == [0.0, 0.5, 1.0, 1.5]
    rms = [lv["rms"] for lv in levels]
    assert rms == sorted(rms)  # more noise and delay, more error
    assert levels[0]["bound_a_priori"] == "(3.8)"
    # level 1: the bound is 0 (e(0) = 0, no noise); Euler's own error crosses it within the allowance
    assert levels[0]["bound_crossings"] > 0 and levels[0]["bound_observed_crossings"] > 0
    assert all(lv["bound_observed_violations"] == 0 for lv in levels)
    assert levels[0]["bound_violations"] == 0 and levels[0]["allowance"] > levels[0]["max"]
    assert all(lv["bound_observed"] == "(3.8)" for lv in levels)
    assert (tmp_path / "exp4_lane_change.png").is_file()


@pytest.mark.slow
def test_experiments_3_and_7(tmp_path):
    assert cli.main(["3", "7", "--out", str(tmp_path), "--quiet"]) == 0
    d3 = _check_outputs(tmp_path, 3)
    assert d3["summary"]["bound"] == "(3.8)" and d3["summary"]["bound_violations"] == 0
    d7 = _check_outputs(tmp_path, 7)
    comm = d7["communications_per_level"]
    assert len(comm) == 4 and comm[0] < comm[-1]  # fewer communications at low noise
