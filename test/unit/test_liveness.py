"""Dead-link watchdogs: the liveness rule, its use by the executor, the link's heartbeat."""

import math

import pytest

from trajectory_tracking.controllers import registry
from trajectory_tracking.executor import Executor, ExecutorParams
from trajectory_tracking.link_core import LinkCore
from trajectory_tracking.liveness import Liveness, Watchdog, watched
from trajectory_tracking.trajectory import Trajectory

TIMEOUT_S = 0.5
RATE_HZ = 120.0


# ---------------------------------------------------------------------- the rule
@pytest.mark.parametrize("timeout_s", [0.2, 0.5, 1.3])
def test_fires_at_the_timeout_not_before(timeout_s):
    dog = Watchdog("heartbeat", "heartbeat_timeout_s", timeout_s)
    dog.beat(0.0)
    assert dog.check(timeout_s) is None  # exactly at the timeout: alive
    assert dog.check(timeout_s * (1 - 1e-9)) is None
    why = dog.check(timeout_s + 1e-6)
    assert why is not None and "heartbeat_timeout_s" in why and dog.state == "dead"
    assert dog.dead_events == 1


def test_unarmed_until_the_first_message():
    dog = Watchdog("odom", "odom_timeout_s", TIMEOUT_S)
    assert dog.check(1e6) is None and dog.state == "unarmed"
    dog.beat(0.0)
    assert dog.state == "alive" and dog.check(1e6) is not None


def test_recovers_at_the_first_message_and_counts_episodes():
    dog = Watchdog("heartbeat", "heartbeat_timeout_s", TIMEOUT_S)
    dog.beat(0.0)
    assert dog.check(1.0) is not None and dog.check(2.0) is not None  # one episode
    assert dog.dead_events == 1
    line = dog.beat(2.5)
    assert line is not None and "2.500 s" in line and dog.state == "alive"
    assert dog.check(2.5 + TIMEOUT_S) is None
    assert dog.check(3.5) is not None and dog.dead_events == 2


def test_sequence_gaps_are_lost_heartbeats_and_disarm():
    dog = Watchdog("heartbeat", "heartbeat_timeout_s", TIMEOUT_S)
    for seq, t in [(1, 0.0), (2, 0.2), (5, 0.8), (6, 1.0)]:
        dog.beat(t, seq)
    assert dog.received == 4 and dog.lost == 2
    dog.disarm()
    assert dog.state == "unarmed" and dog.check(100.0) is None
    assert dog.beat(float("nan")) is None and dog.received == 4


def test_each_controller_watches_its_signal_and_logs_once():
    assert [watched(registry.get(n).measures) for n in ("intermittent", "robust", "open_loop", "mpc")] == [
        ("heartbeat",), (), ("odom",), ()]
    live = Liveness(registry.get("intermittent").measures, TIMEOUT_S, TIMEOUT_S)
    live.beat("heartbeat", 0.0)
    live.beat("odom", 0.0)  # not watched with triggers
    log = []
    assert live.check(0.4, log) is None
    assert live.check(0.6, log) is not None and live.check(0.7, log) is not None
    assert len(log) == 1 and "heartbeat" in log[0]
    st = live.status()
    assert st["heartbeat_state"] == "dead" and st["odom_state"] == "off" and st["heartbeat_dead_events"] == 1
    closed = Liveness(registry.get("robust").measures, TIMEOUT_S, TIMEOUT_S)
    closed.beat("heartbeat", 0.0)
    assert closed.check(100.0, []) is None


# ---------------------------------------------------------------------- in the executor
def _line(duration_s=20.0, speed=0.1):
    t = [0.0, duration_s]
    return Trajectory.from_arrays(t, [(0.0, 0.0), (speed * duration_s, 0.0)], source="line")


def _run(ex, t0, t1, beat, poses=True, rate=RATE_HZ):
    """Tick the executor from t0 to t1; beat(t) says whether the watched signal arrives at t.

    Poses: the true base point on the line (answering each request at once when ``poses``).
    Returns the commands ``(t, cmd)``.
    """
    out = []
    n = round((t1 - t0) * rate)
    for i in range(n):
        t = t0 + i / rate
        if i % 24 == 0 and beat(t):  # 5 Hz
            ex.on_beat("heartbeat", t)
            ex.on_beat("odom", t)
        if poses and (i % 12 == 0):  # 10 Hz mocap; the executor takes what it needs
            ex.on_pose(t, t, (0.0476 + 0.1 * max(0.0, t - 1.0), 0.0), (0.0, 0.0, 0.0, 1.0))
        out.append((t, ex.command(t)))
    return out


@pytest.mark.parametrize("controller", ["intermittent", "open_loop"])
@pytest.mark.parametrize("enabled", [True, False])
def test_executor_stops_within_the_timeout_of_a_silent_signal(controller, enabled):
    """Signal silent from t_dead: the first zero within timeout + one period of the last message.

    ``enabled = False``: no message ever (the watchdog unarmed, as with an empty topic): the
    executor keeps moving, which shows the case above fails without the watchdog.
    """
    params = ExecutorParams(controller=controller, heartbeat_timeout_s=TIMEOUT_S, odom_timeout_s=TIMEOUT_S)
    ex = Executor(params, _line())
    t_dead = 4.0
    cmds = _run(ex, 0.0, 6.0, lambda t: enabled and t < t_dead, poses=True)
    moving = [t for t, c in cmds if t < t_dead and (c.v != 0.0 or c.w != 0.0)]
    assert moving, "never moved before the silence"
    last_beat = max(t for t in (i / 5.0 for i in range(40)) if t < t_dead)
    after = [(t, c) for t, c in cmds if t > last_beat]
    # with triggers, with no silence, a trigger's request watchdog never fires here
    # (requests are answered at once): zero commands only from the dead-link watchdog
    first_zero = next((t for t, c in after if c.v == 0.0 and c.w == 0.0), None)
    if not enabled:
        assert first_zero is None or first_zero > t_dead + 1.0
        assert ex.status(6.0)[watched(ex.ctl.measures)[0] + "_state"] == "unarmed"
        return
    assert first_zero is not None
    assert last_beat + TIMEOUT_S < first_zero <= last_beat + TIMEOUT_S + 1.0 / RATE_HZ + 1e-9
    assert all(c.v == 0.0 and c.w == 0.0 for t, c in after if t >= first_zero)
    st = ex.status(6.0)
    sig = watched(ex.ctl.measures)[0]  # heartbeat with triggers, odom in open loop
    assert st[f"{sig}_state"] == "dead" and st[f"{sig}_dead_events"] == 1 and st["state"] == "stale_pose"
    assert any("stale link" in line for line in ex.pop_log())


def test_executor_resumes_when_the_signal_returns():
    """Open loop resumes with odometry; intermittent needs the heartbeat and a fresh measurement."""
    for controller in ("open_loop", "intermittent"):
        ex = Executor(ExecutorParams(controller=controller), _line())
        cmds = _run(ex, 0.0, 3.0, lambda t: True)
        cmds += _run(ex, 3.0, 4.0, lambda t: False)
        assert cmds[-1][1].v == 0.0 and cmds[-1][1].state == "stale_pose"
        back = _run(ex, 4.0, 5.0, lambda t: True)
        t_move = next((t for t, c in back if c.v != 0.0), None)
        assert t_move is not None and t_move < 4.5, controller
        assert ex.status(5.0)["state"] == "running"


def test_intermittent_waits_for_a_fresh_measurement_after_the_heartbeat_returns():
    ex = Executor(ExecutorParams(controller="intermittent"), _line())
    _run(ex, 0.0, 3.0, lambda t: True)
    _run(ex, 3.0, 4.0, lambda t: False, poses=False)  # a dead link: nothing comes through
    back = _run(ex, 4.0, 5.0, lambda t: True, poses=False)  # heartbeats again, no measurement
    assert all(c.v == 0.0 and c.w == 0.0 for _, c in back)
    assert any(c.request for _, c in back), "it must keep asking for a measurement"
    again = _run(ex, 5.0, 5.5, lambda t: True)
    assert any(c.v != 0.0 for _, c in again) and ex.status(5.5)["state"] == "running"


def test_a_clock_reset_disarms():
    ex = Executor(ExecutorParams(controller="intermittent"), _line())
    _run(ex, 0.0, 2.0, lambda t: True)
    ex.reset("test")
    assert ex.status(2.0)["heartbeat_state"] == "unarmed"


# ---------------------------------------------------------------------- the link's heartbeat
def test_link_heartbeats_share_the_channel_and_are_counted_apart():
    link = LinkCore(delay_s=0.1, drop_probability=0.5, seed=3, mode="on_request")
    ref = LinkCore(delay_s=0.1, drop_probability=0.5, seed=3, mode="on_request")
    got = []
    for i in range(400):
        t = i * 0.2
        link.heartbeat(i + 1, t)
        for core in (link, ref):
            core.offer("zb", i, t)
            core.request(t)
        got += [(key, payload, t) for key, payload in link.due(t)]
        ref.due(t)
    beats = [p for k, p, _ in got if k == "heartbeat"]
    s = link.stats
    assert s.heartbeats_sent == 400 and s.heartbeats_dropped + len(beats) >= 399
    assert 150 < s.heartbeats_dropped < 250  # the drop model applies
    assert beats == sorted(beats)  # in order
    assert link.transmissions == ref.transmissions  # not transmissions, same pose draws
    assert s.dropped == ref.stats.dropped


def test_heartbeat_delay_and_dead_link():
    link = LinkCore(delay_s=0.25, seed=0)
    assert link.heartbeat(1, 0.0)
    assert link.due(0.2) == [] and link.due(0.25) == [("heartbeat", 1)]
    dead = LinkCore(drop_probability=1.0)
    assert not any(dead.heartbeat(i, float(i)) for i in range(10))
    assert dead.due(100.0) == [] and dead.stats.heartbeats_dropped == 10


def test_heartbeat_cost_on_the_wire():
    """8 bytes per heartbeat (4-byte TCPROS length + UInt32): 40 B/s at 5 Hz."""
    std_msgs = pytest.importorskip("std_msgs.msg")
    geometry_msgs = pytest.importorskip("geometry_msgs.msg")
    import io

    def size(msg):
        buf = io.BytesIO()
        msg.serialize(buf)
        return 4 + len(buf.getvalue())

    hb = size(std_msgs.UInt32(1))
    pose = geometry_msgs.PoseStamped()
    pose.header.frame_id = "world"
    assert hb == 8
    assert size(pose) == 81
    assert math.isclose(hb * 5.0, 40.0)
