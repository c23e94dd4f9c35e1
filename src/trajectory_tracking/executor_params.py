"""The executor's parameters and constants: :class:`ExecutorParams` (validation), the states.

``controller`` is a name of the registry (:mod:`trajectory_tracking.controllers.registry`,
default ``robust``, (3.2)); what the executor does around it (a pose stream, poses requested at
its triggers, or none and the odometry watched) follows the controller's
:class:`~trajectory_tracking.controllers.base.Measures`, never its name. The former ``mode``
parameter is refused with the renaming (:func:`refuse_old_mode`). No ROS import in this module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Dict, Mapping, Optional

from trajectory_tracking.clock_coherence import check_delay_coherence
from trajectory_tracking.controllers import registry
from trajectory_tracking.errors import ParameterError, require
from trajectory_tracking.executor_heading import (
    FUTURE_TOLERANCE_S,
    HEADING_SOURCES,
    STAMP_TOLERANCE_S,
    check_estimator,
)
from trajectory_tracking.gates import validate_gates
from trajectory_tracking.model import RobotLimits
from trajectory_tracking.run_control import STOPPED, SUSPENDED

__all__ = [
    "BACKWARDS_TOLERANCE_S",
    "FORMER_PARAMS",
    "FUTURE_TOLERANCE_S",
    "MAX_RECORDS",
    "STAMP_TOLERANCE_S",
    "START_ON",
    "STATES",
    "STATUS_PARAMS",
    "ExecutorParams",
    "refuse_old_mode",
]

START_ON = ("receipt", "service")
"""Values of the ``start_on`` parameter: start when trajectory and first pose are there, or on the service."""

STATES = ("waiting", "ready", "running", "paused", "stale_pose", "finished", "error", SUSPENDED, STOPPED)
"""Executor states: ``waiting`` (no trajectory or no first pose yet), ``ready`` (waiting for the
start service), ``running``, ``paused`` (stopped at the end of a segment), ``stale_pose`` (no
fresh pose: zero velocity), ``finished`` (end of the trajectory: zero velocity), ``error`` (bad
parameter or trajectory: zero velocity, never moves), ``suspended`` and ``stopped`` (the pause
and stop services: :mod:`trajectory_tracking.run_control`)."""

BACKWARDS_TOLERANCE_S = 1e-3
"""The clock moving backwards by more than this resets the executor [s]."""

MAX_RECORDS = 250_000
"""Rows of the run record kept (about 35 min at 120 Hz); older rows are not dropped, new ones are."""


STATUS_PARAMS = ("controller", "epsilon_m", "v_max_mps", "w_max_radps", "l_m", "p", "noise_v_max_mps",
                 "noise_w_max_radps", "delay_s", "delay_bound_s")
"""Parameters copied into every :meth:`Executor.status` (constant for an executor): with ``k``
and ``m`` (the gains in force) what a report needs to check (2.15), (3.8), (4.14) and (4.25)
from a bag alone, and ``delay_bound_s`` (the triggered controller's known delay bound: which
policy ran)."""



FORMER_PARAMS = ("mode",)
"""Parameters the executor had and refuses now, naming their replacement (:func:`refuse_old_mode`)."""


def refuse_old_mode(values: Mapping[str, Any]) -> None:
    """Refuse the former ``mode`` parameter with the renaming (the robot stays stopped).

    Raises:
        ParameterError: ``~mode was renamed to ~controller (closed_loop -> robust, ...)``.
    """
    if "mode" in values:
        new = registry.controller_of_old_mode(str(values["mode"])) or "NAME"
        raise ParameterError(f"~mode was renamed to ~controller ({registry.old_mode_hint()}): got mode"
                             f" {values['mode']!r}, set controller: {new}")


def _finite(x: Optional[float]) -> bool:
    return x is not None and isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


@dataclass
class ExecutorParams:
    """Every parameter of the executor, with units and defaults (the node's private parameters).

    Attributes:
        controller: the registry's controller (``open_loop``, ``continuous``, ``robust``,
            ``intermittent``, ``kanayama``, ``pure_pursuit``, ``mpc``); its Measures decide
            whether poses are streamed, requested at its triggers, or not used (open loop).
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
        heartbeat_timeout_s: with triggers: no link heartbeat for this long is a dead link
            (zero velocity) [s], ``> 0`` (:mod:`trajectory_tracking.liveness`).
        odom_timeout_s: no robot odometry for this long is a dead link [s], ``> 0`` (open loop;
            closed loop too with ``odom_watchdog``).
        odom_watchdog: ``True``: a closed-loop controller watches the robot's odometry too (zero
            velocity and the reference held while it is silent); open loop always does.
        segment_pause_s: stop between two segments [s], ``>= 0`` (the start service resumes earlier).
        request_retry_s: with triggers: re-send a request unanswered for this long [s], ``> 0``.
        request_lead_s: with triggers: request this long before the trigger time [s], ``>= 0``
            (the sample then arrives about at the trigger).
        delay_bound_s: with triggers: known bound ``Δ`` [s] on a requested measurement's age
            when applied, for the delayed policy (D.1)-(D.9), ``>= 0``; ``0``: Chapter 4's policy.
        estimate_gain: ``estimate`` heading: weight of a new direction-of-travel reading, in ``(0, 1]``.
        estimator: ``""`` (the heading source alone, as before) or a registered estimator
            (:mod:`trajectory_tracking.estimators.registry`, e.g. ``ekf``, with parameters
            ``ekf:use_yaw=1:sigma_yaw_rad=0.005``) fed the accepted poses and the commands sent;
            the controller then gets its pose predicted to now.
        estimate_min_step_m: ``estimate`` heading: smallest base-point displacement between two
            samples that gives a direction reading [m], ``> 0``.
        history_s: length of the command history kept for age compensation [s], ``> pose_timeout_s``
            plus one period (a pose of any usable age must find the command in force at its stamp).
        compensate_pose_age: ``True``: a pose is propagated from its stamp to now with the commands
            sent (2.1) before the controller gets it (age compensation); ``False``: it is used as
            measured, as if taken now (Chapter 4's reading of a late measurement), for every
            controller; refused with an ``estimator`` (it predicts to now) and with
            ``delay_bound_s > 0`` (the delayed policy's (D.1) assumes the propagation).
        tube_table: ``""`` (no tube) or a sweep's ``sweep_tubes.json``: at each start the tube of
            the running conditions is looked up there (:mod:`trajectory_tracking.tube_status`)
            and the status carries its value at the reference time (``tube_m``).
        tube_probability: ``p`` of the tube shown, one of the table's (``0.99``, ``0.999``), in ``(0, 1)``.
    """

    controller: str = "robust"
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
    odom_watchdog: bool = True
    segment_pause_s: float = 1.0
    request_retry_s: float = 0.3
    request_lead_s: float = 0.0
    delay_bound_s: float = 0.0
    estimate_gain: float = 0.5
    estimate_min_step_m: float = 0.004
    estimator: str = ""
    history_s: float = 3.0
    compensate_pose_age: bool = True
    tube_table: str = ""
    tube_probability: float = 0.99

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
        require(self.controller in registry.NAMES, "controller",
                f"must be one of {', '.join(registry.NAMES)}, got {self.controller!r}")
        require(self.heading_source in HEADING_SOURCES, "heading_source",
                f"must be one of {', '.join(HEADING_SOURCES)}, got {self.heading_source!r}")
        check_estimator(self.estimator, self.heading_source)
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
        if self.controller_obj.measures.triggers:
            require(self.noise_v_max_mps > 0 or self.noise_w_max_radps > 0, "noise_v_max_mps",
                    f"{self.controller} needs a noise bound > 0 (η₁ = sqrt(n̄_v² + ℓ² n̄_w²) > 0 in (4.16))")
            require(self.noise_w_max_radps > 0, "noise_w_max_radps",
                    f"{self.controller} needs n̄_w > 0 (b₂ of (4.15) must be > 0 for (4.18))")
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
        require(_finite(self.delay_bound_s) and self.delay_bound_s >= 0, "delay_bound_s",
                f"must be >= 0, got {self.delay_bound_s!r}")
        require(_finite(self.estimate_gain) and 0 < self.estimate_gain <= 1, "estimate_gain",
                f"must be in (0, 1], got {self.estimate_gain!r}")
        require(_finite(self.estimate_min_step_m) and self.estimate_min_step_m > 0, "estimate_min_step_m",
                f"must be > 0, got {self.estimate_min_step_m!r}")
        require(_finite(self.history_s) and self.history_s > 0, "history_s",
                f"must be > 0, got {self.history_s!r}")
        if not self.compensate_pose_age:
            require(not self.estimator, "compensate_pose_age",
                    f"false uses each pose as measured, but estimator {self.estimator!r} predicts it to now:"
                    " set estimator to \"\" or compensate_pose_age to true")
            require(self.delay_bound_s == 0, "compensate_pose_age",
                    f"false uses each pose as measured, but delay_bound_s = {self.delay_bound_s:g} s selects"
                    " the delayed policy, whose drift (D.1) assumes the pose propagated to now: set"
                    " delay_bound_s to 0 or compensate_pose_age to true")
        require(_finite(self.tube_probability) and 0 < self.tube_probability < 1, "tube_probability",
                f"must be in (0, 1), got {self.tube_probability!r}")
        # age compensation needs the command in force at the stamp of the oldest usable pose
        require(self.history_s > self.pose_timeout_s + 1.0 / self.rate_hz, "history_s",
                f"must be > pose_timeout_s + one period ({self.pose_timeout_s:g} + {1.0 / self.rate_hz:.4g}"
                f" s: older commands are needed to predict a pose of that age), got {self.history_s!r}")

    @property
    def controller_name(self) -> str:
        """The registry's name of the controller in force."""
        return self.controller

    @property
    def controller_obj(self) -> Any:
        """The registry's :class:`~trajectory_tracking.controllers.base.Controller` in force."""
        return registry.get(self.controller_name)

    @property
    def limits(self) -> RobotLimits:
        """The robot's limits ``(v_max, w_max, ℓ)``."""
        return RobotLimits(v_max=self.v_max_mps, w_max=self.w_max_radps, l=self.l_m)


# ---------------------------------------------------------------------- outputs

