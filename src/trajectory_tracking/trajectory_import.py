"""Trajectories built from other data: the thesis' CSV exports and polylines at constant speed."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Iterable, List, Sequence, Tuple, Union

import numpy as np

from .errors import ParameterError, TrajectoryError
from .trajectory_type import PathLike, Trajectory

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
