"""The executor's status dictionaries of a bag, typed or an old bag's JSON.

No ROS; callers import :mod:`trajectory_tracking.bagio`.
"""

from __future__ import annotations

import bisect
import json
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from . import status_fields
from .bag_base import STATUS, STATUS_JSON, BagData, TopicData

# ---------------------------------------------------------------------------- the status
STATUS_JSON_MATCH_S = 0.05
"""A typed status and the ``status_json`` of the same publication are at most this far apart
in bag time (published one right after the other, at 10 Hz) [s]."""


def status_dicts(bag: BagData) -> Tuple[np.ndarray, List[Dict[str, Any]]]:
    """The executor's status dictionaries of a bag and their bag times [s], whatever its format.

    A bag with the typed status (``trajectory_tracking/TrackingStatus`` on ``/executor/status``):
    each message as a dictionary (:func:`trajectory_tracking.status_fields.to_status`) over the
    ``/executor/status_json`` dictionary published with it (the parameters and counters the
    typed message leaves out; typed values win unless not available, :func:`_merged`). An old bag
    (``std_msgs/String`` of JSON on ``/executor/status``): its JSON dictionaries. Neither: empty.

    A status recorded before the ``controller`` field (it had ``mode``: ``closed_loop``,
    ``intermittent``, ``open_loop``) gets the ``controller`` that mode ran, here and only here
    (:func:`trajectory_tracking.controllers.registry.controller_of_old_mode`).

    Args:
        bag: from :func:`read_bag` with ``/executor/status`` (and ``/executor/status_json``).
    """
    st = bag.get(STATUS)
    js_t, js = _json_dicts(bag.get(STATUS_JSON))
    if st is not None and st.records:
        times = js_t.tolist()
        out: List[Dict[str, Any]] = []
        for t, rec in zip(st.t, st.records):
            i = bisect.bisect_right(times, float(t) + STATUS_JSON_MATCH_S) - 1
            base = js[i] if i >= 0 else (js[0] if js else {})
            out.append(_merged(base, rec))
        return np.asarray(st.t, dtype=float), _with_controller(out)
    if st is not None and st.text:
        t, dicts = _json_dicts(st)
        return t, _with_controller(dicts)
    return js_t, _with_controller(js)


def _merged(base: Dict[str, Any], rec: Dict[str, Any]) -> Dict[str, Any]:
    """A typed status ``rec`` over the JSON status ``base`` published with it.

    A typed value wins unless it is not available (``None``), or it is a count the JSON gives as
    ``null``: a ``uint32`` field cannot say "not available" (it is 0), its JSON can (a run that
    did not record it, e.g. ``hardware_to_bag``'s).
    """
    out = dict(base)
    for k, v in rec.items():
        if k not in base or (v is not None and not (base[k] is None and k in _COUNT_KEYS)):
            out[k] = v
    return out


_COUNT_KEYS = frozenset(f.key for f in status_fields.FIELDS if f.kind == "uint32")


def _with_controller(dicts: List[Dict[str, Any]]) -> List[Dict[str, Any]]:
    """Each status with its ``controller``: an old status' ``mode`` mapped (in place)."""
    from trajectory_tracking.controllers import registry

    for d in dicts:
        if not d.get("controller") and isinstance(d.get("mode"), str):
            d["controller"] = registry.controller_of_old_mode(d["mode"]) or d["mode"]
    return dicts


def _json_dicts(st: Optional[TopicData]) -> Tuple[np.ndarray, List[Dict[str, Any]]]:
    """The JSON dictionaries of a ``std_msgs/String`` topic and their bag times (others skipped)."""
    if st is None:
        return np.zeros(0), []
    out: List[Dict[str, Any]] = []
    times: List[float] = []
    for t, text in zip(st.t, st.text):
        try:
            d = json.loads(text)
        except ValueError:
            continue
        if isinstance(d, dict):
            out.append(d)
            times.append(float(t))
    return np.asarray(times, dtype=float), out
