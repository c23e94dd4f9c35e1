"""TickSchedule: the executor loop's timing under stalls, pose arrivals and bad parameters.

A simulated loop plays the node's ``run_monotonic``: it sleeps to the wake time the schedule
gives (no earlier), except while the "machine" is frozen, when nothing runs until the freeze
ends. Each property is checked on the tick times it produces.

The rate contract: in any window ``[s, s + 1 s)`` at most ``floor(1.01 rate_hz)`` ticks, whatever
the poses (240 Hz, a burst of 10,000 in a second, random phases) and the stalls; pull-ins
replace a tick (never more ticks than grid slots + 1); the long-run rate is ``rate_hz``: a
stall's ticks are caught up (periods >= T - margin, within the cap) and counted, beyond
``catchup_s`` dropped and counted.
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
            if ticks and a <= ticks[-1]:
                continue  # arrived by the time the last tick ran (e.g. held by a freeze): used by it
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


def max_in_window(ticks: np.ndarray, window_s: float = 1.0) -> int:
    """The most ticks in any half-open window ``[s, s + window_s)`` (one starting at a tick)."""
    if len(ticks) == 0:
        return 0
    ends = np.searchsorted(ticks, ticks + window_s, side="left")
    return int(np.max(ends - np.arange(len(ticks))))


def rate_of(ticks: np.ndarray) -> float:
    return (len(ticks) - 1) / (ticks[-1] - ticks[0])


def test_on_schedule_ticks_are_the_grid() -> None:
    ticks, _ = run_loop(TickSchedule(TickScheduleParams(period_s=T, phase_max_s=0.0)), 10.0)
    assert len(ticks) == 1200
    assert float(np.max(jitter(ticks))) < 1e-9


def grid_deficit(ticks: np.ndarray) -> np.ndarray:
    """Grid slots (``T, 2T, ...``) up to each tick minus the ticks run by then (> 0: behind)."""
    return np.floor(ticks / T + 1e-9) - np.arange(1, len(ticks) + 1)


@pytest.mark.parametrize("freeze_ms", [20.0, 50.0, 146.0, 400.0])
def test_stall_catches_up_the_missed_ticks(freeze_ms: float) -> None:
    """After a freeze shorter than catchup_s the tick due in it runs when it ends and the other
    missed ticks are caught up and counted, none dropped: no period shorter than T - margin,
    never more than 121 ticks in a second (so a long freeze takes a while: the cap leaves one
    tick per second beyond the grid's 120), then the loop is back on its grid (phase kept)."""
    sched = TickSchedule(TickScheduleParams(period_s=T, catchup_margin_s=MARGIN_S, phase_max_s=0.0))
    freeze = (3.0004, freeze_ms * 1e-3)
    missed = int(np.floor((freeze[0] + freeze[1]) / T) - np.floor(freeze[0] / T))  # grid slots in it
    duration = 5.0 + 1.2 * missed  # the catch-up: about one tick a second
    ticks, _ = run_loop(sched, duration, freezes=[freeze])
    assert sched.resyncs == 0 and sched.dropped_ticks == 0
    assert sched.stalled_ticks == sched.caught_up_ticks == missed - 1
    assert len(ticks) == round(duration / T)  # none lost
    assert max_in_window(ticks) <= 121
    assert float(np.min(np.diff(ticks))) >= T - MARGIN_S - 1e-9
    j = jitter(ticks)
    big = np.flatnonzero(j > MARGIN_S + 1e-9)  # the period spanning the freeze, then the cap's
    assert ticks[big[0]] < freeze[0] < ticks[big[0] + 1]
    assert len(big) - 1 <= max(0, missed - 1)  # the cap's waits, a window apart,
    assert float(np.max(np.diff(ticks)[big[1:]], initial=0.0)) < freeze[1]  # each shorter
    tail = ticks[ticks > duration - 1.0]  # back on the grid, its phase kept
    assert float(np.max(np.abs(tail - np.round(tail / T) * T))) < 1e-9


def test_margin_equal_to_the_period_sends_no_burst_either() -> None:
    """catchup_margin_s = T lets the missed ticks run back to back; the rate cap still holds."""
    sched = TickSchedule(TickScheduleParams(period_s=T, catchup_margin_s=T, phase_max_s=0.0))
    ticks, _ = run_loop(sched, 12.0, freezes=[(2.0004, 0.05)])
    assert sched.caught_up_ticks == 5 and len(ticks) == 1440
    assert max_in_window(ticks) <= 121


def test_long_stall_resynchronises_and_drops_the_missed_ticks() -> None:
    sched = TickSchedule(TickScheduleParams(period_s=T, catchup_s=0.5, phase_max_s=0.0))
    ticks, _ = run_loop(sched, 10.0, freezes=[(3.0004, 1.2)])
    assert sched.resyncs == 1 and sched.caught_up_ticks == 0
    assert sched.dropped_ticks == pytest.approx(1.2 / T, abs=2)
    j = jitter(ticks)
    assert int(np.sum(j > 2 * TICK_COST_S)) == 1  # the frozen period; the grid restarts a period later
    assert len(ticks) == pytest.approx(1200 - 1.2 / T, abs=2)


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("poses", ["none", "240hz"])
def test_random_stalls_lose_no_ticks_and_keep_the_cap(seed: int, poses: str) -> None:
    """Property: random stalls, each shorter than catchup_s (here 0.2 s; 8.5 ms to catchup_s,
    most just over a period, as the executor's loop sees under a 240 Hz mocap), each long one
    followed by the time the cap needs to make it up: the tick count is the grid's within 1,
    nothing was dropped, every stalled tick was caught up, no 1 s window held more than 121."""
    rng = np.random.default_rng(seed)
    catchup_s = 0.2
    freezes: List[Tuple[float, float]] = []
    t = rng.uniform(0.3, 1.0)
    while t < 20.0:
        length = rng.uniform(8.5e-3, 12e-3) if rng.uniform() < 0.8 else rng.uniform(8.5e-3, catchup_s)
        freezes.append((float(t), float(length)))
        # a stall of k periods takes about k - 1 s to make up (the cap's one spare tick a second)
        t += length + rng.uniform(0.02, 1.0) + (1.2 * length / T if length > 2 * T else 0.0)
    duration = t + 2.0
    sched = TickSchedule(TickScheduleParams(period_s=T, catchup_s=catchup_s))
    ticks, _ = run_loop(sched, duration, freezes=freezes,
                        poses=_poses("240hz", duration) if poses == "240hz" else ())
    assert max_in_window(ticks) <= 121
    assert sched.dropped_ticks == 0
    assert abs(len(ticks) - duration / T) <= 1
    assert sched.caught_up_ticks == sched.stalled_ticks > 0


def test_frequent_stalls_bound_the_other_periods() -> None:
    """A host freezing twice a second for 20-80 ms (a bad host): the rate cap holds, every tick
    is run, owed or dropped (counted), and the periods not spanning a freeze stay within the
    margin of T but for the cap's waits."""
    rng = np.random.default_rng(3)
    freezes = [(k * 0.5 + 0.14 + rng.uniform(0, 0.03), rng.uniform(0.02, 0.08)) for k in range(120)]
    sched = TickSchedule(TickScheduleParams(period_s=T, catchup_margin_s=MARGIN_S, phase_max_s=0.0))
    ticks, _ = run_loop(sched, 60.0, freezes=freezes)
    assert len(ticks) + sched.dropped_ticks + sched.backlog == pytest.approx(7200, abs=1)
    assert sched.caught_up_ticks > 0
    assert max_in_window(ticks) <= 121
    spans = np.array([any(a < f0 < b for f0, _ in freezes) for a, b in zip(ticks, ticks[1:])])
    j = jitter(ticks)
    # beyond the margin: the frozen periods, and the gaps the cap holds (shorter than a freeze)
    assert float(np.max(np.diff(ticks)[~spans])) < 0.08
    assert int(np.sum(j[~spans] > MARGIN_S + 1e-9)) <= sched.capped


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
    assert len(ticks) + sched.dropped_ticks + sched.backlog == pytest.approx(3600, rel=2e-3)
    assert max_in_window(ticks) <= 121
    spans = np.array([any(a < f0 < b for f0, _ in freezes) for a, b in zip(ticks, ticks[1:])])
    j = jitter(ticks)
    off = int(np.sum(j[~spans] > margin + 1e-9))  # periods outside freezes beyond the margin
    assert off <= pulls + sched.capped  # the cap's waits while a catch-up runs fast
    arrivals = sorted(thaw(a, freezes) for a in poses)
    lat = np.array([ticks[i] - a for a in arrivals if (i := int(np.searchsorted(ticks, a))) < len(ticks)
                    and not any(a <= f0 <= ticks[i] for f0, _ in freezes)])  # a freeze in between: the host's
    # the pull-in bound, but for poses the cap held (a gap repeating a catch-up a window later):
    # on this host, frozen 10 % of the time, the loop is behind most of the time and the cap
    # binds often (a smaller catchup_s drops the backlog instead: fewer waits, fewer ticks)
    assert float(np.mean(lat > 2.5e-3 + 1e-9)) <= (0.15 if aligned else 0.3)
    assert float(np.max(lat)) <= 0.08  # no wait longer than the longest freeze
    if aligned:
        assert sched.steady >= 100
        delayed = sum(thaw(a, freezes) != a for a in poses)  # poses a freeze held back
        assert pulls <= delayed + 0.15 * len(poses)  # besides the freezes' own: the cap's waits
        assert off / len(j) < 0.03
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


def _poses(kind: str, duration_s: float, seed: int = 11) -> List[float]:
    rng = np.random.default_rng(seed)
    if kind == "240hz":
        return list(np.arange(0.0013, duration_s, 1.0 / 240.0))
    if kind == "burst":  # 10 Hz, and 10,000 fresh poses within one second at random phases
        return sorted(list(np.arange(0.0537, duration_s, 0.1)) + list(rng.uniform(5.0, 6.0, 10000)))
    if kind == "random":  # 240 per second on average, at random phases
        return sorted(rng.uniform(0.0, duration_s, int(240 * duration_s)))
    raise ValueError(kind)


STALLS = [(2.0004 + 1.7 * k, length) for k, length in enumerate([0.02, 0.05, 0.1, 0.146, 0.2, 0.4])]


@pytest.mark.parametrize("kind", ["240hz", "burst", "random"])
@pytest.mark.parametrize("stalls", [False, True])
@pytest.mark.parametrize("share,rate_tol", [(0.01, 0.005)])
def test_rate_contract_whatever_the_poses(kind: str, stalls: bool, share: float, rate_tol: float) -> None:
    """In every 1 s window at most floor((1 + share) rate_hz) ticks, under 240 Hz poses, a
    10,000-pose burst and random phases, with and without stalls of 20-400 ms; without stalls
    the long-run rate is rate_hz within rate_tol; with them the ticks are caught up or counted."""
    duration = 12.0
    sched = TickSchedule(TickScheduleParams(period_s=T))
    freezes = STALLS if stalls else []
    ticks, pulls = run_loop(sched, duration, freezes=freezes, poses=_poses(kind, duration))
    assert pulls > 0
    assert max_in_window(ticks) <= int(np.floor((1.0 + share) * 120.0))
    if stalls:
        assert sched.caught_up_ticks > 0
        assert len(ticks) + sched.dropped_ticks + sched.backlog == pytest.approx(duration / T, abs=3)
    else:
        assert sched.dropped_ticks == 0
        assert rate_of(ticks) == pytest.approx(120.0, rel=rate_tol)


@pytest.mark.parametrize("kind", ["240hz", "burst", "random"])
def test_a_pull_in_replaces_the_next_tick(kind: str) -> None:
    """Pull-ins are rate-neutral: by any time t there are at most the grid's slots up to t, plus
    one, ticks (the grid fixed: no phase lock), however many poses ask for a pull-in."""
    sched = TickSchedule(TickScheduleParams(period_s=T, phase_max_s=0.0))
    ticks, pulls = run_loop(sched, 10.0, poses=_poses(kind, 10.0))
    assert pulls > 0
    slots = np.floor(ticks / T + 1e-9)  # grid slots T, 2T, ... up to each tick
    assert int(np.max(np.arange(1, len(ticks) + 1) - slots)) <= 1


def test_the_rate_cap_binds_when_the_phase_lock_would_run_fast() -> None:
    """Poses that always ask the phase lock for a shorter period (their phase error keeps one
    sign) would run the loop phase_max_s per period (1.8 %) fast; the cap holds 121 per second."""
    def run(rate_tolerance: float) -> Tuple[np.ndarray, TickSchedule]:
        sched = TickSchedule(TickScheduleParams(period_s=T, pull_in_s=0.0, rate_tolerance=rate_tolerance))
        wake, ticks = sched.start(0.0), []
        while wake < 10.0:
            sched.on_pose(wake - sched.params.phase_target_s - T / 4)  # a quarter period too early
            ticks.append(wake)
            wake = sched.after_tick(wake, wake + TICK_COST_S)
        return np.array(ticks), sched

    ticks, sched = run(0.01)
    assert max_in_window(ticks) <= 121 and sched.capped > 0
    uncapped, _ = run(1.0)  # the cap out of the way: the phase lock alone
    assert max_in_window(uncapped) > 121


def test_pull_in_refused_ahead_of_the_grid_and_by_the_cap() -> None:
    sched = TickSchedule(TickScheduleParams(period_s=T, phase_max_s=0.0, pull_in_s=1e-3))
    sched.start(0.0)
    assert sched.on_pose(0.001)  # on the grid, next tick 7.3 ms away: pull in
    sched.after_tick(0.001, 0.001 + TICK_COST_S)  # it used the slot at T: ahead of the grid
    assert sched.ahead_s == pytest.approx(T - 0.001)
    assert not sched.on_pose(0.002)  # ahead: no second pull-in
    # the cap: 121 ticks within the last second refuse a pull-in, whatever the grid
    capped = TickSchedule(TickScheduleParams(period_s=T, phase_max_s=0.0, pull_in_s=1e-3))
    capped.start(1.0)  # next tick at 1.0083
    for k in range(121):
        capped.recent.append(0.5 + k * 1e-3)
    assert capped.earliest_allowed() == pytest.approx(1.5)
    assert not capped.wants_pull_in(1.001) and capped.capped == 1
    assert capped.wants_pull_in(1.001, now=1.5)


@pytest.mark.parametrize("rate_hz,max_ticks", [(120.0, 121), (10.0, 10), (200.0, 202), (1000.0, 1010)])
def test_the_cap(rate_hz: float, max_ticks: int) -> None:
    assert TickScheduleParams(period_s=1.0 / rate_hz, catchup_margin_s=1e-4).max_ticks == max_ticks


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
    ("rate_window_s", 0.0, "rate_window_s: must be > 0"),
    ("rate_tolerance", -0.01, "rate_tolerance: must be >= 0"),
])
def test_bad_parameters_name_the_field(field: str, value: float, want: str) -> None:
    kwargs = {"period_s": T, field: value}
    with pytest.raises(ParameterError, match=want.replace("(", r"\(")):
        TickScheduleParams(**kwargs)
