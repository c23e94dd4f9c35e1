"""Unit tests of the stop / pause / resume services' logic (run_control and the Executor, no ROS)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Tuple

import numpy as np
import pytest
from executor_sim import RATE, Sim, circle, make, start_pose  # test/unit/executor_sim.py

from trajectory_tracking.errors import ParameterError
from trajectory_tracking.executor import Command
from trajectory_tracking.run_control import STOPPED, SUSPENDED, RunControl
from trajectory_tracking.trajectory import Trajectory

TICK = 1.0 / RATE


def line(duration: float = 24.0, speed: float = 0.07, dt: float = 0.05) -> Trajectory:
    t = np.arange(0.0, duration + 1e-9, dt)
    return Trajectory.from_arrays(t, np.stack([speed * t, 0.0 * t], axis=1), source="test line")


def zero(c: Command) -> bool:
    return c.v == 0.0 and c.w == 0.0


# ---------------------------------------------------------------------- the pure state machine


@pytest.mark.parametrize("state", ["waiting", "ready", "finished", STOPPED, "error"])
def test_pause_is_refused_without_a_run(state: str) -> None:
    rc = RunControl()
    ans = rc.pause(state, "why", 1.0)
    assert not ans.ok and "nothing to pause" in ans.message and state in ans.message
    assert rc.suspension is None and rc.pauses == 0


@pytest.mark.parametrize("state", ["waiting", "ready", "running", "paused", "stale_pose", "finished",
                                   STOPPED, "error"])
def test_resume_is_refused_when_not_paused(state: str) -> None:
    ans, sus, shift = RunControl().resume(state, 5.0)
    assert not ans.ok and "not paused" in ans.message and sus is None and shift == 0.0


def test_pause_resume_shift_is_the_pause_duration_and_never_negative() -> None:
    rc = RunControl()
    assert rc.pause("running", "tracking", 10.0).ok
    again = rc.pause(SUSPENDED, "paused", 11.0)
    assert not again.ok and "already paused" in again.message
    assert rc.start_refusal(SUSPENDED) is not None and rc.start_refusal("running") is None
    ans, sus, shift = rc.resume(SUSPENDED, 12.5)
    assert ans.ok and sus is not None and (sus.state, sus.reason) == ("running", "tracking")
    assert shift == pytest.approx(2.5) and rc.paused_total_s == pytest.approx(2.5)
    assert rc.pause("stale_pose", "stale_pose", 20.0).ok
    _, _, shift = rc.resume(SUSPENDED, 19.0)  # the clock stepped back meanwhile
    assert shift == 0.0 and rc.pauses == 2


@pytest.mark.parametrize("state", ["waiting", "running", "paused", "stale_pose", SUSPENDED, "finished",
                                   STOPPED, "error"])
def test_stop_is_always_accepted(state: str) -> None:
    rc = RunControl()
    ans = rc.stop(state)
    assert ans.ok and ans.message
    assert rc.suspension is None


# ---------------------------------------------------------------------- on the executor


def test_pause_gives_zero_and_resume_continues_the_reference_shifted_by_the_pause() -> None:
    traj = circle(duration=12.0)
    ex = make(traj=traj)
    sim = Sim(ex, start_pose(traj, dx=0.03))
    sim.run(4.0)
    before = sim.cmds[-1][1]
    assert before.state == "running" and not zero(before)
    t_ref, ref = before.t, before.reference
    assert ex.pause(sim.t)[0]
    assert not ex.pause(sim.t)[0]  # already paused
    assert not ex.start(sim.t)[0]  # start does not resume a pause
    with pytest.raises(ParameterError):
        ex.set_trajectory(circle(), fatal=False)  # no new trajectory while paused
    n = len(sim.cmds)
    t_pause = sim.t
    sim.run(3.0)
    during = [c for _, c in sim.cmds[n:]]
    assert during and all(zero(c) and c.state == SUSPENDED for c in during)  # zero at the first tick
    assert all(c.t == pytest.approx(t_ref, abs=TICK + 1e-9) for c in during)  # τ frozen
    assert ex.status(sim.t)["t"] == pytest.approx(t_ref, abs=TICK + 1e-9)
    ok, msg = ex.resume(sim.t)
    assert ok and "resumed" in msg
    assert not ex.resume(sim.t)[0]  # not paused any more
    n = len(sim.cmds)
    sim.run(0.1)
    first = sim.cmds[n][1]
    assert first.state == "running" and not zero(first)
    # the reference continues where it stopped: no jump of v_r x 3 s
    assert first.t - t_ref <= 2 * TICK + 1e-9
    assert math.dist(first.reference, ref) <= traj.speed_max * 2 * TICK + 1e-6
    # (3.8) restarts from the error at the resume, holds, and the error converges again
    assert first.bound is not None and first.bound >= first.e_norm - 1e-9
    sim.run(20.0, until_state="finished")
    after = [c for _, c in sim.cmds[n:] if c.state == "running"]
    assert all(c.bound is None or c.e_norm <= c.bound + 1e-6 for c in after)
    assert after[-1].e_norm < 0.01
    # the run takes its duration plus the pause
    t0 = next(t for t, c in sim.cmds if c.state == "running")
    t_end = next(t for t, c in sim.cmds if c.state == "finished")
    assert t_end - t0 == pytest.approx(traj.duration + (sim.cmds[n][0] - t_pause), abs=3 * TICK)
    assert ex.counters.limit_violations == 0 and ex.run.pauses == 1


def test_stale_pose_during_a_pause_is_not_driven_on_at_resume() -> None:
    traj = circle()
    ex = make(traj=traj, pose_timeout_s=0.5)
    sim = Sim(ex, start_pose(traj))
    sim.run(3.0)
    assert ex.pause(sim.t)[0]
    sim.deliver = False  # the motion capture stops during the pause
    sim.run(2.0)
    assert ex.state == SUSPENDED and ex.counters.stale_events == 0  # the watchdog waits for the resume
    assert ex.resume(sim.t)[0]
    n = len(sim.cmds)
    sim.run(0.5)
    assert all(zero(c) and c.state == "stale_pose" for _, c in sim.cmds[n:])
    sim.deliver = True
    sim.run(1.0)
    assert sim.cmds[-1][1].state == "running" and not zero(sim.cmds[-1][1])


def test_stop_gives_zero_stays_stopped_and_start_or_a_new_trajectory_runs_again() -> None:
    traj = circle()
    ex = make(traj=traj)  # start_on: receipt
    sim = Sim(ex, start_pose(traj))
    sim.run(3.0)
    ok, msg = ex.stop()
    assert ok and "stopped" in msg and ex.state == STOPPED
    assert ex.stop() == (True, "already stopped")
    n = len(sim.cmds)
    sim.run(2.0)
    assert all(zero(c) and c.state == STOPPED for _, c in sim.cmds[n:])  # never starts by itself
    assert not ex.pause(sim.t)[0] and not ex.resume(sim.t)[0]
    ok, msg = ex.start(sim.t)
    assert ok, msg
    n = len(sim.cmds)
    sim.run(1.0)
    run = [c for _, c in sim.cmds[n:] if c.state == "running"]
    assert run and run[0].t < 2 * TICK + 1e-9 and not zero(run[-1])  # from the beginning again
    # a new trajectory on the topic (non-fatal) also runs after a stop
    assert ex.stop()[0]
    sim.run(0.5)
    x, y = sim.zb()
    t = np.arange(0.0, 5.0, 0.05)
    ex.set_trajectory(Trajectory.from_arrays(t, np.stack([x + 0.05 * t, y + 0.0 * t], axis=1),
                                             source="topic"), fatal=False)
    sim.run(1.0)
    assert sim.cmds[-1][1].state == "running"


def test_start_after_stop_is_refused_far_from_the_start() -> None:
    traj = line()
    ex = make(traj=traj, max_start_error_m=1.0)
    sim = Sim(ex, start_pose(traj))
    sim.run(17.0)  # 1.19 m along the line
    assert ex.stop()[0]
    sim.run(0.3)
    ok, msg = ex.start(sim.t)
    assert not ok and "max_start_error_m" in msg
    assert ex.state == STOPPED  # refused: still stopped, not in error
    sim.run(0.3)
    assert zero(sim.cmds[-1][1])


def test_pause_during_a_segment_stop_keeps_its_remaining_time() -> None:
    traj = circle(duration=6.0, segment_split=3.0)
    ex = make(traj=traj, segment_pause_s=1.0)
    sim = Sim(ex, start_pose(traj))
    sim.run(10.0, until_state="paused")
    t_seg = sim.t
    sim.run(0.4)
    t_pause = sim.t
    assert ex.pause(t_pause)[0]
    sim.run(2.0)
    t_resume = sim.t
    assert ex.resume(t_resume)[0] and ex.state == "paused"
    sim.run(2.0, until_state="running")
    # what was left of the segment stop at the pause (about 0.6 s), after the resume
    assert sim.t - t_resume == pytest.approx(1.0 - (t_pause - t_seg), abs=2 * TICK)


def test_intermittent_resume_waits_for_a_fresh_trigger() -> None:
    traj = circle(duration=30.0)
    kw = dict(epsilon_m=0.01, p=0.25, noise_v_max_mps=0.005, noise_w_max_radps=0.05)
    ex = make("intermittent", traj=traj, **kw)
    sim = Sim(ex, start_pose(traj, dx=0.05), on_request=True, noise=(0.004, 0.04))
    sim.run(5.0)
    assert ex.state == "running"
    assert ex.pause(sim.t)[0]
    sim.run(2.0)
    assert not any(c.request for _, c in sim.cmds[-int(RATE):])  # no measurement asked while paused
    triggers = ex.counters.triggers
    assert ex.resume(sim.t)[0]
    t_resume = sim.t
    n = len(sim.cmds)
    sim.run(2.0)
    cmds = sim.cmds[n:]
    assert cmds[0][1].request  # a measurement is requested at once
    first_trigger = next(t for t, c in cmds if c.trigger)
    assert all(zero(c) for t, c in cmds if t < first_trigger)  # zero until it is in
    assert first_trigger - t_resume < 0.3
    assert ex.counters.triggers >= triggers + 1
    trig = next(c for _, c in cmds if c.trigger)
    assert trig.bound is not None and trig.bound == pytest.approx(trig.e_norm, abs=1e-6)  # (4.14) at t_k


# ---------------------------------------------------------------------- node: the services and the loop


@pytest.mark.ros
def test_node_services_publish_zero_at_once_and_the_loop_drops_a_command_computed_before(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A stop arriving between the loop's command and its publication: only zeros go out."""
    import threading
    import types

    import rospy

    from trajectory_tracking.nodes import executor as node
    from trajectory_tracking.nodes import executor_services

    traj = circle()
    ex = make(traj=traj)
    sim = Sim(ex, start_pose(traj))
    sim.run(2.0)
    assert ex.state == "running"
    handlers = {}
    monkeypatch.setattr(rospy, "Service", lambda name, _t, h: handlers.setdefault(name, h))
    events = []
    monkeypatch.setattr(rospy, "Publisher", lambda name, *_a, **_k: types.SimpleNamespace(
        publish=lambda m: events.append((name, m.seq, m.stamp.to_sec(), m.frame_id))))
    monkeypatch.setattr(rospy, "get_time", lambda: sim.t)
    sent = []

    class InjectingLock:
        """The loop's publication lock; the first time, a service call comes in just before."""

        def __init__(self) -> None:
            self.lock, self.inject = threading.Lock(), None

        def __enter__(self) -> None:
            inject, self.inject = self.inject, None
            if inject is not None:
                th = threading.Thread(target=inject)
                th.start()
                th.join(5.0)
            self.lock.acquire()

        def __exit__(self, *_a: object) -> None:
            self.lock.release()

    class Fake(types.SimpleNamespace):
        def __getattr__(self, _name: str) -> None:  # what others add to the node later: unset
            return None

    lim = ex.limits
    fake = Fake(
        ex=ex, lock=threading.RLock(), pub_lock=InjectingLock(), stopping=False, run_epoch=0, limits=lim,
        pub_cmd=types.SimpleNamespace(publish=lambda m: sent.append((m.linear.x, m.angular.z))),
        last_tick_mono=None, period_stats=node.RollingStats(8), latency_stats=node.RollingStats(8),
        n_ticks=0, pose_seq=0, used_seq=0, pub_tick=None, latest_arrival_mono=None, req_seq=0,
        last_ref=sim.t, last_status=sim.t, last_markers=sim.t, reference_period=1e9, status_period=1e9,
        marker_period=1e9, finished_handled=True, _drain_log=lambda: None,
        publish_status=lambda _now: None, publish_markers=lambda _now, _cmd: None,
        pub_ref=types.SimpleNamespace(publish=lambda _m: None))
    executor_services.advertise(fake, lambda: node._twist(0.0, 0.0, lim))
    assert sorted(handlers) == ["executor/pause", "executor/resume", "executor/stop"]
    # a refused call publishes nothing
    resp = handlers["executor/resume"](None)
    assert not resp.success and "not paused" in resp.message and sent == [] and fake.run_epoch == 0
    # the loop computes a tracking command, the stop comes in before its publication
    fake.pub_lock.inject = lambda: sent.append(("answer", handlers["executor/stop"](None).success))
    node.ExecutorNode.tick(fake)
    assert sent[0] == (0.0, 0.0) and sent[1] == ("answer", True)  # zero before the answer
    assert sent[2] == (0.0, 0.0)  # the loop's command computed before the stop: replaced by zero
    assert ex.state == STOPPED and fake.run_epoch == 1
    sim.t += TICK
    node.ExecutorNode.tick(fake)
    assert sent[3] == (0.0, 0.0)
    # pause/resume on a run: zero at once on pause, nothing published by resume
    assert ex.start(sim.t)[0]
    sim.run(1.0)
    n = len(sent)
    assert handlers["executor/pause"](None).success and sent[n:] == [(0.0, 0.0)]
    assert handlers["executor/resume"](None).success and len(sent) == n + 1
    # the accepted calls, for the bags (the refused resume is not there)
    assert [(e[0], e[1], e[3]) for e in events] == [
        ("executor/run_control", 1, "executor/stop"), ("executor/run_control", 2, "executor/pause"),
        ("executor/run_control", 3, "executor/resume")]
    assert events[-1][2] == pytest.approx(sim.t, abs=1e-6)


# ---------------------------------------------------------------------- the bag replay


def _record_run(tmp_path: Path, events_topic: bool) -> Tuple[Any, Trajectory]:
    """A simulated run with a pause, a resume, a stop and a start, written as the graph records it."""
    from trajectory_tracking import bagio
    from trajectory_tracking.run_control import event_code

    traj = circle(duration=8.0)
    ex = make(traj=traj)
    # the poses arrive off the ticks' grid (the link's delay) and no tick falls on a sample of the
    # trajectory (119.3 Hz): the bag's nanosecond stamps then change no reference segment
    delay, rate = 0.013, 119.3
    sim = Sim(ex, start_pose(traj), delay=delay, rate=rate)
    poses = []
    on_pose = ex.on_pose

    def recording_on_pose(stamp: float, now: float, zb: Any, theta: Any = None, *a: Any, **kw: Any) -> bool:
        poses.append((stamp, now, zb, theta))
        return on_pose(stamp, now, zb, theta, *a, **kw)

    ex.on_pose = recording_on_pose  # type: ignore[method-assign]
    calls = []
    sim.run(2.0)
    for name, then in (("pause", 1.5), ("resume", 2.0), ("stop", 0.5), ("start", 2.0)):
        t_call = sim.t - 0.3 / rate  # between two ticks, as a service call comes in
        ok = ex.stop()[0] if name == "stop" else getattr(ex, name)(t_call)[0]
        assert ok, name
        calls.append((t_call, name))
        sim.run(then)
    lag = 2e-4  # the recorder's receive time after the executor's clock reading
    path = tmp_path / ("events.bag" if events_topic else "no_events.bag")
    with bagio.BagWriter(path) as w:
        for stamp, _now, zb, theta in poses:
            w.write_pose(bagio.DELIVERED_ZB, stamp + delay, zb[0], zb[1], yaw=theta, stamp=stamp)
        for t, c in sim.cmds:
            w.write_twist(bagio.CMD_VEL, t + lag, c.v, c.w)
            if c.reference is not None:
                w.write_point(bagio.REFERENCE, t + lag + 1e-6, c.reference[0], c.reference[1], stamp=t)
        if events_topic:
            for t_call, name in calls:
                w.write_header(bagio.RUN_CONTROL, t_call + lag, stamp=t_call, frame_id=f"executor/{name}",
                               seq=event_code(name))
    return bagio.read_bag(path), traj


def test_replay_applies_the_recorded_stop_pause_resume_and_start(tmp_path: Path) -> None:
    from trajectory_tracking.bag_replay import replay, run_control_events

    bag, traj = _record_run(tmp_path, events_topic=True)
    assert [n for _, n in run_control_events(bag) or []] == ["pause", "resume", "stop", "start"]
    res = replay(bag, {"controller": "robust"}, traj)
    states = set(res.states)
    assert {"running", SUSPENDED, STOPPED} <= states
    dv, dw = np.abs(res.v - res.v_rec), np.abs(res.w - res.w_rec)
    assert dv.max() < 1e-6 and dw.max() < 1e-5, (dv.max(), dw.max())
    # the same bag without the events does not replay: the topic is what makes it work
    bag2, _ = _record_run(tmp_path, events_topic=False)
    assert run_control_events(bag2) is None
    res2 = replay(bag2, {"controller": "robust"}, traj)
    assert np.abs(res2.v - res2.v_rec).max() > 0.01
