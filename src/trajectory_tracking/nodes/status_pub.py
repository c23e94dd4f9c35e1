"""The executor's two status topics: ``executor/status`` (typed) and ``executor/status_json``.

``executor/status`` is ``trajectory_tracking/TrackingStatus`` (``msg/TrackingStatus.msg``: one
field per quantity, NaN for "not available", counts as uint32), so ``rostopic echo -p``,
rqt_plot and PlotJuggler plot the error, the bound and the transmissions.
``executor/status_json`` is ``std_msgs/String``: the whole status dictionary (what the typed
message leaves out: the rejection reasons, the watchdogs, the constant parameters that
``report`` needs) as strict JSON. Both latched, published together (10 Hz, ``~status_rate_hz``).
The dictionary -> message conversion is :func:`trajectory_tracking.status_fields.fill`.
"""

from __future__ import annotations

import json
from typing import Any, Dict, Mapping, Optional

import rospy
from std_msgs.msg import String

from trajectory_tracking.executor import to_json
from trajectory_tracking.msg import TrackingStatus
from trajectory_tracking.status_fields import fill, to_status

STATUS_TOPIC = "executor/status"
STATUS_JSON_TOPIC = "executor/status_json"


def to_msg(status: Mapping[str, Any], stamp_s: float, frame_id: str = "") -> TrackingStatus:
    """A ``TrackingStatus`` of a status dictionary, stamped ``stamp_s`` (ROS time [s])."""
    msg = fill(TrackingStatus(), status)
    msg.header.stamp = rospy.Time.from_sec(max(0.0, stamp_s))
    msg.header.frame_id = frame_id
    return msg


class StatusPublisher:
    """Publishes a status dictionary on both topics (latched, queue of 2)."""

    def __init__(self) -> None:
        self.pub_typed = rospy.Publisher(STATUS_TOPIC, TrackingStatus, queue_size=2, latch=True)
        self.pub_json = rospy.Publisher(STATUS_JSON_TOPIC, String, queue_size=2, latch=True)

    def publish_status(self, status: Mapping[str, Any], stamp_s: float, frame_id: str = "") -> None:
        """Publish ``status`` (typed and JSON); the typed one stamped ``stamp_s`` [s] in ``frame_id``."""
        self.pub_typed.publish(to_msg(status, stamp_s, frame_id))
        self.pub_json.publish(String(data=to_json(status)))


def decode_status(raw: Any) -> Optional[Dict[str, Any]]:
    """The status dictionary of an ``executor/status`` message received as ``rospy.AnyMsg``.

    A reader subscribed with ``rospy.AnyMsg`` takes both formats: the typed
    ``trajectory_tracking/TrackingStatus`` and, from the bags recorded before it (replayed by
    ``replay.launch``), a ``std_msgs/String`` of JSON.

    Args:
        raw: the ``AnyMsg`` (its ``_connection_header['type']`` and serialized ``_buff``).

    Returns:
        The dictionary (status keys, ``None`` for not available), or ``None`` for another type
        or a message that does not decode.
    """
    kind = (getattr(raw, "_connection_header", None) or {}).get("type")
    try:
        if kind == TrackingStatus._type:
            return to_status(TrackingStatus().deserialize(raw._buff))
        if kind == String._type:
            d = json.loads(String().deserialize(raw._buff).data)
            return d if isinstance(d, dict) else None
    except Exception:  # a truncated or foreign message: no status
        return None
    return None
