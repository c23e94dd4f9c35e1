"""Unit tests of ``compare`` (trajectory_tracking.compare, trajectory_tracking.cli.compare)."""

from __future__ import annotations

import json

import numpy as np

from trajectory_tracking import model
from trajectory_tracking.cli import compare as cli
from trajectory_tracking.compare import CONDITIONS, CompareConfig, run_controller
from trajectory_tracking.controllers import registry

DT_S = 0.1  # a coarse step keeps the test short
#: on lane_change_tb3 without noise every closed-loop controller ends within this [m]
FINAL_M = 0.03


def test_compare_writes_every_controller_and_condition(tmp_path, capsys):
    rc = cli.main(["--trials", "2", "--trajectories", "lane_change_tb3", "--dt", str(DT_S), "--jobs", "1",
                   "--out-dir", str(tmp_path)])
    assert rc == 0
    out = capsys.readouterr().out
    assert "wall time" in out and "intermittent n/a (no noise)" in out
    d = json.loads((tmp_path / "compare.json").read_text())
    assert (tmp_path / "compare.png").stat().st_size > 0
    assert [r["controller"] for r in d["results"]] == list(registry.NAMES)
    for r in d["results"]:
        assert [row["condition"] for row in r["rows"]] == [c.label for c in CONDITIONS]
        for row in r["rows"]:
            if "na" in row:
                assert r["controller"] == "intermittent" and row["noise_n"] == 0.0
                continue
            assert row["over_limits_after_clamp"] == 0  # the robot's limits hold for everyone
            assert np.isfinite(row["rms"]) and row["max"] >= row["rms"] >= 0.0
            if registry.get(r["controller"]).baseline:
                assert row["violations"] == 0  # the baselines clamp themselves
            if registry.get(r["controller"]).measures.position and row["condition"] == "no noise":
                assert row["final"] < FINAL_M


def test_same_conditions_for_every_controller():
    cfg = CompareConfig(limits=model.BURGER, trials=2, dt=DT_S, conditions=CONDITIONS[:2])
    a = run_controller("continuous", "circle_tb3", cfg)
    b = run_controller("kanayama", "circle_tb3", cfg)
    assert a["steps"] == b["steps"]
    assert [r["condition"] for r in a["rows"]] == [r["condition"] for r in b["rows"]]
    assert a["params"]["m"] > 0 and "k_y" in b["params"] and "m" not in b["params"]


def test_bad_input_is_one_line(capsys):
    assert cli.main(["--controllers", "pid"]) == 2
    assert "--controller" in capsys.readouterr().err


def test_model_burger_runs_the_burger_and_claims_no_bound(tmp_path, capsys):
    cfg = CompareConfig(limits=model.BURGER, trials=2, dt=DT_S, conditions=CONDITIONS[:1])
    kin = run_controller("robust", "circle_tb3", cfg)["rows"][0]
    bur = run_controller("robust", "circle_tb3", CompareConfig(
        limits=model.BURGER, trials=2, dt=DT_S, conditions=CONDITIONS[:1], robot_model="burger"))["rows"][0]
    assert kin["inside"] is not None and bur["inside"] is None and bur["bound_trials"] == 0.0
    assert "burger" in bur["bound_note"] and np.isfinite(bur["rms"]) and bur["rms"] != kin["rms"]
    rc = cli.main(["--trials", "2", "--trajectories", "circle_tb3", "--controllers", "robust",
                   "--dt", str(DT_S), "--jobs", "1", "--model", "burger", "--no-plot",
                   "--out-dir", str(tmp_path)])
    assert rc == 0
    assert "robot model burger: no error bound" in capsys.readouterr().out
    d = json.loads((tmp_path / "compare.json").read_text())
    assert d["robot_model"] == "burger" and d["results"][0]["robot_model"] == "burger"
    assert cli.main(["--estimators", "--model", "burger"]) == 2
    assert "--model" in capsys.readouterr().err
