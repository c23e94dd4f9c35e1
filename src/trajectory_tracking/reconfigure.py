"""Live tuning of the executor (dynamic_reconfigure): what is tunable, whether a change is admissible (pure).

The tunable parameters are :data:`TUNABLE`: the gains ``k``, ``m`` of (2.8), the intermittent
policy's ``epsilon_m`` and ``p`` (4.22), ``pose_timeout_s`` and ``heading_source``. Their
dynamic_reconfigure declaration (``cfg/Executor.cfg``, :func:`tunable_specs`) is built from the
executor's declarations (:data:`trajectory_tracking.params.EXECUTOR_CONTROL`: default, range,
choices) and the meaning written in the YAML reference (``config/executor.yaml``), so the
three cannot drift. Readings taken there:

- A declaration without default (``k``, ``m``: unset means "tuned by (2.18)") gets the
  dynamic_reconfigure default of :data:`UNSET_DEFAULTS`: ``k = DEFAULT_K`` (what the tuning
  picks) and ``m = 0`` (no feedback: within (2.18) for any trajectory). The node never relies
  on it: it publishes the gains in force as the server's configuration.
- dynamic_reconfigure has no strict bounds: a strict bound (``k > 0``, ``p < 1``) is given as
  the bound itself, and :func:`check_tuning` refuses the boundary value. A missing bound is
  ``-inf`` / ``+inf``.

:func:`check_tuning` decides a change against the parameters and the run in force
(:class:`TuningContext`): the ranges and coherence rules of
:meth:`~trajectory_tracking.executor.ExecutorParams.validate` (``pose_timeout_s > delay_s``,
``history_s > pose_timeout_s`` + one period, ...), (2.18) ``m k ≤ min(v_max, ℓ w_max) − v_r``
for the trajectory in force, and a ``two_points`` heading only while ``zc`` samples arrive.
A refused change leaves everything as it was; the reason says why, with the numbers.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Dict, Mapping, Optional, Tuple

from trajectory_tracking.control import DEFAULT_K, admissible_km
from trajectory_tracking.errors import ParameterError, TrackingError
from trajectory_tracking.executor import ExecutorParams
from trajectory_tracking.params import EXECUTOR_CONTROL, Param
from trajectory_tracking.robust import RobustBound, heading_error_bound

__all__ = [
    "TUNABLE",
    "UNSET_DEFAULTS",
    "TunableSpec",
    "TuningContext",
    "TuningDecision",
    "changes_from",
    "check_tuning",
    "reference_meanings",
    "tunable_specs",
    "values_in_force",
]

TUNABLE: Tuple[str, ...] = ("k", "m", "epsilon_m", "p", "pose_timeout_s", "heading_source")
"""The executor's parameters that can be changed while it runs (names of ``config/executor.yaml``)."""

UNSET_DEFAULTS: Dict[str, float] = {"k": DEFAULT_K, "m": 0.0}
"""dynamic_reconfigure default of a tunable declared without default (see the module docstring)."""

REFERENCE = Path(__file__).resolve().parents[2] / "config" / "executor.yaml"
"""The executor's YAML reference (the meanings of the parameters)."""

_LINE = re.compile(r"^#?\s*(?P<name>[a-z][a-z0-9_]*):\s+\S.*?\s+#\s+(?P<comment>\S.*)$")


@dataclass(frozen=True)
class TunableSpec:
    """One dynamic_reconfigure parameter of the executor.

    Attributes:
        name: the parameter's name (as in ``config/executor.yaml``).
        kind: ``"double"`` or ``"str"`` (dynamic_reconfigure's ``double_t`` / ``str_t``).
        default: the default (a number, or a string for ``str``).
        minimum: the lower bound (``-inf``: none); ``None`` for strings.
        maximum: the upper bound (``+inf``: none); ``None`` for strings.
        description: the meaning, from the YAML reference (no quotes: the generator refuses them).
        choices: the admissible strings of an enum, else ``()``.
    """

    name: str
    kind: str
    default: Any
    minimum: Optional[float]
    maximum: Optional[float]
    description: str
    choices: Tuple[str, ...] = ()


def reference_meanings(path: Path = REFERENCE) -> Dict[str, str]:
    """The comment of each parameter line of a YAML reference, ``[unit] range; meaning``.

    Args:
        path: the reference (``config/executor.yaml``); commented-out lines count.

    Returns:
        name -> comment, with quotes removed (``""`` becomes ``empty``).
    """
    out: Dict[str, str] = {}
    for raw in path.read_text(encoding="utf-8").splitlines():
        m = _LINE.match(raw)
        if m is not None and m["name"] not in out:
            out[m["name"]] = m["comment"].replace('""', "empty").replace('"', "").replace("'", "")
    return out


def _spec(decl: Param, meanings: Mapping[str, str]) -> TunableSpec:
    description = meanings.get(decl.name, decl.name)
    if decl.kind is str:
        return TunableSpec(decl.name, "str", decl.default, None, None, description,
                           tuple(str(c) for c in decl.choices or ()))
    default = decl.default if decl.default is not None else UNSET_DEFAULTS[decl.name]
    lo = -math.inf if decl.minimum is None else float(decl.minimum)
    hi = math.inf if decl.maximum is None else float(decl.maximum)
    return TunableSpec(decl.name, "double", float(default), lo, hi, description)


def tunable_specs(reference: Path = REFERENCE) -> Tuple[TunableSpec, ...]:
    """The dynamic_reconfigure declarations of :data:`TUNABLE`, from ``params.py`` and the YAML reference.

    Args:
        reference: the YAML reference the descriptions come from.

    Returns:
        One :class:`TunableSpec` per tunable, in the order of :data:`TUNABLE`.
    """
    decls = {d.name: d for d in EXECUTOR_CONTROL}
    meanings = reference_meanings(reference)
    return tuple(_spec(decls[n], meanings) for n in TUNABLE)


@dataclass(frozen=True)
class TuningContext:
    """What a change is checked against besides the parameters: the run in force.

    Attributes:
        gains: the gains ``(k, m)`` in force; ``None``: not chosen yet (no trajectory).
        v_r_max: the largest reference speed of the trajectory in force [m/s]; ``None``: none.
        zc_age_s: age of the newest ``zc`` sample [s]; ``None``: none received.
        bound_e0: closed loop with the bound (3.8) in force: the ``‖e(0)‖`` it restarts from
            after a change of the gains [m]; ``None``: no bound in force.
    """

    gains: Optional[Tuple[float, float]] = None
    v_r_max: Optional[float] = None
    zc_age_s: Optional[float] = None
    bound_e0: Optional[float] = None


@dataclass(frozen=True)
class TuningDecision:
    """The outcome of :func:`check_tuning`.

    Attributes:
        accepted: whether the change may be applied.
        reason: why it is refused, or what it changes.
        params: the parameters after the change (``None`` when refused). A changed ``k`` or
            ``m`` is fixed from then on; an unchanged one keeps its setting (``None``: tuned
            per trajectory by (2.18)).
        gains: the gains in force after the change (``None``: refused, or not chosen yet).
    """

    accepted: bool
    reason: str
    params: Optional[ExecutorParams] = None
    gains: Optional[Tuple[float, float]] = None


def values_in_force(executor: Any) -> Dict[str, Any]:
    """The tunable values an :class:`~trajectory_tracking.executor.Executor` uses now.

    The gains in force (tuned by (2.18) or set); not chosen yet (no trajectory): the setting,
    else :data:`UNSET_DEFAULTS`. What the live server publishes as its configuration, and what
    the bag replay compares a recorded configuration with.
    """
    p = executor.params
    out = {n: getattr(p, n) for n in TUNABLE}
    for g in ("k", "m"):
        used = getattr(executor, g)
        out[g] = float(used if used is not None else out[g] if out[g] is not None else UNSET_DEFAULTS[g])
    return out


def changes_from(config: Mapping[str, Any], in_force: Mapping[str, Any]) -> Dict[str, Any]:
    """The tunable values of ``config`` that differ from those ``in_force`` (name -> new value).

    A configuration equal to the values in force (a server's initial publication, its answer
    to a refused change) is no change: ``{}``.
    """
    return {n: config[n] for n in TUNABLE if n in config and config[n] != in_force.get(n)}


def _refuse(reason: str) -> TuningDecision:
    return TuningDecision(False, reason)


def _typed(name: str, value: Any, current: Any) -> Any:
    """``value`` as the type of the parameter, or ParameterError (never a conversion of a string)."""
    if isinstance(current, str) or name == "heading_source":
        if not isinstance(value, str):
            raise ParameterError(f"{name}: must be a string, got {value!r}")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{name}: must be a number, got {value!r}")
    if not math.isfinite(float(value)):
        raise ParameterError(f"{name}: must be finite, got {value!r}")
    return float(value)


def check_tuning(params: ExecutorParams, changes: Mapping[str, Any], ctx: TuningContext) -> TuningDecision:
    """Decide a live change of tunable parameters (refused: nothing changes).

    Checks, in order: every name is in :data:`TUNABLE` and of the right type; the changed
    parameters pass :meth:`ExecutorParams.validate` (ranges, ``pose_timeout_s > delay_s``,
    ``history_s > pose_timeout_s + 1/rate_hz``); a changed ``k`` or ``m`` keeps (2.18)
    ``m k ≤ min(v_max, ℓ w_max) − v_r_max`` for the trajectory in force (the other gain at its
    value in force) and, when the bound (3.8) is in force, a bound (3.8) for the new gains from
    ``ctx.bound_e0`` (a run never loses its bound to a change); ``two_points`` only while ``zc``
    samples younger than ``pose_timeout_s`` arrive (else every ``zb`` pose would wait for its
    ``zc``: zero velocity).

    Args:
        params: the parameters in force.
        changes: name -> new value (only the changed ones).
        ctx: the run in force.

    Returns:
        The decision; its reason names the parameter and the numbers.
    """
    if not changes:
        return TuningDecision(True, "no change", params, ctx.gains)
    for name in changes:
        if name not in TUNABLE:
            return _refuse(f"{name}: not tunable while running (tunable: {', '.join(TUNABLE)})")
    try:
        values = {n: _typed(n, v, getattr(params, n)) for n, v in changes.items()}
        new = replace(params, **values)
        new.validate()
    except ParameterError as exc:
        return _refuse(str(exc))
    gains = ctx.gains
    if gains is not None:
        k = float(values.get("k", gains[0]))
        m = float(values.get("m", gains[1]))
        if ("k" in values or "m" in values) and ctx.v_r_max is not None:
            lim = params.limits
            try:
                km = admissible_km(lim.v_max, lim.w_max, lim.l, ctx.v_r_max)  # (2.18)
            except TrackingError as exc:
                return _refuse(str(exc))
            if m * k > km * (1.0 + 1e-12):
                hint = f"k <= {km / m:.4g} 1/s at m = {m:g} m" if m > 0 else "m = 0"
                return _refuse(
                    f"{'k' if 'k' in values else 'm'}: (2.18) needs m k <= min(v_max, l w_max) - v_r_max ="
                    f" min({lim.v_max:g}, {lim.l:g} * {lim.w_max:g}) - {ctx.v_r_max:.4g} = {km:.4g} m/s for"
                    f" the trajectory in force; k = {k:g} 1/s, m = {m:g} m give m k = {m * k:.4g} m/s"
                    f" (admissible: {hint})")
        if ("k" in values or "m" in values) and ctx.bound_e0 is not None and ctx.v_r_max is not None:
            try:
                why = RobustBound(k=k, m=m, l=new.l_m, v_r_max=ctx.v_r_max, n_v_max=new.noise_v_max_mps,
                                  n_w_max=new.noise_w_max_radps,
                                  theta_e_max=heading_error_bound(new.delay_s, new.noise_w_max_radps)
                                  ).reason_for(ctx.bound_e0)  # (3.8)
            except TrackingError as exc:
                why = str(exc)
            if why is not None:
                return _refuse(f"{'k' if 'k' in values else 'm'}: the bound (3.8) in force would not exist"
                               f" for k = {k:g} 1/s, m = {m:g} m from ‖e(0)‖ = {ctx.bound_e0:.4g} m: {why}")
        gains = (k, m)
    if values.get("heading_source") == "two_points" and params.heading_source != "two_points":
        if ctx.zc_age_s is None or not ctx.zc_age_s <= new.pose_timeout_s:
            seen = "none received" if ctx.zc_age_s is None else f"the newest is {ctx.zc_age_s:.3g} s old"
            return _refuse(f"heading_source: two_points needs zc samples younger than pose_timeout_s ="
                           f" {new.pose_timeout_s:g} s ({seen}): every zb pose would wait for its zc")
    in_force = dict(zip(("k", "m"), ctx.gains)) if ctx.gains is not None else {}
    what = ", ".join(f"{n} {in_force.get(n, getattr(params, n))!r} -> {values[n]!r}"
                     for n in TUNABLE if n in values)
    return TuningDecision(True, what, new, gains)
