"""Experiments 6 and 7: intermittent feedback (4.6)/(4.7) on the circle and on the lane change.

Readings taken where the thesis leaves a choice:

- Experiment 6: on the thesis' circle (h = 0.02 s) resampled at h = 0.005 s.
- Experiment 7: the thesis' text gives no numbers ("noise and ε increase per level"); its code's
  levels (:data:`EXP7_LEVELS`: ε and (n̄_v, n̄_w)) are run, read as absolute bounds (m/s, rad/s)
  of a noise uniform in ±n̄ each step, with p = 0 and e(0) = 0.002 m read as a lateral offset of
  the base point at the start (as Experiment 4's); e(0) ≠ 0 keeps ``t_f > t_k`` at ``t_0``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from trajectory_tracking import plotting as pl
from trajectory_tracking import trajectory as trajmod
from trajectory_tracking.experiments.common import (
    INTEGRATOR,
    INTEGRATOR_PROSE,
    LEVEL_COLORS,
    SEED,
    PathLike,
    _offset_start,
    _source,
    _summary,
    _trajectory,
)
from trajectory_tracking.noise import NoiseModel
from trajectory_tracking.progress import Progress
from trajectory_tracking.simulation import SimResult, simulate

# --- Experiment 6: intermittent feedback on the circle (Figs 4.2, 4.3) -------------------------
EXP6_EPSILON_M = 0.2
"""Target radius ε [m]."""
EXP6_NOISE = (0.1, 0.1)
"""n̄_v = 0.1 v_r, n̄_w = 0.1 w_r."""
EXP6_L_M = 0.3
"""Base-point offset ℓ [m]."""
EXP6_P = 0.25
"""Margin p of (4.16)."""
EXP6_H_S = 0.005
"""Step h [s]: the shipped circle resampled (the thesis samples it every 0.005 rad at 1 m/s)."""
EXP6_THETA0_RAD = math.pi / 6
"""Initial heading θ(0) [rad]."""
EXP6_START_OFFSET_M = (1.0, 0.0)
"""Base-point start relative to z_r(0) [m]."""
EXP6_TRIALS = 20
"""Monte Carlo trials (the figures show the first)."""
EXP6_THESIS_CODE_TRIGGERS = 14
"""Communications in the lap of the thesis' code (for comparison)."""

# --- Experiment 7: intermittent lane change, 4 noise levels (Fig 4.4) -------------------------
EXP7_L_M = 2.0
"""Base-point offset ℓ [m] (as Experiment 4)."""
EXP7_P = 0.0
"""Margin p of (4.16) (the thesis' code: p_k = p_min)."""
EXP7_E0_M = 0.002
"""Initial lateral offset ‖e(0)‖ of the base point [m] (the thesis' code)."""
EXP7_LEVELS = ((0.5, 0.01, 0.01), (0.5, 0.03, 0.06), (1.5, 0.03, 0.06), (1.5, 0.07, 0.16))
"""Per level (the thesis' code): (ε [m], n̄_v [m/s], n̄_w [rad/s]), noise uniform in ±n̄ each step."""
EXP7_TRIALS = 20
"""Trials per level."""


def experiment_6_run(
    trials: int = EXP6_TRIALS,
    seed: int = SEED,
    progress: Optional[Callable[[int], None]] = None,
    traj: Any = None,
    integrator: str = INTEGRATOR,
) -> SimResult:
    """The Experiment 6 run: intermittent feedback (4.6)/(4.7) on the circle resampled at h = 0.005 s."""
    traj = trajmod.load("circle") if traj is None else traj
    zb0 = _offset_start(traj, EXP6_START_OFFSET_M, EXP6_THETA0_RAD)  # base-point pose
    noise = NoiseModel(a=EXP6_NOISE[0], b=EXP6_NOISE[1], relative_to="reference")
    return simulate(
        traj,
        "intermittent",
        l=EXP6_L_M,
        dt=EXP6_H_S,
        start_base=zb0,
        noise=noise,
        epsilon=EXP6_EPSILON_M,
        p=EXP6_P,
        trials=trials,
        seed=seed,
        progress=progress,
        integrator=integrator,
    )


def experiment_6(
    out_dir: Path,
    trials: int = EXP6_TRIALS,
    seed: int = SEED,
    quiet: bool = False,
    thesis_data: Optional[PathLike] = None,
    integrator: str = INTEGRATOR,
) -> Dict[str, Any]:
    """Experiment 6, intermittent feedback on the circle.

    Writes ``exp6_error.png`` (thesis Fig 4.2: ‖e‖ with e_upper (4.14) and ε) and
    ``exp6_triggers.png`` (thesis Fig 4.3: the trigger instants and inter-trigger times).
    """
    traj = _trajectory("circle", thesis_data)
    steps = int(traj.duration / EXP6_H_S + 1e-9) + 1
    with Progress(steps, "experiment 6", quiet=quiet) as bar:
        res = experiment_6_run(
            trials, seed, progress=lambda _s: bar.update(), traj=traj, integrator=integrator
        )
    assert res.plans is not None and res.bound is not None
    fig, ax = pl.figure(1, 2, (12, 5))
    pl.plot_paths(ax[0, 0], res, 0)
    tk = res.trigger[0]
    ax[0, 0].plot(res.zb[0, tk, 0], res.zb[0, tk, 1], "v", color="tab:orange", ms=4, label="triggers")
    ax[0, 0].legend(fontsize=8)
    ax[0, 0].set_title("path (trial 1)")
    a = ax[0, 1]
    a.plot(res.t, res.e_norm[0], color="tab:blue", label="simulated $\\|e\\|$")
    a.plot(res.t, res.bound[0], **pl.BOUND_STYLE, label="$e_{upper}$ (4.14)")
    a.axhline(EXP6_EPSILON_M, color="tab:green", ls=":", label=f"ε = {EXP6_EPSILON_M:g} m")
    a.plot(res.t[tk], res.e_norm[0, tk], "v", color="tab:orange", ms=4, label=f"triggers ({int(tk.sum())})")
    a.set_xlabel("t [s]")
    a.set_ylabel("$\\|e\\|$ [m]")
    a.grid(True, alpha=0.3)
    a.legend(fontsize=8)
    a.set_title("tracking error")
    fig.suptitle(
        "Experiment 6 (thesis Fig 4.2): intermittent feedback, ε = 0.2, n̄ = 0.1 (v_r, w_r), p = 0.25;"
        f" {INTEGRATOR_PROSE[integrator]}",
        fontsize=10,
    )
    pl.save(fig, out_dir / "exp6_error.png")
    fig, ax = pl.figure(1, 2, (12, 4))
    tks = res.t[tk]
    ax[0, 0].stem(tks, np.ones_like(tks), basefmt=" ")
    ax[0, 0].set_xlabel("t [s]")
    ax[0, 0].set_yticks([])
    ax[0, 0].set_title(f"trigger instants (trial 1): {len(tks)} communications")
    ax[0, 1].plot(tks[1:], np.diff(tks), "o-", color="tab:orange")
    ax[0, 1].set_xlabel("t [s]")
    ax[0, 1].set_ylabel("$t_{k+1} - t_k$ [s]")
    ax[0, 1].grid(True, alpha=0.3)
    ax[0, 1].set_title("inter-trigger time")
    fig.suptitle(f"Experiment 6 (thesis Fig 4.3): communication instants ({_source(thesis_data)} circle)")
    pl.save(fig, out_dir / "exp6_triggers.png")
    d = _summary(res)[0]
    P = res.plans
    # (4.19) at every trigger: ‖e(t_{k+1})‖ against the plan's guarantee at the sampled instant
    nxt_margin = _next_trigger_margins(res)
    return {
        "experiment": 6,
        "figures": ["exp6_error.png", "exp6_triggers.png"],
        "params": {
            "epsilon": EXP6_EPSILON_M,
            "noise": "n_v = 0.1 v_r, n_w = 0.1 w_r (uniform)",
            "l": EXP6_L_M,
            "p": EXP6_P,
            "h": EXP6_H_S,
            "theta0": EXP6_THETA0_RAD,
            "start_base_offset": EXP6_START_OFFSET_M,
            "trials": trials,
            "seed": seed,
            "integrator": integrator,
            "trajectory": _source(thesis_data),
        },
        "summary": d,
        "triggers_per_lap": [int(n) for n in res.trigger.sum(axis=1)],
        "thesis_code_triggers": EXP6_THESIS_CODE_TRIGGERS,
        "triggers_trial_1": tks.tolist(),
        "triggers_needed_lemma_9": res.extra["triggers_needed"][0],
        "p_bar": res.extra["p_bar"][0],
        "eta1": res.extra["eta1"][0],
        "case1_triggers": int(np.sum(P["case"] == 1)),
        "case2_triggers": int(np.sum(P["case"] == 2)),
        "min_margin_4_19": nxt_margin,
    }


def _next_trigger_margins(res: SimResult) -> Optional[float]:
    """Smallest ``e_upper_k(t_{k+1}) − ‖e(t_{k+1})‖`` over all triggers (≥ 0: (4.19) holds)."""
    if res.plans is None or res.bound is None:
        return None
    P = res.plans
    worst = math.inf
    for i in np.unique(P["trial"]):
        sel = np.nonzero(P["trial"] == i)[0]
        for a, b in zip(sel[:-1], sel[1:]):
            s = int(P["step"][b])
            # the bound in force just before the new trigger, evaluated at its instant
            tau = res.t[s] - P["t_k"][a]
            span = P["t_f"][a] - P["t_k"][a]
            eta1 = res.extra["eta1"][int(res.group[i])]
            ub = (
                P["e_k"][a] - P["b1"][a] * tau + P["b2"][a] * tau * tau
                if tau <= span
                else eta1 * tau + P["b2"][a] * tau * tau
            )
            worst = min(worst, float(ub - res.e_norm[i, s]))
    return None if worst == math.inf else worst


# ------------------------------------------------------------------------------------------------
def exp7_initial_offsets(traj: Any, rows: int, e0: float = EXP7_E0_M) -> np.ndarray:
    """Experiment 7's initial error: the base point ``e0`` to the left of the lane at the start.

    Returns:
        ``(rows, 2)`` base-point displacements [m], for ``simulate(start_offsets=...)``.
    """
    v0 = np.asarray(traj.velocity()[0], dtype=float)
    th0 = math.atan2(v0[1], v0[0])
    normal = np.array([-math.sin(th0), math.cos(th0)])
    return np.tile(e0 * normal, (rows, 1))


def max_error_after_t_n(res: SimResult, needed: int) -> List[Optional[float]]:
    """Per trial, the largest ‖e(t)‖ for ``t ≥ t_N`` (Lemma 9), ``N`` = ``needed`` [m].

    ``t_N`` is the trial's ``N``-th trigger after ``t_0`` (``t_0`` when ``N = 0``); ``None``
    for a trial that never reached it.
    """
    out: List[Optional[float]] = []
    for i in range(res.e_norm.shape[0]):
        steps = np.nonzero(res.trigger[i])[0]
        out.append(float(res.e_norm[i, steps[needed]:].max()) if len(steps) > needed else None)
    return out


def _min_margin_between_triggers(res: SimResult) -> Optional[float]:
    """Smallest ``bound − ‖e‖`` over the samples that are not trigger instants [m] (None: no bound)."""
    if res.bound is None or not bool(res.bound_valid.any()):
        return None
    rows = res.bound_valid
    gap = (res.bound - res.e_norm)[rows][~res.trigger[rows]]
    return float(gap.min()) if gap.size else None


def experiment_7_run(
    eps: float,
    n_v_bar: float,
    n_w_bar: float,
    trials: int = EXP7_TRIALS,
    seed: int = SEED,
    traj: Any = None,
    integrator: str = INTEGRATOR,
    p: float = EXP7_P,
    e0: float = EXP7_E0_M,
    label: Optional[str] = None,
) -> SimResult:
    """One Experiment 7 level: intermittent feedback (4.6)/(4.7), policy (4.18)/(4.22), lane change.

    Args:
        eps: ε [m].
        n_v_bar: n̄_v [m/s] of a noise uniform in ±n̄_v each step (3.1).
        n_w_bar: n̄_w [rad/s], likewise.
        trials: trials.
        seed: seed.
        traj: the lane change (default the shipped one).
        integrator: see :data:`INTEGRATOR`.
        p: margin of (4.16).
        e0: initial lateral offset [m] (:func:`exp7_initial_offsets`).
        label: the group's label.
    """
    traj = trajmod.load("lane_change") if traj is None else traj
    return simulate(
        traj,
        "intermittent",
        l=EXP7_L_M,
        noise=NoiseModel(a=n_v_bar, b=n_w_bar, relative_to="absolute"),
        epsilon=eps,
        p=p,
        trials=trials,
        seed=seed,
        group_labels=None if label is None else [label],
        integrator=integrator,
        start_offsets=exp7_initial_offsets(traj, trials, e0),
    )


def experiment_7(
    out_dir: Path,
    trials: int = EXP7_TRIALS,
    seed: int = SEED,
    quiet: bool = False,
    thesis_data: Optional[PathLike] = None,
    integrator: str = INTEGRATOR,
    levels: Sequence[Tuple[float, float, float]] = EXP7_LEVELS,
) -> Dict[str, Any]:
    """Experiment 7, intermittent lane change (4.6)/(4.7), 4 noise levels: Fig 4.4 (``exp7_lane_change.png``).

    Per level (``levels``: (ε [m], n̄_v [m/s], n̄_w [rad/s]), default the thesis' code's) the
    communications per run, the largest error after Lemma 9's ``t_N`` against ε and the
    crossings of e_upper (4.14).
    """
    traj = _trajectory("lane_change", thesis_data)
    runs = []
    with Progress(len(levels), "experiment 7", quiet=quiet) as bar:
        for i, (eps, nv, nw) in enumerate(levels):
            label = f"level {i + 1}: n̄ = ({nv:g} m/s, {nw:g} rad/s), ε = {eps:g} m"
            runs.append(
                experiment_7_run(eps, nv, nw, trials, seed + i, traj=traj, integrator=integrator, label=label)
            )
            bar.update()
    G = len(runs)
    fig, ax = pl.figure(2, G, (4.2 * G, 7.5))
    out_levels = []
    for gi, res in enumerate(runs):
        eps, nv, nw = levels[gi]
        comm = res.trigger.sum(axis=1)
        needed = int(res.extra["triggers_needed"][0])
        after = max_error_after_t_n(res, needed)
        reached = [a for a in after if a is not None]
        pl.plot_paths(ax[0, gi], res, 0, color=LEVEL_COLORS[gi], equal=False)
        ax[0, gi].set_title(res.group_labels[0], fontsize=9)
        pl.plot_error(ax[1, gi], res, 0, color=LEVEL_COLORS[gi], epsilon=eps, triggers=True)
        ax[1, gi].set_title(
            f"communications per run: {comm.min()}–{comm.max()} (mean {comm.mean():.1f})", fontsize=9
        )
        ax[1, gi].legend(fontsize=7)
        d = _summary(res)[0]
        d.update(
            {
                "epsilon": eps,
                "n_v_bar": nv,
                "n_w_bar": nw,
                "communications_mean": float(comm.mean()),
                "communications_min": int(comm.min()),
                "communications_max": int(comm.max()),
                "steps": res.steps,
                "triggers_needed_lemma_9": needed,
                "trials_reaching_t_N": len(reached),
                "max_error_after_t_N": max(reached) if reached else None,
                "below_epsilon_after_t_N": bool(reached) and max(reached) <= eps,
                # smallest e_upper (4.14) − ‖e‖ between triggers (at a trigger the bound restarts at ‖e‖)
                "min_margin_4_14": _min_margin_between_triggers(res),
            }
        )
        out_levels.append(d)
    fig.suptitle(
        f"Experiment 7 (thesis Fig 4.4): intermittent lane change ({_source(thesis_data)}),"
        f" ℓ = {EXP7_L_M:g} m, p = {EXP7_P:g}, e(0) = {EXP7_E0_M:g} m, {trials} trials per level;"
        f" {INTEGRATOR_PROSE[integrator]}",
        fontsize=10,
    )
    pl.save(fig, out_dir / "exp7_lane_change.png")
    comm_mean = [d["communications_mean"] for d in out_levels]
    # the thesis' observation: at equal ε more noise needs more communications
    same_eps = [
        (a, b) for a in range(G) for b in range(G)
        if levels[a][0] == levels[b][0] and levels[a][1:] < levels[b][1:]
    ]
    return {
        "experiment": 7,
        "figures": ["exp7_lane_change.png"],
        "params": {
            "l": EXP7_L_M,
            "p": EXP7_P,
            "e0": EXP7_E0_M,
            "levels": [list(lv) for lv in levels],
            "levels_fields": ["epsilon [m]", "n_v_bar [m/s]", "n_w_bar [rad/s]"],
            "noise": "uniform in ±n̄ each step, absolute",
            "trials_per_level": trials,
            "seed": seed,
            "h": runs[0].params["h"],
            "integrator": integrator,
            "trajectory": _source(thesis_data),
        },
        "levels": out_levels,
        "communications_per_level": comm_mean,
        "fewer_at_low_noise": bool(same_eps) and all(comm_mean[a] < comm_mean[b] for a, b in same_eps),
        "fewest_at_lowest_noise": bool(comm_mean[0] == min(comm_mean)),
    }
