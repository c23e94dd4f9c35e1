"""Helpers shared by the graph's rostest nodes: recording the graph, waiting, checking.

:class:`GraphRecorder` holds a test node's subscriptions: every message of a topic as
``(receipt time, msg)`` (:meth:`GraphRecorder.record`, a :class:`Stream`), the latest value of
another (:meth:`GraphRecorder.keep_latest`; the executor's JSON status by default), or a
handler of the test's own, all with thread-safe snapshots. Receipt times are monotonic wall
time (or the recorder's ``clock``), taken in the subscriber callbacks.

Waits are loops with deadlines on ``time.monotonic()`` (never bare sleeps) that stop early
when rospy shuts down: :func:`wait_until` (a timeout), :meth:`GraphRecorder.wait_until` (an
absolute deadline), :func:`hold` (let a duration pass).
"""
import json
import threading
import time
import xmlrpc.client

import rosgraph
import rospy
from std_msgs.msg import String

STATUS = "/executor/status_json"
"""The executor's whole status dictionary (JSON in a ``std_msgs/String``; ``/executor/status`` is
the typed ``trajectory_tracking/TrackingStatus`` with a subset of its keys)."""
CMD_VEL = "/cmd_vel"
MOCAP_ZB = "/vrpn_client_node/zb/pose"
"""The raw motion capture of the base point (ground truth plus the mocap's noise, no link)."""
LINK_ZB = "/link/zb/pose"
"""The base-point poses the link delivers to the executor."""


class Stream:
    """Every message of one topic as ``(receipt_time, msg)``, in order of receipt; reads are copies."""

    def __init__(self):
        self._lock = threading.Lock()
        self._items = []

    def append(self, t, msg):
        with self._lock:
            self._items.append((t, msg))

    def snapshot(self):
        with self._lock:
            return list(self._items)

    def messages(self):
        """The messages alone, in order of receipt."""
        return [m for _, m in self.snapshot()]

    def last(self):
        with self._lock:
            return self._items[-1] if self._items else None

    def count(self):
        with self._lock:
            return len(self._items)

    def first(self, pred):
        """Receipt time of the first ``(t, msg)`` with ``pred(t, msg)``, or None."""
        return next((t for t, m in self.snapshot() if pred(t, m)), None)


def _status_of(msg):
    return json.loads(msg.data)


class GraphRecorder:
    """A test node's subscriptions to the graph (topics under ``ns``), with thread-safe snapshots.

    Args:
        ns: namespace prefixed to every topic (``"/bad_trajectory"``; ``""``: the root).
        status: keep the latest executor status (``ns + /executor/status_json``, JSON decoded):
            :meth:`status`.
        clock: the receipt time taken in the callbacks (default ``time.monotonic``;
            ``rospy.get_time`` for simulated time).
    """

    def __init__(self, ns="", status=True, clock=time.monotonic):
        self.ns = ns.rstrip("/")
        self.clock = clock
        self.lock = threading.RLock()
        """Held while a latest value or a :meth:`subscribe` handler is updated, and by :meth:`wait_until`."""
        self.subs = []
        self._latest = {}
        if status:
            self.keep_latest(STATUS, String, _status_of)

    def _subscribe(self, topic, msg_type, cb, queue_size, tcp_nodelay):
        self.subs.append(rospy.Subscriber(self.ns + topic, msg_type, cb, queue_size=queue_size,
                                          tcp_nodelay=tcp_nodelay))

    def subscribe(self, topic, msg_type, handler, queue_size, tcp_nodelay=False):
        """Call ``handler(receipt_time, msg)`` under :attr:`lock` for every message of ``ns + topic``."""
        def cb(msg):
            t = self.clock()
            with self.lock:
                handler(t, msg)

        self._subscribe(topic, msg_type, cb, queue_size, tcp_nodelay)

    def record(self, topic, msg_type, queue_size=1000, tcp_nodelay=True):
        """Keep every message of ``ns + topic`` (a lock of its own); returns its :class:`Stream`."""
        stream = Stream()
        self._subscribe(topic, msg_type, lambda msg: stream.append(self.clock(), msg), queue_size,
                        tcp_nodelay)
        return stream

    def keep_latest(self, topic, msg_type, convert=None, queue_size=10):
        """Keep the latest message of ``ns + topic`` (``convert(msg)`` when given): :meth:`latest`."""
        def handler(_t, msg):
            self._latest[topic] = msg if convert is None else convert(msg)

        self.subscribe(topic, msg_type, handler, queue_size)

    def latest(self, topic, default=None):
        with self.lock:
            return self._latest.get(topic, default)

    def status(self):
        """A copy of the latest executor status (``{}`` before the first)."""
        with self.lock:
            return dict(self._latest.get(STATUS) or {})

    def wait_state(self, state, deadline):
        """Wait until the executor's status says ``state`` (monotonic ``deadline``); True when it did."""
        return self.wait_until(lambda: self.status().get("state") == state, deadline)

    def wait_until(self, cond, deadline, step_s=0.05):
        """Poll ``cond()`` (under :attr:`lock`) until true or the monotonic ``deadline``; True if it held."""
        def locked():
            with self.lock:
                return cond()

        return bool(wait_until(locked, deadline - time.monotonic(), step_s))


def wait_until(cond, timeout_s, step_s=0.01):
    """Poll ``cond()`` until true or ``timeout_s`` elapsed; returns its last value."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not rospy.is_shutdown():
        v = cond()
        if v:
            return v
        time.sleep(step_s)
    return cond()


def hold(duration_s, since=None):
    """Let ``duration_s`` pass from ``since`` (a monotonic time; default now), on a deadline."""
    t0 = time.monotonic() if since is None else since
    wait_until(lambda: time.monotonic() - t0 >= duration_s, duration_s + 1.0, 0.05)


def is_zero_twist(msg):
    return (msg.linear.x == 0.0 and msg.linear.y == 0.0 and msg.linear.z == 0.0
            and msg.angular.x == 0.0 and msg.angular.y == 0.0 and msg.angular.z == 0.0)


def wait_tracking(cmd, wait_s, warmup_s=0.0):
    """Wait (at most ``wait_s``) for a non-zero command on ``cmd`` (a :class:`Stream` of Twist).

    Then, when there is one, until it is ``warmup_s`` old. Returns its receipt time, or None.
    """
    first = wait_until(lambda: cmd.first(lambda _t, m: not is_zero_twist(m)), wait_s, 0.05)
    if first is not None and warmup_s > 0.0:
        hold(warmup_s, since=first)
    return first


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


def connected_service_proxy(name, srv_type, timeout_s=20.0):
    """A persistent ``rospy.ServiceProxy`` of ``name``, its connection opened now.

    A plain proxy looks the service up at the master and connects at every call (tens to
    hundreds of ms on a loaded host); this one pays that here, so a later call is one round
    trip on an open socket (for a call that must land at a given time, e.g. a start under
    simulated time). Falls back to connecting at the first call if rospy's internals differ.
    """
    rospy.wait_for_service(name, timeout=timeout_s)
    proxy = rospy.ServiceProxy(name, srv_type, persistent=True)
    try:
        from rospy.impl.tcpros_service import TCPROSTransport

        uri = proxy._get_service_uri(proxy.request_class())
        host, port = rospy.core.parse_rosrpc_uri(uri)
        transport = TCPROSTransport(proxy.protocol, proxy.resolved_name)
        transport.buff_size = proxy.buff_size
        transport.connect(host, port, uri)
        proxy.transport = transport
    except (AttributeError, ImportError, TypeError):
        pass
    return proxy


class _TimeoutTransport(xmlrpc.client.Transport):
    def make_connection(self, host):
        conn = super().make_connection(host)
        conn.timeout = 1.0
        return conn


def outbound_connections(node):
    """``(topic, subscriber)`` pairs ``node`` publishes to over a live connection (its getBusInfo)."""
    try:
        uri = rosgraph.Master(rospy.get_name()).lookupNode(node)
        code, _, info = xmlrpc.client.ServerProxy(uri, transport=_TimeoutTransport()).getBusInfo(
            rospy.get_name())
    except (rosgraph.MasterError, OSError, xmlrpc.client.Error):
        return set()
    if code != 1:
        return set()
    # rows: [id, peer, direction, transport, topic, connected, ...]
    return {(row[4], row[1]) for row in info
            if len(row) >= 5 and row[2] == "o" and (len(row) < 6 or bool(row[5]))}


def find_service(node, suffix):
    """The name of a service of ``node`` ending with ``suffix`` (master's system state), or None."""
    try:
        _pubs, _subs, services = rosgraph.Master(rospy.get_name()).getSystemState()
    except (rosgraph.MasterError, OSError):
        return None
    return next((name for name, providers in services if name.endswith(suffix) and node in providers), None)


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
