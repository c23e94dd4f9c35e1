"""bagio: reading and writing ROS 1 bags with rosbags only (no ROS graph, no rospy).

Only :func:`test_rosbag_python_api_reads_written_bag` needs ROS (Debian's ``rosbag`` module) and
is marked ``ros``; the others need ``rosbags`` alone, so they run under Python 3.8 too
(``tools/run_py38.sh``: rosbags 0.9), where the 0.9 differences of bagio are exercised.
"""

from __future__ import annotations

import hashlib
import math
import struct
import sys
import types
from pathlib import Path
from typing import Dict, List

import numpy as np
import pytest
from rosbags.rosbag1 import Reader

from trajectory_tracking import bagio, status_fields
from trajectory_tracking.bagio import (
    BagDataError,
    BagError,
    BagTopicMissingError,
    BagUnreadableError,
    BagWriter,
    read_bag,
)
from trajectory_tracking.errors import TrackingError

SHIPPED_BAGS = sorted((Path(__file__).resolve().parents[1] / "bags").glob("*.bag"))

WRITTEN_TYPES = [
    "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/Twist",
    "geometry_msgs/msg/PointStamped",
    "nav_msgs/msg/Odometry",
    "std_msgs/msg/String",
    "std_msgs/msg/UInt32",
    "std_msgs/msg/Header",
]

#: ROS 1 Noetic's MD5 sums (genpy ``_md5sum``), independent of rosbags.
NOETIC_MD5 = {
    "geometry_msgs/msg/PoseStamped": "d3812c3cbc69362b77dc0b19b345f8f5",
    "geometry_msgs/msg/Twist": "9f195f881246fdfa2798d1d3eebca84a",
    "geometry_msgs/msg/PointStamped": "c63aecb41bfdfd6b7e1fac37c7cbe7bf",
    "nav_msgs/msg/Odometry": "cd5e73d190d741a2f92e81eda573aca7",
    "std_msgs/msg/String": "992ce8a1687cec8c8bd883ec73ca41d1",
    "std_msgs/msg/UInt32": "304a39449588c7f8ce2df6e8001c5fce",
    "std_msgs/msg/Header": "2176decaecbce78abc3b96ef049fabed",
}


def write_all_types(path: Path, n: int = 5, nan_at: int = -1) -> None:
    with BagWriter(path, overwrite=True) as w:
        for i in range(n):
            t = 2.0 + 0.1 * i
            x = math.nan if i == nan_at else 0.01 * i
            w.write_pose(bagio.RAW_ZB, t, x=x, y=0.5, yaw=0.3, stamp=t - 0.05)
            w.write_twist(bagio.CMD_VEL, t, 0.1 * i, -0.2)
            w.write_point(bagio.REFERENCE, t, 0.2, 0.01 * i)
            w.write_string(bagio.STATUS, t, f'{{"i": {i}}}')
            w.write_uint32(bagio.TRANSMISSIONS, t, i)
            w.write_header(bagio.REQUEST, t)
            w.write_odometry(bagio.ODOM, t, 1.0, 2.0, -2.5, 0.1, 0.2)


def test_round_trip_every_type(tmp_path: Path) -> None:
    p = tmp_path / "all.bag"
    write_all_types(p)
    bag = read_bag(p)
    assert set(bag.data) == {
        bagio.RAW_ZB,
        bagio.CMD_VEL,
        bagio.REFERENCE,
        bagio.STATUS,
        bagio.TRANSMISSIONS,
        bagio.REQUEST,
        bagio.ODOM,
    }
    assert bag.start == pytest.approx(2.0)
    assert bag.end == pytest.approx(2.4)
    pose = bag[bagio.RAW_ZB]
    np.testing.assert_allclose(pose.t, 2.0 + 0.1 * np.arange(5))
    np.testing.assert_allclose(pose.stamp, pose.t - 0.05, atol=1e-9)
    np.testing.assert_allclose(pose["x"], 0.01 * np.arange(5))
    np.testing.assert_allclose(pose["yaw"], 0.3)
    assert pose.frame_id == "world"
    np.testing.assert_allclose(pose.xy()[:, 1], 0.5)
    np.testing.assert_allclose(bag[bagio.CMD_VEL]["v"], 0.1 * np.arange(5))
    np.testing.assert_allclose(bag[bagio.CMD_VEL]["w"], -0.2)
    assert bag[bagio.CMD_VEL].stamp is None
    np.testing.assert_allclose(bag[bagio.REFERENCE]["y"], 0.01 * np.arange(5))
    assert bag[bagio.STATUS].text == [f'{{"i": {i}}}' for i in range(5)]
    np.testing.assert_array_equal(bag[bagio.TRANSMISSIONS]["data"], np.arange(5))
    odom = bag[bagio.ODOM]
    np.testing.assert_allclose(odom["yaw"], -2.5)
    np.testing.assert_allclose(odom["v"], 0.1)
    np.testing.assert_allclose(odom["w"], 0.2)
    assert odom.frame_id == "odom"
    assert len(bag[bagio.REQUEST]) == 5
    assert bag.counts[bagio.CMD_VEL] == 5
    assert bag.types[bagio.ODOM] == "nav_msgs/msg/Odometry"


def _md5_of_definition(text: str) -> str:
    """ROS 1's MD5 of a connection definition, computed from its text alone (genmsg's rule).

    Nested types hash as the MD5 of their own definition (array suffix dropped); ``time``,
    ``duration`` and the other primitives hash as written.
    """
    blocks = text.split("=" * 80 + "\n")
    defs: Dict[str, List[str]] = {"": blocks[0].splitlines()}
    for block in blocks[1:]:
        head, _, body = block.partition("\n")
        assert head.startswith("MSG: ")
        defs[head[5:]] = body.splitlines()

    def md5(name: str) -> str:
        lines = []
        for line in defs[name]:
            line = line.split("#")[0].strip()
            if not line:
                continue
            typ, field_name = line.split()
            base = typ.split("[")[0]
            if "/" in base or base == "Header":
                typ = md5("std_msgs/Header" if base == "Header" else base)
            lines.append(f"{typ} {field_name}")
        return hashlib.md5("\n".join(lines).encode()).hexdigest()

    return md5("")


@pytest.mark.parametrize("msgtype", WRITTEN_TYPES)
def test_definitions_are_noetic(msgtype: str) -> None:
    text, md5 = bagio.ros1_msgdef(msgtype)
    assert md5 == NOETIC_MD5[msgtype]
    assert _md5_of_definition(text) == md5  # the text says what the sum says
    assert bagio.ros1_msgdef(msgtype.replace("/msg/", "/")) == (text, md5)


def test_unknown_type_has_no_definition() -> None:
    with pytest.raises(BagError, match="no ROS 1 definition for foo_msgs/Bar"):
        bagio.ros1_msgdef("foo_msgs/Bar")


def _raw_messages(path: Path) -> Dict[str, List[bytes]]:
    out: Dict[str, List[bytes]] = {}
    with Reader(path) as r:
        for c, _, raw in r.messages():
            out.setdefault(c.topic, []).append(bytes(raw))
    return out


def _string(s: str) -> bytes:
    b = s.encode()
    return struct.pack("<I", len(b)) + b


def test_wire_format_is_ros1(tmp_path: Path) -> None:
    """The bytes written are ROS 1's little-endian layout, field by field (packed here by hand)."""
    p = tmp_path / "wire.bag"
    with BagWriter(p) as w:
        w.write_pose("/pose", 1.0, x=1.5, y=-2.0, yaw=0.5, stamp=12.25, frame_id="world", z=0.1)
        w.write_twist("/tw", 1.0, 0.2, -0.3)
        w.write_point("/pt", 1.0, 3.0, 4.0, stamp=7.5, frame_id="map")
        w.write_string("/s", 1.0, "hé")
        w.write_uint32("/u", 1.0, 2**32 + 5)
        w.write_header("/h", 1.0, stamp=2.000000001, frame_id="f", seq=41)
        w.write_header("/h", 1.1, stamp=3.0)
        w.write_odometry("/o", 1.0, 1.0, 2.0, -2.5, 0.1, 0.2, stamp=5.0)
    raw = _raw_messages(p)
    half = 0.25
    assert raw["/pose"] == [
        struct.pack("<III", 0, 12, 250_000_000)
        + _string("world")
        + struct.pack("<7d", 1.5, -2.0, 0.1, 0.0, 0.0, math.sin(half), math.cos(half))
    ]
    assert raw["/tw"] == [struct.pack("<6d", 0.2, 0, 0, 0, 0, -0.3)]
    assert raw["/pt"] == [
        struct.pack("<III", 0, 7, 500_000_000) + _string("map") + struct.pack("<3d", 3, 4, 0)
    ]
    assert raw["/s"] == [_string("hé")]
    assert raw["/u"] == [struct.pack("<I", 5)]
    assert raw["/h"] == [
        struct.pack("<III", 41, 2, 1) + _string("f"),
        struct.pack("<III", 42, 3, 0) + _string(""),
    ]
    q = (0.0, 0.0, math.sin(-1.25), math.cos(-1.25))
    zeros = struct.pack("<36d", *([0.0] * 36))
    assert raw["/o"] == [
        struct.pack("<III", 0, 5, 0)
        + _string("odom")
        + _string("base_footprint")
        + struct.pack("<7d", 1.0, 2.0, 0.0, *q)
        + zeros
        + struct.pack("<6d", 0.1, 0, 0, 0, 0, 0.2)
        + zeros
    ]


def test_shipped_bags_read_and_match_noetic_definitions() -> None:
    """The regression bags (``rosbag record``'s definitions) read; their MD5s are the writer's.

    But the typed status of a bag recorded with an older ``TrackingStatus`` (``typed_status.bag``:
    ``mode`` where the message now has ``controller``): its MD5 is that of the definition it carries.
    """
    from rosbags.typesys import Stores, get_typestore

    assert SHIPPED_BAGS, "test/bags has no .bag"
    for path in SHIPPED_BAGS:
        bag = read_bag(path)
        assert bag.duration > 1.0 and len(bag[bagio.CMD_VEL]) > 10
        with Reader(path) as r:
            for c in r.connections:
                digest = bagio.ros1_msgdef(c.msgtype)[1]
                if c.msgtype == status_fields.MSG_TYPE and c.digest != digest:
                    text = str(getattr(c.msgdef, "data", c.msgdef))
                    assert "string mode" in text, (path.name, c.topic)  # the former version
                    digest = bagio.register_msg(get_typestore(Stores.ROS1_NOETIC), text, c.msgtype)
                assert c.digest == digest, (path.name, c.topic)


def _connections(path: Path) -> Dict[str, tuple]:
    with Reader(path) as r:  # rosbags 0.9: msgdef is the text; 0.10+: a MessageDefinition
        return {
            c.topic: (c.msgtype, getattr(c.msgdef, "data", c.msgdef), c.digest, c.ext.latching)
            for c in r.connections
        }


def test_rewrite_bag_keeps_connections_and_thins(tmp_path: Path) -> None:
    src = tmp_path / "src.bag"
    with BagWriter(src) as w:
        w.write_string(bagio.STATUS, 1.0, "{}", latching=True)
        for i in range(10):
            w.write_twist(bagio.CMD_VEL, 2.0 + 0.1 * i, 0.1 * i, 0.0)
            w.write_pose(bagio.RAW_ZB, 2.0 + 0.1 * i, 0.0, 0.0)
    dst = tmp_path / "thin.bag"
    counts = bagio.rewrite_bag(src, dst, topics=["cmd_vel", bagio.STATUS], max_rate_hz={"cmd_vel": 4.0})
    assert counts == {bagio.CMD_VEL: 4, bagio.STATUS: 1}  # 4 Hz of 10 Hz: t = 2.0, 2.3, 2.6, 2.9
    want, got = _connections(src), _connections(dst)
    assert got == {k: want[k] for k in (bagio.CMD_VEL, bagio.STATUS)}
    assert got[bagio.STATUS][3] == 1  # latching kept
    assert _raw_messages(dst)[bagio.STATUS] == _raw_messages(src)[bagio.STATUS]
    np.testing.assert_allclose(read_bag(dst)[bagio.CMD_VEL]["v"], [0.0, 0.3, 0.6, 0.9])
    with pytest.raises(BagError, match="exists"):
        bagio.rewrite_bag(src, dst)
    with pytest.raises(BagError, match="compression"):
        bagio.rewrite_bag(src, dst, overwrite=True, compression="zip")
    assert bagio.rewrite_bag(src, dst, overwrite=True, compression=None)[bagio.RAW_ZB] == 10
    assert _connections(dst) == want


def test_written_md5_in_connections(tmp_path: Path) -> None:
    from rosbags.rosbag1 import Reader

    p = tmp_path / "all.bag"
    write_all_types(p, n=1)
    with Reader(p) as r:
        got = {c.msgtype: c.digest for c in r.connections}
    assert got == NOETIC_MD5


@pytest.mark.ros
def test_rosbag_python_api_reads_written_bag(tmp_path: Path) -> None:
    rosbag = pytest.importorskip("rosbag", reason="Debian's rosbag Python module is not installed")
    p = tmp_path / "all.bag"
    write_all_types(p, n=3)
    with rosbag.Bag(str(p)) as b:
        msgs = list(b.read_messages(topics=[bagio.ODOM, bagio.REQUEST]))
    assert len(msgs) == 6
    odom = next(m for topic, m, _ in msgs if topic == bagio.ODOM)
    assert odom.pose.pose.position.y == pytest.approx(2.0)
    assert odom.child_frame_id == "base_footprint"
    req = [m for topic, m, _ in msgs if topic == bagio.REQUEST]
    assert [m.seq for m in req] == [0, 1, 2]


def test_topic_filter_and_relative_names(tmp_path: Path) -> None:
    p = tmp_path / "all.bag"
    write_all_types(p)
    bag = read_bag(p, topics=["cmd_vel", "link/transmissions"])
    assert set(bag.data) == {bagio.CMD_VEL, bagio.TRANSMISSIONS}
    assert bag.has("cmd_vel") and not bag.has(bagio.ODOM)
    assert bag.get(bagio.ODOM) is None
    assert bagio.ODOM in bag.types  # known, not read


def test_missing_topic_is_a_clear_error(tmp_path: Path) -> None:
    p = tmp_path / "all.bag"
    write_all_types(p)
    with pytest.raises(BagTopicMissingError) as info:
        read_bag(p, required=["/link/zb/pose"])
    msg = str(info.value)
    assert "/link/zb/pose" in msg and str(p) in msg and "/cmd_vel (5)" in msg
    bag = read_bag(p)
    with pytest.raises(BagTopicMissingError, match="no topic /nothing"):
        bag.require("/nothing")
    assert isinstance(info.value, TrackingError)


def test_nan_message_is_a_clear_error(tmp_path: Path) -> None:
    p = tmp_path / "nan.bag"
    write_all_types(p, nan_at=3)
    with pytest.raises(BagDataError) as info:
        read_bag(p)
    msg = str(info.value)
    assert bagio.RAW_ZB in msg and "message 3" in msg and "x=nan" in msg
    dropped = read_bag(p, nan="drop")
    assert len(dropped[bagio.RAW_ZB]) == 4 and dropped.dropped == {bagio.RAW_ZB: 1}
    kept = read_bag(p, nan="keep")
    assert np.isnan(kept[bagio.RAW_ZB]["x"][3])
    # other topics are not affected by the filter
    assert len(read_bag(p, topics=[bagio.CMD_VEL])[bagio.CMD_VEL]) == 5
    with pytest.raises(ValueError, match="nan"):
        read_bag(p, nan="ignore")


def test_every_message_dropped_counts_as_missing(tmp_path: Path) -> None:
    p = tmp_path / "nan1.bag"
    write_all_types(p, n=1, nan_at=0)
    with pytest.raises(BagTopicMissingError, match="dropped"):
        read_bag(p, nan="drop", required=[bagio.RAW_ZB])


def test_unreadable_files(tmp_path: Path) -> None:
    with pytest.raises(BagUnreadableError, match="no such file"):
        read_bag(tmp_path / "absent.bag")
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"this is not a bag\n" * 100)
    with pytest.raises(BagUnreadableError, match="not a readable ROS 1 bag"):
        read_bag(junk)
    good = tmp_path / "good.bag"
    write_all_types(good)
    cut = tmp_path / "cut.bag"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(BagUnreadableError):
        read_bag(cut)
    with pytest.raises(BagUnreadableError, match="not a file"):
        read_bag(tmp_path)


def test_writer_refuses_overwrite_and_type_change(tmp_path: Path) -> None:
    p = tmp_path / "w.bag"
    write_all_types(p, n=1)
    with pytest.raises(BagError, match="exists"):
        BagWriter(p)
    with BagWriter(p, overwrite=True) as w:
        w.write_twist("/cmd_vel", 1.0, 0.0, 0.0)
        with pytest.raises(BagError, match="already has type"):
            w.write_uint32("/cmd_vel", 1.1, 3)
        with pytest.raises(BagError, match="bag time"):
            w.write_twist("/cmd_vel", -1.0, 0.0, 0.0)


def test_stamp_nanoseconds_round_trip(tmp_path: Path) -> None:
    p = tmp_path / "ns.bag"
    stamps = [0.0, 0.999999999, 1.5, 1234567.123456789]
    with BagWriter(p) as w:
        for i, s in enumerate(stamps):
            w.write_point("/p", 1.0 + i, 0.0, 0.0, stamp=s)
    got = read_bag(p)["/p"].stamp
    np.testing.assert_allclose(got, stamps, atol=2e-9, rtol=0)


def test_rosbags_without_type_store_is_refused(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """rosbags < 0.9.20 (no ROS 1 type store): a clear error saying which version is needed."""
    old = types.ModuleType("rosbags.typesys")  # what those releases lack: Stores, get_typestore
    monkeypatch.setitem(sys.modules, "rosbags.typesys", old)
    bagio._serde.cache_clear()
    try:
        with pytest.raises(BagError, match=r"no ROS 1 type store: it needs rosbags >= 0\.9\.20"):
            BagWriter(tmp_path / "x.bag")
    finally:
        bagio._serde.cache_clear()
