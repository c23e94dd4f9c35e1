"""A zb pose waits for the zc of its frame (trajectory_tracking.pose_pairing + Executor).

Swapped bodies (the zc body on the zb topic and zb on zc, or the zc body on both) are refused
before any command uses them, whatever the order the two samples arrive in; a good pair is
accepted when its zc comes; a zb whose zc the link lost is gated unpaired after
``zc_pair_wait_s``. The swapped-body tests fail with the wait off (``zc_pair_wait_s: 0``: the
zb is gated before its zc arrives), which the last test shows.
"""

from __future__ import annotations

import math
from typing import Any, Dict, Tuple

import pytest
from test_gates import circle, quat

from trajectory_tracking.errors import ParameterError
from trajectory_tracking.executor import Executor, ExecutorParams
from trajectory_tracking.model import BURGER
from trajectory_tracking.pose_pairing import ZC_STREAM_S, HeldPose, PairWait

L = BURGER.l
T0 = 1000.0
RATE_HZ = 240.0  # the mocap's rate in the runs that showed the gap
ZC_LAG_S = 0.4e-3  # zc after its zb, as the link delivers one frame


def bodies(t: float) -> Tuple[Tuple[float, float], Tuple[float, float], float]:
    """The true zb, zc and heading of a robot on the circle's start, at rest, at time ``t``."""
    th = math.pi / 2
    zb = (0.5, 0.0)
    return zb, (zb[0] - L * math.cos(th), zb[1] - L * math.sin(th)), th


def run(kind: str, duration_s: float = 2.0, zc_first: bool = False,
        **kw: Any) -> Tuple[Executor, Dict[str, Any], float]:
    """Feed ``duration_s`` of 240 Hz frames with the bodies ``kind`` ("good", "swapped": zc on the
    zb topic and zb on the zc topic, "zc_on_zb": the zc body on both), a command after each
    sample; returns the executor, its status and the largest |command| seen."""
    ex = Executor(ExecutorParams.from_mapping(kw), circle())
    ex.pairing.expect_zc = True  # as the node sets it
    worst = 0.0
    n = int(duration_s * RATE_HZ)
    for i in range(n):
        t = T0 + i / RATE_HZ
        zb, zc, th = bodies(t)
        on_zb, on_zc = {"good": (zb, zc), "swapped": (zc, zb), "zc_on_zb": (zc, zc)}[kind]
        samples = [("zc", t), ("zb", t + ZC_LAG_S)] if zc_first else [("zb", t), ("zc", t + ZC_LAG_S)]
        for body, now in samples:
            if body == "zb":
                ex.on_pose(t, now, on_zb, quat(th))
            else:
                ex.on_zc_pose(t, now, on_zc)
            cmd = ex.command(now)  # a tick between the two samples: it must not use an unchecked zb
            worst = max(worst, abs(cmd.v), abs(cmd.w))
    return ex, ex.status(T0 + duration_s), worst


@pytest.mark.parametrize("zc_first", [False, True])
@pytest.mark.parametrize("kind,reason", [("swapped", "rejected_heading"),
                                         ("zc_on_zb", "rejected_zc_distance")])
def test_swapped_bodies_are_never_accepted(kind: str, reason: str, zc_first: bool) -> None:
    _, st, worst = run(kind, zc_first=zc_first)
    assert st["poses_accepted"] == 0
    assert st[reason] == st["poses_received"] > 0  # every one refused, for that reason
    assert worst == 0.0 and st["state"] != "running"  # the robot never moved


def test_a_good_pair_is_accepted_when_its_zc_comes() -> None:
    _, st, worst = run("good")
    assert st["poses_accepted"] == st["poses_received"] and st["zc_pair_timeouts"] == 0
    assert st["zc_pair_waits"] == st["poses_received"]  # each zb came before its zc
    assert worst > 0.0  # tracking


def test_zb_is_not_usable_before_its_zc() -> None:
    ex = Executor(ExecutorParams(), circle())
    zb, zc, th = bodies(T0)
    ex.on_zc_pose(T0 - 0.1, T0 - 0.1, zc)  # a zc stream is there
    assert ex.on_pose(T0, T0, zb, quat(th)) and ex.pose_held
    assert ex.command(T0 + 1e-3).v == 0.0 and ex._pose is None  # a tick meanwhile: no pose
    ex.on_zc_pose(T0, T0 + 2e-3, zc)
    assert not ex.pose_held and ex._pose is not None and ex._pose.arrival == T0 + 2e-3


def test_a_lost_zc_gates_the_zb_unpaired_after_the_wait() -> None:
    wait = 0.01
    ex = Executor(ExecutorParams(zc_pair_wait_s=wait), circle())
    zb, zc, th = bodies(T0)
    # before any pair agreed (the zc connection not up yet), an unpaired zb is refused
    ex.on_zc_pose(T0 - 0.2, T0 - 0.2, (9.0, 9.0))  # a zc of another frame: the stream is there
    ex.on_pose(T0 - 0.1, T0 - 0.1, zb, quat(th))
    ex.command(T0 - 0.1 + wait)
    assert ex._pose is None and ex.status(T0)["rejected_zc_unpaired"] == 1
    ex.on_pose(T0 - 0.05, T0 - 0.05, zb, quat(th))  # a good pair
    ex.on_zc_pose(T0 - 0.05, T0 - 0.05 + 1e-3, zc)
    assert ex._pose is not None and ex._pose.stamp == T0 - 0.05
    ex.on_pose(T0, T0, zb, quat(th))
    ex.command(T0 + 0.5 * wait)
    assert ex.pose_held  # still waiting
    ex.command(T0 + wait)
    assert not ex.pose_held and ex._pose.stamp == T0 and ex.status(T0)["zc_pair_timeouts"] == 2
    # after a pair that disagreed, an unpaired zb is refused with that pair's reason
    ex.on_pose(T0 + 0.1, T0 + 0.1, zc, quat(th))  # the zc body on the zb topic ...
    ex.on_zc_pose(T0 + 0.1, T0 + 0.1 + 1e-3, zc)
    ex.on_pose(T0 + 0.2, T0 + 0.2, zb, quat(th))  # ... then a good zb whose zc is lost
    ex.command(T0 + 0.2 + wait)
    st = ex.status(T0)
    assert ex._pose.stamp == T0 and st["rejected_zc_distance"] == 2 and st["zc_pair_timeouts"] == 3


def test_a_newer_zb_gates_the_held_one() -> None:
    ex = Executor(ExecutorParams(), circle())
    zb, zc, th = bodies(T0)
    ex.on_pose(T0 - 0.1, T0 - 0.1, zb, quat(th))
    ex.on_zc_pose(T0 - 0.1, T0 - 0.1, zc)  # a good pair
    ex.on_pose(T0, T0, zb, quat(th))
    ex.on_pose(T0 + 4e-3, T0 + 4e-3, zb, quat(th))  # its zc lost, the next frame's zb first
    assert ex._pose is not None and ex._pose.stamp == T0 and ex.pose_held


def test_no_zc_stream_no_wait() -> None:
    ex = Executor(ExecutorParams(), circle())  # no zc ever, not expected: no wait
    zb, _, th = bodies(T0)
    assert ex.on_pose(T0, T0, zb, quat(th)) and not ex.pose_held
    # expected (the node subscribes one): the first zb poses wait, for ZC_STREAM_S after the first
    pw = PairWait(0.01, expect_zc=True)
    assert pw.must_wait(T0) and pw.must_wait(T0 + ZC_STREAM_S)
    assert not pw.must_wait(T0 + ZC_STREAM_S + 0.1)
    pw.note_zc(T0 + 2.0)
    assert pw.must_wait(T0 + 2.5) and not pw.must_wait(T0 + 2.0 + ZC_STREAM_S + 0.1)
    assert not PairWait(0.0, expect_zc=True).must_wait(T0)  # zc_pair_wait_s 0: off


def test_pair_wait_bookkeeping() -> None:
    pw = PairWait(0.01)
    a, b = HeldPose(1.0, 1.0, (0.0, 0.0), 0.0), HeldPose(1.1, 1.1, (0.0, 0.0), 0.0)
    assert pw.hold(a) is None and pw.hold(b) is a and pw.timeouts == 1 and pw.waits == 2
    assert pw.take(1.0, 1e-3) is None and pw.expire(1.105) is None
    assert pw.take(1.1, 1e-3) is b and pw.held is None
    pw.hold(a)
    pw.reset()
    assert pw.held is None and pw.expire() is None


def test_zc_pair_wait_s_must_be_non_negative() -> None:
    with pytest.raises(ParameterError, match="zc_pair_wait_s: must be >= 0"):
        ExecutorParams.from_mapping({"zc_pair_wait_s": -0.01})


@pytest.mark.parametrize("kind", ["swapped", "zc_on_zb"])
def test_without_the_wait_swapped_bodies_were_accepted(kind: str) -> None:
    """The gap the wait closes: gated before its zc arrives, a swapped zb is accepted."""
    _, st, _ = run(kind, zc_pair_wait_s=0.0)
    assert st["poses_accepted"] > 0
