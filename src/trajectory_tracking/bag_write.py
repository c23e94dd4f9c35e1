"""Writing ROS 1 bags without ROS: :class:`BagWriter` and :func:`rewrite_bag`.

Callers import :mod:`trajectory_tracking.bagio`.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, Dict, Iterable, List, Optional, Tuple

import numpy as np

from . import status_fields
from .bag_base import STATUS, BagError, PathLike, _serde, normalize_topic
from .bag_read import _bag_errors, _open_reader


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
        self._write_stamped(topic, t, stamp, frame_id, "geometry_msgs/msg/PoseStamped",
                            pose=self._pose(x, y, z, yaw))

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
        self._write_stamped(topic, t, stamp, frame_id, "geometry_msgs/msg/PointStamped",
                            point=self._point(x, y, z))

    def _write_stamped(self, topic: str, t: float, stamp: Optional[float], frame_id: str, msgtype: str,
                       **fields: Any) -> None:
        """A message with a ``header`` (stamp ``stamp``, or ``t`` when None) and ``fields``, at time ``t``."""
        topic = normalize_topic(topic)
        header = self._header(topic, t, stamp, frame_id)
        self._write(topic, msgtype, t, self._msg(msgtype, header=header, **fields))

    def write_string(self, topic: str, t: float, text: str, latching: bool = False) -> None:
        """``std_msgs/String``."""
        msgtype = "std_msgs/msg/String"
        self._write(normalize_topic(topic), msgtype, t, self._msg(msgtype, data=str(text)), latching)

    def write_config(self, topic: str, t: float, values: Dict[str, Any]) -> None:
        """``dynamic_reconfigure/Config`` of ``name -> value`` (bool, int, str, float), latched."""
        kinds: Dict[str, List[Any]] = {"bools": [], "ints": [], "strs": [], "doubles": []}
        for name, v in values.items():
            kind, typ = (("bools", "Bool") if isinstance(v, bool) else ("ints", "Int") if isinstance(v, int)
                         else ("strs", "Str") if isinstance(v, str) else ("doubles", "Double"))
            kinds[kind].append(self._msg(f"dynamic_reconfigure/msg/{typ}Parameter", name=str(name), value=v))
        msgtype = "dynamic_reconfigure/msg/Config"
        self._write(normalize_topic(topic), msgtype, t, self._msg(msgtype, groups=[], **kinds), latching=True)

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
