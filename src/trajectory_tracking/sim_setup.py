"""The simulator's run, resolved before its first step (:func:`trajectory_tracking.simulation.simulate`).

:func:`resolve_groups` checks the per-group arguments (noise, delay, pose drops, request delay,
labels) and spreads the single ones over the ``G`` groups; :func:`draw_noise` draws the noise of
(3.1) up front, per trial and time-major; :func:`start_pose` is the start (2.2). None of them
knows a controller by name.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, List, Optional, Sequence, Tuple, Union

import numpy as np

from trajectory_tracking.controllers.base import RunSetup
from trajectory_tracking.errors import require
from trajectory_tracking.noise import NO_NOISE, NoiseModel
from trajectory_tracking.sim_reference import Reference, reference_heading
from trajectory_tracking.trial_streams import TrialStreams

FloatArray = np.ndarray


def is_count(x: Any) -> bool:
    """Whether ``x`` is a whole number (``3`` or ``3.0``; not NaN, ±inf or ``2.5``)."""
    try:
        return bool(int(x) == x)
    except (TypeError, ValueError, OverflowError):
        return False


def as_groups(x: Any, name: str) -> Optional[List[Any]]:
    """``x`` as a list of per-group values (a scalar is one group), None for None."""
    if x is None:
        return None
    if isinstance(x, (list, tuple)) or (isinstance(x, np.ndarray) and x.ndim == 1):
        require(len(x) >= 1, name, "an empty sequence")
        return list(x)
    return [x]


@dataclass
class Groups:
    """The per-group arguments of a run, each spread to ``G`` entries."""

    noises: List[NoiseModel]
    delays: List[int]
    """Heading delay ``δ / h`` [steps]."""
    drops: List[float]
    """Pose-drop probability [-]."""
    req_delays: List[int]
    """A triggered controller's measurement delay [steps]."""
    labels: List[str]

    @property
    def G(self) -> int:
        """The number of groups."""
        return len(self.noises)


def resolve_groups(noise: Union[NoiseModel, Sequence[NoiseModel]],
                   delay_steps: Union[int, Sequence[int], None], delay_s: Union[float, Sequence[float], None],
                   pose_drop: Union[float, Sequence[float]], request_delay_s: Union[float, Sequence[float]],
                   group_labels: Optional[Sequence[str]], h: float) -> Groups:
    """Check the per-group arguments (one clear error each) and spread them over the groups."""
    noises = as_groups(noise, "noise") or [NO_NOISE]
    for nz in noises:
        require(isinstance(nz, NoiseModel), "noise", f"must be a NoiseModel, got {nz!r}")
    require(delay_steps is None or delay_s is None, "--delay", "give --delay or --delay-steps, not both")
    if delay_s is not None:
        dls = as_groups(delay_s, "--delay") or [0.0]
        for d in dls:
            require(math.isfinite(float(d)) and float(d) >= 0, "--delay", f"must be >= 0 s, got {d!r}")
        delays = [round(float(d) / h) for d in dls]
    else:
        dl = as_groups(delay_steps, "--delay-steps") or [0]
        for d in dl:
            require(is_count(d) and d >= 0, "--delay-steps", f"must be an integer >= 0, got {d!r}")
        delays = [int(d) for d in dl]
    drops = [float(x) for x in (as_groups(pose_drop, "pose_drop") or [0.0])]
    for x in drops:
        require(math.isfinite(x) and 0.0 <= x < 1.0, "pose_drop", f"must be in [0, 1), got {x!r}")
    rdl = as_groups(request_delay_s, "request_delay_s") or [0.0]
    for d in rdl:
        require(math.isfinite(float(d)) and float(d) >= 0, "request_delay_s", f"must be >= 0 s, got {d!r}")
    req_delays = [round(float(d) / h) for d in rdl]
    G = max(len(noises), len(delays), len(drops), len(req_delays))
    require(len(noises) in (1, G) and len(delays) in (1, G), "noise/delay",
            f"per-group sequences must have the same length, got {len(noises)} and {len(delays)}")
    require(len(drops) in (1, G), "pose_drop", f"needs 1 or {G} values (one per group), got {len(drops)}")
    require(len(req_delays) in (1, G), "request_delay_s",
            f"needs 1 or {G} values (one per group), got {len(req_delays)}")
    if group_labels is None:
        labels = [f"level {i + 1}" for i in range(G)] if G > 1 else ["all"]
    else:
        labels = [str(s) for s in group_labels]
        require(len(labels) == G, "group_labels", f"needs {G} labels, got {len(labels)}")
    return Groups(noises=noises * G if len(noises) == 1 else noises,
                  delays=delays * G if len(delays) == 1 else delays,
                  drops=drops * G if len(drops) == 1 else drops,
                  req_delays=req_delays * G if len(req_delays) == 1 else req_delays, labels=labels)


@dataclass
class NoiseDraw:
    """The noise of (3.1) of every step and trial, time-major ``(S, T)``.

    The robot executes ``v + n_v_add + n_v_mul v`` and ``w + n_w_add + n_w_mul w``.
    """

    nv_add: FloatArray
    nw_add: FloatArray
    nv_mul: FloatArray
    nw_mul: FloatArray
    any_mul: bool
    """Whether any command-relative term is nonzero (else the step skips the products)."""

    def executed(self, s: int, v: FloatArray, w: FloatArray) -> Tuple[FloatArray, FloatArray]:
        """The noise ``(n_v, n_w)`` added to the command ``(v, w)`` at step ``s`` (3.1)."""
        if self.any_mul:
            return self.nv_add[s] + self.nv_mul[s] * v, self.nw_add[s] + self.nw_mul[s] * w
        return self.nv_add[s], self.nw_add[s]


def draw_noise(setup: RunSetup, rng: np.random.Generator, streams: Optional[TrialStreams],
               noise_sequences: Optional[Tuple[FloatArray, FloatArray, FloatArray, FloatArray]],
               cmd_v_max: float, S: int) -> NoiseDraw:
    """Draw each group's noise (or take ``noise_sequences``), appending its ``n̄_v, n̄_w`` to ``setup``.

    The a priori bounds go to ``setup.n_v_bar, setup.n_w_bar`` (0 for given noise: set after
    the run from the executed noise). ``cmd_v_max`` is the a priori ``|v|`` bound of any ``θ̂``
    (cf. (2.15)); ``|w|`` is bounded by it over ``ℓ``.
    """
    ref, l, h, trials = setup.ref, setup.l, setup.h, setup.trials  # noqa: E741
    T = len(setup.group)
    nv_add = np.zeros((S, T))
    nw_add = np.zeros((S, T))
    nv_mul = np.zeros((S, T))
    nw_mul = np.zeros((S, T))
    any_mul = False
    for gi, nz in enumerate(setup.noises):
        rows = slice(gi * trials, (gi + 1) * trials)
        if noise_sequences is not None:  # given noise: the bounds are the executed ones, after the run
            setup.n_v_bar.append(0.0)
            setup.n_w_bar.append(0.0)
            continue
        xi_v, xi_w = nz.unit(rng, trials, S, h) if streams is None else streams.unit(gi, nz, trials, S, h)
        a_v, a_w = nz.scale(xi_v, xi_w, ref.v_r, l)
        if nz.relative_to == "command":
            nv_mul[:, rows], nw_mul[:, rows] = a_v.T, a_w.T
            any_mul = any_mul or not nz.is_zero
        else:
            nv_add[:, rows], nw_add[:, rows] = a_v.T, a_w.T
        nb = nz.bounds(setup.v_r_max, l, v_cmd_max=cmd_v_max, w_cmd_max=cmd_v_max / l)
        setup.n_v_bar.append(nb[0])
        setup.n_w_bar.append(nb[1])
    if noise_sequences is not None:
        require(len(noise_sequences) == 4, "noise_sequences", "needs (n_v_add, n_w_add, n_v_mul, n_w_mul)")
        seqs = [np.asarray(a, dtype=float) for a in noise_sequences]
        for a in seqs:
            require(a.shape == (T, S) and bool(np.all(np.isfinite(a))), "noise_sequences",
                    f"each must be finite and shaped (trials, steps) = {(T, S)}, got {a.shape}")
        nv_add, nw_add, nv_mul, nw_mul = (np.ascontiguousarray(a.T) for a in seqs)
        any_mul = bool(np.any(nv_mul != 0) or np.any(nw_mul != 0))
    return NoiseDraw(nv_add=nv_add, nw_add=nw_add, nv_mul=nv_mul, nw_mul=nw_mul, any_mul=any_mul)


def start_pose(ref: Reference, l: float, start: Optional[Sequence[float]],  # noqa: E741
               start_base: Optional[Sequence[float]]) -> Tuple[float, float, float]:
    """Centroid pose ``(x_c, y_c, θ)`` at ``t = 0`` (the base point by (2.2))."""
    require(start is None or start_base is None, "start", "give either start or start_base, not both")
    if start is not None:
        require(len(start) == 3 and all(math.isfinite(float(a)) for a in start), "--start",
                f"needs three finite numbers X,Y,THETA, got {start!r}")
        return float(start[0]), float(start[1]), float(start[2])
    if start_base is not None:
        require(len(start_base) == 3 and all(math.isfinite(float(a)) for a in start_base), "start_base",
                f"needs three finite numbers, got {start_base!r}")
        xb, yb, th = (float(a) for a in start_base)
        return xb - l * math.cos(th), yb - l * math.sin(th), th
    th = reference_heading(ref)
    return (float(ref.zr[0, 0] - l * math.cos(th)), float(ref.zr[0, 1] - l * math.sin(th)), th)


def start_state(x0: float, y0: float, th0: float, T: int,
                start_offsets: Optional[FloatArray]) -> Tuple[FloatArray, FloatArray, FloatArray]:
    """Each trial's centroid ``(x_c, y_c, θ)`` at ``t = 0``, displaced by ``start_offsets`` ``(T, 2)`` [m]."""
    xc = np.full(T, x0)
    yc = np.full(T, y0)
    th = np.full(T, th0)
    if start_offsets is not None:
        off = np.asarray(start_offsets, dtype=float)
        require(off.shape == (T, 2) and bool(np.all(np.isfinite(off))), "start_offsets",
                f"must be finite and shaped (trials, 2) = {(T, 2)}, got {off.shape}")
        xc = xc + off[:, 0]
        yc = yc + off[:, 1]
    return xc, yc, th
