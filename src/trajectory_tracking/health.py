"""The executor's health checks: OK / WARN / ERROR levels from what it measures (pure, no ROS).

``nodes/diagnostics.py`` publishes them on ``/diagnostics`` (diagnostic_updater), one
``diagnostic_msgs/DiagnosticStatus`` per check of :data:`CHECKS`; the thresholds are executor
parameters (``diag_*`` in ``config/executor.yaml``), held here in :class:`HealthThresholds`.

The checks (:func:`evaluate`):

- ``pose age``: now − stamp of the latest accepted pose. A pose stream (a controller that
  measures the position and does not trigger its measurements): WARN above ``pose_age_warn_s``,
  ERROR above ``pose_age_error_s``. Triggers (poses only on request) and open loop (no
  feedback): OK, not applicable.
- ``pose rate``: accepted poses per second over ``rate_window_s``. A pose stream: WARN below
  ``pose_rate_warn_hz``, ERROR below ``pose_rate_error_hz``; triggers and open loop: OK.
- ``command rate``: ``cmd_vel`` per second over ``rate_window_s`` against ``rate_hz``: ERROR
  below ``cmd_rate_error_ratio`` of it, WARN below ``cmd_rate_warn_ratio`` or above
  ``2 − cmd_rate_warn_ratio`` of it (the loop publishes in every state, zeros included).
- ``velocity limits``: commands above the limits (the executor's counter, which the final
  clamp keeps at zero): ERROR; WARN instead when ``allow_limits_above_robot`` is set (limits above
  the robot model's, on purpose). Saturated commands are reported, never a fault.
- ``watchdog``: ERROR when the pose watchdog has stopped the robot (state ``stale_pose``), a
  dead-link watchdog says ``dead`` or the executor is in state ``error``; else OK.

Pose checks only reach ERROR while tracking (:data:`TRACKING_STATES`); in any other state a pose
problem is at most a WARN (the robot is not moved from poses then).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Deque, Dict, List, Mapping, Optional, Tuple

from trajectory_tracking.errors import ParameterError

OK, WARN, ERROR = 0, 1, 2
"""The levels, as ``diagnostic_msgs/DiagnosticStatus`` numbers them."""

LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR"}

CHECKS = ("pose age", "pose rate", "command rate", "velocity limits", "watchdog")
"""The checks' names (a ``DiagnosticStatus`` name is ``<node>: <check>``)."""

TRACKING_STATES = ("running", "stale_pose")
"""The states in which the robot moves from poses: a pose check can be an ERROR only there."""


@dataclass(frozen=True)
class HealthThresholds:
    """The levels' thresholds (``config/executor.yaml``'s ``diag_*``; defaults there).

    Attributes:
        pose_age_warn_s: closed loop: a pose older than this is a WARN [s].
        pose_age_error_s: closed loop: older than this an ERROR [s] (``>= pose_age_warn_s``).
        pose_rate_warn_hz: closed loop: fewer accepted poses per second is a WARN [Hz].
        pose_rate_error_hz: fewer than this an ERROR [Hz] (``<= pose_rate_warn_hz``).
        cmd_rate_warn_ratio: measured / nominal command rate below this (or above 2 minus it)
            is a WARN [-], in (0, 1].
        cmd_rate_error_ratio: below this an ERROR [-], in (0, ``cmd_rate_warn_ratio``].
        rate_window_s: the rates are counted over the last this many seconds [s].
    """

    pose_age_warn_s: float = 0.25
    pose_age_error_s: float = 0.5
    pose_rate_warn_hz: float = 8.0
    pose_rate_error_hz: float = 4.0
    cmd_rate_warn_ratio: float = 0.95
    cmd_rate_error_ratio: float = 0.8
    rate_window_s: float = 2.0

    def __post_init__(self) -> None:
        for name in ("pose_age_warn_s", "pose_age_error_s", "rate_window_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ParameterError(f"~diag_{name}: must be finite and > 0, got {v!r}")
        for name in ("pose_rate_warn_hz", "pose_rate_error_hz"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ParameterError(f"~diag_{name}: must be finite and >= 0, got {v!r}")
        for name in ("cmd_rate_warn_ratio", "cmd_rate_error_ratio"):
            v = getattr(self, name)
            if not (math.isfinite(v) and 0 < v <= 1):
                raise ParameterError(f"~diag_{name}: must be in (0, 1], got {v!r}")
        if self.pose_age_error_s < self.pose_age_warn_s:
            raise ParameterError(f"~diag_pose_age_error_s: must be >= diag_pose_age_warn_s "
                                 f"({self.pose_age_warn_s:g}), got {self.pose_age_error_s:g}")
        if self.pose_rate_error_hz > self.pose_rate_warn_hz:
            raise ParameterError(f"~diag_pose_rate_error_hz: must be <= diag_pose_rate_warn_hz "
                                 f"({self.pose_rate_warn_hz:g}), got {self.pose_rate_error_hz:g}")
        if self.cmd_rate_error_ratio > self.cmd_rate_warn_ratio:
            raise ParameterError(f"~diag_cmd_rate_error_ratio: must be <= diag_cmd_rate_warn_ratio "
                                 f"({self.cmd_rate_warn_ratio:g}), got {self.cmd_rate_error_ratio:g}")


@dataclass(frozen=True)
class HealthInputs:
    """What the checks read: one snapshot of the executor node.

    Attributes:
        now_s: the clock the pose stamps are on (ROS time) [s].
        controller: the executor's controller (a registry name, for the messages).
        streamed: whether that controller gets a pose stream (its ``Measures``: the position,
            no triggers); the pose checks apply only then.
        state: the executor's state.
        reason: why it is in that state (may be empty).
        pose_stamp_s: stamp of the latest accepted pose [s], ``None`` before the first.
        pose_rate_hz: accepted poses per second (:class:`CounterRate`), ``None`` while unknown.
        cmd_rate_hz: ``cmd_vel`` per second, ``None`` while unknown.
        rate_hz: the nominal command rate [Hz].
        limit_violations: commands counted above the limits.
        saturated: commands the clamp changed.
        commands: commands so far.
        allow_limits_above_robot: the limits are above the robot model's on purpose.
        liveness: the dead-link watchdogs' states by signal (``off``, ``unarmed``, ``alive``, ``dead``).
    """

    now_s: float
    controller: str
    state: str
    reason: str = ""
    pose_stamp_s: Optional[float] = None
    pose_rate_hz: Optional[float] = None
    cmd_rate_hz: Optional[float] = None
    rate_hz: float = 120.0
    limit_violations: int = 0
    saturated: int = 0
    commands: int = 0
    allow_limits_above_robot: bool = False
    liveness: Mapping[str, str] = field(default_factory=dict)
    streamed: bool = True


@dataclass(frozen=True)
class Check:
    """One check's result: ``level`` (:data:`OK`, :data:`WARN`, :data:`ERROR`), message, key values."""

    name: str
    level: int
    message: str
    values: Tuple[Tuple[str, str], ...] = ()


class CounterRate:
    """The rate of a growing counter from ``(time, count)`` samples over a sliding window.

    Args:
        window_s: samples older than this (before the newest) are dropped [s].
    """

    def __init__(self, window_s: float) -> None:
        self.window_s = window_s
        self._samples: Deque[Tuple[float, int]] = deque()

    def add(self, t_s: float, count: int) -> None:
        """A sample: ``count`` at time ``t_s`` (a time before the last one restarts the window)."""
        s = self._samples
        if s and (t_s < s[-1][0] or count < s[-1][1]):
            s.clear()
        s.append((t_s, count))
        while len(s) > 2 and s[1][0] <= t_s - self.window_s:
            s.popleft()

    def rate(self) -> Optional[float]:
        """Counts per second over the window; ``None`` until it spans half the window."""
        s = self._samples
        if len(s) < 2:
            return None
        dt = s[-1][0] - s[0][0]
        if dt < 0.5 * self.window_s:
            return None
        return (s[-1][1] - s[0][1]) / dt


def _cap(level: int, state: str) -> int:
    """A pose check's level: at most WARN when not tracking."""
    return level if state in TRACKING_STATES else min(level, WARN)


def _fmt(x: Optional[float], unit: str, digits: int = 3) -> str:
    return "n/a" if x is None else f"{x:.{digits}f} {unit}"


def pose_age_check(inp: HealthInputs, th: HealthThresholds) -> Check:
    """``pose age``: now − the latest accepted pose's stamp against the thresholds."""
    age = None if inp.pose_stamp_s is None else inp.now_s - inp.pose_stamp_s
    values = (("age_s", _fmt(age, "s")), ("warn_above_s", f"{th.pose_age_warn_s:g}"),
              ("error_above_s", f"{th.pose_age_error_s:g}"), ("state", inp.state))
    if not inp.streamed:
        return Check("pose age", OK, f"{inp.controller}: poses are not streamed (last {_fmt(age, 's')})",
                     values)
    if age is None:
        return Check("pose age", _cap(ERROR, inp.state), "no pose accepted yet", values)
    if age > th.pose_age_error_s:
        level, msg = ERROR, f"stale pose: {age:.3f} s old (> {th.pose_age_error_s:g} s)"
    elif age > th.pose_age_warn_s:
        level, msg = WARN, f"old pose: {age:.3f} s (> {th.pose_age_warn_s:g} s)"
    else:
        level, msg = OK, f"{age:.3f} s"
    return Check("pose age", _cap(level, inp.state), msg, values)


def pose_rate_check(inp: HealthInputs, th: HealthThresholds) -> Check:
    """``pose rate``: accepted poses per second against the thresholds."""
    r = inp.pose_rate_hz
    values = (("rate_hz", _fmt(r, "Hz", 2)), ("warn_below_hz", f"{th.pose_rate_warn_hz:g}"),
              ("error_below_hz", f"{th.pose_rate_error_hz:g}"), ("window_s", f"{th.rate_window_s:g}"))
    if not inp.streamed:
        return Check("pose rate", OK, f"{inp.controller}: poses are not streamed ({_fmt(r, 'Hz', 2)})",
                     values)
    if r is None:
        return Check("pose rate", _cap(WARN, inp.state), "not measured yet", values)
    if r < th.pose_rate_error_hz:
        level, msg = ERROR, f"{r:.2f} Hz (< {th.pose_rate_error_hz:g} Hz)"
    elif r < th.pose_rate_warn_hz:
        level, msg = WARN, f"{r:.2f} Hz (< {th.pose_rate_warn_hz:g} Hz)"
    else:
        level, msg = OK, f"{r:.2f} Hz"
    return Check("pose rate", _cap(level, inp.state), msg, values)


def command_rate_check(inp: HealthInputs, th: HealthThresholds) -> Check:
    """``command rate``: ``cmd_vel`` per second against ``rate_hz``."""
    r, nominal = inp.cmd_rate_hz, inp.rate_hz
    values = (("rate_hz", _fmt(r, "Hz", 2)), ("nominal_hz", f"{nominal:g}"),
              ("warn_ratio", f"{th.cmd_rate_warn_ratio:g}"), ("error_ratio", f"{th.cmd_rate_error_ratio:g}"))
    if r is None:
        return Check("command rate", WARN, "not measured yet", values)
    ratio = r / nominal if nominal > 0 else math.inf
    if ratio < th.cmd_rate_error_ratio:
        level, msg = ERROR, f"{r:.1f} Hz of {nominal:g} Hz (< {th.cmd_rate_error_ratio:g} of it)"
    elif ratio < th.cmd_rate_warn_ratio or ratio > 2.0 - th.cmd_rate_warn_ratio:
        level, msg = WARN, f"{r:.1f} Hz of {nominal:g} Hz (outside {th.cmd_rate_warn_ratio:g} to " \
                           f"{2.0 - th.cmd_rate_warn_ratio:g} of it)"
    else:
        level, msg = OK, f"{r:.1f} Hz of {nominal:g} Hz"
    return Check("command rate", level, msg, values)


def limits_check(inp: HealthInputs) -> Check:
    """``velocity limits``: a command above the limits is an ERROR (a WARN when allowed on purpose)."""
    values = (("violations", str(inp.limit_violations)), ("saturated_commands", str(inp.saturated)),
              ("commands", str(inp.commands)),
              ("allow_limits_above_robot", str(inp.allow_limits_above_robot).lower()))
    if inp.limit_violations > 0:
        if inp.allow_limits_above_robot:
            return Check("velocity limits", WARN, f"{inp.limit_violations} commands above the robot "
                         "model's limits (allow_limits_above_robot)", values)
        return Check("velocity limits", ERROR, f"{inp.limit_violations} commands above the limits", values)
    return Check("velocity limits", OK, f"within the limits ({inp.saturated} saturated)", values)


def watchdog_check(inp: HealthInputs) -> Check:
    """``watchdog``: ERROR while a watchdog holds the robot stopped or the executor is in error."""
    dead = sorted(name for name, st in inp.liveness.items() if st == "dead")
    values = (("state", inp.state), ("reason", inp.reason or ""),
              *((f"{name}_watchdog", st) for name, st in sorted(inp.liveness.items())))
    if inp.state == "error":
        return Check("watchdog", ERROR, f"executor error: {inp.reason}" if inp.reason else "executor error",
                     values)
    if inp.state == "stale_pose" or dead:
        what = ", ".join(f"{name} dead" for name in dead) or "no fresh pose"
        return Check("watchdog", ERROR, f"tripped ({what}): zero velocity", values)
    return Check("watchdog", OK, f"state {inp.state}", values)


def evaluate(inp: HealthInputs, th: HealthThresholds) -> List[Check]:
    """Every check of :data:`CHECKS`, in that order."""
    return [pose_age_check(inp, th), pose_rate_check(inp, th), command_rate_check(inp, th),
            limits_check(inp), watchdog_check(inp)]


def worst(checks: List[Check]) -> int:
    """The highest level among ``checks`` (:data:`OK` for none)."""
    return max((c.level for c in checks), default=OK)


def as_dict(checks: List[Check]) -> Dict[str, Check]:
    """The checks by name."""
    return {c.name: c for c in checks}
