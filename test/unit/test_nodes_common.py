"""Unit tests of the nodes' shared helpers (rospy's parameter server replaced by a dict)."""

from __future__ import annotations

import math

import pytest

rospy = pytest.importorskip("rospy")
pytestmark = pytest.mark.ros

from geometry_msgs.msg import Quaternion, Twist  # noqa: E402

from trajectory_tracking.errors import ParameterError  # noqa: E402
from trajectory_tracking.nodes import common  # noqa: E402


@pytest.fixture
def params(monkeypatch):
    store = {}
    monkeypatch.setattr(common.rospy, "has_param", lambda n: n in store)
    monkeypatch.setattr(common.rospy, "get_param", lambda n, d=None: store.get(n, d))
    return store


def test_get_param_defaults_types_and_ranges(params):
    assert common.get_param("~rate_hz", 10.0) == 10.0
    params["~rate_hz"] = 5  # an int is a valid float
    assert common.get_param("~rate_hz", 10.0, minimum=0.0, exclusive_minimum=True) == 5.0
    params["~rate_hz"] = 0.0
    with pytest.raises(ParameterError, match=r"~rate_hz: must be > 0, got 0.0"):
        common.get_param("~rate_hz", 10.0, minimum=0.0, exclusive_minimum=True)
    params["~p"] = 1.5
    with pytest.raises(ParameterError, match=r"~p: must be <= 1"):
        common.get_param("~p", 0.0, maximum=1.0)
    params["~x"] = float("nan")
    with pytest.raises(ParameterError, match="finite"):
        common.get_param("~x", 0.0)
    params["~flag"] = "yes"
    with pytest.raises(ParameterError, match="true or false"):
        common.get_param("~flag", True, bool)
    params["~mode"] = "udp"
    with pytest.raises(ParameterError, match="one of stream, on_request"):
        common.get_param("~mode", "stream", str, choices=("stream", "on_request"))
    params["~seed"] = 1.5
    with pytest.raises(ParameterError, match="integer"):
        common.get_param("~seed", 0, int)
    with pytest.raises(ParameterError, match="required"):
        common.get_param("~missing")
    params["~name"] = ""
    with pytest.raises(ParameterError, match="empty"):
        common.get_param("~name", "x", str, allow_empty=False)
    params["~v"] = True  # a bool is not a number
    with pytest.raises(ParameterError, match="number"):
        common.get_param("~v", 0.0)


def test_get_param_from_a_declaration(params):
    """A declaration gives the name (private), default, type and range; default None is optional."""
    from trajectory_tracking.params import Param

    rate = Param("rate_hz", 10.0, float, "Hz", minimum=0.0, exclusive_minimum=True)
    assert common.get_param(rate) == 10.0
    params["~rate_hz"] = 0.0
    with pytest.raises(ParameterError, match=r"^~rate_hz: must be > 0, got 0.0"):
        common.get_param(rate)
    p = Param("p", 0.25, float, "-", minimum=0.0, maximum=1.0, exclusive_maximum=True)
    params["~p"] = 1.0
    with pytest.raises(ParameterError, match=r"^~p: must be < 1, got 1.0"):
        common.get_param(p)
    k = Param("k", None, float, "1/s", minimum=0.0, exclusive_minimum=True)
    assert common.get_param(k) is None  # unset: optional
    params["~k"] = ""
    assert common.get_param(k) is None  # "" for a number: unset
    params["~k"] = -1.0
    with pytest.raises(ParameterError, match=r"^~k: must be > 0"):
        common.get_param(k)
    params["~k"] = 2
    assert common.get_param(k) == 2.0
    mode = Param("mode", "stream", str, choices=("stream", "on_request"))
    params["~mode"] = "udp"
    with pytest.raises(ParameterError, match="one of stream, on_request"):
        common.get_param(mode)
    topic = Param("zb_topic", "zb", str, allow_empty=False)
    params["~zb_topic"] = ""
    with pytest.raises(ParameterError, match="empty"):
        common.get_param(topic)


def test_yaw_quaternion_round_trip_and_non_finite():
    for yaw in (-3.0, -0.5, 0.0, 1.0, 3.1):
        assert common.yaw_from_quaternion(common.quaternion_from_yaw(yaw)) == pytest.approx(yaw)
    assert math.isnan(common.yaw_from_quaternion(Quaternion(0.0, 0.0, 0.0, 0.0)))
    assert math.isnan(common.yaw_from_quaternion(Quaternion(0.0, 0.0, math.nan, 1.0)))


def test_twist_to_vw_and_all_finite():
    t = Twist()
    t.linear.x, t.angular.z = 0.1, -0.2
    assert common.twist_to_vw(t) == (0.1, -0.2)
    assert common.all_finite([1.0, 2])
    assert not common.all_finite([1.0, math.nan]) and not common.all_finite(["a"])


def test_pose_stamped_round_trip():
    msg = common.make_pose_stamped(1.0, -2.0, 0.7, rospy.Time(3, 5), "world")
    t, x, y, yaw = common.pose_stamped_to_array(msg)
    assert (x, y, msg.header.frame_id) == (1.0, -2.0, "world")
    assert yaw == pytest.approx(0.7) and t == pytest.approx(3.000000005)
