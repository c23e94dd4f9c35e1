"""Every registered controller on the same trajectories, under the same conditions (``compare``).

Each controller runs in one vectorized :func:`~trajectory_tracking.simulation.simulate` call per
trajectory: one group of ``trials`` per :class:`Condition`, the same seed, so every controller
meets the same noise sequences, pose drops and start offsets, with the same robot limits
(clamped, as on the robot). Parameters come from each controller's tuning to those limits
(``Controller.tune``: (2.18) for the thesis' laws, the same budget for the baselines).

Conditions (:data:`CONDITIONS`): the noise levels ``n`` of the thesis' Experiment 4 (``n_w``
uniform in ``±n``, ``n_v`` in ``±n/5``), here as absolute noise of the size they have at the
reference's commands (``n_v ∈ ±(n/5) v_r,max``, ``n_w ∈ ±n w_r,max``, ``w_r`` the reference
posture's turn rate): the realisations are then the same whatever a controller commands, and
a priori bounded (the intermittent policy needs that); heading delays 0 / 0.2 / 0.5 s; pose
drops 0 / 30 %; a start offset of the base point in a random direction. The noiseless
condition comes last among the groups: the intermittent policy needs ``n̄ > 0`` (η₁ > 0 in
(4.16)) and is reported n/a there, and dropping the last group leaves the other groups' draws
unchanged.

Metrics per (trajectory, condition, controller) (:func:`metrics`): RMS (per trial over time,
mean over trials), max and final (mean) ``‖z_r − z_b‖``; the share of samples inside the upper
bound ((3.8), or (4.14)) where it applies (trials with a bound, not clipped) and that share of
trials; limit violations (samples whose command the law asked beyond the limits, which the
clamp cut) and the saturated share (samples at a limit after the clamp); transmissions per trial
(poses used: streamed, or the triggers); the controller's compute time per step and trial.

``robot_model="burger"`` (:class:`CompareConfig`): robot_sim's calibrated Burger executes the
commands; the guarantees assume the kinematic robot (2.1), so no row has a bound (its
``bound_note`` says so) and the errors are compared on their own.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from typing import Any, Dict, Optional, Sequence, Tuple

import numpy as np

from trajectory_tracking import model
from trajectory_tracking.controllers import registry
from trajectory_tracking.controllers.base import reference_posture
from trajectory_tracking.errors import ParameterError
from trajectory_tracking.noise import NoiseModel
from trajectory_tracking.sim_reference import make_reference, reference_heading
from trajectory_tracking.simulation import SimResult, simulate

__all__ = ["CONDITIONS", "DEFAULT_TRAJECTORIES", "CompareConfig", "Condition", "metrics", "run_controller"]

SAT_RTOL = 1e-9
"""A command within this relative distance of a limit counts as saturated."""


@dataclass(frozen=True)
class Condition:
    """One condition of the comparison (a group of trials).

    Attributes:
        label: its name in the table.
        noise_n: Experiment 4's level ``n`` [-] (``n_w ∈ ±n``, ``n_v ∈ ±n/5`` of the reference's).
        delay_s: heading delay δ [s] (the estimate (3.6); controllers using the true heading ignore it).
        pose_drop: probability [-] that a pose is lost.
        offset_m: start offset of the base point [m], in a random direction per trial.
    """

    label: str
    noise_n: float
    delay_s: float = 0.0
    pose_drop: float = 0.0
    offset_m: float = 0.0


CONDITIONS: Tuple[Condition, ...] = (
    Condition("n=0.5", 0.5),
    Condition("n=1", 1.0),
    Condition("n=1.5", 1.5),
    Condition("n=0.5 delay 0.2s", 0.5, delay_s=0.2),
    Condition("n=0.5 delay 0.5s", 0.5, delay_s=0.5),
    Condition("n=0.5 drop 30%", 0.5, pose_drop=0.3),
    Condition("n=0.5 offset 5cm", 0.5, offset_m=0.05),
    Condition("no noise", 0.0),
)
"""The default conditions; the noiseless one last (see the module's docstring)."""

DEFAULT_TRAJECTORIES = ("circle_tb3", "lane_change_tb3")
"""Trajectories of ``compare`` by default (TurtleBot3 scale)."""


@dataclass(frozen=True)
class CompareConfig:
    """The common conditions of a comparison.

    Attributes:
        limits: the robot (``v_max``, ``w_max``, ``l``).
        trials: trials per condition.
        seed: seed of every controller's noise, drops and offsets.
        epsilon: the intermittent controller's ε [m].
        p: its margin p.
        dt: simulation step [s] (None: the trajectory's sample period).
        integrator: the simulator's integrator.
        conditions: the conditions.
        robot_model: ``simulate``'s ``robot_model``: ``"kinematic"`` (2.1) or ``"burger"`` (no
            error bound then: each row's ``bound_note`` says why).
    """

    limits: model.RobotLimits
    trials: int = 20
    seed: int = 0
    epsilon: float = 0.05
    p: float = 0.25
    dt: Optional[float] = None
    integrator: str = "euler"
    conditions: Tuple[Condition, ...] = CONDITIONS
    robot_model: str = "kinematic"


def _noise(c: Condition, v_scale: float, w_scale: float) -> NoiseModel:
    """Experiment 4's level ``n`` as absolute noise at the reference's scale (3.1)."""
    return NoiseModel(a=c.noise_n / 5.0 * v_scale, b=c.noise_n * w_scale, relative_to="absolute")


def _offsets(conds: Sequence[Condition], trials: int, seed: int) -> np.ndarray:
    """``(G × trials, 2)`` start offsets [m], random directions from their own seed."""
    ang = np.random.default_rng([seed, 0x0FF5E7]).uniform(0.0, 2.0 * math.pi, (len(conds), trials))
    r = np.array([c.offset_m for c in conds])[:, None]
    return np.stack((r * np.cos(ang), r * np.sin(ang)), axis=-1).reshape(-1, 2)


def metrics(res: SimResult, gi: int, cfg: CompareConfig, transmissions: str) -> Dict[str, Any]:
    """The comparison's metrics of group ``gi`` of a run (see the module's docstring)."""
    rows = res.group == gi
    e = res.e_norm[rows]
    lim = cfg.limits
    d: Dict[str, Any] = {
        "rms": float(np.mean(np.sqrt(np.mean(e ** 2, axis=1)))),
        "max": float(e.max()),
        "final": float(e[:, -1].mean()),
    }
    kind = res.bound_kind_of(gi) if res.bound is not None else ""
    sel = rows & res.bound_valid & ~res.bound_exact
    if res.bound is not None and sel.any():
        b = res.bound[sel]
        inside = res.e_norm[sel] <= b + 1e-9 * np.maximum(1.0, b) + res.discretisation_allowance[sel]
        d.update(bound=kind, inside=float(inside.mean()), bound_trials=float(sel.sum() / rows.sum()))
    else:
        why = "exact (2.10), not an upper bound" if kind == "(2.10)" else (res.bound_reason[gi] or "none")
        d.update(bound=kind or None, inside=None, bound_trials=0.0, bound_note=why)
    clipped = res.extra["clipped"][rows]
    v, w = res.v[rows], res.w[rows]
    sat = (np.abs(v) >= lim.v_max * (1 - SAT_RTOL)) | (np.abs(w) >= lim.w_max * (1 - SAT_RTOL))
    d["violations"] = int(clipped.sum())
    d["violation_share"] = float(clipped.mean())
    d["saturated_share"] = float(sat.mean())
    d["over_limits_after_clamp"] = int(np.sum((np.abs(v) > lim.v_max * (1 + SAT_RTOL))
                                              | (np.abs(w) > lim.w_max * (1 + SAT_RTOL))))
    if transmissions == "triggers":
        d["transmissions"] = float(res.trigger[rows].sum(axis=1).mean())
    elif transmissions == "stream":
        d["transmissions"] = float(np.mean(res.extra["poses_received"][rows]))
    else:
        d["transmissions"] = 0.0
    d["step_us"] = float(res.extra["step_time_s"] * 1e6)
    return d


def run_controller(name: str, traj_name: str, cfg: CompareConfig) -> Dict[str, Any]:
    """One controller on one trajectory under every condition: its tuned parameters and rows.

    Returns:
        ``{"controller", "trajectory", "params", "wall_s", "cpu_s" (this process' CPU time),
        "rows": [per condition], "steps"}``;
        a condition the controller cannot run has ``"na"`` (the reason) instead of metrics.
    """
    from trajectory_tracking import trajectory as trajmod

    ctl = registry.get(name)
    traj = trajmod.load(traj_name)
    ref = make_reference(traj, cfg.dt)
    lim = cfg.limits
    v_r_max, v_r_mean = float(ref.v_r.max()), float(ref.v_r.mean())
    tuned = ctl.tune(lim, v_r_max, v_r_mean)
    k, m = tuned.pop("k", 1.0), tuned.pop("m", 1.0)
    post = reference_posture(ref, lim.l, reference_heading(ref))
    w_scale = float(np.abs(post.w).max())
    conds = list(cfg.conditions)
    order = sorted(range(len(conds)), key=lambda i: conds[i].noise_n == 0.0)  # noiseless last (stable)
    conds = [conds[i] for i in order]
    na: Dict[str, str] = {}
    t0, c0 = time.perf_counter(), time.process_time()
    res: Optional[SimResult] = None
    while conds:
        try:
            res = simulate(ref, name, l=lim.l, k=k, m=m, noise=[_noise(c, v_r_max, w_scale) for c in conds],
                           delay_s=[c.delay_s for c in conds], pose_drop=[c.pose_drop for c in conds],
                           start_offsets=_offsets(conds, cfg.trials, cfg.seed), epsilon=cfg.epsilon, p=cfg.p,
                           trials=cfg.trials, seed=cfg.seed, integrator=cfg.integrator,
                           limits=(lim.v_max, lim.w_max), clamp=True, controller_params=tuned,
                           group_labels=[c.label for c in conds], robot_model=cfg.robot_model)
            break
        except ParameterError as exc:
            noiseless = [c for c in conds if c.noise_n == 0.0]
            if not noiseless or len(noiseless) == len(conds):
                na.update({c.label: str(exc) for c in conds})
                conds = []
            else:  # the last groups: the others keep their draws
                na.update({c.label: str(exc) for c in noiseless})
                conds = [c for c in conds if c.noise_n != 0.0]
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    kind = "triggers" if ctl.measures.triggers else ("stream" if ctl.measures.position else "none")
    by_label: Dict[str, Dict[str, Any]] = {}
    if res is not None:
        for gi, c in enumerate(conds):
            by_label[c.label] = metrics(res, gi, cfg, kind)
    rows = []
    for c in cfg.conditions:
        row: Dict[str, Any] = {"condition": c.label, **asdict(c)}
        row.update(by_label[c.label] if c.label in by_label else {"na": na.get(c.label, "not run")})
        rows.append(row)
    own = {p.name for p in ctl.parameters if p.own_arg}
    params = {"k": k, "m": m} if "k" in own else {}
    if "epsilon" in own:
        params.update(epsilon=cfg.epsilon, p=cfg.p)
    return {"controller": name, "trajectory": traj_name, "params": {**params, **tuned},
            "baseline": ctl.baseline, "robot_model": cfg.robot_model, "wall_s": wall, "cpu_s": cpu,
            "steps": len(ref.t), "h": ref.h, "rows": rows}
