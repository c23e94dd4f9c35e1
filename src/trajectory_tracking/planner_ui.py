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
``c``/``Backspace`` clears; ``p`` writes a screenshot; ``Tab`` drives the next robot of the graph
(several robots; nothing sent nor stopped); ``Escape`` or closing the window quits and stops the
robot.
"""

from __future__ import annotations

import math
import os
from typing import Any, List, Optional, Sequence, Tuple

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import numpy as np
import pygame

from trajectory_tracking.controllers import registry
from trajectory_tracking.planner import ArenaTransform, BoundPreview, RunSummary, summarize_run
from trajectory_tracking.planner_ui_draw import PlannerDrawing
from trajectory_tracking.planner_ui_plan import PlannerActions
from trajectory_tracking.planner_ui_state import (  # noqa: F401  (re-exported: the window's types and colours)
    BOUND,
    ESTIMATE,
    FINISHED_STATES,
    N_SIGMA,
    RUNNING_STATES,
    TEXT,
    TRIGGER,
    WARN,
    Backend,
    PlannerConfig,
    PlannerFields,
    RobotState,
    _now,
)
from trajectory_tracking.trajectory import Trajectory

__all__ = ["Backend", "PlannerApp", "PlannerConfig", "RobotState", "install_screenshot_signal"]


class PlannerApp(PlannerActions, PlannerDrawing):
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
            pygame.display.set_caption("trajectory_tracking planner"
                                       + (f" (robot {self.cfg.robot})" if self.cfg.robot else ""))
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
        elif key == pygame.K_TAB:
            self.cycle_robot()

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
