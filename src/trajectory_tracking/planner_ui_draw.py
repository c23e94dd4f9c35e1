"""The planner window's drawing (a mixin of ``planner_ui.PlannerApp``).

The arena (background, legend), the run's overlays (path, reference, bound circle, trail,
triggers, the estimator's ellipse, heading) and the text panel.
"""

from __future__ import annotations

import math
from typing import Any, List, Optional, Sequence, Tuple

import numpy as np
import pygame

from trajectory_tracking.planner_ui_state import (
    ARENA,
    BG,
    BODY,
    BORDER,
    BOUND,
    DRAWN,
    ESTIMATE,
    GRID,
    N_SIGMA,
    PATH,
    REF,
    ROBOT,
    TEXT,
    TRAIL,
    TRIGGER,
    WARN,
    PlannerFields,
)


class PlannerDrawing(PlannerFields):
    """One frame of the window (see :class:`~trajectory_tracking.planner_ui.PlannerApp`)."""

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
                len(self.last_paths), st.estimator, self.cfg.robot,
                None if st.estimate_sigma is None else tuple(round(x, 5) for x in st.estimate_sigma),
                None if st.tube is None else (st.tube[0], round(st.tube[1], 4)),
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
            ("trajectory_tracking planner" + (f"   robot {self.cfg.robot}" if self.cfg.robot else ""), TEXT),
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
            tube = self.tube_line()
            if tube:
                lines.append((tube, BOUND))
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
            ("c: clear   p: screenshot   Tab: next robot", DRAWN),
            ("Esc: quit", DRAWN),
        ]
        self._text(help_lines, px0, max(y + 6, self.screen.get_height() - 4 * self.small.get_linesize() - 10),
                   font=self.small)

    def tube_line(self) -> str:
        """The panel's tube line beside the bound: the sweep's ``U_p`` now (``""``: no tube)."""
        tb = self.state.tube
        if tb is None or not (math.isfinite(tb[0]) and math.isfinite(tb[1])):
            return ""
        return f"tube U_{tb[0]:g} {tb[1] * 100:.2f} cm (sweep, not a guarantee)"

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
