"""Unit tests of the robot_sim node's callbacks (rospy's clock, topics and timer replaced by fakes).

ROS time jumping backwards reaches the node by two threads: the integration timer and a
``cmd_vel`` callback. Whichever of them sees the jump first, odometry must continue at the
new time (the rostest ``time_jump.test`` checks it on the graph, where the order is a race).
"""
from typing import Any, List

import pytest

rospy = pytest.importorskip("rospy")
pytest.importorskip("nav_msgs.msg")
pytest.importorskip("tf2_ros")

from geometry_msgs.msg import Twist  # noqa: E402

from trajectory_tracking.nodes import robot_sim  # noqa: E402

INTEGRATION_HZ = 400.0
"""The node's default integration rate [Hz] (one fake timer tick per period)."""


class _Pub:
    def __init__(self, *_a: Any, **_k: Any) -> None:
        self.sent: List[Any] = []

    def publish(self, msg: Any) -> None:
        self.sent.append(msg)


@pytest.fixture
def sim(monkeypatch: pytest.MonkeyPatch):
    """A RobotSimNode on a fake ROS clock (``sim.clock[0]``), default parameters, no TF."""
    clock = [1000.0]
    params = {"~publish_tf": False}
    monkeypatch.setattr(rospy, "get_time", lambda: clock[0])
    monkeypatch.setattr(rospy, "has_param", lambda n: n in params)
    monkeypatch.setattr(rospy, "get_param", lambda n, d=None: params.get(n, d))
    monkeypatch.setattr(rospy, "Publisher", _Pub)
    monkeypatch.setattr(rospy, "Subscriber", lambda *a, **k: None)
    monkeypatch.setattr(rospy, "Timer", lambda *a, **k: None)
    for name in ("loginfo", "logwarn", "loginfo_throttle", "logerr_throttle"):
        monkeypatch.setattr(rospy, name, lambda *a, **k: None)
    node = robot_sim.RobotSimNode()
    node.clock = clock
    return node


def _cmd(v: float) -> Twist:
    msg = Twist()
    msg.linear.x = v
    return msg


def _drive(node, t_end: float, v: float, cmd_first: bool) -> None:
    """Advance the fake clock to ``t_end`` in timer periods, a command each period."""
    dt = 1.0 / INTEGRATION_HZ
    while node.clock[0] + dt <= t_end + 1e-9:
        node.clock[0] += dt
        if cmd_first:
            node.on_cmd(_cmd(v))
            node.on_timer(None)
        else:
            node.on_timer(None)
            node.on_cmd(_cmd(v))


@pytest.mark.parametrize("cmd_first", [True, False], ids=["cmd_vel_sees_the_jump", "timer_sees_the_jump"])
def test_odometry_continues_after_ros_time_moves_back(sim, cmd_first: bool) -> None:
    """After a 500 s jump back, odometry is published at the odom rate with stamps at the new time."""
    drive_s, jump_s = 1.0, 500.0
    _drive(sim, 1000.0 + drive_s, 0.1, cmd_first=False)
    before = len(sim.odom_pub.sent)
    assert before >= 0.9 * drive_s / sim.odom_period
    sim.clock[0] -= jump_s
    t_jump = sim.clock[0]
    _drive(sim, t_jump + drive_s, 0.1, cmd_first=cmd_first)
    after = [m for m in sim.odom_pub.sent[before:] if m.header.stamp.to_sec() < t_jump + drive_s + 1e-6]
    assert len(after) >= 0.9 * drive_s / sim.odom_period, f"{len(after)} odometry messages after the jump"
    assert all(m.header.stamp.to_sec() >= t_jump for m in after)
    # and the robot drives again (the jump stopped it until the next command)
    assert abs(after[-1].twist.twist.linear.x - 0.1) <= 0.01 + 1e-9
