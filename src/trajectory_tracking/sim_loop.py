"""The simulator's time steps (:func:`trajectory_tracking.simulation.simulate`), over all trials at once.

:func:`make_sensors` builds what the controller measures (:mod:`trajectory_tracking.sim_measure`,
:mod:`trajectory_tracking.sim_estimator`); :func:`run_steps` is the only Python loop of a run: at
each step it records the state, builds the controller's
:class:`~trajectory_tracking.controllers.base.Estimate`, calls its step, clamps, adds the noise
of (3.1) and integrates (2.1) (or drives the Burger), in that order.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Dict, Optional, Tuple

import numpy as np

from trajectory_tracking import model
from trajectory_tracking.controllers.base import ControllerRun, Estimate, Measures, RefSample
from trajectory_tracking.errors import require
from trajectory_tracking.sim_burger import BurgerDrive
from trajectory_tracking.sim_estimator import EstimatorFeed
from trajectory_tracking.sim_integrators import integrate_step_trig
from trajectory_tracking.sim_measure import DelayedHeading, History, PoseHold, delayed_pose
from trajectory_tracking.sim_reference import Reference
from trajectory_tracking.sim_setup import Groups, NoiseDraw
from trajectory_tracking.trial_streams import TrialStreams

FloatArray = np.ndarray

DROP_STREAM = 0xD509
"""Second word of the pose-drop generator's seed (its own stream: the noise draws stay the same)."""

MOCAP_STREAM = 0x30CA
"""Second word of the motion-capture noise generator's seed (``pose_noise``)."""


@dataclass
class Sensors:
    """What the controller measures beyond the true state (each None when not used)."""

    estimator: Optional[DelayedHeading]
    """The heading estimate (3.6) from delayed samples."""
    hold: Optional[PoseHold]
    """The pose drops."""
    feed: Optional[EstimatorFeed]
    """A pose estimator's pose (replaces ``estimator``)."""
    req_rows: Optional[FloatArray]
    """Each trial's late requested measurement [steps] (a triggered controller)."""


def make_sensors(measures: Measures, groups: Groups, group: FloatArray, S: int, h: float, l: float,  # noqa: E741
                 th0: float, heading_source: str, seed: Optional[int], streams: Optional[TrialStreams],
                 start: FloatArray, n_v_bar: FloatArray, n_w_bar: FloatArray, pose_estimator: Optional[str],
                 pose_estimator_params: Optional[Dict[str, float]],
                 pose_noise: Tuple[float, float]) -> Sensors:
    """The sensors of a run of ``T = len(group)`` trials; ``start`` is their ``(T, 3)`` start pose."""
    T = len(group)
    trials = T // len(groups.noises)
    estimator = DelayedHeading(S, T, np.asarray(groups.delays)[group], th0, h, l, heading_source) \
        if measures.heading == "estimate" else None
    hold = None
    if any(x > 0 for x in groups.drops):  # its own generator: the noise is drawn as without drops
        drop_rng = np.random.default_rng(None if seed is None else [int(seed), DROP_STREAM])
        # drawn per trial ((T, S), row by row): a trial's drops do not depend on how many trials run
        u_drop = drop_rng.random((T, S)) if streams is None else \
            np.concatenate([streams.drops(gi, trials, S) for gi in range(groups.G)])
        hold = PoseHold((u_drop >= np.asarray(groups.drops)[group][:, None]).T, h)
    req_rows = np.asarray(groups.req_delays)[group] if measures.triggers and any(groups.req_delays) else None
    feed = None
    if pose_estimator is not None:
        require(streams is None or not any(pose_noise), "streams",
                "the motion-capture noise has no per-trial stream")
        feed = EstimatorFeed(pose_estimator, pose_estimator_params, S, T, np.asarray(groups.delays)[group],
                             start, h, l, n_v_bar[group], n_w_bar[group],
                             None if hold is None else hold.received,
                             pose_noise=pose_noise, noise_rng=np.random.default_rng(
                                 None if seed is None else [int(seed), MOCAP_STREAM]))
        estimator = None  # the estimator's heading, not (3.6) from the buffers
    return Sensors(estimator=estimator, hold=hold, feed=feed, req_rows=req_rows)


def run_steps(ref: Reference, run: ControllerRun, hist: History, sensors: Sensors, noise: NoiseDraw,
              state: Tuple[FloatArray, FloatArray, FloatArray], l: float, integrator: str,  # noqa: E741
              robot: Optional[model.RobotLimits], drive: Optional[BurgerDrive],
              progress: Optional[Callable[[int], None]]) -> Tuple[FloatArray, float]:
    """Run every step from the centroid ``state`` ``(x_c, y_c, θ)``, recording into ``hist``.

    ``robot``: clamp the commands to its limits; ``drive``: the Burger's actuation instead of the
    integrator (what it executed beyond the command is recorded as ``n_v, n_w``).

    Returns:
        ``clipped`` ``(S, T)`` (which commands the clamp changed) and the controller's total
        step time [s].
    """
    h = ref.h
    S, T = hist.e.shape
    zr, zrd = ref.zr, ref.zr_dot
    estimator, hold, feed, req_rows = sensors.estimator, sensors.hold, sensors.feed, sensors.req_rows
    clipped = np.zeros((S, T), dtype=bool)
    t_ctl = 0.0
    xc, yc, th = state
    trig = None  # (cos θ, sin θ) of the next step's heading when the integrator computed them
    for s in range(S):
        cs, sn = (np.cos(th), np.sin(th)) if trig is None else trig
        xb = xc + l * cs  # (2.2)
        yb = yc + l * sn
        ex = zr[s, 0] - xb
        ey = zr[s, 1] - yb
        hist.zb[s, :, 0] = xb
        hist.zb[s, :, 1] = yb
        hist.zc[s, :, 0] = xc
        hist.zc[s, :, 1] = yc
        hist.th[s] = th
        np.hypot(ex, ey, out=hist.e[s])

        th_m = estimator.estimate(s, hist, th) if estimator is not None else th
        est = Estimate(xb=xb, yb=yb, ex=ex, ey=ey, theta=th_m, e_norm=hist.e[s])
        if req_rows is not None:  # the requested measurement arrives late (measured at s − d)
            dxb, dyb, th_m = delayed_pose(s, hist, req_rows)
            est = Estimate(xb=dxb, yb=dyb, ex=zr[s, 0] - dxb, ey=zr[s, 1] - dyb, theta=th_m)
        if hold is not None:
            mxb, myb, mth, got = hold.measure(s, est.xb, est.yb, th_m)
            est = Estimate(xb=mxb, yb=myb, ex=zr[s, 0] - mxb, ey=zr[s, 1] - myb, theta=mth, received=got)
        if feed is not None:
            mxb, myb, mth, got = feed.measure(s, hist)
            est = Estimate(xb=mxb, yb=myb, ex=zr[s, 0] - mxb, ey=zr[s, 1] - myb, theta=mth, received=got)
        t0 = time.perf_counter()
        v, w = run.step(RefSample(s=s, t=float(ref.t[s]), zr=zr[s], zr_dot=zrd[s], ref=ref), est)
        t_ctl += time.perf_counter() - t0
        if hist.thh is not None:
            hist.thh[s] = run.theta_hat
        fired = run.triggers()
        if fired is not None:
            hist.trig[s] = fired

        v = np.asarray(v, dtype=float)
        w = np.asarray(w, dtype=float)
        if robot is not None:
            vc, wc = model.clamp_command(v, w, robot)
            clipped[s] = (vc != v) | (wc != w)
            v, w = np.asarray(vc, dtype=float), np.asarray(wc, dtype=float)
        if estimator is not None:
            estimator.record(s, est.theta, w)
        if feed is not None:
            feed.command(s, v, w)
        hist.v[s] = v
        hist.w[s] = w
        nv, nw = noise.executed(s, v, w)  # executed velocities (3.1)
        hist.nv[s] = nv
        hist.nw[s] = nw
        if progress is not None:
            progress(s + 1)
        if s == S - 1:
            break
        if drive is None:
            xc_n, yc_n, th_n, trig = integrate_step_trig(integrator, xc, yc, th, v + nv, w + nw, h, l,
                                                         (cs, sn))
        else:  # the Burger's actuation; what it executed beyond the command is recorded as n_v, n_w
            xc_n, yc_n, th_n, v_ex, w_ex = drive.step(s, integrator, xc, yc, th, v, w, nv, nw, l)
            hist.nv[s] = v_ex - v
            hist.nw[s] = w_ex - w
        run.advance(v, w)
        if estimator is not None:
            estimator.advance(s, w)
        if hold is not None:
            hold.advance(w)
        xc, yc, th = xc_n, yc_n, th_n
    return clipped, t_ctl
