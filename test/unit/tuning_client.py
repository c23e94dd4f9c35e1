#!/usr/bin/env python3
"""Next to a running graph: a refused, then an accepted live change of ``k`` (``/executor/tuning``).

Used by ``test_tuning_replay.py`` while ``sim.launch record:=true`` records. Waits (deadline
``--wait-s``) for the executor's status to say ``running`` for ``--after-s`` of its clock, then asks
``k -> --bad-factor · k`` (with the ``m`` in force, far beyond (2.18) ``m k <= min(v_max, l w_max) -
v_r``: refused), then ``k -> --k-factor · k`` (accepted), and prints one JSON line: the ``k`` in force
before, and the ``k`` the server returned for each change.
"""
import argparse
import json
import sys
import time

import rospy
from dynamic_reconfigure.client import Client
from std_msgs.msg import String

SERVER = "/executor/tuning"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--after-s", type=float, default=4.0, help="running for this long first [s]")
    ap.add_argument("--wait-s", type=float, default=120.0, help="deadline for the server and the run [s]")
    ap.add_argument("--bad-factor", type=float, default=100.0, help="the refused change: k -> this k")
    ap.add_argument("--k-factor", type=float, default=0.5, help="the accepted change: k -> this k")
    a = ap.parse_args()
    rospy.init_node("tuning_client", anonymous=True, disable_signals=True)
    status = {}

    def on_status(msg):
        status.update(json.loads(msg.data))

    rospy.Subscriber("/executor/status_json", String, on_status, queue_size=10)
    client = Client(SERVER, timeout=a.wait_s)
    deadline = time.monotonic() + a.wait_s
    while time.monotonic() < deadline and not rospy.is_shutdown():
        t0, now = status.get("t_start_ros"), status.get("ros_time")
        if status.get("state") == "running" and t0 is not None and now is not None and now - t0 >= a.after_s:
            break
        rospy.sleep(0.05)  # polled against the deadline above
    else:
        print(json.dumps({"error": f"not running for {a.after_s} s within {a.wait_s} s", "status": status}))
        return 1
    k0 = float(client.get_configuration(timeout=a.wait_s)["k"])
    bad = client.update_configuration({"k": a.bad_factor * k0})
    good = client.update_configuration({"k": a.k_factor * k0})
    print(json.dumps({"k0": k0, "refused_k": a.bad_factor * k0, "after_refused": float(bad["k"]),
                      "accepted_k": a.k_factor * k0, "after_accepted": float(good["k"])}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
