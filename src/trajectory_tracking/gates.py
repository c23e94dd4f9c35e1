"""Plausibility gates on delivered poses and trajectories, and the robot model's limits (pure, no ROS).

Written once for the executor and for any other consumer of poses (a simulator, a replay):

- :class:`PoseGate`: a pose is refused, and counted under its reason (:data:`POSE_REASONS`),
  when its ``frame_id`` is not the expected one (``frame``), its base point lies outside the
  arena box (``arena``), it moved faster than the robot can since the last *accepted* pose
  (``jump``: the base-point speed limit of (2.3), ``|ż_b| = sqrt(v² + ℓ² w²) <= sqrt(v_max² +
  ℓ² w_max²)``, plus a margin, times the stamp difference, plus a noise allowance; the heading
  likewise with ``w_max``), the ``zb``–``zc`` distance is not ``ℓ`` within a tolerance (2.2)
  (``zc_distance``), or its heading disagrees with ``atan2(z_b − z_c)`` (``heading``, (2.2)),
  or, a ``zc`` stream there but its frame's sample missing, no pair has been checked good yet
  (``zc_unpaired``, :mod:`trajectory_tracking.pose_pairing`).
  The first pose (after a reset) has nothing to compare with: the jump gate passes it, the
  others apply. A refusal starts an *episode* for its reason; the gate logs one line with the
  numbers at the start of each episode, and an accepted pose ends every episode (so a stream of
  bad poses gives one line, not one per pose). The allowance of the jump gate grows with the
  time since the last accepted pose, so after a real relocation the poses are accepted again
  once the robot could have got there (the executor is stale, at zero velocity, meanwhile).
- :func:`start_error`: the distance from the robot's base point to a trajectory's start,
  against ``max_start_error_m``.
- :func:`limits_above_robot`: which configured limits exceed the robot model's.

The functions taking arrays broadcast (numpy), so a simulator or a bag check can gate a
whole recording at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np
from numpy.typing import ArrayLike

from trajectory_tracking.errors import require
from trajectory_tracking.model import BURGER, RobotLimits

__all__ = [
    "POSE_REASONS",
    "LimitsWarner",
    "PoseGate",
    "PoseGateParams",
    "base_speed_max",
    "heading_mismatch",
    "jump_allowance",
    "limits_above_robot",
    "outside_arena",
    "start_error",
    "start_refusal",
    "validate_gates",
    "zc_distance_error",
]

POSE_REASONS = ("frame", "arena", "jump", "zc_distance", "heading", "zc_unpaired")
"""Reasons a pose is refused by :class:`PoseGate` (status keys ``rejected_<reason>``)."""


def base_speed_max(v_max: float, w_max: float, l: float) -> float:  # noqa: E741
    """Largest base-point speed of the robot, ``sqrt(v_max² + ℓ² w_max²)`` [m/s] (2.3).

    ``ż_b = J(θ) [v, w]ᵀ`` with orthogonal columns of norms 1 and ``ℓ``, so ``|ż_b|² = v² + ℓ² w²``.
    """
    return math.hypot(v_max, l * w_max)


def jump_allowance(dt: ArrayLike, speed: float, margin: float, noise: float) -> Any:
    """Largest plausible change between two poses ``dt`` apart: ``(speed + margin) |dt| + noise``.

    Args:
        dt: stamp differences [s].
        speed: the robot's limit (m/s or rad/s).
        margin: added to the limit, for the robot's own excess (slip, firmware).
        noise: measurement noise and jitter allowance (m or rad).
    """
    return (speed + margin) * np.abs(np.asarray(dt, dtype=float)) + noise


def outside_arena(xy: ArrayLike, box: Tuple[float, float, float, float]) -> Any:
    """Whether points ``(..., 2)`` lie outside ``box = (x_min, x_max, y_min, y_max)`` [m] (NaN: outside)."""
    a = np.asarray(xy, dtype=float)
    x, y = a[..., 0], a[..., 1]
    inside = (x >= box[0]) & (x <= box[1]) & (y >= box[2]) & (y <= box[3])
    return ~inside


def zc_distance_error(zb: ArrayLike, zc: ArrayLike, l: float) -> Any:  # noqa: E741
    """``| ‖z_b − z_c‖ − ℓ |`` [m]: how far the two bodies are from the offset of (2.2)."""
    d = np.asarray(zb, dtype=float) - np.asarray(zc, dtype=float)
    return np.abs(np.hypot(d[..., 0], d[..., 1]) - l)


def heading_mismatch(theta: ArrayLike, zb: ArrayLike, zc: ArrayLike) -> Any:
    """``|wrap(θ − atan2(y_b − y_c, x_b − x_c))|`` [rad] in ``[0, π]``: (2.2) read backwards."""
    d = np.asarray(zb, dtype=float) - np.asarray(zc, dtype=float)
    e = np.asarray(theta, dtype=float) - np.arctan2(d[..., 1], d[..., 0])
    return np.abs((e + math.pi) % (2.0 * math.pi) - math.pi)


def start_error(start_xy: Sequence[float], zb_xy: Sequence[float]) -> float:
    """Distance ``‖z_r(0) − z_b‖`` [m] from the robot's base point to a trajectory's start (2.4)."""
    return math.hypot(float(start_xy[0]) - float(zb_xy[0]), float(start_xy[1]) - float(zb_xy[1]))


def limits_above_robot(limits: RobotLimits, robot: RobotLimits) -> List[str]:
    """The configured limits above the robot model's, as ``"v_max_mps = 1 > 0.22 m/s"`` texts."""
    out = []
    if limits.v_max > robot.v_max:
        out.append(f"v_max_mps = {limits.v_max:g} > {robot.v_max:g} m/s")
    if limits.w_max > robot.w_max:
        out.append(f"w_max_radps = {limits.w_max:g} > {robot.w_max:g} rad/s")
    return out


def _num(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def validate_gates(p: Any, robot: RobotLimits = BURGER) -> None:
    """Check the gate parameters and the limits against the robot model (``ExecutorParams``' fields).

    Args:
        p: an object with the fields of :class:`PoseGateParams`, ``max_start_error_m`` and
            ``allow_limits_above_robot`` (the executor's parameters).
        robot: the robot model (``config/burger.yaml`` = ``model.BURGER``).

    Raises:
        ParameterError: ``"<name>: <what is wrong>"`` for the first bad parameter; limits above
            the robot's without ``allow_limits_above_robot: true``.
    """
    require(isinstance(p.allow_limits_above_robot, bool), "allow_limits_above_robot",
            f"must be true or false, got {p.allow_limits_above_robot!r}")
    if not p.allow_limits_above_robot:
        for name, val, top, unit in (("v_max_mps", p.v_max_mps, robot.v_max, "m/s"),
                                     ("w_max_radps", p.w_max_radps, robot.w_max, "rad/s")):
            require(val <= top, name, f"{val:g} {unit} is above the robot model's {top:g} {unit} "
                    "(config/burger.yaml); set allow_limits_above_robot: true to use it anyway")
    require(_num(p.max_start_error_m) and p.max_start_error_m > 0, "max_start_error_m",
            f"must be > 0, got {p.max_start_error_m!r}")
    require(isinstance(p.frame_id, str), "frame_id", f"must be a string, got {p.frame_id!r}")
    for name in ("arena_x_min_m", "arena_x_max_m", "arena_y_min_m", "arena_y_max_m"):
        require(_num(getattr(p, name)), name, f"must be a finite number, got {getattr(p, name)!r}")
    for lo, hi in (("arena_x_min_m", "arena_x_max_m"), ("arena_y_min_m", "arena_y_max_m")):
        require(getattr(p, lo) < getattr(p, hi), hi, f"must be > {lo} = {getattr(p, lo)!r}, "
                f"got {getattr(p, hi)!r}")
    for name in ("jump_speed_margin_mps", "jump_noise_m", "jump_turn_margin_radps", "jump_noise_rad"):
        val = getattr(p, name)
        require(_num(val) and val >= 0, name, f"must be >= 0, got {val!r}")
    for name in ("zc_distance_tolerance_m", "zc_heading_tolerance_rad"):
        val = getattr(p, name)
        require(_num(val) and val > 0, name, f"must be > 0, got {val!r}")
    wait = getattr(p, "zc_pair_wait_s", 0.0)
    require(_num(wait) and wait >= 0, "zc_pair_wait_s", f"must be >= 0, got {wait!r}")


@dataclass(frozen=True)
class PoseGateParams:
    """The pose gates' parameters (same names as the executor's, see ``config/executor.yaml``).

    No defaults here: the executor's parameters (``ExecutorParams``) hold them, once; build with
    :meth:`from_object`.

    Attributes:
        frame_id: expected ``header.frame_id`` of the poses; ``""``: any frame.
        arena_x_min_m: arena box, x lower bound [m].
        arena_x_max_m: arena box, x upper bound [m].
        arena_y_min_m: arena box, y lower bound [m].
        arena_y_max_m: arena box, y upper bound [m].
        jump_speed_margin_mps: added to the robot's base-point speed limit [m/s].
        jump_noise_m: position noise and jitter allowance of the jump gate [m].
        jump_turn_margin_radps: added to ``w_max`` for the heading's jump gate [rad/s].
        jump_noise_rad: heading noise allowance of the jump gate [rad].
        zc_distance_tolerance_m: ``‖z_b − z_c‖`` must be within ``ℓ`` ± this [m].
        zc_heading_tolerance_rad: the pose's heading must be within this of ``atan2(z_b − z_c)`` [rad].
        l_m: base-point offset ``ℓ`` [m].
        v_max_mps: the robot's ``v_max`` [m/s].
        w_max_radps: the robot's ``w_max`` [rad/s].
    """

    frame_id: str
    arena_x_min_m: float
    arena_x_max_m: float
    arena_y_min_m: float
    arena_y_max_m: float
    jump_speed_margin_mps: float
    jump_noise_m: float
    jump_turn_margin_radps: float
    jump_noise_rad: float
    zc_distance_tolerance_m: float
    zc_heading_tolerance_rad: float
    l_m: float
    v_max_mps: float
    w_max_radps: float

    @classmethod
    def from_object(cls, obj: Any) -> PoseGateParams:
        """The fields of the same names from ``obj`` (e.g. the executor's parameters)."""
        return cls(**{f.name: getattr(obj, f.name) for f in fields(cls) if hasattr(obj, f.name)})

    @property
    def box(self) -> Tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)`` [m]."""
        return (self.arena_x_min_m, self.arena_x_max_m, self.arena_y_min_m, self.arena_y_max_m)


class PoseGate:
    """Per-pose plausibility gates with per-reason counters and once-per-episode log lines.

    Args:
        params: the gates' parameters.
    """

    def __init__(self, params: PoseGateParams) -> None:
        self.params = params
        self.counts: Dict[str, int] = {r: 0 for r in POSE_REASONS}
        self.log: List[str] = []  # lines for the caller to log (drained by the executor)
        self._episode: Dict[str, bool] = {r: False for r in POSE_REASONS}
        self._speed = base_speed_max(params.v_max_mps, params.w_max_radps, params.l_m)
        self._last: Optional[Tuple[float, float, float, Optional[float]]] = None  # accepted (t, x, y, θ)
        self._raw: Optional[Tuple[float, float, float, Optional[float]]] = None  # last checked zb
        self._pair_bad: Optional[Tuple[str, str]] = None  # the last zb/zc pair disagreed: (reason, why)
        self._pair_good = False  # a zb/zc pair has agreed (since the last reset)

    def reset(self) -> None:
        """Forget the last accepted pose (after a clock reset); counters are kept."""
        self._last = self._raw = None
        self._pair_bad = None
        self._pair_good = False

    @property
    def total(self) -> int:
        """Poses refused by the gates."""
        return sum(self.counts.values())

    def check_frame(self, frame_id: Optional[str]) -> bool:
        """The frame gate alone (``None``: the caller does not know the frame, not checked)."""
        want = self.params.frame_id
        if frame_id is None or not want or frame_id == want:
            return True
        return self._refuse("frame", f"frame_id {frame_id!r}, expected {want!r} (parameter frame_id)")

    def check(self, stamp: float, zb: Tuple[float, float], theta: Optional[float] = None,
              zc: Optional[Tuple[float, float]] = None, pair_expected: bool = False) -> bool:
        """Gate a pose (after the frame gate); an accepted pose becomes the jump gate's reference.

        Args:
            stamp: the pose's stamp [s].
            zb: base point [m].
            theta: measured heading [rad], ``None`` when the pose has none.
            zc: the ``zc`` body at the same stamp [m], ``None`` when not there.
            pair_expected: a ``zc`` stream is there but this frame's sample is missing: refused
                (``zc_unpaired``) unless a pair has agreed before.

        Returns:
            Whether the pose passes every gate.
        """
        p = self.params
        self._raw = (stamp, zb[0], zb[1], theta)
        if bool(outside_arena(zb, p.box)):
            return self._refuse("arena", f"base point ({zb[0]:.4g}, {zb[1]:.4g}) m outside the arena x in "
                                f"[{p.arena_x_min_m:g}, {p.arena_x_max_m:g}], y in [{p.arena_y_min_m:g}, "
                                f"{p.arena_y_max_m:g}] m (parameters arena_*_m)")
        if zc is not None:
            self._pair_bad = self._pair_verdict(zb, zc, theta)
            if self._pair_bad is not None:
                return self._refuse(*self._pair_bad)
            self._pair_good = self._pair_good or self._pair_bad is None
        elif theta is not None and self._pair_bad is not None:
            return self._refuse(self._pair_bad[0], self._pair_bad[1] + " (the last zb/zc pair)")
        elif pair_expected and not self._pair_good:
            return self._refuse("zc_unpaired", "no zc sample of its frame within zc_pair_wait_s and no "
                                "zb/zc pair checked good yet (parameter zc_pair_wait_s)")
        last = self._last
        if last is not None:
            dt = stamp - last[0]
            dist = math.hypot(zb[0] - last[1], zb[1] - last[2])
            allowed = float(jump_allowance(dt, self._speed, p.jump_speed_margin_mps, p.jump_noise_m))
            if dist > allowed:
                return self._refuse("jump", f"moved {dist:.4g} m in {dt:.3f} s since the last accepted pose, "
                                    f"allowed {allowed:.4f} m ((|zb_dot| max {self._speed:.3f} + "
                                    f"jump_speed_margin_mps {p.jump_speed_margin_mps:g}) dt + jump_noise_m "
                                    f"{p.jump_noise_m:g})")
            if theta is not None and last[3] is not None:
                dth = abs(math.remainder(theta - last[3], 2.0 * math.pi))
                allowed = float(jump_allowance(dt, p.w_max_radps, p.jump_turn_margin_radps, p.jump_noise_rad))
                if dth > allowed:
                    return self._refuse(
                        "jump", f"heading turned {dth:.3f} rad in {dt:.3f} s since the last accepted pose, "
                        f"allowed {allowed:.3f} rad ((w_max {p.w_max_radps:g} + jump_turn_margin_radps "
                        f"{p.jump_turn_margin_radps:g}) dt + jump_noise_rad {p.jump_noise_rad:g})")
        self._last = (stamp, zb[0], zb[1], theta)
        for r in POSE_REASONS:  # an accepted pose ends every episode
            self._episode[r] = False
        return True

    def note_pair(self, stamp: float, zc: Tuple[float, float], tolerance_s: float) -> None:
        """A ``zc`` sample arrived after the ``zb`` of its frame (orientation heading): check the pair.

        A disagreeing pair (distance or heading) makes the next poses without their own ``zc``
        fail that gate until a pair agrees again. (The executor holds a ``zb`` for its ``zc``,
        :mod:`trajectory_tracking.pose_pairing`, so this is for a ``zb`` already gated unpaired.)
        """
        raw = self._raw
        if raw is None or raw[3] is None or abs(raw[0] - stamp) > tolerance_s:
            return
        self._pair_bad = self._pair_verdict((raw[1], raw[2]), zc, raw[3])
        self._pair_good = self._pair_good or self._pair_bad is None

    def _pair_verdict(self, zb: Tuple[float, float], zc: Tuple[float, float],
                      theta: Optional[float]) -> Optional[Tuple[str, str]]:
        """``(reason, why)`` when the pair disagrees (distance, then heading), else ``None``."""
        p = self.params
        if float(zc_distance_error(zb, zc, p.l_m)) > p.zc_distance_tolerance_m:
            d = math.hypot(zb[0] - zc[0], zb[1] - zc[1])
            return ("zc_distance", f"|zb - zc| = {d:.4f} m, expected l_m = {p.l_m:g} ± "
                    f"{p.zc_distance_tolerance_m:g} m (parameter zc_distance_tolerance_m)")
        if theta is not None:
            mis = float(heading_mismatch(theta, zb, zc))
            if mis > p.zc_heading_tolerance_rad:
                return ("heading", self._heading_text(mis))
        return None

    def _heading_text(self, mis: float) -> str:
        return (f"heading differs from atan2(zb - zc) by {mis:.3f} rad > zc_heading_tolerance_rad "
                f"{self.params.zc_heading_tolerance_rad:g}")

    def _refuse(self, reason: str, text: str) -> bool:
        self.counts[reason] += 1
        if not self._episode[reason]:
            self._episode[reason] = True
            self.log.append(f"pose gate: pose rejected ({reason}): {text}; "
                            "logged once until a pose is accepted")
        return False

    def pop_log(self) -> List[str]:
        """The lines since the last call."""
        out, self.log = self.log, []
        return out


def start_refusal(start_xy: Sequence[float], zb_xy: Sequence[float], max_start_error_m: float,
                  source: str = "trajectory") -> Optional[str]:
    """Why a trajectory must not be started from the robot's base point, ``None`` when it may.

    Args:
        start_xy: the trajectory's first point ``z_r(0)`` [m].
        zb_xy: the robot's base point [m].
        max_start_error_m: the largest admissible ``‖z_r(0) − z_b‖`` [m].
        source: names the trajectory in the message (file, topic).

    Returns:
        ``"<source>: starts d m from the robot ..."`` or ``None``.
    """
    d = start_error(start_xy, zb_xy)
    if d <= max_start_error_m:
        return None
    return (f"{source}: refused, it starts {d:.4g} m from the robot (start ({float(start_xy[0]):.4g}, "
            f"{float(start_xy[1]):.4g}) m, base point ({float(zb_xy[0]):.4g}, {float(zb_xy[1]):.4g}) m) "
            f"> max_start_error_m = {max_start_error_m:g} m")


class LimitsWarner:
    """A warning line every ``period_s`` while the limits in force exceed the robot model's.

    Args:
        limits: the limits in force.
        robot: the robot model's.
        period_s: seconds between two warnings.
    """

    def __init__(self, limits: RobotLimits, robot: RobotLimits = BURGER, period_s: float = 60.0) -> None:
        self.robot = robot
        self.above = limits_above_robot(limits, robot)
        self.period_s = period_s
        self._last: Optional[float] = None

    def exceeds(self, v: float, w: float) -> bool:
        """Whether a command is above the robot model's limits."""
        return abs(v) > self.robot.v_max or abs(w) > self.robot.w_max

    def due(self, now: float) -> Optional[str]:
        """The warning when one is due at ``now`` [s] (the first at once), else ``None``."""
        if not self.above or (self._last is not None and self._last <= now < self._last + self.period_s):
            return None
        self._last = now
        return ("WARNING limits above the robot model's (allow_limits_above_robot: true): "
                + ", ".join(self.above) + "; commands may exceed what the robot can do"
                f" (repeated every {self.period_s:g} s)")
