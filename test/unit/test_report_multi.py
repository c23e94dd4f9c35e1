"""report of a several-robot bag (multi.launch record:=true): one report per robot namespace."""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Dict

import numpy as np
import pytest

from trajectory_tracking import bagio, report
from trajectory_tracking.bagio import BagWriter
from trajectory_tracking.cli import report as report_cli
from trajectory_tracking.multi_robot import bag_robots, robot_topic, robot_view

T0 = 1000.0
RATE = 120.0
RUN_S = 6.0
OFFSETS: Dict[str, float] = {"tb3_0": 0.01, "tb3_1": 0.03}  # each robot's constant error [m]


def _circle(t: float, phase: float):
    s = 0.1 * (t - T0) + phase
    return 0.5 * math.cos(s), 0.5 * math.sin(s)


def multi_bag(path: Path, over_limit_ns: str = "") -> Path:
    """Two robots 1 cm and 3 cm off their references, each on its own topics, one bag."""
    with BagWriter(path, overwrite=True) as w:
        for k, (ns, off) in enumerate(OFFSETS.items()):
            def topic(name: str, ns: str = ns) -> str:
                return robot_topic(ns, name)

            for i in range(int(RUN_S * RATE)):
                t = T0 + i / RATE
                x, y = _circle(t, k)
                w.write_point(topic(bagio.REFERENCE), t, x, y, stamp=t)
                w.write_twist(topic(bagio.CMD_VEL), t, 0.3 if ns == over_limit_ns and i < 3 else 0.05, 0.1)
            for j in range(int(RUN_S * 10)):
                t = T0 + j / 10.0
                x, y = _circle(t, k)
                w.write_pose(topic(bagio.RAW_ZB), t + 0.002, x + off, y, 0.0, stamp=t)
                w.write_uint32(topic(bagio.TRANSMISSIONS), t + 0.05, j + 1)
                st = {"state": "running", "controller": "robust", "e_norm": off, "bound": 0.05, "k": 1.0,
                      "m": 0.1, "rate_hz": RATE, "transmissions_used": j + 1}
                w.write_string(topic(bagio.STATUS), t + 0.001, json.dumps(st))
    return path


def test_robot_topics_of_one_and_several_robots():
    assert robot_topic("", bagio.CMD_VEL) == bagio.CMD_VEL
    assert robot_topic("tb3_1", bagio.CMD_VEL) == "/tb3_1/cmd_vel"
    assert robot_topic("tb3_1", bagio.RAW_ZB) == "/vrpn_client_node/tb3_1/zb/pose"
    assert bag_robots(["/tb3_1/executor/reference", "/tb3_0/executor/reference", "/tf"]) == ("tb3_0", "tb3_1")
    assert bag_robots([bagio.REFERENCE, bagio.CMD_VEL]) == ()


def test_robot_view_has_one_robots_topics_under_single_robot_names(tmp_path: Path):
    bag = bagio.read_bag(multi_bag(tmp_path / "multi.bag"))
    view = robot_view(bag, "tb3_1")
    assert view.has(bagio.REFERENCE) and view.has(bagio.RAW_ZB) and view.has(bagio.CMD_VEL)
    assert not any("tb3_0" in t for t in view.data) and not any("tb3_0" in t for t in view.counts)
    assert (view.start, view.end) == (bag.start, bag.end)
    np.testing.assert_array_equal(view[bagio.RAW_ZB]["x"], bag["/vrpn_client_node/tb3_1/zb/pose"]["x"])
    assert view[bagio.RAW_ZB].topic == bagio.RAW_ZB


def test_each_robot_is_analysed_alone(tmp_path: Path):
    path = multi_bag(tmp_path / "multi.bag")
    for ns, off in OFFSETS.items():
        m = report.analyse(report.load_bag(path, ns=ns)).metrics
        assert m["rms_error_m"] == pytest.approx(off, abs=1e-6), ns
        assert m["samples"] == int(RUN_S * 10)


def test_cli_one_section_and_metrics_per_robot(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    good = multi_bag(tmp_path / "good.bag")
    assert report_cli.main([str(good), "--out", str(tmp_path / "g"), "--no-figures"]) == 0
    out = capsys.readouterr().out
    for ns, off in OFFSETS.items():
        metrics = json.loads((tmp_path / "g" / ns / "metrics.json").read_text())
        assert metrics["rms_error_m"] == pytest.approx(off, abs=1e-6)
        assert f"[{ns}]" in out
    assert not (tmp_path / "g" / "metrics.json").exists()
    bad = multi_bag(tmp_path / "bad.bag", over_limit_ns="tb3_1")
    args = [str(bad), "--out", str(tmp_path / "b"), "--no-figures", "--fail-on-violation"]
    assert report_cli.main(args) == 1
    for ns, want in (("tb3_0", 0), ("tb3_1", 3)):
        got = json.loads((tmp_path / "b" / ns / "metrics.json").read_text())
        assert got["limit_violations"]["total"] == want, ns
