"""The executor node's run-control services: ``executor/stop``, ``executor/pause``, ``executor/resume``.

Each is a ``std_srvs/Trigger``; the decisions are :mod:`trajectory_tracking.run_control`'s
(through :meth:`Executor.stop <trajectory_tracking.executor.Executor.stop>`, ``pause``,
``resume``), ``success`` false with the reason when the call makes no sense (pause when no
run is in progress, resume when not paused).

Zero at once: ``stop`` and ``pause`` publish one zero ``cmd_vel`` from the service callback,
before answering, so the robot gets it within one publication (not at the next tick). The
loop thread computes a command under ``node.lock`` and publishes it later under
``node.pub_lock``; a command computed before the call and published after this zero would
move the robot again. So the callback changes the state under ``node.lock`` and, still under
it, bumps ``node.run_epoch`` and publishes the zero under ``node.pub_lock``; the loop records
the epoch with its command (under ``node.lock``) and publishes zero instead when the epoch
changed meanwhile (under ``node.pub_lock``). Lock order everywhere: ``lock``, then
``pub_lock``. From the next tick on the executor itself commands zero (``stopped``,
``suspended``).
"""

from __future__ import annotations

from typing import Any, Callable, List, Tuple

import rospy
from std_msgs.msg import Header
from std_srvs.srv import Trigger, TriggerResponse

from trajectory_tracking.run_control import event_code

SERVICES = ("stop", "pause", "resume")
"""The services, advertised as ``executor/<name>`` (std_srvs/Trigger)."""

EVENT_TOPIC = "executor/run_control"
"""Every accepted stop, pause, resume, start and live tuning change, for the bags (``run_control.EVENTS``)."""


class RunServices:
    """The advertised services and the event publisher (:data:`EVENT_TOPIC`)."""

    def __init__(self) -> None:
        self.services: List[Any] = []
        self.pub_event = rospy.Publisher(EVENT_TOPIC, Header, queue_size=20)

    def event(self, name: str, now_s: float) -> None:
        """Publish an accepted call ``name`` made at the executor's clock ``now_s`` [s] (never raises)."""
        try:
            self.pub_event.publish(Header(seq=event_code(name), stamp=rospy.Time.from_sec(max(0.0, now_s)),
                                          frame_id=f"executor/{name}"))
        except rospy.ROSException as exc:  # shutting down: the bag misses it, the call stands
            rospy.logdebug("executor: %s event not published (%s)", name, exc)


def advertise(node: Any, zero_twist: Callable[[], Any]) -> RunServices:
    """Advertise ``executor/stop``, ``executor/pause`` and ``executor/resume`` for ``node``.

    Args:
        node: the :class:`~trajectory_tracking.nodes.executor.ExecutorNode` (``ex``, ``lock``,
            ``pub_lock``, ``stopping``, ``pub_cmd``, ``run_epoch``).
        zero_twist: builds the zero ``cmd_vel`` message (through the node's final clamp).

    Returns:
        The services and the event publisher (the node's ``executor/start`` publishes its
        accepted calls there too).
    """
    run = RunServices()

    def call(name: str, act: Callable[[float], Tuple[bool, str]], zero: bool) -> TriggerResponse:
        with node.lock:
            now = rospy.get_time()
            ok, message = act(now)
            node.last_status = -1e9  # the status shows the new state at the next tick
            if ok and zero:
                with node.pub_lock:
                    node.run_epoch += 1  # a command computed before this call is not published
                    if not node.stopping:
                        try:
                            node.pub_cmd.publish(zero_twist())
                        except rospy.ROSException as exc:  # shutting down: the hooks publish zero
                            rospy.logdebug("executor: %s: zero not published (%s)", name, exc)
            if ok:
                run.event(name, now)  # after the zero
        (rospy.loginfo if ok else rospy.logwarn)("executor: %s service: %s", name, message)
        return TriggerResponse(success=ok, message=message)

    actions = {
        "stop": (lambda _now: node.ex.stop(), True),
        "pause": (node.ex.pause, True),
        "resume": (node.ex.resume, False),
    }
    run.services = [rospy.Service(f"executor/{name}", Trigger,
                                  lambda _req, n=name, a=act, z=zero: call(n, a, z))
                    for name, (act, zero) in actions.items()]
    return run
