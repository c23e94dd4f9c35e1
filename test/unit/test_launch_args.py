"""Launch arguments: forwarded ones are declared, a command line's unknown one is reported.

roslaunch itself ignores an undeclared ``name:=value`` of the command line (checked here too), so
every user-facing launch file runs ``check_launch_args`` as a required node; these tests check the
parsing (pure), the node's behaviour under a parent command line, and the wiring under roslaunch.
"""
import os
import shutil
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from launch_util import free_port  # test/unit/launch_util.py

from trajectory_tracking.launch_args import (
    cli_args,
    declared_args,
    include_errors,
    includes,
    named_launch_files,
    names_file,
    resolve_file,
    unknown_cli_args,
    value_errors,
)

ROOT = Path(__file__).resolve().parents[2]
DIRS = {"trajectory_tracking": str(ROOT)}
USER_LAUNCHES = sorted(str(p.relative_to(ROOT)) for p in (ROOT / "launch").rglob("*.launch"))
ALL_LAUNCHES = USER_LAUNCHES + sorted(str(p.relative_to(ROOT)) for p in (ROOT / "test").rglob("*.launch")) \
    + sorted(str(p.relative_to(ROOT)) for p in (ROOT / "test" / "rostest").glob("*.test"))
CHECKER = ROOT / "scripts" / "check_launch_args"
DEADLINE_S = 60.0


def test_the_launch_files_are_found():
    assert len(USER_LAUNCHES) >= 10 and "launch/sim.launch" in USER_LAUNCHES


@pytest.mark.parametrize("launch", ALL_LAUNCHES)
def test_every_argument_an_include_passes_is_declared_by_the_included_file(launch):
    """Conditional includes too (roslaunch checks an include only when its condition holds)."""
    assert include_errors(str(ROOT / launch), DIRS) == []


@pytest.mark.parametrize("launch", USER_LAUNCHES)
def test_every_include_of_a_file_with_bag_dir_forwards_it(launch):
    for inc in includes(str(ROOT / launch)):
        target = resolve_file(inc.file, str(ROOT / launch), DIRS)
        if target and "bag_dir" in declared_args(target):
            assert "bag_dir" in inc.args, f"{launch}: the include of {inc.file} does not forward bag_dir"
            assert "bag_dir" in declared_args(str(ROOT / launch)), f"{launch} declares no bag_dir"


@pytest.mark.parametrize("launch", USER_LAUNCHES)
def test_every_user_facing_launch_file_checks_its_command_line(launch):
    nodes = [n for n in ET.parse(ROOT / launch).getroot().iter("node")
             if n.get("type") == "check_launch_args"]
    assert len(nodes) == 1, f"{launch}: {len(nodes)} check_launch_args nodes"
    n = nodes[0]
    assert n.get("pkg") == "trajectory_tracking" and n.get("required") == "true"
    assert n.get("args") == f"--node $(dirname)/{Path(launch).name}"
    assert n.get("name") == "check_args_" + Path(launch).stem


def test_the_check_nodes_have_distinct_names():
    names = [n.get("name") for f in USER_LAUNCHES for n in ET.parse(ROOT / f).getroot().iter("node")
             if n.get("type") == "check_launch_args"]
    assert len(names) == len(set(names))


def test_a_typo_is_unknown_with_the_close_name_as_hint():
    got = unknown_cli_args([str(ROOT / "launch/sim.launch")], ["bag_dri:=/tmp/x", "record:=true"], DIRS)
    assert got == [("bag_dri", "did you mean bag_dir?")]


def test_an_argument_of_an_included_file_that_is_not_forwarded_is_named():
    got = dict(unknown_cli_args([str(ROOT / "launch/scenarios/circle.launch")], ["chunksize:=64"], DIRS))
    assert "record.launch" in got["chunksize"]


def test_declared_arguments_pass_and_fixed_ones_are_refused(tmp_path):
    sim = [str(ROOT / "launch/sim.launch")]
    assert unknown_cli_args(sim, ["bag_dir:=/tmp/x", "controller:=intermittent", "base_link_tf:=false"],
                            DIRS) == []
    f = tmp_path / "f.launch"
    f.write_text('<launch><arg name="a" default="1"/><arg name="b" value="2"/></launch>')
    assert unknown_cli_args([str(f)], ["a:=3"], DIRS) == []
    assert [n for n, _ in unknown_cli_args([str(f)], ["b:=3"], DIRS)] == ["b"]


def test_an_unknown_controller_and_the_old_mode_get_one_clear_line():
    from trajectory_tracking.controllers import registry

    assert value_errors(["roslaunch", "trajectory_tracking", "sim.launch", "controller:=mpc"]) == []
    bad = value_errors(["roslaunch", "trajectory_tracking", "sim.launch", "controller:=pid"])
    assert len(bad) == 1 and "controller:=pid" in bad[0] and all(n in bad[0] for n in registry.NAMES)
    got = dict(unknown_cli_args([str(ROOT / "launch/sim.launch")], ["mode:=closed_loop"], DIRS))
    assert "renamed to controller" in got["mode"] and "closed_loop -> robust" in got["mode"]


def test_cli_args_reads_what_roslaunch_reads():
    argv = ["roslaunch", "-p", "11311", "pkg", "f.launch", "a:=1", "b:=x:=y", "_priv:=2", "__ns:=/n", "c"]
    assert cli_args(argv) == {"a": "1", "b": "x:=y"}


@pytest.mark.parametrize("argv, want", [
    (["roslaunch", "trajectory_tracking", "sim.launch", "a:=1"], [("trajectory_tracking", "sim.launch")]),
    (["roslaunch", "-p", "1", "trajectory_tracking", "sim.launch"], [("trajectory_tracking", "sim.launch")]),
    (["roslaunch", "--wait", "launch/sim.launch", "x:=1"], [(None, "launch/sim.launch")]),
    (["rostest", "trajectory_tracking", "tf_tree.test"], [("trajectory_tracking", "tf_tree.test")]),
    (["roslaunch", "a.launch", "b.launch"], [(None, "a.launch"), (None, "b.launch")]),
])
def test_named_launch_files(argv, want):
    assert named_launch_files(argv) == want


def test_names_file_matches_the_top_level_file_only():
    sim = str(ROOT / "launch/sim.launch")
    assert names_file(["roslaunch", "trajectory_tracking", "sim.launch"], sim, "/")
    assert names_file(["roslaunch", "launch/sim.launch"], sim, str(ROOT))
    assert not names_file(["roslaunch", "trajectory_tracking", "hand_drawn.launch"], sim, "/")
    assert not names_file(["rostest", "trajectory_tracking", "tf_tree.test"], sim, "/")
    assert not names_file(["roslaunch", "other_pkg", "sim.launch"], sim, "/")


def _checker_under(parent_argv, wait_alive_s=None):
    """Run the node mode under a bash whose command line is ``parent_argv`` (what roslaunch's would be).

    Returns (exit status, stderr); with ``wait_alive_s``: the checker must still run after that
    long (it waits for roslaunch's stop), then gets SIGINT.
    """
    script = f'"{sys.executable}" "{CHECKER}" --node "{ROOT}/launch/sim.launch" & echo $!; wait $!; exit $?'
    proc = subprocess.Popen(["bash", "-c", script, *parent_argv], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=str(ROOT))
    pid = int(proc.stdout.readline())
    if wait_alive_s is not None:
        deadline = time.monotonic() + wait_alive_s
        while time.monotonic() < deadline:
            assert proc.poll() is None, f"the checker exited: {proc.stderr.read()}"
            time.sleep(0.05)
        os.kill(pid, signal.SIGINT)
    _out, err = proc.communicate(timeout=DEADLINE_S)
    return proc.returncode, err


def test_the_node_ends_the_launch_on_a_typo():
    rc, err = _checker_under(["roslaunch", "trajectory_tracking", "sim.launch", "bag_dri:=/tmp/x"])
    assert rc == 2 and "bag_dri:=/tmp/x" in err and "did you mean bag_dir?" in err


def test_the_node_waits_when_every_argument_is_declared():
    rc, err = _checker_under(["roslaunch", "trajectory_tracking", "sim.launch", "bag_dir:=/tmp/x"], 1.0)
    assert rc == 0 and err == ""


def test_the_node_waits_when_its_file_is_included_by_another():
    rc, err = _checker_under(["roslaunch", "trajectory_tracking", "hand_drawn.launch", "whatever:=1"], 1.0)
    assert rc == 0 and err == ""


def test_the_static_check_by_hand():
    cmd = [sys.executable, str(CHECKER), "trajectory_tracking", "sim.launch"]
    ok = subprocess.run([*cmd, "bag_dir:=/tmp/x"], capture_output=True, text=True, timeout=DEADLINE_S)
    assert ok.returncode == 0, ok.stderr
    bad = subprocess.run([*cmd, "bag_dri:=/tmp/x"], capture_output=True, text=True, timeout=DEADLINE_S)
    assert bad.returncode == 1 and "did you mean bag_dir?" in bad.stderr


def _roslaunch(args, env_extra=None):
    env = dict(os.environ, **(env_extra or {}))
    return subprocess.Popen(["roslaunch", "-p", str(free_port()), *args], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, env=env, start_new_session=True)


needs_roslaunch = pytest.mark.skipif(
    shutil.which("roslaunch") is None or "ROS_PACKAGE_PATH" not in os.environ,
    reason="roslaunch and a sourced workspace (./rosenv) are needed")


@needs_roslaunch
def test_plain_roslaunch_ignores_an_undeclared_argument_and_the_check_node_ends_the_launch():
    launch = str(ROOT / "test/launch/args_check.launch")
    # roslaunch alone: --nodes parses the file with the typo and succeeds (silence)
    plain = subprocess.run(["roslaunch", "--nodes", launch, "bag_dri:=/tmp/x"], capture_output=True,
                           text=True, timeout=DEADLINE_S)
    assert plain.returncode == 0 and "check_args_args_check" in plain.stdout
    # the check node: the launch ends by itself, naming the typo
    t0 = time.monotonic()
    proc = _roslaunch([launch, "bag_dri:=/tmp/x"])
    try:
        out, _ = proc.communicate(timeout=DEADLINE_S)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)
            proc.communicate(timeout=DEADLINE_S)
    print(f"MEASURED launch with a typo ended after {time.monotonic() - t0:.2f} s")
    assert "bag_dri:=/tmp/x  (did you mean bag_dir?)" in out
    assert "REQUIRED process [check_args_args_check" in out
