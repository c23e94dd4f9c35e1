"""Running the experiments: :func:`run` writes each one's ``expN.json``; :func:`headline` sums it up."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Callable, Dict, Optional, Sequence

from trajectory_tracking.errors import require
from trajectory_tracking.experiments.common import (
    EXPERIMENTS,
    INTEGRATOR,
    INTEGRATOR_PROSE,
    SEED,
    PathLike,
    _jsonable,
    _source,
)
from trajectory_tracking.experiments.exp12 import experiment_1, experiment_2
from trajectory_tracking.experiments.exp34 import experiment_3, experiment_4
from trajectory_tracking.experiments.exp67 import experiment_6, experiment_7


def headline(n: int, metrics: Dict[str, Any]) -> str:
    """One line with the experiment's main figures, beside the thesis code's where known."""
    if "skipped" in metrics:
        return ""
    if n == 1:
        return "; ".join(
            f"case {i + 1}: max |e - (2.10)| = {c['max_abs_sim_minus_2_10']:.2g} m"
            for i, c in enumerate(metrics["cases"])
        )
    if n == 2:
        hw = metrics["hardware_run"]
        e, es = hw["hardware_error"], hw["simulation_error"]
        return (
            f"real run, {hw['samples']} steps of {hw['h']:g} s: hardware error RMS {100 * e['rms']:.2f} cm,"
            f" max {100 * e['max']:.2f} cm, final {100 * e['final']:.2f} cm (simulated run: RMS"
            f" {100 * es['rms']:.2f} cm, max {100 * es['max']:.2f} cm)"
        )
    if n == 3:
        c, t = metrics["summary"], metrics["text"]["summary"]
        return (
            f"code's parameters: RMS {c['rms']:.3g} m, max {c['max']:.3g} m, final {c['final']:.3g} m; "
            f"text's: RMS {t['rms']:.3g} m, max {t['max']:.3g} m, final {t['final']:.3g} m"
        )
    if n == 4:
        mm = metrics["mean_max"]
        code = metrics["thesis_code_mean_max_levels_2_4"]
        return (
            f"{metrics['params']['e0']}: mean per-trial max ‖e‖ levels 1-4 = "
            + " / ".join(f"{v:.3f}" for v in mm)
            + " m (thesis code, levels 2-4: "
            + " / ".join(f"{v:.2f}" for v in code)
            + " m)"
        )
    if n == 6:
        tr = metrics["triggers_per_lap"]
        return (
            f"triggers per lap: trial 1 {tr[0]}, min {min(tr)}, max {max(tr)} over {len(tr)} trials"
            f" (thesis code: {metrics['thesis_code_triggers']})"
        )
    if n == 7:
        lv = metrics["levels"]
        return (
            "communications per run, levels 1-4: "
            + " / ".join(f"{d['communications_mean']:.1f}" for d in lv)
            + "; max ‖e‖ after t_N vs ε: "
            + " / ".join(
                f"{d['max_error_after_t_N']:.3f} < {d['epsilon']:g}" if d["below_epsilon_after_t_N"]
                else f"{d['max_error_after_t_N']} vs {d['epsilon']:g} (NOT below)"
                for d in lv
            )
            + " m; (4.14) crossings: "
            + " / ".join(str(d["bound_crossings"]) for d in lv)
        )
    return ""


def run(
    which: Sequence[int],
    out_dir: PathLike,
    logo: Optional[PathLike] = None,
    hardware: Optional[PathLike] = None,
    trials: Optional[int] = None,
    seed: int = SEED,
    quiet: bool = False,
    log: Optional[Callable[[str], None]] = None,
    thesis_data: Optional[PathLike] = None,
    integrator: str = INTEGRATOR,
    e0_zero: bool = False,
) -> Dict[int, Dict[str, Any]]:
    """Run experiments, write their PNGs and ``expN.json`` under ``out_dir``.

    Args:
        which: experiment numbers (subset of :data:`EXPERIMENTS`).
        out_dir: output directory (created).
        logo: the thesis' ``logo.csv`` (Experiment 2; default from ``thesis_data``).
        hardware: the thesis' ``hardware_results.csv`` (Experiment 2; default from ``thesis_data``).
        trials: Monte Carlo trials per level (default: each experiment's constant).
        seed: seed.
        quiet: no progress bar.
        log: called with one line per experiment (and one naming the integrator and trajectories).
        thesis_data: a folder in the thesis-data layout: run on the thesis' own trajectories.
        integrator: default :data:`INTEGRATOR`, the thesis' own update.
        e0_zero: Experiment 4 with e(0) = 0 instead of the random initial offset.

    Returns:
        The metrics per experiment.
    """
    require(integrator in INTEGRATOR_PROSE, "--integrator",
            f"must be one of {', '.join(INTEGRATOR_PROSE)}, got {integrator!r}")
    if thesis_data is not None:
        require(Path(thesis_data).is_dir(), "--thesis-data", f"{thesis_data}: no such directory")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if log is not None:
        log(f"integrator: {integrator}, {INTEGRATOR_PROSE[integrator]}; trajectories: {_source(thesis_data)}")
    results: Dict[int, Dict[str, Any]] = {}
    for n in which:
        require(n in EXPERIMENTS, "experiment", f"must be one of {EXPERIMENTS}, got {n}")
        kw: Dict[str, Any] = {"quiet": quiet, "thesis_data": thesis_data, "integrator": integrator}
        if n in (3, 4, 6, 7):
            kw["seed"] = seed
            if trials is not None:
                kw["trials"] = trials
        if n == 4:
            kw["e0_zero"] = e0_zero
        if n == 1:
            metrics = experiment_1(out, **kw)
        elif n == 2:
            metrics = experiment_2(out, logo=logo, hardware=hardware, **kw)
        else:
            metrics = {3: experiment_3, 4: experiment_4, 6: experiment_6, 7: experiment_7}[n](out, **kw)
        metrics = _jsonable(metrics)
        (out / f"exp{n}.json").write_text(
            json.dumps(metrics, indent=2, ensure_ascii=False) + "\n", encoding="utf-8"
        )
        results[n] = metrics
        if log is not None:
            if "skipped" in metrics:
                log(f"experiment {n}: skipped: {metrics['skipped']}")
            else:
                log(f"experiment {n}: wrote {', '.join(metrics['figures'])} and exp{n}.json in {out}")
                line = headline(n, metrics)
                if line:
                    log(f"experiment {n}: {line}")
    return results
