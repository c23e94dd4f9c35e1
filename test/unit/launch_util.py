"""Shared helpers of the unit tests that start a roslaunch of their own (own master, free port)."""

import os
import signal
import socket
import subprocess
from typing import Dict, List, Optional

import pytest


def free_port() -> int:
    """A TCP port free on this machine now, for a roslaunch master of its own."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_sim_launch(traj: str, env: Dict[str, str], args: List[str],
                     port: Optional[int] = None) -> "subprocess.Popen[str]":
    """``roslaunch trajectory_tracking sim.launch record:=true trajectory:=TRAJ output:=log ARGS``
    on its own master (``port``, else a free one), in its own session (killable as a group)."""
    return subprocess.Popen(
        ["roslaunch", "-p", str(port if port is not None else free_port()), "trajectory_tracking",
         "sim.launch", "record:=true", f"trajectory:={traj}", "output:=log", *args],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env, start_new_session=True)


def finish_launch(proc: "subprocess.Popen[str]", deadline_s: float, what: str = "sim.launch") -> str:
    """The launch's output once it has ended by itself within ``deadline_s``; otherwise SIGINT to
    its group and the test fails with the output's tail."""
    try:
        out, _ = proc.communicate(timeout=deadline_s)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
        pytest.fail(f"{what} did not end within {deadline_s} s:\n{out[-3000:]}")
    return str(out)
