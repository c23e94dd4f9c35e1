"""Helpers shared by the graph's rostest nodes (hz, watchdog, shutdown): recording and waiting.

Waits are loops with deadlines on ``time.monotonic()`` (never bare sleeps); receipt times
are monotonic wall time, taken in the subscriber callbacks.
"""
import threading
import time
import xmlrpc.client

import rosgraph
import rospy


class Recorder:
    """Subscribe to a topic and keep ``(receipt_monotonic, msg)`` for every message."""

    def __init__(self, topic, msg_type, queue_size=1000):
        self.lock = threading.Lock()
        self.items = []
        self.sub = rospy.Subscriber(topic, msg_type, self._cb, queue_size=queue_size, tcp_nodelay=True)

    def _cb(self, msg):
        t = time.monotonic()
        with self.lock:
            self.items.append((t, msg))

    def snapshot(self):
        with self.lock:
            return list(self.items)

    def last(self):
        with self.lock:
            return self.items[-1] if self.items else None

    def count(self):
        with self.lock:
            return len(self.items)


def wait_until(cond, timeout_s, step_s=0.01):
    """Poll ``cond()`` until true or ``timeout_s`` elapsed; returns its last value."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not rospy.is_shutdown():
        v = cond()
        if v:
            return v
        time.sleep(step_s)
    return cond()


def is_zero_twist(msg):
    return (msg.linear.x == 0.0 and msg.linear.y == 0.0 and msg.linear.z == 0.0
            and msg.angular.x == 0.0 and msg.angular.y == 0.0 and msg.angular.z == 0.0)


def kill_node(name):
    """What ``rosnode.kill_nodes([name])`` does: ask the node's XML-RPC API to shut down.

    (python3-rosnode is not a dependency; rosgraph is, through rospy.)
    """
    master = rosgraph.Master(rospy.get_name())
    uri = master.lookupNode(name)
    try:
        proxy = xmlrpc.client.ServerProxy(uri)
        code, msg, _ = proxy.shutdown(rospy.get_name(), "killed by the shutdown test")
    except (OSError, xmlrpc.client.ProtocolError) as exc:
        # rospy may close its XML-RPC server before answering: the request was received
        # (the caller checks that the node leaves the graph).
        return True, f"no answer ({exc})"
    return code == 1, msg


class _TimeoutTransport(xmlrpc.client.Transport):
    def make_connection(self, host):
        conn = super().make_connection(host)
        conn.timeout = 1.0
        return conn


def node_alive(name):
    """True when ``name`` is registered and answers ``getPid`` (what ``rosnode ping`` does)."""
    try:
        uri = rosgraph.Master(rospy.get_name()).lookupNode(name)
    except (rosgraph.MasterError, OSError):
        return False
    try:
        code, _, _ = xmlrpc.client.ServerProxy(uri, transport=_TimeoutTransport()).getPid(rospy.get_name())
        return code == 1
    except (OSError, xmlrpc.client.Error):
        return False


def percentile(values, q):
    xs = sorted(values)
    if not xs:
        return float("nan")
    k = (len(xs) - 1) * q / 100.0
    lo = int(k)
    hi = min(lo + 1, len(xs) - 1)
    return xs[lo] + (xs[hi] - xs[lo]) * (k - lo)
