"""When the executor's next ``cmd_vel`` tick is due: a pure schedule for its 120 Hz loop (no ROS).

The executor's ``monotonic`` loop (``nodes/executor_loop.py``) asks this schedule how long to sleep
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
- **Pull-in** (``pull_in_s > 0``): a fresh pose with the next tick more than ``pull_in_s`` away
  runs that tick at once (it bounds the pose-to-command latency of a pose that missed its
  phase-locked tick). It *replaces* the next tick, never adds one: it uses the next grid slot,
  the ticks after it come ``T + catchup_margin_s`` apart until the loop is back on its grid, and
  no pull-in is granted ahead of the grid. So the ticks never run more than one slot ahead of
  the grid, whatever the pose rate.
- **Stalls** (the process or the machine frozen for longer than a period): the first tick due
  in the stall runs when it ends (late); the other ticks it swallowed are *caught up*, not
  dropped: the loop, behind its grid, runs slightly fast, no period shorter than ``T -
  catchup_margin_s`` and within the rate cap, until it is back on its grid (``caught_up_ticks``
  counts the ticks run in a slot already past). So the long-run rate stays ``rate_hz`` under
  stalls shorter than ``catchup_s``. While the poses are steady the catch-up ticks are spread
  up to the next predicted arrival + ``phase_target_s`` (the schedule learns the arrivals' grid
  ``anchor + k P``), so a tick still falls just after each pose.
- **Resync**: more than ``catchup_s`` behind the grid, the missed ticks are dropped
  (``resyncs``, ``dropped_ticks``) and the grid restarts one period from now.
- **Rate cap** (the contract): in any window ``[s, s + rate_window_s)`` at most ``max_ticks =
  floor((1 + rate_tolerance) rate_hz rate_window_s)`` ticks (121 in any second at 120 Hz). A
  hard rule on the tick times, checked on every tick and pull-in: a tick never runs earlier than
  ``rate_window_s`` after the ``max_ticks``-th tick before it (it waits; a pull-in is refused).
  It binds when the rules above would run faster (the phase lock shortening every period, a
  catch-up of more ticks than the window's spare one at 120 Hz). A stall swallowing ``k > 2``
  periods then takes about ``k - 2`` s to make up, and meanwhile the cap holds, once a window,
  a gap shorter than the stall (the window's fast ticks come round again; a pose arriving
  then waits for it: the pull-in bound does not hold while the cap binds). The fast catch-up
  is kept for the rate: under frequent short stalls (the time frozen in a window is spare)
  it makes up what a catch-up paced at the cap would lose.

All times are seconds on one monotonic clock (the node uses ``time.monotonic()``).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Deque, Optional

from trajectory_tracking.errors import require

STEADY_ARRIVALS = 3
"""Arrivals on the learnt grid before the catch-up is aligned to the poses; as many off it in a
row restart the learning."""
STEADY_TOLERANCE = 0.05
"""How far from the learnt grid ``anchor + k P`` an arrival may be, as a share of ``P``."""
PERIOD_EWMA_GAIN = 0.1
"""Weight of each on-grid arrival in the running estimate of the pose period ``P``."""
STALL_S = 0.5e-3
"""A tick that ran or ended this much later than planned was stalled [s] (a backlog grown
without one is the rate cap's doing)."""
ON_GRID_TOLERANCE_S = 10e-6
"""How much earlier than its grid slot a tick may have run with the loop still on its grid
(a pull-in is granted only then) [s]."""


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
        rate_window_s: the rate cap's window [s], > 0.
        rate_tolerance: the rate cap: at most ``(1 + rate_tolerance) rate_window_s / period_s``
            ticks (rounded down, at least 1) in any window of ``rate_window_s``, >= 0.
    """

    period_s: float
    catchup_s: float = 1.0
    catchup_margin_s: float = 1.5e-3
    phase_max_s: float = 150e-6
    phase_target_s: float = 1e-3
    phase_gain: float = 0.3
    pull_in_s: float = 2.5e-3
    rate_window_s: float = 1.0
    rate_tolerance: float = 0.01

    def __post_init__(self) -> None:
        names = ("period_s", "catchup_s", "catchup_margin_s", "phase_max_s", "phase_target_s", "phase_gain",
                 "pull_in_s", "rate_window_s", "rate_tolerance")
        for name in names:
            value = getattr(self, name)
            require(isinstance(value, (int, float)) and math.isfinite(value), name,
                    f"must be finite, got {value!r}")
            require(value >= 0.0, name, f"must be >= 0, got {value!r}")
        require(self.period_s > 0.0, "period_s", f"must be > 0, got {self.period_s!r}")
        require(self.rate_window_s > 0.0, "rate_window_s", f"must be > 0, got {self.rate_window_s!r}")
        require(0.0 < self.phase_gain <= 1.0, "phase_gain", f"must be in (0, 1], got {self.phase_gain!r}")
        require(0.0 < self.catchup_margin_s <= self.period_s, "catchup_margin_s",
                f"must be in (0, period {self.period_s:g} s], got {self.catchup_margin_s!r}")

    @property
    def max_ticks(self) -> int:
        """The rate cap: the most ticks in any window ``[s, s + rate_window_s)``."""
        return max(1, math.floor((1.0 + self.rate_tolerance) * self.rate_window_s / self.period_s + 1e-9))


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
        stalled_ticks: grid slots that passed while the loop was stalled (the backlog, the slots
            already past at a tick's end, grew over a tick that ran or ended late).
        caught_up_ticks: of those, the ticks made up since (neither dropped nor still owed).
        resyncs: how many times the loop was more than ``catchup_s`` behind its grid (the grid
            restarted).
        dropped_ticks: how many grid ticks those resyncs dropped.
        capped: how many ticks the rate cap delayed, and pull-ins it refused.
        ahead_s: how much earlier than its grid slot the last tick ran [s] (< 0: later).
        pose_period_s: the learnt period ``P`` of the pose arrivals [s] (``None`` until learnt).
        steady: arrivals on the learnt grid since the learning (re)started; the catch-up is
            aligned to the poses from ``STEADY_ARRIVALS`` on.
    """

    def __init__(self, params: TickScheduleParams) -> None:
        self.params = params
        self.deadline: Optional[float] = None
        self.last_tick: Optional[float] = None
        self.phase_err = 0.0
        self.backlog = 0  # grid slots already past at the end of the last tick
        self.stalled_ticks = 0
        self.caught_up_ticks = 0
        self.resyncs = 0
        self.dropped_ticks = 0
        self.capped = 0
        self.ahead_s = 0.0
        self.planned: Optional[float] = None  # the wake time last returned (the loop sleeps to it)
        self.recent: Deque[float] = deque(maxlen=params.max_ticks)  # the last max_ticks tick times
        self.last_arrival: Optional[float] = None  # the anchor: the last arrival on the learnt grid
        self.pose_period_s: Optional[float] = None  # the learnt period P of the arrivals [s]
        self.steady = 0  # arrivals on the learnt grid since the learning (re)started
        self.off_grid = 0  # arrivals off that grid in a row

    def start(self, now: float) -> float:
        """Start the grid one period after ``now``; returns the first tick's time."""
        self.deadline = now + self.params.period_s
        self.last_tick = None
        self.backlog = 0
        self.phase_err = 0.0
        self.ahead_s = 0.0
        self.planned = self.wake_time()
        return self.planned

    def earliest_allowed(self) -> float:
        """The rate cap: the earliest time the next tick may run (``-inf``: any time).

        ``rate_window_s`` after the ``max_ticks``-th tick before it, so that no window ``[s, s +
        rate_window_s)`` holds more than ``max_ticks`` ticks.
        """
        if len(self.recent) < self.params.max_ticks:
            return -math.inf
        return self.recent[0] + self.params.rate_window_s

    def wake_time(self) -> float:
        """When the next tick runs: the grid time, moved into ``last tick + T ± catchup_margin_s``.

        Never before the rate cap allows (:meth:`earliest_allowed`). Behind the grid (after a
        stall) no period is shorter than ``T - catchup_margin_s``; ahead of it (after a pull-in)
        none is longer than ``T + catchup_margin_s``.
        """
        return max(self._wanted_time(), self.earliest_allowed())

    def _wanted_time(self) -> float:
        """:meth:`wake_time` without the rate cap."""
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
        ``phase_target_s``, ``n`` the grid slots up to there (so no tick runs ahead of its slot);
        None when that ``n`` does not keep every period in ``[T - catchup_margin_s, T]``.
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
        # the grid slots in the span (the backlog included): as many ticks, none ahead of its slot
        n = math.floor((target - self.deadline) / p.period_s + 1e-9) + 1
        if not n_min <= n <= n_max:
            return None
        return self.last_tick + span / n

    def after_tick(self, tick_time: float, now: float) -> float:
        """A tick ran at ``tick_time`` (its start); it is ``now``. Returns when the next one runs.

        The tick used the next grid slot, and the grid advances one period (plus the phase
        lock's step). Slots already past are caught up; a backlog over ``catchup_s`` restarts
        the grid one period after ``now`` (its slots dropped).
        """
        p = self.params
        if self.deadline is None:
            raise RuntimeError("TickSchedule.after_tick before start")
        if tick_time < self.earliest_allowed() - 1e-9:
            self.capped += 1  # run before the cap allowed (the caller did not wait): counted, kept
        self.recent.append(tick_time)
        self.ahead_s = self.deadline - tick_time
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
            self.backlog = 0
        backlog = int((now - self.deadline) / p.period_s) + 1 if self.deadline <= now else 0
        planned = tick_time if self.planned is None else self.planned
        if backlog > self.backlog and (tick_time - planned) + (now - tick_time) > STALL_S:
            self.stalled_ticks += backlog - self.backlog  # not a tick the rate cap delayed
        self.backlog = backlog
        self.caught_up_ticks = max(self.caught_up_ticks,
                                   self.stalled_ticks - self.dropped_ticks - backlog)
        wanted = self._wanted_time()
        if wanted < self.earliest_allowed():
            self.capped += 1
        self.planned = max(wanted, self.earliest_allowed())
        return self.planned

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

    def wants_pull_in(self, arrival: float, now: Optional[float] = None) -> bool:
        """True when an unused fresh pose that arrived at ``arrival`` should run the next tick now.

        That is when the next tick's time (the one :meth:`after_tick` returned, which the loop
        sleeps to) is more than ``pull_in_s`` after the arrival, the loop is on its grid (the last
        tick ran no earlier than its slot: a pull-in replaces the next tick, never adds one) and
        the rate cap allows a tick at ``now`` (default ``arrival``).
        """
        p = self.params
        if self.deadline is None or p.pull_in_s <= 0.0 or self.ahead_s > ON_GRID_TOLERANCE_S:
            return False
        planned = self.planned if self.planned is not None else self._wanted_time()
        if planned - arrival <= p.pull_in_s:
            return False
        if (arrival if now is None else now) < self.earliest_allowed():
            self.capped += 1
            return False
        return True
