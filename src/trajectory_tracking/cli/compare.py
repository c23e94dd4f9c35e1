r"""``compare``: every registered controller on the same trajectories and conditions (no ROS needed).

Examples::

    compare --trials 200
    compare --trajectories circle_tb3 --controllers robust,kanayama,mpc --trials 50 --jobs 2

Prints one table (per trajectory, condition and controller: RMS, max and final error; the share
of samples inside the (3.8)/(4.14) bound where it applies; limit violations and the saturated
share; transmissions; compute time per step), writes ``compare.json`` and ``compare.png`` into
``--out-dir``. Robot: the TurtleBot3 Burger unless ``--v-max``/``--w-max``/``--l`` say otherwise.
See :mod:`trajectory_tracking.compare` for the conditions and the metrics.

Exit status: 0 on success, 2 on a bad parameter or input.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

from trajectory_tracking.cli import common

__all__ = ["build_parser", "format_table", "main", "plot_comparison"]

#: Expected relative cost of a controller's run, to start the slow ones first.
_COST = {"mpc": 5.0, "intermittent": 3.0, "robust": 2.0, "kanayama": 2.0, "pure_pursuit": 2.0}


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``compare``."""
    from trajectory_tracking.cli.compare_estimators import DEFAULT_SPECS
    from trajectory_tracking.compare import DEFAULT_TRAJECTORIES
    from trajectory_tracking.controllers import registry

    p = common.Parser(prog="compare", description=__doc__.split("\n")[0],
                      formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--trajectories", default=",".join(DEFAULT_TRAJECTORIES),
                   help="comma-separated shipped names or CSV files")
    p.add_argument("--controllers", default=",".join(registry.NAMES),
                   help=f"comma-separated, from: {', '.join(registry.NAMES)} (default all)")
    p.add_argument("--estimators", nargs="?", default=None, metavar="SPECS", const=DEFAULT_SPECS,
                   help="compare the pose estimators instead (NAME or NAME:PARAM=VALUE:..., comma-separated;"
                        " alone: all, and the EKF with the yaw): trajectory circle_tb3 unless --trajectories")
    p.add_argument("--mocap-noise", default="0.001,0.01", metavar="SIGMA_M,SIGMA_RAD",
                   help="--estimators: the motion capture's Gaussian noise on positions and yaw (0.001,0.01)")
    p.add_argument("--trials", type=int, default=20, help="seeded trials per condition (default 20)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1),
                   help="worker processes (default: min(2, CPUs))")
    p.add_argument("--dt", type=float, default=None,
                   help="step [s] (default: the trajectory's sample period)")
    p.add_argument("--epsilon", type=float, default=0.05, help="intermittent ε [m] (default 0.05)")
    p.add_argument("--p", type=float, default=0.25, help="intermittent margin p (default 0.25)")
    common.limit_arguments(p)
    common.model_argument(p)
    p.add_argument("--out-dir", type=Path, default=Path("compare_results"),
                   help="where compare.json and compare.png go (default compare_results/)")
    p.add_argument("--no-plot", action="store_true", help="write no figure")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    return p


def _f(x: Optional[float], spec: str) -> str:
    return "-" if x is None else format(x, spec)


def format_table(results: Sequence[Dict[str, Any]]) -> str:
    """The table printed by ``compare`` (one line per trajectory, condition and controller)."""
    head = ["trajectory", "condition", "controller", "RMS e", "max e", "final e", "in bound", "bound trials",
            "viol %", "sat %", "tx/trial", "us/step"]
    lines: List[List[str]] = [head]
    order: Dict[str, List[Dict[str, Any]]] = {}
    for r in results:
        order.setdefault(r["trajectory"], []).append(r)
    for traj, rs in order.items():
        for ci, cond in enumerate(rs[0]["rows"]):
            for r in rs:
                row = r["rows"][ci]
                if "na" in row:
                    lines.append([traj, cond["condition"], r["controller"], "n/a"] + [""] * 8)
                    continue
                inb = "-" if row["inside"] is None else f"{100 * row['inside']:.1f}% {row['bound']}"
                lines.append([traj, cond["condition"], r["controller"], _f(row["rms"], ".4f"),
                              _f(row["max"], ".4f"),
                              _f(row["final"], ".4f"), inb, f"{100 * row['bound_trials']:.0f}%",
                              f"{100 * row['violation_share']:.2f}", f"{100 * row['saturated_share']:.2f}",
                              f"{row['transmissions']:.0f}", f"{row['step_us']:.2f}"])
    widths = [max(len(r[i]) for r in lines) for i in range(len(head))]
    out = ["  ".join(c.ljust(w) if i < 3 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths)))
           for r in lines]
    out.insert(1, "  ".join("-" * w for w in widths))
    notes = ["errors ‖z_r − z_b‖ in m; in bound: samples inside the upper bound (3.8)/(4.14) beyond the"
             " discretisation allowance, over the trials it applies to (bound trials: no bound when the"
             " commands were clipped, (3.8) does not exist or the robot model is the Burger); viol %:"
             " samples whose command exceeded the limits before the clamp; sat %: samples at a limit after"
             " it; tx/trial: poses used (streamed, or the intermittent triggers); us/step: the controller's"
             " compute time per step and trial"]
    na = sorted({f"{r['controller']} n/a ({row['condition']}): {row['na']}"
                 for r in results for row in r["rows"]
                 if "na" in row})
    models = sorted({r.get("robot_model", "kinematic") for r in results} - {"kinematic"})
    model_notes = [f"robot model {m}: no error bound (the guarantees assume the kinematic robot (2.1))"
              for m in models]
    return "\n".join(out + notes + model_notes + na)


def plot_comparison(results: Sequence[Dict[str, Any]], path: Path, trials: int,
                    robot_model: str = "kinematic") -> None:
    """Bars of the RMS error per condition and controller, one panel per trajectory (PNG, headless)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    trajs = list(dict.fromkeys(r["trajectory"] for r in results))
    fig, axes = plt.subplots(len(trajs), 1, figsize=(12, 3.6 * len(trajs)), squeeze=False)
    for ax, traj in zip(axes[:, 0], trajs):
        rs = [r for r in results if r["trajectory"] == traj]
        conds = [row["condition"] for row in rs[0]["rows"]]
        width = 0.8 / len(rs)
        x = np.arange(len(conds))
        for i, r in enumerate(rs):
            vals = [row.get("rms", np.nan) for row in r["rows"]]
            ax.bar(x + (i - (len(rs) - 1) / 2) * width, vals, width, label=r["controller"],
                   hatch="//" if r["baseline"] else None)
        ax.set_xticks(x)
        ax.set_xticklabels(conds, fontsize=8)
        ax.set_yscale("log")
        ax.set_ylabel("RMS ‖z_r − z_b‖ [m]")
        robot = "" if robot_model == "kinematic" else f", robot model {robot_model}"
        ax.set_title(f"{traj}: RMS error per condition, {trials} seeded trials each{robot}"
                     " (hatched: baselines; a missing bar: n/a)", fontsize=9)
        ax.grid(axis="y", alpha=0.3)
        ax.legend(fontsize=7, ncol=len(rs))
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _work(task: Any) -> Dict[str, Any]:
    from trajectory_tracking.compare import run_controller

    name, traj, cfg = task
    return run_controller(name, traj, cfg)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point of ``compare``; returns the exit status."""
    # one BLAS thread per process (before numpy loads): its matrices are small, and the workers
    # share the cores
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from trajectory_tracking.compare import DEFAULT_TRAJECTORIES
    args = common.parse_args(build_parser(), argv)
    if args is None:
        return common.EXIT_BAD_INPUT
    if args.estimators is not None:
        from trajectory_tracking.cli import compare_estimators
        from trajectory_tracking.errors import ParameterError, require

        try:
            require(args.model == "kinematic", "--model",
                    "compare --estimators runs the kinematic robot only")
        except ParameterError as exc:
            return common.report(exc)

        if args.trajectories == ",".join(DEFAULT_TRAJECTORIES):
            args.trajectories = "circle_tb3"
        return compare_estimators.run(args)
    from trajectory_tracking.compare import CompareConfig
    from trajectory_tracking.controllers import registry
    from trajectory_tracking.errors import require

    t0 = time.perf_counter()
    try:
        names = [n.strip() for n in args.controllers.split(",") if n.strip()]
        for n in names:
            registry.get(n)
        trajs = [t.strip() for t in args.trajectories.split(",") if t.strip()]
        require(bool(names) and bool(trajs), "--controllers/--trajectories", "need at least one each")
        require(args.trials >= 1, "--trials", f"must be >= 1, got {args.trials}")
        require(args.jobs >= 1, "--jobs", f"must be >= 1, got {args.jobs}")
        lim = common.limits(args)
        cfg = CompareConfig(limits=lim, trials=args.trials, seed=args.seed, epsilon=args.epsilon, p=args.p,
                            dt=args.dt, robot_model=args.model)
        tasks = sorted(((n, t, cfg) for t in trajs for n in names), key=lambda x: -_COST.get(x[0], 1.0))
        if args.jobs == 1:
            done = [_work(t) for t in tasks]
        else:  # fork: the workers inherit the loaded modules (scripts/compare has no main guard)
            with ProcessPoolExecutor(max_workers=args.jobs, mp_context=get_context("fork")) as ex:
                done = list(ex.map(_work, tasks))
        key = {(t, n): i for i, (t, n) in enumerate((t, n) for t in trajs for n in names)}
        results = sorted(done, key=lambda r: key[(r["trajectory"], r["controller"])])
        wall = time.perf_counter() - t0
        args.out_dir.mkdir(parents=True, exist_ok=True)
        cpu = sum(r["cpu_s"] for r in results)
        out = {"trials": args.trials, "seed": args.seed, "jobs": args.jobs, "wall_s": wall, "cpu_s": cpu,
               "limits": {"v_max": lim.v_max, "w_max": lim.w_max, "l": lim.l}, "epsilon": args.epsilon,
               "p": args.p, "robot_model": args.model, "results": results}
        with open(args.out_dir / "compare.json", "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=1)
        if not args.no_plot:
            plot_comparison(results, args.out_dir / "compare.png", args.trials, args.model)
    except common.INPUT_ERRORS as exc:
        return common.report(exc)
    if not args.quiet:
        print(f"compare: {len(names)} controllers x {len(trajs)} trajectories x {len(cfg.conditions)}"
              f" conditions x {args.trials} trials; limits v_max = {lim.v_max:g} m/s,"
              f" w_max = {lim.w_max:g} rad/s,"
              f" l = {lim.l:g} m; robot model {args.model}; seed {args.seed}")
        print(format_table(results))
        print(f"wall time {wall:.1f} s with {args.jobs} job(s), CPU {cpu:.1f} s in the simulations;"
              f" wrote {args.out_dir / 'compare.json'}"
              + ("" if args.no_plot else f" and {args.out_dir / 'compare.png'}"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
