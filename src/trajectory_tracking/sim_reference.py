"""The sampled reference of the offline simulator (:func:`trajectory_tracking.simulation.simulate`).

The reference is sampled at step ``h`` (its own sample period, or ``dt`` after resampling) and
its velocity is the forward difference ``ż_r[t] = (z_r[t+1] − z_r[t]) / h`` (zero at the last
sample, :meth:`Trajectory.velocity`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from trajectory_tracking.errors import require

__all__ = ["UNIFORM_TOL", "Reference", "make_reference", "reference_heading"]

UNIFORM_TOL = 1e-6
"""Relative spread of the sample periods [-] under which a trajectory counts as uniformly sampled."""
_TINY = 1e-12

FloatArray = np.ndarray


@dataclass(frozen=True)
class Reference:
    """A sampled reference ready for simulation.

    Attributes:
        t: sample times [s], shape ``(N,)``, uniform with step ``h``.
        zr: positions ``z_r`` [m], shape ``(N, 2)``.
        zr_dot: forward-difference velocity [m/s], shape ``(N, 2)`` (last row zero).
        v_r: reference speed ``‖ż_r‖`` [m/s], shape ``(N,)``.
        h: sample period [s].
    """

    t: FloatArray
    zr: FloatArray
    zr_dot: FloatArray
    v_r: FloatArray
    h: float


def make_reference(traj: Any, dt: Optional[float] = None) -> Reference:
    """Sample a trajectory for simulation at its own period, or at ``dt`` [s] (resampled).

    Args:
        traj: a :class:`trajectory_tracking.trajectory.Trajectory` (``t``, ``xy``, ``sample(t)``).
        dt: step [s]; ``None`` keeps the trajectory's samples (non-uniform samples, e.g. a
            multi-segment trajectory with a stop gap, are resampled at their median period).

    Returns:
        The :class:`Reference`.
    """
    t = np.asarray(traj.t, dtype=float)
    require(len(t) >= 2, "trajectory", f"needs at least 2 samples, got {len(t)}")
    if dt is not None:
        require(math.isfinite(dt) and dt > 0, "--dt", f"must be > 0, got {dt!r}")
    periods = np.diff(t)
    mean_h = float((t[-1] - t[0]) / (len(t) - 1))
    uniform = bool(np.all(np.abs(periods - mean_h) <= UNIFORM_TOL * mean_h))
    if dt is None and uniform:
        h, src = mean_h, traj
    else:
        h = float(dt) if dt is not None else float(np.median(periods))
        src = traj.resample(h)
    tt = np.asarray(src.t, dtype=float) - float(src.t[0])
    zr = np.array(src.xy, dtype=float)
    # forward difference (z[t+1] - z[t]) / h, zero at the last sample (Trajectory.velocity)
    zr_dot = np.array(src.velocity(), dtype=float)
    return Reference(t=np.asarray(tt, dtype=float), zr=zr, zr_dot=zr_dot,
                     v_r=np.hypot(zr_dot[:, 0], zr_dot[:, 1]), h=h)


def reference_heading(ref: Reference) -> float:
    """Direction [rad] of the reference velocity at the first sample where it is non-zero."""
    nz = np.nonzero(ref.v_r > _TINY)[0]
    i = int(nz[0]) if len(nz) else 0
    return float(math.atan2(ref.zr_dot[i, 1], ref.zr_dot[i, 0]))

