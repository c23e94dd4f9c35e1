"""The planner window's planning actions (a mixin of ``planner_ui.PlannerApp``).

Time the drawn or loaded path, change the speed, send, load, save, clear, switch robot, quit,
screenshot.
"""

from __future__ import annotations

import datetime
import math
import os
from typing import List, Optional

import numpy as np
import pygame

from trajectory_tracking.errors import TrackingError
from trajectory_tracking.gates import start_refusal
from trajectory_tracking.planner import (
    resample_path,
    segment_polylines,
    segment_speed,
    starting_error,
    step_speed,
)
from trajectory_tracking.planner_robots import next_robot
from trajectory_tracking.planner_ui_state import PlannerFields, RobotState, _now
from trajectory_tracking.trajectory import Trajectory, save_csv
from trajectory_tracking.trajectory import load as load_trajectory


class PlannerActions(PlannerFields):
    """What the keys do to the plan (see :class:`~trajectory_tracking.planner_ui.PlannerApp`)."""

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

    def cycle_robot(self) -> None:
        """Tab: drive the next robot of the graph (a backend with ``robots`` and ``switch_robot``).

        Sends nothing and stops nothing: the previous robot keeps doing what it was doing. The
        drawn path and its plan are kept (re-timed from the new robot's pose, under the gains and
        limits ``switch_robot`` returns: its executor's); the run's displays (trail, triggers,
        error, summary) are the new robot's. Refused while a run is shown.
        """
        robots = getattr(self.backend, "robots", None)
        switch = getattr(self.backend, "switch_robot", None)
        if robots is None or switch is None:
            self.message = "one robot: this planner drives one robot only"
            return
        if self.phase == "running":
            self.message = "a run is in progress: wait for its end to switch robot"
            return
        previous = self.cfg.robot
        try:
            target, line = next_robot(previous, robots())
            if target is None:
                self.message = line
                return
            settings = switch(target) or {}
        except (TrackingError, ValueError) as exc:  # the new robot's executor parameters: not switched
            self.message = f"robot not switched: {exc}"
            return
        for name, value in settings.items():  # the new robot's executor: gains, limits, controller
            if hasattr(self.cfg, name):
                setattr(self.cfg, name, value)
        self.cfg.robot = target
        pygame.display.set_caption(f"trajectory_tracking planner (robot {target})")
        self.state = RobotState(controller=self.cfg.controller)
        self.trail, self.triggers, self.err_t, self.err_e = [], [], [], []
        self._tx0 = self._last_tx = self._sent_run_id = 0
        self.summary = None
        self.last_paths = []
        if self.traj is not None:
            self._plan()  # the start error is the new robot's (unknown until its pose arrives)
        self.message = line + (f"; {previous} keeps what it was doing" if previous else "")
        print(f"planner: {self.message}", flush=True)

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
