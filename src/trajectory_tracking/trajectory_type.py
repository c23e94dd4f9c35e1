"""The :class:`Trajectory` type: a time-parametrized reference ``z_r(t)`` of the base point.

Its validation, sampling and reference velocity (the forward difference, zero at the last sample
of each segment) are described in :mod:`trajectory_tracking.trajectory`, the module callers
import; the CSV files are :mod:`trajectory_tracking.trajectory_io`'s.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Callable, Iterable, List, Optional, Sequence, Tuple, Union

import numpy as np

from .errors import ParameterError, TrajectoryError

PathLike = Union[str, "os.PathLike[str]"]

#: Header of a single-segment file and of a multi-segment file.
HEADER = ("t", "x", "y")
HEADER_SEGMENT = ("t", "x", "y", "segment")

#: Package name used to find an installed share directory through ``rospkg``.
PACKAGE = "trajectory_tracking"


def _fmt(value: float) -> str:
    """Short number formatting for error messages."""
    return f"{value:.6g}"


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A sampled reference ``z_r(t)`` for the base point.

    Arrays are converted to float (int for ``segment``), validated and made read-only.
    Equality is identity (``eq=False``): compare the arrays to compare contents.

    Attributes:
        t: sample times [s], shape (N,), strictly increasing, N >= 2.
        xy: positions [m], shape (N, 2).
        segment: segment id of each sample, shape (N,), non-decreasing integers (not given, None
            or empty: all 0).
        source: where the samples come from (file name or a description); used in messages.
        comments: provenance comment lines (without the leading ``#``), kept by
            :meth:`save_csv`.
    """

    t: np.ndarray
    xy: np.ndarray
    segment: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    source: str = field(default="<arrays>", compare=False)
    comments: Tuple[str, ...] = field(default=(), compare=False)
    _v: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        """Validate, convert and freeze the arrays; compute the forward-difference velocity."""
        segment: Optional[np.ndarray] = self.segment
        if segment is not None and np.size(segment) == 0:
            segment = None
        t, xy, seg = _as_arrays(self.t, self.xy, segment, self.source)
        _validate(t, xy, seg, lambda i: f"{self.source}: sample {i}")
        for a in (t, xy, seg):
            a.setflags(write=False)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "xy", xy)
        object.__setattr__(self, "segment", seg)
        object.__setattr__(self, "comments", tuple(self.comments))
        v = np.zeros_like(xy)
        dz = np.diff(xy, axis=0) / np.diff(t)[:, None]
        same = seg[1:] == seg[:-1]
        v[:-1][same] = dz[same]
        v.setflags(write=False)
        object.__setattr__(self, "_v", v)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_arrays(
        cls,
        t: Iterable[float],
        xy: Iterable[Sequence[float]],
        segment: Optional[Iterable[int]] = None,
        source: str = "<arrays>",
        comments: Sequence[str] = (),
    ) -> Trajectory:
        """Build and validate a trajectory from arrays.

        Args:
            t: times [s], shape (N,).
            xy: positions [m], shape (N, 2).
            segment: optional segment ids, shape (N,).
            source: name used in error messages, e.g. ``"planner path"``.
            comments: provenance lines.

        Returns:
            The trajectory.

        Raises:
            TrajectoryError: ``"<source>: sample <i>: <what is wrong>"``.
        """
        seg = np.zeros(0, dtype=np.int64) if segment is None else np.asarray(segment)
        return cls(np.asarray(t), np.asarray(xy), seg, source=source, comments=tuple(comments))

    @classmethod
    def load_csv(cls, path: PathLike) -> Trajectory:
        """Load a trajectory file (see the module docstring for the format); see :func:`load_csv`."""
        from .trajectory_io import load_csv

        return load_csv(path)

    @classmethod
    def load(cls, name_or_path: PathLike) -> Trajectory:
        """Load a shipped trajectory by name (``"circle_tb3"``) or a file by path; see :func:`resolve`."""
        from .trajectory_io import load

        return load(name_or_path)

    def save_csv(self, path: PathLike, comments: Optional[Sequence[str]] = None) -> None:
        """Write the trajectory in the project's CSV format; see :func:`save_csv`."""
        from .trajectory_io import save_csv

        save_csv(path, self, comments=comments)

    # ------------------------------------------------------------------ basic properties
    def __repr__(self) -> str:
        """Short summary (the arrays are not printed)."""
        return (f"Trajectory(source={self.source!r}, samples={len(self)}, duration={self.duration:.6g} s, "
                f"speed_max={self.speed_max:.6g} m/s, segments={self.n_segments})")

    def __len__(self) -> int:
        """Number of samples N."""
        return int(self.t.shape[0])

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]`` [s] (stops between segments included)."""
        return float(self.t[-1] - self.t[0])

    @property
    def t_start(self) -> float:
        """First sample time [s]."""
        return float(self.t[0])

    @property
    def t_end(self) -> float:
        """Last sample time [s]."""
        return float(self.t[-1])

    @property
    def segment_ids(self) -> List[int]:
        """The distinct segment ids, in order."""
        return [int(s) for s in np.unique(self.segment)]

    @property
    def n_segments(self) -> int:
        """Number of segments."""
        return len(self.segment_ids)

    @property
    def length(self) -> float:
        """Path length [m]: sum of the distances between consecutive samples of the same segment."""
        d = np.linalg.norm(np.diff(self.xy, axis=0), axis=1)
        return float(np.sum(d[self.segment[1:] == self.segment[:-1]]))

    # ------------------------------------------------------------------ velocity
    def velocity(self) -> np.ndarray:
        """Reference velocity ``ż_r`` at each sample [m/s], shape (N, 2), read-only.

        Forward difference ``(z[i+1] - z[i]) / (t[i+1] - t[i])``, as the thesis' experiments
        (Chapter 2): the controller at Euler step ``i`` uses sample ``i``. Zero at the last sample
        and at the last sample of each segment (the reference stops there).
        """
        return self._v

    def speed(self) -> np.ndarray:
        """``v_r = ‖ż_r‖`` at each sample [m/s], shape (N,)."""
        return np.linalg.norm(self._v, axis=1)

    @property
    def speed_max(self) -> float:
        """Largest reference speed ``v_r`` [m/s]: the one to use in (2.18)."""
        return float(np.max(self.speed()))

    def w_r_max(self, l_m: float) -> float:
        """Thesis' ``w_r = v_r / ℓ`` (Lemma 3, (2.15)) for the fastest sample [rad/s].

        Args:
            l_m: base-point offset ℓ [m], > 0.
        """
        if not l_m > 0:
            raise ParameterError(f"l_m: must be > 0, got {l_m}")
        return self.speed_max / l_m

    def heading_rate(self, min_speed: float = 1e-9) -> np.ndarray:
        """Turning rate of the reference's direction of travel [rad/s], shape (N,).

        ``(θ[i+1] - θ[i]) / (t[i+1] - t[i])`` with ``θ[i] = atan2(ż_r[i])``, wrapped to (-π, π];
        zero where either sample moves slower than ``min_speed`` or the pair crosses a segment
        boundary, and at the last sample. This is the ``w`` a unicycle travelling along the
        reference would need (``v·κ``); it is not the thesis' bound ``w_r = v_r / ℓ``.
        """
        speed = self.speed()
        theta = np.arctan2(self._v[:, 1], self._v[:, 0])
        rate = np.zeros(len(self))
        d = np.angle(np.exp(1j * np.diff(theta)))
        ok = (speed[:-1] > min_speed) & (speed[1:] > min_speed)
        rate[:-1][ok] = d[ok] / np.diff(self.t)[ok]
        return rate

    # ------------------------------------------------------------------ continuous time
    def _locate(self, t: Union[float, np.ndarray]) -> Tuple[np.ndarray, np.ndarray]:
        tq = np.asarray(t, dtype=float)
        if not np.all(np.isfinite(tq)):
            raise ParameterError("t: query times must be finite")
        idx = np.searchsorted(self.t, tq, side="right") - 1
        idx = np.clip(idx, 0, len(self) - 1)
        return tq, idx

    def sample(self, t: Union[float, np.ndarray]) -> np.ndarray:
        """Reference position ``z_r(t)`` [m], vectorized: shape ``np.shape(t) + (2,)``.

        Linear interpolation between samples (``z[i] + ż_r[i] (t - t[i])``), clamped at the
        ends (``z[0]`` before the start, ``z[-1]`` after the end) and holding the last position
        of a segment during the stop before the next one.

        Raises:
            ParameterError: a query time is not finite.
        """
        tq, idx = self._locate(t)
        dt = np.maximum(tq - self.t[idx], 0.0)
        return self.xy[idx] + self._v[idx] * dt[..., None]

    def velocity_at(self, t: Union[float, np.ndarray]) -> np.ndarray:
        """Reference velocity ``ż_r(t)`` [m/s], piecewise constant, shape ``np.shape(t) + (2,)``.

        ``velocity()[i]`` for ``t[i] <= t < t[i+1]``; zero before the start, after the end and
        during stops: the derivative of :meth:`sample` (right derivative at the knots).

        Raises:
            ParameterError: a query time is not finite.
        """
        tq, idx = self._locate(t)
        v = self._v[idx].copy()
        v[tq < self.t[0]] = 0.0
        return v

    def segment_at(self, t: Union[float, np.ndarray]) -> np.ndarray:
        """Segment id in force at time ``t`` (a stop belongs to the segment it ends), vectorized."""
        _, idx = self._locate(t)
        return self.segment[idx]

    # ------------------------------------------------------------------ transformations
    def segments(self) -> List[Trajectory]:
        """The parts of a multi-segment trajectory, in order, each with its global times.

        A single-segment trajectory returns ``[self]``. Use :meth:`shifted_to` to restart a
        part's clock at 0.
        """
        ids = self.segment_ids
        if len(ids) == 1:
            return [self]
        out = []
        for s in ids:
            mask = self.segment == s
            out.append(Trajectory(self.t[mask], self.xy[mask], self.segment[mask],
                                  source=f"{self.source} (segment {s})", comments=self.comments))
        return out

    def shifted_to(self, t0: float = 0.0) -> Trajectory:
        """Copy whose first sample is at time ``t0`` [s] (finite, else :class:`ParameterError`)."""
        if not math.isfinite(t0):
            raise ParameterError(f"t0: must be a finite number, got {t0!r}")
        return Trajectory(self.t - self.t[0] + t0, self.xy, self.segment, self.source, self.comments)

    def time_scaled(self, factor: float) -> Trajectory:
        """Copy run ``factor`` times slower (times stretched about ``t[0]``; speeds divided by it).

        Args:
            factor: > 0; 2 halves every speed.
        """
        if not (factor > 0 and math.isfinite(factor)):
            raise ParameterError(f"factor: must be a finite number > 0, got {factor}")
        t = self.t[0] + (self.t - self.t[0]) * factor
        return Trajectory(t, self.xy, self.segment, self.source, self.comments)

    def with_speed(self, v_max_mps: float) -> Trajectory:
        """Copy time-scaled so that :attr:`speed_max` equals ``v_max_mps`` [m/s]."""
        if not (v_max_mps > 0 and math.isfinite(v_max_mps)):
            raise ParameterError(f"v_max_mps: must be a finite number > 0, got {v_max_mps}")
        if self.speed_max <= 0:
            raise TrajectoryError(f"{self.source}: the trajectory does not move; cannot set its speed")
        return self.time_scaled(self.speed_max / v_max_mps)

    def resample(self, dt: float) -> Trajectory:
        """Uniformly resampled copy at times ``t[0] + k·dt``.

        The last sample is the largest multiple of ``dt`` not after the end (within 1e-9 s);
        positions come from :meth:`sample`, segment ids from :meth:`segment_at`.

        Args:
            dt: sample period [s], > 0 and <= :attr:`duration`.
        """
        if not (dt > 0 and math.isfinite(dt)):
            raise ParameterError(f"dt: must be a finite number > 0, got {dt}")
        n = math.floor(self.duration / dt + 1e-9) + 1
        if n < 2:
            raise ParameterError(f"dt: {dt} s is longer than the trajectory ({_fmt(self.duration)} s)")
        t = self.t[0] + dt * np.arange(n)
        return Trajectory(t, self.sample(t), self.segment_at(t), self.source, self.comments)


# ---------------------------------------------------------------------- validation


def _as_arrays(
    t: object, xy: object, segment: object, source: str
) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    try:
        ta = np.array(t, dtype=float)
        xya = np.array(xy, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TrajectoryError(f"{source}: t and xy must be numeric arrays ({exc})") from None
    if ta.ndim != 1:
        raise TrajectoryError(f"{source}: t must have shape (N,), got {ta.shape}")
    if xya.ndim != 2 or xya.shape[1] != 2 or xya.shape[0] != ta.shape[0]:
        raise TrajectoryError(f"{source}: xy must have shape ({ta.shape[0]}, 2), got {xya.shape}")
    if segment is None:
        sa = np.zeros(ta.shape[0], dtype=np.int64)
    else:
        try:
            sf = np.array(segment, dtype=float)
        except (TypeError, ValueError) as exc:
            raise TrajectoryError(f"{source}: segment must be an integer array ({exc})") from None
        if sf.shape != ta.shape:
            raise TrajectoryError(f"{source}: segment must have shape {ta.shape}, got {sf.shape}")
        bad = np.flatnonzero(~np.isfinite(sf) | (sf != np.round(sf)))
        if bad.size:
            raise TrajectoryError(f"{source}: sample {bad[0]}: segment must be an integer, got {sf[bad[0]]}")
        sa = sf.astype(np.int64)
    return ta, xya, sa


def _validate(t: np.ndarray, xy: np.ndarray, seg: np.ndarray, where: Callable[[int], str]) -> None:
    """Check the sample arrays; ``where(i)`` names sample ``i`` (file:line or source: sample i)."""
    n = t.shape[0]
    bad_t = np.flatnonzero(~np.isfinite(t))
    bad_xy = np.flatnonzero(~np.all(np.isfinite(xy), axis=1))
    if bad_t.size or bad_xy.size:
        i = int(min(list(bad_t[:1]) + list(bad_xy[:1])))
        raise TrajectoryError(
            f"{where(i)}: values must be finite numbers, got t={t[i]}, x={xy[i, 0]}, y={xy[i, 1]}")
    if n < 2:
        raise TrajectoryError(f"{where(max(n - 1, 0))}: need at least two samples, got {n}")
    dec = np.flatnonzero(np.diff(t) <= 0)
    if dec.size:
        i = int(dec[0]) + 1
        raise TrajectoryError(
            f"{where(i)}: t must be strictly increasing ({_fmt(t[i])} after {_fmt(t[i - 1])})")
    dseg = np.flatnonzero(np.diff(seg) < 0)
    if dseg.size:
        i = int(dseg[0]) + 1
        raise TrajectoryError(
            f"{where(i)}: segment must be non-decreasing ({seg[i]} after {seg[i - 1]})")
    starts = np.concatenate(([0], np.flatnonzero(np.diff(seg)) + 1, [n]))
    short = np.flatnonzero(np.diff(starts) < 2)
    if short.size:
        i = int(starts[short[0]])
        raise TrajectoryError(f"{where(i)}: segment {seg[i]} has only one sample (need at least two)")

