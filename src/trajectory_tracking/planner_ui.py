"""The hand-drawn trajectory planner window (pygame; no ROS).

:class:`PlannerApp` draws the arena to scale, lets the user draw a path with the mouse, turns
it into a constant-speed trajectory (arc-length resampling), previews the velocity bounds
(2.15) from the robot's actual starting error, caps the speed where they would exceed the
robot's limits, sends the trajectory through a *backend* and shows the run live: reference
point, base-point trail and heading, error-bound circle, time, intermittent triggers, and the
summary at the end. The backend is anything with the :class:`Backend` methods: the ROS node
(:mod:`trajectory_tracking.nodes.planner`), the core simulator
(:mod:`trajectory_tracking.cli.planner_offline`) or a fake in the tests.

Keys: left mouse drag draws; ``space`` previews, then sends (then starts the next segment);
``Up``/``Down`` change the speed; ``s`` saves the trajectory; ``l`` loads the configured file;
``c``/``Backspace`` clears; ``p`` writes a screenshot; ``Escape`` or closing the window quits
and stops the robot.
"""

from __future__ import annotations

import datetime
import math
import os
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Protocol, Sequence, Tuple

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import numpy as np
import pygame

from trajectory_tracking.controllers import registry
from trajectory_tracking.errors import TrackingError
from trajectory_tracking.gates import start_refusal
from trajectory_tracking.model import BURGER, RobotLimits
from trajectory_tracking.planner import (
    ArenaTransform,
    BoundPreview,
    Gains,
    RunSummary,
    resample_path,
    segment_polylines,
    segment_speed,
    starting_error,
    step_speed,
    summarize_run,
)
from trajectory_tracking.trajectory import Trajectory, save_csv
from trajectory_tracking.trajectory import load as load_trajectory

__all__ = ["Backend", "PlannerApp", "PlannerConfig", "RobotState", "install_screenshot_signal"]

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


class PlannerApp:
    """The planner window's logic; one :meth:`step` per frame, :meth:`run` loops until quit.

    Phases: ``draw`` (nothing planned; mouse draws), ``preview`` (a segment is timed and its
    bounds shown; arrows change the speed; space sends), ``running`` (the executor runs it),
    ``done`` (summary shown; drawing starts again). A loaded multi-segment trajectory goes
    ``preview`` -> ``running`` per segment, the robot waiting stopped in between.

    Args:
        backend: what drives the robot.
        config: settings.
        screen: surface to draw on (default: opens the window).
    """

    def __init__(self, backend: Backend, config: Optional[PlannerConfig] = None,
                 screen: Optional[pygame.Surface] = None) -> None:
        self.backend = backend
        self.cfg = config or PlannerConfig()
        pygame.display.init()
        pygame.font.init()
        if screen is None:
            screen = pygame.display.set_mode(self.cfg.window_px)
            pygame.display.set_caption("trajectory_tracking planner")
        self.screen = screen
        arena_px = (screen.get_width() - self.cfg.panel_px, screen.get_height())
        self.arena = ArenaTransform.fit(self.cfg.arena_width_m, self.cfg.arena_height_m,
                                        self.cfg.arena_x_min_m, self.cfg.arena_y_min_m, arena_px)
        self.font = pygame.font.Font(None, 22)
        self.small = pygame.font.Font(None, 18)
        self.clock = pygame.time.Clock()
        self.running = True
        self.phase = "draw"
        self.speed = self.cfg.speed_mps
        self.drawing = False
        self.drawn: List[Tuple[float, float]] = []
        self.segments: List[np.ndarray] = []  # polylines [m] still to run (multi-segment)
        self.segment_speeds: List[float] = []
        self.seg_index = 0
        self.traj: Optional[Trajectory] = None  # current segment, timed at self.speed
        self.preview: Optional[BoundPreview] = None
        self.speed_note = ""
        self.message = ""
        self.state = RobotState(controller=self.cfg.controller)
        self.trail: List[Tuple[float, float]] = []
        self.triggers: List[Tuple[float, float]] = []
        self.err_t: List[float] = []
        self.err_e: List[float] = []
        self.summary: Optional[RunSummary] = None
        self.summaries: List[RunSummary] = []
        self.sent: List[Trajectory] = []
        self._sent_run_id = 0
        self._sent_wall = 0.0
        self._seen_running = False
        self._tx0 = 0
        self._last_tx = 0
        self.screenshot_requested = False
        self.frames = 0
        self._bg: Optional[Any] = None
        self.last_paths: List[np.ndarray] = []  # shown (grey) with the trail after a run
        self._last_key: Optional[Tuple[Any, ...]] = None

    # ------------------------------------------------------------------ planning
    def _e0(self, traj_first: np.ndarray) -> float:
        return starting_error(traj_first, self.state.base_xy)

    def _current_polyline(self) -> Optional[np.ndarray]:
        if self.segments and self.seg_index < len(self.segments):
            return self.segments[self.seg_index]
        if len(self.drawn) >= 2:
            return np.asarray(self.drawn, dtype=float)
        return None

    def _plan(self) -> bool:
        """(Re)time the current segment at ``self.speed``, capped by (2.15); update the preview."""
        poly = self._current_polyline()
        if poly is None:
            self.message = "draw a path first (hold the left mouse button)"
            return False
        e0 = self._e0(poly[0])
        cap = self.cfg.gains.speed_cap(e0, self.cfg.limits)
        if cap < self.cfg.speed_min_mps:
            self.traj = None
            self.preview = self.cfg.gains.preview(self.cfg.speed_min_mps, e0, self.cfg.limits)
            self.speed_note = (f"no admissible speed from this start (error {e0 * 100:.1f} cm): "
                               f"cap {cap:.3f} m/s by (2.15); move the start nearer the robot")
            return False
        if self.speed > cap:
            self.speed_note = f"speed lowered to {cap:.3f} m/s: cap by (2.15) at e0 = {e0 * 100:.1f} cm"
            self.speed = cap
        try:
            self.traj = resample_path(poly, self.speed, self.cfg.ds_m, self.cfg.min_length_m)
        except TrackingError as exc:
            self.traj = None
            self.message = str(exc)
            return False
        self.preview = self.cfg.gains.preview(self.speed, e0, self.cfg.limits)
        if not self.preview.ok:
            self.speed_note = self.preview.reason
        return True

    def change_speed(self, direction: int) -> None:
        """Up (``+1``) or down (``-1``) arrow: step the speed, never above the (2.15) cap."""
        poly = self._current_polyline()
        e0 = self._e0(poly[0]) if poly is not None else math.inf
        cap = self.cfg.gains.speed_cap(e0, self.cfg.limits)
        new, why = step_speed(self.speed, direction, self.cfg.speed_step_mps, self.cfg.speed_min_mps, cap)
        self.speed = new
        if why and direction > 0:
            pv = self.cfg.gains.preview(new + self.cfg.speed_step_mps, e0, self.cfg.limits)
            self.speed_note = why + (": " + pv.reason if pv.reason else "")
        else:
            self.speed_note = why or ""
        if self.phase == "preview":
            self._plan()
            if self.segments:
                self.segment_speeds[self.seg_index] = self.speed

    def on_space(self) -> None:
        """Space: plan (draw -> preview) or send (preview -> running)."""
        if self.phase in ("draw", "done"):
            if self.phase == "done" and not self.drawn:
                self.message = "draw a new path first"
                return
            self.segments = []
            self.seg_index = 0
            if self._plan():
                self.phase = "preview"
                self.message = "Up/Down: speed; space: send"
        elif self.phase == "preview":
            if not self._plan() or self.traj is None or self.preview is None:
                return
            if not self.preview.ok:
                self.message = "not sent: " + self.preview.reason
                return
            far = (start_refusal(self.traj.xy[0], self.state.base_xy, self.cfg.max_start_error_m)
                   if self.state.base_xy is not None else None)  # unknown: the executor checks at the start
            if far is not None:
                self.message = "not sent: " + far
                return
            try:
                self.backend.send(self.traj)
            except TrackingError as exc:
                self.message = f"not sent: {exc}"
                return
            self.sent.append(self.traj)
            self.phase = "running"
            self._sent_run_id = self.state.run_id
            self._sent_wall = _now()
            self._seen_running = False
            self._tx0 = self.state.transmissions
            self._last_tx = self.state.transmissions
            self.trail = []
            self.triggers = []
            self.err_t = []
            self.err_e = []
            self.summary = None
            seg = f" segment {self.seg_index + 1}/{len(self.segments)}" if self.segments else ""
            self.message = (f"sent{seg}: {len(self.traj)} poses, {self.traj.duration:.1f} s"
                            f" at {self.speed:.3f} m/s")

    def load(self, path: str) -> bool:
        """Load a trajectory file or shipped name (one or several segments) to run segment by segment."""
        try:
            traj = load_trajectory(path)
        except (TrackingError, OSError) as exc:
            self.message = f"load failed: {exc}"
            return False
        parts = segment_polylines(traj)
        if not parts:
            self.message = f"load failed: {path}: no segment with 2 samples"
            return False
        self.segments = [np.asarray(p.xy, dtype=float) for p in parts]
        self.segment_speeds = [segment_speed(p) for p in parts]
        self.seg_index = 0
        self.drawn = []
        self.speed = self.segment_speeds[0] or self.cfg.speed_mps
        self.speed_note = ""
        self.phase = "preview"
        self._plan()
        self.message = f"loaded {os.path.basename(path)}: {len(parts)} segment(s); space sends segment 1"
        return True

    def save(self) -> Optional[str]:
        """Save the planned trajectory (all segments) in the project's CSV format; returns the path."""
        trajs: List[Trajectory] = []
        if self.segments:
            for i, poly in enumerate(self.segments):
                v = self.segment_speeds[i] if i < len(self.segment_speeds) else self.speed
                try:
                    trajs.append(resample_path(poly, v or self.speed, self.cfg.ds_m, self.cfg.min_length_m))
                except TrackingError as exc:
                    self.message = f"save failed: {exc}"
                    return None
        elif self.traj is not None:
            trajs = [self.traj]
        elif len(self.drawn) >= 2:
            try:
                trajs = [resample_path(self.drawn, self.speed, self.cfg.ds_m, self.cfg.min_length_m)]
            except TrackingError as exc:
                self.message = f"save failed: {exc}"
                return None
        if not trajs:
            self.message = "nothing to save: draw a path first"
            return None
        t_all: List[np.ndarray] = []
        xy_all: List[np.ndarray] = []
        seg_all: List[np.ndarray] = []
        t0 = 0.0
        for i, tr in enumerate(trajs):
            t_all.append(np.asarray(tr.t) + t0)
            xy_all.append(np.asarray(tr.xy))
            seg_all.append(np.full(len(tr), i))
            t0 = float(t_all[-1][-1]) + 1.0  # 1 s stop between segments
        out = Trajectory.from_arrays(np.concatenate(t_all), np.concatenate(xy_all),
                                     np.concatenate(seg_all) if len(trajs) > 1 else None, source="planner")
        os.makedirs(self.cfg.save_dir or ".", exist_ok=True)
        stamp = datetime.datetime.now().strftime("%Y%m%d_%H%M%S")
        path = os.path.abspath(os.path.join(self.cfg.save_dir or ".", f"drawn_{stamp}.csv"))
        save_csv(path, out, comments=[f"drawn with the trajectory_tracking planner at {self.speed:.3f} m/s"])
        self.message = f"saved {path}"
        print(f"planner: saved {path}", flush=True)
        return path

    def clear(self) -> None:
        """Forget the drawn path and any plan (not during a run)."""
        if self.phase == "running":
            self.message = "a run is in progress (Escape stops it and quits)"
            return
        self.drawn = []
        self.segments = []
        self.traj = None
        self.preview = None
        self.phase = "draw"
        self.message = "cleared"

    def quit(self) -> None:
        """Stop the robot and end the loop."""
        self.running = False
        try:
            self.backend.stop()
        finally:
            self.message = "quitting: robot stopped"

    def screenshot(self, path: Optional[str] = None) -> str:
        """Write the window to a PNG; returns its path."""
        p = os.path.abspath(path or self.cfg.screenshot_path)
        os.makedirs(os.path.dirname(p) or ".", exist_ok=True)
        pygame.image.save(self.screen, p)
        print(f"planner: screenshot {p}", flush=True)
        return p

    # ------------------------------------------------------------------ events
    def handle_event(self, ev: Any) -> None:
        """Dispatch one pygame event."""
        if ev.type == pygame.QUIT:
            self.quit()
        elif ev.type == pygame.KEYDOWN:
            self._key(ev.key)
        elif ev.type == pygame.MOUSEBUTTONDOWN and getattr(ev, "button", 0) == 1:
            if self.phase in ("draw", "done", "preview") and not self.segments and self._in_arena(ev.pos):
                self.drawing = True
                self.last_paths = []
                self.trail = []
                self.triggers = []
                self.drawn = [self._world(ev.pos)]
                self.traj = None
                self.preview = None
                self.phase = "draw"
                self.message = "drawing..."
            elif self.phase == "running":
                self.message = "wait for the run to end"
        elif ev.type == pygame.MOUSEMOTION and self.drawing:
            p = self._world(ev.pos)
            q = self.drawn[-1]
            if math.hypot(p[0] - q[0], p[1] - q[1]) * self.arena.px_per_m >= 1.5:
                self.drawn.append(p)
        elif ev.type == pygame.MOUSEBUTTONUP and getattr(ev, "button", 0) == 1 and self.drawing:
            self.drawing = False
            p = self._world(ev.pos)
            if p != self.drawn[-1]:
                self.drawn.append(p)
            poly = np.asarray(self.drawn)
            length = float(np.sum(np.hypot(*np.diff(poly, axis=0).T))) if len(poly) > 1 else 0.0
            self.message = f"path {length:.2f} m: space to time it at {self.speed:.3f} m/s"

    def _key(self, key: int) -> None:
        if key == pygame.K_ESCAPE:
            self.quit()
        elif key == pygame.K_SPACE:
            self.on_space()
        elif key == pygame.K_UP:
            self.change_speed(+1)
        elif key == pygame.K_DOWN:
            self.change_speed(-1)
        elif key == pygame.K_s:
            self.save()
        elif key == pygame.K_l:
            if self.phase == "running":
                self.message = "wait for the run to end"
            elif self.cfg.load_file:
                self.load(self.cfg.load_file)
            else:
                self.message = "no file to load: set ~load_file (or --load FILE)"
        elif key in (pygame.K_c, pygame.K_BACKSPACE):
            self.clear()
        elif key == pygame.K_p:
            self.screenshot_requested = True

    def _in_arena(self, pos: Sequence[int]) -> bool:
        return self.arena.contains(self.arena.to_world(np.asarray(pos, dtype=float)))

    def _world(self, pos: Sequence[int]) -> Tuple[float, float]:
        w = self.arena.clip(self.arena.to_world(np.asarray(pos, dtype=float)))
        return (float(w[0]), float(w[1]))

    # ------------------------------------------------------------------ run tracking
    def _update(self) -> None:
        st = self.backend.poll()
        self.state = st
        if st.base_xy is not None and self.phase == "running":
            if not self.trail or math.hypot(st.base_xy[0] - self.trail[-1][0],
                                            st.base_xy[1] - self.trail[-1][1]) > 1e-3:
                self.trail.append(st.base_xy)
        if self.phase == "preview" and self.traj is not None and self.preview is not None:
            # The robot may move (drift, noise): keep the preview's e0 current.
            e0 = self._e0(np.asarray(self.traj.xy[0]))
            if abs(e0 - self.preview.e0) > 1e-3 or not math.isfinite(self.preview.e0):
                self._plan()
        if self.phase != "running":
            return
        state = st.state.lower()
        # A run counts as started when the backend reports a new run (run_id) or a running state;
        # a "finished" left over from the previous run is ignored until then.
        if st.run_id > self._sent_run_id or state in RUNNING_STATES:
            self._seen_running = True
        if self._seen_running:
            if st.trigger_xy is not None:
                self.triggers.extend(st.trigger_xy)
            elif (st.transmissions > self._last_tx and registry.triggers(st.controller)
                  and st.base_xy is not None):
                self.triggers.append(st.base_xy)
            if st.e_norm is not None and st.t is not None and math.isfinite(st.e_norm):
                if not self.err_t or st.t > self.err_t[-1]:
                    self.err_t.append(float(st.t))
                    self.err_e.append(float(st.e_norm))
        self._last_tx = max(self._last_tx, st.transmissions)
        if self._seen_running and state in FINISHED_STATES:
            self._finish()
        elif not self._seen_running and _now() - self._sent_wall > self.cfg.start_timeout_s:
            self.phase = "preview"
            self.message = (f"the executor did not start within {self.cfg.start_timeout_s:.0f} s "
                            f"(state {st.state!r}{': ' + st.message if st.message else ''})")
        elif state == "error":
            # the executor stopped for good (it commands zero): end the run, say why
            self.phase = "done"
            self.segments = []
            self.message = "executor error, robot stopped: " + (st.message or "see its log")

    def _finish(self) -> None:
        st = self.state
        tx = st.transmissions - self._tx0
        ex = st.summary or {}
        if self.err_e:
            s = summarize_run(self.err_t, self.err_e, tx)
        else:
            s = RunSummary(math.nan, math.nan, math.nan, tx, 0.0)
        # The executor's own figures win when it publishes them (it sees every sample).
        s = RunSummary(
            float(ex.get("rms", s.rms)), float(ex.get("max", s.max)), float(ex.get("final", s.final)),
            int(ex.get("transmissions", tx)), float(ex.get("duration", s.duration)),
        )
        self.summary = s
        self.summaries.append(s)
        print("planner: run finished: " + "; ".join(" ".join(x.split()) for x in s.lines()), flush=True)
        if self.segments and self.seg_index + 1 < len(self.segments):
            self.seg_index += 1
            self.speed = self.segment_speeds[self.seg_index] or self.speed
            self.phase = "preview"
            self._plan()
            self.message = (f"segment {self.seg_index}/{len(self.segments)} done, robot stopped: "
                            f"space starts segment {self.seg_index + 1}")
        else:
            self.phase = "done"
            self.last_paths = ([np.asarray(p) for p in self.segments] if self.segments
                               else [np.asarray(self.drawn)] if len(self.drawn) > 1 else [])
            self.segments = []
            self.drawn = []
            self.message = "run finished: draw a new path (or l to load)"

    # ------------------------------------------------------------------ drawing
    def _px(self, xy: Sequence[float]) -> Tuple[int, int]:
        p = self.arena.to_pixel(np.asarray(xy, dtype=float))
        return (round(float(p[0])), round(float(p[1])))

    def _text(self, lines: Sequence[Tuple[str, Tuple[int, int, int]]], x: int, y: int,
              font: Optional[Any] = None, width: int = 0) -> int:
        f = font or self.font
        for line, col in lines:
            for chunk in _wrap(line, f, width or (self.cfg.panel_px - 20)):
                self.screen.blit(f.render(chunk, True, col), (x, y))
                y += f.get_linesize()
        return y

    def _pxs(self, pts: Any) -> List[Tuple[int, int]]:
        """Many world points to integer pixels in one vectorized call."""
        p = np.rint(self.arena.to_pixel(np.asarray(pts, dtype=float).reshape(-1, 2))).astype(int)
        return [(int(a), int(b)) for a, b in p]

    def _background(self) -> Any:
        """Arena, grid, border, scale bar and legend: drawn once, blitted every frame."""
        if self._bg is not None:
            return self._bg
        scr = pygame.Surface(self.screen.get_size())
        scr.fill(BG)
        a = self.arena
        x0, y0 = self._px((a.x_min_m, a.y_min_m + a.height_m))
        x1, y1 = self._px((a.x_min_m + a.width_m, a.y_min_m))
        pygame.draw.rect(scr, ARENA, pygame.Rect(x0, y0, x1 - x0, y1 - y0))
        # grid every 0.25 m
        g = 0.25
        for gx in np.arange(math.ceil(a.x_min_m / g) * g, a.x_min_m + a.width_m + 1e-9, g):
            pygame.draw.line(scr, GRID, self._px((gx, a.y_min_m)), self._px((gx, a.y_min_m + a.height_m)))
        for gy in np.arange(math.ceil(a.y_min_m / g) * g, a.y_min_m + a.height_m + 1e-9, g):
            pygame.draw.line(scr, GRID, self._px((a.x_min_m, gy)), self._px((a.x_min_m + a.width_m, gy)))
        pygame.draw.rect(scr, BORDER, pygame.Rect(x0, y0, x1 - x0, y1 - y0), 2)
        # metre scale bar (or the largest 0.1 m multiple that fits)
        bar = 1.0 if a.width_m >= 1.2 else max(0.1, math.floor(a.width_m * 0.8 * 10) / 10)
        bx, by = x0 + 10, y1 - 14
        bl = round(bar * a.px_per_m)
        pygame.draw.line(scr, TEXT, (bx, by), (bx + bl, by), 3)
        for tx in (bx, bx + bl):
            pygame.draw.line(scr, TEXT, (tx, by - 6), (tx, by + 6), 2)
        lab = self.small.render(f"{bar:g} m", True, TEXT)
        scr.blit(lab, (bx + bl // 2 - lab.get_width() // 2, by - 20))
        self._legend(scr, x1, y1)
        self._bg = scr
        return scr

    def _frame_key(self) -> Tuple[Any, ...]:
        """What the frame shows, rounded to pixels: an unchanged key means no redraw is needed."""
        st = self.state

        def pk(xy: Optional[Tuple[float, float]]) -> Any:
            return None if xy is None else self._px(xy)

        return (self.phase, st.state, pk(st.base_xy), None if st.theta is None else round(st.theta, 2),
                pk(st.ref_xy), None if st.t is None else round(st.t, 1),
                None if st.e_norm is None else round(st.e_norm, 4),
                None if st.bound is None else round(st.bound, 4), st.transmissions, st.message, st.controller,
                len(self.drawn), len(self.trail), len(self.triggers), len(self.segments), self.seg_index,
                len(self.last_paths), st.estimator,
                None if st.estimate_sigma is None else tuple(round(x, 5) for x in st.estimate_sigma),
                self.speed, self.speed_note, self.message, id(self.traj), id(self.preview), id(self.summary))

    def draw(self) -> None:
        """Render one frame."""
        scr = self.screen
        scr.blit(self._background(), (0, 0))
        a = self.arena
        st = self.state
        # robot body (Burger footprint ~ 0.14 m x 0.18 m: a 0.09 m radius disc about the centroid)
        if st.base_xy is not None and st.theta is not None:
            lm = self.cfg.limits.l
            c = (st.base_xy[0] - lm * math.cos(st.theta), st.base_xy[1] - lm * math.sin(st.theta))
            rr = max(3, round(0.09 * a.px_per_m))
            pygame.draw.circle(scr, BODY, self._px(c), rr)
            pygame.draw.circle(scr, ROBOT, self._px(c), rr, 1)
        # drawn polyline / planned segments (and the last run's, grey, until the next drawing)
        for poly in self.last_paths:
            if len(poly) > 1:
                pygame.draw.lines(scr, DRAWN, False, self._pxs(poly), 3)
        if self.segments:
            for i, poly in enumerate(self.segments):
                col = PATH if i == self.seg_index else DRAWN
                if len(poly) > 1:
                    wid = 3 if i == self.seg_index else 2
                    pygame.draw.lines(scr, col, False, self._pxs(poly), wid)
        elif len(self.drawn) > 1:
            col = PATH if self.traj is not None or self.phase == "running" else DRAWN
            pygame.draw.lines(scr, col, False, self._pxs(self.drawn), 3)
        if self.traj is not None and self.phase in ("preview", "running"):
            pygame.draw.circle(scr, PATH, self._px(self.traj.xy[0]), 5)
            pygame.draw.circle(scr, PATH, self._px(self.traj.xy[-1]), 5, 1)
        # run overlays
        if len(self.trail) > 1:
            pygame.draw.lines(scr, TRAIL, False, self._pxs(self.trail), 2)
        for q in self._pxs(self.triggers) if self.triggers else []:
            pygame.draw.circle(scr, TRIGGER, q, 4)
        if self.phase == "running" and st.ref_xy is not None:
            if st.bound is not None and math.isfinite(st.bound) and st.bound > 0:
                r = max(2, round(st.bound * a.px_per_m))
                if r < 4 * max(scr.get_width(), scr.get_height()):
                    pygame.draw.circle(scr, BOUND, self._px(st.ref_xy), r, 2)
            pygame.draw.circle(scr, REF, self._px(st.ref_xy), 5)
        ell = self.estimate_ellipse() if self.phase == "running" else None
        if ell is not None and len(ell) > 2:
            pts = self._pxs(ell)
            if max(math.dist(pts[0], q) for q in pts) >= 3:  # drawn to scale, when it shows
                pygame.draw.polygon(scr, ESTIMATE, pts, 2)
        # heading: from the centroid through the base point; the base point as a dot
        if st.base_xy is not None and st.theta is not None:
            lm = self.cfg.limits.l
            c = (st.base_xy[0] - lm * math.cos(st.theta), st.base_xy[1] - lm * math.sin(st.theta))
            tip = (c[0] + 0.12 * math.cos(st.theta), c[1] + 0.12 * math.sin(st.theta))
            pygame.draw.line(scr, ROBOT, self._px(c), self._px(tip), 3)
            pygame.draw.circle(scr, TRAIL, self._px(st.base_xy), 4)
        self._draw_panel()

    def _legend(self, surf: Any, x_right: int, y_bottom: int) -> None:
        items = [(PATH, "path"), (REF, "reference z_r(t)"), (TRAIL, "base point z_b trail"),
                 (BOUND, "error bound"), (TRIGGER, "trigger"), (ESTIMATE, "estimate 3-sigma")]
        f = self.small
        x = x_right - 150
        y = y_bottom - 8 - len(items) * f.get_linesize()
        for col, name in items:
            pygame.draw.circle(surf, col, (x, y + f.get_linesize() // 2), 4)
            surf.blit(f.render(name, True, TEXT), (x + 10, y))
            y += f.get_linesize()

    def _draw_panel(self) -> None:
        px0 = self.screen.get_width() - self.cfg.panel_px + 10
        st = self.state
        lim = self.cfg.limits
        lines: List[Tuple[str, Tuple[int, int, int]]] = [
            ("trajectory_tracking planner", TEXT),
            (f"controller {st.controller}   executor: {st.state}", TEXT),
            (f"limits v {lim.v_max:.2f} m/s, w {lim.w_max:.2f} rad/s, l {lim.l * 100:.2f} cm", TEXT),
        ]
        g = self.cfg.gains
        gtxt = f"k {g.k:g} /s, m {g.m:g} m" if g.fixed else "k, m tuned per trajectory by (2.18)"
        lines.append((gtxt, TEXT))
        if st.base_xy is not None:
            th = "" if st.theta is None else f", heading {math.degrees(st.theta):.0f} deg"
            lines.append((f"robot z_b ({st.base_xy[0]:.3f}, {st.base_xy[1]:.3f}) m{th}", TEXT))
        else:
            lines.append(("robot: no pose yet", WARN))
        lines.append(("", TEXT))
        lines.append((f"speed {self.speed:.3f} m/s  (Up/Down)", TEXT))
        if self.segments:
            lines.append((f"segment {self.seg_index + 1} of {len(self.segments)}", TEXT))
        if self.traj is not None and self.preview is not None and self.phase in ("preview", "running"):
            pv = self.preview
            e0 = "unknown" if math.isinf(pv.e0) else f"{pv.e0 * 100:.1f} cm"
            col = TEXT if pv.ok else WARN
            lines += [
                (f"duration {self.traj.duration:.1f} s, {len(self.traj)} poses", TEXT),
                (f"start error e0 {e0}", TEXT),
                (f"(2.15) |v| <= {pv.v_bound:.3f} m/s (max {pv.v_max:.2f})", col),
                (f"(2.15) |w| <= {pv.w_bound:.2f} rad/s (max {pv.w_max:.2f})", col),
                (f"speed cap {pv.speed_cap:.3f} m/s", TEXT),
            ]
        if self.speed_note:
            lines.append((self.speed_note, WARN))
        lines.append(("", TEXT))
        if self.phase == "running":
            if st.t is not None:
                lines.append((f"t = {st.t:.1f} s", TEXT))
            if st.e_norm is not None:
                lines.append((f"error {st.e_norm * 100:.2f} cm", TEXT))
            if st.bound is not None and math.isfinite(st.bound):
                lines.append((f"bound {st.bound * 100:.2f} cm", BOUND))
            lines.append((f"transmissions {st.transmissions - self._tx0}", TEXT))
            est = self.estimator_line()
            if est:
                lines.append((est, ESTIMATE))
        if self.summary is not None and self.phase != "running":
            lines.append(("last run:", TEXT))
            lines += [(s, TEXT) for s in self.summary.lines()]
        lines.append(("", TEXT))
        if self.message:
            lines.append((self.message, TEXT))
        if st.message:
            lines.append((st.message, WARN))
        y = self._text(lines, px0, 12)
        help_lines = [
            ("drag: draw   space: time / send", DRAWN),
            ("Up/Down: speed   s: save   l: load", DRAWN),
            ("c: clear   p: screenshot   Esc: quit", DRAWN),
        ]
        self._text(help_lines, px0, max(y + 6, self.screen.get_height() - 3 * self.small.get_linesize() - 10),
                   font=self.small)

    def estimator_line(self) -> str:
        """The panel's estimator line: its 3-σ position and heading (``""``: no estimator)."""
        st = self.state
        if not st.estimator:
            return ""
        name = st.estimator.partition(":")[0]
        if st.estimate_sigma is None:
            return f"estimator {name}: no covariance"
        sx, sy, sth = (N_SIGMA * s for s in st.estimate_sigma)
        return (f"estimator {name} {N_SIGMA:g}-sigma: x {sx * 1000:.1f} mm, y {sy * 1000:.1f} mm, "
                f"heading {math.degrees(sth):.2f} deg")

    def estimate_ellipse(self, n: int = 48) -> Optional[np.ndarray]:
        """The estimator's :data:`N_SIGMA` position ellipse about the robot's centroid, ``(n, 2)`` [m].

        From the status' 1-σ and x-y covariance (``estimators.base.covariance_ellipse``); None
        without a covariance or a pose.
        """
        st = self.state
        if st.estimate_sigma is None or st.base_xy is None or st.theta is None:
            return None
        from trajectory_tracking.estimators.base import covariance_ellipse

        sx, sy, _ = st.estimate_sigma
        cxy = st.estimate_cov_xy
        a, b, ang = covariance_ellipse([[sx * sx, cxy], [cxy, sy * sy]], N_SIGMA)
        lm = self.cfg.limits.l
        cx, cy = st.base_xy[0] - lm * math.cos(st.theta), st.base_xy[1] - lm * math.sin(st.theta)
        u = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
        ex, ey = a * np.cos(u), b * np.sin(u)
        c, s = math.cos(ang), math.sin(ang)
        return np.column_stack([cx + c * ex - s * ey, cy + s * ex + c * ey])

    # ------------------------------------------------------------------ loop
    def step(self) -> None:
        """One frame: events, backend poll, drawing."""
        for ev in pygame.event.get():
            self.handle_event(ev)
            if not self.running:
                return
        self._update()
        key = self._frame_key()
        if key != self._last_key or self.screenshot_requested:
            # redraw only when something visible changed (saves CPU for the 120 Hz executor)
            self._last_key = key
            self.draw()
            if self.screenshot_requested:
                self.screenshot_requested = False
                self.screenshot()
            pygame.display.flip()
        self.frames += 1

    def run(self, max_frames: Optional[int] = None) -> int:
        """Loop at ``fps`` until quit (or ``max_frames``); returns 0.

        The robot is stopped on the way out whatever happens (exception, window closed, Escape).
        """
        try:
            while self.running and (max_frames is None or self.frames < max_frames):
                self.step()
                self.clock.tick(self.cfg.fps)
        finally:
            if self.running:  # left by max_frames or an exception: still stop the robot
                self.backend.stop()
            self.backend.close()
            pygame.quit()
        return 0


def install_screenshot_signal(app: PlannerApp) -> bool:
    """Make ``SIGUSR1`` request a screenshot at the next frame (``kill -USR1 <pid>``).

    Returns:
        Whether the handler was installed (not on platforms without ``SIGUSR1``, nor off the main thread).
    """
    import signal

    sig = getattr(signal, "SIGUSR1", None)
    if sig is None:
        return False

    def _handler(signum: int, frame: Any) -> None:
        app.screenshot_requested = True

    try:
        signal.signal(sig, _handler)
    except ValueError:
        return False
    return True


def _now() -> float:
    import time

    return time.monotonic()


def _wrap(text: str, font: Any, width: int) -> List[str]:
    """Greedy word wrap of ``text`` to ``width`` pixels."""
    if not text:
        return [""]
    words = text.split(" ")
    out: List[str] = []
    cur = ""
    for w in words:
        cand = w if not cur else cur + " " + w
        if font.size(cand)[0] <= width or not cur:
            cur = cand
        else:
            out.append(cur)
            cur = w
    out.append(cur)
    return out
