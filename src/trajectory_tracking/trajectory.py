"""Time-parametrized reference trajectories ``z_r(t)`` of the base point, their CSV format and loaders.

File format (``trajectories/*.csv``)::

    # comment lines (provenance), anywhere; blank lines are ignored
    t,x,y[,segment]
    0.000000,1.000000,1.000000
    0.020000,0.999800,1.019999
    ...

* ``t`` in seconds, strictly increasing over the whole file (one global time axis);
  ``x``, ``y`` in metres, in the world (mocap) frame.
* ``segment`` (optional, non-decreasing integer, default 0) splits a trajectory into parts
  between which the robot stops, e.g. the thesis' city street (Experiment 5). The time axis
  stays global: the gap ``t[first of segment s+1] - t[last of segment s]`` is a stop, during
  which the reference holds the last position of segment ``s`` (see :meth:`Trajectory.sample`).
  :meth:`Trajectory.segments` returns the parts (each keeps its global times).
* Every violation raises :class:`~trajectory_tracking.errors.TrajectoryError` whose message
  starts ``<file>:<line>:``.

Reference velocity (thesis, Chapter 2 experiments): the forward difference
``(z[i+1] - z[i]) / (t[i+1] - t[i])``; the controller at Euler step ``i`` uses sample ``i``.
It is **zero** at the last sample of the trajectory and at the last sample of each segment
(the reference stops there), which is also the derivative of :meth:`Trajectory.sample`, so the
position and velocity readings are always consistent.

No ROS import here; :func:`resolve` uses ``rospkg`` only when it is importable.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable, List, Optional, Sequence, Set, Tuple, Union

import numpy as np

from .errors import ParameterError, TrajectoryError

__all__ = [
    "HEADER",
    "HEADER_SEGMENT",
    "Trajectory",
    "arc_length_resample",
    "format_csv",
    "import_thesis_csv",
    "load",
    "load_csv",
    "resolve",
    "save_csv",
    "shipped_dirs",
    "shipped_names",
]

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
        return load_csv(path)

    @classmethod
    def load(cls, name_or_path: PathLike) -> Trajectory:
        """Load a shipped trajectory by name (``"circle_tb3"``) or a file by path; see :func:`resolve`."""
        return load(name_or_path)

    def save_csv(self, path: PathLike, comments: Optional[Sequence[str]] = None) -> None:
        """Write the trajectory in the project's CSV format; see :func:`save_csv`."""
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


# ---------------------------------------------------------------------- files


def load_csv(path: PathLike) -> Trajectory:
    """Load a trajectory CSV file (``t,x,y[,segment]``, see the module docstring).

    Args:
        path: the file.

    Returns:
        The trajectory, with ``source`` set to ``str(path)`` and the comment lines kept.

    Raises:
        TrajectoryError: unreadable file or any format violation; the message starts
            ``<path>:<line>:`` (e.g. ``circle.csv:17: t must be strictly increasing (0.34 after 0.36)``).
    """
    name = str(path)
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except FileNotFoundError:
        raise TrajectoryError(f"{name}: no such file") from None
    except IsADirectoryError:
        raise TrajectoryError(f"{name}: is a directory, not a trajectory file") from None
    except UnicodeDecodeError:
        raise TrajectoryError(f"{name}: not a UTF-8 text file") from None
    except OSError as exc:
        raise TrajectoryError(f"{name}: cannot read ({exc.strerror})") from None
    if text.startswith("\ufeff"):
        text = text[1:]

    comments: List[str] = []
    header: Optional[Tuple[str, ...]] = None
    header_line = 0
    rows: List[List[float]] = []
    lines: List[int] = []
    last_line = 0
    for lineno, raw in enumerate(text.splitlines(), start=1):
        last_line = lineno
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#"):
            if header is None:
                comments.append(line[1:].strip())
            continue
        fields = [f.strip() for f in line.split(",")]
        if header is None:
            cols = tuple(f.lower() for f in fields)
            if cols in (HEADER, HEADER_SEGMENT):
                header = cols
                header_line = lineno
                continue
            if _all_numbers(fields):
                raise TrajectoryError(f"{name}:{lineno}: missing header line 't,x,y' (found data first)")
            raise TrajectoryError(
                f"{name}:{lineno}: header must be 't,x,y' or 't,x,y,segment', got {line!r}")
        if len(fields) != len(header):
            raise TrajectoryError(
                f"{name}:{lineno}: expected {len(header)} columns ({','.join(header)}), got {len(fields)}")
        row: List[float] = []
        for col, f in zip(header, fields):
            try:
                value = float(f)
            except ValueError:
                raise TrajectoryError(f"{name}:{lineno}: {col}: {f!r} is not a number") from None
            if not math.isfinite(value):
                raise TrajectoryError(f"{name}:{lineno}: {col}: must be a finite number, got {f!r}")
            if col == "segment" and value != round(value):
                raise TrajectoryError(f"{name}:{lineno}: segment: must be an integer, got {f!r}")
            row.append(value)
        rows.append(row)
        lines.append(lineno)
    if header is None:
        if last_line == 0 or not comments:
            raise TrajectoryError(f"{name}:{max(last_line, 1)}: empty file (expected header 't,x,y')")
        raise TrajectoryError(f"{name}:{last_line}: no header line 't,x,y' (only comments)")
    if len(rows) < 2:
        where = lines[0] if rows else header_line
        raise TrajectoryError(f"{name}:{where}: need at least two samples, got {len(rows)}")
    a = np.array(rows, dtype=float)
    t, xy = a[:, 0], a[:, 1:3]
    seg = a[:, 3].astype(np.int64) if a.shape[1] == 4 else np.zeros(a.shape[0], dtype=np.int64)
    _validate(t, xy, seg, lambda i: f"{name}:{lines[i]}")
    return Trajectory(t, xy, seg, source=name, comments=tuple(comments))


def _all_numbers(fields: Sequence[str]) -> bool:
    try:
        for f in fields:
            float(f)
    except ValueError:
        return False
    return True


def format_csv(traj: Trajectory, comments: Optional[Sequence[str]] = None, digits: int = 9) -> str:
    """The CSV text of a trajectory, deterministic: fixed ``%.<digits>f`` floats, LF line ends.

    The ``segment`` column is written only when the trajectory has more than one segment
    or a non-zero id. ``-0.000000000`` is written as ``0.000000000``. Nine decimals
    (nanometres, nanoseconds) keep the forward-difference velocity of a 0.02 s, 0.07 m/s trajectory
    exact to ~1e-7 m/s (six decimals would give ~1e-4).

    Args:
        traj: the trajectory.
        comments: comment lines (without ``#``); default: ``traj.comments``.
        digits: decimals of ``t``, ``x``, ``y``.
    """
    lines = [f"# {c}".rstrip() for c in (traj.comments if comments is None else comments)]
    with_seg = bool(np.any(traj.segment != 0))
    lines.append(",".join(HEADER_SEGMENT if with_seg else HEADER))
    cols = np.round(np.column_stack([traj.t, traj.xy]), digits) + 0.0
    f = f"%.{digits}f"
    for i in range(len(traj)):
        row = ",".join(f % v for v in cols[i])
        if with_seg:
            row += f",{int(traj.segment[i])}"
        lines.append(row)
    return "\n".join(lines) + "\n"


def save_csv(path: PathLike, traj: Trajectory, comments: Optional[Sequence[str]] = None) -> None:
    """Write ``traj`` to ``path`` in the project's format (see :func:`format_csv`).

    Args:
        path: output file (parent directories must exist).
        traj: the trajectory.
        comments: comment lines (without ``#``); default: ``traj.comments``.

    Raises:
        TrajectoryError: the file cannot be written.
    """
    try:
        with open(path, "w", encoding="utf-8", newline="\n") as fh:
            fh.write(format_csv(traj, comments))
    except OSError as exc:
        raise TrajectoryError(f"{path}: cannot write ({exc.strerror})") from None


# ---------------------------------------------------------------------- shipped trajectories


def shipped_dirs() -> List[Path]:
    """Directories holding the shipped trajectories, in search order.

    The source tree's ``trajectories/`` (three levels up from this module) when it exists, then
    the installed share directory ``rospack find trajectory_tracking``/trajectories when ``rospkg``
    is importable and knows the package (never required).
    """
    dirs: List[Path] = []
    repo = Path(__file__).resolve().parents[2] / "trajectories"
    if repo.is_dir():
        dirs.append(repo)
    try:
        import rospkg

        share = Path(rospkg.RosPack().get_path(PACKAGE)) / "trajectories"
        if share.is_dir() and share.resolve() not in [d.resolve() for d in dirs]:
            dirs.append(share)
    except Exception:  # rospkg absent, ROS_PACKAGE_PATH unset, package unknown
        pass
    return dirs


def shipped_names() -> List[str]:
    """Names of the shipped trajectories (file stems), sorted."""
    names: Set[str] = set()
    for d in shipped_dirs():
        names.update(p.stem for p in d.glob("*.csv"))
    return sorted(names)


def resolve(name_or_path: PathLike) -> Path:
    """Turn a shipped trajectory name or a path into a file path.

    A bare name (no directory part), with or without ``.csv``, that is a shipped trajectory
    (``circle``, ``circle_tb3``, ...) gives that file; otherwise an existing file path is returned.

    Raises:
        TrajectoryError: unknown name (the message lists the shipped names) or missing file.
    """
    text = os.fspath(name_or_path)
    p = Path(text)
    bare = p.name == text and os.sep not in text and "/" not in text
    if bare:
        stem = p.stem if p.suffix == ".csv" else text
        for d in shipped_dirs():
            f = d / f"{stem}.csv"
            if f.is_file():
                return f
    if p.is_file():
        return p
    if bare and p.suffix != ".csv":
        names = shipped_names()
        listing = ", ".join(names) if names else "(none found)"
        raise TrajectoryError(f"{text}: unknown trajectory name and no such file; shipped: {listing}")
    if p.is_dir():
        raise TrajectoryError(f"{text}: is a directory, not a trajectory file")
    raise TrajectoryError(f"{text}: no such file")


def load(name_or_path: PathLike) -> Trajectory:
    """:func:`load_csv` of :func:`resolve` ``(name_or_path)``."""
    return load_csv(resolve(name_or_path))


# ---------------------------------------------------------------------- importers and builders


def _parse_pair(value: Union[float, Sequence[float]], name: str) -> Tuple[float, float]:
    if isinstance(value, (int, float)):
        return float(value), float(value)
    vals = [float(v) for v in value]
    if len(vals) != 2:
        raise ParameterError(f"{name}: expected one number or two (x, y), got {len(vals)}")
    return vals[0], vals[1]


def import_thesis_csv(
    path: PathLike,
    h: float,
    scale: Union[float, Sequence[float]] = 1.0,
    offset: Sequence[float] = (0.0, 0.0),
    rows: Sequence[int] = (0, 1),
) -> Trajectory:
    """Import a file in the thesis' MATLAB layout: one row per coordinate, one column per sample.

    ``x = row[rows[0]] * sx + offset[0]``, ``y = row[rows[1]] * sy + offset[1]``, ``t = i·h``.
    The thesis sampled every trajectory at a fixed step ``h`` and took the reference velocity
    as the forward difference (:meth:`Trajectory.velocity`). Repeated points are kept (the
    reference pauses there).

    Args:
        path: the CSV file (comma separated numbers).
        h: sample period [s], > 0 (0.02 for the circle, 0.08 for the lane change, ...).
        scale: one factor or ``(sx, sy)``, applied before the offset (e.g. 0.0254 for inches).
        offset: ``(ox, oy)`` [m] added after scaling.
        rows: the rows holding x and y.

    Returns:
        The trajectory, single segment, with a provenance comment.

    Raises:
        TrajectoryError: unreadable or malformed file (message ``<path>:<line>: ...``).
        ParameterError: bad ``h``, ``scale``, ``offset`` or ``rows``.
    """
    name = str(path)
    if not (h > 0 and math.isfinite(h)):
        raise ParameterError(f"h: must be a finite number > 0, got {h}")
    sx, sy = _parse_pair(scale, "scale")
    ox, oy = _parse_pair(offset, "offset")
    if not all(math.isfinite(v) for v in (sx, sy, ox, oy)) or sx == 0 or sy == 0:
        raise ParameterError(f"scale/offset: must be finite and scale non-zero, got {scale}, {offset}")
    if len(rows) != 2 or any(int(r) != r or r < 0 for r in rows):
        raise ParameterError(f"rows: expected two non-negative row indices, got {tuple(rows)}")
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except FileNotFoundError:
        raise TrajectoryError(f"{name}: no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise TrajectoryError(f"{name}: cannot read ({exc})") from None
    data: List[List[float]] = []
    data_lines: List[int] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        vals: List[float] = []
        for col, f in enumerate(line.split(","), start=1):
            try:
                vals.append(float(f))
            except ValueError:
                raise TrajectoryError(
                    f"{name}:{lineno}: column {col}: {f.strip()!r} is not a number") from None
        data.append(vals)
        data_lines.append(lineno)
    need = max(int(r) for r in rows)
    if len(data) <= need:
        raise TrajectoryError(f"{name}:{max(len(text.splitlines()), 1)}: need row {need} "
                              f"(rows {tuple(rows)}), the file has {len(data)} data rows")
    rx, ry = data[int(rows[0])], data[int(rows[1])]
    if len(rx) != len(ry):
        raise TrajectoryError(f"{name}:{data_lines[int(rows[1])]}: row has {len(ry)} samples, "
                              f"row {rows[0]} has {len(rx)}")
    xy = np.column_stack([np.array(rx) * sx + ox, np.array(ry) * sy + oy])
    t = h * np.arange(len(rx))
    comment = (f"imported from thesis file {Path(name).name}: h={h:g} s, scale=({sx:g},{sy:g}), "
               f"offset=({ox:g},{oy:g}), rows={tuple(int(r) for r in rows)}")
    return Trajectory(t, xy, source=name, comments=(comment,))


def arc_length_resample(
    points_xy: Iterable[Sequence[float]],
    speed_mps: float,
    ds_m: float,
    source: str = "<polyline>",
) -> Trajectory:
    """Constant-speed trajectory along a polyline (e.g. a hand-drawn path).

    Consecutive repeated points are dropped; stations ``s_k = k·ds_m`` along the polyline's
    arc length, plus the end point (the last step may be shorter), at times ``s_k / speed_mps``.
    Consecutive samples are ``ds_m`` apart along the polyline (the straight-line distance is
    shorter only across a corner), so the speed is ``speed_mps``, the sample period
    ``ds_m / speed_mps``.

    Args:
        points_xy: polyline vertices [m], shape (P, 2).
        speed_mps: speed [m/s], > 0.
        ds_m: station spacing [m], > 0.
        source: name used in error messages.

    Raises:
        TrajectoryError: fewer than two distinct points, or non-finite coordinates.
        ParameterError: ``speed_mps`` or ``ds_m`` not > 0.
    """
    if not (speed_mps > 0 and math.isfinite(speed_mps)):
        raise ParameterError(f"speed_mps: must be a finite number > 0, got {speed_mps}")
    if not (ds_m > 0 and math.isfinite(ds_m)):
        raise ParameterError(f"ds_m: must be a finite number > 0, got {ds_m}")
    try:
        p = np.array(points_xy, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TrajectoryError(f"{source}: points must be a numeric (P, 2) array ({exc})") from None
    if p.size == 0:
        p = p.reshape(0, 2)
    if p.ndim != 2 or p.shape[1] != 2:
        raise TrajectoryError(f"{source}: points must have shape (P, 2), got {p.shape}")
    if not np.all(np.isfinite(p)):
        i = int(np.flatnonzero(~np.all(np.isfinite(p), axis=1))[0])
        raise TrajectoryError(f"{source}: point {i}: coordinates must be finite, got {p[i].tolist()}")
    if p.shape[0]:
        keep = np.concatenate(([True], np.any(np.diff(p, axis=0) != 0, axis=1)))
        p = p[keep]
    if p.shape[0] < 2:
        raise TrajectoryError(f"{source}: need at least two distinct points, got {p.shape[0]}")
    seg_len = np.linalg.norm(np.diff(p, axis=0), axis=1)
    s = np.concatenate(([0.0], np.cumsum(seg_len)))
    total = float(s[-1])
    n = math.floor(total / ds_m + 1e-9)
    st = ds_m * np.arange(n + 1)
    if total - st[-1] > 1e-9 * max(1.0, total):
        st = np.append(st, total)
    else:
        st[-1] = total
    if st.shape[0] < 2:
        st = np.array([0.0, total])
    xy = np.column_stack([np.interp(st, s, p[:, 0]), np.interp(st, s, p[:, 1])])
    return Trajectory(st / speed_mps, xy, source=source)
