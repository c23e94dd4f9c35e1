"""Pure maths of the hand-drawn trajectory planner (no ROS, no pygame).

The planner window (:mod:`trajectory_tracking.planner_ui`) turns a polyline drawn with the
mouse into a constant-speed, time-parametrized trajectory (arc-length resampling). This module
holds the arena <-> pixel transform, the drawn path's cleaning and resampling, the split of a
loaded trajectory into its segments and the end-of-run summary (RMS, max and final error).
The preview of the velocity bounds (2.15) before sending, the speed cap (2.18) and the gains
in force live in :mod:`trajectory_tracking.planner_bounds`; they are re-exported here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Optional, Sequence, Tuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajectory_tracking.errors import TrajectoryError, require
from trajectory_tracking.planner_bounds import (
    SPEED_EPS,
    BoundPreview,
    Gains,
    max_admissible_speed,
    preview_bounds,
    starting_error,
    step_speed,
)
from trajectory_tracking.trajectory import Trajectory, arc_length_resample

__all__ = [
    "SPEED_EPS",
    "ArenaTransform",
    "BoundPreview",
    "Gains",
    "RunSummary",
    "clean_polyline",
    "max_admissible_speed",
    "path_length",
    "preview_bounds",
    "resample_path",
    "segment_polylines",
    "segment_speed",
    "starting_error",
    "step_speed",
    "summarize_run",
    "yaw_from_quaternion",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ArenaTransform:
    """Affine map between arena (world) metres and window pixels, to scale.

    The arena is the rectangle ``[x_min, x_min + width] x [y_min, y_min + height]`` [m] of the
    ``world`` frame, drawn with ``px_per_m`` pixels per metre and ``margin_px`` pixels of
    border; the pixel ``y`` axis points down, the world ``y`` axis up.

    Attributes:
        width_m: arena width [m], ``> 0``.
        height_m: arena height [m], ``> 0``.
        x_min_m: world ``x`` of the arena's left edge [m].
        y_min_m: world ``y`` of the arena's bottom edge [m].
        px_per_m: scale [px/m], ``> 0``.
        margin_px: border around the arena [px], ``>= 0``.
    """

    width_m: float
    height_m: float
    x_min_m: float
    y_min_m: float
    px_per_m: float
    margin_px: int = 30

    def __post_init__(self) -> None:
        """Validate the fields.

        Raises:
            ParameterError: non-positive sizes or scale.
        """
        for name, value in (("arena_width", self.width_m), ("arena_height", self.height_m),
                            ("px_per_m", self.px_per_m)):
            require(math.isfinite(value) and value > 0, name, f"must be > 0, got {value!r}")
        require(self.margin_px >= 0, "margin_px", f"must be >= 0, got {self.margin_px!r}")

    @classmethod
    def fit(
        cls,
        width_m: float,
        height_m: float,
        x_min_m: float,
        y_min_m: float,
        max_px: Tuple[int, int],
        margin_px: int = 30,
    ) -> ArenaTransform:
        """The largest to-scale transform of the arena fitting ``max_px`` = (width, height) pixels.

        Args:
            width_m: arena width [m].
            height_m: arena height [m].
            x_min_m: world ``x`` of the left edge [m].
            y_min_m: world ``y`` of the bottom edge [m].
            max_px: available drawing area (width, height) [px], margins included.
            margin_px: border [px].

        Returns:
            The transform (same scale on both axes).
        """
        require(width_m > 0 and height_m > 0, "arena", f"size must be > 0, got {width_m!r} x {height_m!r}")
        avail_w = max_px[0] - 2 * margin_px
        avail_h = max_px[1] - 2 * margin_px
        require(avail_w > 0 and avail_h > 0, "max_px", f"too small for margin {margin_px}: {max_px!r}")
        scale = min(avail_w / width_m, avail_h / height_m)
        return cls(width_m, height_m, x_min_m, y_min_m, scale, margin_px)

    @property
    def size_px(self) -> Tuple[int, int]:
        """Pixel size (width, height) of the arena with its margins."""
        return (
            math.ceil(self.width_m * self.px_per_m) + 2 * self.margin_px,
            math.ceil(self.height_m * self.px_per_m) + 2 * self.margin_px,
        )

    def to_pixel(self, xy: ArrayLike) -> FloatArray:
        """World metres to window pixels.

        Args:
            xy: points [m], shape ``(..., 2)``.

        Returns:
            Pixel coordinates (float), shape ``(..., 2)``.
        """
        p = np.asarray(xy, dtype=float)
        px = self.margin_px + (p[..., 0] - self.x_min_m) * self.px_per_m
        py = self.margin_px + (self.y_min_m + self.height_m - p[..., 1]) * self.px_per_m
        return np.stack([px, py], axis=-1)

    def to_world(self, px: ArrayLike) -> FloatArray:
        """Window pixels to world metres (inverse of :meth:`to_pixel`).

        Args:
            px: pixel coordinates, shape ``(..., 2)``.

        Returns:
            Points [m], shape ``(..., 2)``.
        """
        q = np.asarray(px, dtype=float)
        x = self.x_min_m + (q[..., 0] - self.margin_px) / self.px_per_m
        y = self.y_min_m + self.height_m - (q[..., 1] - self.margin_px) / self.px_per_m
        return np.stack([x, y], axis=-1)

    def contains(self, xy: ArrayLike) -> bool:
        """Whether every point lies inside the arena (edges included).

        Args:
            xy: points [m], shape ``(..., 2)``.

        Returns:
            ``True`` when all points are inside.
        """
        p = np.asarray(xy, dtype=float).reshape(-1, 2)
        return bool(
            np.all(p[:, 0] >= self.x_min_m - 1e-12)
            and np.all(p[:, 0] <= self.x_min_m + self.width_m + 1e-12)
            and np.all(p[:, 1] >= self.y_min_m - 1e-12)
            and np.all(p[:, 1] <= self.y_min_m + self.height_m + 1e-12)
        )

    def clip(self, xy: ArrayLike) -> FloatArray:
        """Clip points to the arena rectangle.

        Args:
            xy: points [m], shape ``(..., 2)``.

        Returns:
            The clipped points, shape ``(..., 2)``.
        """
        p = np.asarray(xy, dtype=float)
        lo = np.array([self.x_min_m, self.y_min_m])
        hi = lo + np.array([self.width_m, self.height_m])
        return np.clip(p, lo, hi)


def clean_polyline(points_xy: ArrayLike, min_step_m: float = 1e-3) -> FloatArray:
    """Drop points closer than ``min_step_m`` to the previously kept one (mouse jitter, repeats).

    Args:
        points_xy: polyline [m], shape ``(N, 2)``.
        min_step_m: smallest kept spacing [m], ``>= 0``.

    Returns:
        The kept points, shape ``(M, 2)``, ``M <= N`` (the first point is always kept).
    """
    require(math.isfinite(min_step_m) and min_step_m >= 0, "min_step_m", f"must be >= 0, got {min_step_m!r}")
    p = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    if len(p) == 0:
        return p
    require(bool(np.all(np.isfinite(p))), "points_xy", "must be finite")
    kept = [p[0]]
    for q in p[1:]:
        if float(np.hypot(*(q - kept[-1]))) >= min_step_m:
            kept.append(q)
    return np.asarray(kept, dtype=float)


def path_length(points_xy: ArrayLike) -> float:
    """Arc length of a polyline [m].

    Args:
        points_xy: polyline [m], shape ``(N, 2)``.

    Returns:
        Sum of the segment lengths [m] (0 for fewer than two points).
    """
    p = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    if len(p) < 2:
        return 0.0
    return float(np.sum(np.hypot(*np.diff(p, axis=0).T)))


def resample_path(
    points_xy: ArrayLike, speed_mps: float, ds_m: float, min_length_m: float = 0.05
) -> Trajectory:
    """Constant-speed trajectory along a drawn polyline (arc-length resampling).

    The polyline is cleaned (:func:`clean_polyline`), then resampled every ``ds_m`` of arc
    length and timed at ``speed_mps`` (:func:`trajectory_tracking.trajectory.arc_length_resample`),
    so consecutive samples are ``ds_m / speed_mps`` seconds apart and the reference speed
    ``v_r`` used in (2.15) is at most ``speed_mps`` (chords are never longer than arcs).

    Args:
        points_xy: the drawn polyline [m], shape ``(N, 2)``.
        speed_mps: reference speed [m/s], ``> 0``.
        ds_m: arc-length spacing of the samples [m], ``> 0``.
        min_length_m: shortest accepted path [m].

    Returns:
        The trajectory, times from 0.

    Raises:
        TrajectoryError: the path is shorter than ``min_length_m``.
        ParameterError: bad speed or spacing.
    """
    require(math.isfinite(speed_mps) and speed_mps > 0, "speed", f"must be > 0, got {speed_mps!r}")
    require(math.isfinite(ds_m) and ds_m > 0, "ds", f"must be > 0, got {ds_m!r}")
    p = clean_polyline(points_xy, min_step_m=1e-6)
    length = path_length(p)
    if len(p) < 2 or length < min_length_m:
        raise TrajectoryError(
            f"drawn path: {length * 100:.1f} cm long, need at least {min_length_m * 100:.0f} cm"
        )
    return arc_length_resample(p, speed_mps, ds_m)


@dataclass(frozen=True)
class RunSummary:
    """End-of-run figures.

    Attributes:
        rms: RMS tracking error [m].
        max: largest tracking error [m].
        final: last tracking error [m].
        transmissions: pose samples delivered to the executor during the run.
        duration: run time [s].
    """

    rms: float
    max: float
    final: float
    transmissions: int
    duration: float

    def lines(self) -> List[str]:
        """Human-readable lines for the window."""
        return [
            f"RMS error    {self.rms * 100:6.2f} cm",
            f"max error    {self.max * 100:6.2f} cm",
            f"final error  {self.final * 100:6.2f} cm",
            f"transmissions {self.transmissions:5d}",
            f"duration     {self.duration:6.1f} s",
        ]


def summarize_run(
    t: Sequence[float], e_norm: Sequence[float], transmissions: int, t_start: Optional[float] = None
) -> RunSummary:
    """RMS (time-weighted), max and final error of a run from its error samples.

    The RMS is ``sqrt(∫ ‖e‖² dt / T)`` with the trapezoid rule when the samples are irregular
    (status messages may be dropped); with a single sample it is that sample.

    Args:
        t: sample times [s], non-decreasing.
        e_norm: ``‖e‖`` at those times [m].
        transmissions: samples delivered during the run.
        t_start: start time [s] for the duration (default the first sample's time).

    Returns:
        The summary.

    Raises:
        ParameterError: no samples, or mismatched lengths.
    """
    ta = np.asarray(t, dtype=float)
    ea = np.asarray(e_norm, dtype=float)
    require(ta.shape == ea.shape and ta.ndim == 1, "e_norm", "t and e_norm must be 1-D of equal length")
    require(len(ea) > 0, "e_norm", "no error samples")
    good = np.isfinite(ea) & np.isfinite(ta)
    ta = ta[good]
    ea = ea[good]
    require(len(ea) > 0, "e_norm", "no finite error samples")
    span = float(ta[-1] - ta[0])
    if len(ea) > 1 and span > 0:
        rms = math.sqrt(float(np.sum(0.5 * (ea[1:] ** 2 + ea[:-1] ** 2) * np.diff(ta))) / span)
    else:
        rms = float(np.sqrt(np.mean(ea**2)))
    t0 = float(ta[0]) if t_start is None else t_start
    return RunSummary(rms, float(np.max(ea)), float(ea[-1]), int(transmissions), float(ta[-1] - t0))


def segment_polylines(traj: Trajectory) -> List[Trajectory]:
    """Split a (multi-segment) trajectory into one single-segment trajectory per segment, timed from 0.

    Args:
        traj: a trajectory with its ``segment`` labels.

    Returns:
        The segments in order (one for a single-segment trajectory).
    """
    out: List[Trajectory] = []
    for part in traj.segments():
        if len(part) >= 2:
            out.append(Trajectory.from_arrays(part.t - part.t[0], part.xy, None, source=part.source))
    return out


def segment_speed(traj: Trajectory) -> float:
    """Typical speed of a (segment of a) trajectory: arc length over duration [m/s].

    Args:
        traj: the trajectory.

    Returns:
        Mean speed [m/s] (0 if its duration is 0).
    """
    t = np.asarray(traj.t, dtype=float)
    dur = float(t[-1] - t[0])
    return path_length(traj.xy) / dur if dur > 0 else 0.0


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Heading (yaw about ``z``) of a unit quaternion [rad], in ``(-π, π]``.

    Args:
        x: quaternion ``x``.
        y: quaternion ``y``.
        z: quaternion ``z``.
        w: quaternion ``w``.

    Returns:
        The yaw [rad].
    """
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
