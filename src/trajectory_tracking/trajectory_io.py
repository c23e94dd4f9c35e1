"""Trajectory CSV files (``t,x,y[,segment]``, see :mod:`trajectory_tracking.trajectory`), the shipped ones.

No ROS import here; :func:`resolve` uses ``rospkg`` only when it is importable.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import List, Optional, Sequence, Set, Tuple

import numpy as np

from .errors import TrajectoryError
from .trajectory_type import HEADER, HEADER_SEGMENT, PACKAGE, PathLike, Trajectory, _validate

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
