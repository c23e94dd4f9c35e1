"""The estimator interface: what every pose estimator declares, takes and returns.

An estimator is one module of this package with one :class:`Estimator` subclass, listed once in
:mod:`trajectory_tracking.estimators.registry`. It declares

- its parameters (:class:`~trajectory_tracking.controllers.base.Param`: unit, default, range),
  checked by :meth:`Estimator.resolve`;
- what it takes (:class:`Takes`): the ``zb`` position, the ``zb`` body's yaw, the ``zc``
  position, the robot's odometry;
- its run (:class:`EstimatorRun`), vectorized over ``T`` trials (``T = 1`` on the robot):
  :meth:`~EstimatorRun.command` (the command ``(v, w)`` sent at ``t``, in force until the next),
  :meth:`~EstimatorRun.update` (a pose sample stamped ``stamp``, possibly late, out of order,
  or missing for some trials), :meth:`~EstimatorRun.query` (the estimate at any time ``t``:
  mean ``(T, 3)`` and covariance ``(T, 3, 3)``, or None where the estimator has none).

The state is the unicycle's (2.1): the centroid ``(x, y)`` [m] and the heading ``θ`` [rad]
(unwrapped); the base point is ``z_b = (x, y) + ℓ (cos θ, sin θ)`` (2.2). Between samples every
estimator moves its state with the commands sent (exact arcs of constant ``(v, w)``,
:func:`arc_step`), which is the ``∫ w`` term of (3.6) and the executor's age compensation.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field
from typing import Any, Dict, List, Mapping, Optional, Tuple

import numpy as np

from trajectory_tracking.controllers.base import Param
from trajectory_tracking.errors import require

__all__ = ["Arcs", "CommandLog", "Estimator", "EstimatorRun", "EstimatorSetup", "Measurement", "Param",
           "PoseTrack",
           "Takes", "arc_step", "arcs", "base_point", "centroid"]

FloatArray = np.ndarray

_TINY_TURN = 1e-9


def arc_step(x: FloatArray, y: FloatArray, th: FloatArray, v: Any, w: Any,
             dt: float) -> Tuple[FloatArray, FloatArray, FloatArray]:
    """Exact solution of the unicycle (2.1) for constant ``(v, w)`` over ``dt`` [s], vectorized.

    The chord of an arc has the direction of the mid-arc heading and the length
    ``v dt sinc(w dt / 2)``, which is also exact (to rounding) for straight lines.
    """
    if dt <= 0.0:
        return x, y, th
    dth = np.asarray(w, dtype=float) * dt
    half = 0.5 * dth
    small = np.abs(half) < _TINY_TURN
    sinc = np.where(small, 1.0 - half * half / 6.0, np.sin(half) / np.where(small, 1.0, half))
    chord = np.asarray(v, dtype=float) * dt * sinc
    thm = th + half
    return x + chord * np.cos(thm), y + chord * np.sin(thm), th + dth


def base_point(mean: FloatArray, l: float) -> FloatArray:  # noqa: E741
    """``z_b`` (2.2) of centroid poses ``(..., 3)`` [m], ``(..., 2)``."""
    th = mean[..., 2]
    return np.stack((mean[..., 0] + l * np.cos(th), mean[..., 1] + l * np.sin(th)), axis=-1)


def centroid(zb: FloatArray, th: FloatArray, l: float) -> FloatArray:  # noqa: E741
    """The centroid ``(..., 2)`` of base points ``zb`` with headings ``th`` (2.2)."""
    return np.stack((zb[..., 0] - l * np.cos(th), zb[..., 1] - l * np.sin(th)), axis=-1)


class CommandLog:
    """The commands sent, ``(t_i, v_i, w_i)``, ``v_i, w_i`` of shape ``(T,)``, kept ``horizon_s``.

    Command ``i`` is in force on ``[t_i, t_{i+1})``; before the first the robot is at rest.
    """

    def __init__(self, T: int, horizon_s: float) -> None:
        """An empty log for ``T`` trials."""
        self.T = T
        self.horizon_s = float(horizon_s)
        self.t: List[float] = []
        self.v: List[FloatArray] = []
        self.w: List[FloatArray] = []
        self.vi: List[FloatArray] = []  # ∫ v from the first command to t_i [m]
        self.wi: List[FloatArray] = []  # ∫ w [rad]

    def add(self, t: float, v: Any, w: Any) -> None:
        """The command sent at ``t`` (a command at the newest time replaces it)."""
        v = np.broadcast_to(np.asarray(v, dtype=float), (self.T,)).copy()
        w = np.broadcast_to(np.asarray(w, dtype=float), (self.T,)).copy()
        if self.t and t <= self.t[-1]:
            require(t == self.t[-1], "command", f"stamps must not go back: {t!r} < {self.t[-1]!r}")
            self.v[-1], self.w[-1] = v, w
            return
        if self.t:
            dt = float(t) - self.t[-1]
            self.vi.append(self.vi[-1] + dt * self.v[-1])
            self.wi.append(self.wi[-1] + dt * self.w[-1])
        else:
            self.vi.append(np.zeros(self.T))
            self.wi.append(np.zeros(self.T))
        self.t.append(float(t))
        self.v.append(v)
        self.w.append(w)
        # keep one command older than the horizon (it is in force at the horizon's start)
        cut = bisect.bisect_right(self.t, self.t[-1] - self.horizon_s) - 1
        if cut > 0:
            del self.t[:cut], self.v[:cut], self.w[:cut], self.vi[:cut], self.wi[:cut]

    def integral(self, t: float) -> Tuple[FloatArray, FloatArray]:
        """``(∫ v, ∫ w)`` of the commands from the first one kept to ``t`` [m, rad], ``(T,)`` each.

        Differences of two of them are the commanded travel and turn between two times (within
        the horizon); before the first command the robot is at rest.
        """
        i = bisect.bisect_right(self.t, t) - 1
        if i < 0:
            return np.zeros(self.T), np.zeros(self.T)
        dt = t - self.t[i]
        return self.vi[i] + dt * self.v[i], self.wi[i] + dt * self.w[i]

    def segments(self, t0: float, t1: float) -> List[Tuple[float, FloatArray, FloatArray]]:
        """``(dt, v, w)`` of the commands in force over ``[t0, t1]``, in order (rest before the first)."""
        out: List[Tuple[float, FloatArray, FloatArray]] = []
        if t1 <= t0:
            return out
        i = bisect.bisect_right(self.t, t0) - 1
        t = t0
        zero = np.zeros(self.T)
        while t < t1:
            t_next = min(self.t[i + 1] if i + 1 < len(self.t) else t1, t1)
            if i >= 0:
                out.append((t_next - t, self.v[i], self.w[i]))
            else:
                out.append((t_next - t, zero, zero))
            t = t_next
            i += 1
        return out

    def propagate(self, pose: FloatArray, t0: float, t1: float) -> FloatArray:
        """Centroid poses ``(T, 3)`` at ``t0`` moved to ``t1`` by exact arcs (2.1) of the commands."""
        segs = self.segments(t0, t1)
        return pose if not segs else arcs(pose, segs).end


@dataclass
class Arcs:
    """Consecutive arcs (2.1) from a pose: per interval ``i`` ``(n, T)`` arrays.

    Attributes:
        end: the pose ``(T, 3)`` after the last arc.
        x: the centroid x after each arc [m].
        y: the centroid y after each arc [m].
        cos_mid: ``cos`` of each arc's mid heading (its chord's direction).
        sin_mid: ``sin`` of it.
        dt: each interval's length [s], ``(n, 1)``.
    """

    end: FloatArray
    x: FloatArray
    y: FloatArray
    cos_mid: FloatArray
    sin_mid: FloatArray
    dt: FloatArray


def arcs(pose: FloatArray, segs: List[Tuple[float, FloatArray, FloatArray]]) -> Arcs:
    """The arcs of :meth:`CommandLog.segments` from ``pose`` ``(T, 3)``, all at once (cumulative sums).

    The same chords as :func:`arc_step` (length ``v dt sinc(w dt / 2)`` along the mid-arc heading).
    """
    dt = np.array([sg[0] for sg in segs])[:, None]
    v = np.stack([sg[1] for sg in segs])
    w = np.stack([sg[2] for sg in segs])
    half = 0.5 * w * dt
    small = np.abs(half) < _TINY_TURN
    sinc = np.where(small, 1.0 - half * half / 6.0, np.sin(half) / np.where(small, 1.0, half))
    turn = np.cumsum(2.0 * half, axis=0)
    thm = pose[:, 2] + turn - half
    chord = v * dt * sinc
    c, s = np.cos(thm), np.sin(thm)
    px = pose[:, 0] + np.cumsum(chord * c, axis=0)
    py = pose[:, 1] + np.cumsum(chord * s, axis=0)
    end = np.stack((px[-1], py[-1], pose[:, 2] + turn[-1]), axis=-1)
    return Arcs(end=end, x=px, y=py, cos_mid=c, sin_mid=s, dt=dt)


class PoseTrack:
    """The newest pose of each trial, kept moved to one common time by the commands (2.1).

    Trials get samples at their own stamps (drops), possibly late: :meth:`set` puts a pose
    stamped ``stamp`` in place for the trials whose newest sample it is, moved to the common
    time; :meth:`at` moves the poses to any later time.
    """

    def __init__(self, log: CommandLog, pose0: FloatArray, t0: float) -> None:
        """Start from ``pose0`` ``(T, 3)`` at ``t0`` (taken as a sample of every trial)."""
        self.log = log
        self.pose = np.array(pose0, dtype=float)
        self.t = float(t0)
        self.t_last = np.full(len(self.pose), float(t0))

    def fresh(self, stamp: float, mask: FloatArray) -> FloatArray:
        """``(T,)`` bool: the trials of ``mask`` to which a sample stamped ``stamp`` is news."""
        return np.asarray(mask, dtype=bool) & (stamp > self.t_last)

    def heading_at(self, stamp: float) -> FloatArray:
        """The kept heading moved to ``stamp`` (before or after the common time) by ``∫ w``."""
        return self.pose[:, 2] + (self.log.integral(stamp)[1] - self.log.integral(self.t)[1])

    def set(self, stamp: float, rows: FloatArray, pose: FloatArray) -> None:
        """Trials ``rows`` get ``pose`` ``(T, 3)`` (centroid, θ) stamped ``stamp``."""
        if stamp >= self.t:
            self.pose = self.log.propagate(self.pose, self.t, stamp)
            self.t = float(stamp)
            self.pose[rows] = pose[rows]
        else:
            moved = self.log.propagate(pose, stamp, self.t)
            self.pose[rows] = moved[rows]
        self.t_last[rows] = stamp

    def at(self, t: float) -> FloatArray:
        """The poses ``(T, 3)`` at ``t`` (at the common time if ``t`` is before it)."""
        return self.log.propagate(self.pose, self.t, t) if t > self.t else self.pose.copy()


@dataclass
class Measurement:
    """One motion-capture frame for ``T`` trials (arrays of the trials that got it, per ``mask``).

    Attributes:
        zb: the base point ``z_b`` [m], ``(T, 2)``.
        yaw: the ``zb`` body's yaw [rad], ``(T,)``, or None (not measured).
        zc: the centroid ``z_c`` [m], ``(T, 2)``, or None (no ``zc`` body).
        mask: ``(T,)`` bool, the trials whose sample arrived (None: all).
    """

    zb: FloatArray
    yaw: Optional[FloatArray] = None
    zc: Optional[FloatArray] = None
    mask: Optional[FloatArray] = None

    def got(self, T: int) -> FloatArray:
        """``(T,)`` bool mask (all True when None)."""
        return np.ones(T, dtype=bool) if self.mask is None else np.asarray(self.mask, dtype=bool)


@dataclass(frozen=True)
class Takes:
    """What an estimator takes: ``yaw`` / ``zc`` needed, ``odom`` usable."""

    yaw: bool = False
    zc: bool = False
    odom: bool = False


@dataclass
class EstimatorSetup:
    """What a run of an estimator knows at its start.

    Attributes:
        T: trials.
        l: base-point offset ℓ [m] (2.2).
        pose0: ``(T, 3)`` the centroid pose at ``t0`` [m, m, rad] (the first measurement).
        t0: the start time [s].
        n_v_bar: ``(T,)`` the actuation noise bound on ``v`` (3.1) [m/s].
        n_w_bar: ``(T,)`` on ``w`` [rad/s].
        params: the resolved parameters.
    """

    T: int
    l: float  # noqa: E741
    pose0: FloatArray
    t0: float = 0.0
    n_v_bar: FloatArray = field(default_factory=lambda: np.zeros(1))
    n_w_bar: FloatArray = field(default_factory=lambda: np.zeros(1))
    params: Dict[str, float] = field(default_factory=dict)


class EstimatorRun:
    """One run of an estimator over ``T`` trials (subclass per module).

    Attributes:
        counters: name -> ``(T,)`` int counts (``fused``, ``rejected_gate``, ``too_old``, ...).
    """

    def __init__(self, setup: EstimatorSetup) -> None:
        """Keep the setup; a command log over the estimator's horizon."""
        self.setup = setup
        self.T = setup.T
        self.l = setup.l
        self.log = CommandLog(setup.T, setup.params.get("history_s", 2.0))
        self.counters: Dict[str, FloatArray] = {"fused": np.zeros(setup.T, dtype=int)}

    def command(self, t: float, v: Any, w: Any) -> None:
        """The command ``(v, w)`` [m/s, rad/s] sent at ``t`` [s], in force until the next."""
        self.log.add(t, v, w)

    def odom(self, t: float, v: Any, w: Any) -> None:
        """The robot's odometry twist at ``t`` (used where :attr:`Takes.odom`; default: ignored)."""

    def update(self, stamp: float, meas: Measurement) -> None:
        """A pose sample stamped ``stamp`` [s] (possibly older than earlier ones)."""
        raise NotImplementedError

    def query(self, t: float) -> Tuple[FloatArray, Optional[FloatArray]]:
        """Mean ``(T, 3)`` (centroid x, y [m], θ [rad]) and covariance ``(T, 3, 3)`` (or None) at ``t``."""
        raise NotImplementedError


class Estimator:
    """A pose estimator as the simulator and the executor use it. Subclass per module.

    Attributes:
        name: the registry's name.
        title: a few words for tables.
        parameters: the declared parameters.
        takes: what it measures.
        covariance: it reports a covariance.
    """

    name = ""
    title = ""
    parameters: Tuple[Param, ...] = ()
    takes = Takes()
    covariance = False

    def resolve(self, given: Optional[Mapping[str, Any]]) -> Dict[str, float]:
        """The declared parameters: ``given`` where set, else the defaults; checked (ParameterError)."""
        given = dict(given or {})
        names = {p.name for p in self.parameters}
        extra = sorted(set(given) - names)
        have = ", ".join(sorted(names)) or "none"
        require(not extra, "estimator_params",
                f"{self.name} has no parameter {', '.join(extra)} (it has: {have})")
        return {p.name: p.check(given.get(p.name, p.default)) for p in self.parameters}

    def start(self, setup: EstimatorSetup) -> EstimatorRun:
        """A fresh run (``setup.params`` already resolved)."""
        raise NotImplementedError
