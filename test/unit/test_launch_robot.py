"""launch/robot.launch: one robot's nodes, written once, for sim.launch (no namespace) and multi.launch.

sim.launch's single-robot graph keeps its unprefixed names (nodes, topics, frames, mocap bodies)
and its seeds; multi.launch's robot tb3_0 gets the same nodes and parameters, prefixed.
"""
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
ROBOT_NODES = {"/robot_sim", "/link", "/executor", "/base_link_tf"}
SIM_ONLY_NODES = {"/mocap_sim", "/check_args_sim"}
SEED = 7


def _config(launch, args, monkeypatch):
    rl_config = pytest.importorskip("roslaunch.config", reason="roslaunch (ROS) is not installed")
    path = str(ROOT / "launch" / launch)
    monkeypatch.setattr(sys, "argv", ["roslaunch", path, *args])  # roslaunch reads name:=value there
    return rl_config.load_config_default([path], None, verbose=False)


def _nodes(config):
    return {n.namespace + n.name: n for n in config.nodes}


def _params(config):
    return {k: v.value for k, v in config.params.items()}


@pytest.mark.ros
@pytest.mark.parametrize("args, absent", [
    ([], set()),
    (["controller:=intermittent", "delay:=0.2"], set()),
    (["model:=burger"], set()),
    (["robot_sim:=false"], {"/robot_sim"}),
    (["mocap_sim:=false"], {"/mocap_sim"}),
    (["link:=false"], {"/link"}),
    (["executor:=false"], {"/executor"}),
    (["base_link_tf:=false"], {"/base_link_tf"}),
])
def test_sim_launch_single_robot_names_are_unprefixed(args, absent, monkeypatch):
    config = _config("sim.launch", [f"seed:={SEED}", *args], monkeypatch)
    nodes, p = _nodes(config), _params(config)
    assert set(nodes) == (ROBOT_NODES | SIM_ONLY_NODES) - absent
    if "/robot_sim" in nodes:
        assert (p["/robot_sim/odom_frame"], p["/robot_sim/base_frame"]) == ("odom", "base_footprint")
        assert p["/robot_sim/seed"] == SEED
    if "/link" in nodes:
        assert p["/link/zb_topic"] == "/vrpn_client_node/zb/pose"
        assert p["/link/zc_topic"] == "/vrpn_client_node/zc/pose"
        assert p["/link/seed"] == SEED + 2
    if "/mocap_sim" in nodes:
        assert p["/mocap_sim/seed"] == SEED + 1
    if "/base_link_tf" in nodes:
        assert nodes["/base_link_tf"].args.split()[-2:] == ["base_footprint", "base_link"]
    if "/executor" in nodes:
        assert nodes["/executor"].required and nodes["/executor"].launch_prefix in (None, "")
    assert not any(n.name == "check_args_robot" for n in config.nodes)


@pytest.mark.ros
def test_sim_launch_record_waits_for_the_recorder_on_cmd_vel(monkeypatch):
    prefix = _nodes(_config("sim.launch", ["record:=true"], monkeypatch))["/executor"].launch_prefix
    assert "rostopic info /cmd_vel " in prefix


def _unprefixed(value, ns):
    return value.replace(f"{ns}/", "") if isinstance(value, str) else value


@pytest.mark.ros
@pytest.mark.parametrize("args", [[], ["model:=burger", "delay:=0.3", "record:=true"]])
def test_sim_and_multi_robot_nodes_are_one_engine(args, monkeypatch):
    """multi.launch robots:=1's tb3_0 equals sim.launch's robot, but for its namespace prefix."""
    sim = _config("sim.launch", [f"seed:={SEED}", "output_dir:=/tmp/o", *args], monkeypatch)
    multi = _config("multi.launch", ["robots:=1", f"seed:={SEED}", "output_dir:=/tmp/o",
                                     "executor_required:=true", *args], monkeypatch)
    ns = "tb3_0"
    sim_nodes, multi_nodes = _nodes(sim), _nodes(multi)
    for name in ROBOT_NODES:
        a, b = sim_nodes[name], multi_nodes[f"/{ns}{name}"]
        assert (a.type, a.required, _unprefixed(b.args, ns)) == (b.type, b.required, a.args), name
        assert _unprefixed(b.launch_prefix or "", ns) == (a.launch_prefix or ""), name
    sp, mp = _params(sim), _params(multi)
    for name in ROBOT_NODES - {"/base_link_tf"}:
        mine = {k[len(name):]: v for k, v in sp.items() if k.startswith(name + "/")}
        theirs = {k[len(ns) + 1 + len(name):]: _unprefixed(v, ns) for k, v in mp.items()
                  if k.startswith(f"/{ns}{name}/")}
        if name == "/executor":
            assert (mine.pop("/output_dir"), theirs.pop("/output_dir")) == ("/tmp/o", f"/tmp/o/{ns}")
        assert mine == theirs, name
