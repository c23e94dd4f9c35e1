"""The executor's whole logic, pure Python (no ROS): the ROS node is a thin wrapper over it.

:class:`Executor` turns delivered poses and the clock into velocity commands for the three
modes below, and the bag-replay tests drive it with recorded poses and no ROS:

- ``open_loop``: no feedback. The executor integrates its own noiseless model from the start
  pose and commands ``[v, w]ᵀ = J(θ̂)⁻¹ ż_r`` with ``θ̂`` the model's heading (the thesis'
  open-loop scripts; (2.7) with ``K = 0``).
- ``closed_loop``: the robust law (3.2) ``[v, w]ᵀ = J(θ̂)⁻¹ (ż_r + K(e))`` with the saturated
  gain (2.8) on the *predicted* base point (age compensation, below); the bound in force is
  (3.8) (:class:`trajectory_tracking.robust.RobustBound`, when it exists for the parameters).
- ``intermittent``: (4.6)/(4.7) with the communication policy (4.18)/(4.22): a measurement is
  *requested* (the node publishes ``link/request``) only at the policy's trigger times; between
  triggers the executor runs the noiseless model (4.1) from the last measured state; the bound
  in force is ``e_upper`` (4.14).

Age compensation: a pose is the state at its ``header.stamp``, older than *now* by the
motion-capture and link delays. The executor keeps a short history of the commands it sent,
``(t_i, v_i, w_i)`` (command ``i`` in force on ``[t_i, t_{i+1})``), and integrates the unicycle
(2.1) exactly (arcs of constant ``v, w``) from the pose's stamp to now, so the controller uses
the base point predicted for now. For constant commands the prediction is exact.

Heading sources (``heading_source``): ``orientation`` (yaw of the ``zb`` body's quaternion),
``two_points`` (``θ = atan2(y_b − y_c, x_b − x_c)`` from the ``zb`` and ``zc`` bodies with the
same stamp, Chapter 4 footnote), ``estimate`` ((3.6) from delayed positions only: the direction
of travel between two consecutive base-point samples, corrected for the base-point offset by
the commands sent meanwhile (``angle(ż_b) = θ + atan2(ℓ w, v)`` from (2.3)), then propagated
to now by ``∫ w`` of the commands, which is the ``∫_{t−δ}^{t} w ds`` term of (3.6)).

Safety, never optional: every command goes through :func:`trajectory_tracking.model.clamp_command`
(finite, ``|v| ≤ v_max``, ``|w| ≤ w_max``); non-finite poses and out-of-order stamps are
rejected and counted; in ``closed_loop`` a pose older than ``pose_timeout_s`` gives zero
velocity and the state ``stale_pose`` until fresh poses return (the trajectory clock is frozen
meanwhile, so tracking resumes where it stopped); zero velocity at the end of each segment and
of the trajectory; a clock that moves backwards resets the executor (zero, history cleared,
back to ``waiting``), it never kills it.

All times are seconds on one clock (ROS time in the node). No ROS import in this module.
"""

from __future__ import annotations

import bisect
import json
import math
from collections import deque
from dataclasses import asdict, dataclass, field, fields
from typing import Any, Deque, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from trajectory_tracking.clock_coherence import (
    HOLD,
    RESET,
    PoseAgeMonitor,
    check_delay_coherence,
    classify_backward_step,
    waiting_reason,
)
from trajectory_tracking.control import admissible_km, continuous_control, tune_gains
from trajectory_tracking.errors import (
    ParameterError,
    TrackingError,
    TrajectoryError,
    TrajectoryTooFastError,
    require,
)
from trajectory_tracking.gates import LimitsWarner, PoseGate, PoseGateParams, start_refusal, validate_gates
from trajectory_tracking.intermittent import IntermittentPolicy, optimal_u
from trajectory_tracking.liveness import Liveness
from trajectory_tracking.model import RobotLimits, clamp_command, wrap_angle
from trajectory_tracking.pose_pairing import HeldPose, PairWait
from trajectory_tracking.robust import RobustBound, estimate_heading, heading_error_bound, robust_control
from trajectory_tracking.run_control import IN_PROGRESS, STOPPED, SUSPENDED, RunControl
from trajectory_tracking.trajectory import Trajectory

__all__ = [
    "HEADING_SOURCES",
    "MODES",
    "START_ON",
    "STATES",
    "STATUS_PARAMS",
    "Command",
    "Executor",
    "ExecutorParams",
    "RollingStats",
    "propagate_unicycle",
    "yaw_from_quaternion",
]

MODES = ("open_loop", "closed_loop", "intermittent")
"""Values of the ``mode`` parameter."""

HEADING_SOURCES = ("orientation", "two_points", "estimate")
"""Values of the ``heading_source`` parameter."""

START_ON = ("receipt", "service")
"""Values of the ``start_on`` parameter: start when trajectory and first pose are there, or on the service."""

STATES = ("waiting", "ready", "running", "paused", "stale_pose", "finished", "error", SUSPENDED, STOPPED)
"""Executor states: ``waiting`` (no trajectory or no first pose yet), ``ready`` (waiting for the
start service), ``running``, ``paused`` (stopped at the end of a segment), ``stale_pose`` (no
fresh pose: zero velocity), ``finished`` (end of the trajectory: zero velocity), ``error`` (bad
parameter or trajectory: zero velocity, never moves), ``suspended`` and ``stopped`` (the pause
and stop services: :mod:`trajectory_tracking.run_control`)."""

STAMP_TOLERANCE_S = 1e-3
"""Two stamps closer than this are the same motion-capture frame (zb and zc pairing) [s]."""

FUTURE_TOLERANCE_S = 0.2
"""A pose stamped later than now by more than this is rejected (clock mismatch) [s]."""

BACKWARDS_TOLERANCE_S = 1e-3
"""The clock moving backwards by more than this resets the executor [s]."""

MAX_RECORDS = 250_000
"""Rows of the run record kept (about 35 min at 120 Hz); older rows are not dropped, new ones are."""


STATUS_PARAMS = ("mode", "epsilon_m", "v_max_mps", "w_max_radps", "l_m", "p", "noise_v_max_mps",
                 "noise_w_max_radps", "delay_s")
"""Parameters copied into every :meth:`Executor.status` (constant for an executor): with ``k``
and ``m`` (the gains in force) what a report needs to check (2.15), (3.8), (4.14) and (4.25)
from a bag alone."""


Heading = Union[float, Sequence[float], None]
"""A heading: ``θ`` [rad], a quaternion ``(x, y, z, w)``, or ``None``."""


# ---------------------------------------------------------------------- small pure helpers


def yaw_from_quaternion(q: Sequence[float]) -> float:
    """Yaw ``θ`` [rad] of a quaternion ``(x, y, z, w)`` (rotation about the world z axis).

    Args:
        q: quaternion ``(x, y, z, w)``, need not be normalised.

    Returns:
        The yaw in ``[-π, π]``.

    Raises:
        ValueError: non-finite components or a zero quaternion.
    """
    x, y, z, w = (float(c) for c in q)
    n = x * x + y * y + z * z + w * w
    if not (math.isfinite(n) and n > 1e-12):
        raise ValueError(f"invalid quaternion {tuple(q)!r}")
    return math.atan2(2.0 * (w * z + x * y), w * w + x * x - y * y - z * z)


def _arc(x: float, y: float, th: float, v: float, w: float, dt: float) -> Tuple[float, float, float]:
    """Exact solution of the unicycle (2.1) for constant ``v, w`` over ``dt`` from ``(x, y, θ)``."""
    if dt <= 0.0:
        return x, y, th
    dth = w * dt
    if abs(dth) < 1e-9:
        # second-order expansion of the arc (exact to rounding for straight lines)
        thm = th + 0.5 * dth
        return x + v * dt * math.cos(thm), y + v * dt * math.sin(thm), th + dth
    r = v / w
    th1 = th + dth
    return x + r * (math.sin(th1) - math.sin(th)), y - r * (math.cos(th1) - math.cos(th)), th1


def propagate_unicycle(
    state: Tuple[float, float, float],
    t0: float,
    t1: float,
    history: Sequence[Tuple[float, float, float]],
) -> Tuple[float, float, float]:
    """Integrate the unicycle (2.1) exactly from ``t0`` to ``t1`` under a command history.

    Command ``i`` of ``history`` (sorted by time) is in force on ``[t_i, t_{i+1})``, the last one
    until ``t1``; before the first command the robot is taken at rest. This is the executor's
    age compensation: a pose measured at ``t0`` (its stamp) is predicted at ``t1`` (now) with
    the commands sent meanwhile.

    Args:
        state: centroid ``(x, y, θ)`` at ``t0`` [m, m, rad].
        t0: start time [s].
        t1: end time [s]; nothing is done when ``t1 <= t0``.
        history: ``(t_i, v_i, w_i)`` [s, m/s, rad/s], sorted by ``t_i``.

    Returns:
        The centroid ``(x, y, θ)`` at ``t1`` (``θ`` not wrapped).
    """
    x, y, th = state
    if t1 <= t0:
        return x, y, th
    times = [h[0] for h in history]
    i = bisect.bisect_right(times, t0) - 1  # command in force at t0 (-1: none, at rest)
    t = t0
    while t < t1:
        t_next = times[i + 1] if i + 1 < len(times) else t1
        t_next = min(t_next, t1)
        if i >= 0:
            _, v, w = history[i]
            x, y, th = _arc(x, y, th, v, w, t_next - t)
        t = t_next
        i += 1
    return x, y, th


class RollingStats:
    """Percentiles of the last ``size`` samples of a quantity (period jitter, latency).

    Args:
        size: number of samples kept.
    """

    def __init__(self, size: int = 4096) -> None:
        self._buf: Deque[float] = deque(maxlen=size)
        self.count = 0

    def add(self, value: float) -> None:
        """Add a sample (non-finite samples are ignored)."""
        if math.isfinite(value):
            self._buf.append(float(value))
            self.count += 1

    def percentile(self, q: float) -> Optional[float]:
        """The ``q``-th percentile (0..100) of the kept samples, ``None`` when empty."""
        if not self._buf:
            return None
        return float(np.percentile(np.fromiter(self._buf, dtype=float), q))

    def percentiles(self, qs: Sequence[float], center: Optional[float] = None) -> Optional[List[float]]:
        """Several percentiles (0..100) at once (one copy of the samples), ``None`` when empty.

        Args:
            qs: the percentiles wanted.
            center: when given, the percentiles of ``|sample − center|`` (e.g. the period jitter).
        """
        if not self._buf:
            return None
        a = np.fromiter(self._buf, dtype=float, count=len(self._buf))
        if center is not None:
            a = np.abs(a - center)
        return [float(x) for x in np.percentile(a, qs)]

    def clear(self) -> None:
        """Forget every sample."""
        self._buf.clear()
        self.count = 0


# ---------------------------------------------------------------------- parameters


def _finite(x: Optional[float]) -> bool:
    return x is not None and isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


@dataclass
class ExecutorParams:
    """Every parameter of the executor, with units and defaults (the node's private parameters).

    Attributes:
        mode: ``open_loop`` | ``closed_loop`` | ``intermittent``.
        heading_source: ``orientation`` | ``two_points`` | ``estimate``.
        start_on: ``receipt`` (start when the trajectory and a first pose are there) | ``service``.
        l_m: base-point offset ``ℓ`` [m] (2.2), ``> 0``.
        v_max_mps: largest ``|v|`` [m/s], ``> 0``.
        w_max_radps: largest ``|w|`` [rad/s], ``> 0``.
        allow_limits_above_robot: accept ``v_max_mps``/``w_max_radps`` above the robot model's
            (``model.BURGER``, ``config/burger.yaml``); then warned about every minute.
        max_start_error_m: a trajectory starting farther than this from the robot's base point
            is refused [m], ``> 0`` (checked when both are known: at the trajectory's arrival
            when a pose is there, else at the start).
        frame_id: expected ``header.frame_id`` of the poses; ``""``: any.
        arena_x_min_m: arena box for the base point (pose gate), x lower bound [m].
        arena_x_max_m: arena box, x upper bound [m].
        arena_y_min_m: arena box, y lower bound [m].
        arena_y_max_m: arena box, y upper bound [m].
        jump_speed_margin_mps: jump gate: added to the base-point speed limit (2.3) [m/s], ``>= 0``.
        jump_noise_m: jump gate: position noise allowance [m], ``>= 0``.
        jump_turn_margin_radps: jump gate: added to ``w_max`` for the heading [rad/s], ``>= 0``.
        jump_noise_rad: jump gate: heading noise allowance [rad], ``>= 0``.
        zc_distance_tolerance_m: ``‖z_b − z_c‖`` must be ``ℓ`` within this [m], ``> 0``.
        zc_heading_tolerance_rad: the heading must be within this of ``atan2(z_b − z_c)`` [rad], ``> 0``.
        zc_pair_wait_s: orientation heading: longest wait of a ``zb`` for the ``zc`` of its frame
            before it is gated unpaired [s], ``>= 0`` (0: none; :mod:`trajectory_tracking.pose_pairing`).
        k: gain [1/s] of (2.8), ``> 0``; ``None``: tuned by (2.18).
        m: saturation radius [m] of (2.8), ``>= 0``; ``None``: tuned by (2.18).
        tune_margin: fraction of the admissible ``m k`` (2.18) used when tuning, in ``(0, 1]``.
        epsilon_m: tolerance ``ε`` [m] of the intermittent policy (4.22), ``> 0``.
        p: margin ``p`` of the intermittent policy (``p_k = min(p_min + p, 0.99)``), in ``[0, 1)``.
        noise_v_max_mps: assumed actuation-noise bound ``n̄_v`` [m/s] (3.1), ``>= 0``.
        noise_w_max_radps: assumed actuation-noise bound ``n̄_w`` [rad/s] (3.1), ``>= 0``.
        delay_s: assumed worst age ``δ`` [s] of a pose when it is used (link delay plus one
            motion-capture period) for the heading-error bound (3.3) in the bound (3.8), ``>= 0``;
            below ``pose_timeout_s`` and at least ``link_delay_s``
            (:mod:`trajectory_tracking.clock_coherence`).
        link_delay_s: the link's configured delay [s], ``>= 0`` (the launch passes it): the
            clock-offset estimate subtracts it from the smallest pose age.
        clock_offset_tolerance_s: a clock offset between the pose stamps and this clock larger than
            this is warned about [s], ``> 0``.
        rate_hz: command rate [Hz], ``> 0``.
        pose_timeout_s: a pose older than this is stale [s], ``> 0``.
        clock_back_tolerance_s: the clock stepping back by up to this holds the reference (zero
            velocity until it passes the old time again) instead of restarting the run [s], ``>= 0``.
        heartbeat_timeout_s: intermittent mode: no link heartbeat for this long is a dead link
            (zero velocity) [s], ``> 0`` (:mod:`trajectory_tracking.liveness`).
        odom_timeout_s: open loop: no robot odometry for this long is a dead link [s], ``> 0``.
        segment_pause_s: stop between two segments [s], ``>= 0`` (the start service resumes earlier).
        request_retry_s: intermittent mode: re-send a request unanswered for this long [s], ``> 0``.
        request_lead_s: intermittent mode: request this long before the trigger time [s], ``>= 0``
            (the sample then arrives about at the trigger).
        estimate_gain: ``estimate`` heading: weight of a new direction-of-travel reading, in ``(0, 1]``.
        estimate_min_step_m: ``estimate`` heading: smallest base-point displacement between two
            samples that gives a direction reading [m], ``> 0``.
        history_s: length of the command history kept for age compensation [s], ``> pose_timeout_s``
            plus one period (a pose of any usable age must find the command in force at its stamp).
    """

    mode: str = "closed_loop"
    heading_source: str = "orientation"
    start_on: str = "receipt"
    l_m: float = 0.0476
    v_max_mps: float = 0.22
    w_max_radps: float = 2.84
    allow_limits_above_robot: bool = False
    max_start_error_m: float = 1.0
    frame_id: str = "world"
    arena_x_min_m: float = -5.0
    arena_x_max_m: float = 5.0
    arena_y_min_m: float = -5.0
    arena_y_max_m: float = 5.0
    jump_speed_margin_mps: float = 0.25
    jump_noise_m: float = 0.05
    jump_turn_margin_radps: float = 2.0
    jump_noise_rad: float = 0.3
    zc_distance_tolerance_m: float = 0.02
    zc_heading_tolerance_rad: float = 0.5
    zc_pair_wait_s: float = 0.01
    k: Optional[float] = None
    m: Optional[float] = None
    tune_margin: float = 0.9
    epsilon_m: float = 0.05
    p: float = 0.25
    noise_v_max_mps: float = 0.01
    noise_w_max_radps: float = 0.1
    delay_s: float = 0.12
    link_delay_s: float = 0.0
    clock_offset_tolerance_s: float = 0.05
    rate_hz: float = 120.0
    pose_timeout_s: float = 0.5
    clock_back_tolerance_s: float = 0.1
    heartbeat_timeout_s: float = 0.5
    odom_timeout_s: float = 0.5
    segment_pause_s: float = 1.0
    request_retry_s: float = 0.3
    request_lead_s: float = 0.0
    estimate_gain: float = 0.5
    estimate_min_step_m: float = 0.004
    history_s: float = 3.0

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> ExecutorParams:
        """Build from a mapping (e.g. the node's private parameters); unknown keys are ignored.

        Args:
            values: parameter name -> value; ``None`` or ``""`` for ``k``/``m`` means "tune".

        Returns:
            The validated parameters.

        Raises:
            ParameterError: a value of the wrong type or out of range, naming the parameter.
        """
        kwargs: Dict[str, Any] = {}
        for f in fields(cls):
            if f.name not in values:
                continue
            val = values[f.name]
            default = f.default
            if f.name in ("k", "m") and (val is None or val == ""):
                kwargs[f.name] = None
                continue
            if isinstance(default, str):
                require(isinstance(val, str), f.name, f"must be a string, got {val!r}")
                kwargs[f.name] = val
            elif isinstance(default, bool):
                require(isinstance(val, bool), f.name, f"must be true or false, got {val!r}")
                kwargs[f.name] = val
            else:
                # a string is refused, never converted: k: '2.5' is a quoting mistake in the YAML
                ok = isinstance(val, (int, float)) and not isinstance(val, bool)
                require(ok, f.name, f"must be a number, got {val!r}")
                kwargs[f.name] = float(val)
        params = cls(**kwargs)
        params.validate()
        return params

    def validate(self) -> None:
        """Check every parameter.

        Raises:
            ParameterError: ``"<name>: <what is wrong>"`` for the first bad parameter.
        """
        require(self.mode in MODES, "mode", f"must be one of {', '.join(MODES)}, got {self.mode!r}")
        require(self.heading_source in HEADING_SOURCES, "heading_source",
                f"must be one of {', '.join(HEADING_SOURCES)}, got {self.heading_source!r}")
        require(self.start_on in START_ON, "start_on",
                f"must be one of {', '.join(START_ON)}, got {self.start_on!r}")
        require(_finite(self.l_m) and self.l_m > 0, "l_m",
                f"must be > 0 (J(θ) is singular at l = 0), got {self.l_m!r}")
        require(_finite(self.v_max_mps) and self.v_max_mps > 0, "v_max_mps",
                f"must be > 0, got {self.v_max_mps!r}")
        require(_finite(self.w_max_radps) and self.w_max_radps > 0, "w_max_radps",
                f"must be > 0, got {self.w_max_radps!r}")
        validate_gates(self)
        if self.k is not None:
            require(_finite(self.k) and self.k > 0, "k", f"must be > 0, got {self.k!r}")
        if self.m is not None:
            require(_finite(self.m) and self.m >= 0, "m", f"must be >= 0, got {self.m!r}")
        require(_finite(self.tune_margin) and 0 < self.tune_margin <= 1, "tune_margin",
                f"must be in (0, 1], got {self.tune_margin!r}")
        require(_finite(self.epsilon_m) and self.epsilon_m > 0, "epsilon_m",
                f"must be > 0, got {self.epsilon_m!r}")
        require(_finite(self.p) and 0 <= self.p < 1, "p", f"must be in [0, 1), got {self.p!r}")
        require(_finite(self.noise_v_max_mps) and self.noise_v_max_mps >= 0, "noise_v_max_mps",
                f"must be >= 0, got {self.noise_v_max_mps!r}")
        require(_finite(self.noise_w_max_radps) and self.noise_w_max_radps >= 0, "noise_w_max_radps",
                f"must be >= 0, got {self.noise_w_max_radps!r}")
        if self.mode == "intermittent":
            require(self.noise_v_max_mps > 0 or self.noise_w_max_radps > 0, "noise_v_max_mps",
                    "intermittent mode needs a noise bound > 0 (η₁ = sqrt(n̄_v² + ℓ² n̄_w²) > 0 in (4.16))")
            require(self.noise_w_max_radps > 0, "noise_w_max_radps",
                    "intermittent mode needs n̄_w > 0 (b₂ of (4.15) must be > 0 for (4.18))")
        require(_finite(self.delay_s) and self.delay_s >= 0, "delay_s", f"must be >= 0, got {self.delay_s!r}")
        require(_finite(self.rate_hz) and self.rate_hz > 0, "rate_hz", f"must be > 0, got {self.rate_hz!r}")
        require(_finite(self.pose_timeout_s) and self.pose_timeout_s > 0, "pose_timeout_s",
                f"must be > 0, got {self.pose_timeout_s!r}")
        for name, strict in (("link_delay_s", False), ("clock_back_tolerance_s", False),
                             ("clock_offset_tolerance_s", True)):
            val = getattr(self, name)
            require(_finite(val) and (val > 0 if strict else val >= 0), name,
                    f"must be {'>' if strict else '>='} 0, got {val!r}")
        check_delay_coherence(self.delay_s, self.pose_timeout_s, self.link_delay_s)
        for name in ("heartbeat_timeout_s", "odom_timeout_s"):
            val = getattr(self, name)
            require(_finite(val) and val > 0, name, f"must be > 0, got {val!r}")
        require(_finite(self.segment_pause_s) and self.segment_pause_s >= 0, "segment_pause_s",
                f"must be >= 0, got {self.segment_pause_s!r}")
        require(_finite(self.request_retry_s) and self.request_retry_s > 0, "request_retry_s",
                f"must be > 0, got {self.request_retry_s!r}")
        require(_finite(self.request_lead_s) and self.request_lead_s >= 0, "request_lead_s",
                f"must be >= 0, got {self.request_lead_s!r}")
        require(_finite(self.estimate_gain) and 0 < self.estimate_gain <= 1, "estimate_gain",
                f"must be in (0, 1], got {self.estimate_gain!r}")
        require(_finite(self.estimate_min_step_m) and self.estimate_min_step_m > 0, "estimate_min_step_m",
                f"must be > 0, got {self.estimate_min_step_m!r}")
        require(_finite(self.history_s) and self.history_s > 0, "history_s",
                f"must be > 0, got {self.history_s!r}")
        # age compensation needs the command in force at the stamp of the oldest usable pose
        require(self.history_s > self.pose_timeout_s + 1.0 / self.rate_hz, "history_s",
                f"must be > pose_timeout_s + one period ({self.pose_timeout_s:g} + {1.0 / self.rate_hz:.4g}"
                f" s: older commands are needed to predict a pose of that age), got {self.history_s!r}")

    @property
    def limits(self) -> RobotLimits:
        """The robot's limits ``(v_max, w_max, ℓ)``."""
        return RobotLimits(v_max=self.v_max_mps, w_max=self.w_max_radps, l=self.l_m)


# ---------------------------------------------------------------------- outputs


@dataclass
class Command:
    """One output of :meth:`Executor.command`.

    Attributes:
        v: linear velocity to publish [m/s], always finite and within the limits.
        w: angular velocity to publish [rad/s], always finite and within the limits.
        state: executor state (see :data:`STATES`).
        e_norm: ``‖z_r − ẑ_b‖`` [m] with the predicted (or model) base point, ``None`` when unknown.
        bound: the error bound in force [m]: (3.8) in ``closed_loop``, ``e_upper`` (4.14) in
            ``intermittent``; ``None`` when none holds.
        reason: why the command is what it is (``"tracking"``, ``"stale_pose"``, an error, ...).
        request: intermittent mode: the node must request a measurement now (``link/request``).
        reference: ``z_r`` [m] at the trajectory time, ``None`` before the start.
        estimate: the base point the controller used [m], ``None`` when unknown.
        theta: the heading the controller used [rad], ``None`` when unknown.
        t: trajectory time ``τ`` [s] (frozen during pauses and stale poses), ``None`` before the start.
        new_pose: this is the first command computed from the latest accepted pose (latency).
        trigger: intermittent mode: a measurement was incorporated for this command.
        saturated: the law asked for more than the limits (the clamp acted).
    """

    v: float
    w: float
    state: str
    e_norm: Optional[float] = None
    bound: Optional[float] = None
    reason: str = ""
    request: bool = False
    reference: Optional[Tuple[float, float]] = None
    estimate: Optional[Tuple[float, float]] = None
    theta: Optional[float] = None
    t: Optional[float] = None
    new_pose: bool = False
    trigger: bool = False
    saturated: bool = False


@dataclass
class _Pose:
    stamp: float
    arrival: float
    zb: Tuple[float, float]
    theta: Optional[float]  # heading at the stamp, when the source gives it
    zc: Optional[Tuple[float, float]] = None


@dataclass
class _Counters:
    poses_received: int = 0
    poses_accepted: int = 0
    poses_used: int = 0
    rejected_nonfinite: int = 0
    rejected_out_of_order: int = 0
    rejected_future: int = 0
    rejected_other: int = 0
    gated: Dict[str, int] = field(default_factory=dict)  # PoseGate.counts: per gate reason
    triggers: int = 0
    requests: int = 0
    commands: int = 0
    saturated: int = 0
    limit_violations: int = 0
    stale_events: int = 0
    time_resets: int = 0
    clock_holds: int = 0
    internal_errors: int = 0

    @property
    def rejected(self) -> int:
        return (self.rejected_nonfinite + self.rejected_out_of_order + self.rejected_future
                + self.rejected_other + sum(self.gated.values()))


@dataclass
class _Plan:
    """Intermittent plan from trigger ``t_k`` (ROS time) with the model error ``ê(t_k)``."""

    t_k: float
    t_next: float
    t_f: float
    e_hat_k: Tuple[float, float]
    plan: Any = None  # the policy's TriggerPlan


# ---------------------------------------------------------------------- the executor


class Executor:
    """Pure executor: poses and clock in, safe velocity commands out (see the module docstring).

    Typical use (the node does exactly this)::

        ex = Executor(ExecutorParams.from_mapping(params), trajectory)
        ex.on_pose(stamp, now, (xb, yb), quaternion)   # pose callback
        cmd = ex.command(now)                           # 120 Hz timer -> cmd_vel

    Args:
        params: validated parameters.
        trajectory: the reference; may be given later by :meth:`set_trajectory`.

    Raises:
        ParameterError: bad parameters; :class:`TrajectoryTooFastError` when the trajectory is
            too fast for the robot (2.18).
    """

    def __init__(self, params: ExecutorParams, trajectory: Optional[Trajectory] = None) -> None:
        params.validate()
        self.params = params
        self.limits = params.limits
        self.trajectory: Optional[Trajectory] = None
        self.k: Optional[float] = None
        self.m: Optional[float] = None
        self.error: Optional[str] = None
        self.counters = _Counters()
        self.gate = PoseGate(PoseGateParams.from_object(params))  # trajectory_tracking.gates
        self.counters.gated = self.gate.counts
        self.pairing = PairWait(params.zc_pair_wait_s)  # a zb waits for its zc (pose_pairing)
        self.limits_warner = LimitsWarner(self.limits)
        self._traj_fatal = True
        self.log: List[str] = []  # messages for the node to log (drained by pop_log)
        self.records: List[Tuple[float, ...]] = []
        self._meas_errors: List[Tuple[float, float]] = []  # (τ, ‖z_r(τ(stamp)) − z_b‖) of accepted poses
        self._policy: Any = None
        # the parameters a report needs to check the guarantees from a bag alone: constant, so
        # built once here and merged into every status (see STATUS_PARAMS)
        self._status_params: Dict[str, Any] = _jsonable({n: getattr(params, n) for n in STATUS_PARAMS})
        self._seg_ends: List[float] = []  # properties of the trajectory: kept by reset()
        self._seg_starts: List[float] = []
        # the trajectory as plain floats for the per-tick lookup (_reference), and the index of
        # the sample in force (τ only grows between segment starts: usually the same or the next)
        self._ref_t: List[float] = []
        self._ref_xy: List[List[float]] = []
        self._ref_v: List[List[float]] = []
        self._ref_i = 0
        self._max_ticks_kept = 4 * int(params.rate_hz * params.history_s) + 16
        self.pose_ages = PoseAgeMonitor(params.pose_timeout_s, params.link_delay_s,
                                        params.clock_offset_tolerance_s)  # clock_coherence
        self._clock_hold: Optional[str] = None  # the reason while a small backward clock step holds
        self.log.append(f"delays: a pose is used up to delay_s = {params.delay_s:g} s old and stale after"
                        f" pose_timeout_s = {params.pose_timeout_s:g} s;"
                        f" link_delay_s = {params.link_delay_s:g} s")
        self.liveness = Liveness(params.mode, params.heartbeat_timeout_s, params.odom_timeout_s)
        self.run = RunControl()  # the stop / pause / resume services (stop, pause, resume)
        self._reset_state()
        if trajectory is not None:
            self.set_trajectory(trajectory)

    # ------------------------------------------------------------------ set-up
    def _reset_state(self) -> None:
        self.state = "waiting"
        self.reason = "waiting for trajectory" if self.trajectory is None else "waiting for a first pose"
        self._history: Deque[Tuple[float, float, float]] = deque()
        self._last_saturated = False  # the last command was saturated (status ``saturated``)
        self._pose: Optional[_Pose] = None  # latest accepted pose
        self._pose_fresh = False  # accepted, not yet used by a command
        self._prev_pose: Optional[_Pose] = None  # previous accepted pose (estimate heading)
        self._pending_zb: Optional[Tuple[float, float, Tuple[float, float], Heading]] = None
        self._zc: Deque[Tuple[float, float, float]] = deque(maxlen=8)  # (stamp, x, y)
        self._theta_est: Optional[Tuple[float, float]] = None  # (stamp, θ) of the estimate source
        self._pred: Optional[Tuple[float, float, float, float]] = None  # (t, x, y, θ) centroid
        self._last_now: Optional[float] = None
        self._tau: Optional[float] = None  # trajectory time
        self._tick_t: List[float] = []  # ROS time of the ticks while running (τ lookup)
        self._tick_tau: List[float] = []
        self._seg_index = 0
        self._pause_until: Optional[float] = None
        self._start_time: Optional[float] = None
        self._e0: Optional[float] = None
        self._bound_obj: Any = None
        self._bound_t0: Optional[float] = None
        self._bound_e0 = 0.0
        self._plan: Optional[_Plan] = None
        self._request_sent: Optional[float] = None  # intermittent: time of the outstanding request
        self._awaiting = False  # intermittent: a measurement is requested and not yet in
        self._awaiting_since: Optional[float] = None
        self._eps_reached_t: Optional[float] = None
        self._triggers_to_eps: Optional[int] = None
        self._lemma9_n: Optional[int] = None
        self._start_requested = False
        self._resume_rebase = False  # restart (3.8) at the first tracking command after a resume

    def set_trajectory(self, trajectory: Trajectory, fatal: bool = True) -> None:
        """Install a trajectory and choose the gains (2.18); only when not running.

        Args:
            trajectory: the reference.
            fatal: a refused trajectory puts the executor in ``error`` for good (a trajectory
                given by parameter); ``False`` (a trajectory from the topic): it is only refused,
                the executor keeps waiting for a better one.

        Raises:
            TrajectoryTooFastError: the trajectory is too fast for the robot (2.18); with
                ``fatal`` the executor goes to ``error`` and never moves.
            ParameterError: bad gains, or a run is in progress.
        """
        if self.state in IN_PROGRESS:
            raise ParameterError("trajectory: a trajectory is running; the new one is ignored")
        v_r_max = trajectory.speed_max
        try:
            km = admissible_km(self.limits.v_max, self.limits.w_max, self.limits.l, v_r_max)
            p = self.params
            if p.k is not None and p.m is not None:
                k, m = float(p.k), float(p.m)
                note = f"gains from parameters: k = {k:g} 1/s, m = {m:g} m"
                if m * k > km:
                    note += (f"; WARNING m k = {m * k:g} m/s exceeds {km:g} m/s allowed by (2.18) for"
                             f" v_r_max = {v_r_max:.3g} m/s: commands will saturate (clamped to the limits)")
            else:
                k, m = tune_gains(self.limits, v_r_max, m=p.m, k=p.k, margin=p.tune_margin)
                note = (f"gains tuned by (2.18): k = {k:.4g} 1/s, m = {m:.4g} m (m k = {m * k:.4g} <= "
                        f"{p.tune_margin:g} x {km:.4g} m/s, v_r_max = {v_r_max:.4g} m/s)")
        except (TrajectoryTooFastError, ParameterError) as exc:
            if fatal:
                self.fail(str(exc))
            raise
        why = (start_refusal(trajectory.xy[0], self._pose.zb, self.params.max_start_error_m, trajectory.source
                             or "trajectory") if self._pose is not None else None)  # the trajectory gate
        if why is not None:
            if fatal:
                self.fail(why)
            raise TrajectoryError(why)
        self.trajectory, self._traj_fatal = trajectory, fatal
        self.k, self.m = k, m
        self.log.append(note)
        segs = trajectory.segments()
        self._seg_starts = [s.t_start for s in segs]
        self._seg_ends = [s.t_end for s in segs]
        self._ref_t = trajectory.t.tolist()
        self._ref_xy = trajectory.xy.tolist()
        self._ref_v = trajectory.velocity().tolist()
        self._ref_i = 0
        self._policy = self._make_policy(v_r_max) if self.params.mode == "intermittent" else None
        if self.state in ("waiting", "finished", "ready", STOPPED):
            self.state = "waiting"
            self.reason = "waiting for a first pose"
            self._tau = None
            self._seg_index = 0
            self.records = []
            self._meas_errors = []
            self._start_requested = False

    def _start_ok(self, traj: Trajectory, zb: Tuple[float, float]) -> bool:
        """The trajectory gate: its start within ``max_start_error_m`` of the robot, else refused.

        Refused: a trajectory given by parameter (``fatal``) puts the executor in ``error``; one
        from the topic is dropped (back to waiting for a trajectory), with one error line.
        """
        why = start_refusal(traj.xy[0], zb, self.params.max_start_error_m, traj.source or "trajectory")
        if why is None:
            return True
        if self._traj_fatal:
            self.fail(why)
        else:
            self.log.append(f"error: {why}")
            if self.trajectory is traj:
                self.trajectory = None
                self.state, self.reason = "waiting", f"waiting for trajectory ({why})"
        return False

    def _make_policy(self, v_r_max: float) -> Any:
        """The intermittent communication policy (4.18)/(4.22) of :mod:`trajectory_tracking.intermittent`."""
        p = self.params
        return IntermittentPolicy(
            epsilon=p.epsilon_m, p=p.p, l=p.l_m, n_v_max=p.noise_v_max_mps, n_w_max=p.noise_w_max_radps,
            v_r=max(v_r_max, 1e-6),
        )

    def fail(self, message: str) -> None:
        """Enter the ``error`` state for good: zero velocity, never moves (bad parameter or input)."""
        self.state = "error"
        self.error = message
        self.reason = message
        self.log.append(f"error: {message}")

    def pop_log(self) -> List[str]:
        """Messages for the node to log since the last call."""
        out, self.log = self.gate.pop_log() + self.log, []
        return out

    def reset(self, reason: str) -> None:
        """Reset after a clock jump: zero, history and poses cleared, back to ``waiting``.

        The trajectory and the gains are kept; with ``start_on = receipt`` the run starts again
        from the trajectory's beginning when a fresh pose arrives. Counters are kept.
        """
        if self.state == "error":
            return
        self.counters.time_resets += 1
        self.log.append(f"reset: {reason}")
        self._reset_state()
        self.gate.reset()
        self.pairing.reset()
        self.liveness.disarm()
        self.reason = f"reset: {reason}"

    def apply_tuning(self, changes: Mapping[str, Any], now_s: float) -> Tuple[bool, str]:
        """A live change (dynamic_reconfigure), applied between two commands; refused: nothing changes.

        Checked by :func:`trajectory_tracking.reconfigure.check_tuning` against the run in force.
        Accepted with a new ``k`` or ``m`` while a closed-loop run is under way, (3.8) restarts
        now from ``‖e(0)‖ = max(‖ê(now)‖, the old bound now)``: the old bound held up to the change
        and (3.8) grows with ``‖e(0)‖``, so the restarted one bounds the error under the new gains.
        ``epsilon_m``, ``p``: the intermittent policy is rebuilt; the plan in force (its (4.14)
        ``e_upper``) runs to its next trigger, planned with the new values.

        Returns:
            ``(accepted, reason)`` (also logged).
        """
        from trajectory_tracking.reconfigure import TuningContext, check_tuning  # imports this module

        zc_age = now_s - self._zc[-1][0] if self._zc else None
        gains = (self.k, self.m) if self.k is not None and self.m is not None else None
        old_bound, e0 = self._robust_bound(now_s), None
        if (self.params.mode == "closed_loop" and self._bound_t0 is not None and self._pred is not None
                and self._tau is not None and self.trajectory is not None):
            _, x, y, th = self._pred
            zr, l = self.trajectory.sample(self._tau), self.params.l_m  # noqa: E741
            e0 = max(math.hypot(zr[0] - x - l * math.cos(th), zr[1] - y - l * math.sin(th)), old_bound or 0.0)
        d = check_tuning(self.params, changes, TuningContext(
            gains, self.trajectory.speed_max if self.trajectory is not None else None, zc_age,
            e0 if old_bound is not None else None))
        self.log.append(f"tuning {'applied' if d.accepted else 'refused'}: {d.reason}")
        if not d.accepted or d.params is None:
            return False, d.reason
        p = d.params
        if p.heading_source == "estimate" != self.params.heading_source and self._pred is not None:
            self._theta_est = (self._pred[0], self._pred[3])  # the estimate starts from the heading now
        self.params, self.pose_ages.pose_timeout_s = p, p.pose_timeout_s
        self._status_params = _jsonable({n: getattr(p, n) for n in STATUS_PARAMS})
        if p.mode == "intermittent" and self.trajectory is not None:
            self._policy = self._make_policy(self.trajectory.speed_max)
        if d.gains is not None:
            self.k, self.m = d.gains
        if {"k", "m"} & set(changes) and e0 is not None:
            self._bound_obj, self._bound_t0 = self._make_bound(e0), now_s  # (3.8) restarts now
        return True, d.reason

    def override_last_command(self, t: float, v: float, w: float) -> bool:
        """Replace the command the executor remembers having sent at ``t`` by ``(v, w)``.

        The command history (``(t_i, v_i, w_i)``, the input of the age compensation (2.1) and of
        the ``estimate`` heading) normally holds what :meth:`command` returned. When what was
        actually sent differs, e.g. a bag replay that must continue from the *recorded* command
        of each tick (:mod:`trajectory_tracking.bag_replay`), this makes the history hold it, so
        the later predictions integrate the recorded past. Only the latest entry can be
        replaced: call it right after :meth:`command` for the same ``t``. The value is used as
        given (no clamp: it is what went out), it must be finite.

        Args:
            t: the time of the last :meth:`command` [s].
            v: linear velocity sent at ``t`` [m/s].
            w: angular velocity sent at ``t`` [rad/s].

        Returns:
            Whether the entry was replaced; ``False`` (nothing changed) when the latest command
            in the history is not at ``t`` or ``v``/``w`` is not finite.
        """
        if not (math.isfinite(v) and math.isfinite(w)):
            return False
        h = self._history
        if not h or h[-1][0] != t:
            return False
        h[-1] = (t, float(v), float(w))
        return True

    # ------------------------------------------------------------------ inputs
    def on_beat(self, name: str, now_s: float, seq: Optional[int] = None) -> None:
        """A ``heartbeat`` (link) or ``odom`` (robot) message received at ``now_s`` [s] (liveness)."""
        line = self.liveness.beat(name, now_s, seq)
        if line is not None:
            self.log.append(line)

    def on_pose(
        self,
        stamp_s: float,
        now_s: float,
        zb_xy: Sequence[float],
        quat_or_theta: Heading = None,
        zc_xy: Optional[Sequence[float]] = None,
        frame_id: Optional[str] = None,
    ) -> bool:
        """A pose of the ``zb`` body arrives (the callback of ``link/zb/pose``).

        Args:
            stamp_s: the pose's ``header.stamp`` [s].
            now_s: the clock at arrival [s].
            zb_xy: measured base point ``(x, y)`` [m].
            quat_or_theta: heading: ``θ`` [rad] or the quaternion ``(x, y, z, w)``; needed for
                ``heading_source = orientation`` (the first pose also initialises ``estimate``).
            zc_xy: the ``zc`` body at the same stamp, if the caller has it (``two_points``);
                otherwise it is paired with :meth:`on_zc_pose` by stamp.
            frame_id: the pose's ``header.frame_id``; ``None``: unknown, not checked.

        Returns:
            Whether the pose was accepted. Rejected: non-finite values, a stamp not after the
            last accepted one, a stamp in the future, a missing heading, and the pose gates
            (:class:`trajectory_tracking.gates.PoseGate`: frame, arena, jump, zc distance, heading).
        """
        self.counters.poses_received += 1
        if self._last_now is not None and math.isfinite(now_s) and now_s < self._last_now:
            # only command() (the loop) decides that the clock jumped; a callback that read the
            # clock just before a tick is merely late
            now_s = self._last_now
        vals = [stamp_s, now_s, *list(zb_xy)]
        theta: Optional[float] = None
        try:
            if quat_or_theta is not None:
                if isinstance(quat_or_theta, (int, float)):
                    theta = float(quat_or_theta)
                    vals.append(theta)
                else:
                    q = [float(c) for c in quat_or_theta]
                    vals.extend(q)
                    if all(math.isfinite(c) for c in q):
                        theta = yaw_from_quaternion(q)
            if zc_xy is not None:
                vals.extend(float(c) for c in zc_xy)
            finite = all(math.isfinite(float(v)) for v in vals)
        except (TypeError, ValueError):
            finite = False
        if not finite:
            self.counters.rejected_nonfinite += 1
            return False
        note = self.pose_ages.on_pose(stamp_s, now_s)  # too old on arrival, clock offset
        if note is not None:
            self.log.append(note)
        if self._pose is not None and stamp_s <= self._pose.stamp:
            self.counters.rejected_out_of_order += 1
            return False
        if stamp_s > now_s + FUTURE_TOLERANCE_S:
            self.counters.rejected_future += 1
            return False
        if not self.gate.check_frame(frame_id):
            return False
        zb = (float(zb_xy[0]), float(zb_xy[1]))
        src = self.params.heading_source
        if src == "orientation" and theta is None:
            self.counters.rejected_other += 1
            return False
        if src == "two_points":
            zc = (float(zc_xy[0]), float(zc_xy[1])) if zc_xy is not None else self._zc_at(stamp_s)
            if zc is None:
                # wait for the zc sample of the same frame
                self._pending_zb = (stamp_s, now_s, zb, quat_or_theta)
                return True
            return self._accept(stamp_s, now_s, zb, math.atan2(zb[1] - zc[1], zb[0] - zc[0]), zc)
        if src == "estimate":
            return self._accept(stamp_s, now_s, zb, theta if self._pose is None else None, None)
        zc = self._zc_at(stamp_s)  # zc: the zb-zc gates; none yet: wait for it (pose_pairing)
        if zc is None and theta is not None and self.pairing.must_wait(now_s):
            self._gate_unpaired(self.pairing.hold(HeldPose(stamp_s, now_s, zb, theta)))
            return True  # held: usable once gated with its zc, or unpaired after zc_pair_wait_s
        return self._accept(stamp_s, now_s, zb, theta, zc)

    @property
    def pose_held(self) -> bool:
        """Whether a ``zb`` is waiting for its ``zc`` (accepted by :meth:`on_pose`, not usable yet)."""
        return self.pairing.held is not None

    def _gate_unpaired(self, held: Optional[HeldPose]) -> None:
        if held is not None and (self._pose is None or held.stamp > self._pose.stamp):
            self._accept(held.stamp, held.now, held.zb, held.theta, None, pair_expected=True)

    def on_zc_pose(self, stamp_s: float, now_s: float, zc_xy: Sequence[float],
                   frame_id: Optional[str] = None) -> bool:
        """A pose of the ``zc`` (centroid) body arrives (``link/zc/pose``); used by ``two_points``.

        Returns:
            Whether the sample was kept (finite).
        """
        try:
            x, y = float(zc_xy[0]), float(zc_xy[1])
            ok = all(math.isfinite(v) for v in (stamp_s, now_s, x, y))
        except (TypeError, ValueError, IndexError):
            ok = False
        if not ok:
            self.counters.rejected_nonfinite += 1
            return False
        if not self.gate.check_frame(frame_id):
            return False
        self._zc.append((float(stamp_s), x, y))
        if self.params.heading_source == "orientation":
            self.gate.note_pair(float(stamp_s), (x, y), STAMP_TOLERANCE_S)
            self.pairing.note_zc(now_s)
            held = self.pairing.take(float(stamp_s), STAMP_TOLERANCE_S)
            if held is not None and (self._pose is None or held.stamp > self._pose.stamp):
                self._accept(held.stamp, held.now, held.zb, held.theta, (x, y), arrival=now_s)
        pend = self._pending_zb
        if pend is not None and abs(pend[0] - stamp_s) <= STAMP_TOLERANCE_S:
            self._pending_zb = None
            if self._pose is None or pend[0] > self._pose.stamp:
                zb = pend[2]
                self._accept(pend[0], now_s, zb, math.atan2(zb[1] - y, zb[0] - x), (x, y), arrival=now_s)
        return True

    def _zc_at(self, stamp: float) -> Optional[Tuple[float, float]]:
        for s, x, y in reversed(self._zc):
            if abs(s - stamp) <= STAMP_TOLERANCE_S:
                return (x, y)
        return None

    def _accept(self, stamp: float, now: float, zb: Tuple[float, float], theta: Optional[float],
                zc: Optional[Tuple[float, float]], arrival: Optional[float] = None,
                pair_expected: bool = False) -> bool:
        if not self.gate.check(stamp, zb, theta, zc, pair_expected):  # unpaired: the last pair's verdict
            return False
        pose = _Pose(stamp=float(stamp), arrival=float(now if arrival is None else arrival), zb=zb,
                     theta=theta, zc=zc)
        if self.params.heading_source == "estimate":
            self._update_estimate(pose)
            if self._theta_est is None:
                # no heading yet: keep the sample for the next direction reading, not usable
                self._prev_pose = pose
                self.counters.poses_accepted += 1
                return True
            pose.theta = self._theta_est[1]
        self._prev_pose = self._pose
        self._pose = pose
        self._pose_fresh = True
        self.counters.poses_accepted += 1
        self._note_measured_error(pose)
        return True

    def _update_estimate(self, pose: _Pose) -> None:
        """Heading estimate (3.6) from consecutive base-point samples and the commands meanwhile."""
        prev = self._prev_pose if self._pose is None else self._pose
        p = self.params
        if self._theta_est is None:
            if pose.theta is not None:
                self._theta_est = (pose.stamp, float(pose.theta))
                return
            if prev is None:
                return
        if prev is None:
            return
        hist = list(self._history)
        # prior: previous estimate propagated with ∫ w of the commands to this stamp
        if self._theta_est is not None:
            t_e, th_e = self._theta_est
            prior = propagate_unicycle((0.0, 0.0, th_e), t_e, pose.stamp, hist)[2]
        else:
            prior = None
        dx, dy = pose.zb[0] - prev.zb[0], pose.zb[1] - prev.zb[1]
        if math.hypot(dx, dy) >= p.estimate_min_step_m and pose.stamp > prev.stamp:
            v_bar, w_bar = _mean_command(hist, prev.stamp, pose.stamp)
            if abs(v_bar) > 1e-6 or abs(w_bar) > 1e-6:
                # (3.6): the chord's direction is the heading at the middle of the interval, to which
                # the commanded turn from there to this stamp is added
                mid = 0.5 * (prev.stamp + pose.stamp)
                w_int = propagate_unicycle((0.0, 0.0, 0.0), mid, pose.stamp, hist)[2]
                reading = float(estimate_heading(prev.zb, pose.zb, v_bar, w_int, w=w_bar, l=p.l_m))
                if prior is None:
                    self._theta_est = (pose.stamp, reading)
                else:
                    d = float(wrap_angle(reading - prior))
                    self._theta_est = (pose.stamp, float(wrap_angle(prior + p.estimate_gain * d)))
                return
        if prior is not None:
            self._theta_est = (pose.stamp, float(prior))

    def _note_measured_error(self, pose: _Pose) -> None:
        """Measured tracking error at the pose's stamp, for the summary (running only)."""
        if self.trajectory is None or self.state not in ("running",) or not self._tick_t:
            return
        tau = self._tau_at(pose.stamp)
        if tau is None:
            return
        zr = self.trajectory.sample(tau)
        self._meas_errors.append((tau, math.hypot(zr[0] - pose.zb[0], zr[1] - pose.zb[1])))

    def _tau_at(self, t: float) -> Optional[float]:
        ts, taus = self._tick_t, self._tick_tau
        if not ts or t < ts[0]:
            return None
        i = bisect.bisect_right(ts, t) - 1
        if i + 1 < len(ts) and taus[i + 1] > taus[i]:
            return taus[i] + (t - ts[i]) * (taus[i + 1] - taus[i]) / (ts[i + 1] - ts[i])
        return taus[i] + (t - ts[i] if self.state == "running" and i == len(ts) - 1 else 0.0)

    def start(self, now_s: float) -> Tuple[bool, str]:
        """The start service (``executor/start``): start, or resume after a segment's stop.

        Returns:
            ``(success, message)`` for the Trigger response.
        """
        if self.state == "error":
            return False, f"cannot start: {self.error}"
        if self.state == "paused":
            self._pause_until = now_s
            return True, "resuming with the next segment"
        if self.state in ("running", "stale_pose"):
            return False, "already running"
        if self.trajectory is None:
            return False, "no trajectory yet"
        refusal = self.run.start_refusal(self.state) or (start_refusal(
            self.trajectory.xy[0], self._pose.zb, self.params.max_start_error_m, self.trajectory.source
            or "trajectory") if self.state == STOPPED and self._pose is not None else None)
        if refusal is not None:
            return False, f"cannot start: {refusal}"
        if self.state in ("finished", STOPPED):
            self.state = "waiting"
        self._start_requested = True
        if self.params.mode != "open_loop" and self._pose is None:
            return True, "will start at the first pose"
        if self._pose is None:
            return True, "starting the open-loop model on the reference (no pose)"
        return True, "starting"

    def stop(self) -> Tuple[bool, str]:
        """The stop service: zero velocity from the next command on, state ``stopped`` (run_control)."""
        ans = self.run.stop(self.state)
        if self.state not in ("error", STOPPED):
            self.state, self.reason, self._start_requested = STOPPED, "stopped by the stop service", False
        return ans.ok, ans.message

    def pause(self, now_s: float) -> Tuple[bool, str]:
        """The pause service: zero, ``τ`` frozen, state ``suspended`` until :meth:`resume` (run_control)."""
        ans = self.run.pause(self.state, self.reason, now_s)
        if ans.ok:
            self.state, self.reason = SUSPENDED, "paused by the pause service"
        return ans.ok, ans.message

    def resume(self, now_s: float) -> Tuple[bool, str]:
        """The resume service: the run continues, the reference time shifted by the pause (run_control)."""
        ans, sus, shift = self.run.resume(self.state, now_s)
        if sus is not None:
            self.state, self.reason = sus.state, sus.reason
            if self._pause_until is not None and sus.state == "paused":
                self._pause_until += shift  # the stop between segments keeps its remaining time
            self._resume_rebase = self.params.mode == "closed_loop"
            if self.params.mode == "intermittent" and sus.state != "paused":  # a fresh trigger first
                self.state, self.reason = "stale_pose", "resumed: waiting for a fresh measurement"
                self._awaiting, self._awaiting_since, self._request_sent = True, now_s, None
                self._pose_fresh = False
        return ans.ok, ans.message

    # ------------------------------------------------------------------ the command
    def _waiting_reason(self) -> str:
        """Why no pose is usable yet: the counts per reason (clock_coherence.waiting_reason)."""
        c = self.counters
        rejections = {f.name: getattr(c, f.name) for f in fields(c) if f.name.startswith("rejected_")}
        rejections.update({f"rejected_{r}": n for r, n in getattr(c, "gated", {}).items()})
        return waiting_reason(c.poses_received, rejections, self.pose_ages.too_old, self.pose_ages.last_age,
                              self.params.pose_timeout_s)

    def _check_clock(self, now: float) -> bool:
        """Hold or reset when the clock moved backwards; return True when it did (zero velocity).

        Back by at most ``clock_back_tolerance_s``: hold (trajectory time, history and state
        kept) until the clock passes the old time again; back by more: reset.
        """
        kind, back = classify_backward_step(self._last_now, now, BACKWARDS_TOLERANCE_S,
                                            self.params.clock_back_tolerance_s)
        if kind == RESET:
            self._clock_hold = None
            self.reset(f"clock moved backwards by {back:.3f} s (> clock_back_tolerance_s ="
                       f" {self.params.clock_back_tolerance_s:g} s)")
            self._last_now = now
            return True
        if kind == HOLD:
            if self._clock_hold is None:
                self.counters.clock_holds += 1
                self.log.append(f"clock stepped back by {back:.3f} s (<= clock_back_tolerance_s ="
                                f" {self.params.clock_back_tolerance_s:g} s): zero velocity, the reference"
                                f" held until the clock passes {self._last_now:.3f} s again")
            self._clock_hold = f"clock stepped back: holding until {self._last_now:.3f} s"
            return True
        self._clock_hold = None
        if self._last_now is None or now > self._last_now:
            self._last_now = now
        return False

    def command(self, now_s: float) -> Command:
        """The command for now (the 120 Hz timer). Always finite and within the limits.

        Args:
            now_s: the clock [s].

        Returns:
            The command and what the executor knows (see :class:`Command`).
        """
        if not math.isfinite(now_s):
            return self._out(0.0, 0.0, None, "clock is not finite", now_s)
        warn = self.limits_warner.due(now_s)
        if warn is not None:
            self.log.append(warn)
        jumped = self._check_clock(now_s)
        if self.state == "error":
            return self._out(0.0, 0.0, None, self.reason, now_s)
        if jumped:
            return self._out(0.0, 0.0, None, self._clock_hold or self.reason, now_s)
        try:
            self._gate_unpaired(self.pairing.expire(now_s))  # a zb whose zc did not come in time
            return self._command(now_s)
        except Exception as exc:  # a bug must stop the robot, not crash the loop
            self.counters.internal_errors += 1
            self.log.append(f"error in command: {type(exc).__name__}: {exc}")
            return self._out(0.0, 0.0, None, f"internal error: {exc}", now_s)

    def _command(self, now: float) -> Command:
        p = self.params
        traj = self.trajectory
        if self.state == SUSPENDED:  # the pause service: zero, τ frozen (run_control)
            self._advance_pred(now)
            self._note_tick(now)
            return self._out(0.0, 0.0, None, self.reason, now)
        if self.state in ("waiting", "ready", "finished", STOPPED):
            request = False
            if traj is not None and self.state not in ("finished", STOPPED):
                # open loop starts its model from the first pose; without one only the start
                # service starts it (the model then starts on the reference)
                need_pose = not (p.mode == "open_loop" and self._start_requested)
                have_pose = self._pose is not None and (now - self._pose.stamp) <= p.pose_timeout_s
                if need_pose and not have_pose:
                    self.state, self.reason = "waiting", self._waiting_reason()
                    request = p.mode == "intermittent" and self._request_due(now)
                elif p.start_on == "service" and not self._start_requested:
                    self.state, self.reason = "ready", "ready: call the start service"
                else:
                    self._begin(now)
            if self.state != "running":
                cmd = self._out(0.0, 0.0, None, self.reason, now)
                cmd.request = request
                return cmd
        assert traj is not None and self._tau is not None
        dt = max(0.0, now - (self._tick_t[-1] if self._tick_t else now))

        # -- pauses between segments
        if self.state == "paused":
            if self._pause_until is not None and now >= self._pause_until:
                self._seg_index += 1
                self._tau = self._seg_starts[self._seg_index]
                self.state, self.reason = "running", "tracking"
                self._advance_pred(now, zero=True)
                self._rebase_after_stop(now)
            else:
                self._advance_pred(now)
                self._note_tick(now)
                return self._out(0.0, 0.0, None, self.reason, now)

        # -- dead link (trajectory_tracking.liveness: heartbeat in intermittent, odom in open loop)
        dead = self.liveness.check(now, self.log)
        if dead is not None:
            return self._stop_dead_link(now, dead)
        if p.mode == "open_loop" and self.state == "stale_pose":
            self.state, self.reason = "running", "tracking"

        # -- stale poses (closed loop only)
        if p.mode == "closed_loop":
            assert self._pose is not None
            age = now - self._pose.stamp
            if age > p.pose_timeout_s:
                if self.state != "stale_pose":
                    self.counters.stale_events += 1
                    self.log.append(f"stale pose: the last pose is {age:.3f} s old (> pose_timeout_s ="
                                    f" {p.pose_timeout_s:g} s): zero velocity until poses return")
                self.state, self.reason = "stale_pose", "stale_pose"
                self._advance_pred(now)
                self._note_tick(now)
                return self._out(0.0, 0.0, None, "stale_pose", now)
            if self.state == "stale_pose":
                self.state, self.reason = "running", "tracking"
                self.log.append("poses are fresh again: tracking resumes")
        elif p.mode == "intermittent":
            usable = (self._pose_fresh and self._pose is not None
                      and now - self._pose.stamp <= p.pose_timeout_s)
            if self._awaiting and usable:
                if self.state == "stale_pose":
                    self.state, self.reason = "running", "tracking"
                    self.log.append("the requested measurement arrived: tracking resumes")
            elif (self._awaiting and self._awaiting_since is not None
                  and now - self._awaiting_since > p.pose_timeout_s and self.state == "running"):
                self.counters.stale_events += 1
                self.state, self.reason = "stale_pose", "stale_pose"
                self.log.append(f"stale pose: no measurement {p.pose_timeout_s:g} s after the request:"
                                " zero velocity until one arrives")
            if self.state == "stale_pose":
                cmd = self._out(0.0, 0.0, None, "stale_pose", now)
                cmd.request = self._request_due(now)
                self._advance_pred(now)
                self._note_tick(now)
                return cmd

        # -- trajectory time
        self._tau = self._tau + dt
        seg_end = self._seg_ends[self._seg_index]
        if self._tau >= seg_end:
            self._tau = seg_end
            last = self._seg_index + 1 >= len(self._seg_ends)
            self._advance_pred(now)
            self._note_tick(now)
            if last:
                self.state, self.reason = "finished", "end of trajectory"
                self.log.append("end of trajectory: zero velocity")
            else:
                self.state = "paused"
                self.reason = f"end of segment {self._seg_index}: stop for {p.segment_pause_s:g} s"
                self._pause_until = now + p.segment_pause_s
                self.log.append(self.reason)
            return self._out(0.0, 0.0, None, self.reason, now)

        zr, zr_dot = self._reference(self._tau)
        trigger = False
        request = False
        new_pose = False
        bound: Optional[float] = None

        if p.mode == "open_loop":
            self._advance_pred(now)
            x, y, th = self._pred[1:] if self._pred else (0.0, 0.0, 0.0)
            zb_hat = (x + p.l_m * math.cos(th), y + p.l_m * math.sin(th))
            e = (float(zr[0] - zb_hat[0]), float(zr[1] - zb_hat[1]))
            v, w = continuous_control(th, p.l_m, zr_dot, (0.0, 0.0), 1.0, 0.0)
        elif p.mode == "closed_loop":
            new_pose = self._use_pose(now)
            self._advance_pred(now)
            assert self._pred is not None
            _, x, y, th = self._pred
            zb_hat = (x + p.l_m * math.cos(th), y + p.l_m * math.sin(th))
            e = (float(zr[0] - zb_hat[0]), float(zr[1] - zb_hat[1]))
            assert self.k is not None and self.m is not None
            v, w = robust_control(th, p.l_m, zr_dot, e, self.k, self.m)  # (3.2): J(θ̂)⁻¹ (ż_r + K(e))
            if self._resume_rebase:  # (3.8) restarts after a pause: ‖e(0)‖ = ‖e‖ now (run_control)
                self._resume_rebase = False
                self._bound_obj, self._bound_t0 = self._make_bound(math.hypot(*e)), now
            bound = self._robust_bound(now)
        else:
            if (self._pose_fresh and self._awaiting and self._pose is not None
                    and now - self._pose.stamp <= p.pose_timeout_s):
                new_pose = self._use_pose(now)
                trigger = True
            self._advance_pred(now)
            assert self._pred is not None
            _, x, y, th = self._pred
            zb_hat = (x + p.l_m * math.cos(th), y + p.l_m * math.sin(th))
            e = (float(zr[0] - zb_hat[0]), float(zr[1] - zb_hat[1]))
            if trigger:
                self._plan_trigger(now, e)
            u = self._optimal_u(now)
            v, w = continuous_control(th, p.l_m, (zr_dot[0] + u[0], zr_dot[1] + u[1]), (0.0, 0.0), 1.0, 0.0)
            bound = self._e_upper(now)
            request = self._request_due(now)

        cmd = self._out(float(v), float(w), math.hypot(*e), "tracking", now)
        cmd.bound = bound if bound is None or math.isfinite(bound) else None
        cmd.reference = (float(zr[0]), float(zr[1]))
        cmd.estimate = zb_hat
        cmd.theta = float(wrap_angle(th))
        cmd.new_pose = new_pose
        cmd.trigger = trigger
        cmd.request = request
        self._note_tick(now)
        self._record(now, cmd)
        return cmd

    # ------------------------------------------------------------------ internals
    def _begin(self, now: float) -> None:
        """Start the trajectory now."""
        p = self.params
        traj = self.trajectory
        assert traj is not None
        if self._pose is not None and not self._start_ok(traj, self._pose.zb):
            return
        self.state, self.reason = "running", "tracking"
        self.run.new_run()
        self._tau = traj.t_start
        self._seg_index = 0
        self._start_time = now
        self._tick_t, self._tick_tau = [], []
        self.records = []
        self._meas_errors = []
        self._history.clear()
        self._plan = None
        self._eps_reached_t = None
        self._triggers_to_eps = None
        self._lemma9_n = None
        if self._pose is not None:
            self._pred = None
            self._use_pose(now)
            assert self._pred is not None
        else:
            # open loop without any pose: the model starts on the reference, heading along it
            zr0 = traj.xy[0]
            v0 = traj.velocity()[0]
            th0 = math.atan2(v0[1], v0[0]) if np.hypot(v0[0], v0[1]) > 0 else 0.0
            self._pred = (now, float(zr0[0] - p.l_m * math.cos(th0)),
                          float(zr0[1] - p.l_m * math.sin(th0)), th0)
        _, x, y, th = self._pred
        zb = (x + p.l_m * math.cos(th), y + p.l_m * math.sin(th))
        self._e0 = float(math.hypot(traj.xy[0][0] - zb[0], traj.xy[0][1] - zb[1]))
        self._bound_t0 = now
        self._bound_obj = self._make_bound(self._e0) if p.mode == "closed_loop" else None
        self.log.append(f"start: mode {p.mode}, heading {p.heading_source}, ‖e(0)‖ = {self._e0:.4f} m, "
                        f"{traj.duration:.2f} s, {len(self._seg_ends)} segment(s)")
        if p.mode == "intermittent":
            assert self._pose is not None
            # the first pose is the measurement at t_0
            self._plan_trigger(now, (float(traj.xy[0][0] - zb[0]), float(traj.xy[0][1] - zb[1])))
            self._awaiting = False

    def _rebase_after_stop(self, now: float) -> None:
        """After a segment stop: restart the bound's clock (and intermittent: request a sample)."""
        if (self.params.mode == "closed_loop" and self._pred is not None and self.trajectory is not None
                and self._tau is not None):
            _, x, y, th = self._pred
            zr = self.trajectory.sample(self._tau)
            zb = (x + self.params.l_m * math.cos(th), y + self.params.l_m * math.sin(th))
            self._bound_obj = self._make_bound(math.hypot(zr[0] - zb[0], zr[1] - zb[1]))
            self._bound_t0 = now
        if self.params.mode == "intermittent" and self._plan is not None:
            self._plan.t_next = now  # ask for a fresh measurement at once

    def _stop_dead_link(self, now: float, why: str) -> Command:
        """Zero while a watched signal is dead; intermittent mode then resumes on a fresh measurement."""
        self.state, self.reason = "stale_pose", why
        if self.params.mode == "intermittent" and not self._awaiting:
            self._awaiting, self._awaiting_since, self._request_sent = True, now, None
        cmd = self._out(0.0, 0.0, None, why, now)
        cmd.request = self._request_due(now)
        self._advance_pred(now)
        self._note_tick(now)
        return cmd

    def _use_pose(self, now: float) -> bool:
        """Rebuild the prediction from the latest pose (age compensation). True if the pose is new."""
        pose = self._pose
        if pose is None or (not self._pose_fresh and self._pred is not None):
            return False
        l = self.params.l_m  # noqa: E741
        th = pose.theta
        if th is None:
            th = self._pred[3] if self._pred is not None else 0.0
        xc, yc = pose.zb[0] - l * math.cos(th), pose.zb[1] - l * math.sin(th)
        hist = list(self._history)
        x, y, th1 = propagate_unicycle((xc, yc, th), pose.stamp, now, hist)
        self._pred = (now, x, y, th1)
        fresh = self._pose_fresh
        self._pose_fresh = False
        if fresh:
            self.counters.poses_used += 1
            if self.params.mode == "intermittent":
                self._awaiting = False
                self._awaiting_since = None
                self._request_sent = None
        return fresh

    def _advance_pred(self, now: float, zero: bool = False) -> None:
        """Move the prediction to now with the commands sent since it was last moved."""
        if self._pred is None:
            return
        t, x, y, th = self._pred
        if now <= t:
            return
        if zero:
            self._pred = (now, x, y, th)
            return
        h = self._history  # the last few commands (indexing a deque at its end is O(1), a copy is not)
        x, y, th = propagate_unicycle((x, y, th), t, now, [h[i] for i in range(-min(4, len(h)), 0)])
        self._pred = (now, x, y, th)

    def _reference(self, tau: float) -> Tuple[Tuple[float, float], Tuple[float, float]]:
        """``(z_r(τ), ż_r(τ))`` as floats: :meth:`Trajectory.sample` and :meth:`Trajectory.velocity_at`.

        The same arithmetic on the same samples (bit-identical), without numpy's per-call cost on
        2-vectors and without a search at every tick: the index in force is kept, and only
        searched (``bisect``, as ``searchsorted(side="right")``) when ``τ`` left its interval.
        """
        if not math.isfinite(tau):
            raise ParameterError("t: query times must be finite")
        ts = self._ref_t
        n = len(ts)
        i = self._ref_i
        if not (ts[i] <= tau and (i + 1 == n or tau < ts[i + 1])):
            i = min(max(bisect.bisect_right(ts, tau) - 1, 0), n - 1)
            self._ref_i = i
        xy, vel = self._ref_xy[i], self._ref_v[i]
        if tau < ts[0]:
            return (xy[0], xy[1]), (0.0, 0.0)
        dt = max(tau - ts[i], 0.0)
        return (xy[0] + vel[0] * dt, xy[1] + vel[1] * dt), (vel[0], vel[1])

    def _note_tick(self, now: float) -> None:
        if self._tau is None:
            return
        if self._tick_t and now <= self._tick_t[-1]:
            return
        self._tick_t.append(now)
        self._tick_tau.append(self._tau)
        if len(self._tick_t) > self._max_ticks_kept:
            cut = len(self._tick_t) // 2
            del self._tick_t[:cut]
            del self._tick_tau[:cut]

    def _out(self, v: float, w: float, e_norm: Optional[float], reason: str, now: float) -> Command:
        """Final safety clamp (model.clamp_command), history, counters."""
        vc, wc = clamp_command(v, w, self.limits)
        vc, wc = float(vc), float(wc)
        saturated = not (math.isfinite(v) and math.isfinite(w)) or abs(vc - v) > 1e-12 or abs(wc - w) > 1e-12
        self.counters.commands += 1
        self._last_saturated = bool(saturated and reason == "tracking")
        if saturated and reason == "tracking":
            self.counters.saturated += 1
        if not (abs(vc) <= self.limits.v_max and abs(wc) <= self.limits.w_max):
            self.counters.limit_violations += 1  # cannot happen after the clamp; counted to prove it
            vc, wc = 0.0, 0.0
        elif self.limits_warner.exceeds(vc, wc):
            self.counters.limit_violations += 1  # above the robot model's (allow_limits_above_robot)
        if math.isfinite(now):
            h = self._history
            if not h or now > h[-1][0]:
                h.append((now, vc, wc))
            elif now == h[-1][0]:
                h[-1] = (now, vc, wc)
            while h and h[0][0] < now - self.params.history_s:
                h.popleft()
        en = e_norm if e_norm is not None and math.isfinite(e_norm) else None
        return Command(v=vc, w=wc, state=self.state, e_norm=en, reason=reason,
                       t=self._tau, saturated=saturated)

    def _record(self, now: float, cmd: Command) -> None:
        if len(self.records) >= MAX_RECORDS or cmd.reference is None:
            return
        pose = self._pose
        nan = float("nan")
        mx, my = pose.zb if pose is not None else (nan, nan)
        ex, ey = cmd.estimate if cmd.estimate is not None else (nan, nan)
        self.records.append((
            float(cmd.t if cmd.t is not None else nan), now, cmd.reference[0], cmd.reference[1],
            mx, my, ex, ey,
            cmd.v, cmd.w, cmd.e_norm if cmd.e_norm is not None else nan,
            cmd.bound if cmd.bound is not None else nan, 1.0 if cmd.trigger else 0.0,
        ))

    # -- bounds
    def _make_bound(self, e0: float) -> Any:
        """(3.8) for the parameters and ``‖e(0)‖``; ``None`` (logged) when it does not exist.

        ``θ_e_max = δ n̄_w`` (3.3) with ``δ = delay_s``, the assumed worst age of a pose when used.
        """
        p = self.params
        traj = self.trajectory
        assert traj is not None and self.k is not None and self.m is not None
        try:
            b = RobustBound(k=self.k, m=self.m, l=p.l_m, v_r_max=traj.speed_max, n_v_max=p.noise_v_max_mps,
                            n_w_max=p.noise_w_max_radps,
                            theta_e_max=heading_error_bound(p.delay_s, p.noise_w_max_radps))
            why = b.reason_for(e0)
        except TrackingError as exc:
            why = str(exc)
        if why is not None:
            self.log.append(f"bound (3.8) unavailable for these parameters: {why}")
            return None
        self._bound_e0 = e0
        return b

    def _robust_bound(self, now: float) -> Optional[float]:
        b = self._bound_obj
        if b is None or self._bound_t0 is None:
            return None
        try:
            val = float(b.bound(max(0.0, now - self._bound_t0), self._bound_e0))
        except TrackingError:
            return None
        return val if math.isfinite(val) else None

    # -- intermittent
    def _request_due(self, now: float) -> bool:
        """Intermittent: whether to (re)send a measurement request now."""
        p = self.params
        if p.mode != "intermittent" or self.state in ("error", "finished", "paused"):
            return False
        due = False
        if self._awaiting or self._plan is None:
            due = self._request_sent is None or now - self._request_sent >= p.request_retry_s
        elif now >= self._plan.t_next - p.request_lead_s:
            due = True
        if due:
            if not self._awaiting:
                self._awaiting = True
                self._awaiting_since = now
            self._request_sent = now
            self.counters.requests += 1
        return due

    def _plan_trigger(self, now: float, e_hat: Tuple[float, float]) -> None:
        """A measurement came in: plan the next trigger with the policy (4.16)-(4.24)."""
        e_k = math.hypot(*e_hat)
        self.counters.triggers += 1
        pol = self._policy
        plan = pol.plan(now, e_k) if pol is not None else None
        t_next = float(getattr(plan, "t_next", now + 0.1))
        t_f = float(getattr(plan, "t_f", now))
        if not (math.isfinite(t_next) and t_next > now):
            t_next = now + self.params.request_retry_s  # never a request storm
        if not (math.isfinite(t_f) and t_f >= now):
            t_f = now
        if self._lemma9_n is None and pol is not None:
            try:
                self._lemma9_n = int(pol.triggers_needed(e_k))  # Lemma 9 from the first measurement
            except TrackingError:
                self._lemma9_n = None
        if e_k <= self.params.epsilon_m and self._eps_reached_t is None:  # case 2 of the policy
            self._eps_reached_t = now
            self._triggers_to_eps = self.counters.triggers
        self._plan = _Plan(t_k=now, t_next=t_next, t_f=t_f, e_hat_k=e_hat, plan=plan)

    def _optimal_u(self, now: float) -> Tuple[float, float]:
        """(4.7): ``u = ê(t_k) / (t_f − t_k)`` on ``[t_k, t_f]``, 0 after."""
        pl = self._plan
        if pl is None:
            return (0.0, 0.0)
        u = optimal_u(pl.e_hat_k, now, pl.t_k, pl.t_f)
        return (float(u[0]), float(u[1]))

    def _e_upper(self, now: float) -> Optional[float]:
        pl = self._plan
        if pl is None or pl.plan is None:
            return None
        try:
            val = float(pl.plan.e_upper(now))
        except Exception:
            return None
        return val if math.isfinite(val) else None

    # ------------------------------------------------------------------ reports
    @property
    def last_pose_stamp(self) -> Optional[float]:
        """Stamp of the latest accepted pose [s] (the diagnostics' pose age), ``None`` before one."""
        return None if self._pose is None else self._pose.stamp

    def status(self, now_s: float) -> Dict[str, Any]:
        """The status dictionary (JSON-able, no NaN): state, error, bound, counts."""
        c = self.counters
        last_rec = self.records[-1] if self.records else None
        e_norm = last_rec[10] if last_rec is not None and self.state in ("running", "paused") else None
        bound = last_rec[11] if last_rec is not None and self.state in ("running", "paused") else None
        pl = self._plan
        st: Dict[str, Any] = {
            "state": self.state,
            "reason": self.reason,
            "error": self.error,
            "mode": self.params.mode,
            "heading_source": self.params.heading_source,
            "t": self._tau,
            "t_start_ros": self._start_time,
            "segment": self._seg_index,
            "e_norm": e_norm,
            "bound": bound,
            "k": self.k,
            "m": self.m,
            "transmissions_used": c.triggers if self.params.mode == "intermittent" else c.poses_used,
            "poses_received": c.poses_received,
            "poses_accepted": c.poses_accepted,
            "poses_used": c.poses_used,
            "rejected_poses": c.rejected,
            "rejected_nonfinite": c.rejected_nonfinite,
            "rejected_out_of_order": c.rejected_out_of_order,
            **{f"rejected_{r}": n for r, n in c.gated.items()},
            "zc_pair_waits": self.pairing.waits,
            "zc_pair_timeouts": self.pairing.timeouts,
            "triggers": c.triggers,
            "requests": c.requests,
            "eps_reached_t_ros": self._eps_reached_t,
            "triggers_to_eps": self._triggers_to_eps,
            "lemma9_N": self._lemma9_n,
            "next_trigger_ros": pl.t_next if pl is not None else None,
            "commands": c.commands,
            "saturated_commands": c.saturated,
            "velocity_limit_violations": c.limit_violations,
            "stale_events": c.stale_events,
            "time_resets": c.time_resets,
            "clock_holds": c.clock_holds,
            "rejected_future": c.rejected_future,
            "rejected_other": c.rejected_other,
            "internal_errors": c.internal_errors,
            "rate_hz": self.params.rate_hz,
            # the last command sent (after the clamp) and whether the law asked beyond the limits
            "v": self._history[-1][1] if self._history else None,
            "w": self._history[-1][2] if self._history else None,
            "saturated": self._last_saturated,
        }
        st.update(self.liveness.status())
        st = _jsonable(st)
        st.update(self.pose_ages.status())  # poses_too_old, last_pose_age_s, clock_offset_s
        st.update(self._status_params)  # constant part (STATUS_PARAMS), built once in __init__
        return st

    def summary(self) -> Dict[str, Any]:
        """End-of-run summary: RMS, max and final error, transmissions, limit violations.

        The errors are the *measured* ones, ``‖z_r(τ(stamp)) − z_b‖`` of each accepted pose while
        running (``error_source = "measured"``); without poses (open loop without feedback) the
        controller's own ``‖z_r − ẑ_b‖`` (``"model"``).
        """
        c = self.counters
        if self._meas_errors:
            errs = np.array([e for _, e in self._meas_errors])
            src = "measured"
        else:
            errs = np.array([r[10] for r in self.records if math.isfinite(r[10])])
            src = "model"
        vs = np.array([r[8] for r in self.records]) if self.records else np.zeros(0)
        ws = np.array([r[9] for r in self.records]) if self.records else np.zeros(0)
        out: Dict[str, Any] = {
            "state": self.state,
            "error": self.error,
            "mode": self.params.mode,
            "heading_source": self.params.heading_source,
            "trajectory": self.trajectory.source if self.trajectory is not None else None,
            "duration_s": (self.records[-1][1] - self.records[0][1]) if len(self.records) > 1 else 0.0,
            "k": self.k,
            "m": self.m,
            "error_source": src,
            "rms_error_m": float(np.sqrt(np.mean(errs ** 2))) if errs.size else None,
            "max_error_m": float(np.max(errs)) if errs.size else None,
            "final_error_m": float(errs[-1]) if errs.size else None,
            "initial_error_m": self._e0,
            "transmissions_used": c.triggers if self.params.mode == "intermittent" else c.poses_used,
            "triggers": c.triggers,
            "requests": c.requests,
            "poses_accepted": c.poses_accepted,
            "rejected_poses": c.rejected,
            "eps_reached_t_ros": self._eps_reached_t,
            "triggers_to_eps": self._triggers_to_eps,
            "lemma9_N": self._lemma9_n,
            "max_abs_v_mps": float(np.max(np.abs(vs))) if vs.size else 0.0,
            "max_abs_w_radps": float(np.max(np.abs(ws))) if ws.size else 0.0,
            "saturated_commands": c.saturated,
            "velocity_limit_violations": c.limit_violations,
            "stale_events": c.stale_events,
            "time_resets": c.time_resets,
            "internal_errors": c.internal_errors,
            "commands": c.commands,
        }
        return _jsonable(out)

    RECORD_COLUMNS = ("t", "ros_time", "ref_x", "ref_y", "meas_x", "meas_y", "est_x", "est_y",
                      "v", "w", "e_norm", "bound", "trigger")
    """Columns of :attr:`records` (and of ``run.csv``)."""

    def params_dict(self) -> Dict[str, Any]:
        """The parameters in force (for the summary file)."""
        d = asdict(self.params)
        d["k_used"], d["m_used"] = self.k, self.m
        return _jsonable(d)


def _mean_command(history: Sequence[Tuple[float, float, float]], t0: float, t1: float) -> Tuple[float, float]:
    """Time-average of the commanded ``(v, w)`` over ``[t0, t1]`` (0 before the first command)."""
    if t1 <= t0:
        return 0.0, 0.0
    times = [h[0] for h in history]
    i = bisect.bisect_right(times, t0) - 1
    t = t0
    sv = sw = 0.0
    while t < t1:
        t_next = min(times[i + 1] if i + 1 < len(times) else t1, t1)
        if i >= 0:
            sv += history[i][1] * (t_next - t)
            sw += history[i][2] * (t_next - t)
        t = t_next
        i += 1
    return sv / (t1 - t0), sw / (t1 - t0)


def _jsonable(d: Dict[str, Any]) -> Dict[str, Any]:
    """Replace NaN/Inf by ``None`` and numpy scalars by Python numbers (strict JSON)."""
    out: Dict[str, Any] = {}
    for key, val in d.items():
        if isinstance(val, (np.floating, np.integer)):
            val = val.item()
        if isinstance(val, float) and not math.isfinite(val):
            val = None
        out[key] = val
    return out


def to_json(d: Mapping[str, Any]) -> str:
    """Strict JSON (no NaN) of a status or summary dictionary."""
    return json.dumps(d, allow_nan=False, sort_keys=False)



def write_run_outputs(ex: Executor, output_dir: str, extra: Optional[Mapping[str, Any]] = None,
                      figure: bool = True) -> Dict[str, str]:
    """Write ``run.csv``, ``summary.json`` and (headless matplotlib) ``run.png`` of a run.

    Args:
        ex: the executor after (or during) a run.
        output_dir: directory, created if missing.
        extra: more summary fields (e.g. the node's timing statistics); override the executor's.
        figure: also draw the figure (path vs reference; error vs time with the bound).

    Returns:
        ``{"csv": path, "summary": path, "figure": path}`` (figure only when drawn).
    """
    import os

    os.makedirs(output_dir, exist_ok=True)
    paths: Dict[str, str] = {}
    csv_path = os.path.join(output_dir, "run.csv")
    with open(csv_path, "w", encoding="utf-8") as fh:
        fh.write(",".join(Executor.RECORD_COLUMNS) + "\n")
        for row in ex.records:
            fh.write(",".join("" if not math.isfinite(v) else f"{v:.6f}" for v in row) + "\n")
    paths["csv"] = csv_path
    summary = dict(ex.summary())
    if extra:
        summary.update(extra)
    summary["parameters"] = ex.params_dict()
    sum_path = os.path.join(output_dir, "summary.json")
    with open(sum_path, "w", encoding="utf-8") as fh:
        json.dump(_jsonable_deep(summary), fh, indent=2, allow_nan=False)
        fh.write("\n")
    paths["summary"] = sum_path
    if figure and ex.records:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        a = np.array(ex.records, dtype=float)
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.5))
        if ex.trajectory is not None:
            ax1.plot(ex.trajectory.xy[:, 0], ex.trajectory.xy[:, 1], "--", color="tab:blue", lw=1,
                     label="reference")
        ax1.plot(a[:, 4], a[:, 5], ".", color="tab:red", ms=2, label="measured base point")
        ax1.plot(a[:, 6], a[:, 7], "-", color="tab:green", lw=1, label="controller's estimate")
        trig = a[:, 12] > 0
        if np.any(trig):
            ax1.plot(a[trig, 6], a[trig, 7], "k+", ms=6, label="triggers")
        ax1.set_aspect("equal", adjustable="datalim")
        ax1.set_xlabel("x [m]")
        ax1.set_ylabel("y [m]")
        ax1.legend(loc="best", fontsize=8)
        ax1.set_title(f"{ex.params.mode}: path vs reference")
        t = a[:, 1] - a[0, 1]
        ax2.plot(t, a[:, 10], color="tab:green", lw=1, label="‖e‖ (controller)")
        if ex._meas_errors:
            me = np.array(ex._meas_errors)
            t_meas = np.interp(me[:, 0], a[:, 0], t)
            ax2.plot(t_meas, me[:, 1], ".", color="tab:red", ms=2, label="‖e‖ measured")
        if np.any(np.isfinite(a[:, 11])):
            ax2.plot(t, a[:, 11], color="tab:orange", lw=1, label="bound")
        if ex.params.mode == "intermittent":
            ax2.axhline(ex.params.epsilon_m, color="gray", ls=":", label="ε")
        ax2.set_xlabel("t [s]")
        ax2.set_ylabel("error [m]")
        ax2.legend(loc="best", fontsize=8)
        ax2.set_title("tracking error")
        fig.tight_layout()
        fig_path = os.path.join(output_dir, "run.png")
        fig.savefig(fig_path, dpi=110)
        plt.close(fig)
        paths["figure"] = fig_path
    return paths


def _jsonable_deep(d: Any) -> Any:
    if isinstance(d, dict):
        return {k: _jsonable_deep(v) for k, v in d.items()}
    if isinstance(d, (list, tuple)):
        return [_jsonable_deep(v) for v in d]
    if isinstance(d, (np.floating, np.integer)):
        d = d.item()
    if isinstance(d, float) and not math.isfinite(d):
        return None
    return d
