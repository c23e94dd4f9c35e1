"""Run control: the state machine of the executor's ``stop``, ``pause`` and ``resume`` services.

Pure (no ROS): :class:`RunControl` decides whether a call makes sense in the executor's
current state and keeps what a pause needs (when it began, the state it interrupted, the
total time paused). :class:`trajectory_tracking.executor.Executor` applies the decisions
(its ``stop``, ``pause`` and ``resume`` methods) and the ROS layer
(:mod:`trajectory_tracking.nodes.executor_services`) turns them into ``std_srvs/Trigger``
services.

States added to the executor's (``executor.STATES``):

- ``stopped`` (:data:`STOPPED`): after ``stop``. Zero velocity; the run is over. It never
  starts by itself (not even with ``start_on: receipt``): ``executor/start`` runs the trajectory
  again from its beginning (refused, with the reason, when the robot is farther than
  ``max_start_error_m`` from its start), and a new trajectory on the topic is taken and starts
  as a fresh one would.
- ``suspended`` (:data:`SUSPENDED`): after ``pause``. Zero velocity; the trajectory time
  ``τ`` is frozen, so on ``resume`` the reference continues from where it stopped: the
  reference time is shifted by the pause's duration and the robot does not jump to catch up.
  (``paused`` is the executor's stop between two segments, which a pause may interrupt.)

How the guarantees restart after a pause (the robot has been standing still, possibly pushed,
while the reference waited):

- closed loop: the bound (3.8) restarts at the first tracking command after the resume, with
  ``‖e‖`` of that command (the age-compensated measured error) as its new ``‖e(0)‖`` and its
  clock from there (as after a segment stop);
- intermittent: the executor requests a fresh measurement at the resume and commands zero
  (state ``stale_pose``) until one taken after the resume arrives; that measurement is a new
  trigger ``t_k``: the policy (4.18)/(4.22) plans the next trigger and ``e_upper`` (4.14)
  restarts from its ``‖e(t_k)‖``;
- pose timeout and dead-link watchdogs: not evaluated while suspended (the state stays
  ``suspended``); at the first command after the resume they are, so a pose older than
  ``pose_timeout_s`` (or a dead heartbeat/odometry) gives zero and ``stale_pose`` at once,
  never a command from old data.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional, Tuple

STOPPED = "stopped"
"""The executor's state after ``stop``."""

SUSPENDED = "suspended"
"""The executor's state between ``pause`` and ``resume``."""

IN_RUN = ("running", "paused", "stale_pose")
"""The executor's states of a run in progress, which ``pause`` may interrupt (``paused``: the
stop between two segments; ``stale_pose``: zero for want of a fresh pose)."""

IN_PROGRESS = (*IN_RUN, SUSPENDED)
"""The states in which a trajectory is in force: a new one is refused (stop first)."""

AT_REST = ("waiting", "ready", "finished", STOPPED)
"""States without a run in progress (zero velocity, nothing to pause)."""


EVENTS = ("stop", "pause", "resume", "start", "tuning")
"""The run-control calls a bag records on ``executor/run_control`` (std_msgs/Header: ``stamp`` the
executor's clock at the call, ``seq`` the call's code, :func:`event_code`, ``frame_id`` the
service's name); only accepted calls are published. The bag replay applies them
(:func:`apply_event`) at their stamps, so a recorded run with stops and pauses replays.
``tuning``: a live change accepted by the command loop at the tick stamped so (the values are
the server's next ``executor/tuning/parameter_updates``; the replay applies them through
:meth:`Executor.apply_tuning <trajectory_tracking.executor.Executor.apply_tuning>`,
:mod:`trajectory_tracking.bag_tuning`)."""

TUNING = "tuning"
"""The event of an accepted live tuning change (not a call :func:`apply_event` makes)."""


def event_code(name: str) -> int:
    """The ``seq`` of a run-control event: 1 stop, 2 pause, 3 resume, 4 start, 5 tuning."""
    return EVENTS.index(name) + 1


def event_name(code: int) -> Optional[str]:
    """The event of a code, ``None`` for an unknown one (a newer recorder)."""
    return EVENTS[code - 1] if 1 <= code <= len(EVENTS) else None


def apply_event(executor: Any, name: str, now_s: float) -> Tuple[bool, str]:
    """Replay the call ``name`` on an :class:`~trajectory_tracking.executor.Executor` at ``now_s`` [s].

    Not ``tuning``: its values are in another topic (:mod:`trajectory_tracking.bag_tuning`).
    """
    if name == TUNING:
        raise ValueError("apply_event: a tuning event needs its values (bag_tuning.TuningReplay)")
    if name == "stop":
        return executor.stop()
    return getattr(executor, name)(now_s)


@dataclass(frozen=True)
class Answer:
    """A service's answer: ``ok`` is the Trigger's ``success``, ``message`` says why."""

    ok: bool
    message: str


@dataclass(frozen=True)
class Suspension:
    """A pause in force: when it began [s] and the executor's state and reason it interrupted."""

    since_s: float
    state: str
    reason: str


class RunControl:
    """The decisions of ``stop``, ``pause`` and ``resume`` (see the module docstring).

    Attributes:
        suspension: the pause in force, ``None`` when not suspended.
        paused_total_s: time spent suspended in this run, summed over the resumes [s].
        pauses: pauses accepted in this run.
        stops: stops accepted since the executor was made.
    """

    def __init__(self) -> None:
        self.suspension: Optional[Suspension] = None
        self.paused_total_s = 0.0
        self.pauses = 0
        self.stops = 0

    def new_run(self) -> None:
        """A run begins: forget the previous run's pauses."""
        self.suspension = None
        self.paused_total_s = 0.0
        self.pauses = 0

    def stop(self, state: str) -> Answer:
        """``stop``: always accepted, the robot is at zero velocity afterwards.

        Args:
            state: the executor's state.

        Returns:
            ``ok`` true in every state (a stop never "fails": in ``error`` the executor already
            commands zero and stays in ``error``; a repeated stop says so).
        """
        if state == "error":
            return Answer(True, "already at zero velocity: the executor is in error")
        if state == STOPPED:
            return Answer(True, "already stopped")
        self.stops += 1
        self.suspension = None
        if state in IN_RUN or state == SUSPENDED:
            return Answer(True, f"stopped (was {state}): zero velocity; executor/start or a new"
                                " trajectory runs again")
        return Answer(True, f"stopped (no run was in progress, was {state}): it will not start by"
                            " itself; executor/start or a new trajectory runs")

    def pause(self, state: str, reason: str, now_s: float) -> Answer:
        """``pause``: accepted only during a run (:data:`IN_RUN`).

        Args:
            state: the executor's state.
            reason: its reason (restored by :meth:`resume`).
            now_s: the clock [s].
        """
        if state == SUSPENDED:
            return Answer(False, "already paused: call executor/resume (or executor/stop)")
        if state not in IN_RUN:
            return Answer(False, f"nothing to pause: no run in progress (state {state})")
        self.suspension = Suspension(float(now_s), state, reason)
        self.pauses += 1
        return Answer(True, f"paused (was {state}): zero velocity, the reference waits;"
                            " executor/resume continues")

    def resume(self, state: str, now_s: float) -> Tuple[Answer, Optional[Suspension], float]:
        """``resume``: accepted only while suspended.

        Args:
            state: the executor's state.
            now_s: the clock [s].

        Returns:
            The answer, the pause that ends (``None`` when refused) and its duration [s]: the
            shift of the reference time (never negative, also when the clock stepped back).
        """
        sus = self.suspension
        if state != SUSPENDED or sus is None:
            return Answer(False, f"not paused (state {state}): nothing to resume"), None, 0.0
        shift = max(0.0, float(now_s) - sus.since_s)
        self.suspension = None
        self.paused_total_s += shift
        return (Answer(True, f"resumed after {shift:.3f} s: the reference continues where it stopped"),
                sus, shift)

    def start_refusal(self, state: str) -> Optional[str]:
        """Why ``executor/start`` is refused in ``state`` because of a pause, or ``None``."""
        if state == SUSPENDED:
            return "paused: call executor/resume to continue (or executor/stop, then executor/start)"
        return None
