"""When the executor's next ``cmd_vel`` tick is due: a pure schedule for its 120 Hz loop (no ROS).

The executor's ``monotonic`` loop (``nodes/executor.py``) asks this schedule how long to sleep
after each tick. The schedule keeps a *grid* of ideal tick times ``t_0 + n T`` (``T = 1 /
rate_hz``) and decides, from the tick times and the pose arrivals it is told of, when the next
tick runs:

- **On schedule**: the next tick is the next grid time.
- **Phase lock** (``phase_max_s > 0``): each fresh pose sets a phase error, ``phase_gain``
  times its distance from where it should be, so that the grid moves, by at most
  ``phase_max_s`` per period, until a tick falls ``phase_target_s`` after the pose arrivals
  (10 Hz poses, 120 Hz ticks: one tick in twelve uses a fresh pose at once). A gain under 1
  follows the mean phase of the arrivals rather than each one's jitter. The rate is unchanged
  apart from these shifts of at most ``phase_max_s``.
- **Pull-in** (``pull_in_s > 0``): a fresh pose with the next tick more than ``pull_in_s``
  away runs that tick at once. It bounds the pose-to-command latency when a pose misses its
  phase-locked tick (it arrived just after it), at the price of one short period: the ticks
  after it come ``T + catchup_margin_s`` apart until the loop is back on its grid.
- **Bounded catch-up** after a stall (the process or the whole machine frozen for longer than
  a period): the grid is kept, so the ticks swallowed by the stall are still sent and the
  average rate stays ``rate_hz``; but no period is made shorter than ``T - catchup_margin_s``,
  so instead of a burst of back-to-back commands the loop runs slightly fast until it is back
  on the grid. With ``catchup_margin_s = 1 ms`` at 120 Hz it catches up 12 % of a period per
  tick: a 50 ms stall (6 ticks) is made up in 50 ticks (0.4 s). Ahead of the grid (after a
  pull-in) no period is longer than ``T + catchup_margin_s``. So every period but one spanning
  a stall or ending in a pull-in stays within ``catchup_margin_s`` of ``T``.
  ``catchup_margin_s = T`` gives the burst (every missed tick at once).
- **Pose-aligned catch-up**: while the poses come at a steady rate (the schedule learns their
  grid ``anchor + k P`` from the arrivals, ignoring those a stall delayed),
  the catch-up does not run at one fixed short period, which would slide its ticks across the
  arrivals and make most poses miss their tick (a pull-in, i.e. a short period, each): it
  spreads ``n`` ticks evenly up to the next predicted arrival + ``phase_target_s``, with ``n``
  the largest count that keeps every period in ``[T - catchup_margin_s, T]``. So a tick still
  falls just after each pose while the loop catches up.
- **Resync**: when the loop is more than ``catchup_s`` behind the grid, the missed ticks are
  dropped and the grid restarts one period from now (a long stall should not be followed by
  seconds of fast commands).

All times are seconds on one monotonic clock (the node uses ``time.monotonic()``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

from trajectory_tracking.errors import require

STEADY_ARRIVALS = 3
"""Arrivals on the learnt grid before the catch-up is aligned to the poses; as many off it in a
row restart the learning."""
STEADY_TOLERANCE = 0.05
"""How far from the learnt grid ``anchor + k P`` an arrival may be, as a share of ``P``."""
PERIOD_EWMA_GAIN = 0.1
"""Weight of each on-grid arrival in the running estimate of the pose period ``P``."""


@dataclass(frozen=True)
class TickScheduleParams:
    """Parameters of :class:`TickSchedule` (the node's ``~rate_hz``, ``~catchup_s``, ...).

    Attributes:
        period_s: nominal period ``T`` [s] (``1 / rate_hz``), > 0.
        catchup_s: largest backlog behind the grid that is still caught up [s], >= 0.
        catchup_margin_s: largest shortening of a period while catching up [s], in (0, T].
        phase_max_s: largest phase shift per period of the phase lock [s], >= 0 (0: off).
        phase_target_s: where a tick should fall after a pose arrival [s], >= 0.
        phase_gain: share of each arrival's phase error corrected, in (0, 1].
        pull_in_s: a fresh pose with the next tick further away than this runs the tick now [s],
            >= 0 (0: off).
    """

    period_s: float
    catchup_s: float = 1.0
    catchup_margin_s: float = 1.5e-3
    phase_max_s: float = 150e-6
    phase_target_s: float = 1e-3
    phase_gain: float = 0.3
    pull_in_s: float = 2.5e-3

    def __post_init__(self) -> None:
        names = ("period_s", "catchup_s", "catchup_margin_s", "phase_max_s", "phase_target_s", "phase_gain",
                 "pull_in_s")
        for name in names:
            value = getattr(self, name)
            require(isinstance(value, (int, float)) and math.isfinite(value), name,
                    f"must be finite, got {value!r}")
            require(value >= 0.0, name, f"must be >= 0, got {value!r}")
        require(self.period_s > 0.0, "period_s", f"must be > 0, got {self.period_s!r}")
        require(0.0 < self.phase_gain <= 1.0, "phase_gain", f"must be in (0, 1], got {self.phase_gain!r}")
        require(0.0 < self.catchup_margin_s <= self.period_s, "catchup_margin_s",
                f"must be in (0, period {self.period_s:g} s], got {self.catchup_margin_s!r}")


class TickSchedule:
    """The executor loop's schedule: call :meth:`start`, then :meth:`after_tick` after each tick.

    Example (the node's loop)::

        sched = TickSchedule(TickScheduleParams(period_s=1 / 120))
        wake = sched.start(time.monotonic())
        while running:
            sleep_until(wake)          # or until on_pose() asks for a pull-in
            t = time.monotonic(); tick(); wake = sched.after_tick(t, time.monotonic())

    Attributes:
        deadline: the grid time of the next tick [s] (``None`` before :meth:`start`).
        resyncs: how many times the backlog exceeded ``catchup_s`` and ticks were dropped.
        dropped_ticks: how many grid ticks those resyncs dropped.
        pose_period_s: the learnt period ``P`` of the pose arrivals [s] (``None`` until learnt).
        steady: arrivals on the learnt grid since the learning (re)started; the catch-up is
            aligned to the poses from ``STEADY_ARRIVALS`` on.
    """

    def __init__(self, params: TickScheduleParams) -> None:
        self.params = params
        self.deadline: Optional[float] = None
        self.last_tick: Optional[float] = None
        self.phase_err = 0.0
        self.resyncs = 0
        self.dropped_ticks = 0
        self.last_arrival: Optional[float] = None  # the anchor: the last arrival on the learnt grid
        self.pose_period_s: Optional[float] = None  # the learnt period P of the arrivals [s]
        self.steady = 0  # arrivals on the learnt grid since the learning (re)started
        self.off_grid = 0  # arrivals off that grid in a row

    def start(self, now: float) -> float:
        """Start the grid one period after ``now``; returns the first tick's time."""
        self.deadline = now + self.params.period_s
        self.last_tick = None
        self.phase_err = 0.0
        return self.deadline

    def wake_time(self) -> float:
        """When the next tick runs: the grid time, moved into ``last tick + T ± catchup_margin_s``.

        Behind the grid (after a stall) no period is shorter than ``T - catchup_margin_s``; ahead
        of it (after a pull-in) none is longer than ``T + catchup_margin_s``.
        """
        if self.deadline is None:
            raise RuntimeError("TickSchedule.wake_time before start")
        if self.last_tick is None:
            return self.deadline
        p = self.params
        soonest = self.last_tick + p.period_s - p.catchup_margin_s
        if self.deadline < soonest:  # behind the grid: catching up
            aligned = self._aligned_catchup()
            if aligned is not None:
                return aligned
        return min(max(self.deadline, soonest), self.last_tick + p.period_s + p.catchup_margin_s)

    def next_arrival(self) -> Optional[float]:
        """The predicted time of the next pose arrival after the last tick (None: poses not steady).

        Steady means at least ``STEADY_ARRIVALS`` arrivals on the learnt grid ``anchor + k P``.
        """
        if self.steady < STEADY_ARRIVALS or self.pose_period_s is None or self.last_arrival is None \
                or self.last_tick is None:
            return None
        k = max(1, math.floor((self.last_tick - self.last_arrival) / self.pose_period_s) + 1)
        return self.last_arrival + k * self.pose_period_s

    def _aligned_catchup(self) -> Optional[float]:
        """Pose-aligned catch-up: the next tick, or None to use the plain bounded catch-up.

        ``n`` ticks spread evenly from the last one to the next predicted arrival +
        ``phase_target_s``; None when no ``n`` keeps every period in ``[T - catchup_margin_s, T]``.
        """
        p = self.params
        arrival = self.next_arrival()
        if arrival is None or self.last_tick is None or self.deadline is None:
            return None
        target = arrival + p.phase_target_s
        span = target - self.last_tick
        if span <= p.period_s - p.catchup_margin_s:
            target += self.pose_period_s or 0.0  # too close for a whole period: aim one pose later
            span = target - self.last_tick
        n_min = math.ceil(span / p.period_s - 1e-9)
        n_max = math.floor(span / (p.period_s - p.catchup_margin_s) + 1e-9)
        if n_min > n_max:
            return None
        # the ticks the grid wants in the span, plus the backlog, within what the margin allows
        behind_ticks = (self.last_tick + p.period_s - self.deadline) / p.period_s
        n = max(n_min, min(n_max, round(span / p.period_s) + math.ceil(behind_ticks - 1e-9)))
        return self.last_tick + span / n

    def after_tick(self, tick_time: float, now: float) -> float:
        """A tick ran at ``tick_time`` (its start); it is ``now``. Returns when the next one runs.

        The grid advances one period (plus the phase lock's step); a backlog over ``catchup_s``
        restarts the grid one period after ``now``.
        """
        p = self.params
        if self.deadline is None:
            raise RuntimeError("TickSchedule.after_tick before start")
        self.last_tick = tick_time
        adj = 0.0
        if p.phase_max_s > 0.0 and self.phase_err != 0.0:
            # a tick too late after the arrival (err > 0): shorten this period, and vice versa
            step = max(-p.phase_max_s, min(p.phase_max_s, self.phase_err))
            self.phase_err -= step
            adj = -step
        # a tick pulled in ahead of the grid (or run early by any other cause) uses up that grid
        # slot: the next one keeps the grid
        self.deadline += p.period_s + adj
        if self.deadline < now - p.catchup_s:
            missed = int((now - self.deadline) / p.period_s) + 1
            self.resyncs += 1
            self.dropped_ticks += missed
            self.deadline = now + p.period_s
            self.last_tick = None  # no catch-up after a resync: the next tick is one period away
        return self.wake_time()

    def behind_s(self, now: float) -> float:
        """How far the loop is behind the grid at ``now`` [s] (0 when on schedule)."""
        if self.deadline is None:
            return 0.0
        return max(0.0, now - self.deadline)

    def on_pose(self, arrival: float) -> bool:
        """A fresh pose arrived at ``arrival``: update the phase lock; True to run the next tick now.

        The phase error is the signed distance, wrapped to ``(-T/2, T/2]``, between where the
        next grid tick falls after this arrival and ``phase_target_s`` (wrapped, so it does not
        matter which grid tick the arrival is measured against). A pull-in is asked for by
        :meth:`wants_pull_in`.
        """
        p = self.params
        self._learn_arrivals(arrival)
        if self.deadline is None:
            return False
        if p.phase_max_s > 0.0:
            d = self.deadline - arrival
            err = (d - p.phase_target_s + 0.5 * p.period_s) % p.period_s - 0.5 * p.period_s
            self.phase_err = p.phase_gain * err
        return self.wants_pull_in(arrival)

    def _learn_arrivals(self, arrival: float) -> None:
        """Follow the arrivals' grid ``anchor + k P``.

        An arrival within ``STEADY_TOLERANCE P`` of it refines ``P`` and becomes the anchor; a late
        one (delayed by a stall) is ignored, and ``STEADY_ARRIVALS`` off-grid ones in a row restart
        the learning.
        """
        if self.last_arrival is None or arrival <= self.last_arrival:
            self.last_arrival = arrival if self.last_arrival is None else self.last_arrival
            return
        if self.pose_period_s is None:
            self.pose_period_s = arrival - self.last_arrival
            self.last_arrival = arrival
            return
        k = round((arrival - self.last_arrival) / self.pose_period_s)
        off = abs(arrival - self.last_arrival - k * self.pose_period_s)
        if k >= 1 and off <= STEADY_TOLERANCE * self.pose_period_s:
            self.pose_period_s += PERIOD_EWMA_GAIN * ((arrival - self.last_arrival) / k - self.pose_period_s)
            self.last_arrival = arrival
            self.steady += 1
            self.off_grid = 0
        else:
            self.off_grid += 1
            if self.off_grid >= STEADY_ARRIVALS:  # the arrivals changed rate or phase: learn again
                self.pose_period_s = None
                self.last_arrival = arrival
                self.steady = 0
                self.off_grid = 0

    def wants_pull_in(self, arrival: float) -> bool:
        """True when an unused fresh pose that arrived at ``arrival`` should run the next tick now.

        That is when the next tick's time is more than ``pull_in_s`` after the arrival.
        """
        p = self.params
        return self.deadline is not None and p.pull_in_s > 0.0 and self.wake_time() - arrival > p.pull_in_s
