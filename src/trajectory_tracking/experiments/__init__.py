"""The thesis' simulated experiments, headless: PNG figures + JSON metrics.

Each ``experiment_N(out_dir, ...)`` runs experiment ``N`` with the thesis' parameters (module
constants ``EXPN_*`` of its module, SI units), writes its figures ``expN_*.png`` and returns a
JSON-able dict of metrics, which :func:`run` also writes to ``expN.json``. Experiment 5 is
hardware-only (the city street run on the TurtleBot3) and has no simulation here.

Reproducing the thesis means reproducing its code. By default every experiment integrates
with the thesis' own update, :data:`INTEGRATOR` = ``"euler_base"`` (Euler on the base point,
``z_b[t+1] = z_b[t] + h J(θ[t]) u[t]`` (2.3), ``θ[t+1] = θ[t] + h w[t]``; see
:mod:`trajectory_tracking.simulation` for it and the other integrators), and the robust
controller uses the true heading when there is no delay. Where the thesis' text and its code
disagree, the code's parameters are the default (they made the figures) and the text's are
run beside them. ``thesis_data`` (a folder in the thesis' layout: one row per coordinate, one
column per sample) runs the experiments on the thesis' own trajectories
(:func:`~trajectory_tracking.experiments.common.thesis_trajectory`); without it the shipped
ones are used.

Error bounds and the time discretisation (see :mod:`trajectory_tracking.simulation`): (2.10)
is the exact continuous-time error, so Experiment 1 reports the deviation from it; the upper
bounds (3.8) and (4.14) count violations only beyond the discretisation allowance (0 for the
thesis' update).

Modules (the readings taken where the thesis leaves a choice are in each one's docstring):

- :mod:`~trajectory_tracking.experiments.common`: seed, integrator, the thesis' data, helpers.
- :mod:`~trajectory_tracking.experiments.exp12`: Experiments 1 and 2, the continuous
  controller (2.7), and the thesis' hardware run of the logo.
- :mod:`~trajectory_tracking.experiments.exp34`: Experiments 3 and 4, the robust controller
  (3.2)/(3.6) under noise and delay.
- :mod:`~trajectory_tracking.experiments.exp67`: Experiments 6 and 7, intermittent feedback
  (4.6)/(4.7).
- :mod:`~trajectory_tracking.experiments.runner`: :func:`run` (several experiments, their
  ``expN.json``) and the one-line headlines.
"""

from trajectory_tracking.experiments.common import EXPERIMENTS, INTEGRATOR, SEED
from trajectory_tracking.experiments.runner import run

__all__ = ["EXPERIMENTS", "INTEGRATOR", "SEED", "run"]
