"""``fit_burger CSV``: fit robot_sim's Burger model to a real run, and validate it against the run.

CSV is the thesis' hardware run CSV (rows x [m], y [m], heading [rad]; one sample per step of
its 33.3 Hz loop along the logo at 0.05 m/s, k = 2, m = 0.1); the logo CSV is read from beside
it unless ``--logo`` names it. The run is replayed in robot_sim's engine
(:mod:`trajectory_tracking.burger_fit`), the model's parameters are fitted (Nelder–Mead on the
sample-by-sample path distance, deterministic, about two minutes), and the validation table is
printed: real run, kinematic robot (noise-free and with robot_sim's default noise) and the
calibrated model: RMS, max, final error, path distance to the real run, error autocorrelation,
low-frequency share of the error, speed-profile difference. Then the ``burger_*`` lines for
``config/burger_model.yaml``.

``--no-fit`` validates the parameters of ``config/burger_model.yaml`` (the code's defaults)
without fitting; ``--json PATH`` writes the table and the parameters. ``--graph DIR`` then
replays the run in the ROS graph too, once per robot model (``sim.launch`` with the thesis' loop:
:mod:`trajectory_tracking.burger_graph`; about 2.5 min a model, each on its own master), and
prints the graph's rows; the runs' outputs stay in DIR.

Exit status 0, or 2 with one ``error: ...`` line (unreadable CSV, missing logo, bad arguments).
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np

from trajectory_tracking.burger_fit import FIT_FIELDS, RUN_H_S, compare, fit, load_run, validation_paths
from trajectory_tracking.burger_model import BurgerModelParams
from trajectory_tracking.cli import common

ROWS = (("real", "real run"), ("kinematic", "kinematic, noise-free"),
        ("kinematic_noise", "kinematic, robot_sim noise"), ("burger_noise_free", "calibrated, noise-free"),
        ("burger", "calibrated, fitted noise"))


GRAPH_ROWS = (("real", "real run"), ("graph_kinematic", "graph, model:=kinematic"),
              ("graph_burger", "graph, model:=burger"))


def table_lines(table: Dict[str, Dict[str, float]], rows: Sequence[Tuple[str, str]] = ROWS) -> List[str]:
    """The validation table as Markdown (lengths in cm), one line per ``rows`` entry."""
    out = ["| model | RMS [cm] | max [cm] | final [cm] | path distance to real [cm] | ACF 1 s | ACF 5 s "
           "| share < 0.1 Hz | speed diff [mm/s] |",
           "|---|---|---|---|---|---|---|---|---|"]
    for key, label in rows:
        r = table[key]
        out.append(f"| {label} | {r['rms'] * 100:.2f} | {r['max'] * 100:.2f} | {r['final'] * 100:.2f} "
                   f"| {r['path_distance'] * 100:.2f} | {r['acf_1s']:.2f} | {r['acf_5s']:.2f} "
                   f"| {r['low_freq_share']:.2f} | {r['speed_rms_diff'] * 1000:.1f} |")
    return out


def yaml_lines(p: BurgerModelParams) -> List[str]:
    """The ``burger_*`` values (fitted ones marked) for config/burger_model.yaml."""
    return [f"burger_{k}: {v:.4g}" + ("   # fitted" if k in FIT_FIELDS else "")
            for k, v in p.as_dict().items()]


def figure(paths: Dict[str, np.ndarray], ref: np.ndarray, path: str) -> None:
    """Tracking error in time and its amplitude spectrum, real run beside the two models (noise on)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(13, 4.2))
    for key, color in (("real", "tab:red"), ("kinematic_noise", "tab:blue"), ("burger", "tab:green")):
        e = np.hypot(*(ref[: len(paths[key])] - paths[key]).T) * 100
        label = dict(ROWS)[key]
        a.plot(np.arange(len(e)) * RUN_H_S, e, color=color, lw=0.7, alpha=0.85, label=label)
        spec = np.abs(np.fft.rfft(e - e.mean())) / len(e)
        f = np.fft.rfftfreq(len(e), RUN_H_S)
        edges = np.geomspace(f[1], f[-1] * 1.0001, 41)  # log bins: the mean amplitude in each
        idx = np.digitize(f[1:], edges)
        keep = [i for i in range(1, len(edges)) if np.any(idx == i)]
        b.loglog([float(np.sqrt(edges[i - 1] * edges[i])) for i in keep],
                 [float(spec[1:][idx == i].mean()) for i in keep], color=color, lw=1.2, marker=".",
                 label=label)
    a.set(xlabel="t [s]", ylabel="‖z_r − z_b‖ [cm]", ylim=(0, 1.5),
          title="tracking error (the first 3 cm clipped)")
    b.set(xlabel="frequency [Hz]", ylabel="amplitude [cm]", title="error spectrum")
    for ax in (a, b):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("the thesis' hardware logo run replayed in robot_sim's engine (33.3 Hz, k = 2, m = 0.1)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def graph_rows(hw: np.ndarray, ref: np.ndarray, out: str, timeout_s: float = 900.0
               ) -> Dict[str, Dict[str, float]]:
    """Replay the run in the ROS graph once per model (``roslaunch``, a master each); the rows."""
    import os
    import signal
    import socket
    import subprocess

    from trajectory_tracking import burger_graph as bg

    os.makedirs(out, exist_ok=True)
    traj = os.path.join(os.path.abspath(out), "logo_run.csv")
    bg.write_reference(ref, traj)
    offsets = bg.start_offsets(hw, ref)
    rows: Dict[str, Dict[str, float]] = {}
    for model in bg.MODELS:
        run_dir = os.path.join(os.path.abspath(out), model)
        os.makedirs(run_dir, exist_ok=True)
        with socket.socket() as s:
            s.bind(("localhost", 0))
            port = s.getsockname()[1]
        env = dict(os.environ, ROS_MASTER_URI=f"http://localhost:{port}", ROS_HOME=run_dir)
        cmd = bg.launch_command(model, traj, offsets, run_dir, port)
        print(f"fit_burger: graph run, model {model}: {' '.join(cmd)}", flush=True)
        with open(os.path.join(run_dir, "roslaunch.log"), "w", encoding="utf-8") as log:
            proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT,
                                    start_new_session=True)
            try:
                code = proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGINT)  # roslaunch stops its nodes on SIGINT
                proc.wait(timeout=30.0)
                raise OSError(f"graph run {model}: not done after {timeout_s:g} s"
                              f" (log: {log.name})") from None
        if code != 0:
            raise OSError(f"graph run {model}: roslaunch exited {code} (log: {log.name})")
        rows[f"graph_{model}"] = bg.graph_row(bg.read_run(run_dir), ref, hw)
    return rows


def main(argv: Optional[List[str]] = None) -> int:
    """Entry point of ``scripts/fit_burger``."""
    ap = common.Parser(prog="fit_burger", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("csv", help="the real run: rows x [m], y [m], heading [rad] (the thesis' hardware"
                    " run CSV)")
    ap.add_argument("--logo", help="the thesis' logo CSV (pixels); default: logo.csv beside CSV")
    ap.add_argument("--no-fit", action="store_true", help="validate config/burger_model.yaml's values only")
    ap.add_argument("--max-iter", type=int, default=120, help="Nelder-Mead iterations (default 120)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the actuation noise (default 0)")
    ap.add_argument("--json", help="write the table and the parameters to this JSON file")
    ap.add_argument("--figure", help="draw the errors in time and their spectra to this PNG")
    ap.add_argument("--graph", metavar="DIR", help="also replay the run in the ROS graph, outputs in DIR")
    args = common.parse_args(ap, argv)
    if args is None:
        return common.EXIT_BAD_INPUT
    try:
        hw, ref = load_run(args.csv, args.logo)
        params = BurgerModelParams()
        info: Dict[str, float] = {}
        if not args.no_fit:
            params, info = fit(ref, hw, max_iter=args.max_iter, seed=args.seed,
                               log=lambda s: print(f"fit_burger: {s}", flush=True))
        paths = validation_paths(ref, hw, params, seed=args.seed)
        table = {name: compare(zb, ref, hw) for name, zb in paths.items()}
        if args.figure:
            figure(paths, ref, args.figure)
    except common.INPUT_ERRORS as exc:
        return common.report(exc)
    print(f"fit_burger: {len(hw)} samples, {'fitted' if info else 'config/burger_model.yaml'} parameters")
    print("\n".join(table_lines(table)))
    for cal, kin, what in (("burger_noise_free", "kinematic", "noise-free"),
                           ("burger", "kinematic_noise", "with noise")):
        ratio = table[kin]["path_distance"] / max(table[cal]["path_distance"], 1e-12)
        print(f"path distance {what}: calibrated {ratio:.2f}x closer to the real run than kinematic")
    print("\n".join(yaml_lines(params)))
    if args.graph:
        try:
            table.update(graph_rows(hw, ref, args.graph))
        except common.INPUT_ERRORS as exc:
            return common.report(exc)
        print("\n".join(table_lines(table, GRAPH_ROWS)))
    if args.json:
        try:
            with open(args.json, "w", encoding="utf-8") as fh:
                json.dump({"table": table, "params": params.as_dict(), "fit": info}, fh, indent=1)
        except OSError as exc:
            return common.report(exc)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
