"""bagio: reading and writing ROS 1 bags with rosbags only (no ROS graph, no rospy)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rosbags")
pytestmark = pytest.mark.ros

from trajectory_tracking import bagio  # noqa: E402
from trajectory_tracking.bagio import (  # noqa: E402
    BagDataError,
    BagError,
    BagTopicMissingError,
    BagUnreadableError,
    BagWriter,
    read_bag,
)
from trajectory_tracking.errors import TrackingError  # noqa: E402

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


@pytest.mark.parametrize("msgtype", WRITTEN_TYPES)
def test_definitions_are_noetic(msgtype: str) -> None:
    text, md5 = bagio.ros1_msgdef(msgtype)
    assert md5 == NOETIC_MD5[msgtype]
    try:
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        pytest.skip("rosbags < 0.9.20: no ROS 1 type store to compare the definition text with")
    ts = get_typestore(Stores.ROS1_NOETIC)
    ref_text, ref_md5 = ts.generate_msgdef(msgtype)
    assert md5 == ref_md5
    assert text.strip() == ref_text.strip()


def test_written_md5_in_connections(tmp_path: Path) -> None:
    from rosbags.rosbag1 import Reader

    p = tmp_path / "all.bag"
    write_all_types(p, n=1)
    with Reader(p) as r:
        got = {c.msgtype: c.digest for c in r.connections}
    assert got == NOETIC_MD5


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


def test_legacy_api_path(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """rosbags < 0.9.20 has no type store: the module functions of rosbags.serde (tested where they exist)."""
    try:
        from rosbags.serde import deserialize_cdr, ros1_to_cdr  # noqa: F401
        from rosbags.typesys import types  # noqa: F401
    except ImportError:
        pytest.skip(
            "this rosbags has no legacy module API (>= 0.10); the legacy path runs under Python 3.8's 0.9"
        )
    monkeypatch.setenv("TT_ROSBAGS_LEGACY", "1")
    assert bagio.rosbags_api() == "legacy"
    p = tmp_path / "legacy.bag"
    write_all_types(p)
    bag = read_bag(p)
    np.testing.assert_allclose(bag[bagio.RAW_ZB]["x"], 0.01 * np.arange(5))
    np.testing.assert_allclose(bag[bagio.ODOM]["yaw"], -2.5)
    assert bag[bagio.STATUS].text[0] == '{"i": 0}'
    with pytest.raises(BagDataError):
        write_all_types(p, nan_at=1)
        read_bag(p)
