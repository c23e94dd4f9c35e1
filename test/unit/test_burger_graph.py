"""The real run's replay in the ROS graph (burger_graph.py): its set-up and its comparison."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from trajectory_tracking import burger_graph as bg
from trajectory_tracking import trajectory
from trajectory_tracking.errors import TrackingError

ROOT = Path(__file__).resolve().parents[2]

STEP_M = 0.0015
"""Reference step of the synthetic run: 0.05 m/s at h = 0.03 s [m]."""


def _run(n: int = 200):
    ref = np.c_[np.arange(n) * STEP_M, np.zeros(n)]
    hw = np.c_[ref + np.array([0.01, 0.002]), np.full(n, 0.1)]
    return ref, hw


def test_the_reference_file_loads_as_a_trajectory_at_the_loop_step(tmp_path):
    ref, _ = _run()
    path = tmp_path / "ref.csv"
    bg.write_reference(ref, str(path))
    traj = trajectory.load(str(path))
    assert traj.t[1] - traj.t[0] == pytest.approx(0.03)
    assert np.allclose(traj.xy, ref, atol=1e-7)


def test_start_offsets_are_the_real_start_against_the_reference():
    ref, hw = _run()
    dx, dy, dth = bg.start_offsets(hw, ref)
    assert (dx, dy) == pytest.approx((0.01, 0.002))
    assert dth == pytest.approx(0.1)  # the reference heads along +x
    hw[1, 2] = 3.1 + math.pi
    assert -math.pi < bg.start_offsets(hw, ref)[2] <= math.pi


def test_every_launch_argument_is_one_of_sim_launch():
    ref, hw = _run()
    cmd = bg.launch_command("burger", "/x.csv", bg.start_offsets(hw, ref), "/out", 11999)
    declared = {a.get("name") for a in ET.parse(ROOT / "launch" / "sim.launch").getroot().iter("arg")}
    given = {c.split(":=")[0] for c in cmd if ":=" in c}
    assert given and given <= declared, given - declared
    with pytest.raises(TrackingError, match="model"):
        bg.launch_command("unicycle", "/x.csv", (0.0, 0.0, 0.0), "/out", 11999)


def test_a_run_on_the_real_path_is_at_distance_zero(tmp_path):
    ref, hw = _run()
    t = np.arange(len(hw)) * 0.03
    with open(tmp_path / "run.csv", "w") as fh:
        fh.write("t,meas_x,meas_y,other\n")
        for ti, (x, y) in zip(t, hw[:, :2]):
            fh.write(f"{ti},{x},{y},0\n")
    row = bg.graph_row(bg.read_run(str(tmp_path)), ref, hw)
    assert row["path_distance"] == pytest.approx(0.0, abs=1e-9)
    assert row["rms"] == pytest.approx(math.hypot(0.01, 0.002), rel=1e-6)
    with pytest.raises(TrackingError, match=r"run\.csv"):
        bg.read_run(str(tmp_path / "nothing"))
