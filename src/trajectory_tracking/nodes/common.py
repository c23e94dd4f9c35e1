"""Shared rospy helpers of the nodes: validated parameters, Pose <-> array, finite checks.

Every node reads its parameters through :func:`get_param`, given their declarations in
:mod:`trajectory_tracking.params` (documented in ``config/<node>.yaml``); it validates type and range and
raises :class:`~trajectory_tracking.errors.ParameterError` naming the parameter as the user
writes it (``~rate_hz: must be > 0, got -1``); :func:`run_node` turns that into one
``rospy.logfatal`` line and exit status 2 instead of a traceback.
"""

from __future__ import annotations

import math
import sys
from typing import Any, Callable, Iterable, Optional, Sequence, Tuple, Union

import rospy
from geometry_msgs.msg import Pose, PoseStamped, Quaternion, Twist

from trajectory_tracking.errors import ParameterError, TrackingError
from trajectory_tracking.params import Param

_MISSING = object()

EXIT_BAD_PARAMETER = 2
"""Exit status of a node stopped by a bad parameter."""


def get_param(name: Union[str, Param], default: Any = _MISSING, kind: type = float, *,
              minimum: Optional[float] = None, maximum: Optional[float] = None,
              exclusive_minimum: bool = False, exclusive_maximum: bool = False,
              choices: Optional[Sequence[Any]] = None, allow_empty: bool = True) -> Any:
    """Read and validate one parameter.

    The usual call passes a declaration of :mod:`trajectory_tracking.params`,
    ``get_param(param)``: the private parameter ``~<param.name>`` is read with the declared
    default, type and range (the other arguments are then ignored). A declaration with
    ``default=None`` is optional: unset (or set to ``""``/null for a number) gives ``None``.

    Args:
        name: a :class:`~trajectory_tracking.params.Param`, or a parameter name, usually
            private (``"~rate_hz"``), with the following arguments.
        default: value when unset; omit to make the parameter required.
        kind: ``float``, ``int``, ``bool`` or ``str``. Integers are accepted for floats;
            ``bool`` accepts only true booleans (YAML ``true``/``false``).
        minimum: lower bound (inclusive unless ``exclusive_minimum``), for numbers.
        maximum: upper bound (inclusive unless ``exclusive_maximum``), for numbers.
        exclusive_minimum: make ``minimum`` strict (``> minimum``).
        exclusive_maximum: make ``maximum`` strict (``< maximum``).
        choices: admissible values.
        allow_empty: for strings, whether ``""`` is accepted.

    Returns:
        The value, converted to ``kind`` (``None`` for an unset optional declaration).

    Raises:
        ParameterError: the parameter is missing, of the wrong type, non-finite or out of range.
    """
    if isinstance(name, Param):
        decl = name
        name = "~" + decl.name
        kind, minimum, maximum = decl.kind, decl.minimum, decl.maximum
        exclusive_minimum, exclusive_maximum = decl.exclusive_minimum, decl.exclusive_maximum
        choices, allow_empty = decl.choices, decl.allow_empty
        if decl.default is None:
            raw = rospy.get_param(name, None)
            if raw is None or (raw == "" and kind is not str):
                return None
            default = raw
        else:
            default = decl.default
    shown = name
    if default is _MISSING:
        if not rospy.has_param(name):
            raise ParameterError(f"{shown}: required parameter is not set")
        raw = rospy.get_param(name)
    else:
        raw = rospy.get_param(name, default)
    value: Any
    if kind is bool:
        if not isinstance(raw, bool):
            raise ParameterError(f"{shown}: must be true or false, got {raw!r}")
        value = raw
    elif kind is int:
        if isinstance(raw, bool) or not isinstance(raw, int):
            raise ParameterError(f"{shown}: must be an integer, got {raw!r}")
        value = int(raw)
    elif kind is float:
        if isinstance(raw, bool) or not isinstance(raw, (int, float)):
            raise ParameterError(f"{shown}: must be a number, got {raw!r}")
        value = float(raw)
        if not math.isfinite(value):
            raise ParameterError(f"{shown}: must be finite, got {raw!r}")
    elif kind is str:
        if not isinstance(raw, str):
            raise ParameterError(f"{shown}: must be a string, got {raw!r}")
        value = raw
        if not allow_empty and not value:
            raise ParameterError(f"{shown}: must not be empty")
    else:  # pragma: no cover - programming error
        raise TypeError(f"unsupported parameter kind {kind!r}")
    if minimum is not None:
        if exclusive_minimum and not value > minimum:
            raise ParameterError(f"{shown}: must be > {minimum:g}, got {value!r}")
        if not exclusive_minimum and not value >= minimum:
            raise ParameterError(f"{shown}: must be >= {minimum:g}, got {value!r}")
    if maximum is not None:
        if exclusive_maximum and not value < maximum:
            raise ParameterError(f"{shown}: must be < {maximum:g}, got {value!r}")
        if not exclusive_maximum and not value <= maximum:
            raise ParameterError(f"{shown}: must be <= {maximum:g}, got {value!r}")
    if choices is not None and value not in choices:
        raise ParameterError(f"{shown}: must be one of {', '.join(map(str, choices))}, got {value!r}")
    return value


def run_node(name: str, body: Callable[[], None], anonymous: bool = False) -> int:
    """``rospy.init_node(name)`` then ``body()``; a bad parameter gives one clear fatal line.

    Args:
        name: default node name (overridden by ``__name:=`` / the launch file).
        body: builds the node and spins; returns when ROS shuts down.
        anonymous: append a random suffix to the name.

    Returns:
        Process exit status: 0, or :data:`EXIT_BAD_PARAMETER` on a
        :class:`~trajectory_tracking.errors.TrackingError` (bad parameter or trajectory).
    """
    rospy.init_node(name, anonymous=anonymous)
    try:
        body()
    except TrackingError as exc:
        rospy.logfatal("%s: %s", rospy.get_name(), exc)
        sys.stderr.flush()
        return EXIT_BAD_PARAMETER
    except rospy.ROSInterruptException:
        pass
    return 0


def all_finite(values: Iterable[float]) -> bool:
    """True when every value is a finite float (no NaN, no Inf)."""
    try:
        return all(math.isfinite(float(v)) for v in values)
    except (TypeError, ValueError):
        return False


def yaw_from_quaternion(q: Quaternion) -> float:
    """Heading (yaw about z) [rad] of a quaternion; NaN when the quaternion is not finite or zero.

    The quaternion need not be normalised; a zero quaternion has no heading.
    """
    x, y, z, w = float(q.x), float(q.y), float(q.z), float(q.w)
    if not all_finite((x, y, z, w)) or (x * x + y * y + z * z + w * w) < 1e-12:
        return math.nan
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quaternion_from_yaw(yaw: float) -> Quaternion:
    """Quaternion of a rotation by ``yaw`` [rad] about z."""
    return Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * yaw), w=math.cos(0.5 * yaw))


def pose_to_xy_yaw(pose: Pose) -> Tuple[float, float, float]:
    """``(x [m], y [m], yaw [rad])`` of a Pose; values may be NaN (check with :func:`all_finite`)."""
    return float(pose.position.x), float(pose.position.y), yaw_from_quaternion(pose.orientation)


def pose_stamped_to_array(msg: PoseStamped) -> Tuple[float, float, float, float]:
    """``(stamp [s], x [m], y [m], yaw [rad])`` of a PoseStamped."""
    x, y, yaw = pose_to_xy_yaw(msg.pose)
    return msg.header.stamp.to_sec(), x, y, yaw


def make_pose_stamped(x: float, y: float, yaw: float, stamp: rospy.Time, frame_id: str,
                      z: float = 0.0) -> PoseStamped:
    """A PoseStamped at ``(x, y, z)`` [m] with heading ``yaw`` [rad] in ``frame_id``."""
    msg = PoseStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.pose.position.x = float(x)
    msg.pose.position.y = float(y)
    msg.pose.position.z = float(z)
    msg.pose.orientation = quaternion_from_yaw(yaw)
    return msg


def twist_to_vw(msg: Twist) -> Tuple[float, float]:
    """``(v [m/s], w [rad/s])`` = ``(linear.x, angular.z)`` of a Twist (may be NaN)."""
    return float(msg.linear.x), float(msg.angular.z)


class LogOnce:
    """Log a warning the first time a condition is seen (and count the occurrences).

    Args:
        message: the text of the warning.
    """

    def __init__(self, message: str) -> None:
        self.message = message
        self.count = 0

    def __call__(self, *args: Any) -> None:
        """Record one occurrence; warn on the first."""
        self.count += 1
        if self.count == 1:
            rospy.logwarn(self.message + " (logged once)", *args)
