"""launch/replay.launch on a several-robot bag: the planner shows robot I, Tab the bag's next robot.

Each live case writes a small bag here (:class:`trajectory_tracking.bagio.BagWriter`: each robot
standing still at its own spot, its mocap body ``zb`` at 10 Hz and its ``executor/status``),
replays it with ``roslaunch -p PORT replay.launch loop:=true`` (its own master, ``ROS_HOME`` a
temporary folder) and the planner headless (``SDL_VIDEODRIVER=dummy``), then reads what the
window shows: ``SIGUSR1`` (the planner's pid from its node API) makes the planner save its window
(``planner_args:=--screenshot FILE``), and the base-point dot (the window's ``TRAIL`` colour) must
cover at least :data:`MIN_DOT_PX` pixels around the expected robot's spot and none around the
others'. Cases: ``planner_robot:=1`` on a three-robot bag (robot tb3_1 shown, not tb3_0 or tb3_2);
the same with ``--robot-cycle`` (the planner presses Tab itself once a second robot's status is
published: only the bag plays them, no executor runs) -> tb3_2 shown and only tb3_2's topics
subscribed; a one-robot bag with the default arguments (the unprefixed layout, as before).
The launch's resolved configuration is checked without ROS running (the planner's parameters,
the RViz configuration).

Parameters (environment): ``TT_REPLAY_MULTI_DEADLINE_S`` (per case, default :data:`DEADLINE_S`).
"""
import os
import shutil
import signal
import subprocess
import sys
import time
import xmlrpc.client
from pathlib import Path

import pytest
from launch_util import free_port  # test/unit/launch_util.py

ROOT = Path(__file__).resolve().parents[2]

DEADLINE_S = float(os.environ.get("TT_REPLAY_MULTI_DEADLINE_S", "60"))
"""One case (roslaunch up, the planner wired, the robot shown) within this [s] (a loaded 2-core host)."""

MIN_DOT_PX = 20
"""The shown robot's base-point dot (radius 4 px: ~49 px) covers at least this many pixels."""

SPOT_RADIUS_PX = 7
"""Pixels counted around a robot's spot."""

SPOTS = {"tb3_0": (-0.45, -0.45), "tb3_1": (0.45, 0.45), "tb3_2": (-0.45, 0.45)}
"""Where each robot of the several-robot bag stands [m] (inside the planner's default 1.5 m arena)."""

ONE_SPOT = (0.3, -0.2)
"""Where the robot of the one-robot bag stands [m]."""

needs_roslaunch = pytest.mark.skipif(
    shutil.which("roslaunch") is None or "ROS_PACKAGE_PATH" not in os.environ,
    reason="roslaunch and a sourced workspace (./rosenv) are needed")


def _write_bag(path: Path, spots) -> Path:
    """A 4 s bag of robots standing still: ``{ns: (x, y)}``, ``""`` the one-robot names."""
    from trajectory_tracking.bagio import BagWriter
    from trajectory_tracking.multi_robot import robot_topic

    with BagWriter(path) as w:
        for i in range(40):
            t = 100.0 + 0.1 * i  # simulated time well above 0 (rospy's "no time yet")
            for ns, (x, y) in spots.items():
                w.write_pose(robot_topic(ns, "/vrpn_client_node/zb/pose"), t, x, y, yaw=0.5)
                if i % 5 == 0:
                    w.write_status(t, {"state": "finished", "t": 0.0}, stamp=t,
                                   topic=robot_topic(ns, "/executor/status"))
    return path


def _spot_px(xy, params):
    """The window pixel of world point ``xy``: the planner's arena and window (``params``, else defaults)."""
    import numpy as np

    from trajectory_tracking.params import declared
    from trajectory_tracking.planner import ArenaTransform
    from trajectory_tracking.planner_ui_state import PlannerConfig

    d = {k: params.get(k, p.default) for k, p in declared("planner").items()}
    w, h = d["arena_width_m"], d["arena_height_m"]
    x0 = -w / 2 if d["arena_x_min_m"] is None else d["arena_x_min_m"]
    y0 = -h / 2 if d["arena_y_min_m"] is None else d["arena_y_min_m"]
    arena_px = (d["window_width_px"] - PlannerConfig().panel_px, d["window_height_px"])
    p = ArenaTransform.fit(w, h, x0, y0, arena_px).to_pixel(np.asarray(xy, dtype=float))
    return round(float(p[0])), round(float(p[1]))


def _dot_pixels(png: Path, spots, params):
    """``{name: pixels of the base-point colour within SPOT_RADIUS_PX of its spot}`` in ``png``.

    ``params``: the planner's private parameters set (its arena and window; unset: the defaults).
    """
    import numpy as np

    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    import pygame

    from trajectory_tracking.planner_ui_state import TRAIL

    rgb = pygame.surfarray.array3d(pygame.image.load(str(png)))  # (width, height, 3)
    mask = np.all(rgb == np.asarray(TRAIL), axis=2)
    xs, ys = np.mgrid[0:mask.shape[0], 0:mask.shape[1]]
    out = {}
    for name, xy in spots.items():
        px, py = _spot_px(xy, params)
        near = (xs - px) ** 2 + (ys - py) ** 2 <= SPOT_RADIUS_PX ** 2
        out[name] = int(np.count_nonzero(mask & near))
    return out


class Replay:
    """``roslaunch -p PORT trajectory_tracking replay.launch ARGS`` with the planner headless."""

    def __init__(self, tmp: Path, args):
        self.port = free_port()
        self.uri = f"http://127.0.0.1:{self.port}"
        self.shot = tmp / "planner.png"
        self.log = tmp / "roslaunch.log"
        env = dict(os.environ, ROS_HOME=str(tmp / "home"), ROS_MASTER_URI=self.uri, SDL_VIDEODRIVER="dummy",
                   SDL_AUDIODRIVER="dummy")
        self._out = open(self.log, "w")
        self.proc = subprocess.Popen(
            ["roslaunch", "-p", str(self.port), "trajectory_tracking", "replay.launch", "loop:=true",
             *args], stdout=self._out, stderr=subprocess.STDOUT, text=True, env=env, start_new_session=True)

    def text(self) -> str:
        return self.log.read_text(errors="replace")

    def tail(self) -> str:
        """The launch's output for a failure, without rosbag play's progress lines."""
        lines = [ln for ln in self.text().replace("\r", "\n").splitlines()
                 if ln.strip() and "Bag Time" not in ln]
        return "\n".join(lines[-40:])

    def planner_topics(self):
        """(published, subscribed) topic names of ``/planner`` on this master."""
        import rosgraph

        pubs, subs, _ = rosgraph.Master("/test_replay_multi", master_uri=self.uri).getSystemState()
        return ({t for t, nodes in pubs if "/planner" in nodes},
                {t for t, nodes in subs if "/planner" in nodes})

    def planner_params(self):
        """The planner's private parameters on this master (``{name: value}``)."""
        import rosgraph

        master = rosgraph.Master("/test_replay_multi", master_uri=self.uri)
        names = [n for n in master.getParamNames() if n.startswith("/planner/")]
        return {n[len("/planner/"):]: master.getParam(n) for n in names}

    def planner_pid(self) -> int:
        import rosgraph

        node = rosgraph.Master("/test_replay_multi", master_uri=self.uri).lookupNode("/planner")
        code, msg, pid = xmlrpc.client.ServerProxy(node).getPid("/test_replay_multi")
        assert code == 1, msg
        return int(pid)

    def wait(self, cond, deadline: float, what: str):
        """Poll ``cond()`` (exceptions: not yet) until it is truthy, before ``deadline``; its value."""
        last = None
        while time.monotonic() < deadline:
            assert self.proc.poll() is None, \
                f"replay.launch ended ({self.proc.returncode}) {what}:\n{self.tail()}"
            try:
                val = cond()
                last = None
            except Exception as exc:  # the master or the node is not up yet
                last = exc
                val = None
            if val:
                return val
            time.sleep(0.2)
        pytest.fail(f"{what} not within the deadline{f' ({last})' if last else ''}:\n{self.tail()}")

    def screenshot(self, deadline: float) -> Path:
        """The planner's window now (SIGUSR1: it saves at its next frame)."""
        seen = self.text().count(f"planner: screenshot {self.shot}")
        os.kill(self.planner_pid(), signal.SIGUSR1)
        self.wait(lambda: self.text().count(f"planner: screenshot {self.shot}") > seen, deadline,
                  "the planner's screenshot")
        return self.shot

    def shown(self, spots, deadline: float):
        """Screenshots until a robot's dot shows at one of ``spots``; the pixel counts of the last."""
        def one():
            counts = _dot_pixels(self.screenshot(deadline), spots, self.planner_params())
            return counts if max(counts.values()) >= MIN_DOT_PX else None
        return self.wait(one, deadline, f"a robot's base point at one of {spots}")

    def close(self):
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(timeout=10)
        self._out.close()


@pytest.fixture
def replay(tmp_path):
    started = []

    def start(args, planner_args=""):
        r = Replay(tmp_path, [*args, f"planner_args:=--screenshot {tmp_path / 'planner.png'} {planner_args}"])
        started.append(r)
        return r

    yield start
    for r in started:
        r.close()


@pytest.mark.ros
@needs_roslaunch
@pytest.mark.parametrize("cycle, want", [(False, "tb3_1"), (True, "tb3_2")])
def test_a_several_robot_bag_shows_the_chosen_robot_and_tab_the_next(cycle, want, tmp_path, replay):
    bag = _write_bag(tmp_path / "multi.bag", SPOTS)
    t0 = time.monotonic()
    deadline = t0 + DEADLINE_S
    r = replay([f"bag:={bag}", "planner_robot:=1"], "--robot-cycle" if cycle else "")
    if cycle:  # the planner pressed Tab once tb3_0's or tb3_2's status was published (by the bag)
        r.wait(lambda: f"now driving robot {want}" in r.text(), deadline, f"the switch to {want}")

    def wired():
        _, subs = r.planner_topics()
        return f"/vrpn_client_node/{want}/zb/pose" in subs and f"/{want}/executor/status" in subs

    r.wait(wired, deadline, f"the planner subscribed to {want}'s topics")
    counts = r.shown(SPOTS, deadline)
    pubs, subs = r.planner_topics()
    foreign = sorted(t for t in pubs | subs if t not in ("/rosout", "/clock") and f"/{want}/" not in t)
    print(f"MEASURED replay planner_robot:=1{' + Tab' if cycle else ''}: dot pixels {counts} "
          f"(robot {want} expected, >= {MIN_DOT_PX}), shown {time.monotonic() - t0:.1f} s after the launch",
          flush=True)
    assert counts[want] >= MIN_DOT_PX, f"robot {want} not shown: {counts}"
    assert all(n == 0 for ns, n in counts.items() if ns != want), f"another robot shown: {counts}"
    assert foreign == [], f"the planner uses topics not {want}'s: {foreign}"


@pytest.mark.ros
@needs_roslaunch
def test_a_one_robot_bag_replays_as_before(tmp_path, replay):
    bag = _write_bag(tmp_path / "one.bag", {"": ONE_SPOT})
    t0 = time.monotonic()
    deadline = t0 + DEADLINE_S
    r = replay([f"bag:={bag}"])
    r.wait(lambda: "/vrpn_client_node/zb/pose" in r.planner_topics()[1], deadline,
           "the planner subscribed to /vrpn_client_node/zb/pose")
    counts = r.shown({"robot": ONE_SPOT}, deadline)
    print(f"MEASURED replay one-robot bag: dot pixels {counts} (>= {MIN_DOT_PX}), "
          f"shown {time.monotonic() - t0:.1f} s after the launch", flush=True)
    assert counts["robot"] >= MIN_DOT_PX, counts


def _config(args, monkeypatch):
    rl_config = pytest.importorskip("roslaunch.config", reason="roslaunch (ROS) is not installed")
    path = str(ROOT / "launch" / "replay.launch")
    monkeypatch.setattr(sys, "argv", ["roslaunch", path, *args])  # roslaunch reads name:=value there
    return rl_config.load_config_default([path], None, verbose=False)


@pytest.mark.ros
@pytest.mark.parametrize("args, robot_ns, rviz", [
    ([], None, "tracking.rviz"),
    (["planner_robot:=1"], "tb3_1", "multi.rviz"),
    (["planner_robot:=0", "planner:=false"], None, "multi.rviz"),
    (["planner_robot:=3", "rviz_config:=tracking"], "tb3_3", "tracking.rviz"),
])
def test_the_launch_configuration(args, robot_ns, rviz, monkeypatch):
    config = _config(["bag:=/tmp/x.bag", "rviz:=true", *args], monkeypatch)
    nodes = {n.namespace + n.name: n for n in config.nodes}
    params = {k: v.value for k, v in config.params.items()}
    assert nodes["/rviz"].args.endswith("/rviz/" + rviz), nodes["/rviz"].args
    if "planner:=false" in args:
        assert "/planner" not in nodes
        return
    assert params.get("/planner/robot_ns") == robot_ns, params
    if robot_ns is not None:  # multi.launch's window: the robots' default paths need 2 m
        assert params["/planner/arena_width_m"] == 2.0, params
    # the one-robot layout: the planner's parameters and command line as before planner_robot existed
    if robot_ns is None:
        assert {k for k in params if k.startswith("/planner/")} == {"/planner/controller"}, params
        assert nodes["/planner"].args.strip() == "", nodes["/planner"].args


@pytest.mark.ros
@pytest.mark.parametrize("bad", ["4", "tb3_1", "-1", "x"])
def test_a_bad_planner_robot_stops_the_launch_naming_the_rule(bad, monkeypatch):
    rl_core = pytest.importorskip("roslaunch.core", reason="roslaunch (ROS) is not installed")
    with pytest.raises(rl_core.RLException, match="planner_robot_must_be_0_to_3_or_empty"):
        _config(["bag:=/tmp/x.bag", f"planner_robot:={bad}"], monkeypatch)
