"""Experiments 3 and 4: the robust controller (3.2)/(3.6) under noise and delay.

Readings taken where the thesis leaves a choice:

- Experiment 3 (traffic circle): the thesis' code (default) runs ℓ = 1.2, k = 10, m = 5, a
  2-step delay, the base point starting at ``(x0 − 6, y0 + 2.4)`` with θ = 3π/2, the noise as
  written, ``n_v = 0.5 − U v`` and ``n_w = 0.1 − 0.2 U w`` with ``U`` uniform in [0, 1] each
  step (biased), added to the commands, and the heading (3.6) from a separately Euler-integrated
  centroid (``heading_source="centroid_euler"``); the (3.8) tube gets the largest executed
  noise as n̄. The text's (ℓ = 1.5, k = 1, m = 3, n̄ = 0.5 (v_r, w_r) uniform, no delay) runs
  beside it, the base point starting ``EXP3_TEXT_START_OFFSET_M`` to the right of the road
  ("on the sidewalk"; > m, and small enough for (3.8) to exist).
- Experiment 4: a random initial lateral offset of the base point, ``e(0) = 2 U(±n/5)``
  perpendicular to the lane at the start, per trial (``e0_zero=True``: e(0) = 0). The (3.8)
  bound is evaluated with the a priori command bound (the guarantee) and with the observed
  one (see ``simulate(noise_bounds=...)``); both are reported. At level 1 (no noise, no
  delay, e(0) = 0) the bound is 0 and the discrete error is 0 too with the thesis' update.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Tuple

import numpy as np

from trajectory_tracking import plotting as pl
from trajectory_tracking import trajectory as trajmod
from trajectory_tracking.errors import require
from trajectory_tracking.experiments.common import (
    INTEGRATOR,
    INTEGRATOR_PROSE,
    LEVEL_COLORS,
    SEED,
    PathLike,
    _offset_start,
    _source,
    _summary,
    _trajectory,
    _tube,
)
from trajectory_tracking.noise import NoiseModel
from trajectory_tracking.progress import Progress
from trajectory_tracking.simulation import SimResult, simulate

# --- Experiment 3: traffic circle with the (3.8) tube (Fig 3.2) ---------------------------------
EXP3_L_M = 1.2
"""Base-point offset ℓ [m] (the thesis' code)."""
EXP3_K = 10.0
"""Gain k [1/s] (code)."""
EXP3_M = 5.0
"""Saturation radius m [m] (code)."""
EXP3_DELAY_STEPS = 2
"""Heading delay [steps] (code)."""
EXP3_START_BASE = (-6.0, 2.4, 3 * math.pi / 2)
"""Base-point start relative to z_r(0) [m, m] and θ(0) [rad] (code)."""
EXP3_NOISE_V = (0.5, 1.0)
"""Code's noise on v as written: ``n_v = c − a U v``, (c [m/s], a [-]), U uniform in [0, 1]."""
EXP3_NOISE_W = (0.1, 0.2)
"""Code's noise on w as written: ``n_w = c − a U w``, (c [rad/s], a [-])."""
EXP3_TEXT_L_M = 1.5
"""ℓ [m] of the thesis' text."""
EXP3_TEXT_K = 1.0
"""k [1/s] of the text."""
EXP3_TEXT_M = 3.0
"""m [m] of the text."""
EXP3_NOISE = (0.5, 0.5)
"""Text: n̄_v = 0.5 v_r, n̄_w = 0.5 w_r (uniform)."""
EXP3_TEXT_START_OFFSET_M = 3.5
"""Text: initial base-point offset to the right of the road [m] (> m, and (3.8) exists)."""
EXP3_TRIALS = 20
"""Monte Carlo trials."""

# --- Experiment 4: lane change, 4 levels of noise and delay (Fig 3.3) -------------------------
EXP4_L_M = 2.0
"""Base-point offset ℓ [m]."""
EXP4_K = 2.0
"""Gain k [1/s]."""
EXP4_M = 5.0
"""Saturation radius m [m]."""
EXP4_H_S = 0.08
"""Step h [s] (the shipped lane change's sample period)."""
EXP4_DELAY_STEPS = (0, 4, 8, 12)
"""Heading delay per level [steps]."""
EXP4_N = (0.0, 0.5, 1.0, 1.5)
"""Noise level n per level: n_w uniform in ±n, n_v in ±n/5, multiplying the command [-]."""
EXP4_TRIALS = 20
"""Trials per level."""
EXP4_E0_FACTOR = 2.0
"""Initial lateral offset e(0) = EXP4_E0_FACTOR · U(±n · EXP4_E0_FRACTION) per trial [m]."""
EXP4_E0_FRACTION = 0.2
"""See ``EXP4_E0_FACTOR`` (n/5)."""
EXP4_THESIS_CODE_MEAN_MAX_M = {"random_e0": (0.17, 0.42, 0.69), "e0_zero": (0.16, 0.39, 0.64)}
"""The thesis' code's mean over trials of the per-trial max ‖e‖ [m], levels 2–4 (for comparison)."""


def exp3_code_noise(
    trials: int, steps: int, seed: int
) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Experiment 3's noise as the thesis' code writes it, for ``simulate(noise_sequences=...)`` (3.1).

    ``n_v = 0.5 − 1.0 U v`` and ``n_w = 0.1 − 0.2 U w`` with ``U`` uniform in [0, 1], drawn per
    step (independently for v and w), added to the commands: reading taken, the expressions as
    written (MATLAB precedence), so the noise is biased (it slows the robot by ``U v`` on
    average ``v / 2`` and adds 0.5 m/s).

    Returns:
        ``(n_v_add, n_w_add, n_v_mul, n_w_mul)``, each ``(trials, steps)``.
    """
    rng = np.random.default_rng(seed)
    u = rng.uniform(0.0, 1.0, size=(2, trials, steps))
    return (
        np.full((trials, steps), EXP3_NOISE_V[0]),
        np.full((trials, steps), EXP3_NOISE_W[0]),
        -EXP3_NOISE_V[1] * u[0],
        -EXP3_NOISE_W[1] * u[1],
    )


def experiment_3_run(
    trials: int = EXP3_TRIALS,
    seed: int = SEED,
    progress: Optional[Callable[[int], None]] = None,
    variant: str = "code",
    traj: Any = None,
    integrator: str = INTEGRATOR,
) -> SimResult:
    """The Experiment 3 run, robust controller (3.2)/(3.6) on the traffic circle.

    Args:
        trials: Monte Carlo trials.
        seed: seed.
        progress: progress callback.
        variant: ``"code"`` (the thesis' code: ℓ = 1.2, k = 10, m = 5, 2-step delay, biased
            noise as written, start ``(x0 − 6, y0 + 2.4, 3π/2)``) or ``"text"`` (ℓ = 1.5,
            k = 1, m = 3, n̄ = 0.5 (v_r, w_r), no delay, 3.5 m right of the road).
        traj: the traffic circle (default the shipped one).
        integrator: see :data:`INTEGRATOR`.
    """
    require(variant in ("code", "text"), "variant", f"must be 'code' or 'text', got {variant!r}")
    traj = trajmod.load("traffic_circle") if traj is None else traj
    if variant == "code":
        zb0 = _offset_start(traj, EXP3_START_BASE[:2], EXP3_START_BASE[2])
        steps = len(simulation_reference(traj))
        return simulate(
            traj,
            "robust",
            l=EXP3_L_M,
            k=EXP3_K,
            m=EXP3_M,
            start_base=zb0,
            noise_sequences=exp3_code_noise(trials, steps, seed),
            delay_steps=EXP3_DELAY_STEPS,
            heading_source="centroid_euler",
            trials=trials,
            seed=seed,
            integrator=integrator,
            progress=progress,
        )
    v0 = np.asarray(traj.velocity()[0], dtype=float)
    th0 = math.atan2(v0[1], v0[0])
    right = np.array([math.sin(th0), -math.cos(th0)])
    zb = np.asarray(traj.xy[0], dtype=float) + EXP3_TEXT_START_OFFSET_M * right
    noise = NoiseModel(a=EXP3_NOISE[0], b=EXP3_NOISE[1], relative_to="reference")
    return simulate(
        traj,
        "robust",
        l=EXP3_TEXT_L_M,
        k=EXP3_TEXT_K,
        m=EXP3_TEXT_M,
        start_base=(zb[0], zb[1], th0),
        noise=noise,
        delay_steps=0,
        trials=trials,
        seed=seed,
        integrator=integrator,
        progress=progress,
    )


def simulation_reference(traj: Any) -> np.ndarray:
    """The sample times [s] the simulator uses for ``traj`` at its own period."""
    from trajectory_tracking.simulation import make_reference

    return np.asarray(make_reference(traj).t)


def experiment_3(
    out_dir: Path,
    trials: int = EXP3_TRIALS,
    seed: int = SEED,
    quiet: bool = False,
    thesis_data: Optional[PathLike] = None,
    integrator: str = INTEGRATOR,
) -> Dict[str, Any]:
    """Experiment 3, traffic circle with the (3.8) tube: thesis Fig 3.2 (``exp3_traffic_circle.png``).

    Runs the thesis' code's parameters (the default, ``summary``) and its text's (``text``).
    """
    traj = _trajectory("traffic_circle", thesis_data)
    runs: Dict[str, SimResult] = {}
    with Progress(2 * len(traj.t), "experiment 3", quiet=quiet) as bar:
        for variant in ("code", "text"):
            runs[variant] = experiment_3_run(
                trials, seed, progress=lambda _s: bar.update(), variant=variant, traj=traj,
                integrator=integrator,
            )
    fig, ax = pl.figure(2, 2, (13, 10.5))
    titles = {
        "code": f"thesis' code: ℓ = {EXP3_L_M:g}, k = {EXP3_K:g}, m = {EXP3_M:g},"
        f" δ = {EXP3_DELAY_STEPS} steps,"
        " n_v = 0.5 − U v, n_w = 0.1 − 0.2 U w",
        "text": f"thesis' text: ℓ = {EXP3_TEXT_L_M:g}, k = {EXP3_TEXT_K:g}, m = {EXP3_TEXT_M:g},"
        " n̄ = 0.5 (v_r, w_r), no delay",
    }
    out: Dict[str, Any] = {}
    for r, variant in enumerate(("code", "text")):
        res = runs[variant]
        a = ax[r, 0]
        if res.bound is not None:
            _tube(a, res.zr, res.bound[res.bound_valid].max(axis=0), label="(3.8) tube around $z_r(t)$")
        pl.plot_paths(a, res)
        a.legend(fontsize=8, loc="best")
        a.set_title(f"{titles[variant]}\npaths, {trials} trials", fontsize=8)
        pl.plot_error(ax[r, 1], res)
        ax[r, 1].legend(fontsize=8)
        ax[r, 1].set_title("tracking error and (3.8)", fontsize=9)
        d = _summary(res)[0]
        if res.bound is not None:
            valid = res.bound_valid
            d["min_margin_to_3_8_after_t0"] = float(np.min((res.bound - res.e_norm)[valid, 1:]))
        d["mean_max"] = float(np.mean(res.e_norm.max(axis=1)))
        d["theta_e_bound"] = res.extra.get("theta_e_bound")
        out[variant] = d
    fig.suptitle(f"Experiment 3 (thesis Fig 3.2): traffic circle ({_source(thesis_data)}); "
                 f"{INTEGRATOR_PROSE[integrator]}")
    pl.save(fig, out_dir / "exp3_traffic_circle.png")
    return {
        "experiment": 3,
        "figures": ["exp3_traffic_circle.png"],
        "params": {
            "l": EXP3_L_M,
            "k": EXP3_K,
            "m": EXP3_M,
            "delay_steps": EXP3_DELAY_STEPS,
            "start_base_relative": EXP3_START_BASE,
            "noise": "n_v = 0.5 - U v, n_w = 0.1 - 0.2 U w, U uniform in [0, 1] (the code, as written)",
            "heading_source": "centroid_euler",
            "trials": trials,
            "seed": seed,
            "integrator": integrator,
            "trajectory": _source(thesis_data),
        },
        "summary": out["code"],
        "text": {
            "params": {
                "l": EXP3_TEXT_L_M,
                "k": EXP3_TEXT_K,
                "m": EXP3_TEXT_M,
                "noise": "n_v = 0.5 v_r, n_w = 0.5 w_r (uniform)",
                "start_offset_right": EXP3_TEXT_START_OFFSET_M,
                "delay_steps": 0,
            },
            "summary": out["text"],
        },
    }


# ------------------------------------------------------------------------------------------------
def exp4_noise_levels() -> List[NoiseModel]:
    """Experiment 4's noise per level: ``n_w ∈ ±n``, ``n_v ∈ ±n/5``, multiplying the command."""
    return [NoiseModel(a=n / 5.0, b=n, relative_to="command") for n in EXP4_N]


def exp4_initial_offsets(traj: Any, trials: int, seed: int, e0_zero: bool = False) -> np.ndarray:
    """Experiment 4's random initial lateral offset per trial, ``e(0) = 2 U(±n/5)`` [m].

    Reading: the offset is perpendicular to the lane (the reference direction at the start),
    drawn per trial for each level's ``n`` (so 0 at level 1), from its own generator seeded
    with ``seed`` (the noise has another).

    Returns:
        ``(levels × trials, 2)`` base-point displacements [m].
    """
    v0 = np.asarray(traj.velocity()[0], dtype=float)
    th0 = math.atan2(v0[1], v0[0])
    normal = np.array([-math.sin(th0), math.cos(th0)])
    rng = np.random.default_rng([seed, 4])
    mag = np.concatenate(
        [EXP4_E0_FACTOR * rng.uniform(-1.0, 1.0, trials) * n * EXP4_E0_FRACTION for n in EXP4_N]
    )
    if e0_zero:
        mag = np.zeros_like(mag)
    return mag[:, None] * normal[None, :]


def experiment_4_run(
    trials: int = EXP4_TRIALS,
    seed: int = SEED,
    noise_bounds: str = "a_priori",
    traj: Any = None,
    progress: Optional[Callable[[int], None]] = None,
    integrator: str = INTEGRATOR,
    e0_zero: bool = False,
) -> SimResult:
    """The Experiment 4 Monte Carlo run (all 4 levels in one vectorized call), (3.2)/(3.6).

    Args:
        trials: trials per level.
        seed: seed.
        noise_bounds: see :func:`~trajectory_tracking.simulation.simulate`.
        traj: the lane change (default the shipped one).
        progress: progress callback.
        integrator: see :data:`INTEGRATOR`.
        e0_zero: start every trial on the reference (e(0) = 0) instead of the thesis' random
            lateral offset (:func:`exp4_initial_offsets`).
    """
    traj = trajmod.load("lane_change") if traj is None else traj
    labels = [
        f"level {i + 1}: δ = {d} steps, n = {n:g}" for i, (d, n) in enumerate(zip(EXP4_DELAY_STEPS, EXP4_N))
    ]
    return simulate(
        traj,
        "robust",
        l=EXP4_L_M,
        k=EXP4_K,
        m=EXP4_M,
        dt=EXP4_H_S,  # the delays are in steps: δ = d h needs the thesis' h whatever traj's period
        noise=exp4_noise_levels(),
        delay_steps=list(EXP4_DELAY_STEPS),
        trials=trials,
        seed=seed,
        group_labels=labels,
        noise_bounds=noise_bounds,
        progress=progress,
        integrator=integrator,
        start_offsets=exp4_initial_offsets(traj, trials, seed, e0_zero),
    )


def mean_max_error(res: SimResult) -> List[float]:
    """Per group, the mean over its trials of each trial's largest ‖e‖ [m] (the thesis' Fig 3.3 figure)."""
    return [float(np.mean(res.e_norm[res.group == g].max(axis=1))) for g in range(len(res.group_labels))]


def experiment_4(
    out_dir: Path,
    trials: int = EXP4_TRIALS,
    seed: int = SEED,
    quiet: bool = False,
    thesis_data: Optional[PathLike] = None,
    integrator: str = INTEGRATOR,
    e0_zero: bool = False,
) -> Dict[str, Any]:
    """Experiment 4, lane change, 4 levels of noise and delay: thesis Fig 3.3 (``exp4_lane_change.png``)."""
    traj = _trajectory("lane_change", thesis_data)
    kw: Dict[str, Any] = {"traj": traj, "integrator": integrator, "e0_zero": e0_zero}
    with Progress(2 * len(traj.t), "experiment 4", quiet=quiet) as bar:
        res = experiment_4_run(trials, seed, progress=lambda _s: bar.update(), **kw)
        obs = experiment_4_run(trials, seed, noise_bounds="observed", progress=lambda _s: bar.update(), **kw)
    G = len(res.group_labels)
    fig, ax = pl.figure(2, G, (4.2 * G, 7.5))
    for gi in range(G):
        pl.plot_paths(ax[0, gi], res, gi, color=LEVEL_COLORS[gi], equal=False)
        ax[0, gi].set_title(res.group_labels[gi], fontsize=9)
        pl.plot_error(ax[1, gi], obs, gi, color=LEVEL_COLORS[gi], bound_label="(3.8), observed n̄")
        ax[1, gi].legend(fontsize=7)
    e0_txt = "e(0) = 0" if e0_zero else "e(0) = 2 U(±n/5) lateral"
    fig.suptitle(
        f"Experiment 4 (thesis Fig 3.3): lane change ({_source(thesis_data)}), ℓ = {EXP4_L_M:g},"
        f" k = {EXP4_K:g},"
        f" m = {EXP4_M:g}, h = {res.params['h']:g} s, {trials} trials per level, {e0_txt};"
        f" {INTEGRATOR_PROSE[integrator]}",
        fontsize=10,
    )
    pl.save(fig, out_dir / "exp4_lane_change.png")
    mean_max = mean_max_error(res)
    code = EXP4_THESIS_CODE_MEAN_MAX_M["e0_zero" if e0_zero else "random_e0"]
    levels = []
    for gi, (d_a, d_o) in enumerate(zip(res.summary(), obs.summary())):
        d = dict(d_a)
        d["delay_steps"] = EXP4_DELAY_STEPS[gi]
        d["n"] = EXP4_N[gi]
        d["mean_max"] = mean_max[gi]
        d["thesis_code_mean_max"] = code[gi - 1] if gi >= 1 else None
        d["e0_max"] = float(res.e_norm[res.group == gi, 0].max())
        d["bound_a_priori"] = d_a["bound"]
        d["bound_a_priori_reason"] = d_a["bound_reason"]
        d["bound_observed"] = d_o["bound"]
        d["bound_observed_reason"] = d_o["bound_reason"]
        d["bound_observed_violations"] = d_o["bound_violations"]
        d["bound_observed_crossings"] = d_o["bound_crossings"]
        d["n_bar_observed"] = (d_o["n_v_bar"], d_o["n_w_bar"])
        levels.append(d)
    return {
        "experiment": 4,
        "figures": ["exp4_lane_change.png"],
        "params": {
            "l": EXP4_L_M,
            "k": EXP4_K,
            "m": EXP4_M,
            "h": res.params["h"],
            "delay_steps": EXP4_DELAY_STEPS,
            "n": EXP4_N,
            "trials_per_level": trials,
            "seed": seed,
            "noise": "n_w uniform in ±n, n_v in ±n/5, multiplying the commanded w and v",
            "e0": e0_txt,
            "integrator": integrator,
            "trajectory": _source(thesis_data),
            "samples": res.steps,
        },
        "levels": levels,
        "mean_max": mean_max,
        "thesis_code_mean_max_levels_2_4": list(code),
    }
