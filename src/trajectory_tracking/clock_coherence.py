"""Coherence of the executor's clock and delay assumptions with its inputs (pure, no ROS).

Three things the executor cannot see from one pose:

- **Delay against timeout** (:func:`check_delay_coherence`, at start): a pose is used up to
  ``delay_s`` old (the assumption of the bound (3.8)) and is stale beyond ``pose_timeout_s``.
  With ``pose_timeout_s <= delay_s`` every pose of the configured link is stale on arrival and
  the run never starts; with ``delay_s < link_delay_s`` (the link's configured delay) the bound
  assumes poses fresher than the link delivers. Both are refused with the numbers.
- **Why no pose is usable** (:class:`PoseAgeMonitor`): counts the poses that arrive already
  older than ``pose_timeout_s``, keeps the age of the latest one, and
  :func:`waiting_reason` turns those and the executor's rejection counters into the
  ``waiting`` state's reason.
- **A clock offset** between the motion-capture stamps and this clock
  (:class:`PoseAgeMonitor` too): the running minimum of ``receive time − stamp`` over the last
  :data:`OFFSET_WINDOW` poses, minus ``link_delay_s``, is the offset estimate (the fastest
  delivery has no queueing: it is the link's delay plus the offset). Beyond
  ``clock_offset_tolerance_s`` it is warned about once per episode: a mocap clock 0.3 s behind
  otherwise only shows as a steady bias of the age compensation (2.1).

A small backward step of the clock (:func:`classify_backward_step`): up to
``clock_back_tolerance_s`` the executor holds (zero velocity, trajectory time kept) until the
clock passes the old time again; beyond it, it resets as before.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Deque, Dict, List, Mapping, Optional, Tuple

from trajectory_tracking.errors import require

OFFSET_WINDOW = 100
"""Poses over which the minimum age is taken (10 s at the default 10 Hz motion capture)."""

OFFSET_MIN_SAMPLES = 20
"""Poses needed before an offset is estimated (and warned about)."""

HOLD, RESET, FORWARD = "hold", "reset", "forward"
"""What :func:`classify_backward_step` says about a clock reading."""


def check_delay_coherence(delay_s: float, pose_timeout_s: float, link_delay_s: float) -> None:
    """Refuse a delay assumption that the pose timeout cannot serve.

    Args:
        delay_s: the assumed worst age of a pose when it is used [s] (3.3).
        pose_timeout_s: a pose older than this is stale [s].
        link_delay_s: the link's configured delay [s] (0: unknown or none).

    Raises:
        ParameterError: ``pose_timeout_s <= delay_s`` (every pose of that age is stale: the run
            would wait for a usable pose for ever), or ``delay_s < link_delay_s``.
    """
    require(pose_timeout_s > delay_s, "pose_timeout_s",
            f"{pose_timeout_s:g} s cannot serve delay_s = {delay_s:g} s (the assumed worst age of a pose):"
            f" every pose that old would be stale on arrival and the run would never start; set"
            f" pose_timeout_s > delay_s (e.g. {delay_s + 0.5:.3g}) or reduce the link delay")
    require(delay_s >= link_delay_s, "delay_s",
            f"{delay_s:g} s is below link_delay_s = {link_delay_s:g} s: the bound (3.8) would assume poses"
            f" fresher than the link delivers; set delay_s >= link_delay_s + one motion-capture period")


def classify_backward_step(last_s: Optional[float], now_s: float, ignore_s: float,
                           hold_s: float) -> Tuple[str, float]:
    """What a clock reading means against the latest one.

    Args:
        last_s: the latest clock reading seen (``None``: the first).
        now_s: this reading [s].
        ignore_s: a step back up to this is scheduling noise [s] (``FORWARD``).
        hold_s: ``clock_back_tolerance_s``: a step back up to this holds [s].

    Returns:
        ``(kind, step)``: ``FORWARD`` (forward, or back by at most ``ignore_s``), ``HOLD``
        (back by more than ``ignore_s``, at most ``max(hold_s, ignore_s)``: keep the reference,
        zero velocity until the clock passes ``last_s``) or ``RESET`` (back by more); ``step``
        the step back [s] (``0`` when forward).
    """
    if last_s is None or now_s >= last_s - ignore_s:
        return FORWARD, max(0.0, (last_s - now_s) if last_s is not None else 0.0)
    back = last_s - now_s
    return (HOLD if back <= hold_s else RESET), back


class PoseAgeMonitor:
    """Ages of the received poses: too old on arrival, the latest age, the clock offset.

    Args:
        pose_timeout_s: a pose older than this on arrival is counted ``too_old`` [s].
        link_delay_s: the link's configured delay [s], subtracted from the minimum age.
        tolerance_s: ``clock_offset_tolerance_s``: a larger ``|offset|`` is warned about [s].
        window: poses over which the minimum age is taken.
        min_samples: poses needed before an estimate.
    """

    def __init__(self, pose_timeout_s: float, link_delay_s: float, tolerance_s: float,
                 window: int = OFFSET_WINDOW, min_samples: int = OFFSET_MIN_SAMPLES) -> None:
        self.pose_timeout_s = pose_timeout_s
        self.link_delay_s = link_delay_s
        self.tolerance_s = tolerance_s
        self.min_samples = min_samples
        self.too_old = 0
        self.last_age: Optional[float] = None
        self.offset_warnings = 0
        self._ages: Deque[Tuple[int, float]] = deque()  # monotone (index, age): sliding minimum
        self._n = 0
        self._window = window
        self._offset_bad = False

    def on_pose(self, stamp_s: float, now_s: float) -> Optional[str]:
        """A pose with a finite stamp arrives at ``now_s`` (accepted or not).

        Returns:
            A warning to log when the offset estimate has just gone beyond the tolerance
            (once per episode: again only after it came back within), else ``None``.
        """
        age = now_s - stamp_s
        if not math.isfinite(age):
            return None
        self.last_age = age
        if age > self.pose_timeout_s:
            self.too_old += 1
        n = self._n
        self._n += 1
        q = self._ages
        while q and q[-1][1] >= age:
            q.pop()
        q.append((n, age))
        while q[0][0] <= n - self._window:
            q.popleft()
        off = self.offset()
        if off is None:
            return None
        bad = abs(off) > self.tolerance_s
        msg = None
        if bad and not self._offset_bad:
            self.offset_warnings += 1
            side = "behind" if off > 0 else "ahead of"
            msg = (f"clock offset: the pose stamps are {abs(off):.3f} s {side} this clock (the fastest of the"
                   f" last {min(self._n, self._window)} poses arrived {q[0][1]:.3f} s after its stamp,"
                   f" link_delay_s = {self.link_delay_s:g} s; > clock_offset_tolerance_s ="
                   f" {self.tolerance_s:g} s): the age compensation (2.1) is off by as much; synchronise"
                   f" the motion-capture and ROS clocks (chrony/NTP) or set link_delay_s")
        elif not bad and self._offset_bad:
            msg = f"clock offset back within tolerance: {off:.3f} s"
        self._offset_bad = bad
        return msg

    def offset(self) -> Optional[float]:
        """The offset estimate [s] (stamps behind this clock: ``> 0``); ``None`` before enough poses."""
        if min(self._n, self._window) < self.min_samples or not self._ages:
            return None
        return self._ages[0][1] - self.link_delay_s

    def status(self) -> Dict[str, Optional[float]]:
        """The status keys of the pose ages and the clock offset.

        Returns:
            ``poses_too_old``, ``last_pose_age_s``, ``clock_offset_s``, ``clock_offset_warnings``:
            JSON-able (``None`` for what is not known yet).
        """
        off = self.offset()
        return {
            "poses_too_old": self.too_old,
            "last_pose_age_s": None if self.last_age is None else round(self.last_age, 4),
            "clock_offset_s": None if off is None else round(off, 4),
            "clock_offset_warnings": self.offset_warnings,
        }


REJECTION_WORDS: Mapping[str, str] = {
    "rejected_nonfinite": "non-finite",
    "rejected_out_of_order": "out of order (stamp not after the last accepted one)",
    "rejected_future": "in the future (stamp ahead of this clock)",
    "rejected_other": "no heading",
}
"""How :func:`waiting_reason` names each rejection counter (others: the counter's name)."""


def waiting_reason(received: int, rejections: Mapping[str, int], too_old: int,
                   last_age_s: Optional[float], pose_timeout_s: float) -> str:
    """The ``waiting`` state's reason: why no pose was usable yet.

    Args:
        received: poses received so far.
        rejections: rejection counter name (``rejected_*``) -> count.
        too_old: poses older than ``pose_timeout_s`` on arrival.
        last_age_s: the age of the latest pose on arrival [s].
        pose_timeout_s: the timeout [s].

    Returns:
        ``"waiting for a first pose"`` when none arrived; otherwise that plus the causes in
        decreasing count, e.g. ``"waiting for a first pose: 352 received, none usable: 352 too
        old (> pose_timeout_s = 0.5 s, the latest 1.12 s)"``.
    """
    if received <= 0:
        return "waiting for a first pose"
    causes: List[Tuple[int, str]] = []
    if too_old:
        latest = "" if last_age_s is None else f", the latest {last_age_s:.3g} s"
        causes.append((too_old, f"too old (> pose_timeout_s = {pose_timeout_s:g} s{latest})"))
    for name, n in rejections.items():
        if n:
            causes.append((n, REJECTION_WORDS.get(name, name.replace("rejected_", "").replace("_", " "))))
    if not causes:
        return f"waiting for a first pose: {received} received"
    causes.sort(key=lambda c: -c[0])
    return f"waiting for a first pose: {received} received, none usable: " + ", ".join(
        f"{n} {what}" for n, what in causes)
