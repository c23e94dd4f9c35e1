"""The calibrated Burger in the offline simulator: robot_sim's actuation, over all trials at once.

:func:`trajectory_tracking.simulation.simulate` with ``robot_model="burger"`` sends each step's
commands through the very :class:`~trajectory_tracking.burger_model.BurgerActuator` robot_sim
uses (:mod:`trajectory_tracking.robot_sim_core`), with its state as arrays over the trials: the
firmware's clamp, the dead time (the queue is shared, the trials being commanded at the same
instants), the quantized and limited wheel targets, the lagging, rate-limited wheels, the
wheel-radius and turn gains. As in robot_sim:

- a step ``[s h, (s + 1) h)`` is cut into the actuator's sub-steps (at most ``substep_s``, robot_sim's
  integration period by default, and ending where a delayed command starts acting); over each,
  the executed ``(v, w)`` plus the step's actuation noise (3.1), added only to a robot whose
  wheels turn, is integrated with the simulator's integrator on the wheels' heading;
- the pose the controller and the result see is the tracked body's: the wheels' heading plus
  the model's ``heading_offset_rad`` (the base point (2.2) is derived from it);
- the firmware's command timeout is kept (it matters only for steps ``h`` of 0.5 s or more).

What the result records as the noise ``n_v``, ``n_w`` is the step's mean executed velocity minus
the command: the whole deviation of the Burger from the kinematic robot, noise included.
"""

from __future__ import annotations

from typing import Optional, Tuple

import numpy as np

from trajectory_tracking import model
from trajectory_tracking.burger_model import MODELS as ROBOT_MODELS
from trajectory_tracking.burger_model import BurgerActuator, BurgerModelParams
from trajectory_tracking.errors import require
from trajectory_tracking.params import declared
from trajectory_tracking.robot_sim_core import (
    FIRMWARE_CMD_TIMEOUT_S,
    FIRMWARE_V_MAX_MPS,
    FIRMWARE_W_MAX_RADPS,
)
from trajectory_tracking.sim_integrators import integrate_step_trig

FloatArray = np.ndarray

__all__ = ["FIRMWARE", "ROBOT_MODELS", "SUBSTEP_S", "BurgerDrive"]

SUBSTEP_S = 1.0 / float(declared("robot_sim")["integration_rate_hz"].default)
"""Default longest sub-step [s]: robot_sim's integration period (its ``integration_rate_hz``)."""

FIRMWARE = model.RobotLimits(v_max=FIRMWARE_V_MAX_MPS, w_max=FIRMWARE_W_MAX_RADPS, l=model.BURGER.l)
"""The OpenCR firmware's clamp (robot_sim's default ``v_max_mps``, ``w_max_radps``)."""


class BurgerDrive:
    """The Burger's actuation for ``trials`` robots commanded every ``h`` seconds.

    Args:
        trials: number of robots (rows).
        h: the simulator's step [s].
        params: the model's parameters; None: the declared defaults, i.e.
            ``config/burger_model.yaml``'s values (kept equal by the config-reference test).
        substep_s: longest sub-step [s], ``> 0``.
    """

    def __init__(self, trials: int, h: float, params: Optional[BurgerModelParams] = None,
                 substep_s: float = SUBSTEP_S) -> None:
        require(bool(np.isfinite(substep_s)) and substep_s > 0, "burger_substep_s",
                f"must be > 0, got {substep_s!r}")
        self.p = BurgerModelParams() if params is None else params
        self.act = BurgerActuator(self.p, trials=trials)
        self.h = float(h)
        self.substep_s = float(substep_s)
        self.offset = self.p.heading_offset_rad

    def step(self, s: int, integrator: str, xc: FloatArray, yc: FloatArray, th: FloatArray,
             v: FloatArray, w: FloatArray, nv: FloatArray, nw: FloatArray, l: float,  # noqa: E741
             ) -> Tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """Command ``(v, w)`` at step ``s`` and move the robots to step ``s + 1``.

        Args:
            s: the step index (the command arrives at ``s h``).
            integrator: the simulator's integrator (applied on each sub-step).
            xc: centroid x [m], ``(T,)``.
            yc: centroid y [m], ``(T,)``.
            th: the tracked body's heading [rad], ``(T,)``.
            v: commanded linear velocity [m/s], ``(T,)`` (the firmware clamps it).
            w: commanded angular velocity [rad/s], ``(T,)``.
            nv: actuation noise on ``v`` over the step [m/s], ``(T,)``.
            nw: actuation noise on ``w`` [rad/s], ``(T,)``.
            l: base-point offset [m] (the ``euler_base`` integrator's).

        Returns:
            The next ``(xc, yc, θ)`` (body heading) and the step's mean executed ``(v, w)``.
        """
        h = self.h
        t0, t1 = s * h, (s + 1) * h
        vc, wc = model.clamp_command(v, w, FIRMWARE)
        self.act.command(vc, wc, t0)
        thw = th - self.offset  # the wheels' heading
        v_sum = np.zeros_like(xc)
        w_sum = np.zeros_like(xc)
        for start, end, ve, we in self.act.substeps(t0, t1, self.substep_s, FIRMWARE_CMD_TIMEOUT_S):
            if ve is None or we is None:  # every robot at rest until the next command acts
                continue
            moving = (ve != 0.0) | (we != 0.0)  # a robot at rest stays at rest (no noise)
            ve = np.where(moving, ve + nv, ve)
            we = np.where(moving, we + nw, we)
            dt = end - start
            xc, yc, thw, _ = integrate_step_trig(integrator, xc, yc, thw, ve, we, dt, l)
            v_sum = v_sum + ve * dt
            w_sum = w_sum + we * dt
        return xc, yc, thw + self.offset, v_sum / h, w_sum / h
