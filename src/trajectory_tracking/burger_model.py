"""A TurtleBot3 Burger's actuation, calibrated on the thesis' hardware run (pure, no ROS).

The kinematic simulator executes the clamped command at once. A real Burger does not: the
command travels to the OpenCR board (dead time), the firmware turns it into two wheel speeds
(differential drive, quantized to the Dynamixel's velocity unit and limited per wheel), and the
wheels reach them through their motor dynamics (a first-order lag with an acceleration limit).
What the wheels do is then the unicycle (2.1) again, through the wheels' kinematics:

- dead time ``d``: the command that arrived at ``t`` acts from ``t + d``;
- wheel targets (firmware, after its clamp of ``v`` and ``w``, :func:`robot_sim_core.firmware_clamp`):
  ``ω_R = (v + w b / 2) / r``, ``ω_L = (v − w b / 2) / r`` (``r`` wheel radius, ``b`` separation),
  each rounded to a multiple of ``q`` (the Dynamixel's velocity unit) and clamped to ``ω_max``;
- wheel response: ``ω̇ = (ω_target − ω) / τ``, ``|ω̇| <= a_max`` (``τ = 0``: the rate limit alone),
  ending on the target once within half a velocity unit (so a wheel stops in finite time);
- executed motion: ``v = g r (ρ ω_R + ω_L) / 2``, ``w = g g_w r (ρ ω_R − ω_L) / b``, with ``g``
  the speed gain (true over nominal wheel radius), ``g_w`` the turn gain (nominal over
  effective wheel separation: the tyres' contact patches scrub, so the robot turns less than the
  wheel-speed difference says) and ``ρ`` the right/left radius ratio (an asymmetry, which turns
  the robot while it drives straight).

The tracked body: the real run's markers were mounted turned by ``δ`` from the wheels' axis
(on its straight stretches the base point moved 0.054 rad to the right of the measured heading),
so the heading the motion capture reports, and the base point ``z_c + ℓ (cos, sin)(θ + δ)`` (2.2)
it derives, are those of that body: the model integrates the wheels' heading ``θ`` and reports
``θ + δ`` (:attr:`RobotSimCore.pose`).

Actuation noise (3.1) is added to the executed ``v``, ``w`` by the caller
(:class:`trajectory_tracking.robot_sim_core.RobotSimCore` for one robot, the offline simulator's
:class:`trajectory_tracking.sim_burger.BurgerDrive` for many at once), as in the kinematic model.

The fitted values and their source are in ``config/burger_model.yaml`` (robot_sim's parameters
``burger_*``); :mod:`trajectory_tracking.burger_fit` fits them, ``scripts/fit_burger`` reruns it.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, fields
from typing import Any, Callable, Deque, Dict, Iterator, Optional, Tuple, Union

import numpy as np

from trajectory_tracking.errors import require

MODELS = ("kinematic", "burger")
"""Robot models of robot_sim: the unicycle alone, or with the calibrated Burger actuation."""

DYNAMIXEL_VELOCITY_UNIT_RADPS = 0.229 * 2.0 * math.pi / 60.0
"""XL430 goal-velocity unit, 0.229 rev/min, in rad/s (0.02398 rad/s)."""


@dataclass(frozen=True)
class BurgerModelParams:
    """Parameters of the actuation model (module docstring); defaults: the fit on the real run.

    Attributes:
        dead_time_s: command dead time ``d`` [s], ``>= 0``.
        wheel_tau_s: first-order time constant ``τ`` of the wheel speed [s], ``>= 0``.
        wheel_accel_max_radps2: wheel acceleration limit ``a_max`` [rad/s²], ``> 0``.
        wheel_speed_step_radps: quantization step ``q`` of the wheel-speed target [rad/s], ``>= 0``
            (0: none).
        wheel_speed_max_radps: per-wheel limit ``ω_max`` [rad/s], ``> 0``.
        wheel_radius_m: nominal wheel radius ``r`` [m], ``> 0``.
        wheel_separation_m: wheel separation ``b`` [m], ``> 0``.
        speed_gain: ``g``, true over nominal wheel radius [-], ``> 0``.
        turn_gain: ``g_w``, nominal over effective wheel separation [-], ``> 0``.
        wheel_ratio: ``ρ``, right over left wheel radius [-], ``> 0``.
        heading_offset_rad: ``δ``, heading of the tracked body minus the wheels' heading [rad].
        noise_v_mps: bound of the actuation noise on ``v`` [m/s], ``>= 0``.
        noise_w_radps: bound of the actuation noise on ``w`` [rad/s], ``>= 0``.
    """

    dead_time_s: float = 0.06073
    wheel_tau_s: float = 0.09909
    wheel_accel_max_radps2: float = 90.92
    wheel_speed_step_radps: float = 0.02398  # DYNAMIXEL_VELOCITY_UNIT_RADPS, rounded
    wheel_speed_max_radps: float = 6.667  # 0.22 m/s over the 0.033 m wheel radius
    wheel_radius_m: float = 0.033
    wheel_separation_m: float = 0.16
    speed_gain: float = 0.9827
    turn_gain: float = 0.7535
    wheel_ratio: float = 1.032
    heading_offset_rad: float = 0.06522
    noise_v_mps: float = 0.008
    noise_w_radps: float = 0.08

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            require(isinstance(value, (int, float)) and math.isfinite(value), f"burger_{f.name}",
                    f"must be a finite number, got {value!r}")
        nonneg = ("dead_time_s", "wheel_tau_s", "wheel_speed_step_radps", "noise_v_mps", "noise_w_radps")
        for name in nonneg:
            require(getattr(self, name) >= 0, f"burger_{name}", f"must be >= 0, got {getattr(self, name)}")
        for name in (f.name for f in fields(self)):
            if name == "heading_offset_rad":
                require(abs(self.heading_offset_rad) <= math.pi, "burger_heading_offset_rad",
                        f"must be in [-3.14159, 3.14159], got {self.heading_offset_rad}")
            elif name not in nonneg:
                require(getattr(self, name) > 0, f"burger_{name}", f"must be > 0, got {getattr(self, name)}")

    def as_dict(self) -> Dict[str, float]:
        """``{field: value}``."""
        return {f.name: float(getattr(self, f.name)) for f in fields(self)}


Value = Union[float, np.ndarray]
"""A float (one robot: robot_sim) or an array over trials (the offline simulator)."""


def _value(x: Value) -> Value:
    """``x`` as a float, or as a float array of its own (a command queued is not the caller's)."""
    return float(x) if np.ndim(x) == 0 else np.array(x, dtype=float)


def _where_float(cond: bool, a: float, b: float) -> float:
    """``np.where`` on floats."""
    return a if cond else b


def _nonzero(x: Value) -> bool:
    """Whether ``x`` (a float, or any entry of an array) is non-zero."""
    return x != 0.0 if isinstance(x, float) else bool(np.count_nonzero(x))


class BurgerActuator:
    """State of the model: pending commands (dead time) and the two wheel speeds.

    Times are seconds on the caller's clock. :meth:`command` queues a clamped command,
    :meth:`target` says which one acts at a time, :meth:`step` moves the wheels over a sub-step
    and returns the executed ``(v, w)``.

    One engine for one robot and for many: with ``trials=None`` the state and the commands are
    floats (robot_sim); with ``trials=n`` they are arrays ``(n,)``, one entry per independent
    robot, all commanded at the same instants (the offline simulator,
    :func:`trajectory_tracking.simulation.simulate`). The arithmetic is the same numpy code
    either way; only the times (queue, sub-steps) are shared.

    Args:
        params: the model's parameters.
        trials: None (scalar state), or the number of robots simulated together.
    """

    def __init__(self, params: BurgerModelParams, trials: Optional[int] = None) -> None:
        require(trials is None or (int(trials) == trials and trials >= 1), "trials",
                f"must be None or an integer >= 1, got {trials!r}")
        self.p = params
        self.trials = trials
        # the same formulas on floats or on arrays: only the primitives differ (Python's are
        # the fast ones on floats, numpy's the elementwise ones)
        self._round: Callable[[Any], Any] = round if trials is None else np.round
        self._min: Callable[[Any, Any], Any] = min if trials is None else np.minimum
        self._max: Callable[[Any, Any], Any] = max if trials is None else np.maximum
        self._where: Callable[[Any, Any, Any], Any] = _where_float if trials is None else np.where
        self.pending: Deque[Tuple[float, Value, Value]] = deque()
        self._targets_of: Tuple[object, object] = (None, None)
        self._targets: Tuple[Value, Value] = (0.0, 0.0)
        self.reset()

    def _zero(self) -> Value:
        return 0.0 if self.trials is None else np.zeros(int(self.trials))

    def reset(self) -> None:
        """Forget every command and stop the wheels (ROS time moved backwards)."""
        self.pending.clear()
        self.v_target: Value = self._zero()
        self.w_target: Value = self._zero()
        self.t_target = -math.inf
        self.wheel_r: Value = self._zero()
        self.wheel_l: Value = self._zero()

    def command(self, v: Value, w: Value, t: float) -> None:
        """A (clamped, finite) command arrived at ``t`` [s]; it acts from ``t + dead_time_s``."""
        self.pending.append((t + self.p.dead_time_s, _value(v), _value(w)))

    def next_change(self) -> float:
        """When the next pending command starts acting [s] (``inf``: none pending)."""
        return self.pending[0][0] if self.pending else math.inf

    def take_due(self, t: float) -> None:
        """Make every pending command due at ``t`` the target (the newest wins)."""
        while self.pending and self.pending[0][0] <= t:
            self.t_target, self.v_target, self.w_target = self.pending.popleft()

    def substeps(self, t0: float, t1: float, max_step_s: float, timeout_s: float
                 ) -> Iterator[Tuple[float, float, Optional[Value], Optional[Value]]]:
        """Drive the wheels from ``t0`` to ``t1`` [s]: the sub-steps ``(start, end, v, w)``.

        A sub-step is at most ``max_step_s`` long and ends where a pending command starts acting
        and where the command times out (no command for ``timeout_s``: the wheels' target becomes
        zero, the firmware's timeout); ``(v, w)`` are the executed velocities over it
        (:meth:`step`), ``(None, None)`` while the wheels are at rest (nothing moves until the
        next command acts: one sub-step up to it, or to ``t1``). The caller adds the noise and
        integrates the pose over each sub-step.
        """
        t = t0
        while t < t1:
            self.take_due(t)
            deadline = self.t_target + timeout_s
            stopped = t >= deadline
            v_t, w_t = (0.0, 0.0) if stopped else (self.v_target, self.w_target)
            nxt = self.next_change()
            if self.at_rest(v_t, w_t):
                end = min(t1, nxt)  # nxt > t: take_due took every command due now
                yield t, end, None, None
                t = end
                continue
            end = min(t1, t + max_step_s, nxt)
            if not stopped:
                end = min(end, deadline)
            v, w = self.step(v_t, w_t, end - t)
            yield t, end, v, w
            t = end

    def wheel_targets(self, v: Value, w: Value) -> Tuple[Value, Value]:
        """Firmware: wheel speeds [rad/s] for ``(v, w)``, quantized and clamped per wheel.

        The last result is kept for the same ``(v, w)`` objects (the target in force is one
        object until the next command acts): the sub-steps in between do not redo it.
        """
        if v is self._targets_of[0] and w is self._targets_of[1]:
            return self._targets
        self._targets_of = (v, w)
        self._targets = self._wheel_targets(v, w)
        return self._targets

    def _wheel_targets(self, v: Value, w: Value) -> Tuple[Value, Value]:
        p = self.p
        half = 0.5 * w * p.wheel_separation_m
        out = []
        for s in ((v + half) / p.wheel_radius_m, (v - half) / p.wheel_radius_m):
            if p.wheel_speed_step_radps > 0:  # half to even, both
                s = self._round(s / p.wheel_speed_step_radps) * p.wheel_speed_step_radps
            out.append(self._min(self._max(s, -p.wheel_speed_max_radps), p.wheel_speed_max_radps))
        return out[0], out[1]

    def at_rest(self, v: Value, w: Value) -> bool:
        """True when the wheels (every robot's) stand still and the target ``(v, w)`` keeps them so."""
        if _nonzero(self.wheel_r) or _nonzero(self.wheel_l):
            return False
        tr, tl = self.wheel_targets(v, w)
        return not (_nonzero(tr) or _nonzero(tl))

    def _wheel(self, speed: Value, target: Value, dt: float) -> Value:
        p = self.p
        nxt = target if p.wheel_tau_s <= 0 else target + (speed - target) * math.exp(-dt / p.wheel_tau_s)
        # the motor resolves no finer than its velocity unit: the lag ends there
        gap: Any = abs(nxt - target)
        nxt = self._where(gap < max(0.5 * p.wheel_speed_step_radps, 1e-6), target, nxt)
        dmax = p.wheel_accel_max_radps2 * dt
        return self._min(self._max(nxt, speed - dmax), speed + dmax)

    def step(self, v: Value, w: Value, dt: float) -> Tuple[Value, Value]:
        """Move the wheels for ``dt`` [s] towards the target of ``(v, w)``; the executed ``(v, w)``.

        The returned velocities are those of the sub-step's mean wheel speeds (exact for the
        rate-limited part, second order for the lag).
        """
        tr, tl = self.wheel_targets(v, w)
        r0, l0 = self.wheel_r, self.wheel_l
        self.wheel_r = self._wheel(r0, tr, dt)
        self.wheel_l = self._wheel(l0, tl, dt)
        return self.body_velocity(0.5 * (r0 + self.wheel_r), 0.5 * (l0 + self.wheel_l))

    def body_velocity(self, wheel_r: Value, wheel_l: Value) -> Tuple[Value, Value]:
        """``(v [m/s], w [rad/s])`` of the wheel speeds ``ω_R``, ``ω_L`` [rad/s] (true radii)."""
        p = self.p
        right = p.speed_gain * p.wheel_radius_m * p.wheel_ratio * wheel_r
        left = p.speed_gain * p.wheel_radius_m * wheel_l
        return 0.5 * (right + left), p.turn_gain * (right - left) / p.wheel_separation_m
