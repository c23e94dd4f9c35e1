"""Trajectory tracking for differential-drive robots under actuation noise and imperfect communication.

The pure core (everything here except :mod:`trajectory_tracking.nodes`) imports without ROS:
control laws and guarantees of F. Lawless' thesis (each function cites the thesis' equation
numbers, restated in ``docs/THEORY.md``), the robot model, trajectories and a vectorized
simulator. The ROS layer lives in :mod:`trajectory_tracking.nodes`.
"""

__version__ = "0.1.0"
