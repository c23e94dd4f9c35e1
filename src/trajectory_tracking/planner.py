"""Pure maths of the hand-drawn trajectory planner (no ROS, no pygame).

The planner window (:mod:`trajectory_tracking.planner_ui`) turns a polyline drawn with the
mouse into a constant-speed, time-parametrized trajectory (arc-length resampling) and, before
it is sent, previews the velocity bounds (2.15) of the continuous law (2.7) with the gains
``k``, ``m`` in force and the robot's *actual* starting error ``‖e(0)‖ = ‖z_r(0) − z_b(0)‖``.
The speed the user picks is capped where those bounds would exceed the robot's limits,
the per-trajectory form of (2.18). This module also holds the arena <-> pixel transform and
the end-of-run summary (RMS, max and final error).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Optional, Sequence, Tuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from trajectory_tracking.control import check_gains, tune_gains, velocity_bounds
from trajectory_tracking.errors import TrackingError, TrajectoryError, require
from trajectory_tracking.model import RobotLimits
from trajectory_tracking.trajectory import Trajectory, arc_length_resample

__all__ = [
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

#: Tolerance used when comparing a speed against its admissible cap [m/s].
SPEED_EPS = 1e-9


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


def starting_error(first_ref_xy: ArrayLike, base_xy: Optional[ArrayLike]) -> float:
    """The starting error ``‖e(0)‖ = ‖z_r(0) − z_b(0)‖`` (2.4).

    Args:
        first_ref_xy: the trajectory's first point [m], shape ``(2,)``.
        base_xy: the robot's current base point [m], shape ``(2,)``; ``None`` when unknown.

    Returns:
        ``‖e(0)‖`` [m]; ``inf`` when the robot's position is unknown (the bound then uses ``m``).
    """
    if base_xy is None:
        return math.inf
    d = np.asarray(first_ref_xy, dtype=float) - np.asarray(base_xy, dtype=float)
    return float(np.hypot(d[0], d[1]))


@dataclass(frozen=True)
class BoundPreview:
    """Predicted command bounds of a trajectory before it is sent (2.15).

    Attributes:
        speed: reference speed ``v_r`` [m/s].
        e0: starting error ``‖e(0)‖`` [m] (``inf`` if the robot's position is unknown).
        v_bound: ``v_r + k min(m, ‖e(0)‖)`` [m/s] (2.15).
        w_bound: ``w_r + k min(m, ‖e(0)‖) / l`` [rad/s] (2.15).
        v_max: the robot's limit [m/s].
        w_max: the robot's limit [rad/s].
        speed_cap: the largest admissible speed [m/s] (may be ``<= 0``).
        ok: both bounds within the limits.
        reason: why not (empty when ``ok``).
    """

    speed: float
    e0: float
    v_bound: float
    w_bound: float
    v_max: float
    w_max: float
    speed_cap: float
    ok: bool
    reason: str


def max_admissible_speed(e0: float, k: float, m: float, limits: RobotLimits) -> float:
    """Largest reference speed whose (2.15) bounds stay within the limits.

    With ``‖e(t)‖`` non-increasing under (2.9) (Lemma 2, (2.10)), the bounds (2.15) are largest at
    ``t = 0``: ``v_r + k min(m, ‖e(0)‖) ≤ v_max`` and ``(v_r + k min(m, ‖e(0)‖)) / l ≤ w_max``,
    i.e. ``v_r ≤ min(v_max, l w_max) − k min(m, ‖e(0)‖)``, the per-trajectory form of (2.18)
    (which uses the worst case ``‖e‖ ≥ m``).

    Args:
        e0: starting error [m], ``>= 0`` (``inf`` allowed: the saturated worst case).
        k: gain [1/s].
        m: saturation radius [m].
        limits: the robot's limits.

    Returns:
        The cap [m/s]; ``<= 0`` means no speed is admissible (the feedback alone saturates).
    """
    check_gains(k, m)
    require(e0 >= 0, "e0", f"must be >= 0, got {e0!r}")
    return min(limits.v_max, limits.l * limits.w_max) - k * min(m, e0)  # (2.15), (2.18)


def preview_bounds(speed: float, e0: float, k: float, m: float, limits: RobotLimits) -> BoundPreview:
    """Bounds (2.15) on ``|v|`` and ``|w|`` for a trajectory at ``speed`` from error ``e0``.

    Args:
        speed: reference speed ``v_r`` [m/s], ``>= 0``.
        e0: starting error [m] (``inf``: unknown, the saturated worst case ``m``).
        k: gain [1/s].
        m: saturation radius [m].
        limits: the robot's limits.

    Returns:
        The preview, with ``reason`` naming the violated limit and the cap.

    Raises:
        ParameterError: ``speed`` or ``e0`` NaN or negative, or bad gains.
    """
    require(speed >= 0, "speed", f"must be >= 0, got {speed!r}")
    require(e0 >= 0, "e0", f"must be >= 0, got {e0!r}")
    vb, wb = velocity_bounds(speed, min(e0, m), k, m, limits.l)  # (2.15)
    vb = float(vb)
    wb = float(wb)
    cap = max_admissible_speed(e0, k, m, limits)
    reasons: List[str] = []
    e0_txt = "unknown" if math.isinf(e0) else f"{e0 * 100:.1f} cm"
    if vb > limits.v_max + SPEED_EPS:
        reasons.append(f"|v| bound {vb:.3f} > v_max {limits.v_max:.2f} m/s")
    if wb > limits.w_max + SPEED_EPS:
        reasons.append(f"|w| bound {wb:.2f} > w_max {limits.w_max:.2f} rad/s")
    if reasons:
        if cap > 0:
            tail = f"max speed {cap:.3f} m/s"
        else:
            tail = f"no speed works: k min(m, e0) = {k * min(m, e0):.3f} m/s uses the whole budget"
        reason = "; ".join(reasons) + f" (2.15) at e0 = {e0_txt}: {tail}"
    else:
        reason = ""
    return BoundPreview(speed, e0, vb, wb, limits.v_max, limits.w_max, cap, not reasons, reason)


@dataclass(frozen=True)
class Gains:
    """The gains ``k``, ``m`` of (2.8) the executor will use, fixed or tuned per trajectory by (2.18).

    When both are given they are used as they are. When either is missing the executor tunes it
    with :func:`trajectory_tracking.control.tune_gains` from the trajectory's largest speed, and
    so does the preview here (same rule, same ``margin``).

    Attributes:
        k: gain [1/s] or ``None`` (tuned).
        m: saturation radius [m] or ``None`` (tuned).
        margin: fraction of the admissible ``m k`` used when tuning (2.18).
    """

    k: Optional[float] = None
    m: Optional[float] = None
    margin: float = 0.9

    def __post_init__(self) -> None:
        """Validate the given gains and the margin.

        Raises:
            ParameterError: ``k`` given and not ``> 0``, ``m`` given and not ``>= 0``, or ``margin``
                not in ``(0, 1]`` (NaN included).
        """
        check_gains(1.0 if self.k is None else self.k, 0.0 if self.m is None else self.m)
        require(math.isfinite(self.margin) and 0.0 < self.margin <= 1.0, "margin",
                f"must be in (0, 1], got {self.margin!r}")

    @property
    def fixed(self) -> bool:
        """Whether both gains are given."""
        return self.k is not None and self.m is not None

    def resolve(self, v_r_max: float, limits: RobotLimits) -> Tuple[float, float]:
        """The ``(k, m)`` in force for a trajectory of largest speed ``v_r_max`` (2.18).

        Args:
            v_r_max: largest reference speed [m/s].
            limits: the robot's limits.

        Returns:
            ``(k, m)``.

        Raises:
            TrajectoryTooFastError: tuning impossible (``v_r_max >= min(v_max, l w_max)``).
        """
        if self.k is not None and self.m is not None:
            check_gains(self.k, self.m)
            return float(self.k), float(self.m)
        return tune_gains(limits, v_r_max, m=self.m, k=self.k, margin=self.margin)  # (2.18)

    def speed_cap(self, e0: float, limits: RobotLimits) -> float:
        """Largest admissible reference speed from starting error ``e0`` [m/s] ((2.15), (2.18)).

        Fixed gains: :func:`max_admissible_speed`. Tuned gains: ``k m ≤ margin (min(v_max, l w_max)
        − v_r)`` keeps (2.15) inside the limits for every ``v_r < min(v_max, l w_max)``; the cap is
        then that speed less 1 %, since the feedback budget vanishes as ``v_r`` approaches it.

        Args:
            e0: starting error [m].
            limits: the robot's limits.

        Returns:
            The cap [m/s] (``<= 0``: no admissible speed).
        """
        if self.k is not None and self.m is not None:
            return max_admissible_speed(e0, self.k, self.m, limits)
        return 0.99 * min(limits.v_max, limits.l * limits.w_max)  # (2.18)

    def preview(self, speed: float, e0: float, limits: RobotLimits) -> BoundPreview:
        """:func:`preview_bounds` with the gains in force at ``speed`` (2.15).

        Args:
            speed: reference speed [m/s], ``> 0``.
            e0: starting error [m].
            limits: the robot's limits.

        Returns:
            The preview (``ok`` False with a reason when the gains cannot be tuned).
        """
        try:
            k, m = self.resolve(speed, limits)
        except TrackingError as exc:
            cap = self.speed_cap(e0, limits)
            inf = math.inf
            return BoundPreview(speed, e0, inf, inf, limits.v_max, limits.w_max, cap, False, str(exc))
        pv = preview_bounds(speed, e0, k, m, limits)
        if not self.fixed:
            pv = BoundPreview(pv.speed, pv.e0, pv.v_bound, pv.w_bound, pv.v_max, pv.w_max,
                              self.speed_cap(e0, limits), pv.ok, pv.reason)
        return pv


def step_speed(
    speed: float, direction: int, step: float, v_min: float, cap: float
) -> Tuple[float, Optional[str]]:
    """One up/down arrow press on the speed selector, never above the admissible cap.

    Args:
        speed: current speed [m/s].
        direction: ``+1`` (up) or ``-1`` (down).
        step: increment [m/s], ``> 0``.
        v_min: smallest selectable speed [m/s], ``> 0``.
        cap: admissible cap from :func:`max_admissible_speed` [m/s].

    Returns:
        ``(new_speed, reason)``: ``reason`` says why the press was refused or limited (else ``None``).

    Raises:
        ParameterError: ``step`` or ``v_min`` not finite and ``> 0``, ``speed`` NaN or negative, ``cap`` NaN.
    """
    require(math.isfinite(step) and step > 0, "speed_step", f"must be > 0, got {step!r}")
    require(math.isfinite(speed) and speed >= 0, "speed", f"must be >= 0, got {speed!r}")
    require(math.isfinite(v_min) and v_min > 0, "speed_min", f"must be > 0, got {v_min!r}")
    require(not math.isnan(cap), "cap", "must not be NaN")
    # Next point of the step grid in the pressed direction, so presses give round numbers; a speed
    # within 0.1 % of a step of a grid point (e.g. a loaded segment's 0.0699999 m/s) counts as on it.
    if direction > 0:
        target = (math.floor(speed / step + 1e-3) + 1) * step
    else:
        target = (math.ceil(speed / step - 1e-3) - 1) * step
    if direction > 0 and target > cap + SPEED_EPS:
        if speed >= cap - SPEED_EPS:
            return min(speed, max(cap, v_min)), f"speed capped at {cap:.3f} m/s by (2.15)"
        return max(cap, v_min), f"speed capped at {cap:.3f} m/s by (2.15)"
    if target < v_min - SPEED_EPS:
        return v_min, f"minimum speed {v_min:.3f} m/s"
    return target, None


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
