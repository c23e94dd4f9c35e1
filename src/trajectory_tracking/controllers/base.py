"""The controller interface: what every control law declares, and what its step receives.

A controller is one module of this package with one :class:`Controller` subclass, listed once in
:mod:`trajectory_tracking.controllers.registry`. It declares

- its parameters (:class:`Param`: unit, default, range), checked by :meth:`Controller.resolve`;
- its tuning from the robot's limits (:meth:`Controller.tune`), where it has one;
- what it measures (:class:`Measures`): the heading source it needs (the true heading, an
  estimate (3.6) from delayed positions, or its own noiseless model (4.1)), whether it feeds back
  the position at all, and whether it gets the state only at trigger instants;
- its step (:meth:`ControllerRun.step`): a reference sample and the estimate in, ``(v, w)`` out,
  vectorized over trials (arrays ``(T,)``; ``T = 1`` for one robot, 10,000 for a Monte Carlo run);
- its error bound where the theory gives one (:meth:`Controller.guarantee`).

The simulator (:func:`trajectory_tracking.simulation.simulate`) knows no controller by name: it
builds the estimate the controller's :class:`Measures` ask for, calls the step, clamps, integrates,
and asks the controller for its guarantee. The executor
(:class:`trajectory_tracking.executor_control.LiveStep`) calls the same step on its one robot
(``T = 1``), with its age-compensated estimate and, for a ``"model"`` heading, its own model's
heading (:attr:`Estimate.model_theta`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from trajectory_tracking import model
from trajectory_tracking.errors import ParameterError, require

__all__ = [
    "HEADINGS",
    "Controller",
    "ControllerRun",
    "Estimate",
    "Guarantee",
    "Measures",
    "Param",
    "Record",
    "RefSample",
    "RunSetup",
    "clamp_to_limits",
    "reference_posture",
]

FloatArray = np.ndarray

HEADINGS = ("true", "estimate", "model")
"""Heading sources a controller may need: the true heading, the estimate (3.6) from delayed
position samples (the true heading when the delay is 0), or the controller's own noiseless model
(4.1) (then it gets the measured pose only where :attr:`Measures.triggers` says so, or never)."""


@dataclass(frozen=True)
class Param:
    """One declared parameter of a controller.

    Attributes:
        name: snake_case name with its unit suffix where it has one (``look_ahead_s``).
        unit: the unit (``"s"``, ``"1/s"``, ``"-"``).
        default: the value used when neither the caller nor :meth:`Controller.tune` gives one.
        low: smallest allowed value.
        high: largest allowed value (``inf`` for none).
        doc: one line: what it is.
        low_open: ``low`` itself is not allowed (``> low``).
        integer: a whole number (a horizon in steps).
        own_arg: ``simulate`` takes it as its own keyword (``k``, ``m``, ``epsilon``, ``p``) and
            checks it there; it is declared here for its unit, default and range.
    """

    name: str
    unit: str
    default: float
    low: float
    high: float
    doc: str
    low_open: bool = False
    integer: bool = False
    own_arg: bool = False

    def check(self, value: Any) -> float:
        """The value as a float, or ParameterError naming the parameter and its range."""
        try:
            x = float(value)
        except (TypeError, ValueError):
            raise ParameterError(f"{self.name}: must be a number [{self.unit}], got {value!r}") from None
        lo_ok = x > self.low if self.low_open else x >= self.low
        rng = f"{'(' if self.low_open else '['}{self.low:g}, {self.high:g}]"
        require(math.isfinite(x) and lo_ok and x <= self.high, self.name,
                f"must be in {rng} {self.unit}, got {value!r}")
        require(not self.integer or x == int(x), self.name, f"must be a whole number, got {value!r}")
        return x


@dataclass(frozen=True)
class Measures:
    """What a controller needs to measure.

    Attributes:
        heading: one of :data:`HEADINGS`.
        position: it feeds back the measured position (False: open loop).
        triggers: it gets the measured state only at its own trigger instants (Chapter 4).
    """

    heading: str
    position: bool = True
    triggers: bool = False

    def __post_init__(self) -> None:
        """Validate ``heading``."""
        require(self.heading in HEADINGS, "heading",
                f"must be one of {', '.join(HEADINGS)}, got {self.heading!r}")


@dataclass
class RunSetup:
    """What a controller's run knows about the simulation it is in (one per :func:`simulate` call).

    Attributes:
        ref: the sampled reference (:class:`trajectory_tracking.sim_reference.Reference`).
        l: base-point offset ℓ [m].
        k: gain k [1/s] of (2.8).
        m: saturation radius m [m] of (2.8).
        h: step [s].
        trials: trials per group.
        group: ``(T,)`` group index per trial.
        delays: heading delay per group [steps].
        noises: the noise model per group.
        n_v_bar: per group, the noise bound on ``v`` [m/s] (filled before the loop, updated after).
        n_w_bar: per group, on ``w`` [rad/s].
        v_r_max: largest reference speed [m/s].
        th0: the start heading [rad].
        limits: the robot's limits, or None.
        params: the controller's resolved parameters (:meth:`Controller.resolve`).
        epsilon: target radius ε [m] (intermittent).
        p: margin p (intermittent).
        noise_given: the noise came as explicit sequences (the bounds are the executed ones).
        per_trial_e0: the trials start from their own offsets (each its own ‖e(0)‖).
        request_delays: per group, the age [steps] of a triggered controller's requested
            measurement when applied (empty: none).
    """

    ref: Any
    l: float  # noqa: E741
    k: float
    m: float
    h: float
    trials: int
    group: FloatArray
    delays: List[int]
    noises: List[Any]
    n_v_bar: List[float]
    n_w_bar: List[float]
    v_r_max: float
    th0: float
    limits: Optional[model.RobotLimits] = None
    params: Dict[str, float] = field(default_factory=dict)
    epsilon: Optional[float] = None
    p: Optional[float] = None
    noise_given: bool = False
    per_trial_e0: bool = False
    request_delays: List[int] = field(default_factory=list)

    @property
    def T(self) -> int:
        """Number of rows (all groups)."""
        return len(self.group)

    @property
    def S(self) -> int:
        """Number of steps."""
        return len(self.ref.t)

    @property
    def G(self) -> int:
        """Number of groups."""
        return len(self.delays)


@dataclass
class RefSample:
    """The reference at step ``s``, with the whole sampled reference for look-ahead and horizons.

    Attributes:
        s: step index.
        t: time [s].
        zr: ``z_r(t)`` [m], ``(2,)``.
        zr_dot: ``ż_r(t)`` [m/s], ``(2,)``.
        ref: the whole :class:`~trajectory_tracking.sim_reference.Reference`.
    """

    s: int
    t: float
    zr: FloatArray
    zr_dot: FloatArray
    ref: Any


@dataclass
class Estimate:
    """What the controller is given at one step, per trial (arrays ``(T,)``).

    Attributes:
        xb: measured base point x [m] (the last received one when the pose was dropped).
        yb: measured base point y [m].
        ex: error ``x_r − x_b`` [m] from the measured base point.
        ey: error ``y_r − y_b`` [m].
        theta: the heading of the controller's heading source [rad] (for ``"model"`` controllers
            the measured heading, to be used at their triggers only).
        received: ``(T,)`` bool, a fresh pose arrived at this step (None: every trial got one).
        model_theta: the heading of the engine's own noiseless model (4.1), when the engine keeps
            one (the executor: its prediction from the commands it sent, exact arcs of (2.1));
            a ``"model"`` controller then uses it instead of integrating its own. None (the
            simulator): the controller integrates its model in :meth:`ControllerRun.advance`.
        e_norm: ``‖(ex, ey)‖`` [m] (``np.hypot(ex, ey)``) when the engine has computed it, else None.
    """

    xb: FloatArray
    yb: FloatArray
    ex: FloatArray
    ey: FloatArray
    theta: FloatArray
    received: Optional[FloatArray] = None
    model_theta: Optional[FloatArray] = None
    e_norm: Optional[FloatArray] = None


@dataclass
class Record:
    """The run's arrays after the loop, ``(T, S)`` (what :meth:`Controller.guarantee` reads)."""

    e_norm: FloatArray
    v: FloatArray
    w: FloatArray
    trigger: FloatArray


@dataclass
class Guarantee:
    """A controller's guarantees for one run (defaults: none).

    Attributes:
        bound: ``(T, S)`` error bound [m] or None (see ``SimResult.bound``).
        bound_valid: ``(T,)`` bool.
        bound_exact: ``(T,)`` bool, the rows whose bound is the exact (2.10).
        bound_kind: the kinds joined by ``/``.
        group_kinds: per group, its kind (``""``: none).
        reasons: per group, why there is no bound (``""`` when there is).
        v_bound: ``(T, S)`` bound on ``|v|`` [m/s] or None.
        w_bound: ``(T, S)`` bound on ``|w|`` [rad/s] or None.
        plans: the trigger plans (intermittent) or None.
        extra: controller-specific extras.
    """

    bound: Optional[FloatArray]
    bound_valid: FloatArray
    bound_exact: FloatArray
    bound_kind: str = ""
    group_kinds: Optional[List[str]] = None
    reasons: List[str] = field(default_factory=list)
    v_bound: Optional[FloatArray] = None
    w_bound: Optional[FloatArray] = None
    plans: Optional[Dict[str, FloatArray]] = None
    extra: Dict[str, Any] = field(default_factory=dict)


class ControllerRun:
    """One run of a controller over ``T`` trials: its state between steps.

    Attributes:
        theta_hat: the heading the last step used [rad], ``(T,)``, recorded by the simulator
            unless the controller uses the true heading.
    """

    theta_hat: Optional[FloatArray] = None

    def step(self, ref: RefSample, est: Estimate) -> Tuple[FloatArray, FloatArray]:
        """The command ``(v, w)`` [m/s, rad/s], each ``(T,)``, at one step."""
        raise NotImplementedError

    def advance(self, v: FloatArray, w: FloatArray) -> None:
        """The command as applied over the step (after the clamp): update the internal state."""

    def triggers(self) -> Optional[FloatArray]:
        """``(T,)`` bool, the trials that got the state at the last step (None: no triggers)."""
        return None


class Controller:
    """A control law as the simulator and the executor use it. Subclass per module.

    Attributes:
        name: the registry's name.
        title: a few words for tables.
        parameters: the declared parameters.
        measures: what it needs to measure.
        bound_name: the equation of its error bound (``""``: none).
        velocity_bound_name: the equation bounding its commands (``""``: none).
        a_priori_v: ``"feedback"`` (``|v| ≤ v_r,max + k m`` (2.15), any heading), ``"reference"``
            (``|v| ≤ v_r,max``, open loop) or ``"limits"`` (``|v| ≤ v_max``: it clamps itself):
            the bound command-relative noise gets (3.1).
        needs_limits: it clamps its own commands to the robot's limits, so it needs them.
        baseline: a baseline from the literature, not one of the thesis' controllers.
    """

    name = ""
    title = ""
    parameters: Tuple[Param, ...] = ()
    measures = Measures(heading="true")
    bound_name = ""
    velocity_bound_name = ""
    a_priori_v = "feedback"
    needs_limits = False
    baseline = False

    def check(self, setup: RunSetup) -> None:
        """Controller-specific checks of the run's conditions (ParameterError)."""

    def tune(self, limits: model.RobotLimits, v_r_max: float, v_r_mean: float) -> Dict[str, float]:
        """Parameters tuned from the robot's limits (the thesis' laws: ``k``, ``m`` of (2.18)).

        Args:
            limits: the robot's limits.
            v_r_max: the reference's largest speed [m/s].
            v_r_mean: its mean speed [m/s].

        Returns:
            name -> value for the parameters it tunes (``k``, ``m`` included); empty: none.
        """
        return {}

    def resolve(self, given: Optional[Mapping[str, Any]]) -> Dict[str, float]:
        """The declared parameters (but ``own_arg`` ones): ``given`` where set, else the defaults; checked."""
        given = dict(given or {})
        names = {p.name for p in self.parameters if not p.own_arg}
        own = sorted(set(given) & {p.name for p in self.parameters if p.own_arg})
        require(not own, "controller_params", f"give {', '.join(own)} as simulate's own argument")
        extra = sorted(set(given) - names)
        require(not extra, "controller_params",
                f"{self.name} has no parameter {', '.join(extra)}"
                f" (it has: {', '.join(sorted(names)) or 'none'})")
        return {p.name: p.check(given.get(p.name, p.default)) for p in self.parameters if not p.own_arg}

    def command_bound(self, v_r_max: float, k: float, m: float, limits: Optional[model.RobotLimits]) -> float:
        """A priori bound on ``|v|`` [m/s] for command-relative noise (see :attr:`a_priori_v`)."""
        if self.a_priori_v == "reference":
            return v_r_max
        if self.a_priori_v == "limits" and limits is not None:
            return float(limits.v_max)
        return v_r_max + k * m  # (2.15) with ‖K‖ ≤ k m, any θ̂

    def start(self, setup: RunSetup) -> ControllerRun:
        """A fresh run over ``setup.T`` trials."""
        raise NotImplementedError

    def triggered_command(self, theta_hat: Any, l: float, zr_dot: Any, u: Any) -> Tuple[Any, Any]:  # noqa: E741
        """A triggered controller's command between its triggers (``measures.triggers``).

        The simulator's step applies it on its grid of triggers; the executor, whose triggers are
        requested measurements in continuous time, plans ``u`` with the same policy and calls it.

        Args:
            theta_hat: the model's heading θ̂ [rad] (4.1).
            l: base-point offset ℓ [m].
            zr_dot: ``ż_r`` [m/s], ``(2,)``.
            u: the input planned at the last trigger [m/s], ``(2,)`` (4.7).
        """
        raise NotImplementedError(f"{self.name} is not a triggered controller")

    def guarantee(self, setup: RunSetup, rec: Record, run: ControllerRun) -> Guarantee:
        """The error and velocity bounds of the run (default: none, with the reason)."""
        T = setup.T
        return Guarantee(bound=None, bound_valid=np.zeros(T, dtype=bool), bound_exact=np.zeros(T, dtype=bool),
                         reasons=[f"{self.title}: no guarantee"] * setup.G)


# ----------------------------------------------------------------------------------------------
# helpers shared by the baselines
# ----------------------------------------------------------------------------------------------
def clamp_to_limits(v: FloatArray, w: FloatArray, limits: model.RobotLimits) -> Tuple[FloatArray, FloatArray]:
    """``(v, w)`` clipped to ``|v| ≤ v_max``, ``|w| ≤ w_max`` (each on its own, as the robot does)."""
    vc, wc = model.clamp_command(v, w, limits)
    return np.asarray(vc, dtype=float), np.asarray(wc, dtype=float)


@dataclass(frozen=True)
class ReferencePosture:
    """The centroid posture that keeps the base point on ``z_r`` (feed-forward of the baselines).

    Attributes:
        x: centroid x [m], ``(S,)``.
        y: centroid y [m], ``(S,)``.
        theta: heading θ_r [rad], ``(S,)`` (unwrapped).
        v: feed-forward ``v_r`` [m/s], ``(S,)``.
        w: feed-forward ``w_r`` [rad/s], ``(S,)``.
    """

    x: FloatArray
    y: FloatArray
    theta: FloatArray
    v: FloatArray
    w: FloatArray


def reference_posture(ref: Any, l: float, th0: float) -> ReferencePosture:  # noqa: E741
    """The posture of a robot that tracks ``z_r`` exactly with its base point, from heading ``th0``.

    ``[v_r, w_r]ᵀ = J(θ_r)⁻¹ ż_r`` (the input map of (2.7) without feedback, (2.6)),
    ``θ_r[t+1] = θ_r[t] + h w_r[t]`` and the centroid ``z_r − ℓ (cos θ_r, sin θ_r)`` (2.2): the
    noiseless open-loop robot. A posture controller (Kanayama, pure pursuit, MPC) tracking it with
    the centroid keeps the base point on ``z_r``, so every controller is judged by the same ``‖e‖``.

    Args:
        ref: the sampled reference (``zr``, ``zr_dot``, ``h``).
        l: base-point offset ℓ [m].
        th0: the heading at ``t = 0`` [rad].

    Returns:
        The :class:`ReferencePosture`.
    """
    S = len(ref.t)
    th = np.empty(S)
    v = np.empty(S)
    w = np.empty(S)
    a = float(th0)
    for s in range(S):
        th[s] = a
        c, sn = math.cos(a), math.sin(a)
        v[s] = c * ref.zr_dot[s, 0] + sn * ref.zr_dot[s, 1]
        w[s] = (c * ref.zr_dot[s, 1] - sn * ref.zr_dot[s, 0]) / l
        a = a + ref.h * w[s]
    return ReferencePosture(x=ref.zr[:, 0] - l * np.cos(th), y=ref.zr[:, 1] - l * np.sin(th), theta=th,
                            v=v, w=w)


def group_values(values: Sequence[Any], group: FloatArray) -> FloatArray:
    """Per trial, the value of its group."""
    return np.asarray(values)[group]
