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

__all__ = ["NAMES", "get", "names", "parse_spec"]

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


def parse_spec(spec: str) -> Tuple[str, Dict[str, float]]:
    """``NAME`` or ``NAME:PARAM=VALUE:...`` -> (registry name, parameters), checked (ParameterError)."""
    name, _, rest = spec.partition(":")
    est = get(name.strip())
    params: Dict[str, float] = {}
    for item in filter(None, (x.strip() for x in rest.split(":"))):
        k, sep, v = item.partition("=")
        require(bool(sep), "estimator", f"{spec!r}: a parameter needs NAME=VALUE, got {item!r}")
        try:
            params[k.strip()] = float(v)
        except ValueError:
            require(False, "estimator", f"{spec!r}: {k.strip()} must be a number, got {v!r}")
    est.resolve(params)
    return est.name, params
