"""The planner's real window under Xvfb, driven by xdotool, against the simulated ROS graph.

``roslaunch -p PORT trajectory_tracking hand_drawn.launch`` (its own master) on a private X
display; xdotool drags a path with the mouse, presses space, Up, space; the simulated robot
follows it; the test reads ``executor/status`` and the planner's printed summary, asserts the
final error is under 2 cm, takes screenshots with the planner's own ``p`` key (pygame saves its
window surface: no screenshot program is needed; each must be the window's size) and quits with
Escape, which must end the launch (the planner is required) with the robot stopped.
A second test runs ``multi.launch robots:=2 planner_robot:=0`` and presses ``Tab``: the window's
caption must name ``tb3_1`` within 10 s, and Escape stop tb3_1.

Run: ``./rosenv .venv/bin/python -m pytest -q test/xvfb/test_planner_xvfb.py``. Screenshots go to
``$PLANNER_SCREENSHOT_DIR`` when set (else the test's tmp dir); ``PLANNER_XVFB_CONTROLLER=intermittent``
runs the event-triggered executor instead (final error under ε = 5 cm, fewer transmissions).
Skips (with the reason) without Xvfb, xdotool, roslaunch, rospy or the built workspace (`make setup`
installs them all; tools/check_installs.py checks that it does).
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import signal
import socket
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


def _need(tool: str) -> None:
    if shutil.which(tool) is None:
        pytest.skip(f"{tool} is not installed (Debian: apt-get install xvfb xdotool)")


def _free_display() -> int:
    for n in range(91, 200):
        if not os.path.exists(f"/tmp/.X{n}-lock") and not os.path.exists(f"/tmp/.X11-unix/X{n}"):
            return n
    pytest.skip("no free X display number")
    return -1


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _xdo(env, *args: str) -> str:
    return subprocess.run(["xdotool", *args], env=env, check=True, capture_output=True, text=True,
                          timeout=10).stdout


def _shot(env, logtext, app_png: Path, path: Path, timeout_s: float = 10.0) -> None:
    """Press ``p`` in the planner's window: it saves its own surface to ``app_png``; move it to ``path``."""
    seen = logtext().count(f"planner: screenshot {app_png}")
    _xdo(env, "key", "p")
    deadline = time.monotonic() + timeout_s
    while logtext().count(f"planner: screenshot {app_png}") <= seen:
        assert time.monotonic() < deadline, "the planner wrote no screenshot after p:\n" + logtext()[-2000:]
        time.sleep(0.1)
    shutil.move(str(app_png), str(path))


def _png_size(path: Path):
    """(width, height) from a PNG's IHDR chunk."""
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")


@pytest.fixture
def xdisplay():
    _need("Xvfb")
    _need("xdotool")
    n = _free_display()
    proc = subprocess.Popen(["Xvfb", f":{n}", "-screen", "0", "1280x1024x24", "-nolisten", "tcp"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    sock = f"/tmp/.X11-unix/X{n}"
    for _ in range(100):
        if os.path.exists(sock):
            break
        time.sleep(0.05)
    else:
        proc.kill()
        pytest.skip("Xvfb did not start")
    yield f":{n}"
    proc.terminate()
    try:
        proc.wait(5)
    except subprocess.TimeoutExpired:
        proc.kill()


def test_drawn_path_is_followed(xdisplay, tmp_path):
    if not (ROOT / ".ws" / "devel" / "setup.bash").exists():
        pytest.skip("no catkin workspace: run `make setup`")
    _need("roslaunch")
    rospy = pytest.importorskip("rospy")
    from std_msgs.msg import String

    from trajectory_tracking.planner import ArenaTransform

    out_dir = Path(os.environ.get("PLANNER_SCREENSHOT_DIR", str(tmp_path)))
    controller = os.environ.get("PLANNER_XVFB_CONTROLLER", "robust")
    out_dir.mkdir(parents=True, exist_ok=True)
    app_png = tmp_path / "planner_app.png"  # where the planner's p key writes
    port = _free_port()
    env = dict(os.environ, DISPLAY=xdisplay, ROS_MASTER_URI=f"http://localhost:{port}",
               ROS_HOME=str(tmp_path / "ros"), PYGAME_HIDE_SUPPORT_PROMPT="1")
    log = open(tmp_path / "launch.log", "w")
    launch = subprocess.Popen(
        [str(ROOT / "rosenv"), "roslaunch", "-p", str(port), "trajectory_tracking", "hand_drawn.launch",
         f"controller:={controller}", f"output_dir:={tmp_path / 'run'}",
         f"planner_args:=--screenshot {app_png}"],
        env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)

    def logtext() -> str:
        log.flush()
        return (tmp_path / "launch.log").read_text(errors="replace")

    try:
        # -- the window
        win = ""
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not win:
            assert launch.poll() is None, "roslaunch exited early:\n" + logtext()[-3000:]
            r = subprocess.run(["xdotool", "search", "--classname", "planner"], env=env,
                               capture_output=True, text=True)
            win = r.stdout.split()[0] if r.stdout.split() else ""
            time.sleep(0.5)
        assert win, "the planner window did not appear:\n" + logtext()[-3000:]
        shell = _xdo(env, "getwindowgeometry", "--shell", win)
        geo = {k.lower(): int(v) for k, v in re.findall(r"(\w+)=(\d+)", shell)}
        wx, wy, ww, wh = (geo[k] for k in ("x", "y", "width", "height"))
        arena = ArenaTransform.fit(1.5, 1.5, -0.75, -0.75, (ww - 360, wh))  # as PlannerApp (defaults)

        # -- the graph, seen from here
        os.environ["ROS_MASTER_URI"] = env["ROS_MASTER_URI"]
        rospy.init_node("planner_xvfb_test", anonymous=True, disable_signals=True)
        from geometry_msgs.msg import PoseStamped, Twist

        pose = rospy.wait_for_message("/vrpn_client_node/zb/pose", PoseStamped, timeout=30)
        zb = np.array([pose.pose.position.x, pose.pose.position.y])
        statuses = []
        lock = threading.Lock()

        def on_status(msg):
            with lock:
                statuses.append(json.loads(msg.data))

        rospy.Subscriber("/executor/status_json", String, on_status)
        time.sleep(1.0)

        def to_screen(xy):
            p = arena.to_pixel(np.asarray(xy, dtype=float))
            return str(round(wx + p[0])), str(round(wy + p[1]))

        # -- draw: from 1 cm ahead of the robot's base point, an arch 0.4 m long and 0.25 m high
        s = np.linspace(0.0, 1.0, 61)
        pts = np.column_stack([zb[0] + 0.01 + 0.4 * s, zb[1] + 0.25 * np.sin(np.pi * s)])
        _xdo(env, "mousemove", *to_screen(pts[0]))
        time.sleep(0.2)
        _xdo(env, "mousedown", "1")
        for p in pts[1:]:
            _xdo(env, "mousemove", *to_screen(p))
            time.sleep(0.02)
        _xdo(env, "mouseup", "1")
        time.sleep(0.3)
        _xdo(env, "key", "space")  # time it at the current speed, preview the (2.15) bounds
        time.sleep(0.3)
        _xdo(env, "key", "Up")  # +0.005 m/s
        time.sleep(0.3)
        _shot(env, logtext, app_png, out_dir / "planner_preview.png")
        assert _png_size(out_dir / "planner_preview.png") == (ww, wh)
        _xdo(env, "key", "space")  # send
        t_sent = time.monotonic()

        # -- the run
        mid_done = False
        finished = False
        while time.monotonic() - t_sent < 60:
            with lock:
                st = statuses[-1] if statuses else {}
            if st.get("state") == "running" and not mid_done and (st.get("t") or 0) > 6.0:
                _shot(env, logtext, app_png, out_dir / "planner_running.png")
                mid_done = True
            if "planner: run finished" in logtext():
                finished = True
                break
            time.sleep(0.2)
        text = logtext()
        assert finished, "the run did not finish:\n" + text[-3000:]
        with lock:
            seen = [x.get("state") for x in statuses]
        assert "running" in seen and seen[-1] == "finished"
        time.sleep(0.5)
        _shot(env, logtext, app_png, out_dir / "planner_done.png")
        assert _png_size(out_dir / "planner_done.png") == (ww, wh)
        m = re.search(r"planner: run finished: RMS error\s+([\d.]+) cm; max error\s+([\d.]+) cm; "
                      r"final error\s+([\d.]+) cm; transmissions\s+(\d+)", text)
        assert m, text[-3000:]
        rms_cm, max_cm, final_cm, tx = float(m[1]), float(m[2]), float(m[3]), int(m[4])
        print(f"planner summary: RMS {rms_cm} cm, max {max_cm} cm, final {final_cm} cm, transmissions {tx}")
        if controller == "intermittent":  # the guarantee is ‖e‖ <= ε (executor.yaml: 5 cm) after t_N
            assert final_cm < 5.0 and 1 <= tx < 60
        else:
            assert final_cm < 2.0
            assert tx > 50  # the 10 Hz stream over a ~12 s run
        ex = re.search(r"error \(measured\): RMS ([\d.]+) cm\s+max ([\d.]+) cm\s+final ([\d.]+) cm", text)
        if ex:
            print(f"executor summary: RMS {ex[1]} cm, max {ex[2]} cm, final {ex[3]} cm")
            assert float(ex[3]) < (5.0 if controller == "intermittent" else 2.0)
        # the trajectory it ran: what the window sent (speed 0.055 m/s after one Up)
        sent = re.search(r"planner: sent (\d+) poses, ([\d.]+) s, max speed ([\d.]+) m/s", text)
        assert sent and float(sent[3]) == pytest.approx(0.055, abs=1e-3)

        # -- draw again, send, and quit with Escape in the middle of the run: the planner
        #    calls executor/stop, publishes zero, the launch ends (required node), the last
        #    command is zero
        cmds = []
        rospy.Subscriber("/cmd_vel", Twist, lambda msg: cmds.append((msg.linear.x, msg.angular.z)))
        time.sleep(0.5)
        pose = rospy.wait_for_message("/vrpn_client_node/zb/pose", PoseStamped, timeout=10)
        zb = np.array([pose.pose.position.x, pose.pose.position.y])
        pts2 = np.column_stack([zb[0] - 0.01 - 0.3 * s, zb[1] + 0.2 * np.sin(np.pi * s)])
        _xdo(env, "mousemove", *to_screen(pts2[0]))
        time.sleep(0.2)
        _xdo(env, "mousedown", "1")
        for p in pts2[1:]:
            _xdo(env, "mousemove", *to_screen(p))
            time.sleep(0.02)
        _xdo(env, "mouseup", "1")
        time.sleep(0.3)
        _xdo(env, "key", "space")
        time.sleep(0.3)
        _xdo(env, "key", "space")
        time.sleep(3.0)
        moving = [c for c in cmds[-60:] if abs(c[0]) > 1e-3 or abs(c[1]) > 1e-3]
        assert moving, "the second run did not start"
        _xdo(env, "key", "Escape")
        launch.wait(30)
        text = logtext()
        assert "published zero cmd_vel" in text
        assert "planner: /executor/stop: stopped (was running)" in text, "Escape did not stop the run"
        time.sleep(0.5)
        assert cmds[-1] == (0.0, 0.0), f"last cmd_vel {cmds[-1]}"
        print(f"after Escape: last cmd_vel {cmds[-1]}, launch exit status {launch.returncode}")
        assert math.isfinite(final_cm)
    finally:
        if launch.poll() is None:
            os.killpg(launch.pid, signal.SIGINT)
            try:
                launch.wait(20)
            except subprocess.TimeoutExpired:
                os.killpg(launch.pid, signal.SIGKILL)
        log.close()
        try:
            rospy.signal_shutdown("test done")
        except Exception:
            pass


def _master_topics(uri: str):
    """The master's published topics (no node of ours: plain XML-RPC)."""
    import xmlrpc.client

    code, _, topics = xmlrpc.client.ServerProxy(uri).getPublishedTopics("/planner_xvfb_test", "")
    return [t for t, _ in topics] if code == 1 else []


def test_tab_drives_the_next_robot(xdisplay, tmp_path):
    """``multi.launch robots:=2 planner_robot:=0``: Tab in the real window moves the planner to tb3_1.

    The window's caption (its title) says ``(robot tb3_0)``, then ``(robot tb3_1)`` after one Tab
    once tb3_1's executor is there; the planner prints the switch; Escape ends the launch.
    """
    if not (ROOT / ".ws" / "devel" / "setup.bash").exists():
        pytest.skip("no catkin workspace: run `make setup`")
    _need("roslaunch")
    port = _free_port()
    uri = f"http://localhost:{port}"
    env = dict(os.environ, DISPLAY=xdisplay, ROS_MASTER_URI=uri, ROS_HOME=str(tmp_path / "ros"),
               PYGAME_HIDE_SUPPORT_PROMPT="1")
    log = open(tmp_path / "launch.log", "w")
    launch = subprocess.Popen(
        [str(ROOT / "rosenv"), "roslaunch", "-p", str(port), "trajectory_tracking", "multi.launch",
         "robots:=2", "planner_robot:=0", "output:=log"],
        env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)

    def logtext() -> str:
        log.flush()
        return (tmp_path / "launch.log").read_text(errors="replace")

    def window_name(win: str) -> str:
        return _xdo(env, "getwindowname", win).strip()

    try:
        win = ""
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not win:
            assert launch.poll() is None, "roslaunch exited early:\n" + logtext()[-3000:]
            r = subprocess.run(["xdotool", "search", "--classname", "planner"], env=env,
                               capture_output=True, text=True)
            win = r.stdout.split()[0] if r.stdout.split() else ""
            time.sleep(0.5)
        assert win, "the planner window did not appear:\n" + logtext()[-3000:]
        assert "(robot tb3_0)" in window_name(win)
        while "/tb3_1/executor/status" not in _master_topics(uri):
            assert time.monotonic() < deadline, "tb3_1's executor never published its status"
            time.sleep(0.5)
        shell = _xdo(env, "getwindowgeometry", "--shell", win)
        geo = {k.lower(): int(v) for k, v in re.findall(r"(\w+)=(\d+)", shell)}
        _xdo(env, "mousemove", str(geo["x"] + geo["width"] // 2), str(geo["y"] + geo["height"] // 2))
        time.sleep(0.2)
        _xdo(env, "key", "Tab")
        t_key = time.monotonic()
        while "(robot tb3_1)" not in window_name(win):
            assert time.monotonic() - t_key < 10, (f"caption {window_name(win)!r} after Tab:\n"
                                                   + logtext()[-2000:])
            time.sleep(0.1)
        t_caption = time.monotonic() - t_key
        while "planner: robot tb3_1 (2 of 2); tb3_0 keeps what it was doing" not in logtext():
            assert time.monotonic() - t_key < 10, "the planner printed no switch:\n" + logtext()[-2000:]
            time.sleep(0.1)
        print(f"caption {window_name(win)!r} {t_caption:.2f} s after Tab")
        _xdo(env, "key", "Escape")
        launch.wait(30)
        text = logtext()
        assert "planner: /tb3_1/executor/stop" in text, "quitting did not stop tb3_1:\n" + text[-2000:]
    finally:
        if launch.poll() is None:
            os.killpg(launch.pid, signal.SIGINT)
            try:
                launch.wait(20)
            except subprocess.TimeoutExpired:
                os.killpg(launch.pid, signal.SIGKILL)
        log.close()
