"""Deterministic bag replay: the committed regression bags through the executor's pure core.

No ROS graph: the bag is read with rosbags, the delivered poses go into
:class:`trajectory_tracking.executor.Executor` at their recorded times, and its commands are
compared with the recorded ``cmd_vel`` tick by tick, within
:data:`trajectory_tracking.bag_replay.TOLERANCES` (median 1e-6, p99 1e-5 m/s and 1e-3 rad/s,
max 5e-3 m/s and 5e-2 rad/s; see there for what each covers). A failure means the executor now
computes different commands from the same inputs: its behaviour changed. Re-record with
``./rosenv rosrun trajectory_tracking rerecord_bags`` if that was intended.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Dict

import numpy as np
import pytest

from trajectory_tracking import bagio
from trajectory_tracking.bag_replay import TOLERANCES, recorded_status, replay, state_agreement, tick_times

BAGS = Path(__file__).resolve().parents[1] / "bags"
CASES = ["closed_loop", "intermittent"]


def load(name: str) -> Any:
    bag_path = BAGS / f"{name}.bag"
    side = json.loads(bag_path.with_suffix(".json").read_text(encoding="utf-8"))
    return bagio.read_bag(bag_path), side


@pytest.fixture(scope="module", params=CASES)
def case(request: pytest.FixtureRequest) -> Dict[str, Any]:
    bag, side = load(request.param)
    res = replay(bag, side["executor_params"], side["case"]["trajectory"])
    return {"name": request.param, "bag": bag, "side": side, "res": res, "summary": res.summary()}


def test_bags_are_small_and_complete() -> None:
    for name in CASES:
        p = BAGS / f"{name}.bag"
        assert p.stat().st_size < 1_000_000
        topics = bagio.bag_topics(p)
        for t in (bagio.CMD_VEL, bagio.DELIVERED_ZB, bagio.RAW_ZB, bagio.REFERENCE, bagio.STATUS,
                  bagio.TRANSMISSIONS, bagio.ODOM):
            assert topics[t][1] > 0, f"{name}: {t} empty"
        if name == "intermittent":
            assert topics[bagio.REQUEST][1] > 0


def test_replay_reproduces_the_recorded_commands(case: Dict[str, Any]) -> None:
    s = case["summary"]
    tol = TOLERANCES[case["side"]["case"]["controller"]]
    assert s["running_ticks"] > 1500  # ~18 s at 120 Hz, most of it running
    assert s["stamped_ticks"] > 0.9 * s["ticks"]  # tick times from the executor's own clock
    assert s["poses_accepted"] >= s["poses_fed"] - 2
    failed = {k: (s[k], v) for k, v in tol.items() if not s[k] <= v}
    assert not failed, f"{case['name']}: replay differs from the recording (value, tolerance): {failed}; {s}"


def test_replayed_states_match_the_status(case: Dict[str, Any]) -> None:
    """The replayed executor runs when the recorded one did (status messages, 10 Hz)."""
    agree = state_agreement(case["bag"], case["res"])
    assert agree["controllers"] == [case["side"]["case"]["controller"]]
    assert agree["running_statuses"] > 100
    assert agree["replay_running_fraction"] >= 0.97, agree


def test_tick_times_come_from_the_executor_clock(case: Dict[str, Any]) -> None:
    bag = case["bag"]
    t, stamped = tick_times(bag)
    lag = bag[bagio.CMD_VEL].t[stamped] - t[stamped]
    assert np.all(lag >= -1e-6)
    assert np.median(lag) < 0.005  # the recorder gets a command within ms of the tick
    assert np.all(np.diff(t) >= -1e-6)


@pytest.mark.parametrize("name,change", [("closed_loop", {"k_scale": 1.05}),
                                         ("intermittent", {"p": 0.35})])
def test_a_changed_controller_is_detected(name: str, change: Dict[str, float]) -> None:
    """The tolerances are tight enough to see a 5 % gain change or another trigger margin."""
    bag, side = load(name)
    params = dict(side["executor_params"])
    if "k_scale" in change:
        m = recorded_status(bag)[-1]
        params["k"] = m["k"] * change["k_scale"]
        params["m"] = m["m"]
    else:
        params.update(change)
    s = replay(bag, params, side["case"]["trajectory"]).summary()
    tol = TOLERANCES[side["case"]["controller"]]
    assert any(s[k] > v for k, v in tol.items()), s


def test_sidecar_matches_the_bag(case: Dict[str, Any]) -> None:
    side, bag = case["side"], case["bag"]
    last = recorded_status(bag)[-1]
    assert side["executor_params"]["controller"] == last["controller"]
    assert side["executor_params"]["trajectory"] == side["case"]["trajectory"]
    assert side["executor_params"]["start_on"] == "service"
    assert side["executor_params"]["reference_rate_hz"] > side["executor_params"]["rate_hz"]


@pytest.mark.parametrize("name", CASES)
def test_replay_after_the_clock_jumps_back(name: str) -> None:
    """A looping ``rosbag play``: the same executor replays the bag again after its clock went back.

    It must reset (zero velocity, never die) and then reproduce the recorded commands like a
    fresh executor.
    """
    from trajectory_tracking.bag_replay import _params
    from trajectory_tracking.executor import Executor
    from trajectory_tracking.trajectory import load as load_traj

    bag, side = load(name)
    ex = Executor(_params(side["executor_params"]), load_traj(side["case"]["trajectory"]))
    params, traj, t_max = side["executor_params"], side["case"]["trajectory"], bag.start + 8.0
    first = replay(bag, params, traj, t_max=t_max, executor=ex)
    assert first.summary()["running_ticks"] > 500
    second = replay(bag, params, traj, t_max=t_max, executor=ex)
    # the original executor saw the clock go back (the replay goes on in copies of it): a reset,
    # or a hold when the step was within clock_back_tolerance_s
    assert ex.counters.time_resets + ex.counters.clock_holds >= 1
    s = second.summary()
    tol = TOLERANCES[side["case"]["controller"]]
    assert s["running_ticks"] > 500, s
    failed = {k: (s[k], v) for k, v in tol.items() if not s[k] <= v}
    assert not failed, failed


def test_rerecord_metric_comparison_and_launch() -> None:
    from trajectory_tracking.cli.rerecord import CASES, TOPICS, _launch_text, compare_metrics

    old = {"rms_error_m": 0.008, "max_error_m": 0.045, "final_error_m": 0.002, "transmissions": 192}
    assert compare_metrics(dict(old), old) == []
    assert compare_metrics({**old, "rms_error_m": 0.0095}, old) == []  # within 3 mm + 30 %
    diffs = compare_metrics({**old, "rms_error_m": 0.02, "transmissions": 10}, old)
    assert len(diffs) == 2 and diffs[0].startswith("rms_error_m")
    text = _launch_text(CASES["intermittent"], Path("/tmp/x.bag"))
    assert '<arg name="controller" value="intermittent"/>' in text and "start_on: service" in text
    assert all(t in text for t in TOPICS) and "--lz4" not in text


def _receipt_run(tmp_path: Path, with_status: bool, zc_late_s: float = 0.35) -> Any:
    """A ``start_on: receipt`` run whose ``zc`` connection comes up ``zc_late_s`` after the ``zb`` one.

    The executor (``orientation`` heading, ``expect_zc`` as the node sets it) holds each early
    ``zb`` for its ``zc``, then refuses it unpaired (``zc_unpaired``), and starts only at the first
    tick after a pair agreed; the recorder got every pose. Written as the graph records it:
    ``cmd_vel`` and ``executor/tick`` per tick, the delivered poses, the status (``t_start_ros``).
    """
    from executor_sim import Sim, circle, make, start_pose  # test/unit/executor_sim.py

    traj = circle(duration=5.0)
    ex = make(traj=traj)
    ex.pairing.expect_zc = True
    delay, rate, lag = 0.013, 119.3, 2e-4
    sim = Sim(ex, start_pose(traj), delay=delay, rate=rate)
    t_up = sim.t + zc_late_s
    zb_rec, zc_rec = [], []
    on_pose, on_zc = ex.on_pose, ex.on_zc_pose

    def rec_pose(stamp: float, now: float, zb: Any, theta: Any = None, *a: Any, **kw: Any) -> bool:
        zb_rec.append((stamp, zb, theta))
        return on_pose(stamp, now, zb, theta, *a, **kw)

    def rec_zc(stamp: float, now: float, zc: Any, *a: Any, **kw: Any) -> bool:
        zc_rec.append((stamp, zc))
        return on_zc(stamp, now, zc, *a, **kw) if now >= t_up else True  # not connected yet

    ex.on_pose, ex.on_zc_pose = rec_pose, rec_zc  # type: ignore[method-assign]
    sim.run(4.0)
    status = ex.status(sim.t)
    assert status["rejected_zc_unpaired"] >= 2 and status["t_start_ros"] > t_up, status
    path = tmp_path / f"receipt_{with_status}.bag"
    with bagio.BagWriter(path) as w:
        for stamp, zb, theta in zb_rec:
            w.write_pose(bagio.DELIVERED_ZB, stamp + delay, zb[0], zb[1], yaw=theta, stamp=stamp)
        for stamp, zc in zc_rec:
            w.write_pose(bagio.DELIVERED_ZC, stamp + delay + 1e-5, zc[0], zc[1], stamp=stamp)
        for t, c in sim.cmds:
            w.write_twist(bagio.CMD_VEL, t + lag, c.v, c.w)
            w.write_header(bagio.TICK, t + lag + 1e-6, stamp=t)
        if with_status:
            w.write_status(sim.t, status, stamp=sim.t)
    return bagio.read_bag(path), traj


@pytest.mark.parametrize("dv_max,dw_max,dv_p50_without", [(1e-6, 1e-5, 1e-3)])
def test_receipt_start_replays_when_the_zc_connection_came_late(
        tmp_path: Path, dv_max: float, dw_max: float, dv_p50_without: float) -> None:
    """The recorded start (``t_start_ros``) keeps the replay from starting on poses the executor refused."""
    bag, traj = _receipt_run(tmp_path, with_status=True)
    res = replay(bag, {"controller": "robust"}, traj)
    assert res.summary()["stamped_ticks"] == len(res.t)
    assert res.dv.max() < dv_max and res.dw.max() < dw_max, (res.dv.max(), res.dw.max())
    # without the recorded start the replay starts on the first recorded zb, a mocap period or more
    # early: the reference runs that far ahead on every tick (|dv| ~ k v_r 0.1 s = 7e-3 m/s)
    bag2, _ = _receipt_run(tmp_path, with_status=False)
    res2 = replay(bag2, {"controller": "robust"}, traj)
    assert float(np.median(res2.dv)) > dv_p50_without, res2.summary()


def test_a_recording_s_parameters_name_the_controller_not_the_former_mode() -> None:
    """The replay refuses the former ``mode`` parameter, naming the renaming (sidecars: ``controller``)."""
    from trajectory_tracking.bag_replay import _params
    from trajectory_tracking.errors import ParameterError

    assert _params({"controller": "intermittent", "noise_w_max_radps": 0.1}).controller == "intermittent"
    with pytest.raises(ParameterError, match=r"^~mode was renamed to ~controller .*set controller: robust$"):
        _params({"mode": "closed_loop"})
