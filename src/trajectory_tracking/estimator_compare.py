"""The estimators on the same runs (``compare --estimators``): heading and tracking error per cell.

Each estimator (a registry name, or ``NAME:PARAM=VALUE:...`` for a variant) drives one
controller (``robust`` (3.2) by default, tuned by (2.18) to the Burger's limits, commands
clamped) in :func:`~trajectory_tracking.simulation.simulate` with ``pose_estimator``: the whole pose
measured ``delay`` late and lost with probability ``drop``, the controller given the estimator's
pose. A cell is (noise level ``n`` of Experiment 4, delay, drop), with the noise as in
:mod:`trajectory_tracking.compare` (absolute, at the reference's scale: ``n_v ∈ ±(n/5) v_r,max``,
``n_w ∈ ±n w_r,max``); ``trials`` seeded trials per cell, the same seed for every estimator, so
each meets the same noise and drops; the motion capture adds Gaussian noise to each frame
(:data:`MOCAP_NOISE`: 1 mm on each body's position, 0.01 rad on the yaw, the EKF's defaults).
One simulate call per (estimator, noise level).

Metrics per cell (:func:`cell_metrics`): heading error ``|θ − θ̂|`` (wrapped) RMS over the
samples and trials and its max; tracking error ``‖z_r − z_b‖`` RMS (per trial over time, mean
over trials, as ``compare``) and max; the estimate's base-point error RMS; the share of samples
whose heading error is within the assumption of the bound (3.8), ``|θ − θ̂| ≤ (d + 1) h n̄_w``
(Lemma 5 (3.3) read on the simulator's grid, ``d = δ / h`` steps); the gate rejections and the
estimator's cost per step and trial.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from trajectory_tracking import model
from trajectory_tracking.compare import Condition as _Condition
from trajectory_tracking.compare import _noise
from trajectory_tracking.controllers import registry
from trajectory_tracking.controllers.base import reference_posture
from trajectory_tracking.estimators.registry import parse_spec
from trajectory_tracking.sim_reference import make_reference, reference_heading
from trajectory_tracking.simulation import simulate

__all__ = ["DELAYS_S", "DROPS", "MOCAP_NOISE", "NOISE_LEVELS", "Cell", "cell_metrics", "cells", "parse_spec",
           "run_estimator"]

NOISE_LEVELS = (0.5, 1.0, 1.5)
"""Experiment 4's noise levels ``n`` (its noiseless level left out: nothing for a filter to do)."""

DELAYS_S = (0.0, 0.1, 0.3, 0.5)
"""Pose delays [s]."""

DROPS = (0.0, 0.3, 0.6)
"""Pose drop probabilities [-]."""

MOCAP_NOISE = (0.001, 0.01)
"""The motion capture's Gaussian noise (σ position [m] per body, σ yaw [rad]): the EKF's defaults."""


@dataclass(frozen=True)
class Cell:
    """One condition: noise level ``n`` [-], delay [s], drop probability [-]."""

    noise_n: float
    delay_s: float
    drop: float

    @property
    def label(self) -> str:
        """``n=1 delay 0.3s drop 30%``."""
        return f"n={self.noise_n:g} delay {self.delay_s:g}s drop {100 * self.drop:.0f}%"


def cells(noise: Sequence[float] = NOISE_LEVELS, delays: Sequence[float] = DELAYS_S,
          drops: Sequence[float] = DROPS) -> List[Cell]:
    """Every (noise, delay, drop) cell, noise outermost."""
    return [Cell(n, d, p) for n in noise for d in delays for p in drops]


def cell_metrics(res: Any, gi: int) -> Dict[str, Any]:
    """The metrics of group ``gi`` of an estimator run (see the module's docstring)."""
    rows = res.group == gi
    th_err = np.abs(np.angle(np.exp(1j * (res.theta[rows] - res.extra["theta_est"][rows]))))
    e = res.e_norm[rows]
    d = int(res.delay_steps[gi])
    allowed = (d + 1) * float(res.params["h"]) * float(res.n_w_bar[gi])  # (3.3) on the grid
    c = res.extra["estimator_counters"]
    return {
        "heading_rms": float(np.sqrt(np.mean(th_err ** 2))),
        "heading_max": float(th_err.max()),
        "rms": float(np.mean(np.sqrt(np.mean(e ** 2, axis=1)))),
        "max": float(e.max()),
        "position_rms": float(np.sqrt(np.mean(res.extra["est_position_error"][rows] ** 2))),
        "heading_allowed_rad": allowed,
        "heading_within_assumption": float(np.mean(th_err <= allowed + 1e-12)),
        "rejected_gate": int(c["rejected_gate"][rows].sum()) if "rejected_gate" in c else 0,
        "fused": int(c["fused"][rows].sum()),
    }


def run_estimator(spec: str, traj_name: str, noise_n: float, cfg_cells: Sequence[Cell], trials: int,
                  seed: int, limits: model.RobotLimits, controller: str = "robust",
                  dt: Optional[float] = None,
                  pose_noise: Tuple[float, float] = MOCAP_NOISE) -> Dict[str, Any]:
    """One estimator on one trajectory at one noise level, every cell of it (one simulate call).

    Returns:
        ``{"estimator", "spec", "trajectory", "noise_n", "wall_s", "cpu_s", "step_us", "rows"}``.
    """
    from trajectory_tracking import trajectory as trajmod

    name, params = parse_spec(spec)
    ctl = registry.get(controller)
    ref = make_reference(trajmod.load(traj_name), dt)
    v_r_max, v_r_mean = float(ref.v_r.max()), float(ref.v_r.mean())
    tuned = ctl.tune(limits, v_r_max, v_r_mean)
    k, m = tuned.pop("k", 1.0), tuned.pop("m", 1.0)
    post = reference_posture(ref, limits.l, reference_heading(ref))
    w_scale = float(np.abs(post.w).max())
    mine = [c for c in cfg_cells if c.noise_n == noise_n]
    nz = _noise(_Condition("", noise_n), v_r_max, w_scale)
    t0, c0 = time.perf_counter(), time.process_time()
    res = simulate(ref, controller, l=limits.l, k=k, m=m, noise=[nz] * len(mine),
                   delay_s=[c.delay_s for c in mine], pose_drop=[c.drop for c in mine], trials=trials,
                   seed=seed, limits=(limits.v_max, limits.w_max), clamp=True, controller_params=tuned,
                   group_labels=[c.label for c in mine], pose_estimator=name,
                   pose_estimator_params=params or None, pose_noise=pose_noise)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    rows = []
    for gi, c in enumerate(mine):
        rows.append({"cell": c.label, "noise_n": c.noise_n, "delay_s": c.delay_s, "drop": c.drop,
                     **cell_metrics(res, gi)})
    return {"estimator": name, "spec": spec, "trajectory": traj_name, "noise_n": noise_n,
            "controller": controller, "pose_noise": list(pose_noise),
            "k": k, "m": m, "wall_s": wall, "cpu_s": cpu,
            "us_per_step_trial": 1e6 * cpu / (len(ref.t) * len(mine) * trials), "rows": rows}
