"""Time-parametrized reference trajectories ``z_r(t)`` of the base point, their CSV format and loaders.

File format (``trajectories/*.csv``)::

    # comment lines (provenance), anywhere; blank lines are ignored
    t,x,y[,segment]
    0.000000,1.000000,1.000000
    0.020000,0.999800,1.019999
    ...

* ``t`` in seconds, strictly increasing over the whole file (one global time axis);
  ``x``, ``y`` in metres, in the world (mocap) frame.
* ``segment`` (optional, non-decreasing integer, default 0) splits a trajectory into parts
  between which the robot stops, e.g. the thesis' city street (Experiment 5). The time axis
  stays global: the gap ``t[first of segment s+1] - t[last of segment s]`` is a stop, during
  which the reference holds the last position of segment ``s`` (see :meth:`Trajectory.sample`).
  :meth:`Trajectory.segments` returns the parts (each keeps its global times).
* Every violation raises :class:`~trajectory_tracking.errors.TrajectoryError` whose message
  starts ``<file>:<line>:``.

Reference velocity (thesis, Chapter 2 experiments): the forward difference
``(z[i+1] - z[i]) / (t[i+1] - t[i])``; the controller at Euler step ``i`` uses sample ``i``.
It is **zero** at the last sample of the trajectory and at the last sample of each segment
(the reference stops there), which is also the derivative of :meth:`Trajectory.sample`, so the
position and velocity readings are always consistent.

No ROS import here; :func:`resolve` uses ``rospkg`` only when it is importable.

This module is the one callers import: the type is in :mod:`trajectory_tracking.trajectory_type`,
the files in :mod:`trajectory_tracking.trajectory_io`, the importers and builders in
:mod:`trajectory_tracking.trajectory_import`.
"""

from __future__ import annotations

from .trajectory_import import arc_length_resample, import_thesis_csv
from .trajectory_io import format_csv, load, load_csv, resolve, save_csv, shipped_dirs, shipped_names
from .trajectory_type import HEADER, HEADER_SEGMENT, Trajectory
from .trajectory_type import PACKAGE as PACKAGE
from .trajectory_type import PathLike as PathLike

__all__ = [
    "HEADER",
    "HEADER_SEGMENT",
    "Trajectory",
    "arc_length_resample",
    "format_csv",
    "import_thesis_csv",
    "load",
    "load_csv",
    "resolve",
    "save_csv",
    "shipped_dirs",
    "shipped_names",
]
