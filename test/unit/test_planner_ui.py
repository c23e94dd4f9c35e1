"""Headless planner window (SDL dummy driver) driven by synthesized pygame events and a fake backend."""

from __future__ import annotations

import math
import os

os.environ["SDL_VIDEODRIVER"] = "dummy"
os.environ["SDL_AUDIODRIVER"] = "dummy"

import numpy as np
import pytest

pygame = pytest.importorskip("pygame")

from trajectory_tracking.model import BURGER  # noqa: E402
from trajectory_tracking.planner import Gains  # noqa: E402
from trajectory_tracking.planner_ui import ESTIMATE, PlannerApp, PlannerConfig, RobotState  # noqa: E402
from trajectory_tracking.trajectory import Trajectory, load_csv, save_csv  # noqa: E402


class FakeBackend:
    """Robot parked at ``base``; a sent trajectory 'runs' for ``run_polls`` polls, ending on it."""

    def __init__(self, base=(0.0, 0.0), theta=0.0, controller="robust", run_polls=5):
        self.state = RobotState(base_xy=base, theta=theta, state="idle", controller=controller)
        self.sent = []
        self.stops = 0
        self.closed = False
        self.run_polls = run_polls
        self._left = 0

    def send(self, traj):
        self.sent.append(traj)
        self._left = self.run_polls
        self.state.run_id += 1
        self.state.state = "running"

    def poll(self):
        st = self.state
        if self._left > 0:
            tr = self.sent[-1]
            i = int((self.run_polls - self._left) / self.run_polls * (len(tr) - 1))
            st.base_xy = tuple(tr.xy[i] + [0.003, 0.0])
            st.ref_xy = tuple(tr.xy[i])
            st.t = float(tr.t[i])
            st.e_norm = 0.003
            st.bound = 0.01
            st.transmissions += 1
            self._left -= 1
            if self._left == 0:
                st.base_xy = tuple(tr.xy[-1])
                st.e_norm = 0.001
                st.t = float(tr.t[-1])
                st.state = "finished"
        return RobotState(**vars(st))

    def stop(self):
        self.stops += 1

    def close(self):
        self.closed = True


def make_app(backend, **kw):
    cfg = PlannerConfig(**kw)
    app = PlannerApp(backend, cfg)
    app.step()
    return app


def px(app, xy):
    p = app.arena.to_pixel(np.asarray(xy, dtype=float))
    return (round(float(p[0])), round(float(p[1])))


def post_drag(app, pts_world):
    pts = [px(app, p) for p in pts_world]
    pygame.event.post(pygame.event.Event(pygame.MOUSEBUTTONDOWN, pos=pts[0], button=1))
    for q in pts[1:]:
        pygame.event.post(pygame.event.Event(pygame.MOUSEMOTION, pos=q, rel=(0, 0), buttons=(1, 0, 0)))
    pygame.event.post(pygame.event.Event(pygame.MOUSEBUTTONUP, pos=pts[-1], button=1))
    app.step()


def key(app, k, times=1):
    for _ in range(times):
        pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=k, mod=0, unicode=""))
        app.step()


def l_path(n=60):
    s = np.linspace(0, 1, n)
    return np.vstack([np.column_stack([0.02 + 0.4 * s, np.zeros(n)]),
                      np.column_stack([np.full(n - 1, 0.42), 0.3 * s[1:]])])


@pytest.fixture(autouse=True)
def _quit_pygame():
    yield
    pygame.quit()


def test_draw_space_arrows_space_sends_a_timed_path():
    be = FakeBackend(base=(0.0, 0.0))
    app = make_app(be, speed_mps=0.05, speed_step_mps=0.005, ds_m=0.005, gains=Gains(k=1.0, m=0.05))
    post_drag(app, l_path())
    assert app.phase == "draw" and len(app.drawn) > 50
    key(app, pygame.K_SPACE)
    assert app.phase == "preview" and app.traj is not None
    assert app.preview.ok
    key(app, pygame.K_UP, 2)
    assert app.speed == pytest.approx(0.06)
    key(app, pygame.K_DOWN)
    assert app.speed == pytest.approx(0.055)
    key(app, pygame.K_SPACE)
    assert app.phase == "running"
    assert len(be.sent) == 1
    tr = be.sent[0]
    assert tr.t[0] == 0.0 and np.all(np.diff(tr.t) > 0)
    # speed = chosen speed (never above; corner chords are shorter), spacing ds along the path
    v = tr.speed()[:-1]
    assert np.median(v) == pytest.approx(0.055, rel=1e-3)
    assert np.max(v) <= 0.055 * (1 + 1e-6)
    arc = np.hypot(*np.diff(tr.xy, axis=0).T)
    assert np.median(arc) == pytest.approx(0.005, rel=1e-3)
    assert np.max(arc) <= 0.005 * (1 + 1e-6)
    # drawn in pixels: the path's ends are where the mouse went, to within a pixel
    assert np.hypot(*(tr.xy[0] - [0.02, 0.0])) < 1.5 / app.arena.px_per_m
    assert np.hypot(*(tr.xy[-1] - [0.42, 0.3])) < 1.5 / app.arena.px_per_m
    assert tr.duration == pytest.approx(0.7 / 0.055, rel=0.02)
    # the run: trail, then the summary when the executor reports finished
    for _ in range(8):
        app.step()
    assert app.phase == "done"
    assert app.summary is not None and app.summary.final == pytest.approx(0.001)
    assert app.summary.transmissions == 5
    assert len(app.trail) >= 3
    # drawing again works
    post_drag(app, l_path()[::-1])
    key(app, pygame.K_SPACE)
    key(app, pygame.K_SPACE)
    assert len(be.sent) == 2


def test_speed_cap_enforced_from_the_actual_starting_error():
    k, m = 1.0, 0.05
    be = FakeBackend(base=(-0.5, -0.5))  # far from the path start: e0 > m, feedback saturated
    app = make_app(be, speed_mps=0.02, speed_step_mps=0.005, gains=Gains(k=k, m=m))
    post_drag(app, l_path())
    key(app, pygame.K_SPACE)
    e0 = math.hypot(0.02 + 0.5, 0.5)
    cap = min(BURGER.v_max, BURGER.l * BURGER.w_max) - k * min(m, e0)  # (2.15)
    for _ in range(40):
        key(app, pygame.K_UP)
        assert app.speed <= cap + 1e-12
        assert app.preview.w_bound <= BURGER.w_max + 1e-9
        assert app.preview.v_bound <= BURGER.v_max + 1e-9
    assert app.speed == pytest.approx(cap)
    assert "(2.15)" in app.speed_note and "w_max" in app.speed_note
    key(app, pygame.K_SPACE)
    assert len(be.sent) == 1
    assert be.sent[0].speed_max <= cap * (1 + 1e-6)
    # nearer start: a higher cap
    be2 = FakeBackend(base=(0.02, 0.0))
    app2 = make_app(be2, speed_mps=0.02, gains=Gains(k=k, m=m))
    post_drag(app2, l_path())
    key(app2, pygame.K_SPACE)
    key(app2, pygame.K_UP, 40)
    assert app2.speed == pytest.approx(BURGER.l * BURGER.w_max, abs=0.003)


def test_no_admissible_speed_is_refused_with_a_reason():
    be = FakeBackend(base=(-0.7, -0.7))
    app = make_app(be, gains=Gains(k=3.0, m=0.05))  # k m = 0.15 > l w_max = 0.135
    post_drag(app, l_path())
    key(app, pygame.K_SPACE)
    key(app, pygame.K_SPACE)
    assert be.sent == []
    assert "no admissible speed" in app.speed_note


@pytest.mark.parametrize("max_start", [0.3, 2.0])
def test_a_path_starting_far_from_the_robot_is_not_sent(max_start):
    """The trajectory gate (gates.start_refusal): the robot is ~0.7 m from the drawn start."""
    be = FakeBackend(base=(-0.5, -0.5))
    app = make_app(be, max_start_error_m=max_start)
    post_drag(app, l_path())
    key(app, pygame.K_SPACE)
    key(app, pygame.K_SPACE)
    if max_start < 0.7:
        assert be.sent == []
        assert "max_start_error_m = 0.3" in app.message and "m from the robot" in app.message
    else:
        assert len(be.sent) == 1


def test_escape_stops_the_robot_and_quits():
    be = FakeBackend()
    app = make_app(be)
    pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_ESCAPE, mod=0, unicode=""))
    assert app.run(max_frames=100) == 0
    assert be.stops >= 1 and be.closed and not app.running


def test_window_close_stops_the_robot():
    be = FakeBackend()
    app = make_app(be)
    pygame.event.post(pygame.event.Event(pygame.QUIT))
    app.run(max_frames=100)
    assert be.stops >= 1 and be.closed


def test_save_and_multi_segment_load(tmp_path):
    be = FakeBackend(base=(0.0, 0.0))
    app = make_app(be, save_dir=str(tmp_path), speed_mps=0.04)
    post_drag(app, l_path())
    key(app, pygame.K_SPACE)
    key(app, pygame.K_s)
    saved = list(tmp_path.glob("drawn_*.csv"))
    assert len(saved) == 1 and str(saved[0]) in app.message
    tr = load_csv(saved[0])
    assert np.median(tr.speed()[:-1]) == pytest.approx(0.04, rel=1e-3)
    # a two-segment file, each segment with its own speed
    t1 = np.linspace(0, 10, 51)
    seg1 = np.column_stack([0.3 * t1 / 10, np.zeros_like(t1)])          # 0.03 m/s
    t2 = np.linspace(12, 17, 51)
    seg2 = np.column_stack([np.full_like(t2, 0.3), 0.3 * (t2 - 12) / 5])  # 0.06 m/s
    multi = Trajectory(np.concatenate([t1, t2]), np.vstack([seg1, seg2]), np.r_[np.zeros(51), np.ones(51)])
    f = tmp_path / "street.csv"
    save_csv(f, multi)
    be2 = FakeBackend(base=(0.0, 0.0))
    app2 = make_app(be2, load_file=str(f))
    key(app2, pygame.K_l)
    assert app2.phase == "preview" and len(app2.segments) == 2
    assert app2.speed == pytest.approx(0.03, rel=1e-6)
    key(app2, pygame.K_SPACE)
    assert len(be2.sent) == 1
    for _ in range(8):
        app2.step()
    # robot stopped at the end of segment 1, waiting for space
    assert app2.phase == "preview" and app2.seg_index == 1
    assert app2.speed == pytest.approx(0.06, rel=1e-6)
    for _ in range(5):
        app2.step()
    assert len(be2.sent) == 1
    key(app2, pygame.K_DOWN)
    key(app2, pygame.K_SPACE)
    assert len(be2.sent) == 2
    assert np.median(be2.sent[1].speed()[:-1]) == pytest.approx(0.055, rel=1e-3)
    np.testing.assert_allclose(be2.sent[1].xy[0], [0.3, 0.0], atol=1e-9)
    for _ in range(8):
        app2.step()
    assert app2.phase == "done" and len(app2.summaries) == 2


def test_intermittent_triggers_drawn_and_screenshot(tmp_path):
    be = FakeBackend(controller="intermittent")
    shot = tmp_path / "shot.png"
    app = make_app(be, screenshot_path=str(shot), controller="intermittent")
    post_drag(app, l_path())
    key(app, pygame.K_SPACE)
    key(app, pygame.K_SPACE)
    for _ in range(3):
        app.step()
    assert len(app.triggers) >= 2
    key(app, pygame.K_p)
    assert shot.exists() and shot.stat().st_size > 1000


class FakeClock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


@pytest.mark.parametrize("controller", ["continuous", "intermittent"])
def test_offline_backend_follows_the_drawn_path(controller):
    from trajectory_tracking.cli.planner_offline import SimBackend

    clock = FakeClock()
    be = SimBackend(gains=Gains(k=1.0, m=0.05), controller=controller, start_base=(0.0, 0.0, 0.0),
                    clock=clock)
    app = make_app(be, controller=controller, gains=Gains(k=1.0, m=0.05))
    post_drag(app, l_path())
    key(app, pygame.K_SPACE)
    key(app, pygame.K_UP)
    key(app, pygame.K_SPACE)
    assert app.phase == "running"
    for _ in range(400):
        clock.t += 0.1
        app.step()
        if app.phase == "done":
            break
    assert app.phase == "done"
    s = app.summary
    assert s.final < 0.02 and s.max < 0.05
    if controller == "intermittent":
        assert 1 <= s.transmissions < 40 and app.triggers
    else:
        assert s.transmissions > 100  # the 10 Hz stream over ~13 s
    # the robot stays where the run ended; the next run starts from there
    assert np.hypot(*(np.asarray(be.pose[:2]) - [0.42, 0.3])) < 0.02


def test_offline_cli_opens_and_quits():
    from trajectory_tracking.cli.planner_offline import main

    assert main(["--offline", "--max-frames", "3", "--arena-width", "2", "--controller", "intermittent"]) == 0
    assert main(["--offline", "--max-frames", "2", "--load", "city_street_tb3", "--arena-width", "2"]) == 0


ELLIPSE_SIGMA = (0.02, 0.01, 0.05)  # 1-σ x [m], y [m], θ [rad]: large enough to be seen in pixels
ELLIPSE_COV_XY = 0.5 * 0.02 * 0.01  # correlation 0.5: a tilted ellipse


def test_the_estimators_3_sigma_shows_in_the_panel_and_around_the_robot(tmp_path):
    """While running: the panel's 3-σ line and the ellipse (Mahalanobis distance 3) about the centroid."""
    be = FakeBackend(run_polls=40)
    shot = tmp_path / "est.png"
    app = make_app(be, screenshot_path=str(shot))
    assert app.estimator_line() == "" and app.estimate_ellipse() is None  # no estimator
    be.state.estimator = "ekf:use_yaw=1"
    be.state.estimate_sigma = ELLIPSE_SIGMA
    be.state.estimate_cov_xy = ELLIPSE_COV_XY
    post_drag(app, l_path())
    key(app, pygame.K_SPACE)
    key(app, pygame.K_SPACE)
    app.step()
    assert app.phase == "running"
    line = app.estimator_line()
    assert line.startswith("estimator ekf 3-sigma") and "x 60.0 mm" in line and "y 30.0 mm" in line
    assert f"heading {math.degrees(0.15):.2f} deg" in line
    ell = app.estimate_ellipse()
    st = app.state
    lm = app.cfg.limits.l
    c = np.array([st.base_xy[0] - lm * math.cos(st.theta), st.base_xy[1] - lm * math.sin(st.theta)])
    cov = np.array([[0.02**2, ELLIPSE_COV_XY], [ELLIPSE_COV_XY, 0.01**2]])
    d = ell - c
    maha = np.sqrt(np.einsum("ni,ij,nj->n", d, np.linalg.inv(cov), d))
    assert np.allclose(maha, 3.0)
    # drawn: the ellipse's colour on the screen at its points (within a pixel)
    key(app, pygame.K_p)  # a frame: the robot moved
    img = pygame.image.load(str(shot))
    ell = app.estimate_ellipse()
    hits = 0
    for q in app._pxs(ell):
        near = [img.get_at((q[0] + i, q[1] + j))[:3] for i in (-1, 0, 1) for j in (-1, 0, 1)]
        hits += any(tuple(p) == ESTIMATE for p in near)
    assert hits >= 0.8 * len(ell)
    # an estimator without a covariance says so
    be.state.estimate_sigma = None
    app.step()
    assert app.estimator_line() == "estimator ekf: no covariance" and app.estimate_ellipse() is None


def test_the_sweeps_tube_shows_beside_the_bound_while_running():
    """The status' tube (tube_probability, tube_m) is a panel line right after the bound's."""
    be = FakeBackend(run_polls=40)
    app = make_app(be)
    assert app.tube_line() == ""  # no tube_table: no line
    be.state.tube = (0.99, 0.0123)
    post_drag(app, l_path())
    key(app, pygame.K_SPACE)
    key(app, pygame.K_SPACE)
    shown: list = []
    draw_text = app._text

    def spy(lines, *a, **kw):
        shown.extend(text for text, _ in lines)
        return draw_text(lines, *a, **kw)

    app._text = spy
    app.step()
    assert app.phase == "running"
    assert app.tube_line() == "tube U_0.99 1.23 cm (sweep, not a guarantee)"
    i = next(i for i, s in enumerate(shown) if s.startswith("bound "))
    assert shown[i + 1] == app.tube_line()
    be.state.tube = (0.99, math.inf)  # never shown as a number when not finite
    app.step()
    assert app.tube_line() == ""


def test_the_caption_names_the_robot_driven_among_several():
    make_app(FakeBackend(), robot="tb3_1")
    assert pygame.display.get_caption()[0] == "trajectory_tracking planner (robot tb3_1)"
    make_app(FakeBackend())
    assert pygame.display.get_caption()[0] == "trajectory_tracking planner"
