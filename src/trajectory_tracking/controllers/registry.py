"""The controller registry: name -> controller. The only place controller names are listed.

``simulate``, ``compare``, ``experiments``, the executor node, the planner and the launch files
take ``controller=NAME`` from here; what runs around a controller (poses streamed, requested at
its triggers, or none) follows its :class:`~trajectory_tracking.controllers.base.Measures`. Adding a
controller: one module in this package (a :class:`~trajectory_tracking.controllers.base.Controller`
subclass), one line in :data:`_REGISTRY`, one test (docs/DESIGN.md, "Adding a controller").
"""

from __future__ import annotations

from typing import Dict, Tuple

from trajectory_tracking.controllers.base import Controller
from trajectory_tracking.controllers.continuous import Continuous
from trajectory_tracking.controllers.intermittent import Intermittent
from trajectory_tracking.controllers.kanayama import Kanayama
from trajectory_tracking.controllers.mpc import Mpc
from trajectory_tracking.controllers.open_loop import OpenLoop
from trajectory_tracking.controllers.pure_pursuit import PurePursuit
from trajectory_tracking.controllers.robust import Robust
from trajectory_tracking.errors import require

__all__ = ["NAMES", "OLD_MODES", "THESIS", "controller_of_old_mode", "get", "link_mode_of", "names",
           "old_mode_hint", "triggers"]

_REGISTRY: Dict[str, Controller] = {
    c.name: c
    for c in (
        OpenLoop(),
        Continuous(),
        Robust(),
        Intermittent(),
        Kanayama(),
        PurePursuit(),
        Mpc(),
    )
}

NAMES: Tuple[str, ...] = tuple(_REGISTRY)
"""Every registered controller, in the registry's order."""

THESIS: Tuple[str, ...] = tuple(n for n, c in _REGISTRY.items() if not c.baseline)
"""The thesis' controllers (the others are the baselines they are compared with)."""


def names() -> Tuple[str, ...]:
    """The registered names."""
    return NAMES


def get(name: str) -> Controller:
    """The controller registered as ``name`` (ParameterError naming the choices otherwise)."""
    require(name in _REGISTRY, "--controller", f"must be one of {', '.join(NAMES)}, got {name!r}")
    return _REGISTRY[name]


OLD_MODES: Dict[str, str] = {
    "closed_loop": "robust", "intermittent": "intermittent", "open_loop": "open_loop"}
"""The executor's former ``mode`` values and the controller each ran by default: read only to
map an old bag's status (:func:`controller_of_old_mode`) and to name the replacement in the error
an old ``~mode`` parameter gets (:func:`old_mode_hint`)."""


def controller_of_old_mode(mode: str) -> str:
    """The controller an old ``mode`` ran (``closed_loop``: ``robust``, (3.2)); unknown: ``""``."""
    return OLD_MODES.get(mode, "")


def old_mode_hint() -> str:
    """``closed_loop -> robust, ...``: the renaming, for the error an old ``mode`` gets."""
    return ", ".join(f"{m} -> {c}" for m, c in OLD_MODES.items())


def triggers(name: str) -> bool:
    """Whether the controller registered as ``name`` triggers its measurements (Chapter 4).

    False for an unknown or empty name (a status without a controller).
    """
    return name in _REGISTRY and _REGISTRY[name].measures.triggers


def link_mode_of(name: str) -> str:
    """The link mode a controller needs: ``on_request`` or ``stream``.

    ``on_request`` when it triggers its measurements (Chapter 4), else ``stream``;
    ParameterError naming the choices for an unknown name.
    """
    return "on_request" if get(name).measures.triggers else "stream"
