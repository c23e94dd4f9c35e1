"""Streaming Monte Carlo: trials simulated in chunks, statistics accumulated, memory flat in the trials.

:func:`run` simulates ``trials`` trials of one condition (one controller, noise, delay, ...)
``chunk`` trials at a time with :func:`~trajectory_tracking.simulation.simulate`, and folds each
chunk into a :class:`MonteCarloStats`; no trajectory outlives its chunk. Every trial's noise,
drops and initial offset come from :class:`~trajectory_tracking.trial_streams.TrialStreams`, so
trial ``i`` is the same whatever the chunk size or the worker that ran it: the statistics of a
seed do not depend on the chunking (integer counts exactly; the float sums up to rounding of
their order, which :func:`run` and the sweep keep fixed).

What accumulates:

- per time step, a histogram of ``‖e(t)‖`` on fixed logarithmic bins (:data:`BINS_PER_DECADE` a
  decade from :data:`E_MIN_M` to :data:`E_MAX_M`); a quantile read from it is the upper edge of
  its bin, so it is at least the exact empirical quantile and at most
  :data:`QUANTILE_REL_ERROR` above it (relative); below ``E_MIN_M`` it reads ``E_MIN_M``, above
  ``E_MAX_M`` infinity;
- per trial ``max_t ‖e‖``, the RMS over the run, the final ``‖e‖`` (histograms as above, plus
  exact mean, min and max), the bound violations (samples beyond (3.8)/(4.14) plus the
  discretisation allowance, and the trials with one) and the transmissions (the triggers of a
  triggered controller, else the poses received);
- per time step the largest worst-case bound ((3.8) or (4.14)) over the trials that have one.
"""

from __future__ import annotations

import itertools
import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Callable, Deque, Dict, Iterator, List, Optional, Tuple

import numpy as np

from trajectory_tracking.errors import require
from trajectory_tracking.sim_reference import make_reference
from trajectory_tracking.sim_result import BOUND_TOL
from trajectory_tracking.simulation import simulate
from trajectory_tracking.trial_streams import OFFSET_STREAM, TrialStreams

E_MIN_M = 1e-6
"""Lower edge of the error histograms' first finite bin [m]."""

E_MAX_M = 1e3
"""Upper edge of their last finite bin [m]."""

BINS_PER_DECADE = 256
"""Logarithmic bins a decade."""

N_BINS = round(math.log10(E_MAX_M / E_MIN_M)) * BINS_PER_DECADE + 2
"""Bins of a histogram: ``[0, E_MIN_M)``, the finite logarithmic bins, ``[E_MAX_M, inf)``."""

QUANTILE_REL_ERROR = 10.0 ** (1.0 / BINS_PER_DECADE) - 1.0
"""Largest relative excess of a histogram quantile over the exact one (about 0.9 %)."""

CHUNK_BYTES = 100e6
"""Target memory of one chunk's arrays [bytes]."""

BYTES_PER_TRIAL_STEP = 200
"""Bytes a trial-step of :func:`simulate` holds (its buffers and the result; measured ~21 KB a
trial on the 103-step lane change)."""

SUMMARIES = ("max", "rms", "final")
"""Per-trial summaries of ``‖e‖`` [m]."""


def upper_edges() -> np.ndarray:
    """Upper edge of each bin [m] (``inf`` for the overflow bin)."""
    k = np.arange(N_BINS - 1)
    return np.append(E_MIN_M * 10.0 ** (k / BINS_PER_DECADE), np.inf)


def bin_index(x: np.ndarray) -> np.ndarray:
    """Bin of each value (``[0, E_MIN_M)`` is bin 0; bin ``j`` ends at ``upper_edges()[j]``)."""
    j = np.array(x, dtype=float)  # one buffer, the steps in place: ceil(log10(x / E_MIN_M) · BINS_PER_DECADE)
    np.maximum(j, 0.0, out=j)
    j /= E_MIN_M
    with np.errstate(divide="ignore"):
        np.log10(j, out=j)
    j *= BINS_PER_DECADE
    np.ceil(j, out=j)
    np.nan_to_num(j, copy=False, nan=N_BINS - 1, neginf=0.0)
    return np.clip(j, 0, N_BINS - 1, out=j).astype(np.int64)[()]


def quantile_from_counts(counts: np.ndarray, rank: np.ndarray) -> np.ndarray:
    """Upper edge of the bin holding the ``rank``-th smallest value (1-based), along the last axis.

    ``rank`` beyond the count gives ``inf``.
    """
    cum = np.cumsum(counts, axis=-1)
    r = np.asarray(rank)
    if cum.ndim == 1:
        j = np.searchsorted(cum, r, side="left")
    else:
        rr = np.broadcast_to(r, cum.shape[:-1])
        j = np.array([np.searchsorted(c, q, side="left") for c, q in zip(cum, rr)])
    edges = upper_edges()
    return np.where(j < N_BINS, edges[np.minimum(j, N_BINS - 1)], np.inf)


@dataclass
class MonteCarloStats:
    """The accumulated statistics of a streaming run (see the module docstring); :meth:`merge` adds two."""

    t: np.ndarray
    n: int = 0
    e_hist: np.ndarray = field(default_factory=lambda: np.zeros((0, N_BINS), dtype=np.int64))
    summary_hist: Dict[str, np.ndarray] = field(default_factory=dict)
    summary_sum: Dict[str, float] = field(default_factory=dict)
    summary_min: Dict[str, float] = field(default_factory=dict)
    summary_max: Dict[str, float] = field(default_factory=dict)
    violations: int = 0
    violating_trials: int = 0
    transmissions: int = 0
    transmissions_max: int = 0
    bound_max: Optional[np.ndarray] = None
    bound_trials: int = 0
    bound_kind: str = ""
    bound_reason: str = ""

    @classmethod
    def empty(cls, t: np.ndarray) -> MonteCarloStats:
        """No trial yet, on the time grid ``t`` [s]."""
        st = cls(t=np.asarray(t, dtype=float), e_hist=np.zeros((len(t), N_BINS), dtype=np.int64))
        for name in SUMMARIES:
            st.summary_hist[name] = np.zeros(N_BINS, dtype=np.int64)
            st.summary_sum[name] = 0.0
            st.summary_min[name] = math.inf
            st.summary_max[name] = -math.inf
        return st

    def add_result(self, res: Any) -> None:
        """Fold one :class:`~trajectory_tracking.sim_result.SimResult` (a chunk) in."""
        e = res.e_norm
        n, S = e.shape
        require(S == len(self.t), "chunk", f"has {S} steps, the run {len(self.t)}")
        idx = bin_index(e.T)  # step-major (S, n): the simulator's buffers are, so no copy
        idx += (np.arange(S) * N_BINS)[:, None]
        self.e_hist += np.bincount(idx.ravel(), minlength=S * N_BINS).reshape(S, N_BINS)
        per = {"max": e.max(axis=1), "rms": np.sqrt(np.mean(e * e, axis=1)), "final": e[:, -1]}
        for name, x in per.items():
            self.summary_hist[name] += np.bincount(bin_index(x), minlength=N_BINS)
            self.summary_sum[name] += float(x.sum())
            self.summary_min[name] = min(self.summary_min[name], float(x.min()))
            self.summary_max[name] = max(self.summary_max[name], float(x.max()))
        if res.bound is not None:
            rows = res.bound_valid & ~res.bound_exact
            b = res.bound[rows]  # as SimResult.bound_violations, per trial
            lim = b + BOUND_TOL * np.maximum(1.0, b) + res.discretisation_allowance[rows]
            viol = np.sum(e[rows] > lim, axis=1)
            self.violations += int(viol.sum())
            self.violating_trials += int(np.count_nonzero(viol))
            if rows.any():
                bmax = res.bound[rows].max(axis=0)
                self.bound_max = bmax if self.bound_max is None else np.maximum(self.bound_max, bmax)
                self.bound_trials += int(rows.sum())
        self.bound_kind = self.bound_kind or str(res.bound_kind or "")
        if not self.bound_reason and res.bound_reason and res.bound_reason[0]:
            self.bound_reason = str(res.bound_reason[0])
        trig = np.asarray(res.trigger)
        tx = trig.sum(axis=1) if trig.any() else np.asarray(res.extra.get("poses_received", np.full(n, S)))
        self.transmissions += int(tx.sum())
        self.transmissions_max = max(self.transmissions_max, int(tx.max()))
        self.n += n

    def merge(self, other: MonteCarloStats) -> MonteCarloStats:
        """This and ``other`` (the same condition, disjoint trials) together; ``self`` is updated."""
        require(len(other.t) == len(self.t), "merge", "the two runs have different time grids")
        self.e_hist += other.e_hist
        for name in SUMMARIES:
            self.summary_hist[name] += other.summary_hist[name]
            self.summary_sum[name] += other.summary_sum[name]
            self.summary_min[name] = min(self.summary_min[name], other.summary_min[name])
            self.summary_max[name] = max(self.summary_max[name], other.summary_max[name])
        self.violations += other.violations
        self.violating_trials += other.violating_trials
        self.transmissions += other.transmissions
        self.transmissions_max = max(self.transmissions_max, other.transmissions_max)
        if other.bound_max is not None:
            self.bound_max = other.bound_max.copy() if self.bound_max is None else \
                np.maximum(self.bound_max, other.bound_max)
        self.bound_trials += other.bound_trials
        self.bound_kind = self.bound_kind or other.bound_kind
        self.bound_reason = self.bound_reason or other.bound_reason
        self.n += other.n
        return self

    def quantile(self, p: float) -> np.ndarray:
        """Per-step empirical ``p``-quantile of ``‖e(t)‖`` [m] (bin upper edge, see the module)."""
        rank = max(1, math.ceil(p * self.n))
        return quantile_from_counts(self.e_hist, np.full(len(self.t), rank))

    def summary_row(self) -> Dict[str, float]:
        """One flat row: trials, mean/max of each summary, p99 of the max, violations, transmissions."""
        row: Dict[str, float] = {"trials": self.n}
        for name in SUMMARIES:
            row[f"{name}_mean_m"] = self.summary_sum[name] / max(self.n, 1)
            row[f"{name}_max_m"] = self.summary_max[name]
        rank = max(1, math.ceil(0.99 * self.n))
        row["max_p99_m"] = float(quantile_from_counts(self.summary_hist["max"], np.asarray(rank)))
        row["violations"] = self.violations
        row["violating_trials"] = self.violating_trials
        row["transmissions_mean"] = self.transmissions / max(self.n, 1)
        row["transmissions_max"] = self.transmissions_max
        row["bound_max_m"] = float(np.max(self.bound_max)) if self.bound_max is not None else math.nan
        return row


def default_chunk(steps: int) -> int:
    """Trials a chunk so that its arrays stay about :data:`CHUNK_BYTES`."""
    return max(1, int(CHUNK_BYTES // (BYTES_PER_TRIAL_STEP * max(steps, 1))))


def chunks(trials: int, chunk: int) -> List[Tuple[int, int]]:
    """``(first, n)`` of each chunk of ``trials`` trials."""
    require(int(trials) == trials and trials >= 1, "--trials", f"must be an integer >= 1, got {trials!r}")
    require(int(chunk) == chunk and chunk >= 1, "--chunk", f"must be an integer >= 1, got {chunk!r}")
    return [(a, min(chunk, trials - a)) for a in range(0, int(trials), int(chunk))]


def lateral_offsets(traj: Any, streams: TrialStreams, n: int, e0_m: float,
                    random: bool = True) -> Optional[np.ndarray]:
    """Initial base-point offsets ``e0_m · U(−1, 1)`` across the reference's start direction ``(n, 2)`` [m].

    Experiment 4's reading (``e(0) = 2 U(±n/5)``, :func:`~trajectory_tracking.experiments.exp34.
    exp4_initial_offsets`) with ``e0_m = 0.4 n``; ``random=False``: ``e0_m`` to the left in every
    trial (Experiment 7's); None when ``e0_m`` is 0.
    """
    if not e0_m:
        return None
    v0 = np.asarray(traj.velocity()[0], dtype=float)
    th0 = math.atan2(v0[1], v0[0])
    mag = e0_m * (2.0 * streams.uniform(OFFSET_STREAM, n, 1)[:, 0] - 1.0) if random else np.full(n, e0_m)
    return mag[:, None] * np.array([-math.sin(th0), math.cos(th0)])[None, :]


def run_chunk(traj: Any, controller: str, first: int, n: int, seed: int, e0_m: float = 0.0,
              sim_kwargs: Optional[Dict[str, Any]] = None, e0_random: bool = True) -> MonteCarloStats:
    """Trials ``[first, first + n)`` of a run, simulated and folded into :class:`MonteCarloStats`."""
    kw = dict(sim_kwargs or {})
    require("seed" not in kw and "trials" not in kw and "streams" not in kw, "sim_kwargs",
            "seed, trials and streams are the runner's")
    streams = TrialStreams(seed, first)
    res = simulate(traj, controller, trials=n, streams=streams,
                   start_offsets=lateral_offsets(traj, streams, n, e0_m, e0_random), **kw)
    require(len(res.group_labels) == 1, "sim_kwargs", "a streaming run is one condition (no per-group lists)")
    st = MonteCarloStats.empty(res.t)
    st.add_result(res)
    return st


def run(traj: Any, controller: str, *, trials: int, seed: int, chunk: Optional[int] = None, e0_m: float = 0.0,
        progress: bool = True, label: str = "monte carlo",
        on_chunk: Optional[Callable[[MonteCarloStats], None]] = None, client: Any = None,
        e0_random: bool = True, **sim_kwargs: Any) -> MonteCarloStats:
    """``trials`` trials of one condition in chunks of ``chunk`` (default :func:`default_chunk`), in order.

    ``sim_kwargs`` go to :func:`~trajectory_tracking.simulation.simulate` (``l``, ``k``, ``noise``, ...);
    ``e0_m``, ``e0_random``: the initial offset (:func:`lateral_offsets`); a progress bar counts
    the trials on a terminal (``progress``). ``client``: a Dask client whose
    workers run the chunks (a few in flight a worker); they are merged in chunk order, so the
    result is the one of the serial run.
    """
    if chunk is None:
        steps = len(make_reference(traj, sim_kwargs.get("dt")).t)
        chunk = default_chunk(steps)
    total: Optional[MonteCarloStats] = None
    parts = chunks(trials, chunk)
    with progress_bar(trials, label, enabled=progress) as bar:
        for st in _chunk_results(parts, client, traj, controller, seed, e0_m, sim_kwargs, e0_random):
            total = st if total is None else total.merge(st)
            bar.update(st.n)
            if on_chunk is not None:
                on_chunk(total)
    assert total is not None
    return total


IN_FLIGHT_PER_WORKER = 2
"""Chunks submitted ahead a Dask worker (bounds the results held before their merge)."""


def _chunk_results(parts: List[Tuple[int, int]], client: Any, traj: Any, controller: str, seed: int,
                   e0_m: float, sim_kwargs: Dict[str, Any], e0_random: bool) -> Iterator[MonteCarloStats]:
    """Each chunk's statistics, in chunk order (in this process, or on ``client``'s workers)."""
    if client is None:
        for first, n in parts:
            yield run_chunk(traj, controller, first, n, seed, e0_m, sim_kwargs, e0_random)
        return
    window = IN_FLIGHT_PER_WORKER * max(1, len(client.scheduler_info()["workers"]))
    traj_f = client.scatter(traj, broadcast=True)

    def submit(part: Tuple[int, int]) -> Any:
        return client.submit(run_chunk, traj_f, controller, part[0], part[1], seed, e0_m, sim_kwargs,
                             e0_random, pure=False)

    todo = iter(parts)
    pending: Deque[Any] = deque(submit(part) for part in itertools.islice(todo, window))
    while pending:
        st = pending.popleft().result()
        nxt = next(todo, None)
        if nxt is not None:
            pending.append(submit(nxt))
        yield st


def progress_bar(total: int, label: str, enabled: bool = True) -> Any:
    """A bar on a terminal: tqdm's when installed, else :mod:`trajectory_tracking.progress`'s."""
    try:
        from tqdm import tqdm
    except ImportError:
        from trajectory_tracking.progress import Progress
        return Progress(total, label, quiet=not enabled)
    return tqdm(total=total, desc=label, unit="trial", disable=None if enabled else True, leave=False)
