"""Headless matplotlib figures of simulation results (Agg backend, PNG files).

Bounds are drawn only where they exist (``SimResult.bound_valid``): a missing guarantee is
left out of the figure (and named in the legend), never drawn as NaN. The exact solution
(2.10) is labelled as such (it is not an upper bound; the legend gives the simulated error's
largest deviation from it). Where the simulated error crosses an upper bound ((3.8), (4.14)),
as it does within the discretisation where the bound is 0, the allowance
``SimResult.discretisation_allowance`` is drawn as a band above the bound, so a crossing within
it does not read as a violation.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Optional, Sequence, Union

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from trajectory_tracking.controllers import registry
from trajectory_tracking.simulation import ALLOWANCE_FORMULA, INTEGRATOR_NAMES, SimResult

FIG_DPI = 110
"""Resolution of the saved PNGs [dots per inch]."""

MAX_TRIALS_DRAWN = 20
"""At most this many trials are drawn per group (the statistics use all of them)."""

REF_STYLE = {"color": "k", "lw": 1.2, "ls": "--", "label": "reference $z_r$"}
BOUND_STYLE = {"color": "tab:red", "lw": 1.4}
ALLOWANCE_STYLE = {"color": "tab:red", "alpha": 0.15, "lw": 0}
EXACT_STYLE = {"color": "tab:red", "lw": 1.4, "ls": "--"}
PathLike = Union[str, Path]


def _triggered(res: SimResult) -> bool:
    """Whether the run's controller gets the state at triggers (its bound restarts there)."""
    return registry.get(res.controller).measures.triggers


def _rows(res: SimResult, group: Optional[int]) -> np.ndarray:
    idx = np.arange(res.trials) if group is None else np.nonzero(res.group == group)[0]
    return idx[:MAX_TRIALS_DRAWN]


def plot_paths(ax: Any, res: SimResult, group: Optional[int] = None, color: str = "tab:blue",
               label: str = "base point $z_b$", reference: bool = True, equal: bool = True) -> None:
    """Reference and base-point paths (x-y plane) of up to ``MAX_TRIALS_DRAWN`` trials.

    ``equal=False`` leaves the aspect free (long thin paths such as the lane change).
    """
    if reference:
        ax.plot(res.zr[:, 0], res.zr[:, 1], **REF_STYLE)
    rows = _rows(res, group)
    alpha = 1.0 if len(rows) == 1 else 0.35
    for n, i in enumerate(rows):
        ax.plot(res.zb[i, :, 0], res.zb[i, :, 1], color=color, lw=1.0, alpha=alpha,
                label=label if n == 0 else None)
    if len(rows):
        ax.plot(res.zb[rows[0], 0, 0], res.zb[rows[0], 0, 1], "o", color=color, ms=5)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if equal:
        ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)


def plot_error(ax: Any, res: SimResult, group: Optional[int] = None, color: str = "tab:blue",
               label: str = "simulated $\\|e\\|$", bound_label: Optional[str] = None,
               epsilon: Optional[float] = None, triggers: bool = False) -> None:
    """``‖e(t)‖`` of the trials with the guarantee where it exists (and ε, trigger instants)."""
    rows = _rows(res, group)
    alpha = 1.0 if len(rows) == 1 else 0.35
    for n, i in enumerate(rows):
        ax.plot(res.t, res.e_norm[i], color=color, lw=1.0, alpha=alpha, label=label if n == 0 else None)
    if len(rows):
        valid = rows[res.bound_valid[rows]] if res.bound is not None else rows[:0]
        why = sorted({res.bound_reason[int(g)] for g in np.unique(res.group[rows])} - {""})
        if len(valid) and bool(res.bound_exact[valid].all()):
            plot_exact(ax, res, valid, label=bound_label)
        elif len(valid) and res.bound is not None:
            lab = bound_label or f"bound {res.bound_kind}"
            if _triggered(res):  # the bound restarts at each trial's triggers
                drawn = valid[:1]
                env = res.bound[valid[0]]
            else:
                drawn = valid
                env = res.bound[valid].max(axis=0)
            ax.plot(res.t, env, label=lab, **BOUND_STYLE)
            plot_allowance(ax, res, drawn, env, group)
        elif why:  # the bound does not exist (e.g. Lemma 6's constants): say so, draw nothing
            ax.plot([], [], " ", label=f"no {res.bound_kind or 'bound'}: see JSON")
    if epsilon is not None:
        ax.axhline(epsilon, color="tab:green", ls=":", lw=1.2, label=f"ε = {epsilon:g} m")
    if triggers and len(rows):
        i = rows[0]
        tk = res.t[res.trigger[i]]
        ax.plot(tk, res.e_norm[i, res.trigger[i]], "v", color="tab:orange", ms=4,
                label=f"triggers ({len(tk)})")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("$\\|e\\|$ [m]")
    ax.grid(True, alpha=0.3)


def plot_exact(ax: Any, res: SimResult, rows: np.ndarray, label: Optional[str] = None,
               color: str = "tab:red") -> None:
    """The exact continuous-time error (2.10) of ``rows``, with the simulated deviation in the legend."""
    assert res.bound is not None
    ax.plot(res.t, res.bound[rows[0]], **dict(EXACT_STYLE, color=color),
            label=label or "(2.10): exact error in continuous time")
    dev = float(np.abs(res.e_norm[rows] - res.bound[rows]).max())
    ax.plot([], [], " ", label=f"|‖e‖ − (2.10)| ≤ {dev:.2g} m: "
            f"{INTEGRATOR_NAMES.get(res.integrator, res.integrator)}, h = {res.params['h']:g} s")


def plot_allowance(ax: Any, res: SimResult, rows: np.ndarray, env: np.ndarray,
                   group: Optional[int] = None) -> bool:
    """Band ``[env, env + allowance]`` above an upper bound, drawn only where the error crosses it.

    Args:
        ax: the axes.
        res: the result.
        rows: the trials whose bound ``env`` is (their envelope).
        env: the drawn bound [m], ``(S,)``.
        group: the group, whose trials (all of them, not only those drawn) decide whether the
            bound is crossed.

    Returns:
        Whether the band was drawn (the bound is crossed somewhere, e.g. where it is 0).
    """
    assert res.bound is not None
    sel = np.zeros(res.trials, dtype=bool)
    sel[rows] = True
    if group is not None and not _triggered(res):
        sel |= (res.group == group) & res.bound_valid & ~res.bound_exact
    if res.bound_violations(sel, allowance=False) == 0:
        return False
    top = env + res.discretisation_allowance[rows].max(axis=0)
    name = INTEGRATOR_NAMES.get(res.integrator, res.integrator)
    formula = ALLOWANCE_FORMULA.get(res.integrator, "")
    ax.fill_between(res.t, env, top, label=f"+ {name} discretisation allowance {formula}",
                    **ALLOWANCE_STYLE)
    return True


def plot_velocities(ax_v: Any, ax_w: Any, res: SimResult, group: Optional[int] = None,
                    color: str = "tab:blue") -> None:
    """Commanded ``v``, ``w`` with the guaranteed bounds ((2.15)/(4.25)) and the robot limits."""
    rows = _rows(res, group)
    alpha = 1.0 if len(rows) == 1 else 0.35
    for i in rows:
        ax_v.plot(res.t, res.v[i], color=color, lw=0.9, alpha=alpha)
        ax_w.plot(res.t, res.w[i], color=color, lw=0.9, alpha=alpha)
    for ax, bnd, lim, unit in ((ax_v, res.v_bound, None if res.limits is None else res.limits[0], "m/s"),
                               (ax_w, res.w_bound, None if res.limits is None else res.limits[1], "rad/s")):
        if bnd is not None and len(rows):
            b = bnd[rows].max(axis=0)
            ax.plot(res.t, b, label="guaranteed bound", **BOUND_STYLE)
            ax.plot(res.t, -b, **BOUND_STYLE)
        if lim is not None:
            ax.axhline(lim, color="0.3", ls=":", lw=1.0, label=f"limit {lim:g} {unit}")
            ax.axhline(-lim, color="0.3", ls=":", lw=1.0)
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("t [s]")
    ax_v.set_ylabel("v [m/s]")
    ax_w.set_ylabel("w [rad/s]")


def save(fig: Any, path: PathLike) -> Path:
    """Save ``fig`` as PNG at ``path`` (parents created) and close it."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, dpi=FIG_DPI, bbox_inches="tight")
    plt.close(fig)
    return p


def figure(nrows: int = 1, ncols: int = 1, size: Sequence[float] = (6.4, 4.8)) -> Any:
    """A new figure and axes array (``squeeze=False``)."""
    return plt.subplots(nrows, ncols, figsize=tuple(size), squeeze=False, constrained_layout=True)


def plot_run(res: SimResult, path: PathLike, title: str = "", epsilon: Optional[float] = None) -> Path:
    """Overview of one run: paths, ``‖e‖`` with its bound, ``v`` and ``w`` with theirs.

    Args:
        res: the result.
        path: PNG file.
        title: figure title.
        epsilon: draw ε on the error plot (intermittent).

    Returns:
        The written path.
    """
    fig, ax = figure(2, 2, (11.0, 8.0))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    groups = range(len(res.group_labels))
    for gi in groups:
        c = colors[gi % len(colors)]
        lab = res.group_labels[gi] if len(res.group_labels) > 1 else "base point $z_b$"
        plot_paths(ax[0, 0], res, gi, color=c, label=lab, reference=gi == 0)
        elab = lab if len(res.group_labels) > 1 else "simulated $\\|e\\|$"
        plot_error(ax[0, 1], res, gi, color=c, label=elab,
                   epsilon=epsilon if gi == 0 else None,
                   triggers=_triggered(res) and gi == 0)
        plot_velocities(ax[1, 0], ax[1, 1], res, gi, color=c)
    for a in (ax[0, 0], ax[0, 1]):
        a.legend(fontsize=8)
    ax[1, 0].legend(fontsize=8, loc="upper right")
    ax[0, 0].set_title("paths")
    ax[0, 1].set_title("tracking error")
    ax[1, 0].set_title("linear velocity")
    ax[1, 1].set_title("angular velocity")
    if title:
        fig.suptitle(title)
    return save(fig, path)
