"""Unit tests of the executor's outputs (status, run files) and of its node (ROS-marked ones)."""

from __future__ import annotations

import json
import re
from typing import List, Tuple

import numpy as np
import pytest
from executor_sim import Sim, circle, make, start_pose  # test/unit/executor_sim.py

from trajectory_tracking.errors import TrajectoryTooFastError
from trajectory_tracking.executor import (
    RollingStats,
    to_json,
    write_run_outputs,
)

# ---------------------------------------------------------------------- outputs


def test_status_and_outputs(tmp_path: object) -> None:
    traj = circle(duration=2.0)
    ex = make(traj=traj)
    sim = Sim(ex, start_pose(traj, dx=0.01))
    sim.run(2.5)
    st = ex.status(sim.t)
    for key in ("state", "t", "e_norm", "bound", "transmissions_used", "rejected_poses", "rate_hz"):
        assert key in st
    paths = write_run_outputs(ex, str(tmp_path), extra={"rate_hz_achieved": 120.0}, figure=True)
    head = open(paths["csv"]).readline().strip().split(",")
    assert head[:4] == ["t", "ros_time", "ref_x", "ref_y"] and "trigger" in head
    summ = json.load(open(paths["summary"]))
    assert summ["velocity_limit_violations"] == 0 and summ["rate_hz_achieved"] == 120.0
    assert open(paths["figure"], "rb").read(4) == b"\x89PNG"


def test_status_carries_the_parameters_a_report_needs() -> None:
    """STATUS_PARAMS with the gains: the report checks (2.15), (3.8), (4.14), (4.25) from a bag."""
    traj = circle(duration=2.0)
    given = {"epsilon_m": 0.04, "v_max_mps": 0.2, "w_max_radps": 2.5, "l_m": 0.05, "p": 0.3,
             "noise_v_max_mps": 0.02, "noise_w_max_radps": 0.15, "delay_s": 0.1, "delay_bound_s": 0.08}
    ex = make("intermittent", traj=traj, k=1.5, m=0.05, **given)
    st = ex.status(0.0)
    assert {key: st[key] for key in given} == given
    assert (st["controller"], st["k"], st["m"]) == ("intermittent", 1.5, 0.05)
    json.loads(to_json(st))
    # the constant part is built once and is not shared with the caller's dictionaries
    st["p"] = 0.9
    assert ex.status(1.0)["p"] == 0.3
    # tuned gains are the ones in force
    st = make(traj=traj).status(0.0)
    assert st["k"] == 1.0 and st["m"] > 0 and st["p"] == 0.25 and st["controller"] == "robust"


def test_open_loop_waits_for_the_start_pose_or_the_service() -> None:
    traj = circle(duration=2.0)
    ex = make("open_loop", traj=traj)
    assert ex.command(5.0).state == "waiting"
    assert ex.command(6.0).state == "waiting"
    ok, msg = ex.start(6.0)
    assert ok and "no pose" in msg
    c = ex.command(6.01)
    assert c.state == "running" and c.estimate == pytest.approx(tuple(traj.xy[0]))


def test_a_late_pose_callback_is_not_a_clock_jump() -> None:
    traj = circle()
    ex = make(traj=traj)
    sim = Sim(ex, start_pose(traj))
    sim.run(1.0)
    zb = sim.zb()
    assert ex.on_pose(sim.t - 0.05, sim.t - 0.01, zb, sim.th)  # clock read 10 ms before the last tick
    assert ex.counters.time_resets == 0 and ex.state == "running"


def test_a_too_fast_topic_trajectory_is_only_refused() -> None:
    ex = make(traj=circle())
    with pytest.raises(TrajectoryTooFastError):
        ex.set_trajectory(circle(duration=5.0, speed=0.5), fatal=False)
    assert ex.state == "waiting" and ex.trajectory is not None


# The node tests need ROS (rospy and the message packages, Debian python3-rospy etc.): they are
# marked `ros` (the Python 3.8 core run deselects them) and import it outright. Never an
# importorskip here: a broken import of the package's own node module must fail these tests.


@pytest.mark.ros
def test_trajectory_from_path_message() -> None:
    import rospy
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path

    from trajectory_tracking.nodes.executor import trajectory_from_path

    path = Path()
    for i in range(5):
        ps = PoseStamped()
        ps.header.stamp = rospy.Time.from_sec(100.0 + 0.5 * i)
        ps.pose.position.x, ps.pose.position.y = 0.1 * i, 0.0
        path.poses.append(ps)
    traj = trajectory_from_path(path)
    assert traj.t[0] == 0.0 and traj.t_end == pytest.approx(2.0)
    assert traj.speed_max == pytest.approx(0.2)
    path.poses = path.poses[:1]
    with pytest.raises(Exception, match="at least two"):
        trajectory_from_path(path)


# ---------------------------------------------------------------------- node: XML-RPC shutdown patch


@pytest.mark.ros
def test_zero_before_xmlrpc_shutdown_wraps_and_degrades_safely(monkeypatch: pytest.MonkeyPatch) -> None:
    """The patch of rospy internals: hook first, original after; missing internals: no patch."""
    import types

    import rospy.impl

    from trajectory_tracking.nodes import executor as node
    calls: List[object] = []

    class Handler:
        def shutdown(self, caller_id: str, msg: str = "") -> Tuple[int, str, int]:
            calls.append(("orig", caller_id, msg))
            return 1, "shutdown", 0

    fake = types.SimpleNamespace(ROSHandler=Handler)
    monkeypatch.setattr(rospy.impl, "masterslave", fake, raising=False)
    assert node.zero_before_xmlrpc_shutdown(lambda: calls.append("hook"))
    assert node.zero_before_xmlrpc_shutdown(lambda: calls.append("hook"))  # twice: wraps the original once
    assert Handler().shutdown("/rosnode", "bye") == (1, "shutdown", 0)
    assert calls == ["hook", ("orig", "/rosnode", "bye")]
    calls.clear()

    def boom() -> None:
        raise RuntimeError("publisher gone")

    assert node.zero_before_xmlrpc_shutdown(boom)
    assert Handler().shutdown("/rosnode") == (1, "shutdown", 0)  # a failing hook: shutdown still runs
    assert calls == [("orig", "/rosnode", "")]
    # rospy without ROSHandler.shutdown, or without ROSHandler: nothing patched, False
    class Bare:
        pass

    monkeypatch.setattr(rospy.impl, "masterslave", types.SimpleNamespace(ROSHandler=Bare))
    assert not node.zero_before_xmlrpc_shutdown(lambda: None)
    assert not hasattr(Bare, "shutdown")
    monkeypatch.setattr(rospy.impl, "masterslave", types.SimpleNamespace())
    assert not node.zero_before_xmlrpc_shutdown(lambda: None)
    # the real rospy class has it (restored after the test)
    monkeypatch.undo()
    from rospy.impl import masterslave

    monkeypatch.setattr(masterslave.ROSHandler, "shutdown", masterslave.ROSHandler.shutdown)
    assert node.zero_before_xmlrpc_shutdown(lambda: None)
    assert masterslave.ROSHandler.shutdown._tt_original is not None


# ---------------------------------------------------------------------- node: final clamp, parameters


@pytest.mark.ros
def test_node_every_cmd_vel_goes_through_the_clamp(monkeypatch: pytest.MonkeyPatch) -> None:
    """The node builds every cmd_vel with ``_twist`` (model.clamp_command): tick, zeros, shutdown, error."""
    import inspect
    import re
    import threading
    import types

    from trajectory_tracking.model import RobotLimits
    from trajectory_tracking.nodes import executor as node
    lim = RobotLimits(v_max=0.22, w_max=2.84, l=0.0476)
    for (v, w), (ve, we) in {(1.0, -5.0): (0.22, -2.84), (float("nan"), float("inf")): (0.0, 0.0),
                             (-0.1, 0.5): (-0.1, 0.5), (0.0, 0.0): (0.0, 0.0)}.items():
        msg = node._twist(v, w, lim)
        assert (msg.linear.x, msg.angular.z) == (ve, we)
    # statically: a Twist is built only in _twist, and every cmd_vel publication is a _twist, in
    # every module of the node (the subscriptions, the publications, the loop, the end of a run)
    from trajectory_tracking.nodes import executor_end, executor_loop, executor_publish
    src = "".join(inspect.getsource(mod) for mod in (node, executor_publish, executor_loop, executor_end))
    assert src.count("Twist()") == 1
    cmd_pubs = re.findall(r"(?:pub_cmd|\bpub)\.publish\(([^\n]*)", src)
    assert len(cmd_pubs) == 4 and all(a.startswith("_twist(") for a in cmd_pubs), cmd_pubs
    # the shutdown path: zeros through the clamp, once (the second hook publishes nothing)
    sent: List[Tuple[float, float]] = []
    fake = types.SimpleNamespace(
        pub_lock=threading.Lock(), stopping=False, done=threading.Event(), limits=lim,
        pub_cmd=types.SimpleNamespace(publish=lambda m: sent.append((m.linear.x, m.angular.z))))
    fake.publish_zero = lambda times=3, spacing_s=0.02: node.ExecutorNode.publish_zero(fake, times, 0.0)
    node.ExecutorNode.on_shutdown(fake)
    node.ExecutorNode.on_shutdown(fake)
    assert sent == [(0.0, 0.0)] * 5 and fake.stopping and fake.done.is_set()


@pytest.mark.ros
def test_node_loop_parameters_out_of_range_are_errors(monkeypatch: pytest.MonkeyPatch) -> None:
    """Out-of-range loop parameters name the parameter (no silent clamp); throttles after a clock jump."""
    import rospy

    from trajectory_tracking.errors import TrackingError
    from trajectory_tracking.nodes import executor as node
    for name, value, want in [("catchup_s", -0.1, ">= 0"), ("phase_lock_max_us", -150.0, ">= 0"),
                              ("pull_in_us", -1.0, ">= 0"), ("phase_lock_target_us", float("nan"), "finite"),
                              ("status_rate_hz", 0.0, "> 0"), ("marker_rate_hz", -2.0, "> 0"),
                              ("loop", "fast", "one of monotonic, rate, timer"),
                              ("catchup_margin_us", 0.0, "> 0"),
                              ("catchup_margin_us", 9000.0, "<= the period"),
                              ("phase_lock_gain", 1.5, "<= 1"), ("phase_lock_gain", 0.0, "> 0")]:
        values = {"~" + name: value}
        monkeypatch.setattr(rospy, "get_param", lambda n, default=None, v=values: v.get(n, default))
        monkeypatch.setattr(rospy, "has_param", lambda n, v=values: n in v)
        # the node's own parameters are read before any publisher or subscriber is made
        with pytest.raises(TrackingError, match=rf"^~{name}: must be {re.escape(want)}"):
            node.ExecutorNode(None, None)
    # status/reference/marker throttles: due after the period, and at once after a backwards jump
    assert node._due(10.1, 10.0, 0.1 - 1e-12) and not node._due(10.05, 10.0, 0.1)
    assert node._due(9.5, 10.0, 0.1)


def test_rolling_stats_percentiles_at_once() -> None:
    """``percentiles`` (the node's 10 Hz status) equals the single-percentile calls, also centred."""
    rng = np.random.default_rng(3)
    st = RollingStats(500)
    assert st.percentiles((50, 99)) is None
    for x in rng.normal(1 / 120, 1e-4, 800):
        st.add(float(x))
    st.add(float("nan"))  # ignored
    kept = np.array(list(st._buf))
    assert kept.size == 500
    assert st.percentiles((50, 99, 100)) == [st.percentile(50), st.percentile(99), st.percentile(100)]
    jit = st.percentiles((50, 99, 100), center=1 / 120)
    assert jit == [float(np.percentile(np.abs(kept - 1 / 120), q)) for q in (50, 99, 100)]


@pytest.mark.ros
@pytest.mark.parametrize("params,want", [
    ({"~cmd_vel_topic": 5}, "~cmd_vel_topic: must be a non-empty legal ROS topic name"),
    ({"~k": -1.0}, "k: must be > 0"),
    ({"~catchup_s": -1.0}, "~catchup_s: must be >= 0"),
    ({"~mode": "closed_loop"}, "~mode was renamed to ~controller (closed_loop -> robust, intermittent ->"),
    ({"~mode": "intermittent", "~controller": "intermittent"}, "set controller: intermittent"),
])
def test_node_bad_parameter_exits_2_publishing_only_clamped_zeros(
    monkeypatch: pytest.MonkeyPatch, params: dict, want: str
) -> None:
    """``main`` with a bad parameter: exit status 2, the error names it, only zeros on ``cmd_vel``."""
    import rospy

    from trajectory_tracking.nodes import executor as node
    sent: List[Tuple[str, float, float]] = []
    fatal: List[str] = []

    class Pub:
        def __init__(self, name: str, *_a: object, **_k: object) -> None:
            self.name = name

        def get_num_connections(self) -> int:
            return 1

        def publish(self, msg: object) -> None:
            if hasattr(msg, "linear"):
                sent.append((self.name, msg.linear.x, msg.angular.z))  # type: ignore[attr-defined]

    monkeypatch.setattr(rospy, "init_node", lambda *a, **k: None)
    monkeypatch.setattr(rospy, "Publisher", Pub)
    monkeypatch.setattr(rospy, "get_param", lambda n, default=None: params.get(n, default))
    monkeypatch.setattr(rospy, "has_param", lambda n: n in params)
    monkeypatch.setattr(rospy, "get_name", lambda: "/executor")
    monkeypatch.setattr(rospy, "logfatal", lambda fmt, *a: fatal.append(fmt % a))
    monkeypatch.setattr(rospy, "is_shutdown", lambda: False)
    monkeypatch.setattr(node.time, "sleep", lambda s: None)
    assert node.main([]) == node.EXIT_ERROR
    assert len(fatal) == 1 and want in fatal[0] and "robot kept stopped" in fatal[0]
    assert sent and all(s == ("cmd_vel", 0.0, 0.0) for s in sent)


@pytest.mark.ros
def test_the_run_outputs_are_written_without_the_lock(monkeypatch: pytest.MonkeyPatch,
                                                      tmp_path: object) -> None:
    """The end of a run copies it under the node's lock and writes the files after releasing it.

    The loop (which takes that lock every tick) goes on meanwhile; the node waits for the files
    before it exits (``join_finish``).
    """
    import threading
    import time
    import types
    from typing import Any, Dict

    import rospy

    from trajectory_tracking.executor import RunOutputs
    from trajectory_tracking.nodes import executor_end

    traj = circle()
    ex = make(traj=traj)
    Sim(ex, start_pose(traj)).run(3.0)
    lock = threading.RLock()
    seen: List[bool] = []

    def slow_write(run: Any, out: str, extra: Any = None) -> Dict[str, str]:
        got: List[bool] = []
        def other_thread() -> None:  # a tick's lock, taken from the loop's thread
            got.append(lock.acquire(timeout=0.5))
            if got[-1]:
                lock.release()

        th = threading.Thread(target=other_thread)
        th.start()
        th.join()
        seen.append(got == [True] and isinstance(run, RunOutputs) and len(run.records) == len(ex.records))
        time.sleep(0.3)  # matplotlib's seconds, shortened
        return {}

    monkeypatch.setattr(executor_end, "write_run_outputs", slow_write)
    monkeypatch.setattr(rospy, "get_time", lambda: 10.0)
    fake = types.SimpleNamespace(lock=lock, ex=ex, output_dir=str(tmp_path), exit_on_finish=False,
                                 done=threading.Event(), finish_thread=None,
                                 publish_zero=lambda *a, **k: None, status_dict=lambda now: {})
    fake.finish = lambda: executor_end.RunEnd.finish(fake)
    fake._finish_after = lambda prev: executor_end.RunEnd._finish_after(fake, prev)
    executor_end.RunEnd.start_finish(fake)
    first = fake.finish_thread
    executor_end.RunEnd.start_finish(fake)  # a second end waits for the first one's files
    assert fake.finish_thread is not first
    t0 = time.monotonic()
    with lock:  # what a tick does: not blocked by the writing
        assert time.monotonic() - t0 < 0.2
    executor_end.RunEnd.join_finish(fake, 5.0)
    assert not fake.finish_thread.is_alive() and not first.is_alive() and seen == [True, True]
