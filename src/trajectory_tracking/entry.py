"""The one entry point of every ``scripts/`` program: a missing dependency is one line, exit 1.

``run`` imports a module and calls its ``main``; a missing Python dependency becomes ONE line on
stderr naming the package and the command that installs it, and the exit status 1.

``scripts/executor`` is ``sys.exit(run("trajectory_tracking.nodes.executor"))``. Without this, a
node whose dependency is missing dies with a traceback that roslaunch buries in its log (and
roslaunch itself still exits 0). Pure standard library: it must import where nothing else does.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import sys
from typing import Callable, Dict, List, Optional, Sequence, TextIO, Tuple

__all__ = ["INSTALL_HINTS", "ROS_MODULES", "install_hint", "missing_message", "run"]

# top-level module -> (what to call it, how to install it). Debian 12 ships numpy, matplotlib,
# pygame, PyYAML and ROS 1 itself as Debian packages; rosbags is on PyPI only (on Debian 12: in a
# venv with --system-site-packages, pip refuses the system Python). docs/INSTALL.md has the routes.
INSTALL_HINTS: Dict[str, Tuple[str, str]] = {
    "numpy": ("numpy", "apt-get install python3-numpy (or pip install numpy)"),
    "matplotlib": ("matplotlib", "apt-get install python3-matplotlib (or pip install matplotlib)"),
    "pygame": ("pygame", "apt-get install python3-pygame (or pip install pygame)"),
    "yaml": ("PyYAML", "apt-get install python3-yaml (or pip install PyYAML)"),
    "osqp": ("osqp", "pip install osqp (the MPC baseline's QP solver; it pulls scipy)"),
    "scipy": ("scipy", "apt-get install python3-scipy (or pip install scipy)"),
    "rosbags": ("rosbags", 'pip install "rosbags>=0.9.11" (Debian 12: in a venv made with '
                "--system-site-packages; Ubuntu 20.04: rosdep key python3-rosbags-pip)"),
}

# ROS 1 Python modules: Debian 12 packages python3-<name>, Ubuntu + Noetic ros-noetic-<name>
ROS_MODULES = (
    "rospy", "rosbag", "roslib", "rosgraph", "roslaunch", "rostopic", "genpy", "std_msgs",
    "std_srvs", "geometry_msgs", "nav_msgs", "visualization_msgs", "tf2_ros", "dynamic_reconfigure",
    "diagnostic_updater", "diagnostic_msgs", "tf2_msgs",
)


def install_hint(module: str) -> Optional[Tuple[str, str]]:
    """What provides a top-level module and how to install it; None when it is not known.

    Args:
        module: a module name; only its top-level part counts (``rosbags.rosbag1`` -> rosbags).

    Returns:
        (package name, install command), or None for a module that is no dependency of ours.
    """
    top = module.split(".")[0]
    if top in INSTALL_HINTS:
        return INSTALL_HINTS[top]
    if top in ROS_MODULES:
        deb = top.replace("_", "-")
        return (top, f"apt-get install python3-{deb} (Debian 12) or ros-noetic-{deb} "
                     "(Ubuntu 20.04 + ROS Noetic)")
    if top == "trajectory_tracking":
        return ("trajectory_tracking", "build the workspace and source devel/setup.bash "
                "(or install/setup.bash): see docs/INSTALL.md")
    return None


def missing_message(prog: str, module: str) -> str:
    """The one line printed for a missing module (no newline)."""
    hint = install_hint(module)
    if hint is None:
        return (f"{prog}: missing Python module '{module}' (no known dependency of trajectory_tracking; "
                "see docs/INSTALL.md)")
    return f"{prog}: missing Python package '{hint[0]}' (No module named '{module}'); install it: {hint[1]}"


def _importable(module: str) -> bool:
    """Whether ``module`` can be found (without importing it)."""
    try:
        return importlib.util.find_spec(module) is not None
    except ImportError:  # ModuleNotFoundError included: a parent package or a finder refused it
        return False


def _venv_python(script: str) -> Optional[str]:
    """The repository's ``.venv/bin/python`` beside ``scripts/`` (the ``make setup`` route), if any."""
    root = os.path.dirname(os.path.dirname(os.path.realpath(script)))
    py = os.path.join(root, ".venv", "bin", "python")
    if os.path.exists(py) and os.path.realpath(sys.executable) != os.path.realpath(py):
        return py
    return None


def run(
    module_name: str,
    func: str = "main",
    needs: Sequence[str] = (),
    argv: Optional[List[str]] = None,
    stderr: Optional[TextIO] = None,
    execv: Callable[[str, List[str]], object] = os.execv,
) -> int:
    """Import ``module_name`` and return ``func()``; a missing module -> one line on stderr, 1.

    Args:
        module_name: e.g. ``trajectory_tracking.nodes.executor``.
        func: the function to call (no arguments; it reads ``sys.argv``).
        needs: modules imported lazily by ``func`` (e.g. pygame): checked before anything starts.
            When one is missing and the repository's ``.venv`` (``make setup``) has a Python, the
            program is run again under it (once) instead.
        argv: the command line (default ``sys.argv``); ``argv[0]`` names the program.
        stderr: where the line goes (default ``sys.stderr``).
        execv: replaces the process (``os.execv``; a test passes a recorder).

    Returns:
        ``func()``'s exit status (None -> 0), or 1 when a module is missing.
    """
    argv = list(sys.argv if argv is None else argv)
    err = sys.stderr if stderr is None else stderr
    prog = os.path.basename(argv[0]) if argv and argv[0] else module_name.rsplit(".", 1)[-1]
    missing = [m for m in needs if not _importable(m)]
    if missing and argv and not os.environ.get("TRAJECTORY_TRACKING_REEXEC"):
        py = _venv_python(argv[0])
        if py is not None:
            os.environ["TRAJECTORY_TRACKING_REEXEC"] = "1"
            execv(py, [py, os.path.realpath(argv[0]), *argv[1:]])
            return 1  # only reached when execv is a test's recorder
    try:
        if missing:
            raise ModuleNotFoundError(f"No module named '{missing[0]}'", name=missing[0])
        main = getattr(importlib.import_module(module_name), func)
        status = main()
    except ModuleNotFoundError as e:
        print(missing_message(prog, e.name or str(e)), file=err, flush=True)
        return 1
    return 0 if status is None else int(status)
