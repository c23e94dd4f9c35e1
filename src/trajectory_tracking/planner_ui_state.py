"""The planner window's types: the backend's report, its protocol, the settings, the colours.

What the backend reports (:class:`RobotState`), the :class:`Backend` protocol, the settings
(:class:`PlannerConfig`), the colours, and the fields the window's parts share
(:class:`PlannerFields`). Pure data, no drawing (pygame is not imported).

:mod:`trajectory_tracking.planner_ui` re-exports them; the window is
:class:`trajectory_tracking.planner_ui.PlannerApp`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Protocol, Tuple

import numpy as np

from trajectory_tracking.model import BURGER, RobotLimits
from trajectory_tracking.planner import ArenaTransform, BoundPreview, Gains, RunSummary
from trajectory_tracking.trajectory import Trajectory

#: Executor states (``executor/status`` ``state`` field) that mean "a run is in progress".
RUNNING_STATES = ("running", "tracking", "active", "converging")
#: States that mean "the run is over".
FINISHED_STATES = ("finished", "done", "stopped", "ended", "complete")

# Colours (RGB).
BG = (245, 245, 240)
ARENA = (255, 255, 255)
GRID = (225, 225, 225)
BORDER = (60, 60, 60)
TEXT = (20, 20, 20)
WARN = (190, 30, 30)
DRAWN = (120, 120, 120)
PATH = (30, 90, 200)
REF = (220, 40, 40)
TRAIL = (20, 150, 60)
ROBOT = (40, 40, 40)
BODY = (215, 215, 225)
BOUND = (230, 120, 0)
TRIGGER = (150, 0, 170)
ESTIMATE = (0, 140, 160)

#: The estimator's ellipse and panel line: this many standard deviations.
N_SIGMA = 3.0


@dataclass
class RobotState:
    """What the window shows of the robot and the executor, as the backend last saw it.

    Attributes:
        base_xy: the robot's base point ``z_b`` [m] (mocap ``zb`` body), or None if not seen yet.
        theta: heading [rad], or None.
        state: executor state (``idle``, ``waiting``, ``running``, ``finished``, ``error``, ...).
        t: run time [s] (executor status ``t``), or None.
        ref_xy: current reference point ``z_r(t)`` [m], or None.
        e_norm: tracking error estimate [m], or None.
        bound: error bound in force [m] ((3.8) or (4.14)), or None.
        transmissions: pose samples delivered to the executor so far (link counter).
        run_id: increases with each run the backend started (lets the app ignore stale states).
        summary: the executor's own end-of-run figures, if it publishes them.
        message: a line from the backend (errors, warnings), shown in the window.
        controller: the executor's controller (a registry name).
        trigger_xy: where the robot was at each trigger since the last poll (a triggered controller),
            when the backend sees them; None: the window marks each ``transmissions`` increment.
        estimator: the executor's ``estimator`` parameter (``""``: none).
        estimate_sigma: the estimator's 1-σ of the centroid's (x [m], y [m], θ [rad]) at the
            last pose used (status ``estimate_sigma_*``), or None (no estimator or no covariance).
        estimate_cov_xy: the estimator's x-y covariance [m²] (status ``estimate_cov_xy_m2``).
        tube: the sweep's tube of the running conditions at the reference time, ``(p, U_p [m])``
            (status ``tube_probability``, ``tube_m``; executor parameter ``tube_table``), or None.
    """

    base_xy: Optional[Tuple[float, float]] = None
    theta: Optional[float] = None
    state: str = "unknown"
    t: Optional[float] = None
    ref_xy: Optional[Tuple[float, float]] = None
    e_norm: Optional[float] = None
    bound: Optional[float] = None
    transmissions: int = 0
    run_id: int = 0
    summary: Optional[Dict[str, Any]] = None
    message: str = ""
    controller: str = "robust"
    trigger_xy: Optional[List[Tuple[float, float]]] = None
    estimator: str = ""
    estimate_sigma: Optional[Tuple[float, float, float]] = None
    estimate_cov_xy: float = 0.0
    tube: Optional[Tuple[float, float]] = None


class Backend(Protocol):
    """Interface of what drives the robot (a structural type: duck-type it).

    ``send`` must not block for long (it is called from the window's loop); ``poll`` returns a
    snapshot (the ROS backend copies the latest messages under a lock).
    """

    def send(self, traj: Trajectory) -> None:
        """Start the robot on ``traj`` (times from 0).

        Raises:
            TrackingError: the trajectory could not be sent.
        """
        ...

    def poll(self) -> RobotState:
        """The latest state."""
        ...

    def stop(self) -> None:
        """Stop the robot now (abort a run)."""
        ...

    def close(self) -> None:
        """Release resources; the robot must be left stopped."""
        ...


@dataclass
class PlannerConfig:
    """Settings of the planner window.

    Attributes:
        arena_width_m: arena width [m].
        arena_height_m: arena height [m].
        arena_x_min_m: world ``x`` of the arena's left edge [m].
        arena_y_min_m: world ``y`` of the arena's bottom edge [m].
        window_px: window size (width, height) [px]; the arena takes the left square.
        panel_px: width of the text panel on the right [px].
        speed_mps: initial speed [m/s].
        speed_step_mps: speed change per arrow press [m/s].
        speed_min_mps: smallest speed [m/s].
        ds_m: arc-length spacing of the trajectory samples [m].
        min_length_m: shortest accepted drawn path [m].
        gains: ``k``, ``m`` of (2.8), fixed or tuned (2.18).
        limits: the robot's limits and ``ℓ``.
        controller: the executor's controller, for the display (triggers shown when its
            ``Measures`` trigger).
        load_file: trajectory file for ``l`` / ``--load``.
        save_dir: directory ``s`` writes to.
        screenshot_path: file ``p`` (or SIGUSR1) writes.
        fps: frame rate [Hz].
        start_timeout_s: how long to wait for the executor to report a run after sending [s].
        max_start_error_m: a trajectory starting farther than this from the robot's base point
            is not sent (the executor's ``max_start_error_m``, which refuses it too) [m].
        robot: the robot driven among several (its namespace, ``tb3_1``), named in the window's
            caption; ``""``: one robot.
    """

    arena_width_m: float = 1.5
    arena_height_m: float = 1.5
    arena_x_min_m: float = -0.75
    arena_y_min_m: float = -0.75
    window_px: Tuple[int, int] = (1100, 760)
    panel_px: int = 360
    speed_mps: float = 0.05
    speed_step_mps: float = 0.005
    speed_min_mps: float = 0.005
    ds_m: float = 0.005
    min_length_m: float = 0.05
    gains: Gains = field(default_factory=lambda: Gains(k=1.0, m=0.05))
    limits: RobotLimits = BURGER
    controller: str = "robust"
    load_file: str = ""
    save_dir: str = "."
    screenshot_path: str = "planner.png"
    fps: float = 30.0
    start_timeout_s: float = 10.0
    max_start_error_m: float = 1.0
    robot: str = ""


class PlannerFields:
    """The attributes the window's parts share (set by ``planner_ui.PlannerApp``).

    The planning actions (:mod:`trajectory_tracking.planner_ui_plan`) and the drawing
    (:mod:`trajectory_tracking.planner_ui_draw`) are mixins of the app over these.
    """

    backend: Backend
    cfg: PlannerConfig
    screen: Any  # pygame.Surface
    arena: ArenaTransform
    font: Any
    small: Any
    running: bool
    phase: str
    speed: float
    drawing: bool
    drawn: List[Tuple[float, float]]
    segments: List[np.ndarray]
    segment_speeds: List[float]
    seg_index: int
    traj: Optional[Trajectory]
    preview: Optional[BoundPreview]
    speed_note: str
    message: str
    state: RobotState
    trail: List[Tuple[float, float]]
    triggers: List[Tuple[float, float]]
    err_t: List[float]
    err_e: List[float]
    summary: Optional[RunSummary]
    summaries: List[RunSummary]
    sent: List[Trajectory]
    _sent_run_id: int
    _sent_wall: float
    _seen_running: bool
    _tx0: int
    _last_tx: int
    screenshot_requested: bool
    frames: int
    _bg: Optional[Any]
    last_paths: List[np.ndarray]


def _now() -> float:
    import time

    return time.monotonic()
