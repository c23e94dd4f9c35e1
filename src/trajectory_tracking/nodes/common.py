"""Shared rospy helpers of the nodes: validated parameters, Pose <-> array, finite checks.

Every node reads its parameters through :func:`get_param`, given their declarations in
:mod:`trajectory_tracking.params` (documented in ``config/<node>.yaml``); it validates type and range and
raises :class:`~trajectory_tracking.errors.ParameterError` naming the parameter as the user
writes it (``~rate_hz: must be > 0, got -1``); :func:`run_node` turns that into one
``rospy.logfatal`` line and exit status 2 instead of a traceback.

Strictness: a string where a number is expected is refused (``~k: must be a number, got '2.5'``,
never converted); a topic name that ROS would not accept is refused before any publisher or
subscriber is made (:func:`check_topic_name`); :func:`check_unknown_params`, called by every node at
start, warns about each private parameter that no declaration names, with the closest declared
name (``~pose_timout_s: unknown parameter, ignored; did you mean pose_timeout_s?``); and
:func:`warn_far_from_default` warns about a gain tuned more than :data:`FAR_FROM_DEFAULT` times
away from its default.
"""

from __future__ import annotations

import difflib
import math
import sys
from typing import Any, Callable, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

import rospy
from geometry_msgs.msg import Pose, PoseStamped, Quaternion, Twist

from trajectory_tracking.errors import ParameterError, TrackingError
from trajectory_tracking.params import Param

_MISSING = object()

EXIT_BAD_PARAMETER = 2
"""Exit status of a node stopped by a bad parameter."""

FAR_FROM_DEFAULT = 100.0
"""A gain more than this factor above or below its default is warned about (:func:`warn_far_from_default`)."""

TOPIC_SUFFIXES = ("_topic", "topic_prefix", "_body")
"""Declarations whose name ends with one of these are (parts of) topic names, checked by
:func:`check_topic_name`."""


def is_legal_topic(value: str) -> bool:
    """Whether ``value`` is a topic name ROS accepts (see :func:`check_topic_name`); ``""`` is not."""
    from rosgraph.names import is_legal_name

    body = value[1:] if value.startswith("~") else value
    return bool(body) and is_legal_name(body) and (body == "/" or not body.endswith("/"))


def check_topic_name(shown: str, value: str) -> None:
    """Refuse a topic name that is not a legal ROS graph resource name.

    rospy only warns about such a name and the master's registration then fails in a background
    thread (a FATAL log line, the node staying up, exit status 0); this makes it one clear
    :class:`~trajectory_tracking.errors.ParameterError` at start instead.

    Args:
        shown: the parameter as the user writes it (``~zb_topic``).
        value: the topic name (relative, global or private); ``""`` is left to ``allow_empty``.

    Raises:
        ParameterError: the name has a character or form ROS refuses (a space, ``//``, a leading
            digit in a component, ...).
    """
    if value and not is_legal_topic(value):
        raise ParameterError(f"{shown}: not a legal ROS topic name, got {value!r} (letters, digits, "
                             "'_' and '/' separators; a component starts with a letter)")


def check_unknown_params(declarations: Iterable[Param], allowed: Sequence[str] = ()) -> List[str]:
    """Warn about every private parameter of this node that no declaration names.

    A typo (``pose_timout_s``) would otherwise be ignored without a word and the default used.
    Each unknown name gets one ``rospy.logwarn`` line with the closest declared name
    (:func:`difflib.get_close_matches`). Call it once at the node's start, after ``init_node``.

    Args:
        declarations: the node's declarations (:data:`trajectory_tracking.params.NODES`).
        allowed: further private names the node reads itself.

    Returns:
        The unknown names (without ``~``), sorted.
    """
    known = sorted({d.name for d in declarations} | set(allowed))
    ns = rospy.get_name().rstrip("/") + "/"
    try:
        names = rospy.get_param_names()
    except Exception as exc:  # no master: nothing to check (get_param will say so)
        rospy.logdebug("cannot list the parameters (%s): unknown names not checked", exc)
        return []
    unknown = sorted({n[len(ns):].split("/", 1)[0] for n in names if n.startswith(ns)} - set(known))
    for name in unknown:
        close = difflib.get_close_matches(name, known, n=1, cutoff=0.6)
        hint = f"; did you mean {close[0]}?" if close else f"; known: {', '.join(known)}"
        rospy.logwarn("%s: ~%s: unknown parameter, ignored%s", rospy.get_name(), name, hint)
    return unknown


def warn_far_from_default(values: Mapping[str, Optional[float]], defaults: Mapping[str, Optional[float]],
                          factor: float = FAR_FROM_DEFAULT, what: str = "") -> List[str]:
    """Warn about each value more than ``factor`` times above or below its default.

    Meant for gains (``k``, ``m``: set or tuned by (2.18)): ``m: 1e6`` tunes ``k`` to 5.9e-8,
    legal but almost certainly not meant. A value or default that is ``None``, zero or not finite
    is not compared.

    Args:
        values: name -> value in force.
        defaults: name -> the value the defaults give.
        factor: the admissible ratio, ``> 1``.
        what: appended to the line (e.g. ``"(tuned by (2.18))"``).

    Returns:
        The warned names.
    """
    out = []
    for name, value in values.items():
        ref = defaults.get(name)
        if value is None or ref is None or not (math.isfinite(value) and math.isfinite(ref)):
            continue
        if value == 0.0 or ref == 0.0:
            continue
        ratio = abs(value / ref)
        if ratio > factor or ratio < 1.0 / factor:
            rospy.logwarn("%s: %s = %.3g is %.3g times its default %.3g (more than %g times away)%s",
                          rospy.get_name(), name, value, ratio, ref, factor, " " + what if what else "")
            out.append(name)
    return out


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
    if kind is str and name.lstrip("~").endswith(TOPIC_SUFFIXES):
        check_topic_name(shown, value)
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


def warn_gains(k: Optional[float], m: Optional[float], limits: Any, v_r_max: float,
               margin: float, factor: float = FAR_FROM_DEFAULT) -> List[str]:
    """Warn when the gains in force are more than ``factor`` times from those the defaults give.

    The reference is what (2.18) tunes with neither ``k`` nor ``m`` set, for the same trajectory
    top speed and limits (:func:`trajectory_tracking.control.tune_gains`).

    Args:
        k: gain in force [1/s] (set or tuned).
        m: saturation radius in force [m].
        limits: the robot's limits (``RobotLimits``).
        v_r_max: the trajectory's top speed [m/s].
        margin: ``tune_margin``.
        factor: the admissible ratio.

    Returns:
        The warned names.
    """
    from trajectory_tracking.control import tune_gains

    try:
        k0, m0 = tune_gains(limits, v_r_max, margin=margin)
    except TrackingError:
        return []
    return warn_far_from_default({"k": k, "m": m}, {"k": k0, "m": m0}, factor,
                                 f"(the defaults tune k = {k0:.3g} 1/s, m = {m0:.3g} m by (2.18))")


def run_node(name: str, body: Callable[[], None], anonymous: bool = False,
             declarations: Optional[Iterable[Param]] = None) -> int:
    """``rospy.init_node(name)`` then ``body()``; a bad parameter gives one clear fatal line.

    Any node that cannot start exits non-zero: a bad parameter or trajectory, and also a
    ``ValueError`` or ``rospy.ROSException`` raised while making the node's topics (one fatal
    line, no traceback).

    Args:
        name: default node name (overridden by ``__name:=`` / the launch file).
        body: builds the node and spins; returns when ROS shuts down.
        anonymous: append a random suffix to the name.
        declarations: the node's parameter declarations: unknown private names are warned
            about first (:func:`check_unknown_params`).

    Returns:
        Process exit status: 0, or :data:`EXIT_BAD_PARAMETER` on a
        :class:`~trajectory_tracking.errors.TrackingError` (bad parameter or trajectory) or a
        node that could not be made.
    """
    rospy.init_node(name, anonymous=anonymous)
    try:
        if declarations is not None:
            check_unknown_params(declarations)
        body()
    except TrackingError as exc:
        rospy.logfatal("%s: %s", rospy.get_name(), exc)
        sys.stderr.flush()
        return EXIT_BAD_PARAMETER
    except rospy.ROSInterruptException:
        pass
    except (ValueError, rospy.ROSException) as exc:
        rospy.logfatal("%s: cannot start: %s: %s", rospy.get_name(), type(exc).__name__, exc)
        sys.stderr.flush()
        return EXIT_BAD_PARAMETER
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
