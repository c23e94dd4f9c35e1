"""Several robots in one graph: the naming rules and multi.launch as roslaunch resolves it."""
import sys
from pathlib import Path

import pytest
from launch_util import free_port  # test/unit/launch_util.py

from trajectory_tracking.errors import ParameterError
from trajectory_tracking.multi_robot import (
    body_name,
    frame_name,
    namespace_of,
    parse_namespaces,
    robot_namespace,
    topic_in,
)

ROOT = Path(__file__).resolve().parents[2]


def test_parse_namespaces():
    assert parse_namespaces("") == ()
    assert parse_namespaces(" tb3_0  tb3_1,tb3_2 ") == ("tb3_0", "tb3_1", "tb3_2")


@pytest.mark.parametrize("bad", ["tb3_0 /tb3_1", "tb3_0 tb3_0", "0robot", "a/b"])
def test_bad_namespaces_name_the_parameter(bad):
    with pytest.raises(ParameterError, match="robot_namespaces"):
        parse_namespaces(bad)


def test_names_of_one_robot_are_unchanged_and_of_several_prefixed():
    assert (body_name("", "zb"), frame_name("", "odom"), topic_in("", "odom")) == ("zb", "odom", "odom")
    assert body_name("tb3_1", "zb") == "tb3_1/zb"
    assert frame_name("tb3_1", "base_footprint") == "tb3_1/base_footprint"
    assert topic_in("tb3_1", "odom") == "/tb3_1/odom"
    assert topic_in("tb3_1", "/clock") == "/clock"
    assert robot_namespace(2) == "tb3_2"


def test_namespace_of():
    names = ("tb3_0", "tb3_1")
    assert namespace_of("/tb3_1/executor/status", names) == "tb3_1"
    assert namespace_of("/vrpn_client_node/tb3_0/zb/pose", names) == "tb3_0"
    assert namespace_of("/tf", names) == ""
    assert namespace_of("/executor/status", names) == ""


def _config(launch, args, monkeypatch):
    rl_config = pytest.importorskip("roslaunch.config", reason="roslaunch (ROS) is not installed")
    path = str(ROOT / "launch" / launch)
    monkeypatch.setattr(sys, "argv", ["roslaunch", path, *args])  # roslaunch reads name:=value there
    return rl_config.load_config_default([path], None, verbose=False)


@pytest.mark.ros
@pytest.mark.parametrize("robots", [1, 3, 4])
def test_multi_launch_one_namespace_per_robot_one_mocap(robots, monkeypatch):
    config = _config("multi.launch", [f"robots:={robots}", "output_dir:=/tmp/out"], monkeypatch)
    names = {n.namespace + n.name for n in config.nodes}
    want = [f"tb3_{i}" for i in range(robots)]
    assert {n for n in names if n.endswith("/mocap_sim")} == {"/mocap_sim"}
    for ns in want:
        assert {f"/{ns}/robot_sim", f"/{ns}/link", f"/{ns}/executor", f"/{ns}/base_link_tf"} <= names
    assert not any(n.startswith(f"/tb3_{robots}/") for n in names)
    p = {k: v.value for k, v in config.params.items()}
    assert p["/mocap_sim/robot_namespaces"] == " ".join(want)
    trajectories = [p[f"/{ns}/executor/trajectory"] for ns in want]
    assert len(set(trajectories)) == robots, "every robot its own trajectory by default"
    for ns in want:
        assert p[f"/{ns}/robot_sim/initial_pose_from_trajectory"] == p[f"/{ns}/executor/trajectory"]
        assert p[f"/{ns}/robot_sim/odom_frame"] == f"{ns}/odom"
        assert p[f"/{ns}/robot_sim/base_frame"] == f"{ns}/base_footprint"
        assert p[f"/{ns}/link/zb_topic"] == f"/vrpn_client_node/{ns}/zb/pose"
        assert p[f"/{ns}/executor/output_dir"] == f"/tmp/out/{ns}"
    assert len({p[f"/{ns}/robot_sim/seed"] for ns in want}) == robots


@pytest.mark.ros
def test_multi_launch_records_every_robot(monkeypatch):
    config = _config("multi.launch", ["robots:=2", "record:=true"], monkeypatch)
    words = next(n for n in config.nodes if n.package == "rosbag").args.split()
    for ns in ("tb3_0", "tb3_1"):
        for t in ("cmd_vel", "executor/status", "link/zb/pose", "odom"):
            assert f"/{ns}/{t}" in words
        assert f"/vrpn_client_node/{ns}/zb/pose" in words
    assert "/tf" in words and "/cmd_vel" not in words


@pytest.mark.ros
def test_multi_launch_refuses_more_robots_than_it_has(monkeypatch):
    with pytest.raises(Exception, match="robots_must_be_1_to_4"):
        _config("multi.launch", ["robots:=5"], monkeypatch)


@pytest.mark.ros
def test_the_planner_takes_one_robots_names():
    from trajectory_tracking.nodes.planner import robot_names

    assert robot_names("", "/executor/", "/vrpn_client_node/zb/pose", "cmd_vel") == (
        "/executor", "/vrpn_client_node/zb/pose", "cmd_vel")
    assert robot_names("tb3_1", "/executor", "/vrpn_client_node/zb/pose", "cmd_vel") == (
        "/tb3_1/executor", "/vrpn_client_node/tb3_1/zb/pose", "/tb3_1/cmd_vel")
    with pytest.raises(ParameterError, match="robot_ns"):
        robot_names("tb3_0 tb3_1", "/executor", "/vrpn_client_node/zb/pose", "cmd_vel")


@pytest.mark.ros
def test_multi_launch_planner_drives_one_robot(monkeypatch):
    config = _config("multi.launch", ["planner_robot:=1"], monkeypatch)
    p = {k: v.value for k, v in config.params.items()}
    assert p["/planner/robot_ns"] == "tb3_1"
    assert p["/tb3_1/executor/trajectory"] == "" and p["/tb3_1/executor/exit_on_finish"] is False
    assert p["/tb3_1/robot_sim/initial_pose_from_trajectory"] == "figure_eight_tb3"  # its own start
    assert p["/tb3_0/executor/trajectory"] == "circle_tb3" and p["/tb3_0/executor/exit_on_finish"] is True
    planner = next(n for n in config.nodes if n.type == "planner")
    assert planner.required
    assert not any(n.type == "planner" for n in _config("multi.launch", [], monkeypatch).nodes)


def test_check_launch_args_knows_multi_launch():
    from trajectory_tracking.launch_args import unknown_cli_args

    multi = [str(ROOT / "launch/multi.launch")]
    dirs = {"trajectory_tracking": str(ROOT)}
    ok = ["robots:=2", "trajectory_1:=lane_change_tb3", "planner_robot:=1", "record:=true", "bag_dir:=/tmp/b"]
    assert unknown_cli_args(multi, ok, dirs) == []
    got = dict(unknown_cli_args(multi, ["robot:=2", "trajectory:=x"], dirs))
    assert "robots" in got["robot"] and "trajectory_1" in got["trajectory"]


@pytest.mark.ros
def test_multi_launch_ends_when_every_executor_has_exited(tmp_path):
    """Executors not required (each ends alone), wait_nodes required: the launch ends after the last."""
    import os
    import shutil
    import signal
    import subprocess

    if shutil.which("roslaunch") is None or "ROS_PACKAGE_PATH" not in os.environ:
        pytest.skip("roslaunch and a sourced workspace (./rosenv) are needed")
    data = ROOT / "test/rostest/data"
    port = free_port()
    env = dict(os.environ, ROS_MASTER_URI=f"http://localhost:{port}", ROS_HOME=str(tmp_path))
    proc = subprocess.Popen(
        ["roslaunch", "-p", str(port), str(ROOT / "launch/multi.launch"), "robots:=2",
         f"trajectory_0:={data / 'arc_12s.csv'}", f"trajectory_1:={data / 'lane_12s.csv'}",
         "output_dir:=", "output:=log"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env, start_new_session=True)
    try:
        log, _ = proc.communicate(timeout=DEADLINE_S)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGINT)  # the whole launch, not only roslaunch
        log, _ = proc.communicate(timeout=30)
        pytest.fail(f"multi.launch still running after {DEADLINE_S:g} s: {log[-3000:]}")
    assert proc.returncode == 0, log[-3000:]
    assert log.count("state finished") == 2, "both executors ran to their end before the launch did"
    assert "wait_executors" in log


DEADLINE_S = 120.0


START_GAP_MIN_M = 0.3
"""Centroids closer than this at the start would overlap (a Burger is 0.138 x 0.178 m)."""


@pytest.mark.ros
def test_multi_launch_has_an_include_per_robot_and_starts_them_apart(monkeypatch):
    import itertools
    import math

    from trajectory_tracking.multi_robot import MAX_ROBOTS
    from trajectory_tracking.robot_sim_core import initial_pose_from_start
    from trajectory_tracking.trajectory import load

    text = (ROOT / "launch/multi.launch").read_text()
    assert text.count('file="$(find trajectory_tracking)/launch/robot.launch"') == MAX_ROBOTS
    config = _config("multi.launch", [f"robots:={MAX_ROBOTS}"], monkeypatch)
    p = {k: v.value for k, v in config.params.items()}
    starts = {}
    for i in range(MAX_ROBOTS):
        rs = f"/{robot_namespace(i)}/robot_sim/"
        x, y, _ = initial_pose_from_start(load(p[rs + "initial_pose_from_trajectory"]).xy,
                                          p[rs + "base_point_offset_m"], p[rs + "initial_offset_x_m"],
                                          p[rs + "initial_offset_y_m"], p[rs + "initial_offset_theta_rad"])
        starts[i] = (x, y)
    for a, b in itertools.combinations(starts, 2):
        gap = math.dist(starts[a], starts[b])
        assert gap > START_GAP_MIN_M, f"robots {a} and {b} start {gap:.3f} m apart"
