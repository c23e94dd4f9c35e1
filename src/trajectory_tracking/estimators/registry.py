"""The estimator registry: name -> estimator. The only place estimator names are listed.

``simulate --estimator NAME``, ``compare --estimators`` and the executor's ``estimator``
parameter take names from here. Adding an estimator: one module in this package (an
:class:`~trajectory_tracking.estimators.base.Estimator` subclass), one line in :data:`_REGISTRY`.
"""

from __future__ import annotations

from typing import Dict, Tuple

from trajectory_tracking.errors import require
from trajectory_tracking.estimators.base import Estimator
from trajectory_tracking.estimators.delayed_difference import DelayedDifference
from trajectory_tracking.estimators.ekf import Ekf
from trajectory_tracking.estimators.orientation import Orientation
from trajectory_tracking.estimators.two_points import TwoPoints

__all__ = ["NAMES", "get", "names"]

_REGISTRY: Dict[str, Estimator] = {
    e.name: e for e in (Orientation(), TwoPoints(), DelayedDifference(), Ekf())
}

NAMES: Tuple[str, ...] = tuple(_REGISTRY)
"""Every registered estimator, in the registry's order."""


def names() -> Tuple[str, ...]:
    """The registered names."""
    return NAMES


def get(name: str) -> Estimator:
    """The estimator registered as ``name`` (ParameterError naming the choices otherwise)."""
    require(name in _REGISTRY, "--estimator", f"must be one of {', '.join(NAMES)}, got {name!r}")
    return _REGISTRY[name]
