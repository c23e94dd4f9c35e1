"""Parameter sweeps: a grid or list of conditions, ``trials`` streaming Monte Carlo trials a point, on Dask.

A *point* is a dict of condition parameters (:data:`POINT_KEYS`, anything else goes to the
controller as a declared parameter), over the base condition :data:`BASE` (Experiment 4's lane
change under (3.2)/(3.6)). Each point runs :func:`trajectory_tracking.montecarlo.run` with the
seed :func:`point_seed` of ``(seed, point)``: a point's numbers do not depend on the other points,
their order, the worker that ran it, nor the chunk size, so any point can be re-run alone.

:func:`run_sweep` appends one row a finished point to a CSV table (the journal it resumes from:
points already in it are not run again) and, with pyarrow, rewrites the Parquet table beside it.
Points run on a Dask cluster: the embedded default is a ``LocalCluster`` of one single-threaded
worker process a core of this machine; ``scheduler="tcp://HOST:8786"`` uses a running cluster.
Without Dask (Python 3.8), the points run in this process, and the sweep says so.
"""

from __future__ import annotations

import csv
import itertools
import json
import math
import os
import time
import zlib
from pathlib import Path
from typing import Any, Callable, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from trajectory_tracking.errors import require

BASE: Dict[str, Any] = {"trajectory": "lane_change", "controller": "robust", "l": 2.0, "k": 2.0, "m": 5.0,
                        "dt": 0.08, "noise": 1.5, "delay": 12, "drop": 0.0, "e0": 0.6,
                        "integrator": "euler_base", "model": "kinematic"}
"""The base condition: Experiment 4's level 4 (``noise`` n: ``n_w ∈ ±n``, ``n_v ∈ ±n/5`` times the
command (3.1); ``delay`` δ [steps]; ``drop`` [-]; ``e0`` the lateral ``e(0)`` amplitude [m]; ``model``
the robot model, ``simulate``'s ``robot_model``)."""

POINT_KEYS = ("trajectory", "controller", "l", "k", "m", "dt", "epsilon", "p", "noise", "noise_v", "noise_w",
              "delay", "request_delay_s", "drop", "e0", "integrator", "estimator", "model")
"""Condition parameters a point may set; ``noise_v``/``noise_w`` [m/s, rad/s] (absolute) replace
``noise`` when given; ``estimator`` a registered pose estimator (``simulate``'s ``pose_estimator``),
whose parameters are named ``estimator.NAME``; ``model`` ``kinematic`` or ``burger`` (robot_sim's
calibrated Burger: no error bound, the row's ``bound_note`` says why)."""

ESTIMATOR_PREFIX = "estimator."
"""Prefix of a point's estimator parameters."""

METRIC_TUBES = (0.99, 0.999)
"""Probabilities whose tube (its largest upper confidence bound over the run) each row gets."""

TUBE_KEY = "_tube"
"""A row's tube curves (not a table column): ``t_s`` and per probability ``U_p(t)`` [m], kept in
the table's :func:`tube_table` file."""

TIMING_COLUMNS = ("elapsed_s",)
"""Columns that differ between runs of the same point (everything else is reproducible)."""


def grid(axes: Mapping[str, Sequence[Any]]) -> List[Dict[str, Any]]:
    """The Cartesian product of ``{name: values}`` as points (the first axis varies slowest)."""
    names = list(axes)
    return [dict(zip(names, vals)) for vals in itertools.product(*(axes[n] for n in names))]


def point_key(point: Dict[str, Any]) -> str:
    """Canonical text of a point (its identity in the table)."""
    return json.dumps({k: point[k] for k in sorted(point)}, sort_keys=True, separators=(",", ":"))


def point_seed(seed: int, point: Dict[str, Any]) -> int:
    """The point's seed, from ``(seed, point)`` only."""
    h = zlib.crc32(point_key(point).encode())
    return int(np.random.SeedSequence([int(seed), h]).generate_state(1)[0]) & 0x7FFFFFFF


def condition(point: Dict[str, Any]) -> Tuple[Any, str, float, Dict[str, Any]]:
    """``(trajectory, controller, e0 [m], simulate's keyword arguments)`` of a point over :data:`BASE`."""
    from trajectory_tracking import trajectory
    from trajectory_tracking.noise import NoiseModel

    c = dict(BASE)
    c.update(point)
    est_params = {k[len(ESTIMATOR_PREFIX):]: float(v) for k, v in c.items() if k.startswith(ESTIMATOR_PREFIX)}
    ctl_params = {k: float(v) for k, v in c.items()
                  if k not in POINT_KEYS and not k.startswith(ESTIMATOR_PREFIX)}
    if "noise_v" in point or "noise_w" in point:
        nz = NoiseModel(a=float(c.get("noise_v", 0.0)), b=float(c.get("noise_w", 0.0)))
    else:
        nz = NoiseModel(a=float(c["noise"]) / 5.0, b=float(c["noise"]), relative_to="command")
    kw: Dict[str, Any] = {"l": float(c["l"]), "k": float(c["k"]), "m": float(c["m"]), "dt": c.get("dt"),
                          "noise": nz, "delay_steps": int(c["delay"]), "pose_drop": float(c["drop"]),
                          "integrator": str(c["integrator"]), "robot_model": str(c["model"])}
    for name in ("epsilon", "p", "request_delay_s"):
        if c.get(name) is not None:
            kw[name] = float(c[name])
    if ctl_params:
        kw["controller_params"] = ctl_params
    if c.get("estimator"):
        kw["pose_estimator"] = str(c["estimator"])
        kw["pose_estimator_params"] = est_params
    else:
        require(not est_params, "estimator", f"parameters {sorted(est_params)} without an estimator")
    return trajectory.load(str(c["trajectory"])), str(c["controller"]), float(c["e0"]), kw


def run_point(point: Dict[str, Any], trials: int, seed: int, chunk: Optional[int] = None) -> Dict[str, Any]:
    """One point: its row (the point, its seed, the streaming summary, the tubes' largest bounds)."""
    from trajectory_tracking import montecarlo, tubes

    t0 = time.perf_counter()
    traj, controller, e0, kw = condition(point)
    ps = point_seed(seed, point)
    st = montecarlo.run(traj, controller, trials=trials, seed=ps, chunk=chunk, e0_m=e0, progress=False, **kw)
    row: Dict[str, Any] = {"point": point_key(point), **point, "seed": ps}
    row.update(st.summary_row())
    curves: Dict[str, List[float]] = {"t_s": [float(x) for x in st.t]}
    for p in METRIC_TUBES:
        tb = tubes.tube(st, p)
        row[f"tube_{p:g}_max_m"] = float(np.max(tb["upper"]))
        curves[f"{p:g}"] = [float(x) for x in tb["upper"]]
    row[TUBE_KEY] = curves
    row["bound_kind"] = st.bound_kind
    row["bound_note"] = "" if st.bound_max is not None else st.bound_reason  # why no bound_max_m
    row["elapsed_s"] = time.perf_counter() - t0
    return row


def read_table(path: Path) -> List[Dict[str, Any]]:
    """The rows of a sweep's CSV table (values parsed as numbers where they are)."""
    if not path.exists():
        return []
    with path.open(newline="") as f:
        return [{k: _parse(v) for k, v in r.items()} for r in csv.DictReader(f)]


def _parse(v: str) -> Any:
    try:
        return int(v)
    except ValueError:
        try:
            return float(v)
        except ValueError:
            return v


def _append(path: Path, row: Dict[str, Any], columns: List[str]) -> None:
    new = not path.exists()
    with path.open("a", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        if new:
            w.writeheader()
        w.writerow(row)
        f.flush()
        os.fsync(f.fileno())


def tube_table(table: Path) -> Path:
    """The file beside a sweep's table holding each point's tube curves (JSON keyed by point)."""
    return table.with_name(table.stem + "_tubes.json")


def _add_tube(path: Path, key: str, curves: Dict[str, List[float]]) -> None:
    data = json.loads(path.read_text()) if path.exists() else {}
    data[key] = curves
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data))
    os.replace(tmp, path)


def lookup_tube(path: Path, point: Dict[str, Any]) -> Optional[Dict[str, List[float]]]:
    """A precomputed tube for the conditions ``point`` (as swept: the same keys and values), or None.

    ``path``: a :func:`tube_table` file. Returns ``t_s`` [s] and ``U_p(t)`` [m] per probability.
    """
    if not path.exists():
        return None
    return json.loads(path.read_text()).get(point_key(point))


def write_parquet(rows: List[Dict[str, Any]], path: Path) -> bool:
    """Write the rows as Parquet (pyarrow); False when pyarrow is not installed."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return False
    cols = sorted({k for r in rows for k in r}, key=lambda k: (k != "point", k))
    pq.write_table(pa.table({c: [r.get(c) for r in rows] for c in cols}), str(path))
    return True


MALLOC_ENV = {"MALLOC_MMAP_THRESHOLD_": 32 * 2**20, "MALLOC_TRIM_THRESHOLD_": 2**30, "MALLOC_ARENA_MAX": 1}
"""glibc's allocator settings of the embedded cluster's workers: the chunk's step temporaries (MBs,
allocated and freed every step) stay on the heap instead of fresh page-faulted mmaps, and the task
thread shares the main arena (a thread's own arena page-faulted 3x more)."""


def worker_environ(environ: Dict[str, Any]) -> Dict[str, Any]:
    """Dask's pre-spawn environment of a worker with :data:`MALLOC_ENV`.

    Dask starts its workers with ``MALLOC_TRIM_THRESHOLD_`` = 64 KiB, which also stops glibc
    raising its mmap threshold: every step buffer is then a fresh mmap, and a trial of
    Experiment 4 level 4 took 82 µs of CPU on a worker against 43 µs in a plain process (with
    :data:`MALLOC_ENV`: 54-59 µs).
    """
    out = dict(environ)
    out.update(MALLOC_ENV)
    return out


def make_client(scheduler: Optional[str], workers: Optional[int] = None) -> Any:
    """A Dask client, or None when Dask is not installed.

    ``scheduler``'s cluster, or a LocalCluster of ``workers`` processes (default: the cores).
    """
    try:
        import dask
        from dask.distributed import Client, LocalCluster
    except ImportError:
        return None
    dask.config.set({"distributed.nanny.pre-spawn-environ": worker_environ(
        dict(dask.config.get("distributed.nanny.pre-spawn-environ", {})))})
    if scheduler:
        return Client(scheduler)
    src = str(Path(__file__).resolve().parents[1])  # the workers import this package from here
    os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (src, os.environ.get("PYTHONPATH")) if p)
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0")
    return Client(cluster)


def run_sweep(points: Sequence[Dict[str, Any]], trials: int, seed: int, table: Path, *,
              chunk: Optional[int] = None, client: Any = None, say: Callable[[str], None] = print,
              progress: bool = True) -> List[Dict[str, Any]]:
    """Run the points not yet in ``table`` (CSV), appending a row as each finishes; return all rows.

    ``client``: a Dask client (:func:`make_client`), or None to run in this process.
    """
    require(len(points) >= 1, "points", "the sweep has no point")
    keys = [point_key(p) for p in points]
    require(len(set(keys)) == len(keys), "points", "a point is listed twice")
    done = {r["point"] for r in read_table(table)}
    todo = [p for p, k in zip(points, keys) if k not in done]
    say(f"sweep: {len(points)} points x {trials} trials, {len(points) - len(todo)} already in {table},"
        f" {len(todo)} to run " + (f"on Dask ({_describe(client)})" if client is not None else
                                   "in this process (Dask not used)"))
    names = sorted({k for p in points for k in p})
    columns: Optional[List[str]] = None
    from trajectory_tracking.montecarlo import progress_bar

    with progress_bar(len(todo), "sweep", enabled=progress) as bar:
        for row in _results(todo, trials, seed, chunk, client):
            if columns is None:
                old = read_table(table)
                columns = list(old[0].keys()) if old else ["point"] + names + [
                    k for k in row if k not in ("point", TUBE_KEY) and k not in names]
            _add_tube(tube_table(table), row["point"], row.pop(TUBE_KEY))
            _append(table, {k: row.get(k, "") for k in columns}, columns)
            bar.update(1)
    rows = read_table(table)
    if write_parquet(rows, table.with_suffix(".parquet")):
        say(f"sweep: {len(rows)} rows in {table} and {table.with_suffix('.parquet')}")
    return rows


def _describe(client: Any) -> str:
    try:
        return f"{len(client.scheduler_info()['workers'])} workers at {client.scheduler.address}"
    except Exception:  # only a description
        return "a cluster"


def _results(todo: Sequence[Dict[str, Any]], trials: int, seed: int, chunk: Optional[int],
             client: Any) -> Iterable[Dict[str, Any]]:
    if client is None:
        for p in todo:
            yield run_point(p, trials, seed, chunk)
        return
    from dask.distributed import as_completed

    futs = [client.submit(run_point, p, trials, seed, chunk, pure=False) for p in todo]
    for fut in as_completed(futs):
        yield fut.result()


def plot_metric(rows: List[Dict[str, Any]], axes: Sequence[str], metric: str, path: Path) -> None:
    """A heatmap of ``metric`` over two swept axes, or a line over one (headless matplotlib)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    require(metric in rows[0], "--plot", f"no column {metric!r}; columns: {', '.join(rows[0])}")
    fig, ax = plt.subplots(figsize=(5.0, 3.8))
    if len(axes) >= 2:
        xs = sorted({r[axes[0]] for r in rows})
        ys = sorted({r[axes[1]] for r in rows})
        z = np.full((len(ys), len(xs)), math.nan)
        for r in rows:
            z[ys.index(r[axes[1]]), xs.index(r[axes[0]])] = float(r[metric])
        im = ax.imshow(z, origin="lower", aspect="auto", cmap="viridis")
        ax.set_xticks(range(len(xs)), [f"{x:g}" if isinstance(x, float) else str(x) for x in xs], fontsize=7)
        ax.set_yticks(range(len(ys)), [f"{y:g}" if isinstance(y, float) else str(y) for y in ys], fontsize=7)
        ax.set_ylabel(axes[1])
        fig.colorbar(im, ax=ax, label=metric)
    else:
        pts = sorted((r[axes[0]], float(r[metric])) for r in rows)
        ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="o")
        ax.set_ylabel(metric)
        ax.grid(True, lw=0.3)
    ax.set_xlabel(axes[0])
    ax.set_title(f"{metric} ({rows[0].get('trials', '?')} trials a point)", fontsize=9)
    fig.tight_layout()
    fig.savefig(str(path), dpi=110)
    plt.close(fig)
