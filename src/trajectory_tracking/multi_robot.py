"""Several robots in one graph: the naming rules (pure, no ROS).

``launch/multi.launch`` runs one robot per namespace ``tb3_0``, ``tb3_1``, ... (robot_sim, link
and executor of each in its namespace, so their relative topics are ``/tb3_0/cmd_vel``,
``/tb3_0/link/zb/pose``, ``/tb3_0/executor/status``, ...) with ONE ``mocap_sim``, which publishes
the bodies of every robot. The rules, in one place:

- a robot's mocap body ``zb`` is the body ``<ns>/zb``: topic ``/vrpn_client_node/<ns>/zb/pose``,
  TF child frame ``<ns>/zb`` (:func:`body_name`);
- a robot's frames are tf_prefix-style, ``<ns>/odom``, ``<ns>/base_footprint``
  (:func:`frame_name`); ``world`` stays the one shared frame;
- a bag's topics belong to the robot whose namespace is their first component
  (:func:`namespace_of`); :func:`robot_view` gives one robot's topics under their single-robot
  names, so that ``report`` analyses each robot as a single-robot run.

An empty namespace is the single-robot graph of ``sim.launch``: every name as it always was.
"""

from __future__ import annotations

import re
from dataclasses import replace
from typing import Iterable, List, Optional, Sequence, Tuple

from trajectory_tracking.bag_base import BagData
from trajectory_tracking.errors import ParameterError

ROBOT_PREFIX = "tb3_"
"""The namespaces of multi.launch: ``tb3_0``, ``tb3_1``, ..."""

MOCAP_PREFIX = "/vrpn_client_node"
"""Where the motion capture's bodies are (``mocap_sim``'s and ``vrpn_client_ros``' ``topic_prefix``)."""

MAX_ROBOTS = 4
"""The most robots multi.launch starts (roslaunch has no loops: one include per robot)."""

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


def robot_namespace(index: int) -> str:
    """The namespace of robot ``index`` in multi.launch (``tb3_<index>``)."""
    return f"{ROBOT_PREFIX}{index}"


def parse_namespaces(text: str, what: str = "robot_namespaces") -> Tuple[str, ...]:
    """The robot namespaces of a space- or comma-separated list (``""``: none, one robot).

    Args:
        text: e.g. ``"tb3_0 tb3_1"``.
        what: the parameter's name, for the error.

    Returns:
        The namespaces, in order.

    Raises:
        ParameterError: a name that is not a plain ROS name (letters, digits, ``_``, starting with
            a letter; no ``/``), or a name given twice.
    """
    names = tuple(n for n in re.split(r"[\s,]+", text.strip()) if n)
    for n in names:
        if not _NAME.match(n):
            raise ParameterError(f"{what}: {n!r} is not a plain ROS name (letters, digits, _; "
                                 f"starting with a letter), in {text!r}")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ParameterError(f"{what}: {', '.join(dup)} given twice, in {text!r}")
    return names


def body_name(ns: str, body: str) -> str:
    """The mocap body ``body`` of the robot in namespace ``ns`` (``ns/body``; ``body`` alone for ``""``)."""
    return f"{ns}/{body}" if ns else body


def frame_name(ns: str, frame: str) -> str:
    """The TF frame ``frame`` of the robot in ``ns``, tf_prefix-style (``ns/frame``; ``frame`` for ``""``)."""
    return f"{ns}/{frame}" if ns else frame


def topic_in(ns: str, topic: str) -> str:
    """``topic`` resolved in namespace ``ns`` as rospy would (a global ``/topic`` stays as it is)."""
    if not ns or topic.startswith("/"):
        return topic
    return f"/{ns}/{topic}"


def namespace_of(topic: str, namespaces: Sequence[str]) -> str:
    """The robot namespace among ``namespaces`` that ``topic`` belongs to (``""``: none).

    A topic ``/tb3_0/...`` belongs to ``tb3_0``; so does the mocap body topic
    ``/vrpn_client_node/tb3_0/zb/pose``.
    """
    parts = [p for p in topic.split("/") if p]
    for ns in namespaces:
        if parts[:1] == [ns] or (len(parts) > 2 and parts[1] == ns):
            return ns
    return ""


def robot_topic(ns: str, topic: str) -> str:
    """The topic of robot ``ns`` that is ``topic`` in a single-robot graph.

    ``/cmd_vel`` -> ``/tb3_0/cmd_vel``; a mocap body ``/vrpn_client_node/zb/pose`` ->
    ``/vrpn_client_node/tb3_0/zb/pose``; ``""``: ``topic`` itself.
    """
    if not ns:
        return topic
    parts = [p for p in topic.split("/") if p]
    if len(parts) > 2 and parts[0] == MOCAP_PREFIX.strip("/"):
        return "/" + "/".join([parts[0], ns, *parts[1:]])
    return "/" + "/".join([ns, *parts])


def bag_robots(topics: Iterable[str]) -> Tuple[str, ...]:
    """The robot namespaces of a bag: those with a ``/<ns>/executor/reference`` topic (sorted).

    A single-robot bag (``/executor/reference`` at the root) gives ``()``.
    """
    found = set()
    for t in topics:
        parts = [p for p in t.split("/") if p]
        if len(parts) == 3 and parts[1:] == ["executor", "reference"] and _NAME.match(parts[0]):
            found.add(parts[0])
    return tuple(sorted(found))


def robot_view(bag: BagData, ns: str) -> BagData:
    """Robot ``ns``'s topics of a several-robot bag under their single-robot names.

    The bag's start and end stay the whole bag's (one clock); topics of other robots are left
    out, shared ones (``/tf``, ...) kept. ``""``: ``bag`` itself.
    """
    if not ns:
        return bag
    back = {robot_topic(ns, t): t for t in _single_names(bag, ns)}
    robots = tuple(set(bag_robots(bag.counts)) | {ns})

    def name(t: str) -> Optional[str]:
        if t in back:
            return back[t]
        return None if namespace_of(t, robots) else t  # another robot's: left out

    data = {}
    for t, d in bag.data.items():
        n = name(t)
        if n is not None:
            data[n] = replace(d, topic=n)
    keep = {n: t for t in bag.counts for n in [name(t)] if n is not None}
    return BagData(path=f"{bag.path} [{ns}]", start=bag.start, end=bag.end,
                   types={n: bag.types[t] for n, t in keep.items() if t in bag.types},
                   counts={n: bag.counts[t] for n, t in keep.items()}, data=data,
                   dropped={back.get(t, t): c for t, c in bag.dropped.items()})


def _single_names(bag: BagData, ns: str) -> List[str]:
    """The single-robot names of ``ns``'s topics in ``bag``."""
    out = []
    for t in bag.counts:
        parts = [p for p in t.split("/") if p]
        if parts[:1] == [ns]:
            out.append("/" + "/".join(parts[1:]))
        elif len(parts) > 2 and parts[0] == MOCAP_PREFIX.strip("/") and parts[1] == ns:
            out.append("/" + "/".join([parts[0], *parts[2:]]))
    return out
