"""TickSchedule: the executor loop's timing under stalls, pose arrivals and bad parameters.

A simulated loop plays the node's ``run_monotonic``: it sleeps to the wake time the schedule
gives (no earlier), except while the "machine" is frozen, when nothing runs until the freeze
ends. Each property is checked on the tick times it produces.
"""

from __future__ import annotations

from typing import List, Optional, Sequence, Tuple

import numpy as np
import pytest

from trajectory_tracking.errors import ParameterError
from trajectory_tracking.tick_schedule import TickSchedule, TickScheduleParams

T = 1.0 / 120.0  # nominal period [s]
MARGIN_S = 1e-3  # catch-up margin [s]
TICK_COST_S = 60e-6  # time a tick takes [s]


def run_loop(sched: TickSchedule, duration_s: float, freezes: Sequence[Tuple[float, float]] = (),
             poses: Sequence[float] = ()) -> Tuple[np.ndarray, int]:
    """Tick times of a loop driven by ``sched`` over ``duration_s``; returns (ticks, pull-ins).

    ``freezes`` are (start, length) [s]: nothing runs inside one (a tick due then runs when it
    ends). ``poses`` are arrival times [s]; a pose arriving while the loop sleeps and asking for
    a pull-in wakes it at once.
    """
    ticks: List[float] = []
    pulls = 0
    poses = sorted(thaw(a, freezes) for a in poses)  # a pose due in a freeze arrives at its end
    wake = sched.start(0.0)
    pose_i = 0
    while True:
        # the earliest pose arrival before the wake time may pull the tick in
        t_run: Optional[float] = None
        while pose_i < len(poses) and poses[pose_i] < wake:
            a = poses[pose_i]
            pose_i += 1
            if ticks and a < ticks[-1]:
                continue
            if sched.on_pose(a):
                t_run = a
                pulls += 1
                break
        t = thaw(wake if t_run is None else t_run, freezes)
        if t > duration_s + 1e-9:
            break
        ticks.append(t)
        wake = sched.after_tick(t, t + TICK_COST_S)
    return np.array(ticks), pulls


def thaw(t: float, freezes: Sequence[Tuple[float, float]]) -> float:
    """When something due at ``t`` runs: at the end of the freeze it falls in (a frozen machine
    runs nothing), else at ``t``."""
    for f0, flen in freezes:
        if f0 <= t < f0 + flen:
            return f0 + flen
    return t


def jitter(ticks: np.ndarray) -> np.ndarray:
    return np.abs(np.diff(ticks) - T)


def test_on_schedule_ticks_are_the_grid() -> None:
    ticks, _ = run_loop(TickSchedule(TickScheduleParams(period_s=T, phase_max_s=0.0)), 10.0)
    assert len(ticks) == 1200
    assert float(np.max(jitter(ticks))) < 1e-9


@pytest.mark.parametrize("freeze_ms", [20.0, 50.0, 146.0, 400.0])
def test_stall_is_caught_up_without_a_burst(freeze_ms: float) -> None:
    """After a freeze shorter than catchup_s every missed tick is still sent (rate kept) and no
    period but the frozen one deviates by more than the margin from T."""
    sched = TickSchedule(TickScheduleParams(period_s=T, catchup_margin_s=MARGIN_S, phase_max_s=0.0))
    freeze = (3.0004, freeze_ms * 1e-3)
    ticks, _ = run_loop(sched, 10.0, freezes=[freeze])
    assert len(ticks) == 1200  # nothing lost: 120 Hz over the 10 s
    j = jitter(ticks)
    big = np.flatnonzero(j > MARGIN_S + 1e-9)
    assert len(big) == 1  # the period spanning the freeze only
    assert ticks[big[0]] < freeze[0] < ticks[big[0] + 1]
    assert float(np.min(np.diff(ticks))) >= T - MARGIN_S - 1e-9
    # back on the grid once the backlog (freeze length) is made up at MARGIN_S per tick
    n_catchup = freeze_ms * 1e-3 / MARGIN_S
    back = big[0] + 1 + int(np.ceil(n_catchup)) + 1
    assert float(np.max(np.abs(ticks[back:] - np.round(ticks[back:] / T) * T))) < 1e-9
    assert sched.resyncs == 0


def test_margin_equal_to_the_period_is_the_burst() -> None:
    sched = TickSchedule(TickScheduleParams(period_s=T, catchup_margin_s=T, phase_max_s=0.0))
    ticks, _ = run_loop(sched, 5.0, freezes=[(2.0004, 0.05)])
    assert len(ticks) == 600
    # the 5 missed ticks follow the freeze back to back (a tick's cost apart)
    assert int(np.sum(np.diff(ticks) < 2 * TICK_COST_S)) == 5


def test_long_stall_resynchronises_and_drops_the_missed_ticks() -> None:
    sched = TickSchedule(TickScheduleParams(period_s=T, catchup_s=0.5, phase_max_s=0.0))
    ticks, _ = run_loop(sched, 10.0, freezes=[(3.0004, 1.2)])
    assert sched.resyncs == 1
    assert sched.dropped_ticks == pytest.approx(1.2 / T, abs=2)
    j = jitter(ticks)
    assert int(np.sum(j > 2 * TICK_COST_S)) == 1  # the frozen period; the grid restarts a period later
    assert len(ticks) == pytest.approx(1200 - 1.2 / T, abs=2)


def test_frequent_stalls_keep_the_rate_and_bound_the_other_periods() -> None:
    """A host freezing twice a second for 20-80 ms (what bench_graph sees): rate within 0.1 %,
    and the periods not spanning a freeze stay within the margin of T."""
    rng = np.random.default_rng(3)
    freezes = [(k * 0.5 + 0.14 + rng.uniform(0, 0.03), rng.uniform(0.02, 0.08)) for k in range(120)]
    sched = TickSchedule(TickScheduleParams(period_s=T, catchup_margin_s=MARGIN_S, phase_max_s=0.0))
    ticks, _ = run_loop(sched, 60.0, freezes=freezes)
    rate = (len(ticks) - 1) / (ticks[-1] - ticks[0])
    assert rate == pytest.approx(120.0, rel=1e-3)
    spans = np.array([any(a < f0 < b for f0, _ in freezes) for a, b in zip(ticks, ticks[1:])])
    j = jitter(ticks)
    assert float(np.max(j[~spans])) <= MARGIN_S + 1e-9
    assert int(np.sum(j > MARGIN_S + 1e-9)) == int(np.sum(spans))


@pytest.mark.parametrize("aligned", [True, False])
def test_catchup_stays_aligned_with_the_poses(aligned: bool) -> None:
    """10 Hz poses and a host freezing twice a second (the bench's host): while the loop catches
    up, its ticks still fall just after the poses, so pull-ins (one short period each) stay
    rare; without the alignment (poses not steady, as in intermittent mode) most poses that
    arrive during a catch-up need one."""
    rng = np.random.default_rng(5)
    freezes = [(k * 0.5 + 0.14 + rng.uniform(0, 0.03), rng.uniform(0.02, 0.08)) for k in range(60)]
    poses = list(np.arange(0.0537, 30.0, 0.1) + rng.uniform(0, 3e-4, 300))
    if not aligned:  # irregular arrivals: the schedule cannot learn their grid
        poses = list(np.cumsum(rng.uniform(0.05, 0.15, 300)))
    margin = 1.5e-3  # the node's default: 14 ticks per 100 ms pose interval, 2 more than 12
    sched = TickSchedule(TickScheduleParams(period_s=T, catchup_margin_s=margin))
    ticks, pulls = run_loop(sched, 30.0, freezes=freezes, poses=poses)
    rate = (len(ticks) - 1) / (ticks[-1] - ticks[0])
    assert rate == pytest.approx(120.0, rel=2e-3)
    assert sched.resyncs == 0
    spans = np.array([any(a < f0 < b for f0, _ in freezes) for a, b in zip(ticks, ticks[1:])])
    j = jitter(ticks)
    off = int(np.sum(j[~spans] > margin + 1e-9))  # periods outside freezes beyond the margin
    assert off <= pulls
    arrivals = sorted(thaw(a, freezes) for a in poses)
    lat = np.array([ticks[i] - a for a in arrivals if (i := int(np.searchsorted(ticks, a))) < len(ticks)
                    and not any(a <= f0 <= ticks[i] for f0, _ in freezes)])  # a freeze in between: the host's
    assert float(np.max(lat)) <= 2.5e-3 + 1e-9  # the pull-in bound
    if aligned:
        assert sched.steady >= 100
        delayed = sum(thaw(a, freezes) != a for a in poses)  # poses a freeze held back
        assert pulls <= delayed + 0.02 * len(poses)
        assert off / len(j) < 0.01  # so the jitter p99 outside freezes is within the margin
    else:
        assert sched.steady < 3


def test_the_arrivals_grid_is_learnt_and_stalled_arrivals_are_ignored() -> None:
    sched = TickSchedule(TickScheduleParams(period_s=T))
    for a in (1.0, 1.1, 1.2, 1.3, 1.4):
        sched.on_pose(a)
    assert sched.steady == 3 and sched.pose_period_s == pytest.approx(0.1)
    sched.on_pose(1.56)  # held back 60 ms by a stall: off the grid, ignored
    sched.on_pose(1.6)  # back on it (k = 2 from the anchor 1.4)
    assert sched.steady == 4 and sched.last_arrival == 1.6 and sched.off_grid == 0
    for a in (1.64, 1.68, 1.72):  # the rate changed: three off-grid arrivals restart the learning
        sched.on_pose(a)
    assert sched.steady == 0 and sched.pose_period_s is None
    for a in (1.76, 1.80, 1.84):
        sched.on_pose(a)
    assert sched.steady == 2 and sched.pose_period_s == pytest.approx(0.04)
    sched.on_pose(1.84)  # a repeated (or older) arrival changes nothing
    assert sched.steady == 2 and sched.last_arrival == 1.84


def test_phase_lock_moves_ticks_just_after_the_poses() -> None:
    target = 400e-6
    poses = list(np.arange(0.1037, 20.0, 0.1))  # 10 Hz, arbitrary phase
    sched = TickSchedule(TickScheduleParams(period_s=T, phase_max_s=150e-6, phase_target_s=target,
                                            pull_in_s=0.0))
    ticks, pulls = run_loop(sched, 20.0, poses=poses)
    assert pulls == 0
    after = [ticks[np.searchsorted(ticks, a)] - a for a in poses[50:]]  # locked after 5 s
    assert float(np.max(np.abs(np.array(after) - target))) < 160e-6
    assert float(np.max(jitter(ticks))) <= 150e-6 + 1e-9  # phase steps only
    assert (len(ticks) - 1) / (ticks[-1] - ticks[0]) == pytest.approx(120.0, rel=2e-3)


def test_pull_in_bounds_the_latency_of_a_pose_that_missed_its_tick() -> None:
    """A late pose runs the next tick at once; only that one short period deviates by more than
    the margin (the ticks after it come T + margin apart until back on the grid)."""
    pull_in = 2e-3
    poses = [1.0 + 0.1 * k + (0.006 if k % 7 == 3 else 0.0) for k in range(40)]  # some arrive late
    sched = TickSchedule(TickScheduleParams(period_s=T, phase_max_s=150e-6, pull_in_s=pull_in,
                                            catchup_margin_s=MARGIN_S))
    ticks, pulls = run_loop(sched, 6.0, poses=poses)
    lat = np.array([ticks[np.searchsorted(ticks, a)] - a for a in poses])
    assert pulls >= 5
    assert float(np.max(lat)) <= pull_in + 1e-9
    j = jitter(ticks)
    assert int(np.sum(j > MARGIN_S + 1e-9)) == pulls  # one deviating period per pull-in
    assert float(np.max(np.diff(ticks))) <= T + MARGIN_S + 1e-9
    assert (len(ticks) - 1) / (ticks[-1] - ticks[0]) == pytest.approx(120.0, rel=2e-3)


def test_wants_pull_in_before_start_is_false() -> None:
    sched = TickSchedule(TickScheduleParams(period_s=T))
    assert not sched.on_pose(1.0)
    assert not sched.wants_pull_in(1.0)
    assert sched.behind_s(1.0) == 0.0
    with pytest.raises(RuntimeError):
        sched.wake_time()
    with pytest.raises(RuntimeError):
        sched.after_tick(1.0, 1.0)


@pytest.mark.parametrize("field,value,want", [
    ("period_s", 0.0, "period_s: must be > 0"),
    ("period_s", float("nan"), "period_s: must be finite"),
    ("catchup_s", -0.1, "catchup_s: must be >= 0"),
    ("catchup_margin_s", 0.0, "catchup_margin_s: must be in (0, period"),
    ("catchup_margin_s", 0.01, "catchup_margin_s: must be in (0, period"),
    ("phase_max_s", float("inf"), "phase_max_s: must be finite"),
    ("pull_in_s", -1e-3, "pull_in_s: must be >= 0"),
])
def test_bad_parameters_name_the_field(field: str, value: float, want: str) -> None:
    kwargs = {"period_s": T, field: value}
    with pytest.raises(ParameterError, match=want.replace("(", r"\(")):
        TickScheduleParams(**kwargs)
