"""Offline simulator of the thesis' experiments, vectorized over Monte Carlo trials.

One call of :func:`simulate` runs ``trials`` independent noisy copies of the robot (and, when
``noise``/``delay`` are given as sequences, one group of ``trials`` per entry: Experiment 4's
four levels in a single call). Arrays are shaped ``(trials, steps, ...)``; the only Python loop
is over the time steps, each doing a handful of numpy operations over all trials.

Time discretisation (thesis, "The experiments"): the reference is sampled at step ``h`` (its own
sample period, or ``dt`` after resampling), the reference velocity is the forward difference
``ż_r[t] = (z_r[t+1] − z_r[t]) / h`` (zero at the last sample, :meth:`Trajectory.velocity`) and the controller
at step ``t`` uses reference sample ``t``. Integrators of the robot (2.1) with the command (and
the noise) held over the step:

- ``"euler_base"``: the thesis' own update (its MATLAB code): ``x[t+1] = x[t] + h f(x[t], u[t])``
  on the base-point state ``[z_b, θ]``, ``z_b[t+1] = z_b[t] + h J(θ[t]) u[t]`` (2.3),
  ``θ[t+1] = θ[t] + h w[t]``, the centroid following as ``z_b − ℓ (cos θ, sin θ)`` (2.2). The
  discrete error then obeys ``e[t+1] = e[t] − h K(e[t])`` exactly under (2.7), so the linear
  phase of (2.10) is reproduced to float rounding. Run against the thesis' code with its noise
  sequences, Experiment 4 agrees to 1e-12 m and Experiment 6 has the same trigger instants;
- ``"euler"``: the same Euler step on the centroid state ``[x, y, θ]`` of the written model
  (2.1): the centroid moves along its chord ``h v (cos θ, sin θ)``, so the base point gets an
  extra ``ℓ (e^{i h w} − 1 − i h w)`` per step (``≤ ℓ (h w)²/2``) against the thesis' update.
  It is not the thesis' code: Experiment 4 differs from it by up to 0.8 m (level 4, where
  ``h w`` is large) and Experiment 6's trigger instants shift in some seeds. Kept because under
  it the centroid chord has exactly the direction ``θ[j]``, so (3.3) holds as stated;
- ``"rk4"``: classical Runge-Kutta 4 on (2.1) with the command held over the step (the closest
  of the three to the continuous-time robot with a zero-order-hold command).

``simulate``'s default stays ``"euler"`` (it is the package's general simulator, whose callers,
tests and allowance are stated for it); :mod:`trajectory_tracking.experiments` reproduces the
thesis and passes ``"euler_base"`` explicitly.

Controllers come from the registry (:mod:`trajectory_tracking.controllers.registry`); the
simulator knows none by name. Each step it builds the estimate the controller's ``measures`` ask
for (:mod:`trajectory_tracking.sim_measure`: the true heading, the estimate (3.6) from delayed
samples, or the pose for a controller with its own model (4.1)), calls its vectorized step,
clamps (``clamp``), integrates, and after the loop asks the controller for its guarantee
(:mod:`trajectory_tracking.sim_setup` resolves the run, :mod:`trajectory_tracking.sim_loop` steps
it, :func:`simulate` assembles the result). The thesis' controllers:

- ``"open_loop"``: ``[v, w] = J(θ̂)⁻¹ ż_r`` with ``θ̂`` from an internal noiseless model started at
  the true start pose (no feedback);
- ``"continuous"``: (2.7) with the exact state;
- ``"robust"``: (3.2) with the heading estimate (3.6) from centroid samples delayed by ``δ``;
- ``"intermittent"``: (4.6)/(4.7) with the communication policy of Chapter 4 (exact state at
  the trigger instants, the noiseless model (4.1) in between);

and the baselines ``"kanayama"``, ``"pure_pursuit"`` and ``"mpc"`` (they clamp to the robot's
limits themselves, so they need ``limits``). ``pose_drop`` drops each pose with a probability:
the controller then holds the last received base point and dead-reckons its heading.

Readings taken (the thesis is silent on them):

- robust (3.2): the error ``e = z_r − z_b`` uses the current base point (as in the proof of (3.8)).
  With no delay (``d = 0``) the controller uses the true heading ``θ[t]``, as the thesis' code
  does (``θ_e = 0``, and the (3.8) bound gets ``max |θ_e| = 0``). A delay ``d = δ / h ≥ 1``
  [steps] acts on the heading, with the reading of
  :class:`trajectory_tracking.robust.HeadingEstimator`: at step ``t`` the newest position sample is
  ``p[t − d]``, the pair ``(p[t−d−1], p[t−d])`` of *centroid* samples gives
  ``θ[t−d−1] = atan2(Δy / v, Δx / v)`` with the commanded ``v`` (the thesis' MATLAB;
  :func:`~trajectory_tracking.robust.estimate_heading` with ``l = 0``), and the commanded turn
  ``h Σ_{i=t−d−1}^{t−1} w[i]`` is added (3.6). The window is ``(d + 1) h``, so (3.3) reads
  ``|θ_e| ≤ (d + 1) h n̄_w``, which is what the (3.8) bound is given (for ``d ≥ 1``). Before a
  pair exists (the first
  ``d + 1`` steps: "before δ has elapsed") and where the direction is undefined (``v = 0``), the
  estimate is the initial measurement ``θ(0)`` dead-reckoned with the commanded ``w``. With the
  ``euler`` integrator the centroid chord has exactly the direction ``θ[j]``, so ``θ_e`` is exactly
  ``h Σ n_w`` over the window.
- intermittent: the trigger ``t_{k+1}`` is rounded *down* to a sample (at least one step after
  ``t_k``), so the bound (4.14) of the current interval covers every sample; ``u`` of (4.7) is
  applied on ``[t_k, t_f]`` with the last step weighted by the fraction of it before ``t_f``.
- command-relative noise: the a priori command bounds are ``|v| ≤ v_r,max + k m`` and
  ``|w| ≤ (v_r,max + k m) / ℓ`` (``‖ż_r + K(e)‖ ≤ v_r + k m`` for any ``θ̂``, cf. (2.15)), which
  give the ``n̄_v, n̄_w`` passed to the guarantees.

Guarantees in discrete time. The thesis' error results are continuous-time statements; the
simulated error is that of a discrete scheme, so the simulator states how it compares them:

- exact solution: for ``continuous`` without noise, (2.10) is the *exact* error of the
  continuous-time closed loop (2.9), not an upper bound. The discrete error deviates from it
  to first order in ``h`` (either side), so it is compared by its deviation
  ``max |‖e‖ − (2.10)|`` (:meth:`SimResult.exact_deviation`), never counted as violations;
- upper bounds ((3.8), ``e_upper`` (4.14)): a sample violates the bound when
  ``‖e‖ > bound + allowance`` (:meth:`SimResult.bound_violations`), where the *discretisation
  allowance* (:attr:`SimResult.discretisation_allowance`, :func:`discretisation_allowance`) is
  the accumulated bound on the integrator's base-point remainder: with the forward-difference
  reference the discrete error obeys ``e[t+1] = e[t] + h ė[t] − r[t]``, ``ė`` the right side of
  (3.9) at the sample, ``r[t]`` the difference between the integrator's base-point step and the
  Euler step ``h J(θ) [v, w]ᵀ`` of (2.3) (executed ``v, w``). ``‖r‖ ≤ ℓ (h w)² / 2`` for
  ``euler``, ``0`` for ``euler_base`` and ``ℓ (h w)² / 2 + |v w| h² / 2 + |v| w⁴ h⁵ / 2880`` for
  ``rk4`` (arc vs chord, plus Simpson's rule). The allowance sums these from ``t = 0`` (from the
  last trigger for the intermittent controller, whose bound restarts at the measured
  ``‖e(t_k)‖``); it credits none of the closed loop's contraction, so it is conservative. It
  does not cover the Euler step of (3.9) itself (``O(h²)`` per step), which the guarantees
  tests find well inside the bounds' margins;
- velocity bounds ((2.15), (4.25)) are algebraic in the sampled ``‖e‖`` and ``p_k``: they hold
  at every sample, with no allowance.
"""

from __future__ import annotations

from typing import Any, Callable, Dict, Optional, Sequence, Tuple, Union

import numpy as np

from trajectory_tracking import control, model
from trajectory_tracking.burger_model import BurgerModelParams
from trajectory_tracking.controllers import registry
from trajectory_tracking.controllers.base import Controller, ControllerRun, Record, RunSetup
from trajectory_tracking.errors import require
from trajectory_tracking.noise import NO_NOISE, NoiseModel
from trajectory_tracking.sim_burger import ROBOT_MODELS, BurgerDrive
from trajectory_tracking.sim_burger import SUBSTEP_S as BURGER_SUBSTEP_S
from trajectory_tracking.sim_integrators import (
    ALLOWANCE_FORMULA,
    INTEGRATOR_NAMES,
    INTEGRATORS,
    discretisation_allowance,
    integrate_step,
    step_remainder_bound,
)
from trajectory_tracking.sim_loop import Sensors, make_sensors, run_steps
from trajectory_tracking.sim_measure import HEADING_SOURCES, History
from trajectory_tracking.sim_reference import UNIFORM_TOL, Reference, make_reference, reference_heading
from trajectory_tracking.sim_result import BOUND_TOL, SimResult
from trajectory_tracking.sim_setup import (
    Groups,
    draw_noise,
    is_count,
    resolve_groups,
    start_pose,
    start_state,
)
from trajectory_tracking.trial_streams import TrialStreams

__all__ = [
    "ALLOWANCE_FORMULA",
    "BOUND_TOL",
    "CONTROLLERS",
    "HEADING_SOURCES",
    "INTEGRATORS",
    "INTEGRATOR_NAMES",
    "UNIFORM_TOL",
    "Reference",
    "SimResult",
    "discretisation_allowance",
    "make_reference",
    "reference_heading",
    "simulate",
    "step_remainder_bound",
]

CONTROLLERS = registry.NAMES
"""Controller names accepted by :func:`simulate` (the registry's)."""

_step = integrate_step  # the integrator step under its former name (tests use it)

FloatArray = np.ndarray

# ----------------------------------------------------------------------------------------------
# the simulator
# ----------------------------------------------------------------------------------------------
def simulate(
    traj: Any,
    controller: str = "continuous",
    *,
    l: float,  # noqa: E741
    k: float = 1.0,
    m: float = 1.0,
    dt: Optional[float] = None,
    start: Optional[Sequence[float]] = None,
    start_base: Optional[Sequence[float]] = None,
    noise: Union[NoiseModel, Sequence[NoiseModel]] = NO_NOISE,
    delay_steps: Union[int, Sequence[int], None] = None,
    delay_s: Union[float, Sequence[float], None] = None,
    epsilon: Optional[float] = None,
    p: Optional[float] = None,
    trials: int = 1,
    seed: Optional[int] = None,
    integrator: str = "euler",
    limits: Optional[Tuple[float, float]] = None,
    group_labels: Optional[Sequence[str]] = None,
    noise_bounds: str = "a_priori",
    clamp: bool = False,
    progress: Optional[Callable[[int], None]] = None,
    heading_source: str = "centroid",
    start_offsets: Optional[FloatArray] = None,
    noise_sequences: Optional[Tuple[FloatArray, FloatArray, FloatArray, FloatArray]] = None,
    controller_params: Optional[Dict[str, float]] = None,
    pose_estimator: Optional[str] = None,
    pose_estimator_params: Optional[Dict[str, float]] = None,
    pose_noise: Tuple[float, float] = (0.0, 0.0),
    pose_drop: Union[float, Sequence[float]] = 0.0,
    request_delay_s: Union[float, Sequence[float]] = 0.0,
    compensate_pose_age: bool = True,
    streams: Optional[TrialStreams] = None,
    robot_model: str = "kinematic",
    burger_params: Optional[BurgerModelParams] = None,
    burger_substep_s: float = BURGER_SUBSTEP_S,
) -> SimResult:
    """Simulate ``trials`` runs of a controller on a trajectory (vectorized over trials).

    ``noise`` and the delay may be sequences of equal length ``G`` (levels); then ``G`` groups of
    ``trials`` trials each are simulated together (``G × trials`` rows).

    Args:
        traj: the reference (:class:`trajectory_tracking.trajectory.Trajectory`) or a
            :class:`Reference`.
        controller: a registered name (:data:`CONTROLLERS`).
        l: base-point offset ℓ [m], ``> 0`` (2.2).
        k: gain [1/s], ``> 0`` (2.8).
        m: saturation radius [m], ``>= 0`` (2.8).
        dt: step [s]; ``None``: the trajectory's sample period.
        start: centroid pose ``(x_c, y_c, θ)`` at ``t = 0`` [m, m, rad]; default: base point on
            ``z_r(0)`` and ``θ`` along the reference direction.
        start_base: alternatively the base-point pose ``(x_b, y_b, θ)``.
        noise: a :class:`~trajectory_tracking.noise.NoiseModel` or one per group.
        delay_steps: heading delay ``δ`` [steps] (robust controller), or one per group.
        delay_s: the delay in seconds instead (rounded to steps).
        epsilon: target radius ε [m] (intermittent).
        p: margin ``p ∈ [0, 1)`` added to ``p_min`` (intermittent, (4.16)).
        trials: trials per group.
        seed: seed of the :class:`numpy.random.Generator`.
        integrator: one of :data:`INTEGRATORS`.
        limits: robot limits ``(v_max, w_max)`` [m/s, rad/s] for the summary (clipped only with
            ``clamp``).
        group_labels: a label per group.
        noise_bounds: for command-relative noise, which ``n̄_v, n̄_w`` the guarantees get:
            ``"a_priori"`` (from ``|v| ≤ v_r,max + k m``, ``|w| ≤ (v_r,max + k m) / ℓ``, known
            before the run) or ``"observed"`` (``a`` and ``b`` times the largest commanded
            ``|v|``, ``|w|`` of the group: every trial's noise satisfies (3.1) with them, so
            Lemma 6 applies to it, but they are known only after the run). Absolute and
            reference-relative noise have exact a priori bounds either way.
        clamp: saturate the commands to ``limits`` (:func:`trajectory_tracking.model.clamp_command`)
            as a real robot does; the guarantees assume unclipped commands, so trials whose
            commands were clipped get no error bound (the reason says so).
        progress: called with the number of steps done after each step (e.g. a progress bar).
        heading_source: robust controller: which positions (3.6) differences: ``"centroid"``
            (the thesis' MATLAB, a rigid body on the centroid) or ``"base"`` (base-point samples,
            direction corrected by the commanded ``atan2(ℓ w, v)``, see
            :func:`~trajectory_tracking.robust.estimate_heading`; exact without noise under
            ``euler_base``, but the noise then also tilts the chord, beyond (3.3)), or
            ``"centroid_euler"`` (the thesis' Experiment 3 code: a centroid integrated on its own
            with the Euler step of (2.1) from the same θ and executed velocities, whose chord has
            the direction ``θ[j]`` exactly). Without delay the controller uses the true θ.
        start_offsets: ``(G × trials, 2)`` [m], a displacement of each trial's base point from
            the start (heading unchanged), e.g. a random initial error; each trial's (3.8)
            bound starts from its own ``‖e(0)‖``.
        noise_sequences: explicit noise instead of drawing it from ``noise``:
            ``(n_v_add, n_w_add, n_v_mul, n_w_mul)``, each ``(G × trials, steps)``; the robot
            executes ``v + n_v_add + n_v_mul v`` and ``w + n_w_add + n_w_mul w`` (e.g. another
            program's noise, or a biased noise). The guarantees then get the largest executed
            ``|n_v|``, ``|n_w|`` of each group as ``n̄_v``, ``n̄_w`` (known only after the run).
        controller_params: the controller's declared parameters (``Controller.parameters``)
            other than ``k``, ``m``, ``epsilon``, ``p`` (this function's own); unset ones take
            their defaults.
        pose_estimator: a registered estimator (:mod:`trajectory_tracking.estimators.registry`),
            or None (the default: the heading source the controller's ``measures`` ask for, as
            above). With one, the whole pose is measured ``delay`` late and dropped with
            ``pose_drop``, and the controller is given the estimator's pose
            (:class:`~trajectory_tracking.sim_estimator.EstimatorFeed`); ``extra`` gets
            ``theta_est`` ``(T, S)`` [rad], ``theta_est_var`` (NaN without a covariance),
            ``est_position_error`` [m] and ``estimator_counters``.
        pose_estimator_params: its declared parameters (unset: defaults; an EKF's
            ``noise_step_s`` defaults to the step).
        pose_noise: with ``pose_estimator``, the motion capture's Gaussian noise
            ``(σ_position [m], σ_yaw [rad])`` on each frame (its own generator).
        pose_drop: probability [-] in ``[0, 1)`` that a pose is lost, or one per group: the
            controller holds the last received base point and dead-reckons that pose's heading
            with the commanded ``w`` (an intermittent trigger is retried at the next step). The
            first pose always arrives. Drawn from its own generator (the noise stays the same).
        request_delay_s: a triggered controller's measurement delay [s] (rounded to steps), or
            one per group: the pose applied at a trigger step was measured that many steps
            before (:func:`~trajectory_tracking.sim_measure.delayed_pose`); the controller knows
            the delay (``RunSetup.request_delays``). Other controllers ignore it.
        compensate_pose_age: ``True``: the controller is told each late pose's age and propagates
            it to the step it is applied at; ``False``: told nothing, it uses the pose as measured,
            as if taken then (Chapter 4's reading of a late measurement; the executor's
            parameter of the same name).
        streams: per-trial random streams (:class:`~trajectory_tracking.trial_streams.TrialStreams`)
            instead of ``seed``'s generator for the noise and the drops: trial ``j`` of each group
            draws what trial ``streams.first + j`` of a longer run draws (chunked Monte Carlo).
        robot_model: ``"kinematic"`` (the unicycle (2.1)) or ``"burger"``: robot_sim's calibrated
            Burger (:mod:`trajectory_tracking.sim_burger`), with no error bound; ``n_v``, ``n_w``
            then record the executed minus the commanded velocities.
        burger_params: its parameters; None: ``config/burger_model.yaml``'s.
        burger_substep_s: its longest sub-step [s] (default: robot_sim's integration period).

    Returns:
        The :class:`SimResult`.

    Raises:
        ParameterError: a bad parameter (named in the message).
    """
    ctl = registry.get(controller)
    require(integrator in INTEGRATORS, "--integrator",
            f"must be one of {', '.join(INTEGRATORS)}, got {integrator!r}")
    model.check_l(l)
    control.check_gains(k, m)
    require(is_count(trials) and trials >= 1, "--trials", f"must be an integer >= 1, got {trials!r}")
    trials = int(trials)
    ref = traj if isinstance(traj, Reference) else make_reference(traj, dt)
    h = ref.h
    S = len(ref.t)
    groups = resolve_groups(noise, delay_steps, delay_s, pose_drop, request_delay_s, group_labels, h)
    G = groups.G
    T = G * trials
    group = np.repeat(np.arange(G), trials)
    setup = RunSetup(ref=ref, l=l, k=k, m=m, h=h, trials=trials, group=group, delays=groups.delays,
                     noises=groups.noises, n_v_bar=[], n_w_bar=[], v_r_max=float(ref.v_r.max()), th0=0.0,
                     epsilon=epsilon, p=p, noise_given=noise_sequences is not None,
                     per_trial_e0=start_offsets is not None, params=ctl.resolve(controller_params),
                     request_delays=groups.req_delays if compensate_pose_age else [0] * G)
    ctl.check(setup)
    require(heading_source in HEADING_SOURCES, "heading_source",
            f"must be one of {', '.join(HEADING_SOURCES)}, got {heading_source!r}")
    require(noise_bounds in ("a_priori", "observed"), "noise_bounds",
            f"must be 'a_priori' or 'observed', got {noise_bounds!r}")
    if limits is not None:
        require(limits[0] > 0 and limits[1] > 0, "--v-max/--w-max", f"must be > 0, got {limits!r}")
    require(not clamp or limits is not None, "clamp", "needs limits")
    require(not ctl.needs_limits or limits is not None, "limits",
            f"the {controller} controller clamps to the robot's limits: give limits=(v_max, w_max)")
    require(robot_model in ROBOT_MODELS, "--model",
            f"must be one of {', '.join(ROBOT_MODELS)}, got {robot_model!r}")
    robot = None
    if limits is not None:
        setup.limits = model.RobotLimits(v_max=float(limits[0]), w_max=float(limits[1]), l=l)
        robot = setup.limits if clamp else None

    # the noise, drawn up front per trial and stored time-major (S, T) like every buffer of the
    # loop, so that each step reads and writes contiguous rows; a priori |v| bound, any θ̂ (cf. (2.15))
    draw = draw_noise(setup, np.random.default_rng(seed), streams, noise_sequences,
                      ctl.command_bound(setup.v_r_max, k, m, setup.limits), S)
    x0, y0, th0 = start_pose(ref, l, start, start_base)
    setup.th0 = th0
    xc, yc, th = start_state(x0, y0, th0, T, start_offsets)
    hist = History(S, T, record_heading=ctl.measures.heading != "true")
    run = ctl.start(setup)
    sensors = make_sensors(ctl.measures, groups, group, S, h, l, th0, heading_source, seed, streams,
                           np.column_stack((xc, yc, th)), np.asarray(setup.n_v_bar),
                           np.asarray(setup.n_w_bar), pose_estimator, pose_estimator_params, pose_noise)
    drive = BurgerDrive(T, h, burger_params, burger_substep_s) if robot_model == "burger" else None
    clipped, t_ctl = run_steps(ref, run, hist, sensors, draw, (xc, yc, th), l, integrator, robot, drive,
                               progress)
    params = {"l": l, "k": k, "m": m, "h": h, "trials": trials, "seed": seed, "epsilon": epsilon, "p": p,
              "start": (x0, y0, th0), "noise": [nz.describe() for nz in groups.noises],
              "noise_bounds": noise_bounds, "heading_source": heading_source, "robot_model": robot_model,
              "controller_params": dict(setup.params)}
    return _result(ctl, run, setup, groups, hist, clipped, t_ctl, sensors, drive is not None,
                   controller=controller, integrator=integrator, given_noise=noise_sequences is not None,
                   noise_bounds=noise_bounds, limits=limits, params=params)


def _result(ctl: Controller, run: ControllerRun, setup: RunSetup, groups: Groups, hist: History,
            clipped: FloatArray, t_ctl: float, sensors: Sensors, burger: bool, *, controller: str,
            integrator: str, given_noise: bool, noise_bounds: str, limits: Optional[Tuple[float, float]],
            params: Dict[str, Any]) -> SimResult:
    """The :class:`SimResult` of a run: its guarantees, their validity and the extras."""
    ref, group, h, l = setup.ref, setup.group, setup.h, setup.l  # noqa: E741
    S, T = hist.e.shape
    G = groups.G
    n_v_bar, n_w_bar = setup.n_v_bar, setup.n_w_bar
    # back to (T, S, ...) (views of the time-major buffers)
    zb_h, zc_h = hist.zb.transpose(1, 0, 2), hist.zc.transpose(1, 0, 2)
    th_h, v_h, w_h, nv_h, nw_h, e_h, trig = (a.T for a in (hist.th, hist.v, hist.w, hist.nv, hist.nw, hist.e,
                                                             hist.trig))
    thh_h = None if hist.thh is None else hist.thh.T
    clipped_s = clipped.T

    # --- guarantees ------------------------------------------------------------------------
    if given_noise:
        for gi in range(G):
            rows = group == gi
            n_v_bar[gi] = float(np.abs(nv_h[rows]).max())
            n_w_bar[gi] = float(np.abs(nw_h[rows]).max())
    elif noise_bounds == "observed":
        for gi, nz in enumerate(groups.noises):
            if nz.relative_to == "command":
                rows = group == gi
                n_v_bar[gi] = float(nz.a * np.abs(v_h[rows]).max())
                n_w_bar[gi] = float(nz.b * np.abs(w_h[rows]).max())
    gu = ctl.guarantee(setup, Record(e_norm=e_h, v=v_h, w=w_h, trigger=trig), run)
    bound, bound_valid, reasons, extra = gu.bound, gu.bound_valid, gu.reasons, gu.extra
    if burger and bound is not None:
        bound_valid = np.zeros(T, dtype=bool)
        reasons = ["robot model burger: the guarantees assume the kinematic robot (2.1)"] * G
        bound = None
    clipped_rows = clipped_s.any(axis=1)
    if clipped_rows.any() and bound is not None:
        bound_valid &= ~clipped_rows
        for gi in range(G):
            if clipped_rows[group == gi].any() and not reasons[gi]:
                n_clip = int(clipped_rows[group == gi].sum())
                reasons[gi] = (f"commands clipped to the limits in {n_clip} trial(s):"
                               " the guarantee assumes unclipped commands")
        if not bound_valid.any():
            bound = None
    hold, feed = sensors.hold, sensors.feed
    extra["clipped_trials"] = int(clipped_rows.sum())
    extra["clipped"] = clipped_s
    extra["step_time_s"] = t_ctl / (S * T)
    extra["pose_drop"] = groups.drops
    extra["poses_received"] = np.full(T, S) if hold is None else hold.received[1:].sum(axis=0) + 1
    if feed is not None:
        extra.update(theta_est=feed.theta.T, theta_est_var=feed.var_theta.T,
                     est_position_error=feed.pos_err.T, estimator_counters=feed.counters(),
                     estimator=feed.est.name, estimator_params=dict(feed.params))
    # executed velocities (3.1); a bound that restarts at the triggers ((4.14)) restarts the sum
    allowance = discretisation_allowance(integrator, v_h, w_h, h, l, restart=trig, n_v=nv_h, n_w=nw_h)
    return SimResult(
        controller=controller, integrator=integrator, t=ref.t - ref.t[0], zr=ref.zr, v_r=ref.v_r, zb=zb_h,
        zc=zc_h,
        theta=th_h, theta_hat=thh_h, v=v_h, w=w_h, n_v=nv_h, n_w=nw_h, e_norm=e_h, bound=bound,
        bound_valid=bound_valid, bound_kind=gu.bound_kind, bound_reason=reasons, v_bound=gu.v_bound,
        w_bound=gu.w_bound, trigger=trig, n_v_bar=n_v_bar, n_w_bar=n_w_bar, delay_steps=groups.delays,
        group=group, group_labels=groups.labels,
        limits=None if limits is None else (float(limits[0]), float(limits[1])),
        bound_exact=gu.bound_exact, discretisation_allowance=allowance, params=params,
        plans=gu.plans, extra=extra, group_bound_kinds=gu.group_kinds if gu.bound_kind else None,
    )
