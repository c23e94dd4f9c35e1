"""The executor's ``/diagnostics``: :mod:`trajectory_tracking.health`'s checks through diagnostic_updater.

Publishes ``/diagnostics`` (diagnostic_msgs/DiagnosticArray) at ``~diagnostics_rate_hz`` with one
``DiagnosticStatus`` per check, named ``executor: pose age``, ``executor: pose rate``,
``executor: command rate``, ``executor: velocity limits``, ``executor: watchdog`` (hardware id
``trajectory_tracking/executor -> <cmd_vel topic>``); levels, messages and the key values of each
from :func:`trajectory_tracking.health.evaluate`, thresholds from the ``~diag_*`` parameters
(``config/executor.yaml``). The rates are counted from the node's counters (accepted poses,
published commands) sampled at each update: nothing runs in the command loop.
"""

from __future__ import annotations

import functools
import time
from typing import Any, Dict, Optional

import diagnostic_updater
import rospy

from trajectory_tracking.health import CHECKS, Check, CounterRate, HealthInputs, HealthThresholds, evaluate
from trajectory_tracking.nodes.common import get_param
from trajectory_tracking.params import declared

PARAMS = declared("executor")


def thresholds_from_params() -> HealthThresholds:
    """The ``~diag_*`` parameters (validated by ``get_param``, then together by HealthThresholds)."""
    return HealthThresholds(
        pose_age_warn_s=get_param(PARAMS["diag_pose_age_warn_s"]),
        pose_age_error_s=get_param(PARAMS["diag_pose_age_error_s"]),
        pose_rate_warn_hz=get_param(PARAMS["diag_pose_rate_warn_hz"]),
        pose_rate_error_hz=get_param(PARAMS["diag_pose_rate_error_hz"]),
        cmd_rate_warn_ratio=get_param(PARAMS["diag_cmd_rate_warn_ratio"]),
        cmd_rate_error_ratio=get_param(PARAMS["diag_cmd_rate_error_ratio"]),
        rate_window_s=get_param(PARAMS["diag_rate_window_s"]))


class ExecutorDiagnostics:
    """``/diagnostics`` of an :class:`~trajectory_tracking.nodes.executor.ExecutorNode`.

    Reads from the node, under its lock: ``ex`` (state, reason, counters, liveness), ``params``
    (controller, rate_hz, allow_limits_above_robot), ``pose_seq`` and ``n_ticks``.

    Args:
        node: the executor node.
        rate_hz: publication rate [Hz] (> 0).
        thresholds: the levels' thresholds.
        hardware_id: the statuses' ``hardware_id``.
    """

    def __init__(self, node: Any, rate_hz: float, thresholds: HealthThresholds, hardware_id: str) -> None:
        self.node = node
        self.th = thresholds
        self.pose_rate = CounterRate(thresholds.rate_window_s)
        self.cmd_rate = CounterRate(thresholds.rate_window_s)
        self.checks: Dict[str, Check] = {}
        self.updater = diagnostic_updater.Updater()
        self.updater.setHardwareID(hardware_id)
        for name in CHECKS:
            self.updater.add(name, functools.partial(self._fill, name))
        self.timer = rospy.Timer(rospy.Duration(1.0 / rate_hz), self._on_timer)

    def inputs(self) -> HealthInputs:
        """One snapshot of the node (and a sample of its counters for the rates)."""
        node = self.node
        mono = time.monotonic()
        with node.lock:
            ex, params = node.ex, node.params
            c = ex.counters
            self.pose_rate.add(mono, node.pose_seq)
            self.cmd_rate.add(mono, node.n_ticks)
            liveness = ex.liveness.status()
            return HealthInputs(
                now_s=rospy.get_time(), controller=params.controller_name, state=ex.state,
                reason=ex.reason or "",
                pose_stamp_s=ex.last_pose_stamp, pose_rate_hz=self.pose_rate.rate(),
                cmd_rate_hz=self.cmd_rate.rate(), rate_hz=params.rate_hz,
                limit_violations=c.limit_violations, saturated=c.saturated, commands=c.commands,
                allow_limits_above_robot=params.allow_limits_above_robot,
                liveness={k[:-len("_state")]: str(v) for k, v in liveness.items() if k.endswith("_state")},
                streamed=ex.ctl.measures.position and not ex.ctl.measures.triggers)

    def _on_timer(self, _event: Any) -> None:
        try:
            self.checks = {c.name: c for c in evaluate(self.inputs(), self.th)}
            self.updater.force_update()
        except rospy.ROSException:  # publisher closed at shutdown
            pass
        except Exception as exc:  # diagnostics never take the node down
            rospy.logerr_throttle(10.0, "executor: diagnostics failed: %s: %s", type(exc).__name__, exc)

    def _fill(self, name: str, stat: Any) -> Any:
        c = self.checks.get(name)
        if c is None:
            stat.summary(1, "not evaluated yet")
            return stat
        stat.summary(c.level, c.message)
        for key, value in c.values:
            stat.add(key, value)
        return stat

    def shutdown(self) -> None:
        """Stop the updates."""
        self.timer.shutdown()


def start(node: Any, cmd_vel_topic: str) -> Optional[ExecutorDiagnostics]:
    """The node's diagnostics from its ``~diagnostics_rate_hz`` and ``~diag_*`` (``None`` when the rate is 0).

    Raises:
        ParameterError: a threshold out of range or inconsistent with another (names it).
    """
    rate = get_param(PARAMS["diagnostics_rate_hz"])
    th = thresholds_from_params()
    if rate <= 0:
        return None
    return ExecutorDiagnostics(node, rate, th, f"trajectory_tracking/executor -> {cmd_vel_topic}")
