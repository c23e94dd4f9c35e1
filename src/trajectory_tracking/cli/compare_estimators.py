r"""``compare --estimators``: the pose estimators on the same runs (no ROS needed).

Examples::

    compare --estimators
    compare --estimators orientation,ekf,ekf:use_yaw=1 --trials 200 --jobs 2

Prints the heading error ``|θ − θ̂|`` and the tracking error ``‖z_r − z_b‖`` (RMS / max) per
estimator and cell (noise level of Experiment 4, pose delay, pose drop), with the share of samples
inside the heading assumption of the bound (3.8); writes ``compare_estimators.json`` and
``compare_estimators.md`` (the tables in Markdown) into ``--out-dir``. See
:mod:`trajectory_tracking.estimator_compare` for the conditions and the metrics.
"""

from __future__ import annotations

import json
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from typing import Any, Dict, List, Sequence, Tuple

__all__ = ["DEFAULT_SPECS", "markdown_tables", "run"]

DEFAULT_SPECS = "orientation,two_points,estimate,ekf,ekf:use_yaw=1"
"""The estimators compared by default (the last: the EKF fusing the yaw too)."""


def _work(task: Tuple[Any, ...]) -> Dict[str, Any]:
    from trajectory_tracking.estimator_compare import run_estimator

    spec, traj, n, cells, trials, seed, lim, noise = task
    return run_estimator(spec, traj, n, cells, trials, seed, lim, pose_noise=noise)


def _by_spec(results: Sequence[Dict[str, Any]]) -> Dict[Tuple[str, str], List[Dict[str, Any]]]:
    out: Dict[Tuple[str, str], List[Dict[str, Any]]] = {}
    for r in results:
        out.setdefault((r["trajectory"], r["spec"]), []).extend(r["rows"])
    return out


def format_table(results: Sequence[Dict[str, Any]]) -> str:
    """One line per trajectory, estimator and cell."""
    head = ["trajectory", "estimator", "cell", "heading RMS", "heading max", "RMS e", "max e", "in (3.3)",
            "gated"]
    lines = [head]
    for (traj, spec), rows in _by_spec(results).items():
        for r in rows:
            lines.append([traj, spec, r["cell"], f"{r['heading_rms']:.4f}", f"{r['heading_max']:.4f}",
                          f"{1e3 * r['rms']:.2f}", f"{1e3 * r['max']:.1f}",
                          f"{100 * r['heading_within_assumption']:.1f}%", str(r["rejected_gate"])])
    w = [max(len(x[i]) for x in lines) for i in range(len(head))]
    out = ["  ".join(c.ljust(w[i]) if i < 3 else c.rjust(w[i]) for i, c in enumerate(x)) for x in lines]
    out.insert(1, "  ".join("-" * x for x in w))
    out.append("heading error [rad]; tracking error e in mm (RMS: per trial over time, mean over trials);"
               " in (3.3): samples with |θ − θ̂| <= (d + 1) h n̄_w, the heading assumption of the bound"
               " (3.8); gated: samples the Mahalanobis gate rejected")
    return "\n".join(out)


def markdown_tables(results: Sequence[Dict[str, Any]]) -> str:
    """Markdown: per trajectory and noise level, estimators x (delay, drop): heading / tracking error."""
    parts: List[str] = []
    trajs = list(dict.fromkeys(r["trajectory"] for r in results))
    for traj in trajs:
        levels = sorted({r["noise_n"] for r in results if r["trajectory"] == traj})
        for n in levels:
            rs = [r for r in results if r["trajectory"] == traj and r["noise_n"] == n]
            cols = [(row["delay_s"], row["drop"]) for row in rs[0]["rows"]]
            parts.append(f"**{traj}, n = {n:g}**: heading error RMS (max) in mrad / tracking error RMS (max)"
                         " in mm\n")
            parts.append("| estimator | " + " | ".join(f"δ {d:g} s, drop {100 * p:.0f} %" for d, p in cols)
                         + " |")
            parts.append("|---" * (len(cols) + 1) + "|")
            for r in rs:
                cells = [f"{1e3 * x['heading_rms']:.1f} ({1e3 * x['heading_max']:.0f}) / "
                         f"{1e3 * x['rms']:.2f} ({1e3 * x['max']:.1f})" for x in r["rows"]]
                parts.append(f"| {r['spec']} | " + " | ".join(cells) + " |")
            parts.append("")
    return "\n".join(parts)


def _mocap_noise(text: str) -> Tuple[float, float]:
    """``--mocap-noise SIGMA_M,SIGMA_RAD`` (ParameterError on a malformed one)."""
    from trajectory_tracking.errors import ParameterError

    try:
        a, b = (float(x) for x in text.split(","))
    except ValueError:
        raise ParameterError(f"--mocap-noise: needs SIGMA_M,SIGMA_RAD (two numbers >= 0),"
                             f" got {text!r}") from None
    if not (a >= 0 and b >= 0):
        raise ParameterError(f"--mocap-noise: needs two numbers >= 0, got {text!r}")
    return a, b


def run(args: Any) -> int:
    """``compare --estimators``: ``args`` from :func:`trajectory_tracking.cli.compare.build_parser`."""
    from trajectory_tracking.cli import common
    from trajectory_tracking.errors import require
    from trajectory_tracking.estimator_compare import NOISE_LEVELS, cells, parse_spec

    t0 = time.perf_counter()
    try:
        specs = [x.strip() for x in args.estimators.split(",") if x.strip()]
        for sp in specs:
            parse_spec(sp)
        trajs = [t.strip() for t in args.trajectories.split(",") if t.strip()]
        require(bool(specs) and bool(trajs), "--estimators/--trajectories", "need at least one each")
        require(args.trials >= 1, "--trials", f"must be >= 1, got {args.trials}")
        require(args.jobs >= 1, "--jobs", f"must be >= 1, got {args.jobs}")
        lim = common.limits(args)
        cs = cells()
        noise = _mocap_noise(args.mocap_noise)
        tasks = [(sp, t, n, cs, args.trials, args.seed, lim, noise)
                 for t in trajs for sp in specs for n in NOISE_LEVELS]
        tasks.sort(key=lambda x: -(3.0 if x[0].startswith("ekf") else 1.0))  # the slow ones first
        if args.jobs == 1:
            done = [_work(t) for t in tasks]
        else:
            with ProcessPoolExecutor(max_workers=args.jobs, mp_context=get_context("fork")) as ex:
                done = list(ex.map(_work, tasks))
        order = {(t, sp, n): i for i, (sp, t, n, *_) in enumerate(
            (sp, t, n) for t in trajs for sp in specs for n in NOISE_LEVELS)}
        results = sorted(done, key=lambda r: order[(r["trajectory"], r["spec"], r["noise_n"])])
        wall = time.perf_counter() - t0
        cpu = sum(r["cpu_s"] for r in results)
        args.out_dir.mkdir(parents=True, exist_ok=True)
        with open(args.out_dir / "compare_estimators.json", "w", encoding="utf-8") as fh:
            json.dump({"trials": args.trials, "seed": args.seed, "jobs": args.jobs, "wall_s": wall,
                       "cpu_s": cpu, "results": results}, fh, indent=1)
        (args.out_dir / "compare_estimators.md").write_text(markdown_tables(results), encoding="utf-8")
    except common.INPUT_ERRORS as exc:
        return common.report(exc)
    if not args.quiet:
        print(f"compare --estimators: {len(specs)} estimators x {len(trajs)} trajectories x {len(cs)}"
              f" cells x {args.trials} trials; controller {results[0]['controller']}; seed {args.seed};"
              f" motion-capture noise {noise[0]:g} m, {noise[1]:g} rad")
        print(format_table(results))
        print(f"wall time {wall:.1f} s with {args.jobs} job(s), CPU {cpu:.1f} s in the simulations;"
              f" wrote {args.out_dir / 'compare_estimators.json'} and"
              f" {args.out_dir / 'compare_estimators.md'}")
    return 0
