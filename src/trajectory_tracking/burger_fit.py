"""Replay of the thesis' hardware run in robot_sim's engine, and the fit of the Burger model (pure).

The real run (the thesis' hardware run CSV, Experiment 2): the logo resampled at 0.05 m/s into
one sample per step of an h = 0.03 s loop (33.3 Hz), the continuous feedback (2.7) with k = 2,
m = 0.1 on the measured base point and the heading from the two markers (``z_b − z_c``),
ℓ = 0.0469 m. :func:`replay` runs that loop on
:class:`~trajectory_tracking.robot_sim_core.RobotSimCore` (the same robot as the robot_sim
node), kinematic or with the calibrated :class:`~trajectory_tracking.burger_model.BurgerActuator`,
from the real run's first pose: step ``i`` measures the pose at ``t = i h`` (that is sample ``i``)
and then sends the command, which the robot receives at once (a zero-delay link; the model's
dead time stands for the whole chain). Where the recording repeats a sample (the motion capture
had not updated: 262 of its 5059 steps), the replayed loop reuses its previous pose too
(:func:`stale_steps`).

:func:`fit` adjusts the model's dynamic parameters (Nelder–Mead, deterministic) to minimise
the sample-by-sample distance between the replayed and the real base-point path, then picks
the noise bounds that bring the replay's RMS tracking error to the real run's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from trajectory_tracking import control
from trajectory_tracking.burger_model import BurgerActuator, BurgerModelParams
from trajectory_tracking.errors import require
from trajectory_tracking.robot_sim_core import RobotSimCore, make_noise

RUN_H_S = 0.03
"""Loop step of the real run [s] (33.3 Hz)."""
RUN_K = 2.0
"""Gain k [1/s] of the real run."""
RUN_M = 0.1
"""Saturation radius m [m] of the real run."""
RUN_L_M = 0.0469
"""Base-point offset ℓ [m] of the real run."""

FIT_START = BurgerModelParams(dead_time_s=0.05, wheel_tau_s=0.05, wheel_accel_max_radps2=20.0, speed_gain=1.0,
                              turn_gain=1.0, wheel_ratio=1.0, heading_offset_rad=0.054, noise_v_mps=0.002,
                              noise_w_radps=0.02)
"""Where :func:`fit` starts: round values, unit gains, the heading offset of the real run's
straight stretches (0.054 rad); the noise scales of stage 2 multiply its noise bounds."""

FIT_FIELDS = ("dead_time_s", "wheel_tau_s", "wheel_accel_max_radps2", "speed_gain", "wheel_ratio",
              "heading_offset_rad", "turn_gain")
"""The parameters :func:`fit` adjusts (the others are the Burger's data sheet values)."""


@dataclass
class Replay:
    """One replayed run.

    ``zb`` base point at each sample [m] (N, 2), ``theta`` [rad] (N,), ``v``, ``w`` the commands
    sent (N,) [m/s, rad/s].
    """

    zb: np.ndarray
    theta: np.ndarray
    v: np.ndarray
    w: np.ndarray


def start_pose(hw: np.ndarray) -> Tuple[float, float, float]:
    """Base point and heading the replay starts from: sample 0's position, sample 1's heading.

    (Sample 0's heading of the recording is not the robot's: it differs from sample 1's by
    2.8 rad while the robot has not moved yet.)
    """
    require(hw.ndim == 2 and hw.shape[0] >= 2 and hw.shape[1] >= 3, "hardware run",
            f"need (N >= 2, 3) samples, got shape {hw.shape}")
    return float(hw[0, 0]), float(hw[0, 1]), float(hw[1, 2])


def replay(ref_xy: np.ndarray, start: Sequence[float], model: Optional[BurgerModelParams],
           h: float = RUN_H_S, k: float = RUN_K, m: float = RUN_M, l: float = RUN_L_M,  # noqa: E741
           noise: Tuple[float, float] = (0.0, 0.0), seed: int = 0, max_step_s: float = 0.0025,
           noise_f_max_hz: float = 1.0, stale: Optional[np.ndarray] = None) -> Replay:
    """Run the real run's loop on robot_sim's robot (module docstring).

    Args:
        ref_xy: the reference, one sample per step [m], shape ``(N, 2)``.
        start: base point ``(x, y)`` [m] and heading [rad] at ``t = 0``.
        model: the Burger model, or None for the kinematic robot.
        h: loop step [s].
        k: gain [1/s].
        m: saturation radius [m].
        l: base-point offset [m].
        noise: smooth actuation noise bounds ``(n̄_v [m/s], n̄_w [rad/s])`` (3.1).
        seed: noise seed.
        max_step_s: the robot's integration sub-step [s].
        noise_f_max_hz: highest frequency of the smooth noise [Hz].
        stale: per step, True when the loop saw no fresh pose (it then uses the previous
            step's), e.g. :func:`stale_steps` of the real run; None: always fresh.

    Returns:
        The :class:`Replay`.
    """
    zr = np.asarray(ref_xy, dtype=float)
    n = len(zr)
    require(n >= 2 and zr.shape == (n, 2) and bool(np.all(np.isfinite(zr))), "reference",
            f"need finite (N >= 2, 2) points, got shape {zr.shape}")
    zr_dot = np.zeros_like(zr)
    zr_dot[:-1] = np.diff(zr, axis=0) / h
    bx, by, th = (float(c) for c in start)
    rng = np.random.default_rng(seed)
    nv = make_noise("smooth", noise[0], rng, noise_f_max_hz)
    nw = make_noise("smooth", noise[1], rng, noise_f_max_hz)
    core = RobotSimCore(bx - l * math.cos(th), by - l * math.sin(th), th, 0.0,
                        noise_v=nv, noise_w=nw, max_step_s=max_step_s,
                        actuator=None if model is None else BurgerActuator(model))
    out = Replay(np.empty((n, 2)), np.empty(n), np.empty(n), np.empty(n))
    for i in range(n):
        t = i * h
        core.advance(t)
        if stale is None or not stale[i] or i == 0:
            x, y, th = core.pose
            zbx, zby = x + l * math.cos(th), y + l * math.sin(th)  # (2.2)
        v, w = control.continuous_control_xy(th, l, zr_dot[i], zr[i, 0] - zbx, zr[i, 1] - zby, k, m)
        core.command(float(v), float(w), t)
        out.zb[i] = zbx, zby
        out.theta[i] = th
        out.v[i], out.w[i] = core.v_cmd, core.w_cmd
    return out


def stale_steps(hw: np.ndarray) -> np.ndarray:
    """Per sample of a recording, True when its position equals the previous sample's.

    (The loop saw no fresh pose: the motion capture had not updated.)
    """
    out = np.zeros(len(hw), dtype=bool)
    out[1:] = np.all(hw[1:, :2] == hw[:-1, :2], axis=1)
    return out


def error_stats(zb: np.ndarray, ref_xy: np.ndarray) -> Dict[str, float]:
    """Tracking error ``‖z_r − z_b‖`` over the samples: ``rms``, ``max``, ``final`` [m]."""
    e = np.hypot(*(np.asarray(ref_xy)[: len(zb)] - zb).T)
    return {"rms": float(np.sqrt(np.mean(e * e))), "max": float(e.max()), "final": float(e[-1])}


def path_distance(zb: np.ndarray, hw_xy: np.ndarray) -> float:
    """Sample-by-sample RMS distance between two base-point paths of the same timing [m]."""
    d = np.hypot(*(np.asarray(zb) - np.asarray(hw_xy)[: len(zb)]).T)
    return float(np.sqrt(np.mean(d * d)))


def error_autocorrelation(zb: np.ndarray, ref_xy: np.ndarray, lags: Sequence[int]) -> List[float]:
    """Normalised autocorrelation of the error norm (mean removed) at the given lags [samples]."""
    e = np.hypot(*(np.asarray(ref_xy)[: len(zb)] - zb).T)
    e = e - e.mean()
    den = float(np.dot(e, e)) or 1.0
    return [float(np.dot(e[: len(e) - j], e[j:]) / den) for j in lags]


def _params_from(x: np.ndarray, base: BurgerModelParams) -> BurgerModelParams:
    """Fit vector (log scale except the ratios' offsets) to parameters."""
    return replace(base, dead_time_s=float(abs(x[0])), wheel_tau_s=float(abs(x[1])),
                   wheel_accel_max_radps2=float(math.exp(x[2])), speed_gain=float(math.exp(x[3])),
                   wheel_ratio=float(math.exp(x[4])), heading_offset_rad=float(x[5]),
                   turn_gain=float(math.exp(x[6])))


def fit(ref_xy: np.ndarray, hw: np.ndarray, base: Optional[BurgerModelParams] = None,
        max_iter: int = 120, noise_scales: Sequence[float] = (0.0, 0.25, 0.5, 1.0, 2.0, 4.0),
        seed: int = 0, log: Optional[Callable[[str], None]] = None
        ) -> Tuple[BurgerModelParams, Dict[str, float]]:
    """Fit the Burger model to the real run (module docstring).

    Stage 1: Nelder–Mead over :data:`FIT_FIELDS`, noise off, minimising :func:`path_distance`
    (starting from ``base``'s values; the robot's sub-step 0.01 s: its path distance is within
    0.001 mm of robot_sim's 0.0025 s). Stage 2: the noise bounds ``s (n̄_v, n̄_w)`` of ``base`` for
    ``s`` in ``noise_scales`` (seed ``seed``): the one whose RMS error is closest to the real
    run's.

    Args:
        ref_xy: the reference, one sample per step [m].
        hw: the real run, ``(N, 3)``: x, y [m], heading [rad].
        base: starting values and noise bounds to scale (default: :data:`FIT_START`).
        max_iter: Nelder–Mead iterations.
        noise_scales: the noise scales tried.
        seed: noise seed.
        log: progress lines, or None.

    Returns:
        ``(params, info)``: the fitted parameters, and ``path_distance_m`` (noise off, then
        on), ``evaluations``.
    """
    from scipy.optimize import minimize  # imported late: scipy only for the fit

    base = base or FIT_START
    start = start_pose(hw)
    stale = stale_steps(hw)
    hw_xy = hw[:, :2]
    evals = [0]

    def cost(x: np.ndarray) -> float:
        evals[0] += 1
        p = _params_from(x, replace(base, noise_v_mps=0.0, noise_w_radps=0.0))
        return path_distance(replay(ref_xy, start, p, max_step_s=0.01, stale=stale).zb, hw_xy)

    x0 = np.array([base.dead_time_s, base.wheel_tau_s, math.log(base.wheel_accel_max_radps2),
                   math.log(base.speed_gain), math.log(base.wheel_ratio), base.heading_offset_rad,
                   math.log(base.turn_gain)])
    steps = (0.03, 0.05, 0.7, 0.05, 0.05, 0.03, 0.05)
    simplex = np.array([x0] + [x0 + np.eye(len(x0))[i] * s for i, s in enumerate(steps)])
    res = minimize(cost, x0, method="Nelder-Mead",
                   options={"maxiter": max_iter, "initial_simplex": simplex, "xatol": 1e-4, "fatol": 1e-6})
    fitted = _params_from(res.x, base)
    if log:
        log(f"stage 1: path distance {res.fun * 100:.3f} cm after {evals[0]} replays")
    real_rms = error_stats(hw_xy, ref_xy)["rms"]
    best: Tuple[float, BurgerModelParams, float] = (math.inf, fitted, math.nan)
    for s in noise_scales:
        p = replace(fitted, noise_v_mps=s * base.noise_v_mps, noise_w_radps=s * base.noise_w_radps)
        r = replay(ref_xy, start, p, noise=(p.noise_v_mps, p.noise_w_radps), seed=seed, stale=stale)
        gap = abs(error_stats(r.zb, ref_xy)["rms"] - real_rms)
        if log:
            log(f"stage 2: noise scale {s:g}: RMS error gap {gap * 100:.3f} cm")
        if gap < best[0]:
            best = (gap, p, path_distance(r.zb, hw_xy))
    return best[1], {"path_distance_noise_free_m": float(res.fun), "path_distance_m": best[2],
                     "evaluations": float(evals[0])}


def load_run(csv: str, logo: Optional[str] = None) -> Tuple[np.ndarray, np.ndarray]:
    """The real run and its reference: ``(hw (N, 3), ref_xy (N, 2))``.

    Args:
        csv: the thesis' hardware run CSV (rows x [m], y [m], heading [rad]).
        logo: the thesis' logo CSV (pixels); default: ``logo.csv`` beside ``csv``.

    Returns:
        The samples, and the logo resampled at constant speed into one point per sample
        (:func:`trajectory_tracking.experiments.exp12.hardware_reference`).
    """
    from pathlib import Path

    from trajectory_tracking import trajectory as trajmod
    from trajectory_tracking.experiments.common import EXP2_LOGO_OFFSET_M, EXP2_LOGO_SCALE
    from trajectory_tracking.experiments.exp12 import EXP2_H_S, hardware_reference, load_hardware

    hw = load_hardware(csv)
    logo_path = Path(logo) if logo else Path(csv).with_name("logo.csv")
    require(logo_path.is_file(), "--logo", f"{logo_path}: no such file (the thesis' logo.csv)")
    traj = trajmod.import_thesis_csv(logo_path, h=EXP2_H_S, scale=EXP2_LOGO_SCALE, offset=EXP2_LOGO_OFFSET_M)
    ref = np.asarray(hardware_reference(traj, len(hw), RUN_H_S).xy, dtype=float)[: len(hw)]
    return hw, ref


def speed_profile(zb: np.ndarray, h: float = RUN_H_S, window: int = 10) -> np.ndarray:
    """Base-point speed [m/s] over ``window`` samples (the real run's is from its samples alone)."""
    d = np.asarray(zb)[window:] - np.asarray(zb)[:-window]
    return np.hypot(*d.T) / (window * h)


def compare(zb: np.ndarray, ref_xy: np.ndarray, hw: np.ndarray, h: float = RUN_H_S) -> Dict[str, float]:
    """One row of the validation table: a base-point path against the reference and the real run.

    ``rms``, ``max``, ``final`` tracking error [m]; ``path_distance`` [m] to the real path
    (sample by sample); ``acf_1s``, ``acf_5s``: the error's autocorrelation at 1 s and 5 s;
    ``low_freq_share``: share of the error's variance below 0.1 Hz; ``speed_rms_diff``: RMS
    of the difference between its and the real run's base-point speed profiles [m/s].
    """
    row = error_stats(zb, ref_xy)
    row["path_distance"] = path_distance(zb, hw[:, :2])
    lag1, lag5 = round(1.0 / h), round(5.0 / h)
    row["acf_1s"], row["acf_5s"] = error_autocorrelation(zb, ref_xy, (lag1, lag5))
    e = np.hypot(*(np.asarray(ref_xy)[: len(zb)] - zb).T)
    spec = np.abs(np.fft.rfft(e - e.mean())) ** 2
    f = np.fft.rfftfreq(len(e), h)
    row["low_freq_share"] = float(spec[(f > 0) & (f < 0.1)].sum() / max(spec[f > 0].sum(), 1e-30))
    ds = speed_profile(zb, h) - speed_profile(hw[:, :2], h)
    row["speed_rms_diff"] = float(np.sqrt(np.mean(ds * ds)))
    return row


KINEMATIC_NOISE = (0.01, 0.05)
"""robot_sim's default actuation noise bounds (config/robot_sim.yaml) [m/s, rad/s]."""


def validation_paths(ref_xy: np.ndarray, hw: np.ndarray, params: BurgerModelParams, seed: int = 0
                     ) -> Dict[str, np.ndarray]:
    """The base-point paths of the validation [m], ``(N, 2)`` each, by row name.

    ``real``: the recording; ``kinematic`` / ``kinematic_noise``: the kinematic robot noise-free
    and with robot_sim's default noise bounds; ``burger_noise_free`` / ``burger``: the
    calibrated model noise-free and with its fitted noise bounds (seed ``seed``).
    """
    start = start_pose(hw)
    stale = stale_steps(hw)
    noise = (params.noise_v_mps, params.noise_w_radps)
    return {
        "real": hw[:, :2],
        "kinematic": replay(ref_xy, start, None, stale=stale).zb,
        "kinematic_noise": replay(ref_xy, start, None, noise=KINEMATIC_NOISE, seed=seed, stale=stale).zb,
        "burger_noise_free": replay(ref_xy, start, params, stale=stale).zb,
        "burger": replay(ref_xy, start, params, noise=noise, seed=seed, stale=stale).zb,
    }


def validate(ref_xy: np.ndarray, hw: np.ndarray, params: BurgerModelParams, seed: int = 0
             ) -> Dict[str, Dict[str, float]]:
    """The validation table: a :func:`compare` row per path of :func:`validation_paths`."""
    return {name: compare(zb, ref_xy, hw) for name, zb in validation_paths(ref_xy, hw, params, seed).items()}
