"""The sweep's tube of the running conditions in the executor's status (tube_table)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Dict

import pytest
from test_executor import Sim, circle, start_pose

from trajectory_tracking import status_fields, tube_status
from trajectory_tracking.executor import Executor, ExecutorParams
from trajectory_tracking.sweep import point_key

RUNNING = {"controller": "robust", "l": 0.0476, "k": 1.0, "m": 0.05, "noise_v": 0.01, "noise_w": 0.1,
           "delay_s": 0.12, "epsilon": 0.05, "p": 0.25}
T_S = [0.0, 1.0, 2.0, 3.0]


def _point(**kw: Any) -> Dict[str, Any]:
    p = {"controller": "robust", "l": 0.0476, "k": 1.0, "m": 0.05, "noise_v": 0.01, "noise_w": 0.1,
         "delay": 12, "dt": 0.01}
    p.update(kw)
    return p


def _table(*entries: Any) -> Dict[str, Any]:
    return {point_key(pt): {"t_s": T_S, "0.99": u, "0.999": [2 * x for x in u]} for pt, u in entries}


def test_exact_match_value_interpolated_and_held_beyond_the_ends() -> None:
    tube, msg = tube_status.select(_table((_point(), [0.1, 0.2, 0.4, 0.3])), RUNNING, 0.99)
    assert tube is not None and "1 matching point" in msg
    assert tube.at(1.5) == pytest.approx(0.3)
    assert tube.at(-1.0) == pytest.approx(0.1) and tube.at(99.0) == pytest.approx(0.3)
    assert tube.at(None) is None
    t999, _ = tube_status.select(_table((_point(), [0.1, 0.2, 0.4, 0.3])), RUNNING, 0.999)
    assert t999 is not None and t999.at(2.0) == pytest.approx(0.8)


@pytest.mark.parametrize("change, word", [
    ({"k": 2.0}, "k"), ({"controller": "intermittent"}, "controller"), ({"delay": 6}, "delay"),
    ({"noise_w": 0.2}, "noise_w"), ({"l": 2.0}, "l"), ({"epsilon": 0.1}, "epsilon"),
])
def test_any_compared_condition_differing_is_no_match_with_the_reason(change: Dict[str, Any],
                                                                      word: str) -> None:
    tube, msg = tube_status.select(_table((_point(**change), [0.1] * 4)), RUNNING, 0.99)
    assert tube is None and word in msg and "no tube" in msg


def test_relative_noise_never_matches_and_unset_keys_come_from_the_base() -> None:
    pt = {k: v for k, v in _point().items() if k not in ("noise_v", "noise_w")}
    tube, msg = tube_status.select(_table((pt, [0.1] * 4)), RUNNING, 0.99)
    assert tube is None and "relative" in msg
    tube, msg = tube_status.select(_table(({"noise_v": 0.01, "noise_w": 0.1}, [0.1] * 4)), RUNNING, 0.99)
    assert tube is None and "l 2 != 0.0476" in msg  # the base's l (the thesis' lane change)


def test_several_matches_give_the_pointwise_largest_tube() -> None:
    table = _table((_point(drop=0.0), [0.1, 0.5, 0.1, 0.1]), (_point(drop=0.3), [0.2, 0.2, 0.2, 0.2]))
    tube, msg = tube_status.select(table, RUNNING, 0.99)
    assert tube is not None and "2 matching" in msg
    assert [tube.at(t) for t in T_S] == pytest.approx([0.2, 0.5, 0.2, 0.2])


def test_an_infinite_tube_is_no_value_never_inf() -> None:
    tube, _ = tube_status.select(_table((_point(), [math.inf, 0.2, 0.2, 0.2])), RUNNING, 0.99)
    assert tube is not None and tube.at(0.0) is None and tube.at(0.5) is None and tube.at(1.0) == 0.2
    st = tube_status.status(tube, 0.0, True)
    assert st["tube_m"] is None and st["has_tube"] is False and st["tube_probability"] is None
    vals = status_fields.message_values({"controller": "robust", **st})
    assert vals["has_tube"] is False and vals["tube_m"] == 0.0  # never NaN on the wire


def test_a_missing_or_bad_file_is_one_reason(tmp_path: Path) -> None:
    tube, msg = tube_status.for_run(str(tmp_path / "none.json"), 0.99, RUNNING)
    assert tube is None and "no such file" in msg
    bad = tmp_path / "bad.json"
    bad.write_text("[1, 2]")
    tube, msg = tube_status.for_run(str(bad), 0.99, RUNNING)
    assert tube is None and "not a sweep's tube table" in msg


def _run(tmp_path: Path, **point: Any) -> Executor:
    path = tmp_path / "sweep_tubes.json"
    path.write_text(json.dumps(_table((_point(**point), [0.01, 0.02, 0.04, 0.03]))))
    params = ExecutorParams.from_mapping({"controller": "robust", "k": 1.0, "m": 0.05, "delay_s": 0.12,
                                          "tube_table": str(path)})
    traj = circle(duration=6.0)
    ex = Executor(params, traj)
    Sim(ex, start_pose(traj)).run(2.5)
    return ex


def test_the_running_executor_status_carries_the_tube_at_the_reference_time(tmp_path: Path) -> None:
    ex = _run(tmp_path)
    assert any("1 matching point" in line for line in ex.log)
    st = ex.status(0.0)
    assert st["state"] == "running" and st["has_tube"] is True and st["tube_probability"] == 0.99
    t_ref = st["t"] - ex.trajectory.t_start
    assert 1.0 < t_ref < 3.0
    want = 0.02 + (t_ref - 1.0) * 0.02 if t_ref < 2 else 0.04 - (t_ref - 2) * 0.01
    assert st["tube_m"] == pytest.approx(want)
    msg = status_fields.message_values(st)
    assert msg["has_tube"] and msg["tube_m"] == pytest.approx(st["tube_m"])


def test_no_matching_point_is_one_warning_and_no_tube(tmp_path: Path) -> None:
    ex = _run(tmp_path, k=3.0)
    warnings = [line for line in ex.log if "tube_table" in line]
    assert len(warnings) == 1 and warnings[0].startswith("WARNING") and "k 3 != 1" in warnings[0]
    st = ex.status(0.0)
    assert st["has_tube"] is False and st["tube_m"] is None


def test_without_a_table_the_status_has_no_tube() -> None:
    params = ExecutorParams.from_mapping({"controller": "robust"})
    traj = circle(duration=3.0)
    ex = Executor(params, traj)
    Sim(ex, start_pose(traj)).run(1.0)
    st = ex.status(0.0)
    assert st["has_tube"] is False and st["tube_m"] is None and st["tube_probability"] is None


def test_tube_probability_out_of_range_is_refused() -> None:
    with pytest.raises(ValueError, match="tube_probability"):
        ExecutorParams.from_mapping({"tube_probability": 1.0})


def test_the_shipped_burger_table_matches_the_default_simulated_run() -> None:
    """config/tubes_burger.json is for sim.launch's default executor on circle_tb3 (tuned gains)."""
    from trajectory_tracking import trajectory

    path = Path(__file__).resolve().parents[2] / "config" / "tubes_burger.json"
    params = ExecutorParams(tube_table=str(path))
    ex = Executor(params, trajectory.load("circle_tb3"))
    tube, msg = tube_status.for_run(str(path), 0.99, tube_status.running_conditions(params, ex.k, ex.m))
    assert tube is not None, msg
    assert tube.at(0.0) is not None and tube.at(20.0) is not None and tube.at(20.0) < tube.at(0.0)
