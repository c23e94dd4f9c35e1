"""The precomputed probabilistic tube of the running conditions, for the executor's status (pure).

A sweep (:mod:`trajectory_tracking.sweep`) writes each point's tube curves ``U_p(t)`` [m] (the
distribution-free upper confidence bound of the ``p``-quantile of ``‖e(t)‖``,
:mod:`trajectory_tracking.tubes`) to a ``sweep_tubes.json`` keyed by the point. Given such a
table (the executor's ``tube_table``), :func:`select` finds the tube of the executor's running
conditions and :meth:`Tube.at` gives its value at the reference time.

The matching rule (exact match, no nearest point): a point's conditions are its own keys over
:data:`trajectory_tracking.sweep.BASE`; of them the executor knows, and compares,

=================  ================================================  ==========================
point key          executor                                          compared
=================  ================================================  ==========================
``controller``     ``controller``                                    equal
``l``              ``l_m`` [m]                                       within :data:`REL_TOL`
``k``, ``m``       the gains in force (given or tuned by (2.18))     within :data:`REL_TOL`
``noise_v``/``_w`` ``noise_v_max_mps``, ``noise_w_max_radps``        within :data:`REL_TOL`
``delay`` × ``dt`` ``delay_s`` [s]                                   within :data:`REL_TOL`
``epsilon``, ``p`` ``epsilon_m``, ``p`` (only when the point sets it)  within :data:`REL_TOL`
=================  ================================================  ==========================

A point whose noise is relative to the command (``noise`` without ``noise_v``/``noise_w``) does
not match: the executor's bounds are absolute. The point's other conditions (trajectory, drop,
``e(0)``, integrator, estimator) are the table's: the executor cannot check them, the table's
author chose them for this run. When several points match, their pointwise largest tube is used
(the conservative one); when none does, the executor logs one warning and its status has no tube.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

REL_TOL = 1e-6
"""Relative tolerance of a number's match (the table's values went through JSON)."""

_ABS_TOL = 1e-12


@dataclass(frozen=True)
class Tube:
    """A tube curve ``U_p(t)`` [m] over the reference time ``t_s`` [s] (from the trajectory's start).

    Attributes:
        probability: ``p``.
        t_s: sample times [s], increasing.
        upper_m: ``U_p`` at those times [m]; ``inf`` where too few trials bound the quantile.
        points: the table's keys of the matching points.
    """

    probability: float
    t_s: Tuple[float, ...]
    upper_m: Tuple[float, ...]
    points: Tuple[str, ...]

    def at(self, t_s: Optional[float]) -> Optional[float]:
        """``U_p`` at reference time ``t_s`` [s] (linear between samples, held beyond the ends).

        ``None`` before a reference time, or where the tube is not finite (never NaN/Inf).
        """
        if t_s is None or not math.isfinite(t_s) or not self.t_s:
            return None
        t = np.asarray(self.t_s)
        u = np.asarray(self.upper_m)
        i = int(np.searchsorted(t, t_s, side="right"))
        if i <= 0:
            val = u[0]
        elif i >= len(t):
            val = u[-1]
        else:
            lo, hi = u[i - 1], u[i]
            if not (math.isfinite(lo) and math.isfinite(hi)):
                val = max(lo, hi)
            else:
                frac = (t_s - t[i - 1]) / (t[i] - t[i - 1]) if t[i] > t[i - 1] else 1.0
                val = lo + frac * (hi - lo)
        v = float(val)
        return v if math.isfinite(v) else None


def running_conditions(params: Any, k: Optional[float], m: Optional[float]) -> Dict[str, Any]:
    """The executor's conditions in the table's terms (see the module docstring's table).

    Args:
        params: :class:`~trajectory_tracking.executor_params.ExecutorParams`.
        k: gain in force [1/s], ``None`` before the trajectory (then not compared).
        m: saturation radius in force [m], ``None`` likewise.
    """
    c: Dict[str, Any] = {"controller": params.controller_name, "l": params.l_m,
                         "noise_v": params.noise_v_max_mps, "noise_w": params.noise_w_max_radps,
                         "delay_s": params.delay_s, "epsilon": params.epsilon_m, "p": params.p}
    if k is not None:
        c["k"] = k
    if m is not None:
        c["m"] = m
    return c


def _close(a: Any, b: Any) -> bool:
    try:
        x, y = float(a), float(b)
    except (TypeError, ValueError):
        return False
    return math.isclose(x, y, rel_tol=REL_TOL, abs_tol=_ABS_TOL)


def mismatch(point: Mapping[str, Any], running: Mapping[str, Any]) -> Optional[str]:
    """Why the table's ``point`` is not the running conditions (``"k 2 != 1.5"``), None if it is."""
    from trajectory_tracking.sweep import BASE

    c = dict(BASE)
    c.update(point)
    if str(c["controller"]) != str(running["controller"]):
        return f"controller {c['controller']} != {running['controller']}"
    if "noise_v" not in point and "noise_w" not in point:
        return f"noise {c['noise']:g} relative to the command (the executor's bounds are absolute)"
    pairs: List[Tuple[str, Any, Any]] = [
        ("l", c["l"], running["l"]),
        ("noise_v", c.get("noise_v", 0.0), running["noise_v"]),
        ("noise_w", c.get("noise_w", 0.0), running["noise_w"]),
        ("delay*dt", float(c["delay"]) * float(c["dt"]), running["delay_s"]),
    ]
    pairs += [(n, c[n], running[n]) for n in ("k", "m") if n in running]
    pairs += [(n, point[n], running[n]) for n in ("epsilon", "p") if point.get(n) is not None]
    for name, want, have in pairs:
        if not _close(want, have):
            return f"{name} {want:g} != {have:g}" if _close(want, want) else f"{name} {want!r} != {have:g}"
    return None


def load_table(path: str) -> Dict[str, Any]:
    """A ``sweep_tubes.json`` as ``{point key: curves}``.

    Raises:
        ValueError: the file is missing or not such a table, naming the file.
    """
    p = Path(path)
    if not p.is_file():
        raise ValueError(f"tube_table: {path}: no such file")
    try:
        data = json.loads(p.read_text())
    except (OSError, ValueError) as exc:
        raise ValueError(f"tube_table: {path}: not JSON ({exc})") from None
    if not isinstance(data, dict):
        raise ValueError(f"tube_table: {path}: not a sweep's tube table (a JSON object keyed by point)")
    return data


def select(table: Mapping[str, Any], running: Mapping[str, Any],
           probability: float) -> Tuple[Optional[Tube], str]:
    """The tube of the running conditions in ``table`` and a one-line account of the choice.

    Returns:
        ``(tube, message)``: the pointwise largest ``U_p`` of the matching points, or ``None``
        with the reason (no point matches: the closest point's first mismatch; no curve for ``p``).
    """
    pkey = f"{probability:g}"
    matches: List[Tuple[str, Sequence[float], Sequence[float]]] = []
    why: List[str] = []
    for key, curves in table.items():
        try:
            point = json.loads(key)
        except ValueError:
            continue
        if not isinstance(point, dict) or not isinstance(curves, dict):
            continue
        bad = mismatch(point, running)
        if bad is not None:
            why.append(bad)
            continue
        if pkey not in curves or "t_s" not in curves:
            why.append(f"no {pkey} tube")
            continue
        matches.append((key, curves["t_s"], curves[pkey]))
    if not matches:
        first = why[0] if why else "the table is empty"
        return None, (f"no point of the {len(table)} in the table matches the running conditions"
                      f" (first: {first}); no tube in the status")
    t = np.asarray(matches[0][1], dtype=float)
    u = np.full(len(t), -np.inf)
    for _, ts, us in matches:
        u = np.maximum(u, np.interp(t, np.asarray(ts, dtype=float), np.asarray(us, dtype=float)))
    tube = Tube(probability, tuple(float(x) for x in t), tuple(float(x) for x in u),
                tuple(k for k, _, _ in matches))
    finite = u[np.isfinite(u)]
    top = f"largest {float(np.max(finite)):.4g} m" if finite.size else "infinite (too few trials)"
    return tube, f"{len(matches)} matching point(s), U_{pkey} {top} over {t[-1]:.4g} s"


def for_run(path: str, probability: float, running: Mapping[str, Any]) -> Tuple[Optional[Tube], str]:
    """:func:`select` on the table at ``path``; ``(None, reason)`` when it cannot be read."""
    try:
        table = load_table(path)
    except ValueError as exc:
        return None, f"{exc}; no tube in the status"
    tube, msg = select(table, running, probability)
    return tube, f"tube_table {path}: {msg}"


def status(tube: Optional[Tube], t_s: Optional[float], running: bool) -> Dict[str, Any]:
    """The status' tube keys: ``tube_m`` [m] and ``tube_probability`` (``None``: not available), ``has_tube``.

    A tube whose value is not finite now has neither (as on the wire, where both are 0 unless
    ``has_tube``: the typed status and the JSON agree).

    Args:
        tube: the run's tube, or None.
        t_s: reference time from the trajectory's start [s].
        running: the executor tracks (running or paused); else no value.
    """
    val = tube.at(t_s) if tube is not None and running else None
    return {"tube_m": val, "has_tube": val is not None,
            "tube_probability": tube.probability if tube is not None and val is not None else None}
