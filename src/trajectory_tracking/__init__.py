"""Trajectory tracking for differential-drive robots under actuation noise and imperfect communication.

The pure core (everything here except :mod:`trajectory_tracking.nodes`) imports without ROS:
control laws and guarantees of F. Lawless' thesis (each function cites the thesis' equation
numbers, restated in ``docs/THEORY.md``), the robot model, trajectories and a vectorized
simulator. The ROS layer lives in :mod:`trajectory_tracking.nodes`.
"""

from pkgutil import extend_path

# The generated messages (``trajectory_tracking.msg``, from ``msg/*.msg``) live in the catkin
# devel (or install) space's copy of this package, not here: extend the package's path with
# every ``trajectory_tracking`` folder on ``sys.path``, whichever comes first (``./rosenv``
# puts ``src`` before the devel space). Without ROS nothing is added.
__path__ = extend_path(__path__, __name__)

__version__ = "0.1.0"
