"""The executor's run record: its commands, counters, status, summary and output files.

:class:`Command` is what :meth:`trajectory_tracking.executor.Executor.command` returns;
:class:`RunRecord` (a mixin of the executor) keeps the rows of ``run.csv`` and builds the status
dictionary and the end-of-run summary; :func:`write_run_outputs` writes ``run.csv``,
``summary.json`` and ``run.png``. No ROS import in this module.
"""

from __future__ import annotations

import json
import math
from collections import deque
from dataclasses import asdict, dataclass, field
from typing import Any, Deque, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from trajectory_tracking import tube_status
from trajectory_tracking.executor_params import MAX_RECORDS
from trajectory_tracking.executor_state import ExecutorState

__all__ = ["RECORD_COLUMNS", "Command", "Counters", "RollingStats", "RunOutputs", "RunRecord", "jsonable",
           "to_json", "write_run_outputs"]

RECORD_COLUMNS = ("t", "ros_time", "ref_x", "ref_y", "meas_x", "meas_y", "est_x", "est_y",
                  "v", "w", "e_norm", "bound", "trigger")
"""Columns of :attr:`RunRecord.records` (and of ``run.csv``)."""

class RollingStats:
    """Percentiles of the last ``size`` samples of a quantity (period jitter, latency).

    Args:
        size: number of samples kept.
    """

    def __init__(self, size: int = 4096) -> None:
        self._buf: Deque[float] = deque(maxlen=size)
        self.count = 0

    def add(self, value: float) -> None:
        """Add a sample (non-finite samples are ignored)."""
        if math.isfinite(value):
            self._buf.append(float(value))
            self.count += 1

    def percentile(self, q: float) -> Optional[float]:
        """The ``q``-th percentile (0..100) of the kept samples, ``None`` when empty."""
        if not self._buf:
            return None
        return float(np.percentile(np.fromiter(self._buf, dtype=float), q))

    def percentiles(self, qs: Sequence[float], center: Optional[float] = None) -> Optional[List[float]]:
        """Several percentiles (0..100) at once (one copy of the samples), ``None`` when empty.

        Args:
            qs: the percentiles wanted.
            center: when given, the percentiles of ``|sample − center|`` (e.g. the period jitter).
        """
        if not self._buf:
            return None
        a = np.fromiter(self._buf, dtype=float, count=len(self._buf))
        if center is not None:
            a = np.abs(a - center)
        return [float(x) for x in np.percentile(a, qs)]

    def clear(self) -> None:
        """Forget every sample."""
        self._buf.clear()
        self.count = 0


# ---------------------------------------------------------------------- parameters

@dataclass
class Command:
    """One output of :meth:`Executor.command`.

    Attributes:
        v: linear velocity to publish [m/s], always finite and within the limits.
        w: angular velocity to publish [rad/s], always finite and within the limits.
        state: executor state (see :data:`STATES`).
        e_norm: ``‖z_r − ẑ_b‖`` [m] with the predicted (or model) base point, ``None`` when unknown.
        bound: the error bound in force [m]: (3.8) for a pose stream, ``e_upper`` (4.14) for a
            controller with triggers; ``None`` when none holds.
        reason: why the command is what it is (``"tracking"``, ``"stale_pose"``, an error, ...).
        request: a controller with triggers: the node must request a measurement now (``link/request``).
        reference: ``z_r`` [m] at the trajectory time, ``None`` before the start.
        estimate: the base point the controller used [m], ``None`` when unknown.
        theta: the heading the controller used [rad], ``None`` when unknown.
        t: trajectory time ``τ`` [s] (frozen during pauses and stale poses), ``None`` before the start.
        new_pose: this is the first command computed from the latest accepted pose (latency).
        trigger: a controller with triggers: a measurement was incorporated for this command.
        saturated: the law asked for more than the limits (the clamp acted).
    """

    v: float
    w: float
    state: str
    e_norm: Optional[float] = None
    bound: Optional[float] = None
    reason: str = ""
    request: bool = False
    reference: Optional[Tuple[float, float]] = None
    estimate: Optional[Tuple[float, float]] = None
    theta: Optional[float] = None
    t: Optional[float] = None
    new_pose: bool = False
    trigger: bool = False
    saturated: bool = False



@dataclass
class Counters:
    """The executor's counts (poses, rejections per reason, triggers, commands, faults)."""

    poses_received: int = 0
    poses_accepted: int = 0
    poses_used: int = 0
    rejected_nonfinite: int = 0
    rejected_out_of_order: int = 0
    rejected_future: int = 0
    rejected_other: int = 0
    gated: Dict[str, int] = field(default_factory=dict)  # PoseGate.counts: per gate reason
    triggers: int = 0
    requests: int = 0
    commands: int = 0
    saturated: int = 0
    limit_violations: int = 0
    stale_events: int = 0
    time_resets: int = 0
    clock_holds: int = 0
    internal_errors: int = 0

    @property
    def rejected(self) -> int:
        """Every rejected pose, all reasons."""
        return (self.rejected_nonfinite + self.rejected_out_of_order + self.rejected_future
                + self.rejected_other + sum(self.gated.values()))




class RunRecord(ExecutorState):
    """The run record of :class:`~trajectory_tracking.executor.Executor` (a mixin of its state)."""

    _prob_tube: Optional[tube_status.Tube] = None  # the sweep's tube of this run (tube_table), or None

    def _lookup_tube(self) -> Optional[tube_status.Tube]:
        """The tube of the running conditions in ``tube_table`` (None without one), the choice logged."""
        p = self.params
        if not p.tube_table:
            return None
        tube, msg = tube_status.for_run(p.tube_table, p.tube_probability,
                                        tube_status.running_conditions(p, self.k, self.m))
        self.log.append(msg if tube is not None else f"WARNING: {msg}")
        return tube

    def _record(self, now: float, cmd: Command) -> None:
        if len(self.records) >= MAX_RECORDS or cmd.reference is None:
            return
        pose = self._pose
        nan = float("nan")
        mx, my = pose.zb if pose is not None else (nan, nan)
        ex, ey = cmd.estimate if cmd.estimate is not None else (nan, nan)
        self.records.append((
            float(cmd.t if cmd.t is not None else nan), now, cmd.reference[0], cmd.reference[1],
            mx, my, ex, ey,
            cmd.v, cmd.w, cmd.e_norm if cmd.e_norm is not None else nan,
            cmd.bound if cmd.bound is not None else nan, 1.0 if cmd.trigger else 0.0,
        ))

    @property
    def last_pose_stamp(self) -> Optional[float]:
        """Stamp of the latest accepted pose [s] (the diagnostics' pose age), ``None`` before one."""
        return None if self._pose is None else self._pose.stamp

    def status(self, now_s: float) -> Dict[str, Any]:
        """The status dictionary (JSON-able, no NaN): state, error, bound, counts."""
        c = self.counters
        last_rec = self.records[-1] if self.records else None
        e_norm = last_rec[10] if last_rec is not None and self.state in ("running", "paused") else None
        bound = last_rec[11] if last_rec is not None and self.state in ("running", "paused") else None
        pl = self._plan
        st: Dict[str, Any] = {
            "state": self.state,
            "reason": self.reason,
            "error": self.error,
            "controller": self.params.controller_name,
            "heading_source": self.params.heading_source,
            "t": self._tau,
            "t_start_ros": self._start_time,
            "segment": self._seg_index,
            "e_norm": e_norm,
            "bound": bound,
            "k": self.k,
            "m": self.m,
            "transmissions_used": c.triggers if self.ctl.measures.triggers else c.poses_used,
            "poses_received": c.poses_received,
            "poses_accepted": c.poses_accepted,
            "poses_used": c.poses_used,
            "rejected_poses": c.rejected,
            "rejected_nonfinite": c.rejected_nonfinite,
            "rejected_out_of_order": c.rejected_out_of_order,
            **{f"rejected_{r}": n for r, n in c.gated.items()},
            "zc_pair_waits": self.pairing.waits,
            "zc_pair_timeouts": self.pairing.timeouts,
            "triggers": c.triggers,
            "requests": c.requests,
            "eps_reached_t_ros": self._eps_reached_t,
            "triggers_to_eps": self._triggers_to_eps,
            "lemma9_N": self._lemma9_n,
            "next_trigger_ros": pl.t_next if pl is not None else None,
            "commands": c.commands,
            "saturated_commands": c.saturated,
            "velocity_limit_violations": c.limit_violations,
            "stale_events": c.stale_events,
            "time_resets": c.time_resets,
            "clock_holds": c.clock_holds,
            "rejected_future": c.rejected_future,
            "rejected_other": c.rejected_other,
            "internal_errors": c.internal_errors,
            "rate_hz": self.params.rate_hz,
            # the last command sent (after the clamp) and whether the law asked beyond the limits
            "v": self._history[-1][1] if self._history else None,
            "w": self._history[-1][2] if self._history else None,
            "saturated": self._last_saturated,
        }
        st.update(self.liveness.status())
        st.update(self.estimator_status())  # empty without an estimator
        t_ref = None if self.trajectory is None or self._tau is None else self._tau - self.trajectory.t_start
        st.update(tube_status.status(self._prob_tube, t_ref, self.state in ("running", "paused")))
        st = jsonable(st)
        st.update(self.pose_ages.status())  # poses_too_old, last_pose_age_s, clock_offset_s
        st.update(self._status_params)  # constant part (STATUS_PARAMS), built once in __init__
        return st

    def summary(self) -> Dict[str, Any]:
        """End-of-run summary: RMS, max and final error, transmissions, limit violations.

        The errors are the *measured* ones, ``‖z_r(τ(stamp)) − z_b‖`` of each accepted pose while
        running (``error_source = "measured"``); without poses (open loop without feedback) the
        controller's own ``‖z_r − ẑ_b‖`` (``"model"``).
        """
        c = self.counters
        if self._meas_errors:
            errs = np.array([e for _, e in self._meas_errors])
            src = "measured"
        else:
            errs = np.array([r[10] for r in self.records if math.isfinite(r[10])])
            src = "model"
        vs = np.array([r[8] for r in self.records]) if self.records else np.zeros(0)
        ws = np.array([r[9] for r in self.records]) if self.records else np.zeros(0)
        out: Dict[str, Any] = {
            "state": self.state,
            "error": self.error,
            "controller": self.params.controller_name,
            "heading_source": self.params.heading_source,
            "trajectory": self.trajectory.source if self.trajectory is not None else None,
            "duration_s": (self.records[-1][1] - self.records[0][1]) if len(self.records) > 1 else 0.0,
            "k": self.k,
            "m": self.m,
            "error_source": src,
            "rms_error_m": float(np.sqrt(np.mean(errs ** 2))) if errs.size else None,
            "max_error_m": float(np.max(errs)) if errs.size else None,
            "final_error_m": float(errs[-1]) if errs.size else None,
            "initial_error_m": self._e0,
            "transmissions_used": c.triggers if self.ctl.measures.triggers else c.poses_used,
            "triggers": c.triggers,
            "requests": c.requests,
            "poses_accepted": c.poses_accepted,
            "rejected_poses": c.rejected,
            "eps_reached_t_ros": self._eps_reached_t,
            "triggers_to_eps": self._triggers_to_eps,
            "lemma9_N": self._lemma9_n,
            "max_abs_v_mps": float(np.max(np.abs(vs))) if vs.size else 0.0,
            "max_abs_w_radps": float(np.max(np.abs(ws))) if ws.size else 0.0,
            "saturated_commands": c.saturated,
            "velocity_limit_violations": c.limit_violations,
            "stale_events": c.stale_events,
            "time_resets": c.time_resets,
            "internal_errors": c.internal_errors,
            "commands": c.commands,
        }
        return jsonable(out)

    RECORD_COLUMNS = RECORD_COLUMNS

    def params_dict(self) -> Dict[str, Any]:
        """The parameters in force (for the summary file)."""
        d = asdict(self.params)
        d["k_used"], d["m_used"] = self.k, self.m
        return jsonable(d)


def jsonable(d: Dict[str, Any]) -> Dict[str, Any]:
    """Replace NaN/Inf by ``None`` and numpy scalars by Python numbers (strict JSON)."""
    out: Dict[str, Any] = {}
    for key, val in d.items():
        if isinstance(val, (np.floating, np.integer)):
            val = val.item()
        if isinstance(val, float) and not math.isfinite(val):
            val = None
        out[key] = val
    return out


def to_json(d: Mapping[str, Any]) -> str:
    """Strict JSON (no NaN) of a status or summary dictionary."""
    return json.dumps(d, allow_nan=False, sort_keys=False)



@dataclass
class RunOutputs:
    """What :func:`write_run_outputs` writes, copied from an executor (:meth:`of`).

    The node copies it under its lock (a few milliseconds: the rows are shared, not copied) and
    writes the files after releasing it, so that the command loop keeps running meanwhile.

    Attributes:
        records: the run record's rows (:data:`RECORD_COLUMNS`).
        summary: :meth:`RunRecord.summary` at the copy.
        parameters: :meth:`RunRecord.params_dict`.
        controller: the registry name of the controller in force.
        triggers: whether it triggers its measurements (ε drawn in the figure).
        epsilon_m: ``ε`` [m] (4.22).
        reference_xy: the reference's samples ``(N, 2)`` [m], None without a trajectory.
        meas_errors: ``(τ, ‖z_r − z_b‖)`` of the accepted poses.
    """

    records: List[Tuple[float, ...]]
    summary: Dict[str, Any]
    parameters: Dict[str, Any]
    controller: str
    triggers: bool
    epsilon_m: float
    reference_xy: Optional[np.ndarray]
    meas_errors: List[Tuple[float, float]]

    @classmethod
    def of(cls, ex: Any) -> RunOutputs:
        """A copy of the executor ``ex``'s run (call it under the lock that guards ``ex``)."""
        return cls(records=list(ex.records), summary=dict(ex.summary()), parameters=ex.params_dict(),
                   controller=ex.params.controller_name, triggers=bool(ex.ctl.measures.triggers),
                   epsilon_m=float(ex.params.epsilon_m),
                   reference_xy=None if ex.trajectory is None else ex.trajectory.xy,
                   meas_errors=list(ex._meas_errors))


def write_run_outputs(ex: Any, output_dir: str, extra: Optional[Mapping[str, Any]] = None,
                      figure: bool = True) -> Dict[str, str]:
    """Write ``run.csv``, ``summary.json`` and (headless matplotlib) ``run.png`` of a run.

    Args:
        ex: the executor after (or during) a run, or a :class:`RunOutputs` copied from it.
        output_dir: directory, created if missing.
        extra: more summary fields (e.g. the node's timing statistics); override the executor's.
        figure: also draw the figure (path vs reference; error vs time with the bound).

    Returns:
        ``{"csv": path, "summary": path, "figure": path}`` (figure only when drawn).
    """
    import os

    run = ex if isinstance(ex, RunOutputs) else RunOutputs.of(ex)

    os.makedirs(output_dir, exist_ok=True)
    paths: Dict[str, str] = {}
    csv_path = os.path.join(output_dir, "run.csv")
    with open(csv_path, "w", encoding="utf-8") as fh:
        fh.write(",".join(RECORD_COLUMNS) + "\n")
        for row in run.records:
            fh.write(",".join("" if not math.isfinite(v) else f"{v:.6f}" for v in row) + "\n")
    paths["csv"] = csv_path
    summary = dict(run.summary)
    if extra:
        summary.update(extra)
    summary["parameters"] = run.parameters
    sum_path = os.path.join(output_dir, "summary.json")
    with open(sum_path, "w", encoding="utf-8") as fh:
        json.dump(_jsonable_deep(summary), fh, indent=2, allow_nan=False)
        fh.write("\n")
    paths["summary"] = sum_path
    if figure and run.records:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        a = np.array(run.records, dtype=float)
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.5))
        if run.reference_xy is not None:
            ax1.plot(run.reference_xy[:, 0], run.reference_xy[:, 1], "--", color="tab:blue", lw=1,
                     label="reference")
        ax1.plot(a[:, 4], a[:, 5], ".", color="tab:red", ms=2, label="measured base point")
        ax1.plot(a[:, 6], a[:, 7], "-", color="tab:green", lw=1, label="controller's estimate")
        trig = a[:, 12] > 0
        if np.any(trig):
            ax1.plot(a[trig, 6], a[trig, 7], "k+", ms=6, label="triggers")
        ax1.set_aspect("equal", adjustable="datalim")
        ax1.set_xlabel("x [m]")
        ax1.set_ylabel("y [m]")
        ax1.legend(loc="best", fontsize=8)
        ax1.set_title(f"{run.controller}: path vs reference")
        t = a[:, 1] - a[0, 1]
        ax2.plot(t, a[:, 10], color="tab:green", lw=1, label="‖e‖ (controller)")
        if run.meas_errors:
            me = np.array(run.meas_errors)
            t_meas = np.interp(me[:, 0], a[:, 0], t)
            ax2.plot(t_meas, me[:, 1], ".", color="tab:red", ms=2, label="‖e‖ measured")
        if np.any(np.isfinite(a[:, 11])):
            ax2.plot(t, a[:, 11], color="tab:orange", lw=1, label="bound")
        if run.triggers:
            ax2.axhline(run.epsilon_m, color="gray", ls=":", label="ε")
        ax2.set_xlabel("t [s]")
        ax2.set_ylabel("error [m]")
        ax2.legend(loc="best", fontsize=8)
        ax2.set_title("tracking error")
        fig.tight_layout()
        fig_path = os.path.join(output_dir, "run.png")
        fig.savefig(fig_path, dpi=110)
        plt.close(fig)
        paths["figure"] = fig_path
    return paths


def _jsonable_deep(d: Any) -> Any:
    if isinstance(d, dict):
        return {k: _jsonable_deep(v) for k, v in d.items()}
    if isinstance(d, (list, tuple)):
        return [_jsonable_deep(v) for v in d]
    if isinstance(d, (np.floating, np.integer)):
        d = d.item()
    if isinstance(d, float) and not math.isfinite(d):
        return None
    return d
