"""The sweep (sweep.py, cli/sweep.py): seeding per point, resuming, and the same numbers on Dask."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from trajectory_tracking import sweep
from trajectory_tracking.cli import sweep as cli_sweep

TRIALS = 60
"""Trials a point in these tests [-]."""

POINTS = sweep.grid({"k": [1.0, 2.0], "noise": [0.5, 1.5]})
"""A 2 x 2 grid over Experiment 4's level-4 condition."""

DASK_WORKERS = 2
"""Workers of the LocalCluster the equivalence test starts."""


def _numbers(rows):
    """The rows keyed by point, without the timing columns (NaN as text, so that it equals itself)."""
    return {r["point"]: {k: ("nan" if v != v else v) for k, v in r.items() if k not in sweep.TIMING_COLUMNS}
            for r in rows}


def test_point_seed_depends_only_on_seed_and_point():
    p = {"k": 2.0, "noise": 0.5}
    assert sweep.point_seed(1, p) == sweep.point_seed(1, {"noise": 0.5, "k": 2.0})
    assert sweep.point_seed(1, p) != sweep.point_seed(2, p)
    assert sweep.point_seed(1, p) != sweep.point_seed(1, {"k": 2.0, "noise": 1.0})


def test_sweep_resumes_without_redoing_finished_points(tmp_path: Path, monkeypatch):
    table = tmp_path / "sweep.csv"
    first = sweep.run_sweep(POINTS[:2], TRIALS, 7, table, say=lambda s: None, progress=False)
    assert len(first) == 2
    ran = []
    real = sweep.run_point
    monkeypatch.setattr(sweep, "run_point", lambda p, *a: ran.append(p) or real(p, *a))
    rows = sweep.run_sweep(POINTS, TRIALS, 7, table, say=lambda s: None, progress=False)
    assert ran == POINTS[2:]
    assert len(rows) == len(POINTS)
    alone = sweep.run_sweep(POINTS[1:2], TRIALS, 7, tmp_path / "alone.csv", say=lambda s: None,
                            progress=False)
    assert _numbers(alone)[alone[0]["point"]] == _numbers(rows)[alone[0]["point"]]  # a point re-run alone


def test_sweep_on_a_local_dask_cluster_gives_the_local_numbers(tmp_path: Path):
    pytest.importorskip("dask.distributed")
    local = sweep.run_sweep(POINTS, TRIALS, 3, tmp_path / "local.csv", say=lambda s: None, progress=False)
    client = sweep.make_client(None, DASK_WORKERS)
    try:
        assert len(client.scheduler_info()["workers"]) == DASK_WORKERS
        dask_rows = sweep.run_sweep(POINTS, TRIALS, 3, tmp_path / "dask.csv", client=client,
                                    say=lambda s: None, progress=False)
    finally:
        cluster = client.cluster
        client.close()
        cluster.close()
    assert _numbers(dask_rows) == _numbers(local)


def test_cli_writes_the_table_and_a_heatmap(tmp_path: Path):
    rc = cli_sweep.main(["--grid", "k=1,2", "--grid", "delay=0,4", "--trials", "30", "--out", str(tmp_path),
                         "--no-dask", "--plot", "max_p99_m", "--quiet"])
    assert rc == 0
    assert len(sweep.read_table(tmp_path / "sweep.csv")) == 4
    assert (tmp_path / "sweep_max_p99_m.png").stat().st_size > 0


def test_cli_bad_grid_is_one_error(tmp_path: Path, capsys):
    assert cli_sweep.main(["--grid", "k", "--out", str(tmp_path), "--no-dask"]) == 2
    assert "--grid" in capsys.readouterr().err


def test_a_point_sets_an_estimator_and_controller_parameters():
    kw = sweep.condition({"estimator": "ekf", "estimator.use_yaw": 1, "k": 1.5, "delay": 4})[3]
    assert kw["pose_estimator"] == "ekf" and kw["pose_estimator_params"] == {"use_yaw": 1.0}
    assert kw["k"] == 1.5 and kw["delay_steps"] == 4 and "controller_params" not in kw
    row = sweep.run_point({"estimator": "orientation", "delay": 4}, 20, 1)
    assert row["trials"] == 20 and row["max_mean_m"] > 0


@pytest.mark.parametrize("number", [4, 7])
def test_cli_experiment_tubes_write_the_figure_and_table(tmp_path: Path, number: int):
    argv = [f"--experiment{number}-tubes", "--trials", "50", "--out", str(tmp_path), "--quiet"]
    assert cli_sweep.main(argv) == 0
    assert (tmp_path / f"exp{number}_tubes.png").stat().st_size > 0
    text = (tmp_path / f"exp{number}_tubes.md").read_text()
    rows = [r for r in text.splitlines() if r.startswith("| level ") and not r.startswith("| level |")]
    assert len(rows) == 8  # 4 levels x 2 probabilities


def test_each_point_tube_is_kept_beside_the_table_for_lookup(tmp_path: Path):
    table = tmp_path / "sweep.csv"
    rows = sweep.run_sweep(POINTS[:2], TRIALS, 5, table, say=lambda s: None, progress=False)
    assert sweep.TUBE_KEY not in rows[0]
    tube = sweep.lookup_tube(sweep.tube_table(table), POINTS[1])
    assert tube is not None and len(tube["t_s"]) == len(tube["0.99"]) == len(tube["0.999"])
    assert max(tube["0.99"]) == rows[1]["tube_0.99_max_m"] or max(tube["0.99"]) == float("inf")
    assert sweep.lookup_tube(sweep.tube_table(table), {"k": 99.0}) is None


BURGER_POINT = {"trajectory": "circle_tb3", "l": 0.0476, "k": 1.0, "m": 0.06, "noise_v": 0.005,
                "noise_w": 0.05, "delay": 2, "e0": 0.0}
"""A TurtleBot3-scale condition (the Burger's offset ℓ [m], absolute noise)."""


def test_a_point_runs_the_burger_with_no_bound_and_says_why(tmp_path: Path):
    kin = sweep.run_point(BURGER_POINT, 10, 1)
    bur = sweep.run_point({**BURGER_POINT, "model": "burger"}, 10, 1)
    assert kin["bound_max_m"] > 0 and kin["bound_note"] == ""
    assert math.isnan(bur["bound_max_m"]) and "burger" in bur["bound_note"] and bur["violations"] == 0
    assert bur["max_mean_m"] != kin["max_mean_m"]
    pts = tmp_path / "points.json"
    pts.write_text(json.dumps([BURGER_POINT, {**BURGER_POINT, "delay": 4}]))
    rc = cli_sweep.main(["--points", str(pts), "--model", "burger", "--trials", "10", "--out", str(tmp_path),
                         "--no-dask", "--quiet", "--plot", "bound_max_m"])
    assert rc == 0
    rows = sweep.read_table(tmp_path / "sweep.csv")
    assert [r["model"] for r in rows] == ["burger", "burger"]
    assert all(math.isnan(r["bound_max_m"]) and "burger" in r["bound_note"] for r in rows)
    assert (tmp_path / "sweep_bound_max_m.png").stat().st_size > 0
