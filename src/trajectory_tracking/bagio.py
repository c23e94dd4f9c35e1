"""Reading and writing ROS 1 bags without ROS: the ``rosbags`` library only (no rospy, no rosbag).

Reading (:func:`read_bag`) turns each topic of a bag into numpy arrays (:class:`TopicData`):
the bag (receive) time ``t`` of every message, its ``header.stamp`` when the type has one, and
per-type fields (``x``, ``y``, ``yaw`` for poses, ``v``, ``w`` for twists, ...). Errors are
:class:`BagError` subclasses with a message naming the file, the topic and the message:

* :class:`BagUnreadableError`: not a bag, truncated, unindexed, or a message that does not
  deserialize;
* :class:`BagTopicMissingError`: a topic the caller requires is not in the bag (or has no
  message);
* :class:`BagDataError`: a message carries NaN or Inf in a numeric field (by default; see
  ``nan`` of :func:`read_bag`).

Writing (:class:`BagWriter`) uses ``rosbags.rosbag1.Writer``; it is what the hardware-CSV
converter and the tests' synthetic bags use.

The executor's typed status, ``trajectory_tracking/TrackingStatus`` (``/executor/status``), is
registered in the type store from ``msg/TrackingStatus.msg``
(:func:`trajectory_tracking.status_fields.msg_definition`; without the file, or for a bag
recorded with another version of it, from the definition the bag carries). Its numeric
fields go to :attr:`TopicData.fields` (NaN there means "not available", never an error) and
each message as a status dictionary to :attr:`TopicData.records`. Bags recorded before it
have a ``std_msgs/String`` of JSON on ``/executor/status``: their text is in
:attr:`TopicData.text`, as for any ``String``.

Everything ROS 1 specific comes from ``rosbags``' ROS 1 Noetic type store
(``get_typestore(Stores.ROS1_NOETIC)``): messages are its classes, serialized with
``serialize_ros1`` and read with ``deserialize_ros1``; a connection's definition and MD5 sum
are its ``generate_msgdef`` (what ``rosbag record`` writes, so ``rosbag play``, ``rostopic
echo`` and ROS's ``rosbag`` Python API accept the files).

Compatibility: every ``rosbags`` >= 0.10 (Python >= 3.10) has that type store, and so does the
0.9 line (the last for Python 3.8/3.9) from 0.9.20 on. What 0.9 lacks, the only difference
handled here: a reader's ``Connection.msgdef`` is the definition text itself, not a
``MessageDefinition`` with ``.data`` (:func:`rewrite_bag` takes either). Releases before
0.9.20 have no type store (ROS 2 types only, no ``Header.seq``, no ROS 1 serializer before
0.9.16); they are refused with a :class:`BagError` saying to upgrade.
"""

from __future__ import annotations

import bisect
import contextlib
import functools
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Dict, Iterable, Iterator, List, Optional, Sequence, Tuple, Union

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
"""The executor's accepted stop/pause/resume/start calls (std_msgs/Header; ``run_control.EVENTS``)."""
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
            (:func:`trajectory_tracking.status_fields.to_status`), else empty.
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


# ---------------------------------------------------------------------------- extraction
def _stamp(msg: Any) -> float:
    s = msg.header.stamp if hasattr(msg, "header") else msg.stamp  # std_msgs/Header itself
    return float(s.sec) + 1e-9 * float(s.nanosec)


def _yaw(q: Any) -> float:
    """Heading of a quaternion (rotation about z) [rad]."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def _pose_fields(p: Any) -> Dict[str, float]:
    o = p.orientation
    return {
        "x": p.position.x,
        "y": p.position.y,
        "z": p.position.z,
        "yaw": _yaw(o),
        "qx": o.x,
        "qy": o.y,
        "qz": o.z,
        "qw": o.w,
    }


def _twist_fields(tw: Any) -> Dict[str, float]:
    return {
        "v": tw.linear.x,
        "w": tw.angular.z,
        "vy": tw.linear.y,
        "vz": tw.linear.z,
        "wx": tw.angular.x,
        "wy": tw.angular.y,
    }


#: type -> (has header, function message -> numeric fields)
_EXTRACT: Dict[str, Tuple[bool, Callable[[Any], Dict[str, float]]]] = {
    "geometry_msgs/msg/PoseStamped": (True, lambda m: _pose_fields(m.pose)),
    "geometry_msgs/msg/Twist": (False, _twist_fields),
    "geometry_msgs/msg/TwistStamped": (True, lambda m: _twist_fields(m.twist)),
    "geometry_msgs/msg/PointStamped": (True, lambda m: {"x": m.point.x, "y": m.point.y, "z": m.point.z}),
    "nav_msgs/msg/Odometry": (True, lambda m: {**_pose_fields(m.pose.pose), **_twist_fields(m.twist.twist)}),
    "std_msgs/msg/UInt32": (False, lambda m: {"data": float(m.data)}),
    "std_msgs/msg/Float64": (False, lambda m: {"data": float(m.data)}),
    "std_msgs/msg/Header": (True, lambda m: {"seq": float(m.seq)}),
    "std_msgs/msg/String": (False, lambda m: {}),
    status_fields.MSG_TYPE: (True, lambda m: {
        f.name: float(getattr(m, f.name, math.nan)) for f in status_fields.FIELDS if f.kind != "string"}),
}

#: Types whose NaN fields mean "not available" (never dropped nor an error, whatever ``nan``).
_NAN_ALLOWED = frozenset({status_fields.MSG_TYPE})


def _open_reader(path: str) -> Any:
    serde = _serde()
    p = Path(path)
    if not p.exists():
        raise BagUnreadableError(f"{path}: no such file")
    if not p.is_file():
        raise BagUnreadableError(f"{path}: not a file")
    reader = serde.Reader(p)
    try:
        reader.open()
    except Exception as exc:  # rosbags raises ReaderError, but also struct/OSError on garbage
        hint = ""
        if path.endswith(".active") or "index" in str(exc).lower():
            hint = f"; an interrupted recording, not indexed: `rosbag reindex {path}` first"
        why = f"{type(exc).__name__}: {exc}"
        raise BagUnreadableError(f"{path}: not a readable ROS 1 bag ({why}){hint}") from None
    return reader


REINDEX_TIMEOUT_S = 600.0
"""Longest ``rosbag reindex`` of :func:`reindexed_copy` [s]."""


def is_unindexed(path: PathLike) -> bool:
    """Whether ``path`` is a ROS 1 bag without its index: an interrupted recording (``.bag.active``).

    ``rosbag record`` writes the index when it closes the bag; a recorder killed (SIGKILL, a
    crash, power) leaves ``NAME.bag.active`` without it, and everything but its last unwritten
    chunk (``--chunksize``, see ``launch/record.launch``) can be recovered by ``rosbag reindex``.
    """
    p = Path(path)
    if not p.is_file():
        return False
    reader = _serde().Reader(p)
    try:
        reader.open()
    except Exception as exc:
        why = str(exc).lower()
        return "not indexed" in why or (p.name.endswith(".active") and "index" in why)
    reader.close()
    return False


def reindexed_copy(path: PathLike, workdir: PathLike) -> Path:
    """Copy the unindexed bag ``path`` into ``workdir`` and ``rosbag reindex`` the copy.

    The original is left as it is. Needs ROS 1's ``rosbag`` command (``rosbags``, the library
    the rest of this module uses, reads only indexed bags).

    Args:
        path: the unindexed bag (e.g. ``run_....bag.active``).
        workdir: an existing directory for the copy (a temporary one).

    Returns:
        The reindexed copy.

    Raises:
        BagUnreadableError: ``rosbag`` is not available or failed, naming the command to run.
    """
    import shutil
    import subprocess

    src = Path(path)
    how = (f"reindex it with `rosbag reindex {src}` (ROS 1; it keeps the original as *.orig.active),"
           " then report it")
    exe = shutil.which("rosbag")
    if exe is None:
        raise BagUnreadableError(f"{src}: an interrupted recording, not indexed (no `rosbag` here to"
                                 f" reindex a copy): {how}")
    dst = Path(workdir) / (src.name if src.name.endswith((".bag", ".active")) else src.name + ".bag")
    shutil.copyfile(src, dst)
    try:
        done = subprocess.run([exe, "reindex", str(dst)], capture_output=True, text=True,
                              timeout=REINDEX_TIMEOUT_S, check=False)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise BagUnreadableError(f"{src}: `rosbag reindex` of a copy failed ({exc}): {how}") from None
    if done.returncode != 0:
        last = (done.stderr or done.stdout).strip().splitlines()[-1:] or ["no output"]
        raise BagUnreadableError(f"{src}: `rosbag reindex` of a copy failed ({last[0]}): {how}")
    return dst


@contextlib.contextmanager
def _bag_errors(path: PathLike, action: str, *closing: Any) -> Iterator[None]:
    """Errors of a block that reads (or copies) a bag, and its clean-up.

    A :class:`BagError` passes, anything else (rosbags' own errors, a truncated message) becomes
    :class:`BagUnreadableError` naming the bag and ``action``; ``closing`` (the reader, the
    writer) are closed at the end in any case.
    """
    try:
        yield
    except BagError:
        raise
    except Exception as exc:
        raise BagUnreadableError(f"{path}: cannot {action} the bag ({type(exc).__name__}: {exc})") from None
    finally:
        for c in closing:
            c.close()


def bag_topics(path: PathLike) -> Dict[str, Tuple[str, int]]:
    """Topics of a bag without reading the messages: topic -> (type, message count).

    Raises:
        BagUnreadableError: see :func:`read_bag`.
    """
    spath = os.fspath(path)
    reader = _open_reader(spath)
    try:
        return {normalize_topic(k): (v.msgtype or "", int(v.msgcount)) for k, v in reader.topics.items()}
    finally:
        reader.close()


def read_bag(
    path: PathLike,
    topics: Optional[Iterable[str]] = None,
    required: Sequence[str] = (),
    nan: str = "error",
) -> BagData:
    """Read a ROS 1 bag into numpy arrays per topic, with ``rosbags`` only.

    Args:
        path: the ``.bag`` file.
        topics: topics to read (absolute or relative names); ``None`` reads every topic.
            Topics of an unknown type get their times only.
        required: topics that must be present with at least one message.
        nan: what to do with a message whose numeric fields contain NaN or Inf:
            ``"error"`` raises :class:`BagDataError`, ``"drop"`` skips the message (counted in
            :attr:`BagData.dropped`), ``"keep"`` keeps it.

    Returns:
        The bag's arrays.

    Raises:
        BagUnreadableError: missing file, not a bag, or a message that does not deserialize.
        BagTopicMissingError: a ``required`` topic is absent or empty.
        BagDataError: a NaN/Inf message with ``nan="error"``.
        ValueError: ``nan`` is not one of the three words.
    """
    if nan not in ("error", "drop", "keep"):
        raise ValueError(f"nan: must be 'error', 'drop' or 'keep', got {nan!r}")
    spath = os.fspath(path)
    serde = _serde()
    reader = _open_reader(spath)
    with _bag_errors(spath, "read", reader):
        types: Dict[str, str] = {}
        counts: Dict[str, int] = {}
        for conn in reader.connections:
            name = normalize_topic(conn.topic)
            types[name] = conn.msgtype
            counts.setdefault(name, 0)
        for name, info in reader.topics.items():
            counts[normalize_topic(name)] = int(info.msgcount)
        wanted = None if topics is None else {normalize_topic(t) for t in topics}
        for req in required:
            r = normalize_topic(req)
            if counts.get(r, 0) == 0:
                raise BagTopicMissingError(_missing_message(spath, r, counts, "required"))
        conns = [c for c in reader.connections if wanted is None or normalize_topic(c.topic) in wanted]
        acc: Dict[str, Dict[str, Any]] = {}
        dropped: Dict[str, int] = {}
        start = reader.start_time * 1e-9 if counts and sum(counts.values()) else 0.0
        end = (reader.end_time - 1) * 1e-9 if counts and sum(counts.values()) else 0.0
        if conns:
            for conn, ts, raw in reader.messages(connections=conns):
                name = normalize_topic(conn.topic)
                a = acc.setdefault(
                    name, {"t": [], "stamp": [], "fields": {}, "text": [], "records": [], "frame_id": None,
                           "index": 0}
                )
                index = a["index"]
                a["index"] += 1
                spec = _EXTRACT.get(conn.msgtype)
                if spec is None:
                    a["t"].append(ts * 1e-9)
                    continue
                try:
                    store = serde.typestore_for(conn.msgtype, conn.digest, conn.msgdef)
                    msg = store.deserialize_ros1(raw, conn.msgtype)
                except Exception as exc:
                    raise BagUnreadableError(
                        f"{spath}: topic {name}: message {index} (t={ts * 1e-9:.3f} s) does not deserialize "
                        f"as {conn.msgtype} ({type(exc).__name__}: {exc})"
                    ) from None
                has_header, extract = spec
                values = {k: float(v) for k, v in extract(msg).items()}
                stamp = _stamp(msg) if has_header else None
                bad = [k for k, v in values.items() if not math.isfinite(v)]
                if stamp is not None and not math.isfinite(stamp):
                    bad.append("header.stamp")
                if bad and nan != "keep" and conn.msgtype not in _NAN_ALLOWED:
                    if nan == "error":
                        vals = ", ".join(f"{k}={values.get(k, stamp)}" for k in bad)
                        raise BagDataError(
                            f"{spath}: topic {name}: message {index} (t={ts * 1e-9:.3f} s) has non-finite "
                            f"values: {vals}"
                        )
                    dropped[name] = dropped.get(name, 0) + 1
                    continue
                a["t"].append(ts * 1e-9)
                if stamp is not None:
                    a["stamp"].append(stamp)
                    if a["frame_id"] is None:
                        a["frame_id"] = str(getattr(msg, "header", msg).frame_id)
                for k, v in values.items():
                    a["fields"].setdefault(k, []).append(v)
                if conn.msgtype == "std_msgs/msg/String":
                    a["text"].append(str(msg.data))
                elif conn.msgtype == status_fields.MSG_TYPE:
                    a["records"].append(status_fields.to_status(msg))
    data: Dict[str, TopicData] = {}
    for name, a in acc.items():
        has_header = _EXTRACT.get(types[name], (False, None))[0]
        data[name] = TopicData(
            topic=name,
            msgtype=types[name],
            t=np.asarray(a["t"], dtype=float),
            stamp=np.asarray(a["stamp"], dtype=float) if has_header else None,
            fields={k: np.asarray(v, dtype=float) for k, v in a["fields"].items()},
            text=list(a["text"]),
            frame_id=a["frame_id"] or "",
            records=list(a["records"]),
        )
    for name in wanted or set(types):
        if name in types and name not in data:
            has_header = _EXTRACT.get(types[name], (False, None))[0]
            data[name] = TopicData(
                topic=name, msgtype=types[name], t=np.zeros(0), stamp=np.zeros(0) if has_header else None
            )
    for req in required:
        r = normalize_topic(req)
        if r not in data or len(data[r]) == 0:
            raise BagTopicMissingError(
                _missing_message(
                    spath, r, {k: len(v) for k, v in data.items()}, "required; every message was dropped"
                )
            )
    return BagData(path=spath, start=start, end=end, types=types, counts=counts, data=data, dropped=dropped)


# ---------------------------------------------------------------------------- the status
STATUS_JSON_MATCH_S = 0.05
"""A typed status and the ``status_json`` of the same publication are at most this far apart
in bag time (published one right after the other, at 10 Hz) [s]."""


def status_dicts(bag: BagData) -> Tuple[np.ndarray, List[Dict[str, Any]]]:
    """The executor's status dictionaries of a bag and their bag times [s], whatever its format.

    A bag with the typed status (``trajectory_tracking/TrackingStatus`` on ``/executor/status``):
    each message as a dictionary (:func:`trajectory_tracking.status_fields.to_status`) over the
    ``/executor/status_json`` dictionary published with it (the parameters and counters the
    typed message leaves out; typed values win unless not available). An old bag
    (``std_msgs/String`` of JSON on ``/executor/status``): its JSON dictionaries. Neither: empty.

    A status recorded before the ``controller`` field (it had ``mode``: ``closed_loop``,
    ``intermittent``, ``open_loop``) gets the ``controller`` that mode ran, here and only here
    (:func:`trajectory_tracking.controllers.registry.controller_of_old_mode`).

    Args:
        bag: from :func:`read_bag` with ``/executor/status`` (and ``/executor/status_json``).
    """
    st = bag.get(STATUS)
    js_t, js = _json_dicts(bag.get(STATUS_JSON))
    if st is not None and st.records:
        times = js_t.tolist()
        out: List[Dict[str, Any]] = []
        for t, rec in zip(st.t, st.records):
            i = bisect.bisect_right(times, float(t) + STATUS_JSON_MATCH_S) - 1
            base = js[i] if i >= 0 else (js[0] if js else {})
            out.append({**base, **{k: v for k, v in rec.items() if v is not None or k not in base}})
        return np.asarray(st.t, dtype=float), _with_controller(out)
    if st is not None and st.text:
        t, dicts = _json_dicts(st)
        return t, _with_controller(dicts)
    return js_t, _with_controller(js)


def _with_controller(dicts: List[Dict[str, Any]]) -> List[Dict[str, Any]]:
    """Each status with its ``controller``: an old status' ``mode`` mapped (in place)."""
    from trajectory_tracking.controllers import registry

    for d in dicts:
        if not d.get("controller") and isinstance(d.get("mode"), str):
            d["controller"] = registry.controller_of_old_mode(d["mode"]) or d["mode"]
    return dicts


def _json_dicts(st: Optional[TopicData]) -> Tuple[np.ndarray, List[Dict[str, Any]]]:
    """The JSON dictionaries of a ``std_msgs/String`` topic and their bag times (others skipped)."""
    if st is None:
        return np.zeros(0), []
    out: List[Dict[str, Any]] = []
    times: List[float] = []
    for t, text in zip(st.t, st.text):
        try:
            d = json.loads(text)
        except ValueError:
            continue
        if isinstance(d, dict):
            out.append(d)
            times.append(float(t))
    return np.asarray(times, dtype=float), out


# ---------------------------------------------------------------------------- writing
def ros1_msgdef(msgtype: str) -> Tuple[str, str]:
    """ROS 1 connection definition and MD5 of a type, from ``rosbags``' Noetic type store.

    Args:
        msgtype: ``pkg/msg/Name`` or ``pkg/Name``.

    Returns:
        ``(definition text with its MSG: dependencies, md5sum)``, as ``rosbag record`` writes them.
    """
    name = msgtype if "/msg/" in msgtype else msgtype.replace("/", "/msg/", 1)
    try:
        return _serde().typestore.generate_msgdef(name)
    except Exception as exc:  # rosbags' TypesysError: not a Noetic type
        raise BagError(f"no ROS 1 definition for {msgtype} ({exc})") from None


def _ns(t: float) -> int:
    return round(t * 1e9)


class BagWriter:
    """Write a ROS 1 bag with ``rosbags.rosbag1.Writer`` and its ROS 1 Noetic type store.

    Messages are the type store's classes, serialized with its ``serialize_ros1``; connections
    get its definitions and MD5 sums. Use as a context manager; every ``write_*`` takes the
    bag time ``t`` [s] (>= 0) and, for stamped types, ``stamp`` [s] (default ``t``, finite and
    >= 0)::

        with BagWriter("run.bag") as w:
            w.write_pose("/vrpn_client_node/zb/pose", 0.1, x=0.0, y=0.0, yaw=0.0)

    Args:
        path: the file to create.
        overwrite: replace an existing file (``rosbags`` refuses to by default).
    """

    def __init__(self, path: PathLike, overwrite: bool = False) -> None:
        self._rb = _serde()  # first: an unusable rosbags leaves the file alone
        self.path = Path(os.fspath(path))
        if self.path.exists():
            if not overwrite:
                raise BagError(f"{self.path}: exists (pass overwrite=True to replace it)")
            self.path.unlink()
        self._writer: Any = self._rb.Writer(self.path)
        self._conns: Dict[str, Tuple[str, Any]] = {}
        self._seq: Dict[str, int] = {}

    def __enter__(self) -> BagWriter:
        self._writer.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def open(self) -> BagWriter:
        """Open the file (what ``with`` does)."""
        return self.__enter__()

    def close(self) -> None:
        """Finish the file (index, chunk info)."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None

    # -- helpers
    def _conn(self, topic: str, msgtype: str, latching: bool) -> Any:
        if topic in self._conns:
            have, conn = self._conns[topic]
            if have != msgtype:
                raise BagError(f"{self.path}: topic {topic} already has type {have}, not {msgtype}")
            return conn
        kwargs: Dict[str, Any] = {"latching": 1} if latching else {}
        conn = self._writer.add_connection(topic, msgtype, typestore=self._rb.typestore, **kwargs)
        self._conns[topic] = (msgtype, conn)
        return conn

    def _msg(self, msgtype: str, **fields: Any) -> Any:
        return self._rb.types[msgtype](**fields)

    def _header(
        self, topic: str, t: float, stamp: Optional[float], frame_id: str, seq: Optional[int] = None
    ) -> Any:
        self._check_t(topic, t)
        if seq is None:
            seq = self._seq.get(topic, 0)
        self._seq[topic] = seq + 1
        s = t if stamp is None else float(stamp)
        if not (math.isfinite(s) and s >= 0):
            raise BagError(f"{self.path}: topic {topic}: header stamp must be finite and >= 0, got {s}")
        sec = math.floor(s)
        nsec = round((s - sec) * 1e9)
        if nsec >= 1_000_000_000:
            sec, nsec = sec + 1, nsec - 1_000_000_000
        stamp_msg = self._msg("builtin_interfaces/msg/Time", sec=sec, nanosec=nsec)
        return self._msg("std_msgs/msg/Header", seq=seq & 0xFFFFFFFF, stamp=stamp_msg, frame_id=frame_id)

    def _pose(self, x: float, y: float, z: float, yaw: float) -> Any:
        half = yaw / 2.0
        q = self._msg("geometry_msgs/msg/Quaternion", x=0.0, y=0.0, z=math.sin(half), w=math.cos(half))
        return self._msg("geometry_msgs/msg/Pose", position=self._point(x, y, z), orientation=q)

    def _point(self, x: float, y: float, z: float) -> Any:
        return self._msg("geometry_msgs/msg/Point", x=float(x), y=float(y), z=float(z))

    def _twist(self, v: float, w: float) -> Any:
        linear = self._msg("geometry_msgs/msg/Vector3", x=float(v), y=0.0, z=0.0)
        angular = self._msg("geometry_msgs/msg/Vector3", x=0.0, y=0.0, z=float(w))
        return self._msg("geometry_msgs/msg/Twist", linear=linear, angular=angular)

    def _check_t(self, topic: str, t: float) -> None:
        if not (math.isfinite(t) and t >= 0):
            raise BagError(f"{self.path}: topic {topic}: bag time must be finite and >= 0, got {t}")

    def _write(self, topic: str, msgtype: str, t: float, msg: Any, latching: bool = False) -> None:
        self._check_t(topic, t)
        data = self._rb.typestore.serialize_ros1(msg, msgtype)
        self._writer.write(self._conn(topic, msgtype, latching), _ns(t), bytes(data))

    # -- message types
    def write_pose(
        self,
        topic: str,
        t: float,
        x: float,
        y: float,
        yaw: float = 0.0,
        stamp: Optional[float] = None,
        frame_id: str = "world",
        z: float = 0.0,
    ) -> None:
        """``geometry_msgs/PoseStamped`` with the heading ``yaw`` [rad] as a rotation about z."""
        topic = normalize_topic(topic)
        header = self._header(topic, t, stamp, frame_id)
        msgtype = "geometry_msgs/msg/PoseStamped"
        self._write(topic, msgtype, t, self._msg(msgtype, header=header, pose=self._pose(x, y, z, yaw)))

    def write_twist(self, topic: str, t: float, v: float, w: float) -> None:
        """``geometry_msgs/Twist`` with ``linear.x = v`` [m/s], ``angular.z = w`` [rad/s]."""
        self._write(normalize_topic(topic), "geometry_msgs/msg/Twist", t, self._twist(v, w))

    def write_point(
        self,
        topic: str,
        t: float,
        x: float,
        y: float,
        stamp: Optional[float] = None,
        frame_id: str = "world",
        z: float = 0.0,
    ) -> None:
        """``geometry_msgs/PointStamped``."""
        topic = normalize_topic(topic)
        header = self._header(topic, t, stamp, frame_id)
        msgtype = "geometry_msgs/msg/PointStamped"
        self._write(topic, msgtype, t, self._msg(msgtype, header=header, point=self._point(x, y, z)))

    def write_string(self, topic: str, t: float, text: str, latching: bool = False) -> None:
        """``std_msgs/String``."""
        msgtype = "std_msgs/msg/String"
        self._write(normalize_topic(topic), msgtype, t, self._msg(msgtype, data=str(text)), latching)

    def write_status(
        self,
        t: float,
        status: Dict[str, Any],
        stamp: Optional[float] = None,
        frame_id: str = "world",
        topic: str = STATUS,
    ) -> None:
        """``trajectory_tracking/TrackingStatus`` of a status dictionary, latched, as the executor.

        The fields come from :func:`trajectory_tracking.status_fields.message_values`.
        """
        topic = normalize_topic(topic)
        msgtype = status_fields.MSG_TYPE
        if msgtype not in self._rb.types:
            raise BagError(f"{self.path}: no {msgtype} in the type store (msg/TrackingStatus.msg not found)")
        header = self._header(topic, t, stamp, frame_id)
        msg = self._msg(msgtype, header=header, **status_fields.message_values(status))
        self._write(topic, msgtype, t, msg, latching=True)

    def write_uint32(self, topic: str, t: float, value: int) -> None:
        """``std_msgs/UInt32`` (``value`` modulo 2**32)."""
        msgtype = "std_msgs/msg/UInt32"
        self._write(normalize_topic(topic), msgtype, t, self._msg(msgtype, data=int(value) & 0xFFFFFFFF))

    def write_header(
        self,
        topic: str,
        t: float,
        stamp: Optional[float] = None,
        frame_id: str = "",
        seq: Optional[int] = None,
    ) -> None:
        """``std_msgs/Header`` (the executor's ``link/request``)."""
        topic = normalize_topic(topic)
        self._write(topic, "std_msgs/msg/Header", t, self._header(topic, t, stamp, frame_id, seq))

    def write_odometry(
        self,
        topic: str,
        t: float,
        x: float,
        y: float,
        yaw: float,
        v: float = 0.0,
        w: float = 0.0,
        stamp: Optional[float] = None,
        frame_id: str = "odom",
        child_frame_id: str = "base_footprint",
    ) -> None:
        """``nav_msgs/Odometry`` (pose and twist, zero covariances)."""
        topic = normalize_topic(topic)
        header = self._header(topic, t, stamp, frame_id)
        gm = "geometry_msgs/msg/"
        pose = self._msg(gm + "PoseWithCovariance", pose=self._pose(x, y, 0.0, yaw), covariance=np.zeros(36))
        twist = self._msg(gm + "TwistWithCovariance", twist=self._twist(v, w), covariance=np.zeros(36))
        msgtype = "nav_msgs/msg/Odometry"
        msg = self._msg(msgtype, header=header, child_frame_id=child_frame_id, pose=pose, twist=twist)
        self._write(topic, msgtype, t, msg)


def rewrite_bag(
    src: PathLike,
    dst: PathLike,
    topics: Optional[Iterable[str]] = None,
    max_rate_hz: Optional[Dict[str, float]] = None,
    compression: Optional[str] = "bz2",
    overwrite: bool = False,
) -> Dict[str, int]:
    """Copy a bag's messages (raw, unchanged) into a new bag, optionally thinned and compressed.

    Used to make the small regression bags: e.g. the simulator's ``odom`` kept at 20 Hz.

    Args:
        src: the bag to read.
        dst: the bag to write.
        topics: topics to keep (``None``: all).
        max_rate_hz: topic -> highest rate kept [Hz] (a message is kept when at least ``1/rate``
            after the last kept one, in bag time).
        compression: ``"bz2"``, ``"lz4"`` or ``None``.
        overwrite: replace ``dst`` if it exists.

    Returns:
        Messages written per topic.

    Raises:
        BagUnreadableError: ``src`` cannot be read.
        BagError: ``dst`` exists (without ``overwrite``) or a bad ``compression``.
    """
    serde = _serde()
    out = Path(os.fspath(dst))
    if out.exists():
        if not overwrite:
            raise BagError(f"{out}: exists (pass overwrite=True to replace it)")
        out.unlink()
    formats = {"bz2": "BZ2", "lz4": "LZ4"}
    if compression is not None and compression not in formats:
        raise BagError(f"compression: must be 'bz2', 'lz4' or None, got {compression!r}")
    wanted = None if topics is None else {normalize_topic(t) for t in topics}
    rates = {normalize_topic(k): float(v) for k, v in (max_rate_hz or {}).items()}
    reader = _open_reader(os.fspath(src))
    writer = serde.Writer(out)
    if compression is not None:
        writer.set_compression(getattr(writer.CompressionFormat, formats[compression]))
    counts: Dict[str, int] = {}
    last: Dict[str, float] = {}
    with _bag_errors(src, "copy", reader, writer):
        writer.open()
        conns = [c for c in reader.connections if wanted is None or normalize_topic(c.topic) in wanted]
        out_conn: Dict[int, Any] = {}
        for c in conns:
            ext = getattr(c, "ext", None)
            out_conn[c.id] = writer.add_connection(
                normalize_topic(c.topic),
                c.msgtype,
                msgdef=getattr(c.msgdef, "data", c.msgdef),
                md5sum=c.digest,
                callerid=getattr(ext, "callerid", None),
                latching=getattr(ext, "latching", None),
            )
        if conns:
            for c, ts, raw in reader.messages(connections=conns):
                name = normalize_topic(c.topic)
                t = ts * 1e-9
                if name in rates and name in last and t - last[name] < 1.0 / rates[name] - 1e-9:
                    continue
                last[name] = t
                writer.write(out_conn[c.id], ts, raw)
                counts[name] = counts.get(name, 0) + 1
    return counts
