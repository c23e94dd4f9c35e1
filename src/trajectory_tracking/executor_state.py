"""The executor's state, declared once for the parts of :class:`trajectory_tracking.executor.Executor`.

The executor is one object split along its seams into mixins (pose intake, the control law, the
run record) over the same state; this base declares that state's types (set in
``Executor.__init__`` and ``Executor._reset_state``). No ROS import in this module.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Deque, Dict, List, Optional, Tuple

if TYPE_CHECKING:
    from trajectory_tracking.clock_coherence import PoseAgeMonitor
    from trajectory_tracking.controllers.base import Controller
    from trajectory_tracking.executor_control import LiveStep, Plan
    from trajectory_tracking.executor_heading import Heading, Pose
    from trajectory_tracking.executor_params import ExecutorParams
    from trajectory_tracking.executor_record import Counters
    from trajectory_tracking.gates import LimitsWarner, PoseGate
    from trajectory_tracking.liveness import Liveness
    from trajectory_tracking.model import RobotLimits
    from trajectory_tracking.pose_pairing import PairWait
    from trajectory_tracking.run_control import RunControl
    from trajectory_tracking.trajectory import Trajectory

__all__ = ["ExecutorState"]


class ExecutorState:
    """The attributes every part of the executor reads and writes (annotations only)."""

    params: ExecutorParams
    ctl: Controller
    limits: RobotLimits
    trajectory: Optional[Trajectory]
    k: Optional[float]
    m: Optional[float]
    error: Optional[str]
    counters: Counters
    gate: PoseGate
    pairing: PairWait
    limits_warner: LimitsWarner
    pose_ages: PoseAgeMonitor
    liveness: Liveness
    run: RunControl
    log: List[str]
    records: List[Tuple[float, ...]]
    state: str
    reason: str
    _live: Optional[LiveStep]
    _traj_fatal: bool
    _meas_errors: List[Tuple[float, float]]
    _policy: Any
    _status_params: Dict[str, Any]
    _seg_ends: List[float]
    _seg_starts: List[float]
    _ref_t: List[float]
    _ref_xy: List[List[float]]
    _ref_v: List[List[float]]
    _ref_i: int
    _history: Deque[Tuple[float, float, float]]
    _pose: Optional[Pose]
    _pose_fresh: bool
    _prev_pose: Optional[Pose]
    _pending_zb: Optional[Tuple[float, float, Tuple[float, float], Heading]]
    _zc: Deque[Tuple[float, float, float]]
    _theta_est: Optional[Tuple[float, float]]
    _pred: Optional[Tuple[float, float, float, float]]
    _last_now: Optional[float]
    _tau: Optional[float]
    _tick_t: List[float]
    _tick_tau: List[float]
    _seg_index: int
    _pause_until: Optional[float]
    _start_time: Optional[float]
    _e0: Optional[float]
    _bound_obj: Any
    _bound_t0: Optional[float]
    _bound_e0: float
    _plan: Optional[Plan]
    _request_sent: Optional[float]
    _awaiting: bool
    _awaiting_since: Optional[float]
    _eps_reached_t: Optional[float]
    _triggers_to_eps: Optional[int]
    _lemma9_n: Optional[int]
    _start_requested: bool
    _resume_rebase: bool
    _last_saturated: bool

    if TYPE_CHECKING:  # the methods of the other parts
        def __getattr__(self, name: str) -> Any: ...
