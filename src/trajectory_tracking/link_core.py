"""Pure logic of the imperfect link between the motion capture and the executor (no ROS).

The link models the channel of Chapter 3 (a delay ``δ``) and of Chapter 4 (measurements only
on request), with the defects a Wi-Fi hop adds (jitter, losses):

- ``mode = "stream"``: every raw sample is forwarded ``delay_s + U(0, jitter_s)`` seconds
  after it arrived, unless dropped (probability ``drop_probability``, independently per
  message). Order is preserved per body (a later sample is never delivered before an earlier
  one: jitter only bunches samples, as on a TCP link).
- ``mode = "on_request"`` (event-triggered, Chapter 4): raw samples are only stored; a
  request sends the *latest* sample of every body, delivered after the same delay/jitter and
  lost as a whole with ``drop_probability``. A request that arrives before any sample is kept
  pending and served by the first sample.

A *heartbeat* (:meth:`LinkCore.heartbeat`, a few bytes at a low rate, in both modes) goes
through the same delay/jitter/drop model, so a dead or lossy link silences or thins it like the
poses; the intermittent executor's dead-link watchdog listens to it
(:mod:`trajectory_tracking.liveness`). Heartbeats are counted apart (``heartbeats_*``), never as
transmissions, and their random draws come from a generator of their own (the poses' delays
and drops for a seed are the same with or without heartbeats).

The link never alters a sample (the header stamp stays the time of the measurement, so the
executor can compensate the age), and it counts what it delivered: ``transmissions`` is the
number of samples of the counted body (``zb``) delivered so far, the communication cost of a
run.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from trajectory_tracking.errors import require

MODES = ("stream", "on_request")
"""Link modes."""

MODE_CHOICES = ("auto", *MODES)
"""Values of the link node's ``~mode``: ``auto`` is the mode the executor's controller needs
(:func:`resolve_mode`)."""


def resolve_mode(mode: str, controller: str) -> str:
    """The link mode for ``~mode`` and the executor's ``~controller`` (a registry name).

    ``auto``: ``on_request`` when the controller triggers its measurements (its ``Measures``,
    :func:`trajectory_tracking.controllers.registry.link_mode_of`), else ``stream``; ``stream``
    or ``on_request``: as given (e.g. a stream into a triggered executor, to test it).

    Raises:
        ParameterError: an unknown mode or controller, naming the parameter.
    """
    require(mode in MODE_CHOICES, "~mode", f"must be one of {', '.join(MODE_CHOICES)}, got {mode!r}")
    if mode != "auto":
        return mode
    from trajectory_tracking.controllers import registry

    require(controller in registry.NAMES, "~controller",
            f"must be one of {', '.join(registry.NAMES)}, got {controller!r}")
    return registry.link_mode_of(controller)


@dataclass
class LinkStats:
    """Counters of a link (all cumulative).

    Attributes:
        received: raw samples offered, per body.
        delivered: samples delivered, per body.
        dropped: messages (stream) or replies (on_request) lost.
        requests: requests received (on_request).
        heartbeats_sent: heartbeats offered to the channel.
        heartbeats_dropped: heartbeats lost (``drop_probability``); delivered ones are
            ``delivered["heartbeat"]``.
    """

    received: Dict[str, int] = field(default_factory=dict)
    delivered: Dict[str, int] = field(default_factory=dict)
    dropped: int = 0
    requests: int = 0
    heartbeats_sent: int = 0
    heartbeats_dropped: int = 0


class LinkCore:
    """Delay / jitter / drop queue with optional on-request gating, and delivery counting.

    Args:
        delay_s: fixed delay ``δ`` added to every delivery [s], ``>= 0``.
        jitter_s: extra random delay, uniform in ``[0, jitter_s]`` [s], ``>= 0``.
        drop_probability: probability that a message (stream) or a reply (on_request) is lost,
            in ``[0, 1]``.
        seed: seed of the random generator (None: from the OS).
        mode: ``"stream"`` or ``"on_request"``.
        counted_key: body whose deliveries are the ``transmissions``.
        keys: bodies sent together on a request (``on_request``).
    """

    def __init__(self, delay_s: float = 0.0, jitter_s: float = 0.0, drop_probability: float = 0.0,
                 seed: Optional[int] = None, mode: str = "stream", counted_key: str = "zb",
                 keys: Sequence[str] = ("zb", "zc")) -> None:
        require(math.isfinite(delay_s) and delay_s >= 0, "~delay_s", f"must be >= 0, got {delay_s}")
        require(math.isfinite(jitter_s) and jitter_s >= 0, "~jitter_s", f"must be >= 0, got {jitter_s}")
        require(math.isfinite(drop_probability) and 0.0 <= drop_probability <= 1.0, "~drop_probability",
                f"must be in [0, 1], got {drop_probability}")
        require(mode in MODES, "~mode", f"must be one of {', '.join(MODES)}, got {mode!r}")
        self.delay_s = float(delay_s)
        self.jitter_s = float(jitter_s)
        self.drop_probability = float(drop_probability)
        self.mode = mode
        self.counted_key = counted_key
        self.keys = tuple(keys)
        self._rng = np.random.default_rng(seed)
        self._hb_rng = np.random.default_rng(None if seed is None else [seed, 1])  # heartbeats' own
        self._queue: List[Tuple[float, int, str, Any]] = []
        self._seq = 0
        self._last_due: Dict[str, float] = {}
        self._latest: Dict[str, Any] = {}
        self._pending_request = False
        self.stats = LinkStats()

    @property
    def transmissions(self) -> int:
        """Samples of ``counted_key`` delivered so far."""
        return self.stats.delivered.get(self.counted_key, 0)

    @property
    def is_immediate(self) -> bool:
        """True when the link adds no delay (samples can be forwarded in the arrival callback)."""
        return self.delay_s == 0.0 and self.jitter_s == 0.0

    def _latency(self, rng: Optional[np.random.Generator] = None) -> float:
        if self.jitter_s == 0.0:
            return self.delay_s
        return self.delay_s + float((rng or self._rng).uniform(0.0, self.jitter_s))

    def _lost(self, rng: np.random.Generator) -> bool:
        if self.drop_probability <= 0.0:
            return False
        return self.drop_probability >= 1.0 or float(rng.random()) < self.drop_probability

    def _dropped(self) -> bool:
        if self._lost(self._rng):
            self.stats.dropped += 1
            return True
        return False

    def heartbeat(self, payload: Any, t: float) -> bool:
        """Send a heartbeat at ``t`` [s]: the poses' delay, jitter and drop model, in both modes.

        Delivered by :meth:`due` under the key ``"heartbeat"`` (in order); never a transmission.

        Returns:
            True when it was scheduled, False when it was lost.
        """
        self.stats.heartbeats_sent += 1
        if self._lost(self._hb_rng):
            self.stats.heartbeats_dropped += 1
            return False
        self._schedule("heartbeat", payload, t, self._latency(self._hb_rng))
        return True

    def _schedule(self, key: str, payload: Any, t: float, latency: float) -> None:
        due = max(t + latency, self._last_due.get(key, -math.inf))
        self._last_due[key] = due
        heapq.heappush(self._queue, (due, self._seq, key, payload))
        self._seq += 1

    def offer(self, key: str, payload: Any, t: float) -> None:
        """A raw sample of body ``key`` arrives at time ``t`` [s].

        Args:
            key: body name (``"zb"``, ``"zc"``).
            payload: the sample, passed through untouched.
            t: arrival time [s].
        """
        self.stats.received[key] = self.stats.received.get(key, 0) + 1
        if self.mode == "stream":
            if not self._dropped():
                self._schedule(key, payload, t, self._latency())
            return
        self._latest[key] = payload
        if self._pending_request and key == self.counted_key:
            self._pending_request = False
            self._reply(t)

    def _reply(self, t: float) -> bool:
        if self._dropped():
            return False
        latency = self._latency()
        for key in self.keys:
            if key in self._latest:
                self._schedule(key, self._latest[key], t, latency)
        return True

    def request(self, t: float) -> bool:
        """A request arrives at ``t`` [s] (``on_request`` mode): schedule the latest samples.

        Args:
            t: arrival time of the request [s].

        Returns:
            True when a reply was scheduled; False when it was lost, when no sample has arrived
            yet (the request is then served by the first sample), or in ``stream`` mode
            (requests are ignored: every sample is sent anyway).
        """
        self.stats.requests += 1
        if self.mode != "on_request":
            return False
        if self.counted_key not in self._latest:
            self._pending_request = True
            return False
        return self._reply(t)

    def next_due(self) -> Optional[float]:
        """Time [s] of the next scheduled delivery, or None."""
        return self._queue[0][0] if self._queue else None

    def due(self, t: float) -> List[Tuple[str, Any]]:
        """Pop every delivery due at or before ``t`` [s], in order, and count them.

        Returns:
            ``[(key, payload), ...]`` to publish now.
        """
        out: List[Tuple[str, Any]] = []
        while self._queue and self._queue[0][0] <= t:
            _, _, key, payload = heapq.heappop(self._queue)
            self.stats.delivered[key] = self.stats.delivered.get(key, 0) + 1
            out.append((key, payload))
        return out
