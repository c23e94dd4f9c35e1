"""The end of an executor run, and of the node: summary, run outputs, zeros, error exits (rospy).

Part of the node :mod:`trajectory_tracking.nodes.executor` (a mixin of
:class:`~trajectory_tracking.nodes.executor.ExecutorNode`). At the end of the trajectory the loop
hands :meth:`RunEnd.finish` to a thread: it copies the run under the node's lock (milliseconds:
:class:`~trajectory_tracking.executor_record.RunOutputs`) and writes ``run.csv``,
``summary.json`` and ``run.png`` after releasing it (seconds), so the loop keeps publishing zeros
at ``rate_hz`` meanwhile; :func:`~trajectory_tracking.nodes.executor.main` joins that thread
before the process exits (:meth:`RunEnd.join_finish`), so the files are complete after a
shutdown too.
"""

from __future__ import annotations

import functools
import sys
import threading
import time
from typing import Any, Dict, Optional

import rospy

from trajectory_tracking.executor import RunOutputs, write_run_outputs
from trajectory_tracking.nodes.executor_publish import DEFAULT_LIMITS, PARAMS, _twist

EXIT_ERROR = 2
"""Exit status after a bad parameter or trajectory."""

FINISH_JOIN_S = 30.0
"""Longest wait, at the node's exit, for the run outputs being written [s]."""


class RunEnd:
    """The end of a run and the node's shutdown (attributes: those of ``ExecutorNode``)."""

    lock: Any
    pub_lock: Any
    ex: Any
    done: threading.Event
    stopping: bool
    output_dir: str
    exit_on_finish: bool
    finish_thread: Optional[threading.Thread] = None

    def start_finish(self) -> None:
        """Run :meth:`finish` in its own thread (the loop calls this once per finished run).

        A run finished while the previous one's files are still being written waits for them
        (in its thread, not the loop's): the two never write into ``output_dir`` at once.
        """
        th = threading.Thread(target=self._finish_after, args=(self.finish_thread,), name="executor_finish",
                              daemon=True)
        self.finish_thread = th
        th.start()

    def _finish_after(self, previous: Optional[threading.Thread]) -> None:
        if previous is not None:
            previous.join()
        self.finish()

    def join_finish(self, timeout_s: float = FINISH_JOIN_S) -> None:
        """Wait for the run outputs being written, at most ``timeout_s`` [s] (at the node's exit)."""
        th = self.finish_thread
        if th is not None and th.is_alive():
            rospy.loginfo("executor: waiting for the run outputs to be written")
            th.join(timeout_s)

    def finish(self) -> None:
        """End of the trajectory: summary, output files, and shutdown when ``exit_on_finish``.

        The run is copied under the lock; the files are written without it (the loop runs on).
        """
        self.publish_zero()
        with self.lock:
            run = RunOutputs.of(self.ex) if self.output_dir else None
            summary = run.summary if run is not None else self.ex.summary()
        st = self.status_dict(rospy.get_time())
        for key in ("rate_hz_achieved", "period_jitter_ms_p50", "period_jitter_ms_p99",
                    "period_jitter_ms_max", "latency_ms_p50", "latency_ms_p99"):
            summary[key] = st.get(key)
        print(format_summary(summary), flush=True)
        if run is not None:
            try:
                paths = write_run_outputs(run, self.output_dir, extra=summary)
                for p in paths.values():
                    print(f"executor: wrote {p}", flush=True)
            except Exception as exc:
                rospy.logerr("executor: could not write the run outputs to %s: %s", self.output_dir, exc)
        if self.exit_on_finish:
            self.done.set()
            rospy.signal_shutdown("trajectory finished")

    def on_shutdown(self) -> None:
        """Stop the loop and publish zero a few times.

        Registered with ``rospy.on_shutdown`` and run first on an XML-RPC shutdown request (see
        :func:`zero_before_xmlrpc_shutdown`).
        """
        with self.pub_lock:
            first = not self.stopping
            self.stopping = True
        self.done.set()
        if first:
            self.publish_zero(times=5, spacing_s=0.02)


def zero_before_xmlrpc_shutdown(hook: Any) -> bool:
    """Run ``hook`` (publish zero) first when the node is shut down through XML-RPC.

    ``rosnode kill`` calls the node's XML-RPC ``shutdown``, which closes every connection of the
    node *before* ``signal_shutdown`` runs the ``rospy.on_shutdown`` hooks, so zeros published
    there never leave the process. This wraps ``rospy.impl.masterslave.ROSHandler.shutdown``
    (a class attribute: the already-registered handler instance picks it up at the next call)
    so that ``hook`` runs while the connections are still up, then calls the original with the
    same arguments (``*args, **kwargs``: no assumption about its signature; its own argument
    checks and return value are kept). SIGINT and ``signal_shutdown`` keep using
    ``rospy.on_shutdown``. Installing it twice wraps the original once.

    It relies on rospy internals, so it degrades to "not installed" (a debug line, return
    ``False``; ``rospy.on_shutdown`` still publishes zero, only too late on ``rosnode kill``, and
    the robot's own ``cmd_vel`` timeout stops it) when ``rospy.impl.masterslave``, its
    ``ROSHandler`` or a callable ``ROSHandler.shutdown`` is missing. A failing ``hook`` is
    reported on stderr and the original shutdown still runs.

    Returns:
        Whether the wrapper is installed.
    """
    try:
        from rospy.impl import masterslave
    except ImportError as exc:
        rospy.logdebug("executor: rospy.impl.masterslave not importable (%s): no zero before an XML-RPC"
                       " shutdown (rospy.on_shutdown still publishes zero)", exc)
        return False
    cls = getattr(masterslave, "ROSHandler", None)
    orig = getattr(cls, "shutdown", None) if cls is not None else None
    if cls is None or not callable(orig):
        rospy.logdebug("executor: rospy.impl.masterslave.ROSHandler.shutdown not found: no zero before an"
                       " XML-RPC shutdown (rospy.on_shutdown still publishes zero)")
        return False
    base = getattr(orig, "_tt_original", orig)

    @functools.wraps(base)
    def shutdown(*args: Any, **kwargs: Any) -> Any:
        try:
            hook()
        except Exception as exc:
            sys.stderr.write(f"executor: zero before shutdown failed: {exc}\n")
        return base(*args, **kwargs)

    shutdown._tt_original = base
    cls.shutdown = shutdown
    rospy.logdebug("executor: ROSHandler.shutdown wrapped: zero velocity before an XML-RPC shutdown")
    return True


def format_summary(s: Dict[str, Any]) -> str:
    """Human-readable run summary (printed at the end)."""

    def f(key: str, scale: float = 1.0, unit: str = "", fmt: str = "{:.4f}") -> str:
        v = s.get(key)
        return "n/a" if v is None else fmt.format(v * scale) + unit

    lines = [
        "==== executor run summary ====",
        f"trajectory {s.get('trajectory')}  controller {s.get('controller')}"
        f"  heading {s.get('heading_source')}"
        f"  k {f('k', fmt='{:.4g}')}  m {f('m', fmt='{:.4g}')}",
        f"duration {f('duration_s', unit=' s', fmt='{:.2f}')}  state {s.get('state')}",
        f"error ({s.get('error_source')}): RMS {f('rms_error_m', 100, ' cm', '{:.2f}')}"
        f"  max {f('max_error_m', 100, ' cm', '{:.2f}')}  final {f('final_error_m', 100, ' cm', '{:.2f}')}",
        f"transmissions used {s.get('transmissions_used')}  (triggers {s.get('triggers')},"
        f" poses accepted {s.get('poses_accepted')}, rejected {s.get('rejected_poses')})",
        f"velocity-limit violations {s.get('velocity_limit_violations')}  (saturated commands"
        f" {s.get('saturated_commands')}, max |v| {f('max_abs_v_mps', fmt='{:.3f}')} m/s,"
        f" max |w| {f('max_abs_w_radps', fmt='{:.3f}')} rad/s)",
        f"rate {f('rate_hz_achieved', fmt='{:.2f}')} Hz  jitter p50/p99/max "
        f"{f('period_jitter_ms_p50', fmt='{:.3f}')}/{f('period_jitter_ms_p99', fmt='{:.3f}')}/"
        f"{f('period_jitter_ms_max', fmt='{:.3f}')} ms  latency p50/p99 {f('latency_ms_p50', fmt='{:.2f}')}/"
        f"{f('latency_ms_p99', fmt='{:.2f}')} ms",
    ]
    return "\n".join(lines)


def _fail_and_exit(pub: Optional[Any], message: str) -> int:
    rospy.logfatal("%s: %s (robot kept stopped)", rospy.get_name(), message)
    if pub is not None:
        deadline = time.monotonic() + 1.0
        while pub.get_num_connections() == 0 and time.monotonic() < deadline and not rospy.is_shutdown():
            time.sleep(0.02)
        for _ in range(5):
            pub.publish(_twist(0.0, 0.0, DEFAULT_LIMITS))
            time.sleep(0.02)
    sys.stderr.flush()
    return EXIT_ERROR


def _stay_in_error(pub_cmd: Any, pub_status: Any, message: str, rate_hz: float) -> int:
    """``exit_on_error: false``: publish zero and the error status until shutdown."""
    rospy.logerr("%s: %s; staying up in state error, publishing zero velocity", rospy.get_name(), message)
    period = 1.0 / (rate_hz if rate_hz > 0 else PARAMS["rate_hz"].default)
    status = {"state": "error", "reason": message, "error": message}
    k = 0
    next_t = time.monotonic()
    while not rospy.is_shutdown():
        pub_cmd.publish(_twist(0.0, 0.0, DEFAULT_LIMITS))
        if k % max(1, int(0.1 / period)) == 0:
            pub_status.publish_status(status, rospy.get_time())
        k += 1
        next_t += period
        time.sleep(max(0.0, next_t - time.monotonic()))
    return 0
