#!/usr/bin/env python3
"""A burst of fresh PoseStamped poses from several publisher processes (the rate contract's tests).

One Python ``rospy.Publisher`` offers 2,000–5,000 poses a second, so :func:`offer_burst` starts
``processes`` publisher processes (each its own node and connection to the subscriber), which
pre-serialize their share of the ``n`` messages and wait for the subscriber's connection; once
all are ready the caller gives them a common start time (each writes it into its messages'
stamps), and each writes each message at its due time ``start + 0.98 k burst_s / n`` (the messages
due together go out in one socket write, each still its own TCPROS message), straight
to the connection (``rospy`` internals: the publisher's transports), so that a queue cannot
drop them unseen. Each process reports the messages it really wrote and when; the caller
counts those written within ``[start, start + burst_s]``: the offered count.

The poses are copies of ``base`` stamped at their due times (interleaved between the
processes, so the stamps increase in the order they are due, and none is in the future).

    ./rosenv python test/rostest/pose_burst.py '{"topic": ..., ...}'   # one process (internal)
"""
import io
import json
import struct
import subprocess
import sys
import time

import rospy
from geometry_msgs.msg import PoseStamped
from rospy.msg import serialize_message

READY_TIMEOUT_S = 30.0
"""Time the processes get to start, connect and pre-serialize [s]."""
SPAN_MARGIN = 0.02
"""The messages are due over ``(1 - SPAN_MARGIN) burst_s``, so the last writes end within it."""
START_AHEAD_S = 0.3
"""The common start, after the last process is ready [s]."""


def _publisher(spec):
    """One process: returns {"index", "written", "writes": [[wall time, messages], ...], "connected"}."""
    rospy.init_node(f"pose_burst_{spec['index']}", anonymous=True, disable_signals=True)
    pub = rospy.Publisher(spec["topic"], PoseStamped, queue_size=None, tcp_nodelay=True)
    n, count, i0 = spec["n"], spec["count"], spec["index"]
    span = (1.0 - SPAN_MARGIN) * spec["burst_s"]
    offsets = [(k * count + i0) * span / n for k in range(len(range(i0, n, count)))]
    frames = []
    buf = io.BytesIO()
    for k in range(len(offsets)):  # the stamps (bytes 8-16: after the length and seq) set later
        msg = PoseStamped()
        msg.header.frame_id = spec["frame_id"]
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = spec["position"]
        o = msg.pose.orientation
        o.x, o.y, o.z, o.w = spec["orientation"]
        serialize_message(buf, k, msg)
        frames.append(bytearray(buf.getvalue()))
        buf.seek(0)
        buf.truncate(0)
    deadline = time.time() + READY_TIMEOUT_S
    while pub.get_num_connections() == 0 and time.time() < deadline:
        time.sleep(0.01)
    connected = pub.get_num_connections() > 0
    print("READY", flush=True)
    start = float(sys.stdin.readline())
    due = [start + off for off in offsets]
    for frame, t in zip(frames, due):
        stamp = rospy.Time.from_sec(t)
        struct.pack_into("<II", frame, 8, stamp.secs, stamp.nsecs)
    conns = [getattr(c, "_connection", c) for c in list(pub.impl.connections)]  # unwrap a queue
    written, writes, k = 0, [], 0
    while k < len(frames):
        now = time.time()
        j = k
        while j < len(frames) and due[j] <= now:
            j += 1
        if j == k:
            time.sleep(1e-4)  # the next one is not due yet
            continue
        data = b"".join(frames[k:j])
        ok = False
        for c in conns:
            try:
                c.write_data(data)
                ok = True
            except Exception:  # a closed connection: what it did not take is not counted
                pass
        if ok:
            written += j - k
            writes.append([time.time(), j - k])
        k = j
    return {"index": i0, "written": written, "writes": writes, "connected": connected and bool(conns)}


def offer_burst(topic, base, n, burst_s, processes, timeout_s=30.0):
    """Offer ``n`` fresh copies of ``base`` within ``burst_s`` from ``processes`` processes.

    Returns:
        (start wall time, offered: the messages whose write ended within ``[start, start +
        burst_s]``, the per-process reports: ``written`` (all), ``offered``, ``connected``).
    """
    p, o = base.pose.position, base.pose.orientation
    procs = []
    for i in range(processes):
        spec = {"topic": topic, "n": int(n), "count": processes, "index": i, "burst_s": burst_s,
                "frame_id": base.header.frame_id, "position": [p.x, p.y, p.z],
                "orientation": [o.x, o.y, o.z, o.w]}
        procs.append(subprocess.Popen([sys.executable, __file__, json.dumps(spec)], stdin=subprocess.PIPE,
                                      stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True))
    for pr in procs:  # each: READY once it is connected (or gave up), its messages built
        pr.stdout.readline()
    start = time.time() + START_AHEAD_S
    for pr in procs:
        try:
            pr.stdin.write(f"{start!r}\n")
            pr.stdin.flush()
        except OSError:
            pass
    reports = []
    for pr in procs:
        try:
            out, _ = pr.communicate(timeout=timeout_s)
            reports.append(json.loads(out.strip().splitlines()[-1]))
        except (subprocess.TimeoutExpired, ValueError, IndexError) as exc:
            pr.kill()
            reports.append({"written": 0, "error": f"{type(exc).__name__}: {exc}"})
    for r in reports:
        r["offered"] = sum(c for t, c in r.pop("writes", []) if start <= t <= start + burst_s)
    return start, sum(r["offered"] for r in reports), reports


if __name__ == "__main__":
    print(json.dumps(_publisher(json.loads(sys.argv[1]))), flush=True)
