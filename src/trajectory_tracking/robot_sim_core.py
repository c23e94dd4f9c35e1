"""Pure logic of the simulated TurtleBot3 (no ROS): unicycle (2.1) with the OpenCR firmware's behaviour.

What the firmware of a TurtleBot3 Burger (OpenCR) does with ``cmd_vel``, reproduced here:

- each velocity is clamped independently to ``[-v_max, v_max]`` and ``[-w_max, w_max]``
  (``constrain(...)`` in the firmware; Burger: 0.22 m/s, 2.84 rad/s);
- when no command has arrived for ``cmd_timeout_s`` (0.5 s, ``CONTROL_MOTOR_TIMEOUT``) the goal
  velocity becomes zero and the robot stops.

In addition the simulator treats a NaN/Inf command as zero (a real motor driver would do
anything) and adds bounded actuation noise (3.1): the robot executes ``v + n_v``, ``w + n_w``,
``|n_v| <= n̄_v``, ``|n_w| <= n̄_w``, only while it is commanded to move (a robot at rest stays
at rest).

Integration is the exact solution of (2.1) for piecewise-constant ``(v, w)`` (a circular arc,
or a straight line when ``w = 0``), so the only approximation is holding the noise constant
over sub-steps of at most ``max_step_s``; a new command first integrates the old one up to its
arrival time, so command timing is exact whatever the integration rate.

With an ``actuator`` (:class:`trajectory_tracking.burger_model.BurgerActuator`, robot_sim's
``model: burger``) the clamped command goes through the calibrated Burger's dead time and wheel
dynamics instead of acting at once; the timeout then zeroes the wheels' target (they slow down
at their own rate), and sub-steps also end where a delayed command starts acting.
"""

from __future__ import annotations

import math
from typing import Callable, Optional, Tuple

import numpy as np

from trajectory_tracking.burger_model import BurgerActuator
from trajectory_tracking.errors import require

FIRMWARE_V_MAX_MPS = 0.22
"""TurtleBot3 Burger firmware limit on ``|v|`` [m/s]."""

FIRMWARE_W_MAX_RADPS = 2.84
"""TurtleBot3 Burger firmware limit on ``|w|`` [rad/s]."""

FIRMWARE_CMD_TIMEOUT_S = 0.5
"""OpenCR ``CONTROL_MOTOR_TIMEOUT``: silence after which the robot stops [s]."""

NoiseFn = Callable[[float], float]
"""A noise signal: time since start [s] -> value (m/s or rad/s)."""


def firmware_clamp(v: float, w: float, v_max: float, w_max: float) -> Tuple[float, float, bool]:
    """Clamp a command as the OpenCR firmware does; NaN/Inf become 0.

    Args:
        v: commanded linear velocity [m/s].
        w: commanded angular velocity [rad/s].
        v_max: limit on ``|v|`` [m/s].
        w_max: limit on ``|w|`` [rad/s].

    Returns:
        ``(v, w, finite)``: the clamped command and whether the input was finite. A command with
        any non-finite component is replaced by ``(0, 0)`` as a whole.
    """
    try:
        v = float(v)
        w = float(w)
    except (TypeError, ValueError):
        return 0.0, 0.0, False
    if not (math.isfinite(v) and math.isfinite(w)):
        return 0.0, 0.0, False
    return min(max(v, -v_max), v_max), min(max(w, -w_max), w_max), True


def unicycle_exact(x: float, y: float, theta: float, v: float, w: float, dt: float
                   ) -> Tuple[float, float, float]:
    """Exact solution of (2.1) after ``dt`` [s] under constant ``v`` [m/s], ``w`` [rad/s].

    ``θ(t) = θ + w t``; for ``w != 0`` the centroid follows an arc of radius ``v / w``:
    ``x(t) = x + (v / w)(sin θ(t) − sin θ)``, ``y(t) = y − (v / w)(cos θ(t) − cos θ)``;
    for ``w = 0`` a straight line. Small ``|w dt|`` uses the series form to stay accurate.

    Args:
        x: centroid x [m].
        y: centroid y [m].
        theta: heading [rad].
        v: linear velocity [m/s].
        w: angular velocity [rad/s].
        dt: duration [s], ``>= 0``.

    Returns:
        ``(x, y, theta)`` after ``dt``; ``theta`` is wrapped to ``(-π, π]``.
    """
    dth = w * dt
    if abs(dth) < 1e-6:
        # sinc-type series of the arc: displacement along the mean heading.
        mid = theta + 0.5 * dth
        dist = v * dt * (1.0 - dth * dth / 24.0)
        x1, y1 = x + dist * math.cos(mid), y + dist * math.sin(mid)
    else:
        r = v / w
        x1 = x + r * (math.sin(theta + dth) - math.sin(theta))
        y1 = y - r * (math.cos(theta + dth) - math.cos(theta))
    return x1, y1, wrap_angle(theta + dth)


def wrap_angle(a: float) -> float:
    """Wrap an angle to ``(-π, π]`` [rad]."""
    return math.atan2(math.sin(a), math.cos(a))


class SmoothNoise:
    """Bounded smooth noise ``n(t) = bound Σ_i a_i sin(2π f_i t + φ_i)``, ``Σ a_i = 1`` (3.1).

    ``|n(t)| <= bound`` for every ``t`` by the triangle inequality (the same construction as
    :func:`trajectory_tracking.noise.smooth_unit_noise`, but evaluated at any time, as a
    real-time simulator needs).

    Args:
        bound: ``n̄`` [unit of the signal], ``>= 0``.
        rng: seeded generator (weights Dirichlet(1, ..., 1), frequencies uniform in
            ``[f_min_hz, f_max_hz]``, phases uniform in ``[0, 2π)``).
        n_components: number of sinusoids.
        f_min_hz: lowest frequency [Hz].
        f_max_hz: highest frequency [Hz].
    """

    def __init__(self, bound: float, rng: np.random.Generator, n_components: int = 4,
                 f_min_hz: float = 0.05, f_max_hz: float = 1.0) -> None:
        require(math.isfinite(bound) and bound >= 0, "noise bound", f"must be >= 0, got {bound}")
        require(n_components >= 1, "n_components", f"must be >= 1, got {n_components}")
        require(0 < f_min_hz <= f_max_hz, "noise_f_min_hz/noise_f_max_hz",
                f"need 0 < f_min <= f_max, got {f_min_hz}, {f_max_hz}")
        self.bound = float(bound)
        self._a = rng.dirichlet(np.ones(n_components))
        self._omega = 2.0 * math.pi * rng.uniform(f_min_hz, f_max_hz, size=n_components)
        self._phi = rng.uniform(0.0, 2.0 * math.pi, size=n_components)

    def __call__(self, t: float) -> float:
        """Noise value at time ``t`` [s] (any origin)."""
        if self.bound == 0.0:
            return 0.0
        s = float(np.dot(self._a, np.sin(self._omega * t + self._phi)))
        return self.bound * min(max(s, -1.0), 1.0)


class UniformNoise:
    """Bounded noise drawn ``U(-bound, bound)`` afresh at every call (the thesis' i.i.d. noise).

    In the simulator it is drawn once per integration sub-step, so its spectrum depends on the
    integration rate; prefer :class:`SmoothNoise` for a physical robot.

    Args:
        bound: ``n̄``, ``>= 0``.
        rng: seeded generator.
    """

    def __init__(self, bound: float, rng: np.random.Generator) -> None:
        require(math.isfinite(bound) and bound >= 0, "noise bound", f"must be >= 0, got {bound}")
        self.bound = float(bound)
        self._rng = rng

    def __call__(self, t: float) -> float:
        """A fresh draw (``t`` is ignored)."""
        return 0.0 if self.bound == 0.0 else float(self._rng.uniform(-self.bound, self.bound))


def make_noise(kind: str, bound: float, rng: np.random.Generator, f_max_hz: float = 1.0) -> NoiseFn:
    """Build a noise signal by name: ``"smooth"`` (:class:`SmoothNoise`) or ``"uniform"``.

    Args:
        kind: ``"smooth"`` or ``"uniform"``.
        bound: ``n̄`` [m/s or rad/s].
        rng: seeded generator.
        f_max_hz: highest frequency of the smooth noise [Hz] (lowest is ``min(0.05, f_max)``).

    Returns:
        The noise function of time.
    """
    require(kind in ("smooth", "uniform"), "~noise_model", f"must be smooth or uniform, got {kind!r}")
    if kind == "smooth":
        return SmoothNoise(bound, rng, f_min_hz=min(0.05, f_max_hz), f_max_hz=f_max_hz)
    return UniformNoise(bound, rng)


def _zero(t: float) -> float:
    return 0.0


class RobotSimCore:
    """State and integration of the simulated robot (centroid pose, firmware behaviour, noise).

    Times are seconds on any monotonic-ish clock (the node uses ROS time); they only need to
    agree between :meth:`command` and :meth:`advance`.

    Args:
        x: initial centroid x [m].
        y: initial centroid y [m].
        theta: initial heading [rad].
        t0: time of the initial state [s].
        v_max: firmware limit on ``|v|`` [m/s].
        w_max: firmware limit on ``|w|`` [rad/s].
        cmd_timeout_s: silence after which the command becomes zero [s], ``> 0``.
        noise_v: additive noise on ``v`` (function of time since ``t0``), or None.
        noise_w: additive noise on ``w``, or None.
        max_step_s: longest sub-step over which the noise is held constant [s].
        actuator: the calibrated Burger's actuation (dead time, wheel dynamics), or None: the
            command acts at once (kinematic model).
    """

    def __init__(self, x: float, y: float, theta: float, t0: float,
                 v_max: float = FIRMWARE_V_MAX_MPS, w_max: float = FIRMWARE_W_MAX_RADPS,
                 cmd_timeout_s: float = FIRMWARE_CMD_TIMEOUT_S, noise_v: Optional[NoiseFn] = None,
                 noise_w: Optional[NoiseFn] = None, max_step_s: float = 0.0025,
                 actuator: Optional[BurgerActuator] = None) -> None:
        require(all(math.isfinite(c) for c in (x, y, theta)), "initial pose",
                f"must be finite, got ({x}, {y}, {theta})")
        require(math.isfinite(v_max) and v_max > 0, "~v_max_mps", f"must be > 0, got {v_max}")
        require(math.isfinite(w_max) and w_max > 0, "~w_max_radps", f"must be > 0, got {w_max}")
        require(math.isfinite(cmd_timeout_s) and cmd_timeout_s > 0, "~cmd_timeout_s",
                f"must be > 0, got {cmd_timeout_s}")
        require(math.isfinite(max_step_s) and max_step_s > 0, "max_step_s", f"must be > 0, got {max_step_s}")
        # with an actuator, theta is the wheels' heading: the tracked body's minus its offset δ
        self.heading_offset = 0.0 if actuator is None else actuator.p.heading_offset_rad
        self.x, self.y, self.theta = float(x), float(y), wrap_angle(float(theta) - self.heading_offset)
        self.t = float(t0)
        self.t0 = float(t0)
        self.v_max, self.w_max = float(v_max), float(w_max)
        self.cmd_timeout_s = float(cmd_timeout_s)
        self.noise_v: NoiseFn = noise_v or _zero
        self.noise_w: NoiseFn = noise_w or _zero
        self.max_step_s = float(max_step_s)
        self.v_cmd = 0.0
        self.w_cmd = 0.0
        self.t_cmd = -math.inf
        self.v_applied = 0.0
        self.w_applied = 0.0
        self.non_finite_commands = 0
        self.backward_jumps = 0
        self.actuator = actuator

    def command(self, v: float, w: float, t: float) -> bool:
        """A ``cmd_vel`` arrives at time ``t``: integrate up to ``t``, then take the new command.

        Args:
            v: commanded linear velocity [m/s].
            w: commanded angular velocity [rad/s].
            t: arrival time [s].

        Returns:
            False when the command was not finite (it is then treated as zero).
        """
        self.advance(t)
        self.v_cmd, self.w_cmd, finite = firmware_clamp(v, w, self.v_max, self.w_max)
        if not finite:
            self.non_finite_commands += 1
        self.t_cmd = self.t
        if self.actuator is not None:
            self.actuator.command(self.v_cmd, self.w_cmd, self.t)
        return finite

    def active_command(self, t: float) -> Tuple[float, float]:
        """The (clamped) command in force at ``t``: zero once silent for ``cmd_timeout_s``."""
        if self.timed_out(t):
            return 0.0, 0.0
        return self.v_cmd, self.w_cmd

    def timed_out(self, t: float) -> bool:
        """True when no command arrived during the last ``cmd_timeout_s`` before ``t``."""
        return t - self.t_cmd >= self.cmd_timeout_s

    def advance(self, t: float) -> bool:
        """Integrate (2.1) from the current time to ``t``.

        Args:
            t: target time [s].

        Returns:
            False when ``t`` is earlier than the state's time (ROS time moved backwards): the
            pose is kept, the clock is reset to ``t`` and the command expires (robot stops).
        """
        if not math.isfinite(t):
            return False
        if t < self.t:
            self.backward_jumps += 1
            self.t = t
            self.t_cmd = -math.inf
            self.v_applied = self.w_applied = 0.0
            if self.actuator is not None:
                self.actuator.reset()
            return False
        if self.actuator is not None:
            self._advance_actuated(t, self.actuator)
            return True
        deadline = self.t_cmd + self.cmd_timeout_s
        while self.t < t:
            if self.t >= deadline:
                # Stopped: nothing moves until the next command, skip straight to t.
                self.v_applied = self.w_applied = 0.0
                self.t = t
                break
            end = min(t, self.t + self.max_step_s, deadline)
            v, w = self.v_cmd, self.w_cmd
            if v != 0.0 or w != 0.0:
                tau = self.t - self.t0
                v += self.noise_v(tau)
                w += self.noise_w(tau)
            self.v_applied, self.w_applied = v, w
            self.x, self.y, self.theta = unicycle_exact(self.x, self.y, self.theta, v, w, end - self.t)
            self.t = end
        return True

    def _advance_actuated(self, t: float, act: BurgerActuator) -> None:
        """:meth:`advance` through the Burger's dead time and wheel dynamics (t >= self.t)."""
        for start, end, v, w in act.substeps(self.t, t, self.max_step_s, self.cmd_timeout_s):
            if v is None or w is None:  # at rest until the next command acts
                self.v_applied = self.w_applied = 0.0
                self.t = end
                continue
            vx, wx = float(v), float(w)  # one robot: the actuator's state is scalar
            if vx != 0.0 or wx != 0.0:
                tau = start - self.t0
                vx += self.noise_v(tau)
                wx += self.noise_w(tau)
            self.v_applied, self.w_applied = vx, wx
            self.x, self.y, self.theta = unicycle_exact(self.x, self.y, self.theta, vx, wx, end - start)
            self.t = end

    @property
    def pose(self) -> Tuple[float, float, float]:
        """``(x [m], y [m], θ [rad])`` of the centroid.

        ``θ`` is the tracked body's heading: the wheels' plus the actuator's ``heading_offset_rad``
        (0 without an actuator).
        """
        if self.heading_offset == 0.0:
            return self.x, self.y, self.theta
        return self.x, self.y, wrap_angle(self.theta + self.heading_offset)


def initial_pose_from_start(xy: np.ndarray, l: float,  # noqa: E741 (thesis name)
                            offset_x: float = 0.0, offset_y: float = 0.0,
                            offset_theta: float = 0.0) -> Tuple[float, float, float]:
    """Centroid pose that puts the base point (2.2) at the trajectory's start plus an offset.

    The heading is the trajectory's initial direction (first displacement longer than 1e-9 m)
    plus ``offset_theta``; the base point is at ``xy[0] + (offset_x, offset_y)``, and the
    centroid ``ℓ`` behind it: ``z_c = z_b − ℓ (cos θ, sin θ)``.

    Args:
        xy: trajectory positions [m], shape ``(N, 2)``, ``N >= 1``.
        l: base-point distance ℓ [m], ``> 0``.
        offset_x: base-point offset along x [m].
        offset_y: base-point offset along y [m].
        offset_theta: heading offset [rad].

    Returns:
        ``(x, y, θ)`` of the centroid.
    """
    pts = np.asarray(xy, dtype=float).reshape(-1, 2)
    require(len(pts) >= 1 and bool(np.all(np.isfinite(pts))), "trajectory", "needs finite points")
    require(math.isfinite(l) and l > 0, "~base_point_offset_m", f"must be > 0, got {l}")
    heading = 0.0
    d = pts[1:] - pts[0]
    far = np.nonzero(np.hypot(d[:, 0], d[:, 1]) > 1e-9)[0]
    if len(far):
        dx, dy = d[far[0]]
        heading = math.atan2(dy, dx)
    theta = wrap_angle(heading + offset_theta)
    bx, by = pts[0, 0] + offset_x, pts[0, 1] + offset_y
    return bx - l * math.cos(theta), by - l * math.sin(theta), theta
