"""Dead-link watchdogs: is a periodic signal still arriving? (pure, no ROS).

A controller whose commands do not depend on a steady stream of poses cannot see a dead link from
the poses alone: the intermittent executor asks for a measurement only at its trigger times
(seconds apart), the open-loop executor uses no pose after its start. Each watches a small
periodic signal instead (:func:`watched`, from the controller's
:class:`~trajectory_tracking.controllers.base.Measures`):

- ``heartbeat`` (a controller that triggers its measurements): the link's ``link/heartbeat``
  (std_msgs/UInt32, a sequence number, ``heartbeat_rate_hz``), sent through the same
  delay/drop model as the poses, so a dead link (or a dead link node) silences it too;
- ``odom`` (a controller that measures no position: open loop): the robot's odometry; silent
  when the robot (or the link to it) is down. With ``odom_closed_loop`` (the executor's
  ``odom_watchdog``) every other controller watches it too: the motion capture may still see a
  robot that no longer hears the executor.

The rule of one signal (:class:`Watchdog`):

- *unarmed* until its first message: a graph without the signal (a bag without heartbeats, a
  link with ``heartbeat: false``) is not watched, and this is reported (``<name>_state``);
- *dead* as soon as the last message is older than ``timeout_s`` (strictly: ``now − last >
  timeout_s``; at exactly ``timeout_s`` it is still alive);
- *alive* again at the first message after a death (the executor may ask for more before it
  moves: with triggers a fresh measurement, see ``docs/README_executor.md``);
- a clock jump (:meth:`Liveness.disarm`) makes it unarmed again.

A pose stream needs none of these: every pose is its heartbeat (``pose_timeout_s``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Dict, List, Optional, Tuple


def watched(measures: Any, odom_closed_loop: bool = False) -> Tuple[str, ...]:
    """The signals a controller's run watches, from its ``Measures``.

    ``heartbeat`` when it triggers its measurements, ``odom`` when it measures no position,
    none for a pose stream; ``odom`` for every controller with ``odom_closed_loop``.
    """
    out: Tuple[str, ...] = ("heartbeat",) if measures.triggers else ()
    if odom_closed_loop or not measures.position:
        out += ("odom",)
    return out

STATES = ("off", "unarmed", "alive", "dead")
"""States of a watchdog: ``off`` (not watched for this controller), ``unarmed`` (no message yet),
``alive``, ``dead``."""


@dataclass
class Watchdog:
    """Liveness of one periodic signal (the rule: module docstring).

    Attributes:
        name: the signal (``heartbeat``, ``odom``), used in the status keys.
        parameter: the timeout's parameter name (for the log line).
        timeout_s: silence longer than this is a dead signal [s], ``> 0``.
        last_t: time of the last message [s], None before the first.
        received: messages received.
        lost: messages missing from the sequence numbers (heartbeat).
        dead_events: deaths (episodes).
        dead: whether it is dead now.
    """

    name: str
    parameter: str
    timeout_s: float
    last_t: Optional[float] = None
    received: int = 0
    lost: int = 0
    dead_events: int = 0
    dead: bool = False
    _last_seq: Optional[int] = None
    _dead_since: Optional[float] = None

    @property
    def state(self) -> str:
        """``unarmed``, ``alive`` or ``dead``."""
        return "dead" if self.dead else ("unarmed" if self.last_t is None else "alive")

    def beat(self, t: float, seq: Optional[int] = None) -> Optional[str]:
        """A message at time ``t`` [s] (``seq``: its sequence number, when it has one).

        Returns:
            A log line when it revives a dead signal, else None.
        """
        if not math.isfinite(t):
            return None
        self.received += 1
        if seq is not None:
            if self._last_seq is not None and seq > self._last_seq + 1:
                self.lost += seq - self._last_seq - 1
            self._last_seq = seq
        self.last_t = t if self.last_t is None else max(self.last_t, t)
        if not self.dead:
            return None
        self.dead = False
        silent = t - self._dead_since if self._dead_since is not None else float("nan")
        return f"{self.name} is back after {silent:.3f} s of silence"

    def check(self, now: float) -> Optional[str]:
        """Whether the signal is dead at ``now`` [s] (the rule: module docstring).

        Returns:
            None while alive or unarmed; else the reason (``"stale link: ..."``), the same for the
            whole episode.
        """
        if self.last_t is None:
            return None
        silent = now - self.last_t
        if not self.dead and silent > self.timeout_s:
            self.dead = True
            self.dead_events += 1
            self._dead_since = self.last_t
        if not self.dead:
            return None
        return (f"stale link: no {self.name} for more than {self.parameter} = {self.timeout_s:g} s"
                f" (last one {silent:.3f} s ago)")

    def disarm(self) -> None:
        """Forget the last message (a clock jump): unarmed until the next one."""
        self.last_t = None
        self._last_seq = None
        self.dead = False
        self._dead_since = None


class Liveness:
    """The watchdogs of one controller's run (:func:`watched`).

    Args:
        measures: the controller's ``Measures`` (what it measures decides what is watched).
        heartbeat_timeout_s: timeout of the link heartbeat [s], ``> 0``.
        odom_timeout_s: timeout of the robot's odometry [s], ``> 0``.
        odom_closed_loop: watch the odometry with a closed-loop controller too (:func:`watched`).
    """

    def __init__(self, measures: Any, heartbeat_timeout_s: float, odom_timeout_s: float,
                 odom_closed_loop: bool = False) -> None:
        self.watched = watched(measures, odom_closed_loop)
        self.dogs: Dict[str, Watchdog] = {
            "heartbeat": Watchdog("heartbeat", "heartbeat_timeout_s", heartbeat_timeout_s),
            "odom": Watchdog("odom", "odom_timeout_s", odom_timeout_s),
        }
        self._episode: Optional[str] = None  # reason of the current dead episode (logged once)

    def beat(self, name: str, t: float, seq: Optional[int] = None) -> Optional[str]:
        """A message of signal ``name`` at ``t`` [s]; returns a log line when it revives it."""
        line = self.dogs[name].beat(t, seq)
        return line if name in self.watched else None

    def check(self, now: float, log: List[str]) -> Optional[str]:
        """The reason to stop at ``now`` [s] (a watched signal is dead), or None.

        Appends one line to ``log`` when an episode starts (all watched signals alive -> one dead).
        """
        reasons = [self.dogs[name].check(now) for name in self.watched]
        why = next((r for r in reasons if r is not None), None)
        if why is not None and self._episode is None:
            log.append(f"{why}: zero velocity until it returns")
        self._episode = why
        return why

    def disarm(self) -> None:
        """Every watchdog unarmed (a clock jump)."""
        for dog in self.dogs.values():
            dog.disarm()
        self._episode = None

    def status(self) -> Dict[str, object]:
        """The status keys of every signal.

        Returns:
            ``<name>_state`` (:data:`STATES`), ``<name>_received``, ``<name>_dead_events``, and
            ``heartbeats_lost`` (missing sequence numbers).
        """
        out: Dict[str, object] = {}
        for name, dog in self.dogs.items():
            out[f"{name}_state"] = dog.state if name in self.watched else "off"
            out[f"{name}_received"] = dog.received
            out[f"{name}_dead_events"] = dog.dead_events
        out["heartbeats_lost"] = self.dogs["heartbeat"].lost
        return out
