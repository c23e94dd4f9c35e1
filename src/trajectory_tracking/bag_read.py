"""Reading ROS 1 bags into numpy arrays, without ROS (callers import :mod:`trajectory_tracking.bagio`).

:func:`read_bag` turns each topic into a :class:`~trajectory_tracking.bag_base.TopicData`;
:func:`bag_topics` lists a bag's topics; :func:`is_unindexed` and :func:`reindexed_copy` handle an
interrupted recording.
"""

from __future__ import annotations

import contextlib
import math
import os
from pathlib import Path
from typing import Any, Callable, Dict, Iterable, Iterator, Optional, Sequence, Tuple

import numpy as np

from . import status_fields
from .bag_base import (
    BagData,
    BagDataError,
    BagError,
    BagTopicMissingError,
    BagUnreadableError,
    PathLike,
    TopicData,
    _missing_message,
    _serde,
    normalize_topic,
)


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


CONFIG_TYPE = "dynamic_reconfigure/msg/Config"
"""A dynamic_reconfigure configuration: each message as a name -> value dictionary in ``records``."""


def config_values(msg: Any) -> Dict[str, Any]:
    """A ``dynamic_reconfigure/Config`` as ``name -> value`` (bool, int, str, float; not the groups)."""
    out: Dict[str, Any] = {}
    for kind, typ in (("bools", bool), ("ints", int), ("strs", str), ("doubles", float)):
        for p in getattr(msg, kind):
            out[str(p.name)] = typ(p.value)
    return out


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
    CONFIG_TYPE: (False, lambda m: {}),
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
                elif conn.msgtype == CONFIG_TYPE:
                    a["records"].append(config_values(msg))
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


