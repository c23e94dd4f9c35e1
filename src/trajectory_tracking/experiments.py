"""The thesis' simulated experiments, headless: PNG figures + JSON metrics.

Each ``experiment_N(out_dir, ...)`` runs experiment ``N`` with the thesis' parameters (module
constants below, SI units), writes its figures ``expN_*.png`` and returns a JSON-able dict of
metrics, which :func:`run` also writes to ``expN.json``. Experiment 5 is hardware-only (the
city street run on the TurtleBot3) and has no simulation here.

Reproducing the thesis means reproducing its code. By default every experiment integrates
with the thesis' own update, :data:`INTEGRATOR` = ``"euler_base"`` (Euler on the base point,
``z_b[t+1] = z_b[t] + h J(θ[t]) u[t]`` (2.3), ``θ[t+1] = θ[t] + h w[t]``; see
:mod:`trajectory_tracking.simulation` for it and the other integrators), and the robust
controller uses the true heading when there is no delay. Where the thesis' text and its code
disagree, the code's parameters are the default (they made the figures) and the text's are
run beside them. ``thesis_data`` (a folder in the thesis' layout: one row per coordinate, one
column per sample) runs the experiments on the thesis' own trajectories
(:func:`thesis_trajectories`); without it the shipped ones are used.

Readings taken where the thesis leaves a choice:

- Experiment 2 (logo): the thesis simulates the logo at h = 0.08 s (k = 1, m = 0.1, text),
  which needs up to 0.38 m/s, beyond the Burger (and (2.18) has no room), so the figure shows
  it unclipped (compared with the limits) and clipped to the Burger limits. The real run
  (the hardware file) is the thesis' ``charlotte_logo.py``: a loop at h = 0.03 s along the logo
  at 0.05 m/s, k = 2, m = 0.1, the heading from the two rigid bodies (the true heading). Its
  5059 samples are its 5059 steps, so the hardware is compared *in time* with the logo
  resampled by arc length into as many samples (0.0501 m/s; the script's own resampling is
  not recorded), beside a simulation of that run (exact heading, Burger limits).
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
- Experiment 6: on the thesis' circle (h = 0.02 s) resampled at h = 0.005 s.

Error bounds and the time discretisation (see :mod:`trajectory_tracking.simulation`): (2.10)
is the exact continuous-time error, so Experiment 1 reports the deviation from it; the upper
bounds (3.8) and (4.14) count violations only beyond the discretisation allowance (0 for the
thesis' update).
- Experiment 7: the thesis' text gives no numbers ("noise and ε increase per level"); its code's
  levels (:data:`EXP7_LEVELS`: ε and (n̄_v, n̄_w)) are run, read as absolute bounds (m/s, rad/s)
  of a noise uniform in ±n̄ each step, with p = 0 and e(0) = 0.002 m read as a lateral offset of
  the base point at the start (as Experiment 4's); e(0) ≠ 0 keeps ``t_f > t_k`` at ``t_0``.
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

INTEGRATOR = "euler_base"
"""The thesis' own update (its MATLAB code): Euler on the base point (2.3) and θ; see ``simulation``."""

INTEGRATOR_PROSE = {
    "euler_base": "the thesis' update (Euler on the base point (2.3))",
    "euler": "Euler on the centroid (2.1), not the thesis' code",
    "rk4": "RK4 on (2.1), not the thesis' code",
}
"""Per integrator, how the experiments' output names it."""

THESIS_FILES = {
    "circle": ("circle.csv", 0.02),
    "lane_change": ("lane_change.csv", 0.08),
    "traffic_circle": ("traffic_circle.csv", 0.08),
    "logo": ("logo.csv", 0.08),
}
"""Per trajectory, the thesis' file and its step h [s] (thesis-data layout)."""

HARDWARE_FILE = "hardware_results.csv"
"""The thesis' hardware recording of Experiment 2 in a thesis-data folder."""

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
"""Pixels to metres (the transform given with the thesis' logo data)."""
EXP2_LOGO_OFFSET_M = (-1.5 / 2 * 1.1, -1.5 / 2 * 0.96)
"""Offset added after scaling [m] (given with the thesis' logo data)."""
EXP2_HW_H_S = 0.03
"""Step h [s] of the real run's loop (33.3 Hz): one hardware sample per step."""
EXP2_HW_SPEED_MPS = 0.05
"""Nominal speed [m/s] of the real run along the logo."""
EXP2_HW_K = 2.0
"""Gain k [1/s] of the real run."""
EXP2_HW_M = 0.1
"""Saturation radius m [m] of the real run."""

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
EXP6_THESIS_CODE_TRIGGERS = 14
"""Communications in the lap of the thesis' code (for comparison)."""

# --- Experiment 7: intermittent lane change, 4 noise levels (Fig 4.4) -------------------------
EXP7_L_M = 2.0
"""Base-point offset ℓ [m] (as Experiment 4)."""
EXP7_P = 0.0
"""Margin p of (4.16) (the thesis' code: p_k = p_min)."""
EXP7_E0_M = 0.002
"""Initial lateral offset ‖e(0)‖ of the base point [m] (the thesis' code)."""
EXP7_LEVELS = ((0.5, 0.01, 0.01), (0.5, 0.03, 0.06), (1.5, 0.03, 0.06), (1.5, 0.07, 0.16))
"""Per level (the thesis' code): (ε [m], n̄_v [m/s], n̄_w [rad/s]), noise uniform in ±n̄ each step."""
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


def thesis_trajectory(name: str, thesis_data: PathLike) -> Any:
    """One of the thesis' own trajectories, read from a folder in the thesis-data layout.

    One row per coordinate, one column per sample, no time column: sample ``i`` is at
    ``t = i h`` with the thesis' ``h`` (:data:`THESIS_FILES`), the reference velocity the
    forward difference; the logo converted from pixels as the thesis does (``p / 1000 · 1.5``,
    then the offsets :data:`EXP2_LOGO_OFFSET_M`).

    Args:
        name: ``circle``, ``lane_change``, ``traffic_circle`` or ``logo``.
        thesis_data: the folder.

    Returns:
        The :class:`~trajectory_tracking.trajectory.Trajectory`.

    Raises:
        ParameterError: unknown name, or the file is missing.
    """
    require(name in THESIS_FILES, "name", f"must be one of {', '.join(THESIS_FILES)}, got {name!r}")
    fname, h = THESIS_FILES[name]
    path = Path(thesis_data) / fname
    require(path.is_file(), "--thesis-data", f"{path}: no such file")
    if name == "logo":
        return trajmod.import_thesis_csv(path, h=h, scale=EXP2_LOGO_SCALE, offset=EXP2_LOGO_OFFSET_M)
    return trajmod.import_thesis_csv(path, h=h)


def _trajectory(name: str, thesis_data: Optional[PathLike]) -> Any:
    """The thesis' trajectory ``name`` from ``thesis_data``, or the shipped one of that name."""
    return trajmod.load(name) if thesis_data is None else thesis_trajectory(name, thesis_data)


def _source(thesis_data: Optional[PathLike]) -> str:
    return "shipped trajectory" if thesis_data is None else "thesis data"


def _offset_start(traj: Any, offset: Sequence[float], theta: float) -> Tuple[float, float, float]:
    z0 = np.asarray(traj.xy[0], dtype=float)
    return float(z0[0] + offset[0]), float(z0[1] + offset[1]), float(theta)


# ------------------------------------------------------------------------------------------------
def experiment_1(
    out_dir: Path, quiet: bool = False, thesis_data: Optional[PathLike] = None, integrator: str = INTEGRATOR
) -> Dict[str, Any]:
    """Experiment 1, circle, effect of ``m``: Fig 2.3 (paths) and Fig 2.4 (‖e‖ vs (2.10)), with (2.7), (2.18).

    Writes ``exp1_paths.png`` (thesis Fig 2.3), ``exp1_error.png`` (thesis Fig 2.4) and
    ``exp1_velocities.png`` (commands against the limits and (2.15)).
    """
    traj = _trajectory("circle", thesis_data)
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
            integrator=integrator,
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
        f"Experiment 1 (thesis Fig 2.4): tracking error vs (2.10); {INTEGRATOR_PROSE[integrator]},"
        f" h = {EXP1_H_S:g} s",
        fontsize=9,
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
            "integrator": integrator,
            "trajectory": _source(thesis_data),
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


def hardware_reference(logo: Any, samples: int, h: float = EXP2_HW_H_S) -> Any:
    """The logo as the real run followed it: ``samples`` steps of ``h`` along its arc length.

    Reading: the thesis' ``charlotte_logo.py`` ran its loop at ``h`` = 0.03 s along the logo at
    0.05 m/s, one recorded pose per step; its own resampling is not recorded, so the logo is
    resampled at constant speed into exactly as many samples as the recording has (the speed
    is then ``L / ((samples − 1) h)``, 0.0501 m/s for the 7.61 m logo and 5059 samples).

    Args:
        logo: the logo trajectory (metres).
        samples: number of steps of the run, ``>= 2``.
        h: the loop's step [s].

    Returns:
        The trajectory, sampled every ``h``.
    """
    require(samples >= 2, "samples", f"must be >= 2, got {samples}")
    xy = np.asarray(logo.xy, dtype=float)
    length = float(np.sum(np.hypot(*np.diff(xy, axis=0).T)))
    ds = length / (samples - 1)
    return trajmod.arc_length_resample(xy, ds / h, ds, source="logo")


def experiment_2(
    out_dir: Path,
    logo: Optional[PathLike] = None,
    hardware: Optional[PathLike] = None,
    quiet: bool = False,
    thesis_data: Optional[PathLike] = None,
    integrator: str = INTEGRATOR,
) -> Dict[str, Any]:
    """Experiment 2, logo: simulation (2.7) vs hardware, thesis Fig 3.1 (``exp2_logo.png``).

    Skipped (with a message in the metrics) unless the logo and the hardware file are given
    (``logo`` and ``hardware``, or a ``thesis_data`` folder holding both).
    """
    if thesis_data is not None:
        logo = Path(thesis_data) / THESIS_FILES["logo"][0] if logo is None else logo
        hardware = Path(thesis_data) / HARDWARE_FILE if hardware is None else hardware
    if logo is None or hardware is None or not (Path(logo).is_file() and Path(hardware).is_file()):
        return {
            "experiment": 2,
            "skipped": "needs --thesis-data DIR (or --logo FILE and --hardware FILE: the thesis' "
            "logo.csv and hardware_results.csv)",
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
        "integrator": integrator,
    }
    res = simulate(traj, "continuous", **common)  # the thesis' simulation: commands not clipped
    res_clip = simulate(traj, "continuous", clamp=True, **common)  # what the Burger executes at that timing
    ref = np.asarray(traj.xy, dtype=float)
    dev_sim = _path_deviation(res.zb[0], ref)
    dev_clip = _path_deviation(res_clip.zb[0], ref)
    dev_hw = _path_deviation(hw[:, :2], ref)
    # the real run: h = 0.03 s, 0.05 m/s, k = 2, m = 0.1, true heading; compared in time
    n_hw = len(hw)
    traj_hw = hardware_reference(traj, n_hw)
    res_hw = simulate(
        traj_hw, "continuous", l=EXP2_L_M, k=EXP2_HW_K, m=EXP2_HW_M, dt=EXP2_HW_H_S,
        start_base=tuple(hw[0]), limits=limits, clamp=True, integrator=integrator,
    )
    zr_hw = np.asarray(res_hw.zr[:n_hw], dtype=float)
    e_hw = np.hypot(*(zr_hw - hw[: len(zr_hw), :2]).T)
    e_sim_hw = res_hw.e_norm[0, : len(zr_hw)]
    t_hw = np.arange(len(e_hw)) * EXP2_HW_H_S
    fig, ax = pl.figure(1, 3, (17, 5.5))
    a = ax[0, 0]
    a.plot(ref[:, 0], ref[:, 1], **pl.REF_STYLE)
    a.plot(res.zb[0, :, 0], res.zb[0, :, 1], color="tab:blue", lw=1.2, label="simulation (2.7), h = 0.08 s")
    a.plot(
        res_clip.zb[0, :, 0],
        res_clip.zb[0, :, 1],
        color="tab:green",
        lw=0.9,
        alpha=0.8,
        label="the same, commands clipped to the Burger limits",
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
        (dev_sim, "tab:blue", "simulation, h = 0.08 s"),
        (dev_clip, "tab:green", "simulation, h = 0.08 s, clipped"),
        (dev_hw, "tab:red", "hardware"),
    ):
        b.plot(np.linspace(0, 1, len(dev)), dev, color=c, alpha=0.85, label=lab)
    b.set_xlabel("fraction of the run [-]")
    b.set_ylabel("distance to the reference path [m]")
    b.grid(True, alpha=0.3)
    b.legend(fontsize=8)
    b.set_title("path deviation")
    c = ax[0, 2]
    c.plot(t_hw, e_hw, color="tab:red", lw=0.9, label="hardware ‖z_r(t) − z_b(t)‖")
    c.plot(t_hw, e_sim_hw, color="tab:blue", lw=0.9, label="simulation of that run")
    c.set_xlabel("t [s]")
    c.set_ylabel("$\\|e\\|$ [m]")
    c.grid(True, alpha=0.3)
    c.legend(fontsize=8)
    c.set_title(
        f"the real run in time: h = {EXP2_HW_H_S:g} s, {n_hw} steps, k = {EXP2_HW_K:g}, m = {EXP2_HW_M:g}",
        fontsize=9,
    )
    fig.suptitle(
        f"Experiment 2 (thesis Fig 3.1): logo, ℓ = {EXP2_L_M:g} m; simulation k = {EXP2_K:g}, m = {EXP2_M:g},"
        f" h = {EXP2_H_S:g} s; {INTEGRATOR_PROSE[integrator]}"
    )
    pl.save(fig, out_dir / "exp2_logo.png")
    try:
        km = control.admissible_km(limits[0], limits[1], EXP2_L_M, float(traj.speed_max))
        km_note = f"admissible m k = {km:g}"
    except TrackingError as exc:
        km_note = str(exc)

    def dev_stats(d: np.ndarray) -> Dict[str, float]:
        return {"mean": float(d.mean()), "max": float(d.max())}

    def err_stats(e: np.ndarray) -> Dict[str, float]:
        return {"rms": float(np.sqrt(np.mean(e**2))), "max": float(e.max()), "final": float(e[-1])}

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
            "integrator": integrator,
        },
        "summary": _summary(res),
        "summary_clipped": _summary(res_clip),
        "check_2_18": km_note,
        "path_deviation": {
            "simulation": dev_stats(dev_sim),
            "simulation_clipped": dev_stats(dev_clip),
            "hardware": dev_stats(dev_hw),
        },
        "hardware_run": {
            "h": EXP2_HW_H_S,
            "rate_hz": 1.0 / EXP2_HW_H_S,
            "samples": n_hw,
            "duration_s": (n_hw - 1) * EXP2_HW_H_S,
            "speed": float(traj_hw.speed_max),
            "k": EXP2_HW_K,
            "m": EXP2_HW_M,
            "hardware_error": err_stats(e_hw),
            "simulation_error": err_stats(e_sim_hw),
            "simulation_summary": _summary(res_hw),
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


# ------------------------------------------------------------------------------------------------
def experiment_6_run(
    trials: int = EXP6_TRIALS,
    seed: int = SEED,
    progress: Optional[Callable[[int], None]] = None,
    traj: Any = None,
    integrator: str = INTEGRATOR,
) -> SimResult:
    """The Experiment 6 run: intermittent feedback (4.6)/(4.7) on the circle resampled at h = 0.005 s."""
    traj = trajmod.load("circle") if traj is None else traj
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
        integrator=integrator,
    )


def experiment_6(
    out_dir: Path,
    trials: int = EXP6_TRIALS,
    seed: int = SEED,
    quiet: bool = False,
    thesis_data: Optional[PathLike] = None,
    integrator: str = INTEGRATOR,
) -> Dict[str, Any]:
    """Experiment 6, intermittent feedback on the circle.

    Writes ``exp6_error.png`` (thesis Fig 4.2: ‖e‖ with e_upper (4.14) and ε) and
    ``exp6_triggers.png`` (thesis Fig 4.3: the trigger instants and inter-trigger times).
    """
    traj = _trajectory("circle", thesis_data)
    steps = int(traj.duration / EXP6_H_S + 1e-9) + 1
    with Progress(steps, "experiment 6", quiet=quiet) as bar:
        res = experiment_6_run(
            trials, seed, progress=lambda _s: bar.update(), traj=traj, integrator=integrator
        )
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
        "Experiment 6 (thesis Fig 4.2): intermittent feedback, ε = 0.2, n̄ = 0.1 (v_r, w_r), p = 0.25;"
        f" {INTEGRATOR_PROSE[integrator]}",
        fontsize=10,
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
    fig.suptitle(f"Experiment 6 (thesis Fig 4.3): communication instants ({_source(thesis_data)} circle)")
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
            "integrator": integrator,
            "trajectory": _source(thesis_data),
        },
        "summary": d,
        "triggers_per_lap": [int(n) for n in res.trigger.sum(axis=1)],
        "thesis_code_triggers": EXP6_THESIS_CODE_TRIGGERS,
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
def exp7_initial_offsets(traj: Any, rows: int, e0: float = EXP7_E0_M) -> np.ndarray:
    """Experiment 7's initial error: the base point ``e0`` to the left of the lane at the start.

    Returns:
        ``(rows, 2)`` base-point displacements [m], for ``simulate(start_offsets=...)``.
    """
    v0 = np.asarray(traj.velocity()[0], dtype=float)
    th0 = math.atan2(v0[1], v0[0])
    normal = np.array([-math.sin(th0), math.cos(th0)])
    return np.tile(e0 * normal, (rows, 1))


def max_error_after_t_n(res: SimResult, needed: int) -> List[Optional[float]]:
    """Per trial, the largest ‖e(t)‖ for ``t ≥ t_N`` (Lemma 9), ``N`` = ``needed`` [m].

    ``t_N`` is the trial's ``N``-th trigger after ``t_0`` (``t_0`` when ``N = 0``); ``None``
    for a trial that never reached it.
    """
    out: List[Optional[float]] = []
    for i in range(res.e_norm.shape[0]):
        steps = np.nonzero(res.trigger[i])[0]
        out.append(float(res.e_norm[i, steps[needed]:].max()) if len(steps) > needed else None)
    return out


def _min_margin_between_triggers(res: SimResult) -> Optional[float]:
    """Smallest ``bound − ‖e‖`` over the samples that are not trigger instants [m] (None: no bound)."""
    if res.bound is None or not bool(res.bound_valid.any()):
        return None
    rows = res.bound_valid
    gap = (res.bound - res.e_norm)[rows][~res.trigger[rows]]
    return float(gap.min()) if gap.size else None


def experiment_7_run(
    eps: float,
    n_v_bar: float,
    n_w_bar: float,
    trials: int = EXP7_TRIALS,
    seed: int = SEED,
    traj: Any = None,
    integrator: str = INTEGRATOR,
    p: float = EXP7_P,
    e0: float = EXP7_E0_M,
    label: Optional[str] = None,
) -> SimResult:
    """One Experiment 7 level: intermittent feedback (4.6)/(4.7), policy (4.18)/(4.22), lane change.

    Args:
        eps: ε [m].
        n_v_bar: n̄_v [m/s] of a noise uniform in ±n̄_v each step (3.1).
        n_w_bar: n̄_w [rad/s], likewise.
        trials: trials.
        seed: seed.
        traj: the lane change (default the shipped one).
        integrator: see :data:`INTEGRATOR`.
        p: margin of (4.16).
        e0: initial lateral offset [m] (:func:`exp7_initial_offsets`).
        label: the group's label.
    """
    traj = trajmod.load("lane_change") if traj is None else traj
    return simulate(
        traj,
        "intermittent",
        l=EXP7_L_M,
        noise=NoiseModel(a=n_v_bar, b=n_w_bar, relative_to="absolute"),
        epsilon=eps,
        p=p,
        trials=trials,
        seed=seed,
        group_labels=None if label is None else [label],
        integrator=integrator,
        start_offsets=exp7_initial_offsets(traj, trials, e0),
    )


def experiment_7(
    out_dir: Path,
    trials: int = EXP7_TRIALS,
    seed: int = SEED,
    quiet: bool = False,
    thesis_data: Optional[PathLike] = None,
    integrator: str = INTEGRATOR,
    levels: Sequence[Tuple[float, float, float]] = EXP7_LEVELS,
) -> Dict[str, Any]:
    """Experiment 7, intermittent lane change (4.6)/(4.7), 4 noise levels: Fig 4.4 (``exp7_lane_change.png``).

    Per level (``levels``: (ε [m], n̄_v [m/s], n̄_w [rad/s]), default the thesis' code's) the
    communications per run, the largest error after Lemma 9's ``t_N`` against ε and the
    crossings of e_upper (4.14).
    """
    traj = _trajectory("lane_change", thesis_data)
    runs = []
    with Progress(len(levels), "experiment 7", quiet=quiet) as bar:
        for i, (eps, nv, nw) in enumerate(levels):
            label = f"level {i + 1}: n̄ = ({nv:g} m/s, {nw:g} rad/s), ε = {eps:g} m"
            runs.append(
                experiment_7_run(eps, nv, nw, trials, seed + i, traj=traj, integrator=integrator, label=label)
            )
            bar.update()
    G = len(runs)
    fig, ax = pl.figure(2, G, (4.2 * G, 7.5))
    out_levels = []
    for gi, res in enumerate(runs):
        eps, nv, nw = levels[gi]
        comm = res.trigger.sum(axis=1)
        needed = int(res.extra["triggers_needed"][0])
        after = max_error_after_t_n(res, needed)
        reached = [a for a in after if a is not None]
        pl.plot_paths(ax[0, gi], res, 0, color=LEVEL_COLORS[gi], equal=False)
        ax[0, gi].set_title(res.group_labels[0], fontsize=9)
        pl.plot_error(ax[1, gi], res, 0, color=LEVEL_COLORS[gi], epsilon=eps, triggers=True)
        ax[1, gi].set_title(
            f"communications per run: {comm.min()}–{comm.max()} (mean {comm.mean():.1f})", fontsize=9
        )
        ax[1, gi].legend(fontsize=7)
        d = _summary(res)[0]
        d.update(
            {
                "epsilon": eps,
                "n_v_bar": nv,
                "n_w_bar": nw,
                "communications_mean": float(comm.mean()),
                "communications_min": int(comm.min()),
                "communications_max": int(comm.max()),
                "steps": res.steps,
                "triggers_needed_lemma_9": needed,
                "trials_reaching_t_N": len(reached),
                "max_error_after_t_N": max(reached) if reached else None,
                "below_epsilon_after_t_N": bool(reached) and max(reached) <= eps,
                # smallest e_upper (4.14) − ‖e‖ between triggers (at a trigger the bound restarts at ‖e‖)
                "min_margin_4_14": _min_margin_between_triggers(res),
            }
        )
        out_levels.append(d)
    fig.suptitle(
        f"Experiment 7 (thesis Fig 4.4): intermittent lane change ({_source(thesis_data)}),"
        f" ℓ = {EXP7_L_M:g} m, p = {EXP7_P:g}, e(0) = {EXP7_E0_M:g} m, {trials} trials per level;"
        f" {INTEGRATOR_PROSE[integrator]}",
        fontsize=10,
    )
    pl.save(fig, out_dir / "exp7_lane_change.png")
    comm_mean = [d["communications_mean"] for d in out_levels]
    # the thesis' observation: at equal ε more noise needs more communications
    same_eps = [
        (a, b) for a in range(G) for b in range(G)
        if levels[a][0] == levels[b][0] and levels[a][1:] < levels[b][1:]
    ]
    return {
        "experiment": 7,
        "figures": ["exp7_lane_change.png"],
        "params": {
            "l": EXP7_L_M,
            "p": EXP7_P,
            "e0": EXP7_E0_M,
            "levels": [list(lv) for lv in levels],
            "levels_fields": ["epsilon [m]", "n_v_bar [m/s]", "n_w_bar [rad/s]"],
            "noise": "uniform in ±n̄ each step, absolute",
            "trials_per_level": trials,
            "seed": seed,
            "h": runs[0].params["h"],
            "integrator": integrator,
            "trajectory": _source(thesis_data),
        },
        "levels": out_levels,
        "communications_per_level": comm_mean,
        "fewer_at_low_noise": bool(same_eps) and all(comm_mean[a] < comm_mean[b] for a, b in same_eps),
        "fewest_at_lowest_noise": bool(comm_mean[0] == min(comm_mean)),
    }


# ------------------------------------------------------------------------------------------------
def headline(n: int, metrics: Dict[str, Any]) -> str:
    """One line with the experiment's main figures, beside the thesis code's where known."""
    if "skipped" in metrics:
        return ""
    if n == 1:
        return "; ".join(
            f"case {i + 1}: max |e - (2.10)| = {c['max_abs_sim_minus_2_10']:.2g} m"
            for i, c in enumerate(metrics["cases"])
        )
    if n == 2:
        hw = metrics["hardware_run"]
        e, es = hw["hardware_error"], hw["simulation_error"]
        return (
            f"real run, {hw['samples']} steps of {hw['h']:g} s: hardware error RMS {100 * e['rms']:.2f} cm,"
            f" max {100 * e['max']:.2f} cm, final {100 * e['final']:.2f} cm (simulated run: RMS"
            f" {100 * es['rms']:.2f} cm, max {100 * es['max']:.2f} cm)"
        )
    if n == 3:
        c, t = metrics["summary"], metrics["text"]["summary"]
        return (
            f"code's parameters: RMS {c['rms']:.3g} m, max {c['max']:.3g} m, final {c['final']:.3g} m; "
            f"text's: RMS {t['rms']:.3g} m, max {t['max']:.3g} m, final {t['final']:.3g} m"
        )
    if n == 4:
        mm = metrics["mean_max"]
        code = metrics["thesis_code_mean_max_levels_2_4"]
        return (
            f"{metrics['params']['e0']}: mean per-trial max ‖e‖ levels 1-4 = "
            + " / ".join(f"{v:.3f}" for v in mm)
            + " m (thesis code, levels 2-4: "
            + " / ".join(f"{v:.2f}" for v in code)
            + " m)"
        )
    if n == 6:
        tr = metrics["triggers_per_lap"]
        return (
            f"triggers per lap: trial 1 {tr[0]}, min {min(tr)}, max {max(tr)} over {len(tr)} trials"
            f" (thesis code: {metrics['thesis_code_triggers']})"
        )
    if n == 7:
        lv = metrics["levels"]
        return (
            "communications per run, levels 1-4: "
            + " / ".join(f"{d['communications_mean']:.1f}" for d in lv)
            + "; max ‖e‖ after t_N vs ε: "
            + " / ".join(
                f"{d['max_error_after_t_N']:.3f} < {d['epsilon']:g}" if d["below_epsilon_after_t_N"]
                else f"{d['max_error_after_t_N']} vs {d['epsilon']:g} (NOT below)"
                for d in lv
            )
            + " m; (4.14) crossings: "
            + " / ".join(str(d["bound_crossings"]) for d in lv)
        )
    return ""


def run(
    which: Sequence[int],
    out_dir: PathLike,
    logo: Optional[PathLike] = None,
    hardware: Optional[PathLike] = None,
    trials: Optional[int] = None,
    seed: int = SEED,
    quiet: bool = False,
    log: Optional[Callable[[str], None]] = None,
    thesis_data: Optional[PathLike] = None,
    integrator: str = INTEGRATOR,
    e0_zero: bool = False,
) -> Dict[int, Dict[str, Any]]:
    """Run experiments, write their PNGs and ``expN.json`` under ``out_dir``.

    Args:
        which: experiment numbers (subset of :data:`EXPERIMENTS`).
        out_dir: output directory (created).
        logo: the thesis' ``logo.csv`` (Experiment 2; default from ``thesis_data``).
        hardware: the thesis' ``hardware_results.csv`` (Experiment 2; default from ``thesis_data``).
        trials: Monte Carlo trials per level (default: each experiment's constant).
        seed: seed.
        quiet: no progress bar.
        log: called with one line per experiment (and one naming the integrator and trajectories).
        thesis_data: a folder in the thesis-data layout: run on the thesis' own trajectories.
        integrator: default :data:`INTEGRATOR`, the thesis' own update.
        e0_zero: Experiment 4 with e(0) = 0 instead of the random initial offset.

    Returns:
        The metrics per experiment.
    """
    require(integrator in INTEGRATOR_PROSE, "--integrator",
            f"must be one of {', '.join(INTEGRATOR_PROSE)}, got {integrator!r}")
    if thesis_data is not None:
        require(Path(thesis_data).is_dir(), "--thesis-data", f"{thesis_data}: no such directory")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if log is not None:
        log(f"integrator: {integrator}, {INTEGRATOR_PROSE[integrator]}; trajectories: {_source(thesis_data)}")
    results: Dict[int, Dict[str, Any]] = {}
    for n in which:
        require(n in EXPERIMENTS, "experiment", f"must be one of {EXPERIMENTS}, got {n}")
        kw: Dict[str, Any] = {"quiet": quiet, "thesis_data": thesis_data, "integrator": integrator}
        if n in (3, 4, 6, 7):
            kw["seed"] = seed
            if trials is not None:
                kw["trials"] = trials
        if n == 4:
            kw["e0_zero"] = e0_zero
        if n == 1:
            metrics = experiment_1(out, **kw)
        elif n == 2:
            metrics = experiment_2(out, logo=logo, hardware=hardware, **kw)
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
                line = headline(n, metrics)
                if line:
                    log(f"experiment {n}: {line}")
    return results
