"""Hold a ``zb`` pose for the ``zc`` sample of its frame, so that no unchecked pair is ever used.

With ``heading_source: orientation`` the pose gates check a ``zb`` against the ``zc`` of the same
motion-capture frame (``‖z_b − z_c‖ = ℓ`` within ``zc_distance_tolerance_m``, the heading within
``zc_heading_tolerance_rad`` of ``atan2(z_b − z_c)``). The two bodies come over separate
connections and the ``zc`` often arrives after its ``zb``: gated without it, a swapped body (the
``zc`` body on the ``zb`` topic, or the two exchanged) would be used for a command before its
pair is seen. So, while a ``zc`` stream is there, a ``zb`` that finds no ``zc`` of its stamp
*waits* for it, at most ``zc_pair_wait_s``, and is not usable meanwhile:

- its ``zc`` arrives: the pair is gated and the ``zb`` accepted or refused then. The latency
  cost is the ``zb``-to-``zc`` gap (well under a millisecond for one frame on an idle link; the
  link's jitter, at most the wait, when it delays the two apart);
- the wait ends first (the link lost that ``zc``, or the host was slow), or a newer ``zb``
  arrives: the held one is gated unpaired, i.e. refused when the last pair checked disagreed
  (its reason) or no pair has agreed yet (``zc_unpaired``: the first poses, before the ``zc``
  connection is up), else accepted (``zc_pair_timeouts`` counts these).

A ``zc`` stream is there when a ``zc`` was received in the last ``ZC_STREAM_S``, or, before any
and when the caller subscribes one (``expect_zc``, the node), during the first ``ZC_STREAM_S``
after the first ``zb`` (the two streams start together, so the very first ``zb`` waits too).
Without a ``zc`` body no pose waits after that second. ``zc_pair_wait_s = 0``: no waiting.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Tuple

ZC_STREAM_S = 1.0
"""How long after the last ``zc`` sample (or, before any, after the first ``zb``) a ``zb`` still
waits for its pair [s]."""


@dataclass(frozen=True)
class HeldPose:
    """A ``zb`` waiting for its ``zc``.

    Attributes:
        stamp: the pose's stamp [s].
        now: the clock at its arrival [s].
        zb: base point [m].
        theta: measured heading [rad].
    """

    stamp: float
    now: float
    zb: Tuple[float, float]
    theta: float


class PairWait:
    """The held ``zb`` (one at most) and whether a ``zc`` stream is there.

    Args:
        wait_s: the longest wait of a ``zb`` for its ``zc`` [s] (``zc_pair_wait_s``), ``>= 0``.
        expect_zc: a ``zc`` stream is subscribed: the first ``zb`` poses wait for one too.

    Attributes:
        held: the ``zb`` waiting, ``None`` when none.
        waits: ``zb`` poses that had to wait.
        timeouts: of those, gated without their ``zc`` (the wait ended, or a newer ``zb`` came).
    """

    def __init__(self, wait_s: float, expect_zc: bool = False) -> None:
        self.wait_s = float(wait_s)
        self.expect_zc = expect_zc
        self.held: Optional[HeldPose] = None
        self.waits = 0
        self.timeouts = 0
        self._last_zc: Optional[float] = None
        self._first_zb: Optional[float] = None

    def reset(self) -> None:
        """Drop the held pose (a clock reset); the stream's state and the counters are kept."""
        self.held = None

    def note_zc(self, now: float) -> None:
        """A ``zc`` sample arrived at ``now`` [s]."""
        self._last_zc = now

    def must_wait(self, now: float) -> bool:
        """Whether a ``zb`` arriving at ``now`` without its ``zc`` waits (a ``zc`` stream is there)."""
        if self._first_zb is None:
            self._first_zb = now
        if self.wait_s <= 0.0:
            return False
        if self._last_zc is None:
            return self.expect_zc and now - self._first_zb <= ZC_STREAM_S
        return now - self._last_zc <= ZC_STREAM_S

    def hold(self, pose: HeldPose) -> Optional[HeldPose]:
        """Hold ``pose``; returns the one it displaces (to gate unpaired), ``None`` when none."""
        old = self.expire()
        self.held = pose
        self.waits += 1
        return old

    def take(self, stamp: float, tolerance_s: float) -> Optional[HeldPose]:
        """The held pose when its stamp is ``stamp`` (its ``zc`` arrived), released; else ``None``."""
        h = self.held
        if h is None or abs(h.stamp - stamp) > tolerance_s:
            return None
        self.held = None
        return h

    def expire(self, now: Optional[float] = None) -> Optional[HeldPose]:
        """The held pose, released to gate unpaired, when its wait is over at ``now`` [s].

        ``now`` ``None``: whatever the wait. ``None`` when nothing is held or the wait goes on.
        """
        h = self.held
        if h is None or (now is not None and now < h.now + self.wait_s):
            return None
        self.held = None
        self.timeouts += 1
        return h
