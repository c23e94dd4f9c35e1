"""ROS node ``link``: the imperfect channel between the motion capture and the executor.

A thin wrapper over :class:`trajectory_tracking.link_core.LinkCore` (in-process delay, jitter,
drops; no netem). Subscribes the raw poses ``zb_topic`` and ``zc_topic``
(geometry_msgs/PoseStamped, tcp_nodelay, queue 10: the link itself never loses a sample) and, in
``on_request`` mode, ``link/request`` (std_msgs/Header: "send me the current sample"; the
executor's requests, for a controller that triggers its measurements). Publishes the delivered
samples, untouched (the header stamp stays the measurement time, so the executor compensates the
age), on ``link/zb/pose`` and ``link/zc/pose``, and ``link/transmissions`` (std_msgs/UInt32,
latched: cumulative number of ``zb`` samples delivered, published on every delivery and at 1 Hz),
and ``link/heartbeat`` (std_msgs/UInt32, a sequence number from 1, ``~heartbeat_rate_hz`` when
``~heartbeat``: sent through the same delay/jitter/drop model, so a dead link silences it; the
dead-link watchdog of an executor whose controller triggers; 8 bytes per message on the wire, not
a transmission).

With no delay and no jitter a sample is forwarded in its arrival callback (no added latency);
otherwise a delivery thread sleeps until the next due time (wall clock, monotonic).

``~mode: auto`` (the default) is the mode ``~controller`` (the executor's, a registry name)
needs: ``on_request`` when its ``Measures`` trigger, else ``stream``
(:func:`trajectory_tracking.link_core.resolve_mode`).

Parameters: private, declared in :mod:`trajectory_tracking.params` (``LINK``) and
documented, each with its default, unit, range and meaning, in ``config/link.yaml``.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import Dict

import rospy
from geometry_msgs.msg import PoseStamped
from std_msgs.msg import Header, UInt32

from trajectory_tracking.link_core import LinkCore, resolve_mode
from trajectory_tracking.nodes.common import get_param, run_node
from trajectory_tracking.params import declared

PARAMS = declared("link")
"""The node's parameters (names, defaults, ranges; meanings in ``config/link.yaml``)."""


class LinkNode:
    """The node (see the module docstring)."""

    def __init__(self) -> None:
        mode = resolve_mode(get_param(PARAMS["mode"]), get_param(PARAMS["controller"]))
        seed = get_param(PARAMS["seed"])
        self.core = LinkCore(
            delay_s=get_param(PARAMS["delay_s"]),
            jitter_s=get_param(PARAMS["jitter_s"]),
            drop_probability=get_param(PARAMS["drop_probability"]),
            seed=None if seed < 0 else seed, mode=mode)
        zb_topic = get_param(PARAMS["zb_topic"])
        zc_topic = get_param(PARAMS["zc_topic"])
        count_rate = get_param(PARAMS["transmissions_rate_hz"])
        self.cond = threading.Condition()
        self.pubs: Dict[str, rospy.Publisher] = {
            "zb": rospy.Publisher("link/zb/pose", PoseStamped, queue_size=10, tcp_nodelay=True),
            "zc": rospy.Publisher("link/zc/pose", PoseStamped, queue_size=10, tcp_nodelay=True),
        }
        self.count_pub = rospy.Publisher("link/transmissions", UInt32, queue_size=1, latch=True)
        hb_rate = get_param(PARAMS["heartbeat_rate_hz"])
        self.hb_period = 1.0 / hb_rate if get_param(PARAMS["heartbeat"]) else None
        self.hb_seq = 0
        self.hb_next = time.monotonic()
        self.pubs["heartbeat"] = rospy.Publisher("link/heartbeat", UInt32, queue_size=10, tcp_nodelay=True)
        self.count_pub.publish(UInt32(0))
        # queue 10, not 1: the link is the channel, it must not lose samples itself (two frames
        # can arrive back to back after a scheduling stall); only drop_probability drops.
        rospy.Subscriber(zb_topic, PoseStamped, self.on_pose, callback_args="zb", queue_size=10,
                         tcp_nodelay=True)
        rospy.Subscriber(zc_topic, PoseStamped, self.on_pose, callback_args="zc", queue_size=10,
                         tcp_nodelay=True)
        rospy.Subscriber("link/request", Header, self.on_request, queue_size=10, tcp_nodelay=True)
        self.thread = threading.Thread(target=self.deliver_loop, name="link_delivery", daemon=True)
        self.thread.start()
        self.timer = rospy.Timer(rospy.Duration(1.0 / count_rate), self.on_count_timer, reset=True)
        rospy.on_shutdown(self.on_shutdown)
        rospy.loginfo("link: mode %s, delay %.3f s, jitter %.3f s, drop %.3f; %s, %s -> link/{zb,zc}/pose;"
                      " heartbeat %s", mode, self.core.delay_s, self.core.jitter_s,
                      self.core.drop_probability, zb_topic, zc_topic,
                      f"{1.0 / self.hb_period:g} Hz" if self.hb_period else "off")

    def on_pose(self, msg: PoseStamped, key: str) -> None:
        """A raw sample: hand it to the core; publish what is due now, wake the delivery thread."""
        with self.cond:
            now = time.monotonic()
            self.core.offer(key, msg, now)
            out = self.core.due(now) if self.core.is_immediate else []
            self.cond.notify()
        self.publish(out)

    def on_request(self, _msg: Header) -> None:
        """A request from the executor (on_request mode)."""
        with self.cond:
            now = time.monotonic()
            self.core.request(now)
            out = self.core.due(now) if self.core.is_immediate else []
            self.cond.notify()
        self.publish(out)

    def publish(self, out: list) -> None:
        """Publish delivered samples, then the transmission count if zb samples were among them.

        Once shutdown has begun (rospy closes the publishers before ``is_shutdown()`` turns
        true, so ``is_shutdown_requested()`` is the test) the samples of a callback, timer or the
        delivery thread still running are dropped quietly; a closed publisher before is an error.
        """
        if not out:
            return
        try:
            for key, msg in out:
                self.pubs[key].publish(msg)
            if any(key == "zb" for key, _ in out):
                self.count_pub.publish(UInt32(self.core.transmissions))
        except rospy.ROSException:
            if not rospy.core.is_shutdown_requested():  # closed while shutting down: not an error
                raise

    def _send_heartbeat(self, now: float) -> None:
        """Hand the heartbeat due at ``now`` to the channel (under ``cond``); never a burst after a stall."""
        if self.hb_period is None or now < self.hb_next:
            return
        self.hb_seq += 1
        self.core.heartbeat(UInt32(self.hb_seq), now)
        self.hb_next += self.hb_period
        if self.hb_next <= now:
            self.hb_next = now + self.hb_period

    def deliver_loop(self) -> None:
        """Delivery thread: send the heartbeats, sleep until the next due sample, publish it."""
        while not rospy.is_shutdown():
            with self.cond:
                now = time.monotonic()
                self._send_heartbeat(now)
                nxt = self.core.next_due()
                if self.hb_period is not None:
                    nxt = self.hb_next if nxt is None else min(nxt, self.hb_next)
                if nxt is None or nxt > now:
                    self.cond.wait(0.2 if nxt is None else min(0.2, nxt - now))
                    now = time.monotonic()
                    self._send_heartbeat(now)
                out = self.core.due(now)
            self.publish(out)

    def on_count_timer(self, _event: rospy.timer.TimerEvent) -> None:
        """Republish the cumulative count at ``transmissions_rate_hz`` (quietly nothing after shutdown)."""
        try:
            self.count_pub.publish(UInt32(self.core.transmissions))
        except rospy.ROSException:
            if not rospy.core.is_shutdown_requested():  # closed while shutting down: not an error
                raise

    def on_shutdown(self) -> None:
        """Log the communication statistics."""
        s = self.core.stats
        rospy.loginfo("link: delivered %s, dropped %d, requests %d, received %s; heartbeats sent %d,"
                      " dropped %d", dict(s.delivered), s.dropped, s.requests, dict(s.received),
                      s.heartbeats_sent, s.heartbeats_dropped)


def _body() -> None:
    LinkNode()
    rospy.spin()


def main() -> int:
    """Entry point of ``scripts/link``."""
    return run_node("link", _body, declarations=PARAMS.values())


if __name__ == "__main__":
    sys.exit(main())
