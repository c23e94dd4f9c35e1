"""Experiments 1 and 2: the continuous controller (2.7) on the circle and on the logo.

Readings taken where the thesis leaves a choice:

- Experiment 2 (logo): the thesis simulates the logo at h = 0.08 s (k = 1, m = 0.1, text),
  which needs up to 0.38 m/s, beyond the Burger (and (2.18) has no room), so the figure shows
  it unclipped (compared with the limits) and clipped to the Burger limits. The real run
  (the hardware file) is the thesis' ``charlotte_logo.py``: a loop at h = 0.03 s along the logo
  at 0.05 m/s, k = 2, m = 0.1, the heading from the two rigid bodies (the true heading). Its
  5059 samples are its 5059 steps, so the hardware is compared *in time* with the logo
  resampled by arc length into as many samples (0.0501 m/s; the script's own resampling is
  not recorded), beside a simulation of that run (exact heading, Burger limits).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Dict, Optional

import numpy as np

from trajectory_tracking import control, model
from trajectory_tracking import plotting as pl
from trajectory_tracking import trajectory as trajmod
from trajectory_tracking.errors import ParameterError, TrackingError, require
from trajectory_tracking.experiments.common import (
    EXP2_LOGO_OFFSET_M,
    EXP2_LOGO_SCALE,
    HARDWARE_FILE,
    INTEGRATOR,
    INTEGRATOR_PROSE,
    LEVEL_COLORS,
    THESIS_FILES,
    PathLike,
    _offset_start,
    _source,
    _summary,
    _trajectory,
)
from trajectory_tracking.simulation import simulate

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
# the logo's pixel transform, EXP2_LOGO_SCALE and EXP2_LOGO_OFFSET_M, is in common (thesis_trajectory)
EXP2_HW_H_S = 0.03
"""Step h [s] of the real run's loop (33.3 Hz): one hardware sample per step."""
EXP2_HW_SPEED_MPS = 0.05
"""Nominal speed [m/s] of the real run along the logo."""
EXP2_HW_K = 2.0
"""Gain k [1/s] of the real run."""
EXP2_HW_M = 0.1
"""Saturation radius m [m] of the real run."""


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
