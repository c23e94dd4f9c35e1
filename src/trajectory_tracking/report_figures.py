"""The figures of a recorded run's report (matplotlib, imported when drawing; no ROS).

What they show is measured by :func:`trajectory_tracking.report.analyse`; :func:`write_figures`
is re-exported by :mod:`trajectory_tracking.report`, the module callers import.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, List, Optional, Union

import numpy as np

if TYPE_CHECKING:
    from .report import Report, Series

PathLike = Union[str, "os.PathLike[str]"]

def _axes_path(ax: Any, s: Series) -> None:
    ax.plot(s.ref_xy[:, 0], s.ref_xy[:, 1], "k--", lw=1.2, label="reference $z_r$")
    ax.plot(
        s.pose_xy[:, 0],
        s.pose_xy[:, 1],
        ".-",
        color="tab:blue",
        lw=0.8,
        ms=2.5,
        label="measured $z_b$ (mocap)",
    )
    if s.odom_xy is not None:
        ax.plot(
            s.odom_xy[:, 0], s.odom_xy[:, 1], color="tab:green", lw=0.8, alpha=0.7, label="true $z_b$ (odom)"
        )
    ax.plot(s.pose_xy[0, 0], s.pose_xy[0, 1], "o", color="tab:blue", ms=5)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    ax.set_title("path")


def _axes_error(ax: Any, s: Series, eps: float) -> None:
    ax.plot(s.t_err, s.err, ".-", color="tab:blue", lw=0.9, ms=2.5, label="$\\|e\\|$ measured")
    if s.t_status.size:
        if np.any(~np.isnan(s.e_norm)):
            ax.plot(s.t_status, s.e_norm, color="tab:orange", lw=0.8, alpha=0.8, label="executor's estimate")
        if np.any(~np.isnan(s.bound)):
            ax.step(s.t_status, s.bound, where="post", color="tab:red", lw=1.3, label="bound in force")
        else:
            ax.plot([], [], color="tab:red", lw=1.3, label="bound: none holds")
    ax.axhline(eps, color="tab:purple", ls=":", lw=1.2, label=f"ε = {eps:g} m")
    top = float(np.max(s.err)) * 1.3 + 1e-3
    ax.set_ylim(0, max(top, eps * 1.5))
    ax.set_xlabel("t [s]")
    ax.set_ylabel("$\\|e\\|$ [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="upper right")
    ax.set_title("tracking error")


def _axes_vel(
    ax: Any,
    t: np.ndarray,
    x: np.ndarray,
    limit: float,
    bound: Optional[np.ndarray],
    name: str,
    unit: str,
    law: str = "(2.15)",
) -> None:
    if t.size:
        ax.plot(t, np.abs(x), color="tab:blue", lw=0.8, label=f"|{name}| commanded")
        if bound is not None and np.any(~np.isnan(bound)):
            ax.plot(t, bound, color="tab:red", lw=0.9, alpha=0.8, label=f"bound {law}")
    else:
        ax.text(0.5, 0.5, "no cmd_vel in the bag", ha="center", va="center", transform=ax.transAxes)
    ax.axhline(limit, color="k", ls="--", lw=1.0, label=f"limit {limit:g} {unit}")
    ax.set_ylim(0, limit * 1.25)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"|{name}| [{unit}]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="upper right")


def _axes_triggers(ax: Any, s: Series) -> None:
    drawn = False
    if s.t_requests.size:
        ax.eventplot([s.t_requests], lineoffsets=[1.0], linelengths=[0.6], colors=["tab:orange"])
        drawn = True
    if s.t_delivered.size:
        ax.eventplot([s.t_delivered], lineoffsets=[0.0], linelengths=[0.6], colors=["tab:blue"])
        drawn = True
    ax.set_yticks([0.0, 1.0])
    ax.set_yticklabels(["delivered", "requested"])
    ax.set_ylim(-0.6, 1.6)
    ax.set_xlabel("t [s]")
    if s.t_tx.size:
        ax2 = ax.twinx()
        ax2.step(s.t_tx, s.tx, where="post", color="tab:green", lw=1.0)
        ax2.set_ylabel("transmissions", color="tab:green")
    if not drawn:
        ax.text(0.5, 0.5, "no link topics in the bag", ha="center", va="center", transform=ax.transAxes)
    ax.grid(True, axis="x", alpha=0.3)
    ax.set_title("communication (triggers)")


def write_figures(report: Report, out_dir: PathLike, title: str = "") -> List[Path]:
    """PNG figures of a report: ``report.png`` (overview) and one file per panel.

    Files: ``report_path.png``, ``report_error.png``, ``report_velocity.png``,
    ``report_triggers.png``, ``report.png`` (all four).

    Returns:
        The written files.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(os.fspath(out_dir))
    out.mkdir(parents=True, exist_ok=True)
    s, m = report.series, report.metrics
    eps = float(m["epsilon_m"])
    written: List[Path] = []

    def save(fig: Any, name: str) -> None:
        fig.tight_layout()
        path = out / name
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)

    fig, ax = plt.subplots(figsize=(5.5, 5))
    _axes_path(ax, s)
    save(fig, "report_path.png")
    fig, ax = plt.subplots(figsize=(7, 3.5))
    _axes_error(ax, s, eps)
    save(fig, "report_error.png")
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    _axes_vel(a1, s.t_cmd, s.v, m["v_max_mps"], s.v_bound, "v", "m/s", s.velocity_law)
    _axes_vel(a2, s.t_cmd, s.w, m["w_max_radps"], s.w_bound, "w", "rad/s", s.velocity_law)
    a1.set_title("commands against limits and bounds")
    save(fig, "report_velocity.png")
    fig, ax = plt.subplots(figsize=(7, 2.6))
    _axes_triggers(ax, s)
    save(fig, "report_triggers.png")

    fig = plt.figure(figsize=(12, 8))
    gs = fig.add_gridspec(3, 2)
    _axes_path(fig.add_subplot(gs[0:2, 0]), s)
    _axes_error(fig.add_subplot(gs[0, 1]), s, eps)
    _axes_vel(fig.add_subplot(gs[1, 1]), s.t_cmd, s.v, m["v_max_mps"], s.v_bound, "v", "m/s", s.velocity_law)
    _axes_vel(
        fig.add_subplot(gs[2, 1]), s.t_cmd, s.w, m["w_max_radps"], s.w_bound, "w", "rad/s", s.velocity_law
    )
    _axes_triggers(fig.add_subplot(gs[2, 0]), s)
    head = title or m["bag"]
    fig.suptitle(
        f"{head}: controller {m['controller'] or '?'}, RMS {m['rms_error_m'] * 100:.2f} cm, "
        f"max {m['max_error_m'] * 100:.2f} cm, final {m['final_error_m'] * 100:.2f} cm, "
        f"transmissions {m['transmissions']}",
        fontsize=10,
    )
    save(fig, "report.png")
    return written
