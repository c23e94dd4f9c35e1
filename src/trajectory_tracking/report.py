"""Metrics and figures of a recorded run, from a bag alone (no ROS: :mod:`trajectory_tracking.bagio`).

What the report measures (every time is the bag's, in seconds from the bag start):

* **Tracking error** ``‖e‖ = ‖z_r(t) − z_b(t)‖`` at each motion-capture sample of the base
  point (``/vrpn_client_node/zb/pose``, the raw stream: what the OptiTrack measured), with
  ``z_r(t)`` interpolated linearly in the executor's published reference
  (``/executor/reference``) at the pose's ``header.stamp``. Only samples inside the reference's
  time span count (before the start and after the end there is nothing to track). It includes
  the motion-capture noise.
* **RMS, max, final error**; **fraction of time within ε**, time-weighted (each sample holds
  until the next one).
* **Bound**: the bound the executor states in force (``bound`` of ``/executor/status``: (3.8)
  for a pose stream, ``e_upper`` (4.14) for a triggered controller), held between status messages.
  A *bound violation* is a sample whose error exceeds the bound in force by more than
  ``bound_tolerance_m`` (default 5 mm: the measured error carries the motion-capture noise
  and the status is published at a lower rate than the poses).
* **Limits**: ``|v| > v_max`` or ``|w| > w_max`` of ``/cmd_vel`` (1e-9 slack) are *limit
  violations*. **Velocity bounds** (Lemma 3, (2.15)): ``|v| ≤ v_r + k min(m, ‖e‖)``,
  ``|w| ≤ w_r + k min(m, ‖e‖)/ℓ`` with ``w_r = v_r/ℓ``, ``v_r`` the reference speed (finite
  difference of the published reference, the largest of the neighbouring samples) and ``‖e‖``
  the executor's own error estimate (``e_norm`` of the status, the largest of the neighbouring
  status messages), ``k``, ``m`` from the status; a command breaks it by more than
  :data:`VELOCITY_BOUND_SLACK` (2 mm/s, the sampling of those inputs). They hold whatever
  the heading estimate, because ``‖J(θ̂)⁻¹ u‖`` is at most ``‖u‖`` and ``‖u‖/ℓ``; they are the continuous law's
  bounds, checked for every controller that does not trigger its measurements. For one that does
  (the ``controller`` of the status asked through the registry: its ``Measures``) the bounds are
  (4.25) (Lemma 11, :func:`trajectory_tracking.intermittent.velocity_bounds`):
  ``|v| ≤ v_r + η₁/p̄``, ``|w| ≤ (v_r + η₁/p̄)/ℓ``, ``η₁ = sqrt(n̄_v² + ℓ² n̄_w²)``: the input
  (4.7) has ``‖u‖ = ‖e(t_k)‖/(t_f − t_k) = η₁/p_k`` (4.16) on ``[t_k, t_f]`` and 0 after, so
  ``p̄`` must bound every ``p_k`` from *below*: ``p̄ = min(p, 0.99)``, as
  ``p_k = min(p_min + p, 0.99) ≥ min(p, 0.99)``. Checked when the status gives
  ``noise_v_max_mps``, ``noise_w_max_radps`` and ``p`` (or the caller does), not for ``p = 0``
  (``p_k`` then has no positive lower bound: no bound exists), with the same slack.
* **Communication**: transmissions (last ``/link/transmissions`` value, else the number of
  delivered poses), requests (``/link/request``), and the trigger instants.
* **Command rate** of ``/cmd_vel``: messages per second between the first and the last
  command, and the period jitter ``|Δt − 1/rate_nominal|`` p50/p99/max [ms]. These are bag
  receive times: they include the recorder's own scheduling jitter, so they are an upper
  bound of the executor's.

Parameters: the caller's (:class:`ReportParams`) when given, else the status' (the executor
publishes ``epsilon_m``, ``v_max_mps``, ``w_max_radps``, ``l_m``, ``k``, ``m``, ``p``,
``noise_v_max_mps``, ``noise_w_max_radps``, ``delay_s``, ``controller`` in every status), else, for
bags recorded before the status carried them, the defaults :data:`DEFAULTS` (TurtleBot3 Burger
and the executor's ε default) with a note; without the noise bounds and ``p`` (4.25) is not
checked.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple, Union

import numpy as np

from . import bagio
from .bagio import BagData, BagDataError
from .controllers import registry
from .errors import TrackingError
from .intermittent import P_CAP, eta1, velocity_bounds
from .multi_robot import robot_topic, robot_view
from .report_figures import write_figures as write_figures  # the figures of a report

PathLike = Union[str, "os.PathLike[str]"]

LIMIT_SLACK = 1e-9
"""Commands within this of a limit are not violations (float rounding of the clamp)."""

VELOCITY_BOUND_SLACK = 0.002
"""Commands within this of the velocity bound (2.15) are not violations [m/s] (``/ℓ`` for ``w``):
the check's inputs are sampled (``‖e‖`` from the 10 Hz status, ``v_r`` from the published
reference), so between two samples the bound is known only to about this much."""


class ReportDataError(BagDataError):
    """The bag's data cannot give the report (e.g. no pose inside the reference's time span)."""


@dataclass
class ReportParams:
    """What the report needs and the bag may not carry.

    Attributes:
        epsilon_m: tolerance ``ε`` [m] (intermittent policy (4.22)); ``None``: the status' value,
            else 0.05 m (the executor's default).
        v_max_mps: linear velocity limit [m/s]; ``None``: status, else TurtleBot3 Burger 0.22.
        w_max_radps: angular velocity limit [rad/s]; ``None``: status, else Burger 2.84.
        l_m: base-point offset ``ℓ`` [m]; ``None``: status, else Burger 0.0476.
        rate_hz: nominal command rate [Hz]; ``None``: status ``rate_hz``, else 120.
        noise_v_max_mps: actuation-noise bound ``n̄_v`` [m/s] for (4.25); ``None``: the status',
            else (4.25) is not checked.
        noise_w_max_radps: ``n̄_w`` [rad/s] for (4.25); ``None``: the status', else not checked.
        p: the policy's margin ``p`` for (4.25) (``p̄ = min(p, 0.99)``); ``None``: the status',
            else not checked.
        bound_tolerance_m: a sample breaks the bound only by more than this [m].
        pose_topic: the measured base point (default the raw motion-capture stream).
    """

    epsilon_m: Optional[float] = None
    v_max_mps: Optional[float] = None
    w_max_radps: Optional[float] = None
    l_m: Optional[float] = None
    rate_hz: Optional[float] = None
    noise_v_max_mps: Optional[float] = None
    noise_w_max_radps: Optional[float] = None
    p: Optional[float] = None
    bound_tolerance_m: float = 0.005
    pose_topic: str = bagio.RAW_ZB


DEFAULTS = {"epsilon_m": 0.05, "v_max_mps": 0.22, "w_max_radps": 2.84, "l_m": 0.0476, "rate_hz": 120.0}


@dataclass
class Series:
    """Arrays the figures use (times relative to the bag start) [s, m, m/s, rad/s]."""

    t_err: np.ndarray
    err: np.ndarray
    ref_xy: np.ndarray
    pose_xy: np.ndarray
    odom_xy: Optional[np.ndarray]
    t_status: np.ndarray
    bound: np.ndarray  # NaN where no bound holds (never drawn)
    e_norm: np.ndarray
    t_cmd: np.ndarray
    v: np.ndarray
    w: np.ndarray
    v_bound: Optional[np.ndarray]
    w_bound: Optional[np.ndarray]
    t_requests: np.ndarray
    t_delivered: np.ndarray
    t_tx: np.ndarray
    tx: np.ndarray
    span: Tuple[float, float]
    velocity_law: str = "(2.15)"  # the law of v_bound, w_bound: "(2.15)" or "(4.25)"


@dataclass
class Report:
    """Metrics (:attr:`metrics`, the JSON) and the arrays behind the figures (:attr:`series`)."""

    metrics: Dict[str, Any]
    series: Series
    notes: List[str] = field(default_factory=list)

    @property
    def violations(self) -> int:
        """Limit, velocity-bound and error-bound violations together."""
        m = self.metrics
        return int(
            m["limit_violations"]["total"] + m["velocity_bound_violations"]["total"] + m["bound_violations"]
        )


# ---------------------------------------------------------------------------- helpers
def _statuses(bag: BagData) -> Tuple[np.ndarray, List[Dict[str, Any]]]:
    """The executor's status dictionaries, typed or an old bag's JSON (:func:`bagio.status_dicts`)."""
    return bagio.status_dicts(bag)


def _num(d: Dict[str, Any], key: str) -> float:
    v = d.get(key)
    if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
        return float(v)
    return math.nan


def _last_value(statuses: List[Dict[str, Any]], key: str) -> Optional[Any]:
    for d in reversed(statuses):
        if d.get(key) is not None:
            return d[key]
    return None


def _held(t_src: np.ndarray, values: np.ndarray, t_query: np.ndarray) -> np.ndarray:
    """Value in force (last one at or before) at each query time; NaN before the first."""
    out = np.full(t_query.shape, math.nan)
    if t_src.size == 0:
        return out
    idx = np.searchsorted(t_src, t_query, side="right") - 1
    ok = idx >= 0
    out[ok] = values[idx[ok]]
    return out


def _neighbour_max(values: np.ndarray) -> np.ndarray:
    """Max of each sample and its two neighbours (NaN-aware)."""
    if values.size == 0:
        return values
    pad = np.concatenate([[values[0]], values, [values[-1]]])
    stack = np.stack([pad[:-2], pad[1:-1], pad[2:]])
    best = np.max(np.where(np.isnan(stack), -np.inf, stack), axis=0)
    return np.where(np.isinf(best), math.nan, best)


def _percentiles_ms(x: np.ndarray) -> Dict[str, Optional[float]]:
    if x.size == 0:
        return {"p50": None, "p99": None, "max": None}
    return {
        "p50": float(np.percentile(x, 50)) * 1e3,
        "p99": float(np.percentile(x, 99)) * 1e3,
        "max": float(np.max(x)) * 1e3,
    }


def _param(name: str, given: Optional[float], statuses: List[Dict[str, Any]], notes: List[str]) -> float:
    if given is not None:
        return float(given)
    v = _last_value(statuses, name)
    if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
        return float(v)
    notes.append(f"{name}: not in the bag, using {DEFAULTS[name]}")
    return DEFAULTS[name]


def _known(name: str, given: Optional[float], statuses: List[Dict[str, Any]]) -> Optional[float]:
    """The caller's value, else the status' (finite number), else ``None`` (no default)."""
    if given is not None:
        return float(given)
    v = _last_value(statuses, name)
    if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
        return float(v)
    return None


def _f(x: Any) -> Optional[float]:
    """JSON-safe float (None for NaN/Inf/None)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


# ---------------------------------------------------------------------------- the report
def analyse(bag: BagData, params: Optional[ReportParams] = None) -> Report:
    """Compute the metrics of a run from its bag (see the module docstring).

    Args:
        bag: from :func:`bagio.read_bag` (or :func:`load_bag`).
        params: what the bag may not carry.

    Returns:
        The report.

    Raises:
        BagTopicMissingError: no pose or no reference topic.
        ReportDataError: no pose sample inside the reference's time span.
    """
    p = params or ReportParams()
    notes: List[str] = []
    pose = bag.require(p.pose_topic, "the measured base point")
    ref = bag.require(bagio.REFERENCE, "the reference z_r, to compute the error")
    t0 = bag.start
    t_status, statuses = _statuses(bag)
    eps = _param("epsilon_m", p.epsilon_m, statuses, notes)
    v_max = _param("v_max_mps", p.v_max_mps, statuses, notes)
    w_max = _param("w_max_radps", p.w_max_radps, statuses, notes)
    l_m = _param("l_m", p.l_m, statuses, notes)
    rate_nominal = _param("rate_hz", p.rate_hz, statuses, notes)
    controller = _last_value(statuses, "controller")
    triggered = registry.triggers(str(controller or ""))  # its Measures: (4.25), not (2.15)

    # -- error at the pose samples
    rt = ref.time
    order = np.argsort(rt, kind="stable")
    rt, rxy = rt[order], ref.xy()[order]
    keep = np.concatenate([[True], np.diff(rt) > 0])
    rt, rxy = rt[keep], rxy[keep]
    pt = pose.time
    inside = (pt >= rt[0]) & (pt <= rt[-1])
    if not np.any(inside):
        raise ReportDataError(
            f"{bag.path}: no sample of {pose.topic} (stamps {pt.min() - t0:.2f}..{pt.max() - t0:.2f} s) "
            f"falls inside the reference's time span ({rt[0] - t0:.2f}..{rt[-1] - t0:.2f} s)"
        )
    pt_in = pt[inside]
    pxy = pose.xy()[inside]
    zr = np.stack([np.interp(pt_in, rt, rxy[:, 0]), np.interp(pt_in, rt, rxy[:, 1])], axis=-1)
    err = np.linalg.norm(zr - pxy, axis=1)
    dt_hold = np.diff(np.concatenate([pt_in, [rt[-1]]]))
    total = float(np.sum(dt_hold))
    frac_eps = float(np.sum(dt_hold[err <= eps]) / total) if total > 0 else float(np.mean(err <= eps))

    # -- bound in force (status)
    bound_s = np.array([_num(d, "bound") for d in statuses]) if statuses else np.zeros(0)
    enorm_s = np.array([_num(d, "e_norm") for d in statuses]) if statuses else np.zeros(0)
    # status messages are received (bag time) after the stamp the pose got: compare on bag time
    bound_at = _held(t_status, bound_s, pose.t[inside]) if statuses else np.full(err.shape, math.nan)
    has_bound = ~np.isnan(bound_at)
    bound_viol = int(np.sum(err[has_bound] > bound_at[has_bound] + p.bound_tolerance_m))
    if not statuses:
        notes.append("no /executor/status in the bag: no bound to check")

    # -- commands
    cmd = bag.get(bagio.CMD_VEL)
    lim: Dict[str, Any] = {"v": 0, "w": 0, "total": 0}
    vb: Dict[str, Any] = {"v": 0, "w": 0, "total": 0, "checked": False, "reason": "", "law": None}
    rate: Dict[str, Any] = {
        "nominal_hz": rate_nominal,
        "achieved_hz": None,
        "commands": 0,
        "jitter_ms": _percentiles_ms(np.zeros(0)),
        "period_ms": _percentiles_ms(np.zeros(0)),
    }
    v_bound = w_bound = None
    if cmd is None:
        notes.append("no /cmd_vel in the bag: no command metrics")
        t_cmd = v = w = np.zeros(0)
        vb["reason"] = "no cmd_vel"
    else:
        t_cmd, v, w = cmd.t, cmd["v"], cmd["w"]
        lim["v"] = int(np.sum(np.abs(v) > v_max + LIMIT_SLACK))
        lim["w"] = int(np.sum(np.abs(w) > w_max + LIMIT_SLACK))
        lim["total"] = lim["v"] + lim["w"]
        lim["max_abs_v_mps"] = float(np.max(np.abs(v)))
        lim["max_abs_w_radps"] = float(np.max(np.abs(w)))
        if len(t_cmd) >= 2:
            periods = np.diff(t_cmd)
            span = float(t_cmd[-1] - t_cmd[0])
            rate["achieved_hz"] = (len(t_cmd) - 1) / span if span > 0 else None
            rate["jitter_ms"] = _percentiles_ms(np.abs(periods - 1.0 / rate_nominal))
            rate["period_ms"] = _percentiles_ms(periods)
        rate["commands"] = len(t_cmd)
        k = _last_value(statuses, "k")
        m = _last_value(statuses, "m")
        law = ""
        eta = p_bar = k_f = m_f = math.nan
        if triggered:
            n_v = _known("noise_v_max_mps", p.noise_v_max_mps, statuses)
            n_w = _known("noise_w_max_radps", p.noise_w_max_radps, statuses)
            pp = _known("p", p.p, statuses)
            noise = {"noise_v_max_mps": n_v, "noise_w_max_radps": n_w, "p": pp}
            missing = [name for name, val in noise.items() if val is None]
            vb.update(noise)
            if n_v is None or n_w is None or pp is None:
                vb["reason"] = (
                    f"{controller}: (4.25) needs {', '.join(missing)}, not in /executor/status"
                    " (a bag recorded before the status carried them) nor given"
                )
            else:
                p_bar = min(pp, P_CAP)  # lower bound on every p_k = min(p_min + p, 0.99)
                try:
                    eta = eta1(n_v, n_w, l_m)
                    velocity_bounds(0.0, l_m, eta, p_bar)  # raises for p̄ ∉ (0, 1)
                    law = "(4.25)"
                except TrackingError as exc:
                    vb["reason"] = f"{controller}: (4.25) does not exist for these parameters: {exc}"
        elif not (isinstance(k, (int, float)) and isinstance(m, (int, float))):
            vb["reason"] = "no k, m in /executor/status"
        else:
            law = "(2.15)"
            k_f, m_f = float(k), float(m)
        if law:
            # v_r of the reference (finite difference), held, neighbour max; e from the status
            sp = np.linalg.norm(np.diff(rxy, axis=0), axis=1) / np.diff(rt)
            sp = _neighbour_max(np.concatenate([sp, [sp[-1] if sp.size else 0.0]]))
            # the reference's stamps are the executor's clock, a command's bag time is a little
            # after its tick's: the speed in force at a command is the one at the latest stamp
            v_r = _held(rt, sp, t_cmd)
            e_cmd = (
                _held(t_status, _neighbour_max(enorm_s), t_cmd)
                if statuses
                else np.full(t_cmd.shape, math.nan)
            )
            # a command is checked once both its e_norm and its reference are known: before the
            # first /executor/reference v_r is unknown (taking 0 would flag the run's first ticks)
            running = ~np.isnan(e_cmd) & ~np.isnan(v_r)
            v_r = np.where(running, v_r, 0.0)
            if law == "(2.15)":
                gain = k_f * np.minimum(m_f, np.where(running, e_cmd, 0.0))
                v_bound = np.where(running, v_r + gain, math.nan)
                w_bound = np.where(running, v_r / l_m + gain / l_m, math.nan)
                vb["reason"] = "(2.15) with the status' k, m, e_norm and the reference speed"
            else:
                # (4.25): ‖u‖ = η₁/p_k ≤ η₁/p̄ on [t_k, t_f], 0 after; independent of ‖e‖
                vbd, wbd = velocity_bounds(v_r, l_m, eta, p_bar)
                v_bound = np.where(running, vbd, math.nan)
                w_bound = np.where(running, wbd, math.nan)
                vb["eta1_mps"] = eta
                vb["p_bar"] = p_bar
                vb["u_max_mps"] = eta / p_bar
                vb["reason"] = (
                    "(4.25) with the noise bounds and p (status or given; p̄ = min(p, 0.99))"
                    " and the reference speed"
                )
            vb["v"] = int(np.sum(running & (np.abs(v) > v_bound + VELOCITY_BOUND_SLACK)))
            vb["w"] = int(np.sum(running & (np.abs(w) > w_bound + VELOCITY_BOUND_SLACK / l_m)))
            vb["total"] = vb["v"] + vb["w"]
            vb["checked"] = True
        vb["law"] = law or None

    # -- communication
    req = bag.get(bagio.REQUEST)
    dlv = bag.get(bagio.DELIVERED_ZB)
    txd = bag.get(bagio.TRANSMISSIONS)
    if txd is not None:
        transmissions: Optional[int] = int(txd["data"][-1])
        tx_src = bagio.TRANSMISSIONS
    elif dlv is not None:
        transmissions = len(dlv)
        tx_src = bagio.DELIVERED_ZB
    else:
        tx_val = _last_value(statuses, "transmissions_used")
        transmissions = int(tx_val) if isinstance(tx_val, (int, float)) else None
        tx_src = bagio.STATUS if transmissions is not None else "none"
    run_s = float(rt[-1] - rt[0])

    metrics: Dict[str, Any] = {
        "bag": os.path.basename(bag.path),
        "controller": controller,
        "duration_s": float(bag.duration),
        "tracked_s": run_s,
        "error_source": f"{pose.topic} against {bagio.REFERENCE}",
        "samples": int(err.size),
        "rms_error_m": float(np.sqrt(np.mean(err**2))),
        "max_error_m": float(np.max(err)),
        "final_error_m": float(err[-1]),
        "epsilon_m": eps,
        "fraction_within_epsilon": frac_eps,
        "bound_samples": int(np.sum(has_bound)),
        "bound_violations": bound_viol,
        "bound_tolerance_m": p.bound_tolerance_m,
        "max_error_over_bound_m": _f(np.max(err[has_bound] - bound_at[has_bound]))
        if np.any(has_bound)
        else None,
        "v_max_mps": v_max,
        "w_max_radps": w_max,
        "l_m": l_m,
        "limit_violations": lim,
        "velocity_bound_violations": vb,
        "transmissions": transmissions,
        "transmissions_source": tx_src,
        "requests": len(req) if req is not None else 0,
        "delivered_poses": len(dlv) if dlv is not None else 0,
        "raw_poses": len(pose),
        "command_rate": rate,
        "executor_timing": {
            k: _last_value(statuses, k)
            for k in (
                "rate_hz_achieved",
                "period_jitter_ms_p50",
                "period_jitter_ms_p99",
                "period_jitter_ms_max",
                "latency_ms_p50",
                "latency_ms_p99",
            )
        },
        "notes": notes,
    }
    odom = bag.get(bagio.ODOM)
    odom_xy = None
    if odom is not None:
        yaw = odom["yaw"]
        odom_xy = odom.xy() + l_m * np.stack([np.cos(yaw), np.sin(yaw)], axis=-1)
    tx_t = txd.t - t0 if txd is not None else np.zeros(0)
    tx_v = txd["data"] if txd is not None else np.zeros(0)
    series = Series(
        t_err=pt_in - t0,
        err=err,
        ref_xy=rxy,
        pose_xy=pose.xy(),
        odom_xy=odom_xy,
        t_status=t_status - t0,
        bound=bound_s,
        e_norm=enorm_s,
        t_cmd=t_cmd - t0,
        v=v,
        w=w,
        v_bound=v_bound,
        w_bound=w_bound,
        t_requests=(req.t - t0) if req is not None else np.zeros(0),
        t_delivered=(dlv.t - t0) if dlv is not None else np.zeros(0),
        t_tx=tx_t,
        tx=tx_v,
        span=(float(rt[0] - t0), float(rt[-1] - t0)),
        velocity_law=vb["law"] or "(2.15)",
    )
    return Report(metrics=metrics, series=series, notes=notes)


def load_bag(path: PathLike, params: Optional[ReportParams] = None, ns: str = "") -> BagData:
    """Read the topics the report uses (NaN messages are an error, see :func:`bagio.read_bag`).

    ``ns``: a robot of a several-robot bag (multi.launch): its topics (``/tb3_0/cmd_vel``, ...,
    ``/vrpn_client_node/tb3_0/zb/pose``) under their single-robot names
    (:func:`trajectory_tracking.multi_robot.robot_view`), so :func:`analyse` reads it as one run.
    """
    p = params or ReportParams()
    topics = [
        p.pose_topic,
        bagio.REFERENCE,
        bagio.CMD_VEL,
        bagio.STATUS,
        bagio.STATUS_JSON,
        bagio.TRANSMISSIONS,
        bagio.REQUEST,
        bagio.DELIVERED_ZB,
        bagio.ODOM,
    ]
    if ns:
        named = [robot_topic(ns, t) for t in topics]
        bag = bagio.read_bag(path, topics=named, required=(named[0], named[1]))
        return robot_view(bag, ns)
    return bagio.read_bag(path, topics=topics, required=(p.pose_topic, bagio.REFERENCE))


def write_metrics(report: Report, path: PathLike) -> Path:
    """The metrics as strict JSON (no NaN)."""
    p = Path(os.fspath(path))
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(report.metrics, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    return p


def params_dict(params: ReportParams) -> Dict[str, Any]:
    """The parameters as a dictionary (for logs)."""
    return asdict(params)
