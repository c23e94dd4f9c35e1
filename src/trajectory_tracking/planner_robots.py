"""Which robot the planner drives, among those of the graph (pure, no ROS).

``launch/multi.launch`` runs one executor per robot namespace (``tb3_0``, ``tb3_1``, ...), each
publishing ``/<ns>/executor/status``. The planner's ``Tab`` key cycles through the robots whose
executor is there: :func:`robots_in_graph` reads them from the master's topic list,
:func:`next_robot` picks the one after the current one. A single-robot graph (``sim.launch``:
``/executor/status``, no namespace) has no robot to switch to. A replay of a several-robot bag
(``launch/replay.launch planner_robot:=I``) runs no executor: ``rosbag play`` advertises every
topic of the bag from its start, the recorded ``/<ns>/executor/status`` among them, so the bag's
robots are found the same way.
"""

from __future__ import annotations

import re
from typing import Iterable, Optional, Sequence, Tuple

STATUS_TOPIC = "executor/status"
"""A robot is in the graph when its executor publishes this, under its namespace."""

_NS = re.compile(r"^/([A-Za-z][A-Za-z0-9_]*)/" + re.escape(STATUS_TOPIC) + r"$")


def _natural(ns: str) -> Tuple[object, ...]:
    """Sort key: ``tb3_2`` before ``tb3_10`` (digit runs compared as numbers)."""
    return tuple(int(p) if p.isdigit() else p for p in re.split(r"(\d+)", ns))


def robots_in_graph(topics: Iterable[str]) -> Tuple[str, ...]:
    """The robot namespaces with an executor status topic (``/tb3_1/executor/status`` -> ``tb3_1``).

    Args:
        topics: topic names (the master's published topics).

    Returns:
        The namespaces, each once, in natural order; ``()`` for a single-robot graph.
    """
    found = {m.group(1) for m in (_NS.match(t) for t in topics) if m}
    return tuple(sorted(found, key=_natural))


def next_robot(current: str, robots: Sequence[str]) -> Tuple[Optional[str], str]:
    """The robot after ``current`` among ``robots`` (cyclic), and a line for the window.

    Args:
        current: the namespace driven now (``""``: none, the single-robot names).
        robots: the robots of the graph (:func:`robots_in_graph`).

    Returns:
        ``(namespace, message)``; the namespace is None (stay) when there is no other robot.
    """
    if not robots:
        return None, "one robot: no other robot's executor in the graph"
    if current not in robots:
        later = [r for r in robots if current and _natural(r) > _natural(current)]
        target = later[0] if later else robots[0]
    elif len(robots) == 1:
        return None, f"one robot: {current} is the only executor in the graph"
    else:
        target = robots[(list(robots).index(current) + 1) % len(robots)]
    i = list(robots).index(target)
    return target, f"robot {target} ({i + 1} of {len(robots)})"
