"""A bag recorded today replays to its own commands (the regression bags are old recordings).

One real run per case: ``roslaunch sim.launch record:=true`` (its own master on a free port,
``ROS_HOME`` a temporary folder, a short straight trajectory), then the bag alone goes through
:func:`trajectory_tracking.bag_replay.replay` with the parameters the executor wrote into its
``summary.json`` (``parameters``: every ``ExecutorParams`` field in force), and the replayed
commands must match the recorded ``cmd_vel`` within the tolerances of the committed bags
(:data:`trajectory_tracking.bag_replay.TOLERANCES`, as ``test_bag_replay.py``).

What this guards: whatever the executor starts to depend on must be in the bag or in the
parameters, and the replay must use it. Missed before (a fresh ``sim.launch`` bag did not
replay): the tick times of a run at the default ``reference_rate_hz`` (only executor/tick has
them all) and, with ``heading_source: orientation``, the ``zc`` stream (each ``zb`` waits for
its ``zc``, pose_pairing; the first ones are refused until a pair agreed).

Parameters (environment): ``TT_FRESH_REPLAY_CASES`` (comma-separated of :data:`CASES`, default
all), ``TT_FRESH_REPLAY_DEADLINE_S`` (per run, default :data:`DEADLINE_S`).
"""
import json
import os
import shutil
import signal
import socket
import subprocess
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(
    shutil.which("roslaunch") is None or "ROS_PACKAGE_PATH" not in os.environ,
    reason="roslaunch and a sourced workspace (./rosenv) are needed")

DEADLINE_S = float(os.environ.get("TT_FRESH_REPLAY_DEADLINE_S", "150"))
"""One run (startup on a loaded 2-core host, the trajectory, shutdown) ends within this [s]."""

TRAJECTORY_S = 6.0
"""Length of the recorded trajectory [s] (0.05 m/s along x)."""

CASES = {
    "closed_loop_orientation": ["mode:=closed_loop", "heading_source:=orientation"],
    "closed_loop_two_points": ["mode:=closed_loop", "heading_source:=two_points"],
    "intermittent": ["mode:=intermittent"],
}
SELECTED = [c.strip() for c in os.environ.get("TT_FRESH_REPLAY_CASES", ",".join(CASES)).split(",")
            if c.strip()]

MIN_RUNNING_FRACTION = 0.7
"""Of the recorded commands, at least this share replayed in state running (the run is most of the bag)."""


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _record(tmp: Path, args):
    ros_home = tmp / "home"
    traj = tmp / "line.csv"
    n = int(TRAJECTORY_S / 0.02)
    traj.write_text("t,x,y\n" + "".join(f"{0.02 * i:.2f},{0.5 + 0.001 * i:.4f},0.0\n" for i in range(n + 1)))
    env = dict(os.environ, ROS_HOME=str(ros_home))
    t0 = time.monotonic()
    proc = subprocess.Popen(["roslaunch", "-p", str(_free_port()), "trajectory_tracking", "sim.launch",
                             "record:=true", f"trajectory:={traj}", "output:=log", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env,
                            start_new_session=True)
    try:
        out, _ = proc.communicate(timeout=DEADLINE_S)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
        pytest.fail(f"sim.launch did not end within {DEADLINE_S} s:\n{out[-3000:]}")
    print(f"MEASURED fresh recording run: {time.monotonic() - t0:.1f} s")
    out_dir = ros_home / "trajectory_tracking"
    bags = sorted(out_dir.glob("run_*.bag"))
    assert len(bags) == 1, f"bags under {out_dir}: {bags}\n{out[-2000:]}"
    summary = json.loads((out_dir / "summary.json").read_text(encoding="utf-8"))
    return bags[0], summary


@pytest.mark.parametrize("case", SELECTED)
def test_a_fresh_recording_replays_to_its_own_commands(case, tmp_path):
    from trajectory_tracking import bagio
    from trajectory_tracking.bag_replay import TOLERANCES, replay, state_agreement

    assert case in CASES, f"unknown case {case!r}; known: {', '.join(CASES)}"
    bag_path, summary = _record(tmp_path, CASES[case])
    params = summary["parameters"]
    bag = bagio.read_bag(bag_path)
    assert bagio.TICK in bag.data, "executor/tick not recorded"
    res = replay(bag, params, summary["trajectory"])
    s = res.summary()
    print(f"MEASURED fresh replay {case}: " + json.dumps({k: v for k, v in s.items()}, default=float))
    assert s["stamped_ticks"] >= 0.99 * s["ticks"], f"tick times: {s}"
    assert s["running_ticks"] >= MIN_RUNNING_FRACTION * s["ticks"], s
    tol = TOLERANCES[params["mode"]]
    failed = {k: (s[k], v) for k, v in tol.items() if not s[k] <= v}
    assert not failed, f"{case}: fresh bag, replay differs (value, tolerance): {failed}; {s}"
    agree = state_agreement(bag, res)
    assert agree["replay_running_fraction"] >= 0.97, agree
