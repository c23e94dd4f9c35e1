"""ROS node ``wait_nodes``: exits once every node it watches has exited (a required one ends a launch).

roslaunch ends a launch when a *required* node exits, never when *all* of some nodes have:
``multi.launch`` starts its executors not required (the first to finish must not stop the other
robots) and this node required, watching them (``nodes``: ``"/tb3_0/executor /tb3_1/executor"``),
so the launch ends when the last executor has printed its summary and exited.

Every ``poll_s`` it asks the master for each node (``lookupNode``) and the node itself whether it
is alive (``getPid``, what ``rosnode ping`` does; a killed node's registration can outlive it). A
node is done once it was seen alive and is not any more, or was never seen within
``start_timeout_s`` (it failed before registering: roslaunch has printed why). Then one line
names the nodes and the node exits 0.

Parameters: private, declared in :mod:`trajectory_tracking.params` (``WAIT_NODES``) and
documented, each with its default, unit, range and meaning, in ``config/wait_nodes.yaml``.
"""

from __future__ import annotations

import socket
import sys
import time
import xmlrpc.client
from typing import Any, Set

import rosgraph
import rospy

from trajectory_tracking.errors import ParameterError
from trajectory_tracking.nodes.common import get_param, run_node
from trajectory_tracking.params import declared

PARAMS = declared("wait_nodes")
"""The node's parameters (names, defaults, ranges; meanings in ``config/wait_nodes.yaml``)."""

CALL_TIMEOUT_S = 1.0
"""How long one XML-RPC call to a watched node may take [s] (a hung node counts as alive)."""


class _Timeout(xmlrpc.client.Transport):
    """An XML-RPC transport whose connections time out after :data:`CALL_TIMEOUT_S`."""

    def make_connection(self, host: Any) -> Any:
        conn = super().make_connection(host)
        conn.timeout = CALL_TIMEOUT_S
        return conn


def alive(master: rosgraph.Master, name: str) -> bool:
    """``name`` is registered and answers ``getPid`` (a call that times out: busy, alive)."""
    try:
        uri = master.lookupNode(name)
    except (rosgraph.MasterError, OSError):
        return False
    try:
        reply: Any = xmlrpc.client.ServerProxy(uri, transport=_Timeout()).getPid(rospy.get_name())
        return bool(reply[0] == 1)
    except socket.timeout:
        return True
    except (OSError, xmlrpc.client.Error):
        return False


def _body() -> None:
    names = get_param(PARAMS["nodes"]).split()
    if not names:
        raise ParameterError("~nodes: no node to wait for (space-separated node names)")
    poll_s = get_param(PARAMS["poll_s"])
    start_timeout_s = get_param(PARAMS["start_timeout_s"])
    master = rosgraph.Master(rospy.get_name())
    t0 = time.monotonic()
    seen: Set[str] = set()
    rospy.loginfo("wait_nodes: the launch ends when %s have exited", ", ".join(names))
    while not rospy.is_shutdown():
        up = {n for n in names if alive(master, n)}
        seen |= up
        late = time.monotonic() - t0 > start_timeout_s
        if not up and (late or seen == set(names)):
            never = [n for n in names if n not in seen]
            rospy.loginfo("wait_nodes: %s exited%s: ending", ", ".join(sorted(seen)) or "none",
                          f" ({', '.join(never)} never seen)" if never else "")
            return
        time.sleep(poll_s)  # wall clock: a paused simulated clock must not hold the end


def main() -> int:
    """Entry point of ``scripts/wait_nodes``."""
    return run_node("wait_nodes", _body, declarations=PARAMS.values())


if __name__ == "__main__":
    sys.exit(main())
