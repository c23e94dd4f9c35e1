"""The link node's publish during shutdown: quiet once shutdown has begun, an error before.

rospy closes the publishers while ``is_shutdown()`` is still false (its client shutdown hooks
run first), so the test of the node is ``rospy.core.is_shutdown_requested()``: the fault
campaign saw ``publish() to a closed topic`` from the delivery thread in that gap.
"""

from __future__ import annotations

from typing import Any

import pytest

rospy = pytest.importorskip("rospy")

from trajectory_tracking.nodes.link import LinkNode  # noqa: E402


class _Closed:
    def publish(self, _msg: Any) -> None:
        raise rospy.ROSException("publish() to a closed topic")


class _Core:
    transmissions = 3


def _node() -> Any:
    node = object.__new__(LinkNode)  # the publishing part only: no ROS graph
    node.pubs = {"zb": _Closed(), "zc": _Closed()}
    node.count_pub = _Closed()
    node.core = _Core()
    return node


@pytest.mark.parametrize("requested,is_shutdown", [(True, False), (True, True)])
def test_closed_publisher_once_shutdown_began_is_quiet(monkeypatch: Any, requested: bool,
                                                       is_shutdown: bool) -> None:
    monkeypatch.setattr(rospy.core, "is_shutdown_requested", lambda: requested)
    monkeypatch.setattr(rospy, "is_shutdown", lambda: is_shutdown)
    node = _node()
    node.publish([("zb", object())])
    node.on_count_timer(None)


def test_closed_publisher_before_shutdown_raises(monkeypatch: Any) -> None:
    monkeypatch.setattr(rospy.core, "is_shutdown_requested", lambda: False)
    node = _node()
    with pytest.raises(rospy.ROSException):
        node.publish([("zb", object())])
    with pytest.raises(rospy.ROSException):
        node.on_count_timer(None)
