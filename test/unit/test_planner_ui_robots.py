"""The planner window's Tab key: the next robot of the graph (headless, fake backends)."""

from __future__ import annotations

import os

os.environ["SDL_VIDEODRIVER"] = "dummy"
os.environ["SDL_AUDIODRIVER"] = "dummy"

import pytest

pygame = pytest.importorskip("pygame")

from test_planner_ui import FakeBackend, key, l_path, make_app, post_drag  # noqa: E402


class MultiBackend(FakeBackend):
    """A FakeBackend over several robots, each parked at its own base point."""

    def __init__(self, bases, current):
        super().__init__(base=bases[current])
        self.bases = bases
        self.robot_ns = current
        self.switches = []
        self.sent_to = []
        self.settings = {}

    def robots(self):
        return tuple(sorted(self.bases))

    def switch_robot(self, ns):
        self.switches.append(ns)
        self.robot_ns = ns
        self.state.base_xy = self.bases[ns]
        return self.settings.get(ns, {})

    def send(self, traj):
        self.sent_to.append(self.robot_ns)
        super().send(traj)


@pytest.mark.parametrize("n_robots", [2, 3])
def test_tab_cycles_the_robots_keeping_the_drawing_and_sending_nothing(n_robots):
    bases = {f"tb3_{i}": (0.01 * i, 0.0) for i in range(n_robots)}
    be = MultiBackend(bases, "tb3_0")
    app = make_app(be, robot="tb3_0")
    post_drag(app, l_path())
    key(app, pygame.K_SPACE)  # preview
    drawn = list(app.drawn)
    for i in range(1, n_robots + 1):
        key(app, pygame.K_TAB)
        want = f"tb3_{i % n_robots}"
        assert be.robot_ns == want and app.cfg.robot == want
        assert want in app.message and "keeps what it was doing" in app.message
        assert app.drawn == drawn and app.phase == "preview"
    assert be.sent == [] and be.stops == 0  # switching sends and stops nothing
    key(app, pygame.K_TAB)
    key(app, pygame.K_SPACE)  # send: to the robot chosen only
    assert be.sent_to == ["tb3_1"]


def test_the_new_robots_executor_settings_replace_the_old_ones():
    from trajectory_tracking.model import RobotLimits
    from trajectory_tracking.planner import Gains

    be = MultiBackend({"tb3_0": (0.0, 0.0), "tb3_1": (0.0, 0.0)}, "tb3_0")
    slow = RobotLimits(0.05, 1.0, 0.048)
    be.settings["tb3_1"] = {"limits": slow, "gains": Gains(k=2.0, m=0.05), "controller": "intermittent",
                            "not_a_field": 1}
    app = make_app(be, robot="tb3_0")
    post_drag(app, l_path())
    key(app, pygame.K_SPACE)
    key(app, pygame.K_TAB)
    assert app.cfg.limits == slow and app.cfg.gains.k == 2.0 and app.cfg.controller == "intermittent"
    assert not hasattr(app.cfg, "not_a_field")
    assert app.preview is not None and app.preview.v_max == slow.v_max  # re-timed under the new limits


def test_tab_is_refused_during_a_run():
    be = MultiBackend({"tb3_0": (0.0, 0.0), "tb3_1": (0.0, 0.1)}, "tb3_0")
    be.run_polls = 1000
    app = make_app(be, robot="tb3_0")
    post_drag(app, l_path())
    key(app, pygame.K_SPACE, 2)
    assert app.phase == "running"
    key(app, pygame.K_TAB)
    assert be.switches == [] and "run is in progress" in app.message


def test_one_robot_tab_is_a_no_op_with_a_message():
    be = FakeBackend()  # no robots(): a single-robot backend (offline planner, sim.launch alike)
    app = make_app(be)
    key(app, pygame.K_TAB)
    assert "one robot" in app.message and app.cfg.robot == ""
    be2 = MultiBackend({"tb3_0": (0.0, 0.0)}, "tb3_0")
    app2 = make_app(be2, robot="tb3_0")
    key(app2, pygame.K_TAB)
    assert be2.switches == [] and "one robot" in app2.message
