"""The executor's error norm against the bound in force, from a bag's recorded status.

:func:`plot_status` draws ``e_norm`` and ``bound`` of ``/executor/status`` (the typed
``TrackingStatus``, or an old bag's JSON status: :func:`trajectory_tracking.bagio.status_dicts`)
against the time since the run started. It mirrors the thesis' error-versus-bound figures:
Fig. 3.2 (closed loop: ``‖e‖`` inside the bound (3.8)) and, for a triggered controller, Figs. 4.2 and
4.3 (``‖e‖`` under ``e_upper`` (4.14)). ``report BAG --plot-status PNG`` writes it; headless
(matplotlib's Agg backend).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, Dict, List, Tuple, Union

import numpy as np

from . import bagio
from .bagio import BagData
from .controllers import registry
from .errors import TrackingError

PathLike = Union[str, "os.PathLike[str]"]

FIG_SIZE_IN = (7.0, 3.5)
"""Figure size [in]."""

FIG_DPI = 110
"""Resolution of the PNG [dots per inch]."""

RUN_STATES = ("running", "paused", "stale_pose", "suspended")
"""States during which the status has an error and a bound (a run in progress)."""


def status_series(bag: BagData) -> Dict[str, Any]:
    """The status' ``e_norm`` and ``bound`` [m] against the time since the run's start [s].

    Args:
        bag: from :func:`bagio.read_bag` with ``/executor/status`` (and ``status_json``).

    Returns:
        ``t`` [s] (status stamp minus the first status of a run in progress), ``e_norm``,
        ``bound`` [m] (NaN: not available), ``controller`` and ``source`` (the status' type).

    Raises:
        TrackingError: no status, or no status of a run in progress.
    """
    _, dicts = bagio.status_dicts(bag)
    rows: List[Tuple[float, float, float]] = []
    for d in dicts:
        if d.get("state") in RUN_STATES and d.get("ros_time") is not None:
            rows.append((float(d["ros_time"]), _num(d.get("e_norm")), _num(d.get("bound"))))
    if not rows:
        raise TrackingError(f"{bag.path}: no /executor/status of a run in progress (state running)")
    a = np.asarray(rows, dtype=float)
    controller = next((str(d["controller"]) for d in reversed(dicts) if d.get("controller")), "?")
    return {"t": a[:, 0] - a[0, 0], "e_norm": a[:, 1], "bound": a[:, 2], "controller": controller,
            "source": bag.types.get(bagio.STATUS, "none")}


def _num(v: Any) -> float:
    """A finite number, else NaN (not available)."""
    ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
    return float(v) if ok else math.nan


def plot_status(bag: BagData, path: PathLike, title: str = "") -> Path:
    """Write the PNG of ``e_norm`` and ``bound`` (see the module docstring) to ``path``.

    Args:
        bag: the recording.
        path: the PNG to write (its folder is created).
        title: the figure's title (default: the bag's file name and controller).

    Returns:
        The file written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = status_series(bag)
    fig, ax = plt.subplots(figsize=FIG_SIZE_IN)
    law = "e_upper (4.14)" if registry.triggers(s["controller"]) else "(3.8)"
    ax.plot(s["t"], s["e_norm"], color="tab:blue", lw=1.1, label="e_norm: $\\|z_r - \\hat z_b\\|$")
    if np.any(np.isfinite(s["bound"])):
        ax.step(s["t"], s["bound"], where="post", color="tab:red", lw=1.3, label=f"bound in force {law}")
    else:
        ax.plot([], [], color="tab:red", lw=1.3, label="bound: none holds")
    finite = np.concatenate([s["e_norm"][np.isfinite(s["e_norm"])], s["bound"][np.isfinite(s["bound"])]])
    ax.set_ylim(0.0, float(np.max(finite)) * 1.1 if finite.size else 1.0)
    ax.set_xlabel("time since the start [s]")
    ax.set_ylabel("[m]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    name = Path(bag.path).name
    ax.set_title(title or f"{name}: executor/status ({s['controller']}), error norm and bound", fontsize=9)
    fig.tight_layout()
    out = Path(os.fspath(path))
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=FIG_DPI)
    plt.close(fig)
    return out
