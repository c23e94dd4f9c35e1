"""The executor's typed status (``msg/TrackingStatus.msg``) and its status dictionary, both ways.

The executor publishes its status twice: ``executor/status`` (``trajectory_tracking/TrackingStatus``,
one typed field per quantity, so ``rostopic echo -p``, rqt_plot and PlotJuggler plot each
one) and ``executor/status_json`` (``std_msgs/String``, the whole dictionary of
:meth:`trajectory_tracking.executor.Executor.status` and the node's loop figures as JSON).
:data:`FIELDS` says which dictionary key fills which message field; the fields' meanings and
units are documented in ``docs/README_executor.md`` (Status), the ``.msg`` file has the units.

Conversions, pure (the message class is the caller's: genpy's on the ROS graph, ``rosbags``'
when reading a bag):

* :func:`fill` writes a status dictionary into a message object: a missing (``None``) or
  non-finite number becomes NaN ("not available") in a ``float64`` field, 0 in a ``uint32``
  count (a count is never missing; a negative or oversized one is clamped to ``[0, 2**32 − 1]``),
  ``""`` in a string. The estimator's covariance figures (``sigma_x_m``, ``sigma_y_m``,
  ``sigma_theta_rad``, ``cov_xy_m2``) are never NaN: all of them numbers, ``has_covariance``
  is true; else they are 0 and it is false. Likewise the sweep's tube ``tube_m`` and ``has_tube``.
* :func:`to_status` reads a message object back into a dictionary with the status' keys
  (NaN, and a covariance figure without ``has_covariance``, becomes ``None``), so the readers
  (``report``, the planner, the bag replay) treat a typed status and an old bag's JSON status
  alike. A field an older message lacks leaves its key out (the JSON status recorded with it,
  :func:`trajectory_tracking.bagio.status_dicts`, fills it).
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

from trajectory_tracking.controllers import registry

MSG_TYPE = "trajectory_tracking/msg/TrackingStatus"
"""The message's ROS type, ``rosbags``' spelling (ROS 1: ``trajectory_tracking/TrackingStatus``)."""

UINT32_MAX = 2**32 - 1


@dataclass(frozen=True)
class StatusField:
    """One field of ``TrackingStatus.msg``.

    Attributes:
        name: the message field.
        kind: its ROS type: ``string``, ``float64``, ``uint32`` or ``bool``.
        key: the status dictionary's key it comes from (and goes back to).
        present: a ``float64`` that is never NaN: the ``bool`` field saying it is available
            (``""``: NaN when not available). Not available, it is 0 and that field false.
    """

    name: str
    kind: str
    key: str
    present: str = ""


def _f(name: str, key: Optional[str] = None) -> StatusField:
    return StatusField(name, "float64", key or name)


def _u(name: str, key: Optional[str] = None) -> StatusField:
    return StatusField(name, "uint32", key or name)


def _s(name: str) -> StatusField:
    return StatusField(name, "string", name)


def _cov(name: str, key: str) -> StatusField:
    """An estimator's covariance figure: 0 unless ``has_covariance`` (never NaN on the wire)."""
    return StatusField(name, "float64", key, present="has_covariance")


HAS_COVARIANCE_KEY = "estimate_has_covariance"
"""The status key of ``has_covariance``: all of the estimator's covariance figures are numbers."""


FIELDS: Tuple[StatusField, ...] = (
    _s("state"), _s("reason"), _s("controller"), _s("heading_source"),
    _f("t"), _f("t_start", "t_start_ros"), _u("segment"), _f("e_norm"), _f("bound"), _f("e_upper"),
    _f("k"), _f("m"),
    _f("v"), _f("w"), StatusField("saturated", "bool", "saturated"),
    _u("commands"), _u("saturated_commands"), _u("velocity_limit_violations"),
    _u("transmissions", "transmissions_used"), _u("triggers"), _u("requests"),
    _f("next_trigger", "next_trigger_ros"),
    _u("poses_received"), _u("poses_accepted"), _u("rejected_poses"),
    _f("pose_age", "last_pose_age_s"), _f("clock_offset", "clock_offset_s"),
    _u("stale_events"), _u("time_resets"), _u("internal_errors"),
    _f("rate_hz"), _f("rate_achieved_hz", "rate_hz_achieved"),
    _f("period_jitter_p50_ms", "period_jitter_ms_p50"), _f("period_jitter_p99_ms", "period_jitter_ms_p99"),
    _f("period_jitter_max_ms", "period_jitter_ms_max"),
    _f("latency_p50_ms", "latency_ms_p50"), _f("latency_p99_ms", "latency_ms_p99"),
    _f("loop_behind_ms"), _u("loop_resyncs"), _u("loop_dropped_ticks"), _u("pull_ins"),
    _s("estimator"), StatusField("estimator_running", "bool", "estimator_running"),
    StatusField("has_covariance", "bool", HAS_COVARIANCE_KEY),
    _cov("sigma_x_m", "estimate_sigma_x_m"), _cov("sigma_y_m", "estimate_sigma_y_m"),
    _cov("sigma_theta_rad", "estimate_sigma_theta_rad"), _cov("cov_xy_m2", "estimate_cov_xy_m2"),
    _u("estimator_fused"), _u("estimator_rejected_gate"), _u("estimator_too_old"), _u("estimator_dropped"),
    _u("estimator_not_news"),
    StatusField("has_tube", "bool", "has_tube"),
    StatusField("tube_m", "float64", "tube_m", present="has_tube"),
    StatusField("tube_probability", "float64", "tube_probability", present="has_tube"),
)
"""Every field of ``TrackingStatus.msg`` but ``header``, in the file's order."""


def _number(value: Any) -> float:
    """A finite float, else NaN (``None``, a bool, a string, NaN, Inf: not available)."""
    if isinstance(value, bool) or value is None:
        return math.nan
    try:
        x = float(value)
    except (TypeError, ValueError):
        return math.nan
    return x if math.isfinite(x) else math.nan


def _count(value: Any) -> int:
    """A count in ``[0, 2**32 − 1]`` (``None`` or not a number: 0)."""
    x = _number(value)
    if math.isnan(x):
        return 0
    return int(min(max(x, 0.0), float(UINT32_MAX)))


def message_values(status: Mapping[str, Any]) -> Dict[str, Any]:
    """The message's field values for a status dictionary (see the module docstring).

    ``e_upper`` is the ``bound`` for a controller that triggers its measurements (the bound in
    force there is (4.14)), NaN otherwise, unless the dictionary has its own ``e_upper``;
    ``reason`` falls back on ``error`` (the error state's message).

    Args:
        status: :meth:`trajectory_tracking.executor.Executor.status` and the node's keys.

    Returns:
        Field name -> value (``str``, ``float``, ``int`` or ``bool``).
    """
    src = dict(status)
    if src.get("e_upper") is None and registry.triggers(str(src.get("controller") or "")):
        src["e_upper"] = src.get("bound")
    if not src.get("reason") and src.get("error"):
        src["reason"] = src["error"]
    for flag in sorted({f.present for f in FIELDS if f.present}):  # has_covariance, has_tube
        keys = [f.key for f in FIELDS if f.present == flag]
        ok = all(not math.isnan(_number(src.get(k))) for k in keys)
        src[next(f.key for f in FIELDS if f.name == flag)] = ok
        if not ok:
            src.update({k: 0.0 for k in keys})
    out: Dict[str, Any] = {}
    for f in FIELDS:
        v = src.get(f.key)
        if f.kind == "string":
            out[f.name] = "" if v is None else str(v)
        elif f.kind == "float64":
            out[f.name] = _number(v)
        elif f.kind == "uint32":
            out[f.name] = _count(v)
        else:
            out[f.name] = False if v is None or (isinstance(v, float) and math.isnan(v)) else bool(v)
    return out


def fill(msg: Any, status: Mapping[str, Any]) -> Any:
    """Write a status dictionary into a ``TrackingStatus`` object (its ``header`` untouched).

    Args:
        msg: a message object with the fields of :data:`FIELDS` (genpy's class, ``rosbags``',
            or any attribute holder).
        status: the status dictionary.

    Returns:
        ``msg``.
    """
    for name, value in message_values(status).items():
        setattr(msg, name, value)
    return msg


def to_status(msg: Any) -> Dict[str, Any]:
    """A ``TrackingStatus`` object as a status dictionary (the status' keys; NaN -> ``None``).

    Also ``e_upper``, an old message's ``mode`` (a status from before ``controller``: the reader,
    :func:`trajectory_tracking.bagio.status_dicts`, maps it) and, when the message has a header,
    ``ros_time`` (its stamp [s]).

    Args:
        msg: a message object (genpy, ``rosbags``, or an attribute holder).

    Returns:
        Key -> value, JSON-able (no NaN).
    """
    out: Dict[str, Any] = {}
    for f in FIELDS:
        if not hasattr(msg, f.name):  # an older message: the key is left to the JSON status
            continue
        v = getattr(msg, f.name)
        if f.kind == "float64":
            x = _number(v)
            out[f.key] = None if math.isnan(x) or (f.present and not getattr(msg, f.present, False)) else x
        elif f.kind == "uint32":
            out[f.key] = _count(v)
        elif f.kind == "bool":
            out[f.key] = bool(v)
        else:
            out[f.key] = "" if v is None else str(v)
    old_mode = getattr(msg, "mode", None)
    if isinstance(old_mode, str) and not out.get("controller"):
        out["mode"] = old_mode
    header = getattr(msg, "header", None)
    stamp = getattr(header, "stamp", None)
    if stamp is not None:
        sec = getattr(stamp, "sec", getattr(stamp, "secs", None))
        nsec = getattr(stamp, "nanosec", getattr(stamp, "nsecs", None))
        if sec is not None and nsec is not None:
            out["ros_time"] = float(sec) + float(nsec) * 1e-9
    return out


# ---------------------------------------------------------------------------- the .msg file
_FIELD_LINE = re.compile(r"^\s*([A-Za-z][\w/]*(?:\[\d*\])?)\s+([A-Za-z]\w*)\s*(?:#.*)?$")


def parse_msg(text: str) -> List[Tuple[str, str]]:
    """The fields of a ``.msg`` text, in order: ``(type, name)`` (comments and constants skipped)."""
    out: List[Tuple[str, str]] = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line or "=" in line:
            continue
        m = _FIELD_LINE.match(line)
        if m:
            out.append((m.group(1), m.group(2)))
    return out


def msg_search_paths() -> Sequence[Path]:
    """Where ``TrackingStatus.msg`` may be, in order.

    The repository's (and a catkin workspace's linked) ``msg/`` next to ``src/``, then
    ``share/trajectory_tracking/msg`` of each ``CMAKE_PREFIX_PATH`` entry (an install space),
    then ``trajectory_tracking/msg`` of each ``ROS_PACKAGE_PATH`` entry.
    """
    here = Path(__file__).resolve()
    paths = [here.parents[2] / "msg" / "TrackingStatus.msg"]
    for prefix in os.environ.get("CMAKE_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            paths.append(Path(prefix) / "share" / "trajectory_tracking" / "msg" / "TrackingStatus.msg")
    for root in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep):
        if root:
            paths.append(Path(root) / "trajectory_tracking" / "msg" / "TrackingStatus.msg")
    return paths


def msg_definition() -> Optional[str]:
    """The text of ``TrackingStatus.msg`` (first of :func:`msg_search_paths`), ``None`` if not found."""
    for p in msg_search_paths():
        if p.is_file():
            return p.read_text(encoding="utf-8")
    return None
