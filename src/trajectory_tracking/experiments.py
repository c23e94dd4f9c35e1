"""The thesis' simulated experiments (THESIS.md, "The experiments"), headless: PNG figures + JSON metrics.

Each ``experiment_N(out_dir, ...)`` runs experiment ``N`` with the thesis' parameters (module
constants below, SI units), writes its figures ``expN_*.png`` and returns a JSON-able dict of
metrics, which :func:`run` also writes to ``expN.json``. Experiment 5 is hardware-only (the
city street run on the TurtleBot3) and has no simulation here.

Readings taken where the thesis leaves a choice:

- Experiment 2 (logo): the robot starts at the hardware run's first pose (base point and
  heading) so the paths are comparable; the logo at h = 0.08 s needs up to 0.38 m/s, beyond
  the Burger (and (2.18) has no room), so two simulations are shown: (2.7) as the thesis
  simulates it (commands unclipped, compared with the limits) and the same with the commands
  clipped to the Burger limits (what the robot would execute at that timing; no (2.10) claim
  then). The comparison is by distance to the reference path (the hardware file has no time
  stamps; the hardware run evidently followed the logo more slowly).
- Experiment 3 (traffic circle): the robust controller (3.2) with no extra delay (the
  heading estimator's one-step window) and the base point starting ``EXP3_START_OFFSET_M`` to
  the right of the road ("on the sidewalk"), which is larger than ``m`` (so the saturated
  phase shows) and small enough for (3.8) to exist (it needs ``‖e(0)‖² < c₃/γ``).
- Experiment 4: the (3.8) bound is evaluated with the a priori command bound (the guarantee)
  and with the observed one (see ``simulate(noise_bounds=...)``); both are reported. At level 1
  (no noise, e(0) = 0) the bound is 0 and the Euler scheme's own error (1.5 mm) crosses it,
  within the discretisation allowance (``SimResult.discretisation_allowance``), which the
  figure draws as a band and the metrics report (``allowance``, ``bound_crossings``).

Error bounds and the time discretisation (see :mod:`trajectory_tracking.simulation`): (2.10)
is the exact continuous-time error, so Experiment 1 reports the deviation from it; the upper
bounds (3.8) and (4.14) count violations only beyond the discretisation allowance.
- Experiment 7: the thesis gives no numbers; the levels are ``EXP7_LEVELS``
  (reference-relative noise fraction, ε).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from trajectory_tracking import control, model
from trajectory_tracking import plotting as pl
from trajectory_tracking import trajectory as trajmod
from trajectory_tracking.errors import ParameterError, TrackingError, require
from trajectory_tracking.noise import NoiseModel
from trajectory_tracking.progress import Progress
from trajectory_tracking.simulation import SimResult, simulate

PathLike = Union[str, Path]

EXPERIMENTS = (1, 2, 3, 4, 6, 7)
"""The experiments that have a simulation."""

SEED = 2024
"""Default seed of the Monte Carlo experiments."""

# --- Experiment 1: circle, effect of m (Figs 2.3, 2.4) -----------------------------------------
EXP1_L_M = 0.3
"""Base-point offset ℓ [m]."""
EXP1_THETA0_RAD = math.pi / 4
"""Initial heading θ(0) [rad]."""
EXP1_START_OFFSET_M = (2 * EXP1_L_M, 0.0)
"""Centroid start relative to z_r(0) [m]."""
EXP1_V_MAX_MPS = 1.5
"""v_max [m/s]."""
EXP1_W_MAX_RADPS = 5.0
"""w_max [rad/s]."""
EXP1_H_S = 0.02
"""Step h [s] (the shipped circle's sample period)."""
EXP1_CASES = ((2.0, 1.0), (1.3, 0.3))
"""(k [1/s], m [m]) of Case 1 and Case 2."""

# --- Experiment 2: logo vs hardware (Fig 3.1) ---------------------------------------------------
EXP2_L_M = 0.0469
"""Base-point offset ℓ [m] of the hardware run."""
EXP2_K = 1.0
"""Gain k [1/s]."""
EXP2_M = 0.1
"""Saturation radius m [m]."""
EXP2_H_S = 0.08
"""Step h [s]."""
EXP2_LOGO_SCALE = 1.5 / 1000
"""Pixels to metres (thesis-data README)."""
EXP2_LOGO_OFFSET_M = (-1.5 / 2 * 1.1, -1.5 / 2 * 0.96)
"""Offset added after scaling [m] (thesis-data README)."""

# --- Experiment 3: traffic circle with the (3.8) tube (Fig 3.2) ---------------------------------
EXP3_L_M = 1.5
"""Base-point offset ℓ [m]."""
EXP3_K = 1.0
"""Gain k [1/s]."""
EXP3_M = 3.0
"""Saturation radius m [m]."""
EXP3_NOISE = (0.5, 0.5)
"""n̄_v = 0.5 v_r, n̄_w = 0.5 w_r."""
EXP3_START_OFFSET_M = 3.5
"""Initial base-point offset to the right of the road [m] (> m, and (3.8) exists)."""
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

# --- Experiment 6: intermittent feedback on the circle (Figs 4.2, 4.3) -------------------------
EXP6_EPSILON_M = 0.2
"""Target radius ε [m]."""
EXP6_NOISE = (0.1, 0.1)
"""n̄_v = 0.1 v_r, n̄_w = 0.1 w_r."""
EXP6_L_M = 0.3
"""Base-point offset ℓ [m]."""
EXP6_P = 0.25
"""Margin p of (4.16)."""
EXP6_H_S = 0.005
"""Step h [s]: the shipped circle resampled (the thesis samples it every 0.005 rad at 1 m/s)."""
EXP6_THETA0_RAD = math.pi / 6
"""Initial heading θ(0) [rad]."""
EXP6_START_OFFSET_M = (1.0, 0.0)
"""Base-point start relative to z_r(0) [m]."""
EXP6_TRIALS = 20
"""Monte Carlo trials (the figures show the first)."""

# --- Experiment 7: intermittent lane change, 4 noise levels (Fig 4.4) -------------------------
EXP7_L_M = 2.0
"""Base-point offset ℓ [m] (as Experiment 4)."""
EXP7_P = 0.25
"""Margin p of (4.16)."""
EXP7_LEVELS = ((0.02, 0.1), (0.05, 0.2), (0.1, 0.4), (0.2, 0.8))
"""Per level: (noise fraction a = b of v_r and w_r [-], ε [m])."""
EXP7_TRIALS = 20
"""Trials per level."""

LEVEL_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red")


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(float(x)) else str(float(x))
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (np.bool_,)):
        return bool(x)
    return x


def _summary(res: SimResult) -> List[Dict[str, Any]]:
    return [dict(d) for d in res.summary()]


def _offset_start(traj: Any, offset: Sequence[float], theta: float) -> Tuple[float, float, float]:
    z0 = np.asarray(traj.xy[0], dtype=float)
    return float(z0[0] + offset[0]), float(z0[1] + offset[1]), float(theta)


# ------------------------------------------------------------------------------------------------
def experiment_1(out_dir: Path, quiet: bool = False) -> Dict[str, Any]:
    """Experiment 1, circle, effect of ``m``: Fig 2.3 (paths) and Fig 2.4 (‖e‖ vs (2.10)).

    Writes ``exp1_paths.png`` (thesis Fig 2.3), ``exp1_error.png`` (thesis Fig 2.4) and
    ``exp1_velocities.png`` (commands against the limits and (2.15)).
    """
    traj = trajmod.load("circle")
    start = _offset_start(traj, EXP1_START_OFFSET_M, EXP1_THETA0_RAD)  # centroid pose
    v_r_max = float(traj.speed_max)
    km_max = control.admissible_km(EXP1_V_MAX_MPS, EXP1_W_MAX_RADPS, EXP1_L_M, v_r_max)  # (2.18)
    cases = []
    results = []
    for k, m in EXP1_CASES:
        res = simulate(
            traj,
            "continuous",
            l=EXP1_L_M,
            k=k,
            m=m,
            dt=EXP1_H_S,
            start=start,
            limits=(EXP1_V_MAX_MPS, EXP1_W_MAX_RADPS),
            integrator="euler",
        )
        results.append(res)
        assert res.bound is not None
        d = _summary(res)[0]
        d.update(
            {
                "k": k,
                "m": m,
                "km": k * m,
                "km_admissible_2_18": km_max,
                "satisfies_2_18": k * m <= km_max,
                "within_limits": d["max_v"] <= EXP1_V_MAX_MPS and d["max_w"] <= EXP1_W_MAX_RADPS,
                "e0": float(res.e_norm[0, 0]),
                "t_star_2_10": float(control.exact_t_star(float(res.e_norm[0, 0]), k, m)),
                "max_abs_sim_minus_2_10": res.exact_deviation(),
            }
        )
        cases.append(d)
    fig, ax = pl.figure(1, 2, (11, 5))
    for i, res in enumerate(results):
        k, m = EXP1_CASES[i]
        pl.plot_paths(ax[0, i], res, label="base point $z_b$")
        ax[0, i].plot(res.zc[0, :, 0], res.zc[0, :, 1], color="0.5", lw=0.8, label="centroid")
        ax[0, i].set_title(f"Case {i + 1}: k = {k:g}, m = {m:g}")
        ax[0, i].legend(fontsize=8)
    fig.suptitle("Experiment 1 (thesis Fig 2.3): circle, ℓ = 0.3 m, θ(0) = π/4")
    pl.save(fig, out_dir / "exp1_paths.png")
    fig, ax = pl.figure(1, 1, (7, 4.5))
    for i, res in enumerate(results):
        k, m = EXP1_CASES[i]
        c = LEVEL_COLORS[i]
        ax[0, 0].plot(
            res.t, res.e_norm[0], color=c, lw=1.5, label=f"Case {i + 1} simulated (k={k:g}, m={m:g})"
        )
        assert res.bound is not None
        dev = res.exact_deviation()
        assert dev is not None
        ax[0, 0].plot(
            res.t,
            res.bound[0],
            color=c,
            ls="--",
            lw=1.2,
            label=f"Case {i + 1} (2.10), exact in continuous time; |sim − (2.10)| ≤ {dev:.2g} m",
        )
    ax[0, 0].set_xlabel("t [s]")
    ax[0, 0].set_ylabel("$\\|e\\|$ [m]")
    ax[0, 0].set_xlim(0, 4)
    ax[0, 0].grid(True, alpha=0.3)
    ax[0, 0].legend(fontsize=8)
    ax[0, 0].set_title(
        f"Experiment 1 (thesis Fig 2.4): tracking error vs (2.10); Euler, h = {EXP1_H_S:g} s", fontsize=10
    )
    pl.save(fig, out_dir / "exp1_error.png")
    fig, ax = pl.figure(2, 2, (11, 7))
    for i, res in enumerate(results):
        pl.plot_velocities(ax[0, i], ax[1, i], res)
        ax[0, i].set_title(f"Case {i + 1}: k = {EXP1_CASES[i][0]:g}, m = {EXP1_CASES[i][1]:g}")
        ax[0, i].legend(fontsize=8)
    fig.suptitle("Experiment 1: commands vs limits and (2.15)")
    pl.save(fig, out_dir / "exp1_velocities.png")
    return {
        "experiment": 1,
        "figures": ["exp1_paths.png", "exp1_error.png", "exp1_velocities.png"],
        "params": {
            "l": EXP1_L_M,
            "theta0": EXP1_THETA0_RAD,
            "start_centroid": start,
            "h": EXP1_H_S,
            "v_max": EXP1_V_MAX_MPS,
            "w_max": EXP1_W_MAX_RADPS,
            "integrator": "euler",
        },
        "cases": cases,
    }


# ------------------------------------------------------------------------------------------------
def _path_deviation(path_xy: np.ndarray, ref_xy: np.ndarray) -> np.ndarray:
    """Distance of each point of ``path_xy`` to the polyline ``ref_xy`` [m]."""
    a = ref_xy[:-1]
    d = ref_xy[1:] - a
    dd = np.maximum(np.sum(d * d, axis=1), 1e-18)
    out = np.empty(len(path_xy))
    for s in range(0, len(path_xy), 512):
        p = path_xy[s : s + 512, None, :]
        u = np.clip(np.sum((p - a) * d, axis=2) / dd, 0.0, 1.0)
        q = a + u[..., None] * d
        out[s : s + 512] = np.sqrt(np.min(np.sum((p - q) ** 2, axis=2), axis=1))
    return out


def load_hardware(path: PathLike) -> np.ndarray:
    """The thesis' ``hardware_results.csv``: rows x [m], y [m], heading [rad]; returns ``(N, 3)``."""
    try:
        data = np.loadtxt(path, delimiter=",", ndmin=2)
    except OSError as exc:
        raise ParameterError(f"--hardware: {path}: cannot read ({exc.strerror or exc})") from None
    except ValueError as exc:
        raise ParameterError(f"--hardware: {path}: not a numeric CSV ({exc})") from None
    require(
        data.shape[0] >= 3 and data.shape[1] >= 2,
        "--hardware",
        f"{path}: expected 3 rows (x, y, heading) x samples, got shape {data.shape}",
    )
    return np.asarray(data[:3].T, dtype=float)


def experiment_2(
    out_dir: Path, logo: Optional[PathLike] = None, hardware: Optional[PathLike] = None, quiet: bool = False
) -> Dict[str, Any]:
    """Experiment 2, logo: simulation vs hardware, thesis Fig 3.1 (``exp2_logo.png``).

    Skipped (with a message in the metrics) unless both ``logo`` and ``hardware`` are given.
    """
    if logo is None or hardware is None:
        return {
            "experiment": 2,
            "skipped": "needs --logo FILE and --hardware FILE (the thesis' logo.csv and "
            "hardware_results.csv)",
            "figures": [],
        }
    traj = trajmod.import_thesis_csv(logo, h=EXP2_H_S, scale=EXP2_LOGO_SCALE, offset=EXP2_LOGO_OFFSET_M)
    hw = load_hardware(hardware)
    limits = (model.BURGER.v_max, model.BURGER.w_max)
    common: Dict[str, Any] = {
        "l": EXP2_L_M,
        "k": EXP2_K,
        "m": EXP2_M,
        "start_base": tuple(hw[0]),
        "limits": limits,
    }
    res = simulate(traj, "continuous", **common)  # the thesis' simulation: commands not clipped
    res_clip = simulate(traj, "continuous", clamp=True, **common)  # what the Burger executes at that timing
    ref = np.asarray(traj.xy, dtype=float)
    dev_sim = _path_deviation(res.zb[0], ref)
    dev_clip = _path_deviation(res_clip.zb[0], ref)
    dev_hw = _path_deviation(hw[:, :2], ref)
    fig, ax = pl.figure(1, 2, (12, 5.5))
    a = ax[0, 0]
    a.plot(ref[:, 0], ref[:, 1], **pl.REF_STYLE)
    a.plot(res.zb[0, :, 0], res.zb[0, :, 1], color="tab:blue", lw=1.2, label="simulation (2.7)")
    a.plot(
        res_clip.zb[0, :, 0],
        res_clip.zb[0, :, 1],
        color="tab:green",
        lw=0.9,
        alpha=0.8,
        label="simulation, commands clipped to the Burger limits",
    )
    a.plot(hw[:, 0], hw[:, 1], color="tab:red", lw=1.0, alpha=0.8, label="hardware (OptiTrack)")
    a.set_aspect("equal", adjustable="datalim")
    a.set_xlabel("x [m]")
    a.set_ylabel("y [m]")
    a.grid(True, alpha=0.3)
    a.legend(fontsize=8)
    a.set_title("paths")
    b = ax[0, 1]
    for dev, c, lab in (
        (dev_sim, "tab:blue", "simulation"),
        (dev_clip, "tab:green", "simulation, clipped"),
        (dev_hw, "tab:red", "hardware"),
    ):
        b.plot(np.linspace(0, 1, len(dev)), dev, color=c, alpha=0.85, label=lab)
    b.set_xlabel("fraction of the run [-]")
    b.set_ylabel("distance to the reference path [m]")
    b.grid(True, alpha=0.3)
    b.legend(fontsize=8)
    b.set_title("path deviation (the hardware file has no time stamps)")
    fig.suptitle("Experiment 2 (thesis Fig 3.1): logo, ℓ = 0.0469 m, k = 1, m = 0.1, h = 0.08 s")
    pl.save(fig, out_dir / "exp2_logo.png")
    try:
        km = control.admissible_km(limits[0], limits[1], EXP2_L_M, float(traj.speed_max))
        km_note = f"admissible m k = {km:g}"
    except TrackingError as exc:
        km_note = str(exc)

    def dev_stats(d: np.ndarray) -> Dict[str, float]:
        return {"mean": float(d.mean()), "max": float(d.max())}

    return {
        "experiment": 2,
        "figures": ["exp2_logo.png"],
        "params": {
            "l": EXP2_L_M,
            "k": EXP2_K,
            "m": EXP2_M,
            "h": EXP2_H_S,
            "limits": limits,
            "start_base": hw[0].tolist(),
            "v_r_max": float(traj.speed_max),
        },
        "summary": _summary(res),
        "summary_clipped": _summary(res_clip),
        "check_2_18": km_note,
        "path_deviation": {
            "simulation": dev_stats(dev_sim),
            "simulation_clipped": dev_stats(dev_clip),
            "hardware": dev_stats(dev_hw),
        },
    }


# ------------------------------------------------------------------------------------------------
def _tube(ax: Any, zr: np.ndarray, radius: np.ndarray, color: str = "tab:red", label: str = "") -> None:
    """Draw the tube ``{z : ‖z − z_r(t)‖ ≤ radius(t)}`` as discs along the reference."""
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle

    step = max(1, len(zr) // 150)
    discs = [Circle((float(zr[i, 0]), float(zr[i, 1])), float(radius[i])) for i in range(0, len(zr), step)]
    ax.add_collection(PatchCollection(discs, facecolor=color, edgecolor="none", alpha=0.08))
    ax.plot([], [], color=color, alpha=0.3, lw=6, label=label)


def experiment_3_run(
    trials: int = EXP3_TRIALS, seed: int = SEED, progress: Optional[Callable[[int], None]] = None
) -> SimResult:
    """The Experiment 3 run: robust controller on the traffic circle from the sidewalk."""
    traj = trajmod.load("traffic_circle")
    v0 = np.asarray(traj.velocity()[0], dtype=float)
    th0 = math.atan2(v0[1], v0[0])
    right = np.array([math.sin(th0), -math.cos(th0)])
    zb0 = np.asarray(traj.xy[0], dtype=float) + EXP3_START_OFFSET_M * right
    noise = NoiseModel(a=EXP3_NOISE[0], b=EXP3_NOISE[1], relative_to="reference")
    return simulate(
        traj,
        "robust",
        l=EXP3_L_M,
        k=EXP3_K,
        m=EXP3_M,
        start_base=(zb0[0], zb0[1], th0),
        noise=noise,
        delay_steps=0,
        trials=trials,
        seed=seed,
        progress=progress,
    )


def experiment_3(
    out_dir: Path, trials: int = EXP3_TRIALS, seed: int = SEED, quiet: bool = False
) -> Dict[str, Any]:
    """Experiment 3, traffic circle with the (3.8) tube: thesis Fig 3.2 (``exp3_traffic_circle.png``)."""
    with Progress(len(trajmod.load("traffic_circle")), "experiment 3", quiet=quiet) as bar:
        res = experiment_3_run(trials, seed, progress=lambda _s: bar.update())
    fig, ax = pl.figure(1, 2, (13, 5.5))
    a = ax[0, 0]
    if res.bound is not None:
        _tube(a, res.zr, res.bound[0], label="(3.8) tube around $z_r(t)$")
    pl.plot_paths(a, res)
    a.legend(fontsize=8, loc="best")
    a.set_title(f"paths, {trials} trials")
    pl.plot_error(ax[0, 1], res)
    ax[0, 1].legend(fontsize=8)
    ax[0, 1].set_title("tracking error and (3.8)")
    fig.suptitle(
        "Experiment 3 (thesis Fig 3.2): traffic circle, n̄_v = 0.5 v_r, n̄_w = 0.5 w_r, ℓ = 1.5, k = 1, m = 3"
    )
    pl.save(fig, out_dir / "exp3_traffic_circle.png")
    d = _summary(res)[0]
    if res.bound is not None:
        d["min_margin_to_3_8_after_t0"] = float(np.min((res.bound - res.e_norm)[:, 1:]))
    return {
        "experiment": 3,
        "figures": ["exp3_traffic_circle.png"],
        "params": {
            "l": EXP3_L_M,
            "k": EXP3_K,
            "m": EXP3_M,
            "noise": "n_v = 0.5 v_r, n_w = 0.5 w_r (uniform)",
            "start_offset_right": EXP3_START_OFFSET_M,
            "delay_steps": 0,
            "trials": trials,
            "seed": seed,
            "theta_e_bound": res.extra.get("theta_e_bound"),
        },
        "summary": d,
    }


# ------------------------------------------------------------------------------------------------
def exp4_noise_levels() -> List[NoiseModel]:
    """Experiment 4's noise per level: ``n_w ∈ ±n``, ``n_v ∈ ±n/5``, multiplying the command."""
    return [NoiseModel(a=n / 5.0, b=n, relative_to="command") for n in EXP4_N]


def experiment_4_run(
    trials: int = EXP4_TRIALS,
    seed: int = SEED,
    noise_bounds: str = "a_priori",
    traj: Any = None,
    progress: Optional[Callable[[int], None]] = None,
) -> SimResult:
    """The Experiment 4 Monte Carlo run (all 4 levels in one vectorized call)."""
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
    )


def experiment_4(
    out_dir: Path, trials: int = EXP4_TRIALS, seed: int = SEED, quiet: bool = False
) -> Dict[str, Any]:
    """Experiment 4, lane change, 4 levels of noise and delay: thesis Fig 3.3 (``exp4_lane_change.png``)."""
    with Progress(2 * len(trajmod.load("lane_change")), "experiment 4", quiet=quiet) as bar:
        res = experiment_4_run(trials, seed, progress=lambda _s: bar.update())
        obs = experiment_4_run(trials, seed, noise_bounds="observed", progress=lambda _s: bar.update())
    G = len(res.group_labels)
    fig, ax = pl.figure(2, G, (4.2 * G, 7.5))
    for gi in range(G):
        pl.plot_paths(ax[0, gi], res, gi, color=LEVEL_COLORS[gi], equal=False)
        ax[0, gi].set_title(res.group_labels[gi], fontsize=9)
        pl.plot_error(ax[1, gi], obs, gi, color=LEVEL_COLORS[gi], bound_label="(3.8), observed n̄")
        ax[1, gi].legend(fontsize=7)
    fig.suptitle(
        f"Experiment 4 (thesis Fig 3.3): lane change, ℓ = {EXP4_L_M:g}, k = {EXP4_K:g}, m = {EXP4_M:g},"
        f" h = {res.params['h']:g} s, {trials} trials per level"
    )
    pl.save(fig, out_dir / "exp4_lane_change.png")
    levels = []
    for gi, (d_a, d_o) in enumerate(zip(res.summary(), obs.summary())):
        d = dict(d_a)
        d["delay_steps"] = EXP4_DELAY_STEPS[gi]
        d["n"] = EXP4_N[gi]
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
        },
        "levels": levels,
    }


# ------------------------------------------------------------------------------------------------
def experiment_6_run(
    trials: int = EXP6_TRIALS, seed: int = SEED, progress: Optional[Callable[[int], None]] = None
) -> SimResult:
    """The Experiment 6 run: intermittent feedback on the circle resampled at h = 0.005 s."""
    traj = trajmod.load("circle")
    zb0 = _offset_start(traj, EXP6_START_OFFSET_M, EXP6_THETA0_RAD)  # base-point pose
    noise = NoiseModel(a=EXP6_NOISE[0], b=EXP6_NOISE[1], relative_to="reference")
    return simulate(
        traj,
        "intermittent",
        l=EXP6_L_M,
        dt=EXP6_H_S,
        start_base=zb0,
        noise=noise,
        epsilon=EXP6_EPSILON_M,
        p=EXP6_P,
        trials=trials,
        seed=seed,
        progress=progress,
    )


def experiment_6(
    out_dir: Path, trials: int = EXP6_TRIALS, seed: int = SEED, quiet: bool = False
) -> Dict[str, Any]:
    """Experiment 6, intermittent feedback on the circle.

    Writes ``exp6_error.png`` (thesis Fig 4.2: ‖e‖ with e_upper (4.14) and ε) and
    ``exp6_triggers.png`` (thesis Fig 4.3: the trigger instants and inter-trigger times).
    """
    steps = int(trajmod.load("circle").duration / EXP6_H_S + 1e-9) + 1
    with Progress(steps, "experiment 6", quiet=quiet) as bar:
        res = experiment_6_run(trials, seed, progress=lambda _s: bar.update())
    assert res.plans is not None and res.bound is not None
    fig, ax = pl.figure(1, 2, (12, 5))
    pl.plot_paths(ax[0, 0], res, 0)
    tk = res.trigger[0]
    ax[0, 0].plot(res.zb[0, tk, 0], res.zb[0, tk, 1], "v", color="tab:orange", ms=4, label="triggers")
    ax[0, 0].legend(fontsize=8)
    ax[0, 0].set_title("path (trial 1)")
    a = ax[0, 1]
    a.plot(res.t, res.e_norm[0], color="tab:blue", label="simulated $\\|e\\|$")
    a.plot(res.t, res.bound[0], **pl.BOUND_STYLE, label="$e_{upper}$ (4.14)")
    a.axhline(EXP6_EPSILON_M, color="tab:green", ls=":", label=f"ε = {EXP6_EPSILON_M:g} m")
    a.plot(res.t[tk], res.e_norm[0, tk], "v", color="tab:orange", ms=4, label=f"triggers ({int(tk.sum())})")
    a.set_xlabel("t [s]")
    a.set_ylabel("$\\|e\\|$ [m]")
    a.grid(True, alpha=0.3)
    a.legend(fontsize=8)
    a.set_title("tracking error")
    fig.suptitle(
        "Experiment 6 (thesis Fig 4.2): intermittent feedback, ε = 0.2, n̄ = 0.1 (v_r, w_r), p = 0.25"
    )
    pl.save(fig, out_dir / "exp6_error.png")
    fig, ax = pl.figure(1, 2, (12, 4))
    tks = res.t[tk]
    ax[0, 0].stem(tks, np.ones_like(tks), basefmt=" ")
    ax[0, 0].set_xlabel("t [s]")
    ax[0, 0].set_yticks([])
    ax[0, 0].set_title(f"trigger instants (trial 1): {len(tks)} communications")
    ax[0, 1].plot(tks[1:], np.diff(tks), "o-", color="tab:orange")
    ax[0, 1].set_xlabel("t [s]")
    ax[0, 1].set_ylabel("$t_{k+1} - t_k$ [s]")
    ax[0, 1].grid(True, alpha=0.3)
    ax[0, 1].set_title("inter-trigger time")
    fig.suptitle("Experiment 6 (thesis Fig 4.3): communication instants")
    pl.save(fig, out_dir / "exp6_triggers.png")
    d = _summary(res)[0]
    P = res.plans
    # (4.19) at every trigger: ‖e(t_{k+1})‖ against the plan's guarantee at the sampled instant
    nxt_margin = _next_trigger_margins(res)
    return {
        "experiment": 6,
        "figures": ["exp6_error.png", "exp6_triggers.png"],
        "params": {
            "epsilon": EXP6_EPSILON_M,
            "noise": "n_v = 0.1 v_r, n_w = 0.1 w_r (uniform)",
            "l": EXP6_L_M,
            "p": EXP6_P,
            "h": EXP6_H_S,
            "theta0": EXP6_THETA0_RAD,
            "start_base_offset": EXP6_START_OFFSET_M,
            "trials": trials,
            "seed": seed,
        },
        "summary": d,
        "triggers_trial_1": tks.tolist(),
        "triggers_needed_lemma_9": res.extra["triggers_needed"][0],
        "p_bar": res.extra["p_bar"][0],
        "eta1": res.extra["eta1"][0],
        "case1_triggers": int(np.sum(P["case"] == 1)),
        "case2_triggers": int(np.sum(P["case"] == 2)),
        "min_margin_4_19": nxt_margin,
    }


def _next_trigger_margins(res: SimResult) -> Optional[float]:
    """Smallest ``e_upper_k(t_{k+1}) − ‖e(t_{k+1})‖`` over all triggers (≥ 0: (4.19) holds)."""
    if res.plans is None or res.bound is None:
        return None
    P = res.plans
    worst = math.inf
    for i in np.unique(P["trial"]):
        sel = np.nonzero(P["trial"] == i)[0]
        for a, b in zip(sel[:-1], sel[1:]):
            s = int(P["step"][b])
            # the bound in force just before the new trigger, evaluated at its instant
            tau = res.t[s] - P["t_k"][a]
            span = P["t_f"][a] - P["t_k"][a]
            eta1 = res.extra["eta1"][int(res.group[i])]
            ub = (
                P["e_k"][a] - P["b1"][a] * tau + P["b2"][a] * tau * tau
                if tau <= span
                else eta1 * tau + P["b2"][a] * tau * tau
            )
            worst = min(worst, float(ub - res.e_norm[i, s]))
    return None if worst == math.inf else worst


# ------------------------------------------------------------------------------------------------
def experiment_7(
    out_dir: Path, trials: int = EXP7_TRIALS, seed: int = SEED, quiet: bool = False
) -> Dict[str, Any]:
    """Experiment 7, intermittent lane change, 4 noise levels: thesis Fig 4.4 (``exp7_lane_change.png``)."""
    traj = trajmod.load("lane_change")
    runs = []
    with Progress(len(EXP7_LEVELS), "experiment 7", quiet=quiet) as bar:
        for i, (a, eps) in enumerate(EXP7_LEVELS):
            noise = NoiseModel(a=a, b=a, relative_to="reference")
            runs.append(
                simulate(
                    traj,
                    "intermittent",
                    l=EXP7_L_M,
                    noise=noise,
                    epsilon=eps,
                    p=EXP7_P,
                    trials=trials,
                    seed=seed + i,
                    group_labels=[f"level {i + 1}: n = {a:g} (v_r, w_r), ε = {eps:g} m"],
                )
            )
            bar.update()
    G = len(runs)
    fig, ax = pl.figure(2, G, (4.2 * G, 7.5))
    levels = []
    for gi, res in enumerate(runs):
        pl.plot_paths(ax[0, gi], res, 0, color=LEVEL_COLORS[gi], equal=False)
        ax[0, gi].set_title(res.group_labels[0], fontsize=9)
        pl.plot_error(ax[1, gi], res, 0, color=LEVEL_COLORS[gi], epsilon=EXP7_LEVELS[gi][1], triggers=True)
        ax[1, gi].legend(fontsize=7)
        d = _summary(res)[0]
        d.update(
            {
                "noise_fraction": EXP7_LEVELS[gi][0],
                "epsilon": EXP7_LEVELS[gi][1],
                "communications_mean": d["triggers"],
                "steps": res.steps,
                "triggers_needed_lemma_9": res.extra["triggers_needed"][0],
            }
        )
        levels.append(d)
    fig.suptitle(f"Experiment 7 (thesis Fig 4.4): intermittent lane change, {trials} trials per level")
    pl.save(fig, out_dir / "exp7_lane_change.png")
    comm = [d["communications_mean"] for d in levels]
    return {
        "experiment": 7,
        "figures": ["exp7_lane_change.png"],
        "params": {
            "l": EXP7_L_M,
            "p": EXP7_P,
            "levels": EXP7_LEVELS,
            "trials_per_level": trials,
            "seed": seed,
            "h": runs[0].params["h"],
        },
        "levels": levels,
        "communications_per_level": comm,
        "fewer_at_low_noise": bool(all(a <= b for a, b in zip(comm[:-1], comm[1:]))),
    }


# ------------------------------------------------------------------------------------------------
def run(
    which: Sequence[int],
    out_dir: PathLike,
    logo: Optional[PathLike] = None,
    hardware: Optional[PathLike] = None,
    trials: Optional[int] = None,
    seed: int = SEED,
    quiet: bool = False,
    log: Optional[Callable[[str], None]] = None,
) -> Dict[int, Dict[str, Any]]:
    """Run experiments, write their PNGs and ``expN.json`` under ``out_dir``.

    Args:
        which: experiment numbers (subset of :data:`EXPERIMENTS`).
        out_dir: output directory (created).
        logo: the thesis' ``logo.csv`` (Experiment 2).
        hardware: the thesis' ``hardware_results.csv`` (Experiment 2).
        trials: Monte Carlo trials per level (default: each experiment's constant).
        seed: seed.
        quiet: no progress bar.
        log: called with one line per experiment.

    Returns:
        The metrics per experiment.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    results: Dict[int, Dict[str, Any]] = {}
    for n in which:
        require(n in EXPERIMENTS, "experiment", f"must be one of {EXPERIMENTS}, got {n}")
        kw: Dict[str, Any] = {"quiet": quiet}
        if n in (3, 4, 6, 7):
            kw["seed"] = seed
            if trials is not None:
                kw["trials"] = trials
        if n == 1:
            metrics = experiment_1(out, quiet=quiet)
        elif n == 2:
            metrics = experiment_2(out, logo=logo, hardware=hardware, quiet=quiet)
        else:
            metrics = {3: experiment_3, 4: experiment_4, 6: experiment_6, 7: experiment_7}[n](out, **kw)
        metrics = _jsonable(metrics)
        (out / f"exp{n}.json").write_text(
            json.dumps(metrics, indent=2, ensure_ascii=False) + "\n", encoding="utf-8"
        )
        results[n] = metrics
        if log is not None:
            if "skipped" in metrics:
                log(f"experiment {n}: skipped: {metrics['skipped']}")
            else:
                log(f"experiment {n}: wrote {', '.join(metrics['figures'])} and exp{n}.json in {out}")
    return results
