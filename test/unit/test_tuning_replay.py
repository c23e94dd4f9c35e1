"""A bag with a mid-run live change of ``k`` replays to its own commands, the change applied at its tick.

One real run: ``roslaunch sim.launch record:=true`` (its own master on a free port, ``ROS_HOME`` a
temporary folder, a 15 s line, closed loop) and, next to it, ``tuning_client.py``: once the run
is under way, a change of ``k`` the executor refuses ((2.18) broken), then ``k -> K_FACTOR k``
(accepted), through ``/executor/tuning`` as ``test/rostest/reconfigure.test`` does. The bag alone
then goes through :func:`trajectory_tracking.bag_replay.replay` with the run's starting
parameters: the replayed commands, before and after the change, must match the recorded
``cmd_vel`` within :data:`trajectory_tracking.bag_replay.TOLERANCES`, with exactly one change
applied (neither the server's initial configuration nor its answer to the refusal counts), at
the recorded stamp; and the same bag replayed with the tuning left out (``tuning=False``) must
fail those tolerances on the ticks after the change. Without ROS: the pairing on hand-made
configurations, and a simulated run (``executor_sim``) with a refused and an accepted change of
``k`` written to a bag (the accepted change's configuration received a tick late) replays to
1e-9 with the change and not without it.

Parameters (environment): ``TT_TUNING_REPLAY_DEADLINE_S`` (per run, :data:`DEADLINE_S`),
``TT_TUNING_REPLAY_ATTEMPTS`` (:data:`ATTEMPTS`).
"""
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from launch_util import finish_launch, free_port, start_sim_launch  # test/unit/launch_util.py

DEADLINE_S = float(os.environ.get("TT_TUNING_REPLAY_DEADLINE_S", "150"))
"""One run (startup on a loaded 2-core host, the trajectory, shutdown) ends within this [s]."""

TRAJECTORY_S = 15.0
"""Length of the recorded trajectory [s] (0.05 m/s along x; sim.launch starts 5 cm off)."""

AFTER_S = 4.0
"""The change is made once the run is this far in [s] (the error has not vanished: k matters)."""

K_FACTOR = 0.5
"""The accepted change: ``k -> K_FACTOR k``."""

ATTEMPTS = int(os.environ.get("TT_TUNING_REPLAY_ATTEMPTS", "2"))
"""Recordings until one replays within the tolerances (a loaded host: see test_fresh_replay.py);
the medians must hold on every attempt."""

MIN_AFTER_TICKS = 600
"""Recorded commands after the change, at least (5 s at 120 Hz would be 600+)."""

CLIENT = Path(__file__).with_name("tuning_client.py")

needs_ros = pytest.mark.skipif(
    shutil.which("roslaunch") is None or "ROS_PACKAGE_PATH" not in os.environ,
    reason="roslaunch and a sourced workspace (./rosenv) are needed")


def _record(tmp: Path):
    tmp.mkdir(parents=True, exist_ok=True)
    ros_home = tmp / "home"
    traj = tmp / "line.csv"
    n = int(TRAJECTORY_S / 0.02)
    traj.write_text("t,x,y\n" + "".join(f"{0.02 * i:.2f},{0.5 + 0.001 * i:.4f},0.0\n" for i in range(n + 1)))
    port = free_port()
    env = dict(os.environ, ROS_HOME=str(ros_home), ROS_MASTER_URI=f"http://127.0.0.1:{port}")
    t0 = time.monotonic()
    proc = start_sim_launch(str(traj), env, ["controller:=robust"], port=port)
    client = subprocess.Popen([sys.executable, str(CLIENT), "--after-s", str(AFTER_S), "--k-factor",
                               str(K_FACTOR), "--wait-s", str(DEADLINE_S / 2)],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env,
                              start_new_session=True)
    try:
        out = finish_launch(proc, DEADLINE_S)
    except BaseException:  # the launch did not end (pytest.fail): the client goes too
        client.kill()
        raise
    try:
        c_out, _ = client.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        client.kill()
        c_out, _ = client.communicate()
    print(f"MEASURED tuning recording run: {time.monotonic() - t0:.1f} s")
    lines = [ln for ln in c_out.splitlines() if ln.startswith("{")]
    assert client.returncode == 0 and lines, f"tuning client: rc {client.returncode}:\n{c_out[-2000:]}"
    changes = json.loads(lines[-1])
    out_dir = ros_home / "trajectory_tracking"
    bags = sorted(out_dir.glob("run_*.bag"))
    assert len(bags) == 1, f"bags under {out_dir}: {bags}\n{out[-2000:]}"
    summary = json.loads((out_dir / "summary.json").read_text(encoding="utf-8"))
    return bags[0], summary, changes


def _starting_params(summary):
    """The run's parameters at its start: the summary's are those at its end (k fixed by the change);
    sim.launch sets neither gain (both tuned by (2.18) for the trajectory, ``k_used`` at the start)."""
    params = dict(summary["parameters"])
    params["k"] = params["m"] = None
    return params


@needs_ros
def test_a_recorded_tuning_change_replays_at_its_tick(tmp_path):
    from trajectory_tracking import bagio
    from trajectory_tracking.bag_replay import TOLERANCES, replay
    from trajectory_tracking.bag_tuning import tuning_updates

    for attempt in range(1, ATTEMPTS + 1):
        bag_path, summary, changes = _record(tmp_path / str(attempt))
        print(f"MEASURED tuning client, attempt {attempt}: {json.dumps(changes)}")
        # the live executor refused the first change and took the second
        assert changes["after_refused"] == pytest.approx(changes["k0"]), changes
        assert changes["after_accepted"] == pytest.approx(changes["accepted_k"]), changes
        params = _starting_params(summary)
        tol = TOLERANCES[params["controller"]]
        bag = bagio.read_bag(bag_path)
        ups = tuning_updates(bag)
        print(f"MEASURED parameter_updates: {len(ups)} messages, k = {[u['k'] for _, u in ups]}")
        res = replay(bag, params, summary["trajectory"])
        s = res.summary()
        print(f"MEASURED tuning replay, attempt {attempt}: " + json.dumps(s, default=float))
        assert s["dv_p50"] <= tol["dv_p50"] and s["dw_p50"] <= tol["dw_p50"], s
        if all(s[k] <= v for k, v in tol.items()):
            break
    # one change (not the initial configuration, not the refusal's answer), k as the client set it
    assert len(res.tuned) == 1, (res.tuned, res.notes)
    t_change, applied = res.tuned[0]
    assert applied == {"k": pytest.approx(changes["accepted_k"])}, applied
    failed = {k: (s[k], v) for k, v in tol.items() if not s[k] <= v}
    assert not failed, f"replay with the tuning differs (value, tolerance): {failed}; {s}"
    after = res.t >= t_change
    assert int(np.sum(after)) >= MIN_AFTER_TICKS, (int(np.sum(after)), s)
    dv_after, dw_after = res.dv[after], res.dw[after]
    print(f"MEASURED with tuning, {int(np.sum(after))} ticks after the change at {t_change:.3f} s: "
          f"|dv| p50 {np.median(dv_after):.3g} max {np.max(dv_after):.3g} m/s, "
          f"|dw| p50 {np.median(dw_after):.3g} max {np.max(dw_after):.3g} rad/s")
    # the same bag without the change: the ticks after it no longer match (the test can fail)
    off = replay(bag, params, summary["trajectory"], tuning=False)
    so = off.summary()
    assert not off.tuned
    dv_off = off.dv[off.t >= t_change]
    print(f"MEASURED tuning ignored: after the change |dv| p50 {np.median(dv_off):.3g} max "
          f"{np.max(dv_off):.3g} m/s; whole bag " + json.dumps(so, default=float))
    assert np.median(dv_off) > tol["dv_p50"], "ignoring the change should break the median after it"
    assert any(so[k] > v for k, v in tol.items()), so


class _Stub:
    """What TuningReplay reads and calls of an executor."""

    def __init__(self, params, k, m):
        self.params, self.k, self.m = params, k, m
        self.calls = []

    def apply_tuning(self, changes, now_s):
        self.calls.append((now_s, dict(changes)))
        self.k = changes.get("k", self.k)
        return True, "ok"


def test_pairing_skips_the_initial_configuration_and_a_refusal():
    from trajectory_tracking.bag_tuning import TuningReplay, unstamped_changes
    from trajectory_tracking.executor import ExecutorParams
    from trajectory_tracking.reconfigure import TUNABLE

    p = ExecutorParams()
    ex = _Stub(p, 1.0, 0.1)
    base = {n: getattr(p, n) for n in TUNABLE}
    base.update(k=1.0, m=0.1)
    updates = [(0.5, dict(base)),              # the server's initial configuration: in force
               (3.02, dict(base)),             # the answer to a refused change (old values)
               (3.04, dict(base, k=0.5)),      # the accepted change's answer, received late
               (6.0, dict(base, k=0.25))]      # a second change
    tr = TuningReplay(updates)
    assert tr.apply(ex, 3.0) == {"k": 0.5}      # the event of the first accepted change
    assert tr.apply(ex, 5.99) == {"k": 0.25}
    assert ex.calls == [(3.0, {"k": 0.5}), (5.99, {"k": 0.25})] and not tr.notes
    assert tr.apply(ex, 7.0) is None and "no recorded configuration" in tr.notes[0]
    # without events (an older bag): the changes are found, for the notes
    assert unstamped_changes(updates) == [(3.04, {"k": 0.5}), (6.0, {"k": 0.25})]


def _simulated_bag(tmp_path: Path, k_factor: float):
    """A simulated run (no ROS) with a refused and an accepted change of k, written as the graph would."""
    from executor_sim import Sim, circle, make, start_pose  # test/unit/executor_sim.py

    from trajectory_tracking import bagio
    from trajectory_tracking.reconfigure import values_in_force
    from trajectory_tracking.run_control import event_code

    traj = circle(duration=8.0)
    ex = make(traj=traj)
    delay, rate, lag = 0.013, 119.3, 2e-4  # off the ticks' grid (test_run_control.py); recorder lag
    sim = Sim(ex, start_pose(traj), delay=delay, rate=rate)
    poses = []
    on_pose = ex.on_pose

    def recording_on_pose(stamp, now, zb, theta=None, *a, **kw):
        poses.append((stamp, zb, theta))
        return on_pose(stamp, now, zb, theta, *a, **kw)

    ex.on_pose = recording_on_pose
    configs = [(sim.t, values_in_force(ex))]  # the server's initial configuration
    sim.run(2.0)
    k0 = ex.k
    ok, _ = ex.apply_tuning({"k": 100.0 * k0}, sim.t)  # at a tick's start, as the loop does
    assert not ok
    configs.append((sim.t + 0.004, values_in_force(ex)))  # the refusal's answer: the old values
    sim.run(1.0)
    t_change = sim.t
    ok, _ = ex.apply_tuning({"k": k_factor * k0}, t_change)
    assert ok
    configs.append((t_change + 0.012, values_in_force(ex)))  # received a tick later
    sim.run(3.0)
    path = tmp_path / "tuning.bag"
    with bagio.BagWriter(path) as w:
        for stamp, zb, theta in poses:
            w.write_pose(bagio.DELIVERED_ZB, stamp + delay, zb[0], zb[1], yaw=theta, stamp=stamp)
        for t, c in sim.cmds:
            w.write_twist(bagio.CMD_VEL, t + lag, c.v, c.w)
            if c.reference is not None:
                w.write_point(bagio.REFERENCE, t + lag + 1e-6, c.reference[0], c.reference[1], stamp=t)
        w.write_header(bagio.RUN_CONTROL, t_change + lag, stamp=t_change, frame_id="executor/tuning",
                       seq=event_code("tuning"))
        for t, values in configs:
            w.write_config(bagio.TUNING_UPDATES, t, values)
    return bagio.read_bag(path), traj, t_change, k0


def test_a_simulated_tuning_change_replays_and_fails_without_it(tmp_path):
    from trajectory_tracking.bag_replay import TOLERANCES, replay

    bag, traj, t_change, k0 = _simulated_bag(tmp_path, K_FACTOR)
    res = replay(bag, {"controller": "robust"}, traj)
    assert len(res.tuned) == 1 and res.tuned[0][1] == {"k": K_FACTOR * k0}, (res.tuned, res.notes)
    assert res.tuned[0][0] == pytest.approx(t_change, abs=1e-6) and not res.notes
    after = res.t >= t_change - 1e-6
    print(f"MEASURED simulated tuning replay: max |dv| {res.dv.max():.3g} m/s, |dw| {res.dw.max():.3g} rad/s "
          f"over {len(res.t)} ticks ({int(after.sum())} after the change)")
    assert res.dv.max() < 1e-9 and res.dw.max() < 1e-8, (res.dv.max(), res.dw.max())
    off = replay(bag, {"controller": "robust"}, traj, tuning=False)
    tol = TOLERANCES["robust"]
    print(f"MEASURED simulated, tuning left out: after the change |dv| p50 {np.median(off.dv[after]):.3g} "
          f"max {off.dv[after].max():.3g} m/s; before it max {off.dv[~after].max():.3g}")
    assert off.dv[~after].max() < 1e-9  # the same replay up to the change
    assert np.median(off.dv[after]) > tol["dv_p50"]
