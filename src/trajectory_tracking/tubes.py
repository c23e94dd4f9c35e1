"""Probabilistic error tubes: the ``p``-quantile of ``‖e(t)‖`` with a distribution-free confidence bound.

The worst-case tubes of the thesis ((3.8) for (3.2), (4.14) for the intermittent controller)
hold for every noise sequence allowed by (3.1). A Monte Carlo run (:mod:`trajectory_tracking.
montecarlo`) gives, at each step ``t``, the empirical distribution of ``‖e(t)‖`` over ``n``
trials; the tube of probability ``p`` is its ``p``-quantile ``q_p(t)``, and its upper
confidence bound ``U_p(t)`` satisfies ``P(q_p(t) ≤ U_p(t)) ≥ 1 − α`` whatever the distribution:

- ``"binomial"`` (order statistic, Clopper–Pearson on the exceedance): ``U_p`` is the ``r``-th
  smallest sample, ``r − 1`` the ``(1 − α)``-quantile of ``Binomial(n, p)``; the number of samples
  below ``q_p`` is binomial, so ``P(X_(r) < q_p) ≤ α``;
- ``"dkw"`` (Dvoretzky–Kiefer–Wolfowitz): ``sup |F_n − F| ≤ ε = sqrt(ln(2/α) / (2n))`` with
  probability ``1 − α``, so the empirical ``(p + ε)``-quantile bounds ``q_p`` (only when
  ``p + ε < 1``: at ``p = 0.999`` it needs ``n`` above ~1.9·10⁶ for ``α = 0.05``).

``simultaneous=True`` gives the confidence for all steps together (Bonferroni: ``α / S`` at each
of the ``S`` steps). Quantiles are read from the run's histograms: each is at most
:data:`~trajectory_tracking.montecarlo.QUANTILE_REL_ERROR` above the exact order statistic, never
below it, so the bound stays a bound.
"""

from __future__ import annotations

import math
from typing import Any, Dict, List, Optional, Sequence

import numpy as np

from trajectory_tracking.errors import require
from trajectory_tracking.montecarlo import E_MIN_M, MonteCarloStats, quantile_from_counts

METHODS = ("binomial", "dkw")
"""Confidence methods of :func:`tube`."""

PROBABILITIES = (0.99, 0.999)
"""The tubes' default probabilities."""


def binomial_rank(n: int, p: float, alpha: float) -> int:
    """Smallest ``r`` with ``P(Binomial(n, p) ≤ r − 1) ≥ 1 − α`` (``n + 1``: no bound from ``n`` samples)."""
    from scipy.stats import binom

    r = int(binom.ppf(1.0 - alpha, n, p)) + 1
    while r > 1 and binom.cdf(r - 2, n, p) >= 1.0 - alpha:  # ppf's float rounding
        r -= 1
    return min(r, n + 1)


def dkw_epsilon(n: int, alpha: float) -> float:
    """The DKW band half-width ``sqrt(ln(2/α) / (2n))``."""
    return math.sqrt(math.log(2.0 / alpha) / (2.0 * n))


def tube(stats: MonteCarloStats, p: float, confidence: float = 0.95, method: str = "binomial",
         simultaneous: bool = True) -> Dict[str, Any]:
    """The ``p``-tube of a run: per step the empirical quantile and its upper confidence bound [m].

    Returns:
        ``t`` [s], ``quantile`` and ``upper`` ``(S,)`` [m] (``upper`` is ``inf`` where ``n`` is too
        small for the confidence), the ``rank`` used, ``alpha_step``, and the settings.
    """
    require(0.0 < p < 1.0, "p", f"must be in (0, 1), got {p!r}")
    require(0.0 < confidence < 1.0, "confidence", f"must be in (0, 1), got {confidence!r}")
    require(method in METHODS, "method", f"must be one of {', '.join(METHODS)}, got {method!r}")
    n, S = stats.n, len(stats.t)
    alpha = (1.0 - confidence) / (S if simultaneous else 1)
    if method == "binomial":
        rank = binomial_rank(n, p, alpha)
    else:
        level = p + dkw_epsilon(n, alpha)
        rank = math.ceil(level * n) if level < 1.0 else n + 1
    upper = quantile_from_counts(stats.e_hist, np.full(S, rank))
    return {"t": stats.t, "quantile": stats.quantile(p), "upper": upper, "rank": rank, "n": n, "p": p,
            "confidence": confidence, "method": method, "simultaneous": simultaneous, "alpha_step": alpha}


def tightness(stats: MonteCarloStats, tb: Dict[str, Any]) -> Dict[str, float]:
    """How much tighter the tube's bound is than the worst-case bound ((3.8)/(4.14)), over the run.

    Returns:
        ``tube_max_m`` (largest ``U_p``), ``bound_max_m`` (largest worst-case bound, NaN without
        one), ``ratio_of_max`` (their ratio) and ``ratio_median`` (median over the steps of the
        per-step ratio bound / ``U_p``).
    """
    up = np.asarray(tb["upper"])
    out = {"tube_max_m": float(up.max()), "bound_max_m": math.nan, "ratio_of_max": math.nan,
           "ratio_median": math.nan}
    if stats.bound_max is not None and np.all(np.isfinite(up)):
        b = stats.bound_max
        out["bound_max_m"] = float(b.max())
        out["ratio_of_max"] = float(b.max() / up.max())
        out["ratio_median"] = float(np.median(b / np.maximum(up, 1e-12)))
    return out


def below_floor(st: MonteCarloStats) -> bool:
    """Whether every trial's largest error lies below the histogram's first edge ``E_MIN_M``.

    Its tubes would read ``E_MIN_M`` (the floor), not the error: a panel says so instead of drawing them.
    """
    return st.summary_max.get("max", math.inf) < E_MIN_M


def plot_tubes(levels: Sequence[MonteCarloStats], labels: Sequence[str], path: str,
               probabilities: Sequence[float] = PROBABILITIES, confidence: float = 0.95,
               title: str = "") -> List[Dict[str, Any]]:
    """One panel a level: the ``p``-tubes (quantile and its bound), the largest error, the worst case.

    The probabilistic counterpart of the thesis' Fig 3.3 (Experiment 4's error against (3.8)).
    Writes ``path`` (headless matplotlib) and returns the tubes drawn.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(levels), figsize=(4.2 * len(levels), 3.6), squeeze=False)
    drawn: List[Dict[str, Any]] = []
    for ax, st, lab in zip(axes[0], levels, labels):
        largest = st.summary_max.get("max", math.inf)
        if below_floor(st):  # every sample under the histogram's first edge: say so, draw no tube
            note = f"every trial's ‖e(t)‖ ≤ {largest:.1e} m\n(below the {E_MIN_M:.0e} m histogram floor)"
            ax.text(0.5, 0.5, note, transform=ax.transAxes, ha="center", va="center", fontsize=8)
            ax.set_title(f"{lab} ({st.n:,} trials)", fontsize=9)
            ax.set_xlabel("t [s]")
            ax.set_xlim(float(st.t[0]), float(st.t[-1]))
            ax.set_yticks([])
            drawn.extend(tube(st, p, confidence) for p in probabilities)
            continue
        top = st.quantile(1.0)
        ax.plot(st.t, top, color="0.4", lw=0.8, label="largest ‖e‖")
        for p, col in zip(probabilities, ("tab:blue", "tab:red", "tab:green")):
            tb = tube(st, p, confidence)
            drawn.append(tb)
            ax.plot(st.t, tb["quantile"], color=col, lw=1.0, ls="--", label=f"q_{p:g}")
            ax.plot(st.t, np.where(np.isfinite(tb["upper"]), tb["upper"], np.nan), color=col, lw=1.6,
                    label=f"q_{p:g} bound ({confidence:.0%})")
        if st.bound_max is not None:
            ax.plot(st.t, st.bound_max, color="k", lw=1.6, label=f"worst case {st.bound_kind}")
        else:
            ax.text(0.02, 0.02, f"no {st.bound_kind or 'worst-case'} bound", transform=ax.transAxes,
                    fontsize=7)
        ax.set_yscale("log")
        ax.set_title(f"{lab} ({st.n:,} trials)", fontsize=9)
        ax.set_xlabel("t [s]")
        ax.grid(True, which="both", lw=0.3)
    axes[0][0].set_ylabel("‖e(t)‖ [m]")
    axes[0][-1].legend(fontsize=6, loc="upper right")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return drawn


def experiment_4_tubes(trials: int, seed: int, chunk: Optional[int] = None, progress: bool = True
                       ) -> List[MonteCarloStats]:
    """Experiment 4's four levels (lane change, (3.2)/(3.6), the thesis' random ``e(0)``), ``trials`` each.

    Each level is its own streaming run (seed ``seed + level``), ``e(0)`` as
    :func:`~trajectory_tracking.experiments.exp34.exp4_initial_offsets` reads it.
    """
    from trajectory_tracking import montecarlo, trajectory
    from trajectory_tracking.experiments import exp34
    from trajectory_tracking.experiments.common import INTEGRATOR

    traj = trajectory.load("lane_change")
    out = []
    for i, (nz, d, n) in enumerate(zip(exp34.exp4_noise_levels(), exp34.EXP4_DELAY_STEPS, exp34.EXP4_N)):
        out.append(montecarlo.run(
            traj, "robust", trials=trials, seed=seed + i, chunk=chunk, progress=progress,
            e0_m=exp34.EXP4_E0_FACTOR * exp34.EXP4_E0_FRACTION * n, label=f"level {i + 1}",
            l=exp34.EXP4_L_M, k=exp34.EXP4_K, m=exp34.EXP4_M, dt=exp34.EXP4_H_S, noise=nz, delay_steps=d,
            integrator=INTEGRATOR))
    return out


def experiment_7_tubes(trials: int, seed: int, chunk: Optional[int] = None, progress: bool = True
                       ) -> List[MonteCarloStats]:
    """Experiment 7's four levels (lane change, intermittent (4.6)/(4.7), worst case (4.14)), ``trials`` each.

    The thesis' code's levels (ε, n̄_v, n̄_w) and fixed ``e(0)``
    (:func:`~trajectory_tracking.experiments.exp67.exp7_initial_offsets`), seed ``seed + level``.
    """
    from trajectory_tracking import montecarlo, trajectory
    from trajectory_tracking.experiments import exp67
    from trajectory_tracking.experiments.common import INTEGRATOR
    from trajectory_tracking.noise import NoiseModel

    traj = trajectory.load("lane_change")
    out = []
    for i, (eps, nv, nw) in enumerate(exp67.EXP7_LEVELS):
        out.append(montecarlo.run(
            traj, "intermittent", trials=trials, seed=seed + i, chunk=chunk, progress=progress,
            e0_m=exp67.EXP7_E0_M, e0_random=False, label=f"level {i + 1}", l=exp67.EXP7_L_M,
            noise=NoiseModel(a=nv, b=nw, relative_to="absolute"), epsilon=eps, p=exp67.EXP7_P,
            integrator=INTEGRATOR))
    return out
