"""ROS node ``check_hardware``: checks run first by ``launch/hardware.launch``, with readable errors.

roslaunch cannot test whether a package is installed, so ``hardware.launch`` starts this
node, ``required``: when a check fails it logs what is wrong and how to fix it, and exits,
which ends the launch; when every check passes it logs so and stays up (doing nothing) so
that the launch goes on.

Checks:
    - ``vrpn_client_ros`` is installed (``rospkg.RosPack().get_path``), when ``~vrpn`` is true;
    - ``~server`` (the OptiTrack/Motive host) is set, when ``~vrpn`` is true;
    - ``~controller`` (a registry name) measures the position (its ``Measures``): open loop on
      a real robot has no feedback and no pose watchdog: refused;

Parameters: private, declared in :mod:`trajectory_tracking.params` (``CHECK_HARDWARE``) and
documented in ``config/check_hardware.yaml``; ``hardware.launch`` sets all three from its args.
"""

from __future__ import annotations

import sys
from typing import List

import rospy

from trajectory_tracking.controllers import registry
from trajectory_tracking.errors import TrackingError
from trajectory_tracking.nodes.common import check_unknown_params, get_param
from trajectory_tracking.params import declared

PARAMS = declared("check_hardware")
"""The node's parameters (names, defaults; meanings in ``config/check_hardware.yaml``)."""

def problems(vrpn: bool, server: str, controller: str) -> List[str]:
    """The failed checks, as messages telling how to fix them (empty: all good)."""
    out = []
    if vrpn:
        try:
            import rospkg

            rospkg.RosPack().get_path("vrpn_client_ros")
        except Exception as exc:  # rospkg.ResourceNotFound, or rospkg missing
            out.append(f"package vrpn_client_ros is not installed ({type(exc).__name__}: {exc}). "
                       "Install it (Ubuntu + Noetic: sudo apt install ros-noetic-vrpn-client-ros; "
                       "or build https://github.com/ros-drivers/vrpn_client_ros in your workspace), "
                       "or run vrpn_client_ros elsewhere on this ROS master and pass vrpn:=false.")
        if not server:
            out.append("no VRPN server: pass server:=<Motive host or IP> (Motive: enable streaming, "
                       "VRPN port 3883, rigid bodies named like base_body and centroid_body).")
    if controller not in registry.NAMES:
        out.append(f"controller {controller!r} is unknown: use one of {', '.join(registry.NAMES)}.")
    elif not registry.get(controller).measures.position:
        fed_back = [n for n in registry.NAMES if registry.get(n).measures.position]
        out.append(f"controller {controller!r} measures no position (open loop) and is not allowed on the"
                   f" real robot: use one of {', '.join(fed_back)}.")
    return out


def main() -> int:
    """Entry point of ``scripts/check_hardware``."""
    rospy.init_node("check_hardware")
    check_unknown_params(PARAMS.values())
    try:
        vrpn = get_param(PARAMS["vrpn"])
        server = get_param(PARAMS["server"])
        controller = get_param(PARAMS["controller"])
    except TrackingError as exc:
        rospy.logfatal("hardware.launch: %s", exc)
        return 2
    bad = problems(vrpn, server, controller)
    if bad:
        for msg in bad:
            rospy.logfatal("hardware.launch: %s", msg)
        rospy.logfatal("hardware.launch: %d check(s) failed; stopping the launch", len(bad))
        return 1
    rospy.loginfo("hardware.launch: checks passed (vrpn_client_ros %s, server %r, controller %s)",
                  "found" if vrpn else "not started here", server, controller)
    rospy.spin()
    return 0


if __name__ == "__main__":
    sys.exit(main())
