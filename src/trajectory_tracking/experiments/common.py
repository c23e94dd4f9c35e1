"""What the experiments share: seed, integrator, the thesis' data, JSON and plotting helpers."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np

from trajectory_tracking import trajectory as trajmod
from trajectory_tracking.errors import require
from trajectory_tracking.simulation import SimResult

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
EXP2_LOGO_SCALE = 1.5 / 1000
"""Pixels to metres (the transform given with the thesis' logo data; Experiment 2)."""
EXP2_LOGO_OFFSET_M = (-1.5 / 2 * 1.1, -1.5 / 2 * 0.96)
"""Offset added after scaling [m] (given with the thesis' logo data)."""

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


def _tube(ax: Any, zr: np.ndarray, radius: np.ndarray, color: str = "tab:red", label: str = "") -> None:
    """Draw the tube ``{z : ‖z − z_r(t)‖ ≤ radius(t)}`` as discs along the reference."""
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle

    step = max(1, len(zr) // 150)
    discs = [Circle((float(zr[i, 0]), float(zr[i, 1])), float(radius[i])) for i in range(0, len(zr), step)]
    ax.add_collection(PatchCollection(discs, facecolor=color, edgecolor="none", alpha=0.08))
    ax.plot([], [], color=color, alpha=0.3, lw=6, label=label)
