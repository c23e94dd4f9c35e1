"""Deterministic replay of a recorded run through the executor's pure core (no ROS graph).

A bag recorded by the project's graph holds what the executor received (the delivered poses
``/link/zb/pose``, ``/link/zc/pose``, with their bag receive times) and what it sent
(``/cmd_vel``). :func:`replay` feeds the poses into a fresh
:class:`trajectory_tracking.executor.Executor` at their recorded times, asks it for a command
at each recorded tick, and returns the replayed commands next to the recorded ones.

Tick times. ``cmd_vel`` (geometry_msgs/Twist) carries no stamp, and its bag time is the
recorder's receive time, a fraction of a millisecond after the executor's clock reading. Each
tick that publishes ``executor/reference`` (or, for a triggered controller, ``link/request``) stamps
it with that clock reading, so :func:`tick_times` takes, for each ``cmd_vel`` message, the stamp
of such a message published by the same tick (the latest stamp no later than the ``cmd_vel``'s
bag time and within ``match_s`` before it), and falls back to the bag time otherwise. With the
executor's ``reference_rate_hz`` above its ``rate_hz`` (the regression bags are recorded so)
every running tick is stamped: the replay then uses the executor's own clock readings. Bags
recorded since ``executor/tick`` exists (one stamped message per tick, whatever
``reference_rate_hz``) have every tick's reading: a plain ``sim.launch record:=true`` bag (30 Hz
reference) then replays as exactly as the regression bags.

Poses. The delivered ``zb`` poses, and the ``zc`` ones for ``two_points`` (the heading) and
``orientation`` (the node subscribes them too: each ``zb`` waits for the ``zc`` of its frame and
the pair is gated, :mod:`trajectory_tracking.pose_pairing`; without them the replay would use a
``zb`` earlier than the executor did, or one it refused).

Run control. The accepted ``executor/stop``, ``pause``, ``resume`` and ``start`` calls are
recorded on ``executor/run_control`` (:func:`run_control_events`); the replay makes each call
on the executor at its recorded stamp, before the first tick at or after it. A bag without that
topic (recorded before it existed) infers the start of a ``start_on: service`` run from the
first reference, as before. A recorded live tuning change (a ``tuning`` event there, its values
on ``executor/tuning/parameter_updates``) is applied at its stamp through
:meth:`Executor.apply_tuning`, as the live loop does (:mod:`trajectory_tracking.bag_tuning`).

The recorded status (:func:`recorded_status`: the typed ``TrackingStatus``, or an old bag's JSON
string, through :func:`trajectory_tracking.bagio.status_dicts`) says what the recorded executor
was doing; :func:`state_agreement` compares it with the replay's states.

Pose arrival times are the recorder's receive times (not the executor's): a pose that reached
the recorder just after a tick may have reached the executor just before it, and then the
replayed command for that tick uses the previous pose (predicted forward). That is the one
source of difference; the tolerances of the tests are stated for it.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from typing import Any, Dict, List, Mapping, Optional, Tuple, Union

import numpy as np

from . import bagio
from .bag_tuning import TuningReplay
from .bagio import BagData
from .controllers import registry
from .executor import Executor, ExecutorParams
from .executor_params import refuse_old_mode
from .run_control import TUNING, apply_event, event_name
from .trajectory import Trajectory, load

#: Replay tolerances per controller (registry name): the replayed commands may differ from the
#: recorded ones by at most these (see the module docstring for the one source of difference).
TOLERANCES: Dict[str, Dict[str, float]] = {
    # p50: a tick whose time and inputs are in the bag reproduces the recorded command to float
    # rounding (measured 0; 1e-6 leaves room for another libm/numpy, and a 1 % change of k
    # already moves the median by ~5e-5 m/s); p99: the ticks next to an ambiguous pose order
    # or an unrecorded tick time (measured 2e-10 m/s, 3e-7 rad/s; 3e-4 rad/s in a loaded run);
    # max: a tick whose time is not in the bag at all (a recorder or executor stall on the
    # 2-core machine; measured 2e-3 m/s, 1.8e-2 rad/s, robust and intermittent); the same for all
    name: {"dv_p50": 1e-6, "dw_p50": 1e-6, "dv_p99": 1e-5, "dw_p99": 1e-3, "dv_max": 5e-3, "dw_max": 5e-2}
    for name in registry.NAMES
}

#: A ``cmd_vel`` message and the request of the same tick are at most this far apart [s].
MATCH_S = 0.004

#: A ``cmd_vel`` reaches the recorder at most this long after the tick that sent it [s].
MAX_LAG_S = 0.1

#: Messages the recorder received within this of each other were taken in one batch [s].
BATCH_S = 0.0015

#: A pose whose bag time is within this of a tick's time may have reached the executor on
#: either side of that tick [s] (see the module docstring).
ORDER_WINDOW_S = 0.003


@dataclass
class ReplayResult:
    """Replayed and recorded commands at each recorded tick.

    Attributes:
        t: tick times used (executor clock where stamped, else bag time) [s], shape (N,).
        stamped: whether each tick time is the executor's own stamp, shape (N,).
        v, w: replayed commands [m/s, rad/s].
        v_rec, w_rec: recorded ``cmd_vel`` [m/s, rad/s].
        states: executor state after each replayed tick.
        poses_fed: delivered poses given to the executor.
        poses_accepted: of those, accepted by it.
        ambiguous: ticks with a pose recorded within the order window.
        reordered: of those, ticks where the pose had to go on the other side of the tick
            than its bag time says.
        notes: why the replay cannot match the recording, when the bag says so (e.g. the
            recorded run started before the bag's first tick: the start is not in the bag).
        tuned: ``(stamp [s], changes)`` of each recorded tuning change applied.
    """

    t: np.ndarray
    stamped: np.ndarray
    v: np.ndarray
    w: np.ndarray
    v_rec: np.ndarray
    w_rec: np.ndarray
    states: List[str]
    poses_fed: int
    poses_accepted: int
    ambiguous: int = 0
    reordered: int = 0
    notes: List[str] = field(default_factory=list)
    tuned: List[Tuple[float, Dict[str, Any]]] = field(default_factory=list)

    @property
    def dv(self) -> np.ndarray:
        """``|v − v_rec|`` [m/s]."""
        return np.abs(self.v - self.v_rec)

    @property
    def dw(self) -> np.ndarray:
        """``|w − w_rec|`` [rad/s]."""
        return np.abs(self.w - self.w_rec)

    def summary(self) -> Dict[str, Any]:
        """Statistics of the differences (JSON-able)."""
        out: Dict[str, Any] = {
            "ticks": len(self.t),
            "stamped_ticks": int(np.sum(self.stamped)),
            "poses_fed": self.poses_fed,
            "poses_accepted": self.poses_accepted,
            "running_ticks": sum(1 for s in self.states if s == "running"),
            "ambiguous_ticks": self.ambiguous,
            "reordered_ticks": self.reordered,
            "notes": list(self.notes),
            "tuning_changes": len(self.tuned),
        }
        for name, d in (("dv", self.dv), ("dw", self.dw)):
            out[f"{name}_max"] = float(np.max(d)) if d.size else 0.0
            out[f"{name}_p99"] = float(np.percentile(d, 99)) if d.size else 0.0
            out[f"{name}_p50"] = float(np.percentile(d, 50)) if d.size else 0.0
        out["v_rms"] = float(np.sqrt(np.mean(self.v_rec**2))) if self.v_rec.size else 0.0
        out["w_rms"] = float(np.sqrt(np.mean(self.w_rec**2))) if self.w_rec.size else 0.0
        return out


def _pair_by_order(
    cmd_t: np.ndarray, stamps: np.ndarray, stamp_bag_t: np.ndarray, max_lag_s: float
) -> Tuple[np.ndarray, np.ndarray]:
    """Pair each stamped message of a tick with that tick's ``cmd_vel``.

    Both go out once per tick, ``cmd_vel`` first, so the recorder normally receives a tick's
    ``cmd_vel`` just before its stamped message: message ``k`` (stamp ``stamps[k]``, received
    at ``stamp_bag_t[k]``) goes with the last ``cmd_vel`` received before it, unless that one
    was received before the stamp (then the two arrived swapped: the next one), and always
    after the previous pair's ``cmd_vel`` (pairs keep their order; a dropped message does not
    shift the later pairs).
    """
    out = cmd_t.copy()
    stamped = np.zeros(cmd_t.shape, dtype=bool)
    n = cmd_t.size
    prev = -1
    last_before = np.searchsorted(cmd_t, stamp_bag_t, side="right") - 1
    for k in range(stamps.size):
        s = stamps[k]
        j = int(last_before[k])
        if j < 0 or cmd_t[j] < s - 1e-6:
            j += 1
        if j <= prev:
            j = prev + 1
        if j >= n or cmd_t[j] < s - 1e-6 or cmd_t[j] - s > max_lag_s:
            continue
        out[j] = s
        stamped[j] = True
        prev = j
    return out, stamped


def _pair_latest(
    cmd_t: np.ndarray, stamps: np.ndarray, max_lag_s: float, zero: Optional[np.ndarray] = None
) -> Tuple[np.ndarray, np.ndarray]:
    """Pair each ``cmd_vel`` with the ``executor/tick`` of the tick that sent it.

    The recorder gets the two topics over separate connections, ``executor/tick`` (queue 100)
    often tens of milliseconds late, and ``cmd_vel`` (queue 1: the latest command when the
    connection falls behind, older ones dropped) in bursts after a stall of the recorder: so
    the ``executor/tick`` *receive* times say nothing, only its stamps. A ``cmd_vel`` goes with
    the latest tick stamped at or before its receipt (the command goes out right after its
    clock reading); a burst (two ``cmd_vel`` with the same latest tick) takes the ticks before,
    one each, from its end (one ``cmd_vel`` per tick), unless the later one is a zero (``zero``:
    which ``cmd_vel`` are zero) that finds no tick left: one of the zeros the node publishes
    outside its loop, left unstamped. A ``cmd_vel`` more than ``max_lag_s`` after its tick (e.g.
    after the executor stopped publishing ticks) stays unstamped.
    """
    k = np.searchsorted(stamps, cmd_t, side="right") - 1
    ok = (k >= 0) & (cmd_t - stamps[np.clip(k, 0, None)] <= max_lag_s)
    for j in range(k.size - 2, -1, -1):
        if ok[j] and ok[j + 1] and k[j] >= k[j + 1]:
            if zero is not None and zero[j + 1]:
                # a zero the node sent outside its loop (the end, a stop or pause call, shutdown:
                # no tick message): unstamped, rather than pushing the ones before onto older ticks
                ok[j + 1] = False
                continue
            k[j] = k[j + 1] - 1
            ok[j] = bool(k[j] >= 0 and cmd_t[j] - stamps[k[j]] <= max_lag_s)
    out = cmd_t.copy()
    out[ok] = stamps[k[ok]]
    return out, ok


def tick_times(bag: BagData, max_lag_s: float = MAX_LAG_S) -> Tuple[np.ndarray, np.ndarray]:
    """The executor's clock reading of each recorded ``cmd_vel`` (see the module docstring).

    A bag with ``executor/tick`` (one per tick, recorded since the topic exists): each
    ``cmd_vel`` takes the stamp of its tick (:func:`_pair_latest`). Older bags, and a
    ``cmd_vel`` no tick message explains: the ``executor/reference`` messages are paired with
    the ``cmd_vel`` messages in publish order (both go out once per running tick, cmd_vel
    first); ticks without a reference (before the start, stale poses, pauses) take the stamp of
    the ``link/request`` of the same tick if there is one within ``max_lag_s`` before, else
    their bag time.

    Returns:
        ``(times, stamped)``: shape (N,) each, N the number of ``cmd_vel`` messages.
    """
    cmd = bag.require(bagio.CMD_VEL, "the recorded commands")
    t = cmd.t.copy()
    stamped = np.zeros(t.shape, dtype=bool)
    tick = bag.get(bagio.TICK)
    if tick is not None and tick.stamp is not None and tick.stamp.size:
        # executor/tick (bags recorded since the topic): every tick's clock reading
        t, stamped = _pair_latest(cmd.t, tick.stamp, max_lag_s, (cmd["v"] == 0.0) & (cmd["w"] == 0.0))
    ref = bag.get(bagio.REFERENCE)
    if ref is not None and ref.stamp is not None and ref.stamp.size:
        # the running ticks executor/reference was published on (every one at reference_rate_hz >
        # rate_hz, as the regression bags are recorded): published right after their cmd_vel
        t_ref, s_ref = _pair_by_order(cmd.t, ref.stamp, ref.t, max_lag_s)
        fill = s_ref & ~stamped
        t[fill] = t_ref[fill]
        stamped |= fill
    req = bag.get(bagio.REQUEST)
    if req is not None and req.stamp is not None and not np.all(stamped):
        free = np.flatnonzero(~stamped)
        s = req.stamp
        idx = np.searchsorted(s, cmd.t[free], side="right") - 1
        ok = idx >= 0
        cand = s[np.clip(idx, 0, None)]
        near = ok & (cmd.t[free] - cand <= min(max_lag_s, MATCH_S)) & (cmd.t[free] - cand >= 0)
        taken = set(np.round(t[stamped], 9).tolist())
        for j, c, hit in zip(free, cand, near):
            if hit and round(float(c), 9) not in taken:
                t[j] = c
                stamped[j] = True
                taken.add(round(float(c), 9))
    # stamps from different topics must keep the ticks' order: one that does not is dropped
    idx = np.flatnonzero(stamped)
    if idx.size > 1:
        keep = np.concatenate(([True], np.diff(t[idx]) > 0))
        while not np.all(keep):
            stamped[idx[~keep]] = False
            idx = np.flatnonzero(stamped)
            keep = np.concatenate(([True], np.diff(t[idx]) > 0))
    # a tick without a stamp (a recorder hiccup dropped or delayed its reference; before the
    # start): its bag time minus the recorder's typical lag, kept between its neighbours
    if np.any(stamped) and not np.all(stamped):
        lag = float(np.median(cmd.t[stamped] - t[stamped]))
        free = np.flatnonzero(~stamped)
        guess = cmd.t[free] - lag
        idx = np.flatnonzero(stamped)
        pos = np.searchsorted(idx, free)
        lo = np.where(pos > 0, t[idx[np.clip(pos - 1, 0, None)]], -np.inf)
        hi = np.where(pos < idx.size, t[idx[np.clip(pos, None, idx.size - 1)]], np.inf)
        t[free] = np.clip(guess, lo + 1e-6, hi - 1e-6)
    return _fill_on_grid(t, stamped), stamped


def _fill_on_grid(t: np.ndarray, stamped: np.ndarray) -> np.ndarray:
    """Unstamped ticks between two stamped ones that lie a whole number of periods apart: on that grid.

    The executor ticks on a fixed grid (the monotonic loop's phase lock moves it by at most
    150 µs a period), so ``n - 1`` ticks between two stamped ones ``n`` periods apart fall at
    the ``n - 1`` even steps between them, far closer than the recorder's receive times say.
    Elsewhere (a stall and its catch-up) the guesses stay as they are; a tick pulled in by a
    pose (``pull_in_us``) is off the grid by up to a few milliseconds.
    """
    idx = np.flatnonzero(stamped)
    if idx.size < 2:
        return t
    adjacent = np.diff(idx) == 1
    if not np.any(adjacent):
        return t
    period = float(np.median(np.diff(t[idx])[adjacent]))
    out = t.copy()
    for a, b in zip(idx[:-1], idx[1:]):
        n = int(b - a)
        if n > 1 and period > 0 and abs((t[b] - t[a]) / period - n) < 0.5:
            out[a + 1 : b] = t[a] + (t[b] - t[a]) * np.arange(1, n) / n
    return out


def recorder_lag_corrector(cmd_t: np.ndarray, ticks: np.ndarray, stamped: np.ndarray) -> Any:
    """Estimate when the executor received a message from when the recorder did.

    Under load the recorder falls behind (its receive times, the bag times, come late by up to
    tens of milliseconds). Its excess lag at a moment is measured on the stamped ticks: the
    ``cmd_vel`` bag time minus the tick's stamp, minus the median (the normal latency). A
    pose's arrival at the executor is estimated as its bag time minus the excess lag of the
    ``cmd_vel`` received nearest to it.

    Returns:
        A function: bag times (N,) -> estimated arrival times (N,).
    """
    idx = np.flatnonzero(stamped)
    if idx.size == 0:
        return lambda tb: np.asarray(tb, dtype=float)
    bag_t = cmd_t[idx]
    lag = cmd_t[idx] - ticks[idx]
    excess = np.maximum(lag - float(np.median(lag)), 0.0)

    def correct(tb: np.ndarray) -> np.ndarray:
        tb = np.asarray(tb, dtype=float)
        out = tb.copy()
        lo = np.searchsorted(bag_t, tb - BATCH_S, side="left")
        hi = np.searchsorted(bag_t, tb + BATCH_S, side="right")
        for n in range(tb.size):
            if hi[n] > lo[n]:
                # the recorder took this pose in one batch with these commands: the largest
                # excess lag of the batch is that of its oldest message
                out[n] = tb[n] - float(np.max(excess[lo[n] : hi[n]]))
            else:
                j = int(np.clip(np.searchsorted(bag_t, tb[n]), 0, bag_t.size - 1))
                if j > 0 and abs(tb[n] - bag_t[j - 1]) < abs(bag_t[j] - tb[n]):
                    j -= 1
                out[n] = tb[n] - float(excess[j])
        return out

    return correct


def run_control_events(bag: BagData) -> Optional[List[Tuple[float, str]]]:
    """The recorded run-control calls ``(stamp [s], name)`` in time order; ``None`` without the topic."""
    ev = bag.get(bagio.RUN_CONTROL)
    if ev is None or ev.stamp is None or "seq" not in ev.fields:
        return None
    named = ((float(s), event_name(int(c))) for s, c in zip(ev.stamp, ev.fields["seq"]))
    return sorted((s, n) for s, n in named if n is not None)


def recorded_status(bag: BagData) -> List[Dict[str, Any]]:
    """The recorded executor's status dictionaries, in bag order, typed or JSON (``bagio.status_dicts``)."""
    return bagio.status_dicts(bag)[1]


def recorded_start(bag: BagData) -> Optional[float]:
    """The recorded executor's first start (``t_start_ros`` of the first status that has one) [s]."""
    for d in recorded_status(bag):
        t = d.get("t_start_ros")
        if t is not None and math.isfinite(float(t)):
            return float(t)
    return None


def state_agreement(bag: BagData, res: ReplayResult) -> Dict[str, Any]:
    """How often the replay runs when the recorded executor said ``running``.

    Each recorded status stamped ``ros_time`` while ``running`` is matched with the replayed
    state of the last tick before it.

    Returns:
        ``running_statuses`` (how many), ``replay_running_fraction`` (of those, the replay
        running too; NaN without any) and ``controllers`` (the statuses' controllers).
    """
    st = recorded_status(bag)
    running_t = np.array([float(d["ros_time"]) for d in st
                          if d.get("state") == "running" and d.get("ros_time") is not None])
    frac = math.nan
    if running_t.size and len(res.t):
        idx = np.clip(np.searchsorted(res.t, running_t) - 1, 0, len(res.t) - 1)
        frac = float(np.mean([res.states[i] == "running" for i in idx]))
    return {"running_statuses": int(running_t.size), "replay_running_fraction": frac,
            "controllers": sorted({str(d.get("controller")) for d in st})}


def _params(config: Mapping[str, Any]) -> ExecutorParams:
    refuse_old_mode(config)  # a recording's parameters name the controller, not the former mode
    values = {k: v for k, v in config.items() if k in ExecutorParams.__dataclass_fields__}
    return ExecutorParams.from_mapping(values)


def replay(
    bag: BagData,
    executor_params: Mapping[str, Any],
    trajectory: Union[str, Trajectory],
    pose_topic: str = bagio.DELIVERED_ZB,
    zc_topic: str = bagio.DELIVERED_ZC,
    t_max: Optional[float] = None,
    order_window_s: float = ORDER_WINDOW_S,
    forced: bool = True,
    executor: Optional[Executor] = None,
    tuning: bool = True,
) -> ReplayResult:
    """Feed the bag's delivered poses into a fresh executor at their recorded times.

    Args:
        bag: the recording (needs ``cmd_vel`` and the delivered poses).
        executor_params: the executor's parameters of the recorded run (``ExecutorParams``
            fields; others are ignored).
        trajectory: the trajectory of the run (name, path, or the object).
        pose_topic: the executor's ``zb`` input.
        zc_topic: its ``zc`` input (``two_points``: the heading; ``orientation``: the pose pairing and gates).
        t_max: replay only the ticks up to this bag time [s].
        order_window_s: a pose recorded within this of a tick is *ambiguous*: both orders are
            tried (see the module docstring); 0 feeds every pose at its bag time.
        forced: after each tick, the executor's command history (what its age compensation
            integrates) holds the *recorded* command of that tick, so each tick is replayed
            from the recorded past and a difference at one tick (an unrecorded tick time)
            does not propagate to the later ones; ``False``: free-running replay.
        executor: replay into this executor (e.g. one that already ran: the replay's first
            tick then moves its clock back, as a looping ``rosbag play`` does) instead of a
            fresh one built from ``executor_params`` and ``trajectory``.
        tuning: apply the recorded live tuning changes (``False``: leave them out, as before
            the replay applied them; the tests show such a replay fails).

    Returns:
        The replayed and recorded commands.
    """
    params = _params(executor_params)
    traj = trajectory if isinstance(trajectory, Trajectory) else load(trajectory)
    ex = Executor(params, traj) if executor is None else executor
    ticks, stamped = tick_times(bag)
    cmd = bag.require(bagio.CMD_VEL)
    zb = bag.require(pose_topic, "the poses the executor received")
    assert zb.stamp is not None
    zb_stamp = zb.stamp
    arrival = recorder_lag_corrector(cmd.t, ticks, stamped)
    poses: List[Tuple[float, int, int]] = [(float(t), 0, i) for i, t in enumerate(arrival(zb.t))]
    # the node feeds zc for two_points (the heading) and orientation (the zb-zc gates, and each zb
    # waits for its zc: pose_pairing), and subscribes it from the start (expect_zc)
    zc = bag.get(zc_topic) if params.heading_source in ("two_points", "orientation") else None
    if zc is not None:
        ex.pairing.expect_zc = True
        poses.extend((float(t), 1, i) for i, t in enumerate(arrival(zc.t)))
    poses.sort()
    n_ticks = len(ticks) if t_max is None else int(np.searchsorted(cmd.t, t_max, side="right"))
    v_rec, w_rec = cmd["v"][:n_ticks], cmd["w"][:n_ticks]
    # start_on = service: the recorded run was started by the service between the last tick
    # before the first reference (the first running tick publishes it) and that tick
    start_tick = -1
    events = run_control_events(bag)
    if events is None and params.start_on == "service":
        ref = bag.get(bagio.REFERENCE)
        if ref is not None and ref.stamp is not None:
            hits = np.flatnonzero(np.abs(ticks[:n_ticks] - float(ref.stamp[0])) < 1e-9)
            start_tick = int(hits[0]) if hits.size else -1
    # start_on receipt: the recorded executor started at the first tick after it accepted a pose,
    # so it accepted none before the tick ahead of its recorded start; what the recorder got earlier
    # never reached it (not subscribed yet) or was refused (its zc connection not up yet:
    # zc_unpaired). Fed, those would start the replay a motion-capture period or more early.
    t_begin = recorded_start(bag) if params.start_on == "receipt" else None
    if t_begin is not None and not any(n == "start" and t_ev <= t_begin for t_ev, n in events or []):
        tick_msgs = bag.get(bagio.TICK)
        known = ticks[:n_ticks][stamped[:n_ticks]]  # the executor's own readings, not the guesses
        if tick_msgs is not None and tick_msgs.stamp is not None:
            known = np.concatenate((known, tick_msgs.stamp))
        before = np.sort(known[known < t_begin - 1e-9])
        if before.size:  # (started at its first recorded tick: on any pose it had before it)
            # a zb held for its zc (pose_pairing) is accepted up to zc_pair_wait_s after its arrival
            t_gate = float(before[-1]) - order_window_s - (params.zc_pair_wait_s if zc is not None else 0.0)
            poses = [ev for ev in poses if ev[0] >= t_gate]
    if t_begin is not None and n_ticks:
        # the start tick's clock reading is the recorded start (its tick message may be missing:
        # the recorder's executor/tick connection can come up after its cmd_vel one)
        j = int(np.argmin(np.abs(ticks[:n_ticks] - t_begin)))
        if not stamped[j] and abs(float(ticks[j]) - t_begin) < 0.5 / params.rate_hz \
                and (j == 0 or ticks[j - 1] < t_begin) and (j + 1 >= len(ticks) or ticks[j + 1] > t_begin):
            ticks, stamped = ticks.copy(), stamped.copy()
            ticks[j], stamped[j] = t_begin, True
            ticks = _fill_on_grid(ticks, stamped)
    notes = []
    unrecorded: List[float] = []  # ticks of the recorded run before the bag's first cmd_vel
    if t_begin is not None and n_ticks and t_begin < float(ticks[0]) - 0.5 / params.rate_hz:
        # the run started before the recorder got its first command: the replay starts at the
        # recorded start too (else its reference runs behind by the difference on every tick), and
        # ticks at the tick messages before the first command (their commands are not in the bag)
        tick_msgs = bag.get(bagio.TICK)
        stamps = np.zeros(0) if tick_msgs is None or tick_msgs.stamp is None else tick_msgs.stamp
        unrecorded = sorted({t_begin, *(float(x) for x in stamps if t_begin < x < float(ticks[0]) - 1e-9)})
        notes.append(f"the recorded run started {float(ticks[0]) - t_begin:.3f} s before the bag's first "
                     f"command (the recorder subscribed late): replayed from its recorded start, "
                     f"{len(unrecorded)} tick(s) without a recorded command")
    tuner, events = TuningReplay.of_bag(bag, events, tuning)
    counts = {"fed": 0, "accepted": 0}

    def feed(target: Executor, ev: Tuple[float, int, int], now: float) -> None:
        _, kind, i = ev
        if kind == 0:
            q = (zb["qx"][i], zb["qy"][i], zb["qz"][i], zb["qw"][i])
            counts["fed"] += 1
            counts["accepted"] += bool(target.on_pose(float(zb_stamp[i]), now, (zb["x"][i], zb["y"][i]), q))
        else:
            assert zc is not None and zc.stamp is not None
            target.on_zc_pose(float(zc.stamp[i]), now, (zc["x"][i], zc["y"][i]))

    v = np.zeros(n_ticks)
    w = np.zeros(n_ticks)
    states = [""] * n_ticks
    p = 0
    ambiguous = flipped = 0
    last_t = -math.inf
    for t in unrecorded:  # (as below, without a recorded command: the poses in their bag order)
        while p < len(poses) and poses[p][0] <= t:
            feed(ex, poses[p], max(poses[p][0], last_t))
            p += 1
        ex.command(t)
        last_t = t
    for i in range(n_ticks):
        t = float(ticks[i])
        while True:
            t_ev = events[0][0] if events and events[0][0] <= t else math.inf
            if p < len(poses) and poses[p][0] <= t - order_window_s and poses[p][0] < t_ev:
                # a pose kept after the previous tick arrives, for the executor, after that tick
                feed(ex, poses[p], max(poses[p][0], last_t))
                p += 1
            elif events and t_ev < math.inf:  # a recorded run-control call, in time order
                name = events.pop(0)[1]
                if name == TUNING:  # applied at the start of its tick, as the live loop does
                    tuner.apply(ex, t_ev)
                else:
                    apply_event(ex, name, t_ev)
            else:
                break
        amb = []
        q = p
        while q < len(poses) and poses[q][0] < t + order_window_s:
            amb.append(poses[q])
            q += 1
        if i == start_tick:
            ex.start(t)
        natural = sum(1 for ev in amb if ev[0] <= t)
        if not amb or order_window_s <= 0:
            for ev in amb[:natural]:
                feed(ex, ev, max(ev[0], last_t))
            p += natural
            c = ex.command(t)
        else:
            # unrecorded order: try feeding the first k ambiguous poses before the tick, keep
            # the k whose command is closest to the recorded one (ties: the bag's order)
            ambiguous += 1
            saved = dict(counts)
            best: Optional[Tuple[float, int, Executor, Any, Dict[str, int]]] = None
            order = [natural, *[k for k in range(len(amb) + 1) if k != natural]]
            for k in order:
                trial = copy.deepcopy(ex)
                counts.update(saved)
                for ev in amb[:k]:
                    feed(trial, ev, max(min(ev[0], t), last_t))
                ct = trial.command(t)
                err = abs(ct.v - v_rec[i]) + abs(ct.w - w_rec[i])
                if best is None or err < best[0] - 1e-12:
                    best = (err, k, trial, ct, dict(counts))
            assert best is not None
            _, k, ex, c, got = best
            counts.update(got)
            flipped += k != natural
            p += k
        v[i], w[i], states[i] = c.v, c.w, c.state
        last_t = t
        if forced:
            # the recorded command becomes the one the executor remembers having sent at t: the
            # age compensation (2.1) of the later ticks integrates it, not the replayed one
            ex.override_last_command(t, float(v_rec[i]), float(w_rec[i]))
    while p < len(poses) and (t_max is None or poses[p][0] <= t_max):
        feed(ex, poses[p], max(poses[p][0], last_t))
        p += 1
    return ReplayResult(
        t=ticks[:n_ticks],
        stamped=stamped[:n_ticks],
        v=v,
        w=w,
        v_rec=v_rec,
        w_rec=w_rec,
        states=states,
        poses_fed=counts["fed"],
        poses_accepted=counts["accepted"],
        ambiguous=ambiguous,
        reordered=flipped,
        notes=notes + tuner.notes,
        tuned=list(tuner.applied),
    )
