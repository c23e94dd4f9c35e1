"""The bags' common ground, without ROS (callers import :mod:`trajectory_tracking.bagio`).

Topic names, the :class:`BagError` family, ``rosbags``' ROS 1 type store, and what a bag read
gives (:class:`TopicData`, :class:`BagData`).
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Union

import numpy as np

from . import status_fields
from .errors import TrackingError

PathLike = Union[str, "os.PathLike[str]"]


# ---------------------------------------------------------------------------- topic names
#: Topics of the project's graph (docs/DESIGN.md), as recorded (absolute names).
CMD_VEL = "/cmd_vel"
ODOM = "/odom"
RAW_ZB = "/vrpn_client_node/zb/pose"
RAW_ZC = "/vrpn_client_node/zc/pose"
DELIVERED_ZB = "/link/zb/pose"
DELIVERED_ZC = "/link/zc/pose"
REFERENCE = "/executor/reference"
STATUS = "/executor/status"
STATUS_JSON = "/executor/status_json"
RUN_CONTROL = "/executor/run_control"
"""The executor's accepted stop/pause/resume/start calls and tuning changes (``run_control.EVENTS``)."""
TUNING_UPDATES = "/executor/tuning/parameter_updates"
"""The live tuning server's configuration, the values in force (dynamic_reconfigure/Config, no stamp)."""
TICK = "/executor/tick"
"""The executor's clock reading of every command (std_msgs/Header, published right after its ``cmd_vel``)."""
TRANSMISSIONS = "/link/transmissions"
REQUEST = "/link/request"

#: Every topic ``record.launch`` records (``odom`` only exists in simulation).
RECORDED_TOPICS = (
    CMD_VEL,
    RAW_ZB,
    RAW_ZC,
    DELIVERED_ZB,
    DELIVERED_ZC,
    REFERENCE,
    STATUS,
    STATUS_JSON,
    RUN_CONTROL,
    TICK,
    TRANSMISSIONS,
    REQUEST,
    ODOM,
)


class BagError(TrackingError):
    """A bag cannot be used; the message names the file (and topic, message) and what is wrong."""


class BagUnreadableError(BagError):
    """The file is missing, not a ROS 1 bag, truncated, or a message does not deserialize."""


class BagTopicMissingError(BagError, KeyError):
    """A required topic is not in the bag, or has no message."""

    def __str__(self) -> str:
        """The message itself (KeyError would quote it)."""
        return str(self.args[0]) if self.args else ""


class BagDataError(BagError, ValueError):
    """A message carries NaN or Inf in a numeric field."""


def normalize_topic(topic: str) -> str:
    """Absolute topic name: ``"cmd_vel"`` -> ``"/cmd_vel"``."""
    return topic if topic.startswith("/") else "/" + topic


# ---------------------------------------------------------------------------- rosbags
#: Oldest 0.9 release with the ROS 1 type store (Python 3.8/3.9 get 0.9.x, Python >= 3.10 0.10+).
MIN_ROSBAGS_09 = "0.9.20"


class _Rosbags:
    """``rosbags``' bag reader and writer and its ROS 1 Noetic type store."""

    def __init__(self) -> None:
        try:
            from rosbags.rosbag1 import Reader, Writer
        except ImportError as exc:  # pragma: no cover - depends on the installation
            raise BagError(
                f"the 'rosbags' library is not installed (pip install -r requirements.txt): {exc}"
            ) from None
        try:
            from rosbags.typesys import Stores, get_typestore
        except ImportError:
            raise BagError(
                f"rosbags {_rosbags_version()} has no ROS 1 type store: it needs rosbags >= "
                f"{MIN_ROSBAGS_09} (pip install -U -r requirements.txt)"
            ) from None
        self.Reader = Reader
        self.Writer = Writer
        self.typestore: Any = get_typestore(Stores.ROS1_NOETIC)
        self.status_md5: Optional[str] = None  # of msg/TrackingStatus.msg, when found
        text = status_fields.msg_definition()
        if text is not None:
            self.status_md5 = register_msg(self.typestore, text, status_fields.MSG_TYPE)
        self.types: Dict[str, Any] = self.typestore.types
        self._by_definition: Dict[str, Any] = {}

    def typestore_for(self, msgtype: str, digest: str, msgdef: Any) -> Any:
        """The type store that deserializes a connection of ``msgtype``.

        The shared one, or, for a ``TrackingStatus`` whose MD5 differs from
        ``msg/TrackingStatus.msg``'s (another version, or the file not found), one built from
        the connection's own definition ``msgdef``.
        """
        if msgtype != status_fields.MSG_TYPE or digest == self.status_md5:
            return self.typestore
        if digest not in self._by_definition:
            from rosbags.typesys import Stores, get_typestore

            store = get_typestore(Stores.ROS1_NOETIC)
            register_msg(store, str(getattr(msgdef, "data", msgdef)), msgtype)
            self._by_definition[digest] = store
        return self._by_definition[digest]


def register_msg(typestore: Any, text: str, msgtype: str) -> str:
    """Register a ``.msg`` definition in ``rosbags``' ``typestore``; returns its ROS 1 MD5 sum.

    ``text`` may be a bag connection's definition: its ``MSG:`` parts (the dependencies, here
    ``std_msgs/Header``, already in the Noetic store) are left out.
    """
    from rosbags.typesys import get_types_from_msg

    own = text.partition("\n" + "=" * 80 + "\n")[0]
    typestore.register(get_types_from_msg(own, msgtype))
    return str(typestore.generate_msgdef(msgtype)[1])


def _rosbags_version() -> str:
    try:
        from importlib.metadata import version

        return version("rosbags")
    except Exception:  # pragma: no cover - metadata missing
        return "(unknown version)"


@functools.lru_cache(maxsize=None)
def _serde() -> _Rosbags:
    return _Rosbags()


# ---------------------------------------------------------------------------- topic data
@dataclass
class TopicData:
    """One topic of a bag as arrays, in bag order.

    Attributes:
        topic: absolute topic name.
        msgtype: ROS 1 type, ``pkg/msg/Name`` (``rosbags``' spelling).
        t: bag (receive) time of each message [s], shape (N,).
        stamp: ``header.stamp`` [s], shape (N,), for stamped types, else ``None``.
        fields: numeric per-message values by name, each shape (N,): ``x``, ``y``, ``z``,
            ``yaw`` [rad] (poses, points, odometry), ``v``, ``w`` (twists: ``linear.x``,
            ``angular.z``; odometry: its twist), ``data`` (``UInt32``), ``seq`` (``Header``).
        text: string payloads (``std_msgs/String``), else empty.
        frame_id: ``header.frame_id`` of the first message of stamped types, else ``""``.
        records: ``trajectory_tracking/TrackingStatus``: each message as a status dictionary
            (:func:`trajectory_tracking.status_fields.to_status`); ``dynamic_reconfigure/Config``:
            each as ``name -> value`` (``bag_read.config_values``); else empty.
    """

    topic: str
    msgtype: str
    t: np.ndarray
    stamp: Optional[np.ndarray] = None
    fields: Dict[str, np.ndarray] = field(default_factory=dict)
    text: List[str] = field(default_factory=list)
    frame_id: str = ""
    records: List[Dict[str, Any]] = field(default_factory=list)

    def __len__(self) -> int:
        """Number of messages."""
        return int(self.t.shape[0])

    def __getitem__(self, name: str) -> np.ndarray:
        """A field by name; ``"t"`` and ``"stamp"`` work too."""
        if name == "t":
            return self.t
        if name == "stamp" and self.stamp is not None:
            return self.stamp
        try:
            return self.fields[name]
        except KeyError:
            raise KeyError(
                f"{self.topic} ({self.msgtype}) has no field {name!r}; it has {sorted(self.fields)}"
            ) from None

    @property
    def time(self) -> np.ndarray:
        """``header.stamp`` when the type has one, else the bag time [s]."""
        return self.stamp if self.stamp is not None else self.t

    def xy(self) -> np.ndarray:
        """Positions ``(N, 2)`` of a pose, point or odometry topic [m]."""
        return np.stack([self["x"], self["y"]], axis=-1)


@dataclass
class BagData:
    """What :func:`read_bag` read.

    Attributes:
        path: the file.
        start: bag start time [s] (first message's bag time), 0 for an empty bag.
        end: bag end time [s].
        types: every topic of the bag (read or not) -> its type.
        counts: every topic of the bag -> number of messages.
        data: the topics read -> their arrays.
        dropped: topics -> number of messages dropped for NaN (``nan="drop"``).
    """

    path: str
    start: float
    end: float
    types: Dict[str, str]
    counts: Dict[str, int]
    data: Dict[str, TopicData]
    dropped: Dict[str, int] = field(default_factory=dict)

    def has(self, topic: str) -> bool:
        """The topic was read and has at least one message."""
        d = self.data.get(normalize_topic(topic))
        return d is not None and len(d) > 0

    def get(self, topic: str) -> Optional[TopicData]:
        """The topic's data, or ``None`` when absent or empty."""
        return self.data[normalize_topic(topic)] if self.has(topic) else None

    def require(self, topic: str, why: str = "") -> TopicData:
        """The topic's data.

        Raises:
            BagTopicMissingError: absent or empty; the message lists the bag's topics.
        """
        d = self.get(topic)
        if d is None:
            raise BagTopicMissingError(_missing_message(self.path, normalize_topic(topic), self.counts, why))
        return d

    def __getitem__(self, topic: str) -> TopicData:
        """Same as :meth:`require`."""
        return self.require(topic)

    @property
    def duration(self) -> float:
        """``end - start`` [s]."""
        return self.end - self.start


def _missing_message(path: str, topic: str, counts: Dict[str, int], why: str) -> str:
    have = ", ".join(f"{k} ({n})" for k, n in sorted(counts.items())) or "none"
    state = "has no message on" if topic in counts else "has no topic"
    reason = f" ({why})" if why else ""
    return f"{path}: bag {state} {topic}{reason}; its topics: {have}"

