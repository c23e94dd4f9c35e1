"""The bag replay's live tuning: a recorded change applied at its tick, as the live executor did (pure).

What a bag holds of a live change (``executor/tuning``, dynamic_reconfigure):

- ``executor/run_control``: a ``tuning`` event (:data:`trajectory_tracking.run_control.TUNING`)
  for each change the command loop *accepted*, stamped with the clock reading of the tick it
  was applied at (before that tick's command);
- ``executor/tuning/parameter_updates`` (dynamic_reconfigure/Config, no stamp): the values in
  force, published by the server at its start (the initial configuration), after each
  accepted change, after a refused one (the old values again: a refusal changes nothing) and
  when a new trajectory tuned new gains.

:class:`TuningReplay` pairs each ``tuning`` event with the first configuration received at or
after its stamp (and after the one the previous event took) that differs from the values in
force in the replayed executor (:func:`trajectory_tracking.reconfigure.values_in_force`), and
applies the difference through :meth:`Executor.apply_tuning
<trajectory_tracking.executor.Executor.apply_tuning>`, the live loop's own call. A
configuration equal to the values in force is no change (the initial publication, the answer
to a refused change), and a refused change has no event. The server answers one change at a
time (each call waits for its tick), so a change's configuration is published before the next
change is applied; received late, the answer to a refusal in between still equals the values in
force and is passed over.

A bag recorded before the event existed has configurations that change values but no stamp:
:func:`unstamped_changes` finds them, and the replay says in its notes that it did not apply them.
Not covered: a change of ``heading_source`` from or to ``estimate`` is applied, but the replay
feeds the ``zc`` poses (or not) by the starting heading source.
"""

from __future__ import annotations

from typing import Any, Dict, List, Optional, Tuple

from . import bagio
from .bagio import BagData
from .reconfigure import changes_from, values_in_force
from .run_control import TUNING

__all__ = ["TuningReplay", "tuning_updates", "unstamped_changes"]


def tuning_updates(bag: BagData) -> List[Tuple[float, Dict[str, Any]]]:
    """The recorded configurations ``(bag time [s], name -> value)`` in bag order (none: ``[]``)."""
    up = bag.get(bagio.TUNING_UPDATES)
    if up is None:
        return []
    return [(float(t), dict(r)) for t, r in zip(up.t, up.records)]


def unstamped_changes(updates: List[Tuple[float, Dict[str, Any]]]) -> List[Tuple[float, Dict[str, Any]]]:
    """Configurations that change a value of the one before (a bag without ``tuning`` events)."""
    out = []
    for (_, before), (t, after) in zip(updates, updates[1:]):
        diff = changes_from(after, before)
        if diff:
            out.append((t, diff))
    return out


class TuningReplay:
    """The recorded tuning changes of a bag, applied to a replayed executor (see the module docstring).

    Args:
        updates: :func:`tuning_updates` of the bag.

    Attributes:
        applied: ``(stamp [s], changes)`` of each change applied.
        notes: what could not be applied, and why.
    """

    def __init__(self, updates: List[Tuple[float, Dict[str, Any]]]) -> None:
        self.updates = updates
        self._next = 0  # the first configuration not taken yet
        self.applied: List[Tuple[float, Dict[str, Any]]] = []
        self.notes: List[str] = []

    @classmethod
    def of_bag(cls, bag: BagData, events: Optional[List[Tuple[float, str]]], apply: bool = True
               ) -> Tuple[TuningReplay, Optional[List[Tuple[float, str]]]]:
        """The replay of a bag's changes, and its run-control ``events`` without ``tuning`` unless ``apply``.

        A bag whose configurations change without any ``tuning`` event: each change in the
        notes, not applied (:func:`unstamped_changes`).
        """
        out = cls(tuning_updates(bag))
        if not apply:
            return out, None if events is None else [ev for ev in events if ev[1] != TUNING]
        if not any(n == TUNING for _, n in events or []):
            out.notes.extend(f"the tuning configuration changed at {t:.3f} s ({diff}) without a tuning"
                             " event (a bag recorded before them, or new gains for a new trajectory):"
                             " not applied" for t, diff in unstamped_changes(out.updates))
        return out, events

    def apply(self, executor: Any, stamp_s: float) -> Optional[Dict[str, Any]]:
        """Apply the change recorded by the ``tuning`` event at ``stamp_s`` [s], before that tick's command.

        Returns:
            The changes applied, ``None`` when none could be (said in :attr:`notes`).
        """
        in_force = values_in_force(executor)
        j = self._next
        while j < len(self.updates) and self.updates[j][0] < stamp_s:
            j += 1
        for k in range(j, len(self.updates)):
            changes = changes_from(self.updates[k][1], in_force)
            if not changes:
                continue  # the initial configuration, the answer to a refused change
            self._next = k + 1
            ok, why = executor.apply_tuning(changes, stamp_s)
            if not ok:
                self.notes.append(f"the tuning change at {stamp_s:.3f} s ({changes}) was accepted by the "
                                  f"recorded executor but refused by the replay's: {why}")
                return None
            self.applied.append((stamp_s, changes))
            return changes
        self.notes.append(f"the tuning change at {stamp_s:.3f} s: no recorded configuration after it "
                          f"differs from the values in force ({bagio.TUNING_UPDATES} not recorded?)")
        return None
