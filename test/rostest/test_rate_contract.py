#!/usr/bin/env python3
"""rostest: the command rate follows its own clock, never the pose rate (the rate contract).

1. Waits (deadline ~wait_s) for the executor to be tracking under the 240 Hz mocap of the
   launch, then records ~duration_s: every 1 s window holds at most floor((1 + ~max_share)
   ~cmd_hz) ticks. The long-run rate is the executor's own, between two of its statuses
   (``commands`` over ``ros_time``): at most ~cmd_hz (1 + ~rate_tolerance), and at least
   ~cmd_hz (1 - ~rate_tolerance) once the ticks a stall of the host swallowed are counted back
   from the loop's own figures: those dropped (``loop_dropped_ticks``) and those still owed (its
   backlog, ``loop_behind_ms``, which the cap lets it make up at about one spare tick a second:
   a 150 ms freeze is 18 ticks owed for some 16 s, longer than the window); and the ticks not
   sent are at most those the loop saw a stall swallow (``loop_stalled_ticks``, plus the
   tolerance). The cmd_vel receipt rate is printed beside.
2. Offers ~burst_poses fresh poses within ~burst_s on the executor's pose topic (copies of
   the latest delivered pose, stamped at their due times, so that every gate takes them) from
   ~burst_publishers processes (``pose_burst.py``: one Python publisher manages 2,000-5,000 a
   second); counts what they really wrote within ~burst_s (the offered count) and, when a
   loaded host kept them below ~burst_poses, offers the burst again, at most ~burst_attempts
   times (each attempt printed; the host, not the executor, failing to offer is the last
   attempt's assertion). After the full burst it records ~after_s more: the executor accepted
   at least ~min_accepted of them (its status) and every 1 s window over the attempts still
   holds at most floor((1 + ~max_share) ~cmd_hz) ticks.

The ticks are counted on the executor's own stamps (``/executor/tick``, one per ``cmd_vel``),
so the test's receipt times (which a host freeze bunches) do not count; a stamp is the clock
read inside the tick, up to ~stamp_jitter_s after the tick's time the cap is kept on, so the
windows are ``1 s - ~stamp_jitter_s`` long. The cmd_vel receipt counts are printed too.
Prints MEASURED lines.
"""
import math
import sys
import time
import unittest

import rospy
import rostest
from geometry_msgs.msg import PoseStamped, Twist
from graph_test_util import CMD_VEL, LINK_ZB, GraphRecorder, hold, wait_tracking
from pose_burst import offer_burst
from std_msgs.msg import Header

PKG = "trajectory_tracking"


def max_in_window(times, window_s):
    """The most of ``times`` (sorted) in any half-open window ``[s, s + window_s)``."""
    best, j = 0, 0
    for i, t in enumerate(times):
        while j < len(times) and times[j] < t + window_s:
            j += 1
        best = max(best, j - i)
    return best


def loop_account(s0, s1, cmd_hz):
    """The executor's tick count between two statuses, and where the ticks it did not send went.

    ``sent``: its ``commands`` over ``ros_time``; ``dropped``: by resyncs (``loop_dropped_ticks``);
    ``owed``: the loop's backlog behind its grid (``loop_behind_ms``, in ticks), which the rate cap
    lets it make up at about one spare tick a second; ``stalled``: the grid slots that passed
    while the loop was stalled (``loop_stalled_ticks``). ``accounted``: the rate had no tick been
    lost (sent, plus dropped, plus the backlog's growth, per second); ``lost``: the nominal ticks
    of the span minus those sent.
    """
    def get(s, k):
        return float(s.get(k) or 0)

    span = get(s1, "ros_time") - get(s0, "ros_time")
    sent = int(get(s1, "commands") - get(s0, "commands"))
    dropped = int(get(s1, "loop_dropped_ticks") - get(s0, "loop_dropped_ticks"))
    o0, o1 = (get(s, "loop_behind_ms") * 1e-3 * cmd_hz for s in (s0, s1))
    return {"span": span, "sent": sent, "rate": sent / span, "dropped": dropped, "owed0": o0, "owed1": o1,
            "stalled": int(get(s1, "loop_stalled_ticks") - get(s0, "loop_stalled_ticks")),
            "caught_up": int(get(s1, "loop_caught_up_ticks") - get(s0, "loop_caught_up_ticks")),
            "accounted": (sent + dropped + o1 - o0) / span, "lost": cmd_hz * span - sent}


class RateContract(unittest.TestCase):
    def test_rate_contract(self):
        p = {k: float(rospy.get_param("~" + k, d)) for k, d in [
            ("cmd_hz", 120.0), ("max_share", 0.01), ("rate_tolerance", 0.01), ("duration_s", 10.0),
            ("burst_poses", 10000), ("burst_s", 1.0), ("burst_publishers", 3), ("after_s", 2.0),
            ("min_accepted", 1000), ("stamp_jitter_s", 0.005), ("wait_s", 20.0), ("burst_attempts", 3)]}
        window = 1.0 - p["stamp_jitter_s"]
        limit = math.floor((1.0 + p["max_share"]) * p["cmd_hz"] + 1e-9)
        graph = GraphRecorder()
        cmd = graph.record(CMD_VEL, Twist)
        ticks = graph.record("/executor/tick", Header)
        delivered = graph.record(LINK_ZB, PoseStamped)
        self.assertIsNotNone(wait_tracking(cmd, p["wait_s"]), "executor not tracking")

        def stamps(t0, t1):
            return sorted(m.stamp.to_sec() for _, m in ticks.snapshot() if t0 <= m.stamp.to_sec() < t1)

        def receipts(t0, t1):
            return [t for t, _ in cmd.snapshot() if t0 <= t < t1]

        # 1. the 240 Hz mocap
        s0 = graph.status()
        w0 = rospy.get_time()
        m0 = time.monotonic()
        hold(p["duration_s"], since=m0)
        w1 = rospy.get_time()
        # a status computed after w1 (one is sent every 0.1 s): the counters of the same tick
        self.assertTrue(graph.wait_until(lambda: graph.status().get("ros_time", 0.0) >= w1,
                                         time.monotonic() + 2.0), "no executor status after the window")
        s1 = graph.status()
        st = stamps(w0, w1)
        rc = receipts(m0, time.monotonic())
        receipt_rate = (len(rc) - 1) / (rc[-1] - rc[0])
        worst = max_in_window(st, window)
        poses = [t for t, _ in delivered.snapshot() if m0 <= t]
        acc = loop_account(s0, s1, p["cmd_hz"])
        err = 100 * (acc["rate"] - p["cmd_hz"]) / p["cmd_hz"]
        print(f"MEASURED 240 Hz mocap: poses delivered {len(poses) / p['duration_s']:.1f} Hz, ticks "
              f"{acc['rate']:.3f} Hz by the executor's count ({acc['sent']} commands in {acc['span']:.2f} s; "
              f"target {p['cmd_hz']:g}, error {err:+.2f} %), cmd_vel receipts {receipt_rate:.3f} Hz; "
              f"worst 1 s window {worst} ticks (limit {limit}) of {len(st)} stamps, cmd_vel receipts "
              f"{max_in_window(rc, 1.0)} in their worst 1 s; not sent {acc['lost']:.1f} ticks: stalls "
              f"swallowed {acc['stalled']} slots, {acc['caught_up']} caught up, {acc['dropped']} dropped, "
              f"owed {acc['owed0']:.1f} then {acc['owed1']:.1f} (loop_behind_ms); "
              f"sent + dropped + owed growth {acc['accounted']:.2f} per s", flush=True)
        self.assertLessEqual(worst, limit, "the rate cap: a 1 s window under the 240 Hz mocap")
        self.assertLessEqual(acc["rate"], (1.0 + p["rate_tolerance"]) * p["cmd_hz"],
                             "the long-run rate above its tolerance")
        # below the rate only by the ticks the host's stalls swallowed: every tick not sent is
        # still owed or was dropped (the grid kept its rate), and a stall took its slot (counted)
        self.assertGreaterEqual(acc["accounted"], (1.0 - p["rate_tolerance"]) * p["cmd_hz"],
                                "the long-run rate below its tolerance, the owed and dropped ticks counted")
        self.assertLessEqual(acc["lost"], acc["stalled"] + p["rate_tolerance"] * p["cmd_hz"] * acc["span"],
                             "ticks not sent that no stall of the loop accounts for")

        # 2. the burst: offered again (bounded) while a loaded host cannot write it in time
        last = delivered.last()
        self.assertIsNotNone(last, "no pose delivered")
        base = last[1]
        status0 = graph.status()
        n = int(p["burst_poses"])
        first_start = None
        for attempt in range(1, int(p["burst_attempts"]) + 1):
            accepted0 = graph.status().get("poses_accepted", 0)
            start, offered, reports = offer_burst(LINK_ZB, base, n, p["burst_s"], int(p["burst_publishers"]))
            first_start = start if first_start is None else first_start
            per = [(r.get("offered"), r.get("written"), r.get("connected")) for r in reports]
            print(f"MEASURED burst attempt {attempt} of {int(p['burst_attempts'])}: {offered} poses offered "
                  f"within {p['burst_s']:g} s (asked {n}) by {len(reports)} processes {per} "
                  f"(offered, written, connected)", flush=True)
            if offered >= n:
                break
            hold(p["after_s"])  # the attempt's poses drained before the next
        hold(p["after_s"])
        status = graph.status()
        accepted = status.get("poses_accepted", 0) - accepted0
        st = stamps(first_start - 1.0, rospy.get_time())
        worst = max_in_window(st, window)
        rc_worst = max_in_window(receipts(time.monotonic() - 30.0, time.monotonic()), 1.0)
        print(f"MEASURED burst: {offered} poses offered within {p['burst_s']:g} s (asked {n}) at "
              f"attempt {attempt}, {accepted} accepted by the executor (mocap's included), worst window "
              f"{worst} ticks (limit {limit}) over the {attempt} attempt(s), cmd_vel receipts {rc_worst} "
              f"in their worst 1 s, "
              f"pull_ins {status.get('pull_ins', 0) - status0.get('pull_ins', 0)}, loop_caught_up_ticks "
              f"{status.get('loop_caught_up_ticks')}, loop_dropped_ticks {status.get('loop_dropped_ticks')}",
              flush=True)
        self.assertLessEqual(worst, limit, "the rate cap: a 1 s window over the burst")
        self.assertGreaterEqual(offered, n, f"the host could not offer the burst's {n} poses within "
                                f"{p['burst_s']:g} s in {attempt} attempts (the publishers' load, not the "
                                "executor)")
        self.assertGreaterEqual(accepted, p["min_accepted"], "the burst did not reach the executor")


if __name__ == "__main__":
    rospy.init_node("test_rate_contract")
    rostest.rosrun(PKG, "rate_contract", RateContract, sys.argv)
