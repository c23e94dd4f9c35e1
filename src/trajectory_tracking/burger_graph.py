"""The real run replayed in the ROS graph: ``sim.launch`` with the thesis' loop, per robot model.

The offline validation (:mod:`trajectory_tracking.burger_fit`) replays the thesis' hardware run
in robot_sim's engine alone. This module runs the same run through the whole simulated graph
(robot_sim with ``model:=kinematic`` or ``model:=burger``, mocap_sim, the link, the executor),
with the thesis' gains and loop, and compares the executor's ``run.csv`` with the real run on
the offline table's metrics (:func:`trajectory_tracking.burger_fit.compare`).

The set-up (the reading taken of the thesis' ``charlotte_logo.py`` run):

- the reference: the logo resampled at one point per 30 ms loop step, written as a ``t,x,y``
  trajectory file;
- the executor: ``controller:=continuous`` (the state feedback (2.13) with the saturated gain
  (2.16)), ``heading_source:=two_points`` (the heading from zb − zc), ``rate_hz`` 33.333
  (h = 0.03 s), k = 2, m = 0.1, ℓ = 0.0469 m;
- mocap_sim at 120 Hz with 0.2 mm noise (an OptiTrack's), both bodies at ℓ = 0.0469 m;
- the robot's start: the real run's first pose, as offsets from the reference's start
  (``start_dx``, ``start_dy``) and from its initial direction (``start_dtheta``).

The run's samples (the executor's ticks, about 30 ms apart) are interpolated at the real run's
sample times before the comparison. Nothing here imports rospy: :func:`launch_command` is the
``roslaunch`` command line a caller runs (``fit_burger --graph``).
"""

from __future__ import annotations

import csv
import math
import os
from typing import Dict, List, Sequence, Tuple

import numpy as np

from trajectory_tracking.burger_fit import RUN_H_S, RUN_K, RUN_L_M, RUN_M, compare
from trajectory_tracking.errors import require

MODELS = ("kinematic", "burger")
"""robot_sim's models a graph run can use (its ``model`` parameter)."""

EXECUTOR_RATE_HZ = 1.0 / RUN_H_S
"""The executor's loop rate of the replay: the thesis' loop step h = 0.03 s [Hz]."""

MOCAP_RATE_HZ = 120.0
"""mocap_sim's rate in the replay [Hz] (an OptiTrack's)."""

MOCAP_NOISE_M = 0.0002
"""mocap_sim's position noise in the replay (std dev per axis) [m]."""


def write_reference(ref_xy: np.ndarray, path: str, h: float = RUN_H_S) -> None:
    """Write the reference as a ``t,x,y`` trajectory file, one row per loop step ``h`` [s]."""
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("t,x,y\n")
        for i, (x, y) in enumerate(np.asarray(ref_xy, dtype=float)):
            fh.write(f"{i * h:.4f},{x:.7f},{y:.7f}\n")


def start_offsets(hw: np.ndarray, ref_xy: np.ndarray) -> Tuple[float, float, float]:
    """``(start_dx [m], start_dy [m], start_dtheta [rad])`` of the real run's start.

    Position: its first base point less the reference's first point. Heading: its second
    sample's heading (the first is the pose before the loop started) less the reference's
    initial direction, that of its first non-zero step, wrapped to (−π, π].
    """
    ref = np.asarray(ref_xy, dtype=float)
    d = ref[1:] - ref[0]
    moving = np.nonzero(np.hypot(d[:, 0], d[:, 1]) > 1e-9)[0]
    require(moving.size > 0, "reference", "does not move")
    h0 = math.atan2(d[moving[0], 1], d[moving[0], 0])
    dth = float(hw[1, 2]) - h0
    return float(hw[0, 0] - ref[0, 0]), float(hw[0, 1] - ref[0, 1]), math.atan2(math.sin(dth), math.cos(dth))


def launch_command(model: str, trajectory: str, offsets: Sequence[float], output_dir: str,
                   port: int) -> List[str]:
    """The ``roslaunch`` command of one graph replay (its own master on ``port``)."""
    require(model in MODELS, "model", f"must be one of {', '.join(MODELS)}, got {model!r}")
    dx, dy, dth = offsets
    ex = f"{{k: {RUN_K}, m: {RUN_M}, rate_hz: {EXECUTOR_RATE_HZ:.3f}, l_m: {RUN_L_M}}}"
    body = f"{{base_point_offset_m: {RUN_L_M}}}"
    return ["roslaunch", "-p", str(port), "trajectory_tracking", "sim.launch", f"model:={model}",
            f"trajectory:={trajectory}", "controller:=continuous", "heading_source:=two_points",
            f"start_dx:={dx:.5f}", f"start_dy:={dy:.5f}", f"start_dtheta:={dth:.5f}",
            f"mocap_rate:={MOCAP_RATE_HZ:g}", f"mocap_noise:={MOCAP_NOISE_M:g}", f"output_dir:={output_dir}",
            f"executor_extra:={ex}", f"robot_sim_extra:={body}", f"mocap_sim_extra:={body}", "output:=log"]


def read_run(output_dir: str) -> Dict[str, np.ndarray]:
    """The executor's ``run.csv`` in ``output_dir``: columns ``t``, ``meas_x``, ``meas_y`` as arrays."""
    path = os.path.join(output_dir, "run.csv")
    require(os.path.isfile(path), "graph run", f"{path}: no run.csv (did the executor finish?)")
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    require(len(rows) >= 2, "graph run", f"{path}: {len(rows)} rows")
    return {k: np.array([float(r[k]) for r in rows]) for k in ("t", "meas_x", "meas_y")}


def graph_row(run: Dict[str, np.ndarray], ref_xy: np.ndarray, hw: np.ndarray,
              h: float = RUN_H_S) -> Dict[str, float]:
    """The run's base point at the real run's sample times, compared as the offline rows are."""
    t = run["t"]
    ts = np.arange(len(hw)) * h
    n = int(np.count_nonzero(ts <= t[-1]))
    require(n >= 2, "graph run", f"ends at t = {t[-1]:.2f} s, before the real run's second sample")
    zb = np.c_[np.interp(ts[:n], t, run["meas_x"]), np.interp(ts[:n], t, run["meas_y"])]
    row = compare(zb, np.asarray(ref_xy)[:n], np.asarray(hw)[:n], h)
    row["samples"] = float(n)
    return row
