"""The executor's live tuning: a dynamic_reconfigure server at ``executor/tuning`` (rqt_reconfigure).

Tunable (``cfg/Executor.cfg``, types and ranges from :mod:`trajectory_tracking.params`):
``k`` (double, 1/s), ``m`` (double, m), ``epsilon_m`` (double, m), ``p`` (double),
``pose_timeout_s`` (double, s), ``heading_source`` (str enum: orientation | two_points |
estimate). The server's configuration is always the values *in force*: the gains the executor
uses (tuned by (2.18) or set), not the node's ``~k``/``~m`` settings (unset means "tune").
So the server lives in its own namespace, ``~tuning`` (``/executor/tuning/set_parameters``,
``parameter_descriptions``, ``parameter_updates``, and the mirror ``/executor/tuning/<name>``
that dynamic_reconfigure writes on the parameter server), and the node's own parameters keep
their meaning for the planner and for a restart.

A change is decided and applied by the command loop at the start of its next tick
(:meth:`ExecutorReconfigure.apply_pending`, under the node's lock, before the command is
computed), never in the service thread in the middle of a tick: the callback hands the change
over and waits for that tick (at most :data:`APPLY_TIMEOUT_S`). Accepted: the loop publishes a
``tuning`` event stamped with that tick's clock reading on ``executor/run_control``, and the
server then publishes the values in force on ``parameter_updates``: the bag replay applies the
change at that stamp (:mod:`trajectory_tracking.bag_tuning`). Refused (a change breaking
(2.18) for the trajectory in force, a range, ``pose_timeout_s <= delay_s``, ...:
:func:`trajectory_tracking.reconfigure.check_tuning`): the reason is logged (warning) and the
callback returns the values in force, so the client and rqt_reconfigure show the old values.
"""

from __future__ import annotations

import threading
from typing import Any, Dict, Optional, Tuple

import rospy
from dynamic_reconfigure.server import Server

from trajectory_tracking.cfg import ExecutorConfig  # generated from cfg/Executor.cfg
from trajectory_tracking.reconfigure import TUNABLE, values_in_force

NAMESPACE = "tuning"
"""The server's namespace under the node (``/executor/tuning``)."""

APPLY_TIMEOUT_S = 1.0
"""How long a change waits for the command loop's next tick before it is refused [s]."""


class _Pending:
    """A change handed to the loop, with its outcome."""

    def __init__(self, changes: Dict[str, Any]) -> None:
        self.changes = changes
        self.done = threading.Event()
        self.result: Tuple[bool, str] = (False, "not applied")


class ExecutorReconfigure:
    """The dynamic_reconfigure server of an :class:`~trajectory_tracking.nodes.executor.ExecutorNode`.

    Args:
        node: the node (``ex``, ``lock``, ``params``).
    """

    def __init__(self, node: Any) -> None:
        self.node = node
        self._lock = threading.Lock()
        self._pending: Optional[_Pending] = None
        self._local = threading.local()  # .sync: this thread republishes the values in force
        self.server: Optional[Server] = None
        for name, value in self.in_force().items():  # the initial configuration: what is in force
            rospy.set_param(f"~{NAMESPACE}/{name}", value)
        self.server = Server(ExecutorConfig, self._callback, namespace=NAMESPACE)

    def in_force(self) -> Dict[str, Any]:
        """The tunable values the executor uses now (gains not chosen yet: the setting, else the default)."""
        with self.node.lock:
            return values_in_force(self.node.ex)

    def sync(self) -> None:
        """Republish the values in force (after a new trajectory tuned new gains). Not under ``node.lock``."""
        if self.server is None:
            return
        self._local.sync = True
        try:
            self.server.update_configuration(self.in_force())
        finally:
            self._local.sync = False

    def _callback(self, config: Dict[str, Any], level: int) -> Dict[str, Any]:
        old = self.server.config if self.server is not None else None
        if old is None or getattr(self._local, "sync", False):
            return self._with_in_force(config)
        changes = {n: config[n] for n in TUNABLE if config[n] != old[n]}
        if not changes:
            return config
        ok, why = self._hand_over(changes)  # the executor logs "tuning applied/refused: <why>"
        if not ok and why.startswith(("another change", "the command loop")):
            rospy.logwarn("executor: tuning refused: %s", why)
        return self._with_in_force(config)

    def _with_in_force(self, config: Dict[str, Any]) -> Dict[str, Any]:
        out = dict(config)
        out.update(self.in_force())
        return out

    def _hand_over(self, changes: Dict[str, Any]) -> Tuple[bool, str]:
        """Queue the change for the loop's next tick and wait for its outcome."""
        pend = _Pending(changes)
        with self._lock:
            if self._pending is not None:
                return False, "another change is being applied"
            self._pending = pend
        if pend.done.wait(APPLY_TIMEOUT_S):
            return pend.result
        with self._lock:
            if self._pending is pend:  # the loop did not take it: withdraw it
                self._pending = None
                return False, f"the command loop did not tick within {APPLY_TIMEOUT_S:g} s (not running?)"
        pend.done.wait(APPLY_TIMEOUT_S)  # taken meanwhile: being applied now
        return pend.result

    def apply_pending(self, now: float) -> None:
        """The loop, at the start of a tick (under ``node.lock``): apply a handed-over change."""
        with self._lock:
            pend, self._pending = self._pending, None
        if pend is None:
            return
        try:
            pend.result = self.node.ex.apply_tuning(pend.changes, now)
            self.node.params = self.node.ex.params  # the node reads heading_source (its zc callback)
            if pend.result[0]:  # recorded: the bag replay applies the change at this tick too
                self.node.run_srvs.event("tuning", now)
        except Exception as exc:  # never the loop's death: refused
            pend.result = (False, f"internal error: {type(exc).__name__}: {exc}")
        finally:
            pend.done.set()
