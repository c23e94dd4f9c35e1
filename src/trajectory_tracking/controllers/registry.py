"""The controller registry: name -> controller. The only place controller names are listed.

``simulate``, ``compare`` and (next) the executor take ``controller=NAME`` from here. Adding a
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

__all__ = ["MODES", "NAMES", "THESIS", "controller_of_mode", "get", "mode_of", "names"]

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


MODES: Tuple[str, ...] = ("open_loop", "closed_loop", "intermittent")
"""The executor's modes (its external vocabulary until the launch files take ``controller:=NAME``):
what the executor does around a controller, from its :class:`~.base.Measures` (:func:`mode_of`)."""

_OF_MODE: Dict[str, str] = {"open_loop": "open_loop", "closed_loop": "robust", "intermittent": "intermittent"}


def controller_of_mode(mode: str) -> str:
    """The controller a mode runs when no ``controller`` is given (``closed_loop``: ``robust``, (3.2))."""
    require(mode in _OF_MODE, "mode", f"must be one of {', '.join(MODES)}, got {mode!r}")
    return _OF_MODE[mode]


def mode_of(ctl: Controller) -> str:
    """The executor mode a controller runs in, from what it measures.

    Triggers: ``intermittent`` (poses on request); no position: ``open_loop`` (no poses); else
    ``closed_loop`` (a pose stream).
    """
    if ctl.measures.triggers:
        return "intermittent"
    return "closed_loop" if ctl.measures.position else "open_loop"
